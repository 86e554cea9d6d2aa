"""The path-tolerance mode of the reference (parablend.reference.tolerance,
docs/algorithm.md sec. 7; issue 11).

Properties checked with the independent checkers (parablend.verify):
every tick within the tolerance of the polyline and every inner waypoint
passed within it, in order (path_tolerance.check_path); every limit, the
ends exact and at rest, q/v/a consistent (checks.check without the
exact-waypoint kinds); the pieces join in position, velocity and
acceleration (C2); every transition of every piece no shorter than each
joint's own law (limits, shape, ramp floor); starvation rests on the last received waypoint; what is
committed depends on no waypoint beyond the window. On the A* paths, time
within 1.15x the exact-waypoint lower bound. And the checks can fail: a
blend allowed too far from the corner is caught.
"""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host"))

from parablend.dev import astar, bench  # noqa: E402
from parablend.reference import tolerance  # noqa: E402
from parablend.reference.config import make_config  # noqa: E402
from parablend.reference.tolerance import dedupe, plan_pieces, plan_tolerance  # noqa: E402
from parablend.reference.transition import trans_time  # noqa: E402
from parablend.verify import checks, path_tolerance  # noqa: E402
from parablend.verify.bound import lower_bound  # noqa: E402

A_STAR = bench.ASTAR_LIMITS


def _cfg(n, vmax, amax, jmax=0.0, ratio=0.8, rate=1000, ramp=4):
    return make_config(n, vmax, amax, jmax, ratio, int(rate), ramp)


def _violations(traj, wp, cfg, tol_deg):
    """Every problem the independent checkers find (empty: none)."""
    v1, _ = checks.check(traj, wp, cfg.vmax, cfg.amax, cfg.rate_hz, cfg.jmax, inner_exact=False)
    v2, info = path_tolerance.check_path(traj.q, wp, tol_deg)
    return v1 + v2, info


def random_case(rng):
    """A small random problem: 2-12 waypoints of 1-4 joints, steps with
    holds and reversals, random limits (a jerk limit in one case of three),
    r, rate, ramp floor (>= 4, the floor under which checks.check's astep
    holds, docs/algorithm.md sec. 1) and tolerance."""
    n = int(rng.integers(1, 5))
    k = int(rng.integers(2, 13))
    steps = rng.uniform(-20.0, 20.0, (k - 1, n)) * rng.choice([0.05, 0.3, 1.0], size=(k - 1, 1))
    steps[rng.random(steps.shape) < 0.2] = 0.0
    wp = rng.uniform(-50.0, 50.0, n) + np.vstack([np.zeros(n), np.cumsum(steps, axis=0)])
    jmax = rng.uniform(200.0, 5000.0, n) if rng.random() < 1 / 3 else 0.0
    cfg = _cfg(n, rng.uniform(5.0, 90.0, n), rng.uniform(10.0, 400.0, n), jmax,
               float(rng.uniform(0.0, 0.9)), int(rng.integers(100, 2001)), int(rng.integers(4, 9)))
    return wp, cfg, float(rng.choice([0.01, 0.1, 0.5, 2.0, 5.0]))


@pytest.mark.parametrize("seed", range(6))
def test_random_small_cases(seed):
    """300 random cases (6 seeds x 50): no failure to plan, nothing flagged."""
    rng = np.random.default_rng(1000 + seed)
    for idx in range(50):
        wp, cfg, tol = random_case(rng)
        traj = plan_tolerance(wp, cfg, tol)
        bad, _ = _violations(traj, wp, cfg, tol)
        assert not bad, f"seed {seed} case {idx}: {checks.format_violation(bad[0])}"


@pytest.mark.parametrize("step_deg", (5.0, 2.5, 1.0, 0.5))
def test_astar_within_bound_and_tolerance(step_deg):
    """Issue 11's measure: tolerance = grid step, time <= 1.15x the
    exact-waypoint lower bound (asked at 1 and 0.5 deg; held at all four)."""
    wp = astar.scenario_path(step_deg)
    cfg = _cfg(4, A_STAR["vmax"], A_STAR["amax"], 0.0, A_STAR["ratio"], A_STAR["rate"])
    traj = plan_tolerance(wp, cfg, step_deg)
    bad, _ = _violations(traj, wp, cfg, step_deg)
    assert not bad, checks.format_violation(bad[0])
    bound, _ = lower_bound(wp, A_STAR["vmax"], A_STAR["amax"], A_STAR["ratio"])
    assert traj.t[-1] <= 1.15 * bound


