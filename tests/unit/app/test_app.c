/// The application layer (firmware/app/*.c, parablend/app.h) against a fake
/// in-memory port: an RX queue the test fills with host frames and a TX log
/// of everything the device sends. The paper's benchmark is configured and
/// streamed over the protocol, run in lockstep by SYNC frames, and every
/// SETPOINT frame is decoded and compared with pb_planner driven directly;
/// then one test per REJECT reason, each checking that nothing moved.
///
/// The protocol carries 4 joints: for other PB_JOINTS this is an empty suite.
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <cmocka.h>
#include <stdio.h>
#include <string.h>

#include "parablend/app.h"
#include "fake_port.h"
#include "host_frames.h"
#include "pb_testutil.h"

#if PB_JOINTS == PB_PROTO_JOINTS

#define BASE 0x120u
#define ID(name) pb_proto_id(BASE, PARABLEND_CAN_##name##_FRAME_ID)
#define TX_CAP 65536u
#define RX_CAP 1024u

/* The fake port (tests/support/fake_port.h) and its TX log. Static: the TX
 * log of a whole run is ~1 MB. */
static pb_fake_frame_t tx_log[TX_CAP];
static pb_fake_port_t fk;
static pb_app_t app;

static void host_send(uint32_t id, const uint8_t *d, uint8_t len)
{
    assert_int_equal(pb_fake_host_send(&fk, id, d, len), 0);
}

/* A booted device on the fake port, with the fake's clock or without. */
static void boot(int with_clock)
{
    pb_port_t port;
    pb_fake_init(&fk, BASE, RX_CAP, tx_log, TX_CAP);
    pb_fake_port(&fk, &port, with_clock);
    assert_int_equal(pb_app_init(&app, &port, BASE), PB_OK);
}

static int setup(void **state)
{
    (void)state;
    boot(0);
    return 0;
}

/* Every frame the device sent fit in the log. */
static int teardown(void **state)
{
    (void)state;
    assert_int_equal(fk.tx_lost, 0);
    return 0;
}

/* ---- host side helpers -------------------------------------------------- */

/* The session token of "this host" (COMMIT, CONTROL, SYNC; app.h C14). */
static uint16_t host_session = 0x5A17u;

static void control(uint8_t cmd, uint8_t ver, uint8_t mode)
{
    struct parablend_can_control_t m = {cmd, ver, mode, host_session};
    uint8_t d[8];
    assert_int_equal(parablend_can_control_pack(d, &m, 8), 5);
    host_send(ID(CONTROL), d, 5);
}

static void cfg_item(uint8_t item, float f, uint32_t u)
{
    uint8_t d[8];
    assert_int_equal(pb_host_config_item(d, item, f, u, host_session), 8);
    host_send(ID(CONFIG), d, 8);
}

/* The paper's configuration, as the host has it in float. */
static const float VMAX = 10.0f, AMAX = 20.0f, RATIO = 0.8f;

static void configure(void)
{
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, RATIO, 0);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0, 1000);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE, 0, 4);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_HB_TIMEOUT_MS_CHOICE, 0, 0);
    for (uint8_t j = 0; j < 4; j++) {
        cfg_item((uint8_t)(16 + j), VMAX, 0);
        cfg_item((uint8_t)(32 + j), AMAX, 0);
        cfg_item((uint8_t)(48 + j), 0.0f, 0);
        cfg_item((uint8_t)(64 + j), -180.0f, 0);
        cfg_item((uint8_t)(80 + j), 180.0f, 0);
    }
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
}

static void ref_config(pb_config_t *c)
{
    pb_config_default(c);
    for (int j = 0; j < 4; j++) {
        c->vmax_deg_s[j] = (pb_real_t)VMAX;
        c->amax_deg_s2[j] = (pb_real_t)AMAX;
        c->jmax_deg_s3[j] = 0;
    }
    c->ratio = (pb_real_t)RATIO;
    c->rate_hz = 1000u;
    c->min_ramp_ticks = 4u;
}

/* The planner driven directly with the test's configuration from the
 * origin through wp[0..n) (Seq 1..n, decoded as the device decodes them),
 * stream ended: what the device must send. */
static void ref_stream(pb_planner_t *ref, double (*wp)[4], int n)
{
    pb_config_t cfg;
    const pb_real_t q0[4] = {0, 0, 0, 0};
    ref_config(&cfg);
    assert_int_equal(pb_init(ref, &cfg, q0), PB_OK);
    for (int k = 0; k < n; k++) {
        pb_proto_waypoint_t w = {(uint16_t)(k + 1), {0, 0, 0, 0}, 0};
        pb_waypoint_t pw;
        for (int j = 0; j < 4; j++) {
            w.q_raw[j] = (int32_t)lround(wp[k][j] * 1e4);
        }
        pb_proto_to_waypoint(&w, &pw);
        assert_int_equal(pb_push(ref, &pw), PB_OK);
    }
    assert_int_equal(pb_end_stream(ref), PB_OK);
}

static void waypoint_raw(uint16_t seq, const int32_t q[4], uint16_t speed)
{
    uint8_t d[8];
    for (uint8_t part = 0; part < 3; part++) {
        assert_int_equal(pb_host_waypoint_part(d, part, seq, q, speed), 8);
        host_send(ID(WAYPOINT), d, 8);
    }
}

static void waypoint_deg(uint16_t seq, double q0, double q1, double q2, double q3)
{
    const int32_t q[4] = {(int32_t)lround(q0 * 1e4), (int32_t)lround(q1 * 1e4), (int32_t)lround(q2 * 1e4),
                          (int32_t)lround(q3 * 1e4)};
    waypoint_raw(seq, q, 0);
}

static void sync_frame(void)
{
    const uint8_t d[2] = {(uint8_t)(host_session & 0xFFu), (uint8_t)(host_session >> 8)};
    host_send(ID(SYNC), d, 2);
}

static int poll(void)
{
    return pb_app_poll(&app);
}

/* The last STATUS the device sent (fails if none). */
static struct parablend_can_status_t last_status(void)
{
    struct parablend_can_status_t s;
    for (unsigned i = fk.tx_n; i-- > 0u;) {
        if (fk.tx[i].id == ID(STATUS)) {
            assert_int_equal(parablend_can_status_unpack(&s, fk.tx[i].d, 8), 0);
            return s;
        }
    }
    fail_msg("no STATUS sent");
    return s;
}

/* REJECT frames sent from TX log index `from` on. */
static unsigned rejects_since(unsigned from, struct parablend_can_reject_t *last)
{
    unsigned n = 0;
    for (unsigned i = from; i < fk.tx_n; i++) {
        if (fk.tx[i].id == ID(REJECT)) {
            assert_int_equal(fk.tx[i].len, 8);
            assert_int_equal(parablend_can_reject_unpack(last, fk.tx[i].d, 8), 0);
            n++;
        }
    }
    return n;
}

/* ---- the paper's benchmark over the protocol ---------------------------- */

static int read_paper(double wp[16][4])
{
    FILE *f = fopen("tests/vectors/paper_formula2.csv", "r");
    char line[256];
    int n = 0;
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f)); /* header */
    while (n < 16 && fgets(line, sizeof line, f) != NULL) {
        if (sscanf(line, "%lf,%lf,%lf,%lf", &wp[n][0], &wp[n][1], &wp[n][2], &wp[n][3]) == 4) {
            n++;
        }
    }
    fclose(f);
    return n;
}

