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
    - ``palette``: an explicit palette used where nothing more specific applies;
    - ``per_type`` (default true): without a ``templates`` folder, the house image stands for
      ``query_type`` (default ``living_room``) and the other room types take the palettes of the
      nearest template house of the embedded corpus library (:mod:`cpscene.style.library`);
      false keeps one palette for every room.
    """

    image: str | None = None
    rooms: Mapping[str, str] = field(default_factory=dict)
    templates: str | None = None
    query_type: str | None = None
    palette: Palette | None = None
    k: int = 5
    per_type: bool = True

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
        allowed = {"image", "rooms", "templates", "query_type", "palette", "k", "per_type"}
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
        per_type = value.get("per_type", True)
        if not isinstance(per_type, bool):
            raise InputError("'per_type' must be true or false", f"{where}.per_type")
        return cls(
            per_type=per_type,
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


#: the room type the user's single image stands for when the style names none.
DEFAULT_QUERY_TYPE = "living_room"


def target_palettes(house: House, style: Any = None) -> dict[str, Palette]:
    """One target palette per room id (:func:`target_palettes_with_sources` without the sources)."""
    return target_palettes_with_sources(house, style)[0]


def target_palettes_with_sources(house: House, style: Any = None, *, hybrid: str = "matched"
                                 ) -> tuple[dict[str, Palette], dict[str, dict[str, Any]]]:
    """One target palette per room id, and per room where it came from.

    Per room, the first that applies: the room's own ``style``; ``style.rooms[room id]``;
    else per label: ``style.rooms[type]``, the matched template house's palette of that type
    (a ``templates`` folder, else the embedded corpus library when ``per_type``), the house image
    (``style.image`` or ``house.style``), the explicit ``style.palette``. A room with several
    labels and no own reference gets the hybrid D of its labels' palettes. Raises
    :class:`InputError` when a room has no reference at all.

    A source is a dict with ``kind`` one of ``room_style``, ``image``, ``type_image``,
    ``template``, ``palette``, ``hybrid`` and, as they apply, ``image``, ``room_type``,
    ``template`` (the template house id), ``template_room`` (its room or image standing for the
    type), ``library`` (``corpus`` or the folder) and ``of`` (a hybrid's label sources).
    ``hybrid`` is the formulation's ``g3.hybrid``: ``matched`` (optimal assignment, circular hue)
    or ``literal`` (colour i with colour i, RMS on every channel, as printed).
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
    house_source: dict[str, Any] = {"kind": "image", "image": house_image} if house_image else {"kind": "palette"}

    by_type: dict[str, Palette] = {t: palette_of(img, k) for t, img in type_images.items()}
    type_source: dict[str, dict[str, Any]] = {t: {"kind": "type_image", "image": img, "room_type": t}
                                              for t, img in type_images.items()}
    house_types = tuple(sorted({lab for r in house.rooms for lab in r.labels}))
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
        images = {t.room_type: t.path for t in library.of_house(m.house)}
        for t, p in m.palettes.items():
            if t not in by_type:
                by_type[t] = p
                type_source[t] = ({"kind": "type_image", "image": None, "room_type": t} if t == query_type else
                                  {"kind": "template", "template": m.house, "template_room": images.get(t),
                                   "room_type": t, "library": spec.templates})
    elif spec.per_type and house_image and house_palette is not None:
        from cpscene.style.library import corpus_template

        query_type = spec.query_type or DEFAULT_QUERY_TYPE
        tpl = corpus_template(house_palette, query_type, house_types)
        if tpl is not None:
            logger.info("style template: %s (distance %.4f to the %s image)", tpl.id, tpl.distance, query_type)
            for t, cr in tpl.rooms.items():
                if t in by_type or t == query_type:
                    continue
                by_type[t] = cr.palette
                type_source[t] = {"kind": "template", "template": tpl.id, "template_room": cr.id,
                                  "room_type": t, "library": "corpus"}

    out: dict[str, Palette] = {}
    sources: dict[str, dict[str, Any]] = {}
    for room in house.rooms:
        ref = own(room)
        if ref:
            out[room.id] = palette_of(ref, k)
            sources[room.id] = {"kind": "room_style", "image": ref}
            continue
        label_palettes = []
        label_sources = []
        for label in room.labels:
            lp = by_type.get(label, house_palette)
            if lp is None:
                raise InputError(
                    f"room {room.id!r} ({label}) has no style reference: give the room a style, "
                    "style.rooms, a house image, a template library or a palette",
                    f"rooms.{room.id}",
                )
            label_palettes.append(lp)
            label_sources.append(type_source.get(label, {**house_source, "room_type": label}))
        if len(label_palettes) == 1:
            out[room.id] = label_palettes[0]
            sources[room.id] = label_sources[0]
        else:
            if hybrid == "literal":
                out[room.id] = hybrid_palette(label_palettes[0], label_palettes[1], *label_palettes[2:],
                                              hue="linear", matching="ordered")
            else:
                out[room.id] = hybrid_palette(label_palettes[0], label_palettes[1], *label_palettes[2:])
            sources[room.id] = {"kind": "hybrid", "of": label_sources}
    return out, sources


#: the name the architecture document uses for the result of :func:`target_palettes`.
TargetPalettes = dict[str, Palette]
