"""Packaged data derived from procthor==0.0.1.dev2 (Apache-2.0, (c) 2022 Allen Institute for AI).

``build.py`` derives the JSON files of this folder from the wheel; the typed read-only
views are ``cpscene.corpus``, ``cpscene.catalog`` and ``cpscene.finishes``.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from cpscene.errors import DataError

DATA_FILES: tuple[str, ...] = ("corpus.json", "catalog.json", "finishes.json", "annotations.json", "thor.json",
                              "templates.json")


@cache
def load_json(name: str) -> Any:
    """Read one packaged JSON file (cached)."""
    try:
        text = resources.files("cpscene.data").joinpath(name).read_text(encoding="utf-8")
    except (FileNotFoundError, OSError) as exc:
        raise DataError(f"packaged data file {name!r} is missing; run `cpscene data build`") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(f"packaged data file {name!r} is corrupt: {exc}") from exc
