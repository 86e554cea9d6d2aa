/// check-rt (issue 13): the real application (firmware/app + core, through
/// the fake port of tests/support) on the Cortex-M4F under QEMU mps2-an386,
/// with the two contexts of app.h C17:
///
///   tick context      the CMSDK TIMER0 interrupt at the servo rate, at the
///                     highest priority (0x20): pb_app_on_timer, nothing else
///   planning context  the main loop (thread mode): the host's frames into
///                     the fake port's RX queue, pb_app_poll (frames,
///                     pushes, plans), the setpoint rows out; WFI when idle
///
/// The stream is the heaviest of `make bench`: stream40_jerk of
/// tests/qemu/cases.csv (40 waypoints, jerk limit 150 deg/s^3), sent as a
/// host would: CONFIG items and COMMIT, Seq 0 and 31 waypoints in one burst
/// (the ring's 32 slots), START (timer mode), then each further waypoint as
/// a slot frees, behind 189 HEARTBEATs: a burst of 192 frames for one poll
/// (so the poll that pushes also decodes the most frames a poll takes), and
/// END_STREAM after the last.
///
/// Time: under -icount shift=2 one instruction is 4 ns of virtual time and
/// the timers and the FPGA counter count at 25 MHz (10 instructions a
/// count, calibrated at boot), so a period of g_period counts is the servo period of a core
/// that runs PBQ_RT_MHZ instructions per microsecond (180 MHz at one
/// instruction per cycle: 180,000 instructions per 1 kHz period). For each
/// tick the interrupt measures, in counts: when the timer expired (its
/// counter's distance from the reload), when the fourth SETPOINT frame went
/// to the port (setpoint ready: the fake port's on_send), and whether it
/// came after the next expiry (late) or an expiry got no interrupt of its
/// own (late too). The planning share is the time inside pb_app_poll less
/// the interrupts that came during it, over the run.
///
/// Output (semihosting): calib,<instructions>,<counts>; case,rt; one row
/// per motion tick (tick, then q, v, a of the 4 joints as hex floats, the
/// format of main.c); end,rt,<final state>; rt,<ticks>,<late>,<worst
/// latency counts>,<planning counts>,<run counts>,<tick-context counts>,
/// <most frames in one poll>,<rows lost>,<longest poll counts>; done,1. tests/qemu/run_qemu.py rt checks it.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cortexm_basepri.h"
#include "fake_port.h"
#include "host_frames.h"
#include "parablend/app.h"
#include "parablend_can.h"
#include "pbq_harness.h"
#include "pbq_vectors.h"

#define PBQ_COUNTER (*(volatile const uint32_t *)0x40028018u) /* FPGAIO COUNTER, 25 MHz */
/* CMSDK APB DUALTIMER, its timer 1: periodic, 32 bits, counting down from
 * LOAD to 0 at 25 MHz, interrupt at 0, then LOAD again. */
#define PBQ_DT_LOAD (*(volatile uint32_t *)0x40002000u)
#define PBQ_DT_VALUE (*(volatile uint32_t *)0x40002004u)
#define PBQ_DT_CTRL (*(volatile uint32_t *)0x40002008u)
#define PBQ_DT_INTCLR (*(volatile uint32_t *)0x4000200Cu)
#define PBQ_DT_CTRL_ON 0xE2u /* enable, periodic, interrupt enable, 32-bit */
#define PBQ_DT_CTRL_FREE 0x82u /* enable, free-running, 32-bit, no interrupt */
/* CMSDK APB TIMER1: the wake-up helper (see main). */
#define PBQ_T1_CTRL (*(volatile uint32_t *)0x40001000u)
#define PBQ_T1_VALUE (*(volatile uint32_t *)0x40001004u)
#define PBQ_T1_RELOAD (*(volatile uint32_t *)0x40001008u)
#define PBQ_T1_INTCLEAR (*(volatile uint32_t *)0x4000100Cu)
#define PBQ_TIMER1_IRQ 9u
#define PBQ_PRIO_HELPER 0x40u
#define PBQ_NVIC_ISER0 (*(volatile uint32_t *)0xE000E100u)
#define PBQ_NVIC_IPR9 (*(volatile uint8_t *)0xE000E409u)
#define PBQ_NVIC_IPR10 (*(volatile uint8_t *)0xE000E40Au)
#define PBQ_DUALTIMER_IRQ 10u

