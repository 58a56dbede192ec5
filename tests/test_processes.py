"""``capacity run``'s processes: stopped by SIGTERM or SIGINT, killed with ``kill -9``, and one
run per output folder (capacity.run.worker_guard, capacity.run.executors, capacity.apps.signals,
capacity.run.folder_lock).

A stopped or killed run leaves no process of its group alive (its workers, multiprocessing's
resource tracker) and nothing in its temporary folder; the checks wait up to ``GONE_S`` for
processes to end (a killed parent's workers need their SIGTERM to arrive) and never retry.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Iterator
from concurrent.futures import Future
from pathlib import Path

import pytest
from small_study import finished_runs, small_study

from capacity.run.executors import LocalExecutor
from capacity.run.folder_lock import LOCK_NAME, FolderBusy, locked_folder
from capacity.run.results import load_table

psutil = pytest.importorskip("psutil")

#: how long a stopped run's processes may take to be gone
GONE_S = 10.0

SMALL = small_study()


# --- the output folder's lock ----------------------------------------------------------------

def test_a_held_folder_is_refused_naming_the_holder(tmp_path: Path) -> None:
    """flock is per open file: a second lock in this very process is refused, with our pid."""
    busy = rf"{tmp_path} is in use .*pid {os.getpid()}\)"
    with locked_folder(tmp_path):
        assert (tmp_path / LOCK_NAME).read_text().strip() == str(os.getpid())
        with pytest.raises(FolderBusy, match=busy), locked_folder(tmp_path):
            pass
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_stale_lock_file_blocks_nothing(tmp_path: Path) -> None:
    """A killed run's .lock stays behind, unlocked: the next run takes it over."""
    (tmp_path / LOCK_NAME).write_text("999999\n")
    with locked_folder(tmp_path):
        assert (tmp_path / LOCK_NAME).read_text().strip() == str(os.getpid())


def test_the_lock_is_released_when_the_run_raises(tmp_path: Path) -> None:
    with pytest.raises(KeyboardInterrupt), locked_folder(tmp_path):
        raise KeyboardInterrupt
    with locked_folder(tmp_path):
        pass


# --- the workers, without SUMO ---------------------------------------------------------------

def _sleep_in_tmp(arg: str) -> None:
    """A stand-in run: sleeps inside a temporary folder, as a SUMO run works in one;
    ``FOLDER#S`` takes S seconds more to clean up when stopped."""
    folder, _, linger_s = arg.partition("#")
    with tempfile.TemporaryDirectory(dir=folder):
        try:
            time.sleep(300.0)
        finally:
            time.sleep(float(linger_s or 0.0))


def _pid_or_sleep(arg: int | str) -> int:
    """The worker's pid for a number; for a folder, :func:`_sleep_in_tmp`."""
    if isinstance(arg, str):
        _sleep_in_tmp(arg)
    return os.getpid()


def _gone(pids: list[int], within_s: float = GONE_S) -> list[int]:
    """Those of ``pids`` still alive (zombies count as gone) after up to ``within_s``."""
    deadline = time.monotonic() + within_s
    while True:
        alive = [p for p in pids if _alive(p)]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.1)


def _alive(pid: int) -> bool:
    try:
        return bool(psutil.Process(pid).status() != psutil.STATUS_ZOMBIE)
    except psutil.NoSuchProcess:
        return False


def test_abort_stops_running_workers_and_their_runs_unwind(tmp_path: Path) -> None:
    """abort(): SIGTERM ends each worker's run through its own clean-up (a slow one, 2 s,
    is waited for), the futures fail."""
    executor = LocalExecutor(2, _sleep_in_tmp)  # type: ignore[arg-type]
    futures: list[Future[object]] = [executor.submit(f"{tmp_path}#{linger_s}")  # type: ignore[arg-type]
                                     for linger_s in (0, 2, 0)]
    deadline = time.monotonic() + 60
    while len(list(tmp_path.iterdir())) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = [c.pid for c in psutil.Process().children() if "spawn_main" in " ".join(c.cmdline())]
    assert len(workers) == 2
    started = time.monotonic()
    executor.abort()
    assert time.monotonic() - started < GONE_S
    assert all(f.cancelled() or f.exception() is not None for f in futures)
    assert _gone(workers) == []
    assert list(tmp_path.iterdir()) == []  # each run's temporary folder removed on the way out


PARENT = textwrap.dedent("""\
    import sys, time
    sys.path.insert(0, {tests!r})
    from capacity.run.executors import LocalExecutor
    from test_processes import _pid_or_sleep
    if __name__ == "__main__":
        executor = LocalExecutor(2, _pid_or_sleep)
        print(*[f.result() for f in [executor.submit(0), executor.submit(1)]], flush=True)
        executor.submit({folder!r})
        time.sleep(300)
""")


