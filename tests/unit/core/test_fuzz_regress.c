/// Regressions of bugs found by fuzzing (tests/fuzz/, make fuzz). Each test
/// names the crash input in tests/fuzz/regressions/ it comes from, where
/// there is one.
///
/// 1. pb_config_check accepted any vmax, amax > 0 and jmax >= 0, so tiny or
///    subnormal limits (a CAN host can COMMIT any float > 0) reached the
///    planner, which then gave up with PB_ERR_INTERNAL ("a bug") on the first
///    push or end of stream, e.g. amax 1e-100, or jmax 1e-20 with vmax 1e5.
///    Now limits below 1e-6 are refused, and a stream at the floors runs clean.
/// 2. A subnormal target speed (1e-323 deg/s) made a segment's duration
///    infinite, which ticks_for() turned into NaN ticks (inf - inf * 0), which
///    passed the 2^31-tick check: PB_ERR_INTERNAL instead of PB_ERR_RANGE
///    (fuzz_planner/subnormal-speed-end).
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "pb_testutil.h"

static pbt_case_t g_case;
static pbt_check_t g_check;

static void limits(pb_config_t *c, pb_real_t v, pb_real_t a, pb_real_t jm)
{
    pb_config_default(c);
    for (int j = 0; j < PB_JOINTS; j++) {
        c->vmax_deg_s[j] = v;
        c->amax_deg_s2[j] = a;
        c->jmax_deg_s3[j] = jm;
    }
}

static void test_tiny_limits_refused(void **state)
{
    (void)state;
    pb_config_t c;
    pb_planner_t p;
    const pb_real_t q0[PB_JOINTS] = {0};
    const pb_real_t tiny[] = {(pb_real_t)1e-30, (pb_real_t)1e-20, (pb_real_t)1e-7};
    for (size_t i = 0; i < sizeof tiny / sizeof tiny[0]; i++) {
        limits(&c, tiny[i], PB_R(20.0), PB_R(0.0));
        assert_int_equal(pb_config_check(&c), PB_ERR_CONFIG);
        limits(&c, PB_R(10.0), tiny[i], PB_R(0.0));
        assert_int_equal(pb_config_check(&c), PB_ERR_CONFIG);
        limits(&c, PB_R(10.0), PB_R(20.0), tiny[i]);
        assert_int_equal(pb_config_check(&c), PB_ERR_CONFIG);
    }
#ifndef PB_REAL_FLOAT
    /* Subnormal limits (double only: in float these literals are 0). */
    limits(&c, 7.9e-323, PB_R(20.0), PB_R(0.0));
    assert_int_equal(pb_config_check(&c), PB_ERR_CONFIG);
    limits(&c, PB_R(0.01), PB_R(20.0), 1e-300);
    assert_int_equal(pb_init(&p, &c, q0), PB_ERR_CONFIG); /* was: PB_ERR_INTERNAL on push */
    limits(&c, 1e-10, 1e-100, PB_R(0.0));
    assert_int_equal(pb_init(&p, &c, q0), PB_ERR_CONFIG); /* was: PB_ERR_INTERNAL on end */
#endif
    limits(&c, PB_R(1e5), PB_R(20.0), (pb_real_t)1e-20);
    assert_int_equal(pb_init(&p, &c, q0), PB_ERR_CONFIG); /* was: PB_ERR_INTERNAL on push */
    /* The floors themselves and jmax 0 (no jerk limit) stay valid. */
    limits(&c, PB_R(1e-6), PB_R(1e-6), PB_R(1e-6));
    assert_int_equal(pb_config_check(&c), PB_OK);
    limits(&c, PB_R(1e-6), PB_R(1e-6), PB_R(0.0));
    assert_int_equal(pb_config_check(&c), PB_OK);
}

/* A short stream at the floors: every invariant of the property checker. */
static void test_floor_limits_run(void **state)
{
    (void)state;
    static const double jm[2] = {0.0, 1e-6};
    for (int k = 0; k < 2; k++) {
        memset(&g_case, 0, sizeof g_case);
        limits(&g_case.cfg, PB_R(1e-6), PB_R(1e-6), (pb_real_t)jm[k]);
        g_case.cfg.rate_hz = 50u;
        g_case.n_wp = 3;
        for (int j = 0; j < PB_JOINTS; j++) {
            g_case.wp[1][j] = (pb_real_t)(1e-6 * (double)(j + 1));
            g_case.wp[2][j] = (pb_real_t)(-1e-6 * (double)j);
        }
        pbt_check_init(&g_check, &g_case);
        int rc = PB_OK;
        const long ticks = pbt_run(&g_case, &g_check, &rc);
        if (ticks < 0 || g_check.violations != 0) {
            fail_msg("jmax %g: %s (rc %d)", jm[k], ticks < 0 ? "planner error" : g_check.first, rc);
        }
    }
}

/* fuzz_planner/subnormal-speed-end, as FUZZ_TRACE=1 printed it (4 joints;
 * other builds run the same shape). */
static void test_subnormal_speed_is_range(void **state)
{
    (void)state;
#ifndef PB_REAL_FLOAT
    static const double vmax[4] = {9.8210260442753405, 0.47261750581736345, 0.01, 0.075584261223957103};
    static const double amax[4] = {20.780072518241738, 70.316755479464661, 70.316755479464661, 70.316755479464661};
    static const double q0[4] = {82.780000000000001, 241.73000000000002, -128, 10.31};
    static const double w1[4] = {82.779838868874137, 241.73000002596245, -128, 10.31};
    pb_config_t c;
    pb_planner_t p;
    pb_real_t q[PB_JOINTS];
    pb_waypoint_t wp;
    pb_config_default(&c);
    for (int j = 0; j < PB_JOINTS; j++) {
        c.vmax_deg_s[j] = vmax[j % 4];
        c.amax_deg_s2[j] = amax[j % 4];
        c.jmax_deg_s3[j] = 0.0;
        q[j] = q0[j % 4];
    }
    c.ratio = 0.0;
    c.rate_hz = 50u;
    c.min_ramp_ticks = 1u;
    assert_int_equal(pb_init(&p, &c, q), PB_OK);
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = w1[j % 4];
    }
    wp.speed_deg_s = 0.0;
    wp.tag = 0u;
    assert_int_equal(pb_push(&p, &wp), PB_OK);
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = 0.0;
    }
    wp.speed_deg_s = 1.9762625833649862e-323; /* the segment would never end */
    assert_int_equal(pb_push(&p, &wp), PB_OK);
    /* Issue 13: only the next segment is planned (planner.h T2), so the
     * second segment is planned once the first runs, by pb_service; its
     * failure is then the tick's when it is due: PB_ERR_RANGE, never
     * PB_ERR_INTERNAL (was PB_ERR_INTERNAL at pb_end_stream). */
    assert_int_equal(pb_end_stream(&p), PB_OK);
    pb_setpoint_t sp;
    int rc = PB_RUNNING;
    for (long t = 0; t < 100000 && rc >= 0; t++) {
        rc = pb_step(&p, &sp);
    }
    assert_int_equal(rc, PB_ERR_RANGE);
    assert_int_equal(pb_service(&p), PB_ERR_RANGE);
#else
    skip(); /* 1e-323 is 0 in float */
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tiny_limits_refused),
        cmocka_unit_test(test_floor_limits_run),
        cmocka_unit_test(test_subnormal_speed_is_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
