/// Bisection with a fixed number of steps, shared by the solver stages.
///
/// Every search in the planner looks for the boundary of a predicate that
/// is true on one side and false on the other. A fixed step count (not a
/// tolerance) keeps the work of every call bounded and makes the result the
/// same on every platform for the same inputs; docs/algorithm.md fixes the
/// counts (PB_BISECT_STEPS for segments, 2/3 of it for via speeds).
#ifndef PARABLEND_BISECT_H
#define PARABLEND_BISECT_H

#include "parablend/pb_config.h"

/// A predicate over a real x, with the caller's context.
typedef int (*pb_pred_fn)(const void *ctx, pb_real_t x);

/// pred(lo) true, pred(hi) false (neither is evaluated): halves [lo, hi]
/// `steps` times, mid = (lo + hi)/2 moving lo when pred(mid) is true, and
/// returns lo, a point where pred holds.
pb_real_t pb_bisect_keep_lo(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                            int steps);

/// pred(lo) false, pred(hi) true: the mirror image; returns hi.
pb_real_t pb_bisect_keep_hi(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                            int steps);

/// pb_bisect_keep_lo's very steps and result, given the root its predicate
/// changes at (from pb_root / pb_root_free / a closed form): every mid is
/// decided by which side of root it lies on, then pred is checked at the
/// final lo and hi (two evaluations), and if either disagrees (root is not
/// in the final bracket the bisection reaches) the bisection runs as
/// written (pb_bisect_keep_lo). The result is the bisection's to the bit
/// wherever pred changes once, for any root; two evaluations where root
/// is within the bisection's resolution of the change, `steps` more where not.
/// Used where the bisection's resolution (the via speeds' 2^-40) is coarser
/// than rounding, so that the answer is the bisection's, not the exact root.
pb_real_t pb_bisect_replay_lo(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                              int steps, pb_real_t root);

/// pb_bisect_keep_lo's very steps and result where its resolution is finer
/// than rounding (pred may not change once within a few ulps of its root):
/// the steps up to the first mid within tol of root are decided by their
/// side of it, the rest by pred itself (pb_bisect_keep_lo on what is left,
/// about log2(tol / ulp) steps); pred at the last root-decided end on each
/// side (two evaluations) checks that root was right, and if not the
/// bisection runs as written from the start. The result is the bisection's to the bit
/// wherever pred changes once outside tol of root, for any root.
pb_real_t pb_bisect_replay_near(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                                int steps, pb_real_t root, pb_real_t tol);

/// The tolerance (relative to the bracket) to which via.c's searches find
/// the roots they hand to pb_bisect_replay_lo: below the via speeds'
/// bisection resolution (2^-40, 9e-13, in double), so that the root is
/// mostly inside the bisection's final bracket (the replay checks it).
#ifdef PB_REAL_FLOAT
#define PB_REPLAY_TOL PB_R(4e-6)
#else
#define PB_REPLAY_TOL PB_R(1e-13)
#endif

/// A function of x with its derivative (*slope), for pb_root().
typedef pb_real_t (*pb_slope_fn)(const void *ctx, pb_real_t x, pb_real_t *slope);

/// Root of f(x) = target on [lo, hi] for f continuous and non-decreasing
/// there, f(lo) <= target: the closed-form counterpart of pb_bisect_keep_lo
/// on "f(mid) <= target" (it finds the same root, to rounding). f is smooth
/// (a quadratic, or with the jerk law a power 3/2) between the kinks
/// breaks[0 .. n_breaks-1] (any order, those outside [lo, hi] are ignored):
/// each kink narrows the bracket by one evaluation, then Newton's method,
/// kept inside the bracket (a step leaving it bisects instead), converges
/// within PB_ROOT_STEPS steps. A jump over the target at the low end (seen
/// PB_ROOT_JUMP above it) gives lo at once; if Newton does not converge (a jump at a
/// kink: a transition appearing at a boundary speed lasts the ramp floor at
/// once), PB_BISECT_STEPS bisection steps finish on what is left of the
/// bracket. Returns hi if f(hi) <= target. Bounded work: at most
/// n_breaks + PB_ROOT_STEPS + PB_BISECT_STEPS + 4 evaluations.
pb_real_t pb_root(pb_slope_fn f, const void *ctx, pb_real_t target, pb_real_t lo, pb_real_t hi,
                  const pb_real_t *breaks, int n_breaks);

