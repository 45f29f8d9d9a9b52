"""Rooms as documents: the typed, immutable view of ``cpscene/data/corpus.json``.

File format (written by ``cpscene.data.build``)::

    {"source": {...}, "documents": [
        {"id": "FloorPlan1", "source": "ithor" | "robothor", "labels": ["kitchen"],
         "weak": false, "area": 24.2, "fixtures": {"counter": 3, "sink": 1},
         "objects": [{"category": "stool", "fine_category": "stool", "asset_id": "Stool_1",
                      "footprint": [w, d], "position": [x, z], "yaw": 90.0, "floor": true,
                      "materials": [["wood", "DarkWood2"], ...]}, ...]}, ...]}

``footprint`` is the asset's width x depth in metres (the scene AABB when the asset is
unknown); ``materials`` are (generic class, THOR material name) of the asset's part slots.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache

from cpscene.data import load_json


@dataclass(frozen=True)
class ObjectRecord:
    category: str
    fine_category: str
    asset_id: str
    footprint: tuple[float, float]
    position: tuple[float, float]
    yaw: float
    floor: bool
    materials: tuple[tuple[str, str], ...]

    @property
    def area(self) -> float:
        return self.footprint[0] * self.footprint[1]


@dataclass(frozen=True)
class Document:
    id: str
    source: str
    labels: tuple[str, ...]
    weak: bool
    area: float
    fixtures: tuple[tuple[str, int], ...]
    objects: tuple[ObjectRecord, ...]

    def counts(self, fine: bool = False) -> Counter[str]:
        """Category (or fine-category) counts of the document's objects."""
        return Counter(o.fine_category if fine else o.category for o in self.objects)

    def words(self, fine: bool = False, fixtures: bool = True) -> list[str]:
        """The document as a bag of tokens: one token per object instance plus fixtures."""
        out = [o.fine_category if fine else o.category for o in self.objects]
        if fixtures:
            for name, n in self.fixtures:
                out.extend([name] * n)
        return out

    @property
    def occupation(self) -> float:
        """Floor-standing footprints over floor area."""
        return sum(o.area for o in self.objects if o.floor) / self.area if self.area > 0 else 0.0


@dataclass(frozen=True)
class Corpus:
    documents: tuple[Document, ...]

    def __iter__(self) -> Iterator[Document]:
        return iter(self.documents)

    def __len__(self) -> int:
        return len(self.documents)

    def labelled(self) -> tuple[Document, ...]:
        """Documents with strong labels (iTHOR)."""
        return tuple(d for d in self.documents if not d.weak and d.labels)

    def weak(self) -> tuple[Document, ...]:
        return tuple(d for d in self.documents if d.weak)

    def by_label(self, label: str, strong_only: bool = True) -> tuple[Document, ...]:
        return tuple(d for d in self.documents if label in d.labels and (not strong_only or not d.weak))

    def get(self, doc_id: str) -> Document:
        for d in self.documents:
            if d.id == doc_id:
                return d
        raise KeyError(doc_id)


def corpus_from_json(data: dict) -> Corpus:  # type: ignore[type-arg]
    docs = []
    for d in data["documents"]:
        objs = tuple(
            ObjectRecord(
                category=o["category"],
                fine_category=o.get("fine_category", o["category"]),
                asset_id=o.get("asset_id", ""),
                footprint=(float(o["footprint"][0]), float(o["footprint"][1])),
                position=(float(o["position"][0]), float(o["position"][1])),
                yaw=float(o.get("yaw", 0.0)),
                floor=bool(o.get("floor", True)),
                materials=tuple((str(c), str(n)) for c, n in o.get("materials", [])),
            )
            for o in d["objects"]
        )
        docs.append(
            Document(
                id=d["id"],
                source=d["source"],
                labels=tuple(d["labels"]),
                weak=bool(d["weak"]),
                area=float(d["area"]),
                fixtures=tuple(sorted((str(k), int(v)) for k, v in d.get("fixtures", {}).items())),
                objects=objs,
            )
        )
    return Corpus(tuple(docs))


@lru_cache(maxsize=1)
def load_corpus() -> Corpus:
    """The packaged corpus (cached)."""
    return corpus_from_json(load_json("corpus.json"))


__all__ = ["Corpus", "Document", "ObjectRecord", "corpus_from_json", "load_corpus"]
