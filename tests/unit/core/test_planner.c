/// The planner's contract (planner.h): refused inputs, the shared vectors,
/// the paper's benchmark and Fig. 5, streaming through the fixed ring, and
/// starvation (rest exactly on the last known waypoint, resume from rest).
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>

#include "pb_testutil.h"

static pbt_case_t g_case;
static pbt_check_t g_check;
static pb_planner_t g_p;

static const pb_real_t zero_q[PB_JOINTS];

static pb_waypoint_t wp_of(const pb_real_t *q, pb_real_t speed)
{
    pb_waypoint_t wp;
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = q[j];
    }
    wp.speed_deg_s = speed;
    wp.tag = 0u;
    return wp;
}

/* g_p at rest at 0 with the default configuration. */
static void init_default(void)
{
    pb_config_t cfg;
    pb_config_default(&cfg);
    assert_int_equal(pb_init(&g_p, &cfg, zero_q), PB_OK);
}

/* Pushes a waypoint with joint 1 at q1_deg, the others at 0; returns it. */
static pb_waypoint_t push_j1(pb_real_t q1_deg, pb_real_t speed_deg_s)
{
    pb_real_t q[PB_JOINTS] = {0};
    q[0] = q1_deg;
    pb_waypoint_t wp = wp_of(q, speed_deg_s);
    assert_int_equal(pb_push(&g_p, &wp), PB_OK);
    return wp;
}

static void test_config_refusals(void **state)
{
    (void)state;
    pb_config_t cfg;
    pb_config_default(&cfg);
    assert_int_equal(pb_config_check(&cfg), PB_OK);
    assert_int_equal(pb_init(NULL, &cfg, zero_q), PB_ERR_ARG);
    assert_int_equal(pb_init(&g_p, NULL, zero_q), PB_ERR_ARG);
    assert_int_equal(pb_init(&g_p, &cfg, NULL), PB_ERR_ARG);
    const pb_real_t bad_reals[] = {PB_R(0.0), PB_R(-1.0), (pb_real_t)NAN, (pb_real_t)INFINITY};
    for (size_t i = 0; i < sizeof bad_reals / sizeof bad_reals[0]; i++) {
        pb_config_default(&cfg);
        cfg.vmax_deg_s[PB_JOINTS - 1] = bad_reals[i];
        assert_int_equal(pb_init(&g_p, &cfg, zero_q), PB_ERR_CONFIG);
        pb_config_default(&cfg);
        cfg.amax_deg_s2[0] = bad_reals[i];
        assert_int_equal(pb_init(&g_p, &cfg, zero_q), PB_ERR_CONFIG);
    }
    pb_config_default(&cfg);
    cfg.jmax_deg_s3[0] = PB_R(-1.0);
    assert_int_equal(pb_config_check(&cfg), PB_ERR_CONFIG);
    cfg.jmax_deg_s3[0] = (pb_real_t)NAN;
    assert_int_equal(pb_config_check(&cfg), PB_ERR_CONFIG);
    const pb_real_t bad_ratio[] = {PB_R(-0.1), PB_R(1.0), PB_R(0.995), (pb_real_t)NAN};
    for (size_t i = 0; i < sizeof bad_ratio / sizeof bad_ratio[0]; i++) {
        pb_config_default(&cfg);
        cfg.ratio = bad_ratio[i];
        assert_int_equal(pb_config_check(&cfg), PB_ERR_CONFIG);
    }
    pb_config_default(&cfg);
    cfg.rate_hz = 49u;
    assert_int_equal(pb_config_check(&cfg), PB_ERR_CONFIG);
    cfg.rate_hz = 20001u;
    assert_int_equal(pb_config_check(&cfg), PB_ERR_CONFIG);
    pb_config_default(&cfg);
    cfg.min_ramp_ticks = 1001u;
    assert_int_equal(pb_config_check(&cfg), PB_ERR_CONFIG);
    /* a start outside the accepted range */
    pb_config_default(&cfg);
    pb_real_t q0[PB_JOINTS] = {0};
    q0[0] = (pb_real_t)NAN;
    assert_int_equal(pb_init(&g_p, &cfg, q0), PB_ERR_ARG);
    q0[0] = PB_R(2e5);
    assert_int_equal(pb_init(&g_p, &cfg, q0), PB_ERR_ARG);
}

