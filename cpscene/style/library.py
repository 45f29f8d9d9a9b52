"""The embedded template library: one surface palette per designed room of the packaged corpus.

The paper maps the user's image to a Structured3D template house and takes the other room types'
palettes from it. Structured3D cannot ship with cpscene; the packaged corpus (AI2-THOR's designed
iTHOR rooms and RoboTHOR apartments, ``cpscene/data/corpus.json``) can. Every corpus room's
palette is the :func:`~cpscene.style.extract.extract_surface_palette` of its objects' finish
colours (each THOR material through the finish table's ``material_map``), weighted by the
objects' visible surfaces (:func:`cpscene.problem.part_surfaces`: the catalog's height of the
asset, its footprint, shared over its part slots). ``cpscene data build`` derives it with the
corpus (:func:`derive_room_palettes`) into ``cpscene/data/templates.json``.

A *template house* is anchored on one corpus room of the query type: the anchor, plus for every
other room type the corpus room of that type whose palette is nearest to the anchor's
(``palette_distance``, the assignment matching). :func:`corpus_template` picks the anchor nearest
to the user's palette. Strongly labelled rooms (iTHOR, one type each) are preferred; a type that
has none (dining room, study) takes the weakly labelled RoboTHOR apartments that name it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

from cpscene.style.distance import palette_distance
from cpscene.style.palette import Palette

if TYPE_CHECKING:
    from cpscene.catalog import Catalog
    from cpscene.corpus import Corpus
    from cpscene.finishes import Finishes

#: height (m) of a corpus object whose asset is not in the catalog.
DEFAULT_HEIGHT = 0.8
#: colours per corpus room palette.
K = 5


@dataclass(frozen=True)
class CorpusRoom:
    id: str
    labels: tuple[str, ...]
    weak: bool
    palette: Palette


@dataclass(frozen=True)
class CorpusTemplate:
    """A template house: per room type the corpus room standing for it (the anchor for the
    query type) and that room's palette."""

    anchor: str
    query_type: str
    distance: float
    rooms: dict[str, CorpusRoom]

    @property
    def id(self) -> str:
        return f"corpus:{self.anchor}"


def derive_room_palettes(corpus: Corpus, catalog: Catalog, finishes: Finishes, k: int = K) -> dict[str, Any]:
    """``templates.json``: the surface palette of every corpus room with a finished object (pure;
    ``cpscene data build`` writes it next to the corpus it is derived from)."""
    from cpscene.problem import part_surfaces
    from cpscene.style.extract import extract_surface_palette

    heights = {i.id: i.height for i in catalog}
    colour_of = {f.name: f.colour for f in finishes}
    rooms = []
    for doc in corpus:
        colours, areas = [], []
        for o in doc.objects:
            mats = [(cls, m.finish) for cls, name in o.materials if (m := finishes.for_material(name)) is not None]
            if not mats:
                continue
            w, d = o.footprint
            slot_classes = tuple(c for c, _ in mats)
            classes = list(dict.fromkeys(slot_classes))
            surf = part_surfaces(w, d, heights.get(o.asset_id, DEFAULT_HEIGHT), o.floor, slot_classes)
            per_slot = {c: a / slot_classes.count(c) for c, a in zip(classes, surf, strict=True)}
            for cls, fin in mats:
                colours.append(colour_of[fin])
                areas.append(per_slot[cls])
        if colours and sum(areas) > 0:
            pal = extract_surface_palette(colours, areas, k)
            rooms.append({"id": doc.id, "labels": list(doc.labels), "weak": doc.weak, "palette": pal.to_json_dict()})
    return {"k": k, "height_default": DEFAULT_HEIGHT, "rooms": rooms}


@lru_cache(maxsize=1)
def corpus_rooms() -> tuple[CorpusRoom, ...]:
    """The packaged corpus rooms with their surface palettes (``cpscene/data/templates.json``)."""
    from cpscene.data import load_json

    data = load_json("templates.json")
    return tuple(CorpusRoom(r["id"], tuple(r["labels"]), bool(r["weak"]), Palette.from_json_dict(r["palette"]))
                 for r in data["rooms"])


def rooms_of_type(room_type: str) -> list[CorpusRoom]:
    """The corpus rooms standing for ``room_type``: the strongly labelled ones, else the weakly
    labelled ones that name it (possibly with other labels)."""
    rooms = corpus_rooms()
    strong = [r for r in rooms if not r.weak and r.labels == (room_type,)]
    return strong or [r for r in rooms if room_type in r.labels]


def corpus_template(query: Palette, query_type: str, room_types: tuple[str, ...]) -> CorpusTemplate | None:
    """The template house whose anchor (a corpus room of ``query_type``) is nearest to ``query``,
    with, for every type of ``room_types``, the corpus room of that type nearest to the anchor
    (ties broken by room id); None when the corpus has no room of the query type."""
    anchors = rooms_of_type(query_type)
    if not anchors:
        return None
    dist, anchor = min(((palette_distance(query, r.palette), r.id), r) for r in anchors)
    rooms = {query_type: anchor}
    for t in room_types:
        if t == query_type:
            continue
        cands = rooms_of_type(t)
        if cands:
            rooms[t] = min(cands, key=lambda r: (palette_distance(anchor.palette, r.palette), r.id))
    return CorpusTemplate(anchor.id, query_type, float(dist[0]), rooms)


__all__ = ["CorpusRoom", "CorpusTemplate", "corpus_rooms", "corpus_template", "derive_room_palettes", "rooms_of_type"]
