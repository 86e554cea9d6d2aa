"""Our planner beside the planners users would pick instead, on the same waypoints.

``python -m parablend compare [--cases N --seed S] [--plan build/host/parablend-plan] [--dense]``

Why: the paper compares with MATLAB's cubicpolytraj only, and reports
times that its own limits do not allow (docs/algorithm.md sec. 5); this
measures every method the same way. Methods (parablend.baselines):
cubicpolytraj with zero via velocities and with via velocities from the
slopes, trapveltraj (stopping at each waypoint), each timed as short as the
velocity limit allows ("v") and as short as both limits allow ("v+a"), and
Ruckig segment by segment, with our via velocities as targets and rest to
rest, at the peak jerk our profile reaches.

Every method is sampled at the servo rate (t = i / rate, plus its end
time); from the samples:

- T_s: total time; T/LB: T over parablend.verify.bound's lower bound for our
  profile family (mean acceleration (1+r)/2 amax, so a method using the full
  amax all along may go below 1); T/LB1: over the same bound with the full
  amax (r -> 1), which bounds every method here that keeps |v| <= vmax,
  |a| <= amax (they all rest where a joint reverses or holds);
- peak |v|, |a| and |jerk| per joint; jerk is the sampled (a[i+1] - a[i]) /
  dt, what a servo fed at that rate sees, so an acceleration jump of the
  cubics counts as jump / dt; RMS jerk over all joints and samples;
- over_v, over_a: samples x joints beyond vmax, amax (relative 1e-9);
- overshoot: the largest excursion of a joint beyond the span of its
  segment's two waypoints, deg.

Without --cases: the paper case (formula (2), tests/vectors/paper_formula2.csv,
10 deg/s, 20 deg/s^2, r 0.8, 1 kHz). With --cases N: also N seeded random
cases (parablend.dev.bench.random_case): per method the mean and the worst of
T/LB, peak jerk and RMS jerk, the violations, and the worst overshoot.

With --dense (needs --plan): issue 11's dense paths, the waypoints a grid
planner gives. Rows: parablend.dev.astar's scenario at the grid steps of
bench.ASTAR_STEPS_DEG (5, 2.5, 1, 0.5 deg; same start, goal and box), and
bench's straight line of 1,000 steps of 0.25 deg, with the limits bench
uses for them. Methods: ours (the C CLI, every waypoint exact); ours with
``--tolerance`` = the grid step, run only when the CLI's --help offers it
(until then the row says n/a: no number stands for a planner that does not
exist yet); the numpy reference's path-tolerance mode (docs/algorithm.md
sec. 7, parablend.reference.tolerance) with the same tolerance, which
defines what the C is to plan with it; justblend's trapezoid and S-curve with blended corners, blend
radius = the grid step (parablend.baselines.justblend_blend); Ruckig at rest
at every waypoint. The S-curve and Ruckig get our peak sampled jerk, per
joint, as above. Per row and method: waypoints, T_s, T over the
exact-waypoint lower bound of our family (a method that cuts corners, or
uses the full amax, can go below 1: the bound is of exact waypoints), the
largest distance of a sample from the waypoint polyline and the farthest an
inner waypoint is passed (parablend.verify.polyline, deg), the samples
beyond vmax or amax, and the peak sampled jerk.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from parablend import reference
from parablend.baselines import cubicpolytraj as cubic
from parablend.baselines import trapveltraj as trap
from parablend.baselines.motion import Samples, sample
from parablend.baselines.justblend_blend import justblend_motion
from parablend.baselines.ruckig_otg import RuckigError, ruckig_segments
from parablend.dev import astar, bench
from parablend.exits import EXIT_ERROR, EXIT_OK, EXIT_USAGE
from parablend.io.trajectory_csv import read_trajectory
from parablend.io.waypoint_csv import read_waypoints
from parablend.verify import polyline
from parablend.verify.bound import lower_bound

OURS = "parablend (ours)"
METHODS = (OURS, "cubic zero-v, v", "cubic zero-v, v+a", "cubic slope-v, v", "cubic slope-v, v+a",
           "trapvel, v", "trapvel, v+a", "ruckig via-v", "ruckig rest")
LIMIT_RTOL = 1e-9


def ours(wp, lim, plan=None):
    """Our profile as Samples: the numpy reference, or the C CLI ``plan``."""
    if plan:
        path = lim.get("wp_csv")
        traj = read_trajectory(bench.run_plan(plan, path, lim["vmax"], lim["amax"], lim["ratio"], lim["rate"]))
        ticks = np.array(_waypoint_ticks(traj.q, wp))
        return Samples(traj.t, traj.q, traj.v, traj.a, ticks / lim["rate"])
    ref = reference.plan(wp, vmax=lim["vmax"], amax=lim["amax"], ratio=lim["ratio"], rate_hz=int(lim["rate"]))
    return Samples(ref.t, ref.q, ref.v, ref.a, ref.waypoint_ticks / float(ref.rate_hz))


def _waypoint_ticks(q, wp):
    from parablend.verify.checks import waypoint_ticks
    return waypoint_ticks(q, wp, 1e-6)


def sampled_jerk(s):
    """(S-1) x N sampled jerk (a[i+1] - a[i]) / (t[i+1] - t[i])."""
    return np.diff(s.a, axis=0) / np.diff(s.t)[:, None]


def peak_jerk(s):
    """Per joint, the largest sampled |jerk| of s (a joint that never jerks
    gets the largest of the others): the jerk limit the jerk-limited
    baselines are given, so that they are compared at our jerk."""
    jerk = np.max(np.abs(sampled_jerk(s)), axis=0)
    return np.where(jerk > 0, jerk, np.max(jerk))


def run_methods(wp, lim, plan=None):
    """{method: Samples or an error string}, all sampled at lim["rate"]."""
    vmax, amax, rate = lim["vmax"], lim["amax"], lim["rate"]
    out = {OURS: ours(wp, lim, plan)}
    mine = out[OURS]
    for rule in cubic.VIA_RULES:
        for tag, a in (("v", None), ("v+a", amax)):
            T = cubic.shortest_time_points(wp, vmax, a, rule)
            out[f"cubic {rule.replace('slopes', 'slope')}-v, {tag}"] = sample(cubic.cubicpolytraj(wp, T, rule), rate)
    out["trapvel, v"] = sample(trap.trapveltraj(wp, vmax, None, "vmax"), rate)
    out["trapvel, v+a"] = sample(trap.trapveltraj(wp, vmax, amax, "both"), rate)
    jerk = peak_jerk(mine)
    idx = np.round(mine.waypoint_times_s * rate).astype(int)
    via = mine.v[idx]
    for name, vel in (("ruckig via-v", via), ("ruckig rest", np.zeros_like(via))):
        try:
            out[name] = sample(ruckig_segments(wp, vel, vmax, amax, jerk, name), rate)
        except RuckigError as exc:
            out[name] = str(exc)
    return out


def overshoot_deg(s, wp):
    """Largest excursion beyond [min, max] of a segment's two waypoints, deg."""
    worst = 0.0
    tw = s.waypoint_times_s
    for k in range(1, len(wp)):
        sel = (s.t >= tw[k - 1] - 1e-12) & (s.t <= tw[k] + 1e-12)
        if not sel.any():
            continue
        q = s.q[sel]
        lo, hi = np.minimum(wp[k - 1], wp[k]), np.maximum(wp[k - 1], wp[k])
        worst = max(worst, float(np.max(np.maximum(lo - q, q - hi))))
    return max(worst, 0.0)


