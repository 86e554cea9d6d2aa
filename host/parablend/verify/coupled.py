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
7. Pairs. Step 4 caps the speeds at P_k and at P_{m+1} one at a time, but a
   joint that passes both (inner waypoints of one run) and covers S in the
   window k..m between them (duration D >= B) must fit both brakings:
   S >= g(u_k, u_{m+1}, D) >= g(u_k, u_{m+1}, B), g the integral over
   [0, D] of max(0, u_k - A s, u_{m+1} - A (D - s)) (the lower velocity
   envelope; it grows with D as the two ramps separate, and with each speed).
   Segment a = k-1 lasts at least t_a(u_k) (step 3 with the cap at P_k set
   to u_k) and b = m+1 at least t_b(u_{m+1}); both fall as the speed grows.
   So D_a + D_b >= X = min over feasible (u_k, u_{m+1}) of t_a + t_b. On a
   cell [lo, hi] of u_k, t_a >= t_a(hi) and u_{m+1} <= u_max(lo) (the largest
   exit speed g allows from lo, by bisection, rounded up; g(lo, 0) > S: no
   trajectory enters the cell), so min over cells of t_a(hi) +
   t_b(u_max(lo)) <= X (cells: PAIR_CELLS, the three lowest refined once).
8. Pair total. For pairs (a, b) that share no segment,
   sum_k D_k >= sum over the others of B_k + sum over the pairs of
   max(X, B_a + B_b): the total adds each chosen pair's X - B_a - B_b > 0
   (chosen greedily; any choice is valid).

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
#: Longest window of step 7 and cells of its speed grid (refined once).
PAIR_WINDOW = 3
PAIR_CELLS = 64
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


def cone_ends(p, q, x, vmax, acc, caps):
    """Step 2 on the run p..q: c_f[i] = max over waypoints <= i of
    x - w^2/2A, c_b[i] = min over waypoints >= i of x + w^2/2A (the stops
    with w = 0, the inner ones with their caps, at most vmax)."""
    w2 = np.array([0.0] + [min(caps[i], vmax) ** 2 for i in range(p + 1, q)] + [0.0])
    c_f = np.maximum.accumulate(x - w2 / (2.0 * acc))
    c_b = np.minimum.accumulate((x + w2 / (2.0 * acc))[::-1])[::-1]
    return c_f, c_b


def piece_time(x_lo, x_hi, c_f, c_b, vmax, acc):
    """Step 3: the time from x_lo to x_hi under the envelope of a rest-to-rest
    run from c_f to c_b (c_f <= x_lo <= x_hi <= c_b), lowered for rounding;
    any of them may be arrays (one time each)."""
    t_end = run_time_to(x_hi - c_f, c_b - c_f, vmax, acc)
    return t_end - run_time_to(x_lo - c_f, c_b - c_f, vmax, acc) - SAFETY * (1.0 + t_end)


def segment_times(runs, n_seg, vmax, acc, caps):
    """Step 2-3: per segment, the joint's shortest time given speed caps
    (caps[i] bounds its speed at waypoint i; only inner waypoints of a run
    are read, the stops count as 0)."""
    out = np.zeros(n_seg)
    for p, q, x in runs:
        length = x[-1]
        if length <= 0.0:
            continue
        c_f, c_b = cone_ends(p, q, x, vmax, acc, caps)
        # all the run's segments k = p..q-1 at once: from x_k to x_{k+1}
        x_lo, x_hi = x[:-1], x[1:]
        out[p:q] = np.maximum(piece_time(x_lo, x_hi, c_f[:-1], c_b[1:], vmax, acc),
                              piece_time(x_lo, x_hi, 0.0, length, vmax, acc))  # step 6: never below bound.py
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


def window_min_dist(u_a, u_b, dur_s, acc):
    """Step 7: the least distance a joint covers in dur_s from speed u_a to
    u_b without backing up, |u'| <= acc: the integral over [0, dur_s] of
    max(0, u_a - A t, u_b - A (dur_s - t)) (arrays broadcast)."""
    ab = acc * dur_s
    hi, lo = np.maximum(u_a, u_b), np.minimum(u_a, u_b)
    both = (u_a * u_a + u_b * u_b) / (2.0 * acc)             # two whole triangles
    one = hi * dur_s - acc * dur_s * dur_s / 2.0              # one ramp above the other
    c = (u_a + u_b - ab) / 2.0                                # where the ramps cross
    cut = (u_a * u_a + u_b * u_b - 2.0 * c * c) / (2.0 * acc)
    return np.where(u_a + u_b <= ab, both, np.where(hi - lo >= ab, one, cut))