static void test_paper_lockstep(void **state)
{
    (void)state;
    double wp[16][4];
    const int n = read_paper(wp);
    assert_int_equal(n, 9); /* start + the paper's 8 waypoints */
    assert_true(wp[0][0] == 0.0 && wp[0][1] == 0.0 && wp[0][2] == 0.0 && wp[0][3] == 0.0);

    configure();
    poll();
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
    waypoint_deg(0, wp[0][0], wp[0][1], wp[0][2], wp[0][3]);
    poll();
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);

    /* Stream with credits = FreeSlots - (seq_sent - LastSeq), section 7. */
    uint16_t sent = 0;
    for (int guard = 0; sent < n - 1 && guard < 100; guard++) {
        const struct parablend_can_status_t s = last_status();
        const int credits = (int)s.free_slots - (int)(uint16_t)(sent - s.last_seq);
        if (credits <= 0) {
            poll();
            continue;
        }
        sent++;
        waypoint_deg(sent, wp[sent][0], wp[sent][1], wp[sent][2], wp[sent][3]);
        poll();
    }
    assert_int_equal(sent, n - 1);
    assert_int_equal(last_status().last_seq, n - 1);
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
    poll();
    const struct parablend_can_status_t s0 = last_status();
    assert_int_equal(s0.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    assert_int_equal(s0.lockstep, 1);
    assert_int_equal(s0.end_of_stream, 1);
    const unsigned mark = fk.tx_n;

    /* The timer must not tick a lockstep stream (C1). */
    pb_app_step(&app);
    for (unsigned i = mark; i < fk.tx_n; i++) {
        assert_true(fk.tx[i].id < ID(SETPOINT_J1) || fk.tx[i].id > ID(SETPOINT_J4));
    }
    long syncs = 0;
    while (app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE && syncs < 20000) {
        sync_frame();
        poll();
        syncs++;
    }
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    assert_int_equal(rejects_since(0, &(struct parablend_can_reject_t){0}), 0);

    /* The same configuration and waypoints (decoded as the device did) straight into the planner. */
    pb_planner_t ref;
    ref_stream(&ref, wp + 1, n - 1);

    long ticks = 0;
    int rc = PB_RUNNING;
    unsigned i = mark;
    while (rc != PB_FINISHED) {
        pb_setpoint_t sp;
        rc = pb_step(&ref, &sp);
        assert_true(rc >= 0);
        ticks++;
        for (int j = 0; j < 4; j++) {
            while (i < fk.tx_n && !(fk.tx[i].id >= ID(SETPOINT_J1) && fk.tx[i].id <= ID(SETPOINT_J4))) {
                i++;
            }
            assert_true(i < fk.tx_n);
            assert_int_equal(fk.tx[i].id, ID(SETPOINT_J1) + (uint32_t)j); /* J1..J4 in order */
            pb_proto_sp_joint_t r;
            assert_int_equal(pb_proto_unpack_sp_joint(j + 1, fk.tx[i].d, fk.tx[i].len, &r), 0);
            assert_int_equal(r.tick_tag, sp.tick & 7u);
            assert_int_equal(r.sat, 0);
            PBT_NEAR(r.pos * 1e-4, sp.q_deg[j], 1e-4);
            PBT_NEAR(r.vel * 1.5e-3, sp.v_deg_s[j], 1e-3);
            PBT_NEAR(r.acc * 1.5e-2, sp.a_deg_s2[j], 1e-2);
            i++;
        }
    }
    assert_int_equal(ticks, syncs); /* one tick per SYNC, FINISHED on the same tick */
    for (; i < fk.tx_n; i++) { /* no setpoint after the last one */
        assert_true(fk.tx[i].id < ID(SETPOINT_J1) || fk.tx[i].id > ID(SETPOINT_J4));
    }
    /* The final PROGRESS: last tick and last Seq reached. */
    struct parablend_can_progress_t p = {0, 0, 0, 0};
    for (unsigned k = fk.tx_n; k-- > 0u;) {
        if (fk.tx[k].id == ID(PROGRESS)) {
            assert_int_equal(parablend_can_progress_unpack(&p, fk.tx[k].d, 8), 0);
            break;
        }
    }
    assert_int_equal(p.tick, (uint32_t)ticks);
    assert_int_equal(p.reached_seq, n - 1);
    printf("app: paper benchmark in lockstep, %ld ticks, %u frames sent\n", ticks, fk.tx_n);

    /* A SYNC after FINISHED is BAD_STATE. */
    const unsigned m2 = fk.tx_n;
    struct parablend_can_reject_t rj;
    sync_frame();
    poll();
    assert_int_equal(rejects_since(m2, &rj), 1);
    assert_int_equal(rj.reason, PARABLEND_CAN_REJECT_REASON_BAD_STATE_CHOICE);
}

/* ---- rejects ------------------------------------------------------------ */

/* Snapshot of everything a refused frame must leave alone. */
typedef struct {
    uint8_t state, lockstep, eos;
    uint16_t last_seq;
    uint32_t free, sp_tick;
    pb_app_cfg_t active;
    pb_planner_t pl;
} snap_t;

static void take(snap_t *s)
{
    memset(s, 0, sizeof *s);
    s->state = app.state;
    s->lockstep = app.lockstep;
    s->eos = app.eos;
    s->last_seq = app.last_seq;
    s->free = pb_free_slots(&app.pl);
    s->sp_tick = app.sp_tick;
    memcpy(&s->active, &app.active, sizeof s->active);
    memcpy(&s->pl, &app.pl, sizeof s->pl);
}

/* Sends nothing itself: polls, expects exactly one REJECT with this reason,
 * and that nothing changed. Returns the REJECT. */
static struct parablend_can_reject_t expect_reject(uint8_t reason)
{
    snap_t a, b;
    struct parablend_can_reject_t rj;
    const unsigned mark = fk.tx_n;
    take(&a);
    poll();
    take(&b);
    assert_int_equal(rejects_since(mark, &rj), 1);
    assert_int_equal(rj.reason, reason);
    assert_int_equal(a.state, b.state);
    assert_int_equal(a.last_seq, b.last_seq);
    assert_int_equal(a.free, b.free);
    assert_int_equal(a.sp_tick, b.sp_tick);
    assert_memory_equal(&a.active, &b.active, sizeof a.active);
    assert_memory_equal(&a.pl, &b.pl, sizeof a.pl);
    return rj;
}

static void to_ready(void)
{
    configure();
    waypoint_deg(0, 0, 0, 0, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);
}

static void to_running_lockstep(void)
{
    to_ready();
    waypoint_deg(1, 5, 0, 0, 0);
    waypoint_deg(2, 10, 0, 0, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
    poll();
    for (int k = 0; k < 10; k++) {
        sync_frame();
    }
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    assert_int_equal(app.sp_tick, 10u);
}

static void test_bad_length(void **state)
{
    (void)state;
    configure();
    poll();
    const uint8_t d[8] = {PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION};
    host_send(ID(CONTROL), d, 3); /* version 1's length */
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_LENGTH_CHOICE);
    assert_int_equal(rj.rejected_id, ID(CONTROL));
    assert_int_equal(rj.info, 5);
    host_send(ID(SYNC), d, 0); /* version 1's SYNC: no session */
    rj = expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_LENGTH_CHOICE);
    assert_int_equal(rj.info, 2);
}

static void test_unknown_id(void **state)
{
    (void)state;
    to_running_lockstep();
    const uint8_t d[8] = {0};
    host_send(BASE + 0xEu, d, 8);
    const struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_UNKNOWN_ID_CHOICE);
    assert_int_equal(rj.rejected_id, BASE + 0xEu);
    assert_int_equal(rj.info, 0xE);
    host_send(BASE + 0xFu, d, 8);
    assert_int_equal(expect_reject(PARABLEND_CAN_REJECT_REASON_UNKNOWN_ID_CHOICE).info, 0xF);
    /* Another block and device -> host offsets (TIMING 0xC and REPORT 0xD too): ignored, no REJECT. */
    const unsigned mark = fk.tx_n;
    host_send(BASE + 0x1Du, d, 8);
    host_send(ID(STATUS), d, 8);
    host_send(ID(TIMING), d, 8);
    host_send(ID(TIMING), d, 3);
    host_send(ID(REPORT), d, 8);
    assert_int_equal(poll(), 5);
    struct parablend_can_reject_t x;
    assert_int_equal(rejects_since(mark, &x), 0);
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
}

static void test_version_mismatch(void **state)
{
    (void)state;
    to_ready();
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION + 1, 0);
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_VERSION_MISMATCH_CHOICE);
    assert_int_equal(rj.selector, PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE);
    assert_int_equal(rj.info, PB_PROTO_VERSION);
    const uint8_t hb[2] = {7, PB_PROTO_VERSION + 1};
    host_send(ID(HEARTBEAT), hb, 2);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_VERSION_MISMATCH_CHOICE);
    /* A stop with a bad version is still carried out (never refused). */
    const unsigned mark = fk.tx_n;
    control(PARABLEND_CAN_CONTROL_COMMAND_STOP_CHOICE, 99, 0);
    poll();
    assert_int_equal(rejects_since(mark, &rj), 0);
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
}

static void test_sequence(void **state)
{
    (void)state;
    to_ready();
    waypoint_deg(1, 5, 0, 0, 0);
    waypoint_deg(2, 10, 0, 0, 0);
    poll();
    assert_int_equal(app.last_seq, 2);
    waypoint_deg(2, 10, 0, 0, 0); /* duplicate */
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_SEQUENCE_CHOICE);
    assert_int_equal(rj.seq, 2);
    assert_int_equal(rj.info, 3);
    assert_int_equal(rj.selector, 2);
    waypoint_deg(5, 10, 0, 0, 0); /* gap */
    rj = expect_reject(PARABLEND_CAN_REJECT_REASON_SEQUENCE_CHOICE);
    assert_int_equal(rj.info, 3);
    waypoint_deg(1, 10, 0, 0, 0); /* out of order */
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_SEQUENCE_CHOICE);
}

static void test_part_order(void **state)
{
    (void)state;
    to_ready();
    struct parablend_can_waypoint_t m;
    uint8_t d[8];
    memset(&m, 0, sizeof m);
    m.part = 1;
    m.seq = 1;
    assert_int_equal(parablend_can_waypoint_pack(d, &m, 8), 8);
    host_send(ID(WAYPOINT), d, 8);
    const struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_PART_ORDER_CHOICE);
    assert_int_equal(rj.selector, 1);
    assert_int_equal(rj.info, 0);
}

static void test_config_while_running(void **state)
{
    (void)state;
    to_running_lockstep();
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_VMAX1_CHOICE, 5.0f, 0);
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_CONFIG_WHILE_MOVING_CHOICE);
    assert_int_equal(rj.selector, PARABLEND_CAN_CONFIG_ITEM_VMAX1_CHOICE);
    assert_int_equal(rj.info, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_CONFIG_WHILE_MOVING_CHOICE);
}

