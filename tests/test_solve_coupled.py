"""The consensus decomposition of the coupled (G4) house (cpscene/solve/coupled.py) against
exhaustive optima of tiny two-room fixtures."""

from __future__ import annotations

import dataclasses
import itertools
import math
import random
import time

import pytest
from test_coherence import COHERENT, shared_families

from cpscene.baselines.exhaustive import enumerate_room_answers, solve_exhaustive
from cpscene.scene import Scene
from cpscene.solve import SolveParams
from cpscene.solve.coupled import (
    Coupling,
    FamilyTable,
    PricedRoom,
    _consensus_rounds,
    best_weights,
    consensus_bound,
    harmonise,
    relaxed,
    scene_families,
)
from cpscene.solve.rooms import _solve_by_rooms
from cpscene.synthetic import random_problem
from cpscene.verify import evaluate

ROOM = SolveParams(mode="instances", workers=1, time_limit_s=20, rel_gap=0.0, abs_gap=0.0)


def fixture(seed: int):  # noqa: ANN201 - a Problem
    return shared_families(random_problem(seed, n_rooms=1, n_categories=2, n_instances=2, n_finishes=2,
                                          formulation=COHERENT))


def swapped(seed: int):  # noqa: ANN201 - a Problem
    """The fixture with the family labels of the copy room reversed within every category: both
    rooms prefer the same geometry, which is a different family in each, so the coupling costs."""
    p = fixture(seed)
    a, b = p.rooms
    cats = []
    for s in b.categories:
        fams = [i.family for i in s.instances]
        cats.append(dataclasses.replace(s, instances=tuple(dataclasses.replace(i, family=f)
                                                           for i, f in zip(s.instances, reversed(fams), strict=True))))
    return dataclasses.replace(p, rooms=(a, dataclasses.replace(b, categories=tuple(cats))))


def test_consensus_bound_is_the_cheapest_family_capped_at_k() -> None:
    """Two rooms, one category: room 0 entered a (0) and b (0.3), rest 0.5; room 1 entered b (0),
    rest 0.2. Consensus on a: 0 + 0.2; on b: 0.3 + 0; on an unseen family: 0.5 + 0.2. So 0.2,
    and K when K is lower; a class of two identical rooms counts twice."""
    tables = {"c": {0: FamilyTable({"a": 1.0, "b": 1.3}, 1.5), 1: FamilyTable({"b": 2.0}, 2.2)}}
    floors = {0: 1.0, 1: 2.0}
    w = {(0, "c"): 1.0, (1, "c"): 1.0}
    assert consensus_bound(1.0, tables, {0: 1, 1: 1}, floors, w) == pytest.approx(0.2)
    assert consensus_bound(0.1, tables, {0: 1, 1: 1}, floors, w) == pytest.approx(0.1)
    assert consensus_bound(1.0, tables, {0: 1, 1: 2}, floors, w) == pytest.approx(0.3)
    assert best_weights(1.0, tables, {0: 1, 1: 1}, floors) == {(0, "c"): pytest.approx(1.0), (1, "c"): pytest.approx(1.0)}


def test_best_weights_split_a_room_coupled_in_two_categories() -> None:
    """Rooms 0 and 1 are coupled in c and d; room 0 pays 0.4 to leave its family a in either (room
    1 pays 1 to leave b). One answer of room 0 may leave a in both, so the bound is at most 0.4:
    the LP's weights (at most 1 per room over its categories) reach it."""
    tables = {"c": {0: FamilyTable({"a": 0.0}, 0.4), 1: FamilyTable({"b": 0.0}, 1.0)},
              "d": {0: FamilyTable({"a": 0.0}, 0.4), 1: FamilyTable({"b": 0.0}, 1.0)}}
    floors = {0: 0.0, 1: 0.0}
    w = best_weights(5.0, tables, {0: 1, 1: 1}, floors)
    assert w[(0, "c")] + w[(0, "d")] <= 1 + 1e-9
    assert consensus_bound(5.0, tables, {0: 1, 1: 1}, floors, w) == pytest.approx(0.4, abs=1e-9)


def test_coupling_names_the_shared_categories_and_the_price_of_a_family() -> None:
    p = fixture(0)
    c = Coupling.of(p)
    assert set(c.rooms) == {s.category for s in p.rooms[0].categories}
    assert all(rs == (0, 1) for rs in c.rooms.values())
    # mu4 G4 per extra family: weight 1/3 * strength 0.5 / 2 rooms
    assert c.per_family == pytest.approx(0.5 / 3 / 2)


