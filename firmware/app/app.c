/// parablend application layer: see parablend/app.h and docs/protocol.md.
#include "parablend/app.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#include <string.h>

#define ST_IDLE PARABLEND_CAN_STATUS_STATE_IDLE_CHOICE
#define ST_CONFIGURED PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE
#define ST_READY PARABLEND_CAN_STATUS_STATE_READY_CHOICE
#define ST_RUNNING PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE
#define ST_STOPPING PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE
#define ST_FINISHED PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE
#define ST_FAULTED PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE

#define R_(name) PARABLEND_CAN_REJECT_REASON_##name##_CHOICE
#define NO_SEQ 0xFFFFu
/* Pos signal range, deg (docs/protocol.md section 3, SETPOINT). */
#define POS_MIN_DEG (-209.7152f)
#define POS_MAX_DEG (209.7151f)

/* ---- sending ------------------------------------------------------------ */

static int send(pb_app_t *a, uint32_t dbc_id, const uint8_t *d, uint8_t len)
{
    const int rc = a->port.can_send(a->port.ctx, pb_proto_id(a->base, dbc_id), d, len);
    if (rc < 0 && rc != -PB_PORT_EBUSY && a->state != ST_FAULTED) {
        a->state = ST_FAULTED; /* bus-off or similar: C3 */
        a->fault = PARABLEND_CAN_STATUS_FAULT_CODE_CAN_ERROR_CHOICE;
        a->sp_pending = 0u;
        a->status_due = 1u;
    }
    return rc;
}

static void reject(pb_app_t *a, uint32_t can_id, uint8_t reason, uint8_t sel, uint16_t seq, uint16_t info)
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
    (void)send(a, PARABLEND_CAN_REJECT_FRAME_ID, d, 8u);
}

static int moving(const pb_app_t *a)
{
    return a->state == ST_RUNNING || a->state == ST_STOPPING;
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
    (void)send(a, PARABLEND_CAN_PROGRESS_FRAME_ID, d, 8u); /* dropped if busy (C3) */
    a->progress_due = 0u;
    a->clk_progress = 0u;
}

static void send_status(pb_app_t *a)
{
    struct parablend_can_status_t m;
    uint8_t d[8];
    const int ready = a->state == ST_READY || moving(a);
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
    if (send(a, PARABLEND_CAN_STATUS_FRAME_ID, d, 8u) == 0) {
        a->status_due = 0u; /* else it stays due (C3) */
        a->clk_status = 0u;
    }
    if (!moving(a)) {
        send_progress(a); /* "together with every STATUS otherwise" */
    }
}

/* Queues what is left of the last tick's setpoint frames (J1 first). */
static void flush_setpoints(pb_app_t *a)
{
    while (a->sp_pending > 0u) {
        const unsigned j = (unsigned)PB_PROTO_JOINTS - a->sp_pending;
        if (send(a, PARABLEND_CAN_SETPOINT_J1_FRAME_ID + j, a->sp_data[j], 8u) != 0) {
            return;
        }
        a->sp_pending--;
    }
}

static void flush(pb_app_t *a)
{
    flush_setpoints(a);
    if (a->progress_due) {
        send_progress(a);
    }
    if (a->status_due) {
        send_status(a);
    }
}

/* ---- state helpers ------------------------------------------------------ */

static void set_state(pb_app_t *a, uint8_t st)
{
    if (a->state != st) {
        a->state = st;
        a->status_due = 1u;
    }
}

static void fault(pb_app_t *a, uint8_t code)
{
    set_state(a, ST_FAULTED);
    a->fault = code;
    a->sp_pending = 0u; /* quick stop: no more setpoints */
    a->status_due = 1u;
}

static uint32_t rate_hz(const pb_app_t *a)
{
    return a->cfg_valid ? a->active.pc.rate_hz : 1000u;
}

