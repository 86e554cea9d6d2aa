"""parablend.verify.verify: correct streams pass (the planner's CSV exactly, a wire
recording within its LSBs), and every kind of fault injected on purpose is
caught, by the invariants, by the reference comparison, or both.

The planner output comes from build/host/parablend-plan (as in
test_checks.py: without it the tests that need it fail, they do not skip).
The wire is simulated by rounding q, v, a to the LSBs of docs/protocol.md.
"""
import numpy as np
import pytest

from conftest import PAPER, VECTORS, vector_cases
from parablend import reference
from parablend.dev import bench
from parablend.io.waypoint_csv import read_waypoints
from parablend.verify import checks, verify

LIM = {"vmax": 10.0, "amax": 20.0, "jmax": 0.0, "ratio": 0.8, "rate": 1000}
HEADER = "t," + ",".join(f"{c}{j + 1}" for c in "qva" for j in range(4))


def to_wire(traj):
    """What a recording of the CAN stream holds: each value rounded to its LSB."""
    w = checks.WIRE
    return checks.Trajectory(traj.t, np.round(traj.q / w.q_deg) * w.q_deg,
                             np.round(traj.v / w.v_deg_s) * w.v_deg_s, np.round(traj.a / w.a_deg_s2) * w.a_deg_s2)


def copy(traj):
    return checks.Trajectory(*(np.array(x, dtype=float, copy=True) for x in traj))


@pytest.fixture(scope="module")
def paper():
    """(wire recording, waypoints, reference) of the paper case."""
    wp = read_waypoints(PAPER)[0]
    ref = reference.plan(wp, vmax=10.0, amax=20.0, ratio=0.8, rate_hz=1000)
    return to_wire(ref), wp, ref


def kinds(traj, wp, wire=True, **kw):
    args = dict(LIM, **kw)
    violations, _ = verify.verify(traj, wp, None, args["vmax"], args["amax"], args["jmax"], args["ratio"],
                                  args["rate"], wire=wire)
    return {x.kind for x in violations}


def case_limits(case, n):
    vals = {}
    for k in ("vmax", "amax", "jmax"):
        xs = [float(x) for x in case[k].split(";")]
        vals[k] = np.array(xs * n if len(xs) == 1 else xs)
    return vals


@pytest.mark.parametrize("case", vector_cases(), ids=lambda c: c["name"])
def test_planner_csv_and_its_wire_recording_pass(case, plan_c):
    """The C planner's exact output (--exact) and its rounded recording (--wire)."""
    wp_path = str(VECTORS / case["file"])
    wp, speeds = read_waypoints(wp_path)
    lim = case_limits(case, wp.shape[1])
    ratio, rate = float(case["ratio"]), int(float(case["rate"]))
    traj = plan_c(wp_path, lim["vmax"], lim["amax"], ratio, rate, lim["jmax"])
    for rec, wire in ((traj, False), (to_wire(traj), True)):
        violations, summary = verify.verify(rec, wp, speeds, lim["vmax"], lim["amax"], lim["jmax"], ratio, rate,
                                            wire=wire)
        assert violations == [], (wire, checks.format_violation(violations[0]))
        assert summary["ticks"] == int(case["ticks"]) + 1


def test_random_wire_recordings_pass():
    """No false alarm over seeded random problems (holds, reversals, 500-2000 Hz)."""
    rng = np.random.default_rng(7)
    for _ in range(15):
        c = bench.random_case(rng)
        ref = reference.plan(c["wp"], vmax=c["vmax"], amax=c["amax"], ratio=c["ratio"], rate_hz=int(c["rate"]))
        violations, _ = verify.verify(to_wire(ref), c["wp"], None, c["vmax"], c["amax"], 0.0, c["ratio"],
                                      int(c["rate"]))
        assert violations == [], checks.format_violation(violations[0])


def test_wire_windows_are_needed():
    """Why the finite differences use windows: tick by tick, the rounding of q
    alone would exceed amax by far (4 eq / dt^2 = 400 deg/s^2 at 1 kHz)."""
    rng = np.random.default_rng(1)
    q = np.cumsum(np.full(2000, 0.01)) + rng.uniform(-0.5, 0.5, 2000) * 1e-4  # 10 deg/s, rounding noise
    second = np.abs(np.diff(q, 2)) / 1e-6
    assert second.max() > 20.0
    traj = checks.Trajectory(np.arange(2000) * 1e-3, q[:, None], np.full((2000, 1), 10.0), np.zeros((2000, 1)))
    violations, _ = checks.check(traj, [[q[0]], [q[-1]]], 10.0, 20.0, 1000, rtol=1e-5, resolution=checks.WIRE)
    assert "fd_a" not in {x.kind for x in violations}


