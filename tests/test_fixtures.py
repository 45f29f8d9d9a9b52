"""Fixtures (counters, sinks, showers) in the arrangement: a kitchen's counter run with its sink, a
bathroom's vanity and shower, the verifier, the exports, and a room too small for its fixtures."""

from __future__ import annotations

import dataclasses

import pytest

from cpscene.catalog import load_catalog
from cpscene.house import Opening, parse_house
from cpscene.layout import rules
from cpscene.layout.check import check_room, footprints
from cpscene.layout.fixtures import fixture_data, fixture_instance, fixture_ladder, fixtures_for
from cpscene.layout.params import LayoutParams
from cpscene.problem import CategorySlot, InstanceOption, Problem, RoomProblem
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.solve.arrange import arrange_room
from cpscene.synthetic import hsv_colour

LP = LayoutParams(time_limit_s=5.0)


def _room(rid: str, label: str, w: float, h: float, ids: list[str], door_x: float = 0.2) -> tuple[RoomProblem, RoomScene]:
    """A ``w x h`` room of type ``label`` with a door in its south wall and one copy of each catalog
    instance of ``ids``."""
    from cpscene.geometry import polygon_area

    cat = load_catalog()
    poly = ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h))
    door = Opening(f"{rid}-d", "door", (rid,), ((door_x, 0.0), (door_x + 0.8, 0.0)), swing=rid)
    slots = tuple(CategorySlot(cat.get(i).category, 1, 1, (InstanceOption(i, cat.get(i).width, cat.get(i).depth,
                                                                           cat.get(i).height, True, ()),)) for i in ids)
    room = RoomProblem(rid, (label,), poly, polygon_area(poly), 0.1, 0.05, 2.5, slots, {}, (hsv_colour(0.1, 0.5, 0.5),),
                       openings=(door,))
    return room, RoomScene(rid, "", tuple(Placement(cat.get(i).category, 1, i) for i in ids))


def _arranged(room: RoomProblem, rs: RoomScene) -> RoomScene:
    a = arrange_room(room, rs, LP)
    assert a.status == "solved", a.reason
    return dataclasses.replace(rs, poses=a.poses, arrangement=a.arrangement)


def _back_gap(room: RoomProblem, rs: RoomScene, key: str) -> float:
    from shapely.geometry import Polygon

    f = next(f for f in footprints(room, rs) if f.key == key)
    back = f.side("back")
    return max(Polygon(room.polygon).exterior.distance(back.interpolate(t, normalized=True)) for t in (0.0, 0.5, 1.0))


def test_fixture_choice_follows_the_corpus_and_the_assets() -> None:
    data = fixture_data()
    assets = {a["assetId"] for lst in data["assets"].values() for a in lst}
    kitchen, _ = _room("k", "kitchen", 3.0, 3.0, [])
    bath, _ = _room("b", "bathroom", 2.5, 2.0, [])
    bed, _ = _room("r", "bedroom", 3.0, 3.0, [])
    k = {f.name: f for f in fixtures_for(kitchen)}
    b = {f.name: f for f in fixtures_for(bath)}
    assert fixtures_for(bed) == ()
    assert set(k) == {"counter", "sink"} and set(b) == {"counter", "sink", "shower"}
    # the kitchen counter is a straight wheel asset no longer than the corpus median run or the wall
    assert k["counter"].instance_id in assets and k["counter"].instance_id.startswith("Countertop_I_")
    assert k["counter"].width <= min(data["corpus"]["kitchen"]["fixtures"]["counter"]["length"], 3.0)
    # no kitchen sink asset (every corpus kitchen sink is part of the counter mesh): a zone in the run
    assert data["corpus"]["kitchen"]["fixtures"]["sink"]["empty_asset_id"] == 1.0
    assert k["sink"].zone and k["sink"].support == "counter#0" and k["sink"].width < k["counter"].width
    # the bathroom sink is a basin asset that fits in its vanity; the shower is a zone
    assert b["sink"].instance_id in assets and b["sink"].height < 0.5 and b["sink"].width < b["counter"].width
    assert b["shower"].zone and fixture_instance(b["shower"].instance_id) is not None
    # the corpus's occupation target leaves the fixtures out (G1 counts furniture, fridge, toilet)
    from cpscene.corpus import occupation_stats

    occ = data["occupation"]
    for rt in ("kitchen", "bathroom"):
        assert occ[rt]["corpus_f"] == pytest.approx(occupation_stats()[rt]["mean"], abs=1e-3)
        assert occ[rt]["fixtures"] > occ[rt]["corpus_f"]