#define PBQ_RT_MHZ 180u
#define PBQ_RT_RATE_HZ 1000u
/// Instructions in one servo period of a PBQ_RT_MHZ core (one a cycle).
#define PBQ_RT_PERIOD_INSNS (PBQ_RT_MHZ * 1000000u / PBQ_RT_RATE_HZ)
#define PBQ_CALIB_INSNS 200000u
/// The period in counter counts (set at boot from the calibration).
static uint32_t g_period;
#define PBQ_RT_PERIOD g_period
#define PBQ_PRIO_TICK 0x20u
#define PBQ_BASE 0x100u
#define PBQ_SESSION 0x5A17u
#define PBQ_ROWS 512u

void pbq_dualtimer_irq(void);
void pbq_timer1_irq(void);
void pbq_calib_loop(uint32_t n);

typedef struct {
    uint32_t tick;
    pb_real_t q[PB_JOINTS], v[PB_JOINTS], a[PB_JOINTS];
} pbq_row_t;

static pb_app_t g_app;
static pb_fake_port_t g_fk;
/* Tick context -> planning context: the setpoint rows (single producer,
 * single consumer, each index written by one side). */
static pbq_row_t g_rows[PBQ_ROWS];
static volatile uint32_t g_rows_w, g_rows_r;
/* Written by the tick context only. */
static volatile uint32_t g_ready_at, g_ready_n;
static volatile uint32_t g_isr_counts, g_ticks, g_late, g_worst, g_row_lost, g_last_expiry;
static volatile uint8_t g_have_expiry;
/* TIMER0's clock in COUNTER counts: timer counts per PBQ_RT_SCALE counts
 * (measured at boot; QEMU's timer need not run at the counter's 25 MHz). */
#define PBQ_RT_SCALE 1024u
static uint32_t g_tk_per_scale;

static void on_send(void *user, uint32_t id, const uint8_t *d, uint8_t len)
{
    (void)user;
    (void)d;
    (void)len;
    if (id == pb_proto_id(PBQ_BASE, PARABLEND_CAN_SETPOINT_J4_FRAME_ID)) {
        g_ready_at = PBQ_COUNTER; /* the tick's last setpoint frame is queued */
        g_ready_n++;
    }
}

static void tick_lock(void *ctx)
{
    (void)ctx;
    pb_cm_basepri_set(PBQ_PRIO_TICK);
}

static void tick_unlock(void *ctx)
{
    (void)ctx;
    pb_cm_basepri_set(0u);
}

/* The wake-up helper's interrupt: nothing but its flag (a few instructions). */
void pbq_timer1_irq(void)
{
    PBQ_T1_INTCLEAR = 1u;
}

