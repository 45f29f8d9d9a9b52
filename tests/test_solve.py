"""solve(): parameters, results, certificates, determinism, incumbents, stop, infeasibility, joint."""

from __future__ import annotations

import dataclasses
import itertools
import threading

import pytest

from cpscene.baselines.exhaustive import solve_exhaustive
from cpscene.baselines.greedy import solve_greedy
from cpscene.errors import InfeasibleError, InputError
from cpscene.lists import evaluate_lists
from cpscene.models.joint import JointProblem, JointRoom
from cpscene.problem import CategorySlot, InstanceOption, ListOption, ListProblem, ListRoom, Problem
from cpscene.scene import Scene
from cpscene.solve import (
    Incumbent,
    Result,
    SolveParams,
    _explain_by_rooms,
    explain_problem,
    solve,
    solve_joint,
    solve_problem,
)
from cpscene.synthetic import random_problem
from cpscene.verify import evaluate

FAST = SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=20)


def tiny(seed: int, rooms: int = 2) -> Problem:
    return random_problem(seed, n_rooms=rooms, n_categories=2, n_instances=2, n_finishes=2)


# ------------------------------------------------------------------ params
def test_params_from_dict_and_toml(tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = SolveParams.from_dict({"mode": "joint", "time_limit_s": 5, "workers": 1, "deterministic": True})
    assert p.mode == "joint" and p.time_limit_s == 5.0 and p.deterministic
    f = tmp_path / "p.toml"
    f.write_text('[solve]\nseed = 3\nrel_gap = 0.01\nhint = false\n', encoding="utf-8")
    q = SolveParams.from_toml(f)
    assert (q.seed, q.rel_gap, q.hint) == (3, 0.01, False)


@pytest.mark.parametrize(
    "data",
    [{"time_limit_s": 0}, {"time_limit_s": -1.0}, {"mode": "fast"}, {"workers": 0}, {"bogus": 1}, {"hint": "yes"}],
)
def test_bad_params_are_input_errors(data: dict) -> None:  # type: ignore[type-arg]
    with pytest.raises(InputError):
        SolveParams.from_dict(data)


def test_time_limit_override_must_be_positive() -> None:
    with pytest.raises(InputError):
        solve_problem(tiny(0), FAST, time_limit=0.0)


# ------------------------------------------------------------------ results
def test_result_json_has_the_contract_keys() -> None:
    res = solve_problem(tiny(1), FAST)
    d = res.to_json_dict()
    for key in ("status", "g_exact", "terms", "certified_lower_bound", "gap_abs", "gap_rel", "gap_formula",
                "time_s", "deterministic_time", "scene", "evaluation", "cpsat_objective", "cpsat_bound",
                "discretisation_error", "seed", "workers", "versions", "model_fingerprint", "incumbents",
                "lists", "explanation"):
        assert key in d
    assert set(d["versions"]) >= {"python", "ortools", "numpy", "cpscene"}
    assert d["gap_abs"] == pytest.approx(d["g_exact"] - d["certified_lower_bound"])
    assert d["gap_rel"] == pytest.approx(d["gap_abs"] / abs(d["g_exact"]))  # cpscene.certificate
    assert d["incumbents"] >= 1


def test_status_proven_optimal_with_a_loose_tolerance() -> None:
    p = tiny(2)
    _, best = solve_exhaustive(p)
    res = solve_problem(p, dataclasses.replace(FAST, rel_gap=1e-3))
    assert res.status == "proven_optimal"
    assert res.g_exact == pytest.approx(best.g, abs=res.discretisation_error["total"] * 2)


def test_status_is_not_proven_when_the_certificate_is_wider_than_the_tolerance() -> None:
    res = solve_problem(tiny(2), dataclasses.replace(FAST, rel_gap=0.0, abs_gap=0.0))
    # the certificate subtracts a positive discretisation slack, so a zero tolerance cannot be met;
    # the search is complete, so the status is optimal_within_gap with the real figure, explained
    assert res.gap_abs is not None and res.gap_abs > 0
    assert res.status == "optimal_within_gap"
    assert any("discretisation error" in line for line in res.explanation), res.explanation


def test_deterministic_mode_is_reproducible() -> None:
    p = tiny(4, rooms=3)

    def strip(r: Result) -> dict:  # type: ignore[type-arg]
        d = r.to_json_dict()
        d.pop("time_s")
        return d

    a = solve_problem(p, FAST)
    b = solve_problem(p, FAST)
    assert strip(a) == strip(b)


@pytest.mark.parametrize("det", (0.05, 0.3))
def test_deterministic_second_pass_is_reproducible(det: float) -> None:
    """A deterministic limit too short for every room in the first pass: the rooms left open share
    the deterministic time the first pass did not use, and two runs are still identical."""
    p = random_problem(7, n_rooms=4, n_categories=4, n_instances=4, n_finishes=3)
    params = SolveParams(mode="instances", deterministic=True, time_limit_s=det)

    def strip(r: Result) -> dict:  # type: ignore[type-arg]
        d = r.to_json_dict()
        d.pop("time_s")
        return d

    a, b = solve_problem(p, params), solve_problem(p, params)
    assert strip(a) == strip(b)
    assert a.certified_lower_bound is None or a.g_exact is None or a.certified_lower_bound <= a.g_exact


def test_incumbents_are_verified_and_bounded() -> None:
    p = random_problem(11, n_rooms=3, n_categories=3, n_instances=3, n_finishes=3)
    got: list[Incumbent] = []
    res = solve_problem(p, SolveParams(mode="instances", workers=2, time_limit_s=20, hint=False), on_incumbent=got.append)
    assert got, "at least one incumbent"
    gs = [i.g_exact for i in got]
    assert gs == sorted(gs, reverse=True)  # only improving incumbents are reported
    assert res.g_exact == pytest.approx(gs[-1])
    for inc in got:
        assert inc.certified_lower_bound <= inc.g_exact
        assert inc.gap_abs == pytest.approx(inc.g_exact - inc.certified_lower_bound)


def test_stop_event_stops_the_search_and_keeps_the_incumbent() -> None:
    p = random_problem(5, n_rooms=3, n_categories=4, n_instances=3, n_finishes=3)
    stop = threading.Event()
    res = solve_problem(p, SolveParams(mode="instances", workers=2, time_limit_s=60), stop_event=stop,
                        on_incumbent=lambda inc: stop.set())
    assert res.scene is not None and res.evaluation is not None and res.evaluation.feasible
    assert res.time_s < 30


@pytest.mark.parametrize("deterministic", [True, False])
def test_a_search_far_below_its_centre_is_recentred_and_still_certified(
        monkeypatch: pytest.MonkeyPatch, deterministic: bool) -> None:
    """A search stops at its first answer below 0.9 of its centre's G (RECENTRE_RATIO = 0.9; the
    greedy centre, unpolished) and the model is rebuilt around it: the answer is still the exhaustive optimum, the bound
    valid, the room proven, and in deterministic mode two runs are identical."""
    import cpscene.solve.whole as whole
    from cpscene.solve.search import _run

    calls: list[bool] = []

    def spy(*a: object, **k: object):  # type: ignore[no-untyped-def]
        out = _run(*a, **k)  # type: ignore[arg-type]
        calls.append(out.recentred)
        return out

    monkeypatch.setattr(whole, "RECENTRE_RATIO", 0.9)
    monkeypatch.setattr(whole, "_run", spy)
    monkeypatch.setattr(whole, "_polished", lambda problem, scene: scene)  # keep the greedy's (worse) centre
    p = random_problem(3, n_rooms=2, n_categories=3, n_instances=3, n_finishes=3)
    _, best = solve_exhaustive(p)
    params = SolveParams(mode="instances", time_limit_s=20, workers=1, deterministic=deterministic)
    res = solve_problem(p, params)
    assert any(calls), "some search was stopped to be re-centred"
    assert res.status == "proven_optimal" and res.g_exact is not None and res.certified_lower_bound is not None
    assert res.certified_lower_bound <= best.g + 1e-12 and res.g_exact <= best.g * (1 + 1e-4) + 1e-12
    if deterministic:
        again = solve_problem(p, params)
        assert again.to_json_dict() | {"time_s": 0} == res.to_json_dict() | {"time_s": 0}


def test_solver_is_not_worse_than_its_greedy_hint() -> None:
    p = tiny(6)
    _, ev = solve_greedy(p)
    res = solve_problem(p, FAST)
    assert ev is not None and ev.feasible
    assert res.g_exact is not None and res.g_exact <= ev.g + 1e-12


def test_solve_dispatches_a_problem_and_rejects_list_modes() -> None:
    p = tiny(3)
    assert solve(p, params=FAST).g_exact == pytest.approx(solve_problem(p, FAST).g_exact)
    with pytest.raises(InputError):
        solve(p, params=dataclasses.replace(FAST, mode="joint"))


# ------------------------------------------------------------------ infeasibility
def test_precheck_names_the_room_over_its_ceiling() -> None:
    p = tiny(0)
    room = p.rooms[1]
    big = InstanceOption("huge", 1.5, 1.5, 1.0, True, (next(iter(room.finishes)),))
    slot = CategorySlot("sofa", 1, 1, (big,))
    bad = dataclasses.replace(room, categories=(*room.categories, slot), ceiling=0.05, required=("sofa",))
    q = dataclasses.replace(p, rooms=(p.rooms[0], bad))
    res = solve_problem(q, dataclasses.replace(FAST, strict=True))
    assert res.status == "infeasible"
    assert any(room.room_id in line and "may be furnished" in line for line in res.explanation)
    with pytest.raises(InfeasibleError, match=room.room_id):
        res.raise_if_infeasible()
    # not strict (the default): the other room is furnished and certified, this one reported
    part = solve_problem(q, FAST)
    assert part.status == "partial" and set(part.unfurnished) == {room.room_id}
    assert "smallest sofa (required) needs 2.25 m2" in part.unfurnished[room.room_id]
    assert part.scene is not None and [r.room_id for r in part.scene.rooms] == [p.rooms[0].room_id]
    alone = solve_problem(dataclasses.replace(p, rooms=(p.rooms[0],)), FAST)
    assert part.g_exact == pytest.approx(alone.g_exact)


def test_precheck_names_a_required_category_without_a_fitting_instance() -> None:
    p = tiny(1)
    room = p.rooms[0]
    wide = InstanceOption("wide", 50.0, 0.5, 1.0, True, (next(iter(room.finishes)),))
    bad = dataclasses.replace(room, categories=(*room.categories, CategorySlot("bed", 1, 1, (wide,))))
    q = dataclasses.replace(p, rooms=(bad, p.rooms[1]))
    lines = explain_problem(q)
    assert len(lines) == 1 and room.room_id in lines[0] and "'bed'" in lines[0]
    assert solve_problem(q, dataclasses.replace(FAST, strict=True)).status == "infeasible"


def test_cpsat_infeasibility_is_named_by_room() -> None:
    # the fallback behind the pre-check: every room solved on its own, the infeasible one named
    p = tiny(2)
    room = p.rooms[1]
    cls = next(iter(room.finishes))
    side = (room.area * room.ceiling) ** 0.5 * 0.8
    a = CategorySlot("sofa", 1, 1, (InstanceOption("a", side, side, 1.0, True, (cls,)),))
    c = CategorySlot("desk", 1, 1, (InstanceOption("c", side, side, 1.0, True, (cls,)),))
    bad = dataclasses.replace(room, categories=(a, c), group_pairs=(), required=("sofa", "desk"))
    q = dataclasses.replace(p, rooms=(p.rooms[0], bad))
    assert any(room.room_id in line for line in explain_problem(q))
    lines = _explain_by_rooms(q, FAST)
    assert len(lines) == 1 and lines[0].startswith(f"room {room.room_id}:")


# ------------------------------------------------------------------ joint
def joint_problem(seed: int, n_rooms: int = 2, n_opts: int = 2) -> JointProblem:
    probs = [random_problem(seed * 10 + k, n_rooms=n_rooms, n_categories=2, n_instances=2, n_finishes=2)
             for k in range(n_opts)]
    rooms, lrooms = [], []
    for r in range(n_rooms):
        opts = []
        for k, p in enumerate(probs):
            rp = dataclasses.replace(p.rooms[r], room_id=f"room{r}", list_id=f"opt{k}", labels=("bedroom",))
            opts.append((ListOption(f"opt{k}", tuple(s.category for s in rp.categories), 0.3 + 0.1 * k + 0.05 * r), rp))
        rooms.append(JointRoom(f"room{r}", tuple(opts)))
        lrooms.append(ListRoom(f"room{r}", ("bedroom",), tuple(o for o, _ in opts)))
    form = probs[0].formulation.replace(**{"joint.h_weight": 0.2})
    return JointProblem(f"joint{seed}", tuple(rooms), ListProblem(f"joint{seed}", tuple(lrooms), form), form)


@pytest.mark.parametrize("seed", [0, 1])
def test_joint_mode_matches_enumeration_of_choices(seed: int) -> None:
    jp = joint_problem(seed)
    hw = jp.formulation.joint.h_weight
    best = None
    for combo in itertools.product(*[[o.id for o, _ in jr.options] for jr in jp.rooms]):
        choice = {jr.room_id: c for jr, c in zip(jp.rooms, combo, strict=True)}
        prob = jp.problem_for(choice)
        _, ev = solve_exhaustive(prob)
        j = ev.g - hw * evaluate_lists(jp.list_problem, choice)["H"]
        best = j if best is None else min(best, j)
    assert best is not None
    res = solve_joint(jp, SolveParams(mode="joint", workers=1, deterministic=True, time_limit_s=30))
    assert res.objective_exact is not None and res.certified_lower_bound is not None and res.lists is not None
    err = res.discretisation_error
    assert res.certified_lower_bound <= best + 1e-12 <= res.objective_exact + 2e-12
    assert res.objective_exact <= best + err["total"] + err["lower_bound_slack"] + 1e-12
    assert set(res.lists["choice"]) == {"room0", "room1"}
    assert res.evaluation is not None and res.evaluation.feasible


# ----------------------------------------------------------- per-room decomposition
def test_decomposition_matches_whole_model_and_exhaustive() -> None:
    """Solving room by room gives the exhaustive optimum, and the summed certified bound is
    a valid bound; the whole-house model agrees."""
    from cpscene.solve import room_subproblem, separable

    for seed in (3, 4, 5):
        problem = random_problem(seed, n_rooms=3, n_categories=2, n_instances=2, n_finishes=2)
        assert separable(problem)
        _, best = solve_exhaustive(problem)
        by_rooms = solve_problem(problem, SolveParams(mode="instances", time_limit_s=20, workers=1))
        whole = solve_problem(problem, SolveParams(mode="instances", time_limit_s=20, workers=1, decompose=False))
        err = by_rooms.discretisation_error["total"] + by_rooms.discretisation_error["lower_bound_slack"]
        assert by_rooms.certified_lower_bound is not None and by_rooms.g_exact is not None
        assert by_rooms.certified_lower_bound <= best.g + 1e-12
        assert best.g - 1e-12 <= by_rooms.g_exact <= best.g + err
        assert whole.g_exact is not None and abs(whole.g_exact - by_rooms.g_exact) <= err
        # each room's share: the sub-problems' G add up to the house's G
        parts = sum(evaluate(room_subproblem(problem, i), Scene((by_rooms.scene.rooms[i],))).g  # type: ignore[union-attr]
                    for i in range(len(problem.rooms)))
        assert parts == pytest.approx(by_rooms.g_exact, abs=1e-12)


def test_paper_g3_is_not_decomposed() -> None:
    from cpscene.solve import separable

    problem = random_problem(1, n_rooms=2)
    paper = dataclasses.replace(problem, formulation=problem.formulation.replace(**{"g3.variant": "paper"}))
    assert not separable(paper)


def test_a_failing_room_keeps_the_other_rooms_answers(monkeypatch: pytest.MonkeyPatch) -> None:
    """An exception while solving one room is that room's failure: the house keeps every room's
    greedy or CP-SAT answer, reports at most 'feasible' and names the failure."""
    import cpscene.solve.rooms as solve_mod  # where the per-room solves look up _solve_whole

    p = tiny(3, rooms=3)
    bad = p.rooms[1].room_id
    real = solve_mod._solve_whole

    def flaky(problem: Problem, *args, **kwargs):  # type: ignore[no-untyped-def]
        if problem.rooms[0].room_id == bad and len(problem.rooms) == 1:
            raise RuntimeError("boom")
        return real(problem, *args, **kwargs)

    monkeypatch.setattr(solve_mod, "_solve_whole", flaky)
    res = solve_problem(p, FAST)
    assert res.scene is not None and res.evaluation is not None and res.evaluation.feasible
    assert res.status == "feasible"
    assert any(bad in line and "boom" in line for line in res.explanation)


def test_second_pass_status_replaces_an_unknown_first_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    """A room whose first pass ends without an answer ('unknown') and whose warm-started second
    pass finds one is reported by the second pass's status, not as 'unknown'."""
    import cpscene.solve.rooms as solve_mod  # where the per-room solves look up _solve_whole

    p = tiny(3, rooms=2)
    real = solve_mod._solve_whole
    seen: set[str] = set()

    def first_pass_finds_nothing(problem: Problem, *args, **kwargs):  # type: ignore[no-untyped-def]
        rid = problem.rooms[0].room_id
        if rid not in seen:
            seen.add(rid)
            return Result(status="unknown", explanation=("no answer found within the time limit (UNKNOWN)",))
        return real(problem, *args, **kwargs)

    monkeypatch.setattr(solve_mod, "_solve_whole", first_pass_finds_nothing)
    # zero gap limits: the discretisation slack keeps the second pass at 'optimal_within_gap'
    res = solve_problem(p, SolveParams(mode="instances", workers=1, time_limit_s=10, rel_gap=0.0, abs_gap=0.0))
    assert seen == {r.room_id for r in p.rooms}  # the patch was reached: every room had a failed first pass
    assert res.scene is not None and res.status == "optimal_within_gap"
    rooms = [e for e in res.explanation if e.startswith("room ")]
    assert rooms and all(": optimal_within_gap;" in e for e in rooms), res.explanation


def test_identical_rooms_are_solved_once_and_share_the_answer() -> None:
    """Two rooms identical up to id and position (a hotel floor) get the same answer and bound."""
    from cpscene.solve import _identical_rooms, room_subproblem

    base = random_problem(7, n_rooms=1, n_categories=2, n_instances=2, n_finishes=2)
    r0 = base.rooms[0]
    moved = tuple((x + 10.0, y - 3.0) for x, y in r0.polygon)
    twin = dataclasses.replace(r0, room_id="twin", polygon=moved)
    other = random_problem(8, n_rooms=1, n_categories=2, n_instances=2, n_finishes=2).rooms[0]
    problem = dataclasses.replace(base, rooms=(r0, twin, dataclasses.replace(other, room_id="other")))
    groups = _identical_rooms([room_subproblem(problem, i) for i in range(3)])
    assert groups == [[0, 1], [0, 1], [2]]
    res = solve_problem(problem, SolveParams(mode="instances", time_limit_s=20, workers=1))
    _, best = solve_exhaustive(problem)
    assert res.scene is not None and res.g_exact is not None and res.certified_lower_bound is not None
    assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
    a, b = res.scene.rooms[0], res.scene.rooms[1]
    assert b.room_id == "twin" and a.placements == b.placements
