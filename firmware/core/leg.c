/// Legs (leg.h): the collinearity test, the virtual joint's law and the
/// scaling of its profile to every joint (docs/algorithm.md sec. 6).
#include "parablend/leg.h"

int pb_leg_extends(const pb_real_t a_deg[PB_JOINTS], const pb_real_t b_deg[PB_JOINTS],
                   const pb_real_t x_deg[PB_JOINTS])
{
    pb_real_t dd = PB_R(0.0), ed = PB_R(0.0), qmax = PB_R(0.0);
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t d = b_deg[j] - a_deg[j], e = x_deg[j] - b_deg[j];
        dd += d * d;
        ed += e * d;
        qmax = pb_maxr(qmax, pb_maxr(PB_FABS(a_deg[j]), PB_FABS(x_deg[j])));
        qmax = pb_maxr(qmax, PB_FABS(b_deg[j]));
    }
    if (!(dd > PB_R(0.0)) || !(ed > PB_R(0.0))) {
        return 0; /* a == b, or x at b or behind it */
    }
    /* (L1) x - b = lambda (b - a) + perp, each |perp_j| within the tolerance:
     * per coordinate, so a joint that holds on a -> b holds on b -> x. */
    const pb_real_t lambda = ed / dd, tol = PB_LEG_TOL_DEG(qmax);
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t d = b_deg[j] - a_deg[j], e = x_deg[j] - b_deg[j];
        if (PB_FABS(e - lambda * d) > tol || e * d < PB_R(0.0)) {
            return 0;
        }
    }
    return 1;
}

pb_real_t pb_leg_dist_deg(const pb_real_t a_deg[PB_JOINTS], const pb_real_t b_deg[PB_JOINTS])
{
    pb_real_t dd = PB_R(0.0);
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t d = b_deg[j] - a_deg[j];
        dd += d * d;
    }
    return PB_SQRT(dd);
}

pb_real_t pb_leg_step_max_deg(const pb_leg_t *leg)
{
    return leg->cap_deg_s * leg->law.floor_s;
}

void pb_leg_make(pb_leg_t *leg, const pb_trans_law_t law[PB_JOINTS],
                 const pb_real_t cap_deg_s[PB_JOINTS], const pb_real_t a_deg[PB_JOINTS],
                 const pb_real_t b_deg[PB_JOINTS])
{
    leg->len_deg = pb_leg_dist_deg(a_deg, b_deg);
    /* The virtual joint (leg.h): Tt_s(x) = max_j Tt_j(|u_j| x). F is the
     * same for every joint (one ratio, rate and ramp floor). */
    leg->law = law[0];
    leg->law.jerk_k_s2 = PB_R(0.0);
    pb_real_t amean = PB_R(0.0), cap = PB_R(0.0);
    int first = 1;
    for (int j = 0; j < PB_JOINTS; j++) {
        leg->u[j] = (b_deg[j] - a_deg[j]) / leg->len_deg;
        const pb_real_t w = PB_FABS(leg->u[j]);
        if (w <= PB_R(0.0)) {
            continue;
        }
        const pb_real_t aj = law[j].amean_deg_s2 / w, cj = cap_deg_s[j] / w;
        amean = (first || aj < amean) ? aj : amean;
        cap = (first || cj < cap) ? cj : cap;
        leg->law.jerk_k_s2 = pb_maxr(leg->law.jerk_k_s2, law[j].jerk_k_s2 * w);
        first = 0;
    }
    leg->law.amean_deg_s2 = amean;
    leg->law.inv_amean_s2_deg = PB_R(1.0) / amean; /* once a leg, not per evaluation */
    leg->cap_deg_s = cap;
}

pb_real_t pb_leg_sigma(const pb_leg_t *leg, const pb_real_t v_deg_s[PB_JOINTS])
{
    pb_real_t sigma = PB_R(0.0);
    int first = 1;
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t w = PB_FABS(leg->u[j]);
        if (w <= PB_R(0.0)) {
            continue; /* holds on the leg: its speed there is 0 anyway */
        }
        const pb_real_t sj = pb_maxr(v_deg_s[j], PB_R(0.0)) / w;
        sigma = (first || sj < sigma) ? sj : sigma;
        first = 0;
    }
    return sigma;
}

void pb_leg_speeds(const pb_leg_t *leg, pb_real_t sigma, pb_real_t v_deg_s[PB_JOINTS])
{
    for (int j = 0; j < PB_JOINTS; j++) {
        v_deg_s[j] = sigma * PB_FABS(leg->u[j]);
    }
}

void pb_leg_scale(const pb_leg_t *leg, const pb_seg_t *scalar, pb_seg_t seg[PB_JOINTS])
{
    for (int j = 0; j < PB_JOINTS; j++) {
        const pb_real_t w = PB_FABS(leg->u[j]);
        if (w <= PB_R(0.0)) {
            pb_seg_hold(&seg[j]);
            continue;
        }
        seg[j] = *scalar;
        seg[j].sign = PB_R(1.0);
        seg[j].us_deg_s = w * scalar->us_deg_s;
        seg[j].c_deg_s = w * scalar->c_deg_s;
        seg[j].ue_deg_s = w * scalar->ue_deg_s;
    }
}
