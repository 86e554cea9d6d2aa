/// Streaming planner: ring of waypoints, synchronisation of the joints,
/// and the per-tick evaluation. Rules (R1)-(R6) are stated in planner.h.
#include "parablend/planner.h"
#include "parablend/via.h"
#include "parablend/brake.h"
#include "parablend/bisect.h"
#include "parablend/sync.h"

/// (R4) bounded search for a common duration every joint can fit.
#define PB_MAX_EXTEND 64

static int finite_real(pb_real_t x) { return x == x && PB_FABS(x) <= PB_R(1e30); }

void pb_config_default(pb_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        cfg->vmax_deg_s[j] = PB_R(10.0);
        cfg->amax_deg_s2[j] = PB_R(20.0);
        cfg->jmax_deg_s3[j] = PB_R(0.0);
    }
    cfg->ratio = PB_R(0.8);
    cfg->rate_hz = 1000u;
    cfg->min_ramp_ticks = 4u;
}

int pb_config_check(const pb_config_t *cfg)
{
    if (cfg == NULL) {
        return PB_ERR_ARG;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t v = cfg->vmax_deg_s[j];
        const pb_real_t a = cfg->amax_deg_s2[j];
        const pb_real_t jm = cfg->jmax_deg_s3[j];
        /* Floors of 1e-6: below them (subnormal limits, say) the segment
         * math breaks down: |v| > vmax, PB_ERR_INTERNAL (found by fuzzing). */
        if (!finite_real(v) || !(v >= PB_R(1e-6)) || v > PB_R(1e5)) {
            return PB_ERR_CONFIG;
        }
        if (!finite_real(a) || !(a >= PB_R(1e-6)) || a > PB_R(1e7)) {
            return PB_ERR_CONFIG;
        }
        if (!finite_real(jm) || jm < PB_R(0.0) || (jm > PB_R(0.0) && jm < PB_R(1e-6))) {
            return PB_ERR_CONFIG;
        }
    }
    if (!finite_real(cfg->ratio) || cfg->ratio < PB_R(0.0) || cfg->ratio > PB_R(0.99)) {
        return PB_ERR_CONFIG;
    }
    if (cfg->rate_hz < 50u || cfg->rate_hz > 20000u || cfg->min_ramp_ticks > 1000u) {
        return PB_ERR_CONFIG;
    }
    return PB_OK;
}

int pb_init(pb_planner_t *p, const pb_config_t *cfg, const pb_real_t q0_deg[PB_JOINTS])
{
    if (p == NULL || cfg == NULL || q0_deg == NULL) {
        return PB_ERR_ARG;
    }
    const int rc = pb_config_check(cfg);
    if (rc != PB_OK) {
        return rc;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        if (!finite_real(q0_deg[j]) || PB_FABS(q0_deg[j]) > PB_Q_MAX_DEG) {
            return PB_ERR_ARG;
        }
    }
    p->cfg = *cfg;
    p->dt_s = PB_R(1.0) / (pb_real_t)cfg->rate_hz;
    for (int j = 0; j < PB_JOINTS; j++) {
        pb_trans_law_init(&p->law[j], cfg->amax_deg_s2[j], cfg->jmax_deg_s3[j], cfg->ratio,
                          p->dt_s, cfg->min_ramp_ticks);
        p->plan_q_deg[j] = q0_deg[j];
        p->plan_v_deg_s[j] = PB_R(0.0);
        p->norm_v_deg_s[j] = PB_R(0.0);
        p->next_v_deg_s[j] = PB_R(0.0);
        p->pos_deg[j] = q0_deg[j];
        p->vel_deg_s[j] = PB_R(0.0);
        p->acc_deg_s2[j] = PB_R(0.0);
    }
    /* The one reset of the stream state of both sides (the quick stop used
     * to repeat part of it: duplicate D3): all of it is pb_init's now. */
    pb_ho_init(&p->ho);
    pb_sync_memo_init(&p->memo);
    for (uint32_t i = 0u; i < (uint32_t)PB_RING_CAP; i++) {
        p->leg_n[i] = 0u;
    }
    p->wp_n = 0u;
    p->pushed = 0u;
    p->ended = 0u;
    p->nx = 0u;
    p->stop_wait = 0u;
    p->qs_want = 0u;
    p->stopped = 0u;
    p->plans_total = 0u;
    p->tick = 0u;
    p->seg_tick = 0u;
    p->brake_tick = 0u;
    p->stop_n = 0u;
    p->active = 0u;
    p->braking = 0u;
    p->stopping = 0u;
    p->stop_rest = 0u;
    return PB_OK;
}

/// Slot i from the next segment's waypoint (planning context): plan_slot(p,
/// 0, .) plans the next segment, slots 1 .. wp_n - nx - 1 are its lookahead.
static pb_slot_t *slot_at(pb_planner_t *p, uint32_t i)
{
    return &p->ring[(p->nx + i) % (uint32_t)PB_RING_CAP];
}

/// Target cruise speed of a segment for joint j: the waypoint's speed, never above vmax.
static pb_real_t target_speed(const pb_planner_t *p, int j, pb_real_t speed)
{
    const pb_real_t vmax = p->cfg.vmax_deg_s[j];
    return (speed > PB_R(0.0) && speed < vmax) ? speed : vmax;
}

/// (R3) ticks for a duration (sync.h pb_sync_ticks).
static pb_real_t ticks_for(const pb_planner_t *p, pb_real_t dur_s)
{
    return pb_sync_ticks(p->cfg.rate_hz, dur_s);
}

/// What the R4 end-speed search solves over.
typedef struct {
    const pb_trans_law_t *law;
    pb_real_t us, s, dur;
} fit_ctx_t;

/// > 0 where the fit ending at speed ue is TOO_FAST (pb_seg_fast_excess).
static pb_real_t end_excess(const void *ctx, pb_real_t ue)
{
    const fit_ctx_t *x = (const fit_ctx_t *)ctx;
    return pb_seg_fast_excess(x->law, x->us, ue, x->s, x->dur);
}

/// Where end_excess jumps (pb_seg_excess_jumps, the other end at us).
static int end_jumps(const void *ctx, pb_real_t *out)
{
    const fit_ctx_t *x = (const fit_ctx_t *)ctx;
    return pb_seg_excess_jumps(x->law, x->us, x->dur, out);
}

