/// libFuzzer harness: the planner (firmware/core, parablend/planner.h) fed
/// arbitrary configurations and waypoint streams. The input is a small
/// program: a configuration (raw doubles, or bytes mapped onto the valid
/// ranges), a start, then operations: push a waypoint (relative steps or raw
/// doubles), end the stream, tick N times, re-init. Checked on every call:
///  - no crash / UB (ASan, UBSan), no PB_ERR_INTERNAL ("a bug");
///  - every setpoint finite, |v| <= vmax (1 + tol), |a| <= amax (1 + tol)
///    (tol as in tests/unit/pb_testutil.c), ticks consecutive;
///  - continuity: |dq| <= vmax dt (1 + eps), |dv| <= amax dt (1 + eps), plus
///    the rounding of the positions themselves;
///  - every accepted waypoint is reached on a tick (the tick that frees its
///    slot outputs it exactly), in order, at rest when STARVED/FINISHED, and
///    a finished stream has reached all of them;
///  - refusals: the documented code, and nothing changes;
///  - bounded work: a pb_tick plans at most one segment, pb_push and
///    pb_end_stream at most two, and no call takes more than
///    fz_call_budget_s() (wall clock, generous: a hang detector per call).
#include "fuzz_common.h"

#include <float.h>
#include <math.h>

#include "parablend/planner.h"

#ifdef PB_REAL_FLOAT
#define TOL_LIM 1e-5
#define TOL_ABS 1e-6
#define TOL_WP 1e-3
#else
#define TOL_LIM 1e-12
#define TOL_ABS 1e-13
#define TOL_WP 0.0
#endif

/* Ticks one input may run in all: keeps one execution in the milliseconds. */
#define TICK_BUDGET 10000L

static pb_planner_t pl;
static pb_config_t cfg;
static pb_real_t fifo[PB_RING_CAP][PB_JOINTS]; /* accepted, not yet reached, oldest first */
static uint32_t fifo_head, fifo_n;
static pb_real_t last_reached[PB_JOINTS]; /* the last waypoint reached (q0 at first) */
static pb_real_t last_pushed[PB_JOINTS];
static pb_setpoint_t prev;
static int inited, stuck;
static long ticks_left;

/* FUZZ_TRACE=1: every call on stderr, with every value to 17 digits, to
 * turn a crash input into a unit test. */
static int tracing(void)
{
    static int t = -1;
    if (t < 0) {
        t = getenv("FUZZ_TRACE") != NULL;
    }
    return t;
}

static void trace_reals(const char *what, const pb_real_t *x, int n)
{
    fprintf(stderr, "%s", what);
    for (int j = 0; j < n; j++) {
        fprintf(stderr, " %.17g", (double)x[j]);
    }
    fprintf(stderr, "\n");
}

static void read_config(fz_in_t *in, pb_config_t *c)
{
    const uint8_t mode = fz_u8(in);
    pb_config_default(c);
    if (mode & 1u) { /* raw: anything, mostly refused by pb_config_check */
        for (int j = 0; j < PB_JOINTS; j++) {
            c->vmax_deg_s[j] = (pb_real_t)fz_raw_double(in);
            c->amax_deg_s2[j] = (pb_real_t)fz_raw_double(in);
            c->jmax_deg_s3[j] = (pb_real_t)fz_raw_double(in);
        }
        c->ratio = (pb_real_t)fz_raw_double(in);
        c->rate_hz = fz_u32(in);
        c->min_ramp_ticks = fz_u32(in);
        return;
    }
    static const uint32_t rates[8] = {50u, 100u, 250u, 500u, 1000u, 2000u, 5000u, 20000u};
    for (int j = 0; j < PB_JOINTS; j++) {
        c->vmax_deg_s[j] = (pb_real_t)fz_log_range(in, 1e-2, 1e5);
        c->amax_deg_s2[j] = (pb_real_t)fz_log_range(in, 1e-2, 1e7);
        const uint8_t jb = fz_u8(in);
        c->jmax_deg_s3[j] = jb < 96u ? PB_R(0.0) : (pb_real_t)(1e-2 * pow(1e12, (double)(jb - 96u) / 159.0));
    }
    c->ratio = (pb_real_t)(0.99 * (double)fz_u8(in) / 255.0);
    const uint8_t rb = fz_u8(in);
    c->rate_hz = (rb & 0x80u) ? 50u + (uint32_t)fz_u16(in) % 19951u : rates[rb & 7u];
    const uint8_t mb = fz_u8(in);
    c->min_ramp_ticks = (mb & 0x80u) ? (uint32_t)fz_u16(in) % 1001u : (uint32_t)(mb % 9u);
}

