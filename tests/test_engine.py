"""The sweep engine end to end: run store, resume after SIGINT, Dask, failed runs (real libsumo)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from small_study import finished_runs, small_study

from capacity.apps.study_run import run
from capacity.run.executors import DaskExecutor
from capacity.run.results import load_table
from capacity.study.load import load_study
from traci_control.worker import simulate

pytestmark = pytest.mark.integration

SMALL = small_study(axes=True)
COMPARED = ["scheme", "point", "min_headway_s", "tph", "status", "approaches", "overruns"]


def capacity(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "capacity_cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600, check=False)


@pytest.fixture(scope="module")
def study_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("study") / "small.toml"
    path.write_text(SMALL)
    return path


@pytest.fixture(scope="module")
def reference(study_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reference") / "out"
    result = capacity("run", study_file, "--out", out, "--jobs", "2")
    assert result.returncode == 0, result.stderr
    return out


def summary(out: Path) -> pd.DataFrame:
    return load_table(out, "summary")[COMPARED].sort_values(["point", "scheme"], ignore_index=True)


def test_every_run_has_a_folder_and_a_row(reference: Path) -> None:
    """Each run of the sweep (2 MAS x 2 schemes) is one keyed folder and one 'ran' row."""
    runs = load_table(reference, "runs")
    assert set(runs["status"]) == {"ran"}
    assert set(runs["key"]) == finished_runs(reference)
    assert runs["point"].nunique() == 2 and runs["scheme"].nunique() == 2
    for name in ("summary", "sweep", "runs", "passages", "run_times", "approaches",
                 "trajectories"):
        assert (reference / f"{name}.parquet").is_file() and (reference / f"{name}.csv").is_file()


def test_rerun_skips_every_finished_run(study_file: Path, reference: Path) -> None:
    """A second invocation simulates nothing and reports the same summary."""
    before = summary(reference)
    result = capacity("run", study_file, "--out", reference, "--jobs", "2")
    assert result.returncode == 0, result.stderr
    assert set(load_table(reference, "runs")["status"]) == {"cached"}
    pd.testing.assert_frame_equal(summary(reference), before)


def test_results_command_prints_the_summary(reference: Path) -> None:
    """`capacity results OUT` prints every scheme without rerunning."""
    result = capacity("results", reference)
    assert result.returncode == 0, result.stderr
    assert "fixed-block" in result.stdout and "moving-block-worst-case" in result.stdout


def _interrupt(proc: subprocess.Popen[str]) -> str:
    """Ctrl-C, again every 3 s until the process ends (seen on a loaded CI machine: a first
    SIGINT that never became a KeyboardInterrupt; retried only every 10 s, the study then ran
    to its end, in 2 of 5 CI runs on 2026-12-18); its stderr."""
    for _ in range(40):
        proc.send_signal(signal.SIGINT)
        try:
            return proc.communicate(timeout=3)[1]
        except subprocess.TimeoutExpired:
            continue
    return proc.communicate(timeout=60)[1]


def test_interrupted_sweep_resumes_where_it_stopped(study_file: Path, reference: Path,
                                                    tmp_path: Path) -> None:
    """SIGINT after some runs; the rerun simulates only the missing runs, same results."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "capacity_cli", "run", str(study_file),
                             "--out", str(out), "--jobs", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while len(finished_runs(out)) < 4 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the study finished before it could be interrupted"
    stderr = _interrupt(proc)
    assert proc.returncode == 130, stderr
    kept = finished_runs(out)
    total = len(load_table(reference, "runs"))
    assert 4 <= len(kept) < total
    result = capacity("run", study_file, "--out", out, "--jobs", "2")
    assert result.returncode == 0, result.stderr
    runs = load_table(out, "runs")
    assert set(runs.loc[runs["status"] == "cached", "key"]) == kept
    assert (runs["status"] == "ran").sum() == total - len(kept)
    pd.testing.assert_frame_equal(summary(out), summary(reference))


def test_dask_local_cluster_gives_identical_results(study_file: Path, reference: Path,
                                                    tmp_path: Path) -> None:
    """The same study on a dask.distributed LocalCluster (2 workers, 1 thread each)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        outcome = run(study_file, load_study(study_file), tmp_path / "out",
                      DaskExecutor(cluster.scheduler_address, simulate), force=False)
    assert outcome.failed_runs == 0
    pd.testing.assert_frame_equal(summary(tmp_path / "out"), summary(reference))


def test_a_failing_run_is_reported_and_the_others_finish(tmp_path: Path) -> None:
    """An SBD that outbrakes the train fails its runs; the other scheme still gets a result."""
    path = tmp_path / "unsafe.toml"
    unsafe = small_study().replace('type = "fixed-block"\n',
                                   'type = "fixed-block"\nblock_length_m = 800.0\n')
    path.write_text(unsafe + '[sbd]\nbrake_rate_mps2 = 6.0\nreaction_time_s = 0.0\n')
    out = tmp_path / "out"
    result = capacity("run", path, "--out", out, "--jobs", "2")
    assert result.returncode == 1
    assert "failed" in result.stderr
    runs = load_table(out, "runs")
    failed = runs[runs["status"] == "failed"]
    assert set(failed["scheme"]) == {"moving-block-worst-case"}
    assert failed["error"].str.contains("SafetyViolation").all()
    logs = list((out / "runs").glob("*.failed/error.log"))
    assert len(logs) == len(failed)
    assert all("SafetyViolation" in log.read_text() for log in logs)
    fixed = load_table(out, "summary").set_index("scheme").loc["fixed-block"]
    assert fixed["status"] == "ok" and fixed["min_headway_s"] > 0