def limit_violations(s, lim):
    """(over_v, over_a): samples x joints of s beyond vmax, amax (relative LIMIT_RTOL)."""
    n = s.q.shape[1]
    vmax = np.broadcast_to(np.asarray(lim["vmax"], dtype=float), (n,))
    amax = np.broadcast_to(np.asarray(lim["amax"], dtype=float), (n,))
    return (int(np.sum(np.abs(s.v) > vmax * (1 + LIMIT_RTOL))),
            int(np.sum(np.abs(s.a) > amax * (1 + LIMIT_RTOL))))


def metrics(s, wp, lim, bounds):
    """The measures of the module doc for one method's Samples."""
    n = wp.shape[1]
    jerk = sampled_jerk(s)
    total = float(s.t[-1])
    lb, lb1 = bounds
    over_v, over_a = limit_violations(s, lim)
    return {
        "total_s": total,
        "t_lb": total / lb if lb > 0 else 1.0,
        "t_lb1": total / lb1 if lb1 > 0 else 1.0,
        "peak_v": np.max(np.abs(s.v), axis=0),
        "peak_a": np.max(np.abs(s.a), axis=0),
        "peak_jerk": np.max(np.abs(jerk), axis=0) if len(jerk) else np.zeros(n),
        "rms_jerk": float(np.sqrt(np.mean(jerk ** 2))) if len(jerk) else 0.0,
        "over_v": over_v,
        "over_a": over_a,
        "overshoot": overshoot_deg(s, wp),
        "waypoint_times_s": s.waypoint_times_s,
    }


