/// Bounded work per call (issue 5, "worst case per tick"; issue 13, the two
/// contexts): over seeded random streams that starve the planner at random
/// (the host pushes late, in bursts, or not at all for a while), pb_tick()
/// plans nothing, ever (planner.h T1: a starved tick only selects the
/// to-rest variant the planning side prepared, R5), and pb_service(),
/// pb_push(), pb_end_stream() and pb_stop() plan at most one segment each,
/// in at most its two variants (T2). Each variant is one bounded search
/// (R4), so this bounds the work of every call. The counts come from the
/// planner's statistics (pb_planner_t plans_total): a plan made anywhere
/// shows there. Streams without pb_stop() are also checked tick by tick by
/// the independent checker (pb_testutil).
/// A running segment's joints also move through their pieces (piece.h)
/// forward only, at most PB_RUN_PIECES of them: each is prepared once.
///
/// PB_BOUNDED_CASES sets the number of cases (default 1000), PB_BOUNDED_SEED
/// the seed (default 7).
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "pb_testutil.h"

static pbt_case_t g_case;
static pbt_check_t g_check;
static pb_planner_t g_p;

typedef struct {
    uint32_t service, push, end, stop; /* most plans seen in one call */
    long ticks, starved_starts, pushes, stops;
} bounds_t;

/* After a call that began with plans_total == before: it planned at most
 * bound variants (planner.h: one segment, in at most its two variants, T2);
 * *most keeps the most any such call planned. */
static void note_plans(uint32_t before, uint32_t bound, uint32_t *most)
{
    const uint32_t n = g_p.plans_total - before;
    assert_true(n <= bound);
    if (n > *most) {
        *most = n;
    }
}

static void push_one(const pbt_case_t *c, int *pushed, bounds_t *b)
{
    pb_waypoint_t wp;
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = c->wp[*pushed][j];
    }
    wp.speed_deg_s = c->speed[*pushed];
    wp.tag = (uint32_t)*pushed;
    const uint32_t n0 = g_p.plans_total;
    assert_int_equal(pb_push(&g_p, &wp), PB_OK);
    note_plans(n0, 2u, &b->push);
    b->pushes++;
    (*pushed)++;
    if (*pushed == c->n_wp) {
        const uint32_t e0 = g_p.plans_total;
        assert_int_equal(pb_end_stream(&g_p), PB_OK);
        note_plans(e0, 2u, &b->end);
    }
}

/* One case with a random push schedule; with_stop: a pb_stop() at a random
 * tick (then the checker is off: the waypoint list is cut there). */
static void run_case(const pbt_case_t *c, uint64_t *rng, int with_stop, bounds_t *b)
{
    assert_int_equal(pb_init(&g_p, &c->cfg, c->wp[0]), PB_OK);
    assert_int_equal(g_p.plans_total, 0u);
    if (!with_stop) {
        pbt_check_init(&g_check, c);
    }
    int pushed = 1, stopped = 0;
    long stall = 0, ticks = 0;
    uint32_t last_piece[PB_JOINTS] = {0u};
    const long stop_at = with_stop ? (long)(pbt_rand(rng) % 2000u) : -1;
    if (c->n_wp == 1) {
        assert_int_equal(pb_end_stream(&g_p), PB_OK);
    }
    for (;;) {
        /* The host: stalls for a while (the planner starves), then pushes
         * one waypoint or as many as fit. */
        if (stall > 0) {
            stall--;
        } else if (!stopped && pushed < c->n_wp) {
            const uint64_t r = pbt_rand(rng) % 8u;
            if (r < 3u) {
                stall = (long)(pbt_rand(rng) % 400u); /* late */
            } else if (r < 6u) {
                if (pb_free_slots(&g_p) > 0u) {
                    push_one(c, &pushed, b);
                }
            } else {
                while (pushed < c->n_wp && pb_free_slots(&g_p) > 0u) {
                    push_one(c, &pushed, b);
                }
            }
        }
        if (ticks == stop_at && !stopped) {
            const uint32_t s0 = g_p.plans_total;
            assert_int_equal(pb_stop(&g_p), PB_OK);
            note_plans(s0, 1u, &b->stop);
            b->stops++;
            stopped = 1;
        }
        const uint32_t before = pb_free_slots(&g_p);
        const uint32_t v0 = g_p.plans_total;
        assert_int_equal(pb_service(&g_p), PB_OK);
        const uint32_t v = g_p.plans_total - v0;
        if (v > 2u) {
            fail_msg("tick %ld: pb_service planned %u variants (bound 2)", ticks, (unsigned)v);
        }
        if (v > b->service) {
            b->service = v;
        }
        const uint32_t t0 = g_p.plans_total, started0 = g_p.ho.started;
        pb_setpoint_t sp;
        const int st = pb_tick(&g_p, &sp);
        assert_true(st >= 0);
        ticks++;
        if (g_p.plans_total != t0) {
            fail_msg("tick %ld: pb_tick planned %u segment(s) (bound 0)", ticks,
                     (unsigned)(g_p.plans_total - t0));
        }
        /* A start with the to-rest variant while the stream is open and no
         * stop was asked for: the planner starved (R5), and the tick only
         * selected it. */
        if (g_p.ho.started != started0 && !g_p.ended &&
            g_p.ho.run_buf == g_p.ho.var_buf[PB_HO_REST] &&
            !pb_ho_has(&g_p.ho, PB_HO_NORMAL, started0)) {
            b->starved_starts++;
        }
        /* The per-tick work of a running segment (piece.h): each joint moves
         * through at most PB_RUN_PIECES pieces, forward only, so a segment
         * prepares each piece once and a tick without a piece start only
         * evaluates. */
        if (g_p.active) {
            for (int j = 0; j < PB_JOINTS; j++) {
                const uint32_t piece = g_p.ho.buf[g_p.ho.run_buf].run[j].piece;
                assert_true(piece < (uint32_t)PB_RUN_PIECES);
                if (g_p.seg_tick > 1u && piece < last_piece[j]) {
                    fail_msg("tick %ld joint %d: piece %u after %u in one segment", ticks, j,
                             (unsigned)piece, (unsigned)last_piece[j]);
                }
                last_piece[j] = piece;
            }
        }
        if (!with_stop) {
            pbt_check_tick(&g_check, &sp, pb_free_slots(&g_p) > before, st);
        }
        if (st == PB_FINISHED) {
            break;
        }
        assert_true(ticks < 50000000L);
    }
    b->ticks += ticks;
    if (!with_stop) {
        pbt_check_end(&g_check);
        if (g_check.violations != 0) {
            fail_msg("starving stream: %s", g_check.first);
        }
    }
}

