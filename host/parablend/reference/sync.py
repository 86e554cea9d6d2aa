"""Profiles chosen once the common duration is known (docs/algorithm.md
sec. 1 "Stretched transitions", sec. 3 V5, sec. 4 R4', R6; issue 10 part 1).

The paper (sec. 4.1): "the trajectories of the remaining joints are
time-scaled accordingly". A non-critical joint should run the time-scaled
trapezoid, or a plain blend between its end speeds, not dip below both of
them. Everything here rests on ``d_m(us, ue, T)``, the least distance a
joint covers in ``T`` without a dip (all spare time at ``min(us, ue)``,
sec. 2); it grows with either speed, so "the largest x with
``d_m(., x, T) <= s``" is one boundary, found here by bisection (the C core
may find it in closed form).
"""
import math

from .bisect import keep_lo
from .constants import EPS, S_STEPS
from .profile import Profile
from .transition import trans_time


def d_min(law, us, ue, T):
    """``d_m(us, ue, T) = m T + Tt(M - m)(M - m)/2`` (sec. 2)."""
    m, M = min(us, ue), max(us, ue)
    return m * T + trans_time(law, M - m) * (M - m) / 2.0


def no_dip_speed(law, w, x, s, T):
    """The largest ``x' <= x`` with ``d_m(w, x', T) <= s + tol``; ``x`` itself
    if it already holds, or if even ``x' = 0`` does not (no blend exists down
    to rest: the caller's rules decide). Used by R4' (``w = us``, ``x = ue``)
    and V5 (``w`` the estimated speed at the next waypoint)."""
    tol = EPS * (1.0 + s)
    if d_min(law, w, x, T) <= s + tol or d_min(law, w, 0.0, T) > s + tol:
        return x
    return keep_lo(lambda y: d_min(law, w, y, T) <= s + tol, 0.0, x, S_STEPS)


def _stretched_hump(law, prof, s, T, cap):
    """R6, a hump: no cruise, both transitions at one mean acceleration
    ``a = (2c - us - ue)/T``. With ``v = s/T``, covering ``s`` means
    ``2 (c - v)^2 = (v - us)^2 + (v - ue)^2`` (the larger root of
    ``T c^2 - 2 s c + s (us + ue) - T (us^2 + ue^2)/2 = 0``, written without
    its cancellation), ``t1 = T (c - us)/(2c - us - ue)``, ``t2 = T - t1``
    alike. Kept only if ``c <= cap`` and each transition lasts at least
    its ``Tt``."""
    us, ue = prof.us, prof.ue
    v = s / T
    du, dv = v - us, v - ue
    p = math.sqrt((du * du + dv * dv) / 2.0)
    den = 2.0 * p + du + dv
    if den <= 0.0:
        return prof
    c = v + p
    t1, t2 = T * (p + du) / den, T * (p + dv) / den
    if c > cap or t1 < trans_time(law, c - us) or t2 < trans_time(law, c - ue):
        return prof
    return Profile(prof.sign, us, c, ue, 0.0, t1, 0.0, t2)


def stretch(law, prof, s, T, cap):
    """R6: the fitted profile ``prof`` (sign +1) of a joint covering ``s``
    in ``T``, with its transitions as long as the segment allows.

    * blend or split (``m <= c <= M``, ``d_m <= s <= d_M`` and a target
      that does not bind, ``cap >= M``): one transition ``us -> ue`` of
      ``t1 = T - rest``,
      ``rest = 2 |s - T (us + ue)/2| / (M - m)``, cruising at ``us`` before
      it when ``(s > T (us + ue)/2) == (us > ue)``, else at ``ue`` after it;
    * hump (``c > M``): :func:`_stretched_hump`;
    * anything else (a dip, equal end speeds): ``prof`` unchanged.

    A blend or split under a target below ``M`` (a joint entering above
    the segment's speed, which it slows to and cruises at: the paper's
    Fig. 5) is left as it is: stretching it would keep the joint above its
    target longer.
    """
    us, ue = prof.us, prof.ue
    m, M = min(us, ue), max(us, ue)
    if M - m <= 0.0:
        return prof
    if prof.c > M * (1 + 1e-9) + 1e-12:
        return _stretched_hump(law, prof, s, T, cap)
    tt = trans_time(law, M - m)
    dm = m * T + tt * (M - m) / 2.0
    dM = M * T - tt * (M - m) / 2.0
    tol = EPS * (1.0 + s)
    if prof.c < m * (1 - 1e-9) - 1e-12 or not (dm - tol <= s <= dM + tol) or cap < M:
        return prof
    mid = T * (us + ue) / 2.0
    rest = min(max(2.0 * abs(s - mid) / (M - m), 0.0), T - tt)
    t1 = max(T - rest, tt)        # never shorter than Tt, also after rounding
    at_us = (s > mid) == (us > ue)
    ta, tc = (rest, 0.0) if at_us else (0.0, rest)
    return Profile(prof.sign, us, ue, ue, ta, t1, tc, 0.0)
