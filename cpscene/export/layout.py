"""The positions of the chosen objects for display: the layout stage's poses where a room is
arranged, else an *indicative* packing.

A room whose ``RoomScene.arrangement`` is ``"solved"`` (or ``"sampled: ..."``) takes its copies' poses from the layout
stage (``cpscene.models.layout``; ``RoomLayout.arranged`` is True). A room without a layout (the
layout stage off, or the room proven infeasible or undecided) still needs positions to be drawn,
so this module packs the copies of such a room with a simple
deterministic first-fit: copies sorted by (floor-standing first, footprint area descending,
category, copy number), each put at the lowest, then left-most candidate corner (the room's
vertex coordinates and the far edges of copies already placed, plus a 0.25 m grid) where its
axis-aligned rectangle - as given or turned by 90 degrees - lies inside the room polygon,
shrunk by a small wall margin, and keeps a small gap to every copy placed before. A copy
that finds no such spot is put at the room's pole of inaccessibility with ``fits = False``
(the plan draws it hatched). The same inputs always give the same arrangement.

The *main finish* of an object is the finish of the first part class of its instance
(``InstanceOption.classes[0]``); it colours the object in the plan and the GLB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cpscene.problem import Colour, FinishOption, InstanceOption, Problem, RoomProblem
from cpscene.scene import Pose, RoomScene, Scene

#: distance kept from the walls (m).
WALL_MARGIN = 0.05
#: gap kept between two copies (m).
GAP = 0.05
#: spacing of the fallback candidate grid (m).
GRID = 0.25
#: grey used for an object whose main finish cannot be resolved.
UNKNOWN_RGB = (0.6, 0.6, 0.6)
#: height (m) of the top of a wall-mounted object in the indicative poses (wall art, a television
#: without a stand).
WALL_TOP = 1.8
#: ``RoomScene.arrangement`` of rooms whose poses come from this display packing.
ARRANGEMENT_INDICATIVE = "indicative"
#: categories a television stands on, in order of preference (the first chosen copy is used; a fine
#: category such as ``dresser_low`` counts as its coarse one). In the iTHOR scenes televisions stand
#: on dressers and TV stands most often (their ``parentReceptacles``).
TV_SUPPORTS = ("tv_stand", "dresser", "shelving_unit_low")


@dataclass(frozen=True)
class FinishInfo:
    cls: str
    name: str
    tone: str
    colour: Colour | None


@dataclass(frozen=True)
class Item:
    """One object copy with its indicative position."""

    room_id: str
    category: str
    copy: int
    instance_id: str
    width: float
    depth: float
    height: float
    floor: bool
    finishes: tuple[FinishInfo, ...]
    #: centre of the footprint on the plan (m).
    x: float
    y: float
    #: True when the footprint is turned by 90 degrees (the plan extent is depth x width).
    rotated: bool
    #: False when the packing found no free spot (the copy overlaps others or the walls).
    fits: bool
    #: the pose's rotation (degrees counter-clockwise; 0 or 90 in the display packing) and the
    #: height of the copy's underside (m).
    rotation: int = 0
    elevation: float = 0.0
    #: a fixture (``cpscene.layout.fixtures``): "asset" (a wheel asset) or "zone" (a reserved zone
    #: without an asset); "" for a placed object.
    fixture: str = ""

    @property
    def extent(self) -> tuple[float, float]:
        """(x extent, y extent) on the plan."""
        return (self.depth, self.width) if self.rotated else (self.width, self.depth)

    @property
    def main_rgb(self) -> tuple[float, float, float]:
        for f in self.finishes:
            if f.colour is not None:
                return f.colour.rgb
        return UNKNOWN_RGB

    @property
    def node_name(self) -> str:
        return f"obj:{self.room_id}:{self.category}:{self.copy}"


@dataclass(frozen=True)
class RoomLayout:
    room_id: str
    items: tuple[Item, ...] = field(default_factory=tuple)
    #: True when the items are the layout stage's poses, False for the display packing.
    arranged: bool = False
    #: the room's ``RoomScene.arrangement`` ("solved", "none" or why there is no layout).
    arrangement: str = "none"


def _finish_lookup(room: RoomProblem) -> dict[tuple[str, str], FinishOption]:
    out: dict[tuple[str, str], FinishOption] = {}
    for cls, fs in room.finishes.items():
        for f in fs:
            out[(cls, f.name)] = f
    return out


def instance_option(room: RoomProblem, category: str, instance_id: str | None) -> InstanceOption | None:
    """The option of ``instance_id`` in ``room``'s slot of ``category`` (None when absent)."""
    if instance_id is None:
        return None
    for s in room.categories:
        if s.category == category:
            for i in s.instances:
                if i.id == instance_id:
                    return i
    return None


