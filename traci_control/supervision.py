"""One supervision strategy per scheme: from a train's MA and ceiling speed to its command.

The controller (traci_control.controller) gives every train's step -- its position, its MA,
the ceiling its driver keeps to (line speed and station braking curve) -- to the run's
supervision, which returns what SUMO is told and what the controller checks next step:

* :class:`ModelSupervision` -- the train's on-board model (capacity.braking.onboard): the
  fixed-block driver's service curve, or the moving-block SBD supervision (worst-case or
  statistical table);
* :class:`AdhesionSupervision` -- moving-block-adhesion: the true adhesion caps the brakes,
  the train senses and reports it (traci_control.adhesion_loop), and the on-board table is its
  type's for the adhesion mapped ahead;
* :class:`EtcsSupervision` -- a train with ETCS on-board (traci_control.etcs_supervisor): the
  driver on the P curve, interventions at SBI/EBI; other train types of the mix keep theirs;
* :class:`FreightSupervision` -- PTC freight (traci_control.freight): the engineer, the PTC
  enforcement and the true air brakes set the speed.

An approach's margin is the room left at the MA after braking from the current speed at the
train's true rate (the rail's under adhesion); a freight train's is its distance to the MA.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from capacity.braking.onboard import AuthorityModel, SbdSupervisionModel
from capacity.braking.sbd_table import AdhesionTables
from capacity.ptc.engineer import Handling
from traci_control.adhesion_loop import AdhesionLoop
from traci_control.etcs_supervisor import EtcsSupervisor, Situation
from traci_control.freight import FreightInput, FreightLoop
from traci_control.live_train import ControlledTrain
from traci_control.trains import Phase

#: A freight train's handlings in which the MA is what it brakes for (an approach).
BRAKING = (Handling.BRAKE, Handling.PENALTY, Handling.EMERGENCY)


@dataclass(frozen=True, slots=True)
class TrainStep:
    """One train this step, its state machine advanced: MA, the driver's ceiling (line speed
    and station curve) and the line speed alone, the station stop ahead (None: none), and the
    acceleration it was observed to make over the step."""

    train: ControlledTrain
    tail_m: float
    accel_mps2: float
    ma_m: float
    ceiling_mps: float
    line_mps: float
    stop_m: float | None
    waits_for: frozenset[str] = frozenset()  # the trains that set its MA (none: no limit)

    @property
    def dwelling(self) -> bool:
        return self.train.state.phase is Phase.DWELLING


@dataclass(frozen=True, slots=True)
class Command:
    """What SUMO is told (``speed_mps``), the speed checked next step (``permitted_mps``; inf:
    the supervision checks itself), the trajectory's permitted speed, and the approach."""

    speed_mps: float
    permitted_mps: float
    shown_mps: float
    binding: bool
    margin_m: float

    @classmethod
    def permit(cls, permitted_mps: float, binding: bool, margin_m: float) -> Command:
        return cls(permitted_mps, permitted_mps, permitted_mps, binding, margin_m)


class Supervision(Protocol):
    @property
    def rail_limited(self) -> bool:
        """Whether the rail, not only the brakes, may limit what a train achieves."""
        ...

    def speed_mps(self, train: ControlledTrain, observed_mps: float) -> float:
        """The train's speed this step (SUMO's, or the supervision's own physics)."""
        ...

    def command(self, steps: Sequence[TrainStep], time_s: float) -> list[Command]: ...

    def admit(self, train: ControlledTrain) -> None: ...

    def forget(self, vehicle_id: str) -> None: ...


@dataclass(frozen=True, slots=True)
class ModelSupervision:
    """Each train type's on-board model; its brakes (``brakes_mps2``) give the margin."""

    authorities: Sequence[AuthorityModel]
    brakes_mps2: Sequence[float]
    rail_limited: bool = False

    def speed_mps(self, train: ControlledTrain, observed_mps: float) -> float:
        return observed_mps

    def command(self, steps: Sequence[TrainStep], time_s: float) -> list[Command]:
        return [self.one(s, self.authorities[s.train.train_type], time_s) for s in steps]

    def sense(self, s: TrainStep, time_s: float) -> None:
        return None

    def one(self, s: TrainStep, model: AuthorityModel, time_s: float) -> Command:
        if s.dwelling:
            return Command.permit(0.0, False, math.nan)
        if s.ma_m == math.inf:
            return Command.permit(s.ceiling_mps, False, math.nan)
        ma_speed = model.permitted_speed_mps(s.ma_m - s.train.front_m)
        binding = ma_speed < s.ceiling_mps
        margin_m = self.margin_m(s, time_s) if binding else math.nan
        return Command.permit(min(s.ceiling_mps, ma_speed), binding, margin_m)

    def margin_m(self, s: TrainStep, time_s: float) -> float:
        v = s.train.speed_mps
        return s.ma_m - s.train.front_m - v * v / (2.0 * self.brakes_mps2[s.train.train_type])

    def admit(self, train: ControlledTrain) -> None:
        return None

    def forget(self, vehicle_id: str) -> None:
        return None