def test_a_kitchen_gets_a_counter_on_a_wall_with_its_sink() -> None:
    room, rs = _room("k", "kitchen", 3.0, 3.0, ["Fridge_30"])
    done = _arranged(room, rs)
    by = {q.category: q for q in done.poses}
    assert {"counter", "sink", "fridge"} <= set(by)
    assert _back_gap(room, done, "counter#0") <= rules.WALL_TOLERANCE
    sink, counter = by["sink"], by["counter"]
    assert sink.support == "counter#0" and (sink.x, sink.y) == (counter.x, counter.y)
    assert sink.elevation == pytest.approx(fixture_instance(counter.instance_id).height)  # type: ignore[union-attr]
    assert check_room(room, done) == []
    # the verifier expects the fixtures: a layout without the counter is named
    missing = dataclasses.replace(done, poses=tuple(q for q in done.poses if q.category != "counter"))
    codes = {v.code for v in check_room(room, missing)}
    assert "pose_missing" in codes and "support" in codes
    # and checks them like furniture: the counter moved off its wall is named
    off = dataclasses.replace(done, poses=tuple(dataclasses.replace(q, x=1.5, y=1.5) if q.category == "counter" else q
                                                for q in done.poses))
    assert "not_against_wall" in {v.code for v in check_room(room, off)}


def test_a_bathroom_gets_a_vanity_with_its_sink_and_a_shower() -> None:
    room, rs = _room("b", "bathroom", 2.5, 2.0, ["Toilet_2"])
    done = _arranged(room, rs)
    cats = sorted(q.category for q in done.poses)
    assert cats == ["counter", "shower", "sink", "toilet"]
    for key in ("counter#0", "shower#0", "toilet#0"):
        assert _back_gap(room, done, key) <= rules.WALL_TOLERANCE
    floor = [f for f in footprints(room, done) if f.floor]
    assert {f.key for f in floor} == {"counter#0", "shower#0", "toilet#0"}
    for i, f in enumerate(floor):
        for g in floor[i + 1:]:
            assert f.polygon.intersection(g.polygon).area < 1e-9
    assert check_room(room, done) == []


def test_a_bathroom_as_large_as_the_corpus_tub_rooms_gets_a_bathtub() -> None:
    from cpscene.layout.fixtures import bathtub_min_area

    room, rs = _room("b", "bathroom", 3.6, 2.8, ["Toilet_2"])
    assert room.area >= bathtub_min_area() > 2.5 * 2.0
    assert {f.name for f in fixtures_for(room)} == {"counter", "sink", "bathtub"}
    done = _arranged(room, rs)
    assert sorted(q.category for q in done.poses) == ["bathtub", "counter", "sink", "toilet"]
    assert _back_gap(room, done, "bathtub#0") <= rules.WALL_TOLERANCE
    assert check_room(room, done) == []


def test_a_room_too_small_for_its_fixtures_is_reported_infeasible() -> None:
    # a 1.2 x 1.2 m bathroom: the 0.61 m vanity, the 0.91 m shower and the door's swing zone do not
    # fit together even on the relaxation; the toilet is dropped by the deletion filter, so no cut of
    # the instance stage is made (the fixtures are not the instance stage's choice)
    room, rs = _room("b", "bathroom", 1.2, 1.2, ["Toilet_2"], door_x=0.2)
    a = arrange_room(room, rs, LP)
    assert a.status == "infeasible" and a.core == ()
    assert "fixtures" in a.reason and "shower" in a.reason and "CP-SAT proof" in a.reason