/// R4's profile at end speed 0 into *seg if that fit is OK (then 1).
static int fit_at_0(const pb_trans_law_t *law, pb_real_t us, pb_real_t s, pb_real_t dur,
                    pb_real_t cap, pb_seg_t *seg)
{
    pb_seg_t trial;
    if (pb_seg_fit(law, us, PB_R(0.0), s, dur, cap, &trial) != PB_FIT_OK) {
        return 0;
    }
    *seg = trial;
    return 1;
}

/// (R4) fit joint j to dur; lowers its end speed if it would arrive too fast.
///
/// docs/algorithm.md 4, R4: bisect the end speed on [0, ue] (TOO_FAST ->
/// hi = mid, otherwise lo = mid, keeping the last OK profile). Whether a fit
/// is TOO_FAST is decided before any profile is solved (pb_seg_fast_excess >
/// 0), so the boundary the bisection converges to is found on that alone, in
/// closed form (bisect.h pb_root_free), and one profile is solved there.
/// Only if that fit is not OK did the bisection keep an earlier profile:
/// then its steps run as written, with full fits (bounded, rare).
static int fit_joint(const pb_trans_law_t *law, pb_real_t us, pb_real_t ue, pb_real_t s,
                     pb_real_t dur, pb_real_t cap, pb_seg_t *seg)
{
    const int r = pb_seg_fit(law, us, ue, s, dur, cap, seg);
    if (r != PB_FIT_TOO_FAST || ue <= PB_R(0.0)) {
        return r;
    }
    pb_seg_t trial;
    int found = 0;
    /* The end speed 0 (the bisection's lo): TOO_FAST there ends it (the
     * fit's own test, pb_seg_too_fast, no profile solved); its profile,
     * which the bisection keeps if no later mid is OK, is solved only
     * where that can matter (fit_at_0). */
    if (pb_seg_too_fast(law, us, PB_R(0.0), s, dur)) {
        return PB_FIT_TOO_FAST;
    }
    int have_0 = 0;
    /* Below us - X (X the largest change a transition makes in dur) every
     * end speed is TOO_SLOW before the TOO_FAST test; if none is left below
     * ue, or the fit is TOO_FAST from there up (the excess grows with ue),
     * no mid of R4's bisection gives an OK fit and none was kept: the joint
     * fails, found at once. */
    const pb_real_t ue_min = us - pb_trans_max_change(law, dur * (PB_R(1.0) + PB_EPS));
    if (ue_min >= ue ||
        (ue_min > PB_R(0.0) && pb_seg_fast_excess(law, us, ue_min, s, dur) > PB_R(0.0))) {
        have_0 = 1;
        found = fit_at_0(law, us, s, dur, cap, seg);
        if (!found) {
            return PB_FIT_TOO_SLOW;
        }
    }
    const fit_ctx_t x = {law, us, s, dur};
    /* In closed form (segment.h pb_seg_excess_root) where it has one. The
     * search returns the top of {excess <= 0} as evaluated, to PB_ROOT_TOL
     * of the bracket; the closed form solves the exact quadratic, so it is
     * checked against that: a Newton step (with its slope) if it lands
     * above, then the excess just above it (PB_ROOT_TOL of the bracket) must
     * be > 0. Where it is not (a nearly flat excess, whose evaluated zeros
     * span more than that), and without a closed form: false position (its
     * root is mostly smooth; the jumps after 8 steps). */
    pb_real_t lo, slope;
    if (pb_seg_excess_root(law, us, s, dur, PB_R(0.0), ue, PB_R(0.5) * ue, &lo, &slope)) {
        pb_real_t e_lo = end_excess(&x, lo);
        if (e_lo > PB_R(0.0)) {
            lo -= e_lo / slope;
            e_lo = (lo > PB_R(0.0)) ? end_excess(&x, lo) : PB_R(1.0);
        }
        if (!(e_lo <= PB_R(0.0)) ||
            !(end_excess(&x, lo + PB_R(2.0) * PB_ROOT_TOL * (lo + ue)) > PB_R(0.0))) {
            lo = pb_root_free(end_excess, end_jumps, 8, &x, PB_R(0.0), ue, PB_ROOT_TOL);
        }
    } else {
        lo = pb_root_free(end_excess, end_jumps, 8, &x, PB_R(0.0), ue, PB_ROOT_TOL);
    }
    const int moved = lo > PB_R(0.0);
    if (moved && pb_seg_fit(law, us, lo, s, dur, cap, &trial) == PB_FIT_OK) {
        *seg = trial;
        return PB_FIT_OK;
    }
    if (!have_0) {
        found = fit_at_0(law, us, s, dur, cap, seg);
    }
    if (moved) {
        pb_real_t hi = ue;
        lo = PB_R(0.0);
        for (int i = 0; i < PB_BISECT_STEPS; i++) {
            const pb_real_t mid = PB_R(0.5) * (lo + hi);
            const int rm = pb_seg_fit(law, us, mid, s, dur, cap, &trial);
            if (rm == PB_FIT_TOO_FAST) {
                hi = mid;
            } else {
                lo = mid;
                if (rm == PB_FIT_OK) {
                    *seg = trial;
                    found = 1;
                }
            }
        }
    }
    return found ? PB_FIT_OK : PB_FIT_TOO_SLOW;
}

/// How much of the stream plan_slot sees after the segment's waypoint.
enum {
    SEE_REST = 0,     ///< nothing: the segment ends at rest (R5, the stop)
    SEE_NEXT = 1,     ///< P_{k+1} only (a starved stream still open): V1-V4, no E/V5
    SEE_AHEAD = 2     ///< P_{k+2}, or P_{k+1} and the end of the stream: E, V4', V4k, V5
};

/// Whether the segment ending on slot i (from the next segment's) is a leg (leg.h).
static int leg_at(const pb_planner_t *p, uint32_t i)
{
    return p->leg_n[(p->nx + i) % (uint32_t)PB_RING_CAP] > 0u;
}

