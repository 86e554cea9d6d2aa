/// parablend port interface: what the application layer (app.h) needs from
/// the platform, as a struct of function pointers and a context pointer, so
/// the same firmware/app runs on Linux SocketCAN, an STM32 bxCAN/FDCAN driver
/// or the in-memory fake of tests/support/fake_port.h (the unit tests' and
/// the fuzz harness'). No globals: the caller owns the pb_port_t and
/// whatever ctx points to.
#ifndef PARABLEND_PORT_H
#define PARABLEND_PORT_H

#include <stdint.h>

#include "parablend/pb_error.h"

/// Error codes a port returns, negated (e.g. return -PB_PORT_EBUSY): the
/// port's range of pb_error.h, so -PB_PORT_EBUSY == PB_ERR_PORT_BUSY.
///
/// Transient or fatal: a port returns EBUSY or ELINK only for conditions that
/// end by themselves or by an operator's action and leave the controller and
/// its queues intact (a full TX queue; an interface taken down and up, a
/// cable unplugged: no carrier). Everything the port cannot prove transient,
/// and a bus-off above all (this node itself disturbed the bus), is EIO. The
/// app (app.h C3) retries after EBUSY and ELINK and keeps its clock running,
/// so the ticks whose setpoints could not go out are lost and counted
/// (LateTicks), never sent late; it faults (CAN_ERROR) after EIO.
enum {
    PB_PORT_EBUSY = -PB_ERR_PORT_BUSY,        ///< can_send: TX queue full, try again later
    PB_PORT_EIO = -PB_ERR_PORT_IO,            ///< bus-off or another hardware error (send or receive): the app faults
    PB_PORT_EOVERFLOW = -PB_ERR_PORT_OVERFLOW, ///< can_recv: the RX FIFO lost frames (the app counts it, then reads on)
    PB_PORT_ELINK = -PB_ERR_PORT_LINK         ///< can_send/can_recv: the link is down (no carrier, interface down);
                                              ///< nothing was sent or read; transient, like EBUSY: try again later
};

typedef struct pb_port {
    void *ctx;  ///< passed to every call
    /// Queues one classic CAN frame (11-bit id, len 0..8). 0, or a negative
    /// PB_PORT_* code; the frame is not queued on error.
    int (*can_send)(void *ctx, uint32_t id, const uint8_t *data, uint8_t len);
    /// Takes one received frame: 1 = *id, data[0..7], *len filled; 0 = none;
    /// negative PB_PORT_* code on error.
    int (*can_recv)(void *ctx, uint32_t *id, uint8_t data[8], uint8_t *len);
    /// Optional (may be NULL): hands the frames can_send queued in the
    /// port's own buffer to the controller in one go (the Linux port: one
    /// sendmmsg() for a tick's frames, where a write() per frame costs a
    /// system call each). The app calls it once after a tick's frames and
    /// once after a poll's answers. A frame can_send took is queued, as in a
    /// hardware TX queue: what the controller does not take now (-EBUSY, or
    /// a part of the batch) stays queued for the next flush or can_send,
    /// and can_send says -EBUSY while the buffer cannot drain. 0, or a
    /// negative PB_PORT_* code with can_send's meaning: -EIO faults the app
    /// (C3); -ELINK drops what was queued, as the kernel drops its own TX
    /// queue when a link goes down. NULL where can_send sends at once.
    int (*can_flush)(void *ctx);
    /// Optional (may be NULL): a free-running microsecond clock (wrapping at
    /// 2^32). Without it the heartbeat timeout is never checked.
    uint32_t (*now_us)(void *ctx);
    /// Optional (both NULL, or both set): where the tick context (app.h,
    /// pb_app_on_timer) can preempt the planning context (pb_app_poll), the
    /// planning context holds off the tick while it touches the app's state,
    /// one frame at a time, never across a planner call (those meet the tick
    /// lock-free, handoff.h). On a Cortex-M: BASEPRI at the tick's priority.
    /// NULL where both run in one thread (the Linux port).
    void (*tick_lock)(void *ctx);
    void (*tick_unlock)(void *ctx);
} pb_port_t;

#endif
