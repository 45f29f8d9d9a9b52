"""A room prepared for the layout model: the room on an integer grid, the copies to place with
their footprints, clearance zones and wall slots per rotation, the fixed obstacles (the floor
outside the polygon, door zones, window zones) and the relations (docs/arrangement.md).

Everything is rounded so that an answer on the grid is an answer in the plan: footprints round
up to whole cells, the floor outside the polygon is covered by whole cells (a cell that is not
fully inside the polygon is an obstacle), zones round outward. A copy's real footprint stands
flush with the back of its rounded box, so a back on a wall stays on it. Pure geometry (shapely);
the CP-SAT model is ``cpscene.models.layout``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from cpscene.house import Opening
from cpscene.layout import rules
from cpscene.problem import RoomProblem
from cpscene.scene import Pose, RoomScene

#: default grid resolution (m): positions are multiples of it from the room's lower-left corner.
GRID_M = 0.05
_EPS = 1e-9

Rect = tuple[int, int, int, int]
FRect = tuple[float, float, float, float]


@dataclass(frozen=True)
class Obstacle:
    """Fixed floor the copies keep free: ``kind`` is ``outside`` (not the room), ``door`` (a door's
    swing or passage zone) or ``window`` (kept free of furniture taller than ``sill``)."""

    name: str
    kind: str
    #: grid cells (x0, y0, x1, y1), half-open.
    rect: Rect
    #: the exact zone in plan metres (a polygon), for drawing and the verifier; () for ``outside``.
    polygon: tuple[tuple[float, float], ...] = ()
    sill: float = 0.0


@dataclass(frozen=True)
class WallSlot:
    """A wall the back can stand on: the lower-left coordinate on ``axis`` ("x" or "y") equals
    ``value`` and the other lies in ``[lo, hi]``."""

    axis: str
    value: int
    lo: int
    hi: int
    #: the relaxation's tolerance: the coordinate lies in [value - slack, value + slack].
    slack: int = 0


@dataclass(frozen=True)
class Shape:
    """A copy at one rotation: its rounded box (w x h cells), its clearance zones (per requirement
    the alternative rectangles, relative to the box's lower-left cell) and its wall slots."""

    rotation: int
    w: int
    h: int
    zones: tuple[tuple[Rect, ...], ...]
    walls: tuple[WallSlot, ...]
    #: the real footprint's centre relative to the box's lower-left corner (m).
    centre: tuple[float, float]
    #: the access squares (cells, relative to the box's lower-left cell), rounded outward.
    access: tuple[Rect, ...] = ()


@dataclass(frozen=True)
class ItemSpec:
    key: str
    #: the list token (slot category) and the coarse category the rules are keyed on.
    token: str
    category: str
    copy: int
    instance_id: str
    width: float
    depth: float
    height: float
    shapes: tuple[Shape, ...]
    #: per clearance requirement, the categories that may stand in it.
    exempt: tuple[frozenset[str], ...]
    against_wall: bool


@dataclass(frozen=True)
class RelationSpec:
    """Every subject copy relates to one of the target copies (the model picks which); ``gaps``
    holds each target's learned gap (the relation of the subject's category to the target's)."""

    relation: rules.Relation
    subjects: tuple[int, ...]
    targets: tuple[int, ...]
    gaps: tuple[float, ...] = ()


@dataclass(frozen=True)
class RoomSpec:
    room_id: str
    polygon: tuple[tuple[float, float], ...]
    origin: tuple[float, float]
    grid: float
    nx: int
    ny: int
    obstacles: tuple[Obstacle, ...]
    items: tuple[ItemSpec, ...]
    relations: tuple[RelationSpec, ...] = ()
    openings: tuple[Opening, ...] = ()
    #: copies that are not floor-standing (placed after the floor layout: wall art, television).
    others: tuple[tuple[str, int, str, float, float, float], ...] = field(default_factory=tuple)
    #: per door, the PASSAGE_WIDTH square just inside it (cells).
    entries: tuple[Rect, ...] = ()
    #: how many walkway rectangles the model lays (0: no walkway; reachability by cuts only).
    corridors: int = 0

    def to_plan(self, gx: float, gy: float) -> tuple[float, float]:
        return self.origin[0] + gx * self.grid, self.origin[1] + gy * self.grid

    def pose(self, index: int, shape: int, gx: int, gy: int) -> Pose:
        it = self.items[index]
        sh = it.shapes[shape]
        x, y = self.to_plan(gx, gy)
        return Pose(it.token, it.copy, it.instance_id, round(x + sh.centre[0], 6), round(y + sh.centre[1], 6),
                    sh.rotation)


def _up(v: float) -> int:
    return int(math.ceil(v - 1e-7))


def _down(v: float) -> int:
    return int(math.floor(v + 1e-7))


def outside_cells(polygon: Sequence[tuple[float, float]], origin: tuple[float, float], grid: float, nx: int,
                  ny: int, wholly: bool = False) -> list[Rect]:
    """Rectangles of whole cells covering every cell of the ``nx x ny`` grid that is not fully
    inside ``polygon``: per row of cells, the x-projection of the row's part outside the polygon
    (exact: each connected part projects to an interval), rounded out to whole cells; equal
    consecutive rows merge into one rectangle. ``wholly``: only the cells wholly outside the
    polygon (the complement of the row's inside part, its projection rounded out)."""
    from shapely.geometry import Polygon, box

    poly = Polygon(polygon)
    ox, oy = origin
    rows: list[list[tuple[int, int]]] = []
    for j in range(ny):
        strip = box(ox, oy + j * grid, ox + nx * grid, oy + (j + 1) * grid)
        spans: list[tuple[int, int]] = []
        if wholly:
            inside = strip.intersection(poly)
            covered = sorted((max(0, _down((g.bounds[0] - ox) / grid)), min(nx, _up((g.bounds[2] - ox) / grid)))
                             for g in getattr(inside, "geoms", [inside]) if not g.is_empty and g.area > 1e-12)
            at = 0
            for a, b in covered:
                if a > at:
                    spans.append((at, a))
                at = max(at, b)
            if at < nx:
                spans.append((at, nx))
        else:
            diff = strip.difference(poly)
            for part in getattr(diff, "geoms", [diff]):
                if part.is_empty or part.area < 1e-12:
                    continue
                x0, _, x1, _ = part.bounds
                spans.append((max(0, _down((x0 - ox) / grid)), min(nx, _up((x1 - ox) / grid))))
        rows.append(spans)
    return _rows_to_rects(rows)


def _rows_to_rects(rows: Sequence[Sequence[tuple[int, int]]]) -> list[Rect]:
    """Per row of cells the runs (x0, x1), merged where they touch; equal consecutive rows become
    one rectangle."""
    merged_rows = []
    for spans in rows:
        merged: list[tuple[int, int]] = []
        for a, b in sorted(spans):
            if merged and a <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(merged[-1][1], b))
            else:
                merged.append((a, b))
        merged_rows.append(merged)
    out: list[Rect] = []
    j = 0
    while j < len(merged_rows):
        k = j
        while k + 1 < len(merged_rows) and merged_rows[k + 1] == merged_rows[j]:
            k += 1
        out.extend((a, j, b, k + 1) for a, b in merged_rows[j] if b > a)
        j = k + 1
    return out


