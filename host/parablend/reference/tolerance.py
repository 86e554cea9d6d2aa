"""The path-tolerance mode (docs/algorithm.md sec. 7; issue 11): waypoints
between the ends passed within ``tol_deg`` of the waypoint polyline.

The rules, in the order the planner applies them (sec. 7 names them T1-T5):

* (T1) :func:`chords`: from the last kept point, a chord is extended over the
  following waypoints while every skipped one lies within ``tol_deg / 2`` of
  it (its projection inside the chord), at most ``CHORD_CAP`` waypoints;
* (T2) a leg runs along a chord with every joint in proportion,
  ``q = A + u s(t)``, ``s`` one profile of the paper's family for the
  virtual joint of :func:`chord_law` (the tightest joint, scaled);
* (T3) at a kept corner every joint runs one transition of the paper's shape
  from ``sigma u_in`` to ``sigma u_out``, all of one duration
  (:class:`_Corner`); its distance from the two chords is at most
  ``|dv| T Phi(1/2)`` (:func:`phi_half`);
* (T4) the corner speeds: each corner's largest blend speed, then a backward
  pass (stop at the last final corner of the window) and a forward pass from
  the committed speed (:func:`_passes`), one corner committed at a time with
  at most ``RING_CAP`` waypoints known ahead (:func:`plan_pieces`);
* (T5) a leg that ends at rest is stretched to end on a tick, so every rest
  (the ends, a planned stop, starvation) is on a tick.

The reference finds every speed by fixed-step bisection (sec. 2) and
evaluates the pieces in closed form (sec. 1). It is slow on purpose: each
commit re-runs the passes over its whole window.
"""
from dataclasses import dataclass, replace
import math

import numpy as np

from . import Trajectory
from .bisect import keep_lo
from .config import check_waypoints
from .constants import S_STEPS, TICK_SLACK, V_STEPS
from .leg import virtual_law
from .planner import targets
from .profile import Profile, eval_profile
from .segment import OK, PlanError, fit
from .transition import Law, trans_dist, trans_eval, trans_time

__all__ = ["plan_tolerance", "plan_pieces", "chords", "phi_half", "RING_CAP", "CHORD_CAP"]

#: Waypoints the planner may know ahead of the last corner it passed
#: (PB_RING_CAP, firmware/include/parablend/pb_config.h).
RING_CAP = 32

#: Most waypoints one chord may span (T1). 10 leaves a straight run two
#: chords (20 waypoints) to stop in after the corner being committed within
#: RING_CAP (15: one chord of 15); measured on bench.LINE 1.19x the bound
#: against 1.32x at 15, the same elsewhere but 0.5 deg A* (0.789 / 0.780).
CHORD_CAP = 10

#: Share of the tolerance a chord may use (T1); the blends use the rest (T3).
CHORD_SHARE = 0.5

#: Largest difference of two chords' unit directions, per component, that
#: counts as one line (T3: rounding of collinear chords).
COLLINEAR = 1e-12

#: Relative margin kept below the tolerance in T3, for rounding.
TOL_MARGIN = 1e-9

#: Attempts at one more tick for a leg ending at rest (T5); fit at a longer
#: duration than Tmin with one end at rest is OK (sec. 7), so 1 is enough.
REST_FIT_ATTEMPTS = 4


def _phi_half(ratio):
    """``Phi(1/2)``: the distance covered in the first half of a unit
    transition from 0 to 1 (sec. 1): at most 1/8 (sec. 7, T3)."""
    s, _, _ = trans_eval(ratio, 0.0, 1.0, 1.0, np.array([0.5]))
    return float(s[0])


phi_half = _phi_half


@dataclass(frozen=True)
class Chord:
    """T1: kept points ``i0 -> i1`` (indices of the deduplicated waypoints),
    unit direction ``u``, ``length_deg``, ``dev_deg`` (farthest skipped
    waypoint from it), ``examined`` (last index the greedy step looked at)
    and ``open`` (it stopped only because the waypoints ran out)."""

    i0: int
    i1: int
    u: np.ndarray
    length_deg: float
    dev_deg: float
    examined: int
    open: bool


