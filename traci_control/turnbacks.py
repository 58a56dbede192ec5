"""Turnbacks at a terminal (networks.terminal, networks.tail_track): the service a train
standing where it turns back leaves as, and the round trips the fleet follows from.

A train stands where it turns back (at its stub platform, or at the end of a tail track
beyond its platform); once the layover is over (at a stub platform: nearly over, its route out
called ahead) and its starter clears (traci_control.simulation), it is taken off its inbound
route and put on the outbound route from there as the next service of the same number, its
front where its rear was (both routes' stub tracks are the same rails: one's end is the
other's start).  From a tail track
it runs to its first platform and boards there first (``boards_ahead``).  It keeps the
inbound train's place in the interlocking's order, and holds its route out through the
terminal's junctions (``BuiltNetwork.turnback_exits``) from the start, so its starter clears
only with that route set.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from capacity.model.track import TrackDatabase
from capacity.run.records import RunTime
from networks.build import BuiltNetwork
from traci_control.departures import Departure
from traci_control.live_train import ControlledTrain
from traci_control.route_authority import Order

__all__ = ["Terminal", "Turnback", "cycle_s"]


@dataclass(frozen=True, slots=True)
class Turnback:
    """A train that turned back: the service it ended and the one it began, when it arrived
    at the terminal and when it left it."""

    inbound: str
    outbound: str
    arrive_s: float
    depart_s: float


@dataclass(frozen=True, slots=True)
class Terminal:
    """A network's turnbacks for one run: inbound route -> outbound route, each outbound
    route's first edge beyond the terminal, route -> service, the least layover."""

    turnbacks: Mapping[str, str]
    exits: Mapping[str, str]
    services: Mapping[str, str]
    layover_s: float
    overrun_m: float  # the trains stand to turn back this far short of the buffer stop
    tail_track: bool = False  # they turn back in a tail track, and board on the way out

    def turn_at_m(self, tracks: Mapping[str, TrackDatabase]) -> dict[str, float]:
        """Each inbound route with where its trains stand to turn back."""
        return {r: tracks[r].length_m - self.overrun_m for r in self.turnbacks}

    @classmethod
    def of(cls, net: BuiltNetwork, layover_s: float | None) -> Terminal | None:
        """The network's terminal (None: it has none)."""
        if not net.turnbacks:
            return None
        if layover_s is None or net.spec is None:
            raise ValueError("a terminal needs the generated line's spec and the timetable's "
                             "layover_s")
        return cls(dict(net.turnbacks), dict(net.turnback_exits), dict(net.services),
                   layover_s, net.spec.buffer_overrun_m, net.spec.terminal == "tail_track")

    def outbound(self, train: ControlledTrain, ready_s: float,
                 tracks: Mapping[str, TrackDatabase], order: Order) -> Departure:
        """The service ``train`` (standing at the end of its route) runs next, due at
        ``ready_s``, keeping its place ``order`` in the interlocking's order."""
        out = self.turnbacks[train.direction]
        direction = self.services.get(out, out)
        number = train.vehicle_id.rsplit("_", 1)[-1]
        rear_m = tracks[train.direction].length_m - (train.front_m - train.length_m)
        exit_m = tracks[out].route_position_m(self.exits[out], 0.0)
        return Departure(f"{direction}_{number}", direction, ready_s, train.train_type, out,
                         rear_m, order, exit_m, self.tail_track)


def cycle_s(turns: Sequence[Turnback], run_times: Sequence[RunTime], layover_s: float
            ) -> float:
    """The mean round trip of the trains that turned back and finished their next service:
    scheduled departure out to arrival back, plus a layover (RunRecords.cycle_s)."""
    by_train = {r.train: r for r in run_times}
    trips = [by_train[t.outbound].end_s - by_train[t.inbound].scheduled_depart_s + layover_s
             for t in turns if t.inbound in by_train and t.outbound in by_train]
    return sum(trips) / len(trips) if trips else math.nan
