/// parablend application layer, sending: every frame the device sends, and
/// the retries of what is still due when the TX queue was full (app.h C3).
/// It reads the state and changes none: a port error it cannot wait out
/// (EIO) is latched in bus_error for app_state.c, the owner of the faults.
#include "app_internal.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#include <string.h>

/* EBUSY and ELINK are transient (port.h): the frame stays due or is
 * dropped, as C3 says for each kind, and the clock runs on. Anything else
 * faults the device (app_state.c, pb_appi_settle_port). */
static int note_port_rc(pb_app_t *a, int rc)
{
    if (rc < 0 && rc != PB_ERR_PORT_BUSY && rc != PB_ERR_PORT_LINK) {
        a->bus_error = 1u;
    }
    return rc;
}

int pb_appi_send(pb_app_t *a, uint32_t dbc_id, const uint8_t *d, uint8_t len)
{
    return note_port_rc(a, a->port.can_send(a->port.ctx, pb_proto_id(a->base, dbc_id), d, len));
}

void pb_appi_reject(pb_app_t *a, uint32_t can_id, uint8_t reason, uint8_t sel, uint16_t seq, uint16_t info)
{
    struct parablend_can_reject_t m;
    uint8_t d[8];
    m.rejected_id = (uint16_t)(can_id & 0x7FFu);
    m.reason = reason;
    m.selector = sel;
    m.seq = seq;
    m.info = info;
    (void)parablend_can_reject_pack(d, &m, sizeof d);
    a->reject_count++; /* counts every REJECT generated, sent or not (C3) */
    (void)pb_appi_send(a, PARABLEND_CAN_REJECT_FRAME_ID, d, 8u);
}

static void send_progress(pb_app_t *a)
{
    struct parablend_can_progress_t m;
    uint8_t d[8];
    m.tick = a->sp_tick;
    m.reached_seq = a->reached_seq;
    m.sat_ticks = a->sat_ticks;
    m.rx_overflows = a->rx_overflows;
    (void)parablend_can_progress_pack(d, &m, sizeof d);
    (void)pb_appi_send(a, PARABLEND_CAN_PROGRESS_FRAME_ID, d, 8u); /* dropped if busy (C3) */
    a->progress_due = 0u;
    a->clk_progress = 0u;
}

static void send_status(pb_app_t *a)
{
    struct parablend_can_status_t m;
    uint8_t d[8];
    const int ready = a->state == ST_READY || pb_appi_moving(a);
    m.proto_version = (uint8_t)PB_PROTO_VERSION;
    m.state = a->state;
    m.lockstep = a->lockstep;
    m.end_of_stream = a->eos;
    m.saturated = a->saturated;
    m.starved = a->starved;
    /* Credits only where waypoints are accepted; Seq 0 needs no slot. */
    m.free_slots = (uint8_t)((ready && !a->eos && a->state != ST_STOPPING) ? pb_free_slots(&a->pl) : 0u);
    m.last_seq = a->last_seq;
    m.fault_code = a->fault;
    m.reject_count = a->reject_count;
    m.late_ticks = a->late_ticks;
    (void)parablend_can_status_pack(d, &m, sizeof d);
    if (pb_appi_send(a, PARABLEND_CAN_STATUS_FRAME_ID, d, 8u) == 0) {
        a->status_due = 0u; /* else it stays due (C3) */
        a->clk_status = 0u;
    }
    if (!pb_appi_moving(a)) {
        send_progress(a); /* "together with every STATUS otherwise" */
    }
}

static uint16_t sat16(uint32_t x)
{
    return (uint16_t)(x > 0xFFFFu ? 0xFFFFu : x);
}

static void send_timing(pb_app_t *a)
{
    struct parablend_can_timing_t m;
    uint8_t d[8];
    uint32_t mean_us = 0u;
    if (a->tm_wakeups > 0u) {
        /* Round to nearest without forming sum + n/2, which could wrap. */
        const uint64_t n = a->tm_wakeups;
        const uint64_t q = a->tm_sum_lat_us / n, r = a->tm_sum_lat_us % n;
        const uint64_t mean = q + (r >= n - r ? 1u : 0u);
        mean_us = mean > 0xFFFFu ? 0xFFFFu : (uint32_t)mean;
    }
    m.missed_ticks = a->tm_missed_ticks;
    m.worst_latency_us = sat16(a->tm_worst_lat_us);
    m.mean_latency_us = sat16(mean_us);
    (void)parablend_can_timing_pack(d, &m, sizeof d);
    if (pb_appi_send(a, PARABLEND_CAN_TIMING_FRAME_ID, d, 8u) == 0) {
        a->timing_due = 0u; /* else it stays due, like STATUS (C3) */
    }
}

#define HELD12 PARABLEND_CAN_REPORT_ITEM_HELD_Q1_Q2_CHOICE
#define HELD34 PARABLEND_CAN_REPORT_ITEM_HELD_Q3_Q4_CHOICE

/* The REPORT frames in the order they go out (C18): where the joints are
 * held, then every CONFIG item of the active configuration. */
