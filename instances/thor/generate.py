"""Generate AI2-THOR / ProcTHOR-format houses with doors and windows (not part of the suite).

Run from the repository root::

    python instances/thor/generate.py            # writes instances/thor/thor01.json ... thor20.json
    python instances/thor/generate.py --check    # regenerate in memory, compare with the files

House ``k`` comes from ``random.Random(BASE_SEED + k)``: a rectangular footprint (7-12 x 6-10 m
on a 5 cm grid) is split by guillotine cuts across the longer side into 3-6 rooms (each cut
at 35-65 % of the side, no room narrower than 2.2 m); the room types are drawn from a
house program (a living room and a kitchen, then bedrooms, bathrooms, a dining room or a
study); an interior door (0.8-0.9 m, a leaf, ``openable``) joins the two rooms of every cut on
their shared wall (a spanning tree: every room is reachable), one exterior door opens the
living room, and every exterior wall at least 2.5 m long gets a window (1.0-1.4 m wide, sill
0.9 m) with probability 0.5. Walls follow ProcTHOR's ids ``wall|<room>|<x0>|<z0>|<x1>|<z1>``
(min corner first); a door's or window's ``holePolygon`` [min, max] gives its offsets along
the wall from that corner (x) and its bottom and top heights (y), as ProcTHOR writes them.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
BASE_SEED = 14_000
N_HOUSES = 20
GRID = 0.05
MIN_SIDE = 2.2


def snap(v: float) -> float:
    return round(round(v / GRID) * GRID, 2)


def split(rng: random.Random, box: tuple[float, float, float, float], n: int,
          cuts: list[tuple[int, int, str, float, float, float]], start: int) -> list[tuple[float, float, float, float]]:
    """Guillotine ``box`` into ``n`` rooms; ``cuts`` collects (room a, room b, axis, at, lo, hi):
    the shared wall of the two sides' first rooms."""
    if n == 1:
        return [box]
    x0, z0, x1, z1 = box
    w, h = x1 - x0, z1 - z0
    n1 = n // 2
    horizontal = w >= h
    side = w if horizontal else h
    for _ in range(20):
        t = snap((x0 if horizontal else z0) + side * rng.uniform(0.35, 0.65))
        a_len = t - (x0 if horizontal else z0)
        b_len = side - a_len
        if a_len >= MIN_SIDE * (1 if n1 == 1 else 1.6) and b_len >= MIN_SIDE * (1 if n - n1 == 1 else 1.6):
            break
    else:
        return [box] if n == 1 else split(rng, box, n - 1, cuts, start)
    if horizontal:
        a, b = (x0, z0, t, z1), (t, z0, x1, z1)
    else:
        a, b = (x0, z0, x1, t), (x0, t, x1, z1)
    left = split(rng, a, n1, cuts, start)
    right = split(rng, b, n - n1, cuts, start + len(left))
    # the door joins a room on each side that touches the cut
    ia = next(i for i, r in enumerate(left) if (r[2] if horizontal else r[3]) == t)
    ib = next(i for i, r in enumerate(right) if (r[0] if horizontal else r[1]) == t)
    ra, rb = left[ia], right[ib]
    lo = max(ra[1], rb[1]) if horizontal else max(ra[0], rb[0])
    hi = min(ra[3], rb[3]) if horizontal else min(ra[2], rb[2])
    cuts.append((start + ia, start + len(left) + ib, "x" if horizontal else "z", t, lo, hi))
    return left + right


PROGRAM = ["LivingRoom", "Kitchen", "Bedroom", "Bathroom", "Bedroom", "DiningRoom"]


def wall_id(room: int, a: tuple[float, float], b: tuple[float, float]) -> str:
    (x0, z0), (x1, z1) = sorted([a, b])
    return f"wall|{room}|{x0:.2f}|{z0:.2f}|{x1:.2f}|{z1:.2f}"


