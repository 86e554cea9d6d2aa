/// One joint over one segment (firmware/core/segment.c): shortest times
/// derived by hand, refits that cover exactly the distance in exactly the
/// duration, and the TOO_FAST / TOO_SLOW answers.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <cmocka.h>

#include "pb_testutil.h"

#ifdef PB_REAL_FLOAT
#define TOL 1e-4
#else
#define TOL 1e-9
#endif

static pb_trans_law_t paper_law(void)
{
    pb_trans_law_t law;
    pb_trans_law_init(&law, PB_R(20.0), PB_R(0.0), PB_R(0.8), PB_R(0.001), 4u);
    return law;
}

/// Samples the profile: distance at the end, speed at both ends, the
/// speeds in [0, vmax], and a monotone position.
static void check_profile(const pb_seg_t *seg, double us, double ue, double s, double dur,
                          double vmax)
{
    const int n = 4000;
    double prev = 0.0;
    for (int i = 0; i <= n; i++) {
        const pb_kin_t k = pb_seg_eval(seg, PB_R(0.8), (pb_real_t)(dur * i / n));
        assert_true((double)k.v_deg_s >= -TOL);
        assert_true((double)k.v_deg_s <= vmax + TOL);
        assert_true((double)k.s_deg >= prev - TOL);
        prev = (double)k.s_deg;
        if (i == 0) {
            PBT_NEAR(k.v_deg_s, us, TOL);
        }
        if (i == n) {
            PBT_NEAR(k.v_deg_s, ue, TOL);
            PBT_NEAR(k.s_deg, s, 100 * TOL);
            PBT_NEAR(k.a_deg_s2, 0.0, TOL);
        }
    }
    PBT_NEAR(seg->ta_s + seg->t1_s + seg->tc_s + seg->t2_s, dur, TOL);
}

static void test_min_times_by_hand(void **state)
{
    (void)state;
    const pb_trans_law_t law = paper_law();
    pb_seg_t seg;
    /* rest to rest, triangular: 2 sqrt(5/18) */
    PBT_NEAR(pb_seg_min_time(&law, PB_R(0.0), PB_R(0.0), PB_R(5.0), PB_R(10.0), &seg),
             2.0 * sqrt(5.0 / 18.0), TOL);
    check_profile(&seg, 0.0, 0.0, 5.0, 2.0 * sqrt(5.0 / 18.0), 10.0);
    /* rest to rest with a cruise: 2*10/18 + (10 - 2*10/18*5)/10 */
    PBT_NEAR(pb_seg_min_time(&law, PB_R(0.0), PB_R(0.0), PB_R(10.0), PB_R(10.0), &seg),
             2.0 * 10.0 / 18.0 + (10.0 - 100.0 / 18.0) / 10.0, TOL);
    /* passing at full speed: pure cruise */
    PBT_NEAR(pb_seg_min_time(&law, PB_R(10.0), PB_R(10.0), PB_R(5.0), PB_R(10.0), &seg), 0.5, TOL);
    check_profile(&seg, 10.0, 10.0, 5.0, 0.5, 10.0);
    /* Fig. 5, second segment: 10 -> cruise 5 -> 0 over 5 deg = 1.0 s */
    PBT_NEAR(pb_seg_min_time(&law, PB_R(10.0), PB_R(0.0), PB_R(5.0), PB_R(5.0), &seg), 1.0, TOL);
    PBT_NEAR(seg.c_deg_s, 5.0, TOL);
    check_profile(&seg, 10.0, 0.0, 5.0, 1.0, 10.0);
    /* hold */
    PBT_NEAR(pb_seg_min_time(&law, PB_R(0.0), PB_R(0.0), PB_R(0.0), PB_R(10.0), &seg), 0.0, 0.0);
}

/* pb_seg_fit with the limits of paper_law(), the values given as doubles. */
static int fit(double us, double ue, double s, double dur, double cap, pb_seg_t *seg)
{
    const pb_trans_law_t law = paper_law();
    return pb_seg_fit(&law, (pb_real_t)us, (pb_real_t)ue, (pb_real_t)s, (pb_real_t)dur, (pb_real_t)cap,
                      seg);
}

/* A refit that must succeed and cover the segment exactly; its cruise speed. */
static double fit_ok(double us, double ue, double s, double dur, double cap)
{
    pb_seg_t seg;
    assert_int_equal(fit(us, ue, s, dur, cap, &seg), PB_FIT_OK);
    check_profile(&seg, us, ue, s, dur, cap);
    return (double)seg.c_deg_s;
}

static void test_refit_covers_exactly(void **state)
{
    (void)state;
    /* Stretch a 5 deg rest-to-rest move from 1.054 s to 2 s: a slower hump. */
    (void)fit_ok(0.0, 0.0, 5.0, 2.0, 10.0);
    /* From rest to passing at 9 deg/s in a long segment: a blend. */
    const double blend = fit_ok(0.0, 9.0, 5.0, 1.055, 10.0);
    assert_true(blend > 0.0 && blend < 9.0);
    /* Passing at 10 both ends but stretched to 0.6 s: a dip. */
    assert_true(fit_ok(10.0, 10.0, 5.0, 0.6, 10.0) < 10.0);
}

static void test_refit_refusals(void **state)
{
    (void)state;
    pb_seg_t seg;
    /* 10 -> 10 over 5 deg in 0.7778 s: even the deepest dip covers 5.05 deg. */
    assert_int_equal(fit(10.0, 10.0, 5.0, 0.7778, 10.0, &seg), PB_FIT_TOO_FAST);
    /* rest to rest 5 deg in 1.0 s < 1.054 s */
    assert_int_equal(fit(0.0, 0.0, 5.0, 1.0, 10.0, &seg), PB_FIT_TOO_SLOW);
    /* no time for the speed change itself */
    assert_int_equal(fit(0.0, 10.0, 5.0, 0.5, 10.0, &seg), PB_FIT_TOO_SLOW);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_min_times_by_hand),
        cmocka_unit_test(test_refit_covers_exactly),
        cmocka_unit_test(test_refit_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
