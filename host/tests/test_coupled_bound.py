"""parablend.verify.coupled: never above a real trajectory that meets its
contract, exact where the optimum is known by hand, never below
parablend.verify.bound, and strictly above it where a joint is forced to
nearly stop.

Hand case (acc 20 deg/s^2, vmax 10 deg/s): joint 1 goes 0 -> 20 -> 20.5 -> 40,
joint 2 holds, moves 10 deg rest to rest (10/10 + 10/20 = 1.5 s), holds.
Segment 2 lasts >= 1.5 s, in which joint 1 covers only 0.5 deg without backing
up, so it passes P1 and P2 at most at sqrt(2 * 20 * 0.5) = sqrt(20) deg/s (it
must fit its braking distance). Joint 1's first segment is then the first
20 deg of a rest-to-rest run of 20.5 deg: 0.5 s up to 10 deg/s over 2.5 deg,
15.5 deg cruising (1.55 s), braking from 10 to sqrt(20) deg/s in
0.5 - sqrt(0.05) s; the third, mirrored, 0.5 - sqrt(0.05) + 1.5 + 0.5 s.
Bound 1.5 + 5.05 - 2 sqrt(0.05) = 6.10279 s; parablend.verify.bound lets
joint 1 run 40 deg as one trapezoid: 2.25 + 1.5 + 2.2 = 5.95 s. The optimum:
passing P1 at v1 costs 2.5 + v1^2/400 - v1/20 s for the first segment (20 deg
from rest), P2 at v2 0.05 s less for the third (19.5 deg to rest), and the
middle one needs (v1^2 + v2^2)/40 <= 0.5 deg (brake to rest and back), so
v1 = v2 = sqrt(10): 1.5 + 4.95 + 2 (10/400 - sqrt(10)/20) = 6.18377 s, a
trajectory built below and checked against the contract. The per-segment
bound (coupled's step 6) is the 6.10279 s above; with the pair step (7-8),
which sees both brakings at once, the total reaches the optimum up to its
speed grid (within 5 ms, never above).
"""
import math
import os
import sys
import tempfile

import numpy as np
import pytest

HOST = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPO = os.path.dirname(HOST)
sys.path.insert(0, HOST)

from parablend import reference  # noqa: E402
from parablend.baselines.justblend_blend import justblend_motion  # noqa: E402
from parablend.baselines.ruckig_otg import ruckig_segments  # noqa: E402
from parablend.dev import bench  # noqa: E402
from parablend.io.trajectory_csv import read_trajectory  # noqa: E402
from parablend.io.waypoint_csv import read_waypoints  # noqa: E402
from parablend.verify import bound, checks, coupled  # noqa: E402

PLAN = os.path.join(REPO, "build", "host", "parablend-plan")
HAND_WP = np.array([[0.0, 0.0], [20.0, 0.0], [20.5, 10.0], [40.0, 10.0]])
HAND_BOUND_S = 1.5 + 5.05 - 2 * math.sqrt(0.05)
HAND_SEG_S = [2.55 - math.sqrt(0.05), 1.5, 2.5 - math.sqrt(0.05)]
HAND_BOUND_PY_S = 5.95
HAND_OPTIMUM_S = 6.5 - math.sqrt(10) / 10
DENSE_HZ = 20000.0


def plan_binary():
    if not os.access(PLAN, os.X_OK):
        pytest.fail(f"{PLAN} is missing: build it first (make host)")
    return PLAN


def bench_cases(seed, indices):
    """The bench's random cases `indices` of `seed` (the same generator)."""
    rng = np.random.default_rng(seed)
    out, wanted = {}, set(indices)
    for idx in range(max(wanted) + 1):
        case = bench.random_case(rng)
        if idx in wanted:
            out[idx] = case
    return [out[i] for i in indices]


