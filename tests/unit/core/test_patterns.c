/// The 27 sign patterns of (M_{i-1}, M_i, M_{i+1}) in {+, 0, -}^3 (Table 3
/// shows 9 of them), one unit test each. Joint 1 moves through four
/// waypoints 0, 5a, 5a+5b, 5a+5b+5c (paper limits: 10 deg/s, 20 deg/s^2,
/// r = 0.8, 1 kHz); the other joints hold. For the middle segment M_i:
///  - it passes P_{i-1} moving iff a == b != 0, and P_i iff b == c != 0,
///    and then at the full 10 deg/s (5 deg leave room to stop from 10);
///  - its duration follows by hand: both ends moving 5/10 = 0.5 s; one end
///    at rest 10/18 + (5 - 10/18*5)/10 = 0.7778 s; rest to rest
///    2 sqrt(5/18) = 1.0541 s; a hold one tick;
///  - every invariant of the checker holds (direction, no overshoot, a hold
///    does not move, limits, continuity, waypoints on their ticks).
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <cmocka.h>

#include "pb_testutil.h"

#ifdef PB_REAL_FLOAT
#define VTOL 1e-4
#else
#define VTOL 1e-12
#endif

static pbt_case_t g_case;
static pbt_check_t g_check;

static void run_pattern(int a, int b, int c)
{
    pbt_case_t *cs = &g_case;
    pb_config_default(&cs->cfg);
    cs->n_wp = 4;
    const int steps[3] = {a, b, c};
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < PB_JOINTS; j++) {
            cs->wp[i][j] = PB_R(0.0);
        }
        cs->speed[i] = PB_R(0.0);
        if (i > 0) {
            cs->wp[i][0] = cs->wp[i - 1][0] + (pb_real_t)(5 * steps[i - 1]);
        }
    }
    pbt_check_init(&g_check, cs);
    int rc;
    const long ticks = pbt_run(cs, &g_check, &rc);
    assert_int_equal(rc, PB_OK);
    assert_true(ticks > 0);
    if (g_check.violations != 0) {
        fail_msg("pattern (%d,%d,%d): %s", a, b, c, g_check.first);
    }
    /* Speeds at P1 and P2 are the setpoints of their ticks: re-run to read them. */
    static pb_planner_t p;
    assert_int_equal(pb_init(&p, &cs->cfg, cs->wp[0]), PB_OK);
    for (int i = 1; i < 4; i++) {
        pb_waypoint_t wp = {{0}, PB_R(0.0), 0u};
        for (int j = 0; j < PB_JOINTS; j++) {
            wp.q_deg[j] = cs->wp[i][j];
        }
        assert_int_equal(pb_push(&p, &wp), PB_OK);
    }
    assert_int_equal(pb_end_stream(&p), PB_OK);
    pb_setpoint_t sp;
    double v_at[4] = {0};
    int reached = 0;
    while (reached < 3) {
        const uint32_t before = pb_free_slots(&p);
        assert_true(pb_step(&p, &sp) >= 0);
        if (pb_free_slots(&p) > before) {
            reached++;
            v_at[reached] = (double)sp.v_deg_s[0];
        }
    }
    const int pass1 = (a == b && b != 0);
    const int pass2 = (b == c && c != 0);
    PBT_NEAR(fabs(v_at[1]), pass1 ? 10.0 : 0.0, VTOL);
    PBT_NEAR(fabs(v_at[2]), pass2 ? 10.0 : 0.0, VTOL);
    if (pass1) {
        assert_true(v_at[1] * b > 0.0);
    }
    const uint32_t n_mid = g_check.wp_tick[2] - g_check.wp_tick[1];
    uint32_t expect;
    if (b == 0) {
        expect = 1u;
    } else if (pass1 && pass2) {
        expect = 500u;
    } else if (pass1 || pass2) {
        expect = 778u;  /* 0.77778 s */
    } else {
        expect = 1055u; /* 1.05409 s */
    }
    assert_int_equal(n_mid, expect);
}

#define PATTERN(name, a, b, c) \
    static void test_##name(void **state) { (void)state; run_pattern(a, b, c); }
#define P +1
#define Z 0
#define N -1
PATTERN(ppp, P, P, P) PATTERN(ppz, P, P, Z) PATTERN(ppn, P, P, N)
PATTERN(pzp, P, Z, P) PATTERN(pzz, P, Z, Z) PATTERN(pzn, P, Z, N)
PATTERN(pnp, P, N, P) PATTERN(pnz, P, N, Z) PATTERN(pnn, P, N, N)
PATTERN(zpp, Z, P, P) PATTERN(zpz, Z, P, Z) PATTERN(zpn, Z, P, N)
PATTERN(zzp, Z, Z, P) PATTERN(zzz, Z, Z, Z) PATTERN(zzn, Z, Z, N)
PATTERN(znp, Z, N, P) PATTERN(znz, Z, N, Z) PATTERN(znn, Z, N, N)
PATTERN(npp, N, P, P) PATTERN(npz, N, P, Z) PATTERN(npn, N, P, N)
PATTERN(nzp, N, Z, P) PATTERN(nzz, N, Z, Z) PATTERN(nzn, N, Z, N)
PATTERN(nnp, N, N, P) PATTERN(nnz, N, N, Z) PATTERN(nnn, N, N, N)

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ppp), cmocka_unit_test(test_ppz), cmocka_unit_test(test_ppn),
        cmocka_unit_test(test_pzp), cmocka_unit_test(test_pzz), cmocka_unit_test(test_pzn),
        cmocka_unit_test(test_pnp), cmocka_unit_test(test_pnz), cmocka_unit_test(test_pnn),
        cmocka_unit_test(test_zpp), cmocka_unit_test(test_zpz), cmocka_unit_test(test_zpn),
        cmocka_unit_test(test_zzp), cmocka_unit_test(test_zzz), cmocka_unit_test(test_zzn),
        cmocka_unit_test(test_znp), cmocka_unit_test(test_znz), cmocka_unit_test(test_znn),
        cmocka_unit_test(test_npp), cmocka_unit_test(test_npz), cmocka_unit_test(test_npn),
        cmocka_unit_test(test_nzp), cmocka_unit_test(test_nzz), cmocka_unit_test(test_nzn),
        cmocka_unit_test(test_nnp), cmocka_unit_test(test_nnz), cmocka_unit_test(test_nnn),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
