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
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache

from cpscene.data import load_json
from cpscene.problem import Colour


@dataclass(frozen=True)
class Finish:
    name: str
    cls: str
    tone: str
    munsell: str
    colour: Colour


@dataclass(frozen=True)
class MaterialMapping:
    cls: str
    finish: str
    rule: str


@dataclass(frozen=True)
class Finishes:
    finishes: tuple[Finish, ...]
    material_map: dict[str, MaterialMapping]

    def __iter__(self) -> Iterator[Finish]:
        return iter(self.finishes)

    def __len__(self) -> int:
        return len(self.finishes)

    def by_class(self, cls: str) -> tuple[Finish, ...]:
        return tuple(f for f in self.finishes if f.cls == cls)

    def classes(self) -> tuple[str, ...]:
        return tuple(sorted({f.cls for f in self.finishes}))

    def get(self, name: str) -> Finish:
        for f in self.finishes:
            if f.name == name:
                return f
        raise KeyError(name)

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
