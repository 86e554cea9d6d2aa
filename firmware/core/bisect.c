/// Fixed-step bisection (bisect.h).
#include "parablend/bisect.h"

pb_real_t pb_bisect_keep_lo(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                            int steps)
{
    for (int i = 0; i < steps; i++) {
        const pb_real_t mid = PB_R(0.5) * (lo + hi);
        if (pred(ctx, mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

pb_real_t pb_bisect_keep_hi(pb_pred_fn pred, const void *ctx, pb_real_t lo, pb_real_t hi,
                            int steps)
{
    for (int i = 0; i < steps; i++) {
        const pb_real_t mid = PB_R(0.5) * (lo + hi);
        if (pred(ctx, mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return hi;
}
