/// The quick stop (brake.h, pb_quick_stop in planner.h): the time-optimal
/// jerk-limited stop of one joint, checked
///  - against closed-form cases worked out by hand below,
///  - from random states within the limits: rest exactly at the duration,
///    |a| <= amax, |jerk| <= J and continuity by finite differences on a
///    fine grid,
///  - for time-optimality against an independent brute force: the set of
///    states reachable with jerk in {-J, 0, +J} per grid step (interval hulls
///    per acceleration level), which never reaches rest faster than the true
///    optimum and comes within a few grid steps of it,
///  - in the planner: the paper case quick-stopped at many ticks, every tick
///    within the limits, no acceleration step, rest within the slowest
///    joint's brake time + 1 tick; compared with the controlled stop.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>

#include "parablend/brake.h"
#include "pb_testutil.h"

#ifdef PB_REAL_FLOAT
#define TOL_REL 2e-5 /* float: ~1e-7 per operation, a few dozen of them */
#else
#define TOL_REL 1e-11
#endif

static pb_brake_t g_b;

static void plan(double q0, double v0, double a0, double amax, double jerk, double vmax)
{
    pb_brake_plan(&g_b, (pb_real_t)q0, (pb_real_t)v0, (pb_real_t)a0, (pb_real_t)amax, (pb_real_t)jerk,
                  (pb_real_t)vmax);
}

static pb_kin_t at(double t) { return pb_brake_eval(&g_b, (pb_real_t)t); }

/* ---- closed-form cases -------------------------------------------------- */

/* Expected duration T and rest offset D; tolerances relative to them. */
static void expect(double T, double D, double scale_v)
{
    PBT_NEAR(pb_brake_duration(&g_b), T, TOL_REL * 10.0 * (1.0 + T));
    PBT_NEAR((double)pb_brake_rest_deg(&g_b) - (double)g_b.q0_deg, D, TOL_REL * 10.0 * (1.0 + fabs(D) + scale_v));
    const pb_kin_t e = pb_brake_eval(&g_b, pb_brake_duration(&g_b));
    assert_true(e.v_deg_s == PB_R(0.0) && e.a_deg_s2 == PB_R(0.0));
    PBT_NEAR(e.s_deg, D, TOL_REL * 10.0 * (1.0 + fabs(D) + scale_v));
}

