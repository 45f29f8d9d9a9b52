"""Tests of cpscene.groups: CSR tests, spatial groups, material statistics, G2 cost tables."""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cpscene import groups
from cpscene.corpus import Corpus, Document, ObjectRecord
from cpscene.finishes import Finish, Finishes, MaterialMapping
from cpscene.formulation import G2Params
from cpscene.problem import Colour

# ------------------------------------------------------------------ fixtures
GREY = Colour((0.5, 0.5, 0.5), (0.0, 0.0, 0.5), (53.0, 0.0, 0.0))


def _finish(name: str, cls: str, tone: str) -> Finish:
    return Finish(name, cls, tone, "", GREY)


LIBRARY = Finishes(
    finishes=(
        _finish("wood_dark", "wood", "dark"),
        _finish("wood_dark_b", "wood", "dark"),
        _finish("wood_light", "wood", "light"),
        _finish("fabric_grey", "fabric", "grey"),
        _finish("fabric_red", "fabric", "red"),
    ),
    material_map={
        "DarkWood": MaterialMapping("wood", "wood_dark", "keyword:dark"),
        "DarkWood2": MaterialMapping("wood", "wood_dark_b", "keyword:dark"),
        "LightWood": MaterialMapping("wood", "wood_light", "keyword:light"),
        "GreyFabric": MaterialMapping("fabric", "fabric_grey", "keyword:grey"),
        "RedFabric": MaterialMapping("fabric", "fabric_red", "keyword:red"),
    },
)


def _obj(cat: str, x: float, z: float, w: float = 1.0, d: float = 0.6, yaw: float = 0.0,
         materials: tuple[tuple[str, str], ...] = ()) -> ObjectRecord:
    return ObjectRecord(cat, cat, f"{cat}_asset", (w, d), (x, z), yaw, True, materials)


def _synthetic_corpus(n_rooms: int = 14, seed: int = 1) -> Corpus:
    """5 x 5 m rooms: a desk anywhere, a chair touching its front, a lamp anywhere.

    The desk and the chair share a (random) wood tone; the lamp's tone is independent.
    """
    rng = np.random.default_rng(seed)
    docs = []
    for i in range(n_rooms):
        dx, dz = rng.uniform(0.8, 4.2, size=2)
        lx, lz = rng.uniform(0.3, 4.7, size=2)
        wood = ("wood", "DarkWood" if rng.random() < 0.5 else "LightWood")
        lamp_wood = ("wood", "DarkWood" if rng.random() < 0.5 else "LightWood")
        objs = (
            _obj("desk", dx, dz, 1.2, 0.6, materials=(wood,)),
            _obj("chair", dx, dz + 0.3 + 0.25, 0.5, 0.5, materials=(wood, ("fabric", "GreyFabric"))),
            _obj("floor_lamp", lx, lz, 0.4, 0.4, materials=(lamp_wood,)),
            # corner anchors fix the object extent to the whole room
            _obj("house_plant", 0.2, 0.2, 0.4, 0.4),
            _obj("house_plant", 4.8, 4.8, 0.4, 0.4),
        )
        docs.append(Document(f"Room{i}", "ithor", ("study",), False, 25.0, (), objs))
    return Corpus(tuple(docs))


SYN = _synthetic_corpus()
SIMS = 199


def _row(rows: list[dict], a: str, b: str) -> dict:
    for r in rows:
        if tuple(r["pair"]) == (a, b):
            return r
    raise AssertionError(f"pair {a}->{b} not in the table")


# ------------------------------------------------------------- geometry units
def test_gaps_hand_checked() -> None:
    a = np.array([[0.0, 0.0, 0.5, 0.5, 0.0]])
    # B boxes: touching, 1 m right, diagonal offset 3-4-5
    bx, bz = np.array([1.0, 2.0, 4.0]), np.array([0.0, 0.0, 5.0])
    h = np.array([0.5, 0.5, 0.5])
    g = groups._gaps(a, bx, bz, h, h)
    assert g[0] == pytest.approx([0.0, 1.0, math.hypot(3.0, 4.0)])


