/// Test support: see pb_testutil.h.
#define _POSIX_C_SOURCE 200809L
#include "pb_testutil.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void violation(pbt_check_t *k, const char *fmt, ...)
{
    if (k->violations++ == 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(k->first, sizeof k->first, fmt, ap);
        va_end(ap);
    }
}

/* (L1) P_i inside a collinear run: P_{i+1} - P_i a positive multiple of
 * P_i - P_{i-1} within the build's tolerance, per coordinate, no joint
 * reversing (a joint that holds keeps holding). The checker's own test. */
static int inside_run(const pbt_case_t *c, int i)
{
    if (i < 1 || i + 1 >= c->n_wp) {
        return 0;
    }
    double dd = 0.0, ed = 0.0, qmax = 0.0;
    for (int j = 0; j < PB_JOINTS; j++) {
        const double d = (double)c->wp[i][j] - (double)c->wp[i - 1][j];
        const double e = (double)c->wp[i + 1][j] - (double)c->wp[i][j];
        dd += d * d;
        ed += e * d;
        for (int w = i - 1; w <= i + 1; w++) {
            qmax = fmax(qmax, fabs((double)c->wp[w][j]));
        }
    }
    if (!(dd > 0.0) || !(ed > 0.0)) {
        return 0;
    }
    const double tol = (double)PB_LEG_TOL_DEG((pb_real_t)qmax);
    for (int j = 0; j < PB_JOINTS; j++) {
        const double d = (double)c->wp[i][j] - (double)c->wp[i - 1][j];
        const double e = (double)c->wp[i + 1][j] - (double)c->wp[i][j];
        if (fabs(e - ed / dd * d) > tol || e * d < 0.0) {
            return 0;
        }
    }
    return 1;
}

/* A new segment starts at waypoint `from` (just reached). */
static void segment_start(pbt_check_t *k, const pb_real_t *q)
{
    for (int j = 0; j < PB_JOINTS; j++) {
        k->seg_lo[j] = k->seg_hi[j] = (double)q[j];
    }
    k->off_line = 0.0;
}

/* Distance of q from the line through waypoints a and b (a != b). */
static double line_dist(const pbt_case_t *c, int a, int b, const pb_real_t *q)
{
    double uu = 0.0, du = 0.0;
    for (int j = 0; j < PB_JOINTS; j++) {
        const double u = (double)c->wp[b][j] - (double)c->wp[a][j];
        uu += u * u;
        du += ((double)q[j] - (double)c->wp[a][j]) * u;
    }
    double worst = 0.0;
    for (int j = 0; j < PB_JOINTS; j++) {
        const double u = (double)c->wp[b][j] - (double)c->wp[a][j];
        worst = fmax(worst, fabs((double)q[j] - (double)c->wp[a][j] - du / uu * u));
    }
    return worst;
}

void pbt_check_init(pbt_check_t *k, const pbt_case_t *c)
{
    memset(k, 0, sizeof *k);
    k->c = c;
    k->next_wp = 1;
    k->prev.tick = 0;
    for (int j = 0; j < PB_JOINTS; j++) {
        k->prev.q_deg[j] = c->wp[0][j];
        k->prev.v_deg_s[j] = PB_R(0.0);
        k->prev.a_deg_s2[j] = PB_R(0.0);
    }
#ifdef PB_REAL_FLOAT
    k->tol_lim = 1e-5;
    k->tol_wp = 1e-3;
    k->tol_pos = 1e-3; /* float positions near 100 deg carry ~1e-5 of rounding per step */
    k->tol_fd = 2e-4;
#else
    k->tol_lim = 1e-12;
    k->tol_wp = 0.0; /* the waypoint tick outputs the waypoint itself */
    k->tol_pos = 1e-9;
    k->tol_fd = 1e-9;
#endif
    for (int i = c->n_wp - 1; i >= 0; i--) {
        k->run_end[i] = (inside_run(c, i) && i + 1 < c->n_wp) ? k->run_end[i + 1] : i;
    }
    segment_start(k, c->wp[0]);
}

