"""Verify a recorded setpoint stream: against the reference profile and on its own.

``python -m parablend verify RECORDING.csv WAYPOINTS.csv --vmax .. --amax .. [--jmax ..]
--ratio .. --rate .. [--min-ramp-ticks N] [--wire | --exact | --tol-pos D --tol-vel V --tol-acc A]
[--tolerance DEG]``

Why two verdicts: the reference (parablend.reference.plan, the independent
numpy planner) says whether the stream is *the* profile of docs/algorithm.md;
the invariants (parablend.verify.checks) say whether it is a *safe* one (limits,
waypoints, no overshoot, ...) without trusting any planner. A recording that
deviates from the reference but keeps every invariant is a planner
disagreement; one that breaks an invariant is a fault, whoever made it.

Tolerances. ``--wire`` (the default) is for recordings of the CAN stream:
the reference must be matched to 1e-4 deg, 1e-3 deg/s, 1e-2 deg/s^2 (the
requirement docs/protocol.md sec. 4 sizes the LSBs for), and the invariants
allow one LSB of each signal (checks.WIRE) and the float core's 1e-5
relative rounding of the limits. ``--exact`` is for the planner's own CSV:
1e-9 deg (the agreement docs/algorithm.md requires of the two
implementations), 1e-9 deg/s and 1e-8 deg/s^2 (the C planner and the
reference differ by at most 1.4e-13 deg/s and 5.7e-12 deg/s^2 over
tests/vectors), with exact values for the invariants. ``--tol-*`` override
the reference tolerances.

Path tolerance. ``--tolerance DEG`` (DEG > 0) checks a recording planned
under a path tolerance (issue 11): the first and last waypoint exact, at
rest, on a tick; every tick within DEG of the waypoint polyline; every inner
waypoint passed within DEG, in order (parablend.verify.path_tolerance, kinds
"path" and "pass"), in place of the checks that need each waypoint on a
common tick (checks.INNER_KINDS). Every limit is checked as without it. The
reference plans exact waypoints only, so there is no reference comparison
then (the summary says so, and ``--tol-*`` are unused). 0, the default,
keeps the checks above.

Tick 0. The device never sends tick 0 (the start point at rest, Seq 0):
its first setpoint is tick 1, and tick n is at t = n / RateHz
(docs/protocol.md, SETPOINT). A recording whose first row is at t = 1 / rate
is taken as such: the start at rest on the first waypoint is prepended as
tick 0 (the summary says so), and every check runs as for a full one. A
recording that starts anywhere else is checked as it is.

Output: one line per violation (kind, joint, tick, value, limit; at most
``--max-lines``, 0 = all), then a summary table of the counts per kind.
Exit status: 0 clean, 1 any violation, 2 a bad file or argument (one line
on stderr naming it).
"""
import argparse
import collections
import re
import sys

import numpy as np

from .. import reference
from ..exits import EXIT_ERROR, EXIT_OK, EXIT_USAGE
from ..io.limits import parse_limits
from ..io.trajectory_csv import Trajectory, read_trajectory
from ..io.waypoint_csv import InputError
from ..io.waypoint_csv import read_waypoint_lists as read_waypoint_rows
from . import checks, path_tolerance

Tolerance = collections.namedtuple("Tolerance", "pos_deg vel_deg_s acc_deg_s2")
WIRE_TOL = Tolerance(1e-4, 1e-3, 1e-2)
EXACT_TOL = Tolerance(1e-9, 1e-9, 1e-8)
#: Kinds of the comparison with the reference ("ticks": the tick counts differ).
REF_KINDS = ("ticks", "ref_q", "ref_v", "ref_a")
KINDS = checks.KINDS + REF_KINDS
#: Kinds under a path tolerance (module doc).
PATH_KINDS = tuple(k for k in checks.KINDS if k not in checks.INNER_KINDS) + path_tolerance.KINDS


def with_tick0(traj, start, rate):
    """(trajectory, added): the recording with tick 0, the start at rest on
    ``start``, prepended if its first row is tick 1 (t = 1 / rate within
    1e-3 of a tick, as the device records); else (traj, False) unchanged."""
    t = np.asarray(traj.t, dtype=float)
    dt = 1.0 / rate
    if len(t) == 0 or abs(t[0] - dt) > 1e-3 * dt:
        return traj, False
    q0 = np.asarray(start, dtype=float)[None, :]
    rest = np.zeros_like(q0)
    return Trajectory(np.concatenate([[0.0], t]), *(np.vstack([x0, np.asarray(x, dtype=float)]) for x0, x in
                                                   ((q0, traj.q), (rest, traj.v), (rest, traj.a)))), True


