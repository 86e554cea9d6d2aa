/// parablend Linux port: pb_port_t (parablend/port.h) over a SocketCAN
/// CAN_RAW socket. This header is free of Linux headers on purpose (they
/// collide with the rest); only port_socketcan.c includes them.
///
///   pb_sc_t sc; pb_port_t port;
///   if (pb_sc_open(&sc, "vcan0", 0x100) == 0) { pb_sc_port(&sc, &port); ... }
///
/// The socket is non-blocking and takes only standard data frames of the
/// controller's block (id & 0x7F0 == base, kernel filter). Frames the kernel
/// dropped for a full socket receive queue (SO_RXQ_OVFL) are reported once
/// as -PB_PORT_EOVERFLOW before the next frame. No heap, no globals.
#ifndef PARABLEND_PORT_SOCKETCAN_H
#define PARABLEND_PORT_SOCKETCAN_H

#include <stdint.h>

#include "parablend/port.h"

typedef struct pb_sc {
    int fd;                  ///< the CAN_RAW socket, -1 when closed
    uint32_t drops;          ///< kernel drop counter last seen (SO_RXQ_OVFL)
    uint8_t have_pending;    ///< a frame read together with a new drop count
    uint32_t pend_id;
    uint8_t pend_len;
    uint8_t pend_data[8];
} pb_sc_t;

/// Opens a CAN_RAW socket on ifname with a filter for base..base+0xF.
/// 0, or a negative errno: -ENODEV when there is no such interface,
/// -EAFNOSUPPORT when the kernel has no CAN, else socket()/bind() errors.
int pb_sc_open(pb_sc_t *sc, const char *ifname, uint32_t base);

/// Closes the socket (safe to call twice).
void pb_sc_close(pb_sc_t *sc);

/// Fills *port with can_send/can_recv/now_us working on sc.
void pb_sc_port(pb_sc_t *sc, pb_port_t *port);

/// CLOCK_MONOTONIC in microseconds, wrapping at 2^32 (port.h now_us).
uint32_t pb_sc_now_us(void *ctx);

#endif
