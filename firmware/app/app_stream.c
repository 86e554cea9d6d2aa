/// parablend application layer, the waypoint stream: WAYPOINT parts
/// assembled and checked (docs/protocol.md section 5), pushed to the planner
/// with their Seq as the waypoint's tag, which the planner reports back on the
/// tick that reaches it (ReachedSeq, credits: section 7). Whether a
/// waypoint may come in this state, and the READY of a new stream, are the
/// state table's (app_state.c).
#include "app_internal.h"

#if PB_JOINTS == PB_PROTO_JOINTS

void pb_appi_on_waypoint(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_reject_t rej;
    pb_proto_waypoint_t w;
    pb_waypoint_t wp;
    const int rc = pb_proto_wp_feed(&a->wpa, d, len, &w, &rej);
    if (rc < 0) {
        pb_appi_reject(a, id, rej.reason, rej.selector, rej.seq, rej.info);
        return;
    }
    if (rc != PB_PROTO_WP_DONE) {
        return;
    }
    /* Checks on the complete waypoint, in the order of section 5. */
    const uint8_t sel = PARABLEND_CAN_WAYPOINT_PART_SPEED_CHOICE;
    const int more_ok = pb_appi_wp_accepted(a, 0);
    const uint16_t expect = (uint16_t)(a->last_seq + 1u);
    /* Seq 0 opens a stream, except right after Seq 65535 of an open one,
     * where it is the next waypoint (C15). */
    const int opening = w.seq == 0u && !(more_ok && expect == 0u);
    if (!pb_appi_wp_accepted(a, opening)) {
        pb_appi_reject(a, id, R_(BAD_STATE), sel, w.seq, a->state);
        return;
    }
    if (!opening && w.seq != expect) {
        pb_appi_reject(a, id, R_(SEQUENCE), sel, w.seq, expect);
        return;
    }
    pb_proto_to_waypoint(&w, &wp);
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        if (!((pb_real_t)a->active.qmin[j] <= wp.q_deg[j] && wp.q_deg[j] <= (pb_real_t)a->active.qmax[j])) {
            pb_appi_reject(a, id, R_(POSITION_LIMIT), sel, w.seq, (uint16_t)(j + 1));
            return;
        }
    }
    if (opening) {
        for (int j = 0; j < PB_PROTO_JOINTS; j++) {
            if (a->held_valid && PB_FABS(wp.q_deg[j] - a->held_q[j]) > PB_R(1.01e-4)) {
                pb_appi_reject(a, id, R_(START_MISMATCH), 0u, w.seq, (uint16_t)(j + 1));
                return;
            }
        }
        const int ri = pb_init(&a->pl, &a->active.pc, wp.q_deg);
        if (ri != PB_OK) {
            pb_appi_reject(a, id, R_(PLANNER_ERROR), sel, w.seq, (uint16_t)(-ri));
            return;
        }
        a->last_seq = 0u;
        a->reached_seq = 0u; /* C7 */
        pb_appi_ev_stream_open(a);
        return;
    }
    if (pb_free_slots(&a->pl) == 0u) {
        pb_appi_reject(a, id, R_(NO_FREE_SLOT), sel, w.seq, 0u);
        return;
    }
    pb_appi_unlock(a); /* planning: lock-free with the tick (C17) */
    const int rp = pb_push(&a->pl, &wp);
    pb_appi_lock(a);
    if (rp == PB_ERR_RANGE) {
        pb_appi_reject(a, id, R_(SEGMENT_TOO_LONG), sel, w.seq, 0u);
        return;
    }
    if (rp != PB_OK) {
        pb_appi_reject(a, id, R_(PLANNER_ERROR), sel, w.seq, (uint16_t)(-rp));
        return;
    }
    a->last_seq = w.seq;
    a->status_due = 1u;
}

void pb_appi_stream_dropped(pb_app_t *a)
{
    /* pb_stop() dropped the waypoints beyond its stop, and their tags with
     * them: FreeSlots grew, ReachedSeq comes from the planner as before (C7). */
    a->status_due = 1u;
}

void pb_appi_stream_reached(pb_app_t *a, const pb_setpoint_t *sp)
{
    /* The planner names the waypoint this tick reached (C7); its slot is
     * free now. */
    if (sp->reached) {
        a->reached_seq = (uint16_t)sp->reached_tag;
        a->progress_due = 1u;
        a->status_due = 1u; /* FreeSlots changed */
    }
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