/* One motion tick: pb_tick, 4 SETPOINT frames, Seq bookkeeping. */
static void motion_tick(pb_app_t *a)
{
    pb_setpoint_t sp;
    const uint32_t free_before = pb_free_slots(&a->pl);
    const int rc = pb_tick(&a->pl, &sp);
    if (rc < 0) {
        fault(a, PARABLEND_CAN_STATUS_FAULT_CODE_PLANNER_ERROR_CHOICE);
        return;
    }
    if (a->sp_pending > 0u && a->late_ticks < 255u) {
        a->late_ticks++; /* the last tick's frames never all went out (C3) */
    }
    const unsigned sat = pb_proto_pack_setpoint(&sp, a->sp_data);
    a->sp_pending = (uint8_t)PB_PROTO_JOINTS;
    if (sat != 0u) {
        a->saturated = 1u;
        if (a->sat_ticks < 255u) {
            a->sat_ticks++;
        }
    }
    a->sp_tick = sp.tick;
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        a->held_q[j] = sp.q_deg[j];
    }
    a->held_valid = 1u;
    flush_setpoints(a);

    /* Every slot freed is one waypoint reached (C7). */
    for (uint32_t f = pb_free_slots(&a->pl); f > free_before && a->seq_count > 0u; f--) {
        a->reached_seq = a->seq_fifo[a->seq_head];
        a->seq_head = (a->seq_head + 1u) % PB_RING_CAP;
        a->seq_count--;
        a->progress_due = 1u;
        a->status_due = 1u; /* FreeSlots changed */
    }
    const uint8_t starved = (uint8_t)(rc == PB_STARVED);
    if (starved != a->starved) {
        a->starved = starved;
        a->status_due = 1u;
    }
    if (rc == PB_FINISHED) {
        a->starved = 0u;
        set_state(a, ST_FINISHED);
        a->progress_due = 1u;
    }
    if (++a->clk_progress >= (rate_hz(a) / 100u > 0u ? rate_hz(a) / 100u : 1u)) {
        a->progress_due = 1u;
    }
}

/* Periodic STATUS (and PROGRESS while moving) on the clock of C1. */
static void clock_tick(pb_app_t *a)
{
    const uint32_t sp = rate_hz(a) / 10u;
    if (++a->clk_status >= (sp > 0u ? sp : 1u)) {
        a->status_due = 1u;
    }
}

static void check_heartbeat(pb_app_t *a)
{
    const uint32_t to = a->active.hb_timeout_ms;
    if (a->port.now_us == NULL || to == 0u || !(a->state == ST_READY || moving(a))) {
        return;
    }
    const uint32_t now = a->port.now_us(a->port.ctx);
    if (now - a->hb_last_us > to * 1000u) {
        fault(a, PARABLEND_CAN_STATUS_FAULT_CODE_HEARTBEAT_TIMEOUT_CHOICE);
    }
}

static void hb_restart(pb_app_t *a)
{
    if (a->port.now_us != NULL) {
        a->hb_last_us = a->port.now_us(a->port.ctx);
    }
}

/* ---- configuration ------------------------------------------------------ */

/* Item -> index 0..23 of items_set, or -1 for an item not in the table. */
static int item_index(uint8_t item)
{
    if (item >= 1u && item <= 4u) {
        return item - 1;
    }
    if (item >= 16u && item <= 83u && (item & 15u) < 4u) {
        return 4 + (item / 16 - 1) * 4 + (item & 15);
    }
    return -1;
}

static uint8_t index_item(int i)
{
    return (uint8_t)(i < 4 ? i + 1 : 16 * ((i - 4) / 4 + 1) + (i - 4) % 4);
}

static int in(float x, float lo, float hi)
{
    return lo <= x && x <= hi; /* false for NaN */
}

/* Stages one item's value; 0, or -1 if out of range (VALUE_RANGE). */
static int stage_item(pb_app_cfg_t *c, const struct parablend_can_config_t *m)
{
    const int j = m->item & 15;
    const float vm[4] = {m->vmax1, m->vmax2, m->vmax3, m->vmax4};
    const float am[4] = {m->amax1, m->amax2, m->amax3, m->amax4};
    const float jm[4] = {m->jmax1, m->jmax2, m->jmax3, m->jmax4};
    const float qn[4] = {m->qmin1, m->qmin2, m->qmin3, m->qmin4};
    const float qx[4] = {m->qmax1, m->qmax2, m->qmax3, m->qmax4};
    switch (m->item >> 4) {
    case 0:
        switch (m->item) {
        case PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE:
            if (!in(m->ratio, 0.0f, 0.99f)) return -1;
            c->pc.ratio = (pb_real_t)m->ratio;
            return 0;
        case PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE:
            if (m->rate_hz < 50u || m->rate_hz > 20000u) return -1;
            c->pc.rate_hz = m->rate_hz;
            return 0;
        case PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE:
            if (m->min_ramp_ticks > 1000u) return -1;
            c->pc.min_ramp_ticks = m->min_ramp_ticks;
            return 0;
        default: /* HB_TIMEOUT_MS */
            if (m->hb_timeout_ms > 60000u) return -1;
            c->hb_timeout_ms = m->hb_timeout_ms;
            return 0;
        }
    case 1:
        if (!(vm[j] > 0.0f && vm[j] <= 393.0f)) return -1;
        c->pc.vmax_deg_s[j] = (pb_real_t)vm[j];
        return 0;
    case 2:
        if (!(am[j] > 0.0f && am[j] <= 3930.0f)) return -1;
        c->pc.amax_deg_s2[j] = (pb_real_t)am[j];
        return 0;
    case 3:
        if (!(jm[j] == 0.0f || (jm[j] > 0.0f && jm[j] <= 1e7f))) return -1;
        c->pc.jmax_deg_s3[j] = (pb_real_t)jm[j];
        return 0;
    case 4:
        if (!in(qn[j], POS_MIN_DEG, POS_MAX_DEG)) return -1;
        c->qmin[j] = qn[j];
        return 0;
    default:
        if (!in(qx[j], POS_MIN_DEG, POS_MAX_DEG)) return -1;
        c->qmax[j] = qx[j];
        return 0;
    }
}