def bounds_for(wp, lim):
    """(bound of our family at the case's r, bound with the full amax)."""
    lb, _ = lower_bound(wp, lim["vmax"], lim["amax"], lim["ratio"])
    r1 = 0.9999  # abar = (1 + r)/2 amax' = amax exactly
    lb1, _ = lower_bound(wp, lim["vmax"], np.asarray(lim["amax"], dtype=float) * 2 / (1 + r1), r1)
    return lb, lb1


def compare_case(wp, lim, plan=None):
    """{method: metrics dict or error string} for one problem."""
    bounds = bounds_for(wp, lim)
    return {name: (s if isinstance(s, str) else metrics(s, wp, lim, bounds))
            for name, s in run_methods(wp, lim, plan).items()}, bounds


def format_case_table(results, bounds):
    """The table of one case: a summary (max over joints) and a per-joint table."""
    lines = [f"lower bound LB {bounds[0]:.4f} s (our family, r), LB1 {bounds[1]:.4f} s (full amax)",
             f"{'method':<20} {'T_s':>7} {'T/LB':>6} {'T/LB1':>6} {'max|v|':>7} {'max|a|':>7} "
             f"{'max|jerk|':>10} {'rms jerk':>9} {'over_v':>7} {'over_a':>7} {'overshoot':>9}"]
    for name in METHODS:
        m = results.get(name)
        if isinstance(m, str):
            lines.append(f"{name:<20} failed: {m}")
            continue
        if m is None:
            continue
        lines.append(f"{name:<20} {m['total_s']:>7.3f} {m['t_lb']:>6.3f} {m['t_lb1']:>6.3f} "
                     f"{np.max(m['peak_v']):>7.2f} {np.max(m['peak_a']):>7.2f} {np.max(m['peak_jerk']):>10.0f} "
                     f"{m['rms_jerk']:>9.1f} {m['over_v']:>7d} {m['over_a']:>7d} {m['overshoot']:>9.4f}")
    lines.append("")
    lines.append(f"{'per joint':<20} {'peak |v| q1..q4 deg/s':<28} {'peak |a| q1..q4 deg/s^2':<28} "
                 f"peak |jerk| q1..q4 deg/s^3")
    fmt = lambda arr, w, p: " ".join(f"{x:{w}.{p}f}" for x in arr)  # noqa: E731
    for name in METHODS:
        m = results.get(name)
        if isinstance(m, dict):
            lines.append(f"{name:<20} {fmt(m['peak_v'], 6, 2):<28} {fmt(m['peak_a'], 6, 2):<28} "
                         f"{fmt(m['peak_jerk'], 6, 0)}")
    return "\n".join(lines)


def paper_case(plan=None):
    """(wp, lim, results, bounds) of the paper's benchmark."""
    wp, _ = read_waypoints(bench.PAPER_CSV)
    lim = dict(bench.PAPER_LIMITS, wp_csv=bench.PAPER_CSV)
    results, bounds = compare_case(wp, lim, plan)
    return wp, lim, results, bounds


def random_set(n_cases, seed):
    """Per method, lists of the measures over the seeded random cases."""
    rng = np.random.default_rng(seed)
    agg = {name: [] for name in METHODS}
    for _ in range(n_cases):
        case = bench.random_case(rng)
        lim = {k: case[k] for k in ("vmax", "amax", "ratio", "rate")}
        results, _ = compare_case(case["wp"], lim)
        for name in METHODS:
            agg[name].append(results[name])
    return agg


def format_random_table(agg, n_cases, seed):
    lines = [f"random set: {n_cases} cases, seed {seed} (parablend.dev.bench.random_case); "
             "mean / worst over the cases",
             f"{'method':<20} {'T/LB mean':>9} {'worst':>6} {'T/LB1 mean':>10} {'peak jerk mean':>14} "
             f"{'worst':>8} {'rms jerk mean':>13} {'viol cases':>10} {'overshoot worst':>15} {'failed':>6}"]
    for name in METHODS:
        ok = [m for m in agg[name] if isinstance(m, dict)]
        failed = len(agg[name]) - len(ok)
        if not ok:
            lines.append(f"{name:<20} failed in all {failed} cases")
            continue
        tl = np.array([m["t_lb"] for m in ok])
        tl1 = np.array([m["t_lb1"] for m in ok])
        pj = np.array([np.max(m["peak_jerk"]) for m in ok])
        rj = np.array([m["rms_jerk"] for m in ok])
        viol = sum(1 for m in ok if m["over_v"] or m["over_a"])
        ov = max(m["overshoot"] for m in ok)
        lines.append(f"{name:<20} {tl.mean():>9.3f} {tl.max():>6.3f} {tl1.mean():>10.3f} {pj.mean():>14.0f} "
                     f"{pj.max():>8.0f} {rj.mean():>13.1f} {viol:>10d} {ov:>15.4f} {failed:>6d}")
    lines.append("viol cases: cases with any sample beyond vmax or amax")
    return "\n".join(lines)


