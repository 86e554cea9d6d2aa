/// parablend Linux port over SocketCAN (see port_socketcan.h).
#define _DEFAULT_SOURCE 1  /* SO_RXQ_OVFL, CMSG_*, struct ifreq on glibc */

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

static int sc_send(void *ctx, uint32_t id, const uint8_t *data, uint8_t len)
{
    pb_sc_t *sc = ctx;
    if (sc == NULL || sc->fd < 0 || id > CAN_SFF_MASK || len > 8u || (len > 0u && data == NULL))
        return -PB_PORT_EIO;
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = (canid_t)id;
    f.can_dlc = len;
    if (len > 0u) memcpy(f.data, data, len);
    ssize_t n = write(sc->fd, &f, sizeof f);
    if (n == (ssize_t)sizeof f) {
        sc->link_down = 0u;
        return 0;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
        count(&sc->tx_busy);
        return -PB_PORT_EBUSY;
    }
    if (n < 0 && errno == ENETDOWN) {
        count(&sc->tx_down);
        if (!sc->link_down) count(&sc->link_downs);
        sc->link_down = 1u;
        return -PB_PORT_ELINK;
    }
    count(&sc->tx_errors);
    return -PB_PORT_EIO;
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
    for (;;) {
        struct can_frame f;
        union {
            struct cmsghdr align;
            char buf[CMSG_SPACE(sizeof(uint32_t))];
        } ctl;
        struct iovec iov;
        struct msghdr msg;
        iov.iov_base = &f;
        iov.iov_len = sizeof f;
        memset(&msg, 0, sizeof msg);
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = ctl.buf;
        msg.msg_controllen = sizeof ctl.buf;

        ssize_t n = recvmsg(sc->fd, &msg, 0);
        if (n < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
            if (errno == EINTR) continue;
            if (errno == ENETDOWN) {  /* the interface went down (reported once) */
                count(&sc->rx_down);
                return -PB_PORT_ELINK;
            }
            count(&sc->rx_errors);
            return -PB_PORT_EIO;
        }
        if (n != (ssize_t)sizeof f) continue;  /* not a classic CAN frame */
        if ((f.can_id & CAN_ERR_FLAG) != 0u) {
            if ((f.can_id & CAN_ERR_BUSOFF) == 0u) continue;
            count(&sc->bus_off);
            return -PB_PORT_EIO;
        }
        if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0u || f.can_dlc > 8u)
            continue;  /* the filter should have kept these out */

        uint32_t drops = sc->drops;
        for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL)
                memcpy(&drops, CMSG_DATA(c), sizeof drops);
        }
        *id = f.can_id & CAN_SFF_MASK;
        *len = f.can_dlc;
        memset(data, 0, 8);
        memcpy(data, f.data, f.can_dlc);
        if (drops != sc->drops) {
            /* Report the loss first, hand the frame out on the next call. */
            sc->drops = drops;
            sc->have_pending = 1u;
            sc->pend_id = *id;
            sc->pend_len = *len;
            memcpy(sc->pend_data, data, 8);
            return -PB_PORT_EOVERFLOW;
        }
        return 1;
    }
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
    port->can_recv = sc_recv;
    port->now_us = pb_sc_now_us;
    port->tick_lock = NULL; /* tick and planning share one thread (parablend_fw.c) */
    port->tick_unlock = NULL;
}
