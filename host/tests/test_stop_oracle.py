"""An oracle for starvation (R5) and the two stops, independent of the C
core's searches and of the reference planner's: the C core is driven through
build/host/parablend-plan's test events (--starve-at, --stop-at,
--quick-stop-at, --ticks-after-end) and its ticks are checked against the
contract of firmware/include/parablend/planner.h and brake.h only:

- starved at waypoint k: the motion rests exactly (1e-9 deg) on P_k on a
  tick, v = a = 0 there; every limit holds on every tick; no joint leaves
  [P_{k-1}, P_k] on the way; the segment to rest is no shorter than the
  time-optimal stop of each joint (brute force, below) and no longer than
  R3 and R4 allow (R3's ceiling of the joints' shortest times, grown by R4's
  steps);
- pb_stop at tick N: the ticks are those of the run without the stop up to
  the end of the segment running at N, then the motion rests on that
  segment's waypoint (if it ends at rest) or on the next one (a segment to
  rest, checked as above), and holds there;
- pb_quick_stop at tick N: every joint is at rest no later than its
  time-optimal jerk-limited stop from its state at N (brute force), never
  exceeds a limit, and holds from then on.

The time-optimal stops are found by brute force on the time axis, not by a
formula of the core: for a duration T the reachable values of an integral
(the distance covered, or the velocity shed) form an interval whose ends are
the integrals of the pointwise envelopes of every admissible signal (e.g.
v(t) <= min(vmax, v0 + amax t, amax (T - t))); T is feasible iff the target
lies in the interval, feasibility is monotone in T, and the shortest T is
bisected. The envelopes are piecewise linear and are integrated exactly on
a grid that holds their kinks.

Nothing here depends on the via speeds (R2): the start speed of a segment
to rest is read from the ticks.
"""
import subprocess

import numpy as np
import pytest

from conftest import PAPER, plan_binary
from parablend.io.trajectory_csv import read_trajectory
from parablend.io.waypoint_csv import read_waypoints

EXACT_DEG = 1e-9      # a waypoint is reached exactly (R3), to rounding
REST = 1e-9           # v and a at rest
REL = 1e-9            # relative slack of the limit checks (rounding)
N_CASES = 24          # random cases per kind, seeded


# ---- the brute-force time-optimal stops ------------------------------------

def _integral(f, t_end, kinks):
    """Exact integral over [0, t_end] of a piecewise linear f whose kinks are
    among `kinks`: the trapezoid rule on a grid holding every kink."""
    if t_end <= 0.0:
        return 0.0
    t = np.union1d(np.linspace(0.0, t_end, 65), [k for k in kinks if 0.0 < k < t_end])
    y = f(t)
    return float(np.sum((y[1:] + y[:-1]) * np.diff(t)) / 2.0)


def _shortest(feasible, t_min):
    """Smallest T >= t_min with feasible(T), feasibility monotone in T."""
    if feasible(t_min):
        return t_min
    hi = max(t_min, 1e-6) * 2.0
    while not feasible(hi):
        hi *= 2.0
    lo = t_min
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def stop_within(u, d, vmax, amax):
    """Shortest time for a joint at speed u >= 0 (towards its target) to
    cover distance d >= 0 and be at rest there, |v| <= vmax, |a| <= amax
    (no jerk limit: a relaxation, so this bounds every real profile from
    below)."""
    if d <= 0.0 and u <= 0.0:
        return 0.0

    def feasible(T):
        hi = lambda t: np.minimum(np.minimum(vmax, u + amax * t), amax * (T - t))  # noqa: E731
        lo = lambda t: np.maximum(np.maximum(-vmax, u - amax * t), -amax * (T - t))  # noqa: E731
        kinks = [(vmax - u) / amax, T - vmax / amax, (T - u / amax) / 2.0, (vmax + u) / amax,
                 (T + u / amax) / 2.0]
        return _integral(lo, T, kinks) <= d <= _integral(hi, T, kinks)
    return _shortest(feasible, u / amax)


