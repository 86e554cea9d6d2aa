"""A lower bound on the total time that sees the coupling of the joints.

Why: :mod:`.bound` lets every joint pass every inner waypoint of a run at its
own envelope speed, as if the other joints did not exist. But all joints share
the waypoint instants, so a segment lasts at least as long as its slowest
joint needs, and a joint that moves only a little in a long segment cannot
have entered it fast (it cannot brake harder than its acceleration limit, and
it may not back up). On the random sets of ``make bench`` the worst cases are
of that kind (issue 10 part 4): their planner time over :mod:`.bound` says
more about the bound than about the planner.

The contract (what a trajectory must meet for the bound to hold). Waypoints
P_0 .. P_{K-1} (K x N), each joint j a path q_j(t), instants
0 = t_0 <= t_1 <= ... <= t_{K-1} = total, D_k = t_{k+1} - t_k, with:

- C1 |q_j'| <= V_j and q_j' is A_j-Lipschitz (|q_j''| <= A_j where it
  exists); a jerk limit only removes trajectories, so it is not used;
- C2 q_j(t_k) = P_{k,j} for every joint at the same instant t_k (a common
  tick is a special case);
- C3 at rest at t_0 and t_{K-1};
- C4 no overshoot: on [t_k, t_{k+1}] each q_j is monotone (from P_k to P_{k+1}).

Our planner meets it with A_j = abar_j = (1+r)/2 amax_j: :mod:`.bound`'s
module doc replaces each transition (paper eq. (1)) by the constant
acceleration of the same duration, which keeps every waypoint's position,
speed and instant, keeps |v| <= V (a linear blend of two speeds within V) and
keeps each segment monotone (a blend of two speeds of one sign). Ruckig and
any other generator meet it with A_j = amax_j where they do not overshoot.

The argument (numbered as the code cites it):

1. Forced stops. Exact duplicate waypoints (every joint holds) are dropped
   first: there D_k may be 0 and nothing else follows (our planner rests
   there, docs/algorithm.md section 3, so for it they stay, as stops). Then every segment
   has a joint that moves, so D_k > 0. A joint that holds in a segment of
   positive duration is still all along it (C4), so its speed is 0 at both
   ends; a joint that reverses at P_k has q' >= 0 on one side and <= 0 on the
   other, and q' is continuous (C1), so it is 0 at t_k. With C3 these are the
   forced stops of :func:`.bound.forced_stops`. Between two consecutive stops
   p < q the joint makes a monotone run: x(t) = |q_j(t) - P_{p,j}| grows from
   0 to L, at speed u = x' >= 0.
2. Cones. Let x_i be the run's distance at P_i and w_i an upper bound on
   u(t_i) (0 at the stops, V elsewhere to begin with). Since
   |d(u^2)/dt| = 2 u |u'| <= 2 A x', for every t:
   u(t)^2 <= w_i^2 + 2 A |x(t) - x_i|. On the run's piece between x_k and
   x_{k+1}, the cones of the waypoints at or before P_k rise with slope 2A
   in u^2 and the later ones fall with slope 2A, so their minimum is one
   rising and one falling cone: u <= env(x) = min(V, sqrt(2A (x - c_f)),
   sqrt(2A (c_b - x))) with c_f = max_{i<=k} (x_i - w_i^2 / 2A) and
   c_b = min_{i>k} (x_i + w_i^2 / 2A), i over the run's waypoints. That is
   the envelope of a rest-to-rest run from c_f to c_b.
3. Time. x is monotone, so D_k >= integral of dx / u over [x_k, x_{k+1}] >=
   integral of dx / env(x): exactly the time from x_k - c_f to x_{k+1} - c_f
   along the time-optimal rest-to-rest run of length c_b - c_f,
   :func:`.bound.run_time_to` (closed form, no grid). Hence
   D_k >= B_k = max_j T_{k,j}; with every w_i = V it is :mod:`.bound`'s time.
4. Speed caps. Let joint j pass an inner waypoint P_i of its run at speed v
   and cover S in the window of segments i .. m after it (all in its run),
   which lasts D >= B = B_i + .. + B_m. It is monotone and brakes at most at
   A, so u(t_i + s) >= max(0, v - A s) and
   S >= integral_0^D max(0, v - A s) ds >= md(v, B),
   md(v, B) = v b - A b^2 / 2 with b = min(B, v/A) (md grows with D and with
   v). Solving md(v, B) <= S: v <= sqrt(2 A S) if S <= A B^2 / 2 (it must
   fit its braking distance), else v <= S/B + A B/2. The same holds
   backwards in time over windows m .. i-1 before P_i. So w_i = min(V, every
   such cap) bounds u(t_i) (windows of up to WINDOW segments: fewer
   windows only loosen the bound).
5. Iterate. New caps shrink the cones, so T and B grow (step 3), so the caps
   shrink again (step 4). Every round keeps every statement true for every
   trajectory of the contract (by induction), so stopping after any round
   gives a bound; we stop when the caps no longer change (or after ROUNDS).
6. Total. total = sum_k D_k >= sum_k B_k. Each B_k also takes the max with
   the uncapped time of step 3 (the :mod:`.bound` time), and
   :func:`lower_bound` the max with :func:`.bound.lower_bound`, so it is
   never below :mod:`.bound`.

Rounding. The only approximation is double rounding in closed forms. Each
T_{k,j} is lowered by SAFETY * (1 s + the run's time to x_{k+1}) (a few ulps
of the run time are lost in the difference of step 3, far below that), and
each cap raised by a factor 1 + SAFETY, so floating point errs low
(:func:`lower_bound`'s final max with :mod:`.bound` is that module's own
rounding).
"""
import math

