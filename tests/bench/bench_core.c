/*
 * bench_core: host benchmark of the parablend planner.
 *
 * Plans the paper's benchmark trajectory (4 joints starting at 0 deg, 8
 * waypoints, default config) R times:
 *     pb_init, pb_push x 8, pb_end_stream, pb_step until PB_FINISHED
 * (pb_step = pb_service + pb_tick, planner.h T2: one context) and prints
 * "key: value" lines: the median over the runs of the mean time per pb_push
 * and per pb_step call (ns), the ticks per run and the time of the final
 * tick.
 *
 *     bench_core [R]        R = number of timed runs, default 200
 *     bench_core --path N SEED  one random path of N waypoints (the paper's
 *                           limits, seeded steps with holds and reversals),
 *                           pushed as the ring frees up, ticked to the end;
 *                           prints the same *_calls_total lines (tools/bench.py)
 *     bench_core [R] --planning, bench_core --path N SEED --planning
 *                           the same, for callgrind --collect-atstart=no:
 *                           only the calls that plan are collected (see
 *                           "the planning calls alone" below)
 *     bench_core --suite CASES SEED [--list FILE | --measure FILE]
 *                           the worst single call over the random suite
 *                           (see "worst single call" below; tools/bench.py)
 *
 * pb_push, pb_service, pb_end_stream and pb_tick live in the core library
 * (another translation unit, no LTO; pb_step calls pb_service and pb_tick,
 * not inlined), so they are real calls here; tools/bench.py counts their
 * instructions with callgrind --toggle-collect. The *_calls_total lines count
 * every call this process makes (warm-up run included) for that purpose, and
 * waypoints_total the waypoints accepted: since issue 13 pb_push plans only
 * the next segment (planner.h T2) and pb_service the rest, so the planning
 * cost per waypoint is pb_push + pb_service + pb_end_stream over it.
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

#include <valgrind/callgrind.h>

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
static unsigned long g_service_calls; /* every pb_service call (in pb_step) */
static unsigned long g_end_calls;     /* every pb_end_stream call */
static unsigned long g_waypoints;     /* waypoints accepted by pb_push */