def max_exit_speed(u_a, dist, dur_s, acc, cap):
    """Step 7: per u_a, an upper bound on the speed u_b <= cap at which the
    joint can leave a window of dist and duration >= dur_s entered at u_a
    (window_min_dist grows with u_b); NaN where even u_b = 0 covers too much.
    dist is first raised by a margin far above window_min_dist's rounding, so
    every answer is an upper bound for the true dist too."""
    u_a = np.asarray(u_a, dtype=float)
    dist = dist * (1.0 + 1e-9) + 1e-12
    lo, hi = np.zeros(u_a.shape), np.full(u_a.shape, cap)
    for _ in range(32):  # hi - lo = cap / 2^32: far below what a time notices
        mid = (lo + hi) / 2.0
        fits = window_min_dist(u_a, mid, dur_s, acc) <= dist
        lo, hi = np.where(fits, mid, lo), np.where(fits, hi, mid)
    out = np.where(window_min_dist(u_a, cap, dur_s, acc) <= dist, cap, hi)
    return np.where(window_min_dist(u_a, 0.0, dur_s, acc) <= dist, out, np.nan)


def pair_bounds(runs, seg_s, vmax, acc, caps):
    """Step 7 for one joint: (a, b, X) with D_a + D_b >= X, for windows
    k..m between two inner waypoints P_k and P_{m+1} of a run (up to
    PAIR_WINDOW segments), a = k-1, b = m+1."""
    out = []
    for p, q, x in runs:
        if x[-1] <= 0.0:
            continue
        c_f, c_b = cone_ends(p, q, x, vmax, acc, caps)
        for k in range(p + 1, q - 1):
            for m in range(k, min(q - 1, k + PAIR_WINDOW)):
                a, b = k - 1, m + 1
                dist, dur_s = x[m + 1 - p] - x[k - p], float(np.sum(seg_s[k:m + 1]))

                def t_a(u):  # segment a, speed <= u at its end P_k
                    return piece_time(x[a - p], x[k - p], c_f[a - p],
                                      np.minimum(x[k - p] + u * u / (2.0 * acc), c_b[k + 1 - p]), vmax, acc)

                def t_b(u):  # segment b, speed <= u at its start P_{m+1}
                    return piece_time(x[b - p], x[b + 1 - p],
                                      np.maximum(x[b - p] - u * u / (2.0 * acc), c_f[m - p]), c_b[b + 1 - p],
                                      vmax, acc)

                # (0, 0) is always feasible, so X <= t_a(0) + t_b(0): skip what cannot gain.
                if t_a(0.0) + t_b(0.0) <= seg_s[a] + seg_s[b]:
                    continue
                w_a, w_b = min(caps[k], vmax), min(caps[m + 1], vmax)

                def cells(lo, hi):  # per cell [lo, hi] of u_a: a lower bound on t_a + t_b
                    u_b = max_exit_speed(lo, dist, dur_s, acc, w_b)
                    return np.where(np.isnan(u_b), np.inf, t_a(hi) + t_b(np.nan_to_num(u_b)))

                grid = np.linspace(0.0, w_a, PAIR_CELLS + 1)
                low = cells(grid[:-1], grid[1:])
                best = np.argsort(low)[:3]  # refine the likeliest cells, keep the others' bounds
                fine = np.concatenate([np.linspace(grid[i], grid[i + 1], PAIR_CELLS + 1) for i in best])
                edge = np.arange(len(fine) - 1) % (PAIR_CELLS + 1) != PAIR_CELLS  # not across two cells
                refined = cells(fine[:-1][edge], fine[1:][edge])
                out.append((a, b, min(float(np.min(refined)), float(np.min(np.delete(low, best), initial=np.inf)))))
    return out


def pair_gain(pairs, seg_s):
    """Step 8: the extra time of pairs whose segments do not overlap
    (greedy, largest gain first)."""
    used, gain = set(), 0.0
    for extra, a, b in sorted(((x_s - seg_s[a] - seg_s[b], a, b) for a, b, x_s in pairs), reverse=True):
        if extra <= 0.0:
            break
        if a not in used and b not in used:
            used.update((a, b))
            gain += extra
    return gain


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
    the segment from P_k to P_{k+1} (step 6), and total_s >= sum(seg_s)
    adds step 8's pair gains, which bound sums of two durations only.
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
    pairs = [pr for j in range(n_joints) for pr in pair_bounds(runs[j], seg, vmax[j], acc[j], caps[j])]
    # Each segment of the original maps to its kept row; the dropped ones take 0.
    seg_full[keep[1:] - 1] = seg
    return float(np.sum(seg_full) + pair_gain(pairs, seg)), seg_full


def lower_bound(waypoints, vmax, amax, ratio):
    """The coupled bound for the planner's family (A = (1+r)/2 amax, at rest
    on every hold: module doc), never below :func:`.bound.lower_bound`. Same
    arguments as that; returns (total_s, seg_s)."""
    base, _ = uncoupled_lower_bound(waypoints, vmax, amax, ratio)
    abar = (1.0 + ratio) / 2.0 * np.asarray(amax, dtype=float)
    total, seg = coupled_bound(waypoints, vmax, abar, duplicates_stop=True)
    return max(total, base), seg
