"""The per-room decomposition: separability, single-room subproblems, identical rooms solved once, certificates added up."""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.scene import RoomScene, Scene
from cpscene.solve.explain import explain_problem
from cpscene.solve.result import Incumbent, Result, SolveParams
from cpscene.solve.search import _greedy
from cpscene.solve.whole import _solve_whole
from cpscene.verify import evaluate


def separable(problem: Problem) -> bool:
    """Whether G is a sum of independent per-room terms (true unless G3 is the paper's
    ``exp(-sum_i D_i)`` or the coherence term G4 is on: both couple the rooms)."""
    form = problem.formulation
    return (form.g3.variant != "paper" or form.weights.mu3 == 0) and not form.coherent


def room_subproblem(problem: Problem, index: int) -> Problem:
    """Room ``index`` alone, weighted so that its G is exactly the room's share of the house's G:
    G1 and the corrected G3 average over rooms (mu1, mu3 divided by n_r), G2 sums over them."""
    n = len(problem.rooms)
    f = problem.formulation
    scaled = f.replace(**{"weights.mu1": f.weights.mu1 / n, "weights.mu3": f.weights.mu3 / n})
    room = problem.rooms[index]
    return Problem(name=f"{problem.name}/{room.room_id}", rooms=(room,), formulation=scaled)


