"""Running one CP-SAT model: solver setup, incumbents verified outside the callback, the status and certificate of the outcome, the greedy hint."""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from cpscene.certificate import gaps, status_of
from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.solve.result import Incumbent, Result, SolveParams, notify
from cpscene.verify import Evaluation, evaluate

#: CP-SAT's probing level for the instance models (``SolverSetup.probing_level``)
INSTANCE_PROBING_LEVEL = 1


def _setup(params: SolveParams, time_limit: float | None = None) -> Any:
    from cpscene.models.cpsat import SolverSetup

    return SolverSetup(
        time_limit_s=float(time_limit if time_limit is not None else params.time_limit_s),
        det_time_limit=params.det_time_limit,
        rel_gap=params.rel_gap,
        abs_gap=params.abs_gap,
        workers=params.workers,
        seed=params.seed,
        deterministic=params.deterministic,
        presolve=params.presolve,
        log=params.log,
        probing_level=INSTANCE_PROBING_LEVEL,
    )


@dataclass
class _Best:
    exact: float = math.inf
    scene: Scene | None = None
    evaluation: Evaluation | None = None
    extra: Any = None


@dataclass
class _Outcome:
    status: str
    best: _Best
    objective: float | None
    bound: float | None
    incumbents: int
    wall: float
    det_time: float
    #: the search was stopped at an answer far below the model's centre (``stop_below``), to be
    #: re-solved around it (``cpscene.solve.whole``); its bound is valid as for any stopped search
    recentred: bool = False


def _run(
    model: Any,
    variables: list[Any],
    scale: int,
    total_error: float,
    score: Callable[[list[int]], tuple[float, Scene, Evaluation, Any] | None],
    params: SolveParams,
    time_limit: float,
    on_incumbent: Callable[[Incumbent], None] | None,
    stop_event: threading.Event | None,
    stop_below: float | None = None,
) -> _Outcome:
    """One CP-SAT run of ``model``; ``stop_below`` (objective units): stop at the first solution
    below it (:class:`~cpscene.models.cpsat.QueueCallback`), an answer to re-centre on."""
    from cpscene.models.cpsat import (
        QueueCallback,
        make_solver,
        solve_interruptibly,
        status_name,
        stop_when_set,
    )

    solver = make_solver(_setup(params, time_limit))
    q: queue.Queue[Any] = queue.Queue()
    cb = QueueCallback(variables, q, stop_below)
    best = _Best()
    lock = threading.Lock()
    t0 = time.perf_counter()

    def consume() -> None:
        while True:
            item = q.get()
            if item is None:
                return
            obj, bound, _wall, values = item
            try:
                scored = score(values)
            except Exception:  # noqa: BLE001 - keep consuming; the failure is logged
                logger.exception("decoding or verifying an incumbent failed")
                continue
            if scored is None:
                continue
            exact, scene, ev, extra = scored
            with lock:
                if exact < best.exact - 1e-15:
                    best.exact, best.scene, best.evaluation, best.extra = exact, scene, ev, extra
                    improved = True
                else:
                    improved = False
            if improved and on_incumbent is not None:
                lb = min(bound / scale - total_error, exact)  # as in the Result: never above a feasible value
                notify(on_incumbent, Incumbent.of(exact, lb, time.perf_counter() - t0, scene))

    consumer = threading.Thread(target=consume, name="cpscene-verify", daemon=True)
    consumer.start()
    done = threading.Event()
    if stop_event is not None:
        stop_when_set(solver, stop_event, done)
    try:
        code, interrupted = solve_interruptibly(solver, model, cb)
        if interrupted:
            logger.info("interrupted: the search stops with its best answer so far")
            if stop_event is not None:  # tells a caller with more searches to run (rooms) to stop
                stop_event.set()
        wall = time.perf_counter() - t0
        st = status_name(code)
        if st in ("OPTIMAL", "FEASIBLE"):
            q.put((solver.objective_value, solver.best_objective_bound, solver.wall_time,
                   [int(solver.value(v)) for v in variables]))
    finally:
        # also on an exception (or Ctrl-C) out of solve: end the stop watcher and the consumer
        # instead of leaving them polling / blocked for the rest of the process
        done.set()
        q.put(None)
        consumer.join()
    has = st in ("OPTIMAL", "FEASIBLE")
    return _Outcome(
        status=st,
        best=best,
        objective=float(solver.objective_value) / scale if has else None,
        bound=float(solver.best_objective_bound) / scale if has else None,
        incumbents=cb.count,
        wall=wall,
        det_time=float(solver.deterministic_time),
        recentred=cb.stopped_early and st == "FEASIBLE",
    )