def quick_stop_time(v0, a0, amax, jerk):
    """Shortest time to bring (v0, a0) to (0, 0) with |a| <= amax and
    |jerk| <= jerk: the velocity shed, -v0, must lie between the integrals of
    the lowest and the highest admissible acceleration."""
    if v0 < 0.0:
        v0, a0 = -v0, -a0
    a0 = min(max(a0, -amax), amax)
    if v0 == 0.0 and a0 == 0.0:
        return 0.0

    def feasible(T):
        lo = lambda t: np.maximum(np.maximum(-amax, a0 - jerk * t), -jerk * (T - t))  # noqa: E731
        hi = lambda t: np.minimum(np.minimum(amax, a0 + jerk * t), jerk * (T - t))  # noqa: E731
        kinks = [(a0 + amax) / jerk, T - amax / jerk, (T + a0 / jerk) / 2.0, (amax - a0) / jerk,
                 (T - a0 / jerk) / 2.0]
        return _integral(lo, T, kinks) <= -v0 <= _integral(hi, T, kinks)
    return _shortest(feasible, abs(a0) / jerk)


# ---- R3 and R4 of planner.h for a segment to rest ---------------------------

def shortest_to_rest(u, s, cap, amax, jmax, ratio, rate, min_ramp):
    """A joint's shortest time over a segment to rest in the profile family
    of docs/algorithm.md 2.1 (cruise, transition, cruise, transition), with
    end speed 0: S1 (cruise at cap), S2 (the highest hump short of cap,
    found here by plain bisection), S3 (cruise at u, then stop)."""
    if s <= 0.0:
        return 0.0
    abar = (1.0 + ratio) / 2.0 * amax
    floor_s = 2.0 * min_ramp / rate / (1.0 - ratio)
    k = 8.0 / ((1.0 - ratio ** 2) * jmax) if jmax > 0.0 else 0.0
    tt = lambda x: 0.0 if x <= 0.0 else max(x / abar, floor_s, np.sqrt(k * x))  # noqa: E731
    dtr = lambda v0, v1: tt(abs(v1 - v0)) * (v0 + v1) / 2.0  # noqa: E731
    h = lambda c: dtr(u, c) + dtr(c, 0.0)  # noqa: E731
    if cap > 0.0 and h(cap) <= s:
        return tt(abs(cap - u)) + tt(cap) + (s - h(cap)) / cap
    hplus = dtr(0.0, u) + floor_s * u
    if cap > u and s >= hplus:
        lo, hi = u, cap
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            lo, hi = (mid, hi) if h(mid) <= s else (lo, mid)
        return tt(lo - u) + tt(lo) + ((s - h(lo)) / lo if lo > 0.0 else 0.0)
    return tt(u) + (s - dtr(0.0, u)) / u


