"""Signalling schemes: fixed-block occupancy and aspect horizon, moving block, block layout.

Expected movement authorities (MA) are derived by hand from the traci_control.schemes
docstring: block k is [b_k, b_k+1); it is occupied from the front passing b_k until the
tail passes b_k+1; with N aspects a train whose front is in block i gets
MA = b_min(k, i+N), k the first occupied block beyond block i; a train before the first
signal counts as being in block -1; beyond the last signal the MA is inf.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from traci_control.schemes import FixedBlock, MovingBlock

# Five 100 m blocks: block 0 = [0, 100), ..., block 4 = [400, 500); exit track beyond 500.
B = (0.0, 100.0, 200.0, 300.0, 400.0, 500.0)
INF = math.inf


def authorities(scheme: FixedBlock | MovingBlock, trains: list[tuple[float, float]]) -> list[float]:
    """MA per (front, tail) train, trains listed front-most first."""
    fronts = np.array([f for f, _ in trains], dtype=float)
    tails = np.array([t for _, t in trains], dtype=float)
    return [float(m) for m in scheme.authorities_m(fronts, tails)]


def occupied_blocks(scheme: FixedBlock, trains: list[tuple[float, float]]) -> list[int]:
    """Indices k of the occupied blocks [b_k, b_k+1) (``occupied`` also holds the approach)."""
    fronts = np.array([f for f, _ in trains], dtype=float)
    tails = np.array([t for _, t in trains], dtype=float)
    occ = scheme.occupied(fronts, tails)
    return [k for k in range(scheme.n_blocks) if occ[k + 1]]


# --- fixed block: occupancy ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("front_m", "tail_m", "blocks"),
    [
        (150.0, 120.0, [1]),  # wholly inside block 1
        (250.0, 150.0, [1, 2]),  # straddles b_2: occupies both blocks
        (200.0, 120.0, [1, 2]),  # front exactly at b_2 has entered block 2
        (250.0, 200.0, [2]),  # tail exactly at b_2 has cleared block 1
        (450.0, 50.0, [0, 1, 2, 3, 4]),  # a long train holds every block it covers
        (50.0, -100.0, [0]),  # straddles the first signal
        (-10.0, -100.0, []),  # wholly before the first signal: the approach is no block
        (550.0, 450.0, [4]),  # straddles the last signal: the exit track is no block
        (700.0, 600.0, []),  # wholly on the exit track
    ],
)
def test_occupancy_from_front_entering_to_tail_clearing(
    front_m: float, tail_m: float, blocks: list[int]
) -> None:
    """A block is occupied from the front reaching its entrance until the tail passes its exit."""
    assert occupied_blocks(FixedBlock(B), [(front_m, tail_m)]) == blocks


def test_occupancy_of_several_trains_is_the_union() -> None:
    """Two trains' occupancies add up; the gap between them stays clear."""
    assert occupied_blocks(FixedBlock(B), [(450.0, 420.0), (150.0, 50.0)]) == [0, 1, 4]


# --- fixed block: movement authority ---------------------------------------------------------


@pytest.mark.parametrize(
    ("front_m", "aspects", "ma_m"),
    [
        # front in block 1: MA = b_(1+N)
        (150.0, 2, 300.0),
        (150.0, 3, 400.0),
        (150.0, 4, 500.0),
        # front exactly at b_1 is in block 1
        (100.0, 2, 300.0),
        # front in block 3: b_5 for N = 2; b_6 does not exist (exit track) for N = 3, 4
        (350.0, 2, 500.0),
        (350.0, 3, INF),
        (350.0, 4, INF),
        # front in the last block, 4: b_6 does not exist for any N
        (450.0, 2, INF),
    ],
)
def test_aspect_horizon_with_all_blocks_clear(front_m: float, aspects: int, ma_m: float) -> None:
    """With nothing ahead the MA is the horizon: N blocks on from the own block's entrance."""
    scheme = FixedBlock(B, aspects)
    assert authorities(scheme, [(front_m, front_m - 30.0)]) == [ma_m]


@pytest.mark.parametrize(("aspects", "ma_m"), [(2, 100.0), (3, 200.0), (4, 300.0)])
def test_train_before_the_first_signal(aspects: int, ma_m: float) -> None:
    """A train on the approach (block -1) sees N-1 blocks: MA = b_(N-1)."""
    scheme = FixedBlock(B, aspects)
    assert authorities(scheme, [(-20.0, -250.0)]) == [ma_m]


@pytest.mark.parametrize("aspects", [2, 3, 4])
@pytest.mark.parametrize("front_m", [500.0, 520.0, 5000.0])
def test_beyond_the_last_signal_the_ma_is_inf(front_m: float, aspects: int) -> None:
    """From the last signal on, a train runs off the exit track without a limit."""
    assert authorities(FixedBlock(B, aspects), [(front_m, front_m - 243.84)]) == [INF]