void pbt_check_tick(pbt_check_t *k, const pb_setpoint_t *sp, int reached, int status)
{
    const pbt_case_t *c = k->c;
    const pb_config_t *cfg = &c->cfg;
    const double dt = 1.0 / (double)cfg->rate_hz;
    const double m = (double)cfg->min_ramp_ticks;
    const pb_setpoint_t *p = &k->prev;
    if (sp->tick != p->tick + 1u) {
        violation(k, "tick %u follows tick %u", sp->tick, p->tick);
    }
    const int seg_to = k->next_wp < c->n_wp ? k->next_wp : c->n_wp - 1;
    const int seg_from = seg_to - 1 >= 0 ? seg_to - 1 : 0;
    /* the farthest waypoint the segment may end on (a leg), within the
     * case (a stop test cuts it short) */
    const int seg_far = k->run_end[seg_to] < c->n_wp ? k->run_end[seg_to] : c->n_wp - 1;
    if (seg_far > seg_to && k->next_wp < c->n_wp) {
        k->off_line = fmax(k->off_line, line_dist(c, seg_from, seg_to, sp->q_deg));
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        const double q0 = p->q_deg[j], q1 = sp->q_deg[j];
        const double v0 = p->v_deg_s[j], v1 = sp->v_deg_s[j];
        const double a0 = p->a_deg_s2[j], a1 = sp->a_deg_s2[j];
        const double vmax = cfg->vmax_deg_s[j], amax = cfg->amax_deg_s2[j];
        const double jmax = cfg->jmax_deg_s3[j];
        if (!isfinite(q1) || !isfinite(v1) || !isfinite(a1)) {
            violation(k, "tick %u joint %d: not finite", sp->tick, j + 1);
            continue;
        }
        if (fabs(v1) > vmax * (1.0 + k->tol_lim)) {
            violation(k, "tick %u joint %d: |v| %.17g > vmax %.17g", sp->tick, j + 1, v1, vmax);
        }
        if (fabs(a1) > amax * (1.0 + k->tol_lim)) {
            violation(k, "tick %u joint %d: |a| %.17g > amax %.17g", sp->tick, j + 1, a1, amax);
        }
        const double da = fabs(a1 - a0);
        /* rounding noise of the two accelerations (float: a few ulps) */
        const double da_noise = k->tol_lim * 0.1 * (fabs(a0) + fabs(a1) + amax);
        if (da / amax > k->max_da) {
            k->max_da = da / amax;
        }
        /* No step at the servo's resolution: ramps of >= m ticks bound the
         * jerk by 2 amax / (m dt), so |da| <= 2 amax / m per tick. */
        if (m > 0.0 && da > 2.0 * amax / m * (1.0 + k->tol_lim) + da_noise) {
            violation(k, "tick %u joint %d: acceleration step %.17g > 2 amax/m", sp->tick, j + 1, da);
        }
        if (jmax > 0.0 && da > jmax * dt * (1.0 + k->tol_lim) + da_noise) {
            violation(k, "tick %u joint %d: jerk %.17g > jmax %.17g", sp->tick, j + 1, da / dt, jmax);
        }
        /* Finite differences: the trapezoid rule errs by at most dt^3/12
         * times the largest |q'''| (jerk) resp. |v'''| (jerk slope). */
        double jb = INFINITY, kb = INFINITY;
        if (m > 0.0) {
            jb = 2.0 * amax / (m * dt);
            kb = 4.0 * amax / (m * m * dt * dt);
        }
        if (jmax > 0.0 && jmax < jb) {
            jb = jmax;
        }
        if (isfinite(jb)) {
            const double e = fabs((q1 - q0) - 0.5 * dt * (v0 + v1));
            const double lim = dt * dt * dt * jb / 12.0 * 1.001 + k->tol_fd * (1.0 + fabs(q1));
            if (e > lim) {
                violation(k, "tick %u joint %d: position step %.17g disagrees with velocity (err %.3g > %.3g)",
                          sp->tick, j + 1, q1 - q0, e, lim);
            }
        }
        if (isfinite(kb)) {
            const double e = fabs((v1 - v0) - 0.5 * dt * (a0 + a1));
            const double lim = dt * dt * dt * kb / 12.0 * 1.001 + k->tol_fd * (1.0 + fabs(v1));
            if (e > lim) {
                violation(k, "tick %u joint %d: velocity step disagrees with acceleration (err %.3g > %.3g)",
                          sp->tick, j + 1, e, lim);
            }
        }
        /* Direction, overshoot, holds within the current segment (up to
         * the farthest end it may have: checked again on its end). */
        const double from = c->wp[seg_from][j], to = c->wp[seg_to][j], far = c->wp[seg_far][j];
        const double lo = from < far ? from : far, hi = from < far ? far : from;
        k->seg_lo[j] = fmin(k->seg_lo[j], q1);
        k->seg_hi[j] = fmax(k->seg_hi[j], q1);
        if (k->next_wp < c->n_wp) {
            if (from == to) {
                if (q1 != from || v1 != 0.0 || a1 != 0.0) {
                    violation(k, "tick %u joint %d: moves during a hold (q %.17g, hold at %.17g)",
                              sp->tick, j + 1, q1, from);
                }
            } else {
                const double dir = to > from ? 1.0 : -1.0;
                if ((q1 - q0) * dir < -k->tol_pos || v1 * dir < -k->tol_pos) {
                    violation(k, "tick %u joint %d: moves against the segment direction", sp->tick, j + 1);
                }
                if (q1 < lo - k->tol_pos || q1 > hi + k->tol_pos) {
                    violation(k, "tick %u joint %d: q %.17g outside [%.17g, %.17g]", sp->tick, j + 1,
                              q1, lo, hi);
                }
            }
        } else if (q1 != (double)p->q_deg[j] || v1 != 0.0 || a1 != 0.0) {
            violation(k, "tick %u joint %d: moves after the last waypoint", sp->tick, j + 1);
        }
    }
    /* The planner names the waypoint it reaches (planner.h pb_tick): exactly
     * on the tick that frees its slot, with the tag it was pushed with (its
     * index here); a leg's end, the ones inside it passed between ticks. */
    int tag = k->next_wp;
    if ((sp->reached != 0u) != (reached != 0)) {
        violation(k, "tick %u: reached flag %u, but a slot freed: %d", sp->tick, sp->reached, reached);
    } else if (reached && (sp->reached_tag < (uint32_t)k->next_wp || sp->reached_tag > (uint32_t)seg_far)) {
        violation(k, "tick %u: reached tag %u, expected waypoint %d (to %d on a line)", sp->tick,
                  sp->reached_tag, k->next_wp, seg_far);
    } else if (reached) {
        tag = (int)sp->reached_tag;
    }
    if (reached) {
        if (k->next_wp >= c->n_wp) {
            violation(k, "tick %u: a waypoint reached after the last one", sp->tick);
        } else {
            for (int j = 0; j < PB_JOINTS; j++) {
                const double w = c->wp[tag][j], f = c->wp[seg_from][j];
                const double e = fabs((double)sp->q_deg[j] - w);
                if (e > k->tol_wp) {
                    violation(k, "tick %u: waypoint %d joint %d missed by %.3g", sp->tick, tag, j + 1, e);
                }
                if (k->seg_lo[j] < fmin(f, w) - k->tol_pos || k->seg_hi[j] > fmax(f, w) + k->tol_pos) {
                    violation(k, "tick %u joint %d: beyond waypoints %d..%d", sp->tick, j + 1, seg_from, tag);
                }
            }
            if (tag > k->next_wp && k->off_line > k->tol_pos) {
                violation(k, "tick %u: leg %d..%d left its line by %.3g", sp->tick, seg_from, tag,
                          k->off_line);
            }
            for (int i = k->next_wp; i < tag; i++) {
                k->wp_tick[i] = 0u; /* passed in space, between ticks */
                k->passed_inside++;
            }
            k->wp_tick[tag] = sp->tick;
            k->next_wp = tag + 1;
            segment_start(k, sp->q_deg);
        }
    }
    if (status == PB_FINISHED && k->next_wp < c->n_wp) {
        violation(k, "tick %u: finished before waypoint %d", sp->tick, k->next_wp);
    }
    k->prev = *sp;
}

