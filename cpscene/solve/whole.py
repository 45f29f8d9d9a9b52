"""The instance stage as one CP-SAT model (a whole house, or one room of the per-room decomposition)."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from typing import Any

from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.solve.explain import _explain_by_rooms, explain_problem
from cpscene.solve.result import Incumbent, Result, SolveParams
from cpscene.solve.search import _certified_result, _errors, _greedy, _run
from cpscene.verify import Evaluation, evaluate


def _solve_whole(
    problem: Problem,
    params: SolveParams,
    tl: float,
    on_incumbent: Callable[[Incumbent], None] | None,
    stop_event: threading.Event | None,
    hint_scene: Scene | None = None,
) -> Result:
    from cpscene.models.instances import build_instance_model

    t0 = time.perf_counter()
    common: dict[str, Any] = {"seed": params.seed, "workers": 1 if params.deterministic else params.workers,
              "deterministic": params.deterministic, "mode": "instances", "problem": problem}
    reasons = explain_problem(problem)
    if reasons:
        return Result(status="infeasible", explanation=tuple(reasons), time_s=time.perf_counter() - t0, **common)
    im = build_instance_model(problem)
    fp = im.fingerprint()
    if params.hint:
        hint = hint_scene if hint_scene is not None else _greedy(problem)
        if hint is not None:
            im.add_hint(hint)

    def score(values: list[int]) -> tuple[float, Scene, Evaluation, Any] | None:
        sc = im.decode_values(values)
        ev = evaluate(problem, sc)
        if not ev.feasible:
            logger.debug("incumbent rejected by the verifier: %s", [v.code for v in ev.violations])
            return None
        return ev.g, sc, ev, None

    out = _run(im.model, im.variables, im.scale, im.lower_bound_slack, score, params, tl, on_incumbent, stop_event)
    if out.status == "INFEASIBLE":
        return Result(status="infeasible", explanation=tuple(_explain_by_rooms(problem, params)),
                      cpsat_status=out.status, time_s=time.perf_counter() - t0, model_fingerprint=fp,
                      discretisation_error=_errors(im.errors, im.over), scale=im.scale, **common)
    if out.best.scene is None and out.status in ("OPTIMAL", "FEASIBLE"):
        # every incumbent broke the exact ceiling inside the relaxed rounding margin: re-solve with
        # the strict (rounded-up) ceiling for the answer; the relaxed model's bound stays valid.
        strict = build_instance_model(problem, strict_ceiling=True, scale=im.scale)

        def score_strict(values: list[int]) -> tuple[float, Scene, Evaluation, Any] | None:
            sc = strict.decode_values(values)
            ev = evaluate(problem, sc)
            return (ev.g, sc, ev, None) if ev.feasible else None

        # the time the first run left (at least a tenth of the limit: a bounded overshoot)
        tl2 = max(tl - (time.perf_counter() - t0), 0.1 * tl)
        out2 = _run(strict.model, strict.variables, strict.scale, im.lower_bound_slack, score_strict, params, tl2,
                    on_incumbent, stop_event)
        out = dataclasses.replace(out2, bound=out.bound, status="FEASIBLE", incumbents=out.incumbents + out2.incumbents,
                                  det_time=out.det_time + out2.det_time)
    if out.best.scene is None or out.best.evaluation is None:
        return Result(status="unknown", cpsat_status=out.status, time_s=time.perf_counter() - t0,
                      deterministic_time=out.det_time, model_fingerprint=fp, incumbents=out.incumbents,
                      discretisation_error=_errors(im.errors, im.over), scale=im.scale,
                      explanation=(f"no answer found within the time limit ({out.status})",), **common)
    return _certified_result(out, out.best.evaluation.g, im, fp, t0, params, common)
