/// QEMU test image of the parablend core (tests/qemu, docs/qemu.md).
///
/// Plans every case of tests/vectors/cases.csv and tests/qemu/cases.csv
/// (compiled in as C arrays by tests/qemu/gen_vectors.py) the way build/host/parablend-plan does (one
/// row for the start at t = 0, pb_push as pb_free_slots() allows, ticking
/// while the ring is full, pb_end_stream, pb_tick until PB_FINISHED) and
/// prints, through semihosting (newlib's rdimon), per case:
///
///     case,NAME,RATE_HZ,EXPECTED_TICKS
///     TICK,Q1..Q4,V1..V4,A1..A4     one row per setpoint, tick 0 first
///     wp,TICK                       after the row of a tick that completed a
///                                   segment (pb_free_slots() went up)
///     end,NAME,STATUS,TICKS
///
/// with every real as the 8 hex digits of its IEEE-754 single bit pattern,
/// so nothing is lost to decimal formatting; finally done,CASES.
/// tests/qemu/run_qemu.py compares the rows with the host double build.
///
/// With the semihosting argument "bench" (run under QEMU's -icount shift=0,
/// one instruction per virtual nanosecond), it instead counts the MPS2 FPGAIO
/// cycle counter (25 MHz of virtual time: one count per 40 instructions)
/// around the planner's calls and prints
///
///     calib,INSTRUCTIONS,COUNTS             a loop of known length
///     bench,NAME,PUSHES,PUSH_COUNTS,END_COUNTS,TICKS,TICK_COUNTS,STUB_COUNTS,
///           MAX_TICK_COUNTS,MAX_PUSH_COUNTS,PLAN_SERVICES,PLAN_SERVICE_COUNTS,
///           MAX_SERVICE_COUNTS
///
/// TICK_COUNTS is the loop of pb_step (pb_service + pb_tick, one context),
/// STUB_COUNTS the same loop around a stub; MAX_TICK_COUNTS the largest
/// pb_tick alone (the tick context, planner.h T1). Since issue 13 the pushes
/// plan only the next segment (T2) and pb_service the rest: PLAN_SERVICES is
/// how many pb_service calls planned (plans_total changed), PLAN_SERVICE_COUNTS
/// their counts (each call timed on its own), MAX_SERVICE_COUNTS the largest
/// pb_service.
///     stack,BYTES                           deepest stack below bench()'s frame
///                                           (bench_case and the planner calls)
///
/// The planner is static (caller-owned, as on the firmware). stdio's buffers
/// come from rdimon's heap: that heap is the harness's, the core has none.
#include <stdio.h>
#include <string.h>

#include "parablend/planner.h"
#include "pbq_harness.h"
#include "pbq_vectors.h"

typedef char pbq_real_is_32_bits[(sizeof(pb_real_t) == 4u) ? 1 : -1];

/// MPS2 FPGAIO COUNTER: counts the 25 MHz system clock (QEMU: virtual time).
#define PBQ_CYCLES (*(volatile const uint32_t *)0x40028018u)
/// Ticks after which a case is given up (the longest case has ~78,000).
#define PBQ_MAX_TICKS 2000000u

static pb_planner_t g_planner;

static void config_of(const pbq_case_t *c, pb_config_t *cfg)
{
    pb_config_default(cfg);
    for (int j = 0; j < PB_JOINTS; j++) {
        cfg->vmax_deg_s[j] = c->vmax[j];
        cfg->amax_deg_s2[j] = c->amax[j];
        cfg->jmax_deg_s3[j] = c->jmax[j];
    }
    cfg->ratio = c->ratio;
    cfg->rate_hz = c->rate_hz;
}

static pb_waypoint_t waypoint_of(const pbq_wp_t *w)
{
    pb_waypoint_t wp;
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = w->q_deg[j];
    }
    wp.speed_deg_s = w->speed_deg_s;
    wp.tag = 0u;
    return wp;
}

static int tick_out(const char *name, int *status, uint32_t *ticks)
{
    pb_setpoint_t sp;
    const uint32_t free_before = pb_free_slots(&g_planner);
    const int rc = pb_step(&g_planner, &sp);
    if (rc < 0) {
        printf("error,%s,pb_tick,%d\n", name, rc);
        return -1;
    }
    *status = rc;
    (*ticks)++;
    pbq_put_row(sp.tick, sp.q_deg, sp.v_deg_s, sp.a_deg_s2);
    if (pb_free_slots(&g_planner) > free_before) {
        printf("wp,%lu\n", (unsigned long)sp.tick); /* a segment ended: its waypoint */
    }
    return 0;
}

