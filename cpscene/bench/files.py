"""The suite's files: house files named by paths and folders, instance names, atomic writes."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.io import atomic_write_text as io_atomic_write_text


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`cpscene.io.atomic_write_text`, creating the parent folders first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    io_atomic_write_text(path, text)


def write_rows_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write ``rows`` (the first row's keys are the header) as CSV, atomically: a benchmark that
    rewrites its table after every run never leaves a half-written file behind."""
    if not rows:
        return
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def find_instances(paths: Iterable[str | Path]) -> list[Path]:
    """House files named by ``paths``: files as given, folders searched recursively for
    ``*.json`` (skipping ``solutions/`` and ``*.scene.json``), sorted, without duplicates."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(
                f for f in p.rglob("*.json")
                if "solutions" not in f.relative_to(p).parts and not f.name.endswith(".scene.json")
            )
            if not found:
                raise InputError("folder holds no house JSON files", str(p))
            out.extend(found)
        elif p.is_file():
            out.append(p)
        else:
            raise InputError("no such instance file or folder", str(p))
    seen: set[Path] = set()
    uniq = []
    for f in out:
        r = f.resolve()
        if r not in seen:
            seen.add(r)
            uniq.append(f)
    return uniq


def instance_name(path: Path) -> str:
    """The instance's name: its file stem (unique across the suite)."""
    return path.stem
