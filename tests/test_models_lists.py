"""The CP-SAT list model against exhaustive enumeration."""

from __future__ import annotations

import dataclasses
import itertools
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cpscene import lists
from cpscene.formulation import Formulation
from cpscene.house import House, Room
from cpscene.listform import category_form, form_objective
from cpscene.models.lists import (
    COMB2_DENSE,
    LIST_TOLERANCE,
    certifying_resolution,
    comb2_points,
    components,
    list_certificate,
    solve_lists,
)
from cpscene.problem import ListOption, ListProblem, ListRoom

SQUARE = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
POOL = ("a", "b", "c", "d", "e", "f")
LABELS = ("bedroom", "kitchen", "bathroom")


def random_problem(seed: int, lam: float, h2: str, contributions: bool = False) -> ListProblem:
    """1-4 rooms (some repeated: equal labels and options), 1-3 options each. With
    ``contributions`` every category has a per-room value and an option's score is their sum
    (as cpscene's lists): the category form of the list model applies to ``expectation``."""
    rng = random.Random(seed)
    rooms = []
    for k in range(rng.randint(1, 4)):
        if rooms and rng.random() < 0.3:
            rooms.append(ListRoom(f"r{k}", rooms[-1].labels, rooms[-1].options))
            continue
        labels = tuple(sorted(rng.sample(LABELS, rng.randint(1, 2))))
        value = {c: round(rng.uniform(-0.3, 1.0), 3) for c in POOL}  # negative: the exact-product branches
        opts = []
        for o in range(rng.randint(1, 3)):
            cats = tuple(sorted(rng.sample(POOL, rng.randint(1, 4))))
            if contributions:
                contrib = tuple((c, value[c]) for c in cats)
                opts.append(ListOption(f"o{o}", cats, sum(v for _, v in contrib), contrib))
            else:
                opts.append(ListOption(f"o{o}", cats, round(rng.uniform(0.0, 3.0), 3)))
        rooms.append(ListRoom(f"r{k}", labels, tuple(opts)))
    f = Formulation().replace(**{"weights.lambda": lam, "h.h2": h2})
    # the variant rule: some pairs of the pool may not share a room (every room keeps an option
    # without them, as cpscene's lists always do)
    conflicts = (("a", "b"),) if rng.random() < 0.5 else (("a", "b"), ("c", "d"))
    rooms = [
        ListRoom(r.room_id, r.labels, r.options + (ListOption("plain", ("z",), 0.25, (("z", 0.25),)),))
        for r in rooms
    ]
    return ListProblem(f"rand{seed}", tuple(rooms), f, conflicts=conflicts)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), lam=st.sampled_from([0.0, 0.5, 1.0, 3.0]),
       h2=st.sampled_from(["expectation", "distinct", "jaccard", "paper"]), contributions=st.booleans())
def test_cpsat_equals_enumeration(seed: int, lam: float, h2: str, contributions: bool) -> None:
    lp = random_problem(seed, lam, h2, contributions)
    sol = solve_lists(lp)
    choice, best = lists.enumerate_lists(lp, sol.resolution)
    assert sol.optimal
    assert sol.objective_units == best == lists.integer_objective(lp, sol.choice, sol.resolution)
    assert sol.bound_units == best
    ev = lists.evaluate_lists(lp, sol.choice)
    assert sol.objective == pytest.approx(ev["H"]) and ev["H1"] == sol.H1 and ev["H2"] == sol.H2
    # the new constraints: no chosen option holds a conflicting pair
    for r in lp.rooms:
        assert not lp.option_conflicts(next(o for o in r.options if o.id == sol.choice[r.room_id]))
    # the certificate is on the exact H: the exhaustive exact optimum lies under the certified
    # bound, and the answer is within the tolerance of it
    exact_best = max(
        lists.evaluate_lists(lp, {r.room_id: o.id for r, o in zip(lp.rooms, combo, strict=True)})["H"]
        for combo in itertools.product(*([o for o in r.options if not lp.option_conflicts(o)] for r in lp.rooms))
    )
    assert ev["H"] <= exact_best + 1e-12 <= sol.certified_bound + 1e-9
    assert sol.gap_abs == pytest.approx(sol.certified_bound - ev["H"], abs=1e-12)
    assert exact_best - ev["H"] <= LIST_TOLERANCE * abs(ev["H"]) + 1e-12


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), lam=st.sampled_from([0.0, 1.0, 3.0]),
       h2=st.sampled_from(["expectation", "distinct"]))
