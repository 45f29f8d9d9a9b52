"""``scene.glb``: a glTF 2.0 binary scene of the answer (trimesh builds it, cpscene finishes the JSON).

- one node ``floor:<room id>`` per room: the room polygon extruded by ``FLOOR_THICKNESS`` (top face at
  height 0), light grey;
- one node ``obj:<room id>:<category>:<copy>`` per object copy, at its :class:`~cpscene.scene.Pose`
  (the solved layout, or for rooms without one the indicative packing of
  :func:`cpscene.export.layout.indicative_poses`): the instance's catalog box (width x depth x height,
  turned by the pose's rotation, its underside at the pose's elevation), cut into one horizontal slab per
  part class of the instance (bottom to top in the instance's class order, equal heights), so every part
  class shows its finish. Each slab is a child node ``obj:...:<copy>:<class>`` whose mesh uses the
  material named after the chosen finish.
- colours: glTF's ``baseColorFactor`` is linear, so each finish's sRGB colour (as ``scene.json`` writes it,
  6 decimals) is decoded with the sRGB transfer function (colour-science) and written exactly (trimesh
  would round it to 8 bits);
- ``extras``: each object node carries ``room_id``, ``category``, ``copy``, ``instance_id``, ``finishes``
  (part class -> finish name), ``rotation``, ``support``, ``elevation`` and ``arrangement``
  (``"solved"`` or ``"indicative"``); each slab mesh its ``class`` and ``finish``; each material its
  ``finish``, ``class`` and sRGB ``hex``; ``asset.generator`` is ``cpscene <version>``.

Axes: glTF is Y-up, so plan (x east, y north, z up) maps to glTF (x, z, -y) - a viewer shows the plan
from above with north away from the camera's default view. Units: metres.
"""

from __future__ import annotations

import io
import json
import struct
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from cpscene.export.layout import (
    FinishInfo,
    finish_infos,
    hex_of,
    indicative_poses,
    instance_option,
)
from cpscene.export.result_view import view
from cpscene.problem import InstanceOption, Problem, RoomProblem
from cpscene.scene import Pose, Scene

FLOOR_THICKNESS = 0.02
FLOOR_RGB = (225 / 255, 220 / 255, 210 / 255)
#: colour of a part class whose finish cannot be resolved.
UNKNOWN_RGB = (0.6, 0.6, 0.6)
#: colour of a reserved fixture zone without an asset (a shower stall, a kitchen sink): pale blue.
ZONE_RGB = (0.86, 0.91, 0.96)


def srgb_to_linear(rgb: tuple[float, ...]) -> tuple[float, float, float]:
    """The IEC 61966-2-1 sRGB decoding of ``rgb`` in [0, 1] (colour-science's ``cctf_decoding``)."""
    import colour
    import numpy as np

    out = colour.cctf_decoding(np.clip(np.asarray(rgb, dtype=float), 0.0, 1.0), function="sRGB")
    return float(out[0]), float(out[1]), float(out[2])


def _as_written(rgb: tuple[float, ...]) -> tuple[float, float, float]:
    """The sRGB triple as ``scene.json`` writes it (6 decimals)."""
    return round(rgb[0], 6), round(rgb[1], 6), round(rgb[2], 6)


@dataclass(frozen=True)
class _Part:
    cls: str
    finish: str
    srgb: tuple[float, float, float]


def _parts(inst: InstanceOption, infos: tuple[FinishInfo, ...]) -> list[_Part]:
    by_cls = {f.cls: f for f in infos}
    out = []
    for cls in inst.classes or ("unknown",):
        f = by_cls.get(cls)
        if f is None:
            out.append(_Part(cls, "unknown", UNKNOWN_RGB))
        else:
            out.append(_Part(cls, f.name, _as_written(f.colour.rgb) if f.colour is not None else UNKNOWN_RGB))
    return out


def _fixture_parts(pose: Pose) -> tuple[Any, list[_Part]]:
    """A fixture's instance (``cpscene.layout.fixtures``) and its one part: the counter's stone
    finish, a zone drawn in ZONE_RGB; (None, []) when the pose is no fixture."""
    from cpscene.layout.fixtures import fixture_finish, fixture_instance
    from cpscene.vocab import FIXTURES

    inst = fixture_instance(pose.instance_id) if pose.category in FIXTURES else None
    if inst is None:
        return None, []
    f = fixture_finish(pose.category)
    if f is not None:
        return inst, [_Part(f.cls, f.name, _as_written(f.colour.rgb))]
    zone = inst.id.startswith("zone:")
    return inst, [_Part("fixture", f"{pose.category} {'zone' if zone else 'asset'}", ZONE_RGB if zone else UNKNOWN_RGB)]


