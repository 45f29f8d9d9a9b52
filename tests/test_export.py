"""Exporters (scene.json, plan.svg/png, scene.glb) on small synthetic problems."""

from __future__ import annotations

import copy
import dataclasses
import json
import struct
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cpscene.baselines.exhaustive import solve_exhaustive
from cpscene.errors import InputError
from cpscene.export import (
    OUTPUT_FILES,
    check_output_dir,
    plan_png,
    plan_svg,
    scene_glb,
    scene_json,
    write_outputs,
)
from cpscene.export.glb import (
    FLOOR_THICKNESS,
    build_scene,
    floor_mesh,
    glb_json,
    load_glb,
    srgb_to_linear,
)
from cpscene.export.layout import arrange
from cpscene.export.scene_json import load_schema, scene_document
from cpscene.export.schema_check import validation_errors
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.synthetic import random_problem
from cpscene.verify import evaluate


def side_by_side(problem: Problem) -> Problem:
    """Shift the synthetic rooms (all at the origin) so that they lie side by side."""
    rooms, x0 = [], 0.0
    for r in problem.rooms:
        w = max(x for x, _ in r.polygon)
        rooms.append(dataclasses.replace(r, polygon=tuple((x + x0, y) for x, y in r.polygon)))
        x0 += w
    return dataclasses.replace(problem, rooms=tuple(rooms))


@lru_cache(maxsize=8)
def solved(seed: int = 1) -> tuple[Problem, Scene, dict]:
    p = side_by_side(random_problem(seed, n_rooms=2, n_categories=3, n_instances=2, n_finishes=2))
    scene, ev = solve_exhaustive(p)
    result = {
        "status": "proven_optimal",
        "g_exact": ev.g,
        "certified_lower_bound": ev.g - 1e-6,
        "gap_abs": 1e-6,
        "gap_rel": 1e-6,
        "time_s": 0.5,
        "scene": scene.to_json_dict(),
        "mode": "instances",
    }
    return p, scene, result


def copies(scene: Scene) -> int:
    return sum(pl.theta for r in scene.rooms for pl in r.placements if pl.instance_id)


# ----------------------------------------------------------------------------- scene.json
def test_scene_json_validates_against_its_schema() -> None:
    p, scene, result = solved()
    doc = scene_document(p, result, params={"time_limit_s": 5.0})
    schema = load_schema()
    assert validation_errors(doc, schema) == []
    assert doc["schema_version"] == "1.0" and doc["$schema"] == schema["$id"]
    # json-serialisable without NaN/Infinity
    json.loads(json.dumps(doc, allow_nan=False))


def test_scene_json_records_where_each_target_palette_came_from() -> None:
    p, _, result = solved()
    hybrid = {"kind": "hybrid", "of": [
        {"kind": "template", "template": "corpus:FloorPlan201", "template_room": "FloorPlan301",
         "room_type": "bedroom", "library": "corpus"},
        {"kind": "image", "image": "sample:coffee", "room_type": "living_room"}]}
    rooms = (dataclasses.replace(p.rooms[0], palette_source=hybrid), *p.rooms[1:])
    doc = scene_document(dataclasses.replace(p, rooms=rooms), result)
    assert doc["rooms"][0]["target_source"] == hybrid
    assert doc["rooms"][1]["target_source"] == {}
    assert validation_errors(doc, load_schema()) == []
    bad = copy.deepcopy(doc)
    bad["rooms"][0]["target_source"]["kind"] = "guess"
    assert validation_errors(bad, load_schema())


def test_scene_json_agrees_with_jsonschema_when_installed() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    p, _, result = solved()
    doc = scene_document(p, result)
    schema = load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator(schema).validate(doc)
    bad = copy.deepcopy(doc)
    bad["rooms"][0]["placements"][0]["theta"] = -1
    assert list(jsonschema.Draft202012Validator(schema).iter_errors(bad))
    assert validation_errors(bad, schema)


