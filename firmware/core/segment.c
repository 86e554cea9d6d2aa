/// One joint over one segment: shortest time, refit to a common duration,
/// evaluation. The profile families are drawn in segment.h; the rules they
/// follow are numbered in docs/algorithm.md (section "Segment").
///
/// Two functions of the cruise speed c carry everything (for a duration T):
///   g(c) = Tmin(c - us) + Tmin(c - ue)                    time the transitions take
///   d(c) = c T - Tmin(c-us) (c-us)/2 - Tmin(c-ue) (c-ue)/2  distance covered (P2)
/// Where g(c) <= T the cruise is tc = T - g(c) >= 0 and d'(c) >= tc >= 0, so
/// on a feasible range d grows with c and there is one c with d(c) = s
/// (docs/algorithm.md defines it by bisection). g falls for c below both
/// ends and rises above both, so the feasible dips and humps are intervals
/// too. Between the kinks of the duration law, g is linear and d quadratic
/// (a power 3/2 under the jerk limit): the roots are solved in closed form
/// there, by Newton (bisect.h pb_root) under the jerk limit.
/// Between the ends the shortest transitions may leave no room for a blend
/// (each lasts at least the ramp floor); the split profile covers that range
/// with one transition.
#include "parablend/segment.h"
#include "parablend/bisect.h"

/// d(c) for duration dur; *g receives g(c).
static pb_real_t c_dist(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t c,
                        pb_real_t dur, pb_real_t *g)
{
    const pb_real_t t1 = pb_trans_time(law, c - us);
    const pb_real_t t2 = pb_trans_time(law, c - ue);
    *g = t1 + t2;
    return c * dur - PB_R(0.5) * t1 * (c - us) - PB_R(0.5) * t2 * (c - ue);
}

/// Distance of the two shortest transitions us -> c -> ue alone (tc = 0),
/// their times t1 = Tt(c - us) and t2 = Tt(c - ue) at hand: pb_trans_dist's
/// (P2) of each, Tt being even in the change.
static pb_real_t hump_dist(pb_real_t us, pb_real_t ue, pb_real_t c, pb_real_t t1, pb_real_t t2)
{
    return PB_R(0.5) * t1 * (us + c) + PB_R(0.5) * t2 * (c + ue);
}

/// Most kinks of a function of c with transitions from us and from ue.
#define SEG_KINKS (2 * PB_TRANS_KINKS)

/// pb_trans_kinks() of both ends.
static int both_kinks(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t *out)
{
    const int n = pb_trans_kinks(law, us, out);
    return n + pb_trans_kinks(law, ue, out + n);
}

/// What the root searches of this file solve over: one joint's speeds,
/// distance and duration.
typedef struct {
    const pb_trans_law_t *law;
    pb_real_t us, ue, dur;
} seg_ctx_t;

/// g <= dur with the relative slack of docs/algorithm.md sec. 2 (eps).
static int fits_in(pb_real_t g, pb_real_t dur) { return g <= dur * (PB_R(1.0) + PB_EPS); }

/// d(c) of the context's duration, with d'(c) = T - sum (1 + e) t / 2 (the
/// derivative of t(|c-u|) (c-u) is (1 + e) t).
static pb_real_t dist_slope(const void *ctx, pb_real_t c, pb_real_t *slope)
{
    const seg_ctx_t *x = (const seg_ctx_t *)ctx;
    pb_real_t e1, e2;
    const pb_real_t t1 = pb_trans_time_e(x->law, c - x->us, &e1);
    const pb_real_t t2 = pb_trans_time_e(x->law, c - x->ue, &e2);
    *slope = x->dur - PB_R(0.5) * ((PB_R(1.0) + e1) * t1 + (PB_R(1.0) + e2) * t2);
    return c * x->dur - PB_R(0.5) * t1 * (c - x->us) - PB_R(0.5) * t2 * (c - x->ue);
}

/// One term of g(c), t(|c-u|), and its derivative sign(c-u) e t / |c-u|.
static pb_real_t g_term(const pb_trans_law_t *law, pb_real_t c, pb_real_t u, pb_real_t *slope)
{
    pb_real_t e;
    const pb_real_t t = pb_trans_time_e(law, c - u, &e);
    const pb_real_t x = c - u;
    *slope = (x != PB_R(0.0)) ? e * t / x : PB_R(0.0);
    return t;
}

/// g(c) with its derivative; `sense` -1 gives -g (rising where g falls).
static pb_real_t g_slope(const seg_ctx_t *x, pb_real_t c, pb_real_t *slope, pb_real_t sense)
{
    pb_real_t s1, s2;
    const pb_real_t g = g_term(x->law, c, x->us, &s1) + g_term(x->law, c, x->ue, &s2);
    *slope = sense * (s1 + s2);
    return sense * g;
}

static pb_real_t g_up(const void *ctx, pb_real_t c, pb_real_t *slope)
{
    return g_slope((const seg_ctx_t *)ctx, c, slope, PB_R(1.0));
}

static pb_real_t g_down(const void *ctx, pb_real_t c, pb_real_t *slope)
{
    return g_slope((const seg_ctx_t *)ctx, c, slope, PB_R(-1.0));
}

/// The hump's distance dtr(us, c) + dtr(c, ue) for c above both ends, and its slope.
static pb_real_t hump_slope(const void *ctx, pb_real_t c, pb_real_t *slope)
{
    const seg_ctx_t *x = (const seg_ctx_t *)ctx;
    pb_real_t s1, s2;
    const pb_real_t h = pb_trans_dist_slope(x->law, x->us, c, &s1) +
                        pb_trans_dist_slope(x->law, x->ue, c, &s2);
    *slope = s1 + s2;
    return h;
}