/// (R3) the longest of the joints' shortest times, or < 0 if one fails.
static pb_real_t longest_min_time(const pb_trans_law_t *law, int nj, const pb_real_t *s,
                                  const pb_real_t *us, const pb_real_t *ue, const pb_real_t *cap)
{
    pb_real_t longest = PB_R(0.0);
    for (int j = 0; j < nj; j++) {
        const pb_real_t t = pb_seg_min_time(&law[j], us[j], ue[j], s[j], cap[j], NULL);
        if (t < PB_R(0.0)) {
            return t;
        }
        if (t > longest) {
            longest = t;
        }
    }
    return longest;
}

/// (R4) fits joints 0 .. nj-1 (laws law[j]) to *n ticks, R4' before each fit
/// and R6 after it; if one fails, *n grows by ceil(*n / 16) and all are fit
/// again (at most PB_MAX_EXTEND attempts). PB_OK, PB_ERR_RANGE (too long)
/// or PB_ERR_INTERNAL.
static int refit(const pb_planner_t *p, const pb_trans_law_t *law, int nj, const pb_real_t *s,
                 const pb_real_t *us, const pb_real_t *ue, const pb_real_t *cap, pb_real_t *n,
                 pb_seg_t *seg)
{
    int ok = 0;
    int first = 0;
    for (int attempt = 0; attempt < PB_MAX_EXTEND && !ok; attempt++) {
        /* Also NaN: an infinite duration (speed 1e-323 deg/s, say) gives
         * inf - inf * PB_TICK_REL in ticks_for (found by fuzzing). */
        if (!(*n <= PB_R(2147483647.0))) {
            return PB_ERR_RANGE;
        }
        const pb_real_t dur = *n * p->dt_s;
        ok = 1;
        /* The joint that failed the last attempt is fit first: it likely
         * fails again, and then the others' fits are not needed (each fit
         * stands alone, so the order changes no result). */
        for (int jj = 0; jj < nj && ok; jj++) {
            const int j = (first + jj) % nj;
            if (s[j] <= PB_R(0.0)) {
                pb_seg_hold(&seg[j]);
                continue;
            }
            pb_real_t uej = ue[j];
            if (us[j] > PB_R(0.0) && uej > PB_R(0.0)) {
                uej = pb_sync_no_dip(&law[j], us[j], uej, s[j], dur); /* (R4') */
            }
            int r = fit_joint(&law[j], us[j], uej, s[j], dur, cap[j], &seg[j]);
            if (r != PB_FIT_OK && uej < ue[j] && attempt == PB_MAX_EXTEND - 1) {
                /* (R4') gives way on the last attempt: where the segment's
                 * target holds the joint below us, a dip is unavoidable and
                 * the no-dip speed may be TOO_SLOW at every duration; R4
                 * from ue then (found by fuzzing: without it R4 gave up). */
                r = fit_joint(&law[j], us[j], ue[j], s[j], dur, cap[j], &seg[j]);
            }
            if (r != PB_FIT_OK) {
                ok = 0;
                first = j;
            } else {
                pb_sync_stretch(&law[j], &seg[j], s[j], dur, cap[j]); /* (R6) */
            }
        }
        if (!ok) {
            const pb_real_t grow = PB_CEIL(*n / PB_R(16.0));
            *n += grow;
        }
    }
    return ok ? PB_OK : PB_ERR_INTERNAL;
}

/// Commits the profiles seg (signs sg) of n ticks as the segment just planned.
static void commit_out(pb_planner_t *p, pb_real_t n, const pb_seg_t *seg, const pb_real_t *sg)
{
    p->out.n_ticks = (uint32_t)n;
    p->plans_total++; /* statistics (planner.h): every committed plan */
    for (int j = 0; j < PB_JOINTS; j++) {
        pb_seg_pack(&seg[j], &p->out.seg[j]);
        p->out.v_end_deg_s[j] = sg[j] * seg[j].ue_deg_s;
    }
}

/// (L4) Rounds of the join into a leg before it stops on the leg's start.
#define PB_LEG_ROUNDS 4

/// (L4) The segment before a leg ends with speeds sigma |u_j| of the leg
/// (velocity continuous where the leg starts): sigma the largest its via
/// speeds ue allow, then R3 and R4 with those; a fit that lowers a joint's
/// end speed lowers sigma to what it left, and all are fit again (at most
/// PB_LEG_ROUNDS times); if the speeds still differ or a Tmin or a fit
/// fails, every joint ends at rest. Commits nothing on error.
static int refit_into_leg(const pb_planner_t *p, const pb_sync_ctx_t *c, const pb_leg_t *leg,
                          const pb_real_t *s, const pb_real_t *us, pb_real_t *ue, pb_real_t *n,
                          pb_seg_t *seg)
{
    pb_real_t sigma = pb_leg_sigma(leg, ue);
    for (int round = 0; round <= PB_LEG_ROUNDS; round++) {
        if (round == PB_LEG_ROUNDS) {
            sigma = PB_R(0.0); /* the speeds did not settle: stop on P_k */
        }
        pb_leg_speeds(leg, sigma, ue);
        /* A joint slowing to sigma |u_j| may not reach it within M_k (V3
         * allowed its own speed, not a lower one): then no sigma but 0,
         * which V2 keeps reachable (every joint can stop within M_k). */
        const pb_real_t t = longest_min_time(p->law, PB_JOINTS, s, us, ue, c->cap[0]);
        int rc = PB_ERR_INTERNAL;
        if (t >= PB_R(0.0)) {
            *n = ticks_for(p, t);
            rc = refit(p, p->law, PB_JOINTS, s, us, ue, c->cap[0], n, seg);
        }
        if (rc != PB_OK) {
            if (sigma <= PB_R(0.0)) {
                return rc;
            }
            round = PB_LEG_ROUNDS - 1; /* the next round is the last, at rest */
            continue;
        }
        pb_real_t fitted[PB_JOINTS];
        int lowered = 0; /* R4 or R4' lowered an end speed: sigma follows */
        for (int j = 0; j < PB_JOINTS; j++) {
            fitted[j] = seg[j].ue_deg_s;
            lowered |= fitted[j] < ue[j];
        }
        if (sigma <= PB_R(0.0) || !lowered) {
            return PB_OK;
        }
        sigma = pb_leg_sigma(leg, fitted);
    }
    return PB_ERR_INTERNAL; /* not reached: the last round is at rest */
}

