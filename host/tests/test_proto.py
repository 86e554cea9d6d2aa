"""The CAN protocol (protocol/parablend.dbc, docs/protocol.md) through cantools:
the shared byte vectors tests/vectors/frames.csv (also checked by the C codec in
tests/unit/proto/test_proto.c), the identifier map, resolution and ranges, the
frame builders of parablend.can.proto, and the bus-load figures."""
import csv
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from parablend.can import busload, proto

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "tests" / "vectors" / "frames.csv"
PB_PROTO_H = ROOT / "firmware" / "proto" / "pb_proto.h"
LIMITS_H = ROOT / "firmware" / "proto" / "parablend_can_limits.h"


def read_vectors():
    rows = []
    with open(VECTORS, newline="") as f:
        for i, row in enumerate(csv.DictReader(f), start=2):
            sigs = {}
            for item in filter(None, row["signals"].split(";")):
                k, v = item.split("=")
                sigs[k] = float(v)
            rows.append(pytest.param(row["message"], sigs, int(row["id"], 16),
                                     bytes.fromhex(row["data"]), row["check"], id=f"line{i}"))
    return rows


VECTOR_ROWS = read_vectors()
ROUNDTRIP = [r for r in VECTOR_ROWS if r.values[4] == "roundtrip"]
SATURATING = [r for r in VECTOR_ROWS if r.values[4] == "saturating"]


def db():
    return proto.load()