/// g just beside min(us,ue) or max(us,ue): the transition that vanishes there
/// still lasts the ramp floor for any c != us, ue.
static pb_real_t g_beside_end(const pb_trans_law_t *law, pb_real_t m, pb_real_t big)
{
    return (big > m) ? pb_trans_time(law, big - m) + law->floor_s : PB_R(2.0) * law->floor_s;
}

static void finish(pb_seg_t *seg, pb_real_t us, pb_real_t c, pb_real_t ue, pb_real_t ta,
                   pb_real_t t1, pb_real_t tc, pb_real_t t2)
{
    seg->sign = PB_R(1.0);
    seg->us_deg_s = us;
    seg->c_deg_s = c;
    seg->ue_deg_s = ue;
    seg->ta_s = ta;
    seg->t1_s = t1;
    seg->tc_s = tc < PB_R(0.0) ? PB_R(0.0) : tc;
    seg->t2_s = t2;
}

/// A c profile filling exactly dur.
static void finish_c(const pb_trans_law_t *law, pb_seg_t *seg, pb_real_t us, pb_real_t c,
                     pb_real_t ue, pb_real_t dur)
{
    const pb_real_t t1 = pb_trans_time(law, c - us);
    const pb_real_t t2 = pb_trans_time(law, c - ue);
    finish(seg, us, c, ue, PB_R(0.0), t1, dur - t1 - t2, t2);
}

void pb_seg_hold(pb_seg_t *seg)
{
    finish(seg, PB_R(0.0), PB_R(0.0), PB_R(0.0), PB_R(0.0), PB_R(0.0), PB_R(0.0), PB_R(0.0));
    seg->sign = PB_R(0.0);
}

/// Split profile: cruise at us, one transition, cruise at ue; covers s in dur.
static void finish_split(const pb_trans_law_t *law, pb_seg_t *seg, pb_real_t us, pb_real_t ue,
                         pb_real_t s, pb_real_t dur)
{
    const pb_real_t tse = pb_trans_time(law, ue - us);
    const pb_real_t rest = pb_maxr(dur - tse, PB_R(0.0));
    pb_real_t ta;
    if (us == ue) {
        ta = rest;
    } else {
        /* s = us ta + ue (rest - ta) + tse (us + ue)/2 */
        ta = (s - PB_R(0.5) * tse * (us + ue) - ue * rest) / (us - ue);
        ta = pb_minr(pb_maxr(ta, PB_R(0.0)), rest);
    }
    finish(seg, us, ue, ue, ta, tse, rest - ta, PB_R(0.0));
}

/// The root in [lo, hi] of qa c^2 + qb c + qc, rising there (2 qa c + qb >= 0):
/// c = (-qb + sqrt(disc)) / (2 qa), written without cancellation. 0 if none.
static int rising_root(pb_real_t qa, pb_real_t qb, pb_real_t qc, pb_real_t lo, pb_real_t hi,
                       pb_real_t *root)
{
    if (qa == PB_R(0.0)) {
        if (qb == PB_R(0.0)) {
            return 0;
        }
        *root = -qc / qb;
    } else {
        const pb_real_t disc = qb * qb - PB_R(4.0) * qa * qc;
        if (disc < PB_R(0.0)) {
            return 0;
        }
        const pb_real_t sq = PB_SQRT(disc);
        *root = (qb > PB_R(0.0)) ? (PB_R(2.0) * qc) / (-qb - sq) : (-qb + sq) / (PB_R(2.0) * qa);
    }
    return *root >= lo && *root <= hi;
}

/// The pieces of the duration law at c = probe for the transitions from
/// u[0] and u[1]: sign of c - u and term (e: 1 linear, 0 floor). 0 where
/// c = u or under the jerk limit (no quadratic there).
static int law_pieces(const pb_trans_law_t *law, const pb_real_t u[2], pb_real_t probe,
                      pb_real_t sg[2], pb_real_t ev[2])
{
    for (int i = 0; i < 2; i++) {
        const pb_real_t x = probe - u[i];
        (void)pb_trans_time_e(law, x, &ev[i]);
        sg[i] = (x > PB_R(0.0)) ? PB_R(1.0) : PB_R(-1.0);
        if (x == PB_R(0.0) || ev[i] == PB_R(0.5)) {
            return 0;
        }
    }
    return 1;
}

/// Whether c lies on the pieces law_pieces() gave.
static int on_pieces(const pb_trans_law_t *law, const pb_real_t u[2], pb_real_t c,
                     const pb_real_t sg[2], const pb_real_t ev[2])
{
    /* law_pieces() at c, compared term by term, the sign before the law */
    for (int i = 0; i < 2; i++) {
        const pb_real_t x = c - u[i];
        pb_real_t e;
        if (x == PB_R(0.0) || (x > PB_R(0.0)) != (sg[i] > PB_R(0.0))) {
            return 0;
        }
        (void)pb_trans_time_e(law, x, &e);
        if (e != ev[i]) {
            return 0; /* (ev is never the jerk term's 1/2: law_pieces refused it) */
        }
    }
    return 1;
}

