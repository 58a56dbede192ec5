"""Penalty and emergency profiles of many trains at once, TTCI PBEA v3.3 F3.9 / F3.11 in numpy.

The same integration as :mod:`capacity.ptc.profile` (which stays the readable reference and is
what :func:`tests.test_ptc_batch` compares against), organised for a simulation that predicts
every second for every freight train:

- **The air brake is separated from the motion.**  The F3.3 model is driven by the head-end
  BPP alone (``BPP_FRONT,t = BPP_FRONT,CUR - rate * t``), never by speed or position, so the
  brake shoe force of every predicted step, F_B,SHOE / F_B,NOM, is a function of the current
  air brake status only: :func:`shoe_schedule`.  A released, charged brake -- the state of
  nearly every train nearly all the time -- gives the same schedule every cycle, which is
  cached; the schedule also ends early once the air brake has settled (the state repeats).
- **The motion is vectorised over trains**: one numpy pass per predicted step advances every
  train (F3.5 forces, F3.9 Newton step cut at v = 0), with the grade and curvature under each
  train from elevations and cumulative heading interpolated on arrays (F3.4).
- **Several tracks share one coordinate**: :class:`TrackSet` lays each track's profile out at
  its own offset, so trains of both directions go through one pass.

``Physics`` carries, per train, the consist quantities of F3.5 plus optional true/nominal
factors (weight, resistance, shoe friction, brake force) so that a perturbed "true train"
(F2) runs the same code; the nominal prediction has every factor 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Final

import numpy as np
from numpy.typing import NDArray

from capacity.ptc import airbrake
from capacity.ptc import constants as k
from capacity.ptc.airbrake import AirBrakeParams, AirBrakeState
from capacity.ptc.consist import Consist
from capacity.ptc.dynamic_brake import DB_SPEED_EXPONENT, V_DB_CUTOFF_MPH, V_DB_FLAT_MPH
from capacity.ptc.profile import DEFAULT_DT_S, DEFAULT_MAX_STEPS, FTPS_PER_MPH, BrakeApplication
from capacity.ptc.track import PiecewiseProfile

FloatArray = NDArray[np.float64]

#: Distance the end grades are extended beyond a profile (ft): further than any stop or train.
EXTEND_FT: Final = 1.0e6
#: Gap between the tracks of a TrackSet (ft): more than twice EXTEND_FT.
TRACK_SPACING_FT: Final = 1.0e7


@lru_cache(maxsize=4096)
def shoe_schedule(brake: AirBrakeState, air: AirBrakeParams, application: BrakeApplication,
                  dt_s: float = DEFAULT_DT_S,
                  max_steps: int = DEFAULT_MAX_STEPS) -> tuple[float, ...]:
    """F_B,SHOE / F_B,NOM at the start of every predicted step (F3.3.5, F3.9, F3.11).

    Entry 0 is the current status unchanged (F3.9: "previously determined"); entry n follows
    n steps of :func:`airbrake.step` with the head-end BPP reduced at the application's rate
    (held at 0 psi), times the F3.11 factor for emergency.  The tuple stops once the air brake
    state repeats with the BPP at 0: every later step has its last value.
    """
    bpp_cur = brake.brake_pipe.bpp_front_psi
    schedule = [airbrake.brake_shoe_force_lbf(1.0, brake.bcp_psi)]
    for n in range(1, max_steps + 1):
        bpp_t = max(bpp_cur - application.bpp_rate_psi_s * n * dt_s, 0.0)
        new = airbrake.step(brake, bpp_t, None, dt_s, air)
        schedule.append(application.shoe_factor * airbrake.brake_shoe_force_lbf(1.0, new.bcp_psi))
        if bpp_t == 0.0 and new == brake:
            break
        brake = new
    return tuple(schedule)


@dataclass(frozen=True, slots=True, eq=False)
class TrackSet:
    """Several F3.4 track profiles on one axis: profile ``i`` starts at ``offsets_ft[i]``.

    >>> from capacity.ptc.track import CurvatureSection
    >>> hill = PiecewiseProfile(((0.0, 0.0), (1000.0, 10.0)), (CurvatureSection(0.0, 100.0, 2.0),))
    >>> ts = TrackSet.of([hill, hill])
    >>> x = np.array([500.0, ts.offsets_ft[1] + 2000.0])
    >>> ts.elevation_ft(x).round(6).tolist(), ts.heading_deg(x).tolist()
    ([5.0, 20.0], [2.0, 2.0])
    """

    offsets_ft: tuple[float, ...]
    _x_ft: FloatArray = field(repr=False)
    _z_ft: FloatArray = field(repr=False)
    _hx_ft: FloatArray = field(repr=False)
    _h_deg: FloatArray = field(repr=False)

    @classmethod
    def of(cls, profiles: Sequence[PiecewiseProfile]) -> TrackSet:
        offsets = tuple(i * TRACK_SPACING_FT for i in range(len(profiles)))
        elev = [_extended_elevation(p, o) for p, o in zip(profiles, offsets, strict=True)]
        head = [_cumulative_heading(p, o) for p, o in zip(profiles, offsets, strict=True)]
        return cls(offsets, np.concatenate([e[0] for e in elev]),
                   np.concatenate([e[1] for e in elev]),
                   np.concatenate([h[0] for h in head]), np.concatenate([h[1] for h in head]))

    def elevation_ft(self, x_ft: FloatArray) -> FloatArray:
        return np.interp(x_ft, self._x_ft, self._z_ft)

    def heading_deg(self, x_ft: FloatArray) -> FloatArray:
        """Hdg_TOT from far behind the profile's start up to ``x_ft`` (F3.4.2)."""
        return np.interp(x_ft, self._hx_ft, self._h_deg)


