"""The AI2-THOR / ProcTHOR export: conventions, a hand-built scene, the validation, the example houses
and generated AI2-THOR houses with doors (round trip, re-solve), and ``cpscene solve --export ai2thor``."""

from __future__ import annotations

import copy
import json
import sys
from functools import cache
from pathlib import Path
from typing import Any

import pytest

from cpscene.catalog import load_catalog
from cpscene.export.ai2thor import (
    ai2thor_json,
    check_export,
    choose_materials,
    footprint,
    house_structure,
    room_type,
    thor_data,
    thor_yaw,
    to_ai2thor,
    validate_ai2thor,
)
from cpscene.export.layout import indicative_poses
from cpscene.house import House, load_house, parse_house
from cpscene.scene import Placement, Pose, RoomScene, Scene
from cpscene.solve import SolveParams, solve
from cpscene.vocab import FIXTURES

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "instances" / "examples").glob("*.json"))
sys.path.insert(0, str(ROOT / "instances"))
import thor_houses  # noqa: E402

QUICK = SolveParams(time_limit_s=1.0, workers=1, rel_gap=1.0)


# ----------------------------------------------------------------------------- conventions
def test_yaw_follows_the_front_axis_measured_in_the_ithor_scenes() -> None:
    # a cpscene pose faces -y (THOR -z) at rotation 0 and turns counter-clockwise; a THOR yaw turns
    # local +z towards +x. Sofas face local +z, beds have their headboard there.
    assert [thor_yaw("sofa", r) for r in (0, 90, 180, 270)] == [180, 90, 0, 270]
    assert [thor_yaw("bed", r) for r in (0, 90, 180, 270)] == [0, 270, 180, 90]
    front = thor_data()["front"]
    assert front["bed"]["front_to_wall"] > 2 * front["bed"]["back_to_wall"]
    assert front["sofa"]["back_to_wall"] > 0 and front["sofa"]["front_to_wall"] == 0


def test_footprint_width_runs_along_x_at_yaw_0_and_along_z_at_90() -> None:
    def extents(yaw: float) -> tuple[float, float]:
        pts = footprint(1.0, 2.0, 2.0, 1.0, yaw)
        xs, zs = [p[0] for p in pts], [p[1] for p in pts]
        return round(max(xs) - min(xs), 9), round(max(zs) - min(zs), 9)

    assert extents(0) == (2.0, 1.0)
    assert extents(180) == (2.0, 1.0)
    assert extents(90) == (1.0, 2.0)


def test_room_types_read_back_as_the_same_labels() -> None:
    assert room_type(("living_room",)) == "LivingRoom"
    assert room_type(("kitchen", "dining_room")) == "Kitchen DiningRoom"
    from cpscene.house import _Ctx, _thor_room_type

    for labels in (("study", "bedroom"), ("living_room", "dining_room"), ("bathroom",)):
        assert _thor_room_type(room_type(labels), "$", _Ctx("t")) == labels


def test_materials_follow_the_palette() -> None:
    from cpscene.style import make_colour

    dark_wood = make_colour((0.25, 0.15, 0.08))
    cream = make_colour((0.95, 0.9, 0.8))
    m = choose_materials((dark_wood, cream))
    floors = {f["name"]: f["finish"] for f in thor_data()["floor_materials"]}
    assert "dark" in floors[m.floor["name"]] or "walnut" in floors[m.floor["name"]]
    assert m.wall["name"] == "PureWhite"
    wall = m.wall["color"]
    assert min(wall["r"], wall["g"], wall["b"]) > 0.6  # a light wall for a light palette colour
    assert choose_materials(()).wall == {"name": "PureWhite"}


