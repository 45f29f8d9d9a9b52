"""Rooms solved over a process pool (jobs) and a Dask LocalCluster: a certified optimum."""

from __future__ import annotations

import pytest

from cpscene.solve import SolveParams, solve_problem
from cpscene.synthetic import random_problem


@pytest.mark.parametrize("extra", [{"jobs": 2, "workers": 1}, {"jobs": 2, "workers": 1, "dask": "local"},
                                   {"workers": 2}, {"workers": 3}], ids=["pool", "dask", "threads", "threads-3"])
def test_rooms_over_workers_give_the_in_process_answer(extra: dict[str, object]) -> None:
    """Over a process pool, a Dask cluster, or in threads of this process (``room_threads``, the
    default with ``workers`` > 1: the rooms search side by side, sharing the workers)."""
    from cpscene.baselines.exhaustive import solve_exhaustive

    p = random_problem(3, n_rooms=3, n_categories=3, n_instances=3, n_finishes=3)
    _, best = solve_exhaustive(p)
    seen: list[float] = []
    spread = solve_problem(p, SolveParams(mode="instances", time_limit_s=30, **extra),  # type: ignore[arg-type]
                           on_incumbent=lambda inc: seen.append(inc.g_exact))
    assert spread.status == "proven_optimal" and spread.g_exact is not None
    assert best.g <= spread.g_exact <= best.g * (1 + 1e-4)
    assert spread.certified_lower_bound is not None and spread.certified_lower_bound <= best.g + 1e-12
    assert spread.scene is not None and [r.room_id for r in spread.scene.rooms] == [r.room_id for r in p.rooms]
    assert seen == sorted(seen, reverse=True) and seen[-1] == pytest.approx(spread.g_exact, abs=1e-12)


def test_a_coarse_first_pass_then_the_tolerance(monkeypatch: pytest.MonkeyPatch) -> None:
    """With little time per room (forced here), the first pass takes every room to the coarse
    FIRST_PASS_GAP and the second pass reopens the rooms whose gap exceeds the house's tolerance:
    the answer is still certified at the tolerance, and no room is called proven at a gap above it."""
    import cpscene.solve.rooms as rooms
    from cpscene.baselines.exhaustive import solve_exhaustive

    monkeypatch.setattr(rooms, "COARSE_FIRST_PASS_S", 1e9)
    p = random_problem(4, n_rooms=3, n_categories=3, n_instances=3, n_finishes=3)
    _, best = solve_exhaustive(p)
    res = solve_problem(p, SolveParams(mode="instances", time_limit_s=30, workers=1))
    assert res.g_exact is not None and res.certified_lower_bound is not None
    assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
    assert res.status == "proven_optimal" and res.gap_rel is not None and res.gap_rel <= 1e-4
    assert res.room_bounds is not None and set(res.room_bounds) == {r.room_id for r in p.rooms}


def test_a_solved_room_hints_a_room_of_the_same_categories() -> None:
    """The hint moved from one room's answer to another room of the same categories keeps its
    finishes and counts where the other room allows them, and is a feasible answer there."""
    import dataclasses

    from cpscene.problem import Problem
    from cpscene.solve.rooms import room_subproblem
    from cpscene.solve.search import _transferred
    from cpscene.verify import evaluate

    p = random_problem(5, n_rooms=1, n_categories=3, n_instances=3, n_finishes=3)
    a = p.rooms[0]
    b = dataclasses.replace(a, room_id="other", polygon=tuple((1.05 * x + 7.0, 1.05 * y) for x, y in a.polygon),
                            area=a.area * 1.05**2)
    house = Problem(name="two", rooms=(a, b), formulation=p.formulation)
    solved = solve_problem(room_subproblem(house, 0), SolveParams(mode="instances", time_limit_s=20, workers=1))
    assert solved.scene is not None
    donor = solved.scene.rooms[0]
    moved = _transferred(room_subproblem(house, 1), donor)
    assert moved is not None and moved.rooms[0].room_id == "other"
    assert evaluate(room_subproblem(house, 1), moved).feasible
    got = {q.category: q for q in moved.rooms[0].placements}
    for q in donor.placements:
        if q.theta >= 1:
            assert got[q.category].theta == q.theta and dict(got[q.category].finishes) == dict(q.finishes)