static void test_waypoint_before_config(void **state)
{
    (void)state;
    waypoint_deg(0, 0, 0, 0, 0);
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_STATE_CHOICE);
    assert_int_equal(rj.info, PARABLEND_CAN_STATUS_STATE_IDLE_CHOICE);
    assert_int_equal(rj.rejected_id, ID(WAYPOINT));
    waypoint_deg(1, 0, 0, 0, 0);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_STATE_CHOICE);
    /* COMMIT before every item without a default was set once. */
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, 0.5f, 0);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
    rj = expect_reject(PARABLEND_CAN_REJECT_REASON_CONFIG_INCOMPLETE_CHOICE);
    assert_int_equal(rj.info, PARABLEND_CAN_CONFIG_ITEM_VMAX1_CHOICE);
}

/* Issue 15: only VmaxN and AmaxN must be sent; every other item has the
 * default docs/protocol.md's CONFIG table gives (typed here from that table:
 * Ratio 0.8, RateHz 1000, MinRampTicks 4, HbTimeoutMs 0, JmaxN 0, QminN and
 * QmaxN the DBC's -209.7152 and 209.7151). */
static void test_config_defaults(void **state)
{
    (void)state;
    for (uint8_t j = 0; j < 4; j++) {
        cfg_item((uint8_t)(16 + j), VMAX, 0);
        if (j != 2) {
            cfg_item((uint8_t)(32 + j), AMAX, 0);
        }
    }
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_CONFIG_INCOMPLETE_CHOICE);
    assert_int_equal(rj.info, PARABLEND_CAN_CONFIG_ITEM_AMAX3_CHOICE);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_AMAX3_CHOICE, AMAX, 0);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
    const unsigned mark = fk.tx_n;
    poll();
    assert_int_equal(rejects_since(mark, &rj), 0);
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
    assert_float_equal((double)app.active.pc.ratio, 0.8, 1e-7);
    assert_int_equal(app.active.pc.rate_hz, 1000);
    assert_int_equal(app.active.pc.min_ramp_ticks, 4);
    assert_int_equal(app.active.hb_timeout_ms, 0);
    for (int j = 0; j < 4; j++) {
        assert_true(app.active.pc.jmax_deg_s3[j] == 0);
        assert_true(app.active.qmin[j] == -209.7152f);
        assert_true(app.active.qmax[j] == 209.7151f);
    }
    /* Beyond the old +-180 deg: inside the defaults, accepted. */
    waypoint_deg(0, 200.0, -200.0, 0, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);
}

static void test_no_free_slot(void **state)
{
    (void)state;
    to_ready();
    for (uint16_t k = 1; k <= PB_RING_CAP; k++) {
        waypoint_deg(k, (double)k, 0, 0, 0);
        poll();
    }
    assert_int_equal(last_status().free_slots, 0);
    assert_int_equal(last_status().last_seq, PB_RING_CAP);
    waypoint_deg(PB_RING_CAP + 1, 0, 0, 0, 0);
    const struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_NO_FREE_SLOT_CHOICE);
    assert_int_equal(rj.seq, PB_RING_CAP + 1);
}

static void test_bad_value(void **state)
{
    (void)state;
    configure();
    poll();
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_VMAX2_CHOICE, NAN, 0);
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_VALUE_RANGE_CHOICE);
    assert_int_equal(rj.selector, PARABLEND_CAN_CONFIG_ITEM_VMAX2_CHOICE);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_AMAX1_CHOICE, INFINITY, 0);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_VALUE_RANGE_CHOICE);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0, 10);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_VALUE_RANGE_CHOICE);
    cfg_item(6, 0, 0); /* a gap in the item table */
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_UNKNOWN_VALUE_CHOICE);
    /* Qmin >= Qmax only shows at COMMIT, which leaves the active config alone. */
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_QMIN3_CHOICE, 190.0f, 0);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
    rj = expect_reject(PARABLEND_CAN_REJECT_REASON_VALUE_RANGE_CHOICE);
    assert_int_equal(rj.info, PARABLEND_CAN_CONFIG_ITEM_QMIN3_CHOICE);
    assert_true(app.active.pc.vmax_deg_s[1] == (pb_real_t)VMAX);
}

/* One CONFIG item in IDLE: 1 if the device refused it (VALUE_RANGE). */
static int item_refused(uint8_t item, float f, uint32_t u)
{
    struct parablend_can_reject_t rj;
    const unsigned mark = fk.tx_n;
    cfg_item(item, f, u);
    poll();
    if (rejects_since(mark, &rj) == 0u) {
        return 0;
    }
    assert_int_equal(rj.reason, PARABLEND_CAN_REJECT_REASON_VALUE_RANGE_CHOICE);
    return 1;
}

/* The ranges of the CONFIG items are the DBC's [min|max] (protocol/parablend.dbc,
 * typed here from the DBC, not from the code): each end accepted, the next
 * float (or integer) beyond it refused; VmaxN and AmaxN also refuse 0 (no
 * motion), JmaxN takes 0 (no jerk limit). */
static void test_config_ranges_are_the_dbcs(void **state)
{
    (void)state;
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, 0.0f, 0));
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, 0.99f, 0));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, nextafterf(0.99f, 1.0f), 0));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, -1e-30f, 0));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0, 49));
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0, 50));
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0, 20000));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0, 20001));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE, 0, 0)); /* issue 15 */
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE, 0, 1));
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE, 0, 1000));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE, 0, 1001));
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_HB_TIMEOUT_MS_CHOICE, 0, 60000));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_HB_TIMEOUT_MS_CHOICE, 0, 60001));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE, 0, 0)); /* C19 */
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE, 0, 1));
    assert_false(item_refused(PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE, 0, 1000));
    assert_true(item_refused(PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE, 0, 1001));
    for (uint8_t j = 0; j < 4; j++) {
        const uint8_t vm = (uint8_t)(16 + j), am = (uint8_t)(32 + j), jm = (uint8_t)(48 + j);
        const uint8_t qn = (uint8_t)(64 + j), qx = (uint8_t)(80 + j);
        assert_true(item_refused(vm, 0.0f, 0));
        assert_false(item_refused(vm, 393.0f, 0));
        assert_true(item_refused(vm, nextafterf(393.0f, 1e9f), 0));
        assert_true(item_refused(am, 0.0f, 0));
        assert_false(item_refused(am, 3930.0f, 0));
        assert_true(item_refused(am, nextafterf(3930.0f, 1e9f), 0));
        assert_false(item_refused(jm, 0.0f, 0));
        assert_true(item_refused(jm, -1e-30f, 0));
        assert_false(item_refused(jm, 1e7f, 0));
        assert_true(item_refused(jm, nextafterf(1e7f, 1e9f), 0));
        for (int k = 0; k < 2; k++) {
            const uint8_t q = k == 0 ? qn : qx;
            assert_false(item_refused(q, -209.7152f, 0));
            assert_true(item_refused(q, nextafterf(-209.7152f, -1e9f), 0));
            assert_false(item_refused(q, 209.7151f, 0));
            assert_true(item_refused(q, nextafterf(209.7151f, 1e9f), 0));
        }
    }
}

static void test_position_limit(void **state)
{
    (void)state;
    to_ready();
    waypoint_deg(1, 0, 0, 185, 0);
    const struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_POSITION_LIMIT_CHOICE);
    assert_int_equal(rj.info, 3);
}

static void test_busy_and_bad_state_sync(void **state)
{
    (void)state;
    to_running_lockstep();
    fk.busy_mask = 0x0Fu; /* the tick's setpoints cannot be queued ... */
    sync_frame();
    poll();
    assert_int_equal(app.sp_tick, 11u);
    sync_frame(); /* ... so the next SYNC is refused */
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_BUSY_CHOICE);
    fk.busy_mask = 0u;
    poll(); /* the waiting frames go out */
    assert_int_equal(app.sp_pending, 0);
    sync_frame();
    poll();
    assert_int_equal(app.sp_tick, 12u);
    /* QUICK_STOP (C13): STOPPING with the code at once, SYNCs tick the brake
     * to rest, then FAULTED, and SYNC is BAD_STATE. */
    control(PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE, 0, 0);
    poll();
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE);
    assert_int_equal(last_status().fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_QUICK_STOP_CHOICE);
    for (int k = 0; k < 1000 && app.state == PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE; k++) {
        sync_frame();
        poll();
    }
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(last_status().fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_QUICK_STOP_CHOICE);
    assert_true(app.sp_tick > 12u);
    sync_frame();
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_STATE_CHOICE);
    control(PARABLEND_CAN_CONTROL_COMMAND_FAULT_RESET_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
}

/* Timer mode with more waypoints than slots: the host only sends on credits,
 * so no waypoint is ever refused, and every Seq is reached. */
static void test_timer_credits(void **state)
{
    (void)state;
    enum { N = 40 };
    to_ready();
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_TIMER_CHOICE);
    poll();
    assert_int_equal(last_status().lockstep, 0);
    uint16_t sent = 0;
    int max_in_flight = 0;
    long t = 0;
    for (; t < 400000 && app.state != PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE; t++) {
        const struct parablend_can_status_t s = last_status();
        const int credits = (int)s.free_slots - (int)(uint16_t)(sent - s.last_seq);
        if (credits > 0 && sent < N) {
            sent++;
            waypoint_deg(sent, (sent & 1u) ? 2.0 : 0.0, 0.5 * sent, 0, -0.25 * sent);
            if (sent == N) {
                control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
            }
        }
        const int in_flight = (int)(uint16_t)(sent - app.reached_seq);
        max_in_flight = in_flight > max_in_flight ? in_flight : max_in_flight;
        poll();
        pb_app_step(&app);
        if (fk.tx_n > TX_CAP - 64u) {
            fk.tx_n = 0; /* the log would overflow (~60 s of motion): restart it, re-announce STATUS; reject_count below covers the dropped part */
            pb_app_step(&app);
            app.status_due = 1u;
            poll();
        }
    }
    struct parablend_can_reject_t rj;
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    assert_int_equal(rejects_since(0, &rj), 0);
    assert_int_equal(app.reject_count, 0);
    assert_int_equal(app.reached_seq, N);
    assert_true(max_in_flight <= PB_RING_CAP);
    assert_true(app.held_q[1] == app.pl.pos_deg[1]);
}

