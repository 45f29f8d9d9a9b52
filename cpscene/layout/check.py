"""Exact geometry checks of an arranged room (no ortools; shapely on the continuous plan).

:func:`check_room` returns every :class:`LayoutViolation` of a room's poses: ``pose_missing`` /
``pose_extra`` / ``pose_instance`` (the poses do not match the placements and the room's fixtures,
``cpscene.layout.fixtures``), ``outside`` (a
footprint leaves the room polygon), ``overlap`` (two footprints intersect), ``clearance`` (no
alternative of a clearance requirement is free and inside the room), ``door_blocked`` (a footprint
in a door's swing or passage zone, or the door's entry not reachable), ``window_blocked`` (a copy
taller than the sill in front of a window), ``not_against_wall`` (the back of a category that
stands against a wall is off the walls), ``unreachable`` (no free path at least
``PASSAGE_WIDTH`` wide from a door to the copy's access side) and ``support`` (a television off
its support, wall art off the wall or over an opening). Each names the room, the copies
(``category#copy``) and the amount (m2 of overlap, m of distance).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cpscene.layout import rules
from cpscene.problem import RoomProblem
from cpscene.scene import Pose, RoomScene

#: areas below this (m2) and distances below this (m) are rounding, not violations.
AREA_TOL = 1e-6
DIST_TOL = 1e-6


@dataclass(frozen=True)
class LayoutViolation:
    room_id: str
    code: str
    objects: tuple[str, ...]
    amount: float
    message: str


@dataclass(frozen=True)
class Footprint:
    key: str
    category: str
    pose: Pose
    width: float
    depth: float
    height: float
    floor: bool
    polygon: Any

    def local_rect(self, rect: tuple[float, float, float, float]) -> Any:
        from shapely.geometry import box

        x0, y0, x1, y1 = rules.rotate_rect(rect, self.pose.rotation)
        return box(self.pose.x + x0, self.pose.y + y0, self.pose.x + x1, self.pose.y + y1)

    def side(self, side: str) -> Any:
        """The segment of ``side`` of the footprint on the plan."""
        from shapely.geometry import LineString

        hw, hd = self.width / 2, self.depth / 2
        ends = {"front": ((-hw, -hd), (hw, -hd)), "back": ((-hw, hd), (hw, hd)),
                "left": ((-hw, -hd), (-hw, hd)), "right": ((hw, -hd), (hw, hd))}[side]
        pts = []
        for lx, ly in ends:
            x, y = lx, ly
            for _ in range((self.pose.rotation // 90) % 4):
                x, y = -y, x
            pts.append((self.pose.x + x, self.pose.y + y))
        return LineString(pts)


def footprints(room: RoomProblem, rs: RoomScene) -> list[Footprint]:
    """The footprint of every pose, with the catalog's coarse category and dimensions."""
    from cpscene.catalog import load_catalog
    from cpscene.layout.fixtures import fixture_instance
    from cpscene.vocab import NON_FLOOR_CATEGORIES

    catalog = load_catalog()
    out = []
    for q in rs.poses:
        try:
            inst = catalog.get(q.instance_id)
            cat, w, d, h, floor = inst.category, inst.width, inst.depth, inst.height, inst.floor
        except KeyError:
            opt = next((i for s in room.categories for i in s.instances if i.id == q.instance_id), None) \
                or fixture_instance(q.instance_id)
            if opt is None:
                continue
            cat, w, d, h, floor = q.category, opt.width, opt.depth, opt.height, opt.floor
        floor = floor and cat not in NON_FLOOR_CATEGORIES and q.support == "floor"
        fp = Footprint(f"{q.category}#{q.copy}", cat, q, w, d, h, floor, None)
        out.append(Footprint(fp.key, cat, q, w, d, h, floor, fp.local_rect((-w / 2, -d / 2, w / 2, d / 2))))
    return out


def _opening_zones(room: RoomProblem) -> list[tuple[Any, Any]]:
    from shapely.geometry import Polygon

    from cpscene.layout.spec import opening_zone

    return [(op, Polygon(opening_zone(room.polygon, op, room.room_id))) for op in room.openings]


def _has_wall_for(polygon: Any, length: float) -> bool:
    """Whether the room has an axis-parallel wall at least ``length`` long (the layout model
    requires a back on a wall only then)."""
    pts = list(polygon)
    for i in range(len(pts)):
        (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % len(pts)]
        if (abs(x0 - x1) < 1e-9 or abs(y0 - y1) < 1e-9) and abs(x1 - x0) + abs(y1 - y0) >= length - 1e-9:
            return True
    return False


