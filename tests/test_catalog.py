"""The packaged catalog: invariants and the material-class rules."""

from __future__ import annotations

from cpscene.catalog import load_catalog
from cpscene.data.derive import slot_class
from cpscene.finishes import load_finishes
from cpscene.vocab import CATEGORIES, MATERIAL_CLASSES, NON_FLOOR_CATEGORIES


def test_every_category_has_an_instance() -> None:
    cats = set(load_catalog().categories())
    assert set(CATEGORIES) <= cats


def test_no_zero_footprint_and_known_slots() -> None:
    fins = load_finishes()
    names = {f.name: f for f in fins}
    for i in load_catalog():
        assert i.width > 0 and i.depth > 0 and i.height > 0, i.id
        assert i.parts, i.id
        assert i.floor == (i.category not in NON_FLOOR_CATEGORIES)
        for p in i.parts:
            assert p.cls in MATERIAL_CLASSES, (i.id, p)
            assert names[p.finish].cls == p.cls, (i.id, p)


def test_default_slots_for_assets_without_materials() -> None:
    cat = load_catalog()
    for i in cat.by_category("television"):
        if all(not p.material for p in i.parts):
            assert [p.cls for p in i.parts] == ["plastic"]
    toilets = cat.by_category("toilet")
    assert toilets and all(p.cls == "ceramic" for t in toilets for p in t.parts)


def test_slot_class_rules() -> None:
    assert slot_class("Wood", "DarkWood2", "fabric") == "wood"
    assert slot_class("Fabric", "Leather 2", "wood") == "leather"
    assert slot_class("Fabric", "BlackFabirc", "wood") == "fabric"
    assert slot_class("Wall", "BrownMarbleFake", "wood") == "stone"
    assert slot_class("Wall", "CeramicTiles1", "wood") == "ceramic"
    assert slot_class("Sofa", "Couch1FrameMatVar2", "fabric") == "fabric"  # category default
    assert slot_class("Sofa", "RoboTHOR_Sofa_Alrid_Fabric_Mat", "wood") == "fabric"  # keyword
    assert slot_class("Fridge", "FridgeMat", "metal") == "metal"
    assert slot_class("HousePlant", "Pot_Mat", "organic") == "organic"


def test_fine_categories_of_catalog_match_thresholds() -> None:
    from cpscene.data import load_json

    th = load_json("corpus.json")["fine_categories"]["sofa"]["thresholds"][0]
    for i in load_catalog().by_category("sofa"):
        length = max(i.width, i.depth)
        assert i.fine_category == ("sofa_2seat" if length < th else "sofa_3seat"), i.id