void pbt_check_end(pbt_check_t *k)
{
    const pbt_case_t *c = k->c;
    if (k->next_wp != c->n_wp) {
        violation(k, "only %d of %d waypoints reached", k->next_wp, c->n_wp);
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        if (k->prev.v_deg_s[j] != PB_R(0.0) || k->prev.a_deg_s2[j] != PB_R(0.0)) {
            violation(k, "joint %d not at rest at the end", j + 1);
        }
    }
}

long pbt_run(const pbt_case_t *c, pbt_check_t *k, int *rc)
{
    static pb_planner_t planner;
    int r = pb_init(&planner, &c->cfg, c->wp[0]);
    if (r != PB_OK) {
        *rc = r;
        return -1;
    }
    int pushed = 1;
    int status = PB_RUNNING;
    long ticks = 0;
    /* Generous bound: no test case runs longer than 50 million ticks. */
    while (ticks < 50000000L) {
        while (pushed < c->n_wp && pb_free_slots(&planner) > 0u) {
            pb_waypoint_t wp;
            for (int j = 0; j < PB_JOINTS; j++) {
                wp.q_deg[j] = c->wp[pushed][j];
            }
            wp.speed_deg_s = c->speed[pushed];
            wp.tag = (uint32_t)pushed;
            r = pb_push(&planner, &wp);
            if (r != PB_OK) {
                *rc = r;
                return -1;
            }
            pushed++;
            if (pushed == c->n_wp && (r = pb_end_stream(&planner)) != PB_OK) {
                *rc = r;
                return -1;
            }
        }
        if (c->n_wp == 1 && ticks == 0) {
            (void)pb_end_stream(&planner);
        }
        const uint32_t before = pb_free_slots(&planner);
        pb_setpoint_t sp;
        status = pb_step(&planner, &sp);
        if (status < 0) {
            *rc = status;
            return -1;
        }
        ticks++;
        if (k != NULL) {
            pbt_check_tick(k, &sp, pb_free_slots(&planner) > before, status);
        }
        if (status == PB_FINISHED) {
            break;
        }
    }
    if (k != NULL) {
        pbt_check_end(k);
    }
    *rc = PB_OK;
    return ticks;
}

