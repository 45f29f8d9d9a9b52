"""The instance model against exhaustive enumeration of the exact G (tiny synthetic problems)."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cpscene.baselines.exhaustive import solve_exhaustive
from cpscene.formulation import Formulation
from cpscene.models.cpsat import SolverSetup, make_solver
from cpscene.models.instances import build_instance_model
from cpscene.models.pwl import segment_breakpoints
from cpscene.problem import Problem
from cpscene.solve import SolveParams, solve_problem
from cpscene.synthetic import random_problem
from cpscene.verify import evaluate

EXACT = SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=30, rel_gap=0.0, abs_gap=0.0)


def tiny(seed: int, form: Formulation | None = None, rooms: int | None = None) -> Problem:
    return random_problem(
        seed, n_rooms=rooms or 1 + seed % 3, n_categories=2, n_instances=2, n_finishes=2, formulation=form
    )


def solve_model(problem: Problem, presolve: bool = True) -> tuple[float, float, float, float, float]:
    """(objective / scale, verifier G of the decoded answer, bound / scale, abs error, slack)."""
    im = build_instance_model(problem)
    solver = make_solver(SolverSetup(30.0, None, 0.0, 0.0, 1, 0, True, presolve, False))
    status = solver.solve(im.model)
    assert solver.status_name(status) == "OPTIMAL"
    ev = evaluate(problem, im.decode(solver))
    assert ev.feasible, ev.violations
    return (solver.objective_value / im.scale, ev.g, solver.best_objective_bound / im.scale, im.total_error,
            im.lower_bound_slack)


@pytest.mark.parametrize(("seed", "distance"), [(s, "ciede2000") for s in range(20)] + [(s, "hsv") for s in range(5)])
def test_certificate_brackets_exhaustive_optimum(seed: int, distance: str) -> None:
    p = tiny(seed, Formulation().replace(**{"g3.distance": distance}))
    _, best = solve_exhaustive(p)
    res = solve_problem(p, EXACT)
    assert res.g_exact is not None and res.certified_lower_bound is not None
    err = res.discretisation_error
    assert res.certified_lower_bound <= best.g + 1e-12
    assert best.g <= res.g_exact + 1e-12
    assert res.g_exact <= best.g + err["total"] + err["lower_bound_slack"] + 1e-12
    assert res.evaluation is not None and res.evaluation.feasible
    assert res.status in ("proven_optimal", "optimal_within_gap")  # a zero tolerance: the search completes


@pytest.mark.parametrize("seed", range(4))
def test_paper_g3_variant_brackets_optimum(seed: int) -> None:
    p = tiny(seed, Formulation().replace(**{"g3.variant": "paper"}), rooms=2)
    _, best = solve_exhaustive(p)
    res = solve_problem(p, EXACT)
    assert res.g_exact is not None and res.certified_lower_bound is not None
    err = res.discretisation_error
    assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
    assert res.g_exact <= best.g + err["total"] + err["lower_bound_slack"] + 1e-12


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), variant=st.sampled_from(["squared", "sigma"]),
       matching=st.sampled_from(["nearest", "weighted"]), distance=st.sampled_from(["ciede2000", "hsv"]))
def test_model_objective_matches_verifier(seed: int, variant: str, matching: str, distance: str) -> None:
    """The CP-SAT objective of its optimum is the verifier's G of the decoded answer within the
    stated discretisation error, under either colour distance of G3 (coverage and fidelity)."""
    form = Formulation().replace(**{"g1.variant": variant, "g3.matching": matching, "g3.distance": distance})
    p = tiny(seed, form)
    obj, g, bound, err, slack = solve_model(p)
    assert abs(obj - g) <= err + 1e-12
    assert bound - slack <= g + 1e-12


@pytest.mark.parametrize("seed", [1, 5, 8])
def test_presolve_off_gives_the_same_optimum(seed: int) -> None:
    p = tiny(seed)
    _, best = solve_exhaustive(p)
    on = solve_model(p, presolve=True)
    off = solve_model(p, presolve=False)
    assert on[0] == pytest.approx(off[0], abs=1e-9)  # the same surrogate optimum
    for _obj, g, bound, err, slack in (on, off):
        assert bound - slack <= best.g + 1e-12 <= g + 2e-12 <= best.g + err + slack + 1e-12


@pytest.mark.parametrize("seed", [0, 4, 7])
def test_every_g1_encoding_gives_the_optimum(seed: int) -> None:
    base = tiny(seed, rooms=2)
    _, best = solve_exhaustive(base)
    slack_by_enc = {}
    for enc in ("tangents", "product", "coarse"):
        p = dataclasses.replace(base, formulation=base.formulation.replace(**{"g1.encoding": enc}))
        res = solve_problem(p, EXACT)
        assert res.g_exact is not None and res.certified_lower_bound is not None
        err = res.discretisation_error
        assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
        assert res.g_exact <= best.g + err["total"] + err["lower_bound_slack"] + 1e-12
        slack_by_enc[enc] = err["G1"]
    # the exact tangent set is the tightest of the three on G1
    assert slack_by_enc["tangents"] <= slack_by_enc["coarse"]


def test_coefficients_stay_far_below_int32() -> None:
    p = random_problem(3, n_rooms=3, n_categories=3, n_instances=3, n_finishes=3)
    im = build_instance_model(p)
    proto = im.model.proto
    obj_sum = sum(abs(c) * max(abs(d) for d in proto.variables[v].domain) for v, c in
                  zip(proto.objective.vars, proto.objective.coeffs, strict=True))
    assert obj_sum < 2**31
    for ct in proto.constraints:
        if ct.linear.coeffs:
            s = sum(abs(c) * max(abs(d) for d in proto.variables[v].domain) for v, c in
                    zip(ct.linear.vars, ct.linear.coeffs, strict=True))
            assert s < 2**31


def test_segment_breakpoints_respect_the_segment_cap() -> None:
    import numpy as np

    fv = 1e6 * (1 - np.exp(-np.arange(0, 20001) / 1000.0))
    for k in (4, 16, 63):
        pts = segment_breakpoints(fv, k)
        assert pts[0] == 0 and pts[-1] == 20000
        assert len(pts) - 1 <= k
        assert all(a < b for a, b in zip(pts, pts[1:], strict=False))


def test_decode_gives_a_scene_of_every_slot() -> None:
    p = tiny(2, rooms=2)
    im = build_instance_model(p)
    solver = make_solver(SolverSetup(10.0, None, 0.0, 0.0, 1, 0, True, True, False))
    solver.solve(im.model)
    scene = im.decode(solver)
    for room in p.rooms:
        rs = scene.room(room.room_id)
        assert rs is not None
        assert [pl.category for pl in rs.placements] == [s.category for s in room.categories]


def tied_tables(p: Problem) -> Problem:
    """``p`` with every G2 table's second finish row and column copied from the first (as finish
    tones do on real data), so the class encodings merge rows and columns."""
    rooms = []
    for room in p.rooms:
        gps = []
        for gp in room.group_pairs:
            cost = {}
            for kk, tab in gp.cost.items():
                fa = sorted({a for a, _ in tab})
                fb = sorted({b for _, b in tab})
                ca = {a: fa[0] if i == 1 else a for i, a in enumerate(fa)}
                cb = {b: fb[0] if i == 1 else b for i, b in enumerate(fb)}
                cost[kk] = {(a, b): tab.get((ca[a], cb[b]), 0.0) for a, b in tab}
            gps.append(dataclasses.replace(gp, cost=cost))
        rooms.append(dataclasses.replace(room, group_pairs=tuple(gps)))
    return dataclasses.replace(p, rooms=tuple(rooms))


@pytest.mark.parametrize("seed", [0, 3, 6, 9])
def test_every_g2_encoding_gives_the_same_optimum(seed: int) -> None:
    base = tied_tables(random_problem(seed, n_rooms=1 + seed % 2, n_categories=3, n_instances=2, n_finishes=3))
    _, best = solve_exhaustive(base)
    objs, sizes = {}, {}
    for enc in ("transport", "classes", "pairs"):
        p = dataclasses.replace(base, formulation=base.formulation.replace(**{"g2.encoding": enc}))
        res = solve_problem(p, EXACT)
        assert res.g_exact is not None and res.certified_lower_bound is not None
        err = res.discretisation_error
        assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
        assert res.g_exact <= best.g + err["total"] + err["lower_bound_slack"] + 1e-12
        objs[enc] = solve_model(p)[0]
        sizes[enc] = len(build_instance_model(p).model.proto.variables)
    assert objs["transport"] == pytest.approx(objs["pairs"], abs=1e-9)
    assert objs["classes"] == pytest.approx(objs["pairs"], abs=1e-9)
    assert sizes["classes"] < sizes["pairs"]  # the tied rows were merged


def with_twins(p: Problem) -> Problem:
    """``p`` with a copy (new id, same size, classes and floor flag) of every slot's first instance."""
    rooms = []
    for room in p.rooms:
        cats = []
        for s in room.categories:
            twin = dataclasses.replace(s.instances[0], id=s.instances[0].id + "-twin")
            cats.append(dataclasses.replace(s, instances=(*s.instances, twin)))
        rooms.append(dataclasses.replace(room, categories=tuple(cats)))
    return dataclasses.replace(p, rooms=tuple(rooms))


