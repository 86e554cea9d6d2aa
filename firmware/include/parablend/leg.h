/// Legs: exactly collinear runs of waypoints passed at speed (issue 11;
/// docs/algorithm.md sec. 6, rules L1-L6).
///
/// A *leg* is one segment spanning a run P_a .. P_b of waypoints on one
/// straight line in joint space, every joint keeping its direction. All
/// joints move in proportion along it (the paper's time-scaling, sec. 4.1):
///     q_j(t) = P_a,j + u_j s(t),   u = (P_b - P_a) / |P_b - P_a|
/// with s(t) ONE profile of the paper's family (segment.h) for a virtual
/// joint whose law is the tightest of the real joints scaled:
///     Tt_s(x) = max_j Tt_j(|u_j| x)
///       abar_s = min_j abar_j / |u_j|,  K_s = max_j K_j |u_j|,  F_s = F
///     cap_s  = min_j cap_j / |u_j|
/// so each joint's profile, u_j times the scalar one with the same times,
/// holds every limit of that joint by construction (|v_j| = |u_j| s' <=
/// cap_j, each transition lasts >= Tt_j of its change, sec. 1), and the
/// per-tick evaluation (piece.h) runs it unchanged. The inner waypoints are
/// passed in space, exactly (to rounding), by every joint at once, though
/// not on a tick. Joints with u_j = 0 hold.
///
/// This file has the geometry and the scaling; the planner (planner.c)
/// finds legs at push (L1) and plans them (L3-L5).
///
/// Work: every function O(PB_JOINTS), no heap, no recursion.
#ifndef PARABLEND_LEG_H
#define PARABLEND_LEG_H

#include "parablend/segment.h"

/// (L2) A leg spans at most this many waypoints after its start P_a (its
/// end included): no more than the ring holds, so the lookahead a leg
/// stands for never exceeds what the ring could hold.
#define PB_LEG_WP_MAX ((uint32_t)PB_RING_CAP)

/// (L1) Collinearity tolerance, in degrees, for a point at coordinates of
/// magnitude up to qmax: double 1e-9 + 1e-13 qmax; float 1e-6 (1 + qmax)
/// (a few ulps of float at those coordinates).
#ifdef PB_REAL_FLOAT
#define PB_LEG_TOL_DEG(qmax) (PB_R(1e-6) * (PB_R(1.0) + (qmax)))
#else
#define PB_LEG_TOL_DEG(qmax) (PB_R(1e-9) + PB_R(1e-13) * (qmax))
#endif

/// One leg as the planner plans it.
typedef struct {
    pb_real_t u[PB_JOINTS];  ///< unit direction (signed), (P_b - P_a) / |P_b - P_a|
    pb_real_t len_deg;       ///< |P_b - P_a| (Euclidean, degrees): the scalar's distance
    pb_trans_law_t law;      ///< the virtual joint's law (Tt_s)
    pb_real_t cap_deg_s;     ///< the virtual joint's target, min_j cap_j / |u_j|
} pb_leg_t;

/// (L1) 1 if x extends the line a -> b beyond b: every coordinate of x lies
/// within PB_LEG_TOL_DEG of the line through a and b, (x - b).(b - a) > 0,
/// and no joint reverses ((x - b)_j (b - a)_j >= 0; one that holds on
/// a -> b holds on b -> x, so a run along one axis, a grid path's step, is
/// a line too). 0 otherwise, also when a == b or x == b. O(PB_JOINTS).
int pb_leg_extends(const pb_real_t a_deg[PB_JOINTS], const pb_real_t b_deg[PB_JOINTS],
                   const pb_real_t x_deg[PB_JOINTS]);

/// The leg a -> b (a != b) for joints with laws law[] and targets
/// cap_deg_s[] (the segment's, planner targets). O(PB_JOINTS).
void pb_leg_make(pb_leg_t *leg, const pb_trans_law_t law[PB_JOINTS],
                 const pb_real_t cap_deg_s[PB_JOINTS], const pb_real_t a_deg[PB_JOINTS],
                 const pb_real_t b_deg[PB_JOINTS]);

/// (L1) The longest step a leg absorbs: the distance its virtual joint
/// covers at its target during the shortest transition, cap_s F (sec. 1).
/// Shorter segments cannot change speed within themselves (issue 11);
/// longer ones can, and are left to the per-segment plan (the paper's
/// benchmark has one collinear triple, 10 deg steps at 10 deg/s, F 40 ms).
/// O(1).
pb_real_t pb_leg_step_max_deg(const pb_leg_t *leg);

/// |b - a|, Euclidean, degrees. O(PB_JOINTS).
pb_real_t pb_leg_dist_deg(const pb_real_t a_deg[PB_JOINTS], const pb_real_t b_deg[PB_JOINTS]);

/// (L4) The largest scalar speed sigma with sigma |u_j| <= v_deg_s[j] for
/// every joint moving on the leg (v_deg_s: speed magnitudes along the leg's
/// direction, >= 0); 0 if one of them is 0.
pb_real_t pb_leg_sigma(const pb_leg_t *leg, const pb_real_t v_deg_s[PB_JOINTS]);

/// v_deg_s[j] = sigma |u_j|: the joints' speed magnitudes at scalar speed sigma.
void pb_leg_speeds(const pb_leg_t *leg, pb_real_t sigma, pb_real_t v_deg_s[PB_JOINTS]);

/// (L3) Joint j's profile: the scalar one (sign +1) with every speed times
/// |u_j| and the same times; a hold where u_j = 0. O(PB_JOINTS).
void pb_leg_scale(const pb_leg_t *leg, const pb_seg_t *scalar, pb_seg_t seg[PB_JOINTS]);

#endif
