"""parablend verify --tolerance DEG against recordings made by hand, whose
distances from the waypoint polyline are worked out from their geometry in
each test (never from the code under test).

The recordings: straight moves in joint space along a line, with the
rest-to-rest quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (zero speed and
acceleration at both ends, C2), q, v and a written from its derivatives, so
that every limit check passes and only the path decides.
"""
import numpy as np
import pytest

from parablend.exits import EXIT_ERROR, EXIT_OK, EXIT_USAGE
from parablend.verify import checks, verify

RATE = 1000
LIM = dict(vmax=10.0, amax=20.0, jmax=0.0, ratio=0.8, rate=RATE)

# A staircase in the q1-q2 plane (q3, q4 still): the diagonal from (0, 0) to
# (2, 2) cuts it. A point (x, x) of the diagonal is min(x - floor(x), ceil(x) - x)
# <= 0.5 from the staircase (the legs y = 0, x = 1, y = 1, x = 2), 0.5 at
# x = 0.5 and 1.5; the corners (1, 0) and (2, 1) are sqrt(2)/2 = 0.7071 from the
# diagonal, the corner (1, 1) is on it.
STAIRS = np.array([[0, 0, 0, 0], [1, 0, 0, 0], [1, 1, 0, 0], [2, 1, 0, 0], [2, 2, 0, 0]], dtype=float)


def stairs_distance(traj):
    """Each tick's distance from STAIRS, from the geometry above (q1 = q2 = x)."""
    x = traj.q[:, 0]
    return np.minimum(x - np.floor(x), np.ceil(x) - x)


