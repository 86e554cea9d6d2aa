"""Issue 15: two arms on one bus. Two parablend-fw at bases 0x100 and 0x200
on one vcan, each streamed by its own `parablend run` at the same time;
each recording is its planner's trajectory and `parablend verify` passes it,
and neither tool saw the other's frames (its filter is its own block)."""
import subprocess
import sys

from conftest import ROOT, VECTORS, host, plan_c
from test_run import assert_same_trajectory, load_csv


def test_two_devices_on_one_bus_streamed_at_once(fw, channel, tmp_path):
    runs = {0x100: VECTORS / "paper_formula2.csv", 0x200: VECTORS / "r2r_10deg.csv"}
    for base in runs:
        fw("--lockstep", "--base", hex(base))
    procs = {base: subprocess.Popen(
        [sys.executable, "-m", "parablend", "run", wp, "-o", tmp_path / f"rec{base:x}.csv", "--lockstep",
         "--base", hex(base), "-i", "socketcan", "-c", channel, "--no-progress"],
        cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for base, wp in runs.items()}
    results = {base: p.communicate(timeout=600) for base, p in procs.items()}
    for base, wp in runs.items():
        err = results[base][1]
        assert procs[base].returncode == 0, (hex(base), err)
        assert "another host" not in err and "another node" not in err, err
        rec = tmp_path / f"rec{base:x}.csv"
        assert_same_trajectory(load_csv(rec), load_csv(plan_c(wp)))
        v = host("verify", rec, wp, "--vmax", "10", "--amax", "20", "--ratio", "0.8", "--rate", "1000")
        assert v.returncode == 0, v.stdout + v.stderr