def test_schema_violations_name_their_json_path() -> None:
    p, _, result = solved()
    doc = scene_document(p, result)
    schema = load_schema()
    bad = copy.deepcopy(doc)
    del bad["house"]["g"]
    bad["rooms"][1]["target_palette"][0]["hex"] = "red"
    bad["rooms"][0]["placements"][0]["theta"] = "two"
    errs = validation_errors(bad, schema)
    assert any(e.startswith("$.house:") and "'g'" in e for e in errs)
    assert any(e.startswith("$.rooms[1].target_palette[0].hex:") for e in errs)
    assert any(e.startswith("$.rooms[0].placements[0].theta:") for e in errs)


def test_scene_json_content_matches_the_verifier() -> None:
    p, scene, result = solved()
    doc = scene_document(p, result)
    ev = evaluate(p, scene)
    assert doc["house"]["g"] == pytest.approx(ev.g)
    assert doc["house"]["certified_lower_bound"] == pytest.approx(result["certified_lower_bound"])
    assert doc["house"]["status"] == "proven_optimal"
    # the rooms are RoomScene JSON: the file re-scores to the same G
    again = Scene.from_json_dict(doc)
    assert evaluate(p, again).g == pytest.approx(ev.g)
    for room, rd in zip(p.rooms, doc["rooms"], strict=True):
        re_ = ev.rooms[room.room_id]
        assert rd["objective"]["g1"] == pytest.approx(re_.g1)
        assert [c["finish"] for c in rd["achieved_palette"]] == list(re_.used_finishes)
        assert len(rd["target_palette"]) == len(room.target_palette)
        for pl in rd["placements"]:
            if pl["theta"] > 0:
                assert len(pl["copies"]) == pl["theta"]
                assert {part["class"] for part in pl["parts"]} == set(pl["finishes"])
                assert all(part["hex"].startswith("#") for part in pl["parts"])


def test_a_bare_scene_exports_with_status_given() -> None:
    p, scene, _ = solved()
    doc = scene_document(p, scene)
    assert doc["house"]["status"] == "given" and doc["house"]["certified_lower_bound"] is None
    assert validation_errors(doc, load_schema()) == []


def test_a_result_without_scene_is_refused() -> None:
    p, _, _ = solved()
    with pytest.raises(InputError, match="no scene"):
        scene_document(p, {"status": "unknown", "scene": None})


# ----------------------------------------------------------------------------- layout
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(min_value=0, max_value=10_000))
def test_layout_is_inside_the_room_without_overlaps(seed: int) -> None:
    from shapely.geometry import Polygon, box

    p = random_problem(seed, n_rooms=1, n_categories=4, n_instances=2, n_finishes=2, with_groups=False)
    room = p.rooms[0]
    # the answer with every slot at theta_max and its first instance (not necessarily feasible)
    from cpscene.scene import Placement, RoomScene

    placements = []
    for s in room.categories:
        inst = s.instances[0]
        placements.append(Placement(s.category, s.theta_max, inst.id, {k: room.finishes[k][0].name for k in inst.classes}))
    scene = Scene((RoomScene(room.room_id, room.list_id, tuple(placements)),))
    layout = arrange(p, scene)[room.room_id]
    assert len(layout.items) == sum(s.theta_max for s in room.categories)
    poly = Polygon(room.polygon)
    rects = []
    for it in layout.items:
        ex, ey = it.extent
        r = box(it.x - ex / 2, it.y - ey / 2, it.x + ex / 2, it.y + ey / 2)
        if it.fits:
            assert poly.buffer(1e-6).contains(r)
            rects.append(r)
    for i in range(len(rects)):
        for j in range(i):
            assert rects[i].intersection(rects[j]).area < 1e-9
    assert arrange(p, scene)[room.room_id] == layout  # deterministic