/* Waypoints the planner holds (pushed and not yet reached). */
static uint32_t held(const pb_planner_t *p)
{
    return p->wp_n - p->ho.done;
}

/* What a failed tick must leave alone: the tick's own state (planner.h T1;
 * the pb_service of pb_step before it may have published a failure). */
static int tick_same(const pb_planner_t *a, const pb_planner_t *b)
{
    return a->tick == b->tick && a->seg_tick == b->seg_tick && a->active == b->active &&
           a->ho.started == b->ho.started && a->ho.done == b->ho.done &&
           memcmp(a->pos_deg, b->pos_deg, sizeof a->pos_deg) == 0;
}

/* What a refused call must leave alone. */
static int planner_same(const pb_planner_t *a, const pb_planner_t *b)
{
    if (memcmp(&a->cfg, &b->cfg, sizeof a->cfg) != 0 || a->wp_n != b->wp_n || a->nx != b->nx ||
        !tick_same(a, b) || a->ended != b->ended ||
        memcmp(a->plan_q_deg, b->plan_q_deg, sizeof a->plan_q_deg) != 0 ||
        memcmp(a->plan_v_deg_s, b->plan_v_deg_s, sizeof a->plan_v_deg_s) != 0 ||
        memcmp((const void *)a->ho.var_tag, (const void *)b->ho.var_tag, sizeof a->ho.var_tag) != 0) {
        return 0;
    }
    for (uint32_t i = a->ho.done; i != a->wp_n; i++) {
        const uint32_t k = i % (uint32_t)PB_RING_CAP;
        if (memcmp(&a->ring[k], &b->ring[k], sizeof a->ring[k]) != 0) {
            return 0;
        }
    }
    return 1;
}

static void do_init(fz_in_t *in, int new_cfg, int raw_q)
{
    pb_real_t q0[PB_JOINTS];
    pb_config_t c = cfg; /* cfg stays the planner's until pb_init accepts c */
    if (new_cfg) {
        read_config(in, &c);
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        q0[j] = raw_q ? (pb_real_t)fz_raw_double(in) : (pb_real_t)((double)(int16_t)fz_u16(in) * 1e-2);
    }
    const int ok_cfg = pb_config_check(&c) == PB_OK;
    int ok_q = 1;
    for (int j = 0; j < PB_JOINTS; j++) {
        ok_q = ok_q && isfinite((double)q0[j]) && PB_FABS(q0[j]) <= PB_Q_MAX_DEG;
    }
    if (tracing()) {
        trace_reals("init vmax", c.vmax_deg_s, PB_JOINTS);
        trace_reals("     amax", c.amax_deg_s2, PB_JOINTS);
        trace_reals("     jmax", c.jmax_deg_s3, PB_JOINTS);
        fprintf(stderr, "     ratio %.17g rate %u ramp %u\n", (double)c.ratio, c.rate_hz, c.min_ramp_ticks);
        trace_reals("     q0", q0, PB_JOINTS);
    }
    const int rc = pb_init(&pl, &c, q0);
    FZ_CHECK(rc == (!ok_cfg ? PB_ERR_CONFIG : !ok_q ? PB_ERR_ARG : PB_OK), "pb_init rc %d", rc);
    if (rc != PB_OK) {
        inited = 0; /* "p is then unusable" (planner.h): only a new pb_init */
        return;
    }
    cfg = c;
    inited = 1;
    stuck = 0;
    fifo_head = fifo_n = 0u;
    memset(&prev, 0, sizeof prev);
    for (int j = 0; j < PB_JOINTS; j++) {
        prev.q_deg[j] = q0[j];
        last_pushed[j] = q0[j];
        last_reached[j] = q0[j];
    }
}

/* A waypoint a leg absorbed (planner.h R7, leg.h L1) must extend the line
 * from the waypoint before the pending last one (a) through that last one
 * (b): it goes on beyond b ((x - b).(b - a) > 0, computed as such: a step
 * of 3e-11 deg after one of 0.47 gives t = 1 + 4e-21, which rounds to 1)
 * and x - a = t (b - a) in every coordinate within a tolerance far looser
 * than the core's own test. Checked here on its own terms, not with
 * pb_leg_extends. */
