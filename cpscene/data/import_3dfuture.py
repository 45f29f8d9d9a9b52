"""3D-FUTURE furniture as a cpscene catalog (``cpscene data import-3dfuture``).

Input (published format, see ``docs/data.md``): ``model_info.json``, a list of
``{"model_id", "super-category", "category", "style", "theme", "material"}`` (any of the last
five may be null), and the models folder ``<MODELS_DIR>/<model_id>/raw_model.obj`` (with
``model.mtl`` and ``texture.png``). Every model's mesh is measured as in
:mod:`cpscene.data.import_mesh` (Y up, metres); its category comes from
:data:`FUTURE_CATEGORIES` (both vocabularies in use: the paper's ``categories.py`` names and
the released files' names) or a user CSV map, and its labels (super-category, category, style,
theme, material) are kept on the instance. The material label is the class hint of parts whose
material names carry no class keyword. Entries without a usable category or mesh are reported
with the reason and skipped.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from cpscene.data.import_mesh import (
    MeshOptions,
    catalog_document,
    instance_entry,
    load_maps,
    measure_or_skip,
    sha256_file,
)
from cpscene.errors import InputError
from cpscene.log import logger

#: 3D-FUTURE category (lower case, single spaces) -> cpscene category; None: not furniture
#: cpscene recommends (ceiling lamps). Both vocabularies: the paper's and the released files'.
FUTURE_CATEGORIES: dict[str, str | None] = {
    # beds
    "king-size bed": "bed", "double bed": "bed", "single bed": "bed", "bunk bed": "bed",
    "kids bed": "bed", "bed frame": "bed", "couch bed": "bed",
    # storage
    "nightstand": "side_table", "wardrobe": "dresser", "children cabinet": "dresser",
    "drawer chest / corner cabinet": "dresser", "sideboard / side cabinet / console table": "dresser",
    "sideboard / side cabinet / console": "dresser", "bookcase / jewelry armoire": "shelving_unit",
    "shelf": "shelving_unit", "wine cabinet": "shelving_unit", "tv stand": "tv_stand",
    # tables
    "coffee table": "coffee_table", "tea table": "coffee_table", "corner/side table": "side_table",
    "round end table": "side_table", "dining table": "dining_table", "desk": "desk",
    "dressing table": "desk",
    # seats
    "dining chair": "chair", "lounge chair / cafe chair / office chair": "chair",
    "lounge chair / book-chair / computer chair": "chair", "dressing chair": "chair",
    "classic chinese chair": "chair", "hanging chair": "armchair", "armchair": "armchair",
    "barstool": "stool", "footstool / sofastool / bed end stool / stool": "ottoman",
    # sofas
    "three-seat / multi-seat sofa": "sofa", "three-seat / multi-person sofa": "sofa",
    "two-seat sofa": "sofa", "loveseat sofa": "sofa", "l-shaped sofa": "sofa",
    "chaise longue sofa": "sofa", "lazy sofa": "armchair",
    # lighting
    "floor lamp": "floor_lamp", "pendant lamp": None, "ceiling lamp": None, "wall lamp": None,
}

MESH_FILE = "raw_model.obj"

#: 3D-FUTURE material label -> cpscene material class (class hint of a model's parts).
MATERIAL_LABELS: dict[str, str] = {
    "wood": "wood", "cloth": "fabric", "fabric": "fabric", "leather": "leather",
    "smooth leather": "leather", "metal": "metal", "glass": "glass", "marble": "stone",
    "stone": "stone", "rattan": "organic", "plastic": "plastic", "ceramic": "ceramic",
}


def _norm(label: Any) -> str:
    return re.sub(r"\s+", " ", str(label or "").strip().lower())


def future_category(label: Any, mapping: dict[str, str] | None = None) -> tuple[str | None, str]:
    """(cpscene category or None, reason when None) of a 3D-FUTURE category label."""
    key = _norm(label)
    if mapping and key in mapping:
        return mapping[key], ""
    if not key:
        return None, "no category label (null)"
    if key not in FUTURE_CATEGORIES:
        return None, f"category {label!r} has no cpscene category (give one with --categories)"
    cat = FUTURE_CATEGORIES[key]
    if cat is None:
        return None, f"category {label!r} is not recommended by cpscene (ceiling or wall light)"
    return cat, ""


def read_model_info(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    from cpscene.io import read_user_json

    data = read_user_json(path, "3D-FUTURE model_info.json")
    if not isinstance(data, list):
        raise InputError("model_info.json must be a list of models", os.fspath(path))
    for i, m in enumerate(data):
        if not isinstance(m, dict) or not isinstance(m.get("model_id"), str) or not m["model_id"]:
            raise InputError("every entry needs a string \"model_id\"", f"{os.fspath(path)}: $[{i}]")
    return data


def import_3dfuture(
    model_info: str | os.PathLike[str],
    models_dir: str | os.PathLike[str],
    *,
    categories: str | os.PathLike[str] | None = None,
    alternatives: str | os.PathLike[str] | None = None,
    options: MeshOptions | None = None,
) -> dict[str, Any]:
    """The catalog document of the 3D-FUTURE models (see :mod:`cpscene.data.import_mesh`)."""
    root = Path(models_dir)
    if not root.is_dir():
        raise InputError("3D-FUTURE models folder not found", str(root))
    info = read_model_info(model_info)
    mapping, alts = load_maps(categories, alternatives)
    opts = options or MeshOptions(up="y", units="m")
    entries = []
    skipped: list[dict[str, str]] = []
    warnings: list[dict[str, str]] = []
    for m in info:
        mid = m["model_id"]
        cat, why = future_category(m.get("category"), mapping)
        if cat is None:
            skipped.append({"file": mid, "reason": why})
            continue
        mesh = root / mid / MESH_FILE
        if not mesh.is_file():
            skipped.append({"file": mid, "reason": f"no mesh {mid}/{MESH_FILE} in the models folder"})
            continue
        measure = measure_or_skip(mid, mesh, opts, skipped, warnings)
        if measure is None:
            continue
        labels = {
            "dataset": "3D-FUTURE",
            "super_category": m.get("super-category"),
            "category": m.get("category"),
            "style": m.get("style"),
            "theme": m.get("theme"),
            "material": m.get("material"),
        }
        entries.append(instance_entry(
            mid, cat, measure, class_hint=MATERIAL_LABELS.get(_norm(m.get("material"))), alternatives=alts,
            source={"file": f"{mid}/{MESH_FILE}", "sha256": sha256_file(mesh), "category_from": "model_info"},
            labels=labels,
        ))
    for s in skipped:
        logger.warning("3D-FUTURE %s: skipped: %s", s["file"], s["reason"])
    return catalog_document(entries, kind="3d-future", skipped=skipped, warnings=warnings,
                            options={"up": opts.up, "units": opts.units, "palette_k": opts.palette_k,
                                     "models": len(info)})


__all__ = ["FUTURE_CATEGORIES", "MATERIAL_LABELS", "future_category", "import_3dfuture", "read_model_info"]
