/// tick-loop: the bare real-time loop, for comparison with parablend-fw's.
///
///   tick-loop RATE_HZ SECONDS
///
/// Waits on the same timerfd tick source as parablend-fw
/// (firmware/ports/linux/tick_timerfd.c) and does nothing else, then prints
/// one line: ticks, missed deadlines, late wake-ups, worst and mean latency.
/// The real-time test runs it beside the firmware: on a shared, noisy machine
/// the misses of this loop are what the machine itself costs, so the
/// firmware's misses are read against them rather than against zero.
#define _POSIX_C_SOURCE 200809L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tick_timerfd.h"

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: tick-loop RATE_HZ SECONDS\n");
        return 2;
    }
    const long rate = strtol(argv[1], NULL, 10);
    const long secs = strtol(argv[2], NULL, 10);
    if (rate < 1 || rate > 100000 || secs < 1 || secs > 3600) {
        fprintf(stderr, "tick-loop: RATE_HZ 1..100000, SECONDS 1..3600\n");
        return 2;
    }
    pb_tick_t t;
    int rc = pb_tick_open(&t, (uint32_t)rate);
    if (rc != 0) {
        fprintf(stderr, "tick-loop: timerfd: %s\n", strerror(-rc));
        return 1;
    }
    const uint64_t want = (uint64_t)rate * (uint64_t)secs;
    const uint64_t start_ms = t.next_ns / 1000000u;
    while (t.ticks < want) {
        const int64_t n = pb_tick_wait(&t);
        if (n < 0) {
            fprintf(stderr, "tick-loop: wait: %s\n", strerror((int)-n));
            pb_tick_close(&t);
            return 1;
        }
    }
    printf("tick-loop: %llu ticks at %ld Hz, %llu missed in %llu late wake-ups, worst latency %.1f us, mean %.1f us\n",
           (unsigned long long)t.ticks, rate, (unsigned long long)t.misses,
           (unsigned long long)t.late_waits, (double)t.worst_lat_ns / 1000.0,
           t.waits != 0u ? (double)t.sum_lat_ns / 1000.0 / (double)t.waits : 0.0);
    /* For the real-time test: when this loop ran, and its late wake-ups. */
    printf("tick-loop: window at CLOCK_MONOTONIC ms: %llu %llu\n", (unsigned long long)start_ms,
           (unsigned long long)(t.next_ns / 1000000u));
    pb_tick_print_misses(&t, "tick-loop: late wake-ups at CLOCK_MONOTONIC ms", stdout);
    pb_tick_close(&t);
    return 0;
}
