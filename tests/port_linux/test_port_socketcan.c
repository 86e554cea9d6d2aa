/// The Linux SocketCAN port (firmware/ports/linux/port_socketcan.c) on a real
/// vcan interface: open errors, a send/receive round trip between two
/// sockets, the kernel filter (only standard data frames of base..base+0xF
/// get through), the receive-queue overflow report (SO_RXQ_OVFL ->
/// -PB_PORT_EOVERFLOW, counted by the app as RxOverflows), and the send
/// errors: a full TX queue is -PB_PORT_EBUSY, a link that is down
/// -PB_PORT_ELINK (transient: counted, the same socket works once the link is
/// up, the app keeps running), a bus-off error frame -PB_PORT_EIO (the app
/// faults with CAN_ERROR).
///
/// Needs a vcan interface (PB_VCAN_CHANNEL, else vcan0) and root (tc, ip):
///
///   bash tools/with-vcan.sh -- build/host/port-tests/test_port_socketcan
///
/// (make check-port). Without the interface every test FAILS, on purpose: a
/// CAN test that silently skips would pass on a machine that tested nothing.
///
/// The kernel loops a sent frame back to the other sockets from a softirq,
/// which may run later (ksoftirqd), even after the sender has closed and the
/// next test has opened its sockets; seen once under UML: a frame of the
/// previous test arrived in the next. So each receive waits (poll) up to
/// RX_WAIT_MS for a frame, and every test first calls settle(), which waits
/// until a marker frame has made it through the loopback, i.e. until the
/// frames of the tests before have all been delivered.
#define _DEFAULT_SOURCE 1 /* struct ifreq, system(), SO_RCVBUF on glibc */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <net/if.h>
#include <sys/socket.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>

#include "parablend/app.h"
#include "port_socketcan.h"

#define BASE 0x120u
#define RX_WAIT_MS 2000

static const char *channel(void)
{
    const char *c = getenv("PB_VCAN_CHANNEL");
    return (c != NULL && c[0] != '\0') ? c : "vcan0";
}

/* Opens a port socket on the test's interface; fails the test if it cannot. */
static void open_sc(pb_sc_t *sc, pb_port_t *port, uint32_t base)
{
    const int rc = pb_sc_open(sc, channel(), base);
    if (rc != 0) {
        fail_msg("pb_sc_open(%s, 0x%03X): %s; run this test on a vcan interface, e.g. "
                 "bash tools/with-vcan.sh -- build/host/port-tests/test_port_socketcan",
                 channel(), (unsigned)base, strerror(-rc));
    }
    pb_sc_port(sc, port);
}

/* The next frame: rc of can_recv, waiting up to wait_ms for one to arrive. */
static int recv_wait(pb_sc_t *sc, const pb_port_t *port, uint32_t *id, uint8_t d[8], uint8_t *len,
                     int wait_ms)
{
    for (;;) {
        const int rc = port->can_recv(sc, id, d, len);
        if (rc != 0) {
            return rc;
        }
        struct pollfd p = {sc->fd, POLLIN, 0};
        if (poll(&p, 1, wait_ms) <= 0) {
            return 0;
        }
    }
}

/* Sends a raw frame (any flags) on a plain CAN_RAW socket. */
static void raw_send(int fd, canid_t id, uint8_t len)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = id;
    f.can_dlc = len;
    assert_int_equal(write(fd, &f, sizeof f), (ssize_t)sizeof f);
}

static int raw_open(void)
{
    const int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    assert_true(fd >= 0);
    struct sockaddr_can a;
    memset(&a, 0, sizeof a);
    a.can_family = AF_CAN;
    a.can_ifindex = (int)if_nametoindex(channel());
    assert_true(a.can_ifindex > 0);
    assert_int_equal(bind(fd, (struct sockaddr *)&a, sizeof a), 0);
    return fd;
}

/* Waits until everything sent so far has been looped back (see above): a
 * marker from one socket must arrive at another, behind any frame still
 * queued for delivery. */
