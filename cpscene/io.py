"""Atomic file writes for everything a user gets as output.

A file is written to a temporary file in the target's own folder and moved into place with
``os.replace``, so a reader sees the old file or the complete new one, never a partial one, and
a failure (or Ctrl-C) leaves no stray temporary file behind.
"""

from __future__ import annotations

import json
import os
import stat
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cpscene.errors import InputError


def _umask() -> int:
    """The process's umask: Linux reports it in /proc/self/status; elsewhere it is read by
    setting it and putting it back (there is no getter; the two calls are microseconds apart)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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
    # mkstemp makes the file 0600; a user's output gets the mode any new file of theirs gets
    os.chmod(tmp, 0o666 & ~_umask())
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


#: the file name that means standard input
STDIN = "-"


def read_user_text(path: str | os.PathLike[str], what: str = "file") -> str:
    """The UTF-8 text of a file the user named (``-``: standard input); an unreadable or
    non-UTF-8 file is an :class:`InputError` naming the path and ``what`` it was meant to be.

    Only regular files are read: a FIFO without a writer would block forever and a device such
    as ``/dev/zero`` never ends, so both are refused before opening."""
    if str(path) == STDIN:
        try:
            data = sys.stdin.buffer.read()
        except (OSError, AttributeError, ValueError) as exc:
            raise InputError(f"cannot read {what} from standard input: {exc}", "<stdin>") from exc
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(f"{what} is not UTF-8 text: {exc.reason}", "<stdin>") from exc
    p = Path(path)
    try:
        st = p.stat()
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"expected a {what}, got a folder", str(p))
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"expected a {what}, got a special file (a pipe, socket or device)", str(p))
        return p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", str(p)) from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} is not UTF-8 text: {exc.reason}", str(p)) from exc


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r} in a JSON object")
        out[key] = value
    return out


def parse_user_json(text: str, source: str) -> Any:
    """Decode JSON a user gave; malformed JSON, duplicate keys and nesting too deep for the
    decoder (Python's ``RecursionError``) are :class:`InputError` s naming ``source``."""
    try:
        return json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}", source) from exc
    except RecursionError as exc:
        raise InputError("JSON nested too deeply to read", source) from exc
    except ValueError as exc:  # a duplicate key
        raise InputError(str(exc), source) from exc


def read_user_json(path: str | os.PathLike[str], what: str = "file") -> Any:
    """:func:`read_user_text` then :func:`parse_user_json`."""
    source = "<stdin>" if str(path) == STDIN else str(path)
    return parse_user_json(read_user_text(path, what), source)


__all__ = [
    "STDIN",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "parse_user_json",
    "read_user_json",
    "read_user_text",
]
