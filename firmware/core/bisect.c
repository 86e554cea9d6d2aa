/// Fixed-step bisection (bisect.h).
#include "parablend/bisect.h"

/// One halving of [*lo, *hi] on pred(mid) (true: lo = mid). Returns 0 once
/// mid is an end of the bracket (it is a few ulps wide): every later step
/// would evaluate pred at that same point and leave the bracket as it is,
/// so stopping there changes no result, only the work.
static int halve(pb_pred_fn pred, const void *ctx, pb_real_t *lo, pb_real_t *hi, int keep_lo)
{
    const pb_real_t mid = PB_R(0.5) * (*lo + *hi);
    const int moved_end = (mid == *lo || mid == *hi);
    if ((pred(ctx, mid) != 0) == (keep_lo != 0)) {
        *lo = mid;
    } else {
        *hi = mid;
    }
    return !moved_end;
}

pb_real_t pb_bisect_keep_lo(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                            int steps)
{
    for (int i = 0; i < steps && halve(pred, ctx, &lo, &hi, 1); i++) {
    }
    return lo;
}

pb_real_t pb_bisect_keep_hi(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                            int steps)
{
    for (int i = 0; i < steps && halve(pred, ctx, &lo, &hi, 0); i++) {
    }
    return hi;
}

pb_real_t pb_bisect_replay_lo(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                              int steps, pb_real_t root)
{
    /* Every step decided by the side of root (no call in the loop): the
     * end that mid replaces is indexed by that side (b[0] lo, b[1] hi), a
     * store per step where a branch-free select of both ends takes twice
     * the instructions. */
    pb_real_t b[2] = {lo, hi};
    int i = 0;
    for (; i + 4 <= steps; i += 4) { /* four steps a turn: the loop's own count once */
        pb_real_t mid = PB_R(0.5) * (b[0] + b[1]);
        b[mid > root] = mid;
        mid = PB_R(0.5) * (b[0] + b[1]);
        b[mid > root] = mid;
        mid = PB_R(0.5) * (b[0] + b[1]);
        b[mid > root] = mid;
        mid = PB_R(0.5) * (b[0] + b[1]);
        b[mid > root] = mid;
    }
    for (; i < steps; i++) {
        const pb_real_t mid = PB_R(0.5) * (b[0] + b[1]);
        b[mid > root] = mid;
    }
    /* An end that never moved is the caller's, where pred is known. */
    const int lo_moved = b[0] != lo, hi_moved = b[1] != hi;
    const pb_real_t lo0 = lo, hi0 = hi;
    lo = b[0];
    hi = b[1];
    /* The check that makes the result the bisection's: with pred changing
     * once, if it holds at the final lo and fails at the final hi, its
     * change lies between them, so every mid at or below lo held and every
     * one at or above hi failed, and each step went the way the bisection's
     * would. A root in another final bracket (off by more than the
     * bisection's resolution, or beside a mid by a rounding) fails it: then
     * the bisection itself, as written. */
    if ((lo_moved && !pred(ctx, lo)) || (hi_moved && pred(ctx, hi))) {
        return pb_bisect_keep_lo(pred, ctx, lo0, hi0, steps);
    }
    return lo;
}

pb_real_t pb_bisect_replay_near(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                                int steps, pb_real_t root, pb_real_t tol)
{
    /* The steps whose mid lies farther than tol from root, by its side of
     * root (as pb_bisect_replay_lo: b[0] lo, b[1] hi); a mid that is an
     * end moves nothing, as in halve(). */
    pb_real_t b[2] = {lo, hi};
    int i = 0;
    for (; i < steps; i++) {
        const pb_real_t mid = PB_R(0.5) * (b[0] + b[1]);
        if (PB_FABS(mid - root) <= tol) {
            break;
        }
        b[mid > root] = mid;
    }
    /* With pred changing once, pred holding at the last root-decided lo and
     * failing at the last such hi means every such step went pred's way;
     * the rest are the bisection's own. */
    if ((b[0] != lo && !pred(ctx, b[0])) || (b[1] != hi && pred(ctx, b[1]))) {
        return pb_bisect_keep_lo(pred, ctx, lo, hi, steps);
    }
    return pb_bisect_keep_lo(pred, ctx, b[0], b[1], steps - i);
}

