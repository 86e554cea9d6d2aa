#!/usr/bin/env python3
"""Run the core benchmark natively and under callgrind; print per-call costs.

    python3 tools/bench.py --bin build/host/bench_core --out build/bench

1. Runs BIN natively (RUNS timed runs) and prints its "key: value" output
   (ns per pb_push / pb_tick, ticks per run, final tick time).
2. Runs BIN twice under `valgrind --tool=callgrind`, once with
   --toggle-collect=pb_tick and once with --toggle-collect=pb_push, so only
   instructions executed inside that function (and what it calls) are counted.
   The total is divided by the number of calls BIN reports
   (tick_calls_total / push_calls_total, warm-up run included).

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


def run(cmd):
    """Run cmd, return stdout; on failure show its output and exit."""
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, stdin=subprocess.DEVNULL)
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


def callgrind_per_call(binary, func, calls_key, runs, outdir):
    out_file = os.path.join(outdir, "callgrind.%s.out" % func)
    cmd = ["valgrind", "--tool=callgrind", "--toggle-collect=%s" % func,
           "--callgrind-out-file=%s" % out_file, binary, str(runs)]
    kv = parse_kv(run(cmd))
    calls = int(kv[calls_key])
    total = callgrind_total(out_file)
    if calls == 0 or total == 0:
        sys.exit("bench: callgrind counted nothing for %s (%d calls, %d Ir)"
                 % (func, calls, total))
    return total / calls, total, calls, out_file


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/host/bench_core")
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--runs", type=int, default=200, help="timed runs natively")
    ap.add_argument("--callgrind-runs", type=int, default=5,
                    help="runs under callgrind (it is ~50x slower)")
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
    tick = callgrind_per_call(args.bin, "pb_tick", "tick_calls_total",
                              args.callgrind_runs, args.out)
    push = callgrind_per_call(args.bin, "pb_push", "push_calls_total",
                              args.callgrind_runs, args.out)
    print("pb_tick: %d instructions in %d calls (%s)" % (tick[1], tick[2], tick[3]))
    print("pb_push: %d instructions in %d calls (%s)" % (push[1], push[2], push[3]))
    print("instructions per tick: %.1f" % tick[0])
    print("instructions per waypoint push: %.1f" % push[0])


if __name__ == "__main__":
    main()
