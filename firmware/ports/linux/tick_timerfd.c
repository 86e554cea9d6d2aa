/// parablend Linux tick source (see tick_timerfd.h).
#define _POSIX_C_SOURCE 200809L

#include "tick_timerfd.h"

#include <stdio.h>

#include <errno.h>
#include <poll.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <sys/timerfd.h>

static uint64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static struct timespec to_ts(uint64_t ns)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(ns / 1000000000u);
    ts.tv_nsec = (long)(ns % 1000000000u);
    return ts;
}

int pb_tick_set_rate(pb_tick_t *t, uint32_t rate_hz)
{
    if (t == NULL || t->fd < 0 || rate_hz == 0u || rate_hz > 1000000u) return -EINVAL;
    uint64_t period = 1000000000u / rate_hz;
    uint64_t first = mono_ns() + period;
    struct itimerspec its;
    its.it_interval = to_ts(period);
    its.it_value = to_ts(first);
    if (timerfd_settime(t->fd, TFD_TIMER_ABSTIME, &its, NULL) < 0) return -errno;
    t->rate_hz = rate_hz;
    t->period_ns = period;
    t->next_ns = first;
    t->ticks = t->waits = t->misses = t->late_waits = 0u;
    t->worst_lat_ns = t->sum_lat_ns = t->last_lat_ns = 0u;
    return 0;
}

int pb_tick_open(pb_tick_t *t, uint32_t rate_hz)
{
    if (t == NULL) return -EINVAL;
    memset(t, 0, sizeof *t);
    t->fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    if (t->fd < 0) return -errno;
    int rc = pb_tick_set_rate(t, rate_hz);
    if (rc != 0) pb_tick_close(t);
    return rc;
}

void pb_tick_close(pb_tick_t *t)
{
    if (t != NULL && t->fd >= 0) {
        close(t->fd);
        t->fd = -1;
    }
}

/* Reads the expirations (non-blocking fd) and updates the statistics. */
static int64_t take(pb_tick_t *t)
{
    uint64_t n = 0;
    ssize_t r = read(t->fd, &n, sizeof n);
    uint64_t now = mono_ns();
    if (r < 0) return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -errno;
    if (r != (ssize_t)sizeof n || n == 0u) return 0;
    /* The latest of the n expirations was due at next + (n - 1) * period. */
    uint64_t due = t->next_ns + (n - 1u) * t->period_ns;
    uint64_t lat = now > due ? now - due : 0u;
    t->last_lat_ns = lat;  /* per wake-up, for the app's TIMING frame */
    t->last_wake_ns = now;
    if (lat > t->worst_lat_ns) t->worst_lat_ns = lat;
    t->sum_lat_ns += lat;
    t->next_ns = due + t->period_ns;
    t->ticks += n;
    t->waits++;
    if (n > 1u) {
        t->misses += n - 1u;
        t->late_waits++;
        if (t->miss_logged < PB_TICK_MISS_LOG) {
            /* deadline of the first of the n: the one that got no wake-up */
            t->miss_ms[t->miss_logged++] = (uint32_t)((due - (n - 1u) * t->period_ns) / 1000000u);
        }
    }
    return n > (uint64_t)INT64_MAX ? INT64_MAX : (int64_t)n;
}

int64_t pb_tick_wait(pb_tick_t *t)
{
    if (t == NULL || t->fd < 0) return -EINVAL;
    for (;;) {
        struct pollfd p;
        p.fd = t->fd;
        p.events = POLLIN;
        p.revents = 0;
        if (poll(&p, 1, -1) < 0) return -errno;
        int64_t n = take(t);
        if (n != 0) return n;
    }
}

int64_t pb_tick_wait_fd(pb_tick_t *t, int can_fd, int timeout_ms, int *rx_ready)
{
    if (t == NULL || t->fd < 0 || rx_ready == NULL) return -EINVAL;
    struct pollfd p[2];
    p[0].fd = can_fd;
    p[0].events = POLLIN;
    p[0].revents = 0;
    p[1].fd = t->fd;
    p[1].events = POLLIN;
    p[1].revents = 0;
    *rx_ready = 0;
    int r = poll(p, 2, timeout_ms);
    if (r < 0) return -errno;
    if ((p[0].revents & (POLLIN | POLLERR | POLLHUP)) != 0) *rx_ready = 1;
    if ((p[1].revents & POLLIN) != 0) return take(t);
    return 0;
}

void pb_tick_print_misses(const pb_tick_t *t, const char *label, void *file)
{
    FILE *f = (FILE *)file;
    fprintf(f, "%s %u:", label, (unsigned)t->miss_logged);
    for (uint32_t i = 0; i < t->miss_logged; i++) {
        fprintf(f, " %u", (unsigned)t->miss_ms[i]);
    }
    fprintf(f, "\n");
}
