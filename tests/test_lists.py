"""GloVe / PPMI similarity, list splits, the category model, list problems, evaluate_lists."""

from __future__ import annotations

import numpy as np
import pytest
from _synthetic_corpus import SYNTHETIC_ANNOTATIONS, synthetic_corpus

from cpscene import lists
from cpscene.formulation import Formulation, ListParams
from cpscene.house import House, Room
from cpscene.problem import ListOption, ListProblem, ListRoom

SQUARE = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))


@pytest.fixture(scope="module")
def model() -> lists.CategoryModel:
    return lists.build_category_model(synthetic_corpus(), SYNTHETIC_ANNOTATIONS)


def test_split_list_by_hand() -> None:
    sub = [lists.Substitute("a", "b", 1.0, 0.0, 1.0)]
    assert lists.split_list(["a", "b", "c"], sub) == [("a", "c"), ("b", "c")]
    two = sub + [lists.Substitute("c", "d", 1.0, 0.0, 1.0)]
    got = lists.split_list(["a", "b", "c", "d"], two)
    assert sorted(got) == sorted([("a", "c"), ("a", "d"), ("b", "c"), ("b", "d")])
    assert lists.split_list(["a", "c"], sub) == [("a", "c")]


def test_cooccurrence_counts_rooms() -> None:
    co = lists.cooccurrence(synthetic_corpus())
    i, j = co.index("bed_single"), co.index("bed_double")
    assert co.counts[i, j] == 0 and co.df[i] == 4 and co.df[j] == 4
    assert co.counts[co.index("dresser"), co.index("bed_single")] == 4
    assert np.all(np.diag(co.counts) == 0)
    assert co.share("dresser", "side_table") == 1.0


def test_glove_is_deterministic_and_fits_structure() -> None:
    co = lists.cooccurrence(synthetic_corpus())
    a = lists.glove(co.counts)
    assert np.array_equal(a, lists.glove(co.counts))
    cos = lists.cosine_matrix(a)
    i, j = co.index("bed_single"), co.index("bed_double")
    # same contexts (dresser, side table), never together: paradigmatic neighbours
    assert cos[i, j] > cos[i, co.index("fridge")]


def test_ppmi_svd_identical_rows() -> None:
    x = np.array([[0, 0, 2, 2], [0, 0, 2, 2], [2, 2, 0, 1], [2, 2, 1, 0]], dtype=float)
    cos = lists.cosine_matrix(lists.ppmi_svd(x, dim=2))
    assert cos[0, 1] == pytest.approx(1.0)


def test_substitutes_threshold_and_fallback() -> None:
    pairs = [lists.Substitute("x_a", "x_b", 0.5, 0.0, 0.99), lists.Substitute("x_a", "y", 0.5, 0.0, 0.99)]
    coarse = {"x_a": "x", "x_b": "x", "y": "y"}
    found, how = lists.substitutes(pairs, ListParams(), coarse)
    assert how == "ppmi_svd_siblings" and [(s.a, s.b) for s in found] == [("x_a", "x_b")]
    assert lists.substitutes(pairs, ListParams(), coarse, fallback=False) == ([], "none")
    found, how = lists.substitutes(pairs, ListParams(similarity_threshold=0.4), coarse)
    assert how == "glove" and len(found) == 2
    # co-occurring pairs are never substitutes
    busy = [lists.Substitute("x_a", "x_b", 0.99, 0.5, 0.99)]
    assert lists.substitutes(busy, ListParams(), coarse)[0] == []


def test_synthetic_model_splits_beds(model: lists.CategoryModel) -> None:
    assert any({s.a, s.b} == {"bed_single", "bed_double"} for s in model.substitutes)
    variants = model.lists["bedroom"]
    assert len(variants) == 2
    assert {v for var in variants for v in var if v.startswith("bed")} == {"bed_single", "bed_double"}
    for var in variants:
        assert not {"bed_single", "bed_double"} <= set(var)
        assert "fridge" not in var


def test_theta_bounds(model: lists.CategoryModel) -> None:
    assert model.theta_min("fridge", ["kitchen"]) == 1
    assert model.theta_min("fridge", ["bedroom"]) == 0
    # two bed variants in one list: only the more probable one is required
    both = ["bed_single", "bed_double"]
    assert model.theta_min("bed_single", ["bedroom"], both) + model.theta_min("bed_double", ["bedroom"], both) == 1
    assert model.theta_min("bed_single", ["bedroom"], ["bed_single"]) == 1
    assert model.theta_max("side_table", ["bedroom"]) == 2
    assert model.theta_max("fridge", ["kitchen"]) == 1
    assert model.theta_max("sofa", ["bathroom"]) >= 1


def test_expectation_sum_and_normalised(model: lists.CategoryModel) -> None:
    cats = ["bed_single", "desk"]
    e = model.expectation(cats, ["bedroom", "study"])
    hand = sum(model.prob(c, t) * model.score(c, t) for c in cats for t in ("bedroom", "study"))
    assert e == pytest.approx(hand)
    norm = lists.CategoryModel(**{**model.__dict__, "multilabel": "normalised"})
    assert norm.expectation(cats, ["bedroom", "study"]) == pytest.approx(hand / 2)