/// The fallback bisections of pb_root and pb_root_free, on "f(mid) <=
/// target": written out rather than through pb_bisect_keep_lo and an
/// adaptor predicate, so that the stack check (tools/stack-stm32f4.py,
/// which follows function pointers by the addresses a caller takes) sees
/// no call of a predicate from itself. It stops as pb_bisect_keep_lo does
/// once mid is an end of the bracket.
/// (fs != NULL: fs(mid) <= target; else fv(mid) <= 0.) Always inlined, so
/// that its calls through fs / fv are its callers' own, as the stack check
/// follows them (by the addresses the caller's caller takes).
#if defined(__GNUC__)
#define BISECT_INLINE static inline __attribute__((always_inline))
#else
#define BISECT_INLINE static inline
#endif
BISECT_INLINE pb_real_t bisect_rest(pb_slope_fn fs, pb_value_fn fv, const void *ctx, pb_real_t target,
                             pb_real_t lo, pb_real_t hi)
{
    for (int i = 0; i < PB_BISECT_STEPS && hi > lo; i++) {
        const pb_real_t mid = PB_R(0.5) * (lo + hi);
        const int end = (mid == lo || mid == hi);
        pb_real_t slope;
        int below;
        if (fs != NULL) {
            below = fs(ctx, mid, &slope) <= target;
        } else {
            below = (fv != NULL) && fv(ctx, mid) <= PB_R(0.0);
        }
        if (below) {
            lo = mid;
        } else {
            hi = mid;
        }
        if (end) {
            break;
        }
    }
    return lo;
}

pb_real_t pb_root(pb_slope_fn f, const void *ctx, pb_real_t target, pb_real_t lo, pb_real_t hi,
                  const pb_real_t *breaks, int n_breaks)
{
    pb_real_t slope;
    if (f(ctx, hi, &slope) <= target) {
        return hi;
    }
    /* Monotone: each kink inside the bracket tells on which side the root is. */
    for (int i = 0; i < n_breaks; i++) {
        const pb_real_t b = breaks[i];
        if (b > lo && b < hi) {
            if (f(ctx, b, &slope) <= target) {
                lo = b;
            } else {
                hi = b;
            }
        }
    }
    /* The ends are evaluated just inside the bracket (PB_ROOT_JUMP of it):
     * a bracket end may be a jump of f (a transition appearing there lasts
     * the ramp floor at once), where f's own value is not its limit. A jump
     * over the target at lo: the bisection closes in on lo itself; the root
     * within that margin of hi: that point. */
    pb_real_t margin = (hi - lo) * PB_ROOT_JUMP;
    const pb_real_t ulps = PB_ROOT_ULP * (PB_FABS(lo) + PB_FABS(hi));
    if (margin < ulps) {
        margin = ulps;
    }
    const pb_real_t x_lo = lo + margin, x_hi = hi - margin;
    if (!(x_lo > lo && x_hi < hi && x_lo < x_hi)) {
        return lo; /* a bracket of a few ulps: the bisection's lo */
    }
    pb_real_t s_lo, s_hi;
    const pb_real_t r_lo = f(ctx, x_lo, &s_lo) - target;
    if (r_lo > PB_R(0.0)) {
        return lo;
    }
    const pb_real_t r_hi = f(ctx, x_hi, &s_hi) - target;
    if (r_hi <= PB_R(0.0)) {
        return x_hi;
    }
    lo = x_lo;
    hi = x_hi;
    /* Newton from the end where it cannot overshoot: from hi where f is
     * convex (its slope grows), from lo where it is concave. */
    const int convex = s_hi > s_lo;
    pb_real_t x = convex ? x_hi : x_lo;
    pb_real_t r = convex ? r_hi : r_lo;
    slope = convex ? s_hi : s_lo;
    for (int i = 0; i < PB_ROOT_STEPS; i++) {
        if (r == PB_R(0.0)) {
            return x;
        }
        if (r < PB_R(0.0)) {
            lo = x;
        } else {
            hi = x;
        }
        if (hi - lo <= PB_R(4.0) * PB_ROOT_ULP * (PB_FABS(lo) + PB_FABS(hi))) {
            return x; /* the bracket is a few ulps: converged */
        }
        if (slope > PB_R(0.0)) {
            const pb_real_t step = r / slope;
            if (PB_FABS(step) <= PB_ROOT_TOL * (PB_FABS(x) + PB_FABS(hi - lo))) {
                return x; /* converged to rounding */
            }
            x -= step;
        }
        if (!(x > lo && x < hi)) {
            x = PB_R(0.5) * (lo + hi); /* outside the bracket (or no slope): bisect */
        }
        r = f(ctx, x, &slope) - target;
    }
    /* No convergence (f jumps over the target at a kink, or Newton kept
     * overshooting out of the bracket): the bisection's own steps on what
     * is left of the bracket, keeping the side where f <= target. */
    return bisect_rest(f, NULL, ctx, target, lo, hi);
}

