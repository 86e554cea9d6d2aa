#!/usr/bin/env python3
"""The shortest complete parablend client (docs/client.md): python-can and
cantools only, every wire value from protocol/parablend.dbc.

    client.py WAYPOINTS.csv -o RECORDING.csv [-c vcan0] [--base 0x100]
              [--vmax 10] [--amax 20] [--rate 1000] [--timer] [--dbc PATH]

Configures the device, streams the waypoints under credits, runs them in
lockstep (one SYNC per tick, the next one after the tick's PROGRESS) or, with
--timer, on the device's own clock, and writes every tick as
t,q1..q4,v1..v4,a1..a4 (t = tick / rate from tick 1), which
`parablend verify RECORDING.csv WAYPOINTS.csv --vmax .. --amax .. --ratio 0.8
--rate ..` checks.
"""
import argparse
import csv
import random
import socket
import sys
import time
from pathlib import Path

import can
import cantools

p = argparse.ArgumentParser()
p.add_argument("waypoints")
p.add_argument("-o", "--output", required=True)
p.add_argument("-c", "--channel", default="vcan0")
p.add_argument("--base", type=lambda s: int(s, 0), default=0x100)
p.add_argument("--vmax", type=float, default=10.0)
p.add_argument("--amax", type=float, default=20.0)
p.add_argument("--rate", type=int, default=1000)
p.add_argument("--timer", action="store_true", help="the device's clock, not SYNC")
p.add_argument("--dbc", default=Path(__file__).resolve().parents[2] / "protocol" / "parablend.dbc")
a = p.parse_args()

db = cantools.database.load_file(a.dbc)
M = {m.name: m for m in db.messages}
SHIFT = a.base - M["CONTROL"].frame_id          # the DBC is written for base 0x100


def code(msg, sig, name):                       # a value table's number by name
    return {str(v): k for k, v in M[msg].get_signal_by_name(sig).choices.items()}[name]


ST = {n: code("STATUS", "State", n) for n in ("CONFIGURED", "READY", "RUNNING", "FINISHED")}
VERSION = int(db.dbc.attributes["ProtocolVersion"].value)
SESSION = random.randint(1, 65535)
bus = can.Bus(interface="socketcan", channel=a.channel,
              can_filters=[{"can_id": a.base, "can_mask": 0x7F0, "extended": False}])
if a.timer:   # 4,200 frames/s at 1 kHz: a backlog for the times we lack the CPU (docs/client.md)
    bus.socket.setsockopt(socket.SOL_SOCKET, getattr(socket, "SO_RCVBUFFORCE", 33), 16 << 20)


def send(name, **sig):
    bus.send(can.Message(arbitration_id=M[name].frame_id + SHIFT, is_extended_id=False,
                         data=M[name].encode(sig)))


status, progress, ticks, part = {}, {"Tick": 0}, [], []


def pump(timeout):
    """One frame of the device: setpoints recorded, STATUS/PROGRESS kept."""
    msg = bus.recv(timeout)
    if msg is None:
        return
    m = db.get_message_by_frame_id(msg.arbitration_id - SHIFT)
    if "DEVICE" not in m.senders:
        return
    sig = m.decode(msg.data, decode_choices=False)
    if m.name.startswith("SETPOINT"):
        part.append(sig)
        if len(part) == 4:
            ticks.append(part[:])
            part.clear()
    elif m.name == "STATUS":
        status.update(sig)
    elif m.name == "PROGRESS":
        progress.update(sig)
    elif m.name == "REJECT":
        sys.exit(f"device rejected a frame: {sig}")


def wait(pred, what, timeout=5.0):
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            sys.exit(f"no {what} from the device")
        pump(0.05)


rows = [[float(r[f"q{j}"]) for j in range(1, 5)] + [float(r.get("speed") or 0)]
        for r in csv.DictReader(open(a.waypoints))]
wait(lambda: "State" in status, "STATUS")
status.clear()
cfg = {"RATE_HZ": ("RateHz", a.rate), "TELEMETRY_EVERY": ("TelemetryEvery", 1)}
for j in range(1, 5):
    cfg[f"VMAX{j}"], cfg[f"AMAX{j}"] = (f"Vmax{j}", a.vmax), (f"Amax{j}", a.amax)
for item, (sig, value) in cfg.items():
    send("CONFIG", Item=code("CONFIG", "Item", item), **{sig: value})
send("CONFIG", Item=code("CONFIG", "Item", "COMMIT"), CommitVersion=VERSION, Session=SESSION)
wait(lambda: status.get("State") == ST["CONFIGURED"], "CONFIGURED after COMMIT")


def send_waypoint(seq):
    q1, q2, q3, q4, speed = rows[seq]
    send("WAYPOINT", Part=0, Seq=seq % 65536, Q1=q1, Q2=q2)
    send("WAYPOINT", Part=1, Seq=seq % 65536, Q3=q3, Q4=q4)
    send("WAYPOINT", Part=2, Seq=seq % 65536, Speed=speed)


send_waypoint(0)                                # the start point: no credit needed
wait(lambda: status.get("State") == ST["READY"] and status["LastSeq"] == 0, "READY")
sent, eos, started, synced, finished = 0, False, False, 0, None
while not (status.get("State") == ST["FINISHED"] and len(ticks) >= progress["Tick"] > 0):
    if status.get("State") == ST["FINISHED"]:
        finished = finished or time.monotonic()
        if time.monotonic() > finished + 1.0:   # the last frames are in by now: some were lost
            sys.exit(f"{progress['Tick'] - len(ticks)} of {progress['Tick']} ticks lost")
    in_flight = (sent - status["LastSeq"]) % 65536
    while sent + 1 < len(rows) and status["FreeSlots"] - in_flight > 0:
        sent += 1
        in_flight += 1
        send_waypoint(sent)
    if sent + 1 == len(rows) and not eos:
        send("CONTROL", Command=code("CONTROL", "Command", "END_STREAM"), ProtoVersion=VERSION,
             StartMode=0, Session=SESSION)
        eos = True
    if not started:
        send("CONTROL", Command=code("CONTROL", "Command", "START"), ProtoVersion=VERSION,
             StartMode=0 if a.timer else 1, Session=SESSION)
        started = True
        wait(lambda: status.get("State") in (ST["RUNNING"], ST["FINISHED"]), "RUNNING")
    # Lockstep: the next SYNC once the last tick's answer is in (its PROGRESS), no
    # waypoint is in flight and the ring is full or the stream's end acknowledged.
    if (not a.timer and status.get("State") == ST["RUNNING"] and progress["Tick"] == synced
            and in_flight == 0 and (status["FreeSlots"] == 0 or status["EndOfStream"])):
        send("SYNC", Session=SESSION)
        synced += 1
    pump(0.01)

with open(a.output, "w") as f:
    f.write("t," + ",".join(f"{x}{j}" for x in "qva" for j in range(1, 5)) + "\n")
    for n, tick in enumerate(ticks, start=1):
        values = [s[k] for k in ("Pos", "Vel", "Acc") for s in tick]
        f.write(f"{n / a.rate:.9g}," + ",".join(f"{v:.6f}" for v in values) + "\n")
bus.shutdown()
print(f"{a.output}: {len(ticks)} ticks")