typedef struct {
    int64_t push_ns;        /* time spent inside pb_push calls */
    int64_t tick_ns;        /* time spent inside pb_step calls (pb_service + pb_tick) */
    unsigned long pushes;   /* pb_push calls in this run */
    unsigned long ticks;    /* pb_step calls in this run (one pb_service, one pb_tick each) */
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

/* The call counts tools/bench.py divides callgrind's totals by. */
static void print_totals(void)
{
    printf("push_calls_total: %lu\n", g_push_calls);
    printf("tick_calls_total: %lu\n", g_tick_calls);
    printf("service_calls_total: %lu\n", g_service_calls);
    printf("end_calls_total: %lu\n", g_end_calls);
    printf("waypoints_total: %lu\n", g_waypoints);
}

/* ---- the planning calls alone (--planning) ---------------------------------
 * pb_step calls pb_service every tick; most calls plan nothing (the next
 * segment is ready) and only take note of the tick, so how many there are
 * per waypoint is the caller's choice. With --planning (run under callgrind
 * --collect-atstart=no) the same run is made twice: the first records which
 * pb_service calls plan (plans_total changes), the second collects only
 * around those and around every pb_push and pb_end_stream
 * (CALLGRIND_TOGGLE_COLLECT, a few instructions of the requests included).
 * The runs are deterministic; a call that plans in one and not the other is
 * counted in planning_mismatch, and the run fails. */
enum { MARK_OFF, MARK_RECORD, MARK_MEASURE };
#define BENCH_MAX_MARKS (1UL << 22)

static int g_mark_mode;
static uint8_t g_marks[BENCH_MAX_MARKS / 8u];
static unsigned long g_mark_i, g_mark_miss, g_marked_calls, g_marked_waypoints;

static int bench_push(const pb_waypoint_t *wp)
{
    const int on = g_mark_mode == MARK_MEASURE;
    if (on) {
        CALLGRIND_TOGGLE_COLLECT;
    }
    const int rc = pb_push(&g_planner, wp);
    if (on) {
        CALLGRIND_TOGGLE_COLLECT;
        g_marked_waypoints += rc == PB_OK;
    }
    return rc;
}

static int bench_end(void)
{
    const int on = g_mark_mode == MARK_MEASURE;
    if (on) {
        CALLGRIND_TOGGLE_COLLECT;
    }
    const int rc = pb_end_stream(&g_planner);
    if (on) {
        CALLGRIND_TOGGLE_COLLECT;
    }
    return rc;
}

/* pb_step, or with --planning its two calls (what pb_step does). */
static int bench_step(pb_setpoint_t *out)
{
    if (g_mark_mode == MARK_OFF) {
        return pb_step(&g_planner, out);
    }
    const unsigned long i = g_mark_i++;
    if (i >= BENCH_MAX_MARKS) {
        g_mark_miss++;
        return pb_step(&g_planner, out);
    }
    const int on = g_mark_mode == MARK_MEASURE && ((g_marks[i / 8u] >> (i % 8u)) & 1u);
    const uint32_t plans0 = g_planner.plans_total;
    if (on) {
        CALLGRIND_TOGGLE_COLLECT;
    }
    (void)pb_service(&g_planner);
    if (on) {
        CALLGRIND_TOGGLE_COLLECT;
    }
    const int planned = g_planner.plans_total != plans0;
    if (g_mark_mode == MARK_RECORD && planned) {
        g_marks[i / 8u] = (uint8_t)(g_marks[i / 8u] | (1u << (i % 8u)));
    } else if (g_mark_mode == MARK_MEASURE) {
        g_mark_miss += planned != on;
        g_marked_calls += (unsigned long)on;
    }
    return pb_tick(&g_planner, out);
}

static int print_planning(void)
{
    printf("planning_waypoints: %lu\n", g_marked_waypoints);
    printf("planning_service_calls: %lu\n", g_marked_calls);
    printf("planning_mismatch: %lu\n", g_mark_miss);
    return g_mark_miss != 0u;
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
    g_mark_i = 0u;
    rc = pb_init(&g_planner, cfg, q0);
    if (rc < 0) {
        fprintf(stderr, "bench_core: pb_init failed: %d\n", rc);
        return -1;
    }

    /* Push all waypoints. If the ring is full (PB_RING_CAP < 8), let the
     * planner take one tick and retry; that tick is timed as a tick. */
    t0 = now_ns();
    while (i < BENCH_WAYPOINTS) {
        rc = bench_push(&wps[i]);
        r->pushes++;
        if (rc == PB_ERR_FULL) {
            t1 = now_ns();
            r->push_ns += t1 - t0;
            rc = bench_step(&r->last);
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

    rc = bench_end();
    if (rc < 0) {
        fprintf(stderr, "bench_core: pb_end_stream failed: %d\n", rc);
        return -1;
    }

    /* Tick until finished. */
    {
        unsigned long n = 0, starved = 0;
        t0 = now_ns();
        do {
            rc = bench_step(&r->last);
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
    g_service_calls += r->ticks;
    g_end_calls++;
    g_waypoints += BENCH_WAYPOINTS;
    return 0;
}

/* ---- worst single call over the random suite (--suite) --------------------
 *
 *     bench_core --suite CASES SEED --list FILE      natively: run the suite,
 *         time every call, write the candidate calls
 *     bench_core --suite CASES SEED --measure FILE   under callgrind: run the
 *         same suite, and around each candidate call CALLGRIND_ZERO_STATS /
 *         CALLGRIND_DUMP_STATS_AT("K IDX", K the kind below): one dump per
 *         call, whose total is that call's instructions (plus the few of the
 *         call itself and of the two client requests)
 *     bench_core --suite CASES SEED                  the suite alone (for
 *         --toggle-collect=FUNC: the mean per call)
 *
 * Kinds: t pb_tick, p pb_push, s pb_service, e pb_end_stream, o pb_stop.
 * Since issue 13 the planning is in p, s, e and o (planner.h T1/T2), so the
 * worst single planning call is the worst of those four.
 *
 * The cases are the property test's (pbt_random_case, tests/unit/pb_testutil.c,
 * same seed = same cases as PB_PROPERTY_SEED); the host's schedule comes from
 * its own generator: half the cases push as the ring frees up (as the
 * property test does), the other half push late, in bursts, or stall, so the
 * planner starves (R5: the tick selects the to-rest variant); one case in
 * four is stopped (pb_stop) at a random tick, from a generator of its own.
 * Everything is deterministic, so call number IDX of a kind is the same call
 * in every run; the client requests are a few no-op instructions outside
 * valgrind.
 *
 * Candidates (every call cannot be dumped, millions of ticks): every pb_push,
 * pb_end_stream and pb_stop, every pb_service that plans (plans_total
 * changes; the others only take note of the tick, O(1)), every tick that
 * plans, starts or ends a segment (the only ticks that do more than evaluate
 * one piece per joint), the SUITE_TOP slowest other ticks natively
 * (clock_gettime around each call) and SUITE_SAMPLE random others. */
#include "pb_testutil.h"

#define SUITE_TOP 256
#define SUITE_SAMPLE 256
#define SUITE_MAX_CAND 200000
#define SUITE_MAX_WP 50
/* One case in SUITE_STOP_EVERY is stopped, at a tick in [1, SUITE_STOP_TICKS]. */
#define SUITE_STOP_EVERY 4u
#define SUITE_STOP_TICKS 3000u

enum { SUITE_RUN, SUITE_LIST, SUITE_MEASURE };
enum { K_TICK, K_PUSH, K_SERVICE, K_END, K_STOP, K_KINDS };
static const char k_kind_ch[K_KINDS] = {'t', 'p', 's', 'e', 'o'};

static pbt_case_t g_suite_case;

typedef struct {
    long idx;
    long cs;
    long local;
    double ns;
} suite_call_t;

/* Candidates of the --list pass, and what the --measure pass reads back. */
static suite_call_t g_cand[K_KINDS][SUITE_MAX_CAND];
static long g_n_cand[K_KINDS];
static const char *g_why[K_KINDS][SUITE_MAX_CAND];
static int g_cand_overflow; /* a candidate did not fit: the run fails */
static suite_call_t g_top[SUITE_TOP], g_sample[SUITE_SAMPLE];
static long g_n_top, g_n_sample, g_seen_other;

typedef struct {
    int mode;
    uint64_t sched;          /* the host's schedule */
    uint64_t stops;          /* which cases stop, and when (apart: the schedule stays) */
    uint64_t pick;           /* --list: the random sample (apart, so the schedule stays the same) */
    long idx[K_KINDS];       /* global call numbers, per kind */
    long next[K_KINDS];      /* --measure: next candidate (index into g_cand[kind]) */
    long plans_in_ticks;
    long plans_in_services;
    long plans_total; /* plans_total of every case at its end, summed */
} suite_t;

static void add_cand(int kind, long idx, long cs, long local, double ns, const char *w)
{
    if (g_n_cand[kind] >= SUITE_MAX_CAND) {
        g_cand_overflow = 1;
        return;
    }
    suite_call_t *c = &g_cand[kind][g_n_cand[kind]];
    c->idx = idx;
    c->cs = cs;
    c->local = local;
    c->ns = ns;
    g_why[kind][g_n_cand[kind]] = w;
    g_n_cand[kind]++;
}

/* An ordinary tick natively: keep the SUITE_TOP slowest and a reservoir sample. */
static void other_tick(suite_t *s, long cs, long local, double ns)
{
    const suite_call_t c = {s->idx[K_TICK], cs, local, ns};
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

/* --measure: is the next call of this kind a candidate? (Then it is dumped.) */
static int suite_dump(suite_t *s, int kind)
{
    const int d = s->mode == SUITE_MEASURE && s->next[kind] < g_n_cand[kind] &&
                  g_cand[kind][s->next[kind]].idx == s->idx[kind];
    s->next[kind] += d;
    return d;
}

/* One planner call of the suite, as the mode wants it: alone between
 * callgrind's zero and a dump labelled "K IDX" (dump), timed into ns
 * (SUITE_LIST), or just called. A macro, so that the call measured is the
 * planner's own, with no wrapper's instructions. */
#define SUITE_CALL(s, rc, call, kind, ns)                                                          \
    do {                                                                                           \
        if (suite_dump((s), (kind))) {                                                             \
            char label_[48];                                                                       \
            snprintf(label_, sizeof label_, "%c %ld", k_kind_ch[(kind)], (s)->idx[(kind)]);        \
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

/* A call that is always a candidate (push, end, stop): checked, listed,
 * counted. LOCAL: the waypoint (push) or the tick of the case it comes at. */
static int suite_listed(suite_t *s, int kind, long cs, long local, double ns, int rc)
{
    static const char *const names[K_KINDS] = {"tick", "push", "service", "end", "stop"};
    if (rc != PB_OK) {
        fprintf(stderr, "bench_core: suite case %ld: %s (%ld) failed: %d\n", cs, names[kind],
                local, rc);
        return -1;
    }
    if (s->mode == SUITE_LIST) {
        add_cand(kind, s->idx[kind], cs, local, ns, names[kind]);
    }
    s->idx[kind]++;
    return 0;
}

static int suite_end(suite_t *s, long cs, long local)
{
    int rc;
    double ns = 0.0;
    SUITE_CALL(s, rc, pb_end_stream(&g_planner), K_END, ns);
    return suite_listed(s, K_END, cs, local, ns, rc);
}

static int suite_push(suite_t *s, long cs, long local, int *pushed)
{
    const pbt_case_t *c = &g_suite_case;
    pb_waypoint_t wp;
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = c->wp[*pushed][j];
    }
    wp.speed_deg_s = c->speed[*pushed];
    wp.tag = (uint32_t)*pushed;
    int rc;
    double ns = 0.0;
    SUITE_CALL(s, rc, pb_push(&g_planner, &wp), K_PUSH, ns);
    if (suite_listed(s, K_PUSH, cs, *pushed, ns, rc) != 0) {
        return -1;
    }
    (*pushed)++;
    return *pushed == c->n_wp ? suite_end(s, cs, local) : 0;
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
    const long stop_at = pbt_rand(&s->stops) % SUITE_STOP_EVERY == 0u
                             ? 1 + (long)(pbt_rand(&s->stops) % SUITE_STOP_TICKS)
                             : -1;
    int pushed = 1, stopped = 0;
    long stall = 0, local = 0;
    if (c->n_wp == 1 && suite_end(s, cs, local) != 0) {
        return -1;
    }
    for (;;) {
        if (local == stop_at) {
            double ns = 0.0;
            SUITE_CALL(s, rc, pb_stop(&g_planner), K_STOP, ns);
            if (suite_listed(s, K_STOP, cs, local, ns, rc) != 0) {
                return -1;
            }
            stopped = 1; /* the stream has ended: no more pushes */
        }
        if (stopped) {
            /* nothing to push */
        } else if (eager) {
            while (pushed < c->n_wp && pb_free_slots(&g_planner) > 0u) {
                if (suite_push(s, cs, local, &pushed) != 0) {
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
                    if (pb_free_slots(&g_planner) == 0u ||
                        suite_push(s, cs, local, &pushed) != 0) {
                        break;
                    }
                } while (all && pushed < c->n_wp);
            }
        }
        /* The planning context's step first (planner.h T2), measured on its
         * own when it plans: pb_tick only evaluates (T1). */
        double ns = 0.0;
        uint32_t plans0 = g_planner.plans_total;
        SUITE_CALL(s, rc, pb_service(&g_planner), K_SERVICE, ns);
        (void)rc; /* a failed lookahead plan is the tick's error when due */
        s->plans_in_services += (long)(g_planner.plans_total - plans0);
        if (s->mode == SUITE_LIST && g_planner.plans_total != plans0) {
            add_cand(K_SERVICE, s->idx[K_SERVICE], cs, local + 1, ns, "plans");
        }
        s->idx[K_SERVICE]++;
        const int starts = !g_planner.active && g_planner.wp_n != g_planner.ho.done;
        plans0 = g_planner.plans_total;
        const uint32_t free0 = pb_free_slots(&g_planner);
        pb_setpoint_t sp;
        SUITE_CALL(s, rc, pb_tick(&g_planner, &sp), K_TICK, ns);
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
                add_cand(K_TICK, s->idx[K_TICK], cs, local, ns, why);
            } else {
                other_tick(s, cs, local, ns);
            }
        }
        s->idx[K_TICK]++;
        if (rc == PB_FINISHED) {
            s->plans_total += (long)g_planner.plans_total;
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
    s.stops = (uint64_t)seed * 0xA0761D6478BD642FULL + 5u;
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
            const char *k = memchr(k_kind_ch, kind, sizeof k_kind_ch);
            if (k != NULL) {
                add_cand((int)(k - k_kind_ch), idx, cs, local, 0.0, NULL);
            }
        }
        fclose(f);
        for (int k = 0; k < K_KINDS; k++) {
            qsort(g_cand[k], (size_t)g_n_cand[k], sizeof g_cand[k][0], cmp_call);
            /* A tick listed twice (slowest and sampled) once: a duplicate
             * would stop suite_dump's walk through the sorted list there. */
            long n = 0;
            for (long i = 0; i < g_n_cand[k]; i++) {
                if (n == 0 || g_cand[k][i].idx != g_cand[k][n - 1].idx) {
                    g_cand[k][n++] = g_cand[k][i];
                }
            }
            g_n_cand[k] = n;
        }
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
    if (g_cand_overflow) {
        fprintf(stderr, "bench_core: more than %d candidates of a kind\n", SUITE_MAX_CAND);
        return 1;
    }
    if (mode == SUITE_LIST) {
        FILE *f = fopen(path, "w");
        if (f == NULL) {
            perror(path);
            return 1;
        }
        /* kind, call number, case, call within the case (tick or waypoint), why, ns */
        for (int k = 0; k < K_KINDS; k++) {
            for (long i = 0; i < g_n_cand[k]; i++) {
                const suite_call_t *c = &g_cand[k][i];
                fprintf(f, "%c %ld %ld %ld %s %.0f\n", k_kind_ch[k], c->idx, c->cs, c->local,
                        g_why[k][i], c->ns);
            }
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
    printf("suite_tick_calls: %ld\n", s.idx[K_TICK]);
    printf("suite_push_calls: %ld\n", s.idx[K_PUSH]);
    printf("suite_service_calls: %ld\n", s.idx[K_SERVICE]);
    printf("suite_end_calls: %ld\n", s.idx[K_END]);
    printf("suite_stop_calls: %ld\n", s.idx[K_STOP]);
    printf("suite_plans_in_ticks: %ld\n", s.plans_in_ticks);
    printf("suite_plans_in_services: %ld\n", s.plans_in_services);
    printf("suite_plans_total: %ld\n", s.plans_total);
    if (mode == SUITE_LIST) {
        printf("suite_candidates: %ld ticks, %ld pushes, %ld services\n",
               g_n_cand[K_TICK] + g_n_top + g_n_sample, g_n_cand[K_PUSH], g_n_cand[K_SERVICE]);
    }
    if (mode == SUITE_MEASURE) {
        printf("suite_dumped: %ld ticks, %ld pushes, %ld services, %ld ends, %ld stops\n",
               s.next[K_TICK], s.next[K_PUSH], s.next[K_SERVICE], s.next[K_END], s.next[K_STOP]);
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
    g_mark_i = 0u;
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
            if ((rc = bench_push(&wp)) != PB_OK) {
                fprintf(stderr, "bench_core: --path: pb_push(%ld) failed: %d\n", pushed + 1, rc);
                return 1;
            }
            g_push_calls++;
            g_waypoints++;
            if (++pushed == n) {
                g_end_calls++;
                if (bench_end() != PB_OK) {
                    return 1;
                }
            }
        }
        pb_setpoint_t sp;
        rc = bench_step(&sp);
        g_tick_calls++;
        g_service_calls++;
        if (rc < 0 || ++ticks > BENCH_MAX_TICKS) {
            fprintf(stderr, "bench_core: --path: pb_tick failed: %d\n", rc);
            return 1;
        }
    }
    printf("path_waypoints: %ld\n", n);
    printf("path_seed: %ld\n", seed);
    printf("path_time_s: %.6f\n", (double)ticks / (double)cfg.rate_hz);
    print_totals();
    return 0;
}

int main(int argc, char **argv)
{
    const int planning = argc >= 3 && strcmp(argv[argc - 1], "--planning") == 0;
    argc -= planning;
    if (argc == 4 && strcmp(argv[1], "--path") == 0) {
        const long n = strtol(argv[2], NULL, 10), seed = strtol(argv[3], NULL, 10);
        if (n < 1 || n > 100000 || seed < 0) {
            fprintf(stderr, "%s: --path N SEED: 1 <= N <= 100000, SEED >= 0\n", argv[0]);
            return 2;
        }
        if (!planning) {
            return path_main(n, seed);
        }
        g_mark_mode = MARK_RECORD;
        if (path_main(n, seed) != 0) {
            return 1;
        }
        g_mark_mode = MARK_MEASURE;
        return path_main(n, seed) != 0 || print_planning() != 0;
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

    /* Warm-up run (caches, page faults); also the reference result, and
     * with --planning the run that records which pb_service calls plan. */
    g_mark_mode = planning ? MARK_RECORD : MARK_OFF;
    if (run_once(&cfg, q0, wps, &first) != 0) {
        return 1;
    }
    g_mark_mode = planning ? MARK_MEASURE : MARK_OFF;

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
    print_totals();
    printf("push_ns_median: %.1f\n", median(g_push_ns, (size_t)runs));
    printf("step_ns_median: %.1f\n", median(g_tick_ns, (size_t)runs));
    return planning ? print_planning() : 0;
}