def test_cantools_dump():
    p = subprocess.run([sys.executable, "-m", "cantools", "dump", str(proto.DBC_PATH)],
                       capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr
    assert "SETPOINT_J4" in p.stdout


def test_the_package_dbc_is_protocol_parablend_dbc():
    """The codec reads protocol/parablend.dbc itself: in git the package's
    parablend.dbc is a link to it (one copy), and pyproject ships it as
    package data so that a wheel holds the file."""
    import os
    import tomllib

    link = ROOT / "host" / "parablend" / "can" / "parablend.dbc"
    assert link.is_symlink() and os.readlink(link) == "../../../protocol/parablend.dbc"
    assert os.path.samefile(proto.DBC_PATH, ROOT / "protocol" / "parablend.dbc")
    meta = tomllib.loads((ROOT / "host" / "pyproject.toml").read_text())
    assert "parablend.dbc" in meta["tool"]["setuptools"]["package-data"]["parablend.can"]
    assert db().messages and db().version == proto.load(ROOT / "protocol" / "parablend.dbc").version


def test_identifier_map():
    msgs = sorted(db().messages, key=lambda m: m.frame_id)
    assert [m.name for m in msgs] == [
        "CONTROL", "SYNC", "SETPOINT_J1", "SETPOINT_J2", "SETPOINT_J3", "SETPOINT_J4",
        "REJECT", "STATUS", "PROGRESS", "HEARTBEAT", "WAYPOINT", "CONFIG", "TIMING", "REPORT"]
    for off, m in enumerate(msgs):
        assert m.frame_id == proto.DBC_BASE + off
        assert not m.is_extended_frame and not m.is_fd
        assert m.length <= 8
        assert m.comment
        assert m.senders == (["DEVICE"] if m.name.startswith(("SETPOINT", "REJECT", "STATUS", "PROGRESS", "TIMING", "REPORT"))
                             else ["HOST"])
        for s in m.signals:
            assert s.byte_order == "little_endian"
    # stop commands (in CONTROL) win arbitration against every other frame
    assert msgs[0].name == "CONTROL"
    cmd = proto.choice_codes("CONTROL", "Command")
    assert {"STOP", "QUICK_STOP"} <= set(cmd)


def test_base_range():
    allowed = [b for b in range(0x800) if proto.base_ok(b)]
    assert len(allowed) == 110
    assert allowed[0] == 0x010 and allowed[-1] == 0x6F0 and 0x080 not in allowed
    for b in allowed:
        for off in range(proto.ID_SPAN):
            assert b + off not in (0x000, 0x080) and b + off < 0x700
    assert proto.frame_id("CONFIG", 0x240) == 0x24B
    assert proto.message_for_id(0x243, 0x240).name == "SETPOINT_J2"
    assert proto.message_for_id(0x24C, 0x240).name == "TIMING"
    assert proto.message_for_id(0x24D, 0x240).name == "REPORT"
    assert proto.message_for_id(0x24E, 0x240) is None  # reserved offset
    assert proto.message_for_id(0x250, 0x240) is None  # another block
    with pytest.raises(ValueError):
        proto.frame_id("CONTROL", 0x080)


def test_protocol_version_everywhere():
    assert db().dbc.attributes["ProtocolVersion"].value == proto.PROTO_VERSION
    assert db().version == f"parablend-can {proto.PROTO_VERSION}"
    h = PB_PROTO_H.read_text()
    assert re.search(r"#define PB_PROTO_VERSION %du" % proto.PROTO_VERSION, h)


def test_limits_header_is_the_dbc():
    """firmware/proto/parablend_can_limits.h (tools/gen-limits.py) holds the raw
    [min|max] of every integer signal of the DBC, and pb_proto.h takes the
    setpoint ranges from it rather than typing them again."""
    got = {m.group(1): int(m.group(2)) for m in
           re.finditer(r"#define PARABLEND_CAN_(\w+) \(?(-?\d+)U?L\)?", LIMITS_H.read_text())}
    want = {}
    for msg in db().messages:
        for sig in msg.signals:
            if sig.is_float:
                continue
            stem = f"{snake(msg.name)}_{snake(sig.name)}".upper()
            want[stem + "_RAW_MIN"] = round((sig.minimum - sig.offset) / sig.scale)
            want[stem + "_RAW_MAX"] = round((sig.maximum - sig.offset) / sig.scale)
    assert len(want) > 100 and got == want
    sp = db().get_message_by_name("SETPOINT_J1")
    for name in ("Pos", "Vel", "Acc"):
        assert got[f"SETPOINT_J1_{name.upper()}_RAW_MAX"] == (1 << (sp.get_signal_by_name(name).length - 1)) - 1
    h = PB_PROTO_H.read_text()
    for name in ("POS", "VEL", "ACC"):
        for end in ("MIN", "MAX"):
            assert re.search(rf"#define PB_PROTO_{name}_RAW_{end} PARABLEND_CAN_SETPOINT_J1_{name}_RAW_{end}\n", h)


def snake(name):
    """cantools' C names: SETPOINT_J1 -> setpoint_j1, RejectedId -> rejected_id."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).lower()


def test_setpoint_resolution_and_ranges():
    """LSB/2 leaves margin below the verification tolerances (float codec
    error included, see docs/protocol.md); the ranges cover the arm and every
    valid configuration, so a valid stream never saturates."""
    cfg = db().get_message_by_name("CONFIG")
    for name in proto.SETPOINTS:
        m = db().get_message_by_name(name)
        assert m.length == 8
        pos, vel, acc = (m.get_signal_by_name(s) for s in ("Pos", "Vel", "Acc"))
        for sig, tol in ((pos, 1e-4), (vel, 1e-3), (acc, 1e-2)):
            assert sig.is_signed and sig.offset == 0
            assert sig.scale <= 2 * tol * 0.75
            assert sig.minimum == pytest.approx(-(1 << (sig.length - 1)) * sig.scale)
            assert sig.maximum == pytest.approx(((1 << (sig.length - 1)) - 1) * sig.scale)
        assert pos.maximum > 200.0 and pos.minimum < -200.0
        assert vel.maximum >= cfg.get_signal_by_name("Vmax1").maximum > 300.0
        assert acc.maximum >= cfg.get_signal_by_name("Amax1").maximum > 3000.0
        assert 3 + 1 + pos.length + vel.length + acc.length == 64
    wp = db().get_message_by_name("WAYPOINT")
    for q in ("Q1", "Q2", "Q3", "Q4"):
        s = wp.get_signal_by_name(q)
        assert (s.scale, s.length) == (pos.scale, pos.length)  # waypoints encode like setpoints
    for j in range(1, 5):
        for lim in ("Qmin", "Qmax"):
            s = cfg.get_signal_by_name(f"{lim}{j}")
            assert (s.minimum, s.maximum) == (pos.minimum, pos.maximum)


def test_vectors_cover_every_message_part_and_item():
    names = {r.values[0] for r in VECTOR_ROWS}
    assert names == {m.name for m in db().messages}
    parts = {r.values[1]["Part"] for r in VECTOR_ROWS if r.values[0] == "WAYPOINT"}
    assert parts == set(proto.choice_codes("WAYPOINT", "Part").values())
    items = {r.values[1]["Item"] for r in VECTOR_ROWS if r.values[0] == "CONFIG"}
    assert items == set(proto.choice_codes("CONFIG", "Item").values())
    cmds = {r.values[1]["Command"] for r in VECTOR_ROWS if r.values[0] == "CONTROL"}
    assert cmds == set(proto.choice_codes("CONTROL", "Command").values())
    assert len(SATURATING) >= 4


def _scaled(msg, name):
    s = db().get_message_by_name(msg).get_signal_by_name(name)
    return s if (s.scale != 1 and not s.is_float) else None


@pytest.mark.parametrize("name, sigs, can_id, data, check", ROUNDTRIP)
def test_vector_roundtrip(name, sigs, can_id, data, check):
    values = {k: (int(v) if _scaled(name, k) is None and v == int(v)
                  and not db().get_message_by_name(name).get_signal_by_name(k).is_float else v)
              for k, v in sigs.items()}
    assert proto.encode(name, values) == (can_id, data)
    got_name, got = proto.decode(can_id, data)
    assert got_name == name
    for k, v in sigs.items():
        s = db().get_message_by_name(name).get_signal_by_name(k)
        tol = s.scale / 2 * (1 + 1e-9) if not s.is_float else 1e-7 * (1 + abs(v))
        assert abs(got[k] - v) <= tol, (k, got[k], v)
    # the device accepts exactly the DBC length, nothing shorter or longer
    with pytest.raises(ValueError):
        proto.decode(can_id, data + b"\0")


def test_vectors_are_not_at_rounding_ties():
    """The C codec rounds in float, half away from zero; cantools in double,
    half to even: a vector value must be clear of a tie so that both agree."""
    for r in VECTOR_ROWS:
        name, sigs = r.values[0], r.values[1]
        for k, v in sigs.items():
            s = _scaled(name, k) if k != "Tick" else None
            if s is None or not math.isfinite(v) or abs(v) > 1e6:
                continue
            # float: the value, the scale and the quotient each round by up to
            # 2^-24 relative, so keep 0.05 LSB + 2e-7 |raw| away from a tie
            raw = abs(v / s.scale)
            if raw > (1 << (s.length - 1)) + 1:
                continue  # far beyond the range: saturates whatever the rounding
            assert abs(raw % 1.0 - 0.5) >= 0.05 + 2e-7 * raw, (r.id, k, v)


def _bits(data, start, length, signed):
    x = (int.from_bytes(data, "little") >> start) & ((1 << length) - 1)
    if signed and x >> (length - 1):
        x -= 1 << length
    return x


@pytest.mark.parametrize("name, sigs, can_id, data, check",
                         [r for r in VECTOR_ROWS if r.values[0].startswith("SETPOINT")])
def test_setpoint_layout_by_hand(name, sigs, can_id, data, check):
    """The documented bit layout, read without cantools: TickTag 0..2, Sat 3,
    Pos 4..25, Vel 26..44, Acc 45..63, two's complement, little-endian."""
    raw = {"TickTag": _bits(data, 0, 3, False), "Sat": _bits(data, 3, 1, False),
           "Pos": _bits(data, 4, 22, True), "Vel": _bits(data, 26, 19, True),
           "Acc": _bits(data, 45, 19, True)}
    assert db().get_message_by_name(name).decode(data, scaling=False) == raw
    if check == "saturating":
        assert raw["TickTag"] == int(sigs["Tick"]) % 8
        for k, scale in (("Pos", 1e-4), ("Vel", 1.5e-3), ("Acc", 1.5e-2)):
            x = sigs[k]
            if math.isnan(x):
                assert raw[k] == 0 and raw["Sat"] == 1
            else:
                lo, hi = -(1 << (22 if k == "Pos" else 19) - 1), (1 << (22 if k == "Pos" else 19) - 1) - 1
                assert raw[k] == min(hi, max(lo, round(x / scale)))
                if not lo - 0.5 <= x / scale < hi + 0.5:
                    assert raw["Sat"] == 1


@pytest.mark.parametrize("name, sigs, can_id, data, check", SATURATING)
def test_vector_saturating(name, sigs, can_id, data, check):
    joint = int(name[-1])
    got_id, got, sat = proto.encode_setpoint(joint, int(sigs["Tick"]), sigs["Pos"], sigs["Vel"],
                                             sigs["Acc"])
    assert (got_id, got) == (can_id, data)
    assert int(sat) == _bits(data, 3, 1, False)


def test_waypoint_layout_by_hand():
    for (can_id, data), part in zip(proto.waypoint_frames(513, [12.3456, -98.7654, 180.0, -0.0001], 12.34),
                                    range(3)):
        assert can_id == 0x10A and len(data) == 8
        assert _bits(data, 0, 2, False) == part
        assert _bits(data, 2, 16, False) == 513  # Seq in every part
    f = proto.waypoint_frames(513, [12.3456, -98.7654, 180.0, -0.0001], 12.34)
    assert (_bits(f[0][1], 18, 22, True), _bits(f[0][1], 40, 22, True)) == (123456, -987654)
    assert (_bits(f[1][1], 18, 22, True), _bits(f[1][1], 40, 22, True)) == (1800000, -1)
    assert _bits(f[2][1], 18, 16, False) == 1234
    with pytest.raises(Exception):
        proto.waypoint_frames(1, [250.0, 0, 0, 0])  # outside the position range


def test_config_frames():
    frames = proto.config_frames(vmax=[10, 20, 30, 40], amax=20, jmax=0, qmin=-170, qmax=170.5,
                                 ratio=0.8, rate_hz=1000, min_ramp_ticks=4, hb_timeout_ms=200, base=0x300,
                                 session=0xBEEF)
    assert len(frames) == 5 + 5 * 4 + 1
    decoded = [proto.decode(i, d, base=0x300)[1] for i, d in frames]
    assert all(i == 0x30B for i, _ in frames)
    assert decoded[-1] == {"Item": 0, "CommitVersion": proto.PROTO_VERSION, "Session": 0xBEEF}
    assert frames[-1][1][5:7] == b"\xEF\xBE"        # Session, bits 40..55 of COMMIT
    flat = {k: v for d in decoded for k, v in d.items() if k != "Item"}
    assert flat["Vmax4"] == 40.0 and flat["Amax2"] == 20.0 and flat["Qmax3"] == 170.5
    assert flat["RateHz"] == 1000 and flat["HbTimeoutMs"] == 200
    assert flat["TelemetryEvery"] == 1   # always sent: the device keeps another host's N
    assert flat["Ratio"] == pytest.approx(0.8, rel=1e-7)
    with pytest.raises(Exception):
        proto.config_frames(vmax=500, amax=20)  # beyond the setpoint velocity range


def test_value_tables():
    assert proto.choice_codes("STATUS", "State") == {
        "IDLE": 0, "CONFIGURED": 1, "READY": 2, "RUNNING": 3, "STOPPING": 4, "FINISHED": 5, "FAULTED": 6}
    reasons = proto.choice_codes("REJECT", "Reason")
    for r in ("BAD_LENGTH", "UNKNOWN_ID", "VERSION_MISMATCH", "SEQUENCE", "POSITION_LIMIT",
              "VALUE_RANGE", "CONFIG_WHILE_MOVING", "NO_FREE_SLOT", "BAD_STATE", "PART_ORDER"):
        assert r in reasons
    assert sorted(reasons.values()) == list(range(1, len(reasons) + 1))


def test_busload_figures():
    assert busload.frame_bits(8, stuffed=False) == 111
    assert busload.frame_bits(8) == 135
    assert busload.frame_bits(6) == 115
    assert busload.frame_bits(0) == 55
    assert busload.frame_bits(2) == 75          # SYNC, with its Session (version 2)
    r = busload.compute(1000.0, 1e6)
    assert r["setpoint_frames"] == 4
    assert r["setpoint_bits_per_tick"] == 540
    assert r["setpoint_load"] == pytest.approx(0.54)
    assert r["max_frames_per_s_8byte"] == pytest.approx(7407.4, abs=0.1)
    assert r["csp_bits_per_tick"] == 975
    assert r["csp_load"] == pytest.approx(0.975)
    # lockstep: + SYNC (75 bits) and PROGRESS (135 bits) every tick, less the periodic PROGRESS
    assert r["lockstep_load"] == pytest.approx(r["timer_load"] + 0.075 + 0.135 - 0.0135)
    assert r["waypoint_bits"] == 405
    # periodic: STATUS, PROGRESS, HEARTBEAT and TIMING (10/s of 8 bytes while moving)
    periodic = {name: (n, cyc, bits) for name, n, cyc, bits, _ in r["periodic"]}
    assert periodic["TIMING"] == (8, 100, 135)
    assert set(periodic) == {"STATUS", "PROGRESS", "HEARTBEAT", "TIMING"}
    assert r["timer_load"] == pytest.approx(0.54 + 0.0135 + 0.00135 + 0.00075 + 0.00135)


def test_busload_with_setpoints_every_n_ticks():
    """Issue 15: several arms on one bus. Every 10th tick's 540 setpoint bits
    at 1 kHz are 5.4 % of 1 Mbit/s; the other periodic frames stay (1.695 %);
    1 / 7.095 % = 14.09, so 14 such devices; every tick (55.7 %): one."""
    r = busload.compute(1000.0, 1e6, every=10)
    assert r["setpoint_load"] == pytest.approx(0.054)
    assert r["timer_load"] == pytest.approx(0.054 + 0.0135 + 0.00135 + 0.00075 + 0.00135)
    assert r["devices_per_bus"] == 14 and r["frames_per_s"] == 400
    assert busload.compute(1000.0, 1e6)["devices_per_bus"] == 1
    assert busload.compute(500.0, 1e6)["devices_per_bus"] == 3     # 28.695 %


def test_busload_main(capsys):
    assert busload.main([]) == 0
    out = capsys.readouterr().out
    assert "54.00 %" in out and "97.50 %" in out
    assert busload.main(["--rate", "500", "--bitrate", "500000"]) == 0
    assert "54.00 %" in capsys.readouterr().out


def test_config_comments_name_each_values_type():
    """Issue 15: the CONFIG comment said every value is binary32, but RateHz,
    MinRampTicks and HbTimeoutMs are u32 (a float 1000.0 gets VALUE_RANGE).
    The message comment names every value signal in the sentence of its type,
    read from the DBC's SIG_VALTYPE_, and each signal's own comment agrees."""
    msg = db().get_message_by_name("CONFIG")
    sentences = re.split(r"(?<=[.;])\s+", msg.comment)
    values = [s for s in msg.signals if s.name not in ("Item", "CommitVersion", "Session")]
    assert values
    for sig in values:
        stem = re.sub(r"\d+$", "", sig.name)
        typed = [x for x in sentences if re.search(rf"\b{stem}\b", x) and ("binary32" in x or "integer" in x)]
        assert len(typed) == 1, (sig.name, sentences)
        assert ("binary32" in typed[0]) == sig.is_float, (sig.name, typed[0])
        if sig.comment and not sig.is_float:
            assert "u32" in sig.comment and "binary32" not in sig.comment, (sig.name, sig.comment)