def finish_infos(room: RoomProblem, inst: InstanceOption, finishes: dict[str, str]) -> tuple[FinishInfo, ...]:
    """The chosen finish of every part class of ``inst``, in the instance's class order."""
    lookup = _finish_lookup(room)
    out = []
    classes = list(inst.classes) + sorted(k for k in finishes if k not in inst.classes)
    for cls in classes:
        name = finishes.get(cls)
        if name is None:
            continue
        f = lookup.get((cls, name))
        out.append(FinishInfo(cls, name, f.tone if f else "", f.colour if f else None))
    return tuple(out)


def _copies(room: RoomProblem, scene: Scene) -> list[tuple[InstanceOption, str, int, tuple[FinishInfo, ...]]]:
    rs = scene.room(room.room_id)
    out: list[tuple[InstanceOption, str, int, tuple[FinishInfo, ...]]] = []
    if rs is None:
        return out
    for p in rs.placements:
        inst = instance_option(room, p.category, p.instance_id)
        if inst is None or p.theta <= 0:
            continue
        infos = finish_infos(room, inst, dict(p.finishes))
        for k in range(p.theta):
            out.append((inst, p.category, k, infos))
    return out


def _pack_room(room: RoomProblem, scene: Scene) -> RoomLayout:
    from shapely.geometry import Polygon, box
    from shapely.ops import polylabel
    from shapely.prepared import prep

    poly = Polygon(room.polygon)
    inner = poly.buffer(-WALL_MARGIN, join_style="mitre")
    if inner.is_empty or inner.area <= 0:
        inner = poly
    inner_p = prep(inner)
    minx, miny, maxx, maxy = inner.bounds
    vx = sorted({round(x, 6) for x, _ in inner.exterior.coords})
    vy = sorted({round(y, 6) for _, y in inner.exterior.coords})
    grid_x = [minx + i * GRID for i in range(int((maxx - minx) / GRID) + 1)]
    grid_y = [miny + i * GRID for i in range(int((maxy - miny) / GRID) + 1)]
    copies = _copies(room, scene)
    copies.sort(key=lambda c: (not c[0].floor, -c[0].area, c[1], c[2]))
    placed: list[tuple[float, float, float, float]] = []  # boxes grown by GAP / 2: x0, y0, x1, y1
    edges_x: set[float] = set()
    edges_y: set[float] = set()
    items: list[Item] = []
    pole = polylabel(inner, tolerance=0.05) if inner.geom_type == "Polygon" else inner.representative_point()
    for inst, cat, k, infos in copies:
        xs = sorted(set(vx) | set(grid_x) | edges_x)
        ys = sorted(set(vy) | set(grid_y) | edges_y)
        spot: tuple[float, float, bool] | None = None
        for y in ys:
            for x in xs:
                for rotated in (False, True):
                    ex, ey = (inst.depth, inst.width) if rotated else (inst.width, inst.depth)
                    if x + ex > maxx + 1e-9 or y + ey > maxy + 1e-9:
                        continue
                    # the overlap test in plain arithmetic first (the shapely one dominated
                    # exporting buildings), the containment in the room after it
                    if any((min(x + ex, o[2]) - max(x, o[0])) > 0 and (min(y + ey, o[3]) - max(y, o[1])) > 0
                           and (min(x + ex, o[2]) - max(x, o[0])) * (min(y + ey, o[3]) - max(y, o[1])) > 1e-9
                           for o in placed):
                        continue
                    if not inner_p.contains(box(x, y, x + ex, y + ey)):
                        continue
                    spot = (x, y, rotated)
                    break
                if spot:
                    break
            if spot:
                break
        if spot is None:
            rotated = False
            cx, cy = float(pole.x), float(pole.y)
            fits = False
        else:
            x, y, rotated = spot
            ex, ey = (inst.depth, inst.width) if rotated else (inst.width, inst.depth)
            cx, cy = x + ex / 2.0, y + ey / 2.0
            fits = True
            placed.append((x - GAP / 2, y - GAP / 2, x + ex + GAP / 2, y + ey + GAP / 2))
            edges_x.add(round(x + ex + GAP, 6))
            edges_y.add(round(y + ey + GAP, 6))
        items.append(
            Item(
                room_id=room.room_id,
                category=cat,
                copy=k,
                instance_id=inst.id,
                width=inst.width,
                depth=inst.depth,
                height=inst.height,
                floor=inst.floor,
                finishes=infos,
                x=round(cx, 4),
                y=round(cy, 4),
                rotated=rotated,
                fits=fits,
            )
        )
    items.sort(key=lambda it: (it.category, it.copy))
    return RoomLayout(room.room_id, tuple(items))


