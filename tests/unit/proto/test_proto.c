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

/* Each message's signals, listed once: S(msg, field, "Dbc", tol) for a
 * scaled signal (ENC/DEC above), R(msg, field, "Dbc") for a 32-bit integer,
 * which a float would not hold, so it is set and compared raw (the firmware
 * does the same with pb_setpoint_t.tick). */
#define SIGS_CONTROL(S, R)                                                                         \
    S(control, command, "Command", 0.0)                                                            \
    S(control, proto_version, "ProtoVersion", 0.0)                                                 \
    S(control, start_mode, "StartMode", 0.0)                                                       \
    S(control, session, "Session", 0.0)
#define SIGS_SYNC(S, R) S(sync, session, "Session", 0.0)
#define SIGS_SETPOINT(msg, S, R)                                                                   \
    S(msg, tick_tag, "TickTag", 0.0)                                                               \
    S(msg, sat, "Sat", 0.0)                                                                        \
    S(msg, pos, "Pos", 1e-4)                                                                       \
    S(msg, vel, "Vel", 1.5e-3)                                                                     \
    S(msg, acc, "Acc", 1.5e-2)
#define SIGS_SETPOINT_J1(S, R) SIGS_SETPOINT(setpoint_j1, S, R)
#define SIGS_SETPOINT_J2(S, R) SIGS_SETPOINT(setpoint_j2, S, R)
#define SIGS_SETPOINT_J3(S, R) SIGS_SETPOINT(setpoint_j3, S, R)
#define SIGS_SETPOINT_J4(S, R) SIGS_SETPOINT(setpoint_j4, S, R)
#define SIGS_REJECT(S, R)                                                                          \
    S(reject, rejected_id, "RejectedId", 0.0)                                                      \
    S(reject, reason, "Reason", 0.0)                                                               \
    S(reject, selector, "Selector", 0.0)                                                           \
    S(reject, seq, "Seq", 0.0)                                                                     \
    S(reject, info, "Info", 0.0)
#define SIGS_STATUS(S, R)                                                                          \
    S(status, proto_version, "ProtoVersion", 0.0)                                                  \
    S(status, state, "State", 0.0)                                                                 \
    S(status, lockstep, "Lockstep", 0.0)                                                           \
    S(status, end_of_stream, "EndOfStream", 0.0)                                                   \
    S(status, saturated, "Saturated", 0.0)                                                         \
    S(status, starved, "Starved", 0.0)                                                             \
    S(status, free_slots, "FreeSlots", 0.0)                                                        \
    S(status, last_seq, "LastSeq", 0.0)                                                            \
    S(status, fault_code, "FaultCode", 0.0)                                                        \
    S(status, reject_count, "RejectCount", 0.0)                                                    \
    S(status, late_ticks, "LateTicks", 0.0)
#define SIGS_PROGRESS(S, R)                                                                        \
    R(progress, tick, "Tick")                                                                      \
    S(progress, reached_seq, "ReachedSeq", 0.0)                                                    \
    S(progress, sat_ticks, "SatTicks", 0.0)                                                        \
    S(progress, rx_overflows, "RxOverflows", 0.0)
#define SIGS_HEARTBEAT(S, R)                                                                       \
    S(heartbeat, counter, "Counter", 0.0)                                                          \
    S(heartbeat, proto_version, "ProtoVersion", 0.0)
#define SIGS_WAYPOINT(S, R)                                                                        \
    S(waypoint, part, "Part", 0.0)                                                                 \
    S(waypoint, seq, "Seq", 0.0)                                                                   \
    S(waypoint, q1, "Q1", 1e-4)                                                                    \
    S(waypoint, q2, "Q2", 1e-4)                                                                    \
    S(waypoint, q3, "Q3", 1e-4)                                                                    \
    S(waypoint, q4, "Q4", 1e-4)                                                                    \
    S(waypoint, speed, "Speed", 1e-2)
