"""Designer-facing quality of a scene, independent of the objective G.

:func:`evaluate_scene` scores any answer (cpscene's, a baseline's, a hand-made one) from the
scene, the house (labels, polygons, style) and the packaged data: the corpus (through
:mod:`cpscene.rules`), the catalog (footprints, categories), the finish library (colours) and
the CSR spatial groups. It imports nothing of the solver, the models or the preparation.
``docs/evaluation.md`` defines every metric with a worked example.

Per room: ``categories`` (placed fine category -> count), ``variant_conflicts`` (pairs of size
variants of one coarse category that the corpus does not show together), ``over_corpus_max``
(coarse categories counted above the corpus maximum of the room's labels), ``occupation`` and
``occupation_z`` = (g1 - delta) / sigma, ``palette_de00_mean``, ``palette_off_area``,
``target_coverage_de00`` (per target colour), ``same_finish_share`` (room-wide) and
``group_same_finish_share`` (within spatial groups). In ``total``: the counts summed, the
identical same-type pairs, their mean Jaccard, and area-weighted means.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from cpscene.catalog import Catalog, Instance, load_catalog
from cpscene.errors import InputError
from cpscene.finishes import Finishes, load_finishes
from cpscene.rules import Rules, packaged_rules
from cpscene.scene import Scene

#: CIEDE2000 above which a surface counts as off-palette (``palette_off_area``).
OFF_PALETTE_DE00 = 25.0


@dataclass(frozen=True)
class RoomInfo:
    """What the metrics need to know about a room besides its placements."""

    room_id: str
    labels: tuple[str, ...]
    area: float
    #: target colours in CIELAB.
    targets: tuple[tuple[float, float, float], ...] = ()


def _lab_of_rgb(rgb: Sequence[float]) -> tuple[float, float, float]:
    import colour
    import numpy as np

    lab = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(np.asarray(rgb, float)))
    return (float(lab[0]), float(lab[1]), float(lab[2]))


def _de00(a: Sequence[float], b: Sequence[float]) -> float:
    from cpscene.style import ciede2000

    return ciede2000(a, b)


def _rooms_from_house(house: Any, style: Any, palettes: Mapping[str, Any] | None) -> dict[str, RoomInfo]:
    if palettes is None:
        from cpscene.style import target_palettes

        palettes = target_palettes(house, style)
    out = {}
    for r in house.rooms:
        pal: Any = palettes.get(r.id)
        cols = tuple(pal.colours) if hasattr(pal, "colours") else tuple(pal or ())
        out[r.id] = RoomInfo(r.id, tuple(r.labels), float(r.area), tuple(tuple(c.lab) for c in cols))
    return out


def _rooms_from_document(doc: Mapping[str, Any]) -> dict[str, RoomInfo]:
    out = {}
    for i, r in enumerate(doc.get("rooms", [])):
        at = f"$.rooms[{i}]"
        if not isinstance(r, Mapping) or "labels" not in r or "area_m2" not in r:
            raise InputError("a bare scene needs the house (--house HOUSE.json): this room has no labels/area_m2", at)
        targets = tuple(_lab_of_rgb(c["rgb"]) for c in r.get("target_palette", []) if c.get("rgb") is not None)
        out[str(r["room_id"])] = RoomInfo(str(r["room_id"]), tuple(r["labels"]), float(r["area_m2"]), targets)
    return out


def _scene_of(scene: Scene | Mapping[str, Any]) -> tuple[Scene, Mapping[str, Any] | None]:
    if isinstance(scene, Scene):
        return scene, None
    if not isinstance(scene, Mapping):
        raise InputError(f"expected a Scene or a scene JSON object, got {type(scene).__name__}", "$")
    rooms = []
    for r in scene.get("rooms", []):  # the scene.json document lists every slot, theta 0 included
        if isinstance(r, Mapping):
            r = {**r, "placements": [
                {k: p.get(k) for k in ("category", "theta", "instance_id", "finishes")}
                for p in r.get("placements", []) if isinstance(p, Mapping)
            ]}
        rooms.append(r)
    return Scene.from_json_dict({**scene, "rooms": rooms}), scene


def _jaccard(a: Counter[str], b: Counter[str]) -> float:
    sa, sb = set(a), set(b)
    return len(sa & sb) / len(sa | sb) if sa | sb else 1.0


@lru_cache(maxsize=1)
def _occupation() -> dict[str, dict[str, object]]:
    from cpscene.corpus import occupation_stats

    return occupation_stats()


def _occupation_target(labels: Sequence[str]) -> tuple[float, float] | None:
    """(delta, sigma): the means over the labels of the corpus occupation statistics."""
    rows = [_occupation()[lab] for lab in labels if lab in _occupation()]
    if not rows:
        return None
    delta = sum(float(s["delta"]) for s in rows) / len(rows)  # type: ignore[arg-type,misc]
    sigma = sum(float(s["sigma"]) for s in rows) / len(rows)  # type: ignore[arg-type,misc]
    return delta, max(sigma, 1e-6)


def _finish_share(parts_a: Sequence[tuple[str, str]], parts_b: Sequence[tuple[str, str]]) -> tuple[int, int]:
    """(same-finish pairs, pairs) over the part pairs of two objects that share a material class."""
    same = total = 0
    for ca, fa in parts_a:
        for cb, fb in parts_b:
            if ca == cb:
                total += 1
                same += int(fa == fb)
    return same, total


def evaluate_room(
    info: RoomInfo, placements: Mapping[str, tuple[int, str | None, Mapping[str, str]]], *,
    rules: Rules, catalog: Catalog, finishes: Finishes, groups: frozenset[tuple[str, str]],
) -> dict[str, Any]:
    """The metrics of one room; ``placements``: fine category -> (theta, instance id, finishes)."""
    inst: dict[str, Instance | None] = {}
    for c, (_, iid, _) in placements.items():
        try:
            inst[c] = catalog.get(iid) if iid else None
        except KeyError:
            inst[c] = None
    counts = Counter({c: t for c, (t, _, _) in placements.items() if t >= 1})
    coarse_of = {c: (inst[c].category if inst.get(c) is not None else rules.coarse_of(c)) for c in counts}  # type: ignore[union-attr]
    conflicts = [list(p) for p in rules.conflicts(counts)]
    coarse_counts: Counter[str] = Counter()
    for c, n in counts.items():
        coarse_counts[coarse_of[c]] += n
    over = [
        {"category": k, "count": n, "corpus_max": rules.corpus_max(k, info.labels)}
        for k, n in sorted(coarse_counts.items()) if n > rules.corpus_max(k, info.labels)
    ]
    floor = sum(n * i.area for c, n in counts.items() if (i := inst.get(c)) is not None and i.floor)
    occ = floor / info.area if info.area > 0 else 0.0
    target = _occupation_target(info.labels)
    z = (occ - target[0]) / target[1] if target else None

    # surfaces: (area weight, CIELAB) per part of every placed object
    surfaces: list[tuple[float, tuple[float, float, float]]] = []
    parts: dict[str, list[tuple[str, str]]] = {}
    used: dict[str, tuple[float, float, float]] = {}
    for c, n in counts.items():
        i = inst.get(c)
        fin = placements[c][2]
        plist = [(k, f) for k, f in sorted(fin.items())]
        parts[c] = plist
        labs = []
        for _, f in plist:
            try:
                lab = tuple(finishes.get(f).colour.lab)
            except KeyError:
                continue
            labs.append(lab)
            used[f] = lab  # type: ignore[assignment]
        if i is not None and labs:
            surfaces.extend((n * i.area / len(labs), lab) for lab in labs)  # type: ignore[misc]
    de_mean = off = None
    if info.targets and surfaces:
        des = [(w, min(_de00(lab, t) for t in info.targets)) for w, lab in surfaces]
        wsum = sum(w for w, _ in des)
        if wsum > 0:
            de_mean = sum(w * d for w, d in des) / wsum
            off = sum(w for w, d in des if d > OFF_PALETTE_DE00) / wsum
    coverage = [min(_de00(t, u) for u in used.values()) for t in info.targets] if used else []

    same = total = gsame = gtotal = 0
    for a, b in itertools.combinations(sorted(counts), 2):
        s, t = _finish_share(parts[a], parts[b])
        same, total = same + s, total + t
        if tuple(sorted((coarse_of[a], coarse_of[b]))) in groups:
            gsame, gtotal = gsame + s, gtotal + t
    return {
        "labels": list(info.labels),
        "area_m2": info.area,
        "categories": dict(sorted(counts.items())),
        "variant_conflicts": conflicts,
        "over_corpus_max": over,
        "occupation": occ,
        "occupation_z": z,
        "palette_de00_mean": de_mean,
        "palette_off_area": off,
        "target_coverage_de00": coverage,
        "same_finish_share": same / total if total else None,
        "group_same_finish_share": gsame / gtotal if gtotal else None,
        "_weights": {"surface": sum(w for w, _ in surfaces), "pairs": total, "same": same,
                     "group_pairs": gtotal, "group_same": gsame},
    }


def evaluate_scene(
    scene: Scene | Mapping[str, Any], house: Any = None, *, style: Any = None,
    palettes: Mapping[str, Any] | None = None, rules: Rules | None = None,
) -> dict[str, Any]:
    """Quality metrics of ``scene`` (a Scene, a bare scene JSON object or a ``scene.json``
    document of ``cpscene solve``), per room and in ``total``.

    The rooms' labels, areas and target palettes come from ``house`` (a House; palettes from
    ``palettes`` or ``style``, default the house's own) or, without a house, from the
    ``scene.json`` document.
    """
    sc, doc = _scene_of(scene)
    if house is not None:
        if style is None and doc is not None:
            style = (doc.get("house") or {}).get("style")
        infos = _rooms_from_house(house, style, palettes)
    elif doc is not None and doc.get("rooms") and isinstance(doc["rooms"][0], Mapping) and "labels" in doc["rooms"][0]:
        infos = _rooms_from_document(doc)
    else:
        raise InputError("the room labels are unknown: pass the house (--house HOUSE.json) with a bare scene", "$")
    from cpscene.groups import grouped_pairs

    rules = rules or packaged_rules()
    catalog, finishes, groups = load_catalog(), load_finishes(), grouped_pairs()
    rooms: dict[str, dict[str, Any]] = {}
    for rs in sc.rooms:
        info = infos.get(rs.room_id)
        if info is None:
            raise InputError(f"the scene names room {rs.room_id!r}, which the house does not have", "$.rooms")
        pl = {p.category: (p.theta, p.instance_id, p.finishes) for p in rs.placements}
        rooms[rs.room_id] = evaluate_room(info, pl, rules=rules, catalog=catalog, finishes=finishes, groups=groups)

    ids = list(rooms)
    pairs = [(a, b) for a, b in itertools.combinations(ids, 2)
             if set(rooms[a]["labels"]) & set(rooms[b]["labels"])]
    identical = [(a, b) for a, b in pairs if rooms[a]["categories"] == rooms[b]["categories"]]
    jac = [_jaccard(Counter(rooms[a]["categories"]), Counter(rooms[b]["categories"])) for a, b in pairs]
    for rid in ids:
        rooms[rid]["identical_to"] = sorted({b if a == rid else a for a, b in identical if rid in (a, b)})

    fam_same, fam_pairs, fin_same, fin_pairs = _across_rooms(sc)
    zs = [abs(r["occupation_z"]) for r in rooms.values() if r["occupation_z"] is not None]
    cover = [d for r in rooms.values() for d in r["target_coverage_de00"]]
    ws = [r.pop("_weights") for r in rooms.values()]
    total = {
        "rooms": len(rooms),
        "variant_conflicts": sum(1 for r in rooms.values() if r["variant_conflicts"]),
        "over_corpus_max": sum(len(r["over_corpus_max"]) for r in rooms.values()),
        "identical_same_type_pairs": len(identical),
        "same_type_pairs": len(pairs),
        "identical_same_type_share": len(identical) / len(pairs) if pairs else 0.0,
        "same_type_jaccard_mean": sum(jac) / len(jac) if jac else None,
        "identical_pairs": [list(p) for p in identical],
        "occupation_abs_z_mean": sum(zs) / len(zs) if zs else None,
        "palette_de00_mean": _wsum(rooms, ws, "palette_de00_mean", "surface"),
        "palette_off_area": _wsum(rooms, ws, "palette_off_area", "surface"),
        "target_coverage_de00_mean": sum(cover) / len(cover) if cover else None,
        "same_finish_share": _ratio(ws, "same", "pairs"),
        "group_same_finish_share": _ratio(ws, "group_same", "group_pairs"),
        "cross_room_pairs": fam_pairs,
        "cross_room_same_family_share": fam_same / fam_pairs if fam_pairs else None,
        "cross_room_same_finish_share": fin_same / fin_pairs if fin_pairs else None,
    }
    return {"rooms": rooms, "total": total, "off_palette_de00": OFF_PALETTE_DE00, "rules_max_share": rules.max_share}


def _across_rooms(scene: Scene) -> tuple[int, int, int, int]:
    """Over pairs of objects of one category placed in two different rooms: (pairs with the same
    instance family, pairs, part pairs of one material class with the same finish, such part
    pairs). The family is :func:`cpscene.coherence.instance_family` of the instance id (the
    statistic the strength of G4 is derived from)."""
    from cpscene.coherence import instance_family

    placed: dict[str, list[tuple[str, str, list[tuple[str, str]]]]] = {}
    for rs in scene.rooms:
        for p in rs.placements:
            if p.theta >= 1 and p.instance_id:
                placed.setdefault(p.category, []).append((rs.room_id, p.instance_id, sorted(p.finishes.items())))
    fam_same = fam_pairs = fin_same = fin_pairs = 0
    for objs in placed.values():
        for (ra, ia, pa), (rb, ib, pb) in itertools.combinations(objs, 2):
            if ra == rb:
                continue
            fam_pairs += 1
            fam_same += int(instance_family(ia) == instance_family(ib))
            s, t = _finish_share(pa, pb)
            fin_same, fin_pairs = fin_same + s, fin_pairs + t
    return fam_same, fam_pairs, fin_same, fin_pairs


def _wsum(rooms: Mapping[str, Mapping[str, Any]], ws: Sequence[Mapping[str, float]], key: str, weight: str) -> float | None:
    vals = [(w[weight], r[key]) for r, w in zip(rooms.values(), ws, strict=True) if r[key] is not None and w[weight] > 0]
    tw = sum(w for w, _ in vals)
    return sum(w * v for w, v in vals) / tw if tw else None


def _ratio(ws: Sequence[Mapping[str, float]], num: str, den: str) -> float | None:
    d = sum(w[den] for w in ws)
    return sum(w[num] for w in ws) / d if d else None


__all__ = ["OFF_PALETTE_DE00", "RoomInfo", "evaluate_room", "evaluate_scene"]
