"""The instance stage as one CP-SAT model (a whole house, or one room of the per-room decomposition)."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.solve.explain import _explain_by_rooms, explain_problem
from cpscene.solve.result import Incumbent, Result, SolveParams
from cpscene.solve.search import (
    _certified_result,
    _errors,
    _fallback,
    _greedy,
    _Outcome,
    _polished,
    _run,
)
from cpscene.verify import Evaluation, evaluate


def _solve_whole(
    problem: Problem,
    params: SolveParams,
    tl: float,
    on_incumbent: Callable[[Incumbent], None] | None,
    stop_event: threading.Event | None,
    hint_scene: Scene | None = None,
    cuts: Mapping[str, Sequence[Sequence[tuple[str, Sequence[str], int]]]] | None = None,
    room_budget: bool = False,
    polish: bool | None = None,
) -> Result:
    """``cuts``: per room id the layout stage's cores to cut off (``InstanceModel.add_layout_cut``).
    ``room_budget``: ``tl`` is one room's CP-SAT budget in the per-room time plan, which accounts
    for the building of the model and the hint itself (``cpscene.solve.rooms``): the search gets all
    of it, and a search without an answer returns none (the plan anneals the rooms left without
    one at its end) instead of annealing here. ``polish``: polish the hint (``search._polished``);
    None: when the search gets at least ``POLISH_MIN_S``."""
    from cpscene.models.instances import build_instance_model

    def with_cuts(model: Any) -> Any:
        return _with_cuts(model, cuts)

    t0 = time.perf_counter()
    common: dict[str, Any] = {"seed": params.seed, "workers": 1 if params.deterministic else params.workers,
              "deterministic": params.deterministic, "mode": "instances", "problem": problem}
    reasons = explain_problem(problem)
    if reasons:
        return Result(status="infeasible", explanation=tuple(reasons), time_s=time.perf_counter() - t0, **common)
    hint = (hint_scene if hint_scene is not None else _greedy(problem)) if params.hint or params.refine else None
    if polish is None:
        polish = _polish_budget(params, tl, room_budget) >= POLISH_MIN_S
    if hint is not None and params.hint and not cuts and polish:
        hint = _polished(problem, hint)
    # with a known answer the first model is already the finer surrogate around it (as fast to
    # solve, and its bound is valid); the refinement rounds below re-centre it on better answers
    # (not with the layout stage's cuts: the greedy answer may be one they cut off, and a cap at its
    # G would cut off every placeable answer)
    refine = _refinement_around(problem, hint) if params.refine and hint is not None and not cuts else None
    im = with_cuts(build_instance_model(problem, refine=refine))
    fp = im.fingerprint()
    if params.hint and hint is not None:
        im.add_hint(hint)

    def score(values: list[int]) -> tuple[float, Scene, Evaluation, Any] | None:
        sc = im.decode_values(values)
        ev = evaluate(problem, sc)
        if not ev.feasible:
            logger.debug("incumbent rejected by the verifier: %s", [v.code for v in ev.violations])
            return None
        return ev.g, sc, ev, None

    # the limit is the wall clock of this call: building the model and the hint took some of it
    # (the search keeps at least half of its budget, so a small room still gets its answer)
    tl_run = tl if params.deterministic or room_budget else max(0.05, 0.5 * tl, tl - (time.perf_counter() - t0))
    out = _run(im.model, im.variables, im.scale, im.lower_bound_slack, score, _search_params(params), tl_run,
               on_incumbent, stop_event, stop_below=_recentre_below(params, refine, im.scale))
    if out.status == "INFEASIBLE":
        return Result(status="infeasible", explanation=tuple(_explain_by_rooms(problem, params)),
                      cpsat_status=out.status, time_s=time.perf_counter() - t0, model_fingerprint=fp,
                      discretisation_error=_errors(im.errors, im.over), scale=im.scale, **common)
    if out.best.scene is None and out.status in ("OPTIMAL", "FEASIBLE"):
        # every incumbent broke the exact ceiling inside the relaxed rounding margin: re-solve with
        # the strict (rounded-up) ceiling for the answer; the relaxed model's bound stays valid.
        strict = with_cuts(build_instance_model(problem, strict_ceiling=True, scale=im.scale, refine=refine))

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
    if (out.best.scene is None or out.best.evaluation is None) and out.status != "INFEASIBLE":
        fb = (_fallback(problem, params.seed, deterministic=params.deterministic)
              if hint is not None and not room_budget else None)
        if fb is not None:  # CP-SAT found nothing in time: the annealing answer, its bound CP-SAT's (or 0)
            out.best.scene, out.best.evaluation, out.best.exact = fb[0], fb[1], fb[1].g
            res = _certified_result(out, fb[1].g, im, fp, t0, params, common,
                                    lower_bound=0.0 if out.bound is None else None)
            return dataclasses.replace(res, explanation=(
                "no CP-SAT answer within the time limit: the annealing baseline's answer", _what_limits(res, params)))
    if out.best.scene is None or out.best.evaluation is None:
        return Result(status="unknown", cpsat_status=out.status, time_s=time.perf_counter() - t0,
                      deterministic_time=out.det_time, model_fingerprint=fp, incumbents=out.incumbents,
                      discretisation_error=_errors(im.errors, im.over), scale=im.scale,
                      explanation=(f"no answer found within the time limit ({out.status})",), **common)
    res = _certified_result(out, out.best.evaluation.g, im, fp, t0, params, common)
    if params.refine and (res.status == "optimal_within_gap" or out.recentred):
        centre = refine.g_cap if refine is not None else None  # the hint's exact G
        res = _refine(problem, out, res, params, t0 + tl, on_incumbent, stop_event, fp, t0, common, centre,
                      cuts)
    if res.status != "proven_optimal" and res.gap_rel is not None:
        res = dataclasses.replace(res, explanation=(*res.explanation, _what_limits(res, params)))
    return res


#: the hint is polished (``search._polished``) only for a search of at least this many seconds,
#: unless the caller says otherwise (the per-room plan polishes every room's first hint whatever
#: its budget, ``cpscene.solve.rooms``).
POLISH_MIN_S = 1.0


def _polish_budget(params: SolveParams, tl: float, room_budget: bool) -> float:
    """The search time the polish is weighed against: the deterministic limit in deterministic
    mode (a clock-dependent choice would make two runs differ), else the budget."""
    if params.deterministic:
        return params.det_time_limit if params.det_time_limit is not None else params.time_limit_s
    return tl


#: refinement rounds after the first proof of the surrogate (each exact at the answer it starts from).
REFINE_ROUNDS = 3
#: a search around an answer of exact G g stops at its first answer whose surrogate is below
#: RECENTRE_RATIO * g, and the model is rebuilt around that answer (at most RECENTRE_ROUNDS times
#: per solve): the cap, the windows and the scale come from g, and a model around a much better
#: answer is smaller and proves much faster (on the multi-label rooms the proof of the first model
#: took 3-10 times the deterministic time of the re-centred one).
RECENTRE_RATIO = 0.5
RECENTRE_ROUNDS = 4


def _recentre_below(params: SolveParams, refine: Any, scale: int) -> float | None:
    """The objective (in model units) below which a search around ``refine``'s answer stops to be
    re-centred; None when the model is not centred on an answer."""
    if not params.refine or refine is None or refine.g_cap is None or refine.g_cap <= 0:
        return None
    return RECENTRE_RATIO * refine.g_cap * scale


def _search_params(params: SolveParams) -> SolveParams:
    """CP-SAT's gap limits: with refinement, a quarter of the certificate's tolerance, so that the
    search's own gap leaves room for the discretisation error in the certificate."""
    if not params.refine:
        return params
    return dataclasses.replace(params, rel_gap=params.rel_gap / 4, abs_gap=0.0)