static const uint8_t REPORT_ITEMS[] = {HELD12, HELD34, 1u,  2u,  3u,  4u,  5u,  16u, 17u, 18u, 19u, 32u, 33u, 34u,
                                       35u,    48u,    49u, 50u, 51u, 64u, 65u, 66u, 67u, 80u, 81u, 82u, 83u};
#define N_REPORT (sizeof REPORT_ITEMS / sizeof REPORT_ITEMS[0])

/* Joint j's held position as a SETPOINT frame carries it (saturating,
 * docs/protocol.md section 3), so a host that sends it back as Seq 0 meets
 * START_MISMATCH's 1e-4 deg whatever the float rounding. */
static int32_t held_raw(const pb_app_t *a, int j)
{
    uint8_t d[8];
    pb_proto_sp_joint_t sj;
    (void)pb_proto_pack_sp_joint(0u, j + 1, (float)a->held_q[j], 0.0f, 0.0f, d);
    (void)pb_proto_unpack_sp_joint(j + 1, d, sizeof d, &sj);
    return sj.pos;
}

static void fill_report(const pb_app_t *a, uint8_t item, struct parablend_can_report_t *m)
{
    const pb_app_cfg_t *c = &a->active;
    float *const per[5][4] = {{&m->vmax1, &m->vmax2, &m->vmax3, &m->vmax4},
                              {&m->amax1, &m->amax2, &m->amax3, &m->amax4},
                              {&m->jmax1, &m->jmax2, &m->jmax3, &m->jmax4},
                              {&m->qmin1, &m->qmin2, &m->qmin3, &m->qmin4},
                              {&m->qmax1, &m->qmax2, &m->qmax3, &m->qmax4}};
    const int j = item & 15;
    memset(m, 0, sizeof *m);
    m->item = item;
    m->valid = a->cfg_valid;
    switch (item >> 4) {
    case 0:
        m->ratio = (float)c->pc.ratio;
        m->rate_hz = c->pc.rate_hz;
        m->min_ramp_ticks = c->pc.min_ramp_ticks;
        m->hb_timeout_ms = c->hb_timeout_ms;
        m->telemetry_every = c->telemetry_every;
        return; /* the codec packs only the signal of this Item */
    case 1: *per[0][j] = (float)c->pc.vmax_deg_s[j]; return;
    case 2: *per[1][j] = (float)c->pc.amax_deg_s2[j]; return;
    case 3: *per[2][j] = (float)c->pc.jmax_deg_s3[j]; return;
    case 4: *per[3][j] = c->qmin[j]; return;
    case 5: *per[4][j] = c->qmax[j]; return;
    default: /* HELD_Q1_Q2, HELD_Q3_Q4 */
        m->valid = a->held_valid;
        if (a->held_valid) {
            m->held_q1 = held_raw(a, 0);
            m->held_q2 = held_raw(a, 1);
            m->held_q3 = held_raw(a, 2);
            m->held_q4 = held_raw(a, 3);
        }
        return;
    }
}

/* The next REPORT frame due, one per flush (C18): 27 frames at once would
 * fill a TX queue of a few mailboxes (bxCAN has 3) and make the next
 * tick's setpoints late; one per tick keeps the flush's work bounded too. */
static void send_report(pb_app_t *a)
{
    if (a->report_next == 0u) {
        return;
    }
    struct parablend_can_report_t m;
    uint8_t d[8];
    fill_report(a, REPORT_ITEMS[a->report_next - 1u], &m);
    (void)parablend_can_report_pack(d, &m, sizeof d);
    if (pb_appi_send(a, PARABLEND_CAN_REPORT_FRAME_ID, d, 8u) == 0) {
        a->report_next = a->report_next < N_REPORT ? (uint8_t)(a->report_next + 1u) : 0u;
    } /* else due again at the next flush */
}

void pb_appi_report_request(pb_app_t *a)
{
    a->status_due = a->progress_due = a->timing_due = 1u;
    a->report_next = 1u;
}

/* Queues what is left of the last tick's setpoint frames (J1 first). */
void pb_appi_flush_setpoints(pb_app_t *a)
{
    while (a->sp_pending > 0u) {
        const unsigned j = (unsigned)PB_PROTO_JOINTS - a->sp_pending;
        if (pb_appi_send(a, PARABLEND_CAN_SETPOINT_J1_FRAME_ID + j, a->sp_data[j], 8u) != 0) {
            return;
        }
        a->sp_pending--;
    }
}

static void queue_due(pb_app_t *a)
{
    pb_appi_flush_setpoints(a);
    if (a->timing_due && !a->bus_error) {
        send_timing(a); /* before the STATUS it goes with (C11) */
    }
    if (a->status_due && !a->bus_error) {
        send_status(a);
    }
    if (a->bus_error) {
        return; /* the device faults first (app_state.c), then flushes again */
    }
    /* PROGRESS last: in lockstep it ends the answer to a SYNC (C12), so the
     * host knows that the STATUS a tick caused is already in. */
    if (a->progress_due) {
        send_progress(a);
    }
    send_report(a);
}

void pb_appi_tx_flush(pb_app_t *a)
{
    queue_due(a);
    /* Once per tick or poll, after its frames (port.h can_flush). */
    if (a->port.can_flush != NULL) {
        (void)note_port_rc(a, a->port.can_flush(a->port.ctx));
    }
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
