/// parablend error convention, one for every layer: a function that can
/// fail returns int, 0 (PB_OK) or a non-negative result on success, and on
/// failure one negative code of the enum below. Each layer has its own
/// disjoint range, so a code says where it came from whatever path it took
/// up, and no negative value means two things:
///
///   -1  .. -15   core (core_error.h: PB_ERR_ARG .. PB_ERR_LATE)
///   -16 .. -31   port (port.h: what can_send/can_recv return)
///   -32 .. -47   protocol glue (pb_proto.h)
///
/// Non-negative results are separate and named where they are returned
/// (pb_tick: PB_RUNNING/PB_STARVED/PB_FINISHED; pb_app_poll: frames read;
/// pb_app_state(): the protocol's State). A REJECT's Reason is a wire value
/// (docs/protocol.md section 8), never an error return: pb_proto_wp_feed
/// returns PB_ERR_PROTO_REJECT and the Reason in its REJECT struct.
///
/// The core's codes are in core_error.h (the core's own header, which every
/// core file includes); this header includes it and checks at compile time
/// that they lie in the core's range.
#ifndef PARABLEND_PB_ERROR_H
#define PARABLEND_PB_ERROR_H

#include "parablend/core_error.h"

enum {
    PB_ERR_CORE_FIRST = -1,   ///< PB_ERR_ARG
    PB_ERR_CORE_LAST = -15,

    PB_ERR_PORT_FIRST = -16,
    PB_ERR_PORT_BUSY = -16,     ///< can_send: TX queue full, try again later
    PB_ERR_PORT_IO = -17,       ///< bus-off or another hardware error: the app faults
    PB_ERR_PORT_OVERFLOW = -18, ///< can_recv: the RX FIFO lost frames (counted, then read on)
    PB_ERR_PORT_LINK = -19,     ///< the link is down; transient, like BUSY
    PB_ERR_PORT_LAST = -31,

    PB_ERR_PROTO_FIRST = -32,
    PB_ERR_PROTO_REJECT = -32,  ///< a frame refused: the REJECT fields say why
    PB_ERR_PROTO_LAST = -47
};

/// 1 if rc is an error of that layer's range.
#define PB_ERR_IS_CORE(rc) ((int)(rc) <= (int)PB_ERR_CORE_FIRST && (int)(rc) >= (int)PB_ERR_CORE_LAST)
#define PB_ERR_IS_PORT(rc) ((int)(rc) <= (int)PB_ERR_PORT_FIRST && (int)(rc) >= (int)PB_ERR_PORT_LAST)
#define PB_ERR_IS_PROTO(rc) ((int)(rc) <= (int)PB_ERR_PROTO_FIRST && (int)(rc) >= (int)PB_ERR_PROTO_LAST)

/* C99 has no _Static_assert: a negative array size stops the build. */
typedef char pb_err_core_codes_in_range[(PB_ERR_IS_CORE(PB_ERR_ARG) && PB_ERR_IS_CORE(PB_ERR_CONFIG) &&
                                         PB_ERR_IS_CORE(PB_ERR_FULL) && PB_ERR_IS_CORE(PB_ERR_STATE) &&
                                         PB_ERR_IS_CORE(PB_ERR_RANGE) && PB_ERR_IS_CORE(PB_ERR_INTERNAL) &&
                                         PB_ERR_IS_CORE(PB_ERR_LATE))
                                            ? 1
                                            : -1];

#endif