def test_fixtures_are_drawn_and_exported() -> None:
    from cpscene.export.ai2thor import to_ai2thor, validate_ai2thor
    from cpscene.export.glb import glb_json, scene_glb
    from cpscene.export.layout import arrange
    from cpscene.export.plan import plan_svg

    kitchen, krs = _room("k", "kitchen", 3.0, 3.0, ["Fridge_30"])
    bath, brs = _room("b", "bathroom", 2.5, 2.0, ["Toilet_2"])
    bath = dataclasses.replace(bath, polygon=tuple((x + 3.0, y) for x, y in bath.polygon),
                               openings=tuple(dataclasses.replace(o, segment=tuple((x + 3.0, y) for x, y in o.segment))
                                              for o in bath.openings))
    scene = Scene((_arranged(kitchen, krs), _arranged(bath, brs)))
    problem = Problem("fx", (kitchen, bath))
    lay = arrange(problem, scene)
    assert {(it.category, it.fixture) for it in lay["k"].items} >= {("counter", "asset"), ("sink", "zone")}
    assert {(it.category, it.fixture) for it in lay["b"].items} >= {("counter", "asset"), ("sink", "asset"),
                                                                     ("shower", "zone")}
    from cpscene.export.scene_json import load_schema, scene_document
    from cpscene.export.schema_check import validation_errors
    from cpscene.verify import evaluate

    doc = scene_document(problem, scene)
    assert validation_errors(doc, load_schema()) == []
    back = Scene.from_json_dict(doc)  # cpscene verify reads the fixtures back and re-checks them
    assert back.rooms[1].poses == scene.rooms[1].poses
    assert [v for v in evaluate(problem, back).violations if v.code.startswith("layout")] == []
    svg = plan_svg(problem, scene)
    assert b"shower zone" in svg and b"sink zone" in svg
    nodes = {n["name"]: n.get("extras", {}) for n in glb_json(scene_glb(problem, scene))["nodes"]}
    assert nodes["obj:k:counter:0"]["fixture"] == "asset" and nodes["obj:b:shower:0"]["fixture"] == "zone"
    house = parse_house({"name": "fx", "rooms": [
        {"id": "k", "labels": ["kitchen"], "polygon": [list(p) for p in kitchen.polygon]},
        {"id": "b", "labels": ["bathroom"], "polygon": [list(p) for p in bath.polygon]}]})
    out = to_ai2thor(house, scene, problem)
    assert validate_ai2thor(out) == []
    ids = {o["assetId"]: o for o in out["objects"]}
    counters = [o for o in out["objects"] if o["assetId"].startswith("Countertop_I_")]
    assert len(counters) == 2  # a kitchen run and a vanity; the kitchen's sink zone has no asset
    vanity = next(o for o in counters if o["cpscene"]["room_id"] == "b")
    assert [c["assetId"] for c in vanity["children"]] == [next(q.instance_id for q in scene.rooms[1].poses
                                                               if q.category == "sink")]
    assert "Shower_Head_1" in ids and ids["Shower_Head_1"]["cpscene"]["zone"]["instance_id"] == "zone:shower"


def test_the_fixture_ladder_only_shrinks() -> None:
    # every step is a strict reduction: the same or fewer fixtures, none larger than the one before
    # (a shower stall takes a bathtub's place)
    for label, w, h in (("bathroom", 1.05, 4.5), ("bathroom", 3.6, 2.8), ("kitchen", 3.0, 3.0)):
        room, _ = _room("r", label, w, h, [])
        ladder = fixture_ladder(room)
        assert ladder[0] == fixtures_for(room) and len(set(ladder)) == len(ladder) >= 2
        for big, small in zip(ladder, ladder[1:], strict=False):
            size = {"shower" if f.name == "bathtub" else f.name: f.width * f.depth for f in big}
            assert {f.name for f in small} <= set(size)
            assert all(f.width * f.depth <= size[f.name] + 1e-9 for f in small)
    bath, _ = _room("b", "bathroom", 1.05, 4.5, [])
    assert "shower" not in {f.name for f in fixture_ladder(bath)[-1]}  # the last step: a half bath


