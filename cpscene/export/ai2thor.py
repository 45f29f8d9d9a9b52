"""``house.json``: the answer as an AI2-THOR / ProcTHOR procedural house (schema ``1.0.0``).

:func:`to_ai2thor` returns the house dict, :func:`ai2thor_json` its bytes, :func:`validate_ai2thor`
checks one against the packaged asset dimensions. The format and every field are documented in
``docs/house.md`` ("AI2-THOR export"); the facts below were checked against ProcTHOR's own writer
(``procthor/generation``) and the iTHOR scenes of the wheel.

Frames. AI2-THOR is Unity's left-handed, y-up frame with the floor in the x-z plane; cpscene's plan
(x east, y north) is THOR's (x, z), exactly as the house reader maps it (no mirroring: seen from above
with x to the right, THOR's z points up the page). A THOR yaw turns the asset's local +z towards +x
(clockwise seen from above); the asset's catalog width is its local x extent, its depth the z extent.
ProcTHOR places an object against a wall with its local +z away from the wall (front = local +z); the
iTHOR scenes agree for every category except beds, whose headboard is at local +z (``thor.json``
``front``, measured by ``cpscene.data.derive_thor``). A cpscene :class:`~cpscene.scene.Pose` turns
counter-clockwise and faces -y at rotation 0, so the yaw is ``(180 - rotation) mod 360`` when the front
is local +z and ``(360 - rotation) mod 360`` when it is local -z (:func:`thor_yaw`).

Positions. ``position`` is the centre of the asset's bounding box (ProcTHOR writes ``y = height / 2``
for floor objects); an object standing on another (a television on its stand, ``Pose.support`` =
``"tv_stand#0"``) is written in its parent's ``children``, as ProcTHOR nests receptacle children, with
``y`` = the parent's top + half its own height.

Inputs. For an AI2-THOR house (``House.thor``) everything of the input is kept as it was (rooms, walls,
doors, windows, proceduralParameters, metadata, ids, unknown keys) and ``objects`` is replaced by the
answer; the input's own objects are kept under ``metadata.cpscene.input_objects``. For a cpscene-schema
house the structure is synthesised the way ProcTHOR lays it out: rooms with clockwise floor polygons,
one wall per room edge (``wall|<room>|x0|z0|x1|z1``, edges split where a neighbour's corner lies on
them, so shared walls have equal ids), exterior walls (``wall|exterior|...``), doors along a spanning
tree of the rooms plus one exterior door, one window per eligible room, lights, and floor and wall
materials chosen from each room's target palette (:func:`choose_materials`).
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from cpscene.catalog import Catalog, Instance, load_catalog
from cpscene.errors import InputError
from cpscene.finishes import Finishes, load_finishes
from cpscene.house import House, Room
from cpscene.layout.fixtures import ZONE_PREFIX, with_fixture_assets
from cpscene.problem import Colour, Problem
from cpscene.scene import Pose, RoomScene

#: the AI2-THOR house schema written (ProcTHOR's ``SCHEMA``).
THOR_SCHEMA = "1.0.0"
#: ceiling height (m) of synthesised houses (ProcTHOR samples 2.5-3.5 m).
CEILING_HEIGHT = 2.7
#: a door or window keeps this distance (m) from the ends of its wall.
OPENING_MARGIN = 0.15
#: the door asset of synthesised houses (a hinged door, 1.08 m wide; ``thor.json`` ``doors``).
DOOR_ASSET = "Doorway_1"
#: room types that get a window (ProcTHOR: Bedroom, Kitchen, LivingRoom; cpscene adds its own two).
WINDOW_ROOM_TYPES = frozenset({"bedroom", "kitchen", "living_room", "dining_room", "study"})
#: a window takes at most this share of its wall.
WINDOW_SHARE = 0.6
#: height (m) of the agent's position (ProcTHOR's starting pose).
AGENT_Y = 0.95
#: the agent starts at least this far (m) from any object footprint when possible.
AGENT_CLEARANCE = 0.3
#: lightness (CIELAB L*) a solid wall colour needs to be chosen for a wall.
WALL_MIN_LIGHTNESS = 70.0
#: tolerances of :func:`validate_ai2thor`: area (m2) and height (m).
AREA_TOLERANCE = 1e-6
HEIGHT_TOLERANCE = 1e-3

_THOR_ROOM_TYPES = {"kitchen": "Kitchen", "living_room": "LivingRoom", "bedroom": "Bedroom", "bathroom": "Bathroom",
                    "dining_room": "DiningRoom", "study": "Study"}


@lru_cache(maxsize=1)
def thor_data() -> dict[str, Any]:
    """The packaged ``thor.json`` (see :mod:`cpscene.data.derive_thor`)."""
    from cpscene.data import load_json

    data: dict[str, Any] = load_json("thor.json")
    return data


def thor_yaw(category: str, rotation: int) -> int:
    """The AI2-THOR yaw (degrees) of a copy of catalog ``category`` (``bed``, not the fine ``bed_double``)
    at plan ``rotation`` (see the module doc)."""
    front = thor_data()["front"].get(category, {}).get("local_z", 1)
    return (180 - rotation) % 360 if front >= 0 else (360 - rotation) % 360


def room_type(labels: Sequence[str]) -> str:
    """ProcTHOR's ``roomType`` of a room (``LivingRoom``); several labels are joined by a space
    (``LivingRoom DiningRoom``, read back by the house reader as both)."""
    return " ".join(_THOR_ROOM_TYPES.get(label, label.title().replace("_", "")) for label in labels)


def _v(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": round(x, 6), "y": round(y, 6), "z": round(z, 6)}


def _rgb(rgb: Sequence[float]) -> dict[str, float]:
    return {"r": round(rgb[0], 6), "g": round(rgb[1], 6), "b": round(rgb[2], 6)}


def _tag(room_id: str) -> str:
    """``room|3`` -> ``3`` (ProcTHOR's room number in object and wall ids), other ids as they are."""
    return room_id.rsplit("|", 1)[1] if room_id.startswith("room|") else room_id


def footprint(x: float, z: float, width: float, depth: float, yaw: float) -> list[tuple[float, float]]:
    """Corners (THOR x, z) of a ``width`` x ``depth`` box centred at (x, z), turned by ``yaw``."""
    t = math.radians(yaw)
    ax, az = math.cos(t), -math.sin(t)  # local +x
    bx, bz = math.sin(t), math.cos(t)  # local +z
    hw, hd = width / 2.0, depth / 2.0
    return [(x + sx * hw * ax + sz * hd * bx, z + sx * hw * az + sz * hd * bz)
            for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


# ------------------------------------------------------------------ materials
@dataclass(frozen=True)
class RoomMaterials:
    floor: dict[str, Any]
    wall: dict[str, Any]


def _nearest(options: Sequence[tuple[str, Colour]], target: Colour) -> str:
    from cpscene.style import ciede2000

    return min(options, key=lambda o: (ciede2000(o[1].lab, target.lab), o[0]))[0]


@lru_cache(maxsize=1)
def _material_colours() -> tuple[tuple[tuple[str, Colour], ...], tuple[tuple[str, Colour], ...],
                                 tuple[tuple[tuple[float, float, float], Colour], ...]]:
    from cpscene.style import make_colour

    fin = load_finishes()
    data = thor_data()
    floors = tuple((m["name"], fin.get(m["finish"]).colour) for m in data["floor_materials"])
    walls = tuple((m["name"], fin.get(m["finish"]).colour) for m in data["wall_materials"])
    solids = tuple((tuple(c), make_colour(c)) for c in data["solid_wall_colors"])
    return floors, walls, solids  # type: ignore[return-value]


def choose_materials(palette: Sequence[Colour]) -> RoomMaterials:
    """Floor and wall materials for a room with target ``palette`` (the rule of ``docs/house.md``).

    Floor: the ProcTHOR floor material (``Wood`` list) whose finish colour is nearest (CIEDE2000) to the
    palette's darkest colour. Wall: the ProcTHOR solid wall colour (painted on ``PureWhite``, as ProcTHOR
    does) nearest to the palette's lightest colour, among those with L* >= ``WALL_MIN_LIGHTNESS``.
    Without a palette: the first floor material whose finish is ``wood_medium_oak``, plain ``PureWhite``.
    """
    floors, _, solids = _material_colours()
    if not palette:
        name = next((m["name"] for m in thor_data()["floor_materials"] if m["finish"] == "wood_medium_oak"),
                    floors[0][0])
        return RoomMaterials({"name": name}, {"name": "PureWhite"})
    darkest = min(palette, key=lambda c: (c.lab[0], c.rgb))
    lightest = max(palette, key=lambda c: (c.lab[0], c.rgb))
    light = [s for s in solids if s[1].lab[0] >= WALL_MIN_LIGHTNESS] or list(solids)
    keyed = [(json.dumps(k), c) for k, c in light]
    wall = json.loads(_nearest(keyed, lightest))
    return RoomMaterials({"name": _nearest(floors, darkest)}, {"name": "PureWhite", "color": _rgb(wall)})


# ------------------------------------------------------------------ objects
def _thor_materials(inst: Instance, finishes: Mapping[str, str], fin: Finishes) -> list[dict[str, Any]]:
    """Per part slot: its default THOR material and, when the chosen finish differs from the slot's
    default finish, a THOR material name that maps to the chosen finish (None if there is none)."""
    by_finish: dict[str, list[str]] = {}
    for thor_name, m in sorted(fin.material_map.items()):
        by_finish.setdefault(m.finish, []).append(thor_name)
    out = []
    for slot in inst.parts:
        chosen = finishes.get(slot.cls, slot.finish)
        names = by_finish.get(chosen) or []
        name: str | None = slot.material if chosen == slot.finish else (names[0] if names else None)
        out.append({"class": slot.cls, "default": slot.material, "finish": chosen, "material": name})
    return out


def _object(
    pose: Pose, inst: Instance, finishes: Mapping[str, str], obj_id: str, base_y: float, arrangement: str,
    room_id: str, fin: Finishes,
) -> dict[str, Any]:
    kinematic = bool(thor_data()["kinematic"].get(inst.thor_type, False))
    obj: dict[str, Any] = {
        "id": obj_id,
        "assetId": inst.id,
        "position": _v(pose.x, base_y + inst.height / 2.0, pose.y),
        "rotation": {"x": 0, "y": thor_yaw(inst.category, pose.rotation), "z": 0},
        "kinematic": kinematic,
    }
    classes = inst.classes
    if len(classes) == 1:
        chosen = finishes.get(classes[0])
        if chosen is not None and chosen != inst.parts[0].finish:
            # ProcTHOR's object tint (schema 1.0.0: material.color): exact only for one-class objects
            obj["material"] = {"color": _rgb(fin.get(chosen).colour.rgb)}
    obj["cpscene"] = {
        "room_id": room_id,
        "category": pose.category,
        "copy": pose.copy,
        "finishes": {c: finishes[c] for c in classes if c in finishes},
        "thor_materials": _thor_materials(inst, finishes, fin),
        "support": pose.support,
        "arrangement": arrangement,
    }
    return obj


def _room_objects(rs: RoomScene, catalog: Catalog, fin: Finishes) -> list[dict[str, Any]]:
    tag = _tag(rs.room_id)
    finishes = {p.category: dict(p.finishes) for p in rs.placements}
    by_key = {f"{q.category}#{q.copy}": q for q in rs.poses}
    top: list[dict[str, Any]] = []
    made: dict[str, dict[str, Any]] = {}
    # parents first: a pose on the floor or a wall, then those standing on others (one level, as ProcTHOR)
    order = sorted(rs.poses, key=lambda q: q.support in by_key)
    for q in order:
        if q.instance_id.startswith(ZONE_PREFIX):  # a reserved fixture zone: no asset, a shower gets its head
            if q.category in ("shower", "bathtub"):  # a shower stall, or a bathtub with the shower over it
                top.append(_shower_head(q, f"{tag}|{len(top)}", rs.arrangement, rs.room_id, fin, catalog))
            continue
        try:
            inst = catalog.get(q.instance_id)
        except KeyError:
            raise InputError(f"instance {q.instance_id!r} is not in the packaged catalog (AI2-THOR needs its "
                             "asset id)", f"$.rooms[{rs.room_id}].poses") from None
        parent = made.get(q.support)
        if parent is not None:
            pinst = catalog.get(parent["assetId"])
            base = parent["position"]["y"] + pinst.height / 2.0
            kids = parent.setdefault("children", [])
            obj = _object(q, inst, finishes.get(q.category, {}), f"{parent['id']}|{len(kids)}", base,
                          rs.arrangement, rs.room_id, fin)
            kids.append(obj)
        else:
            obj = _object(q, inst, finishes.get(q.category, {}), f"{tag}|{len(top)}", q.elevation,
                          rs.arrangement, rs.room_id, fin)
            top.append(obj)
        made[f"{q.category}#{q.copy}"] = obj
    return top


def _shower_head(zone: Pose, obj_id: str, arrangement: str, room_id: str, fin: Finishes, catalog: Catalog
                 ) -> dict[str, Any]:
    """The ``ShowerHead`` asset on the back wall of a shower or bathtub zone, its top at the shower's
    height (the corpus's median shower head top)."""
    from cpscene.layout.fixtures import fixture_data, fixture_instance, shower_head
    from cpscene.layout.rules import direction

    head = catalog.get(shower_head()["assetId"])
    area = fixture_instance(zone.instance_id)
    depth = area.depth if area is not None else head.depth
    top = float(fixture_data()["corpus"]["bathroom"]["fixtures"]["shower_head"]["top"])
    bx, by = direction(zone.rotation, "back")
    pose = Pose(zone.category, zone.copy, head.id, zone.x + bx * (depth - head.depth) / 2,
                zone.y + by * (depth - head.depth) / 2, zone.rotation, "wall", max(0.0, top - head.height))
    obj = _object(pose, head, {}, obj_id, pose.elevation, arrangement, room_id, fin)
    obj["cpscene"]["zone"] = {"instance_id": zone.instance_id, "x": zone.x, "z": zone.y, "rotation": zone.rotation}
    return obj


# ------------------------------------------------------------------ structure of cpscene-schema houses
def _split_ring(ring: Sequence[tuple[float, float]], others: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """``ring`` with every point of ``others`` that lies inside one of its edges inserted there."""
    out: list[tuple[float, float]] = []
    n = len(ring)
    for i in range(n):
        (x0, y0), (x1, y1) = ring[i], ring[(i + 1) % n]
        out.append((x0, y0))
        dx, dy = x1 - x0, y1 - y0
        length2 = dx * dx + dy * dy
        inner = []
        for px, py in others:
            t = ((px - x0) * dx + (py - y0) * dy) / length2
            if 1e-9 < t < 1 - 1e-9 and abs((px - x0) * dy - (py - y0) * dx) / math.sqrt(length2) < 1e-6:
                inner.append((t, (px, py)))
        out.extend(p for _, p in sorted(set(inner)))
    return out


def _pos_id(a: tuple[float, float], b: tuple[float, float]) -> str:
    return f"{min(a[0], b[0]):.2f}|{min(a[1], b[1]):.2f}|{max(a[0], b[0]):.2f}|{max(a[1], b[1]):.2f}"


def _seg_key(a: tuple[float, float], b: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float]]:
    pa, pb = (round(a[0], 6), round(a[1], 6)), (round(b[0], 6), round(b[1], 6))
    return (pa, pb) if pa <= pb else (pb, pa)


@dataclass
class _Wall:
    id: str
    room_id: str
    a: tuple[float, float]
    b: tuple[float, float]

    @property
    def length(self) -> float:
        return math.dist(self.a, self.b)


def _loops(house: House) -> dict[str, list[tuple[float, float]]]:
    """Room id -> its floor loop, clockwise seen from above (ProcTHOR's winding), edges split."""
    out = {}
    for r in house.rooms:
        others = [p for o in house.rooms if o.id != r.id for p in o.polygon]
        ccw = _split_ring(r.polygon, others)
        out[r.id] = [ccw[0], *reversed(ccw[1:])]
    return out


def _wall_json(w: _Wall, material: Mapping[str, Any], room_id: str) -> dict[str, Any]:
    (x0, z0), (x1, z1) = w.a, w.b
    return {
        "id": w.id,
        "roomId": room_id,
        "polygon": [_v(x0, 0, z0), _v(x1, 0, z1), _v(x0, CEILING_HEIGHT, z0), _v(x1, CEILING_HEIGHT, z1)],
        "material": dict(material),
    }


def _opening(kind: str, asset: Mapping[str, Any], wall: _Wall, sill: float) -> dict[str, Any]:
    """holePolygon and assetPosition of ``asset`` centred on ``wall`` (wall-local x from its first point)."""
    hole = asset["hole"]
    off = hole["offset"]
    width = asset["width"] if kind == "door" else hole["max"]["x"]
    start = (wall.length - width) / 2.0
    lo = {"x": round(start - off["x"], 6), "y": round(sill, 6), "z": 0}
    height = asset["height"] if kind == "door" else hole["max"]["y"]
    hi = {"x": round(start + width - off["x"], 6), "y": round(sill + height - off["y"], 6), "z": 0}
    return {
        "holePolygon": [lo, hi],
        "assetPosition": {"x": round(lo["x"] + off["x"] + asset["width"] / 2.0, 6),
                          "y": round(lo["y"] + off["y"] + asset["height"] / 2.0, 6), "z": 0},
    }


def _spanning_doors(
    house: House, hub: str, interior: dict[frozenset[str], list[tuple[_Wall, _Wall]]], door_w: float
) -> list[tuple[_Wall, _Wall]]:
    """Breadth-first from ``hub``: one door per tree edge, on the pair's longest shared wall."""
    usable = {pair: max(ws, key=lambda w: (w[0].length, w[0].id)) for pair, ws in interior.items()
              if max(w[0].length for w in ws) >= door_w + 2 * OPENING_MARGIN}
    seen, queue, out = {hub}, [hub], []
    order = {r.id: i for i, r in enumerate(house.rooms)}
    while queue:
        cur = queue.pop(0)
        nbrs = sorted((next(iter(p - {cur})) for p in usable if cur in p), key=lambda r: order[r])
        for nb in nbrs:
            if nb not in seen:
                seen.add(nb)
                queue.append(nb)
                w0, w1 = usable[frozenset((cur, nb))]
                out.append((w0, w1) if w0.room_id == cur else (w1, w0))
    return out


def house_structure(house: House, palettes: Mapping[str, Sequence[Colour]] | None = None) -> dict[str, Any]:
    """The ProcTHOR structure of a cpscene-schema ``house``, without objects: rooms (clockwise floor
    polygons, ``roomType``, floor material), walls (one per split room edge, plus exterior walls),
    doors (a breadth-first spanning tree of the rooms from the living room, or the largest room, over
    shared walls long enough for ``DOOR_ASSET``, plus one exterior door there), one window per room
    of ``WINDOW_ROOM_TYPES`` on its longest free exterior wall, ProcTHOR's lights, and materials chosen
    from ``palettes`` (room id -> target palette; see :func:`choose_materials`)."""
    palettes = palettes or {}
    data = thor_data()
    door_asset = next(d for d in data["doors"] if d["assetId"] == DOOR_ASSET)
    loops = _loops(house)
    walls: dict[str, list[_Wall]] = {}
    owners: dict[tuple[tuple[float, float], tuple[float, float]], list[_Wall]] = {}
    for r in house.rooms:
        loop = loops[r.id]
        ws = []
        for i in range(len(loop)):
            a, b = loop[i], loop[(i + 1) % len(loop)]
            w = _Wall(f"wall|{_tag(r.id)}|{_pos_id(a, b)}", r.id, a, b)
            ws.append(w)
            owners.setdefault(_seg_key(a, b), []).append(w)
        walls[r.id] = ws
    interior: dict[frozenset[str], list[tuple[_Wall, _Wall]]] = {}
    exterior: list[_Wall] = []
    for ws in owners.values():
        if len(ws) == 2:
            interior.setdefault(frozenset((ws[0].room_id, ws[1].room_id)), []).append((ws[0], ws[1]))
        else:
            exterior.extend(ws)
    hub_room = max(house.rooms, key=lambda r: ("living_room" in r.labels, r.area, r.id))
    mats = {r.id: choose_materials(palettes.get(r.id, ())) for r in house.rooms}
    _, wall_mats, _ = _material_colours()
    hub_palette = palettes.get(hub_room.id, ())
    ext_material = ({"name": _nearest(wall_mats, max(hub_palette, key=lambda c: (c.lab[0], c.rgb)))}
                    if hub_palette else {"name": wall_mats[0][0]})

    doors: list[dict[str, Any]] = []
    used: set[str] = set()
    for w0, w1 in _spanning_doors(house, hub_room.id, interior, door_asset["width"]):
        doors.append({
            "id": f"door|{_tag(w0.room_id)}|{_tag(w1.room_id)}",
            "assetId": door_asset["assetId"],
            "room0": w0.room_id, "room1": w1.room_id, "wall0": w0.id, "wall1": w1.id,
            **_opening("door", door_asset, w0, 0.0),
            "openable": True, "openness": 1,
        })
        used.update((w0.id, w1.id))
    fits = [w for w in exterior if w.room_id == hub_room.id and w.length >= door_asset["width"] + 2 * OPENING_MARGIN]
    if fits:
        w = max(fits, key=lambda w: (w.length, w.id))
        doors.append({
            "id": f"door|{_tag(w.room_id)}|exterior",
            "assetId": door_asset["assetId"],
            "room0": w.room_id, "room1": w.room_id, "wall0": w.id, "wall1": f"wall|exterior|{_pos_id(w.a, w.b)}",
            **_opening("door", door_asset, w, 0.0),
            "openable": False, "openness": 0,
        })
        used.add(w.id)
    windows = []
    for r in house.rooms:
        if not WINDOW_ROOM_TYPES & set(r.labels):
            continue
        free = [w for w in exterior if w.room_id == r.id and w.id not in used]
        for w in sorted(free, key=lambda w: (-w.length, w.id)):
            fitting = [a for a in data["windows"] if not a["assetId"].startswith("Window_Bay")
                       and a["width"] <= min(WINDOW_SHARE * w.length, w.length - 2 * OPENING_MARGIN)]
            if not fitting:
                continue
            asset = max(fitting, key=lambda a: (a["width"], -a["height"], a["assetId"]))
            sill = min(max((CEILING_HEIGHT - asset["height"]) / 2.0, 0.3), CEILING_HEIGHT - asset["height"] - 0.1)
            windows.append({
                "id": f"window|{_tag(r.id)}|0",
                "assetId": asset["assetId"],
                "room0": r.id, "room1": r.id, "wall0": w.id, "wall1": f"wall|exterior|{_pos_id(w.a, w.b)}",
                **_opening("window", asset, w, sill),
            })
            break
    from shapely.geometry import Polygon

    rooms_json: list[dict[str, Any]] = []
    walls_json: list[dict[str, Any]] = []
    lights = [_directional_light()]
    for r in house.rooms:
        loop = loops[r.id]
        rooms_json.append({
            "id": r.id,
            "roomType": room_type(r.labels),
            "floorPolygon": [_v(x, 0, z) for x, z in loop],
            "floorMaterial": mats[r.id].floor,
            "ceilings": [],
            "children": [],
        })
        walls_json.extend(_wall_json(w, mats[r.id].wall, r.id) for w in walls[r.id])
        c = Polygon(r.polygon).centroid
        lights.append(_point_light(f"light_{_tag(r.id)}", c.x, c.y))
    for w in exterior:
        wj = _wall_json(w, ext_material, "exterior")
        wj["id"] = f"wall|exterior|{_pos_id(w.a, w.b)}"
        wj["polygon"] = list(reversed(wj["polygon"]))
        walls_json.append(wj)
    return {
        "rooms": rooms_json,
        "walls": walls_json,
        "doors": doors,
        "windows": windows,
        "objects": [],
        "proceduralParameters": {
            "ceilingMaterial": {"name": "PureWhite"},
            "floorColliderThickness": 1.0,
            "receptacleHeight": 0.7,
            "lights": lights,
            "reflections": [],
            "skyboxId": "Sky1",
        },
        "metadata": {"schema": THOR_SCHEMA, "agent": _agent(hub_room, [], load_catalog())},
    }


def _shadow(bias: float) -> dict[str, Any]:
    return {"type": "Soft", "strength": 1, "normalBias": 0, "bias": bias, "nearPlane": 0.2,
            "resolution": "FromQualitySettings"}


def _directional_light() -> dict[str, Any]:
    return {"id": "DirectionalLight", "type": "directional", "position": _v(0.84, 0.1855, -1.09),
            "rotation": _v(43.375, -3.902, -63.618), "intensity": 0.35, "indirectMultiplier": 1.0,
            "rgb": {"r": 1.0, "g": 1.0, "b": 1.0}, "shadow": _shadow(0.0)}


def _point_light(light_id: str, x: float, z: float) -> dict[str, Any]:
    return {"id": light_id, "type": "point", "position": _v(x, CEILING_HEIGHT - 0.2, z), "intensity": 0.75,
            "range": 15, "rgb": {"r": 1.0, "g": 0.855, "b": 0.722}, "shadow": _shadow(0.05)}


def _agent(room: Room, objects: Sequence[Mapping[str, Any]], catalog: Catalog) -> dict[str, Any]:
    """A standing start in ``room``: the point of the free floor farthest from walls and objects."""
    from shapely.geometry import Polygon
    from shapely.ops import polylabel, unary_union

    poly = Polygon(room.polygon)
    boxes = [Polygon(footprint(o["position"]["x"], o["position"]["z"], catalog.get(o["assetId"]).width,
                               catalog.get(o["assetId"]).depth, o["rotation"]["y"])).buffer(AGENT_CLEARANCE)
             for o in objects]
    free = poly.difference(unary_union(boxes)) if boxes else poly
    if free.is_empty:
        free = poly
    if free.geom_type != "Polygon":
        free = max(free.geoms, key=lambda g: g.area)
    p = polylabel(free, tolerance=0.05)
    return {"horizon": 30, "position": _v(p.x, AGENT_Y, p.y), "rotation": {"x": 0, "y": 0, "z": 0},
            "standing": True}


def _blocked(agent: Mapping[str, Any], objects: Sequence[Mapping[str, Any]], catalog: Catalog) -> bool:
    from shapely.geometry import Point, Polygon

    pos = agent.get("position")
    if not isinstance(pos, Mapping) or not all(isinstance(pos.get(k), int | float) for k in ("x", "z")):
        return False
    p = Point(pos["x"], pos["z"])
    for o in objects:
        inst = catalog.get(o["assetId"])
        if Polygon(footprint(o["position"]["x"], o["position"]["z"], inst.width, inst.depth,
                             o["rotation"]["y"])).buffer(AGENT_CLEARANCE / 2).contains(p):
            return True
    return False


def _room_at(house: House, agent: Mapping[str, Any]) -> Room | None:
    from shapely.geometry import Point, Polygon

    pos = agent["position"]
    return next((r for r in house.rooms if Polygon(r.polygon).contains(Point(pos["x"], pos["z"]))), None)


# ------------------------------------------------------------------ public API
def to_ai2thor(house: House, result: Any, problem: Problem | None = None) -> dict[str, Any]:
    """The AI2-THOR / ProcTHOR house dict of ``result`` (a Result, its JSON, or a Scene) on ``house``.

    ``problem`` (default: ``result.problem``, else rebuilt from the house and the scene's list ids) gives
    the target palettes for the materials and, for rooms whose scene has no poses, the indicative packing
    (:func:`cpscene.export.layout.indicative_poses`, labelled ``"indicative"``). Every object's
    ``assetId`` must be in the packaged catalog.
    """
    from cpscene.export.layout import indicative_poses
    from cpscene.export.result_view import result_scene

    scene = result_scene(result)
    if problem is None:
        problem = getattr(result, "problem", None)
    unposed = any(not r.poses and any(p.theta > 0 and p.instance_id for p in r.placements) for r in scene.rooms)
    if problem is None and unposed:
        from cpscene.prepare import build_problem_for_scene

        problem = build_problem_for_scene(house, scene, style=house.style)
    if problem is not None and unposed:
        scene = indicative_poses(problem, scene)
    if problem is not None:
        palettes: dict[str, Sequence[Colour]] = {r.room_id: r.target_palette for r in problem.rooms}
    elif house.thor is None and (house.style is not None or all(r.style is not None for r in house.rooms)):
        from cpscene.style import target_palettes

        palettes = {k: v.colours for k, v in target_palettes(house, house.style).items()}
    else:
        palettes = {}
    catalog, fin = with_fixture_assets(load_catalog()), load_finishes()
    if house.thor is not None:
        out = copy.deepcopy(dict(house.thor))
        replaced = out.get("objects") or []
    else:
        out = house_structure(house, palettes)
        replaced = []
    objects: list[dict[str, Any]] = []
    per_room: dict[str, list[dict[str, Any]]] = {}
    for r in house.rooms:
        rs = scene.room(r.id)
        if rs is None:
            continue
        per_room[r.id] = _room_objects(rs, catalog, fin)
        objects.extend(per_room[r.id])
    out["objects"] = objects
    meta = out.get("metadata")
    if not isinstance(meta, dict):
        meta = out["metadata"] = {"schema": THOR_SCHEMA}
    meta.setdefault("schema", THOR_SCHEMA)
    hub = max(house.rooms, key=lambda r: ("living_room" in r.labels, r.area, r.id))
    agent = meta.get("agent")
    moved: Any = None
    if house.thor is None or not isinstance(agent, dict):
        meta["agent"] = _agent(hub, per_room.get(hub.id, []), catalog)
    elif _blocked(agent, objects, catalog):
        # the input's start now stands in furniture: move it to free floor, keep the old one
        moved = copy.deepcopy(agent.get("position"))
        host = _room_at(house, agent) or hub
        agent["position"] = _agent(host, per_room.get(host.id, []), catalog)["position"]
    from cpscene import __version__

    meta["cpscene"] = {
        "generator": f"cpscene {__version__}",
        "house": house.name,
        "arrangement": {rs.room_id: rs.arrangement for rs in scene.rooms},
        **({"input_objects": replaced} if replaced else {}),
        **({"agent_moved_from": moved} if moved is not None else {}),
    }
    return out


def ai2thor_json(house: House, result: Any, problem: Problem | None = None) -> bytes:
    """``house.json`` bytes: :func:`to_ai2thor`, indented, keys sorted (as ProcTHOR writes houses)."""
    return (json.dumps(to_ai2thor(house, result, problem), indent=2, sort_keys=True, allow_nan=False)
            + "\n").encode("utf-8")


def _walk(objects: Sequence[Mapping[str, Any]]) -> list[tuple[Mapping[str, Any], Mapping[str, Any] | None]]:
    out: list[tuple[Mapping[str, Any], Mapping[str, Any] | None]] = []
    for o in objects:
        out.append((o, None))
        out.extend((c, o) for c in o.get("children") or [])
    return out


def validate_ai2thor(data: Mapping[str, Any], catalog: Catalog | None = None) -> list[str]:
    """Problems of an AI2-THOR house dict against the packaged asset dimensions (empty = valid).

    Every object's ``assetId`` is in the catalog; its bounding box, turned by its yaw, lies inside the
    floor polygon of a room; no two floor objects (underside at y = 0) overlap (by more than
    ``AREA_TOLERANCE``); every child stands on its parent (underside at the parent's top, within
    ``HEIGHT_TOLERANCE``, and its centre over the parent's footprint); object ids are unique.
    """
    from shapely.geometry import Point, Polygon

    catalog = with_fixture_assets(catalog or load_catalog())
    problems: list[str] = []
    rooms = []
    for r in data.get("rooms") or []:
        rooms.append((str(r.get("id")), Polygon([(p["x"], p["z"]) for p in r["floorPolygon"]]).buffer(1e-6)))
    ids: set[str] = set()
    floor: list[tuple[str, Polygon]] = []
    shapes: dict[int, Polygon] = {}
    for o, parent in _walk(data.get("objects") or []):
        oid = str(o.get("id"))
        if oid in ids:
            problems.append(f"object id {oid!r} is used twice")
        ids.add(oid)
        try:
            inst = catalog.get(str(o.get("assetId")))
        except KeyError:
            problems.append(f"{oid}: assetId {o.get('assetId')!r} is not in the packaged catalog")
            continue
        pos, yaw = o["position"], float(o["rotation"]["y"])
        fp = Polygon(footprint(pos["x"], pos["z"], inst.width, inst.depth, yaw))
        shapes[id(o)] = fp
        inside = [rid for rid, poly in rooms if poly.contains(fp)]
        if not inside:
            hosts = [rid for rid, poly in rooms if poly.contains(Point(pos["x"], pos["z"]))]
            where = f"room {hosts[0]!r}" if hosts else "any room"
            problems.append(f"{oid} ({inst.id}): its footprint at yaw {yaw:g} is not inside {where}")
        bottom = pos["y"] - inst.height / 2.0
        if parent is None:
            if abs(bottom) <= HEIGHT_TOLERANCE:
                floor.append((oid, fp))
            continue
        try:
            pinst = catalog.get(str(parent.get("assetId")))
        except KeyError:
            continue
        top = parent["position"]["y"] + pinst.height / 2.0
        if abs(bottom - top) > HEIGHT_TOLERANCE:
            problems.append(f"{oid}: its underside ({bottom:.3f} m) is not on its parent {parent.get('id')!r} "
                            f"(top {top:.3f} m)")
        pfp = shapes.get(id(parent))
        if pfp is not None and not pfp.buffer(1e-6).contains(Point(pos["x"], pos["z"])):
            problems.append(f"{oid}: its centre is not over its parent {parent.get('id')!r}")
    for i in range(len(floor)):
        for j in range(i):
            shared = floor[i][1].intersection(floor[j][1]).area
            if shared > AREA_TOLERANCE:
                problems.append(f"{floor[i][0]} overlaps {floor[j][0]} by {shared:.4f} m2")
    return problems


def round_trip_problems(house: House, data: Mapping[str, Any]) -> list[str]:
    """How ``data`` (an exported house) read back by cpscene's AI2-THOR reader differs from ``house``
    in its rooms: ids and order, labels, areas (1e-9 m2) and floor polygons (as point sets: a split
    edge adds collinear corners). Empty when the round trip holds."""
    from shapely.geometry import Polygon

    from cpscene.house import parse_house

    back = parse_house(dict(data), source="exported house")
    problems: list[str] = []
    if [r.id for r in back.rooms] != [r.id for r in house.rooms]:
        return [f"room ids {[r.id for r in back.rooms]} != {[r.id for r in house.rooms]}"]
    for a, b in zip(house.rooms, back.rooms, strict=True):
        if a.labels != b.labels:
            problems.append(f"room {a.id!r}: labels {b.labels} != {a.labels}")
        if abs(a.area - b.area) > 1e-9:
            problems.append(f"room {a.id!r}: area {b.area} != {a.area}")
        if Polygon(a.polygon).symmetric_difference(Polygon(b.polygon)).area > 1e-9:
            problems.append(f"room {a.id!r}: the floor polygon changed")
    return problems


def check_export(house: House, result: Any, problem: Problem | None = None) -> tuple[dict[str, Any], list[str]]:
    """Export ``result`` and check it: (house dict, problems). The problems name every object-count
    mismatch with the scene's copies, asset id missing from the catalog, :func:`validate_ai2thor`
    fault and :func:`round_trip_problems` difference; empty when the export is right."""
    from cpscene.export.result_view import result_scene

    data = to_ai2thor(house, result, problem)
    problems = validate_ai2thor(data)
    scene = result_scene(result)
    copies = sum(p.theta for r in scene.rooms for p in r.placements if p.instance_id)
    objects = _walk(data["objects"])
    if len(objects) != copies:
        problems.append(f"{len(objects)} objects written for {copies} copies in the scene")
    problems.extend(round_trip_problems(house, data))
    return data, problems


__all__ = [
    "CEILING_HEIGHT",
    "THOR_SCHEMA",
    "RoomMaterials",
    "ai2thor_json",
    "check_export",
    "choose_materials",
    "footprint",
    "house_structure",
    "room_type",
    "round_trip_problems",
    "thor_data",
    "thor_yaw",
    "to_ai2thor",
    "validate_ai2thor",
]
