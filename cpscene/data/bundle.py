"""The data a solve reads, as one value: :class:`DataBundle` (catalog, finishes, corpus,
occupation statistics) and where it came from (:class:`DataSource`: paths and sha256).

:func:`packaged_data` is the packaged bundle (cached; the default everywhere).
:func:`load_bundle` builds one from user files: an imported catalog (``cpscene catalog
import``, ``cpscene data import-3dfuture``) and/or an imported corpus (``cpscene data
import-3dfront``), either instead of the packaged ones or merged with them. User files go
through the same checks as the packaged data (:func:`check_catalog`, :func:`check_corpus`).

:meth:`DataBundle.fingerprint` is one sha256 over every source (packaged files included): the
key for anything derived from the data (caches, reports).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache, cached_property
from importlib import resources
from typing import Any

from cpscene.catalog import Catalog, catalog_from_json, load_catalog
from cpscene.corpus import Corpus, corpus_from_json, load_corpus, occupation_stats
from cpscene.errors import InputError
from cpscene.finishes import Finishes, MaterialMapping, finishes_from_json, load_finishes
from cpscene.vocab import CATEGORIES, MATERIAL_CLASSES, ROOM_TYPES

#: How many problems a check lists in its error message.
MAX_LISTED = 8


@dataclass(frozen=True)
class DataSource:
    """One file a bundle was built from: ``kind`` packaged | catalog | corpus."""

    kind: str
    path: str
    sha256: str

    def to_json_dict(self) -> dict[str, str]:
        return {"kind": self.kind, "path": self.path, "sha256": self.sha256}


@dataclass(frozen=True, eq=False)
class DataBundle:
    """The data the preparation reads (replaceable for tests, ablations and user data).

    ``corpus`` is None for the packaged corpus: the packaged category model and G2 statistics
    (cached by their modules) are then used as they are.
    """

    catalog: Catalog
    finishes: Finishes
    occupation: Mapping[str, Mapping[str, Any]]
    corpus: Corpus | None = None
    #: the user files (empty for the packaged bundle).
    sources: tuple[DataSource, ...] = ()
    #: user data merged with the packaged data (True) or used instead of it (False).
    merged: bool = False
    #: the catalog is the packaged one (lists need no restriction to the catalog's categories).
    packaged_catalog: bool = True

    @property
    def is_packaged(self) -> bool:
        return not self.sources

    @cached_property
    def group_corpus(self) -> Corpus | None:
        """The rooms of the bundle's corpus that the spatial groups and the material statistics
        of G2 are counted over (with source ``"all"``): every room but the RoboTHOR
        apartments, as the packaged default (source ``"ithor"``) does; None for the packaged
        corpus."""
        if self.corpus is None:
            return None
        return Corpus(tuple(d for d in self.corpus if d.source != "robothor"))

    def fingerprint(self) -> str:
        """sha256 of the packaged files' hashes, the user files' hashes and the merge mode."""
        return self._fingerprint

    @cached_property
    def _fingerprint(self) -> str:
        h = hashlib.sha256()
        for s in (*packaged_sources(), *self.sources):
            h.update(f"{s.kind}\0{s.sha256}\0".encode())
        if self.sources:
            h.update(b"merged" if self.merged else b"replaced")
        return h.hexdigest()

    def provenance(self) -> dict[str, Any]:
        """What ``scene.json`` records: the packaged files, the user files, mode, fingerprint."""
        return {
            "fingerprint": self.fingerprint(),
            "mode": "packaged" if self.is_packaged else ("merged" if self.merged else "replaced"),
            "packaged": [s.to_json_dict() for s in packaged_sources()],
            "user": [s.to_json_dict() for s in self.sources],
        }


@cache
def packaged_sources() -> tuple[DataSource, ...]:
    """The packaged data files with their sha256 (computed once per process)."""
    from cpscene.data import DATA_FILES

    out = []
    for name in DATA_FILES:
        data = resources.files("cpscene.data").joinpath(name).read_bytes()
        out.append(DataSource("packaged", f"cpscene/data/{name}", hashlib.sha256(data).hexdigest()))
    return tuple(out)


@cache
def packaged_data() -> DataBundle:
    """The packaged bundle (cached)."""
    return DataBundle(load_catalog(), load_finishes(), occupation_stats())


def data_fingerprint(bundle: DataBundle | None = None) -> str:
    """The fingerprint of ``bundle`` (default: the packaged data)."""
    return (bundle or packaged_data()).fingerprint()


# --------------------------------------------------------------------------- checks
def check_catalog(catalog: Catalog, finishes: Finishes) -> list[str]:
    """What is wrong with a catalog (empty when it is usable): the packaged data's rules."""
    problems: list[str] = []
    seen: set[str] = set()
    for idx, i in enumerate(catalog):
        where = f"$.instances[{idx}] ({i.id})"
        if i.id in seen:
            problems.append(f"{where}: duplicate id")
        seen.add(i.id)
        if i.category not in CATEGORIES:
            problems.append(f"{where}: unknown category {i.category!r}")
        if not (i.width > 0 and i.depth > 0 and i.height > 0):
            problems.append(f"{where}: non-positive size {i.width} x {i.depth} x {i.height}")
        if not i.parts:
            problems.append(f"{where}: no part slots")
        for j, p in enumerate(i.parts):
            pw = f"{where}.parts[{j}]"
            if p.cls not in MATERIAL_CLASSES:
                problems.append(f"{pw}: unknown material class {p.cls!r}")
            names = p.options or (p.finish,)
            for n in names:
                try:
                    f = finishes.get(n)
                except KeyError:
                    problems.append(f"{pw}: unknown finish {n!r}")
                    continue
                if f.cls != p.cls:
                    problems.append(f"{pw}: finish {n!r} is of class {f.cls!r}, not {p.cls!r}")
            if not p.options and not finishes.by_class(p.cls):
                problems.append(f"{pw}: no finish for class {p.cls!r}")
    return problems


