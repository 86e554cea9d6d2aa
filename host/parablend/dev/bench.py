"""Achieved time versus the lower bound, for ``make bench``.

``python -m parablend bench --plan build/host/parablend-plan [--cases 300] [--seed 1 --seed 2] [--check]``

Why: the paper reports 7.45 s for its benchmark; our planner's time only means
something beside what is achievable. This prints

- the paper case (formula (2), 10 deg/s, 20 deg/s^2, r = 0.8, 1 kHz): the C
  planner's time and per-segment durations beside the target (7.612 s), the
  lower bound for this profile shape (7.604 s, parablend.verify.bound), its r -> 1
  limit (7.25 s, the plain trapezoid) and the paper's 7.45 s;
- over a seeded random set (2-20 waypoints, 4 joints, steps 0-60 deg with holds
  and reversals, random per-joint vmax/amax, r 0.5-0.9, 500-2000 Hz) the
  time / bound ratio per band of r, then time over the coupled bound
  (parablend.verify.coupled, tighter where a joint that moves little in a long
  segment cannot pass its waypoints fast): mean, worst and the worst case's
  index. Seeds 1 and 2 by default (issue 10: the second one not tuned on). A
  ratio below 1 means a bound or the planner is wrong: exit status 1.

--check also runs parablend.verify.checks on every random trajectory (slower).

The dense report (issue 11) also plans each dense path with the reference
under a path tolerance of one grid step (parablend.reference.tolerance) and
checks it (parablend.verify: limits, ends, every tick within the tolerance),
with its planning CPU time per waypoint; and a few noisy dense lines.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from parablend.dev import astar
from parablend.exits import EXIT_ERROR, EXIT_OK, EXIT_USAGE
from parablend.io.trajectory_csv import read_trajectory
from parablend.io.waypoint_csv import read_waypoints
from parablend.reference.config import make_config
from parablend.reference.tolerance import plan_tolerance
from parablend.verify import checks, dips, path_tolerance
from parablend.verify.bound import lower_bound
from parablend.verify import coupled

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER_CSV = os.path.normpath(os.path.join(HERE, "..", "..", "..", "tests", "vectors", "paper_formula2.csv"))
PAPER_LIMITS = {"vmax": 10.0, "amax": 20.0, "ratio": 0.8, "rate": 1000.0}
PAPER_TARGET_S, PAPER_BOUND_S, PAPER_R1_S, PAPER_REPORTED_S = 7.612, 7.604, 7.25, 7.45


def run_plan(plan, wp_csv, vmax, amax, ratio, rate, jmax=0.0):
    """Runs the C CLI; returns its stdout (bytes). Limits: scalars or per-joint arrays."""
    fmt = lambda x: ",".join(f"{y:.17g}" for y in np.atleast_1d(x))  # noqa: E731
    cmd = [plan, "--vmax", fmt(vmax), "--amax", fmt(amax), "--jmax", fmt(jmax),
           "--ratio", f"{ratio:.17g}", "--rate", f"{rate:.17g}", wp_csv]
    res = subprocess.run(cmd, capture_output=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {res.returncode}: {res.stderr.decode().strip()}")
    return res.stdout


def last_time(stdout):
    """The t of the last row, without parsing the rest."""
    return float(stdout.rstrip().rsplit(b"\n", 1)[-1].split(b",", 1)[0])


def random_case(rng, n_joints=4):
    """One random problem: waypoints (K x N) and limits."""
    k = int(rng.integers(2, 21))
    sign = np.where(rng.random(n_joints) < 0.5, -1.0, 1.0)
    steps = np.zeros((k - 1, n_joints))
    for i in range(k - 1):
        sign = np.where(rng.random(n_joints) < 0.35, -sign, sign)  # reversals
        steps[i] = sign * rng.uniform(0.0, 60.0, n_joints)
    steps[rng.random(steps.shape) < 0.2] = 0.0  # holds
    wp = rng.uniform(-90.0, 90.0, n_joints) + np.vstack([np.zeros(n_joints), np.cumsum(steps, axis=0)])
    return {"wp": wp, "vmax": rng.uniform(10.0, 90.0, n_joints), "amax": rng.uniform(20.0, 400.0, n_joints),
            "ratio": float(rng.uniform(0.5, 0.9)), "rate": float(rng.integers(500, 2001))}


def write_waypoints(path, wp):
    header = ",".join(f"q{j + 1}" for j in range(wp.shape[1]))
    np.savetxt(path, wp, delimiter=",", header=header, comments="", fmt="%.17g")


def paper_report(plan):
    lim = PAPER_LIMITS
    out = run_plan(plan, PAPER_CSV, lim["vmax"], lim["amax"], lim["ratio"], lim["rate"])
    traj = read_trajectory(out)
    wp, _ = read_waypoints(PAPER_CSV)
    ticks = checks.waypoint_ticks(traj.q, wp, 1e-6)
    bound, per_wp = lower_bound(wp, lim["vmax"], lim["amax"], lim["ratio"])
    r1, _ = lower_bound(wp, lim["vmax"], lim["amax"], 0.9999)
    achieved = float(traj.t[-1])
    print("paper case (formula (2), 10 deg/s, 20 deg/s^2, r = 0.8, 1 kHz)")
    print(f"  achieved  {achieved:.3f} s  (C planner, {len(traj.t) - 1} ticks)")
    print(f"  target    {PAPER_TARGET_S:.3f} s")
    print(f"  bound     {PAPER_BOUND_S:.3f} s  (computed {bound:.6f} s, time/bound {achieved / bound:.5f})")
    print(f"  r -> 1    {PAPER_R1_S:.3f} s  (computed at r = 0.9999: {r1:.6f} s)")
    print(f"  paper     {PAPER_REPORTED_S:.3f} s")
    print(f"  {'segment':>7} {'achieved_s':>10} {'bound_s':>9}")
    for k in range(1, len(wp)):
        if ticks[k] < 0 or ticks[k - 1] < 0:
            print(f"  {k:>7} {'missed':>10}")
            continue
        seg = (ticks[k] - ticks[k - 1]) / lim["rate"]
        print(f"  M{k:<6} {seg:>10.3f} {per_wp[k] - per_wp[k - 1]:>9.5f}")
    found, counts = dips.find_dips(traj.v, ticks, lim["vmax"])
    print(f"  dips: {dips.summary(found, counts)}")
    for d in found:
        print(f"    M{d.segment} joint {d.joint + 1} at t = {traj.t[d.tick]:.3f} s: "
              f"{d.v_min_deg_s:.2f} deg/s inside, {d.v_low_deg_s:.2f} deg/s at the slower end")


def random_report(plan, n_cases, seed, run_checks):
    rng = np.random.default_rng(seed)
    rows, n_viol, n_dips, n_stops, n_moving = [], 0, 0, 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "wp.csv")
        for idx in range(n_cases):
            case = random_case(rng)
            write_waypoints(path, case["wp"])
            out = run_plan(plan, path, case["vmax"], case["amax"], case["ratio"], case["rate"])
            bound, _ = lower_bound(case["wp"], case["vmax"], case["amax"], case["ratio"])
            tight, _ = coupled.lower_bound(case["wp"], case["vmax"], case["amax"], case["ratio"])
            achieved = last_time(out)
            traj = read_trajectory(out)
            found, counts = dips.find_dips(traj.v, checks.waypoint_ticks(traj.q, case["wp"], 1e-6), case["vmax"])
            n_dips, n_stops, n_moving = n_dips + len(found), n_stops + sum(d.stops for d in found), \
                n_moving + counts.moving
            if run_checks:
                viol, _ = checks.check(traj, case["wp"], case["vmax"], case["amax"], case["rate"])
                n_viol += len(viol)
                if viol:
                    print(f"  case {idx}: {len(viol)} violations, first: {checks.format_violation(viol[0])}")
            ratio = achieved / bound if bound > 0 else 1.0
            rows.append((idx, case["ratio"], len(case["wp"]), achieved, bound, ratio,
                         tight, achieved / tight if tight > 0 else 1.0))
    arr = np.array(rows)
    print(f"\nrandom set: {n_cases} cases, seed {seed} (time / lower bound)")
    print(f"  {'r band':<9} {'cases':>5} {'mean':>7} {'median':>7} {'best':>7} {'worst':>7}")
    bands = [(0.5, 0.6), (0.6, 0.7), (0.7, 0.8), (0.8, 0.9), (0.0, 1.0)]
    for lo, hi in bands:
        sel = arr[(arr[:, 1] >= lo) & (arr[:, 1] < hi)]
        name = "all" if (lo, hi) == (0.0, 1.0) else f"{lo:.1f}-{hi:.1f}"
        if len(sel) == 0:
            print(f"  {name:<9} {0:>5}")
            continue
        q = sel[:, 5]
        print(f"  {name:<9} {len(sel):>5} {q.mean():>7.4f} {np.median(q):>7.4f} {q.min():>7.4f} {q.max():>7.4f}")
    worst = arr[np.argmax(arr[:, 5])]
    print(f"  worst: case {int(worst[0])}, {int(worst[2])} waypoints, r = {worst[1]:.3f}, "
          f"{worst[3]:.4f} s vs bound {worst[4]:.4f} s")
    worst_c = arr[np.argmax(arr[:, 7])]
    print(f"  coupled bound (parablend.verify.coupled): time / coupled bound mean {arr[:, 7].mean():.4f}, "
          f"worst {worst_c[7]:.4f} (case {int(worst_c[0])}, {worst_c[3]:.4f} s vs {worst_c[6]:.4f} s); "
          f"coupled / bound mean {np.mean(arr[:, 6] / np.maximum(arr[:, 4], 1e-300)):.4f}")
    print(f"  dips: {n_dips} joint-segments dip ({n_stops} come to a stop) of {n_moving} that move")
    below = int(np.sum(np.minimum(arr[:, 5], arr[:, 7]) < 1.0 - 1e-9))
    if run_checks:
        print(f"  checks: {n_viol} violations over {n_cases} trajectories")
    if below:
        print(f"  ERROR: {below} cases faster than a lower bound")
    return below == 0 and n_viol == 0


#: Issue 11's dense paths: the A* scenario (parablend.dev.astar) at these grid
#: steps, and a straight line of many short steps.
ASTAR_STEPS_DEG = (5.0, 2.5, 1.0, 0.5)
ASTAR_LIMITS = {"vmax": 30.0, "amax": 120.0, "ratio": 0.8, "rate": 1000.0}
LINE = {"n": 1000, "step_deg": 0.25, "direction": (1.0, 0.6, -0.4, 0.2),
        "vmax": 45.0, "amax": 200.0, "ratio": 0.85, "rate": 1000.0}


def straight_line():
    """LINE's waypoints: n + 1 points, step_deg apart (Euclidean) on one line."""
    d = np.asarray(LINE["direction"], dtype=float)
    d *= LINE["step_deg"] / np.linalg.norm(d)
    return np.arange(LINE["n"] + 1)[:, None] * d


