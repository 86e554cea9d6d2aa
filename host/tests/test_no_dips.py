"""Issue 10 part 1: the C planner's joints do not dip (docs/algorithm.md
sec. 3 V5, sec. 4 R4', R6).

A dip (parablend.verify.dips): a joint moving at both ends of a segment
whose speed falls inside it below half the lower end speed. The rules that
choose via speeds and profiles once the duration is known leave none where
a time-scaled profile (a blend, a split, a hump) exists; on these sets one
always does. Counted on the C tool's ticks: the paper case, and seeded
random sets of parablend.dev.bench.random_case without and with speed
targets. Before those rules (the planner of issue 10's report) the same
sets dip, so these tests fail there: paper 7 joint-segments (3 of them
stops), seed 1 99 of 1,334 moving joint-segments, seed 2 96 of 1,123,
seed 4 with targets 110 of 1,108 (measured on the C tool built from the
commit before them).
"""
import numpy as np
import pytest

from parablend.dev import bench
from parablend.io.trajectory_csv import read_trajectory
from parablend.io.waypoint_csv import read_waypoints
from parablend.verify import checks, dips

from conftest import PAPER, plan_binary


def _write(path, wp, speeds):
    n = wp.shape[1]
    with open(path, "w") as f:
        f.write(",".join(f"q{j + 1}" for j in range(n)) + ",speed\n")
        for row, sp in zip(wp, speeds):
            f.write(",".join(repr(float(x)) for x in row) + "," + (repr(float(sp)) if sp > 0 else "") + "\n")


def _dips_of(path, wp, vmax, amax, ratio, rate):
    traj = read_trajectory(bench.run_plan(plan_binary(), str(path), vmax, amax, ratio, rate))
    ticks = checks.waypoint_ticks(traj.q, wp, 1e-6)
    assert min(ticks) >= 0, "a waypoint was missed"
    return dips.find_dips(traj.v, ticks, vmax)


def test_paper_case_has_no_dip():
    wp, _ = read_waypoints(PAPER)
    lim = bench.PAPER_LIMITS
    found, counts = _dips_of(PAPER, wp, lim["vmax"], lim["amax"], lim["ratio"], lim["rate"])
    assert counts.both_ends == 7          # the joint-segments a dip could be in
    assert found == [], dips.summary(found, counts)


@pytest.mark.parametrize("seed,with_speeds", [(1, False), (2, False), (4, True)])
def test_random_sets_have_no_dip(tmp_path, seed, with_speeds):
    """40 cases a set; with_speeds: each waypoint after the first gets a
    target of 5-60 deg/s with probability 0.4 (rows without one run at vmax)."""
    rng = np.random.default_rng(seed)
    total, moving, found_all = 0, 0, []
    for idx in range(40):
        c = bench.random_case(rng)
        k = len(c["wp"])
        speeds = np.zeros(k)
        if with_speeds:
            speeds = np.where(rng.random(k) < 0.4, rng.uniform(5.0, 60.0, k), 0.0)
            speeds[0] = 0.0
        path = tmp_path / f"case{idx}.csv"
        _write(path, c["wp"], speeds)
        found, counts = _dips_of(path, c["wp"], c["vmax"], c["amax"], c["ratio"], c["rate"])
        found_all += [(idx, d) for d in found]
        total += counts.both_ends
        moving += counts.moving
    assert total > 100                     # the sets exercise passing joints at all
    assert found_all == [], (f"{len(found_all)} dips of {moving} moving joint-segments, first "
                             f"case {found_all[0][0]}: {found_all[0][1]}")
