"""A trajectory against the waypoint polyline under a path tolerance (issue 11).

``parablend verify --tolerance DEG`` (parablend.verify.verify) uses this in
place of the checks that need every waypoint on a common tick. The contract
of a path tolerance DEG > 0 (issue 11, "A path tolerance"):

- the first and the last waypoint are reached exactly, at rest, on a tick:
  checks.check's "start" and "end", unchanged;
- ``path``: every tick within DEG of the polyline through the waypoints
  (Euclidean distance in joint space, deg; parablend.verify.polyline);
- ``pass``: every inner waypoint passed within DEG, in order, on the chords
  between ticks (polyline.pass_in_order: a waypoint passed at speed between
  two ticks counts as passed).

Nothing else about the inner waypoints is required: a grid staircase or a
reversal may be smoothed, so a joint may overshoot a waypoint's coordinate or
never stop at a reversal, as long as the path stays within DEG.

Resolution. A recording of the CAN stream holds each q to within eq per
joint (checks.WIRE), so a recorded point is within sqrt(N) eq of the true one
(Euclidean, N joints) and both limits grow by that (2.0e-4 deg for 4 joints
on the wire, 0 for the planner's own CSV).

Violations (checks.Violation, joint 0: they concern no single joint):
``path`` tick i, value its distance, limit DEG (+ resolution); ``pass`` tick
the sample nearest to the waypoint where the search for it started, value the
closest approach from there on, limit the same. The summary ("path" below)
names the worst tick, its distance and its nearest waypoint segment.
"""
import numpy as np

from . import polyline
from .checks import Violation

KINDS = ("path", "pass")


def check_path(q, waypoints, tolerance_deg, q_res_deg=0.0):
    """(violations, info) of the samples q (S x N) against the waypoints
    (K x N) under tolerance_deg > 0. info: "limit_deg" (the tolerance plus
    the resolution term), "worst_tick", "worst_deg", "worst_segment" (k of
    P_k-P_k+1), "passed" (inner waypoints passed in order), "inner",
    "missed" (indices of the waypoints not passed), "worst_pass_deg" (the
    farthest closest-approach among the inner waypoints, in order)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    wp = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if not tolerance_deg > 0 or not np.isfinite(tolerance_deg):
        raise ValueError(f"path tolerance must be a finite number > 0, got {tolerance_deg!r}")
    limit = float(tolerance_deg) + np.sqrt(q.shape[1]) * float(q_res_deg)
    out = []
    dist = polyline.distance_to_polyline(q, wp)
    for i in np.flatnonzero(dist > limit):
        out.append(Violation("path", 0, int(i), float(dist[i]), limit))
    worst = int(np.argmax(dist))
    _, segment = polyline.nearest_segment(q[worst], wp)
    passes = polyline.pass_in_order(q, wp, limit)
    missed = []
    chord_from = 0
    for k, (chord, closest) in enumerate(passes, start=1):
        if chord < 0:
            missed.append(k)
            out.append(Violation("pass", 0, chord_from, closest, limit))
        else:
            chord_from = chord
    info = {
        "limit_deg": limit,
        "worst_tick": worst,
        "worst_deg": float(dist[worst]),
        "worst_segment": segment,
        "inner": len(passes),
        "passed": len(passes) - len(missed),
        "missed": missed,
        "worst_pass_deg": max((c for _, c in passes), default=0.0),
    }
    return out, info


def format_info(info, tolerance_deg):
    """The summary lines of check_path's info."""
    k = info["worst_segment"]
    lines = [f"path tolerance {tolerance_deg:g} deg (limit {info['limit_deg']:.9g} with the resolution): "
             f"worst tick {info['worst_tick']} at {info['worst_deg']:.9g} deg from the polyline, "
             f"nearest segment P{k}-P{k + 1}",
             f"inner waypoints passed within the tolerance, in order: {info['passed']} of {info['inner']}"
             f" (farthest closest approach {info['worst_pass_deg']:.9g} deg)"]
    if info["missed"]:
        shown = ", ".join(f"P{k}" for k in info["missed"][:10])
        more = f" and {len(info['missed']) - 10} more" if len(info["missed"]) > 10 else ""
        lines.append(f"missed: {shown}{more}")
    return lines