import numpy as np

from .bound import forced_stops, lower_bound as uncoupled_lower_bound, run_time_to

#: Relative margin for double rounding (see the module doc).
SAFETY = 1e-12
#: Longest window of segments in step 4.
WINDOW = 8
#: Most rounds of step 5 (the caps converge in a handful on the bench's sets).
ROUNDS = 60


def stop_cap(dist, dur_s, acc):
    """Step 4: the largest v with md(v, dur_s) <= dist, rounded up.

    A joint that passes a waypoint at v and then covers only `dist` in at
    least `dur_s` without backing up can have had at most this speed.
    """
    if dur_s <= 0.0:
        return math.inf
    if dist <= acc * dur_s * dur_s / 2.0:
        cap = math.sqrt(2.0 * acc * dist)
    else:
        cap = dist / dur_s + acc * dur_s / 2.0
    return cap * (1.0 + SAFETY)


def runs_of(pos):
    """Per run (p, q, x): consecutive forced stops and the distances x_i
    = |pos_i - pos_p| of its waypoints p..q (step 1)."""
    stops = forced_stops(pos)
    return [(p, q, np.abs(pos[p:q + 1] - pos[p])) for p, q in zip(stops[:-1], stops[1:])]


def segment_times(runs, n_seg, vmax, acc, caps):
    """Step 2-3: per segment, the joint's shortest time given speed caps
    (caps[i] bounds its speed at waypoint i; only inner waypoints of a run
    are read, the stops count as 0)."""
    out = np.zeros(n_seg)
    for p, q, x in runs:
        length = x[-1]
        if length <= 0.0:
            continue
        w2 = np.array([0.0] + [min(caps[i], vmax) ** 2 for i in range(p + 1, q)] + [0.0])
        c_f = np.maximum.accumulate(x - w2 / (2.0 * acc))             # over i <= k
        c_b = np.minimum.accumulate((x + w2 / (2.0 * acc))[::-1])[::-1]  # over i >= k
        for k in range(p, q):
            lo, hi = c_f[k - p], c_b[k + 1 - p]
            span = hi - lo
            t_end = run_time_to(x[k + 1 - p] - lo, span, vmax, acc)
            t_seg = t_end - run_time_to(x[k - p] - lo, span, vmax, acc)
            u_end = run_time_to(x[k + 1 - p], length, vmax, acc)
            uncapped = u_end - run_time_to(x[k - p], length, vmax, acc)
            out[k] = max(t_seg, uncapped) - SAFETY * (1.0 + max(t_end, u_end))
    return out


