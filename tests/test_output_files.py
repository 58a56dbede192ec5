"""Output files are readable by others and hold no date; tables sort by their stated keys."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from capacity.apps.study_run import _write_json
from capacity.output.figures import new_figure, write_figure
from capacity.run.results import sort_table, write_tables


@pytest.fixture
def umask_022() -> Iterator[None]:
    """The usual umask, whatever the test runner's."""
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_tables_are_0644_in_a_0755_folder(tmp_path: Path, umask_022: None) -> None:
    """write_tables gives every file the umask's mode, not mkstemp's 0600, and leaves no
    temporary file behind."""
    out = tmp_path / "out"
    write_tables(out, {"summary": pd.DataFrame({"scheme": ["a"], "tph": [12.0]})})
    assert mode(out) == 0o755
    assert sorted(p.name for p in out.iterdir()) == ["summary.csv", "summary.parquet"]
    assert {mode(p) for p in out.iterdir()} == {0o644}


def test_metadata_json_is_0644(tmp_path: Path, umask_022: None) -> None:
    _write_json(tmp_path / "metadata.json", {"wall_s": 1.0})
    assert mode(tmp_path / "metadata.json") == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["metadata.json"]


def test_a_stricter_umask_is_honoured(tmp_path: Path) -> None:
    """Under umask 077 a table stays private: the mode comes from the umask."""
    old = os.umask(0o077)
    try:
        write_tables(tmp_path, {"runs": pd.DataFrame({"key": ["k"]})})
    finally:
        os.umask(old)
    assert mode(tmp_path / "runs.csv") == 0o600


@pytest.mark.parametrize("suffix", ["png", "svg", "pdf"])
def test_charts_are_0644_and_the_same_bytes_each_time(tmp_path: Path, umask_022: None,
                                                      suffix: str) -> None:
    """A chart file has no creation date (and SVG no random ids): written twice, same bytes."""
    written = []
    for name in ("a", "b"):
        fig, ax = new_figure()
        ax.plot([0.0, 1.0], [0.0, 2.0], label="line")
        ax.legend()
        written.append(write_figure(fig, tmp_path / f"{name}.{suffix}"))
    assert {mode(p) for p in written} == {0o644}
    assert written[0].read_bytes() == written[1].read_bytes()


def test_sort_table_ranks_labels_and_sorts_trains_naturally() -> None:
    """Ranked columns by their rank, ``train`` with its numbers as numbers, then values."""
    frame = pd.DataFrame({"point": ["b", "a", "b", "b"], "train": ["up.10", "up.2", "up.2", "up.1"],
                          "time_s": [1.0, 2.0, 3.0, 4.0]})
    ranks = {"point": {"b": 0, "a": 1}}
    got = sort_table(frame, ("point", "train", "time_s"), ranks)
    assert list(got["train"]) == ["up.1", "up.2", "up.10", "up.2"]
    assert list(got["point"]) == ["b", "b", "b", "a"]
    assert list(got.index) == [0, 1, 2, 3]