def _with_cuts(model: Any, cuts: Mapping[str, Sequence[Sequence[tuple[str, Sequence[str], int]]]] | None) -> Any:
    """``model`` with the layout stage's Benders cuts (``InstanceModel.add_layout_cut``)."""
    for rid, cores in (cuts or {}).items():
        for core in cores:
            model.add_layout_cut(rid, core)
    return model


def _refinement_around(problem: Problem, scene: Scene) -> Any:
    """The :class:`~cpscene.models.scale.Refinement` centred on a verified answer (None if
    the answer is not feasible)."""
    from cpscene.models.scale import Refinement

    ev = evaluate(problem, scene)
    if not ev.feasible:
        return None
    return Refinement(g_cap=ev.g, anchors={rid: r.palette_distance for rid, r in ev.rooms.items()})


def _refine(problem: Problem, out: _Outcome, res: Result, params: SolveParams, deadline: float,
            on_incumbent: Callable[[Incumbent], None] | None, stop_event: threading.Event | None, fp: str,
            t0: float, common: dict[str, Any], centre: float | None,
            cuts: Mapping[str, Sequence[Sequence[tuple[str, Sequence[str], int]]]] | None = None) -> Result:
    """CP-SAT proved its surrogate optimal but the certified gap is above the tolerance: the gap
    is discretisation error. Re-solve a finer surrogate around the best answer
    (:class:`~cpscene.models.scale.Refinement`: finer roundings, the windows its G allows,
    breakpoints at its distances) with the time left, until the certificate holds, CP-SAT no
    longer proves the refined model, or the time is up. Every refined bound is valid, so the
    highest is kept; the answer is the best verified one over all rounds. ``centre`` is the exact
    G of the answer the current model is centred on (None: the coarse model)."""
    from cpscene.models.instances import build_instance_model

    tight = _search_params(params)
    lb = res.certified_lower_bound
    det = out.det_time
    incumbents = out.incumbents
    rounds = recentres = 0
    while rounds < REFINE_ROUNDS:
        # deterministic mode reads no clock: only the deterministic limit below bounds the rounds
        left = params.time_limit_s if params.deterministic else deadline - time.perf_counter()
        if left < 0.05 or (stop_event is not None and stop_event.is_set()) or res.status == "proven_optimal":
            break
        assert out.best.scene is not None
        moved = centre is None or abs(out.best.exact - centre) > 1e-15
        if not moved and not out.recentred:
            break  # the model is already centred on this answer: a new round would be the same model
        # a search stopped to re-centre on an answer no better than its centre runs once more, to the end
        may_recentre = moved and recentres < RECENTRE_ROUNDS
        centre = out.best.exact
        refine = _refinement_around(problem, out.best.scene)
        # its own scale, from its own (lower) cap: the roundings shrink with the answer
        rim = _with_cuts(build_instance_model(problem, refine=refine), cuts)
        rim.add_hint(out.best.scene)

        def score(values: list[int], rim: Any = rim) -> tuple[float, Scene, Evaluation, Any] | None:
            sc = rim.decode_values(values)
            e = evaluate(problem, sc)
            return (e.g, sc, e, None) if e.feasible else None

        run_params = tight
        if params.deterministic:  # the rounds share the deterministic limit with the first run
            det_left = (params.det_time_limit or params.time_limit_s) - det
            if det_left < 0.05:
                break
            run_params = dataclasses.replace(tight, det_time_limit=det_left)
        out_r = _run(rim.model, rim.variables, rim.scale, rim.lower_bound_slack, score, run_params,
                     left if not params.deterministic else params.time_limit_s, on_incumbent, stop_event,
                     stop_below=_recentre_below(params, refine, rim.scale) if may_recentre else None)
        det += out_r.det_time
        incumbents += out_r.incumbents
        if out_r.bound is not None:
            lb_r = out_r.bound - rim.lower_bound_slack
            lb = lb_r if lb is None else max(lb, lb_r)
        best = out_r.best if out_r.best.exact < out.best.exact else out.best
        # the refined model's run decides whether the search is complete
        out = dataclasses.replace(out_r, best=best, incumbents=incumbents, det_time=det)
        res = _certified_result(out, best.exact, rim, fp, t0, params, common, lower_bound=lb)
        if out_r.recentred:
            recentres += 1
            continue
        rounds += 1
        if out_r.status != "OPTIMAL":
            break
    return res


def _what_limits(res: Result, params: SolveParams) -> str:
    """Why the answer is not proven, in a sentence (the explanation of the status)."""
    gap = f"the certified gap is {res.gap_rel:.3%} of G (tolerance {params.rel_gap:.3%})"
    if res.status == "optimal_within_gap":
        err = res.discretisation_error
        worst = max((k for k in ("G1", "G2", "G3") if k in err), key=lambda k: err[k], default="G3")
        return (f"{gap}: CP-SAT proved its integer surrogate optimal, so what remains is the surrogate's "
                f"discretisation error (largest for {worst}: {err.get(worst, 0.0):.3g} worst case)")
    return f"{gap}: the search stopped at the time limit before it was complete"
