"""A stand-in for SUMO in unit tests of the control logic: trains on their routes, each step
moving at the commanded speed within their traction and braking (the Euler update SUMO uses,
docs/models/sumo.md).  Integration tests run the same logic on real libsumo."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class KinematicPort:
    accel_mps2: float
    decel_mps2: float
    dt_s: float
    speeds_mps: dict[str, float] = field(default_factory=dict)
    odometers_m: dict[str, float] = field(default_factory=dict)
    commands_mps: dict[str, float] = field(default_factory=dict)

    def add(self, vehicle_id: str) -> None:
        self.speeds_mps[vehicle_id], self.odometers_m[vehicle_id] = 0.0, 0.0
        self.commands_mps[vehicle_id] = 0.0

    def remove(self, vehicle_id: str) -> None:
        for table in (self.speeds_mps, self.odometers_m, self.commands_mps):
            del table[vehicle_id]

    def observe(self) -> dict[str, tuple[float, float]]:
        return {k: (v, self.odometers_m[k]) for k, v in self.speeds_mps.items()}

    def set_speed(self, vehicle_id: str, speed_mps: float) -> None:
        self.commands_mps[vehicle_id] = speed_mps

    def set_decel(self, vehicle_id: str, decel_mps2: float) -> None:
        return None

    def step(self) -> None:
        for k, v in self.speeds_mps.items():
            lo, hi = v - self.decel_mps2 * self.dt_s, v + self.accel_mps2 * self.dt_s
            new = min(max(self.commands_mps[k], lo, 0.0), hi)
            self.speeds_mps[k] = new
            self.odometers_m[k] += new * self.dt_s
