"""Pure derivation of the packaged data from the procthor wheel's JSON (no I/O here).

``derive(sources)`` takes the parsed ``procthor/databases/*.json`` files and returns the
JSON-ready objects of ``corpus.json``, ``catalog.json``, ``finishes.json``,
``annotations.json`` and ``thor.json`` (``derive_thor.py``). Every rule is documented in ``docs/data.md``.
"""

from __future__ import annotations

import re
import statistics
from collections import Counter, defaultdict
from typing import Any

from cpscene.data.derive_fixtures import derive_fixtures
from cpscene.data.derive_thor import derive_thor
from cpscene.data.finish_table import FINISH_LIBRARY, finish_for, munsell_to_colour
from cpscene.errors import DataError
from cpscene.vocab import CATEGORIES, NON_FLOOR_CATEGORIES

#: THOR objectType -> cpscene category.
TYPE_TO_CATEGORY: dict[str, str] = {
    "Bed": "bed",
    "SideTable": "side_table",
    "Dresser": "dresser",
    "Desk": "desk",
    "Chair": "chair",
    "ArmChair": "armchair",
    "Sofa": "sofa",
    "CoffeeTable": "coffee_table",
    "TVStand": "tv_stand",
    "DiningTable": "dining_table",
    "FloorLamp": "floor_lamp",
    "ShelvingUnit": "shelving_unit",
    "Stool": "stool",
    "Ottoman": "ottoman",
    "Footstool": "ottoman",
    "Fridge": "fridge",
    "Toilet": "toilet",
    "LaundryHamper": "laundry_hamper",
    "HousePlant": "house_plant",
    "Television": "television",
    "Painting": "wall_art",
    "Poster": "wall_art",
}

#: THOR objectType -> fixture token (presence/count context, never an object).
TYPE_TO_FIXTURE: dict[str, str] = {
    "CounterTop": "counter",
    "Sink": "sink",
    "SinkBasin": "sink",
    "Bathtub": "bathtub",
    "BathtubBasin": "bathtub",
    "ShowerDoor": "shower",
    "ShowerGlass": "shower",
    "ShowerCurtain": "shower",
    "ShowerHead": "shower",
}

#: Categories kept even when not floor-standing (they hang on walls or stand on furniture).
OFF_FLOOR_OK: frozenset[str] = frozenset(NON_FLOOR_CATEGORIES | {"house_plant"})

ITHOR_GROUPS: tuple[tuple[str, str, int], ...] = (
    ("kitchens", "kitchen", 0),
    ("living_rooms", "living_room", 200),
    ("bedrooms", "bedroom", 300),
    ("bathrooms", "bathroom", 400),
)

#: RoboTHOR anchor category -> weak label.
ANCHORS: dict[str, str] = {
    "bed": "bedroom",
    "sofa": "living_room",
    "coffee_table": "living_room",
    "tv_stand": "living_room",
    "dining_table": "dining_room",
    "desk": "study",
}

FLOOR_TOLERANCE = 0.10  #: m above the floor top that still counts as floor-standing
AREA_MARGIN = 0.25  #: m added around the object extent when clamping the iTHOR floor box
CHAIR_CONTEXT_GAP = 0.30  #: m, edge-to-edge gap to a desk / dining table for chair context
DECIMALS = 4  #: decimals of geometric values in the packaged JSON
COLOUR_DECIMALS = 6

#: Fine-category splits: category -> (measure, [(lo, hi) search window per threshold], names).
#: A threshold is the midpoint of the largest gap between sorted asset measures inside the
#: window; a split is only made when that gap is at least MIN_GAP.
FINE_SPLITS: dict[str, tuple[str, tuple[tuple[float, float], ...], tuple[str, ...]]] = {
    "bed": ("width", ((1.2, 1.35),), ("bed_single", "bed_double")),
    "sofa": ("length", ((1.9, 2.6),), ("sofa_2seat", "sofa_3seat")),
    "dining_table": (
        "length",
        ((1.0, 1.4), (1.5, 1.9)),
        ("dining_table_small", "dining_table_medium", "dining_table_large"),
    ),
    "desk": ("length", ((1.1, 1.3),), ("desk_compact", "desk_large")),
    "dresser": ("height", ((0.9, 1.2),), ("dresser_low", "dresser_tall")),
    "shelving_unit": ("height", ((1.2, 2.1),), ("shelving_unit_low", "shelving_unit_tall")),
}
MIN_GAP = 0.04  #: m; smaller largest gaps are not a natural split
#: The windows are plausibility windows (e.g. single/double bed frames 1.2-1.35 m); see docs.

