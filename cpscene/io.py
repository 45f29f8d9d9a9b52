"""Atomic file writes for everything a user gets as output.

A file is written to a temporary file in the target's own folder and moved into place with
``os.replace``, so a reader sees the old file or the complete new one, never a partial one, and
a failure (or Ctrl-C) leaves no stray temporary file behind.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from cpscene.errors import InputError


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on a clean exit it replaces ``path``.

    A folder that does not exist or cannot be written is an :class:`InputError` naming ``path``.

    For writers that want a file name (``matplotlib.Figure.savefig``). The temporary file
    keeps ``path``'s suffix, so format detection by extension still works.
    """
    target = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix, dir=str(target.parent))
    except OSError as exc:
        raise InputError(f"cannot write here: {exc.strerror or exc}", str(target)) from exc
    os.close(fd)
    try:
        yield Path(tmp)
        try:
            os.replace(tmp, target)
        except OSError as exc:
            raise InputError(f"cannot write here: {exc.strerror or exc}", str(target)) from exc
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file in the same folder, then rename)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically (temp file in the same folder, then rename)."""
    atomic_write_bytes(path, text.encode(encoding))


__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text"]


def read_user_text(path: str | os.PathLike[str], what: str = "file") -> str:
    """The UTF-8 text of a file the user named; an unreadable or non-UTF-8 file is an
    :class:`InputError` naming the path and ``what`` it was meant to be."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", str(p)) from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} is not UTF-8 text: {exc.reason}", str(p)) from exc
