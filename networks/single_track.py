"""Single track with passing loops on a generated corridor (``CorridorSpec.single_track_m``).

The pieces of the layout ``networks.lrt`` describes (the rules an interval ``(start_m, end_m)``
obeys are in ``networks.single_track_rules``): on an interval the "up" track is the single track,
straight through, its edges made bidirectional by netconvert; the "down" track leaves its own
track by a turnout of ``SWITCH_LENGTH_M`` of chainage ending at the interval's end (the switch),
runs on the up edges' reverse twins ``-<up edge>`` and rejoins its own track by a turnout of the
same length beyond the interval's start. A turnout is an arc, a straight and an arc, a third of
its length each, tangent to both tracks (``turnout_offset_m``: the track database reads its
arcs' radius back within 0.5 %), with a shape point every ``TURNOUT_CHORD_M`` or closer on the
arcs. With ``block_length_m`` or ``signal_offsets_m`` both directions share an interval's signals
(``shared_signals_m``): a rail_signal node on the single track controls either way.

>>> CorridorSpec(single_track_m=[[2000, 2900]]).single_track_m  # lists as TOML gives them
((2000.0, 2900.0),)
>>> CorridorSpec(single_track_m=((200.0, 1000.0),))  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ValueError: single_track_m: interval (200.0, 1000.0) with its turnouts ... of Station 1, ...
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

from networks.corridor import CorridorSpec
from networks.geometry import CHAINAGE_TOL_M, Alignment, distinct_chainages_m
from networks.plain import PlainEdge, PlainNode
from networks.single_track_rules import SWITCH_LENGTH_M, down_spans_m

__all__ = [
    "SWITCH_LENGTH_M",
    "TURNOUT_CHORD_M",
    "bidi_edge_ids",
    "down_over_single_track",
    "shared_signals_m",
    "track_cuts_m",
    "track_signals_m",
    "turnout_offset_m",
]

TURNOUT_CHORD_M: Final = 5.0  # longest chord of a turnout's shape
_SIGN: Final = {"up": 1.0, "down": -1.0}  # chainage per metre run, by direction
_TOL_M: Final = CHAINAGE_TOL_M
_Nodes = Sequence[PlainNode]
_Edges = Sequence[PlainEdge]


def _spans_m(spec: CorridorSpec, direction: str) -> tuple[tuple[float, float], ...]:
    """Where the direction leaves its own track: up the intervals, down also its turnouts."""
    return spec.single_track_m if direction == "up" else down_spans_m(spec.single_track_m)


def track_cuts_m(spec: CorridorSpec, direction: str) -> tuple[float, ...]:
    """Where the direction's own track is split: section ends, plus the ends of ``_spans_m``
    (up: the switches on the single track; down: the turnouts' far ends); not at a station."""
    if not spec.single_track_m:
        return spec.cut_chainages_m()
    ends_m = [c for span in _spans_m(spec, direction) for c in span]
    stations_m = spec.station_chainages_m
    return tuple(
        c
        for c in distinct_chainages_m([*spec.cut_chainages_m(), *ends_m])
        if all(abs(c - s) > _TOL_M for s in stations_m)
    )


def shared_signals_m(spec: CorridorSpec) -> tuple[float, ...]:
    """Signals on the single track, for both directions: each interval's ends and, with
    ``block_length_m``, evenly between them at most a block apart, or with ``signal_offsets_m``
    either direction's listed signals inside it; one on a platform moves to its nearer end."""
    if spec.block_length_m is None and spec.signal_offsets_m is None:
        return ()
    listed_m = [
        spec.station_chainage_m(1 if d == "up" else spec.n_stations) + sign * dist_m
        for d, sign in _SIGN.items()
        for dist_m in spec.signal_distances_m(d)
    ]
    signals_m: list[float] = []
    for start_m, end_m in spec.single_track_m:
        if spec.block_length_m is not None:
            n = max(1, math.ceil((end_m - start_m) / spec.block_length_m - 1e-9))
            inner_m = [start_m + (end_m - start_m) * k / n for k in range(1, n)]
        else:
            inner_m = [x for x in listed_m if start_m < x < end_m]
        signals_m += [_snapped_m(spec, x) for x in (start_m, *inner_m, end_m)]
    return tuple(distinct_chainages_m(signals_m))


def _snapped_m(spec: CorridorSpec, x_m: float) -> float:
    """A point on a single-track platform moves to its nearer end; one at a break stands on it."""
    p_m = spec.platform_length_m
    for s_m in spec.station_chainages_m:
        if s_m - p_m + _TOL_M < x_m < s_m - _TOL_M:
            return s_m if x_m - (s_m - p_m) >= s_m - x_m else s_m - p_m
    return next((c for c, _ in spec.elevation_points_m if abs(c - x_m) <= _TOL_M), x_m)


def track_signals_m(spec: CorridorSpec, direction: str, own_m: list[float]) -> list[float]:
    """The direction's signals in running order: its own where it runs on its own track, less
    those within ``SWITCH_LENGTH_M`` of where it leaves or rejoins it (no block of a metre next
    to a shared signal), and (up, whose track the single track is) the shared ones."""
    if not spec.single_track_m:
        return own_m
    spans_m = [(lo - SWITCH_LENGTH_M, hi + SWITCH_LENGTH_M) for lo, hi in _spans_m(spec, direction)]
    kept = [x for x in own_m if not any(lo < x < hi for lo, hi in spans_m)]
    if direction == "up":
        return sorted([*kept, *shared_signals_m(spec)])
    return kept


def _node_at(nodes: _Nodes, chainage_m: float) -> PlainNode:
    """The node at a chainage (the layout splits the tracks there: ``track_cuts_m``)."""
    for n in nodes:
        if abs(n.chainage_m - chainage_m) <= _TOL_M:
            return n
    raise ValueError(f"no node at chainage {chainage_m} m")  # a layout bug, not a user error


def down_over_single_track(
    spec: CorridorSpec, plan: Alignment, up: tuple[_Nodes, _Edges], down: tuple[_Nodes, _Edges]
) -> tuple[list[PlainNode], list[PlainEdge]]:
    """The down track's nodes and edges (running order) with each interval's pieces, turnouts
    included, replaced by the turnout onto the single track, the up edges' reverse twins and the
    turnout off it (named ``down_single<k>_in`` and ``down_single<k>_out``, k geographic)."""
    spans_m = _spans_m(spec, "down")
    chainage_m = {n.node_id: n.chainage_m for n in (*up[0], *down[0])}

    def span_of(e: PlainEdge) -> int | None:
        lo_m, hi_m = sorted((chainage_m[e.from_node], chainage_m[e.to_node]))
        inside = (lo_m >= a - _TOL_M and hi_m <= b + _TOL_M for a, b in spans_m)
        return next((k for k, yes in enumerate(inside) if yes), None)

    edges: list[PlainEdge] = []
    replaced: set[int] = set()
    for e in down[1]:
        k = span_of(e)
        if k is None:
            edges.append(e)
        elif k not in replaced:
            replaced.add(k)
            edges += _over_interval(spec, plan, k, up, down[0])
    nodes = [
        n for n in down[0] if not any(a + _TOL_M < n.chainage_m < b - _TOL_M for a, b in spans_m)
    ]
    return nodes, edges


def _over_interval(
    spec: CorridorSpec, plan: Alignment, k: int, up: tuple[_Nodes, _Edges], down_nodes: _Nodes
) -> list[PlainEdge]:
    """Turnout onto interval ``k``, the reverse twins of its up edges, turnout off it."""
    start_m, end_m = spec.single_track_m[k]
    up_nodes, up_edges = up
    by_id = {n.node_id: n for n in up_nodes}
    under = [
        e
        for e in reversed(up_edges)
        if by_id[e.from_node].chainage_m >= start_m - _TOL_M
        and by_id[e.to_node].chainage_m <= end_m + _TOL_M
    ]
    onto = _turnout(
        spec, plan, f"down_single{k + 1}_in",
        _node_at(down_nodes, end_m + SWITCH_LENGTH_M), _node_at(up_nodes, end_m), end_m,
    )  # fmt: skip
    off = _turnout(
        spec, plan, f"down_single{k + 1}_out",
        _node_at(up_nodes, start_m), _node_at(down_nodes, start_m - SWITCH_LENGTH_M), start_m,
    )  # fmt: skip
    return [onto, *(_reverse_twin(e) for e in under), off]


def _reverse_twin(up_edge: PlainEdge) -> PlainEdge:
    """netconvert's ``-<id>`` twin of an up edge; down's trainStop on the up platform, if any."""
    n = up_edge.station_number
    return PlainEdge(
        f"-{up_edge.edge_id}", up_edge.to_node, up_edge.from_node,
        tuple(reversed(up_edge.inner_chainages_m)), n, None if n is None else f"down_st{n:02d}",
        n is not None, up_edge.speed_mps, up_edge.span_m, tuple(reversed(up_edge.inner_points)),
        up_edge.edge_id,
    )  # fmt: skip


def _turnout(
    spec: CorridorSpec,
    plan: Alignment,
    edge_id: str,
    start: PlainNode,
    end: PlainNode,
    single_m: float,
) -> PlainEdge:
    """A down turnout between the down track and the single track (at chainage ``single_m``)."""
    from_m, to_m = start.chainage_m, end.chainage_m
    lo_m, hi_m = sorted((from_m, to_m))
    length_m, spacing_m = hi_m - lo_m, spec.track_spacing_m
    side = 1.0 if lo_m >= single_m - _TOL_M else -1.0  # the down track's side of single_m
    breaks_m = [c for c, _ in spec.elevation_points_m if lo_m + _TOL_M < c < hi_m - _TOL_M]
    shape_m = [single_m + side * x for x in _turnout_points_m(length_m)]
    inner_m = distinct_chainages_m([*shape_m, *breaks_m, *plan.arc_points_m(lo_m, hi_m)])
    inner_m = [c for c in inner_m if lo_m + _TOL_M < c < hi_m - _TOL_M]
    if to_m < from_m:
        inner_m.reverse()
    points = []
    for c in inner_m:
        offset_m = turnout_offset_m(abs(c - single_m), length_m, spacing_m)
        points.append((*plan.point_m(c, offset_m), spec.elevation_m(c)))
    return PlainEdge(
        edge_id, start.node_id, end.node_id, tuple(inner_m), None, None, False,
        spec.speed_mps((from_m + to_m) / 2.0), length_m, tuple(points), None,
    )  # fmt: skip


def _turnout_points_m(length_m: float) -> list[float]:
    """Shape points by distance from the single track: arc chords, the straight's two ends."""
    arc_m = length_m / 3.0
    n = math.ceil(arc_m / TURNOUT_CHORD_M - 1e-9)
    arc_points_m = [arc_m * k / n for k in range(1, n + 1)]
    return sorted({*arc_points_m, *(length_m - x for x in arc_points_m)})


def _turnout_angle_rad(length_m: float, spacing_m: float) -> float:
    """The straight's angle to the tracks: (2 L / 3) tan(a / 2) + (L / 3) tan(a) = w, solved by
    bisection (each arc, of radius (L / 3) / sin(a), turns by a and shifts (L / 3) tan(a / 2))."""
    lo, hi = 0.0, math.pi / 3.0
    for _ in range(60):
        mid = (lo + hi) / 2.0
        shift_m = (2.0 * length_m / 3.0) * math.tan(mid / 2.0) + (length_m / 3.0) * math.tan(mid)
        lo, hi = (mid, hi) if shift_m < spacing_m else (lo, mid)
    return (lo + hi) / 2.0


def turnout_offset_m(x_m: float, length_m: float, spacing_m: float) -> float:
    """Offset from the single track ``x_m`` along a turnout of ``length_m``: an arc, a straight
    and an arc, a third of the length each, tangent to both tracks (module docstring).

    >>> length_m, w_m = 50.0, 4.0
    >>> turnout_offset_m(0.0, length_m, w_m), round(turnout_offset_m(25.0, length_m, w_m), 9)
    (0.0, 2.0)
    >>> round(turnout_offset_m(50.0, length_m, w_m), 9)
    4.0
    >>> round(length_m / 3.0 / math.sin(_turnout_angle_rad(length_m, w_m)), 1)  # radius, m
    139.6
    """
    alpha = _turnout_angle_rad(length_m, spacing_m)
    arc_m = length_m / 3.0
    radius_m = arc_m / math.sin(alpha)

    def on_arc_m(u_m: float) -> float:
        return radius_m - math.sqrt(max(radius_m**2 - u_m**2, 0.0))

    if x_m <= arc_m:
        return on_arc_m(x_m)
    if x_m >= length_m - arc_m:
        return spacing_m - on_arc_m(length_m - x_m)
    return on_arc_m(arc_m) + (x_m - arc_m) * math.tan(alpha)


def bidi_edge_ids(edges: _Edges) -> tuple[str, ...]:
    """The up edges netconvert makes bidirectional (whose twins the layout has)."""
    return tuple(e.bidi_of for e in edges if e.bidi_of is not None)