# ----------------------------------------------------------------------------- a hand-built scene
def _bedroom() -> tuple[House, Scene]:
    house = parse_house({"name": "hand", "rooms": [
        {"id": "bed", "labels": ["bedroom"], "polygon": [[0, 0], [4, 0], [4, 3.5], [0, 3.5]]},
        {"id": "bath", "labels": ["bathroom"], "polygon": [[4, 0], [6, 0], [6, 3.5], [4, 3.5]]},
    ]})
    cat = load_catalog()
    bed, stand, tv = cat.get("Bed_1"), cat.get("TV_Stand_201_1"), cat.get("RoboTHOR_television_props_america_1_v")
    placements = (
        # a fine category, as the solver writes it: the yaw rule is the coarse category's (bed)
        Placement("bed_double", 1, bed.id, {"wood": "wood_cream", "fabric": "fabric_red"}),
        Placement("tv_stand", 1, stand.id, {"glass": "glass_clear", "wood": "wood_dark_walnut"}),
        Placement("television", 1, tv.id, {"plastic": "plastic_black"}),
    )
    poses = (
        # bed against the north wall, foot (front) to the south: rotation 0
        Pose("bed_double", 0, bed.id, 2.0, 3.5 - bed.depth / 2, 0),
        # stand against the south wall facing north: rotation 180
        Pose("tv_stand", 0, stand.id, 2.0, stand.depth / 2, 180),
        Pose("television", 0, tv.id, 2.0, stand.depth / 2, 180, "tv_stand#0", stand.height),
    )
    scene = Scene((RoomScene("bed", "bedroom.0", placements, poses, "solved"), RoomScene("bath", "bathroom.0", ())))
    return house, scene


def test_hand_built_scene_exports_as_procthor_writes_houses() -> None:
    house, scene = _bedroom()
    data, problems = check_export(house, scene)
    assert problems == []
    cat = load_catalog()
    objs = {o["assetId"]: o for o in data["objects"]}
    assert set(objs) == {"Bed_1", "TV_Stand_201_1"}  # the television is the stand's child
    bed = objs["Bed_1"]
    assert bed["id"] == "bed|0" and bed["rotation"] == {"x": 0, "y": 0, "z": 0}  # headboard (local +z) north
    assert bed["position"] == pytest.approx({"x": 2.0, "y": cat.get("Bed_1").height / 2, "z": 3.5 - 2.0747 / 2})
    assert bed["kinematic"] is True
    assert "material" not in bed  # two part classes: no whole-object tint
    stand = objs["TV_Stand_201_1"]
    assert stand["rotation"]["y"] == 0  # front (local +z) north, towards the bed
    (tv,) = stand["children"]
    assert tv["id"] == f"{stand['id']}|0"
    assert tv["position"]["y"] == pytest.approx(0.7157 + 0.5206 / 2)
    assert tv["material"] == {"color": pytest.approx({k: v for k, v in zip("rgb", _rgb("plastic_black"), strict=True)})}
    thor_mats = {m["class"]: m for m in bed["cpscene"]["thor_materials"]}
    assert thor_mats["wood"]["material"] == thor_mats["wood"]["default"]  # the asset's own finish
    from cpscene.finishes import load_finishes

    mapped = load_finishes().for_material(thor_mats["fabric"]["material"])
    assert mapped is not None and mapped.finish == "fabric_red"  # a THOR material of the chosen finish
    # structure: a door between the two rooms on their shared wall, ids as ProcTHOR writes them
    interior = [d for d in data["doors"] if d["room0"] != d["room1"]]
    assert [(d["wall0"], d["wall1"]) for d in interior] == [("wall|bed|4.00|0.00|4.00|3.50", "wall|bath|4.00|0.00|4.00|3.50")]
    walls = {w["id"] for w in data["walls"]}
    assert {"wall|exterior|0.00|0.00|4.00|0.00", "wall|bed|0.00|0.00|4.00|0.00"} <= walls
    assert data["metadata"]["schema"] == "1.0.0"
    json.loads(ai2thor_json(house, scene))  # serialisable


def _rgb(finish: str) -> tuple[float, float, float]:
    from cpscene.finishes import load_finishes

    r, g, b = load_finishes().get(finish).colour.rgb
    return round(r, 6), round(g, 6), round(b, 6)


def test_floor_polygons_and_walls_wind_clockwise_like_procthor() -> None:
    house, _ = _bedroom()
    data = house_structure(house)
    for room in data["rooms"]:
        pts = [(p["x"], p["z"]) for p in room["floorPolygon"]]
        signed = sum(x0 * z1 - x1 * z0 for (x0, z0), (x1, z1) in zip(pts, pts[1:] + pts[:1], strict=True))
        assert signed < 0  # ProcTHOR's get_xz_poly_map keeps loops with a negative edge sum
    ext = [w for w in data["walls"] if w["roomId"] == "exterior"]
    assert len(ext) == 6  # 3 outer edges per room
    for w in ext:  # an exterior wall is its room wall's polygon reversed
        twin = next(v for v in data["walls"] if v["id"] == "wall|" + ("bed" if w["polygon"][3]["x"] <= 4 and w["polygon"][2]["x"] <= 4 else "bath") + w["id"][len("wall|exterior"):])
        assert w["polygon"] == list(reversed(twin["polygon"]))