static int plan_case(const pbq_case_t *c)
{
    pb_config_t cfg;
    config_of(c, &cfg);
    printf("case,%s,%lu,%lu\n", c->name, (unsigned long)c->rate_hz,
           (unsigned long)c->expected_ticks);
    int rc = pb_init(&g_planner, &cfg, c->wp[0].q_deg);
    if (rc != PB_OK) {
        printf("error,%s,pb_init,%d\n", c->name, rc);
        return -1;
    }
    const pb_real_t zero[PB_JOINTS] = {PB_R(0.0)};
    pbq_put_row(0u, c->wp[0].q_deg, zero, zero);
    int status = PB_RUNNING;
    uint32_t ticks = 0u;
    for (uint32_t i = 1u; i < c->n_wp; i++) {
        while (pb_free_slots(&g_planner) == 0u) {
            if (tick_out(c->name, &status, &ticks) != 0) {
                return -1;
            }
        }
        const pb_waypoint_t wp = waypoint_of(&c->wp[i]);
        rc = pb_push(&g_planner, &wp);
        if (rc != PB_OK) {
            printf("error,%s,pb_push,%d\n", c->name, rc);
            return -1;
        }
    }
    rc = pb_end_stream(&g_planner);
    if (rc != PB_OK) {
        printf("error,%s,pb_end_stream,%d\n", c->name, rc);
        return -1;
    }
    while (c->n_wp > 1u && status != PB_FINISHED) {
        if (ticks >= PBQ_MAX_TICKS) {
            printf("error,%s,no end after %lu ticks,0\n", c->name, (unsigned long)ticks);
            return -1;
        }
        if (tick_out(c->name, &status, &ticks) != 0) {
            return -1;
        }
    }
    printf("end,%s,%d,%lu\n", c->name, status, (unsigned long)ticks);
    return 0;
}

/* ---- bench ------------------------------------------------------------- */

/// startup.S: 2 n instructions (subs, bne), then the return.
void pbq_calib_loop(uint32_t n);
/// startup.S: returns PB_RUNNING in 2 instructions (movs, bx): the stand-in
/// for pb_tick that measures the tick loop's own instructions.
int pbq_stub_tick(pb_planner_t *p, pb_setpoint_t *out);

typedef int (*pbq_tick_fn)(pb_planner_t *p, pb_setpoint_t *out);

/// Counts while calling fn up to `limit` times or until PB_FINISHED. Kept
/// out of line and unspecialised (noipa), so pb_step and the stub run
/// through the very same loop.
static __attribute__((noipa)) uint32_t tick_loop(pbq_tick_fn fn, uint32_t limit,
                                                 uint32_t *ticks, int *status)
{
    pb_setpoint_t sp;
    uint32_t n = 0u;
    int st = PB_RUNNING;
    const uint32_t t0 = PBQ_CYCLES;
    while (st != PB_FINISHED && n < limit) {
        st = fn(&g_planner, &sp);
        n++;
        if (st < 0) {
            break;
        }
    }
    const uint32_t d = PBQ_CYCLES - t0;
    *ticks = n;
    *status = st;
    return d;
}

typedef struct {
    uint32_t pushes, push_counts, end_counts, ticks, tick_counts, stub_counts, max_tick_counts;
    uint32_t max_push_counts, plan_services, plan_service_counts, max_service_counts;
} bench_t;

