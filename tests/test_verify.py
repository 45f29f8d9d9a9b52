"""The exact verifier on a two-room fixture computed by hand, ablations, variants and
violations detected one by one."""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys

import pytest

from cpscene.formulation import Formulation
from cpscene.problem import (
    CategorySlot,
    FinishOption,
    GroupPair,
    InstanceOption,
    Problem,
    RoomProblem,
)
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.synthetic import hsv_colour, random_problem
from cpscene.verify import evaluate, max_colour_distance

# ----------------------------------------------------------------- the hand fixture
# Room a: 4 x 3 m (area 12), delta 0.2. Slots: sofa [0, 1] (sofa1 2.0 x 1.0 fabric; sofa2
# 1.8 x 0.9 fabric + wood; sofa_big 4.5 x 0.9, which does not fit), coffee_table [0, 2]
# (table1 1.0 x 0.5 wood). Group pair sofa|coffee_table, weight 1, cost (fabric, wood):
# (fab_grey, wood_light) 0.0, (fab_grey, wood_dark) 0.5.
# Room b: 3 x 2 m (area 6), delta 0.1. Slots: chair [0, 1] (chair1 0.5 x 0.5 wood),
# television [0, 1] (tv1, not floor-standing, plastic).
GREY = (0.0, 0.0, 0.5)
DARK = (0.1, 0.5, 0.3)
LIGHT = (0.95, 0.2, 0.8)
#: the worked example's formulation: the default with the HSV distance (hand-checkable).
HSV = Formulation().replace(**{"g3.distance": "hsv"})


