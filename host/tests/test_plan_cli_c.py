"""The C command-line planner build/host/parablend-plan: every refused input
gives one line on stderr that names the problem, a non-zero exit status, and
no output at all (stdout empty, no -o file left behind)."""
import subprocess

import pytest

from conftest import plan_binary

GOOD = "q1,q2,q3,q4\n0,0,0,0\n5,0,0,0\n"


def run(argv):
    return subprocess.run([plan_binary()] + argv, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL)


@pytest.mark.parametrize("text, words", [
    ("q1,q2,q3,q4\n0,0,0,0\n1,x,0,0\n", ["in.csv:3", "'x'"]),
    ("q1,q2,q3,q4\n0,0,0,0\n1,nan,0,0\n", ["in.csv:3", "'nan'"]),
    ("q1,q2,q3,q4\n0,0,0,0\n1,0,0\n", ["in.csv:3", "3 fields"]),
    ("q1,q2,q4\n0,0,0\n", ["missing column 'q3'"]),
    ("q1,q2,q3,q4,foo\n0,0,0,0,1\n", ["unknown column 'foo'"]),
    ("q1,q1,q3,q4\n0,0,0,0\n", ["'q1' appears twice"]),
    ("", ["empty file"]),
    ("q1,q2,q3,q4\n", ["no waypoints"]),
    ("q1,q2,q3,q4,speed\n0,0,0,0,\n1,0,0,0,-3\n", ["in.csv:3", "speed"]),
    ("q1,q2,q3,q4\n0,0,0,0\n1e6,0,0,0\n", ["in.csv:3", "out of range"]),
])
def test_bad_csv(tmp_path, text, words):
    path = tmp_path / "in.csv"
    path.write_text(text)
    out = tmp_path / "out.csv"
    p = run(["-o", str(out), str(path)])
    assert p.returncode == 1
    assert p.stdout == ""
    assert not out.exists() and not (tmp_path / "out.csv.part").exists()
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.mark.parametrize("argv, word", [
    (["--vmax", "abc"], "--vmax"),
    (["--vmax", "1,2"], "--vmax: expected 1 or 4 values"),
    (["--amax", "0"], "invalid limits"),
    (["--jmax", "-1"], "invalid limits"),
    (["--ratio", "1"], "invalid limits"),
    (["--rate", "12.5"], "--rate"),
    (["--rate", "10"], "invalid limits"),
    (["--bogus", "1"], "unknown option --bogus"),
    (["--starve-at", "0"], "--starve-at: not a waypoint row"),
    (["--stop-at", "1.5"], "--stop-at: not a whole number"),
    (["--stop-at", "5", "--quick-stop-at", "9"], "one stop at most"),
])
def test_bad_arguments(tmp_path, argv, word):
    path = tmp_path / "in.csv"
    path.write_text(GOOD)
    p = run(argv + [str(path)])
    assert p.returncode == 2
    assert p.stdout == ""
    assert word in p.stderr.splitlines()[0]


def test_missing_file(tmp_path):
    p = run([str(tmp_path / "nope.csv")])
    assert p.returncode == 1 and p.stdout == ""
    assert "cannot open" in p.stderr


def test_good_run_writes_every_tick(tmp_path):
    path = tmp_path / "in.csv"
    path.write_text(GOOD)
    out = tmp_path / "out.csv"
    p = run(["-o", str(out), str(path)])
    assert p.returncode == 0, p.stderr
    rows = out.read_text().splitlines()
    assert rows[0] == "t,q1,q2,q3,q4,v1,v2,v3,v4,a1,a2,a3,a4"
    # 5 deg rest to rest: 2 sqrt(5/18) = 1.05409 s -> 1055 ticks, plus t = 0
    assert len(rows) == 1 + 1056
    assert rows[1].startswith("0.000000000,0,0,0,0")
    assert rows[-1].split(",")[:2] == ["1.055000000", "5"]


def test_start_row_only(tmp_path):
    """Only the start: the output is the t = 0 row alone, like the reference."""
    path = tmp_path / "in.csv"
    path.write_text("q1,q2,q3,q4\n1,2,3,4\n")
    p = run([str(path)])
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[1:] == ["0.000000000,1,2,3,4,0,0,0,0,0,0,0,0"]
