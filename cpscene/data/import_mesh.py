"""Meshes become catalog instances: sizes from the mesh bounds, part slots from its materials,
each part's colour measured (``cpscene catalog import``; format in ``docs/data.md``).

- :func:`measure_mesh` reads one GLB / glTF / OBJ / PLY / STL / OFF file with trimesh and
  returns a :class:`MeshMeasure`: width x depth x height in metres (up axis and unit detected
  or given), and one :class:`MeasuredPart` per material (sub-meshes without a material are
  parts of their own) with its surface area and its colours. A part's colour is its
  material's base colour factor (glTF PBR ``baseColorFactor``, OBJ ``Kd``), or, when the
  material has a texture, the texture's palette from cpscene's own extractor
  (:func:`cpscene.style.extract_palette`), multiplied by the base colour factor as glTF does;
  vertex / face colours are averaged over the faces' areas.
- :func:`instance_entry` turns a measure into a catalog instance and its part-specific
  finishes: one part slot per (material, palette colour); a part's finish options are its
  measured colour plus the alternatives the user gave. The material class comes from the
  material name's keywords (``cpscene.data.derive.slot_class``), else a class hint (a
  3D-FUTURE material label), else the category's default class; the finish tone is that of the
  nearest curated finish of the class (CIEDE2000), so the tone-level material statistics of
  G2 apply to measured colours too.
- :func:`import_meshes` imports a folder: the category of each file from a CSV map, its
  folder name or its file name; every file that cannot be read or categorised is reported
  with its reason and the rest is imported.

Hand-written here, with why: the area-weighted grouping by material (trimesh loads the parts
but does not aggregate their colours), the unit and up-axis heuristics (no mesh format
records its unit reliably) and the category aliases.
"""

from __future__ import annotations

import csv
import hashlib
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.log import logger
from cpscene.problem import Colour
from cpscene.vocab import CATEGORIES, NON_FLOOR_CATEGORIES

#: File suffixes :func:`import_meshes` reads (trimesh loaders).
MESH_SUFFIXES: tuple[str, ...] = (".glb", ".gltf", ".obj", ".ply", ".stl", ".off")
#: Formats whose convention is Y up (glTF by its specification; OBJ by the common exporters'
#: habit, 3D-FUTURE included); every other format is taken as Z up (CAD convention).
Y_UP_SUFFIXES: frozenset[str] = frozenset({".glb", ".gltf", ".obj"})
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: ``units = "auto"``: the largest extent in file units decides: <= 10 metres, <= 1000
#: centimetres, else millimetres (no furniture is 10 m long or 10 cm short in centimetres).
AUTO_UNIT_LIMITS: tuple[tuple[float, str], ...] = ((10.0, "m"), (1000.0, "cm"))
#: Plausible furniture sizes in metres; outside them the import warns (wrong unit or up axis).
PLAUSIBLE_FOOTPRINT = 6.0
PLAUSIBLE_HEIGHT = 3.5
PLAUSIBLE_MIN = 0.05
#: Texture palettes: colours per texture, and the smallest palette share kept as a part slot.
PALETTE_K = 3
MIN_PALETTE_SHARE = 0.15
#: Parts covering less than this share of the mesh's surface are dropped (screws, labels).
MIN_PART_SHARE = 0.02
DECIMALS = 4

#: Category names accepted besides cpscene's own (lower case, spaces and dashes as "_").
CATEGORY_ALIASES: dict[str, str] = {
    "nightstand": "side_table",
    "night_stand": "side_table",
    "bedside_table": "side_table",
    "end_table": "side_table",
    "side_table": "side_table",
    "wardrobe": "dresser",
    "chest_of_drawers": "dresser",
    "cabinet": "dresser",
    "bookcase": "shelving_unit",
    "bookshelf": "shelving_unit",
    "shelf": "shelving_unit",
    "shelves": "shelving_unit",
    "couch": "sofa",
    "loveseat": "sofa",
    "tv": "television",
    "tv_stand": "tv_stand",
    "lamp": "floor_lamp",
    "plant": "house_plant",
    "painting": "wall_art",
    "poster": "wall_art",
    "picture": "wall_art",
    "footstool": "ottoman",
    "pouf": "ottoman",
    "refrigerator": "fridge",
    "wc": "toilet",
    "hamper": "laundry_hamper",
    "office_chair": "chair",
    "dining_chair": "chair",
    "barstool": "stool",
    "bar_stool": "stool",
}