def _deviation(q, i0, e):
    """Farthest distance of ``q[i0+1 .. e-1]`` from the chord ``q[i0] -> q[e]``,
    inf if one projects outside it or before the one ahead of it (T1: so the
    chord passes them in order)."""
    a, d = q[i0], q[e] - q[i0]
    dd = float(d @ d)
    if e == i0 + 1:
        return 0.0
    rel = q[i0 + 1:e] - a
    t = rel @ d / dd
    if t[0] < 0.0 or t[-1] > 1.0 or np.any(np.diff(t) < 0.0):
        return math.inf
    off = rel - t[:, None] * d
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", off, off))))


def chords(q, tol_deg):
    """T1 over the deduplicated waypoints ``q`` (K x N, no two consecutive
    equal): the greedy chords from ``q[0]`` to ``q[-1]``."""
    K = len(q)
    out, c = [], 0
    limit = CHORD_SHARE * tol_deg
    while c < K - 1:
        best, dev, examined, is_open = c + 1, 0.0, c + 1, True
        for e in range(c + 1, min(c + CHORD_CAP, K - 1) + 1):
            examined = e
            if not np.any(q[e] != q[c]):
                continue    # back on the chord's start: no line, no end
            dv = _deviation(q, c, e)
            if dv > limit:
                is_open = False
                break
            best, dev = e, dv
        else:
            is_open = examined == K - 1 and examined < c + CHORD_CAP
        d = q[best] - q[c]
        L = float(np.linalg.norm(d))
        out.append(Chord(c, best, d / L, L, dev, examined, is_open))
        c = best
    return out


def chord_law(laws, vmax, u, caps=None):
    """T2: the virtual joint of a chord with unit direction ``u``
    (:func:`.leg.virtual_law`, the same as a leg's), its top speed
    ``min_j vmax_j / |u_j|`` (``caps``: per-joint speed targets of the
    waypoints the chord covers, lower than vmax where set). Returns
    ``(Law, vtop_deg_s)``."""
    top = np.asarray(vmax, dtype=float) if caps is None else np.minimum(vmax, caps)
    return virtual_law(laws, top, u)


class _Corner:
    """T3 at an inner kept corner: every joint runs one transition from
    ``sigma u_in`` to ``sigma u_out`` lasting ``T(sigma) = max_j
    Tt_j(sigma |du_j|)``; it starts ``sigma T / 2`` before the corner on the
    incoming chord and ends as far after it on the outgoing one."""

    def __init__(self, laws, c_in, c_out, tol_deg, phi_half, vtop, chord_gap_deg):
        # A change of direction below COLLINEAR per component is rounding
        # of one line (a run cut by CHORD_CAP): no blend, no F.
        du = c_out.u - c_in.u
        self.laws, self.du = laws, np.where(np.abs(du) <= COLLINEAR, 0.0, du)
        self.du_norm = float(np.linalg.norm(self.du))
        # What the chords leave of the tolerance, less the gap between the
        # blend and the chords joining its ticks (so that those pass every
        # waypoint within it too: verify's "pass").
        self.budget = (tol_deg - max(c_in.dev_deg, c_out.dev_deg) - chord_gap_deg) * (1.0 - TOL_MARGIN)
        self.half_room = min(c_in.length_deg, c_out.length_deg) / 2.0 * (1.0 - TOL_MARGIN)
        self.phi_half = phi_half
        self.sigma_max = vtop if self._ok(vtop) else keep_lo(self._ok, 0.0, vtop, V_STEPS)

    def duration(self, sigma):
        return max(trans_time(law, sigma * float(d)) for law, d in zip(self.laws, self.du))

    def half_len(self, sigma):
        """Distance from the blend's start (or end) to the corner along its chord."""
        return sigma * self.duration(sigma) / 2.0

    def _ok(self, sigma):
        """Error ``|dv| T PHI_HALF`` within the budget, each half within half
        of its chord (sec. 7, T3)."""
        T = self.duration(sigma)
        return (sigma * self.du_norm * T * self.phi_half <= self.budget
                and sigma * T / 2.0 <= self.half_room)


