/// libFuzzer harness: the CAN device application (firmware/app, the codec
/// and pb_proto.c glue) fed arbitrary CAN frames through the in-memory fake
/// port of tests/support/fake_port.h, the unit tests' (tests/unit/app). The input is a small program of host
/// actions: raw frames (any id, len 0..15, any data), well-formed CONFIG
/// items, a whole configuration, WAYPOINTs (3 parts), CONTROL, SYNC bursts,
/// HEARTBEAT, polls, pb_app_tick() runs (poll + tick, like a main loop), port
/// faults (TX busy, EIO, RX overflow), the clock, pb_app_timing(). Checked:
///  - no crash / UB (ASan, UBSan);
///  - every frame sent is a device -> host frame of the block, len 8;
///  - every SETPOINT decodes, is not saturated, and lies within the limits
///    of its stream: |v| <= vmax (1 + 1e-5), |a| <= amax (1 + 1e-5) (plus half an
///    LSB of the signal's quantisation), qmin <= q <= qmax (plus an LSB);
///    only a RUNNING/STOPPING device sends a SETPOINT with motion in it;
///  - state (and every STATUS.State) one of the 7;
///  - bounded work: pb_app_poll reads at most 4*PB_RING_CAP*3 frames, every
///    call sends a bounded number of frames and takes at most
///    fz_call_budget_s() (wall clock, generous: a hang detector per call).
#include "fuzz_common.h"

#include <math.h>

#include "fake_port.h"
#include "host_frames.h"
#include "parablend/app.h"

#define RX_CAP 256u
#define POLL_MAX (4u * (unsigned)PB_RING_CAP * 3u)
#define TOL_LIM 1e-5

static pb_fake_port_t fk; /* tests/support/fake_port.h, shared with the unit tests */
static pb_app_t app;
static uint32_t base;
static uint16_t next_seq;
static int32_t last_q[4];
/* Limits of the stream that produced the setpoints (set while moving). */
static pb_config_t lim_cfg;
static float lim_qmin[4], lim_qmax[4];

static void check_setpoint(unsigned joint, const uint8_t *d)
{
    pb_proto_sp_joint_t r;
    FZ_CHECK(pb_proto_unpack_sp_joint((int)joint + 1, d, 8u, &r) == 0, "SETPOINT_J%u does not unpack", joint + 1);
    /* Only a moving device commands motion. Once it is not (FINISHED,
     * FAULTED, and whatever a host makes of those next), a SETPOINT can only
     * be the retry of the tick that came to rest (TX was busy, C3; a
     * heartbeat fault is entered at rest, C9): at rest, within the limits
     * of the stream it ended. */
    const int moving = app.state == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE ||
                       app.state == PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE;
    FZ_CHECK(moving || (r.vel == 0 && r.acc == 0), "SETPOINT_J%u with motion sent in state %u (vel %d acc %d)",
             joint + 1, app.state, (int)r.vel, (int)r.acc);
    if (moving) { /* CONFIG is refused while moving: these are the stream's limits */
        lim_cfg = app.pl.cfg;
        memcpy(lim_qmin, app.active.qmin, sizeof lim_qmin);
        memcpy(lim_qmax, app.active.qmax, sizeof lim_qmax);
    }
    FZ_CHECK(r.sat == 0u, "SETPOINT_J%u saturated (pos %d vel %d acc %d)", joint + 1, (int)r.pos, (int)r.vel,
             (int)r.acc);
    const double lq = (double)parablend_can_setpoint_j1_pos_decode(1);
    const double lv = (double)parablend_can_setpoint_j1_vel_decode(1);
    const double la = (double)parablend_can_setpoint_j1_acc_decode(1);
    const double q = r.pos * lq, v = r.vel * lv, a = r.acc * la;
    const double vmax = (double)lim_cfg.vmax_deg_s[joint], amax = (double)lim_cfg.amax_deg_s2[joint];
    const double qmin = (double)lim_qmin[joint], qmax = (double)lim_qmax[joint];
    FZ_CHECK(fabs(v) <= vmax * (1.0 + TOL_LIM) + 0.5 * lv, "SETPOINT_J%u: |v| %.9g > vmax %.9g", joint + 1, v,
             vmax);
    FZ_CHECK(fabs(a) <= amax * (1.0 + TOL_LIM) + 0.5 * la, "SETPOINT_J%u: |a| %.9g > amax %.9g", joint + 1, a,
             amax);
    FZ_CHECK(q >= qmin - lq * 1.01 && q <= qmax + lq * 1.01, "SETPOINT_J%u: q %.9g outside [%.9g, %.9g]",
             joint + 1, q, qmin, qmax);
}

