"""parablend run over vcan: the recording off the wire is the planner's
trajectory, tick for tick, within the protocol's resolution."""
import re
import time

import numpy as np

from conftest import OUT, VECTORS, host, plan_c
from parablend.io.trajectory_csv import read_trajectory

# The protocol's promise (docs/protocol.md section 4): a recording verifies
# to 1e-4 deg, 1e-3 deg/s and 1e-2 deg/s^2.
TOL_Q, TOL_V, TOL_A = 1e-4, 1e-3, 1e-2


def load_csv(text_or_path):
    """A per-tick CSV (a path, or the planner's output text) of 4 joints as
    one array of rows t,q1..q4,v1..v4,a1..a4 (parablend.io's reader)."""
    traj = read_trajectory(text_or_path.encode() if isinstance(text_or_path, str) else text_or_path)
    assert traj.q.shape[1] == 4
    return np.column_stack([traj.t, traj.q, traj.v, traj.a])


def assert_same_trajectory(rec, ref):
    assert rec.shape == ref.shape, f"{rec.shape[0]} recorded rows, the planner has {ref.shape[0]}"
    assert np.array_equal(rec[:, 0], ref[:, 0]), "the tick times differ"
    d = np.abs(rec - ref)
    assert d[:, 1:5].max() <= TOL_Q, d[:, 1:5].max()
    assert d[:, 5:9].max() <= TOL_V, d[:, 5:9].max()
    assert d[:, 9:13].max() <= TOL_A, d[:, 9:13].max()
    return d


def summary_numbers(stderr):
    """The counters of the run's summary line."""
    out = {}
    for key, pat in (("ticks", r"(\d+) ticks"), ("late", r"LateTicks (\d+)"),
                     ("rejects", r"rejects (\d+)"), ("overflows", r"RX overflows (\d+)"),
                     ("misses", r"deadline misses (\d+)"), ("worst_us", r"latency (\d+) us")):
        m = re.search(pat, stderr)
        if m:
            out[key] = int(m.group(1))
    return out


def test_lockstep_paper_case_equals_the_planner_cli(fw, channel, tmp_path):
    f = fw("--lockstep")
    rec = tmp_path / "paper.csv"
    p = host("run", VECTORS / "paper_formula2.csv", "-o", rec, "--lockstep", "-i", "socketcan",
             "-c", channel, "--no-progress")
    assert p.returncode == 0, p.stderr
    d = assert_same_trajectory(load_csv(rec), load_csv(plan_c(VECTORS / "paper_formula2.csv")))
    n = summary_numbers(p.stderr)
    assert n["ticks"] == 7610 and n["rejects"] == 0 and n["overflows"] == 0
    (OUT / "lockstep_paper.txt").write_text(
        f"max |dq| {d[:, 1:5].max():.3g} deg, |dv| {d[:, 5:9].max():.3g} deg/s, "
        f"|da| {d[:, 9:13].max():.3g} deg/s^2\n{p.stderr}")
    assert "state FINISHED" in f.stop()


def test_stream_of_10000_waypoints_through_the_16_slot_ring(fw, channel, tmp_path):
    """10,000 segments of 2-3 ticks at 50 Hz (1-tick ramps, the shortest the
    device takes since issue 15 refuses MinRampTicks 0), so nearly every other
    tick frees a slot and the host must refill it before the next SYNC:
    the hardest case for the credits. Nothing may be dropped or repeated: the
    recording must be the planner's, which passes every waypoint once, in
    order, on its own tick."""
    rng = np.random.default_rng(7)
    n = 10000
    start = np.array([-150.0, 100.0, -120.0, -70.0])
    steps = rng.uniform(0.5, 1.0, size=(n, 4)) * np.array([0.03, -0.02, 0.025, 0.015])
    q = np.vstack([start, start + np.cumsum(steps, axis=0)])
    # The device plans with the positions as its float codec decodes them
    # (raw * 0.0001f in single precision); segments this short make the plan
    # sensitive to the last bit, so the planner CLI gets exactly those values.
    raw = np.round(q / 1e-4)
    q = (raw.astype(np.float32) * np.float32(1e-4)).astype(np.float64)
    wp = tmp_path / "wp10k.csv"
    wp.write_text("q1,q2,q3,q4\n" + "".join(",".join(f"{x:.17g}" for x in r) + "\n" for r in q))
    lim = ["--rate", "50", "--vmax", "60", "--amax", "600", "--ratio", "0", "--min-ramp-ticks", "1"]
    fw("--lockstep")
    rec = tmp_path / "rec10k.csv"
    p = host("run", wp, "-o", rec, "--lockstep", "-i", "socketcan", "-c", channel,
             "--no-progress", *lim)
    assert p.returncode == 0, p.stderr
    got = load_csv(rec)
    assert_same_trajectory(got, load_csv(plan_c(wp, *lim)))
    # Independently of the planner: each waypoint is met, in order, once.
    qw = q
    k = 0
    for row in got[:, 1:5]:
        if k + 1 < len(qw) and np.abs(row - qw[k + 1]).max() <= TOL_Q:
            k += 1
    assert k == n, f"only {k} of {n} waypoints reached in order"
    nums = summary_numbers(p.stderr)
    assert nums["rejects"] == 0 and nums["overflows"] == 0, p.stderr