class _Path:
    """The chords and corners of one waypoint table (T1-T3)."""

    def __init__(self, q, caps, cfg, tol_deg):
        self.q, self.cfg = q, cfg
        self.laws = cfg.laws()
        self.chords = chords(q, tol_deg)
        self.legs = []
        for ch in self.chords:
            cap = None if caps is None else np.min(caps[ch.i0 + 1:ch.i1 + 1], axis=0)
            self.legs.append(chord_law(self.laws, cfg.vmax, ch.u, cap))
        phi = _phi_half(cfg.ratio)
        gap = float(np.linalg.norm(cfg.amax)) * cfg.dt ** 2 / 8.0   # |a| dt^2 / 8
        m = len(self.chords)
        self.corners = [None] * (m + 1)   # corner c joins chords c-1 and c
        for c in range(1, m):
            vtop = min(self.legs[c - 1][1], self.legs[c][1])
            self.corners[c] = _Corner(self.laws, self.chords[c - 1], self.chords[c], tol_deg, phi, vtop, gap)

    def half(self, c, sigma):
        corner = self.corners[c]
        return 0.0 if corner is None or sigma == 0.0 else corner.half_len(sigma)

    def leg_length(self, i, a, b):
        """Chord i's length between its two blends at corner speeds a, b."""
        return self.chords[i].length_deg - self.half(i, a) - self.half(i + 1, b)

    def leg_ok(self, i, a, b):
        """Chord i can take its virtual joint from a to b: one shortest
        transition fits between the blends (T4)."""
        ell = self.leg_length(i, a, b)
        return ell >= 0.0 and trans_dist(self.legs[i][0], min(a, b), max(a, b)) <= ell


def _passes(path, i, j, sigma_i):
    """T4 over corners i..j: sigma_i committed, rest at j; returns the list
    of speeds at corners i..j, or None when the forward pass finds the
    committed speed cannot slow in time (the previous plan is kept)."""
    s = [sigma_i] + [path.corners[c].sigma_max for c in range(i + 1, j)] + [0.0]
    for c in range(j - 1, i, -1):           # backward: slow in time for c+1
        k = c - i
        if s[k] > s[k + 1] and not path.leg_ok(c, s[k], s[k + 1]):
            s[k] = keep_lo(lambda x, c=c, b=s[k + 1]: path.leg_ok(c, x, b), s[k + 1], s[k], V_STEPS)
    for c in range(i, j):                    # forward: reach c+1 from c
        k = c - i
        if path.leg_ok(c, s[k], s[k + 1]):
            continue
        if s[k + 1] <= s[k]:
            return None
        s[k + 1] = keep_lo(lambda y, c=c, a=s[k]: path.leg_ok(c, a, y), s[k], s[k + 1], V_STEPS)
    return s


def _window_end(path, i, ended):
    """The last corner j > i the planner knows as final with at most
    RING_CAP waypoints after corner i (T4); i if there is none."""
    known = min(len(path.q) - 1, path.chords[i].i0 + RING_CAP)
    j = i
    for c in range(i, len(path.chords)):
        ch = path.chords[c]
        if ch.examined > known or (ch.open and not ended):
            break
        j = c + 1
    return j


def _shortest_leg(law, a, b, ell, vtop):
    """T2's profile from speed a to b over ``ell`` in the shortest time: the
    largest cruise speed ``c`` in ``[max(a, b), vtop]`` whose two shortest
    transitions fit in ``ell`` (sec. 2.1, S1-S3, by bisection), then a
    cruise at ``c`` for the rest."""
    M = max(a, b)
    h = lambda c: trans_dist(law, a, c) + trans_dist(law, c, b)  # noqa: E731
    c = vtop if h(vtop) <= ell else keep_lo(lambda x: h(x) <= ell, M, vtop, S_STEPS)
    tc = (ell - h(c)) / c if c > 0.0 else 0.0
    return Profile(1.0, a, c, b, 0.0, trans_time(law, c - a), max(tc, 0.0), trans_time(law, c - b))


