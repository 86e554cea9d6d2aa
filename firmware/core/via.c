/// The via-point rule (V1)-(V4) of via.h.
#include "parablend/via.h"
#include "parablend/bisect.h"

/// Via speeds need less resolution than the segment solver (the one
/// bisection left, V3 below u_prev, where dtr need not be monotone).
#define VIA_STEPS (PB_BISECT_STEPS * 2 / 3)

/// (V2) distance needed from u to slow to the next target and stop: grows with u.
static pb_real_t stop_dist(const pb_trans_law_t *law, pb_real_t u, pb_real_t cap_next)
{
    if (u <= cap_next) {
        return pb_trans_dist(law, u, PB_R(0.0));
    }
    return pb_trans_dist(law, u, cap_next) + pb_trans_dist(law, cap_next, PB_R(0.0));
}


/// The largest u >= u0 with dtr(u0, u) = Tt(x) (2 u0 + x) / 2 <= s, x = u - u0
/// (P2), in closed form: Tt(x) is the largest of x / abar, F and sqrt(K x)
/// (profile.h), so dtr is the largest of three distances that each grow
/// with x, and dtr <= s holds up to the smallest of their roots:
///   x / abar:  x^2 + 2 u0 x - 2 abar s = 0,  x = 2 abar s / (u0 + sqrt(u0^2 + 2 abar s))
///              (the root without cancellation);
///   F:         F (2 u0 + x) = 2 s,           x = 2 s / F - 2 u0 (<= 0: no change fits,
///              the jump at x = 0, and u0 itself is the answer).
/// The jerk term's root (a cubic in sqrt(x)) is left to Newton (pb_root):
/// returns 0 where that term binds at the smaller root (sqrt(K x) is then the
/// largest term, and its own root lies below), else 1 and *u = u0 + x.
/// The root is good to a few ulps, well inside pb_bisect_replay_lo's margin,
/// which makes the result the bisection's to the bit.
static int rise_root(const pb_trans_law_t *law, pb_real_t u0, pb_real_t s, pb_real_t *u)
{
    pb_real_t x = PB_R(0.0);
    if (s > PB_R(0.0)) {
        const pb_real_t two_as = PB_R(2.0) * law->amean_deg_s2 * s;
        x = two_as / (u0 + PB_SQRT(u0 * u0 + two_as));
        if (law->floor_s > PB_R(0.0)) {
            x = pb_minr(x, PB_R(2.0) * s / law->floor_s - PB_R(2.0) * u0);
        }
        if (!(x > PB_R(0.0))) {
            x = PB_R(0.0);
        }
    }
    pb_real_t e;
    (void)pb_trans_time_e(law, x, &e);
    if (e == PB_R(0.5)) {
        return 0;
    }
    *u = u0 + x;
    return 1;
}

/// (V2) the largest u <= top (which fails V2) that stops in time, in closed
/// form (rise_root): stop_dist grows with u; up to capn it is dtr(0, u),
/// above it dtr(capn, u) + dtr(capn, 0). 0 where the jerk term binds.
static int stop_root(const pb_trans_law_t *law, pb_real_t capn, pb_real_t s, pb_real_t top,
                     pb_real_t *u)
{
    /* above capn if capn itself stops in time, else below it */
    const pb_real_t rest = (capn < top) ? s - pb_trans_dist(law, capn, PB_R(0.0)) : PB_R(-1.0);
    const int found = (rest >= PB_R(0.0)) ? rise_root(law, capn, rest, u)
                                          : rise_root(law, PB_R(0.0), s, u);
    if (found) {
        *u = pb_minr(*u, top);
    }
    return found;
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

/// stop_dist() with its slope in u (for pb_root).
static pb_real_t stop_slope(const void *ctx, pb_real_t u, pb_real_t *slope)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    const pb_real_t capn = x->in->cap_next_deg_s;
    if (u <= capn) {
        return pb_trans_dist_slope(x->law, PB_R(0.0), u, slope);
    }
    return pb_trans_dist_slope(x->law, capn, u, slope) + pb_trans_dist(x->law, capn, PB_R(0.0));
}

static int reachable(const void *ctx, pb_real_t u)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    return pb_trans_dist(x->law, x->u_prev, u) <= x->s;
}

/// dtr(u_prev, u) with its slope in u (for pb_root).
static pb_real_t reach_slope(const void *ctx, pb_real_t u, pb_real_t *slope)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    return pb_trans_dist_slope(x->law, x->u_prev, u, slope);
}

/// (V4) > 0 where the fit from u is TOO_FAST (pb_seg_fast_excess).
static pb_real_t v4_excess(const void *ctx, pb_real_t u)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    const pb_via_in_t *in = x->in;
    return pb_seg_fast_excess(x->law, u, in->ue_next_deg_s, in->s_next_deg, in->t_next_s);
}