def _certified_result(out: _Outcome, value: float, model: Any, fp: str, t0: float, params: SolveParams,
                      common: Mapping[str, Any], lower_bound: float | None = None, **extra: Any) -> Result:
    """The Result of a run with a verified answer; ``value`` is the exact objective the
    certificate bounds (G, or J in joint mode), ``model`` the InstanceModel or JointModel;
    ``lower_bound`` a certified bound found otherwise (a refined model's), kept if higher.
    The status follows ``cpscene.certificate.status_of``: the search is complete when CP-SAT
    proved its surrogate optimal."""
    ev = out.best.evaluation
    assert ev is not None and out.best.scene is not None
    lb = (out.bound if out.bound is not None else -math.inf) - model.lower_bound_slack
    if lower_bound is not None:
        lb = max(lb, lower_bound)
    lb = min(lb, value)  # a valid lower bound never exceeds a feasible value (guards float noise)
    gap, rel = gaps(value, lb)
    return Result(
        tolerance=params.rel_gap,
        status=status_of(rel, out.status == "OPTIMAL", params.rel_gap),
        g_exact=ev.g,
        terms=dict(ev.terms),
        certified_lower_bound=lb if math.isfinite(lb) else None,
        gap_abs=gap,
        gap_rel=rel,
        time_s=time.perf_counter() - t0,
        deterministic_time=out.det_time,
        scene=out.best.scene,
        evaluation=ev,
        cpsat_status=out.status,
        cpsat_objective=out.objective,
        cpsat_bound=out.bound,
        discretisation_error=_errors(model.errors, model.over),
        scale=model.scale,
        model_fingerprint=fp,
        incumbents=out.incumbents,
        **common,
        **extra,
    )


def _greedy(problem: Problem) -> Scene | None:
    """The hint: the feasible answer of ``cpscene.baselines.greedy`` (deterministic), if any."""
    from cpscene.baselines.greedy import solve_greedy

    try:
        res = solve_greedy(problem)
    except Exception:  # noqa: BLE001 - a failing hint must never fail the solve
        logger.exception("greedy hint failed; solving without a hint")
        return None
    if res.scene is None or res.evaluation is None or not res.evaluation.feasible:
        return None
    return res.scene


def _polished(problem: Problem, scene: Scene) -> Scene:
    """``scene`` after the local descent of ``cpscene.baselines.greedy.descend`` (deterministic),
    when it is feasible and better by the exact G; else ``scene``. A better hint gives the instance
    model a lower cap, hence a finer scale and narrower windows (``cpscene.models.scale``): on the
    multi-label rooms the greedy answer's G was 10-800 times the optimum's, and CP-SAT spent its
    budget finding what the descent finds in a tenth of a second."""
    from cpscene.baselines._fast import FastProblem
    from cpscene.baselines.greedy import descend

    try:
        fp = FastProblem(problem)
        states = fp.states_from_scene(scene)
        if states is None:
            return scene
        moved = descend(fp, states)

        def total(sts: list[Any]) -> float:  # the exact G on index states (``_fast``, tested against verify)
            return fp.total([fr.parts(st) for fr, st in zip(fp.rooms, sts, strict=True)])

        if not total(moved) < total(states) - 1e-15:
            return scene  # the descent found nothing: no scene to build and verify
        better = fp.scene(moved)
        feasible = evaluate(problem, better).feasible
    except Exception:  # noqa: BLE001 - a failing hint must never fail the solve
        logger.exception("polishing the hint failed; keeping it as it is")
        return scene
    return better if feasible else scene


