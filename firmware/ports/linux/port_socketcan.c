/// parablend Linux port over SocketCAN (see port_socketcan.h).
#define _GNU_SOURCE 1  /* sendmmsg, recvmmsg; SO_RXQ_OVFL, CMSG_*, struct ifreq on glibc */

#include "port_socketcan.h"

#include <errno.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <net/if.h>
#include <sys/socket.h>
#include <sys/uio.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>

static void count(uint32_t *c)
{
    if (*c < UINT32_MAX) (*c)++;
}

int pb_sc_open(pb_sc_t *sc, const char *ifname, uint32_t base)
{
    if (sc == NULL || ifname == NULL || base > 0x7F0u || (base & 0xFu) != 0u) return -EINVAL;
    memset(sc, 0, sizeof *sc);
    sc->fd = -1;
    if (strlen(ifname) >= IF_NAMESIZE) return -ENODEV;

    /* The interface first, so a wrong name says so even without AF_CAN. */
    unsigned int ifindex = if_nametoindex(ifname);
    if (ifindex == 0u) return (errno == ENXIO || errno == 0) ? -ENODEV : -errno;

    int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) return -errno;

    /* Standard data frames of the block only: EFF and RTR must be 0. */
    struct can_filter flt;
    flt.can_id = (canid_t)base;
    flt.can_mask = (canid_t)(0x7F0u | CAN_EFF_FLAG | CAN_RTR_FLAG);
    int one = 1;
    can_err_mask_t err_mask = CAN_ERR_BUSOFF; /* bus-off error frames: -PB_PORT_EIO */
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, &flt, sizeof flt) < 0 ||
        setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0 ||
        setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
        int e = errno;
        close(fd);
        return -e;
    }

    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = (int)ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        int e = errno;  /* ENODEV also when ifname is not a CAN link */
        close(fd);
        return -e;
    }
    sc->fd = fd;
    return 0;
}

void pb_sc_close(pb_sc_t *sc)
{
    if (sc != NULL && sc->fd >= 0) {
        close(sc->fd);
        sc->fd = -1;
    }
}

/* One sendmmsg() of tx[0..tx_n-1]; what the kernel takes leaves the batch,
 * the rest stays queued in order. Bounded: at most PB_SC_BATCH calls, each
 * taking at least one frame or ending the loop. */
static int sc_flush(void *ctx)
{
    pb_sc_t *sc = ctx;
    if (sc == NULL || sc->fd < 0) return -PB_PORT_EIO;
    while (sc->tx_n > 0u) {
        struct can_frame f[PB_SC_BATCH];
        struct iovec iov[PB_SC_BATCH];
        struct mmsghdr msg[PB_SC_BATCH];
        memset(f, 0, sizeof f);
        memset(msg, 0, sizeof msg);
        for (unsigned i = 0; i < sc->tx_n; i++) {
            f[i].can_id = (canid_t)sc->tx[i].can_id;
            f[i].can_dlc = sc->tx[i].len;
            memcpy(f[i].data, sc->tx[i].data, 8);
            iov[i].iov_base = &f[i];
            iov[i].iov_len = sizeof f[i];
            msg[i].msg_hdr.msg_iov = &iov[i];
            msg[i].msg_hdr.msg_iovlen = 1;
        }
        const int n = sendmmsg(sc->fd, msg, sc->tx_n, 0);
        if (n > 0) {
            sc->link_down = 0u;
            sc->tx_n = (uint8_t)(sc->tx_n - (unsigned)n);
            memmove(sc->tx, sc->tx + n, sc->tx_n * sizeof sc->tx[0]);
            continue;  /* a partial send: the next call says why, or takes more */
        }
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
            count(&sc->tx_busy);
            sc->tx_stuck = 1u;  /* kept: the kernel's TX queue is full */
            return -PB_PORT_EBUSY;
        }
        /* ELINK or EIO: nothing queued goes out later (a late setpoint must
         * never reach a servo, app.h C3); the kernel drops its own queue too. */
        if (n < 0 && errno == ENETDOWN) {
            for (unsigned i = 0; i < sc->tx_n; i++) count(&sc->tx_down);
            if (!sc->link_down) count(&sc->link_downs);
            sc->link_down = 1u;
            sc->tx_n = 0u;
            sc->tx_stuck = 0u;
            return -PB_PORT_ELINK;
        }
        count(&sc->tx_errors);
        sc->tx_n = 0u;
        sc->tx_stuck = 0u;
        return -PB_PORT_EIO;
    }
    sc->tx_stuck = 0u;
    return 0;
}

static int sc_send(void *ctx, uint32_t id, const uint8_t *data, uint8_t len)
{
    pb_sc_t *sc = ctx;
    if (sc == NULL || sc->fd < 0 || id > CAN_SFF_MASK || len > 8u || (len > 0u && data == NULL))
        return -PB_PORT_EIO;
    if (sc->tx_stuck || sc->tx_n == PB_SC_BATCH) {
        const int rc = sc_flush(sc);  /* room first; refused, this frame is not queued */
        if (rc != 0) return rc;
    }
    pb_sc_frame_t *q = &sc->tx[sc->tx_n++];
    memset(q, 0, sizeof *q);
    q->can_id = id;
    q->len = len;
    if (len > 0u) memcpy(q->data, data, len);
    if (sc->link_down) {
        /* At once while the link is down, so each refused frame is refused
         * here, where the app counts it (C3), until one goes out again. */
        const int rc = sc_flush(sc);
        if (rc == -PB_PORT_EBUSY) sc->tx_n--;  /* the last one: not queued */
        return rc;
    }
    return 0;
}