/* The link down for 50 ticks of a timer stream (app.h C3): no fault, the
 * motion runs on, the ticks whose setpoints could not go out are counted in
 * LateTicks and never sent, and sending resumes with the tick that is due
 * when the link is back; the stream finishes as planned. */
static void test_link_down_timer(void **state)
{
    (void)state;
    to_ready();
    waypoint_deg(1, 5, -2, 0, 1);
    waypoint_deg(2, 8, -4, 1, 1);
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_TIMER_CHOICE);
    poll();
    long t = 0, down_from = 300, down_to = 350;
    unsigned sp_frames = 0, tx0 = fk.tx_n;
    for (; t < 100000 && app.state != PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE; t++) {
        fk.link_down = (uint8_t)(t >= down_from && t < down_to);
        poll();
        assert_int_equal(pb_app_step(&app), PB_OK);
        assert_int_equal(pb_app_state(&app) == PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE, 0);
        if (t == down_to - 1) {
            assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
            assert_int_equal(app.sp_pending, 4); /* the tick of now waits for the link */
        }
    }
    for (unsigned i = tx0; i < fk.tx_n; i++) {
        sp_frames += (fk.tx[i].id == ID(SETPOINT_J1));
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    assert_int_equal(app.fault, 0);
    /* 50 ticks down: the last one's setpoints go out at the next poll, the
     * 49 before it are lost, and every tick is either sent or counted. */
    assert_int_equal(app.late_ticks, 49);
    assert_int_equal(app.lost_ticks, 49);
    assert_int_equal(last_status().late_ticks, 49);
    assert_int_equal(sp_frames + app.late_ticks, app.sp_tick);
    assert_true(app.held_q[0] == (pb_real_t)8.0f);
}

/* After a fault: FAULT_RESET (CONFIGURED, no fault code), then a new stream
 * from where the arm rests back to 0 runs to FINISHED. hb: a HEARTBEAT sent
 * every 1 ms tick (a heartbeat timeout is configured), or NULL. */
static void fault_reset_and_return(const uint8_t hb[2])
{
    control(PARABLEND_CAN_CONTROL_COMMAND_FAULT_RESET_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
    assert_int_equal(app.fault, PARABLEND_CAN_STATUS_FAULT_CODE_NONE_CHOICE);
    waypoint_deg(0, (double)app.held_q[0], (double)app.held_q[1], (double)app.held_q[2],
                 (double)app.held_q[3]);
    waypoint_deg(1, 0, 0, 0, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    for (int k = 0; k < 100000 && app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE; k++) {
        if (hb != NULL) {
            fk.now_us += 1000u;
            host_send(ID(HEARTBEAT), hb, 2);
            poll();
        }
        pb_app_step(&app);
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    PBT_NEAR(app.held_q[0], 0.0, 1e-9);
}

/* With a clock and HB_TIMEOUT_MS set, silence in RUNNING faults the device. */
static void test_heartbeat_timeout(void **state)
{
    (void)state;
    boot(1); /* with the fake's clock */
    fk.now_us = 1000u;
    configure();
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_HB_TIMEOUT_MS_CHOICE, 0, 100);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
    waypoint_deg(0, 0, 0, 0, 0);
    waypoint_deg(1, 5, 0, 0, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    const uint8_t hb[2] = {1, PB_PROTO_VERSION};
    for (int k = 0; k < 5; k++) { /* heartbeats every 50 ms keep it alive */
        fk.now_us += 50000u;
        host_send(ID(HEARTBEAT), hb, 2);
        poll();
        pb_app_step(&app);
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    /* A waypoint more, then the host goes silent mid-motion (C9). */
    waypoint_deg(2, 10, 0, 0, 0);
    poll();
    fk.now_us += 100001u;
    pb_app_step(&app);
    /* The code is reported at once; the arm comes to rest first. */
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE);
    assert_int_equal(last_status().fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_HEARTBEAT_TIMEOUT_CHOICE);
    /* ... on the last waypoint accepted, within the limits, without a jump. */
    pb_real_t prev_q = app.held_q[0], prev_a = PB_R(0.0);
    long ticks = 0;
    while (app.state == PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE && ticks < 100000) {
        const unsigned mark = fk.tx_n;
        pb_app_step(&app);
        ticks++;
        for (unsigned i = mark; i < fk.tx_n; i++) {
            if (fk.tx[i].id == ID(SETPOINT_J1)) {
                struct parablend_can_setpoint_j1_t sp;
                assert_int_equal(parablend_can_setpoint_j1_unpack(&sp, fk.tx[i].d, 8), 0);
                const double q = parablend_can_setpoint_j1_pos_decode(sp.pos);
                const double a = parablend_can_setpoint_j1_acc_decode(sp.acc);
                assert_true(fabs(q - (double)prev_q) <= 10.0 / 1000.0 * 1.001 + 1e-4);
                assert_true(fabs(a) <= 20.0 * 1.001 + 0.015);
                assert_true(fabs(a - (double)prev_a) <= 20.0 / 2.0);
                prev_q = (pb_real_t)q;
                prev_a = (pb_real_t)a;
            }
        }
    }
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(last_status().fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_HEARTBEAT_TIMEOUT_CHOICE);
    PBT_NEAR(app.held_q[0], 10.0, 1e-9);
    PBT_NEAR(prev_q, 10.0, 1e-4);
    assert_true(ticks > 500); /* it moved on to waypoint 2, 5 deg on */
    /* After a fault reset a new stream works. */
    fault_reset_and_return(hb);
}

/* STOP while running: the core's controlled stop (C8). With eight waypoints
 * queued, it rests on the end of the segment running or the next one, the
 * rest are dropped (never reached), and it ends FINISHED with credits back. */
static void test_stop_drops_queued_waypoints(void **state)
{
    (void)state;
    to_ready();
    for (uint16_t k = 1; k <= 8; k++) {
        waypoint_deg(k, 5.0 * k, 0, 0, 0); /* one direction: passed at speed */
    }
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    for (int k = 0; k < 1200; k++) { /* past waypoint 1 (5 deg at 10 deg/s) */
        pb_app_step(&app);
    }
    assert_int_equal(app.reached_seq, 1u);
    control(PARABLEND_CAN_CONTROL_COMMAND_STOP_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE);
    waypoint_deg(9, 45, 0, 0, 0);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_STATE_CHOICE);
    long ticks = 0;
    while (app.state == PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE && ticks < 100000) {
        pb_app_step(&app);
        ticks++;
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    /* Running toward waypoint 2 at speed: rest on 3, at most. */
    assert_true(app.reached_seq == 2u || app.reached_seq == 3u);
    PBT_NEAR(app.held_q[0], 5.0 * app.reached_seq, 1e-9);
    assert_int_equal(pb_free_slots(&app.pl), (uint32_t)PB_RING_CAP);
    assert_int_equal(last_status().fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_NONE_CHOICE);
}

/* QUICK_STOP while moving (C13), in timer mode: STOPPING with the code at
 * once; setpoints go on, each joint braking to rest within the limits (the
 * decoded setpoints: |v| <= vmax, |a| <= amax, no acceleration step: |da| per
 * tick <= J dt with J = amax / (4 dt)), then FAULTED after the tick at rest.
 * The queued waypoints are dropped; FAULT_RESET and a new stream from where
 * it rests work. Stopped while accelerating (tick 300) and while cruising
 * (tick 1200), with all four joints moving. */
static long quick_stop_run(int stop_tick)
{
    setup(NULL);
    to_ready();
    for (uint16_t k = 1; k <= 8; k++) {
        waypoint_deg(k, 5.0 * k, -3.0 * k, 2.0 * k, 1.0 * k); /* one direction: passed at speed */
    }
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    double prev_q[4] = {0}, prev_v[4] = {0}, prev_a[4] = {0};
    const double dt = 1e-3, J = 20.0 / (4.0 * dt);
    /* setpoint resolution (section 4): 1e-4 deg, 1.5e-3 deg/s, 1.5e-2 deg/s^2 */
    const double rq = 1e-4, rv = 1.5e-3, ra = 1.5e-2;
    long ticks = 0, after = 0;
    int stopped = 0;
    uint16_t reached_at_stop = 0;
    double brake_s = 0.0; /* the slowest joint's brake */
    for (; ticks < 100000; ticks++) {
        if (ticks == stop_tick) {
            reached_at_stop = app.reached_seq;
            control(PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE, 0, 0);
            poll();
            assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE);
            assert_int_equal(last_status().fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_QUICK_STOP_CHOICE);
            assert_int_equal(pb_free_slots(&app.pl), (uint32_t)PB_RING_CAP); /* all dropped */
            assert_int_equal(last_status().free_slots, 0); /* no credits while STOPPING */
            waypoint_deg(9, 45, 0, 0, 0);
            (void)expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_STATE_CHOICE);
            stopped = 1;
            for (int j = 0; j < 4; j++) {
                brake_s = fmax(brake_s, (double)pb_brake_duration(&app.pl.brake[j]));
            }
        }
        if (stopped && app.state != PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE) {
            break;
        }
        const unsigned mark = fk.tx_n;
        pb_app_step(&app);
        after += stopped;
        int seen = 0;
        for (unsigned i = mark; i < fk.tx_n; i++) {
            if (fk.tx[i].id < ID(SETPOINT_J1) || fk.tx[i].id > ID(SETPOINT_J4)) {
                continue;
            }
            const int j = (int)(fk.tx[i].id - ID(SETPOINT_J1));
            pb_proto_sp_joint_t r;
            assert_int_equal(pb_proto_unpack_sp_joint(j + 1, fk.tx[i].d, fk.tx[i].len, &r), 0);
            const double q = r.pos * 1e-4, v = r.vel * 1.5e-3, a = r.acc * 1.5e-2;
            if (stopped) {
                if (!(fabs(v) <= 10.0 + rv && fabs(a) <= 20.0 + ra && fabs(a - prev_a[j]) <= J * dt * 1.001 + 2.0 * ra &&
                      fabs(q - prev_q[j]) <= 10.0 * dt * 1.001 + 2.0 * rq)) {
                    fail_msg("quick stop at %d, tick %ld joint %d: q %.6f (was %.6f) v %.4f a %.3f (was %.3f)",
                             stop_tick, ticks, j + 1, q, prev_q[j], v, a, prev_a[j]);
                }
            }
            prev_q[j] = q;
            prev_v[j] = v;
            prev_a[j] = a;
            seen++;
        }
        assert_int_equal(seen, 4); /* every tick, the last one (FAULTED) included */
    }
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(last_status().fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_QUICK_STOP_CHOICE);
    for (int j = 0; j < 4; j++) {
        assert_true(prev_v[j] == 0.0 && prev_a[j] == 0.0);
    }
    /* At most the brake from 10 deg/s: 0.504 s (test_brake.c, case A), + the tick at rest. */
    assert_true(after >= 1 && after <= 506);
    /* FAULTED on the tick the slowest brake ends (within float rounding of a tick) */
    const long expect_ticks = (long)fmax(1.0, ceil(brake_s / dt - 1e-6));
    assert_true(after >= expect_ticks - 1 && after <= expect_ticks + 1);
    assert_int_equal(app.reached_seq, reached_at_stop); /* nothing more reached */
    /* Nothing after the FAULTED tick. */
    const unsigned m2 = fk.tx_n;
    for (int k = 0; k < 10; k++) {
        pb_app_step(&app);
    }
    for (unsigned i = m2; i < fk.tx_n; i++) {
        assert_true(fk.tx[i].id < ID(SETPOINT_J1) || fk.tx[i].id > ID(SETPOINT_J4));
    }
    /* FAULT_RESET, then a new stream from where it rests. */
    fault_reset_and_return(NULL);
    assert_int_equal(rejects_since(0, &(struct parablend_can_reject_t){0}), 1); /* the waypoint after QUICK_STOP */
    return after;
}

static void test_quick_stop_while_moving(void **state)
{
    (void)state;
    const long accel = quick_stop_run(300);
    const long cruise = quick_stop_run(1200);
    printf("app: quick stop while accelerating: %ld ticks to rest, while cruising: %ld ticks\n", accel, cruise);
    assert_true(accel < cruise);
}

/* ---- TIMING (app.h C11) ----------------------------------------------- */

/* The TIMING frames sent from TX log index `from` on: how many, the last one
 * in *last and its log index in *at. Each must come right before a STATUS. */
static unsigned timings_since(unsigned from, struct parablend_can_timing_t *last, unsigned *at)
{
    unsigned n = 0;
    for (unsigned i = from; i < fk.tx_n; i++) {
        if (fk.tx[i].id == ID(TIMING)) {
            assert_int_equal(fk.tx[i].len, 8);
            assert_int_equal(parablend_can_timing_unpack(last, fk.tx[i].d, 8), 0);
            assert_true(i + 1u < fk.tx_n);
            assert_int_equal(fk.tx[i + 1u].id, ID(STATUS)); /* queued just before its STATUS */
            *at = i;
            n++;
        }
    }
    return n;
}

static struct parablend_can_status_t status_at(unsigned i)
{
    struct parablend_can_status_t s;
    assert_int_equal(fk.tx[i].id, ID(STATUS));
    assert_int_equal(parablend_can_status_unpack(&s, fk.tx[i].d, 8), 0);
    return s;
}

/* What the device should report: the same accumulation, in double. */
typedef struct {
    double missed, worst, sum, n;
} tm_ref_t;

static void tm_feed(tm_ref_t *r, uint32_t missed, uint32_t lat_us)
{
    r->missed += missed;
    r->worst = lat_us > r->worst ? lat_us : r->worst;
    r->sum += lat_us;
    r->n += 1.0;
    pb_app_timing(&app, missed, lat_us);
}

static void tm_expect(const tm_ref_t *r, const struct parablend_can_timing_t *t)
{
    const double mean = r->n > 0.0 ? floor(r->sum / r->n + 0.5) : 0.0;
    assert_int_equal(t->missed_ticks, (uint32_t)r->missed);
    assert_int_equal(t->worst_latency_us, (uint16_t)(r->worst > 65535.0 ? 65535.0 : r->worst));
    assert_int_equal(t->mean_latency_us, (uint16_t)(mean > 65535.0 ? 65535.0 : mean));
}

/* START in timer mode: RUNNING, with the TIMING counters at 0 (they restart
 * at every START). */
static void start_timer_mode(void)
{
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_TIMER_CHOICE);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    assert_int_equal(app.tm_missed_ticks, 0u);
    assert_int_equal(app.tm_worst_lat_us, 0u);
    assert_int_equal(app.tm_wakeups, 0u);
}

