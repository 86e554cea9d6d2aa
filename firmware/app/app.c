/// parablend application layer: see parablend/app.h and docs/protocol.md.
/// This file: boot (pb_app_init), the planning step (pb_app_plan) and the
/// accessors a port reads the device through (the other files:
/// app_internal.h).
#include "app_internal.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#include <string.h>

int pb_app_init(pb_app_t *app, const pb_port_t *port, uint32_t base)
{
    if (app == NULL || port == NULL || port->can_send == NULL || port->can_recv == NULL ||
        !pb_proto_base_ok(base)) {
        return PB_ERR_ARG;
    }
    memset(app, 0, sizeof *app);
    app->port = *port;
    app->base = base;
    /* The defaults of the items a host need not send (C5, docs/protocol.md
     * section 3, CONFIG): the paper's Ratio 0.8, RateHz 1000, MinRampTicks 4,
     * JmaxN 0 (pb_config_default); HbTimeoutMs 0 (off, the memset); QminN and
     * QmaxN the DBC's range of the items, the Pos range: no limit beyond what
     * a WAYPOINT can carry. VmaxN and AmaxN must be sent. */
    pb_config_default(&app->staged.pc);
    app->staged.telemetry_every = 1u; /* every tick (C19) */
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        app->staged.qmin[j] = -209.7152f;
        app->staged.qmax[j] = 209.7151f;
    }
    app->active = app->staged;
    pb_appi_ev_boot(app); /* IDLE, announced */
    app->last_seq = NO_SEQ;
    app->reached_seq = NO_SEQ;
    pb_proto_wp_asm_init(&app->wpa);
    return PB_OK;
}

int pb_app_plan(pb_app_t *app)
{
    if (app == NULL) {
        return PB_ERR_ARG;
    }
    /* Only while a stream is open: its error is the tick's to report
     * (PLANNER_ERROR when the segment is due, planner.h T4). */
    return pb_service(&app->pl);
}

/* The accessors of app.h: what a port may read of the private pb_app_t. */

int pb_app_state(const pb_app_t *app)
{
    return app != NULL ? (int)app->state : PB_ERR_ARG;
}

int pb_app_fault_code(const pb_app_t *app)
{
    return app != NULL ? (int)app->fault : PB_ERR_ARG;
}

int pb_app_is_lockstep(const pb_app_t *app)
{
    return app != NULL ? (int)app->lockstep : PB_ERR_ARG;
}

uint32_t pb_app_rate_hz(const pb_app_t *app)
{
    return app != NULL ? pb_appi_rate_hz(app) : 1000u;
}

uint32_t pb_app_lost_ticks(const pb_app_t *app)
{
    return app != NULL ? app->lost_ticks : 0u;
}

uint32_t pb_app_late_ticks(const pb_app_t *app)
{
    return app != NULL ? app->late_ticks : 0u;
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