static int extends_line(const pb_real_t *a, const pb_real_t *b, const pb_real_t *x)
{
    double ab = 0.0, ax = 0.0, bx = 0.0, scale = 1.0;
    for (int j = 0; j < PB_JOINTS; j++) {
        ab += ((double)b[j] - (double)a[j]) * ((double)b[j] - (double)a[j]);
        ax += ((double)x[j] - (double)a[j]) * ((double)b[j] - (double)a[j]);
        bx += ((double)x[j] - (double)b[j]) * ((double)b[j] - (double)a[j]);
        scale = fmax(scale, fmax(fabs((double)a[j]), fabs((double)x[j])));
    }
    if (!(ab > 0.0)) {
        return 0;
    }
    const double t = ax / ab;
    int ok = bx > 0.0;
    for (int j = 0; j < PB_JOINTS; j++) {
        const double off = (double)x[j] - (double)a[j] - t * ((double)b[j] - (double)a[j]);
        ok = ok && fabs(off) <= 1e-4 * scale;
    }
    return ok;
}

static void do_push(const pb_waypoint_t *wp)
{
    static pb_planner_t before;
    before = pl;
    /* "NaN/Inf": the planner counts anything beyond 1e30 as not finite. */
    int bad = !(fabs((double)wp->speed_deg_s) <= 1e30) || wp->speed_deg_s < PB_R(0.0);
    for (int j = 0; j < PB_JOINTS; j++) {
        bad = bad || !isfinite((double)wp->q_deg[j]) || PB_FABS(wp->q_deg[j]) > PB_Q_MAX_DEG;
    }
    const int expect = pl.ended ? PB_ERR_STATE
                       : held(&pl) >= (uint32_t)PB_RING_CAP ? PB_ERR_FULL
                       : bad ? PB_ERR_ARG
                             : PB_OK;
    if (tracing()) {
        trace_reals("push", wp->q_deg, PB_JOINTS);
        fprintf(stderr, "     speed %.17g\n", (double)wp->speed_deg_s);
    }
    const double t0 = fz_now_s();
    const int rc = pb_push(&pl, wp);
    const double t = fz_now_s() - t0;
    FZ_CHECK(t <= fz_call_budget_s(), "pb_push took %.3f s", t);
    FZ_CHECK(rc != PB_ERR_INTERNAL, "pb_push: PB_ERR_INTERNAL");
    if (expect != PB_OK) {
        FZ_CHECK(rc == expect, "pb_push rc %d, expected %d", rc, expect);
    } else {
        FZ_CHECK(rc == PB_OK || rc == PB_ERR_RANGE, "pb_push rc %d", rc);
    }
    if (rc != PB_OK) {
        FZ_CHECK(planner_same(&before, &pl), "refused pb_push (rc %d) changed the planner", rc);
        return;
    }
    FZ_CHECK(pl.plans_total - before.plans_total <= 2u, "pb_push planned %u variants",
             pl.plans_total - before.plans_total);
    if (held(&pl) == held(&before) && fifo_n > 0u) {
        /* Absorbed into a leg (R7): the pending last waypoint moves on to
         * it, along the line from the one before. */
        const uint32_t tail = (fifo_head + fifo_n - 1u) % (uint32_t)PB_RING_CAP;
        const pb_real_t *a =
            fifo_n >= 2u ? fifo[(fifo_head + fifo_n - 2u) % (uint32_t)PB_RING_CAP] : last_reached;
        FZ_CHECK(extends_line(a, fifo[tail], wp->q_deg), "pb_push: a waypoint off the line absorbed");
        for (int j = 0; j < PB_JOINTS; j++) {
            fifo[tail][j] = wp->q_deg[j];
            last_pushed[j] = wp->q_deg[j];
        }
        return;
    }
    FZ_CHECK(held(&pl) == held(&before) + 1u, "pb_push: count %u after %u", held(&pl), held(&before));
    const uint32_t k = (fifo_head + fifo_n) % (uint32_t)PB_RING_CAP;
    for (int j = 0; j < PB_JOINTS; j++) {
        fifo[k][j] = wp->q_deg[j];
        last_pushed[j] = wp->q_deg[j];
    }
    fifo_n++;
}

static void do_end(void)
{
    static pb_planner_t before;
    before = pl;
    if (tracing()) {
        fprintf(stderr, "end (after tick %u)\n", pl.tick);
    }
    const double t0 = fz_now_s();
    const int rc = pb_end_stream(&pl);
    const double t = fz_now_s() - t0;
    FZ_CHECK(t <= fz_call_budget_s(), "pb_end_stream took %.3f s", t);
    FZ_CHECK(rc == PB_OK || rc == PB_ERR_RANGE, "pb_end_stream rc %d", rc);
    if (rc != PB_OK) {
        FZ_CHECK(planner_same(&before, &pl), "refused pb_end_stream changed the planner");
        return;
    }
    FZ_CHECK(pl.ended == 1u, "pb_end_stream: not ended");
    FZ_CHECK(pl.plans_total - before.plans_total <= 2u, "pb_end_stream planned %u variants",
             pl.plans_total - before.plans_total);
}