static void test_hand_cases(void **state)
{
    (void)state;
    /* The paper's limits, amax = 20, J = amax / 0.004 = 5000 (4-tick ramps at 1 kHz).
     *
     * (A) v0 = 10, a0 = 0. v0 + a0^2/(2J) = 10 >= amax^2/J = 0.08, so ap = amax:
     *     t1 = 20/5000 = 0.004, t2 = 10/20 - 0.004 = 0.496, t3 = 0.004, T = 0.504.
     *     The acceleration is symmetric in time, so D = v0 T / 2 = 2.52.
     *     Piece by piece: phase 1: 10*0.004 - 5000*0.004^3/6 = 0.039946667,
     *     v = 10 - 5000*0.004^2/2 = 9.96; phase 2: 9.96*0.496 - 20*0.496^2/2 = 2.48,
     *     v = 0.04 = ap^2/(2J); phase 3: ap^3/(6 J^2) = 5.3333e-5. Sum 2.52. */
    plan(1.0, 10.0, 0.0, 20.0, 5000.0, 0.0);
    expect(0.504, 2.52, 10.0);
    PBT_NEAR(at(0.004).v_deg_s, 9.96, 1e-9 + TOL_REL * 100.0);
    PBT_NEAR(at(0.004).a_deg_s2, -20.0, TOL_REL * 100.0);
    PBT_NEAR(at(0.5).v_deg_s, 0.04, TOL_REL * 100.0);
    PBT_NEAR(at(0.002).a_deg_s2, -10.0, TOL_REL * 100.0);
    PBT_NEAR(at(0.002).s_deg, 10.0 * 0.002 - 5000.0 * 0.002 * 0.002 * 0.002 / 6.0, TOL_REL * 10.0);
    /* (F) the mirror image: v0 = -10. */
    plan(1.0, -10.0, 0.0, 20.0, 5000.0, 0.0);
    expect(0.504, -2.52, 10.0);
    PBT_NEAR(at(0.25).a_deg_s2, 20.0, TOL_REL * 100.0);

    /* (B) v0 = 0.05, a0 = 0: 0.05 < 0.08, so t2 = 0 and ap = sqrt(J v0) = sqrt(250)
     *     = 15.811 < amax; t1 = t3 = ap/J, T = 2 sqrt(v0/J) = 2 sqrt(1e-5) = 0.0063246,
     *     D = v0 T / 2 (symmetric) = 1.5811e-4. */
    plan(0.0, 0.05, 0.0, 20.0, 5000.0, 0.0);
    expect(2.0 * sqrt(1e-5), 0.05 * sqrt(1e-5), 0.05);
    PBT_NEAR(g_b.peak, sqrt(250.0), TOL_REL * 100.0);
    PBT_NEAR(at(sqrt(1e-5)).a_deg_s2, -sqrt(250.0), TOL_REL * 1000.0);

    /* (C) accelerating when the stop comes: v0 = 5, a0 = +20. v0 + a0^2/(2J) = 5.04:
     *     ap = 20, t1 = (20 + 20)/5000 = 0.008, t2 = 5.04/20 - 0.004 = 0.248, t3 = 0.004,
     *     T = 0.26. Phase 1: 5*0.008 + 20*0.008^2/2 - 5000*0.008^3/6 = 0.040213333,
     *     v = 5 + 0.16 - 0.16 = 5 (it rose to 5.04 at t = 0.004); phase 2:
     *     5*0.248 - 10*0.248^2 = 0.62496, v = 0.04; phase 3: 5.3333e-5.
     *     D = 0.66522666667. */
    plan(0.0, 5.0, 20.0, 20.0, 5000.0, 0.0);
    expect(0.26, 0.04 + 0.00064 - 5000.0 * 0.008 * 0.008 * 0.008 / 6.0 + 0.62496 + 8000.0 / 6.0 / 25e6, 5.0);
    PBT_NEAR(at(0.004).v_deg_s, 5.04, TOL_REL * 100.0);
    PBT_NEAR(at(0.004).a_deg_s2, 0.0, TOL_REL * 100.0);

    /* (D) already braking at amax: v0 = 5, a0 = -20: t1 = 0, t2 = 5.04/20 - 0.004 = 0.248,
     *     t3 = 0.004, T = 0.252, D = 0.62496 + 5.3333e-5. */
    plan(0.0, 5.0, -20.0, 20.0, 5000.0, 0.0);
    expect(0.252, 0.62496 + 8000.0 / 6.0 / 25e6, 5.0);

    /* (E) stopping velocity exactly 0: a0 = -10, v0 = a0^2/(2J) = 0.01: only the ramp of
     *     a to 0, T = |a0|/J = 0.002, D = J T^3 / 6 = 6.6667e-6 (v = J r^2 / 2). */
    plan(0.0, 0.01, -10.0, 20.0, 5000.0, 0.0);
    expect(0.002, 5000.0 * 8e-9 / 6.0, 0.01);
    /* ... and the same from the other side: a0 = +10, v0 = -0.01. */
    plan(0.0, -0.01, 10.0, 20.0, 5000.0, 0.0);
    expect(0.002, -5000.0 * 8e-9 / 6.0, 0.01);

    /* (G) the velocity cap: vmax = 10, v0 = 9.99, a0 = 20: ramping a0 to 0 at J would
     *     reach 9.99 + 0.04 = 10.03 > vmax. Phase 0: t0 = 2 * 0.01 / 20 = 0.001 (jerk
     *     -20000), distance 9.99*0.001 + 20*0.001^2/3, then case (A) from (10, 0):
     *     T = 0.505, D = 0.0099966667 + 2.52. */
    plan(0.0, 9.99, 20.0, 20.0, 5000.0, 10.0);
    expect(0.505, 9.99 * 0.001 + 20.0 * 1e-6 / 3.0 + 2.52, 10.0);
    PBT_NEAR(at(0.001).v_deg_s, 10.0, TOL_REL * 100.0);
    for (int i = 0; i <= 5050; i++) {
        assert_true(fabs((double)at(i * 1e-4).v_deg_s) <= 10.0 * (1.0 + TOL_REL * 10.0));
    }
    /* Without the cap the same state overshoots: it is the cap that holds vmax. */
    plan(0.0, 9.99, 20.0, 20.0, 5000.0, 0.0);
    PBT_NEAR(at(0.004).v_deg_s, 10.03, TOL_REL * 100.0);

    /* At rest: nothing to do. No limits: rest at once. */
    plan(3.0, 0.0, 0.0, 20.0, 5000.0, 10.0);
    assert_true(pb_brake_duration(&g_b) == PB_R(0.0));
    assert_true(at(0.0).s_deg == PB_R(0.0) && at(1.0).v_deg_s == PB_R(0.0));
    assert_true(pb_brake_rest_deg(&g_b) == PB_R(3.0));
    plan(3.0, 5.0, 1.0, 0.0, 5000.0, 10.0);
    assert_true(pb_brake_duration(&g_b) == PB_R(0.0));
    /* |a0| above amax (rounding) is clamped. */
    plan(0.0, 5.0, -20.0 * (1.0 + 1e-3), 20.0, 5000.0, 0.0);
    expect(0.252, 0.62496 + 8000.0 / 6.0 / 25e6, 5.0);
}