/* Every frame the device offers the port (the fake's on_send hook). */
static void check_sent(void *user, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)user;
    FZ_CHECK(id >= base && id - base < PB_PROTO_ID_SPAN, "frame 0x%x sent outside the block", (unsigned)id);
    const uint32_t off = id - base;
    FZ_CHECK((off >= 2u && off <= 8u) || off == 0xCu || off == 0xDu, "frame offset 0x%x is not device -> host",
             (unsigned)off);
    FZ_CHECK(len == 8u, "frame 0x%x sent with len %u", (unsigned)id, len);
    if (off >= 2u && off <= 5u) {
        check_setpoint(off - 2u, data);
    } else if (off == 7u) {
        struct parablend_can_status_t s;
        FZ_CHECK(parablend_can_status_unpack(&s, data, 8u) == 0, "STATUS does not unpack");
        FZ_CHECK(s.state <= PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE, "STATUS.State %u", s.state);
    } else if (off == 0xDu) {
        struct parablend_can_report_t r;
        FZ_CHECK(parablend_can_report_unpack(&r, data, 8u) == 0, "REPORT does not unpack");
        FZ_CHECK(parablend_can_report_item_is_in_range(r.item) && r.valid <= 1u, "REPORT Item %u, Valid %u", r.item,
                 r.valid);
    }
}

static void check_state(int rc)
{
    FZ_CHECK(app.state <= PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE, "state %u", app.state);
    FZ_CHECK(rc == PB_OK && pb_app_state(&app) == (int)app.state, "pb_app_tick returned %d, state %u", rc,
             app.state);
}

static void poll(void)
{
    const unsigned queued = fk.rx_n;
    fk.sends = fk.recvs = 0u;
    const double t0 = fz_now_s();
    const int n = pb_app_poll(&app);
    const double t = fz_now_s() - t0;
    FZ_CHECK(t <= fz_call_budget_s(), "pb_app_poll took %.3f s", t);
    FZ_CHECK(n >= 0 && (unsigned)n <= queued && (unsigned)n <= POLL_MAX, "pb_app_poll read %d of %u", n, queued);
    FZ_CHECK(fk.recvs <= POLL_MAX, "pb_app_poll called can_recv %u times", fk.recvs);
    /* Per frame at most a REJECT or the 4 SETPOINTs of a SYNC tick, plus a
     * retry of pending setpoints; then one flush (4 + TIMING + STATUS + 2 PROGRESS). */
    FZ_CHECK(fk.sends <= 8u + 8u * fk.recvs, "pb_app_poll sent %u frames for %u reads", fk.sends, fk.recvs);
    check_state(PB_OK);
}

static void tick(void)
{
    (void)pb_app_plan(&app); /* the planning context's step (app.h C17) */
    fk.sends = fk.recvs = 0u;
    const double t0 = fz_now_s();
    const int rc = pb_app_tick(&app);
    const double t = fz_now_s() - t0;
    FZ_CHECK(t <= fz_call_budget_s(), "pb_app_tick took %.3f s", t);
    FZ_CHECK(fk.recvs == 0u, "pb_app_tick read frames");
    FZ_CHECK(fk.sends <= 8u, "pb_app_tick sent %u frames", fk.sends);
    check_state(rc);
}

static void host_send(uint32_t id, const uint8_t *d, uint8_t len)
{
    if (pb_fake_host_send(&fk, id, d, len) != 0) {
        poll();
        /* still full: the device reads nothing any more; drop, like a full bus FIFO */
        (void)pb_fake_host_send(&fk, id, d, len);
    }
}

static uint32_t id_of(uint32_t dbc)
{
    return pb_proto_id(base, dbc);
}

static void raw_frame(fz_in_t *in)
{
    uint8_t d[8] = {0};
    const uint8_t b = fz_u8(in);
    const uint32_t id = (b & 0x80u) ? (uint32_t)fz_u16(in) & 0x7FFu : base + (b & 15u);
    const uint8_t lb = fz_u8(in);
    const uint8_t len = (lb & 0x10u) ? (uint8_t)(lb % 16u) : (uint8_t)(lb % 9u);
    for (unsigned k = 0; k < len && k < 8u; k++) {
        d[k] = fz_u8(in);
    }
    host_send(id, d, len);
}

