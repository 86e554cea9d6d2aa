"""``python -m parablend plan``: plans a waypoint CSV with the numpy reference
(parablend.reference) and prints one CSV row per servo tick.

Same interface and output format as the C tool build/host/parablend-plan::

    python -m parablend plan [--vmax V|V1,..,VN] [--amax ..] [--jmax ..]
        [--ratio R] [--rate HZ] [--min-ramp-ticks N] [--tolerance DEG] [-o OUT] WAYPOINTS.csv

Input: the waypoint CSV of docs/csv.md (host/parablend/waypoint_csv.py):
a header naming the columns q1..qN (N is the number of q columns; the C
tool is built for N = 4) and optionally ``speed`` (deg/s, empty = none); one
row per waypoint, the first row is the start; ``-`` is stdin. Output: header
``t,q1..qN,v1..vN,a1..aN`` and one row per tick from t = 0 (the start, at
rest) to the tick the last waypoint is reached; t is tick / rate with 9
decimals, values are printed with %.17g. The ticks are written segment by
segment (reference.plan_stream): memory holds the waypoints, not the ticks.

Errors: one line on stderr naming the problem (file:line and column for the
CSV), exit status 2 for usage, bad options and limits out of the ranges of
pb_config_check, 1 for the input, the planner and the output; nothing is
written to stdout (or OUT) on any error but a failed write.
"""
import contextlib
import math
import os
import sys

from ..exits import EXIT_ERROR, EXIT_OK, EXIT_USAGE
from ..io.outfile import open_output, resolve
from ..io.waypoint_csv import InputError, parse_number, read_waypoint_arrays
from . import PlanError, plan_stream
from .config import make_config
from .tolerance import plan_tolerance

__all__ = ["main", "run"]

PROG = "parablend plan"
DEFAULTS = {"vmax": "10", "amax": "20", "jmax": "0"}

USAGE = (
    f"usage: {PROG} [--vmax V[,V..]] [--amax A[,..]] [--jmax J[,..]] [--ratio R]\n"
    "       [--rate HZ] [--min-ramp-ticks N] [--tolerance DEG] [-o OUT.csv] WAYPOINTS.csv\n"
    "  limits are deg/s, deg/s^2, deg/s^3: one value for every joint or one per joint;\n"
    "  defaults: vmax 10, amax 20, jmax 0 (none), ratio 0.8, rate 1000, min-ramp-ticks 4,\n"
    "  tolerance 0 (every waypoint exact; DEG > 0: passed within DEG of the polyline)\n"
)


class UsageError(Exception):
    """Bad command line: exit status 2."""


def parse_list(opt, text):
    """``V`` or ``V1,..,VN`` -> list of floats (the count is checked later)."""
    vals = []
    for item in text.split(","):
        item = item.strip(" \t")
        x = parse_number(item)
        if x is None:
            raise UsageError(f"{opt}: not a number: '{item}'")
        vals.append(x)
    return vals


def parse_args(argv):
    opts = {"vmax": None, "amax": None, "jmax": None, "ratio": 0.8, "rate": 1000,
            "min_ramp_ticks": 4, "tolerance": 0.0, "output": None, "path": None}
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("-h", "--help"):
            return None
        if a.startswith("-") and a != "-":
            if i + 1 >= len(argv):
                raise UsageError(f"option {a} needs a value")
            v = argv[i + 1]
            i += 2
            if a in ("--vmax", "--amax", "--jmax"):
                opts[a[2:]] = (a, parse_list(a, v))
            elif a == "--ratio":
                x = parse_number(v.strip(" \t"))
                if x is None:
                    raise UsageError(f"--ratio: not a number: '{v}'")
                opts["ratio"] = x
            elif a == "--tolerance":
                x = parse_number(v.strip(" \t"))
                if x is None or not (math.isfinite(x) and x >= 0):
                    raise UsageError(f"--tolerance: need a number >= 0 (deg): '{v}'")
                opts["tolerance"] = x
            elif a in ("--rate", "--min-ramp-ticks"):
                x = parse_number(v.strip(" \t"))
                if x is None or x < 0 or x > 1e6 or math.floor(x) != x:
                    raise UsageError(f"{a}: not a whole number: '{v}'")
                opts["rate" if a == "--rate" else "min_ramp_ticks"] = int(x)
            elif a in ("-o", "--output"):
                opts["output"] = v
            else:
                raise UsageError(f"unknown option {a}\n{USAGE.rstrip()}")
        else:
            if opts["path"] is not None:
                raise UsageError(f"more than one input file: '{a}'")
            opts["path"] = a
            i += 1
    if opts["path"] is None:
        raise UsageError(USAGE.rstrip())
    return opts


def _limits(opts, n):
    out = {}
    for key in ("vmax", "amax", "jmax"):
        if opts[key] is None:
            out[key] = float(DEFAULTS[key])
            continue
        opt, vals = opts[key]
        if len(vals) not in (1, n):
            raise UsageError(f"{opt}: expected 1 or {n} values")
        out[key] = vals[0] if len(vals) == 1 else vals
    return out