def quintic_move(p0, p1, duration_s, rate=RATE, t0_tick=0):
    """Trajectory from p0 to p1 along the straight line, rest to rest."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    n = int(round(duration_s * rate))
    t = np.arange(t0_tick, n + 1) / rate
    tau = t / duration_s
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration_s
    dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / duration_s**2
    d = p1 - p0
    return checks.Trajectory(t, p0 + s[:, None] * d, ds[:, None] * d, dds[:, None] * d)


def run(traj, wp, tolerance_deg, wire=True):
    return verify.verify(traj, wp, None, LIM["vmax"], LIM["amax"], LIM["jmax"], LIM["ratio"], RATE,
                         wire=wire, tolerance_deg=tolerance_deg)


def kinds(violations):
    return {x.kind for x in violations}


def test_cut_staircase_passes_within_its_geometry():
    traj = quintic_move(STAIRS[0], STAIRS[-1], 2.0)
    violations, summary = run(traj, STAIRS, 0.75)
    assert violations == [], checks.format_violation(violations[0])
    info = summary["path"]
    assert info["worst_deg"] == pytest.approx(np.max(stairs_distance(traj)), abs=1e-12)
    assert info["worst_deg"] == pytest.approx(0.5, abs=1e-3)
    assert info["passed"] == info["inner"] == 3
    assert info["worst_pass_deg"] == pytest.approx(np.sqrt(0.5), abs=1e-6)
    # The worst ticks are near x = 0.5 and 1.5: the leg y = 0 (P0-P1) below 0.5,
    # x = 1 (P1-P2) above it; y = 1 (P2-P3) below 1.5, x = 2 (P3-P4) above.
    x = traj.q[info["worst_tick"], 0]
    assert info["worst_segment"] == int(np.floor(2 * x))
    assert summary["reference_ticks"] is None


def test_cut_staircase_misses_corners_under_a_tighter_tolerance():
    """0.6: every tick within it (0.5), but the corners (1, 0), (2, 1) are 0.707 away."""
    traj = quintic_move(STAIRS[0], STAIRS[-1], 2.0)
    violations, summary = run(traj, STAIRS, 0.6)
    assert kinds(violations) == {"pass"}
    assert summary["path"]["missed"] == [1, 3]
    assert [x.value for x in violations] == pytest.approx([np.sqrt(0.5)] * 2, abs=1e-6)


def test_ticks_beyond_the_tolerance():
    """0.4: the ticks with x within 0.4 of an integer pass, the rest do not."""
    traj = quintic_move(STAIRS[0], STAIRS[-1], 2.0)
    violations, summary = run(traj, STAIRS, 0.4, wire=False)
    path = [x for x in violations if x.kind == "path"]
    dist = stairs_distance(traj)
    want = np.flatnonzero(dist > 0.4)
    assert [v.tick for v in path] == list(want)
    assert len(want) > 100
    worst = max(path, key=lambda v: v.value)
    assert worst.tick == int(np.argmax(dist))
    assert worst.value == pytest.approx(np.max(dist), abs=1e-12)
    assert summary["path"]["worst_tick"] == worst.tick
    text = verify.format_summary(violations, summary)
    assert f"worst tick {worst.tick} at 0.49" in text and "nearest segment P" in text


def test_tolerance_zero_keeps_the_exact_checks():
    traj = quintic_move(STAIRS[0], STAIRS[-1], 2.0)
    violations, summary = run(traj, STAIRS, 0.0)
    assert "waypoint" in kinds(violations) and "path" not in kinds(violations)
    assert summary["reference_ticks"] > 0


def test_first_and_last_waypoint_stay_exact():
    """Ending 0.01 deg short of the goal: within any tolerance of the polyline,
    but the end must be exact."""
    wp = np.array([[0, 0, 0, 0], [5, 0, 0, 0], [10, 0, 0, 0]], dtype=float)
    traj = quintic_move(wp[0], [9.99, 0, 0, 0], 3.0)
    violations, _ = run(traj, wp, 1.0)
    assert kinds(violations) == {"end"}


def test_waypoints_passed_out_of_order():
    """The polyline 0 -> 1.5 -> 0.5 -> 2 along q1: a straight run 0 -> 2 is on it
    at every tick and passes each waypoint, but 0.5 only before 1.5."""
    wp = np.array([[0, 0, 0, 0], [1.5, 0, 0, 0], [0.5, 0, 0, 0], [2, 0, 0, 0]], dtype=float)
    traj = quintic_move(wp[0], wp[-1], 2.0)
    violations, summary = run(traj, wp, 0.1)
    assert kinds(violations) == {"pass"}
    assert summary["path"]["missed"] == [2]
    # From the chord that passed 1.5 - 0.1 on, the run never comes back below 1.4.
    assert violations[0].value == pytest.approx(0.9, abs=1e-3)


def test_a_limit_still_counts():
    traj = quintic_move(STAIRS[0], STAIRS[-1], 2.0)
    violations, _ = verify.verify(traj, STAIRS, None, 1.0, LIM["amax"], 0.0, LIM["ratio"], RATE,
                                  tolerance_deg=0.75)
    assert "vmax" in kinds(violations)  # peak 1.875 deg/s per joint


def test_recording_from_tick_1():
    traj = quintic_move(STAIRS[0], STAIRS[-1], 2.0, t0_tick=1)
    violations, summary = run(traj, STAIRS, 0.75)
    assert violations == [] and summary["tick0_added"]


def write_csv(path, traj):
    n = traj.q.shape[1]
    header = "t," + ",".join(f"{c}{j + 1}" for c in "qva" for j in range(n))
    rows = np.column_stack([traj.t, traj.q, traj.v, traj.a])
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.12g")


def cli(tmp_path, *extra):
    rec, wps = tmp_path / "rec.csv", tmp_path / "wp.csv"
    write_csv(rec, quintic_move(STAIRS[0], STAIRS[-1], 2.0))
    np.savetxt(wps, STAIRS, delimiter=",", header="q1,q2,q3,q4", comments="", fmt="%g")
    return verify.main([str(rec), str(wps), "--vmax", "10", "--amax", "20", "--ratio", "0.8",
                        "--rate", str(RATE), *extra])


def test_cli_exit_status_and_lines(tmp_path, capsys):
    assert cli(tmp_path, "--tolerance", "0.75") == EXIT_OK
    out = capsys.readouterr().out
    assert "no reference comparison" in out and "in order: 3 of 3" in out
    assert "waypoint " not in out and "\npath " in out
    assert cli(tmp_path, "--tolerance", "0.6") == EXIT_ERROR
    out = capsys.readouterr().out
    assert out.startswith("pass ") and "missed: P1, P3" in out
    assert cli(tmp_path, "--tolerance", "0.4") == EXIT_ERROR
    assert cli(tmp_path) == EXIT_ERROR  # exact waypoints by default


@pytest.mark.parametrize("bad", ["-0.5", "nan", "inf", "x"])
def test_cli_bad_tolerance(tmp_path, capsys, bad):
    with pytest.raises(SystemExit) as exc:
        cli(tmp_path, "--tolerance", bad)
    assert exc.value.code == EXIT_USAGE
    assert "--tolerance" in capsys.readouterr().err


def test_api_refuses_a_bad_tolerance():
    traj = quintic_move(STAIRS[0], STAIRS[-1], 2.0)
    with pytest.raises(ValueError):
        run(traj, STAIRS, -1.0)
