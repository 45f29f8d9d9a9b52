"""The per-room decomposition: separability, single-room subproblems, identical rooms solved once, certificates added up."""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from cpscene.certificate import gaps, status_of
from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.scene import RoomScene, Scene
from cpscene.solve.explain import explain_problem
from cpscene.solve.result import Incumbent, Result, SolveParams, notify
from cpscene.solve.search import _fallback, _greedy, _transferred
from cpscene.solve.whole import _solve_whole
from cpscene.verify import evaluate


def separable(problem: Problem) -> bool:
    """Whether G is a sum of independent per-room terms (true unless G3 is the paper's
    ``exp(-sum_i D_i)`` or the coherence term G4 is on: both couple the rooms)."""
    form = problem.formulation
    if form.g3.matching == "extracted" and form.weights.mu3 > 0:
        return False  # not encodable at all (cpscene.solve.extracted)
    return (form.g3.variant != "paper" or form.weights.mu3 == 0) and not form.coherent


def room_subproblem(problem: Problem, index: int) -> Problem:
    """Room ``index`` alone, weighted so that its G is exactly the room's share of the house's G:
    G1 and the corrected G3 average over rooms (mu1, mu3 divided by n_r), G2 sums over them."""
    n = len(problem.rooms)
    f = problem.formulation
    scaled = f.replace(**{"weights.mu1": f.weights.mu1 / n, "weights.mu3": f.weights.mu3 / n})
    room = problem.rooms[index]
    return Problem(name=f"{problem.name}/{room.room_id}", rooms=(room,), formulation=scaled)


#: in the first pass a room gets this share of its proportional time: every room gets a CP-SAT
#: answer before any room spends the rest on its proof (the second pass).
FIRST_PASS_SHARE = 0.9
#: a room's time weight: this plus its number of candidate instances (the fixed part covers
#: building the model and the presolve, which every room pays).
ROOM_WEIGHT_BASE = 25.0
#: when the first pass has less than this many seconds per room and lane (a building of hundreds of
#: rooms), its rooms aim at FIRST_PASS_GAP instead of the house's tolerance: every room gets a
#: certified answer within a fraction of a percent before any room spends time on the last digits,
#: which the second pass (warm-started, at the house's tolerance) then spends on the widest gaps.
COARSE_FIRST_PASS_S = 1.0
FIRST_PASS_GAP = 2e-3
#: the least CP-SAT budget a room is sent with while time is left: below it the presolve does not
#: finish and the room would end with no CP-SAT answer at all.
MIN_ROOM_BUDGET = 0.8


def _room_job(sub: Problem, params: SolveParams, budget: float, hint: Scene | None,
              polish: bool | None = None) -> Result:
    """One room's solve in a worker process (``SolveParams.jobs`` > 1 or a Dask cluster): the
    Result without its Problem (the caller has it)."""
    res = _solve_whole(sub, params, budget, None, None, hint_scene=hint, room_budget=True, polish=polish)
    return dataclasses.replace(res, problem=None)


class _House:
    """The current answer of every room, its exact share of G and its certified bound, with the
    house totals kept incrementally (a changed room costs O(1), not a re-score of the house)."""

    def __init__(self, problem: Problem, members: list[list[int]]) -> None:
        n = len(problem.rooms)
        self.problem = problem
        self.members = members
        self.current: list[RoomScene | None] = [None] * n
        self.g = [math.inf] * n
        self.bounds = [0.0] * n  # every term is >= 0: 0 bounds a room not solved yet
        self.missing = n
        self.g_sum = 0.0  # over the rooms with an answer
        self.lb_sum = 0.0
        self.emitted = math.inf

    def offer(self, i: int, scene: Scene | None, g: float | None) -> bool:
        """Keep room i's answer (and its twins') if it beats the current one."""
        if scene is None or g is None or not g < self.g[i] - 1e-15:
            return False
        for j in self.members[i]:
            if self.current[j] is None:
                self.missing -= 1
            else:
                self.g_sum -= self.g[j]
            self.current[j] = _renamed(scene.rooms[0], self.problem.rooms[j].room_id)
            self.g[j] = g
            self.g_sum += g
        return True

    def set_bound(self, i: int, bound: float) -> None:
        for j in self.members[i]:
            if bound > self.bounds[j]:
                self.lb_sum += bound - self.bounds[j]
                self.bounds[j] = bound

    def incumbent(self, t0: float) -> Incumbent | None:
        """The house's answer when every room has one and the sum of the rooms' G improved."""
        if self.missing or not self.g_sum < self.emitted - 1e-15:
            return None
        self.emitted = self.g_sum
        lb = min(self.lb_sum, self.g_sum)
        scene = Scene(tuple(r for r in self.current if r is not None))
        return Incumbent.of(self.g_sum, lb, time.perf_counter() - t0, scene)


