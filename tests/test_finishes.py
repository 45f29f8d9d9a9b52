"""The finish library: Munsell conversion, library shape, material-name coverage."""

from __future__ import annotations

import colorsys

import pytest

from cpscene.data.finish_table import FINISH_LIBRARY, finish_for, munsell_to_colour, tone_of
from cpscene.finishes import load_finishes
from cpscene.vocab import MATERIAL_CLASSES


def test_munsell_known_value() -> None:
    import colour

    # colour-science documents munsell_colour_to_xyY("4.2YR 8.1/5.3") = (0.38737, 0.35752, 0.59362)
    xyy = colour.munsell_colour_to_xyY("4.2YR 8.1/5.3")
    assert list(xyy) == pytest.approx([0.3873694, 0.3575166, 0.59362], abs=1e-5)
    c = munsell_to_colour("4.2YR 8.1/5.3")
    r, g, b = c["rgb"]
    assert r > g > b  # a light orange-yellow-red
    assert c["lab"][0] == pytest.approx(81.0, abs=1.5)  # Munsell value 8.1 ~ L* 81


def test_munsell_neutral_is_grey() -> None:
    c = munsell_to_colour("N5")
    r, g, b = c["rgb"]
    assert r == pytest.approx(g, abs=0.01) and g == pytest.approx(b, abs=0.01)
    assert c["lab"][1] == pytest.approx(0.0, abs=1.0) and c["lab"][2] == pytest.approx(0.0, abs=1.0)
    assert c["hsv"] == pytest.approx(list(colorsys.rgb_to_hsv(r, g, b)))


def test_library_shape() -> None:
    fins = load_finishes()
    assert set(fins.classes()) == set(MATERIAL_CLASSES)
    for cls in MATERIAL_CLASSES:
        n = len(fins.by_class(cls))
        assert 5 <= n <= 10, cls
    for f in fins:
        assert all(0.0 <= v <= 1.0 for v in f.colour.rgb)
        assert all(0.0 <= v <= 1.0 for v in f.colour.hsv)
    assert len({f.name for f in fins}) == len(fins)


def test_tone_keywords() -> None:
    assert tone_of("LightWoodCounters3") == ("light", "light")
    assert tone_of("BlackFabirc") == ("black", "black")
    assert tone_of("Textured") is None  # "red" must be a whole token
    assert tone_of("WoodFloorsCrossRED") == ("red", "red")
    assert finish_for("DarkWoodSmooth2", "wood") == ("wood_dark_walnut", "keyword:dark")
    assert finish_for("Wood", "wood") == (FINISH_LIBRARY["wood"][0][0], "default")


def test_every_thor_name_maps() -> None:
    fins = load_finishes()
    mm = fins.material_map
    assert len(mm) >= 954  # 953 material-database names + GreenWood
    assert "GreenWood" in mm and mm["GreenWood"].cls == "wood"
    names = {f.name: f for f in fins}
    for m in mm.values():
        assert m.cls in MATERIAL_CLASSES
        assert names[m.finish].cls == m.cls
        assert m.rule == "default" or m.rule.startswith("keyword:")
