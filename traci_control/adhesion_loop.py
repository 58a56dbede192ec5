"""Adhesion in a live run: the ground truth the trains brake on, and what they know of it.

Every step, for every train (Thurston 2012 §6.5-6.7, Figure 17):

1. **truth**: SUMO's braking of the train is capped at the true adhesion under it -- the lowest
   mu between its tail and front times g, and never above the brakes' capability (vType decel,
   set through the port, traci_control.port);
2. **sensing**: the contaminant sensor reads the channels under the front with noise; while the
   train brakes or accelerates hard (|a| >= ``observe_accel_mps2``) the wheel-slip protection
   also sees the true adhesion, with noise (once per ``OBSERVATION_SPACING_M`` of travel), and
   the train's RLS estimator is updated (the sensor is read every ``SENSE_SPACING_M``);
3. **reporting**: the estimator's value for the rail just covered goes to its direction's
   shared map (capacity.adhesion.map), which the trains behind brake on.

A train's SBD uses the lowest of the map between its tail and its MA and its own latest
estimate (what its sensor reads under it now).  The maps start from the true adhesion at the
start of the run, as earlier service would have confirmed it (an assumption: a capacity study
measures service in progress, not the first trains of the day).

Line positions: the field's zones are metres from the first station along the line; the down
track's route runs the other way, so its positions are mirrored over the line length.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Final

import numpy as np

from capacity.adhesion.estimator import RlsState
from capacity.adhesion.map import AdhesionMap, MapRules
from capacity.core.units import G_MPS2
from capacity.model.track import TrackDatabase
from capacity.run.spec import AdhesionSetup
from traci_control import sumo_api
from traci_control.port import TrainPort

#: Hard braking or traction yields an adhesion observation at most once per this much travel
#: (one wheel-slip-protection reading per event; §6.6 had one every 3,300 ft on average).
OBSERVATION_SPACING_M: Final = 25.0
#: The contaminant sensor is read (and the map reported to) every this much travel, and at
#: least this often while the train stands.
SENSE_SPACING_M: Final = 10.0
SENSE_INTERVAL_S: Final = 10.0


class _LinePositions:
    """Route position of one direction -> line position (metres from the first station)."""

    def __init__(self, track: TrackDatabase, line_length_m: float, mirrored: bool) -> None:
        self._origin_m = track.stations[0].stop_pos_m
        self._line_length_m = line_length_m
        self._mirrored = mirrored

    def interval(self, start_m: float, end_m: float) -> tuple[float, float]:
        """Line interval covered by the route interval [start_m, end_m]."""
        a, b = start_m - self._origin_m, end_m - self._origin_m
        if self._mirrored:
            a, b = self._line_length_m - b, self._line_length_m - a
        return a, b

    def point(self, pos_m: float) -> float:
        return self.interval(pos_m, pos_m)[0]


class AdhesionLoop:
    """Truth, per-train estimators and the shared maps of one run."""

    def __init__(
        self,
        setup: AdhesionSetup,
        tracks: Mapping[str, TrackDatabase],
        max_decel_mps2: float,
        rules: MapRules | None,
        rng: np.random.Generator,
        port: TrainPort = sumo_api,
    ) -> None:
        self._setup = setup
        self._port = port
        self._max_decel_mps2 = max_decel_mps2
        self._rng = rng
        first = next(iter(tracks.values()))
        line_m = first.stations[-1].stop_pos_m - first.stations[0].stop_pos_m
        self._line = {
            d: _LinePositions(t, line_m, mirrored=(d == "down")) for d, t in tracks.items()
        }
        self.maps = {d: self._seeded_map(d, t, rules) for d, t in tracks.items()} if rules else {}
        self._states: dict[str, RlsState] = {}
        self._own_mu: dict[str, float] = {}
        self._observed_at: dict[str, float] = {}
        self._last_read: dict[str, tuple[float, float]] = {}
        self._reported_to: dict[str, float] = {}
        self._decel_set: dict[str, float] = {}
        self.observations = 0

    def _seeded_map(self, direction: str, track: TrackDatabase, rules: MapRules) -> AdhesionMap:
        """A map holding the lowest true adhesion of each segment at time 0."""
        n = AdhesionMap(track.length_m, rules).mu.size
        line = self._line[direction]
        seed = [
            self._setup.field.min_mu(*line.interval(k * rules.segment_m, (k + 1) * rules.segment_m),
                                     0.0)
            for k in range(n)
        ]
        return AdhesionMap(track.length_m, rules, np.array(seed))

    def true_decel_mps2(
        self, direction: str, start_m: float, end_m: float, time_s: float,
        brakes_mps2: float | None = None,
    ) -> float:
        """Braking the rail allows over a route interval: lowest true mu times g, capped at
        the train's brakes (``brakes_mps2``, default the run's)."""
        a, b = self._line[direction].interval(start_m, max(end_m, start_m))
        mu = self._setup.field.min_mu(a, b, time_s)
        cap = self._max_decel_mps2 if brakes_mps2 is None else brakes_mps2
        return min(mu * G_MPS2, cap)

    def sense(
        self,
        train_id: str,
        direction: str,
        front_m: float,
        tail_m: float,
        accel_mps2: float,
        time_s: float,
        brakes_mps2: float | None = None,
    ) -> float:
        """One step of truth, sensing, estimation and reporting; the braking cap it set."""
        decel = self.true_decel_mps2(direction, tail_m, front_m, time_s, brakes_mps2)
        if not abs(decel - self._decel_set.get(train_id, math.nan)) <= 1e-9:
            self._port.set_decel(train_id, decel)
            self._decel_set[train_id] = decel
        last_m, last_s = self._last_read.get(train_id, (-math.inf, -math.inf))
        moved = abs(front_m - last_m) >= SENSE_SPACING_M or time_s - last_s >= SENSE_INTERVAL_S
        if self.maps and moved:
            self._last_read[train_id] = (front_m, time_s)
            self._sense_and_report(train_id, direction, front_m, accel_mps2, time_s)
        return decel

    def _sense_and_report(
        self, train_id: str, direction: str, front_m: float, accel_mps2: float, time_s: float
    ) -> None:
        """Read the channels under the front, maybe observe mu, estimate, report to the map."""
        setup = self._setup
        truth = np.array(setup.field.channels_at(self._line[direction].point(front_m), time_s))
        reading = setup.sensor.read(truth[None, :], self._rng)[0]
        state = self._states.get(train_id) or setup.estimator.initial_state()
        if abs(accel_mps2) >= setup.observe_accel_mps2 and self._due(train_id, front_m):
            mu_obs = float(truth @ setup.field.coefficients)
            mu_obs += float(self._rng.normal(0.0, setup.observation_noise_sd))
            state = setup.estimator.update(state, reading, mu_obs)
            self.observations += 1
        self._states[train_id] = state
        start_m = self._reported_to.get(train_id, front_m)
        estimate = setup.estimator.estimate(state, reading)
        self._own_mu[train_id] = estimate
        self.maps[direction].report(train_id, min(start_m, front_m), front_m, estimate)
        self._reported_to[train_id] = front_m

    def _due(self, train_id: str, front_m: float) -> bool:
        """One observation per OBSERVATION_SPACING_M of travel while braking or accelerating."""
        last_m = self._observed_at.get(train_id, -math.inf)
        if abs(front_m - last_m) < OBSERVATION_SPACING_M:
            return False
        self._observed_at[train_id] = front_m
        return True

    def sbd_mu(self, train_id: str, direction: str, tail_m: float, ma_m: float) -> float:
        """Lowest of the map from the train's tail to its MA (Figure 18) and its own estimate."""
        mapped = self.maps[direction].min_mu(tail_m, max(ma_m, tail_m))
        return min(mapped, self._own_mu.get(train_id, mapped))

    def forget(self, train_id: str) -> None:
        """Drop a train that has left the network."""
        tables: tuple[dict[str, Any], ...] = (
            self._states, self._reported_to, self._decel_set, self._own_mu, self._observed_at,
            self._last_read,
        )
        for table in tables:
            table.pop(train_id, None)
