"""Every REJECT reason of docs/protocol.md section 8, provoked over vcan on
the real firmware, answered by exactly its REJECT frame (reason, selector,
Seq, Info), with the device's state as it was.

BUSY (a SYNC before the last tick's frames are queued) needs a transmit
queue that stays full, which vcan never has (it delivers at once): that
path is shown with the fake port in tests/unit/app/test_app.c.
"""
import struct
import time

import can
import pytest

from parablend.can import proto
from parablend.can.link import REASON_NAMES, STATE_CODES, Link
from parablend.can.recording import Recorder
from parablend.can.session import Session

REASON = {v: k for k, v in REASON_NAMES.items()}
S = STATE_CODES
BASE = 0x100
CFG = dict(vmax=10.0, amax=20.0, jmax=0.0, qmin=-180.0, qmax=180.0, ratio=0.8, rate_hz=1000,
           min_ramp_ticks=4, hb_timeout_ms=0)


@pytest.fixture
def dev(fw, channel):
    f = fw("--lockstep")
    bus = can.Bus(interface="socketcan", channel=channel)
    link = Link(bus, BASE)
    link.wait_for(lambda: link.status.seen, 5.0, "STATUS")
    yield link
    bus.shutdown()
    assert "stopped" in f.stop()


def expect(link, reason, selector=None, info=None, seq=None, rejected=None):
    """Exactly one REJECT with this reason within 1 s, and no other."""
    end = time.monotonic() + 1.0
    while not link.rejects and time.monotonic() < end:
        link.poll(0.02)
    assert link.rejects, f"no REJECT for {reason}"
    r = link.rejects.pop(0)
    assert REASON_NAMES[int(r["Reason"])] == reason, r
    for key, want in (("Selector", selector), ("Info", info), ("Seq", seq),
                      ("RejectedId", rejected)):
        if want is not None:
            assert int(r[key]) == want, (key, r)
    link.drain(0.05)
    assert not link.rejects, f"more than one REJECT: {link.rejects}"
    return r


def configure(link, **over):
    for can_id, data in proto.config_frames(base=BASE, **dict(CFG, **over)):
        link.send_raw(can_id, data)
    link.wait_for(lambda: link.status.state == S["CONFIGURED"], 2.0, "CONFIGURED")
    link.drain(0.15)
    assert not link.rejects, link.rejects


def waypoint(link, seq, q, speed=0.0):
    for can_id, data in proto.waypoint_frames(seq, q, speed, BASE):
        link.send_raw(can_id, data)


def open_stream(link, q0=(0, 0, 0, 0)):
    waypoint(link, 0, q0)
    link.wait_for(lambda: link.status.state == S["READY"], 2.0, "READY")


def test_bad_length(dev):
    dev.send_raw(BASE + 0x0, bytes([1, 2, 0]))          # START in version 1's 3 bytes
    expect(dev, "BAD_LENGTH", info=5, rejected=BASE)
    assert dev.status.state == S["IDLE"]


def test_unknown_id(dev):
    dev.send_raw(BASE + 0xE, bytes(8))      # 0xD is REPORT (device -> host) since issue 15
    expect(dev, "UNKNOWN_ID", info=0xE, rejected=BASE + 0xE)


def test_unknown_value(dev):
    dev.send("CONTROL", {"Command": 1, "ProtoVersion": proto.PROTO_VERSION, "StartMode": 0,
                         "Session": 0})                 # warm-up: BAD_STATE
    expect(dev, "BAD_STATE")
    dev.send_raw(BASE + 0x0, bytes([9, proto.PROTO_VERSION, 0, 0, 0]))
    expect(dev, "UNKNOWN_VALUE", selector=9)


def test_version_mismatch(dev):
    dev.send_raw(BASE + 0x0, bytes([1, 7, 0, 0, 0]))    # START, version 7
    expect(dev, "VERSION_MISMATCH", selector=1, info=proto.PROTO_VERSION)
    dev.send_raw(BASE + 0x9, bytes([0, 7]))             # HEARTBEAT, version 7
    expect(dev, "VERSION_MISMATCH", info=proto.PROTO_VERSION)


def test_config_incomplete_then_value_range(dev):
    items = proto.choice_codes("CONFIG", "Item")
    dev.send("CONFIG", {"Item": items["COMMIT"], "CommitVersion": proto.PROTO_VERSION, "Session": 0})
    expect(dev, "CONFIG_INCOMPLETE", info=items["VMAX1"])  # the first item without a default
    # Values the DBC's own ranges forbid, so built by hand (bits 32..63: float).
    dev.send_raw(BASE + 0xB, bytes([items["VMAX1"], 0, 0, 0]) + struct.pack("<f", -1.0))
    expect(dev, "VALUE_RANGE", selector=items["VMAX1"])
    dev.send_raw(BASE + 0xB, bytes([items["RATIO"], 0, 0, 0]) + struct.pack("<f", float("nan")))
    expect(dev, "VALUE_RANGE", selector=items["RATIO"])
    dev.send_raw(BASE + 0xB, bytes([items["AMAX2"], 0, 0, 0]) + struct.pack("<f", float("inf")))
    expect(dev, "VALUE_RANGE", selector=items["AMAX2"])
    assert dev.status.state == S["IDLE"]


