"""The batch planner (docs/algorithm.md sec. 4; paper sec. 4.1): targets,
via speeds (V1-V4, then E, V4', V4k and V5 with the next duration
estimated, sec. 3), synchronised segment durations (R3) and the refit (R4,
with R4' before each fit and R6 after it).

All waypoints are known and the stream has ended, so segment ``M_k`` always
sees ``P_{k+1}`` (or is the last one and ends at rest) and starvation never
occurs. Segments are planned in order; each starts with the signed speeds
the previous one ended with.
"""
from dataclasses import dataclass
import math

import numpy as np

from .constants import EPS, MAX_REFIT_ATTEMPTS, S_STEPS, SEGMENT_TICKS_MAX, TICK_SLACK
from .profile import HOLD
from .segment import OK, TOO_FAST, PlanError, fit, min_time
from .sync import no_dip_speed, stretch
from .leg import Leg, find_legs, on_line
from .via import passes, reach, via_speed


@dataclass(frozen=True)
class SegmentPlan:
    """Segment ``M_k``: ``n_ticks`` ticks from ``q0`` (= ``P_{k-1}``) to
    ``q1`` (= ``P_k``), one :class:`.profile.Profile` per joint."""

    n_ticks: int
    q0: np.ndarray
    q1: np.ndarray
    profiles: tuple
    inner: tuple = ()   # a leg's inner waypoints (sec. 6), passed in space, not on a tick


def targets(speeds, vmax):
    """``cap[k, j] = speed_k`` if ``0 < speed_k < vmax_j`` else ``vmax_j``
    (sec. 4, Targets). Row k is the target of the segment ending at ``P_k``."""
    sp = np.asarray(speeds, dtype=float)[:, None]
    vm = np.asarray(vmax, dtype=float)[None, :]
    return np.where((sp > 0) & (sp < vm), sp, vm)


class RowTargets:
    """:func:`targets` row by row (``caps[k]``, the same values), for
    :func:`iter_segments` on a long stream: no K x N array."""

    def __init__(self, speeds, vmax):
        self.speeds, self.vmax = np.asarray(speeds, dtype=float), vmax

    def __getitem__(self, k):
        return targets(self.speeds[k:k + 1], self.vmax)[0]


def _move(q, i):
    """Sign and length of the move ``P_i -> P_{i+1}``, per joint."""
    d = q[i + 1] - q[i]
    return np.sign(d), np.abs(d)


def ceil_ticks(T, rate):
    """Whole ticks covering ``T``: ``ceil(T f - 1e-9)`` (R3; also used for
    ``t_next``, see the report on the reading of ``ceil_ticks``)."""
    return int(math.ceil(T * rate - TICK_SLACK))


def next_lower_bound(laws, cfg, dist_next, pass_mask, capn):
    """Lower bound ``t_next`` of ``M_{k+1}``'s duration (sec. 4): per joint
    ``|M_{k+1}| / vmax`` if it passes ``P_k`` moving, else
    ``Tmin(0, reach(0, |M_{k+1}|, capn), |M_{k+1}|, capn)``; then
    ``ceil_ticks(max_j L_j) dt`` (0 if all are 0)."""
    L = 0.0
    for j, law in enumerate(laws):
        sn = float(dist_next[j])
        if pass_mask[j]:
            Lj = sn / float(cfg.vmax[j])
        else:
            cn = float(capn[j])
            Lj = min_time(law, 0.0, reach(law, 0.0, sn, cn), sn, cn)
        L = max(L, Lj)
    if L <= 0.0:
        return 0.0
    return max(0, ceil_ticks(L, cfg.rate_hz)) * cfg.dt


def _fit_joint(law, us, ue, s, dur, cap, solve_bias=0.0):
    """Step 3 of sec. 4 for one joint: the profile, or None if it fails.

    TOO_FAST with ``ue > 0`` lowers the end speed: fit at ``ue = 0`` (TOO_FAST
    there: fail), then bisect on ``[0, ue]`` keeping the last OK result."""
    status, prof = fit(law, us, ue, s, dur, cap, solve_bias)
    if status == OK:
        return prof
    if status != TOO_FAST or ue <= 0.0:
        return None
    status0, prof0 = fit(law, us, 0.0, s, dur, cap, solve_bias)
    if status0 == TOO_FAST:
        return None
    kept = prof0 if status0 == OK else None
    lo, hi = 0.0, ue
    for _ in range(S_STEPS):
        mid = (lo + hi) / 2.0
        st, pr = fit(law, us, mid, s, dur, cap, solve_bias)
        if st == TOO_FAST:
            hi = mid
        else:
            lo = mid
            if st == OK:
                kept = pr
    return kept


