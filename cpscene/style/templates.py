"""Style template libraries (Structured3D or ``<house>/<room_type>.png``) and template matching."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.log import logger
from cpscene.style.distance import hybrid_palette, palette_distance
from cpscene.style.extract import palette_of
from cpscene.style.image import IMAGE_SUFFIXES
from cpscene.style.palette import Palette


@dataclass(frozen=True)
class TemplateImage:
    house: str
    room_type: str
    path: str
    room_id: str = ""


@dataclass(frozen=True)
class TemplateLibrary:
    """Style templates grouped by house, each image tagged with a room type.

    Formats (:func:`load_templates`): Structured3D
    (``scene_<NNNNN>/2D_rendering/<room_id>/panorama/full/rgb_rawlight.png`` with the room
    types from ``scene_<NNNNN>/annotation_3d.json`` ``semantics``) or the simple layout
    ``<house>/<room_type>[_anything].png|jpg|...``.
    """

    root: str
    images: tuple[TemplateImage, ...]

    def houses(self) -> list[str]:
        return sorted({t.house for t in self.images})

    def of_type(self, room_type: str) -> list[TemplateImage]:
        return [t for t in self.images if t.room_type == room_type]

    def of_house(self, house: str) -> list[TemplateImage]:
        return [t for t in self.images if t.house == house]


def _type_from_stem(stem: str) -> str | None:
    from cpscene.vocab import normalise_room_type

    parts = stem.lower().replace("-", "_").replace(" ", "_").split("_")
    for n in range(len(parts), 0, -1):
        t = normalise_room_type("_".join(parts[:n]))
        if t is not None:
            return t
    return None


def load_templates(root: str | os.PathLike[str], lighting: str = "rawlight") -> TemplateLibrary:
    """Scan a template library folder (Structured3D or the simple layout)."""
    from cpscene.vocab import normalise_room_type

    base = Path(root)
    if not base.is_dir():
        raise InputError("template library folder not found", str(base))
    images: list[TemplateImage] = []
    scenes = [base] if (base / "2D_rendering").is_dir() else sorted(
        d for d in base.iterdir() if d.is_dir() and (d / "2D_rendering").is_dir()
    )
    for scene in scenes:
        ann = scene / "annotation_3d.json"
        types: dict[str, str] = {}
        if ann.is_file():
            try:
                data = json.loads(ann.read_text(encoding="utf-8"))
                for sem in data.get("semantics", []):
                    t = normalise_room_type(str(sem.get("type", "")))
                    if t is not None:
                        types[str(sem.get("ID"))] = t
            except (OSError, ValueError, AttributeError) as exc:
                raise InputError(f"cannot read Structured3D annotation: {exc}", str(ann)) from exc
        else:
            logger.warning("%s: no annotation_3d.json, room types unknown; scene skipped", scene)
            continue
        for room_dir in sorted((scene / "2D_rendering").iterdir()):
            t = types.get(room_dir.name)
            if t is None:
                continue
            for setting in ("full", "simple", "empty"):
                img = room_dir / "panorama" / setting / f"rgb_{lighting}.png"
                if img.is_file():
                    images.append(TemplateImage(scene.name, t, str(img), room_dir.name))
                    break
    if not scenes:
        for house in sorted(d for d in base.iterdir() if d.is_dir()):
            for f in sorted(house.iterdir()):
                if f.is_file() and f.suffix.lower() in IMAGE_SUFFIXES:
                    t = _type_from_stem(f.stem)
                    if t is None:
                        logger.warning("%s: file name names no known room type; skipped", f)
                        continue
                    images.append(TemplateImage(house.name, t, str(f)))
    if not images:
        raise InputError(
            "no template images found (expected Structured3D scene_* folders or "
            "<house>/<room_type>*.png|jpg)",
            str(base),
        )
    return TemplateLibrary(str(base), tuple(images))


@dataclass(frozen=True)
class TemplateMatch:
    house: str
    query_type: str | None
    image: str
    distance: float
    palettes: Mapping[str, Palette]


def match_template(
    library: TemplateLibrary,
    query: Palette,
    room_type: str | None = None,
    k: int = 5,
    **distance: Any,
) -> TemplateMatch:
    """The template house whose ``room_type`` image is closest to ``query`` (palette distance).

    ``room_type=None`` compares against every image. The result carries one palette per room
    type of that house (several images of one type are merged with :func:`hybrid_palette`).
    """
    cands = library.of_type(room_type) if room_type else list(library.images)
    if not cands:
        raise InputError(f"the template library has no {room_type} image", library.root)
    scored = sorted(
        (palette_distance(query, palette_of(t.path, k), **distance), t.house, t.path) for t in cands
    )
    dist, house, image = scored[0]
    by_type: dict[str, list[Palette]] = {}
    for t in library.of_house(house):
        by_type.setdefault(t.room_type, []).append(palette_of(t.path, k))
    palettes = {
        rt: ps[0] if len(ps) == 1 else hybrid_palette(ps[0], ps[1], *ps[2:])
        for rt, ps in by_type.items()
    }
    if room_type is not None:
        palettes[room_type] = query  # the user's own image stands for its room type
    return TemplateMatch(house, room_type, image, float(dist), palettes)
