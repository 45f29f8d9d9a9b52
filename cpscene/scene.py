"""An answer: for every room, the chosen list, and per category the count theta, the
instance and the finish of every part class. The solver emits it; the verifier reads it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from cpscene.errors import InputError

SCENE_SCHEMA_VERSION = "1.0"


@dataclass(frozen=True)
class Placement:
    category: str
    theta: int
    #: None when theta == 0.
    instance_id: str | None
    #: material class -> finish name, for every part class of the instance.
    finishes: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Pose:
    """Where one copy of a placed object stands (the arrangement stage's answer).

    Plan coordinates in metres (x east, y north, as the house polygons). ``x``, ``y`` is the centre
    of the copy's footprint. ``rotation`` is in degrees counter-clockwise seen from above, one of
    0, 90, 180, 270: at 0 the catalog ``width`` runs along +x, the ``depth`` along y, and the object's
    front (its access side) faces -y. ``support`` is ``"floor"``, ``"wall"`` (wall art, mounted
    objects) or ``"<category>#<copy>"`` of the object it stands on (a television on its stand);
    ``elevation`` is the height of the copy's underside above the floor (m).
    """

    category: str
    copy: int
    instance_id: str
    x: float
    y: float
    rotation: int = 0
    support: str = "floor"
    elevation: float = 0.0


#: ``RoomScene.arrangement`` when no layout was computed for the room.
ARRANGEMENT_NONE = "none"
#: ``RoomScene.arrangement`` when ``poses`` are the layout stage's answer.
ARRANGEMENT_SOLVED = "solved"
#: ``RoomScene.arrangement`` (followed by ": " and why CP-SAT gave none) when ``poses`` are the
#: layout stage's fallback: random sampling's layout, verified by the same checks
#: (docs/arrangement.md).
ARRANGEMENT_SAMPLED = "sampled"


def is_arranged(arrangement: str) -> bool:
    """Whether a room with this ``arrangement`` has a verified layout (``solved`` or ``sampled``)."""
    return arrangement == ARRANGEMENT_SOLVED or arrangement.split(":", 1)[0] == ARRANGEMENT_SAMPLED


@dataclass(frozen=True)
class RoomScene:
    room_id: str
    list_id: str
    placements: tuple[Placement, ...]
    #: one pose per copy (theta of each placement) when the room is arranged, else empty.
    poses: tuple[Pose, ...] = ()
    #: ``"solved"`` when ``poses`` come from the layout model, ``"sampled: <why>"`` when they come
    #: from the layout stage's random-sampling fallback, else ``"none"`` or the reason.
    arrangement: str = ARRANGEMENT_NONE
    #: the room's fixture set (``cpscene.layout.fixtures.fixture_ladder``): 0 the full one; the
    #: layout stage steps down when the larger set is proven not to fit (docs/arrangement.md).
    fixture_step: int = 0

    def placement(self, category: str) -> Placement | None:
        for p in self.placements:
            if p.category == category:
                return p
        return None


@dataclass(frozen=True)
class Scene:
    rooms: tuple[RoomScene, ...]

    def room(self, room_id: str) -> RoomScene | None:
        """The room's answer (the first of that id), looked up by id: O(1), not a scan (the
        exporters ask once per room, which was quadratic in a building)."""
        return self._by_id.get(room_id)

    @cached_property
    def _by_id(self) -> dict[str, RoomScene]:
        out: dict[str, RoomScene] = {}
        for r in self.rooms:
            out.setdefault(r.room_id, r)
        return out

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "schema_version": SCENE_SCHEMA_VERSION,
            "rooms": [
                {
                    "room_id": r.room_id,
                    "list_id": r.list_id,
                    "placements": [
                        {
                            "category": p.category,
                            "theta": p.theta,
                            "instance_id": p.instance_id,
                            "finishes": dict(sorted(p.finishes.items())),
                        }
                        for p in r.placements
                    ],
                    **(
                        {
                            "arrangement": r.arrangement,
                            "poses": [
                                {
                                    "category": q.category,
                                    "copy": q.copy,
                                    "instance_id": q.instance_id,
                                    "x": q.x,
                                    "y": q.y,
                                    "rotation": q.rotation,
                                    "support": q.support,
                                    "elevation": q.elevation,
                                }
                                for q in r.poses
                            ],
                        }
                        if r.poses or r.arrangement != ARRANGEMENT_NONE
                        else {}
                    ),
                    **({"fixture_step": r.fixture_step} if r.fixture_step else {}),
                }
                for r in self.rooms
            ],
        }

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> Scene:
        """Decode :meth:`to_json_dict` output; a malformed value raises
        :class:`~cpscene.errors.InputError` naming its JSON path (``$.rooms[0].placements[2].theta``)."""
        if not isinstance(data, Mapping):
            raise InputError(f"a scene must be a JSON object, got {_kind(data)}", "$")
        rooms = []
        for i, r in enumerate(_list(data, "rooms", "$")):
            at = f"$.rooms[{i}]"
            if not isinstance(r, Mapping):
                raise InputError(f"a room must be a JSON object, got {_kind(r)}", at)
            placements = []
            for j, p in enumerate(_list(r, "placements", at)):
                pat = f"{at}.placements[{j}]"
                if not isinstance(p, Mapping):
                    raise InputError(f"a placement must be a JSON object, got {_kind(p)}", pat)
                theta = p.get("theta")
                if isinstance(theta, bool) or not isinstance(theta, int):
                    raise InputError(f"theta must be an integer, got {_kind(theta)}", f"{pat}.theta")
                inst = p.get("instance_id")
                if inst is not None and not isinstance(inst, str):
                    raise InputError(f"instance_id must be a string or null, got {_kind(inst)}", f"{pat}.instance_id")
                fin = p.get("finishes") or {}
                if not isinstance(fin, Mapping) or not all(isinstance(v, str) for v in fin.values()):
                    raise InputError("finishes must be an object of class -> finish name (strings)", f"{pat}.finishes")
                placements.append(
                    Placement(
                        category=_str(p, "category", pat),
                        theta=theta,
                        instance_id=inst,
                        finishes={str(k): v for k, v in fin.items()},
                    )
                )
            list_id = r.get("list_id", "")
            if not isinstance(list_id, str):
                raise InputError(f"list_id must be a string, got {_kind(list_id)}", f"{at}.list_id")
            arrangement = r.get("arrangement", ARRANGEMENT_NONE)
            if not isinstance(arrangement, str):
                raise InputError(f"arrangement must be a string, got {_kind(arrangement)}", f"{at}.arrangement")
            poses = tuple(_pose(q, f"{at}.poses[{k}]") for k, q in enumerate(r.get("poses") or []))
            step = r.get("fixture_step", 0)
            if isinstance(step, bool) or not isinstance(step, int) or step < 0:
                raise InputError(f"fixture_step must be a non-negative integer, got {step!r}", f"{at}.fixture_step")
            rooms.append(
                RoomScene(
                    room_id=_str(r, "room_id", at),
                    list_id=list_id,
                    placements=tuple(placements),
                    poses=poses,
                    arrangement=arrangement,
                    fixture_step=step,
                )
            )
        return cls(rooms=tuple(rooms))


def _pose(q: Any, at: str) -> Pose:
    if not isinstance(q, Mapping):
        raise InputError(f"a pose must be a JSON object, got {_kind(q)}", at)
    nums = {}
    for key in ("x", "y", "elevation"):
        v = q.get(key, 0.0)
        if isinstance(v, bool) or not isinstance(v, int | float) or v != v or v in (float("inf"), float("-inf")):
            raise InputError(f"{key} must be a finite number, got {v!r}", f"{at}.{key}")
        nums[key] = float(v)
    copy, rotation = q.get("copy", 0), q.get("rotation", 0)
    if isinstance(copy, bool) or not isinstance(copy, int) or copy < 0:
        raise InputError(f"copy must be a non-negative integer, got {copy!r}", f"{at}.copy")
    if isinstance(rotation, bool) or rotation not in (0, 90, 180, 270):
        raise InputError(f"rotation must be one of 0, 90, 180, 270, got {rotation!r}", f"{at}.rotation")
    support = q.get("support", "floor")
    if not isinstance(support, str) or not support:
        raise InputError(f"support must be a non-empty string, got {support!r}", f"{at}.support")
    return Pose(
        category=_str(q, "category", at),
        copy=copy,
        instance_id=_str(q, "instance_id", at),
        x=nums["x"],
        y=nums["y"],
        rotation=int(rotation),
        support=support,
        elevation=nums["elevation"],
    )


def _kind(value: Any) -> str:
    return "null" if value is None else type(value).__name__


def _list(d: Mapping[str, Any], key: str, at: str) -> list[Any]:
    if key not in d:
        raise InputError(f"missing key {key!r}", at)
    value = d[key]
    if not isinstance(value, list):
        raise InputError(f"{key} must be a list, got {_kind(value)}", f"{at}.{key}")
    return value


def _str(d: Mapping[str, Any], key: str, at: str) -> str:
    if key not in d:
        raise InputError(f"missing key {key!r}", at)
    value = d[key]
    if not isinstance(value, str) or not value:
        raise InputError(f"{key} must be a non-empty string, got {value!r}", f"{at}.{key}")
    return value

__all__ = ["ARRANGEMENT_NONE", "ARRANGEMENT_SAMPLED", "ARRANGEMENT_SOLVED", "is_arranged", "SCENE_SCHEMA_VERSION", "Placement", "Pose", "RoomScene", "Scene"]
