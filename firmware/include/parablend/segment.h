/// One joint's motion over one segment (between two waypoints), sections 3.1-3.2.
///
/// Along the direction of motion (sign) every speed is >= 0 and the profile is
/// five pieces, any of which may be empty:
///
///   speed
///     ^   us ____                                  ____ ue
///     |          \  T1      c (cruise)     T2     /
///     |           \_________________________ ___/
///     |   cruise   trans.      cruise       trans.
///     +----ta-----|--t1--|-------tc-------|--t2--|--> t      ta + t1 + tc + t2 = T
///
///  - "c profiles": ta = 0, a transition us -> c, cruise at c, a transition
///    c -> ue, each transition as short as pb_trans_time() allows. c below
///    both ends is a dip (D), between them a blend (B), above both a hump (H).
///  - "split profiles" (S): cruise at us for ta, one transition us -> ue,
///    cruise at ue for tc (t2 = 0, c = ue). They fill the distances between
///    "all the time at min(us,ue)" and "all the time at max(us,ue)" when the
///    shortest transitions leave no room for a blend.
///
/// The joint never moves against the segment's direction (all speeds >= 0),
/// so it cannot overshoot either waypoint; a hold (sign 0) does not move.
#ifndef PARABLEND_SEGMENT_H
#define PARABLEND_SEGMENT_H

#include "parablend/profile.h"

/// A profile as the solvers give it (sign +1) and the planner signs it.
typedef struct {
    pb_real_t sign;              ///< +1 or -1 along the motion, 0 for a hold
    pb_real_t us_deg_s;          ///< speed at the start waypoint (>= 0)
    pb_real_t c_deg_s;           ///< cruise speed (>= 0)
    pb_real_t ue_deg_s;          ///< speed at the end waypoint (>= 0)
    pb_real_t ta_s, t1_s, tc_s, t2_s; ///< piece durations (see the picture)
} pb_seg_t;

/// What the planner keeps of a refit profile (pb_seg_fit, then R6 of
/// sync.h, which may stretch the transitions) of a known duration until it
/// prepares its pieces: the three speeds, ta and the two transitions'
/// durations. tc follows from them by the rules that built the profile, so
/// pb_seg_unpack() gives back the very same numbers (the same operations
/// on the same inputs):
///   c == ue (split profiles, stretched or not, and c profiles with
///        c == ue, where ta = 0): tc = max(max(dur - t1, 0) - ta, 0)
///   else tc = max(dur - t1 - t2, 0)
/// The sign is the segment's direction (the planner knows it from the
/// waypoints). 24 bytes a joint in float, kept for one segment only (the
/// one just planned, planner.h pb_plan_out_t).
typedef struct {
    pb_real_t us_deg_s, c_deg_s, ue_deg_s, ta_s;
    pb_real_t t1_s, t2_s;  ///< Tt(c - us), Tt(c - ue), or longer (R6)
} pb_seg_pack_t;

/// Result of pb_seg_fit().
enum { PB_FIT_OK = 0, PB_FIT_TOO_FAST = 1, PB_FIT_TOO_SLOW = -1 };

/// Shortest time for a joint to cover the distance s_deg > 0 starting at
/// speed us and ending at speed ue, cruising at no more than ccap (the
/// segment's target speed; it yields only when the boundary speeds leave no
/// room to slow down to it). Fills *seg with that profile (sign +1) if seg is
/// not NULL. s_deg <= 0 gives 0. Bounded work: at most one bisection.
pb_real_t pb_seg_min_time(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s_deg,
                          pb_real_t ccap, pb_seg_t *seg);

/// Fits a profile covering exactly s_deg > 0 in exactly dur_s, from us to ue,
/// cruising at no more than ccap where that is possible.
/// Returns PB_FIT_OK and fills *seg (sign +1; the caller sets the sign),
/// PB_FIT_TOO_FAST when even the slowest profile covers more than s_deg in
/// dur_s (lower ue or a shorter segment would be needed), or PB_FIT_TOO_SLOW
/// when no allowed profile covers s_deg in dur_s. Bounded work.
int pb_seg_fit(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s_deg,
               pb_real_t dur_s, pb_real_t ccap, pb_seg_t *seg);