def _duration(prof):
    return prof.ta + prof.t1 + prof.tc + prof.t2


@dataclass(frozen=True)
class Piece:
    """One piece of the trajectory from absolute time ``t0_s`` for
    ``dur_s``: a leg (``prof`` the scalar profile along ``u`` from ``start``)
    or a blend (``v0``, ``v1`` the joint velocities, from ``start``);
    ``rest_tick`` the tick a leg ending at rest lands on (else -1) and
    ``rest_index`` its waypoint; ``step`` the commit (T4) that made it."""

    t0_s: float
    dur_s: float
    start: np.ndarray
    u: np.ndarray = None
    prof: Profile = None
    v0: np.ndarray = None
    v1: np.ndarray = None
    rest_tick: int = -1
    rest_index: int = -1
    step: int = -1


def _leg_piece(path, i, a, b, t0):
    """The leg of chord i from corner speed a to b, starting at ``t0``."""
    ch, (law, vtop) = path.chords[i], path.legs[i]
    start = path.q[ch.i0] + ch.u * path.half(i, a)
    ell = max(path.leg_length(i, a, b), 0.0)
    if ell == 0.0:
        return Piece(t0, 0.0, start, u=ch.u, prof=Profile(1.0, a, a, a, 0.0, 0.0, 0.0, 0.0))
    prof = _shortest_leg(law, a, b, ell, vtop)
    if b > 0.0:
        return Piece(t0, _duration(prof), start, u=ch.u, prof=prof)
    # T5: a leg ending at rest ends on a tick (fit at the longer duration).
    rate, dt = path.cfg.rate_hz, path.cfg.dt
    n_end = int(math.ceil((t0 + _duration(prof)) * rate - TICK_SLACK))
    for _ in range(REST_FIT_ATTEMPTS):
        dur = n_end * dt - t0
        status, fitted = fit(law, a, 0.0, ell, dur, vtop)
        if status == OK and dur > 0.0:
            return Piece(t0, dur, start, u=ch.u, prof=fitted, rest_tick=n_end, rest_index=ch.i1)
        n_end += 1
    raise PlanError(f"tolerance: leg {i} does not fit its ticks to rest")


def _blend_piece(path, c, sigma, t0):
    corner = path.corners[c]
    T = corner.duration(sigma)
    u_in, u_out = path.chords[c - 1].u, path.chords[c].u
    start = path.q[path.chords[c].i0] - u_in * sigma * T / 2.0
    return Piece(t0, T, start, v0=sigma * u_in, v1=sigma * u_out)


def plan_pieces(q, cfg, tol_deg, caps=None, ended=True):
    """The pieces of the trajectory through the deduplicated waypoints ``q``
    (T1-T5). ``caps`` (K x N or None): per-joint speed targets of the
    segment ending at each waypoint. ``ended=False``: the stream starves
    after the last row of q, the planner stops there (sec. 7). Returns
    ``(pieces, corner_speeds)``."""
    path = _Path(q, caps, cfg, tol_deg)
    m = len(path.chords)
    pieces, t, plan, sigma = [], 0.0, None, [0.0] * (m + 1)
    i = 0
    while i < m:
        j = _window_end(path, i, ended)
        if j == i:          # starved: what is left is final, from rest
            ended = True
            j = _window_end(path, i, ended)
        new = _passes(path, i, j, sigma[i])
        if new is not None:
            plan = dict(zip(range(i, j + 1), new))
        b = plan[i + 1]
        piece = replace(_leg_piece(path, i, sigma[i], b, t), step=i)
        pieces.append(piece)
        t = piece.rest_tick * cfg.dt if piece.rest_tick >= 0 else t + piece.dur_s
        if b > 0.0:
            piece = replace(_blend_piece(path, i + 1, b, t), step=i)
            pieces.append(piece)
            t += piece.dur_s
        sigma[i + 1] = b
        i += 1
    return pieces, sigma