/// Where v4_excess jumps (pb_seg_excess_jumps, the other end at ue_next).
static int v4_jumps(const void *ctx, pb_real_t *out)
{
    const via_ctx_t *x = (const via_ctx_t *)ctx;
    return pb_seg_excess_jumps(x->law, x->in->ue_next_deg_s, x->in->t_next_s, out);
}

static int v4_holds(const void *ctx, pb_real_t u) { return !(v4_excess(ctx, u) > PB_R(0.0)); }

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
    if (cap > u_prev) {
        /* dtr(u_prev, u) grows with u above u_prev: its root in closed form
         * (rise_root), by Newton where the jerk term binds (bisect.h pb_root). */
        pb_real_t root;
        if (!rise_root(law, u_prev, s_deg, &root)) {
            pb_real_t kinks[PB_TRANS_KINKS];
            root = pb_root(reach_slope, &x, s_deg, u_prev, cap, kinks,
                           pb_trans_kinks(law, u_prev, kinks));
        }
        return pb_bisect_replay_lo(reachable, &x, u_prev, cap, VIA_STEPS, pb_minr(root, cap));
    }
    return pb_bisect_keep_lo(reachable, &x, PB_R(0.0), cap, VIA_STEPS);
}

pb_real_t pb_via_stop_cap(const pb_trans_law_t *law, const pb_via_in_t *in)
{
    /* (V1) */
    pb_real_t u = in->cap_deg_s > in->cap_next_deg_s ? in->cap_deg_s : in->cap_next_deg_s;
    /* (V2) */
    const via_ctx_t x = {law, in, PB_R(0.0), PB_R(0.0)};
    if (!stops_in_time(&x, u)) {
        /* stop_dist grows with u, smooth between the kinks of Tt(u) and
         * Tt(u - capn) (it jumps at capn): its root in closed form. */
        pb_real_t root;
        if (!stop_root(law, in->cap_next_deg_s, in->s_next_deg, u, &root)) {
            pb_real_t kinks[2 * PB_TRANS_KINKS];
            const int nk = pb_trans_kinks(law, PB_R(0.0), kinks);
            root = pb_root(stop_slope, &x, in->s_next_deg, PB_R(0.0), u, kinks,
                           nk + pb_trans_kinks(law, in->cap_next_deg_s, kinks + nk));
        }
        u = pb_bisect_replay_lo(stops_in_time, &x, PB_R(0.0), u, VIA_STEPS, root);
    }
    return u;
}

pb_real_t pb_via_next_fit(const pb_trans_law_t *law, const pb_via_in_t *in, pb_real_t u)
{
    const via_ctx_t x = {law, in, PB_R(0.0), PB_R(0.0)};
    /* (V4): the largest u whose fit of M_{k+1} is not TOO_FAST; the slowest
     * distance grows with u, found by its own search, so false position on
     * it (pb_root_free) instead of Newton. */
    if (in->t_next_s > PB_R(0.0)) {
        const pb_real_t e_u = v4_excess(&x, u); /* > 0: V4 fails at u */
        const pb_real_t e_0 = (e_u > PB_R(0.0)) ? v4_excess(&x, PB_R(0.0)) : PB_R(1.0);
        if (!(e_0 > PB_R(0.0))) {
            /* With a jerk limit the jumps first (the root is often at one:
             * the worst pushes of the bench); without, false position mostly
             * converges, and the jumps only after 8 steps that have not
             * (docs/algorithm.md 2). */
            const int after = (law->jerk_k_s2 > PB_R(0.0)) ? 0 : 8;
            /* First in closed form (segment.h pb_seg_excess_root), probed
             * where false position would step first. */
            const pb_real_t probe = u * (e_0 / (e_0 - e_u));
            pb_real_t root, slope;
            if (!pb_seg_excess_root(law, in->ue_next_deg_s, in->s_next_deg, in->t_next_s,
                                    PB_R(0.0), u, probe, &root, &slope)) {
                root = pb_root_free_from(v4_excess, v4_jumps, after, &x, PB_R(0.0), e_0, u, e_u,
                                         PB_R(0.25) * PB_REPLAY_TOL);
            }
            u = pb_bisect_replay_lo(v4_holds, &x, PB_R(0.0), u, VIA_STEPS, root);
        }
    }
    return u;
}

pb_real_t pb_via_speed(const pb_trans_law_t *law, const pb_via_in_t *in)
{
    /* (V3) last: with a jerk limit the speeds reachable below u_prev need not
     * reach down to 0 in one interval, so V2/V4 may not lower u after it. */
    const pb_real_t u = pb_via_next_fit(law, in, pb_via_stop_cap(law, in));
    return pb_via_reach(law, in->u_prev_deg_s, in->s_deg, u);
}
