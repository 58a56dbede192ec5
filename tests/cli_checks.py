"""What every rejected command line must look like (DEVELOPERS.md "Bad input")."""

from __future__ import annotations

import subprocess


def assert_rejected(result: subprocess.CompletedProcess[str], *names: str) -> None:
    """Exit 2, nothing on stdout, exactly one stderr line that holds every name, no traceback."""
    assert result.returncode == 2, result.stderr
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("capacity: error: ")
    assert "Traceback" not in result.stderr
    for name in names:
        assert name in lines[0]
