"""Real-time mode: parablend-fw ticking on its timerfd at 1 kHz for 15 s
while the host tool streams and records. The deadline misses the device
reports (TIMING) are written next to those of a bare timerfd loop run at the
same time (build/host/tick-loop): on these shared machines neither is zero.
What is asserted: every tick arrives, and the recording is the planner's
trajectory. Reported, not asserted (issue 13): how many of the firmware's
missed deadlines the bare loop does not also miss. Both log the
CLOCK_MONOTONIC time of every missed deadline; a miss of the firmware's
inside the bare loop's window is its own when the bare loop has none within
MISS_WINDOW_MS (not the same stall of the machine); the control is the same
count the other way round, the bare loop's misses with no firmware miss
within MISS_WINDOW_MS, what two out-of-phase loops give by noise alone.
Inside User-Mode Linux each system call costs ~55 us. Since issue 13's
Linux item a tick costs the firmware the bare loop's system calls (poll,
read of the timerfd, clock_gettime) and one sendmmsg() for all its frames
(port.h can_flush; strace -c inside UML, docs/vcan.md), no recvmmsg()
unless poll() saw a frame; before, a write() per frame and a recvmsg() per
poll. Its own misses went from 182 of 1,283 (bare loop 1,140) to 40-223
of 415-1,659 (bare loop 419-1,623) in six runs on the loaded 2-core
machine (2026-12-18); the control, counted in three of them, was 50, 91
and 171 where the firmware's own were 40, 223 and 84: the size of the
noise, below it in two runs, but not zero and in one run 2.5 times the
control, so "no such miss" is still not asserted. What the firmware does
beyond the bare loop in a tick, the one sendmmsg() (the setpoints must go
out) and the tick's own computation, widens its exposure to the stalls
of the one UML CPU it shares with the host tool and the bare loop."""
import bisect
import re
import subprocess

from conftest import OUT, ROOT, VECTORS, host, plan_c
from test_run import assert_same_trajectory, load_csv, summary_numbers

MISS_WINDOW_MS = 3


def miss_times(text, label):
    """The CLOCK_MONOTONIC ms of the late wake-ups a loop logged."""
    m = re.search(re.escape(label) + r" (\d+):([ \d]*)$", text, re.M)
    assert m, "no miss log %r in: %s" % (label, text[-2000:])
    times = [int(x) for x in m.group(2).split()]
    assert len(times) == int(m.group(1))
    return times


def near(t, times):
    """A miss within MISS_WINDOW_MS of one of times (sorted)."""
    i = bisect.bisect_left(times, t - MISS_WINDOW_MS)
    return i < len(times) and times[i] <= t + MISS_WINDOW_MS


def test_timer_mode_1khz_for_15_s(fw, channel, tmp_path):
    paper = (VECTORS / "paper_formula2.csv").read_text().strip().splitlines()
    there_and_back = paper + paper[-2:0:-1] + [paper[1]]
    wp = tmp_path / "there_and_back.csv"
    wp.write_text("\n".join(there_and_back) + "\n")
    f = fw()                                            # timer loop, follows RateHz
    bare = subprocess.Popen([str(ROOT / "build" / "host" / "tick-loop"), "1000", "16"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rec = tmp_path / "rt.csv"
    p = host("run", wp, "-o", rec, "-i", "socketcan", "-c", channel, "--no-progress",
             "--timeout", "5")
    bare_out, _ = bare.communicate(timeout=60)
    fw_err = f.stop()
    report = (f"host: {p.stderr.strip()}\nfirmware: "
              f"{[l for l in fw_err.splitlines() if 'stopped' in l]}\nbare loop: {bare_out.strip()}\n")
    (OUT / "realtime.txt").write_text(report)
    assert p.returncode == 0, report
    got = load_csv(rec)
    assert got.shape[0] - 1 >= 10000, "less than 10 s of motion"
    assert_same_trajectory(got, load_csv(plan_c(wp)))
    n = summary_numbers(p.stderr)
    assert "misses" in n and "worst_us" in n, "the device's TIMING report is missing: " + report
    assert n["overflows"] == 0 and n["rejects"] == 0
    assert re.search(r"\d+ missed in \d+ late wake-ups", bare_out), bare_out
    w = re.search(r"tick-loop: window at CLOCK_MONOTONIC ms: (\d+) (\d+)", bare_out)
    assert w, bare_out
    lo, hi = int(w.group(1)), int(w.group(2))
    bare_m = miss_times(bare_out, "tick-loop: late wake-ups at CLOCK_MONOTONIC ms")
    fw_all = miss_times(fw_err, "parablend-fw: late wake-ups at CLOCK_MONOTONIC ms")
    late = re.search(r"stopped: .* missed in (\d+) late wake-ups", fw_err)
    assert late and int(late.group(1)) == len(fw_all), "the firmware's miss log is cut short: " + report
    fw_m = [t for t in fw_all if lo <= t <= hi]
    own = [t for t in fw_m if not near(t, bare_m)]
    # The control: the bare loop's misses with no firmware miss within the
    # window. Two loops on one machine are not preempted at the same
    # instants (their timers are out of phase, each is one more process for
    # the scheduler), so this is the count that noise alone gives.
    fw_s = sorted(fw_m)
    bare_own = [b for b in bare_m if lo <= b <= hi and not near(b, fw_s)]
    (OUT / "realtime.txt").write_text(
        report + f"misses in the bare loop's window: firmware {len(fw_m)}, bare loop "
        f"{len(bare_m)}, the firmware's own {len(own)} (none within {MISS_WINDOW_MS} ms "
        f"in the bare loop); control: the bare loop's own {len(bare_own)} (none within "
        f"{MISS_WINDOW_MS} ms in the firmware)\n")
