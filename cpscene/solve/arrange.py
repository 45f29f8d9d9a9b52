"""The arrangement stage: a layout for every room of an answer (docs/arrangement.md).

:func:`arrange_room` builds the room's layout problem (``cpscene.layout.spec``), solves the CP-SAT
model (``cpscene.models.layout``), checks reachability exactly (``cpscene.layout.check``) and adds
a no-good cut and re-solves while a copy is unreachable, then places the objects that do not
stand on the floor (``cpscene.layout.mounted``). A room whose model CP-SAT proves infeasible gets
a *core*: the (category, instance, count) combinations that cannot be placed together, shrunk by a
deletion filter where every dropped category is justified by another infeasibility proof. The
solve pipeline turns a core into a cut of the instance stage (logic-based Benders).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cpscene.layout.params import LayoutParams
from cpscene.log import logger
from cpscene.problem import InstanceOption, Problem, RoomProblem
from cpscene.scene import ARRANGEMENT_SOLVED, Placement, Pose, RoomScene, Scene
from cpscene.solve.result import Result, SolveParams

if TYPE_CHECKING:
    from cpscene.baselines.layout_random import RandomLayoutResult
    from cpscene.layout.pack import PackResult

    #: a heuristic's verified layout (the warm start, the fallback)
    Heuristic = PackResult | RandomLayoutResult

#: a core entry: (slot category, instance ids, count): "one of these instances with at least this
#: many copies"; a core: entries that cannot all hold in one placeable answer.
Core = tuple[tuple[str, tuple[str, ...], int], ...]


@dataclass(frozen=True)
class RoomArrangement:
    room_id: str
    #: "solved", "infeasible" (proven), "unknown" (no layout within the time limit),
    #: "unreachable" (the reachability cuts ran out) or "sampled" (CP-SAT gave none of these
    #: reasons, ``reason``; the poses are the random-sampling fallback's verified layout).
    status: str
    poses: tuple[Pose, ...] = ()
    reason: str = ""
    #: the relations' soft cost of the layout and CP-SAT's bound on it (m).
    cost: float | None = None
    bound: float | None = None
    #: CP-SAT's status of the last layout solve.
    cpsat_status: str = ""
    time_s: float = 0.0
    reach_cuts: int = 0
    #: infeasible: the combination proven unplaceable (after the deletion filter).
    core: Core = ()
    #: layout solves spent on the deletion filter.
    core_solves: int = 0
    #: infeasible: the relaxation CP-SAT proved infeasible (``footprint`` or ``relaxed``).
    proof: str = ""
    #: infeasible, and proven for the room, not only for this answer: its fixtures alone do not fit
    #: at its last fixture step, or its instance stage has no placeable answer left under proven
    #: cuts at its last fixture step (set by the stage).
    final: bool = False

    @property
    def arrangement(self) -> str:
        """The ``RoomScene.arrangement`` value: "solved", "sampled: <CP-SAT's reason>" or the reason
        there is no layout."""
        return ARRANGEMENT_SOLVED if self.status == "solved" else f"{self.status}: {self.reason}"

    def to_json_dict(self) -> dict[str, object]:
        return {"room_id": self.room_id, "status": self.status, "reason": self.reason, "cost": self.cost,
                "bound": self.bound, "cpsat_status": self.cpsat_status, "time_s": self.time_s,
                "reach_cuts": self.reach_cuts, "core": [[c, list(i), t] for c, i, t in self.core],
                "core_solves": self.core_solves, "proof": self.proof, "final": self.final}


def _floor_placements(room: RoomProblem, rs: RoomScene) -> list[Placement]:
    from cpscene.layout.spec import build_spec

    tokens = {it.token for it in build_spec(room, rs, mode="footprint").items}
    return [p for p in rs.placements if p.category in tokens and p.theta > 0]


def _proof(room: RoomProblem, rs: RoomScene, params: LayoutParams, mode: str, workers: int, seed: int,
           deadline: float | None = None, grid: float | None = None) -> str:
    """CP-SAT's status on the ``mode`` relaxation (``cpscene.layout.spec.build_spec``) on ``grid``
    (default: twice as fine as the layout's, so that the relaxation's rounding slack, a cell at
    each end, halves), within ``params.time_limit_s`` and the ``deadline`` (a ``time.perf_counter``
    value)."""
    from cpscene.layout.spec import build_spec
    from cpscene.models.layout import build_layout_model, solve_layout

    limit = params.time_limit_s if deadline is None else max(0.2, min(params.time_limit_s,
                                                                      deadline - time.perf_counter()))
    g = grid_for(room, params) / 2 if grid is None else grid
    return solve_layout(build_layout_model(build_spec(room, rs, g, mode=mode)), limit, workers, seed).status


#: the finest grid (m) of a proof, and the most cells of the room's bounding box on it: when the
#: relaxation on the layout's half grid is not proven infeasible, it is tried again on this finer
#: grid (the rounding slack shrinks with the cell; the model's intervals do not grow with it: a
#: 1.35 x 3.8 m bathroom whose vanity and its clearance need 1.37 m across is proven on 5 mm
#: in 0.2 s, not on 2.5 cm).
PROOF_FINE_M = 0.005
PROOF_FINE_CELLS = 400_000


def proof_grids(room: RoomProblem, params: LayoutParams) -> tuple[float, ...]:
    """The grids a proof of infeasibility tries, coarsest first: half the layout's, then the
    finest with at most PROOF_FINE_CELLS cells (at least PROOF_FINE_M)."""
    xs = [p[0] for p in room.polygon]
    ys = [p[1] for p in room.polygon]
    half = grid_for(room, params) / 2
    fine = max(PROOF_FINE_M, math.sqrt((max(xs) - min(xs)) * (max(ys) - min(ys)) / PROOF_FINE_CELLS))
    return (half,) if fine >= half * 0.75 else (half, fine)


def _dominating(room: RoomProblem, token: str, instance_id: str, mode: str) -> tuple[str, ...]:
    """The slot's candidates that a proof on ``mode`` for ``instance_id`` also rules out: on the
    relaxations every rule only gets harder for a larger footprint (an instance A that fits
    inside B's footprint can stand where B stands: A's clearance zones lie in B's footprint and
    zones, its back on B's wall, and a lower A is kept from fewer windows), so a relaxation that is
    infeasible for A is infeasible for B. ``footprint`` (no clearances, walls or windows): B at
    least as large in both plan dimensions either way round and as tall; ``relaxed``: B at least
    as wide and as deep (its sides carry the clearances) and as tall, of the same coarse category
    (a wider bed may need clearance on both sides, never on fewer)."""
    from cpscene.catalog import load_catalog

    slot = next((s for s in room.categories if s.category == token), None)
    if slot is None:
        return (instance_id,)
    base = next((i for i in slot.instances if i.id == instance_id), None)
    if base is None:
        return (instance_id,)
    catalog = load_catalog()

    def coarse(i: str) -> str:
        try:
            return catalog.get(i).category
        except KeyError:
            return token

    a, b = sorted((base.width, base.depth))
    if mode == "footprint":
        big = {i.id for i in slot.instances if i.floor == base.floor and i.height >= base.height
               and sorted((i.width, i.depth))[0] >= a and sorted((i.width, i.depth))[1] >= b}
    else:
        big = {i.id for i in slot.instances if i.floor == base.floor and i.height >= base.height
               and i.width >= base.width and i.depth >= base.depth and coarse(i.id) == coarse(instance_id)}
    return tuple(sorted({instance_id} | big))


def find_core(room: RoomProblem, rs: RoomScene, params: LayoutParams, workers: int = 1, seed: int = 0,
              deadline: float | None = None) -> tuple[Core, int, str, float]:
    """A combination of the room's floor placements that no continuous layout holds, with its
    proof: the relaxation (``footprint`` first, then ``relaxed``) on which CP-SAT proves it
    infeasible; each entry names the placed instance and every instance that dominates it on that
    relaxation (:func:`_dominating`). A deletion filter drops a category, or lowers its count,
    only when the relaxation without it is proven infeasible again; it stops at the ``deadline``
    (a ``time.perf_counter`` value; the core is then larger, still proven). Returns the core
    (empty when no relaxation is proven infeasible), the number of solves, the mode and the grid
    of the proofs (:func:`proof_grids`: the layout's half grid, else a finer one)."""
    keep = {p.category: p for p in _floor_placements(room, rs)}
    solves = 0
    mode = ""
    grid = 0.0
    for g in proof_grids(room, params):
        for m in ("footprint", "relaxed"):
            if mode or (deadline is not None and solves and time.perf_counter() >= deadline):
                break
            solves += 1
            if _proof(room, rs, params, m, workers, seed, deadline, g) == "INFEASIBLE":
                mode, grid = m, g
    if not mode:
        return (), solves, "", 0.0
    if params.minimise_cuts:
        for p in sorted(keep.values(), key=lambda p: (p.theta, p.category)):
            for t in range(0, p.theta):  # fewest copies first: drop the category, then one copy, ...
                if deadline is not None and time.perf_counter() >= deadline:
                    break
                trial = {**keep, p.category: dataclasses.replace(p, theta=t)}
                sub = dataclasses.replace(rs, placements=tuple(trial.values()))
                solves += 1
                if _proof(room, sub, params, mode, workers, seed, deadline, grid) == "INFEASIBLE":
                    if t == 0:
                        del keep[p.category]
                    else:
                        keep[p.category] = dataclasses.replace(p, theta=t)
                    break
    entries = {c: set(_dominating(room, c, str(p.instance_id), mode)) for c, p in keep.items() if p.theta > 0}
    def slot_of(c: str) -> tuple[InstanceOption, ...]:
        return next((sl.instances for sl in room.categories if sl.category == c), ())

    if entries:
        # one entry of the core (the one with the most candidates left out of it) takes in every
        # other candidate of its slot that the relaxation also proves unplaceable together with
        # the other entries' placed instances (with the same counts), each by its own proof;
        # smallest first: a proven one brings every instance that dominates it, a placeable one
        # clears every instance it dominates. Valid for the whole cut: the other entries hold only
        # their placed instance and those dominating it, and every rule only gets harder for a
        # larger footprint, entry by entry
        c = max(sorted(entries), key=lambda k: sum(1 for i in slot_of(k) if i.id not in entries[k]))
        cut = entries[c]
        cleared: set[str] = set()
        for inst in sorted(slot_of(c), key=lambda i: (i.width * i.depth, i.id)):
            if inst.id in cut or inst.id in cleared:
                continue
            if deadline is not None and time.perf_counter() >= deadline:
                break
            sub = dataclasses.replace(rs, placements=tuple(dataclasses.replace(q, instance_id=inst.id) if k == c else q
                                                           for k, q in keep.items()))
            solves += 1
            if _proof(room, sub, params, mode, workers, seed, deadline, grid) == "INFEASIBLE":
                cut |= set(_dominating(room, c, inst.id, mode))
            else:
                cleared |= {j.id for j in slot_of(c) if inst.id in _dominating(room, c, j.id, mode)}
    core = tuple(sorted((c, tuple(sorted(ids)), keep[c].theta) for c, ids in entries.items()))
    return core, solves, mode, grid


def unproven_core(room: RoomProblem, rs: RoomScene) -> Core:
    """The cut of a room that got no layout and no proof (``LayoutParams.unproven_cuts``): all its
    floor placements at once, each with every instance at least as large in both plan dimensions
    and as tall (:func:`_dominating` on ``footprint``), so the next answer holds a smaller
    instance or fewer copies of some category. A heuristic: larger furniture and more copies make
    a room harder to pack, but nothing proves that the answer cut off has no layout."""
    return tuple(sorted((p.category, _dominating(room, p.category, str(p.instance_id), "footprint"), p.theta)
                        for p in _floor_placements(room, rs)))


#: a room whose bounding box holds more cells than this is laid out on a grid twice as coarse.
MAX_CELLS = 12_000


def grid_for(room: RoomProblem, params: LayoutParams) -> float:
    """The layout grid of the room: ``params.grid_m``, doubled until the room's bounding box holds
    at most MAX_CELLS cells (a 5.5 x 5.5 m room at 5 cm; a 49 m2 living room gets 10 cm)."""
    xs = [p[0] for p in room.polygon]
    ys = [p[1] for p in room.polygon]
    g = params.grid_m
    while (max(xs) - min(xs)) * (max(ys) - min(ys)) / (g * g) > MAX_CELLS:
        g *= 2
    return g


def arrange_room(room: RoomProblem, rs: RoomScene, params: LayoutParams | None = None, *, workers: int = 1,
                 seed: int = 0, core: bool = True, deterministic: bool = False,
                 budget_s: float | None = None) -> RoomArrangement:
    """The layout of one room's answer ``rs`` (see the module docstring), within ``budget_s``
    seconds of wall clock (default ``params.room_budget_s``). Random sampling first looks for a
    valid layout for ``params.warm_s`` (a hint for CP-SAT). The strict model with the walkway is
    tried first; when it finds no layout, the strict model without it (the reachability cuts
    then do their work alone); when that is infeasible, the relaxations decide: proven infeasible
    (with a core) or undecided by the grid. A room CP-SAT neither arranges nor proves infeasible
    gets the fallback (``params.fallback_s``): random sampling's layout, verified by the same
    checks, reported as ``sampled`` with CP-SAT's reason."""
    params = params or LayoutParams()
    t0 = time.perf_counter()
    budget = params.room_budget_s if budget_s is None else budget_s
    grid = grid_for(room, params)
    warm = _warm(room, rs, grid, params.warm_s, max(params.warm_s, WARM_PACK_SHARE * budget), seed, deterministic) \
        if params.warm_s > 0 else None
    # CP-SAT (and its proofs) get CPSAT_SHARE of the room's budget when a fallback follows
    share = CPSAT_SHARE if params.fallback_s > 0 else 1.0
    a = _cpsat_room(room, rs, params, workers, seed, core, deterministic, t0, budget * share,
                    warm.placement if warm is not None and warm.placement else None)
    if a.status in ("solved", "infeasible") or params.fallback_s <= 0:
        return a
    # the grid rounds against a room that is infeasible on it while its relaxation is not: search
    # on a grid twice as fine
    fine = grid / (2 if a.cpsat_status == "INFEASIBLE" else 1)
    left = max(params.fallback_s, budget - (time.perf_counter() - t0))
    found: list[Heuristic] = [b for b in (warm,) if b is not None and b.poses]
    if not found:  # the constructive packing first (it finds crowded rooms' layouts), then random sampling
        found += [b for b in (_pack(room, rs, fine, left / 2, min(left / 2, params.fallback_s), seed + 1,
                                    deterministic, FALLBACK_PACK_ATTEMPTS),) if b.poses]
    left = max(params.fallback_s / 2, budget - (time.perf_counter() - t0))
    got = _sample(room, rs, fine, left, min(left, params.fallback_s), seed + 1, deterministic, FALLBACK_ATTEMPTS)
    best = min((b for b in (*found, got) if b.poses), key=lambda b: b.cost or 0.0, default=None)
    if best is None:
        return dataclasses.replace(a, reason=a.reason + "; neither the constructive packing nor random sampling "
                                   f"found a valid layout in {time.perf_counter() - t0 - a.time_s:.1f} s",
                                   time_s=time.perf_counter() - t0)
    from cpscene.layout.pack import PackResult

    how = "constructive packing" if isinstance(best, PackResult) else "random sampling"
    return dataclasses.replace(a, status="sampled", poses=tuple(sorted(best.poses, key=lambda q: (q.category, q.copy))),
                               reason=f"{how}; CP-SAT: {a.status}: {a.reason}", cost=best.cost,
                               time_s=time.perf_counter() - t0)


def _warm(room: RoomProblem, rs: RoomScene, grid: float, sample_s: float, pack_s: float, seed: int,
          deterministic: bool) -> Heuristic:
    """The warm start: random sampling's first valid layout within ``sample_s`` (quick in a room
    with space to spare), else the constructive packing's within ``pack_s``."""
    got: Heuristic = _sample(room, rs, grid, sample_s, 0.0, seed, deterministic, WARM_ATTEMPTS)
    if not got.poses:
        got = _pack(room, rs, grid, pack_s, 0.0, seed, deterministic, WARM_PACK_ATTEMPTS)
    return got


def _pack(room: RoomProblem, rs: RoomScene, grid: float, time_limit_s: float, settle_s: float, seed: int,
          deterministic: bool, attempts: int) -> PackResult:
    """The constructive packing (``cpscene.layout.pack``: every check of the verifier): the best
    valid layout found within ``settle_s``, or the first one after it, within ``time_limit_s``.
    Deterministic: ``attempts`` attempts instead of the time limits."""
    from cpscene.layout.pack import pack_layout

    return pack_layout(room, dataclasses.replace(rs, poses=()), 3600.0 if deterministic else time_limit_s, seed=seed,
                       grid=grid, max_attempts=attempts if deterministic else None,
                       settle_s=None if deterministic else settle_s)


def _sample(room: RoomProblem, rs: RoomScene, grid: float, time_limit_s: float, settle_s: float, seed: int,
            deterministic: bool, attempts: int) -> RandomLayoutResult:
    """Random sampling (``cpscene.baselines.layout_random``: every check of the verifier,
    reachability and the mounted objects included): the best valid layout (the least relation
    cost) found within ``settle_s``, or the first one after it, within ``time_limit_s``.
    Deterministic: ``attempts`` attempts instead of the time limits."""
    from cpscene.baselines.layout_random import random_layout

    return random_layout(room, dataclasses.replace(rs, poses=()), 3600.0 if deterministic else time_limit_s, seed=seed,
                         grid=grid, max_attempts=attempts if deterministic else None,
                         settle_s=None if deterministic else settle_s)


#: attempts of the random sampling and of the constructive packing in deterministic mode: the
#: warm start's and the fallback's.
WARM_ATTEMPTS = 50
FALLBACK_ATTEMPTS = 500
WARM_PACK_ATTEMPTS = 4
FALLBACK_PACK_ATTEMPTS = 40
#: the constructive packing's share of a room's budget in the warm start (when random sampling
#: found nothing in ``warm_s``: a crowded room, where a verified hint saves CP-SAT the most), and
#: CP-SAT's share of the budget when the fallback follows it.
WARM_PACK_SHARE = 0.2
CPSAT_SHARE = 0.6
#: the deletion filter of a proven-infeasible room runs at least this long (s).
CORE_MIN_S = 3.0


def _cpsat_room(room: RoomProblem, rs: RoomScene, params: LayoutParams, workers: int, seed: int, core: bool,
                deterministic: bool, t0: float, budget: float,
                hint: Sequence[tuple[int, int, int]] | None = None) -> RoomArrangement:
    """CP-SAT's layout of the room (:func:`arrange_room`), every fresh model hinted by ``hint``
    (a placement of every copy on the room's grid)."""
    from cpscene.layout.check import blocking_set, footprints, reachability
    from cpscene.layout.fixtures import fixture_names
    from cpscene.layout.mounted import place_mounted
    from cpscene.layout.spec import RoomSpec, build_spec
    from cpscene.models.layout import LayoutModel, build_layout_model, solve_layout

    rid = room.room_id

    def elapsed() -> float:
        return time.perf_counter() - t0

    def limit() -> float:  # one solve's time limit
        return params.time_limit_s if deterministic else max(0.2, min(params.time_limit_s, budget - elapsed()))

    def model(spec: RoomSpec) -> LayoutModel:
        lm = build_layout_model(spec)
        if hint is not None:
            lm.hint(hint)
        return lm

    grid = grid_for(room, params)
    # the walkway (a sufficient condition for reachability) makes the model much slower; with a
    # verified layout as the hint the model without it finds a layout at once, and the
    # reachability cuts repair what the relations' solve moves
    squares = params.corridors > 0 and hint is None
    spec = build_spec(room, rs, grid, reach=squares, corridors=params.corridors)
    lm = model(spec)
    out = None
    unreachable: list[str] = []
    fresh = True  # lm has no cuts yet
    for _ in range(params.reach_cuts + 2):
        if fresh and spec.relations:
            # the relations' objective makes the search slow to find a first layout: a feasible
            # layout first (no objective), then the relations from that layout as a hint, within
            # polish_s
            first = solve_layout(model(dataclasses.replace(spec, relations=())), limit(), workers, seed, deterministic)
            if first.poses:
                lm.hint(first.placement)
                out = solve_layout(lm, min(limit(), params.polish_s), workers, seed, deterministic)
                if not out.poses:
                    out = dataclasses.replace(first, cost=None, bound=None)
            else:
                out = first
        else:
            out = solve_layout(lm, limit(), workers, seed, deterministic)
        fresh = False
        if squares and not out.poses and spec.items:
            # the walkway is sufficient, not necessary (and makes the model harder): without a
            # layout in time, or proven infeasible, drop it; the reachability cuts do its job
            squares = False
            spec = build_spec(room, rs, grid, reach=False)
            lm = model(spec)
            fresh = True
            continue
        if out.status == "INFEASIBLE":
            found: Core = ()
            solves, mode, pg = 0, "", 0.0
            if core:
                # a small core is a strong cut (it saves Benders rounds): the deletion filter gets
                # at least CORE_MIN_S even in a room with less budget
                found, solves, mode, pg = find_core(room, rs, params, workers, seed,
                                                deadline=None if deterministic else t0 + max(budget, CORE_MIN_S))
            if not found and mode:  # proven with no placement left: the room's fixtures alone
                return RoomArrangement(rid, "infeasible", (), f"the room's fixtures ({fixture_names(room, rs.fixture_step)}) "
                                       f"cannot be placed (CP-SAT proof on the {mode} relaxation, {pg * 100:g} cm grid)",
                                       cpsat_status=out.status, time_s=elapsed(), reach_cuts=lm.cuts,
                                       core_solves=solves, proof=mode)
            if not found:
                return RoomArrangement(rid, "unknown", (), "the grid model is infeasible but its relaxation is not "
                                       "proven so (the layout may need a finer grid)", cpsat_status=out.status,
                                       time_s=elapsed(), reach_cuts=lm.cuts, core_solves=solves)
            names = ", ".join(f"{t} x {c} ({'/'.join(i[:3])}{'...' if len(i) > 3 else ''})" for c, i, t in found)
            return RoomArrangement(rid, "infeasible", (), f"{names} cannot be placed together (CP-SAT proof on the "
                                   f"{mode} relaxation, {pg * 100:g} cm grid)", cpsat_status=out.status, time_s=elapsed(),
                                   reach_cuts=lm.cuts, core=found, core_solves=solves, proof=mode)
        if not out.poses and spec.items:
            return RoomArrangement(rid, "unknown", (), f"no layout within {elapsed():.1f} s ({out.status})",
                                   cpsat_status=out.status, time_s=elapsed(), reach_cuts=lm.cuts)
        trial = dataclasses.replace(rs, poses=out.poses)
        floor = [f for f in footprints(room, trial) if f.floor]
        bad = [v for v in reachability(room, floor) if v.code == "unreachable"]
        unreachable = sorted({k for v in bad for k in v.objects})
        if not bad:
            break
        index = {it.key: i for i, it in enumerate(spec.items)}
        for keys in sorted({tuple(blocking_set(room, floor, k)) for k in unreachable if k in index}) or [tuple(index)]:
            logger.debug("room %s: %s unreachable; no-good cut on %s", rid, unreachable, keys)
            lm.no_good([(index[k], out.placement[index[k]]) for k in keys if k in index])
        lm.hint(out.placement)  # the next solve repairs this layout rather than starting afresh
        if not deterministic and elapsed() >= budget:
            break
    assert out is not None
    if unreachable:
        return RoomArrangement(rid, "unreachable", (), f"{', '.join(unreachable)} still unreachable after "
                               f"{lm.cuts} cuts", cpsat_status=out.status, time_s=elapsed(), reach_cuts=lm.cuts)
    mounted, missing = place_mounted(spec, out.poses)
    if missing:
        return RoomArrangement(rid, "unknown", (), f"no free wall for {', '.join(missing)}", cpsat_status=out.status,
                               time_s=elapsed(), reach_cuts=lm.cuts)
    return RoomArrangement(rid, "solved", tuple(sorted(out.poses + mounted, key=lambda q: (q.category, q.copy))),
                           cost=out.cost, bound=out.bound, cpsat_status=out.status, time_s=elapsed(),
                           reach_cuts=lm.cuts)


def with_arrangements(scene: Scene, arrangements: dict[str, RoomArrangement]) -> Scene:
    """``scene`` with every arranged room's poses and each room's ``arrangement`` value."""
    rooms = []
    for r in scene.rooms:
        a = arrangements.get(r.room_id)
        rooms.append(r if a is None else dataclasses.replace(r, poses=a.poses, arrangement=a.arrangement))
    return Scene(tuple(rooms))


__all__ = ["Core", "RoomArrangement", "arrange_room", "find_core", "unproven_core", "with_arrangements"]


# ------------------------------------------------------------------ the stage in the solve pipeline
def _twin_key(room: RoomProblem, rs: RoomScene) -> tuple[str, tuple[float, float]]:
    """Rooms with equal keys have the same layout problem up to a translation (returned)."""
    import json

    from cpscene.layout.fixtures import fixtures_for

    x0 = min(p[0] for p in room.polygon)
    y0 = min(p[1] for p in room.polygon)

    def rel(pts: object) -> list[list[float]]:
        return [[round(x - x0, 9), round(y - y0, 9)] for x, y in pts]  # type: ignore[attr-defined]

    key = {"polygon": rel(room.polygon),
           "openings": [[o.kind, rel(o.segment), o.swing == room.room_id, o.sill] for o in room.openings],
           "placements": [[p.category, p.theta, p.instance_id] for p in rs.placements],
           "fixtures": [f.instance_id for f in fixtures_for(room, rs.fixture_step)]}
    return json.dumps(key, sort_keys=True), (x0, y0)


def _copies(scene: Scene, room_id: str) -> int:
    rs = scene.room(room_id)
    return 0 if rs is None else sum(p.theta for p in rs.placements)


def _moved(a: RoomArrangement, room_id: str, dx: float, dy: float) -> RoomArrangement:
    poses = tuple(dataclasses.replace(q, x=round(q.x + dx, 6), y=round(q.y + dy, 6)) for q in a.poses)
    return dataclasses.replace(a, room_id=room_id, poses=poses, time_s=0.0)


#: every room gets at least this long (s) of layout, even past the stage's deadline.
MIN_ROOM_S = 0.5


def arrange_stage(problem: Problem, res: Result, params: SolveParams,
                  stop_event: threading.Event | None = None, *, benders: bool = True,
                  deadline: float | None = None) -> Result:
    """The layout stage after the instance stage: every room of ``res``'s answer arranged. A room
    whose chosen instances the layout model proves unplaceable gets a Benders cut (its core) and
    its instance stage is solved again with every cut so far, until its answer can be placed, the
    cut model is infeasible (no placeable answer) or ``benders_rounds`` is spent. Under the per-room
    decomposition only that room is solved again and the house's bound is the sum of the rooms'
    bounds (the re-solved room's bound holds for placeable answers); otherwise the whole house is
    solved again with the cuts. The rooms are laid out fewest copies first. ``deadline`` (a
    ``time.perf_counter`` value; not in deterministic mode): the rooms still to lay out share the
    time left (each at most ``room_budget_s``, at least MIN_ROOM_S), and a Benders re-solve gets at
    most half of it."""
    from cpscene.certificate import gaps, status_of
    from cpscene.solve.rooms import room_subproblem, separable
    from cpscene.solve.whole import _solve_whole
    from cpscene.verify import evaluate

    lp = params.layout
    if lp is None or not lp.enabled or res.scene is None or not res.feasible:
        return res
    if problem.formulation.g3.matching == "extracted" and problem.formulation.weights.mu3 > 0:
        # no CP-SAT model of the extracted palette to add cuts to (cpscene.solve.extracted): the
        # rooms are arranged, an unplaceable one is reported, nothing is solved again
        benders = False
    t0 = time.perf_counter()
    workers = 1 if params.deterministic else params.workers
    per_room = params.decompose and len(problem.rooms) > 1 and separable(problem) and bool(res.room_bounds)
    scene = res.scene
    bounds = dict(res.room_bounds)
    cuts: dict[str, list[Core]] = {}
    unproven: set[str] = set()  # rooms with a cut that no proof justifies
    log: list[dict[str, object]] = []
    arrangements: dict[str, RoomArrangement] = {}
    done: dict[str, tuple[RoomArrangement, tuple[float, float]]] = {}
    resolved: Result | None = None
    sub_statuses: list[str] = []
    # the rooms with the fewest copies first: they take less than their share of the time left
    # and leave the rest to the crowded rooms after them
    pending = sorted(range(len(problem.rooms)), key=lambda i: (_copies(scene, problem.rooms[i].room_id), i))
    rounds = 0
    if params.deterministic:
        deadline = None

    def instance_time() -> float:  # a Benders re-solve of the instance stage
        if deadline is None:
            return params.time_limit_s
        return min(params.time_limit_s, max(MIN_ROOM_S, (deadline - time.perf_counter()) / 2))

    from cpscene.layout.fixtures import fixture_ladder, fixture_names

    bounds0 = dict(bounds)  # the rooms' bounds before any cut (a fixture step restores them)
    steps: list[dict[str, object]] = []  # the fixture steps, each with its proof

    def late() -> bool:  # no new round after the deadline (the solve's wall clock)
        return deadline is not None and time.perf_counter() >= deadline

    def step_down(i: int, why: str) -> bool:
        """Room ``i`` to its next fixture set (``fixture_ladder``), when it has one: its answer
        is the instance stage's first one again (its cuts held for the larger set only)."""
        nonlocal scene
        room = problem.rooms[i]
        rs = scene.room(room.room_id)
        ladder = fixture_ladder(room)
        if rs is None or rs.fixture_step + 1 >= len(ladder):
            return False
        step = rs.fixture_step + 1
        first = res.scene.room(room.room_id) if res.scene is not None and cuts.get(room.room_id) else rs
        new = dataclasses.replace(first or rs, fixture_step=step, poses=())
        if cuts.pop(room.room_id, None) is not None and room.room_id in bounds0:
            bounds[room.room_id] = bounds0[room.room_id]
        unproven.discard(room.room_id)
        scene = Scene(tuple(new if r.room_id == room.room_id else r for r in scene.rooms))
        steps.append({"room_id": room.room_id, "step": step, "from": fixture_names(room, step - 1),
                      "to": fixture_names(room, step), "proof": why})
        return True

    def resolve_room(i: int) -> bool:
        """Room ``i``'s instance stage again with its cuts (per-room decomposition); whether it is
        to be laid out again (a new answer, or the next fixture step)."""
        nonlocal scene
        rid = problem.rooms[i].room_id
        sub = _solve_whole(room_subproblem(problem, i), params, instance_time(), None, stop_event,
                           cuts={rid: cuts[rid]})
        if sub.scene is None and sub.status == "infeasible" and rid not in unproven and step_down(
                i, f"room {rid}: no placeable answer of its instance stage is left under {len(cuts.get(rid, ()))} "
                   f"proven cut(s) with its fixtures ({fixture_names(problem.rooms[i], scene.room(rid).fixture_step)})"):  # type: ignore[union-attr]
            return True  # laid out again at its next fixture step
        if sub.scene is None:  # the room keeps its arrangement and says why
            arrangements[rid] = dataclasses.replace(
                arrangements[rid], final=sub.status == "infeasible" and rid not in unproven, reason=arrangements[rid].reason + f"; after {len(cuts[rid])} cut(s) the "
                f"instance stage {'found none' if sub.status != 'infeasible' else 'has no answer outside them' if rid in unproven else 'has no placeable answer'}"
                f" ({sub.status})")
            return False
        sub_statuses.append(sub.status)
        step = scene.room(rid).fixture_step  # type: ignore[union-attr]
        scene = Scene(tuple(dataclasses.replace(sub.scene.rooms[0], fixture_step=step) if r.room_id == rid
                            else r for r in scene.rooms))
        if sub.certified_lower_bound is not None and rid not in unproven:
            bounds[rid] = max(0.0, sub.certified_lower_bound)
        return True

    rounds_of: dict[str, int] = {}  # Benders rounds per room (per-room decomposition)
    while pending:
        # per-room decomposition: a room's proven rounds and fixture steps come at once, depth
        # first, so that they run within the time left rather than after the other rooms' first
        # layouts; an unproven round waits behind the rooms in the queue
        again: list[int] = []
        refit: list[int] = []  # rooms laid out again at their next fixture step, not solved again
        queue = list(pending)
        deferred: set[int] = set()  # unproven rounds: re-solved when their turn comes, at the back
        while queue:
            i = queue.pop(0)
            room = problem.rooms[i]
            if i in deferred:
                deferred.discard(i)
                if late():
                    arrangements[room.room_id] = dataclasses.replace(
                        arrangements[room.room_id], reason=arrangements[room.room_id].reason + "; the solve's time "
                        f"limit ({params.time_limit_s:g} s) passed before its instance stage was solved again")
                    continue
                if not resolve_room(i):
                    continue
            rs = scene.room(room.room_id)
            if rs is None:
                continue
            key, at = _twin_key(room, rs)
            if key in done:  # a twin: the same layout, moved, and the same cut or step
                a0, at0 = done[key]
                a = _moved(a0, room.room_id, at[0] - at0[0], at[1] - at0[1])
            else:
                budget = lp.room_budget_s
                if deadline is not None:  # the rooms still to lay out (twins once) share the time left
                    todo = len({_twin_key(problem.rooms[k], r)[0] for k in [i, *queue]
                                if (r := scene.room(problem.rooms[k].room_id)) is not None} - set(done))
                    budget = min(budget, max(MIN_ROOM_S, (deadline - time.perf_counter()) / max(1, todo)))
                a = arrange_room(room, rs, lp, workers=workers, seed=params.seed,
                                 core=benders and lp.benders_rounds > 0, deterministic=params.deterministic,
                                 budget_s=budget)
                done[key] = (a, at)
            arrangements[room.room_id] = a
            if a.status in ("solved", "sampled") or a.poses or (stop_event is not None and stop_event.is_set()):
                continue
            if late():
                arrangements[room.room_id] = dataclasses.replace(
                    a, reason=a.reason + f"; the solve's time limit ({params.time_limit_s:g} s) passed before a "
                    "further round")
                continue
            nr = rounds_of.get(room.room_id, 0) if per_room else rounds
            action = ""
            if a.status == "infeasible" and not a.core and a.proof:
                # the room's fixtures alone are proven not to fit: the next, smaller fixture set
                action = "refit" if step_down(i, f"room {room.room_id}: {a.reason}") else ""
                if not action:  # at its last fixture step: proven for the room
                    arrangements[room.room_id] = dataclasses.replace(a, final=True)
            elif benders and a.status == "infeasible" and a.core and nr < lp.benders_rounds:
                cuts.setdefault(room.room_id, []).append(a.core)
                log.append({"room_id": room.room_id, "round": nr + 1, "proven": True,
                            "core": [[c, list(i), t] for c, i, t in a.core],
                            "proof": f"room {room.room_id}: {a.reason} ({a.core_solves} layout solves in the "
                                     "deletion filter)"})
                action = "again"
            elif (benders and lp.unproven_cuts and a.status in ("unknown", "unreachable")
                  and nr < lp.benders_rounds and (guess := unproven_core(room, rs))):
                # no layout and no proof: the answer is cut without one, said so, and the room's
                # bound stays the one before the cut
                cuts.setdefault(room.room_id, []).append(guess)
                unproven.add(room.room_id)
                log.append({"room_id": room.room_id, "round": nr + 1, "proven": False,
                            "core": [[c, list(i), t] for c, i, t in guess],
                            "proof": f"none: room {room.room_id} got no layout ({a.status}: {a.reason}); the cut "
                                     "(these placements or larger instances) is a heuristic, not a proof"})
                action = "unproven"
            if action == "refit":
                if per_room:
                    queue.insert(0, i)
                else:
                    refit.append(i)
            elif action == "again" and per_room:  # a proven cut: its round at once
                rounds_of[room.room_id] = nr + 1
                if resolve_room(i):
                    queue.insert(0, i)
            elif action == "unproven" and per_room:  # a heuristic cut: after the rooms waiting
                rounds_of[room.room_id] = nr + 1
                deferred.add(i)
                queue.append(i)
            elif action:
                again.append(i)
        if (not again and not refit) or (stop_event is not None and stop_event.is_set()):
            break
        if again:  # the whole house's instance stage again, with every cut
            rounds += 1
            whole = _solve_whole(problem, params, instance_time(), None, stop_event, cuts=cuts)
            if whole.scene is None:
                break
            resolved = whole
            scene = Scene(tuple(dataclasses.replace(r, fixture_step=old.fixture_step)
                                if (old := scene.room(r.room_id)) is not None else r for r in whole.scene.rooms))
            sub_statuses = [whole.status]
            done = {}
        pending = sorted(set(again) | set(refit))
    arranged = with_arrangements(scene, arrangements)
    report = {"rooms": {rid: a.to_json_dict() for rid, a in sorted(arrangements.items())},
              "benders_cuts": log, "fixture_steps": steps, "time_s": time.perf_counter() - t0,
              "arranged": sum(1 for a in arrangements.values() if a.status == "solved"),
              "params": lp.to_dict()}
    if not log and not steps:
        return dataclasses.replace(res, scene=arranged, layout=report, time_s=res.time_s + report["time_s"])  # type: ignore[operator]
    base = resolved if resolved is not None else res
    ev = evaluate(problem, arranged)
    # an unproven cut may remove placeable answers: the bound from before it stays (whole-house
    # mode: the first instance stage's)
    # a fixture step drops the cuts proven with the larger set: the first bound again
    whole_lb = (res if unproven or steps else base).certified_lower_bound or 0.0
    lb = min(sum(bounds.values()), ev.g) if per_room else min(whole_lb, ev.g)
    gap, rel = gaps(ev.g, lb)
    # the certificate's rule (cpscene.certificate): proven by the house's relative gap; the search is
    # complete only when every re-solved room's is
    complete = all(st in ("proven_optimal", "optimal_within_gap") for st in (base.status, *sub_statuses))
    status = status_of(rel, complete, params.rel_gap)
    notes = tuple(f"room {c['room_id']}: layout Benders cut {c['round']}"
                  f"{'' if c['proven'] else ' (unproven: no layout was found, no infeasibility proof)'}: {c['core']}"
                  for c in log) + tuple(f"room {st['room_id']}: fixture step {st['step']} ({st['from']} -> "
                                        f"{st['to']}): {st['proof']}" for st in steps)
    return dataclasses.replace(
        base, scene=arranged, evaluation=ev, g_exact=ev.g, terms=dict(ev.terms), certified_lower_bound=lb,
        gap_abs=gap, gap_rel=rel, status=status, room_bounds=bounds, layout=report,
        explanation=base.explanation + notes, time_s=res.time_s + (time.perf_counter() - t0),
    )


__all__ += ["arrange_stage"]
