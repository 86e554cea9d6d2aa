/*
 * bench_core: host benchmark of the parablend planner.
 *
 * Plans the paper's benchmark trajectory (4 joints starting at 0 deg, 8
 * waypoints, default config) R times:
 *     pb_init, pb_push x 8, pb_end_stream, pb_tick until PB_FINISHED
 * and prints "key: value" lines: the median over the runs of the mean time
 * per pb_push and per pb_tick call (ns), the ticks per run and the time of
 * the final tick.
 *
 *     bench_core [R]        R = number of timed runs, default 200
 *
 * pb_push and pb_tick live in the core library (another translation unit,
 * no LTO), so they are real calls here; tools/bench.py counts their
 * instructions with callgrind --toggle-collect. The *_calls_total lines count
 * every call this process makes (warm-up run included) for that purpose.
 *
 * Timing: each phase is timed as a whole (the 8 pushes together, the tick
 * loop together) so clock_gettime's own cost is not added to every call.
 */
#define _POSIX_C_SOURCE 200809L

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "parablend/planner.h"

#define BENCH_WAYPOINTS 8
#define BENCH_TABLE_JOINTS 4
#define BENCH_DEFAULT_RUNS 200L
#define BENCH_MAX_RUNS 100000L
/* Safety net: give up on a run that does not finish within this many ticks
 * (over 27 hours of motion at 1 kHz). */
#define BENCH_MAX_TICKS 100000000UL

/* Waypoints 1..8 after the start (columns), joints 1..4 (rows), in degrees. */
static const double k_waypoints[BENCH_TABLE_JOINTS][BENCH_WAYPOINTS] = {
    {0, -5, 0, -5, 0, 5, 10, 15},
    {5, 10, 10, 5, 0, -5, -10, -15},
    {-5, -10, -15, -10, -5, 0, -5, 0},
    {-5, -10, -5, -5, 0, 5, 0, 5},
};

/* The planner is caller-allocated; static, as on the firmware. */
static pb_planner_t g_planner;

static double g_push_ns[BENCH_MAX_RUNS];
static double g_tick_ns[BENCH_MAX_RUNS];

static unsigned long g_push_calls; /* every pb_push call, warm-up included */
static unsigned long g_tick_calls; /* every pb_tick call, warm-up included */

typedef struct {
    int64_t push_ns;        /* time spent inside pb_push calls */
    int64_t tick_ns;        /* time spent inside pb_tick calls */
    unsigned long pushes;   /* pb_push calls in this run */
    unsigned long ticks;    /* pb_tick calls in this run */
    unsigned long starved;  /* pb_tick calls that returned PB_STARVED */
    pb_setpoint_t last;     /* setpoint of the final pb_tick call */
} run_result_t;

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + (int64_t)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a;
    const double y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, size_t n)
{
    qsort(v, n, sizeof v[0], cmp_double);
    return (n % 2u) ? v[n / 2u] : 0.5 * (v[n / 2u - 1u] + v[n / 2u]);
}

static void make_waypoints(pb_waypoint_t wps[BENCH_WAYPOINTS])
{
    size_t i, j;
    memset(wps, 0, sizeof(pb_waypoint_t) * BENCH_WAYPOINTS);
    for (i = 0; i < BENCH_WAYPOINTS; ++i) {
        /* Joints beyond the table (PB_JOINTS > 4) stay at 0. */
        for (j = 0; j < (size_t)PB_JOINTS && j < BENCH_TABLE_JOINTS; ++j) {
            wps[i].q_deg[j] = (pb_real_t)k_waypoints[j][i];
        }
        wps[i].speed_deg_s = (pb_real_t)0; /* no target speed */
    }
}