def check_room(room: RoomProblem, rs: RoomScene) -> list[LayoutViolation]:
    """Every geometry violation of the arranged room ``rs`` (empty when it is sound)."""
    from shapely.geometry import Polygon

    from cpscene.layout.fixtures import expected as expected_fixtures

    rid = room.room_id
    out: list[LayoutViolation] = []

    def bad(code: str, objs: tuple[str, ...], amount: float, msg: str) -> None:
        out.append(LayoutViolation(rid, code, objs, float(amount), f"room {rid}: {msg}"))

    want = {(p.category, k): p.instance_id for p in rs.placements if p.theta > 0 and p.instance_id for k in range(p.theta)}
    want.update(expected_fixtures(room, rs.fixture_step))  # the room's counters, sinks and showers (cpscene.layout.fixtures)
    have = {(q.category, q.copy): q for q in rs.poses}
    for key, inst in sorted(want.items()):
        if key not in have:
            bad("pose_missing", (f"{key[0]}#{key[1]}",), 0.0, f"{key[0]}#{key[1]} has no pose")
        elif have[key].instance_id != inst:
            bad("pose_instance", (f"{key[0]}#{key[1]}",), 0.0,
                f"{key[0]}#{key[1]} is posed as {have[key].instance_id}, placed as {inst}")
    for key in sorted(set(have) - set(want)):
        bad("pose_extra", (f"{key[0]}#{key[1]}",), 0.0, f"{key[0]}#{key[1]} has a pose but no placement")
    poly = Polygon(room.polygon)
    fps = footprints(room, rs)
    floor = [f for f in fps if f.floor]
    for f in floor:
        a = f.polygon.difference(poly).area
        if a > AREA_TOL:
            bad("outside", (f.key,), a, f"{f.key} stands {a:.4f} m2 outside the room")
    for i, f in enumerate(floor):
        for g in floor[i + 1:]:
            a = f.polygon.intersection(g.polygon).area
            if a > AREA_TOL:
                bad("overlap", (f.key, g.key), a, f"{f.key} and {g.key} overlap by {a:.4f} m2")
    for f in floor:
        for req in rules.clearances(f.category, f.width):
            blocked = []
            for side in req.sides:
                z = f.local_rect(rules.side_rect(side, f.width, f.depth, req.depth, req.trim))
                a = z.difference(poly).area + sum(z.intersection(g.polygon).area for g in floor
                                                  if g is not f and g.category not in req.exempt)
                blocked.append((a, side))
            a, side = min(blocked)
            if a > AREA_TOL:
                bad("clearance", (f.key,), a, f"{f.key} needs {req.depth} m free on its {' or '.join(req.sides)} "
                    f"side; the freest ({side}) is blocked by {a:.4f} m2")
    zones = _opening_zones(room)
    for op, z in zones:
        for f in floor:
            if op.kind == "window" and f.height <= op.sill:
                continue
            a = f.polygon.intersection(z).area
            if a > AREA_TOL:
                code = "door_blocked" if op.kind == "door" else "window_blocked"
                bad(code, (f.key, op.id), a, f"{f.key} stands {a:.4f} m2 in the zone of {op.kind} {op.id}")
    for f in floor:
        if not rules.against_wall(f.category) or not _has_wall_for(room.polygon, min(f.width, f.depth)):
            continue
        dist = max(poly.exterior.distance(f.side("back").interpolate(t, normalized=True)) for t in (0.0, 0.5, 1.0))
        if dist > rules.WALL_TOLERANCE:
            bad("not_against_wall", (f.key,), dist, f"{f.key} stands {dist:.3f} m off the wall "
                f"(its category stands against a wall; tolerance {rules.WALL_TOLERANCE} m)")
    out.extend(reachability(room, floor))
    out.extend(_mounted(room, fps, poly, zones))
    return out


@dataclass(frozen=True)
class Walkable:
    """Where a disc of diameter PASSAGE_WIDTH fits in the free floor (``parts``, its centres'
    connected regions), which of them it reaches from a door (``reached``), and the doors whose
    entry it cannot reach."""

    parts: tuple[Any, ...]
    reached: tuple[Any, ...]
    blocked_doors: tuple[str, ...]
    doors: int


