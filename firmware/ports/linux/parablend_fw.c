/// parablend-fw: the CAN device application (parablend/app.h) on Linux
/// SocketCAN, for vcan tests and PC-based controllers.
///
///   parablend-fw --channel vcan0 [--lockstep] [--base 0x100] [--rate HZ]
///
/// Timer loop (default): a timerfd at the servo rate. The tick and the
/// planning context (app.h C17) share this thread, tick first: each wake-up
/// gives pb_app_timing its missed deadlines and latency, then, per
/// expiration (a late wake-up catches up), pb_app_tick (the setpoints go
/// out, one sendmmsg() for the tick's frames: port.h can_flush) and
/// pb_app_plan (the next segment, in the time after the tick's frames);
/// then pb_app_poll (frames, pushes, plans). So no frame and no plan ever
/// runs between a wake-up and its setpoints. One poll() waits on the timer
/// and the CAN socket: a tick that finds no frame in the socket reads none
/// (no recvmmsg() to learn it), and a frame that comes between two ticks
/// wakes the loop for pb_app_poll alone, in the planning context. A tick
/// then costs the system calls of the bare timerfd loop
/// (tests/integration/tick_loop.c: poll, read, clock_gettime) and one
/// sendmmsg() (inside User-Mode Linux ~55 us each, docs/vcan.md).
/// Lockstep loop (--lockstep): the same poll(), with a 100 ms timeout; a
/// readable socket alone means pb_app_poll (SYNC frames tick the motion
/// there, app.h C1), a timer expiration the same ticks as above
/// (housekeeping: STATUS/PROGRESS periods, retries; its timing counts only
/// for a TIMER stream), then the poll.
/// Either loop serves both StartModes; they differ in which wakes it.
///
/// Without --rate the timer follows the committed RateHz (1000 Hz before a
/// COMMIT). Stops on SIGINT/SIGTERM, printing the timing statistics on stderr.
/// No heap.
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "parablend/app.h"
#include "port_socketcan.h"
#include "tick_timerfd.h"

static volatile sig_atomic_t g_stop;

/* The poll's time budget (app.h C17, the time after the tick's frames): the
 * port's can_recv says "no frame" once the next deadline is near, so a burst
 * is read over several wake-ups instead of running into the next tick. The
 * frames wait in the socket meanwhile. At least FW_POLL_MIN_FRAMES a poll
 * are read whatever the time (a late wake-up must not starve the frames:
 * HEARTBEATs would time out), more than a 1 Mbit/s bus brings in a period. */
#define FW_POLL_MIN_FRAMES 16u

typedef struct {
    pb_sc_t *sc;
    int (*recv)(void *ctx, uint32_t *id, uint8_t data[8], uint8_t *len);
    uint64_t until_ns;   /* CLOCK_MONOTONIC; 0: no budget (lockstep) */
    int rx_ready;        /* the wake-up's poll() found the socket readable */
    uint64_t wake_ns;    /* CLOCK_MONOTONIC of this wake-up, for now_us */
    unsigned min_left;   /* frames still read whatever the time */
} fw_budget_t;

static uint64_t mono_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static int budget_recv(void *ctx, uint32_t *id, uint8_t data[8], uint8_t *len)
{
    fw_budget_t *b = (fw_budget_t *)ctx;
    /* Nothing in the socket when this wake-up's poll() looked, and nothing
     * left of the last batch: no recvmmsg() to learn it (inside User-Mode
     * Linux a system call costs ~55 us, docs/vcan.md). A frame that came
     * since is read at the next wake-up, which it causes itself. */
    if (!b->rx_ready && !pb_sc_rx_buffered(b->sc)) {
        return 0;
    }
    if (b->min_left > 0u) {
        b->min_left--;
    } else if (b->until_ns != 0u && mono_now_ns() >= b->until_ns) {
        return 0;
    }
    return b->recv(b->sc, id, data, len);
}

static int budget_send(void *ctx, uint32_t id, const uint8_t *data, uint8_t len);
static int (*g_send)(void *ctx, uint32_t id, const uint8_t *data, uint8_t len);
static int budget_send(void *ctx, uint32_t id, const uint8_t *data, uint8_t len)
{
    return g_send(((fw_budget_t *)ctx)->sc, id, data, len);
}

static int (*g_flush)(void *ctx);
static int budget_flush(void *ctx)
{
    return g_flush(((fw_budget_t *)ctx)->sc);
}

