"""The arrangement stage: hand-checkable rooms (one bed rotation, a door ruling out a wall, an
L-shaped room, instances that fit by area but not by shape), the exact checks, the schema."""

from __future__ import annotations

import dataclasses

import pytest

from cpscene.house import Opening, parse_house
from cpscene.layout import rules
from cpscene.layout.check import check_room
from cpscene.layout.params import LayoutParams
from cpscene.layout.spec import build_spec, outside_cells
from cpscene.problem import CategorySlot, InstanceOption, Problem, RoomProblem
from cpscene.scene import Placement, Pose, RoomScene
from cpscene.solve import SolveParams, solve_problem
from cpscene.solve.arrange import arrange_room
from cpscene.synthetic import hsv_colour

LP = LayoutParams(time_limit_s=5.0)


def rect(w: float, h: float) -> tuple[tuple[float, float], ...]:
    return ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h))


def room(polygon: tuple[tuple[float, float], ...], slots: list[tuple[str, str, float, float, float, int, int]],
         openings: tuple[Opening, ...] = (), rid: str = "r") -> RoomProblem:
    """A room whose slots are (category, instance id, width, depth, height, theta_min, theta_max)."""
    from cpscene.geometry import polygon_area

    cats: dict[str, list[InstanceOption]] = {}
    bounds: dict[str, tuple[int, int]] = {}
    for cat, iid, w, d, h, lo, hi in slots:
        cats.setdefault(cat, []).append(InstanceOption(iid, w, d, h, True, ()))
        bounds[cat] = (lo, hi)
    return RoomProblem(rid, ("bedroom",), polygon, polygon_area(polygon), 0.7, 0.1, 1.0,
                       tuple(CategorySlot(c, *bounds[c], tuple(v)) for c, v in cats.items()), {},
                       (hsv_colour(0.1, 0.5, 0.5),), openings=openings)


def scene(r: RoomProblem, chosen: dict[str, tuple[str, int]]) -> RoomScene:
    return RoomScene(r.room_id, "", tuple(Placement(c, t, i) for c, (i, t) in chosen.items()))


BED = ("bed", "BED", 1.4, 2.0, 0.6, 1, 1)


def test_only_one_bed_rotation_fits() -> None:
    # a double bed needs 0.6 m on both long sides (1.4 + 1.2 = 2.6 m across it, 2.0 m along it) and
    # its head on a wall. In a 2.7 x 2.55 m room it cannot lie along x (2.6 > 2.55); a window low in
    # the bottom wall (sill 0.5 m, the bed is 0.6 m tall) keeps it 0.5 m away from that wall, so the
    # head goes on the top wall (2.0 + 0.5 <= 2.55): rotation 0 is the only one
    window = Opening("w", "window", ("r",), ((0.9, 0.0), (1.8, 0.0)), sill=0.5, height=1.2)
    r = room(rect(2.7, 2.55), [BED], (window,))
    rs = scene(r, {"bed": ("BED", 1)})
    a = arrange_room(r, rs, LP)
    assert a.status == "solved", a.reason
    (bed,) = a.poses
    assert bed.rotation == 0 and bed.y + 1.0 == pytest.approx(2.55, abs=rules.WALL_TOLERANCE)
    assert check_room(r, dataclasses.replace(rs, poses=a.poses)) == []
    # in a 2.3 x 2.3 m room no rotation fits even on the relaxation (whose zones shrink by up to
    # two grid cells, 0.1 m): CP-SAT proves it and names the bed
    r3 = room(rect(2.3, 2.3), [BED], (window,))
    a3 = arrange_room(r3, scene(r3, {"bed": ("BED", 1)}), LP)
    assert a3.status == "infeasible" and a3.core == (("bed", ("BED",), 1),)


def test_a_door_rules_out_a_wall() -> None:
    # in a 3 x 3 m room a door in the middle of the bottom wall swings 0.8 m in: the bed's head
    # cannot be on that wall (its footprint would stand in the swing), on every other wall it can
    door = Opening("d", "door", ("r",), ((1.1, 0.0), (1.9, 0.0)), swing="r")
    r = room(rect(3.0, 3.0), [BED], (door,))
    for seed in range(3):
        a = arrange_room(r, scene(r, {"bed": ("BED", 1)}), LP, seed=seed)
        assert a.status == "solved", a.reason
        assert a.poses[0].rotation != 180  # rotation 180 puts the back (head) on the bottom wall
        assert check_room(r, dataclasses.replace(scene(r, {"bed": ("BED", 1)}), poses=a.poses)) == []


