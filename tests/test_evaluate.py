"""cpscene.evaluate on hand-made scenes whose metrics are known, and the corpus rules."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cpscene import evaluate_scene
from cpscene.corpus import occupation_stats
from cpscene.finishes import load_finishes
from cpscene.house import House, Room
from cpscene.rules import AreaDependence, Rules, VariantPair, packaged_rules
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.style import ciede2000

RECT = ((0.0, 0.0), (4.0, 0.0), (4.0, 5.0), (0.0, 5.0))  # 20 m2
BED = ("Bed_1", 1.4668 * 2.0747)  # bed_double, wood + fabric parts
COMPACT = ("Desk_229_1", 1.1359 * 0.5339)  # desk_compact, wood
LARGE = ("Desk_204_1", 1.9787 * 0.7847)  # desk_large, wood + glass

RULES = Rules(
    coarse={"bed_double": "bed", "desk_compact": "desk", "desk_large": "desk"},
    pairs=(VariantPair("desk_compact", "desk_large", "desk", 1, 25, False),),
    count_max={"bedroom": {"bed": 2, "desk": 2}},
    count_source={"bedroom": "strong rooms"},
    area=(),
)


def lab(name: str) -> tuple[float, float, float]:
    return tuple(load_finishes().get(name).colour.lab)  # type: ignore[return-value]


def _scene() -> tuple[Scene, House, dict[str, list]]:  # type: ignore[type-arg]
    b1 = RoomScene("b1", "l", (
        Placement("bed_double", 3, BED[0], {"wood": "wood_cream", "fabric": "fabric_grey"}),
        Placement("desk_compact", 1, COMPACT[0], {"wood": "wood_light_maple"}),
        Placement("desk_large", 1, LARGE[0], {"wood": "wood_dark_walnut", "glass": "glass_smoked"}),
    ))
    same = (
        Placement("bed_double", 1, BED[0], {"wood": "wood_light_maple", "fabric": "fabric_grey"}),
        Placement("desk_compact", 1, COMPACT[0], {"wood": "wood_light_maple"}),
        Placement("desk_large", 0, None, {}),
    )
    house = House("h", tuple(Room(r, ("bedroom",), RECT) for r in ("b1", "b2", "b3")))
    f = load_finishes()
    exact = [f.get(n).colour for n in ("wood_cream", "fabric_grey", "wood_light_maple", "wood_dark_walnut",
                                       "glass_smoked")]
    green = f.get("glass_smoked").colour.__class__((0.0, 1.0, 0.0), (1 / 3, 1.0, 1.0), (87.73, -86.18, 83.18))
    palettes = {"b1": exact, "b2": [green], "b3": [green]}
    return Scene((b1, RoomScene("b2", "l", same), RoomScene("b3", "l", same))), house, palettes


def test_hand_made_scene_metrics() -> None:
    scene, house, palettes = _scene()
    q = evaluate_scene(scene, house, palettes=palettes, rules=RULES)
    b1, b2 = q["rooms"]["b1"], q["rooms"]["b2"]
    # one room with desk_compact + desk_large; three beds over the bedroom maximum of 2
    assert b1["variant_conflicts"] == [["desk_compact", "desk_large"]]
    assert b1["over_corpus_max"] == [{"category": "bed", "count": 3, "corpus_max": 2}]
    assert b2["variant_conflicts"] == [] and b2["over_corpus_max"] == []
    t = q["total"]
    assert (t["variant_conflicts"], t["over_corpus_max"]) == (1, 1)
    # b2 and b3 hold the same multiset (a theta-0 slot is not placed): 1 of 3 pairs
    assert b2["categories"] == {"bed_double": 1, "desk_compact": 1}
    assert (t["identical_same_type_pairs"], t["same_type_pairs"]) == (1, 3)
    assert t["identical_pairs"] == [["b2", "b3"]]
    assert t["same_type_jaccard_mean"] == pytest.approx((2 / 3 + 2 / 3 + 1) / 3)
    # occupation z from the corpus statistics of bedrooms
    st = occupation_stats()["bedroom"]
    occ = (3 * BED[1] + COMPACT[1] + LARGE[1]) / 20.0
    assert b1["occupation"] == pytest.approx(occ)
    assert b1["occupation_z"] == pytest.approx((occ - float(st["delta"])) / float(st["sigma"]))  # type: ignore[arg-type]
    # b1's targets are its own finish colours: every surface matches exactly, full coverage
    assert b1["palette_de00_mean"] == pytest.approx(0.0, abs=1e-6)
    assert b1["palette_off_area"] == 0.0
    assert b1["target_coverage_de00"] == pytest.approx([0.0] * 5, abs=1e-6)
    # b2's only target is pure green: the area-weighted mean of each surface's distance to it
    g = (87.73, -86.18, 83.18)
    d_maple, d_grey = ciede2000(lab("wood_light_maple"), g), ciede2000(lab("fabric_grey"), g)
    want = (BED[1] / 2 * (d_maple + d_grey) + COMPACT[1] * d_maple) / (BED[1] + COMPACT[1])
    assert b2["palette_de00_mean"] == pytest.approx(want)
    assert b2["palette_off_area"] == 1.0
    assert b2["target_coverage_de00"] == pytest.approx([min(d_maple, d_grey)])
    # material consistency: b1 has three wood-wood pairs, all different; b2 one, the same
    assert b1["same_finish_share"] == 0.0 and b2["same_finish_share"] == 1.0
    assert t["same_finish_share"] == pytest.approx((0 + 1 + 1) / (3 + 1 + 1))
    # across rooms: 3 bed and 3 compact-desk pairs (desk_large is placed once), each one family;
    # their parts: beds b1-b2 and b1-b3 share the fabric only (1 of 2), b2-b3 both, desks all three
    assert t["cross_room_pairs"] == 6 and t["cross_room_same_family_share"] == 1.0
    assert t["cross_room_same_finish_share"] == pytest.approx((1 + 1 + 2 + 3) / (2 + 2 + 2 + 3))


def test_scene_json_document_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bare scene needs the house; the CLI prints the keys per room and in total."""
    from cpscene.cli import main
    from cpscene.errors import InputError

    scene, _, _ = _scene()
    with pytest.raises(InputError):
        evaluate_scene(scene)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scene.to_json_dict()))
    house = tmp_path / "h.json"
    house.write_text(json.dumps({"name": "h", "style": "sample:coffee", "rooms": [
        {"id": r, "labels": ["bedroom"], "polygon": [[x + 4.0 * k, y] for x, y in RECT]}
        for k, r in enumerate(("b1", "b2", "b3"))]}))
    assert main(["evaluate", str(path), "--house", str(house), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("variant_conflicts", "over_corpus_max", "identical_same_type_pairs", "same_type_pairs",
                "same_type_jaccard_mean", "palette_de00_mean", "palette_off_area", "target_coverage_de00_mean",
                "same_finish_share", "group_same_finish_share", "occupation_abs_z_mean"):
        assert key in out["total"]
    assert set(out["rooms"]) == {"b1", "b2", "b3"}
    assert "occupation_z" in out["rooms"]["b1"]
    assert out["total"]["variant_conflicts"] == 1  # the packaged rules: desk_compact + desk_large


def test_packaged_rules_counts() -> None:
    """The corpus facts docs/evaluation.md quotes."""
    r = packaged_rules()
    assert not r.compatible("desk_compact", "desk_large")  # 1 of 25 strong rooms
    assert not r.compatible("dining_table_small", "dining_table_large")
    assert not r.compatible("dining_table_medium", "dining_table_small")  # 2 rooms: below MIN_ROOMS
    assert not r.compatible("desk_chair", "dining_chair")  # 1 of 42
    assert r.compatible("chair", "dining_chair")  # 4 of 34
    assert r.compatible("bed_double", "desk_large")  # other coarse categories never conflict
    # counts: a living + dining room gets the living room's one dining table
    assert r.corpus_max("dining_table", ("living_room", "dining_room")) == 1
    assert r.corpus_max("dining_table", ("dining_room",)) >= 2  # weak apartments only
    assert r.corpus_max("desk", ("bedroom",)) == 2
    # living-room chairs grow with the area (the only chairs rule): a 20 m2 room gets 3
    dep = next(a for a in r.area if (a.label, a.coarse) == ("living_room", "chair"))
    assert dep.p_value < 0.01 and r.cap("chair", ("living_room",), 20.0) == 3 == -(-20.0 * dep.density // 1)
    assert r.cap("chair", ("living_room",), 200.0) == r.corpus_max("chair", ("living_room",))


def test_area_cap_and_theta_max_share() -> None:
    """Variants of one coarse category share its cap in theta_max."""
    from cpscene.lists import category_model, room_options

    rules = Rules({"a": "x", "b": "x"}, (), {"bedroom": {"x": 5}}, {"bedroom": "strong rooms"},
                  (AreaDependence("bedroom", "x", 0.9, 0.001, 0.2, 5),))
    assert rules.cap("x", ("bedroom",), 10.0) == 2 and rules.cap("x", ("bedroom",)) == 5
    m = category_model()
    opts = [o for o in room_options(m, ("living_room",))
            if "chair" in o.categories and "dining_chair" in o.categories]
    assert opts
    cats = opts[0].categories
    for area in (15.0, 30.0, 80.0):
        total = m.theta_max("chair", ("living_room",), cats, area) + m.theta_max("dining_chair", ("living_room",), cats, area)
        assert total <= m.rules.cap("chair", ("living_room",), area)  # type: ignore[union-attr]
