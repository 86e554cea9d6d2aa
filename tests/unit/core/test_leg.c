/// Legs (firmware/core/leg.c, planner.c R7; docs/algorithm.md sec. 6):
/// the collinearity test (L1), the virtual joint's law (L3), and a straight
/// line of short steps through the planner: one slot per leg, every tick on
/// the line, no stop inside it, the leg ends' tags reported, the end exact.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "parablend/planner.h"
#include "pb_testutil.h"

#ifdef PB_REAL_FLOAT
#define LINE_TOL 2e-4 /* float resolution at 50 deg */
#else
#define LINE_TOL 1e-9
#endif

static pb_planner_t g_p;

static void point(pb_real_t out[PB_JOINTS], double s, const double *dir)
{
    for (int j = 0; j < PB_JOINTS; j++) {
        out[j] = (pb_real_t)(s * dir[j]);
    }
}

static void test_extends(void **state)
{
    (void)state;
    double dir[PB_JOINTS] = {0}, one[PB_JOINTS] = {0};
    dir[0] = 1.0;
    dir[1] = 0.5;
    dir[2] = -0.25;
    one[0] = 1.0;
    pb_real_t a[PB_JOINTS], b[PB_JOINTS], x[PB_JOINTS];
    point(a, 0.0, dir);
    point(b, 1.0, dir);
    point(x, 2.5, dir);
    assert_true(pb_leg_extends(a, b, x));
    assert_false(pb_leg_extends(a, b, a)); /* behind b */
    assert_false(pb_leg_extends(a, b, b)); /* at b */
    assert_false(pb_leg_extends(a, a, x)); /* a == b */
    x[3 % PB_JOINTS] += PB_R(1e-3);        /* off the line */
    assert_false(pb_leg_extends(a, b, x));
    point(x, 2.5, dir);
    x[1] = b[1]; /* joint 2 stops on b -> x: not on the line */
    assert_false(pb_leg_extends(a, b, x));
    point(a, 0.0, one); /* along one axis, the others holding: a line too (L1) */
    point(b, 1.0, one);
    point(x, 2.0, one);
    assert_true(pb_leg_extends(a, b, x));
    x[1] = PB_R(1e-3); /* a holding joint moves on b -> x */
    assert_false(pb_leg_extends(a, b, x));
    x[1] = PB_R(0.0);
    point(x, 0.5, one); /* backwards */
    assert_false(pb_leg_extends(a, b, x));
}

static void test_virtual_law(void **state)
{
    (void)state;
    pb_trans_law_t law[PB_JOINTS];
    pb_real_t cap[PB_JOINTS], a[PB_JOINTS] = {0}, b[PB_JOINTS] = {0};
    for (int j = 0; j < PB_JOINTS; j++) {
        pb_trans_law_init(&law[j], (pb_real_t)(50.0 + 40.0 * j), (pb_real_t)(j == 1 ? 900.0 : 0.0),
                          PB_R(0.8), PB_R(0.001), 4u);
        cap[j] = (pb_real_t)(30.0 - 3.0 * j);
        b[j] = (pb_real_t)(j % 3 == 2 ? 0.0 : 1.0 + 0.7 * j);
    }
    pb_leg_t leg;
    pb_leg_make(&leg, law, cap, a, b);
    /* Tt_s(x) = max_j Tt_j(|u_j| x) for speed changes of every kind */
    for (double x = 0.01; x < 300.0; x *= 1.7) {
        double want = 0.0;
        for (int j = 0; j < PB_JOINTS; j++) {
            const double t = (double)pb_trans_time(&law[j], (pb_real_t)(fabs((double)leg.u[j]) * x));
            want = t > want ? t : want;
        }
        PBT_NEAR(pb_trans_time(&leg.law, (pb_real_t)x), want, 1e-5 * want);
    }
    double cap_s = 1e30;
    for (int j = 0; j < PB_JOINTS; j++) {
        if (leg.u[j] != PB_R(0.0)) {
            const double c = (double)cap[j] / fabs((double)leg.u[j]);
            cap_s = c < cap_s ? c : cap_s;
        }
    }
    PBT_NEAR(leg.cap_deg_s, cap_s, 1e-5 * cap_s);
}