def _material(name: str) -> Any:
    from trimesh.visual.material import PBRMaterial

    # the colour is written exactly (linear) by _finish_gltf; trimesh only carries the name
    return PBRMaterial(name=name, baseColorFactor=[255, 255, 255, 255], metallicFactor=0.0, roughnessFactor=0.8)


def _slab(width_x: float, depth_y: float, z0: float, height: float, x: float, y: float, to_y_up: Any = None) -> Any:
    """A box mesh (plan z-up; ``to_y_up``: a 4 x 4 transform applied to its vertices): the unit
    box's vertices scaled and moved (trimesh's box constructor per slab dominated exporting
    buildings)."""
    import numpy as np
    import trimesh

    unit = _unit_box()
    verts = unit.vertices * np.array([width_x, depth_y, height]) + np.array([x, y, z0 + height / 2.0])
    if to_y_up is not None:
        verts = verts @ to_y_up[:3, :3].T + to_y_up[:3, 3]
    return trimesh.Trimesh(verts, unit.faces.copy(), process=False)


@lru_cache(maxsize=1)
def _unit_box() -> Any:
    import trimesh

    return trimesh.creation.box(extents=(1.0, 1.0, 1.0))


def floor_mesh(polygon: tuple[tuple[float, float], ...], thickness: float = FLOOR_THICKNESS) -> Any:
    """The room polygon extruded downwards by ``thickness`` (top face at z = 0).

    Triangulated with shapely's constrained Delaunay triangulation, so no triangulation
    engine (triangle, mapbox-earcut) is needed.
    """
    import numpy as np
    import shapely
    import trimesh
    from shapely.geometry import Polygon

    poly = shapely.geometry.polygon.orient(Polygon(polygon), 1.0)
    ring = list(poly.exterior.coords)[:-1]
    index = {(round(x, 9), round(y, 9)): i for i, (x, y) in enumerate(ring)}
    n = len(ring)
    faces: list[list[int]] = []
    for tri in shapely.constrained_delaunay_triangles(poly).geoms:
        pts = list(shapely.geometry.polygon.orient(tri, 1.0).exterior.coords)[:3]
        ids = [index[(round(x, 9), round(y, 9))] for x, y in pts]
        faces.append(ids)  # top, counter-clockwise seen from above
        faces.append([ids[0] + n, ids[2] + n, ids[1] + n])  # bottom
    for i in range(n):
        j = (i + 1) % n
        faces.append([i, i + n, j + n])
        faces.append([i, j + n, j])
    verts = [(x, y, 0.0) for x, y in ring] + [(x, y, -thickness) for x, y in ring]
    return trimesh.Trimesh(np.array(verts), np.array(faces), process=True)


@dataclass
class _Built:
    scene: Any
    #: node name -> extras
    node_extras: dict[str, dict[str, Any]]
    #: material name -> (linear rgb, extras)
    materials: dict[str, tuple[tuple[float, float, float], dict[str, Any]]]


def _build(problem: Problem, result: Any) -> _Built:
    import numpy as np
    import trimesh

    rv = view(problem, result)
    posed: Scene = indicative_poses(problem, rv.scene)
    scene = trimesh.Scene()
    node_extras: dict[str, dict[str, Any]] = {}
    materials: dict[str, tuple[tuple[float, float, float], dict[str, Any]]] = {}
    mats: dict[tuple[str, tuple[float, float, float]], Any] = {}

    def material(name: str, srgb: tuple[float, float, float], extras: dict[str, Any]) -> Any:
        """One material per (finish, colour); a name reused with another colour gets its hex appended."""
        key = (name, srgb)
        if key not in mats:
            unique = name if name not in materials else f"{name} {hex_of(srgb)}"
            mats[key] = _material(unique)
            materials[unique] = (srgb_to_linear(srgb), {**extras, "hex": hex_of(srgb)})
        return mats[key]

    # plan z-up -> glTF y-up: (x, y, z) -> (x, z, -y), applied to every mesh as it is made (the
    # scene-wide apply_transform re-hashed the whole graph per node: minutes at 200 rooms)
    to_y_up = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=float)
    for room in problem.rooms:
        floor = floor_mesh(room.polygon)
        floor.apply_transform(to_y_up)
        fname = f"floor:{room.room_id}"
        floor.visual = trimesh.visual.TextureVisuals(material=material(fname, FLOOR_RGB, {"room_id": room.room_id}))
        scene.add_geometry(floor, node_name=fname, geom_name=fname)
        rs = posed.room(room.room_id)
        if rs is None:
            continue
        for pose in rs.poses:
            _add_object(scene, room, rs.placement(pose.category), pose, rs.arrangement, material, node_extras,
                        to_y_up)
    scene.metadata.update({"generator": "cpscene", "house": problem.name})
    return _Built(scene, node_extras, materials)


