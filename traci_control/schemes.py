"""Signalling schemes: map the trains on one track to each train's movement authority (MA).

A scheme sees one direction's trains as arrays sorted from the front-most train backwards
(route positions in m) and returns, per train, the route position its front may not pass.
``math.inf`` means no limit within the simulated line (the train runs off the exit track).

Fixed block (cab-signal aspect model, documented in docs/models/signalling.md):
  * signals stand at the block boundaries ``b_0 < b_1 < ...`` -- the rail_signal nodes of the
    SUMO network (capacity.model.track.TrackDatabase.signal_positions_m) and the route end;
    block k is ``[b_k, b_k+1)``;
  * a block is occupied from the moment a train's front passes ``b_k`` until its tail
    passes ``b_k+1``;
  * with N aspects a train whose front is in block i knows the state of at most N-1
    blocks beyond its own (its aspect horizon): if the first occupied block beyond block i
    is block k, its MA is ``b_min(k, i+N)``, the entrance of the first occupied block or
    the end of the horizon, whichever comes first.  Blocks beyond the last signal are
    never occupied (the exit track);
  * the track before the first signal is no block either: a train there behind another
    train still there runs on sight, its MA that train's tail (a user network's first
    station may stand before its first signal; the generated lines insert trains beyond it).
Moving block, worst-case SBD: the MA is the tail of the train ahead minus a margin; the
follower's on-board model (capacity.braking.onboard.SbdSupervisionModel) keeps the IEEE 1698
worst-case SBD inside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class SignallingScheme(Protocol):
    def authorities_m(self, fronts_m: FloatArray, tails_m: FloatArray) -> FloatArray:
        """MA per train; trains sorted by front position, front-most first."""
        ...


@dataclass(frozen=True, slots=True)
class MovingBlock:
    margin_m: float = 0.0

    def __post_init__(self) -> None:
        if self.margin_m < 0:
            raise ValueError(f"margin_m must be >= 0, got {self.margin_m}")

    def authorities_m(self, fronts_m: FloatArray, tails_m: FloatArray) -> FloatArray:
        ma = np.empty_like(fronts_m)
        if len(ma):
            ma[0] = math.inf
            ma[1:] = tails_m[:-1] - self.margin_m
        return ma


@dataclass(frozen=True, slots=True)
class FixedBlock:
    """``overlap_m``: a train's tail must be that far beyond a signal before the signal may
    be approached (the overlap behind it must be free too): its occupancy reaches back so far."""

    boundaries_m: tuple[float, ...]
    aspects: int = 3
    overlap_m: float = 0.0
    _edges: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.aspects not in (2, 3, 4):
            raise ValueError(f"aspects must be 2, 3 or 4, got {self.aspects}")
        if not self.overlap_m >= 0.0:
            raise ValueError(f"overlap_m must be >= 0, got {self.overlap_m}")
        b = np.asarray(self.boundaries_m, dtype=float)
        if len(b) < 2 or np.any(np.diff(b) <= 0):
            raise ValueError("boundaries_m needs >= 2 strictly increasing positions")
        # -inf: the track before the first signal; +inf past the horizon beyond the last one.
        edges = np.concatenate(([-math.inf], b, np.full(self.aspects, math.inf)))
        object.__setattr__(self, "_edges", edges)

    @property
    def n_blocks(self) -> int:
        return len(self.boundaries_m) - 1

    def block_index(self, positions_m: FloatArray) -> NDArray[np.int64]:
        """Index into ``_edges`` of the block holding each position (0 = before b_0)."""
        return np.searchsorted(self._edges, positions_m, side="right").astype(np.int64) - 1

    def occupied(self, fronts_m: FloatArray, tails_m: FloatArray) -> NDArray[np.bool_]:
        """Occupancy of every block of ``_edges`` (block j spans edges j..j+1)."""
        occ = np.zeros(len(self._edges) - 1, dtype=bool)
        first, last = self.block_index(tails_m), self.block_index(fronts_m)
        for lo, hi in zip(first, last, strict=True):
            occ[lo : hi + 1] = True
        occ[0] = False  # the approach before the first signal is not a block
        occ[self.n_blocks + 1 :] = False  # the exit track beyond the last signal
        return occ

    def authorities_m(self, fronts_m: FloatArray, tails_m: FloatArray) -> FloatArray:
        tails_m = tails_m - self.overlap_m
        occ = self.occupied(fronts_m, tails_m)
        # the sentinel past the last block stands for "nothing occupied ahead"
        occupied_idx = np.append(np.flatnonzero(occ), len(self._edges))
        own = self.block_index(fronts_m)
        first_occ = occupied_idx[np.searchsorted(occupied_idx, own, side="right")]
        # A follower whose front reached a signal that its leader's tail has not yet
        # cleared (it stands at its MA, within the controller's tolerance) stays held there.
        held = np.zeros(len(own), dtype=bool)
        held[1:] = (
            (self.block_index(tails_m[:-1]) <= own[1:])
            & (own[1:] >= 1)
            & (own[1:] <= self.n_blocks)
        )
        first_occ = np.where(held, own, first_occ)
        limit = np.minimum(first_occ, own + self.aspects)
        limit = np.minimum(limit, len(self._edges) - 1)
        authorities: FloatArray = self._edges[limit].copy()
        # Before the first signal there is no block (a user network's first station may
        # stand there): a follower there behind a train still there runs on sight, to its tail.
        on_sight = np.zeros(len(own), dtype=bool)
        on_sight[1:] = (own[1:] == 0) & (self.block_index(tails_m[:-1]) == 0)
        authorities[on_sight] = np.minimum(authorities[on_sight],
                                           tails_m[np.flatnonzero(on_sight) - 1])
        return authorities
