"""Sweep points: the study at every combination of ``[sweep] axes`` x ``seeds``.

``axes`` maps a *key path* of the study to the values it takes::

    [sweep]
    axes = { "network.mas_mps" = ["40 mph", "50 mph"], "schemes[0].block_length_m" = [800, 1077] }
    seeds = [42, 43]        # default: [simulation] seed

A key path names a scalar key from the top of the study: dotted table names, and ``[i]`` for
the i-th entry of a list (``schemes[0]``, ``adhesion.zones[1]``, ``signal_positions_m[2]``).
Each value is written and validated as it would be at that key, units included.  Not
sweepable: ``sweep.*`` (the sweep itself), ``simulation.seed`` (use ``seeds``), a scheme
itself or its ``type``, ``label`` and ``sbd_config`` (add another ``[[schemes]]``),
``timetable.route_file`` and ``route_file_types`` (read on loading), and the study's
``name``, ``description``, ``outputs.*`` and ``simulation.jobs``.  An axis under
``[adhesion]`` in a study without one creates that table with its defaults.

``timetable.headway_s`` may be an axis, but it changes no result: every scheme's headway is
searched (``sweep.coarse_headways_s``, ``resolution_s``), so it only labels the points.

The points are the cartesian product of the axes in the order written (the first varies
slowest), with the seeds innermost.  Each point's study is the study with its values and
``simulation.seed`` applied, re-validated, and with no axes or seeds of its own.  A point's
values are read back from its study, so they are in SI.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import re
import types
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Final, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError

from capacity.core.validation import quoted_key
from capacity.study.schema import Study, described_error

_SEGMENT: Final = re.compile(r"([A-Za-z_]\w*)(?:\[(\d+)\])?")


class AxisError(ValueError):
    """A sweep axis or point that does not validate: the key path and the problem."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


@dataclass(frozen=True, slots=True)
class SweepPoint:
    """One point of the sweep: its axis values (in axis order, SI), its seed, its study."""

    values: tuple[tuple[str, object], ...]
    seed: int
    study: Study
    digits: int = 4  # significant digits of numbers in the label

    @property
    def label(self) -> str:
        """For tables and charts: ``network.mas_mps=17.88, seed=42``."""
        values = (f"{k}={_text(v, self.digits)}" for k, v in self.values)
        return ", ".join([*values, f"seed={self.seed}"])

    @property
    def key(self) -> dict[str, object]:
        """Axis values and seed by column name, for DataFrame columns."""
        return {**dict(self.values), "seed": self.seed}


@dataclass(frozen=True, slots=True)
class _Step:
    name: str
    index: int | None


def _axis_field(key: str) -> str:
    return f"sweep.axes.{quoted_key(key)}"


def _text(value: object, digits: int) -> str:
    return f"{value:.{digits}g}" if isinstance(value, float) else str(value)


def _distinct_labels(points: list[SweepPoint]) -> list[SweepPoint]:
    """The points with as few digits (at least 4) as keep their labels apart."""
    for digits in range(4, 18):
        labelled = [dataclasses.replace(p, digits=digits) for p in points]
        if len({p.label for p in labelled}) == len(labelled):
            return labelled
    return points


def _refusal(names: Sequence[str]) -> str | None:
    """Why a key path (names without indices) cannot be an axis; None if it can."""
    head, leaf = names[0], names[-1]
    if head == "sweep":
        return "the sweep itself cannot be an axis"
    if head in ("name", "description", "outputs") or tuple(names) == ("simulation", "jobs"):
        return "not a study parameter"
    if tuple(names) == ("simulation", "seed"):
        return "list the seeds in sweep.seeds instead"
    if head == "schemes" and (len(names) == 1 or leaf in ("type", "label", "sbd_config")):
        return "a scheme's identity cannot be swept; add another [[schemes]] instead"
    if tuple(names[:2]) in (("timetable", "route_file"), ("timetable", "route_file_types")):
        return "the route file is read once, on loading; make a study per file instead"
    return None


def _parse(key: str) -> tuple[_Step, ...]:
    steps = []
    for segment in key.split("."):
        match = _SEGMENT.fullmatch(segment)
        if match is None:
            raise AxisError(_axis_field(key), f"not a key path: bad part {segment!r} "
                            '(expected names and [index], e.g. "schemes[0].block_length_m")')
        index = None if match.group(2) is None else int(match.group(2))
        steps.append(_Step(match.group(1), index))
    return tuple(steps)