def _solve_by_rooms(
    problem: Problem,
    params: SolveParams,
    tl: float,
    on_incumbent: Callable[[Incumbent], None] | None,
    stop_event: threading.Event | None,
) -> Result:
    t0 = time.perf_counter()
    n = len(problem.rooms)
    # set by a stop request or by Ctrl-C in any room's search (_run): the rooms after it are skipped
    stop = stop_event if stop_event is not None else threading.Event()
    common: dict[str, Any] = {"seed": params.seed, "workers": 1 if params.deterministic else params.workers,
                              "deterministic": params.deterministic, "mode": "instances", "problem": problem}
    reasons = explain_problem(problem)
    if reasons:
        return Result(status="infeasible", explanation=tuple(reasons), time_s=time.perf_counter() - t0, **common)
    subs = [room_subproblem(problem, i) for i in range(n)]
    # rooms whose problems are identical up to their id and position (a hotel floor's guest rooms)
    # are solved once: the representative's answer and certificate hold for every member
    members = _identical_rooms(subs)
    reps = [i for i in range(n) if members[i][0] == i]
    # the current answer of every room (greedy until CP-SAT has one) and its certified bound;
    # every term is >= 0, so 0 is a valid bound for a room not solved yet
    current: list[Any] = [None] * n
    current_g = [math.inf] * n
    bounds = [0.0] * n
    lock = threading.Lock()
    emitted = [math.inf]

    def offer(i: int, scene: Scene | None, g: float | None) -> None:
        """Keep room i's answer (and its twins') if it beats the current one (its G is the
        room's share)."""
        if scene is not None and g is not None and g < current_g[i] - 1e-15:
            for j in members[i]:
                current[j], current_g[j] = _renamed(scene.rooms[0], problem.rooms[j].room_id), g

    def set_bound(i: int, bound: float) -> None:
        for j in members[i]:
            bounds[j] = max(bounds[j], bound)

    if params.hint or on_incumbent is not None:
        for i in reps:
            g = _greedy(subs[i])
            if g is not None:
                offer(i, g, evaluate(subs[i], g).g)

    def emit() -> None:
        if on_incumbent is None or any(c is None for c in current):
            return
        scene = Scene(tuple(current))
        ev = evaluate(problem, scene)
        if not ev.feasible or ev.g >= emitted[0] - 1e-15:
            return
        emitted[0] = ev.g
        lb = min(sum(bounds), ev.g)
        gap = ev.g - lb
        try:
            on_incumbent(Incumbent(ev.g, lb, gap, gap / max(1.0, abs(ev.g)), time.perf_counter() - t0, scene))
        except Exception:  # noqa: BLE001 - a user callback must not kill the solve
            logger.exception("on_incumbent callback failed")

    def attempt(i: int, sub_params: SolveParams, budget: float, cb: Callable[[Incumbent], None] | None,
                hint_scene: Scene | None = None) -> Result:
        """Room i's solve; a failure is that room's ``unknown`` (logged), so the other rooms'
        answers and bounds are kept."""
        try:
            return _solve_whole(subs[i], sub_params, budget, cb, stop, hint_scene=hint_scene)
        except KeyboardInterrupt:  # Ctrl-C outside CP-SAT (building the room's model): stop here
            stop.set()
            return Result(status="unknown", explanation=("interrupted",))
        except Exception as exc:  # noqa: BLE001 - one room's failure must not lose the others
            logger.exception("room %s: solving failed", problem.rooms[i].room_id)
            return Result(status="unknown", explanation=(f"solving failed: {type(exc).__name__}: {exc}",))

    emit()
    # time is shared in proportion to a room's model size (its candidate instances), and what a
    # room leaves unused goes to the rooms after it
    weight = [1.0 + sum(len(s.instances) for s in r.categories) for r in problem.rooms]
    order = sorted(reps, key=lambda k: (weight[k], k))  # small rooms first: leftovers go to big ones
    results: list[Result] = [Result(status="unknown")] * n
    for pos, i in enumerate(order):
        share = weight[i] / sum(weight[k] for k in order[pos:])
        budget = max((tl - (time.perf_counter() - t0)) * share, 0.05)
        sub_params = params
        if params.deterministic:
            det = params.det_time_limit if params.det_time_limit is not None else params.time_limit_s
            sub_params = dataclasses.replace(params, det_time_limit=det * weight[i] / sum(weight[k] for k in reps))

        def room_incumbent(inc: Incumbent, i: int = i) -> None:
            with lock:
                offer(i, inc.scene, inc.g_exact)
                emit()

        if stop.is_set():
            res = Result(status="unknown", explanation=("stopped before this room was solved",))
        else:
            # the greedy answer computed above is the hint (saves _solve_whole a second greedy run)
            first_hint = Scene((current[i],)) if params.hint and current[i] is not None else None
            res = attempt(i, sub_params, budget, room_incumbent if on_incumbent else None, first_hint)
        for j in members[i]:
            results[j] = res
        with lock:
            offer(i, res.scene, res.g_exact)
            if res.certified_lower_bound is not None:
                set_bound(i, max(0.0, res.certified_lower_bound))
            emit()
    # second pass: the time the first pass left goes to the rooms still open, largest gap first,
    # warm-started from their best answer; a room's bound only ever improves
    open_rooms = sorted(
        (i for i in reps if results[i].status not in ("proven_optimal", "optimal_within_gap", "infeasible")
         and current[i] is not None),
        key=lambda k: -(current_g[k] - bounds[k]),
    )
    for pos, i in enumerate(open_rooms):
        left = tl - (time.perf_counter() - t0)
        if left < 0.5 or params.deterministic or stop.is_set():
            break
        budget = left / (len(open_rooms) - pos)

        def room_incumbent2(inc: Incumbent, i: int = i) -> None:
            with lock:
                offer(i, inc.scene, inc.g_exact)
                emit()

        res = attempt(i, params, budget, room_incumbent2 if on_incumbent else None, hint_scene=Scene((current[i],)))
        prev = results[i]
        with lock:
            offer(i, res.scene, res.g_exact)
            if res.certified_lower_bound is not None:
                set_bound(i, res.certified_lower_bound)
            emit()
        # the better of the two passes' statuses (a first pass stopped without an answer is 'unknown',
        # a warm-started second pass that finds one is 'feasible')
        rank = ("proven_optimal", "optimal_within_gap", "feasible", "unknown")
        merged_status = min(res.status, prev.status, key=lambda st: rank.index(st) if st in rank else len(rank))
        merged = dataclasses.replace(
            res, status=merged_status, incumbents=prev.incumbents + res.incumbents,
            deterministic_time=prev.deterministic_time + res.deterministic_time,
        )
        for j in members[i]:
            results[j] = merged
    total_time = time.perf_counter() - t0
    det_time = sum(results[i].deterministic_time for i in reps)
    fp = "|".join(r.model_fingerprint for r in results)
    import hashlib

    fingerprint = hashlib.sha256(fp.encode()).hexdigest()[:16]
    errors: dict[str, float] = {}
    for r in results:
        for k, v in r.discretisation_error.items():
            errors[k] = errors.get(k, 0.0) + v
    n_inc = sum(results[i].incumbents for i in reps)
    if any(r.status == "infeasible" for r in results):
        expl = tuple(line for r in results if r.status == "infeasible" for line in r.explanation)
        return Result(status="infeasible", explanation=expl, time_s=total_time, deterministic_time=det_time,
                      model_fingerprint=fingerprint, discretisation_error=errors, incumbents=n_inc, **common)
    if any(c is None for c in current):
        missing = [i for i, c in enumerate(current) if c is None]
        return Result(status="unknown", time_s=total_time, deterministic_time=det_time, incumbents=n_inc,
                      model_fingerprint=fingerprint, discretisation_error=errors,
                      explanation=tuple(f"room {problem.rooms[i].room_id}: "
                                        + ("; ".join(results[i].explanation) or "no answer found within the time limit")
                                        for i in missing),
                      **common)
    scene = Scene(tuple(current))
    ev = evaluate(problem, scene)
    lb = min(sum(bounds), ev.g)
    gap = ev.g - lb
    # every room is certified against its own tolerance, so the house's is their sum
    tol = sum(r.tolerance if r.tolerance is not None else params.abs_gap + params.rel_gap for r in results)
    if all(r.status == "proven_optimal" for r in results) and gap <= tol:
        status = "proven_optimal"
    elif all(r.status in ("proven_optimal", "optimal_within_gap") for r in results) and gap <= tol:
        status = "optimal_within_gap"
    else:
        status = "feasible"
    objs = [r.cpsat_objective for r in results]
    bnds = [r.cpsat_bound for r in results]
    return Result(
        status=status,
        tolerance=tol,
        g_exact=ev.g,
        terms=dict(ev.terms),
        certified_lower_bound=lb,
        gap_abs=gap,
        gap_rel=gap / max(1.0, abs(ev.g)),
        time_s=total_time,
        deterministic_time=det_time,
        scene=scene,
        evaluation=ev,
        cpsat_status="+".join(r.cpsat_status or r.status for r in results),
        cpsat_objective=sum(o for o in objs if o is not None) if all(o is not None for o in objs) else None,
        cpsat_bound=sum(b for b in bnds if b is not None) if all(b is not None for b in bnds) else None,
        discretisation_error=errors,
        scale=max((r.scale for r in results), default=0),
        model_fingerprint=fingerprint,
        incumbents=n_inc,
        explanation=tuple(f"room {problem.rooms[i].room_id}: {r.status}" + "".join(f"; {e}" for e in r.explanation)
                          for i, r in enumerate(results) if r.status not in ("proven_optimal", "optimal_within_gap")),
        **common,
    )


def _renamed(room: RoomScene, room_id: str) -> RoomScene:
    return room if room.room_id == room_id else dataclasses.replace(room, room_id=room_id)


def _identical_rooms(subs: list[Problem]) -> list[list[int]]:
    """For every room, the indices of the rooms whose single-room problems are identical up to the
    room id and a translation of the polygon (the representative, the smallest index, first).
    Fitting is translation-invariant and the objective does not see positions, so one answer and
    one certificate serve them all."""
    import json

    def key(sub: Problem) -> str:
        d = sub.to_json_dict()
        room = d["rooms"][0]
        room["room_id"] = ""
        pts = room["polygon"]
        x0 = min(p[0] for p in pts)
        y0 = min(p[1] for p in pts)
        room["polygon"] = [[round(x - x0, 9), round(y - y0, 9)] for x, y in pts]
        d["name"] = ""
        return json.dumps(d, sort_keys=True)

    keys = [key(sub) for sub in subs]
    first: dict[str, int] = {}
    groups: dict[int, list[int]] = {}
    for i, k in enumerate(keys):
        groups.setdefault(first.setdefault(k, i), []).append(i)
    return [groups[first[k]] for k in keys]
