"""One parablend controller on a python-can bus: frames in and out, the
device's last reported status, and the errors a user must be told about.

This module knows the frames (through proto.py, i.e. cantools on the DBC)
and what the device says about itself; the procedures built on it (configure,
stream under credits, pace lockstep ticks) are in session.py, the recording
of the setpoints in recording.py.

Receive path, why it is cheap: at 1 kHz the device sends 4,000 setpoint
frames a second, and inside User-Mode Linux every system call is expensive.
So ``poll()`` classifies a frame by its identifier offset only and hands the
raw setpoint frames to the recorder undecoded (the recorder decodes them all
through cantools at the end); only the rare frames (STATUS, PROGRESS, TIMING,
REJECT, REPORT) are decoded as they come. Frames come in through python-can
on every interface: a ``can.Notifier`` thread reads the bus into a queue
that ``poll()`` empties; only a SocketCAN bus is read on its own socket
instead (``_recv``: the fast path, measured in docs/protocol.md).

The heartbeat (``start_heartbeat``) is python-can's periodic send, a thread
of its own, so a receive loop that is slow or busy does not starve it; a
host that is frozen (SIGSTOP) or dead stops it with the process, and the
device's heartbeat timeout sees that (why not the kernel's broadcast manager:
it would go on beating for a frozen host).

A bus this host does not own (issue 14): every frame, whoever sent it and
whatever it holds, is handled without an exception other than LinkError
(proto.decode is total; a frame that does not decode is counted in
``malformed``). Host frames received are another host's (a socket does not
receive its own frames): counted in ``foreign_frames``, and a STOP or
QUICK_STOP among them is remembered (``foreign_stops``), since the device
obeys any stop. With ``own_frames_only`` (the tool's sessions set it) a
REJECT is this host's only if it could answer a frame this host sent
(``_is_ours``); the others are counted in ``foreign_rejects``.
"""
import errno
import queue
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass, field

import can

from ..exits import EXIT_ERROR, EXIT_NO_BUS, EXIT_SILENT
from . import proto

# Identifier offsets (docs/protocol.md section 2), from the DBC.
_O = proto.OFFSETS
OFF_CONTROL, OFF_SYNC = _O["CONTROL"], _O["SYNC"]
OFF_SP_FIRST, OFF_SP_LAST = _O[proto.SETPOINTS[0]], _O[proto.SETPOINTS[-1]]
OFF_REJECT, OFF_STATUS, OFF_PROGRESS = _O["REJECT"], _O["STATUS"], _O["PROGRESS"]
OFF_HEARTBEAT, OFF_WAYPOINT, OFF_CONFIG, OFF_TIMING = _O["HEARTBEAT"], _O["WAYPOINT"], _O["CONFIG"], _O["TIMING"]
OFF_REPORT = _O["REPORT"]
_DEVICE_OFFSETS = (OFF_REJECT, OFF_STATUS, OFF_PROGRESS, OFF_TIMING, OFF_REPORT)
SETPOINT_BYTES = proto.load().get_message_by_name(proto.SETPOINTS[0]).length
#: The fields read from every frame sent or seen, without a decode.
_SENT_SEQ = proto.RawField("WAYPOINT", "Seq")
_COMMAND = proto.RawField("CONTROL", "Command")
#: Seq and the heartbeat counter wrap at their signal's width (app.h C15).
SEQ_MOD = proto.modulus("WAYPOINT", "Seq")
SEQ_NONE = SEQ_MOD - 1      # the device's LastSeq / ReachedSeq before any waypoint
HB_COUNTER_MOD = proto.modulus("HEARTBEAT", "Counter")

_CAN_HEAD = struct.Struct("=IB")     # struct can_frame: can_id, len (then 3 bytes, data)
_TIMESPEC = struct.Struct("@ll")     # SO_TIMESTAMPNS: struct timespec

LINK_DOWN_WAIT_S = 2.0  # a send waits this long for an interface that is down


class LinkError(Exception):
    """A problem the host tool reports in one line and exits with ``status``."""

    def __init__(self, text, status=EXIT_ERROR):
        super().__init__(text)
        self.status = status


