"""parablend.verify.polyline against distances worked out by hand from the
geometry in each test (right triangles, a point beyond a segment's end, a
cut corner), never against the function's own output."""
import math
import os
import sys

import numpy as np
import pytest

HOST = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, HOST)

from parablend.verify import polyline  # noqa: E402

# An L in the q1-q2 plane: along q1 to (10, 0), then along q2 to (10, 10).
ELL = np.array([[0.0, 0.0, 0.0, 0.0], [10.0, 0.0, 0.0, 0.0], [10.0, 10.0, 0.0, 0.0]])


@pytest.mark.parametrize("point, want", [
    ((5.0, 3.0, 0.0, 0.0), 3.0),                 # above the first leg: its q2
    ((12.0, 5.0, 0.0, 0.0), 2.0),                # beside the second leg: q1 - 10
    ((13.0, -4.0, 0.0, 0.0), 5.0),               # outside the corner: a 3-4-5 triangle to (10, 0)
    ((-3.0, 4.0, 0.0, 0.0), 5.0),                # before the start: 3-4-5 to (0, 0)
    ((10.0, 14.0, 0.0, 0.0), 4.0),               # beyond the end, on the leg's line
    ((5.0, 0.0, 3.0, 4.0), 5.0),                 # off the plane in q3, q4: 3-4-5
    ((7.0, 3.0, 0.0, 0.0), 3.0),                 # inside the L: 3 from either leg
    ((10.0, 5.0, 0.0, 0.0), 0.0),                # on the polyline
])
def test_distance_to_an_ell(point, want):
    got = polyline.distance_to_polyline(np.array([point]), ELL)
    assert got.shape == (1,)
    assert got[0] == pytest.approx(want, abs=1e-12)


def test_distance_to_a_diagonal_segment():
    # Segment from 0 to (1, 1, 1, 1) (length 2); the point (1, 0, 0, 0) projects
    # onto u = 1/4 of it, at (1/4, 1/4, 1/4, 1/4): distance sqrt(9/16 + 3/16).
    seg = np.array([[0.0] * 4, [1.0] * 4])
    got = polyline.distance_to_polyline(np.array([[1.0, 0.0, 0.0, 0.0]]), seg)
    assert got[0] == pytest.approx(math.sqrt(12.0 / 16.0), abs=1e-12)


def test_zero_length_segments_and_a_single_vertex():
    p = np.array([[1.0, 1.0, 1.0, 3.0], [4.0, 5.0, 1.0, 1.0]])
    want = [2.0, 5.0]  # 2 along q4; 3-4-5 in q1, q2
    same = np.array([[1.0, 1.0, 1.0, 1.0]] * 3)  # a held waypoint, repeated
    assert polyline.distance_to_polyline(p, same) == pytest.approx(want, abs=1e-12)
    assert polyline.distance_to_polyline(p, same[:1]) == pytest.approx(want, abs=1e-12)


def test_many_points_in_blocks(monkeypatch):
    # (x, 2, 0, 0) for x in [0, 8]: 2 above the first leg, and 10 - x >= 2
    # from the second, so 2 from the L.
    monkeypatch.setattr(polyline, "BLOCK_PAIRS", 5)  # many small blocks
    x = np.linspace(0.0, 8.0, 101)
    p = np.column_stack([x, np.full_like(x, 2.0), np.zeros_like(x), np.zeros_like(x)])
    assert polyline.distance_to_polyline(p, ELL) == pytest.approx(np.full(101, 2.0), abs=1e-12)


# A trajectory that cuts the L's corner: samples along q1 to (8, 0), one chord
# to (10, 2), then along q2. The corner (10, 0) lies sqrt(2) from that chord
# (the line q1 - q2 = 8; |10 - 0 - 8| / sqrt(2)).
CUT = np.array([[x, 0.0, 0.0, 0.0] for x in np.arange(0.0, 8.5, 0.5)]
               + [[10.0, y, 0.0, 0.0] for y in np.arange(2.0, 10.5, 0.5)])


def test_waypoint_pass_of_a_cut_corner():
    got = polyline.waypoint_pass_deg(CUT, ELL)
    assert got == pytest.approx([0.0, math.sqrt(2.0), 0.0], abs=1e-12)
    # ... and the cut itself is the farthest any sample strays from the L:
    # the chord's middle (9, 1) is 1 from either leg; the samples, 0.
    assert np.max(polyline.distance_to_polyline(CUT, ELL)) == pytest.approx(0.0, abs=1e-12)
    assert polyline.distance_to_polyline(np.array([[9.0, 1.0, 0.0, 0.0]]), ELL)[0] == pytest.approx(1.0)


def test_passes_within_the_cut_and_not_below():
    assert polyline.passes_waypoints(CUT, ELL, 1.415)
    assert not polyline.passes_waypoints(CUT, ELL, 1.414)  # sqrt(2) = 1.41421...


def test_a_waypoint_passed_between_two_ticks():
    # Ticks at 0, 0.3, 0.6, ... along q1: the waypoint at 0.5 is 0.1 from the
    # nearest tick but on the chord from 0.3 to 0.6.
    q = np.column_stack([np.arange(0.0, 1.01, 0.3), np.zeros((4, 3))])
    wp = np.array([[0.0, 0, 0, 0], [0.5, 0, 0, 0], [0.9, 0, 0, 0]])
    assert polyline.waypoint_pass_deg(q, wp)[1] == pytest.approx(0.0, abs=1e-12)
    assert polyline.passes_waypoints(q, wp, 1e-12)


def test_passes_in_order_only():
    # Waypoints (0), (10, 0), (10, 10), (0, 10), (0); the trajectory visits
    # (0, 10) before (10, 10): each is passed exactly, but not in order.
    # The chord from (0, 10) to (10, 10) starts on the one waypoint and ends on
    # the other: passing them in order needs a place on a chord, not a chord.
    wp = np.array([[0.0, 0, 0, 0], [10.0, 0, 0, 0], [10.0, 10.0, 0, 0], [0.0, 10.0, 0, 0], [0.0, 0, 0, 0]])
    backwards = wp[[0, 1, 3, 2, 4]]
    assert polyline.waypoint_pass_deg(backwards, wp) == pytest.approx(np.zeros(5), abs=1e-12)
    assert not polyline.passes_waypoints(backwards, wp, 0.5)
    assert polyline.passes_waypoints(wp, wp, 0.0)
