"""The house input: a validated floor plan whose rooms carry room-type labels.

The types below are the contract; parsing and validation (with JSON paths in every error)
and the AI2-THOR / ProcTHOR reader live in this module too. The schema is documented in
``docs/house.md``.

Public functions:

- :func:`parse_house` validates a decoded JSON value (cpscene schema or AI2-THOR / ProcTHOR
  house JSON, detected automatically) and returns a :class:`House`.
- :func:`load_house` reads a JSON file and parses it.
- :func:`house_to_json_dict` / :func:`save_house` write a house back in the cpscene schema;
  ``parse_house(house_to_json_dict(h)) == h``.
"""

from __future__ import annotations

import copy
import json
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.io import STDIN, atomic_write_text, read_user_json
from cpscene.log import logger
from cpscene.vocab import CATEGORIES, FIXTURES, ROOM_TYPE_ALIASES, ROOM_TYPES, normalise_room_type

#: Two rooms overlap when their interiors intersect by more than this area (m2).
OVERLAP_TOLERANCE_M2 = 1e-6
#: A polygon must enclose more than this area (m2).
MIN_AREA_M2 = 1e-6
#: Length units a house file may be written in (``--units``), in metres per unit.
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: Without an explicit unit, a room larger than this (m2), or with a side longer than
#: MAX_ROOM_SIDE_M (m), is refused as probably written in centimetres or millimetres.
MAX_ROOM_AREA_M2 = 1000.0
MAX_ROOM_SIDE_M = 100.0


@dataclass(frozen=True)
class Room:
    id: str
    #: canonical room types from cpscene.vocab.ROOM_TYPES, at least one.
    labels: tuple[str, ...]
    #: outer ring in metres, counter-clockwise, not closed (first point not repeated).
    polygon: tuple[tuple[float, float], ...]
    #: optional style reference: an image path or ``sample:NAME``.
    style: str | None = None
    required: tuple[str, ...] = ()
    forbidden: tuple[str, ...] = ()

    @property
    def area(self) -> float:
        pts = self.polygon
        s = 0.0
        for i in range(len(pts)):
            x1, y1 = pts[i]
            x2, y2 = pts[(i + 1) % len(pts)]
            s += x1 * y2 - x2 * y1
        return abs(s) / 2.0


#: a door or window segment may lie this far off its room's boundary (m); AI2-THOR walls are
#: offset from the floor polygon by rounding, so their reader allows ``THOR_OPENING_TOLERANCE``.
OPENING_TOLERANCE = 0.01
THOR_OPENING_TOLERANCE = 0.05
#: the narrowest door or window accepted (m).
MIN_OPENING_WIDTH = 0.3
#: the sill height of a window when the input gives none (m).
DEFAULT_SILL = 0.9


@dataclass(frozen=True)
class Opening:
    """A door or a window: a segment of the boundary of one room (an exterior door, a window) or
    of two rooms (an interior door), in plan metres.

    A door with ``swing`` (the id of the room its leaf opens into) keeps a ``width x width``
    swing zone free in that room; every door keeps a passage zone free in front of it on each
    side (``cpscene.layout.rules``). A window keeps furniture taller than its ``sill`` away.
    """

    id: str
    #: "door" or "window".
    kind: str
    #: the room ids whose boundary the segment lies on (one or two).
    rooms: tuple[str, ...]
    segment: tuple[tuple[float, float], tuple[float, float]]
    #: door: the room the leaf swings into, or None for a doorway without a leaf.
    swing: str | None = None
    #: height of the bottom of the opening above the floor (m): 0 for doors.
    sill: float = 0.0
    #: height of the opening (m).
    height: float = 2.1

    @property
    def width(self) -> float:
        (x0, y0), (x1, y1) = self.segment
        return math.hypot(x1 - x0, y1 - y0)


@dataclass(frozen=True)
class House:
    name: str
    rooms: tuple[Room, ...]
    #: optional house-level style reference: an image path or ``sample:NAME``.
    style: str | None = None
    #: the decoded AI2-THOR / ProcTHOR JSON this house was read from (a private copy, every key kept:
    #: walls, doors, windows, objects, proceduralParameters, metadata, unknown keys), else None. Not
    #: part of equality; the AI2-THOR exporter starts from it. Treat it as read-only.
    thor: Mapping[str, Any] | None = field(default=None, compare=False, repr=False)
    #: doors and windows (``docs/house.md``).
    openings: tuple[Opening, ...] = ()

    def openings_of(self, room_id: str) -> tuple[Opening, ...]:
        """The doors and windows on the boundary of room ``room_id``."""
        return tuple(o for o in self.openings if room_id in o.rooms)

    def room(self, room_id: str) -> Room:
        for r in self.rooms:
            if r.id == room_id:
                return r
        raise KeyError(room_id)

    @property
    def area(self) -> float:
        """Total floor area of the rooms (m2)."""
        return sum(r.area for r in self.rooms)


