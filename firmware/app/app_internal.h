/// parablend application layer, private: what the app_*.c files share. Not
/// part of the API (parablend/app.h is), so it lives here, not in include/.
///
/// One job per file; calls go one way only, down this list (a file calls
/// the files below it, never one above):
///   app_rx.c      RX drain (pb_app_poll), frame dispatch, decoding of
///                 CONTROL, SYNC and HEARTBEAT into the events of app_state.c
///   app_config.c  CONFIG items staged, COMMIT checked (then app_state.c)
///   app_tick.c    the clock (pb_app_tick, pb_app_on_timer), motion ticks,
///                 periods, the timer statistics (pb_app_timing)
///   app_stream.c  WAYPOINT assembly and checks, the Seq FIFO, reached Seqs
///   app_state.c   the state table of docs/protocol.md section 6: every
///                 state change, the heartbeat, the faults
///   app_tx.c      everything sent: SETPOINT, REJECT, STATUS, PROGRESS,
///                 TIMING, REPORT, and the retries of what is still due
///
/// Every declaration is pb_appi_* so that nothing collides with the names of
/// an MCU vendor's code once the layer is linked into a firmware image.
#ifndef PARABLEND_APP_INTERNAL_H
#define PARABLEND_APP_INTERNAL_H

#include "parablend/app.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#define ST_IDLE PARABLEND_CAN_STATUS_STATE_IDLE_CHOICE
#define ST_CONFIGURED PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE
#define ST_READY PARABLEND_CAN_STATUS_STATE_READY_CHOICE
#define ST_RUNNING PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE
#define ST_STOPPING PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE
#define ST_FINISHED PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE
#define ST_FAULTED PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE

#define R_(name) PARABLEND_CAN_REJECT_REASON_##name##_CHOICE
#define NO_SEQ 0xFFFFu

/* Inline: asked on nearly every frame and tick, and a one-liner. */
static inline int pb_appi_moving(const pb_app_t *a)
{
    return a->state == ST_RUNNING || a->state == ST_STOPPING;
}

/* The two contexts (app.h C17): the planning context holds off the tick
 * around its work on the app's state, and lets it in around planner calls. */
static inline void pb_appi_lock(pb_app_t *a)
{
    if (a->port.tick_lock != NULL) {
        a->port.tick_lock(a->port.ctx);
    }
}

static inline void pb_appi_unlock(pb_app_t *a)
{
    if (a->port.tick_unlock != NULL) {
        a->port.tick_unlock(a->port.ctx);
    }
}

/* ---- app_tick.c: motion ------------------------------------------------- */

/// One motion tick: pb_tick, the 4 SETPOINT frames, Seq bookkeeping.
void pb_appi_motion_tick(pb_app_t *a);
/// A SYNC's motion tick (lockstep, in pb_app_poll): pb_service, then
/// pb_appi_motion_tick (C17).
void pb_appi_sync_tick(pb_app_t *a);
/// One tick of the clock of the periodic frames (C1).
void pb_appi_clock_tick(pb_app_t *a);

/* ---- app_config.c, app_stream.c: frame handlers (len <= 8) -------------- */

void pb_appi_on_config(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len);
void pb_appi_on_waypoint(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len);
/// After a motion tick: the waypoint the planner reports reached (its tag is
/// its Seq) is ReachedSeq (C7).
void pb_appi_stream_reached(pb_app_t *a, const pb_setpoint_t *sp);
/// After pb_stop()/pb_quick_stop() dropped queued waypoints (C8, C13).
void pb_appi_stream_dropped(pb_app_t *a);

/* ---- app_state.c: the state table (docs/protocol.md section 6) --------- */

/// Boot: IDLE, no fault, a STATUS due.
void pb_appi_ev_boot(pb_app_t *a);
/// Refusal of a CONFIG item or COMMIT in this state: 0 (accepted),
/// CONFIG_WHILE_MOVING or BAD_STATE.
uint8_t pb_appi_config_refusal(const pb_app_t *a);
/// A valid COMMIT: CONFIGURED, bound to session (C14).
void pb_appi_ev_commit(pb_app_t *a, uint16_t session);
/// 1 if a waypoint may come now: Seq 0 (opening) or the next Seq.
int pb_appi_wp_accepted(const pb_app_t *a, int opening);
/// Seq 0 accepted (the planner is initialised at it): READY, a new stream.
void pb_appi_ev_stream_open(pb_app_t *a);
/// START; 0, or BAD_STATE.
uint8_t pb_appi_ev_start(pb_app_t *a, int lockstep);
/// END_STREAM (C16); 0, BAD_STATE, or PLANNER_ERROR with *planner_rc.
uint8_t pb_appi_ev_end_stream(pb_app_t *a, int *planner_rc);
/// STOP (C8), never refused. 1 if queued waypoints were dropped.
int pb_appi_ev_stop(pb_app_t *a);
/// QUICK_STOP (C13), never refused. 1 if queued waypoints were dropped.
int pb_appi_ev_quick_stop(pb_app_t *a);
/// FAULT_RESET.
void pb_appi_ev_fault_reset(pb_app_t *a);
/// 1 if a SYNC ticks now (lockstep stream); else 0.
int pb_appi_sync_ticks(const pb_app_t *a);
/// The result of pb_tick() in a motion tick: Starved, FINISHED, the fault
/// at rest (C9, C13), PLANNER_ERROR for an error.
void pb_appi_ev_tick_result(pb_app_t *a, int rc);
/// Faults the device if the heartbeat timed out (C9).
void pb_appi_check_heartbeat(pb_app_t *a);
/// A valid HEARTBEAT: the timeout counts from now.
void pb_appi_hb_restart(pb_app_t *a);
/// A port error the app cannot wait out (EIO, C3): FAULTED CAN_ERROR, and
/// the same for an EIO that app_tx.c latched (bus_error) since.
void pb_appi_settle_port(pb_app_t *a, int port_rc);
/// The end of every poll/tick: what is due goes out (app_tx.c); an EIO in
/// doing so faults the device, whose FAULTED STATUS then goes out too.
void pb_appi_flush(pb_app_t *a);
/// The active RateHz, 1000 before any configuration (C1).
uint32_t pb_appi_rate_hz(const pb_app_t *a);

/* ---- app_tx.c: sending -------------------------------------------------- */

/// Sends one frame of the DBC (id with base 0x100); an EIO (any error but
/// EBUSY or ELINK) is latched in bus_error for app_state.c (C3). Returns the
/// port's result.
int pb_appi_send(pb_app_t *a, uint32_t dbc_id, const uint8_t *d, uint8_t len);
/// One REJECT of the frame can_id (docs/protocol.md section 8).
void pb_appi_reject(pb_app_t *a, uint32_t can_id, uint8_t reason, uint8_t sel, uint16_t seq, uint16_t info);
/// Queues what is left of the last tick's setpoint frames (J1 first).
void pb_appi_flush_setpoints(pb_app_t *a);
/// CONTROL REPORT (C18): STATUS, PROGRESS, TIMING and the REPORT frames due.
void pb_appi_report_request(pb_app_t *a);
/// Setpoints, then whatever TIMING, STATUS, PROGRESS and REPORT are due
/// (C2, C3, C17), stopping at the first EIO.
void pb_appi_tx_flush(pb_app_t *a);

#endif
#endif
