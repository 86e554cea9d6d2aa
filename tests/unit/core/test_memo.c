/// The planner's memo (sync.h pb_sync_memo_t) changes no result: two
/// planners are run in lockstep over the seeded random cases of the
/// property suite, one as it is, the other with its memo emptied before
/// every planning call (so it solves every via stage and Tmin again), and
/// every setpoint and status must agree to the bit. A memo key that left
/// out an input the stages depend on (a move, a target, a speed) would
/// hand one plan another's stages and fail here.
///
/// PB_MEMO_CASES sets the number of cases (default 400), PB_MEMO_SEED the
/// seed (default 7).
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "pb_testutil.h"

static pbt_case_t g_case;
static pb_planner_t g_kept, g_fresh;

/// One stream on both planners: pushes as the ring frees up (the same on
/// both; with `every` > 0 one push per `every` ticks at most, a host that
/// starves the planner, so the variants that see one waypoint or none are
/// planned too), a stop after `stop_tick` ticks if > 0. Fails at the first
/// tick whose setpoint or status differs; returns the ticks run.
static long lockstep(const pbt_case_t *c, long stop_tick, long every, long case_no)
{
    assert_int_equal(pb_init(&g_kept, &c->cfg, c->wp[0]), PB_OK);
    assert_int_equal(pb_init(&g_fresh, &c->cfg, c->wp[0]), PB_OK);
    int pushed = 1;
    long ticks = 0;
    while (ticks < 2000000L) {
        int may = every <= 0 || ticks % every == 0;
        while (may && pushed < c->n_wp && pb_free_slots(&g_kept) > 0u) {
            may = every <= 0; /* the first push of this tick only */
            pb_waypoint_t wp;
            for (int j = 0; j < PB_JOINTS; j++) {
                wp.q_deg[j] = c->wp[pushed][j];
            }
            wp.speed_deg_s = c->speed[pushed];
            wp.tag = (uint32_t)pushed;
            pb_sync_memo_init(&g_fresh.memo);
            const int rk = pb_push(&g_kept, &wp), rf = pb_push(&g_fresh, &wp);
            if (rk != rf) {
                fail_msg("case %ld: pb_push %d gave %d, %d without the memo", case_no, pushed,
                         rk, rf);
            }
            if (rk != PB_OK) {
                return ticks;
            }
            pushed++;
            if (pushed == c->n_wp) {
                pb_sync_memo_init(&g_fresh.memo);
                assert_int_equal(pb_end_stream(&g_kept), pb_end_stream(&g_fresh));
            }
        }
        if (c->n_wp == 1 && ticks == 0) {
            (void)pb_end_stream(&g_kept);
            (void)pb_end_stream(&g_fresh);
        }
        if (stop_tick > 0 && ticks == stop_tick) {
            pb_sync_memo_init(&g_fresh.memo);
            assert_int_equal(pb_stop(&g_kept), pb_stop(&g_fresh));
        }
        pb_setpoint_t a, b;
        memset(&a, 0, sizeof a);
        memset(&b, 0, sizeof b);
        pb_sync_memo_init(&g_fresh.memo);
        const int sk = pb_step(&g_kept, &a), sf = pb_step(&g_fresh, &b);
        ticks++;
        if (sk != sf || memcmp(a.q_deg, b.q_deg, sizeof a.q_deg) != 0 ||
            memcmp(a.v_deg_s, b.v_deg_s, sizeof a.v_deg_s) != 0 ||
            memcmp(a.a_deg_s2, b.a_deg_s2, sizeof a.a_deg_s2) != 0 || a.reached != b.reached) {
            fail_msg("case %ld: tick %ld differs without the memo (status %d vs %d, q1 %.17g vs "
                     "%.17g)",
                     case_no, ticks, sk, sf, (double)a.q_deg[0], (double)b.q_deg[0]);
        }
        if (sk < 0 || sk == PB_FINISHED) {
            break;
        }
    }
    return ticks;
}

static void test_memo_changes_nothing(void **state)
{
    (void)state;
    const long cases = pbt_env_long("PB_MEMO_CASES", 400);
    uint64_t rng = (uint64_t)pbt_env_long("PB_MEMO_SEED", 7) * 0x9E3779B97F4A7C15ULL + 1u;
    long total = 0;
    for (long i = 0; i < cases; i++) {
        long stop_tick = 0;
        const long every = (i % 4 == 1) ? 1 + (long)(pbt_rand(&rng) % 1500u) : 0;
        if (i % 4 == 3) {
            stop_tick = pbt_random_stop_case(&rng, &g_case, 30);
        } else {
            pbt_random_case(&rng, &g_case, 30);
        }
        total += lockstep(&g_case, stop_tick, every, i);
    }
    assert_true(total > 0);
    printf("memo: %ld cases, %ld ticks bit-identical without the memo\n", cases, total);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_memo_changes_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
