"""A small, hand-checkable synthetic corpus for the topic and list tests."""

from __future__ import annotations

from cpscene.corpus import Corpus, Document, ObjectRecord


def _obj(cat: str, fine: str | None = None) -> ObjectRecord:
    return ObjectRecord(cat, fine or cat, "", (0.5, 0.5), (0.0, 0.0), 0.0, True, ())


def _doc(doc_id: str, source: str, labels: tuple[str, ...], objs: list[tuple[str, str]],
         fixtures: dict[str, int] | None = None) -> Document:
    return Document(
        id=doc_id, source=source, labels=labels, weak=source == "robothor", area=20.0,
        fixtures=tuple(sorted((fixtures or {}).items())),
        objects=tuple(_obj(c, f) for c, f in objs),
    )


def synthetic_corpus(n: int = 8) -> Corpus:
    """n rooms of each strong type, 2n weak apartments (dining / study / living labels).

    Bedrooms hold a single or a double bed (never both): the substitute pair of the tests.
    """
    docs = []
    for i in range(n):
        docs.append(_doc(f"K{i}", "ithor", ("kitchen",), [("fridge", "fridge")] + [("stool", "stool")] * (i % 3),
                         {"counter": 2, "sink": 1}))
        bed = "bed_single" if i % 2 else "bed_double"
        objs = [("bed", bed), ("dresser", "dresser"), ("side_table", "side_table")]
        if i % 3 == 0:
            objs.append(("side_table", "side_table"))
        docs.append(_doc(f"B{i}", "ithor", ("bedroom",), objs))
        docs.append(_doc(f"T{i}", "ithor", ("bathroom",), [("toilet", "toilet")],
                         {"sink": 1, ("bathtub" if i % 2 else "shower"): 1}))
        docs.append(_doc(f"L{i}", "ithor", ("living_room",),
                         [("sofa", "sofa"), ("coffee_table", "coffee_table"), ("armchair", "armchair"),
                          ("television", "television")] + [("armchair", "armchair")] * (i % 2)))
    for i in range(2 * n):
        objs = [("television", "television")]
        labels: list[str] = []
        if i % 2 == 0:
            objs += [("dining_table", "dining_table"), ("chair", "dining_chair"), ("chair", "dining_chair")]
            labels.append("dining_room")
        if i % 2 == 1 or i % 4 == 0:
            objs += [("desk", "desk"), ("chair", "desk_chair")]
            labels.append("study")
        if i % 3 == 0:
            objs += [("sofa", "sofa"), ("coffee_table", "coffee_table")]
            labels.append("living_room")
        order = ("living_room", "dining_room", "study")
        docs.append(_doc(f"FloorPlan_Train{i % 5}_{i}", "robothor",
                         tuple(lab for lab in order if lab in labels), objs))
    return Corpus(tuple(docs))


#: Annotations in the packaged form (0 never, 1 possible, 2 typical).
SYNTHETIC_ANNOTATIONS = {
    "bed": {"types": ["Bed"], "rooms": {"kitchen": 0, "living_room": 0, "bedroom": 2, "bathroom": 0}},
    "fridge": {"types": ["Fridge"], "rooms": {"kitchen": 2, "living_room": 0, "bedroom": 0, "bathroom": 0}},
    "toilet": {"types": ["Toilet"], "rooms": {"kitchen": 0, "living_room": 0, "bedroom": 0, "bathroom": 2}},
    "sofa": {"types": ["Sofa"], "rooms": {"kitchen": 0, "living_room": 2, "bedroom": 1, "bathroom": 0}},
    "stool": {"types": ["Stool"], "rooms": {"kitchen": 2, "living_room": 1, "bedroom": 1, "bathroom": 0}},
    "television": {"types": ["Television"], "rooms": {"kitchen": 0, "living_room": 0, "bedroom": 0, "bathroom": 0}},
    "wall_art": {"types": [], "rooms": {"kitchen": 0, "living_room": 0, "bedroom": 0, "bathroom": 0}},
}
