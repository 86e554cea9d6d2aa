/// parablend application layer, the state machine: this file owns the state
/// table of docs/protocol.md section 6 and is the only one that changes
/// pb_app_t.state and .fault. Every event of the table is one function here
/// (pb_appi_ev_*), with the heartbeat timeout (C9) and the faults (C3, C9,
/// C13). It decides; app_tx.c below it sends, and the files above it
/// (app_rx.c, app_config.c, app_stream.c, app_tick.c) decode the frames and
/// ticks into these events.
#include "app_internal.h"

#if PB_JOINTS == PB_PROTO_JOINTS

/* Enters st; a change makes a STATUS due (C2), leaving RUNNING/STOPPING for
 * FINISHED/FAULTED the final TIMING (C11). */
static void set_state(pb_app_t *a, uint8_t st)
{
    if (pb_appi_moving(a) && (st == ST_FINISHED || st == ST_FAULTED)) {
        a->timing_due = 1u; /* the final numbers of the stream (C11) */
    }
    if (a->state != st) {
        a->state = st;
        a->status_due = 1u;
    }
}

/* FAULTED with this FaultCode; no more setpoints. */
static void fault(pb_app_t *a, uint8_t code)
{
    set_state(a, ST_FAULTED);
    a->fault = code;
    a->fault_pending = 0u;
    a->sp_pending = 0u; /* no more setpoints */
    a->status_due = 1u;
}

/* STOPPING with the code reported now; FAULTED on the tick the planner rests
 * (pb_appi_ev_tick_result). That tick's setpoints (at rest) are queued
 * first, or, with the TX queue full, retried after it like any pending
 * frames (C3; found by fuzzing, tests/fuzz/regressions). */
static void fault_at_rest(pb_app_t *a, uint8_t code)
{
    set_state(a, ST_STOPPING);
    a->fault = code;
    a->fault_pending = 1u;
    a->status_due = 1u;
}

void pb_appi_ev_boot(pb_app_t *a)
{
    a->state = ST_IDLE;
    a->fault = PARABLEND_CAN_STATUS_FAULT_CODE_NONE_CHOICE;
    a->status_due = 1u; /* announce the boot */
}

uint32_t pb_appi_rate_hz(const pb_app_t *a)
{
    return a->cfg_valid ? a->active.pc.rate_hz : 1000u;
}

uint8_t pb_appi_config_refusal(const pb_app_t *a)
{
    if (pb_appi_moving(a)) {
        return R_(CONFIG_WHILE_MOVING);
    }
    return (a->state == ST_IDLE || a->state == ST_CONFIGURED || a->state == ST_FINISHED) ? 0u : R_(BAD_STATE);
}

void pb_appi_ev_commit(pb_app_t *a, uint16_t session)
{
    a->active = a->staged;
    a->cfg_valid = 1u;
    a->session = session; /* the stream is bound to this host (C14) */
    set_state(a, ST_CONFIGURED);
    a->status_due = 1u;
}

int pb_appi_wp_accepted(const pb_app_t *a, int opening)
{
    if (opening) {
        return a->state == ST_CONFIGURED || a->state == ST_FINISHED;
    }
    return (a->state == ST_READY || a->state == ST_RUNNING) && !a->eos;
}

void pb_appi_ev_stream_open(pb_app_t *a)
{
    a->eos = a->saturated = a->starved = a->lockstep = 0u;
    a->sat_ticks = a->late_ticks = 0u;
    a->lost_ticks = 0u;
    a->sp_tick = 0u;
    set_state(a, ST_READY);
    pb_appi_hb_restart(a);
    a->status_due = 1u;
}

uint8_t pb_appi_ev_start(pb_app_t *a, int lockstep)
{
    if (a->state != ST_READY) {
        return R_(BAD_STATE);
    }
    a->lockstep = (uint8_t)(lockstep != 0);
    a->clk_progress = 0u;
    a->tm_missed_ticks = a->tm_worst_lat_us = a->tm_wakeups = 0u; /* since START (C11) */
    a->tm_sum_lat_us = 0u;
    set_state(a, ST_RUNNING);
    return 0u;
}

uint8_t pb_appi_ev_end_stream(pb_app_t *a, int *planner_rc)
{
    if (a->eos && (a->state == ST_READY || pb_appi_moving(a) || a->state == ST_FINISHED)) {
        a->status_due = 1u; /* a resend (C16): say EndOfStream again */
        return 0u;
    }
    if (!((a->state == ST_READY || a->state == ST_RUNNING) && !a->eos)) {
        return R_(BAD_STATE);
    }
    pb_appi_unlock(a); /* planning: lock-free with the tick (C17) */
    *planner_rc = pb_end_stream(&a->pl);
    pb_appi_lock(a);
    if (*planner_rc != PB_OK) {
        return R_(PLANNER_ERROR);
    }
    a->eos = 1u;
    a->status_due = 1u;
    return 0u;
}