def compare_with_reference(traj, ref, tol):
    """Violations of |recording - reference| > tol, tick by tick and joint by joint.

    Tick counts that differ give one "ticks" violation (value: recorded
    ticks, limit: reference ticks); the common prefix is still compared, so a
    dropped tick shows where the streams part.
    """
    out = []
    n_rec, n_ref = len(traj.t), len(ref.t)
    if n_rec != n_ref:
        out.append(checks.Violation("ticks", 0, min(n_rec, n_ref), float(n_rec), float(n_ref)))
    n = min(n_rec, n_ref)
    for kind, name, limit in (("ref_q", "q", tol.pos_deg), ("ref_v", "v", tol.vel_deg_s),
                              ("ref_a", "a", tol.acc_deg_s2)):
        err = np.abs(np.asarray(getattr(traj, name))[:n] - np.asarray(getattr(ref, name))[:n])
        for i, j in zip(*np.nonzero(err > limit)):
            out.append(checks.Violation(kind, int(j) + 1, int(i), float(err[i, j]), float(limit)))
    return out


def verify(traj, waypoints, speeds, vmax, amax, jmax=0.0, ratio=0.8, rate=1000, min_ramp_ticks=4,
           wire=True, tol=None, tolerance_deg=0.0):
    """Reference comparison plus invariants. Returns (violations, summary dict).

    waypoints K x N, speeds length K (0/NaN = none) or None; limits scalars or
    per joint. ``wire`` picks the tolerances (see the module doc); ``tol``, a
    Tolerance, overrides the reference ones. A recording from tick 1 gets
    its tick 0 (with_tick0). The summary is checks.check's with
    "reference_ticks", "tolerance" and "tick0_added" added. ``tolerance_deg``
    > 0: the path tolerance of the module doc instead ("reference_ticks"
    None, "path" path_tolerance.check_path's info, "kinds" the kinds
    checked).
    """
    wp = np.atleast_2d(np.asarray(waypoints, dtype=float))
    n = wp.shape[1]
    if traj.q.shape[1] != n:
        raise ValueError(f"the recording has {traj.q.shape[1]} joints, the waypoints {n}")
    lim = {k: np.broadcast_to(np.asarray(x, dtype=float), (n,)) for k, x in
           (("vmax", vmax), ("amax", amax), ("jmax", jmax))}
    tol = tol or (WIRE_TOL if wire else EXACT_TOL)
    if not (tolerance_deg >= 0 and np.isfinite(tolerance_deg)):
        raise ValueError(f"--tolerance must be a finite number >= 0, got {tolerance_deg!r}")
    traj, tick0_added = with_tick0(traj, wp[0], rate)
    if tolerance_deg > 0:
        return _verify_path(traj, wp, lim, rate, wire, tol, tolerance_deg, tick0_added)
    ref = reference.plan(wp, speeds, vmax=lim["vmax"], amax=lim["amax"], jmax=lim["jmax"], ratio=ratio,
                         rate_hz=rate, min_ramp_ticks=min_ramp_ticks)
    violations, summary = checks.check(traj, wp, lim["vmax"], lim["amax"], rate, lim["jmax"],
                                       rtol=checks.WIRE_RTOL if wire else 1e-9,
                                       resolution=checks.WIRE if wire else checks.EXACT)
    violations += compare_with_reference(traj, ref, tol)
    summary["reference_ticks"] = len(ref.t)
    summary["tolerance"] = tol
    summary["tick0_added"] = tick0_added
    summary["counts"] = {k: sum(1 for x in violations if x.kind == k) for k in KINDS}
    summary["kinds"] = KINDS
    return violations, summary


def _verify_path(traj, wp, lim, rate, wire, tol, tolerance_deg, tick0_added):
    """verify() under a path tolerance: the invariants without INNER_KINDS,
    then the path and the passes (module doc)."""
    res = checks.WIRE if wire else checks.EXACT
    violations, summary = checks.check(traj, wp, lim["vmax"], lim["amax"], rate, lim["jmax"],
                                       rtol=checks.WIRE_RTOL if wire else 1e-9, resolution=res,
                                       inner_exact=False)
    more, info = path_tolerance.check_path(traj.q, wp, tolerance_deg, res.q_deg)
    violations += more
    summary.update(reference_ticks=None, tolerance=tol, tick0_added=tick0_added, path=info,
                   tolerance_deg=float(tolerance_deg), kinds=PATH_KINDS)
    summary["counts"] = {k: sum(1 for x in violations if x.kind == k) for k in PATH_KINDS}
    return violations, summary


