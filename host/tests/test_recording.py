"""The recorder's gap detection (recording.py rules 1-3) and its CSV, on
frames made with the protocol's own encoder: no bus needed. (Over a real
vcan the whole tool is tested in tests/integration.)"""
import numpy as np
import pytest

from parablend.can import proto
from parablend.can.recording import GapError, Recorder
from parablend.io.trajectory_csv import read_trajectory


def tick_frames(tick, q=(0.0, 0.0, 0.0, 0.0), v=0.0, a=0.0):
    """The four (offset, data) SETPOINT frames of one tick."""
    out = []
    for j in range(4):
        can_id, data, _ = proto.encode_setpoint(j + 1, tick, q[j], v, a)
        out.append((can_id - proto.DBC_BASE, data))
    return out


def feed(rec, ticks):
    for t in ticks:
        for off, data in tick_frames(t, q=(t * 1e-3, -t * 1e-3, 0.0, 1.0), v=t * 0.01):
            rec(off, data)


def fresh():
    rec = Recorder(rate_hz=1000, start_q=(0.0, 0.0, 0.0, 1.0))
    rec.stream_opened()
    return rec


def test_in_order_stream_is_recorded_and_written(tmp_path):
    rec = fresh()
    feed(rec, range(1, 21))
    rec.progress(20)
    assert rec.error is None and rec.ticks == 20
    n, sat = rec.write_csv(tmp_path / "r.csv")
    assert n == 20 and sat == []
    traj = read_trajectory(tmp_path / "r.csv")
    rows = np.column_stack([traj.t, traj.q, traj.v, traj.a])
    assert rows.shape == (21, 13)
    assert rows[0, 1:].tolist() == [0, 0, 0, 1] + [0] * 8           # the start, at rest
    assert np.allclose(rows[:, 0], np.arange(21) / 1000.0)
    assert np.allclose(rows[1:, 1], np.arange(1, 21) * 1e-3, atol=5e-5)
    assert np.allclose(rows[1:, 5], np.arange(1, 21) * 0.01, atol=7.5e-4)
    assert not (tmp_path / "r.csv.part").exists()


@pytest.mark.parametrize("lost", [1, 3, 7])
def test_lost_whole_ticks_show_in_the_tag(lost):
    rec = fresh()
    feed(rec, list(range(1, 11)) + list(range(11 + lost, 20)))
    assert isinstance(rec.error, GapError)
    assert "after tick 10" in str(rec.error) and f"at least {lost} tick(s) lost" in str(rec.error)
    assert rec.ticks == 10                       # nothing after the gap is kept


def test_eight_lost_ticks_show_in_progress():
    """Tags are mod 8: a loss of 8 ticks passes rule 2 and is caught by
    PROGRESS.Tick (rule 3)."""
    rec = fresh()
    feed(rec, list(range(1, 11)) + list(range(19, 25)))
    assert rec.error is None                     # the tags alone cannot see it
    rec.progress(24)
    assert isinstance(rec.error, GapError) and "tick(s) or more lost" in str(rec.error)


def test_progress_may_overtake_one_tick_but_not_two():
    rec = fresh()
    feed(rec, range(1, 6))
    rec.progress(6)                              # tick 6's frames still queued: fine
    assert rec.error is None
    rec.progress(7)
    assert isinstance(rec.error, GapError)


def test_repeated_ticks_are_an_error():
    rec = fresh()
    feed(rec, range(1, 6))
    rec.progress(3)
    assert isinstance(rec.error, GapError) and "repeated" in str(rec.error)


def test_a_frame_lost_inside_a_tick():
    rec = fresh()
    frames = tick_frames(1) + tick_frames(2)
    del frames[5]                                # J2 of tick 2
    for off, data in frames:
        rec(off, data)
    assert isinstance(rec.error, GapError)
    assert "SETPOINT_J3 arrived while J2 was due" in str(rec.error)
    assert rec.ticks == 1