def plan_segments(q, caps, cfg, laws, solve_bias=0.0, sync=True):
    """Plans every segment of the K x N waypoint array ``q`` (sec. 4).

    ``caps`` is K x N (:func:`targets`, or :class:`RowTargets`). Returns a list of K-1
    :class:`SegmentPlan` (:func:`iter_segments`, all kept)."""
    return list(iter_segments(q, caps, cfg, laws, solve_bias, sync))


def _vias(laws, cfg, q, caps, k, us):
    """Today's via speeds at ``P_k`` (V1-V4, sec. 3) of the joints passing it,
    for ``M_k = P_{k-1} -> P_k`` entered at speeds ``us``: ``(ue, pass_mask)``,
    ``ue = 0`` where a joint stops (and everywhere on the last waypoint)."""
    K, N = q.shape
    sg, dist = _move(q, k - 1)
    ue = np.zeros(N)
    pass_mask = np.zeros(N, dtype=bool)
    if k == K - 1:
        return ue, pass_mask
    sgn, distn = _move(q, k)
    pass_mask = np.array([passes(sg[j], sgn[j]) for j in range(N)])
    if pass_mask.any():
        cap, capn = caps[k], caps[k + 1]
        t_next = next_lower_bound(laws, cfg, distn, pass_mask, capn)
        for j in np.flatnonzero(pass_mask):
            ue[j] = via_speed(laws[j], float(us[j]), float(dist[j]), float(distn[j]),
                              float(cap[j]), float(capn[j]), t_next)
    return ue, pass_mask


def _min_ticks(laws, cfg, us, ue, dist, cap):
    """R3: ``max(1, ceil_ticks(max_j Tmin_j))`` and the joints' ``Tmin``."""
    tm = np.array([min_time(laws[j], float(us[j]), float(ue[j]), float(dist[j]), float(cap[j]))
                   for j in range(len(laws))])
    return max(1, ceil_ticks(float(tm.max()), cfg.rate_hz)), tm


def _sync_vias(laws, cfg, q, caps, k, us, ue_t, pass_mask):
    """Via speeds at ``P_k`` chosen with ``M_{k+1}``'s duration estimated
    (sec. 3, E, V4', V4k): returns ``(ue, n, ue2, T2)``, ``n`` the ticks of
    ``M_k`` (R3) and ``(ue2, T2)`` the estimate E that V5 uses too.

    (E) with ``u0`` (V1-V3 of each passing joint, 0 for the others) at
    ``P_k`` and today's via speeds ``ue2`` at ``P_{k+1}`` from there,
    ``T2 = ceil_ticks(max_j Tmin(u0_j, ue2_j, |M_{k+1,j}|)) dt``.
    (V4') V4 against ``T2`` and the joint's own ``ue2``. (V4k) if that makes
    ``M_k`` longer than today's speeds ``ue_t`` do, every joint whose
    ``Tmin`` exceeds today's duration takes the larger of the two speeds."""
    N = q.shape[1]
    _, dist = _move(q, k - 1)
    _, distn = _move(q, k)
    cap, capn = caps[k], caps[k + 1]
    u0 = np.zeros(N)
    for j in np.flatnonzero(pass_mask):
        u0[j] = via_speed(laws[j], float(us[j]), float(dist[j]), float(distn[j]),
                          float(cap[j]), float(capn[j]), 0.0)
    ue2, _ = _vias(laws, cfg, q, caps, k + 1, u0)
    n2, tm2 = _min_ticks(laws, cfg, u0, ue2, distn, capn)
    T2 = n2 * cfg.dt if tm2.max() > 0.0 else 0.0
    ue = np.zeros(N)
    for j in np.flatnonzero(pass_mask):
        ue[j] = via_speed(laws[j], float(us[j]), float(dist[j]), float(distn[j]),
                          float(cap[j]), float(capn[j]), T2, float(ue2[j]))
    n, tm = _min_ticks(laws, cfg, us, ue, dist, cap)
    n_t, _ = _min_ticks(laws, cfg, us, ue_t, dist, cap)
    if n > n_t:
        for j in np.flatnonzero(pass_mask):
            if tm[j] > n_t * cfg.dt * (1 + EPS):
                ue[j] = max(ue[j], ue_t[j])
        n, _ = _min_ticks(laws, cfg, us, ue, dist, cap)
    return ue, n, ue2, T2


