#!/usr/bin/env python3
"""Run the core benchmark natively and under callgrind; print per-call costs.

    python3 tools/bench.py --bin build/host/bench_core --out build/bench

1. Runs BIN natively (RUNS timed runs) and prints its "key: value" output
   (ns per pb_push / pb_step, ticks per run, final tick time).
2. Runs BIN under `valgrind --tool=callgrind` with --toggle-collect=pb_tick,
   then pb_push, then pb_service, so only instructions executed inside that
   function (and what it calls) are counted, divided by the number of calls
   BIN reports (*_calls_total, warm-up run included). Since issue 13 pb_tick
   only evaluates and the planning is in pb_push, pb_service (called by
   pb_step) and pb_end_stream (planner.h T1/T2), so one more run collects the
   three together (several --toggle-collect options; none calls another):
   the planning cost per waypoint is that total over waypoints_total, the
   figure the old pb_push mean measured when pb_push planned everything.
   The same for one random path (BIN --path 150 1: the paper's limits,
   seeded steps with holds), so the mean is not the paper case's alone.
3. The worst single call over a seeded random suite (BIN --suite, the
   property test's cases, half of them with a host that starves the planner,
   one in four stopped): natively BIN lists candidate calls, then under
   callgrind it dumps the cost of each candidate alone (CALLGRIND_ZERO_STATS /
   CALLGRIND_DUMP_STATS_AT around the call, the requests' own cost
   subtracted); the mean per call comes from --toggle-collect runs of the
   same suite. Prints "worst single tick: N instructions (case, tick), mean M",
   the same for pb_push and pb_service, and the worst single planning call
   (pb_push, pb_service, pb_end_stream, pb_stop).

Standard library only: runs with the system python3.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys


def parse_kv(text):
    """Parse "key: value" lines into a dict of strings."""
    out = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            out[key.strip()] = value.strip()
    return out


def run(cmd, env=None):
    """Run cmd, return stdout; on failure show its output and exit."""
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, stdin=subprocess.DEVNULL, env=env)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout + proc.stderr)
        sys.exit("bench: command failed (exit %d): %s" % (proc.returncode, " ".join(cmd)))
    return proc.stdout


def callgrind_total(path):
    """Total Ir of a callgrind out file: its 'totals:' or 'summary:' line."""
    totals = summary = None
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            m = re.match(r"^(totals|summary):\s+(\d+)", line)
            if m:
                if m.group(1) == "totals":
                    totals = int(m.group(2))
                else:
                    summary = int(m.group(2))
    value = totals if totals is not None else summary
    if value is None:
        sys.exit("bench: no totals/summary line in %s" % path)
    return value


def callgrind_per_call(binary, funcs, calls_key, runs, outdir, args=None, tag=""):
    """Instructions inside FUNCS (a name or a list of names that never call
    one another: one --toggle-collect each) per unit BIN reports as
    CALLS_KEY: (mean, total, calls, out file)."""
    funcs = [funcs] if isinstance(funcs, str) else funcs
    out_file = os.path.join(outdir, "callgrind.%s%s.out" % ("+".join(funcs), tag))
    cmd = (["valgrind", "--tool=callgrind"] + ["--toggle-collect=%s" % f for f in funcs]
           + ["--callgrind-out-file=%s" % out_file, binary] + (args or [str(runs)]))
    kv = parse_kv(run(cmd))
    calls = int(kv[calls_key])
    total = callgrind_total(out_file)
    if calls == 0 or total == 0:
        sys.exit("bench: callgrind counted nothing for %s (%d calls, %d Ir)"
                 % ("+".join(funcs), calls, total))
    return total / calls, total, calls, out_file


# What the paper case and the random path report: (row name, functions, the
# count to divide by). Planning = every call that can plan (planner.h T2).
PLANNING = ["pb_push", "pb_service", "pb_end_stream"]
PER_CALL = (("tick", "pb_tick", "tick_calls_total"),
            ("push", "pb_push", "push_calls_total"),
            ("service", "pb_service", "service_calls_total"),
            ("plan", PLANNING, "waypoints_total"))


def planning_alone(binary, args, outdir, tag=""):
    """BIN ARGS --planning under callgrind --collect-atstart=no: only the
    pb_push, pb_end_stream and the pb_service calls that plan are collected
    (bench_core.c, "the planning calls alone"). (instructions per waypoint,
    planning pb_service calls, waypoints)."""
    out_file = os.path.join(outdir, "callgrind.planning%s.out" % tag)
    kv = parse_kv(run(["valgrind", "--tool=callgrind", "--collect-atstart=no",
                       "--callgrind-out-file=%s" % out_file, binary] + args + ["--planning"]))
    wps = int(kv["planning_waypoints"])
    total = callgrind_total(out_file)
    if wps == 0 or total == 0:
        sys.exit("bench: callgrind counted no planning (%d waypoints, %d Ir)" % (wps, total))
    return total / wps, int(kv["planning_service_calls"]), wps


def per_call_set(binary, runs, outdir, args=None, tag=""):
    res = {key: callgrind_per_call(binary, funcs, calls, runs, outdir, args, tag)
           for key, funcs, calls in PER_CALL}
    res["plan_alone"] = planning_alone(binary, args or [str(runs)], outdir, tag)
    return res


def callgrind_dumps(prefix):
    """{label: Ir} of the dumps PREFIX.N a --measure run left (one per
    CALLGRIND_DUMP_STATS_AT request, label = its string); the files are removed."""
    out = {}
    d, base = os.path.split(prefix)
    for name in os.listdir(d or "."):
        if not name.startswith(base + "."):
            continue
        path = os.path.join(d, name)
        label = total = None
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.startswith("desc: Trigger: Client Request: "):
                    label = line[len("desc: Trigger: Client Request: "):].strip()
                m = re.match(r"^(totals|summary):\s+(\d+)", line)
                if m and (total is None or m.group(1) == "totals"):
                    total = int(m.group(2))
        os.remove(path)
        if label is not None and total is not None:
            out[label] = total
    return out


# The suite's call kinds (bench_core.c: the first letter of a dump's label).
KINDS = (("t", "tick"), ("p", "push"), ("s", "service"), ("e", "end"), ("o", "stop"))


def worst_case(binary, cases, seed, outdir):
    """The most instructions one pb_tick() / pb_push() / pb_service() /
    pb_end_stream() / pb_stop() call takes over the random suite (bench_core
    --suite, see tests/bench/bench_core.c): natively the candidate calls are
    listed, then a callgrind run dumps the cost of each candidate on its own
    (client requests around the call), and three more callgrind runs give
    the mean per call of pb_tick, pb_push and pb_service (--toggle-collect)."""
    suite = [binary, "--suite", str(cases), str(seed)]
    cand_file = os.path.join(outdir, "worst-candidates.txt")
    native = parse_kv(run(suite + ["--list", cand_file]))
    info = {}
    with open(cand_file, encoding="utf-8") as f:
        for line in f:
            kind, idx, cs, local, rest = line.split(" ", 4)
            why = rest.rsplit(" ", 1)[0]
            key = "%s %s" % (kind, idx)
            if key not in info:          # a tick listed twice keeps its first reason
                info[key] = (int(cs), int(local), why)
    prefix = os.path.join(outdir, "callgrind.worst.out")
    for name in os.listdir(outdir):
        if name.startswith("callgrind.worst.out."):
            os.remove(os.path.join(outdir, name))
    # LD_BIND_NOW: the first call of a libm function would otherwise count
    # the dynamic linker's lazy symbol binding (~37,000 instructions).
    env = dict(os.environ, LD_BIND_NOW="1")
    meas = parse_kv(run(["valgrind", "--tool=callgrind", "--dump-instr=no", "--compress-strings=no",
                         "--callgrind-out-file=%s" % prefix] + suite + ["--measure", cand_file],
                        env=env))
    # The same calls in both runs, or the labels would name other calls.
    for key in ("suite_tick_calls", "suite_push_calls", "suite_service_calls", "suite_end_calls",
                "suite_stop_calls", "suite_plans_in_ticks", "suite_plans_in_services",
                "suite_plans_total"):
        if meas.get(key) != native.get(key):
            sys.exit("bench: the suite under callgrind differs from the native run (%s: %s vs %s)"
                     % (key, meas.get(key), native.get(key)))
    dumps = callgrind_dumps(prefix)
    overhead = dumps.pop("c 0", 0)
    res = {"cases": cases, "seed": seed, "overhead": overhead}
    for key in ("tick", "push", "service", "end", "stop"):
        res[key + "_calls"] = int(native["suite_%s_calls" % key])
    for key in ("ticks", "services", "total"):
        res["plans_in_" + key] = int(native["suite_plans_%s" % ("total" if key == "total" else "in_" + key)])
    for kind, name in KINDS:
        got = [(ir - overhead, label) for label, ir in dumps.items() if label.startswith(kind + " ")]
        listed = sum(1 for label in info if label.startswith(kind + " "))
        if len(got) != listed:   # every candidate listed is measured, or the worst is unjudged
            sys.exit("bench: %d %s calls listed, %d dumped" % (listed, name, len(got)))
        res[name + "_measured"] = len(got)
        if not got:
            if kind in ("t", "p", "s"):
                sys.exit("bench: callgrind dumped no %s calls" % name)
            res[name] = None
            continue
        ir, label = max(got)
        res[name] = (ir, ) + info[label]
        if kind == "t":
            quiet = [g for g in got if info[g[1]][2] != "plans"]
            qi, ql = max(quiet)
            res["tick_noplan"] = (qi, ) + info[ql]
    planning = [(res[name][0], name) + res[name][1:] for _, name in KINDS[1:] if res[name]]
    res["planning"] = max(planning)
    for func, key, calls in (("pb_tick", "tick_mean", res["tick_calls"]),
                             ("pb_push", "push_mean", res["push_calls"]),
                             ("pb_service", "service_mean", res["service_calls"])):
        out_file = os.path.join(outdir, "callgrind.suite.%s.out" % func)
        run(["valgrind", "--tool=callgrind", "--toggle-collect=%s" % func,
             "--callgrind-out-file=%s" % out_file] + suite, env=env)
        res[key] = callgrind_total(out_file) / calls
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/host/bench_core")
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--runs", type=int, default=200, help="timed runs natively")
    ap.add_argument("--callgrind-runs", type=int, default=5,
                    help="runs under callgrind (it is ~50x slower)")
    ap.add_argument("--suite-cases", type=int, default=100,
                    help="random cases for the worst single call (property suite's generator)")
    ap.add_argument("--suite-seed", type=int, default=1)
    ap.add_argument("--path-waypoints", type=int, default=150,
                    help="waypoints of the random path (bench_core --path)")
    ap.add_argument("--path-seed", type=int, default=1)
    args = ap.parse_args()

    os.makedirs(args.out, exist_ok=True)

    print("== native (%d runs)" % args.runs)
    native = run([args.bin, str(args.runs)])
    sys.stdout.write(native)
    with open(os.path.join(args.out, "native.txt"), "w", encoding="utf-8") as f:
        f.write(native)

    if shutil.which("valgrind") is None:
        sys.exit("bench: valgrind not found (run tools/deps.sh)")

    print("== callgrind (%d runs each)" % args.callgrind_runs)
    paper = per_call_set(args.bin, args.callgrind_runs, args.out)
    for key, funcs, calls in PER_CALL:
        m = paper[key]
        print("%s: %d instructions in %d %s (%s)" % ("+".join([funcs] if isinstance(funcs, str) else funcs),
                                                     m[1], m[2], calls.replace("_total", ""), m[3]))
    print("instructions per tick (pb_tick, evaluation only, T1): %.1f" % paper["tick"][0])
    print("instructions per pb_push call: %.1f" % paper["push"][0])
    print("instructions per pb_service call (one per pb_step): %.1f" % paper["service"][0])
    print("planning instructions per waypoint (pb_push + pb_service + pb_end_stream): %.1f"
          % paper["plan"][0])
    print("  of which in the calls that plan (every pb_push and pb_end_stream, the %d of %d "
          "pb_service calls that plan): %.1f per waypoint"
          % (paper["plan_alone"][1], paper["service"][2] * paper["plan_alone"][2] // paper["plan"][2],
             paper["plan_alone"][0]))

    path = ["--path", str(args.path_waypoints), str(args.path_seed)]
    rpath = per_call_set(args.bin, 0, args.out, path, ".path")
    print("== random path (%d waypoints, seed %d, the paper's limits; callgrind)"
          % (args.path_waypoints, args.path_seed))
    print("instructions per tick (pb_tick), random path: %.1f" % rpath["tick"][0])
    print("instructions per pb_push call, random path: %.1f" % rpath["push"][0])
    print("instructions per pb_service call, random path: %.1f" % rpath["service"][0])
    print("planning instructions per waypoint (pb_push + pb_service + pb_end_stream), "
          "random path: %.1f" % rpath["plan"][0])
    print("  of which in the calls that plan (the %d of %d pb_service calls that plan): "
          "%.1f per waypoint" % (rpath["plan_alone"][1], rpath["service"][2], rpath["plan_alone"][0]))

    print("== worst single call, random suite (%d cases, seed %d; callgrind)"
          % (args.suite_cases, args.suite_seed))
    w = worst_case(args.bin, args.suite_cases, args.suite_seed, args.out)
    print("suite: %d ticks, %d pushes, %d pb_service calls, %d ends, %d stops; plans: %d in all, "
          "%d in pb_service, %d in ticks"
          % (w["tick_calls"], w["push_calls"], w["service_calls"], w["end_calls"],
             w["stop_calls"], w["plans_in_total"], w["plans_in_services"], w["plans_in_ticks"]))
    print("measured one by one: %d ticks (every tick that plans, starts or ends a segment, the "
          "256 slowest other ticks natively, 256 random others), every push (%d), end (%d) and "
          "stop (%d), the %d pb_service calls that plan"
          % (w["tick_measured"], w["push_measured"], w["end_measured"], w["stop_measured"],
             w["service_measured"]))
    t, q, p, sv, pl = w["tick"], w["tick_noplan"], w["push"], w["service"], w["planning"]
    print("worst single tick: %d instructions (case %d, tick %d: %s), mean %.1f"
          % (t[0], t[1], t[2], t[3], w["tick_mean"]))
    print("worst single tick that plans nothing: %d instructions (case %d, tick %d: %s)"
          % (q[0], q[1], q[2], q[3]))
    print("worst single pb_push: %d instructions (case %d, waypoint %d), mean %.1f"
          % (p[0], p[1], p[2], w["push_mean"]))
    print("worst single pb_service: %d instructions (case %d, before tick %d), mean %.1f "
          "(every call, most plan nothing)" % (sv[0], sv[1], sv[2], w["service_mean"]))
    for name, func, at in (("end", "pb_end_stream", "at tick"), ("stop", "pb_stop", "at tick")):
        if w[name] is not None:
            print("worst single %s: %d instructions (case %d, %s %d)" % (func, w[name][0], w[name][1],
                                                                         at, w[name][2]))
    at = "waypoint" if pl[1] == "push" else "before tick" if pl[1] == "service" else "at tick"
    print("worst single planning call (push, service, end, stop): %d instructions "
          "(pb_%s, case %d, %s %d)" % (pl[0], pl[1], pl[2], at, pl[3]))
    # The bounded-work guarantee (planner.h: every call plans at most one
    # segment, every search bounded) as a number: the largest cost of one
    # call, each candidate measured on its own, not a mean and not an
    # estimate; over this suite, so a worst case measured, not proven for
    # every input.
    print("bounded work, measured worst case: no single planning call took more than %d "
          "instructions and no single pb_tick more than %d (callgrind, host double build, each "
          "call on its own, over the %d cases of the suite, seed %d)"
          % (pl[0], t[0], w["cases"], w["seed"]))

    # Issue 10: the figures before the closed-form solvers and the per-piece
    # ticks (callgrind, host double build, commit 8939881; the random path's
    # on this very path, --path 150 1), beside today's. Then pb_push planned
    # every segment eagerly, so its mean was the planning cost per waypoint;
    # since issue 13 that is pb_push + pb_service + pb_end_stream per
    # waypoint, and the worst single planning call the worst of all four.
    print("== issue 10: before -> now (instructions, callgrind, host double build)")
    # Two rows each: with every pb_service call (pb_step calls it each tick,
    # so most take note of the tick and plan nothing; how many there are per
    # waypoint is the caller's choice), and with only the calls that plan.
    rows = (("planning per waypoint, paper case (mean, every call)", 59252, paper["plan"][0], 10000),
            ("planning per waypoint, paper case (mean, calls that plan)", 59252,
             paper["plan_alone"][0], 10000),
            ("planning per waypoint, random path (mean, every call)", 34401, rpath["plan"][0], 10000),
            ("planning per waypoint, random path (mean, calls that plan)", 34401,
             rpath["plan_alone"][0], 10000),
            ("worst single planning call (suite)", 585741, pl[0], 60000),
            ("pb_tick, paper case (mean)", 693, paper["tick"][0], 400),
            ("pb_tick, random path (mean)", 518, rpath["tick"][0], 400),
            ("pb_tick, worst single call that plans nothing", 845, q[0], None),
            ("pb_tick, worst single call (before: a starved tick planned)", 46114, t[0], None))
    for name, before, now, target in rows:
        print("%-62s %9d -> %9.0f%s" % (name, before, now,
                                         "" if target is None else "   (target <= %d)" % target))


if __name__ == "__main__":
    main()
