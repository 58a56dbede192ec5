"""A study's tables are the same bytes however it ran: --jobs 1, --jobs 2, resumed (libsumo);
every file of its output folder readable by others.

Compared: every ``<out>/*.csv`` and ``*.parquet`` byte for byte, but for the runs table,
whose invocation columns (capacity.run.results.INVOCATION_COLUMNS: ``status`` ran / cached,
``wall_s``) are dropped before comparing; and the PNG charts.  Not compared: ``runs/`` (the
run store's), ``metadata.json`` and ``report.html`` (wall time, run counts, time stamp).
"""

from __future__ import annotations

import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from small_study import small_study

from capacity.run.results import INVOCATION_COLUMNS

pytestmark = pytest.mark.integration

TINY = small_study(name="tiny", spacing_m=1200.0, trains=3, resolution_s=10.0)


def capacity_run(study: Path, out: Path, jobs: int) -> None:
    result = subprocess.run([sys.executable, "-m", "capacity_cli", "run", str(study), "--out",
                             str(out), "--jobs", str(jobs)],
                            capture_output=True, text=True, timeout=300, check=False,
                            umask=0o022)
    assert result.returncode == 0, result.stderr


def compared_files(out: Path) -> list[Path]:
    """The tables and PNG charts of an output folder, relative to it (``runs/`` left out)."""
    files = [p.relative_to(out) for p in out.rglob("*") if p.is_file()
             and p.suffix in (".csv", ".parquet", ".png")]
    return sorted(p for p in files if p.parts[0] != "runs")


def without_invocation(path: Path) -> pd.DataFrame:
    name = path.stem
    frame = pd.read_csv(path) if path.suffix == ".csv" else pd.read_parquet(path)
    return frame.drop(columns=list(INVOCATION_COLUMNS.get(name, ())))


def assert_same_outputs(a: Path, b: Path) -> None:
    """Same files; each the same bytes (a table with invocation columns: the same rest)."""
    assert compared_files(a) == compared_files(b)
    for rel in compared_files(a):
        if rel.stem in INVOCATION_COLUMNS and len(rel.parts) == 1:
            pd.testing.assert_frame_equal(without_invocation(a / rel), without_invocation(b / rel))
        else:
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


def assert_readable(out: Path) -> None:
    """Under umask 022 every file of the output folder is 0644, every folder 0755 (``runs/``
    is the run store's)."""
    paths = [out, *(p for p in out.rglob("*") if p.relative_to(out).parts[0] != "runs")]
    modes = {p.relative_to(out): stat.S_IMODE(p.stat().st_mode) for p in paths}
    assert modes == {p: 0o755 if (out / p).is_dir() else 0o644 for p in modes}


def test_jobs_and_resume_give_identical_tables(tmp_path: Path) -> None:
    """--jobs 1, --jobs 2, and a rerun after deleting half the run folders: the same files."""
    study = tmp_path / "tiny.toml"
    study.write_text(TINY)
    one, two, resumed = tmp_path / "one", tmp_path / "two", tmp_path / "resumed"
    capacity_run(study, one, 1)
    capacity_run(study, two, 2)
    assert_readable(one)
    assert_same_outputs(one, two)
    shutil.copytree(two, resumed)
    runs = sorted(p for p in (resumed / "runs").iterdir() if p.is_dir())
    for folder in runs[::2]:
        shutil.rmtree(folder)
    capacity_run(study, resumed, 2)
    status = pd.read_parquet(resumed / "runs.parquet")["status"]
    assert set(status) == {"ran", "cached"}
    assert_same_outputs(one, resumed)
