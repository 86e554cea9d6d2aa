/// The closed-form solvers of issue 10 against brute force: each one's
/// answer next to the plain bisection that docs/algorithm.md defines
/// (mid = (lo + hi) / 2, a fixed number of halvings, written out here),
/// over PBT_SOLVER_CASES (10^5) seeded random inputs per solver, with the
/// regime boundaries drawn on purpose: end speeds and distances exactly at
/// the kinks of the duration law (pb_trans_kinks), the ramp floor F binding
/// (small changes, min_ramp_ticks up to 8) or absent (0 ticks), and the
/// jerk term binding (jmax from 10 deg/s^3).
///  - pb_via_reach (V3): the largest u <= cap that dtr(u_prev, u) <= s
///    allows, the closed form (via.c rise_root) replayed by
///    pb_bisect_replay_lo: the 40-step bisection's result, bit for bit;
///  - pb_via_speed's V2 (the stop root, via.c stop_root; V3 and V4 kept
///    out of the way): the bisection of "stop_dist(u) <= s_next", bit for bit;
///  - pb_seg_excess_root (V4, R4): where it answers, the boundary of
///    "pb_seg_fast_excess <= 0" that a bisection to the last bit finds, to
///    the rounding of the excess itself (its terms are ~ w T, and its slope
///    there tells how far that moves the root), over 10^5 inputs that
///    bracket a root; and it must answer for most of those without a jerk
///    limit (else it would be dead code).
/// (V3 and V2 check their roots themselves, pb_bisect_replay_lo: a wrong
/// closed form there costs a bisection, not a wrong speed; bench shows which.)
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <cmocka.h>

#include "parablend/bisect.h"
#include "parablend/profile.h"
#include "parablend/segment.h"
#include "parablend/via.h"
#include "pb_testutil.h"

#define PBT_SOLVER_CASES 100000L

/// The via speeds' bisection steps (docs/algorithm.md 3: 2/3 of the segments').
#define VIA_STEPS (PB_BISECT_STEPS * 2 / 3)

static double rnd(uint64_t *st, double a, double b)
{
    return a + (b - a) * (double)(pbt_rand(st) >> 11) / 9007199254740992.0;
}

/// Log-uniform in [a, b] (a > 0): small and large values alike.
static double rnd_log(uint64_t *st, double a, double b)
{
    return a * exp(rnd(st, 0.0, log(b / a)));
}

/// A random law: the limits of the property test's cases, with the ramp
/// floor absent, short or long and the jerk limit absent or binding.
static void random_law(uint64_t *st, pb_trans_law_t *law)
{
    static const uint32_t ramps[] = {0u, 1u, 4u, 4u, 8u};
    static const double rates[] = {100.0, 250.0, 500.0, 1000.0, 2000.0};
    const double amax = rnd_log(st, 1.0, 200.0);
    const double jmax = (pbt_rand(st) % 3u == 0u) ? rnd_log(st, 10.0, 2000.0) : 0.0;
    const double ratio = (pbt_rand(st) % 5u == 0u) ? 0.0 : rnd(st, 0.0, 0.95);
    pb_trans_law_init(law, (pb_real_t)amax, (pb_real_t)jmax, (pb_real_t)ratio,
                      (pb_real_t)(1.0 / rates[pbt_rand(st) % 5u]), ramps[pbt_rand(st) % 5u]);
}

/// A speed: 0, or near 0, or up to 50 deg/s.
static pb_real_t random_speed(uint64_t *st)
{
    const uint64_t r = pbt_rand(st) % 8u;
    return (r == 0u) ? PB_R(0.0) : (pb_real_t)((r == 1u) ? rnd_log(st, 1e-6, 1e-2) : rnd(st, 0.0, 50.0));
}

/// One of the kinks of the law beside u (pb_trans_kinks) above 0, or u.
static pb_real_t random_kink(uint64_t *st, const pb_trans_law_t *law, pb_real_t u)
{
    pb_real_t k[PB_TRANS_KINKS];
    const int n = pb_trans_kinks(law, u, k);
    const pb_real_t x = k[pbt_rand(st) % (uint64_t)n];
    return (x > PB_R(0.0)) ? x : u;
}

/* ---- V3: pb_via_reach ---- */

typedef struct {
    const pb_trans_law_t *law;
    pb_real_t u0, s, capn;
} reach_t;

static int reach_ok(const reach_t *r, pb_real_t u) { return pb_trans_dist(r->law, r->u0, u) <= r->s; }

/// (V2) distance to slow from u to the next target, then stop (via.h).
static pb_real_t stop_dist(const reach_t *r, pb_real_t u)
{
    if (u <= r->capn) {
        return pb_trans_dist(r->law, u, PB_R(0.0));
    }
    return pb_trans_dist(r->law, u, r->capn) + pb_trans_dist(r->law, r->capn, PB_R(0.0));
}