# --- dense paths (issue 11) -------------------------------------------------

OURS_TOL = "ours, tolerance = grid step"
REF_TOL = "reference, tolerance = grid step"
JB_TRAP, JB_SCURVE = "justblend trapezoid", "justblend s-curve"
RUCKIG_REST = "ruckig rest"
DENSE_METHODS = (OURS, OURS_TOL, REF_TOL, JB_TRAP, JB_SCURVE, RUCKIG_REST)
NO_TOLERANCE = "n/a (no --tolerance yet)"


def dense_rows():
    """(label, waypoints, limits, grid step deg) of issue 11's table: the A*
    scenario of parablend.dev.astar at bench.ASTAR_STEPS_DEG, and bench's
    straight line (its step is its grid step)."""
    rows = [(f"A* {h:g} deg", astar.scenario_path(h), bench.ASTAR_LIMITS, h) for h in bench.ASTAR_STEPS_DEG]
    rows.append((f"line {bench.LINE['step_deg']:g} deg", bench.straight_line(), bench.LINE, bench.LINE["step_deg"]))
    return rows


def has_tolerance(plan):
    """Whether the C CLI's --help offers --tolerance."""
    res = subprocess.run([plan, "--help"], capture_output=True, check=False)
    return b"--tolerance" in res.stdout + res.stderr


def ours_with_tolerance(plan, wp_csv, lim, tolerance_deg):
    """Samples of the C CLI planning with --tolerance (scalar limits)."""
    args = [x for k in ("vmax", "amax", "ratio", "rate") for x in (f"--{k}", f"{lim[k]:.17g}")]
    res = subprocess.run([plan, *args, "--tolerance", f"{tolerance_deg:.17g}", wp_csv], capture_output=True,
                         check=False)
    if res.returncode != 0:
        raise RuntimeError(f"{plan} --tolerance: exit {res.returncode}: {res.stderr.decode().strip()}")
    traj = read_trajectory(res.stdout)
    return Samples(traj.t, traj.q, traj.v, traj.a, np.array([0.0, traj.t[-1]]))


def reference_with_tolerance(wp, lim, tolerance_deg):
    """Samples of the numpy reference's path-tolerance mode (scalar limits)."""
    traj = bench.reference_tolerance(wp, lim, tolerance_deg)
    return Samples(traj.t, traj.q, traj.v, traj.a, np.array([0.0, traj.t[-1]]))


def run_dense_methods(wp, lim, step_deg, plan, wp_csv, tolerance):
    """{method: Samples, or a string: why there is none} for one dense row."""
    out = {OURS: ours(wp, dict(lim, wp_csv=wp_csv), plan)}
    out[OURS_TOL] = NO_TOLERANCE
    if tolerance:
        try:
            out[OURS_TOL] = ours_with_tolerance(plan, wp_csv, lim, step_deg)
        except RuntimeError as exc:
            out[OURS_TOL] = f"failed: {exc}"
    out[REF_TOL] = reference_with_tolerance(wp, lim, step_deg)
    jerk = peak_jerk(out[OURS])
    for name, jmax in ((JB_TRAP, None), (JB_SCURVE, jerk)):
        try:
            out[name] = sample(justblend_motion(wp, lim["vmax"], lim["amax"], step_deg, jmax, name), lim["rate"])
        except ValueError as exc:  # justblend.ValidationError
            out[name] = f"failed: {exc}"
    try:
        out[RUCKIG_REST] = sample(ruckig_segments(wp, np.zeros_like(wp), lim["vmax"], lim["amax"], jerk,
                                                  RUCKIG_REST), lim["rate"])
    except RuckigError as exc:
        out[RUCKIG_REST] = f"failed: {exc}"
    return out