static void test_push_refusals_change_nothing(void **state)
{
    (void)state;
    static pb_planner_t before;
    init_default();
    pb_waypoint_t wp = push_j1(PB_R(5.0), PB_R(0.0));
    memcpy(&before, &g_p, sizeof g_p);
    assert_int_equal(pb_push(NULL, &wp), PB_ERR_ARG);
    assert_int_equal(pb_push(&g_p, NULL), PB_ERR_ARG);
    pb_waypoint_t bad = wp;
    bad.q_deg[PB_JOINTS - 1] = (pb_real_t)NAN;
    assert_int_equal(pb_push(&g_p, &bad), PB_ERR_ARG);
    bad = wp;
    bad.q_deg[0] = (pb_real_t)-INFINITY;
    assert_int_equal(pb_push(&g_p, &bad), PB_ERR_ARG);
    bad = wp;
    bad.q_deg[0] = PB_R(1.5e5);
    assert_int_equal(pb_push(&g_p, &bad), PB_ERR_ARG);
    bad = wp;
    bad.speed_deg_s = PB_R(-1.0);
    assert_int_equal(pb_push(&g_p, &bad), PB_ERR_ARG);
    bad.speed_deg_s = (pb_real_t)NAN;
    assert_int_equal(pb_push(&g_p, &bad), PB_ERR_ARG);
    assert_memory_equal(&before, &g_p, sizeof g_p);
    /* fill the ring: the next push is refused, nothing changes */
    for (uint32_t i = 1; i < (uint32_t)PB_RING_CAP; i++) {
        wp = push_j1((pb_real_t)(5.0 * (i % 2u)), PB_R(0.0));
    }
    assert_int_equal(pb_free_slots(&g_p), 0u);
    memcpy(&before, &g_p, sizeof g_p);
    assert_int_equal(pb_push(&g_p, &wp), PB_ERR_FULL);
    assert_memory_equal(&before, &g_p, sizeof g_p);
    /* after the end of the stream */
    assert_int_equal(pb_end_stream(&g_p), PB_OK);
    pb_setpoint_t sp;
    assert_int_equal(pb_step(&g_p, &sp), PB_RUNNING);
    assert_int_equal(pb_push(&g_p, &wp), PB_ERR_STATE);
    assert_int_equal(pb_tick(NULL, &sp), PB_ERR_ARG);
    assert_int_equal(pb_step(&g_p, NULL), PB_ERR_ARG);
}

/* A segment longer than 2^31 ticks (0.001 deg/s over 170 deg at 20 kHz):
 * planned at END_STREAM, refused there with PB_ERR_RANGE, and the refusal
 * changes nothing: the stream stays open, the next push is refused for the
 * same segment, the ring is as it was. */