/// (L3, L5) Plans the leg ending on slot 0 (c: its context, see as
/// plan_slot): one scalar profile of the virtual joint (leg.h) from the
/// speed the joints start with along the leg to the largest end speed the
/// joints' via rules (V1-V4) allow at P_b (0 where the next segment is a
/// leg off this line), R3, R4 (with R4' and R6) on it, then scaled to every
/// joint. Commits nothing on error.
static int plan_leg(pb_planner_t *p, const pb_sync_ctx_t *c, const pb_leg_t *leg)
{
    pb_real_t us[PB_JOINTS], ue[PB_JOINTS], sg[PB_JOINTS];
    uint8_t pass[PB_JOINTS];
    for (int j = 0; j < PB_JOINTS; j++) {
        sg[j] = pb_sign(c->q[1][j] - c->q[0][j]);
        us[j] = p->plan_v_deg_s[j] * sg[j]; /* along the leg; < 0 against it */
    }
    pb_real_t sig_s = pb_leg_sigma(leg, us);
    pb_leg_speeds(leg, sig_s, us);
    pb_sync_vias(c, 0, us, ue, pass, NULL); /* (L5) each joint's V1-V4 at P_b */
    pb_real_t sig_e = pb_leg_sigma(leg, ue);
    if (c->known >= 2u && leg_at(p, 1u) && !pb_leg_extends(c->q[0], c->q[1], c->q[2])) {
        sig_e = PB_R(0.0); /* a leg off this line: no common velocity but 0 */
    }
    /* V3 of the virtual joint: each joint reaches its own via speed, the
     * tightest one (its law is the virtual joint's) perhaps not sigma. */
    sig_e = pb_via_reach(&leg->law, sig_s, leg->len_deg, sig_e);
    const pb_real_t t =
        pb_seg_min_time(&leg->law, sig_s, sig_e, leg->len_deg, leg->cap_deg_s, NULL);
    if (t < PB_R(0.0)) {
        return PB_ERR_INTERNAL;
    }
    pb_real_t n = ticks_for(p, t);
    pb_seg_t scalar, seg[PB_JOINTS];
    const int rc = refit(p, &leg->law, 1, &leg->len_deg, &sig_s, &sig_e, &leg->cap_deg_s, &n,
                         &scalar);
    if (rc != PB_OK) {
        return rc;
    }
    pb_leg_scale(leg, &scalar, seg);
    commit_out(p, n, seg, sg);
    return PB_OK;
}

/// Plans the segment ending on slot 0 (R1-R4, and sync.h's rules as far as
/// `see` allows) from plan_q/plan_v into p->out. Commits nothing on error.
static int plan_slot(pb_planner_t *p, int see)
{
    pb_sync_ctx_t c;
    const uint32_t have = p->wp_n - p->nx;
    c.law = p->law;
    c.vmax_deg_s = p->cfg.vmax_deg_s;
    c.dt_s = p->dt_s;
    c.rate_hz = p->cfg.rate_hz;
    c.memo = &p->memo;
    c.known = (see == SEE_REST) ? 1u : (see == SEE_NEXT || have < 3u) ? 2u : 3u;
    c.q[0] = p->plan_q_deg;
    for (uint32_t i = 0u; i < c.known; i++) {
        const pb_slot_t *sl = slot_at(p, i);
        c.q[i + 1u] = sl->q_deg;
        for (int j = 0; j < PB_JOINTS; j++) {
            c.cap[i][j] = target_speed(p, j, sl->speed_deg_s);
        }
    }
    /* (L6) A leg's targets for its joints are its scalar target's share,
     * cap_s |u_j|: the via rules (V1, V2, V4) then expect each joint to
     * leave or enter the leg at the speed it has there, not at its own
     * target (the other joints of a leg move slower than their vmax). */
    pb_leg_t leg[3];
    for (uint32_t i = 0u; i < c.known; i++) {
        if (leg_at(p, i)) {
            pb_leg_make(&leg[i], p->law, c.cap[i], c.q[i], c.q[i + 1u]);
            pb_leg_speeds(&leg[i], leg[i].cap_deg_s, c.cap[i]);
        }
    }
    if (leg_at(p, 0u)) {
        return plan_leg(p, &c, &leg[0]); /* (L3) */
    }
    pb_real_t s[PB_JOINTS], sg[PB_JOINTS], us[PB_JOINTS], ue[PB_JOINTS];
    uint8_t pass[PB_JOINTS];
    pb_seg_t seg[PB_JOINTS];
    int any = 0;
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t d = c.q[1][j] - c.q[0][j];
        sg[j] = pb_sign(d);
        s[j] = PB_FABS(d);
        us[j] = PB_FABS(p->plan_v_deg_s[j]);
    }
    pb_sync_stage_t stage;
    pb_sync_vias(&c, 0, us, ue, pass, (see == SEE_AHEAD) ? &stage : NULL); /* (R2) V1-V4 */
    pb_real_t longest = PB_R(0.0);
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t t = pb_sync_min_time(&c, j, us[j], ue[j]); /* (R3) */
        if (t < PB_R(0.0)) {
            return PB_ERR_INTERNAL;
        }
        if (t > longest) {
            longest = t;
        }
        stage.tmin_s[j] = t; /* pb_sync_ahead's Tmin of M_k where ue stays */
        any |= pass[j];
    }

    pb_real_t n = ticks_for(p, longest);
    if (see == SEE_AHEAD && any && pb_sync_ahead(&c, us, ue, pass, &stage, &n) != PB_OK) {
        return PB_ERR_INTERNAL;
    }
    const int rc = (c.known >= 2u && leg_at(p, 1u))
                       ? refit_into_leg(p, &c, &leg[1], s, us, ue, &n, seg) /* (L4) */
                       : refit(p, p->law, PB_JOINTS, s, us, ue, c.cap[0], &n, seg);
    if (rc != PB_OK) {
        return rc;
    }
    commit_out(p, n, seg, sg);
    return PB_OK;
}

/* ---- Planning context (planner.h T2, T3) ---- */

static int post_brakes(pb_planner_t *p);