def test_category_form_is_h(seed: int, lam: float, h2: str) -> None:
    """The category form's exact value is H of every choice, and applies exactly when the
    options carry contributions that sum to their scores."""
    lp = random_problem(seed, lam, h2, contributions=True)
    form = category_form(lp)
    assert form is not None
    assert category_form(random_problem(seed, lam, "jaccard", contributions=True)) is None
    for combo in itertools.islice(itertools.product(*(range(len(r.options)) for r in lp.rooms)), 50):
        choice = {r.room_id: r.options[i].id for r, i in zip(lp.rooms, combo, strict=True)}
        assert form_objective(lp, form, combo, None) == pytest.approx(lists.evaluate_lists(lp, choice)["H"], abs=1e-9)
        units = lists.integer_objective(lp, choice, 1000)
        assert abs(units / 1000 - lists.evaluate_lists(lp, choice)["H"]) <= lists.rounding_error(lp, 1000) + 1e-12


def test_certificate_bounds_the_exact_h_from_the_rounding_error() -> None:
    """At a coarse resolution the rounding error is visible: the certified bound is the
    integer bound plus the summed worst rounding error, and it still lies above the exact H."""
    lp = random_problem(3, 1.0, "expectation")
    err = lists.rounding_error(lp, 10)
    assert err > 0
    cert = list_certificate(5.0, 52, 10, err)
    assert cert["certified_bound"] == pytest.approx(5.2 + err)
    assert cert["gap_rel"] == pytest.approx((0.2 + err) / 5.0)
    assert certifying_resolution(lp) >= lp.formulation.h.resolution
    res = certifying_resolution(lp)
    assert lists.rounding_error(lp, res) <= lists.rounding_error(lp, lp.formulation.h.resolution)


def test_conflicting_options_are_never_chosen() -> None:
    f = Formulation()
    both = ListOption("both", ("desk_compact", "desk_large", "bed_double"), 5.0)
    one = ListOption("one", ("desk_large", "bed_double"), 1.0)
    lp = ListProblem("c", (ListRoom("b", ("bedroom",), (both, one)),), f, conflicts=(("desk_compact", "desk_large"),))
    assert solve_lists(lp).choice == {"b": "one"}
    assert lists.enumerate_lists(lp)[0] == {"b": "one"}


def test_packaged_lists_hold_one_variant_per_category() -> None:
    """Every option of every room type and label pair respects the corpus rule."""
    from cpscene.rules import packaged_rules

    model = lists.category_model()
    rules = packaged_rules()
    for labels in [(t,) for t in model.lists] + [("living_room", "dining_room"), ("kitchen", "dining_room"),
                                                 ("study", "bedroom"), ("living_room", "bedroom")]:
        for o in lists.room_options(model, labels):
            assert not rules.conflicts(o.categories), (labels, o.id)


def _two_bedrooms(lam: float, h2: str = "jaccard") -> ListProblem:
    f = Formulation().replace(**{"weights.lambda": lam, "h.h2": h2})
    a = ListOption("double", ("bed_double", "side_table", "dresser"), 2.0)
    b = ListOption("single", ("bed_single", "side_table", "dresser"), 1.9)
    return ListProblem("two", (ListRoom("b1", ("bedroom",), (a, b)), ListRoom("b2", ("bedroom",), (a, b))), f)


def test_lambda_zero_same_lambda_one_different() -> None:
    s0 = solve_lists(_two_bedrooms(0.0))
    assert s0.choice == {"b1": "double", "b2": "double"} and s0.H2 == 0.0
    s1 = solve_lists(_two_bedrooms(1.0))
    assert s1.choice["b1"] != s1.choice["b2"]
    assert pytest.approx(0.5) == s1.H2  # Jaccard distance: 2 of 4 categories differ
    assert s1.objective == pytest.approx(3.9 + 0.5)


def test_expectation_h2_values_the_differing_categories() -> None:
    s0 = solve_lists(_two_bedrooms(0.0, "expectation"))
    assert s0.choice == {"b1": "double", "b2": "double"} and s0.H2 == 0.0
    s1 = solve_lists(_two_bedrooms(1.0, "expectation"))
    assert s1.choice["b1"] != s1.choice["b2"]
    # no contributions given: each category carries an equal share of its option's score
    assert s1.H2 == pytest.approx(0.5 * (2.0 / 3 + 1.9 / 3))


