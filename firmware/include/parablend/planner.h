/// parablend planner: streaming multi-joint interpolation (paper sections 3-4).
///
/// The caller owns one pb_planner_t (static or on the stack); the library
/// keeps no globals and never allocates. Waypoints are pushed one at a time
/// into a ring of PB_RING_CAP slots; pb_tick() is called once per servo tick
/// and returns every joint's position, velocity and acceleration.
///
/// Rules the planner implements (docs/algorithm.md has the derivations):
///  (R1) Segment k runs from waypoint k-1 to waypoint k and is planned with
///       its lookahead once waypoints k+1 and k+2 are known, or the stream
///       has ended, and it is the next segment (T2): the triple
///       (M_{k-1}, M_k, M_{k+1}) of section 3.3, with virtual zero segments
///       before the first and after the last waypoint, and M_{k+1}'s
///       duration estimated from M_{k+2} (sync.h E).
///  (R2) Each joint's speed at waypoint k follows the via rule of via.h,
///       with V4 replaced by V4' and V4k and followed by V5 when the
///       lookahead is complete (sync.h: no dip ahead).
///  (R3) Synchronisation (section 4.1): the segment lasts the longest of the
///       joints' shortest times, rounded UP to whole ticks:
///           n_k = max(1, ceil(T_k * rate - 1e-9))
///       so every waypoint is reached by all joints on the same tick, and the
///       setpoint of that tick is the waypoint itself.
///  (R4) Every joint is refit to exactly n_k ticks (segment.h), first with
///       the end speed that needs no dip (sync.h R4'), then its transitions
///       stretched over the spare time (sync.h R6); a joint that
///       would still arrive too fast lowers its speed at waypoint k (the
///       largest speed that fits, as the bisection of docs/algorithm.md
///       defines it, found in closed form); if none fits the segment
///       grows by max(1, n_k/16) ticks and all joints are refit (bounded).
///  (R5) Starved (the next waypoint unknown, no end of stream) when a segment
///       must start, the segment is planned to end at rest on its waypoint.
///  (R6) Position, velocity and acceleration are continuous at every
///       waypoint: transitions start and end at zero acceleration, and the
///       speed a segment ends with is the one the next starts with.
///  (R7) Legs (leg.h; docs/algorithm.md sec. 6, L1-L6): short steps on one
///       straight line (no joint reversing; one moving alone is a line
///       too) are joined at push into one segment whose joints move in
///       proportion along the line; its
///       inner waypoints are passed exactly in space, not on a tick, and
///       use no ring slot. Their tags are not reported: pb_tick reports a
///       leg's end only (a caller counting tags by difference, as the CAN
///       host does, counts them all). The segment before a leg ends with
///       the leg's direction (L4). R3-R5 hold for every other waypoint.
///
/// Two contexts (issue 13). The tick context calls only pb_tick(); the
/// planning context calls everything else (pb_init first, before the tick
/// runs, then pb_push, pb_end_stream, pb_stop, pb_quick_stop, pb_free_slots
/// and pb_service). They meet only in the handoff (handoff.h, lock-free,
/// each field written by one side), so the tick may preempt planning at any
/// point (an interrupt over a main loop) or run beside it:
///  (T1) pb_tick() only evaluates: it starts a segment by selecting a buffer
///       the planning side prepared (pieces built, piece.h), evaluates one
///       polynomial piece per joint (preparing a piece that starts inside
///       the segment, O(1)), applies posted commands, and never plans.
///  (T2) Lazy planning: the planning side plans only the NEXT segment (the
///       one after the running one), in up to three variants: with its
///       lookahead (R1) when the two waypoints after it are there or the
///       stream has ended; seeing only the waypoint after it (sync.h: V1-V4,
///       no E or V5), planned by pb_service while the one after that has
///       not come (pb_push waits for it, and for P_{k+3} before it plans
///       the lookahead variant: P_{k+2} may still become a leg, R7); and
///       to rest (R5) while the waypoint after it is not yet there (or
///       another plan failed). A
///       stream that keeps ahead of the motion costs one plan per segment.
///       A tick that must start a segment takes the lookahead variant if it
///       is ready, else the one-waypoint one, else the to-rest one
///       (starved, R5: only a selection). Later waypoints wait in the ring,
///       unplanned, as lookahead.
///  (T3) pb_stop() and pb_quick_stop() post commands that take effect at the
///       next tick boundary; pb_free_slots() and pb_push() see their effect
///       at once.
///  (T4) If the planning side falls behind (no variant ready when a segment
///       must start from speed), pb_tick() returns PB_ERR_LATE and changes
///       nothing; from rest it holds (PB_STARVED) until one is ready.
/// A caller with one context (the CLI, tests, a simulation) calls pb_step()
/// instead of pb_tick(): pb_service(), then pb_tick(); its setpoints are the
/// ones the planner gave before the split, tick for tick.
///
/// Work per call: pb_tick() is O(1) per joint, no plan (T1); pb_push(),
/// pb_end_stream(), pb_stop() and pb_service() plan at most one segment, in
/// at most two of its variants (T2; each variant one bounded search, R4);
/// pb_quick_stop() plans no segment: one closed-form brake per joint
/// (brake.h), which pb_tick() then evaluates, O(1) per joint. Every loop is
/// bounded. plans_total (pb_planner_t) counts the plans;
/// tests/unit/core/test_bounded_work.c checks these bounds over random
/// streams that starve the planner, and `make bench` measures the cost
/// (tests/bench/bench_core.c; callgrind, host double build): pb_tick() 311
/// instructions (paper case, mean), the largest 3,606 (a segment start; 100
/// random cases of the property suite, seed 1); planning 14,224 per
/// waypoint in the calls that plan (pb_push, pb_end_stream and the
/// pb_service calls that plan, each segment's pieces prepared there; paper
/// case), 9,420 on a random 150-waypoint path (the via rule's stages and
/// E's Tmin at P_{k+1} kept for the next segment's plan, sync.h
/// pb_sync_memo_t; 17,767 and 12,024 before it); the largest planning call
/// 47,717 (a pb_service). Every search is
/// bounded (bisect.h: kinks, PB_ROOT_STEPS Newton steps, PB_BISECT_STEPS
/// fallback; R4 at most 64 attempts).
#ifndef PARABLEND_PLANNER_H
#define PARABLEND_PLANNER_H