static void test_end_stream_refusal_changes_nothing(void **state)
{
    (void)state;
    static pb_planner_t before;
    pb_config_t cfg;
    pb_config_default(&cfg);
    for (int j = 0; j < PB_JOINTS; j++) {
        cfg.vmax_deg_s[j] = PB_R(0.001);
        cfg.amax_deg_s2[j] = PB_R(0.001);
    }
    cfg.rate_hz = 20000u;
    cfg.ratio = PB_R(0.0);
    assert_int_equal(pb_init(&g_p, &cfg, zero_q), PB_OK);
    pb_real_t q[PB_JOINTS] = {0};
    q[0] = PB_R(170.0);
    pb_waypoint_t wp = wp_of(q, PB_R(0.0));
    assert_int_equal(pb_push(&g_p, &wp), PB_OK);
    memcpy(&before, &g_p, sizeof g_p);
    assert_int_equal(pb_end_stream(&g_p), PB_ERR_RANGE);
    assert_memory_equal(&before, &g_p, sizeof g_p);
    q[0] = PB_R(0.0);
    wp = wp_of(q, PB_R(0.0));
    assert_int_equal(pb_push(&g_p, &wp), PB_ERR_RANGE);
    /* (The refused waypoint's bytes stay in the unused slot: compare what
     * the state means, not its memory.) Still open, still one waypoint. */
    assert_int_equal(pb_free_slots(&g_p), pb_free_slots(&before));
    assert_int_equal(pb_end_stream(&g_p), PB_ERR_RANGE);
    /* A tick must plan it too (R5, starved): it fails the same way, and the
     * app faults (PLANNER_ERROR) while the joints are still at rest. */
    pb_setpoint_t sp;
    assert_int_equal(pb_step(&g_p, &sp), PB_ERR_RANGE);
}

static void test_shared_vectors(void **state)
{
    (void)state;
    char name[128];
    long expect;
    int n = 0;
    for (int i = 0;; i++) {
        const int r = pbt_vector_case(i, &g_case, name, sizeof name, &expect);
        if (r == 0) {
            break;
        }
        assert_int_equal(r, 1);
        pbt_check_init(&g_check, &g_case);
        int rc;
        const long ticks = pbt_run(&g_case, &g_check, &rc);
        if (rc != PB_OK || g_check.violations != 0) {
            fail_msg("vector %s: rc %d: %s", name, rc, g_check.first);
        }
        if (ticks != expect) {
            fail_msg("vector %s: %ld ticks, expected %ld", name, ticks, expect);
        }
        n++;
    }
    assert_true(n >= 10);
}

static void test_paper_benchmark(void **state)
{
    (void)state;
    assert_int_equal(pbt_load_waypoints("tests/vectors/paper_formula2.csv", &g_case), 0);
    pb_config_default(&g_case.cfg);
    assert_int_equal(g_case.n_wp, 9);
    pbt_check_init(&g_check, &g_case);
    int rc;
    const long ticks = pbt_run(&g_case, &g_check, &rc);
    assert_int_equal(rc, PB_OK);
    if (g_check.violations != 0) {
        fail_msg("paper case: %s", g_check.first);
    }
    /* Target 7.612 s; no planner with this profile can beat 7.604 s. */
    assert_true(ticks <= 7612);
    assert_true(ticks >= 7604);
    assert_int_equal(g_check.next_wp, 9);
    printf("paper benchmark: %ld ticks = %.3f s\n", ticks, (double)ticks / 1000.0);
}

static void test_fig5(void **state)
{
    (void)state;
    /* 0 -> 5 -> 10 deg, 10 deg/s then 5 deg/s: pass 5 deg at 10 deg/s,
     * slow to 5 deg/s, rest at 10 deg. */
    init_default();
    (void)push_j1(PB_R(5.0), PB_R(10.0));
    (void)push_j1(PB_R(10.0), PB_R(5.0));
    assert_int_equal(pb_end_stream(&g_p), PB_OK);
    pb_setpoint_t sp;
    int status, reached = 0;
    long cruise5 = 0;
    double v_at_5 = -1.0;
    do {
        const uint32_t before = pb_free_slots(&g_p);
        status = pb_step(&g_p, &sp);
        assert_true(status >= 0);
        if (pb_free_slots(&g_p) > before && ++reached == 1) {
            PBT_NEAR(sp.q_deg[0], 5.0, 0.0);
            v_at_5 = (double)sp.v_deg_s[0];
        }
        if (reached == 1 && fabs((double)sp.v_deg_s[0] - 5.0) < 1e-6) {
            cruise5++;
        }
    } while (status != PB_FINISHED);
    PBT_NEAR(v_at_5, 10.0, 1e-5);
    assert_true(cruise5 >= 400); /* 0.444 s at 5 deg/s */
    PBT_NEAR(sp.q_deg[0], 10.0, 0.0);
    PBT_NEAR(sp.v_deg_s[0], 0.0, 0.0);
    assert_int_equal(sp.tick, 1778u);
}

