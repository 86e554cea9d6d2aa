"""What the host tests share: where the repository's vectors and the C
command-line planner are, the shared planner cases, and the C planner run
as a fixture. The planner is build/host/parablend-plan (`make host`); a
test that needs it fails without it, it does not skip."""
import csv
import os
from pathlib import Path

import pytest

from parablend.dev import bench
from parablend.io.trajectory_csv import read_trajectory

REPO = Path(__file__).resolve().parents[2]
PLAN = REPO / "build" / "host" / "parablend-plan"
VECTORS = REPO / "tests" / "vectors"
PAPER = str(VECTORS / "paper_formula2.csv")  # a str: the CLIs under test take argv strings


def plan_binary():
    """The C planner's path; fails the test when it is not built."""
    if not os.access(PLAN, os.X_OK):
        pytest.fail(f"{PLAN} is missing: build it first (make host)", pytrace=False)
    return str(PLAN)


def vector_cases():
    """The rows of tests/vectors/cases.csv (name, file, limits, ticks)."""
    with open(VECTORS / "cases.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture
def plan_c():
    """plan_c(path, vmax, amax, ratio, rate, jmax=0.0): the C planner's
    trajectory of a waypoint file (parablend.io.trajectory_csv)."""
    def run(path, vmax, amax, ratio, rate, jmax=0.0):
        return read_trajectory(bench.run_plan(plan_binary(), str(path), vmax, amax, ratio, rate, jmax))
    return run