/* ---- random states: limits, continuity, rest ------------------------------ */

/* Checks g_b on a grid of n steps plus the phase boundaries; bounds as in
 * pb_testutil's checker (trapezoid errors of piecewise-polynomial motion). */
static void check_profile(double v0, double a0, double amax, double J, double vmax, const char *what)
{
    const double T = (double)pb_brake_duration(&g_b);
    const double vs = v0 + a0 * fabs(a0) / (2.0 * J);
    const double vpeak = fmax(fabs(v0), fabs(vs));
    const double tol_v = TOL_REL * 10.0 * (vpeak + amax * amax / J);
    const double tol_a = TOL_REL * 10.0 * amax;
    const double tol_s = TOL_REL * 10.0 * (fabs((double)g_b.dist_deg) + vpeak * T + 1e-9);
    /* starts where it is */
    const pb_kin_t k0 = at(0.0);
    PBT_NEAR(k0.s_deg, 0.0, tol_s);
    PBT_NEAR(k0.v_deg_s, v0, tol_v);
    if (g_b.t_end[0] > PB_R(0.0) || vmax <= 0.0) { /* (an immediate cap step excepted) */
        PBT_NEAR(k0.a_deg_s2, fmax(-amax, fmin(amax, a0)), tol_a);
    }
    /* rest, exactly, at the duration and after */
    const pb_kin_t ke = pb_brake_eval(&g_b, pb_brake_duration(&g_b)), kf = at(T * 1.5 + 1.0);
    if (ke.v_deg_s != PB_R(0.0) || ke.a_deg_s2 != PB_R(0.0) || kf.v_deg_s != PB_R(0.0) ||
        kf.a_deg_s2 != PB_R(0.0) || ke.s_deg != kf.s_deg) {
        fail_msg("%s: not at rest at the duration", what);
    }
    /* the grid: every step, and each boundary approached from both sides */
    enum { N = 3000 };
    double ts[N + 1 + 8];
    int n = 0;
    for (int i = 0; i <= N; i++) {
        ts[n++] = T * (double)i / (double)N;
    }
    for (int i = 0; i < 3; i++) {
        const double b = (double)g_b.t_end[i];
        if (b > 0.0 && b < T) {
            ts[n++] = b;
        }
    }
    /* insertion sort (n is small enough) */
    for (int i = 1; i < n; i++) {
        const double x = ts[i];
        int k = i - 1;
        while (k >= 0 && ts[k] > x) {
            ts[k + 1] = ts[k];
            k--;
        }
        ts[k + 1] = x;
    }
    pb_kin_t prev = at(ts[0]);
    const double sgn = vs >= 0.0 ? 1.0 : -1.0;
    double jmax_seen = 0.0;
    for (int i = 1; i < n; i++) {
        const double h = ts[i] - ts[i - 1];
        const pb_kin_t k = at(ts[i]);
        const double s0 = prev.s_deg, s1 = k.s_deg, v1 = k.v_deg_s, a1 = k.a_deg_s2;
        const double vp = prev.v_deg_s, ap = prev.a_deg_s2;
        if (!(fabs(a1) <= amax + tol_a)) {
            fail_msg("%s: |a| %.17g > amax %.17g at t %.9g", what, a1, amax, ts[i]);
        }
        if (vmax > 0.0 && !(fabs(v1) <= fmax(vmax, fabs(v0)) + tol_v)) {
            fail_msg("%s: |v| %.17g > vmax %.17g at t %.9g", what, v1, vmax, ts[i]);
        }
        /* jerk <= J (phase 0 of the cap excepted: it is steeper by design) */
        const double in_cap = ts[i] <= (double)g_b.t_end[0];
        if (h > 0.0 && !in_cap) {
            const double jk = fabs(a1 - ap) / h;
            jmax_seen = fmax(jmax_seen, jk);
            if (!(fabs(a1 - ap) <= J * h * (1.0 + 1e-9) + 2.0 * tol_a)) {
                fail_msg("%s: jerk %.17g > J %.17g at t %.9g", what, jk, J, ts[i]);
            }
        }
        /* continuity: position and velocity steps agree with the derivatives */
        const double jb = in_cap ? fabs((double)g_b.jk[0]) : J;
        if (!(fabs((s1 - s0) - 0.5 * h * (vp + v1)) <= h * h * h * jb / 12.0 * 1.001 + 2.0 * tol_s)) {
            fail_msg("%s: position step disagrees with velocity at t %.9g", what, ts[i]);
        }
        if (!(fabs((v1 - vp) - 0.5 * h * (ap + a1)) <= h * h * jb / 4.0 * 1.001 + 2.0 * tol_v)) {
            fail_msg("%s: velocity step disagrees with acceleration at t %.9g", what, ts[i]);
        }
        /* once a is against the motion, the joint never reverses */
        if (a1 * sgn < 0.0 && v1 * sgn < -tol_v) {
            fail_msg("%s: reverses at t %.9g (v %.17g)", what, ts[i], v1);
        }
        prev = k;
    }
    (void)jmax_seen;
    /* the rest position is the end of the grid */
    PBT_NEAR(prev.s_deg, g_b.sign * g_b.dist_deg, tol_s);
    PBT_NEAR(pb_brake_rest_deg(&g_b), (double)g_b.q0_deg + (double)(g_b.sign * g_b.dist_deg),
             TOL_REL * (1.0 + fabs((double)g_b.q0_deg) + (double)g_b.dist_deg));
}