def _members(annotation: Any) -> list[Any]:
    """The types a field can hold: Annotated and unions unwrapped, None left out."""
    origin = get_origin(annotation)
    if origin is Annotated:
        return _members(get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        return [m for a in get_args(annotation) for m in _members(a)]
    return [] if annotation is type(None) else [annotation]


def _kind(annotation: Any) -> tuple[str, type[BaseModel] | None]:
    """"table" (with its model), "list" or "scalar"."""
    for member in _members(annotation):
        if isinstance(member, type) and issubclass(member, BaseModel):
            return "table", member
        if get_origin(member) in (tuple, list, dict):
            return "list", None
    return "scalar", None


@dataclass(frozen=True, slots=True)
class _Place:
    """Where a key path has got to: the model there, its instance (None if absent), its kind."""

    model: type[BaseModel]
    instance: Any
    kind: str
    where: str


def _step_into(place: _Place, step: _Step, field: str) -> _Place:
    """One step of a key path down from a table; AxisError for an unknown key or index."""
    fields = place.model.model_fields
    if step.name not in fields:
        raise AxisError(field, f"unknown key {step.name!r} in {place.where or 'the study'}; "
                        f"expected one of {', '.join(fields)}")
    kind, table = _kind(fields[step.name].annotation)
    value = None if place.instance is None else getattr(place.instance, step.name)
    where = f"{place.where}.{step.name}" if place.where else step.name
    if step.index is None:
        return _Place(table or place.model, value, kind, where)
    items = value if kind == "list" and value is not None else ()
    if step.index >= len(items):
        raise AxisError(field, f"{where} has {len(items)} entries; there is no [{step.index}]")
    item, where = items[step.index], f"{where}[{step.index}]"
    if isinstance(item, BaseModel):
        return _Place(type(item), item, "table", where)
    return _Place(place.model, item, "scalar", where)


def _check_key(study: Study, key: str) -> tuple[_Step, ...]:
    """The key path's steps, if it names a scalar key that may be swept; else AxisError."""
    steps, field = _parse(key), _axis_field(key)
    refusal = _refusal([s.name for s in steps])
    if refusal is not None:
        raise AxisError(field, refusal)
    place = _Place(Study, study, "table", "")
    for i, step in enumerate(steps):
        place = _step_into(place, step, field)
        last = i == len(steps) - 1
        if last and place.kind != "scalar":
            raise AxisError(field, f"{place.where} is a {place.kind}, not a scalar key")
        if not last and place.kind != "table":
            raise AxisError(field, f"{place.where} is a {place.kind}, not a table")
    return steps


def _given(study: Study) -> dict[str, Any]:
    """What the study states (defaults left out, to be derived again), without its sweep axes."""
    raw = study.model_dump(exclude_unset=True)
    sweep = raw.get("sweep", {})
    sweep.pop("axes", None)
    sweep.pop("seeds", None)
    return raw


def _set(raw: dict[str, Any], steps: Sequence[_Step], value: object) -> None:
    node: Any = raw
    for i, step in enumerate(steps):
        last = i == len(steps) - 1
        if step.index is None:
            if last:
                node[step.name] = value
            else:
                if node.get(step.name) is None:
                    node[step.name] = {}
                node = node[step.name]
        else:
            items = list(node[step.name])
            node[step.name] = items
            if last:
                items[step.index] = value
            else:
                node = items[step.index]


def _value_at(study: Study, steps: Sequence[_Step]) -> object:
    node: Any = study
    for step in steps:
        node = getattr(node, step.name)
        if step.index is not None:
            node = node[step.index]
    return node


def _validated(raw: dict[str, Any], key: str) -> Study:
    """``raw`` as a Study; a problem elsewhere than at ``key`` names where it is."""
    try:
        return Study.model_validate(raw)
    except ValidationError as exc:
        field, problem = described_error(exc.errors()[0])
        raise ValueError(problem if field == key else f"{field}: {problem}") from None


def _axis_values(base: dict[str, Any], key: str, steps: Sequence[_Step],
                 values: Sequence[object]) -> tuple[object, ...]:
    """Each value of one axis validated at its key (units read into SI), and distinct."""
    field = _axis_field(key)
    if not values:
        raise AxisError(field, "an axis needs at least one value")
    read: list[object] = []
    for i, value in enumerate(values):
        if isinstance(value, dict | list | tuple):
            raise AxisError(f"{field}[{i}]", f"a value is a number, a string or a boolean, "
                            f"not {type(value).__name__}")
        raw = copy.deepcopy(base)
        _set(raw, steps, value)
        try:
            si_value = _value_at(_validated(raw, key), steps)
        except ValueError as exc:
            problem = str(exc) if repr(value) in str(exc) else f"{value!r}: {exc}"
            raise AxisError(f"{field}[{i}]", problem) from None
        if si_value in read:
            raise AxisError(f"{field}[{i}]", f"{value!r} is the same value as "
                            f"[{read.index(si_value)}]")
        read.append(si_value)
    return tuple(read)


Axis = tuple[str, tuple[_Step, ...], tuple[object, ...]]  # key, its steps, its SI values


def sweep_points(study: Study) -> list[SweepPoint]:
    """Every point of the sweep, in a stable order; AxisError if an axis or point is invalid.

    A study loaded with ``load_study`` has been checked already, so this cannot fail for it.
    Without axes, and with only ``[simulation] seed``, the one point's study is ``study``.
    """
    seeds = study.sweep.seeds or (study.simulation.seed,)
    if not study.sweep.axes and seeds == (study.simulation.seed,):
        return [SweepPoint((), seeds[0], study)]
    base = _given(study)
    axes: list[Axis] = []
    for key, values in study.sweep.axes.items():
        steps = _check_key(study, key)
        axes.append((key, steps, _axis_values(base, key, steps, values)))
    points = [_point(study, base, axes, combo, seed)
              for combo in itertools.product(*(values for _, _, values in axes))
              for seed in seeds]
    return _distinct_labels(points)


def _point(study: Study, base: dict[str, Any], axes: Sequence[Axis],
           combo: Sequence[object], seed: int) -> SweepPoint:
    """The study at one combination of axis values and one seed, validated."""
    raw = copy.deepcopy(base)
    for (_, steps, _), value in zip(axes, combo, strict=True):
        _set(raw, steps, value)
    raw.setdefault("simulation", {})["seed"] = seed
    point = SweepPoint(tuple(zip((key for key, _, _ in axes), combo, strict=True)), seed, study)
    try:
        return dataclasses.replace(point, study=_validated(raw, ""))
    except ValueError as exc:
        raise AxisError("sweep.axes", f"the point {point.label}: {exc}") from None


def _bisections(gap_s: float, resolution_s: float) -> int:
    """Bisection steps that narrow a fail/pass bracket of ``gap_s`` to ``resolution_s``."""
    return max(0, math.ceil(math.log2(gap_s / resolution_s))) if gap_s > resolution_s else 0


def describe_study(path: Path | str, study: Study) -> str:
    """The line ``capacity validate`` prints for a good study: schemes, points, runs."""
    points = sweep_points(study)
    sweep = study.sweep
    per_task, detail = _search_runs(study)
    n_schemes, n_points = len(study.schemes), len(points)
    n_seeds = len(sweep.seeds or (study.simulation.seed,))
    head = (f"{path}: ok, {_count(n_schemes, 'scheme')}, {_count(n_points, 'sweep point')} "
            f"({_count(len(sweep.axes), 'axis', 'axes')} x {_count(n_seeds, 'seed')}), ")
    given = study.timetable.departures
    if given:  # a given timetable: one run of it per scheme and point, no search
        route_file = study.timetable.route_file
        source = f" from {Path(route_file).name}" if route_file else ""
        return head + (f"a given timetable of {_count(len(given), 'train')}{source}: one run "
                       "per scheme and point, after the unimpeded ones")
    return head + (f"about {n_schemes * n_points * per_task} runs' worth of headway search "
                   f"(per scheme and point: 1 unimpeded, {detail})")


def _search_runs(study: Study) -> tuple[int, str]:
    """Runs of one scheme's search at one point, and how they split."""
    sweep = study.sweep
    if sweep.search == "scan":
        grid = sweep.scan_grid_s()
        n_offsets = len(sweep.offsets) if len(study.timetable.directions) > 1 else 1
        refine = max(_bisections(b - a, sweep.resolution_s) for a, b in itertools.pairwise(grid))
        return (1 + len(grid) * n_offsets + refine,
                f"{len(grid)} headways x {_count(n_offsets, 'offset')} scanned, up to {refine} "
                "refining")
    coarse = sweep.coarse_headways_s
    bisect = max(_bisections(b - a, sweep.resolution_s) for a, b in itertools.pairwise(coarse))
    return (1 + len(coarse) + bisect, f"{len(coarse)} coarse, up to {bisect} bisection; "
            "more if the range must widen")


def _count(n: int, one: str, many: str | None = None) -> str:
    return f"{n} {one if n == 1 else (many or one + 's')}"