def walkable(room: RoomProblem, floor: list[Footprint]) -> Walkable:
    """The :class:`Walkable` of the room with ``floor`` footprints. Without doors the room's
    largest free region stands for the entrance."""
    from shapely.geometry import Point, Polygon
    from shapely.ops import unary_union

    from cpscene.layout.spec import inward_normal

    r = rules.PASSAGE_WIDTH / 2
    poly = Polygon(room.polygon)
    free = poly.difference(unary_union([f.polygon for f in floor])) if floor else poly
    centres = free.buffer(-r + 1e-7)  # where a disc of radius r fits (a hair of slack for exact fits)
    parts = tuple(g for g in getattr(centres, "geoms", [centres]) if not g.is_empty)
    doors = [op for op in room.openings if op.kind == "door"]
    reached: list[Any] = []
    blocked = []
    for op in doors:
        n = inward_normal(room.polygon, op.segment)
        (x0, y0), (x1, y1) = op.segment
        entry = Point((x0 + x1) / 2 + n[0] * (r + 1e-3), (y0 + y1) / 2 + n[1] * (r + 1e-3))
        hit = [g for g in parts if g.distance(entry) <= 1e-3]
        if not hit:
            blocked.append(op.id)
        reached.extend(g for g in hit if all(g is not h for h in reached))
    if not doors and parts:
        reached = [max(parts, key=lambda g: g.area)]
    return Walkable(parts, tuple(reached), tuple(blocked), len(doors))


def access_sides(f: Footprint) -> list[str]:
    """The sides a person reaches the copy from: its clearances' sides, else every side (a copy
    with seats in its clearance is also reached through a reachable seat, :func:`seats_of`)."""
    return [s for req in rules.clearances(f.category, f.width) for s in req.sides] or list(rules.SIDES)


def reachability(room: RoomProblem, floor: list[Footprint]) -> list[LayoutViolation]:
    """``unreachable`` for every floor copy whose access sides (:func:`access_sides`) no disc of
    diameter ``PASSAGE_WIDTH`` reaches from a door through free floor; ``door_blocked`` for a door
    whose entry no such disc fits in. Without doors the room's largest free region stands for
    the entrance."""
    from shapely.ops import unary_union

    rid = room.room_id
    r = rules.PASSAGE_WIDTH / 2
    wk = walkable(room, floor)
    out = [LayoutViolation(rid, "door_blocked", (d,), 0.0, f"room {rid}: no {rules.PASSAGE_WIDTH} m wide way in "
                           f"through door {d}") for d in wk.blocked_doors]
    if not wk.reached:
        return out + ([LayoutViolation(rid, "unreachable", tuple(f.key for f in floor), 0.0,
                                       f"room {rid}: no free floor {rules.PASSAGE_WIDTH} m wide to walk on")]
                      if floor else [])
    walk = unary_union(wk.reached).buffer(r + 1e-4)
    direct = {f.key for f in floor if any(walk.intersects(f.side(s)) for s in access_sides(f))}
    for f in floor:
        sides = access_sides(f)
        if f.key not in direct and not any(g.key in direct for g in seats_of(f, floor)):
            dist = min(walk.distance(f.side(s)) for s in sides)
            out.append(LayoutViolation(rid, "unreachable", (f.key,), dist,
                                       f"room {rid}: {f.key} cannot be reached through free floor "
                                       f"{rules.PASSAGE_WIDTH} m wide from {'a door' if wk.doors else 'the room'} "
                                       f"(its {'/'.join(sides)} side is {dist:.2f} m from the walkable area)"))
    return out


def seats_of(f: Footprint, floor: list[Footprint]) -> list[Footprint]:
    """The copies that stand in ``f``'s clearances by exemption (the chairs at a desk or table):
    a person reaches ``f`` by pulling one of them out, so ``f`` is reachable when one of them is."""
    zones = [f.local_rect(rules.side_rect(side, f.width, f.depth, req.depth, req.trim))
             for req in rules.clearances(f.category, f.width) for side in req.sides]
    exempt = {c for req in rules.clearances(f.category, f.width) for c in req.exempt}
    return [g for g in floor if g is not f and g.category in exempt and any(g.polygon.intersects(z) for z in zones)]


def blocking_set(room: RoomProblem, floor: list[Footprint], key: str) -> list[str]:
    """The copies that keep copy ``key`` unreachable: those within PASSAGE_WIDTH of its access
    sides or of the unreached walkable regions beside them. While they and ``key`` stay where they
    are, no move of the other copies reaches ``key`` (the pockets are bounded by them and the
    walls, and other copies can only take floor away), so forbidding this partial placement is a
    valid cut for a room with doors."""
    from shapely.ops import unary_union

    r = rules.PASSAGE_WIDTH / 2
    wk = walkable(room, floor)
    f = next(g for g in floor if g.key == key)
    sides = unary_union([f.side(s) for s in access_sides(f)])
    pockets = [g for g in wk.parts if g.distance(sides) <= r + 1e-3 and all(g is not h for h in wk.reached)]
    near = unary_union([sides, *pockets])
    return sorted({g.key for g in floor if g.key == key or g.polygon.distance(near) <= 2 * r + 1e-3})


