/// The via-point rule (V1)-(V4) of via.h.
#include "parablend/via.h"
#include "parablend/bisect.h"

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

/// What the bisections of this file search over.
typedef struct {
    const pb_trans_law_t *law;
    const pb_via_in_t *in;
    pb_real_t u_prev, s; /* for reach */
} via_ctx_t;

static int stops_in_time(const void *ctx, pb_real_t u)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    return stop_dist(x->law, u, x->in->cap_next_deg_s) <= x->in->s_next_deg;
}

static int reachable(const void *ctx, pb_real_t u)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    return pb_trans_dist(x->law, x->u_prev, u) <= x->s;
}

static int v4_holds(const void *ctx, pb_real_t u)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    const pb_via_in_t *in = x->in;
    return !pb_seg_too_fast(x->law, u, in->cap_next_deg_s, in->s_next_deg, in->t_next_s);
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
    const via_ctx_t x = {law, NULL, u_prev, s_deg};
    return pb_bisect_keep_lo(reachable, &x, (cap > u_prev) ? u_prev : PB_R(0.0), cap, VIA_STEPS);
}

pb_real_t pb_via_speed(const pb_trans_law_t *law, const pb_via_in_t *in)
{
    /* (V1) */
    pb_real_t u = in->cap_deg_s > in->cap_next_deg_s ? in->cap_deg_s : in->cap_next_deg_s;
    /* (V2) */
    const via_ctx_t x = {law, in, PB_R(0.0), PB_R(0.0)};
    if (!stops_in_time(&x, u)) {
        u = pb_bisect_keep_lo(stops_in_time, &x, PB_R(0.0), u, VIA_STEPS);
    }
    /* (V4) */
    if (in->t_next_s > PB_R(0.0) && !v4_holds(&x, u) && v4_holds(&x, PB_R(0.0))) {
        u = pb_bisect_keep_lo(v4_holds, &x, PB_R(0.0), u, VIA_STEPS);
    }
    /* (V3) last: with a jerk limit the speeds reachable below u_prev need not
     * reach down to 0 in one interval, so V2/V4 may not lower u after it. */
    return pb_via_reach(law, in->u_prev_deg_s, in->s_deg, u);
}
