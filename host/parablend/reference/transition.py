"""The smoothed velocity transition (docs/algorithm.md sec. 1; paper sec. 3.1,
eq. (1), Table 2).

A transition takes one joint from velocity ``v0`` to ``v1`` in a time ``T``.
Its jerk is the pulse of eq. (1) (up, down, zero, down, up); with
``tau = (1 - r) T / 4`` the sub-phases last ``tau, tau, r T, tau, tau``.

This module holds

* :class:`Law`, the per-joint constants of the duration law,
* :func:`trans_time` (``Tt``, the shortest duration of a velocity change),
* :func:`trans_dist` (``dtr``, the distance of that shortest transition),
* :func:`trans_eval`, the closed-form kinematics (Table 2), vectorised over
  local times.
"""
from dataclasses import dataclass
import math

import numpy as np


@dataclass(frozen=True)
class Law:
    """Constants of the duration law ``Tt`` of one joint (sec. 1).

    ``abar = (1 + r)/2 * amax`` (mean acceleration of a transition, P1),
    ``F = 2 m_ramp dt / (1 - r)`` (each ramp ``2 tau`` lasts >= m_ramp ticks),
    ``K = 8 / ((1 - r^2) jmax)`` or 0 without a jerk limit (P3).
    """

    ratio: float
    abar: float
    F: float
    K: float

    @classmethod
    def make(cls, amax, jmax, ratio, dt, min_ramp_ticks):
        r = float(ratio)
        abar = (1.0 + r) / 2.0 * float(amax)
        F = 2.0 * float(min_ramp_ticks) * float(dt) / (1.0 - r)
        K = 8.0 / ((1.0 - r * r) * float(jmax)) if jmax > 0 else 0.0
        return cls(r, abar, F, K)


def trans_time(law, x):
    """``Tt(x)``: shortest duration of a velocity change ``x`` (sec. 1).

    ``Tt(0) = 0``; for ``x > 0`` it is ``max(x / abar, F, sqrt(K x))``.
    ``x`` may have either sign (its magnitude is used).
    """
    x = abs(x)
    if x == 0.0:
        return 0.0
    t = x / law.abar
    if law.F > t:
        t = law.F
    if law.K > 0.0:
        tj = math.sqrt(law.K * x)
        if tj > t:
            t = tj
    return t


def trans_dist(law, v0, v1):
    """``dtr(v0, v1) = Tt(|v1 - v0|) (v0 + v1) / 2`` (sec. 1, property P2)."""
    return trans_time(law, v1 - v0) * (v0 + v1) / 2.0


def _rise(A, tau, w):
    """Acceleration, velocity gain and distance gain of the first half of a
    transition (acceleration starting at 0), at local times ``w`` in
    ``[0, T/2]``: Table 2 columns t1, t2 (jerk ramps) and t3 (constant A).

    Returns arrays ``(a, V, S)`` with ``V = int_0^w a`` and ``S = int_0^w V``.
    """
    k = A / (tau * tau)
    a = np.empty_like(w)
    V = np.empty_like(w)
    S = np.empty_like(w)

    # [0, tau]: J = k t1 (Table 2, first column).
    p = w <= tau
    t1 = w[p]
    a[p] = k * t1 ** 2 / 2.0
    V[p] = k * t1 ** 3 / 6.0
    S[p] = k * t1 ** 4 / 24.0

    # [tau, 2 tau]: J = -k t2 + J02, initial values at tau (second column).
    J02 = k * tau
    a02 = k * tau ** 2 / 2.0
    V02 = k * tau ** 3 / 6.0
    S02 = k * tau ** 4 / 24.0
    p = (w > tau) & (w <= 2.0 * tau)
    t2 = w[p] - tau
    a[p] = -k * t2 ** 2 / 2.0 + J02 * t2 + a02
    V[p] = -k * t2 ** 3 / 6.0 + J02 * t2 ** 2 / 2.0 + a02 * t2 + V02
    S[p] = (-k * t2 ** 4 / 24.0 + J02 * t2 ** 3 / 6.0 + a02 * t2 ** 2 / 2.0
            + V02 * t2 + S02)

    # [2 tau, T/2]: J = 0, a = A (third column); at 2 tau: V = A tau,
    # S = 7/12 A tau^2 (the second column evaluated at t2 = tau).
    V03 = A * tau
    S03 = 7.0 / 12.0 * A * tau * tau
    p = w > 2.0 * tau
    t3 = w[p] - 2.0 * tau
    a[p] = A
    V[p] = A * t3 + V03
    S[p] = A * t3 ** 2 / 2.0 + V03 * t3 + S03
    return a, V, S


def trans_eval(ratio, v0, v1, T, u):
    """Kinematics of a transition ``v0 -> v1`` lasting ``T`` at local times
    ``u`` (array, clipped to ``[0, T]``), closed form (sec. 1 table, Table 2).

    Returns ``(s, v, a)``: distance from the transition's start, velocity,
    acceleration. The peak is ``A = 2 (v1 - v0) / ((1 + r) T)`` (P1). The
    second half is the mirror image: with ``w = T - u``,
    ``a(u) = a_rise(w)``, ``v(u) = v1 - V(w)`` and
    ``s(u) = T (v0 + v1)/2 - v1 w + S(w)`` (P2). ``T == 0`` gives ``v0``.
    """
    u = np.asarray(u, dtype=float)
    if T <= 0.0:
        return v0 * u, np.full_like(u, v0), np.zeros_like(u)
    u = np.clip(u, 0.0, T)
    r = ratio
    tau = (1.0 - r) * T / 4.0
    A = 2.0 * (v1 - v0) / (T * (1.0 + r))
    first = u <= T / 2.0
    w = np.where(first, u, T - u)
    a, V, S = _rise(A, tau, w)
    v = np.where(first, v0 + V, v1 - V)
    s = np.where(first, v0 * u, T * (v0 + v1) / 2.0 - v1 * w) + S
    return s, v, a
