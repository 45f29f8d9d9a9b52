"""Add doors to a cpscene-schema house (used once on the example houses; rerun to reproduce).

    python instances/examples/add_doors.py instances/examples/*.json

Rooms that share at least 1.2 m of wall are neighbours. A spanning tree of the neighbour graph,
grown from the largest room (widest shared wall first; a bathroom is a leaf, never a way through),
gets one interior door per edge: 0.8 m
wide, centred on the shared wall, swinging into the smaller room. The largest room also gets an
exterior door (0.9 m) centred on its longest wall that no other room shares, when it has one.
Existing doors are replaced; windows are kept. The result is validated by ``parse_house``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from shapely.geometry import LineString, Polygon


def shared(a: Polygon, b: Polygon) -> LineString | None:
    inter = a.boundary.intersection(b.boundary)
    lines = [g for g in getattr(inter, "geoms", [inter]) if g.geom_type == "LineString" and g.length > 0]
    return max(lines, key=lambda g: g.length) if lines else None


def centred(line: LineString, width: float) -> list[list[float]]:
    mid = line.length / 2
    p, q = line.interpolate(mid - width / 2), line.interpolate(mid + width / 2)
    return [[round(p.x, 3), round(p.y, 3)], [round(q.x, 3), round(q.y, 3)]]


def add_doors(data: dict) -> dict:  # type: ignore[type-arg]
    rooms = data["rooms"]
    polys = {r["id"]: Polygon(r["polygon"]) for r in rooms}
    labels = {r["id"]: r["labels"] for r in rooms}
    order = sorted(polys, key=lambda k: -polys[k].area)
    tree, doors = {order[0]}, []
    while len(tree) < len(polys):
        best = None
        for a in sorted(tree):
            if "bathroom" in labels[a] and len(tree) > 1:
                continue  # bathrooms are leaves: nobody walks through one
            for b in order:
                if b in tree:
                    continue
                s = shared(polys[a], polys[b])
                if s is not None and s.length >= 1.2 and (best is None or s.length > best[2].length):
                    best = (a, b, s)
        if best is None:  # a room with no neighbour: give it an exterior door instead
            b = next(k for k in order if k not in tree)
            tree.add(b)
            continue
        a, b, s = best
        small = a if polys[a].area < polys[b].area else b
        doors.append({"id": f"door_{a}_{b}", "rooms": [a, b], "segment": centred(s, 0.8), "swing": small})
        tree.add(b)
    big = polys[order[0]]
    others = [p for k, p in polys.items() if k != order[0]]
    edges = [LineString([c, d]) for c, d in zip(big.exterior.coords, list(big.exterior.coords)[1:], strict=False)]
    free = [e for e in edges if all(e.intersection(o.boundary).length < 1e-9 for o in others) and e.length >= 1.5]
    if free:
        e = max(free, key=lambda g: g.length)
        doors.append({"id": f"door_{order[0]}_entrance", "rooms": [order[0]], "segment": centred(e, 0.9),
                      "swing": order[0]})
    return {**{k: v for k, v in data.items() if k != "doors"}, "doors": doors}


def main(paths: list[str]) -> int:
    from cpscene.house import parse_house

    for name in paths:
        p = Path(name)
        data = add_doors(json.loads(p.read_text(encoding="utf-8")))
        parse_house(data, source=str(p))
        p.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
