"""Baselines (greedy, anneal, MILP, exhaustive) against the exact verifier."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from cpscene.baselines import BASELINES, BaselineResult
from cpscene.baselines._fast import FastProblem
from cpscene.baselines.anneal import solve_anneal
from cpscene.baselines.exhaustive import solve_exhaustive
from cpscene.baselines.greedy import solve_greedy, usable_instances
from cpscene.baselines.milp import solve_milp
from cpscene.formulation import Formulation
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.synthetic import random_problem
from cpscene.verify import evaluate

EXAMPLES = Path(__file__).resolve().parent.parent / "instances" / "examples"
TINY = {"n_rooms": 2, "n_categories": 2, "n_instances": 2, "n_finishes": 2}


def tiny(seed: int, form: Formulation | None = None) -> Problem:
    return random_problem(seed, formulation=form, **TINY)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_every_baseline_returns_a_feasible_scene(name: str) -> None:
    p = tiny(3)
    seen: list[float] = []
    kw = {"max_iterations": 2000} if name == "anneal" else {}
    r = BASELINES[name](p, time_limit_s=10.0, seed=1, on_incumbent=lambda t, g, s: seen.append(g), **kw)
    assert isinstance(r, BaselineResult) and r.method == name
    assert r.scene is not None and r.feasible and r.status in ("optimal", "feasible")
    ev = evaluate(p, r.scene)
    assert ev.feasible and r.g_exact == pytest.approx(ev.g, abs=1e-12)
    assert seen and seen[-1] == pytest.approx(r.g_exact, abs=1e-9)
    assert r.trace and r.trace[-1][1] == pytest.approx(r.g_exact, abs=1e-9)


@pytest.mark.parametrize("variant", ["corrected", "paper"])
def test_fast_evaluator_matches_verify(variant: str) -> None:
    p = random_problem(7, n_rooms=3, formulation=Formulation().replace(**{"g3.variant": variant}))
    fp = FastProblem(p)
    r = solve_anneal(p, max_iterations=300, seed=4)
    assert r.scene is not None
    states = fp.states_from_scene(r.scene)
    assert states is not None
    parts = [fr.parts(st) for fr, st in zip(fp.rooms, states, strict=True)]
    assert fp.total(parts) == pytest.approx(r.g_exact, abs=1e-12)


def test_greedy_is_deterministic_and_unpacks() -> None:
    p = random_problem(11, n_rooms=3, n_categories=4)
    a, b = solve_greedy(p), solve_greedy(p)
    assert a.scene == b.scene and a.g_exact == b.g_exact
    scene, ev = solve_greedy(p)  # older (scene, evaluation) shape
    assert scene == a.scene and ev is not None and ev.g == a.g_exact


def test_greedy_meets_minima_when_space_is_tight() -> None:
    # a ceiling that only the smallest instances of the minimum counts satisfy
    for seed in range(100):
        p = random_problem(seed, n_rooms=1, n_categories=5)
        room = p.rooms[0]
        floor_min = [s for s in room.categories if s.instances[0].floor and s.theta_min >= 1]
        need = sum(s.theta_min * min(i.area for i in usable_instances(room, s)) for s in floor_min)
        if len(floor_min) >= 2:
            break
    assert need > 0
    tight = type(room)(**{**room.__dict__, "ceiling": need / room.area + 1e-9})
    q = Problem(p.name, (tight,), p.formulation)
    r = solve_greedy(q)
    assert r.feasible, r.evaluation.violations if r.evaluation else None


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_anneal_reproducible_and_not_worse_than_greedy(seed: int) -> None:
    p = random_problem(seed, n_rooms=2, n_categories=4)
    a = solve_anneal(p, seed=9, max_iterations=3000, time_limit_s=60)
    b = solve_anneal(p, seed=9, max_iterations=3000, time_limit_s=60)
    assert a.scene == b.scene and a.g_exact == b.g_exact and a.iterations == b.iterations == 3000
    assert a.g_exact <= solve_greedy(p).g_exact + 1e-12


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_anneal_and_milp_reach_the_exhaustive_optimum(seed: int) -> None:
    p = tiny(seed)
    _, opt = solve_exhaustive(p)
    an = solve_anneal(p, seed=0, max_iterations=20000, time_limit_s=60)
    assert an.g_exact == pytest.approx(opt.g, abs=1e-9)
    from cpscene.models.milp import build_milp

    err = build_milp(p).total_error
    mi = solve_milp(p, time_limit_s=20)
    assert mi.lower_bound is not None and mi.lower_bound <= opt.g + 1e-9
    assert mi.feasible and mi.g_exact <= opt.g + err + 1e-4 * opt.g + 1e-6
    assert mi.status == "optimal"


def test_milp_bound_valid_for_paper_g3() -> None:
    p = tiny(1, Formulation().replace(**{"g3.variant": "paper"}))
    _, opt = solve_exhaustive(p)
    mi = solve_milp(p, time_limit_s=20)
    assert mi.lower_bound is not None and mi.lower_bound <= opt.g + 1e-9
    assert mi.feasible and mi.g_exact >= opt.g - 1e-12


def test_chord_and_tangent_errors() -> None:
    from cpscene.models.milp import chord_error, exp_tangent_error, phi_breakpoints

    bps = phi_breakpoints(5.0, 1.0, 16)
    assert bps[0] == 0.0 and bps[-1] == 5.0 and all(a < b for a, b in zip(bps, bps[1:], strict=False))
    # brute-force check of the closed forms on a fine grid
    for a, b in zip(bps, bps[1:], strict=False):
        xs = [a + (b - a) * k / 400 for k in range(401)]
        phi = [1 - math.exp(-x) for x in xs]
        chord = [phi[0] + (phi[-1] - phi[0]) * k / 400 for k in range(401)]
        brute = max(p - c for p, c in zip(phi, chord, strict=True))
        assert brute <= chord_error(a, b, 1.0) + 1e-12 and chord_error(a, b, 1.0) <= brute + 1e-6
    pts = [0.0, 1.0, 2.5]
    grid = [k * 2.5 / 1000 for k in range(1001)]
    brute = max(math.exp(-s) - max(math.exp(-q) * (1 - (s - q)) for q in pts) for s in grid)
    assert brute <= exp_tangent_error(pts) + 1e-12 and exp_tangent_error(pts) <= brute + 1e-3


def test_exhaustive_wrapper_reports_too_large() -> None:
    p = random_problem(1, n_rooms=3, n_categories=5, n_instances=3, n_finishes=4)
    r = BASELINES["exhaustive"](p, max_states=10)
    assert r.status == "unknown" and r.scene is None and math.isinf(r.g_exact)


@pytest.fixture(scope="module")
def real_problem() -> Problem:
    from cpscene.house import load_house
    from cpscene.prepare import build_list_problem, build_problem

    house = load_house(EXAMPLES / "studio.json")
    lp = build_list_problem(house)
    choice = {r.room_id: r.options[0].id for r in lp.rooms}
    return build_problem(house, choice, style="sample:coffee", list_problem=lp)


def test_real_house_greedy_and_anneal(real_problem: Problem) -> None:
    t = time.perf_counter()
    g = solve_greedy(real_problem)
    assert g.feasible and time.perf_counter() - t < 5.0
    a = solve_anneal(real_problem, time_limit_s=1.0, seed=0)
    assert a.feasible and a.g_exact <= g.g_exact + 1e-12 and a.iterations > 1000


@pytest.mark.parametrize("variant", ["corrected", "paper"])
def test_descent_from_the_greedy_is_feasible_never_worse_and_a_local_optimum(variant: str) -> None:
    """``descend`` (the CP-SAT hint's polish) keeps the answer feasible, never raises the exact G,
    is deterministic, and ends where none of its moves improves (a second descent changes nothing)."""
    from cpscene.baselines.greedy import descend, greedy_states

    form = Formulation().replace(**{"g3.variant": variant})
    improved = 0
    for seed in range(6):
        p = random_problem(seed, n_rooms=2, n_categories=4, n_instances=4, n_finishes=4, formulation=form)
        fp = FastProblem(p)
        start = greedy_states(fp)[0]
        g0 = evaluate(p, fp.scene(start)).g
        out = descend(fp, start)
        ev = evaluate(p, fp.scene(out))
        assert ev.feasible and ev.g <= g0 + 1e-12
        assert fp.scene(descend(fp, start)) == fp.scene(out)
        again = descend(fp, out)
        assert evaluate(p, fp.scene(again)).g == pytest.approx(ev.g, abs=1e-12)
        improved += ev.g < g0 - 1e-12
    assert improved >= 1  # the greedy's one-at-a-time choices leave something on these fixtures


def test_descent_moves_every_part_of_a_class_to_one_finish() -> None:
    """Two required one-part objects of one class, a group-pair table that costs 10 for mismatched
    finishes and 0 for matched ones, and a target palette of finish 1's colour: from both parts in
    finish 0 no single part's change lowers G (a mismatch costs far more than the palette gains),
    but moving both at once does, and the descent takes it."""
    import dataclasses

    from cpscene.baselines.greedy import descend
    from cpscene.problem import CategorySlot, GroupPair

    p = random_problem(3, n_rooms=1, n_categories=2, n_instances=1, n_finishes=2, n_classes=1)
    room = p.rooms[0]
    (k,) = room.finishes
    f0, f1 = room.finishes[k]
    slots = tuple(CategorySlot(s.category, 1, 1, tuple(dataclasses.replace(i, classes=(k,)) for i in s.instances))
                  for s in room.categories)
    a, b = slots[0].category, slots[1].category
    table = {(x.name, y.name): (0.0 if x.name == y.name else 10.0) for x in (f0, f1) for y in (f0, f1)}
    room = dataclasses.replace(room, categories=slots, required=(a, b), group_pairs=(GroupPair(a, b, 1.0, {(k, k): table}),),
                               target_palette=tuple(dataclasses.replace(f1.colour, weight=c.weight)
                                                    for c in room.target_palette))
    q = Problem(p.name, (room,), p.formulation)
    fp = FastProblem(q)
    both0 = fp.states_from_scene(_scene_with(q, {a: f0.name, b: f0.name}))
    assert both0 is not None
    g_both0 = evaluate(q, fp.scene(both0)).g
    for cat in (a, b):  # a single part's move alone makes G worse
        one = fp.states_from_scene(_scene_with(q, {a: f0.name, b: f0.name, cat: f1.name}))
        assert one is not None and evaluate(q, fp.scene(one)).g > g_both0
    out = fp.scene(descend(fp, both0))
    assert {pl.finishes[k] for pl in out.rooms[0].placements} == {f1.name}
    assert evaluate(q, out).g < g_both0


def _scene_with(problem: Problem, finish_of: dict[str, str]) -> Scene:
    from cpscene.scene import Placement, RoomScene

    room = problem.rooms[0]
    (k,) = room.finishes
    pls = tuple(Placement(s.category, 1, s.instances[0].id, {k: finish_of[s.category]}) for s in room.categories)
    return Scene((RoomScene(room.room_id, room.list_id, pls),))


def test_descent_moves_both_parts_of_a_priced_group_pair() -> None:
    """Two required objects with parts of two different classes and a group-pair table that is 0
    only for one finish pair and 10 for the three others, the zero pair chosen so that its opposite
    corner is a local minimum of single-part changes (each of them keeps a priced pair and moves G3
    the wrong way): from there neither part's change alone nor a uniform class move lowers G; the
    pair move does, and the descent ends with G2 = 0."""
    import dataclasses

    from cpscene.baselines.greedy import descend
    from cpscene.problem import CategorySlot, GroupPair
    from cpscene.scene import Placement, RoomScene

    p = random_problem(5, n_rooms=1, n_categories=2, n_instances=1, n_finishes=2, n_classes=2)
    base = p.rooms[0]
    ka, kb = sorted(base.finishes)
    fas, fbs = [f.name for f in base.finishes[ka]], [f.name for f in base.finishes[kb]]
    sa, sb = base.categories
    slots = (CategorySlot(sa.category, 1, 1, tuple(dataclasses.replace(i, classes=(ka,)) for i in sa.instances)),
             CategorySlot(sb.category, 1, 1, tuple(dataclasses.replace(i, classes=(kb,)) for i in sb.instances)))

    def house(zero: tuple[str, str]) -> Problem:
        table = {(x, y): (0.0 if (x, y) == zero else 10.0) for x in fas for y in fbs}
        room = dataclasses.replace(base, categories=slots, required=(sa.category, sb.category),
                                   group_pairs=(GroupPair(sa.category, sb.category, 1.0, {(ka, kb): table}),))
        return Problem(p.name, (room,), p.formulation)

    def scene(fa: str, fb: str) -> Scene:
        pls = (Placement(sa.category, 1, sa.instances[0].id, {ka: fa}), Placement(sb.category, 1, sb.instances[0].id, {kb: fb}))
        return Scene((RoomScene(base.room_id, base.list_id, pls),))

    chosen = None
    for za in (0, 1):
        for zb in (0, 1):
            q = house((fas[za], fbs[zb]))
            corner = (fas[1 - za], fbs[1 - zb])
            g0 = evaluate(q, scene(*corner)).g
            singles = [evaluate(q, scene(fas[za], corner[1])).g, evaluate(q, scene(corner[0], fbs[zb])).g]
            if all(g > g0 for g in singles):
                chosen = (q, corner, (fas[za], fbs[zb]))
    assert chosen is not None, "some corner is a local minimum of single-part changes"
    q, corner, zero = chosen
    fp = FastProblem(q)
    start = fp.states_from_scene(scene(*corner))
    assert start is not None
    out = fp.scene(descend(fp, start))
    got = {pl.category: pl.finishes for pl in out.rooms[0].placements}
    assert (got[sa.category][ka], got[sb.category][kb]) == zero
    assert evaluate(q, out).terms["G2"] == pytest.approx(0.0, abs=1e-12)
