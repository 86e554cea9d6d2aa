"""The parablend CAN protocol on the host side, through cantools.

protocol/parablend.dbc is the single source of truth (docs/protocol.md): this
module only adds what a DBC cannot say, the same things as the firmware's
firmware/proto/pb_proto.c:

- identifiers for a run-time base (the DBC is written with base 0x100; a
  controller with base B uses ``dbc_id - 0x100 + B``);
- the saturating setpoint encoder (out of range -> range end, Sat = 1);
- the frames of one waypoint (three parts, the same Seq in each) and of a
  whole configuration (one item per frame, then COMMIT).

Encoding is strict (cantools checks every value against the signal's range)
and rounds to nearest (Python's round(), half to even; the C codec rounds
half away from zero, so exact ties may differ by one LSB).
"""
import functools
import importlib.resources
import math
from pathlib import Path

import cantools

#: The DBC as package data: in git, parablend/can/parablend.dbc is a link to
#: protocol/parablend.dbc (the one copy, which tools/gen-codec.sh and the C
#: side read); a wheel build stores the file itself (pyproject
#: package-data), so an installed package finds it beside this module.
DBC_RESOURCE = importlib.resources.files(__package__) / "parablend.dbc"
DBC_PATH = Path(str(DBC_RESOURCE))  # for tools that want a file name (cantools dump)
#: The base rule of docs/protocol.md (identifiers), which a DBC cannot say:
#: a block of ID_SPAN identifiers at a base that is a multiple of it.
ID_SPAN = 0x10
BASE_MIN, BASE_MAX = 0x010, 0x6F0
BASE_RESERVED = 0x080     # CANopen SYNC: never a base (docs/protocol.md)
#: Configuration items other than the per-joint limits, in the order
#: config_frames() sends them.
CONFIG_GLOBALS = ("Ratio", "RateHz", "MinRampTicks", "HbTimeoutMs", "TelemetryEvery")
CONFIG_PER_JOINT = ("Vmax", "Amax", "Jmax", "Qmin", "Qmax")


@functools.lru_cache(maxsize=None)
def load(path=None):
    """The cantools database of the protocol (strict DBC parsing): the
    package's DBC, read through importlib.resources, or the file ``path``."""
    if path is not None:
        return cantools.database.load_file(str(path), strict=True)
    return cantools.database.load_string(DBC_RESOURCE.read_text(encoding="utf-8"),
                                          database_format="dbc", strict=True)


# ---- what the DBC says, read from it once (issue 12, item 3: no frame
# offset, range, code or field width is typed again by hand) --------------

#: BA_ "ProtocolVersion" (also in VERSION, and PB_PROTO_VERSION in C).
PROTO_VERSION = int(load().dbc.attributes["ProtocolVersion"].value)
#: The DBC is written at the lowest identifier of its block.
DBC_BASE = min(m.frame_id for m in load().messages)
#: Identifier offset of every message (docs/protocol.md section 2).
OFFSETS = {m.name: m.frame_id - DBC_BASE for m in load().messages}
SETPOINTS = tuple(sorted((m.name for m in load().messages if m.name.startswith("SETPOINT_J")),
                         key=OFFSETS.get))
JOINTS = len(SETPOINTS)


def signal(message, name):
    """The cantools signal ``name`` of ``message`` (its minimum, maximum,
    scale, length, start bit, choices)."""
    return load().get_message_by_name(message).get_signal_by_name(name)


def modulus(message, name):
    """How an unsigned counter signal wraps: 2 ** its length (Seq 65536,
    TickTag 8, Counter 256)."""
    return 1 << signal(message, name).length