/* A random state within the limits, with the edge cases mixed in. */
static void random_state(uint64_t *rng, double *v0, double *a0, double *amax, double *J, double *vmax)
{
    *amax = pbt_uniform(rng, 5.0, 2000.0);
    *J = *amax / pbt_uniform(rng, 0.0005, 0.05);
    *vmax = *amax * pbt_uniform(rng, 0.002, 2.0);
    const uint64_t kind = pbt_rand(rng) % 8u;
    *v0 = pbt_uniform(rng, -*vmax, *vmax);
    *a0 = pbt_uniform(rng, -*amax, *amax);
    if (kind == 0u) {
        *a0 = (pbt_rand(rng) & 1u) ? *amax : -*amax;
    } else if (kind == 1u) {
        *a0 = 0.0;
    } else if (kind == 2u) { /* stopping velocity (nearly) 0 */
        *v0 = -*a0 * fabs(*a0) / (2.0 * *J) * (1.0 + pbt_uniform(rng, -1e-6, 1e-6));
    } else if (kind == 3u) { /* tiny velocity */
        *v0 = pbt_uniform(rng, -1e-3, 1e-3) * *amax * *amax / *J;
    }
}

static void test_random_states(void **state)
{
    (void)state;
    uint64_t rng = 0xB4A4EULL;
    const long n = pbt_env_long("PB_BRAKE_CASES", 3000L);
    long capped = 0;
    for (long i = 0; i < n; i++) {
        double v0, a0, amax, J, vmax;
        random_state(&rng, &v0, &a0, &amax, &J, &vmax);
        const double q0 = pbt_uniform(&rng, -100.0, 100.0);
        char what[160];
        /* without the cap (pure brake) and with it */
        snprintf(what, sizeof what, "case %ld (v0 %.9g a0 %.9g amax %.9g J %.9g)", i, v0, a0, amax, J);
        plan(q0, v0, a0, amax, J, 0.0);
        assert_true(g_b.t_end[0] == PB_R(0.0));
        check_profile(v0, a0, amax, J, 0.0, what);
        /* the tick evaluation agrees with the time one */
        const double dt = 1.0 / (double)(100u << (pbt_rand(&rng) % 8u));
        pb_brake_set_ticks(&g_b, (pb_real_t)dt);
        for (uint32_t tk = 0u; (double)tk * dt <= (double)pb_brake_duration(&g_b) + dt && tk < 4000u; tk++) {
            const pb_kin_t x = pb_brake_eval_tick(&g_b, tk, (pb_real_t)dt);
            const pb_kin_t y = at((double)tk * dt);
            const double sc = fabs(v0) + amax * amax / J + amax;
            if (!(fabs((double)x.a_deg_s2 - (double)y.a_deg_s2) <= TOL_REL * 1e3 * amax &&
                  fabs((double)x.v_deg_s - (double)y.v_deg_s) <= TOL_REL * 1e3 * sc &&
                  fabs((double)x.s_deg - (double)y.s_deg) <= TOL_REL * 1e3 * (sc + (double)g_b.dist_deg))) {
                fail_msg("%s: tick %u evaluates apart from t = %.9g", what, tk, (double)tk * dt);
            }
            if (pb_brake_done_tick(&g_b, tk, (pb_real_t)dt) != (x.v_deg_s == PB_R(0.0) && x.a_deg_s2 == PB_R(0.0) &&
                                                                 (double)tk * dt >= (double)pb_brake_duration(&g_b) - dt)) {
                fail_msg("%s: tick %u: done and at rest disagree", what, tk);
            }
        }
        plan(q0, v0, a0, amax, J, vmax);
        capped += g_b.t_end[0] > PB_R(0.0);
        snprintf(what, sizeof what, "case %ld capped at vmax %.9g (v0 %.9g a0 %.9g)", i, vmax, v0, a0);
        check_profile(v0, a0, amax, J, vmax, what);
    }
    printf("brake: %ld random states, each with and without vmax (the cap acted in %ld)\n", n, capped);
}

