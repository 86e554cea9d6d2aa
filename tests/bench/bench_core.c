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
 *     bench_core --path N SEED  one random path of N waypoints (the paper's
 *                           limits, seeded steps with holds and reversals),
 *                           pushed as the ring frees up, ticked to the end;
 *                           prints the same *_calls_total lines (tools/bench.py)
 *     bench_core --suite CASES SEED [--list FILE | --measure FILE]
 *                           the worst single call over the random suite
 *                           (see "worst single call" below; tools/bench.py)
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
        wps[i].tag = 0u;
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
            rc = pb_step(&g_planner, &r->last);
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
            rc = pb_step(&g_planner, &r->last);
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

/* ---- worst single call over the random suite (--suite) --------------------
 *
 *     bench_core --suite CASES SEED --list FILE      natively: run the suite,
 *         time every pb_tick / pb_push call, write the candidate calls
 *     bench_core --suite CASES SEED --measure FILE   under callgrind: run the
 *         same suite, and around each candidate call CALLGRIND_ZERO_STATS /
 *         CALLGRIND_DUMP_STATS_AT("t IDX" or "p IDX"): one dump per call,
 *         whose total is that call's instructions (plus the few of the call
 *         itself and of the two client requests)
 *     bench_core --suite CASES SEED                  the suite alone (for
 *         --toggle-collect=pb_tick / pb_push: the mean per call)
 *
 * The cases are the property test's (pbt_random_case, tests/unit/pb_testutil.c,
 * same seed = same cases as PB_PROPERTY_SEED); the host's schedule comes from
 * its own generator: half the cases push as the ring frees up (as the
 * property test does), the other half push late, in bursts, or stall, so the
 * planner starves and pb_tick() plans (R5). Everything is deterministic, so
 * call number IDX is the same call in every run; the client requests are a
 * few no-op instructions outside valgrind.
 *
 * Candidates (every call cannot be dumped, millions of them): every pb_push,
 * every tick that plans, starts or ends a segment (the only ticks that do
 * more than evaluate one piece per joint), the SUITE_TOP slowest other ticks
 * natively (clock_gettime around each call) and SUITE_SAMPLE random others. */
#include <valgrind/callgrind.h>

#include "pb_testutil.h"

#define SUITE_TOP 256
#define SUITE_SAMPLE 256
#define SUITE_MAX_CAND 200000
#define SUITE_MAX_WP 50

enum { SUITE_RUN, SUITE_LIST, SUITE_MEASURE };

static pbt_case_t g_suite_case;

typedef struct {
    long idx;
    long cs;
    long local;
    double ns;
} suite_call_t;

/* Candidates of the --list pass, and what the --measure pass reads back. */
static suite_call_t g_cand_t[SUITE_MAX_CAND], g_cand_p[SUITE_MAX_CAND];
static long g_n_cand_t, g_n_cand_p;
static const char *g_why_t[SUITE_MAX_CAND];
static suite_call_t g_top[SUITE_TOP], g_sample[SUITE_SAMPLE];
static long g_n_top, g_n_sample, g_seen_other;

typedef struct {
    int mode;
    uint64_t sched;          /* the host's schedule */
    uint64_t pick;           /* --list: the random sample (apart, so the schedule stays the same) */
    long tick_idx, push_idx; /* global call numbers */
    long next_t, next_p;     /* --measure: next candidate (index into g_cand_*) */
    long plans_in_ticks;
} suite_t;

static void add_cand(suite_call_t *arr, long *n, const char **why, long idx, long cs, long local,
                     double ns, const char *w)
{
    if (*n < SUITE_MAX_CAND) {
        arr[*n].idx = idx;
        arr[*n].cs = cs;
        arr[*n].local = local;
        arr[*n].ns = ns;
        if (why != NULL) {
            why[*n] = w;
        }
        (*n)++;
    }
}

/* An ordinary tick natively: keep the SUITE_TOP slowest and a reservoir sample. */
static void other_tick(suite_t *s, long cs, long local, double ns)
{
    const suite_call_t c = {s->tick_idx, cs, local, ns};
    if (g_n_top < SUITE_TOP) {
        g_top[g_n_top++] = c;
    } else {
        long m = 0;
        for (long i = 1; i < SUITE_TOP; i++) {
            if (g_top[i].ns < g_top[m].ns) {
                m = i;
            }
        }
        if (ns > g_top[m].ns) {
            g_top[m] = c;
        }
    }
    g_seen_other++;
    if (g_n_sample < SUITE_SAMPLE) {
        g_sample[g_n_sample++] = c;
    } else {
        const uint64_t r = pbt_rand(&s->pick) % (uint64_t)g_seen_other;
        if (r < (uint64_t)SUITE_SAMPLE) {
            g_sample[r] = c;
        }
    }
}