class Rejected(LinkError):
    """The device refused a frame (a REJECT came back)."""

    def __init__(self, reject, text):
        super().__init__(text)
        self.reject = reject


def _names(message, signal):
    return {v: k for k, v in proto.choice_codes(message, signal).items()}


STATE_NAMES = _names("STATUS", "State")
FAULT_NAMES = _names("STATUS", "FaultCode")
REASON_NAMES = _names("REJECT", "Reason")
REASON_CODES = proto.choice_codes("REJECT", "Reason")
COMMAND_CODES = proto.choice_codes("CONTROL", "Command")
STATE_CODES = proto.choice_codes("STATUS", "State")
REPORT_NAMES = _names("REPORT", "Item")
#: The REPORT items of one answer (app.h C18): the held position, then the configuration.
HELD_ITEMS = tuple(proto.choice_codes("REPORT", "Item")[n] for n in ("HELD_Q1_Q2", "HELD_Q3_Q4"))
N_REPORT_ITEMS = len(REPORT_NAMES)
_STREAM_STATES = tuple(STATE_CODES[n] for n in ("READY", "RUNNING", "STOPPING", "FINISHED"))


def describe_reject(r, base):
    """One line for a REJECT: which frame, why, and the detail."""
    reason = REASON_NAMES.get(int(r["Reason"]), f"reason {int(r['Reason'])}")
    rid = int(r["RejectedId"])
    msg = proto.message_for_id(rid, base)
    what = msg.name if msg is not None else f"frame 0x{rid:03X}"
    info = int(r["Info"])
    if what == "WAYPOINT":
        what = f"waypoint Seq {int(r['Seq'])}"
        if reason in ("PART_ORDER", "UNKNOWN_VALUE"):
            what += f" (part {int(r['Selector'])})"
    elif what == "CONTROL":
        what = f"CONTROL {_names('CONTROL', 'Command').get(int(r['Selector']), r['Selector'])}"
    elif what == "CONFIG":
        what = f"CONFIG item {_names('CONFIG', 'Item').get(int(r['Selector']), r['Selector'])}"
    detail = {
        "POSITION_LIMIT": f"joint {info} outside [qmin, qmax]",
        "START_MISMATCH": f"joint {info} is not where the device holds it",
        "SEQUENCE": f"the device expects Seq {info}",
        "PART_ORDER": f"the device expects part {info}",
        "BAD_LENGTH": f"expected {info} data bytes",
        "BAD_STATE": f"device state {STATE_NAMES.get(info, info)}",
        "CONFIG_WHILE_MOVING": f"device state {STATE_NAMES.get(info, info)}",
        "CONFIG_INCOMPLETE": f"item {_names('CONFIG', 'Item').get(info, info)} never set",
        "VALUE_RANGE": (f"item {_names('CONFIG', 'Item').get(info, info)}" if info else "value out of range"),
        "VERSION_MISMATCH": f"device speaks version {info}",
        "PLANNER_ERROR": f"planner error {-info if info else 0}",
        "SESSION": "the device is bound to another host's session (configured by another tool?)",
    }.get(reason, "")
    return f"device rejected {what}: {reason}" + (f" ({detail})" if detail else "")


@dataclass
class DeviceStatus:
    """What the device last said about itself (STATUS, PROGRESS, TIMING)."""
    seen: bool = False
    state: int = -1
    lockstep: int = 0
    end_of_stream: int = 0
    saturated: int = 0
    starved: int = 0
    free_slots: int = 0
    last_seq: int = SEQ_NONE
    fault: int = 0
    reject_count: int = 0
    late_ticks: int = 0
    tick: int = 0
    reached_seq: int = SEQ_NONE
    sat_ticks: int = 0
    rx_overflows: int = 0
    timing: dict = field(default_factory=dict)
    status_frames: int = 0
    reached_count: int = 0      # waypoints reached in this stream, Seq wrap unwrapped
    reached_prev: int = -1      # ReachedSeq behind reached_count; -1 before a stream opens
    progress_since_status: bool = False  # a PROGRESS came after the last STATUS
    report: dict = field(default_factory=dict)  # REPORT Item code -> its signals (the last of each)

    @property
    def held(self):
        """Where the device holds the joints ([q1..q4] deg), None if it has
        not said (no REPORT yet) and False if it knows no position."""
        if not all(i in self.report for i in HELD_ITEMS):
            return None
        if not all(int(self.report[i]["Valid"]) for i in HELD_ITEMS):
            return False
        sig = {**self.report[HELD_ITEMS[0]], **self.report[HELD_ITEMS[1]]}
        return [float(sig[f"HeldQ{j}"]) for j in range(1, proto.JOINTS + 1)]

    @property
    def state_name(self):
        return STATE_NAMES.get(self.state, "UNKNOWN" if self.seen else "none")