def test_build_list_problem_hybrid_required_forbidden(model: lists.CategoryModel) -> None:
    house = House("h", (
        Room("a", ("bedroom",), SQUARE),
        Room("b", ("bedroom", "study"), SQUARE),
        Room("c", ("bedroom",), SQUARE, required=("sofa",), forbidden=("dresser",)),
    ))
    lp = lists.build_list_problem(house, Formulation(), model)
    assert [r.room_id for r in lp.rooms] == ["a", "b", "c"]
    assert len(lp.rooms[0].options) == 2
    nb = len(model.lists["bedroom"]) * len(model.lists["study"])
    assert len(lp.rooms[1].options) == nb
    for o in lp.rooms[1].options:
        assert "desk" in o.categories
        assert o.score == pytest.approx(model.expectation(o.categories, ["bedroom", "study"]))
    for o in lp.rooms[2].options:
        assert "sofa" in o.categories and "dresser" not in o.categories


def _tiny(lam: float = 1.0, h2: str = "jaccard") -> ListProblem:
    f = Formulation().replace(**{"weights.lambda": lam, "h.h2": h2})
    a = ListOption("v0", ("bed_double", "side_table"), 2.0)
    b = ListOption("v1", ("bed_single", "side_table"), 1.8)
    k = ListOption("k0", ("fridge",), 1.0)
    return ListProblem("tiny", (
        ListRoom("r1", ("bedroom",), (a, b)),
        ListRoom("r2", ("bedroom",), (a, b)),
        ListRoom("k", ("kitchen",), (k,)),
    ), f)


def test_evaluate_lists_by_hand() -> None:
    lp = _tiny()
    same = lists.evaluate_lists(lp, {"r1": "v0", "r2": "v0", "k": "k0"})
    assert same == {"H1": 5.0, "H2": 0.0, "H": 5.0, "lambda": 1.0}
    diff = lists.evaluate_lists(lp, {"r1": "v0", "r2": "v1", "k": "k0"})
    assert diff["H1"] == pytest.approx(4.8)
    assert diff["H2"] == pytest.approx(2.0 / 3.0)  # |{side_table}| / |3 categories|
    assert diff["H"] == pytest.approx(4.8 + 2.0 / 3.0)
    paper = lists.evaluate_lists(_tiny(h2="paper"), {"r1": "v0", "r2": "v1", "k": "k0"})
    assert paper["H1"] == pytest.approx(1.0) and paper["H2"] == pytest.approx(3.8)


def test_enumerator_lambda_effect() -> None:
    choice0, _ = lists.enumerate_lists(_tiny(lam=0.0))
    assert choice0["r1"] == choice0["r2"] == "v0"
    choice1, val = lists.enumerate_lists(_tiny(lam=1.0))
    assert choice1["r1"] != choice1["r2"]
    assert val == lists.integer_objective(_tiny(lam=1.0), choice1)


def test_jaccard_distance() -> None:
    assert lists.jaccard_distance(["a", "b"], ["a", "b"]) == 0.0
    assert lists.jaccard_distance(["a"], ["b"]) == 1.0
    assert lists.jaccard_distance([], []) == 0.0


def test_packaged_lists_split_beds() -> None:
    m = lists.category_model()
    assert m.similarity_method in ("glove", "ppmi_svd_siblings")
    beds = [{c for c in v if c.startswith("bed_")} for v in m.lists["bedroom"]]
    assert len(beds) >= 2 and all(len(b) == 1 for b in beds)
    for label in ("kitchen", "bathroom", "study"):
        anchor = {"kitchen": "fridge", "bathroom": "toilet", "study": "desk"}[label]
        assert all(any(m.coarse[c] == anchor for c in v) for v in m.lists[label])
    assert lists.category_model() is m


def test_expectation_does_not_depend_on_the_hash_seed() -> None:
    """E(L, R) and the H2 distance sum floats over categories in a fixed order (a set's order varies
    with PYTHONHASHSEED and changed the last bits, hence ties, between runs)."""
    import subprocess
    import sys

    code = (
        "from cpscene.lists import CategoryModel\n"
        "cats = [f'c{i}' for i in range(40)]\n"
        "p = {'a': {c: 1.0 / (3 + i) for i, c in enumerate(cats)}}\n"
        "s = {'a': {c: 1.0 + (i % 5) / 7 for i, c in enumerate(cats)}}\n"
        "m = CategoryModel(False, p, s, {}, {}, {})\n"
        "print(repr(m.expectation(cats, ['a'])))\n"
        "from cpscene.lists import expectation_distance\n"
        "from cpscene.problem import ListOption\n"
        "a = ListOption('a', tuple(cats[:30]), 1.0, tuple((c, 1.0 / (7 + i)) for i, c in enumerate(cats[:30])))\n"
        "b = ListOption('b', tuple(cats[20:]), 1.0, tuple((c, 1.0 / (5 + i)) for i, c in enumerate(cats[20:])))\n"
        "print(repr(expectation_distance(a, b)))\n"
    )
    outs = {
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env={"PYTHONHASHSEED": str(seed)}).stdout
        for seed in (1, 2, 3, 4, 5)
    }
    assert len(outs) == 1, outs