class RawField:
    """An unsigned signal read straight from a frame's bytes, without
    decoding the frame (every signal of the DBC is little-endian): for the
    fields the link and the recorder look at in every frame (Seq, Command,
    TickTag), where a cantools decode would cost too much."""

    def __init__(self, message, name):
        sig = signal(message, name)
        self.start, self.mask = sig.start, (1 << sig.length) - 1
        self.bytes = (sig.start + sig.length + 7) // 8   # the frame must hold these

    def __call__(self, data):
        """The raw value, or None when ``data`` is too short to hold it."""
        if len(data) < self.bytes:
            return None
        return (int.from_bytes(data[:self.bytes], "little") >> self.start) & self.mask


def base_ok(base):
    """True for an allowed base identifier (docs/protocol.md, identifiers)."""
    return (base % ID_SPAN == 0 and BASE_MIN <= base <= BASE_MAX and base != BASE_RESERVED)


def base_rule_text(base):
    """Why ``base`` is refused, in one line."""
    return (f"0x{base:03X} not allowed (a multiple of 0x{ID_SPAN:X} in "
            f"0x{BASE_MIN:03X}..0x{BASE_MAX:03X}, not 0x{BASE_RESERVED:03X})")


def _check_base(base):
    if not base_ok(base):
        raise ValueError(f"base {base_rule_text(base)}")


def frame_id(name, base=DBC_BASE):
    """CAN identifier of message `name` for a controller with this base."""
    _check_base(base)
    return load().get_message_by_name(name).frame_id - DBC_BASE + base


def message_for_id(can_id, base=DBC_BASE):
    """The cantools message of a received identifier, or None (outside the
    block, or a reserved offset)."""
    _check_base(base)
    if not base <= can_id < base + ID_SPAN:
        return None
    try:
        return load().get_message_by_frame_id(can_id - base + DBC_BASE)
    except KeyError:
        return None


def encode(name, signals, base=DBC_BASE):
    """(can_id, data) of message `name` with the physical signal values
    (multiplexed messages: the multiplexer and the signals of that part)."""
    msg = load().get_message_by_name(name)
    data = msg.encode(dict(signals), scaling=True, strict=True)
    return frame_id(name, base), bytes(data)


def decode(can_id, data, base=DBC_BASE):
    """(message name, {signal: physical value}) of a received frame. The length
    must be the message's exactly (the device rejects anything else too).
    Enumerated signals come back as numbers.

    Total: any frame raises KeyError (not a message of the block) or
    ValueError (not a valid frame of it), never anything else, so a caller
    that catches those two survives whatever is on the bus (issue 14: a
    WAYPOINT with Part 3 made cantools raise its DecodeError)."""
    msg = message_for_id(can_id, base)
    if msg is None:
        raise KeyError(f"0x{can_id:03X} is no parablend message for base 0x{base:03X}")
    if len(data) != msg.length:
        raise ValueError(f"{msg.name}: {len(data)} data bytes, expected {msg.length}")
    try:
        values = msg.decode(bytes(data), decode_choices=False, scaling=True)
    except Exception as e:   # cantools' DecodeError (unknown multiplexer value) and kin
        raise ValueError(f"{msg.name}: {e}") from None
    return msg.name, dict(values)


def _sat_raw(signal, x):
    """Raw value of a setpoint signal with saturation: (raw, saturated). A
    value whose rounded raw value does not fit the signal (beyond the range by
    more than half an LSB), or NaN, saturates."""
    lo = -(1 << (signal.length - 1))
    hi = (1 << (signal.length - 1)) - 1
    if math.isnan(x):
        return 0, True
    r = x / signal.scale
    if r >= hi + 0.5:
        return hi, True
    if r < lo - 0.5:
        return lo, True
    return min(hi, max(lo, round(r))), False


