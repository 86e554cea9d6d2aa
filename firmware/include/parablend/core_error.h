/// The core's error codes (negative; 0 is success), in the core's range of
/// pb_error.h (-1 .. -15). Their own header, so that every core file below
/// the planner (sync.c, via.c, ...) returns the same names the planner's
/// callers test, and no file keeps a copy of a value.
#ifndef PARABLEND_CORE_ERROR_H
#define PARABLEND_CORE_ERROR_H

enum {
    PB_OK = 0,
    PB_ERR_ARG = -1,      ///< NULL pointer, NaN/Inf or out-of-range value in a call
    PB_ERR_CONFIG = -2,   ///< configuration rejected (see pb_config_check)
    PB_ERR_FULL = -3,     ///< no free waypoint slot
    PB_ERR_STATE = -4,    ///< call not allowed now (e.g. push after end of stream)
    PB_ERR_RANGE = -5,    ///< a segment would exceed 2^31 ticks
    PB_ERR_INTERNAL = -6, ///< a bounded search gave up (a bug: please report)
    PB_ERR_LATE = -7      ///< pb_tick: the planning side had not prepared the segment due (T4)
};

#endif
