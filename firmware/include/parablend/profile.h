/// The smoothed velocity transition of the paper (section 3.1, eq. (1), Table 2).
///
/// One transition takes a joint from velocity v0 to v1 in a time T. Its jerk
/// is the piecewise-linear pulse of eq. (1): up, down, zero, down, up, so the
/// acceleration rises in a parabolic S from 0 to the peak A, holds A, and
/// falls back to 0:
///
///        a        rise            constant            fall
///        ^          .-'''''''''''''''''''''''''''''''-.
///      A |        .'                                   '.
///        |      .'                                       '.
///      0 +----''                                           ''----> t
///           0  tau 2tau                          T-2tau  T-tau  T
///
/// The four ramp sub-phases (each tau) share (1 - r) of T, the constant
/// acceleration phase takes r*T: 1:1:16:1:1 for the paper's r = 0.8.
///
/// Facts the planner builds on (derived in docs/algorithm.md):
///  (P1) velocity change  v1 - v0 = A * T * (1 + r) / 2, so the mean
///       acceleration is (1 + r)/2 * A;
///  (P2) the acceleration is symmetric in time, so the distance covered is
///       exactly T * (v0 + v1) / 2;
///  (P3) the peak jerk is A / tau = 8 |v1 - v0| / ((1 - r^2) T^2).
///
/// The shortest allowed T for a velocity change x = |v1 - v0| > 0 is
///    T_min(x) = max( x / (amax (1+r)/2),                 -- |a| <= amax
///                    2 min_ramp_ticks dt / (1 - r),      -- each ramp (2 tau) >= min_ramp_ticks ticks
///                    sqrt(8 x / ((1 - r^2) jmax)) )      -- peak jerk <= jmax (if jmax > 0)
/// and T_min(0) = 0 (no transition at all).
#ifndef PARABLEND_PROFILE_H
#define PARABLEND_PROFILE_H

#include "parablend/pb_config.h"

/// Per-joint constants of the transition law, computed once per configuration.
typedef struct {
    pb_real_t amean_deg_s2; ///< (1 + r)/2 * amax: mean acceleration of a full transition
    pb_real_t floor_s;      ///< 2 * min_ramp_ticks * dt / (1 - r): shortest transition
    pb_real_t jerk_k_s2;    ///< 8 / ((1 - r^2) jmax), 0 when there is no jerk limit
    pb_real_t ratio;        ///< r, the constant-acceleration share of a transition
    pb_real_t inv_amean_s2_deg; ///< 1 / amean_deg_s2: the law's divide, once (float
                                ///< builds multiply by it; Cortex-M0+ has no divider)
} pb_trans_law_t;

/// Position offset, velocity and acceleration of a joint inside a piece.
typedef struct {
    pb_real_t s_deg;
    pb_real_t v_deg_s;
    pb_real_t a_deg_s2;
} pb_kin_t;

/// Fills the law from the joint limits. Arguments must already be validated
/// (amax > 0, 0 <= r < 1, jmax >= 0, dt > 0).
void pb_trans_law_init(pb_trans_law_t *law, pb_real_t amax_deg_s2, pb_real_t jmax_deg_s3,
                       pb_real_t ratio, pb_real_t dt_s, uint32_t min_ramp_ticks);

/// pb_trans_time() and which term of the law gives it, as the elasticity
/// *e = x T'(x) / T: 1 for x / abar, 0 for the ramp floor, 1/2 for the jerk
/// limit sqrt(K x) (0 when dv is 0). The closed-form solvers use it for
/// slopes (segment.c). O(1). Inline (here, not in profile.c): the solvers
/// call it a hundred times a segment.
static inline pb_real_t pb_trans_time_e(const pb_trans_law_t *law, pb_real_t dv_deg_s,
                                        pb_real_t *e)
{
    const pb_real_t x = PB_FABS(dv_deg_s);
    *e = PB_R(0.0);
    if (x <= PB_R(0.0)) {
        return PB_R(0.0);
    }
#ifdef PB_REAL_FLOAT
    /* The float targets multiply by the reciprocal (the M0+ divides in
     * software); the double build divides, one instruction on its hosts,
     * rounded as the reference rounds it (test_reference's agreement). */
    pb_real_t t = x * law->inv_amean_s2_deg;
#else
    pb_real_t t = x / law->amean_deg_s2;
#endif
    *e = PB_R(1.0);
    if (law->floor_s > t) {
        t = law->floor_s;
        *e = PB_R(0.0);
    }
    if (law->jerk_k_s2 > PB_R(0.0)) {
        const pb_real_t tj = PB_SQRT(law->jerk_k_s2 * x);
        if (tj > t) {
            t = tj;
            *e = PB_R(0.5);
        }
    }
    return t;
}

/// Shortest duration of a transition changing the velocity by dv_deg_s
/// (either sign). 0 when dv is 0. O(1).
static inline pb_real_t pb_trans_time(const pb_trans_law_t *law, pb_real_t dv_deg_s)
{
    pb_real_t e;
    return pb_trans_time_e(law, dv_deg_s, &e);
}

/// Largest velocity change whose shortest transition lasts at most dur_s
/// (the inverse of pb_trans_time; 0 when even the ramp floor is longer;
/// rounding may put pb_trans_time of it a little either side of dur_s). O(1).
pb_real_t pb_trans_max_change(const pb_trans_law_t *law, pb_real_t dur_s);

/// Distance covered by the shortest transition between the speeds v0 and v1 (P2).
pb_real_t pb_trans_dist(const pb_trans_law_t *law, pb_real_t v0_deg_s, pb_real_t v1_deg_s);

/// pb_trans_dist() and its derivative in v1 (*slope; 0 at v1 == v0, where
/// the distance jumps: a change of any size lasts the ramp floor). O(1).
pb_real_t pb_trans_dist_slope(const pb_trans_law_t *law, pb_real_t v0_deg_s, pb_real_t v1_deg_s,
                              pb_real_t *slope);

/// Most kinks pb_trans_kinks() gives.
#define PB_TRANS_KINKS 7

/// The speeds v at which Tt(|v - u|) changes its law (docs/algorithm.md 1):
/// v = u, and u -+ the changes x where two of x / abar, F, sqrt(K x) meet.
/// Between them every distance and duration of the planner built from such
/// transitions is smooth, so the closed-form solvers bracket their roots by
/// them (bisect.h pb_root). Writes at most PB_TRANS_KINKS, returns the count.
int pb_trans_kinks(const pb_trans_law_t *law, pb_real_t u, pb_real_t *out);

/// Kinematics at local time u in [0, dur] of a transition from v0 to v1 lasting
/// dur_s (closed form, Table 2; nothing is integrated). dur_s == 0 gives v0.
pb_kin_t pb_trans_eval(pb_real_t ratio, pb_real_t v0_deg_s, pb_real_t v1_deg_s, pb_real_t dur_s,
                       pb_real_t u_s);

#endif
