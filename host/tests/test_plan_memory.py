"""The reference planner streams (issue 14, item 15): ``parablend plan`` on a
long file holds the waypoints, not the ticks. It used to read every line,
keep every segment plan and every tick (a million rows: 15.7 GB, then
MemoryError).

Peak memory is asserted (a generous bound), never time (make bench is for
speed). Measured on the 2-core development machine: this file peaks at
51 MB, 771 MB the old way. (The C tool shows 12 MB here: a forked child
starts from the wrapper's own peak; GNU time gives it 1.8 MB on 1,000,000
rows.)"""
import os
import subprocess
import sys

from test_cli_inputs import ROOT, tool

ROWS = 200_000
BOUND_KB = 300 * 1024

# The planner runs as the only child of a small wrapper, so that
# RUSAGE_CHILDREN's ru_maxrss (kB on Linux) is the planner's own peak.
WRAPPER = """
import resource, subprocess, sys
rc = subprocess.run(sys.argv[1:], stdin=subprocess.DEVNULL).returncode
print(rc, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def write_long_file(path):
    """200,000 waypoints: mostly holds (one tick each, so the planner's
    work stays small), every 200th a 1 deg move of 472 ticks: ~670,000 ticks."""
    with open(path, "w") as f:
        f.write("q1,q2,q3,q4\n")
        for k in range(ROWS):
            x = 1 if (k // 200) % 2 else 0
            f.write(f"{x},0,{-x},1.5\n")


def peak_kb(argv):
    p = subprocess.run([sys.executable, "-c", WRAPPER] + argv, capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT / "host")))
    rc, kb = map(int, p.stdout.split())
    assert rc == 0, p.stderr
    return kb


def count_lines(path):
    n = 0
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            n += chunk.count(b"\n")
    return n


def test_reference_on_200000_rows_in_bounded_memory(tmp_path):
    src = tmp_path / "long.csv"
    write_long_file(src)
    out = tmp_path / "ref.csv"
    kb = peak_kb(tool("reference") + ["-o", str(out), str(src)])
    assert kb < BOUND_KB, f"peak RSS {kb} kB"
    n_ref = count_lines(out)
    out.unlink()
    # the same ticks as the C tool (which streams too)
    c_out = tmp_path / "c.csv"
    assert peak_kb(tool("c") + ["-o", str(c_out), str(src)]) < BOUND_KB
    assert count_lines(c_out) == n_ref > ROWS + 1000 * 400
