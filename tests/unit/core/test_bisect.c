/// The bisections and root searches of bisect.h, against the plain
/// bisection the specification defines (docs/algorithm.md 2): a fixed
/// number of halvings, mid = (lo + hi) / 2, written out here step by step.
///  - pb_bisect_keep_lo / keep_hi stop once mid is an end of the bracket
///    (every later step would evaluate that same point): their results
///    must be the plain bisection's, bit for bit, also on brackets of a few
///    ulps and with the boundary at or beyond an end;
///  - pb_root_free on a function that jumps over 0 (as the slowest distance
///    does where a dip appears, segment.h pb_seg_excess_jumps) must give the
///    boundary a full bisection converges to, whether the jump is named
///    (before false position or after some steps) or not, and on a smooth
///    function the root to its tolerance, also where the function is flat
///    to rounding from lo up to close to a root orders of magnitude below
///    hi (the excess near end speed 0, where false position stalls), within
///    the work bisect.h states.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <cmocka.h>

#include "parablend/bisect.h"
#include "pb_testutil.h"

typedef struct {
    pb_real_t at;   /* pred(x): x <= at (keep_lo), x >= at (keep_hi) */
    pb_real_t jump; /* value functions: the size of the jump at `at` (0: none) */
    long calls;
} step_t;

static int below(const void *ctx, pb_real_t x)
{
    step_t *s = (step_t *)(uintptr_t)ctx;
    s->calls++;
    return x <= s->at;
}

static int above(const void *ctx, pb_real_t x)
{
    step_t *s = (step_t *)(uintptr_t)ctx;
    s->calls++;
    return x >= s->at;
}

