/// parablend CAN protocol glue: see pb_proto.h and docs/protocol.md.
#include "pb_proto.h"

#include <string.h>

int pb_proto_base_ok(uint32_t base)
{
    return (base % PB_PROTO_ID_SPAN) == 0u && base >= PB_PROTO_BASE_MIN && base <= PB_PROTO_BASE_MAX &&
           base != 0x080u;
}

uint32_t pb_proto_id(uint32_t base, uint32_t dbc_frame_id)
{
    return dbc_frame_id - PB_PROTO_DBC_BASE + base;
}

uint32_t pb_proto_dbc_id(uint32_t base, uint32_t can_id)
{
    if (can_id < base || can_id - base >= PB_PROTO_ID_SPAN) {
        return 0u;
    }
    return can_id - base + PB_PROTO_DBC_BASE;
}

/* Saturating encoders: a value whose rounded raw value does not fit the
 * signal (it lies beyond the DBC's [min|max] by more than half an LSB), or
 * NaN, sets *sat and is clamped to the range end (NaN: 0). Otherwise the
 * generated encoder rounds to nearest. lsb = decode(1) is the DBC's scale as
 * the generated code has it (float), so r below is exactly what the generated
 * encoder computes. The four SETPOINT_Jn messages share one layout, so J1's
 * scaling functions serve all of them. */
