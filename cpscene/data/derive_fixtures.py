"""Pure derivation of ``thor.json`` ``fixtures``: the built-in fixtures (counter, sink, shower,
bathtub) as the layout stage places them (``cpscene.layout.fixtures``, docs/arrangement.md).

- ``assets``: the fixture assets of ``asset-database.json`` with their bounding boxes (m):
  ``counter``: the straight ``Countertop_I_*`` runs (the L, C and island shapes are not wall runs);
  ``sink``: every ``Sink``, ``basin`` when it is lower than ``BASIN_HEIGHT`` (it sits in a counter),
  else a free-standing pedestal; ``shower_head`` / ``shower_curtain``: the ``ShowerHead`` /
  ``ShowerCurtain`` assets. There is no bathtub and no shower-stall asset.
- ``corpus``: per iTHOR kitchen and bathroom (``ai2thor-object-metadata.json``), per fixture the
  rooms that hold it, its objects, the medians of their footprint (long and short side of the
  axis-aligned box, m), of their top above the floor and of the distance of their nearest side to
  the room's extent (the box of every object but the floor, clamped to the floor's box), and the
  share within ``WALL_GAP`` of it, and the smallest object's footprint; for sinks the share whose centre lies on a counter
  (``in_counter``) and the share standing on the floor (``pedestal``); for stoves the share on a
  counter; the rooms with a shower over the bathtub (a shower head or curtain within ``NEAR`` of
  the bathtub's box) and with a separate stall (a shower door or glass and no bathtub); the
  empty-assetId share of every fixture type (the corpus fixtures are parts of the room's mesh); the
  area of the smallest room with a bathtub and the share of the rooms at least that large with one.
- ``occupation``: per room type the mean share of the room area under the fixtures' footprints
  (counters, bathtubs and the sinks not on a counter), and the corpus's occupation measure
  (furniture, fridge and toilet, the ``F`` variant of ``corpus.json``), to show what the corpus's
  delta leaves out.
"""

from __future__ import annotations

import statistics
from collections import Counter, defaultdict
from typing import Any

from cpscene.errors import DataError

#: a sink lower than this (m) is a basin that sits in a counter; a taller one stands on the floor.
BASIN_HEIGHT = 0.5
#: a side within this distance (m) of the room's extent counts as against the wall.
WALL_GAP = 0.15
#: a shower head or curtain within this distance (m) of a bathtub's box is a shower over the tub.
NEAR = 0.3
#: THOR object type -> fixture name measured here.
MEASURED: dict[str, str] = {
    "CounterTop": "counter",
    "Sink": "sink",
    "Bathtub": "bathtub",
    "ShowerDoor": "shower_door",
    "ShowerGlass": "shower_glass",
    "ShowerHead": "shower_head",
    "ShowerCurtain": "shower_curtain",
    "StoveBurner": "stove",
    "Fridge": "fridge",
    "Toilet": "toilet",
}
GROUPS: tuple[tuple[str, str], ...] = (("kitchens", "kitchen"), ("bathrooms", "bathroom"))


def _r(x: float) -> float:
    return round(float(x), 3)


def _bb(a: dict[str, Any]) -> dict[str, float]:
    bb = a["boundingBox"]
    return {"width": _r(bb["x"]), "depth": _r(bb["z"]), "height": _r(bb["y"])}