def _eval_piece(p, ratio, local):
    if p.prof is not None:
        s, v, a = eval_profile(p.prof, ratio, local)
        return (p.start[None, :] + s[:, None] * p.u[None, :], v[:, None] * p.u[None, :],
                a[:, None] * p.u[None, :])
    n = len(p.start)
    q, v, a = (np.empty((len(local), n)) for _ in range(3))
    for j in range(n):
        s, v[:, j], a[:, j] = trans_eval(ratio, float(p.v0[j]), float(p.v1[j]), p.dur_s, local)
        q[:, j] = p.start[j] + s
    return q, v, a


def evaluate_pieces(q, pieces, ratio, rate_hz):
    """``(t, q, v, a)`` at every tick: tick i belongs to the first piece that
    ends at or after ``i dt``; a leg ending at rest outputs its corner
    itself on its tick, at rest (sec. 7, T5)."""
    dt = 1.0 / rate_hz
    n_ticks = pieces[-1].rest_tick if pieces else 0
    N = q.shape[1]
    t = np.arange(n_ticks + 1, dtype=float) * dt
    out_q, v, a = np.empty((n_ticks + 1, N)), np.zeros((n_ticks + 1, N)), np.zeros((n_ticks + 1, N))
    out_q[0] = q[0]
    ends = np.array([p.t0_s + p.dur_s if p.rest_tick < 0 else p.rest_tick * dt for p in pieces])
    owner = np.searchsorted(ends, t[1:], side="left")
    for k, p in enumerate(pieces):
        rows = np.flatnonzero(owner == k) + 1
        if len(rows):
            out_q[rows], v[rows], a[rows] = _eval_piece(p, ratio, t[rows] - p.t0_s)
        if p.rest_tick >= 0:
            out_q[p.rest_tick], v[p.rest_tick], a[p.rest_tick] = q[p.rest_index], 0.0, 0.0
    return t, out_q, v, a


def dedupe(q):
    """The waypoints without repeats of the one before (a repeat adds no
    polyline) and, for each original row, its index among the kept ones."""
    keep = np.ones(len(q), dtype=bool)
    keep[1:] = np.any(q[1:] != q[:-1], axis=1)
    return q[keep], keep, np.cumsum(keep) - 1


def plan_tolerance(waypoints, cfg, tol_deg, speeds=None, ended=True):
    """The whole trajectory under a path tolerance ``tol_deg > 0`` (sec. 7),
    as :func:`parablend.reference.plan` returns it. ``cfg``: a
    :class:`.config.Config`; ``speeds``: length K target speeds (0 = none).

    ``waypoint_ticks[k]``: the tick on which waypoint k is output exactly at
    rest (the first, the last, planned stops), else -1 (passed within the
    tolerance); ``segment_ticks``: the ticks between consecutive rests."""
    if not (tol_deg > 0 and math.isfinite(tol_deg)):
        raise ValueError(f"tolerance: need a finite number > 0, got {tol_deg!r}")
    wp, sp = check_waypoints(waypoints, speeds)
    if wp.shape[1] != len(cfg.vmax):
        raise ValueError(f"waypoints: {wp.shape[1]} joints, the limits {len(cfg.vmax)}")
    q, keep, index = dedupe(wp)
    # Targets as in sec. 4 (the segment ending at each kept row; a repeat
    # has no length, its target binds nothing).
    caps = targets(sp, cfg.vmax)[keep]
    pieces, _ = plan_pieces(q, cfg, tol_deg, caps, ended) if len(q) > 1 else ([], [])
    t, qq, v, a = evaluate_pieces(q, pieces, cfg.ratio, cfg.rate_hz)
    rest = {0: 0}
    rest.update((p.rest_index, p.rest_tick) for p in pieces if p.rest_tick >= 0)
    wp_ticks = np.array([rest.get(int(k), -1) for k in index], dtype=np.int64)
    stops = np.array(sorted(set(rest.values())), dtype=np.int64)
    return Trajectory(t, qq, v, a, wp_ticks, np.diff(stops), cfg.rate_hz)