/// d(c) = s (hump = 0) or the hump's dtr(us, c) + dtr(c, ue) = s (hump = 1),
/// where neither transition is under the jerk limit: with sigma = sign(c - u),
/// Tt(|c-u|)(c-u) is sigma (c-u)^2 / abar in the linear part of the law and
/// F (c - u) on the ramp floor, and Tt(c-u)(c+u) is (c^2 - u^2) / abar or
/// F (c + u): a quadratic on each piece between the kinks. The pieces are
/// taken where c = probe lies; returns 1 and *c if the root in [lo, hi] lies
/// on them, else 0 and, in *c, the root it found in [lo, hi] (for a second
/// probe) or lo.
static int solve_quad(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s,
                      pb_real_t dur, int hump, pb_real_t lo, pb_real_t hi, pb_real_t probe,
                      pb_real_t *c)
{
    const pb_real_t u[2] = {us, ue};
    pb_real_t sg[2], ev[2];
    const pb_real_t k = PB_R(0.5) / law->amean_deg_s2, hf = PB_R(0.5) * law->floor_s;
    pb_real_t qa = PB_R(0.0), qb = hump ? PB_R(0.0) : dur, qc = -s;
    *c = lo;
    if (!law_pieces(law, u, probe, sg, ev)) {
        return 0;
    }
    for (int i = 0; i < 2; i++) {
        const pb_real_t w = hump ? PB_R(1.0) : -sg[i]; /* hump: + (c^2 - u^2) k */
        if (ev[i] == PB_R(1.0)) {
            qa += w * k;
            qb -= hump ? PB_R(0.0) : PB_R(2.0) * w * k * u[i];
            qc += hump ? -k * u[i] * u[i] : w * k * u[i] * u[i];
        } else {
            qb += hump ? hf : -hf; /* + F c / 2 (hump) or - F c / 2 */
            qc += hf * u[i];       /* + F u / 2 either way */
        }
    }
    pb_real_t root;
    if (!rising_root(qa, qb, qc, lo, hi, &root)) {
        return 0;
    }
    *c = root;
    return on_pieces(law, u, root, sg, ev);
}

/// g(c) = target on pieces of the law at c = probe where a transition is
/// under the jerk limit, c below both ends or above both (a dip or a hump):
/// with y = |c - u0| and y + d = |c - u1|, the terms are y / abar, F or
/// sqrt(K y), and g = target is a quadratic in y or in sqrt(y). Returns 1
/// and *c if its root in [lo, hi] lies on those pieces.
static int solve_g_jerk(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t target,
                        pb_real_t lo, pb_real_t hi, pb_real_t probe, pb_real_t *c)
{
    const pb_real_t u[2] = {us, ue};
    pb_real_t sg[2], ev[2];
    if (!(law->jerk_k_s2 > PB_R(0.0)) || probe == us || probe == ue) {
        return 0;
    }
    for (int i = 0; i < 2; i++) {
        (void)pb_trans_time_e(law, probe - u[i], &ev[i]);
        sg[i] = (probe > u[i]) ? PB_R(1.0) : PB_R(-1.0);
    }
    if (sg[0] != sg[1] || (ev[0] != PB_R(0.5) && ev[1] != PB_R(0.5))) {
        return 0; /* a blend, or no jerk piece (solve_g_lin) */
    }
    const pb_real_t k = law->jerk_k_s2, a = law->amean_deg_s2, f = law->floor_s;
    const pb_real_t d = sg[0] * (u[0] - u[1]); /* |c - u1| = |c - u0| + d */
    pb_real_t y0;
    if (ev[0] == PB_R(0.5) && ev[1] == PB_R(0.5)) {
        /* sqrt(y0) + sqrt(y0 + d) = R: sqrt(y0) = (R^2 - d) / (2 R) */
        const pb_real_t r = target / PB_SQRT(k);
        const pb_real_t z = (r * r - d) / (PB_R(2.0) * r);
        if (!(z >= PB_R(0.0))) {
            return 0;
        }
        y0 = z * z;
    } else if (ev[0] == PB_R(0.0) || ev[1] == PB_R(0.0)) {
        /* sqrt(K y) + F = target for the jerk term's y */
        const pb_real_t yj = (target - f) * (target - f) / k;
        if (!(target >= f)) {
            return 0;
        }
        y0 = (ev[0] == PB_R(0.5)) ? yj : yj - d;
    } else {
        /* sqrt(K yj) + yl / abar = target, yl = yj + dl: with z = sqrt(yj),
         * z^2 + abar sqrt(K) z + dl - abar target = 0 */
        const pb_real_t dl = (ev[0] == PB_R(0.5)) ? d : -d;
        const pb_real_t bq = a * PB_SQRT(k), cq = dl - a * target;
        const pb_real_t disc = bq * bq - PB_R(4.0) * cq;
        if (!(disc >= PB_R(0.0))) {
            return 0;
        }
        const pb_real_t sq = PB_SQRT(disc);
        const pb_real_t z = (bq > PB_R(0.0)) ? (PB_R(-2.0) * cq) / (bq + sq) : PB_R(0.5) * (sq - bq);
        if (!(z >= PB_R(0.0))) {
            return 0;
        }
        y0 = (ev[0] == PB_R(0.5)) ? z * z : z * z - d;
    }
    const pb_real_t root = u[0] + sg[0] * y0;
    if (!(root >= lo && root <= hi) || root == us || root == ue) {
        return 0;
    }
    for (int i = 0; i < 2; i++) {
        pb_real_t e;
        (void)pb_trans_time_e(law, root - u[i], &e);
        if (e != ev[i] || (root > u[i]) != (sg[i] > PB_R(0.0))) {
            return 0; /* not on the pieces assumed */
        }
    }
    *c = root;
    return 1;
}

