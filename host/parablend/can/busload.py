"""``python -m parablend busload``: CAN bus load of the protocol, from the DBC.

    python -m parablend busload [--rate HZ] [--bitrate BIT_S] [--waypoints N]
                                [--every N] [--dbc PATH]

Worst-case bit stuffing on a classic CAN bus with 11-bit identifiers: a data
frame with n data bytes has 47 + 8n bits (SOF, identifier, RTR, IDE, r0, DLC,
data, CRC, CRC delimiter, ACK slot and delimiter, EOF, and the 3-bit
interframe space), of which the 34 + 8n bits from SOF to the end of the CRC
are stuffed: at worst one stuff bit after the first 5 equal bits and then
after every 4 more, i.e. floor((34 + 8n - 1) / 4) stuff bits. An 8-byte frame
is 111 bits unstuffed and 135 bits at worst.

The setpoint stream (the SETPOINT_* messages, one frame each per tick) is
counted from the DBC; the other periodic frames from their GenMsgCycleTime
(their longest interval); with ``--every N`` (CONFIG TELEMETRY_EVERY, app.h
C19) the setpoints of every Nth tick only, and how many such devices one
bus carries in timer mode. For comparison: CANopen cyclic synchronous
position (CSP) with one RPDO (controlword + target position, 6 bytes) and one
TPDO (statusword + position actual value, 6 bytes) per axis and a SYNC
(0 bytes) per tick.
"""
import argparse
import sys

from ..exits import EXIT_OK
from . import proto

SETPOINT_PREFIX = "SETPOINT_"
WAYPOINT_PARTS = 3


def frame_bits(n_bytes, stuffed=True):
    """Bits on the bus of one 11-bit-identifier data frame with n data bytes,
    interframe space included; worst-case stuffing if `stuffed`."""
    if not 0 <= n_bytes <= 8:
        raise ValueError(f"classic CAN carries 0..8 data bytes, not {n_bytes}")
    bits = 47 + 8 * n_bytes
    if stuffed:
        bits += (34 + 8 * n_bytes - 1) // 4
    return bits


def canopen_csp(axes=4, rate_hz=1000.0, bitrate=1e6, rpdo_bytes=6, tpdo_bytes=6, sync_bytes=0):
    """Load of CANopen CSP: (bits per tick, fraction of the bus)."""
    bits = axes * (frame_bits(rpdo_bytes) + frame_bits(tpdo_bytes)) + frame_bits(sync_bytes)
    return bits, bits * rate_hz / bitrate