/* One pb_push or pb_tick of the suite, as the mode wants it: alone between
 * callgrind's zero and a dump labelled "p IDX" / "t IDX" (dump), timed into
 * ns (SUITE_LIST), or just called. A macro, so that the call measured is
 * the planner's own, with no wrapper's instructions. */
#define SUITE_CALL(s, rc, call, dump, kind, idx, ns)                                               \
    do {                                                                                           \
        if (dump) {                                                                                \
            char label_[48];                                                                       \
            snprintf(label_, sizeof label_, kind " %ld", (idx));                                   \
            CALLGRIND_ZERO_STATS;                                                                  \
            (rc) = (call);                                                                         \
            CALLGRIND_DUMP_STATS_AT(label_);                                                       \
        } else if ((s)->mode == SUITE_LIST) {                                                      \
            const int64_t t0_ = now_ns();                                                          \
            (rc) = (call);                                                                         \
            (ns) = (double)(now_ns() - t0_);                                                       \
        } else {                                                                                   \
            (rc) = (call);                                                                         \
        }                                                                                          \
    } while (0)

static int suite_push(suite_t *s, long cs, int *pushed)
{
    const pbt_case_t *c = &g_suite_case;
    pb_waypoint_t wp;
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = c->wp[*pushed][j];
    }
    wp.speed_deg_s = c->speed[*pushed];
    wp.tag = (uint32_t)*pushed;
    const int dump = s->mode == SUITE_MEASURE && s->next_p < g_n_cand_p &&
                     g_cand_p[s->next_p].idx == s->push_idx;
    int rc;
    double ns = 0.0;
    SUITE_CALL(s, rc, pb_push(&g_planner, &wp), dump, "p", s->push_idx, ns);
    s->next_p += dump;
    if (rc != PB_OK) {
        fprintf(stderr, "bench_core: suite case %ld: pb_push(%d) failed: %d\n", cs, *pushed, rc);
        return -1;
    }
    if (s->mode == SUITE_LIST) {
        add_cand(g_cand_p, &g_n_cand_p, NULL, s->push_idx, cs, *pushed, ns, "push");
    }
    s->push_idx++;
    (*pushed)++;
    if (*pushed == c->n_wp && (rc = pb_end_stream(&g_planner)) != PB_OK) {
        fprintf(stderr, "bench_core: suite case %ld: pb_end_stream failed: %d\n", cs, rc);
        return -1;
    }
    return 0;
}

static int suite_case(suite_t *s, long cs)
{
    const pbt_case_t *c = &g_suite_case;
    int rc = pb_init(&g_planner, &c->cfg, c->wp[0]);
    if (rc != PB_OK) {
        fprintf(stderr, "bench_core: suite case %ld: pb_init failed: %d\n", cs, rc);
        return -1;
    }
    const int eager = (int)(pbt_rand(&s->sched) % 2u);
    int pushed = 1;
    long stall = 0, local = 0;
    if (c->n_wp == 1) {
        (void)pb_end_stream(&g_planner);
    }
    for (;;) {
        if (eager) {
            while (pushed < c->n_wp && pb_free_slots(&g_planner) > 0u) {
                if (suite_push(s, cs, &pushed) != 0) {
                    return -1;
                }
            }
        } else if (stall > 0) {
            stall--;
        } else if (pushed < c->n_wp) {
            const uint64_t r = pbt_rand(&s->sched) % 8u;
            if (r < 3u) {
                stall = (long)(pbt_rand(&s->sched) % 400u);
            } else {
                const int all = r >= 6u;
                do {
                    if (pb_free_slots(&g_planner) == 0u || suite_push(s, cs, &pushed) != 0) {
                        break;
                    }
                } while (all && pushed < c->n_wp);
            }
        }
        /* The planning context's step first (planner.h T2), not measured as
         * the tick's: pb_tick only evaluates (T1). */
        (void)pb_service(&g_planner);
        const int starts = !g_planner.active && g_planner.wp_n != g_planner.ho.done;
        const uint32_t plans0 = g_planner.plans_total;
        const uint32_t free0 = pb_free_slots(&g_planner);
        pb_setpoint_t sp;
        const int dump = s->mode == SUITE_MEASURE && s->next_t < g_n_cand_t &&
                         g_cand_t[s->next_t].idx == s->tick_idx;
        double ns = 0.0;
        SUITE_CALL(s, rc, pb_tick(&g_planner, &sp), dump, "t", s->tick_idx, ns);
        s->next_t += dump;
        if (rc < 0) {
            fprintf(stderr, "bench_core: suite case %ld: pb_tick failed: %d\n", cs, rc);
            return -1;
        }
        local++;
        s->plans_in_ticks += (long)(g_planner.plans_total - plans0); /* 0: T1 */
        if (s->mode == SUITE_LIST) {
            const char *why = g_planner.plans_total != plans0 ? "plans"
                              : starts                       ? "starts a segment"
                              : pb_free_slots(&g_planner) > free0 ? "ends a segment"
                                                                 : NULL;
            if (why != NULL) {
                add_cand(g_cand_t, &g_n_cand_t, g_why_t, s->tick_idx, cs, local, ns, why);
            } else {
                other_tick(s, cs, local, ns);
            }
        }
        s->tick_idx++;
        if (rc == PB_FINISHED) {
            return 0;
        }
        if (local > 50000000L) {
            fprintf(stderr, "bench_core: suite case %ld does not finish\n", cs);
            return -1;
        }
    }
}