def test_stream_and_record_in_two_processes(fw, channel, tmp_path):
    """parablend record (started first) learns the start point and the rate
    from the host frames on the bus and records what parablend stream
    streams: the same CSV as parablend run."""
    import subprocess
    import sys

    from conftest import ROOT

    fw("--lockstep")
    rec = tmp_path / "rec.csv"
    r = subprocess.Popen([sys.executable, "-m", "parablend", "record", "-o", str(rec),
                          "-i", "socketcan", "-c", channel, "--no-progress", "--wait", "60"],
                         cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    import time
    time.sleep(1.0)
    s = host("stream", VECTORS / "fig5.csv", "--lockstep", "-i", "socketcan", "-c", channel,
             "--no-progress")
    out, err = r.communicate(timeout=120)
    assert s.returncode == 0, s.stderr
    assert r.returncode == 0, err
    assert_same_trajectory(load_csv(rec), load_csv(plan_c(VECTORS / "fig5.csv")))


def test_seq_wraps_in_a_66000_waypoint_lockstep_stream(fw, channel):
    """Issue 14 item 5 over vcan: Seq wraps (waypoint 65,536 is Seq 0), the
    real firmware takes 66,000 waypoints in one stream, none refused, each
    reached once. A bare client (a raw CAN socket, as bench_can's) keeps it
    short: segments of 2-3 ticks at 50 Hz (1-tick ramps), lockstep, the next SYNC after the
    PROGRESS that ends each answer, waypoints on credits. (The wrap with
    100,000 waypoints and every tick checked: test_app.c.)"""
    import socket
    import struct

    from parablend.can import proto

    n = 66000
    frame = struct.Struct("=IB3x8s")
    fw("--lockstep")
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((channel,))
    s.settimeout(5.0)
    session = 0x66A5

    def send(cid, data):
        s.send(frame.pack(cid, len(data), bytes(data).ljust(8, b"\0")))

    st = {"state": -1, "eos": 0, "free": 0, "last": 0xFFFF, "tick": 0, "reached": 0,
          "rseq": 0, "rejects": 0, "sp": b""}
    ids = {name: proto.frame_id(name) for name in ("STATUS", "PROGRESS", "REJECT", "SETPOINT_J1")}

    def read_until(pred):
        while not pred():
            cid, dlc, data = frame.unpack(s.recv(16))
            if cid == ids["STATUS"]:
                st.update(state=data[1] & 15, eos=(data[1] >> 5) & 1, free=data[2],
                          last=data[3] | data[4] << 8)
            elif cid == ids["PROGRESS"]:
                rseq = data[4] | data[5] << 8
                if st["state"] in (2, 3, 4, 5):
                    st["reached"] += (rseq - st["rseq"]) & 0xFFFF
                st.update(tick=int.from_bytes(data[:4], "little"), rseq=rseq)
            elif cid == ids["REJECT"]:
                st["rejects"] += 1
                raise AssertionError(f"REJECT {data.hex()} after {sent} waypoints sent")
            elif cid == ids["SETPOINT_J1"]:
                st["sp"] = data

    sent = 0
    for cid, data in proto.config_frames(vmax=60, amax=600, ratio=0.0, rate_hz=50,
                                         min_ramp_ticks=1, session=session):
        send(cid, data)
    read_until(lambda: st["state"] == 1)
    q = [0.0, 0.0, 0.0, 0.0]

    def next_waypoint():
        nonlocal sent
        sent += 1
        q[0] += 0.05 if ((sent - 1) // 1000) % 2 == 0 else -0.05   # a zig-zag of joint 1
        q[1] = (sent % 7) * 1e-4
        for cid, data in proto.waypoint_frames(sent & 0xFFFF, q):
            send(cid, data)

    for cid, data in proto.waypoint_frames(0, q):
        send(cid, data)
    read_until(lambda: st["state"] == 2)
    st["rseq"] = 0
    ctl = {"ProtoVersion": proto.PROTO_VERSION, "Session": session, "StartMode": 1}
    sync_id, sync = proto.encode("SYNC", {"Session": session})
    started = False
    t0 = time.monotonic()
    while st["state"] != 5:
        while sent < n and st["free"] - ((sent - st["last"]) & 0xFFFF) > 0:
            next_waypoint()
            read_until(lambda: st["last"] == sent & 0xFFFF)
        if sent == n and not st["eos"]:
            send(*proto.encode("CONTROL", dict(ctl, Command=2)))
            read_until(lambda: st["eos"] == 1)
        if not started:
            send(*proto.encode("CONTROL", dict(ctl, Command=1)))
            read_until(lambda: st["state"] == 3)
            started = True
        tick = st["tick"]
        send(sync_id, sync)
        read_until(lambda: st["tick"] > tick)
    wall = time.monotonic() - t0
    s.close()
    assert st["rejects"] == 0 and st["last"] == n & 0xFFFF
    assert st["reached"] == n, st
    pos = proto.decode(ids["SETPOINT_J1"], st["sp"])[1]["Pos"]
    assert abs(pos - q[0]) <= 1e-4
    (OUT / "seq_wrap.txt").write_text(f"{n} waypoints in one lockstep stream over vcan, "
                                      f"{st['tick']} ticks, {wall:.1f} s\n")