class Link:
    """A controller at ``base`` on ``bus`` (any python-can bus).

    ``on_frame(msg, offset)`` callbacks see every frame of the block (both
    directions: frames this host sends are passed too, so a log has them).
    """

    def __init__(self, bus, base=proto.DBC_BASE, logger=None, session=0):
        proto.frame_id("CONTROL", base)  # checks the base
        self.bus = bus
        self.base = base
        self.logger = logger
        self.session = session      # token sent in CONTROL and SYNC (app.h C14)
        self.foreign_frames = 0     # host frames of another host seen on the bus
        self.foreign_stops = []     # their STOP / QUICK_STOP commands
        self.foreign_rejects = 0    # REJECTs of frames this host did not send
        self.malformed = 0          # frames of the block that do not decode
        self.malformed_first = None  # the first one's text
        self.expect_config = False  # CONFIG rejects are ours only while configuring
        self.own_frames_only = False  # True (the tool): only REJECTs of frames it sent are raised
        self._sent_commands = set()
        self._sent_seqs = set()
        self._sent_sync = self._sent_hb = False
        self._sync_frame = None     # (session, (id, data)) of the last SYNC encoded
        self.status = DeviceStatus()
        self.rejects = []
        # The recorder (recording.Recorder, or anything with its three
        # methods): sink(offset, data) for every SETPOINT frame,
        # sink.progress(tick) for every PROGRESS, sink.stream_opened() at READY.
        self.setpoint_sink = None
        self.host_sink = None       # callable(offset, data) for host frames seen on the bus
        self.last_rx = None         # monotonic time of the last non-setpoint device frame
        self.sent = 0
        self.rx_frames = 0          # setpoint frames received
        self.reject_frames = 0      # REJECT frames received
        self.link_down_waits = 0    # sends retried while the interface was down
        self._channel = getattr(bus, "channel", None) or getattr(bus, "channel_info", None)
        self._sock = None
        self._log_lock = threading.Lock()   # the heartbeat thread logs too
        self._hb_task = None
        try:
            from can.interfaces.socketcan import SocketcanBus
            if isinstance(bus, SocketcanBus):
                self._sock = bus.socket
                _grow_rcvbuf(self._sock)
        except ImportError:
            pass
        try:
            bus.set_filters([{"can_id": base, "can_mask": 0x7FF & ~(proto.ID_SPAN - 1), "extended": False}])
        except (NotImplementedError, can.CanError):
            pass  # filtering in software below
        self._rx = self._notifier = None
        if self._sock is None:
            self._rx = _RxQueue()
            self._notifier = self._rx.notifier = can.Notifier(bus, [self._rx], timeout=0.05)

    def close(self):
        """Stops the heartbeat and the receive thread (before bus.shutdown())."""
        self.stop_heartbeat()
        if self._notifier is not None:
            self._notifier.stop()
            self._notifier = None

    def _log(self, msg):
        with self._log_lock:
            self.logger(msg)

    # ---- sending -----------------------------------------------------------

    def send_raw(self, can_id, data):
        msg = can.Message(arbitration_id=can_id, data=data, is_extended_id=False,
                          channel=getattr(self.bus, "channel", None))
        # Two transient refusals are waited out, up to LINK_DOWN_WAIT_S each
        # time, as the device does (app.h C3): ENOBUFS, the interface's TX
        # queue is full (the kernel drains it); ENETDOWN, the interface is
        # down (ip link set down, no carrier). The device's setpoints lost
        # meanwhile show as a gap in the recording.
        since = None
        while True:
            try:
                self.bus.send(msg, timeout=0.2)
                break
            except can.CanOperationError as e:
                code, text = getattr(e, "error_code", None), str(e)
                full = code == errno.ENOBUFS or "No buffer space" in text
                down = code == errno.ENETDOWN or "Network is down" in text
                if not (full or down):
                    raise LinkError(f"cannot send on the CAN bus: {e}") from None
                now = time.monotonic()
                since = since or now
                if now - since >= LINK_DOWN_WAIT_S:
                    raise LinkError("cannot send on the CAN bus: " +
                                    ("transmit queue stays full" if full else
                                     f"the link has been down for {LINK_DOWN_WAIT_S:g} s")) from None
                if down:
                    self.link_down_waits += 1
                time.sleep(0.0005 if full else 0.002)
        self.sent += 1
        off = can_id - self.base
        if off == OFF_WAYPOINT and _SENT_SEQ(data) is not None:
            self._sent_seqs.add(_SENT_SEQ(data))
        elif off == OFF_CONTROL and _COMMAND(data) is not None:
            self._sent_commands.add(_COMMAND(data))
        elif off == OFF_SYNC:
            self._sent_sync = True
        elif off == OFF_HEARTBEAT:
            self._sent_hb = True
        if self.host_sink is not None:
            self.host_sink(can_id - self.base, bytes(data))
        if self.logger is not None:
            msg.timestamp = time.time()
            msg.is_rx = False
            self._log(msg)

    def send(self, name, signals):
        self.send_raw(*proto.encode(name, signals, self.base))

    def control(self, command, start_mode=0):
        self.send("CONTROL", {"Command": COMMAND_CODES[command], "ProtoVersion": proto.PROTO_VERSION,
                              "StartMode": start_mode, "Session": self.session})

    def heartbeat(self, counter):
        self.send("HEARTBEAT", {"Counter": counter % HB_COUNTER_MOD, "ProtoVersion": proto.PROTO_VERSION})

    def start_heartbeat(self, period_s):
        """HEARTBEAT every ``period_s`` from now on, by python-can's periodic
        send (a thread, whatever the interface: see the module's comment),
        the Counter counting up; stop_heartbeat() or close() ends it."""
        if self._hb_task is not None:
            return
        # The task's thread steps Counter before every send, the first too: it starts at 0.
        can_id, data = proto.encode("HEARTBEAT", {"Counter": HB_COUNTER_MOD - 1,
                                                  "ProtoVersion": proto.PROTO_VERSION}, self.base)
        msg = can.Message(arbitration_id=can_id, data=data, is_extended_id=False)
        counter = _RawCounter("HEARTBEAT", "Counter")

        def next_beat(m):
            counter.step(m)
            if self.logger is not None:
                self._log(can.Message(timestamp=time.time(), arbitration_id=m.arbitration_id,
                                      data=bytes(m.data), is_extended_id=False,
                                      channel=self._channel, is_rx=False))

        def keep_going(exc):
            # A full TX queue or a link that is down is waited out (as
            # send_raw does, app.h C3): this beat is lost, the next one is
            # tried; anything else ends the task, and the device's timeout
            # then says that the host is gone.
            code, text = getattr(exc, "error_code", None), str(exc)
            return (code in (errno.ENOBUFS, errno.ENETDOWN)
                    or "No buffer space" in text or "Network is down" in text)

        self._sent_hb = True
        # The task bus.send_periodic() makes for a modifier on any interface,
        # made here to give it on_error, which send_periodic() does not pass
        # (python-can 4.6): without it the first ENOBUFS ends the heartbeat.
        self._hb_task = can.broadcastmanager.ThreadBasedCyclicSendTask(
            self.bus, threading.Lock(), msg, period_s, on_error=keep_going, modifier_callback=next_beat)

    def stop_heartbeat(self):
        if self._hb_task is not None:
            self._hb_task.stop()
            self._hb_task = None

    def sync(self):
        if self._sync_frame is None or self._sync_frame[0] != self.session:
            self._sync_frame = (self.session, proto.encode("SYNC", {"Session": self.session}, self.base))
        self.send_raw(*self._sync_frame[1])

    # ---- receiving ---------------------------------------------------------

    def _recv(self, timeout):
        """(can_id, data, timestamp) of the next frame, or None after timeout.

        Why two paths: python-can's ``bus.recv()`` costs three system calls
        per frame (select, recvmsg, and the clock read of BusABC.recv), and
        inside User-Mode Linux, where the tests run, each costs about 55 us:
        4,000 setpoint frames a second would take 66 % of its one CPU. On a
        python-can SocketcanBus we therefore read its own socket: one
        non-blocking recvmsg per frame, and select only when it is empty (the
        frame and the kernel timestamp are read exactly as python-can does).
        Any other python-can bus is read by the can.Notifier thread, and
        this takes its frames from the queue.
        """
        sock = self._sock
        if sock is None:
            msg = self._rx.get(timeout)
            if msg is None:
                return None
            if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
                return -1, b"", 0.0
            return msg.arbitration_id, bytes(msg.data), msg.timestamp
        try:
            try:
                cf, anc, _, _ = sock.recvmsg(72, 64, socket.MSG_DONTWAIT)
            except BlockingIOError:
                if timeout <= 0 or not select.select([sock], [], [], timeout)[0]:
                    return None
                try:
                    cf, anc, _, _ = sock.recvmsg(72, 64, socket.MSG_DONTWAIT)
                except BlockingIOError:
                    return None
        except OSError as e:
            if e.errno == errno.ENETDOWN:
                return None   # the interface went down: reported once per socket
            raise LinkError(f"CAN receive failed: {e.strerror or e}") from None
        can_id, length = _CAN_HEAD.unpack_from(cf)
        if can_id & 0xE0000000:   # extended, remote or error frame: not ours
            return -1, b"", 0.0
        ts = 0.0
        if self.logger is not None and anc:
            sec, nsec = _TIMESPEC.unpack_from(anc[0][2])
            ts = sec + nsec * 1e-9
        return can_id, cf[8:8 + length], ts

    def poll(self, timeout):
        """Waits up to ``timeout`` s for one frame of the block and handles
        it. Returns the frame's offset, or None when nothing came (-1 for a
        frame that is not the block's)."""
        got = self._recv(timeout)
        if got is None:
            return None
        cid, data, ts = got
        if not self.base <= cid < self.base + proto.ID_SPAN:
            return -1
        if self.logger is not None:
            self._log(can.Message(timestamp=ts, arbitration_id=cid, data=data,
                                  is_extended_id=False, channel=self._channel, is_rx=True))
        off = cid - self.base
        if OFF_SP_FIRST <= off <= OFF_SP_LAST:
            if len(data) != SETPOINT_BYTES:
                self._malformed(f"{proto.SETPOINTS[off - OFF_SP_FIRST]}: {len(data)} data bytes, "
                                f"expected {SETPOINT_BYTES}")
                return off
            self.rx_frames += 1
            if self.setpoint_sink is not None:
                self.setpoint_sink(off, data)
            return off
        if off in _DEVICE_OFFSETS:
            self.last_rx = time.monotonic()
            self._device_frame(cid, data)
            return off
        self.foreign_frames += 1
        try:
            proto.decode(cid, data, self.base)
        except (KeyError, ValueError) as e:
            self._malformed(str(e))
        command = _COMMAND(data) if off == OFF_CONTROL else None
        if command in (COMMAND_CODES["STOP"], COMMAND_CODES["QUICK_STOP"]):
            self.foreign_stops.append("STOP" if command == COMMAND_CODES["STOP"] else "QUICK_STOP")
        if self.host_sink is not None:
            self.host_sink(off, data)
        return off

    def _malformed(self, text):
        self.malformed += 1
        if self.malformed_first is None:
            self.malformed_first = text

    def drain(self, timeout, limit=256):
        """poll() until the receive queue is empty (at most ``limit`` frames,
        waiting up to ``timeout`` s for the first). Returns the frames handled."""
        n = 0
        while n < limit and self.poll(timeout if n == 0 else 0.0) is not None:
            n += 1
        return n

    def _device_frame(self, cid, data):
        try:
            name, sig = proto.decode(cid, data, self.base)
        except (KeyError, ValueError) as e:
            self._malformed(str(e))   # not the device's (it sends the DBC's lengths): counted
            return
        s = self.status
        if name == "STATUS":
            if int(sig["ProtoVersion"]) != proto.PROTO_VERSION:
                raise LinkError(f"device speaks protocol version {int(sig['ProtoVersion'])}, "
                                f"this tool {proto.PROTO_VERSION}")
            s.seen = True
            s.status_frames += 1
            s.state = int(sig["State"])
            s.lockstep = int(sig["Lockstep"])
            s.end_of_stream = int(sig["EndOfStream"])
            s.saturated = int(sig["Saturated"])
            s.starved = int(sig["Starved"])
            s.free_slots = int(sig["FreeSlots"])
            s.last_seq = int(sig["LastSeq"])
            s.fault = int(sig["FaultCode"])
            s.reject_count = int(sig["RejectCount"])
            s.late_ticks = int(sig["LateTicks"])
            s.progress_since_status = False
            if s.state == STATE_CODES["READY"]:
                s.reached_count, s.reached_prev = 0, 0   # a stream is open: Seq 0 is reached (C7)
            if s.state == STATE_CODES["READY"] and self.setpoint_sink is not None:
                # A stream is open: the device's tick count restarts, so its
                # PROGRESS frames from here on count this stream's ticks.
                self.setpoint_sink.stream_opened()
        elif name == "PROGRESS":
            s.tick = int(sig["Tick"])
            reached = int(sig["ReachedSeq"])
            if s.state in _STREAM_STATES and s.reached_prev >= 0:
                # Seqs wrap (app.h C15); far fewer than 65536 waypoints are
                # reached between two PROGRESS frames (10 ms apart at most).
                s.reached_count += (reached - s.reached_prev) % SEQ_MOD
                s.reached_prev = reached
            s.reached_seq = reached
            s.progress_since_status = True
            s.sat_ticks = int(sig["SatTicks"])
            s.rx_overflows = int(sig["RxOverflows"])
            if self.setpoint_sink is not None:
                self.setpoint_sink.progress(s.tick)
        elif name == "TIMING":
            s.timing = {k: int(v) for k, v in sig.items()}
        elif name == "REPORT":
            s.report[int(sig["Item"])] = sig
        elif name == "REJECT":
            self.reject_frames += 1
            if not self.own_frames_only or self._is_ours(sig):
                self.rejects.append(sig)
            else:
                self.foreign_rejects += 1

    def _is_ours(self, r):
        """Whether a REJECT answers a frame this host sent. This host sends
        only well-formed frames of its own version, so a refusal of a length,
        identifier, value or version is another node's; so is a SESSION
        refusal naming this host's session (another host's frame refused
        because the device is bound to this one, app.h C14); otherwise the
        refused frame must be of a kind, command, Seq this host sent."""
        reason = REASON_NAMES.get(int(r["Reason"]))
        if reason in ("BAD_LENGTH", "UNKNOWN_ID", "UNKNOWN_VALUE", "VERSION_MISMATCH"):
            return False
        if reason == "SESSION":
            return int(r["Info"]) != self.session
        off = int(r["RejectedId"]) - self.base
        sel = int(r["Selector"])
        return {OFF_CONTROL: sel in self._sent_commands,
                OFF_SYNC: self._sent_sync,
                OFF_HEARTBEAT: self._sent_hb,
                OFF_WAYPOINT: int(r["Seq"]) in self._sent_seqs,
                OFF_CONFIG: self.expect_config}.get(off, False)

    def wait_for(self, pred, timeout, what, step=None):
        """Polls until pred() is true; LinkError (EXIT_SILENT) after timeout s.
        ``step(left_s)`` replaces the plain poll (the session's also sends
        heartbeats and checks for rejects)."""
        end = time.monotonic() + timeout
        while not pred():
            left = end - time.monotonic()
            if left <= 0:
                raise LinkError(f"device silent: no {what} within {timeout:g} s "
                                f"(is parablend-fw running on this bus with base 0x{self.base:03X}?)",
                                EXIT_SILENT)
            if step is None:
                self.poll(min(left, 0.05))
            else:
                step(left)

    def request_report(self):
        """CONTROL REPORT (app.h C18): the device answers with STATUS,
        PROGRESS, TIMING and the REPORT frames (status.report), one per tick."""
        self.status.report = {}
        self.control("REPORT")

    def read_report(self, timeout_s, step=None):
        """request_report() and wait until every REPORT item is in;
        LinkError (EXIT_SILENT) after timeout_s."""
        self.request_report()
        self.wait_for(lambda: len(self.status.report) == N_REPORT_ITEMS and self.status.seen,
                      timeout_s, "REPORT from the device", step)
        return self.status

    def check_rejects(self):
        """Raises Rejected for the first REJECT received and not yet raised."""
        if self.rejects:
            r = self.rejects.pop(0)
            raise Rejected(r, describe_reject(r, self.base))

    def check_fault(self):
        s = self.status
        if s.state == STATE_CODES["FAULTED"]:
            raise LinkError(f"device faulted: {FAULT_NAMES.get(s.fault, s.fault)}")