def disjoint(rects: Sequence[Rect], nx: int, ny: int) -> list[Rect]:
    """The union of grid rectangles (clipped to the ``nx x ny`` grid) as disjoint rectangles."""
    return _rows_to_rects([[(max(0, r[0]), min(nx, r[2])) for r in rects if r[1] <= j < r[3] and r[2] > r[0]]
                           for j in range(ny)])


def inward_normal(polygon: Sequence[tuple[float, float]], segment: tuple[tuple[float, float], tuple[float, float]]
                  ) -> tuple[float, float]:
    """The unit normal of ``segment`` (on the polygon's boundary) that points into the polygon."""
    from shapely.geometry import Point, Polygon

    (x0, y0), (x1, y1) = segment
    L = math.hypot(x1 - x0, y1 - y0)
    nx, ny = -(y1 - y0) / L, (x1 - x0) / L
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    poly = Polygon(polygon)
    return (nx, ny) if poly.contains(Point(mx + 0.02 * nx, my + 0.02 * ny)) else (-nx, -ny)


def opening_zone(polygon: Sequence[tuple[float, float]], op: Opening, room_id: str) -> tuple[tuple[float, float], ...]:
    """The floor an opening keeps free in room ``room_id``: the segment pushed into the room by the
    door's swing (its width, when the leaf opens into this room) or passage depth, or the window
    depth."""
    if op.kind == "window":
        depth = rules.WINDOW_DEPTH
    else:
        depth = max(op.width, rules.PASSAGE_WIDTH) if op.swing == room_id else rules.PASSAGE_WIDTH
    n = inward_normal(polygon, op.segment)
    (x0, y0), (x1, y1) = op.segment
    return ((x0, y0), (x1, y1), (x1 + n[0] * depth, y1 + n[1] * depth), (x0 + n[0] * depth, y0 + n[1] * depth))