/* The app reads the clock only in pb_app_poll (the heartbeat, C9), after
 * the wake-up's ticks: the time the timer was read then, older by that
 * work (well under a period), spares a clock_gettime() per tick, which
 * inside User-Mode Linux is a system call. */
static uint32_t budget_now(void *ctx)
{
    return (uint32_t)(((fw_budget_t *)ctx)->wake_ns / 1000u);
}

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static const char *state_name(int s)
{
    static const char *const names[] = {"IDLE", "CONFIGURED", "READY", "RUNNING",
                                        "STOPPING", "FINISHED", "FAULTED"};
    return (s >= 0 && s < 7) ? names[s] : "?";
}

static int usage(void)
{
    fprintf(stderr, "usage: parablend-fw --channel IFACE [--lockstep] [--base 0x100] [--rate HZ]\n");
    return 2;
}

static int parse_u32(const char *s, unsigned long lo, unsigned long hi, uint32_t *out)
{
    char *end = NULL;
    errno = 0;
    unsigned long v = strtoul(s, &end, 0);
    if (errno != 0 || end == s || *end != '\0' || v < lo || v > hi) return -1;
    *out = (uint32_t)v;
    return 0;
}

int main(int argc, char **argv)
{
    const char *channel = NULL;
    int lockstep = 0;
    uint32_t base = 0x100u, rate = 0u;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--lockstep") == 0) {
            lockstep = 1;
        } else if (strcmp(a, "--channel") == 0 && i + 1 < argc) {
            channel = argv[++i];
        } else if (strcmp(a, "--base") == 0 && i + 1 < argc) {
            if (parse_u32(argv[++i], 0u, 0x7FFu, &base) != 0 || !pb_proto_base_ok(base)) {
                fprintf(stderr, "parablend-fw: bad --base '%s' (a multiple of 0x10 in 0x010..0x6F0, not 0x080)\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--rate") == 0 && i + 1 < argc) {
            /* RateHz's range is the DBC's (parablend_can.h), as for CONFIG */
            if (parse_u32(argv[++i], 1u, 0xFFFFFFFFul, &rate) != 0 || !parablend_can_config_rate_hz_is_in_range(rate)) {
                fprintf(stderr, "parablend-fw: bad --rate '%s' (50..20000 Hz)\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage();
            return 0;
        } else {
            return usage();
        }
    }
    if (channel == NULL) return usage();

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0; /* no SA_RESTART: poll()/read() return EINTR */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    static pb_sc_t sc;
    static pb_app_t app;
    static pb_tick_t tk;
    pb_port_t port;

    int rc = pb_sc_open(&sc, channel, base);
    if (rc == -ENODEV) {
        fprintf(stderr, "parablend-fw: %s: no such CAN interface\n", channel);
        return 1;
    }
    if (rc == -EAFNOSUPPORT) {
        fprintf(stderr, "parablend-fw: %s: no CAN support in this kernel (try tools/with-vcan.sh)\n", channel);
        return 1;
    }
    if (rc != 0) {
        fprintf(stderr, "parablend-fw: %s: %s\n", channel, strerror(-rc));
        return 1;
    }
    pb_sc_port(&sc, &port);
    static fw_budget_t budget;
    budget.sc = &sc;
    budget.recv = port.can_recv;
    g_send = port.can_send;
    g_flush = port.can_flush;
    port.ctx = &budget;
    port.can_recv = budget_recv;
    port.can_send = budget_send;
    port.can_flush = budget_flush;
    port.now_us = budget_now;
    if (pb_app_init(&app, &port, base) != PB_OK) {
        fprintf(stderr, "parablend-fw: pb_app_init failed (base 0x%03X)\n", (unsigned)base);
        pb_sc_close(&sc);
        return 1;
    }
    uint32_t cur_rate = rate != 0u ? rate : 1000u;
    rc = pb_tick_open(&tk, cur_rate);
    if (rc != 0) {
        fprintf(stderr, "parablend-fw: timerfd: %s\n", strerror(-rc));
        pb_sc_close(&sc);
        return 1;
    }
    fprintf(stderr, "parablend-fw: %s base 0x%03X, %s loop, %u Hz%s\n", channel, (unsigned)base,
            lockstep ? "lockstep" : "timer", (unsigned)cur_rate, rate != 0u ? "" : " (follows RateHz)");

    int state = pb_app_state(&app), exit_rc = 0;
    uint8_t link_down = 0u;
    uint32_t down_refusals0 = 0u;
    fprintf(stderr, "parablend-fw: state %s\n", state_name(state));
    while (!g_stop) {
        int64_t n;
        int rx = 1;
        /* Both loops wait on the timer and the socket in one poll(), so a
         * tick that brings no frame reads none; in timer mode a frame that
         * comes between two ticks is handled there, in the planning context. */
        n = pb_tick_wait_fd(&tk, sc.fd, lockstep ? 100 : -1, &rx);
        if (n == -EINTR) continue;
        if (n < 0) {
            fprintf(stderr, "parablend-fw: wait: %s\n", strerror((int)-n));
            exit_rc = 1;
            break;
        }
        if (n > 0) {
            const uint64_t lat_us = tk.last_lat_ns / 1000u;
            const uint32_t n32 = n > UINT32_MAX ? UINT32_MAX : (uint32_t)n;
            pb_app_timing(&app, n32 - 1u, lat_us > UINT32_MAX ? UINT32_MAX : (uint32_t)lat_us);
            for (uint32_t i = 0; i < n32; i++) {
                (void)pb_app_tick(&app); /* the tick context: setpoints out first */
                (void)pb_app_plan(&app); /* then the planning context */
            }
        }
        if (n > 0 || rx) {
            /* In timer mode the poll ends a fifth of a period before the
             * next deadline at the latest. */
            budget.until_ns = lockstep ? 0u : tk.next_ns - tk.period_ns / 5u;
            budget.min_left = FW_POLL_MIN_FRAMES;
            budget.rx_ready = rx;
            budget.wake_ns = n > 0 ? tk.last_wake_ns : mono_now_ns();
            pb_app_poll(&app);
        }

        /* Bus faults the port hid from the app as transient (port.h): say
         * when the link goes down and comes back. */
        if (sc.link_down != link_down) {
            link_down = sc.link_down;
            if (link_down) {
                down_refusals0 = sc.tx_down;
                fprintf(stderr, "parablend-fw: %s: link down (sends refused, the motion runs on)\n", channel);
            } else {
                fprintf(stderr, "parablend-fw: %s: link up again, %u sends refused while down; %u ticks "
                        "lost since START\n", channel, (unsigned)(sc.tx_down - down_refusals0),
                        (unsigned)pb_app_lost_ticks(&app));
            }
        }
        if (pb_app_state(&app) != state) {
            state = pb_app_state(&app);
            fprintf(stderr, "parablend-fw: state %s%s, fault code %u\n", state_name(state),
                    pb_app_is_lockstep(&app) ? " (lockstep)" : "", (unsigned)pb_app_fault_code(&app));
        }
        /* Follow the committed RateHz (CONFIG is refused while moving). */
        if (rate == 0u && pb_app_rate_hz(&app) != cur_rate) {
            rc = pb_tick_set_rate(&tk, pb_app_rate_hz(&app));
            if (rc != 0) {
                fprintf(stderr, "parablend-fw: timerfd: %s\n", strerror(-rc));
                exit_rc = 1;
                break;
            }
            cur_rate = pb_app_rate_hz(&app);
            fprintf(stderr, "parablend-fw: timer now %u Hz\n", (unsigned)cur_rate);
        }
    }

    fprintf(stderr,
            "parablend-fw: stopped: state %s, %llu timer ticks at %u Hz, %llu missed in %llu late "
            "wake-ups, worst latency %.1f us, mean %.1f us\n",
            state_name(pb_app_state(&app)), (unsigned long long)tk.ticks, (unsigned)cur_rate,
            (unsigned long long)tk.misses, (unsigned long long)tk.late_waits,
            (double)tk.worst_lat_ns / 1000.0,
            tk.waits != 0u ? (double)tk.sum_lat_ns / 1000.0 / (double)tk.waits : 0.0);
    fprintf(stderr,
            "parablend-fw: bus: %u sends refused for a full TX queue, %u for a down link in %u "
            "outage(s), %u link-down reports on receive, %u bus-off, %u other send / %u receive "
            "errors; %u ticks lost (setpoints never sent) in the last stream, LateTicks %u\n",
            (unsigned)sc.tx_busy, (unsigned)sc.tx_down, (unsigned)sc.link_downs, (unsigned)sc.rx_down,
            (unsigned)sc.bus_off, (unsigned)sc.tx_errors, (unsigned)sc.rx_errors, (unsigned)pb_app_lost_ticks(&app),
            (unsigned)pb_app_late_ticks(&app));
    pb_tick_print_misses(&tk, "parablend-fw: late wake-ups at CLOCK_MONOTONIC ms", stderr);
    pb_tick_close(&tk);
    pb_sc_close(&sc);
    return exit_rc;
}
