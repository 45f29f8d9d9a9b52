"""Rooms solved over a process pool (jobs) and a Dask LocalCluster: a certified optimum."""

from __future__ import annotations

import pytest

from cpscene.solve import SolveParams, solve_problem
from cpscene.synthetic import random_problem


@pytest.mark.parametrize("extra", [{"jobs": 2}, {"jobs": 2, "dask": "local"}], ids=["pool", "dask"])
def test_rooms_over_workers_give_the_in_process_answer(extra: dict[str, object]) -> None:
    from cpscene.baselines.exhaustive import solve_exhaustive

    p = random_problem(3, n_rooms=3, n_categories=3, n_instances=3, n_finishes=3)
    _, best = solve_exhaustive(p)
    spread = solve_problem(p, SolveParams(mode="instances", time_limit_s=30, workers=1, **extra))  # type: ignore[arg-type]
    assert spread.status == "proven_optimal" and spread.g_exact is not None
    assert best.g <= spread.g_exact <= best.g * (1 + 1e-4)
    assert spread.certified_lower_bound is not None and spread.certified_lower_bound <= best.g + 1e-12
    assert spread.scene is not None and [r.room_id for r in spread.scene.rooms] == [r.room_id for r in p.rooms]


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