def _cells_in(pts: Sequence[tuple[float, float]], origin: tuple[float, float], grid: float) -> Rect:
    """The whole cells inside the bounding box of ``pts`` (rounded inward)."""
    xs = [(p[0] - origin[0]) / grid for p in pts]
    ys = [(p[1] - origin[1]) / grid for p in pts]
    return (_up(min(xs)), _up(min(ys)), _down(max(xs)), _down(max(ys)))


def _cells_out(pts: Sequence[tuple[float, float]], origin: tuple[float, float], grid: float, nx: int, ny: int) -> Rect:
    xs = [(p[0] - origin[0]) / grid for p in pts]
    ys = [(p[1] - origin[1]) / grid for p in pts]
    return (max(0, _down(min(xs))), max(0, _down(min(ys))), min(nx, _up(max(xs))), min(ny, _up(max(ys))))


def wall_slots(polygon: Sequence[tuple[float, float]], origin: tuple[float, float], grid: float, rotation: int,
               w: int, h: int, slack: int = 0) -> tuple[WallSlot, ...]:
    """Where a ``w x h``-cell box at ``rotation`` stands with its back on an axis-parallel wall.
    The polygon is counter-clockwise (interior on the left of every edge). ``slack`` (cells): the
    relaxation's back may stand that far off the wall and its ends that far past the wall's."""
    bx, by = rules.direction(rotation, "back")
    ox, oy = origin
    out = []
    n = len(polygon)
    for i in range(n):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % n]
        dx, dy = x1 - x0, y1 - y0
        L = math.hypot(dx, dy)
        if L < _EPS:
            continue
        inx, iny = -dy / L, dx / L  # interior normal
        if abs(inx + bx) > 1e-6 or abs(iny + by) > 1e-6:
            continue  # not axis-parallel, or the back would not face this wall
        if by != 0:  # horizontal wall
            lo = _up((min(x0, x1) - ox) / grid)
            hi = _down((max(x0, x1) - ox) / grid) - w
            value = _down((y0 - oy) / grid) - h if by > 0 else _up((y0 - oy) / grid)
            axis = "y"
        else:
            lo = _up((min(y0, y1) - oy) / grid)
            hi = _down((max(y0, y1) - oy) / grid) - h
            value = _down((x0 - ox) / grid) - w if bx > 0 else _up((x0 - ox) / grid)
            axis = "x"
        if hi + 2 * slack >= lo:
            out.append(WallSlot(axis, value, lo - slack, hi + slack, slack))
    return tuple(out)