/* ---- time-optimality against a brute force ------------------------------ */

/* Fewest grid steps h to rest from (v0, a0 = k0 J h), jerk in {-J, 0, +J} on
 * each step (a moves one grid level), |a| <= K J h = amax. For each level the
 * reachable velocities are kept as an interval [lo, hi]: by convexity of the
 * continuous problem (linear dynamics, convex limits) every point of it is
 * reachable with some jerk in [-J, J], so n h is an upper bound of the true
 * minimum time, and a tight one (a few steps) for small h. */
#define BF_K 24
static long brute_force_steps(double v0, int k0, double J, double h, long max_steps)
{
    static double lo[2][2 * BF_K + 1], hi[2][2 * BF_K + 1];
    static unsigned char ok[2][2 * BF_K + 1];
    int cur = 0;
    memset(ok, 0, sizeof ok);
    ok[cur][k0 + BF_K] = 1;
    lo[cur][k0 + BF_K] = hi[cur][k0 + BF_K] = v0;
    const double tol = 1e-12 * (fabs(v0) + BF_K * J * h * h);
    for (long n = 1; n <= max_steps; n++) {
        const int nx = 1 - cur;
        memset(ok[nx], 0, sizeof ok[nx]);
        for (int k = -BF_K; k <= BF_K; k++) {
            if (!ok[cur][k + BF_K]) {
                continue;
            }
            for (int d = -1; d <= 1; d++) {
                const int k2 = k + d;
                if (k2 < -BF_K || k2 > BF_K) {
                    continue;
                }
                const double dv = h * 0.5 * (double)(k + k2) * J * h;
                const double l = lo[cur][k + BF_K] + dv, u = hi[cur][k + BF_K] + dv;
                if (!ok[nx][k2 + BF_K]) {
                    ok[nx][k2 + BF_K] = 1;
                    lo[nx][k2 + BF_K] = l;
                    hi[nx][k2 + BF_K] = u;
                } else {
                    lo[nx][k2 + BF_K] = fmin(lo[nx][k2 + BF_K], l);
                    hi[nx][k2 + BF_K] = fmax(hi[nx][k2 + BF_K], u);
                }
            }
        }
        cur = nx;
        if (ok[cur][BF_K] && lo[cur][BF_K] <= tol && hi[cur][BF_K] >= -tol) {
            return n;
        }
    }
    return -1;
}

static void test_time_optimal_vs_brute_force(void **state)
{
    (void)state;
    uint64_t rng = 0x0B7151ULL;
    const long n = pbt_env_long("PB_BRAKE_BF_CASES", 400L);
    double worst_gap = 0.0;
    for (long i = 0; i < n; i++) {
        const double amax = pbt_uniform(&rng, 5.0, 500.0);
        const double t_ramp = pbt_uniform(&rng, 0.002, 0.02);
        const double J = amax / t_ramp;
        const double h = t_ramp / BF_K; /* amax = BF_K J h */
        const int k0 = (int)(pbt_rand(&rng) % (2u * BF_K + 1u)) - BF_K;
        const double a0 = (double)k0 * J * h;
        /* velocities from a fraction of a ramp's worth to several ramps */
        const double vscale = amax * t_ramp * pow(10.0, pbt_uniform(&rng, -2.0, 1.5));
        const double v0 = (pbt_rand(&rng) & 1u) ? vscale : -vscale;
        plan(0.0, v0, a0, amax, J, 0.0);
        const double T = (double)pb_brake_duration(&g_b);
        const long steps = brute_force_steps(v0, k0, J, h, (long)(T / h) + 4L * BF_K + 10L);
        if (steps < 0) {
            fail_msg("case %ld: brute force found no stop (v0 %.9g a0 %.9g T %.9g)", i, v0, a0, T);
        }
        const double tb = (double)steps * h;
        /* The brute force is feasible, so the optimum is <= tb: the closed form must not be slower. */
        if (!(T <= tb + h * 1e-6 + TOL_REL * 10.0 * T)) {
            fail_msg("case %ld: closed form %.12g s, but a stop in %.12g s exists (v0 %.9g a0 %.9g amax %.9g J %.9g)",
                     i, T, tb, v0, a0, amax, J);
        }
        /* ... and the brute force comes close: the comparison has teeth. */
        if (!(tb <= T + 3.0 * h)) {
            fail_msg("case %ld: brute force %.12g s far above the closed form %.12g s", i, tb, T);
        }
        worst_gap = fmax(worst_gap, (tb - T) / h);
    }
    printf("brake: %ld states, closed-form time <= brute force (grid h = ramp/%d), which is at most %.2f h above it\n",
           n, BF_K, worst_gap);
}

