/// The CAN protocol codec (firmware/proto: parablend_can.c generated from
/// protocol/parablend.dbc, and pb_proto.c): the shared byte vectors of
/// tests/vectors/frames.csv (which host/tests/test_proto.py checks through
/// cantools too), identifiers, raw ranges, saturation, waypoint reassembly,
/// and the resolution of recorded setpoints (1e-4 deg, 1e-3 deg/s,
/// 1e-2 deg/s^2).
///
/// The protocol always carries 4 joints: the codec tests run in every build;
/// the tests that map pb_setpoint_t / pb_waypoint_t need PB_JOINTS == 4.
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "parablend_can.h"
#include "pb_proto.h"
#include "pb_testutil.h"

#define MAX_SIGS 16

typedef struct {
    char name[32];
    double v;
    int used;
} kv_t;

typedef struct {
    int line;
    char msg[32];
    kv_t kv[MAX_SIGS];
    int n;
    uint32_t id;
    uint8_t data[8];
    size_t len;
    char check[16];
} row_t;

/* ---- tests/vectors/frames.csv: message,signals,id,data,check ------------ */

static char *next_field(char **s)
{
    char *f = *s;
    char *c = strchr(f, ',');
    if (c != NULL) {
        *c = '\0';
        *s = c + 1;
    } else {
        *s = f + strlen(f);
    }
    return f;
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    return -1;
}

static int parse_row(char *line, int lineno, row_t *r)
{
    memset(r, 0, sizeof *r);
    r->line = lineno;
    size_t len = strlen(line);
    while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r')) {
        line[--len] = '\0';
    }
    char *s = line;
    snprintf(r->msg, sizeof r->msg, "%s", next_field(&s));
    char *sigs = next_field(&s);
    r->id = (uint32_t)strtoul(next_field(&s), NULL, 16);
    const char *hex = next_field(&s);
    snprintf(r->check, sizeof r->check, "%s", next_field(&s));
    if (r->msg[0] == '\0' || r->check[0] == '\0' || strlen(hex) % 2 != 0 || strlen(hex) > 16) {
        return -1;
    }
    r->len = strlen(hex) / 2;
    for (size_t i = 0; i < r->len; i++) {
        const int hi = hexval(hex[2 * i]), lo = hexval(hex[2 * i + 1]);
        if (hi < 0 || lo < 0) {
            return -1;
        }
        r->data[i] = (uint8_t)(hi * 16 + lo);
    }
    char *save = NULL;
    for (char *tok = strtok_r(sigs, ";", &save); tok != NULL; tok = strtok_r(NULL, ";", &save)) {
        char *eq = strchr(tok, '=');
        if (eq == NULL || r->n >= MAX_SIGS) {
            return -1;
        }
        *eq = '\0';
        snprintf(r->kv[r->n].name, sizeof r->kv[r->n].name, "%s", tok);
        r->kv[r->n].v = strtod(eq + 1, NULL);
        r->n++;
    }
    return 0;
}

static kv_t *find(row_t *r, const char *name)
{
    for (int i = 0; i < r->n; i++) {
        if (strcmp(r->kv[i].name, name) == 0) {
            return &r->kv[i];
        }
    }
    return NULL;
}

static double need(row_t *r, const char *name)
{
    kv_t *k = find(r, name);
    if (k == NULL) {
        fail_msg("frames.csv:%d: %s has no signal %s", r->line, r->msg, name);
    }
    k->used = 1;
    return k->v;
}

/* Encode a signal of the row (if present) with the generated encoder. */
#define ENC(msg, field, dbc)                                                                       \
    do {                                                                                           \
        kv_t *k_ = find(r, dbc);                                                                   \
        if (k_ != NULL) {                                                                          \
            m.field = parablend_can_##msg##_##field##_encode((float)k_->v);                        \
            k_->used = 1;                                                                          \
        }                                                                                          \
    } while (0)

/* Decode it back and compare within one LSB (tol = the signal's scale; 0
 * for integers; float32 signals: float precision). */