/// g(c) = target where neither transition is under the jerk limit: each term
/// is |c - u| / abar (linear) or F (floor), so g is linear on the pieces at
/// c = probe; returns 1 and *c if its root in [lo, hi] lies on them.
static int solve_g_lin(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t target,
                       pb_real_t lo, pb_real_t hi, pb_real_t probe, pb_real_t *c)
{
    const pb_real_t u[2] = {us, ue};
    pb_real_t sg[2], ev[2];
    if (!law_pieces(law, u, probe, sg, ev)) {
        return 0;
    }
    /* sum over linear terms of sg (c - u) / abar + (floor terms) F = target */
    pb_real_t slope = PB_R(0.0), rest = target, su = PB_R(0.0);
    for (int i = 0; i < 2; i++) {
        if (ev[i] == PB_R(1.0)) {
            slope += sg[i];
            su += sg[i] * u[i];
        } else {
            rest -= law->floor_s;
        }
    }
    if (slope == PB_R(0.0)) {
        return 0;
    }
    const pb_real_t root = (law->amean_deg_s2 * rest + su) / slope;
    if (!(root >= lo && root <= hi) || !on_pieces(law, u, root, sg, ev)) {
        return 0;
    }
    *c = root;
    return 1;
}

/// solve_quad() at the bracket's middle, then at the root that gave: the root
/// the bisection converges to, to rounding, in one or two tries (else 0).
static int solve_quad2(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s,
                       pb_real_t dur, int hump, pb_real_t lo, pb_real_t hi, pb_real_t *c)
{
    pb_real_t c1;
    if (solve_quad(law, us, ue, s, dur, hump, lo, hi, PB_R(0.5) * (lo + hi), &c1)) {
        *c = c1;
        return 1;
    }
    return c1 > lo && solve_quad(law, us, ue, s, dur, hump, lo, hi, c1, c);
}

pb_real_t pb_seg_min_time(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s_deg,
                          pb_real_t ccap, pb_seg_t *seg)
{
    pb_seg_t tmp;
    if (seg == NULL) {
        seg = &tmp;
    }
    if (s_deg <= PB_R(0.0)) {
        pb_seg_hold(seg);
        return PB_R(0.0);
    }
    const pb_real_t m = pb_minr(us, ue);
    const pb_real_t big = pb_maxr(us, ue);
    if (ccap > PB_R(0.0)) {
        /* Rule S1: cruise at the segment's target speed if the transitions fit. */
        const pb_real_t t1 = pb_trans_time(law, ccap - us);
        const pb_real_t t2 = pb_trans_time(law, ccap - ue);
        const pb_real_t dtr = hump_dist(us, ue, ccap, t1, t2);
        if (dtr <= s_deg) {
            const pb_real_t tc = (s_deg - dtr) / ccap;
            finish(seg, us, ccap, ue, PB_R(0.0), t1, tc, t2);
            return t1 + tc + t2;
        }
        if (ccap > big) {
            /* Rule S2: a hump below the target speed, no cruise (triangular
             * velocity), if the ramp floor leaves room for both transitions. */
            const pb_real_t hplus = (big > m)
                                        ? pb_trans_dist(law, m, big) + law->floor_s * big
                                        : PB_R(2.0) * law->floor_s * big;
            if (s_deg >= hplus) {
                const seg_ctx_t x = {law, us, ue, PB_R(0.0)};
                pb_real_t c;
                if (!solve_quad2(law, us, ue, s_deg, PB_R(0.0), 1, big, ccap, &c)) {
                    pb_real_t kinks[SEG_KINKS];
                    c = pb_root(hump_slope, &x, s_deg, big, ccap, kinks,
                                both_kinks(law, us, ue, kinks));
                }
                const pb_real_t u1 = pb_trans_time(law, c - us);
                const pb_real_t u2 = pb_trans_time(law, c - ue);
                const pb_real_t h = hump_dist(us, ue, c, u1, u2);
                const pb_real_t tc = (c > PB_R(0.0)) ? (s_deg - h) / c : PB_R(0.0);
                finish(seg, us, c, ue, PB_R(0.0), u1, tc, u2);
                return u1 + seg->tc_s + u2;
            }
        }
    }
    /* Rule S3: one transition and a cruise at the faster end (the target
     * speed yields when the boundary speeds leave no room to reach it). */
    if (big <= PB_R(0.0)) {
        return PB_R(-1.0);
    }
    const pb_real_t tse = pb_trans_time(law, big - m);
    const pb_real_t single = PB_R(0.5) * tse * (big + m);
    if (single > s_deg * (PB_R(1.0) + PB_EPS) + PB_EPS) {
        return PB_R(-1.0); /* the speeds given cannot be joined within s */
    }
    const pb_real_t tcr = pb_maxr(s_deg - single, PB_R(0.0)) / big;
    if (us >= ue) {
        finish(seg, us, ue, ue, tcr, tse, PB_R(0.0), PB_R(0.0));
    } else {
        finish(seg, us, ue, ue, PB_R(0.0), tse, tcr, PB_R(0.0));
    }
    return tse + tcr;
}

/// Whether a change x > 0 takes x / abar: neither the ramp floor nor the
/// jerk limit binds; *t receives that time.
static int is_linear(const pb_trans_law_t *law, pb_real_t x, pb_real_t *t)
{
    if (!(x > PB_R(0.0))) {
        return 0;
    }
    pb_real_t e;
    *t = pb_trans_time_e(law, x, &e);
    return e == PB_R(1.0);
}

