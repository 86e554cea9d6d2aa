"""The justblend adaptor (parablend.baselines.justblend_blend) against what its
documentation promises and what compare relies on, measured on dense samples
of the motions: every limit held, rest at the first and last waypoint, the
corners cut no farther than the blend allows (distances from
parablend.verify.polyline, itself tested on hand geometry), the waypoints
passed exactly where no blend is asked for, and Samples like the other
baselines. justblend is pinned in host/requirements.txt, as Ruckig is, so
`make test` installs it and these tests always run.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import pytest

HOST = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, HOST)

from parablend.baselines.justblend_blend import justblend_motion  # noqa: E402
from parablend.baselines.motion import sample  # noqa: E402
from parablend.dev import astar, bench, compare  # noqa: E402
from parablend.verify import polyline  # noqa: E402

DENSE_HZ = 20000.0
RTOL = 1e-9
JMAX = 4000.0  # deg/s^3, for the S-curve

# A 2-deg A* path (corners of 45 and 90 deg in joint space, staircases), the
# limits of issue 11; and a seeded random case (reversals, holds, per-joint limits).
ASTAR_WP = astar.scenario_path(2.5)
RANDOM = bench.random_case(np.random.default_rng(5))
CASES = {
    "astar": (ASTAR_WP, np.full(4, 30.0), np.full(4, 120.0), 2.5),
    "random": (RANDOM["wp"], RANDOM["vmax"], RANDOM["amax"], 3.0),
}


def dense(motion):
    t = np.linspace(0.0, motion.total_s, int(motion.total_s * DENSE_HZ) + 2)
    return (t,) + tuple(motion.evaluate(t))


@pytest.mark.parametrize("jmax", [None, JMAX], ids=["trapezoid", "s-curve"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_limits_held_and_rest_at_the_ends(case, jmax):
    wp, vmax, amax, radius = CASES[case]
    m = justblend_motion(wp, vmax, amax, radius, jmax)
    t, q, v, a = dense(m)
    assert np.all(np.abs(v) <= vmax * (1 + RTOL)), np.max(np.abs(v) / vmax)
    assert np.all(np.abs(a) <= amax * (1 + RTOL)), np.max(np.abs(a) / amax)
    for i, p in ((0, wp[0]), (-1, wp[-1])):
        assert np.allclose(q[i], p, atol=1e-9)
        assert np.allclose(v[i], 0.0, atol=1e-9)
    # Between two samples the position moves by no more than vmax dt (the
    # reported velocity is the motion's own).
    assert np.all(np.abs(np.diff(q, axis=0)) <= vmax * (t[1] - t[0]) * (1 + 1e-6))


@pytest.mark.parametrize("jmax", [None, JMAX], ids=["trapezoid", "s-curve"])
def test_corners_cut_within_the_blend(jmax):
    # justblend's cut-back r along each leg gives a corner deviation of at
    # most r/2 (parabolic: r/4 |d_out - d_in|, |d_out - d_in| <= 2), 3r/8 for
    # Hermite: every sample within r/2 of the polyline. The A* path turns at
    # most of its inner waypoints, so some are cut, but none by more than r/2.
    wp, vmax, amax, radius = CASES["astar"]
    t, q, _, _ = dense(justblend_motion(wp, vmax, amax, radius, jmax))
    assert np.max(polyline.distance_to_polyline(q, wp)) <= radius / 2 + 1e-9
    passes = polyline.waypoint_pass_deg(q, wp[1:-1])
    assert np.max(passes) <= radius / 2 + 1e-9
    assert np.max(passes) > 0.01  # the corners are cut: it does not stop at them


@pytest.mark.parametrize("jmax, want", [(None, 2.0 / 4 * np.sqrt(2.0)), (JMAX, 3 * 2.0 / 16 * np.sqrt(2.0))],
                         ids=["trapezoid", "s-curve"])
def test_the_blend_radius_is_honoured(jmax, want):
    # One right-angle corner with legs of 10 deg, radius 2: justblend's
    # documented deviation, (r/4) |d_out - d_in| for its parabolic blend and
    # (3r/16) |d_out - d_in| for its Hermite one, with |d_out - d_in| = sqrt(2).
    ell = np.array([[0.0, 0, 0, 0], [10.0, 0, 0, 0], [10.0, 10.0, 0, 0]])
    _, q, _, _ = dense(justblend_motion(ell, np.full(4, 30.0), np.full(4, 120.0), 2.0, jmax))
    assert polyline.waypoint_pass_deg(q, ell)[1] == pytest.approx(want, abs=1e-4)


@pytest.mark.parametrize("jmax", [None, JMAX], ids=["trapezoid", "s-curve"])
def test_without_blends_every_waypoint_is_reached_at_its_time(jmax):
    wp, vmax, amax, _ = CASES["astar"]
    m = justblend_motion(wp[:6], vmax, amax, 0.0, jmax)
    q, v, _ = m.evaluate(m.waypoint_times_s)
    assert np.allclose(q, wp[:6], atol=1e-9)
    assert np.all(np.diff(m.waypoint_times_s) > 0)


def test_samples_like_the_other_baselines():
    wp, vmax, amax, radius = CASES["random"]
    m = justblend_motion(wp, vmax, amax, radius, None, "jb")
    rate = 1000.0
    s = sample(m, rate)
    assert m.name == "jb"
    n = int(np.floor(m.total_s * rate + 1e-9))
    assert np.allclose(s.t[:n + 1], np.arange(n + 1) / rate)
    assert s.t[-1] == pytest.approx(m.total_s)
    assert s.q.shape == s.v.shape == s.a.shape == (len(s.t), wp.shape[1])
    assert len(s.waypoint_times_s) == len(wp)
    assert s.waypoint_times_s[0] == 0.0 and s.waypoint_times_s[-1] == pytest.approx(m.total_s)
    assert np.all(np.diff(s.waypoint_times_s) >= 0)


def test_s_curve_slower_than_the_trapezoid_and_jerk_held_on_the_legs():
    # Same path, same blends: a jerk limit can only cost time. The S-curve's
    # sampled jerk along a straight collinear run (no corner at all) stays
    # within jmax.
    line = np.outer(np.arange(11), [0.25, 0.15, -0.1, 0.05])
    vmax, amax = np.full(4, 45.0), np.full(4, 200.0)
    trap = justblend_motion(line, vmax, amax, 0.25)
    sc = justblend_motion(line, vmax, amax, 0.25, JMAX)
    assert sc.total_s > trap.total_s
    t, _, _, a = dense(sc)
    assert np.max(np.abs(np.diff(a, axis=0)) / np.diff(t)[:, None]) <= JMAX * (1 + 1e-6)


def c_plan():
    plan = os.path.join(HOST, "..", "build", "host", "parablend-plan")
    if not os.access(plan, os.X_OK):
        pytest.fail(f"{plan} is missing: run `make`", pytrace=False)
    return plan


def test_dense_row_of_compare_with_the_c_planner():
    # One row of the dense table (the 5-deg A* path), with the C planner:
    # ours passes every waypoint exactly and is no faster than the bound; the
    # tolerance column runs the planner with --tolerance only if its --help
    # offers it, and says so otherwise.
    plan = c_plan()
    label, wp, lim, step = compare.dense_rows()[0]
    assert label == "A* 5 deg"
    with tempfile.TemporaryDirectory() as tmp:
        wp_csv = os.path.join(tmp, "wp.csv")
        bench.write_waypoints(wp_csv, wp)
        offers = b"--tolerance" in subprocess.run([plan, "--help"], capture_output=True).stdout
        out = compare.run_dense_methods(wp, lim, step, plan, wp_csv, compare.has_tolerance(plan))
    assert set(out) == set(compare.DENSE_METHODS)
    assert (out[compare.OURS_TOL] == compare.NO_TOLERANCE) == (not offers)
    bound_s = compare.lower_bound(wp, lim["vmax"], lim["amax"], lim["ratio"])[0]
    ours = compare.dense_metrics(out[compare.OURS], wp, lim, bound_s)
    assert ours["t_lb"] >= 1 - 1e-9 and ours["pass_deg"] <= 1e-6
    assert ours["over_v"] == ours["over_a"] == 0
    for name in (compare.JB_TRAP, compare.JB_SCURVE, compare.RUCKIG_REST):
        m = compare.dense_metrics(out[name], wp, lim, bound_s)
        assert m["over_v"] == m["over_a"] == 0, name
    # The reference's tolerance mode: from the first waypoint to the last,
    # every sample within the tolerance (the grid step), every limit held.
    ref = out[compare.REF_TOL]
    m = compare.dense_metrics(ref, wp, lim, bound_s)
    assert np.allclose(ref.q[0], wp[0], atol=1e-9) and np.allclose(ref.q[-1], wp[-1], atol=1e-9)
    assert m["dev_deg"] <= step + 1e-9 and m["over_v"] == m["over_a"] == 0


def test_the_tolerance_column_calls_the_planner_with_tolerance():
    # Today's planner refuses --tolerance, and the column's code path says so;
    # once it offers it (issue 11), the same call must give a motion from the
    # first to the last waypoint, every tick within the tolerance of the
    # polyline, every limit held.
    plan = c_plan()
    _, wp, lim, step = compare.dense_rows()[2]  # the 1-deg A* path
    with tempfile.TemporaryDirectory() as tmp:
        wp_csv = os.path.join(tmp, "wp.csv")
        bench.write_waypoints(wp_csv, wp)
        if not compare.has_tolerance(plan):
            with pytest.raises(RuntimeError, match="--tolerance"):
                compare.ours_with_tolerance(plan, wp_csv, lim, step)
            return
        s = compare.ours_with_tolerance(plan, wp_csv, lim, step)
    assert np.allclose(s.q[0], wp[0], atol=1e-6) and np.allclose(s.q[-1], wp[-1], atol=1e-6)
    assert np.max(polyline.distance_to_polyline(s.q, wp)) <= step + 1e-9
    assert polyline.passes_waypoints(s.q, wp, step)
    assert compare.limit_violations(s, lim) == (0, 0)


def test_dense_needs_the_c_planner(capsys):
    assert compare.main(["--dense"]) == compare.EXIT_USAGE
    assert "--dense needs --plan" in capsys.readouterr().err
