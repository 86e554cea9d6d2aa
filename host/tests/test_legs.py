"""Legs: exactly collinear runs passed at speed with tolerance 0 (issue 11;
docs/algorithm.md sec. 6, L1-L6), tested on the C CLI and the reference.

Random paths mix ordinary waypoints with collinear runs of random length
(2 .. LEG_WP_MAX steps, two joints or more moving, or one alone while the
others hold, each step shorter than the leg's cap_s F, so that L1 makes each
run one leg), and the A* staircases of ``make bench`` (grid steps of 1 and
0.5 deg: runs along one axis and along diagonals). On each:

- C and the reference agree on every tick within 1e-9 deg;
- inside a run every tick lies within 1e-9 deg of the run's line, and no
  joint that moves on it is at rest where an inner waypoint is passed (in
  space: the first tick at or past it along the line);
- every limit, C2 (parablend.verify.checks on the waypoints outside the
  runs: those are reached exactly, on a common tick);

and the issue's measure: the 1,000-waypoint straight line of ``make bench``
(0.25 deg steps, vmax 45, amax 200, r 0.85, 1 kHz) takes at most 1.10x the
exact-waypoint lower bound (parablend.verify.bound), on its line, never at
rest at an inner waypoint. (Before legs: 9.4x, at rest on 499 of 999.)
"""
import numpy as np
import pytest

from parablend import reference
from parablend.dev import astar, bench
from parablend.reference.leg import LEG_WP_MAX
from parablend.verify import checks
from parablend.verify.bound import lower_bound

LINE_TOL = 1e-9     # deg: ticks inside a run from its line (double)
AGREE = 1e-9        # deg: C and reference on every tick
MOVING = 1e-6       # deg/s: a joint slower than this at an inner waypoint is at rest


def _random_case(seed, joined=False, axis=False):
    """joined: runs may follow each other with no ordinary step between (a
    leg into a leg off its line, L5), be longer than a leg (legs on one
    line, joined at speed, L2), and end the path. axis: every run moves one
    joint alone, the others holding (joined, a staircase)."""
    rng = np.random.default_rng(seed)
    N = 4
    vmax = rng.uniform(10.0, 60.0, N)
    amax = rng.uniform(50.0, 400.0, N)
    ratio = float(rng.uniform(0.5, 0.9))
    rate = int(rng.choice([500, 1000, 2000]))
    F = 2 * 4 / (rate * (1 - ratio))
    pts, runs, axis_prev = [np.zeros(N)], [], 0
    n_parts = int(rng.integers(2, 7))
    for part in range(n_parts):
        # An ordinary step (holds included) first: a run never starts at P_0,
        # and two runs are never on one line.
        if part == 0 or not joined or rng.random() < 0.5:
            step = rng.uniform(-15.0, 15.0, N) * (rng.random(N) < 0.8)
            step[0] = step[0] or 3.0
            if axis:              # not along one axis: off every run's line
                step[1] = step[1] or -2.0
            pts.append(pts[-1] + step)
        if axis:                  # an axis other than the last run's
            j = int(rng.integers(N - 1)) if part else int(rng.integers(N))
            j += int(part > 0 and j >= axis_prev)
            axis_prev = j
            u = np.zeros(N)
            u[j] = rng.choice([-1.0, 1.0])
        else:
            u = rng.normal(size=N) * (rng.random(N) < 0.8)
            u[rng.permutation(N)[:2]] += 0.5   # two joints at least move
            u /= np.linalg.norm(u)
        w = np.abs(u)
        cap_s = min(vmax[j] / w[j] for j in range(N) if w[j] > 0)
        h = float(rng.uniform(0.1, 0.9)) * cap_s * F
        m = int(rng.integers(2, (3 if joined else 1) * LEG_WP_MAX + 1))
        a = len(pts) - 1
        for i in range(1, m + 1):
            pts.append(pts[a] + (i * h) * u)
        runs.append((a, a + m))
    if not joined or rng.random() < 0.5:
        pts.append(pts[-1] + rng.uniform(-10.0, 10.0, N))
    return dict(wp=np.array(pts), runs=runs, vmax=vmax, amax=amax, ratio=ratio, rate=rate)


CASES = ([_random_case(seed) for seed in range(40)]
         + [_random_case(seed, True) for seed in range(100, 130)]
         + [_random_case(seed, seed % 2 == 1, axis=True) for seed in range(200, 240)])


def _plan_both(plan_c, case, tmp_path):
    path = tmp_path / "wp.csv"
    bench.write_waypoints(str(path), case["wp"])
    c = plan_c(path, case["vmax"], case["amax"], case["ratio"], case["rate"])
    r = reference.plan(case["wp"], vmax=case["vmax"], amax=case["amax"], ratio=case["ratio"],
                       rate_hz=case["rate"])
    return c, r


def _agree(c, r):
    """C and the reference on every tick: q, v, a within AGREE."""
    assert c.q.shape == r.q.shape, (c.q.shape, r.q.shape)
    for name in ("q", "v", "a"):
        d = float(np.abs(getattr(c, name) - getattr(r, name)).max())
        assert d <= AGREE, f"|d{name}| = {d:.3g}"


def _tick_at(q, p, t0):
    """The first tick at or after t0 on waypoint p (all joints, 1e-9 deg)."""
    hit = np.flatnonzero(np.max(np.abs(q[t0:] - p), axis=1) <= AGREE)
    assert len(hit), f"waypoint {p.tolist()} never reached after tick {t0}"
    return int(hit[0]) + t0