#include "parablend/segment.h"
#include "parablend/sync.h"
#include "parablend/piece.h"
#include "parablend/brake.h"
#include "parablend/handoff.h"
#include "parablend/core_error.h"
#include "parablend/leg.h"

/// Largest |position| accepted, in degrees.
#define PB_Q_MAX_DEG PB_R(1e5)

/// pb_tick() results (>= 0).
enum {
    PB_RUNNING = 0,  ///< moving through the planned segments
    PB_STARVED = 1,  ///< at rest on the last waypoint, waiting for more
    PB_FINISHED = 2  ///< end of stream told and the last waypoint reached
};

typedef struct {
    pb_real_t vmax_deg_s[PB_JOINTS];   ///< > 0
    pb_real_t amax_deg_s2[PB_JOINTS];  ///< > 0
    pb_real_t jmax_deg_s3[PB_JOINTS];  ///< >= 0; 0 = no jerk limit (the paper)
    pb_real_t ratio;                   ///< r in [0, 1): constant-acceleration share (paper 0.8)
    uint32_t rate_hz;                  ///< servo rate, 50 .. 20000
    uint32_t min_ramp_ticks;           ///< shortest acceleration ramp in ticks, 0 .. 1000 (default 4)
} pb_config_t;

typedef struct {
    pb_real_t q_deg[PB_JOINTS];
    pb_real_t speed_deg_s;  ///< target speed of the segment ending here; 0 = none (vmax)
    uint32_t tag;           ///< the caller's own (e.g. a sequence number): reported back
                            ///< in pb_setpoint_t on the tick that reaches this waypoint
                            ///< (not for a waypoint inside a leg, R7)
} pb_waypoint_t;

typedef struct {
    uint32_t tick;                  ///< 1 for the first call after pb_init
    pb_real_t q_deg[PB_JOINTS];
    pb_real_t v_deg_s[PB_JOINTS];
    pb_real_t a_deg_s2[PB_JOINTS];
    uint32_t reached_tag;           ///< tag of the waypoint reached on this tick (if reached)
    uint8_t reached;                ///< 1 on the tick that reaches a waypoint (R3), else 0
} pb_setpoint_t;

/// One ring slot: a waypoint, until the segment ending on it is planned
/// (T2): 24 bytes in float with 4 joints.
typedef struct {
    pb_real_t q_deg[PB_JOINTS];
    pb_real_t speed_deg_s;
    uint32_t tag;        ///< pb_waypoint_t.tag, reported when the segment ends on it
} pb_slot_t;