def house(k: int) -> dict[str, Any]:
    rng = random.Random(BASE_SEED + k)
    W, H = snap(rng.uniform(7.0, 12.0)), snap(rng.uniform(6.0, 10.0))
    n = rng.randint(3, 6)
    cuts: list[tuple[int, int, str, float, float, float]] = []
    boxes = split(rng, (0.0, 0.0, W, H), n, cuts, 0)
    types = PROGRAM[: len(boxes)]
    if len(boxes) >= 5 and rng.random() < 0.5:
        types[-1] = "Bathroom"
    order = sorted(range(len(boxes)), key=lambda i: -(boxes[i][2] - boxes[i][0]) * (boxes[i][3] - boxes[i][1]))
    kind = {i: types[j] for j, i in enumerate(order)}  # the largest room is the living room
    rooms, walls, doors, windows = [], [], [], []
    for i, (x0, z0, x1, z1) in enumerate(boxes):
        pts = [(x0, z0), (x0, z1), (x1, z1), (x1, z0)]
        rooms.append({"id": f"room|{i}", "roomType": kind[i],
                      "floorPolygon": [{"x": x, "y": 0.0, "z": z} for x, z in pts]})
        for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
            (ax, az), (bx, bz) = sorted([a, b])
            walls.append({"id": wall_id(i, a, b), "roomId": f"room|{i}",
                          "polygon": [{"x": ax, "y": 0.0, "z": az}, {"x": bx, "y": 0.0, "z": bz},
                                      {"x": ax, "y": 2.5, "z": az}, {"x": bx, "y": 2.5, "z": bz}]})
    for a, b, axis, t, lo, hi in cuts:
        width = rng.choice((0.8, 0.85, 0.9))
        start = snap(rng.uniform(lo + 0.15, max(lo + 0.15, hi - width - 0.15)))
        # the shared wall of room a (the whole wall of a's side, min corner first)
        ra, rb = boxes[a], boxes[b]
        wa = ((t, ra[1]), (t, ra[3])) if axis == "x" else ((ra[0], t), (ra[2], t))
        wb = ((t, rb[1]), (t, rb[3])) if axis == "x" else ((rb[0], t), (rb[2], t))
        off_a = start - (wa[0][1] if axis == "x" else wa[0][0])
        doors.append({"id": f"door|{a}|{b}", "assetId": "Doorway_Double_1" if width > 0.85 else "Doorway_1",
                      "room0": f"room|{a}", "room1": f"room|{b}", "wall0": wall_id(a, *wa), "wall1": wall_id(b, *wb),
                      "holePolygon": [{"x": round(off_a, 2), "y": 0.0, "z": 0.0},
                                      {"x": round(off_a + width, 2), "y": 2.1, "z": 0.0}],
                      "assetPosition": {"x": round(off_a + width / 2, 3), "y": 1.05, "z": 0.0},
                      "openable": True, "openness": 0})
    living = order[0]
    for i, (x0, z0, x1, z1) in enumerate(boxes):
        edges = [((x0, z0), (x1, z0)), ((x0, z1), (x1, z1)), ((x0, z0), (x0, z1)), ((x1, z0), (x1, z1))]
        exterior = [(p, q) for p, q in edges if (p[0] == q[0] and p[0] in (0.0, W)) or (p[1] == q[1] and p[1] in (0.0, H))]
        for j, (p, q) in enumerate(exterior):
            length = abs(q[0] - p[0]) + abs(q[1] - p[1])
            if i == living and j == 0 and length >= 1.5:
                off = snap(rng.uniform(0.2, length - 1.1))
                doors.append({"id": f"door|exterior|{i}", "assetId": "Doorway_1", "room0": f"room|{i}",
                              "room1": f"room|{i}", "wall0": wall_id(i, p, q), "wall1": f"wall|exterior|{i}",
                              "holePolygon": [{"x": off, "y": 0.0, "z": 0.0}, {"x": round(off + 0.9, 2), "y": 2.1, "z": 0.0}],
                              "assetPosition": {"x": round(off + 0.45, 3), "y": 1.05, "z": 0.0}, "openable": False})
                continue
            if length >= 2.5 and rng.random() < 0.5:
                width = rng.choice((1.0, 1.2, 1.4))
                off = snap(rng.uniform(0.3, length - width - 0.3))
                windows.append({"id": f"window|{i}|{j}", "assetId": "Window_Slider_48x36", "room0": f"room|{i}",
                                "room1": f"room|{i}", "wall0": wall_id(i, p, q), "wall1": f"wall|exterior|{i}|{j}",
                                "holePolygon": [{"x": off, "y": 0.9, "z": 0.0}, {"x": round(off + width, 2), "y": 2.0, "z": 0.0}],
                                "assetPosition": {"x": round(off + width / 2, 3), "y": 1.45, "z": 0.0}})
    return {"rooms": rooms, "walls": walls, "doors": doors, "windows": windows, "objects": [],
            "metadata": {"name": f"thor{k:02d}", "generator": "instances/thor/generate.py", "seed": BASE_SEED + k}}


def text(k: int) -> str:
    return json.dumps(house(k), indent=1, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="compare the files with a fresh generation")
    args = ap.parse_args(argv)
    from cpscene.house import parse_house
    from cpscene.io import atomic_write_text

    bad = 0
    for k in range(1, N_HOUSES + 1):
        path = HERE / f"thor{k:02d}.json"
        t = text(k)
        parse_house(json.loads(t), source=str(path))  # every house validates
        if args.check:
            if not path.is_file() or path.read_text(encoding="utf-8") != t:
                print(f"differs: {path.name}", file=sys.stderr)
                bad += 1
        else:
            atomic_write_text(path, t)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