def encode_setpoint(joint, tick, q_deg, v_deg_s, a_deg_s2, base=DBC_BASE):
    """(can_id, data, sat) of SETPOINT_J<joint> (1..4) for one tick, with the
    firmware's saturation: a value that does not round into its signal's range
    (or NaN) is sent as the range end (NaN as 0) and Sat is set."""
    name = f"SETPOINT_J{joint}"
    msg = load().get_message_by_name(name)
    raw = {"TickTag": tick % modulus(name, "TickTag")}
    sat = False
    for sig_name, x in (("Pos", q_deg), ("Vel", v_deg_s), ("Acc", a_deg_s2)):
        raw[sig_name], s = _sat_raw(msg.get_signal_by_name(sig_name), float(x))
        sat = sat or s
    raw["Sat"] = int(sat)
    data = msg.encode(raw, scaling=False, strict=True)
    return frame_id(name, base), bytes(data), sat


def choice_codes(message, signal):
    """{name: code} of an enumerated signal's value table."""
    choices = load().get_message_by_name(message).get_signal_by_name(signal).choices
    return {str(v): k for k, v in choices.items()}


def waypoint_frames(seq, q_deg, speed_deg_s=0.0, base=DBC_BASE):
    """The three WAYPOINT frames [(can_id, data)] of one waypoint, in the
    order they must be sent."""
    if len(q_deg) != JOINTS:
        raise ValueError(f"{len(q_deg)} positions, the protocol carries {JOINTS}")
    q1, q2, q3, q4 = (float(x) for x in q_deg)
    return [
        encode("WAYPOINT", {"Part": 0, "Seq": seq, "Q1": q1, "Q2": q2}, base),
        encode("WAYPOINT", {"Part": 1, "Seq": seq, "Q3": q3, "Q4": q4}, base),
        encode("WAYPOINT", {"Part": 2, "Seq": seq, "Speed": float(speed_deg_s)}, base),
    ]


def _per_joint(values, name):
    vals = list(values) if hasattr(values, "__len__") else [values] * JOINTS
    if len(vals) == 1:
        vals *= JOINTS
    if len(vals) != JOINTS:
        raise ValueError(f"{name}: {len(vals)} values, expected 1 or {JOINTS}")
    return [float(v) for v in vals]


def config_frames(vmax, amax, jmax=0.0, qmin=-180.0, qmax=180.0, ratio=0.8, rate_hz=1000,
                  min_ramp_ticks=4, hb_timeout_ms=0, base=DBC_BASE, session=0, telemetry_every=1):
    """The CONFIG frames [(can_id, data)] of a whole configuration, ending with
    COMMIT, which binds the device to ``session`` (the token this host then
    sends in CONTROL and SYNC, app.h C14). Limits are one value for all
    joints or one per joint. Every item is sent, TelemetryEvery too (1, every
    tick, unless given): the device keeps what another host set last."""
    frames = []
    glob = {"Ratio": float(ratio), "RateHz": int(rate_hz), "MinRampTicks": int(min_ramp_ticks),
            "HbTimeoutMs": int(hb_timeout_ms), "TelemetryEvery": int(telemetry_every)}
    items = choice_codes("CONFIG", "Item")
    for name in CONFIG_GLOBALS:
        item = items[_item_name(name)]
        frames.append(encode("CONFIG", {"Item": item, name: glob[name]}, base))
    per = {"Vmax": vmax, "Amax": amax, "Jmax": jmax, "Qmin": qmin, "Qmax": qmax}
    for name in CONFIG_PER_JOINT:
        for j, x in enumerate(_per_joint(per[name], name), start=1):
            item = items[f"{name.upper()}{j}"]
            frames.append(encode("CONFIG", {"Item": item, f"{name}{j}": x}, base))
    frames.append(encode("CONFIG", {"Item": items["COMMIT"], "CommitVersion": PROTO_VERSION,
                                    "Session": int(session)}, base))
    return frames


def _item_name(signal_name):
    """Ratio -> RATIO, RateHz -> RATE_HZ, HbTimeoutMs -> HB_TIMEOUT_MS."""
    out = ""
    for i, c in enumerate(signal_name):
        if c.isupper() and i > 0:
            out += "_"
        out += c.upper()
    return out