def test_hang_on_wall_puts_the_back_on_the_nearest_wall_and_faces_into_the_room() -> None:
    from cpscene.export.layout import WALL_GAP, hang_on_wall

    sq = ((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0))
    off = 0.05 / 2 + WALL_GAP
    # the pose's front faces -y at rotation 0 and turns counter-clockwise
    assert hang_on_wall(sq, 2.0, 0.5, 1.0, 0.05) == (2.0, pytest.approx(off), 180)  # south wall, faces north
    assert hang_on_wall(sq, 3.8, 1.5, 1.0, 0.05) == (pytest.approx(4 - off), 1.5, 270)  # east wall, faces west
    assert hang_on_wall(sq, 0.2, 1.5, 1.0, 0.05) == (pytest.approx(off), 1.5, 90)
    assert hang_on_wall(sq, 2.0, 2.9, 1.0, 0.05) == (2.0, pytest.approx(3 - off), 0)
    assert hang_on_wall(sq, 3.9, 0.1, 1.0, 0.05)[0] == pytest.approx(3.5)  # kept on its wall (width 1 m)
    assert hang_on_wall(sq, 1.0, 1.0, 5.0, 0.05) is None  # no wall is long enough
    tri = ((0.0, 0.0), (4.0, 0.0), (0.0, 3.0))
    assert hang_on_wall(tri, 2.0, 1.4, 1.0, 0.05)[2] in (90, 180)  # the oblique edge is skipped


def test_back_to_wall_turns_a_copy_whose_front_faces_the_nearer_wall() -> None:
    from cpscene.export.layout import Item, back_to_wall

    room = ((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0))

    def item(x: float, y: float, rotated: bool) -> Item:
        return Item("r", "sofa", 0, "s", 2.0, 0.8, 0.8, True, (), x, y, rotated, True)

    assert back_to_wall(room, item(2.0, 0.45, False), 0) == 180  # against the south wall: face north
    assert back_to_wall(room, item(2.0, 2.55, False), 0) == 0  # against the north wall: face south
    assert back_to_wall(room, item(0.45, 1.5, True), 90) == 90  # against the west wall: face east
    assert back_to_wall(room, item(3.55, 1.5, True), 90) == 270  # against the east wall: face west
    assert back_to_wall(room, item(2.0, 1.5, False), 0) == 0  # in the middle: as packed
    assert back_to_wall(room, item(3.55, 1.05, True), 90) == 270  # in the south-east corner: the east wall
    # is behind it, the south wall beside it


@pytest.mark.parametrize("seed", [3, 4, 6])  # answers with televisions (on a dresser, hung) and wall art
def test_indicative_poses_give_every_copy_a_pose_and_keep_solved_rooms(seed: int) -> None:
    from shapely.geometry import Point, Polygon

    from cpscene.export.layout import ARRANGEMENT_INDICATIVE, indicative_poses
    from cpscene.scene import Pose, RoomScene

    p, scene, _ = solved(seed)
    off_floor = 0
    posed = indicative_poses(p, scene)
    layouts = arrange(p, scene)
    for rs, room in zip(posed.rooms, p.rooms, strict=True):
        items = {(it.category, it.copy): it for it in layouts[room.room_id].items}
        assert len(rs.poses) == len(items) == sum(pl.theta for pl in rs.placements if pl.instance_id)
        assert rs.arrangement == ARRANGEMENT_INDICATIVE
        for q in rs.poses:
            it = items[(q.category, q.copy)]
            if it.floor:  # the packing's spot; turned by 180 at most (the same footprint)
                assert (q.x, q.y, q.support) == (it.x, it.y, "floor")
                assert q.rotation in ((90, 270) if it.rotated else (0, 180))
            elif q.support == "wall":  # hung: its centre depth / 2 + gap from the room's boundary
                d = Polygon(room.polygon).exterior.distance(Point(q.x, q.y))
                assert d == pytest.approx(it.depth / 2 + 0.01, abs=1e-3)
                off_floor += 1
            else:  # a television on its support, at the support's centre and height
                stand = next(s for s in rs.poses if f"{s.category}#{s.copy}" == q.support)
                assert (q.x, q.y, q.rotation) == (stand.x, stand.y, stand.rotation)
                assert q.elevation == pytest.approx(items[(stand.category, stand.copy)].height)
                off_floor += 1
    assert off_floor
    # a room that has poses is left as it is
    first = scene.rooms[0]
    mine = RoomScene(first.room_id, first.list_id, first.placements, (Pose("x", 0, "y", 1.0, 1.0),), "solved")
    again = indicative_poses(p, Scene((mine, *scene.rooms[1:])))
    assert again.rooms[0] is mine


