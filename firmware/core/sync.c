/// Via speeds and profiles chosen once the common duration is known: the
/// rules E, V4', V4k, V5, R4' and R6 of sync.h (issue 10 part 1).
#include "parablend/sync.h"
#include "parablend/via.h"
#include "parablend/bisect.h"
#include "parablend/core_error.h"

pb_real_t pb_sync_ticks(uint32_t rate_hz, pb_real_t dur_s)
{
    const pb_real_t x = dur_s * (pb_real_t)rate_hz;
    const pb_real_t n = PB_CEIL(x - PB_R(1e-9) - x * PB_TICK_REL);
    return n < PB_R(1.0) ? PB_R(1.0) : n;
}

/// Signed move of joint j over M_{k+lvl} (q[lvl] -> q[lvl + 1]).
static pb_real_t move_of(const pb_sync_ctx_t *c, int lvl, int j)
{
    return c->q[lvl + 1][j] - c->q[lvl][j];
}

/// Lower bound of M_{k+lvl+1}'s duration for V4 (sec. 3): joints that start
/// it from rest need their own shortest time, the others distance / vmax.
static pb_real_t next_lower_bound(const pb_sync_ctx_t *c, int lvl)
{
    pb_real_t t = PB_R(0.0);
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t dn = move_of(c, lvl + 1, j);
        const pb_real_t sn = PB_FABS(dn);
        pb_real_t lj;
        if (pb_sign(move_of(c, lvl, j)) * pb_sign(dn) > PB_R(0.0)) {
            lj = sn / c->vmax_deg_s[j];
        } else {
            const pb_real_t capn = c->cap[lvl + 1][j];
            const pb_real_t ue = pb_via_reach(&c->law[j], PB_R(0.0), sn, capn);
            lj = pb_seg_min_time(&c->law[j], PB_R(0.0), ue, sn, capn, NULL);
        }
        t = pb_maxr(t, lj);
    }
    return (t > PB_R(0.0)) ? pb_sync_ticks(c->rate_hz, t) * c->dt_s : PB_R(0.0);
}

/// The via rule's input (via.h) for joint j at P_{k+lvl}: V4 against
/// t_next, leaving M_{k+lvl+1} at ue_next (0 t_next: V1-V3 only).
static pb_via_in_t via_in(const pb_sync_ctx_t *c, int lvl, int j, pb_real_t u_prev,
                          pb_real_t t_next, pb_real_t ue_next)
{
    pb_via_in_t in;
    in.u_prev_deg_s = u_prev;
    in.s_deg = PB_FABS(move_of(c, lvl, j));
    in.s_next_deg = PB_FABS(move_of(c, lvl + 1, j));
    in.cap_deg_s = c->cap[lvl][j];
    in.cap_next_deg_s = c->cap[lvl + 1][j];
    in.t_next_s = t_next;
    in.ue_next_deg_s = ue_next;
    return in;
}

void pb_sync_memo_init(pb_sync_memo_t *m)
{
    m->valid = 0u;
    for (int j = 0; j < PB_JOINTS; j++) {
        m->tm_us_deg_s[j] = PB_R(-1.0); /* no speed: no Tmin kept */
    }
}

/// Whether the memo holds the stages at P_{k+lvl} (its key: both moves and
/// targets, compared by value); else it is keyed to them (the caller then
/// solves and stores the stages). 1 for a hit.
static int memo_find(const pb_sync_ctx_t *c, int lvl, pb_sync_memo_t *m)
{
    int hit = m->valid;
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t d0 = move_of(c, lvl, j), d1 = move_of(c, lvl + 1, j);
        const pb_real_t c0 = c->cap[lvl][j], c1 = c->cap[lvl + 1][j];
        hit = hit && m->d0_deg[j] == d0 && m->d1_deg[j] == d1 && m->cap0_deg_s[j] == c0 &&
              m->cap1_deg_s[j] == c1;
        m->d0_deg[j] = d0;
        m->d1_deg[j] = d1;
        m->cap0_deg_s[j] = c0;
        m->cap1_deg_s[j] = c1;
    }
    m->valid = (uint8_t)hit; /* valid again once the stages are stored */
    return hit;
}