def test_packaged_two_bedrooms_split_at_lambda_one() -> None:
    """With the default (distinct) H2 the paper's lambda = 1 diversifies two bedrooms."""
    house = House("two-bed", (Room("b1", ("bedroom",), SQUARE), Room("b2", ("bedroom",), SQUARE)))
    s0 = solve_lists(lists.build_list_problem(house, Formulation().replace(**{"weights.lambda": 0.0})))
    assert s0.choice["b1"] == s0.choice["b2"]
    s1 = solve_lists(lists.build_list_problem(house, Formulation()))
    assert s1.choice["b1"] != s1.choice["b2"] and s1.H2 > 0


def _two_bathrooms(h2: str) -> ListProblem:
    """Two bathrooms; the second option drops the cheapest category, the third two."""
    f = Formulation().replace(**{"h.h2": h2})
    value = {"toilet": 1.0, "side_table": 0.1, "plant": 0.02}

    def opt(oid: str, cats: tuple[str, ...]) -> ListOption:
        return ListOption(oid, cats, sum(value[c] for c in cats), tuple((c, value[c]) for c in cats))

    opts = (opt("full", ("toilet", "side_table", "plant")), opt("no_plant", ("toilet", "side_table")),
            opt("toilet", ("toilet",)))
    return ListProblem("baths", (ListRoom("a", ("bathroom",), opts), ListRoom("b", ("bathroom",), opts)), f)


def test_distinct_h2_splits_two_rooms_at_the_cheapest_difference() -> None:
    """Expectation H2: dropping the plant from one of two rooms loses 0.02 of H1 and wins
    0.01 of H2, so both keep the full list. Distinct H2: a difference also wins one mean
    category of the full list (1.12 / 3), so one room drops the plant, and no more (dropping
    the side table as well costs 0.1 and wins 0.05)."""
    same = solve_lists(_two_bathrooms("expectation"))
    assert same.choice == {"a": "full", "b": "full"} and same.objective == pytest.approx(2.24)
    lp = _two_bathrooms("distinct")
    diff = solve_lists(lp)
    assert sorted(diff.choice.values()) == ["full", "no_plant"]
    assert diff.H2 == pytest.approx(0.01 + 1.12 / 3)
    assert diff.objective == pytest.approx(2.22 + 0.01 + 1.12 / 3) and diff.optimal
    assert category_form(lp) is not None  # the fast form, not the pairwise one
    assert lists.enumerate_lists(lp, diff.resolution)[1] == diff.objective_units


def test_packaged_two_bathrooms_split_with_the_default_h2() -> None:
    house = House("two-bath", (Room("a", ("bathroom",), SQUARE), Room("b", ("bathroom",), SQUARE)))
    old = solve_lists(lists.build_list_problem(house, Formulation().replace(**{"h.h2": "expectation"})))
    assert old.categories["a"] == old.categories["b"]
    new = solve_lists(lists.build_list_problem(house, Formulation()))
    assert set(new.categories["a"]) != set(new.categories["b"]) and new.optimal
    # they differ in one optional category; both keep the toilet
    assert len(set(new.categories["a"]) ^ set(new.categories["b"])) == 1
    assert all("toilet" in c for c in new.categories.values())


def test_packaged_two_bedrooms_split_above_break_even_lambda() -> None:
    house = House("two-bed", (Room("b1", ("bedroom",), SQUARE), Room("b2", ("bedroom",), SQUARE)))
    jac = Formulation().replace(**{"h.h2": "jaccard"})
    lp0 = lists.build_list_problem(house, jac.replace(**{"weights.lambda": 0.0}))
    opts = sorted(lp0.rooms[0].options, key=lambda o: -o.score)
    assert len(opts) >= 2
    s0 = solve_lists(lp0)
    assert s0.choice["b1"] == s0.choice["b2"] == opts[0].id
    # splitting pays once lambda * d_J(best, second) exceeds their score difference
    gap = opts[0].score - opts[1].score
    d = lists.jaccard_distance(opts[0].categories, opts[1].categories)
    lam = gap / d + 0.1
    lp = lists.build_list_problem(house, jac.replace(**{"weights.lambda": lam}))
    # the pairwise form over the 88 bedroom variants: about 10 s to prove on a loaded machine
    s = solve_lists(lp, time_limit=60.0)
    assert s.status == "OPTIMAL"
    assert s.choice["b1"] != s.choice["b2"]
    assert s.objective >= lists.evaluate_lists(lp, s0.choice)["H"]