class _RxQueue(can.Listener):
    """What the can.Notifier thread receives, for poll(). No on_error: a
    receive error ends that thread (a handled one would make it call a
    broken bus in a loop), and get() raises it as a LinkError."""

    def __init__(self):
        self._q = queue.SimpleQueue()
        self.notifier = None

    def on_message_received(self, msg):
        self._q.put(msg)

    def get(self, timeout):
        try:
            return self._q.get(timeout=timeout) if timeout > 0 else self._q.get_nowait()
        except queue.Empty:
            exc = getattr(self.notifier, "exception", None)
            if exc is not None:
                raise LinkError(f"CAN receive failed: {exc}") from None
            return None

    def stop(self):
        pass


class _RawCounter:
    """Steps an unsigned counter signal in a message's data in place (the
    heartbeat's Counter), mod its width."""

    def __init__(self, message, name):
        sig = proto.signal(message, name)
        self.start, self.mod = sig.start, 1 << sig.length
        self.field = proto.RawField(message, name)

    def step(self, msg):
        data = bytearray(msg.data)
        value = int.from_bytes(data, "little")
        old = self.field(bytes(data))
        value += ((old + 1) % self.mod - old) << self.start
        msg.data = bytearray(value.to_bytes(len(data), "little"))


def _grow_rcvbuf(sock, size=16 << 20):
    """A 16 MiB receive buffer (about 20,000 frames, 5 s of setpoints at 1 kHz)
    rides out the times this process does not get the CPU. SO_RCVBUFFORCE
    (as root) passes net.core.rmem_max; otherwise SO_RCVBUF gets what the
    limit allows."""
    for opt in (getattr(socket, "SO_RCVBUFFORCE", 33), socket.SO_RCVBUF):
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, size)
            return
        except OSError:
            continue