/// Takes note of what the tick did (handoff.h H3, H4): a segment started
/// (the next one is now one further, and starts where the variant the
/// tick took ends), a stop answered (the waypoints it keeps).
static void reconcile(pb_planner_t *p)
{
    pb_handoff_t *h = &p->ho;
    const uint32_t started = h->started;
    PB_BARRIER();
    if (started != p->nx) { /* the tick started segment nx: started == nx + 1 */
        const int normal = pb_ho_has(h, PB_HO_NORMAL, p->nx) &&
                           h->run_buf == h->var_buf[PB_HO_NORMAL];
        const int next = !normal && pb_ho_has(h, PB_HO_NEXT, p->nx) &&
                         h->run_buf == h->var_buf[PB_HO_NEXT];
        const pb_slot_t *sl = slot_at(p, 0u);
        for (int j = 0; j < PB_JOINTS; j++) {
            p->plan_q_deg[j] = sl->q_deg[j];
            p->plan_v_deg_s[j] =
                normal ? p->norm_v_deg_s[j] : (next ? p->next_v_deg_s[j] : PB_R(0.0));
        }
        p->nx = started;
    }
    if (p->stop_wait && h->stop_ack == h->stop_req) {
        PB_BARRIER();
        p->wp_n = h->stop_n; /* what the tick decided (pb_stop predicted it) */
        p->pushed = p->wp_n;
        p->stop_wait = 0u;
    }
}

/// Prepares the segment just planned (p->out) as variant v of the next
/// segment: each joint's profile back from its compact form, signed by its
/// direction, its first piece prepared (piece.h), then published (H2).
static void prepare(pb_planner_t *p, int v)
{
    pb_prep_t *b = pb_ho_claim(&p->ho, v);
    const pb_slot_t *sl = slot_at(p, 0u);
    const pb_real_t dur = (pb_real_t)p->out.n_ticks * p->dt_s; /* as plan_slot fit it */
    for (int j = 0; j < PB_JOINTS; j++) {
        pb_seg_t seg;
        pb_seg_unpack(&p->law[j], &p->out.seg[j], pb_sign(sl->q_deg[j] - p->plan_q_deg[j]), dur,
                      &seg);
        pb_run_start(&b->run[j], &seg, p->plan_q_deg[j], p->cfg.ratio, p->dt_s);
        b->q_end_deg[j] = sl->q_deg[j];
        if (v == PB_HO_NORMAL) {
            p->norm_v_deg_s[j] = p->out.v_end_deg_s[j];
        } else if (v == PB_HO_NEXT) {
            p->next_v_deg_s[j] = p->out.v_end_deg_s[j];
        }
    }
    b->n_ticks = p->out.n_ticks;
    b->tag = sl->tag;
    pb_ho_publish(&p->ho, v, p->nx, PB_OK);
}

/// The next segment's to-rest variant (R5), if its waypoint is there and it
/// is not yet published; a failure is published too (the tick that needs
/// it returns it, as the starved plan in the tick did). Its result.
static int plan_rest(pb_planner_t *p)
{
    pb_handoff_t *h = &p->ho;
    if (p->wp_n == p->nx || pb_ho_has(h, PB_HO_REST, p->nx)) {
        return p->wp_n == p->nx ? PB_OK : (int)h->var_rc[PB_HO_REST];
    }
    const int rc = plan_slot(p, SEE_REST);
    if (rc == PB_OK) {
        prepare(p, PB_HO_REST);
    } else {
        pb_ho_publish(h, PB_HO_REST, p->nx, rc);
    }
    return rc;
}

/// The next segment's variants (T2). When P_{k+2} is known (or P_{k+1} and
/// the end of the stream), the lookahead variant is the one the tick will
/// take, so it alone is planned: one plan per segment while the stream
/// keeps ahead. With only P_{k+1} known, pb_push waits for P_{k+2}, and
/// pb_service (the segment may be due before it comes) plans the variant
/// that sees P_{k+1} only (sync.h: V1-V4, no E or V5). The to-rest variant
/// (R5) is planned while the waypoint after it is not yet known (a starved
/// tick only selects it), and when the other plan fails, so that the tick
/// still has a segment to start. The last segment of an ended stream is
/// the to-rest plan itself. A failure of the lookahead plans is returned
/// and not published: the caller decides (pb_push and pb_end_stream
/// refuse, pb_service publishes it).
static int plan_next(pb_planner_t *p, int may_wait)
{
    pb_handoff_t *h = &p->ho;
    /* After a quick stop nothing is planned again (until pb_init); a stop
     * keeps nx at least (wp_n >= nx). */
    if (p->qs_want || p->ho.qs_req != 0u || (int32_t)(p->wp_n - p->nx) <= 0) {
        return PB_OK;
    }
    if (pb_ho_has(h, PB_HO_NORMAL, p->nx)) {
        return (int)h->var_rc[PB_HO_NORMAL]; /* a failure stays (pb_service) */
    }
    const uint32_t have = p->wp_n - p->nx;
    const int ahead = have > 2u || (have == 2u && p->ended);
    /* pb_push waits for P_{k+2} only while the to-rest variant stands in:
     * if that failed, nothing could start the segment, so plan now. */
    const int wait = may_wait && pb_ho_has(h, PB_HO_REST, p->nx) &&
                     h->var_rc[PB_HO_REST] == PB_OK;
    /* (L1) P_{k+2} may still absorb the next push, and the lookahead plan
     * would then have seen it short: pb_push waits for P_{k+3} as it waits
     * for P_{k+2} (pb_service plans it if the segment is due first). */
    if (have == 3u && wait && !p->ended) {
        return PB_OK;
    }
    if (ahead || (have == 2u && !wait && !pb_ho_has(h, PB_HO_NEXT, p->nx))) {
        const int v = ahead ? PB_HO_NORMAL : PB_HO_NEXT;
        const int rc = plan_slot(p, ahead ? SEE_AHEAD : SEE_NEXT);
        if (rc == PB_OK) {
            prepare(p, v);
            return PB_OK;
        }
        (void)plan_rest(p); /* its own failure, if any, is published for the tick */
        return rc;
    }
    if (have == 2u && pb_ho_has(h, PB_HO_NEXT, p->nx)) {
        return (int)h->var_rc[PB_HO_NEXT];
    }
    const int rr = plan_rest(p);
    if (p->ended && rr == PB_OK) {
        for (int j = 0; j < PB_JOINTS; j++) {
            p->norm_v_deg_s[j] = PB_R(0.0); /* the last segment ends at rest */
        }
        pb_ho_alias(h, PB_HO_NORMAL, PB_HO_REST, p->nx);
    }
    return p->ended ? rr : PB_OK;
}

