"""User data end to end: an imported mesh catalog, 3D-FUTURE and 3D-FRONT fixtures, and a
Structured3D template library drive solves; bundles, checks and provenance."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _user_data import (
    FRONT_ROOMS,
    FUTURE_MODELS,
    FUTURE_NO_MESH,
    FUTURE_UNMAPPED,
    small_house,
    write_3dfront,
    write_3dfuture,
    write_mesh_library,
    write_structured3d,
)

from cpscene.data.bundle import DataBundle, load_bundle, packaged_data
from cpscene.errors import InputError
from cpscene.solve import SolveParams, solve

CERTIFIED = ("proven_optimal", "optimal_within_gap")


@pytest.fixture(scope="module")
def mesh_catalog(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from cpscene.commands.catalog import write_catalog
    from cpscene.data.import_mesh import import_meshes

    root = tmp_path_factory.mktemp("meshes")
    specs = write_mesh_library(root / "lib")
    assert len(specs) >= 30 and len({s.category for s in specs}) == 8
    out = root / "catalog.json"
    write_catalog(import_meshes(root / "lib"), str(out))
    return out


@pytest.fixture(scope="module")
def future(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from cpscene.commands.catalog import write_catalog
    from cpscene.data.import_3dfront import import_3dfront
    from cpscene.data.import_3dfuture import import_3dfuture
    from cpscene.io import atomic_write_text

    root = tmp_path_factory.mktemp("future")
    info, models = write_3dfuture(root)
    write_3dfront(root / "front")
    cat = root / "future.json"
    write_catalog(import_3dfuture(info, models), str(cat))
    corpus = root / "front.json"
    atomic_write_text(corpus, json.dumps(import_3dfront(root / "front", catalog=cat)))
    return {"root": root, "info": info, "models": models, "catalog": cat, "corpus": corpus}


def _instances(result) -> set[str]:  # type: ignore[no-untyped-def]
    return {p.instance_id for rs in result.scene.rooms for p in rs.placements if p.theta > 0}


def test_solve_with_an_imported_catalog_is_certified_and_exports(mesh_catalog: Path, tmp_path: Path) -> None:
    from cpscene.export import write_outputs
    from cpscene.export.scene_json import load_schema
    from cpscene.export.schema_check import validation_errors

    bundle = load_bundle(catalog=mesh_catalog)
    ids = {i.id for i in bundle.catalog}
    assert len(ids) == 32 and len(bundle.catalog.categories()) == 8
    house = small_house(tmp_path / "h.json")
    res = solve(str(house), style="sample:coffee", data=bundle,
                params=SolveParams(time_limit_s=30, workers=2, seed=0))
    assert res.status in CERTIFIED, res.status
    used = _instances(res)
    assert used and used <= ids
    assert len(used) >= 5
    # every finish is the part's own measured colour
    fins = {f.name: f for f in bundle.finishes}
    for rs in res.scene.rooms:
        for p in rs.placements:
            for slot, fname in p.finishes.items():
                assert not fins[fname].shared and fname.startswith(p.instance_id + ":"), (slot, fname)
    outs = write_outputs(res.problem, res, tmp_path / "out", data=bundle.provenance())
    doc = json.loads(outs["scene.json"].read_text())
    assert validation_errors(doc, load_schema()) == []
    assert doc["data"]["mode"] == "replaced"
    assert doc["data"]["user"][0]["kind"] == "catalog"
    assert doc["data"]["user"][0]["sha256"] == bundle.sources[0].sha256
    assert outs["scene.glb"].stat().st_size > 0


def test_merged_catalog_keeps_the_packaged_instances(mesh_catalog: Path) -> None:
    merged = load_bundle(catalog=mesh_catalog, merge=True)
    packaged = packaged_data()
    assert len(merged.catalog) == len(packaged.catalog) + 32
    assert merged.fingerprint() != packaged.fingerprint() != load_bundle(catalog=mesh_catalog).fingerprint()
    # the measured colours never enter the shared library of their class
    assert merged.finishes.by_class("fabric") == packaged.finishes.by_class("fabric")
    assert load_bundle() is packaged


def test_user_data_goes_through_the_checks(mesh_catalog: Path, tmp_path: Path) -> None:
    doc = json.loads(mesh_catalog.read_text())
    doc["instances"][0]["category"] = "spaceship"
    doc["instances"][1]["parts"][0]["options"] = ["no-such-finish"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="spaceship.*no-such-finish"):
        load_bundle(catalog=bad)
    beds = json.loads(mesh_catalog.read_text())
    beds["instances"] = [i for i in beds["instances"] if i["category"] == "bed"]
    (tmp_path / "beds.json").write_text(json.dumps(beds))
    living = small_house(tmp_path / "l.json", (("l", "living_room", 4.0, 4.0),))
    with pytest.raises(InputError, match="room l: the catalog has no instance of any category listed for living_room"):
        solve(str(living), style="sample:coffee", data=load_bundle(catalog=tmp_path / "beds.json"))
    (tmp_path / "x.json").write_text("[1]")
    with pytest.raises(InputError, match="must be a JSON object"):
        load_bundle(catalog=tmp_path / "x.json")
    (tmp_path / "c.json").write_text(json.dumps({"documents": [{"id": "a"}]}))
    with pytest.raises(InputError, match="malformed corpus"):
        load_bundle(corpus=tmp_path / "c.json")


def test_3dfuture_import_labels_and_report(future: dict[str, Path]) -> None:
    doc = json.loads(future["catalog"].read_text())
    ids = {i["id"]: i for i in doc["instances"]}
    expected = {m["model_id"] for m in FUTURE_MODELS} - set(FUTURE_NO_MESH) - set(FUTURE_UNMAPPED)
    assert set(ids) == expected
    assert {s["file"] for s in doc["import"]["skipped"]} == set(FUTURE_NO_MESH) | set(FUTURE_UNMAPPED)
    bed = ids["f-bed-1"]
    assert bed["category"] == "bed" and bed["fine_category"] == "bed_double"
    assert bed["labels"] == {"dataset": "3D-FUTURE", "super_category": "Bed", "category": "King-size Bed",
                             "style": "Modern", "theme": "Smooth Net", "material": "Cloth"}
    assert (bed["width"], bed["depth"], bed["height"]) == pytest.approx((1.8, 2.1, 1.1), abs=1e-4)
    assert ids["f-ward-1"]["category"] == "dresser" and ids["f-dchair-2"]["category"] == "chair"
    # the material label is the class hint of parts without a class keyword
    assert ids["f-sofa-1"]["parts"][0]["cls"] == "leather"
    assert ids["f-night-2"]["parts"][0]["cls"] == "stone"
    # model 0 is textured: its main part keeps the texture's two colours
    assert sum(1 for p in ids["f-bed-1"]["parts"] if p["rule"] == "texture") == 2


def test_3dfront_import_rooms_areas_and_objects(future: dict[str, Path]) -> None:
    doc = json.loads(future["corpus"].read_text())
    rep = doc["import"]
    assert [s["file"] for s in rep["skipped"]] == ["not-a-house.json"]
    assert rep["dropped"] == {"invalid_furniture": 6, "room_type:Balcony": 6}
    docs = {d["id"]: d for d in doc["documents"]}
    assert len(docs) == 6 * (len(FRONT_ROOMS) - 1)
    ld = docs["house-001/LivingDiningRoom-1"]
    assert ld["labels"] == ["living_room", "dining_room"]
    assert ld["area"] == pytest.approx(4.5 * 3.5)
    assert [o["category"] for o in ld["objects"]] == ["sofa", "coffee_table", "tv_stand", "dining_table", "chair",
                                                        "chair"]
    sofa = ld["objects"][0]
    assert sofa["footprint"] == pytest.approx([2.3, 0.95], abs=1e-3) and sofa["yaw"] == 0.0
    assert sofa["position"] == pytest.approx([30.0 + 1.4 + 0.1, 0.6 + 0.05])  # room 3 starts at x = 30
    assert [o["yaw"] for o in ld["objects"]] == pytest.approx([0.0, 0.0, 180.0, 90.0, 90.0, 270.0])
    assert ld["objects"][0]["materials"] and ld["objects"][0]["materials"][0][1].startswith("f-sofa-1:")
    # without a catalog the categories come from model_info.json and sizes from the entries
    from cpscene.data.import_3dfront import import_3dfront

    alone = import_3dfront(future["root"] / "front", model_info=future["info"])
    assert [len(d["objects"]) for d in alone["documents"]] == [len(d["objects"]) for d in doc["documents"]]


def test_3dfuture_and_3dfront_drive_a_solve_end_to_end(future: dict[str, Path], tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str],
                                                       caplog: pytest.LogCaptureFixture) -> None:
    from cpscene.cli import main

    house = small_house(tmp_path / "h.json")
    out = tmp_path / "out"
    code = main(["solve", str(house), "--style", "sample:coffee", "--catalog", str(future["catalog"]),
                 "--corpus", str(future["corpus"]), "-t", "30", "--seed", "0", "-o", str(out), "--json"])
    assert code == 0
    res = json.loads(capsys.readouterr().out)
    assert res["status"] in CERTIFIED
    ids = {i["id"] for i in json.loads(future["catalog"].read_text())["instances"]}
    doc = json.loads((out / "scene.json").read_text())
    used = {p["instance_id"] for r in doc["rooms"] for p in r["placements"] if p["theta"] > 0}
    assert used and used <= ids
    assert [s["kind"] for s in doc["data"]["user"]] == ["catalog", "corpus"]
    # the spatial groups come from the 3D-FRONT rooms (nightstands beside beds, ...)
    bedroom = next(r for r in doc["rooms"] if r["room_id"] == "bedroom")
    assert any(k.startswith("bed") and k.endswith("|side_table") for k in bedroom["objective"]["pair_costs"])
    from cpscene.groups import grouped_pairs

    groups = grouped_pairs(load_bundle(corpus=future["corpus"]).group_corpus, "all")
    assert {("bed", "side_table"), ("coffee_table", "sofa"), ("chair", "dining_table")} <= groups
    # verify re-scores the exported scene with the same data
    assert main(["verify", str(house), str(out / "scene.json"), "--catalog", str(future["catalog"]),
                 "--corpus", str(future["corpus"]), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["g"] == pytest.approx(doc["house"]["g"], abs=1e-9) and ev["feasible"]
    # without the data the scene is not a scene of the packaged catalog, and verify says why
    import logging

    with caplog.at_level(logging.WARNING, logger="cpscene"):
        assert main(["verify", str(house), str(out / "scene.json"), "--json"]) == 3
    capsys.readouterr()
    assert "was prepared with other data (replaced)" in caplog.text and "--catalog" in caplog.text
    assert main(["solve", str(house), "--style", "sample:coffee", "--catalog", str(future["catalog"]),
                 "--export", "ai2thor", "-o", str(tmp_path / "thor")]) == 2
    assert "--export ai2thor needs AI2-THOR assets" in capsys.readouterr().err
    # the bundle's corpus supplies occupation: a room type it lacks is a clear error
    bundle = load_bundle(catalog=future["catalog"], corpus=future["corpus"])
    assert set(bundle.occupation) == {"bedroom", "living_room", "dining_room"}
    kitchen = small_house(tmp_path / "k.json", (("k", "kitchen", 3.0, 3.0),))
    with pytest.raises(InputError):
        solve(str(kitchen), style="sample:coffee", data=bundle, params=SolveParams(time_limit_s=5, workers=1))


def test_data_stats_on_imported_data(future: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    from cpscene.cli import main

    assert main(["data", "stats", "--json", "--catalog", str(future["catalog"]),
                 "--corpus", str(future["corpus"])]) == 0
    st = json.loads(capsys.readouterr().out)
    assert st["documents"] == 30 and st["instances_total"] == 14
    assert st["labelled"]["dining_room"] == 12 and st["data"]["mode"] == "replaced"


def test_structured3d_templates_end_to_end(mesh_catalog: Path, tmp_path: Path) -> None:
    """A Structured3D library: the query image picks the closest scene, whose other room type
    gives the second room its palette (docs/data.md, "Structured3D templates")."""
    from PIL import Image

    from cpscene.style import load_templates

    lib = write_structured3d(tmp_path / "s3d")
    tl = load_templates(lib)
    assert sorted((t.house, t.room_type) for t in tl.images) == [
        ("scene_00000", "bedroom"), ("scene_00000", "living_room"),
        ("scene_00001", "bedroom"), ("scene_00001", "living_room")]
    query = tmp_path / "cool.png"
    Image.new("RGB", (8, 8), (70, 120, 175)).save(query)
    house = small_house(tmp_path / "h.json")
    style = {"image": str(query), "templates": str(lib), "query_type": "living_room"}
    res = solve(str(house), style=style, data=load_bundle(catalog=mesh_catalog),
                params=SolveParams(time_limit_s=30, workers=2))
    assert res.status in CERTIFIED
    bedroom = res.problem.room("bedroom").target_palette
    assert max(c.rgb[2] - c.rgb[0] for c in bedroom) > 0.3  # the cool scene's bedroom


def test_default_bundle_is_the_packaged_data() -> None:
    b = packaged_data()
    assert isinstance(b, DataBundle) and b.is_packaged and b.corpus is None
    prov = b.provenance()
    assert prov["mode"] == "packaged" and prov["user"] == []
    from cpscene.data import DATA_FILES

    assert "catalog.json" in DATA_FILES
    assert [s["path"] for s in prov["packaged"]] == [f"cpscene/data/{n}" for n in DATA_FILES]


def test_measured_g2_tables_are_relative_to_the_best_available_pair() -> None:
    from cpscene.groups import relative_to_available

    tables = {
        ("wood:a:x", "wood:b:y"): {("a:x", "b:y"): 2.0},
        ("wood:a:x", "wood:c:z"): {("a:x", "c:z"): 3.5},
        ("fabric:a:s", "wood:b:y"): {("a:s", "b:y"): 0.7},
        ("wood", "wood"): {("oak", "oak"): 0.0, ("oak", "walnut"): 1.0},
    }
    out = relative_to_available(tables)
    assert out[("wood:a:x", "wood:b:y")] == {("a:x", "b:y"): 0.0}
    assert out[("wood:a:x", "wood:c:z")] == {("a:x", "c:z"): 1.5}
    assert out[("fabric:a:s", "wood:b:y")] == {("a:s", "b:y"): 0.0}  # its own class pair
    assert out[("wood", "wood")] == tables[("wood", "wood")]  # library tables untouched


def test_merged_corpus_adds_rooms_and_keeps_every_room_type(future: dict[str, Path]) -> None:
    from cpscene.corpus import load_corpus

    merged = load_bundle(corpus=future["corpus"], merge=True)
    assert merged.corpus is not None and len(merged.corpus) == len(load_corpus()) + 30
    assert {"kitchen", "bathroom", "bedroom"} <= set(merged.occupation)
    assert merged.occupation["bedroom"]["n"] == packaged_data().occupation["bedroom"]["n"] + 12
    assert merged.group_corpus is not None
    assert {d.source for d in merged.group_corpus} == {"ithor", "3d-front"}
    assert merged.packaged_catalog and merged.merged


def test_cli_lists_with_imported_data(future: dict[str, Path], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    from cpscene.cli import main

    house = small_house(tmp_path / "h.json")
    assert main(["lists", str(house), "--json", "--catalog", str(future["catalog"]),
                 "--corpus", str(future["corpus"])]) == 0
    out = json.loads(capsys.readouterr().out)
    have = {i["fine_category"] for i in json.loads(future["catalog"].read_text())["instances"]}
    have |= {i["category"] for i in json.loads(future["catalog"].read_text())["instances"]}
    for r in out["rooms"]:
        assert r["categories"] and set(r["categories"]) <= have  # lists keep what the catalog has