/* The per-joint binary32 items of CONFIG: Vmax1..Vmax4 and so on. */
#define CFG4(S, name, field)                                                                       \
    S(config, field##1, name "1", F32)                                                             \
    S(config, field##2, name "2", F32)                                                             \
    S(config, field##3, name "3", F32)                                                             \
    S(config, field##4, name "4", F32)
#define SIGS_CONFIG(S, R)                                                                          \
    S(config, item, "Item", 0.0)                                                                   \
    S(config, commit_version, "CommitVersion", 0.0)                                                \
    S(config, session, "Session", 0.0)                                                             \
    S(config, ratio, "Ratio", F32)                                                                 \
    R(config, rate_hz, "RateHz")                                                                   \
    R(config, min_ramp_ticks, "MinRampTicks")                                                      \
    R(config, hb_timeout_ms, "HbTimeoutMs")                                                        \
    R(config, telemetry_every, "TelemetryEvery")                                                   \
    CFG4(S, "Vmax", vmax) CFG4(S, "Amax", amax) CFG4(S, "Jmax", jmax)                              \
    CFG4(S, "Qmin", qmin) CFG4(S, "Qmax", qmax)
#define SIGS_TIMING(S, R)                                                                          \
    R(timing, missed_ticks, "MissedTicks")                                                         \
    S(timing, worst_latency_us, "WorstLatencyUs", 0.0)                                             \
    S(timing, mean_latency_us, "MeanLatencyUs", 0.0)
/* REPORT: the held items (the WAYPOINT position encoding) and, of the
 * configuration items (CONFIG's layout, checked there), Vmax1 and RateHz. */
#define SIGS_REPORT(S, R)                                                                          \
    S(report, item, "Item", 0.0)                                                                   \
    S(report, valid, "Valid", 0.0)                                                                 \
    S(report, held_q1, "HeldQ1", 1e-4)                                                             \
    S(report, held_q2, "HeldQ2", 1e-4)                                                             \
    S(report, held_q3, "HeldQ3", 1e-4)                                                             \
    S(report, held_q4, "HeldQ4", 1e-4)                                                             \
    S(report, vmax1, "Vmax1", F32)                                                                 \
    R(report, rate_hz, "RateHz")

#define ENC_S(msg, field, dbc, tol) ENC(msg, field, dbc);
#define DEC_S(msg, field, dbc, tol) DEC(msg, field, dbc, tol);
#define ENC_R(msg, field, dbc)                                                                     \
    do {                                                                                           \
        kv_t *k_ = find(r, dbc);                                                                   \
        if (k_ != NULL) {                                                                          \
            m.field = (uint32_t)k_->v;                                                             \
            k_->used = 1;                                                                          \
        }                                                                                          \
    } while (0);
#define DEC_R(msg, field, dbc)                                                                     \
    do {                                                                                           \
        kv_t *k_ = find(r, dbc);                                                                   \
        if (k_ != NULL) {                                                                          \
            assert_int_equal(u.field, (uint32_t)k_->v);                                            \
        }                                                                                          \
    } while (0);

/* check_<msg>: encode the row's signals, pack and compare the bytes, unpack
 * the row's bytes and decode each signal back. */
#define CHECK_MSG(msg, SIGS)                                                                       \
    static void check_##msg(row_t *r)                                                              \
    {                                                                                              \
        MSG_VARS(msg);                                                                             \
        SIGS(ENC_S, ENC_R)                                                                         \
        PACK_UNPACK(msg);                                                                          \
        SIGS(DEC_S, DEC_R)                                                                         \
    }
CHECK_MSG(control, SIGS_CONTROL)
CHECK_MSG(sync, SIGS_SYNC)
CHECK_MSG(setpoint_j1, SIGS_SETPOINT_J1)
CHECK_MSG(setpoint_j2, SIGS_SETPOINT_J2)
CHECK_MSG(setpoint_j3, SIGS_SETPOINT_J3)
CHECK_MSG(setpoint_j4, SIGS_SETPOINT_J4)
CHECK_MSG(reject, SIGS_REJECT)
CHECK_MSG(status, SIGS_STATUS)
CHECK_MSG(progress, SIGS_PROGRESS)
CHECK_MSG(heartbeat, SIGS_HEARTBEAT)
CHECK_MSG(waypoint, SIGS_WAYPOINT)
CHECK_MSG(config, SIGS_CONFIG)
CHECK_MSG(timing, SIGS_TIMING)
CHECK_MSG(report, SIGS_REPORT)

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
    {"REPORT", PARABLEND_CAN_REPORT_FRAME_ID, PARABLEND_CAN_REPORT_LENGTH, check_report, 0},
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

/* PB_PROTO_*_RAW_MIN/MAX agree with the DBC: the generated range check
 * takes both ends and refuses the raw values just outside them. */
#define RAW_EDGES(in_range, lo, hi)                                                                \
    do {                                                                                           \
        assert_true(in_range((int32_t)(lo)));                                                      \
        assert_true(in_range((int32_t)(hi)));                                                      \
        assert_false(in_range((int32_t)(lo)-1));                                                   \
        assert_false(in_range((int32_t)(hi) + 1));                                                 \
    } while (0)
#define RAW_RANGE(msg)                                                                             \
    do {                                                                                           \
        RAW_EDGES(parablend_can_##msg##_pos_is_in_range, PB_PROTO_POS_RAW_MIN, PB_PROTO_POS_RAW_MAX); \
        RAW_EDGES(parablend_can_##msg##_vel_is_in_range, PB_PROTO_VEL_RAW_MIN, PB_PROTO_VEL_RAW_MAX); \
        RAW_EDGES(parablend_can_##msg##_acc_is_in_range, PB_PROTO_ACC_RAW_MIN, PB_PROTO_ACC_RAW_MAX); \
    } while (0)

static void test_raw_ranges(void **state)
{
    (void)state;
    RAW_RANGE(setpoint_j1);
    RAW_RANGE(setpoint_j2);
    RAW_RANGE(setpoint_j3);
    RAW_RANGE(setpoint_j4);
    /* waypoint positions use the setpoint position encoding */
    RAW_EDGES(parablend_can_waypoint_q1_is_in_range, PB_PROTO_POS_RAW_MIN, PB_PROTO_POS_RAW_MAX);
    RAW_EDGES(parablend_can_waypoint_q4_is_in_range, PB_PROTO_POS_RAW_MIN, PB_PROTO_POS_RAW_MAX);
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

#define PART_ORDER PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE

/* Feeds a frame that must be refused (PB_ERR_PROTO_REJECT) with this Reason,
 * leaving *out alone; returns the REJECT it fills in. */
static struct parablend_can_reject_t refused(pb_proto_wp_asm_t *a, const uint8_t *data, size_t len,
                                             uint8_t reason)
{
    struct parablend_can_reject_t rej;
    pb_proto_waypoint_t out, untouched;
    memset(&rej, 0, sizeof rej);
    memset(&out, 0x5A, sizeof out);
    untouched = out;
    assert_int_equal(pb_proto_wp_feed(a, data, len, &out, &rej), PB_ERR_PROTO_REJECT);
    assert_int_equal(rej.reason, reason);
    assert_memory_equal(&out, &untouched, sizeof out);
    return rej;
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
    rej = refused(&a, p1, 8, PART_ORDER);
    assert_int_equal(rej.selector, 1);
    assert_int_equal(rej.seq, 41);
    assert_int_equal(rej.info, 0); /* part 0 expected */

    /* parts of two waypoints mixed: part 1 of 42 after part 0 of 41 */
    assert_int_equal(pb_proto_wp_feed(&a, p0, 8, &w, &rej), PB_PROTO_WP_PART);
    rej = refused(&a, other1, 8, PART_ORDER);
    assert_int_equal(rej.seq, 42);
    assert_int_equal(rej.info, 1);
    /* ... the partial 41 was dropped: its part 1 is now out of order too */
    (void)refused(&a, p1, 8, PART_ORDER);

    /* a new part 0 while one is in progress: refused, both dropped */
    assert_int_equal(pb_proto_wp_feed(&a, p0, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(refused(&a, other0, 8, PART_ORDER).info, 1);
    (void)refused(&a, p1, 8, PART_ORDER);

    /* bad length, unknown part: refused, but the waypoint in progress is
     * kept (such a frame is no part of a waypoint: another node's, issue 14) */
    assert_int_equal(pb_proto_wp_feed(&a, p0, 8, &w, &rej), PB_PROTO_WP_PART);
    assert_int_equal(refused(&a, p1, 7, PARABLEND_CAN_REJECT_REASON_BAD_LENGTH_CHOICE).info, 8);
    assert_int_equal(refused(&a, bad, 8, PARABLEND_CAN_REJECT_REASON_UNKNOWN_VALUE_CHOICE).selector, 3);
    assert_int_equal(pb_proto_wp_feed(&a, p1, 8, &w, &rej), PB_PROTO_WP_PART);
    (void)refused(&a, other0, 8, PART_ORDER); /* drop it */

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
