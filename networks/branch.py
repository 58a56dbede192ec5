"""A branch joining a generated corridor's trunk (``CorridorSpec.branch``): its layout.

The branch (rules and junction geometry in ``networks.branch_rules``) is double track, on the
right of the trunk seen running up. Branch chainage runs from the junction along the branch's
down track (its reference line: the junction curve, then straight); the up track is
``track_spacing_m`` to its left seen running away from the junction, every edge's length its
branch chainage span (as the trunk's down track on a curve). The branch is level at the trunk's
elevation at the junction, its line speed the MAS (``speed_limits`` are the trunk's).

Junction. On the trunk the junction adds a ``priority`` node at ``junction_m`` to both tracks
(``trunk_cuts_m``): on up the switch where the branch's up track merges, on down the one where
the branch's down track diverges. Flat, a third one on the up track ``diamond_m`` before the
junction is the diamond: the branch's down track runs through it, so SUMO's junction logic makes
the two straight movements over it foes (the track graph's CROSSING; no movement from one track
onto the other: each would reverse). A flyover has no diamond node: the branch's down edge
passes over the up track with no shared node, in plan only (its ramps and grades are not laid).

Names. ``branch_up_00`` runs from ``branch_up_entry`` (``entry_track_m`` beyond the far station)
to the far station, ``branch_up_<i>`` leaves the i-th branch station in running order, the last
one ending at the trunk's up switch; ``branch_down_00`` leaves the trunk's down switch for the
first branch station, ``branch_down_<i>`` leaves the i-th, ``branch_down_exit`` the last one up
to ``branch_down_end`` (``exit_track_m`` beyond it). Splits add ``b1``, ``b2``... as on the trunk.
Station k (numbered from the junction, named "Branch station k") has a trainStop per track,
``branch_up_st<kk>`` and ``branch_down_st<kk>``, on the edge ending at its node. The trunk
stations beyond the junction keep theirs: the branch routes stop at ``up_st<nn>`` and
``down_st<nn>``, the same platforms as the trunk's trains.

Routes. ``branch_up``: the branch's up track, then the trunk's up route from the switch on;
``branch_down``: the trunk's down route up to the switch, then the branch's down track.

Signals (with ``block_length_m`` or ``signal_offsets_m``). One protects the junction on each
approach, ``JUNCTION_SIGNAL_M`` before it (``trunk_signals_m``, ``branch_zone_m``): on the trunk's
up track before the diamond, on the branch's up track where it is a track spacing from the
trunk's, on the trunk's down track before the switch; a flyover has the same ones. Each route
keeps its own signals by distance from its first station as on the trunk (``branch_down``: the
trunk's down signals, their grid continued onto the branch), less those within
``JUNCTION_CLEAR_M`` of the junction's signals and switches; one on a branch platform moves to
its end (the station node), listed ``signal_offsets_m`` too.

>>> spec = CorridorSpec(name="b", line_length_m=2000.0, n_stations=3, station_spacing_m=1000.0,
...                     branch=BranchSpec(500.0, (800.0,), "flat"))
>>> from networks.lrt import corridor_layout
>>> routes = corridor_layout(spec)[2]
>>> routes["branch_up"]
('branch_up_00', 'branch_up_01', 'up_01b2', 'up_02', 'up_exit')
>>> routes["branch_down"]
('down_00', 'down_01', 'down_02', 'branch_down_00', 'branch_down_00b1', 'branch_down_exit')
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Final

from networks.branch_rules import (
    BRANCH_ROUTES,
    JUNCTION_CLEAR_M,
    JUNCTION_CURVE_M,
    JUNCTION_RADIUS_M,
    BranchSpec,
    branch_zone_m,
    diamond_m,
    trunk_zone_m,
)
from networks.corridor import STARTER_SIGNAL_OFFSET_M, CorridorSpec
from networks.geometry import CHAINAGE_TOL_M, Alignment, distinct_chainages_m
from networks.plain import PlainEdge, PlainNode

__all__ = ["BRANCH_ROUTES", "BranchSpec", "branch_layout", "trunk_cuts_m", "trunk_signals_m"]

_TOL_M: Final = CHAINAGE_TOL_M
_SIGN: Final = {"branch_up": -1.0, "branch_down": 1.0}  # branch chainage per metre run
_Layout = tuple[Sequence[PlainNode], Sequence[PlainEdge], tuple[str, ...]]


def _branch(spec: CorridorSpec) -> BranchSpec:
    if spec.branch is None:
        raise ValueError("the corridor has no branch")  # a caller's bug, not a user error
    return spec.branch


def _has_signals(spec: CorridorSpec) -> bool:
    return spec.block_length_m is not None or spec.signal_offsets_m is not None


def trunk_cuts_m(
    spec: CorridorSpec, direction: str, cuts_m: tuple[float, ...]
) -> tuple[float, ...]:
    """A trunk track's cuts plus the junction's nodes: the switch, and (up, flat) the diamond."""
    branch = spec.branch
    if branch is None:
        return cuts_m
    extra_m = [branch.junction_m]
    if direction == "up" and branch.flat:
        extra_m.append(branch.junction_m - diamond_m(spec.track_spacing_m)[0])
    return tuple(distinct_chainages_m([*cuts_m, *extra_m]))


def trunk_signals_m(spec: CorridorSpec, direction: str, signals_m: list[float]) -> list[float]:
    """A trunk direction's signals in running order with the junction's one on its track, less
    its own within ``JUNCTION_CLEAR_M`` of it and of the switch."""
    branch = spec.branch
    if branch is None or not _has_signals(spec):
        return signals_m
    lo_m, hi_m = trunk_zone_m(branch, spec.track_spacing_m)
    j_m, clear_m = branch.junction_m, JUNCTION_CLEAR_M
    if direction == "up":  # before the diamond (flat) or where it would be (flyover)
        at_m, a_m, b_m, sign = lo_m, lo_m - clear_m, j_m + clear_m, 1.0
    else:  # before the diverging switch
        at_m, a_m, b_m, sign = hi_m, j_m - clear_m, hi_m + clear_m, -1.0
    return sorted([*(x for x in signals_m if not a_m < x < b_m), at_m], key=lambda c: sign * c)


@dataclass(frozen=True, slots=True)
class _Frame:
    """The branch's plan: its alignment (junction curve, then straight) from the trunk's down
    track at the junction, turned to face away from it; level at the junction's elevation."""

    plan: Alignment
    origin: tuple[float, float]
    heading_rad: float
    z_m: float
    spacing_m: float

    @classmethod
    def of(cls, spec: CorridorSpec, trunk: Alignment) -> _Frame:
        j_m = _branch(spec).junction_m
        curve = ((0.0, JUNCTION_CURVE_M, JUNCTION_RADIUS_M),)  # bends left: away from the trunk
        return cls(
            Alignment(curve), trunk.point_m(j_m, spec.track_spacing_m),
            trunk.pose(j_m)[2] + math.pi, spec.elevation_m(j_m), spec.track_spacing_m,
        )  # fmt: skip

    def point(self, chainage_m: float, track: str) -> tuple[float, float, float]:
        offset_m = self.spacing_m if track == "branch_up" else 0.0
        lx_m, ly_m = self.plan.point_m(chainage_m, offset_m)
        cos_h, sin_h = math.cos(self.heading_rad), math.sin(self.heading_rad)
        x0_m, y0_m = self.origin
        return x0_m + lx_m * cos_h - ly_m * sin_h, y0_m + lx_m * sin_h + ly_m * cos_h, self.z_m

    def inner_m(self, from_m: float, to_m: float) -> list[float]:
        """Shape points strictly between two branch chainages, running order: arc chords and
        the curve's end."""
        lo_m, hi_m = sorted((from_m, to_m))
        end_m = JUNCTION_CURVE_M
        pieces = ((lo_m, min(hi_m, end_m)), (max(lo_m, end_m), hi_m))
        points = [c for a, b in pieces if b - a > _TOL_M for c in self.plan.arc_points_m(a, b)]
        if lo_m + _TOL_M < end_m < hi_m - _TOL_M:
            points.append(end_m)
        return sorted(points, reverse=to_m < from_m)

    def node(self, node_id: str, chainage_m: float, kind: str, track: str) -> PlainNode:
        """A branch node; its ``chainage_m`` is its branch chainage."""
        return PlainNode(node_id, *self.point(chainage_m, track), kind, chainage_m)