def _assets(assets_by_type: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    def of(t: str) -> list[dict[str, Any]]:
        lst = assets_by_type.get(t)
        if not isinstance(lst, list) or not lst:
            raise DataError(f"asset-database.json: no {t} assets")
        return sorted(lst, key=lambda a: a["assetId"])

    counters = [{"assetId": a["assetId"], **_bb(a)} for a in of("CounterTop") if a["assetId"].startswith("Countertop_I_")]
    sinks = [{"assetId": a["assetId"], **_bb(a), "basin": a["boundingBox"]["y"] < BASIN_HEIGHT,
              "scenes": list(a.get("scenes") or [])} for a in of("Sink")]
    return {
        "counter": sorted(counters, key=lambda a: (a["width"], a["assetId"])),
        "sink": sinks,
        "shower_head": [{"assetId": a["assetId"], **_bb(a)} for a in of("ShowerHead")],
        "shower_curtain": [{"assetId": a["assetId"], **_bb(a)} for a in of("ShowerCurtain")],
    }


def _med(v: list[float]) -> float:
    return _r(statistics.median(v)) if v else 0.0


def _inside(pt: tuple[float, float], b: tuple[float, ...]) -> bool:
    return b[0] <= pt[0] <= b[1] and b[4] <= pt[1] <= b[5]


def _corpus(meta: dict[str, Any], corpus_docs: dict[str, dict[str, Any]], names: dict[tuple[str, int], str]
            ) -> tuple[dict[str, Any], dict[str, Any]]:
    from cpscene.data.derive import _box, _gap

    corpus: dict[str, Any] = {}
    occupation: dict[str, Any] = {}
    for group, label in GROUPS:
        rows: dict[str, list[tuple[float, float, float, float]]] = defaultdict(list)
        rooms: Counter[str] = Counter()
        empty: Counter[str] = Counter()
        total: Counter[str] = Counter()
        extra: Counter[str] = Counter()
        fixture_share: list[float] = []
        furniture_share: list[float] = []
        tub_rooms: list[tuple[float, bool]] = []
        for i, sc in enumerate(meta[group]):
            floor = next(o for o in sc if o["objectType"] == "Floor")
            fb = _box(floor)
            assert fb is not None
            others = [b for b in (_box(o) for o in sc if o["objectType"] != "Floor") if b]
            X0, X1 = max(fb[0], min(b[0] for b in others)), min(fb[1], max(b[1] for b in others))
            Z0, Z1 = max(fb[4], min(b[4] for b in others)), min(fb[5], max(b[5] for b in others))
            top = fb[3]
            by: dict[str, list[tuple[float, ...]]] = defaultdict(list)
            for o in sc:
                name = MEASURED.get(o["objectType"])
                b = _box(o)
                if name is None or b is None:
                    continue
                by[name].append(b)
                total[name] += 1
                empty[name] += not o.get("assetId")
                w, d = b[1] - b[0], b[5] - b[4]
                gap = min(b[0] - X0, X1 - b[1], b[4] - Z0, Z1 - b[5])
                rows[name].append((max(w, d), min(w, d), b[3] - top, gap))
            for name in by:
                rooms[name] += 1
            counters = by.get("counter", [])
            loose = []
            for s in by.get("sink", []):
                c = ((s[0] + s[1]) / 2, (s[4] + s[5]) / 2)
                if any(_inside(c, k) for k in counters):
                    extra["sink_in_counter"] += 1
                else:
                    loose.append(s)
                extra["sink_pedestal"] += s[2] <= top + 0.1
            for s in by.get("stove", []):
                extra["stove_in_counter"] += any(_inside(((s[0] + s[1]) / 2, (s[4] + s[5]) / 2), k) for k in counters)
            for f in by.get("fridge", []):
                extra["fridge_by_counter"] += any(_gap(f, k) <= WALL_GAP for k in counters)
            tubs = by.get("bathtub", [])
            heads = by.get("shower_head", []) + by.get("shower_curtain", [])
            if tubs and any(_gap(h, t) <= NEAR for h in heads for t in tubs):
                extra["rooms_shower_over_bathtub"] += 1
            if not tubs and (by.get("shower_door") or by.get("shower_glass")):
                extra["rooms_shower_stall"] += 1
            if tubs and (by.get("shower_door") or by.get("shower_glass")) and not any(
                    _gap(h, t) <= NEAR for h in heads for t in tubs):
                extra["rooms_bathtub_and_stall"] += 1
            doc = corpus_docs.get(names[(group, i)])
            if doc and doc["area"] > 0:
                tub_rooms.append((doc["area"], bool(tubs)))
                fp = sum((b[1] - b[0]) * (b[5] - b[4]) for b in counters + tubs + loose)
                fixture_share.append(fp / doc["area"])
                furniture_share.append(sum(o["footprint"][0] * o["footprint"][1] for o in doc["objects"]
                                           if o["floor"]) / doc["area"])
        corpus[label] = {
            "rooms": len(meta[group]),
            "fixtures": {name: {"rooms": rooms[name], "objects": len(v), "length": _med([x[0] for x in v]),
                                "depth": _med([x[1] for x in v]), "top": _med([x[2] for x in v]),
                                "wall_gap": _med([x[3] for x in v]),
                                "against_wall": _r(sum(x[3] <= WALL_GAP for x in v) / len(v)),
                                "empty_asset_id": _r(empty[name] / total[name]),
                                "smallest": [_r(x) for x in min(v, key=lambda x: (x[0] * x[1], x))[:2]]}
                         for name, v in sorted(rows.items())},
            **{k: v for k, v in sorted(extra.items())},
        }
        with_tub = [a for a, t in tub_rooms if t]
        if with_tub:
            least = min(with_tub)
            above = [t for a, t in tub_rooms if a >= least]
            corpus[label]["bathtub_min_area"] = _r(least)
            corpus[label]["bathtub_share_from_min_area"] = _r(sum(above) / len(above))
        occupation[label] = {"rooms": len(fixture_share), "fixtures": _r(statistics.mean(fixture_share)),
                             "corpus_f": _r(statistics.mean(furniture_share)),
                             "with_fixtures": _r(statistics.mean(a + b for a, b in zip(fixture_share, furniture_share,
                                                                                        strict=True)))}
    return corpus, occupation


def derive_fixtures(sources: dict[str, Any], corpus: dict[str, Any], names: dict[tuple[str, int], str]
                    ) -> dict[str, Any]:
    """The ``fixtures`` object of ``thor.json`` (see the module docstring). ``corpus`` is the derived
    ``corpus.json`` (its rooms' areas and floor objects), ``names`` the scene name of every
    (group, index) of ``ai2thor-object-metadata.json``."""
    docs = {d["id"]: d for d in corpus["documents"]}
    measured, occupation = _corpus(sources["ai2thor-object-metadata.json"], docs, names)
    return {"rules": {"basin_height": BASIN_HEIGHT, "wall_gap": WALL_GAP, "near": NEAR},
            "assets": _assets(sources["asset-database.json"]), "corpus": measured, "occupation": occupation}


__all__ = ["BASIN_HEIGHT", "NEAR", "WALL_GAP", "derive_fixtures"]
