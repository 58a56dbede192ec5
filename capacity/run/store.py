"""Finished runs on disk, one folder per run keyed by a hash of its resolved parameters.

A run folder ``<root>/<key>/`` holds ``run.json`` (the parameters a person reads), the tidy CSVs
of capacity.run.records and ``records.pkl`` (what a rerun loads).  It is written into a temporary
folder beside it and renamed into place, so a folder that exists is complete: a study killed
half-way leaves only finished runs, and a rerun skips them (``force`` redoes them).  A failed run
leaves ``<root>/<key>.failed/`` with its parameters and log; it is retried on the next run.

The key hashes the run's full ``RunSpec`` (everything a run's result depends on: line, stock,
scheme with its SBD tables, timetable, step, seed, adhesion), the tool's version and SUMO's.
A timetable's offset enters the key only when it is not 0 (capacity.run.spec.Timetable), so
the keys of runs made before the scan search existed still find their folders.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from capacity.run.records import RunRecords
from capacity.run.spec import RunSpec

KEY_LENGTH = 16


def run_key(spec: RunSpec, versions: str) -> str:
    """Hex digest of the run's parameters and the software versions."""
    digest = hashlib.sha256(f"{versions}\n{spec!r}".encode())
    return digest.hexdigest()[:KEY_LENGTH]


def run_parameters(spec: RunSpec) -> dict[str, object]:
    """What identifies a run to a reader (run.json and the runs table)."""
    t = spec.timetable
    return {
        "run_id": spec.run_id,
        "scheme": spec.scheme.label,
        "kind": str(spec.scheme.kind),
        "headway_s": t.headway_s,
        "offset_s": t.offset_s,
        "trains_per_direction": t.trains_per_direction,
        "directions": list(t.directions),
        "seed": spec.seed,
        "step_length_s": spec.step_length_s,
        "mas_mps": spec.corridor.mas_mps,
        "record_trajectories": spec.record_trajectories,
    }


@dataclass(frozen=True, slots=True)
class RunStore:
    """The run folders of one study output."""

    root: Path

    def folder(self, key: str) -> Path:
        return self.root / key

    def load(self, key: str) -> RunRecords | None:
        """The records of a finished run, or None."""
        path = self.folder(key) / "records.pkl"
        if not path.is_file():
            return None
        with path.open("rb") as f:
            records: RunRecords = pickle.load(f)
        return records

    def save(self, key: str, spec: RunSpec, records: RunRecords) -> None:
        """Write a finished run atomically (a temporary folder renamed into place)."""
        tmp = self._staging(key)
        records.write_csv(tmp)
        (tmp / "run.json").write_text(json.dumps(run_parameters(spec), indent=2) + "\n")
        with (tmp / "records.pkl").open("wb") as f:
            pickle.dump(records, f, protocol=pickle.HIGHEST_PROTOCOL)
        self._publish(tmp, self.folder(key))
        shutil.rmtree(self.root / f"{key}.failed", ignore_errors=True)

    def save_failure(self, key: str, spec: RunSpec, log: str) -> Path:
        """Keep a failed run's parameters and log; returns its folder."""
        tmp = self._staging(key)
        (tmp / "run.json").write_text(json.dumps(run_parameters(spec), indent=2) + "\n")
        (tmp / "error.log").write_text(log)
        target = self.root / f"{key}.failed"
        self._publish(tmp, target)
        return target

    def forget(self, key: str) -> None:
        """Drop a finished run (``--force``)."""
        shutil.rmtree(self.folder(key), ignore_errors=True)

    def _staging(self, key: str) -> Path:
        self.root.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=f".{key}.", dir=self.root))

    @staticmethod
    def _publish(tmp: Path, target: Path) -> None:
        if target.exists():
            shutil.rmtree(target)
        os.replace(tmp, target)