/* One tick with every check; returns the pb_tick result. */
static int do_tick(void)
{
    static pb_planner_t before;
    pb_setpoint_t sp;
    before = pl;
    const uint32_t free0 = pb_free_slots(&pl);
    const double t0 = fz_now_s();
    const int rc = pb_step(&pl, &sp);
    const double t = fz_now_s() - t0;
    ticks_left--;
    FZ_CHECK(t <= fz_call_budget_s(), "pb_tick took %.3f s", t);
    if (rc < 0) {
        /* Only the plan of the segment due can fail (the tick plans
         * nothing, planner.h T1), with a defined error, between segments. */
        FZ_CHECK(rc == PB_ERR_RANGE && !before.active && held(&before) > 0u, "pb_tick rc %d", rc);
        FZ_CHECK(tick_same(&before, &pl), "failed pb_tick changed the planner");
        stuck = 1;
        return rc;
    }
    FZ_CHECK(rc == PB_RUNNING || rc == PB_STARVED || rc == PB_FINISHED, "pb_tick rc %d", rc);
    FZ_CHECK(sp.tick == prev.tick + 1u, "tick %u after %u", sp.tick, prev.tick);
    const uint32_t free1 = pb_free_slots(&pl);
    FZ_CHECK(free1 == free0 || free1 == free0 + 1u, "free slots %u -> %u", free0, free1);
    const uint32_t freed = free1 - free0;
    /* Bounded work: pb_service plans at most one segment's two variants. */
    FZ_CHECK(pl.plans_total - before.plans_total <= 2u, "pb_step planned %u variants",
             pl.plans_total - before.plans_total);
    const double dt = 1.0 / (double)cfg.rate_hz;
    for (int j = 0; j < PB_JOINTS; j++) {
        const double q = (double)sp.q_deg[j], v = (double)sp.v_deg_s[j], a = (double)sp.a_deg_s2[j];
        const double q0 = (double)prev.q_deg[j], v0 = (double)prev.v_deg_s[j];
        const double vmax = (double)cfg.vmax_deg_s[j], amax = (double)cfg.amax_deg_s2[j];
        FZ_CHECK(isfinite(q) && isfinite(v) && isfinite(a), "tick %u joint %d: q %g v %g a %g", sp.tick,
                 j + 1, q, v, a);
        FZ_CHECK(fabs(v) <= vmax * (1.0 + TOL_LIM), "tick %u joint %d: |v| %.17g > vmax %.17g", sp.tick,
                 j + 1, v, vmax);
        FZ_CHECK(fabs(a) <= amax * (1.0 + TOL_LIM), "tick %u joint %d: |a| %.17g > amax %.17g", sp.tick,
                 j + 1, a, amax);
        const double dq_lim = vmax * dt * (1.0 + TOL_LIM) + TOL_ABS * (1.0 + fabs(q) + fabs(q0));
        FZ_CHECK(fabs(q - q0) <= dq_lim, "tick %u joint %d: |dq| %.17g > vmax dt %.17g", sp.tick, j + 1,
                 fabs(q - q0), vmax * dt);
        const double dv_lim = amax * dt * (1.0 + TOL_LIM) + TOL_ABS * (1.0 + fabs(v) + fabs(v0));
        FZ_CHECK(fabs(v - v0) <= dv_lim, "tick %u joint %d: |dv| %.17g > amax dt %.17g", sp.tick, j + 1,
                 fabs(v - v0), amax * dt);
        if (rc != PB_RUNNING) {
            FZ_CHECK(v == 0.0 && a == 0.0, "tick %u joint %d: not at rest when %s (v %g a %g)", sp.tick,
                     j + 1, rc == PB_STARVED ? "STARVED" : "FINISHED", v, a);
        }
    }
    if (freed) {
        FZ_CHECK(fifo_n > 0u, "tick %u: a slot freed with no waypoint accepted", sp.tick);
        for (int j = 0; j < PB_JOINTS; j++) {
            const double e = fabs((double)sp.q_deg[j] - (double)fifo[fifo_head][j]);
            FZ_CHECK(e <= TOL_WP, "tick %u joint %d: waypoint missed by %.3g", sp.tick, j + 1, e);
            last_reached[j] = fifo[fifo_head][j];
        }
        fifo_head = (fifo_head + 1u) % (uint32_t)PB_RING_CAP;
        fifo_n--;
    }
    FZ_CHECK(fifo_n == held(&pl), "tick %u: %u waypoints pending, planner holds %u", sp.tick, fifo_n,
             held(&pl));
    if (rc != PB_RUNNING) {
        FZ_CHECK(fifo_n == 0u, "tick %u: STARVED/FINISHED with %u waypoints pending", sp.tick, fifo_n);
    }
    if (rc == PB_FINISHED) {
        FZ_CHECK(pl.ended, "FINISHED without end of stream");
    }
    prev = sp;
    return rc;
}

