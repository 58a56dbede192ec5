"""The value types of a generated corridor's plain XML: nodes and edges by chainage.

``networks.lrt`` lays them out (``networks.single_track`` splices the "down" track onto a single
track) and writes them as netconvert's plain XML. An edge whose ``bidi_of`` names another edge is
not written: netconvert makes it (``networks.build``), the reverse twin of that edge, called
``-<edge id>``; it is in the layout for the route and the trainStops on it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PlainEdge", "PlainNode"]


@dataclass(frozen=True, slots=True)
class PlainNode:
    """One node of the plain XML at a chainage (x = chainage on straight track)."""

    node_id: str
    x_m: float
    y_m: float
    z_m: float
    node_type: str
    chainage_m: float


@dataclass(frozen=True, slots=True)
class PlainEdge:
    """One edge; ``inner_chainages_m`` are its shape points strictly inside it (elevation breaks,
    arc and turnout points, running order), ``inner_points`` their (x, y, z).

    ``station_number`` is the (geographic) number of the station whose platform (in this
    direction) the edge holds, if any, and ``stop_id`` its trainStop's id: the platform ends at
    the edge's end (the station node), or with ``platform_at_start`` begins at the edge's start
    (down on a single track, sharing the up platform). ``span_m`` is the chainage the edge
    covers; ``bidi_of`` the edge it is netconvert's reverse twin of (None: in the edge file);
    ``stop_name`` the trainStop's name (None: "Station <station_number>").
    """

    edge_id: str
    from_node: str
    to_node: str
    inner_chainages_m: tuple[float, ...]
    station_number: int | None
    stop_id: str | None
    platform_at_start: bool
    speed_mps: float
    span_m: float
    inner_points: tuple[tuple[float, float, float], ...]
    bidi_of: str | None
    stop_name: str | None = None