def _extended_elevation(profile: PiecewiseProfile, offset_ft: float
                        ) -> tuple[FloatArray, FloatArray]:
    """Elevation points with the end grades continued EXTEND_FT beyond both ends."""
    pts = np.array(profile.elevation_points_ft, dtype=float)
    x, z = pts[:, 0], pts[:, 1]
    if len(x) == 1:
        g0 = g1 = 0.0
    else:
        g0 = (z[1] - z[0]) / (x[1] - x[0])
        g1 = (z[-1] - z[-2]) / (x[-1] - x[-2])
    x_ext = np.concatenate(([x[0] - EXTEND_FT], x, [x[-1] + EXTEND_FT]))
    z_ext = np.concatenate(([z[0] - g0 * EXTEND_FT], z, [z[-1] + g1 * EXTEND_FT]))
    return x_ext + offset_ft, z_ext


def _cumulative_heading(profile: PiecewiseProfile, offset_ft: float
                        ) -> tuple[FloatArray, FloatArray]:
    """Cumulative heading change at the curve ends (linear along each curve, F3.4.2)."""
    first = profile.elevation_points_ft[0][0]
    xs, hs, total = [first - EXTEND_FT], [0.0], 0.0
    for c in profile.curvature_sections:
        xs.append(c.start_ft)
        hs.append(total)
        total += c.heading_change_deg
        xs.append(c.end_ft)
        hs.append(total)
    xs.append(max(xs[-1], profile.elevation_points_ft[-1][0]) + EXTEND_FT)
    hs.append(total)
    return np.array(xs) + offset_ft, np.array(hs)


