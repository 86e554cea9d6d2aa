/// The running segment's pieces (piece.h): prepared when they start,
/// evaluated by Horner on every tick.
#include "parablend/piece.h"

/// Time since the start w0 of a piece inside the segment piece split as
/// (k, f), at tick i: ((i - k) dt - f) - w0, exact in the integer part.
static pb_real_t since(uint32_t i, uint32_t k, pb_real_t f, pb_real_t w0, pb_real_t dt)
{
    const pb_real_t whole = (i >= k) ? (pb_real_t)(i - k) : -(pb_real_t)(k - i);
    return (whole * dt - f) - w0;
}

/// Splits a boundary b >= 0 into whole ticks k and a remainder f in [0, dt]:
/// k = ceil(b / dt) - 1 (0 at least), f = b - k dt.
static void split_ticks(pb_real_t b, pb_real_t dt, uint32_t *k, pb_real_t *f)
{
    pb_real_t n = PB_CEIL(b / dt) - PB_R(1.0);
    if (n < PB_R(0.0)) {
        n = PB_R(0.0);
    }
    *k = (uint32_t)n;
    *f = b - n * dt;
}

/// First tick i >= k whose time since (k, f, w0) is >= 0: the estimate from
/// one division, then at most two steps either way for its rounding.
static uint32_t first_tick(uint32_t k, pb_real_t f, pb_real_t w0, pb_real_t dt)
{
    pb_real_t n = PB_CEIL((f + w0) / dt);
    if (!(n >= PB_R(0.0))) {
        n = PB_R(0.0);
    } else if (n > PB_R(2147483648.0)) {
        n = PB_R(2147483648.0);
    }
    uint32_t i = k + (uint32_t)n;
    for (int step = 0; step < 2 && i > k && since(i - 1u, k, f, w0, dt) >= PB_R(0.0); step++) {
        i--;
    }
    for (int step = 0; step < 2 && since(i, k, f, w0, dt) < PB_R(0.0); step++) {
        i++;
    }
    return i;
}

/// Where the segment pieces start (0, b1, b2, b3) and the distance covered
/// by then, for piece index p (0 .. 11).
static void seg_piece(const pb_seg_t *sg, uint32_t p, pb_real_t *b, pb_real_t *s)
{
    const pb_real_t s1 = sg->us_deg_s * sg->ta_s;
    const pb_real_t s2 = s1 + PB_R(0.5) * sg->t1_s * (sg->us_deg_s + sg->c_deg_s);
    if (p == 0u) {
        *b = PB_R(0.0);
        *s = PB_R(0.0);
    } else if (p <= 5u) {
        *b = sg->ta_s;
        *s = s1;
    } else if (p == 6u) {
        *b = sg->ta_s + sg->t1_s;
        *s = s2;
    } else {
        *b = (sg->ta_s + sg->t1_s) + sg->tc_s;
        *s = s2 + sg->c_deg_s * sg->tc_s;
    }
}

/// Start of sub-phase q (0 .. 4) inside a transition of duration T
/// (profile.h: tau, tau, r T, tau, tau).
static pb_real_t sub_start(uint32_t q, pb_real_t ratio, pb_real_t dur)
{
    const pb_real_t tau = PB_R(0.25) * (PB_R(1.0) - ratio) * dur;
    switch (q) {
    case 0u: return PB_R(0.0);
    case 1u: return tau;
    case 2u: return PB_R(2.0) * tau;
    case 3u: return dur - PB_R(2.0) * tau;
    default: return dur - tau;
    }
}

/// The tick piece p starts on, and the time origin (k, f, w0) it is evaluated in.
static uint32_t piece_start(const pb_seg_t *sg, uint32_t p, pb_real_t ratio, pb_real_t dt,
                            uint32_t *k, pb_real_t *f, pb_real_t *w0)
{
    pb_real_t b, s;
    seg_piece(sg, p, &b, &s);
    *w0 = PB_R(0.0);
    if (p >= 1u && p <= 5u) {
        *w0 = sub_start(p - 1u, ratio, sg->t1_s);
    } else if (p >= 7u) {
        *w0 = sub_start(p - 7u, ratio, sg->t2_s);
    }
    if (b == PB_R(0.0) && *w0 == PB_R(0.0)) {
        /* A piece at the segment's start (piece 0, and the first
         * transition's when there is no cruise before it): what
         * split_ticks and first_tick give there, k = 0, f = b, tick 0. */
        *k = 0u;
        *f = b;
        return 0u;
    }
    split_ticks(b, dt, k, f);
    return first_tick(*k, *f, *w0, dt);
}

/// The tick piece p + 1 starts on (UINT32_MAX after the last piece).
static uint32_t next_start(const pb_seg_t *sg, uint32_t p, pb_real_t ratio, pb_real_t dt)
{
    uint32_t k;
    pb_real_t f, w0;
    return (p + 1u < (uint32_t)PB_RUN_PIECES) ? piece_start(sg, p + 1u, ratio, dt, &k, &f, &w0)
                                              : UINT32_MAX;
}