def test_nearest_offset_in_frame() -> None:
    # A rotated by 90 degrees: a B straight along world +x is longitudinal in A's frame
    a = np.array([[0.0, 0.0, 0.5, 0.5, math.radians(90.0)]])
    gap, idx, off = groups._nearest(a, np.array([3.0]), np.array([0.0]), np.array([0.5]), np.array([0.5]))
    assert gap[0] == pytest.approx(2.0) and idx[0] == 0
    assert off[0] == pytest.approx([0.0, 3.0], abs=1e-9)


def test_window_matches_area() -> None:
    doc = SYN.documents[0]
    room = groups._rooms(Corpus((doc,)), "ithor")[0]
    x0, x1, z0, z1 = room.window
    assert (x1 - x0) * (z1 - z0) == pytest.approx(max(25.0, 5.5 * 5.5), rel=1e-6)


# -------------------------------------------------------- CSR on synthetic data
def test_planted_pair_passes_random_pair_fails() -> None:
    rows = groups.group_table(SYN, simulations=SIMS)
    tight = _row(rows, "desk", "chair")
    assert tight["passes"] and tight["R"] < 0.3 and tight["p_R"] < 0.05
    loose = _row(rows, "desk", "floor_lamp")
    assert not loose["passes"] and loose["R"] > 0.6
    assert ("chair", "desk") in groups.grouped_pairs(SYN, simulations=SIMS)
    assert ("desk", "floor_lamp") not in groups.grouped_pairs(SYN, simulations=SIMS)
    assert frozenset({"chair", "desk"}) in groups.spatial_groups(SYN, simulations=SIMS)


def test_min_rooms_filter() -> None:
    small = Corpus(SYN.documents[: groups.MIN_ROOMS - 1])
    assert groups.group_table(small, simulations=SIMS) == []


def test_deterministic_and_seeded() -> None:
    copy = Corpus(tuple(SYN.documents))  # equal content, different object: recomputed
    a = groups.group_table(SYN, simulations=SIMS)
    b = groups.group_table(copy, simulations=SIMS)
    assert a == b
    c = groups.group_table(copy, seed=7, simulations=SIMS)
    assert [r["pair"] for r in c] == [r["pair"] for r in a]
    assert any(r["gap_null"] != s["gap_null"] for r, s in zip(a, c, strict=True))


def test_format_table_lists_every_row() -> None:
    rows = groups.group_table(SYN, simulations=SIMS)
    text = groups.format_group_table(rows)
    assert len(text.splitlines()) == len(rows) + 2
    assert "desk -> chair" in text


def test_bad_source() -> None:
    from cpscene.errors import InputError

    with pytest.raises(InputError):
        groups.group_table(SYN, source="suncg")


def test_pass_rule() -> None:
    assert groups.passes_rule(0.5, 0.01, []) == "proximity"
    assert groups.passes_rule(0.5, 0.2, [(0.5, 0.005, 1.0)]) == "relative"
    assert groups.passes_rule(0.9, 0.01, [(0.5, 0.005, 2.0)]) == ""  # gap too large
    assert groups.passes_rule(0.9, 0.5, [(None, None, 0.1)]) == ""


def test_components() -> None:
    pairs = frozenset({("a", "b"), ("b", "c"), ("d", "e")})
    assert groups.components(pairs) == (frozenset("abc"), frozenset("de"))
    assert groups.components(pairs, ["a", "c", "d", "e"]) == (frozenset("de"),)


# -------------------------------------------------------- material statistics
def test_material_counts_hand_checked() -> None:
    stats = groups.material_stats(SYN, LIBRARY, level="tone")
    ww = stats.pair[("chair", "desk")][("wood", "wood")]
    # every matched chair shares the desk's wood tone
    assert sum(ww.values()) == len(SYN)
    assert all(a == b for a, b in ww)
    fw = stats.pair[("chair", "desk")][("fabric", "wood")]
    assert {a for a, _ in fw} == {"grey"}
    assert stats.domain["wood"] == ("dark", "light")
    finish = groups.material_stats(SYN, LIBRARY, level="finish")
    assert finish.domain["wood"] == ("wood_dark", "wood_dark_b", "wood_light")