def _no_dip_ahead(laws, cfg, q, caps, k, us, ue, n, ue2, T2, pass_mask):
    """(V5, sec. 3) a passing joint with ``ue2 > 0`` lowers its speed at
    ``P_k`` to the largest ``x <= ue`` with ``d_m(x, ue2, T2) <= |M_{k+1}|``
    (then reachable, V3), kept only if ``Tmin`` of ``M_k`` stays within
    ``n`` ticks. Changes ``ue`` in place."""
    _, dist = _move(q, k - 1)
    _, distn = _move(q, k)
    cap = caps[k]
    for j in np.flatnonzero(pass_mask):
        if ue2[j] <= 0.0:
            continue
        x = no_dip_speed(laws[j], float(ue2[j]), float(ue[j]), float(distn[j]), T2)
        if x >= ue[j]:
            continue
        x = reach(laws[j], float(us[j]), float(dist[j]), x)
        if min_time(laws[j], float(us[j]), x, float(dist[j]), float(cap[j])) <= n * cfg.dt * (1 + EPS):
            ue[j] = x


def _refit(laws, cfg, sg, us, ue, dist, cap, n, sync, solve_bias, what):
    """Step 3 of sec. 4: every moving joint refit to ``n`` ticks (R4, with
    R4' before each fit and R6 after it); ``n`` grows by ``ceil(n/16)``
    while one fails. Returns ``(n, profiles)`` (signed)."""
    N = len(laws)
    dt = cfg.dt
    for attempt in range(MAX_REFIT_ATTEMPTS):
        if n > SEGMENT_TICKS_MAX:
            raise ValueError(f"{what}: more than 2^31 ticks ({n})")
        dur = n * dt
        profiles = []
        for j in range(N):
            if sg[j] == 0.0:
                profiles.append(HOLD)
                continue
            uej = float(ue[j])
            if sync and uej > 0.0 and us[j] > 0.0:   # R4'
                uej = no_dip_speed(laws[j], float(us[j]), uej, float(dist[j]), dur)
            prof = _fit_joint(laws[j], float(us[j]), uej,
                              float(dist[j]), dur, float(cap[j]), solve_bias)
            if prof is None and uej < float(ue[j]) and attempt == MAX_REFIT_ATTEMPTS - 1:
                # R4' gives way on the last attempt (a dip forced by the target)
                prof = _fit_joint(laws[j], float(us[j]), float(ue[j]),
                                  float(dist[j]), dur, float(cap[j]), solve_bias)
            if prof is None:
                break
            if sync:                                   # R6
                prof = stretch(laws[j], prof, float(dist[j]), dur, float(cap[j]))
            profiles.append(prof.with_sign(sg[j]))
        if len(profiles) == N:
            return n, profiles
        n += -(-n // 16)
    raise PlanError(f"{what}: no fit after {MAX_REFIT_ATTEMPTS} attempts")


#: (L4) rounds of the join into a leg before it stops on the leg's start.
LEG_ROUNDS = 4


class _LegTargets:
    """Row ``m`` of the targets of the segments after legs are formed: the
    waypoint's own, or a leg's joint targets ``cap_s |u_j|`` (L6)."""

    def __init__(self, caps, idx, legs):
        self.caps, self.idx, self.legs = caps, idx, legs

    def __getitem__(self, m):
        leg = self.legs[m]
        return self.caps[self.idx[m]] if leg is None else leg.joint_caps()


def _legs_of(q, caps, laws, speeds):
    """(L1, L2) the waypoints the segments end on and each segment's
    :class:`.leg.Leg` (None for an ordinary one), or None without legs."""
    ends, is_leg = find_legs(q, np.zeros(len(q)) if speeds is None else speeds, caps, laws)
    if not any(is_leg):
        return None
    idx = [0] + ends
    legs = [None] + [Leg.make(laws, caps[e], q[idx[m - 1]], q[e]) if is_leg[m - 1] else None
                     for m, e in enumerate(ends, start=1)]
    return idx, legs


def _plan_leg(laws, cfg, q, caps, legs, k, v_end, sync, solve_bias):
    """(L3, L5) the leg ``M_k``: one scalar profile of its virtual joint
    from the speed the joints start with along it to the largest speed the
    joints' via rules (V1-V4) allow at its end (0 into a leg off its line),
    R3 and R4 (R4', R6) on it, then scaled to every joint."""
    leg = legs[k]
    sg = np.sign(leg.u)
    w = np.abs(leg.u)
    sig_s = leg.sigma(v_end * sg)
    ue, _ = _vias(laws, cfg, q, caps, k, sig_s * w)
    sig_e = leg.sigma(ue)
    if k + 1 < len(q) and legs[k + 1] is not None and not on_line(q[k - 1], q[k], q[k + 1]):
        sig_e = 0.0
    sig_e = reach(leg.law, sig_s, leg.length, sig_e)     # V3 of the virtual joint
    one = ([leg.law], cfg, [sig_s], [sig_e], [leg.length], [leg.cap])
    n, _ = _min_ticks(*one)
    n, (prof,) = _refit(one[0], cfg, [1.0], one[2], one[3], one[4], one[5], n, sync, solve_bias,
                        f"segment {k}")
    return n, leg.scale(prof, sg)


def _into_leg(laws, cfg, leg, sg, us, ue, dist, cap, sync, solve_bias, k):
    """(L4) ``M_k`` ends where the leg ``leg`` starts with speeds
    ``sigma |u_j|``: sigma the largest the via speeds ``ue`` allow; a refit
    that lowers an end speed lowers sigma to what it left and all are fit
    again (at most LEG_ROUNDS rounds), else every joint ends at rest."""
    w = np.abs(leg.u)
    sigma = leg.sigma(ue)
    rnd = 0
    while True:
        if rnd >= LEG_ROUNDS:
            sigma = 0.0
        want = sigma * w
        try:        # a joint may not reach sigma |u_j| (V3 allowed its own): then 0
            n, _ = _min_ticks(laws, cfg, us, want, dist, cap)
            n, profiles = _refit(laws, cfg, sg, us, want, dist, cap, n, sync, solve_bias,
                                 f"segment {k}")
        except (PlanError, ValueError):
            if sigma <= 0.0:
                raise
            rnd = LEG_ROUNDS
            continue
        got = np.array([p.ue for p in profiles])
        if sigma <= 0.0 or not np.any(got < want):
            return n, profiles
        sigma = leg.sigma(got)
        rnd += 1


def iter_segments(q, caps, cfg, laws, solve_bias=0.0, sync=True, speeds=None):
    """Yields the :class:`SegmentPlan` of each segment in order, planning
    one segment per step: a caller that evaluates and drops each one keeps
    only the waypoints in memory (``parablend plan`` on a long file).

    ``solve_bias`` (sensitivity analysis only, default 0) is passed to every
    refit of step 3 (:func:`.segment.fit`): it moves each cruise speed within
    its rounding window and changes no decision. The tests use a few ulps of
    it to measure how well the cruise speeds are determined.

    ``sync`` (default) applies the rules that choose via speeds and profiles
    once the common duration is known (E, V4', V4k, V5, R4', R6; issue 10);
    ``sync=False`` is the planner before them (V1-V4, R3, R4), kept to
    measure what they change.
    """
    legs, idx = None, None
    found = _legs_of(q, caps, laws, getattr(caps, "speeds", speeds))
    if found is not None:        # sec. 6: the segments after legs are formed
        idx, legs = found
        caps = _LegTargets(caps, idx, legs)
        q_all, q = q, q[idx]
    K, N = q.shape
    v_end = np.zeros(N)          # signed speeds at the previous waypoint
    for k in range(1, K):        # segment M_k: P_{k-1} -> P_k
        i = k - 1
        if legs is not None and legs[k] is not None:
            n, profiles = _plan_leg(laws, cfg, q, caps, legs, k, v_end, sync, solve_bias)
            v_end = np.array([p.sign * p.ue for p in profiles])
            yield SegmentPlan(n, q[i].copy(), q[k].copy(), tuple(profiles),
                              tuple(q_all[idx[i] + 1:idx[k]]))
            continue
        (sg, dist), cap = _move(q, i), caps[k]
        us = np.where((sg != 0) & (np.sign(v_end) == sg), np.abs(v_end), 0.0)
        ue, pass_mask = _vias(laws, cfg, q, caps, k, us)
        # step 2: synchronised duration (R3).
        n, _ = _min_ticks(laws, cfg, us, ue, dist, cap)
        if sync and pass_mask.any():
            ue, n, ue2, T2 = _sync_vias(laws, cfg, q, caps, k, us, ue, pass_mask)
            _no_dip_ahead(laws, cfg, q, caps, k, us, ue, n, ue2, T2, pass_mask)
        # step 3: refit every moving joint to n ticks (R4, R4', R6).
        if legs is not None and k + 1 < K and legs[k + 1] is not None:
            n, profiles = _into_leg(laws, cfg, legs[k + 1], sg, us, ue, dist, cap, sync,
                                    solve_bias, k)
        else:
            n, profiles = _refit(laws, cfg, sg, us, ue, dist, cap, n, sync, solve_bias,
                                 f"segment {k}")
        v_end = np.array([p.sign * p.ue for p in profiles])
        yield SegmentPlan(n, q[i].copy(), q[k].copy(), tuple(profiles))