@dataclass(frozen=True, slots=True)
class _Major:
    """A node bounding a section of a branch track: its end, a station or the trunk's switch."""

    node: PlainNode
    chainage_m: float  # branch chainage
    edge_id: str  # the edge leaving it ("" at the track's end)
    prefix: str  # of the signal nodes after it
    station: int | None  # the branch station it is (numbered from the junction)


def _grid_m(spec: CorridorSpec, room_m: float) -> list[float]:
    """Signals by distance from a route's first station, as ``CorridorSpec.signal_distances_m``
    lays the trunk's (before moving any off a platform), short of ``room_m``."""
    start_m, end_m = STARTER_SIGNAL_OFFSET_M, room_m - _TOL_M
    if spec.signal_offsets_m is not None:
        return [start_m + o for o in spec.signal_offsets_m if start_m + o < end_m]
    if spec.block_length_m is None:
        return []
    count = math.ceil((end_m - start_m) / spec.block_length_m)
    return [start_m + k * spec.block_length_m for k in range(count)]


def _branch_signals_m(spec: CorridorSpec, track: str) -> list[float]:
    """Branch chainages of a branch track's signals, running order (module docstring)."""
    branch, p_m = _branch(spec), spec.platform_length_m
    if not _has_signals(spec):
        return []
    if track == "branch_up":  # from the far station towards the junction
        grid_m = [branch.length_m - d for d in _grid_m(spec, branch.length_m)]
        first_m, own = branch_zone_m(spec.track_spacing_m), [branch_zone_m(spec.track_spacing_m)]
    else:  # the trunk's down grid from the last trunk station, continued beyond the junction
        lead_m = spec.line_length_m - branch.junction_m
        grid_m = [d - lead_m for d in _grid_m(spec, lead_m + branch.length_m + spec.exit_track_m)]
        first_m, own = diamond_m(spec.track_spacing_m)[1], []
    sign = _SIGN[track]
    snapped_m = [
        _off_platform_m(c, branch, -sign * p_m) for c in grid_m if c > first_m + JUNCTION_CLEAR_M
    ]
    return sorted(distinct_chainages_m([*snapped_m, *own]), key=lambda c: sign * c)


