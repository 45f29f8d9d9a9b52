"""Build the packaged data of ``cpscene/data/`` from the pinned procthor wheel.

``build(out_dir, wheel=None)`` downloads ``procthor==0.0.1.dev2`` with pip when no wheel is
given, checks its sha256, reads ``procthor/databases/*.json`` straight from the zip (procthor is
never imported), derives the corpus, catalog, finishes and annotations
(``cpscene.data.derive``) and writes deterministic compact JSON plus the licence and a NOTICE.
Files are written to a temporary folder next to ``out_dir`` and moved into place only when all
of them are ready, so a failure leaves existing data untouched.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any

from cpscene.errors import DataError
from cpscene.log import logger

PACKAGE = "procthor"
VERSION = "0.0.1.dev2"
WHEEL_NAME = f"{PACKAGE}-{VERSION}-py3-none-any.whl"
PINNED_SHA256 = "ec0121ba0597525ac539df6923de11796349c329c4946637db3cfc0bd09c9831"
DATABASES = "procthor/databases/"
SOURCE_FILES: tuple[str, ...] = (
    "ai2thor-object-metadata.json",
    "asset-database.json",
    "material-database.json",
    "placement-annotations.json",
    "solid-wall-colors.json",
    "wall-holes.json",
)
LICENSE_MEMBER = f"{PACKAGE}-{VERSION}.dist-info/LICENSE"
OUTPUT_FILES: tuple[str, ...] = (
    "corpus.json",
    "catalog.json",
    "finishes.json",
    "annotations.json",
    "thor.json",
    "templates.json",
    "LICENSE-procthor.txt",
    "NOTICE",
)
DOWNLOAD_TIMEOUT = 300.0  #: seconds

NOTICE_TEXT = f"""cpscene packaged data
=====================

The files corpus.json, catalog.json, finishes.json, annotations.json, thor.json and
templates.json in this folder are derived from the JSON files in procthor/databases/ of the
PyPI wheel {PACKAGE}=={VERSION}
(sha256 {PINNED_SHA256}),
Copyright 2022 Allen Institute for AI, licensed under the Apache License, Version 2.0
(see LICENSE-procthor.txt). The scene metadata in that wheel comes from AI2-THOR
(Copyright Allen Institute for AI, Apache-2.0).

