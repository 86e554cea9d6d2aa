/// parablend application layer: a CAN device speaking docs/protocol.md on top
/// of the planner (planner.h) and the codec (firmware/proto), through a port
/// (port.h). Portable C99, no heap, no globals: the caller owns a pb_app_t.
///
///   pb_app_init(&app, &port, base)  once;
///   pb_app_poll(&app)               often, in the planning context (main
///                                   loop / lowest-priority interrupt):
///                                   drains RX, answers frames, plans (C17);
///   pb_app_on_timer(&app, n, us)    once per wake-up of the servo timer, in
///                                   the tick context (n expirations, us
///                                   late): TIMING's statistics and n clock
///                                   ticks, no planning (C17);
///   pb_app_rate_hz(&app)            after it: the rate the timer must run
///                                   at (the committed RateHz).
/// pb_app_tick() and pb_app_timing() are the two halves of pb_app_on_timer
/// for a port (or a test) that drives them apart; pb_app_step() is a tick
/// for a caller with one context.
///
/// Errors follow parablend/pb_error.h: negative codes, results >= 0.
///
/// The protocol carries 4 joints, so the layer exists only for PB_JOINTS == 4
/// (other builds compile firmware/app/*.c to nothing). The files, one job
/// each, are listed in firmware/app/app_internal.h.
///
/// Choices made where docs/protocol.md is silent:
///  (C1) Clock. pb_app_tick() is the servo clock in timer mode and whenever
///       no lockstep stream runs: one motion tick if RUNNING/STOPPING in
///       timer mode, else housekeeping only. In lockstep RUNNING/STOPPING
///       each accepted SYNC (inside pb_app_poll) is one motion tick and
///       pb_app_tick() only retries queued frames and checks the heartbeat.
///       Periods are counted in clock ticks: PROGRESS every max(1, rate/100),
///       STATUS every max(1, rate/10) ticks (rate = active RateHz, 1000 Hz
///       before any configuration).
///  (C2) "On change" STATUS is coalesced: a change sets a flag, and one
///       STATUS goes out at the end of each pb_app_poll()/pb_app_tick() call.
///       A change of Starved or EndOfStream also counts as a change.
///  (C3) TX full. The 4 SETPOINT frames of a tick are kept until all are
///       queued and retried on every poll/tick; while they wait, a SYNC is
///       refused with BUSY, and in timer mode a new tick replaces them and
///       counts as late (LateTicks). A STATUS that cannot be queued stays due;
///       a REJECT or PROGRESS that cannot be queued is dropped (RejectCount
///       counts every REJECT generated, so the host sees the loss). A TIMING
///       that cannot be queued stays due, like STATUS.
///       Link down (-PB_PORT_ELINK from can_send or can_recv, port.h) is
///       handled like EBUSY: nothing faults, the clock and the motion run on,
///       and sending resumes with the first frame the port takes again. So
///       in timer mode each tick of the outage is lost and counted in
///       LateTicks (its setpoints are never sent late: a servo must not get
///       an old position as a new one), the host sees the hole (TickTag,
///       PROGRESS.Tick) and the motion stays on its planned trajectory, within
///       the limits, and ends at rest as planned. Why not fault: a fault
///       stops the setpoints just as an outage does, but loses the plan;
///       why not pause the clock: the servos already saw the setpoints stop
///       at speed, and resuming from there would be late for every later
///       waypoint. The outage is bounded by the heartbeat (C9): no HEARTBEAT
///       gets through a link that is down, so after HbTimeoutMs the device
///       ends the stream on the last accepted waypoint (STOPPING, then
///       FAULTED HEARTBEAT_TIMEOUT at rest). In lockstep no SYNC arrives, so
///       the motion simply waits. Any other port error (-PB_PORT_EIO: bus-off
///       or a hardware error, on send or receive) faults the device
///       (CAN_ERROR): a node that went bus-off has itself disturbed the bus.
///  (C4) Check order of CONTROL: stop commands (never refused: carried out
///       at any length of 1..8 bytes, only Command is read, so a host of any
///       version, or a panic button on the bus, can stop the arm), length,
///       unknown Command (UNKNOWN_VALUE), version, session (C14: START and
///       END_STREAM), unknown StartMode (START), state. StartMode of other
///       commands is ignored.
///  (C5) CONFIG: length, state, unknown Item (UNKNOWN_VALUE, also items in
///       the gaps of the table), then the value (VALUE_RANGE, Info 0). COMMIT:
///       state, version, completeness (VmaxN and AmaxN only: every other
///       item has a default, staged by pb_app_init), ranges (pb_config_check failure:
///       Info 0; Qmin >= Qmax: Info = that QMIN item). Staged values survive
///       a refused COMMIT. HB_TIMEOUT_MS is part of the configuration.
///  (C6) Seq 0 in READY/RUNNING is BAD_STATE (the state table), not SEQUENCE,
///       except where it is the next Seq (LastSeq 65535): Seqs wrap (C15).
///       START_MISMATCH compares with the last setpoint to 1e-4 deg plus 1 %
///       slack for float decoding.
///  (C7) ReachedSeq: Seq 0 is "reached" when the stream opens (the joints
///       are there); after that it is the Seq the planner reports reached
///       (each waypoint is pushed with its Seq as pb_waypoint_t.tag, and
///       pb_tick names the tag on the tick that reaches it).
///  (C8) STOP in RUNNING is the core's controlled stop (pb_stop): the segment
///       running is finished and, if it ends at speed, the next one is
///       replanned to end at rest; the waypoints after it are dropped (their
///       Seqs are never reached), then FINISHED. Waypoints after STOP are
///       refused (BAD_STATE). Should pb_stop fail, the stream is ended
///       (pb_end_stream) and the accepted waypoints are run.
///  (C9) Heartbeat: the timeout counts from entering READY or the last valid
///       HEARTBEAT, whichever is later; checked only when the port has now_us.
///       In READY it faults at once. While moving the host is gone but the
///       arm must not jump: the stream is ended there (pb_end_stream), the
///       device goes STOPPING with FaultCode HEARTBEAT_TIMEOUT reported at
///       once, runs to rest on the last waypoint accepted, and then goes
///       FAULTED (after the setpoints of that last tick).
///  (C10) Frames with a device -> host offset (0x2..0x8, 0xC, 0xD) are ignored
///       (no REJECT), as are frames outside the block; 0xE..0xF are reserved
///       (UNKNOWN_ID). A receive overflow reported by the port
///       (-PB_PORT_EOVERFLOW) counts in RxOverflows.
///  (C11) TIMING. pb_app_timing() accumulates only while RUNNING/STOPPING in
///       timer mode: there the port's timer is the motion clock. A lockstep
///       stream ticks on the host's SYNC, so nothing counts and TIMING
///       reports zeros. The counters reset at START. TIMING is queued just
///       before each periodic STATUS (C1) while RUNNING/STOPPING, and once
///       more, with the final numbers, just before the STATUS that reports
///       FINISHED or FAULTED entered from RUNNING/STOPPING. A port without
///       a deadline-driven timer never calls pb_app_timing(): zeros too.
///  (C12) Frame order and the lockstep answer. Each flush queues the tick's
///       SETPOINT frames, then TIMING, STATUS, and PROGRESS last. In a
///       lockstep stream every tick sends a PROGRESS (Tick = that tick), so
///       the answer to a SYNC is: 4 SETPOINTs, [TIMING], [STATUS], PROGRESS.
///       The host knows the answer is complete, with the STATUS that reports
///       a freed slot already in, before it sends its next waypoint or SYNC:
///       that makes a lockstep run deterministic (the planner sees the
///       waypoints exactly as the planner CLI pushes them).
///  (C13) QUICK_STOP in RUNNING/STOPPING is the core's quick stop
///       (pb_quick_stop): every joint brakes from its last setpoint as fast
///       as its limits allow (|a| <= amax, jerk <= amax / (max(MinRampTicks,
///       2) dt) and <= jmax, |v| <= vmax), each on its own, so the arm
///       leaves the path; the queued waypoints are dropped (their Seqs are
///       never reached). The device goes STOPPING with FaultCode QUICK_STOP
///       reported at once, keeps sending setpoints (one per clock tick, or
///       per SYNC in lockstep) down to rest, and goes FAULTED after the
///       setpoints of the tick that reaches rest, the mechanism of C9
///       (which a quick stop also overrides: a heartbeat timeout's stop to
///       the last waypoint becomes the quick one). In any other state
///       nothing moves and QUICK_STOP faults at once. STOP while quick
///       stopping has no effect.
///  (C14) Session. A valid COMMIT binds the device to its Session token
///       (session below, 0 at boot). START, END_STREAM and SYNC with another
///       Session are refused with SESSION (Info = the bound session, so a
///       host sees whether the refused frame was its own), before the state
///       checks; a SYNC refused so ticks nothing. Not checked: stops (C4),
///       FAULT_RESET (the recovery of a device whose host died, by a new
///       host that then sends its own COMMIT), HEARTBEAT and WAYPOINT (no
///       room in their frames; a second host's waypoints are refused by
///       Seq, part order or state, and its CONFIG items wait for its COMMIT,
///       which a moving device refuses).
///  (C15) Seq wrap. Seqs count mod 65536 (docs/protocol.md section 5): in
///       READY/RUNNING before END_STREAM the waypoint after Seq 65535 is Seq
///       0 (the device expects LastSeq + 1 = 0), so a stream has any number
///       of waypoints. LastSeq/ReachedSeq 65535 mean "none" only before the
///       first stream opens; in an open stream they are waypoint 65535.
///  (C16) END_STREAM again after it was accepted for this stream (READY,
///       RUNNING, STOPPING, FINISHED with EndOfStream = 1) has no effect and
///       no REJECT, only a STATUS: a host resends it until STATUS.EndOfStream
///       shows it arrived, and a resend that crossed that STATUS is harmless.
///  (C17) Two contexts (issue 13). The tick context (pb_app_on_timer,
///       pb_app_tick: the servo timer's interrupt, at the highest priority
///       of the application) only ticks the planner (planner.h T1: it
///       selects and evaluates segments already prepared) and sends the
///       setpoints and the periodic frames. The planning context
///       (pb_app_poll, pb_app_plan: the main loop or the lowest-priority
///       interrupt) decodes frames, pushes, ends, stops, plans and checks
///       the heartbeat. Where the tick can preempt the poll, the port's
///       tick_lock/tick_unlock (port.h) hold it off while the poll works on
///       one frame, and let it in between frames and around every planner
///       call (pb_push, pb_end_stream, pb_stop, pb_service: lock-free with
///       the tick, handoff.h), so a burst of 192 frames with 16 pushes
///       delays a tick by one frame's handling at most, never by a plan.
///       In lockstep a SYNC's tick runs in the poll, after pb_service.
///  (C18) REPORT (CONTROL Command 6): accepted in every state and not bound
///       to a Session (it changes nothing: `parablend status` reads a device
///       it does not drive), version checked. It makes a STATUS, a PROGRESS,
///       a TIMING (the last stream's numbers) and the REPORT frames due:
///       HELD_Q1_Q2, HELD_Q3_Q4 (held_q, the last setpoint computed, which
///       START_MISMATCH compares with; Valid = held_valid), then the active
///       value of every CONFIG item (Valid = cfg_valid), 27 frames, one per
///       flush (poll or clock tick; report_next is the next one), so that
///       they never crowd out the setpoints of a tick: 27 ms at 1 kHz. A
///       REPORT while one is under way starts it again.
///  (C19) TelemetryEvery N (CONFIG item 5, default 1): every tick is computed
///       as before (the motion, PROGRESS.Tick, ReachedSeq, Starved and
///       SatTicks do not change), but the four SETPOINT frames are queued
///       only for a tick that is a multiple of N, and for the tick that ends
///       the motion at rest (FINISHED or the fault at rest), so the last
///       position is always on the bus. LateTicks counts only ticks that send.
#ifndef PARABLEND_APP_H
#define PARABLEND_APP_H

