"""The instance catalog: the typed view of ``cpscene/data/catalog.json``.

File format::

    {"instances": [{"id": "Bed_1", "category": "bed", "fine_category": "bed_double",
                    "width": 1.6, "depth": 2.1, "height": 1.1, "floor": true,
                    "parts": [{"cls": "wood", "raw_class": "Wood", "material": "DarkWood2",
                               "finish": "wood_dark_walnut"}, ...]}, ...]}

``width`` <= ``depth`` is not implied: they are the asset's x and z extents in metres.
Every part slot has a generic material class from ``cpscene.vocab.MATERIAL_CLASSES`` and
the finish its default THOR material maps to.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache

from cpscene.data import load_json


@dataclass(frozen=True)
class PartSlot:
    cls: str
    raw_class: str
    material: str
    finish: str


@dataclass(frozen=True)
class Instance:
    id: str
    category: str
    fine_category: str
    width: float
    depth: float
    height: float
    floor: bool
    parts: tuple[PartSlot, ...]
    #: the AI2-THOR objectType of the asset (``ArmChair``), "" when unknown.
    thor_type: str = ""

    @property
    def area(self) -> float:
        return self.width * self.depth

    @property
    def classes(self) -> tuple[str, ...]:
        """Distinct material classes of the part slots, in first-seen order."""
        seen: list[str] = []
        for p in self.parts:
            if p.cls not in seen:
                seen.append(p.cls)
        return tuple(seen)


@dataclass(frozen=True)
class Catalog:
    instances: tuple[Instance, ...]

    def __iter__(self) -> Iterator[Instance]:
        return iter(self.instances)

    def __len__(self) -> int:
        return len(self.instances)

    def by_category(self, category: str) -> tuple[Instance, ...]:
        return tuple(i for i in self.instances if i.category == category)

    def categories(self) -> tuple[str, ...]:
        return tuple(sorted({i.category for i in self.instances}))

    def get(self, instance_id: str) -> Instance:
        for i in self.instances:
            if i.id == instance_id:
                return i
        raise KeyError(instance_id)


def catalog_from_json(data: dict) -> Catalog:  # type: ignore[type-arg]
    return Catalog(
        tuple(
            Instance(
                id=i["id"],
                category=i["category"],
                fine_category=i.get("fine_category", i["category"]),
                width=float(i["width"]),
                depth=float(i["depth"]),
                height=float(i["height"]),
                floor=bool(i["floor"]),
                parts=tuple(
                    PartSlot(p["cls"], p.get("raw_class", ""), p.get("material", ""), p["finish"])
                    for p in i["parts"]
                ),
                thor_type=i.get("thor_type", ""),
            )
            for i in data["instances"]
        )
    )


@lru_cache(maxsize=1)
def load_catalog() -> Catalog:
    return catalog_from_json(load_json("catalog.json"))


__all__ = ["Catalog", "Instance", "PartSlot", "catalog_from_json", "load_catalog"]