# ----------------------------------------------------------------------------- GLB
def test_glb_loads_back_with_one_slab_per_part_class() -> None:
    p, scene, result = solved()
    data = scene_glb(p, result)
    assert data[:4] == b"glTF"
    loaded = load_glb(data)
    floors = [n for n in loaded.graph.nodes_geometry if n.startswith("floor:")]
    assert sorted(floors) == sorted(f"floor:{r.room_id}" for r in p.rooms)
    insts = {i.id: i for r in p.rooms for s in r.categories for i in s.instances}
    doc = glb_json(data)
    objects = {n["name"]: n for n in doc["nodes"] if n.get("name", "").count(":") == 3}
    assert len(objects) == copies(scene)
    for rs in scene.rooms:
        for pl in rs.placements:
            for k in range(pl.theta):
                node = f"obj:{rs.room_id}:{pl.category}:{k}"
                inst = insts[pl.instance_id]
                extras = objects[node]["extras"]
                assert extras["instance_id"] == pl.instance_id
                assert extras["finishes"] == {c: pl.finishes[c] for c in inst.classes}
                slabs = [f"{node}:{c}" for c in inst.classes]
                meshes = [loaded.geometry[loaded.graph[s][1]] for s in slabs]
                assert all(len(m.vertices) == 8 for m in meshes)  # boxes
                lo = np.min([m.bounds[0] for m in meshes], axis=0)
                hi = np.max([m.bounds[1] for m in meshes], axis=0)
                assert sorted(hi - lo) == pytest.approx(sorted((inst.width, inst.depth, inst.height)), abs=1e-4)
    assert doc["asset"]["generator"].startswith("cpscene ")


def test_srgb_to_linear_reference_values() -> None:
    # IEC 61966-2-1: linear below 0.04045, else ((c + 0.055) / 1.055) ** 2.4
    got = srgb_to_linear((0.0, 0.02, 0.5))
    assert got == pytest.approx((0.0, 0.02 / 12.92, ((0.5 + 0.055) / 1.055) ** 2.4), abs=1e-9)
    assert srgb_to_linear((1.0, 1.0, 1.0)) == pytest.approx((1.0, 1.0, 1.0), abs=1e-12)
    assert srgb_to_linear((0x93 / 255,) * 3)[0] == pytest.approx(0.2918, abs=1e-4)  # fabric_grey, not 0.5765


def test_glb_base_colour_is_the_linear_scene_json_colour() -> None:
    p, scene, result = solved()
    doc = glb_json(scene_glb(p, result))
    nodes = {n["name"]: n for n in doc["nodes"] if "name" in n}
    checked = 0
    for room in json.loads(scene_json(p, result))["rooms"]:
        for pl in room["placements"]:
            for part in pl.get("parts", []):
                for k in range(pl["theta"]):
                    node = nodes[f"obj:{room['room_id']}:{pl['category']}:{k}:{part['class']}"]
                    material = doc["materials"][doc["meshes"][node["mesh"]]["primitives"][0]["material"]]
                    factor = material["pbrMetallicRoughness"]["baseColorFactor"]
                    expected = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in part["rgb"]]
                    assert factor[:3] == pytest.approx(expected, abs=1e-6)
                    assert factor[3] == 1.0
                    assert material["extras"]["finish"] == part["finish"]
                    checked += 1
    assert checked == sum(len(inst.classes) * pl.theta for rs in scene.rooms for pl in rs.placements
                          for r in p.rooms if r.room_id == rs.room_id for s in r.categories
                          if s.category == pl.category for inst in s.instances if inst.id == pl.instance_id)


