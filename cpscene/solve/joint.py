"""Joint mode: list choice and instances in one CP-SAT model."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from cpscene.errors import InputError
from cpscene.scene import Scene
from cpscene.solve.explain import explain_room
from cpscene.solve.result import Incumbent, Result, SolveParams
from cpscene.solve.search import _certified_result, _greedy, _run
from cpscene.verify import Evaluation, evaluate


def solve_joint(
    jp: Any,
    params: SolveParams | None = None,
    *,
    on_incumbent: Callable[[Incumbent], None] | None = None,
    stop_event: threading.Event | None = None,
    time_limit: float | None = None,
) -> Result:
    """Joint mode: list choice and instances in one model, minimising J = G - h_weight * H."""
    from cpscene.models.joint import JointProblem, build_joint_model

    assert isinstance(jp, JointProblem)
    params = params or SolveParams(mode="joint")
    t0 = time.perf_counter()
    common: dict[str, Any] = {"seed": params.seed, "workers": 1 if params.deterministic else params.workers,
              "deterministic": params.deterministic, "mode": "joint"}
    reasons = []
    for jr in jp.rooms:
        per = [explain_room(rp) for _, rp in jr.options]
        if per and all(per):
            reasons.append(f"room {jr.room_id}: every list option is infeasible; first option: {per[0][0]}")
    if reasons:
        return Result(status="infeasible", explanation=tuple(reasons), time_s=time.perf_counter() - t0, **common)
    jm = build_joint_model(jp)
    fp = jm.fingerprint()
    if params.hint:
        choice0 = {}
        for jr in jp.rooms:
            ok = [o.id for o, rp in jr.options if not explain_room(rp)]
            best = max((o for o, _ in jr.options if o.id in ok), key=lambda o: o.score)
            choice0[jr.room_id] = best.id
        hint = _greedy(jp.problem_for(choice0))
        if hint is not None:
            jm.add_hint(choice0, hint)

    def score(values: list[int]) -> tuple[float, Scene, Evaluation, Any] | None:
        choice, sc = jm.decode_values(values)
        prob = jp.problem_for(choice)
        ev = evaluate(prob, sc)
        if not ev.feasible:
            return None
        j, h = jm.exact_objective(ev.g, choice)
        return j, sc, ev, (choice, h, prob)

    tl = float(time_limit if time_limit is not None else params.time_limit_s)
    if not tl > 0:
        raise InputError(f"time limit must be positive, got {tl}", "time_limit_s")
    out = _run(jm.model, jm.variables, jm.scale, jm.lower_bound_slack, score, params, tl, on_incumbent, stop_event)
    if out.status == "INFEASIBLE":
        return Result(status="infeasible", cpsat_status=out.status, model_fingerprint=fp,
                      explanation=("the joint model is infeasible although every room has an option that passes "
                                   "the pre-check; solve sequentially to name the room",),
                      time_s=time.perf_counter() - t0, **common)
    if out.best.scene is None or out.best.evaluation is None:
        return Result(status="unknown", cpsat_status=out.status, time_s=time.perf_counter() - t0,
                      model_fingerprint=fp, incumbents=out.incumbents,
                      explanation=(f"no verified answer within the time limit ({out.status})",), **common)
    choice, h, prob = out.best.extra
    j = out.best.exact
    return _certified_result(
        out, j, jm, fp, t0, params, common, objective_exact=j, problem=prob,
        lists={"H1": h["H1"], "H2": h["H2"], "H": h["H"], "choice": dict(choice),
               "h_weight": jp.formulation.joint.h_weight, "status": "joint"},
    )
