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
