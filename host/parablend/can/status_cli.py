"""``parablend status [bus]``: one screen of what a device says about itself.

    parablend status [-i IFACE -c CHANNEL] [--base 0x100] [--timeout S]

Sends CONTROL REPORT (any state, no session: it changes nothing on the
device, app.h C18) and prints its answer: state and fault, the stream's
flags and Seqs, where the device holds the joints, the active configuration,
the counters (rejects, late ticks, RX overflows, saturated ticks, deadline
misses and wake-up latency of the last timer-mode stream) and the protocol
version. Exit status 0, or 4 (EXIT_SILENT) when no device answers with its
whole REPORT within ``--timeout`` (1 s), 3 without a bus.
"""
import argparse
import logging
import sys

import can.cli

from ..exits import EXIT_OK
from . import proto
from .link import FAULT_NAMES, SEQ_NONE, Link, LinkError, base_arg, open_bus
from .session import format_q_deg

ITEM = proto.choice_codes("REPORT", "Item")


def _seq(x):
    return "none" if x == SEQ_NONE else str(x)


def render(st, base, channel):
    """The screen (a list of lines) of a DeviceStatus with a whole REPORT."""
    r = st.report
    g = {k: v for i in (ITEM["RATIO"], ITEM["RATE_HZ"], ITEM["MIN_RAMP_TICKS"], ITEM["HB_TIMEOUT_MS"],
                        ITEM["TELEMETRY_EVERY"]) for k, v in r[i].items()}
    committed = int(r[ITEM["RATE_HZ"]]["Valid"])
    held = st.held
    tm = st.timing
    lines = [
        f"device   base 0x{base:03X} on {channel}, protocol version {proto.PROTO_VERSION}",
        f"state    {st.state_name}, fault {FAULT_NAMES.get(st.fault, st.fault)}; lockstep {st.lockstep}, "
        f"end of stream {st.end_of_stream}, starved {st.starved}, saturated {st.saturated}",
        f"stream   last Seq {_seq(st.last_seq)}, reached Seq {_seq(st.reached_seq)}, tick {st.tick}, "
        f"free slots {st.free_slots}",
        "held     " + (f"({format_q_deg(held)}) deg" if held else
                       "no position yet (no setpoints since boot: any start point is taken)"),
        f"config   {'committed' if committed else 'not committed (defaults)'}: rate {int(g['RateHz'])} Hz, "
        f"ratio {g['Ratio']:.7g} (binary32), min ramp {int(g['MinRampTicks'])} ticks, heartbeat timeout "
        f"{int(g['HbTimeoutMs'])} ms{' (off)' if not int(g['HbTimeoutMs']) else ''}, "
        f"setpoints every {int(g['TelemetryEvery'])} tick(s)",
        "         joint      vmax deg/s   amax deg/s^2   jmax deg/s^3     qmin deg     qmax deg",
    ]
    for j in range(1, proto.JOINTS + 1):
        v = [r[ITEM[f"{n}{j}"]][f"{n.capitalize()}{j}"] for n in ("VMAX", "AMAX", "JMAX", "QMIN", "QMAX")]
        lines.append(f"         {j:5d} {v[0]:14.6g} {v[1]:14.6g} {v[2]:14.6g} {v[3]:12.4f} {v[4]:12.4f}")
    lines.append(f"counters rejects {st.reject_count} (mod 256), late ticks {st.late_ticks}, RX overflows "
                 f"{st.rx_overflows}, saturated ticks {st.sat_ticks}, deadline misses "
                 f"{tm.get('MissedTicks', 0)} (wake-up latency worst {tm.get('WorstLatencyUs', 0)} us, "
                 f"mean {tm.get('MeanLatencyUs', 0)} us)")
    return lines


def _parser():
    p = argparse.ArgumentParser(prog="parablend status", description=__doc__.split("\n\n")[2])
    p.add_argument("--base", type=base_arg, default=proto.DBC_BASE,
                   help=f"the controller's base identifier (0x{proto.DBC_BASE:03X})")
    p.add_argument("--timeout", type=float, default=1.0,
                   help="seconds to wait for the whole answer (1)")
    can.cli.add_bus_arguments(p)
    return p


def main(argv):
    logging.getLogger("can").addHandler(logging.NullHandler())
    logging.getLogger("can").propagate = False
    args = _parser().parse_args(argv)
    try:
        bus = open_bus(args)
        try:
            link = Link(bus, args.base)
            try:
                st = link.read_report(args.timeout)
                # TIMING and PROGRESS are queued before the REPORT frames (C12, C18).
                link.drain(0.0)
            finally:
                link.close()
        finally:
            bus.shutdown()
    except LinkError as e:
        print(f"parablend status: {e}", file=sys.stderr)
        return e.status
    channel = getattr(args, "channel", None) or getattr(bus, "channel_info", "the bus")
    print("\n".join(render(st, args.base, channel)))
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