/// A function of x (value only), for pb_root_free().
typedef pb_real_t (*pb_value_fn)(const void *ctx, pb_real_t x);

/// Where that function may jump (pb_root_free): writes at most
/// PB_JUMPS_MAX points to out, returns how many.
typedef int (*pb_jumps_fn)(const void *ctx, pb_real_t *out);

#define PB_JUMPS_MAX 4

/// The boundary pb_bisect_keep_lo finds for "f(mid) <= 0" on [lo, hi], for
/// f non-decreasing there with f(lo) <= 0 < f(hi) (neither is assumed to be
/// evaluated by the caller: both are evaluated here), where f has no slope
/// at hand (a quantity found by a search of its own): false position with
/// the Anderson-Bjorck scaling of an end kept twice, at most PB_ROOT_STEPS steps, each inside the bracket;
/// converged when the bracket is below rel_tol of its magnitude (PB_ROOT_TOL:
/// to rounding; PB_REPLAY_TOL / 4 is enough for pb_bisect_replay_lo); otherwise (f jumps)
/// PB_BISECT_STEPS bisection steps on what is left. Returns a point where
/// f <= 0, at the root to rounding. Where f may jump over 0 (false position
/// cannot converge on a jump), jumps (NULL: none) names where, to rounding,
/// at most PB_JUMPS_MAX points in any order, asked for only if jump_after
/// steps have not converged (0: before the first): then f is evaluated
/// PB_JUMP_REL of each jump still inside the bracket either side of it,
/// which narrows the bracket, and a root between the two goes straight to
/// the bisection, a few steps from the boundary it converges to. Bounded
/// work: at most 2 + PB_ROOT_STEPS + 2 PB_JUMPS_MAX + PB_BISECT_STEPS
/// evaluations.
pb_real_t pb_root_free(pb_value_fn f, pb_jumps_fn jumps, int jump_after, const void *ctx,
                       pb_real_t lo, pb_real_t hi, pb_real_t rel_tol);

/// pb_root_free() with f(lo) and f(hi) already known (f_lo, f_hi).
pb_real_t pb_root_free_from(pb_value_fn f, pb_jumps_fn jumps, int jump_after, const void *ctx,
                            pb_real_t lo, pb_real_t f_lo, pb_real_t hi, pb_real_t f_hi,
                            pb_real_t rel_tol);

/// How far either side of a named jump pb_root_free looks (relative): well
/// above the rounding of where the jump is computed.
#define PB_JUMP_REL (PB_R(1024.0) * PB_ROOT_ULP)


/// Newton steps of pb_root(): from a bracket on which f is smooth, enough
/// for the resolution of the type (quadratic convergence).
/// A Newton step below PB_ROOT_TOL (relative) ends the search: converged.
/// The bracket's ends are evaluated PB_ROOT_JUMP of the bracket inside it
/// (the bisection's resolution: 2^-steps), and at least PB_ROOT_ULP of
/// their magnitude (an ulp), so that a jump of f at an end is seen.
#ifdef PB_REAL_FLOAT
#define PB_ROOT_STEPS 10
#define PB_ROOT_TOL PB_R(3e-7)
#define PB_ROOT_JUMP PB_R(9.3e-10)
#define PB_ROOT_ULP PB_R(1.2e-7)
#else
#define PB_ROOT_STEPS 14
#define PB_ROOT_TOL PB_R(5e-16)
#define PB_ROOT_JUMP PB_R(8.7e-19)
#define PB_ROOT_ULP PB_R(2.3e-16)
#endif

#endif