def test_no_option_is_infeasible() -> None:
    from cpscene.errors import InfeasibleError

    lp = ListProblem("empty", (ListRoom("r", ("bedroom",), ()),))
    with pytest.raises(InfeasibleError):
        solve_lists(lp)


@pytest.mark.parametrize("limit", [0.0, -1.0, float("nan")])
def test_bad_time_limit_is_input_error(limit: float) -> None:
    from cpscene.errors import InputError

    with pytest.raises(InputError, match="time limit"):
        solve_lists(random_problem(0, 1.0, "expectation"), time_limit=limit)


def test_cli_bad_time_limit_and_lambda(capsys: pytest.CaptureFixture[str]) -> None:
    from pathlib import Path

    from cpscene.cli import main

    house = Path(__file__).resolve().parent.parent / "instances" / "examples" / "two-bedroom.json"
    assert main(["lists", "--time-limit", "-1", str(house)]) == 2
    assert "--time-limit" in capsys.readouterr().err
    assert main(["lists", "--lambda", "nan", str(house)]) == 2
    assert "--lambda: expected a finite number" in capsys.readouterr().err  # the option typed, not an internal path


def building_problem(seed: int, lam: float, h2: str) -> ListProblem:
    """2-3 kinds of rooms with 1-3 rooms each (interchangeable groups), overlapping labels and
    non-negative contributions: pairs of groups of several rooms share labels with different
    weights, what the category model's convex cuts bound."""
    rng = random.Random(seed)
    labelsets = [("bedroom",), ("bedroom", "study"), ("study",), ("kitchen",)]
    rooms: list[ListRoom] = []
    for k in range(rng.randint(2, 3)):
        labels = labelsets[rng.randrange(len(labelsets))]
        value = {c: round(rng.uniform(0.05, 1.0), 3) for c in POOL}
        opts = []
        for o in range(rng.randint(2, 3)):
            cats = tuple(sorted(rng.sample(POOL, rng.randint(1, 4))))
            contrib = tuple((c, value[c]) for c in cats)
            opts.append(ListOption(f"o{o}", cats, sum(v for _, v in contrib), contrib))
        for j in range(rng.randint(1, 3)):
            if len(rooms) < 7:
                rooms.append(ListRoom(f"r{k}{j}", labels, tuple(opts)))
    f = Formulation().replace(**{"weights.lambda": lam, "h.h2": h2})
    return ListProblem(f"building{seed}", tuple(rooms), f)


def exact_optimum(lp: ListProblem) -> float:
    return max(
        lists.evaluate_lists(lp, {r.room_id: o.id for r, o in zip(lp.rooms, combo, strict=True)})["H"]
        for combo in itertools.product(*([o for o in r.options if not lp.option_conflicts(o)] for r in lp.rooms))
    )


def test_convex_cuts_keep_the_model_exact(monkeypatch: pytest.MonkeyPatch) -> None:
    """With the convex cuts on every part (not only where groups of several rooms are coupled) the
    list model still finds the exhaustive optimum and proves it: the cuts remove no choice."""
    from cpscene.models import lists as models_lists

    monkeypatch.setattr(models_lists, "coupled_groups", lambda form: True)
    calls = []
    original = models_lists._convex_cut
    monkeypatch.setattr(models_lists, "_convex_cut", lambda *a, **k: calls.append(1) or original(*a, **k))
    for seed in range(8):
        for lam, h2 in ((1.0, "distinct"), (3.0, "expectation")):
            lp = building_problem(seed, lam, h2)
            sol = solve_lists(lp, time_limit=20.0)
            _, best = lists.enumerate_lists(lp, sol.resolution)
            assert sol.optimal and sol.objective_units == best, (seed, lam, h2)
            assert sol.objective <= exact_optimum(lp) + 1e-12 <= sol.certified_bound + 1e-9
    assert calls  # the cuts were built