/* ---- in the planner ------------------------------------------------------ */

static pbt_case_t g_case;
static pb_planner_t g_p;

static void push_all(pb_planner_t *p, const pbt_case_t *c, int *pushed)
{
    while (*pushed < c->n_wp && pb_free_slots(p) > 0u) {
        pb_waypoint_t wp;
        for (int j = 0; j < PB_JOINTS; j++) {
            wp.q_deg[j] = c->wp[*pushed][j];
        }
        wp.speed_deg_s = c->speed[*pushed];
        wp.tag = (uint32_t)*pushed;
        assert_int_equal(pb_push(p, &wp), PB_OK);
        if (++*pushed == c->n_wp) {
            assert_int_equal(pb_end_stream(p), PB_OK);
        }
    }
}

/* The brake jerk the planner uses (planner.h). */
static double brake_jerk(const pb_config_t *cfg, int j)
{
    const double m = cfg->min_ramp_ticks > 2u ? (double)cfg->min_ramp_ticks : 2.0;
    double J = (double)cfg->amax_deg_s2[j] / (m / (double)cfg->rate_hz);
    if (cfg->jmax_deg_s3[j] > PB_R(0.0) && (double)cfg->jmax_deg_s3[j] < J) {
        J = (double)cfg->jmax_deg_s3[j];
    }
    return J;
}

/* Runs c, quick-stops before tick stop_tick (1-based), checks every tick
 * after it. Returns the ticks from the stop to rest (the FINISHED tick
 * included); *bound = ceil of the slowest brake in ticks. kind 0: quick
 * stop, 1: controlled stop (pb_stop; no checks beyond finishing). */
