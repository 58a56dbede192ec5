"""A run's error reaches the user with its real message (traci_control.worker.portable):
libsumo's exceptions hold SWIG objects and do not pickle, so as themselves they would reach
the parent process as "cannot pickle 'SwigPyObject'"."""

from __future__ import annotations

import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from capacity.apps.study_run import run
from capacity.core.errors import SafetyViolation, WorkerError
from capacity.run.executors import LocalExecutor
from capacity.run.records import RunRecords
from capacity.run.results import load_table
from capacity.run.spec import RunSpec
from capacity.study.load import load_study
from traci_control.worker import portable

pytestmark = pytest.mark.integration

FAILING = """name = "failing"
[network]
n_stations = 3
station_spacing_m = 1500.0
[timetable]
trains_per_direction = 2
directions = ["up"]
[[schemes]]
type = "moving-block-worst-case"
[sweep]
coarse_headways_s = [60.0, 120.0]
"""


def _libsumo_error() -> Exception:
    import libsumo

    try:
        libsumo.vehicle.getSpeed("up_000")
    except Exception as exc:  # libsumo's own: no network loaded
        return exc
    raise AssertionError("libsumo answered without a network")


def _raise_libsumo_error(_: int) -> None:
    exc = _libsumo_error()
    travelling = portable(exc)
    raise travelling from exc


def test_a_libsumo_error_does_not_pickle_but_its_portable_form_does() -> None:
    exc = _libsumo_error()
    with pytest.raises(TypeError, match="pickle"):
        pickle.dumps(exc)
    travelling = portable(exc)
    assert isinstance(travelling, WorkerError)
    assert "libsumo" in str(travelling) and str(exc) in str(travelling)
    assert str(pickle.loads(pickle.dumps(travelling))) == str(travelling)


def test_an_error_that_pickles_travels_as_itself() -> None:
    exc = SafetyViolation("t=12.0 s: up_001 front 400.00 m is beyond its movement authority")
    assert portable(exc) is exc


def test_the_real_message_reaches_the_parent_process() -> None:
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=context) as pool:
        future = pool.submit(_raise_libsumo_error, 0)
        with pytest.raises(WorkerError, match="network was not yet constructed"):
            future.result()


def _simulate_failing(_: RunSpec) -> RunRecords:
    """Every run fails in libsumo itself, as a worker (traci_control.worker) reports it."""
    _raise_libsumo_error(0)
    raise AssertionError("unreachable")


def test_a_study_whose_every_run_fails_still_writes_its_tables_and_report(tmp_path: Path) -> None:
    """No run has records, so no scheme has a minimum headway: the study ends with every run
    failed, its tables, no charts of runs and a report; nothing raises in the chart writing."""
    path = tmp_path / "failing.toml"
    path.write_text(FAILING, encoding="utf-8")
    study = load_study(path)
    outcome = run(path, study, tmp_path / "out", LocalExecutor(1, _simulate_failing), False)
    runs = load_table(tmp_path / "out", "runs")
    assert outcome.failed_runs == len(runs) >= 1 and (runs["status"] == "failed").all()
    assert runs["error"].str.contains("network was not yet constructed").all()
    assert (tmp_path / "out" / "report.html").is_file()
    assert outcome.summary["status"].str.startswith("failed (unimpeded run)").all()