@pytest.mark.parametrize("seed", [1, 2, 5])
def test_interchangeable_instances_keep_the_optimum_and_the_certificate(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    from cpscene.models import instances

    p = with_twins(random_problem(seed, n_rooms=2, n_categories=2, n_instances=2, n_finishes=2))
    _, best = solve_exhaustive(p)
    sizes = {}
    for merge in (True, False):
        monkeypatch.setattr(instances, "MERGE_INTERCHANGEABLE", merge)
        res = solve_problem(p, EXACT)
        assert res.g_exact is not None and res.certified_lower_bound is not None
        err = res.discretisation_error
        assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
        assert res.g_exact <= best.g + err["total"] + err["lower_bound_slack"] + 1e-12
        im = build_instance_model(p)
        sizes[merge] = sum(len(sv.x) for b in im.blocks for sv in b.slots)
    assert sizes[True] < sizes[False]  # the twins were merged


@pytest.mark.parametrize("seed", [5, 6, 7, 8])
def test_exclusive_pairs_hold_in_the_model_exhaustive_and_verifier(seed: int) -> None:
    """RoomProblem.exclusive (two size variants the corpus does not show in one room): the
    CP-SAT answer and the exhaustive optimum never place both, they agree on G, and the
    verifier flags the unconstrained optimum, which places both (these seeds are the first
    four where it does)."""
    # the seeds were found under the coverage-only G3 in the HSV distance (with the fidelity or
    # another distance the unconstrained optimum moves)
    base = random_problem(seed, n_rooms=1, n_categories=2, n_instances=2, n_finishes=2,
                          formulation=Formulation().replace(**{"g3.fidelity": 0.0, "g3.distance": "hsv"}))
    room = base.rooms[0]
    slots = tuple(dataclasses.replace(s, theta_min=0) for s in room.categories)
    a, b = slots[0].category, slots[1].category
    room = dataclasses.replace(room, categories=slots, required=(), exclusive=((a, b),))
    p = dataclasses.replace(base, rooms=(room,))
    scene, best = solve_exhaustive(p)
    res = solve_problem(p, EXACT)
    assert res.scene is not None and res.evaluation is not None and res.evaluation.feasible
    for sc in (scene, res.scene):
        placed = {q.category for q in sc.rooms[0].placements if q.theta >= 1}
        assert not {a, b} <= placed
    assert res.certified_lower_bound is not None and res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
    both = dataclasses.replace(p.rooms[0], exclusive=())
    free_scene, _ = solve_exhaustive(dataclasses.replace(p, rooms=(both,)))
    placed = {q.category for q in free_scene.rooms[0].placements if q.theta >= 1}
    assert {a, b} <= placed
    assert "variant_conflict" in {v.code for v in evaluate(p, free_scene).violations}



def test_refined_model_keeps_the_bound_valid_and_tightens_it_at_the_answer() -> None:
    """The refinement (finer roundings, the window a known G allows, breakpoints at the answer's
    distance) keeps the certified bound below the exhaustive optimum and closes the gap at it."""
    from cpscene.models.scale import Refinement

    for seed in (1, 2, 3):
        p = random_problem(seed, n_rooms=1, n_categories=3, n_instances=3, n_finishes=3)
        scene, _ = solve_exhaustive(p)
        assert scene is not None
        ev = evaluate(p, scene)
        refine = Refinement(g_cap=ev.g, anchors={r: e.palette_distance for r, e in ev.rooms.items()})
        im = build_instance_model(p, refine=refine)
        solver = make_solver(SolverSetup(10.0, None, 0.0, 0.0, 1, 0, True, True, False))
        assert solver.status_name(solver.solve(im.model)) == "OPTIMAL"
        lb = solver.best_objective_bound / im.scale - im.lower_bound_slack
        assert lb <= ev.g + 1e-12
        assert ev.g - lb <= 1e-4 * ev.g  # the gap the coarse model leaves is closed at the answer
        # the scale follows the cap: one objective unit is a small fixed share of the answer's G
        assert 1.0 / im.scale <= 1e-7 * ev.g
        # capped models go past 2^31 (the inclusion presolve of google/or-tools#5293 is off), but
        # every constraint's activity keeps a wide int64 margin
        proto = im.model.proto
        for ct in proto.constraints:
            if ct.linear.coeffs:
                s = sum(abs(c) * max(abs(d) for d in proto.variables[v].domain) for v, c in
                        zip(ct.linear.vars, ct.linear.coeffs, strict=True))
                assert s < 2**62


@pytest.mark.parametrize("seed", (0, 5))
def test_refined_bound_stays_below_the_optimum_with_a_cap_from_another_answer(seed: int) -> None:
    from cpscene.baselines.greedy import solve_greedy
    from cpscene.models.scale import Refinement

    p = tiny(seed)
    _, best = solve_exhaustive(p)
    scene, ev = solve_greedy(p)
    if scene is None or not ev.feasible:
        pytest.skip("no greedy answer")
    refine = Refinement(g_cap=ev.g, anchors={r: e.palette_distance for r, e in ev.rooms.items()})
    im = build_instance_model(p, refine=refine)
    solver = make_solver(SolverSetup(10.0, None, 0.0, 0.0, 1, 0, True, True, False))
    assert solver.status_name(solver.solve(im.model)) == "OPTIMAL"
    assert solver.best_objective_bound / im.scale - im.lower_bound_slack <= best.g + 1e-12


def test_upper_envelope_is_the_maximum_of_the_lines() -> None:
    import numpy as np

    from cpscene.models.pwl import upper_envelope

    rng = np.random.default_rng(0)
    grid = np.arange(-300, 301, dtype=np.float64)
    for _ in range(100):
        n = int(rng.integers(1, 30))
        a, b = rng.integers(-50, 50, n), rng.integers(-1000, 1000, n)
        assert np.array_equal(upper_envelope(a, b, grid), np.max(a[:, None] * grid + b[:, None], axis=0))


@pytest.mark.parametrize("scale", [3.3e6, 1e4, 50.0])
def test_paper_tangents_stay_under_the_curve_and_close_to_it(scale: float) -> None:
    """Every scaled tangent lies below scale * exp(-P / R3) at every integer P, and the max of the
    tangents is within the tangent-spacing error of the curve where the curve is above one unit
    (with integer slopes the lines of slope 0 left an error of about R3 / 2 units)."""
    import math

    import numpy as np

    from cpscene.models.pwl import paper_tangent

    R3, pmax = 10_000, 200_000
    step = R3 // 40
    reach = int(R3 * math.log(max(2.0, scale))) + step
    lines = {paper_tangent(scale, R3, p0, pmax) for p0 in [*range(0, min(pmax, reach) + 1, step), pmax]}
    grid = np.arange(0, pmax + 1, dtype=np.float64)
    f = scale * np.exp(-grid / R3)
    best = np.full_like(grid, -np.inf)
    for q, a, b in lines:
        v = (a * grid + b) / q
        assert (v <= f + 1e-9).all()
        best = np.maximum(best, v)
    assert float(np.max(f - np.maximum(best, 0.0))) <= max(1.0, 1e-3 * scale)


@pytest.mark.parametrize("scale", [3.3e6, 1e4, 50.0])
def test_paper_envelope_never_exceeds_the_max_of_the_tangents(scale: float) -> None:
    """The O(P_max) evaluation of the tangents' maximum (``paper_envelope``, used for the error
    table) is never above the true maximum over every line (so the error it gives is conservative),
    and on these grids it is the true maximum."""
    import math

    import numpy as np

    from cpscene.models.pwl import paper_envelope, paper_tangent

    R3, pmax = 10_000, 200_000
    step = R3 // 40
    reach = int(R3 * math.log(max(2.0, scale))) + step
    lines = sorted({paper_tangent(scale, R3, p0, pmax) for p0 in [*range(0, min(pmax, reach) + 1, step), pmax]},
                   key=lambda t: (t[1] / t[0], t))
    grid = np.arange(0, pmax + 1, dtype=np.float64)
    full = np.zeros_like(grid)
    for q, a, b in lines:
        full = np.maximum(full, np.ceil((a * grid + b) / q))
    Y = paper_envelope(lines, scale, R3, grid)
    assert (Y <= full).all()
    assert np.array_equal(Y, full)


@pytest.mark.parametrize("encoding", ["cut", "finish", "product"])
@pytest.mark.parametrize("seed", [0, 3, 4])
def test_every_fidelity_encoding_brackets_the_exhaustive_optimum(encoding: str, seed: int,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    from cpscene.models import instances

    monkeypatch.setattr(instances, "FIDELITY_ENCODING", encoding)
    p = random_problem(seed, n_rooms=1, n_categories=2, n_instances=3, n_finishes=3)
    assert p.formulation.g3.fidelity > 0
    _, best = solve_exhaustive(p)
    obj, g, bound, err, slack = solve_model(p)
    assert abs(obj - g) <= err + 1e-12  # the surrogate agrees with the verifier at its answer
    assert bound - slack <= best.g + 1e-12 <= g + 1e-12
    assert g <= best.g + err + slack + 1e-12


def _fixed_values_feasible(model: object, values: dict[int, int]) -> bool:
    from cpscene.models.cpsat import _fixed_solution

    return _fixed_solution(model, values, 5.0) is not None  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_instance_hints_reach_cpsat_complete_and_feasible(seed: int) -> None:
    """google/or-tools#5288 (CP-SAT 9.15 aborts in presolve on a hinted value outside a reduced
    domain): every hint cpscene gives is completed to every variable and is feasible, and it is
    still the hinted answer."""
    from cpscene.models.cpsat import complete_hint, hint_coverage
    from cpscene.solve.search import _greedy

    p = tiny(seed)
    im = build_instance_model(p)
    hint = _greedy(p)
    assert hint is not None
    im.add_hint(hint)
    hinted, total = hint_coverage(im.model)
    assert hinted < total  # the decisions only: a partial hint
    assert complete_hint(im.model)
    assert hint_coverage(im.model) == (total, total)
    proto = im.model.proto
    values = dict(zip(proto.solution_hint.vars, proto.solution_hint.values, strict=True))
    assert _fixed_values_feasible(im.model, values)
    decoded = im.decode_values([values[v.index] for v in im.variables])
    assert evaluate(p, decoded).g == pytest.approx(evaluate(p, hint).g, abs=1e-12)


def test_an_infeasible_hint_is_removed() -> None:
    from cpscene.models.cpsat import CpModel, complete_hint, hint_coverage

    m = CpModel()
    x, y = m.new_int_var(0, 3, "x"), m.new_int_var(0, 3, "y")
    m.add(x + y <= 3)
    m.add_hint(x, 2)
    m.add_hint(y, 2)  # 2 + 2 > 3
    assert not complete_hint(m)
    assert hint_coverage(m) == (0, 2)
    m.add_hint(x, 2)  # partial and feasible: completed (y = 0 or 1)
    assert complete_hint(m)
    assert hint_coverage(m) == (2, 2)
    w = m.new_int_var(0, 1, "w")
    m.add_hint(w, 5)  # out of its domain: removed
    assert not complete_hint(m)


@pytest.mark.parametrize("seed", (1, 2, 3, 4))
def test_closed_form_g1_errors_bound_the_grid_ones(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """The closed-form G1 error bounds of a wide (capped) window are valid: never below the
    exact maxima over the fine grid, and within a few objective units of them."""
    import cpscene.models.instances as mi
    from cpscene.baselines.greedy import solve_greedy
    from cpscene.models.scale import Refinement

    p = random_problem(seed, n_rooms=1, n_categories=3, n_instances=3, n_finishes=3)
    scene, ev = solve_greedy(p)
    assert scene is not None
    refine = Refinement(g_cap=ev.g, anchors={r: e.palette_distance for r, e in ev.rooms.items()})
    monkeypatch.setattr(mi, "G1_GRID_UNITS", 10**12)
    grid = build_instance_model(p, refine=refine)
    monkeypatch.setattr(mi, "G1_GRID_UNITS", 0)
    closed = build_instance_model(p, refine=refine)
    assert grid.scale == closed.scale
    for key in ("G1",):
        assert closed.over[key] >= grid.over[key] - 1e-15
        assert closed.errors[key] >= grid.errors[key] - 1e-15
        assert closed.over[key] <= grid.over[key] + 4.0 / grid.scale + 1e-9 * grid.over[key] + 2e-12