/// The plain bisection, every step taken.
static pb_real_t plain(int (*pred)(const void *, pb_real_t), const void *ctx, pb_real_t lo,
                       pb_real_t hi, int steps, int keep_lo)
{
    for (int i = 0; i < steps; i++) {
        const pb_real_t mid = PB_R(0.5) * (lo + hi);
        if ((pred(ctx, mid) != 0) == (keep_lo != 0)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return keep_lo ? lo : hi;
}

static pb_real_t rnd(uint64_t *st, double a, double b)
{
    return (pb_real_t)(a + (b - a) * (double)(pbt_rand(st) >> 11) / 9007199254740992.0);
}

static void test_keep_lo_hi_are_the_plain_bisection(void **state)
{
    (void)state;
    uint64_t st = 12345u;
    long saved = 0, total = 0;
    for (int k = 0; k < 20000; k++) {
        pb_real_t lo = rnd(&st, -100.0, 100.0);
        pb_real_t hi = lo + ((k % 4 == 0) ? lo * PB_R(1e-14) + PB_R(1e-30) : rnd(&st, 0.0, 200.0));
        if (!(hi > lo)) {
            hi = lo + PB_R(1.0);
        }
        const int steps = (k % 3 == 0) ? PB_BISECT_STEPS : PB_BISECT_STEPS * 2 / 3;
        /* the boundary inside, at an end, or outside the bracket */
        const int where = k % 5;
        step_t s = {where == 0 ? lo : where == 1 ? hi : where == 2 ? lo - PB_R(1.0)
                                                                   : rnd(&st, (double)lo, (double)hi),
                    PB_R(0.0), 0};
        const pb_real_t want_lo = plain(below, &s, lo, hi, steps, 1);
        const long plain_calls = s.calls;
        s.calls = 0;
        assert_true(pb_bisect_keep_lo(below, &s, lo, hi, steps) == want_lo);
        saved += plain_calls - s.calls;
        total += plain_calls;
        s.calls = 0;
        const pb_real_t want_hi = plain(above, &s, lo, hi, steps, 0);
        assert_true(pb_bisect_keep_hi(above, &s, lo, hi, steps) == want_hi);
    }
    /* The early stop does save evaluations (a few-ulp bracket, a boundary at an end). */
    assert_true(saved > 0 && saved < total);
}

/// x - at below `at`, x - at + jump from `at` on: non-decreasing, and for a
/// jump > 0 it jumps over 0 at `at`.
static pb_real_t stepped(const void *ctx, pb_real_t x)
{
    step_t *s = (step_t *)(uintptr_t)ctx;
    s->calls++;
    return (x < s->at) ? (x - s->at) * PB_R(0.5) - s->jump : x - s->at + s->jump;
}

static int stepped_le0(const void *ctx, pb_real_t x) { return stepped(ctx, x) <= PB_R(0.0); }

static int name_at(const void *ctx, pb_real_t *out)
{
    const step_t *s = (const step_t *)ctx;
    out[0] = s->at * (PB_R(1.0) + PB_R(4.0) * PB_ROOT_ULP); /* computed to rounding */
    out[1] = s->at * PB_R(0.25);                             /* a jump that is not the root */
    return 2;
}

static void test_root_free_on_a_jump(void **state)
{
    (void)state;
    uint64_t st = 777u;
    for (int k = 0; k < 2000; k++) {
        const pb_real_t hi = rnd(&st, 1.0, 200.0);
        step_t s = {rnd(&st, 0.05 * (double)hi, 0.95 * (double)hi), rnd(&st, 0.5, 20.0), 0};
        /* The boundary a full bisection converges to: PB_BISECT_STEPS halvings of
         * [0, hi] get below an ulp of the root, so it is the last float where f <= 0. */
        const pb_real_t want = plain(stepped_le0, &s, PB_R(0.0), hi, PB_BISECT_STEPS, 1);
        assert_true(stepped(&s, want) <= PB_R(0.0));
        for (int mode = 0; mode < 3; mode++) {
            const pb_real_t got =
                pb_root_free(stepped, mode == 0 ? NULL : name_at, mode == 2 ? 8 : 0, &s,
                             PB_R(0.0), hi, PB_ROOT_TOL);
            assert_true(got == want);
        }
    }
}

static void test_root_free_smooth(void **state)
{
    (void)state;
    uint64_t st = 99u;
    for (int k = 0; k < 2000; k++) {
        const pb_real_t hi = rnd(&st, 1.0, 200.0);
        step_t s = {rnd(&st, 0.05 * (double)hi, 0.95 * (double)hi), PB_R(0.0), 0};
        const pb_real_t got = pb_root_free(stepped, name_at, k % 2 ? 8 : 0, &s, PB_R(0.0), hi,
                                           PB_ROOT_TOL);
        assert_true(stepped(&s, got) <= PB_R(0.0));
        PBT_NEAR(got, s.at, 8.0 * (double)PB_ROOT_ULP * (double)hi);
    }
}

/// f = -tol until it is lifted by c x^1.5 (the slowest distance's jerk
/// term at an end speed x near 0: below the distance's rounding it leaves
/// the excess at exactly -tol), so false position's steps from lo = 0 only
/// double there. at: where the term reaches tol; jump: tol.
static pb_real_t flat_then_rising(const void *ctx, pb_real_t x)
{
    step_t *s = (step_t *)(uintptr_t)ctx;
    s->calls++;
    const pb_real_t r = x / s->at;
    const pb_real_t lift = s->jump * r * PB_SQRT(r);
    return (lift < PB_R(1e-4) * s->jump) ? -s->jump : lift - s->jump;
}

static void test_root_free_flat_then_rising(void **state)
{
    (void)state;
    uint64_t st = 4242u;
    for (int k = 0; k < 2000; k++) {
        const pb_real_t hi = rnd(&st, 1.0, 10.0);
        /* the root 1e-8 .. 1e-6 of hi, below a plateau of -tol */
        step_t s = {hi * (pb_real_t)pow(10.0, (double)rnd(&st, -8.0, -6.0)),
                    (pb_real_t)pow(10.0, (double)rnd(&st, -13.0, -9.0)), 0};
        const pb_real_t got =
            pb_root_free(flat_then_rising, NULL, 8, &s, PB_R(0.0), hi, PB_ROOT_TOL);
        assert_true(flat_then_rising(&s, got) <= PB_R(0.0));
        PBT_NEAR(got, s.at, 64.0 * (double)PB_ROOT_ULP * (double)s.at);
        /* the bound bisect.h states (a false position that stalls on the
         * plateau ends in the bisection's steps) */
        assert_true(s.calls <= 2 + PB_ROOT_STEPS + 2 * PB_JUMPS_MAX + PB_BISECT_STEPS);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_keep_lo_hi_are_the_plain_bisection),
        cmocka_unit_test(test_root_free_on_a_jump),
        cmocka_unit_test(test_root_free_smooth),
        cmocka_unit_test(test_root_free_flat_then_rising),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