static long run_stopped(const pbt_case_t *c, long stop_tick, int kind, long *bound, long *capped)
{
    const pb_config_t *cfg = &c->cfg;
    const double dt = 1.0 / (double)cfg->rate_hz;
#ifdef PB_REAL_FLOAT
    const double tol = 1e-5, tol_q = 1e-4;
#else
    const double tol = 1e-12, tol_q = 1e-9;
#endif
    assert_int_equal(pb_init(&g_p, cfg, c->wp[0]), PB_OK);
    int pushed = 1, stopped = 0, cap = 0;
    long ticks = 0, after = 0;
    pb_setpoint_t last = {0, {0}, {0}, {0}, 0u, 0u};
    double da_before[PB_JOINTS] = {0};
    for (int j = 0; j < PB_JOINTS; j++) {
        last.q_deg[j] = c->wp[0][j];
    }
    if (c->n_wp == 1) {
        assert_int_equal(pb_end_stream(&g_p), PB_OK);
    }
    for (;;) {
        if (!stopped) {
            push_all(&g_p, c, &pushed);
        }
        if (!stopped && ticks + 1 == stop_tick) {
            stopped = 1;
            if (kind == 0) {
                assert_int_equal(pb_quick_stop(&g_p), PB_OK);
                assert_int_equal(pb_free_slots(&g_p), (uint32_t)PB_RING_CAP);
                pb_waypoint_t wp = {{0}, PB_R(0.0), 0u};
                assert_int_equal(pb_push(&g_p, &wp), PB_ERR_STATE);
                double longest = 0.0;
                for (int j = 0; j < PB_JOINTS; j++) {
                    longest = fmax(longest, (double)pb_brake_duration(&g_p.brake[j]));
                    cap |= g_p.brake[j].t_end[0] > PB_R(0.0);
                    /* the brake starts from the last setpoint */
                    assert_true(g_p.brake[j].q0_deg == last.q_deg[j]);
                }
                *bound = (long)ceil(longest / dt - 1e-6);
                assert_int_equal(pb_quick_stop(&g_p), PB_OK); /* again: no change */
            } else {
                assert_int_equal(pb_stop(&g_p), PB_OK);
            }
        }
        pb_setpoint_t sp;
        const int st = pb_step(&g_p, &sp);
        assert_true(st >= 0);
        ticks++;
        after += stopped;
        if (kind == 0) {
            for (int j = 0; j < PB_JOINTS; j++) {
                const double vmax = cfg->vmax_deg_s[j], amax = cfg->amax_deg_s2[j];
                const double J = brake_jerk(cfg, j);
                const double q1 = sp.q_deg[j], v1 = sp.v_deg_s[j], a1 = sp.a_deg_s2[j];
                const double da = fabs(a1 - (double)last.a_deg_s2[j]);
                const double noise = tol * 0.1 * (fabs(a1) + fabs((double)last.a_deg_s2[j]) + amax);
                if (!stopped) {
                    da_before[j] = fmax(da_before[j], da);
                    continue;
                }
                if (!isfinite(q1) || !isfinite(v1) || !isfinite(a1)) {
                    fail_msg("stop at %ld, tick %u joint %d: not finite", stop_tick, sp.tick, j + 1);
                }
                if (fabs(v1) > vmax * (1.0 + tol)) {
                    fail_msg("stop at %ld, tick %u joint %d: |v| %.17g > vmax", stop_tick, sp.tick, j + 1, v1);
                }
                if (fabs(a1) > amax * (1.0 + tol)) {
                    fail_msg("stop at %ld, tick %u joint %d: |a| %.17g > amax", stop_tick, sp.tick, j + 1, a1);
                }
                /* |da| <= J dt; only a velocity cap (phase 0) may be as steep as the
                 * planner itself was before the stop */
                const double da_lim = (cap ? fmax(J * dt, da_before[j]) : J * dt) * (1.0 + tol) + noise;
                if (da > da_lim) {
                    fail_msg("stop at %ld, tick %u joint %d: |da| %.17g > J dt %.17g", stop_tick, sp.tick,
                             j + 1, da, J * dt);
                }
                if (fabs(q1 - (double)last.q_deg[j]) > vmax * dt * (1.0 + tol) + tol_q * (1.0 + fabs(q1))) {
                    fail_msg("stop at %ld, tick %u joint %d: |dq| %.17g > vmax dt", stop_tick, sp.tick, j + 1,
                             fabs(q1 - (double)last.q_deg[j]));
                }
            }
        }
        last = sp;
        if (st == PB_FINISHED) {
            break;
        }
        assert_true(ticks < 50000000L);
    }
    if (!stopped) {
        return -1; /* the stream ended first */
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        assert_true(last.v_deg_s[j] == PB_R(0.0) && last.a_deg_s2[j] == PB_R(0.0));
    }
    /* FINISHED holds the position; pb_init starts anew. */
    pb_setpoint_t sp;
    assert_int_equal(pb_step(&g_p, &sp), PB_FINISHED);
    for (int j = 0; j < PB_JOINTS; j++) {
        assert_true(sp.q_deg[j] == last.q_deg[j] && sp.v_deg_s[j] == PB_R(0.0));
    }
    *capped += cap;
    return after;
}

static void test_paper_case_quick_stopped(void **state)
{
    (void)state;
    assert_int_equal(pbt_load_waypoints("tests/vectors/paper_formula2.csv", &g_case), 0);
    pb_config_default(&g_case.cfg);
    long bound = 0, capped = 0, worst_q = 0, worst_c = 0, n = 0;
    double ratio_sum = 0.0;
    char line[1024] = "";
    size_t used = 0;
    for (long t = 1; t <= 7610; t += 37) {
        const long q = run_stopped(&g_case, t, 0, &bound, &capped);
        const long cs = run_stopped(&g_case, t, 1, &bound, &capped);
        assert_true(q >= 1 && cs >= 1);
        /* no longer than the slowest joint's brake + the tick that reports rest */
        if (q > bound + 1) {
            fail_msg("stop at %ld: %ld ticks, slowest brake %ld ticks", t, q, bound);
        }
        assert_true(q <= cs + 1);
        worst_q = q > worst_q ? q : worst_q;
        worst_c = cs > worst_c ? cs : worst_c;
        ratio_sum += (double)q / (double)cs;
        n++;
        if (n % 27 == 1) { /* every 999 ticks */
            used += (size_t)snprintf(line + used, sizeof line - used, " t%ld: %ld/%ld", t, q, cs);
        }
    }
    assert_int_equal(capped, 0); /* the paper's transitions are gentler than J */
    printf("quick stop vs controlled stop, paper case (ticks to rest, quick/controlled):%s\n", line);
    printf("quick stop: %ld stops, longest %ld ticks (controlled: %ld), mean ratio quick/controlled %.3f\n", n,
           worst_q, worst_c, ratio_sum / (double)n);
}

