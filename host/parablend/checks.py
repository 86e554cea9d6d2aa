"""Invariant checks of a per-tick trajectory, without any reference planner.

``python -m parablend check TRAJ.csv WAYPOINTS.csv --vmax .. --amax .. [--jmax ..] --rate ..``

Why: the C planner and the numpy reference are compared against each other
elsewhere; these checks catch what both could get wrong alike, using only the
output CSV (``t,q1..qN,v1..vN,a1..aN``, one row per tick), the waypoints and
the limits. Every check and its tolerance (dt = 1/rate):

=========== ================================================================
kind        rule
=========== ================================================================
step        t[0] = 0 and t[i+1] - t[i] = dt within 1e-3 dt (a fixed step,
            no missing or repeated tick); t[i] = i dt (first drift only)
start/end   first/last row at rest on the first/last waypoint: |q - P| <=
            pos_tol, |v| <= rtol vmax, |a| <= rtol amax
waypoint    each waypoint, in order, on one tick shared by all joints
            (|q - P_k| <= pos_tol), strictly after the previous one's tick
vmax/amax   |v| <= vmax (1 + rtol), |a| <= amax (1 + rtol) on every tick
jerk        |a[i+1] - a[i]| / dt <= jmax (1 + rtol), only when jmax > 0
astep       |a[i+1] - a[i]| < amax / 2: no acceleration step between ticks
dq          |(q[i+1]-q[i])/dt - (v[i]+v[i+1])/2| <= amax dt / 4 (1 + rtol):
            the trapezoid rule's worst error when |a| <= amax
dv          |(v[i+1]-v[i])/dt - (a[i]+a[i+1])/2| <= J dt / 4 (1 + rtol), with
            J = jmax, or amax / (2 dt) without a jerk limit (the discrete
            jerk that `astep` allows); the planner's ramps (>= 4 ticks) stay
            far inside it
overshoot   on a segment's ticks, q within [min, max] of its two waypoints
            (+- pos_tol)
direction   on a segment's ticks, s v >= -rtol vmax and s (q[i+1]-q[i]) >=
            -pos_tol for the segment's sign s != 0
hold        on a segment of zero length for a joint: |q - P| <= pos_tol,
            |v| <= rtol vmax, |a| <= rtol amax
=========== ================================================================

A Violation's joint is 1-based (0 when it concerns no single joint); tick is
the row index (for a difference between ticks i-1 and i: i); value and
limit are in the check's units.
"""
import argparse
import collections
import sys

import numpy as np

from parablend.bound import parse_limits, read_waypoints

Violation = collections.namedtuple("Violation", "kind joint tick value limit")
KINDS = ("step", "start", "end", "waypoint", "vmax", "amax", "jerk", "astep", "dq", "dv",
         "overshoot", "direction", "hold")

Trajectory = collections.namedtuple("Trajectory", "t q v a")


def read_trajectory(path):
    """Per-tick CSV (t,q1..qN,v1..vN,a1..aN with a header) -> Trajectory of arrays."""
    data = np.atleast_2d(np.loadtxt(path, delimiter=",", skiprows=1, dtype=float))
    n = (data.shape[1] - 1) // 3
    return Trajectory(data[:, 0], data[:, 1:1 + n], data[:, 1 + n:1 + 2 * n], data[:, 1 + 2 * n:])


def waypoint_ticks(q, waypoints, pos_tol):
    """Tick of each waypoint (-1 if missed), matched in order by all joints at once.

    Greedy: the first tick after the previous waypoint's tick where every joint
    is within pos_tol, moved to the closest tick of that run of matching ticks
    (a joint creeping to rest can be within pos_tol one tick early).
    """
    ticks, start = [], 0
    for k, p in enumerate(waypoints):
        err = np.max(np.abs(q - p), axis=1)
        lo = 0 if k == 0 else start
        hits = np.flatnonzero(err[lo:] <= pos_tol) + lo
        if k == 0:
            hits = hits[:1] if len(hits) and hits[0] == 0 else hits[:0]
        if len(hits) == 0:
            ticks.append(-1)
            continue
        first = end = hits[0]
        while end + 1 < len(err) and err[end + 1] <= pos_tol:
            end += 1
        best = first + int(np.argmin(err[first:end + 1]))
        ticks.append(int(best))
        start = best + 1
    return ticks