def test_g2_values_hand_checked() -> None:
    stats = groups.material_stats(SYN, LIBRARY, level="tone")
    params = G2Params(smoothing=0.5)
    ww = stats.pair[("chair", "desk")][("wood", "wood")]
    n_dark = ww.get(("dark", "dark"), 0)
    wood = LIBRARY.by_class("wood")
    g2 = groups.g2_values("chair", "desk", "wood", "wood", wood, wood, params, stats=stats)
    total = len(SYN) + 0.5 * 4
    assert g2[("wood_dark", "wood_dark_b")] == pytest.approx((n_dark + 0.5) / total)
    assert g2[("wood_dark", "wood_light")] == pytest.approx(0.5 / total)
    # reversed category order transposes the table
    g2r = groups.g2_values("desk", "chair", "wood", "wood", wood, wood, params, stats=stats)
    assert g2r[("wood_light", "wood_dark")] == pytest.approx(g2[("wood_dark", "wood_light")])


def test_cost_table_normalised_and_prefers_matching_tones() -> None:
    stats = groups.material_stats(SYN, LIBRARY, level="tone")
    wood = LIBRARY.by_class("wood")
    cost = groups.g2_cost_table("chair", "desk", "wood", "wood", wood, wood, G2Params(), stats=stats)
    assert min(cost.values()) == 0.0 and all(v >= 0 for v in cost.values())
    assert cost[("wood_dark", "wood_light")] > cost[("wood_dark", "wood_dark")]
    assert cost[("wood_light", "wood_dark")] > cost[("wood_light", "wood_light")]


def test_fallback_order() -> None:
    stats = groups.material_stats(SYN, LIBRARY, level="tone")
    _, origin = stats.counts("chair", "desk", "wood", "wood")
    assert origin == "pair"
    _, origin = stats.counts("bed", "side_table", "wood", "wood")
    assert origin == "pooled"
    _, origin = stats.counts("bed", "side_table", "glass", "stone")
    assert origin == "none"


def test_magic_decorator_binary() -> None:
    wood = LIBRARY.by_class("wood")
    p = G2Params(variant="magic_decorator", xi=1e-5)
    cost = groups.g2_cost_table("bed", "dresser", "wood", "wood", wood, wood, p)
    assert cost[("wood_dark", "wood_dark")] == 0.0
    assert cost[("wood_dark", "wood_light")] == pytest.approx(math.log((1 + 1e-5) / 1e-5))
    # same tone but a different finish is still "different" for the binary rule
    assert cost[("wood_dark", "wood_dark_b")] > 0
    assert groups.g2_cost_table("bed", "dresser", "wood", "fabric", wood, LIBRARY.by_class("fabric"), p) == {}


@settings(max_examples=25, deadline=None)
@given(
    counts=st.dictionaries(
        st.tuples(st.sampled_from(["dark", "light"]), st.sampled_from(["dark", "light"])),
        st.integers(0, 50), max_size=4,
    ),
    smoothing=st.floats(0.0, 3.0),
    xi=st.floats(1e-9, 0.5),
)
def test_cost_tables_non_negative_min_zero(counts: dict, smoothing: float, xi: float) -> None:
    stats = groups.MaterialStats(
        level="tone", pair={("a", "b"): {("wood", "wood"): counts}}, room={}, pooled={},
        domain={"wood": ("dark", "light")}, matched={},
    )
    wood = LIBRARY.by_class("wood")
    cost = groups.g2_cost_table("a", "b", "wood", "wood", wood, wood, G2Params(xi=xi, smoothing=smoothing),
                                stats=stats)
    assert len(cost) == 9
    assert min(cost.values()) == 0.0
    assert all(v >= 0 and math.isfinite(v) for v in cost.values())