static int split_csv(char *line, char **cols, int max)
{
    int n = 0;
    char *s = line;
    size_t len = strlen(s);
    while (len > 0 && (s[len - 1] == '\n' || s[len - 1] == '\r')) {
        s[--len] = '\0';
    }
    while (n < max) {
        if (*s == '"') {
            cols[n++] = ++s;
            char *q = strchr(s, '"');
            if (q == NULL) {
                return -1;
            }
            *q = '\0';
            s = q + 1;
            if (*s == ',') {
                s++;
                continue;
            }
            return n;
        }
        cols[n++] = s;
        char *comma = strchr(s, ',');
        if (comma == NULL) {
            return n;
        }
        *comma = '\0';
        s = comma + 1;
    }
    return n;
}

int pbt_load_waypoints(const char *path, pbt_case_t *c)
{
    char line[4096];
    char *cols[64];
    int qcol[PB_JOINTS], scol = -1;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return -1;
    }
    if (fgets(line, sizeof line, f) == NULL) {
        fclose(f);
        return -1;
    }
    const int nh = split_csv(line, cols, 64);
    for (int j = 0; j < PB_JOINTS; j++) {
        qcol[j] = -1;
    }
    for (int i = 0; i < nh; i++) {
        if (strcmp(cols[i], "speed") == 0) {
            scol = i;
        } else if (cols[i][0] == 'q') {
            const int j = atoi(cols[i] + 1) - 1;
            if (j >= 0 && j < PB_JOINTS) {
                qcol[j] = i;
            }
        }
    }
    c->n_wp = 0;
    while (fgets(line, sizeof line, f) != NULL && c->n_wp < PBT_MAX_WP) {
        const int n = split_csv(line, cols, 64);
        if (n <= 1 && cols[0][0] == '\0') {
            continue;
        }
        for (int j = 0; j < PB_JOINTS; j++) {
            /* joints beyond the file's columns (6-joint build) stay at 0 */
            c->wp[c->n_wp][j] = (qcol[j] >= 0 && qcol[j] < n) ? (pb_real_t)strtod(cols[qcol[j]], NULL)
                                                              : PB_R(0.0);
        }
        c->speed[c->n_wp] = (scol >= 0 && scol < n && cols[scol][0] != '\0')
                                ? (pb_real_t)strtod(cols[scol], NULL)
                                : PB_R(0.0);
        c->n_wp++;
    }
    fclose(f);
    return c->n_wp > 0 ? 0 : -1;
}

static void fill_list(const char *txt, pb_real_t *out)
{
    char buf[256];
    snprintf(buf, sizeof buf, "%s", txt);
    char *save = NULL;
    pb_real_t last = PB_R(0.0);
    char *tok = strtok_r(buf, ";", &save);
    for (int j = 0; j < PB_JOINTS; j++) {
        if (tok != NULL) {
            last = (pb_real_t)strtod(tok, NULL);
            tok = strtok_r(NULL, ";", &save);
        }
        out[j] = last;
    }
}