void pb_sync_vias(const pb_sync_ctx_t *c, int lvl, const pb_real_t us[PB_JOINTS],
                  pb_real_t ue[PB_JOINTS], uint8_t pass[PB_JOINTS], pb_sync_stage_t *st)
{
    const int known = (uint32_t)lvl + 2u <= c->known;
    pb_sync_memo_t *m = known ? c->memo : NULL;
    const int hit = m != NULL && memo_find(c, lvl, m);
    int any = 0;
    for (int j = 0; j < PB_JOINTS; j++) {
        ue[j] = PB_R(0.0);
        pass[j] = 0u;
        if (st != NULL) {
            st->stop_cap_deg_s[j] = st->free_deg_s[j] = PB_R(0.0);
        }
        if (hit) {
            pass[j] = m->pass[j];
        } else if (known) {
            const pb_real_t sg = pb_sign(move_of(c, lvl, j));
            pass[j] = (uint8_t)(sg != PB_R(0.0) && sg == pb_sign(move_of(c, lvl + 1, j)));
        }
        any |= pass[j];
    }
    /* V1-V2 and V4 from the memo, or solved (and stored); V3 from us. */
    const pb_real_t t_next = (any && !hit) ? next_lower_bound(c, lvl) : PB_R(0.0);
    for (int j = 0; j < PB_JOINTS; j++) {
        if (!pass[j]) {
            continue;
        }
        /* pb_via_speed, by its stages (via.h) */
        const pb_trans_law_t *law = &c->law[j];
        const pb_real_t s = PB_FABS(move_of(c, lvl, j));
        pb_real_t u2, u4;
        if (hit) {
            u2 = m->stop_cap_deg_s[j];
            u4 = m->next_fit_deg_s[j];
        } else {
            const pb_via_in_t in = via_in(c, lvl, j, us[j], t_next, c->cap[lvl + 1][j]);
            u2 = pb_via_stop_cap(law, &in);
            u4 = pb_via_next_fit(law, &in, u2);
        }
        /* V3 from the speed it was last solved from, if the same */
        if (!(hit && us[j] == m->u_prev_deg_s[j])) {
            ue[j] = pb_via_reach(law, us[j], s, u4);
        } else {
            ue[j] = m->reach_deg_s[j];
        }
        if (m != NULL) {
            m->u_prev_deg_s[j] = us[j];
            m->reach_deg_s[j] = ue[j];
        }
        if (st != NULL) {
            st->stop_cap_deg_s[j] = u2;
            st->free_deg_s[j] = (u4 == u2) ? ue[j] : pb_via_reach(law, us[j], s, u2);
        }
        if (m != NULL && !hit) {
            m->stop_cap_deg_s[j] = u2;
            m->next_fit_deg_s[j] = u4;
        }
    }
    if (m != NULL && !hit) {
        for (int j = 0; j < PB_JOINTS; j++) {
            m->pass[j] = pass[j];
        }
        m->valid = 1u;
    }
}

/// pb_seg_min_time of joint j over M_{k+lvl} from us to ue: the memo's if
/// it holds these inputs, else solved, and kept if `keep` (E's, M_{k+1},
/// which the next segment's plan asks for again as its M_k).
static pb_real_t tmin_of(const pb_sync_ctx_t *c, int lvl, int j, pb_real_t us, pb_real_t ue,
                         int keep)
{
    const pb_real_t s = PB_FABS(move_of(c, lvl, j)), cap = c->cap[lvl][j];
    pb_sync_memo_t *m = c->memo;
    if (m != NULL && m->tm_us_deg_s[j] == us && m->tm_ue_deg_s[j] == ue &&
        m->tm_dist_deg[j] == s && m->tm_cap_deg_s[j] == cap) {
        return m->tm_time_s[j];
    }
    const pb_real_t t = pb_seg_min_time(&c->law[j], us, ue, s, cap, NULL);
    if (m != NULL && keep) {
        m->tm_us_deg_s[j] = us;
        m->tm_ue_deg_s[j] = ue;
        m->tm_dist_deg[j] = s;
        m->tm_cap_deg_s[j] = cap;
        m->tm_time_s[j] = t;
    }
    return t;
}