def _off_platform_m(chainage_m: float, branch: BranchSpec, platform_m: float) -> float:
    """A signal on a branch platform (from a station's node ``platform_m`` of branch chainage
    back against the running direction) moves to the station node."""
    for s_m in branch.station_positions_m:
        lo_m, hi_m = sorted((s_m, s_m + platform_m))
        if lo_m + _TOL_M < chainage_m < hi_m - _TOL_M:
            return s_m
    return chainage_m


def _majors(spec: CorridorSpec, frame: _Frame, track: str, switch: PlainNode) -> list[_Major]:
    """A branch track's end nodes and stations in running order; ``switch`` is the trunk's."""
    branch = _branch(spec)
    signals_m = _branch_signals_m(spec, track)
    numbers = range(1, len(branch.station_positions_m) + 1)

    def station(k: int, edge_id: str) -> _Major:
        c_m = branch.station_positions_m[k - 1]
        kind = "rail_signal" if any(abs(s - c_m) <= _TOL_M for s in signals_m) else "priority"
        node = frame.node(f"{track}_st{k:02d}", c_m, kind, track)
        return _Major(node, c_m, edge_id, node.node_id, k)

    if track == "branch_up":
        entry_m = branch.length_m + spec.entry_track_m
        entry = frame.node("branch_up_entry", entry_m, "dead_end", track)
        stations = [station(k, f"branch_up_{i:02d}") for i, k in enumerate(reversed(numbers), 1)]
        return [_Major(entry, entry_m, "branch_up_00", entry.node_id, None), *stations,
                _Major(switch, 0.0, "", "", None)]  # fmt: skip
    end_m = branch.length_m + spec.exit_track_m
    end = frame.node("branch_down_end", end_m, "dead_end", track)
    stations = [station(k, f"branch_down_{k:02d}" if k < numbers[-1] else "branch_down_exit")
                for k in numbers]  # fmt: skip
    return [_Major(switch, 0.0, "branch_down_00", "branch_down_junction", None), *stations,
            _Major(end, end_m, "", "", None)]  # fmt: skip