/// One planned segment, compact (segment.h pb_seg_pack_t), before the
/// planning side prepares its pieces into the handoff.
typedef struct {
    uint32_t n_ticks;
    pb_seg_pack_t seg[PB_JOINTS];
    pb_real_t v_end_deg_s[PB_JOINTS];  ///< signed speed it ends with
} pb_plan_out_t;

typedef struct pb_planner {
    pb_config_t cfg;
    pb_trans_law_t law[PB_JOINTS];
    pb_real_t dt_s;
    /* Planning context's (written by it only, H1). */
    pb_slot_t ring[PB_RING_CAP];      ///< waypoint i in ring[i % PB_RING_CAP]
    uint8_t leg_n[PB_RING_CAP];       ///< (L1, L2) waypoints the segment ending on
                                      ///< ring[i] spans after its start if it is a
                                      ///< leg (leg.h), 0 for an ordinary one
    uint32_t wp_n;                    ///< waypoints pushed and kept
    volatile uint32_t pushed;         ///< wp_n as the tick sees it
    volatile uint8_t ended;           ///< end of stream told (or a stop posted)
    uint32_t nx;                      ///< the next segment: `started` as last seen
    pb_real_t plan_q_deg[PB_JOINTS];  ///< where segment nx starts
    pb_real_t plan_v_deg_s[PB_JOINTS]; ///< signed speed it starts with
    pb_real_t norm_v_deg_s[PB_JOINTS]; ///< end speed of nx's lookahead variant
    pb_real_t next_v_deg_s[PB_JOINTS]; ///< end speed of nx's variant that saw P_{k+1} only
    pb_plan_out_t out;                ///< the last segment planned (plan_slot)
    pb_sync_memo_t memo;              ///< the via rule's stages last solved (sync.h)
    pb_brake_t brake[PB_JOINTS];      ///< quick stop: each joint's brake (posted, then frozen)
    uint8_t stop_wait;                ///< a stop posted, its answer not yet seen
    uint8_t qs_want;                  ///< a quick stop asked for, its brakes not yet taken
    uint8_t stopped;                  ///< pb_stop or pb_quick_stop called since pb_init
    /* Statistics (read-only for the caller; the bounded-work tests and the
     * bench read them). Every segment is planned by one bounded search (R4),
     * so the number of plans per call bounds a call's work. */
    uint32_t plans_total;     ///< segment variants planned since pb_init (wraps at 2^32)
    /* The link (handoff.h). */
    pb_handoff_t ho;
    /* Tick context's. */
    pb_real_t pos_deg[PB_JOINTS];     ///< last setpoint position
    pb_real_t vel_deg_s[PB_JOINTS];   ///< last setpoint velocity (a quick stop starts there)
    pb_real_t acc_deg_s2[PB_JOINTS];  ///< last setpoint acceleration
    uint32_t tick;
    uint32_t seg_tick;   ///< ticks done in the running segment
    uint32_t brake_tick; ///< ticks since the quick stop
    uint32_t stop_n;     ///< stopping: segments run when at rest
    uint8_t active;      ///< a segment runs (ho.buf[ho.run_buf])
    uint8_t braking;     ///< a quick stop is running
    uint8_t stopping;    ///< a stop or quick stop was taken: no segment from stop_n on
    uint8_t stop_rest;   ///< segment stop_n - 1 starts with its to-rest variant
} pb_planner_t;

/// Default configuration: the paper's limits (10 deg/s, 20 deg/s^2, r 0.8),
/// no jerk limit, 1 kHz, 4-tick ramps.
void pb_config_default(pb_config_t *cfg);

/// PB_OK or PB_ERR_CONFIG: every value finite, vmax in [1e-6, 1e5], amax in
/// [1e-6, 1e7], jmax 0 or >= 1e-6, 0 <= r < 1 (r <= 0.99), rate 50..20000 Hz,
/// min_ramp_ticks <= 1000.
int pb_config_check(const pb_config_t *cfg);

/// Starts a planner at rest at q0_deg. PB_ERR_ARG for NULL or a bad q0,
/// PB_ERR_CONFIG for a bad configuration (p is then unusable). Planning
/// context, while the tick is not running on p.
int pb_init(pb_planner_t *p, const pb_config_t *cfg, const pb_real_t q0_deg[PB_JOINTS]);