pb_real_t pb_sync_min_time(const pb_sync_ctx_t *c, int j, pb_real_t us, pb_real_t ue)
{
    return tmin_of(c, 0, j, us, ue, 0);
}

/// (R3) ticks of M_{k+lvl} with speeds us -> ue, and each joint's Tmin;
/// *longest the largest Tmin. A joint whose ue equals was[j] keeps the
/// tm[j] it has (its Tmin for was[j], the same inputs; was NULL: none).
/// PB_OK or PB_ERR_INTERNAL.
static int min_ticks(const pb_sync_ctx_t *c, int lvl, const pb_real_t us[PB_JOINTS],
                     const pb_real_t ue[PB_JOINTS], const pb_real_t *was, pb_real_t tm[PB_JOINTS],
                     pb_real_t *n, pb_real_t *longest)
{
    pb_real_t t = PB_R(0.0);
    for (int j = 0; j < PB_JOINTS; j++) {
        if (was == NULL || ue[j] != was[j]) {
            tm[j] = tmin_of(c, lvl, j, us[j], ue[j], lvl == 1);
        }
        if (tm[j] < PB_R(0.0)) {
            return PB_ERR_INTERNAL;
        }
        t = pb_maxr(t, tm[j]);
    }
    *n = pb_sync_ticks(c->rate_hz, t);
    *longest = t;
    return 0;
}

/// How near (relative) V5's Tmin may come to the duration it is compared
/// with before the unreplayed no-dip root is replayed to the bisection's
/// bits: far above what a few ulps of the root move Tmin by in the type.
#ifdef PB_REAL_FLOAT
#define V5_EDGE PB_R(1e-4)
#else
#define V5_EDGE PB_R(1e-9)
#endif

static pb_real_t no_dip_search(const pb_trans_law_t *law, pb_real_t w, pb_real_t x,
                               pb_real_t s_deg, pb_real_t dur_s, int bits);

