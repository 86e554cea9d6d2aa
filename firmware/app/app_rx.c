/// parablend application layer, receiving: the RX drain (pb_app_poll), the
/// dispatch of host frames by offset, and the decoding of CONTROL, SYNC and
/// HEARTBEAT into the events of the state table (app_state.c decides; this
/// file only checks the frame itself and sends the REJECT).
#include "app_internal.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#include <string.h>

/* 1 if the frame has its DBC length; else the BAD_LENGTH REJECT (Info =
 * the length expected, docs/protocol.md section 8) and 0. */
static int length_ok(pb_app_t *a, uint32_t id, uint8_t len, uint8_t want)
{
    if (len != want) {
        pb_appi_reject(a, id, R_(BAD_LENGTH), 0u, 0u, want);
        return 0;
    }
    return 1;
}

static void on_control(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_control_t m;
    memset(&m, 0, sizeof m);
    m.command = len > 0u ? d[0] : 0u; /* Command is byte 0 (DBC); a stop needs nothing else (C4) */
    const int is_stop = m.command == PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE ||
                        m.command == PARABLEND_CAN_CONTROL_COMMAND_STOP_CHOICE;
    if (!is_stop && len != PARABLEND_CAN_CONTROL_LENGTH) {
        pb_appi_reject(a, id, R_(BAD_LENGTH), 0u, 0u, PARABLEND_CAN_CONTROL_LENGTH);
        return;
    }
    if (len == PARABLEND_CAN_CONTROL_LENGTH) {
        (void)parablend_can_control_unpack(&m, d, len);
    }
    switch (m.command) { /* stops: never refused, whatever else the frame says */
    case PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE:
        if (pb_appi_ev_quick_stop(a)) {
            pb_appi_stream_dropped(a);
        }
        return;
    case PARABLEND_CAN_CONTROL_COMMAND_STOP_CHOICE:
        if (pb_appi_ev_stop(a)) {
            pb_appi_stream_dropped(a);
        }
        return;
    default: break;
    }
    if (!parablend_can_control_command_is_in_range(m.command)) {
        pb_appi_reject(a, id, R_(UNKNOWN_VALUE), m.command, 0u, 0u);
        return;
    }
    if (m.proto_version != PB_PROTO_VERSION) {
        pb_appi_reject(a, id, R_(VERSION_MISMATCH), m.command, 0u, PB_PROTO_VERSION);
        return;
    }
    if (m.command == PARABLEND_CAN_CONTROL_COMMAND_REPORT_CHOICE) {
        pb_appi_report_request(a); /* any state, any session: it changes nothing (C18) */
        return;
    }
    if (m.command != PARABLEND_CAN_CONTROL_COMMAND_FAULT_RESET_CHOICE && m.session != a->session) {
        pb_appi_reject(a, id, R_(SESSION), m.command, 0u, a->session); /* C14 */
        return;
    }
    switch (m.command) {
    case PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE: {
        if (!parablend_can_control_start_mode_is_in_range(m.start_mode)) {
            pb_appi_reject(a, id, R_(UNKNOWN_VALUE), m.start_mode, 0u, 0u);
            return;
        }
        const uint8_t reason = pb_appi_ev_start(a, m.start_mode == PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
        if (reason != 0u) {
            pb_appi_reject(a, id, reason, m.command, 0u, a->state);
        }
        return;
    }
    case PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE: {
        int prc = PB_OK;
        const uint8_t reason = pb_appi_ev_end_stream(a, &prc);
        if (reason == R_(PLANNER_ERROR)) {
            pb_appi_reject(a, id, reason, m.command, 0u, (uint16_t)(-prc));
        } else if (reason != 0u) {
            pb_appi_reject(a, id, reason, m.command, 0u, a->state);
        }
        return;
    }
    default: /* FAULT_RESET */
        pb_appi_ev_fault_reset(a);
        return;
    }
}

static void on_heartbeat(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_heartbeat_t m;
    if (!length_ok(a, id, len, PARABLEND_CAN_HEARTBEAT_LENGTH)) {
        return;
    }
    (void)parablend_can_heartbeat_unpack(&m, d, len);
    if (m.proto_version != PB_PROTO_VERSION) {
        pb_appi_reject(a, id, R_(VERSION_MISMATCH), 0u, 0u, PB_PROTO_VERSION);
        return;
    }
    pb_appi_hb_restart(a);
}

static void on_sync(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_sync_t m;
    if (!length_ok(a, id, len, PARABLEND_CAN_SYNC_LENGTH)) {
        return;
    }
    (void)parablend_can_sync_unpack(&m, d, len);
    if (m.session != a->session) {
        pb_appi_reject(a, id, R_(SESSION), 0u, 0u, a->session); /* another host's clock (C14) */
    } else if (!pb_appi_sync_ticks(a)) {
        pb_appi_reject(a, id, R_(BAD_STATE), 0u, 0u, a->state);
    } else if (a->sp_pending > 0u) {
        pb_appi_reject(a, id, R_(BUSY), 0u, 0u, 0u);
    } else {
        pb_appi_sync_tick(a); /* planning context: plans, then ticks (C17) */
        pb_appi_clock_tick(a);
    }
}

static void on_frame(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    const uint32_t dbc = pb_proto_dbc_id(a->base, id);
    switch (dbc) {
    case PARABLEND_CAN_CONTROL_FRAME_ID: on_control(a, id, d, len); break;
    case PARABLEND_CAN_SYNC_FRAME_ID: on_sync(a, id, d, len); break;
    case PARABLEND_CAN_HEARTBEAT_FRAME_ID: on_heartbeat(a, id, d, len); break;
    case PARABLEND_CAN_WAYPOINT_FRAME_ID: pb_appi_on_waypoint(a, id, d, len); break;
    case PARABLEND_CAN_CONFIG_FRAME_ID: pb_appi_on_config(a, id, d, len); break;
    default:
        if (dbc > PARABLEND_CAN_REPORT_FRAME_ID) { /* reserved 0xE..0xF */
            pb_appi_reject(a, id, R_(UNKNOWN_ID), 0u, 0u, (uint16_t)(dbc - PB_PROTO_DBC_BASE));
        } /* else another block, or a device -> host offset: ignored (C10) */
        break;
    }
}

int pb_app_poll(pb_app_t *app)
{
    if (app == NULL) {
        return PB_ERR_ARG;
    }
    int n = 0;
    /* Bounded: at most 4 * PB_RING_CAP * 3 frames per call keeps the caller's
     * loop live. The planning context (app.h C17): the tick is held off one
     * frame at a time, and let in around every planner call. */
    pb_appi_lock(app);
    for (int i = 0; i < 4 * PB_RING_CAP * 3; i++) {
        uint32_t id = 0u;
        uint8_t d[8] = {0};
        uint8_t len = 0u;
        pb_appi_unlock(app); /* the tick's window between two frames */
        pb_appi_lock(app);
        pb_appi_flush_setpoints(app);
        const int rc = app->port.can_recv(app->port.ctx, &id, d, &len);
        if (rc == 0) {
            break;
        }
        if (rc < 0) {
            if (rc == -PB_PORT_EOVERFLOW && app->rx_overflows < 255u) {
                app->rx_overflows++;
            } else if (rc == -PB_PORT_EIO) {
                pb_appi_settle_port(app, rc); /* bus-off (C3) */
                break;
            }
            continue; /* ELINK: the link went down; read on (C3) */
        }
        n++;
        on_frame(app, id, d, len > 8u ? 8u : len);
        pb_appi_settle_port(app, PB_OK); /* an EIO in answering it faults now (C3) */
    }
    pb_appi_check_heartbeat(app);
    pb_appi_flush(app);
    pb_appi_unlock(app);
    (void)pb_app_plan(app); /* the next segment, before the running one ends */
    return n;
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