/// Whether s lies below d(lo) = d_lo by more than the rounding of d's terms
/// (within the tolerance fit_frame allows, the refit's tol): then the root
/// solve_c's search answers is lo itself (pb_root's test of a jump at lo:
/// d rises from lo, so d(lo + margin) > s).
static int below_lo(pb_real_t d_lo, pb_real_t s, pb_real_t lo, pb_real_t dur)
{
    return d_lo - s > PB_R(16.0) * PB_ROOT_ULP * (s + PB_FABS(lo) * dur + PB_R(1.0));
}

/// The c with d(c) = s on [lo, hi] where d(lo) <= s <= d(hi) (or s below
/// d(lo) within tol: lo): the root the bisection of docs/algorithm.md
/// converges to, in closed form.
static pb_real_t solve_c(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s,
                         pb_real_t dur, pb_real_t lo, pb_real_t hi)
{
    pb_real_t c;
    if (solve_quad2(law, us, ue, s, dur, 0, lo, hi, &c)) {
        return c;
    }
    pb_real_t g;
    if (below_lo(c_dist(law, us, ue, lo, dur, &g), s, lo, dur)) {
        return lo;
    }
    const seg_ctx_t x = {law, us, ue, dur};
    pb_real_t kinks[SEG_KINKS];
    return pb_root(dist_slope, &x, s, lo, hi, kinks, both_kinks(law, us, ue, kinks));
}

/// Which branch of dip_low_end() gave the dip's lowest c (fit_frame_t.low_by).
enum { LOW_AT_0, LOW_LINEAR, LOW_OTHER };

/// Lowest feasible c of the dip: g falls with c below min(us,ue); g(m-) <= dur.
/// *by: which branch found it.
/// *d_low receives d(c) there (the transition times the search found, as
/// c_dist() computes them, reused).
static pb_real_t dip_low_end(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t m,
                             pb_real_t dur, int *by, pb_real_t *d_low)
{
    pb_real_t g;
    *d_low = c_dist(law, us, ue, PB_R(0.0), dur, &g);
    *by = LOW_AT_0;
    if (fits_in(g, dur)) {
        return PB_R(0.0);
    }
    *by = LOW_LINEAR;
    /* Shortcut: where both transitions take x / abar (the linear part of the
     * duration law), g(c) = (us + ue - 2c) / abar, and g(c) = dur (1 + eps),
     * the bound fits_in() tests, has this exact root. g falls strictly below
     * m, so it is the root the bisection converges to. */
    const pb_real_t c_lin =
        PB_R(0.5) * (us + ue - law->amean_deg_s2 * dur * (PB_R(1.0) + PB_EPS));
    pb_real_t t1, t2;
    if (c_lin >= PB_R(0.0) && c_lin < m && is_linear(law, us - c_lin, &t1) &&
        is_linear(law, ue - c_lin, &t2)) {
        /* c_dist(c_lin): t(|c - u|) = t(c - u), the law being even */
        *d_low = c_lin * dur - PB_R(0.5) * t1 * (c_lin - us) - PB_R(0.5) * t2 * (c_lin - ue);
        return c_lin;
    }
    *by = LOW_OTHER;
    /* One transition on the ramp floor: g is still linear below m. */
    pb_real_t c;
    const pb_real_t target = dur * (PB_R(1.0) + PB_EPS);
    if (!(solve_g_lin(law, us, ue, target, PB_R(0.0), m, PB_R(0.5) * m, &c) ||
          solve_g_jerk(law, us, ue, target, PB_R(0.0), m, PB_R(0.5) * m, &c))) {
        /* 0 is infeasible, m feasible in the limit: the root of -g(c) = -T (1 + eps) */
        const seg_ctx_t x = {law, us, ue, dur};
        pb_real_t kinks[SEG_KINKS];
        c = pb_root(g_down, &x, -dur * (PB_R(1.0) + PB_EPS), PB_R(0.0), m, kinks,
                    both_kinks(law, us, ue, kinks));
    }
    *d_low = c_dist(law, us, ue, c, dur, &g);
    return c;
}

/// Highest feasible c of the hump up to top: g rises with c above max(us,ue).
static pb_real_t hump_high_end(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue,
                               pb_real_t big, pb_real_t top, pb_real_t dur)
{
    pb_real_t g;
    (void)c_dist(law, us, ue, top, dur, &g);
    if (fits_in(g, dur)) {
        return top;
    }
    /* big is feasible in the limit, top infeasible: the root of g(c) = T (1 + eps) */
    const pb_real_t target = dur * (PB_R(1.0) + PB_EPS);
    pb_real_t c;
    if (solve_g_lin(law, us, ue, target, big, top, PB_R(0.5) * (big + top), &c) ||
        solve_g_jerk(law, us, ue, target, big, top, PB_R(0.5) * (big + top), &c)) {
        return c; /* g is linear there, or a quadratic in sqrt */
    }
    const seg_ctx_t x = {law, us, ue, dur};
    pb_real_t kinks[SEG_KINKS];
    return pb_root(g_up, &x, target, big, top, kinks, both_kinks(law, us, ue, kinks));
}

/// What steps 1, 2 and 4 of the refit (docs/algorithm.md 2.2) find before
/// any profile is solved: the slowest distance the joint can cover.
typedef struct {
    pb_real_t m, big, tse, tol, d_m, d_big, c_lo, d_low;
    int has_dip, low_by;
} fit_frame_t;