def test_dropped_tick(paper):
    rec, wp, _ = paper
    bad = checks.Trajectory(*(np.delete(x, 1000, axis=0) for x in rec))
    found = kinds(bad, wp)
    assert {"step", "ticks", "ref_q"} <= found


def test_recording_from_tick_1_passes(paper, tmp_path):
    """Issue 15: the device never sends tick 0, so a third-party recording
    starts at t = 1/rate; verify takes it (the start at rest prepended). One
    that starts at tick 2 still fails (a tick is missing)."""
    rec, wp, _ = paper
    from1 = checks.Trajectory(*(x[1:] for x in rec))
    assert from1.t[0] == pytest.approx(1e-3)
    violations, summary = verify.verify(from1, wp, None, 10.0, 20.0, 0.0, 0.8, 1000)
    assert violations == [], checks.format_violation(violations[0])
    assert summary["tick0_added"] and summary["ticks"] == len(rec.t)
    path = tmp_path / "from1.csv"
    write(path, from1)
    violations, text = verify.verify_files(str(path), PAPER, 10.0, 20.0, ratio=0.8, rate=1000)
    assert violations == [] and "tick 0, the start at rest, added" in text
    assert {"step", "ticks"} <= kinds(checks.Trajectory(*(x[2:] for x in rec)), wp)


def test_missed_waypoint(paper):
    rec, wp, _ = paper
    bad = copy(rec)
    bad.q[779, 1] += 0.002  # joint 2 passes P1 at 9.85 deg/s: no other tick is near it
    assert {"waypoint", "ref_q"} <= kinds(bad, wp)


def test_velocity_over_the_limit():
    """A real planner output for vmax 10.5 recorded against vmax 10."""
    wp = read_waypoints(PAPER)[0]
    fast = to_wire(reference.plan(wp, vmax=10.5, amax=20.0, ratio=0.8, rate_hz=1000))
    assert {"vmax", "fd_v"} <= kinds(fast, wp)


def test_acceleration_over_the_limit_seen_in_positions_only():
    """Positions of an amax 24 plan with the reported a clipped to amax 20:
    only the finite differences of the positions (and dv) can see it."""
    wp = read_waypoints(PAPER)[0]
    hot = copy(to_wire(reference.plan(wp, vmax=10.0, amax=24.0, ratio=0.8, rate_hz=1000)))
    np.clip(hot.a, -20.0, 20.0, out=hot.a)
    found = kinds(hot, wp)
    assert "fd_a" in found
    assert "amax" not in found


def test_acceleration_step(paper):
    rec, wp, _ = paper
    bad = copy(rec)
    bad.a[3000, 2] += 12.0
    assert {"astep", "dv", "ref_a"} <= kinds(bad, wp)


def test_jerk_limit(paper):
    """The paper's ramps reach ~1677 deg/s^3. The reported a shows it on the
    wire; the positions show it only at full precision: at 1e-4 deg a third
    difference needs a 3 x 35-tick window, longer than the jerk pulses."""
    rec, wp, ref = paper
    assert "jerk" in kinds(rec, wp, jmax=1000.0)
    assert {"jerk", "fd_j"} <= kinds(checks.Trajectory(ref.t, ref.q, ref.v, ref.a), wp, wire=False, jmax=1000.0)


def test_overshoot(paper):
    rec, wp, ref = paper
    bad = copy(rec)
    i = int(ref.waypoint_ticks[2])  # joint 2 arrives at rest on 10 deg at P2
    bad.q[i - 5:i, 1] = 10.001
    assert "overshoot" in kinds(bad, wp)


def test_motion_against_direction(paper):
    rec, wp, ref = paper
    bad = copy(rec)
    i = int(ref.waypoint_ticks[1])  # M2: joint 1 moves 0 -> -5
    bad.v[i + 400:i + 420, 0] *= -1
    assert {"direction", "dq", "ref_v"} <= kinds(bad, wp)


def test_moving_during_a_hold(paper):
    rec, wp, _ = paper
    bad = copy(rec)
    bad.q[100:200, 0] += 3e-4  # M1: joint 1 holds at 0 deg
    assert "hold" in kinds(bad, wp)


