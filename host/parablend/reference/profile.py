"""One joint's motion profile over one segment and its evaluation
(docs/algorithm.md sec. 2, opening paragraph; paper sec. 3.1-3.2).

Along the direction of motion every speed is >= 0 and the profile is four
pieces, any of which may be empty::

    cruise us (ta) | transition us->c (t1) | cruise c (tc) | transition c->ue (t2)

The c profiles (``ta = 0``) and the split profile (``t2 = 0``, ``c = ue``)
are built here; which one a segment uses is decided in :mod:`.segment`.
"""
from dataclasses import dataclass

import numpy as np

from .transition import trans_eval, trans_time


@dataclass(frozen=True)
class Profile:
    """Piece speeds and durations of one joint over one segment.

    ``sign`` is +1/-1 along the motion, 0 for a hold; speeds are magnitudes.
    """

    sign: float
    us: float
    c: float
    ue: float
    ta: float
    t1: float
    tc: float
    t2: float

    def with_sign(self, sign):
        return Profile(float(sign), self.us, self.c, self.ue,
                       self.ta, self.t1, self.tc, self.t2)


HOLD = Profile(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def c_profile(law, us, ue, c, T):
    """The c profile (sec. 2): ``ta = 0``, ``t1 = Tt(|c-us|)``,
    ``t2 = Tt(|c-ue|)``, ``tc = T - t1 - t2`` clamped at 0 (sec. 2.2)."""
    t1 = trans_time(law, c - us)
    t2 = trans_time(law, c - ue)
    tc = T - t1 - t2
    if tc < 0.0:
        tc = 0.0
    return Profile(1.0, us, c, ue, 0.0, t1, tc, t2)


def split_profile(law, us, ue, s, T):
    """The split profile (sec. 2): cruise at us for ``ta``, one transition
    ``us -> ue`` (``t1 = Tt(M-m)``), cruise at ue for the rest (``c = ue``,
    ``t2 = 0``).

    ``ta = (s - Tt(M-m)(us+ue)/2 - ue R) / (us - ue)``, ``R = T - Tt(M-m)``,
    clamped to ``[0, R]``; ``ta = R`` if ``us == ue``.
    """
    t1 = trans_time(law, ue - us)
    R = T - t1
    if us == ue:
        ta = R
    else:
        ta = (s - t1 * (us + ue) / 2.0 - ue * R) / (us - ue)
        if ta > R:
            ta = R
        if ta < 0.0:
            ta = 0.0
    tc = R - ta
    if tc < 0.0:
        tc = 0.0
    return Profile(1.0, us, ue, ue, ta, t1, tc, 0.0)


def eval_profile(prof, ratio, t):
    """Signed distance, velocity and acceleration of ``prof`` at times ``t``
    (array, seconds from the segment's start). Closed form per piece: cruise
    pieces are linear, transitions use :func:`.transition.trans_eval`."""
    t = np.asarray(t, dtype=float)
    s = np.zeros_like(t)
    v = np.zeros_like(t)
    a = np.zeros_like(t)
    if prof.sign == 0.0:
        return s, v, a
    us, c, ue = prof.us, prof.c, prof.ue
    b1 = prof.ta
    b2 = b1 + prof.t1
    b3 = b2 + prof.tc
    s1 = us * prof.ta
    s2 = s1 + prof.t1 * (us + c) / 2.0
    s3 = s2 + c * prof.tc

    p = t <= b1                      # cruise at us
    s[p] = us * t[p]
    v[p] = us

    p = (t > b1) & (t <= b2)         # transition us -> c
    if p.any():
        ds, dv, da = trans_eval(ratio, us, c, prof.t1, t[p] - b1)
        s[p] = s1 + ds
        v[p] = dv
        a[p] = da

    p = (t > b2) & (t <= b3)         # cruise at c
    s[p] = s2 + c * (t[p] - b2)
    v[p] = c

    p = t > b3                       # transition c -> ue
    if p.any():
        ds, dv, da = trans_eval(ratio, c, ue, prof.t2, t[p] - b3)
        s[p] = s3 + ds
        v[p] = dv
        a[p] = da

    sg = prof.sign
    return sg * s, sg * v, sg * a