def _gltf_validator(cache: Path) -> list[str] | None:
    """The command running the Khronos glTF validator (npm ``gltf-validator``), or None."""
    import shutil
    import subprocess

    node = shutil.which("node")
    if node is None:
        return None
    script = str(Path(__file__).parent / "tools" / "gltf_validate.cjs")
    if not (cache / "node_modules" / "gltf-validator").is_dir():
        npm = shutil.which("npm")
        if npm is None:
            return None
        proc = subprocess.run([npm, "install", "--no-save", "--prefer-offline", "--no-audit", "--no-fund",
                               "--prefix", str(cache), "gltf-validator"], capture_output=True, timeout=180)
        if proc.returncode != 0:
            return None
    return [node, script]


def test_glb_passes_the_khronos_validator(tmp_path: Path, request: pytest.FixtureRequest) -> None:
    import os
    import subprocess

    if getattr(request.config, "cache", None) is None:
        pytest.skip("pytest's cache is disabled (-p no:cacheprovider): nowhere to install gltf-validator")
    cache = Path(request.config.cache.mkdir("gltf-validator"))
    cmd = _gltf_validator(cache)
    if cmd is None:
        pytest.skip("node/npm or the npm package gltf-validator is unavailable (npm install gltf-validator)")
    p, _, result = solved()
    f = tmp_path / "scene.glb"
    f.write_bytes(scene_glb(p, result))
    env = {**os.environ, "NODE_PATH": str(cache / "node_modules")}
    proc = subprocess.run([*cmd, str(f)], capture_output=True, text=True, timeout=120, env=env, check=True)
    issues = json.loads(proc.stdout)["issues"]
    assert issues["numErrors"] == 0, issues["messages"][:5]
    assert issues["numWarnings"] == 0, issues["messages"][:5]


def test_glb_is_y_up_and_objects_stand_on_the_floor() -> None:
    p, _, result = solved()
    sc = build_scene(p, result)
    lo, hi = sc.bounds
    tallest = max(i.height for r in p.rooms for s in r.categories for i in s.instances)
    assert lo[1] == pytest.approx(-FLOOR_THICKNESS, abs=1e-6)  # floors below y = 0
    assert hi[1] <= max(tallest, 1.8) + 1e-6
    assert hi[2] <= 1e-6  # plan y (north) maps to -z


def test_floor_mesh_of_an_l_shaped_room() -> None:
    poly = ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 3.0), (0.0, 3.0))
    m = floor_mesh(poly, 0.1)
    assert m.is_watertight
    assert m.volume == pytest.approx(10.0 * 0.1)


# ----------------------------------------------------------------------------- plan
def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def test_plan_png_and_svg() -> None:
    p, _, result = solved()
    png = plan_png(p, result)
    w, h = _png_size(png)
    assert 600 <= w <= 4000 and 300 <= h <= 4000
    svg = plan_svg(p, result)
    root = ET.fromstring(svg)
    assert root.tag.endswith("svg")
    text = svg.decode("utf-8")
    for r in p.rooms:
        assert r.room_id in text
    assert "INDICATIVE ARRANGEMENT" in text
    assert plan_svg(p, result) == svg  # deterministic
    # text stays text (svg.fonttype none): the room ids are <text> elements, not glyph paths
    texts = " ".join("".join(e.itertext()) for e in root.iter() if e.tag.endswith("text"))
    for r in p.rooms:
        assert r.room_id in texts
    assert not any(e.tag.endswith("use") for e in root.iter())  # no glyph references


