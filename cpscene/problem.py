"""The prepared instance-selection problem: everything the exact objective and the CP-SAT
models need, and nothing they would have to look up elsewhere.

A :class:`Problem` is built from a house, its chosen category lists, the catalog, the finish
library, the material statistics and the target palettes (``cpscene.prepare``). Both the
verifier (``cpscene.verify``) and the CP-SAT builders (``cpscene.models``) consume only this
type, so tiny hand-made problems exercise exactly the code real houses do.

Definitions (see ``docs/formulation.md``):

- A room holds :class:`CategorySlot` s. Category ``c`` gets an integer count ``theta_c`` in
  ``[theta_min, theta_max]``; when ``theta_c >= 1`` exactly one :class:`InstanceOption`
  is chosen for it (all copies share it) and one finish per part class of that instance.
- Occupation ``g1 = sum_c theta_c * area(instance_c) [floor-standing only] / room.area``.
- Group pairs carry cost tables over finish pairs, already normalised so that every cost
  is >= 0 and an absent pair costs 0 (never better than the best present material).
- The room palette is the set of colours of the finishes used in the room.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from cpscene.errors import InputError
from cpscene.formulation import Formulation
from cpscene.house import Opening


@dataclass(frozen=True)
class Colour:
    """A colour in sRGB (0-1), HSV (h, s, v in [0, 1]) and CIELAB, with an optional weight."""

    rgb: tuple[float, float, float]
    hsv: tuple[float, float, float]
    lab: tuple[float, float, float]
    weight: float = 1.0


@dataclass(frozen=True)
class FinishOption:
    """A finish that a part of material class ``cls`` can take."""

    name: str
    cls: str
    tone: str
    colour: Colour


@dataclass(frozen=True)
class InstanceOption:
    """A catalog instance that fits the room."""

    id: str
    width: float
    depth: float
    height: float
    floor: bool
    #: distinct material classes of the instance's part slots (each gets one finish).
    classes: tuple[str, ...]
    #: visible surface area (m2) of the parts of each class, parallel to ``classes``; empty means
    #: the default model :func:`visible_surface` split equally over the classes.
    surfaces: tuple[float, ...] = ()
    #: the instance family (one asset geometry in several default materials); "" means the id.
    family: str = ""

    @property
    def area(self) -> float:
        return self.width * self.depth

    @property
    def family_id(self) -> str:
        return self.family or self.id

    def class_surfaces(self) -> Mapping[str, float]:
        """Visible surface (m2) per part class (docs/formulation.md, "The room palette"); computed
        once per instance (the model builder reads it for every candidate, finish and class); read it,
        do not change it."""
        cached = self.__dict__.get("_class_surfaces")
        if cached is not None:
            return cached  # type: ignore[no-any-return]
        if self.surfaces:
            out = dict(zip(self.classes, self.surfaces, strict=True))
        elif not self.classes:
            out = {}
        else:
            share = visible_surface(self.width, self.depth, self.height, self.floor) / len(self.classes)
            out = {k: share for k in self.classes}
        # a cache, not a field (equality, hash, repr and asdict ignore it); callers only read it
        object.__setattr__(self, "_class_surfaces", out)
        return out


def visible_surface(width: float, depth: float, height: float, floor: bool) -> float:
    """The visible surface of an instance's bounding box (m2): a floor-standing object shows its
    top and four sides (``w d + 2 (w + d) h``; the bottom faces the floor), a wall or shelf object
    (``floor = false``) its largest vertical face (``max(w, d) h``)."""
    if floor:
        return width * depth + 2.0 * (width + depth) * height
    return max(width, depth) * height


def part_surfaces(width: float, depth: float, height: float, floor: bool,
                  slot_classes: tuple[str, ...]) -> tuple[float, ...]:
    """Visible surface per distinct class of an instance's part slots (in first-seen order): the
    box's :func:`visible_surface` shared equally among the part slots, so a class with two of the
    four slots gets half of it."""
    classes: list[str] = []
    for k in slot_classes:
        if k not in classes:
            classes.append(k)
    if not slot_classes:
        return ()
    share = visible_surface(width, depth, height, floor) / len(slot_classes)
    return tuple(share * sum(1 for x in slot_classes if x == k) for k in classes)


@dataclass(frozen=True)
class CategorySlot:
    category: str
    theta_min: int
    theta_max: int
    #: the catalog instances of the category that fit the room.
    instances: tuple[InstanceOption, ...]
    #: how many catalog instances the category has before the fit filter (for explanations;
    #: 0 when unknown).
    catalog_count: int = 0


@dataclass(frozen=True)
class GroupPair:
    """A spatial-group pair (or, for Magic Decorator, any pair) of categories in a room.

    ``cost[(cls_a, cls_b)][(finish_a, finish_b)]`` is the non-negative cost (in G2 units,
    before ``weight``) when both categories are present, their instances have parts of
    ``cls_a`` and ``cls_b``, and those parts take ``finish_a`` and ``finish_b``. Class pairs
    or finish pairs absent from the table cost 0.
    """

    cat_a: str
    cat_b: str
    weight: float
    cost: Mapping[tuple[str, str], Mapping[tuple[str, str], float]]


@dataclass(frozen=True)
class RoomProblem:
    room_id: str
    labels: tuple[str, ...]
    polygon: tuple[tuple[float, float], ...]
    area: float
    delta: float
    sigma: float
    ceiling: float
    categories: tuple[CategorySlot, ...]
    #: finishes available per material class.
    finishes: Mapping[str, tuple[FinishOption, ...]]
    target_palette: tuple[Colour, ...]
    group_pairs: tuple[GroupPair, ...] = ()
    #: the chosen list (for reporting).
    list_id: str = ""
    #: categories the user required (theta_min >= 1 already) and forbade (absent from the list).
    required: tuple[str, ...] = ()
    forbidden: tuple[str, ...] = ()
    #: pairs of slot categories of which at most one may be placed (size variants of one
    #: coarse category that the corpus does not show in one room; empty for cpscene's lists,
    #: which never hold such a pair).
    exclusive: tuple[tuple[str, str], ...] = ()
    #: the doors and windows on the room's boundary (the layout stage keeps them free).
    openings: tuple[Opening, ...] = ()

    #: the fixed surface area (m2) that normalises the palette fidelity (0: the default
    #: ``SURFACE_PER_FOOTPRINT * max(delta, 0.05) * area``, see :func:`surface_reference`).
    surface_ref: float = 0.0
    #: where the target palette came from (``cpscene.style.target_palettes_with_sources``:
    #: ``kind`` image / type_image / template / hybrid / room_style / palette, ...); for reports.
    palette_source: Mapping[str, Any] = field(default_factory=dict)

    def slot(self, category: str) -> CategorySlot:
        for s in self.categories:
            if s.category == category:
                return s
        raise KeyError(category)


#: visible surface per m2 of footprint of a typical floor-standing instance: the median of
#: ``visible_surface / (w d)`` over the packaged catalog's 513 floor-standing instances is 5.78
#: (``python -c "from cpscene.prepare import catalog_surface_ratio; print(catalog_surface_ratio())"``).
SURFACE_PER_FOOTPRINT = 5.8


def surface_reference(room: RoomProblem) -> float:
    """The fixed per-room surface area (m2) that divides the area-weighted palette fidelity:
    ``surface_ref`` when set, else the surface a typical furnishing at the target occupation
    shows, ``SURFACE_PER_FOOTPRINT * max(delta, 0.05) * area``, plus the least surface the room's
    required slots must show (``theta_min`` copies of the slot's candidate with the smallest
    visible surface): a bathroom's toilet or a kitchen's fridge alone can show more surface than
    the footprint estimate of a small room allows (at least 1e-6)."""
    if room.surface_ref > 0:
        return room.surface_ref
    cached = room.__dict__.get("_surface_reference")
    if cached is not None:
        return float(cached)
    forced = sum(
        s.theta_min * min(sum(i.class_surfaces().values()) for i in s.instances)
        for s in room.categories if s.theta_min > 0 and s.instances
    )
    ref = max(1e-6, SURFACE_PER_FOOTPRINT * max(room.delta, 0.05) * room.area + forced)
    object.__setattr__(room, "_surface_reference", ref)  # a cache of a frozen value, not a field
    return ref


@dataclass(frozen=True)
class Problem:
    name: str
    rooms: tuple[RoomProblem, ...]
    formulation: Formulation = field(default_factory=Formulation)

    def room(self, room_id: str) -> RoomProblem:
        for r in self.rooms:
            if r.room_id == room_id:
                return r
        raise KeyError(room_id)

    # --------------------------------------------------------------- JSON I/O
    def to_json_dict(self) -> dict[str, Any]:
        rooms = []
        for r in self.rooms:
            d = asdict(r)
            if not r.openings:  # written only when there are any (older problem files stay identical)
                del d["openings"]
            d["finishes"] = {k: [asdict(f) for f in v] for k, v in r.finishes.items()}
            d["group_pairs"] = [
                {
                    "cat_a": g.cat_a,
                    "cat_b": g.cat_b,
                    "weight": g.weight,
                    "cost": [
                        {"cls": list(cp), "table": [[fa, fb, c] for (fa, fb), c in tab.items()]}
                        for cp, tab in g.cost.items()
                    ],
                }
                for g in r.group_pairs
            ]
            rooms.append(d)
        return {"name": self.name, "formulation": self.formulation.to_dict(), "rooms": rooms}

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> Problem:
        rooms = []
        for index, r in enumerate(data["rooms"]):
            try:
                rooms.append(_room_from_json(r))
            except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
                what = f"missing key {exc}" if isinstance(exc, KeyError) else f"{type(exc).__name__}: {exc}"
                raise InputError(f"malformed problem room ({what})", f"$.rooms[{index}]") from exc
        return cls(
            name=data["name"],
            rooms=tuple(rooms),
            formulation=Formulation.from_dict(_drop_none(data.get("formulation", {}))),
        )

    def dumps(self) -> str:
        return json.dumps(self.to_json_dict(), sort_keys=True)


def _finite(value: Any) -> float:
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"expected a finite number, got {value!r}")
    return x


def _colour_from_json(d: Mapping[str, Any]) -> Colour:
    return Colour(tuple(d["rgb"]), tuple(d["hsv"]), tuple(d["lab"]), _finite(d.get("weight", 1.0)))  # type: ignore[arg-type]


def _room_from_json(r: Mapping[str, Any]) -> RoomProblem:
    """One room of :meth:`Problem.from_json_dict` (a malformed value raises KeyError, TypeError...)."""
    colour = _colour_from_json
    return RoomProblem(
        room_id=r["room_id"],
        labels=tuple(r["labels"]),
        polygon=tuple(tuple(p) for p in r["polygon"]),  # type: ignore[misc]
        area=_finite(r["area"]),
        delta=_finite(r["delta"]),
        sigma=_finite(r["sigma"]),
        ceiling=_finite(r["ceiling"]),
        categories=tuple(
            CategorySlot(
                s["category"],
                int(s["theta_min"]),
                int(s["theta_max"]),
                tuple(
                    InstanceOption(
                        i["id"], _finite(i["width"]), _finite(i["depth"]), _finite(i["height"]),
                        bool(i["floor"]), tuple(i["classes"]),
                        tuple(_finite(x) for x in i.get("surfaces", ())),
                        str(i.get("family", "")),
                    )
                    for i in s["instances"]
                ),
                int(s.get("catalog_count", 0)),
            )
            for s in r["categories"]
        ),
        finishes={
            k: tuple(FinishOption(f["name"], f["cls"], f["tone"], colour(f["colour"])) for f in v)
            for k, v in r["finishes"].items()
        },
        target_palette=tuple(colour(c) for c in r["target_palette"]),
        group_pairs=tuple(
            GroupPair(
                g["cat_a"],
                g["cat_b"],
                _finite(g["weight"]),
                {
                    (c["cls"][0], c["cls"][1]): {(fa, fb): _finite(v) for fa, fb, v in c["table"]}
                    for c in g["cost"]
                },
            )
            for g in r.get("group_pairs", [])
        ),
        list_id=r.get("list_id", ""),
        required=tuple(r.get("required", ())),
        forbidden=tuple(r.get("forbidden", ())),
        exclusive=tuple((str(a), str(b)) for a, b in r.get("exclusive", ())),

        surface_ref=_finite(r.get("surface_ref", 0.0)),
        palette_source=dict(r.get("palette_source") or {}),
        openings=tuple(
            Opening(o["id"], o["kind"], tuple(o["rooms"]), (tuple(o["segment"][0]), tuple(o["segment"][1])),  # type: ignore[arg-type]
                    o.get("swing"), _finite(o.get("sill", 0.0)), _finite(o.get("height", 2.1)))
            for o in r.get("openings", ())
        ),
    )


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


@dataclass(frozen=True)
class ListOption:
    """One candidate category list for a room (a combination of its labels' variants)."""

    id: str
    categories: tuple[str, ...]
    #: match expectation E(L, R) of the list for the room (summed or normalised over labels).
    score: float
    #: per category, its share of ``score`` (sum over labels of p(c | l) s(c, l)).
    contributions: tuple[tuple[str, float], ...] = ()

    def contribution(self, category: str) -> float:
        for c, v in self.contributions:
            if c == category:
                return v
        return 0.0


@dataclass(frozen=True)
class ListRoom:
    room_id: str
    labels: tuple[str, ...]
    options: tuple[ListOption, ...]


@dataclass(frozen=True)
class ListProblem:
    """The house-level list recommendation problem (paper 5.2.2).

    H = H1 + lambda * H2 with H1 = sum of the chosen options' scores and H2 a sum over room
    pairs that share a label of a dissimilarity of their chosen lists: for ``h2 = "expectation"``
    half the match expectation of the symmetric difference (each side's categories valued with
    their own room's contributions), for the default ``"distinct"`` that plus one mean category
    when the lists differ (:func:`cpscene.lists.pair_unit`), for ``"jaccard"`` the Jaccard
    distance of the category sets.
    """

    name: str
    rooms: tuple[ListRoom, ...]
    formulation: Formulation = field(default_factory=Formulation)
    #: pairs of categories that no chosen option may hold together (size variants of one
    #: coarse category that the corpus does not show in one room, ``cpscene.rules``).
    conflicts: tuple[tuple[str, str], ...] = ()

    def option_conflicts(self, option: ListOption) -> list[tuple[str, str]]:
        """The conflict pairs that ``option`` holds."""
        cats = set(option.categories)
        return [(a, b) for a, b in self.conflicts if a in cats and b in cats]


def usable_instances(room: RoomProblem, slot: CategorySlot) -> list[InstanceOption]:
    """The slot's candidates that fit the room polygon (``cpscene.geometry.rectangle_fits``,
    memoised) and have a finish for every part class: the only ones an answer can use without
    a ``footprint`` or ``finish_missing`` violation."""
    from cpscene.geometry import fitter

    fits = fitter(room.polygon)
    return [i for i in slot.instances if all(room.finishes.get(k) for k in i.classes) and fits(i.width, i.depth)]


__all__ = [
    "CategorySlot",
    "Colour",
    "FinishOption",
    "GroupPair",
    "InstanceOption",
    "ListOption",
    "ListProblem",
    "ListRoom",
    "Problem",
    "RoomProblem",
    "SURFACE_PER_FOOTPRINT",
    "part_surfaces",
    "surface_reference",
    "usable_instances",
    "visible_surface",
]