#include <stdint.h>

#include "parablend/pb_error.h"
#include "parablend/planner.h"
#include "parablend/port.h"
#include "pb_proto.h"

#if PB_JOINTS == PB_PROTO_JOINTS

/// Items that must all be set once before the first COMMIT.
#define PB_APP_N_ITEMS 25

typedef struct {
    pb_config_t pc;                   ///< planner part
    float qmin[PB_PROTO_JOINTS], qmax[PB_PROTO_JOINTS];
    uint32_t hb_timeout_ms;
    uint32_t telemetry_every;         ///< SETPOINT frames every N ticks (C19)
} pb_app_cfg_t;

/// The device. The caller owns it (static storage: it holds the planner),
/// and every field is PRIVATE to firmware/app: a port reads the device only
/// through the accessors below (pb_app_state(), ...), never the fields, and
/// writes nothing in it but through the functions of this header. The
/// layout is here only so that the caller can own the storage (and the unit
/// tests, like libcanard's, may look inside).
typedef struct pb_app {
    pb_port_t port;
    uint32_t base;
    pb_app_cfg_t active, staged;
    uint32_t items_set;               ///< bit i: item of index i set since boot
    uint8_t cfg_valid;                ///< a COMMIT succeeded since boot
    uint8_t state;                    ///< PARABLEND_CAN_STATUS_STATE_*
    uint8_t fault;                    ///< PARABLEND_CAN_STATUS_FAULT_CODE_*
    uint8_t fault_pending;            ///< STOPPING to rest, FAULTED then (C9, C13)
    uint8_t lockstep, eos, saturated, starved;
    uint16_t session;                 ///< the Session of the last valid COMMIT (C14)
    uint16_t last_seq;                ///< 0xFFFF: none
    uint16_t reached_seq;             ///< 0xFFFF: none
    uint8_t reject_count, late_ticks, sat_ticks, rx_overflows;
    uint32_t lost_ticks;              ///< LateTicks in 32 bits (STATUS saturates at 255): for the port's logs
    pb_planner_t pl;
    pb_proto_wp_asm_t wpa;
    pb_real_t held_q[PB_PROTO_JOINTS];
    uint8_t held_valid;               ///< setpoints sent since boot
    uint32_t sp_tick;                 ///< tick of the last setpoint (PROGRESS.Tick)
    uint8_t sp_data[PB_PROTO_JOINTS][8];
    uint8_t sp_pending;               ///< SETPOINT frames of the last tick not yet queued (0..4)
    uint8_t status_due, progress_due;
    uint32_t clk_status, clk_progress;  ///< clock ticks since the last periodic frame
    uint32_t hb_last_us;
    /* TIMING since START (C11); saturating, so no counter ever wraps. */
    uint32_t tm_missed_ticks;         ///< expirations beyond one per wake-up
    uint32_t tm_worst_lat_us;         ///< worst wake-up latency
    uint64_t tm_sum_lat_us;           ///< for the mean: sum over tm_wakeups
    uint32_t tm_wakeups;              ///< wake-ups counted
    uint8_t timing_due;
    uint8_t bus_error;                ///< a send failed with EIO; app_state.c faults (C3)
    uint8_t report_next;              ///< REPORT frames due from this index + 1; 0: none (C18)
} pb_app_t;