def _mounted(room: RoomProblem, fps: list[Footprint], poly: Any, zones: list[tuple[Any, Any]]) -> list[LayoutViolation]:
    from shapely.geometry import LineString, Point

    rid = room.room_id
    out = []
    by_key = {f.key: f for f in fps}
    for f in fps:
        sup = f.pose.support
        if sup == "floor":
            continue
        if sup == "wall":
            back = f.side("back")
            dist = max(poly.exterior.distance(back.interpolate(t, normalized=True)) for t in (0.0, 0.5, 1.0))
            if dist > rules.WALL_TOLERANCE:
                out.append(LayoutViolation(rid, "support", (f.key,), dist, f"room {rid}: {f.key} hangs {dist:.3f} m off the wall"))
            for op, _ in zones:
                if back.distance(LineString(op.segment)) < 0.05 and back.intersection(
                        LineString(op.segment).buffer(0.05)).length > 0.05:
                    out.append(LayoutViolation(rid, "support", (f.key, op.id), 0.0,
                                               f"room {rid}: {f.key} hangs over {op.kind} {op.id}"))
            continue
        base = by_key.get(sup)
        if base is None:
            out.append(LayoutViolation(rid, "support", (f.key,), 0.0, f"room {rid}: {f.key} stands on {sup}, which is not placed"))
        elif not base.polygon.buffer(1e-6).contains(Point(f.pose.x, f.pose.y)):
            d = base.polygon.distance(Point(f.pose.x, f.pose.y))
            out.append(LayoutViolation(rid, "support", (f.key, sup), d, f"room {rid}: {f.key} is {d:.3f} m off its support {sup}"))
    return out


__all__ = ["AREA_TOL", "Footprint", "LayoutViolation", "Walkable", "access_sides", "blocking_set", "check_room",
           "relation_cost",
           "footprints", "seats_of", "reachability", "walkable"]


def relation_cost(room: RoomProblem, rs: RoomScene) -> float:
    """The relations' soft cost (m) of a layout on the continuous plan, as the layout model
    defines it (``cpscene.models.layout``): per subject copy the cheapest of its targets; ``at``:
    |front gap - learned gap| plus how far the subject sticks out of the target's span;
    ``beside_head``: footprint gap beyond the learned one plus the offset of the two backs (1 m
    when the rotations differ); ``in_front``: |gap - learned gap| plus the lateral offset of the
    centres; ``facing``: how far each lies behind the other's front."""
    from cpscene.layout.spec import build_spec

    spec = build_spec(room, rs, mode="strict", reach=False)
    fps = {f.key: f for f in footprints(room, rs) if f.floor}
    total = 0.0

    def box(f: Footprint) -> tuple[float, float, float, float]:
        return tuple(f.polygon.bounds)  # type: ignore[return-value]

    def front_gap(f: Footprint, g: Footprint) -> tuple[float, float]:
        """(gap from f's front side to g along f's front direction, f's overhang of g's span)."""
        fx, fy = rules.direction(f.pose.rotation, "front")
        a, b = box(f), box(g)
        axis = 0 if fx else 1
        sign = fx or fy
        gap = (a[axis] - b[axis + 2]) if sign < 0 else (b[axis] - a[axis + 2])
        o = 1 - axis
        over = max(0.0, b[o] - a[o]) + max(0.0, a[o + 2] - b[o + 2])
        return gap, over

    for rsp in spec.relations:
        rel = rsp.relation
        gaps = rsp.gaps or tuple(rel.gap for _ in rsp.targets)
        for i in rsp.subjects:
            f = fps.get(spec.items[i].key)
            if f is None:
                continue
            best = float("inf")
            for j, target_gap in zip(rsp.targets, gaps, strict=True):
                g = fps.get(spec.items[j].key)
                if g is None:
                    continue
                if rel.kind == "at":
                    gap, over = front_gap(f, g)
                    c = abs(gap - target_gap) + over
                elif rel.kind == "in_front":
                    gap, _ = front_gap(g, f)
                    ax = 0 if rules.direction(g.pose.rotation, "front")[0] else 1
                    c = abs(gap - target_gap) + abs((f.pose.x, f.pose.y)[1 - ax] - (g.pose.x, g.pose.y)[1 - ax])
                elif rel.kind == "beside_head":
                    c = max(0.0, f.polygon.distance(g.polygon) - target_gap)
                    if f.pose.rotation != g.pose.rotation:
                        c += 1.0
                    else:
                        bx, by = rules.direction(f.pose.rotation, "back")
                        ax = 0 if bx else 1
                        side = 2 if (bx or by) > 0 else 0
                        c += abs(box(f)[ax + side] - box(g)[ax + side])
                else:  # facing
                    c = 0.0
                    for k, t in ((f, g), (g, f)):
                        fx, fy = rules.direction(k.pose.rotation, "front")
                        c += max(0.0, -(fx * (t.pose.x - k.pose.x) + fy * (t.pose.y - k.pose.y)))
                best = min(best, c)
            if best < float("inf"):
                total += best
    return total