/// What wp does to the last waypoint's segment M_L (L1, L2).
enum {
    LEG_NONE = 0,    ///< wp starts an ordinary segment
    LEG_ABSORB = 1,  ///< M_L takes wp: it becomes (or grows as) a leg
    LEG_NEXT = 2     ///< M_L is a leg that cannot grow: wp starts a leg on its line
};

/// (L1, L2) wp lies on M_L's line beyond P_L (leg.h), has its target
/// speed, and its steps are short (pb_leg_step_max_deg: P_L -> wp, and
/// P_{L-1} -> P_L when M_L is no leg yet). M_L then takes it if it spans
/// fewer than PB_LEG_WP_MAX waypoints and is not planned in any variant
/// yet, nor seen where it is by a plan (L > nx; not the segment before it
/// seeing P_L alone, nor the lookahead plan of M_{L-2}); else, if M_L is a
/// leg, wp starts the next leg on its line.
static int leg_kind(const pb_planner_t *p, const pb_waypoint_t *wp)
{
    const pb_handoff_t *h = &p->ho;
    const uint32_t last = p->wp_n - 1u;
    const uint32_t span = p->wp_n == 0u ? 0u : p->leg_n[last % (uint32_t)PB_RING_CAP];
    if (p->wp_n == 0u || (span == 0u && (int32_t)(last - p->nx) <= 0)) {
        return LEG_NONE; /* (P_{L-1} is in the ring: M_L is the next segment or later) */
    }
    const pb_slot_t *b = &p->ring[last % (uint32_t)PB_RING_CAP];
    const pb_slot_t *a = &p->ring[(last - 1u) % (uint32_t)PB_RING_CAP];
    if (wp->speed_deg_s != b->speed_deg_s || !pb_leg_extends(a->q_deg, b->q_deg, wp->q_deg)) {
        return LEG_NONE;
    }
    pb_real_t cap[PB_JOINTS];
    for (int j = 0; j < PB_JOINTS; j++) {
        cap[j] = target_speed(p, j, wp->speed_deg_s);
    }
    pb_leg_t leg;
    pb_leg_make(&leg, p->law, cap, a->q_deg, wp->q_deg);
    const pb_real_t step_max = pb_leg_step_max_deg(&leg);
    if (!(pb_leg_dist_deg(b->q_deg, wp->q_deg) < step_max) ||
        (span == 0u && !(pb_leg_dist_deg(a->q_deg, b->q_deg) < step_max))) {
        return LEG_NONE;
    }
    const int open = (int32_t)(last - p->nx) > 0 &&
                     !(last == p->nx + 1u && pb_ho_has(h, PB_HO_NEXT, p->nx)) &&
                     !(last == p->nx + 2u && pb_ho_has(h, PB_HO_NORMAL, p->nx));
    if (open && (span == 0u ? 2u : span + 1u) <= PB_LEG_WP_MAX) {
        return LEG_ABSORB;
    }
    return span > 0u ? LEG_NEXT : LEG_NONE;
}

int pb_push(pb_planner_t *p, const pb_waypoint_t *wp)
{
    if (p == NULL || wp == NULL) {
        return PB_ERR_ARG;
    }
    if (p->ended) {
        return PB_ERR_STATE;
    }
    if (p->wp_n - p->ho.done >= (uint32_t)PB_RING_CAP) {
        return PB_ERR_FULL;
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        if (!finite_real(wp->q_deg[j]) || PB_FABS(wp->q_deg[j]) > PB_Q_MAX_DEG) {
            return PB_ERR_ARG;
        }
    }
    if (!finite_real(wp->speed_deg_s) || wp->speed_deg_s < PB_R(0.0)) {
        return PB_ERR_ARG;
    }
    reconcile(p);
    const int kind = leg_kind(p, wp);
    if (kind == LEG_ABSORB) { /* (L1) the last segment becomes (or grows as) a leg */
        const uint32_t last = (p->wp_n - 1u) % (uint32_t)PB_RING_CAP;
        pb_slot_t *tail = &p->ring[last];
        for (int j = 0; j < PB_JOINTS; j++) {
            tail->q_deg[j] = wp->q_deg[j];
        }
        tail->tag = wp->tag;
        p->leg_n[last] = (uint8_t)(p->leg_n[last] == 0u ? 2u : p->leg_n[last] + 1u);
        return PB_OK;
    }
    pb_slot_t *sl = &p->ring[p->wp_n % (uint32_t)PB_RING_CAP];
    for (int j = 0; j < PB_JOINTS; j++) {
        sl->q_deg[j] = wp->q_deg[j];
    }
    sl->speed_deg_s = wp->speed_deg_s;
    sl->tag = wp->tag;
    p->leg_n[p->wp_n % (uint32_t)PB_RING_CAP] = (uint8_t)(kind == LEG_NEXT ? 1u : 0u); /* (L2) */
    p->wp_n++;
    const int rc = plan_next(p, 1);
    if (rc != PB_OK) {
        p->wp_n--; /* plan_slot commits nothing on error */
        return rc;
    }
    p->pushed = p->wp_n;
    return PB_OK;
}

int pb_end_stream(pb_planner_t *p)
{
    if (p == NULL) {
        return PB_ERR_ARG;
    }
    if (p->ended) {
        return PB_OK;
    }
    /* A refused end (the last segment to rest would be too long, PB_ERR_RANGE)
     * changes nothing, like a refused push: the stream stays open. */
    reconcile(p);
    p->ended = 1u;
    const int rc = plan_next(p, 0);
    if (rc != PB_OK) {
        p->ended = 0u;
    }
    return rc;
}

int pb_service(pb_planner_t *p)
{
    if (p == NULL) {
        return PB_ERR_ARG;
    }
    reconcile(p);
    if (p->qs_want) {
        return post_brakes(p);
    }
    const int rc = plan_next(p, 0);
    if (rc != PB_OK) {
        /* A lookahead plan no push can be refused for any more: the tick
         * returns it when the segment is due. */
        pb_ho_publish(&p->ho, (p->wp_n - p->nx > 2u || p->ended) ? PB_HO_NORMAL : PB_HO_NEXT,
                      p->nx, rc);
    }
    return rc;
}