/// Boots the device (IDLE, no configuration; defaults staged). Returns
/// PB_OK, or PB_ERR_ARG for NULL, a port without can_send/can_recv, or a
/// base that pb_proto_base_ok() refuses.
int pb_app_init(pb_app_t *app, const pb_port_t *port, uint32_t base);

/// Drains the port's RX queue and handles every frame. Returns the number
/// of frames read, or a negative error (PB_ERR_ARG for NULL).
int pb_app_poll(pb_app_t *app);

/// One clock tick (C1), tick context (C17): the motion tick and its
/// setpoints, the periodic frames; no frame read, no planning. Returns
/// PB_OK, or PB_ERR_ARG for NULL; the state after it is pb_app_state().
int pb_app_tick(pb_app_t *app);

/// One wake-up of the port's servo timer, tick context (C17): (expirations
/// >= 1) pb_app_timing(expirations - 1, latency_us) and expirations calls
/// of pb_app_tick(): a late wake-up catches up, its missed deadlines
/// counted. expirations 0: nothing. The work is that of expirations ticks,
/// so a port bounds it by what it passes. Returns PB_OK, or PB_ERR_ARG for
/// NULL.
int pb_app_on_timer(pb_app_t *app, uint32_t expirations, uint32_t latency_us);

/// The planning step alone (planning context, C17): pb_service() of the
/// planner, so that the next segment is ready before the running one ends
/// (pb_app_poll() ends with it). A port whose tick and planning share one
/// thread calls it between the ticks of a late wake-up. PB_OK, a planner
/// error (the tick reports it when due: PLANNER_ERROR), PB_ERR_ARG for NULL.
int pb_app_plan(pb_app_t *app);

