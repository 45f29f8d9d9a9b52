"""MILP baseline: the linearised instance model solved by SCIP (``cpscene.models.milp``).

The MILP objective under-estimates the exact G at every integer answer (tangent cuts for the
G1 square, exact products for G2, an exact nearest-colour assignment and a chord interpolation
of the concave G3 transform), so SCIP's dual bound is a valid lower bound on the exact optimum;
``lower_bound`` is that bound minus a numerical slack of ``BOUND_SLACK`` (SCIP's tolerances).
The model's stated error (``MilpModel.total_error``) bounds G - MILP objective for any answer,
so the status is ``optimal`` when the exact G of the incumbent is within
``total_error + 1e-4 * max(1, |G|) + BOUND_SLACK`` of the bound (1e-4: SCIP's default relative gap
through pywraplp). SCIP is hinted with the greedy answer unless ``hint=False``.
"""

from __future__ import annotations

from cpscene.baselines.greedy import greedy_scene
from cpscene.baselines.result import BaselineResult, IncumbentCallback, Tracker
from cpscene.errors import InputError
from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.verify import evaluate

BOUND_SLACK = 1e-6


def solve_milp(
    problem: Problem,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    on_incumbent: IncumbentCallback | None = None,
    hint: bool = True,
    g2_mode: str = "auto",
) -> BaselineResult:
    """SCIP on the linearised model (see the module docstring). ``on_incumbent`` fires once,
    for the final incumbent (pywraplp reports no intermediate solutions)."""
    from cpscene.models.milp import build_milp, solve_milp_model

    tr = Tracker(on_incumbent)
    if g2_mode not in ("auto", "pairs", "aggregated"):
        raise InputError(f"unknown g2_mode {g2_mode!r} (auto, pairs, aggregated)", "g2_mode")
    try:
        model = build_milp(problem, g2_mode=g2_mode)  # type: ignore[arg-type]
    except InputError as exc:
        logger.info("milp: %s", exc)
        return BaselineResult("milp", None, None, float("inf"), False, tr.elapsed(), 0, None, "infeasible", ())
    if hint:
        model.add_hint(greedy_scene(problem))
    nv, nc = model.size()
    logger.debug("milp: %d variables, %d constraints, stated error %.3g", nv, nc, model.total_error)
    remaining = max(0.05, time_limit_s - tr.elapsed())
    out = solve_milp_model(model, remaining, seed, log=logger.debug)
    lb = None if out.bound is None else out.bound - BOUND_SLACK
    if out.scene is None:
        status = "infeasible" if out.status == "infeasible" else "unknown"
        return BaselineResult("milp", None, None, float("inf"), False, tr.elapsed(), out.nodes, lb, status, tuple(tr.trace))
    ev = evaluate(problem, out.scene)
    scene = out.scene
    tr.offer(ev.g, lambda: scene, lb)
    status = "feasible" if ev.feasible else "unknown"
    if ev.feasible and lb is not None and ev.g - lb <= model.total_error + 1e-4 * max(1.0, abs(ev.g)) + BOUND_SLACK:
        status = "optimal"
    t = tr.elapsed()
    tr.trace.append((t, ev.g, lb))
    return BaselineResult("milp", scene, ev, ev.g, ev.feasible, t, out.nodes, lb, status, tuple(tr.trace))


__all__ = ["BOUND_SLACK", "solve_milp"]