@dataclass(frozen=True, slots=True, eq=False)
class Physics:
    """Per-train F3.5 inputs of a batch (US units); factors are true/nominal ratios (F2)."""

    length_ft: FloatArray
    w_tons: FloatArray
    n_axles: FloatArray
    n_locs: FloatArray
    k_aero: FloatArray  # 0.294 N_LOCS + 0.07 N_CARS (F3.5.3)
    f_b_nom_lbf: FloatArray
    db_coeff: FloatArray  # DB_COEFF of F3.6 where the dynamic brake is active, else 0
    resistance: FloatArray
    cof: FloatArray

    @classmethod
    def of(cls, consists: Sequence[Consist], *, db_coeff: Sequence[float] | None = None,
           weight: Sequence[float] | None = None, resistance: Sequence[float] | None = None,
           cof: Sequence[float] | None = None,
           brake_force: Sequence[float] | None = None) -> Physics:
        n = len(consists)

        def arr(values: Sequence[float] | None, default: float = 1.0) -> FloatArray:
            return np.full(n, default) if values is None else np.asarray(values, dtype=float)

        w = np.array([c.w_train_tons for c in consists]) * arr(weight)
        return cls(
            length_ft=np.array([c.length_ft for c in consists]),
            w_tons=w,
            n_axles=np.array([float(c.n_axles_total) for c in consists]),
            n_locs=np.array([float(c.n_locs) for c in consists]),
            k_aero=np.array([k.K_AERO_LOCO * c.n_locs + k.K_AERO_CAR * c.n_cars
                             for c in consists]),
            f_b_nom_lbf=np.array([c.f_b_nom for c in consists]) * arr(brake_force),
            db_coeff=arr(db_coeff, 0.0),
            resistance=arr(resistance),
            cof=arr(cof),
        )

    @classmethod
    def concat(cls, parts: Sequence[Physics]) -> Physics:
        """The trains of ``parts`` in order, e.g. one row per train kept between cycles."""
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in cls.__dataclass_fields__))

    def terms(self) -> _Terms:
        """The per-train coefficients of F3.5's forces over m, computed once per batch."""
        w, inv_m = self.w_tons, k.G_FTPS2 / (self.w_tons * k.LB_PER_TON)
        res = self.resistance * inv_m
        return _Terms(
            grd=-k.GRADE_LBF_PER_TON_PCT * w * inv_m,
            crv=-k.CURVE_LBF_PER_TON_DEG * w * inv_m,
            res0=res * (k.DAVIS_A_LBF_PER_TON * w + k.DAVIS_AXLE_LBF * self.n_axles),
            res1=res * k.DAVIS_B_LBF_PER_TON_MPH * w,
            res2=res * self.k_aero,
            brk=self.cof * inv_m,
            db=self.db_coeff * self.n_locs * inv_m if self.db_coeff.any() else None,
        )

    def acceleration_ftps2(self, v_mph: FloatArray, grade_pct: FloatArray, crv: FloatArray,
                           shoe_lbf: FloatArray) -> FloatArray:
        """a = (F_GRD + F_CRV + F_RES + F_BRK + F_DB) / m, F_LOC = 0 (F3.5, F3.9), ft/s^2."""
        return self.terms().acceleration_ftps2(v_mph, grade_pct, crv, shoe_lbf)


@dataclass(frozen=True, slots=True, eq=False)
class _Terms:
    """F3.5's forces divided by the mass, per train: a = grd %G + crv Crv - res(v) - brk F COF."""

    grd: FloatArray
    crv: FloatArray
    res0: FloatArray
    res1: FloatArray
    res2: FloatArray
    brk: FloatArray
    db: FloatArray | None  # DB_COEFF N_LOCS / m where the dynamic brake is active

    def acceleration_ftps2(self, v_mph: FloatArray, grade_pct: FloatArray, crv: FloatArray,
                           shoe_lbf: FloatArray) -> FloatArray:
        cof = k.COF_BASE + k.COF_SPEED_TERM * np.exp(-k.COF_DECAY_PER_MPH * v_mph)  # F3.5.4
        a = (self.grd * grade_pct + self.crv * crv - self.res0
             - v_mph * (self.res1 + self.res2 * v_mph) - self.brk * shoe_lbf * cof)
        if self.db is not None:  # F3.11: F_DB held at its 20 mph value, 0 at <= 5 mph
            f_db = self.db * np.maximum(v_mph, V_DB_FLAT_MPH) ** DB_SPEED_EXPONENT
            a = a + np.where(v_mph > V_DB_CUTOFF_MPH, f_db, 0.0)
        return a


@dataclass(frozen=True, slots=True, eq=False)
class BatchProfiles:
    """Predicted profiles: ``x_ft[n, i]``, ``v_mph[n, i]`` for step n of train i (held at the
    stop), in each train's own track coordinate."""

    x_ft: FloatArray
    v_mph: FloatArray
    stop_ft: FloatArray  # +-inf where the horizon ended before v = 0
    equivalent_grade_pct: FloatArray  # F3.10 g: mean %Grd_AVG over each train's points
    direction: FloatArray

    def position_at_speed_ft(self, i: int, v_mph: float) -> float:
        """As :meth:`capacity.ptc.profile.BrakingProfile.position_at_speed_ft` for train i."""
        v, x = self.v_mph[:, i], self.x_ft[:, i]
        above = np.flatnonzero(v > v_mph)
        if len(above) == 0:
            return float(x[0])
        j = int(above[-1])
        if j == len(v) - 1:
            return float(self.direction[i]) * math.inf
        frac = (v_mph**2 - v[j] ** 2) / (v[j + 1] ** 2 - v[j] ** 2)
        return float(x[j] + (x[j + 1] - x[j]) * frac)