/// One clock tick for a caller with one context (tests, simulations): the
/// heartbeat check, pb_app_plan(), pb_app_tick(). PB_OK, or PB_ERR_ARG.
int pb_app_step(pb_app_t *app);

/// The accessors: what a port may know of the device.
/// State (PARABLEND_CAN_STATUS_STATE_*), or PB_ERR_ARG for NULL.
int pb_app_state(const pb_app_t *app);
/// FaultCode (PARABLEND_CAN_STATUS_FAULT_CODE_*), or PB_ERR_ARG for NULL.
int pb_app_fault_code(const pb_app_t *app);
/// 1 if the stream runs in lockstep, 0 if not, PB_ERR_ARG for NULL.
int pb_app_is_lockstep(const pb_app_t *app);
/// The rate the servo timer must run at: the committed RateHz, 1000 Hz
/// before any COMMIT (C1; and for NULL). CONFIG is refused while moving, so
/// it changes only between streams.
uint32_t pb_app_rate_hz(const pb_app_t *app);
/// Ticks lost (setpoints never sent, C3) since the stream opened, in 32
/// bits (STATUS.LateTicks saturates at 255), for the port's logs; 0 for NULL.
uint32_t pb_app_lost_ticks(const pb_app_t *app);
/// STATUS.LateTicks; 0 for NULL.
uint32_t pb_app_late_ticks(const pb_app_t *app);

/// Deadline statistics of one wake-up of the port's servo timer, for TIMING
/// (C11): missed_ticks = that wake-up's expirations - 1 (deadlines that got
/// no wake-up of their own), latency_us = how long after its (latest)
/// deadline the wake-up came. Call once per wake-up, before that wake-up's
/// pb_app_tick() calls, so the ticks it drives see it. Accumulated since
/// START while RUNNING/STOPPING in timer mode (else ignored): missed ticks
/// summed, latency maxed and averaged, all saturating (TIMING's 16-bit
/// latencies saturate at 65535 us when sent). Does nothing for NULL.
void pb_app_timing(pb_app_t *app, uint32_t missed_ticks, uint32_t latency_us);

#endif
#endif
