/// parablend-plan: plans a waypoint CSV with the firmware core and prints one
/// CSV row per servo tick. Host tool (csv_in.h reads, out_file.h writes, this
/// file plans); like the core it uses no heap (tools/check-no-heap.sh).
///
///   parablend-plan [--vmax V[,V..]] [--amax A[,..]] [--jmax J[,..]] [--ratio R]
///                  [--rate HZ] [--min-ramp-ticks N] [-o OUT.csv] WAYPOINTS.csv
///                  [--starve-at K[,K..]] [--stop-at TICK | --quick-stop-at TICK]
///                  [--ticks-after-end N]
///
/// Input (docs/csv.md): header with columns q1..qN (N = PB_JOINTS) and an
/// optional column "speed" (deg/s, empty = none); one row per waypoint, the
/// first is the start; "-" is stdin. It is read once, whole, into a temporary
/// file of parsed rows before anything is planned. Output: t,q1..qN,v1..vN,a1..aN from t = 0 to the tick the last
/// waypoint is reached at rest. Any error: one line on stderr naming the
/// problem, exit status 1 (2 for usage and limits), and no output: a regular
/// -o file is written through a temporary file renamed at the end; stdout, a
/// FIFO or a device cannot be taken back, so the plan runs once without
/// output first.
///
/// Test events (host/tests/test_stop_oracle.py drives the core with them):
/// --starve-at K: once waypoint row K (1 = the first after the start) is
/// pushed, push nothing more until pb_tick() reports PB_STARVED (R5: the
/// planner rests on waypoint K), then go on; --stop-at / --quick-stop-at
/// TICK: pb_stop() / pb_quick_stop() right after tick TICK, no waypoint
/// pushed after it; --ticks-after-end N: N more ticks once PB_FINISHED.
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "csv_in.h"
#include "out_file.h"
#include "parablend/planner.h"

#define MAX_LIST 64

/// The test events of the options above; 0 = none.
typedef struct {
    uint8_t starve[MAX_LIST]; ///< starve[k]: starve after row k (k < MAX_LIST)
    uint32_t stop_tick;       ///< pb_stop() after this tick
    uint32_t quick_tick;      ///< pb_quick_stop() after this tick
    uint32_t after_end;       ///< ticks to print after PB_FINISHED
    int stopped;              ///< a stop was called: push nothing more
} events_t;

static const char *g_prog = "parablend-plan";

void cli_fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "%s: ", g_prog);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/// Parses "V" or "V1,V2,..,VN" into n values.
static int parse_list(const char *opt, const char *arg, pb_real_t *vals)
{
    char buf[512];
    char *cols[MAX_LIST];
    if (strlen(arg) >= sizeof buf) {
        cli_fail("%s: value too long", opt);
        return -1;
    }
    strcpy(buf, arg);
    const int n = csv_split(buf, cols, MAX_LIST);
    if (n != 1 && n != PB_JOINTS) {
        cli_fail("%s: expected 1 or %d values", opt, PB_JOINTS);
        return -1;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        double v;
        const char *txt = cols[n == 1 ? 0 : j];
        if (csv_number(txt, &v) != 0) {
            cli_fail("%s: not a number: '%s'", opt, txt);
            return -1;
        }
        vals[j] = (pb_real_t)v;
    }
    return 0;
}

/// One option value, blanks around it dropped (as parse_list and the
/// reference do): 0 and *x, or -1.
static int parse_one(const char *arg, double *x)
{
    char buf[512];
    char *col[1];
    if (strlen(arg) >= sizeof buf) {
        return -1;
    }
    strcpy(buf, arg);
    return csv_split(buf, col, 1) == 1 ? csv_number(col[0], x) : -1;
}

/// --starve-at K[,K..]: each K a whole number in 1 .. MAX_LIST - 1.
static int parse_starve(const char *arg, uint8_t starve[MAX_LIST])
{
    char buf[512];
    char *cols[MAX_LIST];
    if (strlen(arg) >= sizeof buf) {
        cli_fail("--starve-at: value too long");
        return -1;
    }
    strcpy(buf, arg);
    const int n = csv_split(buf, cols, MAX_LIST);
    for (int i = 0; i < n; i++) {
        double k;
        if (csv_number(cols[i], &k) != 0 || k < 1.0 || k >= (double)MAX_LIST || floor(k) != k) {
            cli_fail("--starve-at: not a waypoint row 1..%d: '%s'", MAX_LIST - 1, cols[i]);
            return -1;
        }
        starve[(int)k] = 1u;
    }
    return n > 0 ? 0 : -1;
}

