"""Tests of cpscene.style: extraction, distances M and D, style inputs, bad input, CLI."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from cpscene.cli import main
from cpscene.errors import InputError
from cpscene.house import House, Room
from cpscene.style import (
    Palette,
    StyleSpec,
    ciede2000,
    colour_distance,
    extract_palette,
    hybrid_palette,
    load_templates,
    make_colour,
    palette_distance,
    palette_from_rgb,
    palette_from_rgb255,
    target_palettes,
)

BLOCKS = [(200, 30, 30), (30, 160, 40), (20, 40, 200), (240, 220, 60), (90, 90, 90)]
WIDTHS = [40, 25, 15, 12, 8]  # columns out of 100: areas 0.40, 0.25, 0.15, 0.12, 0.08


def blocks_image(rows: int = 20) -> np.ndarray:
    cols = []
    for rgb, w in zip(BLOCKS, WIDTHS, strict=True):
        cols.append(np.broadcast_to(np.array(rgb, np.uint8), (rows, w, 3)))
    return np.ascontiguousarray(np.concatenate(cols, axis=1))


def save(arr: np.ndarray, path: Path) -> str:
    Image.fromarray(arr).save(path)
    return str(path)


def flat(rgb: tuple[int, int, int], size: int = 8) -> np.ndarray:
    return np.full((size, size, 3), rgb, np.uint8)


# ------------------------------------------------------------------ extraction
def test_five_blocks_give_their_colours_and_areas(tmp_path: Path) -> None:
    pal = extract_palette(save(blocks_image(), tmp_path / "b.png"), k=5)
    assert len(pal) == 5
    assert abs(sum(pal.weights) - 1.0) < 1e-9
    for rgb, w in zip(BLOCKS, WIDTHS, strict=True):
        ref = make_colour([x / 255 for x in rgb])
        best = min(pal.colours, key=lambda c: ciede2000(c.lab, ref.lab))
        assert ciede2000(best.lab, ref.lab) < 1.0
        assert abs(best.weight - w / 100) < 0.02
    assert pal.weights == sorted(pal.weights, reverse=True)


def test_deterministic(tmp_path: Path) -> None:
    path = save(blocks_image(), tmp_path / "b.png")
    assert extract_palette(path) == extract_palette(path)
    assert extract_palette("sample:chelsea").to_json_dict() == extract_palette("sample:chelsea").to_json_dict()


def test_fewer_distinct_colours_than_k() -> None:
    img = np.concatenate([flat((255, 0, 0)), flat((0, 0, 255))], axis=1)
    pal = extract_palette(img, k=5)
    assert len(pal) == 2
    assert sorted(round(w, 6) for w in pal.weights) == [0.5, 0.5]


def test_one_pixel_grayscale_and_alpha(tmp_path: Path) -> None:
    one = extract_palette(save(np.array([[[10, 200, 30]]], np.uint8), tmp_path / "one.png"))
    assert len(one) == 1 and one.to_json_dict()["colors"][0]["rgb"] == [10, 200, 30]
    gray = np.zeros((10, 10), np.uint8)
    gray[:, 5:] = 255
    pg = extract_palette(save(gray, tmp_path / "g.png"))
    assert sorted(tuple(c["rgb"]) for c in pg.to_json_dict()["colors"]) == [(0, 0, 0), (255, 255, 255)]
    rgba = np.zeros((10, 10, 4), np.uint8)
    rgba[..., 0] = 255
    rgba[:, :3, 3] = 255  # only 3 opaque columns (red); the rest transparent green
    rgba[:, 3:, 1] = 255
    pa = extract_palette(save(rgba, tmp_path / "a.png"))
    assert [c["rgb"] for c in pa.to_json_dict()["colors"]] == [[255, 0, 0]]


def test_large_image_is_subsampled() -> None:
    big = np.zeros((1200, 1000, 3), np.uint8)  # 1.2 MP, above the sample cap
    big[:, :300] = (250, 250, 250)
    pal = extract_palette(big, k=3)
    assert len(pal) == 2
    assert abs(pal.colours[0].weight - 0.7) < 0.02


# ------------------------------------------------------------------ bad input
def test_bad_inputs(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found") as e:
        extract_palette(str(tmp_path / "missing.png"))
    assert "missing.png" in str(e.value)
    bad = tmp_path / "notes.png"
    bad.write_text("not an image")
    with pytest.raises(InputError, match="not a readable image") as e:
        extract_palette(str(bad))
    assert "notes.png" in str(e.value)
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    with pytest.raises(InputError):
        extract_palette(str(empty))
    clear = np.zeros((4, 4, 4), np.uint8)
    with pytest.raises(InputError, match="transparent"):
        extract_palette(save(clear, tmp_path / "clear.png"))
    with pytest.raises(InputError, match="unknown scikit-image sample"):
        extract_palette("sample:nope")
    with pytest.raises(InputError, match="directory"):
        extract_palette(str(tmp_path))
    with pytest.raises(InputError, match="k must"):
        extract_palette(blocks_image(), k=0)


def test_pixel_cap_checked_from_header(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import cpscene.style.image as style_image  # where the cap is looked up

    path = save(blocks_image(), tmp_path / "b.png")  # 100 x 20 = 2000 px
    monkeypatch.setattr(style_image, "MAX_PIXELS", 1000)
    with pytest.raises(InputError, match="MP cap") as e:
        extract_palette(path)
    assert "b.png" in str(e.value)


# ------------------------------------------------------------------ distances
hsv = st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1))


def pal_from_hsv(cols: list[tuple[float, float, float]]) -> Palette:
    from cpscene.problem import Colour

    return Palette(tuple(Colour((0.0, 0.0, 0.0), c, (0.0, 0.0, 0.0), 1 / len(cols)) for c in cols))


def test_colour_distance_hand_values() -> None:
    assert colour_distance((0.0, 0.5, 0.5), (0.0, 0.5, 0.5)) == 0.0
    assert colour_distance((0.0, 0.0, 0.0), (0.0, 0.0, 0.5)) == pytest.approx(3 * 0.25)
    assert colour_distance((0.95, 0.5, 0.5), (0.05, 0.5, 0.5)) == pytest.approx(0.01)
    assert colour_distance((0.95, 0.5, 0.5), (0.05, 0.5, 0.5), hue="linear") == pytest.approx(0.81)


@settings(max_examples=40, deadline=None)
@given(hsv, hsv, st.floats(0, 1))
def test_hue_wraps_around(a: tuple[float, float, float], b: tuple[float, float, float], shift: float) -> None:
    sa = ((a[0] + shift) % 1.0, a[1], a[2])
    sb = ((b[0] + shift) % 1.0, b[1], b[2])
    assert colour_distance(sa, sb) == pytest.approx(colour_distance(a, b), abs=1e-9)
    assert colour_distance(a, b) <= 0.25 + 1 + 3 + 1e-9


@settings(max_examples=25, deadline=None)
@given(st.lists(hsv, min_size=1, max_size=5), st.lists(hsv, min_size=1, max_size=5), st.randoms())
def test_palette_distance_properties(pa: list, pb: list, rnd: random.Random) -> None:
    p, q = pal_from_hsv(pa), pal_from_hsv(pb)
    assert palette_distance(p, p) == 0.0
    assert palette_distance(p, q) == pytest.approx(palette_distance(q, p), abs=1e-9)
    shuffled = list(pa)
    rnd.shuffle(shuffled)
    assert palette_distance(pal_from_hsv(shuffled), q) == pytest.approx(palette_distance(p, q), abs=1e-9)
    if len(pa) == len(pb):  # the optimal matching is never worse than the ordered one
        assert palette_distance(p, q) <= palette_distance(p, q, matching="ordered") + 1e-9


def test_ordered_matching_depends_on_order() -> None:
    # ordered by weight: a = (red, blue), b = (blue, red)
    a = palette_from_rgb([(1, 0, 0), (0, 0, 1)], [0.6, 0.4])
    b = palette_from_rgb([(1, 0, 0), (0, 0, 1)], [0.4, 0.6])
    assert palette_distance(a, b) == pytest.approx(0.0, abs=1e-12)
    assert palette_distance(a, b, matching="ordered") > 0.1
    assert palette_distance(a, b, metric="ciede2000") == pytest.approx(0.0, abs=1e-12)


def test_ciede2000_agrees_with_colour_science() -> None:
    """scikit-image's CIEDE2000 (used for speed of import) against colour-science's, pair by pair
    and vectorised, on random CIELAB colours and the Sharma et al. (2005) test pair 1 (2.0425)."""
    import colour
    import numpy as np

    from cpscene.style import ciede2000_array

    rng = np.random.default_rng(0)
    a = rng.uniform([0, -80, -80], [100, 80, 80], (500, 3))
    b = rng.uniform([0, -80, -80], [100, 80, 80], (500, 3))
    ref = colour.delta_E(a, b, method="CIE 2000")
    assert np.max(np.abs(ciede2000_array(a, b) - ref)) < 1e-12
    assert all(abs(ciede2000(x, y) - r) < 1e-12 for x, y, r in zip(a[:20], b[:20], ref[:20], strict=True))
    assert ciede2000((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485)) == pytest.approx(2.0425, abs=1e-4)
    grid = ciede2000_array(a[:3, None, :], b[None, :4, :])
    assert grid.shape == (3, 4) and grid[2, 1] == pytest.approx(ciede2000(a[2], b[1]), abs=1e-12)


def test_hybrid_palette() -> None:
    p = palette_from_rgb255([[255, 0, 0], [0, 0, 0]])
    assert hybrid_palette(p, p).to_json_dict() == p.to_json_dict()
    # hues 0.95 and 0.05 mix to 0.0 (circular), not 0.5
    from skimage.color import hsv2rgb

    def rgb255(h: float) -> list[int]:
        return [int(round(x * 255)) for x in hsv2rgb(np.array([[[h, 1.0, 1.0]]]))[0, 0]]

    a = palette_from_rgb255([rgb255(0.95)])
    b = palette_from_rgb255([rgb255(0.05)])
    h = hybrid_palette(a, b).colours[0].hsv
    assert min(h[0], 1 - h[0]) < 0.01
    # RMS on s and v as printed
    c = palette_from_rgb255([[0, 0, 0]])
    d = palette_from_rgb255([[255, 255, 255]])
    assert hybrid_palette(c, d).colours[0].hsv[2] == pytest.approx(np.sqrt(0.5), abs=1e-6)


# ------------------------------------------------------------------ style inputs
def house() -> House:
    sq = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
    return House(
        "h",
        (
            Room("k", ("kitchen",), sq),
            Room("b", ("bedroom",), sq),
            Room("kl", ("kitchen", "living_room"), sq),
        ),
    )


def library(tmp_path: Path) -> Path:
    lib = tmp_path / "lib"
    colours = {
        "warm": {"kitchen": (200, 60, 20), "living_room": (230, 200, 150), "bedroom": (150, 40, 40)},
        "cool": {"kitchen": (20, 60, 200), "living_room": (150, 200, 230), "bedroom": (40, 40, 150)},
    }
    for name, rooms in colours.items():
        (lib / name).mkdir(parents=True)
        for rt, rgb in rooms.items():
            save(flat(rgb), lib / name / f"{rt}_1.png")
    return lib


def test_template_library_and_multilabel(tmp_path: Path) -> None:
    lib = library(tmp_path)
    user = save(flat((30, 70, 190)), tmp_path / "mine.png")  # a bluish kitchen
    pals = target_palettes(house(), {"templates": str(lib), "rooms": {"kitchen": user}})
    assert set(pals) == {"k", "b", "kl"}
    assert pals["k"].to_json_dict()["colors"][0]["rgb"] == [30, 70, 190]  # the user's own image
    assert pals["b"].to_json_dict()["colors"][0]["rgb"] == [40, 40, 150]  # from the "cool" house
    expected = hybrid_palette(pals["k"], extract_palette(str(lib / "cool" / "living_room_1.png")))
    assert pals["kl"] == expected


def test_structured3d_layout(tmp_path: Path) -> None:
    scene = tmp_path / "s3d" / "scene_00000"
    for rid, rgb in (("1", (200, 10, 10)), ("2", (10, 200, 10))):
        d = scene / "2D_rendering" / rid / "panorama" / "full"
        d.mkdir(parents=True)
        save(flat(rgb), d / "rgb_rawlight.png")
    sem = [{"ID": 1, "type": "living room", "planeID": []}, {"ID": 2, "type": "kitchen", "planeID": []},
           {"ID": 3, "type": "door", "planeID": []}]
    (scene / "annotation_3d.json").write_text(json.dumps({"semantics": sem}))
    lib = load_templates(tmp_path / "s3d")
    assert sorted((t.house, t.room_type, t.room_id) for t in lib.images) == [
        ("scene_00000", "kitchen", "2"), ("scene_00000", "living_room", "1")]


def test_house_image_room_style_and_explicit_palette(tmp_path: Path) -> None:
    img = save(flat((10, 120, 10)), tmp_path / "green.png")
    h = house()
    pals = target_palettes(h, {"image": img, "per_type": False})
    assert all(p.to_json_dict()["colors"][0]["rgb"] == [10, 120, 10] for p in pals.values())
    red = save(flat((200, 0, 0)), tmp_path / "red.png")
    h2 = House("h2", (Room("b", ("bedroom",), h.rooms[0].polygon, style=red), h.rooms[0]))
    pals2 = target_palettes(h2, [[0, 0, 255], [255, 255, 255]])
    assert pals2["b"].to_json_dict()["colors"][0]["rgb"] == [200, 0, 0]
    assert len(pals2["k"]) == 2
    with pytest.raises(InputError, match="no style reference"):
        target_palettes(h, None)
    with pytest.raises(InputError, match="unknown room type"):
        StyleSpec.parse({"query_type": "garage"})
    with pytest.raises(InputError, match="0-255"):
        StyleSpec.parse([[300, 0, 0]])


def test_one_image_gives_per_type_palettes_from_the_embedded_library(tmp_path: Path) -> None:
    """The image stands for the living room; the kitchen and the bedroom take the palettes of the
    nearest corpus template house; the kitchen + living room mixes both (hybrid D); the sources
    say so."""
    from cpscene.style import target_palettes_with_sources
    from cpscene.style.library import corpus_template

    img = save(flat((10, 120, 10)), tmp_path / "green.png")
    h = house()
    pals, src = target_palettes_with_sources(h, img)
    tpl = corpus_template(extract_palette(img), "living_room", ("bedroom", "kitchen", "living_room"))
    assert tpl is not None
    assert src["k"] == {"kind": "template", "template": tpl.id, "template_room": tpl.rooms["kitchen"].id,
                        "room_type": "kitchen", "library": "corpus"}
    assert src["b"]["kind"] == "template" and src["b"]["template_room"] == tpl.rooms["bedroom"].id
    assert pals["k"] == tpl.rooms["kitchen"].palette and pals["b"] == tpl.rooms["bedroom"].palette
    assert pals["k"] != pals["b"]
    assert src["kl"]["kind"] == "hybrid"
    assert [s["room_type"] for s in src["kl"]["of"]] == ["kitchen", "living_room"]
    assert src["kl"]["of"][1] == {"kind": "image", "image": img, "room_type": "living_room"}
    assert pals["kl"] == hybrid_palette(pals["k"], extract_palette(img))
    # the query type moves the image to another type
    pals2, src2 = target_palettes_with_sources(h, {"image": img, "query_type": "bedroom"})
    assert src2["b"] == {"kind": "image", "image": img, "room_type": "bedroom"}
    assert pals2["b"].to_json_dict()["colors"][0]["rgb"] == [10, 120, 10]


# ------------------------------------------------------------------ CLI
def test_cli_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = save(blocks_image(), tmp_path / "b.png")
    out = tmp_path / "sw.svg"
    assert main(["palette", path, "--json", "-k", "3", "-o", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["colors"]) == 3
    assert abs(sum(c["weight"] for c in data["colors"]) - 1) < 1e-5
    assert all(len(c["rgb"]) == 3 and all(isinstance(x, int) for x in c["rgb"]) for c in data["colors"])
    assert out.read_text().lstrip().startswith("<?xml")
    assert main(["palette", str(tmp_path / "nope.png")]) == 2
    assert "nope.png" in capsys.readouterr().err


def test_literal_hybrid_pairs_colour_i_with_colour_i() -> None:
    """The printed D: colour i of p with colour i of q (both ordered by weight), RMS on h, s, v."""
    p = palette_from_rgb([(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)], [0.6, 0.4])  # red 0.6, blue 0.4
    q = palette_from_rgb([(0.0, 0.0, 1.0), (1.0, 0.0, 0.0)], [0.6, 0.4])  # blue 0.6, red 0.4
    lit = hybrid_palette(p, q, hue="linear", matching="ordered")
    hues = sorted(round(c.hsv[0], 6) for c in lit.colours)
    # red (h 0) with blue (h 2/3) twice: sqrt((0 + (2/3)^2) / 2) = 0.471405
    assert hues == [0.471405, 0.471405]
    matched = hybrid_palette(p, q)
    assert sorted(round(c.hsv[0], 6) for c in matched.colours) == [0.0, 0.666667]


def test_unshifted_g2_table_is_the_printed_cost() -> None:
    import math

    from cpscene.groups import _normalise

    g2 = {("a", "x"): 0.5, ("a", "y"): 0.0}
    assert _normalise(g2, 1e-5, shift=False) == {("a", "x"): -math.log(0.5 + 1e-5), ("a", "y"): -math.log(1e-5)}
    shifted = _normalise(g2, 1e-5)
    assert min(shifted.values()) == 0.0
