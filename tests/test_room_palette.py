"""The room palette of G3 (docs/formulation.md, "G3: palette"): off-palette surfaces cost, and
the optimum moves accordingly."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from cpscene.baselines.exhaustive import solve_exhaustive
from cpscene.bench import problem_for_scene
from cpscene.formulation import Formulation
from cpscene.house import load_house
from cpscene.problem import (
    CategorySlot,
    FinishOption,
    InstanceOption,
    Problem,
    RoomProblem,
    part_surfaces,
    surface_reference,
    visible_surface,
)
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.synthetic import hsv_colour
from cpscene.verify import evaluate, nearest_target_distance

ROOT = Path(__file__).resolve().parents[1] / "instances"


def _recolour_floor_objects(problem: Problem, scene: Scene) -> Scene:
    """Every part of every floor-standing object in the finish of its class farthest from the
    room's target palette."""
    rooms = []
    for rs in scene.rooms:
        room = problem.room(rs.room_id)
        inst_of = {i.id: i for s in room.categories for i in s.instances}
        far = {k: max(fs, key=lambda f: nearest_target_distance(room.target_palette, f.colour, problem.formulation))
               for k, fs in room.finishes.items() if fs}
        places = []
        for p in rs.placements:
            if p.theta > 0 and p.instance_id is not None and inst_of[p.instance_id].floor:
                p = dataclasses.replace(p, finishes={k: far[k].name for k in p.finishes})
            places.append(p)
        rooms.append(dataclasses.replace(rs, placements=tuple(places)))
    return Scene(tuple(rooms))


@pytest.mark.parametrize("name", ["s01", "s03", "m01"])
def test_off_palette_floor_objects_raise_g3(name: str) -> None:
    family = name.rstrip("0123456789")
    house = load_house(ROOT / family / f"{name}.json")
    scene = Scene.from_json_dict(json.loads((ROOT / "solutions" / f"{name}.scene.json").read_text()))
    problem = problem_for_scene(house, scene)
    before = evaluate(problem, scene)
    recoloured = _recolour_floor_objects(problem, scene)
    after = evaluate(problem, recoloured)
    assert before.feasible and after.feasible
    assert recoloured.to_json_dict() != scene.to_json_dict()
    assert after.terms["G3"] > before.terms["G3"] + 1e-6
    changed = [rid for rid in before.rooms if before.rooms[rid].used_finishes != after.rooms[rid].used_finishes]
    assert changed
    for rid in changed:
        assert after.rooms[rid].palette_fidelity > before.rooms[rid].palette_fidelity


def _sofa_problem(form: Formulation) -> Problem:
    """A lamp (grey metal only) and a plant (green only) already cover the target palette
    (grey, green); the sofa (theta exactly 1) comes in red (listed first) or grey. The
    set-coverage G3 alone (fidelity 0) cannot tell the two sofas apart."""
    grey, green, red = hsv_colour(0.0, 0.0, 0.5), hsv_colour(0.33, 0.8, 0.5), hsv_colour(0.0, 0.9, 0.6)
    room = RoomProblem(
        room_id="r", labels=("living_room",), polygon=((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)),
        area=16.0, delta=0.15, sigma=0.1, ceiling=0.6,
        categories=(
            CategorySlot("lamp", 1, 1, (InstanceOption("lamp", 0.4, 0.4, 1.5, True, ("metal",)),)),
            CategorySlot("plant", 1, 1, (InstanceOption("plant", 0.4, 0.4, 0.8, True, ("organic",)),)),
            CategorySlot("sofa", 1, 1, (InstanceOption("sofa", 2.0, 1.0, 0.8, True, ("fabric",)),)),
        ),
        finishes={
            "metal": (FinishOption("metal_grey", "metal", "medium", grey),),
            "organic": (FinishOption("leaf_green", "organic", "medium", green),),
            "fabric": (FinishOption("fabric_red", "fabric", "medium", red),
                       FinishOption("fabric_grey", "fabric", "medium", grey)),
        },
        target_palette=(grey, green),
    )
    return Problem("sofa", (room,), form)


def _with_sofa(fabric: str) -> Scene:
    return Scene((RoomScene("r", "", (Placement("lamp", 1, "lamp", {"metal": "metal_grey"}),
                                      Placement("plant", 1, "plant", {"organic": "leaf_green"}),
                                      Placement("sofa", 1, "sofa", {"fabric": fabric}))),))


def test_the_optimum_moves_to_the_on_palette_finish() -> None:
    coverage_only = Formulation().replace(**{"g3.fidelity": 0.0})
    p0, p1 = _sofa_problem(coverage_only), _sofa_problem(Formulation())
    red, grey = _with_sofa("fabric_red"), _with_sofa("fabric_grey")
    # the old G3: adding an off-palette red sofa costs nothing (the first finding)
    assert evaluate(p0, red).g == pytest.approx(evaluate(p0, grey).g, abs=1e-15)
    scene0, _ = solve_exhaustive(p0)
    assert scene0.rooms[0].placement("sofa").finishes == {"fabric": "fabric_red"}  # type: ignore[union-attr]
    # the room palette: the red sofa's 6.8 m2 at its distance to the nearest target cost
    ev_red = evaluate(p1, red)
    area = visible_surface(2.0, 1.0, 0.8, True)
    m = nearest_target_distance(p1.rooms[0].target_palette, hsv_colour(0.0, 0.9, 0.6), p1.formulation)
    # A_ref = 5.8 * 0.15 * 16 (the footprint estimate) + 2.56 + 1.44 + 6.8 (the required lamp, plant
    # and sofa: 0.16 + 2 * 0.8 * 1.5, 0.16 + 2 * 0.8 * 0.8, 2 + 2 * 3 * 0.8) = 13.92 + 10.8 = 24.72
    assert surface_reference(p1.rooms[0]) == pytest.approx(24.72, rel=1e-12)
    assert ev_red.rooms["r"].palette_fidelity == pytest.approx(2 * area * m / 24.72, rel=1e-12)
    assert evaluate(p1, grey).g < ev_red.g - 1e-6
    scene1, _ = solve_exhaustive(p1)
    assert scene1.rooms[0].placement("sofa").finishes == {"fabric": "fabric_grey"}  # type: ignore[union-attr]


def test_part_surfaces_share_the_box_over_part_slots() -> None:
    # a table 1.0 x 0.5 x 0.4: top 0.5 + sides 2 * 1.5 * 0.4 = 1.7 m2; slots wood, metal, wood
    assert visible_surface(1.0, 0.5, 0.4, True) == pytest.approx(1.7)
    assert part_surfaces(1.0, 0.5, 0.4, True, ("wood", "metal", "wood")) == pytest.approx((1.7 * 2 / 3, 1.7 / 3))
    # a painting 1.0 wide, 0.05 deep, 0.7 high shows its front: 0.7 m2
    assert visible_surface(1.0, 0.05, 0.7, False) == pytest.approx(0.7)
    inst = InstanceOption("t", 1.0, 0.5, 0.4, True, ("wood", "metal"), part_surfaces(1.0, 0.5, 0.4, True, ("wood", "metal", "wood")))
    assert inst.class_surfaces() == pytest.approx({"wood": 1.7 * 2 / 3, "metal": 1.7 / 3})