static void print_row(FILE *out, double t, const pb_real_t *q, const pb_real_t *v,
                      const pb_real_t *a)
{
    fprintf(out, "%.9f", t);
    for (int j = 0; j < PB_JOINTS; j++) {
        fprintf(out, ",%.17g", (double)q[j]);
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        fprintf(out, ",%.17g", (double)v[j]);
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        fprintf(out, ",%.17g", (double)a[j]);
    }
    fputc('\n', out);
}

static const char *err_name(int rc)
{
    switch (rc) {
    case PB_ERR_ARG: return "invalid argument";
    case PB_ERR_CONFIG: return "invalid configuration";
    case PB_ERR_FULL: return "waypoint ring full";
    case PB_ERR_STATE: return "call not allowed in this state";
    case PB_ERR_RANGE: return "segment too long (more than 2^31 ticks)";
    default: return "internal planner error";
    }
}

static int tick_out(pb_planner_t *p, out_file_t *out, events_t *ev, int *status)
{
    pb_setpoint_t sp;
    const int rc = pb_step(p, &sp);
    if (rc < 0) {
        cli_fail("planner: %s", err_name(rc));
        return -1;
    }
    *status = rc;
    if (sp.tick == ev->stop_tick || sp.tick == ev->quick_tick) {
        const int src = sp.tick == ev->stop_tick ? pb_stop(p) : pb_quick_stop(p);
        if (src != PB_OK) {
            cli_fail("planner: stop at tick %lu: %s", (unsigned long)sp.tick, err_name(src));
            return -1;
        }
        ev->stopped = 1;
    }
    if (out != NULL) {
        print_row(out->f, (double)sp.tick / (double)p->cfg.rate_hz, sp.q_deg, sp.v_deg_s,
                  sp.a_deg_s2);
        if (out_failed(out)) {
            return -1; /* out_close names it; a full disk stops the plan at once */
        }
    }
    return 0;
}

static void print_header(FILE *f)
{
    fprintf(f, "t");
    for (int j = 0; j < PB_JOINTS; j++) fprintf(f, ",q%d", j + 1);
    for (int j = 0; j < PB_JOINTS; j++) fprintf(f, ",v%d", j + 1);
    for (int j = 0; j < PB_JOINTS; j++) fprintf(f, ",a%d", j + 1);
    fputc('\n', f);
}

/// Plans the waypoints read (the first row is the start) and writes every
/// tick to out, or only plans when out is NULL (the check run). 0 or -1
/// after the error line; a failed write is left to out_close to name.
static int plan_all(csv_rows_t *rows, const char *path, const pb_config_t *cfg, events_t ev,
                    out_file_t *out)
{
    static pb_planner_t planner; /* static: the struct is large for a stack */
    int status = PB_RUNNING;
    csv_row_t row;
    if (csv_first(rows, &row) != 0) {
        return -1;
    }
    const int irc = pb_init(&planner, cfg, row.wp.q_deg);
    if (irc != PB_OK) {
        cli_fail("%s:%ld: %s", path, row.lineno, err_name(irc));
        return -1;
    }
    if (out != NULL) {
        const pb_real_t zero[PB_JOINTS] = {0};
        print_header(out->f);
        print_row(out->f, 0.0, row.wp.q_deg, zero, zero);
    }
    for (size_t k = 1; k < rows->n && !ev.stopped; k++) {
        if (csv_next(rows, &row) != 0) {
            return -1;
        }
        while (pb_free_slots(&planner) == 0u && !ev.stopped) {
            if (tick_out(&planner, out, &ev, &status) != 0) {
                return -1;
            }
        }
        if (ev.stopped) {
            break;
        }
        const int prc = pb_push(&planner, &row.wp);
        if (prc != PB_OK) {
            cli_fail("%s:%ld: %s", path, row.lineno, err_name(prc));
            return -1;
        }
        status = PB_RUNNING;
        while (k < MAX_LIST && ev.starve[k] && status != PB_STARVED && status != PB_FINISHED) {
            if (tick_out(&planner, out, &ev, &status) != 0) {
                return -1;
            }
        }
    }
    const int erc = ev.stopped ? PB_OK : pb_end_stream(&planner);
    if (erc != PB_OK) { /* the last segment, to rest, would be too long */
        cli_fail("%s:%ld: %s", path, row.lineno, err_name(erc));
        return -1;
    }
    /* Only a start row: the output is that row alone (t = 0). */
    uint32_t after = rows->n > 1u ? ev.after_end : 0u;
    while (rows->n > 1u && (status != PB_FINISHED || after-- > 0u)) {
        if (tick_out(&planner, out, &ev, &status) != 0) {
            return -1;
        }
    }
    return 0;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: %s [--vmax V[,V..]] [--amax A[,..]] [--jmax J[,..]] [--ratio R]\n"
            "       [--rate HZ] [--min-ramp-ticks N] [-o OUT.csv] WAYPOINTS.csv\n"
            "       [--starve-at K[,K..]] [--stop-at TICK | --quick-stop-at TICK] [--ticks-after-end N]\n"
            "  limits are deg/s, deg/s^2, deg/s^3: one value for every joint or %d values;\n"
            "  defaults: vmax 10, amax 20, jmax 0 (none), ratio 0.8, rate 1000, min-ramp-ticks 4\n",
            g_prog, PB_JOINTS);
}