/// A long stream through the fixed ring: 3000 waypoints, pushed whenever a
/// slot is free; every one reached in order on its tick, nothing lost.
static void test_long_stream(void **state)
{
    (void)state;
    uint64_t rng = 42u;
    pb_config_default(&g_case.cfg);
    g_case.n_wp = 3000;
    for (int j = 0; j < PB_JOINTS; j++) {
        g_case.wp[0][j] = PB_R(0.0);
    }
    g_case.speed[0] = PB_R(0.0);
    for (int i = 1; i < g_case.n_wp; i++) {
        for (int j = 0; j < PB_JOINTS; j++) {
            g_case.wp[i][j] = g_case.wp[i - 1][j] + (pb_real_t)pbt_uniform(&rng, -5.0, 6.0);
        }
        g_case.speed[i] = PB_R(0.0);
    }
    g_case.cfg.rate_hz = 250u;
    pbt_check_init(&g_check, &g_case);
    int rc;
    const long ticks = pbt_run(&g_case, &g_check, &rc);
    assert_int_equal(rc, PB_OK);
    if (g_check.violations != 0) {
        fail_msg("long stream: %s", g_check.first);
    }
    assert_int_equal(g_check.next_wp, g_case.n_wp);
    assert_true(ticks > 0);
}

/// Starved: the next waypoint is not known and the stream has not ended.
static void test_starved_rest_and_resume(void **state)
{
    (void)state;
    init_default();
    pb_setpoint_t sp;
    /* nothing pushed yet: at rest, starved */
    assert_int_equal(pb_step(&g_p, &sp), PB_STARVED);
    PBT_NEAR(sp.q_deg[0], 0.0, 0.0);
    (void)push_j1(PB_R(5.0), PB_R(0.0));
    (void)push_j1(PB_R(10.0), PB_R(0.0));
    /* joint 1 passes 5 deg moving (10 is known), then must stop at 10 */
    int status;
    double qmax = 0.0, v5 = -1.0;
    int reached = 0;
    for (int i = 0; i < 5000; i++) {
        const uint32_t before = pb_free_slots(&g_p);
        status = pb_step(&g_p, &sp);
        assert_true(status == PB_RUNNING || status == PB_STARVED);
        if (pb_free_slots(&g_p) > before && ++reached == 1) {
            v5 = (double)sp.v_deg_s[0];
        }
        if ((double)sp.q_deg[0] > qmax) {
            qmax = (double)sp.q_deg[0];
        }
        assert_true(fabs((double)sp.a_deg_s2[0]) <= 20.0 * (1.0 + 1e-6));
    }
    assert_true(v5 > 5.0);          /* passed the first waypoint moving */
    assert_int_equal(status, PB_STARVED);
    PBT_NEAR(sp.q_deg[0], 10.0, 0.0); /* exactly on the last waypoint ... */
    PBT_NEAR(sp.v_deg_s[0], 0.0, 0.0);
    assert_true(qmax <= 10.0);        /* ... never past it */
    /* more arrives: it resumes from rest and finishes */
    (void)push_j1(PB_R(20.0), PB_R(0.0));
    assert_int_equal(pb_end_stream(&g_p), PB_OK);
    pb_setpoint_t prev = sp;
    long n = 0;
    do {
        status = pb_step(&g_p, &sp);
        assert_true(status >= 0);
        assert_true((double)sp.q_deg[0] >= (double)prev.q_deg[0]);
        assert_true(fabs((double)(sp.a_deg_s2[0] - prev.a_deg_s2[0])) <= 10.0 + 1e-6);
        prev = sp;
        n++;
    } while (status != PB_FINISHED);
    PBT_NEAR(sp.q_deg[0], 20.0, 0.0);
    assert_int_equal(n, 1556); /* 10 deg from rest to rest */
}

