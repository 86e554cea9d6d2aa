"""Legs: exactly collinear runs passed at speed (docs/algorithm.md sec. 6,
rules L1-L6; issue 11).

A *leg* is one segment spanning a run ``P_a .. P_b`` of waypoints on one
straight line in joint space, every joint keeping its direction. Every
joint follows ``q_j(t) = P_a,j + u_j s(t)`` with ``u`` the unit direction
and ``s(t)`` one profile of the paper's family for a *virtual joint* whose
duration law is the tightest of the real ones scaled,
``Tt_s(x) = max_j Tt_j(|u_j| x)``.

This module finds the runs (its own scan over the whole file, not the
core's push-by-push test) and gives the virtual joint's law and target; the
planner (:mod:`.planner`) plans legs and the joins into them.
"""
from dataclasses import dataclass
import math

import numpy as np

from .profile import HOLD, Profile
from .transition import Law

#: (L2) A leg spans at most this many waypoints after its start (the ring
#: of the core, PB_RING_CAP).
LEG_WP_MAX = 32


def virtual_law(laws, caps, u):
    """The virtual joint of a motion along the unit direction ``u`` in which
    every joint moves in proportion (sec. 6 L3, and sec. 7 T2's chords):
    ``Tt_s(x) = max(x / abar_s, F, sqrt(K_s x)) = max_j Tt_j(|u_j| x)``, each
    term the largest of the joints' terms at ``|u_j| x``, so
    ``abar_s = min_j abar_j / |u_j|``, ``K_s = max_j K_j |u_j|`` (F and r are
    the same for every joint), over the joints that move (``u_j != 0``); its
    target ``min_j caps_j / |u_j|``. Returns ``(Law, cap_deg_s)``."""
    w = np.abs(np.asarray(u, dtype=float))
    moving = np.flatnonzero(w > 0.0)
    abar = min(laws[j].abar / w[j] for j in moving)
    K = max(laws[j].K * w[j] for j in moving)
    cap = min(float(caps[j]) / w[j] for j in moving)
    return Law(laws[0].ratio, abar, laws[0].F, K), cap


def line_tol(qmax):
    """(L1) Collinearity tolerance in degrees at coordinates up to ``qmax``."""
    return 1e-9 + 1e-13 * qmax


@dataclass(frozen=True)
class Leg:
    """The leg ``a -> b``: unit direction ``u``, length, the virtual joint's
    law and target ``cap`` (``min_j cap_j / |u_j|``)."""

    u: np.ndarray
    length: float
    law: Law
    cap: float

    @classmethod
    def make(cls, laws, caps, a, b):
        d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
        length = math.sqrt(float(np.sum(d * d)))
        u = d / length
        return cls(u, length, *virtual_law(laws, caps, u))

    def joint_caps(self):
        """(L6) each joint's target on the leg: ``cap_s |u_j|``."""
        return self.cap * np.abs(self.u)

    def sigma(self, speeds):
        """(L4) the largest ``sigma`` with ``sigma |u_j| <= speeds_j`` for the
        joints that move on the leg (speed magnitudes along it)."""
        w = np.abs(self.u)
        return min(max(float(speeds[j]), 0.0) / w[j] for j in np.flatnonzero(w > 0.0))

    def scale(self, prof, signs):
        """(L3) every joint's profile: the scalar one times ``|u_j|``."""
        out = []
        for j, w in enumerate(np.abs(self.u)):
            if w == 0.0:
                out.append(HOLD)
            else:
                out.append(Profile(float(signs[j]), w * prof.us, w * prof.c, w * prof.ue,
                                   prof.ta, prof.t1, prof.tc, prof.t2))
        return out


def on_line(a, b, x):
    """(L1) ``x`` continues the line ``a -> b`` beyond ``b``: each coordinate
    of ``x`` within :func:`line_tol` of the line, forwards, no joint
    reversing (a joint that holds on ``a -> b`` holds on ``b -> x``: a run
    along one axis is a line too)."""
    d, e = b - a, x - b
    dd, ed = float(d @ d), float(e @ d)
    if not (dd > 0.0 and ed > 0.0):
        return False
    tol = line_tol(float(max(np.abs(a).max(), np.abs(b).max(), np.abs(x).max())))
    off = np.abs(e - (ed / dd) * d)
    return bool(np.all(off <= tol) and np.all(e * d >= 0.0))


