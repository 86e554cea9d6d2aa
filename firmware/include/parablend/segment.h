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

typedef struct {
    pb_real_t sign;              ///< +1 or -1 along the motion, 0 for a hold
    pb_real_t us_deg_s;          ///< speed at the start waypoint (>= 0)
    pb_real_t c_deg_s;           ///< cruise speed (>= 0)
    pb_real_t ue_deg_s;          ///< speed at the end waypoint (>= 0)
    pb_real_t ta_s, t1_s, tc_s, t2_s; ///< piece durations (see the picture)
    /* Precomputed at plan time so that a tick only evaluates: */
    pb_real_t b1_s, b2_s, b3_s;  ///< piece boundaries ta, ta+t1, ta+t1+tc
    pb_real_t s1_deg, s2_deg, s3_deg; ///< distance covered at b1, b2, b3
    /* The boundaries split into whole ticks and a remainder (pb_seg_set_ticks),
     * so that a tick's time inside a piece is formed without the rounding of
     * "tick * dt" far into a long segment (it matters in float). */
    uint32_t k1, k2, k3;         ///< floor(b / dt)
    pb_real_t f1_s, f2_s, f3_s;  ///< b - k dt
} pb_seg_t;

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

/// A hold: the joint stays where it is.
void pb_seg_hold(pb_seg_t *seg);

/// Kinematics (signed, relative to the start waypoint) at time t_s into the
/// segment. O(1): a few comparisons and one closed-form transition.
pb_kin_t pb_seg_eval(const pb_seg_t *seg, pb_real_t ratio, pb_real_t t_s);

/// Precomputes the tick split of the piece boundaries for pb_seg_eval_tick().
void pb_seg_set_ticks(pb_seg_t *seg, pb_real_t dt_s);

/// As pb_seg_eval() at t = tick * dt_s, with the local time of the piece
/// formed from whole ticks (needs pb_seg_set_ticks() first). O(1).
pb_kin_t pb_seg_eval_tick(const pb_seg_t *seg, pb_real_t ratio, uint32_t tick, pb_real_t dt_s);

#endif