@pytest.mark.parametrize(
    ("leader", "follower_front_m", "aspects", "ma_m"),
    [
        # leader holds block 3: entrance b_3, inside every horizon from block 1 ...
        ((380.0, 320.0), 150.0, 4, 300.0),
        ((380.0, 320.0), 150.0, 3, 300.0),
        # ... and exactly at the 2-aspect horizon b_(1+2) = b_3
        ((380.0, 320.0), 150.0, 2, 300.0),
        # leader straddles b_3, so block 2 is the first occupied one
        ((320.0, 280.0), 150.0, 3, 200.0),
        # leader in block 3 lies beyond the 2-aspect horizon of block 0, b_2
        ((380.0, 320.0), 50.0, 2, 200.0),
        ((380.0, 320.0), 50.0, 3, 300.0),
        # the leader's tail just cleared block 2: the follower may enter it
        ((400.0, 300.0), 150.0, 4, 300.0),
        ((400.0, 299.0), 150.0, 4, 200.0),
        # a follower on the approach stops at the first signal when block 0 is held
        ((80.0, 10.0), -30.0, 3, 0.0),
    ],
)
def test_ma_is_the_entrance_of_the_first_occupied_block_ahead(
    leader: tuple[float, float], follower_front_m: float, aspects: int, ma_m: float
) -> None:
    """The follower's MA stops at the first block the leader holds (or the horizon, if nearer)."""
    scheme = FixedBlock(B, aspects)
    got = authorities(scheme, [leader, (follower_front_m, follower_front_m - 30.0)])
    assert got[1] == ma_m


def test_three_trains() -> None:
    """Each train stops at the nearest occupied block ahead; the leader only at its horizon."""
    scheme = FixedBlock(B, 3)
    trains = [(430.0, 410.0), (260.0, 230.0), (90.0, 20.0)]
    # leader in block 4: b_7 does not exist; middle in block 2: block 4 at b_4 (horizon b_5);
    # last in block 0: block 2 at b_2 (horizon b_3)
    assert authorities(scheme, trains) == [INF, 400.0, 200.0]


@pytest.mark.parametrize("overrun_m", [0.0, 1e-7])
def test_train_standing_at_its_ma_keeps_it(overrun_m: float) -> None:
    """A follower whose front is at its MA (the leader's block entrance) gets no MA past it.

    The controller accepts a front up to MA + 1e-6 m (controller.MA_TOLERANCE_M); the
    scheme must not then count the follower as inside the leader's block and hand it the
    next occupied block's entrance, which lies beyond the leader's tail.
    """
    scheme = FixedBlock(B, 3)
    leader = (250.0, 150.0)  # holds blocks 1 and 2
    follower_front_m = 100.0 + overrun_m  # stopped at b_1, the MA it was given
    assert authorities(scheme, [leader, (70.0, 0.0)])[1] == 100.0
    ma_m = authorities(scheme, [leader, (follower_front_m, follower_front_m - 100.0)])[1]
    assert ma_m <= leader[1]
    assert ma_m == 100.0


# --- fixed block: invariants -----------------------------------------------------------------


def block_of(boundaries_m: tuple[float, ...], pos_m: float) -> int:
    """0 on the approach, k+1 in block k, len(boundaries_m) on the exit track."""
    return bisect.bisect_right(boundaries_m, pos_m)


def tail_block_entrance_m(boundaries_m: tuple[float, ...], tail_m: float) -> float | None:
    """Entrance of the signalled block holding ``tail_m`` (None on the approach or exit track)."""
    k = block_of(boundaries_m, tail_m)
    return boundaries_m[k - 1] if 0 < k < len(boundaries_m) else None


