"""The host tool's CAN link on python-can's virtual interface (issue 15):
frames come in through python-can's API (a can.Notifier thread) on any
interface that is not SocketCAN, the heartbeat is python-can's periodic send
and goes on while nobody reads, and `parablend status` without a device ends
with EXIT_SILENT within its second. (The SocketCAN fast path and the device
itself are tested over vcan: tests/integration.)"""
import time

import can
import pytest

from parablend.can import proto
from parablend.can.link import Link, LinkError
from parablend.can.status_cli import main as status_main
from parablend.exits import EXIT_SILENT

STATUS = {"ProtoVersion": proto.PROTO_VERSION, "State": 1, "Lockstep": 0, "EndOfStream": 0,
          "Saturated": 0, "Starved": 0, "FreeSlots": 0, "LastSeq": 65535, "FaultCode": 0,
          "RejectCount": 3, "LateTicks": 0}


@pytest.fixture
def buses(request):
    chan = f"pb-link-{request.node.name}"
    dev = can.Bus(interface="virtual", channel=chan, receive_own_messages=False)
    hst = can.Bus(interface="virtual", channel=chan, receive_own_messages=False)
    yield dev, hst
    dev.shutdown()
    hst.shutdown()


def _send(bus, name, sig):
    can_id, data = proto.encode(name, sig)
    bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))


def test_frames_arrive_through_a_notifier_while_nobody_polls(buses):
    dev, hst = buses
    link = Link(hst)
    try:
        assert isinstance(link._notifier, can.Notifier)   # python-can's API, not bus.recv() by hand
        for k in range(200):
            _send(dev, "STATUS", {**STATUS, "RejectCount": k % 256})
        time.sleep(0.3)
        # The receive thread took them off the bus meanwhile, in order.
        assert link._rx._q.qsize() == 200
        assert link.drain(0.5, limit=1000) == 200
        assert link.status.status_frames == 200 and link.status.reject_count == 199
    finally:
        link.close()
    assert link._notifier is None


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")  # the thread's end
def test_a_receive_error_is_a_link_error(buses):
    dev, hst = buses
    link = Link(hst)
    try:
        hst.shutdown()                   # the bus breaks under the receive thread
        time.sleep(0.3)
        with pytest.raises(LinkError, match="CAN receive failed"):
            link.poll(0.1)
    finally:
        link.close()


def test_heartbeat_goes_on_while_the_host_does_not_poll(buses):
    dev, hst = buses
    link = Link(hst)
    try:
        link.start_heartbeat(0.02)
        time.sleep(0.5)                  # no poll(), no send() by the host meanwhile
        link.stop_heartbeat()
        beats = []
        while (m := dev.recv(0.05)) is not None:
            name, sig = proto.decode(m.arbitration_id, bytes(m.data))
            assert name == "HEARTBEAT" and sig["ProtoVersion"] == proto.PROTO_VERSION
            beats.append(int(sig["Counter"]))
        assert len(beats) >= 10, beats
        assert beats == [k % 256 for k in range(len(beats))]    # counting up from 0
        time.sleep(0.1)
        assert dev.recv(0.1) is None     # stopped
    finally:
        link.close()


def test_status_without_a_device_is_silent_within_its_second():
    t0 = time.monotonic()
    assert status_main(["-i", "virtual", "-c", "pb-status-nobody"]) == EXIT_SILENT
    assert time.monotonic() - t0 < 2.5