static void settle(void)
{
    const int rx = raw_open(), tx = raw_open();
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = 0x7FFu;
    f.can_dlc = 8;
    memcpy(f.data, "PBSETTLE", 8);
    assert_int_equal(write(tx, &f, sizeof f), (ssize_t)sizeof f);
    for (;;) {
        struct pollfd p = {rx, POLLIN, 0};
        if (poll(&p, 1, RX_WAIT_MS) <= 0) {
            fail_msg("settle: the marker frame never came back on %s", channel());
        }
        struct can_frame g;
        if (read(rx, &g, sizeof g) == (ssize_t)sizeof g && g.can_id == 0x7FFu &&
            memcmp(g.data, "PBSETTLE", 8) == 0) {
            break;
        }
    }
    close(rx);
    close(tx);
}

/* Runs a shell command; its exit status (-1 if it could not run). */
static int sh(const char *cmd)
{
    const int rc = system(cmd);
    return (rc == -1 || (rc & 0x7F) != 0) ? -1 : (rc >> 8) & 0xFF;
}

/* sh() of a printf-formatted command (a macro, so the format is checked). */
#define SHF(...)                                                                                   \
    (snprintf(g_cmd, sizeof g_cmd, __VA_ARGS__) < (int)sizeof g_cmd ? sh(g_cmd) : -1)
static char g_cmd[512];

/* ---- tests ---------------------------------------------------------------- */

/* A device socket and a host socket on one block of the test's interface,
 * once the bus has settled; and both closed again. */
static void open_pair(pb_sc_t *dev, pb_port_t *pd, pb_sc_t *host, pb_port_t *ph)
{
    settle();
    open_sc(dev, pd, BASE);
    open_sc(host, ph, BASE);
}

static void close_pair(pb_sc_t *dev, pb_sc_t *host)
{
    pb_sc_close(dev);
    pb_sc_close(host);
}

/* First, so that a missing interface is the first thing the log says. */
static void test_vcan_present(void **state)
{
    (void)state;
    pb_sc_t sc;
    pb_port_t port;
    open_sc(&sc, &port, BASE);
    assert_true(sc.fd >= 0);
    assert_true(port.ctx == &sc && port.can_send != NULL && port.can_flush != NULL && port.can_recv != NULL &&
                port.now_us != NULL);
    pb_sc_close(&sc);
}

static void test_open_errors(void **state)
{
    (void)state;
    pb_sc_t sc;
    assert_int_equal(pb_sc_open(&sc, "pbnosuch0", BASE), -ENODEV);
    assert_int_equal(sc.fd, -1);
    assert_int_equal(pb_sc_open(&sc, "a-name-longer-than-ifnamsiz", BASE), -ENODEV);
    assert_int_equal(pb_sc_open(&sc, "lo", BASE), -ENODEV); /* not a CAN link */
    assert_int_equal(sc.fd, -1);
    assert_int_equal(pb_sc_open(&sc, channel(), 0x105u), -EINVAL); /* not a multiple of 0x10 */
    assert_int_equal(pb_sc_open(&sc, channel(), 0x800u), -EINVAL);
    assert_int_equal(pb_sc_open(&sc, NULL, BASE), -EINVAL);
    assert_int_equal(pb_sc_open(NULL, channel(), BASE), -EINVAL);
    /* close: twice, and on NULL, is safe */
    pb_port_t port;
    open_sc(&sc, &port, BASE);
    pb_sc_close(&sc);
    assert_int_equal(sc.fd, -1);
    pb_sc_close(&sc);
    pb_sc_close(NULL);
}

/* Device and host sockets on one block: frames of every length both ways,
 * unused data bytes zeroed, no frame of its own comes back to a socket. */