static void do_ticks(long n)
{
    for (long i = 0; i < n && ticks_left > 0 && !stuck; i++) {
        if (do_tick() == PB_FINISHED) {
            return;
        }
    }
}

static void push_mapped(fz_in_t *in, uint8_t op)
{
    /* Steps relative to the last waypoint, in seconds at vmax (so segments
     * stay a few ticks to a few thousand), or in absolute degrees. */
    static const double scale[4] = {1e-4, 0.02, 0.5, 5.0};
    pb_waypoint_t wp;
    const double sc = scale[(op >> 3) & 3u];
    const int absolute = (op >> 5) & 1u;
    for (int j = 0; j < PB_JOINTS; j++) {
        const double u = (double)(int16_t)fz_u16(in) / 32767.0;
        const double step = absolute ? u * sc * 100.0 : u * sc * (double)cfg.vmax_deg_s[j];
        wp.q_deg[j] = last_pushed[j] + (pb_real_t)step;
    }
    const uint8_t sb = fz_u8(in);
    wp.speed_deg_s = sb == 0u ? PB_R(0.0) : (pb_real_t)(1e-3 * pow(1e8, (double)sb / 255.0));
    wp.tag = 0u;
    do_push(&wp);
}

static void push_raw(fz_in_t *in)
{
    pb_waypoint_t wp;
    for (int j = 0; j < PB_JOINTS; j++) {
        wp.q_deg[j] = (pb_real_t)fz_raw_double(in);
    }
    wp.speed_deg_s = (pb_real_t)fz_raw_double(in);
    wp.tag = 0u;
    do_push(&wp);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_in_t in = {data, size, 0u};
    inited = 0;
    stuck = 0;
    ticks_left = TICK_BUDGET;
    memset(&pl, 0, sizeof pl);
    do_init(&in, 1, 0);
    while (fz_more(&in) && ticks_left > 0) {
        const uint8_t op = fz_u8(&in);
        if (!inited && (op & 7u) != 7u) {
            continue;
        }
        switch (op & 7u) {
        case 0:
        case 1:
        case 2: push_mapped(&in, op); break;
        case 3: push_raw(&in); break;
        case 4: do_end(); break;
        case 5: do_ticks((long)fz_u8(&in) + 1L); break;
        case 6: do_ticks((long)(fz_u16(&in) % 4096u) + 1L); break;
        default: do_init(&in, (op >> 3) & 1u, (op >> 4) & 1u); break;
        }
    }
    if (!inited || stuck) {
        return 0;
    }
    /* The end: close the stream and run it out within the budget: FINISHED
     * only when every accepted waypoint is reached. (Issue 13: only the next
     * segment is planned, so the ticks left are not known in advance; a run
     * the budget cuts short is not judged.) */
    if (!pl.ended) {
        do_end();
    }
    if (pl.ended) {
        int rc = PB_RUNNING;
        while (rc != PB_FINISHED && ticks_left > 0 && !stuck) {
            rc = do_tick();
            /* With the stream ended every segment can be planned, so the
             * motion never waits: RUNNING until FINISHED, never STARVED. */
            FZ_CHECK(rc != PB_STARVED, "tick %u: STARVED after the end of stream", (unsigned)pl.tick);
        }
        if (rc == PB_FINISHED) {
            FZ_CHECK(fifo_n == 0u, "FINISHED with %u waypoints not reached", fifo_n);
        }
    }
    if (getenv("FUZZ_VERBOSE") != NULL) {
        fprintf(stderr, "fuzz_planner: tick %u count %u ended %u ticks left %ld\n", (unsigned)pl.tick,
                (unsigned)held(&pl), pl.ended, ticks_left);
    }
    return 0;
}