/// PB_FIT_OK when the refit may go on, else its verdict. s_deg > 0.
static int fit_frame(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s_deg,
                     pb_real_t dur_s, fit_frame_t *f)
{
    f->m = pb_minr(us, ue);
    f->big = pb_maxr(us, ue);
    f->tse = pb_trans_time(law, f->big - f->m);
    f->tol = PB_EPS * (PB_R(1.0) + s_deg);
    if (!fits_in(f->tse, dur_s)) {
        return PB_FIT_TOO_SLOW; /* not even time to change from us to ue */
    }
    /* Distances of the split profile's two ends: all spare time at m, or at big. */
    f->d_m = f->m * dur_s + PB_R(0.5) * f->tse * (f->big - f->m);
    f->d_big = f->big * dur_s - PB_R(0.5) * f->tse * (f->big - f->m);
    /* g just beside m (g_beside_end), with the tse already at hand */
    const pb_real_t g_side = (f->big > f->m) ? f->tse + law->floor_s : PB_R(2.0) * law->floor_s;
    f->has_dip = (f->m > PB_R(0.0)) && fits_in(g_side, dur_s);
    f->c_lo = f->m;
    f->d_low = f->d_m;
    f->low_by = LOW_OTHER;
    if (f->has_dip) {
        f->c_lo = dip_low_end(law, us, ue, f->m, dur_s, &f->low_by, &f->d_low);
    }
    return (s_deg < f->d_low - f->tol) ? PB_FIT_TOO_FAST : PB_FIT_OK;
}

pb_real_t pb_seg_fast_excess(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue,
                             pb_real_t s_deg, pb_real_t dur_s)
{
    fit_frame_t f;
    if (s_deg <= PB_R(0.0)) {
        return (us == PB_R(0.0) && ue == PB_R(0.0)) ? PB_R(-1.0) : PB_R(1.0);
    }
    if (fit_frame(law, us, ue, s_deg, dur_s, &f) == PB_FIT_TOO_SLOW) {
        return -(PB_R(1.0) + s_deg); /* TOO_SLOW: not too fast, by a margin */
    }
    return (f.d_low - f.tol) - s_deg;
}

int pb_seg_excess_jumps(const pb_trans_law_t *law, pb_real_t w, pb_real_t dur_s, pb_real_t *out)
{
    /* fit_frame: TOO_SLOW unless Tt(|u - w|) fits; a dip once Tt(|u - w|) + F fits. */
    const pb_real_t t = dur_s * (PB_R(1.0) + PB_EPS);
    const pb_real_t x[2] = {pb_trans_max_change(law, t), pb_trans_max_change(law, t - law->floor_s)};
    int n = 0;
    for (int i = 0; i < 2; i++) {
        if (x[i] > PB_R(0.0)) {
            if (w - x[i] > PB_R(0.0)) {
                out[n++] = w - x[i];
            }
            out[n++] = w + x[i];
        }
    }
    return n;
}

/// The forms pb_seg_fast_excess(x, w) takes as a function of one end speed
/// x (the other, w, and the duration T fixed), where no transition in it is
/// under the jerk limit: fit_frame's slowest distance d_low is
///   SPLIT_BELOW  no dip, x < w:  x T + Tt(w - x) (w - x) / 2      (d_m)
///   SPLIT_ABOVE  no dip, x > w:  w T + Tt(x - w) (x - w) / 2      (d_m)
///   DIP_0        the dip reaches c = 0:  (Tt(x) x + Tt(w) w) / 2   (d(0))
///   DIP_LIN      the dip's lowest c in the linear part of the law,
///                c = (x + w - abar T') / 2, T' = T (1 + eps):
///                with D = x - w,  d = (2 w + D) T / 2 - abar T T' / 2
///                + abar T'^2 / 4 + D^2 / (4 abar)
///                (x - c and w - c are (abar T' +- D) / 2, and their
///                squares sum to (abar^2 T'^2 + D^2) / 2)
/// With Tt = x / abar (e = 1) or F (e = 0) each is a quadratic in x, so
/// d_low = s + tol has a root in closed form on each piece.
enum { FORM_NONE, FORM_SPLIT_BELOW, FORM_SPLIT_ABOVE, FORM_DIP_0, FORM_DIP_LIN };

/// The form at x and the term of the law (e) of the transition in it that
/// varies with x (FORM_NONE: TOO_SLOW, a jerk term, x == w, or a dip whose
/// lowest c is not in closed form here).
static int excess_form(const pb_trans_law_t *law, pb_real_t x, pb_real_t w, pb_real_t s_deg,
                       pb_real_t dur_s, pb_real_t *e)
{
    fit_frame_t f;
    *e = PB_R(-1.0);
    if (fit_frame(law, x, w, s_deg, dur_s, &f) == PB_FIT_TOO_SLOW || x == w) {
        return FORM_NONE;
    }
    int form;
    if (!f.has_dip) {
        (void)pb_trans_time_e(law, f.big - f.m, e);
        form = (x < w) ? FORM_SPLIT_BELOW : FORM_SPLIT_ABOVE;
    } else if (f.low_by == LOW_AT_0) {
        pb_real_t e_w;
        (void)pb_trans_time_e(law, x, e);
        (void)pb_trans_time_e(law, w, &e_w);
        form = (e_w == PB_R(0.5)) ? FORM_NONE : FORM_DIP_0;
    } else {
        *e = PB_R(1.0); /* dip_low_end's shortcut: both transitions linear */
        form = (f.low_by == LOW_LINEAR) ? FORM_DIP_LIN : FORM_NONE;
    }
    return (*e == PB_R(0.5)) ? FORM_NONE : form;
}