def _track(
    spec: CorridorSpec,
    frame: _Frame,
    track: str,
    majors: list[_Major],
    shared: dict[float, PlainNode],
) -> tuple[list[PlainNode], list[PlainEdge]]:
    """A branch track's own nodes and its edges in running order; ``shared`` are trunk nodes on
    it (the diamond) by branch chainage."""
    sign, signals_m = _SIGN[track], _branch_signals_m(spec, track)
    nodes = [m.node for m in majors if m.chainage_m > 0.0]  # not the trunk's switch, at 0
    edges: list[PlainEdge] = []
    for a, b in pairwise(majors):

        def inside(c_m: float, a: _Major = a, b: _Major = b) -> bool:
            return sign * (c_m - a.chainage_m) > _TOL_M and sign * (b.chainage_m - c_m) > _TOL_M

        own = [(c, frame.node(f"{a.prefix}_sig{k}", c, "rail_signal", track))
               for k, c in enumerate((s for s in signals_m if inside(s)), start=1)]  # fmt: skip
        nodes += [n for _, n in own]
        inner = sorted([*own, *((c, n) for c, n in shared.items() if inside(c))],
                       key=lambda p: sign * p[0])  # fmt: skip
        chain = [(a.chainage_m, a.node), *inner, (b.chainage_m, b.node)]
        for k, ((c0_m, n0), (c1_m, n1)) in enumerate(pairwise(chain)):
            inner_m = frame.inner_m(c0_m, c1_m)
            edges.append(PlainEdge(
                a.edge_id + (f"b{k}" if k else ""), n0.node_id, n1.node_id, tuple(inner_m), None,
                None, False, spec.mas_mps, abs(c1_m - c0_m),
                tuple(frame.point(c, track) for c in inner_m), None,
            ))  # fmt: skip
        if b.station is not None:
            edges[-1] = dataclasses.replace(
                edges[-1], station_number=b.station, stop_id=b.node.node_id,
                stop_name=f"Branch station {b.station}",
            )  # fmt: skip
    return nodes, edges


def _route_from(layout: _Layout, node_id: str) -> tuple[str, ...]:
    """A trunk route from the edge leaving ``node_id`` on."""
    k = next(i for i, e in enumerate(layout[1]) if e.from_node == node_id)
    return layout[2][k:]


def _route_to(layout: _Layout, node_id: str) -> tuple[str, ...]:
    """A trunk route up to the edge ending at ``node_id``."""
    k = next(i for i, e in enumerate(layout[1]) if e.to_node == node_id)
    return layout[2][: k + 1]


def _node_at(nodes: Sequence[PlainNode], chainage_m: float) -> PlainNode:
    """The trunk node at a chainage (``trunk_cuts_m`` splits the tracks there)."""
    for n in nodes:
        if abs(n.chainage_m - chainage_m) <= _TOL_M:
            return n
    raise ValueError(f"no node at chainage {chainage_m} m")  # a layout bug, not a user error


def branch_layout(
    spec: CorridorSpec, trunk: Alignment, up: _Layout, down: _Layout
) -> tuple[list[PlainNode], list[PlainEdge], dict[str, tuple[str, ...]]]:
    """The branch's nodes and edges (both tracks, running order) and its two routes, from the
    trunk's up and down layouts (nodes, edges and route in running order)."""
    branch = _branch(spec)
    frame = _Frame.of(spec, trunk)
    up_switch, down_switch = (
        _node_at(up[0], branch.junction_m),
        _node_at(down[0], branch.junction_m),
    )
    back_m, diamond_c_m = diamond_m(spec.track_spacing_m)
    shared = {diamond_c_m: _node_at(up[0], branch.junction_m - back_m)} if branch.flat else {}
    up_nodes, up_edges = _track(
        spec, frame, "branch_up", _majors(spec, frame, "branch_up", up_switch), {}
    )
    down_majors = _majors(spec, frame, "branch_down", down_switch)
    down_nodes, down_edges = _track(spec, frame, "branch_down", down_majors, shared)
    routes = {
        "branch_up": (*(e.edge_id for e in up_edges), *_route_from(up, up_switch.node_id)),
        "branch_down": (*_route_to(down, down_switch.node_id), *(e.edge_id for e in down_edges)),
    }
    return [*up_nodes, *down_nodes], [*up_edges, *down_edges], routes
