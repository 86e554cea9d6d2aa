"""Lower bound on the total time of a waypoint sequence, independent of any planner.

``python -m parablend bound WAYPOINTS.csv [--vmax V|V1,..] [--amax ..] [--ratio R]``

(It also prints :mod:`.coupled`'s tighter bound, which sees the joints'
shared waypoint instants; docs/bound.md.)

Why a bound: it tells how far the planner's total time is from what any
planner of this family could achieve, without trusting the planner itself.

The model (from the project issue). Each joint j, on its own:

- comes to rest at its *forced stops*: the first and the last waypoint, every
  reversal of direction, and both ends of a hold (a zero-length segment of that
  joint) -- the same stops as the via rule of docs/algorithm.md section 3;
- elsewhere may pass waypoints at any speed in its direction of motion, up to
  ``vmax_j`` (``speed`` targets are ignored: they can only slow a planner down);
- changes velocity at a mean acceleration of at most ``abar_j = (1+r)/2 amax_j``
  (the transition of the paper's eq. (1), docs/algorithm.md (P1)); no jerk
  limit, no ramp floor, no rounding to ticks.

Why it bounds our planner: its waypoints lie between transitions, and a
transition of duration T covers exactly ``T (v0 + v1)/2`` (P2). Replacing every
transition by a constant acceleration of the same duration therefore leaves
position, speed and time at every waypoint unchanged and gives a trajectory with
``|a| <= abar``, ``|v| <= vmax``. The bound holds for that trajectory, hence for
the planner's waypoint times.

Minimum time of one joint. Between two consecutive stops the joint makes a
monotone run of length L. At distance x into the run its speed is at most the
envelope ``env(x) = min(sqrt(2 abar x), vmax, sqrt(2 abar (L - x)))`` (it must
start and end the run at rest). Hence ``t_b - t_a >= integral dx / env(x)``
from x_a to x_b. The time-optimal rest-to-rest profile rides on the envelope
everywhere, so the integral is attained: it is the exact minimum, and over a
whole run it is the rest-to-rest time (triangle ``2 sqrt(L/abar)``, trapezoid
``L/vmax + vmax/abar``). Stops take no time, so the minimum from waypoint a to
waypoint b is ``F_j(b) - F_j(a)``, with F_j the cumulative envelope time.

Coupling: all joints share the waypoint times, so for every a < b,
``t_b - t_a >= max_j (F_j(b) - F_j(a))``, and the bound is the longest path
``T(0) = 0, T(b) = max_{a<b} T(a) + max_j (F_j(b) - F_j(a))``. (With this
additive per-joint term the longest path equals the sum over segments of the
slowest joint's share; the general form is kept so that a tighter pairwise
term could replace it.)
"""
import argparse
import math
import sys

import numpy as np

from ..exits import EXIT_ERROR, EXIT_OK
from ..io.limits import parse_limits
from ..io.waypoint_csv import read_waypoints

# Defaults of build/host/parablend-plan (firmware/cli/parablend_plan.c).
DEFAULT_VMAX = "10"
DEFAULT_AMAX = "20"
DEFAULT_RATIO = 0.8


def rest_to_rest_time(dist, vmax, abar):
    """Shortest rest-to-rest time over a distance with |v| <= vmax, |a| <= abar."""
    dist = abs(dist)
    if dist <= vmax * vmax / abar:
        return 2.0 * math.sqrt(dist / abar)
    return dist / vmax + vmax / abar


def run_time_to(x, length, vmax, abar):
    """Time to reach x along the time-optimal rest-to-rest run of `length`.

    The integral of dx / env(x) from 0 to x, in closed form per piece:
    accelerate on sqrt(2 abar x) up to x1, cruise at vmax up to x2 = L - x1,
    decelerate on sqrt(2 abar (L - x)). x and length may be numpy arrays
    (elementwise; parablend.verify.coupled evaluates many at once).
    """
    x = np.minimum(np.maximum(x, 0.0), length)
    x1 = np.minimum(vmax * vmax / (2.0 * abar), length / 2.0)
    x2 = length - x1
    t_acc = np.sqrt(2.0 * np.minimum(x, x1) / abar)
    t_cruise = np.maximum(0.0, np.minimum(x, x2) - x1) / vmax
    t_dec = np.sqrt(2.0 * x1 / abar) - np.sqrt(2.0 * np.minimum(length - x, x1) / abar)
    return t_acc + t_cruise + t_dec