#define PB_PROTO_SAT(name, sig, raw_min, raw_max)                                                  \
    static int32_t name(float x, uint8_t *sat)                                                     \
    {                                                                                              \
        const float r = roundf(x / parablend_can_setpoint_j1_##sig##_decode(1));                   \
        if (!(r == r)) {                                                                           \
            *sat = 1u;                                                                             \
            return 0;                                                                              \
        }                                                                                          \
        if (r > (float)(raw_max)) {                                                                \
            *sat = 1u;                                                                             \
            return (int32_t)(raw_max);                                                             \
        }                                                                                          \
        if (r < (float)(raw_min)) {                                                                \
            *sat = 1u;                                                                             \
            return (int32_t)(raw_min);                                                             \
        }                                                                                          \
        return parablend_can_setpoint_j1_##sig##_encode(x);                                        \
    }

PB_PROTO_SAT(sat_pos, pos, PB_PROTO_POS_RAW_MIN, PB_PROTO_POS_RAW_MAX)
PB_PROTO_SAT(sat_vel, vel, PB_PROTO_VEL_RAW_MIN, PB_PROTO_VEL_RAW_MAX)
PB_PROTO_SAT(sat_acc, acc, PB_PROTO_ACC_RAW_MIN, PB_PROTO_ACC_RAW_MAX)

static void encode_joint(uint32_t tick, float q, float v, float a, pb_proto_sp_joint_t *j)
{
    uint8_t sat = 0u;
    j->tick_tag = (uint8_t)(tick & 7u);
    j->pos = sat_pos(q, &sat);
    j->vel = sat_vel(v, &sat);
    j->acc = sat_acc(a, &sat);
    j->sat = sat;
}

/* The four SETPOINT_Jn structs of the codec have the fields of
 * pb_proto_sp_joint_t: one copy, either way. */
#define PB_PROTO_COPY_SP(dst, src)                                                                 \
    do {                                                                                           \
        (dst).tick_tag = (src).tick_tag;                                                           \
        (dst).sat = (src).sat;                                                                     \
        (dst).pos = (src).pos;                                                                     \
        (dst).vel = (src).vel;                                                                     \
        (dst).acc = (src).acc;                                                                     \
    } while (0)

/* The cases of a switch over joint 1..4, each doing X(n) for SETPOINT_Jn:
 * the generated codec has a struct and functions per message. */
#define PB_PROTO_EACH_J(X)                                                                         \
    case 1: X(1); break;                                                                           \
    case 2: X(2); break;                                                                           \
    case 3: X(3); break;                                                                           \
    case 4: X(4); break;

#define PB_PROTO_PACK_J(n)                                                                         \
    do {                                                                                           \
        struct parablend_can_setpoint_j##n##_t m;                                                  \
        PB_PROTO_COPY_SP(m, r);                                                                    \
        rc = parablend_can_setpoint_j##n##_pack(data, &m, 8u);                                     \
    } while (0)

int pb_proto_pack_sp_joint(uint32_t tick, int joint, float q_deg, float v_deg_s, float a_deg_s2,
                           uint8_t data[8])
{
    pb_proto_sp_joint_t r;
    int rc = PB_ERR_ARG;
    encode_joint(tick, q_deg, v_deg_s, a_deg_s2, &r);
    switch (joint) {
    PB_PROTO_EACH_J(PB_PROTO_PACK_J)
    default: return PB_ERR_ARG;
    }
    return rc == 8 ? (int)r.sat : PB_ERR_ARG;
}

#define PB_PROTO_UNPACK_J(n)                                                                       \
    do {                                                                                           \
        struct parablend_can_setpoint_j##n##_t m;                                                  \
        if (parablend_can_setpoint_j##n##_unpack(&m, data, len) != 0) {                            \
            return PB_ERR_ARG;                                                                     \
        }                                                                                          \
        PB_PROTO_COPY_SP(*out, m);                                                                 \
    } while (0)

int pb_proto_unpack_sp_joint(int joint, const uint8_t *data, size_t len, pb_proto_sp_joint_t *out)
{
    if (len != 8u) {
        return PB_ERR_ARG;
    }
    switch (joint) {
    PB_PROTO_EACH_J(PB_PROTO_UNPACK_J)
    default: return PB_ERR_ARG;
    }
    return 0;
}

#if PB_JOINTS == PB_PROTO_JOINTS
unsigned pb_proto_pack_setpoint(const pb_setpoint_t *sp, uint8_t data[PB_PROTO_JOINTS][8])
{
    unsigned mask = 0u;
    for (int j = 0; j < PB_PROTO_JOINTS; j++) {
        const int s = pb_proto_pack_sp_joint(sp->tick, j + 1, (float)sp->q_deg[j], (float)sp->v_deg_s[j],
                                             (float)sp->a_deg_s2[j], data[j]);
        if (s > 0) {
            mask |= 1u << (unsigned)j;
        }
    }
    return mask;
}
#endif

void pb_proto_wp_asm_init(pb_proto_wp_asm_t *a)
{
    memset(a, 0, sizeof *a);
}

static int refuse(pb_proto_wp_asm_t *a, struct parablend_can_reject_t *rej, uint8_t reason, uint8_t part,
                  uint16_t seq, uint16_t info)
{
    if (reason == PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE) {
        a->next_part = 0u; /* a part out of order drops the waypoint in progress */
    }
    rej->reason = reason;
    rej->selector = part;
    rej->seq = seq;
    rej->info = info;
    return PB_ERR_PROTO_REJECT; /* the Reason is in *rej (pb_error.h) */
}

int pb_proto_wp_feed(pb_proto_wp_asm_t *a, const uint8_t *data, size_t len, pb_proto_waypoint_t *out,
                     struct parablend_can_reject_t *rej)
{
    struct parablend_can_waypoint_t m;
    if (len != PARABLEND_CAN_WAYPOINT_LENGTH) {
        return refuse(a, rej, PARABLEND_CAN_REJECT_REASON_BAD_LENGTH_CHOICE, 0u, 0u,
                      (uint16_t)PARABLEND_CAN_WAYPOINT_LENGTH);
    }
    (void)parablend_can_waypoint_unpack(&m, data, len);
    if (!parablend_can_waypoint_part_is_in_range(m.part)) {
        return refuse(a, rej, PARABLEND_CAN_REJECT_REASON_UNKNOWN_VALUE_CHOICE, m.part, m.seq, 0u);
    }
    const uint8_t expect = a->next_part;
    if (m.part != expect || (expect != 0u && m.seq != a->wp.seq)) {
        return refuse(a, rej, PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE, m.part, m.seq, expect);
    }
    switch (m.part) {
    case PARABLEND_CAN_WAYPOINT_PART_Q1_Q2_CHOICE:
        a->wp.seq = m.seq;
        a->wp.q_raw[0] = m.q1;
        a->wp.q_raw[1] = m.q2;
        a->next_part = 1u;
        return PB_PROTO_WP_PART;
    case PARABLEND_CAN_WAYPOINT_PART_Q3_Q4_CHOICE:
        a->wp.q_raw[2] = m.q3;
        a->wp.q_raw[3] = m.q4;
        a->next_part = 2u;
        return PB_PROTO_WP_PART;
    default: /* PARABLEND_CAN_WAYPOINT_PART_SPEED_CHOICE */
        a->wp.speed_raw = m.speed;
        a->next_part = 0u;
        *out = a->wp;
        return PB_PROTO_WP_DONE;
    }
}

#if PB_JOINTS == PB_PROTO_JOINTS
void pb_proto_to_waypoint(const pb_proto_waypoint_t *in, pb_waypoint_t *out)
{
    out->q_deg[0] = (pb_real_t)parablend_can_waypoint_q1_decode(in->q_raw[0]);
    out->q_deg[1] = (pb_real_t)parablend_can_waypoint_q2_decode(in->q_raw[1]);
    out->q_deg[2] = (pb_real_t)parablend_can_waypoint_q3_decode(in->q_raw[2]);
    out->q_deg[3] = (pb_real_t)parablend_can_waypoint_q4_decode(in->q_raw[3]);
    out->speed_deg_s = (pb_real_t)parablend_can_waypoint_speed_decode(in->speed_raw);
    out->tag = in->seq; /* reported back when reached: PROGRESS.ReachedSeq */
}
#endif