/* 200 steps of 0.25 deg on one line (vmax 45, amax 200, r 0.85, 1 kHz:
 * the line of `make bench`, shorter). */
static void test_line_through_planner(void **state)
{
    (void)state;
    enum { N = 200 };
    double dir[PB_JOINTS] = {0};
    const double d4[4] = {1.0, 0.6, -0.4, 0.2};
    double norm = 0.0;
    for (int j = 0; j < 4 && j < PB_JOINTS; j++) {
        dir[j] = d4[j];
        norm += d4[j] * d4[j];
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        dir[j] /= sqrt(norm);
    }
    pb_config_t cfg;
    pb_config_default(&cfg);
    for (int j = 0; j < PB_JOINTS; j++) {
        cfg.vmax_deg_s[j] = PB_R(45.0);
        cfg.amax_deg_s2[j] = PB_R(200.0);
    }
    cfg.ratio = PB_R(0.85);
    const pb_real_t q0[PB_JOINTS] = {0};
    assert_int_equal(pb_init(&g_p, &cfg, q0), PB_OK);
    int k = 1;
    pb_setpoint_t sp;
    int rc = PB_RUNNING, reached = 0, moving = 0, rest_inside = 0;
    uint32_t last_tag = 0u;
    double worst = 0.0;
    while (rc != PB_FINISHED) {
        while (k <= N && pb_free_slots(&g_p) > 0u) {
            pb_waypoint_t wp = {{0}, PB_R(0.0), (uint32_t)k};
            point(wp.q_deg, 0.25 * k, dir);
            assert_int_equal(pb_push(&g_p, &wp), PB_OK);
            k++;
        }
        if (k == N + 1 && !g_p.ended) {
            /* (R7) absorbed waypoints use no slot: 200 of them fit in 32 */
            assert_true(pb_free_slots(&g_p) > 0u);
            assert_int_equal(pb_end_stream(&g_p), PB_OK);
        }
        rc = pb_step(&g_p, &sp);
        assert_true(rc >= 0);
        double along = 0.0;
        for (int j = 0; j < PB_JOINTS; j++) {
            along += (double)sp.q_deg[j] * dir[j];
        }
        for (int j = 0; j < PB_JOINTS; j++) {
            const double off = fabs((double)sp.q_deg[j] - along * dir[j]);
            worst = off > worst ? off : worst;
        }
        if (sp.reached) {
            reached++;
            assert_true(sp.reached_tag > last_tag);
            last_tag = sp.reached_tag;
        }
        moving |= sp.v_deg_s[0] > PB_R(0.0);
        rest_inside += moving && rc == PB_RUNNING && sp.v_deg_s[0] <= PB_R(0.0);
    }
    assert_true(worst <= LINE_TOL);
    assert_int_equal(rest_inside, 0);
    assert_int_equal(last_tag, N);
    assert_true(reached < N / 4); /* one report per leg end */
    pb_real_t end[PB_JOINTS];
    point(end, 0.25 * N, dir);
    assert_memory_equal(sp.q_deg, end, sizeof end);
}

/* A case of n short steps of h deg along dir from the origin (vmax 45,
 * amax 200, r 0.85, 1 kHz), for the streaming checker. */
static pbt_case_t g_case;
static pbt_check_t g_check;

static void line_case(pbt_case_t *c, const double *dir, int n, double h)
{
    pb_config_default(&c->cfg);
    for (int j = 0; j < PB_JOINTS; j++) {
        c->cfg.vmax_deg_s[j] = PB_R(45.0);
        c->cfg.amax_deg_s2[j] = PB_R(200.0);
    }
    c->cfg.ratio = PB_R(0.85);
    c->n_wp = n + 1;
    for (int i = 0; i <= n; i++) {
        point(c->wp[i], h * i, dir);
        c->speed[i] = PB_R(0.0);
    }
}

