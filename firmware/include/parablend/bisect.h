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

#endif