/* Timer mode: TIMING with every periodic STATUS (100 ticks at 1 kHz), the
 * port's numbers accumulated since START, a final one on FINISHED; then a
 * new stream starts from zero. */
static void test_timing_timer(void **state)
{
    (void)state;
    to_ready();
    waypoint_deg(1, 5, 0, 0, 0);
    pb_app_timing(&app, 1000u, 1000u); /* READY: not counted */
    pb_app_step(&app);
    poll();
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    start_timer_mode();

    tm_ref_t ref = {0, 0, 0, 0};
    struct parablend_can_timing_t t;
    unsigned at = 0, mark = fk.tx_n, periodic = 0;
    long ticks = 0;
    while (app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE && ticks < 100000) {
        const uint32_t missed = ticks % 7 == 3 ? 2u : 0u;
        const uint32_t lat = ticks == 150 ? 300u : (uint32_t)(ticks % 50);
        tm_feed(&ref, missed, lat);
        const unsigned before = fk.tx_n;
        pb_app_step(&app);
        ticks++;
        if (app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE) {
            const unsigned n = timings_since(before, &t, &at);
            assert_int_equal(n, ticks % 100 == 0 ? 1u : 0u);
            if (n == 1u) {
                tm_expect(&ref, &t);
                periodic++;
            }
        }
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    assert_true(ticks > 500);
    assert_int_equal(periodic, (unsigned)(ticks - 1) / 100u);
    /* The final TIMING comes with the STATUS that says FINISHED. */
    assert_int_equal(timings_since(mark, &t, &at), periodic + 1u);
    assert_int_equal(status_at(at + 1u).state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    tm_expect(&ref, &t);
    assert_int_equal(t.worst_latency_us, 300);
    printf("app: timer stream of %ld ticks, TIMING missed %u, worst %u us, mean %u us\n", ticks,
           (unsigned)t.missed_ticks, (unsigned)t.worst_latency_us, (unsigned)t.mean_latency_us);

    /* FINISHED: nothing counts, no TIMING with the periodic STATUS. */
    const uint32_t missed_then = app.tm_missed_ticks;
    mark = fk.tx_n;
    for (int k = 0; k < 250; k++) {
        pb_app_timing(&app, 5u, 5000u);
        pb_app_step(&app);
    }
    assert_int_equal(timings_since(mark, &t, &at), 0u);
    assert_int_equal(app.tm_missed_ticks, missed_then);
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);

    /* A new stream: the counters restart at START. */
    waypoint_deg(0, 5, 0, 0, 0);
    waypoint_deg(1, 0, 0, 0, 0);
    start_timer_mode();
    tm_ref_t ref2 = {0, 0, 0, 0};
    mark = fk.tx_n;
    for (int k = 0; k < 100; k++) {
        tm_feed(&ref2, 0u, 7u);
        pb_app_step(&app);
    }
    assert_int_equal(timings_since(mark, &t, &at), 1u);
    tm_expect(&ref2, &t);
    assert_int_equal(t.missed_ticks, 0u);
    assert_int_equal(t.worst_latency_us, 7);
    assert_int_equal(t.mean_latency_us, 7);
}

/* Saturation: MissedTicks at 2^32 - 1, the latencies at 65535 us; a
 * QUICK_STOP from RUNNING (C13: STOPPING, then FAULTED on the tick at rest,
 * here the first, as nothing moved yet) sends the final TIMING with FAULTED. */
static void test_timing_saturates_and_fault(void **state)
{
    (void)state;
    pb_app_timing(NULL, 1u, 1u); /* NULL-safe */
    to_ready();
    waypoint_deg(1, 5, 0, 0, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_TIMER_CHOICE);
    poll();
    pb_app_timing(&app, UINT32_MAX - 1u, 100000u);
    pb_app_timing(&app, 2u, 99999u);
    pb_app_timing(&app, UINT32_MAX, UINT32_MAX);
    assert_int_equal(app.tm_missed_ticks, UINT32_MAX);
    assert_int_equal(app.tm_worst_lat_us, UINT32_MAX);
    assert_int_equal(app.tm_wakeups, 3u);
    const unsigned mark = fk.tx_n;
    control(PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE, 0, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE);
    struct parablend_can_timing_t t;
    unsigned at = 0;
    assert_int_equal(timings_since(mark, &t, &at), 0u);
    pb_app_step(&app); /* at rest on this tick: FAULTED */
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(timings_since(mark, &t, &at), 1u);
    assert_int_equal(status_at(at + 1u).state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(t.missed_ticks, UINT32_MAX);
    assert_int_equal(t.worst_latency_us, 65535);
    assert_int_equal(t.mean_latency_us, 65535);

    /* A fault that does not come from RUNNING/STOPPING sends no TIMING. */
    control(PARABLEND_CAN_CONTROL_COMMAND_FAULT_RESET_CHOICE, PB_PROTO_VERSION, 0);
    waypoint_deg(0, 0, 0, 0, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);
    const unsigned m2 = fk.tx_n;
    control(PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE, 0, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(timings_since(m2, &t, &at), 0u);
}

/* Lockstep: the timer is not the motion clock, so nothing counts; TIMING
 * still goes with each periodic STATUS (every 100 SYNCs), all zeros. */
static void test_timing_lockstep(void **state)
{
    (void)state;
    to_running_lockstep(); /* 10 SYNCs so far */
    const unsigned mark = fk.tx_n;
    for (int k = 0; k < 200; k++) {
        pb_app_timing(&app, 3u, 500u);
        pb_app_step(&app);
        sync_frame();
        poll();
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    struct parablend_can_timing_t t;
    unsigned at = 0;
    assert_int_equal(timings_since(mark, &t, &at), 2u); /* at SYNC 100 and 200 */
    assert_int_equal(t.missed_ticks, 0u);
    assert_int_equal(t.worst_latency_us, 0);
    assert_int_equal(t.mean_latency_us, 0);
    assert_int_equal(status_at(at + 1u).lockstep, 1);
}

/* ---- issue 14: a bus the host does not own ------------------------------ */

/* C14: after this host's COMMIT, another host's START, END_STREAM and SYNC
 * are refused with SESSION (Info = the bound session) and change nothing;
 * its stop is still obeyed (C4), at any length, and so is its FAULT_RESET. */
static void test_session(void **state)
{
    (void)state;
    const uint16_t ours = host_session;
    to_ready();
    waypoint_deg(1, 5, 0, 0, 0);
    waypoint_deg(2, 10, 0, 0, 0);
    poll();
    host_session = 0xBEEFu; /* another host */
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
    struct parablend_can_reject_t rj = expect_reject(PARABLEND_CAN_REJECT_REASON_SESSION_CHOICE);
    assert_int_equal(rj.selector, PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE);
    assert_int_equal(rj.info, ours);
    host_session = ours;
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    sync_frame();
    poll();
    assert_int_equal(app.sp_tick, 1u);
    host_session = 0xBEEFu;
    sync_frame(); /* another host's clock: no tick */
    rj = expect_reject(PARABLEND_CAN_REJECT_REASON_SESSION_CHOICE);
    assert_int_equal(rj.info, ours);
    assert_int_equal(app.sp_tick, 1u);
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_SESSION_CHOICE);
    assert_int_equal(app.eos, 0);
    /* A stop from anyone, at any length (version 1's 3 bytes too). */
    const uint8_t stop[3] = {PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE, 1, 0};
    const unsigned mark = fk.tx_n;
    host_send(ID(CONTROL), stop, 3);
    poll();
    assert_int_equal(rejects_since(mark, &rj), 0);
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE);
    host_session = ours;
    for (int k = 0; k < 1000 && app.state == PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE; k++) {
        sync_frame();
        poll();
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    host_session = 0xBEEFu;
    control(PARABLEND_CAN_CONTROL_COMMAND_FAULT_RESET_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
    /* A new COMMIT binds the next stream to its host. */
    configure();
    poll();
    assert_int_equal(app.session, 0xBEEFu);
    host_session = ours;
}

/* C16: END_STREAM again (a resend) is no error; a STATUS says EndOfStream. */
/* Issue 15: FAULT_RESET ends the faulted stream in STATUS too: Lockstep and
 * EndOfStream 0, LastSeq 65535 (none, as at boot), and PROGRESS.ReachedSeq
 * 65535; the next stream then opens with Seq 0 as after boot. */
static void test_fault_reset_clears_the_stream(void **state)
{
    (void)state;
    to_running_lockstep();
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_QUICK_STOP_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    for (int k = 0; k < 5000 && app.state != PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE; k++) {
        sync_frame();
        poll();
    }
    struct parablend_can_status_t s = last_status();
    assert_int_equal(s.state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(s.lockstep, 1);
    assert_int_equal(s.end_of_stream, 1);
    assert_int_equal(s.last_seq, 2);
    control(PARABLEND_CAN_CONTROL_COMMAND_FAULT_RESET_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    s = last_status();
    assert_int_equal(s.state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
    assert_int_equal(s.fault_code, PARABLEND_CAN_STATUS_FAULT_CODE_NONE_CHOICE);
    assert_int_equal(s.lockstep, 0);
    assert_int_equal(s.end_of_stream, 0);
    assert_int_equal(s.starved, 0);
    assert_int_equal(s.free_slots, 0);
    assert_int_equal(s.last_seq, 0xFFFF);
    struct parablend_can_progress_t pr;
    int seen = 0;
    for (unsigned i = fk.tx_n; i-- > 0u && !seen;) {
        if (fk.tx[i].id == ID(PROGRESS)) {
            assert_int_equal(parablend_can_progress_unpack(&pr, fk.tx[i].d, 8), 0);
            seen = 1;
        }
    }
    assert_true(seen);
    assert_int_equal(pr.reached_seq, 0xFFFF);
    /* A new stream from where the arm rests. */
    const double q0 = (double)app.held_q[0];
    waypoint_deg(0, q0, 0, 0, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);
    assert_int_equal(last_status().last_seq, 0);
}

/* Frames of an id the device sent from TX log index `from` on. */
static unsigned sent_since(unsigned from, uint32_t id)
{
    unsigned n = 0;
    for (unsigned i = from; i < fk.tx_n; i++) {
        n += fk.tx[i].id == id;
    }
    return n;
}

/* Issue 15, the statements of docs/protocol.md section 7 and 3 (STATUS,
 * PROGRESS): FreeSlots 0 in CONFIGURED, Seq 0 without credit and slot,
 * FreeSlots 0 after END_STREAM; COMMIT answered by a STATUS even where the
 * state stays; SYNCs drained in one poll give one PROGRESS, of the last tick,
 * after every tick's setpoints. */
static void test_credits_acks_and_sync_bursts(void **state)
{
    (void)state;
    configure();
    poll();
    assert_int_equal(last_status().state, PARABLEND_CAN_STATUS_STATE_CONFIGURED_CHOICE);
    assert_int_equal(last_status().free_slots, 0);
    unsigned mark = fk.tx_n;
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION); /* CONFIGURED again */
    poll();
    assert_int_equal(sent_since(mark, ID(STATUS)), 1);
    assert_int_equal(sent_since(mark, ID(REJECT)), 0);
    waypoint_deg(0, 0, 0, 0, 0);
    poll();
    assert_int_equal(last_status().free_slots, PB_RING_CAP); /* Seq 0 took no slot */
    waypoint_deg(1, 5, 0, 0, 0);
    waypoint_deg(2, 10, 0, 0, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
    poll();
    mark = fk.tx_n;
    for (int k = 0; k < 10; k++) {
        sync_frame();
    }
    poll();
    assert_int_equal(sent_since(mark, ID(SETPOINT_J1)), 10);
    assert_int_equal(sent_since(mark, ID(SETPOINT_J4)), 10);
    assert_int_equal(sent_since(mark, ID(PROGRESS)), 1);
    struct parablend_can_progress_t pr;
    assert_int_equal(fk.tx[fk.tx_n - 1].id, ID(PROGRESS)); /* last of the answer */
    assert_int_equal(parablend_can_progress_unpack(&pr, fk.tx[fk.tx_n - 1].d, 8), 0);
    assert_int_equal(pr.tick, 10);
    mark = fk.tx_n;
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(sent_since(mark, ID(STATUS)), 1);
    assert_int_equal(last_status().end_of_stream, 1);
    assert_int_equal(last_status().free_slots, 0);
}

static void test_end_stream_resent(void **state)
{
    (void)state;
    to_ready();
    waypoint_deg(1, 5, 0, 0, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    assert_int_equal(last_status().end_of_stream, 1);
    const unsigned mark = fk.tx_n;
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    struct parablend_can_reject_t rj;
    assert_int_equal(rejects_since(mark, &rj), 0);
    assert_true(fk.tx_n > mark); /* a STATUS answers it */
    assert_int_equal(last_status().end_of_stream, 1);
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);
}

/* pb_proto_wp_feed: a WAYPOINT frame with Part 3 or the wrong length (another
 * node's) is refused but leaves the waypoint being assembled alone. */
static void test_foreign_part_keeps_the_partial(void **state)
{
    (void)state;
    to_ready();
    struct parablend_can_waypoint_t m;
    uint8_t d[3][8];
    const uint8_t bad[8] = {3, 0, 0, 0, 0, 0, 0, 0};
    for (uint8_t part = 0; part < 3; part++) {
        memset(&m, 0, sizeof m);
        m.part = part;
        m.seq = 1;
        m.q1 = 50000;
        assert_int_equal(parablend_can_waypoint_pack(d[part], &m, 8), 8);
    }
    host_send(ID(WAYPOINT), d[0], 8);
    host_send(ID(WAYPOINT), bad, 8);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_UNKNOWN_VALUE_CHOICE);
    host_send(ID(WAYPOINT), bad, 5);
    (void)expect_reject(PARABLEND_CAN_REJECT_REASON_BAD_LENGTH_CHOICE);
    host_send(ID(WAYPOINT), d[1], 8);
    host_send(ID(WAYPOINT), d[2], 8);
    const unsigned mark = fk.tx_n;
    poll();
    struct parablend_can_reject_t rj;
    assert_int_equal(rejects_since(mark, &rj), 0);
    assert_int_equal(app.last_seq, 1);
}

/* What the host sees of the device: the last STATUS, the waypoints reached
 * (ReachedSeq counted across the wrap), the last PROGRESS tick and the
 * REJECTs; the TX log is emptied after each look, so a long stream fits. */
typedef struct {
    struct parablend_can_status_t st;
    uint16_t reached_seq;
    long reached;
    unsigned rejects;
    uint32_t tick;
} host_view_t;

static void look(host_view_t *h)
{
    for (unsigned i = 0; i < fk.tx_n; i++) {
        const pb_fake_frame_t *f = &fk.tx[i];
        if (f->id == ID(STATUS)) {
            assert_int_equal(parablend_can_status_unpack(&h->st, f->d, 8), 0);
        } else if (f->id == ID(PROGRESS)) {
            struct parablend_can_progress_t p;
            assert_int_equal(parablend_can_progress_unpack(&p, f->d, 8), 0);
            h->reached += (uint16_t)(p.reached_seq - h->reached_seq);
            h->reached_seq = p.reached_seq;
            h->tick = p.tick;
        } else if (f->id == ID(REJECT)) {
            h->rejects++;
        }
    }
    fk.tx_n = 0;
}

/* C15, issue 14 item 5: 100,000 waypoints in one lockstep stream, so Seq
 * wraps (waypoint 65,536 is Seq 0): none refused, every one reached once.
 * Short segments of a few ticks (50 Hz, vmax 60, r 0, 1-tick ramps: 0 is
 * refused since issue 15), a
 * zig-zag of joint 1 that turns every 1,000 waypoints; the host sends on
 * credits only and SYNCs when the ring is full. */
/* The REPORT frames sent from TX log index `from` on, by Item (the last of
 * each); returns how many there were. */
static unsigned reports_since(unsigned from, struct parablend_can_report_t by_item[256])
{
    unsigned n = 0;
    for (unsigned i = from; i < fk.tx_n; i++) {
        if (fk.tx[i].id == ID(REPORT)) {
            struct parablend_can_report_t m;
            assert_int_equal(fk.tx[i].len, 8);
            assert_int_equal(parablend_can_report_unpack(&m, fk.tx[i].d, 8), 0);
            by_item[m.item] = m;
            n++;
        }
    }
    return n;
}

/* CONTROL REPORT, then the clock ticks its 27 frames need (one per flush). */
static void report_request(void)
{
    control(PARABLEND_CAN_CONTROL_COMMAND_REPORT_CHOICE, PB_PROTO_VERSION, 0);
    poll();
    for (int k = 0; k < 30; k++) {
        pb_app_tick(&app);
    }
}

#define HELD12 PARABLEND_CAN_REPORT_ITEM_HELD_Q1_Q2_CHOICE
#define HELD34 PARABLEND_CAN_REPORT_ITEM_HELD_Q3_Q4_CHOICE

/* Issue 15: the held position and the configuration can be read (app.h
 * C18), by any host in any state, and the held position sent back as Seq 0
 * opens the next stream; a TX queue that is full delays the REPORT frames,
 * it does not lose them. */
static void test_report_held_and_config(void **state)
{
    (void)state;
    static struct parablend_can_report_t r[256];
    const uint16_t mine = host_session;
    host_session = 0x0BADu; /* a session the device is not bound to */
    unsigned mark = fk.tx_n;
    report_request();
    host_session = mine;
    assert_int_equal(reports_since(mark, r), 27);
    assert_int_equal(rejects_since(mark, &(struct parablend_can_reject_t){0}), 0);
    assert_int_equal(sent_since(mark, ID(STATUS)), 1);
    assert_int_equal(sent_since(mark, ID(PROGRESS)), 1);
    assert_int_equal(sent_since(mark, ID(TIMING)), 1);
    assert_int_equal(r[HELD12].valid, 0); /* nothing sent since boot: any start point */
    assert_int_equal(r[PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE].valid, 0);
    assert_true(r[PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE].ratio == 0.8f); /* the defaults */
    assert_int_equal(r[PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE].rate_hz, 1000);
    assert_int_equal(r[PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE].min_ramp_ticks, 4);
    assert_int_equal(r[PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE].telemetry_every, 1);
    assert_true(r[PARABLEND_CAN_CONFIG_ITEM_QMIN1_CHOICE].qmin1 == -209.7152f);

    to_running_lockstep();
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    for (int k = 0; k < 20000 && app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE; k++) {
        sync_frame();
        poll();
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    fk.busy_mask = 0x80u; /* every frame refused: nothing goes, all stays due */
    mark = fk.tx_n;
    report_request();
    assert_int_equal(reports_since(mark, r), 0);
    fk.busy_mask = 0u;
    for (int k = 0; k < 26; k++) {
        pb_app_tick(&app);
    }
    assert_int_equal(reports_since(mark, r), 26);
    pb_app_tick(&app);
    assert_int_equal(reports_since(mark, r), 27);
    pb_app_tick(&app);
    assert_int_equal(reports_since(mark, r), 27); /* and no more */
    assert_int_equal(r[HELD12].valid, 1);
    assert_int_equal(r[HELD12].held_q1, 100000); /* at rest on (10, 0, 0, 0) */
    assert_int_equal(r[HELD12].held_q2, 0);
    assert_int_equal(r[HELD34].held_q3, 0);
    assert_int_equal(r[HELD34].held_q4, 0);
    assert_int_equal(r[PARABLEND_CAN_CONFIG_ITEM_VMAX2_CHOICE].valid, 1);
    assert_true(r[PARABLEND_CAN_CONFIG_ITEM_VMAX2_CHOICE].vmax2 == VMAX);
    assert_true(r[PARABLEND_CAN_CONFIG_ITEM_AMAX4_CHOICE].amax4 == AMAX);
    assert_true(r[PARABLEND_CAN_CONFIG_ITEM_QMAX3_CHOICE].qmax3 == 180.0f);
    /* What a restarted host does: the held position back as Seq 0. */
    const int32_t held[4] = {r[HELD12].held_q1, r[HELD12].held_q2, r[HELD34].held_q3, r[HELD34].held_q4};
    const int32_t away[4] = {held[0] + 2, held[1], held[2], held[3]};
    mark = fk.tx_n;
    waypoint_raw(0, away, 0);
    poll();
    struct parablend_can_reject_t rj;
    assert_int_equal(rejects_since(mark, &rj), 1);
    assert_int_equal(rj.reason, PARABLEND_CAN_REJECT_REASON_START_MISMATCH_CHOICE);
    waypoint_raw(0, held, 0);
    poll();
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);
}

/* Issue 15, C19: TelemetryEvery 7 sends the SETPOINTs of every 7th tick
 * and of the last, byte for byte those of the planner driven directly at
 * those ticks; every tick is still computed (one PROGRESS per SYNC, Tick
 * counting them all). */
static void test_telemetry_every(void **state)
{
    (void)state;
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_TELEMETRY_EVERY_CHOICE, 0, 7);
    to_ready();
    assert_int_equal(app.active.telemetry_every, 7);
    waypoint_deg(1, 5, -3, 0, 1);
    waypoint_deg(2, 10, 0, 2, 1);
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
            PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
    poll();
    const unsigned mark = fk.tx_n;
    unsigned ticks = 0;
    while (app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE && ticks < 20000u) {
        sync_frame();
        poll();
        ticks++;
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    assert_int_equal(app.sp_tick, ticks);
    assert_int_equal(sent_since(mark, ID(PROGRESS)), ticks);
    assert_true(ticks % 7u != 0u); /* so the last tick is one sent only because it ends the motion */

    pb_planner_t ref;
    double wp[2][4] = {{5, -3, 0, 1}, {10, 0, 2, 1}};
    ref_stream(&ref, wp, 2);
    unsigned i = mark, sent_ticks = 0;
    for (uint32_t t = 1; t <= ticks; t++) {
        pb_setpoint_t sp;
        uint8_t want[4][8];
        assert_true(pb_step(&ref, &sp) >= 0);
        if (t % 7u != 0u && t != ticks) {
            continue;
        }
        (void)pb_proto_pack_setpoint(&sp, want);
        for (int j = 0; j < 4; j++) {
            while (i < fk.tx_n && fk.tx[i].id != ID(SETPOINT_J1) + (uint32_t)j) {
                assert_true(fk.tx[i].id < ID(SETPOINT_J1) || fk.tx[i].id > ID(SETPOINT_J4));
                i++;
            }
            assert_true(i < fk.tx_n);
            assert_memory_equal(fk.tx[i].d, want[j], 8);
            i++;
        }
        sent_ticks++;
    }
    assert_int_equal(sent_since(mark, ID(SETPOINT_J1)), sent_ticks);
    assert_int_equal(sent_ticks, ticks / 7u + 1u);
    assert_int_equal(last_status().late_ticks, 0);
}

static void test_seq_wraps_in_a_100000_waypoint_stream(void **state)
{
    (void)state;
    enum { N = 100000 };
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATIO_CHOICE, 0.0f, 0);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE, 0, 50);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_MIN_RAMP_TICKS_CHOICE, 0, 1);
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_HB_TIMEOUT_MS_CHOICE, 0, 0);
    for (uint8_t j = 0; j < 4; j++) {
        cfg_item((uint8_t)(16 + j), 60.0f, 0);
        cfg_item((uint8_t)(32 + j), 600.0f, 0);
        cfg_item((uint8_t)(48 + j), 0.0f, 0);
        cfg_item((uint8_t)(64 + j), -180.0f, 0);
        cfg_item((uint8_t)(80 + j), 180.0f, 0);
    }
    cfg_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0, PB_PROTO_VERSION);
    host_view_t h;
    memset(&h, 0, sizeof h);
    const int32_t q0[4] = {0, 0, 0, 0};
    waypoint_raw(0, q0, 0);
    poll();
    look(&h);
    assert_int_equal(h.st.state, PARABLEND_CAN_STATUS_STATE_READY_CHOICE);
    h.reached_seq = 0; /* Seq 0 is reached when the stream opens (C7) */
    long sent = 0, syncs = 0;
    int started = 0, eos = 0;
    int32_t q[4] = {0, 0, 0, 0};
    while (h.st.state != PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE && syncs < 4L * N) {
        const int credits = (int)h.st.free_slots - (int)(uint16_t)((uint16_t)sent - h.st.last_seq);
        if (sent < N && credits > 0) {
            sent++;
            q[0] += ((sent - 1) / 1000) % 2 == 0 ? 500 : -500; /* 0.05 deg, turning every 1,000 */
            q[1] = (int32_t)(sent % 7);
            waypoint_raw((uint16_t)sent, q, 0);
        } else if (sent == N && !eos) {
            control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
            eos = 1;
        } else if (!started) {
            control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION,
                    PARABLEND_CAN_CONTROL_START_MODE_LOCKSTEP_CHOICE);
            started = 1;
        } else {
            sync_frame();
            syncs++;
        }
        poll();
        look(&h);
        if (h.rejects != 0u) {
            fail_msg("REJECT after %ld waypoints sent (Seq %u)", sent, (unsigned)(uint16_t)sent);
        }
    }
    assert_int_equal(h.st.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    assert_int_equal(h.st.last_seq, (uint16_t)N);
    assert_int_equal(h.reached, N);
    assert_int_equal(h.tick, (uint32_t)syncs);
    assert_true(app.held_q[0] == (pb_real_t)parablend_can_waypoint_q1_decode(q[0]));
    printf("app: %d waypoints in one lockstep stream (Seq wrapped %d times), %ld ticks\n", (int)N,
           (int)N / 65536, syncs);
}

/* Issue 13, app.h C17: the tick context (pb_app_on_timer) reads no frame
 * and plans nothing, and the planning context (pb_app_poll) plans only
 * with the tick let in: a lock hook records the planner's plan count when
 * the tick is held off, the unlock hook checks that it did not change. */
static void heartbeat_frame(void)
{
    struct parablend_can_heartbeat_t m = {0u, PB_PROTO_VERSION};
    uint8_t d[8];
    assert_int_equal(parablend_can_heartbeat_pack(d, &m, 8), PARABLEND_CAN_HEARTBEAT_LENGTH);
    host_send(ID(HEARTBEAT), d, PARABLEND_CAN_HEARTBEAT_LENGTH);
}

static int g_locked, g_lock_plans_bad;
static uint32_t g_lock_plans;

static void test_lock(void *ctx)
{
    (void)ctx;
    assert_false(g_locked); /* never nested */
    g_locked = 1;
    g_lock_plans = app.pl.plans_total;
}

static void test_unlock(void *ctx)
{
    (void)ctx;
    if (g_locked && app.pl.plans_total != g_lock_plans) {
        g_lock_plans_bad++;
    }
    g_locked = 0;
}

static void test_two_contexts(void **state)
{
    (void)state;
    app.port.tick_lock = test_lock;
    app.port.tick_unlock = test_unlock;
    to_ready();
    for (uint16_t k = 1; k <= 20; k++) {
        waypoint_deg(k, 2.0 * k, -1.0 * k, 0.5 * k, 0.0); /* one direction: passed at speed */
    }
    control(PARABLEND_CAN_CONTROL_COMMAND_END_STREAM_CHOICE, PB_PROTO_VERSION, 0);
    control(PARABLEND_CAN_CONTROL_COMMAND_START_CHOICE, PB_PROTO_VERSION, 0);
    const uint32_t plans0 = app.pl.plans_total;
    assert_true(poll() > 60); /* 60 waypoint frames, END_STREAM, START: one burst */
    assert_true(app.pl.plans_total > plans0); /* the poll planned ... */
    assert_false(g_locked);
    assert_int_equal(g_lock_plans_bad, 0);    /* ... never with the tick held off */
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE);
    long ticks = 0;
    while (app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE && ticks < 200000) {
        if (ticks % 50 == 0) {
            heartbeat_frame();           /* a frame waits in RX ... */
        }
        fk.recvs = 0u;
        const uint32_t p0 = app.pl.plans_total;
        assert_int_equal(pb_app_on_timer(&app, 1u, 0u), PB_OK);
        assert_int_equal(fk.recvs, 0u);   /* ... the tick context reads none */
        assert_int_equal(app.pl.plans_total, p0); /* and plans nothing */
        ticks++;
        if (ticks % 7 == 0) {
            (void)poll();                /* the planning context, now and then */
            assert_int_equal(g_lock_plans_bad, 0);
        }
    }
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE);
    assert_int_equal(app.reached_seq, 20);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_paper_lockstep, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_length, setup, teardown),
        cmocka_unit_test_setup_teardown(test_unknown_id, setup, teardown),
        cmocka_unit_test_setup_teardown(test_version_mismatch, setup, teardown),
        cmocka_unit_test_setup_teardown(test_sequence, setup, teardown),
        cmocka_unit_test_setup_teardown(test_part_order, setup, teardown),
        cmocka_unit_test_setup_teardown(test_config_while_running, setup, teardown),
        cmocka_unit_test_setup_teardown(test_waypoint_before_config, setup, teardown),
        cmocka_unit_test_setup_teardown(test_no_free_slot, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_value, setup, teardown),
        cmocka_unit_test_setup_teardown(test_config_ranges_are_the_dbcs, setup, teardown),
        cmocka_unit_test_setup_teardown(test_position_limit, setup, teardown),
        cmocka_unit_test_setup_teardown(test_busy_and_bad_state_sync, setup, teardown),
        cmocka_unit_test_setup_teardown(test_timer_credits, setup, teardown),
        cmocka_unit_test_setup_teardown(test_link_down_timer, setup, teardown),
        cmocka_unit_test_setup_teardown(test_heartbeat_timeout, setup, teardown),
        cmocka_unit_test_setup_teardown(test_stop_drops_queued_waypoints, setup, teardown),
        cmocka_unit_test_setup_teardown(test_quick_stop_while_moving, setup, teardown),
        cmocka_unit_test_setup_teardown(test_timing_timer, setup, teardown),
        cmocka_unit_test_setup_teardown(test_timing_saturates_and_fault, setup, teardown),
        cmocka_unit_test_setup_teardown(test_timing_lockstep, setup, teardown),
        cmocka_unit_test_setup_teardown(test_session, setup, teardown),
        cmocka_unit_test_setup_teardown(test_config_defaults, setup, teardown),
        cmocka_unit_test_setup_teardown(test_fault_reset_clears_the_stream, setup, teardown),
        cmocka_unit_test_setup_teardown(test_credits_acks_and_sync_bursts, setup, teardown),
        cmocka_unit_test_setup_teardown(test_end_stream_resent, setup, teardown),
        cmocka_unit_test_setup_teardown(test_foreign_part_keeps_the_partial, setup, teardown),
        cmocka_unit_test_setup_teardown(test_seq_wraps_in_a_100000_waypoint_stream, setup, teardown),
        cmocka_unit_test_setup_teardown(test_report_held_and_config, setup, teardown),
        cmocka_unit_test_setup_teardown(test_telemetry_every, setup, teardown),
        cmocka_unit_test_setup_teardown(test_two_contexts, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

#else
int main(void)
{
    printf("test_app: PB_JOINTS != 4, the protocol carries 4 joints: nothing to test\n");
    return 0;
}
#endif
