"""What a user sees when something is wrong: one line, a distinct exit
status, nothing half-written. And a capture by can-utils' candump, a client
no one here wrote, that `cantools decode` reads with the DBC."""
import signal
import subprocess
import time

from conftest import ROOT, VECTORS, host
from test_run import load_csv

DBC = ROOT / "protocol" / "parablend.dbc"


def one_line(p):
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    return lines[0]


def test_missing_interface(tmp_path):
    p = host("run", VECTORS / "tiny.csv", "-o", tmp_path / "r.csv", "-i", "socketcan",
             "-c", "nosuchcan0")
    assert p.returncode == 3
    assert "nosuchcan0: no such CAN interface" in one_line(p)
    assert not (tmp_path / "r.csv").exists()


def test_silent_device(channel, tmp_path):
    t0 = time.monotonic()
    p = host("run", VECTORS / "tiny.csv", "-o", tmp_path / "r.csv", "-i", "socketcan",
             "-c", channel, "--timeout", "1")
    assert p.returncode == 4
    assert "device silent" in one_line(p)
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "r.csv").exists()


def test_waypoint_outside_the_limits_is_refused_before_anything_is_sent(channel, tmp_path):
    wp = tmp_path / "wp.csv"
    wp.write_text("q1,q2,q3,q4\n0,0,0,0\n0,0,100,0\n")
    p = host("run", wp, "-o", tmp_path / "r.csv", "-i", "socketcan", "-c", channel,
             "--qmax", "90")
    assert p.returncode == 1
    assert "q3 = 100 outside [-180, 90]; nothing sent" in one_line(p)


def test_rejected_waypoint(fw, channel, tmp_path):
    """A second stream that starts where the joints are not: the tool asks
    the device where it holds them (REPORT) and says so, naming both, before
    it sends the start point the device would refuse (START_MISMATCH)."""
    fw("--lockstep")
    ok = host("run", VECTORS / "tiny.csv", "-o", tmp_path / "a.csv", "--lockstep",
              "-i", "socketcan", "-c", channel, "--no-progress")
    assert ok.returncode == 0, ok.stderr
    p = host("run", VECTORS / "tiny.csv", "-o", tmp_path / "b.csv", "--lockstep",
             "-i", "socketcan", "-c", channel, "--no-progress")
    assert p.returncode == 1
    assert "the device holds the joints at (0.0010, 0.0000, 0.0000, 0.0000) but" in one_line(p), p.stderr


def test_candump_capture_decodes_with_cantools(fw, channel, tmp_path):
    fw("--lockstep")
    log = tmp_path / "candump.log"
    with open(log, "w") as f:
        # -r: without a large receive buffer candump drops frames whenever it
        # does not get the CPU for a while (seen under load: 738 of 1,055
        # setpoints); the host tool's own receive path grows its buffer too.
        dump = subprocess.Popen(["candump", "-L", "-r", str(16 << 20), channel],
                                stdout=f, stderr=subprocess.PIPE)
        time.sleep(0.5)
        p = host("run", VECTORS / "r2r_5deg.csv", "-o", tmp_path / "r.csv", "--lockstep",
                 "-i", "socketcan", "-c", channel, "--no-progress", "--log", tmp_path / "own.log")
        # candump drops what it has not read when it is stopped: wait until
        # its file stops growing first.
        size, end = -1, time.monotonic() + 20
        while time.monotonic() < end and log.stat().st_size != size:
            size = log.stat().st_size
            time.sleep(0.5)
        dump.send_signal(signal.SIGINT)
        dump.wait(10)
    assert p.returncode == 0, p.stderr
    ticks = load_csv(tmp_path / "r.csv").shape[0] - 1
    for capture in (log, tmp_path / "own.log"):
        d = subprocess.run([str(ROOT / ".venv" / "bin" / "cantools"), "decode", "--single-line",
                            str(DBC)], stdin=open(capture), capture_output=True, text=True)
        assert d.returncode == 0, d.stderr
        out = d.stdout.splitlines()
        for j in range(1, 5):
            assert sum(f"SETPOINT_J{j}(" in line for line in out) == ticks, capture
        assert sum("SYNC(" in line for line in out) == ticks
        assert any("STATUS(" in line and "State: FINISHED" in line for line in out)
        assert sum("WAYPOINT(" in line for line in out) == 3 * 2
