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
dq          over a window of m_q ticks, |(q[i+m]-q[i]) - trapezoid sum of v|
            / (m dt) <= amax dt / 4 (1 + rtol) + 2 eq / (m dt) + ev: the
            trapezoid rule's worst error per tick when |a| <= amax (m = 1:
            |(q[i+1]-q[i])/dt - (v[i]+v[i+1])/2|)
dv          the same for v and a over m_v ticks: J dt / 4 (1 + rtol) +
            2 ev / (m dt) + ea, with J = jmax, or amax / (2 dt) without a
            jerk limit (the discrete jerk that `astep` allows); the
            planner's ramps (>= 4 ticks) stay far inside it
fd_v        |q[i+m]-q[i]| / (m dt) <= vmax (1 + rtol) + 2 eq / (m dt): the
            mean velocity over a window cannot exceed vmax
fd_a        |q[i+m] - 2 q[i] + q[i-m]| / (m dt)^2 <= amax (1 + rtol) +
            4 eq / (m dt)^2: the second difference is a weighted mean of
            a(t) over [i-m, i+m] (a hat kernel of unit area)
fd_j        only when jmax > 0: |third difference over steps of m| / (m dt)^3
            <= jmax (1 + rtol) + 8 eq / (m dt)^3: a weighted mean of the
            jerk over 3 m ticks (a quadratic B-spline kernel of unit area;
            the profile is C2, so its jerk is the derivative of a). At wire
            resolution the window (3 x 35 ticks at 1 kHz for jmax 1000)
            is longer than the planner's jerk pulses, so there the jerk is
            effectively checked through the reported a (jerk, dv, dq)
overshoot   on a segment's ticks, q within [min, max] of its two waypoints
            (+- pos_tol)
(legs)      a waypoint inside an exactly collinear run (its neighbours and
            it on one line, forwards, no joint reversing) may be
            passed between ticks (docs/algorithm.md sec. 6): when no tick
            is on it, the ticks between the matched waypoints around it
            are one segment (overshoot, direction, hold) and each lies
            within pos_tol of their line ("waypoint" otherwise)
direction   on a segment's ticks, s v >= -rtol vmax and s (q[i+1]-q[i]) >=
            -pos_tol for the segment's sign s != 0
hold        on a segment of zero length for a joint: |q - P| <= pos_tol,
            |v| <= rtol vmax, |a| <= rtol amax
=========== ================================================================

Resolution. eq, ev, ea (``Resolution``) bound the error of each recorded
q, v, a (0 for the planner's own CSV, ``WIRE`` for a recording of the CAN
stream). Every tolerance above grows by what that error can cause: value
checks by e (|v| <= vmax (1 + rtol) + ev, pos_tol + eq, ...), differences
of two values by 2 e (jerk by 2 ea / dt, astep by 2 ea). A difference
quotient over one tick would amplify eq by 1/dt (2e-4 deg / 1 ms = 0.2
deg/s; and 4 eq / dt^2 = 400 deg/s^2 for the second difference), so the
finite-difference checks use a window of m ticks, the smallest for which
the quantisation term is at most FD_SLACK = 2 % of the limit (fd_v, fd_a,
fd_j),
or at most the trapezoid term (dq: m_q >= 8 eq / (amax dt^2); dv likewise
with ev and J). With e = 0, m = 1 and every check is the plain one above,
except that fd_v/fd_a use eq >= Q_FLOOR_DEG = 1e-9 deg (the agreement of
the two implementations), which keeps m = 1 at any usual rate.