def _add_object(
    scene: Any, room: RoomProblem, placement: Any, pose: Pose, arrangement: str, material: Any,
    node_extras: dict[str, dict[str, Any]], to_y_up: Any,
) -> None:
    import numpy as np
    from trimesh.visual import TextureVisuals

    inst: Any = instance_option(room, pose.category, pose.instance_id)
    fixture = ""
    if inst is not None:
        infos = finish_infos(room, inst, dict(placement.finishes)) if placement is not None else ()
        parts = _parts(inst, infos)
    else:
        inst, parts = _fixture_parts(pose)
        if inst is None:
            return
        fixture = "zone" if inst.id.startswith("zone:") else "asset"
    turned = pose.rotation in (90, 270)
    ex, ey = (inst.depth, inst.width) if turned else (inst.width, inst.depth)
    node = f"obj:{room.room_id}:{pose.category}:{pose.copy}"
    scene.graph.update(frame_to=node, frame_from=scene.graph.base_frame, matrix=np.eye(4))
    node_extras[node] = {
        "room_id": room.room_id,
        "category": pose.category,
        "copy": pose.copy,
        "instance_id": inst.id,
        "finishes": {p.cls: p.finish for p in parts},
        "rotation": pose.rotation,
        "support": pose.support,
        "elevation": pose.elevation,
        "arrangement": arrangement,
        **({"fixture": fixture} if fixture else {}),
    }
    h = inst.height / len(parts)
    for k, part in enumerate(parts):
        mesh = _slab(ex, ey, pose.elevation + k * h, h, pose.x, pose.y, to_y_up)
        mesh.visual = TextureVisuals(material=material(part.finish, part.srgb, {"finish": part.finish, "class": part.cls}))
        mesh.metadata.update({"class": part.cls, "finish": part.finish, "instance_id": inst.id})
        name = f"{node}:{part.cls}"
        scene.add_geometry(mesh, node_name=name, geom_name=name, parent_node_name=node)


def build_scene(problem: Problem, result: Any) -> Any:
    """The :class:`trimesh.Scene` (Y-up) of ``result`` on ``problem`` (colours not yet exact)."""
    return _build(problem, result).scene


def _finish_gltf(doc: dict[str, Any], built: _Built) -> None:
    from cpscene import __version__

    doc.setdefault("asset", {})["generator"] = f"cpscene {__version__}"
    for m in doc.get("materials", []):
        entry = built.materials.get(m.get("name", ""))
        if entry is None:
            continue
        linear, extras = entry
        pbr = m.setdefault("pbrMetallicRoughness", {})
        pbr["baseColorFactor"] = [linear[0], linear[1], linear[2], 1.0]
        m["extras"] = extras
    for n in doc.get("nodes", []):
        node_extras = built.node_extras.get(n.get("name", ""))
        if node_extras is not None:
            n["extras"] = node_extras


def _rewrite_json_chunk(glb: bytes, edit: Any) -> bytes:
    """``glb`` with its JSON chunk decoded, passed to ``edit`` and re-encoded (padded to 4 bytes)."""
    magic, version, _ = struct.unpack_from("<4sII", glb, 0)
    length, kind = struct.unpack_from("<II", glb, 12)
    if magic != b"glTF" or kind != 0x4E4F534A:
        raise ValueError("not a GLB with a leading JSON chunk")
    doc = json.loads(glb[20:20 + length].decode("utf-8"))
    edit(doc)
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode("utf-8")
    text += b" " * (-len(text) % 4)
    rest = glb[20 + length:]
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + rest
    return struct.pack("<4sII", b"glTF", version, 12 + len(body)) + body


def scene_glb(problem: Problem, result: Any) -> bytes:
    """``scene.glb`` bytes."""
    built = _build(problem, result)
    data = bytes(built.scene.export(file_type="glb"))
    return _rewrite_json_chunk(data, lambda doc: _finish_gltf(doc, built))


def glb_json(data: bytes) -> dict[str, Any]:
    """The JSON chunk of GLB bytes (for checks and tests)."""
    length = struct.unpack_from("<I", data, 12)[0]
    doc: dict[str, Any] = json.loads(data[20:20 + length].decode("utf-8"))
    return doc


def load_glb(data: bytes) -> Any:
    """Load GLB bytes back as a :class:`trimesh.Scene` (for checks and tests)."""
    import trimesh

    return trimesh.load(io.BytesIO(data), file_type="glb", force="scene")


__all__ = ["FLOOR_THICKNESS", "build_scene", "floor_mesh", "glb_json", "load_glb", "scene_glb", "srgb_to_linear"]