def meets_contract(times_s, evaluate, wp, vmax, acc):
    """Dense samples of a motion against coupled's contract: waypoints at
    `times_s`, |v| <= vmax, |a| <= acc, rest at both ends, each joint monotone
    in each segment. Returns the first failure or None."""
    for k, tk in enumerate(times_s):
        q, v, _ = evaluate(np.array([tk]))
        if not np.allclose(q[0], wp[k], atol=1e-6):
            return f"P{k} missed"
        if k in (0, len(wp) - 1) and not np.allclose(v[0], 0.0, atol=1e-6):
            return f"not at rest at P{k}"
    for k in range(len(wp) - 1):
        t = np.linspace(times_s[k], times_s[k + 1], max(3, int((times_s[k + 1] - times_s[k]) * DENSE_HZ)))
        _, v, a = evaluate(t)
        if np.any(np.abs(v) > vmax * (1 + 1e-6)) or np.any(np.abs(a) > acc * (1 + 1e-6)):
            return f"limit broken in segment {k}"
        if np.any(np.sign(wp[k + 1] - wp[k]) * v < -1e-6 * vmax):
            return f"backs up in segment {k}"
    return None


def hand_optimum_motion():
    """The hand case's optimum (module doc), piecewise constant acceleration."""
    v = math.sqrt(10.0)
    # joint 1: (duration, acceleration) pieces from rest at 0
    cruise1 = (20.0 - 2.5 - (100.0 - v * v) / 40.0) / 10.0
    cruise3 = cruise1 - 0.05  # 19.5 deg instead of 20
    j1 = [(0.5, 20.0), (cruise1, 0.0), ((10.0 - v) / 20.0, -20.0),
          (v / 20.0, -20.0), (1.5 - 2 * v / 20.0, 0.0), (v / 20.0, 20.0),
          ((10.0 - v) / 20.0, 20.0), (cruise3, 0.0), (0.5, -20.0)]
    d0 = 0.5 + cruise1 + (10.0 - v) / 20.0
    d2 = d0 - 0.05
    j2 = [(d0, 0.0), (0.5, 20.0), (0.5, 0.0), (0.5, -20.0), (d2, 0.0)]
    times = np.array([0.0, d0, d0 + 1.5, d0 + 1.5 + d2])

    def integrate(pieces, t):
        q = np.zeros_like(t)
        v_out = np.zeros_like(t)
        a_out = np.zeros_like(t)
        start, q0, v0 = 0.0, 0.0, 0.0
        for i, (dur, acc) in enumerate(pieces):
            last = i == len(pieces) - 1  # holds its end state past the end (rounding)
            sel = (t >= start - 1e-12) & ((t <= start + dur + 1e-12) | last)
            u = np.clip(t[sel] - start, 0.0, dur)
            q[sel], v_out[sel], a_out[sel] = q0 + v0 * u + acc * u * u / 2, v0 + acc * u, acc
            q0, v0, start = q0 + v0 * dur + acc * dur * dur / 2, v0 + acc * dur, start + dur
        return q, v_out, a_out

    def evaluate(t):
        parts = [integrate(j1, t), integrate(j2, t)]
        return tuple(np.stack([p[i] for p in parts], axis=1) for i in range(3))

    return times, evaluate


# --- hand cases with a known optimum ----------------------------------------

@pytest.mark.parametrize("dist, vmax, acc, expect", [
    (5.0, 10.0, 20.0, 2 * math.sqrt(5 / 20)),      # triangle, 1 s
    (-5.0, 10.0, 20.0, 1.0),                        # direction does not matter
    (10.0, 10.0, 20.0, 10 / 10 + 10 / 20),          # trapezoid, 1.5 s
    (100.0, 10.0, 18.0, 100 / 10 + 10 / 18),        # long cruise
])
def test_one_joint_rest_to_rest_is_the_bang_bang_time(dist, vmax, acc, expect):
    total, seg = coupled.coupled_bound([[0.0], [dist]], vmax, acc)
    assert total == pytest.approx(expect, abs=1e-9)
    assert total <= expect  # rounding errs low