/* A frame for a host -> device offset with its proper length, random data. */
static void shaped_frame(fz_in_t *in, uint8_t op)
{
    static const uint8_t offs[5] = {0x0u, 0x1u, 0x9u, 0xAu, 0xBu};
    static const uint8_t lens[5] = {5u, 2u, 2u, 8u, 8u};
    uint8_t d[8] = {0};
    const unsigned k = (unsigned)(op >> 4) % 5u;
    for (unsigned i = 0; i < lens[k]; i++) {
        d[i] = fz_u8(in);
    }
    host_send(base + offs[k], d, lens[k]);
}

/* The session token of the fuzzed host (COMMIT, CONTROL, SYNC; app.h C14);
 * CONTROL frames with bit 6 of their control byte carry another one. */
#define FZ_SESSION 0x3A5Cu

static void config_item(uint8_t item, float f, uint32_t u)
{
    uint8_t d[8];
    if (pb_host_config_item(d, item, f, u, FZ_SESSION) == 8) {
        host_send(id_of(PARABLEND_CAN_CONFIG_FRAME_ID), d, 8u);
    }
}

/* A plausible value for an item from one byte (or raw bits). */
static void item_value(fz_in_t *in, uint8_t item, int raw, float *f, uint32_t *u)
{
    static const uint32_t rates[8] = {50u, 100u, 250u, 500u, 1000u, 2000u, 5000u, 20000u};
    *f = 0.0f;
    *u = 0u;
    if (raw) {
        const uint32_t bits = fz_u32(in);
        memcpy(f, &bits, sizeof *f);
        *u = bits;
        return;
    }
    const uint8_t b = fz_u8(in);
    const double x = (double)b / 255.0;
    switch (item >> 4) {
    case 0:
        *f = (float)(0.99 * x);
        *u = item == PARABLEND_CAN_CONFIG_ITEM_RATE_HZ_CHOICE ? rates[b & 7u]
             : item == PARABLEND_CAN_CONFIG_ITEM_HB_TIMEOUT_MS_CHOICE ? (uint32_t)(b % 4u) * 50u
             : item == PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE ? PB_PROTO_VERSION
                                                                : (uint32_t)(b % 9u);
        break;
    case 1: *f = (float)(0.1 * pow(3930.0, x)); break;   /* vmax 0.1 .. 393 */
    case 2: *f = (float)(0.1 * pow(39300.0, x)); break;  /* amax 0.1 .. 3930 */
    case 3: *f = x < 0.4 ? 0.0f : (float)(pow(1e7, x)); break;
    case 4: *f = (float)(-200.0 * x); break;
    default: *f = (float)(200.0 * x); break;
    }
}

static const uint8_t items[25] = {1u, 2u, 3u, 4u, 16u, 17u, 18u, 19u, 32u, 33u, 34u, 35u, 48u,
                                  49u, 50u, 51u, 64u, 65u, 66u, 67u, 80u, 81u, 82u, 83u, 0u};

static void one_item(fz_in_t *in, uint8_t op)
{
    const uint8_t b = fz_u8(in);
    const uint8_t item = (op & 0x80u) ? b : items[b % 25u];
    float f;
    uint32_t u;
    item_value(in, item, (op >> 6) & 1u, &f, &u);
    config_item(item, f, u);
}

/* All 24 items from a few bytes, then COMMIT. */
static void whole_config(fz_in_t *in)
{
    for (unsigned i = 0; i < 24u; i++) {
        float f;
        uint32_t u;
        item_value(in, items[i], 0, &f, &u);
        config_item(items[i], f, u);
    }
    config_item(PARABLEND_CAN_CONFIG_ITEM_COMMIT_CHOICE, 0.0f, PB_PROTO_VERSION);
}