def _flag(out, kind, bad, value, limit, first_tick=0):
    """Appends a Violation for every True in `bad` (ticks x joints, or ticks).

    Row r of `bad` is tick first_tick + r; value and limit broadcast to bad.
    """
    value, limit = np.broadcast_to(value, bad.shape), np.broadcast_to(limit, bad.shape)
    for idx in zip(*np.nonzero(bad)):
        joint = int(idx[1]) + 1 if len(idx) > 1 else 0
        out.append(Violation(kind, joint, int(idx[0]) + first_tick, float(value[idx]), float(limit[idx])))


def _check_clock(out, t, dt):
    """t[0] = 0, every step dt, and t[i] = i dt.

    A drift from i dt is reported once, at its first tick, and only when no bad
    step explains it (a dropped tick would otherwise flag every later tick).
    """
    n_before = len(out)
    _flag(out, "step", np.array([abs(t[0]) > 1e-3 * dt]), t[0], 0.0)
    steps = np.diff(t)
    _flag(out, "step", np.abs(steps - dt) > 1e-3 * dt, steps, dt, first_tick=1)
    drift = np.flatnonzero(np.abs(t - np.arange(len(t)) * dt) > 1e-3 * dt)
    if len(drift) and len(out) == n_before:
        i = int(drift[0])
        out.append(Violation("step", 0, i, float(t[i]), i * dt))


def _check_rest(out, kind, i, q, v, a, p, pos_tol, vtol, atol):
    """Tick i at rest on waypoint p."""
    for err, tol in ((np.abs(q[i] - p), pos_tol), (np.abs(v[i]), vtol), (np.abs(a[i]), atol)):
        tol = np.broadcast_to(tol, err.shape)
        _flag(out, kind, (err > tol)[None, :], err[None, :], tol[None, :], first_tick=i)


def _check_segment(out, i0, q, v, a, p0, p1, pos_tol, vtol, atol):
    """Ticks i0.. (q, v, a already cut to the segment) between waypoints p0 and p1."""
    sign = np.sign(p1 - p0)
    moving = sign != 0
    lo, hi = np.minimum(p0, p1), np.maximum(p0, p1)
    over = np.maximum(lo - q, q - hi)
    _flag(out, "overshoot", over > pos_tol, over, pos_tol, i0)
    back_v = sign * v
    _flag(out, "direction", moving & (back_v < -vtol), back_v, -vtol, i0)
    back_q = sign * np.diff(q, axis=0)
    _flag(out, "direction", moving & (back_q < -pos_tol), back_q, -pos_tol, i0 + 1)
    for err, tol in ((np.abs(q - p0), pos_tol), (np.abs(v), vtol), (np.abs(a), atol)):
        _flag(out, "hold", ~moving & (err > tol), err, tol, i0)


def check(traj, waypoints, vmax, amax, rate, jmax=0.0, rtol=1e-9, pos_tol=1e-6):
    """All invariant checks. Returns (violations, summary dict).

    traj: Trajectory (or anything with t, q, v, a arrays, q/v/a ticks x N);
    waypoints: K x N; vmax, amax, jmax: scalars or per-joint arrays.
    """
    t, q, v, a = (np.asarray(x, dtype=float) for x in (traj.t, traj.q, traj.v, traj.a))
    wp = np.atleast_2d(np.asarray(waypoints, dtype=float))
    n_ticks, n_joints = q.shape
    if n_ticks == 0:
        raise ValueError("the trajectory has no ticks")
    vmax, amax, jmax = (np.broadcast_to(np.asarray(x, dtype=float), (n_joints,)) for x in (vmax, amax, jmax))
    dt = 1.0 / rate
    vtol, atol = rtol * vmax, rtol * amax
    out = []
    _check_clock(out, t, dt)
    _check_rest(out, "start", 0, q, v, a, wp[0], pos_tol, vtol, atol)
    _check_rest(out, "end", n_ticks - 1, q, v, a, wp[-1], pos_tol, vtol, atol)
    # Limits on every tick.
    _flag(out, "vmax", np.abs(v) > vmax * (1 + rtol), np.abs(v), vmax)
    _flag(out, "amax", np.abs(a) > amax * (1 + rtol), np.abs(a), amax)
    da = np.abs(np.diff(a, axis=0))
    _flag(out, "jerk", (jmax > 0) & (da / dt > jmax * (1 + rtol)), da / dt, jmax, 1)
    _flag(out, "astep", da >= amax / 2, da, amax / 2, 1)
    # Finite differences (see the module table for the tolerances).
    dq_err = np.abs(np.diff(q, axis=0) / dt - (v[1:] + v[:-1]) / 2)
    _flag(out, "dq", dq_err > amax * dt / 4 * (1 + rtol), dq_err, amax * dt / 4, 1)
    jerk_eff = np.where(jmax > 0, jmax, amax / (2 * dt))
    dv_err = np.abs(np.diff(v, axis=0) / dt - (a[1:] + a[:-1]) / 2)
    _flag(out, "dv", dv_err > jerk_eff * dt / 4 * (1 + rtol), dv_err, jerk_eff * dt / 4, 1)
    # Waypoints, then each segment between two matched waypoint ticks.
    ticks = waypoint_ticks(q, wp, pos_tol)
    for k, i in enumerate(ticks):
        if i < 0:
            err = np.max(np.abs(q - wp[k]), axis=1)
            near = int(np.argmin(err))
            joint = int(np.argmax(np.abs(q[near] - wp[k]))) + 1
            out.append(Violation("waypoint", joint, near, float(err[near]), pos_tol))
    for k in range(1, len(wp)):
        i0, i1 = ticks[k - 1], ticks[k]
        if i0 >= 0 and i1 >= 0:
            cut = slice(i0, i1 + 1)
            _check_segment(out, i0, q[cut], v[cut], a[cut], wp[k - 1], wp[k], pos_tol, vtol, atol)
    summary = {
        "ticks": n_ticks,
        "duration_s": float(t[-1]) if n_ticks else 0.0,
        "waypoint_ticks": ticks,
        "peak_v": np.max(np.abs(v), axis=0),
        "peak_a": np.max(np.abs(a), axis=0),
        "peak_jerk": np.max(da, axis=0) / dt if n_ticks > 1 else np.zeros(n_joints),
        "counts": {kind: sum(1 for x in out if x.kind == kind) for kind in KINDS},
    }
    return out, summary


