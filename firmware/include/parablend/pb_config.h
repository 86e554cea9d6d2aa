/// parablend compile-time configuration.
///
/// Everything here is a compile-time choice so that the core needs no heap and
/// every array has a fixed size:
///   PB_JOINTS      number of joints planned together (default 4; tests also build 6)
///   PB_RING_CAP    waypoints the planner can hold ahead of the motion (default 32:
///                  one planner is then 3,600 bytes in float with 4 joints,
///                  tests/unit/core/test_planner.c holds it to 4,096)
///   PB_REAL_FLOAT  define it to compute in float (Cortex-M4F, M0+); default double
#ifndef PARABLEND_PB_CONFIG_H
#define PARABLEND_PB_CONFIG_H

#include <stddef.h>
#include <stdint.h>
#include <math.h>

#ifndef PB_JOINTS
#define PB_JOINTS 4
#endif
#if PB_JOINTS < 1 || PB_JOINTS > 16
#error "PB_JOINTS must be 1..16"
#endif

#ifndef PB_RING_CAP
#define PB_RING_CAP 32
#endif
#if PB_RING_CAP < 2 || PB_RING_CAP > 255
#error "PB_RING_CAP must be 2..255"
#endif

#ifdef PB_REAL_FLOAT
typedef float pb_real_t;
#define PB_R(x) ((pb_real_t)(x##f))
#define PB_SQRT(x) sqrtf(x)
#define PB_FABS(x) fabsf(x)
#define PB_CEIL(x) ceilf(x)
/// Bisection steps: enough to reach the resolution of the type.
#define PB_BISECT_STEPS 30
/// Relative tolerance of feasibility comparisons.
#define PB_EPS PB_R(2e-6)
/// Relative slack of the tick rounding (R3) beyond its 1e-9 tick: float
/// durations carry rounding of their own.
#define PB_TICK_REL PB_R(1e-6)
#else
typedef double pb_real_t;
#define PB_R(x) ((pb_real_t)(x))
#define PB_SQRT(x) sqrt(x)
#define PB_FABS(x) fabs(x)
#define PB_CEIL(x) ceil(x)
#define PB_BISECT_STEPS 60
#define PB_EPS PB_R(1e-12)
#define PB_TICK_REL PB_R(0.0)
#endif

/// The small helpers every core file uses, once (inline: no call on the tick).
static inline pb_real_t pb_minr(pb_real_t a, pb_real_t b) { return a < b ? a : b; }
static inline pb_real_t pb_maxr(pb_real_t a, pb_real_t b) { return a > b ? a : b; }
/// -1, 0 or +1: the direction of a move.
static inline pb_real_t pb_sign(pb_real_t x)
{
    return (x > PB_R(0.0)) ? PB_R(1.0) : ((x < PB_R(0.0)) ? PB_R(-1.0) : PB_R(0.0));
}

#endif