/// Starved in the middle of a move: the segment to the only known waypoint
/// is planned to rest; a waypoint arriving during it starts from rest there.
static void test_starved_then_more_while_moving(void **state)
{
    (void)state;
    pb_config_default(&g_case.cfg);
    g_case.n_wp = 3;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < PB_JOINTS; j++) {
            g_case.wp[i][j] = (pb_real_t)(5.0 * i);
        }
        g_case.speed[i] = PB_R(0.0);
    }
    pbt_check_init(&g_check, &g_case);
    assert_int_equal(pb_init(&g_p, &g_case.cfg, g_case.wp[0]), PB_OK);
    pb_waypoint_t wp = wp_of(g_case.wp[1], PB_R(0.0));
    wp.tag = 1u; /* the checker expects each waypoint's index back */
    assert_int_equal(pb_push(&g_p, &wp), PB_OK);
    int status;
    long ticks = 0;
    double v_at_1 = -1.0;
    do {
        if (ticks == 100) { /* mid-way through the first segment */
            wp = wp_of(g_case.wp[2], PB_R(0.0));
            wp.tag = 2u;
            assert_int_equal(pb_push(&g_p, &wp), PB_OK);
            assert_int_equal(pb_end_stream(&g_p), PB_OK);
        }
        const uint32_t before = pb_free_slots(&g_p);
        pb_setpoint_t sp;
        status = pb_step(&g_p, &sp);
        assert_true(status >= 0);
        const int reached = pb_free_slots(&g_p) > before;
        if (reached && v_at_1 < 0.0) {
            v_at_1 = (double)sp.v_deg_s[0];
        }
        pbt_check_tick(&g_check, &sp, reached, status);
        ticks++;
    } while (status != PB_FINISHED);
    pbt_check_end(&g_check);
    if (g_check.violations != 0) {
        fail_msg("%s", g_check.first);
    }
    PBT_NEAR(v_at_1, 0.0, 0.0); /* it had already planned to stop there */
    assert_int_equal(ticks, 2 * 1055);
}

/// The RAM budget of issue 10: one planner of the float build with 4 joints
/// and the default 32 slots fits in 4,096 bytes (issue 13: slots hold only
/// the waypoint, as only the next segment is planned; the handoff holds the
/// running segment's pieces and both variants of the next). Other builds
/// print their sizes.
static void test_planner_ram(void **state)
{
    (void)state;
    printf("planner RAM: %zu bytes (%d joints, %d slots of %zu bytes, %s; handoff %zu, "
           "brakes %zu)\n",
           sizeof(pb_planner_t), (int)PB_JOINTS, (int)PB_RING_CAP, sizeof(pb_slot_t),
           sizeof(pb_real_t) == sizeof(float) ? "float" : "double", sizeof(pb_handoff_t),
           sizeof(pb_brake_t[PB_JOINTS]));
#if defined(PB_REAL_FLOAT) && PB_JOINTS == 4 && PB_RING_CAP == 32
    assert_true(sizeof(pb_slot_t) <= 100u);
    assert_true(sizeof(pb_planner_t) <= 4096u);
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_refusals),
        cmocka_unit_test(test_push_refusals_change_nothing),
        cmocka_unit_test(test_end_stream_refusal_changes_nothing),
        cmocka_unit_test(test_shared_vectors),
        cmocka_unit_test(test_paper_benchmark),
        cmocka_unit_test(test_fig5),
        cmocka_unit_test(test_long_stream),
        cmocka_unit_test(test_starved_rest_and_resume),
        cmocka_unit_test(test_starved_then_more_while_moving),
        cmocka_unit_test(test_planner_ram),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