def format_violation(x):
    joint = f"q{x.joint}" if x.joint else "-"
    return f"{x.kind:<10} joint {joint:<3} tick {x.tick:>7}  value {x.value:.9g}  limit {x.limit:.9g}"


def format_summary(violations, summary):
    """A table: per kind, the count and the worst value beside its limit."""
    lines = [f"{summary['ticks']} ticks, {summary['duration_s']:.6f} s, "
             f"waypoint ticks {summary['waypoint_ticks']}",
             f"{'check':<10} {'count':>7} {'worst':>14} {'limit':>14}"]
    for kind in KINDS:
        mine = [x for x in violations if x.kind == kind]
        if mine:
            worst = max(mine, key=lambda x: abs(x.value - x.limit))
            lines.append(f"{kind:<10} {len(mine):>7} {worst.value:>14.9g} {worst.limit:>14.9g}")
        else:
            lines.append(f"{kind:<10} {0:>7} {'ok':>14} {'':>14}")
    fmt = lambda arr: " ".join(f"{x:10.4f}" for x in arr)  # noqa: E731
    lines.append(f"peak |v|    {fmt(summary['peak_v'])}")
    lines.append(f"peak |a|    {fmt(summary['peak_a'])}")
    lines.append(f"peak |jerk| {fmt(summary['peak_jerk'])}")
    lines.append(f"violations: {len(violations)}")
    return "\n".join(lines)


def main(argv):
    ap = argparse.ArgumentParser(prog="python -m parablend check", description=__doc__.split("\n")[0])
    ap.add_argument("trajectory", help="per-tick CSV t,q1..qN,v1..vN,a1..aN")
    ap.add_argument("waypoints", help="waypoint CSV q1..qN (+ speed)")
    ap.add_argument("--vmax", required=True, help="deg/s, one value or one per joint")
    ap.add_argument("--amax", required=True, help="deg/s^2, one value or one per joint")
    ap.add_argument("--jmax", default="0", help="deg/s^3, 0 = no jerk limit")
    ap.add_argument("--rate", type=float, required=True, help="servo rate, Hz")
    ap.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance on limits")
    ap.add_argument("--pos-tol", type=float, default=1e-6, help="position tolerance, deg")
    args = ap.parse_args(argv)
    try:
        wp, _ = read_waypoints(args.waypoints)
        traj = read_trajectory(args.trajectory)
        n = wp.shape[1]
        if traj.q.shape[1] != n:
            raise ValueError(f"trajectory has {traj.q.shape[1]} joints, waypoints {n}")
        violations, summary = check(traj, wp, parse_limits(args.vmax, n), parse_limits(args.amax, n),
                                    args.rate, parse_limits(args.jmax, n), args.rtol, args.pos_tol)
    except (OSError, ValueError) as exc:
        print(f"parablend check: {exc}", file=sys.stderr)
        return 2
    for x in violations:
        print(format_violation(x))
    print(format_summary(violations, summary))
    return 1 if violations else 0
