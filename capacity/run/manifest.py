"""A run folder's manifest: what the folder holds, written last, checked before anything is read.

``manifest.json`` names the store's format (``schema``), the run's key and the SHA-256 of every
other file of the folder.  ``read_checked`` reads a folder's files only if they are exactly those
of its manifest, with those checksums, under the key asked for and this format; anything else
(an older tool's folder, another run's files copied in, a truncated or altered file) is a
``ManifestError`` saying what is wrong, in one line.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Final

from pydantic import BaseModel, ConfigDict, ValidationError

MANIFEST_FILE: Final = "manifest.json"
#: the run folder's format; a folder of another format is simulated again, not read
SCHEMA_VERSION: Final = 1
LEGACY_FILE: Final = "records.pkl"  # what run folders held before the manifest


class ManifestError(ValueError):
    """A run folder that is not a complete, unaltered folder of the run asked for."""


class Manifest(BaseModel):
    """The content of ``manifest.json``."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    schema_version: int
    key: str
    sha256: dict[str, str]  # file name -> hex digest


def sha256(data: bytes) -> str:
    """Hex SHA-256 digest of ``data``."""
    return hashlib.sha256(data).hexdigest()


def manifest_bytes(key: str, files: Mapping[str, bytes]) -> bytes:
    """The manifest of a run folder holding ``files`` (name -> content)."""
    manifest = Manifest(schema_version=SCHEMA_VERSION, key=key,
                        sha256={name: sha256(data) for name, data in sorted(files.items())})
    return (manifest.model_dump_json(indent=2) + "\n").encode()


def read_checked(folder: Path, key: str) -> dict[str, bytes]:
    """Every file of the run folder but the manifest, by name, once all of it checks out."""
    manifest = _manifest(folder)
    if manifest.schema_version != SCHEMA_VERSION:
        raise ManifestError(f"store format {manifest.schema_version}, this tool reads "
                            f"{SCHEMA_VERSION}")
    if manifest.key != key or folder.name != key:
        raise ManifestError(f"holds run {manifest.key}, not {key}")
    present = {p.name for p in folder.iterdir()} - {MANIFEST_FILE}
    if present != set(manifest.sha256):
        raise ManifestError(_difference(present, set(manifest.sha256)))
    files = {name: (folder / name).read_bytes() for name in sorted(present)}
    for name, data in files.items():
        if sha256(data) != manifest.sha256[name]:
            raise ManifestError(f"{name} is not the file its manifest names (checksum)")
    return files


def _manifest(folder: Path) -> Manifest:
    path = folder / MANIFEST_FILE
    if not path.is_file():
        if (folder / LEGACY_FILE).exists():
            raise ManifestError(f"written by an older version ({LEGACY_FILE}, never loaded)")
        raise ManifestError(f"no {MANIFEST_FILE} (an incomplete folder)")
    try:
        return Manifest.model_validate_json(path.read_bytes())
    except ValidationError:
        raise ManifestError(f"{MANIFEST_FILE} is damaged") from None


def _difference(present: set[str], listed: set[str]) -> str:
    """Which files are missing from, or not named by, the manifest."""
    missing, extra = sorted(listed - present), sorted(present - listed)
    parts = ([f"missing {', '.join(missing)}"] if missing else []) + (
        [f"files not in the manifest: {', '.join(extra)}"] if extra else [])
    return "; ".join(parts)
