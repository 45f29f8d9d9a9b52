"""cpscene.data.import_mesh: sizes, parts and measured colours of generated meshes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _user_data import furniture_parts, part, part_areas, write_mesh_library, write_obj, write_scene

from cpscene.catalog import material_class
from cpscene.data.bundle import check_catalog, user_catalog
from cpscene.data.import_mesh import MeshOptions, import_meshes, measure_mesh, normalise_category
from cpscene.errors import InputError
from cpscene.finishes import load_finishes


def _rgb255(colour) -> list[int]:  # type: ignore[no-untyped-def]
    return [round(x * 255) for x in colour.rgb]


def test_box_and_cylinder_with_base_colours_y_up(tmp_path: Path) -> None:
    w, d, h = 0.8, 0.5, 0.75
    f = write_scene(tmp_path / "desk.glb", furniture_parts(w, d, h, "oak_top", (150, 100, 50, 255),
                                                           "steel_leg", (160, 160, 165, 255)))
    m = measure_mesh(f)
    assert (m.up, m.unit) == ("y", "m")
    assert (m.width, m.depth, m.height) == pytest.approx((w, d, h), abs=1e-6)
    body, legs = part_areas(w, d, h)
    parts = {p.name: p for p in m.parts}
    assert set(parts) == {"oak_top", "steel_leg"}
    assert parts["oak_top"].area == pytest.approx(body, rel=1e-5)
    assert parts["steel_leg"].area == pytest.approx(legs, rel=1e-5)
    assert _rgb255(parts["oak_top"].colours[0]) == [150, 100, 50]
    assert _rgb255(parts["steel_leg"].colours[0]) == [160, 160, 165]
    assert parts["oak_top"].source == "base_colour"


def test_z_up_and_centimetres(tmp_path: Path) -> None:
    w, d, h = 1.2, 0.6, 0.9
    zup = furniture_parts(w, d, h, "wood", (90, 60, 40, 255), "metal", (30, 30, 30, 255), up="z", scale=0.01)
    f = write_scene(tmp_path / "dresser.glb", zup)
    # a GLB is Y up by its specification: the file is wrong, the size says so
    wrong = measure_mesh(f)
    assert wrong.unit == "cm" and wrong.height == pytest.approx(d, abs=1e-6)
    m = measure_mesh(f, MeshOptions(up="z"))
    assert (m.width, m.depth, m.height) == pytest.approx((w, d, h), abs=1e-6)
    assert m.unit == "cm" and not m.warnings
    ply = tmp_path / "dresser.ply"
    write_scene(ply, furniture_parts(w, d, h, "wood", (90, 60, 40, 255), "metal", (30, 30, 30, 255), up="z"))
    m2 = measure_mesh(ply)  # PLY: Z up by default, metres
    assert (m2.up, m2.unit) == ("z", "m")
    assert (m2.width, m2.depth, m2.height) == pytest.approx((w, d, h), abs=1e-6)
    forced = measure_mesh(f, MeshOptions(up="z", units="m"))
    assert forced.warnings and "implausible size" in forced.warnings[0]


def test_textured_part_keeps_the_texture_palette_times_the_factor(tmp_path: Path) -> None:
    stripes = [(200, 40, 40), (40, 40, 200)]
    seat = part("box", (0.5, 0.5, 0.1), (0, 0, 0.45), "seat_fabric", (255, 255, 255, 255), texture=stripes)
    back = part("box", (0.5, 0.05, 0.5), (0, 0.25, 0.75), "back_fabric", (255, 128, 255, 255), texture=stripes)
    f = write_scene(tmp_path / "chair.glb", [seat, back])
    m = measure_mesh(f, MeshOptions(up="z"))
    parts = {p.name: p for p in m.parts}
    assert parts["seat_fabric"].source == "texture"
    cols = sorted(_rgb255(c) for c in parts["seat_fabric"].colours)
    assert cols == [[40, 40, 200], [200, 40, 40]]
    assert [c.weight for c in parts["seat_fabric"].colours] == pytest.approx([0.5, 0.5])
    # the base colour factor multiplies the texture (glTF): green halved
    tinted = sorted(_rgb255(c) for c in parts["back_fabric"].colours)
    assert tinted == [[40, 20, 200], [200, 20, 40]]


def test_obj_with_mtl_and_texture(tmp_path: Path) -> None:
    p = part("box", (1.0, 0.5, 0.4), (0, 0, 0.2), "cushion", (255, 255, 255, 255),
             texture=[(230, 220, 200)], simple=True)
    f = write_obj(tmp_path / "m" / "raw_model.obj", [p], mtl_name="model.mtl")
    assert (tmp_path / "m" / "model.mtl").is_file()
    m = measure_mesh(f, MeshOptions(up="z"))
    assert [_rgb255(c) for c in m.parts[0].colours] == [[230, 220, 200]]


def test_folder_import_categories_parts_and_finishes(tmp_path: Path) -> None:
    specs = write_mesh_library(tmp_path / "lib", variants=2)
    (tmp_path / "lib" / "bed" / "broken.glb").write_bytes(b"not a mesh")
    (tmp_path / "lib" / "unnamed.glb").write_bytes((tmp_path / "lib" / "bed" / "bed_0.glb").read_bytes())
    (tmp_path / "lib" / "misc").mkdir()
    write_scene(tmp_path / "lib" / "misc" / "thing_01.glb", [part("box", (1, 1, 1), (0, 0, 0), "x", (1, 2, 3, 255))])
    cmap = tmp_path / "map.csv"
    cmap.write_text("file,category\nmisc/thing_01.glb,stool\n")
    doc = import_meshes(tmp_path / "lib", categories=cmap)
    rep = doc["import"]
    assert rep["imported"] == len(specs) + 1
    reasons = {s["file"]: s["reason"] for s in rep["skipped"]}
    assert set(reasons) == {"bed/broken.glb", "unnamed.glb"}
    assert reasons["bed/broken.glb"].startswith("cannot read the mesh")
    assert reasons["unnamed.glb"].startswith("no category")
    by_file = {i["source"]["file"]: i for i in doc["instances"]}
    assert by_file["misc/thing_01.glb"]["category"] == "stool"
    assert by_file["misc/thing_01.glb"]["source"]["category_from"] == "map"
    fins = {f["name"]: f for f in doc["finishes"]}
    for s in specs:
        inst = by_file[s.file]
        assert inst["category"] == s.category and inst["source"]["category_from"] == "folder"
        assert (inst["width"], inst["depth"], inst["height"]) == pytest.approx((s.width, s.depth, s.height), abs=1e-4)
        for p in inst["parts"]:
            rgb, area = s.colours[p["material"]]
            assert [round(x * 255) for x in fins[p["finish"]]["rgb"]] == list(rgb)
            assert p["area"] == pytest.approx(area, rel=1e-4)
            assert p["options"] == [p["finish"]] and material_class(p["slot"]) == p["cls"]
    catalog, finishes = user_catalog(doc)
    assert check_catalog(catalog, load_finishes().merged(finishes)) == []
    bed = next(i for i in catalog if i.category == "bed")
    assert bed.fine_category in ("bed_single", "bed_double")


def test_alternatives_become_finish_options(tmp_path: Path) -> None:
    write_scene(tmp_path / "lib" / "sofa" / "s.glb",
                furniture_parts(2.0, 0.9, 0.8, "linen_fabric", (180, 170, 150, 255), "wood_legs", (80, 55, 35, 255)))
    alt = tmp_path / "alt.csv"
    alt.write_text("material,alternative\nlinen_fabric,#336699\nlinen_fabric,fabric_grey\n")
    doc = import_meshes(tmp_path / "lib", alternatives=alt)
    p = next(q for q in doc["instances"][0]["parts"] if q["material"] == "linen_fabric")
    assert p["options"] == [p["finish"], "fabric#336699", "fabric_grey"]
    assert any(f["name"] == "fabric#336699" and f["source"] == "alternative" for f in doc["finishes"])
    bad = tmp_path / "bad.csv"
    bad.write_text("linen_fabric,no_such_finish\n")
    with pytest.raises(InputError, match="neither a #rrggbb colour nor a packaged finish"):
        import_meshes(tmp_path / "lib", alternatives=bad)


def test_category_names_and_errors(tmp_path: Path) -> None:
    assert normalise_category("Night Stand") == "side_table"
    assert normalise_category("Sofas") == "sofa"
    assert normalise_category("table") is None
    with pytest.raises(InputError, match="mesh folder not found"):
        import_meshes(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no mesh files"):
        import_meshes(tmp_path / "empty")
    bad = tmp_path / "map.csv"
    bad.write_text("a.glb,spaceship\n")
    (tmp_path / "empty" / "a.glb").write_bytes(b"")
    with pytest.raises(InputError, match="unknown category 'spaceship'"):
        import_meshes(tmp_path / "empty", categories=bad)


def test_cli_catalog_import(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cpscene.cli import main

    write_mesh_library(tmp_path / "lib", variants=1)
    out = tmp_path / "cat.json"
    assert main(["catalog", "import", str(tmp_path / "lib"), "-o", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["imported"] == 8 and rep["skipped"] == []
    assert len(json.loads(out.read_text())["instances"]) == 8


def test_face_colours_are_averaged_over_the_face_areas(tmp_path: Path) -> None:
    import numpy as np
    import trimesh

    m = trimesh.creation.box(extents=(2.0, 1.0, 0.5))  # Z up: faces of area 2, 1 and 0.5
    colours = np.zeros((len(m.faces), 4), dtype=np.uint8)
    colours[:] = (200, 0, 0, 255)
    top = np.abs(m.face_normals[:, 2]) > 0.5  # the four triangles of top and bottom, 4 m^2
    colours[top] = (0, 0, 200, 255)
    m.visual.face_colors = colours
    f = tmp_path / "ottoman.ply"
    m.export(str(f))
    got = measure_mesh(f)
    assert got.parts[0].source == "vertex_colour"
    # 4 m^2 blue, 2 * (1 + 0.5) = 3 m^2 red; 7 m^2 in all
    assert _rgb255(got.parts[0].colours[0]) == [round(200 * 3 / 7), 0, round(200 * 4 / 7)]