MODIFIED: these files are not the original files. cpscene filtered, re-categorised,
aggregated and re-encoded them (see docs/data.md and cpscene/data/derive.py); the finish
colours are curated by cpscene, not taken from the source, and templates.json holds palettes
cpscene computed from those colours (cpscene/style/library.py).
Regenerate them with `cpscene data build`.
"""


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def check_sha256(path: Path, expected: str = PINNED_SHA256) -> None:
    """Raise DataError unless ``path`` has the sha256 ``expected``."""
    if not Path(path).is_file():
        raise DataError(f"{path}: wheel file not found")
    got = sha256_of(Path(path))
    if got != expected.lower():
        raise DataError(f"{path}: sha256 mismatch: got {got}, expected {expected}")


def download_wheel(dest: Path, timeout: float = DOWNLOAD_TIMEOUT) -> Path:
    """``pip download --no-deps procthor==0.0.1.dev2`` into ``dest``; return the wheel path."""
    cmd = [
        sys.executable,
        "-m",
        "pip",
        "download",
        "--no-deps",
        "--only-binary=:all:",
        f"{PACKAGE}=={VERSION}",
        "-d",
        str(dest),
    ]
    logger.info("downloading %s==%s with pip", PACKAGE, VERSION)
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise DataError(f"pip download of {PACKAGE}=={VERSION} failed: {exc}") from exc
    wheel = Path(dest) / WHEEL_NAME
    if proc.returncode != 0 or not wheel.is_file():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
        raise DataError(f"pip download of {PACKAGE}=={VERSION} failed (exit {proc.returncode}): {' | '.join(tail)}")
    return wheel


def read_wheel(path: Path) -> tuple[dict[str, Any], str]:
    """Parse the source JSON files and the LICENSE text from the wheel at ``path``."""
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise DataError(f"{path}: not a readable wheel (zip): {exc}") from exc
    with zf:
        members = set(zf.namelist())
        sources: dict[str, Any] = {}
        for name in SOURCE_FILES:
            member = DATABASES + name
            if member not in members:
                raise DataError(f"{path}: wheel lacks {member}")
            try:
                sources[name] = json.loads(zf.read(member).decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise DataError(f"{path}: {member} is not valid JSON: {exc}") from exc
        if LICENSE_MEMBER not in members:
            raise DataError(f"{path}: wheel lacks {LICENSE_MEMBER}")
        licence = zf.read(LICENSE_MEMBER).decode("utf-8")
    return sources, licence


def dumps(obj: Any) -> bytes:
    """Deterministic compact JSON: sorted keys, no spaces, one trailing newline."""
    return (json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False) + "\n").encode("utf-8")


def render(sources: dict[str, Any], licence: str) -> dict[str, bytes]:
    """All output files as bytes, from parsed sources."""
    from cpscene.data.derive import derive

    try:
        derived = derive(sources)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise DataError(f"wheel databases have an unexpected structure: {type(exc).__name__}: {exc}") from exc
    derived["templates.json"] = _templates(derived)
    out = {name: dumps(obj) for name, obj in derived.items()}
    out["LICENSE-procthor.txt"] = licence.encode("utf-8")
    out["NOTICE"] = NOTICE_TEXT.encode("utf-8")
    return out


def _templates(derived: dict[str, Any]) -> Any:
    """The embedded template library (``cpscene.style.library``) from the derived corpus, catalog
    and finishes."""
    from cpscene.catalog import catalog_from_json
    from cpscene.corpus import corpus_from_json
    from cpscene.finishes import finishes_from_json
    from cpscene.style.library import derive_room_palettes

    return derive_room_palettes(corpus_from_json(derived["corpus.json"]), catalog_from_json(derived["catalog.json"]),
                                finishes_from_json(derived["finishes.json"]))


def build(
    out_dir: Path | str,
    wheel: Path | str | None = None,
    expected_sha256: str = PINNED_SHA256,
) -> list[Path]:
    """Build the packaged data into ``out_dir``; return the written paths.

    Without ``wheel`` the pinned wheel is downloaded with pip into a temporary folder.
    """
    out = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="cpscene-wheel-") as tmp:
        wheel_path = Path(wheel) if wheel is not None else download_wheel(Path(tmp))
        check_sha256(wheel_path, expected_sha256)
        sources, licence = read_wheel(wheel_path)
        files = render(sources, licence)
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".build-", dir=out))
    try:
        for name, data in files.items():
            (stage / name).write_bytes(data)
        written = []
        for name in files:
            os.replace(stage / name, out / name)
            written.append(out / name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    logger.info("wrote %d data files to %s", len(written), out)
    return written


def package_data_dir() -> Path:
    """The folder of the packaged data (``cpscene/data``)."""
    return Path(__file__).resolve().parent


def check(wheel: Path | str | None = None, out_dir: Path | str | None = None) -> list[str]:
    """Rebuild into a temp folder; return the names of files differing from ``out_dir``."""
    target = Path(out_dir) if out_dir is not None else package_data_dir()
    with tempfile.TemporaryDirectory(prefix="cpscene-check-") as tmp:
        build(tmp, wheel=wheel)
        diff = []
        for name in OUTPUT_FILES:
            new = Path(tmp) / name
            old = target / name
            if not old.is_file() or old.read_bytes() != new.read_bytes():
                diff.append(name)
    return diff


__all__ = [
    "OUTPUT_FILES",
    "PINNED_SHA256",
    "SOURCE_FILES",
    "build",
    "check",
    "check_sha256",
    "download_wheel",
    "dumps",
    "package_data_dir",
    "read_wheel",
    "render",
]