def test_l_shaped_room_keeps_the_bed_in_the_wide_arm() -> None:
    # an L: a 3.0 x 2.6 m arm (the bed fits: 2.6 m across, 2.0 m along) and a 1.2 m wide leg
    poly = ((0.0, 0.0), (3.0, 0.0), (3.0, 2.6), (1.2, 2.6), (1.2, 5.0), (0.0, 5.0))
    r = room(poly, [BED, ("side_table", "ST", 0.45, 0.4, 0.55, 1, 1)])
    rs = scene(r, {"bed": ("BED", 1), "side_table": ("ST", 1)})
    a = arrange_room(r, rs, LP)
    assert a.status == "solved", a.reason
    bed = next(q for q in a.poses if q.category == "bed")
    assert bed.y < 2.6  # its centre is in the wide arm
    assert check_room(r, dataclasses.replace(rs, poses=a.poses)) == []


def test_check_names_every_violation() -> None:
    r = room(rect(3.0, 3.0), [BED, ("side_table", "ST", 0.45, 0.4, 0.55, 1, 1)],
             (Opening("d", "door", ("r",), ((0.2, 0.0), (1.0, 0.0)), swing="r"),))
    rs = scene(r, {"bed": ("BED", 1), "side_table": ("ST", 1)})
    bad = dataclasses.replace(rs, poses=(Pose("bed", 0, "BED", 1.5, 1.7, 0), Pose("side_table", 0, "ST", 1.5, 2.85, 0)))
    codes = {v.code for v in check_room(r, bad)}
    # the side table overlaps the bed and leaves the room; the bed stands 0.3 m off the top wall
    assert {"overlap", "outside", "not_against_wall"} <= codes
    missing = dataclasses.replace(rs, poses=(Pose("bed", 0, "BED", 1.5, 2.0, 0),))
    assert "pose_missing" in {v.code for v in check_room(r, missing)}


def test_outside_cells_cover_exactly_the_outside_of_a_rectilinear_room() -> None:
    poly = ((0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (0.5, 0.5), (0.5, 1.0), (0.0, 1.0))
    cells = outside_cells(poly, (0.0, 0.0), 0.25, 4, 4)
    assert sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in cells) == 4  # the missing quarter, 2 x 2 cells
    assert outside_cells(poly, (0.0, 0.0), 0.25, 4, 4, wholly=True) == cells


def test_instances_that_fit_by_area_but_not_by_shape_get_a_benders_cut() -> None:
    # two 1.9 m shelves with 0.5 m in front of each cannot face each other in a 2.0 x 1.1 m room
    # (0.4 + 0.5 + 0.4 > 1.1 and the 1.1 m side walls are too short for them), though their
    # footprints take 69 % of the floor; two 0.9 m shelves stand side by side on one wall. The
    # occupation target (0.7) prefers the big ones, so the layout proves them unplaceable, the cut
    # goes back to the instance stage, and the answer is the best placeable one.
    r = room(rect(2.0, 1.1), [("shelving_unit", "BIG", 1.9, 0.4, 1.0, 2, 2),
                              ("shelving_unit", "SMALL", 0.9, 0.4, 1.0, 2, 2)])
    p = Problem("benders", (r,))
    res = solve_problem(p, SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=10,
                                       layout=LP))
    assert res.layout is not None
    cuts = res.layout["benders_cuts"]
    assert len(cuts) == 1 and cuts[0]["core"] == [["shelving_unit", ["BIG"], 2]]
    assert res.scene is not None and res.scene.rooms[0].placement("shelving_unit").instance_id == "SMALL"
    assert res.scene.rooms[0].arrangement == "solved"
    assert res.evaluation is not None and res.evaluation.feasible
    # without the layout stage the unplaceable answer is the optimum
    plain = solve_problem(p, SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=10,
                                         layout=LayoutParams(enabled=False)))
    assert plain.scene is not None and plain.scene.rooms[0].placement("shelving_unit").instance_id == "BIG"
    assert plain.g_exact is not None and res.g_exact is not None and plain.g_exact < res.g_exact