def line_passage(traj, wp):
    """Where the straight line's inner waypoints are passed, in space: the
    first tick at or past each along the line (legs pass them between ticks,
    docs/algorithm.md sec. 6), and the largest distance of any tick from the
    line P_0 P_n (deg)."""
    u = wp[-1] - wp[0]
    u = u / np.linalg.norm(u)
    d = traj.q - wp[0]
    along = d @ u
    dist = float(np.abs(d - np.outer(along, u)).max())
    return np.searchsorted(along, (wp[1:-1] - wp[0]) @ u), dist


def passed_ticks(traj, wp, ticks):
    """ticks (checks.waypoint_ticks) with the waypoints inside legs, which
    are passed between ticks (checks.leg_inner), at the tick nearest to them
    between the waypoints found around them."""
    ticks = np.array(ticks)
    inner = checks.leg_inner(wp)
    found = np.flatnonzero(ticks >= 0)
    for k in np.flatnonzero((ticks < 0) & inner):
        lo = ticks[found[found < k][-1]] if np.any(found < k) else 0
        hi = ticks[found[found > k][0]] if np.any(found > k) else len(traj.q) - 1
        ticks[k] = lo + int(np.argmin(np.max(np.abs(traj.q[lo:hi + 1] - wp[k]), axis=1)))
    return ticks