def check_corpus(corpus: Corpus) -> list[str]:
    problems: list[str] = []
    for idx, d in enumerate(corpus):
        where = f"$.documents[{idx}] ({d.id})"
        bad = [lab for lab in d.labels if lab not in ROOM_TYPES]
        if bad:
            problems.append(f"{where}: unknown room types {bad}")
        if not d.area > 0:
            problems.append(f"{where}: non-positive area {d.area}")
        for j, o in enumerate(d.objects):
            if o.category not in CATEGORIES:
                problems.append(f"{where}.objects[{j}]: unknown category {o.category!r}")
    return problems


def _raise(problems: list[str], what: str, path: str) -> None:
    if problems:
        more = f" (and {len(problems) - MAX_LISTED} more)" if len(problems) > MAX_LISTED else ""
        raise InputError(f"{what} fails the data checks: " + "; ".join(problems[:MAX_LISTED]) + more, path)


# --------------------------------------------------------------------------- loading
def read_json_file(path: str | os.PathLike[str], what: str) -> tuple[dict[str, Any], str]:
    """(JSON object, sha256 of the text) of a user file; InputError when unreadable."""
    from cpscene.io import parse_user_json, read_user_text

    text = read_user_text(path, what)
    data = parse_user_json(text, os.fspath(path))
    if not isinstance(data, dict):
        raise InputError(f"{what} must be a JSON object", os.fspath(path))
    return data, hashlib.sha256(text.encode("utf-8")).hexdigest()


def user_catalog(data: Mapping[str, Any], where: str = "catalog") -> tuple[Catalog, Finishes]:
    """An imported catalog document as a Catalog and its (part-specific) finishes."""
    if not isinstance(data.get("instances"), list):
        raise InputError("a catalog needs a list \"instances\"", where)
    try:
        catalog = catalog_from_json(dict(data))
        fins = finishes_from_json({"finishes": data.get("finishes", []), "material_map": {}})
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        what = f"missing key {exc}" if isinstance(exc, KeyError) else f"{type(exc).__name__}: {exc}"
        raise InputError(f"malformed catalog ({what})", where) from exc
    # the corpus names a measured finish by its own name (3D-FRONT objects): map it to itself
    mm = {f.name: MaterialMapping(f.cls, f.name, "measured") for f in fins}
    return catalog, Finishes(fins.finishes, mm)


def user_corpus(data: Mapping[str, Any], where: str = "corpus") -> Corpus:
    if not isinstance(data.get("documents"), list):
        raise InputError("a corpus needs a list \"documents\"", where)
    try:
        return corpus_from_json(dict(data))
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        what = f"missing key {exc}" if isinstance(exc, KeyError) else f"{type(exc).__name__}: {exc}"
        raise InputError(f"malformed corpus ({what})", where) from exc


def load_bundle(
    catalog: str | os.PathLike[str] | None = None,
    corpus: str | os.PathLike[str] | None = None,
    *,
    merge: bool = False,
) -> DataBundle:
    """The bundle of user files (the packaged bundle when both are None).

    ``merge``: the user catalog / corpus are added to the packaged ones instead of replacing
    them. Finishes are always the packaged library plus the catalog's measured finishes.
    """
    if catalog is None and corpus is None:
        return packaged_data()
    base = packaged_data()
    sources: list[DataSource] = []
    cat, fins = base.catalog, base.finishes
    if catalog is not None:
        path = os.fspath(catalog)
        data, digest = read_json_file(path, "catalog file")
        user_cat, user_fins = user_catalog(data, path)
        fins = base.finishes.merged(user_fins)
        cat = base.catalog.merged(user_cat) if merge else user_cat
        _raise(check_catalog(user_cat, fins), "the catalog", path)
        if not len(cat):
            raise InputError("the catalog has no instances", path)
        sources.append(DataSource("catalog", path, digest))
    corp: Corpus | None = None
    occupation = base.occupation
    if corpus is not None:
        path = os.fspath(corpus)
        data, digest = read_json_file(path, "corpus file")
        user = user_corpus(data, path)
        _raise(check_corpus(user), "the corpus", path)
        corp = Corpus(load_corpus().documents + user.documents) if merge else user
        if not len(corp):
            raise InputError("the corpus has no documents", path)
        occupation = occupation_stats(corp)
        sources.append(DataSource("corpus", path, digest))
    return DataBundle(cat, fins, occupation, corp, tuple(sources), merge, catalog is None or merge)


__all__ = [
    "DataBundle",
    "DataSource",
    "check_catalog",
    "check_corpus",
    "data_fingerprint",
    "load_bundle",
    "packaged_data",
    "packaged_sources",
    "read_json_file",
    "user_catalog",
    "user_corpus",
]