int pb_appi_ev_stop(pb_app_t *a)
{
    int dropped = 0;
    if (a->state == ST_READY) {
        set_state(a, ST_CONFIGURED); /* stream dropped */
    } else if (a->state == ST_RUNNING) {
        /* C8: rest on a waypoint as soon as the plan allows (pb_stop);
         * should that fail, on the last one accepted. */
        pb_appi_unlock(a); /* planning: lock-free with the tick (C17) */
        if (pb_stop(&a->pl) == PB_OK) {
            dropped = 1;
        } else if (!a->eos) {
            (void)pb_end_stream(&a->pl);
        }
        pb_appi_lock(a);
        a->eos = 1u;
        set_state(a, ST_STOPPING);
    }
    return dropped;
}

int pb_appi_ev_quick_stop(pb_app_t *a)
{
    /* C13: moving, every joint brakes as fast as its limits allow
     * (pb_quick_stop), the code is reported at once, FAULTED at rest.
     * Nothing moving: FAULTED at once. */
    if (pb_appi_moving(a) && pb_quick_stop(&a->pl) == PB_OK) {
        a->eos = 1u;
        fault_at_rest(a, PARABLEND_CAN_STATUS_FAULT_CODE_QUICK_STOP_CHOICE);
        return 1; /* every queued Seq: never reached */
    }
    fault(a, PARABLEND_CAN_STATUS_FAULT_CODE_QUICK_STOP_CHOICE);
    return 0;
}

void pb_appi_ev_fault_reset(pb_app_t *a)
{
    if (a->state == ST_FAULTED) { /* elsewhere no effect */
        a->fault = PARABLEND_CAN_STATUS_FAULT_CODE_NONE_CHOICE;
        /* No stream is open any more: STATUS and PROGRESS say so, as after
         * boot (LastSeq/ReachedSeq "none"), not the faulted stream's flags.
         * Saturated stays, sticky until the next stream (docs/protocol.md). */
        a->lockstep = a->eos = a->starved = 0u;
        a->last_seq = NO_SEQ;
        a->reached_seq = NO_SEQ;
        set_state(a, a->cfg_valid ? ST_CONFIGURED : ST_IDLE);
    }
}

int pb_appi_sync_ticks(const pb_app_t *a)
{
    return pb_appi_moving(a) && a->lockstep;
}

void pb_appi_ev_tick_result(pb_app_t *a, int rc)
{
    if (rc < 0) {
        fault(a, PARABLEND_CAN_STATUS_FAULT_CODE_PLANNER_ERROR_CHOICE);
        return;
    }
    const uint8_t starved = (uint8_t)(rc == PB_STARVED);
    if (starved != a->starved) {
        a->starved = starved;
        a->status_due = 1u;
    }
    if (rc == PB_FINISHED) {
        a->starved = 0u;
        if (a->fault_pending) { /* at rest: now the fault (C9, C13) */
            a->fault_pending = 0u;
            set_state(a, ST_FAULTED);
        } else {
            set_state(a, ST_FINISHED);
        }
        a->progress_due = 1u;
    }
}

void pb_appi_check_heartbeat(pb_app_t *a)
{
    const uint32_t to = a->active.hb_timeout_ms;
    if (a->port.now_us == NULL || to == 0u || !(a->state == ST_READY || pb_appi_moving(a))) {
        return;
    }
    const uint32_t now = a->port.now_us(a->port.ctx);
    if (now - a->hb_last_us > to * 1000u && a->fault_pending == 0u) {
        /* C9: the host is gone. Not moving: fault at once. Moving: come to
         * rest on the last waypoint accepted, then fault (STOPPING reports
         * the code meanwhile): a lost host must not make the arm jump. */
        if (pb_appi_moving(a)) {
            if (!a->eos) {
                pb_appi_unlock(a); /* planning: lock-free with the tick (C17) */
                (void)pb_end_stream(&a->pl);
                pb_appi_lock(a);
                a->eos = 1u;
            }
            fault_at_rest(a, PARABLEND_CAN_STATUS_FAULT_CODE_HEARTBEAT_TIMEOUT_CHOICE);
        } else {
            fault(a, PARABLEND_CAN_STATUS_FAULT_CODE_HEARTBEAT_TIMEOUT_CHOICE);
        }
    }
}

void pb_appi_hb_restart(pb_app_t *a)
{
    if (a->port.now_us != NULL) {
        a->hb_last_us = a->port.now_us(a->port.ctx);
    }
}

void pb_appi_settle_port(pb_app_t *a, int port_rc)
{
    if (port_rc == PB_ERR_PORT_IO) {
        a->bus_error = 1u;
    }
    if (a->bus_error) {
        a->bus_error = 0u;
        if (a->state != ST_FAULTED) {
            fault(a, PARABLEND_CAN_STATUS_FAULT_CODE_CAN_ERROR_CHOICE); /* bus-off or similar: C3 */
        }
    }
}

void pb_appi_flush(pb_app_t *a)
{
    pb_appi_tx_flush(a);
    if (a->bus_error) {
        pb_appi_settle_port(a, 0);
        pb_appi_tx_flush(a); /* the FAULTED STATUS, if the port takes it */
        a->bus_error = 0u;   /* a second EIO: FAULTED already */
    }
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
