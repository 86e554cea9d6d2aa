/// Test support shared by the CMocka programs: an independent streaming
/// checker of the trajectory invariants, the shared vector reader, and a
/// seeded random generator. Nothing here calls the core's private functions;
/// the checker sees only setpoints and the public pb_free_slots().
#ifndef PB_TESTUTIL_H
#define PB_TESTUTIL_H

#include <stddef.h>
#include <stdint.h>

#include "parablend/planner.h"

#define PBT_MAX_WP 4096

/// |a - b| <= tol in double, with both values in the failure message
/// (cmocka's assert_float_equal works in float).
#define PBT_NEAR(a, b, tol)                                                                  \
    do {                                                                                     \
        const double pbt_a_ = (double)(a), pbt_b_ = (double)(b), pbt_t_ = (double)(tol);      \
        if (!(fabs(pbt_a_ - pbt_b_) <= pbt_t_)) {                                            \
            fail_msg("%s = %.17g, expected %s = %.17g (tol %.3g)", #a, pbt_a_, #b, pbt_b_,    \
                     pbt_t_);                                                                \
        }                                                                                    \
    } while (0)

typedef struct {
    pb_config_t cfg;
    pb_real_t wp[PBT_MAX_WP][PB_JOINTS]; ///< waypoints, [0] = start
    pb_real_t speed[PBT_MAX_WP];
    int n_wp;
} pbt_case_t;

typedef struct {
    const pbt_case_t *c;
    pb_setpoint_t prev;
    int next_wp;          ///< index of the waypoint the motion is heading to
    uint32_t wp_tick[PBT_MAX_WP]; ///< tick of each waypoint; 0 inside a leg (passed between ticks)
    /* Legs (docs/algorithm.md sec. 6): run_end[i] is the first index >= i
     * of a waypoint that is not inside an exactly collinear run, so the
     * segment from the last waypoint reached may end anywhere up to it. */
    int run_end[PBT_MAX_WP];
    double seg_lo[PB_JOINTS], seg_hi[PB_JOINTS]; ///< extremes of q since the last waypoint
    double off_line;      ///< largest distance of a tick since then from the run's line
    long passed_inside;   ///< waypoints passed between ticks, inside legs
    long violations;
    char first[512];      ///< first violation, for the failure message
    /* tolerances */
    double tol_lim;       ///< relative, on |v|, |a|, jerk
    double tol_wp;        ///< absolute, deg, waypoint hits
    double tol_pos;       ///< absolute, deg, direction / overshoot noise
    double tol_fd;        ///< absolute, extra slack of finite-difference checks
    double max_da;        ///< largest |a| step between ticks seen, / amax
} pbt_check_t;

/// Tolerances follow the real type: exact where double allows it.
/// Every waypoint is reached on a tick, in order, except one inside an
/// exactly collinear run (L1's geometry, leg.h): a leg may pass it between
/// ticks, and then the ticks from the waypoint before to the one after are
/// one segment (direction, holds, no overshoot) on their line, as
/// `parablend verify` takes them (checks.leg_inner).
void pbt_check_init(pbt_check_t *k, const pbt_case_t *c);
/// One tick: sp is the setpoint, reached = 1 if the tick completed a segment
/// (pb_free_slots() went up), status = pb_tick() result.
void pbt_check_tick(pbt_check_t *k, const pb_setpoint_t *sp, int reached, int status);
/// After the run: every waypoint reached, at rest on the last one.
void pbt_check_end(pbt_check_t *k);

/// Runs a whole case through the planner (pushing as the ring frees up),
/// checking every tick. Returns the number of ticks, or -1 on a planner
/// error (then *rc has it). k may be NULL (no checks).
long pbt_run(const pbt_case_t *c, pbt_check_t *k, int *rc);

/// Reads a waypoint CSV (header q1..qN[,speed]) into c (limits untouched).
int pbt_load_waypoints(const char *path, pbt_case_t *c);

/// tests/vectors/cases.csv: fills c from row `index` (0-based). Returns 1
/// while rows remain, 0 at the end, -1 on a parse error; name and expected
/// ticks are returned too.
int pbt_vector_case(int index, pbt_case_t *c, char *name, size_t name_len, long *ticks);

/// xorshift64*: reproducible across platforms.
uint64_t pbt_rand(uint64_t *state);
double pbt_uniform(uint64_t *state, double lo, double hi);

/// A random case of the property test (sizes documented in test_property.c).
void pbt_random_case(uint64_t *state, pbt_case_t *c, int max_wp);

/// A random case (pbt_random_case) and a random tick of its plain run,
/// 1 .. its ticks: where a test stops it; -1 if that run fails.
long pbt_random_stop_case(uint64_t *state, pbt_case_t *c, int max_wp);

/// The number in environment variable `name` (e.g. a case count), or dflt
/// when it is unset or empty.
long pbt_env_long(const char *name, long dflt);

#endif
