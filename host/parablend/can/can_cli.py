"""``parablend run | stream | record``: the host tool on a CAN bus.

    parablend run WAYPOINTS.csv -o RECORDING.csv [limits] [--lockstep] [bus]
    parablend stream WAYPOINTS.csv [limits] [--lockstep] [bus]
    parablend record -o RECORDING.csv [--rate HZ] [bus]

``run`` configures the device, streams the waypoints under credit flow
control (session.py), records every setpoint (recording.py) and stops when
the device reports FINISHED. ``stream`` and ``record`` are its two halves, for
two processes on one bus (start ``record`` first: it learns the start point
and the rate from the host frames it sees).

Bus options are python-can's own (``-i/--interface``, ``-c/--channel``,
``-b/--bitrate``, ``--fd``, ...; ``can.cli.add_bus_arguments``); without them
python-can's configuration applies (CAN_INTERFACE, CAN_CHANNEL, ~/.canrc).
``--log FILE.log`` keeps every frame of the controller's block, both
directions, in candump format (python-can's Logger), for canplayer and
``cantools decode``.

The recording is the planner's CSV (``t,q1..q4,v1..v4,a1..a4``; t = 0 is the
start at rest), at the protocol's resolution. Exit status: 0 done (every
waypoint reached), 1 error (bad input, a REJECT, a device fault, a gap in
the ticks: one line on stderr), 2 usage, 3 no bus, 4 device silent, 5 the
stream ended before its last waypoint (a STOP from another host, a lost
waypoint, the device rebooted or reset; the line says how many waypoints
ran), 130 interrupted. Frames of other nodes on the bus (undecodable ones
too) are counted and named in the summary line, not fatal.
"""
import argparse
import contextlib
import logging
import math
import os
import signal
import sys
import time

import can
import can.cli

from . import proto
from ..exits import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_SILENT
from ..io.waypoint_csv import InputError, read_waypoint_lists
from .link import FAULT_NAMES, STATE_CODES as S, Link, LinkError, base_arg, open_bus
from .recording import Recorder
from .session import Interrupted, Session, format_q_deg


def _list(text):
    vals = []
    for item in text.split(","):
        try:
            x = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: '{item}'") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"not a finite number: '{item}'")
        vals.append(x)
    if len(vals) not in (1, proto.JOINTS):
        raise argparse.ArgumentTypeError(f"give 1 or {proto.JOINTS} values: '{text}'")
    return vals if len(vals) > 1 else vals[0]


