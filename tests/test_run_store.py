"""The run store (capacity.run.store): records round trip as data (JSON and Parquet, never a
pickle), a folder loads only if it checks out against its manifest, anything else is reported
and simulated again, concurrent saves of one run are safe, and what it publishes is readable."""

from __future__ import annotations

import ast
import math
import multiprocessing
import os
import pickle
import shutil
import stat
import subprocess
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from pathlib import Path

import pytest

import capacity.run.store as store_module
from capacity.model.track import CurveSection, Station, TrackDatabase
from capacity.run.engine import Engine
from capacity.run.manifest import MANIFEST_FILE, manifest_bytes
from capacity.run.plans import run_spec
from capacity.run.records import Approach, Passage, RunRecords, RunTime
from capacity.run.records_codec import RECORDS_FILE
from capacity.run.spec import RunSpec
from capacity.run.store import RunStore
from capacity.run.sweep import plans_of
from capacity.study.axes import sweep_points
from capacity.study.schema import Study

STUDY = Study.model_validate({"schemes": [{"type": "fixed-block"}],
                              "timetable": {"trains_per_direction": 2}})
KEY = "0123456789abcdef"
OTHER_KEY = "fedcba9876543210"


def track() -> TrackDatabase:
    return TrackDatabase(
        direction="up", edges=("a", "b"), edge_start_m=(0.0, 100.1), length_m=300.1,
        speed_starts_m=(0.0, 150.0), speed_limits_mps=(22.352, 11.176),
        grade_starts_m=(0.0,), grades_pct=(0.0,),
        stations=(Station("s1", "Station 1", stop_pos_m=250.0, platform_start_m=200.0,
                          dwell_s=30.0),),
        internal_edges=(":j_0",), internal_start_m=(100.0,), signal_positions_m=(100.0,),
        curvature_sections=(CurveSection(100.0, 200.0, 500.0),))


def records(headway_s: float = 90.0, steps: int = 50) -> RunRecords:
    """Records with NaN and infinities, a track, trajectories and supervision."""
    return RunRecords(
        "run 1", "fixed-block", headway_s,
        (Passage("up_0", "up", "s1", 0, arrive_s=10.0),),
        (RunTime("up_0", "up", 0.0, math.inf, "lrv"),), steps, 1.25, 42,
        approaches=(Approach("up_0", "up", 0.0, 5.0, -math.inf, 3.0),),
        interventions={"etcs_ebi": 2}, held_s={"up/a": 12.5}, cycle_s=math.nan,
        supervision=tuple(("up_0", "up", 0.2 * k, 1.0 * k, 10.0, 11.0, 12.0, 13.0, math.inf,
                           math.nan) for k in range(steps)),
        tracks={"up": track()},
        trajectories=tuple(("up_0", "up", 0.2 * k, 1.5 * k, 1.5 * k - 30.0, 10.0, math.nan,
                            300.0) for k in range(steps)))


def spec() -> RunSpec:
    return run_spec(STUDY, plans_of(STUDY)[0], 120.0)


@pytest.fixture
def reports() -> list[str]:
    return []


@pytest.fixture
def store(tmp_path: Path, reports: list[str]) -> RunStore:
    return RunStore(tmp_path / "runs", report=reports.append)


def saved(store: RunStore, key: str = KEY) -> Path:
    store.save(key, spec(), records())
    return store.folder(key)


def test_records_round_trip_with_nan_inf_tracks_and_tables(store: RunStore) -> None:
    """Saved and loaded records equal the originals, NaN and infinities included."""
    original = records()
    store.save(KEY, spec(), original)
    loaded = store.load(KEY)
    assert loaded is not None
    assert repr(loaded) == repr(original)  # repr: nan equals nan
    assert loaded.tracks["up"].route_position_m("b", 10.0) == pytest.approx(110.1)
    assert isinstance(loaded.trajectories[0], tuple) and len(loaded.supervision) == 50
    assert math.isinf(loaded.min_margin_m) and loaded.interventions == {"etcs_ebi": 2}


def test_records_without_step_tables_have_no_parquet(store: RunStore) -> None:
    """A search run records no trajectories: its folder has no Parquet files."""
    bare = RunRecords("r", "s", 90.0, (), (), 1, 0.0, 1)
    store.save(KEY, spec(), bare)
    assert not list(store.folder(KEY).glob("*.parquet"))
    assert repr(store.load(KEY)) == repr(bare)


class Exploit:
    """Pickles to a call that writes a marker file when unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (Path.write_text, (str(self.marker), "pwned"))


def plant_pickle(folder: Path, marker: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "records.pkl").write_bytes(pickle.dumps(Exploit(marker)))
    assert not marker.exists()


def test_an_old_records_pkl_is_never_unpickled(store: RunStore, reports: list[str],
                                               tmp_path: Path) -> None:
    """An older version's folder (records.pkl, no manifest) is reported, not loaded."""
    marker = tmp_path / "marker"
    plant_pickle(store.folder(KEY), marker)
    assert store.load(KEY) is None
    assert not marker.exists()
    assert reports == [f"run {KEY}: written by an older version (records.pkl, never loaded); "
                       "simulating it again"]
    saved(store)
    assert store.load(KEY) is not None and not (store.folder(KEY) / "records.pkl").exists()


