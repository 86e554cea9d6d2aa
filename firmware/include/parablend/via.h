/// The via-point rule (sections 3.2-3.3, Fig. 4, Table 3), for one joint.
///
/// At waypoint P_k, between segment M_k (P_{k-1} -> P_k) and M_{k+1}, a joint
/// whose two segments keep the same sign passes P_k moving; any other sign
/// pattern of (M_k, M_{k+1}) -- a reversal, a hold on either side, the
/// virtual zero segments at both ends -- brings it to rest there (this covers
/// all 27 patterns of (M_{k-1}, M_k, M_{k+1}): M_{k-1} acts through the speed
/// the joint already has at P_{k-1}).
///
/// The passing speed is the largest u found by applying, in the order V1,
/// V2, V4, V3 (reachability last, so that nothing lowers u after it):
///  (V1) u <= max(target of M_k, target of M_{k+1})   -- the paper's improved rule:
///       keep the faster speed through P_k, accelerate early into a faster segment;
///  (V2) from u the joint can slow to M_{k+1}'s target and stop inside M_{k+1},
///       so whatever comes later (a reversal, starvation) it can stop on P_{k+1};
///  (V3) u can be reached inside M_k from the speed at P_{k-1};
///  (V4) if another joint makes M_{k+1} last at least t_next (it starts M_{k+1}
///       from rest), then from u the joint can still cover M_{k+1} in t_next
///       and leave it at ue_next (its target speed; V4' of sync.h: its own
///       estimated speed at P_{k+1}, with t_next the estimated duration),
///       without having to dip below zero:
///       this is what lets a joint that must run at full speed through
///       M_{k+1} and M_{k+2} arrive there at a speed it can carry.
/// (V4) is dropped when even u = 0 fails it.
#ifndef PARABLEND_VIA_H
#define PARABLEND_VIA_H

#include "parablend/segment.h"

typedef struct {
    pb_real_t u_prev_deg_s;   ///< speed at P_{k-1} (along M_k)
    pb_real_t s_deg;          ///< |M_k|
    pb_real_t s_next_deg;     ///< |M_{k+1}|
    pb_real_t cap_deg_s;      ///< target speed of M_k for this joint (<= vmax)
    pb_real_t cap_next_deg_s; ///< target speed of M_{k+1} for this joint (<= vmax)
    pb_real_t t_next_s;       ///< lower bound of M_{k+1}'s duration (0: none known)
    pb_real_t ue_next_deg_s;  ///< speed V4 leaves M_{k+1} at: cap_next_deg_s (V4), or the
                              ///< joint's estimated speed at P_{k+1} (V4', sync.h)
} pb_via_in_t;

/// The passing speed at P_k (>= 0) for a joint whose M_k and M_{k+1} have
/// the same sign. Bounded work (a fixed number of bisections).
pb_real_t pb_via_speed(const pb_trans_law_t *law, const pb_via_in_t *in);

/// pb_via_speed's stages, for callers that apply the rule to one joint at
/// one waypoint more than once (sync.c): pb_via_speed is
/// pb_via_reach(u_prev, s, pb_via_next_fit(in, pb_via_stop_cap(in))).
/// (V1-V2) the larger target speed, lowered to one that can stop within
/// M_{k+1}: depends on cap_deg_s, cap_next_deg_s and s_next_deg only.
pb_real_t pb_via_stop_cap(const pb_trans_law_t *law, const pb_via_in_t *in);

/// (V4) u (from pb_via_stop_cap) lowered to the largest speed whose fit of
/// M_{k+1} in t_next_s, ending at ue_next_deg_s, is not too fast; u itself
/// if t_next_s is 0 or u fits.
pb_real_t pb_via_next_fit(const pb_trans_law_t *law, const pb_via_in_t *in, pb_real_t u);

/// Largest end speed u <= cap that a single shortest transition from
/// u_prev reaches within s_deg (u == u_prev needs no room). (V3)
pb_real_t pb_via_reach(const pb_trans_law_t *law, pb_real_t u_prev, pb_real_t s_deg,
                       pb_real_t cap);

#endif
