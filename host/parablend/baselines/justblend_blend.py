"""justblend (PyPI ``justblend`` 0.1.0): closed-form trajectories along the
waypoint polyline with blended corners, its trapezoid and its S-curve.

Why: it is what a user with dense waypoints from a grid planner would try
(issue 11): it cruises along the straight legs and cuts each corner with a
blend instead of passing the waypoint, so it is the measure of what a path
tolerance can buy, beside our exact waypoints.

The two method families share one API and differ only in the generator and
in a jerk limit, so one adaptor serves both:

* trapezoid: ``TrapezoidalTrajectoryGenerator``, bang-bang acceleration
  along the path under |v| <= vmax, |a| <= amax per joint, parabolic blends
  (its default);
* S-curve: ``SCurveTrajectoryGenerator`` with a jerk limit, 7-phase
  jerk-limited profiles, cubic-Hermite blends (its default, the one that keeps
  the jerk bounded through a corner).

Corner handling HYBRID: a blend wherever justblend finds one feasible, a stop
at the waypoint otherwise (reversals). ``blend_radius`` is, in justblend's
terms, the cut-back distance along each leg from the corner (not an arc
radius); its corner deviation is then at most r/2 (parabolic) or 3r/8
(Hermite), so radius = tolerance keeps the path within the tolerance.
Radius 0 (which justblend refuses) is its STRICT_CORNERS: every corner
reached exactly.

API used (justblend 0.1.0, from its docstrings and type stubs):
``Limits(v_max, a_max, j_max=None)``, ``GenerationOptions(blend_radius,
corner_handling)``, ``<Generator>(dim).set_limits / set_options /
generate(waypoints) -> Trajectory``, ``Trajectory.duration()``,
``.waypoint_times()`` (for a blended corner the time of closest approach),
``.samples(times) -> t, q, qd, qdd``. Its invalid inputs raise
``justblend.ValidationError`` (a ValueError).
"""
import numpy as np

from .motion import Motion

FAMILIES = ("trapezoid", "s-curve")


def justblend_motion(wp, vmax, amax, blend_radius_deg, jmax=None, name=None):
    """Motion through the waypoints (K x N, deg) with blended corners;
    limits per joint (scalars broadcast). jmax None: the trapezoid family;
    given: the S-curve with that jerk limit (deg/s^3)."""
    import justblend as jb

    wp = np.ascontiguousarray(wp, dtype=float)
    n = wp.shape[1]
    per_joint = lambda x: np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (n,)))  # noqa: E731
    if jmax is None:
        gen, limits, family = jb.TrapezoidalTrajectoryGenerator(n), jb.Limits(per_joint(vmax), per_joint(amax)), 0
    else:
        gen = jb.SCurveTrajectoryGenerator(n)
        limits, family = jb.Limits(per_joint(vmax), per_joint(amax), per_joint(jmax)), 1
    gen.set_limits(limits)
    if blend_radius_deg > 0:
        opts = jb.GenerationOptions(blend_radius=float(blend_radius_deg), corner_handling=jb.CornerHandling.HYBRID)
    else:  # justblend refuses a radius of 0: no blends is its strict corners
        opts = jb.GenerationOptions(corner_handling=jb.CornerHandling.STRICT_CORNERS)
    gen.set_options(opts)
    traj = gen.generate(wp)
    total = traj.duration()

    def evaluate(t):
        s = traj.samples(np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, total))
        return np.asarray(s.q), np.asarray(s.qd), np.asarray(s.qdd)

    times = np.asarray(traj.waypoint_times(), dtype=float)
    return Motion(name or f"justblend {FAMILIES[family]}", times, evaluate,
                  {"blend_radius_deg": float(blend_radius_deg), "corner_deviation_deg": traj.max_corner_deviation(),
                   "corner_types": [c.name for c in traj.corner_types()]})