static int run_once(const pb_config_t *cfg, const pb_real_t q0[PB_JOINTS],
                    const pb_waypoint_t wps[BENCH_WAYPOINTS], run_result_t *r)
{
    int rc;
    size_t i = 0;
    int64_t t0, t1;

    memset(r, 0, sizeof *r);
    rc = pb_init(&g_planner, cfg, q0);
    if (rc < 0) {
        fprintf(stderr, "bench_core: pb_init failed: %d\n", rc);
        return -1;
    }

    /* Push all waypoints. If the ring is full (PB_RING_CAP < 8), let the
     * planner take one tick and retry; that tick is timed as a tick. */
    t0 = now_ns();
    while (i < BENCH_WAYPOINTS) {
        rc = pb_push(&g_planner, &wps[i]);
        r->pushes++;
        if (rc == PB_ERR_FULL) {
            t1 = now_ns();
            r->push_ns += t1 - t0;
            rc = pb_tick(&g_planner, &r->last);
            r->ticks++;
            t0 = now_ns();
            r->tick_ns += t0 - t1;
            if (rc < 0) {
                fprintf(stderr, "bench_core: pb_tick failed while ring full: %d\n", rc);
                return -1;
            }
            continue;
        }
        if (rc < 0) {
            fprintf(stderr, "bench_core: pb_push(waypoint %zu) failed: %d\n", i + 1u, rc);
            return -1;
        }
        ++i;
    }
    r->push_ns += now_ns() - t0;

    rc = pb_end_stream(&g_planner);
    if (rc < 0) {
        fprintf(stderr, "bench_core: pb_end_stream failed: %d\n", rc);
        return -1;
    }

    /* Tick until finished. */
    {
        unsigned long n = 0, starved = 0;
        t0 = now_ns();
        do {
            rc = pb_tick(&g_planner, &r->last);
            ++n;
            if (rc == PB_STARVED) {
                ++starved;
            }
        } while ((rc == PB_RUNNING || rc == PB_STARVED) && n < BENCH_MAX_TICKS);
        t1 = now_ns();
        r->tick_ns += t1 - t0;
        r->ticks += n;
        r->starved = starved;
    }
    if (rc != PB_FINISHED) {
        fprintf(stderr, "bench_core: pb_tick ended with %d after %lu ticks (want PB_FINISHED)\n",
                rc, r->ticks);
        return -1;
    }

    g_push_calls += r->pushes;
    g_tick_calls += r->ticks;
    return 0;
}

int main(int argc, char **argv)
{
    pb_config_t cfg;
    pb_real_t q0[PB_JOINTS];
    pb_waypoint_t wps[BENCH_WAYPOINTS];
    run_result_t r, first;
    long runs = BENCH_DEFAULT_RUNS;
    long k;
    size_t j;

    if (argc > 1) {
        char *end = NULL;
        runs = strtol(argv[1], &end, 10);
        if (end == argv[1] || *end != '\0' || runs < 1 || runs > BENCH_MAX_RUNS) {
            fprintf(stderr, "usage: %s [runs 1..%ld]\n", argv[0], BENCH_MAX_RUNS);
            return 2;
        }
    }

    pb_config_default(&cfg);
    for (j = 0; j < (size_t)PB_JOINTS; ++j) {
        q0[j] = (pb_real_t)0;
    }
    make_waypoints(wps);

    /* Warm-up run (caches, page faults); also the reference result. */
    if (run_once(&cfg, q0, wps, &first) != 0) {
        return 1;
    }

    for (k = 0; k < runs; ++k) {
        if (run_once(&cfg, q0, wps, &r) != 0) {
            return 1;
        }
        if (r.ticks != first.ticks || r.last.tick != first.last.tick) {
            fprintf(stderr, "bench_core: run %ld differs: %lu ticks (first run %lu)\n",
                    k, r.ticks, first.ticks);
            return 1;
        }
        g_push_ns[k] = (double)r.push_ns / (double)r.pushes;
        g_tick_ns[k] = (double)r.tick_ns / (double)r.ticks;
    }

    printf("joints: %d\n", (int)PB_JOINTS);
    printf("real: %s\n", sizeof(pb_real_t) == sizeof(float) ? "float" : "double");
    printf("rate_hz: %lu\n", (unsigned long)cfg.rate_hz);
    printf("runs: %ld\n", runs);
    printf("waypoints_per_run: %d\n", BENCH_WAYPOINTS);
    printf("pushes_per_run: %lu\n", first.pushes);
    printf("ticks_per_run: %lu\n", first.ticks);
    printf("starved_ticks_per_run: %lu\n", first.starved);
    printf("final_tick: %lu\n", (unsigned long)first.last.tick);
    printf("final_time_s: %.6f\n",
           cfg.rate_hz ? (double)first.last.tick / (double)cfg.rate_hz : 0.0);
    printf("final_q_deg:");
    for (j = 0; j < (size_t)PB_JOINTS; ++j) {
        printf(" %.6f", (double)first.last.q_deg[j]);
    }
    printf("\n");
    printf("push_calls_total: %lu\n", g_push_calls);
    printf("tick_calls_total: %lu\n", g_tick_calls);
    printf("push_ns_median: %.1f\n", median(g_push_ns, (size_t)runs));
    printf("tick_ns_median: %.1f\n", median(g_tick_ns, (size_t)runs));
    return 0;
}
