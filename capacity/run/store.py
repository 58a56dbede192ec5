"""Finished runs on disk, one folder per run keyed by a hash of its resolved parameters.

A run folder ``<root>/<key>/`` holds ``run.json`` (the parameters a person reads), the tidy CSVs
of capacity.run.records, the records a rerun loads (``records.json`` and the step tables'
Parquet files: capacity.run.records_codec, data only, never a pickle) and, written last,
``manifest.json`` (capacity.run.manifest: the store's format, the key and every file's
SHA-256).  A rerun loads a run only if its folder checks out against its manifest; a folder
that does not (an older version's ``records.pkl``, another run's files, a truncated or altered
file) is reported in one line and the run simulated again, and its save repairs the folder.

A folder is written into a staging folder beside it and renamed into place, so a folder that
exists is complete: a study killed half-way leaves only finished runs, and a rerun skips them
(``force`` redoes them).  Two processes saving the same run both succeed: the second finds the
first's valid folder in place and drops its own.  A failed run leaves ``<root>/<key>.failed/``
with its parameters and log; it is retried on the next run.  What is published is readable by
others (folders 0777, files 0666, less the umask).

The key hashes the run's full ``RunSpec`` (everything a run's result depends on: line, stock,
scheme with its SBD tables, timetable, step, seed, adhesion), the tool's version and SUMO's.
A timetable's offset enters the key only when it is not 0 (capacity.run.spec.Timetable), so
the keys of runs made before the scan search existed still find their folders.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from tqdm import tqdm

from capacity.run import records_codec
from capacity.run.manifest import MANIFEST_FILE, ManifestError, manifest_bytes, read_checked
from capacity.run.records import RunRecords
from capacity.run.records_codec import RecordsError
from capacity.run.spec import RunSpec

KEY_LENGTH = 16
PUBLISH_ATTEMPTS: Final = 5  # rounds of moving a stale folder aside and renaming into place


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
class Loaded:
    """What a run folder gave: its records, or why it gave none ("" if there is no folder)."""

    records: RunRecords | None
    reason: str = ""


@dataclass(frozen=True, slots=True)
class RunStore:
    """The run folders of one study output; ``report`` gets one line per folder not loaded."""

    root: Path
    report: Callable[[str], None] = field(default=tqdm.write, compare=False)

    def folder(self, key: str) -> Path:
        return self.root / key

    def load(self, key: str) -> RunRecords | None:
        """The records of a finished run, or None (a damaged folder is reported first)."""
        loaded = self.inspect(key)
        if loaded.reason:
            self.report(f"run {key}: {loaded.reason}; simulating it again")
        return loaded.records

    def inspect(self, key: str) -> Loaded:
        """The run's records if its folder checks out, else why not."""
        folder = self.folder(key)
        if not folder.is_dir():
            return Loaded(None)
        try:
            return Loaded(records_codec.decode(read_checked(folder, key)))
        except (ManifestError, RecordsError) as exc:
            return Loaded(None, str(exc))
        except OSError as exc:  # unreadable, or replaced while being read
            return Loaded(None, f"cannot be read ({exc.strerror or exc})")

    def save(self, key: str, spec: RunSpec, records: RunRecords) -> None:
        """Write a finished run atomically (a staging folder renamed into place)."""
        with self._staging(key) as tmp:
            for name, data in records_codec.encode(records).items():
                (tmp / name).write_bytes(data)
            records.write_csv(tmp)
            _write_parameters(tmp, spec)
            files = {p.name: p.read_bytes() for p in sorted(tmp.iterdir())}
            (tmp / MANIFEST_FILE).write_bytes(manifest_bytes(key, files))
            self._publish(tmp, self.folder(key), lambda: self.inspect(key).records is not None)
        shutil.rmtree(self.root / f"{key}.failed", ignore_errors=True)

    def save_failure(self, key: str, spec: RunSpec, log: str) -> Path:
        """Keep a failed run's parameters and log; returns its folder."""
        target = self.root / f"{key}.failed"
        with self._staging(key) as tmp:
            _write_parameters(tmp, spec)
            (tmp / "error.log").write_text(log)
            self._publish(tmp, target, target.is_dir)
        return target

    def forget(self, key: str) -> None:
        """Drop a finished run (``--force``)."""
        shutil.rmtree(self.folder(key), ignore_errors=True)

    @contextmanager
    def _staging(self, key: str) -> Iterator[Path]:
        """A fresh folder beside the runs (0777 less the umask, unlike mkdtemp's 0700), gone
        afterwards whatever happens: published, or removed."""
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = self.root / f".{key}.{secrets.token_hex(6)}"
        tmp.mkdir()
        try:
            yield tmp
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def _publish(self, tmp: Path, target: Path, in_place: Callable[[], bool]) -> None:
        """Rename ``tmp`` to ``target``, replacing what is there; a valid ``target`` that
        another process put there meanwhile (``in_place``) is as good as ours."""
        for _ in range(PUBLISH_ATTEMPTS):
            self._discard(target)
            try:
                os.replace(tmp, target)
                return
            except OSError:
                if in_place():
                    return
        raise OSError(f"cannot publish {target}: it keeps being replaced")

    def _discard(self, target: Path) -> None:
        """Move an existing folder aside (one atomic rename) and delete it."""
        aside = self.root / f".{target.name}.old.{secrets.token_hex(6)}"
        try:
            os.replace(target, aside)
        except FileNotFoundError:
            return
        shutil.rmtree(aside, ignore_errors=True)


def _write_parameters(folder: Path, spec: RunSpec) -> None:
    (folder / "run.json").write_text(json.dumps(run_parameters(spec), indent=2) + "\n")