def normalise_category(name: str) -> str | None:
    """cpscene category of a category name or alias (None when unknown)."""
    key = re.sub(r"[\s\-]+", "_", name.strip().lower())
    for k in (key, key[:-1] if key.endswith("s") else key):
        if k in CATEGORIES:
            return k
        if k in CATEGORY_ALIASES:
            return CATEGORY_ALIASES[k]
    return None


def category_from_stem(stem: str) -> str | None:
    """The category a file name starts with (``sofa_modern_02`` -> sofa), longest first."""
    parts = [p for p in re.split(r"[\s_\-.]+", stem.lower()) if p]
    for n in range(len(parts), 0, -1):
        for start in range(0, len(parts) - n + 1):
            c = normalise_category("_".join(parts[start:start + n]))
            if c is not None:
                return c
    return None


@dataclass(frozen=True)
class MeshOptions:
    """How meshes are read: ``up`` (auto | y | z), ``units`` (auto | m | cm | mm)."""

    up: str = "auto"
    units: str = "auto"
    palette_k: int = PALETTE_K

    def __post_init__(self) -> None:
        if self.up not in ("auto", "y", "z"):
            raise InputError(f"unknown up axis {self.up!r}; expected auto, y or z", "up")
        if self.units != "auto" and self.units not in UNITS:
            raise InputError(f"unknown unit {self.units!r}; expected auto, {', '.join(UNITS)}", "units")


@dataclass(frozen=True)
class MeasuredPart:
    """One material of a mesh: its name, area (m^2) and colours with their shares."""

    name: str
    area: float
    colours: tuple[Colour, ...]
    #: base_colour | texture | vertex_colour | default
    source: str


@dataclass(frozen=True)
class MeshMeasure:
    width: float
    depth: float
    height: float
    up: str
    unit: str
    parts: tuple[MeasuredPart, ...]
    warnings: tuple[str, ...] = ()


# --------------------------------------------------------------------------- measuring
def _rgb01(values: Any) -> tuple[float, ...]:
    import numpy as np

    a = np.asarray(values, dtype=float).reshape(-1)
    if a.size == 0:
        return (1.0, 1.0, 1.0, 1.0)
    if a.max() > 1.0 + 1e-9:
        a = a / 255.0
    if a.size == 3:
        a = np.append(a, 1.0)
    return tuple(float(x) for x in np.clip(a[:4], 0.0, 1.0))


def _material_colours(material: Any, palette_k: int) -> tuple[tuple[Colour, ...], str] | None:
    """(colours, source) of a trimesh material, None when it defines no colour."""
    from cpscene.style import extract_palette, make_colour
    from cpscene.style.palette import _ordered

    factor = getattr(material, "baseColorFactor", None)
    image = getattr(material, "baseColorTexture", None)
    if factor is None and hasattr(material, "diffuse"):
        factor = material.diffuse
    if image is None:
        image = getattr(material, "image", None)
    f = _rgb01(factor) if factor is not None else (1.0, 1.0, 1.0, 1.0)
    if image is not None:
        import numpy as np

        pal = extract_palette(np.asarray(image.convert("RGBA")), k=palette_k)
        kept = [c for c in pal.colours if c.weight >= MIN_PALETTE_SHARE] or [pal.colours[0]]
        cols = _ordered(make_colour([c.rgb[j] * f[j] for j in range(3)], c.weight) for c in kept)
        return cols.colours, "texture"
    if factor is None:
        return None
    return (make_colour(f[:3]),), "base_colour"


