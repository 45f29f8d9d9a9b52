"""The entry points: :func:`solve` (every mode) and :func:`solve_problem` (the instance stage)."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cpscene.certificate import COMPLETE_STATUSES
from cpscene.errors import InfeasibleError, InputError
from cpscene.formulation import Formulation
from cpscene.problem import Problem
from cpscene.solve.arrange import arrange_stage
from cpscene.solve.coupled import relaxed, solve_coupled
from cpscene.solve.explain import explain_room
from cpscene.solve.extracted import extracted, solve_extracted
from cpscene.solve.joint import solve_joint
from cpscene.solve.result import Incumbent, Result, SolveParams
from cpscene.solve.rooms import _solve_by_rooms, separable
from cpscene.solve.whole import _solve_whole
from cpscene.verify import prime_colour_distances


def solve_problem(
    problem: Problem,
    params: SolveParams | None = None,
    *,
    on_incumbent: Callable[[Incumbent], None] | None = None,
    stop_event: threading.Event | None = None,
    time_limit: float | None = None,
) -> Result:
    """The instance stage: CP-SAT on ``problem``, scored and certified (see the module docstring).

    When the objective separates over rooms and ``params.decompose`` is set, every room is
    solved as its own model (:func:`room_subproblem`) and the certificates add up: the house's
    certified lower bound is the sum of the rooms' certified bounds, its G the verifier's G of
    the assembled scene (equal to the sum of the rooms' G)."""
    params = params or SolveParams(mode="instances")
    t0 = time.perf_counter()
    tl = float(time_limit if time_limit is not None else params.time_limit_s)
    if not tl > 0:
        raise InputError(f"time limit must be positive, got {tl}", "time_limit_s")
    deadline = t0 + tl
    tl, full = _instance_share(params, tl), tl
    prime_colour_distances(problem)  # every CIEDE2000 the greedy start, the models and the verifier need
    if not params.strict and len(problem.rooms) > 1:
        unfurnishable = {room.room_id: reasons for room in problem.rooms if (reasons := explain_room(room))}
        if unfurnishable and len(unfurnishable) < len(problem.rooms):
            # the other rooms' solve, both stages, within the wall clock left
            return _partial(problem, unfurnishable, params, max(0.1, deadline - time.perf_counter()), on_incumbent,
                            stop_event)
    if extracted(problem):
        # the paper-literal palette term is not encodable: relaxation, surrogate, local search
        res = solve_extracted(problem, params, tl, on_incumbent, stop_event)
    elif params.decompose and len(problem.rooms) > 1 and separable(problem):
        res = _solve_by_rooms(problem, params, tl, on_incumbent, stop_event)
    elif params.decompose and len(problem.rooms) > 1 and separable(relaxed(problem)) and not params.deterministic:
        # only G4 couples the rooms: the rooms without it bound the coupled optimum from below
        res = solve_coupled(problem, params, tl, on_incumbent, stop_event)
    else:
        res = _solve_whole(problem, params, tl, on_incumbent, stop_event)
    # the arrangement stage (params.layout), a step of its own after the instance stage, until the
    # deadline, and at least for its share of the limit (an overrun of the stages before it does
    # not starve it)
    return arrange_stage(problem, res, params, stop_event, deadline=max(deadline, time.perf_counter() + full - tl))


def _instance_share(params: SolveParams, tl: float) -> float:
    """The instance stage's part of a wall-clock limit ``tl`` that also covers the layout stage:
    ``1 - layout.time_share`` of it (all of it without a layout stage, and in deterministic mode,
    whose limits are per search)."""
    lp = params.layout
    if lp is None or not lp.enabled or params.deterministic:
        return tl
    return tl * (1.0 - lp.time_share)


def _partial(problem: Problem, unfurnishable: dict[str, list[str]], params: SolveParams, tl: float,
             on_incumbent: Callable[[Incumbent], None] | None, stop_event: threading.Event | None) -> Result:
    """A house with rooms that cannot be furnished (``explain_room`` names why): the other rooms
    are solved as a house of their own (G averages over them; its certificate is theirs) and
    the result is ``partial``, the empty rooms listed in ``unfurnished`` with their reasons."""
    rest = dataclasses.replace(problem, rooms=tuple(r for r in problem.rooms if r.room_id not in unfurnishable))
    res = solve_problem(rest, dataclasses.replace(params, strict=True), on_incumbent=on_incumbent,
                        stop_event=stop_event, time_limit=tl)
    why = {rid: "; ".join(line.split(": ", 1)[-1] for line in lines) for rid, lines in unfurnishable.items()}
    lines = tuple(f"room {rid}: left empty: {reason}" for rid, reason in why.items())
    if res.scene is None or res.status not in COMPLETE_STATUSES:
        return dataclasses.replace(res, unfurnished=why, explanation=(*lines, *res.explanation))
    head = (f"{len(rest.rooms)} of {len(problem.rooms)} rooms furnished; their certificate: {res.status}"
            + ("" if res.gap_rel is None else f", gap {res.gap_rel:.3%} of their G"))
    return dataclasses.replace(res, status="partial", unfurnished=why, explanation=(head, *lines, *res.explanation))


def solve(
    house_or_problem: Any,
    style: Any = None,
    formulation: Formulation | str | None = None,
    params: SolveParams | None = None,
    *,
    on_incumbent: Callable[[Incumbent], None] | None = None,
    stop_event: threading.Event | None = None,
    data: Any = None,
) -> Result:
    """Solve a House (or a path to one), a prepared Problem or a JointProblem.

    ``data`` is the :class:`cpscene.data.bundle.DataBundle` a house is prepared with (default:
    the packaged data); a prepared Problem already holds its data. ``params.time_limit_s`` is
    the wall clock of this call (loading, preparation, both stages)."""
    t0 = time.perf_counter()
    from cpscene.models.joint import JointProblem

    params = params or SolveParams()
    if isinstance(house_or_problem, Problem):
        if params.mode in ("joint", "lists"):
            raise InputError(f"mode {params.mode!r} needs a house, not a prepared Problem", "mode")
        return solve_problem(house_or_problem, params, on_incumbent=on_incumbent, stop_event=stop_event)
    if isinstance(house_or_problem, JointProblem):
        return solve_joint(house_or_problem, params, on_incumbent=on_incumbent, stop_event=stop_event)
    house = house_or_problem
    if isinstance(house, str | Path):
        from cpscene.house import load_house

        house = load_house(house)
    from cpscene import prepare
    from cpscene.models.lists import solve_lists

    form = prepare.resolve_formulation(formulation)
    lp = prepare.build_list_problem(house, form, data=data)
    if params.mode == "joint":
        if hasattr(prepare, "build_joint_problem"):
            jp = prepare.build_joint_problem(house, form, style=style, list_problem=lp, data=data)
        else:
            from cpscene.models.joint import joint_problem_from_options

            lp2, options = prepare.build_room_options(house, form, style=style, list_problem=lp, data=data)
            jp = joint_problem_from_options(lp2, options, form, name=getattr(house, "name", None))
        remaining = max(0.1, params.time_limit_s - (time.perf_counter() - t0))
        res = solve_joint(jp, params, on_incumbent=on_incumbent, stop_event=stop_event,
                          time_limit=_instance_share(params, remaining) if not params.deterministic
                          else params.time_limit_s)
        if res.problem is not None:  # arranged, without Benders cuts (they would leave the joint model)
            res = arrange_stage(res.problem, res, params, stop_event, benders=False,
                                deadline=max(t0 + params.time_limit_s,
                                             time.perf_counter() + remaining - _instance_share(params, remaining)))
        return dataclasses.replace(res, time_s=time.perf_counter() - t0)
    # the list stage's share: a quarter of a short limit, at most 2 s + a twelfth of a long one and
    # 10 s (at building scale its gap on H is within 0.5 % after 4 s, docs/recommendation.md)
    list_time = (params.time_limit_s if params.mode == "lists"
                 else max(0.1, min(10.0, params.time_limit_s / 4, 2.0 + params.time_limit_s / 12)))
    try:
        ls = solve_lists(lp, time_limit=list_time, workers=1 if params.deterministic else params.workers,
                         seed=params.seed, log=params.log)
        lists = ls.summary()
        choice = dict(ls.choice)
    except InfeasibleError as exc:
        if not lp.rooms or any(not r.options for r in lp.rooms) or params.mode == "lists":
            return Result(status="infeasible", explanation=tuple(exc.reasons) or (str(exc),), mode=params.mode,
                          seed=params.seed, workers=params.workers, deterministic=params.deterministic)
        # every room has an option, so the list model is feasible: its search found nothing in time
        # (large buildings); each room takes its best-scoring option (H2 is not optimised)
        from cpscene.lists import evaluate_lists

        choice = {r.room_id: max(r.options, key=lambda o: o.score).id for r in lp.rooms}
        h = evaluate_lists(lp, choice)
        lists = {"H1": h["H1"], "H2": h["H2"], "H": h["H"], "choice": dict(choice), "bound": None,
                 "status": f"no list-stage answer in {list_time:g} s ({exc}): each room's best-scoring option"}
    if params.mode == "lists":
        return Result(status=ls.certified_status, lists=lists, mode="lists",
                      time_s=time.perf_counter() - t0, seed=params.seed, workers=params.workers,
                      deterministic=params.deterministic)
    problem = prepare.build_problem(house, choice, form, None, style=style, list_problem=lp, data=data)
    remaining = max(0.1, params.time_limit_s - (time.perf_counter() - t0))
    res = solve_problem(problem, params, on_incumbent=on_incumbent, stop_event=stop_event,
                        time_limit=remaining if not params.deterministic else params.time_limit_s)
    return dataclasses.replace(res, lists=lists, mode=params.mode, time_s=time.perf_counter() - t0)