static void on_config(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_config_t m;
    if (len != PARABLEND_CAN_CONFIG_LENGTH) {
        reject(a, id, R_(BAD_LENGTH), 0u, 0u, PARABLEND_CAN_CONFIG_LENGTH);
        return;
    }
    memset(&m, 0, sizeof m);
    (void)parablend_can_config_unpack(&m, d, len);
    if (moving(a)) {
        reject(a, id, R_(CONFIG_WHILE_MOVING), m.item, 0u, a->state);
        return;
    }
    if (!(a->state == ST_IDLE || a->state == ST_CONFIGURED || a->state == ST_FINISHED)) {
        reject(a, id, R_(BAD_STATE), m.item, 0u, a->state);
        return;
    }
    if (m.item != PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE) {
        const int i = item_index(m.item);
        if (i < 0) {
            reject(a, id, R_(UNKNOWN_VALUE), m.item, 0u, 0u);
        } else if (stage_item(&a->staged, &m) != 0) {
            reject(a, id, R_(VALUE_RANGE), m.item, 0u, 0u);
        } else {
            a->items_set |= (uint32_t)1u << (unsigned)i;
        }
        return;
    }
    /* COMMIT (C5) */
    if (m.commit_version != PB_PROTO_VERSION) {
        reject(a, id, R_(VERSION_MISMATCH), m.item, 0u, PB_PROTO_VERSION);
        return;
    }
    for (int i = 0; i < PB_APP_N_ITEMS; i++) {
        if (!(a->items_set & ((uint32_t)1u << (unsigned)i))) {
            reject(a, id, R_(CONFIG_INCOMPLETE), 0u, 0u, index_item(i));
            return;
        }
    }
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        if (!(a->staged.qmin[j] < a->staged.qmax[j])) {
            reject(a, id, R_(VALUE_RANGE), m.item, 0u, (uint16_t)(PARABLEND_CAN_CONFIG_ITEM_QMIN1_CHOICE + (unsigned)j));
            return;
        }
    }
    if (pb_config_check(&a->staged.pc) != PB_OK) {
        reject(a, id, R_(VALUE_RANGE), m.item, 0u, 0u);
        return;
    }
    a->active = a->staged;
    a->cfg_valid = 1u;
    set_state(a, ST_CONFIGURED);
    a->status_due = 1u;
}

/* ---- waypoints ---------------------------------------------------------- */

