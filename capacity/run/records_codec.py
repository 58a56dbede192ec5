"""A run's records as files that hold data only: JSON for the records, Parquet for their big tables.

``encode`` turns a ``RunRecords`` into file contents by name: ``records.json`` (the records
through pydantic, NaN and infinities as the JSON constants ``NaN``/``Infinity``, with the row
count of each table it leaves out) and one Parquet file per non-empty step table
(``trajectories.parquet``, ``supervision.parquet``: a row per train per step, typed columns).
``decode`` reads them back, from bytes already checked against the run's manifest
(capacity.run.manifest), and raises ``RecordsError`` on anything it cannot read or that does
not fit: nothing in these files is ever executed, unlike a pickle.
"""

from __future__ import annotations

import dataclasses
import io
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import pyarrow as pa
import pyarrow.parquet as pq
from pydantic import BaseModel, ConfigDict, ValidationError

from capacity.run.records import SUPERVISION_COLUMNS, TRAJECTORY_COLUMNS, RunRecords

RECORDS_FILE: Final = "records.json"
TEXT_COLUMNS: Final = 2  # train, direction; the other columns of a step table are floats


@dataclass(frozen=True, slots=True)
class StepTable:
    """A tuple-of-rows field of RunRecords stored as one Parquet file."""

    field: str  # the RunRecords field
    columns: tuple[str, ...]

    @property
    def file(self) -> str:
        return f"{self.field}.parquet"

    @property
    def schema(self) -> pa.Schema:
        return pa.schema([(c, pa.string() if i < TEXT_COLUMNS else pa.float64())
                          for i, c in enumerate(self.columns)])

    @property
    def read_schema(self) -> pa.Schema:
        """The schema as read back, the text columns dictionary-encoded."""
        text = pa.dictionary(pa.int32(), pa.string())
        return pa.schema([(c, text if i < TEXT_COLUMNS else pa.float64())
                          for i, c in enumerate(self.columns)])


TRAJECTORIES: Final = StepTable("trajectories", TRAJECTORY_COLUMNS)
SUPERVISION: Final = StepTable("supervision", SUPERVISION_COLUMNS)
STEP_TABLES: Final = (TRAJECTORIES, SUPERVISION)


class RecordsError(ValueError):
    """Stored records that cannot be read back (damaged, or not this tool's)."""


class _Document(BaseModel):
    """What ``records.json`` holds: the records without their step tables, and those tables'
    row counts (so a missing or swapped table file is noticed)."""

    model_config = ConfigDict(frozen=True, extra="forbid", ser_json_inf_nan="constants")

    records: RunRecords
    table_rows: dict[str, int]


def encode(records: RunRecords) -> dict[str, bytes]:
    """The files of ``records``, by name."""
    rows = {t.field: len(getattr(records, t.field)) for t in STEP_TABLES}
    bare = dataclasses.replace(records, trajectories=(), supervision=())
    files = {RECORDS_FILE: _Document(records=bare, table_rows=rows).model_dump_json().encode()}
    for table in STEP_TABLES:
        if rows[table.field]:
            files[table.file] = _parquet(table, getattr(records, table.field))
    return files


def decode(files: Mapping[str, bytes]) -> RunRecords:
    """The records from their files (RecordsError if they are damaged or do not fit)."""
    if RECORDS_FILE not in files:
        raise RecordsError(f"no {RECORDS_FILE}")
    try:
        document = _Document.model_validate_json(files[RECORDS_FILE])
    except ValidationError as exc:
        raise RecordsError(f"{RECORDS_FILE}: {_first_error(exc)}") from None
    rows = document.table_rows
    return dataclasses.replace(
        document.records,
        trajectories=_rows(TRAJECTORIES, files, rows.get(TRAJECTORIES.field, 0)),
        supervision=_rows(SUPERVISION, files, rows.get(SUPERVISION.field, 0)))


def _parquet(table: StepTable, rows: tuple[tuple[object, ...], ...]) -> bytes:
    """One step table as Parquet bytes, a typed column per entry of the rows."""
    columns = list(zip(*rows, strict=True))
    arrow = pa.table([pa.array(c, type=f.type) for c, f in zip(columns, table.schema,
                                                                  strict=True)],
                     schema=table.schema)
    sink = io.BytesIO()
    pq.write_table(arrow, sink, compression="zstd")
    return sink.getvalue()


def _rows(table: StepTable, files: Mapping[str, bytes], expected: int) -> tuple[Any, ...]:
    """A step table's rows back as tuples; () when the records say it is empty."""
    if expected == 0:
        return ()
    if table.file not in files:
        raise RecordsError(f"no {table.file} ({expected} rows expected)")
    try:
        arrow = pq.read_table(pa.BufferReader(files[table.file]),
                              read_dictionary=list(table.columns[:TEXT_COLUMNS]))
    except (pa.ArrowException, OSError) as exc:
        raise RecordsError(f"{table.file}: {exc}") from None
    if (arrow.schema != table.read_schema or arrow.num_rows != expected
            or any(c.null_count for c in arrow.columns)):
        raise RecordsError(f"{table.file}: not the table {RECORDS_FILE} describes")
    return tuple(zip(*map(_values, arrow.columns), strict=True))


def _values(column: pa.ChunkedArray) -> list[Any]:
    """A column as Python values, through numpy (pyarrow's to_pylist is 5x slower); text
    columns from their dictionary, so each name is one string object."""
    if pa.types.is_dictionary(column.type):
        text = column.combine_chunks()
        return list(map(text.dictionary.to_pylist().__getitem__, text.indices.to_numpy().tolist()))
    values: list[Any] = column.to_numpy().tolist()
    return values


def _first_error(exc: ValidationError) -> str:
    """One line for the first thing wrong in a document."""
    error = exc.errors(include_url=False)[0]
    where = ".".join(str(p) for p in error["loc"])
    return f"{where}: {error['msg']}" if where else str(error["msg"])