def fixture_problem(form: Formulation | None = None) -> Problem:
    fin_a = {
        "fabric": (FinishOption("fab_grey", "fabric", "medium", hsv_colour(*GREY)),),
        "wood": (
            FinishOption("wood_light", "wood", "light", hsv_colour(*LIGHT)),
            FinishOption("wood_dark", "wood", "dark", hsv_colour(*DARK)),
        ),
    }
    room_a = RoomProblem(
        room_id="a",
        labels=("living_room",),
        polygon=((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)),
        area=12.0,
        delta=0.2,
        sigma=0.1,
        ceiling=0.6,
        categories=(
            CategorySlot(
                "sofa",
                0,
                1,
                (
                    InstanceOption("sofa1", 2.0, 1.0, 0.8, True, ("fabric",)),
                    InstanceOption("sofa2", 1.8, 0.9, 0.8, True, ("fabric", "wood")),
                    InstanceOption("sofa_big", 4.5, 0.9, 0.8, True, ("fabric",)),
                ),
            ),
            CategorySlot("coffee_table", 0, 2, (InstanceOption("table1", 1.0, 0.5, 0.4, True, ("wood",)),)),
        ),
        finishes=fin_a,
        target_palette=(hsv_colour(0.0, 0.0, 0.6, 0.5), hsv_colour(0.1, 0.5, 0.2, 0.5)),
        group_pairs=(
            GroupPair(
                "sofa",
                "coffee_table",
                1.0,
                {("fabric", "wood"): {("fab_grey", "wood_light"): 0.0, ("fab_grey", "wood_dark"): 0.5}},
            ),
        ),
        list_id="La",
        forbidden=("television",),
    )
    room_b = RoomProblem(
        room_id="b",
        labels=("study",),
        polygon=((0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (0.0, 2.0)),
        area=6.0,
        delta=0.1,
        sigma=0.05,
        ceiling=0.6,
        categories=(
            CategorySlot("chair", 0, 1, (InstanceOption("chair1", 0.5, 0.5, 0.9, True, ("wood",)),)),
            CategorySlot("television", 0, 1, (InstanceOption("tv1", 1.2, 0.1, 0.7, False, ("plastic",)),)),
        ),
        finishes={
            "wood": (FinishOption("wood_light", "wood", "light", hsv_colour(*LIGHT)),),
            "plastic": (FinishOption("plastic_black", "plastic", "dark", hsv_colour(0.5, 0.0, 0.0)),),
        },
        target_palette=(hsv_colour(0.05, 0.2, 0.8, 0.8), hsv_colour(0.5, 0.0, 0.1, 0.2)),
        list_id="Lb",
    )
    return Problem("fixture", (room_a, room_b), form or HSV)


def fixture_scene() -> Scene:
    return Scene(
        (
            RoomScene(
                "a",
                "La",
                (
                    Placement("sofa", 1, "sofa1", {"fabric": "fab_grey"}),
                    Placement("coffee_table", 2, "table1", {"wood": "wood_dark"}),
                ),
            ),
            RoomScene("b", "Lb", (Placement("chair", 0, None), Placement("television", 0, None))),
        )
    )


def with_room(scene: Scene, room: RoomScene) -> Scene:
    return Scene(tuple(room if r.room_id == room.room_id else r for r in scene.rooms))


def with_placement(scene: Scene, room_id: str, p: Placement) -> Scene:
    rs = scene.room(room_id)
    assert rs is not None
    places = tuple(p if q.category == p.category else q for q in rs.placements)
    if all(q.category != p.category for q in rs.placements):
        places = places + (p,)
    return with_room(scene, RoomScene(rs.room_id, rs.list_id, places))


# ----------------------------------------------------------------- hand-computed G
def test_hand_computed_g() -> None:
    ev = evaluate(fixture_problem(), fixture_scene())
    assert ev.feasible, ev.violations
    # G1: room a: (1 * 2.0 * 1.0 + 2 * 1.0 * 0.5) / 12 = 3 / 12 = 0.25; deviation 0.05, square 0.0025.
    #     room b: empty, 0 - 0.1 = -0.1, square 0.01.  G1 = (0.0025 + 0.01) / (2 * 2) = 0.003125.
    a, b = ev.rooms["a"], ev.rooms["b"]
    assert a.occupation == pytest.approx(0.25, abs=1e-12)
    assert a.squared_deviation == pytest.approx(0.0025, abs=1e-12)
    assert b.squared_deviation == pytest.approx(0.01, abs=1e-12)
    assert ev.terms["G1"] == pytest.approx(0.003125, abs=1e-12)
    # G2: both grouped objects present, (fabric, wood) -> (fab_grey, wood_dark) = 0.5, weight 1.
    assert ev.terms["G2"] == pytest.approx(0.5, abs=1e-12)
    assert a.pair_costs == {"sofa|coffee_table": pytest.approx(0.5)}
    # G3, w = (1, 1, 3), circular hue. Room a uses grey (0, 0, 0.5) and dark (0.1, 0.5, 0.3).
    #   t1 = (0, 0, 0.6):   to grey 3 * 0.1^2 = 0.03; to dark 0.1^2 + 0.5^2 + 3 * 0.3^2 = 0.53 -> 0.03
    #   t2 = (0.1, 0.5, 0.2): to grey 0.01 + 0.25 + 3 * 0.09 = 0.53; to dark 3 * 0.1^2 = 0.03 -> 0.03
    #   coverage of a = 0.06. Room b uses nothing: D_b = 2 * M_max = 2 * (0.25 + 1 + 3) = 8.5.
    # Fidelity of a: the sofa (2.0 x 1.0 x 0.8, floor) shows 2 + 2 * 3.0 * 0.8 = 6.8 m2 of grey, each
    #   table (1.0 x 0.5 x 0.4) 0.5 + 2 * 1.5 * 0.4 = 1.7 m2 of dark (3.4 m2 for two); both colours
    #   are 0.03 from their nearest target; A_ref = 5.8 * 0.2 * 12 = 13.92 m2; n_t = 2:
    #   2 * (6.8 * 0.03 + 3.4 * 0.03) / 13.92 = 0.612 / 13.92 = 0.04396551724137931.
    assert a.target_distances == pytest.approx((0.03, 0.03), abs=1e-12)
    assert a.used_areas == pytest.approx((6.8, 3.4), abs=1e-12)
    assert a.palette_fidelity == pytest.approx(0.612 / 13.92, abs=1e-12)
    assert a.palette_distance == pytest.approx(0.06, abs=1e-12)
    assert b.palette_distance == pytest.approx(8.5, abs=1e-12)
    # corrected, sigma3 = 1, the fidelity added outside the transform:
    #   G3 = ((1 - e^-0.06) + 0.04396551724137931 + (1 - e^-8.5)) / 2
    #      = (0.0582354664157513 + 0.04396551724137931 + 0.9997965316309898) / 2 = 0.55099875764406
    g3 = ((1 - math.exp(-0.06)) + 0.04396551724137931 + (1 - math.exp(-8.5))) / 2
    assert g3 == pytest.approx(0.55099875764406, abs=1e-12)
    assert ev.terms["G3"] == pytest.approx(g3, abs=1e-12)
    # G = (0.003125 + 0.5 + 0.55099875764406) / 3 = 0.35137458588135334
    assert ev.g == pytest.approx(0.35137458588135334, abs=1e-9)
    assert ev.g == pytest.approx(ev.terms["mu1*G1"] + ev.terms["mu2*G2"] + ev.terms["mu3*G3"], abs=1e-15)
    assert a.g1 + b.g1 == pytest.approx(ev.terms["G1"])
    assert a.g3 is not None and b.g3 is not None
    assert a.g3 + b.g3 == pytest.approx(ev.terms["G3"])
    assert a.used_finishes == ("fab_grey", "wood_dark")
    assert b.used_finishes == ()


def test_variants_by_hand() -> None:
    # sigma G1: ((0.05 / 0.1)^2 + (-0.1 / 0.05)^2) / 4 = (0.25 + 4) / 4 = 1.0625
    ev = evaluate(fixture_problem(HSV.replace(**{"g1.variant": "sigma"})), fixture_scene())
    assert ev.terms["G1"] == pytest.approx(1.0625, abs=1e-12)
    # paper G3: exp(-(0.06 + 8.5)) + the rooms' mean fidelity 0.04396551724137931 / 2
    ev = evaluate(fixture_problem(HSV.replace(**{"g3.variant": "paper"})), fixture_scene())
    assert ev.terms["G3"] == pytest.approx(math.exp(-8.56) + 0.04396551724137931 / 2, abs=1e-15)
    assert ev.rooms["a"].g3 is None
    # fidelity off: the G3 before the room palette
    ev = evaluate(fixture_problem(HSV.replace(**{"g3.fidelity": 0.0})), fixture_scene())
    assert ev.rooms["a"].palette_fidelity == 0.0
    assert ev.g == pytest.approx(0.3440469996744569, abs=1e-9)
    # weighted matching, weights 0.5 / 0.5 over 2 colours: 2 * 0.5 * 0.03 * 2 = 0.06 (unchanged);
    # room b, weights 0.8 / 0.2: 2 * (0.8 + 0.2) * 4.25 = 8.5 (unchanged); change a's weights:
    form = HSV.replace(**{"g3.matching": "weighted", "g3.fidelity": 0.0})
    ev = evaluate(fixture_problem(form), fixture_scene())
    assert ev.rooms["a"].palette_distance == pytest.approx(0.06, abs=1e-12)
    p = fixture_problem(form)
    ra = dataclasses.replace(p.rooms[0], target_palette=(hsv_colour(0.0, 0.0, 0.6, 0.9), hsv_colour(0.1, 0.5, 0.2, 0.1)))
    ev = evaluate(dataclasses.replace(p, rooms=(ra, p.rooms[1])), fixture_scene())
    # 2 * 0.9 * 0.03 + 2 * 0.1 * 0.03 = 0.06 still (equal distances); make them unequal:
    ra2 = dataclasses.replace(ra, target_palette=(hsv_colour(0.0, 0.0, 0.7, 0.9), hsv_colour(0.1, 0.5, 0.2, 0.1)))
    ev = evaluate(dataclasses.replace(p, rooms=(ra2, p.rooms[1])), fixture_scene())
    # t1 = (0, 0, 0.7): to grey 3 * 0.2^2 = 0.12; to dark 0.01 + 0.25 + 3 * 0.16 = 0.74 -> 0.12
    # D_a = 2 * 0.9 * 0.12 + 2 * 0.1 * 0.03 = 0.216 + 0.006 = 0.222
    assert ev.rooms["a"].palette_distance == pytest.approx(0.222, abs=1e-12)


# ----------------------------------------------------------------- ablations
@pytest.mark.parametrize("k", ["1", "2", "3"])
def test_ablation_changes_only_its_term(k: str) -> None:
    base = evaluate(fixture_problem(), fixture_scene())
    abl = evaluate(fixture_problem(HSV.replace(**{f"weights.mu{k}": 0.0})), fixture_scene())
    for j in ("1", "2", "3"):
        assert abl.terms[f"G{j}"] == pytest.approx(base.terms[f"G{j}"], abs=1e-15)
        if j == k:
            assert abl.terms[f"mu{j}*G{j}"] == 0.0
            assert base.terms[f"mu{j}*G{j}"] > 0.0
        else:
            assert abl.terms[f"mu{j}*G{j}"] == pytest.approx(base.terms[f"mu{j}*G{j}"], abs=1e-15)
    assert abl.g == pytest.approx(base.g - base.terms[f"mu{k}*G{k}"], abs=1e-12)


# ----------------------------------------------------------------- G3 sign and hue
def _two_palette_problem(variant: str) -> tuple[Problem, Scene, Scene]:
    """Room a with target colours grey-ish; a near answer (grey) and a far one (light)."""
    form = HSV.replace(**{"g3.variant": variant})
    p = fixture_problem(form)
    near = with_placement(fixture_scene(), "a", Placement("coffee_table", 0, None))  # uses grey only
    far = with_placement(
        with_placement(fixture_scene(), "a", Placement("sofa", 0, None)),
        "a",
        Placement("coffee_table", 2, "table1", {"wood": "wood_light"}),
    )
    return p, near, far


def test_g3_sign_paper_prefers_far_corrected_prefers_near() -> None:
    p, near, far = _two_palette_problem("corrected")
    d_near = evaluate(p, near).rooms["a"].palette_distance
    d_far = evaluate(p, far).rooms["a"].palette_distance
    assert d_near < d_far
    assert evaluate(p, near).terms["G3"] < evaluate(p, far).terms["G3"]
    p, near, far = _two_palette_problem("paper")
    # the sign alone (the fidelity, added to both variants, would pull the far colour back)
    p = dataclasses.replace(p, formulation=p.formulation.replace(**{"g3.fidelity": 0.0}))
    assert evaluate(p, near).terms["G3"] > evaluate(p, far).terms["G3"]


def test_exhaustive_g3_direction() -> None:
    from cpscene.baselines.exhaustive import solve_exhaustive

    only_g3 = {"weights.mu1": 0.0, "weights.mu2": 0.0, "weights.mu3": 1.0}
    _, ev_c = solve_exhaustive(fixture_problem(HSV.replace(**only_g3)))
    _, ev_p = solve_exhaustive(fixture_problem(HSV.replace(**{**only_g3, "g3.variant": "paper"})))
    for rid in ("a", "b"):
        assert ev_c.rooms[rid].palette_distance < ev_p.rooms[rid].palette_distance


def test_circular_versus_linear_hue() -> None:
    # room b: chair in wood_light (0.95, 0.2, 0.8); target t1 = (0.05, 0.2, 0.8)
    scene = with_placement(fixture_scene(), "b", Placement("chair", 1, "chair1", {"wood": "wood_light"}))
    circ = evaluate(fixture_problem(), scene).rooms["b"].target_distances[0]
    lin = evaluate(fixture_problem(HSV.replace(**{"g3.hue": "linear"})), scene).rooms["b"].target_distances[0]
    assert circ == pytest.approx(0.1**2, abs=1e-12)  # dh = min(0.9, 0.1) = 0.1
    assert lin == pytest.approx(0.9**2, abs=1e-12)  # dh = 0.9
    assert max_colour_distance(HSV.replace(**{"g3.hue": "linear"})) == pytest.approx(5.0)


def test_empty_room_uses_m_max() -> None:
    ev = evaluate(fixture_problem(), fixture_scene())
    assert ev.rooms["b"].target_distances == (4.25, 4.25)


# ----------------------------------------------------------------- violations one by one
def _codes(problem: Problem, scene: Scene) -> set[str]:
    return {v.code for v in evaluate(problem, scene).violations}


P = fixture_problem()
S = fixture_scene()


@pytest.mark.parametrize(
    ("scene", "expected"),
    [
        (with_placement(S, "a", Placement("coffee_table", 3, "table1", {"wood": "wood_dark"})), {"theta_bounds"}),
        (with_placement(S, "a", Placement("sofa", 1, "table1", {"wood": "wood_dark"})), {"instance_wrong_category"}),
        (with_placement(S, "a", Placement("sofa", 1, "nope", {"fabric": "fab_grey"})), {"instance_not_candidate"}),
        (with_placement(S, "a", Placement("sofa", 1, "sofa2", {"fabric": "fab_grey"})), {"finish_missing"}),
        (with_placement(S, "a", Placement("sofa", 1, "sofa1", {"fabric": "wood_dark"})), {"finish_wrong_class"}),
        (with_placement(S, "a", Placement("sofa", 1, "sofa1", {"fabric": "velvet"})), {"finish_unknown"}),
        (
            with_placement(S, "a", Placement("sofa", 1, "sofa1", {"fabric": "fab_grey", "wood": "wood_dark"})),
            {"finish_extra_class"},
        ),
        (with_placement(S, "a", Placement("sofa", 1, "sofa_big", {"fabric": "fab_grey"})), {"footprint"}),
        (with_placement(S, "a", Placement("sofa", 1, None)), {"instance_missing"}),
        (with_placement(S, "a", Placement("sofa", 0, "sofa1", {"fabric": "fab_grey"})), {"instance_when_absent"}),
        (
            with_placement(S, "a", Placement("television", 1, "tv1", {"plastic": "plastic_black"})),
            {"unknown_category", "forbidden_present"},
        ),
        (with_room(S, RoomScene("a", "La", S.rooms[0].placements[:1])), {"missing_placement"}),
        (with_room(S, RoomScene("a", "Lx", S.rooms[0].placements)), {"list_mismatch"}),
        (Scene(S.rooms[:1]), {"missing_room"}),
        (Scene(S.rooms + (RoomScene("zzz", "", ()),)), {"unknown_room"}),
        (Scene(S.rooms + (S.rooms[1],)), {"duplicate_room"}),
        (
            with_room(S, RoomScene("a", "La", S.rooms[0].placements + S.rooms[0].placements[:1])),
            {"duplicate_placement"},
        ),
    ],
)
def test_violation_one_by_one(scene: Scene, expected: set[str]) -> None:
    assert _codes(P, S) == set()
    ev = evaluate(P, scene)
    assert {v.code for v in ev.violations} == expected
    assert not ev.feasible
    assert math.isfinite(ev.g)


def test_ceiling_required_and_forbidden_slot() -> None:
    ra = dataclasses.replace(P.rooms[0], ceiling=0.2)  # occupation 0.25 > 0.2
    assert _codes(dataclasses.replace(P, rooms=(ra, P.rooms[1])), S) == {"ceiling"}
    rb = dataclasses.replace(P.rooms[1], required=("chair",))
    assert _codes(dataclasses.replace(P, rooms=(P.rooms[0], rb)), S) == {"required_absent"}
    rb = dataclasses.replace(P.rooms[1], forbidden=("television",))
    tv = with_placement(S, "b", Placement("television", 1, "tv1", {"plastic": "plastic_black"}))
    assert _codes(dataclasses.replace(P, rooms=(P.rooms[0], rb)), tv) == {"forbidden_present"}
    # several faults at once are all reported
    bad = with_placement(
        with_placement(S, "a", Placement("coffee_table", 3, "table1", {"wood": "velvet"})),
        "a",
        Placement("sofa", 1, "sofa_big", {}),
    )
    assert _codes(P, bad) == {"theta_bounds", "finish_unknown", "footprint", "finish_missing"}


# ----------------------------------------------------------------- G2 normalisation
def _finish_choices(room: RoomProblem, classes: tuple[str, ...]) -> list[dict[str, str]]:
    names = [[f.name for f in room.finishes[k]] for k in classes]
    return [dict(zip(classes, combo, strict=True)) for combo in itertools.product(*names)]


@pytest.mark.parametrize("seed", range(6))
def test_absent_grouped_object_never_better_than_best_present(seed: int) -> None:
    """Absence costs 0; every present material pair costs >= 0; for single-class instances the
    best material pair costs exactly 0, so leaving the object out is never better."""
    problem = random_problem(seed, n_classes=2)
    checked = 0
    for room in problem.rooms:
        single = dataclasses.replace(problem, rooms=(room,))
        for gp in room.group_pairs:
            key = f"{gp.cat_a}|{gp.cat_b}"
            sa, sb = room.slot(gp.cat_a), room.slot(gp.cat_b)
            for ia, ib in itertools.product(sa.instances, sb.instances):
                costs = []
                for fa, fb in itertools.product(_finish_choices(room, ia.classes), _finish_choices(room, ib.classes)):
                    rs = RoomScene(room.room_id, room.list_id, (Placement(gp.cat_a, 1, ia.id, fa), Placement(gp.cat_b, 1, ib.id, fb)))
                    costs.append(evaluate(single, Scene((rs,))).rooms[room.room_id].pair_costs[key])
                    absent = RoomScene(room.room_id, room.list_id, (Placement(gp.cat_a, 0, None), Placement(gp.cat_b, 1, ib.id, fb)))
                    assert evaluate(single, Scene((absent,))).rooms[room.room_id].pair_costs[key] == 0.0
                assert min(costs) >= 0.0
                if len(ia.classes) == 1 and len(ib.classes) == 1:
                    assert min(costs) == pytest.approx(0.0, abs=1e-12)
                    checked += 1
    assert checked > 0


def test_verify_never_imports_ortools() -> None:
    import subprocess

    code = (
        "import sys, cpscene.verify, cpscene.baselines.exhaustive, cpscene.synthetic, cpscene.geometry, "
        "cpscene.commands.verify; assert not any(m.split('.')[0] == 'ortools' for m in sys.modules), 'ortools'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_json_round_trip_and_cli(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json

    from cpscene.cli import main

    pf, sf = tmp_path / "p.json", tmp_path / "s.json"
    pf.write_text(json.dumps(fixture_problem().to_json_dict()))
    sf.write_text(json.dumps(fixture_scene().to_json_dict()))
    assert main(["verify", str(pf), str(sf), "--json"]) == 0
    bad = with_placement(S, "a", Placement("coffee_table", 3, "table1", {"wood": "wood_dark"}))
    sf.write_text(json.dumps(bad.to_json_dict()))
    assert main(["verify", str(pf), str(sf)]) == 3
    ev = evaluate(Problem.from_json_dict(json.loads(pf.read_text())), fixture_scene())
    assert ev.g == pytest.approx(0.35137458588135334, abs=1e-9)
    d = ev.to_json_dict()
    assert json.loads(json.dumps(d))["terms"]["G2"] == pytest.approx(0.5)


def test_committed_fixture_files_match() -> None:
    """tests/data/verify-fixture-*.json (quoted in docs/formulation.md) are this file's fixture."""
    import json
    from pathlib import Path

    data = Path(__file__).parent / "data"
    problem = Problem.from_json_dict(json.loads((data / "verify-fixture-problem.json").read_text()))
    scene = Scene.from_json_dict(json.loads((data / "verify-fixture-scene.json").read_text()))
    # the file carries only g3.distance = "hsv" (the hand-checkable distance; cpscene verify uses
    # the file's formulation, or --formulation)
    assert problem.rooms == fixture_problem().rooms
    assert problem.formulation == HSV
    assert scene.to_json_dict() == fixture_scene().to_json_dict()
    assert evaluate(problem, scene).g == pytest.approx(0.35137458588135334, abs=1e-9)


def test_cli_house_file_goes_through_prepare(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import json
    import types

    from cpscene.cli import main

    house = tmp_path / "house.json"
    house.write_text(json.dumps({"name": "h", "rooms": [{"id": "a", "labels": ["bedroom"],
                                                          "polygon": [[0, 0], [4, 0], [4, 3], [0, 3]]}]}))
    sf = tmp_path / "s.json"
    sf.write_text(json.dumps(fixture_scene().to_json_dict()))
    monkeypatch.setitem(sys.modules, "cpscene.prepare", None)  # prepare missing -> clear input error
    assert main(["verify", str(house), str(sf)]) == 2
    calls = []

    def build_problem_for_scene(house, scene, formulation, style=None, data=None):  # type: ignore[no-untyped-def]
        assert data is not None and data.is_packaged  # no --catalog / --corpus: the packaged data
        calls.append((house.name, formulation.name, style))
        return fixture_problem(formulation)

    fake = types.ModuleType("cpscene.prepare")
    fake.build_problem_for_scene = build_problem_for_scene  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "cpscene.prepare", fake)
    assert main(["verify", str(house), str(sf), "-f", "sigma-g1"]) == 0
    assert calls == [("h", "sigma-g1", None)]


@pytest.mark.parametrize(
    ("content", "where"),
    [
        (b"[]", "$: a scene must be a JSON object"),
        (b'{"rooms": 5}', "$.rooms: rooms must be a list"),
        (b'{"rooms": [{"room_id": "a"}]}', "$.rooms[0]: missing key 'placements'"),
        (b'{"rooms": [{"room_id": "a", "placements": [{"category": "sofa", "theta": 2.5}]}]}',
         "$.rooms[0].placements[0].theta: theta must be an integer"),
        (b'{"rooms": [{"room_id": "a", "placements": [{"category": "sofa", "theta": 1, "instance_id": 7}]}]}',
         "$.rooms[0].placements[0].instance_id"),
        (b'{"rooms": [{"room_id": "a", "placements": [{"theta": 0}]}]}', "$.rooms[0].placements[0]: missing key 'category'"),
        (b"\xff\xfe", "not UTF-8 text"),
    ],
)
def test_cli_bad_scene_names_the_place(tmp_path, capsys, content: bytes, where: str) -> None:  # type: ignore[no-untyped-def]
    import json

    from cpscene.cli import main

    pf, sf = tmp_path / "p.json", tmp_path / "s.json"
    pf.write_text(json.dumps(fixture_problem().to_json_dict()))
    sf.write_bytes(content)
    assert main(["verify", str(pf), str(sf)]) == 2
    err = capsys.readouterr().err
    assert str(sf) in err and where in err, err
    assert "Traceback" not in err


def test_cli_bad_problem_room_names_the_room(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from cpscene.cli import main

    data = fixture_problem().to_json_dict()
    del data["rooms"][1]["area"]
    pf, sf = tmp_path / "p.json", tmp_path / "s.json"
    pf.write_text(json.dumps(data))
    sf.write_text(json.dumps(fixture_scene().to_json_dict()))
    assert main(["verify", str(pf), str(sf)]) == 2
    err = capsys.readouterr().err
    assert "$.rooms[1]" in err and "'area'" in err, err


def test_problem_json_rejects_non_finite_numbers() -> None:
    from cpscene.errors import InputError

    data = fixture_problem().to_json_dict()
    data["rooms"][0]["area"] = float("nan")
    with pytest.raises(InputError, match=r"\$\.rooms\[0\].*finite"):
        Problem.from_json_dict(data)


def test_verify_command_uses_the_style_a_scene_json_records(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A scene.json written by `cpscene solve` records its style; `cpscene verify HOUSE SCENE`
    rebuilds the same Problem from it (the example house names no style of its own)."""
    import json
    from pathlib import Path

    from cpscene.baselines.greedy import solve_greedy
    from cpscene.commands.verify import load_problem_and_scene
    from cpscene.house import load_house
    from cpscene.prepare import build_list_problem, build_problem

    house_path = Path(__file__).resolve().parent.parent / "instances" / "examples" / "two-bedroom.json"
    house = load_house(house_path)
    lp = build_list_problem(house)
    problem = build_problem(house, {r.room_id: r.options[0].id for r in lp.rooms}, style="sample:coffee",
                            list_problem=lp)
    scene, ev = solve_greedy(problem)
    doc = scene.to_json_dict()
    doc["house"] = {"style": "sample:coffee"}
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    again, _ = load_problem_and_scene(str(house_path), str(path), None)
    assert evaluate(again, scene).g == pytest.approx(ev.g, abs=1e-12)


def test_verify_command_uses_the_formulation_a_scene_json_records(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """`cpscene verify HOUSE SCENE` re-scores under the formulation the scene.json records
    (house.formulation_values), not under the default; --formulation still overrides it."""
    import json
    from pathlib import Path

    from cpscene.baselines.greedy import solve_greedy
    from cpscene.commands.verify import load_problem_and_scene
    from cpscene.formulation import load_formulation
    from cpscene.house import load_house
    from cpscene.prepare import build_list_problem, build_problem

    house_path = Path(__file__).resolve().parent.parent / "instances" / "examples" / "two-bedroom.json"
    house = load_house(house_path)
    form = load_formulation("paper-g3-sign")
    lp = build_list_problem(house, form)
    problem = build_problem(house, {r.room_id: r.options[0].id for r in lp.rooms}, form, style="sample:coffee",
                            list_problem=lp)
    scene, ev = solve_greedy(problem)
    doc = scene.to_json_dict()
    doc["house"] = {"style": "sample:coffee", "formulation": form.name, "formulation_values": form.to_dict()}
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    again, _ = load_problem_and_scene(str(house_path), str(path), None)
    assert again.formulation == form
    assert evaluate(again, scene).g == pytest.approx(ev.g, abs=1e-12)
    default, _ = load_problem_and_scene(str(house_path), str(path), "cpscene")
    assert evaluate(default, scene).g != pytest.approx(ev.g, abs=1e-6)


def test_primed_ciede2000_equals_pairwise() -> None:
    """verify.prime_colour_distances fills the memo in one vectorised call; the distances it leaves
    are those computed pair by pair."""
    from cpscene import verify
    from cpscene.style import ciede2000

    p = random_problem(3, n_rooms=2, n_categories=2, n_instances=2, n_finishes=3,
                       formulation=Formulation().replace(**{"g3.distance": "ciede2000"}))
    verify._DE00.clear()
    verify.prime_colour_distances(p)
    pairs = {(tuple(t.lab), tuple(f.colour.lab)) for r in p.rooms for t in r.target_palette
             for fs in r.finishes.values() for f in fs}
    assert pairs and pairs <= set(verify._DE00)
    for a, b in pairs:
        assert verify._DE00[a, b] == pytest.approx(ciede2000(a, b), abs=1e-12)
    verify._DE00.clear()
    verify.prime_colour_distances(dataclasses.replace(p, formulation=HSV))
    assert not verify._DE00  # nothing to prime under the HSV distance

