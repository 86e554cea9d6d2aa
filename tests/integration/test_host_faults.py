"""Host faults over vcan (issue: robustness): the host process killed in the
middle of a real-time run, and a stream that stalls. The device must come to
rest within the limits on the last waypoint it accepted, never jump, say why,
and take a new stream after a fault reset."""
import signal
import subprocess
import sys
import time

import can
import numpy as np

from conftest import OUT, ROOT, host
from parablend.can import proto
from parablend.can.link import STATE_CODES as S, Link
from parablend.can.recording import Recorder
from parablend.io.trajectory_csv import read_trajectory
from parablend.verify import checks

LIM = dict(vmax=10.0, amax=20.0, rate=1000)


def zigzag(n):
    """n + 1 waypoints, about 0.5 s apart: joint 1 turns every third one,
    joint 3 always moves on, so no two waypoints are alike."""
    q = [[0.0, 0.0, 0.0, 0.0]]
    for k in range(n):
        d = 2.0 if (k // 3) % 2 == 0 else -1.0
        q.append([q[-1][0] + d, q[-1][1] - d / 2, q[-1][2] + 0.25, 0.0])
    return np.array(q)


def write_wp(path, q):
    path.write_text("q1,q2,q3,q4\n" + "".join(",".join(f"{x:g}" for x in r) + "\n" for r in q))


def rest_index(q_end, wps):
    """Index of the waypoint the recording rests on (the last that matches)."""
    hits = [k for k in range(len(wps)) if np.abs(wps[k] - q_end).max() <= 1e-4]
    assert hits, f"the motion does not rest on a waypoint: {q_end}"
    return hits[-1]


def wait_past_waypoint_3(channel, h, keep=False):
    """Watches the bus until the device runs past waypoint 3 (the host
    process h streaming); fails with h's output if it never does."""
    bus = can.Bus(interface="socketcan", channel=channel)
    watch = Link(bus)
    try:
        watch.wait_for(lambda: h.poll() is not None or (
            watch.status.state == S["RUNNING"] and watch.status.reached_seq != 0xFFFF
            and watch.status.reached_seq >= 3), 60.0, "the motion past waypoint 3")
        assert h.poll() is None, f"the host exited early: {h.communicate()}"
    except BaseException:
        bus.shutdown()
        if h.poll() is None:
            h.kill()
        raise
    if not keep:
        bus.shutdown()
    return watch


def test_host_killed_mid_run_rests_on_the_last_accepted_waypoint(fw, channel, tmp_path):
    wps = zigzag(60)                              # ~30 s of motion, far more than the 32 slots
    wp = tmp_path / "zigzag.csv"
    write_wp(wp, wps)
    f = fw()                                      # real time, 1 kHz
    rec = tmp_path / "rec.csv"
    r = subprocess.Popen([sys.executable, "-m", "parablend", "record", "-o", str(rec), "-i",
                          "socketcan", "-c", channel, "--no-progress", "--timeout", "5"],
                         cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    h = subprocess.Popen([sys.executable, "-m", "parablend", "run", str(wp), "-o",
                          str(tmp_path / "run.csv"), "-i", "socketcan", "-c", channel,
                          "--no-progress", "--hb-timeout-ms", "300"],
                         cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    # Watch the bus until a few waypoints are done, then kill the host.
    wait_past_waypoint_3(channel, h)
    h.send_signal(signal.SIGKILL)                 # no STOP, no goodbye
    h.wait(10)
    t_kill = time.monotonic()
    _, rerr = r.communicate(timeout=120)
    # The recorder saw the device fault for the lost heartbeat, after coming to rest.
    assert r.returncode == 1, (rerr, h.stderr.read(), f.stop())
    assert "device faulted: HEARTBEAT_TIMEOUT" in rerr.strip().splitlines()[-1], rerr
    traj = read_trajectory(rec)
    m = rest_index(traj.q[-1], wps)
    assert 3 < m < 60, f"rests on waypoint {m}"   # not the stream's end: the host died first
    assert np.abs(traj.v[-1]).max() == 0 and np.abs(traj.a[-1]).max() == 0
    # Within the limits, no jump, every waypoint up to m in order (checks.py,
    # at wire tolerance: the recording is off the wire).
    viol, _ = checks.check(traj, wps[:m + 1], LIM["vmax"],
                           LIM["amax"], LIM["rate"], rtol=checks.WIRE_RTOL, pos_tol=1e-4,
                           resolution=checks.WIRE)
    assert viol == [], [checks.format_violation(x) for x in viol[:5]]
    (OUT / "host_killed.txt").write_text(
        f"killed past waypoint 3; rested on waypoint {m} of 60 at t = {traj.t[-1]:.3f} s "
        f"({time.monotonic() - t_kill:.1f} s after the kill, incl. the recorder's exit)\n{rerr}")
    # After a fault reset, a new stream from where the arm is works.
    wp2 = tmp_path / "back.csv"
    write_wp(wp2, np.array([wps[m], wps[0]]))
    p = host("run", wp2, "-o", tmp_path / "back_rec.csv", "-i", "socketcan", "-c", channel,
             "--no-progress")
    assert p.returncode == 1
    assert p.stderr.strip() == ("parablend run: device is FAULTED (HEARTBEAT_TIMEOUT); "
                                "pass --reset to send FAULT_RESET first")
    p = host("run", wp2, "-o", tmp_path / "back_rec.csv", "-i", "socketcan", "-c", channel,
             "--no-progress", "--reset")
    assert p.returncode == 0, p.stderr
    assert "state FINISHED" in f.stop()


def test_stalled_stream_rests_and_resumes(fw, channel):
    """Lockstep, host alive: the waypoints stop coming after the fifth. The
    device rests on the fifth (Starved), holds it while more SYNCs come, and
    moves on when the stream resumes."""
    fw("--lockstep")
    bus = can.Bus(interface="socketcan", channel=channel)
    try:
        link = Link(bus)
        rec = Recorder(rate_hz=1000, start_q=(0, 0, 0, 0))
        link.setpoint_sink = rec
        link.wait_for(lambda: link.status.seen, 5, "STATUS")
        for cid, data in proto.config_frames(vmax=10, amax=20):
            link.send_raw(cid, data)
        link.wait_for(lambda: link.status.state == S["CONFIGURED"], 2, "CONFIGURED")
        wps = zigzag(9)

        def send_wp(k):
            for cid, data in proto.waypoint_frames(k, wps[k]):
                link.send_raw(cid, data)

        for k in range(6):                        # start + 5
            send_wp(k)
        link.wait_for(lambda: link.status.last_seq == 5, 2, "waypoints 1..5")
        link.control("START", 1)
        link.wait_for(lambda: link.status.state == S["RUNNING"], 2, "RUNNING")

        def tick():
            n = rec.ticks
            link.sync()
            link.wait_for(lambda: rec.ticks > n and link.status.tick > n, 2, "a tick")

        while link.status.reached_seq != 5:
            tick()
        for _ in range(300):                      # stalled: holds waypoint 5
            tick()
        assert link.status.starved == 1 and link.status.state == S["RUNNING"]
        held = rec.ticks
        for k in range(6, 10):                    # the stream resumes
            send_wp(k)
        link.control("END_STREAM")
        link.wait_for(lambda: link.status.last_seq == 9 and link.status.end_of_stream, 2, "the rest")
        while link.status.state != S["FINISHED"]:
            tick()
        assert not link.rejects, link.rejects
        _, q, v, a, sat = rec.arrays()
        assert sat == []
        # Held still on waypoint 5 through the stall: no creep, no jump.
        hold = q[held - 290:held + 1]
        assert np.abs(hold - wps[5]).max() <= 1e-4
        assert np.abs(v[held - 290:held + 1]).max() == 0
        # The whole motion: limits, continuity, every waypoint in order.
        assert np.abs(q[-1] - wps[9]).max() <= 1e-4
        assert np.abs(v).max() <= 10 * (1 + 1e-5) + 1.5e-3
        assert np.abs(a).max() <= 20 * (1 + 1e-5) + 1.5e-2
        assert np.abs(np.diff(q, axis=0)).max() <= 10 / 1000 * (1 + 1e-5) + 2e-4
        assert np.abs(np.diff(a, axis=0)).max() < 10
    finally:
        bus.shutdown()


def test_ctrl_c_stops_gently_and_keeps_the_recording(fw, channel, tmp_path):
    """Ctrl-C on parablend run: a controlled stop (STOP), the recording of the
    motion down to rest is kept, exit status 130, the device FINISHED."""
    wps = zigzag(60)
    wp = tmp_path / "zigzag.csv"
    write_wp(wp, wps)
    f = fw()
    rec = tmp_path / "rec.csv"
    h = subprocess.Popen([sys.executable, "-m", "parablend", "run", str(wp), "-o", str(rec),
                          "-i", "socketcan", "-c", channel, "--no-progress"],
                         cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    watch = wait_past_waypoint_3(channel, h, keep=True)
    try:
        h.send_signal(signal.SIGINT)
        # Frames are read in order, so on the first STOPPING STATUS the last
        # PROGRESS read says which waypoint the device had reached then.
        watch.wait_for(lambda: watch.status.state in (S["STOPPING"], S["FINISHED"]), 60.0,
                       "STOPPING")
        reached_at_stop = watch.status.reached_seq
        _, err = h.communicate(timeout=120)
        watch.wait_for(lambda: watch.status.state == S["FINISHED"], 5.0, "FINISHED")
    finally:
        watch.bus.shutdown()
    assert h.returncode == 130, err
    assert "interrupted: controlled stop" in err
    traj = read_trajectory(rec)
    assert np.abs(traj.v[-1]).max() == 0 and np.abs(traj.a[-1]).max() == 0, err
    m = rest_index(traj.q[-1], wps)
    # It rests at the end of the segment running or of the next one: the
    # waypoints queued after those are dropped.
    assert 3 <= reached_at_stop <= m <= reached_at_stop + 2 < 60, (m, reached_at_stop)
    viol, _ = checks.check(traj, wps[:m + 1], LIM["vmax"],
                           LIM["amax"], LIM["rate"], rtol=checks.WIRE_RTOL, pos_tol=1e-4,
                           resolution=checks.WIRE)
    assert viol == [], [checks.format_violation(x) for x in viol[:5]]
    f.stop()
