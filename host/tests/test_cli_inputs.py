"""One grammar, two readers (docs/csv.md): the C tool build/host/parablend-plan
and the reference ``python -m parablend plan`` are run on every case of
tests/vectors/cli_inputs.json and must give the same answer: the same exit
status and one stderr line holding the same words for a refused input (and no
output at all, on stdout or in -o), the same ticks for an accepted one."""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import plan_binary
from parablend.io.trajectory_csv import read_trajectory

ROOT = Path(__file__).resolve().parents[2]
CASES = json.loads((ROOT / "tests" / "vectors" / "cli_inputs.json").read_text())["cases"]
REFUSED = [c for c in CASES if c["exit"] != 0]
ACCEPTED = [c for c in CASES if c["exit"] == 0]


def tool(which):
    if which == "c":
        return [plan_binary()]
    return [sys.executable, "-m", "parablend", "plan"]


def run(which, argv, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "host"))
    kw.setdefault("stdin", subprocess.DEVNULL)
    return subprocess.run(tool(which) + argv, capture_output=True, env=env, **kw)


def input_bytes(case):
    text = re.sub(r"<ZEROS (\d+)>", lambda m: "0" * int(m.group(1)), case["input"])
    return text.encode("utf-8")


def test_the_file_covers_every_item_of_the_issue():
    names = {c["name"] for c in CASES}
    for want in ("hex number", "duplicate speed column", "Arabic-Indic digit",
                 "full-width digit", "CR-only line ends", "line of 4,096 bytes", "speed 1e300",
                 "a 1e-20 deg move", "jmax below the floor", "vmax below the floor",
                 "NUL byte in the last row", "UTF-8 BOM before the header"):
        assert want in names


@pytest.mark.parametrize("which", ["c", "reference"])
@pytest.mark.parametrize("case", REFUSED, ids=[c["name"] for c in REFUSED])
def test_refused_input(tmp_path, which, case):
    path = tmp_path / "in.csv"
    path.write_bytes(input_bytes(case))
    out = tmp_path / "out.csv"
    for argv in (case["args"] + [str(path)], case["args"] + ["-o", str(out), str(path)]):
        p = run(which, argv)
        err = p.stderr.decode("utf-8", "backslashreplace")
        assert p.returncode == case["exit"], err
        assert p.stdout == b""
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert case["message"] in lines[0], lines[0]
        assert sorted(os.listdir(tmp_path)) == ["in.csv"]  # no OUT, no temporary file


def parse(text):
    """The planner's per-tick output (bytes) of 4 joints as rows t,q,v,a."""
    traj = read_trajectory(text)
    assert traj.q.shape[1] == 4
    return np.column_stack([traj.t, traj.q, traj.v, traj.a])


@pytest.mark.parametrize("case", ACCEPTED, ids=[c["name"] for c in ACCEPTED])
def test_accepted_input_gives_the_same_ticks(tmp_path, case):
    path = tmp_path / "in.csv"
    path.write_bytes(input_bytes(case))
    got = {}
    for which in ("c", "reference"):
        p = run(which, case["args"] + [str(path)])
        assert p.returncode == 0 and p.stderr == b"", (which, p.stderr)
        got[which] = parse(p.stdout)
    c, ref = got["c"], got["reference"]
    assert c.shape == ref.shape
    np.testing.assert_array_equal(c[:, 0], ref[:, 0])
    # positions to 1e-9 deg (test_reference.py); v and a, up to 1e7 deg/s^2
    # here, to 1e-9 of their size
    np.testing.assert_allclose(c[:, 1:5], ref[:, 1:5], rtol=0, atol=1e-9)
    # (the size of the column: a value rounding to 0 at the end of a 1e7
    # deg/s^2 ramp differs by ulps of 1e7, not of 0)
    scale = np.maximum(1.0, np.max(np.abs(ref[:, 5:]), axis=0))
    err = np.abs(c[:, 5:] - ref[:, 5:])
    assert np.all(err <= 1e-9 * scale), (np.max(err / scale), np.unravel_index(np.argmax(err / scale), err.shape))