def access_rects(category: str, width: float, depth: float) -> tuple[FRect, ...]:
    """Local squares of side PASSAGE_WIDTH against the copy's access sides (the sides of its
    clearance requirements, every side when it has none): one centred on a side up to
    2 x PASSAGE_WIDTH long, else one at each end. The walkway model puts one of them inside a
    walkway rectangle (``cpscene.models.layout``): a sufficient condition for the verifier's
    exact reachability test (a disc of that diameter reaches an access side)."""
    p = rules.PASSAGE_WIDTH
    reqs = rules.clearances(category, width)
    sides = [s for req in reqs for s in req.sides] or list(rules.SIDES)
    out: list[FRect] = []
    hw, hd = width / 2, depth / 2
    for side in dict.fromkeys(sides):
        length = width if side in ("front", "back") else depth
        offsets = [0.0] if length <= 2 * p else [-(length - p) / 2, (length - p) / 2]
        for off in offsets:
            if side == "front":
                out.append((off - p / 2, -hd - p, off + p / 2, -hd))
            elif side == "back":
                out.append((off - p / 2, hd, off + p / 2, hd + p))
            elif side == "left":
                out.append((-hw - p, off - p / 2, -hw, off + p / 2))
            else:
                out.append((hw, off - p / 2, hw + p, off + p / 2))
    return tuple(out)


def _shape(width: float, depth: float, rotation: int, reqs: Sequence[rules.Clearance], grid: float,
           polygon: Sequence[tuple[float, float]], origin: tuple[float, float], against: bool,
           access: Sequence[FRect] = (), relax: bool = False) -> Shape:
    """One rotation of a copy. Strict (the default): the box rounds up, the real footprint stands
    flush with its back, zones round outward. Relaxed (``relax``): the box rounds down and sits at
    the footprint's lower-left corner, zones round inward and shrink by one cell at each end, so
    every continuous layout snapped down to the grid is a layout of the relaxed model."""
    ex, ey = rules.extent(width, depth, rotation)
    if relax:
        w, h = max(0, _down(ex / grid)), max(0, _down(ey / grid))
        cx, cy = ex / 2, ey / 2
    else:
        w, h = max(1, _up(ex / grid)), max(1, _up(ey / grid))
        # the real footprint flush with the back side of the rounded box, centred across
        bx, by = rules.direction(rotation, "back")
        cx = w * grid / 2 + bx * (w * grid - ex) / 2
        cy = h * grid / 2 + by * (h * grid - ey) / 2

    def cells(rect: FRect) -> Rect:
        zx0, zy0, zx1, zy1 = rules.rotate_rect(rect, rotation)
        if relax:
            r = (_up((cx + zx0) / grid) + 1, _up((cy + zy0) / grid) + 1, _down((cx + zx1) / grid) - 1,
                 _down((cy + zy1) / grid) - 1)
            return r if r[2] > r[0] and r[3] > r[1] else (0, 0, 0, 0)
        return (_down((cx + zx0) / grid), _down((cy + zy0) / grid), _up((cx + zx1) / grid), _up((cy + zy1) / grid))

    zones = [tuple(cells(rules.side_rect(side, width, depth, req.depth, req.trim)) for side in req.sides) for req in reqs]
    walls = wall_slots(polygon, origin, grid, rotation, w, h, slack=_up(rules.WALL_TOLERANCE / grid) + 2 if relax else 0) \
        if against else ()
    def outside_box(rect: FRect) -> Rect:
        """An access square's cells, kept off the copy's own box (outward rounding could reach
        into it by a cell; the walkway may not)."""
        r = list(cells(rect))
        zx0, zy0, zx1, zy1 = rules.rotate_rect(rect, rotation)
        if cy + zy1 <= cy - ey / 2 + 1e-9:
            r[3] = min(r[3], 0)
        elif cy + zy0 >= cy + ey / 2 - 1e-9:
            r[1] = max(r[1], h)
        elif cx + zx1 <= cx - ex / 2 + 1e-9:
            r[2] = min(r[2], 0)
        else:
            r[0] = max(r[0], w)
        return (r[0], r[1], r[2], r[3])

    return Shape(rotation, w, h, tuple(zones), walls, (cx, cy), tuple(outside_box(rect) for rect in access))