void pbq_dualtimer_irq(void)
{
    const uint32_t entry = PBQ_COUNTER;
    /* Counter counts since it expired: it holds 0 for one count, then
     * counts down from LOAD again. */
    const uint32_t value = PBQ_DT_VALUE;
    const uint32_t since = value == 0u ? 0u : (PBQ_DT_LOAD + 1u - value) * PBQ_RT_SCALE / g_tk_per_scale;
    PBQ_DT_INTCLR = 1u;
    const uint32_t expiry = entry - since;
    uint32_t n = 1u;
    if (g_have_expiry) {
        const uint32_t gap = expiry - g_last_expiry;
        n = (gap + PBQ_RT_PERIOD / 2u) / PBQ_RT_PERIOD; /* expiries since the last interrupt */
        if (n == 0u) {
            n = 1u;
        }
    }
    g_last_expiry = expiry;
    g_have_expiry = 1u;
    const uint32_t ready0 = g_ready_n;
    (void)pb_app_on_timer(&g_app, n, 0u);
    if (g_ready_n != ready0) { /* a motion tick: its setpoints went out */
        const uint32_t lat = g_ready_at - expiry;
        if (lat > g_worst) {
            g_worst = lat;
        }
        g_ticks = g_ticks + 1u;
        if (n > 1u || lat >= PBQ_RT_PERIOD) {
            g_late = g_late + 1u;
        }
        const uint32_t w = g_rows_w;
        if (w - g_rows_r < PBQ_ROWS) {
            pbq_row_t *r = &g_rows[w % PBQ_ROWS];
            r->tick = g_app.pl.tick;
            memcpy(r->q, g_app.pl.pos_deg, sizeof r->q); /* the setpoint just sent */
            memcpy(r->v, g_app.pl.vel_deg_s, sizeof r->v);
            memcpy(r->a, g_app.pl.acc_deg_s2, sizeof r->a);
            __asm__ volatile("dmb 0xF" ::: "memory");
            g_rows_w = w + 1u;
        } else {
            g_row_lost = g_row_lost + 1u;
        }
    }
    g_isr_counts = g_isr_counts + (PBQ_COUNTER - entry);
}

/* ---- the host ----------------------------------------------------------- */

static void host_send(uint32_t dbc_id, const uint8_t *d, uint8_t len)
{
    if (pb_fake_host_send(&g_fk, pb_proto_id(PBQ_BASE, dbc_id), d, len) != 0) {
        printf("error,rt,host RX queue full\n");
    }
}

static void cfg_item(uint8_t item, float f, uint32_t u)
{
    uint8_t d[8];
    (void)pb_host_config_item(d, item, f, u, PBQ_SESSION);
    host_send(PARABLEND_CAN_CONFIG_FRAME_ID, d, 8u);
}

static void control(uint8_t cmd)
{
    struct parablend_can_control_t m = {cmd, PB_PROTO_VERSION, 0u, PBQ_SESSION}; /* timer mode */
    uint8_t d[8];
    (void)parablend_can_control_pack(d, &m, 8u);
    host_send(PARABLEND_CAN_CONTROL_FRAME_ID, d, 5u);
}

/// Frames in one poll's burst while moving: pb_app_poll reads up to
/// 4 * PB_RING_CAP * 3 = 384 a call; a host at 1 Mbit/s sends at most ~8 a
/// 1 kHz period, so a burst of 192 is what a stalled poll finds (app.h C17).
#define PBQ_BURST 192u

static void heartbeats(unsigned n)
{
    static uint8_t counter;
    for (unsigned i = 0; i < n; i++) {
        struct parablend_can_heartbeat_t m = {counter++, PB_PROTO_VERSION};
        uint8_t d[8];
        (void)parablend_can_heartbeat_pack(d, &m, 8u);
        host_send(PARABLEND_CAN_HEARTBEAT_FRAME_ID, d, PARABLEND_CAN_HEARTBEAT_LENGTH);
    }
}

static void waypoint(uint16_t seq, const pbq_wp_t *w)
{
    int32_t q[4];
    for (int j = 0; j < 4; j++) {
        q[j] = (int32_t)lround((double)w->q_deg[j] * 1e4); /* the wire's 1e-4 deg */
    }
    const uint16_t speed = (uint16_t)lround((double)w->speed_deg_s * 100.0); /* 0.01 deg/s */
    uint8_t d[8];
    for (uint8_t part = 0; part < 3u; part++) {
        (void)pb_host_waypoint_part(d, part, seq, q, speed);
        host_send(PARABLEND_CAN_WAYPOINT_FRAME_ID, d, 8u);
    }
}

