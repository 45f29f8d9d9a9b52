"""The Lagrangian decomposition of the coupled (G4) house (cpscene/solve/coupled.py) against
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
    DualState,
    PricedRoom,
    dual_value,
    family_dual,
    harmonise,
    scene_families,
)
from cpscene.synthetic import random_problem
from cpscene.verify import evaluate

ROOM = SolveParams(mode="instances", workers=1, time_limit_s=20, rel_gap=0.0, abs_gap=0.0)


def fixture(seed: int):  # noqa: ANN201 - a Problem
    return shared_families(random_problem(seed, n_rooms=1, n_categories=2, n_instances=2, n_finishes=2,
                                          formulation=COHERENT))


@pytest.mark.parametrize("seed", range(30))
def test_family_dual_is_the_minimum_over_every_set_of_families(seed: int) -> None:
    rng = random.Random(seed)
    k = rng.uniform(0.05, 1.0)
    totals = {f"f{j}": rng.choice([0.0, rng.uniform(0, 2 * k)]) for j in range(rng.randint(1, 5))}
    value, chosen = family_dual(k, totals)
    brute = min(k * max(0, len(u) - 1) - sum(totals[f] for f in u)
                for r in range(len(totals) + 1) for u in itertools.combinations(totals, r))
    assert value == pytest.approx(brute, abs=1e-12)
    assert k * max(0, len(chosen) - 1) - sum(totals[f] for f in chosen) == pytest.approx(value, abs=1e-12)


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


@pytest.mark.parametrize("seed", range(3))
def test_the_lagrangian_bound_never_exceeds_the_coupled_optimum(seed: int) -> None:
    """For random prices and for the prices of a few subgradient steps, L(lambda) computed from the
    rooms' certified bounds is at most the exhaustive coupled optimum."""
    p = fixture(seed)
    _, best = solve_exhaustive(p)
    coupling = Coupling.of(p)
    rooms = [PricedRoom(p, i, coupling) for i in range(2)]
    rng = random.Random(seed)
    for _ in range(2):
        prices = [{k: rng.choice([0.0, rng.uniform(0, 3 * coupling.per_family)]) for k in r.literals} for r in rooms]
        answers = [r.solve(pr, ROOM, 20, None, None) for r, pr in zip(rooms, prices, strict=True)]
        lb = dual_value(coupling, [a.bound for a in answers], [a.prices for a in answers])
        assert lb <= best.g + 1e-12
    start = [r.solve({}, ROOM, 20, None, None) for r in rooms]
    state = DualState(coupling, [{} for _ in rooms], [a.bound for a in start], [a.families for a in start])
    separable = state.value()
    best_l = separable
    for _ in range(4):
        state.step(best.g - best_l, 1.0)
        answers = [r.solve(pr, ROOM, 20, None, None) for r, pr in zip(rooms, state.prices, strict=True)]
        state.prices = [a.prices for a in answers]
        state.bounds = [a.bound for a in answers]
        state.families = [a.families for a in answers]
        best_l = max(best_l, state.value())
        assert state.value() <= best.g + 1e-12
    assert separable <= best_l <= best.g + 1e-12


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
