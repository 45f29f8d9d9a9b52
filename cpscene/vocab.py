"""The fixed vocabularies: room types, furniture categories, fixtures, material classes.

These names are the contract between the data layer, the house schema, the topic model and
the solver. Everything else derives its names from here.
"""

from __future__ import annotations

#: Room types cpscene knows. The first four have strong labels in iTHOR; dining_room and study
#: come only from weak RoboTHOR labels.
ROOM_TYPES: tuple[str, ...] = (
    "kitchen",
    "living_room",
    "bedroom",
    "bathroom",
    "dining_room",
    "study",
)

#: Recommendable furniture-level categories (the survey's 20 core categories).
CATEGORIES: tuple[str, ...] = (
    "bed",
    "side_table",
    "dresser",
    "desk",
    "chair",
    "armchair",
    "sofa",
    "coffee_table",
    "tv_stand",
    "dining_table",
    "floor_lamp",
    "shelving_unit",
    "stool",
    "ottoman",
    "fridge",
    "toilet",
    "laundry_hamper",
    "house_plant",
    "television",
    "wall_art",
)

#: Built-in fixtures: context tokens in the corpus, never recommended, never in occupation.
FIXTURES: tuple[str, ...] = ("counter", "sink", "bathtub", "shower")

#: Categories that do not stand on the floor (no occupation).
NON_FLOOR_CATEGORIES: frozenset[str] = frozenset({"television", "wall_art"})

#: Generic material classes of part slots and of finishes.
MATERIAL_CLASSES: tuple[str, ...] = (
    "wood",
    "fabric",
    "leather",
    "metal",
    "glass",
    "plastic",
    "stone",
    "ceramic",
    "organic",
)

#: Aliases accepted in user input for room types (case-insensitive, spaces/dashes allowed),
#: including the AI2-THOR / ProcTHOR spellings.
ROOM_TYPE_ALIASES: dict[str, str] = {
    "kitchen": "kitchen",
    "livingroom": "living_room",
    "living_room": "living_room",
    "living": "living_room",
    "lounge": "living_room",
    "bedroom": "bedroom",
    "bathroom": "bathroom",
    "diningroom": "dining_room",
    "dining_room": "dining_room",
    "dining": "dining_room",
    "study": "study",
    "office": "study",
    "library": "study",
}


def normalise_room_type(name: str) -> str | None:
    """Return the canonical room type for ``name`` or None when it is unknown."""
    key = name.strip().lower().replace("-", "_").replace(" ", "_")
    if key in ROOM_TYPE_ALIASES:
        return ROOM_TYPE_ALIASES[key]
    return ROOM_TYPE_ALIASES.get(key.replace("_", ""))


__all__ = [
    "CATEGORIES",
    "FIXTURES",
    "MATERIAL_CLASSES",
    "NON_FLOOR_CATEGORIES",
    "ROOM_TYPES",
    "ROOM_TYPE_ALIASES",
    "normalise_room_type",
]