/// pb_root_free's look at the named jumps inside [*lo, *hi]: f either side
/// of each narrows the bracket; 1 and *root (the bisection's boundary, from
/// a few ulps) if f crosses 0 between the two sides of one.
static int narrow_at_jumps(pb_value_fn f, pb_jumps_fn where, const void *ctx, pb_real_t *lo,
                           pb_real_t *f_lo, pb_real_t *hi, pb_real_t *f_hi, pb_real_t *root)
{
    pb_real_t jumps[PB_JUMPS_MAX];
    const int n_jumps = (where != NULL) ? where(ctx, jumps) : 0;
    for (int i = 0; i < n_jumps; i++) {
        const pb_real_t d = PB_JUMP_REL * PB_FABS(jumps[i]);
        const pb_real_t a = jumps[i] - d, z = jumps[i] + d;
        if (!(a > *lo && z < *hi)) {
            continue;
        }
        const pb_real_t f_a = f(ctx, a);
        if (f_a > PB_R(0.0)) {
            *hi = a;
            *f_hi = f_a;
            continue;
        }
        const pb_real_t f_z = f(ctx, z);
        if (f_z <= PB_R(0.0)) {
            *lo = z;
            *f_lo = f_z;
            continue;
        }
        *root = bisect_rest(NULL, f, ctx, PB_R(0.0), a, z);
        return 1;
    }
    return 0;
}

pb_real_t pb_root_free(pb_value_fn f, pb_jumps_fn jumps, int jump_after, const void *ctx,
                       pb_real_t lo, pb_real_t hi, pb_real_t rel_tol)
{
    return pb_root_free_from(f, jumps, jump_after, ctx, lo, f(ctx, lo), hi, f(ctx, hi), rel_tol);
}

pb_real_t pb_root_free_from(pb_value_fn f, pb_jumps_fn jumps, int jump_after, const void *ctx,
                            pb_real_t lo, pb_real_t f_lo, pb_real_t hi, pb_real_t f_hi,
                            pb_real_t rel_tol)
{
    if (!(f_lo <= PB_R(0.0))) {
        return lo;
    }
    if (f_hi <= PB_R(0.0)) {
        return hi;
    }
    /* Which end the last step moved; an end kept twice in a row has its
     * value scaled (Anderson-Bjorck), so that false position does not stall. */
    int side = 0;
    for (int i = 0; i < PB_ROOT_STEPS; i++) {
        if (f_lo == PB_R(0.0) || hi - lo <= rel_tol * (PB_FABS(lo) + PB_FABS(hi))) {
            return lo; /* at the root, or converged to rounding */
        }
        if (i == jump_after) {
            /* Not converged yet: a named jump still inside the bracket may
             * be where f crosses 0 (false position stalls there). */
            pb_real_t root;
            if (narrow_at_jumps(f, jumps, ctx, &lo, &f_lo, &hi, &f_hi, &root)) {
                return root;
            }
            side = 0;
        }
        pb_real_t x = lo + (hi - lo) * (f_lo / (f_lo - f_hi));
        if (!(x > lo && x < hi)) {
            x = PB_R(0.5) * (lo + hi);
        }
        const pb_real_t fx = f(ctx, x);
        if (fx <= PB_R(0.0)) {
            if (side < 0) {
                const pb_real_t m = PB_R(1.0) - fx / f_lo;
                f_hi *= (m > PB_R(0.0)) ? m : PB_R(0.5);
            }
            lo = x;
            f_lo = fx;
            side = -1;
        } else {
            if (side > 0) {
                const pb_real_t m = PB_R(1.0) - fx / f_hi;
                f_lo *= (m > PB_R(0.0)) ? m : PB_R(0.5);
            }
            hi = x;
            f_hi = fx;
            side = 1;
        }
    }
    return bisect_rest(NULL, f, ctx, PB_R(0.0), lo, hi);
}
