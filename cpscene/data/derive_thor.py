"""Pure derivation of ``thor.json``: what the AI2-THOR / ProcTHOR exporter needs from the wheel.

- ``floor_materials`` / ``wall_materials``: ProcTHOR's floor (``Wood``) and wall (``Wall``) material
  lists of ``material-database.json`` (the lists ProcTHOR samples from), each with the cpscene finish
  the material name maps to (the keyword rules of ``finishes.json``), so a style can choose among them;
- ``solid_wall_colors``: ``solid-wall-colors.json`` (ProcTHOR paints these on the ``PureWhite``
  material), sRGB in [0, 1];
- ``doors`` / ``windows``: the ``Doorway`` / ``Window`` assets of ``asset-database.json`` with their
  size and the hole offsets of ``wall-holes.json`` (ProcTHOR cuts the wall hole from them);
- ``kinematic``: ``isKinematic`` of ``placement-annotations.json`` per THOR object type (ProcTHOR's
  ``kinematic`` field);
- ``front``: per category, which local axis of the THOR asset is its front (access side), measured in
  the iTHOR scenes of ``ai2thor-object-metadata.json``: for every copy with a yaw within 2 degrees of a
  multiple of 90 that stands within ``WALL_GAP`` of the scene floor's bounding box, the side nearest the
  wall is counted as back, front or side relative to local +z turned by the yaw (THOR yaw turns +z
  towards +x). ``local_z`` is -1 (the back is local +z; beds: the headboard) when at least ``FLIP_MIN``
  copies, and twice as many as the other way, stand with local +z to the wall; otherwise +1, ProcTHOR's
  own placement convention (it puts local +z away from the wall it places an object against).

Every rule is documented in ``docs/house.md``.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from cpscene.errors import DataError

#: a copy counts as standing against a wall when its bounding box is this close (m) to the floor's.
WALL_GAP = 0.3
#: the front is local -z only when at least this many copies, and twice as many as the other way,
#: stand with local +z to the wall; otherwise ProcTHOR's convention (front = local +z) holds.
FLIP_MIN = 3
#: yaw tolerance (degrees) for "a multiple of 90".
YAW_TOLERANCE = 2.0
DECIMALS = 6


def _r(x: float) -> float:
    return round(float(x), DECIMALS)


def _materials(names: list[str], material_map: dict[str, Any], what: str) -> list[dict[str, str]]:
    out = []
    for n in names:
        m = material_map.get(n)
        if m is None:
            raise DataError(f"material-database.json: {what} material {n!r} maps to no finish")
        out.append({"name": n, "finish": m["finish"]})
    return out


def _holes(assets_by_type: dict[str, Any], holes: dict[str, Any], thor_type: str) -> list[dict[str, Any]]:
    out = []
    for a in sorted(assets_by_type.get(thor_type) or [], key=lambda a: a["assetId"]):
        bb = a.get("boundingBox") or {}
        entry: dict[str, Any] = {
            "assetId": a["assetId"],
            "width": _r(bb.get("x", 0.0)),
            "height": _r(bb.get("y", 0.0)),
            "thickness": _r(bb.get("z", 0.0)),
        }
        hole = holes.get(a["assetId"])
        if hole is not None:
            entry["hole"] = {k: {c: _r(hole[k][c]) for c in ("x", "y", "z")} for k in ("min", "max", "offset")}
        out.append(entry)
    return out


def _front(meta: dict[str, Any], groups: tuple[str, ...], type_to_category: dict[str, str]) -> dict[str, Any]:
    counts: dict[str, Counter[str]] = {}
    for group in groups:
        for scene in meta[group]:
            floor = next((o for o in scene if o.get("objectType") == "Floor"), None)
            if floor is None:
                continue
            fc, fs = floor["axisAlignedBoundingBox"]["center"], floor["axisAlignedBoundingBox"]["size"]
            for o in scene:
                cat = type_to_category.get(o.get("objectType") or "")
                if cat is None:
                    continue
                yaw = float(o["rotation"]["y"]) % 360.0
                quarter = round(yaw / 90.0) % 4
                if abs((yaw - 90.0 * quarter + 180.0) % 360.0 - 180.0) > YAW_TOLERANCE:
                    continue
                c, s = o["axisAlignedBoundingBox"]["center"], o["axisAlignedBoundingBox"]["size"]
                gaps = {
                    (-1, 0): (c["x"] - s["x"] / 2) - (fc["x"] - fs["x"] / 2),
                    (1, 0): (fc["x"] + fs["x"] / 2) - (c["x"] + s["x"] / 2),
                    (0, -1): (c["z"] - s["z"] / 2) - (fc["z"] - fs["z"] / 2),
                    (0, 1): (fc["z"] + fs["z"] / 2) - (c["z"] + s["z"] / 2),
                }
                wall = min(sorted(gaps), key=lambda k: gaps[k])
                if gaps[wall] > WALL_GAP:
                    continue
                local_z = ((0, 1), (1, 0), (0, -1), (-1, 0))[quarter]  # +z turned by the yaw, in (x, z)
                back = (-local_z[0], -local_z[1])
                kind = "back_to_wall" if wall == back else "front_to_wall" if wall == local_z else "side_to_wall"
                counts.setdefault(cat, Counter())[kind] += 1
    out: dict[str, Any] = {}
    for cat in sorted(set(type_to_category.values())):
        n = counts.get(cat, Counter())
        b, f = n["back_to_wall"], n["front_to_wall"]
        out[cat] = {
            "local_z": -1 if f >= FLIP_MIN and f >= 2 * max(b, 1) else 1,
            "back_to_wall": b,
            "front_to_wall": f,
            "side_to_wall": n["side_to_wall"],
        }
    return out


def derive_thor(
    sources: dict[str, Any],
    material_map: dict[str, Any],
    groups: tuple[str, ...],
    type_to_category: dict[str, str],
) -> dict[str, Any]:
    """The JSON object of ``thor.json`` (see the module docstring)."""
    materials = sources["material-database.json"]
    for key in ("Wood", "Wall"):
        if not isinstance(materials.get(key), list):
            raise DataError(f"material-database.json: missing material list {key!r}")
    colours = sources["solid-wall-colors.json"]
    if not isinstance(colours, list):
        raise DataError("solid-wall-colors.json: expected a JSON list")
    holes = sources["wall-holes.json"]
    if not isinstance(holes, dict):
        raise DataError("wall-holes.json: expected a JSON object")
    placement = sources["placement-annotations.json"]
    kinematic = placement.get("isKinematic")
    if not isinstance(kinematic, dict):
        raise DataError("placement-annotations.json: missing isKinematic")
    assets_by_type = sources["asset-database.json"]
    return {
        "source": "procthor/databases/ (material-database, solid-wall-colors, wall-holes, asset-database, "
        "placement-annotations, ai2thor-object-metadata)",
        "floor_materials": _materials(materials["Wood"], material_map, "Wood"),
        "wall_materials": _materials(materials["Wall"], material_map, "Wall"),
        "solid_wall_colors": [[_r(c["r"]), _r(c["g"]), _r(c["b"])] for c in colours],
        "doors": [d for d in _holes(assets_by_type, holes, "Doorway") if "hole" in d],
        "windows": [w for w in _holes(assets_by_type, holes, "Window") if "hole" in w],
        "kinematic": {t: bool(v) for t, v in sorted(kinematic.items())},
        "front": _front(sources["ai2thor-object-metadata.json"], groups, type_to_category),
    }


__all__ = ["FLIP_MIN", "WALL_GAP", "YAW_TOLERANCE", "derive_thor"]