int pb_sync_ahead(const pb_sync_ctx_t *c, const pb_real_t us[PB_JOINTS], pb_real_t ue[PB_JOINTS],
                  const uint8_t pass[PB_JOINTS], const pb_sync_stage_t *st, pb_real_t *n_ticks)
{
    pb_real_t ue2[PB_JOINTS], uv[PB_JOINTS], tm[PB_JOINTS], n2, t2max, n, tmax;
    uint8_t pass2[PB_JOINTS];
    /* (E) V1-V3 at P_k (kept by pb_sync_vias: V1-V2, u2, do not depend on
     * t_next or ue_next, so once for R2, E and V4'), today's via speeds at
     * P_{k+1} from there, M_{k+1}'s ticks. */
    const pb_real_t *u2 = st->stop_cap_deg_s, *u0 = st->free_deg_s;
    pb_sync_vias(c, 1, u0, ue2, pass2, NULL);
    if (min_ticks(c, 1, u0, ue2, NULL, tm, &n2, &t2max) != 0) {
        return PB_ERR_INTERNAL;
    }
    const pb_real_t T2 = (t2max > PB_R(0.0)) ? n2 * c->dt_s : PB_R(0.0);
    /* (V4') V4 against T2, leaving M_{k+1} at the joint's own estimated speed. */
    for (int j = 0; j < PB_JOINTS; j++) {
        uv[j] = PB_R(0.0);
        if (pass[j]) {
            const pb_via_in_t in = via_in(c, 0, j, us[j], T2, ue2[j]);
            const pb_real_t u4 = pb_via_next_fit(&c->law[j], &in, u2[j]);
            /* V3 of an unchanged u2 is u0 */
            uv[j] = (u4 == u2[j]) ? u0[j] : pb_via_reach(&c->law[j], us[j], in.s_deg, u4);
        }
    }
    /* M_k's Tmin with today's via speeds is the planner's (st->tmin_s). */
    for (int j = 0; j < PB_JOINTS; j++) {
        tm[j] = st->tmin_s[j];
    }
    if (min_ticks(c, 0, us, uv, ue, tm, &n, &tmax) != 0) {
        return PB_ERR_INTERNAL;
    }
    /* (V4k) M_k keeps the duration today's via speeds give it. */
    const pb_real_t n_t = *n_ticks;
    if (n > n_t) {
        const pb_real_t t_keep = n_t * c->dt_s * (PB_R(1.0) + PB_EPS);
        pb_real_t was[PB_JOINTS];
        for (int j = 0; j < PB_JOINTS; j++) {
            was[j] = uv[j];
            if (pass[j] && tm[j] > t_keep) {
                uv[j] = pb_maxr(uv[j], ue[j]);
            }
        }
        if (min_ticks(c, 0, us, uv, was, tm, &n, &tmax) != 0) {
            return PB_ERR_INTERNAL;
        }
    }
    /* (V5) no dip ahead, towards the estimated speed at P_{k+1}. */
    const pb_real_t t_n = n * c->dt_s * (PB_R(1.0) + PB_EPS);
    for (int j = 0; j < PB_JOINTS; j++) {
        if (!pass[j] || !(ue2[j] > PB_R(0.0))) {
            continue;
        }
        const pb_trans_law_t *law = &c->law[j];
        const pb_real_t s1 = PB_FABS(move_of(c, 1, j)), s = PB_FABS(move_of(c, 0, j));
        /* The search's root without its replay: it only moves x by a few
         * ulps, which matters where "M_k does not grow" (t <= t_n) is
         * within V5_EDGE of flipping: there the bisection's own bits. */
        for (int bits = 0; bits < 2; bits++) {
            pb_real_t x = no_dip_search(law, ue2[j], uv[j], s1, T2, bits);
            if (!(x < uv[j])) {
                break;
            }
            x = pb_via_reach(law, us[j], s, x);
            const pb_real_t t = pb_seg_min_time(law, us[j], x, s, c->cap[0][j], NULL);
            if (!bits && !(PB_FABS(t - t_n) > V5_EDGE * t_n)) {
                continue;
            }
            if (t >= PB_R(0.0) && t <= t_n) {
                uv[j] = x;
            }
            break;
        }
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        ue[j] = uv[j];
    }
    *n_ticks = n;
    return 0;
}

pb_real_t pb_sync_d_min(const pb_trans_law_t *law, pb_real_t w, pb_real_t x, pb_real_t dur_s)
{
    const pb_real_t m = pb_minr(w, x), M = pb_maxr(w, x);
    return m * dur_s + PB_R(0.5) * pb_trans_time(law, M - m) * (M - m);
}

/// What the no-dip bisection searches over.
typedef struct {
    const pb_trans_law_t *law;
    pb_real_t w, s_tol, dur;
} nodip_ctx_t;

static int no_dip_holds(const void *ctx, pb_real_t x)
{
    const nodip_ctx_t *n = (const nodip_ctx_t *)ctx;
    return pb_sync_d_min(n->law, n->w, x, n->dur) <= n->s_tol;
}

