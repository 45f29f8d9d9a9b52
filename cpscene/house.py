"""The house input: a validated floor plan whose rooms carry room-type labels.

The types below are the contract; parsing and validation (with JSON paths in every error)
and the AI2-THOR / ProcTHOR reader live in this module too.
"""

from __future__ import annotations

from dataclasses import dataclass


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


@dataclass(frozen=True)
class House:
    name: str
    rooms: tuple[Room, ...]
    #: optional house-level style reference: an image path or ``sample:NAME``.
    style: str | None = None

    def room(self, room_id: str) -> Room:
        for r in self.rooms:
            if r.id == room_id:
                return r
        raise KeyError(room_id)


__all__ = ["House", "Room"]
