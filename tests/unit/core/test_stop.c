/// pb_stop(), the controlled stop: from any tick, the motion comes to rest
/// within the limits on a waypoint, no later than the end of the segment
/// after the one running, and never jumps. Each run is checked by the
/// independent streaming checker (pb_testutil) against the waypoint list cut
/// after the waypoint the stop rests on: limits, continuity, no acceleration
/// step, direction, overshoot, waypoints hit in order, rest at the end.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>

#include "pb_testutil.h"

static pbt_case_t g_case, g_cut;
static pbt_check_t g_check;
static pb_planner_t g_p;
static int g_moving_at_stop; /* some joint had v != 0 on the tick before pb_stop() */

/* Runs case c, calls pb_stop() before tick stop_tick (1-based), checks the
 * whole motion against c cut where the stop rests. Returns the ticks after
 * the stop, and the waypoint index it rests on in *rest_wp. */
static long run_with_stop(const pbt_case_t *c, long stop_tick, int *rest_wp)
{
    assert_int_equal(pb_init(&g_p, &c->cfg, c->wp[0]), PB_OK);
    g_cut = *c;
    pbt_check_init(&g_check, &g_cut);
    int pushed = 1, reached = 0, stopped = 0;
    long ticks = 0, after = 0;
    pb_setpoint_t last = {0, {0}, {0}, {0}, 0u, 0u};
    for (;;) {
        while (!stopped && pushed < c->n_wp && pb_free_slots(&g_p) > 0u) {
            pb_waypoint_t wp;
            for (int j = 0; j < PB_JOINTS; j++) {
                wp.q_deg[j] = c->wp[pushed][j];
            }
            wp.speed_deg_s = c->speed[pushed];
            wp.tag = (uint32_t)pushed;
            assert_int_equal(pb_push(&g_p, &wp), PB_OK);
            if (++pushed == c->n_wp) {
                assert_int_equal(pb_end_stream(&g_p), PB_OK);
            }
        }
        if (c->n_wp == 1 && ticks == 0) {
            assert_int_equal(pb_end_stream(&g_p), PB_OK);
        }
        if (!stopped && ticks + 1 == stop_tick) {
            const uint32_t free0 = pb_free_slots(&g_p);
            assert_int_equal(pb_stop(&g_p), PB_OK);
            assert_true(pb_free_slots(&g_p) >= free0);
            /* What is left in the ring is where it rests. */
            const int left = (int)((uint32_t)PB_RING_CAP - pb_free_slots(&g_p));
            assert_true(left <= 2);
            g_cut.n_wp = reached + left + 1;
            assert_true(g_cut.n_wp <= c->n_wp);
            stopped = 1;
            g_moving_at_stop = 0;
            for (int j = 0; j < PB_JOINTS; j++) {
                g_moving_at_stop |= last.v_deg_s[j] != PB_R(0.0);
            }
            /* After a stop nothing more is taken. */
            pb_waypoint_t wp = {{0}, PB_R(0.0), 0u};
            assert_int_equal(pb_push(&g_p, &wp), PB_ERR_STATE);
        }
        const uint32_t before = pb_free_slots(&g_p);
        pb_setpoint_t sp;
        const int st = pb_step(&g_p, &sp);
        assert_true(st >= 0);
        ticks++;
        after += stopped;
        const int hit = pb_free_slots(&g_p) > before;
        reached += hit;
        pbt_check_tick(&g_check, &sp, hit, st);
        last = sp;
        if (st == PB_FINISHED) {
            break;
        }
        assert_true(ticks < 50000000L);
    }
    if (!stopped) {
        g_cut.n_wp = c->n_wp; /* the stream ended first */
    }
    pbt_check_end(&g_check);
    if (g_check.violations != 0) {
        fail_msg("stop at tick %ld: %s", stop_tick, g_check.first);
    }
    assert_int_equal(g_check.next_wp, g_cut.n_wp);
    *rest_wp = g_cut.n_wp - 1;
    return after;
}

static void test_paper_case_stopped_at_every_100th_tick(void **state)
{
    (void)state;
    assert_int_equal(pbt_load_waypoints("tests/vectors/paper_formula2.csv", &g_case), 0);
    pb_config_default(&g_case.cfg);
    /* Waypoint k is reached on tick wt[k] (test_planner.c: the paper case). */
    const long wt[] = {0, 779, 1834, 2889, 3944, 4722, 5500, 6555, 7610};
    int rest = 0;
    for (long t = 1; t <= 7610; t += 100) {
        const long after = run_with_stop(&g_case, t, &rest);
        int k = 1; /* the segment running at tick t ends on waypoint k */
        while (wt[k] < t) {
            k++;
        }
        /* It rests at the end of the running segment or of the next one;
         * before the first tick it is at rest on the start and stays. */
        if (t == 1) {
            assert_int_equal(rest, 0);
            continue;
        }
        assert_true(rest == k || rest == k + 1);
        /* Ending at rest makes the last segment longer than passing its
         * waypoint at speed, here at most twice as long (measured: 1.36x). */
        assert_true(t + after <= wt[rest - 1] + 2 * (wt[rest] - wt[rest - 1]) + 1);
        assert_true(t + after >= wt[rest] + 1);
    }
}

/* A stop on the tick a waypoint is reached (between segments, at speed), on
 * the first tick, and before the first tick (at rest: finished at once). */
static void test_paper_case_stop_between_segments_and_at_rest(void **state)
{
    (void)state;
    assert_int_equal(pbt_load_waypoints("tests/vectors/paper_formula2.csv", &g_case), 0);
    pb_config_default(&g_case.cfg);
    int rest;
    const long waypoint_ticks[] = {779, 1834, 2889, 3944, 4722, 5500, 6555};
    for (size_t i = 0; i < sizeof waypoint_ticks / sizeof waypoint_ticks[0]; i++) {
        (void)run_with_stop(&g_case, waypoint_ticks[i] + 1, &rest);
        /* At waypoint i + 1: at rest there, it stays; at speed, it stops on the next. */
        assert_int_equal(rest, (int)i + 1 + g_moving_at_stop);
    }
    assert_int_equal(pb_init(&g_p, &g_case.cfg, g_case.wp[0]), PB_OK);
    assert_int_equal(pb_stop(&g_p), PB_OK); /* nothing queued, at rest */
    pb_setpoint_t sp;
    assert_int_equal(pb_step(&g_p, &sp), PB_FINISHED);
    assert_true(sp.v_deg_s[0] == PB_R(0.0) && sp.q_deg[0] == g_case.wp[0][0]);
    assert_int_equal(pb_stop(NULL), PB_ERR_ARG);
}

static void test_random_cases_stopped_at_random_ticks(void **state)
{
    (void)state;
    uint64_t rng = 0x5709ULL;
    const long n_cases = pbt_env_long("PB_STOP_CASES", 400L);
    for (long i = 0; i < n_cases; i++) {
        const long t = pbt_random_stop_case(&rng, &g_case, 12);
        assert_true(t >= 1);
        int rest;
        (void)run_with_stop(&g_case, t, &rest);
    }
    printf("stop: %ld random cases stopped at a random tick, all checked\n", n_cases);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_paper_case_stopped_at_every_100th_tick),
        cmocka_unit_test(test_paper_case_stop_between_segments_and_at_rest),
        cmocka_unit_test(test_random_cases_stopped_at_random_ticks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
