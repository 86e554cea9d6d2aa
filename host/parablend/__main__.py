"""python -m parablend <command> ...: dispatches to the subcommand modules."""
import importlib
import sys

from parablend.exits import EXIT_OK, EXIT_USAGE

COMMANDS = {
    "plan": ("parablend.reference.plan_cli", "plan a waypoint CSV with the numpy reference"),
    "bound": ("parablend.verify.bound", "lower bound of the total time of a waypoint CSV"),
    "check": ("parablend.verify.checks", "check the invariants of a per-tick CSV"),
    "demo": ("parablend.dev.demo", "the paper's benchmark end to end, with plots"),
    "bench": ("parablend.dev.bench", "time / lower-bound ratios for make bench"),
    "busload": ("parablend.can.busload", "CAN bus load of the protocol (docs/protocol.md)"),
    "verify": ("parablend.verify.verify", "verify a recording against the reference and the invariants"),
    "compare": ("parablend.dev.compare", "our planner beside cubicpolytraj, trapveltraj, Ruckig and justblend"),
    "plot": ("parablend.dev.plot", "plot a per-tick CSV like the paper's Figs. 6-8"),
    "run": ("parablend.can.can_cli:main_run", "configure, stream and record a run over CAN"),
    "stream": ("parablend.can.can_cli:main_stream", "stream waypoints to the device over CAN"),
    "record": ("parablend.can.can_cli:main_record", "record the device's setpoints over CAN"),
    "status": ("parablend.can.status_cli", "one screen of a device's state, held position, configuration"),
}


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: python -m parablend <command> [args]\n\ncommands:")
        for name, (_, text) in COMMANDS.items():
            print(f"  {name:<8} {text}")
        return EXIT_OK if argv else EXIT_USAGE
    name = argv.pop(0)
    if name not in COMMANDS:
        print(f"parablend: unknown command '{name}' (try --help)", file=sys.stderr)
        return EXIT_USAGE
    module_name, _, func = COMMANDS[name][0].partition(":")
    module = importlib.import_module(module_name)
    return getattr(module, func or "main")(argv)


if __name__ == "__main__":
    sys.exit(main())
