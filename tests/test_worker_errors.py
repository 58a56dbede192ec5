"""A run's error reaches the user with its real message (traci_control.worker.portable):
libsumo's exceptions hold SWIG objects and do not pickle, so as themselves they would reach
the parent process as "cannot pickle 'SwigPyObject'"."""

from __future__ import annotations

import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor

import pytest

from capacity.core.errors import SafetyViolation, WorkerError
from traci_control.worker import portable

pytestmark = pytest.mark.integration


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