def _posed_room(room: RoomProblem, scene: Scene) -> RoomLayout | None:
    """The layout stage's poses of the room as items, or None when the room is not arranged."""
    from cpscene.scene import is_arranged

    rs = scene.room(room.room_id)
    if rs is None or not is_arranged(rs.arrangement):
        return None
    by_key = {(q.category, q.copy): q for q in rs.poses}
    items = []
    for inst, cat, k, infos in _copies(room, scene):
        q = by_key.get((cat, k))
        if q is None:
            return None
        items.append(Item(room.room_id, cat, k, inst.id, inst.width, inst.depth, inst.height, inst.floor, infos,
                          round(q.x, 4), round(q.y, 4), q.rotation % 180 == 90, True, q.rotation, q.elevation))
    items.extend(fixture_items(room, rs.poses))
    items.sort(key=lambda it: (it.category, it.copy))
    return RoomLayout(room.room_id, tuple(items), True, rs.arrangement)


def fixture_items(room: RoomProblem, poses: tuple[Pose, ...]) -> list[Item]:
    """The fixtures among ``poses`` (counters, sinks, shower zones) as items."""
    from cpscene.layout.fixtures import fixture_finish, fixture_instance
    from cpscene.vocab import FIXTURES

    out = []
    for q in poses:
        inst = fixture_instance(q.instance_id) if q.category in FIXTURES else None
        if inst is None:
            continue
        f = fixture_finish(q.category)
        infos = (FinishInfo(f.cls, f.name, f.tone, f.colour),) if f is not None else ()
        out.append(Item(room.room_id, q.category, q.copy, inst.id, inst.width, inst.depth, inst.height,
                        q.support == "floor", infos, round(q.x, 4), round(q.y, 4), q.rotation % 180 == 90, True,
                        q.rotation, q.elevation, "zone" if inst.id.startswith("zone:") else "asset"))
    return out


#: the packings of the last rooms asked for, by (id(room), id(its RoomScene)) with both objects
#: (which keeps the ids valid): the plan, the GLB and scene.json of one answer share them.
_PACKED: dict[tuple[int, int], tuple[RoomProblem, Any, RoomLayout]] = {}
_PACKED_MAX = 4096


def _packed(room: RoomProblem, scene: Scene) -> RoomLayout:
    rs = scene.room(room.room_id)
    key = (id(room), id(rs))
    hit = _PACKED.get(key)
    if hit is None or hit[0] is not room or hit[1] is not rs:
        if len(_PACKED) >= _PACKED_MAX:
            _PACKED.clear()
        hit = _PACKED[key] = (room, rs, _pack_room(room, scene))
    return hit[2]


def arrange(problem: Problem, scene: Scene) -> dict[str, RoomLayout]:
    """Room id -> the positions of its object copies: the layout stage's poses for an arranged
    room, else the indicative packing (deterministic; memoised per room answer)."""
    out = {}
    for room in problem.rooms:
        posed = _posed_room(room, scene)
        if posed is None:
            rs = scene.room(room.room_id)
            packed = _packed(room, scene)
            posed = RoomLayout(packed.room_id, packed.items, False, rs.arrangement if rs else "none")
        out[room.room_id] = posed
    return out


def indicative_poses(problem: Problem, scene: Scene) -> Scene:
    """``scene`` with a :class:`~cpscene.scene.Pose` for every copy of the rooms that have none.

    This is the permanent fallback for rooms without a solved layout: the copies of the display
    packing (:func:`arrange`) become poses (``rotation`` 0, or 90 where the packing turned the
    footprint, plus 180 when that puts the copy's back to the nearer wall: :func:`back_to_wall`),
    and the room's ``arrangement`` is ``"indicative"``. Non-floor objects get a support:
    a television stands on the first chosen :data:`TV_SUPPORTS` copy (at its centre, turned with it,
    ``elevation`` = the support's height), else it hangs, like wall art, with its top at
    :data:`WALL_TOP` (``support = "wall"``) on the axis-parallel wall nearest to its packing spot, its
    back against the wall and its front facing into the room (:func:`hang_on_wall`). Rooms that already
    have poses are returned unchanged.
    """
    rooms: list[RoomScene] = []
    layouts: dict[str, RoomLayout] | None = None
    for rs in scene.rooms:
        if rs.poses:
            rooms.append(rs)
            continue
        if layouts is None:
            layouts = arrange(problem, scene)
        layout = layouts.get(rs.room_id)
        items = layout.items if layout is not None else ()
        polygon = next((r.polygon for r in problem.rooms if r.room_id == rs.room_id), ())
        poses = {(it.category, it.copy): _item_pose(it, polygon) for it in items}
        for it in items:
            if not it.floor and it.category == "television":
                stand = next((poses[(c, k)] for s in TV_SUPPORTS for (c, k) in sorted(poses)
                              if k == 0 and (c == s or c.startswith(s + "_"))), None)
                if stand is not None:
                    height = next(i.height for i in items if (i.category, i.copy) == (stand.category, 0))
                    poses[(it.category, it.copy)] = Pose(it.category, it.copy, it.instance_id, stand.x, stand.y,
                                                         stand.rotation, f"{stand.category}#0", height)
        ordered = tuple(poses[(it.category, it.copy)] for it in items)
        rooms.append(RoomScene(rs.room_id, rs.list_id, rs.placements, ordered,
                               ARRANGEMENT_INDICATIVE if ordered else rs.arrangement))
    return Scene(tuple(rooms))


