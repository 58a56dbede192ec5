"""The reach table (capacity.braking.reach): never short of the on-board model's own reach,
and close to it."""

from __future__ import annotations

from typing import Final

import numpy as np
import pytest

from capacity.braking.ieee1698 import Ieee1698Parameters
from capacity.braking.onboard import (
    AuthorityModel,
    SbdSupervisionModel,
    ServiceBrakingModel,
)
from capacity.braking.reach import ReachTable, model_reach_m

TOP_MPS: Final = 33.5  # 1.5 x the 50 mph MAS of the generated line
DT_S: Final = 1.0
MODELS: Final[dict[str, AuthorityModel]] = {
    "service 0.39 m/s^2": ServiceBrakingModel(0.3934, DT_S),
    "service 1.2 m/s^2": ServiceBrakingModel(1.2, 0.5),
    "IEEE 1698 worst case": SbdSupervisionModel.from_parameters(
        Ieee1698Parameters(), TOP_MPS, DT_S),
}


@pytest.mark.parametrize("name", list(MODELS))
def test_the_table_is_never_short_of_the_model(name: str) -> None:
    """At 400 speeds between the grid's, the table's reach is at least the model's."""
    model = MODELS[name]
    table = ReachTable.of(model, TOP_MPS)
    for v in np.linspace(0.0, TOP_MPS, 400):
        assert table.reach_m(float(v)) >= model_reach_m(model, float(v)) - 1e-6


def test_the_grid_is_within_5_m_of_the_service_curve_at_line_speed() -> None:
    """The service curve's reach is v^2/2b + v dt (capacity.braking.onboard.braking_speed_mps);
    at 22.35 m/s the entry at the grid speed above is at most 5 m longer."""
    b, v = 0.3934, 22.35
    table = ReachTable.of(ServiceBrakingModel(b, DT_S), TOP_MPS)
    exact_m = v**2 / (2 * b) + v * DT_S
    assert exact_m <= table.reach_m(v) <= exact_m + 5.0


def test_beyond_the_top_speed_the_top_entry() -> None:
    table = ReachTable.of(MODELS["service 0.39 m/s^2"], TOP_MPS)
    assert table.reach_m(2 * TOP_MPS) == table.reaches_m[-1]
