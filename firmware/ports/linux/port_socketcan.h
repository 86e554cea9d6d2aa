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
///
/// System calls (inside User-Mode Linux each costs ~55 us, docs/vcan.md):
/// can_send only queues the frame in a fixed buffer of PB_SC_BATCH; can_flush
/// (port.h, called by the app once per tick and per poll) sends the batch
/// with one sendmmsg(), and can_send flushes first when the buffer is full.
/// can_recv reads up to PB_SC_BATCH frames per recvmmsg(MSG_DONTWAIT).
/// What a partial send or ENOBUFS leaves stays queued, and until it drains
/// can_send tries to flush it first and says -PB_PORT_EBUSY if it cannot,
/// so a full TX queue refuses frames at can_send as before. Once a send
/// found the link down, every can_send goes out at once (ELINK each) until
/// one works again.
///
/// Bus faults (port.h): sendmmsg() refused with ENOBUFS/EAGAIN (TX queue full)
/// is -PB_PORT_EBUSY; ENETDOWN (the interface is down: `ip link set down`,
/// or no carrier) is -PB_PORT_ELINK on send, and on receive, where the
/// kernel reports the down event once on each bound socket. Both are
/// transient: the socket stays bound to the interface and works again once
/// it is up. A bus-off error frame (the socket subscribes to CAN_ERR_BUSOFF)
/// is -PB_PORT_EIO from can_recv; any other error is -PB_PORT_EIO too.
/// Every one of them is counted in pb_sc_t (saturating).
#ifndef PARABLEND_PORT_SOCKETCAN_H
#define PARABLEND_PORT_SOCKETCAN_H

#include <stdint.h>

#include "parablend/port.h"

/// Frames batched per system call: a tick sends 4 SETPOINTs and at most 4
/// other frames, so one sendmmsg() takes them all; a poll's answers (up to
/// one REJECT per frame read) go out 16 at a time. 16 received frames per
/// recvmmsg() are more than a 1 Mbit/s bus brings in a 1 kHz period (~8).
#define PB_SC_BATCH 16

/// One frame as the kernel gave or will take it (this header stays free of
/// <linux/can.h>): can_id with its EFF/RTR/ERR flags.
typedef struct pb_sc_frame {
    uint32_t can_id;
    uint32_t drops;          ///< RX: SO_RXQ_OVFL count that came with it
    uint8_t len;             ///< can_dlc; RX: 0xFF for a message that was not a classic frame
    uint8_t data[8];
} pb_sc_frame_t;

typedef struct pb_sc {
    int fd;                  ///< the CAN_RAW socket, -1 when closed
    uint32_t drops;          ///< kernel drop counter last seen (SO_RXQ_OVFL)
    uint8_t have_pending;    ///< a frame read together with a new drop count
    uint32_t pend_id;
    uint8_t pend_len;
    uint8_t pend_data[8];
    /* Batches (no heap): frames can_send queued for can_flush's sendmmsg(),
     * and the frames of the last recvmmsg() not yet handed out. */
    pb_sc_frame_t tx[PB_SC_BATCH];
    uint8_t tx_n;            ///< frames queued in tx[0..tx_n-1]
    uint8_t tx_stuck;        ///< the last flush left frames (queue full): can_send flushes first
    pb_sc_frame_t rx[PB_SC_BATCH];
    uint8_t rx_n, rx_next;   ///< rx[rx_next..rx_n-1] still to hand out
    /* Bus-fault counters since pb_sc_open (saturating at 2^32 - 1). */
    uint32_t tx_busy;        ///< sends or flushes refused, TX queue full (ENOBUFS, EAGAIN): -PB_PORT_EBUSY
    uint32_t tx_down;        ///< frames refused or dropped, link down (ENETDOWN): -PB_PORT_ELINK
    uint32_t rx_down;        ///< link-down reports on receive (ENETDOWN): -PB_PORT_ELINK
    uint32_t link_downs;     ///< outages: sends refused for a down link after one went out
    uint32_t bus_off;        ///< bus-off error frames received: -PB_PORT_EIO
    uint32_t tx_errors;      ///< other send errors: -PB_PORT_EIO
    uint32_t rx_errors;      ///< other receive errors: -PB_PORT_EIO
    uint8_t link_down;       ///< the last send found the link down (cleared by a send that works)
} pb_sc_t;

/// Opens a CAN_RAW socket on ifname with a filter for base..base+0xF.
/// 0, or a negative errno: -ENODEV when there is no such interface,
/// -EAFNOSUPPORT when the kernel has no CAN, else socket()/bind() errors.
int pb_sc_open(pb_sc_t *sc, const char *ifname, uint32_t base);

/// Closes the socket (safe to call twice).
void pb_sc_close(pb_sc_t *sc);

/// Fills *port with can_send/can_flush/can_recv/now_us working on sc.
void pb_sc_port(pb_sc_t *sc, pb_port_t *port);

/// 1 when can_recv still holds frames of its last recvmmsg() (or a frame
/// behind an overflow report), which it hands out with no system call;
/// else 0 (and for NULL).
int pb_sc_rx_buffered(const pb_sc_t *sc);

/// CLOCK_MONOTONIC in microseconds, wrapping at 2^32 (port.h now_us).
uint32_t pb_sc_now_us(void *ctx);

#endif