/// The root in x of d_low = s + tol in one form and term (excess_form),
/// or -1 if that piece has none.
static pb_real_t excess_form_root(const pb_trans_law_t *law, int form, pb_real_t e, pb_real_t w,
                                  pb_real_t s_deg, pb_real_t dur_s, pb_real_t *slope)
{
    const pb_real_t a = law->amean_deg_s2, fl = law->floor_s, t = dur_s;
    const pb_real_t st = s_deg + PB_EPS * (PB_R(1.0) + s_deg); /* s + tol (fit_frame) */
    const int lin = (e == PB_R(1.0));
    pb_real_t x = PB_R(-1.0);
    *slope = PB_R(0.0);
    if (form == FORM_SPLIT_BELOW) {
        const pb_real_t c = w * t - st;
        if (lin) {
            /* D^2 / (2 abar) + T D + c = 0, the root with D > -abar T (d_low rising) */
            const pb_real_t disc = a * a * t * t - PB_R(2.0) * a * c;
            if (disc >= PB_R(0.0)) {
                x = w - PB_R(2.0) * a * c / (a * t + PB_SQRT(disc));
            }
            *slope = t - (w - x) / a;
        } else {
            x = (st - PB_R(0.5) * fl * w) / (t - PB_R(0.5) * fl); /* T > F: Tt fits */
            *slope = t - PB_R(0.5) * fl;
        }
    } else if (form == FORM_SPLIT_ABOVE) {
        const pb_real_t r = st - w * t; /* Tt(D) D / 2 = r */
        if (r >= PB_R(0.0)) {
            x = w + (lin ? PB_SQRT(PB_R(2.0) * a * r) : PB_R(2.0) * r / fl);
        }
        *slope = lin ? (x - w) / a : PB_R(0.5) * fl;
    } else if (form == FORM_DIP_0) {
        const pb_real_t r = PB_R(2.0) * st - pb_trans_time(law, w) * w; /* Tt(x) x = r */
        if (r > PB_R(0.0)) {
            x = lin ? PB_SQRT(a * r) : r / fl;
        }
        *slope = lin ? x / a : PB_R(0.5) * fl;
    } else if (form == FORM_DIP_LIN) {
        /* times 4 abar: D^2 + 2 abar T D + 4 abar c0 = 0, D > -abar T */
        const pb_real_t tp = t * (PB_R(1.0) + PB_EPS);
        const pb_real_t c0 = w * t - PB_R(0.5) * a * t * tp + PB_R(0.25) * a * tp * tp - st;
        const pb_real_t disc = a * a * t * t - PB_R(4.0) * a * c0;
        if (disc >= PB_R(0.0)) {
            x = w - PB_R(4.0) * a * c0 / (a * t + PB_SQRT(disc));
        }
        *slope = PB_R(0.5) * t + PB_R(0.5) * (x - w) / a;
    }
    return x;
}

int pb_seg_excess_root(const pb_trans_law_t *law, pb_real_t w, pb_real_t s_deg, pb_real_t dur_s,
                       pb_real_t lo, pb_real_t hi, pb_real_t probe, pb_real_t *x,
                       pb_real_t *slope)
{
    if (!(s_deg > PB_R(0.0))) {
        return 0;
    }
    pb_real_t e;
    int form = excess_form(law, probe, w, s_deg, dur_s, &e);
    /* Two tries: the piece at the probe, then the piece its root lies on. */
    for (int attempt = 0; attempt < 2 && form != FORM_NONE; attempt++) {
        const pb_real_t root = excess_form_root(law, form, e, w, s_deg, dur_s, slope);
        if (!(root > lo && root < hi)) {
            return 0;
        }
        pb_real_t e_root;
        const int form_root = excess_form(law, root, w, s_deg, dur_s, &e_root);
        if (form_root == form && e_root == e) {
            *x = root; /* on the piece whose form it solves: the root, to rounding */
            return 1;
        }
        form = form_root;
        e = e_root;
    }
    return 0;
}

int pb_seg_too_fast(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s_deg,
                    pb_real_t dur_s)
{
    fit_frame_t f;
    if (s_deg <= PB_R(0.0)) {
        return !(us == PB_R(0.0) && ue == PB_R(0.0));
    }
    return fit_frame(law, us, ue, s_deg, dur_s, &f) == PB_FIT_TOO_FAST;
}

/// solve_c() from the dip's lowest c, whose d the frame holds (f->d_low):
/// s at or just below it (fit_frame's tol) gives c_lo without a search.
static pb_real_t solve_c_dip(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s,
                             pb_real_t dur, const fit_frame_t *f, pb_real_t hi)
{
    return below_lo(f->d_low, s, f->c_lo, dur) ? f->c_lo : solve_c(law, us, ue, s, dur, f->c_lo, hi);
}