/// Appends a waypoint (or extends the last segment with it into a leg, R7:
/// then no slot is used and nothing is planned). PB_ERR_ARG: NULL, NaN/Inf, |q| > PB_Q_MAX_DEG or a
/// negative speed; PB_ERR_FULL: no free slot; PB_ERR_STATE: after end of
/// stream; PB_ERR_RANGE: the next segment (T2), whose lookahead it
/// completes (or whose one-waypoint variant it allows when the to-rest one
/// failed), would be too long. On any error nothing changes. A segment
/// further ahead is planned later (pb_service), and its failure is then
/// pb_service's (and pb_tick's when that segment is due).
int pb_push(pb_planner_t *p, const pb_waypoint_t *wp);

/// No more waypoints will come: the last one is reached at rest. PB_ERR_RANGE
/// when that last segment would be too long; on any error nothing changes
/// (the stream stays open).
int pb_end_stream(pb_planner_t *p);

/// Controlled stop: come to rest within the limits as soon as the plan
/// allows, on a waypoint: the segment running is finished, and when it ends
/// at speed, the next one is replanned to end at rest; every later waypoint
/// is dropped (pb_free_slots() grows), and the stream is ended (pb_tick()
/// then gives PB_FINISHED at rest). At rest or between segments at rest it
/// finishes where it is. PB_ERR_RANGE / PB_ERR_INTERNAL if the stop segment
/// cannot be planned; on any error nothing changes. Posted (T3): the tick
/// takes it at its next boundary; the stop segment is the next segment's
/// to-rest variant, already planned (T2).
int pb_stop(pb_planner_t *p);

/// Quick stop: every joint comes to rest as fast as its limits allow, from
/// the state of the last setpoint (brake.h, the time-optimal jerk-limited
/// stop: |a| <= amax, |jerk| <= J with J = amax / (max(min_ramp_ticks, 2) dt),
/// and J <= jmax when a jerk limit is set; |v| <= vmax). The joints stop
/// independently, each as fast as it can: the arm leaves the path between
/// the waypoints (and the joints no longer arrive together), so this is
/// the stop for when the time matters more than the path. Every queued
/// waypoint is dropped (pb_free_slots() is PB_RING_CAP) and the stream is
/// ended: pb_push() is refused (PB_ERR_STATE). pb_tick() then evaluates the
/// brakes, t = ticks since the quick stop * dt, O(1) per joint, PB_RUNNING
/// until every joint is at rest, PB_FINISHED on that tick and after it
/// (holding the position). Again while braking: no change. At rest it
/// finishes where it is. pb_init() starts anew as usual. PB_ERR_ARG for NULL.
/// Posted (T3): the brakes are planned here from the last setpoint (read
/// under the handoff's seqlock) and the tick takes them at its next boundary
/// if no setpoint came since; else pb_service() plans them again.
int pb_quick_stop(pb_planner_t *p);

/// Free slots for pb_push().
uint32_t pb_free_slots(const pb_planner_t *p);

/// The planning context's step (T2): takes note of what the tick did, and
/// plans the next segment if a variant of it is missing and can be planned
/// (at most one segment, two of its variants); retries a quick stop whose
/// brakes the tick could not take. Call it often (a main loop, each poll):
/// a segment must be planned before the one running ends. PB_OK, or the
/// error of a lookahead plan that failed (PB_ERR_RANGE, PB_ERR_INTERNAL;
/// pb_tick() returns it too when that segment is due). PB_ERR_ARG for NULL.
int pb_service(pb_planner_t *p);

/// Advances one servo tick and writes the setpoint; on the tick that reaches
/// a waypoint (the last tick of its segment, R3) out->reached is 1 and
/// out->reached_tag is that waypoint's tag (a waypoint dropped by a stop is
/// never reported, nor one inside a leg, R7). Returns PB_RUNNING,
/// PB_STARVED or PB_FINISHED, or a negative error (PB_ERR_ARG for NULL;
/// the error of the plan of the segment due; PB_ERR_LATE, T4). Tick context
/// only (T1): O(1) per joint, never plans.
int pb_tick(pb_planner_t *p, pb_setpoint_t *out);

/// One tick for a caller with a single context: pb_service(), then
/// pb_tick() (whose result it returns).
int pb_step(pb_planner_t *p, pb_setpoint_t *out);

#endif