static int cmp_call(const void *a, const void *b)
{
    const long x = ((const suite_call_t *)a)->idx, y = ((const suite_call_t *)b)->idx;
    return (x > y) - (x < y);
}

static int suite_main(long cases, long seed, int mode, const char *path)
{
    suite_t s;
    memset(&s, 0, sizeof s);
    s.mode = mode;
    s.sched = (uint64_t)seed * 0xD1B54A32D192ED03ULL + 7u;
    s.pick = (uint64_t)seed * 0x2545F4914F6CDD1DULL + 3u;
    if (mode == SUITE_MEASURE) {
        FILE *f = fopen(path, "r");
        if (f == NULL) {
            perror(path);
            return 1;
        }
        char kind;
        long idx, cs, local;
        while (fscanf(f, " %c %ld %ld %ld%*[^\n]", &kind, &idx, &cs, &local) == 4) {
            if (kind == 't') {
                add_cand(g_cand_t, &g_n_cand_t, NULL, idx, cs, local, 0.0, NULL);
            } else if (kind == 'p') {
                add_cand(g_cand_p, &g_n_cand_p, NULL, idx, cs, local, 0.0, NULL);
            }
        }
        fclose(f);
        qsort(g_cand_t, (size_t)g_n_cand_t, sizeof g_cand_t[0], cmp_call);
        qsort(g_cand_p, (size_t)g_n_cand_p, sizeof g_cand_p[0], cmp_call);
        /* The requests' own cost: a dump of nothing, subtracted by bench.py. */
        CALLGRIND_ZERO_STATS;
        CALLGRIND_DUMP_STATS_AT("c 0");
    }
    uint64_t rng = (uint64_t)seed * 0x9E3779B97F4A7C15ULL + 1u; /* as test_property.c */
    for (long i = 0; i < cases; i++) {
        pbt_random_case(&rng, &g_suite_case, SUITE_MAX_WP);
        if (suite_case(&s, i) != 0) {
            return 1;
        }
    }
    if (mode == SUITE_LIST) {
        FILE *f = fopen(path, "w");
        if (f == NULL) {
            perror(path);
            return 1;
        }
        /* kind, call number, case, call within the case (tick or waypoint), why, ns */
        for (long i = 0; i < g_n_cand_p; i++) {
            fprintf(f, "p %ld %ld %ld push %.0f\n", g_cand_p[i].idx, g_cand_p[i].cs, g_cand_p[i].local,
                    g_cand_p[i].ns);
        }
        for (long i = 0; i < g_n_cand_t; i++) {
            fprintf(f, "t %ld %ld %ld %s %.0f\n", g_cand_t[i].idx, g_cand_t[i].cs, g_cand_t[i].local,
                    g_why_t[i], g_cand_t[i].ns);
        }
        for (long i = 0; i < g_n_top; i++) {
            fprintf(f, "t %ld %ld %ld slowest-natively %.0f\n", g_top[i].idx, g_top[i].cs,
                    g_top[i].local, g_top[i].ns);
        }
        for (long i = 0; i < g_n_sample; i++) {
            fprintf(f, "t %ld %ld %ld random %.0f\n", g_sample[i].idx, g_sample[i].cs,
                    g_sample[i].local, g_sample[i].ns);
        }
        fclose(f);
    }
    printf("suite_cases: %ld\n", cases);
    printf("suite_seed: %ld\n", seed);
    printf("suite_tick_calls: %ld\n", s.tick_idx);
    printf("suite_push_calls: %ld\n", s.push_idx);
    printf("suite_plans_in_ticks: %ld\n", s.plans_in_ticks);
    if (mode == SUITE_LIST) {
        printf("suite_candidates: %ld ticks, %ld pushes\n",
               g_n_cand_t + g_n_top + g_n_sample, g_n_cand_p);
    }
    if (mode == SUITE_MEASURE) {
        printf("suite_dumped: %ld ticks, %ld pushes\n", s.next_t, s.next_p);
    }
    return 0;
}