def test_spec_modes_round_in_opposite_directions() -> None:
    r = room(rect(2.03, 2.51), [BED])
    rs = scene(r, {"bed": ("BED", 1)})
    strict, relaxed = build_spec(r, rs), build_spec(r, rs, mode="relaxed")
    s0, r0 = strict.items[0].shapes[0], relaxed.items[0].shapes[0]
    assert (s0.w, s0.h) == (28, 40) and (r0.w, r0.h) == (28, 40)  # 1.4 and 2.0 m are whole cells
    assert strict.obstacles and not relaxed.obstacles  # the 0.03 / 0.01 m slivers are outside only when strict


def test_doors_and_windows_in_the_schema() -> None:
    data = {"name": "h", "rooms": [
        {"id": "a", "labels": ["bedroom"], "polygon": [[0, 0], [3, 0], [3, 3], [0, 3]]},
        {"id": "b", "labels": ["kitchen"], "polygon": [[3, 0], [6, 0], [6, 3], [3, 3]]}],
        "doors": [{"id": "d1", "rooms": ["a", "b"], "segment": [[3, 1], [3, 1.9]], "swing": "b"}],
        "windows": [{"id": "w1", "room": "a", "segment": [[1, 3], [2, 3]], "sill": 0.8}]}
    h = parse_house(data)
    assert [o.kind for o in h.openings] == ["door", "window"] and h.openings_of("b")[0].swing == "b"
    from cpscene.house import house_to_json_dict

    assert parse_house(house_to_json_dict(h)) == h
    from cpscene.errors import InputError

    bad = {**data, "doors": [{"id": "d1", "rooms": ["a", "b"], "segment": [[2, 1], [2, 1.9]]}]}
    with pytest.raises(InputError, match="does not lie on the boundary of room 'a'") as e:
        parse_house(bad)
    assert e.value.path == "$.doors[0].segment"
    with pytest.raises(InputError) as e:
        parse_house({**data, "windows": [{"id": "w1", "room": "zz", "segment": [[1, 3], [2, 3]]}]})
    assert e.value.path == "$.windows[0].room"


def test_arranged_scene_exports_its_poses() -> None:
    from cpscene.export.layout import arrange
    from cpscene.export.plan import plan_svg
    from cpscene.export.scene_json import load_schema, scene_document
    from cpscene.export.schema_check import validation_errors
    from cpscene.scene import Scene

    door = Opening("d", "door", ("r",), ((1.1, 0.0), (1.9, 0.0)), swing="r")
    r = room(rect(3.0, 3.0), [BED], (door,))
    rs = scene(r, {"bed": ("BED", 1)})
    a = arrange_room(r, rs, LP)
    sc = Scene((dataclasses.replace(rs, poses=a.poses, arrangement=a.arrangement),))
    p = Problem("one", (r,))
    lay = arrange(p, sc)["r"]
    assert lay.arranged and (lay.items[0].x, lay.items[0].y) == (round(a.poses[0].x, 4), round(a.poses[0].y, 4))
    doc = scene_document(p, sc)
    assert doc["arrangement"] == "solved" and doc["rooms"][0]["poses"][0]["rotation"] == a.poses[0].rotation
    assert validation_errors(doc, load_schema()) == []
    assert Scene.from_json_dict(doc).rooms[0].poses == a.poses  # cpscene verify reads them back
    assert b"INDICATIVE" not in plan_svg(p, sc)


def test_doors_by_a_corner_with_overlapping_zones() -> None:
    # the two swing zones overlap in the corner: the model's fixed boxes must be made disjoint
    # (AddNoOverlap2D over overlapping constants would be infeasible before any search)
    from cpscene.layout.spec import disjoint

    assert disjoint([(0, 0, 4, 2), (2, 1, 6, 3)], 8, 4) == [(0, 0, 4, 1), (0, 1, 6, 2), (2, 2, 6, 3)]
    d1 = Opening("a", "door", ("r",), ((2.2, 0.0), (3.0, 0.0)), swing="r")
    d2 = Opening("b", "door", ("r",), ((3.0, 0.3), (3.0, 1.1)), swing="r")
    r = room(rect(3.0, 3.2), [BED], (d1, d2))
    rs = scene(r, {"bed": ("BED", 1)})
    a = arrange_room(r, rs, LP)
    assert a.status == "solved", a.reason
    assert check_room(r, dataclasses.replace(rs, poses=a.poses)) == []


