"""Issue 15: `parablend status` reads a device (state, held position,
configuration, counters, version) in one screen, and a host tool restarted
after a stream starts from where the device holds the arm instead of being
refused START_MISMATCH (app.h C18, session.py rule 8)."""
import re
import time

from conftest import VECTORS, host
from test_run import assert_same_trajectory, load_csv, plan_c


def test_status_of_a_device_before_and_after_a_run(fw, channel, tmp_path):
    fw("--lockstep")
    p = host("status", "-i", "socketcan", "-c", channel)
    assert p.returncode == 0, p.stderr
    assert "state    IDLE, fault NONE" in p.stdout, p.stdout
    assert "protocol version 2" in p.stdout
    assert "held     no position yet" in p.stdout
    assert "not committed (defaults): rate 1000 Hz, ratio 0.8 (binary32), min ramp 4 ticks" in p.stdout
    run = host("run", VECTORS / "r2r_5deg.csv", "-o", tmp_path / "r.csv", "--lockstep", "--vmax", "12,10,10,10",
               "--hb-timeout-ms", "500", "-i", "socketcan", "-c", channel, "--no-progress")
    assert run.returncode == 0, run.stderr
    last = load_csv(tmp_path / "r.csv")[-1, 1:5]
    p = host("status", "-i", "socketcan", "-c", channel)
    assert p.returncode == 0, p.stderr
    assert "state    FINISHED, fault NONE" in p.stdout, p.stdout
    held = re.search(r"held     \(([^)]*)\) deg", p.stdout)
    assert held, p.stdout
    assert [float(x) for x in held.group(1).split(",")] == [round(float(x), 4) for x in last]
    assert "committed: rate 1000 Hz" in p.stdout and "heartbeat timeout 500 ms" in p.stdout
    rows = [l.split() for l in p.stdout.splitlines() if re.match(r"\s+[1-4] ", l)]
    assert [float(r[1]) for r in rows] == [12, 10, 10, 10], p.stdout
    assert re.search(r"counters rejects \d+ \(mod 256\), late ticks 0, RX overflows 0, saturated ticks 0, "
                     r"deadline misses 0", p.stdout), p.stdout


def test_status_without_a_device_exits_silent_within_a_second(channel):
    t0 = time.monotonic()
    p = host("status", "-i", "socketcan", "-c", channel)
    assert p.returncode == 4, (p.stdout, p.stderr)   # EXIT_SILENT
    assert "device silent: no REPORT from the device within 1 s" in p.stderr
    assert time.monotonic() - t0 < 15   # the interpreter's start under UML, and the one second


def test_a_restarted_host_starts_from_the_held_position(fw, channel, tmp_path):
    fw("--lockstep")
    there = tmp_path / "there.csv"
    there.write_text("q1,q2,q3,q4\n0,0,0,0\n2,1,0,-1\n")
    ok = host("run", there, "-o", tmp_path / "a.csv", "--lockstep", "-i", "socketcan", "-c", channel,
              "--no-progress")
    assert ok.returncode == 0, ok.stderr
    # The same file again: its start (0, 0, 0, 0) is not where the arm is.
    p = host("run", there, "-o", tmp_path / "b.csv", "--lockstep", "-i", "socketcan", "-c", channel,
             "--no-progress")
    assert p.returncode == 1, p.stderr
    assert p.stderr.strip() == (
        f"parablend run: the device holds the joints at (2.0000, 1.0000, 0.0000, -1.0000) but {there} "
        "start at (0.0000, 0.0000, 0.0000, 0.0000); pass --from-held to move from there to the first "
        "waypoint, or start the file where the arm is"), p.stderr
    assert not (tmp_path / "b.csv").exists()
    # A file that starts where the arm is (to the LSB) is taken as it is.
    back = tmp_path / "back.csv"
    back.write_text("q1,q2,q3,q4\n2.00004,1,0,-1\n0,0,0,0\n")
    p = host("run", back, "-o", tmp_path / "c.csv", "--lockstep", "-i", "socketcan", "-c", channel,
             "--no-progress")
    assert p.returncode == 0, p.stderr
    # --from-held: a move from the held position (0, 0, 0, 0) to the file's start first.
    p = host("run", there, "-o", tmp_path / "d.csv", "--lockstep", "--from-held", "-i", "socketcan",
             "-c", channel, "--no-progress")
    assert p.returncode == 0, p.stderr
    assert "the device holds the joints at (0.0000, 0.0000, 0.0000, 0.0000)" not in p.stderr
    p2 = host("run", there, "-o", tmp_path / "e.csv", "--lockstep", "--from-held", "-i", "socketcan",
              "-c", channel, "--no-progress")
    assert p2.returncode == 0, p2.stderr
    assert "the device holds the joints at (2.0000, 1.0000, 0.0000, -1.0000): the stream starts there" \
        in p2.stderr
    with_held = tmp_path / "with_held.csv"
    with_held.write_text("q1,q2,q3,q4\n2,1,0,-1\n0,0,0,0\n2,1,0,-1\n")
    assert_same_trajectory(load_csv(tmp_path / "e.csv"), load_csv(plan_c(with_held)))
    v = host("verify", tmp_path / "e.csv", with_held, "--vmax", "10", "--amax", "20", "--ratio", "0.8",
             "--rate", "1000")
    assert v.returncode == 0, v.stdout + v.stderr
