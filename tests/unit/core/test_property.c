/// Seeded random property test (Ruckig-style): random waypoint sequences
/// (2 to 50 waypoints, steps of 0 to 60 deg with holds, tiny steps and
/// reversals, random per-joint vmax/amax/jmax, ratio, servo rate and ramp
/// floor), every invariant of docs/algorithm.md section 5 checked on every
/// tick by the independent checker in pb_testutil.c.
///
/// PB_PROPERTY_CASES sets the number of cases (default 10000; `make soak`
/// runs 10^6); PB_PROPERTY_SEED the seed (default 1).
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

static void print_case(const pbt_case_t *c)
{
    fprintf(stderr, "case: rate %u ratio %.17g min_ramp %u\n", c->cfg.rate_hz, (double)c->cfg.ratio,
            c->cfg.min_ramp_ticks);
    for (int j = 0; j < PB_JOINTS; j++) {
        fprintf(stderr, "  joint %d: vmax %.17g amax %.17g jmax %.17g\n", j + 1,
                (double)c->cfg.vmax_deg_s[j], (double)c->cfg.amax_deg_s2[j],
                (double)c->cfg.jmax_deg_s3[j]);
    }
    for (int i = 0; i < c->n_wp; i++) {
        fprintf(stderr, "  wp %d:", i);
        for (int j = 0; j < PB_JOINTS; j++) {
            fprintf(stderr, " %.17g", (double)c->wp[i][j]);
        }
        fprintf(stderr, " speed %.17g\n", (double)c->speed[i]);
    }
}

static void test_random_sequences(void **state)
{
    (void)state;
    const long cases = pbt_env_long("PB_PROPERTY_CASES", 10000);
    uint64_t rng = (uint64_t)pbt_env_long("PB_PROPERTY_SEED", 1) * 0x9E3779B97F4A7C15ULL + 1u;
    long total_ticks = 0, total_wp = 0, total_inside = 0;
    double worst_da = 0.0;
    for (long i = 0; i < cases; i++) {
        pbt_random_case(&rng, &g_case, 50);
        pbt_check_init(&g_check, &g_case);
        int rc;
        const long ticks = pbt_run(&g_case, &g_check, &rc);
        if (ticks < 0 || g_check.violations != 0) {
            fprintf(stderr, "property case %ld failed: %s\n", i,
                    ticks < 0 ? "planner error" : g_check.first);
            if (ticks < 0) {
                fprintf(stderr, "error code %d\n", rc);
            }
            print_case(&g_case);
            fail_msg("case %ld: %s", i, ticks < 0 ? "planner error" : g_check.first);
        }
        total_ticks += ticks;
        total_wp += g_case.n_wp;
        total_inside += g_check.passed_inside;
        if (g_check.max_da > worst_da) {
            worst_da = g_check.max_da;
        }
    }
    printf("property: %ld cases, %ld waypoints (%ld passed inside legs), %ld ticks checked, "
           "largest |da| per tick %.3f amax\n",
           cases, total_wp, total_inside, total_ticks, worst_da);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_sequences),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