def _priced_minimum(p, i: int, prices) -> float:  # noqa: ANN001
    room = PricedRoom(p, i, Coupling.of(p))
    best = math.inf
    for ans in enumerate_room_answers(p.rooms[i]):
        ev = evaluate(room.sub, Scene((ans,)))
        if ev.feasible:
            fams = scene_families(ans, p, i)
            best = min(best, ev.g + sum(prices.get((c, f), 0.0) for c, f in fams.items()))
    return best


@pytest.mark.parametrize("seed", range(3))
def test_a_priced_room_brackets_its_exhaustive_priced_minimum(seed: int) -> None:
    p = fixture(seed)
    coupling = Coupling.of(p)
    rng = random.Random(seed)
    for i in (0, 1):
        room = PricedRoom(p, i, coupling)
        prices = {k: rng.uniform(0, 0.2) for k in room.literals}
        ans = room.solve(prices, ROOM, 20, None, None)
        exact = _priced_minimum(p, i, ans.prices)  # the prices the model used (its integer units)
        assert all(ans.prices[k] <= prices[k] for k in ans.prices)
        assert ans.scene is not None
        assert ans.bound <= exact + 1e-12
        value = ans.g + sum(ans.prices.get((c, f), 0.0) for c, f in scene_families(ans.scene, p, i).items())
        assert exact <= value + 1e-12
        assert ans.complete and value - exact <= 1e-4


@pytest.mark.parametrize(("seed", "strength"), [(0, None), (1, None), (2, None), (0, 50.0), (1, 50.0), (2, 50.0),
                                              (3, 5.0), (4, 5.0), (0, 0.005), (1, 0.005), (2, 0.002), (3, 0.002),
                                              (4, 0.0005)])
def test_the_consensus_bound_never_exceeds_the_coupled_optimum(seed: int, strength: float | None) -> None:
    """The consensus rounds run to the end (no gap tolerance) on the swapped fixtures: their bound
    is at most the exhaustive coupled optimum and at least L(0); every house they hand over is
    verified. Strengths 50 and 5 make an extra family dearer than any room; 0.005, 0.002 and 0.0005 price
    it at 8e-4, 3e-4 and 8e-5 of G (coherence.toml's K on the suite: 1.9e-5 to 7.5e-5)."""
    p = swapped(seed)
    if strength is not None:
        p = dataclasses.replace(p, formulation=p.formulation.replace(**{"coherence.strength": strength}))
    _, best = solve_exhaustive(p)
    first = _solve_by_rooms(relaxed(p), ROOM, 20, None, None)
    assert first.certified_lower_bound is not None and first.scene is not None
    candidates: list = []
    steps, bound, note = _consensus_rounds(p, ROOM, first, time.perf_counter() + 60, None, candidates, None,
                                           time.perf_counter())
    assert bound is not None
    assert first.certified_lower_bound - 1e-12 <= bound <= best.g + 1e-12
    # the swapped labels make the coupling cost: the rounds close at least half of what L(0) leaves
    assert best.g - bound <= 0.5 * (best.g - first.certified_lower_bound) + 1e-9
    for g, scene, ev in candidates:
        assert ev.feasible and g == pytest.approx(evaluate(p, scene).g) and g >= best.g - 1e-12
    assert "consensus" in note


@pytest.mark.parametrize("seed", range(3))
def test_harmonise_moves_the_rooms_onto_one_family_when_a_family_costs_more_than_any_room(seed: int) -> None:
    """With a strength far above every room's G, the best house of two rooms (copies of one room)
    that uses two families for some category is moved to one family per category: the other room's
    instance and finishes fit (the rooms are identical), so every extra family can go."""
    p = fixture(seed)
    p = dataclasses.replace(p, formulation=p.formulation.replace(**{"coherence.strength": 50.0}))
    per_room = []
    for i, room in enumerate(p.rooms):
        sub = PricedRoom(p, i, Coupling.of(p)).sub
        per_room.append([(e.g, a, scene_families(a, p, i)) for a in enumerate_room_answers(room)
                         if (e := evaluate(sub, Scene((a,)))).feasible])
    pairs = [(ga + gb, a, b) for (ga, a, fa), (gb, b, fb) in itertools.product(*per_room)
             if any(fb.get(c) not in (None, f) for c, f in fa.items())]
    _, a, b = min(pairs, key=lambda t: t[0])
    start = Scene((a, b))
    g0 = evaluate(p, start).g
    assert evaluate(p, start).terms["G4"] > 0
    got = harmonise(p, start, time.perf_counter() + 60)
    assert got is not None
    g, scene, e = got
    assert e.feasible and g < g0 and g == pytest.approx(evaluate(p, scene).g)
    assert e.terms["G4"] == 0.0