def new_caps(runs, dist, seg_s, vmax, acc, caps):
    """Step 4 for one joint: caps at its runs' inner waypoints from the
    windows of segment durations seg_s (lower bounds) around each."""
    out = caps.copy()
    for p, q, _ in runs:
        for i in range(p + 1, q):
            w = min(out[i], vmax)
            s, d = 0.0, 0.0
            for m in range(i, min(q, i + WINDOW)):       # windows i..m after P_i
                s, d = s + dist[m], d + seg_s[m]
                w = min(w, stop_cap(s, d, acc))
            s, d = 0.0, 0.0
            for m in range(i - 1, max(p, i - WINDOW) - 1, -1):  # windows m..i-1 before it
                s, d = s + dist[m], d + seg_s[m]
                w = min(w, stop_cap(s, d, acc))
            out[i] = w
    return out


def distinct_rows(wp):
    """Step 1: indices of the waypoints kept once exact duplicates are dropped."""
    keep = [0] + [k for k in range(1, len(wp)) if np.any(wp[k] != wp[k - 1])]
    return np.array(keep)


def coupled_bound(waypoints, vmax, acc, duplicates_stop=False):
    """Lower bound on the total time of every trajectory of the contract
    (module doc) through `waypoints` (K x N) with |v| <= vmax and |a| <= acc
    (scalars or length-N arrays, deg/s and deg/s^2). duplicates_stop: the
    trajectories also rest at a waypoint that repeats the previous one (our
    planner's via rule), so it is kept as a stop rather than dropped (step 1).

    Returns (total_s, seg_s): seg_s[k] (K-1 values) bounds the duration of
    the segment from P_k to P_{k+1}, and total_s = sum(seg_s).
    """
    wp = np.atleast_2d(np.asarray(waypoints, dtype=float))
    n_wp, n_joints = wp.shape
    vmax = np.broadcast_to(np.asarray(vmax, dtype=float), (n_joints,))
    acc = np.broadcast_to(np.asarray(acc, dtype=float), (n_joints,))
    if np.any(vmax <= 0) or np.any(acc <= 0) or not np.all(np.isfinite(wp)):
        raise ValueError("need finite waypoints, vmax > 0, acc > 0")
    seg_full = np.zeros(max(n_wp - 1, 0))
    keep = np.arange(n_wp) if duplicates_stop else distinct_rows(wp)
    if len(keep) < 2:
        return 0.0, seg_full
    sub = wp[keep]
    n_seg = len(sub) - 1
    runs = [runs_of(sub[:, j]) for j in range(n_joints)]
    dist = np.abs(np.diff(sub, axis=0))
    caps = np.full((n_joints, len(sub)), math.inf)
    for _ in range(ROUNDS):
        seg = np.max([segment_times(runs[j], n_seg, vmax[j], acc[j], caps[j]) for j in range(n_joints)], axis=0)
        capped = np.array([new_caps(runs[j], dist[:, j], seg, vmax[j], acc[j], caps[j]) for j in range(n_joints)])
        if np.all(capped >= caps * (1.0 - 1e-12)):
            break  # converged: a further round would change B by rounding only
        caps = np.minimum(caps, capped)
    # Each segment of the original maps to its kept row; the dropped ones take 0.
    seg_full[keep[1:] - 1] = seg
    return float(np.sum(seg_full)), seg_full


def lower_bound(waypoints, vmax, amax, ratio):
    """The coupled bound for the planner's family (A = (1+r)/2 amax, at rest
    on every hold: module doc), never below :func:`.bound.lower_bound`. Same
    arguments as that; returns (total_s, seg_s)."""
    base, _ = uncoupled_lower_bound(waypoints, vmax, amax, ratio)
    abar = (1.0 + ratio) / 2.0 * np.asarray(amax, dtype=float)
    total, seg = coupled_bound(waypoints, vmax, abar, duplicates_stop=True)
    return max(total, base), seg