/* Random streams (pb_testutil), quick-stopped at a random tick: the same checks. */
static void test_random_cases_quick_stopped(void **state)
{
    (void)state;
    uint64_t rng = 0x9C1C5ULL;
    const long n = pbt_env_long("PB_QSTOP_CASES", 300L);
    long capped = 0, bound = 0;
    for (long i = 0; i < n; i++) {
        const long t = pbt_random_stop_case(&rng, &g_case, 12);
        assert_true(t >= 1);
        const long q = run_stopped(&g_case, t, 0, &bound, &capped);
        assert_true(q >= 1 && q <= bound + 1);
    }
    printf("quick stop: %ld random streams stopped at a random tick, all checked (velocity cap used in %ld)\n", n,
           capped);
}

/* Short, steep transitions (1-tick ramps, amax 1000): the planner's jerk in
 * the ramp to cruise exceeds J, so stops there need the velocity cap to keep
 * |v| <= vmax; every tick of the first transition is tried. */
static void test_quick_stop_velocity_cap(void **state)
{
    (void)state;
    pb_config_default(&g_case.cfg);
    for (int j = 0; j < PB_JOINTS; j++) {
        g_case.cfg.amax_deg_s2[j] = PB_R(1000.0);
        g_case.wp[0][j] = PB_R(0.0);
        g_case.wp[1][j] = (pb_real_t)(20 + 10 * j);
    }
    g_case.cfg.min_ramp_ticks = 1u;
    g_case.speed[0] = g_case.speed[1] = PB_R(0.0);
    g_case.n_wp = 2;
    long capped = 0, bound = 0;
    for (long t = 1; t <= 30; t++) {
        const long q = run_stopped(&g_case, t, 0, &bound, &capped);
        assert_true(q >= 1 && q <= bound + 1);
    }
    assert_true(capped > 0);
    printf("quick stop: 1-tick ramps, stopped on each of the first 30 ticks: the velocity cap acted in %ld\n",
           capped);
}

/* At rest, before the first tick: finished at once, on the start. */
static void test_quick_stop_at_rest(void **state)
{
    (void)state;
    pb_config_t cfg;
    pb_config_default(&cfg);
    pb_real_t q0[PB_JOINTS];
    for (int j = 0; j < PB_JOINTS; j++) {
        q0[j] = (pb_real_t)(j + 1);
    }
    assert_int_equal(pb_init(&g_p, &cfg, q0), PB_OK);
    pb_waypoint_t wp = {{0}, PB_R(0.0), 0u};
    wp.q_deg[0] = PB_R(30.0);
    assert_int_equal(pb_push(&g_p, &wp), PB_OK);
    assert_int_equal(pb_quick_stop(&g_p), PB_OK);
    assert_int_equal(pb_free_slots(&g_p), (uint32_t)PB_RING_CAP);
    pb_setpoint_t sp;
    assert_int_equal(pb_step(&g_p, &sp), PB_FINISHED);
    assert_int_equal(sp.tick, 1u);
    for (int j = 0; j < PB_JOINTS; j++) {
        assert_true(sp.q_deg[j] == q0[j] && sp.v_deg_s[j] == PB_R(0.0) && sp.a_deg_s2[j] == PB_R(0.0));
    }
    assert_int_equal(pb_step(&g_p, &sp), PB_FINISHED);
    assert_int_equal(pb_end_stream(&g_p), PB_OK);
    assert_int_equal(pb_push(&g_p, &wp), PB_ERR_STATE);
    assert_int_equal(pb_quick_stop(NULL), PB_ERR_ARG);
    /* A new start after the quick stop works as usual. */
    assert_int_equal(pb_init(&g_p, &cfg, q0), PB_OK);
    assert_int_equal(pb_push(&g_p, &wp), PB_OK);
    assert_int_equal(pb_end_stream(&g_p), PB_OK);
    int st = PB_RUNNING;
    for (long k = 0; k < 100000 && st != PB_FINISHED; k++) {
        st = pb_step(&g_p, &sp);
    }
    assert_int_equal(st, PB_FINISHED);
    assert_true(sp.q_deg[0] == PB_R(30.0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hand_cases),
        cmocka_unit_test(test_random_states),
        cmocka_unit_test(test_time_optimal_vs_brute_force),
        cmocka_unit_test(test_paper_case_quick_stopped),
        cmocka_unit_test(test_random_cases_quick_stopped),
        cmocka_unit_test(test_quick_stop_velocity_cap),
        cmocka_unit_test(test_quick_stop_at_rest),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