def base_arg(text):
    """argparse type of ``--base``: a number (0x.. too) that proto.base_ok() takes."""
    import argparse

    try:
        b = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: '{text}'") from None
    if not proto.base_ok(b):
        raise argparse.ArgumentTypeError(proto.base_rule_text(b))
    return b


def open_bus(namespace):
    """The python-can bus of parsed can.cli arguments, with our one-line
    errors for the usual ways it fails."""
    import argparse
    import can.cli

    try:
        return can.cli.create_bus_from_namespace(namespace)
    except argparse.ArgumentError as e:
        cause = e.__cause__ or e
        raise LinkError(bus_error_text(cause, namespace), EXIT_NO_BUS) from None


def bus_error_text(exc, namespace):
    chan = getattr(namespace, "channel", None) or "the configured channel"
    errno = getattr(exc, "errno", None)
    text = str(exc)
    if errno == 19 or "No such device" in text:
        return f"{chan}: no such CAN interface"
    if errno == 97 or "Address family not supported" in text:
        return ("no CAN support in this kernel (AF_CAN); tools/with-vcan.sh runs a command "
                "with vcan up")
    if isinstance(exc, can.CanInterfaceNotImplementedError) or "interface" in text.lower():
        return (f"no usable CAN interface: {text} (give -i/--interface and -c/--channel, or set "
                "CAN_INTERFACE and CAN_CHANNEL, or ~/.canrc)")
    return f"cannot open the CAN bus: {text}"