#: an answer CP-SAT did not improve on in time is the annealing baseline's (from the greedy
#: answer) after at most this long, never the greedy answer alone.
ANNEAL_FALLBACK_S = 0.5


#: deterministic mode: the annealing fallback runs this many moves instead of reading the clock.
ANNEAL_FALLBACK_MOVES = 20_000


def _fallback(problem: Problem, seed: int, time_limit_s: float = ANNEAL_FALLBACK_S,
              deterministic: bool = False) -> tuple[Scene, Evaluation] | None:
    """The annealing baseline's answer, when it has one. It starts from the greedy answer polished
    by the descent (``_polished``): with little time left the annealing makes few moves, and the
    greedy answer alone kept mismatched group pairs (G2 up to 8.8 at 200 rooms)."""
    from cpscene.baselines.anneal import solve_anneal

    try:
        g = _greedy(problem)
        start = _polished(problem, g) if g is not None else None
        if deterministic:
            b = solve_anneal(problem, time_limit_s=3600.0, seed=seed, max_iterations=ANNEAL_FALLBACK_MOVES,
                             start=start)
        else:
            b = solve_anneal(problem, time_limit_s=max(0.02, min(ANNEAL_FALLBACK_S, time_limit_s)), seed=seed,
                             start=start)
    except Exception:  # noqa: BLE001 - a failing fallback must never fail the solve
        logger.exception("annealing fallback failed")
        return None
    if b.scene is None or b.evaluation is None or not b.feasible:
        return None
    return b.scene, b.evaluation


def _errors(errors: Mapping[str, float], over: Mapping[str, float]) -> dict[str, float]:
    """Per term the two-sided worst-case error (``G1`` ...), their sum (``total``), per term the
    worst-case excess of the surrogate (``G1_over`` ...) and its sum (``lower_bound_slack``, what
    the certificate subtracts)."""
    out = {k: float(v) for k, v in errors.items()}
    out["total"] = float(sum(errors.values()))
    out.update({f"{k}_over": float(v) for k, v in over.items()})
    out["lower_bound_slack"] = float(sum(over.values()))
    return out


def _transferred(problem: Problem, donor: Any) -> Scene | None:
    """A hint for the single room of ``problem`` from another room's answer ``donor`` (a room of
    the same categories in the same building, solved before): per category the donor's count
    (within the slot's bounds), its instance if usable here, else the usable instance of the same
    part classes closest in footprint, and its finishes where this room offers them. A category
    the donor leaves out stays out unless the slot requires it, which takes the slot's smallest
    usable instance in its first finishes. None when the result is not a feasible answer."""
    from cpscene.problem import usable_instances
    from cpscene.scene import Placement
    from cpscene.scene import RoomScene as _RoomScene
    from cpscene.verify import evaluate

    room = problem.rooms[0]
    placements = []
    for slot in room.categories:
        usable = usable_instances(room, slot)
        got = donor.placement(slot.category)
        theta = min(max(got.theta if got is not None else 0, slot.theta_min), slot.theta_max)
        if theta <= 0 or not usable:
            if slot.theta_min > 0:
                return None
            placements.append(Placement(slot.category, 0, None, {}))
            continue
        ref = next((i for i in slot.instances if got is not None and i.id == got.instance_id), None)
        if ref is not None and ref in usable:
            inst = ref
        else:
            same = [i for i in usable if ref is None or set(i.classes) == set(ref.classes)] or usable
            inst = min(same, key=lambda i: (abs(i.area - (ref.area if ref is not None else 0.0)), i.id))
        finishes = {}
        for k in inst.classes:
            names = [f.name for f in room.finishes.get(k, ())]
            want = got.finishes.get(k) if got is not None else None
            finishes[k] = want if want in names else names[0]
        placements.append(Placement(slot.category, theta, inst.id, finishes))
    scene = Scene((_RoomScene(room.room_id, room.list_id, tuple(placements)),))
    try:
        ok = evaluate(problem, scene).feasible
    except Exception:  # noqa: BLE001 - a failing hint must never fail the solve
        logger.exception("transferred hint failed")
        return None
    return scene if ok else None