/* One recvmmsg() into sc->rx: the number of messages, 0 for none, or a
 * negative PB_PORT_* code. */
static int sc_fill_rx(pb_sc_t *sc)
{
    struct can_frame f[PB_SC_BATCH];
    union {
        struct cmsghdr align;
        char buf[PB_SC_BATCH * CMSG_SPACE(sizeof(uint32_t))]; /* one each, aligned */
    } ctl;
    struct iovec iov[PB_SC_BATCH];
    struct mmsghdr msg[PB_SC_BATCH];
    memset(msg, 0, sizeof msg);
    for (unsigned i = 0; i < PB_SC_BATCH; i++) {
        iov[i].iov_base = &f[i];
        iov[i].iov_len = sizeof f[i];
        msg[i].msg_hdr.msg_iov = &iov[i];
        msg[i].msg_hdr.msg_iovlen = 1;
        msg[i].msg_hdr.msg_control = ctl.buf + i * CMSG_SPACE(sizeof(uint32_t));
        msg[i].msg_hdr.msg_controllen = CMSG_SPACE(sizeof(uint32_t));
    }
    int n;
    do {
        n = recvmmsg(sc->fd, msg, PB_SC_BATCH, MSG_DONTWAIT, NULL);
    } while (n < 0 && errno == EINTR);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
        if (errno == ENETDOWN) {  /* the interface went down (reported once) */
            count(&sc->rx_down);
            return -PB_PORT_ELINK;
        }
        count(&sc->rx_errors);
        return -PB_PORT_EIO;
    }
    uint32_t drops = sc->drops;
    for (int i = 0; i < n; i++) {
        pb_sc_frame_t *r = &sc->rx[i];
        struct msghdr *h = &msg[i].msg_hdr;
        for (struct cmsghdr *c = CMSG_FIRSTHDR(h); c != NULL; c = CMSG_NXTHDR(h, c)) {
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL)
                memcpy(&drops, CMSG_DATA(c), sizeof drops);
        }
        r->drops = drops;
        r->can_id = f[i].can_id;
        r->len = msg[i].msg_len == sizeof f[i] ? f[i].can_dlc : 0xFFu;
        memcpy(r->data, f[i].data, 8);
    }
    sc->rx_n = (uint8_t)n;
    sc->rx_next = 0u;
    return n;
}

static int sc_recv(void *ctx, uint32_t *id, uint8_t data[8], uint8_t *len)
{
    pb_sc_t *sc = ctx;
    if (sc == NULL || sc->fd < 0 || id == NULL || data == NULL || len == NULL) return -PB_PORT_EIO;
    if (sc->have_pending) {
        sc->have_pending = 0u;
        *id = sc->pend_id;
        *len = sc->pend_len;
        memcpy(data, sc->pend_data, 8);
        return 1;
    }
    /* Bounded: one refill per PB_SC_BATCH messages skipped; the socket's
     * queue is finite and the caller bounds the frames it reads. */
    for (;;) {
        if (sc->rx_next == sc->rx_n) {
            const int n = sc_fill_rx(sc);
            if (n <= 0) return n;
        }
        const pb_sc_frame_t *f = &sc->rx[sc->rx_next++];
        if (f->len == 0xFFu) continue;  /* not a classic CAN frame */
        if ((f->can_id & CAN_ERR_FLAG) != 0u) {
            if ((f->can_id & CAN_ERR_BUSOFF) == 0u) continue;
            count(&sc->bus_off);
            return -PB_PORT_EIO;
        }
        if ((f->can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0u || f->len > 8u)
            continue;  /* the filter should have kept these out */

        *id = f->can_id & CAN_SFF_MASK;
        *len = f->len;
        memset(data, 0, 8);
        memcpy(data, f->data, f->len);
        if (f->drops != sc->drops) {
            /* Report the loss first, hand the frame out on the next call. */
            sc->drops = f->drops;
            sc->have_pending = 1u;
            sc->pend_id = *id;
            sc->pend_len = *len;
            memcpy(sc->pend_data, data, 8);
            return -PB_PORT_EOVERFLOW;
        }
        return 1;
    }
}

int pb_sc_rx_buffered(const pb_sc_t *sc)
{
    return sc != NULL && (sc->have_pending || sc->rx_next != sc->rx_n);
}

uint32_t pb_sc_now_us(void *ctx)
{
    (void)ctx;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    uint64_t us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
    return (uint32_t)us;
}

void pb_sc_port(pb_sc_t *sc, pb_port_t *port)
{
    port->ctx = sc;
    port->can_send = sc_send;
    port->can_flush = sc_flush;
    port->can_recv = sc_recv;
    port->now_us = pb_sc_now_us;
    port->tick_lock = NULL; /* tick and planning share one thread (parablend_fw.c) */
    port->tick_unlock = NULL;
}
