"""Solve a house or a prepared problem with CP-SAT and certify the answer (docs/solver.md).

``solve_problem(problem, params)`` runs the instance stage; ``solve(house_or_problem, ...)``
runs the chosen mode: ``sequential`` (list stage, then instance stage), ``joint`` (both in one
model), ``instances`` (a prepared Problem, or a house through the list stage's answer) or
``lists`` (list stage only). Every incumbent is decoded and scored by the exact verifier outside
the CP-SAT callback; the returned scene is the incumbent with the lowest exact objective.

Certificate: ``certified_lower_bound = CP-SAT bound / scale - total discretisation error`` is a
lower bound on the exact optimum; ``gap_abs = g_exact - certified_lower_bound`` and
``gap_rel = gap_abs / max(1, |g_exact|)``.

Infeasibility is returned, not raised: ``Result(status="infeasible", explanation=[...])``
where every line names the room and the reason (the CLI prints it and exits with code 3;
:meth:`Result.raise_if_infeasible` turns it into :class:`~cpscene.errors.InfeasibleError`).
"""

from __future__ import annotations

import dataclasses
import math
import platform
import queue
import threading
import time
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from cpscene.errors import InfeasibleError, InputError
from cpscene.formulation import Formulation
from cpscene.log import logger
from cpscene.problem import Problem, RoomProblem, usable_instances
from cpscene.scene import RoomScene, Scene
from cpscene.verify import Evaluation, evaluate

Mode = Literal["sequential", "joint", "instances", "lists"]
STATUSES = ("proven_optimal", "optimal_within_gap", "feasible", "infeasible", "unknown")
GAP_FORMULA = (
    "gap_abs = g_exact - certified_lower_bound; gap_rel = gap_abs / max(1, |g_exact|); "
    "certified_lower_bound = cpsat_bound - discretisation_error.lower_bound_slack "
    "(per-room decomposition: the sum of the rooms' certified bounds); "
    "proven_optimal needs gap_abs <= tolerance"
)


@dataclass(frozen=True)
class SolveParams:
    mode: Mode = "sequential"
    time_limit_s: float = 30.0
    det_time_limit: float | None = None
    rel_gap: float = 1e-4
    abs_gap: float = 1e-6
    workers: int = 2
    seed: int = 0
    deterministic: bool = False
    hint: bool = True
    presolve: bool = True
    log: bool = False
    #: solve the rooms one at a time when the objective separates over rooms (every variant but
    #: the paper's exp(-sum D)); the house's certified bound is the sum of the rooms' bounds.
    decompose: bool = True

    def __post_init__(self) -> None:
        if self.mode not in ("sequential", "joint", "instances", "lists"):
            raise InputError(f"mode {self.mode!r} is not one of sequential, joint, instances, lists", "mode")
        if not self.time_limit_s > 0:
            raise InputError(f"time limit must be positive, got {self.time_limit_s}", "time_limit_s")
        if self.det_time_limit is not None and not self.det_time_limit > 0:
            raise InputError(f"deterministic time limit must be positive, got {self.det_time_limit}", "det_time_limit")
        if self.rel_gap < 0 or self.abs_gap < 0:
            raise InputError("gap limits must be non-negative", "rel_gap")
        if self.workers < 1:
            raise InputError(f"workers must be >= 1, got {self.workers}", "workers")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "params") -> SolveParams:
        fields = {f.name: f for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {}
        for k, v in data.items():
            if k not in fields:
                raise InputError(f"unknown key {k!r} (allowed: {', '.join(sorted(fields))})", f"{source}.{k}")
            default = fields[k].default
            if k == "det_time_limit":
                if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
                    raise InputError(f"expected a number, got {v!r}", f"{source}.{k}")
                kwargs[k] = None if v is None else float(v)
            elif isinstance(default, bool):
                if not isinstance(v, bool):
                    raise InputError(f"expected true or false, got {v!r}", f"{source}.{k}")
                kwargs[k] = v
            elif isinstance(default, int):
                if isinstance(v, bool) or not isinstance(v, int):
                    raise InputError(f"expected an integer, got {v!r}", f"{source}.{k}")
                kwargs[k] = v
            elif isinstance(default, float):
                if isinstance(v, bool) or not isinstance(v, int | float):
                    raise InputError(f"expected a number, got {v!r}", f"{source}.{k}")
                kwargs[k] = float(v)
            else:
                if not isinstance(v, str):
                    raise InputError(f"expected a string, got {v!r}", f"{source}.{k}")
                kwargs[k] = v
        return cls(**kwargs)

    @classmethod
    def from_toml(cls, path: str | Path) -> SolveParams:
        from cpscene.io import read_user_text

        p = Path(path)
        text = read_user_text(p, "parameter file")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"not valid TOML: {exc}", str(p)) from exc
        return cls.from_dict(data.get("solve", data), str(p))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Incumbent:
    g_exact: float
    certified_lower_bound: float
    gap_abs: float
    gap_rel: float
    elapsed_s: float
    scene: Scene