def _short(laws, caps_x, a, b, x, first):
    """(L1) the steps a leg absorbs are shorter than its virtual joint's
    distance at its target during the ramp floor, ``cap_s F`` (the leg
    ``a -> x``): a segment that short cannot change speed in itself."""
    leg = Leg.make(laws, caps_x, a, x)
    top = leg.cap * leg.law.F
    ok = float(np.linalg.norm(x - b)) < top
    return ok and (not first or float(np.linalg.norm(b - a)) < top)


def find_legs(q, speeds, caps, laws):
    """The segments of the file after legs are formed (L1, L2): a list of
    the waypoint indices the segments end on (the first is 1: the segment
    to ``P_1`` starts from rest and is planned before ``P_2`` is seen, so
    it is never a leg) and, for each, whether it is a leg.

    In file order, waypoint by waypoint: the last segment ``P_a -> P_b``
    takes ``P_{b+1}`` when it lies on its line beyond ``P_b``
    (:func:`on_line`), has the same target speed and the steps are short
    (:func:`_short`), as long as the leg spans at most :data:`LEG_WP_MAX`
    waypoints; a full leg is followed by a leg on its line (of one step at
    first). A cheap pass finds the triples that can be collinear at all, so
    long files without runs cost little."""
    K = len(q)
    if K < 2:
        return [], []
    sp = np.nan_to_num(np.asarray(speeds, dtype=float), nan=0.0)
    cand = np.zeros(K, dtype=bool)          # cand[i]: on_line(P_{i-1}, P_i, P_{i+1})
    if K > 2:
        d, e = q[1:-1] - q[:-2], q[2:] - q[1:-1]
        dd, ed = np.einsum("ij,ij->i", d, d), np.einsum("ij,ij->i", e, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            off = np.abs(e - (ed / np.where(dd > 0.0, dd, 1.0))[:, None] * d)
        qmax = np.maximum(np.maximum(np.abs(q[:-2]).max(axis=1), np.abs(q[1:-1]).max(axis=1)),
                          np.abs(q[2:]).max(axis=1))
        cand[1:-1] = ((dd > 0.0) & (ed > 0.0) & np.all(off <= line_tol(qmax)[:, None], axis=1)
                      & np.all(e * d >= 0.0, axis=1))
    starts, ends, legs = [0], [1], [False]
    for i in range(2, K):
        a, b = starts[-1], ends[-1]
        span = b - a if legs[-1] else 0
        fits = ((cand[b] if span == 0 else on_line(q[a], q[b], q[i])) and sp[i] == sp[b]
                and _short(laws, caps[i], q[a], q[b], q[i], span == 0))
        if fits and len(ends) > 1 and (2 if span == 0 else span + 1) <= LEG_WP_MAX:
            ends[-1], legs[-1] = i, True
        else:
            starts.append(b)
            ends.append(i)
            legs.append(fits and span > 0)
    return ends, legs


def waypoint_ticks(q, plans, seg_end_ticks):
    """The tick each waypoint is reported on: a segment's end on its last
    tick; a leg's inner waypoints (passed in space, between ticks) on the
    first tick at or past them along the leg (L3). ``q`` the ticks'
    positions, ``seg_end_ticks[k]`` the last tick of plan k-1 (0 first)."""
    out = [0]
    for k, plan in enumerate(plans, start=1):
        if plan.inner:
            d = plan.q1 - plan.q0
            u = d / np.linalg.norm(d)
            rows = q[seg_end_ticks[k - 1] + 1:seg_end_ticks[k] + 1]
            along = (rows - plan.q0) @ u
            at = (np.asarray(plan.inner) - plan.q0) @ u
            out.extend(int(seg_end_ticks[k - 1] + 1 + i) for i in np.searchsorted(along, at))
        out.append(int(seg_end_ticks[k]))
    return np.array(out, dtype=np.int64)