@pytest.mark.parametrize("inner", [[1.0], [5.0, 9.0], [0.1, 0.2, 9.9], [3.0, 3.1, 3.2, 3.3, 7.0]])
def test_one_joint_through_inner_waypoints_is_still_the_bang_bang_time(inner):
    # One joint: the bang-bang run meets the contract, so the bound cannot
    # exceed it; and cannot be below bound.py's, which equals it.
    wp = np.array([[0.0]] + [[x] for x in inner] + [[10.0]])
    total, seg = coupled.coupled_bound(wp, 10.0, 20.0)
    assert total == pytest.approx(1.5, abs=1e-9)
    assert total <= 1.5


def test_joint_forced_to_nearly_stop_hand_value():
    total, seg = coupled.coupled_bound(HAND_WP, 10.0, 20.0)
    # Step 6 (each speed cap alone): the hand value, segment by segment.
    assert seg == pytest.approx(HAND_SEG_S, abs=1e-9)
    assert sum(seg) == pytest.approx(HAND_BOUND_S, abs=1e-9)
    # Step 8 (both brakings in the middle segment): up to the speed grid,
    # the optimum itself, and never above it.
    assert HAND_OPTIMUM_S - 5e-3 <= total <= HAND_OPTIMUM_S
    # bound.py at the same acceleration (ratio r gives abar = (1+r)/2 amax)
    base, _ = bound.lower_bound(HAND_WP, 10.0, 20.0 / 0.9, 0.8)
    assert base == pytest.approx(HAND_BOUND_PY_S, abs=1e-12)
    assert total > base + 0.15


def test_hand_optimum_meets_the_contract_and_is_above_the_bound():
    times, evaluate = hand_optimum_motion()
    assert times[-1] == pytest.approx(HAND_OPTIMUM_S, abs=1e-12)
    assert meets_contract(times, evaluate, HAND_WP, 10.0, 20.0) is None
    _, seg = coupled.coupled_bound(HAND_WP, 10.0, 20.0)
    assert np.all(np.diff(times) >= seg - 1e-12)


def test_contract_check_sees_a_motion_that_backs_up():
    # The same motion with joint 1's stop in segment 2 overshooting: the
    # check that the baselines go through must reject it.
    times, evaluate = hand_optimum_motion()

    def overshoot(t):
        q, v, a = evaluate(t)
        bump = np.sin(np.pi * np.clip((t - times[1]) / (times[2] - times[1]), 0, 1)) ** 2
        q[:, 0] += 0.3 * bump
        v[:, 0] += 0.3 * np.pi / (times[2] - times[1]) * np.sin(
            2 * np.pi * np.clip((t - times[1]) / (times[2] - times[1]), 0, 1))
        return q, v, a

    assert meets_contract(times, overshoot, HAND_WP, 10.0, 20.0) is not None


@pytest.mark.parametrize("u_a, u_b, dur_s, acc", [
    (5.0, 5.0, 1.0, 20.0),    # two whole triangles (5/20 + 5/20 <= 1 s)
    (8.0, 6.0, 0.5, 20.0),    # the ramps cross above 0
    (15.0, 2.0, 0.5, 20.0),   # the braking ramp stays above the other
    (0.0, 0.0, 2.0, 20.0),    # at rest: no distance needed
])
def test_window_min_dist_is_the_integral_of_the_lower_envelope(u_a, u_b, dur_s, acc):
    t = np.linspace(0.0, dur_s, 400001)
    floor = np.maximum(0.0, np.maximum(u_a - acc * t, u_b - acc * (dur_s - t)))
    area = np.sum((floor[1:] + floor[:-1]) / 2 * np.diff(t))
    assert float(coupled.window_min_dist(u_a, u_b, dur_s, acc)) == pytest.approx(area, rel=1e-8, abs=1e-12)


def test_max_exit_speed_is_where_the_distance_is_used_up():
    # Hand case middle segment: 0.5 deg in >= 1.5 s at 20 deg/s^2 fits
    # (u_a^2 + u_b^2) / 40 <= 0.5 while both triangles fit.
    u = coupled.max_exit_speed(np.array([0.0, 2.5, 3.0, 4.5]), 0.5, 1.5, 20.0, 10.0)
    assert u[:3] == pytest.approx([math.sqrt(20), math.sqrt(13.75), math.sqrt(11)], rel=1e-8)
    assert np.all(u[:3] >= [math.sqrt(20), math.sqrt(13.75), math.sqrt(11)])  # rounded up
    assert math.isnan(u[3])  # braking from 4.5 deg/s alone takes 0.506 deg