static void drain_rows(void)
{
    while (g_rows_r != g_rows_w) {
        __asm__ volatile("dmb 0xF" ::: "memory");
        const pbq_row_t *r = &g_rows[g_rows_r % PBQ_ROWS];
        pbq_put_row(r->tick, r->q, r->v, r->a);
        g_rows_r = g_rows_r + 1u;
    }
}

static const pbq_case_t *find_case(const char *name)
{
    for (unsigned i = 0; i < pbq_case_count; i++) {
        if (strcmp(pbq_cases[i].name, name) == 0) {
            return &pbq_cases[i];
        }
    }
    return NULL;
}

int main(void)
{
    uint32_t t0 = PBQ_COUNTER;
    pbq_calib_loop(PBQ_CALIB_INSNS / 2u);
    const uint32_t calib = PBQ_COUNTER - t0;
    printf("calib,%lu,%lu\n", (unsigned long)PBQ_CALIB_INSNS, (unsigned long)calib);
    /* -icount shift=S: 2^S ns an instruction, 40 / 2^S instructions a count. */
    g_period = (uint32_t)(((uint64_t)PBQ_RT_PERIOD_INSNS * calib + PBQ_CALIB_INSNS / 2u) / PBQ_CALIB_INSNS);

    const pbq_case_t *c = find_case("stream40_jerk");
    if (c == NULL || c->n_wp < 2u || c->rate_hz != PBQ_RT_RATE_HZ) {
        printf("error,rt,no stream40_jerk case at %u Hz\n", (unsigned)PBQ_RT_RATE_HZ);
        return 1;
    }
    pb_port_t port;
    pb_fake_init(&g_fk, PBQ_BASE, PB_FAKE_RX_MAX, NULL, 0u);
    pb_fake_port(&g_fk, &port, 0);
    g_fk.on_send = on_send;
    port.tick_lock = tick_lock;
    port.tick_unlock = tick_unlock;
    if (pb_app_init(&g_app, &port, PBQ_BASE) != PB_OK) {
        printf("error,rt,pb_app_init\n");
        return 1;
    }

    /* TIMER0's clock against the counter's, then the servo timer: TIMER0
     * every PBQ_RT_PERIOD counts, IRQ 8 at the tick's priority. From now on
     * the tick context runs. */
    PBQ_DT_LOAD = 0xFFFFFFFFu;
    PBQ_DT_CTRL = PBQ_DT_CTRL_FREE;
    const uint32_t v0 = PBQ_DT_VALUE, c0 = PBQ_COUNTER;
    pbq_calib_loop(200000u);
    const uint32_t dv = v0 - PBQ_DT_VALUE, dc = PBQ_COUNTER - c0;
    PBQ_DT_CTRL = 0u;
    g_tk_per_scale = (uint32_t)(((uint64_t)dv * PBQ_RT_SCALE + dc / 2u) / dc);
    printf("timer,%lu,%lu\n", (unsigned long)dv, (unsigned long)dc);
    if (g_tk_per_scale == 0u || dv / 1000u * 999u > dc || dc / 1000u * 999u > dv) {
        printf("error,rt,TIMER0 runs at %lu counts per %lu counter counts, not the counter's "
               "25 MHz\n", (unsigned long)dv, (unsigned long)dc);
        return 1;
    }
    const uint32_t reload = PBQ_RT_PERIOD * g_tk_per_scale / PBQ_RT_SCALE - 1u;
    PBQ_DT_LOAD = reload;
    PBQ_NVIC_IPR10 = (uint8_t)PBQ_PRIO_TICK;
    PBQ_NVIC_ISER0 = 1u << PBQ_DUALTIMER_IRQ;
    PBQ_DT_CTRL = PBQ_DT_CTRL_ON;
    /* The wake-up helper: QEMU 7.2 under -icount sleep=off lets the first
     * timer deadline after a WFI pass without waking the core (the tick then
     * came one period late, every other tick: found here). TIMER1, at the
     * same period half a period later, takes that loss: the WFI after a tick
     * sleeps through the helper's deadline, and the tick's wakes it on time.
     * Its handler only clears its flag, at a lower priority than the tick. */
    pbq_calib_loop(g_period * (PBQ_CALIB_INSNS / calib) / 4u); /* half a period: 2 insns a turn */
    PBQ_T1_RELOAD = reload;
    PBQ_T1_VALUE = reload;
    PBQ_NVIC_IPR9 = (uint8_t)PBQ_PRIO_HELPER;
    PBQ_NVIC_ISER0 = 1u << PBQ_TIMER1_IRQ;
    PBQ_T1_CTRL = 0x9u; /* enable, interrupt enable */

    for (uint8_t j = 0; j < 4u; j++) {
        cfg_item((uint8_t)(16u + j), (float)c->vmax[j], 0u);
        cfg_item((uint8_t)(32u + j), (float)c->amax[j], 0u);
        cfg_item((uint8_t)(48u + j), (float)c->jmax[j], 0u);
    }
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, (float)c->ratio, 0u);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0.0f, c->rate_hz);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0.0f, PB_PROTO_VERSION);
    uint32_t sent = 0u; /* waypoints sent: Seq 0 .. sent - 1 */
    for (; sent < c->n_wp && sent < (uint32_t)PB_RING_CAP; sent++) {
        waypoint((uint16_t)sent, &c->wp[sent]);
    }
    (void)pb_app_poll(&g_app); /* READY, the ring full: one burst */
    if (pb_app_state(&g_app) != PARABLEND_CAN_STATUS_STATE_READY_CHOICE) {
        printf("error,rt,not READY after the preload (state %d)\n", pb_app_state(&g_app));
        return 1;
    }
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE);
    printf("case,rt\n");

    const uint32_t run0 = PBQ_COUNTER;
    uint32_t plan_counts = 0u, most_frames = 0u, longest_poll = 0u;
    int eos = 0, state = pb_app_state(&g_app);
    while (state != PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE &&
           state != PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE) {
        /* The host: the next waypoint into each free slot, then the end. */
        const int slot = pb_free_slots(&g_app.pl) > 0u; /* a planning-side read */
        if (sent < c->n_wp && state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE && slot) {
            /* The waypoint in a burst of PBQ_BURST frames, one poll's worth. */
            heartbeats(PBQ_BURST - 3u);
            waypoint((uint16_t)sent, &c->wp[sent]);
            sent++;
        } else if (sent == c->n_wp && !eos) {
            control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE);
            eos = 1;
        }
        const uint32_t p0 = PBQ_COUNTER, i0 = g_isr_counts;
        const int n = pb_app_poll(&g_app);
        const uint32_t poll_counts = (PBQ_COUNTER - p0) - (g_isr_counts - i0);
        plan_counts += poll_counts;
        if (poll_counts > longest_poll) {
            longest_poll = poll_counts;
        }
        if (n > 0 && (uint32_t)n > most_frames) {
            most_frames = (uint32_t)n;
        }
        drain_rows();
        state = pb_app_state(&g_app);
        if (n <= 0 && g_fk.rx_n == 0u && (sent == c->n_wp || !slot)) {
#ifndef PBQ_NO_WFI
            __asm__ volatile("wfi" ::: "memory"); /* until the next tick */
#endif
        }
    }
    const uint32_t run = PBQ_COUNTER - run0;
    PBQ_DT_CTRL = 0u;
    PBQ_T1_CTRL = 0u;
    drain_rows();
    printf("end,rt,%d\n", state);
    printf("rt,%lu,%lu,%lu,%lu,%lu,%lu,%lu,%lu,%lu\n", (unsigned long)g_ticks, (unsigned long)g_late,
           (unsigned long)g_worst, (unsigned long)plan_counts, (unsigned long)run,
           (unsigned long)g_isr_counts, (unsigned long)most_frames, (unsigned long)g_row_lost,
           (unsigned long)longest_poll);
    printf("done,1\n");
    return state == PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE ? 0 : 1;
}
