"""``capacity results OUT`` never trusts the folder: a damaged or foreign summary is one line,
exit 2, no traceback (issue 14)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from capacity_cli import main


@pytest.mark.parametrize("content", [b"", b"PAR1 truncated", b"\x00" * 300])
def test_a_damaged_summary_is_one_line(tmp_path: Path, content: bytes,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "summary.parquet").write_bytes(content)
    assert main(["results", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "summary.parquet: not a table this tool wrote" in err
    assert "Traceback" not in err


def test_another_table_as_the_summary_is_one_line(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    pd.DataFrame({"train": ["lrv"], "value": [1.0]}).to_parquet(tmp_path / "summary.parquet")
    assert main(["results", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "summary.parquet is not a study summary" in err