def test_duplicate_waypoints_take_no_time_and_are_not_stops():
    # Every joint holds between P1 and P2: that segment may take no time, and
    # a trajectory may pass it moving, so it must not count as a stop.
    wp = np.array([[0.0], [5.0], [5.0], [10.0]])
    total, seg = coupled.coupled_bound(wp, 10.0, 20.0)
    assert seg[1] == 0.0
    assert total == pytest.approx(1.5, abs=1e-9)
    assert coupled.coupled_bound(np.zeros((3, 4)), 10.0, 20.0)[0] == 0.0


def test_refuses_bad_limits():
    with pytest.raises(ValueError):
        coupled.coupled_bound(HAND_WP, 10.0, 0.0)
    with pytest.raises(ValueError):
        coupled.coupled_bound(HAND_WP, -1.0, 20.0)
    with pytest.raises(ValueError):
        coupled.coupled_bound([[0.0, math.nan], [1.0, 1.0]], 10.0, 20.0)


# --- never below bound.py ---------------------------------------------------

@pytest.mark.parametrize("seed", [1, 2, 3])
def test_never_below_bound_py_and_sometimes_above(seed):
    rng = np.random.default_rng(seed)
    above = 0
    for _ in range(300):
        case = bench.random_case(rng)
        base, per_wp = bound.lower_bound(case["wp"], case["vmax"], case["amax"], case["ratio"])
        total, seg = coupled.lower_bound(case["wp"], case["vmax"], case["amax"], case["ratio"])
        assert total >= base
        assert np.all(seg >= np.diff(per_wp) - 1e-9)
        above += total > base * 1.01
    assert above >= 5  # the coupling matters on some of each set


def test_seed2_case154_is_coupling_limited():
    # Joints 1-2 make the second segment last >= 0.855 s, in which joint 3
    # covers little, so it cannot pass P1 and P2 fast (issue 10's study):
    # well above bound.py's 4.713 s.
    (case,) = bench_cases(2, [154])
    base, _ = bound.lower_bound(case["wp"], case["vmax"], case["amax"], case["ratio"])
    total, seg = coupled.lower_bound(case["wp"], case["vmax"], case["amax"], case["ratio"])
    assert base == pytest.approx(4.713, abs=1e-3)
    assert sum(seg) > 5.79  # the caps alone (steps 1-6)
    assert total > 5.9      # with the pairs (steps 7-8)


# --- never above real trajectories -----------------------------------------

# The first 40 of each bench seed, and the bench's worst / tightest ones.
PLANNER_CASES = [(s, list(range(40))) for s in (1, 2, 3)] + [(1, [28, 273]), (2, [154])]


@pytest.mark.parametrize("seed, indices", PLANNER_CASES)
def test_never_above_the_c_planner(seed, indices):
    """Every segment of the C planner lasts at least its coupled bound (the
    planner meets the contract with A = (1+r)/2 amax: module doc)."""
    plan = plan_binary()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "wp.csv")
        for case in bench_cases(seed, indices):
            bench.write_waypoints(path, case["wp"])
            traj = read_trajectory(bench.run_plan(plan, path, case["vmax"], case["amax"],
                                                  case["ratio"], case["rate"]))
            ticks = checks.waypoint_ticks(traj.q, case["wp"], 1e-6)
            assert min(ticks) >= 0
            total, seg = coupled.lower_bound(case["wp"], case["vmax"], case["amax"], case["ratio"])
            assert traj.t[-1] >= total - 1e-9
            assert np.all(np.diff(traj.t[ticks]) >= seg - 1e-9)


