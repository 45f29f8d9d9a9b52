"""Generate the cpscene benchmark suite: seeded floor plans, one folder per family.

Run from the repository root::

    python instances/generate.py                  # every family into instances/
    python instances/generate.py --family s -o DIR  # one family into DIR/s/
    python instances/generate.py --check          # regenerate into a temp dir, compare bytes

Every house is built by a documented, deterministic procedure from ``random.Random(seed)``
with ``seed = BASE_SEED * 1000 + 100 * family_index + instance_index`` (``BASE_SEED = 2026``):

- apartments and villas: a rectangular or L-shaped footprint whose area is the sum of the
  rooms' target areas (plus a hall share that stays unmodelled), split recursively by
  guillotine cuts (always across the longer side, at the position that balances the two
  halves' target areas) until every cell holds one room; an ``ext`` cell next to the living
  room is merged into it when they share at least 1 m of wall (an L-shaped room), else it
  stays a hall;
- hotel floors: guest units along both sides of a 1.8 m corridor, each an L-shaped bedroom
  wrapped round its en-suite bathroom, plus a lounge and a breakfast room at the ends;
- dormitory floors: rectangular bedrooms (some study-bedrooms) along a corridor with shared
  bathrooms every few rooms, a common kitchen, lounge and study room;
- tight and infeasible houses: small rooms with required categories, sized with respect to the
  occupation ceiling (tight: feasible but close to it; infeasible: provably not, see the
  family READMEs).

Coordinates are metres on a 5 cm grid. Every file is validated by
:func:`cpscene.house.parse_house` as it is written; the file text is a pure function of the seed.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import math
import random
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shapely.geometry import Polygon, box
from shapely.geometry.polygon import orient

from cpscene.house import House, house_to_json_dict, parse_house
from cpscene.io import atomic_write_text

BASE_SEED = 2026
GRID = 0.05
HERE = Path(__file__).resolve().parent

#: target floor area ranges (m2) per label set.
AREA: dict[tuple[str, ...], tuple[float, float]] = {
    ("bedroom",): (9.0, 15.0),
    ("bathroom",): (3.5, 6.5),
    ("kitchen",): (6.0, 12.0),
    ("living_room",): (16.0, 30.0),
    ("dining_room",): (9.0, 15.0),
    ("study",): (6.0, 10.0),
    ("living_room", "dining_room"): (24.0, 38.0),
    ("kitchen", "dining_room"): (12.0, 20.0),
    ("living_room", "bedroom"): (20.0, 28.0),
    ("study", "bedroom"): (9.0, 13.0),
    ("living_room", "dining_room", "study"): (30.0, 42.0),
    ("kitchen", "living_room"): (20.0, 30.0),
    ("study", "living_room"): (18.0, 26.0),
}

STYLES = ("coffee", "chelsea", "astronaut", "rocket")


def snap(x: float) -> float:
    return round(round(x / GRID) * GRID, 2)


@dataclass
class Spec:
    id: str
    labels: tuple[str, ...]
    area: float
    required: tuple[str, ...] = ()
    forbidden: tuple[str, ...] = ()
    style: str | None = None


@dataclass
class Plan:
    name: str
    style: str
    rooms: list[tuple[Spec, Polygon]] = field(default_factory=list)


# ------------------------------------------------------------------ guillotine layouts
def _split(specs: list[Spec]) -> int:
    """Index k that best balances sum(specs[:k]) against sum(specs[k:])."""
    total = sum(s.area for s in specs)
    best, best_k, acc = math.inf, 1, 0.0
    for k in range(1, len(specs)):
        acc += specs[k - 1].area
        d = abs(acc - total / 2)
        if d < best:
            best, best_k = d, k
    return best_k


def guillotine(rect: tuple[float, float, float, float], specs: list[Spec]) -> list[tuple[Spec, Polygon]]:
    """Split ``rect`` (x0, y0, x1, y1) into one cell per spec, areas proportional to targets."""
    x0, y0, x1, y1 = rect
    if len(specs) == 1:
        return [(specs[0], box(x0, y0, x1, y1))]
    k = _split(specs)
    a, b = specs[:k], specs[k:]
    frac = sum(s.area for s in a) / sum(s.area for s in specs)
    if x1 - x0 >= y1 - y0:
        cut = snap(x0 + (x1 - x0) * frac)
        cut = min(max(cut, snap(x0 + GRID * 20)), snap(x1 - GRID * 20)) if x1 - x0 > 4 else cut
        return guillotine((x0, y0, cut, y1), a) + guillotine((cut, y0, x1, y1), b)
    cut = snap(y0 + (y1 - y0) * frac)
    cut = min(max(cut, snap(y0 + GRID * 20)), snap(y1 - GRID * 20)) if y1 - y0 > 4 else cut
    return guillotine((x0, y0, x1, cut), a) + guillotine((x0, cut, x1, y1), b)


def footprint_rects(rng: random.Random, area: float, l_shape: bool) -> list[tuple[float, float, float, float]]:
    """One rectangle, or two forming an L (a main block and a shorter wing on its east side)."""
    aspect = rng.uniform(1.0, 1.7)
    if not l_shape:
        w = snap(math.sqrt(area * aspect))
        h = snap(area / w)
        return [(0.0, 0.0, w, h)]
    main_share = rng.uniform(0.55, 0.7)
    a1 = area * main_share
    h1 = snap(math.sqrt(a1 * aspect))
    w1 = snap(a1 / h1)
    h2 = snap(h1 * rng.uniform(0.45, 0.65))
    w2 = snap((area - a1) / h2)
    return [(0.0, 0.0, w1, h1), (w1, 0.0, snap(w1 + w2), h2)]


def layout(rng: random.Random, specs: list[Spec], l_shape: bool, hall: float, ext_of: str | None) -> list[tuple[Spec, Polygon]]:
    """Rooms of ``specs`` laid out on a footprint; ``hall`` m2 stay unmodelled; an extension
    cell is merged into room ``ext_of`` when it shares >= 1 m of wall with it."""
    specs = list(specs)
    extra: list[Spec] = []
    if hall > 0:
        extra.append(Spec("_hall", (), hall))
    if ext_of is not None:
        base = next(s for s in specs if s.id == ext_of)
        ext_area = base.area * rng.uniform(0.25, 0.4)
        base.area -= ext_area
        extra.append(Spec("_ext", (), ext_area))
    cells_specs = specs + extra
    rng.shuffle(cells_specs)
    total = sum(s.area for s in cells_specs)
    rects = footprint_rects(rng, total, l_shape)
    cells: list[tuple[Spec, Polygon]] = []
    if len(rects) == 1:
        cells = guillotine(rects[0], cells_specs)
    else:
        areas = [(r[2] - r[0]) * (r[3] - r[1]) for r in rects]
        share = areas[0] / sum(areas)
        acc, k = 0.0, 0
        while k < len(cells_specs) - 1 and acc + cells_specs[k].area <= share * total + 1e-9:
            acc += cells_specs[k].area
            k += 1
        k = max(1, min(k, len(cells_specs) - 1))
        cells = guillotine(rects[0], cells_specs[:k]) + guillotine(rects[1], cells_specs[k:])
    out: list[tuple[Spec, Polygon]] = []
    ext_poly = next((p for s, p in cells if s.id == "_ext"), None)
    for s, p in cells:
        if s.id.startswith("_"):
            continue
        if ext_poly is not None and s.id == ext_of:
            shared = p.boundary.intersection(ext_poly.boundary).length
            merged = p.union(ext_poly)
            if shared >= 1.0 and merged.geom_type == "Polygon":
                p = merged.simplify(0.0)
        out.append((s, p))
    order = {s.id: i for i, s in enumerate(specs)}
    out.sort(key=lambda sp: order[sp[0].id])
    return out


def pick_area(rng: random.Random, labels: tuple[str, ...], scale: float = 1.0) -> float:
    lo, hi = AREA[labels]
    return round(rng.uniform(lo, hi) * scale, 1)


def spec(rng: random.Random, rid: str, labels: Sequence[str], **kw: Any) -> Spec:
    labs = tuple(labels)
    return Spec(rid, labs, pick_area(rng, labs), **kw)


# ------------------------------------------------------------------ programs per family
def _apartment_program(rng: random.Random, n: int) -> list[Spec]:
    """n rooms: a living area, a kitchen, bathrooms and bedrooms, then studies/dining."""
    out: list[Spec] = []
    living = rng.choice([("living_room",), ("living_room", "dining_room")])
    out.append(spec(rng, "living", living))
    kitchen = rng.choice([("kitchen",), ("kitchen", "dining_room")])
    out.append(spec(rng, "kitchen", kitchen))
    n_bath = max(1, (n - 2) // 3)
    rest = n - 2 - n_bath
    for i in range(n_bath):
        out.append(spec(rng, f"bathroom_{i + 1}", ("bathroom",)))
    n_bed = max(1, (rest * 2 + 2) // 3) if rest > 0 else 0
    for i in range(n_bed):
        out.append(spec(rng, f"bedroom_{i + 1}", ("bedroom",)))
    extras = [("study",), ("dining_room",), ("study", "bedroom")]
    for i in range(rest - n_bed):
        labs = extras[i % len(extras)] if i >= len(extras) else rng.choice(extras)
        out.append(spec(rng, f"{'_'.join(labs)}_{i + 1}", labs))
    return out[:n]


def fam_s(rng: random.Random, idx: int) -> Plan:
    programs: list[list[tuple[str, tuple[str, ...]]]] = [
        [("room", ("bedroom",))],
        [("living", ("living_room",))],
        [("studio", ("living_room", "bedroom")), ("bathroom", ("bathroom",))],
        [("kitchen", ("kitchen",)), ("bathroom", ("bathroom",))],
        [("bedroom", ("bedroom",)), ("bathroom", ("bathroom",)), ("kitchen", ("kitchen",))],
        [("office", ("study",)), ("bathroom", ("bathroom",))],
        [("living_dining", ("living_room", "dining_room")), ("kitchen", ("kitchen",)), ("bathroom", ("bathroom",))],
        [("main", ("living_room", "bedroom")), ("kitchenette", ("kitchen",)), ("bathroom", ("bathroom",))],
    ]
    prog = [spec(rng, rid, labs) for rid, labs in programs[idx]]
    cells = layout(rng, prog, l_shape=False, hall=0.0, ext_of=None)
    return Plan(f"s{idx + 1:02d}", f"sample:{rng.choice(STYLES)}", cells)


def fam_m(rng: random.Random, idx: int) -> Plan:
    n = 4 + idx % 5  # 4..8
    prog = _apartment_program(rng, n)
    l_shape = idx % 2 == 1
    cells = layout(rng, prog, l_shape=l_shape, hall=round(rng.uniform(3.0, 7.0), 1),
                   ext_of="living" if idx % 3 == 0 else None)
    return Plan(f"m{idx + 1:02d}", f"sample:{rng.choice(STYLES)}", cells)


def fam_l(rng: random.Random, idx: int) -> Plan:
    n = 9 + (idx * 3) % 8  # 9..16
    prog = _apartment_program(rng, n)
    cells = layout(rng, prog, l_shape=idx % 2 == 0, hall=round(rng.uniform(6.0, 12.0), 1),
                   ext_of="living" if idx % 2 == 1 else None)
    return Plan(f"l{idx + 1:02d}", f"sample:{rng.choice(STYLES)}", cells)


def hotel_floor(rng: random.Random, name: str, units_per_side: int) -> Plan:
    w = snap(rng.uniform(3.4, 4.0))
    d = snap(rng.uniform(6.0, 7.0))
    corridor = 1.8
    bw, bd = snap(rng.uniform(1.8, 2.1)), snap(rng.uniform(2.0, 2.4))
    rooms: list[tuple[Spec, Polygon]] = []
    x_end = units_per_side * w
    for side in (0, 1):
        for u in range(units_per_side):
            x0, x1 = snap(u * w), snap((u + 1) * w)
            if side == 0:  # south row, corridor to the north at y = d
                y0, y1 = 0.0, d
                bath = box(x0, snap(y1 - bd), snap(x0 + bw), y1)
            else:  # north row, corridor to the south at y = d + corridor
                y0, y1 = snap(d + corridor), snap(2 * d + corridor)
                bath = box(x0, y0, snap(x0 + bw), snap(y0 + bd))
            unit = box(x0, y0, x1, y1)
            bed = unit.difference(bath).simplify(0.0)
            num = side * 100 + u + 101
            req = ("side_table",) if rng.random() < 0.5 else ()
            rooms.append((Spec(f"room_{num}", ("bedroom",), bed.area, required=req), bed))
            rooms.append((Spec(f"bath_{num}", ("bathroom",), bath.area), bath))
    # lounge and breakfast room at the east end, across the corridor width
    le = snap(x_end + rng.uniform(4.5, 6.0))
    rooms.append((Spec("lounge", ("living_room",), 0.0, required=("armchair", "coffee_table")), box(snap(x_end), 0.0, le, d)))
    rooms.append((Spec("breakfast", ("kitchen", "dining_room"), 0.0, required=("fridge",)),
                  box(snap(x_end), snap(d + corridor), le, snap(2 * d + corridor))))
    return Plan(name, f"sample:{rng.choice(STYLES)}", rooms)


def dormitory_floor(rng: random.Random, name: str, bedrooms_per_side: int, bath_every: int) -> Plan:
    w = snap(rng.uniform(2.9, 3.4))
    d = snap(rng.uniform(3.6, 4.2))
    corridor = 2.0
    rooms: list[tuple[Spec, Polygon]] = []
    x = 0.0
    nb = 0
    for side in (0, 1):
        x = 0.0
        y0, y1 = (0.0, d) if side == 0 else (snap(d + corridor), snap(2 * d + corridor))
        for u in range(bedrooms_per_side):
            x1 = snap(x + w)
            labs = ("study", "bedroom") if u % 4 == 3 else ("bedroom",)
            rid = f"{'ab'[side]}{u + 1:02d}"
            rooms.append((Spec(f"room_{rid}", labs, 0.0), box(x, y0, x1, y1)))
            x = x1
            if (u + 1) % bath_every == 0:
                nb += 1
                x1 = snap(x + 2.2)
                rooms.append((Spec(f"bath_{nb}", ("bathroom",), 0.0), box(x, y0, x1, y1)))
                x = x1
    x_end = x
    rooms.append((Spec("kitchen", ("kitchen", "dining_room"), 0.0, required=("fridge",)),
                  box(x_end, 0.0, snap(x_end + 5.0), d)))
    rooms.append((Spec("lounge", ("living_room",), 0.0), box(x_end, snap(d + corridor), snap(x_end + 5.0), snap(2 * d + corridor))))
    rooms.append((Spec("study_room", ("study",), 0.0, required=("floor_lamp", "house_plant")), box(snap(-4.0), 0.0, 0.0, d)))
    return Plan(name, f"sample:{rng.choice(STYLES)}", rooms)


def villa(rng: random.Random, name: str, n: int) -> Plan:
    prog = _apartment_program(rng, n - 3)
    prog.append(spec(rng, "dining", ("dining_room",)))
    prog.append(spec(rng, "library", ("study", "living_room")))
    prog.append(spec(rng, "guest_suite", ("study", "bedroom")))
    cells = layout(rng, prog, l_shape=True, hall=round(rng.uniform(14.0, 22.0), 1), ext_of="living")
    return Plan(name, f"sample:{rng.choice(STYLES)}", cells)


def fam_xl(rng: random.Random, idx: int) -> Plan:
    makers: list[Callable[[], Plan]] = [
        lambda: hotel_floor(rng, "xl01-hotel", 4),  # 16 + 2 = 18 rooms
        lambda: dormitory_floor(rng, "xl02-dormitory", 10, 5),  # 20 + 4 + 3 = 27 rooms
        lambda: villa(rng, "xl03-villa", 18),
        lambda: hotel_floor(rng, "xl04-hotel", 9),  # 36 + 2 = 38 rooms
        lambda: dormitory_floor(rng, "xl05-dormitory", 15, 5),  # 30 + 6 + 3 = 39 rooms
    ]
    return makers[idx]()


def fam_multilabel(rng: random.Random, idx: int) -> Plan:
    multi = [k for k in AREA if len(k) > 1]
    n = 3 + idx  # 3..8 rooms
    prog: list[Spec] = []
    for i in range(n):
        labs = multi[(idx + i * 3) % len(multi)] if i < n - 1 else ("bathroom",)
        rid = f"{'_'.join(lab.split('_')[0] for lab in labs)}_{i + 1}"
        prog.append(spec(rng, rid, labs))
    if idx % 2 == 1:  # one room with its own style photo
        prog[0].style = f"sample:{rng.choice(STYLES)}"
    cells = layout(rng, prog, l_shape=idx % 3 == 2, hall=round(rng.uniform(2.0, 6.0), 1), ext_of=None)
    return Plan(f"ml{idx + 1:02d}", f"sample:{rng.choice(STYLES)}", cells)


#: tight rooms: (id, labels, width range, depth range, required) - small rooms whose required and
#: mandatory furniture fills a large share of the 0.6 occupation ceiling.
TIGHT_ROOMS: list[tuple[str, tuple[str, ...], tuple[float, float], tuple[float, float], tuple[str, ...]]] = [
    ("bedroom", ("bedroom",), (2.5, 2.7), (2.8, 3.0), ("side_table", "laundry_hamper")),
    ("bathroom", ("bathroom",), (1.3, 1.5), (1.6, 1.9), ("toilet",)),
    ("kitchen", ("kitchen",), (1.8, 2.1), (2.0, 2.4), ("fridge", "stool")),
    ("office", ("study",), (1.7, 2.0), (1.9, 2.2), ("floor_lamp", "side_table")),
    ("living", ("living_room",), (2.6, 3.0), (2.8, 3.2), ("armchair", "coffee_table", "tv_stand")),
    ("study_bed", ("study", "bedroom"), (2.3, 2.6), (2.7, 3.0), ("side_table", "floor_lamp")),
]


def fam_tight(rng: random.Random, idx: int) -> Plan:
    n = 2 + idx % 3
    picks = [TIGHT_ROOMS[(idx + k * 2) % len(TIGHT_ROOMS)] for k in range(n)]
    rooms: list[tuple[Spec, Polygon]] = []
    x = 0.0
    for k, (rid, labs, wr, dr, req) in enumerate(picks):
        w, d = snap(rng.uniform(*wr)), snap(rng.uniform(*dr))
        poly = box(x, 0.0, snap(x + w), d)
        rooms.append((Spec(f"{rid}_{k + 1}", labs, poly.area, required=req), poly))
        x = snap(x + w)
    return Plan(f"t{idx + 1:02d}", f"sample:{rng.choice(STYLES)}", rooms)


def fam_infeasible(rng: random.Random, idx: int) -> Plan:
    style = f"sample:{rng.choice(STYLES)}"
    if idx == 0:  # a 2 m2 room that requires a bed and a sofa: no bed fits
        rooms = [
            (Spec("bathroom", ("bathroom",), 0.0), box(0.0, 0.0, 2.0, 2.5)),
            (Spec("box_room", ("bedroom",), 0.0, required=("bed", "sofa")), box(2.0, 0.0, 3.4, 1.43)),
        ]
        return Plan("inf01-tiny-bedroom", style, rooms)
    if idx == 1:  # everything fits on its own, together they exceed the occupation ceiling
        rooms = [
            (Spec("kitchen", ("kitchen",), 0.0), box(0.0, 0.0, 3.0, 3.0)),
            (Spec("living", ("living_room",), 0.0,
                  required=("armchair", "coffee_table", "tv_stand", "ottoman", "side_table", "stool", "floor_lamp")),
             box(3.0, 0.0, 5.0, 2.0)),
        ]
        return Plan("inf02-crowded-living", style, rooms)
    # a 0.3 m wide strip labelled study that requires an armchair (none is that narrow): in an otherwise ordinary flat
    rooms = [
        (Spec("living", ("living_room",), 0.0), box(0.0, 0.0, 5.0, 4.0)),
        (Spec("bedroom", ("bedroom",), 0.0), box(5.0, 0.0, 8.5, 4.0)),
        (Spec("bathroom", ("bathroom",), 0.0), box(0.0, 4.0, 2.5, 6.0)),
        (Spec("alcove", ("study",), 0.0, required=("armchair",)), box(2.5, 4.0, 8.5, 4.3)),
    ]
    return Plan("inf03-alcove-armchair", style, rooms)


@dataclass(frozen=True)
class Family:
    name: str
    count: int
    make: Callable[[random.Random, int], Plan]
    title: str


FAMILIES: tuple[Family, ...] = (
    Family("s", 8, fam_s, "small houses, 1-3 rooms"),
    Family("m", 8, fam_m, "medium apartments, 4-8 rooms"),
    Family("l", 6, fam_l, "large apartments and houses, 9-16 rooms"),
    Family("xl", 5, fam_xl, "hotel and dormitory floors and a villa, 17-40 rooms"),
    Family("multilabel", 6, fam_multilabel, "houses heavy in multi-function rooms"),
    Family("tight", 5, fam_tight, "small rooms with required categories near the occupation ceiling"),
    Family("infeasible", 3, fam_infeasible, "houses with no feasible answer"),
)


def seed_of(family_index: int, idx: int, base: int = BASE_SEED) -> int:
    return base * 1000 + 100 * family_index + idx


# ------------------------------------------------------------------ output
def _ring(p: Polygon) -> list[list[float]]:
    p = orient(p, 1.0)
    pts = [(snap(x), snap(y)) for x, y in list(p.exterior.coords)[:-1]]
    # start at the lowest, then leftmost corner so the text does not depend on shapely's choice
    k = min(range(len(pts)), key=lambda i: (pts[i][1], pts[i][0]))
    pts = pts[k:] + pts[:k]
    return [[x, y] for x, y in pts]


def plan_to_json(plan: Plan) -> dict[str, Any]:
    rooms = []
    for s, p in plan.rooms:
        d: dict[str, Any] = {"id": s.id, "labels": list(s.labels), "polygon": _ring(p)}
        if s.style:
            d["style"] = s.style
        if s.required:
            d["required"] = list(s.required)
        if s.forbidden:
            d["forbidden"] = list(s.forbidden)
        rooms.append(d)
    return {"name": plan.name, "style": plan.style, "rooms": rooms}


def dumps(data: dict[str, Any]) -> str:
    """Compact house JSON: one room per block, a polygon on one line."""
    lines = ["{", f'  "name": {json.dumps(data["name"])},', f'  "style": {json.dumps(data["style"])},', '  "rooms": [']
    for i, r in enumerate(data["rooms"]):
        inner = ",\n".join(f"      {json.dumps(k)}: {json.dumps(v)}" for k, v in r.items())
        lines.append("    {\n" + inner + "\n    }" + ("," if i < len(data["rooms"]) - 1 else ""))
    lines += ["  ]", "}"]
    return "\n".join(lines) + "\n"


def generate_family(fam: Family, out_dir: Path, family_index: int, base: int = BASE_SEED) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for idx in range(fam.count):
        rng = random.Random(seed_of(family_index, idx, base))
        plan = fam.make(rng, idx)
        data = plan_to_json(plan)
        text = dumps(data)
        path = out_dir / f"{plan.name}.json"
        house: House = parse_house(json.loads(text), source=str(path))
        assert parse_house(house_to_json_dict(house)) == house
        atomic_write_text(path, text)
        paths.append(path)
    return paths


FAMILY_NOTES: dict[str, str] = {
    "s": "One to three rooms (a single bedroom or living room, a studio with its bathroom, a small flat). "
         "Rectangular footprints split by guillotine cuts; no hall.",
    "m": "Four to eight rooms: a living area, a kitchen, bathrooms (one per three rooms), bedrooms, then "
         "studies / dining rooms. Rectangular (odd-numbered) or L-shaped (even-numbered) footprints with a "
         "3-7 m2 hall left unmodelled; in m01, m04 and m07 an extension cell is merged into the living room "
         "when they share >= 1 m of wall (an L-shaped room).",
    "l": "Nine to sixteen rooms, the same programme as M on larger (L-shaped for odd-numbered) footprints "
         "with a 6-12 m2 hall; every second house has an L-shaped living room.",
    "xl": "Floors with many rooms of one type and a large villa. Hotel floors: guest units (an L-shaped "
          "bedroom wrapped round its en-suite bathroom, half of them requiring a side table) on both sides "
          "of a 1.8 m corridor, a lounge (requires an armchair and a coffee table) and a breakfast room "
          "(kitchen + dining room, requires a fridge). Dormitory floors: 2.9-3.4 m x 3.6-4.2 m bedrooms "
          "(every fourth a study-bedroom) along a 2 m corridor with a shared bathroom after every five, a "
          "common kitchen (requires a fridge), a lounge and a study room. The villa: an L-shaped footprint "
          "with a 14-22 m2 hall, a dining room, a library (study + living room) and a guest suite.",
    "multilabel": "Houses whose rooms (all but the bathroom) carry two or three labels: living + dining, "
                  "kitchen + dining, living + bedroom, study + bedroom, living + dining + study, kitchen + "
                  "living, study + living. In ml02, ml04 and ml06 the first room has its own style photo.",
    "tight": "Rows of small rectangular rooms (a 7-8 m2 bedroom, a 2-3 m2 bathroom, a 3.6-5 m2 kitchen, a "
             "3.2-4.4 m2 office, a 7.3-9.6 m2 living room, a 6.2-7.8 m2 study-bedroom) with required "
             "categories, sized so that the smallest mandatory furniture of the room's list comes close to "
             "the 60 % occupation ceiling. Required categories are ones without finer list tokens (side_table, "
             "laundry_hamper, toilet, fridge, stool, floor_lamp, armchair, coffee_table, tv_stand).",
    "infeasible": "Three houses without an answer, each for a different reason: inf01 (a 2 m2 box room that "
                  "requires a bed and a sofa: neither fits, and the mandatory furniture alone exceeds the "
                  "ceiling), inf02 (a 4 m2 living room whose required and mandatory furniture each fit but "
                  "together need 2.61 m2 > 60 % x 4 m2), inf03 (a 0.3 m wide alcove labelled study that "
                  "requires an armchair: nothing fits). `cpscene.solve.explain_problem` names the room and "
                  "the reason before any search.",
}


def write_readme(fam: Family, out_dir: Path, family_index: int, paths: Sequence[Path], base: int = BASE_SEED) -> Path:
    """The family README: provenance, command, seeds and a table of the houses."""
    lines = [
        f"# Family `{fam.name}`: {fam.title}",
        "",
        "Synthetic floor plans in the cpscene house schema (`docs/house.md`), generated by "
        "`instances/generate.py` (no plan is copied from a published source). " + FAMILY_NOTES[fam.name],
        "",
        f"- Command: `python instances/generate.py --family {fam.name}` (from the repository root); "
        "`python instances/generate.py --check` confirms the files are reproduced byte for byte.",
        f"- Seeds: house k (k = 0..{fam.count - 1}) uses `random.Random({base} * 1000 + {100 * family_index} + k)`, "
        f"i.e. {seed_of(family_index, 0, base)}..{seed_of(family_index, fam.count - 1, base)}.",
        "- Units: metres, coordinates on a 5 cm grid, x east, y north; areas in m2. Halls and corridors are "
        "gaps between rooms. Every house names a scikit-image sample photo as its style (`sample:NAME`).",
        "- Reference values: `instances/cpscene.solu`, solutions in `instances/solutions/` "
        "(`python instances/make_solu.py`).",
        "",
        "| file | rooms | area m2 | labels | required | style |",
        "|---|---|---|---|---|---|",
    ]
    for path in paths:
        data = json.loads(path.read_text(encoding="utf-8"))
        house = parse_house(data)
        labs: dict[str, int] = {}
        for r in house.rooms:
            key = "+".join(r.labels)
            labs[key] = labs.get(key, 0) + 1
        req = sum(len(r.required) for r in house.rooms)
        lab_text = ", ".join(f"{k} x{v}" if v > 1 else k for k, v in labs.items())
        lines.append(f"| {path.name} | {len(house.rooms)} | {house.area:.1f} | {lab_text} | {req} | {house.style} |")
    text = "\n".join(lines) + "\n"
    readme = out_dir / "README.md"
    atomic_write_text(readme, text)
    return readme


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--out", default=str(HERE), help="output root (default: instances/)")
    ap.add_argument("--family", action="append", choices=[f.name for f in FAMILIES], help="only these families")
    ap.add_argument("--seed", type=int, default=BASE_SEED, help=f"base seed (default {BASE_SEED})")
    ap.add_argument("--check", action="store_true", help="regenerate into a temp dir and compare with --out")
    args = ap.parse_args(argv)
    fams = [(i, f) for i, f in enumerate(FAMILIES) if not args.family or f.name in args.family]
    root = Path(args.out)
    if args.check:
        bad = 0
        with tempfile.TemporaryDirectory() as tmp:
            for i, f in fams:
                made = generate_family(f, Path(tmp) / f.name, i, args.seed)
                for p in [*made, write_readme(f, Path(tmp) / f.name, i, made, args.seed)]:
                    ref = root / f.name / p.name
                    if not ref.exists() or not filecmp.cmp(p, ref, shallow=False):
                        print(f"differs: {ref}", file=sys.stderr)
                        bad += 1
        print("generator reproduces the files" if not bad else f"{bad} files differ")
        return 1 if bad else 0
    for i, f in fams:
        paths = generate_family(f, root / f.name, i, args.seed)
        write_readme(f, root / f.name, i, paths, args.seed)
        print(f"{f.name}: {len(paths)} houses -> {root / f.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
