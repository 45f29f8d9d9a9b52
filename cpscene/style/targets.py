"""Where the target palettes come from (:class:`StyleSpec`) and one target palette per room."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cpscene.errors import InputError
from cpscene.log import logger
from cpscene.style.distance import hybrid_palette
from cpscene.style.extract import palette_of
from cpscene.style.image import SAMPLE_PREFIX
from cpscene.style.palette import Palette, palette_from_rgb255
from cpscene.style.templates import load_templates, match_template

if TYPE_CHECKING:
    from cpscene.house import House, Room


@dataclass(frozen=True)
class StyleSpec:
    """Where the target palettes come from.

    - ``image``: one image for the whole house (path or ``sample:NAME``);
    - ``rooms``: room id or room type -> image (room ids win over types);
    - ``templates``: a template library folder; with ``query_type`` (the room type the
      user's image shows; default: the type of the first room with its own style, else any
      type), the closest template house supplies the other room types' palettes;
    - ``palette``: an explicit palette used where nothing more specific applies.
    """

    image: str | None = None
    rooms: Mapping[str, str] = field(default_factory=dict)
    templates: str | None = None
    query_type: str | None = None
    palette: Palette | None = None
    k: int = 5

    @classmethod
    def parse(cls, value: Any, where: str = "style") -> StyleSpec:
        """From None, a StyleSpec, an image spec string, a list of [r, g, b] (0-255), or a
        mapping with keys ``image``, ``rooms``, ``templates``, ``query_type``, ``palette``, ``k``."""
        if value is None:
            return cls()
        if isinstance(value, StyleSpec):
            return value
        if isinstance(value, Palette):
            return cls(palette=value)
        if isinstance(value, str | os.PathLike):
            text = os.fspath(value)
            if not text.startswith(SAMPLE_PREFIX) and Path(text).is_dir():
                return cls(templates=text)
            return cls(image=text)
        if isinstance(value, list | tuple):
            return cls(palette=_explicit(value, where))
        if not isinstance(value, Mapping):
            raise InputError(f"a style is an image, a palette or a table, got {type(value).__name__}", where)
        allowed = {"image", "rooms", "templates", "query_type", "palette", "k"}
        unknown = set(value) - allowed
        if unknown:
            raise InputError(f"unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}", where)
        rooms = value.get("rooms") or {}
        if not isinstance(rooms, Mapping) or not all(isinstance(v, str) for v in rooms.values()):
            raise InputError("'rooms' maps room ids or room types to image paths", f"{where}.rooms")
        k = value.get("k", 5)
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise InputError("k must be a positive integer", f"{where}.k")
        for key in ("image", "templates", "query_type"):
            if value.get(key) is not None and not isinstance(value[key], str):
                raise InputError(f"'{key}' must be a string", f"{where}.{key}")
        qt = value.get("query_type")
        if qt is not None:
            qt = _room_type(qt, f"{where}.query_type")
        pal = value.get("palette")
        return cls(
            image=value.get("image"),
            rooms=dict(rooms),
            templates=value.get("templates"),
            query_type=qt,
            palette=_explicit(pal, f"{where}.palette") if pal is not None else None,
            k=k,
        )


def _explicit(value: Any, where: str) -> Palette:
    if isinstance(value, Mapping):
        return Palette.from_json_dict(value)
    try:
        return palette_from_rgb255(value)
    except InputError as exc:
        raise InputError(str(exc), where) from exc


def _room_type(name: str, where: str) -> str:
    from cpscene.vocab import ROOM_TYPES, normalise_room_type

    t = normalise_room_type(name)
    if t is None:
        raise InputError(f"unknown room type {name!r}; known: {', '.join(ROOM_TYPES)}", where)
    return t


def target_palettes(house: House, style: Any = None) -> dict[str, Palette]:
    """One target palette per room id.

    Per room, the first that applies: the room's own ``style``; ``style.rooms[room id]``;
    else per label: ``style.rooms[type]``, the matched template house's palette of that type,
    the house image (``style.image`` or ``house.style``), the explicit ``style.palette``.
    A room with several labels and no own reference gets the hybrid D of its labels'
    palettes. Raises :class:`InputError` when a room has no reference at all.
    """
    spec = StyleSpec.parse(style)
    k = spec.k
    room_ids = {r.id for r in house.rooms}
    type_images: dict[str, str] = {}
    for key, img in spec.rooms.items():
        if key in room_ids:
            continue
        type_images[_room_type(key, f"style.rooms.{key}")] = img

    def own(room: Room) -> str | None:
        return room.style or spec.rooms.get(room.id)

    house_image = spec.image or house.style
    house_palette = palette_of(house_image, k) if house_image else spec.palette

    by_type: dict[str, Palette] = {t: palette_of(img, k) for t, img in type_images.items()}
    if spec.templates:
        library = load_templates(spec.templates)
        query_type = spec.query_type
        query: Palette | None = None
        if query_type is not None and query_type in by_type:
            query = by_type[query_type]
        if query is None:
            for room in house.rooms:
                ref = own(room)
                if ref and len(room.labels) == 1 and (query_type in (None, room.labels[0])):
                    query, query_type = palette_of(ref, k), room.labels[0]
                    break
        if query is None and type_images and query_type is None:
            query_type = sorted(type_images)[0]
            query = by_type[query_type]
        if query is None and house_palette is not None:
            query = house_palette
        if query is None:
            raise InputError("a template library needs a query image (style.image, a room style "
                             "or style.rooms)", "style.templates")
        m = match_template(library, query, query_type, k)
        logger.info("style template: house %s (distance %.4f to %s)", m.house, m.distance, m.image)
        for t, p in m.palettes.items():
            by_type.setdefault(t, p)

    out: dict[str, Palette] = {}
    for room in house.rooms:
        ref = own(room)
        if ref:
            out[room.id] = palette_of(ref, k)
            continue
        label_palettes = []
        for label in room.labels:
            lp = by_type.get(label, house_palette)
            if lp is None:
                raise InputError(
                    f"room {room.id!r} ({label}) has no style reference: give the room a style, "
                    "style.rooms, a house image, a template library or a palette",
                    f"rooms.{room.id}",
                )
            label_palettes.append(lp)
        out[room.id] = (
            label_palettes[0]
            if len(label_palettes) == 1
            else hybrid_palette(label_palettes[0], label_palettes[1], *label_palettes[2:])
        )
    return out


#: the name the architecture document uses for the result of :func:`target_palettes`.
TargetPalettes = dict[str, Palette]
