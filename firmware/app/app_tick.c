/// parablend application layer, the clock: the tick context (app.h C1,
/// C17: pb_app_on_timer, pb_app_tick), motion ticks, the periods of
/// STATUS/PROGRESS/TIMING, the timer statistics (pb_app_timing); and
/// pb_app_step, the same tick for a caller with one context. What a tick's
/// result does to the state is app_state.c's (pb_appi_ev_tick_result).
#include "app_internal.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#include <string.h>

void pb_appi_motion_tick(pb_app_t *a)
{
    pb_setpoint_t sp;
    const int rc = pb_tick(&a->pl, &sp);
    if (rc < 0) {
        pb_appi_ev_tick_result(a, rc); /* FAULTED, no setpoints */
        return;
    }
    /* Telemetry every N ticks (C19): every tick is computed and counted, its
     * frames queued on a multiple of N and on the tick that ends at rest. */
    const uint32_t every = a->active.telemetry_every;
    const int send = every <= 1u || sp.tick % every == 0u || rc == PB_FINISHED;
    uint8_t data[PB_PROTO_JOINTS][8];
    const unsigned sat = pb_proto_pack_setpoint(&sp, data);
    if (send) {
        if (a->sp_pending > 0u) {
            /* the last sent tick's frames never all went out (C3) */
            if (a->late_ticks < 255u) {
                a->late_ticks++;
            }
            if (a->lost_ticks < UINT32_MAX) {
                a->lost_ticks++;
            }
        }
        memcpy(a->sp_data, data, sizeof data);
        a->sp_pending = (uint8_t)PB_PROTO_JOINTS;
    }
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
    pb_appi_flush_setpoints(a);

    pb_appi_stream_reached(a, &sp);
    pb_appi_ev_tick_result(a, rc);
    pb_appi_settle_port(a, PB_OK); /* an EIO on the setpoints faults now (C3) */
    if (++a->clk_progress >= (pb_appi_rate_hz(a) / 100u > 0u ? pb_appi_rate_hz(a) / 100u : 1u)
        || a->lockstep) {
        a->progress_due = 1u; /* lockstep: every tick (C12) */
    }
}

void pb_appi_sync_tick(pb_app_t *a)
{
    /* A SYNC's tick runs in the planning context (pb_app_poll, C17), so the
     * segment it may start is planned first, as pb_app_step does. */
    pb_appi_unlock(a);
    (void)pb_service(&a->pl);
    pb_appi_lock(a);
    pb_appi_motion_tick(a);
}

/* Periodic STATUS (and PROGRESS while moving) on the clock of C1. */
void pb_appi_clock_tick(pb_app_t *a)
{
    const uint32_t sp = pb_appi_rate_hz(a) / 10u;
    if (++a->clk_status >= (sp > 0u ? sp : 1u)) {
        a->status_due = 1u;
        if (pb_appi_moving(a)) {
            a->timing_due = 1u; /* with each periodic STATUS (C11) */
        }
    }
}

int pb_app_tick(pb_app_t *app)
{
    if (app == NULL) {
        return PB_ERR_ARG;
    }
    /* The tick context (C17): no planning, no frames read, no heartbeat
     * (that is pb_app_poll's); the motion tick only selects and evaluates
     * what the planning side prepared (planner.h T1). */
    if (!pb_appi_sync_ticks(app)) { /* C1: not a lockstep stream */
        if (pb_appi_moving(app)) {
            pb_appi_motion_tick(app);
        }
        pb_appi_clock_tick(app);
    }
    pb_appi_flush(app);
    return PB_OK;
}

int pb_app_step(pb_app_t *app)
{
    if (app == NULL) {
        return PB_ERR_ARG;
    }
    pb_appi_check_heartbeat(app);
    (void)pb_app_plan(app);
    return pb_app_tick(app);
}

int pb_app_on_timer(pb_app_t *app, uint32_t expirations, uint32_t latency_us)
{
    if (app == NULL) {
        return PB_ERR_ARG;
    }
    if (expirations == 0u) {
        return PB_OK;
    }
    pb_app_timing(app, expirations - 1u, latency_us);
    for (uint32_t i = 0; i < expirations; i++) {
        (void)pb_app_tick(app); /* cannot fail: app is not NULL */
    }
    return PB_OK;
}

void pb_app_timing(pb_app_t *app, uint32_t missed_ticks, uint32_t latency_us)
{
    /* Only the timer-driven motion clock has deadlines worth reporting (C11). */
    if (app == NULL || !pb_appi_moving(app) || app->lockstep) {
        return;
    }
    app->tm_missed_ticks = missed_ticks > UINT32_MAX - app->tm_missed_ticks ? UINT32_MAX
                                                                            : app->tm_missed_ticks + missed_ticks;
    if (latency_us > app->tm_worst_lat_us) {
        app->tm_worst_lat_us = latency_us;
    }
    /* Stop the mean at 2^32 - 1 wake-ups (years at 20 kHz) rather than wrap;
     * 2^32 latencies of < 2^32 us each cannot overflow the 64-bit sum. */
    if (app->tm_wakeups < UINT32_MAX) {
        app->tm_wakeups++;
        app->tm_sum_lat_us += latency_us;
    }
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