def _vertex_colour(mesh: Any) -> Colour | None:
    import numpy as np

    from cpscene.style import make_colour

    vis = mesh.visual
    if getattr(vis, "kind", None) not in ("face", "vertex"):
        return None
    try:
        fc = np.asarray(vis.face_colors, dtype=float)[:, :3] / 255.0
    except (AttributeError, ValueError):
        return None
    w = np.asarray(mesh.area_faces, dtype=float)
    if w.sum() <= 0:
        return None
    return make_colour((fc * w[:, None]).sum(axis=0) / w.sum())


def _choose_unit(largest: float, units: str) -> str:
    if units != "auto":
        return units
    for limit, name in AUTO_UNIT_LIMITS:
        if largest <= limit:
            return name
    return "mm"


def measure_mesh(path: str | os.PathLike[str], options: MeshOptions | None = None) -> MeshMeasure:
    """Measure one mesh file (raises InputError with the reason when it cannot be read)."""
    import numpy as np
    import trimesh

    opts = options or MeshOptions()
    p = Path(path)
    where = str(p)
    try:
        scene: Any = trimesh.load(str(p), force="scene")
    except Exception as exc:  # trimesh raises many types (ValueError, KeyError, json errors ...)
        raise InputError(f"cannot read the mesh ({type(exc).__name__}: {exc})", where) from exc
    meshes = [g for g in scene.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not meshes:
        raise InputError("the file holds no triangle mesh", where)
    lo = np.min([m.bounds[0] for m in meshes], axis=0)
    hi = np.max([m.bounds[1] for m in meshes], axis=0)
    ext = hi - lo
    if not np.all(np.isfinite(ext)) or float(ext.max()) <= 0:
        raise InputError("the mesh has empty or non-finite bounds", where)
    up = opts.up if opts.up != "auto" else ("y" if p.suffix.lower() in Y_UP_SUFFIXES else "z")
    unit = _choose_unit(float(ext.max()), opts.units)
    s = UNITS[unit]
    if up == "y":
        w, d, h = ext[0] * s, ext[2] * s, ext[1] * s
    else:
        w, d, h = ext[0] * s, ext[1] * s, ext[2] * s
    warnings: list[str] = []
    if max(w, d) > PLAUSIBLE_FOOTPRINT or h > PLAUSIBLE_HEIGHT or max(w, d, h) < PLAUSIBLE_MIN:
        warnings.append(
            f"implausible size {w:.3g} x {d:.3g} x {h:.3g} m (unit {unit}, {up} up): check --units / --up"
        )
    groups: dict[str, dict[str, Any]] = {}
    for i, m in enumerate(meshes):
        mat = getattr(m.visual, "material", None)
        name = str(getattr(mat, "name", "") or "") if mat is not None else ""
        key = name or str(m.metadata.get("name") or f"part{i}")
        g = groups.setdefault(key, {"area": 0.0, "material": mat, "meshes": []})
        g["area"] += float(m.area) * s * s
        g["meshes"].append(m)
    total = sum(g["area"] for g in groups.values()) or 1.0
    parts: list[MeasuredPart] = []
    for key, g in groups.items():
        got = _material_colours(g["material"], opts.palette_k) if g["material"] is not None else None
        if got is None:
            vc = [(c, float(m.area)) for m in g["meshes"] if (c := _vertex_colour(m)) is not None]
            if vc:
                from cpscene.style import make_colour

                tot = sum(a for _, a in vc) or 1.0
                rgb = [sum(c.rgb[j] * a for c, a in vc) / tot for j in range(3)]
                got = ((make_colour(rgb),), "vertex_colour")
        if got is None:
            from cpscene.style import make_colour

            got = ((make_colour((0.8, 0.8, 0.8)),), "default")
            warnings.append(f"part {key!r} defines no colour: measured as light grey")
        parts.append(MeasuredPart(key, g["area"], got[0], got[1]))
    parts.sort(key=lambda q: (-q.area, q.name))
    kept = [q for q in parts if q.area / total >= MIN_PART_SHARE] or parts[:1]
    return MeshMeasure(w, d, h, up, unit, tuple(kept), tuple(warnings))


# --------------------------------------------------------------------------- catalog entries
def _r(x: float, d: int = DECIMALS) -> float:
    v = round(float(x), d)
    return 0.0 if v == 0 else v


def _slug(text: str, keep: str = "") -> str:
    s = re.sub(rf"[^A-Za-z0-9_.\-{re.escape(keep)}]+", "_", text).strip("_")
    return s or "part"


def tone_of_colour(cls: str, colour: Colour) -> str:
    """The tone of the curated finish of ``cls`` nearest to ``colour`` (CIEDE2000)."""
    from cpscene.finishes import load_finishes
    from cpscene.style import ciede2000

    lib = load_finishes().by_class(cls)
    if not lib:
        return ""
    return min(lib, key=lambda f: (ciede2000(f.colour.lab, colour.lab), f.name)).tone


def fine_category(category: str, width: float, depth: float, height: float) -> str:
    """The fine category by the packaged data's size thresholds (``docs/data.md``)."""
    from cpscene.data import load_json
    from cpscene.data.derive import FINE_SPLITS, asset_measure, fine_of

    report = load_json("corpus.json").get("fine_categories", {})
    thresholds = {c: list(v["thresholds"]) for c, v in report.items() if v.get("thresholds")}
    measure = FINE_SPLITS[category][0] if category in FINE_SPLITS else "length"
    return fine_of(category, asset_measure(measure, {"x": width, "y": height, "z": depth}), thresholds)


def finish_json(name: str, cls: str, colour: Colour, source: str, *, weight: float = 1.0) -> dict[str, Any]:
    """A part-specific finish of an imported catalog (``finishes.json`` format, not shared)."""
    return {
        "name": name,
        "cls": cls,
        "tone": tone_of_colour(cls, colour),
        "munsell": "",
        "rgb": [_r(x, 6) for x in colour.rgb],
        "hsv": [_r(x, 6) for x in colour.hsv],
        "lab": [_r(x, 6) for x in colour.lab],
        "shared": False,
        "source": source,
        "weight": _r(weight, 6),
    }


@dataclass(frozen=True)
class Alternatives:
    """Finish alternatives per material name (``*`` for every material): packaged finish names
    or ``#rrggbb`` colours (``--alternatives ALT.csv``: rows ``material,alternative``)."""

    by_material: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def of(self, material: str) -> tuple[str, ...]:
        return tuple(self.by_material.get("*", ())) + tuple(self.by_material.get(material.lower(), ()))


def _csv_rows(path: str | os.PathLike[str], what: str, header: str) -> list[tuple[int, list[str]]]:
    from cpscene.io import read_user_text

    text = read_user_text(path, what)
    rows = []
    for i, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or not any(cells) or cells[0].startswith("#"):
            continue
        if i == 1 and cells[0].lower() == header:
            continue
        if len(cells) < 2 or not cells[1]:
            raise InputError(f"expected two columns ({header},...), got {row!r}", f"{path}:{i}")
        rows.append((i, cells))
    return rows


def load_alternatives(path: str | os.PathLike[str]) -> Alternatives:
    out: dict[str, list[str]] = {}
    for i, cells in _csv_rows(path, "alternatives file", "material"):
        alt = cells[1]
        if not re.fullmatch(r"#[0-9A-Fa-f]{6}", alt):
            from cpscene.finishes import load_finishes

            try:
                load_finishes().get(alt)
            except KeyError:
                raise InputError(f"{alt!r} is neither a #rrggbb colour nor a packaged finish name",
                                 f"{path}:{i}") from None
        out.setdefault(cells[0].lower(), []).append(alt)
    return Alternatives({k: tuple(v) for k, v in out.items()})


def load_category_map(path: str | os.PathLike[str]) -> dict[str, str]:
    """``file,category`` rows (file: relative path, file name or stem; case-insensitive)."""
    out: dict[str, str] = {}
    for i, cells in _csv_rows(path, "category map", "file"):
        cat = normalise_category(cells[1])
        if cat is None:
            raise InputError(f"unknown category {cells[1]!r} (known: {', '.join(CATEGORIES)})", f"{path}:{i}")
        out[cells[0].lower()] = cat
    return out


def _alternative_finish(alt: str, cls: str) -> tuple[str, dict[str, Any] | None]:
    """(finish name, new finish JSON or None) of an alternative for a part of ``cls``."""
    if alt.startswith("#"):
        from cpscene.style import make_colour

        rgb = [int(alt[j:j + 2], 16) / 255.0 for j in (1, 3, 5)]
        name = f"{cls}{alt.lower()}"
        return name, finish_json(name, cls, make_colour(rgb), "alternative")
    return alt, None


def instance_entry(
    instance_id: str,
    category: str,
    measure: MeshMeasure,
    *,
    class_hint: str | None = None,
    alternatives: Alternatives | None = None,
    source: Mapping[str, str] | None = None,
    labels: Mapping[str, Any] | None = None,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(catalog instance JSON, its finishes JSON) of a measured mesh."""
    from cpscene.catalog import part_slot
    from cpscene.data.derive import CATEGORY_DEFAULT_CLASS, DEFAULT_CLASS, slot_class

    default_cls = class_hint or CATEGORY_DEFAULT_CLASS.get(category, DEFAULT_CLASS)
    alts = alternatives or Alternatives()
    parts: list[dict[str, Any]] = []
    finishes: dict[str, dict[str, Any]] = {}
    used: set[str] = set()
    for mp in measure.parts:
        cls = slot_class("", mp.name, default_cls)
        base = _slug(mp.name)
        for j, colour in enumerate(mp.colours):
            part = base if len(mp.colours) == 1 else f"{base}#{j + 1}"
            while part in used:
                part += "_"
            used.add(part)
            fname = f"{instance_id}:{part}"
            finishes[fname] = finish_json(fname, cls, colour, mp.source, weight=colour.weight)
            options = [fname]
            for alt in alts.of(mp.name):
                name, new = _alternative_finish(alt, cls)
                if new is not None:
                    finishes.setdefault(name, new)
                if name not in options:
                    options.append(name)
            parts.append({
                "cls": cls,
                "raw_class": "",
                "material": mp.name,
                "finish": fname,
                "rule": mp.source,
                "slot": part_slot(cls, instance_id, part),
                "options": options,
                "area": _r(mp.area * colour.weight, 6),
            })
    w, d, h = _r(measure.width), _r(measure.depth), _r(measure.height)
    entry: dict[str, Any] = {
        "id": instance_id,
        "category": category,
        "fine_category": fine_category(category, w, d, h),
        "width": w,
        "depth": d,
        "height": h,
        "floor": category not in NON_FLOOR_CATEGORIES,
        "parts": parts,
        "measured": {"up": measure.up, "unit": measure.unit},
    }
    if source:
        entry["source"] = dict(source)
    if labels:
        entry["labels"] = {k: v for k, v in labels.items() if v is not None}
    return entry, list(finishes.values())


def sha256_file(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def catalog_document(
    entries: Iterable[tuple[dict[str, Any], list[dict[str, Any]]]],
    *,
    kind: str,
    skipped: Sequence[Mapping[str, str]] = (),
    warnings: Sequence[Mapping[str, str]] = (),
    options: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The imported catalog file: instances, their finishes, and the import report."""
    instances: list[dict[str, Any]] = []
    finishes: dict[str, dict[str, Any]] = {}
    for inst, fins in entries:
        instances.append(inst)
        for f in fins:
            finishes.setdefault(f["name"], f)
    instances.sort(key=lambda i: i["id"])
    return {
        "format": "cpscene-catalog",
        "version": 1,
        "instances": instances,
        "finishes": sorted(finishes.values(), key=lambda f: f["name"]),
        "import": {
            "kind": kind,
            "imported": len(instances),
            "skipped": list(skipped),
            "warnings": list(warnings),
            "options": dict(options or {}),
        },
    }


# --------------------------------------------------------------------------- folders
def _category_of(rel: Path, mapping: Mapping[str, str]) -> tuple[str | None, str]:
    """(category, how) of a file at ``rel`` (relative to the import root)."""
    for key in (rel.as_posix().lower(), rel.name.lower(), rel.stem.lower()):
        if key in mapping:
            return mapping[key], "map"
    for folder in reversed(rel.parts[:-1]):
        c = normalise_category(folder)
        if c is not None:
            return c, "folder"
    c = category_from_stem(rel.stem)
    return (c, "file name") if c is not None else (None, "")


def mesh_files(root: Path) -> list[Path]:
    return sorted(
        p for p in root.rglob("*")
        if p.is_file() and p.suffix.lower() in MESH_SUFFIXES and not any(x.startswith(".") for x in p.parts)
    )


def load_maps(categories: str | os.PathLike[str] | None, alternatives: str | os.PathLike[str] | None
              ) -> tuple[dict[str, str], Alternatives]:
    """The category map and the finish alternatives of an import (empty when not given)."""
    mapping = load_category_map(categories) if categories is not None else {}
    return mapping, load_alternatives(alternatives) if alternatives is not None else Alternatives()


def measure_or_skip(name: str, path: Path, options: MeshOptions, skipped: list[dict[str, str]],
                    warnings: list[dict[str, str]]) -> MeshMeasure | None:
    """:func:`measure_mesh`, or None with the reason appended to ``skipped``; the measure's
    warnings are appended to ``warnings`` (both under ``name``)."""
    try:
        m = measure_mesh(path, options)
    except InputError as exc:
        skipped.append({"file": name, "reason": str(exc).removeprefix(f"{path}: ")})
        return None
    for w in m.warnings:
        warnings.append({"file": name, "warning": w})
        logger.warning("%s: %s", name, w)
    return m


def import_meshes(
    root: str | os.PathLike[str],
    *,
    categories: str | os.PathLike[str] | None = None,
    alternatives: str | os.PathLike[str] | None = None,
    options: MeshOptions | None = None,
) -> dict[str, Any]:
    """Import every mesh under ``root``; the catalog document (see :func:`catalog_document`)."""
    base = Path(root)
    if not base.is_dir():
        raise InputError("mesh folder not found", str(base))
    opts = options or MeshOptions()
    mapping, alts = load_maps(categories, alternatives)
    files = mesh_files(base)
    if not files:
        raise InputError(f"no mesh files ({', '.join(MESH_SUFFIXES)}) in the folder", str(base))
    entries = []
    skipped: list[dict[str, str]] = []
    warnings: list[dict[str, str]] = []
    for f in files:
        rel = f.relative_to(base)
        cat, how = _category_of(rel, mapping)
        if cat is None:
            skipped.append({"file": rel.as_posix(), "reason": "no category: not in the category map, and "
                            "neither a folder nor the file name names a known category"})
            continue
        m = measure_or_skip(rel.as_posix(), f, opts, skipped, warnings)
        if m is None:
            continue
        iid = _slug(rel.with_suffix("").as_posix(), keep="/")
        entries.append(instance_entry(
            iid, cat, m, alternatives=alts,
            source={"file": rel.as_posix(), "sha256": sha256_file(f), "category_from": how},
        ))
    for s in skipped:
        logger.warning("%s: skipped: %s", s["file"], s["reason"])
    return catalog_document(
        entries, kind="meshes", skipped=skipped, warnings=warnings,
        options={"up": opts.up, "units": opts.units, "palette_k": opts.palette_k, "root": base.name},
    )


__all__ = [
    "CATEGORY_ALIASES",
    "MESH_SUFFIXES",
    "Alternatives",
    "MeasuredPart",
    "MeshMeasure",
    "MeshOptions",
    "catalog_document",
    "category_from_stem",
    "fine_category",
    "finish_json",
    "import_meshes",
    "instance_entry",
    "load_alternatives",
    "load_category_map",
    "load_maps",
    "measure_mesh",
    "measure_or_skip",
    "normalise_category",
    "sha256_file",
    "tone_of_colour",
]