def test_a_pickle_slipped_into_a_valid_folder_is_not_loaded(store: RunStore,
                                                             reports: list[str],
                                                             tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    plant_pickle(saved(store), marker)
    assert store.load(KEY) is None and not marker.exists()
    assert "files not in the manifest: records.pkl" in reports[0]


def test_another_runs_folder_copied_in_is_detected(store: RunStore, reports: list[str]) -> None:
    """A whole folder of another run under this key: the key in its manifest gives it away."""
    shutil.copytree(saved(store, OTHER_KEY), store.folder(KEY))
    assert store.load(KEY) is None
    assert reports == [f"run {KEY}: holds run {OTHER_KEY}, not {KEY}; simulating it again"]


def test_another_runs_records_copied_in_are_detected(store: RunStore) -> None:
    """Another run's records.json over this one's: its checksum gives it away."""
    other = RunStore(store.root / "elsewhere")
    other.save(KEY, spec(), records(headway_s=300.0))
    folder = saved(store)
    shutil.copy(other.folder(KEY) / RECORDS_FILE, folder / RECORDS_FILE)
    assert "records.json is not the file its manifest names" in store.inspect(KEY).reason


def truncate(path: Path) -> int:
    return path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def garbage(path: Path) -> int:
    return path.write_bytes(b"\x00garbage\xff" * 10)


def rehash(folder: Path, key: str = KEY) -> int:
    """Rewrite the manifest for the files as they are (damage the checksums cannot see)."""
    files = {p.name: b"" if p.is_dir() else p.read_bytes() for p in folder.iterdir()
             if p.name != MANIFEST_FILE}
    return (folder / MANIFEST_FILE).write_bytes(manifest_bytes(key, files))


def replace_in(path: Path, old: str, new: str) -> int:
    text = path.read_text()
    assert old in text
    return path.write_text(text.replace(old, new))


def make_folder(path: Path) -> Path:
    path.mkdir()
    return path


Damage = Callable[[Path], object]
DAMAGE: dict[str, tuple[Damage, str]] = {
    "truncated records": (lambda f: truncate(f / RECORDS_FILE), "records.json is not the file"),
    "truncated table": (lambda f: truncate(f / "trajectories.parquet"), "trajectories.parquet"),
    "garbage manifest": (lambda f: garbage(f / MANIFEST_FILE), "manifest.json is damaged"),
    "empty manifest": (lambda f: (f / MANIFEST_FILE).write_bytes(b""), "manifest.json is dam"),
    "no manifest": (lambda f: (f / MANIFEST_FILE).unlink(), "no manifest.json"),
    "missing file": (lambda f: (f / "supervision.parquet").unlink(), "missing supervision"),
    "garbage records, rehashed": (lambda f: (garbage(f / RECORDS_FILE), rehash(f)),
                                  "records.json: Invalid JSON"),
    "wrong records, rehashed": (lambda f: ((f / RECORDS_FILE).write_text('{"records": {}}'),
                                           rehash(f)), "records.json: records.run_id"),
    "impossible track, rehashed": (lambda f: (replace_in(f / RECORDS_FILE, '"length_m":300.1',
                                                          '"length_m":-1.0'), rehash(f)),
                                   "records.tracks.up: Value error, length_m must be positive"),
    "garbage table, rehashed": (lambda f: (garbage(f / "trajectories.parquet"), rehash(f)),
                                "trajectories.parquet: "),
    "swapped tables, rehashed": (lambda f: (shutil.copy(f / "supervision.parquet",
                                                        f / "trajectories.parquet"), rehash(f)),
                                 "trajectories.parquet: not the table"),
    "a folder inside": (lambda f: (make_folder(f / "x"), rehash(f)), "cannot be read"),
}


@pytest.mark.parametrize("name", DAMAGE)
def test_damage_is_reported_in_one_line_and_the_redo_repairs(store: RunStore,
                                                              reports: list[str],
                                                              name: str) -> None:
    damage, reason = DAMAGE[name]
    damage(saved(store))
    assert store.load(KEY) is None
    assert len(reports) == 1 and "\n" not in reports[0] and reason in reports[0], reports
    saved(store)
    assert store.load(KEY) is not None and len(reports) == 1


def test_a_manifest_of_another_format_is_not_read(store: RunStore) -> None:
    manifest = saved(store) / MANIFEST_FILE
    manifest.write_text(manifest.read_text().replace('"schema_version": 1', '"schema_version": 9'))
    assert store.inspect(KEY).reason == "store format 9, this tool reads 1"


def _save_rounds(root: str, rounds: int, barrier: object) -> None:
    """One of two processes saving the same keys at the same moments."""
    store, the_spec, the_records = RunStore(Path(root)), spec(), records(steps=2000)
    for k in range(rounds):
        barrier.wait()  # type: ignore[attr-defined]
        store.save(f"{k:016x}", the_spec, the_records)
        store.save(KEY, the_spec, the_records)


def test_two_processes_saving_one_run_at_once(tmp_path: Path) -> None:
    """No exception, one valid folder per key, no staging folders left."""
    context = multiprocessing.get_context("fork")
    barrier = context.Barrier(2)
    workers = [context.Process(target=_save_rounds, args=(str(tmp_path), 20, barrier))
               for _ in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(120)
    assert [w.exitcode for w in workers] == [0, 0]
    store = RunStore(tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted([KEY, *(f"{k:016x}" for k in range(20))])
    assert all(store.inspect(name).records is not None for name in names)


@pytest.fixture
def umask_022() -> Iterator[None]:
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


@pytest.mark.usefixtures("umask_022")
def test_published_folders_are_readable_by_others(store: RunStore) -> None:
    """Folders 0755 and files 0644 under umask 022, failed runs too."""
    folders = [saved(store), store.save_failure(OTHER_KEY, spec(), "boom")]
    for folder in folders:
        assert stat.S_IMODE(folder.stat().st_mode) == 0o755
        modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in folder.iterdir()}
        assert set(modes.values()) == {0o644}, modes


def test_an_error_while_saving_leaves_no_staging_folder(store: RunStore) -> None:
    class Broken(RunRecords):
        def write_csv(self, folder: Path) -> None:
            raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        store.save(KEY, spec(), Broken("r", "s", 90.0, (), (), 1, 0.0, 1))
    assert list(store.root.iterdir()) == []


def test_the_store_does_not_import_pickle() -> None:
    tree = ast.parse(Path(store_module.__file__).read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)
                for a in n.names} | {n.module for n in ast.walk(tree)
                                     if isinstance(n, ast.ImportFrom)}
    assert "pickle" not in imported


# --- the engine simulates a damaged run again, and its save repairs the folder ----------------

class CountingExecutor:
    """Stands in for the simulation: every train 1000 s at any headway."""

    def __init__(self) -> None:
        self.specs: list[RunSpec] = []

    def submit(self, spec: RunSpec) -> Future[RunRecords]:
        self.specs.append(spec)
        t = spec.timetable
        times = tuple(RunTime(f"{d}_{k}", d, 0.0, 1000.0, spec.mix[0].name)
                      for d in t.directions for k in range(t.trains_per_direction))
        future: Future[RunRecords] = Future()
        future.set_result(RunRecords(spec.run_id, spec.scheme.label, t.headway_s, (), times,
                                     1, 0.0, spec.seed, tracks={"up": track()}))
        return future

    def shutdown(self) -> None:
        pass

    def abort(self) -> None:
        pass


def run_study(store: RunStore) -> tuple[CountingExecutor, dict[str, str]]:
    executor = CountingExecutor()
    result = Engine(store, executor, "test", progress=lambda _: None).run(sweep_points(STUDY))
    return executor, {r.key: r.status for r in result.runs}


def test_the_engine_redoes_a_run_whose_folder_holds_a_pickle(store: RunStore,
                                                              reports: list[str],
                                                              tmp_path: Path) -> None:
    """The planted pickle never runs; only that run is simulated again, and repaired."""
    _, first = run_study(store)
    victim = sorted(first)[0]
    shutil.rmtree(store.folder(victim))
    plant_pickle(store.folder(victim), tmp_path / "marker")
    executor, second = run_study(store)
    assert not (tmp_path / "marker").exists()
    assert second == {k: "ran" if k == victim else "cached" for k in first}
    assert len(executor.specs) == 1 and len(reports) == 1 and victim in reports[0]
    assert store.inspect(victim).records is not None


# --- the same through `capacity run` on real libsumo ---------------------------------------------

TINY = """name = "tiny"
[network]
n_stations = 2
station_spacing_m = 1500.0
exit_track_m = 1000.0
[timetable]
trains_per_direction = 2
directions = ["up"]
[[schemes]]
type = "fixed-block"
[sweep]
coarse_headways_s = [80.0, 160.0]
resolution_s = 40.0
[simulation]
seed = 7
"""


def capacity_run(study: Path, out: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "capacity_cli", "run", str(study), "--out",
                           str(out), "--jobs", "2"], capture_output=True, text=True,
                          timeout=600, check=False)


@pytest.mark.integration
def test_capacity_run_redoes_a_truncated_run_and_repairs_it(tmp_path: Path) -> None:
    """One line names the damaged run, the study finishes, the rerun after that is all cached."""
    study, out = tmp_path / "tiny.toml", tmp_path / "out"
    study.write_text(TINY)
    assert capacity_run(study, out).returncode == 0
    victim = min(p for p in (out / "runs").iterdir() if not p.name.startswith("."))
    truncate(victim / RECORDS_FILE)
    redo = capacity_run(study, out)
    assert redo.returncode == 0, redo.stderr
    assert "Traceback" not in redo.stderr
    lines = [line for line in redo.stdout.splitlines() if victim.name in line]
    assert lines == [f"run {victim.name}: records.json is not the file its manifest names "
                     "(checksum); simulating it again"], redo.stdout
    assert RunStore(out / "runs").inspect(victim.name).records is not None
    assert capacity_run(study, out).returncode == 0
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")]