/* ---- one random path (--path) ----------------------------------------------
 * The paper's configuration (pb_config_default) and N waypoints: each joint
 * steps uniformly in [-20, 20] deg, holds (20 %) and every few waypoints a
 * small step of under 1 deg among them, so via speeds, dips, humps and the
 * R4 end-speed search all occur. Pushed whenever a slot is free, ticked to
 * PB_FINISHED. */
static int path_main(long n, long seed)
{
    pb_config_t cfg;
    pb_real_t q[PB_JOINTS];
    uint64_t rng = (uint64_t)seed * 0x9E3779B97F4A7C15ULL + 11u;
    pb_config_default(&cfg);
    for (int j = 0; j < PB_JOINTS; j++) {
        q[j] = (pb_real_t)0;
    }
    if (pb_init(&g_planner, &cfg, q) != PB_OK) {
        return 1;
    }
    long pushed = 0;
    unsigned long ticks = 0;
    int rc = PB_RUNNING;
    while (rc != PB_FINISHED) {
        while (pushed < n && pb_free_slots(&g_planner) > 0u) {
            pb_waypoint_t wp;
            for (int j = 0; j < PB_JOINTS; j++) {
                const uint64_t r = pbt_rand(&rng) % 10u;
                const double step = (r < 2u)   ? 0.0
                                    : (r < 3u) ? pbt_uniform(&rng, -1.0, 1.0)
                                               : pbt_uniform(&rng, -20.0, 20.0);
                q[j] = (pb_real_t)((double)q[j] + step);
                wp.q_deg[j] = q[j];
            }
            wp.speed_deg_s = (pb_real_t)0;
            wp.tag = 0u;
            if ((rc = pb_push(&g_planner, &wp)) != PB_OK) {
                fprintf(stderr, "bench_core: --path: pb_push(%ld) failed: %d\n", pushed + 1, rc);
                return 1;
            }
            g_push_calls++;
            if (++pushed == n && pb_end_stream(&g_planner) != PB_OK) {
                return 1;
            }
        }
        pb_setpoint_t sp;
        rc = pb_step(&g_planner, &sp);
        g_tick_calls++;
        if (rc < 0 || ++ticks > BENCH_MAX_TICKS) {
            fprintf(stderr, "bench_core: --path: pb_tick failed: %d\n", rc);
            return 1;
        }
    }
    printf("path_waypoints: %ld\n", n);
    printf("path_seed: %ld\n", seed);
    printf("path_time_s: %.6f\n", (double)ticks / (double)cfg.rate_hz);
    printf("push_calls_total: %lu\n", g_push_calls);
    printf("tick_calls_total: %lu\n", g_tick_calls);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 4 && strcmp(argv[1], "--path") == 0) {
        const long n = strtol(argv[2], NULL, 10), seed = strtol(argv[3], NULL, 10);
        if (n < 1 || n > 100000 || seed < 0) {
            fprintf(stderr, "%s: --path N SEED: 1 <= N <= 100000, SEED >= 0\n", argv[0]);
            return 2;
        }
        return path_main(n, seed);
    }
    if (argc >= 4 && strcmp(argv[1], "--suite") == 0) {
        const long cases = strtol(argv[2], NULL, 10), seed = strtol(argv[3], NULL, 10);
        int mode = SUITE_RUN;
        if (argc == 6 && strcmp(argv[4], "--list") == 0) {
            mode = SUITE_LIST;
        } else if (argc == 6 && strcmp(argv[4], "--measure") == 0) {
            mode = SUITE_MEASURE;
        } else if (argc != 4) {
            fprintf(stderr, "usage: %s --suite CASES SEED [--list FILE | --measure FILE]\n", argv[0]);
            return 2;
        }
        if (cases < 1 || seed < 0) {
            fprintf(stderr, "%s: --suite: CASES >= 1, SEED >= 0\n", argv[0]);
            return 2;
        }
        return suite_main(cases, seed, mode, argc == 6 ? argv[5] : NULL);
    }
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
