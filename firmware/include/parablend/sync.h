/// Via speeds and profiles chosen once the common duration is known
/// (issue 10 part 1; docs/algorithm.md sec. 1 "Stretched transitions",
/// sec. 3 E, V4', V4k, V5 and sec. 4 R4', R6).
///
/// The paper (sec. 4.1): "the trajectories of the remaining joints are
/// time-scaled accordingly". Choosing a joint's end speed before the
/// segment's duration is known made non-critical joints that enter fast and
/// have little distance dip below both end speeds. These rules choose them
/// knowing the duration (R4', R6) or an estimate of the next one (E, V4',
/// V5), so that a non-critical joint runs a blend or the time-scaled
/// trapezoid wherever one exists:
///  (E)   estimate of M_{k+1}: with the speeds u0 (V1-V3) at P_k and
///        today's via speeds ue2 (V1-V4) at P_{k+1} from there,
///        T2 = ceil_ticks(max_j Tmin(u0_j, ue2_j, |M_{k+1,j}|)) dt;
///  (V4') V4 against T2 and the joint's own ue2 instead of t_next and its
///        target: a joint that stops on P_{k+1} anyway is not held back;
///  (V4k) if that makes M_k longer than today's via speeds do, every joint
///        whose Tmin exceeds today's duration takes the larger speed;
///  (V5)  no dip ahead: the largest x <= ue with d_m(x, ue2, T2) <= |M_{k+1}|,
///        made reachable (V3), kept only if M_k is not lengthened;
///  (R4') no-dip end speed: before each fit over dur, a joint moving at
///        both ends takes the largest ue' <= ue with d_m(us, ue', dur) <= s;
///  (R6)  stretched transitions: after the fit, a blend or split becomes
///        one transition us -> ue as long as the segment allows, a hump
///        one without cruise (both transitions at one mean acceleration).
/// E, V4', V4k and V5 need P_{k+2} (or the end of the stream after
/// P_{k+1}): the planner applies them only then (planner.h T2); R4' and R6
/// need only the segment itself.
///
/// d_m(us, ue, T) = m T + Tt(M - m)(M - m)/2 (m, M the smaller and larger
/// end speed) is the least distance covered in T without a dip; it grows
/// with either speed, so each "largest x" above is one boundary.
///
/// Work: every function is bounded (a fixed number of via-rule and Tmin
/// evaluations per joint, one bisection of PB_BISECT_STEPS d_m evaluations
/// where a no-dip speed is lowered). No heap, no recursion.
#ifndef PARABLEND_SYNC_H
#define PARABLEND_SYNC_H

#include "parablend/segment.h"

/// The stages of the via rule at one waypoint that depend only on the two
/// moves around it and their targets (via.h: pass, V1-V2's u2 and V4's
/// u4 against next_lower_bound; not V3, which depends on the speed the
/// move before is entered with). pb_sync_vias keeps the last it solved
/// here, with those inputs as its key: the plan of M_k solves them at
/// P_{k+1} (E, lvl 1), and the plan of M_{k+1} needs them at its own P_k
/// (lvl 0) from the same inputs, so it takes them instead, the same bits;
/// V3 too, if it enters the move before at the speed E assumed, and E's
/// Tmin of the move after, if the plan asks for it with the same speeds.
/// A key that differs in any input is solved again (a refused push, a
/// stop, another stream). The caller owns it (pb_planner_t).
typedef struct {
    pb_real_t d0_deg[PB_JOINTS];      ///< key: the move before the waypoint (signed)
    pb_real_t d1_deg[PB_JOINTS];      ///< key: the move after it (signed)
    pb_real_t cap0_deg_s[PB_JOINTS];  ///< key: target of the move before
    pb_real_t cap1_deg_s[PB_JOINTS];  ///< key: target of the move after
    pb_real_t stop_cap_deg_s[PB_JOINTS]; ///< V1-V2 (pb_via_stop_cap)
    pb_real_t next_fit_deg_s[PB_JOINTS]; ///< V4 (pb_via_next_fit) from it
    pb_real_t u_prev_deg_s[PB_JOINTS];   ///< the speed V3 was last solved from
    pb_real_t reach_deg_s[PB_JOINTS];    ///< V3 (pb_via_reach) of V4 from it
    pb_real_t tm_us_deg_s[PB_JOINTS];    ///< E's Tmin of the move after: from this speed,
    pb_real_t tm_ue_deg_s[PB_JOINTS];    ///< to this one,
    pb_real_t tm_dist_deg[PB_JOINTS];    ///< over this distance,
    pb_real_t tm_cap_deg_s[PB_JOINTS];   ///< with this target:
    pb_real_t tm_time_s[PB_JOINTS];      ///< pb_seg_min_time (pb_sync_min_time)
    uint8_t pass[PB_JOINTS];
    uint8_t valid;                    ///< 0 after pb_sync_memo_init
} pb_sync_memo_t;

/// Empties a memo (pb_init).
void pb_sync_memo_init(pb_sync_memo_t *m);