def _schedule_matrix(schedules: Sequence[tuple[float, ...]]) -> FloatArray:
    """Schedules as rows padded with their last value (rows: steps, columns: trains)."""
    longest = max(len(s) for s in schedules)
    out = np.empty((longest, len(schedules)))
    for i, s in enumerate(schedules):
        out[: len(s), i] = s
        out[len(s):, i] = s[-1]
    return out


def batch_profiles(tracks: TrackSet, track_index: Sequence[int], physics: Physics,
                   head_ft: Sequence[float], v_mph: Sequence[float],
                   schedules: Sequence[tuple[float, ...]], direction: Sequence[int] | None = None,
                   dt_s: float = DEFAULT_DT_S,
                   max_steps: int = DEFAULT_MAX_STEPS) -> BatchProfiles:
    """Every train's F3.9 profile from its head location, speed and :func:`shoe_schedule`.

    Train i runs on ``tracks`` profile ``track_index[i]``; locations in and out are in that
    profile's own coordinate.  Step for step the arithmetic of
    :func:`capacity.ptc.profile.penalty_profile`.
    """
    offset = np.asarray([tracks.offsets_ft[j] for j in track_index], dtype=float)
    dirs = np.ones(len(offset)) if direction is None else np.asarray(direction, dtype=float)
    x = np.asarray(head_ft, dtype=float) + offset
    v = np.asarray(v_mph, dtype=float).copy()
    shoe = _schedule_matrix(schedules) * physics.f_b_nom_lbf
    moving, terms, last = v > 0.0, physics.terms(), len(shoe) - 1
    grade, crv = under_train(tracks, x, dirs, physics.length_ft)
    grade_sum, n_points = grade.copy(), np.ones(len(x))
    xs, vs = [x], [v]
    for n in range(1, max_steps + 1):
        if not moving.any():
            break
        a = terms.acceleration_ftps2(v, grade, crv, shoe[min(n - 1, last)])
        x, v, stopped = _advance(x, v, a, dt_s, dirs, moving)
        grade, crv = under_train(tracks, x, dirs, physics.length_ft)  # unchanged if standing
        grade_sum += grade * moving
        n_points += moving
        moving &= ~stopped
        xs.append(x)
        vs.append(v)
    x_hist = np.array(xs) - offset
    stop = np.where(moving, dirs * math.inf, x_hist[-1])
    return BatchProfiles(x_hist, np.array(vs), stop, grade_sum / n_points, dirs)


def under_train(tracks: TrackSet, head_ft: FloatArray, dirs: FloatArray, length_ft: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
    """%Grd_AVG and Crv_AVG under each train (F3.4.1, F3.4.2), tail = head - dir * L.

    ``head_ft`` on the TrackSet's common axis (each profile's locations plus its offset).
    """
    n = len(head_ft)
    ends = np.concatenate((head_ft, head_ft - dirs * length_ft))
    elev, hdg = tracks.elevation_ft(ends), tracks.heading_deg(ends)
    grade = (elev[:n] - elev[n:]) / length_ft
    return grade * k.PERCENT, np.abs(hdg[:n] - hdg[n:]) / length_ft * k.CURVATURE_ARC_FT


def _advance(x: FloatArray, v_mph: FloatArray, a: FloatArray, dt_s: float, dirs: FloatArray,
             moving: NDArray[np.bool_]) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """F3.9's step (``capacity.ptc.profile.advance``) for the moving trains; the rest hold.

    A moving train has v > 0, so one that stops in this step decelerates (a < 0) and covers
    v tau / 2 = v^2 / (-2 a).
    """
    v_fps = v_mph * FTPS_PER_MPH
    v_new = v_fps + a * dt_s
    stopped = moving & (v_new <= 0.0)
    dist = v_fps * dt_s + a * (dt_s * dt_s / 2.0)
    if stopped.any():
        dist = np.where(stopped, v_fps * v_fps / np.where(stopped, -2.0 * a, 1.0), dist)
    x_out = x + dirs * dist * moving
    v_out = np.where(moving & ~stopped, v_new, 0.0) / FTPS_PER_MPH
    return x_out, v_out, stopped