#define DEC(msg, field, dbc, tol)                                                                  \
    do {                                                                                           \
        kv_t *k_ = find(r, dbc);                                                                   \
        if (k_ != NULL) {                                                                          \
            const double got_ = (double)parablend_can_##msg##_##field##_decode(u.field);           \
            const double tol_ = (tol) < 0.0 ? 1e-7 * (1.0 + fabs(k_->v)) : (tol);                  \
            if (!(fabs(got_ - k_->v) <= tol_)) {                                                   \
                fail_msg("frames.csv:%d: %s.%s decodes to %.17g, expected %.17g (tol %.3g)",       \
                         r->line, #msg, dbc, got_, k_->v, tol_);                                   \
            }                                                                                      \
        }                                                                                          \
    } while (0)

#define F32 (-1.0) /* tolerance marker: IEEE float32 signal */

/* Pack m, compare with the row's bytes; unpack the row's bytes into u; a
 * frame one byte short must be refused. */
#define PACK_UNPACK(msg)                                                                           \
    do {                                                                                           \
        uint8_t out_[8];                                                                           \
        memset(out_, 0xA5, sizeof out_);                                                           \
        const int n_ = parablend_can_##msg##_pack(out_, &m, sizeof out_);                          \
        if (n_ != (int)r->len || (r->len > 0 && memcmp(out_, r->data, r->len) != 0)) {             \
            char hex_[17] = {0};                                                                   \
            for (int i_ = 0; i_ < n_ && i_ < 8; i_++) {                                            \
                snprintf(hex_ + 2 * i_, 3, "%02X", out_[i_]);                                      \
            }                                                                                      \
            fail_msg("frames.csv:%d: %s packs to %s (%d bytes), expected %zu bytes", r->line,      \
                     #msg, hex_, n_, r->len);                                                      \
        }                                                                                          \
        assert_int_equal(parablend_can_##msg##_unpack(&u, r->data, r->len), 0);                    \
        if (r->len > 0) {                                                                          \
            assert_true(parablend_can_##msg##_unpack(&u, r->data, r->len - 1) < 0);                \
        }                                                                                          \
    } while (0)

#define MSG_VARS(msg)                                                                              \
    struct parablend_can_##msg##_t m, u;                                                           \
    memset(&m, 0, sizeof m);                                                                       \
    memset(&u, 0, sizeof u)

static void check_control(row_t *r)
{
    MSG_VARS(control);
    ENC(control, command, "Command");
    ENC(control, proto_version, "ProtoVersion");
    ENC(control, start_mode, "StartMode");
    ENC(control, session, "Session");
    PACK_UNPACK(control);
    DEC(control, command, "Command", 0.0);
    DEC(control, proto_version, "ProtoVersion", 0.0);
    DEC(control, start_mode, "StartMode", 0.0);
    DEC(control, session, "Session", 0.0);
}

static void check_sync(row_t *r)
{
    MSG_VARS(sync);
    ENC(sync, session, "Session");
    PACK_UNPACK(sync);
    DEC(sync, session, "Session", 0.0);
}

#define CHECK_SETPOINT(msg)                                                                        \
    static void check_##msg(row_t *r)                                                              \
    {                                                                                              \
        MSG_VARS(msg);                                                                             \
        ENC(msg, tick_tag, "TickTag");                                                             \
        ENC(msg, sat, "Sat");                                                                      \
        ENC(msg, pos, "Pos");                                                                      \
        ENC(msg, vel, "Vel");                                                                      \
        ENC(msg, acc, "Acc");                                                                      \
        PACK_UNPACK(msg);                                                                          \
        DEC(msg, tick_tag, "TickTag", 0.0);                                                        \
        DEC(msg, sat, "Sat", 0.0);                                                                 \
        DEC(msg, pos, "Pos", 1e-4);                                                                \
        DEC(msg, vel, "Vel", 1.5e-3);                                                              \
        DEC(msg, acc, "Acc", 1.5e-2);                                                              \
    }
CHECK_SETPOINT(setpoint_j1)
CHECK_SETPOINT(setpoint_j2)
CHECK_SETPOINT(setpoint_j3)
CHECK_SETPOINT(setpoint_j4)

static void check_reject(row_t *r)
{
    MSG_VARS(reject);
    ENC(reject, rejected_id, "RejectedId");
    ENC(reject, reason, "Reason");
    ENC(reject, selector, "Selector");
    ENC(reject, seq, "Seq");
    ENC(reject, info, "Info");
    PACK_UNPACK(reject);
    DEC(reject, rejected_id, "RejectedId", 0.0);
    DEC(reject, reason, "Reason", 0.0);
    DEC(reject, selector, "Selector", 0.0);
    DEC(reject, seq, "Seq", 0.0);
    DEC(reject, info, "Info", 0.0);
}

static void check_status(row_t *r)
{
    MSG_VARS(status);
    ENC(status, proto_version, "ProtoVersion");
    ENC(status, state, "State");
    ENC(status, lockstep, "Lockstep");
    ENC(status, end_of_stream, "EndOfStream");
    ENC(status, saturated, "Saturated");
    ENC(status, starved, "Starved");
    ENC(status, free_slots, "FreeSlots");
    ENC(status, last_seq, "LastSeq");
    ENC(status, fault_code, "FaultCode");
    ENC(status, reject_count, "RejectCount");
    ENC(status, late_ticks, "LateTicks");
    PACK_UNPACK(status);
    DEC(status, proto_version, "ProtoVersion", 0.0);
    DEC(status, state, "State", 0.0);
    DEC(status, lockstep, "Lockstep", 0.0);
    DEC(status, end_of_stream, "EndOfStream", 0.0);
    DEC(status, saturated, "Saturated", 0.0);
    DEC(status, starved, "Starved", 0.0);
    DEC(status, free_slots, "FreeSlots", 0.0);
    DEC(status, last_seq, "LastSeq", 0.0);
    DEC(status, fault_code, "FaultCode", 0.0);
    DEC(status, reject_count, "RejectCount", 0.0);
    DEC(status, late_ticks, "LateTicks", 0.0);
}

static void check_progress(row_t *r)
{
    MSG_VARS(progress);
    /* Tick is a 32-bit integer: a float would not hold it, so it is set raw
     * (the firmware does the same with pb_setpoint_t.tick). */
    m.tick = (uint32_t)need(r, "Tick");
    ENC(progress, reached_seq, "ReachedSeq");
    ENC(progress, sat_ticks, "SatTicks");
    ENC(progress, rx_overflows, "RxOverflows");
    PACK_UNPACK(progress);
    assert_int_equal(u.tick, (uint32_t)need(r, "Tick"));
    DEC(progress, reached_seq, "ReachedSeq", 0.0);
    DEC(progress, sat_ticks, "SatTicks", 0.0);
    DEC(progress, rx_overflows, "RxOverflows", 0.0);
}

static void check_heartbeat(row_t *r)
{
    MSG_VARS(heartbeat);
    ENC(heartbeat, counter, "Counter");
    ENC(heartbeat, proto_version, "ProtoVersion");
    PACK_UNPACK(heartbeat);
    DEC(heartbeat, counter, "Counter", 0.0);
    DEC(heartbeat, proto_version, "ProtoVersion", 0.0);
}

static void check_waypoint(row_t *r)
{
    MSG_VARS(waypoint);
    ENC(waypoint, part, "Part");
    ENC(waypoint, seq, "Seq");
    ENC(waypoint, q1, "Q1");
    ENC(waypoint, q2, "Q2");
    ENC(waypoint, q3, "Q3");
    ENC(waypoint, q4, "Q4");
    ENC(waypoint, speed, "Speed");
    PACK_UNPACK(waypoint);
    DEC(waypoint, part, "Part", 0.0);
    DEC(waypoint, seq, "Seq", 0.0);
    DEC(waypoint, q1, "Q1", 1e-4);
    DEC(waypoint, q2, "Q2", 1e-4);
    DEC(waypoint, q3, "Q3", 1e-4);
    DEC(waypoint, q4, "Q4", 1e-4);
    DEC(waypoint, speed, "Speed", 1e-2);
}

#define CFG4(name, field)                                                                          \
    ENC(config, field##1, name "1");                                                               \
    ENC(config, field##2, name "2");                                                               \
    ENC(config, field##3, name "3");                                                               \
    ENC(config, field##4, name "4")
#define CFG4_DEC(name, field)                                                                      \
    DEC(config, field##1, name "1", F32);                                                          \
    DEC(config, field##2, name "2", F32);                                                          \
    DEC(config, field##3, name "3", F32);                                                          \
    DEC(config, field##4, name "4", F32)

static void check_config(row_t *r)
{
    MSG_VARS(config);
    ENC(config, item, "Item");
    ENC(config, commit_version, "CommitVersion");
    ENC(config, session, "Session");
    ENC(config, ratio, "Ratio");
    /* 32-bit integers: set raw (see check_progress). */
    kv_t *k;
    if ((k = find(r, "RateHz")) != NULL) {
        m.rate_hz = (uint32_t)k->v;
        k->used = 1;
    }
    if ((k = find(r, "MinRampTicks")) != NULL) {
        m.min_ramp_ticks = (uint32_t)k->v;
        k->used = 1;
    }
    if ((k = find(r, "HbTimeoutMs")) != NULL) {
        m.hb_timeout_ms = (uint32_t)k->v;
        k->used = 1;
    }
    CFG4("Vmax", vmax);
    CFG4("Amax", amax);
    CFG4("Jmax", jmax);
    CFG4("Qmin", qmin);
    CFG4("Qmax", qmax);
    PACK_UNPACK(config);
    DEC(config, item, "Item", 0.0);
    DEC(config, commit_version, "CommitVersion", 0.0);
    DEC(config, session, "Session", 0.0);
    DEC(config, ratio, "Ratio", F32);
    if ((k = find(r, "RateHz")) != NULL) {
        assert_int_equal(u.rate_hz, (uint32_t)k->v);
    }
    if ((k = find(r, "MinRampTicks")) != NULL) {
        assert_int_equal(u.min_ramp_ticks, (uint32_t)k->v);
    }
    if ((k = find(r, "HbTimeoutMs")) != NULL) {
        assert_int_equal(u.hb_timeout_ms, (uint32_t)k->v);
    }
    CFG4_DEC("Vmax", vmax);
    CFG4_DEC("Amax", amax);
    CFG4_DEC("Jmax", jmax);
    CFG4_DEC("Qmin", qmin);
    CFG4_DEC("Qmax", qmax);
}

static void check_timing(row_t *r)
{
    MSG_VARS(timing);
    /* MissedTicks is a 32-bit integer: set raw (see check_progress). */
    m.missed_ticks = (uint32_t)need(r, "MissedTicks");
    ENC(timing, worst_latency_us, "WorstLatencyUs");
    ENC(timing, mean_latency_us, "MeanLatencyUs");
    PACK_UNPACK(timing);
    assert_int_equal(u.missed_ticks, (uint32_t)need(r, "MissedTicks"));
    DEC(timing, worst_latency_us, "WorstLatencyUs", 0.0);
    DEC(timing, mean_latency_us, "MeanLatencyUs", 0.0);
}

typedef struct {
    const char *name;
    uint32_t id;
    size_t len;
    void (*check)(row_t *r);
    int rows;
} msg_t;

static msg_t g_msgs[] = {
    {"CONTROL", PARABLEND_CAN_CONTROL_FRAME_ID, PARABLEND_CAN_CONTROL_LENGTH, check_control, 0},
    {"SYNC", PARABLEND_CAN_SYNC_FRAME_ID, PARABLEND_CAN_SYNC_LENGTH, check_sync, 0},
    {"SETPOINT_J1", PARABLEND_CAN_SETPOINT_J1_FRAME_ID, PARABLEND_CAN_SETPOINT_J1_LENGTH, check_setpoint_j1, 0},
    {"SETPOINT_J2", PARABLEND_CAN_SETPOINT_J2_FRAME_ID, PARABLEND_CAN_SETPOINT_J2_LENGTH, check_setpoint_j2, 0},
    {"SETPOINT_J3", PARABLEND_CAN_SETPOINT_J3_FRAME_ID, PARABLEND_CAN_SETPOINT_J3_LENGTH, check_setpoint_j3, 0},
    {"SETPOINT_J4", PARABLEND_CAN_SETPOINT_J4_FRAME_ID, PARABLEND_CAN_SETPOINT_J4_LENGTH, check_setpoint_j4, 0},
    {"REJECT", PARABLEND_CAN_REJECT_FRAME_ID, PARABLEND_CAN_REJECT_LENGTH, check_reject, 0},
    {"STATUS", PARABLEND_CAN_STATUS_FRAME_ID, PARABLEND_CAN_STATUS_LENGTH, check_status, 0},
    {"PROGRESS", PARABLEND_CAN_PROGRESS_FRAME_ID, PARABLEND_CAN_PROGRESS_LENGTH, check_progress, 0},
    {"HEARTBEAT", PARABLEND_CAN_HEARTBEAT_FRAME_ID, PARABLEND_CAN_HEARTBEAT_LENGTH, check_heartbeat, 0},
    {"WAYPOINT", PARABLEND_CAN_WAYPOINT_FRAME_ID, PARABLEND_CAN_WAYPOINT_LENGTH, check_waypoint, 0},
    {"CONFIG", PARABLEND_CAN_CONFIG_FRAME_ID, PARABLEND_CAN_CONFIG_LENGTH, check_config, 0},
    {"TIMING", PARABLEND_CAN_TIMING_FRAME_ID, PARABLEND_CAN_TIMING_LENGTH, check_timing, 0},
};
#define N_MSGS ((int)(sizeof g_msgs / sizeof g_msgs[0]))

/* A "saturating" row: the values go through the firmware's saturating
 * encoder; the bytes must match, and so must the Sat bit it returns. */
static void check_saturate(row_t *r, int joint)
{
    uint8_t out[8];
    const uint32_t tick = (uint32_t)need(r, "Tick");
    const int s = pb_proto_pack_sp_joint(tick, joint, (float)need(r, "Pos"), (float)need(r, "Vel"),
                                         (float)need(r, "Acc"), out);
    if (memcmp(out, r->data, 8) != 0) {
        fail_msg("frames.csv:%d: saturating %s differs", r->line, r->msg);
    }
    pb_proto_sp_joint_t d;
    assert_int_equal(pb_proto_unpack_sp_joint(joint, r->data, r->len, &d), 0);
    assert_int_equal(d.sat, s);
    assert_int_equal(d.tick_tag, tick & 7u);
}

static void test_vectors(void **state)
{
    (void)state;
    FILE *f = fopen("tests/vectors/frames.csv", "r");
    assert_non_null(f);
    char line[1024];
    int lineno = 0, rows = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        lineno++;
        if (lineno == 1 || line[0] == '\n' || line[0] == '#') {
            continue; /* header */
        }
        row_t r;
        if (parse_row(line, lineno, &r) != 0) {
            fclose(f);
            fail_msg("frames.csv:%d: cannot parse", lineno);
        }
        msg_t *m = NULL;
        for (int i = 0; i < N_MSGS; i++) {
            if (strcmp(g_msgs[i].name, r.msg) == 0) {
                m = &g_msgs[i];
            }
        }
        if (m == NULL) {
            fclose(f);
            fail_msg("frames.csv:%d: unknown message %s", lineno, r.msg);
        }
        assert_int_equal(r.id, m->id);
        assert_int_equal(r.len, m->len);
        const int joint = strncmp(r.msg, "SETPOINT_J", 10) == 0 ? r.msg[10] - '0' : 0;
        if (strcmp(r.check, "roundtrip") == 0) {
            m->check(&r);
            /* In-range setpoints: the saturating encoder gives the same bytes. */
            if (joint > 0 && need(&r, "Sat") == 0.0) {
                uint8_t out[8];
                assert_int_equal(pb_proto_pack_sp_joint((uint32_t)need(&r, "TickTag"), joint,
                                                        (float)need(&r, "Pos"), (float)need(&r, "Vel"),
                                                        (float)need(&r, "Acc"), out),
                                 0);
                assert_memory_equal(out, r.data, 8);
            }
        } else if (strcmp(r.check, "saturating") == 0 && joint > 0) {
            check_saturate(&r, joint);
        } else {
            fclose(f);
            fail_msg("frames.csv:%d: bad check '%s'", lineno, r.check);
        }
        for (int i = 0; i < r.n; i++) {
            if (!r.kv[i].used) {
                fclose(f);
                fail_msg("frames.csv:%d: %s has no signal %s", lineno, r.msg, r.kv[i].name);
            }
        }
        m->rows++;
        rows++;
    }
    fclose(f);
    for (int i = 0; i < N_MSGS; i++) {
        if (g_msgs[i].rows == 0) {
            fail_msg("frames.csv: no vector for %s", g_msgs[i].name);
        }
    }
    assert_true(rows >= 50);
}

/* ---- identifiers ---------------------------------------------------------- */

static void test_ids(void **state)
{
    (void)state;
    int allowed = 0;
    for (uint32_t base = 0; base < 0x800u; base++) {
        if (!pb_proto_base_ok(base)) {
            continue;
        }
        allowed++;
        assert_int_equal(base % 16u, 0u);
        for (uint32_t off = 0; off < PB_PROTO_ID_SPAN; off++) {
            const uint32_t id = base + off;
            /* CANopen NMT, SYNC, NMT error control / LSS stay free */
            assert_true(id != 0x000u && id != 0x080u && id < 0x700u);
            assert_int_equal(pb_proto_dbc_id(base, id), PB_PROTO_DBC_BASE + off);
            assert_int_equal(pb_proto_id(base, PB_PROTO_DBC_BASE + off), id);
        }
        assert_int_equal(pb_proto_dbc_id(base, base + PB_PROTO_ID_SPAN), 0u);
        if (base > 0u) {
            assert_int_equal(pb_proto_dbc_id(base, base - 1u), 0u);
        }
    }
    assert_int_equal(allowed, 110); /* 0x010..0x6F0 step 0x10, without 0x080 */
    assert_true(pb_proto_base_ok(0x100u));
    assert_false(pb_proto_base_ok(0x000u));
    assert_false(pb_proto_base_ok(0x080u));
    assert_false(pb_proto_base_ok(0x700u));
    assert_false(pb_proto_base_ok(0x108u));
    assert_int_equal(pb_proto_id(0x240u, PARABLEND_CAN_CONTROL_FRAME_ID), 0x240u);
    assert_int_equal(pb_proto_id(0x240u, PARABLEND_CAN_CONFIG_FRAME_ID), 0x24Bu);
    /* the DBC's own ids: one block at 0x100, stop commands lowest */
    const uint32_t ids[] = {PARABLEND_CAN_CONTROL_FRAME_ID,     PARABLEND_CAN_SYNC_FRAME_ID,
                            PARABLEND_CAN_SETPOINT_J1_FRAME_ID, PARABLEND_CAN_SETPOINT_J2_FRAME_ID,
                            PARABLEND_CAN_SETPOINT_J3_FRAME_ID, PARABLEND_CAN_SETPOINT_J4_FRAME_ID,
                            PARABLEND_CAN_REJECT_FRAME_ID,      PARABLEND_CAN_STATUS_FRAME_ID,
                            PARABLEND_CAN_PROGRESS_FRAME_ID,    PARABLEND_CAN_HEARTBEAT_FRAME_ID,
                            PARABLEND_CAN_WAYPOINT_FRAME_ID,    PARABLEND_CAN_CONFIG_FRAME_ID,
                            PARABLEND_CAN_TIMING_FRAME_ID};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
        assert_int_equal(ids[i], PB_PROTO_DBC_BASE + i);
    }
}

/* PB_PROTO_*_RAW_MAX agree with the DBC (the generated range checks). */
#define RAW_RANGE(msg)                                                                             \
    do {                                                                                           \
        assert_true(parablend_can_##msg##_pos_is_in_range((int32_t)PB_PROTO_POS_RAW_MAX));         \
        assert_false(parablend_can_##msg##_pos_is_in_range((int32_t)PB_PROTO_POS_RAW_MAX + 1));    \
        assert_true(parablend_can_##msg##_pos_is_in_range(-(int32_t)PB_PROTO_POS_RAW_MAX - 1));    \
        assert_false(parablend_can_##msg##_pos_is_in_range(-(int32_t)PB_PROTO_POS_RAW_MAX - 2));   \
        assert_true(parablend_can_##msg##_vel_is_in_range((int32_t)PB_PROTO_VEL_RAW_MAX));         \
        assert_false(parablend_can_##msg##_vel_is_in_range((int32_t)PB_PROTO_VEL_RAW_MAX + 1));    \
        assert_true(parablend_can_##msg##_vel_is_in_range(-(int32_t)PB_PROTO_VEL_RAW_MAX - 1));    \
        assert_false(parablend_can_##msg##_vel_is_in_range(-(int32_t)PB_PROTO_VEL_RAW_MAX - 2));   \
        assert_true(parablend_can_##msg##_acc_is_in_range((int32_t)PB_PROTO_ACC_RAW_MAX));         \
        assert_false(parablend_can_##msg##_acc_is_in_range((int32_t)PB_PROTO_ACC_RAW_MAX + 1));    \
        assert_true(parablend_can_##msg##_acc_is_in_range(-(int32_t)PB_PROTO_ACC_RAW_MAX - 1));    \
        assert_false(parablend_can_##msg##_acc_is_in_range(-(int32_t)PB_PROTO_ACC_RAW_MAX - 2));   \
    } while (0)

static void test_raw_ranges(void **state)
{
    (void)state;
    RAW_RANGE(setpoint_j1);
    RAW_RANGE(setpoint_j2);
    RAW_RANGE(setpoint_j3);
    RAW_RANGE(setpoint_j4);
    /* waypoint positions use the setpoint position encoding */
    assert_true(parablend_can_waypoint_q1_is_in_range((int32_t)PB_PROTO_POS_RAW_MAX));
    assert_false(parablend_can_waypoint_q4_is_in_range((int32_t)PB_PROTO_POS_RAW_MAX + 1));
    PBT_NEAR(parablend_can_waypoint_q2_decode(12345), parablend_can_setpoint_j1_pos_decode(12345), 0.0);
}

/* ---- resolution: every value of the range, through the saturating encoder
 * and the generated decoder (float, like an MCU; cantools on the host decodes
 * in double, which is closer still) ----------------------------------------- */

static void test_resolution_sweep(void **state)
{
    (void)state;
    uint64_t rng = 0x5EED5EEDu;
    double worst[3] = {0.0, 0.0, 0.0};
    const double range[3] = {209.7151, 393.2145, 3932.145};
    const double tol[3] = {1e-4, 1e-3, 1e-2};
    for (int i = 0; i < 200000; i++) {
        double x[3];
        for (int k = 0; k < 3; k++) {
            x[k] = pbt_uniform(&rng, -range[k], range[k]);
            if (i < 8) {
                x[k] = (i % 2 ? 1.0 : -1.0) * range[k] * (1.0 - 1e-9 * i);
            }
        }
        uint8_t data[8];
        const float xf[3] = {(float)x[0], (float)x[1], (float)x[2]};
        assert_int_equal(pb_proto_pack_sp_joint((uint32_t)i, 1 + i % 4, xf[0], xf[1], xf[2], data), 0);
        pb_proto_sp_joint_t d;
        assert_int_equal(pb_proto_unpack_sp_joint(1 + i % 4, data, 8, &d), 0);
        const double got[3] = {(double)parablend_can_setpoint_j1_pos_decode(d.pos),
                               (double)parablend_can_setpoint_j1_vel_decode(d.vel),
                               (double)parablend_can_setpoint_j1_acc_decode(d.acc)};
        for (int k = 0; k < 3; k++) {
            const double e = fabs(got[k] - (double)xf[k]);
            if (e > worst[k]) {
                worst[k] = e;
            }
            if (!(e <= tol[k])) {
                fail_msg("value %d (%.9g): error %.3g > %.3g", k, (double)xf[k], e, tol[k]);
            }
        }
    }
    printf("resolution sweep: worst |error| q %.3g deg, v %.3g deg/s, a %.3g deg/s^2\n", worst[0],
           worst[1], worst[2]);
}

/* ---- waypoint reassembly -------------------------------------------------- */

static void wp_frame(uint8_t data[8], uint8_t part, uint16_t seq, double qa, double qb, double speed)
{
    struct parablend_can_waypoint_t m;
    memset(&m, 0, sizeof m);
    m.part = part;
    m.seq = seq;
    if (part == 0u) {
        m.q1 = parablend_can_waypoint_q1_encode((float)qa);
        m.q2 = parablend_can_waypoint_q2_encode((float)qb);
    } else if (part == 1u) {
        m.q3 = parablend_can_waypoint_q3_encode((float)qa);
        m.q4 = parablend_can_waypoint_q4_encode((float)qb);
    } else {
        m.speed = parablend_can_waypoint_speed_encode((float)speed);
    }
    assert_int_equal(parablend_can_waypoint_pack(data, &m, 8u), 8);
}

static void test_waypoint_assembly(void **state)
{
    (void)state;
    pb_proto_wp_asm_t a;
    pb_proto_waypoint_t w;
    struct parablend_can_reject_t rej;
    uint8_t p0[8], p1[8], p2[8], other0[8], other1[8], bad[8];
    wp_frame(p0, 0u, 41u, 12.3456, -98.7654, 0.0);
    wp_frame(p1, 1u, 41u, 179.9999, -180.0, 0.0);
    wp_frame(p2, 2u, 41u, 0.0, 0.0, 12.34);
    wp_frame(other0, 0u, 42u, 1.0, 2.0, 0.0);
    wp_frame(other1, 1u, 42u, 3.0, 4.0, 0.0);
    memcpy(bad, p2, 8);
    bad[0] = (uint8_t)((bad[0] & ~3u) | 3u); /* Part 3 */

    pb_proto_wp_asm_init(&a);
    assert_int_equal(pb_proto_wp_feed(&a, p0, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(pb_proto_wp_feed(&a, p1, 8, &w, &rej), PB_PROTO_WP_PART);
    memset(&w, 0, sizeof w);
    assert_int_equal(pb_proto_wp_feed(&a, p2, 8, &w, &rej), PB_PROTO_WP_DONE);
    assert_int_equal(w.seq, 41);
    assert_int_equal(w.q_raw[0], 123456);
    assert_int_equal(w.q_raw[1], -987654);
    assert_int_equal(w.q_raw[2], 1799999);
    assert_int_equal(w.q_raw[3], -1800000);
    assert_int_equal(w.speed_raw, 1234);
#if PB_JOINTS == PB_PROTO_JOINTS
    pb_waypoint_t pw;
    pb_proto_to_waypoint(&w, &pw);
    PBT_NEAR(pw.q_deg[0], 12.3456, 2e-5);
    PBT_NEAR(pw.q_deg[3], -180.0, 2e-5);
    PBT_NEAR(pw.speed_deg_s, 12.34, 2e-6);
#endif

    /* a part out of order: refused, and nothing in progress afterwards */
    const int part_order = PB_ERR_PROTO_REJECT; /* Reason PART_ORDER in rej (checked below) */
    assert_int_equal(pb_proto_wp_feed(&a, p1, 8, &w, &rej), part_order);
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE);
    assert_int_equal(rej.selector, 1);
    assert_int_equal(rej.seq, 41);
    assert_int_equal(rej.info, 0); /* part 0 expected */

    /* parts of two waypoints mixed: part 1 of 42 after part 0 of 41 */
    assert_int_equal(pb_proto_wp_feed(&a, p0, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(pb_proto_wp_feed(&a, other1, 8, &w, &rej), part_order);
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE);
    assert_int_equal(rej.seq, 42);
    assert_int_equal(rej.info, 1);
    /* ... the partial 41 was dropped: its part 1 is now out of order too */
    assert_int_equal(pb_proto_wp_feed(&a, p1, 8, &w, &rej), part_order);
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE);

    /* a new part 0 while one is in progress: refused, both dropped */
    assert_int_equal(pb_proto_wp_feed(&a, p0, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(pb_proto_wp_feed(&a, other0, 8, &w, &rej), part_order);
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE);
    assert_int_equal(rej.info, 1);
    assert_int_equal(pb_proto_wp_feed(&a, p1, 8, &w, &rej), part_order);
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE);

    /* bad length, unknown part: refused, but the waypoint in progress is
     * kept (such a frame is no part of a waypoint: another node's, issue 14) */
    assert_int_equal(pb_proto_wp_feed(&a, p0, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(pb_proto_wp_feed(&a, p1, 7, &w, &rej), PB_ERR_PROTO_REJECT);
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_BAD_LENGTH_CHOICE);
    assert_int_equal(rej.info, 8);
    assert_int_equal(pb_proto_wp_feed(&a, bad, 8, &w, &rej), PB_ERR_PROTO_REJECT);
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_UNKNOWN_VALUE_CHOICE);
    assert_int_equal(rej.selector, 3);
    assert_int_equal(pb_proto_wp_feed(&a, p1, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(pb_proto_wp_feed(&a, other0, 8, &w, &rej), part_order); /* drop it */
    assert_int_equal(rej.reason, PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE);

    /* and a clean waypoint still goes through afterwards */
    assert_int_equal(pb_proto_wp_feed(&a, other0, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(pb_proto_wp_feed(&a, other1, 8, &w, &rej), PB_PROTO_WP_PART);
    wp_frame(p2, 2u, 42u, 0.0, 0.0, 0.0);
    assert_int_equal(pb_proto_wp_feed(&a, p2, 8, &w, &rej), PB_PROTO_WP_DONE);
    assert_int_equal(w.seq, 42);
    assert_int_equal(w.q_raw[3], 40000);
}

#if PB_JOINTS == PB_PROTO_JOINTS
/* ---- mapping: pb_setpoint_t -> 4 frames, and a whole recording ----------- */

static void test_setpoint_mapping(void **state)
{
    (void)state;
    pb_setpoint_t sp;
    sp.tick = 1234567u;
    const double q[4] = {1.5, -250.0, 100.0, 0.0};
    const double v[4] = {-3.0, 0.0, 400.0, 1.0};
    const double a[4] = {10.0, 0.0, 0.0, -4000.0};
    for (int j = 0; j < 4; j++) {
        sp.q_deg[j] = (pb_real_t)q[j];
        sp.v_deg_s[j] = (pb_real_t)v[j];
        sp.a_deg_s2[j] = (pb_real_t)a[j];
    }
    uint8_t frames[PB_PROTO_JOINTS][8];
    assert_int_equal(pb_proto_pack_setpoint(&sp, frames), 0xEu); /* J2 q, J3 v, J4 a saturated */
    for (int j = 0; j < 4; j++) {
        uint8_t one[8];
        (void)pb_proto_pack_sp_joint(sp.tick, j + 1, (float)q[j], (float)v[j], (float)a[j], one);
        assert_memory_equal(one, frames[j], 8);
        pb_proto_sp_joint_t d;
        assert_int_equal(pb_proto_unpack_sp_joint(j + 1, frames[j], 8, &d), 0);
        assert_int_equal(d.tick_tag, sp.tick & 7u);
        assert_int_equal(d.sat, j == 0 ? 0 : 1);
    }
}

/* Every tick of the shared planner cases, recorded through the protocol,
 * verifies against the planner's own setpoints to 1e-4 deg, 1e-3 deg/s,
 * 1e-2 deg/s^2. */
static void test_recording_resolution(void **state)
{
    (void)state;
    static pbt_case_t c;
    static pb_planner_t p;
    char name[64];
    long want_ticks = 0;
    double worst[3] = {0.0, 0.0, 0.0};
    long total = 0;
    for (int i = 0;; i++) {
        const int rc = pbt_vector_case(i, &c, name, sizeof name, &want_ticks);
        assert_true(rc >= 0);
        if (rc == 0) {
            break;
        }
        assert_int_equal(pb_init(&p, &c.cfg, c.wp[0]), PB_OK);
        int pushed = 1, status = PB_RUNNING;
        long ticks = 0;
        while (status != PB_FINISHED && ticks < 10000000L) {
            while (pushed < c.n_wp && pb_free_slots(&p) > 0u) {
                pb_waypoint_t wp;
                for (int j = 0; j < PB_JOINTS; j++) {
                    wp.q_deg[j] = c.wp[pushed][j];
                }
                wp.speed_deg_s = c.speed[pushed];
                wp.tag = (uint32_t)pushed;
                assert_int_equal(pb_push(&p, &wp), PB_OK);
                pushed++;
            }
            if (pushed == c.n_wp && !p.ended) {
                assert_int_equal(pb_end_stream(&p), PB_OK);
            }
            pb_setpoint_t sp;
            status = pb_step(&p, &sp);
            assert_true(status >= 0);
            ticks++;
            uint8_t frames[PB_PROTO_JOINTS][8];
            assert_int_equal(pb_proto_pack_setpoint(&sp, frames), 0u);
            for (int j = 0; j < 4; j++) {
                pb_proto_sp_joint_t d;
                assert_int_equal(pb_proto_unpack_sp_joint(j + 1, frames[j], 8, &d), 0);
                assert_int_equal(d.tick_tag, sp.tick & 7u);
                const double e[3] = {
                    fabs((double)parablend_can_setpoint_j1_pos_decode(d.pos) - (double)sp.q_deg[j]),
                    fabs((double)parablend_can_setpoint_j1_vel_decode(d.vel) - (double)sp.v_deg_s[j]),
                    fabs((double)parablend_can_setpoint_j1_acc_decode(d.acc) - (double)sp.a_deg_s2[j])};
                for (int k = 0; k < 3; k++) {
                    if (e[k] > worst[k]) {
                        worst[k] = e[k];
                    }
                }
            }
        }
        assert_int_equal(ticks, want_ticks);
        total += ticks;
    }
    printf("recording: %ld ticks, worst |error| q %.3g deg, v %.3g deg/s, a %.3g deg/s^2\n", total,
           worst[0], worst[1], worst[2]);
    assert_true(total > 0);
    assert_true(worst[0] <= 1e-4);
    assert_true(worst[1] <= 1e-3);
    assert_true(worst[2] <= 1e-2);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vectors),
        cmocka_unit_test(test_ids),
        cmocka_unit_test(test_raw_ranges),
        cmocka_unit_test(test_resolution_sweep),
        cmocka_unit_test(test_waypoint_assembly),
#if PB_JOINTS == PB_PROTO_JOINTS
        cmocka_unit_test(test_setpoint_mapping),
        cmocka_unit_test(test_recording_resolution),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