/* The planner on c, the checker on `seen` (c unless a test changes it);
 * the tick `bump` (0: none) moved by 1e-6 deg along `off`. */
static void run_checked(const pbt_case_t *c, const pbt_case_t *seen, uint32_t bump, const double *off)
{
    assert_int_equal(pb_init(&g_p, &c->cfg, c->wp[0]), PB_OK);
    pbt_check_init(&g_check, seen);
    int pushed = 1, st = PB_RUNNING;
    while (st != PB_FINISHED) {
        while (pushed < c->n_wp && pb_free_slots(&g_p) > 0u) {
            pb_waypoint_t wp = {{0}, c->speed[pushed], (uint32_t)pushed};
            for (int j = 0; j < PB_JOINTS; j++) {
                wp.q_deg[j] = c->wp[pushed][j];
            }
            assert_int_equal(pb_push(&g_p, &wp), PB_OK);
            if (++pushed == c->n_wp) {
                assert_int_equal(pb_end_stream(&g_p), PB_OK);
            }
        }
        const uint32_t before = pb_free_slots(&g_p);
        pb_setpoint_t sp;
        st = pb_step(&g_p, &sp);
        assert_true(st >= 0);
        if (sp.tick == bump) {
            for (int j = 0; j < PB_JOINTS; j++) {
                sp.q_deg[j] += (pb_real_t)(1e-6 * off[j]);
            }
        }
        pbt_check_tick(&g_check, &sp, pb_free_slots(&g_p) > before, st);
        assert_true(sp.tick < 10000000u);
    }
    pbt_check_end(&g_check);
}

/* One joint moving alone (L1: the others hold), a grid path's run: a leg.
 * The checker takes its inner waypoints passed between ticks. */
static void test_axis_run_is_a_leg(void **state)
{
    (void)state;
    double dir[PB_JOINTS] = {0};
    dir[1] = -1.0;
    line_case(&g_case, dir, 120, 0.25);
    run_checked(&g_case, &g_case, 0u, dir);
    if (g_check.violations != 0) {
        fail_msg("%s", g_check.first);
    }
    assert_int_equal(g_check.next_wp, g_case.n_wp);
    assert_true(g_check.passed_inside > 100);
}

#ifndef PB_REAL_FLOAT
/* The checker is not loose: a tick inside a leg 1e-6 deg off its line, or
 * a waypoint passed between ticks that is not on the line, is flagged
 * (double only: the float build's position tolerance is 1e-3 deg). */
static pbt_case_t g_seen;

static void test_checker_flags_legs_off_the_line(void **state)
{
    (void)state;
    double dir[PB_JOINTS] = {0}, perp[PB_JOINTS] = {0};
    dir[0] = 0.8;
    dir[2] = 0.6;
    perp[0] = -0.6;
    perp[2] = 0.8;
    line_case(&g_case, dir, 60, 0.25);
    run_checked(&g_case, &g_case, 0u, perp);
    assert_int_equal(g_check.violations, 0);
    const uint32_t mid = g_check.wp_tick[g_case.n_wp - 1] / 2u;
    run_checked(&g_case, &g_case, mid, perp);
    assert_int_equal(g_check.violations, 1);
    assert_non_null(strstr(g_check.first, "left its line"));
    g_seen = g_case;
    g_seen.wp[30][1] += PB_R(1e-3); /* not on the line the planner follows */
    run_checked(&g_case, &g_seen, 0u, perp);
    assert_true(g_check.violations > 0);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_extends),
        cmocka_unit_test(test_virtual_law),
        cmocka_unit_test(test_line_through_planner),
        cmocka_unit_test(test_axis_run_is_a_leg),
#ifndef PB_REAL_FLOAT
        cmocka_unit_test(test_checker_flags_legs_off_the_line),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