A Violation's joint is 1-based (0 when it concerns no single joint); tick is
the row index (for a difference between ticks i-1 and i: i); value and
limit are in the check's units; for fd_a and fd_j the tick is the window's
centre.
"""
import argparse
import collections
import sys

import numpy as np

from ..can import proto
from ..exits import EXIT_ERROR, EXIT_OK, EXIT_USAGE
from ..io.limits import parse_limits
from ..io.trajectory_csv import Trajectory, read_trajectory  # noqa: F401 (Trajectory: callers)
from ..io.waypoint_csv import read_waypoints

Violation = collections.namedtuple("Violation", "kind joint tick value limit")
KINDS = ("step", "start", "end", "waypoint", "vmax", "amax", "jerk", "astep", "dq", "dv",
         "fd_v", "fd_a", "fd_j", "overshoot", "direction", "hold")
#: The kinds that assume every waypoint on a common tick (check's inner_exact).
INNER_KINDS = ("waypoint", "overshoot", "direction", "hold")

Resolution = collections.namedtuple("Resolution", "q_deg v_deg_s a_deg_s2")
#: The planner's own CSV: values are exact up to double rounding.
EXACT = Resolution(0.0, 0.0, 0.0)
#: A recording of the CAN setpoint stream (docs/protocol.md sec. 4): one LSB
#: of each signal, the DBC's scale of Pos, Vel, Acc (1e-4 deg, 1.5e-3 deg/s,
#: 1.5e-2 deg/s^2). Encoding rounds to nearest, so the error is LSB/2, plus up
#: to 0.2 LSB of float arithmetic on the MCU (measured worst: 0.61, 0.51,
#: 0.51 LSB); one full LSB leaves room for the float planner's own rounding.
WIRE = Resolution(*(proto.signal(proto.SETPOINTS[0], s).scale for s in ("Pos", "Vel", "Acc")))
#: Relative tolerance on limits for a recording: the float core keeps |v|,
#: |a| within its limits up to 1e-5 relative (docs/protocol.md sec. 4).
WIRE_RTOL = 1e-5
#: Allowed inflation of vmax/amax by quantisation in fd_v/fd_a (fraction).
FD_SLACK = 0.02
#: Floor of eq for the finite differences of exact output (docs/algorithm.md:
#: the implementations agree to 1e-9 deg).
Q_FLOOR_DEG = 1e-9

def waypoint_ticks(q, waypoints, pos_tol, a=None, amax=None, q_res=0.0):
    """Tick of each waypoint (-1 if missed), matched in order by all joints at once.

    Greedy: the first tick after the previous waypoint's tick where every joint
    is within pos_tol, moved to the closest tick of that run of matching ticks
    (a joint creeping to rest can be within pos_tol one tick early).

    With quantised positions (q_res > 0) a joint creeping to rest shows the
    waypoint's exact value on several ticks, so "closest" ties. The planner
    outputs a = 0 on every waypoint tick (every transition ends at zero
    acceleration), so among the ticks within q_res of the closest one, the
    one with the least sum |a_j| / amax_j is taken (when a is given).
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
        run = err[first:end + 1]
        best = first + int(np.argmin(run))
        if a is not None and q_res > 0:
            near = np.flatnonzero(run <= run.min() + q_res) + first
            score = np.sum(np.abs(a[near]) / np.asarray(amax, dtype=float), axis=1)
            best = int(near[int(np.argmin(score))])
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


def leg_inner(wp):
    """Waypoints inside exactly collinear runs (sec. 6's legs: P_{k-1}, P_k,
    P_{k+1} on one line within 1e-9 + 1e-13 |q|max deg, forwards, no joint
    reversing; one joint moving alone is a line too): the ones a planner may
    pass between ticks."""
    out = np.zeros(len(wp), dtype=bool)
    if len(wp) < 3:
        return out
    d, e = wp[1:-1] - wp[:-2], wp[2:] - wp[1:-1]
    dd, ed = np.sum(d * d, axis=1), np.sum(e * d, axis=1)
    off = np.abs(e - (ed / np.where(dd > 0, dd, 1.0))[:, None] * d).max(axis=1)
    qmax = np.abs(np.stack([wp[:-2], wp[1:-1], wp[2:]])).max(axis=(0, 2))
    out[1:-1] = ((dd > 0) & (ed > 0) & (off <= 1e-9 + 1e-13 * qmax)
                 & np.all(e * d >= 0, axis=1))
    return out


def _check_line(out, i0, q, p0, p1, pos_tol):
    """Ticks i0.. (cut) within pos_tol of the line p0 p1 (a leg)."""
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    d = q - p0
    off = np.abs(d - np.outer(d @ u, u))
    _flag(out, "waypoint", off > pos_tol, off, pos_tol, i0)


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


def window_ticks(err, limit_per_tick, n_ticks):
    """Smallest window m >= 1 with err / m <= limit_per_tick (see the module doc)."""
    if err <= 0 or limit_per_tick <= 0:
        return 1
    return int(min(max(1, np.ceil(err / limit_per_tick - 1e-9)), max(1, n_ticks - 1)))


def _window_sum(x, m):
    """Sums of x[i:i+m] for every i (x: ticks x ...)."""
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    return c[m:] - c[:-m]