def test_an_input_agent_standing_in_new_furniture_is_moved_to_free_floor() -> None:
    from shapely.geometry import Point, Polygon

    native, scene = _bedroom()
    data = house_structure(native)
    bed = next(q for q in scene.rooms[0].poses if q.category == "bed_double")
    data["metadata"]["agent"]["position"] = {"x": bed.x, "y": 0.95, "z": bed.y}  # where the bed will stand
    house = parse_house(copy.deepcopy(data))
    out = to_ai2thor(house, scene)
    assert out["metadata"]["cpscene"]["agent_moved_from"] == {"x": bed.x, "y": 0.95, "z": bed.y}
    pos = out["metadata"]["agent"]["position"]
    cat = load_catalog()
    for o in out["objects"]:
        inst = cat.get(o["assetId"])
        fp = Polygon(footprint(o["position"]["x"], o["position"]["z"], inst.width, inst.depth, o["rotation"]["y"]))
        assert not fp.contains(Point(pos["x"], pos["z"]))
    assert Polygon(native.room("bed").polygon).contains(Point(pos["x"], pos["z"]))  # still in its room


# ----------------------------------------------------------------------------- validation
def test_validation_names_every_fault() -> None:
    house, scene = _bedroom()
    good = to_ai2thor(house, scene)
    assert validate_ai2thor(good) == []

    bad = copy.deepcopy(good)
    bed, stand = bad["objects"]
    stand["position"]["z"] = bed["position"]["z"]  # onto the bed
    assert any("overlaps" in p for p in validate_ai2thor(bad))

    bad = copy.deepcopy(good)
    bad["objects"][0]["rotation"]["y"] = 90  # the 2.07 m bed turned across a 1.5 m gap to the wall
    bad["objects"][0]["position"]["x"] = 0.5
    assert any("not inside room 'bed'" in p for p in validate_ai2thor(bad))

    bad = copy.deepcopy(good)
    bad["objects"][1]["children"][0]["position"]["y"] += 0.2  # a floating television
    assert any("is not on its parent" in p for p in validate_ai2thor(bad))

    bad = copy.deepcopy(good)
    bad["objects"][1]["children"][0]["position"]["x"] += 2.0  # beside its stand
    assert any("centre is not over its parent" in p for p in validate_ai2thor(bad))

    bad = copy.deepcopy(good)
    bad["objects"][0]["assetId"] = "Bed_999"
    assert any("not in the packaged catalog" in p for p in validate_ai2thor(bad))

    bad = copy.deepcopy(good)
    bad["objects"][1]["id"] = bad["objects"][0]["id"]
    assert any("used twice" in p for p in validate_ai2thor(bad))


# ----------------------------------------------------------------------------- solved houses
@cache
def _solved(path: str) -> tuple[House, Any]:
    house = load_house(path)
    return house, solve(house, style=house.style or "sample:coffee", params=QUICK)


@cache
def _solved_thor(seed: int) -> tuple[dict[str, Any], House, Any]:
    data = thor_houses.thor_house(seed)
    house = parse_house(copy.deepcopy(data))
    return data, house, solve(house, style="sample:coffee", params=QUICK)


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_house_exports_validates_and_round_trips(path: Path) -> None:
    house, result = _solved(str(path))
    data, problems = check_export(house, result)
    assert problems == []
    catalog_ids = {i.id for i in load_catalog()}
    assert all(o["assetId"] in catalog_ids for o in data["objects"])
    assert len(data["rooms"]) == len(house.rooms)
    if len(house.rooms) > 1:
        assert any(d["room0"] != d["room1"] for d in data["doors"])
    # every television of a room with a TV stand stands on it
    for rs in indicative_poses(result.problem, result.scene).rooms:
        for q in rs.poses:
            if q.category == "television" and any(p.category == "tv_stand" for p in rs.poses):
                assert q.support == "tv_stand#0" or rs.arrangement != "indicative"