/// Controlled stop (planner.h): keep the segment running and the one that
/// brings it to rest, drop the rest, and end the stream there.
///
///   running segment ends at rest     -> keep it alone, nothing to plan
///   running segment ends at speed    -> keep it and the next, to rest
///   between segments, at speed       -> keep the next, to rest
///   at rest (starved, or not started) -> keep nothing: finished where it is
///
/// The next segment starts at plan_v, the speed the running (or last)
/// segment ends with, so in all four cases the stream keeps nx + (plan_v
/// != 0) segments, the last of them the next one's to-rest variant (R5),
/// planned ahead (T2). The tick decides the same at its next boundary from
/// its own state (T3); should it have started a segment in between, its
/// answer is taken (reconcile). A segment that has started is never
/// replanned. If the to-rest variant cannot be planned, nothing changes.
int pb_stop(pb_planner_t *p)
{
    if (p == NULL) {
        return PB_ERR_ARG;
    }
    reconcile(p);
    if (p->stopped) {
        return PB_OK; /* already stopping: the same stop again */
    }
    int at_speed = 0;
    for (int j = 0; j < PB_JOINTS; j++) {
        at_speed |= p->plan_v_deg_s[j] != PB_R(0.0);
    }
    if (at_speed) {
        const int rc = plan_rest(p);
        if (rc != PB_OK) {
            return rc;
        }
    }
    const uint32_t keep = p->nx + (at_speed ? 1u : 0u);
    if (p->wp_n > keep) {
        p->wp_n = keep;
    }
    p->pushed = p->wp_n;
    p->ended = 1u;
    p->stopped = 1u;
    p->stop_wait = 1u;
    pb_ho_post(&p->ho.stop_req);
    return PB_OK;
}

/// Posts the quick stop's brakes (pb_quick_stop): one brake per joint
/// (brake.h) from the last setpoint's state, which is where the joint is at
/// t = 0; the ticks after it are at t = k dt, k = 1, 2, ... That state is
/// read under the tick's seqlock (handoff.h sp_seq): the brakes are tagged
/// with the sequence they start from, and the tick takes them only if no
/// setpoint came after it (else pb_service plans them again). The jerk
/// J = amax / t_ramp with t_ramp = max(min_ramp_ticks, 2) dt keeps every
/// acceleration ramp of the brake at least 2 ticks long (|da| <= amax / 2
/// per tick, no step at the servo's resolution), and J <= jmax keeps a
/// configured jerk limit. The joints are not synchronised: each stops as
/// fast as it can, so the arm leaves the path.
static int post_brakes(pb_planner_t *p)
{
    pb_handoff_t *h = &p->ho;
    if (h->qs_req != h->qs_ack) {
        return PB_OK; /* posted, not yet answered */
    }
    PB_BARRIER();
    if (h->qs_req != 0u && h->qs_taken) {
        p->qs_want = 0u;
        p->wp_n = h->done; /* the tick's: no segment after the brakes */
        p->pushed = p->wp_n;
        return PB_OK;
    }
    const uint32_t seq = pb_ho_read_begin(h);
    pb_real_t q[PB_JOINTS], v[PB_JOINTS], a[PB_JOINTS];
    for (int j = 0; j < PB_JOINTS; j++) {
        q[j] = p->pos_deg[j];
        v[j] = p->vel_deg_s[j];
        a[j] = p->acc_deg_s2[j];
    }
    if (!pb_ho_read_ok(h, seq)) {
        return PB_OK; /* being written, or torn by a tick: next time (pb_service) */
    }
    const uint32_t m = p->cfg.min_ramp_ticks > 2u ? p->cfg.min_ramp_ticks : 2u;
    const pb_real_t t_ramp = (pb_real_t)m * p->dt_s;
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t amax = p->cfg.amax_deg_s2[j];
        const pb_real_t jmax = p->cfg.jmax_deg_s3[j];
        pb_real_t jerk = amax / t_ramp;
        if (jmax > PB_R(0.0) && jmax < jerk) {
            jerk = jmax;
        }
        pb_brake_plan(&p->brake[j], q[j], v[j], a[j], amax, jerk, p->cfg.vmax_deg_s[j]);
        pb_brake_set_ticks(&p->brake[j], p->dt_s);
    }
    h->qs_seq = seq;
    pb_ho_post(&h->qs_req);
    return PB_OK;
}

int pb_quick_stop(pb_planner_t *p)
{
    if (p == NULL) {
        return PB_ERR_ARG;
    }
    reconcile(p);
    if (p->qs_want || p->braking) {
        return PB_OK; /* already the fastest stop */
    }
    /* Every queued waypoint is dropped at once (planner.h): the tick takes
     * no segment after the brakes. */
    p->wp_n = p->ho.done;
    p->pushed = p->wp_n;
    p->ended = 1u;
    p->stopped = 1u;
    p->qs_want = 1u;
    return post_brakes(p);
}

uint32_t pb_free_slots(const pb_planner_t *p)
{
    if (p == NULL) {
        return 0u;
    }
    /* The tick may have finished a segment a quick stop is about to drop
     * (wp_n already dropped it): never more than PB_RING_CAP. */
    const uint32_t used = p->wp_n - p->ho.done;
    return used > (uint32_t)PB_RING_CAP ? (uint32_t)PB_RING_CAP : (uint32_t)PB_RING_CAP - used;
}

/* ---- Tick context (planner.h T1, T3, T4) ---- */

/// One tick of a quick stop: every joint's brake at t = brake_tick * dt
/// (formed from whole ticks, pb_brake_eval_tick); PB_FINISHED on the tick
/// all are at rest (each exactly at its rest position, v = a = 0), after
/// which pb_tick() holds it.
static int brake_step(pb_planner_t *p, pb_setpoint_t *out)
{
    if (p->brake_tick < UINT32_MAX) {
        p->brake_tick++;
    }
    int moving = 0;
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_brake_t *b = &p->brake[j];
        const pb_kin_t k = pb_brake_eval_tick(b, p->brake_tick, p->dt_s);
        out->q_deg[j] = b->q0_deg + k.s_deg; /* from t = duration on: pb_brake_rest_deg() */
        out->v_deg_s[j] = k.v_deg_s;
        out->a_deg_s2[j] = k.a_deg_s2;
        p->pos_deg[j] = out->q_deg[j];
        p->vel_deg_s[j] = k.v_deg_s;
        p->acc_deg_s2[j] = k.a_deg_s2;
        moving |= !pb_brake_done_tick(b, p->brake_tick, p->dt_s);
    }
    if (!moving) {
        p->braking = 0u; /* at rest: pb_tick() holds pos_deg from now on */
        return PB_FINISHED;
    }
    return PB_RUNNING;
}