def format_summary(violations, summary):
    """The summary table: per kind, the count and the worst value beside its limit."""
    tol = summary["tolerance"]
    if summary.get("path") is not None:
        head = [f"{summary['ticks']} ticks, {summary['duration_s']:.6f} s; no reference comparison "
                f"(the reference plans exact waypoints only)"]
        head += path_tolerance.format_info(summary["path"], summary["tolerance_deg"])
    else:
        head = [f"{summary['ticks']} ticks ({summary['reference_ticks']} in the reference), "
                f"{summary['duration_s']:.6f} s, waypoint ticks {summary['waypoint_ticks']}",
                f"reference tolerance {tol.pos_deg:g} deg, {tol.vel_deg_s:g} deg/s, {tol.acc_deg_s2:g} deg/s^2"]
    if summary.get("tick0_added"):
        head.append("the recording starts at tick 1 (t = 1/rate): tick 0, the start at rest, added")
    return "\n".join(head + checks.table_lines(violations, summary, summary.get("kinds", KINDS)))


def verify_files(rec_path, wp_path, vmax, amax, jmax=0.0, ratio=0.8, rate=1000, min_ramp_ticks=4,
                 wire=True, tol=None, tolerance_deg=0.0):
    """Reads both files and verifies. Returns (violations, summary text).

    Limits: scalars, per-joint sequences, or the CLI's "V" / "V1,..,VN"
    strings. Raises ValueError (RecordingError, or with the waypoint file's
    line) for a file that cannot be read.
    """
    try:
        rows, speeds = read_waypoint_rows(wp_path)
    except InputError as exc:
        raise ValueError(str(exc)) from None
    traj = read_trajectory(rec_path)
    n = len(rows[0])
    lim = [parse_limits(x, n) if isinstance(x, str) else x for x in (vmax, amax, jmax)]
    violations, summary = verify(traj, rows, speeds, *lim, ratio=ratio, rate=rate,
                                 min_ramp_ticks=min_ramp_ticks, wire=wire, tol=tol, tolerance_deg=tolerance_deg)
    return violations, format_summary(violations, summary)


def _positive(text):
    x = float(text)
    if not x > 0:
        raise argparse.ArgumentTypeError(f"must be > 0: '{text}'")
    return x


def _tolerance(text):
    try:
        x = float(text)
    except ValueError:
        x = float("nan")
    if not (x >= 0 and np.isfinite(x)):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0: '{text}'")
    return x


def main(argv):
    ap = argparse.ArgumentParser(prog="python -m parablend verify", description=__doc__.split("\n")[0])
    checks.add_file_and_limit_arguments(ap, "recording")
    ap.add_argument("--ratio", type=float, required=True, help="constant-acceleration ratio r")
    ap.add_argument("--rate", type=int, required=True, help="servo rate, Hz")
    ap.add_argument("--min-ramp-ticks", type=int, default=4, help="as given to the planner")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--wire", dest="wire", action="store_true", default=True,
                      help="a recording of the CAN stream (default)")
    mode.add_argument("--exact", dest="wire", action="store_false", help="the planner's own CSV")
    ap.add_argument("--tol-pos", type=_positive, help="deg, against the reference")
    ap.add_argument("--tol-vel", type=_positive, help="deg/s, against the reference")
    ap.add_argument("--tol-acc", type=_positive, help="deg/s^2, against the reference")
    ap.add_argument("--tolerance", type=_tolerance, default=0.0, metavar="DEG",
                    help="path tolerance, deg: inner waypoints within DEG of the polyline (0: exact, the default)")
    ap.add_argument("--max-lines", type=int, default=200, help="violation lines to print (0 = all)")
    args = ap.parse_args(argv)
    base = WIRE_TOL if args.wire else EXACT_TOL
    tol = Tolerance(args.tol_pos or base.pos_deg, args.tol_vel or base.vel_deg_s, args.tol_acc or base.acc_deg_s2)
    try:
        violations, text = verify_files(args.recording, args.waypoints, args.vmax, args.amax, args.jmax,
                                        args.ratio, args.rate, args.min_ramp_ticks, args.wire, tol,
                                        args.tolerance)
    except (OSError, ValueError, reference.PlanError) as exc:
        msg = re.sub(r"\s+", " ", str(exc)).strip()
        print(f"parablend verify: {msg}", file=sys.stderr)
        return EXIT_USAGE
    shown = violations if args.max_lines <= 0 else violations[:args.max_lines]
    for x in shown:
        print(checks.format_violation(x))
    if len(shown) < len(violations):
        print(f"... {len(violations) - len(shown)} more violations (--max-lines 0 prints all)")
    print(text)
    return EXIT_ERROR if violations else EXIT_OK


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
