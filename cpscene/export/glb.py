"""``scene.glb``: a glTF 2.0 binary scene of the answer (trimesh).

- one node ``floor:<room id>`` per room: the room polygon extruded by ``FLOOR_THICKNESS``
  (top face at height 0), light grey;
- one node ``obj:<room id>:<category>:<copy>`` per object copy: a box of the instance's
  catalog dimensions (width x depth x height, turned by 90 degrees where the display packing
  turned it), standing on the floor at the indicative position of
  :mod:`cpscene.export.layout`, with a PBR material named after its main finish whose base
  colour is that finish's colour. Non-floor objects (wall art, television) are lifted so
  that their box ends at ``WALL_TOP`` (those taller than that stand on the floor).

Axes: glTF is Y-up, so plan (x east, y north, z up) maps to glTF (x, z, -y) - a viewer shows
the plan from above with north away from the camera's default view. Units: metres.
"""

from __future__ import annotations

import io
from typing import Any

from cpscene.export.layout import Item, arrange
from cpscene.export.result_view import view
from cpscene.problem import Problem

FLOOR_THICKNESS = 0.02
#: height (m) of the top of a non-floor object (wall art, a wall-mounted television).
WALL_TOP = 1.8
FLOOR_RGBA = (225, 220, 210, 255)


def _material(name: str, rgb: tuple[float, float, float]) -> Any:
    from trimesh.visual.material import PBRMaterial

    rgba = [int(round(max(0.0, min(1.0, c)) * 255)) for c in rgb] + [255]
    return PBRMaterial(name=name, baseColorFactor=rgba, metallicFactor=0.0, roughnessFactor=0.8)


def _box(it: Item) -> Any:
    import numpy as np
    import trimesh
    from trimesh.visual import TextureVisuals

    ex, ey = it.extent
    mesh = trimesh.creation.box(extents=(ex, ey, it.height))
    z0 = 0.0 if it.floor or it.height >= WALL_TOP else WALL_TOP - it.height
    mesh.apply_translation(np.array([it.x, it.y, z0 + it.height / 2.0]))
    main = it.finishes[0].name if it.finishes else "unknown"
    mesh.visual = TextureVisuals(material=_material(main, it.main_rgb))
    mesh.metadata.update(
        {
            "category": it.category,
            "instance_id": it.instance_id,
            "finishes": {f.cls: f.name for f in it.finishes},
            "indicative_position": True,
        }
    )
    return mesh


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


def build_scene(problem: Problem, result: Any) -> Any:
    """The :class:`trimesh.Scene` (Y-up) of ``result`` on ``problem``."""
    import numpy as np
    import trimesh

    rv = view(problem, result)
    layouts = arrange(problem, rv.scene)
    scene = trimesh.Scene()
    for room in problem.rooms:
        floor = floor_mesh(room.polygon)
        floor.visual = trimesh.visual.TextureVisuals(
            material=_material(f"floor-{room.room_id}", tuple(c / 255 for c in FLOOR_RGBA[:3]))  # type: ignore[arg-type]
        )
        scene.add_geometry(floor, node_name=f"floor:{room.room_id}", geom_name=f"floor:{room.room_id}")
        for it in layouts[room.room_id].items:
            scene.add_geometry(_box(it), node_name=it.node_name, geom_name=it.node_name)
    # plan z-up -> glTF y-up: (x, y, z) -> (x, z, -y)
    to_y_up = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=float)
    scene.apply_transform(to_y_up)
    scene.metadata.update({"generator": "cpscene", "house": problem.name, "arrangement": "indicative"})
    return scene


def scene_glb(problem: Problem, result: Any) -> bytes:
    """``scene.glb`` bytes."""
    scene = build_scene(problem, result)
    data = scene.export(file_type="glb")
    return bytes(data)


def load_glb(data: bytes) -> Any:
    """Load GLB bytes back as a :class:`trimesh.Scene` (for checks and tests)."""
    import trimesh

    return trimesh.load(io.BytesIO(data), file_type="glb", force="scene")


__all__ = ["FLOOR_THICKNESS", "WALL_TOP", "build_scene", "load_glb", "scene_glb"]