/// Where no_dip_holds changes on [0, x], in closed form; 0 where the jerk
/// term binds (then the bisection). With g(y) = Tt(y) y / 2, the largest of
/// y^2 / (2 abar), F y / 2 and sqrt(K) y^(3/2) / 2 (profile.h), d_m is
/// x dur + g(w - x) below w and w dur + g(x - w) above it: convex on each
/// side, so with 0 holding and x failing it changes once, and with
/// r = s_tol - w dur:
///   r >= 0 (w holds): above w, at y = x - w, the smallest of the terms'
///     roots of g(y) = r: sqrt(2 abar r) and 2 r / F;
///   r < 0: below w, at y = w - x, the largest of the lower roots of
///     term - dur y = r: -2 r / (dur + sqrt(dur^2 + 2 r / abar)) (without
///     cancellation) and -r / (dur - F / 2).
/// Good to a few ulps: pb_bisect_replay_near checks it and makes the result
/// the bisection's to the bit.
static int no_dip_root(const nodip_ctx_t *n, pb_real_t *root, pb_real_t *tol)
{
    const pb_trans_law_t *law = n->law;
    const pb_real_t r = n->s_tol - n->w * n->dur, F = law->floor_s;
    pb_real_t y;
    if (r >= PB_R(0.0)) {
        y = PB_SQRT(PB_R(2.0) * law->amean_deg_s2 * r);
        if (F > PB_R(0.0)) {
            y = pb_minr(y, PB_R(2.0) * r / F);
        }
    } else {
        const pb_real_t disc = n->dur * n->dur + PB_R(2.0) * r / law->amean_deg_s2;
        if (!(disc >= PB_R(0.0))) {
            return 0;
        }
        y = PB_R(-2.0) * r / (n->dur + PB_SQRT(disc));
        if (F > PB_R(0.0)) {
            const pb_real_t slack = n->dur - PB_R(0.5) * F;
            if (!(slack > PB_R(0.0))) {
                return 0;
            }
            y = pb_maxr(y, -r / slack);
        }
    }
    /* d_m's slope in x there: g'(y) is y / abar, F / 2 (whichever term
     * binds), and dur - g'(y) below w. d_m is rounded to a few ulps of
     * s_tol, which moves where pred changes by that over the slope. */
    pb_real_t e;
    const pb_real_t tt = pb_trans_time_e(law, y, &e);
    const pb_real_t g1 = (e == PB_R(1.0)) ? y / law->amean_deg_s2 : PB_R(0.5) * tt;
    const pb_real_t slope = PB_FABS((r >= PB_R(0.0)) ? g1 : n->dur - g1);
    *root = (r >= PB_R(0.0)) ? n->w + y : n->w - y;
    if (e == PB_R(0.5) || !(slope > PB_R(0.0))) { /* the jerk term binds: no closed form */
        return 0;
    }
    *tol = PB_R(64.0) * PB_ROOT_ULP * (PB_FABS(*root) + (n->s_tol + n->w * n->dur) / slope);
    return 1;
}

/// pb_sync_no_dip; bits 0: where the closed form holds, its root itself
/// (a few ulps from the bisection's, inside [0, x] and holding), for V5,
/// which replays it only where a decision it feeds is near its edge.
static pb_real_t no_dip_search(const pb_trans_law_t *law, pb_real_t w, pb_real_t x,
                               pb_real_t s_deg, pb_real_t dur_s, int bits)
{
    const nodip_ctx_t n = {law, w, s_deg + PB_EPS * (PB_R(1.0) + s_deg), dur_s};
    if (no_dip_holds(&n, x) || !no_dip_holds(&n, PB_R(0.0))) {
        return x;
    }
    pb_real_t root, tol;
    if (!no_dip_root(&n, &root, &tol)) {
        return pb_bisect_keep_lo(no_dip_holds, &n, PB_R(0.0), x, PB_BISECT_STEPS);
    }
    if (!bits && root > PB_R(0.0) && root < x && no_dip_holds(&n, root)) {
        return root;
    }
    /* The root is good to a few ulps, the bisection's resolution finer:
     * its last steps, within tol of the root, evaluate d_m. */
    return pb_bisect_replay_near(no_dip_holds, &n, PB_R(0.0), x, PB_BISECT_STEPS, root, tol);
}