def test_plan_files_are_one_drawing_of_both_formats_and_buildings_draw_compactly(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """``plan_files`` gives the bytes ``plan_svg`` and ``plan_png`` give; above COMPACT_ROOMS
    rooms (lowered here to 1) the plan is drawn with collections: the room ids stay text, the
    per-object labels go."""
    import cpscene.export.plan as plan

    p, _, result = solved()
    both = plan.plan_files(p, result)
    assert both["plan.svg"] == plan_svg(p, result)
    assert _png_size(both["plan.png"]) == _png_size(plan_png(p, result))
    full = both["plan.svg"].decode("utf-8")
    monkeypatch.setattr(plan, "COMPACT_ROOMS", 1)
    compact = plan.plan_files(p, result)
    text = compact["plan.svg"].decode("utf-8")
    root = ET.fromstring(compact["plan.svg"])
    texts = " ".join("".join(e.itertext()) for e in root.iter() if e.tag.endswith("text"))
    for r in p.rooms:
        assert r.room_id in texts
    assert text.count("<text") < full.count("<text")


def test_plan_leaves_the_matplotlib_backend_and_pyplot_alone() -> None:
    import matplotlib
    import matplotlib.pyplot as plt

    p, _, result = solved()
    before = matplotlib.get_backend()
    try:
        matplotlib.use("pdf")  # what a user's notebook might have chosen
        figures = plt.get_fignums()
        plan_png(p, result)
        plan_svg(p, result)
        assert matplotlib.get_backend() == "pdf"
        assert plt.get_fignums() == figures  # no pyplot figure created or left open
    finally:
        matplotlib.use(before)


# ----------------------------------------------------------------------------- writing
def test_write_outputs_creates_all_files(tmp_path: Path) -> None:
    p, _, result = solved()
    out = tmp_path / "run"
    paths = write_outputs(p, result, out)
    assert sorted(x.name for x in out.iterdir()) == sorted(OUTPUT_FILES)
    assert set(paths) == set(OUTPUT_FILES)
    assert [x.name for x in tmp_path.iterdir()] == ["run"]  # no temp folder left
    # into an existing folder: files replaced, other files kept
    (out / "notes.txt").write_text("mine")
    write_outputs(p, result, out)
    assert (out / "notes.txt").read_text() == "mine"


def test_write_outputs_writes_extra_files_and_refuses_bad_names(tmp_path: Path) -> None:
    p, _, result = solved()
    paths = write_outputs(p, result, tmp_path / "run", extra={"house.json": b"{}\n"})
    assert (tmp_path / "run" / "house.json").read_bytes() == b"{}\n" and "house.json" in paths
    for bad in ("scene.json", "../house.json", "sub/house.json", ""):
        with pytest.raises(InputError, match="extra output"):
            write_outputs(p, result, tmp_path / "other", extra={bad: b"x"})
    assert not (tmp_path / "other").exists()


def test_write_outputs_leaves_nothing_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import cpscene.export as export

    p, _, result = solved()

    def boom(*_a: object, **_k: object) -> bytes:
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(export, "scene_glb", boom)
    with pytest.raises(RuntimeError):
        write_outputs(p, result, tmp_path / "run")
    assert list(tmp_path.iterdir()) == []


def test_check_output_dir_refuses_bad_folders(tmp_path: Path) -> None:
    f = tmp_path / "file.txt"
    f.write_text("x")
    with pytest.raises(InputError, match="not a folder"):
        check_output_dir(f)
    with pytest.raises(InputError, match="is a file, not a folder"):
        check_output_dir(f / "out")
    with pytest.raises(InputError, match="does not exist"):
        check_output_dir(tmp_path / "missing" / "out")
    assert check_output_dir(tmp_path / "new") == (tmp_path / "new").resolve()
    assert not (tmp_path / "new").exists()


def test_joint_results_certify_j_not_g() -> None:
    p, _, result = solved()
    joint = {**result, "objective_exact": result["g_exact"] - 0.05, "certified_lower_bound": result["g_exact"] - 0.06}
    doc = scene_document(p, joint)
    assert doc["house"]["certified_objective"] == "J"
    assert doc["house"]["objective_exact"] == pytest.approx(result["g_exact"] - 0.05)
    assert doc["house"]["g"] == pytest.approx(result["g_exact"])
    assert validation_errors(doc, load_schema()) == []
    assert "certified lower bound on J" in plan_svg(p, joint).decode("utf-8")
    assert scene_document(p, result)["house"]["certified_objective"] == "G"