int main(int argc, char **argv)
{
    pb_config_t cfg;
    events_t ev;
    memset(&ev, 0, sizeof ev);
    const char *path = NULL;
    const char *out_path = NULL;
    pb_config_default(&cfg);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const int has_val = (i + 1 < argc);
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            return 0;
        }
        if (a[0] == '-' && a[1] != '\0' && strcmp(a, "-") != 0) {
            if (!has_val) {
                cli_fail("option %s needs a value", a);
                return 2;
            }
            const char *v = argv[++i];
            double x;
            if (strcmp(a, "--vmax") == 0) {
                if (parse_list(a, v, cfg.vmax_deg_s) != 0) return 2;
            } else if (strcmp(a, "--amax") == 0) {
                if (parse_list(a, v, cfg.amax_deg_s2) != 0) return 2;
            } else if (strcmp(a, "--jmax") == 0) {
                if (parse_list(a, v, cfg.jmax_deg_s3) != 0) return 2;
            } else if (strcmp(a, "--ratio") == 0) {
                if (parse_one(v, &x) != 0) { cli_fail("--ratio: not a number: '%s'", v); return 2; }
                cfg.ratio = (pb_real_t)x;
            } else if (strcmp(a, "--starve-at") == 0) {
                if (parse_starve(v, ev.starve) != 0) return 2;
            } else if (strcmp(a, "--rate") == 0 || strcmp(a, "--min-ramp-ticks") == 0 ||
                       strcmp(a, "--stop-at") == 0 || strcmp(a, "--quick-stop-at") == 0 ||
                       strcmp(a, "--ticks-after-end") == 0) {
                if (parse_one(v, &x) != 0 || x < 0.0 || x > 1e9 || floor(x) != x) {
                    cli_fail("%s: not a whole number: '%s'", a, v);
                    return 2;
                }
                if (strcmp(a, "--rate") == 0) {
                    cfg.rate_hz = (uint32_t)x;
                } else if (strcmp(a, "--min-ramp-ticks") == 0) {
                    cfg.min_ramp_ticks = (uint32_t)x;
                } else if (strcmp(a, "--stop-at") == 0) {
                    ev.stop_tick = (uint32_t)x;
                } else if (strcmp(a, "--quick-stop-at") == 0) {
                    ev.quick_tick = (uint32_t)x;
                } else {
                    ev.after_end = (uint32_t)x;
                }
            } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
                out_path = v;
            } else {
                cli_fail("unknown option %s", a);
                usage(stderr);
                return 2;
            }
        } else if (path == NULL) {
            path = a;
        } else {
            cli_fail("more than one input file: '%s'", a);
            return 2;
        }
    }
    if (path == NULL) {
        usage(stderr);
        return 2;
    }
    if (ev.stop_tick != 0u && ev.quick_tick != 0u) {
        cli_fail("--stop-at and --quick-stop-at: one stop at most");
        return 2;
    }
    const int crc = pb_config_check(&cfg);
    if (crc != PB_OK) {
        cli_fail("invalid limits: need 1e-06 <= vmax <= 100000 deg/s, 1e-06 <= amax <= 1e+07 "
                 "deg/s^2, jmax = 0 (none) or >= 1e-06 deg/s^3, 0 <= ratio <= 0.99, "
                 "rate 50..20000 Hz, min-ramp-ticks <= 1000 (pb_config_check)");
        return 2;
    }
    csv_rows_t rows;
    if (csv_read(path, &rows) != 0) {
        return 1;
    }
    out_file_t out;
    int rc = out_resolve(&out, out_path);
    if (rc == 0 && !out.atomic) {
        rc = plan_all(&rows, path, &cfg, ev, NULL);
    }
    rc = rc == 0 ? out_open(&out) : rc;
    if (rc == 0) {
        rc = plan_all(&rows, path, &cfg, ev, &out);
        if (rc == 0 || out.err != 0) {
            rc = out_close(&out);
        }
    }
    out_abort(&out);
    csv_free(&rows);
    return rc == 0 ? 0 : 1;
}