@dataclass(frozen=True)
class Result:
    status: str
    g_exact: float | None = None
    terms: dict[str, float] = field(default_factory=dict)
    certified_lower_bound: float | None = None
    gap_abs: float | None = None
    gap_rel: float | None = None
    time_s: float = 0.0
    deterministic_time: float = 0.0
    scene: Scene | None = None
    evaluation: Evaluation | None = None
    cpsat_status: str = ""
    #: CP-SAT objective and bound divided by the scale (objective units: G, or J in joint mode).
    cpsat_objective: float | None = None
    cpsat_bound: float | None = None
    discretisation_error: dict[str, float] = field(default_factory=dict)
    scale: int = 0
    seed: int = 0
    workers: int = 1
    deterministic: bool = False
    mode: str = "instances"
    model_fingerprint: str = ""
    incumbents: int = 0
    #: the list stage (when it ran): H1, H2, H, choice {room: option}, status.
    lists: dict[str, Any] | None = None
    #: joint mode: the exact J = G - h_weight * H the certificate refers to.
    objective_exact: float | None = None
    explanation: tuple[str, ...] = ()
    problem: Problem | None = None
    #: the certified gap a proof must reach: ``abs_gap + rel_gap * max(1, |value|)`` for one
    #: model; under the per-room decomposition the sum of the rooms' tolerances.
    tolerance: float | None = None

    @property
    def feasible(self) -> bool:
        return self.scene is not None and self.status in ("proven_optimal", "optimal_within_gap", "feasible")

    def raise_if_infeasible(self) -> None:
        if self.status == "infeasible":
            raise InfeasibleError("no answer exists", list(self.explanation))

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "g_exact": self.g_exact,
            "objective_exact": self.objective_exact,
            "terms": dict(self.terms),
            "certified_lower_bound": self.certified_lower_bound,
            "gap_abs": self.gap_abs,
            "gap_rel": self.gap_rel,
            "gap_formula": GAP_FORMULA,
            "tolerance": self.tolerance,
            "time_s": self.time_s,
            "deterministic_time": self.deterministic_time,
            "scene": self.scene.to_json_dict() if self.scene is not None else None,
            "evaluation": self.evaluation.to_json_dict() if self.evaluation is not None else None,
            "cpsat_status": self.cpsat_status,
            "cpsat_objective": self.cpsat_objective,
            "cpsat_bound": self.cpsat_bound,
            "discretisation_error": dict(self.discretisation_error),
            "scale": self.scale,
            "seed": self.seed,
            "workers": self.workers,
            "deterministic": self.deterministic,
            "mode": self.mode,
            "versions": versions(),
            "model_fingerprint": self.model_fingerprint,
            "incumbents": self.incumbents,
            "lists": self.lists,
            "explanation": list(self.explanation),
        }


def versions() -> dict[str, str]:
    import numpy

    import cpscene
    from cpscene.models.cpsat import ortools_version

    return {
        "python": platform.python_version(),
        "ortools": ortools_version(),
        "numpy": str(numpy.__version__),
        "cpscene": str(getattr(cpscene, "__version__", "unknown")),
    }


