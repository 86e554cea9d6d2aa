/// parablend application layer, configuration: CONFIG items staged over a
/// copy of the active set, COMMIT checks and activates it (app.h C5).
#include "app_internal.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#include <string.h>

/* The ranges are the DBC's [min|max] of each signal, through the range
 * checks cantools generates from it (parablend_can.h), per joint. */
typedef bool (*range_fn_t)(float value);
static const range_fn_t VMAX_OK[4] = {parablend_can_config_vmax1_is_in_range, parablend_can_config_vmax2_is_in_range,
                                      parablend_can_config_vmax3_is_in_range, parablend_can_config_vmax4_is_in_range};
static const range_fn_t AMAX_OK[4] = {parablend_can_config_amax1_is_in_range, parablend_can_config_amax2_is_in_range,
                                      parablend_can_config_amax3_is_in_range, parablend_can_config_amax4_is_in_range};
static const range_fn_t JMAX_OK[4] = {parablend_can_config_jmax1_is_in_range, parablend_can_config_jmax2_is_in_range,
                                      parablend_can_config_jmax3_is_in_range, parablend_can_config_jmax4_is_in_range};
static const range_fn_t QMIN_OK[4] = {parablend_can_config_qmin1_is_in_range, parablend_can_config_qmin2_is_in_range,
                                      parablend_can_config_qmin3_is_in_range, parablend_can_config_qmin4_is_in_range};
static const range_fn_t QMAX_OK[4] = {parablend_can_config_qmax1_is_in_range, parablend_can_config_qmax2_is_in_range,
                                      parablend_can_config_qmax3_is_in_range, parablend_can_config_qmax4_is_in_range};

/* The items 1..N_GLOBAL (RATIO .. TELEMETRY_EVERY) come first in items_set,
 * then the per-joint ones, four each. */
#define N_GLOBAL ((int)PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE)

/* The items COMMIT needs (CONFIG_INCOMPLETE): VmaxN and AmaxN (indices
 * N_GLOBAL .. N_GLOBAL + 7). They are the arm's own limits, and no default
 * is safe for every arm; every other item has the default pb_app_init()
 * stages (C5, docs/protocol.md section 3, CONFIG). */
#define REQUIRED_ITEMS ((uint32_t)0xFFu << N_GLOBAL)

/* Item -> index 0..PB_APP_N_ITEMS-1 of items_set, or -1 for an item not in
 * the table. */
static int item_index(uint8_t item)
{
    if (item >= 1u && item <= (unsigned)N_GLOBAL) {
        return item - 1;
    }
    if (item >= 16u && item <= 83u && (item & 15u) < 4u) {
        return N_GLOBAL + (item / 16 - 1) * 4 + (item & 15);
    }
    return -1;
}

static uint8_t index_item(int i)
{
    return (uint8_t)(i < N_GLOBAL ? i + 1 : 16 * ((i - N_GLOBAL) / 4 + 1) + (i - N_GLOBAL) % 4);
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
            if (!parablend_can_config_ratio_is_in_range(m->ratio)) return -1; /* false for NaN */
            c->pc.ratio = (pb_real_t)m->ratio;
            return 0;
        case PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE:
            if (!parablend_can_config_rate_hz_is_in_range(m->rate_hz)) return -1;
            c->pc.rate_hz = m->rate_hz;
            return 0;
        case PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE:
            if (!parablend_can_config_min_ramp_ticks_is_in_range(m->min_ramp_ticks)) return -1;
            c->pc.min_ramp_ticks = m->min_ramp_ticks;
            return 0;
        case PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE:
            if (!parablend_can_config_telemetry_every_is_in_range(m->telemetry_every)) return -1;
            c->telemetry_every = m->telemetry_every; /* C19 */
            return 0;
        default: /* HB_TIMEOUT_MS */
            if (!parablend_can_config_hb_timeout_ms_is_in_range(m->hb_timeout_ms)) return -1;
            c->hb_timeout_ms = m->hb_timeout_ms;
            return 0;
        }
    case 1:
        if (!(vm[j] > 0.0f && VMAX_OK[j](vm[j]))) return -1; /* 0 is in the DBC range, no limit */
        c->pc.vmax_deg_s[j] = (pb_real_t)vm[j];
        return 0;
    case 2:
        if (!(am[j] > 0.0f && AMAX_OK[j](am[j]))) return -1;
        c->pc.amax_deg_s2[j] = (pb_real_t)am[j];
        return 0;
    case 3:
        if (!JMAX_OK[j](jm[j])) return -1; /* 0: no jerk limit */
        c->pc.jmax_deg_s3[j] = (pb_real_t)jm[j];
        return 0;
    case 4:
        if (!QMIN_OK[j](qn[j])) return -1;
        c->qmin[j] = qn[j];
        return 0;
    default:
        if (!QMAX_OK[j](qx[j])) return -1;
        c->qmax[j] = qx[j];
        return 0;
    }
}

void pb_appi_on_config(pb_app_t *a, uint32_t id, const uint8_t *d, uint8_t len)
{
    struct parablend_can_config_t m;
    if (len != PARABLEND_CAN_CONFIG_LENGTH) {
        pb_appi_reject(a, id, R_(BAD_LENGTH), 0u, 0u, PARABLEND_CAN_CONFIG_LENGTH);
        return;
    }
    memset(&m, 0, sizeof m);
    (void)parablend_can_config_unpack(&m, d, len);
    const uint8_t refusal = pb_appi_config_refusal(a);
    if (refusal != 0u) {
        pb_appi_reject(a, id, refusal, m.item, 0u, a->state);
        return;
    }
    if (m.item != PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE) {
        const int i = item_index(m.item);
        if (i < 0) {
            pb_appi_reject(a, id, R_(UNKNOWN_VALUE), m.item, 0u, 0u);
        } else if (stage_item(&a->staged, &m) != 0) {
            pb_appi_reject(a, id, R_(VALUE_RANGE), m.item, 0u, 0u);
        } else {
            a->items_set |= (uint32_t)1u << (unsigned)i;
        }
        return;
    }
    /* COMMIT (C5) */
    if (m.commit_version != PB_PROTO_VERSION) {
        pb_appi_reject(a, id, R_(VERSION_MISMATCH), m.item, 0u, PB_PROTO_VERSION);
        return;
    }
    for (int i = 0; i < PB_APP_N_ITEMS; i++) {
        if ((REQUIRED_ITEMS & ~a->items_set) & ((uint32_t)1u << (unsigned)i)) {
            pb_appi_reject(a, id, R_(CONFIG_INCOMPLETE), 0u, 0u, index_item(i));
            return;
        }
    }
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        if (!(a->staged.qmin[j] < a->staged.qmax[j])) {
            pb_appi_reject(a, id, R_(VALUE_RANGE), m.item, 0u, (uint16_t)(PARABLEND_CAN_CONFIG_ITEM_QMIN1_CHOICE + (unsigned)j));
            return;
        }
    }
    if (pb_config_check(&a->staged.pc) != PB_OK) {
        pb_appi_reject(a, id, R_(VALUE_RANGE), m.item, 0u, 0u);
        return;
    }
    pb_appi_ev_commit(a, m.session);
}

#else
/* PB_JOINTS != 4: the protocol carries 4 joints, so there is no app layer.
 * ISO C forbids an empty translation unit. */
typedef int pb_app_unused_t;
#endif