static void test_roundtrip(void **state)
{
    (void)state;
    pb_sc_t dev, host;
    pb_port_t pd, ph;
    open_pair(&dev, &pd, &host, &ph);
    uint32_t id = 0;
    uint8_t d[8], len = 0;
    assert_int_equal(pd.can_recv(pd.ctx, &id, d, &len), 0); /* empty */

    const uint8_t wp[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    const uint8_t ctl[3] = {1, 1, 0};
    assert_int_equal(ph.can_send(ph.ctx, BASE + 0xAu, wp, 8), 0);
    assert_int_equal(ph.can_send(ph.ctx, BASE + 0x1u, NULL, 0), 0);
    assert_int_equal(ph.can_send(ph.ctx, BASE + 0x0u, ctl, 3), 0);
    /* Queued in the port's batch until the flush (port.h can_flush). */
    settle();
    assert_int_equal(pd.can_recv(pd.ctx, &id, d, &len), 0);
    assert_int_equal(host.tx_n, 3);
    assert_int_equal(ph.can_flush(ph.ctx), 0);
    assert_int_equal(host.tx_n, 0);

    memset(d, 0xAA, sizeof d);
    assert_int_equal(recv_wait(&dev, &pd, &id, d, &len, RX_WAIT_MS), 1);
    assert_int_equal(id, BASE + 0xAu);
    assert_int_equal(len, 8);
    assert_memory_equal(d, wp, 8);
    memset(d, 0xAA, sizeof d);
    assert_int_equal(recv_wait(&dev, &pd, &id, d, &len, RX_WAIT_MS), 1);
    assert_int_equal(id, BASE + 0x1u);
    assert_int_equal(len, 0);
    const uint8_t zero[8] = {0};
    assert_memory_equal(d, zero, 8);
    memset(d, 0xAA, sizeof d);
    assert_int_equal(recv_wait(&dev, &pd, &id, d, &len, RX_WAIT_MS), 1);
    assert_int_equal(id, BASE);
    assert_int_equal(len, 3);
    const uint8_t ctl_padded[8] = {1, 1, 0, 0, 0, 0, 0, 0};
    assert_memory_equal(d, ctl_padded, 8);

    /* and back: the device's STATUS reaches the host, not the device itself */
    const uint8_t st[8] = {1, 0x13, 16, 0xFF, 0xFF, 0, 0, 0};
    assert_int_equal(pd.can_send(pd.ctx, BASE + 0x7u, st, 8), 0);
    assert_int_equal(pd.can_flush(pd.ctx), 0);
    assert_int_equal(recv_wait(&host, &ph, &id, d, &len, RX_WAIT_MS), 1);
    assert_int_equal(id, BASE + 0x7u);
    assert_int_equal(len, 8);
    assert_memory_equal(d, st, 8);
    assert_int_equal(pd.can_recv(pd.ctx, &id, d, &len), 0);
    assert_int_equal(ph.can_recv(ph.ctx, &id, d, &len), 0);
    assert_int_equal(dev.drops, 0u);

    /* now_us: CLOCK_MONOTONIC in us */
    const uint32_t t0 = pd.now_us(pd.ctx);
    usleep(2000);
    const uint32_t dt = pd.now_us(pd.ctx) - t0;
    assert_true(dt >= 2000u && dt < 10000000u);
    close_pair(&dev, &host);
}

/* The kernel filter: other blocks, extended and remote frames never reach
 * the port; the 16 standard data frames of the block all do, in order. */
static void test_filter(void **state)
{
    (void)state;
    settle();
    pb_sc_t dev;
    pb_port_t pd;
    open_sc(&dev, &pd, BASE);
    const int fd = raw_open();
    raw_send(fd, BASE - 1u, 8);                     /* just below */
    raw_send(fd, BASE + 0x10u, 8);                  /* just above */
    raw_send(fd, 0x020u, 8);                        /* another block */
    raw_send(fd, 0x7FFu, 1);
    raw_send(fd, (BASE + 0x7u) | CAN_EFF_FLAG, 8);  /* extended, same low 11 bits */
    raw_send(fd, (0x1234u << 11 | BASE) | CAN_EFF_FLAG, 8);
    raw_send(fd, (BASE + 0x1u) | CAN_RTR_FLAG, 0);  /* remote */
    raw_send(fd, (BASE + 0x2u) | CAN_RTR_FLAG, 8);
    for (uint32_t off = 0; off < 16u; off++) {
        raw_send(fd, BASE + off, (uint8_t)(off % 9u));
    }
    for (uint32_t off = 0; off < 16u; off++) {
        uint32_t id = 0;
        uint8_t d[8], len = 0xFF;
        assert_int_equal(recv_wait(&dev, &pd, &id, d, &len, RX_WAIT_MS), 1);
        assert_int_equal(id, BASE + off);
        assert_int_equal(len, off % 9u);
    }
    /* Everything sent before the last in-block frame has been filtered by now. */
    uint32_t id = 0;
    uint8_t d[8], len = 0;
    assert_int_equal(pd.can_recv(pd.ctx, &id, d, &len), 0);
    close(fd);
    pb_sc_close(&dev);
}

/* A receive queue too small for a burst: the kernel drops frames, and the
 * port says so once (-PB_PORT_EOVERFLOW) before the next frame, which is
 * then handed out; the app counts it in RxOverflows. */
static void test_rx_overflow(void **state)
{
    (void)state;
    enum { BURST = 200 };
    pb_sc_t dev, host;
    pb_port_t pd, ph;
    open_pair(&dev, &pd, &host, &ph);
    int one = 1; /* the kernel rounds it up to its minimum, a few frames */
    assert_int_equal(setsockopt(dev.fd, SOL_SOCKET, SO_RCVBUF, &one, sizeof one), 0);
    uint8_t d[8] = {0};
    for (int i = 0; i < BURST; i++) {
        d[0] = (uint8_t)i;
        assert_int_equal(ph.can_send(ph.ctx, BASE + 0xAu, d, 8), 0); /* a full batch flushes itself */
    }
    assert_int_equal(ph.can_flush(ph.ctx), 0);
    settle(); /* the whole burst has reached the socket (queued or dropped) */
    /* The frames queued before the first drop carry no drop count yet. */
    uint32_t id = 0;
    uint8_t len = 0;
    int queued = 0;
    while (pd.can_recv(pd.ctx, &id, d, &len) == 1) {
        assert_int_equal(d[0], queued); /* the first ones, in order */
        queued++;
    }
    assert_true(queued >= 1 && queued < BURST);
    assert_int_equal(dev.drops, 0u);

    /* The next frame brings the count: first the report, then the frame. */
    const uint8_t marker[8] = {0xEE, 1, 2, 3, 4, 5, 6, 7};
    assert_int_equal(ph.can_send(ph.ctx, BASE + 0xBu, marker, 8), 0);
    assert_int_equal(ph.can_flush(ph.ctx), 0);
    assert_int_equal(recv_wait(&dev, &pd, &id, d, &len, RX_WAIT_MS), -PB_PORT_EOVERFLOW);
    assert_int_equal(dev.drops, (uint32_t)(BURST - queued));
    memset(d, 0, sizeof d);
    assert_int_equal(pd.can_recv(pd.ctx, &id, d, &len), 1);
    assert_int_equal(id, BASE + 0xBu);
    assert_memory_equal(d, marker, 8);
    assert_int_equal(pd.can_recv(pd.ctx, &id, d, &len), 0);
    printf("rx overflow: %d of %d frames queued, %u dropped\n", queued, BURST, (unsigned)dev.drops);

    /* Through the app: another burst, and RxOverflows counts the report. */
    static pb_app_t app;
    assert_int_equal(pb_app_init(&app, &pd, BASE), PB_OK);
    for (int i = 0; i < BURST; i++) {
        const uint8_t hb[2] = {(uint8_t)i, PB_PROTO_VERSION};
        assert_int_equal(ph.can_send(ph.ctx, BASE + 0x9u, hb, 2), 0);
    }
    assert_int_equal(ph.can_flush(ph.ctx), 0);
    settle();
    int frames = 0;
    for (int k = 0; k < 1000 && app.rx_overflows == 0u; k++) {
        frames += pb_app_poll(&app);
        if (app.rx_overflows == 0u) {
            const uint8_t hb[2] = {0xEE, PB_PROTO_VERSION}; /* brings the count */
            assert_int_equal(ph.can_send(ph.ctx, BASE + 0x9u, hb, 2), 0);
            assert_int_equal(ph.can_flush(ph.ctx), 0);
            struct pollfd p = {dev.fd, POLLIN, 0};
            (void)poll(&p, 1, 100);
        }
    }
    assert_int_equal(app.rx_overflows, 1u);
    assert_true(frames >= 2);
    close_pair(&dev, &host);
}

/* Arguments the port refuses, and a closed socket: -PB_PORT_EIO. */
static void test_send_recv_errors(void **state)
{
    (void)state;
    pb_sc_t sc;
    pb_port_t port;
    open_sc(&sc, &port, BASE);
    const uint8_t d[8] = {0};
    uint32_t id = 0;
    uint8_t buf[8], len = 0;
    assert_int_equal(port.can_send(&sc, 0x800u, d, 8), -PB_PORT_EIO); /* not an 11-bit id */
    assert_int_equal(port.can_send(&sc, BASE, d, 9), -PB_PORT_EIO);
    assert_int_equal(port.can_send(&sc, BASE, NULL, 1), -PB_PORT_EIO);
    assert_int_equal(port.can_send(NULL, BASE, d, 8), -PB_PORT_EIO);
    assert_int_equal(port.can_flush(NULL), -PB_PORT_EIO);
    assert_int_equal(sc.tx_n, 0); /* refused frames are not queued */
    assert_int_equal(port.can_recv(&sc, NULL, buf, &len), -PB_PORT_EIO);
    assert_int_equal(port.can_recv(NULL, &id, buf, &len), -PB_PORT_EIO);
    pb_sc_close(&sc);
    assert_int_equal(port.can_send(&sc, BASE, d, 8), -PB_PORT_EIO);
    assert_int_equal(port.can_flush(&sc), -PB_PORT_EIO);
    assert_int_equal(port.can_recv(&sc, &id, buf, &len), -PB_PORT_EIO);
}

/* TX queue full: a plug qdisc holds the frames (vcan itself never queues:
 * txqueuelen 1 or a pfifo of 1 still take every frame), so once its byte
 * limit is reached the kernel drops the next frame and write() says
 * ENOBUFS, which the port reports as -PB_PORT_EBUSY ("try again"). */
static void test_tx_full_is_busy(void **state)
{
    (void)state;
    settle();
    const char *ch = channel();
    /* sch_plug is a module: modprobe natively, the UML kernel's module tree
     * (from dpkg, as tools/with-vcan.sh finds it) under User-Mode Linux. */
    if (SHF("tc qdisc add dev %s root plug limit 64 2>/dev/null", ch) != 0) {
        (void)sh("modprobe -q sch_plug 2>/dev/null || "
                 "insmod \"$(dpkg -L user-mode-linux 2>/dev/null | grep \"/$(uname -r)/.*/sch_plug\\.ko\" | head -n 1)\" "
                 "2>/dev/null");
        if (SHF("tc qdisc add dev %s root plug limit 64", ch) != 0) {
            printf("test_tx_full_is_busy: cannot add a plug qdisc to %s (needs root, tc, sch_plug)\n", ch);
            skip();
        }
    }
    pb_sc_t sc;
    pb_port_t port;
    open_sc(&sc, &port, BASE);
    const uint8_t d[8] = {0};
    /* One frame and a flush at a time, as the app sends a tick's frames. */
    int ok = 0, busy = 0, other = 0, flush_busy = 0;
    for (int i = 0; i < 20; i++) {
        const int rc = port.can_send(&sc, BASE + 0x7u, d, 8);
        if (rc == 0) {
            assert_int_equal(busy, 0); /* no success after the queue is full */
            ok++;
            if (port.can_flush(&sc) == -PB_PORT_EBUSY) flush_busy++;
        } else if (rc == -PB_PORT_EBUSY) {
            busy++;
        } else {
            other++;
        }
    }
    printf("tx full: %d frames queued, the last kept by a refused flush, then %d x -PB_PORT_EBUSY, %d other\n",
           ok, busy, other);
    /* 64 bytes of 16-byte struct can_frame: 4 go out, the 5th stays in the
     * port's batch (a refused flush keeps it), then can_send says EBUSY. */
    assert_int_equal(ok, 5);
    assert_int_equal(flush_busy, 1);
    assert_int_equal(busy, 15);
    assert_int_equal(other, 0);
    assert_int_equal(sc.tx_n, 1);
    assert_int_equal(sc.tx_busy, 16u);
    /* Queue back: the kept frame goes first, then sending works again. */
    assert_int_equal(SHF("tc qdisc del dev %s root", ch), 0);
    assert_int_equal(port.can_send(&sc, BASE + 0x7u, d, 8), 0);
    assert_int_equal(sc.tx_n, 1);
    assert_int_equal(port.can_flush(&sc), 0);
    assert_int_equal(sc.tx_n, 0);

    /* A batch the queue takes only in part: one sendmmsg() sends what fits,
     * the rest stays queued, in order, for the next flush. */
    assert_int_equal(SHF("tc qdisc add dev %s root plug limit 64", ch), 0);
    for (int i = 0; i < 6; i++) assert_int_equal(port.can_send(&sc, BASE + 0x7u, d, 8), 0);
    assert_int_equal(port.can_flush(&sc), -PB_PORT_EBUSY);
    assert_int_equal(sc.tx_n, 2);
    assert_int_equal(port.can_send(&sc, BASE + 0x7u, d, 8), -PB_PORT_EBUSY); /* not queued */
    assert_int_equal(sc.tx_n, 2);
    assert_int_equal(SHF("tc qdisc del dev %s root", ch), 0);
    assert_int_equal(port.can_flush(&sc), 0);
    assert_int_equal(sc.tx_n, 0);
    assert_int_equal(sc.tx_down + sc.tx_errors, 0u);
    pb_sc_close(&sc);
}

/* A link that goes down and comes back while the port sends (port.h,
 * port_socketcan.h): write() fails with ENETDOWN, which is -PB_PORT_ELINK
 * (transient, counted), and the same socket works again, both ways, once
 * the link is up. The kernel also reports the down event once on each bound
 * socket's receive side (sk_err): -PB_PORT_ELINK from can_recv, counted in
 * rx_down. */
static void test_link_down_is_transient(void **state)
{
    (void)state;
    const char *ch = channel();
    pb_sc_t sc, host;
    pb_port_t port, ph;
    open_pair(&sc, &port, &host, &ph);
    const uint8_t d[8] = {0};
    int rc[30], rf[30];
    for (int i = 0; i < 30; i++) {
        if (i == 10) {
            assert_int_equal(SHF("ip link set dev %s down", ch), 0);
        }
        if (i == 20) {
            assert_int_equal(SHF("ip link set dev %s up", ch), 0);
        }
        rc[i] = port.can_send(&sc, BASE + 0x7u, d, 8);
        rf[i] = port.can_flush(&sc);
    }
    /* The first frame after the link went down is queued and dropped by
     * its flush (as the kernel drops its queue); once a send found the link
     * down, can_send sends at once and refuses each frame until one goes
     * out again. */
    for (int i = 0; i < 30; i++) {
        if (rc[i] != ((i > 10 && i < 20) ? -PB_PORT_ELINK : 0) || rf[i] != (i == 10 ? -PB_PORT_ELINK : 0)) {
            fail_msg("send %d (link %s): %d, flush %d", i, (i >= 10 && i < 20) ? "down" : "up", rc[i], rf[i]);
        }
    }
    assert_int_equal(sc.tx_down, 10u);
    assert_int_equal(sc.link_downs, 1u);
    assert_int_equal(sc.link_down, 0u); /* cleared by the first send that went out */
    assert_int_equal(sc.tx_busy + sc.tx_errors + sc.rx_errors + sc.bus_off, 0u);
    /* The 20 frames sent while up arrive; the down event may come first. */
    uint32_t id = 0;
    uint8_t buf[8], len = 0;
    int got = 0, down = 0, r;
    while ((r = recv_wait(&host, &ph, &id, buf, &len, 500)) != 0) {
        if (r == -PB_PORT_ELINK) {
            down++;
        } else {
            assert_int_equal(r, 1);
            assert_int_equal(id, BASE + 0x7u);
            got++;
        }
    }
    assert_int_equal(got, 20);
    assert_true(down <= 1);
    assert_int_equal(host.rx_down, (uint32_t)down);
    /* And the other way, on the socket that sent. */
    assert_int_equal(ph.can_send(&host, BASE + 0x9u, d, 2), 0);
    assert_int_equal(ph.can_flush(&host), 0);
    int down_dev = 0;
    while ((r = recv_wait(&sc, &port, &id, buf, &len, RX_WAIT_MS)) == -PB_PORT_ELINK) {
        down_dev++;
    }
    assert_int_equal(r, 1);
    assert_int_equal(id, BASE + 0x9u);
    assert_true(down_dev <= 1);
    printf("link down: 10 frames refused -> -PB_PORT_ELINK (1 outage), then 20 delivered; link-down reports "
           "on receive: %d (host socket), %d (sending socket)\n", down, down_dev);
    close_pair(&sc, &host);
}

/* A flush hook around the port's, counting its calls and failing on demand. */
static int (*g_port_flush)(void *ctx);
static int g_flushes, g_flush_rc;
static int counting_flush(void *ctx)
{
    g_flushes++;
    return g_flush_rc != 0 ? g_flush_rc : g_port_flush(ctx);
}

/* The app flushes once per tick (port.h can_flush): the tick's frames reach
 * the bus only through it; a flush that fails with EIO faults the device
 * (CAN_ERROR, app.h C3) as a can_send would, and the FAULTED STATUS is
 * flushed too. */
static void test_app_flushes_each_tick(void **state)
{
    (void)state;
    pb_sc_t sc, host;
    pb_port_t port, ph;
    open_pair(&sc, &port, &host, &ph);
    g_port_flush = port.can_flush;
    port.can_flush = counting_flush;
    g_flushes = g_flush_rc = 0;
    static pb_app_t app;
    assert_int_equal(pb_app_init(&app, &port, BASE), PB_OK);
    assert_int_equal(pb_app_tick(&app), PB_OK); /* boot STATUS and PROGRESS */
    assert_int_equal(g_flushes, 1);
    assert_int_equal(sc.tx_n, 0);
    uint32_t id = 0;
    uint8_t buf[8], len = 0;
    assert_int_equal(recv_wait(&host, &ph, &id, buf, &len, RX_WAIT_MS), 1);
    assert_int_equal(id, BASE + 0x7u); /* STATUS */
    assert_int_equal(pb_app_poll(&app), 0); /* nothing read, nothing queued: */
    assert_int_equal(g_flushes, 2);         /* a flush with no system call */

    g_flush_rc = -PB_PORT_EIO;
    app.status_due = 1u; /* a frame for this tick */
    assert_int_equal(pb_app_tick(&app), PB_OK);
    assert_int_equal(pb_app_state(&app), PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(pb_app_fault_code(&app), PARABLEND_CAN_STATUS_FAULT_CODE_CAN_ERROR_CHOICE);
    assert_int_equal(g_flushes, 4); /* the tick's, then the FAULTED STATUS's */
    close_pair(&sc, &host);
}

/* The app over the port while the link is down and up: nothing faults, the
 * STATUS that could not go out stays due and goes out once the link is back
 * (app.h C3). */
static void test_link_down_app_recovers(void **state)
{
    (void)state;
    const char *ch = channel();
    pb_sc_t sc, host;
    pb_port_t port, ph;
    open_pair(&sc, &port, &host, &ph);
    static pb_app_t app;
    assert_int_equal(pb_app_init(&app, &port, BASE), PB_OK);
    assert_int_equal(pb_app_tick(&app), PB_OK); /* boot STATUS */
    assert_int_equal(pb_app_state(&app), PARABLEND_CAN_STATUS_STATE_IDLE_CHOICE);
    assert_int_equal(SHF("ip link set dev %s down", ch), 0);
    for (int i = 0; i < 250; i++) { /* 2.5 STATUS periods at 1 kHz */
        (void)pb_app_poll(&app);
        assert_int_equal(pb_app_tick(&app), PB_OK);
        assert_int_equal(pb_app_state(&app), PARABLEND_CAN_STATUS_STATE_IDLE_CHOICE);
    }
    assert_true(app.status_due);
    const uint32_t refused = sc.tx_down;
    assert_true(refused >= 2u);
    assert_int_equal(SHF("ip link set dev %s up", ch), 0);
    (void)pb_app_poll(&app);
    assert_int_equal(pb_app_tick(&app), PB_OK);
    assert_int_equal(pb_app_state(&app), PARABLEND_CAN_STATUS_STATE_IDLE_CHOICE);
    assert_false(app.status_due);
    assert_int_equal(pb_app_fault_code(&app), 0);
    /* The host gets the boot STATUS and PROGRESS, then those after the outage. */
    uint32_t id = 0;
    uint8_t buf[8], len = 0;
    int status = 0, r;
    while ((r = recv_wait(&host, &ph, &id, buf, &len, 500)) != 0) {
        if (r == 1 && id == BASE + 0x7u) {
            status++;
        }
    }
    assert_true(status >= 2);
    printf("link down under the app: %u sends refused in %u outage(s), state IDLE throughout, "
           "%d STATUS received\n", (unsigned)refused, (unsigned)sc.link_downs, status);
    close_pair(&sc, &host);
}

/* A bus-off error frame (vcan has no controller, so one is sent by hand):
 * -PB_PORT_EIO from can_recv, counted; the app faults with CAN_ERROR. Other
 * error frames are not subscribed to and never reach the port. */
static void test_bus_off_is_eio(void **state)
{
    (void)state;
    settle();
    pb_sc_t sc;
    pb_port_t port;
    open_sc(&sc, &port, BASE);
    const int fd = raw_open();
    raw_send(fd, CAN_ERR_FLAG | CAN_ERR_CRTL, 8);   /* not subscribed: filtered */
    raw_send(fd, CAN_ERR_FLAG | CAN_ERR_BUSOFF, 8);
    uint32_t id = 0;
    uint8_t buf[8], len = 0;
    assert_int_equal(recv_wait(&sc, &port, &id, buf, &len, RX_WAIT_MS), -PB_PORT_EIO);
    assert_int_equal(sc.bus_off, 1u);
    static pb_app_t app;
    assert_int_equal(pb_app_init(&app, &port, BASE), PB_OK);
    raw_send(fd, CAN_ERR_FLAG | CAN_ERR_BUSOFF, 8);
    settle();
    (void)pb_app_poll(&app);
    assert_int_equal(app.state, PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE);
    assert_int_equal(app.fault, PARABLEND_CAN_STATUS_FAULT_CODE_CAN_ERROR_CHOICE);
    assert_int_equal(sc.bus_off, 2u);
    close(fd);
    pb_sc_close(&sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vcan_present),
        cmocka_unit_test(test_open_errors),
        cmocka_unit_test(test_roundtrip),
        cmocka_unit_test(test_filter),
        cmocka_unit_test(test_rx_overflow),
        cmocka_unit_test(test_send_recv_errors),
        cmocka_unit_test(test_tx_full_is_busy),
        cmocka_unit_test(test_bus_off_is_eio),
        cmocka_unit_test(test_link_down_is_transient),
        cmocka_unit_test(test_link_down_app_recovers),
        cmocka_unit_test(test_app_flushes_each_tick),
    };
    printf("test_port_socketcan on %s\n", channel());
    return cmocka_run_group_tests(tests, NULL, NULL);
}