# ---------------------------------------------------------------- material classes

_GENERIC = {"Wood": "wood", "Fabric": "fabric", "Metal": "metal", "Glass": "glass", "Plastic": "plastic"}

#: Keyword -> generic class, for type-specific and Wall/Paper/Wax/Grunge slots (first hit wins).
CLASS_KEYWORDS: tuple[tuple[str, str], ...] = (
    ("leather", "leather"),
    ("marble", "stone"),
    ("granite", "stone"),
    ("stone", "stone"),
    ("brick", "stone"),
    ("concrete", "stone"),
    ("countertop", "stone"),
    ("tile", "ceramic"),
    ("ceramic", "ceramic"),
    ("porcelain", "ceramic"),
    ("drywall", "ceramic"),
    ("plaster", "ceramic"),
    ("fabric", "fabric"),
    ("cloth", "fabric"),
    ("cushion", "fabric"),
    ("blanket", "fabric"),
    ("pillow", "fabric"),
    ("upholster", "fabric"),
    ("linen", "fabric"),
    ("sheet", "fabric"),
    ("mattress", "fabric"),
    ("carpet", "fabric"),
    ("rug", "fabric"),
    ("wicker", "organic"),
    ("rattan", "organic"),
    ("wood", "wood"),
    ("oak", "wood"),
    ("glass", "glass"),
    ("mirror", "glass"),
    ("metal", "metal"),
    ("steel", "metal"),
    ("chrome", "metal"),
    ("brass", "metal"),
    ("iron", "metal"),
    ("alumin", "metal"),
    ("copper", "metal"),
    ("gold", "metal"),
    ("silver", "metal"),
    ("plastic", "plastic"),
    ("rubber", "plastic"),
    ("leaf", "organic"),
    ("leaves", "organic"),
    ("plant", "organic"),
    ("soil", "organic"),
    ("dirt", "organic"),
    ("bark", "organic"),
    ("stem", "organic"),
)

#: Default class of a slot with no keyword, by cpscene category (catalog) ...
CATEGORY_DEFAULT_CLASS: dict[str, str] = {
    "bed": "fabric",
    "sofa": "fabric",
    "armchair": "fabric",
    "ottoman": "fabric",
    "laundry_hamper": "fabric",
    "fridge": "metal",
    "floor_lamp": "metal",
    "house_plant": "organic",
    "television": "plastic",
    "toilet": "ceramic",
}
DEFAULT_CLASS = "wood"  #: every other furniture category

#: ... and by raw THOR class (material database names outside any catalog slot).
RAW_DEFAULT_CLASS: dict[str, str] = {
    "Wall": "stone",
    "Sofa": "fabric",
    "ArmChair": "fabric",
    "Bed": "fabric",
    "Pillow": "fabric",
    "Fridge": "metal",
    "FloorLamp": "metal",
    "HousePlant": "organic",
    "Apple": "organic",
    "Bread": "organic",
    "Lettuce": "organic",
    "Potato": "organic",
    "PotatoCooked": "organic",
    "PotatoSliced": "organic",
    "Paper": "organic",
    "Chair": "wood",
    "CoffeeTable": "wood",
    "Desk": "wood",
    "DiningTable": "wood",
    "Dresser": "wood",
    "ShelvingUnit": "wood",
    "SideTable": "wood",
    "OfficeChair": "plastic",
}
RAW_FALLBACK_CLASS = "plastic"  #: small objects, appliances, Wax, Grunge, ...


def keyword_class(name: str) -> str | None:
    low = name.lower()
    for word, cls in CLASS_KEYWORDS:
        if word in low:
            return cls
    return None


def slot_class(raw_class: str, name: str, default: str) -> str:
    """Generic material class of a part slot ``[raw_class, name]``."""
    if raw_class in _GENERIC:
        cls = _GENERIC[raw_class]
        if cls == "fabric" and "leather" in name.lower():
            return "leather"
        return cls
    if raw_class == "Wall":
        kw = keyword_class(name)
        return kw if kw in ("stone", "ceramic") else "stone"
    return keyword_class(name) or default