@pytest.mark.parametrize("seed", [thor_houses.BASE + k for k in (0, 3, 6)])
def test_generated_ai2thor_houses_keep_their_input_and_round_trip(seed: int) -> None:
    data, house, result = _solved_thor(seed)
    assert any(d["room0"] != d["room1"] for d in data["doors"])  # interior doors
    out, problems = check_export(house, result)
    assert problems == []
    # everything of the input is kept; objects filled, metadata extended
    for key in data:
        if key not in ("objects", "metadata"):
            assert out[key] == data[key], key
    meta = {k: v for k, v in out["metadata"].items() if k != "cpscene"}
    moved = out["metadata"]["cpscene"].get("agent_moved_from")
    if moved is not None:  # the input's start stood in furniture: moved to free floor, the old one recorded
        assert moved == data["metadata"]["agent"]["position"] != meta["agent"]["position"]
        meta["agent"] = {**meta["agent"], "position": moved}
    assert meta == data["metadata"]
    assert out["objects"]


def test_the_procthor_sample_house_is_kept_and_furnished() -> None:
    src = json.loads((ROOT / "tests" / "data" / "procthor_house.json").read_text(encoding="utf-8"))
    house, result = _solved(str(ROOT / "tests" / "data" / "procthor_house.json"))
    out, problems = check_export(house, result)
    assert problems == []
    for key in ("rooms", "walls", "doors", "windows", "proceduralParameters"):
        assert out[key] == src[key], key
    assert {k: v for k, v in out["metadata"].items() if k not in ("cpscene", "agent")} == src["metadata"]
    assert out["metadata"]["cpscene"]["input_objects"] == src["objects"]
    assert {o["id"].split("|")[0] for o in out["objects"]} <= {"2", "3", "4"}  # ProcTHOR's <room number>|<k>


def test_an_input_with_objects_and_unknown_keys_keeps_them() -> None:
    data, house, result = _solved_thor(thor_houses.BASE)
    mine = copy.deepcopy(data)
    mine["objects"] = [{"id": "2|0", "assetId": "Bed_1", "position": {"x": 1, "y": 0.5, "z": 1},
                        "rotation": {"x": 0, "y": 0, "z": 0}, "kinematic": True}]
    mine["someTool"] = {"keep": [1, 2]}
    mine["rooms"][0]["layer"] = "Procedural0"
    house2 = parse_house(copy.deepcopy(mine))
    assert house2 == house  # the raw input is not part of equality
    out = to_ai2thor(house2, result)
    assert out["someTool"] == {"keep": [1, 2]} and out["rooms"][0]["layer"] == "Procedural0"
    assert out["metadata"]["cpscene"]["input_objects"] == mine["objects"]
    assert mine["objects"][0] not in out["objects"]


def test_the_read_back_house_solves_again() -> None:
    _, house, result = _solved_thor(thor_houses.BASE + 3)
    back = parse_house(to_ai2thor(house, result))
    again = solve(back, style="sample:coffee", params=QUICK)
    assert again.scene is not None and again.status in ("proven_optimal", "optimal_within_gap", "feasible")
    assert [r.room_id for r in again.scene.rooms] == [r.id for r in house.rooms]


def test_generated_houses_are_deterministic_and_connected() -> None:
    for seed in range(thor_houses.BASE, thor_houses.BASE + 20):
        a = thor_houses.thor_house(seed)
        assert a == thor_houses.thor_house(seed)
        interior = [d for d in a["doors"] if d["room0"] != d["room1"]]
        assert len(interior) == len(a["rooms"]) - 1  # a spanning tree: every room reachable


# ----------------------------------------------------------------------------- CLI
def test_cli_solve_export_ai2thor(tmp_path: Path) -> None:
    from cpscene.cli import main

    src = tmp_path / "thor.json"
    src.write_text(json.dumps(thor_houses.thor_house(thor_houses.BASE + 4)), encoding="utf-8")
    out = tmp_path / "out"
    code = main(["solve", str(src), "--style", "sample:coffee", "-t", "2", "-w", "1", "--export", "ai2thor",
                 "-o", str(out)])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["house.json", "plan.png", "plan.svg", "scene.glb", "scene.json"]
    data = json.loads((out / "house.json").read_text(encoding="utf-8"))
    assert validate_ai2thor(data) == []
    scene = json.loads((out / "scene.json").read_text(encoding="utf-8"))
    copies = sum(p["theta"] for r in scene["rooms"] for p in r["placements"] if p["instance_id"])
    # plus the fixtures with an asset (counters, bathroom sinks) and a ShowerHead per shower zone
    fixtures = sum(1 for r in scene["rooms"] for q in r.get("poses", []) if q["category"] in FIXTURES
                   and (not q["instance_id"].startswith("zone:") or q["category"] == "shower"))
    assert sum(1 + len(o.get("children", [])) for o in data["objects"]) == copies + fixtures
