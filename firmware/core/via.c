/// The via-point rule (V1)-(V4) of via.h.
#include "parablend/via.h"

/// Via speeds need less resolution than the segment solver.
#define VIA_STEPS (PB_BISECT_STEPS * 2 / 3)

/// (V2) distance needed from u to slow to the next target and stop: grows with u.
static pb_real_t stop_dist(const pb_trans_law_t *law, pb_real_t u, pb_real_t cap_next)
{
    if (u <= cap_next) {
        return pb_trans_dist(law, u, PB_R(0.0));
    }
    return pb_trans_dist(law, u, cap_next) + pb_trans_dist(law, cap_next, PB_R(0.0));
}

pb_real_t pb_via_reach(const pb_trans_law_t *law, pb_real_t u_prev, pb_real_t s_deg,
                       pb_real_t cap)
{
    if (cap == u_prev || pb_trans_dist(law, u_prev, cap) <= s_deg) {
        return cap;
    }
    /* Above u_prev the distance grows with u; below it, slowing further is
     * always possible down to rest (V2 held at P_{k-1}), so in both cases the
     * reachable speeds form an interval ending at lo. */
    pb_real_t lo = (cap > u_prev) ? u_prev : PB_R(0.0);
    pb_real_t hi = cap;
    for (int i = 0; i < VIA_STEPS; i++) {
        const pb_real_t mid = PB_R(0.5) * (lo + hi);
        if (pb_trans_dist(law, u_prev, mid) <= s_deg) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

static int v4_holds(const pb_trans_law_t *law, const pb_via_in_t *in, pb_real_t u)
{
    return !pb_seg_too_fast(law, u, in->cap_next_deg_s, in->s_next_deg, in->t_next_s);
}

pb_real_t pb_via_speed(const pb_trans_law_t *law, const pb_via_in_t *in)
{
    /* (V1) */
    pb_real_t u = in->cap_deg_s > in->cap_next_deg_s ? in->cap_deg_s : in->cap_next_deg_s;
    /* (V2) */
    if (stop_dist(law, u, in->cap_next_deg_s) > in->s_next_deg) {
        pb_real_t lo = PB_R(0.0);
        pb_real_t hi = u;
        for (int i = 0; i < VIA_STEPS; i++) {
            const pb_real_t mid = PB_R(0.5) * (lo + hi);
            if (stop_dist(law, mid, in->cap_next_deg_s) <= in->s_next_deg) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        u = lo;
    }
    /* (V4) */
    if (in->t_next_s > PB_R(0.0) && !v4_holds(law, in, u) && v4_holds(law, in, PB_R(0.0))) {
        pb_real_t lo = PB_R(0.0);
        pb_real_t hi = u;
        for (int i = 0; i < VIA_STEPS; i++) {
            const pb_real_t mid = PB_R(0.5) * (lo + hi);
            if (v4_holds(law, in, mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        u = lo;
    }
    /* (V3) last: with a jerk limit the speeds reachable below u_prev need not
     * reach down to 0 in one interval, so V2/V4 may not lower u after it. */
    return pb_via_reach(law, in->u_prev_deg_s, in->s_deg, u);
}