int pbt_vector_case(int index, pbt_case_t *c, char *name, size_t name_len, long *ticks)
{
    char line[4096];
    char *cols[16];
    FILE *f = fopen("tests/vectors/cases.csv", "r");
    if (f == NULL) {
        return -1;
    }
    int row = -1;
    int found = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        if (row++ < index) {
            continue; /* header and earlier rows */
        }
        found = 1;
        break;
    }
    fclose(f);
    if (!found) {
        return 0;
    }
    if (split_csv(line, cols, 16) < 8) {
        return -1;
    }
    snprintf(name, name_len, "%s", cols[0]);
    char path[512];
    snprintf(path, sizeof path, "tests/vectors/%s", cols[1]);
    pb_config_default(&c->cfg);
    fill_list(cols[2], c->cfg.vmax_deg_s);
    fill_list(cols[3], c->cfg.amax_deg_s2);
    fill_list(cols[4], c->cfg.jmax_deg_s3);
    c->cfg.ratio = (pb_real_t)strtod(cols[5], NULL);
    c->cfg.rate_hz = (uint32_t)strtoul(cols[6], NULL, 10);
    *ticks = strtol(cols[7], NULL, 10);
    return pbt_load_waypoints(path, c) == 0 ? 1 : -1;
}

uint64_t pbt_rand(uint64_t *state)
{
    uint64_t x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    return x * 0x2545F4914F6CDD1DULL;
}

double pbt_uniform(uint64_t *state, double lo, double hi)
{
    return lo + (hi - lo) * (double)(pbt_rand(state) >> 11) * (1.0 / 9007199254740992.0);
}

void pbt_random_case(uint64_t *state, pbt_case_t *c, int max_wp)
{
    static const uint32_t rates[] = {100u, 200u, 250u, 500u, 1000u, 2000u, 5000u, 10000u};
    static const uint32_t ramps[] = {4u, 4u, 4u, 4u, 1u, 2u, 8u, 0u};
    pb_config_t *cfg = &c->cfg;
    pb_config_default(cfg);
    for (int j = 0; j < PB_JOINTS; j++) {
        cfg->vmax_deg_s[j] = (pb_real_t)pbt_uniform(state, 10.0, 200.0);
        cfg->amax_deg_s2[j] = (pb_real_t)pbt_uniform(state, 20.0, 1000.0);
        cfg->jmax_deg_s3[j] = (pbt_rand(state) % 4u == 0u)
                                  ? (pb_real_t)((double)cfg->amax_deg_s2[j] * pbt_uniform(state, 2.0, 60.0))
                                  : PB_R(0.0);
    }
    cfg->ratio = (pb_real_t)pbt_uniform(state, 0.0, 0.95);
    cfg->rate_hz = rates[pbt_rand(state) % (sizeof rates / sizeof rates[0])];
    cfg->min_ramp_ticks = ramps[pbt_rand(state) % (sizeof ramps / sizeof ramps[0])];
    /* Keep the ticks per case bounded: fast servo rates get fewer waypoints
     * (10 kHz: up to 4, 1 kHz: up to 27, <= 500 Hz: up to max_wp). */
    int most = 2 + (int)(25000u / cfg->rate_hz);
    if (most > max_wp) {
        most = max_wp;
    }
    c->n_wp = 2 + (int)(pbt_rand(state) % (uint64_t)(most - 1));
    for (int j = 0; j < PB_JOINTS; j++) {
        c->wp[0][j] = (pb_real_t)pbt_uniform(state, -90.0, 90.0);
    }
    c->speed[0] = PB_R(0.0);
    for (int i = 1; i < c->n_wp; i++) {
        const uint64_t kind = pbt_rand(state) % 20u;
        for (int j = 0; j < PB_JOINTS; j++) {
            double step;
            const uint64_t r = pbt_rand(state) % 10u;
            if (kind == 0u || r < 2u) {
                step = 0.0;                                       /* hold (kind 0: all joints) */
            } else if (r < 3u) {
                step = pbt_uniform(state, -0.05, 0.05);           /* tiny */
            } else {
                step = pbt_uniform(state, -60.0, 60.0);
            }
            c->wp[i][j] = (pb_real_t)((double)c->wp[i - 1][j] + step);
        }
        c->speed[i] = (pbt_rand(state) % 4u == 0u) ? (pb_real_t)pbt_uniform(state, 0.5, 150.0)
                                                   : PB_R(0.0);
    }
}

long pbt_random_stop_case(uint64_t *state, pbt_case_t *c, int max_wp)
{
    pbt_random_case(state, c, max_wp);
    int rc;
    const long total = pbt_run(c, NULL, &rc);
    if (rc != PB_OK || total < 1) {
        return -1;
    }
    return 1 + (long)(pbt_rand(state) % (uint64_t)total);
}

long pbt_env_long(const char *name, long dflt)
{
    const char *s = getenv(name);
    return (s != NULL && *s != '\0') ? strtol(s, NULL, 10) : dflt;
}