def r3_r4_ticks(t_k, rate):
    """Every length R3 and R4 allow a segment whose longest shortest time is
    t_k: n = max(1, ceil(t_k rate - 1e-9)), grown by ceil(n / 16) at most 63
    times. Both roundings of a t_k within 1e-9 of a tick are allowed (this
    t_k and the core's agree to rounding, not bit for bit)."""
    out = set()
    for t in (t_k * (1.0 - 1e-9), t_k * (1.0 + 1e-9)):
        n = max(1, int(np.ceil(t * rate - 1e-9)))
        for _ in range(64):
            out.add(n)
            n += -(-n // 16)
    return out


# ---- the cases and the C runs ------------------------------------------------

class Case:
    """Waypoints and limits; run() plans them with the C core and events."""

    def __init__(self, wp, vmax, amax, jmax, ratio, rate, min_ramp):
        self.wp, self.ratio, self.rate, self.min_ramp = np.asarray(wp, float), ratio, rate, min_ramp
        n = self.wp.shape[1]
        self.vmax, self.amax, self.jmax = (np.broadcast_to(np.asarray(x, float), (n,)).copy()
                                           for x in (vmax, amax, jmax))

    def run(self, tmp_path, *events):
        path = tmp_path / "wp.csv"
        path.write_text("q1,q2,q3,q4\n" + "".join(",".join(f"{x:.17g}" for x in r) + "\n" for r in self.wp))
        fmt = lambda xs: ",".join(f"{x:.17g}" for x in xs)  # noqa: E731
        cmd = [plan_binary(), "--vmax", fmt(self.vmax), "--amax", fmt(self.amax), "--jmax", fmt(self.jmax),
               "--ratio", f"{self.ratio:.17g}", "--rate", str(self.rate), "--min-ramp-ticks",
               str(self.min_ramp)] + [str(e) for e in events] + [str(path)]
        p = subprocess.run(cmd, capture_output=True, stdin=subprocess.DEVNULL)
        assert p.returncode == 0, (cmd, p.stderr.decode())
        return read_trajectory(p.stdout)

    def quick_jerk(self):
        """J of pb_quick_stop (planner.h): amax / (max(min_ramp_ticks, 2) dt), at most jmax."""
        j = self.amax * self.rate / max(self.min_ramp, 2)
        return np.where(self.jmax > 0.0, np.minimum(j, self.jmax), j)


def random_case(rng):
    """Four joints, each moving one way (so that waypoints are passed at
    speed and starving changes the motion), some holds, limits from slow to
    fast, with and without a jerk limit."""
    k = int(rng.integers(4, 12))
    sign = np.where(rng.random(4) < 0.5, -1.0, 1.0)
    steps = sign * rng.uniform(0.2, 30.0, (k - 1, 4))
    steps[rng.random(steps.shape) < 0.1] = 0.0
    steps[np.all(steps == 0.0, axis=1), 0] = 1.0  # every segment moves
    wp = rng.uniform(-60.0, 60.0, 4) + np.vstack([np.zeros(4), np.cumsum(steps, axis=0)])
    jmax = rng.uniform(20.0, 5000.0, 4) if rng.random() < 0.4 else np.zeros(4)
    return Case(wp, rng.uniform(5.0, 80.0, 4), rng.uniform(5.0, 400.0, 4), jmax,
                float(rng.choice([0.0, 0.5, 0.8, 0.9])), int(rng.choice([250, 1000, 2000])),
                int(rng.choice([1, 2, 4, 8])))


def cases(seed):
    rng = np.random.default_rng(seed)
    return [random_case(rng) for _ in range(N_CASES)]


# ---- the checks ----------------------------------------------------------------

def at(traj, i, q):
    """Tick i is exactly on q."""
    return bool(np.all(np.abs(traj.q[i] - q) <= EXACT_DEG))


def at_rest(traj, i):
    return bool(np.all(np.abs(traj.v[i]) <= REST) and np.all(np.abs(traj.a[i]) <= REST))


def check_limits(c, traj, from_tick=0, jerk=None):
    """|v| <= vmax, |a| <= amax on every tick; the jerk between ticks within
    jmax (where set), or within `jerk` from tick from_tick on (a quick stop)."""
    assert np.all(np.abs(traj.v) <= c.vmax * (1 + REL) + 1e-12), "velocity over vmax"
    assert np.all(np.abs(traj.a) <= c.amax * (1 + REL) + 1e-12), "acceleration over amax"
    da = np.abs(np.diff(traj.a, axis=0)) * c.rate
    lim = np.where(c.jmax > 0.0, c.jmax, np.inf)
    assert np.all(da[:from_tick] <= lim * (1 + 1e-6) + 1e-9), "jerk over jmax"
    if jerk is not None:
        assert np.all(da[from_tick:] <= jerk * (1 + 1e-6) + 1e-9), "quick stop: jerk over J"


def reach_ticks(c, traj):
    """The tick on which each waypoint is reached, in order; waypoint 0 at
    tick 0. R3: the setpoint of that tick is the waypoint itself, to the bit
    (the CSVs carry 17 digits), which the ticks just before it, within 1e-9
    deg of it on a slow approach, are not."""
    out = []
    for q in c.wp:
        hits = np.flatnonzero(np.all(traj.q[out[-1] if out else 0:] == q, axis=1))
        if not len(hits):
            break
        out.append(hits[0] + (out[-1] if out else 0))
    return out


def check_to_rest(c, traj, i0, i1, k):
    """The segment from P_{k-1} (tick i0) to P_k (tick i1, at rest): within
    [P_{k-1}, P_k], no shorter than each joint's time-optimal stop and no
    longer than R3/R4 allow. Returns (n, n as R3 gives it)."""
    n = i1 - i0
    s = c.wp[k] - c.wp[k - 1]
    sign = np.sign(s)
    u = traj.v[i0] * sign
    assert np.all(np.abs(traj.a[i0]) <= REST), "R6: a waypoint passed with a != 0"
    assert np.all(u >= -REST) and np.all(np.abs(traj.v[i0][s == 0.0]) <= REST), "moving against the segment"
    off = (traj.q[i0:i1 + 1] - c.wp[k - 1]) * sign
    assert np.all(off >= -EXACT_DEG) and np.all(off <= np.abs(s) + EXACT_DEG), "overshoot"
    u = np.maximum(u, 0.0)
    lower = max(stop_within(u[j], abs(s[j]), c.vmax[j], c.amax[j]) for j in range(len(s)))
    assert n / c.rate >= lower - 1e-9, f"segment to rest of {n} ticks, shorter than {lower:.9f} s"
    t_k = max(shortest_to_rest(u[j], abs(s[j]), c.vmax[j], c.amax[j], c.jmax[j], c.ratio, c.rate,
                               c.min_ramp) for j in range(len(s)))
    allowed = r3_r4_ticks(t_k, c.rate)
    assert n in allowed, f"segment to rest of {n} ticks; R3 gives {min(allowed)} (T_k {t_k:.12f} s)"
    return n, min(allowed)


def check_holds(traj, i, q):
    """From tick i to the end: exactly on q, at rest."""
    assert np.all(np.abs(traj.q[i:] - q) <= EXACT_DEG) and at_rest(traj, slice(i, None)), "does not hold"


# ---- the tests -------------------------------------------------------------------

def test_brute_force_stops_on_known_cases():
    """The oracle itself, on stops worked out by hand: from rest over 1 deg
    at amax 2 (no vmax reached): 2 sqrt(d / amax) = 1.414 s; at 10 deg/s with
    room to spare: 10 / 20 s plus a cruise; a quick stop from 10 deg/s and
    a = 0 with amax 20, J 100: ramp 0.2 s, hold 0.3 s, ramp 0.2 s."""
    assert stop_within(0.0, 1.0, 100.0, 2.0) == pytest.approx(np.sqrt(2.0), rel=1e-12)
    # 10 deg/s cruise: stop takes 0.5 s and 2.5 deg, the other 7.5 deg at 10 deg/s.
    assert stop_within(10.0, 10.0, 10.0, 20.0) == pytest.approx(0.5 + 0.75, rel=1e-12)
    assert quick_stop_time(10.0, 0.0, 20.0, 100.0) == pytest.approx(0.7, rel=1e-12)
    # Too little velocity to reach amax: 2 sqrt(v / J).
    assert quick_stop_time(-1.0, 0.0, 20.0, 100.0) == pytest.approx(0.2, rel=1e-12)
    # Decelerating at amax from 1 deg/s: ramping a to 0 alone sheds 2 deg/s,
    # so a rises past 0 to p and back: (2 p^2 - 400) / 200 = -1, p = 10:
    # 0.3 s up, 0.1 s down.
    assert quick_stop_time(1.0, -20.0, 20.0, 100.0) == pytest.approx(0.4, rel=1e-12)


def check_starved(c, tmp_path, ks):
    """Starved after each waypoint k of ks: rests exactly on P_k, the
    segment to rest as check_to_rest says. Returns how many of those
    segments R4 grew."""
    traj = c.run(tmp_path, "--starve-at", ",".join(map(str, ks)))
    check_limits(c, traj)
    reached = reach_ticks(c, traj)
    assert len(reached) == len(c.wp), "a waypoint is not reached on a tick"
    grown = 0
    for k in ks:
        assert at_rest(traj, reached[k]), f"starved at waypoint {k}: not at rest on it"
        n, n3 = check_to_rest(c, traj, reached[k - 1], reached[k], k)
        grown += n != n3
    assert at_rest(traj, -1) and at(traj, -1, c.wp[-1])
    return grown


def check_stop(c, tmp_path, n_stop, plain):
    """pb_stop after tick n_stop (planner.h): the segment running is finished
    as planned; if it ends at speed, the next one ends at rest; the motion
    rests there, on a waypoint, and holds. plain: the run without the stop."""
    traj = c.run(tmp_path, "--stop-at", n_stop, "--ticks-after-end", 5)
    check_limits(c, traj)
    reached = reach_ticks(c, plain)
    m = next(k for k, i in enumerate(reached) if i >= n_stop)
    end = m if at_rest(plain, reached[m]) else m + 1
    i_m = reached[m]
    for x, y in zip(traj[1:], plain[1:]):
        assert np.array_equal(x[:i_m + 1], y[:i_m + 1]), "the running segment changed"
    hits = np.flatnonzero(np.all(traj.q[i_m:] == c.wp[end], axis=1))
    assert len(hits), f"does not rest on waypoint {end}"
    i_end = i_m + int(hits[0])
    assert at_rest(traj, i_end) and len(traj.t) - 1 - i_end >= 5
    check_holds(traj, i_end, c.wp[end])
    if end != m:
        check_to_rest(c, traj, i_m, i_end, end)
    return end


def check_quick_stop(c, tmp_path, n0, plain):
    """pb_quick_stop after tick n0 (planner.h, brake.h): the ticks up to n0
    unchanged; then every joint at rest no later than its time-optimal
    jerk-limited stop (and no earlier), within the limits and J, holding
    from then on. plain: the run without the stop."""
    traj = c.run(tmp_path, "--quick-stop-at", n0, "--ticks-after-end", 5)
    for x, y in zip(traj[1:], plain[1:]):
        assert np.array_equal(x[:n0 + 1], y[:n0 + 1])
    jerk = c.quick_jerk()
    v0, a0 = traj.v[n0], traj.a[n0]
    # brake.h's one exception: a joint still accelerating so hard that
    # ramping a0 down at J would carry it past vmax ramps faster (phase 0).
    fast = (np.sign(a0) == np.sign(v0)) & (np.abs(v0) + a0 * a0 / (2 * jerk) > c.vmax)
    check_limits(c, traj, from_tick=n0, jerk=np.where(fast, np.inf, jerk))
    for j in range(len(jerk)):
        t_opt = quick_stop_time(v0[j], a0[j], c.amax[j], jerk[j])
        still = (np.abs(traj.v[n0:, j]) > REST) | (np.abs(traj.a[n0:, j]) > REST)
        rest = int(np.nonzero(still)[0].max()) + 1 if still.any() else 0  # ticks after n0
        assert rest <= np.ceil(t_opt * c.rate * (1 + 1e-9)), \
            f"joint {j + 1} at rest {rest} ticks after the quick stop, optimum {t_opt:.9f} s"
        if not fast[j]:
            assert rest >= np.floor(t_opt * c.rate * (1 - 1e-9)), "stops faster than its limits allow"
        q = traj.q[n0 + rest, j]
        assert np.all(np.abs(traj.q[n0 + rest:, j] - q) <= EXACT_DEG), f"joint {j + 1} does not hold"
    assert at_rest(traj, slice(len(traj.t) - 6, None))


@pytest.mark.parametrize("seed", [1, 2])
def test_starved_runs_rest_on_the_last_waypoint(tmp_path, seed):
    """R5: starved after waypoint k, the core rests exactly on P_k."""
    rng = np.random.default_rng(100 + seed)
    grown = sum(check_starved(c, tmp_path, sorted(set(int(x) for x in rng.integers(1, len(c.wp) - 1, 2))))
                for c in cases(seed))
    assert grown <= N_CASES // 4  # R4's growth is the exception, not the rule


def test_starving_changes_the_motion(tmp_path):
    """The oracle sees the starvation: on the seeded cases the starved run
    differs from the plain one (a waypoint passed at speed becomes a rest)."""
    changed = 0
    for c in cases(1)[:8]:
        plain, starved = c.run(tmp_path), c.run(tmp_path, "--starve-at", "1")
        i = reach_ticks(c, plain)[1]
        changed += not at_rest(plain, i) and len(starved.t) > len(plain.t)
    assert changed >= 4


@pytest.mark.parametrize("check, seed", [(check_stop, 3), (check_stop, 4),
                                         (check_quick_stop, 5), (check_quick_stop, 6)],
                         ids=["stop-3", "stop-4", "quick-stop-5", "quick-stop-6"])
def test_stops_at_random_ticks(tmp_path, check, seed):
    """pb_stop rests on a waypoint of the path; pb_quick_stop is time-optimal."""
    rng = np.random.default_rng(200 + seed)
    for c in cases(seed):
        plain = c.run(tmp_path)
        check(c, tmp_path, int(rng.integers(1, len(plain.t) - 1)), plain)


def test_paper_case_stops(tmp_path):
    """The paper's benchmark (docs/algorithm.md 5): starved after P_1, which
    joints 2-4 pass at 9.85 deg/s otherwise; stopped inside M_2, whose end
    P_2 joint 3 passes at speed, so the motion rests on P_3; quick-stopped
    at full speed inside M_2."""
    c = Case(read_waypoints(PAPER)[0], 10.0, 20.0, 0.0, 0.8, 1000, 4)
    assert check_starved(c, tmp_path, [1]) == 0
    plain = c.run(tmp_path)
    assert check_stop(c, tmp_path, 1000, plain) == 3
    check_quick_stop(c, tmp_path, 1300, plain)