def rests_at_inner_waypoints(traj, ticks, vmax):
    """How many inner waypoints the leading joint (largest move) passes at
    rest (ticks: where each inner waypoint is passed)."""
    lead = int(np.argmax(np.abs(traj.q[-1] - traj.q[0])))
    eps = dips.MOVING_FRAC * vmax
    return sum(1 for t in ticks if t >= 0 and abs(traj.v[t, lead]) <= eps)


#: Noisy dense lines (issue 11): waypoint counts, the grid step (also the
#: tolerance) and the noise, one seeded case each.
NOISY = {"counts": (100, 500, 2000), "step_deg": 0.5, "noise_deg": 0.3, "seed": 11,
         "vmax": 30.0, "amax": 120.0, "ratio": 0.8, "rate": 1000.0}


def noisy_line(n, rng):
    """n points of a random straight move snapped to NOISY's grid after
    Gaussian noise: the staircase a grid planner gives for a line."""
    h = NOISY["step_deg"]
    d = rng.normal(size=4)
    base = np.arange(n)[:, None] * h * d / np.linalg.norm(d)
    wp = np.round((base + rng.normal(scale=NOISY["noise_deg"], size=base.shape)) / h) * h
    wp[0] = 0.0
    return wp


def reference_tolerance(wp, lim, tol_deg):
    """The reference's trajectory under a path tolerance
    (parablend.reference.tolerance), with a dense row's scalar limits."""
    cfg = make_config(wp.shape[1], lim["vmax"], lim["amax"], 0.0, lim["ratio"], int(lim["rate"]), 4)
    return plan_tolerance(wp, cfg, tol_deg)