static void test_bounded_plans_per_call(void **state)
{
    (void)state;
    const long cases = pbt_env_long("PB_BOUNDED_CASES", 1000);
    uint64_t rng = (uint64_t)pbt_env_long("PB_BOUNDED_SEED", 7) * 0x9E3779B97F4A7C15ULL + 1u;
    bounds_t b = {0u, 0u, 0u, 0u, 0, 0, 0, 0};
    for (long i = 0; i < cases; i++) {
        pbt_random_case(&rng, &g_case, 30);
        run_case(&g_case, &rng, (int)(pbt_rand(&rng) % 4u == 0u), &b);
    }
    /* The random schedule must really starve the planner, or the tick bound
     * was never put to the test. */
    assert_true(b.starved_starts > cases / 4);
    printf("bounded work: %ld cases, %ld ticks, %ld pushes, %ld stops; pb_tick plans nothing "
           "(%ld starved starts); most variants planned in one call: pb_service %u, pb_push %u, "
           "pb_end_stream %u, pb_stop %u\n",
           cases, b.ticks, b.pushes, b.stops, b.starved_starts, (unsigned)b.service,
           (unsigned)b.push, (unsigned)b.end, (unsigned)b.stop);
}

/* The tick never plans (planner.h T1, T4): a stream whose waypoints are
 * passed at speed, ticked with pb_tick alone, gets PB_ERR_LATE at every
 * segment boundary (the next segment is not prepared), and that refusal
 * changes nothing: after one pb_service the same tick goes on, and every
 * setpoint is the one of a run with pb_step (pb_service before each tick),
 * bit for bit. Without the split (a tick that plans), no tick is refused. */
#define LATE_WP 6
#define LATE_MAX_TICKS 20000

static pb_setpoint_t g_ref[LATE_MAX_TICKS];

static void push_line(void)
{
    pb_config_t cfg;
    pb_config_default(&cfg);
    const pb_real_t q0[PB_JOINTS] = {0};
    assert_int_equal(pb_init(&g_p, &cfg, q0), PB_OK);
    for (int k = 1; k <= LATE_WP; k++) {
        pb_waypoint_t wp = {{0}, PB_R(0.0), (uint32_t)k};
        wp.q_deg[0] = (pb_real_t)(2 * k); /* one direction: every via passed at speed */
        assert_int_equal(pb_push(&g_p, &wp), PB_OK);
    }
    assert_int_equal(pb_end_stream(&g_p), PB_OK);
}

static void test_tick_without_planning_is_late_not_wrong(void **state)
{
    (void)state;
    push_line();
    long n_ref = 0;
    int rc = PB_RUNNING;
    while (rc != PB_FINISHED) {
        assert_true(n_ref < LATE_MAX_TICKS);
        rc = pb_step(&g_p, &g_ref[n_ref++]);
        assert_true(rc >= 0);
    }
    push_line();
    long n = 0, late = 0;
    rc = PB_RUNNING;
    while (rc != PB_FINISHED) {
        pb_setpoint_t sp;
        const uint32_t tick0 = g_p.tick, plans0 = g_p.plans_total;
        rc = pb_tick(&g_p, &sp);
        assert_int_equal(g_p.plans_total, plans0); /* T1 */
        if (rc == PB_ERR_LATE) {
            assert_int_equal(g_p.tick, tick0); /* nothing changed */
            late++;
            assert_int_equal(pb_service(&g_p), PB_OK);
            continue;
        }
        assert_true(rc >= 0 && n < n_ref);
        assert_int_equal(sp.tick, g_ref[n].tick);
        assert_memory_equal(sp.q_deg, g_ref[n].q_deg, sizeof sp.q_deg);
        assert_memory_equal(sp.v_deg_s, g_ref[n].v_deg_s, sizeof sp.v_deg_s);
        assert_memory_equal(sp.a_deg_s2, g_ref[n].a_deg_s2, sizeof sp.a_deg_s2);
        n++;
    }
    assert_int_equal(n, n_ref);
    assert_int_equal(late, LATE_WP - 1); /* every boundary but the last is at speed */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bounded_plans_per_call),
        cmocka_unit_test(test_tick_without_planning_is_late_not_wrong),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