def compute(rate_hz=1000.0, bitrate=1e6, waypoints_per_s=100.0, db=None, every=1):
    """All the figures, as a dict (see main() for what they mean); ``every``:
    setpoints every that many ticks (the rest of the traffic unchanged)."""
    db = db or proto.load()
    sp = [m for m in db.messages if m.name.startswith(SETPOINT_PREFIX)]
    if not sp:
        raise ValueError("the DBC has no SETPOINT_* messages")
    sp_bits = sum(frame_bits(m.length) for m in sp)
    sp_bits_plain = sum(frame_bits(m.length, stuffed=False) for m in sp)
    periodic = []
    for m in db.messages:
        if m.name.startswith(SETPOINT_PREFIX) or not m.cycle_time:
            continue
        bits = frame_bits(m.length)
        periodic.append((m.name, m.length, m.cycle_time, bits, bits * 1000.0 / m.cycle_time / bitrate))
    sync = db.get_message_by_name("SYNC")
    sync_bits = frame_bits(sync.length)
    wp = db.get_message_by_name("WAYPOINT")
    wp_bits = WAYPOINT_PARTS * frame_bits(wp.length)
    sp_load = sp_bits * rate_hz / every / bitrate
    per_load = sum(p[4] for p in periodic)
    sync_load = sync_bits * rate_hz / bitrate
    # Lockstep: every tick's answer ends with a PROGRESS (app.h C12), which
    # replaces the periodic one.
    prog = db.get_message_by_name("PROGRESS")
    prog_bits = frame_bits(prog.length)
    prog_periodic = sum(p[4] for p in periodic if p[0] == "PROGRESS")
    sync_load += prog_bits * rate_hz / bitrate - prog_periodic
    csp_bits, csp_load = canopen_csp(proto.JOINTS, rate_hz, bitrate)
    timer = sp_load + per_load
    lockstep = timer + sync_load
    return {
        "rate_hz": rate_hz, "bitrate": bitrate,
        "setpoint_frames": len(sp), "setpoint_bytes": [m.length for m in sp],
        "setpoint_bits_per_tick": sp_bits, "setpoint_bits_unstuffed": sp_bits_plain,
        "setpoint_load": sp_load,
        "frames_per_s": len(sp) * rate_hz / every, "every": every,
        "devices_per_bus": int(1.0 // timer),
        "max_frames_per_s_8byte": bitrate / frame_bits(8),
        "periodic": periodic, "periodic_load": per_load,
        "sync_bits": sync_bits, "sync_load": sync_load,
        "timer_load": timer, "lockstep_load": lockstep,
        "waypoint_bits": wp_bits, "waypoints_per_s": waypoints_per_s,
        "waypoint_load": waypoints_per_s * wp_bits / bitrate,
        "max_waypoints_per_s": max(0.0, 1.0 - lockstep) * bitrate / wp_bits,
        "csp_bits_per_tick": csp_bits, "csp_load": csp_load,
    }


def format_report(r):
    pct = lambda x: f"{100.0 * x:.2f} %"
    lines = [
        f"parablend CAN bus load: {r['rate_hz']:g} Hz servo rate, {r['bitrate']:g} bit/s classic CAN, "
        "11-bit ids, worst-case bit stuffing",
        f"  one frame with n data bytes: 47 + 8n bits, worst case + floor((34 + 8n - 1)/4): "
        f"8 bytes = {frame_bits(8, False)} / {frame_bits(8)} bits "
        f"(at most {r['max_frames_per_s_8byte']:.0f} such frames/s)",
        f"  setpoints: {r['setpoint_frames']} frames/tick "
        f"({' + '.join(str(n) for n in r['setpoint_bytes'])} bytes) = {r['setpoint_bits_per_tick']} bits/tick "
        f"({r['setpoint_bits_unstuffed']} unstuffed), {r['frames_per_s']:.0f} frames/s: "
        f"{pct(r['setpoint_load'])}",
    ]
    for name, n, cyc, bits, load in r["periodic"]:
        lines.append(f"  + {name} at least every {cyc} ms ({n} bytes, {bits} bits): {pct(load)}")
    lines += [
        f"  = periodic traffic, timer mode: {pct(r['timer_load'])}"
        + (f" (setpoints every {r['every']} ticks)" if r["every"] != 1 else "")
        + f": {r['devices_per_bus']} such device(s) on one bus",
        f"  + SYNC and PROGRESS every tick in lockstep mode ({proto.load().get_message_by_name('SYNC').length} + 8 bytes, {r['sync_bits']} + "
        f"{frame_bits(8)} bits, less the periodic PROGRESS): {pct(r['sync_load'])}"
        f" -> {pct(r['lockstep_load'])}",
        f"  waypoints: {WAYPOINT_PARTS} frames = {r['waypoint_bits']} bits each; "
        f"{r['waypoints_per_s']:g}/s take {pct(r['waypoint_load'])}; the rest of the bus "
        f"(lockstep) carries up to {r['max_waypoints_per_s']:.0f} waypoints/s",
        f"CANopen CSP for {proto.JOINTS} axes: per tick {proto.JOINTS} RPDO (6 bytes, {frame_bits(6)} bits)"
        f" + {proto.JOINTS} TPDO (6 bytes, {frame_bits(6)} bits) + SYNC (0 bytes, {frame_bits(0)} bits)"
        f" = {r['csp_bits_per_tick']} bits: {pct(r['csp_load'])}",
    ]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="parablend busload", description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=1000.0, help="servo rate in Hz (default 1000)")
    ap.add_argument("--bitrate", type=float, default=1e6, help="bus bit rate (default 1000000)")
    ap.add_argument("--waypoints", type=float, default=100.0,
                    help="waypoints per second to show the load of (default 100)")
    ap.add_argument("--every", type=int, default=1,
                    help="setpoints every N ticks (CONFIG TELEMETRY_EVERY, default 1)")
    ap.add_argument("--dbc", default=None, help=f"DBC file (default {proto.DBC_PATH})")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    every_sig = proto.signal("CONFIG", "TelemetryEvery")
    if args.rate <= 0 or args.bitrate <= 0 or args.waypoints < 0:
        ap.error("--rate and --bitrate must be > 0, --waypoints >= 0")
    if not every_sig.minimum <= args.every <= every_sig.maximum:
        ap.error(f"--every: {every_sig.minimum:g}..{every_sig.maximum:g} (the DBC's TelemetryEvery)")
    db = proto.load(args.dbc) if args.dbc else None
    print(format_report(compute(args.rate, args.bitrate, args.waypoints, db, args.every)))
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