# --------------------------------------------------------------------------- helpers

_HOUSE_KEYS = ("name", "style", "rooms", "doors", "windows")
_DOOR_KEYS = ("id", "rooms", "segment", "swing")
_WINDOW_KEYS = ("id", "room", "segment", "sill", "height")
_ROOM_KEYS = ("id", "labels", "polygon", "style", "required", "forbidden")
_THOR_TOP_KEYS = ("walls", "doors", "windows", "objects", "proceduralParameters", "metadata")


class _Ctx:
    """Where the value being parsed comes from, for error messages; the unit of its lengths."""

    def __init__(self, source: str, units: str | None = None) -> None:
        self.source = source
        if units is not None and units not in UNITS:
            raise InputError(f"unknown length unit {units!r} (allowed: {', '.join(UNITS)})", "units")
        self.units = units
        self.scale = UNITS[units or "m"]

    def fail(self, message: str, jpath: str) -> InputError:
        if self.source and self.source != "house":
            message = f"{message} (in {self.source})"
        return InputError(message, jpath)


def _type_name(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def _known_room_types() -> str:
    aliases = sorted(k for k, v in ROOM_TYPE_ALIASES.items() if k != v)
    return f"known room types: {', '.join(ROOM_TYPES)} (aliases: {', '.join(aliases)})"


def _check_keys(obj: dict[str, Any], allowed: tuple[str, ...], jpath: str, ctx: _Ctx) -> None:
    for key in obj:
        if key not in allowed:
            raise ctx.fail(f"unknown key {key!r} (allowed: {', '.join(allowed)})", f"{jpath}.{key}")


def _string(value: Any, jpath: str, ctx: _Ctx, what: str) -> str:
    if not isinstance(value, str):
        raise ctx.fail(f"{what} must be a string, got {_type_name(value)}", jpath)
    if not value.strip():
        raise ctx.fail(f"{what} must not be empty", jpath)
    return value


def _optional_style(obj: dict[str, Any], jpath: str, ctx: _Ctx) -> str | None:
    value = obj.get("style")
    if value is None:
        return None
    return _string(value, f"{jpath}.style", ctx, "style (an image path or 'sample:NAME')")


def _number(value: Any, jpath: str, ctx: _Ctx) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ctx.fail(f"a coordinate must be a number, got {_type_name(value)}", jpath)
    x = float(value)
    if not math.isfinite(x):
        raise ctx.fail(f"a coordinate must be finite, got {value!r}", jpath)
    return x


def _labels(value: Any, jpath: str, ctx: _Ctx) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise ctx.fail(f"labels must be a list of room types, got {_type_name(value)}", jpath)
    if not value:
        raise ctx.fail(f"labels must hold at least one room type; {_known_room_types()}", jpath)
    out: list[str] = []
    for i, item in enumerate(value):
        p = f"{jpath}[{i}]"
        if not isinstance(item, str):
            raise ctx.fail(f"a room type must be a string, got {_type_name(item)}", p)
        canon = normalise_room_type(item)
        if canon is None:
            raise ctx.fail(f"unknown room type {item!r}; {_known_room_types()}", p)
        if canon in out:
            raise ctx.fail(f"room type {canon!r} is listed twice", p)
        out.append(canon)
    return tuple(out)


def _normalise_category(name: str) -> str:
    return re.sub(r"[\s\-]+", "_", name.strip().lower())


def _categories(value: Any, jpath: str, ctx: _Ctx) -> tuple[str, ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        raise ctx.fail(f"expected a list of furniture categories, got {_type_name(value)}", jpath)
    out: list[str] = []
    for i, item in enumerate(value):
        p = f"{jpath}[{i}]"
        if not isinstance(item, str):
            raise ctx.fail(f"a category must be a string, got {_type_name(item)}", p)
        cat = _normalise_category(item)
        if cat in FIXTURES:
            raise ctx.fail(f"{item!r} is a built-in fixture, not a recommendable category; "
                           f"known categories: {', '.join(CATEGORIES)}", p)
        if cat not in CATEGORIES:
            raise ctx.fail(f"unknown category {item!r}; known categories: {', '.join(CATEGORIES)}", p)
        if cat in out:
            raise ctx.fail(f"category {cat!r} is listed twice", p)
        out.append(cat)
    return tuple(out)


def _ring(points: list[tuple[float, float]], jpath: str, ctx: _Ctx) -> tuple[tuple[float, float], ...]:
    """Validate a ring of points; return it counter-clockwise, unclosed, without repeats."""
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity

    pts = [(x * ctx.scale, y * ctx.scale) for x, y in points] if ctx.scale != 1.0 else list(points)
    if len(pts) >= 2 and pts[0] == pts[-1]:
        pts.pop()  # closed ring: drop the closing point
    dedup: list[tuple[float, float]] = []
    for p in pts:
        if not dedup or dedup[-1] != p:
            dedup.append(p)
    while len(dedup) >= 2 and dedup[0] == dedup[-1]:
        dedup.pop()
    if len(dedup) < 3:
        raise ctx.fail(f"a polygon needs at least 3 distinct points, got {len(dedup)}", jpath)
    poly = Polygon(dedup)
    if poly.convex_hull.area <= MIN_AREA_M2:
        raise ctx.fail("polygon encloses no area (its points are collinear)", jpath)
    if not poly.is_valid:
        raise ctx.fail(f"invalid polygon, it must be simple: {explain_validity(poly)}", jpath)
    if poly.area <= MIN_AREA_M2:
        raise ctx.fail(f"polygon encloses no area ({poly.area:.3g} m2)", jpath)
    signed = 0.0
    for i in range(len(dedup)):
        x1, y1 = dedup[i]
        x2, y2 = dedup[(i + 1) % len(dedup)]
        signed += x1 * y2 - x2 * y1
    if signed < 0:
        dedup.reverse()
    if ctx.units is None:
        _check_size(poly, jpath, ctx)
    return tuple(dedup)


def _check_size(poly: Any, jpath: str, ctx: _Ctx) -> None:
    """Refuse a room that is implausibly large in metres (a plan in cm or mm read as m)."""
    x0, y0, x1, y1 = poly.bounds
    side = max(x1 - x0, y1 - y0)
    if poly.area <= MAX_ROOM_AREA_M2 and side <= MAX_ROOM_SIDE_M:
        return
    guess = next((u for u in ("cm", "mm") if side * UNITS[u] <= MAX_ROOM_SIDE_M
                  and poly.area * UNITS[u] ** 2 <= MAX_ROOM_AREA_M2), "mm")
    f = UNITS[guess]
    raise ctx.fail(
        f"read in metres, this room is {x1 - x0:.6g} x {y1 - y0:.6g} m ({poly.area:.6g} m2), above the "
        f"plausible {MAX_ROOM_AREA_M2:g} m2 or {MAX_ROOM_SIDE_M:g} m side; the coordinates look like "
        f"{'centimetres' if guess == 'cm' else 'millimetres'} (that would be {poly.area * f * f:.4g} m2): pass "
        f"--units {guess} (units={guess!r}), or --units m to accept the plan in metres as it is", jpath)


def _points(
    value: Any, jpath: str, ctx: _Ctx, what: str, point: Callable[[Any, str], tuple[float, float]]
) -> list[tuple[float, float]]:
    """A list of at least 3 points, each read by ``point(item, its_json_path)``."""
    if not isinstance(value, list):
        raise ctx.fail(f"{what}, got {_type_name(value)}", jpath)
    if len(value) < 3:
        raise ctx.fail(f"a polygon needs at least 3 points, got {len(value)}", jpath)
    return [point(pt, f"{jpath}[{i}]") for i, pt in enumerate(value)]


def _xy_points(value: Any, jpath: str, ctx: _Ctx) -> list[tuple[float, float]]:
    def point(pt: Any, p: str) -> tuple[float, float]:
        if not isinstance(pt, list) or len(pt) != 2:
            raise ctx.fail(f"a point must be a list [x, y] of two numbers, got {_type_name(pt)}"
                           + (f" of length {len(pt)}" if isinstance(pt, list) else ""), p)
        return _number(pt[0], f"{p}[0]", ctx), _number(pt[1], f"{p}[1]", ctx)

    return _points(value, jpath, ctx, "polygon must be a list of [x, y] points in metres", point)


def _check_overlaps(rooms: list[Room], paths: list[str], ctx: _Ctx) -> None:
    from shapely.geometry import Polygon

    polys = [Polygon(r.polygon) for r in rooms]
    for j in range(len(rooms)):
        for i in range(j):
            a, b = polys[i], polys[j]
            if not a.intersects(b):
                continue
            shared = a.intersection(b).area
            if shared > OVERLAP_TOLERANCE_M2:
                raise ctx.fail(
                    f"room {rooms[j].id!r} overlaps room {rooms[i].id!r} ({paths[i]}) by "
                    f"{shared:.4g} m2; rooms may share walls but not floor",
                    paths[j],
                )


def _unique_id(rid: str, seen: dict[str, str], jpath: str, ctx: _Ctx) -> None:
    if rid in seen:
        raise ctx.fail(f"duplicate room id {rid!r} (first used at {seen[rid]})", jpath)
    seen[rid] = jpath


# --------------------------------------------------------------------------- cpscene schema


def _parse_native(data: dict[str, Any], ctx: _Ctx) -> House:
    _check_keys(data, _HOUSE_KEYS, "$", ctx)
    if "name" not in data:
        raise ctx.fail("missing key 'name' (a string naming the house)", "$")
    name = _string(data["name"], "$.name", ctx, "name")
    style = _optional_style(data, "$", ctx)
    if "rooms" not in data:
        raise ctx.fail("missing key 'rooms' (a non-empty list of rooms)", "$")
    raw_rooms = data["rooms"]
    if not isinstance(raw_rooms, list):
        raise ctx.fail(f"rooms must be a list, got {_type_name(raw_rooms)}", "$.rooms")
    if not raw_rooms:
        raise ctx.fail("rooms must not be empty: a house needs at least one room", "$.rooms")
    rooms: list[Room] = []
    poly_paths: list[str] = []
    seen: dict[str, str] = {}
    for k, raw in enumerate(raw_rooms):
        rp = f"$.rooms[{k}]"
        if not isinstance(raw, dict):
            raise ctx.fail(f"a room must be an object, got {_type_name(raw)}", rp)
        _check_keys(raw, _ROOM_KEYS, rp, ctx)
        for key in ("id", "labels", "polygon"):
            if key not in raw:
                raise ctx.fail(f"missing key {key!r}", rp)
        rid = _string(raw["id"], f"{rp}.id", ctx, "id")
        _unique_id(rid, seen, f"{rp}.id", ctx)
        labels = _labels(raw["labels"], f"{rp}.labels", ctx)
        pts = _xy_points(raw["polygon"], f"{rp}.polygon", ctx)
        ring = _ring(pts, f"{rp}.polygon", ctx)
        required = _categories(raw.get("required"), f"{rp}.required", ctx)
        forbidden = _categories(raw.get("forbidden"), f"{rp}.forbidden", ctx)
        for i, cat in enumerate(forbidden):
            if cat in required:
                raise ctx.fail(f"category {cat!r} is both required and forbidden", f"{rp}.forbidden[{i}]")
        rooms.append(Room(rid, labels, ring, _optional_style(raw, rp, ctx), required, forbidden))
        poly_paths.append(f"{rp}.polygon")
    _check_overlaps(rooms, poly_paths, ctx)
    openings = _native_openings(data, rooms, ctx)
    return House(name=name, rooms=tuple(rooms), style=style, openings=openings)


def _segment(value: Any, jpath: str, ctx: _Ctx) -> tuple[tuple[float, float], tuple[float, float]]:
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.fail("segment must be a list of two [x, y] points (the ends of the opening)", jpath)
    pts = []
    for i, pt in enumerate(value):
        p = f"{jpath}[{i}]"
        if not isinstance(pt, list) or len(pt) != 2:
            raise ctx.fail(f"a point must be a list [x, y] of two numbers, got {_type_name(pt)}", p)
        pts.append((_number(pt[0], f"{p}[0]", ctx), _number(pt[1], f"{p}[1]", ctx)))
    return pts[0], pts[1]


def _height(obj: dict[str, Any], key: str, default: float, jpath: str, ctx: _Ctx) -> float:
    if key not in obj:
        return default
    value = obj[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise ctx.fail(f"{key} must be a non-negative number of metres, got {value!r}", f"{jpath}.{key}")
    return float(value)


def _check_opening(op: Opening, rooms: dict[str, Room], jpath: str, ctx: _Ctx, tol: float) -> None:
    """The opening is wide enough and lies on the boundary of each of its rooms."""
    from shapely.geometry import LineString, Polygon

    if op.width < MIN_OPENING_WIDTH:
        raise ctx.fail(f"{op.kind} {op.id!r} is {op.width:.3f} m wide; at least {MIN_OPENING_WIDTH} m expected",
                       f"{jpath}.segment")
    seg = LineString(op.segment)
    for rid in op.rooms:
        ring = Polygon(rooms[rid].polygon).exterior
        off = max(ring.distance(seg.interpolate(t, normalized=True)) for t in (0.0, 0.25, 0.5, 0.75, 1.0))
        if off > tol:
            raise ctx.fail(f"{op.kind} {op.id!r} does not lie on the boundary of room {rid!r} "
                           f"(up to {off:.3f} m off it; tolerance {tol} m)", f"{jpath}.segment")


def _opening_items(data: dict[str, Any], key: str, ctx: _Ctx) -> list[tuple[str, dict[str, Any]]]:
    """The objects of ``data[key]`` (``doors`` or ``windows``; absent or null: none) with their paths."""
    raw = data.get(key) or []
    if not isinstance(raw, list):
        raise ctx.fail(f"{key} must be a list, got {_type_name(raw)}", f"$.{key}")
    out = []
    for k, item in enumerate(raw):
        if not isinstance(item, dict):
            raise ctx.fail(f"a {key[:-1]} must be an object, got {_type_name(item)}", f"$.{key}[{k}]")
        out.append((f"$.{key}[{k}]", item))
    return out


def _native_openings(data: dict[str, Any], rooms: list[Room], ctx: _Ctx) -> tuple[Opening, ...]:
    by_id = {r.id: r for r in rooms}
    out: list[Opening] = []
    seen: dict[str, str] = {}
    for key, keys in (("doors", _DOOR_KEYS), ("windows", _WINDOW_KEYS)):
        for jp, item in _opening_items(data, key, ctx):
            _check_keys(item, keys, jp, ctx)
            for need in ("id", "segment", "rooms" if key == "doors" else "room"):
                if need not in item:
                    raise ctx.fail(f"missing key {need!r}", jp)
            oid = _string(item["id"], f"{jp}.id", ctx, "id")
            if oid in seen:
                raise ctx.fail(f"duplicate door/window id {oid!r} (first used at {seen[oid]})", f"{jp}.id")
            seen[oid] = jp
            seg = _segment(item["segment"], f"{jp}.segment", ctx)
            if key == "doors":
                ids = item["rooms"]
                if not isinstance(ids, list) or not 1 <= len(ids) <= 2:
                    raise ctx.fail("rooms must list the one (exterior door) or two room ids the door joins", f"{jp}.rooms")
                for i, rid in enumerate(ids):
                    if not isinstance(rid, str) or rid not in by_id:
                        raise ctx.fail(f"unknown room {rid!r}; rooms: {', '.join(by_id)}", f"{jp}.rooms[{i}]")
                if len(ids) == 2 and ids[0] == ids[1]:
                    raise ctx.fail("a door joins two different rooms", f"{jp}.rooms")
                swing = item.get("swing", ids[0])
                if swing is not None and swing not in ids:
                    raise ctx.fail(f"swing must be one of the door's rooms ({', '.join(ids)}) or null, got {swing!r}",
                                   f"{jp}.swing")
                op = Opening(oid, "door", tuple(ids), seg, swing=swing)
            else:
                rid = item["room"]
                if not isinstance(rid, str) or rid not in by_id:
                    raise ctx.fail(f"unknown room {rid!r}; rooms: {', '.join(by_id)}", f"{jp}.room")
                sill = _height(item, "sill", DEFAULT_SILL, jp, ctx)
                op = Opening(oid, "window", (rid,), seg, sill=sill, height=_height(item, "height", 1.2, jp, ctx))
            _check_opening(op, by_id, jp, ctx, OPENING_TOLERANCE)
            out.append(op)
    return tuple(out)


# --------------------------------------------------------------------------- AI2-THOR / ProcTHOR


def _thor_room_type(value: Any, jpath: str, ctx: _Ctx) -> tuple[str, ...]:
    """Map a ProcTHOR roomType (or Holodeck free text) to canonical labels."""
    if not isinstance(value, str) or not value.strip():
        raise ctx.fail(f"roomType must be a non-empty string, got {_type_name(value)}", jpath)
    canon = normalise_room_type(value)
    if canon is not None:
        return (canon,)
    # Free text ("master bedroom", "kitchen and dining area"): every word that is an alias,
    # also CamelCase words split apart ("MasterBedroom").
    spaced = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", value)
    words = [w for w in re.split(r"[^a-z]+", spaced.lower()) if w]
    found: list[str] = []
    for i, w in enumerate(words):
        for key in (w + (words[i + 1] if i + 1 < len(words) else ""), w):
            c = normalise_room_type(key)
            if c is not None:
                if c not in found:
                    found.append(c)
                break
    if not found:
        raise ctx.fail(f"unknown room type {value!r}; {_known_room_types()}", jpath)
    logger.info("roomType %r read as %s (%s)", value, ", ".join(found), jpath)
    return tuple(found)


def _xz_points(value: Any, jpath: str, ctx: _Ctx) -> list[tuple[float, float]]:
    def point(pt: Any, p: str) -> tuple[float, float]:
        if not isinstance(pt, dict):
            raise ctx.fail(f"a floorPolygon point must be an object {{x, y, z}}, got {_type_name(pt)}", p)
        for key in ("x", "z"):
            if key not in pt:
                raise ctx.fail(f"a floorPolygon point needs {key!r}", p)
        return _number(pt["x"], f"{p}.x", ctx), _number(pt["z"], f"{p}.z", ctx)

    return _points(value, jpath, ctx, "floorPolygon must be a list of {x, y, z} points", point)


def is_thor_house(data: Any) -> bool:
    """True when ``data`` looks like AI2-THOR / ProcTHOR house JSON.

    That is: a room has a ``floorPolygon``, or there is no ``name`` but AI2-THOR top-level keys
    (``walls``, ``doors``, ``windows``, ``objects``, ``proceduralParameters``, ``metadata``).
    """
    if not isinstance(data, dict) or not isinstance(data.get("rooms"), list):
        return False
    if any(isinstance(r, dict) and "floorPolygon" in r for r in data["rooms"]):
        return True
    # no room to look at (or none with a polygon): the AI2-THOR top-level keys decide
    return "name" not in data and any(k in data for k in _THOR_TOP_KEYS)


def _parse_thor(data: dict[str, Any], ctx: _Ctx, default_name: str) -> House:
    raw_rooms = data["rooms"]
    if not raw_rooms:
        raise ctx.fail("rooms must not be empty: a house needs at least one room", "$.rooms")
    meta = data.get("metadata")
    name = default_name
    if isinstance(meta, dict):
        for key in ("name", "houseName"):
            if isinstance(meta.get(key), str) and meta[key].strip():
                name = meta[key]
                break
    rooms: list[Room] = []
    poly_paths: list[str] = []
    seen: dict[str, str] = {}
    for k, raw in enumerate(raw_rooms):
        rp = f"$.rooms[{k}]"
        if not isinstance(raw, dict):
            raise ctx.fail(f"a room must be an object, got {_type_name(raw)}", rp)
        for key in ("id", "roomType", "floorPolygon"):
            if key not in raw:
                raise ctx.fail(f"missing key {key!r} (AI2-THOR house JSON)", rp)
        rid_raw = raw["id"]
        if isinstance(rid_raw, int) and not isinstance(rid_raw, bool):
            rid_raw = str(rid_raw)
        rid = _string(rid_raw, f"{rp}.id", ctx, "id")
        _unique_id(rid, seen, f"{rp}.id", ctx)
        labels = _thor_room_type(raw["roomType"], f"{rp}.roomType", ctx)
        ring = _ring(_xz_points(raw["floorPolygon"], f"{rp}.floorPolygon", ctx), f"{rp}.floorPolygon", ctx)
        rooms.append(Room(rid, labels, ring))
        poly_paths.append(f"{rp}.floorPolygon")
    _check_overlaps(rooms, poly_paths, ctx)
    return House(name=name, rooms=tuple(rooms), thor=copy.deepcopy(data), openings=_thor_openings(data, rooms, ctx))


def _thor_room_id(value: Any, known: dict[str, Room]) -> str:
    """A ProcTHOR room reference (``room|2`` or ``2``) as the id of a room in ``known`` (the
    reference as written when neither spelling is known)."""
    text = str(value)
    bare = text[len("room|"):] if text.startswith("room|") else text
    for cand in (text, bare, f"room|{bare}"):
        if cand in known:
            return cand
    return text


def _thor_wall_start(wall_id: Any, walls: dict[str, Any], jpath: str, ctx: _Ctx) -> tuple[
        tuple[float, float], tuple[float, float]]:
    """The wall's two floor ends (start first) from its ``walls[]`` polygon, else from its id
    ``wall|<room>|<x0>|<z0>|<x1>|<z1>`` (ProcTHOR writes the min corner first)."""
    wall = walls.get(wall_id) if isinstance(wall_id, str) else None
    if isinstance(wall, dict) and isinstance(wall.get("polygon"), list):
        ends: list[tuple[float, float]] = []
        for pt in wall["polygon"]:
            if isinstance(pt, dict) and isinstance(pt.get("x"), int | float) and isinstance(pt.get("z"), int | float):
                q = (float(pt["x"]), float(pt["z"]))
                if q not in ends:
                    ends.append(q)
        if len(ends) >= 2:
            return ends[0], ends[1]
    parts = str(wall_id).split("|")
    try:
        x0, z0, x1, z1 = (float(v) for v in parts[-4:])
    except ValueError:
        raise ctx.fail(f"cannot locate wall {wall_id!r}: no such entry in walls[] and its id does not end in "
                       "x0|z0|x1|z1", jpath) from None
    return (x0, z0), (x1, z1)


def _thor_hole(item: dict[str, Any], jpath: str, ctx: _Ctx) -> tuple[float, float, float, float]:
    """(start, end) offsets along the wall and (bottom, top) heights of a door or window hole:
    ``holePolygon`` [min, max] (current ProcTHOR) or ``boundingBox`` {min, max} (older houses)."""
    hole = item.get("holePolygon")
    if isinstance(hole, list) and len(hole) >= 2:
        lo, hi = hole[0], hole[1]
    elif isinstance(item.get("boundingBox"), dict):
        lo, hi = item["boundingBox"].get("min"), item["boundingBox"].get("max")
    else:
        raise ctx.fail("a door or window needs holePolygon [min, max] or boundingBox {min, max}", jpath)
    if not isinstance(lo, dict) or not isinstance(hi, dict):
        raise ctx.fail("holePolygon / boundingBox corners must be objects {x, y, z}", jpath)
    vals = []
    for corner, name in ((lo, "min"), (hi, "max")):
        for key in ("x", "y"):
            vals.append(_number(corner.get(key, 0.0), f"{jpath}.{name}.{key}", ctx))
    return vals[0], vals[2], vals[1], vals[3]


def _thor_openings(data: dict[str, Any], rooms: list[Room], ctx: _Ctx) -> tuple[Opening, ...]:
    by_id = {r.id: r for r in rooms}
    walls = {w["id"]: w for w in data.get("walls", []) if isinstance(w, dict) and isinstance(w.get("id"), str)}
    out: list[Opening] = []
    for key in ("doors", "windows"):
        for k, (jp, item) in enumerate(_opening_items(data, key, ctx)):
            if "wall0" not in item:
                raise ctx.fail("missing key 'wall0' (the wall the opening is cut into)", jp)
            ids = []
            for rk in ("room0", "room1"):
                if rk in item:
                    rid = _thor_room_id(item[rk], by_id)
                    if rid not in by_id:
                        raise ctx.fail(f"unknown room {item[rk]!r}", f"{jp}.{rk}")
                    if rid not in ids:
                        ids.append(rid)
            if not ids:
                wall_room = _thor_room_id(str(item["wall0"]).split("|")[1], by_id) if "|" in str(item["wall0"]) else ""
                if wall_room not in by_id:
                    raise ctx.fail("missing key 'room0' (the room the opening belongs to)", jp)
                ids.append(wall_room)
            (ax, az), (bx, bz) = _thor_wall_start(item["wall0"], walls, f"{jp}.wall0", ctx)
            length = math.hypot(bx - ax, bz - az)
            if length <= 0:
                raise ctx.fail(f"wall {item['wall0']!r} has zero length", f"{jp}.wall0")
            ux, uz = (bx - ax) / length, (bz - az) / length
            s0, s1, y0, y1 = _thor_hole(item, jp, ctx)
            seg = ((ax + ux * s0, az + uz * s0), (ax + ux * s1, az + uz * s1))
            oid = str(item.get("id", f"{key[:-1]}|{k}"))
            if key == "doors":
                swing = ids[0] if item.get("openable", True) else None
                op = Opening(oid, "door", tuple(ids), seg, swing=swing, height=max(y1 - y0, 0.0) or 2.1)
            else:
                op = Opening(oid, "window", (ids[0],), seg, sill=max(y0, 0.0), height=max(y1 - y0, 0.0) or 1.2)
            _check_opening(op, by_id, jp, ctx, THOR_OPENING_TOLERANCE)
            out.append(op)
    return tuple(out)


# --------------------------------------------------------------------------- public API


def parse_house(data: Any, source: str = "house", default_name: str | None = None,
                units: str | None = None) -> House:
    """Validate a decoded JSON value and return the :class:`House`.

    Both the cpscene schema (``docs/house.md``) and AI2-THOR / ProcTHOR house JSON (rooms
    with ``roomType`` / ``floorPolygon``) are accepted; the latter is detected automatically.
    ``source`` names the origin (a file) in error messages; ``default_name`` is the house name
    of an AI2-THOR house without a name in its metadata (default: the stem of ``source``).
    Every fault is an :class:`~cpscene.errors.InputError` whose ``path`` is the JSON path.

    ``units`` is the unit of the file's coordinates (``"m"``, ``"cm"``, ``"mm"``; the house
    is returned in metres). When it is None (the default) the coordinates are metres and a room
    above ``MAX_ROOM_AREA_M2`` or with a side above ``MAX_ROOM_SIDE_M`` is refused with a hint
    (probably centimetres); an explicit ``units="m"`` accepts any size.
    """
    ctx = _Ctx(source, units)
    if not isinstance(data, dict):
        raise ctx.fail(f"a house must be a JSON object, got {_type_name(data)}", "$")
    if is_thor_house(data):
        stem = default_name or (Path(source).stem if source and source != "house" else "house")
        logger.debug("reading %s as AI2-THOR house JSON", source)
        return _parse_thor(data, ctx, stem)
    return _parse_native(data, ctx)


def load_house(path: str | Path, units: str | None = None) -> House:
    """Read and validate a house JSON file (cpscene schema or AI2-THOR house JSON); ``-`` reads
    the house from standard input; ``units`` as in :func:`parse_house`."""
    if str(path) == STDIN:
        return parse_house(read_user_json(STDIN, "house file"), source="<stdin>", default_name="stdin", units=units)
    p = Path(path)
    return parse_house(read_user_json(p, "house file"), source=str(p), default_name=p.stem, units=units)


def house_to_json_dict(house: House) -> dict[str, Any]:
    """The house in the cpscene schema; optional fields are written only when set."""
    out: dict[str, Any] = {"name": house.name}
    if house.style is not None:
        out["style"] = house.style
    rooms: list[dict[str, Any]] = []
    for r in house.rooms:
        d: dict[str, Any] = {
            "id": r.id,
            "labels": list(r.labels),
            "polygon": [[x, y] for x, y in r.polygon],
        }
        if r.style is not None:
            d["style"] = r.style
        if r.required:
            d["required"] = list(r.required)
        if r.forbidden:
            d["forbidden"] = list(r.forbidden)
        rooms.append(d)
    out["rooms"] = rooms
    doors = [o for o in house.openings if o.kind == "door"]
    windows = [o for o in house.openings if o.kind == "window"]
    if doors:
        out["doors"] = [{"id": o.id, "rooms": list(o.rooms), "segment": [list(p) for p in o.segment], "swing": o.swing}
                        for o in doors]
    if windows:
        out["windows"] = [{"id": o.id, "room": o.rooms[0], "segment": [list(p) for p in o.segment], "sill": o.sill,
                           "height": o.height} for o in windows]
    return out


def save_house(house: House, path: str | Path) -> None:
    """Write ``house`` as cpscene-schema JSON, atomically (temp file, then rename)."""
    p = Path(path)
    text = json.dumps(house_to_json_dict(house), indent=2) + "\n"
    atomic_write_text(p, text)


__all__ = [
    "DEFAULT_SILL",
    "MAX_ROOM_AREA_M2",
    "MAX_ROOM_SIDE_M",
    "MIN_AREA_M2",
    "MIN_OPENING_WIDTH",
    "OPENING_TOLERANCE",
    "UNITS",
    "OVERLAP_TOLERANCE_M2",
    "House",
    "Opening",
    "Room",
    "house_to_json_dict",
    "is_thor_house",
    "load_house",
    "parse_house",
    "save_house",
]