def _parser(cmd):
    p = argparse.ArgumentParser(prog=f"parablend {cmd}", description=__doc__.split("\n\n")[1]
                                if cmd == "run" else None,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    if cmd in ("run", "stream"):
        p.add_argument("waypoints", metavar="WAYPOINTS.csv",
                       help="header q1..q4 [,speed]; the first row is the start")
        g = p.add_argument_group("configuration sent to the device (docs/protocol.md CONFIG)")
        g.add_argument("--vmax", type=_list, default=10.0, help="deg/s, one or four values (10)")
        g.add_argument("--amax", type=_list, default=20.0, help="deg/s^2 (20)")
        g.add_argument("--jmax", type=_list, default=0.0, help="deg/s^3, 0 = none (0)")
        g.add_argument("--qmin", type=_list, default=-180.0, help="deg (-180)")
        g.add_argument("--qmax", type=_list, default=180.0, help="deg (180)")
        g.add_argument("--ratio", type=float, default=0.8, help="r of the transitions (0.8)")
        g.add_argument("--rate", type=int, default=1000, help="servo rate, Hz (1000)")
        g.add_argument("--min-ramp-ticks", type=int, default=4, help="(4)")
        g.add_argument("--hb-timeout-ms", type=int, default=1000,
                       help="device faults without a heartbeat for this long; 0 = off (1000)")
        p.add_argument("--lockstep", action="store_true",
                       help="the device ticks on this tool's SYNC frames (deterministic)")
        p.add_argument("--reset", action="store_true",
                       help="send FAULT_RESET first if the device is FAULTED")
        p.add_argument("--from-held", action="store_true",
                       help="if the device holds the arm elsewhere than the first waypoint, "
                            "start there and move to it (default: an error naming both)")
    else:
        p.add_argument("--rate", type=int, default=None,
                       help="servo rate, Hz (default: the RateHz seen in the CONFIG frames)")
        p.add_argument("--wait", type=float, default=30.0,
                       help="seconds to wait for a stream to start (30)")
    if cmd in ("run", "record"):
        p.add_argument("-o", "--output", required=True, metavar="RECORDING.csv")
    p.add_argument("--base", type=base_arg, default=proto.DBC_BASE,
                   help=f"the controller's base identifier (0x{proto.DBC_BASE:03X})")
    p.add_argument("--log", metavar="FILE.log", help="also keep the raw frames (candump format)")
    p.add_argument("--timeout", type=float, default=2.0,
                   help="seconds of device silence that end the run with an error (2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    can.cli.add_bus_arguments(p)
    return p


class Progress:
    """A one-line progress bar on stderr when it is a terminal; otherwise one
    plain line every 5 s (CI logs), and nothing with --no-progress."""

    def __init__(self, total, enabled):
        self.total = max(1, total)
        self.enabled = enabled
        self.tty = enabled and sys.stderr.isatty()
        self.next_t = 0.0
        self.t0 = time.monotonic()
        self.shown = False

    def __call__(self, session):
        if not self.enabled:
            return
        now = time.monotonic()
        if now < self.next_t:
            return
        self.next_t = now + (0.2 if self.tty else 5.0)
        st = session.link.status
        done = min(st.reached_count, self.total)
        frac = done / self.total
        text = (f"{done}/{self.total} waypoints, {session.rec.ticks} ticks, "
                f"{now - self.t0:.1f} s, {st.state_name}")
        if self.tty:
            bar = "#" * int(30 * frac)
            sys.stderr.write(f"\r[{bar:<30}] {100 * frac:3.0f}% {text} \033[K")
            self.shown = True
        else:
            sys.stderr.write(f"progress: {text}\n")
        sys.stderr.flush()

    def close(self):
        if self.shown:
            sys.stderr.write("\n")


def _config(args):
    return {"vmax": args.vmax, "amax": args.amax, "jmax": args.jmax, "qmin": args.qmin,
            "qmax": args.qmax, "ratio": args.ratio, "rate_hz": args.rate,
            "min_ramp_ticks": args.min_ramp_ticks, "hb_timeout_ms": args.hb_timeout_ms}


def _check_input(args):
    """The waypoints, checked before anything is sent: a file error, or a
    position outside the configured limits, never reaches the bus."""
    try:
        rows, speeds = read_waypoint_lists(args.waypoints)
    except InputError as e:
        raise LinkError(str(e)) from None
    if len(rows[0]) != proto.JOINTS:
        raise LinkError(f"{args.waypoints}: {len(rows[0])} joints; the protocol carries {proto.JOINTS}")
    lo = args.qmin if isinstance(args.qmin, list) else [args.qmin] * proto.JOINTS
    hi = args.qmax if isinstance(args.qmax, list) else [args.qmax] * proto.JOINTS
    for j in range(proto.JOINTS):
        q_sig = proto.signal("CONFIG", f"Qmin{j + 1}")   # Qmax has the same range
        if not (q_sig.minimum <= lo[j] < hi[j] <= q_sig.maximum):
            raise LinkError(f"--qmin/--qmax: joint {j + 1}: need {q_sig.minimum:.10g} <= qmin < qmax "
                            f"<= {q_sig.maximum:.10g}")
    speed_max = proto.signal("WAYPOINT", "Speed").maximum
    for k, (q, sp) in enumerate(zip(rows, speeds)):
        for j in range(proto.JOINTS):
            if not lo[j] <= q[j] <= hi[j]:
                raise LinkError(f"{args.waypoints}: waypoint {k} (row {k + 2}): q{j + 1} = {q[j]:g} "
                                f"outside [{lo[j]:g}, {hi[j]:g}]; nothing sent")
        if sp > speed_max:
            raise LinkError(f"{args.waypoints}: waypoint {k}: speed {sp:g} above the protocol's "
                            f"{speed_max:.10g}")
    return rows, speeds


def _summary(link, rec, session, t0, out):
    st = link.status
    rate = rec.rate_hz or 0
    expected = (session.busy + session.late_syncs) if session is not None else 0
    parts = [f"{rec.ticks} ticks", f"{rec.ticks / rate:.3f} s of motion" if rate else "",
             f"device LateTicks {st.late_ticks}", f"rejects {link.reject_frames - expected - link.foreign_rejects}",
             f"RX overflows {st.rx_overflows}"]
    tm = st.timing
    if tm:
        parts.append(f"deadline misses {tm.get('MissedTicks', 0)}, worst wake-up latency "
                     f"{tm.get('WorstLatencyUs', 0)} us")
    if session is not None and session.lockstep:
        parts.append(f"{session.syncs} SYNC ({session.busy} BUSY, {session.late_syncs} after the end)")
    if session is not None and session.eos_sends > 1:
        parts.append(f"END_STREAM sent {session.eos_sends} times")
    if link.foreign_frames:
        parts.append(f"{link.foreign_frames} frame(s) from another host seen"
                     + (f" (STOPs obeyed by the device: {len(link.foreign_stops)})"
                        if link.foreign_stops else ""))
    if link.foreign_rejects:
        parts.append(f"{link.foreign_rejects} frame(s) of another node refused by the device")
    if link.malformed:
        parts.append(f"{link.malformed} undecodable frame(s) ignored (first: {link.malformed_first})")
    parts.append(f"{time.monotonic() - t0:.2f} s wall")
    print(f"{out}: " + ", ".join(p for p in parts if p), file=sys.stderr)


def _check_output_dir(path):
    if not os.path.isdir(os.path.dirname(os.path.abspath(path))):
        raise LinkError(f"{path}: no such directory")


@contextlib.contextmanager
def _linked(args, rec):
    """The bus of the arguments, the --log writer, and a Link on them that
    feeds ``rec``; closed again whatever happens."""
    bus = open_bus(args)
    writer = None
    try:
        if args.log is not None:
            try:
                writer = can.Logger(args.log)
            except (OSError, ValueError) as e:
                raise LinkError(f"--log {args.log}: {e}") from None
        link = Link(bus, args.base, logger=writer.on_message_received if writer else None)
        link.host_sink = rec.observe_host
        link.setpoint_sink = rec
        try:
            yield link
        finally:
            link.close()
    finally:
        if writer is not None:
            writer.stop()
        bus.shutdown()


def _write_recording(rec, path, failure):
    """Writes the recording; a saturated value is a failure (the first one
    found stands). Returns the failure."""
    _, sat = rec.write_csv(path)
    if sat and failure is None:
        tick, joint = sat[0]
        failure = LinkError(f"{len(sat)} saturated setpoint value(s), first at tick {tick} "
                            f"joint {joint}")
    return failure


def run_stream(args, cmd):
    t0 = time.monotonic()
    rows, speeds = _check_input(args)
    if cmd == "run":
        _check_output_dir(args.output)
    cfg = _config(args)
    rec = Recorder(args.base, rate_hz=args.rate, keep=(cmd == "run"))
    with _linked(args, rec) as link:
        progress = Progress(len(rows) - 1, not args.no_progress)
        hb = min(0.1, args.hb_timeout_ms / 4000.0) if args.hb_timeout_ms else 0.1
        s = Session(link, rows, speeds, rec, lockstep=args.lockstep, hb_period_s=hb,
                    silence_s=args.timeout, progress=progress)
        failure = None
        # Ctrl-C only counts (Session checks it between frames): an exception
        # raised in the middle of a receive would lose the frame just read.
        old_handler = signal.signal(signal.SIGINT, s.on_sigint)
        try:
            s.connect(args.timeout, reset=args.reset)
            held = s.start_from_held(args.from_held, args.timeout, args.waypoints)
            if held is not None:
                progress.total = len(s.rows) - 1   # the move from the held position counts
                print(f"parablend {cmd}: the device holds the joints at ({format_q_deg(held)}): "
                      "the stream starts there (verify against the waypoints with that row first)",
                      file=sys.stderr)
            s.configure(cfg, args.timeout)
            s.open_and_preload(args.timeout)
            s.run(args.timeout)
        except Interrupted:
            progress.close()
            print(f"parablend {cmd}: interrupted: controlled stop (Ctrl-C again: quick stop)",
                  file=sys.stderr)
            s.stop_gently()
            failure = LinkError("interrupted" + (f"; {rec.error}" if rec.error else ""), EXIT_INTERRUPTED)
        except LinkError as e:
            failure = e
            if e.status != EXIT_SILENT:
                s.stop_gently()
        finally:
            signal.signal(signal.SIGINT, old_handler)
        progress.close()
        if cmd == "run" and (failure is None or rec.ticks > 0):
            failure = _write_recording(rec, args.output, failure)
        if s.started:
            _summary(link, rec, s, t0, args.output if cmd == "run" else f"parablend {cmd}")
        if failure is not None:
            if cmd == "run" and rec.ticks > 0:
                failure = LinkError(f"{failure} (the {rec.ticks} ticks before it are in "
                                    f"{args.output})", failure.status)
            raise failure
        return EXIT_OK


def run_record(args):
    t0 = time.monotonic()
    _check_output_dir(args.output)
    rec = Recorder(args.base, rate_hz=args.rate)
    with _linked(args, rec) as link:
        started = False
        end = time.monotonic() + args.wait
        failure = None
        try:
            while True:
                link.drain(0.05)
                st = link.status
                if rec.error is not None:
                    failure = rec.error
                if not started:
                    if rec.ticks > 0 or st.state in (S["RUNNING"], S["STOPPING"]):
                        started = True
                        link.last_rx = time.monotonic()
                    elif time.monotonic() > end:
                        raise LinkError(f"no stream started within {args.wait:g} s", EXIT_SILENT)
                    continue
                if st.state == S["FAULTED"]:
                    failure = LinkError(f"device faulted: {FAULT_NAMES.get(st.fault, st.fault)}")
                    break
                if st.state == S["FINISHED"] and st.tick > 0 and rec.ticks >= st.tick:
                    break
                if failure is not None and st.state not in (S["RUNNING"], S["STOPPING"]):
                    break
                if time.monotonic() - (link.last_rx or 0) > args.timeout:
                    failure = failure or LinkError(f"device silent for {args.timeout:g} s", EXIT_SILENT)
                    break
        except KeyboardInterrupt:
            failure = LinkError("interrupted", EXIT_INTERRUPTED)
        if rec.ticks > 0 or failure is None:
            failure = _write_recording(rec, args.output, failure)
        if started:
            _summary(link, rec, None, t0, args.output)
        if failure is not None:
            raise failure
        return EXIT_OK


def main(argv, cmd):
    # python-can logs what it then raises; the raised error is reported in
    # one line below, so its log records go nowhere.
    logging.getLogger("can").addHandler(logging.NullHandler())
    logging.getLogger("can").propagate = False
    p = _parser(cmd)
    args = p.parse_args(argv)
    try:
        return run_record(args) if cmd == "record" else run_stream(args, cmd)
    except LinkError as e:
        print(f"parablend {cmd}: {e}", file=sys.stderr)
        return e.status
    except OSError as e:
        print(f"parablend {cmd}: {e.filename + ': ' if e.filename else ''}{e.strerror or e}",
              file=sys.stderr)
        return EXIT_ERROR


def main_run(argv):
    return main(argv, "run")


def main_stream(argv):
    return main(argv, "stream")


def main_record(argv):
    return main(argv, "record")