pb_real_t pb_sync_no_dip(const pb_trans_law_t *law, pb_real_t w, pb_real_t x, pb_real_t s_deg,
                         pb_real_t dur_s)
{
    return no_dip_search(law, w, x, s_deg, dur_s, 1);
}

/// R6 for a hump (c > M): no cruise, both transitions at one mean
/// acceleration a = (2c - us - ue)/T. With v = s/T, covering s means
/// 2 (c - v)^2 = (v - us)^2 + (v - ue)^2 (the larger root of sync.h's
/// quadratic without its cancellation, which in float loses c entirely
/// for a hump of a few 1e-3 deg/s), t1 = T (c - us)/(2c - us - ue).
static void stretch_hump(const pb_trans_law_t *law, pb_seg_t *seg, pb_real_t s, pb_real_t T,
                         pb_real_t cap)
{
    const pb_real_t us = seg->us_deg_s, ue = seg->ue_deg_s;
    const pb_real_t v = s / T, du = v - us, dv = v - ue;
    const pb_real_t p = PB_SQRT(PB_R(0.5) * (du * du + dv * dv));
    const pb_real_t den = PB_R(2.0) * p + du + dv;
    if (!(den > PB_R(0.0))) {
        return;
    }
    const pb_real_t c = v + p;
    const pb_real_t t1 = T * (p + du) / den, t2 = T * (p + dv) / den;
    if (c > cap || t1 < pb_trans_time(law, c - us) || t2 < pb_trans_time(law, c - ue)) {
        return;
    }
    seg->c_deg_s = c;
    seg->ta_s = PB_R(0.0);
    seg->t1_s = t1;
    seg->tc_s = PB_R(0.0);
    seg->t2_s = t2;
}

void pb_sync_stretch(const pb_trans_law_t *law, pb_seg_t *seg, pb_real_t s_deg, pb_real_t dur_s,
                     pb_real_t cap_deg_s)
{
    const pb_real_t us = seg->us_deg_s, ue = seg->ue_deg_s, c = seg->c_deg_s;
    const pb_real_t m = pb_minr(us, ue), M = pb_maxr(us, ue);
    if (!(M - m > PB_R(0.0))) {
        return;
    }
    if (c > M * (PB_R(1.0) + PB_R(1e-9)) + PB_R(1e-12)) {
        stretch_hump(law, seg, s_deg, dur_s, cap_deg_s);
        return;
    }
    const pb_real_t tt = pb_trans_time(law, M - m);
    const pb_real_t dm = m * dur_s + PB_R(0.5) * tt * (M - m);
    const pb_real_t dM = M * dur_s - PB_R(0.5) * tt * (M - m);
    const pb_real_t tol = PB_EPS * (PB_R(1.0) + s_deg);
    /* A target below M binds (the joint slows to it and cruises there, the
     * paper's Fig. 5): stretching would keep it above the target longer. */
    if (c < m * (PB_R(1.0) - PB_R(1e-9)) - PB_R(1e-12) || !(dm - tol <= s_deg && s_deg <= dM + tol) ||
        cap_deg_s < M) {
        return;
    }
    const pb_real_t mid = PB_R(0.5) * dur_s * (us + ue);
    const pb_real_t rest =
        pb_minr(pb_maxr(PB_R(2.0) * PB_FABS(s_deg - mid) / (M - m), PB_R(0.0)), dur_s - tt);
    const int at_us = (s_deg > mid) == (us > ue);
    seg->c_deg_s = ue;
    seg->ta_s = at_us ? rest : PB_R(0.0);
    seg->t1_s = pb_maxr(dur_s - rest, tt); /* never shorter than Tt, also after rounding */
    seg->tc_s = at_us ? PB_R(0.0) : rest;
    seg->t2_s = PB_R(0.0);
}