def test_a_narrow_bathroom_steps_down_to_a_shorter_vanity() -> None:
    # a 1.05 x 4.5 m bathroom (the suite's s03): the rule's 1.22 m vanity fits no 1.05 m end wall and
    # along a long wall its 0.61 m depth and 0.76 m clearance need 1.37 m: proven infeasible; the
    # stage's next fixture set (the 0.61 m vanity at one end, the 0.91 m stall at the other) fits
    from cpscene.solve.arrange import arrange_stage
    from cpscene.solve.result import Result, SolveParams

    room, rs = _room("b", "bathroom", 1.05, 4.5, [], door_x=0.1)
    room = dataclasses.replace(room, openings=(Opening("b-d", "door", ("b",), ((1.05, 2.0), (1.05, 2.8)), swing="b"),))
    a = arrange_room(room, rs, LP)
    assert a.status == "infeasible" and a.core == () and a.proof
    res = Result(status="proven_optimal", scene=Scene((rs,)), certified_lower_bound=0.0)
    out = arrange_stage(Problem("fx", (room,)), res, SolveParams(layout=LP, time_limit_s=30.0, decompose=False))
    got = out.scene.room("b")  # type: ignore[union-attr]
    assert got is not None and got.fixture_step == 1 and got.arrangement == "solved"
    assert out.layout["fixture_steps"][0]["proof"].startswith("room b: the room's fixtures")  # type: ignore[index]
    assert {q.category for q in got.poses} == {"counter", "sink", "shower"}
    assert check_room(room, got) == []
    assert any("fixture step 1" in line for line in out.explanation)
    back = Scene.from_json_dict(Scene((got,)).to_json_dict())  # the step survives the round trip
    assert back.rooms[0].fixture_step == 1


def test_fixture_steps_by_proof_and_when_no_placeable_answer_is_left() -> None:
    # two 1.35 x 3.8 m bathrooms with a required toilet. "b" (a door in its east wall) cannot hold the
    # rule's 1.22 m vanity and the shower, nor the 0.61 m vanity and the shower, with the door's
    # zone: two proven steps, to a half bath. "c" (no door) holds the fixtures, but not with the
    # toilet (a proven core); its instance stage then has no placeable answer (the toilet is
    # required), so it steps down once and holds the 0.61 m vanity, the shower and the toilet
    from cpscene.solve import SolveParams, solve_problem
    from cpscene.verify import evaluate

    b, _ = _room("b", "bathroom", 1.35, 3.8, ["Toilet_2"])
    b = dataclasses.replace(b, openings=(Opening("b-d", "door", ("b",), ((1.35, 0.1), (1.35, 0.9)), swing="b"),))
    c = dataclasses.replace(b, room_id="c", polygon=tuple((x + 5.0, y) for x, y in b.polygon), openings=())
    problem = Problem("steps", (b, c))
    res = solve_problem(problem, SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=10,
                                             layout=LP))
    assert res.layout is not None and res.scene is not None
    steps = [(s["room_id"], s["step"]) for s in res.layout["fixture_steps"]]
    assert steps == [("b", 1), ("b", 2), ("c", 1)]
    why = {(s["room_id"], s["step"]): s["proof"] for s in res.layout["fixture_steps"]}
    assert "fixtures" in why[("b", 1)] and "CP-SAT proof" in why[("b", 2)]
    assert "no placeable answer" in why[("c", 1)]
    assert [c["core"] for c in res.layout["benders_cuts"]] == [[["toilet", ["Toilet_2"], 1]]]
    rb, rc = res.scene.room("b"), res.scene.room("c")
    assert rb is not None and rc is not None
    assert rb.fixture_step == 2 and sorted(q.category for q in rb.poses) == ["counter", "sink", "toilet"]
    assert rc.fixture_step == 1 and sorted(q.category for q in rc.poses) == ["counter", "shower", "sink", "toilet"]
    assert rb.arrangement == rc.arrangement == "solved"
    ev = evaluate(problem, res.scene)
    assert ev.feasible and not [v for v in ev.violations if v.code.startswith("layout")]
