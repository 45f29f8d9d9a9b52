"""3D-FRONT houses as corpus documents (``cpscene data import-3dfront``).

Input (published format, see ``docs/data.md``): a folder of house JSON files, each with
``furniture[]`` (``uid``, ``jid`` = 3D-FUTURE model id, ``category`` / ``title``, ``size`` /
``bbox``, ``valid``), ``mesh[]`` (architecture: ``uid``, ``type``, flat ``xyz`` and ``faces``)
and ``scene.room[]`` (``type``, ``instanceid``, ``children[]`` with ``ref``, ``pos`` [x, y, z]
Y up, quaternion ``rot`` [x, y, z, w] and ``scale``).

Every room of a known type becomes one strongly labelled :class:`cpscene.corpus.Document`:
labels from :data:`FRONT_ROOM_TYPES` (``LivingDiningRoom`` -> living_room + dining_room), area
= the area of its ``Floor`` meshes' triangles on the x-z plane (3D-FRONT has no room polygon),
and one object per child that references a valid furniture entry of a cpscene category. An
object's category, size and part materials come from the imported 3D-FUTURE catalog when one
is given (the instance with id = ``jid``), else its category from ``model_info.json`` or the
entry's own ``category`` label (:data:`cpscene.data.import_3dfuture.FUTURE_CATEGORIES`) and
its size from ``bbox`` / ``size``; the footprint is the size times the child's x / z scale,
the position the child's (x, z), the yaw the quaternion's rotation about Y. Rooms of other
types (balconies, halls, ...), files that are not 3D-FRONT houses and objects without category
or size are reported with the reason and skipped.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.log import logger
from cpscene.vocab import NON_FLOOR_CATEGORIES

#: 3D-FRONT room type -> cpscene labels (types not listed are skipped).
FRONT_ROOM_TYPES: dict[str, tuple[str, ...]] = {
    "Bedroom": ("bedroom",),
    "MasterBedroom": ("bedroom",),
    "SecondBedroom": ("bedroom",),
    "KidsRoom": ("bedroom",),
    "ElderlyRoom": ("bedroom",),
    "NannyRoom": ("bedroom",),
    "LivingRoom": ("living_room",),
    "DiningRoom": ("dining_room",),
    "LivingDiningRoom": ("living_room", "dining_room"),
    "Library": ("study",),
    "Kitchen": ("kitchen",),
    "Bathroom": ("bathroom",),
    "MasterBathroom": ("bathroom",),
    "SecondBathroom": ("bathroom",),
}
DECIMALS = 4
SOURCE = "3d-front"


def _r(x: float, d: int = DECIMALS) -> float:
    v = round(float(x), d)
    return 0.0 if v == 0 else v


def floor_area(mesh: Mapping[str, Any]) -> float:
    """Area (m^2) of a mesh's triangles projected on the x-z plane (Y up)."""
    import numpy as np

    xyz = np.asarray(mesh.get("xyz") or [], dtype=float).reshape(-1, 3)
    faces = np.asarray(mesh.get("faces") or [], dtype=int).reshape(-1, 3)
    if not len(xyz) or not len(faces) or faces.max() >= len(xyz) or faces.min() < 0:
        return 0.0
    a, b, c = xyz[faces[:, 0]][:, [0, 2]], xyz[faces[:, 1]][:, [0, 2]], xyz[faces[:, 2]][:, [0, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    return float(np.abs(cross).sum() / 2.0)


def yaw_of(rot: Sequence[float] | None) -> float:
    """Degrees of rotation about Y of a quaternion [x, y, z, w] (0 for none)."""
    if not rot or len(rot) != 4:
        return 0.0
    x, y, z, w = (float(v) for v in rot)
    siny = 2.0 * (w * y + z * x)
    cosy = 1.0 - 2.0 * (x * x + y * y)
    return math.degrees(math.atan2(siny, cosy)) % 360.0


def _size(entry: Mapping[str, Any]) -> tuple[float, float, float] | None:
    for key in ("bbox", "size"):
        v = entry.get(key)
        if (isinstance(v, list | tuple) and len(v) == 3 and all(isinstance(x, int | float) for x in v)
                and all(x > 0 for x in v)):
            return float(v[0]), float(v[1]), float(v[2])
    return None


class _Resolver:
    """Category, size (x, y, z in metres) and materials of a furniture entry."""

    def __init__(self, catalog: Any, model_info: Mapping[str, Any]) -> None:
        self.catalog = catalog
        self.model_info = model_info

    def __call__(self, entry: Mapping[str, Any]) -> tuple[str | None, tuple[float, float, float] | None,
                                                       list[list[str]], str]:
        from cpscene.data.import_3dfuture import future_category

        jid = str(entry.get("jid") or "")
        inst = None
        if self.catalog is not None:
            try:
                inst = self.catalog.get(jid)
            except KeyError:
                inst = None
        if inst is not None:
            mats = [[p.cls, p.finish] for p in inst.parts]
            return inst.category, (inst.width, inst.height, inst.depth), mats, ""
        label = (self.model_info.get(jid) or {}).get("category") or entry.get("category")
        cat, why = future_category(label)
        if cat is None:
            return None, None, [], why
        return cat, _size(entry), [], ""


def _house(data: Any, where: str, resolve: _Resolver, dropped: Counter[str]) -> list[dict[str, Any]]:
    from cpscene.data.import_mesh import fine_category

    if not (isinstance(data, dict) and isinstance(data.get("furniture"), list)
            and isinstance(data.get("scene"), dict) and isinstance(data["scene"].get("room"), list)):
        raise InputError("not a 3D-FRONT house (needs furniture[] and scene.room[])", where)
    furniture = {str(f.get("uid")): f for f in data["furniture"] if isinstance(f, dict)}
    meshes = {str(m.get("uid")): m for m in data.get("mesh") or [] if isinstance(m, dict)}
    house_id = str(data.get("uid") or Path(where).stem)
    docs = []
    for k, room in enumerate(data["scene"]["room"]):
        rtype = str(room.get("type") or "")
        labels = FRONT_ROOM_TYPES.get(rtype)
        if labels is None:
            dropped[f"room_type:{rtype or 'none'}"] += 1
            continue
        area = 0.0
        objects = []
        for child in room.get("children") or []:
            ref = str(child.get("ref"))
            if ref in meshes:
                if str(meshes[ref].get("type")) == "Floor":
                    area += floor_area(meshes[ref])
                continue
            entry = furniture.get(ref)
            if entry is None:
                dropped["unknown_ref"] += 1
                continue
            if entry.get("valid") is False:
                dropped["invalid_furniture"] += 1
                continue
            cat, size, mats, why = resolve(entry)
            if cat is None:
                dropped["no_category"] += 1
                logger.debug("%s: furniture %s: %s", where, entry.get("jid"), why)
                continue
            if size is None:
                dropped[f"no_size:{cat}"] += 1
                continue
            scale = child.get("scale") or [1, 1, 1]
            w, h, d = size[0] * float(scale[0]), size[1] * float(scale[1]), size[2] * float(scale[2])
            pos = child.get("pos") or [0, 0, 0]
            objects.append({
                "category": cat,
                "fine_category": fine_category(cat, w, d, h),
                "asset_id": str(entry.get("jid") or ""),
                "footprint": [_r(w), _r(d)],
                "position": [_r(float(pos[0])), _r(float(pos[2]))],
                "yaw": _r(yaw_of(child.get("rot")), 2),
                "floor": cat not in NON_FLOOR_CATEGORIES,
                "materials": mats,
            })
        if area <= 0:
            dropped["room_without_floor"] += 1
            continue
        docs.append({
            "id": f"{house_id}/{room.get('instanceid') or k}",
            "source": SOURCE,
            "labels": list(labels),
            "weak": False,
            "area": _r(area),
            "fixtures": {},
            "objects": objects,
            "room_type": rtype,
        })
    return docs


def import_3dfront(
    houses_dir: str | os.PathLike[str],
    *,
    catalog: str | os.PathLike[str] | None = None,
    model_info: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """The corpus document of every 3D-FRONT house JSON under ``houses_dir``.

    ``catalog``: an imported 3D-FUTURE catalog (sizes, categories, measured part materials by
    ``jid``); ``model_info``: 3D-FUTURE ``model_info.json`` (categories by ``jid``).
    """
    root = Path(houses_dir)
    if not root.is_dir():
        raise InputError("3D-FRONT houses folder not found", str(root))
    cat = None
    if catalog is not None:
        from cpscene.data.bundle import read_json_file, user_catalog

        cat, _ = user_catalog(read_json_file(catalog, "catalog file")[0], os.fspath(catalog))
    info: dict[str, Any] = {}
    if model_info is not None:
        from cpscene.data.import_3dfuture import read_model_info

        info = {m["model_id"]: m for m in read_model_info(model_info)}
    resolve = _Resolver(cat, info)
    files = sorted(p for p in root.rglob("*.json") if p.is_file())
    if not files:
        raise InputError("no house JSON files in the folder", str(root))
    docs: list[dict[str, Any]] = []
    skipped: list[dict[str, str]] = []
    dropped: Counter[str] = Counter()
    for f in files:
        rel = f.relative_to(root).as_posix()
        try:
            data = json.loads(f.read_text(encoding="utf-8"))
            docs.extend(_house(data, rel, resolve, dropped))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            skipped.append({"file": rel, "reason": f"cannot read the JSON: {exc}"})
        except InputError as exc:
            skipped.append({"file": rel, "reason": str(exc).removeprefix(f"{rel}: ")})
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            skipped.append({"file": rel, "reason": f"malformed house ({type(exc).__name__}: {exc})"})
    for s in skipped:
        logger.warning("3D-FRONT %s: skipped: %s", s["file"], s["reason"])
    if not docs:
        raise InputError("no room of a known type in any house file", str(root))
    return {
        "format": "cpscene-corpus",
        "version": 1,
        "source": {"dataset": "3D-FRONT", "houses": len(files) - len(skipped)},
        "documents": docs,
        "import": {
            "kind": "3d-front",
            "documents": len(docs),
            "labels": dict(sorted(Counter(lab for d in docs for lab in d["labels"]).items())),
            "objects": sum(len(d["objects"]) for d in docs),
            "skipped": skipped,
            "dropped": dict(sorted(dropped.items())),
        },
    }


__all__ = ["FRONT_ROOM_TYPES", "floor_area", "import_3dfront", "yaw_of"]