static void on_waypoint(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_reject_t rej;
    pb_proto_waypoint_t w;
    pb_waypoint_t wp;
    const int rc = pb_proto_wp_feed(&a->wpa, d, len, &w, &rej);
    if (rc < 0) {
        reject(a, id, rej.reason, rej.selector, rej.seq, rej.info);
        return;
    }
    if (rc != PB_PROTO_WP_DONE) {
        return;
    }
    /* Checks on the complete waypoint, in the order of section 5. */
    const uint8_t sel = PARABLEND_CAN_WAYPOINT_PART_SPEED_CHOICE;
    const int open_ok = a->state == ST_CONFIGURED || a->state == ST_FINISHED;
    const int more_ok = (a->state == ST_READY || a->state == ST_RUNNING) && !a->eos;
    if (w.seq == 0u ? !open_ok : !more_ok) {
        reject(a, id, R_(BAD_STATE), sel, w.seq, a->state);
        return;
    }
    const uint16_t expect = (uint16_t)(a->last_seq + 1u);
    if (w.seq != 0u && w.seq != expect) {
        reject(a, id, R_(SEQUENCE), sel, w.seq, expect);
        return;
    }
    pb_proto_to_waypoint(&w, &wp);
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        if (!((pb_real_t)a->active.qmin[j] <= wp.q_deg[j] && wp.q_deg[j] <= (pb_real_t)a->active.qmax[j])) {
            reject(a, id, R_(POSITION_LIMIT), sel, w.seq, (uint16_t)(j + 1));
            return;
        }
    }
    if (w.seq == 0u) {
        for (int j = 0; j < PB_PROTO_JOINTS; j++) {
            if (a->held_valid && PB_FABS(wp.q_deg[j] - a->held_q[j]) > PB_R(1.01e-4)) {
                reject(a, id, R_(START_MISMATCH), 0u, w.seq, (uint16_t)(j + 1));
                return;
            }
        }
        const int ri = pb_init(&a->pl, &a->active.pc, wp.q_deg);
        if (ri != PB_OK) {
            reject(a, id, R_(PLANNER_ERROR), sel, w.seq, (uint16_t)(-ri));
            return;
        }
        a->last_seq = 0u;
        a->reached_seq = 0u; /* C7 */
        a->seq_head = a->seq_count = 0u;
        a->eos = a->saturated = a->starved = a->lockstep = 0u;
        a->sat_ticks = a->late_ticks = 0u;
        a->sp_tick = 0u;
        set_state(a, ST_READY);
        hb_restart(a);
        a->status_due = 1u;
        return;
    }
    if (pb_free_slots(&a->pl) == 0u) {
        reject(a, id, R_(NO_FREE_SLOT), sel, w.seq, 0u);
        return;
    }
    const int rp = pb_push(&a->pl, &wp);
    if (rp == PB_ERR_RANGE) {
        reject(a, id, R_(SEGMENT_TOO_LONG), sel, w.seq, 0u);
        return;
    }
    if (rp != PB_OK) {
        reject(a, id, R_(PLANNER_ERROR), sel, w.seq, (uint16_t)(-rp));
        return;
    }
    a->seq_fifo[(a->seq_head + a->seq_count) % PB_RING_CAP] = w.seq;
    a->seq_count++;
    a->last_seq = w.seq;
    a->status_due = 1u;
}

/* ---- control, heartbeat, sync ------------------------------------------- */

