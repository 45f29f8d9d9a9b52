"""The instance catalog: the typed view of ``cpscene/data/catalog.json``.

File format::

    {"instances": [{"id": "Bed_1", "category": "bed", "fine_category": "bed_double",
                    "width": 1.6, "depth": 2.1, "height": 1.1, "floor": true,
                    "parts": [{"cls": "wood", "raw_class": "Wood", "material": "DarkWood2",
                               "finish": "wood_dark_walnut"}, ...]}, ...]}

``width`` <= ``depth`` is not implied: they are the asset's x and z extents in metres.
Every part slot has a generic material class from ``cpscene.vocab.MATERIAL_CLASSES`` and
the finish its default THOR material maps to.

Imported catalogs (``cpscene catalog import``, ``cpscene data import-3dfuture``; the file
format is in ``docs/data.md``) add three optional keys per part: ``options``, the part's own
finish names (its measured colour and the alternatives the user gave), ``slot``, the
part-specific finish slot those options belong to (``"<class>:<instance id>:<part>"``, see
:func:`part_slot`), and ``area`` (m^2 of surface the part covers). A part without ``options``
takes any finish of its class from the shared library, as the packaged parts do. Instances may
also carry ``source`` (the mesh file and its sha256) and free ``labels`` (3D-FUTURE style,
theme, material, super-category).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any

from cpscene.data import load_json

#: separator of a part-specific finish slot key ``"<class>:<instance id>:<part>"``.
SLOT_SEPARATOR = ":"


def part_slot(cls: str, instance_id: str, part: str) -> str:
    """The key of a part-specific finish slot: the part's finishes are its own, not the
    shared library's (``Problem`` finish classes are such keys or plain class names)."""
    return f"{cls}{SLOT_SEPARATOR}{instance_id}{SLOT_SEPARATOR}{part}"


def material_class(slot: str) -> str:
    """The generic material class of a finish slot key (the key itself for a plain class)."""
    return slot.split(SLOT_SEPARATOR, 1)[0]


@dataclass(frozen=True)
class PartSlot:
    cls: str
    raw_class: str
    material: str
    finish: str
    #: the finish slot key: "" for the shared library of ``cls``, else a :func:`part_slot` key.
    slot: str = ""
    #: the part's own finish names (empty: every finish of ``cls`` in the library).
    options: tuple[str, ...] = ()
    #: surface area (m^2) the part covers, 0 when unknown.
    area: float = 0.0

    @property
    def key(self) -> str:
        """The finish class this part takes one finish for (``Problem`` class names)."""
        return self.slot or self.cls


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
    #: the mesh file the instance was measured from and its sha256 (imported catalogs).
    source: Mapping[str, str] = field(default_factory=dict, hash=False, compare=False)
    #: free labels of the source data set (3D-FUTURE style, theme, material, super-category).
    labels: Mapping[str, str] = field(default_factory=dict, hash=False, compare=False)

    @property
    def area(self) -> float:
        return self.width * self.depth

    @property
    def classes(self) -> tuple[str, ...]:
        """Distinct finish classes of the part slots (plain material classes, or part-specific
        slot keys for parts with their own finishes), in first-seen order."""
        seen: list[str] = []
        for p in self.parts:
            if p.key not in seen:
                seen.append(p.key)
        return tuple(seen)


@dataclass(frozen=True)
class Catalog:
    instances: tuple[Instance, ...]

    def __iter__(self) -> Iterator[Instance]:
        return iter(self.instances)

    def __len__(self) -> int:
        return len(self.instances)

    def by_category(self, category: str) -> tuple[Instance, ...]:
        return self._by_category.get(category, ())

    def by_fine_category(self, fine: str) -> tuple[Instance, ...]:
        """The instances whose fine category is ``fine`` (catalog order)."""
        return self._by_fine.get(fine, ())

    @cached_property
    def _by_category(self) -> dict[str, tuple[Instance, ...]]:
        out: dict[str, list[Instance]] = {}
        for i in self.instances:
            out.setdefault(i.category, []).append(i)
        return {k: tuple(v) for k, v in out.items()}

    @cached_property
    def _by_fine(self) -> dict[str, tuple[Instance, ...]]:
        out: dict[str, list[Instance]] = {}
        for i in self.instances:
            if i.fine_category:
                out.setdefault(i.fine_category, []).append(i)
        return {k: tuple(v) for k, v in out.items()}

    def categories(self) -> tuple[str, ...]:
        return tuple(sorted({i.category for i in self.instances}))

    def get(self, instance_id: str) -> Instance:
        hit = self._by_id.get(instance_id)
        if hit is None:
            raise KeyError(instance_id)
        return hit

    @cached_property
    def _by_id(self) -> dict[str, Instance]:
        return {i.id: i for i in self.instances}

    @cached_property
    def _slot_options(self) -> dict[str, tuple[str, ...]]:
        return {p.slot: p.options for i in self.instances for p in i.parts if p.slot}

    def slot_options(self, key: str) -> tuple[str, ...]:
        """The finish names of a part-specific slot key; () for a plain class (the library)."""
        return self._slot_options.get(key, ())

    def merged(self, other: Catalog) -> Catalog:
        """This catalog's instances followed by ``other``'s (an id in both keeps ``other``'s)."""
        ids = {i.id for i in other.instances}
        return Catalog(tuple(i for i in self.instances if i.id not in ids) + other.instances)


def _part(p: Mapping[str, Any]) -> PartSlot:
    return PartSlot(
        p["cls"], p.get("raw_class", ""), p.get("material", ""), p["finish"],
        slot=str(p.get("slot", "")), options=tuple(str(x) for x in p.get("options", ())),
        area=float(p.get("area", 0.0)),
    )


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
                parts=tuple(_part(p) for p in i["parts"]),
                thor_type=i.get("thor_type", ""),
                source={str(k): str(v) for k, v in (i.get("source") or {}).items()},
                labels={str(k): str(v) for k, v in (i.get("labels") or {}).items() if v is not None},
            )
            for i in data["instances"]
        )
    )


@lru_cache(maxsize=1)
def load_catalog() -> Catalog:
    return catalog_from_json(load_json("catalog.json"))


__all__ = [
    "SLOT_SEPARATOR",
    "Catalog",
    "Instance",
    "PartSlot",
    "catalog_from_json",
    "load_catalog",
    "material_class",
    "part_slot",
]