def test_progress_of_an_earlier_stream_is_ignored_until_armed():
    rec = Recorder(rate_hz=1000, start_q=(0, 0, 0, 0))
    rec.progress(81)                             # the last stream's count
    assert rec.error is None
    rec.stream_opened()
    rec.progress(5)
    assert isinstance(rec.error, GapError)


def test_saturated_values_are_reported(tmp_path):
    rec = fresh()
    for off, data in tick_frames(1, q=(500.0, 0, 0, 0)):    # beyond +-209.7 deg
        rec(off, data)
    n, sat = rec.write_csv(tmp_path / "r.csv")
    assert n == 1 and sat == [(1, 1)]


def test_listen_only_recorder_learns_start_and_rate_from_host_frames():
    rec = Recorder()
    for can_id, data in proto.config_frames(vmax=10, amax=20, rate_hz=250):
        rec.observe_host(can_id - proto.DBC_BASE, data)
    for can_id, data in proto.waypoint_frames(0, (1.5, -2.25, 3.0, 0.0001)):
        rec.observe_host(can_id - proto.DBC_BASE, data)
    for can_id, data in proto.waypoint_frames(1, (9.0, 9.0, 9.0, 9.0)):
        rec.observe_host(can_id - proto.DBC_BASE, data)   # Seq 1: not the start
    assert rec.rate_hz == 250
    assert np.allclose(rec.start_q, (1.5, -2.25, 3.0, 0.0001), atol=1e-9)


def test_no_start_point_is_an_error(tmp_path):
    rec = Recorder(rate_hz=1000)
    feed(rec, [1])
    with pytest.raises(Exception, match="no start point"):
        rec.write_csv(tmp_path / "r.csv")


@pytest.mark.parametrize("overtaken", [False, True])
def test_a_long_loss_is_counted_exactly_once_progress_comes(overtaken):
    """Issue 14 item 7: 409 ticks lost (409 mod 8 = 1) were reported as "at
    least 1". The tag says how many mod 8; the next PROGRESS, with the ticks
    counted since the gap, says how many exactly (also when that PROGRESS
    overtook its tick's setpoints)."""
    rec = fresh()
    feed(rec, list(range(1, 11)) + list(range(420, 431)))
    rec.progress(431 if overtaken else 430)
    assert isinstance(rec.error, GapError)
    text = str(rec.error)
    assert "after tick 10" in text and "409 tick(s) lost" in text and "at least" not in text, text
    assert rec.ticks == 10


class _Sink:
    """A recorder with nothing but the three methods the link may call (no
    attributes to set: __slots__ holds only its log)."""
    __slots__ = ("calls",)

    def __init__(self):
        self.calls = []

    def __call__(self, offset, data):
        self.calls.append(("setpoint", offset))

    def progress(self, tick):
        self.calls.append(("progress", tick))

    def stream_opened(self):
        self.calls.append(("opened",))


def test_the_link_feeds_the_recorder_through_its_methods():
    import can

    from parablend.can.link import STATE_CODES, Link

    status = {"ProtoVersion": proto.PROTO_VERSION, "State": STATE_CODES["READY"], "Lockstep": 0,
              "EndOfStream": 0, "Saturated": 0, "Starved": 0, "FreeSlots": 16, "LastSeq": 0,
              "FaultCode": 0, "RejectCount": 0, "LateTicks": 0}
    frames = [proto.encode("STATUS", status),
              proto.encode_setpoint(1, 1, 0.0, 0.0, 0.0)[:2],
              proto.encode("PROGRESS", {"Tick": 7, "ReachedSeq": 0, "SatTicks": 0, "RxOverflows": 0})]
    tx = can.Bus(interface="virtual", channel="pb-sink", receive_own_messages=False)
    rx = can.Bus(interface="virtual", channel="pb-sink", receive_own_messages=False)
    try:
        link = Link(rx)
        sink = link.setpoint_sink = _Sink()
        for can_id, data in frames:
            tx.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
            assert link.poll(1.0) == can_id - proto.DBC_BASE
    finally:
        link.close()   # its receive thread, before the bus goes
        tx.shutdown()
        rx.shutdown()
    assert sink.calls == [("opened",), ("setpoint", 2), ("progress", 7)]