def test_never_above_the_c_planner_on_the_paper_case():
    plan = plan_binary()
    wp, _ = read_waypoints(bench.PAPER_CSV)
    traj = read_trajectory(bench.run_plan(plan, bench.PAPER_CSV, 10.0, 20.0, 0.8, 1000.0))
    ticks = checks.waypoint_ticks(traj.q, wp, 1e-6)
    total, seg = coupled.lower_bound(wp, 10.0, 20.0, 0.8)
    assert total == pytest.approx(7.6037, abs=1e-4)  # no coupling gain there: bound.py's
    assert np.all(np.diff(traj.t[ticks]) >= seg - 1e-9)


def baseline_cases():
    out = [(read_waypoints(bench.PAPER_CSV)[0], np.full(4, 10.0), np.full(4, 20.0))]
    out.append((HAND_WP, np.full(2, 10.0), np.full(2, 20.0)))
    for case in bench_cases(2, [154]) + bench_cases(1, [273, 0, 1, 2, 3, 4, 5]):
        out.append((case["wp"], case["vmax"], case["amax"]))
    return out


BASELINE_CASES = baseline_cases()


def check_baseline(motions, wp, vmax, amax):
    """Bound (at acc = amax: any trajectory) <= each motion that meets the
    contract; returns how many did."""
    total, seg = coupled.coupled_bound(wp, vmax, amax)
    met = 0
    for m in motions:
        if meets_contract(m.waypoint_times_s, m.evaluate, wp, vmax, amax) is None:
            met += 1
            assert m.total_s >= total - 1e-9, m.name
            assert np.all(np.diff(m.waypoint_times_s) >= seg - 1e-9), m.name
    return met


@pytest.mark.parametrize("ci", range(len(BASELINE_CASES)))
def test_never_above_ruckig(ci):
    wp, vmax, amax = BASELINE_CASES[ci]
    ref = reference.plan(wp, vmax=vmax, amax=amax, ratio=0.8, rate_hz=1000)
    via = ref.v[ref.waypoint_ticks]
    motions = [ruckig_segments(wp, targets, vmax, amax, np.full(wp.shape[1], jmax))
               for targets in (via, np.zeros_like(via)) for jmax in (1500.0, 1e6)]
    assert check_baseline(motions, wp, vmax, amax) >= 2  # at least the rest-to-rest ones


@pytest.mark.parametrize("ci", range(len(BASELINE_CASES)))
def test_never_above_justblend_strict_corners(ci):
    wp, vmax, amax = BASELINE_CASES[ci]
    motions = [justblend_motion(wp, vmax, amax, 0.0, jmax) for jmax in (None, 4000.0)]
    check_baseline(motions, wp, vmax, amax)


def test_baselines_mostly_meet_the_contract():
    # So that the two tests above are not vacuous.
    met = 0
    for wp, vmax, amax in BASELINE_CASES:
        motions = [justblend_motion(wp, vmax, amax, 0.0, None)]
        met += check_baseline(motions, wp, vmax, amax)
    assert met >= len(BASELINE_CASES) // 2


def test_bound_cli_prints_both_bounds(tmp_path, capsys):
    # amax 20/0.9 at r = 0.8 is the hand case's 20 deg/s^2 mean acceleration.
    path = str(tmp_path / "hand.csv")
    bench.write_waypoints(path, HAND_WP)
    assert bound.main([path, "--vmax", "10", "--amax", repr(20 / 0.9), "--ratio", "0.8"]) == 0
    out = capsys.readouterr().out
    assert f"lower bound: {HAND_BOUND_PY_S:.6f} s" in out
    tight = float(out.split("coupled lower bound: ")[1].split()[0])
    assert HAND_OPTIMUM_S - 5e-3 <= tight <= HAND_OPTIMUM_S


def test_bench_prints_time_over_the_coupled_bound(capsys):
    assert bench.random_report(plan_binary(), 3, 2, False)
    out = capsys.readouterr().out
    assert "random set: 3 cases, seed 2 (time / lower bound)" in out  # the existing line stays
    line = next(s for s in out.splitlines() if "time / coupled bound" in s)
    mean = float(line.split("coupled bound mean ")[1].split(",")[0])
    worst = float(line.split("worst ")[1].split()[0])
    assert 1.0 <= mean <= worst
    assert "(case " in line