/// The commands posted since the last tick (handoff.h H4), quick stop
/// first: it takes the brakes if they start from the last setpoint; a stop
/// decides how many segments run (pb_stop's table) from the tick's own
/// state, which is what pb_stop predicted unless a segment started since.
static void take_commands(pb_planner_t *p)
{
    pb_handoff_t *h = &p->ho;
    const uint32_t qs = h->qs_req;
    if (qs != h->qs_ack) {
        PB_BARRIER();
        const int take = !p->braking && h->qs_seq == h->sp_seq;
        if (take) {
            p->braking = 1u;
            p->brake_tick = 0u;
            p->active = 0u;
            p->seg_tick = 0u;
            p->stopping = 1u;
            p->stop_n = h->done;
        }
        h->qs_taken = (uint8_t)(take || p->braking);
        pb_ho_ack(&h->qs_ack, qs);
    }
    const uint32_t st = h->stop_req;
    if (st != h->stop_ack) {
        if (!p->stopping) {
            const pb_prep_t *run = &h->buf[h->run_buf];
            int at_speed = 0;
            for (int j = 0; j < PB_JOINTS; j++) {
                at_speed |= p->active ? run->run[j].seg.ue_deg_s > PB_R(0.0)
                                      : p->vel_deg_s[j] != PB_R(0.0);
            }
            p->stopping = 1u;
            p->stop_rest = (uint8_t)at_speed;
            p->stop_n = h->started + (at_speed ? 1u : 0u);
        }
        h->stop_n = p->stop_n;
        pb_ho_ack(&h->stop_ack, st);
    }
}

/// Starts the segment due if one is prepared (T1: a selection). PB_OK,
/// the error of its plan, or PB_ERR_LATE (T4, from speed: nothing changes).
static int start_due(pb_planner_t *p)
{
    pb_handoff_t *h = &p->ho;
    const uint32_t k = h->done;
    if (!(p->stopping ? k < p->stop_n : k < p->pushed)) {
        return PB_OK;
    }
    int rc;
    const int v = pb_ho_pick(h, k, p->stopping && p->stop_rest && k + 1u == p->stop_n, &rc);
    if (v >= 0 && rc != PB_OK) {
        return rc;
    }
    if (v < 0) {
        for (int j = 0; j < PB_JOINTS; j++) {
            if (p->vel_deg_s[j] != PB_R(0.0)) {
                return PB_ERR_LATE;
            }
        }
        return PB_OK; /* from rest: hold until it is ready */
    }
    (void)pb_ho_start(h, v, k);
    p->active = 1u;
    p->seg_tick = 0u;
    return PB_OK;
}

/// The tick itself, between the seqlock's two increments.
static int tick_body(pb_planner_t *p, pb_setpoint_t *out)
{
    pb_handoff_t *h = &p->ho;
    p->tick++;
    out->tick = p->tick;
    out->reached = 0u;
    out->reached_tag = 0u;
    if (p->braking) {
        return brake_step(p, out); /* quick stop (pb_quick_stop) */
    }
    const int ended = p->stopping || p->ended;
    if (!p->active) {
        for (int j = 0; j < PB_JOINTS; j++) {
            out->q_deg[j] = p->pos_deg[j];
            out->v_deg_s[j] = PB_R(0.0);
            out->a_deg_s2[j] = PB_R(0.0);
            p->vel_deg_s[j] = PB_R(0.0);
            p->acc_deg_s2[j] = PB_R(0.0);
        }
        const int more = p->stopping ? h->done < p->stop_n : h->done < p->pushed;
        return (ended && !more) ? PB_FINISHED : PB_STARVED;
    }
    const pb_prep_t *sl = &h->buf[h->run_buf];
    p->seg_tick++;
    if (p->seg_tick >= sl->n_ticks) {
        /* (R3) the last tick of a segment is the waypoint itself. */
        for (int j = 0; j < PB_JOINTS; j++) {
            out->q_deg[j] = sl->q_end_deg[j];
            out->v_deg_s[j] = sl->run[j].seg.sign * sl->run[j].seg.ue_deg_s;
            out->a_deg_s2[j] = PB_R(0.0);
            p->pos_deg[j] = sl->q_end_deg[j];
            p->vel_deg_s[j] = out->v_deg_s[j];
            p->acc_deg_s2[j] = PB_R(0.0);
        }
        out->reached = 1u;
        out->reached_tag = sl->tag;
        p->active = 0u;
        const uint32_t done = h->done + 1u;
        h->done = done;
        if (p->stopping ? done < p->stop_n : done < p->pushed) {
            return PB_RUNNING;
        }
        return ended ? PB_FINISHED : PB_STARVED;
    }
    pb_run_t *run = h->buf[h->run_buf].run;
    pb_run_ticks(run, p->seg_tick, p->cfg.ratio, p->dt_s, out->q_deg, out->v_deg_s, out->a_deg_s2);
    for (int j = 0; j < PB_JOINTS; j++) {
        p->pos_deg[j] = out->q_deg[j];
        p->vel_deg_s[j] = out->v_deg_s[j];
        p->acc_deg_s2[j] = out->a_deg_s2[j];
    }
    return PB_RUNNING;
}

int pb_tick(pb_planner_t *p, pb_setpoint_t *out)
{
    if (p == NULL || out == NULL) {
        return PB_ERR_ARG;
    }
    take_commands(p);
    if (!p->braking && !p->active) {
        const int rc = start_due(p);
        if (rc != PB_OK) {
            return rc;
        }
    }
    pb_ho_write_begin(&p->ho); /* the setpoint state is being written */
    const int rc = tick_body(p, out);
    pb_ho_write_end(&p->ho);
    return rc;
}

int pb_step(pb_planner_t *p, pb_setpoint_t *out)
{
    if (p == NULL || out == NULL) {
        return PB_ERR_ARG;
    }
    (void)pb_service(p); /* its error, if any, is the tick's when it matters */
    return pb_tick(p, out);
}