def _limits_or_usage(opts, n, pad=False):
    """The one limits check (reference.config.make_config, the ranges of
    pb_config_check): a bad value is a usage error, exit status 2. ``pad``:
    before the header is read, shorter lists are repeated to ``n`` values."""
    if pad:
        opts = {**opts, **{k: (opts[k][0], [opts[k][1][i % len(opts[k][1])] for i in range(n)])
                           for k in DEFAULTS if opts[k]}}
    lim = _limits(opts, n)
    try:
        make_config(n, lim["vmax"], lim["amax"], lim["jmax"], opts["ratio"], opts["rate"],
                    opts["min_ramp_ticks"])
    except ValueError as e:
        raise UsageError(f"invalid limits: {e}") from None
    return lim


def _row_format(n):
    return "%.9f," + ",".join(["%.17g"] * (3 * n)) + "\n"


def write_ticks(f, blocks, n, rate):
    """Writes the header and every tick of the ``(q, v, a)`` blocks."""
    f.write("t," + ",".join(f"{p}{j}" for p in "qva" for j in range(1, n + 1)) + "\n")
    fmt, tick, rate = _row_format(n), 0, float(rate)
    for q, v, a in blocks:
        rows = []
        for row in zip(q.tolist(), v.tolist(), a.tolist()):
            rows.append(fmt % (tick / rate, *row[0], *row[1], *row[2]))
            tick += 1
        f.write("".join(rows))


def _plan(opts, lim, q, speeds, ticks):
    if opts["tolerance"] > 0:
        return _plan_tolerance(opts, lim, q, speeds, ticks)
    return plan_stream(q, speeds, vmax=lim["vmax"], amax=lim["amax"], jmax=lim["jmax"],
                       ratio=opts["ratio"], rate_hz=opts["rate"],
                       min_ramp_ticks=opts["min_ramp_ticks"], ticks=ticks)


def _plan_tolerance(opts, lim, q, speeds, ticks):
    """reference.tolerance's trajectory as plan_stream's blocks: the start
    row, then every other tick in one block (``ticks=False``: planned, the
    tick count of the whole)."""
    cfg = make_config(q.shape[1], lim["vmax"], lim["amax"], lim["jmax"], opts["ratio"], opts["rate"],
                      opts["min_ramp_ticks"])
    traj = plan_tolerance(q, cfg, opts["tolerance"], speeds)
    if not ticks:
        return [len(traj.t) - 1]
    return [(traj.q[:1], traj.v[:1], traj.a[:1]), (traj.q[1:], traj.v[1:], traj.a[1:])]


@contextlib.contextmanager
def _planning_errors(path):
    """The planner's exceptions as one-line input errors."""
    try:
        yield
    except InputError:
        raise  # a ValueError too, already one line
    except PlanError as e:
        raise InputError(f"planner: internal planner error: {e}") from None
    except ValueError as e:
        raise InputError(f"{path}: {e}") from None


def run(argv):
    """Parses, plans and writes; returns the exit status.

    Streams (``plan_stream``): the waypoints are held, the ticks are written
    segment by segment. To keep "an error gives no output", a regular -o file
    is written through a temporary file (outfile.open_output); stdout, a FIFO
    or a device cannot be taken back, so the plan is checked in full first
    (planning only, no ticks), as the C tool does.
    """
    opts = parse_args(argv)
    if opts is None:
        sys.stdout.write(USAGE)
        return EXIT_OK
    # The limits are checked before the file is read, as the C tool does; the
    # count of values per joint once the header is known.
    given = [len(opts[k][1]) for k in DEFAULTS if opts[k]]
    _limits_or_usage(opts, max(given, default=1), pad=True)
    path = opts["path"]
    q, speeds = read_waypoint_arrays(path)
    n = q.shape[1]
    lim = _limits_or_usage(opts, n)
    out_path = opts["output"]
    try:
        atomic = out_path is not None and resolve(out_path)[1]
    except OSError as e:  # a loop of links, say
        raise InputError(f"{out_path}: cannot write: {e.strerror or e}") from None
    with _planning_errors(path):
        if not atomic:
            for _ in _plan(opts, lim, q, speeds, ticks=False):
                pass
        blocks = _plan(opts, lim, q, speeds, ticks=True)
        if out_path is None:
            try:
                write_ticks(sys.stdout, blocks, n, opts["rate"])
                sys.stdout.flush()
            except OSError as e:
                _drop_stdout()
                raise InputError(f"stdout: write error: {e.strerror or e}") from None
            return EXIT_OK
        try:
            with open_output(out_path) as f:
                write_ticks(f, blocks, n, opts["rate"])
        except OSError as e:
            raise InputError(f"{out_path}: cannot write: {e.strerror or e}") from None
    return EXIT_OK


def _drop_stdout():
    """After a failed write to stdout, what is still buffered would fail
    again at exit with a traceback: point stdout at the null device."""
    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError, AttributeError):
        return  # not a file (pytest's capture): nothing flushes at exit
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    os.close(null)


def main(argv=None):
    """Entry point of ``python -m parablend plan``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return run(argv)
    except UsageError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return EXIT_USAGE
    except InputError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