def _item_pose(it: Item, polygon: tuple[tuple[float, float], ...]) -> Pose:
    rotation = 90 if it.rotated else 0
    if it.floor:
        return Pose(it.category, it.copy, it.instance_id, it.x, it.y, back_to_wall(polygon, it, rotation))
    x, y, rotation = hang_on_wall(polygon, it.x, it.y, it.width, it.depth) or (it.x, it.y, rotation)
    return Pose(it.category, it.copy, it.instance_id, x, y, rotation, "wall", max(0.0, WALL_TOP - it.height))


def back_to_wall(polygon: tuple[tuple[float, float], ...], it: Item, rotation: int) -> int:
    """``rotation`` or ``rotation + 180`` (the same footprint), whichever puts the copy's back (the side
    opposite its front, which faces -y at rotation 0) towards the nearer wall straight behind it: the
    nearest axis-parallel room edge facing that side and overlapping the footprint's extent along it.
    Ties, and sides with no such wall, keep ``rotation``."""
    ex, ey = it.extent
    x0, x1, y0, y1 = it.x - ex / 2, it.x + ex / 2, it.y - ey / 2, it.y + ey / 2
    n = len(polygon)
    gaps = {"+x": math.inf, "-x": math.inf, "+y": math.inf, "-y": math.inf}
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        if abs(ay - by) <= 1e-9 and min(ax, bx) < x1 and max(ax, bx) > x0:  # horizontal, spans the copy
            if ay >= y1 - 1e-9:
                gaps["+y"] = min(gaps["+y"], ay - y1)
            if ay <= y0 + 1e-9:
                gaps["-y"] = min(gaps["-y"], y0 - ay)
        if abs(ax - bx) <= 1e-9 and min(ay, by) < y1 and max(ay, by) > y0:  # vertical
            if ax >= x1 - 1e-9:
                gaps["+x"] = min(gaps["+x"], ax - x1)
            if ax <= x0 + 1e-9:
                gaps["-x"] = min(gaps["-x"], x0 - ax)
    back, turned = ("+y", "-y") if rotation % 180 == 0 else ("-x", "+x")
    if rotation in (180, 270):
        back, turned = turned, back
    return (rotation + 180) % 360 if gaps[turned] < gaps[back] - 1e-9 else rotation


#: pose rotation whose front faces the inward normal (x, y) of a wall.
_FACING = {(0, -1): 0, (1, 0): 90, (0, 1): 180, (-1, 0): 270}
#: gap (m) between a hung object's back and its wall.
WALL_GAP = 0.01


def hang_on_wall(
    polygon: tuple[tuple[float, float], ...], x: float, y: float, width: float, depth: float
) -> tuple[float, float, int] | None:
    """(x, y, rotation) of a ``width`` x ``depth`` object hung on the axis-parallel edge of the
    counter-clockwise ``polygon`` nearest to (x, y) that is at least ``width`` long: its centre
    ``depth / 2 + WALL_GAP`` from the wall, its width along it, its front facing into the room. None
    when no edge qualifies."""
    best: tuple[float, int, float, float, int] | None = None
    n = len(polygon)
    for i in range(n):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % n]
        length = math.hypot(x1 - x0, y1 - y0)
        if length < width or (abs(x1 - x0) > 1e-9 and abs(y1 - y0) > 1e-9):
            continue
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        nx, ny = -uy, ux  # inward: the interior is on the left of a counter-clockwise edge
        t = min(max((x - x0) * ux + (y - y0) * uy, width / 2), length - width / 2)
        px, py = x0 + ux * t, y0 + uy * t
        off = depth / 2 + WALL_GAP
        cand = (math.hypot(x - px, y - py), i, px + nx * off, py + ny * off, _FACING[(round(nx), round(ny))])
        if best is None or cand[:2] < best[:2]:
            best = cand
    return None if best is None else (round(best[2], 4), round(best[3], 4), best[4])


def hex_of(rgb: tuple[float, float, float]) -> str:
    r, g, b = (max(0, min(255, int(round(c * 255)))) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


__all__ = [
    "ARRANGEMENT_INDICATIVE",
    "TV_SUPPORTS",
    "WALL_TOP",
    "FinishInfo",
    "Item",
    "RoomLayout",
    "arrange",
    "back_to_wall",
    "finish_infos",
    "hang_on_wall",
    "hex_of",
    "fixture_items",
    "indicative_poses",
    "instance_option",
]
