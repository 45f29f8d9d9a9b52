"""Baseline solvers that do not use CP-SAT, all scored with the same exact G.

Common interface (every entry of :data:`BASELINES`)::

    solve_<name>(problem: Problem, *, time_limit_s: float = 10.0, seed: int = 0,
                 on_incumbent: Callable[[float, float, Scene], None] | None = None) -> BaselineResult

- ``greedy``: the paper's iterative selection (list order, minima first, marginal exact G,
  ceiling-aware); deterministic, ignores ``time_limit_s`` and ``seed``.
- ``anneal``: simulated annealing from the greedy answer (Magic Decorator lineage); seeded.
- ``milp``: the linearised instance model solved by SCIP (OR-Tools pywraplp) with a valid
  lower bound in exact G units.
- ``exhaustive``: :func:`cpscene.baselines.exhaustive.solve_exhaustive` (exact optimum,
  ``lower_bound`` = optimum; only for tiny problems, ``status = "unknown"`` when too large).

:class:`~cpscene.baselines.result.BaselineResult` fields: ``method``, ``scene``, ``evaluation``
(``cpscene.verify.evaluate(problem, scene)``), ``g_exact``, ``feasible``, ``time_s``,
``iterations``, ``lower_bound`` (None unless proven), ``status`` (optimal, feasible, infeasible,
unknown), ``trace`` ((elapsed_s, g_exact incumbent, bound or None), ...).
``on_incumbent(elapsed, g, scene)`` fires on each improvement. See ``docs/baselines.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cpscene.baselines.result import STATUSES, BaselineResult, IncumbentCallback, Tracker
from cpscene.errors import InfeasibleError, InputError
from cpscene.log import logger
from cpscene.problem import Problem


def solve_greedy(problem: Problem, **kw: Any) -> BaselineResult:
    from cpscene.baselines.greedy import solve_greedy as f

    return f(problem, **kw)


def solve_anneal(problem: Problem, **kw: Any) -> BaselineResult:
    from cpscene.baselines.anneal import solve_anneal as f

    return f(problem, **kw)


def solve_milp(problem: Problem, **kw: Any) -> BaselineResult:
    from cpscene.baselines.milp import solve_milp as f

    return f(problem, **kw)


def solve_exhaustive_baseline(
    problem: Problem,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    on_incumbent: IncumbentCallback | None = None,
    max_states: int = 2_000_000,
) -> BaselineResult:
    """:func:`~cpscene.baselines.exhaustive.solve_exhaustive` in the common interface
    (``time_limit_s`` is not enforced; ``max_states`` bounds the work instead)."""
    from cpscene.baselines.exhaustive import room_space_size, solve_exhaustive

    del time_limit_s, seed
    tr = Tracker(on_incumbent)
    n = sum(room_space_size(r) for r in problem.rooms)
    try:
        scene, ev = solve_exhaustive(problem, max_states=max_states)
    except InfeasibleError:
        return BaselineResult("exhaustive", None, None, float("inf"), False, tr.elapsed(), n, None, "infeasible", ())
    except InputError as exc:
        logger.info("exhaustive: %s", exc)
        return BaselineResult("exhaustive", None, None, float("inf"), False, tr.elapsed(), 0, None, "unknown", ())
    tr.offer(ev.g, lambda: scene, ev.g)
    return BaselineResult(
        "exhaustive", scene, ev, ev.g, ev.feasible, tr.elapsed(), n, ev.g, "optimal", tuple(tr.trace)
    )


#: name -> solver with the common interface.
BASELINES: dict[str, Callable[..., BaselineResult]] = {
    "greedy": solve_greedy,
    "anneal": solve_anneal,
    "milp": solve_milp,
    "exhaustive": solve_exhaustive_baseline,
}

__all__ = [
    "BASELINES",
    "STATUSES",
    "BaselineResult",
    "IncumbentCallback",
    "solve_anneal",
    "solve_exhaustive_baseline",
    "solve_greedy",
    "solve_milp",
]
