"""parablend.verify.checks: the C planner's output passes; every kind of corruption is caught.

The trajectories come from build/host/parablend-plan; without it these tests
fail (they must not pass silently in CI).
"""
import numpy as np
import pytest

from conftest import PAPER, VECTORS, plan_binary, vector_cases
from parablend.dev import bench
from parablend.io.trajectory_csv import read_trajectory
from parablend.io.waypoint_csv import read_waypoints
from parablend.verify import checks

LIM = {"vmax": 10.0, "amax": 20.0, "rate": 1000.0}
# Waypoint ticks of the paper case (docs/algorithm.md sec. 5: 0.779 + 3 x 1.055 + ...).
PAPER_TICKS = [0, 779, 1834, 2889, 3944, 4722, 5500, 6555, 7610]


@pytest.fixture(scope="module")
def paper():
    """(trajectory, waypoints) of the paper case from the C planner."""
    out = bench.run_plan(plan_binary(), PAPER, 10.0, 20.0, 0.8, 1000.0)
    return read_trajectory(out), read_waypoints(PAPER)[0]


def copy(traj):
    return checks.Trajectory(*(np.array(x, copy=True) for x in traj))


def kinds(traj, wp, **kw):
    args = dict(LIM, **kw)
    violations, _ = checks.check(traj, wp, args.pop("vmax"), args.pop("amax"), args.pop("rate"), **args)
    return {x.kind for x in violations}


def test_paper_output_passes(paper):
    traj, wp = paper
    violations, summary = checks.check(traj, wp, **LIM)
    assert violations == []
    assert summary["waypoint_ticks"] == PAPER_TICKS
    assert summary["ticks"] == 7611
    assert np.all(summary["peak_v"] <= 10.0 + 1e-9)


@pytest.mark.parametrize("case", vector_cases(), ids=lambda c: c["name"])
def test_every_vector_passes(case):
    """No false positives over tests/vectors (holds, tiny moves, jerk limit, rates)."""
    lim = {k: case[k].replace(";", ",") for k in ("vmax", "amax", "jmax")}
    wp_path = str(VECTORS / case["file"])
    wp = read_waypoints(wp_path)[0]
    n = wp.shape[1]
    vals = {k: np.array([float(x) for x in v.split(",")] * (n if "," not in v else 1)) for k, v in lim.items()}
    out = bench.run_plan(plan_binary(), wp_path, vals["vmax"], vals["amax"], float(case["ratio"]),
                         float(case["rate"]), vals["jmax"])
    traj = read_trajectory(out)
    violations, _ = checks.check(traj, wp, vals["vmax"], vals["amax"], float(case["rate"]), vals["jmax"])
    assert violations == [], checks.format_violation(violations[0])
    assert len(traj.t) - 1 == int(case["ticks"])


def test_scaled_velocity_is_caught(paper):
    traj, wp = paper
    bad = copy(traj)
    bad.v[:] *= 1.05
    assert {"vmax", "dq"} <= kinds(bad, wp)


def test_acceleration_spike_is_caught(paper):
    traj, wp = paper
    bad = copy(traj)
    bad.a[3000, 2] += 12.0
    assert {"astep", "dv"} <= kinds(bad, wp)
    bad = copy(traj)
    i = int(np.argmax(np.abs(traj.a[:, 0])))
    bad.a[i, 0] *= 1.01  # |a| = 20.2 > amax
    assert "amax" in kinds(bad, wp)


def test_dropped_tick_is_caught(paper):
    traj, wp = paper
    bad = checks.Trajectory(*(np.delete(x, 1000, axis=0) for x in traj))
    violations, _ = checks.check(bad, wp, **LIM)
    assert [(x.kind, x.tick) for x in violations if x.kind == "step"] == [("step", 1000)]


def test_shifted_waypoint_is_caught(paper):
    traj, wp = paper
    wp = wp.copy()
    wp[3, 0] += 0.5
    assert "waypoint" in kinds(traj, wp)


def test_missed_start_and_end_are_caught(paper):
    traj, wp = paper
    bad = copy(traj)
    bad.v[0, 1] = 0.01
    bad.q[-1, 3] += 1e-3
    assert {"start", "end"} <= kinds(bad, wp)


def test_reversed_motion_is_caught(paper):
    traj, wp = paper
    bad = copy(traj)
    # M2: joint 1 moves 0 -> -5; make it move forward for 20 ticks.
    seg = slice(PAPER_TICKS[1] + 400, PAPER_TICKS[1] + 420)
    bad.v[seg, 0] = -bad.v[seg, 0]
    assert "direction" in kinds(bad, wp)


def test_overshoot_is_caught(paper):
    traj, wp = paper
    bad = copy(traj)
    # joint 2 arrives at rest on 10 deg at P2; push it past for a few ticks.
    bad.q[PAPER_TICKS[2] - 5:PAPER_TICKS[2], 1] = 10.001
    assert "overshoot" in kinds(bad, wp)


def test_moving_holding_joint_is_caught(paper):
    traj, wp = paper
    bad = copy(traj)
    # M1: joint 1 holds at 0 deg.
    bad.q[100:200, 0] += 1e-3
    assert "hold" in kinds(bad, wp)


def test_jerk_limit(paper, tmp_path):
    traj, wp = paper
    # Without a jerk limit the paper's ramps reach about 1677 deg/s^3.
    assert "jerk" in kinds(traj, wp, jmax=1000.0)
    out = bench.run_plan(plan_binary(), PAPER, 10.0, 20.0, 0.8, 1000.0, jmax=1000.0)
    assert kinds(read_trajectory(out), wp, jmax=1000.0) == set()


def test_cli_exit_status_and_report(paper, tmp_path, capsys):
    traj, wp = paper
    header = "t," + ",".join(f"{c}{j + 1}" for c in "qva" for j in range(4))
    good, bad = str(tmp_path / "good.csv"), str(tmp_path / "bad.csv")
    np.savetxt(good, np.column_stack([traj.t, traj.q, traj.v, traj.a]), delimiter=",",
               header=header, comments="", fmt="%.17g")
    args = ["--vmax", "10", "--amax", "20", "--rate", "1000"]
    assert checks.main([good, PAPER] + args) == 0
    assert "violations: 0" in capsys.readouterr().out
    np.savetxt(bad, np.column_stack([traj.t, traj.q, traj.v * 1.05, traj.a]), delimiter=",",
               header=header, comments="", fmt="%.17g")
    assert checks.main([bad, PAPER] + args) == 1
    out = capsys.readouterr().out
    assert out.startswith("vmax ") or out.startswith("dq ")
    assert "violations: 0" not in out