def test_straight_line():
    """bench.LINE (1,000 steps of 0.25 deg) at tolerance = one step: every
    tick on the line (to rounding), no rest inside."""
    L = bench.LINE
    wp = bench.straight_line()
    cfg = _cfg(4, L["vmax"], L["amax"], 0.0, L["ratio"], L["rate"])
    traj = plan_tolerance(wp, cfg, L["step_deg"])
    bad, info = _violations(traj, wp, cfg, L["step_deg"])
    assert not bad
    assert info["worst_deg"] < 1e-9
    assert np.all(traj.waypoint_ticks[1:-1] == -1)


@pytest.mark.parametrize("n", [100, 400])   # 2,000: make bench
def test_noisy_dense_lines(n):
    """A line of n grid points with grid noise (what a planner on a 0.5 deg
    grid gives for a straight move), tolerance = the grid step."""
    rng = np.random.default_rng(n)
    step = 0.5
    d = rng.normal(size=4)
    d /= np.linalg.norm(d)
    base = np.arange(n)[:, None] * d * step
    wp = np.round((base + rng.normal(scale=0.3, size=base.shape)) / step) * step
    wp[0] = 0.0
    cfg = _cfg(4, 30.0, 120.0)
    traj = plan_tolerance(wp, cfg, step)
    bad, _ = _violations(traj, wp, cfg, step)
    assert not bad, checks.format_violation(bad[0])


def _state(p, ratio, local):
    q, v, a = tolerance._eval_piece(p, ratio, np.array([local]))
    return np.concatenate([q[0], v[0], a[0]])


def _random_pieces(seed, count):
    """(q, cfg, pieces) of plan_pieces on count random cases that move."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        wp, cfg, tol = random_case(rng)
        q, _, _ = dedupe(wp)
        if len(q) >= 2:
            yield q, cfg, plan_pieces(q, cfg, tol)[0]


@pytest.mark.parametrize("seed", range(3))
def test_pieces_join_c2(seed):
    """Each piece starts where the one before ends, with its velocity and
    acceleration (C2, sec. 7), to 1e-9."""
    for q, cfg, pieces in _random_pieces(50 + seed, 30):
        assert np.allclose(_state(pieces[0], cfg.ratio, 0.0)[:q.shape[1]], q[0], atol=1e-9)
        for p, nxt in zip(pieces, pieces[1:]):
            end = _state(p, cfg.ratio, p.dur_s)
            assert np.allclose(end, _state(nxt, cfg.ratio, 0.0), atol=1e-9, rtol=1e-12)
            assert abs(p.t0_s + p.dur_s - nxt.t0_s) < 1e-9 or p.rest_tick >= 0


def test_starving_rests_on_the_last_received_waypoint():
    """The stream starves after waypoint k (ended=False): the trajectory ends
    at rest exactly on it, within the tolerance, every limit held; before
    it, the planner stopped at the last corner it knew as final."""
    wp = astar.scenario_path(0.5)
    cfg = _cfg(4, A_STAR["vmax"], A_STAR["amax"])
    for k in (10, 37, 60):
        part = wp[:k + 1]
        traj = plan_tolerance(part, cfg, 0.5, ended=False)
        bad, _ = _violations(traj, part, cfg, 0.5)
        assert not bad
        assert np.array_equal(traj.q[-1], part[-1]) and not traj.v[-1].any()
        assert (traj.waypoint_ticks[1:-1] >= 0).any()     # the stop before it
        full = plan_tolerance(part, cfg, 0.5)
        assert full.t[-1] <= traj.t[-1]


def test_commits_see_at_most_the_ring():
    """What is committed before the window reaches waypoint n is the same
    whatever follows n (bounded lookahead, RING_CAP)."""
    wp = astar.scenario_path(0.5)
    cfg = _cfg(4, A_STAR["vmax"], A_STAR["amax"])
    n = 60
    other = wp.copy()
    other[n:] = wp[n - 1] + (wp[n:] - wp[n - 1]) * np.array([1.0, -0.5, 0.3, 2.0])
    a, _ = plan_pieces(wp, cfg, 0.5)
    b, _ = plan_pieces(other, cfg, 0.5)
    path = tolerance._Path(wp, None, cfg, 0.5)
    steps = [i for i, ch in enumerate(path.chords) if ch.i0 + tolerance.RING_CAP < n]
    blind = [p for p in a if p.step in steps]
    assert len(blind) >= 4
    for p, r in zip(blind, b):
        assert p.t0_s == r.t0_s and p.dur_s == r.dur_s and np.array_equal(p.start, r.start)
    changed = [p for p, r in zip(a, b) if p.dur_s != r.dur_s or not np.array_equal(p.start, r.start)]
    assert changed    # the tail does change what comes later


def test_too_large_blend_is_caught(monkeypatch):
    """A sharp corner between long chords, so the blend is limited by the
    tolerance itself: the planner stays inside; with the blend budget raised
    fourfold (a planner bug) the path check flags it."""
    wp = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0]])
    cfg = _cfg(2, 40.0, 100.0)
    tol = 0.2
    traj = plan_tolerance(wp, cfg, tol)
    bad, info = _violations(traj, wp, cfg, tol)
    # The budget is used: the blend's bound is its distance from the corner,
    # |dv| T Phi(1/2) along u_out - u_in; from the polyline that is 1/sqrt(2)
    # of it at this right angle.
    assert not bad and info["worst_deg"] > 0.95 * tol / np.sqrt(2.0)   # (ticks miss T/2)
    monkeypatch.setattr(tolerance, "TOL_MARGIN", -3.0)    # budget x 4
    traj = plan_tolerance(wp, cfg, tol)
    bad, _ = _violations(traj, wp, cfg, tol)
    assert any(x.kind == "path" for x in bad)


def test_speed_targets_bind():
    """A target speed on a waypoint caps every joint on the chords covering
    that segment (sec. 7, T2)."""
    wp = np.array([[0.0, 0.0], [10.0, 5.0], [20.0, 10.0], [30.0, 0.0]])
    cfg = _cfg(2, 40.0, 200.0)
    fast = plan_tolerance(wp, cfg, 0.5)
    slow = plan_tolerance(wp, cfg, 0.5, speeds=[0.0, 0.0, 0.0, 4.0])
    assert slow.t[-1] > fast.t[-1]
    assert np.max(np.abs(slow.v[-len(slow.v) // 4:])) <= 4.0 + 1e-9


def test_bad_tolerance():
    with pytest.raises(ValueError):
        plan_tolerance([[0.0], [1.0]], _cfg(1, 10.0, 20.0), 0.0)


def test_cli_tolerance(tmp_path):
    """``parablend plan --tolerance DEG`` writes the ticks of plan_tolerance;
    0 is today's planner, unchanged; a negative value is a usage error."""
    wp = astar.scenario_path(1.0)
    src = tmp_path / "wp.csv"
    bench.write_waypoints(str(src), wp)
    env = {**os.environ, "PYTHONPATH": str(ROOT / "host")}
    run = lambda *a: subprocess.run([sys.executable, "-m", "parablend", "plan", "--vmax", "30",  # noqa: E731
                                     "--amax", "120", *a, str(src)], capture_output=True, env=env)
    res = run("--tolerance", "1")
    assert res.returncode == 0, res.stderr
    rows = np.loadtxt(res.stdout.decode().splitlines()[1:], delimiter=",")
    traj = plan_tolerance(wp, _cfg(4, 30.0, 120.0), 1.0)
    assert len(rows) == len(traj.t)
    assert np.array_equal(rows[:, 1:5], traj.q)
    assert run("--tolerance", "0").stdout == run().stdout
    assert run("--tolerance", "-1").returncode == 2


