"""Independent numpy reference of the parablend planning algorithm
(docs/algorithm.md; Zou, Zou, Guan, sections 3-4).

It is the oracle the C core (firmware/core) is tested against: both follow
docs/algorithm.md step by step and must agree to 1e-9 deg on every tick.

Modules, one job each:

* :mod:`.constants`  numerical conventions (eps, bisection steps)
* :mod:`.transition` duration law ``Tt``, ``dtr`` and the closed-form
  transition kinematics (sec. 1, eq. (1), Table 2)
* :mod:`.profile`    the four-piece profile of one joint and its evaluation
* :mod:`.segment`    ``Tmin`` (sec. 2.1) and ``fit`` (sec. 2.2)
* :mod:`.via`        the via rule V1-V4 (sec. 3; V4' through its ``ue_next``)
* :mod:`.sync`       ``d_m``, the no-dip speeds (V5, R4') and the stretched
  transitions (R6) (issue 10)
* :mod:`.leg`        legs: exactly collinear runs found in the file, the
  virtual joint's law and target (sec. 6, issue 11)
* :mod:`.planner`    targets, via speeds (with E, V4', V4k, V5),
  synchronisation, refit (sec. 4), legs and the joins into them (sec. 6)
* :mod:`.ticks`      tick evaluation (sec. 4, Ticks)
* :mod:`.config`     input validation
* :mod:`.plan_cli`   ``parablend plan``, the command over :func:`plan_stream`
  (nothing in the package imports it)

Public entries: :func:`plan` (every tick in arrays) and :func:`plan_stream`
(segment by segment, for long files).

Two places depart from the letter of docs/algorithm.md because it is
self-contradictory there (both explained where they are implemented):

* sec. 3: V3 (reach) is applied after V4, not before (:mod:`.via`);
* sec. 2.2 step 8: the split profile is used whenever ``s <= d_M + tol``,
  not only when ``top >= M or s <= d_m + tol`` (:mod:`.segment`).
"""
from dataclasses import dataclass

import numpy as np

from .config import check_waypoints, make_config
from .leg import waypoint_ticks as leg_waypoint_ticks
from .planner import RowTargets, iter_segments
from .segment import PlanError
from .ticks import evaluate, segment_ticks

__all__ = ["plan", "plan_stream", "Trajectory", "PlanError"]


@dataclass(frozen=True)
class Trajectory:
    """Per-tick output of :func:`plan`.

    ``t`` (ticks,) seconds (tick / rate); ``q``, ``v``, ``a`` (ticks x N) in
    deg, deg/s, deg/s^2, from tick 0 (the start, at rest) to the tick the
    last waypoint is reached; ``waypoint_ticks`` (K,) the tick on which each
    waypoint is output (0 for the start); ``segment_ticks`` (K-1,) ticks of
    each segment.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    waypoint_ticks: np.ndarray
    segment_ticks: np.ndarray
    rate_hz: int


def plan(waypoints, speeds=None, vmax=10.0, amax=20.0, jmax=0.0, ratio=0.8,
         rate_hz=1000, min_ramp_ticks=4):
    """Plans the whole waypoint stream (batch: end of stream known).

    ``waypoints``: K x N array, row 0 is the start. ``speeds``: length K,
    target speed of the segment ending at each waypoint (0 or NaN = none;
    entry 0 is unused). ``vmax``, ``amax``, ``jmax``: scalars or length N
    (``jmax`` 0 = no jerk limit). Raises ``ValueError`` for bad inputs and
    :class:`PlanError` if a bounded search of the algorithm gives up.
    """
    q, cfg, segments = _start(waypoints, speeds, vmax, amax, jmax, ratio, rate_hz,
                              min_ramp_ticks)
    plans = list(segments)
    t, qq, v, a, wp_ticks = evaluate(q[0], plans, cfg.ratio, cfg.rate_hz)
    if any(p.inner for p in plans):     # legs (sec. 6): inner waypoints between ticks
        wp_ticks = leg_waypoint_ticks(qq, plans, wp_ticks)
    seg_ticks = np.array([p.n_ticks for p in plans], dtype=np.int64)
    return Trajectory(t, qq, v, a, wp_ticks, seg_ticks, cfg.rate_hz)


def plan_stream(waypoints, speeds=None, vmax=10.0, amax=20.0, jmax=0.0, ratio=0.8,
                rate_hz=1000, min_ramp_ticks=4, ticks=True):
    """:func:`plan`, one segment at a time, in memory bounded by the
    waypoints and the longest segment (a million waypoints of :func:`plan`
    would hold every tick). Checks the arguments before it yields anything.

    Yields ``(q, v, a)`` blocks, each ``n x N``: first the start (tick 0,
    one row at rest), then ticks 1..n of each segment in order; the ticks
    are the rows of :func:`plan`'s arrays, bit for bit. With ``ticks=False``
    it only plans and yields each segment's tick count (a check run: the
    errors of :func:`plan` without the cost of the ticks).
    """
    q, cfg, segments = _start(waypoints, speeds, vmax, amax, jmax, ratio, rate_hz,
                              min_ramp_ticks)
    return _blocks(q, cfg, segments) if ticks else (p.n_ticks for p in segments)


def _blocks(q, cfg, segments):
    N = q.shape[1]
    yield q[:1].copy(), np.zeros((1, N)), np.zeros((1, N))
    for p in segments:
        yield segment_ticks(p, cfg.ratio, cfg.rate_hz)


def _start(waypoints, speeds, vmax, amax, jmax, ratio, rate_hz, min_ramp_ticks):
    """Checked waypoints, configuration and the (lazy) segment plans."""
    q, sp = check_waypoints(waypoints, speeds)
    cfg = make_config(q.shape[1], vmax, amax, jmax, ratio, rate_hz, min_ramp_ticks)
    return q, cfg, iter_segments(q, RowTargets(sp, cfg.vmax), cfg, cfg.laws())