def _check_fd(out, q, v, a, dt, vmax, amax, jmax, jerk_eff, rtol, res):
    """dq, dv (windowed trapezoid consistency), fd_v, fd_a, fd_j, one joint at a time."""
    n_ticks, n_joints = q.shape
    eq = max(res.q_deg, Q_FLOOR_DEG)
    for j in range(n_joints):
        col = lambda x: x[:, j:j + 1]  # noqa: E731
        # dq: q[i+m] - q[i] against the trapezoid sum of v over the window.
        m = window_ticks(8 * res.q_deg, amax[j] * dt * dt, n_ticks)
        trap = _window_sum((col(v)[1:] + col(v)[:-1]) / 2 * dt, m)
        err = np.abs(col(q)[m:] - col(q)[:-m] - trap) / (m * dt)
        lim = amax[j] * dt / 4 * (1 + rtol) + 2 * res.q_deg / (m * dt) + res.v_deg_s
        _flag_joint(out, "dq", j, err[:, 0] > lim, err[:, 0], lim, m)
        # dv: the same for v and a.
        m = window_ticks(8 * res.v_deg_s, jerk_eff[j] * dt * dt, n_ticks)
        trap = _window_sum((col(a)[1:] + col(a)[:-1]) / 2 * dt, m)
        err = np.abs(col(v)[m:] - col(v)[:-m] - trap) / (m * dt)
        lim = jerk_eff[j] * dt / 4 * (1 + rtol) + 2 * res.v_deg_s / (m * dt) + res.a_deg_s2
        _flag_joint(out, "dv", j, err[:, 0] > lim, err[:, 0], lim, m)
        # fd_v: mean velocity over m ticks.
        m = window_ticks(2 * eq, FD_SLACK * vmax[j] * dt, n_ticks)
        val = np.abs(q[m:, j] - q[:-m, j]) / (m * dt)
        lim = vmax[j] * (1 + rtol) + 2 * eq / (m * dt)
        _flag_joint(out, "fd_v", j, val > lim, val, lim, m)
        # fd_a: second difference over +-m ticks (m from (m dt)^2 >= 4 eq / slack).
        m = int(min(max(1, np.ceil(np.sqrt(4 * eq / (FD_SLACK * amax[j])) / dt - 1e-9)),
                    max(1, (n_ticks - 1) // 2)))
        if n_ticks > 2 * m:
            val = np.abs(q[2 * m:, j] - 2 * q[m:-m, j] + q[:-2 * m, j]) / (m * dt) ** 2
            lim = amax[j] * (1 + rtol) + 4 * eq / (m * dt) ** 2
            _flag_joint(out, "fd_a", j, val > lim, val, lim, m)
        # fd_j: third difference over steps of m ((m dt)^3 >= 8 eq / slack).
        if jmax[j] > 0:
            m = int(min(max(1, np.ceil(np.cbrt(8 * eq / (FD_SLACK * jmax[j])) / dt - 1e-9)),
                        max(1, (n_ticks - 1) // 3)))
            if n_ticks > 3 * m:
                x = q[:, j]
                third = x[3 * m:] - 3 * x[2 * m:-m] + 3 * x[m:-2 * m] - x[:-3 * m]
                val = np.abs(third) / (m * dt) ** 3
                lim = jmax[j] * (1 + rtol) + 8 * eq / (m * dt) ** 3
                _flag_joint(out, "fd_j", j, val > lim, val, lim, (3 * m) // 2)


def _flag_joint(out, kind, j, bad, value, limit, first_tick):
    """Violations of one joint (bad, value: per tick, row r is tick first_tick + r)."""
    for i in np.flatnonzero(bad):
        out.append(Violation(kind, j + 1, int(i) + first_tick, float(value[i]), float(limit)))


def check(traj, waypoints, vmax, amax, rate, jmax=0.0, rtol=1e-9, pos_tol=1e-6, resolution=EXACT,
          inner_exact=True):
    """All invariant checks. Returns (violations, summary dict).

    traj: Trajectory (or anything with t, q, v, a arrays, q/v/a ticks x N);
    waypoints: K x N; vmax, amax, jmax: scalars or per-joint arrays;
    resolution: the error bound of the recorded values (EXACT, or WIRE for a
    recording of the CAN stream, then use rtol=WIRE_RTOL); see the module doc.
    ``inner_exact=False`` leaves out what assumes every waypoint on a common
    tick (waypoint, overshoot, direction, hold: ``INNER_KINDS``), for a path
    tolerance (parablend.verify.path_tolerance checks the path instead); the
    summary's "waypoint_ticks" is then None.
    """
    t, q, v, a = (np.asarray(x, dtype=float) for x in (traj.t, traj.q, traj.v, traj.a))
    wp = np.atleast_2d(np.asarray(waypoints, dtype=float))
    n_ticks, n_joints = q.shape
    if n_ticks == 0:
        raise ValueError("the trajectory has no ticks")
    vmax, amax, jmax = (np.broadcast_to(np.asarray(x, dtype=float), (n_joints,)) for x in (vmax, amax, jmax))
    dt = 1.0 / rate
    res = Resolution(*(float(x) for x in resolution))
    vtol, atol = rtol * vmax + res.v_deg_s, rtol * amax + res.a_deg_s2
    pos_tol = pos_tol + res.q_deg
    out = []
    _check_clock(out, t, dt)
    _check_rest(out, "start", 0, q, v, a, wp[0], pos_tol, vtol, atol)
    _check_rest(out, "end", n_ticks - 1, q, v, a, wp[-1], pos_tol, vtol, atol)
    # Limits on every tick.
    _flag(out, "vmax", np.abs(v) > vmax * (1 + rtol) + res.v_deg_s, np.abs(v), vmax)
    _flag(out, "amax", np.abs(a) > amax * (1 + rtol) + res.a_deg_s2, np.abs(a), amax)
    da = np.abs(np.diff(a, axis=0))
    jerk_lim = jmax * (1 + rtol) + 2 * res.a_deg_s2 / dt
    _flag(out, "jerk", (jmax > 0) & (da / dt > jerk_lim), da / dt, jmax, 1)
    _flag(out, "astep", da >= amax / 2 + 2 * res.a_deg_s2, da, amax / 2, 1)
    # Finite differences (see the module table for the tolerances).
    jerk_eff = np.where(jmax > 0, jmax, amax / (2 * dt))
    _check_fd(out, q, v, a, dt, vmax, amax, jmax, jerk_eff, rtol, res)
    # Waypoints, then each segment between two matched waypoint ticks.
    ticks = waypoint_ticks(q, wp, pos_tol, a, amax, res.q_deg) if inner_exact else []
    passable = leg_inner(wp) if inner_exact else []
    for k, i in enumerate(ticks):
        if i < 0 and not passable[k]:
            err = np.max(np.abs(q - wp[k]), axis=1)
            near = int(np.argmin(err))
            joint = int(np.argmax(np.abs(q[near] - wp[k]))) + 1
            out.append(Violation("waypoint", joint, near, float(err[near]), pos_tol))
    matched = [k for k, i in enumerate(ticks) if i >= 0]
    for k0, k1 in zip(matched, matched[1:]):
        if k1 > k0 + 1 and not np.all(passable[k0 + 1:k1]):
            continue              # a waypoint missed (flagged above)
        cut = slice(ticks[k0], ticks[k1] + 1)
        _check_segment(out, ticks[k0], q[cut], v[cut], a[cut], wp[k0], wp[k1], pos_tol, vtol, atol)
        if k1 > k0 + 1:           # a leg's inside: on its line
            _check_line(out, ticks[k0], q[cut], wp[k0], wp[k1], pos_tol)
    summary = {
        "ticks": n_ticks,
        "duration_s": float(t[-1]) if n_ticks else 0.0,
        "waypoint_ticks": ticks if inner_exact else None,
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
    head = [f"{summary['ticks']} ticks, {summary['duration_s']:.6f} s, "
            f"waypoint ticks {summary['waypoint_ticks']}"]
    return "\n".join(head + table_lines(violations, summary, KINDS))


def table_lines(violations, summary, kinds):
    """The rows of a summary table (also verify.py's): one per kind in
    ``kinds``, the peaks, the total."""
    lines = [f"{'check':<10} {'count':>7} {'worst':>14} {'limit':>14}"]
    for kind in kinds:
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
    return lines


def add_file_and_limit_arguments(ap, trajectory_name):
    """The arguments ``parablend check`` and ``parablend verify`` share: the
    per-tick CSV (named ``trajectory_name``), the waypoints and the limits."""
    ap.add_argument(trajectory_name, help="per-tick CSV t,q1..qN,v1..vN,a1..aN")
    ap.add_argument("waypoints", help="waypoint CSV q1..qN (+ speed)")
    ap.add_argument("--vmax", required=True, help="deg/s, one value or one per joint")
    ap.add_argument("--amax", required=True, help="deg/s^2, one value or one per joint")
    ap.add_argument("--jmax", default="0", help="deg/s^3, 0 = no jerk limit")


def main(argv):
    ap = argparse.ArgumentParser(prog="python -m parablend check", description=__doc__.split("\n")[0])
    add_file_and_limit_arguments(ap, "trajectory")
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
        return EXIT_USAGE
    for x in violations:
        print(format_violation(x))
    print(format_summary(violations, summary))
    return EXIT_ERROR if violations else EXIT_OK
