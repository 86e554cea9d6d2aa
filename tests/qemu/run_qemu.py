#!/usr/bin/env python3
"""Run the QEMU test images of tests/qemu and check or bench them.

    run_qemu.py check --plan build/host/parablend-plan --image NAME:MACHINE:ELF ...
    run_qemu.py bench --image NAME:MACHINE:ELF ... [--out build/bench]
    run_qemu.py rt --plan-float build/host-float/parablend-plan --image rt:mps2-an386:ELF

rt (make check-rt, issue 13): see rt() and tests/qemu/rt_main.c.

check (make check-qemu): every image (tests/qemu/main.c: the float core built
for its target) plans every case of tests/vectors/cases.csv under
qemu-system-arm (and those of tests/qemu/cases.csv: long streams through the
ring) and prints its setpoints through semihosting; the same cases
are planned by the host double build (parablend-plan, same waypoint files,
same limits), and for every case:

  * the same number of ticks, tick for tick (0, 1, ..., n);
  * the waypoints reached on the same ticks: the image marks the ticks where
    a segment ended (pb_free_slots() went up), the host's are the ticks where
    its setpoint is the waypoint itself (exact in double, planner.h R3);
  * every position, velocity and acceleration within the float tolerance,
    derived per case from the float core's own slack (pb_config.h, float
    branch) and the host trajectory (max over its ticks and joints: q_max,
    v_pk, a_pk and the jerk J, from tick differences):

        dT = PB_TICK_REL * T_seg       T_seg: the case's longest segment
        dv = sqrt(dT * v_pk * a_pk)
        tol_q = SAFETY * (v_pk dT + dv T_seg / 2 + PB_EPS q_max)
        tol_v = SAFETY * (a_pk dT + dv + PB_EPS v_pk)
        tol_a = SAFETY * (J dT + a_pk dv / v_pk + PB_EPS a_pk)

    Why: both builds fit every segment to the same whole number of ticks
    (checked above), so they differ only inside a segment. The float core's
    durations may be off by PB_TICK_REL relative (the slack its tick rounding
    allows for, planner.h R3): the profile pieces move in time by up to dT,
    which moves each value by its rate of change times dT (v dT, a dT, J dT).
    Each joint's speed is solved so that its duration is n ticks; where the
    duration is least sensitive to the speed, at the time-optimal profile
    with no cruise (T(v) = s/v + v/a has T' = 0 at v^2 = s a, T'' = 2 s/v^3),
    a duration error dT moves the speed by up to sqrt(2 dT / T'') =
    sqrt(dT v a) = dv (the same holds for a speed at a waypoint, solved by
    the same kind of fit); the transitions then last v/a longer or shorter,
    so the acceleration changes by a dv / v; the position, fixed at both ends
    of the segment, by up to dv over half of it. Every value also carries
    PB_EPS relative (the tolerance of the float core's feasibility
    comparisons). SAFETY = 2. The bound is for the worst conditioning; the
    differences measured are far smaller (the report prints both). For
    scale: tests/unit/pb_testutil.c accepts the float build's waypoint hits
    within 1e-3 deg and its limits within 1e-5 relative.

  * with --plan-float (the host float build of parablend-plan), whether the
    image's setpoints are bit for bit those of the host float build, for
    information: IEEE single arithmetic gives the same results with the FPU,
    in software and on x86-64 (no FMA contraction under -std=c99; the core's
    libm calls, sqrtf and ceilf, are correctly rounded everywhere), so a
    difference there is worth a look, but a core that used e.g. sinf could
    differ legitimately (newlib's libm is not glibc's).

bench (make bench): runs each image with -icount shift=0 (one guest
instruction per virtual nanosecond) and the argument "bench"; the image
counts the MPS2 FPGAIO 25 MHz counter around the planner calls (one count per
40 instructions, checked against a loop of known length). Prints, for the
paper benchmark, the mean instructions per pb_step() = pb_service() +
pb_tick() (the single-context loop counted once around pb_step and once
around a 2-instruction stub, the difference plus 2: pb_step's own, as
callgrind counts a function on the host), per pb_push(), and the planning
per waypoint: since issue 13 pb_push plans only the next segment and
pb_service() the rest (planner.h T2), so that is pb_push + pb_end_stream +
the pb_service calls that plan (each timed on its own, +-1 count each), over
the waypoints; the largest single pb_tick (the tick context alone),
pb_push and pb_service over all cases (+-1 count); for the Cortex-M4F image
the share of a 1 kHz period at 168 MHz, one instruction per cycle; the
deepest stack below the bench loop; and the image's flash and RAM
(arm-none-eabi-size, the core's share from the map).
Raw image output: OUT/qemu-NAME.txt.

check reads the waypoint files and the host planner's output with the
host package's readers (parablend.io: one reader per format), so it runs
with the .venv's python (make check-qemu); bench needs the standard library
only.
"""
import argparse
import csv
import math
import os
import re
import struct
import subprocess
import sys
import time