static void waypoint(fz_in_t *in, uint8_t op)
{
    uint8_t d[8];
    const uint8_t sb = fz_u8(in);
    uint16_t seq = (sb & 3u) == 0u ? 0u : (sb & 3u) == 3u ? fz_u16(in) : next_seq;
    static const int32_t scale[4] = {3, 300, 30000, 600000}; /* 1e-4 deg per unit of int8 */
    for (int j = 0; j < 4; j++) {
        const int32_t step = (int32_t)(int8_t)fz_u8(in) * scale[(op >> 4) & 3u];
        last_q[j] = seq == 0u && (sb & 4u) ? 0 : last_q[j] + step;
        if (last_q[j] > 2097151) {
            last_q[j] = 2097151;
        }
        if (last_q[j] < -2097152) {
            last_q[j] = -2097152;
        }
    }
    const uint16_t speed = (sb & 8u) ? fz_u16(in) : 0u;
    if (seq == 0u || seq == next_seq) {
        next_seq = (uint16_t)(seq + 1u);
    }
    for (uint8_t part = 0; part < 3u; part++) {
        if (pb_host_waypoint_part(d, part, seq, last_q, speed) == 8) {
            host_send(id_of(PARABLEND_CAN_WAYPOINT_FRAME_ID), d, 8u);
        }
    }
}

static void control(fz_in_t *in)
{
    const uint8_t b = fz_u8(in);
    const unsigned session = (b & 0x40u) ? FZ_SESSION ^ 0xFFFFu : FZ_SESSION;
    uint8_t d[8] = {(uint8_t)(b % 8u), (b & 0x80u) ? fz_u8(in) : (uint8_t)PB_PROTO_VERSION, (uint8_t)((b >> 3) % 3u),
                    (uint8_t)(session & 0xFFu), (uint8_t)(session >> 8)};
    host_send(id_of(PARABLEND_CAN_CONTROL_FRAME_ID), d, 5u);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const uint32_t bases[4] = {0x100u, 0x120u, 0x010u, 0x6F0u};
    fz_in_t in = {data, size, 0u};
    const uint8_t h = fz_u8(&in);
    base = bases[h & 3u];
    pb_fake_init(&fk, base, RX_CAP, NULL, 0u);
    fk.on_send = check_sent;
    next_seq = 0u;
    memset(last_q, 0, sizeof last_q);
    memset(&lim_cfg, 0, sizeof lim_cfg);
    memset(lim_qmin, 0, sizeof lim_qmin);
    memset(lim_qmax, 0, sizeof lim_qmax);
    pb_port_t port;
    pb_fake_port(&fk, &port, (h & 4u) != 0u);
    FZ_CHECK(pb_app_init(&app, &port, base) == PB_OK, "pb_app_init failed");
    long work = 0;
    while (fz_more(&in) && work < 6000) {
        const uint8_t op = fz_u8(&in);
        switch (op & 15u) {
        case 0: raw_frame(&in); break;
        case 1: one_item(&in, op); break;
        case 2: whole_config(&in); break;
        case 3: waypoint(&in, op); break;
        case 4: control(&in); break;
        case 5:
            for (unsigned k = 0; k <= (unsigned)(op >> 4); k++) {
                const uint8_t s[2] = {(uint8_t)(FZ_SESSION & 0xFFu), (uint8_t)(FZ_SESSION >> 8)};
                host_send(id_of(PARABLEND_CAN_SYNC_FRAME_ID), s, 2u);
            }
            break;
        case 6: {
            const uint8_t d[2] = {(op & 0x10u) ? fz_u8(&in) : (uint8_t)PB_PROTO_VERSION, 0u};
            host_send(id_of(PARABLEND_CAN_HEARTBEAT_FRAME_ID), d, 2u);
            break;
        }
        case 7: poll(); work++; break;
        case 8: {
            const unsigned n = (unsigned)fz_u8(&in) + 1u;
            for (unsigned k = 0; k < n * ((op & 0x10u) ? 16u : 1u); k++) {
                poll();
                tick();
                fk.now_us += 1000u;
            }
            work += (long)n;
            break;
        }
        case 9:
            fk.busy_mask = fz_u8(&in);
            fk.eio_after = (op & 0x10u) ? (unsigned)fz_u8(&in) : 0u;
            fk.overflow_next = (unsigned)(op >> 5);
            break;
        case 10: fk.now_us += (uint32_t)fz_u16(&in) * ((op & 0x10u) ? 1000u : 1u); break;
        case 11: pb_app_timing(&app, fz_u32(&in), fz_u32(&in)); break;
        default: shaped_frame(&in, op); break;
        }
    }
    poll();
    tick();
    if (getenv("FUZZ_VERBOSE") != NULL) {
        fprintf(stderr, "fuzz_app: state %u fault %u rejects %u tick %u reached %u last %u\n", app.state,
                app.fault, app.reject_count, (unsigned)app.sp_tick, app.reached_seq, app.last_seq);
    }
    return 0;
}