def dense_metrics(s, wp, lim, bound_s):
    """Time, time / bound, the largest distance of a sample from the waypoint
    polyline, the farthest an inner waypoint is passed, the limit violations."""
    over_v, over_a = limit_violations(s, lim)
    passes = polyline.waypoint_pass_deg(s.q, wp[1:-1]) if len(wp) > 2 else np.zeros(1)
    return {"total_s": float(s.t[-1]), "t_lb": float(s.t[-1]) / bound_s,
            "dev_deg": float(np.max(polyline.distance_to_polyline(s.q, wp))),
            "pass_deg": float(np.max(passes)), "over_v": over_v, "over_a": over_a,
            "peak_jerk": float(np.max(np.abs(sampled_jerk(s))))}


def dense_table(plan):
    """The lines of issue 11's dense-path table, planned by the C CLI plan."""
    tolerance = has_tolerance(plan)
    a, line = bench.ASTAR_LIMITS, bench.LINE
    lines = [f"dense paths (issue 11): A* of parablend.dev.astar (weighted 1.5), vmax {a['vmax']:g}, "
             f"amax {a['amax']:g}, r {a['ratio']:g}, {a['rate']:g} Hz; line: {line['n']} steps of "
             f"{line['step_deg']:g} deg, vmax {line['vmax']:g}, amax {line['amax']:g}, r {line['ratio']:g}, "
             f"{line['rate']:g} Hz",
             "T/LB: over the exact-waypoint lower bound (parablend.verify.bound, our family at r); dev: largest "
             "distance of a sample from the waypoint polyline, deg; pass: farthest an inner waypoint is passed "
             "(chords between samples), deg; limits: samples x joints beyond vmax, amax; jerk: largest sampled "
             "|jerk| (as above), deg/s^3; justblend blend radius "
             "and our tolerance = the grid step; justblend s-curve and ruckig at our peak jerk",
             f"{'row':<15} {'wps':>5} {'method':<33} {'T_s':>8} {'T/LB':>6} {'dev':>7} {'pass':>7} "
             f"{'limits':>8} {'jerk':>9}"]
    with tempfile.TemporaryDirectory() as tmp:
        wp_csv = os.path.join(tmp, "wp.csv")
        for label, wp, lim, step in dense_rows():
            bench.write_waypoints(wp_csv, wp)
            bound_s, _ = lower_bound(wp, lim["vmax"], lim["amax"], lim["ratio"])
            for name, s in run_dense_methods(wp, lim, step, plan, wp_csv, tolerance).items():
                head = f"{label:<15} {len(wp):>5} {name:<33}"
                if isinstance(s, str):
                    lines.append(f"{head} {s}")
                    continue
                m = dense_metrics(s, wp, lim, bound_s)
                held = "held" if m["over_v"] == m["over_a"] == 0 else f"{m['over_v']}v {m['over_a']}a"
                lines.append(f"{head} {m['total_s']:>8.3f} {m['t_lb']:>6.3f} {m['dev_deg']:>7.4f} "
                             f"{m['pass_deg']:>7.4f} {held:>8} {m['peak_jerk']:>9.0f}")
    return lines


def main(argv):
    ap = argparse.ArgumentParser(prog="python -m parablend compare", description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=0, help="random cases (0: the paper case only)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random set")
    ap.add_argument("--plan", default=None, help="use this C CLI for our profile of the paper case "
                                                 "(default: the numpy reference)")
    ap.add_argument("--dense", action="store_true", help="also issue 11's dense-path table (A* paths, a "
                    "1,000-waypoint line), ours planned by the C CLI of --plan")
    args = ap.parse_args(argv)
    if args.dense and not (args.plan and os.access(args.plan, os.X_OK)):
        print("parablend compare: --dense needs --plan with the C CLI (make host)", file=sys.stderr)
        return EXIT_USAGE
    start = time.monotonic()
    try:
        _, lim, results, bounds = paper_case(args.plan)
    except (OSError, RuntimeError, ValueError) as exc:
        print(f"parablend compare: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"paper case: formula (2), vmax {lim['vmax']:g} deg/s, amax {lim['amax']:g} deg/s^2, "
          f"r {lim['ratio']:g}, {lim['rate']:g} Hz")
    print(format_case_table(results, bounds))
    if args.cases > 0:
        print()
        print(format_random_table(random_set(args.cases, args.seed), args.cases, args.seed))
    if args.dense:
        print()
        try:
            print("\n".join(dense_table(args.plan)))
        except RuntimeError as exc:
            print(f"parablend compare: {exc}", file=sys.stderr)
            return EXIT_ERROR
    print(f"({time.monotonic() - start:.1f} s)")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