def forced_stops(pos):
    """Indices of the waypoints where a joint with positions `pos` must be at rest.

    It passes P_k moving only if the segments on both sides have the same
    non-zero sign (exact comparison, like the planner's via rule).
    """
    sign = np.sign(np.diff(pos))
    last = len(pos) - 1
    inner = [k for k in range(1, last) if not (sign[k - 1] == sign[k] != 0)]
    return [0] + inner + ([last] if last > 0 else [])


def joint_times(pos, vmax, abar):
    """F(k): the joint's minimum time from P_0 to P_k on its own (see module doc)."""
    pos = np.asarray(pos, dtype=float)
    out = np.zeros(len(pos))
    stops = forced_stops(pos)
    for p, q in zip(stops[:-1], stops[1:]):
        length = abs(pos[q] - pos[p])
        for k in range(p + 1, q + 1):
            out[k] = out[p] + run_time_to(abs(pos[k] - pos[p]), length, vmax, abar)
    return out


def lower_bound(waypoints, vmax, amax, ratio):
    """Lower bound on the time to visit all waypoints (K x N), start and end at rest.

    vmax, amax: scalars or length-N arrays (deg/s, deg/s^2); ratio: r in [0, 1).
    Returns (total_s, per_waypoint_s): per_waypoint_s[k] bounds the time at
    which P_k is reached (per_waypoint_s[0] = 0, per_waypoint_s[-1] = total_s).
    """
    wp = np.atleast_2d(np.asarray(waypoints, dtype=float))
    n_wp, n_joints = wp.shape
    vmax = np.broadcast_to(np.asarray(vmax, dtype=float), (n_joints,))
    abar = np.broadcast_to((1.0 + ratio) / 2.0 * np.asarray(amax, dtype=float), (n_joints,))
    if np.any(vmax <= 0) or np.any(abar <= 0) or not 0.0 <= ratio < 1.0:
        raise ValueError("need vmax > 0, amax > 0, 0 <= ratio < 1")
    # F[j, k], then the longest path over all pairs a < b.
    cum = np.array([joint_times(wp[:, j], vmax[j], abar[j]) for j in range(n_joints)])
    best = np.zeros(n_wp)
    for b in range(1, n_wp):
        pair_min = np.max(cum[:, b][:, None] - cum[:, :b], axis=0)  # over joints
        best[b] = np.max(best[:b] + pair_min)
    return float(best[-1]), best


def main(argv):
    ap = argparse.ArgumentParser(prog="python -m parablend bound", description=__doc__.split("\n")[0])
    ap.add_argument("waypoints", help="waypoint CSV (q1..qN, optional speed: ignored)")
    ap.add_argument("--vmax", default=DEFAULT_VMAX, help="deg/s, one value or one per joint")
    ap.add_argument("--amax", default=DEFAULT_AMAX, help="deg/s^2, one value or one per joint")
    ap.add_argument("--ratio", type=float, default=DEFAULT_RATIO, help="constant-acceleration ratio r")
    args = ap.parse_args(argv)
    try:
        wp, _ = read_waypoints(args.waypoints)
        n = wp.shape[1]
        limits = parse_limits(args.vmax, n), parse_limits(args.amax, n)
        total, per_wp = lower_bound(wp, *limits, args.ratio)
        from .coupled import lower_bound as coupled_lower_bound  # it builds on this module
        tight, _ = coupled_lower_bound(wp, *limits, args.ratio)
    except (OSError, ValueError) as exc:
        print(f"parablend bound: {exc}", file=sys.stderr)
        return EXIT_ERROR
    print(f"{'waypoint':>8} {'t_bound_s':>10} {'segment_s':>10}")
    for k, t in enumerate(per_wp):
        seg = t - per_wp[k - 1] if k else 0.0
        print(f"{k:>8} {t:>10.5f} {seg:>10.5f}")
    print(f"lower bound: {total:.6f} s")
    print(f"coupled lower bound: {tight:.6f} s (parablend.verify.coupled)")
    return EXIT_OK
