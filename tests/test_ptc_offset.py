"""Target offset (TTCI PBEA v3.3 F3.10) and adjusted target offset (F3.2.6)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from capacity.ptc.offset import (
    OffsetConsist,
    PowerConfiguration,
    TrainTypeName,
    adjusted_target_offset_ft,
    equivalent_grade_pct,
    target_offset_ft,
    target_offset_m,
)

HE = PowerConfiguration.HEAD_END
DP = PowerConfiguration.DISTRIBUTED
REL = 1e-12  # the regressions are evaluated in double precision; hand sums are exact decimals

UNIT_LOADED_HE = OffsetConsist("unit", True, HE, 15000.0, 7000.0, 480)
MANIFEST_HE = OffsetConsist("manifest", True, HE, 6000.0, 6500.0, 400, n_load=60, n_empty=30)


def _unit_he_dec(g: float) -> float:
    # F3.10.1 TO_DEC, v = 40, W = 15000, L = 7000: 21.44 - 2.97g - 2.205 + 9.1 - 3.698
    return (24.637 - 2.97 * g) ** 2


def _unit_he_inc(g: float) -> float:
    # F3.10.1 TO_INC, v = 40: exp(3.096 - 0.911g + 0.156 + 0.3962 + 2.933)
    return math.exp(6.5812 - 0.911 * g)


def _manifest_he_dec(g: float) -> float:
    # F3.10.2 TO_DEC, v = 50, W = 6000, n = 400: (23.75 - 1.03g + 2.4 + 1.24)^2
    return (27.39 - 1.03 * g) ** 2


def _manifest_he_inc(g: float) -> float:
    # F3.10.2 TO_INC, v = 50: (21.8 - 2.12g + 0.66 + 1.48)^2
    return (23.94 - 2.12 * g) ** 2


@pytest.mark.parametrize("train_type", ["unit", "unit_aluminum_coal"])
@pytest.mark.parametrize("power", [HE, DP])
def test_empty_unit_train(train_type: TrainTypeName, power: PowerConfiguration) -> None:
    """F3.10.1 empty unit trains use one regression whatever the power configuration."""
    c = OffsetConsist(train_type, False, power, 5000.0, 6000.0, 400)
    # 0.326*40 - 1.358*1 + 0.000573*5000 + 0.000103*6000 - 0.891 = 13.04 - 1.358 + 2.865 + 0.618
    # - 0.891 = 14.274
    assert target_offset_ft(c, 40.0, 1.0) == pytest.approx(14.274**2, rel=REL)


def test_loaded_unit_dp() -> None:
    """F3.10.1 loaded unit train with DP."""
    c = OffsetConsist("unit", True, DP, 15000.0, 7000.0, 480)
    # 0.465*50 - 2.071*0.5 + 0.0000287*15000 + 0.000145*7000 + 0.709
    # = 23.25 - 1.0355 + 0.4305 + 1.015 + 0.709 = 24.369
    assert target_offset_ft(c, 50.0, 0.5) == pytest.approx(24.369**2, rel=REL)


def test_loaded_unit_head_end_three_pieces() -> None:
    """F3.10.1 loaded unit HE: TO_DEC for g <= 0, blend on 0 < g < 0.5, TO_INC for g >= 0.5."""
    # g = -1: 24.637 + 2.97 = 27.607
    assert target_offset_ft(UNIT_LOADED_HE, 40.0, -1.0) == pytest.approx(27.607**2, rel=REL)
    # g = 1: exp(6.5812 - 0.911) = exp(5.6702)
    assert target_offset_ft(UNIT_LOADED_HE, 40.0, 1.0) == pytest.approx(math.exp(5.6702), rel=REL)
    # g = 0.25: weights (1 - 0.25/0.5) = 0.5 and 0.25/0.5 = 0.5
    blend = 0.5 * (24.637 - 0.7425) ** 2 + 0.5 * math.exp(6.5812 - 0.22775)
    assert target_offset_ft(UNIT_LOADED_HE, 40.0, 0.25) == pytest.approx(blend, rel=REL)


def test_loaded_unit_head_end_boundaries_are_continuous() -> None:
    """At g = 0 the blend equals TO_DEC and at g = 0.5 it equals TO_INC (both branches)."""
    assert target_offset_ft(UNIT_LOADED_HE, 40.0, 0.0) == pytest.approx(_unit_he_dec(0.0), rel=REL)
    assert target_offset_ft(UNIT_LOADED_HE, 40.0, 1e-12) == pytest.approx(_unit_he_dec(0.0))
    assert target_offset_ft(UNIT_LOADED_HE, 40.0, 0.5) == pytest.approx(_unit_he_inc(0.5), rel=REL)
    assert target_offset_ft(UNIT_LOADED_HE, 40.0, 0.5 - 1e-12) == pytest.approx(_unit_he_inc(0.5))


def test_aluminum_coal_uses_unit_regressions() -> None:
    """F3.10.1 covers unit freight and unit aluminum coal alike."""
    alu = OffsetConsist("unit_aluminum_coal", True, HE, 15000.0, 7000.0, 480)
    for g in (-1.0, 0.25, 1.0):
        assert target_offset_ft(alu, 40.0, g) == target_offset_ft(UNIT_LOADED_HE, 40.0, g)


def test_manifest_dp() -> None:
    """F3.10.2 manifest with DP: exponential in v, g, W, n, N_LOAD, N_EMPTY."""
    c = OffsetConsist("manifest", True, DP, 6000.0, 6500.0, 400, n_load=60, n_empty=30)
    # 0.0457*50 + 0.0000278*6000 - 0.00795*400 + 0.03364*60 + 0.03223*30 + 3.568
    # = 2.285 + 0.1668 - 3.18 + 2.0184 + 0.9669 + 3.568 = 5.8251
    assert target_offset_ft(c, 50.0, 0.0) == pytest.approx(math.exp(5.8251), rel=REL)


def test_manifest_head_end_three_pieces() -> None:
    """F3.10.2 manifest HE: TO_DEC for g <= -0.5, blend on -0.5 < g < 0, TO_INC for g >= 0."""
    assert target_offset_ft(MANIFEST_HE, 50.0, -1.0) == pytest.approx(28.42**2, rel=REL)
    assert target_offset_ft(MANIFEST_HE, 50.0, 0.0) == pytest.approx(23.94**2, rel=REL)
    # g = -0.25: (1 - 0.5)*TO_INC - (-0.5)*TO_DEC, INC = 23.94 + 0.53, DEC = 27.39 + 0.2575
    blend = 0.5 * 24.47**2 + 0.5 * 27.6475**2
    assert target_offset_ft(MANIFEST_HE, 50.0, -0.25) == pytest.approx(blend, rel=REL)


def test_manifest_head_end_boundaries_are_continuous() -> None:
    """At g = -0.5 the blend equals TO_DEC and at g = 0 it equals TO_INC."""
    dec = _manifest_he_dec(-0.5)
    assert target_offset_ft(MANIFEST_HE, 50.0, -0.5) == pytest.approx(dec, rel=REL)
    assert target_offset_ft(MANIFEST_HE, 50.0, -0.5 + 1e-12) == pytest.approx(dec)
    inc = _manifest_he_inc(0.0)
    assert target_offset_ft(MANIFEST_HE, 50.0, -1e-12) == pytest.approx(inc)


def test_intermodal_both_configurations() -> None:
    """F3.10.3 intermodal with DP and with head end power."""
    dp = OffsetConsist("intermodal", True, DP, 4000.0, 8000.0, 300)
    he = OffsetConsist("intermodal", True, HE, 4000.0, 8000.0, 300)
    # DP: 0.338*50 - 2.031 + 0.0000475*4000 + 0.00605*300 = 16.9 - 2.031 + 0.19 + 1.815 = 16.874
    assert target_offset_ft(dp, 50.0, 1.0) == pytest.approx(16.874**2, rel=REL)
    # HE: 16.75 - 2.412 + 0.166 + 1.335 + 2.024 = 17.863
    assert target_offset_ft(he, 50.0, 1.0) == pytest.approx(17.863**2, rel=REL)


def test_si_edge_matches_us_core() -> None:
    """target_offset_m is the US regression with m/s in and metres out."""
    c = OffsetConsist.from_si("intermodal", True, HE, 4000.0 * 907.18474, 8000.0 * 0.3048, 300)
    assert c.w_cars_tons == pytest.approx(4000.0) and c.l_train_ft == pytest.approx(8000.0)
    assert target_offset_m(c, 50.0 * 0.44704, 1.0) == pytest.approx(17.863**2 * 0.3048)


def test_equivalent_grade_is_the_mean_of_the_steps() -> None:
    """F3.10: g = sum(%Grd_AVG) / N_STEP."""
    assert equivalent_grade_pct([1.0, 2.0, 3.0, -2.0]) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        equivalent_grade_pct([])


@pytest.mark.parametrize(
    "kwargs",
    [{"train_type": "freight"}, {"w_cars_tons": -1.0}, {"l_train_ft": math.nan}, {"n_total": -1}],
)
def test_invalid_consist_rejected(kwargs: dict[str, object]) -> None:
    """Bad consist data raise ValueError in __post_init__."""
    base: dict[str, object] = {
        "train_type": "unit", "loaded": True, "power": HE, "w_cars_tons": 1.0,
        "l_train_ft": 1.0, "n_total": 4,
    }
    with pytest.raises(ValueError):
        OffsetConsist(**(base | kwargs))  # type: ignore[arg-type]


def test_negative_speed_rejected() -> None:
    """Speeds are magnitudes."""
    with pytest.raises(ValueError):
        target_offset_ft(UNIT_LOADED_HE, -1.0, 0.0)


ALL_CONFIGS = [
    OffsetConsist(t, loaded, p, 0.0, 0.0, 0)
    for t in ("unit", "manifest", "intermodal")
    for loaded in (True, False)
    for p in (HE, DP)
]


@given(
    config=st.sampled_from(ALL_CONFIGS),
    v1=st.floats(20.0, 80.0),
    dv=st.floats(0.0, 20.0),
    g=st.floats(-2.0, 2.0),
    w=st.floats(0.0, 20000.0),
    length=st.floats(0.0, 12000.0),
    n=st.integers(0, 800),
)
def test_offset_grows_with_speed(
    config: OffsetConsist, v1: float, dv: float, g: float, w: float, length: float, n: int
) -> None:
    """Over the operating range (v >= 20 mph, |g| <= 2 %) every regression is non-decreasing in v.

    (Below that a squared regression can have a negative base, e.g. an empty unit train at
    walking speed on an incline, where the fit is not monotone.)
    """
    c = OffsetConsist(config.train_type, config.loaded, config.power, w, length, n,
                      n_load=n // 8, n_empty=n // 8)
    assert target_offset_ft(c, v1 + dv, g) >= target_offset_ft(c, v1, g) * (1 - 1e-12)


SINGLE_PIECE = [c for c in ALL_CONFIGS if not (c.power is HE and c.loaded and
                                                c.train_type in ("unit", "manifest"))]


@given(
    config=st.sampled_from(SINGLE_PIECE),
    v=st.floats(20.0, 80.0),
    g1=st.floats(-2.0, 2.0),
    dg=st.floats(0.0, 2.0),
)
def test_single_piece_offset_shrinks_uphill(
    config: OffsetConsist, v: float, g1: float, dg: float
) -> None:
    """Single-equation regressions give a smaller offset on a steeper incline."""
    c = OffsetConsist(config.train_type, config.loaded, config.power, 8000.0, 6000.0, 400)
    assert target_offset_ft(c, v, min(g1 + dg, 2.0)) <= target_offset_ft(c, v, g1) * (1 + 1e-12)


# --- F3.2.6 adjusted target offset -------------------------------------------------------------
@pytest.mark.parametrize(
    ("v_tgt", "expected"),
    [
        (0.0, 100.0),  # zero-speed target keeps TO
        (20.0, 100.0),  # r = 0.2 < 0.4
        (40.0, 100.0),  # r = 0.4, closed right end of the first piece: 100
        (60.0, 80.0),  # r = 0.6: 100*(1.4 - 0.6)
        (90.0, 50.0),  # r = 0.9, right end of the second piece: 100*(1.4 - 0.9)
        (95.0, 25.0),  # r = 0.95: 100*(5 - 4.75)
        (100.0, 0.0),  # r = 1: 100*(5 - 5)
        (120.0, 0.0),  # r > 1
    ],
)
def test_adjusted_offset_pieces(v_tgt: float, expected: float) -> None:
    """F3.2.6 TO_ADJ at v_CUR = 100 for each piece and each breakpoint."""
    assert adjusted_target_offset_ft(100.0, v_tgt, 100.0) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("r", [0.4, 0.9, 1.0])
def test_adjusted_offset_continuous_at_breakpoints(r: float) -> None:
    """Both neighbouring pieces agree at each breakpoint, so the closed-right choice is safe."""
    eps = 1e-9
    below = adjusted_target_offset_ft(100.0, r - eps, 1.0)
    above = adjusted_target_offset_ft(100.0, r + eps, 1.0)
    assert below == pytest.approx(above, abs=1e-6)


def test_adjusted_offset_stopped_train() -> None:
    """v_CUR = 0 with a speed target: already below it, no offset; zero-speed target: full TO."""
    assert adjusted_target_offset_ft(100.0, 10.0, 0.0) == 0.0
    assert adjusted_target_offset_ft(100.0, 0.0, 0.0) == 100.0


@given(
    to=st.floats(0.0, 5000.0),
    v_cur=st.floats(0.1, 100.0),
    r1=st.floats(0.0, 1.5),
    dr=st.floats(0.0, 1.0),
)
def test_adjusted_offset_non_increasing_in_ratio(
    to: float, v_cur: float, r1: float, dr: float
) -> None:
    """0 <= TO_ADJ <= TO, and TO_ADJ never grows as the target speed nears the current speed."""
    a1 = adjusted_target_offset_ft(to, r1 * v_cur, v_cur)
    a2 = adjusted_target_offset_ft(to, (r1 + dr) * v_cur, v_cur)
    assert 0.0 <= a2 <= a1 * (1 + 1e-12) + 1e-9
    assert a1 <= to * (1 + 1e-12)
