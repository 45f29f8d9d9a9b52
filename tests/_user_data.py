"""Fixture builders for user data: meshes (trimesh), 3D-FUTURE, 3D-FRONT and Structured3D
folders, written from the published format descriptions (the data sets are not downloadable
here). Every builder is small and deterministic; the known values are returned or documented
so that tests can check the importers against them."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

RGBA = tuple[int, int, int, int]


def _texture(colours: Sequence[tuple[int, int, int]], size: int = 8) -> Any:
    """An image of vertical stripes of equal width, one per colour."""
    from PIL import Image

    img = np.zeros((size, size, 3), dtype=np.uint8)
    n = len(colours)
    for i, c in enumerate(colours):
        img[:, i * size // n:(i + 1) * size // n] = c
    return Image.fromarray(img)


def part(kind: str, extents: tuple[float, float, float], offset: tuple[float, float, float], material: str,
         rgba: RGBA | None = None, texture: Sequence[tuple[int, int, int]] | None = None,
         simple: bool = False) -> Any:
    """A box (extents x, y, z) or a cylinder (radius = x / 2, height along the file's z) with a
    material: a base colour factor, or a striped texture (``simple``: an OBJ-style material)."""
    import trimesh
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial, SimpleMaterial

    if kind == "box":
        m = trimesh.creation.box(extents=extents)
    else:
        m = trimesh.creation.cylinder(radius=extents[0] / 2, height=extents[2], sections=24)
    m.apply_translation(offset)
    img = _texture(texture) if texture else None
    uv = np.random.default_rng(0).random((len(m.vertices), 2)) if img is not None else None
    if simple:
        mat = SimpleMaterial(name=material, diffuse=list(rgba or (255, 255, 255, 255)), image=img)
    else:
        mat = PBRMaterial(name=material, baseColorFactor=list(rgba or (255, 255, 255, 255)), baseColorTexture=img)
    m.visual = TextureVisuals(uv=uv, material=mat)
    return m


def y_up(width: float, depth: float, height: float) -> tuple[float, float, float]:
    """Extents of a box of footprint width x depth and height, in a Y-up file."""
    return (width, height, depth)


def write_scene(path: Path, parts: Sequence[Any]) -> Path:
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    scene = trimesh.Scene()
    for i, p in enumerate(parts):
        scene.add_geometry(p, geom_name=f"g{i}")
    suffix = path.suffix.lower()
    if suffix == ".obj":
        write_obj(path, parts)
    elif suffix in (".ply", ".stl"):
        trimesh.util.concatenate(list(parts)).export(str(path))
    else:
        scene.export(str(path))
    return path


def write_obj(path: Path, parts: Sequence[Any], mtl_name: str | None = None) -> Path:
    """An OBJ with its MTL and textures next to it (``mtl_name`` e.g. model.mtl)."""
    from trimesh.exchange.obj import export_obj

    path.parent.mkdir(parents=True, exist_ok=True)
    import trimesh

    mesh = parts[0] if len(parts) == 1 else trimesh.Scene(list(parts))
    name = mtl_name or f"{path.stem}.mtl"
    text, files = export_obj(mesh, include_texture=True, mtl_name=name, return_texture=True)
    path.write_text(text)
    for fname, data in files.items():
        (path.parent / fname).write_bytes(data)
    return path


# --------------------------------------------------------------------------- a mesh library
@dataclass(frozen=True)
class MeshSpec:
    """One generated piece of furniture: its file, category and the values the import must find."""

    file: str
    category: str
    width: float
    depth: float
    height: float
    #: material name -> (expected rgb 0-255, area in m^2) of base-colour parts
    colours: dict[str, tuple[tuple[int, int, int], float]]


#: (category, footprint w x d, height, main material, colour, second material, colour)
FURNITURE: tuple[tuple[str, float, float, float, str, RGBA, str, RGBA], ...] = (
    ("bed", 1.6, 2.1, 1.0, "fabric_cover", (70, 90, 150, 255), "oak_frame", (150, 100, 55, 255)),
    ("side_table", 0.45, 0.4, 0.55, "walnut", (90, 60, 40, 255), "brass_handle", (200, 170, 60, 255)),
    ("dresser", 1.2, 0.5, 0.8, "painted_wood", (230, 230, 225, 255), "steel_handle", (160, 160, 165, 255)),
    ("sofa", 2.2, 0.9, 0.85, "linen_fabric", (180, 170, 150, 255), "wood_legs", (80, 55, 35, 255)),
    ("coffee_table", 1.1, 0.6, 0.45, "glass_top", (200, 220, 225, 255), "metal_frame", (40, 40, 45, 255)),
    ("armchair", 0.8, 0.8, 0.9, "velvet_fabric", (150, 40, 50, 255), "wood_legs", (120, 80, 50, 255)),
    ("tv_stand", 1.6, 0.45, 0.5, "oak", (170, 120, 70, 255), "black_metal", (30, 30, 30, 255)),
    ("floor_lamp", 0.4, 0.4, 1.6, "shade_fabric", (240, 235, 220, 255), "brass_stem", (190, 160, 70, 255)),
)
VARIANTS = 4  #: meshes per category (8 x 4 = 32)


def furniture_parts(w: float, d: float, h: float, mat_a: str, rgba_a: RGBA, mat_b: str, rgba_b: RGBA,
                    *, up: str = "y", scale: float = 1.0, texture: Sequence[tuple[int, int, int]] | None = None,
                    simple: bool = False) -> list[Any]:
    """A body box (the full footprint, 80 % of the height) on four cylinder legs; in a Y-up or
    Z-up frame, in file units ``1 / scale`` per metre."""
    body_h = 0.8 * h
    leg_h = h - body_h
    r = 0.04
    parts = []
    # built Z-up (x, y footprint, z height), rotated to Y-up below
    body = part("box", (w, d, body_h), (0, 0, leg_h + body_h / 2), mat_a, rgba_a, texture=texture, simple=simple)
    parts.append(body)
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(part("cyl", (2 * r, 2 * r, leg_h), (sx * (w / 2 - r), sy * (d / 2 - r), leg_h / 2),
                              mat_b, rgba_b, simple=simple))
    import trimesh

    for p in parts:
        if up == "y":  # z up -> y up: (x, y, z) -> (x, z, -y)
            p.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))
        if scale != 1.0:
            p.apply_scale(1.0 / scale)
    return parts


def part_areas(w: float, d: float, h: float) -> tuple[float, float]:
    """Surface areas (m^2) of the body box and of the four legs of :func:`furniture_parts`."""
    body_h = 0.8 * h
    leg_h = h - body_h
    r = 0.04
    body = 2 * (w * d + w * body_h + d * body_h)
    n = 24  # cylinder sections: the polygon's area and perimeter
    cap = 0.5 * n * r * r * np.sin(2 * np.pi / n)
    side = n * 2 * r * np.sin(np.pi / n) * leg_h
    return body, 4 * (2 * cap + side)


def write_mesh_library(root: Path, variants: int = VARIANTS) -> list[MeshSpec]:
    """``variants`` meshes per category of :data:`FURNITURE` under ``root/<category>/``: GLB
    (Y up, metres), OBJ with MTL (Y up), PLY (Z up, face colours) and GLB in centimetres; sizes
    and colours vary by variant."""
    specs = []
    for cat, w0, d0, h0, ma, ca, mb, cb in FURNITURE:
        for v in range(variants):
            f = 1.0 + 0.05 * v
            w, d, h = round(w0 * f, 3), round(d0 * f, 3), round(h0 * (1.0 + 0.02 * v), 3)
            shade = 1.0 - 0.12 * (v % 8)
            rgba_a: RGBA = (int(ca[0] * shade), int(ca[1] * shade), int(ca[2] * shade), 255)
            kind = ("glb", "obj", "glb_cm", "glb")[v % 4]
            name = f"{cat}/{cat}_{v}.{'obj' if kind == 'obj' else 'glb'}"
            scale = 0.01 if kind == "glb_cm" else 1.0
            parts = furniture_parts(w, d, h, ma, rgba_a, mb, cb, up="y", scale=scale, simple=kind == "obj")
            write_scene(root / name, parts)
            body, legs = part_areas(w, d, h)
            specs.append(MeshSpec(name, cat, w, d, h, {ma: (rgba_a[:3], body), mb: (cb[:3], legs)}))
    return specs


# --------------------------------------------------------------------------- 3D-FUTURE
FUTURE_MODELS: tuple[dict[str, Any], ...] = (
    {"model_id": "f-bed-1", "super-category": "Bed", "category": "King-size Bed", "style": "Modern",
     "theme": "Smooth Net", "material": "Cloth", "size": (1.8, 2.1, 1.1)},
    {"model_id": "f-bed-2", "super-category": "Bed", "category": "Double Bed", "style": "Nordic",
     "theme": None, "material": "Wood", "size": (1.5, 2.0, 0.9)},
    {"model_id": "f-night-1", "super-category": "Cabinet/Shelf/Desk", "category": "Nightstand",
     "style": "Modern", "theme": None, "material": "Wood", "size": (0.5, 0.4, 0.5)},
    {"model_id": "f-night-2", "super-category": "Cabinet/Shelf/Desk", "category": "Nightstand",
     "style": "Light Luxury", "theme": None, "material": "Marble", "size": (0.45, 0.4, 0.55)},
    {"model_id": "f-ward-1", "super-category": "Cabinet/Shelf/Desk", "category": "Wardrobe",
     "style": "Modern", "theme": None, "material": "Wood", "size": (1.2, 0.6, 2.0)},
    {"model_id": "f-sofa-1", "super-category": "Sofa", "category": "Three-seat / Multi-seat Sofa",
     "style": "Modern", "theme": None, "material": "Leather", "size": (2.3, 0.95, 0.85)},
    {"model_id": "f-sofa-2", "super-category": "Sofa", "category": "Loveseat Sofa", "style": "Nordic",
     "theme": None, "material": "Cloth", "size": (1.6, 0.9, 0.8)},
    {"model_id": "f-arm-1", "super-category": "Sofa", "category": "armchair", "style": "Vintage/Retro",
     "theme": None, "material": "Cloth", "size": (0.8, 0.8, 0.9)},
    {"model_id": "f-coffee-1", "super-category": "Table", "category": "Coffee Table", "style": "Modern",
     "theme": None, "material": "Glass", "size": (1.2, 0.6, 0.45)},
    {"model_id": "f-coffee-2", "super-category": "Table", "category": "Tea Table", "style": "New Chinese",
     "theme": None, "material": "Wood", "size": (1.0, 0.55, 0.4)},
    {"model_id": "f-tv-1", "super-category": "Cabinet/Shelf/Desk", "category": "TV Stand", "style": "Modern",
     "theme": None, "material": "Wood", "size": (1.8, 0.4, 0.5)},
    {"model_id": "f-dtable-1", "super-category": "Table", "category": "Dining Table", "style": "Nordic",
     "theme": None, "material": "Wood", "size": (1.4, 0.8, 0.75)},
    {"model_id": "f-dchair-1", "super-category": "Chair", "category": "Dining Chair", "style": "Nordic",
     "theme": None, "material": "Wood", "size": (0.45, 0.5, 0.85)},
    {"model_id": "f-dchair-2", "super-category": "Chair",
     "category": "Lounge Chair / Cafe Chair / Office Chair", "style": "Industrial", "theme": None,
     "material": "Metal", "size": (0.55, 0.55, 0.8)},
    {"model_id": "f-pendant-1", "super-category": "Lighting", "category": "Pendant Lamp", "style": "Modern",
     "theme": None, "material": "Metal", "size": (0.5, 0.5, 0.6)},
    {"model_id": "f-missing-1", "super-category": "Table", "category": "Desk", "style": "Modern",
     "theme": None, "material": "Wood", "size": (1.2, 0.6, 0.75)},
)
#: model_info entries without a mesh folder (reported, not imported) and unmapped categories.
FUTURE_NO_MESH = ("f-missing-1",)
FUTURE_UNMAPPED = ("f-pendant-1",)

_FUTURE_COLOURS: dict[str, RGBA] = {
    "Cloth": (120, 130, 160, 255), "Wood": (140, 95, 55, 255), "Marble": (225, 225, 220, 255),
    "Leather": (90, 50, 30, 255), "Glass": (190, 210, 215, 255), "Metal": (60, 60, 65, 255),
}


def write_3dfuture(root: Path) -> tuple[Path, Path]:
    """``model_info.json`` and ``3D-FUTURE-model/<model_id>/raw_model.obj`` (+ model.mtl and
    texture.png for the textured models) under ``root``; returns (model_info, models dir)."""
    models = root / "3D-FUTURE-model"
    info = []
    for i, m in enumerate(FUTURE_MODELS):
        info.append({k: v for k, v in m.items() if k != "size"})
        if m["model_id"] in FUTURE_NO_MESH:
            continue
        w, d, h = m["size"]
        rgba = _FUTURE_COLOURS[m["material"]]
        texture = [(200, 190, 170), (90, 70, 50)] if i % 3 == 0 else None
        parts = furniture_parts(w, d, h, f"{m['material'].lower()}_main", rgba, "leg_metal", (50, 50, 50, 255),
                                up="y", texture=texture, simple=True)
        write_obj(models / m["model_id"] / "raw_model.obj", parts, mtl_name="model.mtl")
    mi = root / "model_info.json"
    mi.write_text(json.dumps(info, indent=1))
    return mi, models


# --------------------------------------------------------------------------- 3D-FRONT
def _floor_mesh(uid: str, x0: float, z0: float, x1: float, z1: float) -> dict[str, Any]:
    """A rectangular Floor mesh (two triangles) in 3D-FRONT's flat xyz / faces lists (Y up)."""
    return {"uid": uid, "jid": "", "type": "Floor", "xyz": [x0, 0, z0, x1, 0, z0, x1, 0, z1, x0, 0, z1],
            "normal": [0, 1, 0] * 4, "uv": [0, 0] * 4, "faces": [0, 2, 1, 0, 3, 2], "material": "mat0"}


def _yaw_quat(deg: float) -> list[float]:
    t = np.radians(deg) / 2
    return [0.0, float(np.sin(t)), 0.0, float(np.cos(t))]


#: room type -> variants of (jid, x, z, yaw in degrees) per generated room, in a room of
#: 4 x 3.5 m or more: nightstands beside the bed's head, the coffee table in front of the
#: sofa, chairs around the dining table (so that the CSR tests find these groups).
FRONT_ROOMS: dict[str, tuple[tuple[tuple[str, float, float, float], ...], ...]] = {
    "MasterBedroom": (
        (("f-bed-1", 2.0, 1.2, 0), ("f-night-1", 0.65, 0.3, 0), ("f-night-1", 3.35, 0.3, 0), ("f-ward-1", 3.3, 3.1, 0)),
        (("f-bed-2", 2.0, 1.1, 0), ("f-night-2", 0.8, 0.3, 0), ("f-ward-1", 0.7, 3.1, 0)),
    ),
    "SecondBedroom": (
        (("f-bed-2", 1.6, 1.1, 0), ("f-night-1", 2.8, 0.3, 0)),
        (("f-bed-1", 2.0, 1.2, 0), ("f-night-2", 0.65, 0.3, 0), ("f-night-2", 3.35, 0.3, 0)),
    ),
    "LivingRoom": (
        (("f-sofa-1", 1.8, 0.6, 0), ("f-coffee-1", 1.8, 1.6, 0), ("f-tv-1", 1.8, 3.2, 180), ("f-arm-1", 3.5, 1.6, 270)),
        (("f-sofa-2", 1.5, 0.6, 0), ("f-coffee-2", 1.5, 1.5, 0), ("f-tv-1", 1.6, 3.2, 180)),
    ),
    "LivingDiningRoom": (
        (("f-sofa-1", 1.4, 0.6, 0), ("f-coffee-2", 1.4, 1.5, 0), ("f-tv-1", 1.4, 3.2, 180),
         ("f-dtable-1", 3.3, 1.8, 90), ("f-dchair-1", 2.75, 1.8, 90), ("f-dchair-1", 3.85, 1.8, 270)),
    ),
    "DiningRoom": (
        (("f-dtable-1", 2.0, 1.75, 0), ("f-dchair-1", 1.6, 1.1, 0), ("f-dchair-1", 2.4, 1.1, 0),
         ("f-dchair-2", 1.6, 2.4, 180), ("f-dchair-2", 2.4, 2.4, 180)),
    ),
    "Balcony": ((("f-dchair-2", 0.5, 0.5, 0),),),
}


def write_3dfront(root: Path, houses: int = 6) -> list[Path]:
    """``houses`` house JSON files under ``root`` (3D-FRONT scene format): each house has one room
    of every :data:`FRONT_ROOMS` type (variants alternate), each room a rectangular Floor mesh of
    4, 4.5 or 5 m by 3.5 m and its furniture as children with position, yaw quaternion and scale.
    Furniture entries reference 3D-FUTURE jids; one entry per house is ``valid: false``."""
    root.mkdir(parents=True, exist_ok=True)
    sizes = {m["model_id"]: m["size"] for m in FUTURE_MODELS}
    out = []
    for k in range(houses):
        furniture: list[dict[str, Any]] = []
        meshes: list[dict[str, Any]] = []
        rooms = []
        for r, (rtype, variants) in enumerate(FRONT_ROOMS.items()):
            jids = variants[k % len(variants)]
            length = 4.0 + (k % 3) * 0.5
            x0 = r * 10.0
            floor_uid = f"floor-{k}-{r}"
            meshes.append(_floor_mesh(floor_uid, x0, 0.0, x0 + length, 3.5))
            children = [{"ref": floor_uid, "instanceid": f"mesh/{floor_uid}", "pos": [0, 0, 0],
                         "rot": [0, 0, 0, 1], "scale": [1, 1, 1]}]
            shift = 0.1 * (k % 3)  # the houses differ a little
            for j, (jid, x, z, yaw) in enumerate(jids):
                uid = f"{k}-{r}-{j}"
                w, d, h = sizes[jid]
                furniture.append({"uid": uid, "jid": jid, "title": jid, "size": [w, h, d],
                                  "bbox": [w, h, d], "valid": True})
                children.append({"ref": uid, "instanceid": f"furniture/{j}",
                                 "pos": [x0 + x + shift, 0.0, z + shift / 2],
                                 "rot": _yaw_quat(yaw), "scale": [1, 1, 1]})
            rooms.append({"type": rtype, "instanceid": f"{rtype}-{k}", "size": length * 3.5,
                          "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "children": children})
        furniture.append({"uid": f"{k}-invalid", "jid": "f-sofa-1", "title": "broken", "valid": False})
        rooms[0]["children"].append({"ref": f"{k}-invalid", "instanceid": "furniture/x", "pos": [0, 0, 0],
                                     "rot": [0, 0, 0, 1], "scale": [1, 1, 1]})
        house = {"uid": f"house-{k:03d}", "jobid": "", "version": "2.0", "furniture": furniture,
                 "mesh": meshes, "material": [{"uid": "mat0", "jid": "", "texture": "", "color": [200, 200, 200, 255]}],
                 "extension": {}, "scene": {"room": rooms}}
        p = root / f"house-{k:03d}.json"
        p.write_text(json.dumps(house))
        out.append(p)
    (root / "not-a-house.json").write_text("{\"furniture\": 3}")
    return out


# --------------------------------------------------------------------------- Structured3D
def write_structured3d(root: Path) -> Path:
    """Two Structured3D scenes (``scene_<NNNNN>/annotation_3d.json`` with ``semantics`` and
    ``2D_rendering/<room id>/panorama/full/rgb_rawlight.png``): a warm one and a cool one, each
    with a living room and a bedroom panorama of stripes."""
    from PIL import Image

    looks = {
        0: {"living room": [(200, 120, 60), (240, 220, 190), (110, 70, 40)],
            "bedroom": [(220, 170, 120), (250, 240, 225), (150, 90, 50)]},
        1: {"living room": [(60, 110, 170), (220, 230, 240), (40, 50, 70)],
            "bedroom": [(90, 140, 190), (235, 240, 245), (50, 60, 90)]},
    }
    for s, rooms in looks.items():
        scene = root / f"scene_{s:05d}"
        sem = []
        for rid, (rtype, cols) in enumerate(rooms.items()):
            sem.append({"ID": rid, "type": rtype, "planeID": []})
            d = scene / "2D_rendering" / str(rid) / "panorama" / "full"
            d.mkdir(parents=True, exist_ok=True)
            img = np.zeros((16, 32, 3), dtype=np.uint8)
            for i, c in enumerate(cols):
                img[:, i * 32 // len(cols):(i + 1) * 32 // len(cols)] = c
            Image.fromarray(img).save(d / "rgb_rawlight.png")
        (scene / "annotation_3d.json").write_text(json.dumps({"junctions": [], "lines": [], "planes": [],
                                                              "semantics": sem}))
    return root


def small_house(path: Path, rooms: Sequence[tuple[str, str, float, float]] = (
        ("bedroom", "bedroom", 3.6, 3.4), ("living", "living_room", 4.5, 4.0))) -> Path:
    """A cpscene house JSON with rectangular rooms (id, label, width, depth) side by side."""
    out = []
    x = 0.0
    for rid, label, w, d in rooms:
        out.append({"id": rid, "labels": [label], "polygon": [[x, 0], [x + w, 0], [x + w, d], [x, d]]})
        x += w
    path.write_text(json.dumps({"name": path.stem, "rooms": out}))
    return path