def _shortest(laws, dv, dur, what):
    """Each joint's transition by dv_j in dur meets its own law (sec. 1):
    dur >= Tt_j(|dv_j|), so |a| <= amax, |jerk| <= jmax and each ramp >= F."""
    for j, law in enumerate(laws):
        assert dur >= trans_time(law, float(dv[j])) * (1 - 1e-12), f"{what}: joint {j + 1}"


@pytest.mark.parametrize("seed", range(2))
def test_every_transition_meets_each_joints_law(seed):
    """The pieces themselves (not their ticks): a leg's transitions of the
    virtual joint, read per joint (T2), and a blend's (T3), each no shorter
    than the joint's own Tt; and no speed above vmax."""
    for _, cfg, pieces in _random_pieces(70 + seed, 40):
        laws = cfg.laws()
        for p in pieces:
            if p.prof is not None:
                pr = p.prof
                assert max(pr.us, pr.c, pr.ue) * np.max(np.abs(p.u) / cfg.vmax) <= 1 + 1e-12
                for dv, dur in ((pr.c - pr.us, pr.t1), (pr.ue - pr.c, pr.t2)):
                    if dv != 0.0:
                        _shortest(laws, dv * p.u, dur, "leg")
            else:
                assert np.all(np.maximum(np.abs(p.v0), np.abs(p.v1)) <= cfg.vmax * (1 + 1e-12))
                if np.any(p.v1 != p.v0):
                    _shortest(laws, p.v1 - p.v0, p.dur_s, "blend")
