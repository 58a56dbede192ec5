"""Loading a study file: validation, relative paths resolved, a route file read into the
timetable (capacity.study.route_timetable), labels and sweep points checked.

``load_study`` is the only entry point; any problem a user can make is one StudyError naming
the file and the key (the schema: capacity.study.schema; the points: capacity.study.axes).
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

from pydantic import ValidationError

from capacity.core.errors import StudyError
from capacity.core.toml_input import read_toml
from capacity.study.axes import AxisError, sweep_points
from capacity.study.route_timetable import with_route_file
from capacity.study.schema import Study, described_error
from capacity.study.schemes import (
    MovingBlockAdhesionConfig,
    MovingBlockStatisticalConfig,
    scheme_label,
)
from networks.user import load_user_line

QUICKSTART: Final = Path(__file__).resolve().parents[2] / "studies" / "quickstart.toml"


def load_study(path: Path) -> Study:
    """Read and validate a study file; any problem becomes one StudyError."""
    raw = read_toml(path, "study")
    try:
        study = Study.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise StudyError(str(path), *described_error(err)) from None
    _check_labels(path, study)
    study = with_route_file(path, _with_resolved_paths(path, study))
    _check_sweep_points(path, study)
    return study


def _check_sweep_points(path: Path, study: Study) -> None:
    """Every point of ``[sweep] axes`` x seeds validates, so a loaded study's points all build."""
    try:
        sweep_points(study)
    except AxisError as exc:
        raise StudyError(str(path), exc.field, exc.problem) from None


def _with_resolved_paths(path: Path, study: Study) -> Study:
    """Files named relative to the study file made absolute; a user line's MAS adopted."""
    network = study.network
    if network.folder is not None:
        folder = (path.parent / network.folder).resolve()
        try:
            line = load_user_line(folder)
        except ValueError as exc:
            raise StudyError(str(path), "network.folder", str(exc)) from None
        # the line's own MAS replaces [network] mas_mps: one MAS for tables, SBDs and charts
        network = network.model_copy(update={"folder": str(folder), "mas_mps": line.mas_mps})
    schemes = tuple(
        s.model_copy(update={"sbd_config": str((path.parent / s.sbd_config).resolve())})
        if isinstance(s, MovingBlockStatisticalConfig | MovingBlockAdhesionConfig)
        else s
        for s in study.schemes
    )
    return study.model_copy(update={"schemes": schemes, "network": network})


def _check_labels(path: Path, study: Study) -> None:
    labels = [scheme_label(s) for s in study.schemes]
    for i, label in enumerate(labels):
        if label in labels[:i]:
            raise StudyError(str(path), f"schemes[{i}].label", f"duplicate scheme {label!r}")