def _executor(params: SolveParams) -> Any:
    """The pool the rooms are spread over: None (in this process), a process pool of
    ``params.jobs`` processes, or a Dask cluster's executor (``params.dask``: a scheduler
    address, or ``"local"`` for a LocalCluster of ``jobs`` workers)."""
    if params.dask:
        from dask.distributed import Client, LocalCluster

        if params.dask == "local":
            client = Client(LocalCluster(n_workers=max(1, params.jobs), threads_per_worker=1, processes=True))
        else:
            client = Client(params.dask)
        client.run(_warm)  # every worker imports the solver before the rooms' budgets are set
        return client.get_executor()
    if params.jobs > 1 and not params.deterministic:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, wait

        pool = ProcessPoolExecutor(max_workers=params.jobs, mp_context=multiprocessing.get_context("spawn"))
        wait([pool.submit(_warm) for _ in range(params.jobs)])
        return pool
    return None


def _warm() -> None:
    """Import what a room's solve needs (a fresh worker process pays it once, not in a budget)."""
    import cpscene.models.instances  # noqa: F401
    import cpscene.solve.whole  # noqa: F401


def _close(pool: Any) -> None:
    if pool is None:
        return
    client = getattr(pool, "_client", None)
    pool.shutdown(wait=True)
    if client is not None:
        cluster = getattr(client, "cluster", None)
        client.close(timeout=5)
        if cluster is not None:
            cluster.close(timeout=5)


