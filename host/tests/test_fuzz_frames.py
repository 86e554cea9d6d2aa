"""Fuzzing the host tool's frame decoding (Hypothesis): whatever frames
anyone puts on the bus inside the controller's block, the tool's receive
path (Link.poll, the device-frame decoder, the recorder's setpoint and
host-frame observers, the REJECT text, the final decode of the recording)
raises nothing but the LinkError the tool reports in one line. This is the
class of bug of issue 14 item 1 (a WAYPOINT with Part 3 or a CONFIG with an
unknown Item killed `parablend run` with a cantools traceback).

The frames go through python-can's in-process virtual bus, so Link reads
them as it reads a real one. Bounded and derandomized: the same examples on
every run, quick enough for every `make test`."""
import can
from hypothesis import HealthCheck, given, settings, strategies as st

from parablend.can import proto
from parablend.can.link import Link, LinkError, describe_reject
from parablend.can.recording import Recorder

BASE = 0x100
_LEN = {}
for _m in proto.load().messages:
    _LEN[_m.frame_id - proto.DBC_BASE] = _m.length


def _frame(off, data):
    return off, data


raw_frames = st.builds(_frame, st.integers(0, 15), st.binary(max_size=8))
# Frames of the right length: past the length check, into the decoders.
sized_frames = st.integers(0, 15).flatmap(
    lambda off: st.builds(_frame, st.just(off), st.binary(min_size=_LEN.get(off, 8),
                                                          max_size=_LEN.get(off, 8))))
frames = st.lists(st.one_of(raw_frames, sized_frames), min_size=1, max_size=30)


@settings(max_examples=400, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(frames)
def test_no_frame_makes_the_receive_path_raise(frames):
    tx = can.Bus(interface="virtual", channel="pb-fuzz", receive_own_messages=False)
    rx = can.Bus(interface="virtual", channel="pb-fuzz", receive_own_messages=False)
    try:
        link = Link(rx, BASE)
        rec = Recorder(BASE, rate_hz=1000, start_q=(0.0, 0.0, 0.0, 0.0))
        rec.stream_opened()
        link.setpoint_sink = rec
        link.host_sink = rec.observe_host
        for off, data in frames:
            tx.send(can.Message(arbitration_id=BASE + off, data=data, is_extended_id=False))
            try:
                link.poll(0.5)
            except LinkError:
                pass            # reported in one line by the tool: allowed
        for r in link.rejects:
            assert describe_reject(r, BASE)
        rec.arrays()
        str(rec.error)
    finally:
        link.close()   # its receive thread, before the bus goes
        tx.shutdown()
        rx.shutdown()