def test_velocity_inconsistent_with_positions(paper):
    """A reported v 0.03 deg/s off over 200 ticks (20 LSB): the positions disagree."""
    rec, wp, ref = paper
    bad = copy(rec)
    i = int(ref.waypoint_ticks[4])
    bad.v[i - 400:i - 200, 2] += 0.03
    found = kinds(bad, wp)
    assert "dq" in found
    assert not {"vmax", "amax", "fd_v", "fd_a", "overshoot"} & found


def test_not_at_rest_at_start_and_end(paper):
    rec, wp, _ = paper
    bad = copy(rec)
    bad.v[0, 1] = 0.01
    bad.q[-1, 3] += 1e-3
    assert {"start", "end"} <= kinds(bad, wp)


def test_valid_but_different_profile_is_a_reference_deviation(paper):
    """Planned with r = 0.7 instead of 0.8: safe, but not the profile asked for."""
    _, wp, _ = paper
    other = to_wire(reference.plan(wp, vmax=10.0, amax=20.0, ratio=0.7, rate_hz=1000))
    found = kinds(other, wp)
    assert "ref_q" in found
    assert found <= set(verify.REF_KINDS)


def test_exact_tolerance_is_tighter(paper):
    """A wire recording is not the planner's CSV: --exact rejects its rounding."""
    rec, wp, _ = paper
    assert "ref_q" in kinds(rec, wp, wire=False)


def write(path, traj):
    np.savetxt(path, np.column_stack([traj.t, traj.q, traj.v, traj.a]), delimiter=",", header=HEADER,
               comments="", fmt="%.10g")


def test_cli_exit_status_and_lines(paper, tmp_path, capsys):
    rec, wp, _ = paper
    good, bad = tmp_path / "good.csv", tmp_path / "bad.csv"
    write(good, rec)
    args = ["--vmax", "10", "--amax", "20", "--ratio", "0.8", "--rate", "1000"]
    assert verify.main([str(good), PAPER] + args) == 0
    assert "violations: 0" in capsys.readouterr().out
    broken = copy(rec)
    broken.a[3000, 2] += 12.0
    write(bad, broken)
    assert verify.main([str(bad), PAPER] + args) == 1
    out = capsys.readouterr().out.splitlines()
    astep = [ln for ln in out if ln.startswith("astep")]
    assert astep and "joint q3" in astep[0] and "tick    3000" in astep[0]
    assert out[-1] != "violations: 0"


def test_verify_files_api(paper, tmp_path):
    rec, _, _ = paper
    path = tmp_path / "rec.csv"
    write(path, rec)
    violations, text = verify.verify_files(str(path), PAPER, 10.0, 20.0, ratio=0.8, rate=1000)
    assert violations == [] and "violations: 0" in text
    violations, _ = verify.verify_files(str(path), PAPER, "9.5", "20", ratio=0.8, rate=1000)
    assert violations


@pytest.mark.parametrize("text, words", [
    ("", ["empty file"]),
    ("t,q1,q2\n0,0,0\n", ["header must be"]),
    (HEADER + "\n0,0,0,0,0,0,0,0,0,0,0,0,x\n", [":2:", "'a4'", "'x'"]),
    (HEADER + "\n0,0,0,0,0,0,0,0,0,0,0,0\n", [":2:", "12 fields"]),
    (HEADER + "\n", ["no ticks"]),
])
def test_bad_recording_gives_one_line(tmp_path, capsys, text, words):
    path = tmp_path / "rec.csv"
    path.write_text(text)
    status = verify.main([str(path), PAPER, "--vmax", "10", "--amax", "20", "--ratio", "0.8", "--rate", "1000"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1
    for w in words:
        assert w in err[0], err[0]


def test_bad_waypoints_and_missing_file(tmp_path, capsys):
    rec = tmp_path / "rec.csv"
    rec.write_text(HEADER + "\n0,0,0,0,0,0,0,0,0,0,0,0,0\n")
    wp = tmp_path / "wp.csv"
    wp.write_text("q1,q2,q3\n0,0,0\n")
    args = ["--vmax", "10", "--amax", "20", "--ratio", "0.8", "--rate", "1000"]
    assert verify.main([str(rec), str(wp)] + args) == 2
    assert "4 joints, the waypoints 3" in capsys.readouterr().err
    assert verify.main([str(tmp_path / "nope.csv"), PAPER] + args) == 2
    assert "cannot open" in capsys.readouterr().err
