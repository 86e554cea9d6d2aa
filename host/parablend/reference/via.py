"""The via rule: a joint's passing speed at a waypoint (docs/algorithm.md
sec. 3; paper sec. 3.2-3.3, Fig. 4, Table 3).

Only joints whose segments on both sides of ``P_k`` have the same non-zero
sign pass it moving (:func:`passes`); :func:`via_speed` applies V1-V4 in
order V1, V2, V4, V3, each bisection running ``V_STEPS`` steps.

V3 comes last (docs/algorithm.md sec. 3): V4 lowers ``u`` by bisection
without re-checking V3, and below ``u_prev`` the reachable speeds need not
form one interval (``dtr(u_prev, x)`` is not monotone in ``x`` when the ramp
floor F or the jerk term dominates ``Tt``), so only V3 applied last
guarantees ``dtr(u_prev, u) <= s`` (or ``u == u_prev``).
"""
from .bisect import keep_lo
from .constants import V_STEPS
from .segment import TOO_FAST, fit
from .transition import trans_dist


def passes(sign_here, sign_next):
    """A joint passes ``P_k`` moving iff ``M_k`` and ``M_{k+1}`` have the same
    non-zero sign (sec. 3); otherwise it comes to rest on ``P_k``."""
    return sign_here != 0.0 and sign_here == sign_next


def reach(law, u_prev, s, u):
    """``reach(u_prev, s, u)`` (V3): ``u`` if ``u == u_prev`` or
    ``dtr(u_prev, u) <= s``; else bisect with ``lo = u_prev`` (if
    ``u > u_prev``) or 0, ``hi = u``, ``dtr(u_prev, mid) <= s`` -> lo = mid."""
    if u == u_prev or trans_dist(law, u_prev, u) <= s:
        return u
    return keep_lo(lambda x: trans_dist(law, u_prev, x) <= s,
                   u_prev if u > u_prev else 0.0, u, V_STEPS)


def via_speed(law, u_prev, s, sn, cap, capn, t_next, ue_next=None):
    """Passing speed at ``P_k`` (sec. 3: V1, V2, V4, then V3) of a joint that
    passes it.

    ``u_prev``: speed at ``P_{k-1}``; ``s = |M_k|``, ``sn = |M_{k+1}|``;
    ``cap``, ``capn``: targets of ``M_k`` and ``M_{k+1}``; ``t_next``: lower
    bound of ``M_{k+1}``'s duration (0: none). ``ue_next``: the speed V4
    leaves ``M_{k+1}`` at, ``capn`` by default (V4); V4' passes the
    estimate E's duration as ``t_next`` and the joint's own estimated speed
    at ``P_{k+1}`` here.
    """
    if ue_next is None:
        ue_next = capn
    # (V1) keep the faster speed through P_k.
    u = max(cap, capn)

    # (V2) the joint must be able to stop within M_{k+1}.
    def stop(x):
        if x <= capn:
            return trans_dist(law, x, 0.0)
        return trans_dist(law, x, capn) + trans_dist(law, capn, 0.0)

    if stop(u) > sn:
        u = keep_lo(lambda x: stop(x) <= sn, 0.0, u, V_STEPS)

    # (V4) M_{k+1} must be coverable in t_next from u, leaving at ue_next.
    if t_next > 0.0:
        def ok(x):
            return fit(law, x, ue_next, sn, t_next, capn)[0] != TOO_FAST

        if not ok(u) and ok(0.0):
            u = keep_lo(ok, 0.0, u, V_STEPS)

    # (V3) u must be reachable within M_k. Applied LAST, after V4: see the
    # note in the module docstring (docs/algorithm.md sec. 3 gives this order).
    return reach(law, u_prev, s, u)
