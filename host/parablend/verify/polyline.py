"""Distances between a sampled trajectory and the waypoint polyline, in joint space.

Why: with a path tolerance (issue 11) the inner waypoints may be passed within
DEG of the polyline through the waypoints instead of exactly; these are the
measures that say whether a trajectory did, without trusting the planner:

- ``distance_to_polyline(points, vertices)``: for each point, the Euclidean
  distance (joint space, deg) to the nearest point of the polyline through
  the vertices (segments between consecutive vertices, ends included). Used
  both ways: every tick's position from the waypoint polyline (the
  tolerance itself), and every waypoint from the trajectory's samples;
- ``waypoint_pass_deg(q, wp)``: for each waypoint, how close the trajectory
  comes to it, measured on the chords between consecutive ticks. A chord
  stands for the motion between two ticks to within amax dt^2 / 8 (1.5e-5
  deg at 120 deg/s^2, 1 kHz), where the nearest tick alone can be v dt / 2
  away (0.02 deg at 45 deg/s): a waypoint passed at speed between two ticks
  counts as passed;
- ``passes_waypoints(q, wp, tol_deg)``: every inner waypoint passed within
  tol_deg, in order: waypoint k on a chord at or after the one that passed
  waypoint k - 1. Taking the earliest chord for each waypoint loses nothing
  (any later choice leaves fewer chords for the rest). ``pass_in_order``
  says which chord passed each one, or that none did and how close it came;
- ``nearest_segment(point, vertices)``: the distance and which segment of
  the polyline is nearest (for ``parablend verify --tolerance``'s report).

Work and memory: O(points x segments) arithmetic, in blocks of at most
BLOCK_PAIRS point-segment pairs, so a 1,000-waypoint path sampled at 1 kHz
stays in a few MB.
"""
import numpy as np

BLOCK_PAIRS = 1 << 18


def _segments(vertices):
    """(start (M x N), direction (M x N), squared length (M,)) of the
    polyline's M segments; a single vertex is one segment of length 0."""
    v = np.atleast_2d(np.asarray(vertices, dtype=float))
    if len(v) == 1:
        v = np.vstack([v, v])
    d = np.diff(v, axis=0)
    return v[:-1], d, np.einsum("ij,ij->i", d, d)


def _project(p, a, d, dd):
    """(distance, u): B x M distances of the points p (B x N) from the
    segments (a, d, dd), and where on each segment (0..1) the nearest point is."""
    rel = p[:, None, :] - a[None, :, :]  # B x M x N
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.einsum("bmn,mn->bm", rel, d) / dd
    u = np.clip(np.where(dd > 0, u, 0.0), 0.0, 1.0)  # a zero-length segment is its start point
    off = rel - u[..., None] * d
    return np.sqrt(np.einsum("bmn,bmn->bm", off, off)), u


def _blocks(n_points, n_segments):
    step = max(1, BLOCK_PAIRS // max(1, n_segments))
    for i in range(0, n_points, step):
        yield slice(i, min(i + step, n_points))


def distance_to_polyline(points, vertices):
    """(P,) Euclidean distance of each point (P x N) from the polyline
    through the vertices (K x N, K >= 1), deg."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    a, d, dd = _segments(vertices)
    out = np.empty(len(p))
    for sl in _blocks(len(p), len(a)):
        out[sl] = np.min(_project(p[sl], a, d, dd)[0], axis=1)
    return out


def waypoint_pass_deg(q, wp):
    """(K,) closest approach of the trajectory's samples q (S x N, their
    chords) to each waypoint (K x N), deg, in any order."""
    return distance_to_polyline(wp, q)


def nearest_segment(point, vertices):
    """(distance, k): the distance of one point (N,) from the polyline through
    the vertices (K x N), deg, and the index k of the segment P_k-P_k+1 that
    attains it (the first such on a tie; 0 for a single vertex)."""
    a, d, dd = _segments(vertices)
    dist = _project(np.atleast_2d(np.asarray(point, dtype=float)), a, d, dd)[0][0]
    k = int(np.argmin(dist))
    return float(dist[k]), k


def pass_in_order(q, wp, tol_deg):
    """For each inner waypoint of wp (K x N), in order, (chord, closest): the
    first chord of the samples q (S x N) that passes it within tol_deg at or
    after the place the previous passed waypoint used (chord i joins samples
    i and i + 1), or -1, and the closest approach over those chords, deg.
    A missed waypoint leaves the place where it was; the next is looked for
    from there (module doc: the earliest chord loses nothing)."""
    wp = np.atleast_2d(np.asarray(wp, dtype=float))
    a, d, dd = _segments(q)
    out = []
    chord, u0 = 0, 0.0  # the earliest place on the samples' chords the next waypoint may use
    for k in range(1, len(wp) - 1):
        # The chords from there on, the first one cut to start at u0.
        a_k, d_k = a[chord:].copy(), d[chord:].copy()
        a_k[0] += u0 * d_k[0]
        d_k[0] *= 1.0 - u0
        dd_k = np.einsum("ij,ij->i", d_k, d_k)
        dist, u = _project(wp[k:k + 1], a_k, d_k, dd_k)
        hit = np.flatnonzero(dist[0] <= tol_deg)
        if not len(hit):
            out.append((-1, float(np.min(dist[0]))))
            continue
        j = int(hit[0])
        out.append((chord + j, float(np.min(dist[0]))))
        # The earliest point of chord j within tol_deg: |rel - u d|^2 <= tol^2.
        du = np.sqrt(max(tol_deg ** 2 - dist[0, j] ** 2, 0.0) / dd_k[j]) if dd_k[j] > 0 else 0.0
        u_j = max(float(u[0, j]) - du, 0.0)
        u0 = (u0 + u_j * (1.0 - u0)) if j == 0 else u_j
        chord += j
    return out


def passes_waypoints(q, wp, tol_deg):
    """True when the samples q (S x N) pass every inner waypoint of wp
    (K x N) within tol_deg, in order (module doc)."""
    return all(chord >= 0 for chord, _ in pass_in_order(q, wp, tol_deg))
