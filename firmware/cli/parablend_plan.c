/// parablend-plan: plans a waypoint CSV with the firmware core and prints one
/// CSV row per servo tick. Host tool; like the core it uses no heap.
///
///   parablend-plan [--vmax V[,V..]] [--amax A[,..]] [--jmax J[,..]] [--ratio R]
///                  [--rate HZ] [--min-ramp-ticks N] [-o OUT.csv] WAYPOINTS.csv
///
/// Input: header with columns q1..qN (N = PB_JOINTS) and an optional column
/// "speed" (deg/s, empty = none); one row per waypoint, the first is the start.
/// Output: t,q1..qN,v1..vN,a1..aN from t = 0 to the tick the last waypoint is
/// reached at rest. Any error: one line on stderr naming the problem, exit
/// status 1 (2 for usage), and no output at all: the whole input is checked
/// and planned once before anything is written.
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "parablend/planner.h"

#define LINE_MAX_CHARS 4096
#define MAX_COLS 64

static const char *g_prog = "parablend-plan";

typedef struct {
    int col_q[PB_JOINTS]; /* column index of q1..qN */
    int col_speed;        /* -1 when absent */
    int ncols;
} layout_t;

static void fail(const char *fmt, const char *a, const char *b)
{
    fprintf(stderr, "%s: ", g_prog);
    fprintf(stderr, fmt, a, b);
    fputc('\n', stderr);
}

