"""The host side of one stream (docs/protocol.md sections 5 to 7): configure
the device, open the stream at the start point, stream the waypoints under
credit flow control, start, end the stream, and (lockstep) clock the ticks,
until the device reports FINISHED.

The rules this follows:

1. **Credits.** ``credits = FreeSlots - (seq_sent - LastSeq)`` (mod 65536 on
   the Seq difference): a waypoint is sent only while credits > 0, so the
   device's ring never overflows, whatever the stream's length.
2. **Look-ahead before START.** The free slots are filled before START, so the
   motion starts with all the look-ahead the ring holds.
3. **Lockstep is deterministic.** A SYNC goes out only when no waypoint is in
   flight and either the ring is full (no credit) or the whole stream, END_STREAM
   included, has been acknowledged. Then each tick is planned with the same
   waypoints as the planner CLI sees, and the recording equals its output.
   The next SYNC waits for the whole answer to the last one: four setpoint
   frames, then any STATUS, then the PROGRESS that a lockstep device sends
   after every tick (app.h C12), so a slot freed by that tick is already
   counted. A REJECT ``BUSY`` only means "send it again"; a SYNC refused with
   ``BAD_STATE`` in state FINISHED (a device that ends its answers otherwise)
   is counted, not an error.
4. **Liveness.** A HEARTBEAT every ``hb_period_s`` from configure() on, by
   python-can's periodic send (link.start_heartbeat: a thread, so a busy
   receive loop does not delay it; a frozen or dead host stops it); a device
   that sends nothing for ``silence_s`` is an error (LinkError, EXIT_SILENT).
5. **Errors stop the motion gently.** On a REJECT, a fault, a gap in the
   recording or Ctrl-C the host sends STOP (controlled stop; a second Ctrl-C
   sends QUICK_STOP) and keeps recording until the device is at rest, so the
   recording of what the arm did is kept.
6. **The stream is this host's** (issue 14). The COMMIT binds the device to a
   random session token, which every CONTROL and SYNC carries (app.h C14):
   another host's START, END_STREAM and SYNC are refused and counted
   (link.foreign_rejects), not obeyed. END_STREAM is sent again every
   ``EOS_RESEND_S`` until STATUS.EndOfStream shows it (a resend is harmless,
   C16). A fault code is named before any REJECT it caused (a waypoint sent
   after a heartbeat timeout is refused BAD_STATE, but the news is the
   timeout), and a device that drops the stream (IDLE or CONFIGURED after it
   was open: rebooted, reset) ends the run.
8. **A new stream starts where the arm is.** The device refuses a start point
   away from where it holds the joints (START_MISMATCH), so start_from_held()
   asks it (REPORT, app.h C18) before anything else is sent: a start point
   within one LSB (1e-4 deg) is sent as the held position itself; one
   farther away is an error naming both positions, or, with ``from_held``,
   the held position becomes Seq 0 and the file's first waypoint the first
   move (planned within the limits like any other: no jump).
7. **Done means every waypoint reached.** FINISHED is a success only when the
   device reached all of the file's waypoints (PROGRESS.ReachedSeq, counted
   across the Seq wrap); a stream that ends early (a STOP from another host,
   a waypoint lost so that the device ended the stream before it, ...) ends
   the run with EXIT_INCOMPLETE and the count.
"""
import secrets
import time

from . import proto
from ..exits import EXIT_INCOMPLETE, EXIT_SILENT
from .link import FAULT_NAMES, OFF_SYNC, REASON_CODES, SEQ_MOD, STATE_CODES, LinkError

S = STATE_CODES
MOVING = (S["RUNNING"], S["STOPPING"])
EOS_RESEND_S = 0.1     # END_STREAM again while STATUS.EndOfStream does not show it


class Interrupted(Exception):
    """Ctrl-C, raised by the session at a point where no frame is in hand."""


BUSY, BAD_STATE = REASON_CODES["BUSY"], REASON_CODES["BAD_STATE"]
#: A session token is 1..max of its signal (0: no session, app.h C14).
SESSION_MAX = proto.modulus("SYNC", "Session") - 1


def _seq(k):
    return k % SEQ_MOD


def format_q_deg(q):
    """Joint positions for a message: 4 decimals, the protocol's LSB."""
    return ", ".join(f"{x:.4f}" for x in q)


