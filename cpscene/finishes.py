"""The finish library: the typed view of ``cpscene/data/finishes.json``.

The wheel holds no textures or colours: every finish colour is curated (a Munsell notation
chosen by hand for the finish's name), converted with colour-science. See ``docs/data.md``.

File format::

    {"finishes": [{"name": "wood_dark_walnut", "cls": "wood", "tone": "dark",
                   "munsell": "5YR 3/4", "rgb": [r, g, b], "hsv": [h, s, v],
                   "lab": [L, a, b]}, ...],
     "material_map": {"DarkWood2": {"cls": "wood", "finish": "wood_dark_walnut",
                                    "rule": "keyword:dark"}, ...}}

``rgb`` is sRGB in [0, 1]; ``hsv`` has h, s, v in [0, 1]; ``lab`` is CIELAB (D65).

An imported catalog carries its own ``finishes`` in the same format, with ``"shared": false``
and a ``source`` (``base_colour``, ``vertex_colour``, ``texture``, ``alternative``): measured
colours belong to the parts that name them in their ``options``, never to the shared library
of their class (:meth:`Finishes.by_class` skips them).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

from cpscene.data import load_json
from cpscene.problem import Colour


@dataclass(frozen=True)
class Finish:
    name: str
    cls: str
    tone: str
    munsell: str
    colour: Colour
    #: False for a part's measured colour (only that part offers it).
    shared: bool = True
    #: how the colour was obtained (imported finishes): base_colour, texture, alternative, ...
    source: str = ""


@dataclass(frozen=True)
class MaterialMapping:
    cls: str
    finish: str
    rule: str


@dataclass(frozen=True)
class Finishes:
    finishes: tuple[Finish, ...]
    material_map: dict[str, MaterialMapping] = field(hash=False)

    def __iter__(self) -> Iterator[Finish]:
        return iter(self.finishes)

    def __len__(self) -> int:
        return len(self.finishes)

    def by_class(self, cls: str) -> tuple[Finish, ...]:
        """The shared library of a class (part-specific measured finishes excluded)."""
        return tuple(f for f in self.finishes if f.cls == cls and f.shared)

    def classes(self) -> tuple[str, ...]:
        return tuple(sorted({f.cls for f in self.finishes}))

    def get(self, name: str) -> Finish:
        hit = self._by_name.get(name)
        if hit is None:
            raise KeyError(name)
        return hit

    @cached_property
    def _by_name(self) -> dict[str, Finish]:
        out: dict[str, Finish] = {}
        for f in self.finishes:
            out.setdefault(f.name, f)
        return out

    def merged(self, other: Finishes) -> Finishes:
        """This library plus ``other``'s finishes and material names (a name in both keeps
        this library's finish)."""
        names = {f.name for f in self.finishes}
        return Finishes(
            self.finishes + tuple(f for f in other.finishes if f.name not in names),
            {**other.material_map, **self.material_map},
        )

    def for_material(self, thor_name: str) -> MaterialMapping | None:
        return self.material_map.get(thor_name)


def finishes_from_json(data: dict) -> Finishes:  # type: ignore[type-arg]
    return Finishes(
        finishes=tuple(
            Finish(
                name=f["name"],
                cls=f["cls"],
                tone=f["tone"],
                munsell=f.get("munsell", ""),
                colour=Colour(tuple(f["rgb"]), tuple(f["hsv"]), tuple(f["lab"])),  # type: ignore[arg-type]
                shared=bool(f.get("shared", True)),
                source=str(f.get("source", "")),
            )
            for f in data["finishes"]
        ),
        material_map={
            k: MaterialMapping(v["cls"], v["finish"], v.get("rule", ""))
            for k, v in data.get("material_map", {}).items()
        },
    )


@lru_cache(maxsize=1)
def load_finishes() -> Finishes:
    return finishes_from_json(load_json("finishes.json"))


__all__ = ["Finish", "Finishes", "MaterialMapping", "finishes_from_json", "load_finishes"]