def test_sequence_part_order_position_limit_no_free_slot(dev):
    configure(dev)
    open_stream(dev)
    waypoint(dev, 2, (1, 0, 0, 0))                      # Seq 1 expected
    expect(dev, "SEQUENCE", info=1, seq=2)
    dev.send("WAYPOINT", {"Part": 1, "Seq": 1, "Q3": 0.0, "Q4": 0.0})
    expect(dev, "PART_ORDER", selector=1, info=0, seq=1)
    waypoint(dev, 1, (0, 190, 0, 0))                    # qmax 180
    expect(dev, "POSITION_LIMIT", info=2, seq=1)
    dev.drain(0.15)
    free = dev.status.free_slots
    assert free == 32 and dev.status.last_seq == 0
    for k in range(1, free + 1):                        # fill every slot
        waypoint(dev, k, (k, 0, 0, 0))
    dev.wait_for(lambda: dev.status.last_seq == free, 2.0, "the slots filled")
    assert dev.status.free_slots == 0
    waypoint(dev, free + 1, (free + 1, 0, 0, 0))
    expect(dev, "NO_FREE_SLOT", seq=free + 1)
    assert dev.status.state == S["READY"] and dev.status.last_seq == free


def test_bad_state_and_config_while_moving(dev):
    dev.control("START")
    expect(dev, "BAD_STATE", selector=1, info=S["IDLE"])
    configure(dev)
    open_stream(dev)
    waypoint(dev, 1, (5, 0, 0, 0))
    dev.control("START", 1)                             # lockstep: no SYNC, no motion
    dev.wait_for(lambda: dev.status.state == S["RUNNING"], 2.0, "RUNNING")
    items = proto.choice_codes("CONFIG", "Item")
    dev.send("CONFIG", {"Item": items["VMAX1"], "Vmax1": 5.0})
    expect(dev, "CONFIG_WHILE_MOVING", selector=items["VMAX1"], info=S["RUNNING"])
    waypoint(dev, 0, (0, 0, 0, 0))                      # Seq 0 while RUNNING
    expect(dev, "BAD_STATE", seq=0, info=S["RUNNING"])
    assert dev.status.state == S["RUNNING"]


def test_session(dev):
    """Protocol version 2 (docs/protocol.md 6a): the stream is bound to the
    Session of the COMMIT (0 here); another's START and SYNC are refused."""
    configure(dev)
    open_stream(dev)
    waypoint(dev, 1, (5, 0, 0, 0))
    dev.send("CONTROL", {"Command": 1, "ProtoVersion": proto.PROTO_VERSION, "StartMode": 1,
                         "Session": 0xBEEF})
    expect(dev, "SESSION", selector=1, info=0)
    assert dev.status.state == S["READY"]
    dev.control("START", 1)
    dev.wait_for(lambda: dev.status.state == S["RUNNING"], 2.0, "RUNNING")
    dev.send("SYNC", {"Session": 0xBEEF})
    expect(dev, "SESSION", info=0)
    assert dev.status.tick == 0


def test_start_mismatch_after_a_run(dev):
    configure(dev)
    rec = Recorder(BASE, rate_hz=1000)
    s = Session(dev, [[0, 0, 0, 0], [1, 0, 0, 0]], [0.0, 0.0], rec, lockstep=True)
    s.open_and_preload()
    s.run()
    assert dev.status.state == S["FINISHED"] and rec.ticks > 0
    waypoint(dev, 0, (0, 0, 0.5, 0))                    # the joints are at (1, 0, 0, 0)
    expect(dev, "START_MISMATCH", info=1)
    assert dev.status.state == S["FINISHED"]


def test_segment_too_long_and_planner_error(dev):
    """A segment of more than 2^31 ticks (0.001 deg/s over 170 deg at 20 kHz
    is 3.4e9 ticks). The core plans a segment when the waypoint after it
    arrives, or at END_STREAM: so waypoint 1 is accepted, END_STREAM is
    refused with PLANNER_ERROR (Info = PB_ERR_RANGE negated, 5), and the next
    waypoint with SEGMENT_TOO_LONG; each refusal changes nothing."""
    configure(dev, vmax=0.001, amax=0.001, rate_hz=20000, ratio=0.0)
    open_stream(dev)
    waypoint(dev, 1, (170, 0, 0, 0))
    dev.wait_for(lambda: dev.rejects or dev.status.last_seq == 1, 2.0, "waypoint 1 answered")
    assert not dev.rejects and dev.status.last_seq == 1
    dev.control("END_STREAM")
    expect(dev, "PLANNER_ERROR", selector=2, info=5)
    waypoint(dev, 2, (0, 0, 0, 0))
    expect(dev, "SEGMENT_TOO_LONG", seq=2)
    assert dev.status.state == S["READY"] and dev.status.last_seq == 1
    assert not dev.status.end_of_stream