@dataclass(frozen=True, slots=True)
class AdhesionSupervision:
    """The adhesion scheme: true adhesion, sensing and the table for the adhesion ahead."""

    loop: AdhesionLoop
    tables: Sequence[AdhesionTables]  # each train type's (none: the types' own models)
    models: Sequence[Sequence[AuthorityModel]]  # per type, one per table
    fallback: ModelSupervision
    dt_s: float
    rail_limited: bool = True

    @classmethod
    def of(cls, loop: AdhesionLoop, tables: Sequence[AdhesionTables],
           fallback: ModelSupervision, dt_s: float) -> AdhesionSupervision:
        models = [[SbdSupervisionModel(t, dt_s) for t in by_mu.tables] for by_mu in tables]
        return cls(loop, tables, models, fallback, dt_s)

    def speed_mps(self, train: ControlledTrain, observed_mps: float) -> float:
        return observed_mps

    def command(self, steps: Sequence[TrainStep], time_s: float) -> list[Command]:
        """Train by train: sense (truth caps the brakes, the map learns), then command."""
        commands = []
        for s in steps:
            self.sense(s, time_s)
            c = self.fallback.one(s, self._model(s), time_s)
            if c.binding:
                c = Command.permit(c.permitted_mps, True, self.margin_m(s, time_s))
            commands.append(c)
        return commands

    def sense(self, s: TrainStep, time_s: float) -> None:
        train = s.train
        train.decel_cap_mps2 = self.loop.sense(
            train.vehicle_id, train.direction, train.front_m, s.tail_m, s.accel_mps2, time_s,
            self.fallback.brakes_mps2[train.train_type])

    def _model(self, s: TrainStep) -> AuthorityModel:
        """The type's table for the adhesion mapped from the tail to the MA (no MA: none
        needed)."""
        k = s.train.train_type
        if not self.tables or s.dwelling or s.ma_m == math.inf:
            return self.fallback.authorities[k]
        mu = self.loop.sbd_mu(s.train.vehicle_id, s.train.direction, s.tail_m, s.ma_m)
        return self.models[k][self.tables[k].index_for_mu(mu)]

    def margin_m(self, s: TrainStep, time_s: float) -> float:
        train, v = s.train, s.train.speed_mps
        decel = self.loop.true_decel_mps2(train.direction, s.tail_m, s.ma_m, time_s,
                                          self.fallback.brakes_mps2[train.train_type])
        return s.ma_m - train.front_m - v * v / (2.0 * decel)

    def admit(self, train: ControlledTrain) -> None:
        return None

    def forget(self, vehicle_id: str) -> None:
        self.loop.forget(vehicle_id)


@dataclass(frozen=True, slots=True)
class EtcsSupervision:
    """ETCS on-board units for the types that have one; the others keep ``fallback``."""

    etcs: EtcsSupervisor
    fallback: ModelSupervision | AdhesionSupervision

    @property
    def rail_limited(self) -> bool:
        return self.fallback.rail_limited

    def speed_mps(self, train: ControlledTrain, observed_mps: float) -> float:
        return observed_mps

    def command(self, steps: Sequence[TrainStep], time_s: float) -> list[Command]:
        return [self._one(s, time_s) for s in steps]

    def _one(self, s: TrainStep, time_s: float) -> Command:
        train = s.train
        if s.dwelling or not self.etcs.supervises(train.train_type):
            return self.fallback.command([s], time_s)[0]
        self.fallback.sense(s, time_s)
        permitted, binding = self.etcs.command(
            Situation(train.vehicle_id, train.direction, train.train_type, train.front_m,
                      s.tail_m, train.speed_mps, s.ma_m, s.stop_m, s.ceiling_mps), time_s)
        margin_m = self.fallback.margin_m(s, time_s) if binding else math.nan
        return Command.permit(permitted, binding, margin_m)

    def admit(self, train: ControlledTrain) -> None:
        self.fallback.admit(train)

    def forget(self, vehicle_id: str) -> None:
        self.fallback.forget(vehicle_id)


@dataclass(frozen=True, slots=True)
class FreightSupervision:
    """PTC freight: the freight loop's physics set every train's speed."""

    loop: FreightLoop
    rail_limited: bool = False

    def speed_mps(self, train: ControlledTrain, observed_mps: float) -> float:
        return self.loop.speed_mps(train.vehicle_id)

    def command(self, steps: Sequence[TrainStep], time_s: float) -> list[Command]:
        inputs = [FreightInput(s.train.vehicle_id, s.train.front_m, s.tail_m, s.ma_m,
                               s.line_mps, s.dwelling) for s in steps]
        speeds = self.loop.step(inputs, time_s) if inputs else []
        return [Command(speed, math.inf, inp.limit_mps, self._binding(s),
                        s.ma_m - s.train.front_m)
                for s, inp, speed in zip(steps, inputs, speeds, strict=True)]

    def _binding(self, s: TrainStep) -> bool:
        return (s.ma_m < math.inf and s.train.state.moving
                and self.loop.handling(s.train.vehicle_id) in BRAKING)

    def admit(self, train: ControlledTrain) -> None:
        self.loop.admit(train.vehicle_id, train.direction, train.train_type)

    def forget(self, vehicle_id: str) -> None:
        self.loop.forget(vehicle_id)