def _run_ticks(q, wp, a, b, t0):
    """Ticks from P_a (exact, on a tick at or after t0) to P_b."""
    ta = _tick_at(q, wp[a], t0)
    return ta, _tick_at(q, wp[b], ta + 1)


def _line_report(q, v, wp, a, b, ta, tb):
    """(max distance of ticks ta..tb from the line P_a P_b, inner waypoints
    where a joint moving on the line is at rest, slowest such speed)."""
    u = wp[b] - wp[a]
    u = u / np.linalg.norm(u)
    d = q[ta:tb + 1] - wp[a]
    along = d @ u
    dist = float(np.abs(d - np.outer(along, u)).max())
    at = np.searchsorted(along, (wp[a + 1:b] - wp[a]) @ u)
    moving = np.abs(u) > 0
    speeds = np.abs(v[ta + at][:, moving])
    return dist, int(np.sum(np.any(speeds <= MOVING, axis=1))), float(speeds.min())


@pytest.mark.parametrize("k", range(len(CASES)))
def test_collinear_runs(plan_c, k, tmp_path):
    case = CASES[k]
    c, r = _plan_both(plan_c, case, tmp_path)
    wp = case["wp"]
    _agree(c, r)
    t0 = 0
    inner = np.zeros(len(wp), dtype=bool)
    for a, b in case["runs"]:
        ta, tb = _run_ticks(c.q, wp, a, b, t0)
        dist, rests, slowest = _line_report(c.q, c.v, wp, a, b, ta, tb)
        assert dist <= LINE_TOL, f"run {a}..{b}: a tick {dist:.3g} deg off its line"
        assert rests == 0, f"run {a}..{b}: at rest at {rests} inner waypoints"
        inner[a + 1:b] = True
        t0 = tb
    out, summary = checks.check(c, wp[~inner], case["vmax"], case["amax"], case["rate"])
    assert not out, [checks.format_violation(x) for x in out[:5]]


@pytest.fixture(scope="module", params=[1.0, 0.5], ids=["astar-1deg", "astar-0.5deg"])
def astar_path(request):
    return astar.scenario_path(request.param)


def test_astar_staircase(plan_c, astar_path, tmp_path):
    """The A* scenario's grid path: its single-axis and diagonal runs are
    legs. C and the reference agree on every tick, verify's checks pass
    with every inner waypoint of a run passed on its line (checks.leg_inner),
    and some are passed between ticks (legs were formed)."""
    wp, lim = astar_path, bench.ASTAR_LIMITS
    path = tmp_path / "astar.csv"
    bench.write_waypoints(str(path), wp)
    c = plan_c(path, lim["vmax"], lim["amax"], lim["ratio"], lim["rate"])
    r = reference.plan(wp, vmax=lim["vmax"], amax=lim["amax"], ratio=lim["ratio"],
                       rate_hz=int(lim["rate"]))
    _agree(c, r)
    out, summary = checks.check(c, wp, lim["vmax"], lim["amax"], lim["rate"])
    assert not out, [checks.format_violation(x) for x in out[:5]]
    between = np.asarray(summary["waypoint_ticks"]) < 0
    assert np.all(checks.leg_inner(wp)[between])
    assert np.count_nonzero(between) > 0


def test_straight_line_measure(plan_c, tmp_path):
    L = bench.LINE
    wp = bench.straight_line()
    path = tmp_path / "line.csv"
    bench.write_waypoints(str(path), wp)
    traj = plan_c(path, L["vmax"], L["amax"], L["ratio"], L["rate"])
    bound, _ = lower_bound(wp, L["vmax"], L["amax"], L["ratio"])
    dist, rests, _ = _line_report(traj.q, traj.v, wp, 0, len(wp) - 1, 0, len(traj.q) - 1)
    _agree(traj, reference.plan(wp, vmax=L["vmax"], amax=L["amax"], ratio=L["ratio"],
                                rate_hz=int(L["rate"])))
    assert traj.t[-1] / bound <= 1.10, traj.t[-1] / bound
    assert dist <= LINE_TOL
    assert rests == 0
    out, _ = checks.check(traj, wp[[0, -1]], L["vmax"], L["amax"], L["rate"])
    assert not out, [checks.format_violation(x) for x in out[:5]]


def test_verify_passes_legs_and_flags_a_tick_off_the_line(plan_c, tmp_path):
    """parablend.verify.checks at tolerance 0: a leg's inner waypoints may
    be passed between ticks, but every tick between its ends must lie on
    its line (checks.leg_inner, "waypoint" otherwise)."""
    case = CASES[0]
    c, _ = _plan_both(plan_c, case, tmp_path)
    out, _ = checks.check(c, case["wp"], case["vmax"], case["amax"], case["rate"])
    assert not out, [checks.format_violation(x) for x in out[:5]]
    a, b = case["runs"][0]
    ta, tb = _run_ticks(c.q, case["wp"], a, b, 0)
    u = case["wp"][b] - case["wp"][a]
    perp = np.zeros_like(u)
    perp[int(np.argmin(np.abs(u)))] = 1.0
    perp -= (perp @ u) / (u @ u) * u
    c.q[(ta + tb) // 2] += 1e-5 * perp / np.linalg.norm(perp)
    out, _ = checks.check(c, case["wp"], case["vmax"], case["amax"], case["rate"])
    assert any(x.kind == "waypoint" for x in out)
