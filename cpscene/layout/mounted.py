"""Objects that do not stand on the floor, placed after the floor layout (pure geometry).

- A television stands on a support: the first placed copy of ``tv_stand``, ``dresser``,
  ``shelving_unit``, ``side_table`` or ``desk`` (in that order: the AI2-THOR rooms put
  televisions on TV stands and dressers) without a television yet; it takes the support's centre,
  rotation and height. Without a support it is wall-mounted like wall art.
- A sink (a fixture, ``cpscene.layout.fixtures``) stands in its counter run: the counter's centre,
  rotation and height.
- Wall art hangs on free wall: the longest stretches of the boundary not taken by a door or
  window and not behind furniture taller than the art's underside, centre at ART_CENTRE_HEIGHT.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from cpscene.layout import rules
from cpscene.layout.spec import RoomSpec, inward_normal
from cpscene.scene import Pose

SUPPORTS: tuple[str, ...] = ("tv_stand", "dresser", "shelving_unit", "side_table", "desk")
#: a mounted fixture -> the floor fixture it stands on (``cpscene.layout.fixtures``).
FIXTURE_SUPPORTS: dict[str, str] = {"sink": "counter"}
#: wall art keeps this far from a corner, a door or a window and from other art (m).
ART_MARGIN = 0.2


def _category(pose: Pose) -> str:
    from cpscene.catalog import load_catalog

    try:
        return load_catalog().get(pose.instance_id).category
    except KeyError:
        return pose.category


def place_mounted(spec: RoomSpec, floor: Sequence[Pose]) -> tuple[tuple[Pose, ...], list[str]]:
    """Poses of ``spec.others`` given the floor poses; and the keys of copies with no place."""
    from shapely.geometry import LineString, Polygon
    from shapely.ops import unary_union

    from cpscene.catalog import load_catalog
    from cpscene.layout.fixtures import fixture_instance

    catalog = load_catalog()
    out: list[Pose] = []
    missing: list[str] = []
    used: set[str] = set()
    poly = Polygon(spec.polygon)
    wall_items: list[tuple[str, int, str, float, float, float]] = []
    for cat, k, inst, w, d, h in spec.others:
        coarse = catalog.get(inst).category if inst in {i.id for i in catalog} else cat
        if cat in FIXTURE_SUPPORTS:  # a sink stands in its counter run, centred, on the counter top
            base = next((p for p in floor if p.category == FIXTURE_SUPPORTS[cat]), None)
            counter = fixture_instance(base.instance_id) if base is not None else None
            if base is None or counter is None:
                missing.append(f"{cat}#{k}")
            else:
                out.append(Pose(cat, k, inst, base.x, base.y, base.rotation, f"{base.category}#{base.copy}",
                                round(counter.height, 4)))
            continue
        if coarse == "television":
            sup = next((p for c in SUPPORTS for p in floor if _category(p) == c and f"{p.category}#{p.copy}" not in used),
                       None)
            if sup is not None:
                used.add(f"{sup.category}#{sup.copy}")
                try:
                    height = catalog.get(sup.instance_id).height
                except KeyError:
                    height = 0.5
                out.append(Pose(cat, k, inst, sup.x, sup.y, sup.rotation, f"{sup.category}#{sup.copy}", round(height, 4)))
                continue
        wall_items.append((cat, k, inst, w, d, h))
    if not wall_items:
        return tuple(out), missing
    # free wall: the boundary minus openings and minus walls behind tall floor furniture
    blocked = [LineString(op.segment).buffer(ART_MARGIN) for op in spec.openings]
    for p in floor:
        try:
            fi = catalog.get(p.instance_id)
        except KeyError:
            found = fixture_instance(p.instance_id)  # the shower zone is as tall as its shower head
            if found is None:
                continue
            fi = found
        ex, ey = rules.extent(fi.width, fi.depth, p.rotation)
        if fi.height > rules.ART_CENTRE_HEIGHT - 0.3:
            from shapely.geometry import box

            blocked.append(box(p.x - ex / 2, p.y - ey / 2, p.x + ex / 2, p.y + ey / 2).buffer(0.1))
    ring = poly.exterior
    free = ring.difference(unary_union(blocked)) if blocked else ring
    pieces = sorted((g for g in getattr(free, "geoms", [free]) if g.length > 0), key=lambda g: -g.length)
    spans: list[list[tuple[float, float]]] = []
    for g in pieces:
        coords = list(g.coords)
        for a, b in zip(coords, coords[1:], strict=False):
            spans.append([a, b])
    spans.sort(key=lambda s: -math.dist(s[0], s[1]))
    for cat, k, inst, w, d, h in wall_items:
        placed = False
        for s in spans:
            (x0, y0), (x1, y1) = s
            L = math.dist(s[0], s[1])
            if L < w + 2 * ART_MARGIN:
                continue
            ux, uy = (x1 - x0) / L, (y1 - y0) / L
            n = inward_normal(spec.polygon, ((x0, y0), (x1, y1)))
            # rotation whose back faces the wall: the back direction is -n
            rot = next(r for r in (0, 90, 180, 270) if rules.direction(r, "back") == (round(-n[0]), round(-n[1])))\
                if abs(n[0]) < 1e-9 or abs(n[1]) < 1e-9 else 0
            cx, cy = (x0 + x1) / 2 + n[0] * d / 2, (y0 + y1) / 2 + n[1] * d / 2
            out.append(Pose(cat, k, inst, round(cx, 6), round(cy, 6), rot, "wall",
                            round(max(0.0, rules.ART_CENTRE_HEIGHT - h / 2), 4)))
            # the rest of the span stays free for the next piece
            cut = (w / 2 + ART_MARGIN)
            mid = ((x0 + x1) / 2, (y0 + y1) / 2)
            s_new = [[(x0, y0), (mid[0] - ux * cut, mid[1] - uy * cut)], [(mid[0] + ux * cut, mid[1] + uy * cut), (x1, y1)]]
            spans.remove(s)
            spans.extend(s_new)
            spans.sort(key=lambda s: -math.dist(s[0], s[1]))
            placed = True
            break
        if not placed:
            missing.append(f"{cat}#{k}")
    return tuple(out), missing


__all__ = ["ART_MARGIN", "FIXTURE_SUPPORTS", "SUPPORTS", "place_mounted"]