def test_workers_of_a_killed_parent_end_themselves(tmp_path: Path) -> None:
    """kill -9 of the parent: its workers (one in a run, one idle if two started) see it
    gone and end, the run unwound."""
    script = tmp_path / "parent.py"
    folder = tmp_path / "runs"
    folder.mkdir()
    script.write_text(PARENT.format(tests=str(Path(__file__).parent), folder=str(folder)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                            start_new_session=True)
    assert proc.stdout is not None
    proc.stdout.readline()
    deadline = time.monotonic() + 60
    while not list(folder.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    group = _group(proc.pid)
    assert len(group) >= 3  # the parent, two workers (and the resource tracker)
    proc.kill()
    proc.wait(timeout=60)
    assert _gone(group) == []
    assert list(folder.iterdir()) == []


# --- capacity run, with SUMO -----------------------------------------------------------------

def _group(pgid: int) -> list[int]:
    """The live processes of process group ``pgid``."""
    pids = []
    for p in psutil.process_iter():
        try:
            if os.getpgid(p.pid) == pgid and p.status() != psutil.STATUS_ZOMBIE:
                pids.append(p.pid)
        except (OSError, psutil.Error):
            continue
    return pids


@pytest.fixture(scope="module")
def study_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("study") / "small.toml"
    path.write_text(SMALL)
    return path


@pytest.fixture()
def tmp_env(tmp_path: Path) -> Iterator[dict[str, str]]:
    """The environment of a `capacity run` whose temporary files go to a folder of its own."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    yield dict(os.environ, TMPDIR=str(folder))
    assert list(folder.iterdir()) == [], "the run left temporary files"


def _start(study: Path, out: Path, env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "capacity_cli", "run", str(study), "--out",
                             str(out), "--jobs", "2"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, env=env)


def _mid_sweep(proc: subprocess.Popen[str], out: Path) -> None:
    """Wait until two runs are kept and both workers are alive."""
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        workers = [c for c in psutil.Process(proc.pid).children()
                   if "spawn_main" in " ".join(c.cmdline())]
        if len(finished_runs(out)) >= 2 and len(workers) == 2:
            return
        time.sleep(0.05)
    raise AssertionError(f"no sweep to stop (exit code {proc.poll()})")


@pytest.mark.integration
@pytest.mark.parametrize(("signum", "code", "word"), [(signal.SIGTERM, 143, "terminated"),
                                                     (signal.SIGINT, 130, "interrupted")])
def test_a_stopped_run_leaves_no_process_and_resumes(
        study_file: Path, tmp_path: Path, tmp_env: dict[str, str], signum: int, code: int,
        word: str) -> None:
    """SIGTERM / SIGINT of the parent mid-sweep: its exit code, one line, its group gone,
    the lock released and a rerun resumes from the kept runs."""
    out = tmp_path / "out"
    proc = _start(study_file, out, tmp_env)
    _mid_sweep(proc, out)
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert stderr.strip().splitlines()[-1].startswith(f"capacity: {word}; finished runs")
    assert "Traceback" not in stderr
    assert _gone(_group(proc.pid)) == []
    assert not (out / LOCK_NAME).exists()
    kept = finished_runs(out)
    again = subprocess.run([sys.executable, "-m", "capacity_cli", "run", str(study_file),
                            "--out", str(out), "--jobs", "2"], capture_output=True, text=True,
                           timeout=600, check=False, env=tmp_env)
    assert again.returncode == 0, again.stderr
    runs = load_table(out, "runs")
    assert set(runs.loc[runs["status"] == "cached", "key"]) == kept


@pytest.mark.integration
def test_a_killed_run_leaves_no_worker(study_file: Path, tmp_path: Path,
                                       tmp_env: dict[str, str]) -> None:
    """kill -9 of the parent mid-sweep: its workers end themselves, their runs unwound."""
    out = tmp_path / "out"
    proc = _start(study_file, out, tmp_env)
    _mid_sweep(proc, out)
    group = _group(proc.pid)
    proc.kill()
    proc.communicate(timeout=60)
    assert _gone(group) == []


@pytest.mark.integration
def test_a_second_run_on_the_same_folder_is_refused(study_file: Path, tmp_path: Path,
                                                    tmp_env: dict[str, str]) -> None:
    """While one run holds OUT, another is refused at once (exit 2, one line naming OUT and
    the holder's pid); the first finishes normally."""
    out = tmp_path / "out"
    first = _start(study_file, out, tmp_env)
    _mid_sweep(first, out)
    second = subprocess.run([sys.executable, "-m", "capacity_cli", "run", str(study_file),
                             "--out", str(out), "--jobs", "1"], capture_output=True, text=True,
                            timeout=300, check=False, env=tmp_env)
    assert first.poll() is None, "the first run ended before the second tried"
    assert second.returncode == 2, second.stderr
    assert (f"--out: {out} is in use by another capacity run (pid {first.pid})"
            in second.stderr.strip().splitlines()[-1])
    _, stderr = first.communicate(timeout=600)
    assert first.returncode == 0, stderr
    assert set(load_table(out, "runs")["status"]) == {"ran"}