def _symmetric(category: str, reqs: Sequence[rules.Clearance]) -> bool:
    """A footprint whose rotations by 180 degrees are indistinguishable to the model."""
    return not reqs and category not in {s for s, _, _ in rules.RELATION_KINDS} | {t for _, t, _ in rules.RELATION_KINDS}


#: the modes of :func:`build_spec`.
MODES = ("strict", "relaxed", "footprint")


def _coarse(p: object, catalog: object) -> str:
    try:
        return catalog.get(p.instance_id).category  # type: ignore[attr-defined]
    except KeyError:
        return p.category  # type: ignore[attr-defined]


def build_spec(room: RoomProblem, scene: RoomScene, grid: float = GRID_M, reach: bool = True,
               mode: str = "strict", corridors: int = 3) -> RoomSpec:
    """The layout problem of ``room`` for the placements of ``scene``.

    ``mode="strict"``: every grid answer is a continuous answer (the layout the stage returns);
    ``reach`` adds the walkway: ``corridors`` free rectangles at least PASSAGE_WIDTH wide, linked to
    each other and to every door, holding one access square of every copy.
    ``mode="relaxed"``: a relaxation for proofs of infeasibility: boxes round down, the floor
    outside the room is only the cells wholly outside it, door and window zones and clearances
    round inward, wall slots widen by WALL_TOLERANCE, no walkway or relations: when it is infeasible, no continuous
    layout meets the verifier's rules. ``mode="footprint"``: the relaxation without clearances
    and windows, which only gets easier for smaller footprints (its proofs extend to every larger
    instance)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    relax = mode != "strict"
    reach = reach and not relax
    from cpscene.catalog import load_catalog
    from cpscene.layout.fixtures import fixtures_for
    from cpscene.vocab import NON_FLOOR_CATEGORIES

    catalog = load_catalog()
    pts = tuple((float(x), float(y)) for x, y in room.polygon)
    minx, miny = min(p[0] for p in pts), min(p[1] for p in pts)
    maxx, maxy = max(p[0] for p in pts), max(p[1] for p in pts)
    origin = (minx, miny)
    nx, ny = max(1, _up((maxx - minx) / grid)), max(1, _up((maxy - miny) / grid))
    outside = outside_cells(pts, origin, grid, nx, ny, wholly=relax)
    obstacles = [Obstacle(f"outside{k}", "outside", r) for k, r in enumerate(outside)]
    for op in room.openings:
        if mode == "footprint" and op.kind == "window":
            continue
        zone = opening_zone(pts, op, room.room_id)
        rect = _cells_in(zone, origin, grid) if relax else _cells_out(zone, origin, grid, nx, ny)
        if rect[2] > rect[0] and rect[3] > rect[1]:
            obstacles.append(Obstacle(op.id, op.kind, rect, zone, op.sill))
    items: list[ItemSpec] = []
    others: list[tuple[str, int, str, float, float, float]] = []
    # the placements, then the room's fixtures (cpscene.layout.fixtures: counters, sinks, showers)
    objects: list[tuple[str, str, int, str, bool, tuple[float, float, float]]] = []
    for p in scene.placements:
        if p.theta <= 0 or p.instance_id is None:
            continue
        try:
            inst = catalog.get(p.instance_id)
            objects.append((p.category, inst.category, p.theta, p.instance_id, inst.floor,
                            (inst.width, inst.depth, inst.height)))
        except KeyError:
            opt = next((i for s in room.categories if s.category == p.category for i in s.instances
                        if i.id == p.instance_id), None)
            if opt is not None:
                objects.append((p.category, p.category, p.theta, p.instance_id, opt.floor,
                                (opt.width, opt.depth, opt.height)))
    objects.extend((f.name, f.name, 1, f.instance_id, f.support == "floor", (f.width, f.depth, f.height))
                   for f in fixtures_for(room, scene.fixture_step))
    for token, category, theta, instance_id, floor, wdh in objects:
        if not floor or category in NON_FLOOR_CATEGORIES:
            others.extend((token, k, instance_id, *wdh) for k in range(theta))
            continue
        reqs = rules.clearances(category, wdh[0]) if mode != "footprint" else ()
        against = rules.against_wall(category) and (mode != "footprint")
        # a copy whose clearance admits seats is reached through one of the room's seats (the
        # verifier's seats_of); the walkway then only needs the seats' access squares
        exempt_cats = {c for r in reqs for c in r.exempt}
        seated = bool(exempt_cats) and any(_coarse(q, catalog) in exempt_cats for q in scene.placements if q.theta > 0)
        access = access_rects(category, wdh[0], wdh[1]) if reach and not seated else ()
        rots = (0, 90) if _symmetric(category, reqs) else (0, 90, 180, 270)
        shapes = tuple(_shape(wdh[0], wdh[1], r, reqs, grid, pts, origin, against, access, relax) for r in rots)
        if against and not any(s.walls for s in shapes):
            against = False  # no axis-parallel wall long enough: the category stands free here
            shapes = tuple(_shape(wdh[0], wdh[1], r, reqs, grid, pts, origin, False, access, relax) for r in rots)
        exempt = tuple(r.exempt for r in reqs)
        for k in range(theta):
            items.append(ItemSpec(f"{token}#{k}", token, category, k, instance_id, *wdh, shapes, exempt, against))
    rels = []
    if relax:
        return RoomSpec(room.room_id, pts, origin, grid, nx, ny, tuple(obstacles), tuple(items), (),
                        tuple(room.openings), tuple(others))
    entries = []
    for op in room.openings:
        if op.kind == "door":
            n = inward_normal(pts, op.segment)
            (x0, y0), (x1, y1) = op.segment
            mx, my = (x0 + x1) / 2, (y0 + y1) / 2
            half = rules.PASSAGE_WIDTH / 2
            ux, uy = (x1 - x0) / op.width, (y1 - y0) / op.width
            sq = [(mx + a * ux * half + b * n[0] * rules.PASSAGE_WIDTH, my + a * uy * half + b * n[1] * rules.PASSAGE_WIDTH)
                  for a in (-1, 1) for b in (0, 1)]
            entries.append(_cells_out(sq, origin, grid, nx, ny))
    # one relation per (subject copy, kind) over the targets of every relation of that kind: a chair
    # sits at the desk or at the dining table; a token naming its target ("desk_chair",
    # "dining_chair") keeps to targets of that name
    by_kind: dict[tuple[int, str], list[tuple[int, rules.Relation]]] = {}
    for rel in rules.relations():
        for i, it in enumerate(items):
            if it.category != rel.subject:
                continue
            for j, jt in enumerate(items):
                if jt.category == rel.target and j != i:
                    by_kind.setdefault((i, rel.kind), []).append((j, rel))
    for (i, _kind), pairs in sorted(by_kind.items()):
        stem = items[i].token.split("_")[0]
        named = [(j, r) for j, r in pairs if r.target.split("_")[0] == stem]
        pairs = named or pairs
        rels.append(RelationSpec(pairs[0][1], (i,), tuple(j for j, _ in pairs), tuple(r.gap for _, r in pairs)))
    return RoomSpec(room.room_id, pts, origin, grid, nx, ny, tuple(obstacles), tuple(items), tuple(rels),
                    tuple(room.openings), tuple(others), tuple(entries), corridors if reach else 0)


__all__ = ["GRID_M", "MODES", "disjoint", "ItemSpec", "Obstacle", "RelationSpec", "RoomSpec", "Shape", "WallSlot", "build_spec",
           "inward_normal", "opening_zone", "outside_cells", "wall_slots"]