/// Prepares piece p, which ends where piece p + 1 starts, on tick `next`,
/// from the origin (r->k, r->f_s, r->w0_s) piece_start gave it.
static void prepare_at(pb_run_t *r, uint32_t p, uint32_t next, pb_real_t ratio)
{
    const pb_seg_t *sg = &r->seg;
    pb_real_t b, s_base;
    seg_piece(sg, p, &b, &s_base);
    pb_real_t s0 = s_base, v0, a0 = PB_R(0.0), j0 = PB_R(0.0), sn = PB_R(0.0);
    const int first = p >= 1u && p <= 5u;
    const pb_real_t dur = first ? sg->t1_s : sg->t2_s;
    if (p == 0u) {
        v0 = sg->us_deg_s;
    } else if (p == 6u || ((first || p >= 7u) && dur <= PB_R(0.0))) {
        v0 = sg->c_deg_s; /* the cruise at c, or an empty transition (then skipped) */
    } else {
        /* Sub-phase q of the transition: its start state from the closed
         * form (Table 2), its jerk and snap from eq. (1) with k = A / tau^2. */
        const uint32_t q = first ? p - 1u : p - 7u;
        const pb_real_t va = first ? sg->us_deg_s : sg->c_deg_s;
        const pb_real_t vb = first ? sg->c_deg_s : sg->ue_deg_s;
        const pb_kin_t st = pb_trans_eval(ratio, va, vb, dur, r->w0_s);
        const pb_real_t acc = PB_R(2.0) * (vb - va) / ((PB_R(1.0) + ratio) * dur); /* (P1) */
        const pb_real_t tau = PB_R(0.25) * (PB_R(1.0) - ratio) * dur;
        const pb_real_t kk = acc / (tau * tau);
        static const signed char jerk_sign[5] = {0, 1, 0, 0, -1};
        static const signed char snap_sign[5] = {1, -1, 0, -1, 1};
        s0 += st.s_deg;
        v0 = st.v_deg_s;
        a0 = st.a_deg_s2;
        j0 = (pb_real_t)jerk_sign[q] * kk * tau;
        sn = (pb_real_t)snap_sign[q] * kk;
    }
    const pb_real_t sign = sg->sign;
    r->p[0] = sign * s0;
    r->p[1] = sign * v0;
    r->p[2] = sign * PB_R(0.5) * a0;
    r->p[3] = sign * j0 / PB_R(6.0);
    r->p[4] = sign * sn / PB_R(24.0);
    r->va[0] = sign * a0;
    r->va[1] = sign * PB_R(0.5) * j0;
    r->va[2] = sign * sn / PB_R(6.0);
    r->aj[0] = sign * j0;
    r->aj[1] = sign * PB_R(0.5) * sn;
    r->piece = p;
    r->next_tick = next;
}

/// Prepares piece p (prepare_at) from its own start (piece_start).
static void prepare(pb_run_t *r, uint32_t p, uint32_t next, pb_real_t ratio, pb_real_t dt)
{
    (void)piece_start(&r->seg, p, ratio, dt, &r->k, &r->f_s, &r->w0_s);
    prepare_at(r, p, next, ratio);
}

void pb_run_start(pb_run_t *r, const pb_seg_t *seg, pb_real_t q0_deg, pb_real_t ratio,
                  pb_real_t dt_s)
{
    r->seg = *seg;
    r->q0_deg = q0_deg;
    /* piece 0 starts with the segment: piece_start's k = 0, f = 0, w0 = 0 */
    r->k = 0u;
    r->f_s = PB_R(0.0);
    r->w0_s = PB_R(0.0);
    prepare_at(r, 0u, next_start(seg, 0u, ratio, dt_s), ratio);
}

/// Moves to the last piece that has started by `tick` (at most
/// PB_RUN_PIECES - 1 over a whole segment; the pieces passed over, shorter
/// than a tick, are not prepared) and prepares it.
#if defined(__GNUC__)
__attribute__((noinline)) /* out of pb_run_ticks' loop, which runs every tick */
#endif
static void advance(pb_run_t *r, uint32_t tick, pb_real_t ratio, pb_real_t dt_s)
{
    uint32_t p = r->piece, next = r->next_tick;
    while (p + 1u < (uint32_t)PB_RUN_PIECES && tick >= next) {
        p++;
        next = next_start(&r->seg, p, ratio, dt_s);
    }
    prepare(r, p, next, ratio, dt_s);
}

void pb_run_ticks(pb_run_t run[PB_JOINTS], uint32_t tick, pb_real_t ratio, pb_real_t dt_s,
                  pb_real_t q_deg[PB_JOINTS], pb_real_t v_deg_s[PB_JOINTS],
                  pb_real_t a_deg_s2[PB_JOINTS])
{
    for (int j = 0; j < PB_JOINTS; j++) {
        pb_run_t *r = &run[j];
        if (tick >= r->next_tick) {
            advance(r, tick, ratio, dt_s);
        }
        /* since() without its branch: the piece's own split has k <= tick. */
        const pb_real_t w = ((pb_real_t)(tick - r->k) * dt_s - r->f_s) - r->w0_s;
        q_deg[j] = r->q0_deg + (r->p[0] + w * (r->p[1] + w * (r->p[2] + w * (r->p[3] + w * r->p[4]))));
        v_deg_s[j] = r->p[1] + w * (r->va[0] + w * (r->va[1] + w * r->va[2]));
        a_deg_s2[j] = r->va[0] + w * (r->aj[0] + w * r->aj[1]);
    }
}
