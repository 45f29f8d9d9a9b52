"""An answer: for every room, the chosen list, and per category the count theta, the
instance and the finish of every part class. The solver emits it; the verifier reads it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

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
class RoomScene:
    room_id: str
    list_id: str
    placements: tuple[Placement, ...]

    def placement(self, category: str) -> Placement | None:
        for p in self.placements:
            if p.category == category:
                return p
        return None


@dataclass(frozen=True)
class Scene:
    rooms: tuple[RoomScene, ...]

    def room(self, room_id: str) -> RoomScene | None:
        for r in self.rooms:
            if r.room_id == room_id:
                return r
        return None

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
                }
                for r in self.rooms
            ],
        }

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> Scene:
        return cls(
            rooms=tuple(
                RoomScene(
                    room_id=str(r["room_id"]),
                    list_id=str(r.get("list_id", "")),
                    placements=tuple(
                        Placement(
                            category=str(p["category"]),
                            theta=int(p["theta"]),
                            instance_id=p.get("instance_id"),
                            finishes={str(k): str(v) for k, v in (p.get("finishes") or {}).items()},
                        )
                        for p in r["placements"]
                    ),
                )
                for r in data["rooms"]
            )
        )


__all__ = ["SCENE_SCHEMA_VERSION", "Placement", "RoomScene", "Scene"]