# ---------------------------------------------------------------- geometry helpers


def _r(x: float, d: int = DECIMALS) -> float:
    v = round(float(x), d)
    return 0.0 if v == 0 else v


def _box(o: dict[str, Any]) -> tuple[float, float, float, float, float, float] | None:
    """(xmin, xmax, ymin, ymax, zmin, zmax) of an object's AABB, None if degenerate/missing."""
    bb = o.get("axisAlignedBoundingBox") or {}
    c, s = bb.get("center"), bb.get("size")
    if not c or not s:
        return None
    if s["x"] <= 0 and s["z"] <= 0:
        return None
    return (
        c["x"] - s["x"] / 2,
        c["x"] + s["x"] / 2,
        c["y"] - s["y"] / 2,
        c["y"] + s["y"] / 2,
        c["z"] - s["z"] / 2,
        c["z"] + s["z"] / 2,
    )


def _gap(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    dx = max(0.0, max(a[0], b[0]) - min(a[1], b[1]))
    dz = max(0.0, max(a[4], b[4]) - min(a[5], b[5]))
    return float((dx * dx + dz * dz) ** 0.5)


def largest_gap_threshold(values: list[float], lo: float, hi: float) -> tuple[float, float] | None:
    """Midpoint and size of the largest gap between consecutive sorted values in [lo, hi].

    The values just outside the window bound the first and last gap. None when fewer than two
    values fall in or around the window.
    """
    vs = sorted(values)
    best: tuple[float, float] | None = None
    for a, b in zip(vs, vs[1:], strict=False):
        if b < lo or a > hi or b == a:
            continue
        if not (lo <= (a + b) / 2 <= hi):
            continue
        if best is None or b - a > best[1]:
            best = ((a + b) / 2, b - a)
    return best


def asset_measure(measure: str, bbox: dict[str, float]) -> float:
    x, y, z = bbox["x"], bbox["y"], bbox["z"]
    if measure == "width":
        return min(x, z)
    if measure == "length":
        return max(x, z)
    return y


def fine_of(category: str, value: float | None, thresholds: dict[str, list[float]]) -> str:
    """Fine category from a measure and the category's thresholds (category itself if none)."""
    if category not in thresholds or value is None or category not in FINE_SPLITS:
        return category
    names = FINE_SPLITS[category][2]
    ts = thresholds[category]
    for t, name in zip(ts, names, strict=False):
        if value < t:
            return name
    return names[len(ts)]


# ---------------------------------------------------------------- the derivation


def _require(obj: Any, kind: type, what: str) -> Any:
    if not isinstance(obj, kind):
        raise DataError(f"{what}: expected a JSON {kind.__name__}, got {type(obj).__name__}")
    return obj


def derive(sources: dict[str, Any]) -> dict[str, Any]:
    """Derive {file name: JSON object} from the parsed wheel files.

    ``sources`` maps the wheel file names (``ai2thor-object-metadata.json``,
    ``asset-database.json``, ``material-database.json``, ``placement-annotations.json``) to
    their parsed JSON.
    """
    meta = _require(sources["ai2thor-object-metadata.json"], dict, "ai2thor-object-metadata.json")
    assets_by_type = _require(sources["asset-database.json"], dict, "asset-database.json")
    materials_db = _require(sources["material-database.json"], dict, "material-database.json")
    placement = _require(sources["placement-annotations.json"], dict, "placement-annotations.json")
    for key in ("robothor", *(g for g, _, _ in ITHOR_GROUPS)):
        if not isinstance(meta.get(key), list):
            raise DataError(f"ai2thor-object-metadata.json: missing scene list {key!r}")

    assets: dict[str, dict[str, Any]] = {}
    for t, lst in assets_by_type.items():
        for a in _require(lst, list, f"asset-database.json: {t}"):
            assets[a["assetId"]] = a

    thresholds, fine_report = _fine_thresholds(assets_by_type)
    finishes, material_map, coverage = _finishes(materials_db, assets_by_type)
    catalog = _catalog(assets_by_type, thresholds, material_map)
    corpus = _corpus(meta, assets, thresholds, catalog)
    fine_report_counts(fine_report, corpus, catalog)
    corpus["fine_categories"] = fine_report
    finishes_json = {"finishes": finishes, "material_map": material_map, "coverage": coverage}
    annotations = _annotations(placement)
    thor = derive_thor(sources, material_map, tuple(g for g, _, _ in ITHOR_GROUPS), TYPE_TO_CATEGORY)
    thor["fixtures"] = derive_fixtures(sources, corpus, _scene_names(meta, assets))
    return {
        "corpus.json": corpus,
        "catalog.json": catalog,
        "finishes.json": finishes_json,
        "annotations.json": annotations,
        "thor.json": thor,
    }


def _fine_thresholds(assets_by_type: dict[str, Any]) -> tuple[dict[str, list[float]], dict[str, Any]]:
    thresholds: dict[str, list[float]] = {}
    report: dict[str, Any] = {}
    for cat, (measure, windows, names) in FINE_SPLITS.items():
        values = [
            asset_measure(measure, a["boundingBox"])
            for t, lst in assets_by_type.items()
            if TYPE_TO_CATEGORY.get(t) == cat
            for a in lst
            if a.get("boundingBox")
        ]
        ts: list[float] = []
        gaps: list[list[float]] = []
        for lo, hi in windows:
            hit = largest_gap_threshold(values, lo, hi)
            if hit is None or hit[1] < MIN_GAP:
                ts = []
                break
            ts.append(_r(hit[0], 3))
            gaps.append([_r(hit[0] - hit[1] / 2, 3), _r(hit[0] + hit[1] / 2, 3)])
        entry: dict[str, Any] = {
            "measure": measure,
            "windows": [list(w) for w in windows],
            "assets_measured": len(values),
        }
        if ts:
            thresholds[cat] = ts
            entry.update({"thresholds": ts, "gaps": gaps, "names": list(names)})
        else:
            entry.update({"thresholds": [], "names": [cat], "note": "no gap >= MIN_GAP in the window"})
        report[cat] = entry
    report["chair"] = {
        "measure": "context",
        "rule": f"within {CHAIR_CONTEXT_GAP} m (edge-to-edge AABB gap) of a desk -> desk_chair, "
        "of a dining table -> dining_chair (nearer wins); else chair",
        "names": ["desk_chair", "dining_chair", "chair"],
    }
    return thresholds, report


def fine_report_counts(report: dict[str, Any], corpus: dict[str, Any], catalog: dict[str, Any]) -> None:
    for cat, entry in report.items():
        entry["catalog_counts"] = dict(
            sorted(Counter(i["fine_category"] for i in catalog["instances"] if i["category"] == cat).items())
        )
        entry["corpus_counts"] = dict(
            sorted(
                Counter(
                    o["fine_category"]
                    for d in corpus["documents"]
                    for o in d["objects"]
                    if o["category"] == cat
                ).items()
            )
        )


def _finishes(
    materials_db: dict[str, Any], assets_by_type: dict[str, Any]
) -> tuple[list[dict[str, Any]], dict[str, Any], dict[str, Any]]:
    finishes = []
    for cls, table in FINISH_LIBRARY.items():
        for name, tone, munsell in table:
            col = munsell_to_colour(munsell)
            finishes.append(
                {
                    "name": name,
                    "cls": cls,
                    "tone": tone,
                    "munsell": munsell,
                    **{k: [_r(v, COLOUR_DECIMALS) for v in vals] for k, vals in col.items()},
                }
            )
    names: dict[str, str] = {}  # THOR name -> raw class (material DB first)
    for raw, lst in materials_db.items():
        for n in _require(lst, list, f"material-database.json: {raw}"):
            names.setdefault(n, raw)
    in_db = len(names)
    extra = []
    for lst in assets_by_type.values():
        for a in lst:
            for raw, n in a.get("materials") or []:
                if n not in names:
                    names[n] = raw
                    extra.append(n)
    material_map: dict[str, Any] = {}
    for n in sorted(names):
        raw = names[n]
        cls = slot_class(raw, n, RAW_DEFAULT_CLASS.get(raw, RAW_FALLBACK_CLASS))
        finish, rule = finish_for(n, cls)
        material_map[n] = {"cls": cls, "finish": finish, "rule": rule, "raw_class": raw}
    by_kw = sum(1 for v in material_map.values() if v["rule"] != "default")
    coverage = {
        "names": len(material_map),
        "in_material_database": in_db,
        "only_in_asset_parts": sorted(extra),
        "keyword": by_kw,
        "default": len(material_map) - by_kw,
        "keyword_share": _r(by_kw / max(1, len(material_map)), 4),
    }
    return finishes, material_map, coverage


def _catalog(
    assets_by_type: dict[str, Any], thresholds: dict[str, list[float]], material_map: dict[str, Any]
) -> dict[str, Any]:
    instances = []
    skipped: list[str] = []
    for t in sorted(assets_by_type):
        cat = TYPE_TO_CATEGORY.get(t)
        if cat is None:
            continue
        for a in sorted(assets_by_type[t], key=lambda a: a["assetId"]):
            bb = a.get("boundingBox") or {}
            w, h, d = (float(bb.get(k, 0.0)) for k in ("x", "y", "z"))
            if round(w, DECIMALS) <= 0 or round(d, DECIMALS) <= 0 or round(h, DECIMALS) <= 0:
                skipped.append(a["assetId"])
                continue
            default_cls = CATEGORY_DEFAULT_CLASS.get(cat, DEFAULT_CLASS)
            parts = []
            for raw, n in a.get("materials") or []:
                cls = slot_class(raw, n, default_cls)
                finish, rule = finish_for(n, cls)
                parts.append({"cls": cls, "raw_class": raw, "material": n, "finish": finish, "rule": rule})
            if not parts:
                parts.append(
                    {
                        "cls": default_cls,
                        "raw_class": "",
                        "material": "",
                        "finish": FINISH_LIBRARY[default_cls][0][0],
                        "rule": "default-slot",
                    }
                )
            measure = FINE_SPLITS[cat][0] if cat in FINE_SPLITS else "length"
            instances.append(
                {
                    "id": a["assetId"],
                    "thor_type": t,
                    "category": cat,
                    "fine_category": fine_of(cat, asset_measure(measure, bb), thresholds),
                    "width": _r(w),
                    "depth": _r(d),
                    "height": _r(h),
                    "floor": cat not in NON_FLOOR_CATEGORIES,
                    "parts": parts,
                }
            )
    missing = [c for c in CATEGORIES if not any(i["category"] == c for i in instances)]
    if missing:
        raise DataError(f"asset-database.json: no usable asset for categories {missing}")
    return {"instances": instances, "skipped_zero_size": skipped}


def _scene_names(meta: dict[str, Any], assets: dict[str, dict[str, Any]]) -> dict[tuple[str, int], str]:
    names: dict[tuple[str, int], str] = {}
    for group in ("kitchens", "living_rooms", "bedrooms", "bathrooms", "robothor"):
        for i, scene in enumerate(meta[group]):
            votes: Counter[str] = Counter()
            for o in scene:
                a = assets.get(o.get("assetId") or "")
                if a:
                    votes.update(set(a.get("scenes") or []))
            if not votes:
                raise DataError(f"ai2thor-object-metadata.json: {group}[{i}] cannot be named (no asset votes)")
            names[(group, i)] = votes.most_common(1)[0][0]
    values = list(names.values())
    dup = [n for n, c in Counter(values).items() if c > 1]
    if dup:
        raise DataError(f"ai2thor-object-metadata.json: scene names recovered more than once: {dup[:5]}")
    for (group, _), n in names.items():
        ok = n.startswith("FloorPlan_") if group == "robothor" else re.fullmatch(r"FloorPlan\d+", n)
        if not ok:
            raise DataError(f"ai2thor-object-metadata.json: scene of {group!r} named {n!r}")
    return names


def _scene_sort_key(name: str) -> tuple[int, str, int, int]:
    m = re.fullmatch(r"FloorPlan(\d+)", name)
    if m:
        return (0, "", int(m.group(1)), 0)
    m = re.fullmatch(r"FloorPlan_(Train|Val|Test)(\d+)_(\d+)", name)
    if m:
        return (1, {"Train": "0", "Val": "1", "Test": "2"}[m.group(1)], int(m.group(2)), int(m.group(3)))
    return (2, name, 0, 0)


def _corpus(
    meta: dict[str, Any],
    assets: dict[str, dict[str, Any]],
    thresholds: dict[str, list[float]],
    catalog: dict[str, Any],
) -> dict[str, Any]:
    names = _scene_names(meta, assets)
    cat_parts = {i["id"]: i["parts"] for i in catalog["instances"]}

    # RoboTHOR ObjectNav targets: types present exactly once in every RoboTHOR scene.
    robo = meta["robothor"]
    per_scene = [Counter(o["objectType"] for o in sc) for sc in robo]
    targets = sorted(t for t in set().union(*per_scene) if all(c.get(t, 0) == 1 for c in per_scene))
    target_cats = sorted({TYPE_TO_CATEGORY[t] for t in targets if t in TYPE_TO_CATEGORY})

    # RoboTHOR arena: per-layout median of the per-scene object extent.
    extents: dict[str, list[float]] = defaultdict(list)
    for i, sc in enumerate(robo):
        bxs = [b for b in (_box(o) for o in sc) if b]
        area = (max(b[1] for b in bxs) - min(b[0] for b in bxs)) * (
            max(b[5] for b in bxs) - min(b[4] for b in bxs)
        )
        extents[_layout(names[("robothor", i)])].append(area)
    arena = {k: statistics.median(v) for k, v in extents.items()}

    docs = []
    dropped: Counter[str] = Counter()
    for group, label, _ in (*ITHOR_GROUPS, ("robothor", "", 0)):
        for i, sc in enumerate(meta[group]):
            name = names[(group, i)]
            ithor = group != "robothor"
            floor_top = 0.0
            area = 0.0
            if ithor:
                floors = [o for o in sc if o["objectType"] == "Floor"]
                if len(floors) != 1:
                    raise DataError(f"ai2thor-object-metadata.json: {name} has {len(floors)} Floor objects")
                fb = _box(floors[0])
                assert fb is not None
                floor_top = fb[3]
                others = [b for b in (_box(o) for o in sc if o["objectType"] != "Floor") if b]
                x0 = max(fb[0], min(b[0] for b in others) - AREA_MARGIN)
                x1 = min(fb[1], max(b[1] for b in others) + AREA_MARGIN)
                z0 = max(fb[4], min(b[4] for b in others) - AREA_MARGIN)
                z1 = min(fb[5], max(b[5] for b in others) + AREA_MARGIN)
                area = max(0.0, x1 - x0) * max(0.0, z1 - z0)
            else:
                area = arena[_layout(name)]
            fixtures: Counter[str] = Counter()
            fixture_types: dict[str, Counter[str]] = defaultdict(Counter)
            objs: list[dict[str, Any]] = []
            boxes: list[tuple[float, float, float, float, float, float]] = []
            for o in sc:
                t = o["objectType"]
                if t in TYPE_TO_FIXTURE:
                    fixture_types[TYPE_TO_FIXTURE[t]][t] += 1
                    continue
                cat = TYPE_TO_CATEGORY.get(t)
                if cat is None:
                    continue
                if not ithor and cat in target_cats:
                    dropped["objectnav_target:" + cat] += 1
                    continue
                b = _box(o)
                if b is None:
                    dropped["zero_size:" + cat] += 1
                    continue
                on_floor = b[2] <= floor_top + FLOOR_TOLERANCE and cat not in NON_FLOOR_CATEGORIES
                if not on_floor and cat not in OFF_FLOOR_OK:
                    dropped["off_floor:" + cat] += 1
                    continue
                aid = o.get("assetId") or ""
                a = assets.get(aid)
                if a and a.get("boundingBox"):
                    bb = a["boundingBox"]
                    fp = (bb["x"], bb["z"])
                else:
                    aid = aid if a else ""
                    bb = {"x": b[1] - b[0], "y": b[3] - b[2], "z": b[5] - b[4]}
                    fp = (bb["x"], bb["z"])
                measure = FINE_SPLITS[cat][0] if cat in FINE_SPLITS else "length"
                parts = cat_parts.get(aid, [])
                objs.append(
                    {
                        "category": cat,
                        "fine_category": fine_of(cat, asset_measure(measure, bb), thresholds),
                        "asset_id": aid,
                        "thor_type": t,
                        "footprint": [_r(fp[0]), _r(fp[1])],
                        "position": [_r(o["position"]["x"]), _r(o["position"]["z"])],
                        "yaw": _r(o["rotation"]["y"] % 360.0, 2),
                        "floor": bool(on_floor),
                        "materials": [[p["cls"], p["material"]] for p in parts if p["material"]],
                    }
                )
                boxes.append(b)
            _chair_context(objs, boxes)
            for tok, c in fixture_types.items():
                if tok == "shower":
                    fixtures[tok] = 1
                elif tok == "counter":
                    fixtures[tok] = sum(c.values())
                else:
                    fixtures[tok] = max(c.values())
            if ithor:
                labels = [label]
            else:
                present = {o["category"] for o in objs}
                labels = sorted({lab for cat, lab in ANCHORS.items() if cat in present})
            doc: dict[str, Any] = {
                "id": name,
                "source": "ithor" if ithor else "robothor",
                "labels": labels,
                "weak": not ithor,
                "area": _r(area),
                "fixtures": dict(sorted(fixtures.items())),
                "objects": objs,
            }
            if not ithor:
                doc["layout"] = _layout(name)
            docs.append(doc)
    docs.sort(key=lambda d: _scene_sort_key(d["id"]))
    return {
        "source": {
            "package": "procthor==0.0.1.dev2",
            "file": "procthor/databases/ai2thor-object-metadata.json",
            "licence": "Apache-2.0, (c) 2022 Allen Institute for AI; modified by cpscene",
        },
        "rules": {
            "floor_tolerance": FLOOR_TOLERANCE,
            "area_margin": AREA_MARGIN,
            "chair_context_gap": CHAIR_CONTEXT_GAP,
            "anchors": ANCHORS,
            "type_to_category": TYPE_TO_CATEGORY,
            "type_to_fixture": TYPE_TO_FIXTURE,
        },
        "stopwords": {
            "everywhere": ["garbage_can"],
            "robothor_objectnav_types": targets,
            "robothor_removed_categories": target_cats,
        },
        "dropped": dict(sorted(dropped.items())),
        "robothor_arena": {k: _r(v) for k, v in sorted(arena.items())},
        "documents": docs,
    }


def _layout(name: str) -> str:
    m = re.fullmatch(r"FloorPlan_((?:Train|Val|Test)\d+)_\d+", name)
    return m.group(1) if m else name


def _chair_context(objs: list[dict[str, Any]], boxes: list[tuple[float, float, float, float, float, float]]) -> None:
    tables = [(i, o["category"]) for i, o in enumerate(objs) if o["category"] in ("desk", "dining_table")]
    for i, o in enumerate(objs):
        if o["category"] != "chair":
            continue
        best: tuple[float, str] | None = None
        for j, cat in tables:
            g = _gap(boxes[i], boxes[j])
            if g <= CHAIR_CONTEXT_GAP and (best is None or g < best[0]):
                best = (g, cat)
        if best is not None:
            o["fine_category"] = "desk_chair" if best[1] == "desk" else "dining_chair"


_ROOM_KEYS = (
    ("inKitchens", "kitchen"),
    ("inLivingRooms", "living_room"),
    ("inBedrooms", "bedroom"),
    ("inBathrooms", "bathroom"),
)


def _annotations(placement: dict[str, Any]) -> dict[str, Any]:
    for key, _ in _ROOM_KEYS:
        _require(placement.get(key), dict, f"placement-annotations.json: {key}")
    cats: dict[str, Any] = {}
    for cat in CATEGORIES:
        types = sorted(t for t, c in TYPE_TO_CATEGORY.items() if c == cat and t in placement["inKitchens"])
        per_type = {}
        for t in types:
            entry = {room: int(placement[key].get(t) or 0) for key, room in _ROOM_KEYS}
            entry["onFloor"] = bool(placement.get("onFloor", {}).get(t))
            entry["multiplePerRoom"] = bool(placement.get("multiplePerRoom", {}).get(t))
            per_type[t] = entry
        cats[cat] = {
            "types": types,
            "rooms": {room: max((per_type[t][room] for t in types), default=0) for _, room in _ROOM_KEYS},
            "onFloor": any(per_type[t]["onFloor"] for t in types),
            "multiplePerRoom": any(per_type[t]["multiplePerRoom"] for t in types),
            "per_type": per_type,
        }
    return {
        "source": "procthor/databases/placement-annotations.json",
        "scale": "0 = never, 1 = possible, 2 = typical (ProcTHOR placement prior)",
        "categories": cats,
    }


__all__ = [
    "ANCHORS",
    "FINE_SPLITS",
    "TYPE_TO_CATEGORY",
    "TYPE_TO_FIXTURE",
    "asset_measure",
    "derive",
    "fine_of",
    "keyword_class",
    "largest_gap_threshold",
    "slot_class",
]