def tolerance_row(wp, lim, tol_deg):
    """The reference under a path tolerance (parablend.reference.tolerance)
    on one path: (time_s, worst tick's distance from the polyline, problems
    the checkers find, planning CPU time per waypoint in ms)."""
    start = time.process_time()
    traj = reference_tolerance(wp, lim, tol_deg)
    cost_ms = (time.process_time() - start) / len(wp) * 1e3
    viol, _ = checks.check(traj, wp, lim["vmax"], lim["amax"], lim["rate"], inner_exact=False)
    more, info = path_tolerance.check_path(traj.q, wp, tol_deg)
    return float(traj.t[-1]), info["worst_deg"], len(viol) + len(more), cost_ms


def _tolerance_cells(wp, lim, tol_deg, bound):
    t, worst, bad, cost = tolerance_row(wp, lim, tol_deg)
    return f"{t:>8.3f} {t / bound:>6.3f} {worst / tol_deg:>6.3f} {bad:>4} {cost:>6.2f}"


def dense_report(plan):
    """Time / exact-waypoint lower bound on the paths a grid planner gives,
    the C planner (exact waypoints) beside the reference under a path
    tolerance of one grid step (issue 11)."""
    print("\ndense paths (issue 11): time / exact-waypoint lower bound")
    lim = ASTAR_LIMITS
    print(f"  A* scenario (parablend.dev.astar, weighted A* 1.5), vmax {lim['vmax']:g}, amax {lim['amax']:g}, "
          f"r {lim['ratio']:g}, {lim['rate']:g} Hz")
    print(f"  {'':>6} {'':>9} {'C, exact waypoints':<35}reference, tolerance = grid step")
    print(f"  {'grid':>6} {'waypoints':>9} {'time_s':>8} {'bound_s':>8} {'ratio':>6}  {'dips':<8} "
          f"{'time_s':>8} {'ratio':>6} {'worst':>6} {'bad':>4} {'ms/wp':>6}")
    print("  (worst: the farthest tick from the polyline / tolerance; bad: what parablend.verify's checks "
          "flag; ms/wp: planning CPU time)")
    cases = [(f"{h:g} deg", astar.scenario_path(h), lim, h) for h in ASTAR_STEPS_DEG]
    cases.append(("line", straight_line(), LINE, LINE["step_deg"]))
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "wp.csv")
        for name, wp, lim, tol in cases:
            if name == "line":
                print(f"  straight line, {LINE['n']} steps of {LINE['step_deg']:g} deg, vmax {lim['vmax']:g}, "
                      f"amax {lim['amax']:g}, r {lim['ratio']:g}, {lim['rate']:g} Hz")
            write_waypoints(path, wp)
            traj = read_trajectory(run_plan(plan, path, lim["vmax"], lim["amax"], lim["ratio"], lim["rate"]))
            bound, _ = lower_bound(wp, lim["vmax"], lim["amax"], lim["ratio"])
            ticks = passed_ticks(traj, wp, checks.waypoint_ticks(traj.q, wp, 1e-6))
            extra = ""
            if name == "line":
                passed, dist = line_passage(traj, wp)
                ticks = np.concatenate([[0], passed, [len(traj.q) - 1]])
                extra = f"; leading joint at rest on {rests_at_inner_waypoints(traj, passed, lim['vmax'])} " \
                        f"of {len(wp) - 2} inner waypoints (where passed in space); " \
                        f"largest distance of a tick from the line {dist:.2g} deg"
            found, counts = dips.find_dips(traj.v, ticks, lim["vmax"])
            dips_text = f"{len(found)} of {counts.moving}"
            print(f"  {name:>6} {len(wp):>9} {traj.t[-1]:>8.3f} {bound:>8.3f} {traj.t[-1] / bound:>6.3f}  "
                  f"{dips_text:<8} {_tolerance_cells(wp, lim, tol, bound)}{extra}")
    noisy_report()