/// Splits line in place at commas; trims blanks and the line end.
static int split(char *line, char **cols)
{
    int n = 0;
    char *s = line;
    size_t len = strlen(s);
    while (len > 0 && (s[len - 1] == '\n' || s[len - 1] == '\r')) {
        s[--len] = '\0';
    }
    for (;;) {
        char *comma = strchr(s, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        while (*s == ' ' || *s == '\t') {
            s++;
        }
        char *e = s + strlen(s);
        while (e > s && (e[-1] == ' ' || e[-1] == '\t')) {
            *--e = '\0';
        }
        if (n >= MAX_COLS) {
            return -1;
        }
        cols[n++] = s;
        if (comma == NULL) {
            return n;
        }
        s = comma + 1;
    }
}

static int parse_real(const char *s, double *out)
{
    char *end = NULL;
    if (*s == '\0') {
        return -1;
    }
    errno = 0;
    const double v = strtod(s, &end);
    if (errno != 0 || end == s || *end != '\0' || !isfinite(v)) {
        return -1;
    }
    *out = v;
    return 0;
}

/// Parses "V" or "V1,V2,..,VN" into n values.
static int parse_list(const char *opt, const char *arg, pb_real_t *vals)
{
    char buf[512];
    char *cols[MAX_COLS];
    if (strlen(arg) >= sizeof buf) {
        fail("%s: value too long", opt, "");
        return -1;
    }
    strcpy(buf, arg);
    const int n = split(buf, cols);
    if (n != 1 && n != PB_JOINTS) {
        char want[32];
        snprintf(want, sizeof want, "1 or %d values", PB_JOINTS);
        fail("%s: expected %s", opt, want);
        return -1;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        double v;
        const char *txt = cols[n == 1 ? 0 : j];
        if (parse_real(txt, &v) != 0) {
            fail("%s: not a number: '%s'", opt, txt);
            return -1;
        }
        vals[j] = (pb_real_t)v;
    }
    return 0;
}

static int parse_header(char *line, layout_t *lay, const char *path)
{
    char *cols[MAX_COLS];
    const int n = split(line, cols);
    if (n < 0) {
        fail("%s: too many columns in the header%s", path, "");
        return -1;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        lay->col_q[j] = -1;
    }
    lay->col_speed = -1;
    lay->ncols = n;
    for (int c = 0; c < n; c++) {
        const char *name = cols[c];
        if (strcmp(name, "speed") == 0) {
            lay->col_speed = c;
            continue;
        }
        int matched = 0;
        for (int j = 0; j < PB_JOINTS; j++) {
            char want[8];
            snprintf(want, sizeof want, "q%d", j + 1);
            if (strcmp(name, want) == 0) {
                if (lay->col_q[j] >= 0) {
                    fail("%s: header: column '%s' appears twice", path, name);
                    return -1;
                }
                lay->col_q[j] = c;
                matched = 1;
            }
        }
        if (!matched) {
            fail("%s: header: unknown column '%s'", path, name);
            return -1;
        }
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        if (lay->col_q[j] < 0) {
            char want[8];
            snprintf(want, sizeof want, "q%d", j + 1);
            fail("%s: header: missing column '%s'", path, want);
            return -1;
        }
    }
    return 0;
}

/// Parses one data row. Returns 0, or -1 after printing the error.
static int parse_row(char *line, const layout_t *lay, const char *where, pb_waypoint_t *wp)
{
    char *cols[MAX_COLS];
    const int n = split(line, cols);
    if (n != lay->ncols) {
        char msg[64];
        snprintf(msg, sizeof msg, "%d fields, the header has %d", n, lay->ncols);
        fail("%s: %s", where, msg);
        return -1;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        double v;
        const char *txt = cols[lay->col_q[j]];
        if (parse_real(txt, &v) != 0) {
            fail("%s: not a number: '%s'", where, txt);
            return -1;
        }
        if (fabs(v) > 1e5) {
            fail("%s: position out of range (|q| <= 1e5 deg): '%s'", where, txt);
            return -1;
        }
        wp->q_deg[j] = (pb_real_t)v;
    }
    wp->speed_deg_s = PB_R(0.0);
    if (lay->col_speed >= 0 && cols[lay->col_speed][0] != '\0') {
        double v;
        const char *txt = cols[lay->col_speed];
        if (parse_real(txt, &v) != 0 || v <= 0.0) {
            fail("%s: speed must be a positive number or empty: '%s'", where, txt);
            return -1;
        }
        wp->speed_deg_s = (pb_real_t)v;
    }
    return 0;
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

static int tick_out(pb_planner_t *p, FILE *out, int *status)
{
    pb_setpoint_t sp;
    const int rc = pb_tick(p, &sp);
    if (rc < 0) {
        fail("planner: %s%s", err_name(rc), "");
        return -1;
    }
    *status = rc;
    if (out != NULL) {
        print_row(out, (double)sp.tick / (double)p->cfg.rate_hz, sp.q_deg, sp.v_deg_s,
                  sp.a_deg_s2);
    }
    return 0;
}

/// Reads the file and runs the whole plan; prints rows to out unless NULL.
static int run(const char *path, const pb_config_t *cfg, FILE *out)
{
    static pb_planner_t planner; /* static: the struct is large for a stack */
    char line[LINE_MAX_CHARS];
    char where[600];
    layout_t lay;
    FILE *in = fopen(path, "r");
    if (in == NULL) {
        fail("%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    int rc = -1;
    long lineno = 1;
    int started = 0;
    long pushed = 0;
    int status = PB_RUNNING;
    if (fgets(line, sizeof line, in) == NULL) {
        fail("%s: empty file (expected a header q1..q%s)", path, PB_JOINTS == 4 ? "4" : "N");
        goto done;
    }
    if (parse_header(line, &lay, path) != 0) {
        goto done;
    }
    while (fgets(line, sizeof line, in) != NULL) {
        lineno++;
        snprintf(where, sizeof where, "%s:%ld", path, lineno);
        if (strchr(line, '\n') == NULL && !feof(in)) {
            fail("%s: line longer than %s characters", where, "4095");
            goto done;
        }
        {
            const char *c = line;
            while (*c == ' ' || *c == '\t' || *c == '\r' || *c == '\n') {
                c++;
            }
            if (*c == '\0') {
                continue; /* blank line */
            }
        }
        pb_waypoint_t wp;
        if (parse_row(line, &lay, where, &wp) != 0) {
            goto done;
        }
        if (!started) {
            const int irc = pb_init(&planner, cfg, wp.q_deg);
            if (irc != PB_OK) {
                fail("%s: %s", where, err_name(irc));
                goto done;
            }
            if (out != NULL) {
                pb_real_t zero[PB_JOINTS] = {0};
                print_row(out, 0.0, wp.q_deg, zero, zero);
            }
            started = 1;
            continue;
        }
        while (pb_free_slots(&planner) == 0u) {
            if (tick_out(&planner, out, &status) != 0) {
                goto done;
            }
        }
        const int prc = pb_push(&planner, &wp);
        if (prc != PB_OK) {
            fail("%s: %s", where, err_name(prc));
            goto done;
        }
        pushed++;
    }
    if (ferror(in)) {
        fail("%s: read error: %s", path, strerror(errno));
        goto done;
    }
    if (!started) {
        fail("%s: no waypoints (the first row is the start)%s", path, "");
        goto done;
    }
    if (pb_end_stream(&planner) != PB_OK) {
        fail("%s: %s", path, "planner rejected the end of the stream");
        goto done;
    }
    /* Only a start row: the output is that row alone (t = 0). */
    while (pushed > 0 && status != PB_FINISHED) {
        if (tick_out(&planner, out, &status) != 0) {
            goto done;
        }
    }
    rc = 0;
done:
    fclose(in);
    return rc;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: %s [--vmax V[,V..]] [--amax A[,..]] [--jmax J[,..]] [--ratio R]\n"
            "       [--rate HZ] [--min-ramp-ticks N] [-o OUT.csv] WAYPOINTS.csv\n"
            "  limits are deg/s, deg/s^2, deg/s^3: one value for every joint or %d values;\n"
            "  defaults: vmax 10, amax 20, jmax 0 (none), ratio 0.8, rate 1000, min-ramp-ticks 4\n",
            g_prog, PB_JOINTS);
}

int main(int argc, char **argv)
{
    pb_config_t cfg;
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
                fail("option %s needs a value%s", a, "");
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
                if (parse_real(v, &x) != 0) { fail("--ratio: not a number: '%s'%s", v, ""); return 2; }
                cfg.ratio = (pb_real_t)x;
            } else if (strcmp(a, "--rate") == 0 || strcmp(a, "--min-ramp-ticks") == 0) {
                if (parse_real(v, &x) != 0 || x < 0.0 || x > 1e6 || floor(x) != x) {
                    fail("%s: not a whole number: '%s'", a, v);
                    return 2;
                }
                if (strcmp(a, "--rate") == 0) {
                    cfg.rate_hz = (uint32_t)x;
                } else {
                    cfg.min_ramp_ticks = (uint32_t)x;
                }
            } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
                out_path = v;
            } else {
                fail("unknown option %s%s", a, "");
                usage(stderr);
                return 2;
            }
        } else if (path == NULL) {
            path = a;
        } else {
            fail("more than one input file: '%s'%s", a, "");
            return 2;
        }
    }
    if (path == NULL) {
        usage(stderr);
        return 2;
    }
    const int crc = pb_config_check(&cfg);
    if (crc != PB_OK) {
        fail("invalid limits: need vmax > 0, amax > 0, jmax >= 0, 0 <= ratio <= 0.99, "
             "rate 50..20000 Hz, min-ramp-ticks <= 1000%s%s", "", "");
        return 2;
    }
    /* Dry run first, so that an error leaves no partial output. */
    if (run(path, &cfg, NULL) != 0) {
        return 1;
    }
    FILE *out = stdout;
    char tmp[1100];
    if (out_path != NULL) {
        snprintf(tmp, sizeof tmp, "%s.part", out_path);
        out = fopen(tmp, "w");
        if (out == NULL) {
            fail("%s: cannot write: %s", tmp, strerror(errno));
            return 1;
        }
    }
    fprintf(out, "t");
    for (int j = 0; j < PB_JOINTS; j++) fprintf(out, ",q%d", j + 1);
    for (int j = 0; j < PB_JOINTS; j++) fprintf(out, ",v%d", j + 1);
    for (int j = 0; j < PB_JOINTS; j++) fprintf(out, ",a%d", j + 1);
    fputc('\n', out);
    const int rc = run(path, &cfg, out);
    if (out_path != NULL) {
        if (fclose(out) != 0 || rc != 0 || rename(tmp, out_path) != 0) {
            remove(tmp);
            if (rc == 0) {
                fail("%s: cannot write: %s", out_path, strerror(errno));
            }
            return 1;
        }
    } else if (fflush(stdout) != 0) {
        return 1;
    }
    return rc == 0 ? 0 : 1;
}
