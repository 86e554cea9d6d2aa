/// parablend Linux tick source: a periodic timerfd on CLOCK_MONOTONIC at the
/// servo rate, with deadline statistics for status reporting.
///
///   Timer mode:    n = pb_tick_wait(&t)  blocks until the next deadline and
///                  returns the expirations since the last wait (n > 1: the
///                  loop was late, n - 1 ticks missed); call pb_app_tick n times.
///   Lockstep mode: pb_tick_wait_fd(&t, can_fd, ...) blocks in poll() on the
///                  CAN socket and the timerfd together: SYNC frames (read by
///                  pb_app_poll) drive motion ticks, and the timer keeps the
///                  housekeeping clock of pb_app_tick (app.h C1) running.
///
/// No Linux headers here; no heap, no globals.
#ifndef PARABLEND_TICK_TIMERFD_H
#define PARABLEND_TICK_TIMERFD_H

#include <stdint.h>

/// Late wake-ups logged with their time (the first).
#define PB_TICK_MISS_LOG 4096u

typedef struct pb_tick {
    int fd;                 ///< the timerfd, -1 when closed
    uint32_t rate_hz;
    uint64_t period_ns;
    uint64_t next_ns;       ///< CLOCK_MONOTONIC deadline of the next expiration
    uint64_t ticks;         ///< expirations seen since pb_tick_open/set_rate
    uint64_t waits;         ///< reads that returned expirations
    uint64_t misses;        ///< expirations beyond one per read (deadline misses)
    uint64_t late_waits;    ///< reads that returned more than one expiration
    uint64_t worst_lat_ns;  ///< worst wake-up latency after the expected deadline
    uint64_t sum_lat_ns;    ///< for the mean latency
    uint64_t last_lat_ns;   ///< latency of the last wait that returned expirations
    uint64_t last_wake_ns;  ///< CLOCK_MONOTONIC when that wait read them (a clock for the rest of the wake-up)
    /// CLOCK_MONOTONIC ms of the first missed deadline of each late wake-up
    /// (the first PB_TICK_MISS_LOG): two loops in one run compare them.
    uint32_t miss_ms[PB_TICK_MISS_LOG];
    uint32_t miss_logged;
} pb_tick_t;

/// Prints "LABEL N: t1 t2 ..." (the logged miss_ms) on f, one line.
void pb_tick_print_misses(const pb_tick_t *t, const char *label, void *file);

/// Starts a periodic timer at rate_hz (1..1e6), first deadline one period
/// from now. 0, or a negative errno.
int pb_tick_open(pb_tick_t *t, uint32_t rate_hz);

/// Re-arms the timer at a new rate and resets the statistics. 0 or -errno.
int pb_tick_set_rate(pb_tick_t *t, uint32_t rate_hz);

void pb_tick_close(pb_tick_t *t);

/// Timer mode: blocks until at least one expiration. Returns the number of
/// expirations (>= 1), or a negative errno (-EINTR when a signal came).
int64_t pb_tick_wait(pb_tick_t *t);

/// Lockstep mode: blocks in poll() until can_fd is readable, the timer
/// expired or timeout_ms passed (-1: no timeout). *rx_ready is set to 1 when
/// can_fd is readable. Returns the timer's expirations (0 or more, counted
/// as in pb_tick_wait), or a negative errno (-EINTR on a signal).
int64_t pb_tick_wait_fd(pb_tick_t *t, int can_fd, int timeout_ms, int *rx_ready);

#endif