int pb_seg_fit(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s_deg,
               pb_real_t dur_s, pb_real_t ccap, pb_seg_t *seg)
{
    if (s_deg <= PB_R(0.0)) {
        pb_seg_hold(seg);
        return (us == PB_R(0.0) && ue == PB_R(0.0)) ? PB_FIT_OK : PB_FIT_TOO_FAST;
    }
    fit_frame_t f;
    const int verdict = fit_frame(law, us, ue, s_deg, dur_s, &f);
    if (verdict != PB_FIT_OK) {
        return verdict;
    }
    const pb_real_t m = f.m, big = f.big, tol = f.tol, d_m = f.d_m, d_big = f.d_big;
    const pb_real_t c_lo = f.c_lo;
    const int has_dip = f.has_dip;
    pb_real_t g;
    pb_real_t top = ccap;
    if (top < m) {
        /* Both ends faster than the target speed: dip no lower than allowed,
         * and no deeper than the target (it yields to m when even that fails). */
        (void)c_dist(law, us, ue, top, dur_s, &g);
        if (!(has_dip && fits_in(g, dur_s) && top >= c_lo)) {
            top = m;
        }
    }
    if (top < m) {
        const pb_real_t d_top = c_dist(law, us, ue, top, dur_s, &g);
        if (s_deg > d_top + tol) {
            return PB_FIT_TOO_SLOW;
        }
        finish_c(law, seg, us, solve_c_dip(law, us, ue, s_deg, dur_s, &f, top), ue, dur_s);
        return PB_FIT_OK;
    }
    if (s_deg <= d_m) {
        if (has_dip) {
            finish_c(law, seg, us, solve_c_dip(law, us, ue, s_deg, dur_s, &f, m), ue, dur_s);
        } else {
            finish_split(law, seg, us, ue, s_deg, dur_s); /* s == d_m within tol */
        }
        return PB_FIT_OK;
    }
    if (top >= big && s_deg > d_big) {
        /* Hump above both ends. */
        if (!(top > big && fits_in(g_beside_end(law, m, big), dur_s))) {
            if (s_deg <= d_big + tol) {
                finish_split(law, seg, us, ue, s_deg, dur_s);
                return PB_FIT_OK;
            }
            return PB_FIT_TOO_SLOW;
        }
        const pb_real_t c_hi = hump_high_end(law, us, ue, big, top, dur_s);
        if (s_deg > c_dist(law, us, ue, c_hi, dur_s, &g) + tol) {
            return PB_FIT_TOO_SLOW;
        }
        finish_c(law, seg, us, solve_c(law, us, ue, s_deg, dur_s, big, c_hi), ue, dur_s);
        return PB_FIT_OK;
    }
    /* Between the ends: a blend with its cruise between us and ue (Fig. 5:
     * slow down to the target speed, cruise, then stop), else the split. */
    const pb_real_t x = pb_minr(top, big);
    const pb_real_t d_x = c_dist(law, us, ue, x, dur_s, &g);
    if (s_deg <= d_x + tol || x >= big) {
        const pb_real_t c = solve_c(law, us, ue, s_deg, dur_s, m, x);
        const pb_real_t t1 = pb_trans_time(law, c - us);
        const pb_real_t t2 = pb_trans_time(law, c - ue);
        if (fits_in(t1 + t2, dur_s) && c > m && c < big) {
            finish(seg, us, c, ue, PB_R(0.0), t1, dur_s - t1 - t2, t2); /* finish_c() */
            return PB_FIT_OK;
        }
    }
    /* The split cruises only at the boundary speeds, which the via rule
     * allows even above the target (keep the faster speed / accelerate early). */
    if (s_deg <= d_big + tol) {
        finish_split(law, seg, us, ue, s_deg, dur_s);
        return PB_FIT_OK;
    }
    return PB_FIT_TOO_SLOW;
}

void pb_seg_pack(const pb_seg_t *seg, pb_seg_pack_t *pk)
{
    pk->us_deg_s = seg->us_deg_s;
    pk->c_deg_s = seg->c_deg_s;
    pk->ue_deg_s = seg->ue_deg_s;
    pk->ta_s = seg->ta_s;
    pk->t1_s = seg->t1_s;
    pk->t2_s = seg->t2_s;
}

void pb_seg_unpack(const pb_trans_law_t *law, const pb_seg_pack_t *pk, pb_real_t sign,
                   pb_real_t dur_s, pb_seg_t *seg)
{
    /* The operations of finish_c() and finish_split() (segment.h). */
    const pb_real_t us = pk->us_deg_s, c = pk->c_deg_s, ue = pk->ue_deg_s;
    const pb_real_t t1 = pk->t1_s;
    const pb_real_t t2 = pk->t2_s;
    (void)law; /* t1, t2 kept: R6 (sync.h) may have stretched them */
    const pb_real_t tc = (c == ue) ? pb_maxr(dur_s - t1, PB_R(0.0)) - pk->ta_s : dur_s - t1 - t2;
    finish(seg, us, c, ue, pk->ta_s, t1, tc, t2);
    seg->sign = sign;
}

pb_kin_t pb_seg_eval(const pb_seg_t *seg, pb_real_t ratio, pb_real_t t_s)
{
    const pb_real_t b1 = seg->ta_s, b2 = b1 + seg->t1_s, b3 = b2 + seg->tc_s;
    const pb_real_t us = seg->us_deg_s, c = seg->c_deg_s;
    pb_kin_t k;
    if (t_s < b1) {
        k.s_deg = us * t_s;
        k.v_deg_s = us;
        k.a_deg_s2 = PB_R(0.0);
    } else if (t_s < b2) {
        k = pb_trans_eval(ratio, us, c, seg->t1_s, t_s - b1);
        k.s_deg += us * b1;
    } else if (t_s < b3) {
        k.s_deg = us * b1 + PB_R(0.5) * seg->t1_s * (us + c) + c * (t_s - b2);
        k.v_deg_s = c;
        k.a_deg_s2 = PB_R(0.0);
    } else {
        k = pb_trans_eval(ratio, c, seg->ue_deg_s, seg->t2_s, t_s - b3);
        k.s_deg += us * b1 + PB_R(0.5) * seg->t1_s * (us + c) + c * seg->tc_s;
    }
    k.s_deg *= seg->sign;
    k.v_deg_s *= seg->sign;
    k.a_deg_s2 *= seg->sign;
    return k;
}