/// What the planner knows of the segment it plans, M_k = q[0] -> q[1], and
/// the waypoints after it.
typedef struct {
    const pb_trans_law_t *law;   ///< [PB_JOINTS]
    const pb_real_t *vmax_deg_s; ///< [PB_JOINTS]
    pb_real_t dt_s;
    uint32_t rate_hz;
    uint32_t known;              ///< waypoints known from P_k on: 1 (to rest), 2 or 3
    const pb_real_t *q[4];       ///< start, P_k, P_{k+1}, P_{k+2}: q[i] valid for i <= known
    pb_real_t cap[3][PB_JOINTS]; ///< targets of M_k, M_{k+1}, M_{k+2} (valid as q)
    pb_sync_memo_t *memo;        ///< pb_sync_vias' stages kept (NULL: none)
} pb_sync_ctx_t;

/// (R3) whole ticks covering dur_s: max(1, ceil(dur f - 1e-9 - dur f PB_TICK_REL)).
pb_real_t pb_sync_ticks(uint32_t rate_hz, pb_real_t dur_s);

/// The stages of the via rule at P_k that pb_sync_vias (lvl 0) finds and
/// pb_sync_ahead uses again: V1-V2's speed (via.h pb_via_stop_cap) and its
/// V3 (E's speed), for the joints that pass P_k (0 for the others).
typedef struct {
    pb_real_t stop_cap_deg_s[PB_JOINTS];
    pb_real_t free_deg_s[PB_JOINTS];
    pb_real_t tmin_s[PB_JOINTS]; ///< Tmin of M_k with today's via speeds (the caller's, R3)
} pb_sync_stage_t;

/// Today's via speeds (V1-V4, via.h) at P_{k+lvl} of the joints that pass it,
/// entering M_{k+lvl} at speeds us: ue[j] (0 for a joint that stops there,
/// and for every joint when the waypoint after it is not known), pass[j] 1
/// for a joint passing it. lvl 0 or 1. st: where to keep the stages for
/// pb_sync_ahead (NULL: not kept).
void pb_sync_vias(const pb_sync_ctx_t *c, int lvl, const pb_real_t us[PB_JOINTS],
                  pb_real_t ue[PB_JOINTS], uint8_t pass[PB_JOINTS], pb_sync_stage_t *st);

/// (R3) pb_seg_min_time of joint j over M_k from us to ue, taken from the
/// memo where E solved it with the same inputs (c->memo, pb_sync_memo_t).
pb_real_t pb_sync_min_time(const pb_sync_ctx_t *c, int j, pb_real_t us, pb_real_t ue);

/// E, V4', V4k and V5 for M_k (known == 3, or 2 with the stream ended
/// after P_{k+1}): from today's via speeds ue (pb_sync_vias lvl 0, which
/// kept its stages in st; st->tmin_s the caller's pb_seg_min_time of each
/// joint with them) and the ticks *n_ticks they give, the chosen ones
/// in ue and their ticks in *n_ticks. PB_OK (0), or PB_ERR_INTERNAL (-6) if
/// a Tmin fails.
int pb_sync_ahead(const pb_sync_ctx_t *c, const pb_real_t us[PB_JOINTS], pb_real_t ue[PB_JOINTS],
                  const uint8_t pass[PB_JOINTS], const pb_sync_stage_t *st, pb_real_t *n_ticks);

/// d_m(w, x, dur_s): the least distance covered in dur_s from w to x (or x
/// to w) without a dip. O(1).
pb_real_t pb_sync_d_min(const pb_trans_law_t *law, pb_real_t w, pb_real_t x, pb_real_t dur_s);

/// (R4', V5) the largest x' <= x with d_m(w, x', dur_s) <= s_deg + tol
/// (tol = PB_EPS (1 + s)); x itself if x holds or if even x' = 0 does not.
pb_real_t pb_sync_no_dip(const pb_trans_law_t *law, pb_real_t w, pb_real_t x, pb_real_t s_deg,
                         pb_real_t dur_s);

/// (R6) the fitted profile seg (sign +1) of a joint covering s_deg in dur_s
/// with its transitions stretched: a blend or split (m <= c <= M, d_m <= s
/// <= d_M, and cap_deg_s >= M: a target below M binds, the joint slows to it
/// and cruises there, the paper's Fig. 5) becomes one transition of t1 = dur - rest, rest = 2 |s - dur
/// (us + ue)/2| / (M - m), cruising at us before it when (s > dur (us +
/// ue)/2) == (us > ue), else at ue after it; a hump (c > M) becomes one
/// without cruise, c = v + sqrt(((v - us)^2 + (v - ue)^2)/2) with v = s/dur
/// (the larger root of dur c^2 - 2 s c + s (us + ue) - dur (us^2 + ue^2)/2),
/// t1 = (c - us)/a, t2 = (c - ue)/a, a = (2c - us - ue)/dur,
/// kept only if c <= cap_deg_s and each transition lasts at least its Tt.
/// Anything else (a dip, equal end speeds) is left as it is. O(1).
void pb_sync_stretch(const pb_trans_law_t *law, pb_seg_t *seg, pb_real_t s_deg, pb_real_t dur_s,
                     pb_real_t cap_deg_s);

#endif