@st.composite
def line_and_trains(draw: st.DrawFn) -> tuple[FixedBlock, list[tuple[float, float]]]:
    """Random signals and trains, front-most first, in states fixed block can reach.

    Trains do not overlap, and no follower's front is past the entrance of the block that
    holds the leader's tail (it was never given an MA beyond it); standing exactly at that
    entrance is allowed, as the controller allows a front at its MA.  Positions lie on a
    5 m grid and signals on a 10 m grid, so fronts and tails fall on signals often.
    """
    n_blocks = draw(st.integers(1, 8))
    lengths = draw(st.lists(st.integers(1, 30), min_size=n_blocks, max_size=n_blocks))
    boundaries = tuple(float(10 * sum(lengths[:k])) for k in range(n_blocks + 1))
    aspects = draw(st.sampled_from([2, 3, 4]))
    front = 5.0 * draw(st.integers(-20, 10 * sum(lengths) // 5 + 40))
    trains: list[tuple[float, float]] = []
    for _ in range(draw(st.integers(1, 6))):
        if trains:
            entrance = tail_block_entrance_m(boundaries, trains[-1][1])
            front = front if entrance is None else min(front, entrance)
        tail = front - 5.0 * draw(st.integers(1, 60))
        trains.append((front, tail))
        front = tail - 5.0 * draw(st.integers(0, 60))
    return FixedBlock(boundaries, aspects), trains


@given(line_and_trains())
def test_ma_is_a_signal_not_behind_the_front(
    case: tuple[FixedBlock, list[tuple[float, float]]],
) -> None:
    """Every MA is a signal (or inf) at or ahead of the train's front -- or, for a train
    before the first signal behind one whose tail is still there, that train's tail (it
    runs on sight: no block there)."""
    scheme, trains = case
    first = scheme.boundaries_m[0]
    leaders = [None, *trains[:-1]]
    for (front_m, _), leader, ma_m in zip(trains, leaders, authorities(scheme, trains),
                                          strict=True):
        assert ma_m >= front_m
        if leader is not None and front_m < first and leader[1] < first:
            assert ma_m == min(leader[1], first)
        else:
            assert ma_m == INF or ma_m in scheme.boundaries_m


@given(line_and_trains())
def test_follower_ma_never_beyond_the_leader_tail(
    case: tuple[FixedBlock, list[tuple[float, float]]],
) -> None:
    """A follower's MA is at most the entrance of the block holding the leader's tail.

    Only where the leader's tail is in a signalled block: the approach and the exit track
    are no blocks (test_train_before_the_first_signal, test_beyond_the_last_signal_...).
    """
    scheme, trains = case
    ma = authorities(scheme, trains)
    for (_, leader_tail_m), (front_m, _), ma_m in zip(trains, trains[1:], ma[1:], strict=False):
        entrance_m = tail_block_entrance_m(scheme.boundaries_m, leader_tail_m)
        if entrance_m is not None:
            assert ma_m <= entrance_m <= leader_tail_m
        elif front_m < scheme.boundaries_m[0] and leader_tail_m < scheme.boundaries_m[0]:
            assert ma_m <= leader_tail_m  # both on the approach: on sight


@given(line_and_trains())
def test_ma_within_the_aspect_horizon(case: tuple[FixedBlock, list[tuple[float, float]]]) -> None:
    """No MA lies beyond b_(i+N), the end of the aspect horizon of the front's block i."""
    scheme, trains = case
    edges = (-INF, *scheme.boundaries_m, *([INF] * scheme.aspects))
    for (front_m, _), ma_m in zip(trains, authorities(scheme, trains), strict=True):
        assert ma_m <= edges[block_of(scheme.boundaries_m, front_m) + scheme.aspects]


@pytest.mark.parametrize(
    ("boundaries", "aspects"),
    [((0.0, 100.0), 1), ((0.0, 100.0), 5), ((0.0,), 3), ((0.0, 100.0, 100.0), 3),
     ((100.0, 0.0), 3)],
)
def test_fixed_block_rejects_bad_layouts(boundaries: tuple[float, ...], aspects: int) -> None:
    """Aspects other than 2-4, fewer than two signals or unsorted signals are refused."""
    with pytest.raises(ValueError):
        FixedBlock(boundaries, aspects)


# --- moving block ----------------------------------------------------------------------------


def test_moving_block_ma_is_the_leader_tail_minus_margin() -> None:
    """MA = tail of the train ahead - margin; the front-most train has no limit."""
    trains = [(1000.0, 900.0), (600.0, 500.0), (200.0, 100.0)]
    assert authorities(MovingBlock(10.0), trains) == [INF, 890.0, 490.0]
    assert authorities(MovingBlock(), trains) == [INF, 900.0, 500.0]


def test_moving_block_without_trains() -> None:
    """No trains, no authorities."""
    assert authorities(MovingBlock(5.0), []) == []


def test_moving_block_rejects_negative_margin() -> None:
    """A negative margin would let the follower's front into the leader's tail."""
    with pytest.raises(ValueError, match="margin_m"):
        MovingBlock(-0.1)



def test_the_overlap_beyond_a_signal_must_be_free_too() -> None:
    """The leader's tail 10 m past the signal at 200 m: without an overlap the follower may run
    up to that signal; with a 20 m overlap the signal's overlap is not free yet, so it stops at
    the one before (100 m); once the tail is 20 m past, it may run up to 200 m again."""
    fronts, follower = np.array([400.0, 50.0]), 50.0
    for overlap_m, tail_m, ma_m in ((0.0, 210.0, 200.0), (20.0, 210.0, 100.0),
                                    (20.0, 220.5, 200.0)):
        scheme = FixedBlock((0.0, 100.0, 200.0, 300.0, 1000.0), aspects=4, overlap_m=overlap_m)
        ma = scheme.authorities_m(fronts, np.array([tail_m, follower - 10.0]))
        assert ma[1] == ma_m