# ------------------------------------------------------------ room group pairs
def test_group_pairs_for_room_weights() -> None:
    stats = groups.material_stats(SYN, LIBRARY, level="tone")
    pairs = frozenset({("chair", "desk"), ("chair", "dining_table"), ("bed", "side_table")})
    by_cls = {"wood": LIBRARY.by_class("wood"), "fabric": LIBRARY.by_class("fabric")}
    classes = {"chair": ["wood", "fabric"], "desk": ["wood"], "dining_table": ["wood"], "bed": ["wood"],
               "side_table": ["wood"], "floor_lamp": ["metal"]}
    out = groups.group_pairs_for_room(["desk", "chair", "dining_table", "bed", "side_table", "floor_lamp"],
                                      classes, by_cls, G2Params(), pairs=pairs, stats=stats)
    got = {(g.cat_a, g.cat_b): g for g in out}
    assert set(got) == set(pairs)
    assert got[("chair", "desk")].weight == pytest.approx(1 / 3)  # group of 3 categories
    assert got[("bed", "side_table")].weight == pytest.approx(1.0)
    assert set(got[("chair", "desk")].cost) == {("wood", "wood"), ("fabric", "wood")}
    for g in out:
        for tab in g.cost.values():
            assert min(tab.values()) == 0.0
    # a room without the partner has no pair
    assert groups.group_pairs_for_room(["desk", "bed"], classes, by_cls, G2Params(), pairs=pairs,
                                       stats=stats) == ()


def test_group_pairs_magic_decorator() -> None:
    by_cls = {"wood": LIBRARY.by_class("wood"), "fabric": LIBRARY.by_class("fabric")}
    classes = {"bed": ["wood", "fabric"], "dresser": ["wood"], "sofa": ["fabric"]}
    out = groups.group_pairs_for_room(["bed", "dresser", "sofa"], classes, by_cls,
                                      G2Params(variant="magic_decorator"))
    got = {(g.cat_a, g.cat_b): g for g in out}
    assert set(got) == {("bed", "dresser"), ("bed", "sofa")}
    assert all(g.weight == pytest.approx(1 / 3) for g in out)
    assert set(got[("bed", "dresser")].cost) == {("wood", "wood")}


# ----------------------------------------------------------------- real corpus
def _have_data() -> bool:
    d = resources.files("cpscene.data")
    return d.joinpath("corpus.json").is_file() and d.joinpath("finishes.json").is_file()


real = pytest.mark.skipif(not _have_data(), reason="packaged cpscene/data/corpus.json or finishes.json absent "
                                                   "(run `cpscene data build`)")


@pytest.fixture(scope="module")
def real_pairs() -> frozenset[tuple[str, str]]:
    return groups.grouped_pairs()  # one cached computation for the module


@real
@pytest.mark.parametrize("pair", [("television", "tv_stand"), ("chair", "desk"), ("chair", "dining_table"),
                                  ("bed", "side_table"), ("coffee_table", "sofa")])
def test_real_expected_pairs_pass(real_pairs: frozenset[tuple[str, str]], pair: tuple[str, str]) -> None:
    assert pair in real_pairs


@real
@pytest.mark.parametrize("pair", [("bed", "desk"), ("dining_table", "sofa")])
def test_real_controls_fail(real_pairs: frozenset[tuple[str, str]], pair: tuple[str, str]) -> None:
    rows = {tuple(r["pair"]): r for r in groups.group_table()}
    assert pair in rows, "control pair not tested (too few rooms)"
    assert pair not in real_pairs
    assert rows[pair]["R"] > 1.0


@real
def test_real_cost_tables(real_pairs: frozenset[tuple[str, str]]) -> None:
    from cpscene.finishes import load_finishes

    lib = load_finishes()
    wood = lib.by_class("wood")
    cost = groups.g2_cost_table("bed", "side_table", "wood", "wood", wood, wood, G2Params())
    assert len(cost) == len(wood) ** 2
    assert min(cost.values()) == 0.0 and all(v >= 0 for v in cost.values())