# ------------------------------------------------------------------ infeasibility
def explain_room(room: RoomProblem) -> list[str]:
    """Reasons the room has no answer that are visible before search (empty when none found)."""
    out: list[str] = []
    rid = room.room_id
    need = 0.0
    parts: list[str] = []
    for s in room.categories:
        if s.theta_min > s.theta_max:
            out.append(f"room {rid}: {s.category!r} needs at least {s.theta_min} but at most {s.theta_max} copies")
            continue
        if s.theta_min < 1:
            continue
        cands = usable_instances(room, s)
        if not cands:
            if not s.instances and s.catalog_count:
                why = (f"none of the catalog's {s.catalog_count} instances of it fits the room polygon "
                       f"(room area {room.area:.2f} m2)")
            elif not s.instances:
                why = "the catalog has no candidate instance"
            else:
                missing = sorted({k for i in s.instances for k in i.classes if not room.finishes.get(k)})
                why = f"none of its {len(s.instances)} candidate instances fits the room polygon"
                if missing:
                    why += f" or has finishes available (no finishes for class {', '.join(missing)})"
            out.append(f"room {rid}: required category {s.category!r} has no usable instance: {why}")
            continue
        smallest = min((i.area for i in cands if i.floor), default=0.0)
        if all(i.floor for i in cands) and smallest > 0:
            need += s.theta_min * smallest
            parts.append(f"{s.theta_min} x {s.category} {smallest:.2f} m2")
    allow = room.ceiling * room.area
    if need > allow + 1e-9:
        out.append(
            f"room {rid}: the required categories' smallest floor-standing instances need {need:.2f} m2 "
            f"({', '.join(parts)}; {need / room.area:.0%} of {room.area:.2f} m2) but the occupation ceiling "
            f"{room.ceiling:.0%} allows {allow:.2f} m2"
        )
    for forbidden in room.forbidden:
        if any(s.category == forbidden and s.theta_min >= 1 for s in room.categories):
            out.append(f"room {rid}: category {forbidden!r} is both required and forbidden")
    return out


def explain_problem(problem: Problem) -> list[str]:
    return [r for room in problem.rooms for r in explain_room(room)]


def _explain_by_rooms(problem: Problem, params: SolveParams) -> list[str]:
    """Solve every room on its own to name the infeasible ones."""
    from cpscene.models.cpsat import make_solver, status_name
    from cpscene.models.instances import build_instance_model

    out = []
    for room in problem.rooms:
        sub = Problem(problem.name, (room,), problem.formulation)
        im = build_instance_model(sub)
        solver = make_solver(_setup(params, min(params.time_limit_s, 5.0)))
        st = status_name(solver.solve(im.model))
        if st == "INFEASIBLE":
            out.append(f"room {room.room_id}: no combination of counts, instances and finishes satisfies the "
                       f"occupation ceiling {room.ceiling:.0%} and the required categories "
                       f"({', '.join(room.required) or 'none'})")
        elif st not in ("OPTIMAL", "FEASIBLE"):
            out.append(f"room {room.room_id}: undecided on its own ({st})")
    return out or ["every room is feasible on its own but CP-SAT reports the whole problem infeasible (report this)"]


# ------------------------------------------------------------------ running a model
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
) -> _Outcome:
    from cpscene.models.cpsat import (
        QueueCallback,
        make_solver,
        solve_interruptibly,
        status_name,
        stop_when_set,
    )

    solver = make_solver(_setup(params, time_limit))
    q: queue.Queue[Any] = queue.Queue()
    cb = QueueCallback(variables, q)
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
                gap = exact - lb
                try:
                    on_incumbent(Incumbent(exact, lb, gap, gap / max(1.0, abs(exact)), time.perf_counter() - t0, scene))
                except Exception:  # noqa: BLE001 - a user callback must not kill the solve
                    logger.exception("on_incumbent callback failed")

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
    )


def _status(cpsat: str, objective: float | None, bound: float | None, scale: int, exact: float, lb: float,
            params: SolveParams) -> str:
    tol = params.abs_gap + params.rel_gap * max(1.0, abs(exact))
    within = exact - lb <= tol
    if cpsat == "OPTIMAL" and objective is not None and bound is not None:
        closed = abs(objective - bound) * scale < 0.5
        if within:
            return "proven_optimal" if closed else "optimal_within_gap"
    return "feasible"


def separable(problem: Problem) -> bool:
    """Whether G is a sum of independent per-room terms (true unless G3 is the paper's
    ``exp(-sum_i D_i)``, which couples the rooms)."""
    return problem.formulation.g3.variant != "paper" or problem.formulation.weights.mu3 == 0


def room_subproblem(problem: Problem, index: int) -> Problem:
    """Room ``index`` alone, weighted so that its G is exactly the room's share of the house's G:
    G1 and the corrected G3 average over rooms (mu1, mu3 divided by n_r), G2 sums over them."""
    n = len(problem.rooms)
    f = problem.formulation
    scaled = f.replace(**{"weights.mu1": f.weights.mu1 / n, "weights.mu3": f.weights.mu3 / n})
    room = problem.rooms[index]
    return Problem(name=f"{problem.name}/{room.room_id}", rooms=(room,), formulation=scaled)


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
    tl = float(time_limit if time_limit is not None else params.time_limit_s)
    if not tl > 0:
        raise InputError(f"time limit must be positive, got {tl}", "time_limit_s")
    if params.decompose and len(problem.rooms) > 1 and separable(problem):
        return _solve_by_rooms(problem, params, tl, on_incumbent, stop_event)
    return _solve_whole(problem, params, tl, on_incumbent, stop_event)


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