static void on_control(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_control_t m;
    if (len != PARABLEND_CAN_CONTROL_LENGTH) {
        reject(a, id, R_(BAD_LENGTH), 0u, 0u, PARABLEND_CAN_CONTROL_LENGTH);
        return;
    }
    (void)parablend_can_control_unpack(&m, d, len);
    switch (m.command) { /* stops: never refused, whatever else the frame says */
    case PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE:
        fault(a, PARABLEND_CAN_STATUS_FAULT_CODE_QUICK_STOP_CHOICE);
        return;
    case PARABLEND_CAN_CONTROL_COMMAND_STOP_CHOICE:
        if (a->state == ST_READY) {
            set_state(a, ST_CONFIGURED); /* stream dropped */
        } else if (a->state == ST_RUNNING) {
            if (!a->eos) {
                (void)pb_end_stream(&a->pl); /* C8 */
            }
            set_state(a, ST_STOPPING);
        }
        return;
    default: break;
    }
    if (!parablend_can_control_command_is_in_range(m.command)) {
        reject(a, id, R_(UNKNOWN_VALUE), m.command, 0u, 0u);
        return;
    }
    if (m.proto_version != PB_PROTO_VERSION) {
        reject(a, id, R_(VERSION_MISMATCH), m.command, 0u, PB_PROTO_VERSION);
        return;
    }
    switch (m.command) {
    case PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE:
        if (!parablend_can_control_start_mode_is_in_range(m.start_mode)) {
            reject(a, id, R_(UNKNOWN_VALUE), m.start_mode, 0u, 0u);
        } else if (a->state != ST_READY) {
            reject(a, id, R_(BAD_STATE), m.command, 0u, a->state);
        } else {
            a->lockstep = (uint8_t)(m.start_mode == PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
            a->clk_progress = 0u;
            set_state(a, ST_RUNNING);
        }
        return;
    case PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE:
        if (!((a->state == ST_READY || a->state == ST_RUNNING) && !a->eos)) {
            reject(a, id, R_(BAD_STATE), m.command, 0u, a->state);
        } else {
            const int rc = pb_end_stream(&a->pl);
            if (rc != PB_OK) {
                reject(a, id, R_(PLANNER_ERROR), m.command, 0u, (uint16_t)(-rc));
            } else {
                a->eos = 1u;
                a->status_due = 1u;
            }
        }
        return;
    default: /* FAULT_RESET; elsewhere no effect */
        if (a->state == ST_FAULTED) {
            a->fault = PARABLEND_CAN_STATUS_FAULT_CODE_NONE_CHOICE;
            set_state(a, a->cfg_valid ? ST_CONFIGURED : ST_IDLE);
        }
        return;
    }
}

static void on_heartbeat(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_heartbeat_t m;
    if (len != PARABLEND_CAN_HEARTBEAT_LENGTH) {
        reject(a, id, R_(BAD_LENGTH), 0u, 0u, PARABLEND_CAN_HEARTBEAT_LENGTH);
        return;
    }
    (void)parablend_can_heartbeat_unpack(&m, d, len);
    if (m.proto_version != PB_PROTO_VERSION) {
        reject(a, id, R_(VERSION_MISMATCH), 0u, 0u, PB_PROTO_VERSION);
        return;
    }
    hb_restart(a);
}

static void on_sync(pb_app_t *a, uint32_t id, uint8_t len)
{
    if (len != PARABLEND_CAN_SYNC_LENGTH) {
        reject(a, id, R_(BAD_LENGTH), 0u, 0u, PARABLEND_CAN_SYNC_LENGTH);
    } else if (!moving(a) || !a->lockstep) {
        reject(a, id, R_(BAD_STATE), 0u, 0u, a->state);
    } else if (a->sp_pending > 0u) {
        reject(a, id, R_(BUSY), 0u, 0u, 0u);
    } else {
        motion_tick(a);
        clock_tick(a);
    }
}

static void on_frame(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    const uint32_t dbc = pb_proto_dbc_id(a->base, id);
    switch (dbc) {
    case PARABLEND_CAN_CONTROL_FRAME_ID: on_control(a, id, d, len); break;
    case PARABLEND_CAN_SYNC_FRAME_ID: on_sync(a, id, len); break;
    case PARABLEND_CAN_HEARTBEAT_FRAME_ID: on_heartbeat(a, id, d, len); break;
    case PARABLEND_CAN_WAYPOINT_FRAME_ID: on_waypoint(a, id, d, len); break;
    case PARABLEND_CAN_CONFIG_FRAME_ID: on_config(a, id, d, len); break;
    default:
        if (dbc >= PARABLEND_CAN_CONFIG_FRAME_ID + 1u) { /* reserved 0xC..0xF */
            reject(a, id, R_(UNKNOWN_ID), 0u, 0u, (uint16_t)(dbc - PB_PROTO_DBC_BASE));
        } /* else another block, or a device -> host offset: ignored (C10) */
        break;
    }
}

/* ---- public ------------------------------------------------------------- */

int pb_app_init(pb_app_t *app, const pb_port_t *port, uint32_t base)
{
    if (app == NULL || port == NULL || port->can_send == NULL || port->can_recv == NULL ||
        !pb_proto_base_ok(base)) {
        return PB_ERR_ARG;
    }
    memset(app, 0, sizeof *app);
    app->port = *port;
    app->base = base;
    pb_config_default(&app->staged.pc);
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        app->staged.qmin[j] = -180.0f;
        app->staged.qmax[j] = 180.0f;
    }
    app->active = app->staged;
    app->state = ST_IDLE;
    app->last_seq = NO_SEQ;
    app->reached_seq = NO_SEQ;
    pb_proto_wp_asm_init(&app->wpa);
    app->status_due = 1u; /* announce the boot */
    return PB_OK;
}

int pb_app_poll(pb_app_t *app)
{
    if (app == NULL) {
        return PB_ERR_ARG;
    }
    int n = 0;
    /* Bounded: at most 4 * PB_RING_CAP * 3 frames per call keeps the caller's loop live. */
    for (int i = 0; i < 4 * PB_RING_CAP * 3; i++) {
        uint32_t id = 0u;
        uint8_t d[8] = {0};
        uint8_t len = 0u;
        flush_setpoints(app);
        const int rc = app->port.can_recv(app->port.ctx, &id, d, &len);
        if (rc == 0) {
            break;
        }
        if (rc < 0) {
            if (rc == -PB_PORT_EOVERFLOW && app->rx_overflows < 255u) {
                app->rx_overflows++;
            }
            continue;
        }
        n++;
        on_frame(app, id, d, len > 8u ? 8u : len);
    }
    check_heartbeat(app);
    flush(app);
    return n;
}

int pb_app_tick(pb_app_t *app)
{
    if (app == NULL) {
        return PB_ERR_ARG;
    }
    check_heartbeat(app);
    if (!(moving(app) && app->lockstep)) { /* C1 */
        if (moving(app)) {
            motion_tick(app);
        }
        clock_tick(app);
    }
    flush(app);
    return app->state;
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
