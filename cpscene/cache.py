"""A disk cache for derived data that depends only on the packaged data, the code and a seed.

Every CLI run (and every fresh library process) used to recompute the same things from the
packaged corpus: the CSR test table of the spatial groups, the occupation statistics (with a
``scipy.stats`` import), the L-LDA topic table, the category model and the palettes of the
built-in ``sample:NAME`` photos. They are now computed once and kept in the user cache folder.

- Folder: ``$CPSCENE_CACHE_DIR``, else ``$XDG_CACHE_HOME/cpscene``, else ``~/.cache/cpscene``
  (created with mode 0700). ``CPSCENE_CACHE=off`` turns the disk cache off.
- Key: SHA-256 over the packaged data files, the source of every module of the package, the
  cpscene and library versions that shape the results, the entry's name and its parameters
  (``repr``). Changing any of them makes a new entry; stale ones are never read.
- Writers: the value is pickled to a temporary file in the cache folder and moved into place with
  ``os.replace``, so concurrent writers (two CLI runs, bench children) each write a complete file
  and a reader sees a complete one or none. Unreadable entries are recomputed and rewritten; a
  folder that cannot be written only costs the recomputation (logged at debug level).
- Trust: entries are pickles, read only from the user's own cache folder (as pip's or
  matplotlib's caches are); do not point ``CPSCENE_CACHE_DIR`` at a folder others can write.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

from cpscene.log import logger

T = TypeVar("T")

#: bump when the layout of the entries changes
FORMAT = 1
#: (import name, distribution name) of the libraries whose versions can change a derived result
#: (tomotopy trains L-LDA, numpy and scipy fit distributions and draw the CSR simulations,
#: scikit-image ships the sample photos, shapely and colour-science compute geometry and colours)
_LIBRARIES = (("numpy", "numpy"), ("scipy", "scipy"), ("tomotopy", "tomotopy"), ("skimage", "scikit_image"),
              ("shapely", "shapely"), ("colour", "colour_science"))


@cache
def _dist_infos(site: str) -> dict[str, str]:
    """Normalised distribution name -> version, from the ``*.dist-info`` folder names in ``site``."""
    out: dict[str, str] = {}
    with os.scandir(site) as entries:
        for e in entries:
            if e.name.endswith(".dist-info"):
                name, _, version = e.name.removesuffix(".dist-info").partition("-")
                out[name.lower().replace("-", "_").replace(".", "_")] = version
    return out


def _library_version(module: str, dist: str) -> str:
    """The installed version of ``dist`` without importing ``module``: the name of the
    ``*.dist-info`` folder next to it (``importlib.metadata`` scans every distribution on the path
    and costs about 15 ms per look-up), else ``importlib.metadata``."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.origin:
        return "-"
    found = _dist_infos(str(Path(spec.origin).resolve().parent.parent)).get(dist)
    if found is not None:
        return found
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "-"


def cache_dir() -> Path | None:
    """The cache folder, or None when the disk cache is off."""
    if os.environ.get("CPSCENE_CACHE", "").lower() in ("0", "off", "no", "false"):
        return None
    explicit = os.environ.get("CPSCENE_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cpscene"


@cache
def fingerprint() -> str:
    """SHA-256 over everything a derived entry depends on besides its own parameters."""
    import cpscene

    h = hashlib.sha256(f"cpscene-cache {FORMAT} {cpscene.__version__}\n".encode())
    for module, dist in _LIBRARIES:
        h.update(f"{dist} {_library_version(module, dist)}\n".encode())
    root = Path(cpscene.__file__).resolve().parent
    files = [*root.rglob("*.py"), *(root / "data").glob("*.json*")]
    for path in sorted(files):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def entry_path(name: str, params: Any = ()) -> Path | None:
    """Where the entry ``name`` with ``params`` lives (None when the cache is off)."""
    folder = cache_dir()
    if folder is None:
        return None
    key = hashlib.sha256(f"{fingerprint()}\n{name}\n{params!r}".encode()).hexdigest()[:32]
    return folder / f"{name}-{key}.pickle"


def cached(name: str, params: Any, compute: Callable[[], T]) -> T:
    """The value of ``compute()`` for ``(name, params)``, from the disk cache when present.

    ``params`` must have a ``repr`` that identifies the computation (numbers, strings, tuples,
    frozen dataclasses of them)."""
    path = entry_path(name, params)
    if path is not None:
        try:
            with open(path, "rb") as f:
                value: T = pickle.load(f)
            logger.debug("cache hit: %s", path.name)
            return value
        except FileNotFoundError:
            pass
        except Exception as exc:  # noqa: BLE001 - a truncated or foreign file: recompute
            logger.debug("cache entry %s unreadable (%s); recomputing", path.name, exc)
    value = compute()
    if path is not None:
        _store(path, value)
    return value


def _store(path: Path, value: Any) -> None:
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        logger.debug("cache folder %s not writable (%s); not caching", path.parent, exc)
        return
    try:
        with os.fdopen(fd, "wb") as f:
            pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        logger.debug("cache write: %s", path.name)
    except Exception as exc:  # noqa: BLE001 - an unpicklable value or a full disk: no cache
        logger.debug("cache write %s failed (%s)", path.name, exc)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def clear() -> int:
    """Remove every entry of the cache folder; returns how many files were removed."""
    folder = cache_dir()
    if folder is None or not folder.is_dir():
        return 0
    n = 0
    for p in folder.glob("*.pickle"):
        p.unlink(missing_ok=True)
        n += 1
    return n


__all__ = ["FORMAT", "cache_dir", "cached", "clear", "entry_path", "fingerprint"]