def _certified_result(out: _Outcome, value: float, model: Any, fp: str, t0: float, params: SolveParams,
                      common: Mapping[str, Any], **extra: Any) -> Result:
    """The Result of a run with a verified answer; ``value`` is the exact objective the
    certificate bounds (G, or J in joint mode), ``model`` the InstanceModel or JointModel."""
    ev = out.best.evaluation
    assert ev is not None and out.best.scene is not None
    lb = (out.bound if out.bound is not None else -math.inf) - model.lower_bound_slack
    lb = min(lb, value)  # a valid lower bound never exceeds a feasible value (guards float noise)
    gap = value - lb
    return Result(
        tolerance=params.abs_gap + params.rel_gap * max(1.0, abs(value)),
        status=_status(out.status, out.objective, out.bound, model.scale, value, lb, params),
        g_exact=ev.g,
        terms=dict(ev.terms),
        certified_lower_bound=lb,
        gap_abs=gap,
        gap_rel=gap / max(1.0, abs(value)),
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


def _errors(errors: Mapping[str, float], over: Mapping[str, float]) -> dict[str, float]:
    """Per term the two-sided worst-case error (``G1`` ...), their sum (``total``), per term the
    worst-case excess of the surrogate (``G1_over`` ...) and its sum (``lower_bound_slack``, what
    the certificate subtracts)."""
    out = {k: float(v) for k, v in errors.items()}
    out["total"] = float(sum(errors.values()))
    out.update({f"{k}_over": float(v) for k, v in over.items()})
    out["lower_bound_slack"] = float(sum(over.values()))
    return out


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


def solve(
    house_or_problem: Any,
    style: Any = None,
    formulation: Formulation | str | None = None,
    params: SolveParams | None = None,
    *,
    on_incumbent: Callable[[Incumbent], None] | None = None,
    stop_event: threading.Event | None = None,
) -> Result:
    """Solve a House (or a path to one), a prepared Problem or a JointProblem."""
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
    t0 = time.perf_counter()
    lp = prepare.build_list_problem(house, form)
    if params.mode == "joint":
        if hasattr(prepare, "build_joint_problem"):
            jp = prepare.build_joint_problem(house, form, style=style, list_problem=lp)
        else:
            from cpscene.models.joint import joint_problem_from_options

            lp2, options = prepare.build_room_options(house, form, style=style, list_problem=lp)
            jp = joint_problem_from_options(lp2, options, form, name=getattr(house, "name", None))
        remaining = max(0.1, params.time_limit_s - (time.perf_counter() - t0))
        res = solve_joint(jp, params, on_incumbent=on_incumbent, stop_event=stop_event,
                          time_limit=remaining if not params.deterministic else params.time_limit_s)
        return dataclasses.replace(res, time_s=time.perf_counter() - t0)
    list_time = params.time_limit_s if params.mode == "lists" else max(0.1, min(10.0, params.time_limit_s / 4))
    try:
        ls = solve_lists(lp, time_limit=list_time, workers=1 if params.deterministic else params.workers,
                         seed=params.seed)
    except InfeasibleError as exc:
        return Result(status="infeasible", explanation=tuple(exc.reasons) or (str(exc),), mode=params.mode,
                      seed=params.seed, workers=params.workers, deterministic=params.deterministic)
    lists = {"H1": ls.H1, "H2": ls.H2, "H": ls.objective, "choice": dict(ls.choice), "status": ls.status,
             "bound": ls.bound}
    if params.mode == "lists":
        return Result(status="proven_optimal" if ls.optimal else "feasible", lists=lists, mode="lists",
                      time_s=time.perf_counter() - t0, seed=params.seed, workers=params.workers,
                      deterministic=params.deterministic)
    problem = prepare.build_problem(house, ls.choice, form, None, style=style, list_problem=lp)
    remaining = max(0.1, params.time_limit_s - (time.perf_counter() - t0))
    res = solve_problem(problem, params, on_incumbent=on_incumbent, stop_event=stop_event,
                        time_limit=remaining if not params.deterministic else params.time_limit_s)
    return dataclasses.replace(res, lists=lists, mode=params.mode, time_s=time.perf_counter() - t0)


__all__ = [
    "GAP_FORMULA",
    "STATUSES",
    "Incumbent",
    "Result",
    "SolveParams",
    "explain_problem",
    "explain_room",
    "solve",
    "solve_joint",
    "solve_problem",
    "versions",
]