def test_independent_parts_are_solved_apart() -> None:
    """Rooms that share no label (directly or through other rooms) are separate parts; the
    answer and its certificate are the whole house's."""
    a = building_problem(1, 1.0, "distinct")
    kitchen = ListRoom("k", ("kitchen",), (ListOption("k0", ("fridge",), 1.0, (("fridge", 1.0),)),
                                           ListOption("k1", ("fridge", "stove"), 1.5,
                                                      (("fridge", 1.0), ("stove", 0.5)))))
    rooms = tuple(r for r in a.rooms if "kitchen" not in r.labels)
    lp = ListProblem("parts", (*rooms, kitchen, dataclasses.replace(kitchen, room_id="k2")), a.formulation)
    parts = components(lp)
    assert sorted(map(len, parts)) == sorted([2, len(rooms)]) or len({r.labels for r in rooms}) > 1
    assert sorted(i for p in parts for i in p) == list(range(len(lp.rooms)))
    assert [i for p in parts if len(lp.rooms) - 1 in p for i in p][-2:] == [len(lp.rooms) - 2, len(lp.rooms) - 1]
    sol = solve_lists(lp)
    _, best = lists.enumerate_lists(lp, sol.resolution)
    assert sol.parts == len(parts) >= 2
    assert sol.optimal and sol.objective_units == best == sol.bound_units
    assert sol.objective <= exact_optimum(lp) + 1e-12 <= sol.certified_bound + 1e-9


@pytest.mark.parametrize("k", [0, 1, 2, 15, 16, 17, 40, 93, 268])
@pytest.mark.parametrize("near", [0, 10, 50])
def test_comb2_points(k: int, near: int) -> None:
    """Lines at every integer for a small count, then the dense start, the hint's neighbourhood
    and a geometric sequence, always ending at k - 1."""
    points = comb2_points(k, near)
    assert points == sorted(set(points)) and all(0 <= q < k for q in points)
    assert set(range(min(k, COMB2_DENSE))) <= set(points)
    if k:
        assert points[-1] == k - 1
    if near < k:
        assert set(range(max(0, near - COMB2_DENSE // 2), min(k, near + COMB2_DENSE // 2))) <= set(points)
    assert len(points) <= max(k, 2 * COMB2_DENSE + 30)


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("h2", ["expectation", "distinct", "jaccard"])
def test_evaluate_lists_by_groups_is_the_sum_over_pairs(seed: int, h2: str) -> None:
    lp = random_problem(seed, 1.0, h2, contributions=bool(seed % 2))
    rng = random.Random(seed)
    index = [rng.randrange(len(r.options)) for r in lp.rooms]
    choice = {r.room_id: r.options[i].id for r, i in zip(lp.rooms, index, strict=True)}
    chosen = [r.options[i] for r, i in zip(lp.rooms, index, strict=True)]
    h2_pairs = sum(lists.pair_distance(chosen[i], chosen[j], h2, lists.pair_unit(lp, i, j))
                   for i, j in lists.label_pairs(lp))
    ev = lists.evaluate_lists(lp, choice)
    assert ev["H2"] == pytest.approx(h2_pairs, abs=1e-12)
    assert ev["H1"] == pytest.approx(sum(o.score for o in chosen), abs=1e-12)


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("h2", ["expectation", "distinct", "jaccard"])
def test_greedy_lists_is_the_sequential_greedy(seed: int, h2: str) -> None:
    """The grouped, vectorised greedy is a plain sequential greedy (each room an option of largest
    exact gain given the rooms before it, ties within float noise either way), or the best-score choice."""
    lp = building_problem(seed, 1.0, h2) if seed % 2 else random_problem(seed, 1.0, h2, contributions=True)
    allowed = [[i for i, o in enumerate(r.options) if not lp.option_conflicts(o)] or list(range(len(r.options)))
               for r in lp.rooms]
    got = lists.greedy_lists(lp)
    best = [max(a, key=lambda i, r=r: (r.options[i].score, -i)) for r, a in zip(lp.rooms, allowed, strict=True)]
    if got == best:
        return
    for k, r in enumerate(lp.rooms):
        def gain(i: int, k: int = k, r: ListRoom = r) -> float:
            return r.options[i].score + sum(
                lists.pair_distance(lp.rooms[j].options[got[j]], r.options[i], h2, lists.pair_unit(lp, j, k))
                for j in range(k) if set(lp.rooms[j].labels) & set(r.labels))
        assert got[k] in allowed[k]
        assert gain(got[k]) >= max(gain(i) for i in allowed[k]) - 1e-9, (k, got)