/// One case: pushes and pb_end_stream timed one by one, the pb_step loop as
/// a whole (per_tick = 0; then the same loop around the stub, as often) or
/// every pb_service and pb_tick on its own (per_tick = 1): the largest of
/// each, and the sum over the pb_service calls that plan.
static int bench_case(const pbq_case_t *c, int per_tick, bench_t *b)
{
    pb_config_t cfg;
    pb_setpoint_t sp;
    config_of(c, &cfg);
    memset(b, 0, sizeof *b);
    if (pb_init(&g_planner, &cfg, c->wp[0].q_deg) != PB_OK) {
        return -1;
    }
    int status = PB_RUNNING;
    for (uint32_t i = 1u; i < c->n_wp; i++) {
        while (pb_free_slots(&g_planner) == 0u) { /* not timed (no case fills the ring) */
            status = pb_step(&g_planner, &sp);
            if (status < 0) {
                return -1;
            }
        }
        const pb_waypoint_t wp = waypoint_of(&c->wp[i]);
        const uint32_t t0 = PBQ_CYCLES;
        const int rc = pb_push(&g_planner, &wp);
        const uint32_t d = PBQ_CYCLES - t0;
        b->push_counts += d;
        b->max_push_counts = d > b->max_push_counts ? d : b->max_push_counts;
        b->pushes++;
        if (rc != PB_OK) {
            return -1;
        }
    }
    uint32_t t0 = PBQ_CYCLES;
    if (pb_end_stream(&g_planner) != PB_OK) {
        return -1;
    }
    b->end_counts = PBQ_CYCLES - t0;
    if (c->n_wp < 2u) {
        return 0;
    }
    if (per_tick) {
        while (status != PB_FINISHED && b->ticks < PBQ_MAX_TICKS) {
            /* The planning context's step, timed apart from the tick's (T1). */
            const uint32_t plans0 = g_planner.plans_total;
            t0 = PBQ_CYCLES;
            (void)pb_service(&g_planner);
            const uint32_t ds = PBQ_CYCLES - t0;
            b->max_service_counts = ds > b->max_service_counts ? ds : b->max_service_counts;
            if (g_planner.plans_total != plans0) {
                b->plan_services++;
                b->plan_service_counts += ds;
            }
            t0 = PBQ_CYCLES;
            status = pb_tick(&g_planner, &sp);
            const uint32_t d = PBQ_CYCLES - t0;
            b->max_tick_counts = d > b->max_tick_counts ? d : b->max_tick_counts;
            b->ticks++;
            if (status < 0) {
                return -1;
            }
        }
    } else {
        /* pb_step: the planning side's pb_service and pb_tick, one context. */
        b->tick_counts = tick_loop(pb_step, PBQ_MAX_TICKS, &b->ticks, &status);
        uint32_t stub_ticks = 0u;
        int stub_status = 0;
        b->stub_counts = tick_loop(pbq_stub_tick, b->ticks, &stub_ticks, &stub_status);
        if (stub_ticks != b->ticks) {
            return -1;
        }
    }
    return status == PB_FINISHED ? 0 : -1;
}

static int bench(void)
{
    uint32_t t0 = PBQ_CYCLES;
    pbq_calib_loop(1000000u);
    printf("calib,%lu,%lu\n", 2000000ul, (unsigned long)(PBQ_CYCLES - t0));
    volatile uint32_t here = 0u; /* in this frame: the planner calls are below it */
    const uintptr_t top = (uintptr_t)&here;
    uintptr_t low = top;
    pbq_stack_paint();
    int rc = 0;
    for (unsigned i = 0u; i < pbq_case_count; i++) {
        const pbq_case_t *c = &pbq_cases[i];
        bench_t whole, each;
        if (bench_case(c, 0, &whole) != 0 || bench_case(c, 1, &each) != 0) {
            printf("error,%s,bench,0\n", c->name);
            rc = 1;
            continue;
        }
        const uintptr_t l = pbq_stack_low();
        low = l < low ? l : low;
        printf("bench,%s,%lu,%lu,%lu,%lu,%lu,%lu,%lu,%lu,%lu,%lu,%lu\n", c->name,
               (unsigned long)whole.pushes, (unsigned long)whole.push_counts,
               (unsigned long)whole.end_counts, (unsigned long)whole.ticks,
               (unsigned long)whole.tick_counts, (unsigned long)whole.stub_counts,
               (unsigned long)each.max_tick_counts, (unsigned long)whole.max_push_counts,
               (unsigned long)each.plan_services, (unsigned long)each.plan_service_counts,
               (unsigned long)each.max_service_counts);
        pbq_stack_paint();
    }
    printf("stack,%lu\n", (unsigned long)(top - low));
    return rc;
}

int main(void)
{
    char cmd[128];
    (void)pbq_cmdline(cmd, sizeof cmd);
    if (strstr(cmd, "bench") != NULL) {
        return bench();
    }
    static char outbuf[4096];
    setvbuf(stdout, outbuf, _IOFBF, sizeof outbuf);
    int rc = 0;
    for (unsigned i = 0u; i < pbq_case_count; i++) {
        if (plan_case(&pbq_cases[i]) != 0) {
            rc = 1;
        }
    }
    printf("done,%u\n", pbq_case_count);
    fflush(stdout);
    return rc;
}
