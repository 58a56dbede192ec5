"""One line describing the machine a benchmark ran on (DEVELOPERS.md: report it)."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def machine(software: str) -> str:
    """CPU model, OS, CPU count, Python, then ``software`` (versions that matter to the run)."""
    cpuinfo = Path("/proc/cpuinfo")
    names = [ln.split(":", 1)[1].strip() for ln in cpuinfo.read_text().splitlines()
             if ln.startswith("model name")] if cpuinfo.exists() else []
    cpu = names[0] if names else platform.processor() or platform.machine()
    u = platform.uname()
    return (f"{cpu} | {u.system} {u.release} {u.machine} | {os.cpu_count()} CPUs | "
            f"Python {platform.python_version()} | {software}")
