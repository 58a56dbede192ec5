"""The small port through which train control reaches SUMO.

The controller and its supervisions read the trains and command them only through a
:class:`TrainPort`; the simulation lifecycle uses the wider :class:`SimulationPort`.  The
module traci_control.sumo_api is the libsumo implementation of both (a module satisfies a
protocol); unit tests drive the same control logic through a kinematic stand-in, integration
tests through real libsumo.
"""

from __future__ import annotations

from typing import Protocol


class TrainPort(Protocol):
    """What the control loop needs of the simulator."""

    def observe(self) -> dict[str, tuple[float, float]]:
        """Speed (m/s) and odometer (m) of every controlled train."""
        ...

    def set_speed(self, vehicle_id: str, speed_mps: float) -> None: ...

    def set_decel(self, vehicle_id: str, decel_mps2: float) -> None:
        """The train's braking cap (what the rail or its brakes allow now)."""
        ...


class SimulationPort(TrainPort, Protocol):
    """What the simulation lifecycle needs besides: time, insertion, arrivals, collisions."""

    def time_s(self) -> float: ...

    def step(self) -> float:
        """Advance one step; the new time in s."""
        ...

    def add_train(self, vehicle_id: str, route_id: str, type_id: str,
                  depart_pos_m: float) -> None: ...

    def take_control(self, vehicle_id: str) -> float:
        """Take over a train just inserted; its length in m."""
        ...

    def departed_ids(self) -> tuple[str, ...]: ...

    def arrived_ids(self) -> tuple[str, ...]: ...

    def colliding_ids(self) -> tuple[str, ...]: ...
