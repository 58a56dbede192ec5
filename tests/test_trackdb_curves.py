"""Curves of the track database from lane shapes, on nets with and without junction lanes.

A net built with netconvert ``--no-internal-links`` (every OSM import in tests/data/nets) has no
0.1 m junction lane: an edge's last shape point and the next edge's first are at one route
position but may differ in plan. That step is no chord of the track (it has no route length),
so it neither turns the track nor makes a curve of zero length.
"""

from __future__ import annotations

import math

import pytest

from networks.trackdb import _curve_sections, _Piece

SPEED_MPS = 10.0


def _straight(start_m: float, x0: float, y0: float, heading_rad: float, length_m: float) -> _Piece:
    """A one-chord edge of ``length_m`` from (x0, y0) at route position ``start_m``."""
    x1, y1 = x0 + length_m * math.cos(heading_rad), y0 + length_m * math.sin(heading_rad)
    return _Piece(f"e{start_m:.0f}", start_m, length_m, SPEED_MPS, ((x0, y0, 0.0), (x1, y1, 0.0)))


def test_a_step_across_a_junction_without_a_lane_is_no_curve() -> None:
    """Two parallel edges 0.5 m apart in plan, end to start at 100 m: tangent track throughout
    (the old shape-point reading turned 90 degrees twice over no length and failed)."""
    pieces = [_straight(0.0, 0.0, 0.0, 0.0, 100.0), _straight(100.0, 100.0, 0.5, 0.0, 100.0)]
    assert _curve_sections(pieces) == ()


def test_a_kink_across_a_junction_without_a_lane_spans_half_the_chords() -> None:
    """Heading 0 then 0.01 rad at one route position: a kink over half the shorter chord either
    side (50 m each way), radius = 100 m / 0.01 rad = 10 km."""
    turn_rad = 0.01
    pieces = [_straight(0.0, 0.0, 0.0, 0.0, 100.0), _straight(100.0, 100.0, 0.5, turn_rad, 100.0)]
    (curve,) = _curve_sections(pieces)
    assert (curve.start_m, curve.end_m) == pytest.approx((50.0, 150.0), abs=1e-9)
    assert curve.radius_m == pytest.approx(100.0 / turn_rad, rel=1e-9)


def test_a_junction_lane_on_the_node_point_still_separates_the_turn() -> None:
    """With a 0.1 m junction lane on the node point (no extent in plan) the kink is left at
    100.1 m and the half chords are measured from either end of it, as before."""
    turn_rad = 0.02
    lane = _Piece(":j_0", 100.0, 0.1, SPEED_MPS, ((100.0, 0.0, 0.0), (100.0, 0.0, 0.0)))
    pieces = [_straight(0.0, 0.0, 0.0, 0.0, 100.0), lane,
              _straight(100.1, 100.0, 0.0, turn_rad, 40.0)]
    (curve,) = _curve_sections(pieces)
    assert (curve.start_m, curve.end_m) == pytest.approx((80.0, 120.1), abs=1e-9)
    assert curve.radius_m == pytest.approx(40.1 / turn_rad, rel=1e-9)