def noisy_report():
    """The reference under a path tolerance on NOISY's lines (no C column:
    the exact-waypoint time on them is issue 11's 7.4x mean)."""
    lim = NOISY
    print(f"  noisy lines ({lim['step_deg']:g} deg grid, noise {lim['noise_deg']:g} deg, seed {lim['seed']}), "
          f"vmax {lim['vmax']:g}, amax {lim['amax']:g}, r {lim['ratio']:g}, {lim['rate']:g} Hz, "
          f"tolerance {lim['step_deg']:g} deg")
    print(f"  {'':>6} {'waypoints':>9} {'':>8} {'bound_s':>8} {'':>6}  {'':<8} "
          f"{'time_s':>8} {'ratio':>6} {'worst':>6} {'bad':>4} {'ms/wp':>6}")
    rng = np.random.default_rng(lim["seed"])
    for n in lim["counts"]:
        wp = noisy_line(n, rng)
        bound, _ = lower_bound(wp, lim["vmax"], lim["amax"], lim["ratio"])
        print(f"  {'noisy':>6} {n:>9} {'':>8} {bound:>8.3f} {'':>6}  {'':<8} "
              f"{_tolerance_cells(wp, lim, lim['step_deg'], bound)}")


def main(argv):
    ap = argparse.ArgumentParser(prog="python -m parablend bench", description=__doc__.split("\n")[0])
    ap.add_argument("--plan", default="build/host/parablend-plan", help="the C CLI")
    ap.add_argument("--cases", type=int, default=300, help="random cases")
    ap.add_argument("--seed", type=int, action="append",
                    help="seed of a random set, repeatable (default: 1 and 2, the second one untuned)")
    ap.add_argument("--check", action="store_true", help="also run the invariant checks on each case")
    args = ap.parse_args(argv)
    if not os.access(args.plan, os.X_OK):
        print(f"parablend bench: {args.plan} not found or not executable (make host)", file=sys.stderr)
        return EXIT_USAGE
    start = time.monotonic()
    try:
        paper_report(args.plan)
        ok = all([random_report(args.plan, args.cases, seed, args.check) for seed in args.seed or [1, 2]])
        dense_report(args.plan)
    except RuntimeError as exc:
        print(f"parablend bench: {exc}", file=sys.stderr)
        return EXIT_ERROR
    print(f"  ({time.monotonic() - start:.1f} s)")
    return EXIT_OK if ok else EXIT_ERROR