SAFETY = 2.0
STUB_INSTRUCTIONS = 2  # pbq_stub_tick (startup.S): movs, bx
QEMU_TIMEOUT_S = 300


def die(msg):
    sys.exit("qemu: " + msg)


def parse_image(spec):
    parts = spec.split(":")
    if len(parts) != 3:
        die("--image wants NAME:MACHINE:ELF, got %r" % spec)
    return parts


def qemu_cmd(qemu, machine, elf, bench):
    semi = "enable=on,target=native"
    cmd = [qemu, "-M", machine, "-nographic", "-monitor", "none", "-serial", "none"]
    if bench:
        semi += ",arg=pbq,arg=bench"
        cmd += ["-icount", "shift=0"]
    return cmd + ["-semihosting-config", semi, "-kernel", elf]


def start_qemu(qemu, machine, elf, bench):
    if not os.path.isfile(elf):
        die("%s not built (make qemu-images)" % elf)
    return subprocess.Popen(qemu_cmd(qemu, machine, elf, bench), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)


def finish_qemu(name, proc):
    try:
        out, err = proc.communicate(timeout=QEMU_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        die("%s: no exit within %d s" % (name, QEMU_TIMEOUT_S))
    errors = [l for l in out.splitlines() if l.startswith(("error,", "pbq:"))]
    if proc.returncode != 0 or errors:
        sys.stderr.write(err + "\n".join(errors[:20] + out.splitlines()[-5:]) + "\n")
        die("%s: the image failed (exit status %d)" % (name, proc.returncode))
    return out


def read_pb_config():
    """PB_EPS and PB_TICK_REL of the float build, from pb_config.h."""
    path = os.path.join("firmware", "include", "parablend", "pb_config.h")
    with open(path, encoding="utf-8") as f:
        text = f.read()
    m = re.search(r"#ifdef PB_REAL_FLOAT(.*?)#else", text, re.S)
    if not m:
        die("%s: no PB_REAL_FLOAT branch" % path)
    vals = {}
    for key in ("PB_EPS", "PB_TICK_REL"):
        k = re.search(r"#define %s PB_R\(([^)]*)\)" % key, m.group(1))
        if not k:
            die("%s: no float %s" % (path, key))
        vals[key] = float(k.group(1))
    return vals


def read_cases(paths):
    """Every row of every cases file, with "dir": where its waypoint files are."""
    out = []
    for path in paths:
        with open(path, newline="", encoding="utf-8") as f:
            for row in csv.DictReader(f):
                row["dir"] = os.path.dirname(path)
                out.append(row)
    return out


def read_waypoints(path):
    """The waypoints' q rows as lists of floats (docs/csv.md)."""
    from parablend.io.waypoint_csv import read_waypoint_lists
    return read_waypoint_lists(path)[0]


def host_plan(plan, vec_dir, case):
    lim = lambda s: s.replace(";", ",")
    cmd = [plan, "--vmax", lim(case["vmax"]), "--amax", lim(case["amax"]),
           "--jmax", lim(case["jmax"]), "--ratio", case["ratio"], "--rate", case["rate"],
           os.path.join(vec_dir, case["file"])]
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        die("host: %s: %s" % (" ".join(cmd), proc.stderr.strip()))
    from parablend.io.trajectory_csv import read_trajectory
    traj = read_trajectory(proc.stdout.encode(), " ".join(cmd))
    rows = [q + v + a for q, v, a in zip(traj.q.tolist(), traj.v.tolist(), traj.a.tolist())]
    return [int(round(t * int(case["rate"]))) for t in traj.t.tolist()], rows


def parse_plan_output(out):
    """{case: (ticks, rows, waypoint ticks, status)} from the image's lines."""
    cases, cur, done = {}, None, None
    unpack = struct.Struct(">f").unpack
    row = re.compile(r"[0-9]+(,[0-9a-f]{8}){12}")
    for n, line in enumerate(out.splitlines(), start=1):
        f = line.split(",")
        if not (row.fullmatch(line) or (f[0] in ("case", "end", "wp", "done") and
                                        (cur is not None or f[0] in ("case", "done")))):
            die("image output line %d is malformed (lost output?): %r" % (n, line[:80]))
        if f[0].isdigit():
            cur[0].append(int(f[0]))
            cur[1].append([unpack(bytes.fromhex(h))[0] for h in f[1:]])
        elif f[0] == "wp":
            cur[2].append(int(f[1]))
        elif f[0] == "case":
            cur = ([], [], [], None)
            cases[f[1]] = cur
        elif f[0] == "end":
            cases[f[1]] = cur[:3] + (int(f[2]),)
        elif f[0] == "done":
            done = int(f[1])
    return cases, done


def host_waypoint_ticks(ticks, rows, wps):
    """The ticks whose setpoint is the next waypoint, in order (double: exact)."""
    out, k = [], 1
    for t, r in zip(ticks[1:], rows[1:]):
        if k < len(wps) and r[:4] == wps[k]:
            out.append(t)
            k += 1
    return out


def tolerances(rows, rate, seg_ticks, cfg):
    """(tol_q, tol_v, tol_a), see the module docstring."""
    dT = cfg["PB_TICK_REL"] * seg_ticks / rate
    eps = cfg["PB_EPS"]
    mag, slope = [], []
    for g in range(3):               # q, v, a: columns 4g .. 4g+3
        lo, hi = 4 * g, 4 * g + 4
        mag.append(max(abs(x) for r in rows for x in r[lo:hi]))
        d = 0.0
        for r0, r1 in zip(rows, rows[1:]):
            for a, b in zip(r0[lo:hi], r1[lo:hi]):
                d = max(d, abs(b - a) * rate)
        slope.append(d)
    q_mag, v_pk, a_pk = mag
    jerk = slope[2]
    dv = math.sqrt(dT * v_pk * a_pk)
    tol_q = SAFETY * (v_pk * dT + dv * seg_ticks / rate / 2.0 + eps * q_mag)
    tol_v = SAFETY * (a_pk * dT + dv + eps * v_pk)
    tol_a = SAFETY * (jerk * dT + (a_pk * dv / v_pk if v_pk > 0 else 0.0) + eps * a_pk)
    return [tol_q, tol_v, tol_a]


def compare_bits(got, host_float):
    """One line: are the image's setpoints the host float build's, bit for bit?"""
    to_f32 = struct.Struct("f")
    values = differ = 0
    largest = 0.0
    for cname, (hticks, hrows) in host_float.items():
        iticks, irows = got[cname][0], got[cname][1]
        if iticks != hticks:
            return "not the host float build's ticks in %s" % cname
        for hr, ir in zip(hrows, irows):
            for h, i in zip(hr, ir):
                values += 1
                h32 = to_f32.unpack(to_f32.pack(h))[0]  # %.17g of a float: exact
                if h32 != i:
                    differ += 1
                    largest = max(largest, abs(h32 - i))
    if differ == 0:
        return "bit-identical with the host float build (%d values)" % values
    return ("%d of %d values differ from the host float build, by up to %.3g (informative)"
            % (differ, values, largest))


def check(args):
    t_start = time.monotonic()
    cfg = read_pb_config()
    cases = read_cases(args.cases)
    images = [parse_image(s) for s in args.image]
    procs = [(name, start_qemu(args.qemu, machine, elf, False)) for name, machine, elf in images]
    host = {}
    for c in cases:
        ticks, rows = host_plan(args.plan, c["dir"], c)
        wps = read_waypoints(os.path.join(c["dir"], c["file"]))
        host[c["name"]] = (ticks, rows, host_waypoint_ticks(ticks, rows, wps), len(wps))
    host_float = {}
    if args.plan_float:
        for c in cases:
            ticks, rows = host_plan(args.plan_float, c["dir"], c)
            host_float[c["name"]] = (ticks, rows)
    outputs = [(name, finish_qemu(name, p)) for name, p in procs]
    failures = 0
    results = {}
    for (name, machine, _), (_, out) in zip(images, outputs):
        got, done = parse_plan_output(out)
        if done != len(cases):
            die("%s: the image planned %s cases, the cases files have %d (rebuild it)"
                % (name, done, len(cases)))
        results[name] = got
        print("---- %s (%s): %d cases" % (name, machine, len(cases)))
        print("  %-16s %6s %4s %11s %11s %11s   %s" % ("case", "ticks", "wp", "max|dq| deg",
                                                      "max|dv| /s", "max|da| /s2", "tolerance q, v, a"))
        worst = [0.0, 0.0, 0.0, 0.0]    # max ratio diff / tol; max dq, dv, da
        for c in cases:
            cname = c["name"]
            hticks, hrows, hwp, n_wp = host[cname]
            if cname not in got:
                print("  %s: missing from the image output" % cname)
                failures += 1
                continue
            iticks, irows, iwp, status = got[cname]
            problems = []
            if status != 2:
                problems.append("ended with status %s, not PB_FINISHED" % status)
            if iticks != hticks:
                problems.append("ticks differ: %d rows vs %d on the host" % (len(iticks), len(hticks)))
            if len(hwp) != n_wp - 1:
                problems.append("host: %d of %d waypoints found on ticks" % (len(hwp), n_wp - 1))
            if iwp != hwp:
                problems.append("waypoint ticks differ: %s vs host %s" % (iwp[:8], hwp[:8]))
            seg = max(b - a for a, b in zip([0] + hwp, hwp)) if hwp else 1
            tol = tolerances(hrows, int(c["rate"]), seg, cfg)
            diffs = [0.0, 0.0, 0.0]
            for hr, ir in zip(hrows, irows):
                for g in range(3):
                    for j in range(4 * g, 4 * g + 4):
                        diffs[g] = max(diffs[g], abs(hr[j] - ir[j]))
            for g, label in enumerate(("position", "velocity", "acceleration")):
                if not diffs[g] <= tol[g]:
                    problems.append("%s differs by %.3g > %.3g" % (label, diffs[g], tol[g]))
                worst[g + 1] = max(worst[g + 1], diffs[g])
                if tol[g] > 0:
                    worst[0] = max(worst[0], diffs[g] / tol[g])
            print("  %-16s %6d %4d %11.3g %11.3g %11.3g   %.2g, %.2g, %.2g%s"
                  % (cname, len(iticks) - 1, len(iwp), diffs[0], diffs[1], diffs[2],
                     tol[0], tol[1], tol[2], "" if not problems else "   FAILED"))
            for p in problems:
                print("    " + p)
            failures += bool(problems)
        print("  %s: largest differences %.3g deg, %.3g deg/s, %.3g deg/s^2; at most %.0f%% of "
              "the tolerance" % (name, worst[1], worst[2], worst[3], 100 * worst[0]))
        if host_float:
            print("  %s: %s" % (name, compare_bits(got, host_float)))
    if len(results) > 1:
        names = list(results)
        same = all(results[n] == results[names[0]] for n in names[1:])
        print("%s: %s" % (" and ".join(names),
                          "bit-identical setpoints" if same else "setpoints not bit-identical"))
    elapsed = time.monotonic() - t_start
    if failures:
        die("FAILED: %d case(s) differ from the host double build (%.1f s)" % (failures, elapsed))
    print("check-qemu: %d images x %d cases agree with the host double build (%.1f s)"
          % (len(images), len(cases), elapsed))


def image_size(size_tool, elf):
    """flash = .text + .data (its load image), RAM = .data + .bss (static)."""
    out = subprocess.run([size_tool, "-B", elf], stdout=subprocess.PIPE, text=True,
                         check=True).stdout.splitlines()[1].split()
    text, data, bss = int(out[0]), int(out[1]), int(out[2])
    return text + data, data + bss


def symbol_size(nm_tool, elf, name):
    out = subprocess.run([nm_tool, "-S", elf], stdout=subprocess.PIPE, text=True,
                         check=True).stdout
    for line in out.splitlines():
        f = line.split()
        if len(f) == 4 and f[3] == name:
            return int(f[1], 16)
    return -1


def core_share(map_path):
    """Bytes of the image's flash and RAM that come from the core objects
    (*/core/*.o), from the linker map next to the image."""
    flash = ram = 0
    section, started = None, False
    entry = re.compile(r"^\s+(?:\S+\s+)?0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+\.o)$")
    with open(map_path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("Linker script and memory map"):
                started = True
                continue
            if not started:
                continue
            if line.startswith("."):
                section = line.split()[0]
                continue
            m = entry.match(line.rstrip("\n"))
            if m and "/core/" in m.group(2):
                size = int(m.group(1), 16)
                if section in (".text", ".ARM.exidx", ".ARM.extab"):
                    flash += size
                elif section == ".data":
                    flash += size
                    ram += size
                elif section == ".bss":
                    ram += size
    return flash, ram


# The same figures before issue 10 (closed-form solvers, per-piece ticks,
# compact slots), measured at commit 8939881 (README of that commit):
# mean pb_tick and pb_push on the paper benchmark, largest single tick and push.
BEFORE = {"cortex-m4f": (653, 42190, 840, 411880),
          "cortex-m0plus": (18451, 911135, 31480, 10.0e6)}


def bench(args):
    images = [parse_image(s) for s in args.image]
    os.makedirs(args.out, exist_ok=True)
    procs = [(name, start_qemu(args.qemu, machine, elf, True)) for name, machine, elf in images]
    outputs = [(name, finish_qemu(name, p)) for name, p in procs]
    period = args.clock_mhz * 1e6 / args.rate
    print("== Cortex-M under QEMU (-icount shift=0: instructions, not cycles)")
    for (name, machine, elf), (_, out) in zip(images, outputs):
        with open(os.path.join(args.out, "qemu-%s.txt" % name), "w", encoding="utf-8") as f:
            f.write(out)
        per_count, rows, stack = None, {}, None
        for line in out.splitlines():
            f = line.split(",")
            if f[0] == "calib":
                per_count = int(f[1]) / int(f[2])
            elif f[0] == "bench":
                rows[f[1]] = [int(x) for x in f[2:]]
            elif f[0] == "stack":
                stack = int(f[1])
        if per_count is None or "paper_formula2" not in rows:
            die("%s: no bench output" % name)
        # The counter counts 25 MHz of virtual time, 1 ns per instruction.
        if abs(per_count - 40.0) > 0.01:
            die("%s: %.3f instructions per count, expected 40 (is -icount shift=0 on?)"
                % (name, per_count))
        (pushes, push_c, end_c, ticks, tick_c, stub_c, _, _, plan_n, plan_c,
         _) = rows["paper_formula2"]
        # The loop around the stub (2 instructions) as often: what remains
        # is pb_step's own instructions, as callgrind counts them on the host.
        step_i = (tick_c - stub_c) * per_count / ticks + STUB_INSTRUCTIONS
        loop_i = stub_c * per_count / ticks - STUB_INSTRUCTIONS
        push_i = push_c * per_count / pushes
        plan_i = (push_c + end_c + plan_c) * per_count / pushes

        def largest(col):
            case = max(rows, key=lambda k: rows[k][col])
            return rows[case][col] * per_count, case
        worst, worst_case = largest(6)
        worst_push, worst_push_case = largest(7)
        worst_service, worst_service_case = largest(10)
        flash, ram = image_size(args.size, elf)
        print("%s (%s):" % (name, machine))
        print("  paper benchmark: %.0f instructions per pb_step (pb_service + pb_tick, mean of %d; "
              "the calling loop's %.0f more not counted), %.0f per pb_push (mean of %d), %.0f for "
              "pb_end_stream" % (step_i, ticks, loop_i, push_i, pushes, end_c * per_count))
        print("  paper benchmark: %.0f planning instructions per waypoint (pb_push + pb_end_stream + "
              "the %d pb_service calls that plan, over %d waypoints)" % (plan_i, plan_n, pushes))
        print("  largest single call over %d cases: pb_tick %.0f instructions (%s), pb_push %.0f "
              "(%s), pb_service %.0f (%s), each +-%.0f"
              % (len(rows), worst, worst_case, worst_push, worst_push_case, worst_service,
                 worst_service_case, per_count))
        if name in BEFORE:
            b = BEFORE[name]
            print("  before (8939881, pb_push planned every segment, pb_tick was the whole tick): "
                  "pb_tick %.0f, pb_push %.0f (paper, means); largest tick %.0f, largest pb_push %.0f"
                  % b)
        if name == args.share_target:
            print("  at %g MHz, 1 instruction per cycle: one pb_step (mean) takes %.2f %% of a %g Hz "
                  "period, the largest pb_tick %.2f %%"
                  % (args.clock_mhz, 100 * step_i / period, args.rate, 100 * worst / period))
            print("  planning per waypoint (mean) takes %.1f %% of that period, the largest "
                  "pb_push %.1f %%, the largest pb_service %.1f %%"
                  % (100 * plan_i / period, 100 * worst_push / period,
                     100 * worst_service / period))
        core_flash, core_ram = core_share(elf[:-len(".elf")] + ".map")
        planner = symbol_size(args.nm, elf, "g_planner")
        print("  image %s: flash %d bytes (the core's %d), RAM %d bytes static (the core's %d, "
              "the caller's pb_planner_t %d, the rest the harness's and newlib's), stack %s bytes "
              "below the bench loop" % (elf, flash, core_flash, ram, core_ram, planner, stack))


# check-rt (rt_main.c): the stream, the core's MHz and rate it emulates.
RT_CASE = "stream40_jerk"
RT_MHZ = 180.0


def wire_waypoints(src, dst):
    """The waypoint file src as the device decodes it from its WAYPOINT
    frames (rt_main.c sends lround(q * 1e4) and lround(speed * 100) of the
    float values; the codec decodes in float: (float)raw * 0.0001f), written
    to dst exactly, so the host planner plans the very waypoints the device
    plans."""
    f32 = lambda x: struct.unpack("f", struct.pack("f", x))[0]
    near = lambda x: int(math.copysign(math.floor(abs(x) + 0.5), x))
    with open(src, newline="", encoding="utf-8") as f:
        rows = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    head = [c.strip() for c in rows[0]]
    cols = [head.index("q%d" % (j + 1)) for j in range(4)]
    sc = head.index("speed") if "speed" in head else None
    out = ["q1,q2,q3,q4,speed"]
    for r in rows[1:]:
        q = [f32(f32(near(f32(float(r[c])) * 1e4)) * f32(1e-4)) for c in cols]
        sp = r[sc].strip() if sc is not None and sc < len(r) else ""
        if sp:
            sp = repr(f32(f32(near(f32(float(sp)) * 100.0)) * f32(0.01)))
        out.append(",".join(repr(x) for x in q) + "," + sp)
    with open(dst, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")


def rt(args):
    """check-rt: the app on the Cortex-M4F with the tick as a timer interrupt
    (tests/qemu/rt_main.c, -icount shift=2, sleep=off: deterministic, idle
    time skipped). Fails unless no tick was late and every setpoint is the
    host float build's, bit for bit, tick for tick."""
    name, machine, elf = parse_image(args.image[0])
    if not os.path.isfile(elf):
        die("%s not built (make qemu-images)" % elf)
    if not args.plan_float:
        die("rt needs --plan-float")
    case = next((c for c in read_cases(args.cases) if c["name"] == RT_CASE), None)
    if case is None:
        die("no case %s in %s" % (RT_CASE, ", ".join(args.cases)))
    cmd = [args.qemu, "-M", machine, "-nographic", "-monitor", "none", "-serial", "none",
           "-icount", "shift=2,sleep=off", "-semihosting-config", "enable=on,target=native",
           "-kernel", elf]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, text=True)
    out = finish_qemu(name, proc)
    unpack = struct.Struct(">f").unpack
    row = re.compile(r"[0-9]+(,[0-9a-f]{8}){12}")
    ticks, rows, stats, calib, end = [], [], None, None, None
    for line in out.splitlines():
        f = line.split(",")
        if row.fullmatch(line):
            ticks.append(int(f[0]))
            rows.append([unpack(bytes.fromhex(h))[0] for h in f[1:]])
        elif f[0] == "calib":
            calib = int(f[1]) / int(f[2])  # instructions a counter count
        elif f[0] == "rt":
            stats = [int(x) for x in f[1:]]
        elif f[0] == "end":
            end = int(f[2])
    if stats is None or calib is None or end is None:
        die("%s: no summary in the output (lost output?)" % name)
    n, late, worst, plan_c, run_c, tick_c, frames, lost, longest = stats
    wire = os.path.join(os.path.dirname(elf), "wire.csv")
    wire_waypoints(os.path.join(case["dir"], case["file"]), wire)
    hticks, hrows = host_plan(args.plan_float, os.path.dirname(wire),
                              dict(case, file=os.path.basename(wire)))
    to_f32 = struct.Struct("f")
    problems = []
    if lost:
        problems.append("%d setpoint rows lost (the harness's ring)" % lost)
    if ticks != hticks[1:] or n != len(ticks):
        problems.append("ticks 1..%d of the host float build, the image gave %d (%d counted)"
                        % (hticks[-1], len(ticks), n))
    else:
        differ = 0
        for k, (hr, ir) in enumerate(zip(hrows[1:], rows)):
            if [to_f32.unpack(to_f32.pack(h))[0] for h in hr] != ir:
                if not differ:
                    problems.append("tick %d differs from the host float build" % ticks[k])
                differ += 1
        if differ:
            problems.append("%d of %d ticks differ" % (differ, len(rows)))
    if late:
        problems.append("%d ticks late" % late)
    if end != 5:  # PARABLEND_CAN_STATUS_STATE_FINISHED_CHOICE
        problems.append("the device ended in state %d, not FINISHED" % end)
    worst_i = worst * calib
    print("check-rt: %s on %s, %s (%d waypoints) as CAN frames, tick = DUALTIMER interrupt "
          "every %.0f instructions (%.0f MHz, %s Hz); planning %d instructions, tick context %d, "
          "in %d instructions of run; most frames in one poll %d, the longest poll %d instructions "
          "(the interrupts in it not counted)"
          % (name, machine, RT_CASE, len(read_waypoints(os.path.join(case["dir"], case["file"]))),
             RT_MHZ * 1e6 / float(case["rate"]), RT_MHZ, case["rate"], plan_c * calib,
             tick_c * calib, run_c * calib, frames, longest * calib))
    print("check-rt: setpoints %s" % ("bit-identical with the host float build (%d ticks)"
                                      % len(rows) if not problems else "; ".join(problems)))
    print("check-rt: %d ticks, %d late, worst tick %.0f instructions from interrupt to setpoint "
          "ready, planning %.2f%% of the CPU" % (n, late, worst_i, 100.0 * plan_c / run_c))
    if problems:
        sys.exit(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=("check", "bench", "rt"))
    ap.add_argument("--image", action="append", required=True, help="NAME:MACHINE:ELF")
    ap.add_argument("--qemu", default="qemu-system-arm")
    ap.add_argument("--plan", default="build/host/parablend-plan")
    ap.add_argument("--plan-float", help="the host float build of parablend-plan (informative)")
    ap.add_argument("--cases", action="append", help="cases files, as given to gen_vectors.py "
                    "(default: tests/vectors/cases.csv, tests/qemu/cases.csv)")
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--size", default="arm-none-eabi-size")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--clock-mhz", type=float, default=168.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--share-target", default="cortex-m4f")
    args = ap.parse_args()
    if not args.cases:
        args.cases = ["tests/vectors/cases.csv", "tests/qemu/cases.csv"]
    os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    {"check": check, "bench": bench, "rt": rt}[args.mode](args)


if __name__ == "__main__":
    main()