def test_fallback_gives_a_verified_sampled_layout_when_cpsat_gives_none(monkeypatch: pytest.MonkeyPatch) -> None:
    # CP-SAT neither arranges the room nor proves it infeasible (here: made to give up); the stage's
    # fallback is random sampling's layout, checked by the verifier, and the reason stays CP-SAT's
    import cpscene.solve.arrange as arrange
    from cpscene.solve.arrange import RoomArrangement

    door = Opening("d", "door", ("r",), ((1.1, 0.0), (1.9, 0.0)), swing="r")
    r = room(rect(3.0, 3.0), [BED, ("side_table", "ST", 0.45, 0.4, 0.55, 1, 1)], (door,))
    rs = scene(r, {"bed": ("BED", 1), "side_table": ("ST", 1)})
    monkeypatch.setattr(arrange, "_cpsat_room", lambda *a, **k: RoomArrangement("r", "unknown", (), "gave up"))
    a = arrange.arrange_room(r, rs, LP, deterministic=True)
    assert a.status == "sampled" and a.arrangement == "sampled: random sampling; CP-SAT: unknown: gave up"
    assert check_room(r, dataclasses.replace(rs, poses=a.poses)) == []
    from cpscene.scene import is_arranged

    assert is_arranged(a.arrangement) and not is_arranged("unknown: gave up")
    # without the fallback the room keeps CP-SAT's answer
    off = arrange.arrange_room(r, rs, dataclasses.replace(LP, fallback_s=0.0), deterministic=True)
    assert off.status == "unknown" and not off.poses


def test_a_relaxed_proof_cuts_every_instance_that_dominates_in_the_same_orientation() -> None:
    # on the relaxation a bed's sides carry its clearances: a bed at least as wide, as deep and as
    # tall is cut with the proven one; a bed that is only larger turned by 90 degrees is not
    from cpscene.solve.arrange import _dominating

    r = room(rect(3.0, 3.0), [("bed", "B", 1.4, 2.0, 0.6, 1, 1), ("bed", "WIDER", 1.6, 2.1, 0.6, 1, 1),
                              ("bed", "LOW", 1.6, 2.1, 0.4, 1, 1), ("bed", "TURNED", 2.1, 1.5, 0.6, 1, 1)])
    assert _dominating(r, "bed", "B", "relaxed") == ("B", "WIDER")
    assert _dominating(r, "bed", "B", "footprint") == ("B", "TURNED", "WIDER")


def test_room_label_stays_inside_a_narrow_room() -> None:
    from cpscene.export.layout import Item, RoomLayout
    from cpscene.export.plan import CHAR_EM, _room_label

    r = room(rect(2.3, 3.6), [BED])
    bed = Item("r", "bed", 0, "BED", 1.4, 2.0, 0.6, True, (), 0.8, 1.0, False, True)
    lay = RoomLayout("r", (bed,), False, "unknown: no layout within 0.8 s (UNKNOWN); random sampling "
                     "found no valid layout in 1.0 s")
    scale = 0.9
    x, _, text, size = _room_label(r, lay, scale)
    half = max(len(line) for line in text.split("\n")) * CHAR_EM * size / 72 / scale / 2
    assert 0.0 <= x - half and x + half <= 2.3 and "INDICATIVE" in text



def test_twin_rooms_both_get_the_benders_cut() -> None:
    # two identical rooms (the same layout problem, the second moved 5 m east) under the per-room
    # decomposition: the second reuses the first's proof and gets the same cut, so both end with
    # the placeable answer, each solved again by its own instance stage
    a = room(rect(2.0, 1.1), [("shelving_unit", "BIG", 1.9, 0.4, 1.0, 2, 2),
                              ("shelving_unit", "SMALL", 0.9, 0.4, 1.0, 2, 2)])
    b = dataclasses.replace(a, room_id="r2", polygon=tuple((x + 5.0, y) for x, y in a.polygon))
    res = solve_problem(Problem("twins", (a, b)), SolveParams(mode="instances", workers=1, deterministic=True,
                                                              time_limit_s=10, layout=LP))
    assert res.layout is not None and res.scene is not None
    assert sorted(c["room_id"] for c in res.layout["benders_cuts"]) == sorted([a.room_id, "r2"])
    for r in res.scene.rooms:
        assert r.placement("shelving_unit").instance_id == "SMALL" and r.arrangement == "solved"  # type: ignore[union-attr]
    assert res.evaluation is not None and res.evaluation.feasible