/// Nonzero iff pb_seg_fit() would answer PB_FIT_TOO_FAST; cheaper (no
/// profile is solved). Bounded work.
int pb_seg_too_fast(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s_deg,
                    pb_real_t dur_s);

/// How much more than s_deg the slowest profile covers in dur_s, less the
/// tolerance (docs/algorithm.md 2.2 step 4: d_low - tol - s): > 0 exactly
/// when pb_seg_too_fast() is nonzero; negative (-(1 + s)) when the fit is
/// TOO_SLOW before that test. The root searches over an end speed (V4, R4)
/// run on it. Bounded work.
pb_real_t pb_seg_fast_excess(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue,
                             pb_real_t s_deg, pb_real_t dur_s);

/// Where pb_seg_fast_excess() jumps as a function of one end speed u, the
/// other end speed w and the duration fixed: u = w -+ X where the shortest
/// transition between them starts to fit in dur_s (below it the fit is
/// TOO_SLOW) and where the dip starts to exist (Tt(|u - w|) + F fits: the
/// slowest distance drops). Each is exact to rounding (pb_trans_max_change).
/// The root searches over an end speed (V4, R4) bracket their root by them
/// (bisect.h pb_root_free). Writes the positive ones, at most PB_SEG_JUMPS. O(1).
int pb_seg_excess_jumps(const pb_trans_law_t *law, pb_real_t w, pb_real_t dur_s, pb_real_t *out);

/// Where pb_seg_fast_excess() crosses 0 as a function of one end speed x
/// (either argument; the other end w, s_deg > 0 and dur_s fixed), in closed
/// form: where no transition in it is under the jerk limit, the slowest
/// distance is a quadratic in x on each piece of the law (segment.c), so
/// the root of the piece at x = probe is solved, and accepted if it lies on
/// that piece, inside (lo, hi); else once more on the piece where it lies.
/// Returns 1, *x and the excess's slope there, *slope (> 0), or 0 (a jerk
/// term, a jump, no root on those pieces): the caller searches (bisect.h
/// pb_root_free). *x is the root of the exact quadratic, rounded: it may lie
/// either side of the root of the excess as evaluated (whose own rounding
/// is ~ulp(w T) / slope), so a caller that needs a side checks it, and one
/// that needs that root polishes it (a Newton step with *slope).
/// O(1): four evaluations of the excess at most.
int pb_seg_excess_root(const pb_trans_law_t *law, pb_real_t w, pb_real_t s_deg, pb_real_t dur_s,
                       pb_real_t lo, pb_real_t hi, pb_real_t probe, pb_real_t *x,
                       pb_real_t *slope);

/// A hold: the joint stays where it is.
void pb_seg_hold(pb_seg_t *seg);

/// Kinematics (signed, relative to the start waypoint) at time t_s into the
/// segment. O(1): a few comparisons and one closed-form transition. (The
/// planner's ticks use piece.h, the same closed form prepared per piece.)
pb_kin_t pb_seg_eval(const pb_seg_t *seg, pb_real_t ratio, pb_real_t t_s);

/// Keeps the speeds, ta, t1 and t2 of a profile made by pb_seg_fit() (and
/// pb_sync_stretch()) or pb_seg_hold().
void pb_seg_pack(const pb_seg_t *seg, pb_seg_pack_t *pk);

/// The profile pb_seg_pack() kept, for a segment of dur_s (the duration it
/// was fit to) and direction sign. O(1).
void pb_seg_unpack(const pb_trans_law_t *law, const pb_seg_pack_t *pk, pb_real_t sign,
                   pb_real_t dur_s, pb_seg_t *seg);

#endif
