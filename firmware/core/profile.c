/// The transition of eq. (1) / Table 2: duration law and closed-form evaluation.
/// See profile.h for the picture and the facts (P1)-(P3) used here.
#include "parablend/profile.h"

void pb_trans_law_init(pb_trans_law_t *law, pb_real_t amax_deg_s2, pb_real_t jmax_deg_s3,
                       pb_real_t ratio, pb_real_t dt_s, uint32_t min_ramp_ticks)
{
    const pb_real_t one = PB_R(1.0);
    law->ratio = ratio;
    law->amean_deg_s2 = PB_R(0.5) * (one + ratio) * amax_deg_s2;           /* (P1) */
    law->inv_amean_s2_deg = one / law->amean_deg_s2;
    /* Each ramp lasts 2 tau = (1 - r) T / 2 >= min_ramp_ticks * dt. */
    law->floor_s = PB_R(2.0) * (pb_real_t)min_ramp_ticks * dt_s / (one - ratio);
    /* (P3): 8 x / ((1 - r^2) T^2) <= jmax  <=>  T >= sqrt(x * 8 / ((1 - r^2) jmax)). */
    law->jerk_k_s2 = (jmax_deg_s3 > PB_R(0.0))
                         ? PB_R(8.0) / ((one - ratio * ratio) * jmax_deg_s3)
                         : PB_R(0.0);
}

pb_real_t pb_trans_dist(const pb_trans_law_t *law, pb_real_t v0_deg_s, pb_real_t v1_deg_s)
{
    return PB_R(0.5) * pb_trans_time(law, v1_deg_s - v0_deg_s) * (v0_deg_s + v1_deg_s);
}

pb_real_t pb_trans_max_change(const pb_trans_law_t *law, pb_real_t dur_s)
{
    if (law->floor_s > dur_s) {
        return PB_R(0.0);
    }
    pb_real_t x = law->amean_deg_s2 * dur_s;          /* x / abar <= dur */
    if (law->jerk_k_s2 > PB_R(0.0)) {
        const pb_real_t xj = dur_s * dur_s / law->jerk_k_s2; /* sqrt(K x) <= dur */
        if (xj < x) {
            x = xj;
        }
    }
    return x;
}

int pb_trans_kinks(const pb_trans_law_t *law, pb_real_t u, pb_real_t *out)
{
    const pb_real_t a = law->amean_deg_s2, f = law->floor_s, k = law->jerk_k_s2;
    pb_real_t x[3];
    int nx = 0, n = 0;
    x[nx++] = f * a;               /* x / abar = F */
    if (k > PB_R(0.0)) {
        x[nx++] = f * f / k;       /* sqrt(K x) = F */
        x[nx++] = k * a * a;       /* x / abar = sqrt(K x) */
    }
    out[n++] = u;
    for (int i = 0; i < nx; i++) {
        out[n++] = u - x[i];
        out[n++] = u + x[i];
    }
    return n;
}

pb_real_t pb_trans_dist_slope(const pb_trans_law_t *law, pb_real_t v0_deg_s, pb_real_t v1_deg_s,
                              pb_real_t *slope)
{
    pb_real_t e;
    const pb_real_t t = pb_trans_time_e(law, v1_deg_s - v0_deg_s, &e);
    const pb_real_t x = v1_deg_s - v0_deg_s;
    /* d/dv1 [t(|x|) (v0 + v1) / 2] = (t'(|x|) sign(x) (v0 + v1) + t) / 2, t' |x| = e t */
    *slope = PB_R(0.5) * (((x != PB_R(0.0)) ? e * t / x : PB_R(0.0)) * (v0_deg_s + v1_deg_s) + t);
    return PB_R(0.5) * t * (v0_deg_s + v1_deg_s);
}

/// Forward half of a transition with peak acceleration A and ramp sub-phase
/// tau, from its start, for w in [0, T/2] (the rise and half of the constant
/// phase): velocity change V and distance S beyond v0 * w. Table 2 columns
/// 1-3, written with k = A / tau^2 (the jerk slope of eq. (1)).
static void rise(pb_real_t acc, pb_real_t tau, pb_real_t w, pb_real_t *a, pb_real_t *dv,
                 pb_real_t *ds)
{
    const pb_real_t k = acc / (tau * tau);
    if (w <= tau) {                         /* jerk  k w     */
        *a = PB_R(0.5) * k * w * w;
        *dv = k * w * w * w / PB_R(6.0);
        *ds = k * w * w * w * w / PB_R(24.0);
    } else if (w <= PB_R(2.0) * tau) {      /* jerk  k (2 tau - w): mirror of the first ramp */
        const pb_real_t y = PB_R(2.0) * tau - w;
        const pb_real_t dv_r = acc * tau;                    /* velocity gained by the rise */
        const pb_real_t ds_r = PB_R(7.0) * acc * tau * tau / PB_R(12.0);
        *a = acc - PB_R(0.5) * k * y * y;
        *dv = dv_r - (acc * y - k * y * y * y / PB_R(6.0));
        *ds = ds_r - (dv_r * y - PB_R(0.5) * acc * y * y + k * y * y * y * y / PB_R(24.0));
    } else {                                /* jerk 0, constant acceleration */
        const pb_real_t y = w - PB_R(2.0) * tau;
        *a = acc;
        *dv = acc * tau + acc * y;
        *ds = PB_R(7.0) * acc * tau * tau / PB_R(12.0) + acc * tau * y + PB_R(0.5) * acc * y * y;
    }
}

pb_kin_t pb_trans_eval(pb_real_t ratio, pb_real_t v0_deg_s, pb_real_t v1_deg_s, pb_real_t dur_s,
                       pb_real_t u_s)
{
    pb_kin_t k;
    if (dur_s <= PB_R(0.0)) {
        k.s_deg = v0_deg_s * u_s;
        k.v_deg_s = v0_deg_s;
        k.a_deg_s2 = PB_R(0.0);
        return k;
    }
    if (u_s < PB_R(0.0)) {
        u_s = PB_R(0.0);
    } else if (u_s > dur_s) {
        u_s = dur_s;
    }
    const pb_real_t dv_tot = v1_deg_s - v0_deg_s;
    const pb_real_t acc = PB_R(2.0) * dv_tot / ((PB_R(1.0) + ratio) * dur_s);   /* (P1) */
    const pb_real_t tau = PB_R(0.25) * (PB_R(1.0) - ratio) * dur_s;
    pb_real_t a, dv, ds;
    if (u_s <= PB_R(0.5) * dur_s) {
        rise(acc, tau, u_s, &a, &dv, &ds);
    } else {
        /* The acceleration is symmetric, a(u) = a(T - u), so the second half is
         * the first one mirrored: dv(u) = dv_tot - V(T-u) and, with (P2),
         * ds(u) = dv_tot (u - T/2) + S(T - u). */
        pb_real_t vm, sm;
        rise(acc, tau, dur_s - u_s, &a, &vm, &sm);
        dv = dv_tot - vm;
        ds = dv_tot * (u_s - PB_R(0.5) * dur_s) + sm;
    }
    k.s_deg = v0_deg_s * u_s + ds;
    k.v_deg_s = v0_deg_s + dv;
    k.a_deg_s2 = a;
    return k;
}