def test_the_time_limit_covers_the_layout_stage() -> None:
    # the instance stage gets 1 - time_share of the wall clock when a layout stage follows it, all
    # of it without one, and in deterministic mode (whose limits are per search)
    from cpscene.solve.api import _instance_share

    assert _instance_share(SolveParams(layout=LayoutParams(time_share=0.25)), 20.0) == pytest.approx(15.0)
    assert _instance_share(SolveParams(layout=LayoutParams(enabled=False)), 20.0) == 20.0
    assert _instance_share(SolveParams(deterministic=True, layout=LayoutParams()), 20.0) == 20.0


def test_a_room_without_layout_or_proof_gets_an_unproven_cut(monkeypatch: pytest.MonkeyPatch) -> None:
    # the layout stage finds no layout for two shelves and proves nothing (here: made to give up on
    # two): the answer (two big shelves) is cut all the same, each cut is labelled unproven and
    # names the instances at least as large, the room's answer becomes a single shelf, and the
    # lower bound stays the one from before the cuts (they may have removed placeable answers)
    import cpscene.solve.arrange as arrange

    real = arrange.arrange_room

    def gives_up_on_two(room: RoomProblem, rs: RoomScene, *a: object, **k: object) -> arrange.RoomArrangement:
        if sum(p.theta for p in rs.placements) >= 2:
            return arrange.RoomArrangement(room.room_id, "unknown", (), "gave up")
        return real(room, rs, *a, **k)  # type: ignore[arg-type]

    monkeypatch.setattr(arrange, "arrange_room", gives_up_on_two)
    r = room(rect(3.0, 3.0), [("shelving_unit", "BIG", 1.9, 0.4, 1.0, 1, 2),
                              ("shelving_unit", "SMALL", 0.9, 0.4, 1.0, 1, 2)])
    p = Problem("unproven", (r,))
    params = SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=10, layout=LP)
    plain = solve_problem(p, dataclasses.replace(params, layout=LayoutParams(enabled=False)))
    assert plain.scene is not None and plain.scene.rooms[0].placements[0].theta == 2
    res = solve_problem(p, params)
    assert res.layout is not None
    cuts = res.layout["benders_cuts"]
    assert cuts and cuts[0]["core"] == [["shelving_unit", ["BIG"], 2]]
    assert all(c["proven"] is False and str(c["proof"]).startswith("none:") for c in cuts)
    assert res.scene is not None and res.scene.rooms[0].placements[0].theta == 1
    assert res.scene.rooms[0].arrangement == "solved"
    assert any("unproven" in e for e in res.explanation)
    assert plain.certified_lower_bound is not None and res.certified_lower_bound is not None
    assert res.certified_lower_bound == pytest.approx(plain.certified_lower_bound)
    assert res.g_exact is not None and res.g_exact > res.certified_lower_bound
    # with unproven cuts off the room keeps the display packing and says why
    off = solve_problem(p, dataclasses.replace(params, layout=dataclasses.replace(LP, unproven_cuts=False)))
    assert off.scene is not None and off.scene.rooms[0].arrangement.startswith("unknown")


def test_the_constructive_packing_fills_a_crowded_bedroom() -> None:
    # a 3.5 x 3.5 m bedroom with a door: a double bed (0.6 m free on both long sides), two side
    # tables and a dresser (0.6 m in front); every layout the packing returns passes the verifier
    from cpscene.layout.pack import pack_layout

    door = Opening("d", "door", ("r",), ((1.1, 0.0), (1.9, 0.0)), swing="r")
    r = room(rect(3.5, 3.5), [BED, ("side_table", "ST", 0.45, 0.4, 0.55, 2, 2), ("dresser", "DR", 1.0, 0.5, 0.8, 1, 1)],
             (door,))
    rs = scene(r, {"bed": ("BED", 1), "side_table": ("ST", 2), "dresser": ("DR", 1)})
    got = pack_layout(r, rs, 3600.0, max_attempts=20)
    assert got.valid > 0 and len(got.poses) == 4 and len(got.placement) == 4
    assert check_room(r, dataclasses.replace(rs, poses=got.poses)) == []
    # a 2.3 x 2.3 m room holds no double bed with its clearances: nothing is returned
    small = room(rect(2.3, 2.3), [BED])
    none = pack_layout(small, scene(small, {"bed": ("BED", 1)}), 3600.0, max_attempts=5)
    assert none.poses == () and none.complete == 0