def _solve_by_rooms(
    problem: Problem,
    params: SolveParams,
    tl: float,
    on_incumbent: Callable[[Incumbent], None] | None,
    stop_event: threading.Event | None,
) -> Result:
    t0 = time.perf_counter()
    deadline = t0 + tl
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
    house = _House(problem, members)
    lock = threading.Lock()
    from_cpsat = [False] * n

    def emit() -> None:
        if on_incumbent is not None:
            notify(on_incumbent, house.incumbent(t0))

    pool = _executor(params)
    if pool is None:
        # the hints, and every room's answer until CP-SAT has one (over a pool every room's job
        # makes its own hint: the greedy of hundreds of rooms here would keep the workers idle)
        for i in reps:
            g = _greedy(subs[i])
            if g is not None:
                house.offer(i, g, evaluate(subs[i], g).g)
        emit()

    def attempt(i: int, sub_params: SolveParams, budget: float, cb: Callable[[Incumbent], None] | None,
                hint_scene: Scene | None = None, polish: bool | None = None) -> Result:
        """Room i's solve; a failure is that room's ``unknown`` (logged), so the other rooms'
        answers and bounds are kept."""
        try:
            return _solve_whole(subs[i], sub_params, budget, cb, stop, hint_scene=hint_scene, room_budget=True,
                                polish=polish)
        except KeyboardInterrupt:  # Ctrl-C outside CP-SAT (building the room's model): stop here
            stop.set()
            return Result(status="unknown", explanation=("interrupted",))
        except Exception as exc:  # noqa: BLE001 - one room's failure must not lose the others
            logger.exception("room %s: solving failed", problem.rooms[i].room_id)
            return Result(status="unknown", explanation=(f"solving failed: {type(exc).__name__}: {exc}",))

    rank = ("proven_optimal", "optimal_within_gap", "feasible", "unknown")
    results: list[Result] = [Result(status="unknown")] * n

    def record(i: int, res: Result) -> None:
        """Room i's result (of either pass): its answer, bound and the better of the statuses."""
        prev = results[i]
        with lock:
            if res.scene is not None and res.status in ("proven_optimal", "optimal_within_gap"):
                donors[kind[i]] = i
            if house.offer(i, res.scene, res.g_exact):
                from_cpsat[i] = True
            elif res.scene is not None:
                from_cpsat[i] = True  # CP-SAT answered (no better than the current answer)
            if res.certified_lower_bound is not None:
                house.set_bound(i, max(0.0, res.certified_lower_bound))
            emit()
        if prev.status != "unknown" or prev.incumbents:
            status = min(res.status, prev.status, key=lambda st: rank.index(st) if st in rank else len(rank))
            res = dataclasses.replace(res, status=status, incumbents=prev.incumbents + res.incumbents,
                                      deterministic_time=prev.deterministic_time + res.deterministic_time)
        for j in members[i]:
            results[j] = res

    def room_callback(i: int) -> Callable[[Incumbent], None] | None:
        if on_incumbent is None:
            return None

        def cb(inc: Incumbent) -> None:
            with lock:
                house.offer(i, inc.scene, inc.g_exact)
                emit()

        return cb

    # time is shared in proportion to a room's model size (its candidate instances), and what a
    # room leaves unused goes to the rooms after it
    weight = [ROOM_WEIGHT_BASE + sum(len(s.instances) for s in r.categories) for r in problem.rooms]
    # deterministic mode: each room's share of the deterministic limit (the second pass re-shares
    # what the first pass left unused)
    det_total = params.det_time_limit if params.det_time_limit is not None else params.time_limit_s
    det_share = {i: det_total * weight[i] / sum(weight[k] for k in reps) for i in reps}
    order = sorted(reps, key=lambda k: (weight[k], k))  # small rooms first: leftovers go to big ones
    # rooms solved at once: over the pool, ``jobs``; in this process, one, or (``room_threads``) up to
    # ``workers`` in threads, each room's CP-SAT with its share of the workers (its search runs
    # outside the GIL, so one room's model building overlaps another's search)
    threads = None
    if (pool is None and params.room_threads and not params.deterministic and params.workers > 1
            and len(reps) > 1):
        from concurrent.futures import ThreadPoolExecutor

        threads = ThreadPoolExecutor(max_workers=params.workers, thread_name_prefix="cpscene-room")
    jobs = max(1, params.jobs) if pool is not None else (params.workers if threads is not None else 1)
    # what a room's solve costs beyond its CP-SAT budget (its hint, building the model, the
    # presolve, the transfer to a worker), measured as the rooms finish: the rooms still to
    # come keep that much each, so the last of hundreds of rooms still gets its CP-SAT search
    overhead = [0.0, 0.0]  # [estimate in s, measurements]

    def measured(spent: float, budget: float) -> None:
        extra = max(0.0, spent - budget)
        overhead[0] = extra if overhead[1] == 0 else 0.7 * overhead[0] + 0.3 * extra
        overhead[1] += 1

    # a solved room is the hint of the rooms of the same categories after it (a building's bedrooms
    # differ in size, not in what they hold): the donor is the most recent CP-SAT answer of a room
    # with the same slot categories; its finishes carry the group-pair choices the greedy misses
    kind = [tuple(sorted(s.category for s in r.categories)) for r in problem.rooms]
    donors: dict[tuple[str, ...], int] = {}
    if not params.deterministic:
        # one room of every kind first (the smallest), then the others, each group small rooms first:
        # a building's largest rooms (its living rooms, last by size) would otherwise start when the
        # time is nearly gone and with no solved room of their kind to take a hint from
        firsts: dict[tuple[str, ...], int] = {}
        for q in order:
            firsts.setdefault(kind[q], q)
        head = set(firsts.values())
        order = [q for q in order if q in head] + [q for q in order if q not in head]

    def donor_for(i: int) -> RoomScene | None:
        j = donors.get(kind[i])
        return house.current[j] if j is not None and j != i else None

    def run_pass(rooms: list[int], share_of: float, hints: bool, rel_gap: float | None = None) -> None:
        """Solve ``rooms`` (in this order), each with ``share_of`` of its proportional share of the
        time left, in this process or over the pool (``jobs`` rooms at a time); ``rel_gap``: the
        rooms' target gap (default the house's tolerance)."""
        from concurrent.futures import FIRST_COMPLETED, wait

        queue = list(rooms)
        flight: dict[Any, int] = {}
        budgets: dict[int, tuple[float, float]] = {}  # room -> (its budget, when it was sent)
        while queue or flight:
            while queue and len(flight) < jobs and not stop.is_set():
                i = queue.pop(0)
                left = deadline - time.perf_counter()
                if left <= 0.05 and not params.deterministic:
                    results[i] = dataclasses.replace(results[i], explanation=(
                        *results[i].explanation, "the time limit was reached before this room's search"))
                    continue
                w_all = weight[i] + sum(weight[k] for k in queue) + sum(weight[k] for k in flight.values())
                lanes = min(jobs, 1 + len(queue) + len(flight))
                avail = max(0.0, left - overhead[0] * (1 + len(queue)) / lanes)
                budget = max(avail * lanes * weight[i] / w_all * share_of, min(MIN_ROOM_BUDGET, left))
                budget = min(budget, max(left, 0.05))
                sub_params = params if rel_gap is None else dataclasses.replace(params, rel_gap=rel_gap)
                if params.deterministic:
                    sub_params = dataclasses.replace(sub_params, det_time_limit=det_share[i])
                if threads is not None:  # the lanes share the workers; a last room alone gets them all
                    sub_params = dataclasses.replace(sub_params, workers=max(1, params.workers // lanes))
                hint = None
                if params.hint and house.current[i] is not None:
                    hint = Scene((house.current[i],))  # type: ignore[arg-type]
                if params.hint and not params.deterministic:
                    hint = _better_hint(subs[i], hint, donor_for(i))
                # a room without a CP-SAT answer yet polishes its hint (the greedy answer, or one
                # moved from a solved room, whose substitutions can mismatch group pairs) whatever
                # its budget: at 100 rooms in 60 s six rooms kept hints with G2 of 0.05-2.6 that
                # their 0.35 s of search did not improve. A room's second pass starts from its
                # CP-SAT answer and decides by its budget (_solve_whole)
                polish = True if not params.deterministic and not from_cpsat[i] else None
                logger.debug("room %s: %.2f s of %.2f s left", problem.rooms[i].room_id, budget, left)
                if threads is not None:
                    flight[threads.submit(attempt, i, sub_params, budget, room_callback(i), hint, polish)] = i
                    budgets[i] = (budget, time.perf_counter())
                elif pool is None:
                    started = time.perf_counter()
                    record(i, attempt(i, sub_params, budget, room_callback(i), hint, polish))
                    measured(time.perf_counter() - started, budget)
                else:
                    flight[pool.submit(_room_job, subs[i], sub_params, budget, hint, polish)] = i
                    budgets[i] = (budget, time.perf_counter())
            if stop.is_set() and not flight:
                return
            if flight:
                try:
                    finished, _ = wait(list(flight), return_when=FIRST_COMPLETED)
                except KeyboardInterrupt:  # Ctrl-C while rooms search in threads: stop them, keep their answers
                    stop.set()
                    continue
                for fut in finished:
                    i = flight.pop(fut)
                    measured(time.perf_counter() - budgets[i][1], budgets[i][0])
                    try:
                        res = fut.result()
                    except Exception as exc:  # noqa: BLE001 - one room's failure must not lose the others
                        logger.exception("room %s: solving failed", problem.rooms[i].room_id)
                        res = Result(status="unknown", explanation=(f"solving failed: {type(exc).__name__}: {exc}",))
                    record(i, dataclasses.replace(res, problem=subs[i]))
            elif not queue:
                return

    try:
        # first pass: every room its CP-SAT answer (and, when it is quick, its proof); with little
        # time per room, to a coarse gap first
        coarse = (not params.deterministic and params.rel_gap < FIRST_PASS_GAP
                  and (deadline - time.perf_counter()) * jobs / max(1, len(reps)) < COARSE_FIRST_PASS_S)
        run_pass(order, 1.0 if params.deterministic else FIRST_PASS_SHARE, True,
                 rel_gap=FIRST_PASS_GAP if coarse else None)
        # second pass: the time left goes to the rooms still open at the house's tolerance, largest
        # absolute gap first, warm-started from their best answer; a room's bound only ever improves.
        # In deterministic mode the time left is the deterministic time the first pass did not use,
        # shared by weight: every quantity it reads is deterministic, so runs stay identical
        if not stop.is_set():
            open_rooms = sorted(
                (i for i in reps if results[i].status != "infeasible" and house.current[i] is not None
                 and house.g[i] - house.bounds[i] > params.rel_gap * house.g[i] + 1e-15),
                key=lambda k: (-(house.g[k] - house.bounds[k]), k),
            )
            if params.deterministic:
                unused = det_total - sum(results[i].deterministic_time for i in reps)
                if unused > 0.05 and open_rooms:
                    w_open = sum(weight[k] for k in open_rooms)
                    det_share.update({k: unused * weight[k] / w_open for k in open_rooms})
                    run_pass(open_rooms, 1.0, True)
            elif deadline - time.perf_counter() > 0.5:
                run_pass(open_rooms, 1.0, True)
        # a room without a CP-SAT answer gets the annealing baseline's (from its greedy answer),
        # never the greedy answer alone: over the pool when there is one, within what is left
        late = [i for i in reps if not from_cpsat[i] and results[i].status != "infeasible"]
        if late and not stop.is_set():
            lanes = jobs if pool is not None else 1
            each = max(0.0, deadline - time.perf_counter()) * lanes / len(late)
            if pool is None:
                found = [_fallback(subs[i], params.seed, each, deterministic=params.deterministic) for i in late]
            else:
                futures = [pool.submit(_fallback, subs[i], params.seed, each, params.deterministic) for i in late]
                found = [_outcome(fut) for fut in futures]
            for i, fb in zip(late, found, strict=True):
                if fb is not None:
                    house.offer(i, fb[0], fb[1].g)
                results[i] = dataclasses.replace(results[i], explanation=(
                    *results[i].explanation, "no CP-SAT answer within its time: the annealing baseline's answer"))
        # every open room (and every room the annealing answered): the answer of a solved room of the
        # same categories, moved here, when it beats the room's own (a short search's incumbent, or a
        # late room's annealing answer, can be far from a twin's optimum)
        if not params.deterministic and not stop.is_set():
            for i in reps:
                donor = donor_for(i)
                if donor is None or (house.current[i] is not None
                                     and house.g[i] - house.bounds[i] <= params.rel_gap * house.g[i]):
                    continue
                moved = _transferred(subs[i], donor)
                if moved is not None and house.offer(i, moved, evaluate(subs[i], moved).g):
                    results[i] = dataclasses.replace(results[i], explanation=(
                        *results[i].explanation, "a solved room's answer moved here beat this room's own"))
        emit()  # the answers the end of the plan found (annealed, moved) reach the callback too
    except BaseException:
        stop.set()  # an exception (or Ctrl-C) out of the plan stops the rooms still searching in threads
        raise
    finally:
        if threads is not None:
            threads.shutdown(wait=True)
        _close(pool)
    if stop.is_set():  # Ctrl-C or a stop request: the rooms not reached keep their greedy answer
        for i in reps:
            if results[i].status == "unknown" and not results[i].incumbents and not from_cpsat[i]:
                if house.current[i] is None and (g := _greedy(subs[i])) is not None:
                    house.offer(i, g, evaluate(subs[i], g).g)
                for j in members[i]:
                    results[j] = dataclasses.replace(results[j], explanation=(
                        *results[j].explanation, "stopped before this room was solved"))
    for i in reps:  # a room proven to a coarse first-pass gap only is complete, not proven at the tolerance
        r = results[i]
        if r.status == "proven_optimal" and house.g[i] - house.bounds[i] > params.rel_gap * house.g[i] + 1e-15:
            for j in members[i]:
                results[j] = dataclasses.replace(r, status="optimal_within_gap")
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
    if house.missing:
        missing = [i for i, c in enumerate(house.current) if c is None]
        return Result(status="unknown", time_s=total_time, deterministic_time=det_time, incumbents=n_inc,
                      model_fingerprint=fingerprint, discretisation_error=errors,
                      explanation=tuple(f"room {problem.rooms[i].room_id}: "
                                        + ("; ".join(results[i].explanation) or "no answer found within the time limit")
                                        for i in missing),
                      **common)
    scene = Scene(tuple(r for r in house.current if r is not None))
    ev = evaluate(problem, scene)  # once: the exact G of the whole house
    lb = min(house.lb_sum, ev.g)
    gap, rel = gaps(ev.g, lb)
    # the certificate is the house's: its gap relative to its exact G (no per-room sum of tolerances)
    complete = all(r.status in ("proven_optimal", "optimal_within_gap") for r in results)
    status = status_of(rel, complete, params.rel_gap)
    objs = [r.cpsat_objective for r in results]
    bnds = [r.cpsat_bound for r in results]
    explanation = [f"room {problem.rooms[i].room_id}: {r.status}" + "".join(f"; {e}" for e in r.explanation)
                   for i, r in enumerate(results) if r.status != "proven_optimal" or r.explanation]
    if status != "proven_optimal" and rel is not None:
        explanation.insert(0, f"the house's certified gap is {rel:.3%} of G (tolerance {params.rel_gap:.3%})")
    return Result(
        status=status,
        tolerance=params.rel_gap,
        g_exact=ev.g,
        terms=dict(ev.terms),
        certified_lower_bound=lb,
        gap_abs=gap,
        gap_rel=rel,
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
        explanation=tuple(explanation),
        room_bounds={problem.rooms[j].room_id: house.bounds[j] for j in range(n)},
        **common,
    )


def _better_hint(sub: Problem, hint: Scene | None, donor: RoomScene | None) -> Scene | None:
    """The better (by exact G) of ``hint`` and the hint transferred from ``donor``'s answer."""
    if donor is None:
        return hint
    moved = _transferred(sub, donor)
    if moved is None:
        return hint
    if hint is None:
        return moved
    return moved if evaluate(sub, moved).g < evaluate(sub, hint).g else hint


def _outcome(future: Any) -> Any:
    """A worker's answer, or None when its job failed (logged): one room must not lose the others."""
    try:
        return future.result()
    except Exception:  # noqa: BLE001
        logger.exception("a room's fallback job failed")
        return None


def _renamed(room: RoomScene, room_id: str) -> RoomScene:
    return room if room.room_id == room_id else dataclasses.replace(room, room_id=room_id)


def _identical_rooms(subs: list[Problem]) -> list[list[int]]:
    """For every room, the indices of the rooms whose single-room problems are identical up to the
    room id and a translation of the polygon (the representative, the smallest index, first).
    Fitting is translation-invariant and the objective does not see positions, so one answer and
    one certificate serve them all. (The key is the room's repr with its id blanked and its
    polygon moved to the origin: a JSON dump of every room took 0.6 s per room at 25 rooms.)"""

    def key(sub: Problem) -> str:
        room = sub.rooms[0]
        x0 = min(x for x, _ in room.polygon)
        y0 = min(y for _, y in room.polygon)
        moved = tuple((round(x - x0, 9), round(y - y0, 9)) for x, y in room.polygon)
        return repr(dataclasses.replace(room, room_id="", polygon=moved))

    keys = [key(sub) for sub in subs]
    first: dict[str, int] = {}
    groups: dict[int, list[int]] = {}
    for i, k in enumerate(keys):
        groups.setdefault(first.setdefault(k, i), []).append(i)
    return [groups[first[k]] for k in keys]