class Session:
    """One stream of ``rows`` (positions, the first is the start) and
    ``speeds`` (0 = none) through ``link``; ``rec`` is a Recorder (required:
    it also counts the ticks that pace lockstep)."""

    def __init__(self, link, rows, speeds, rec, lockstep=False, hb_period_s=0.1,
                 silence_s=2.0, progress=None):
        self.link, self.rows, self.speeds, self.rec = link, rows, speeds, rec
        self.lockstep = lockstep
        self.hb_period_s = hb_period_s
        self.silence_s = silence_s
        self.progress = progress
        self.n_sent = 0            # waypoints sent, Seq 0 included
        self.eos_sent = False
        self.eos_sends = 0         # END_STREAM frames sent (rule 6: resent until seen)
        self.eos_time = 0.0
        self.opened = False        # the device has the stream (READY seen)
        self.refused_after_stop = 0  # frames that crossed another host's STOP (rule 7)
        self.sync_out = False      # a SYNC waits for its tick
        self.sync_tick = 0         # rec.ticks when it was sent
        self.sync_time = 0.0
        self.syncs = 0
        self.busy = 0
        self.late_syncs = 0
        self.started = False       # START sent
        self.interrupts = 0        # Ctrl-C count (on_sigint)
        self.stopping = False      # stop_gently() running
        link.setpoint_sink = rec
        link.own_frames_only = True   # rule 6: other nodes' REJECTs are counted, not raised

    def on_sigint(self, signum, frame):
        """SIGINT handler: only counts; _check() acts on it between frames
        (rule 5: the first is a controlled stop, the second a quick stop)."""
        self.interrupts += 1

    # ---- small steps -------------------------------------------------------

    def credits(self):
        st = self.link.status
        in_flight = _seq(_seq(self.n_sent - 1) - st.last_seq)
        return st.free_slots - in_flight

    def _send_waypoint(self):
        k = self.n_sent
        for can_id, data in proto.waypoint_frames(_seq(k), self.rows[k], self.speeds[k],
                                                  self.link.base):
            self.link.send_raw(can_id, data)
        self.n_sent += 1

    def _stream_some(self):
        """Rule 1: as many waypoints as the credits allow; END_STREAM after
        the last one. Nothing to a device that is stopping (a STOP from
        another host, rule 7): it takes no more."""
        if self.link.status.state == S["STOPPING"]:
            return
        while self.n_sent < len(self.rows) and self.credits() > 0:
            self._send_waypoint()
        if self.n_sent == len(self.rows) and not self.eos_sent:
            self._send_eos()

    def _send_eos(self):
        self.link.control("END_STREAM")
        self.eos_sent = True
        self.eos_sends += 1
        self.eos_time = time.monotonic()

    def _resend_eos(self, now):
        """Rule 6: END_STREAM until STATUS.EndOfStream says it arrived."""
        st = self.link.status
        if (self.eos_sent and not st.end_of_stream and now - self.eos_time >= EOS_RESEND_S
                and st.state in (S["READY"], S["RUNNING"])):
            self._send_eos()

    def waypoints_reached(self):
        return min(self.link.status.reached_count, len(self.rows) - 1)

    def _poll(self, timeout):
        n = self.link.drain(timeout)
        self._check()
        return n

    def _check(self):
        if self.interrupts and not self.stopping:
            raise Interrupted()
        link = self.link
        st = link.status
        if st.fault and st.state in (S["STOPPING"], S["FAULTED"]):
            # Rule 6: the fault first; the REJECTs it caused are its echo.
            raise LinkError(f"device faulted: {FAULT_NAMES.get(st.fault, st.fault)}"
                            + self._foreign_stop_note("QUICK_STOP"))
        if self.opened and st.state in (S["IDLE"], S["CONFIGURED"]):
            raise LinkError(f"the device dropped the stream: state {st.state_name} after "
                            f"{self.waypoints_reached()} of {len(self.rows) - 1} waypoints "
                            "(rebooted or reset?)", EXIT_INCOMPLETE)
        while link.rejects:
            r = link.rejects[0]
            is_sync = int(r["RejectedId"]) == link.base + OFF_SYNC
            if is_sync and r["Reason"] == BUSY:   # rule 3, send SYNC again
                link.rejects.pop(0)
                self.busy += 1
                self.sync_out = False
                continue
            if is_sync and r["Reason"] == BAD_STATE and r["Info"] == S["FINISHED"]:
                link.rejects.pop(0)   # rule 3: the SYNC after the last tick crossed FINISHED
                self.late_syncs += 1
                continue
            if (r["Reason"] == BAD_STATE and r["Info"] in (S["STOPPING"], S["FINISHED"]) and not is_sync
                    and st.state in (S["STOPPING"], S["FINISHED"]) and st.fault == 0):
                # Rule 7: a waypoint (or END_STREAM) that crossed a stop this
                # host did not send; the stop is the news, reported at FINISHED.
                link.rejects.pop(0)
                self.refused_after_stop += 1
                continue
            link.check_rejects()
        link.check_fault()
        if self.rec.error is not None:
            raise self.rec.error
        if link.last_rx is not None and time.monotonic() - link.last_rx > self.silence_s:
            raise LinkError(f"device silent for {self.silence_s:g} s in state "
                            f"{link.status.state_name}", EXIT_SILENT)

    def _wait(self, pred, timeout, what):
        """link.wait_for, checked (_check)."""
        def step(left_s):
            self._poll(min(left_s, 0.02))

        self.link.wait_for(pred, timeout, what, step)

    def _foreign_stop_note(self, command):
        return f" ({command} from another host)" if command in self.link.foreign_stops else ""

    def _check_complete(self):
        """Rule 7, at FINISHED."""
        st = self.link.status
        n, k = len(self.rows) - 1, self.waypoints_reached()
        if k == n:
            return
        why = self._foreign_stop_note("STOP")
        last_sent = _seq(self.n_sent - 1)
        if not why and st.last_seq != last_sent:
            why = (f" (the device accepted waypoints up to Seq {st.last_seq}, Seq {last_sent} "
                   "was sent: frames lost?)")
        raise LinkError(f"the stream ended after {k} of {n} waypoints{why}", EXIT_INCOMPLETE)

    def _send_sync(self, now):
        self.link.sync()
        self.syncs += 1
        self.sync_out, self.sync_tick, self.sync_time = True, self.rec.ticks, now

    def _maybe_sync(self, now):
        """Rule 3."""
        st = self.link.status
        if self.sync_out:
            # The answer is complete with its PROGRESS (app.h C12): then the
            # STATUS of a freed slot is in too, and the credits are current.
            if self.rec.ticks > self.sync_tick and st.tick > self.sync_tick:
                self.sync_out = False
            elif now - self.sync_time > 1.0:
                raise LinkError(f"device silent: no setpoints 1 s after SYNC (tick "
                                f"{self.sync_tick + 1})", EXIT_SILENT)
            else:
                return
        if st.state not in MOVING or not st.lockstep:
            return
        if self.n_sent > 0 and _seq(self.n_sent - 1) != st.last_seq and not st.end_of_stream:
            return  # a waypoint is in flight (after END_STREAM none can come: it was lost)
        if self.eos_sent and not st.end_of_stream:
            return  # END_STREAM in flight
        if not self.eos_sent and self.credits() > 0:
            return  # room in the ring: _stream_some() fills it first
        self._send_sync(now)

    # ---- the procedure -----------------------------------------------------

    def start_from_held(self, from_held, timeout_s, name="the waypoints"):
        """Rule 8. Returns the held position when it became the start of the
        stream (a move inserted), else None."""
        held = self.link.read_report(timeout_s).held
        if not held:
            return None     # no setpoints since boot: any start point is taken
        lsb = proto.signal("REPORT", "HeldQ1").scale
        first = self.rows[0]
        if all(abs(round(q / lsb) - round(h / lsb)) <= 1 for q, h in zip(first, held)):
            self.rows = [held] + list(self.rows[1:])
            return None
        if not from_held:
            raise LinkError(f"the device holds the joints at ({format_q_deg(held)}) but {name} start at "
                            f"({format_q_deg(first)}); pass --from-held to move from there to the first "
                            "waypoint, or start the file where the arm is")
        self.rows = [held] + list(self.rows)
        self.speeds = [0.0] + list(self.speeds)
        return held

    def connect(self, timeout_s, reset=False):
        """Waits for the device's STATUS; refuses a device that is busy."""
        self.link.wait_for(lambda: self.link.status.seen, timeout_s, "STATUS from the device")
        st = self.link.status
        if st.state == S["FAULTED"]:
            if not reset:
                raise LinkError(f"device is FAULTED ({FAULT_NAMES.get(st.fault, st.fault)}); "
                                "pass --reset to send FAULT_RESET first")
            self.link.control("FAULT_RESET")
            # link.wait_for, not _wait: _wait's checks would stop at the fault itself.
            self.link.wait_for(lambda: self.link.status.state != S["FAULTED"], timeout_s,
                               "FAULT_RESET answer")
        if st.state in MOVING or st.state == S["READY"]:
            raise LinkError(f"device busy: state {st.state_name} (another host streaming?)")

    def configure(self, cfg, timeout_s=2.0):
        """Sends the configuration and COMMIT; returns when two STATUS frames
        after the COMMIT have come without a REJECT (the device answers a
        refused item or COMMIT at once, before its next STATUS)."""
        self.link.start_heartbeat(self.hb_period_s)              # rule 4
        self.link.session = secrets.randbelow(SESSION_MAX) + 1   # rule 6: this run's token
        self.link.expect_config = True
        for can_id, data in proto.config_frames(base=self.link.base, session=self.link.session,
                                                **cfg):
            self.link.send_raw(can_id, data)
        n0 = self.link.status.status_frames
        self._wait(lambda: (self.link.status.status_frames >= n0 + 2
                            and self.link.status.state == S["CONFIGURED"]),
                   timeout_s, "CONFIGURED status after COMMIT")
        self.link.expect_config = False

    def open_and_preload(self, timeout_s=2.0):
        """Seq 0 (the start point), then rule 2."""
        self.link.start_heartbeat(self.hb_period_s)   # rule 4 (configure() started it, or a caller's own)
        self._send_waypoint()
        self._wait(lambda: self.link.status.state == S["READY"] and self.link.status.last_seq == 0,
                   timeout_s, "READY status after the start point")
        self.opened = True

        def preloaded():
            self._stream_some()
            st = self.link.status
            # After END_STREAM nothing more is taken: a waypoint still not
            # acknowledged then was lost (rule 7 reports it at the end).
            return st.last_seq == _seq(self.n_sent - 1) or st.end_of_stream

        self._wait(preloaded, timeout_s, "acknowledgement of the preloaded waypoints")

    def run(self, timeout_s=2.0):
        """START, then stream/clock until FINISHED and every tick is in."""
        link = self.link
        self.started = True
        link.control("START", 1 if self.lockstep else 0)
        self._wait(lambda: link.status.state in MOVING or link.status.state == S["FINISHED"],
                   timeout_s, "RUNNING status after START")
        link.last_rx = time.monotonic()
        while True:
            now = time.monotonic()
            self._stream_some()
            self._resend_eos(now)
            if self.lockstep:
                self._maybe_sync(now)
            if self.progress is not None:
                self.progress(self)
            st = link.status
            # The PROGRESS after the FINISHED STATUS has the last tick and
            # the last waypoint reached (the device sends it after, C12).
            if (st.state == S["FINISHED"] and st.tick > 0 and self.rec.ticks >= st.tick
                    and st.progress_since_status):
                self._check_complete()
                return
            self._poll(0.005 if not self.lockstep else 0.002)

    def stop_gently(self, timeout_s=120.0, quick=False):
        """Rule 5: STOP (or QUICK_STOP) and drain until the device rests, it
        falls silent (silence_s) or timeout_s passes: a controlled stop may
        have a whole segment to finish."""
        link = self.link
        self.stopping = True
        quick_sent = quick
        first_interrupts = self.interrupts
        try:
            if link.status.state in MOVING or link.status.state == S["READY"]:
                link.control("QUICK_STOP" if quick else "STOP")
            end = time.monotonic() + timeout_s
            link.last_rx = time.monotonic()
            while (time.monotonic() < end and link.status.state in MOVING
                   and time.monotonic() - link.last_rx < self.silence_s):
                if self.lockstep:  # a quick stop brakes to rest on SYNCs too (app.h C13)
                    self.sync_out = self.sync_out and self.rec.ticks <= self.sync_tick
                    if not self.sync_out and link.status.state in MOVING:
                        self._send_sync(time.monotonic())
                if self.interrupts > first_interrupts and not quick_sent:
                    link.control("QUICK_STOP")    # Ctrl-C again (rule 5)
                    quick_sent = True
                link.drain(0.01)
                link.rejects = [r for r in link.rejects if r["Reason"] != BUSY]
        except (LinkError, OSError):
            pass