/// The plain bisection of pred on [lo, hi], keeping lo (pred(lo) true).
static pb_real_t plain_keep_lo(int (*pred)(const reach_t *, pb_real_t), const reach_t *r,
                               pb_real_t lo, pb_real_t hi, int steps)
{
    for (int i = 0; i < steps; i++) {
        const pb_real_t mid = PB_R(0.5) * (lo + hi);
        if (pred(r, mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

static int stop_ok(const reach_t *r, pb_real_t u) { return stop_dist(r, u) <= r->s; }

static void test_reach_is_the_bisection(void **state)
{
    (void)state;
    uint64_t st = 0x5eed0001u;
    long searched = 0, at_kink = 0;
    for (long i = 0; i < PBT_SOLVER_CASES; i++) {
        pb_trans_law_t law;
        random_law(&st, &law);
        const pb_real_t u0 = random_speed(&st);
        const pb_real_t cap = u0 + (pb_real_t)rnd(&st, 1e-6, 50.0);
        /* the distance that a target end speed needs: at a kink, or anywhere */
        const int kink = pbt_rand(&st) % 3u == 0u;
        pb_real_t target = kink ? random_kink(&st, &law, u0) : (pb_real_t)rnd(&st, 0.0, 60.0);
        if (!(target > u0)) {
            target = u0 + (pb_real_t)rnd_log(&st, 1e-9, 10.0);
        }
        pb_real_t s = pb_trans_dist(&law, u0, target);
        if (pbt_rand(&st) % 4u == 0u) {
            s = (pb_real_t)rnd_log(&st, 1e-9, 100.0); /* F u0 > s too: only u0 itself */
        }
        const reach_t r = {&law, u0, s, PB_R(0.0)};
        const pb_real_t got = pb_via_reach(&law, u0, s, cap);
        if (reach_ok(&r, cap)) {
            assert_true(got == cap);
            continue;
        }
        searched++;
        at_kink += kink;
        const pb_real_t want = plain_keep_lo(reach_ok, &r, u0, cap, VIA_STEPS);
        if (got != want) {
            print_message("case %ld: u0 %.17g s %.17g cap %.17g (a %g F %g K %g): reach %.17g, "
                          "bisection %.17g\n",
                          i, (double)u0, (double)s, (double)cap, (double)law.amean_deg_s2,
                          (double)law.floor_s, (double)law.jerk_k_s2, (double)got, (double)want);
        }
        assert_true(got == want);
    }
    print_message("reach: %ld searched (%ld at a kink) of %ld\n", searched, at_kink,
                  PBT_SOLVER_CASES);
    assert_true(searched > PBT_SOLVER_CASES / 2);
}

static void test_stop_is_the_bisection(void **state)
{
    (void)state;
    uint64_t st = 0x5eed0002u;
    long searched = 0;
    for (long i = 0; i < PBT_SOLVER_CASES; i++) {
        pb_trans_law_t law;
        random_law(&st, &law);
        pb_via_in_t in;
        in.cap_deg_s = (pb_real_t)rnd(&st, 0.01, 50.0);
        in.cap_next_deg_s = (pbt_rand(&st) % 4u == 0u) ? in.cap_deg_s : (pb_real_t)rnd(&st, 0.01, 50.0);
        const pb_real_t top = in.cap_deg_s > in.cap_next_deg_s ? in.cap_deg_s : in.cap_next_deg_s;
        /* the next segment's length: what a speed at a kink needs to stop, or anywhere */
        const reach_t r0 = {&law, PB_R(0.0), PB_R(0.0), in.cap_next_deg_s};
        const uint64_t pick = pbt_rand(&st) % 3u;
        const pb_real_t at = random_kink(&st, &law, pick == 0u ? in.cap_next_deg_s : PB_R(0.0));
        in.s_next_deg = (pick < 2u && at > PB_R(0.0)) ? stop_dist(&r0, at)
                                                      : (pb_real_t)rnd_log(&st, 1e-6, 200.0);
        /* V3 out of the way (u_prev = top: reach keeps any u), V4 off */
        in.u_prev_deg_s = top;
        in.s_deg = PB_R(1e6);
        in.t_next_s = PB_R(0.0);
        const reach_t r = {&law, PB_R(0.0), in.s_next_deg, in.cap_next_deg_s};
        const pb_real_t got = pb_via_speed(&law, &in);
        if (stop_ok(&r, top)) {
            assert_true(got == top);
            continue;
        }
        searched++;
        const pb_real_t want = plain_keep_lo(stop_ok, &r, PB_R(0.0), top, VIA_STEPS);
        if (got != want) {
            print_message("case %ld: capn %.17g s_next %.17g top %.17g: V2 %.17g, bisection %.17g\n",
                          i, (double)in.cap_next_deg_s, (double)in.s_next_deg, (double)top,
                          (double)got, (double)want);
        }
        assert_true(got == want);
    }
    print_message("stop: %ld searched of %ld\n", searched, PBT_SOLVER_CASES);
    assert_true(searched > PBT_SOLVER_CASES / 2);
}

/* ---- V4 / R4: pb_seg_excess_root ---- */

static void test_excess_root_is_the_boundary(void **state)
{
    (void)state;
    uint64_t st = 0x5eed0003u;
    long bracketed = 0, answered = 0, answered_nojerk = 0, bracketed_nojerk = 0;
    double worst = 0.0;
    /* Draws until PBT_SOLVER_CASES of them bracket a root (about one in
     * twelve does), at most 40 times that many draws. */
    for (long i = 0; bracketed < PBT_SOLVER_CASES && i < 40 * PBT_SOLVER_CASES; i++) {
        pb_trans_law_t law;
        random_law(&st, &law);
        const pb_real_t w = random_speed(&st);
        const pb_real_t hi = (pb_real_t)rnd(&st, 1e-3, 60.0);
        /* the distance: what a profile from a kink (or any speed) covers, or any */
        const pb_real_t x_at = (pbt_rand(&st) % 2u) ? random_kink(&st, &law, w)
                                                    : (pb_real_t)rnd(&st, 0.0, (double)hi);
        const pb_real_t dur = pb_seg_min_time(&law, x_at, w, (pb_real_t)rnd_log(&st, 1e-3, 100.0),
                                              PB_R(60.0), NULL) *
                              (pb_real_t)rnd(&st, 1.0, 3.0);
        const pb_real_t s = (pb_real_t)rnd_log(&st, 1e-4, 200.0);
        if (!(dur > PB_R(0.0)) || !(dur < PB_R(1e4))) {
            continue;
        }
        const pb_real_t f_lo = pb_seg_fast_excess(&law, PB_R(0.0), w, s, dur);
        const pb_real_t f_hi = pb_seg_fast_excess(&law, hi, w, s, dur);
        if (!(f_lo <= PB_R(0.0) && f_hi > PB_R(0.0))) {
            continue;
        }
        bracketed++;
        bracketed_nojerk += law.jerk_k_s2 == PB_R(0.0);
        /* the boundary, to the type's resolution (until mid is an end) */
        pb_real_t lo = PB_R(0.0), up = hi;
        for (int k = 0; k < 200; k++) {
            const pb_real_t mid = PB_R(0.5) * (lo + up);
            if (mid == lo || mid == up) {
                break;
            }
            if (pb_seg_fast_excess(&law, mid, w, s, dur) <= PB_R(0.0)) {
                lo = mid;
            } else {
                up = mid;
            }
        }
        const pb_real_t probe = (pb_real_t)rnd(&st, 0.0, (double)hi);
        pb_real_t x, slope;
        if (!pb_seg_excess_root(&law, w, s, dur, PB_R(0.0), hi, probe, &x, &slope)) {
            continue;
        }
        answered++;
        answered_nojerk += law.jerk_k_s2 == PB_R(0.0);
        assert_true(slope > PB_R(0.0));
        /* Rounding of the excess: its terms are ~ (w + hi) T and s, each good
         * to eps; divided by its slope, that is how far its evaluated zero
         * may lie from the quadratic's. 4 of those, and 16 ulps of x. */
        const double eps = (double)PB_ROOT_ULP;
        const double noise = eps * ((double)(w + hi) * (double)dur + (double)s + 1.0);
        const double tol = 4.0 * noise / (double)slope + 16.0 * eps * ((double)hi + (double)w);
        const double err = fabs((double)x - (double)lo);
        if (err > worst * tol || worst == 0.0) {
            worst = (err / tol > worst) ? err / tol : worst;
        }
        if (!(err <= tol)) {
            print_message("case %ld: w %.17g s %.17g T %.17g hi %.17g (a %g F %g K %g): root "
                          "%.17g, bisection %.17g, slope %g, tol %g\n",
                          i, (double)w, (double)s, (double)dur, (double)hi,
                          (double)law.amean_deg_s2, (double)law.floor_s, (double)law.jerk_k_s2,
                          (double)x, (double)lo, (double)slope, tol);
        }
        assert_true(err <= tol);
    }
    print_message("excess root: %ld bracketed, %ld answered in closed form (no jerk: %ld of %ld), "
                  "worst error %.3g of its tolerance\n",
                  bracketed, answered, answered_nojerk, bracketed_nojerk, worst);
    assert_true(bracketed == PBT_SOLVER_CASES);
    assert_true(answered_nojerk * 2 > bracketed_nojerk);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reach_is_the_bisection),
        cmocka_unit_test(test_stop_is_the_bisection),
        cmocka_unit_test(test_excess_root_is_the_boundary),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
