"""Coupled objectives solved with a decomposition bound (docs/solver.md, "Coupled objectives").

The coherence term G4 >= 0 and the paper's palette term ``exp(-sum_i D_i)`` >= 0 couple the rooms.
Every room on its own without the coupling terms (``_solve_by_rooms`` on the :func:`relaxed`
problem) bounds the coupled optimum from below (dropping a non-negative term can only lower the
optimum); under the paper's term alone the coupled whole-house model then runs for the time left,
warm-started from that answer. Under G4 the decomposition goes further.

The coherence term ``mu4 G4 = K sum_c (|F_c| - 1)^+`` (``K = weight * strength / n_r`` per extra
instance family of category c over the house) couples the rooms. With a family literal
``z_rcf`` (room r uses family f for c) and a house-level ``u_cf >= z_rcf``, the coupled optimum is

    min  sum_r G_r(x_r) + K sum_c (sum_f u_cf - 1)^+    s.t.  z_rcf(x_r) <= u_cf.

Relaxing ``z <= u`` with prices ``lambda_rcf >= 0`` (Lagrangian relaxation) separates it: for
every choice of prices

    L(lambda) = sum_r min_x [G_r(x) + sum_cf lambda_rcf z_rcf(x)] + sum_c h_c(Lambda_c),
    h_c(Lambda) = min_U K (|U| - 1)^+ - sum_{f in U} Lambda_f,   Lambda_cf = sum_r lambda_rcf,

is a lower bound on the coupled optimum (weak duality), and it stays one when each room's
minimum is replaced by that room's *certified* lower bound (its CP-SAT bound minus its
surrogate's lower-bound slack; the prices are integers of the room model, so exact). ``h_c`` has
a closed form (:func:`family_dual`). ``lambda = 0`` is the rooms solved without G4.

The house is solved in four steps within the time limit:

1. every room on its own without G4 (``_solve_by_rooms`` on the relaxed problem, up to
   :data:`FIRST_SHARE` of the time; it returns early when the rooms are proven): its answer,
   and ``L(0)``;
2. subgradient ascent on the prices (Polyak steps towards the best coupled G found, for
   :data:`DUAL_SHARE` of the time left): each round re-solves every coupled room that the first step
   certified (one model per room, its objective re-set, warm-started from its last answer;
   identical rooms once), keeps the highest ``L`` and assembles the rooms' answers into a house
   (scored exactly);
3. :func:`harmonise`, a local search under the exact coupled G that moves rooms onto the
   families other rooms use (on the first step's house and on every round's; at most
   :data:`HARMONISE_SHARE` of the limit at a time);
4. the coupled whole-house model, warm-started from the best answer, for the time left (only
   while the certified gap is above the tolerance).

The answer is the best verified house under the exact coupled G; the certified lower bound the
largest of the three bounds.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from cpscene.certificate import gaps, status_of
from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.scene import RoomScene, Scene
from cpscene.solve.result import Incumbent, Result, SolveParams, notify
from cpscene.verify import coherence_strength, evaluate

#: the share of the time limit the separable first step gets (under G4; under the paper's
#: ``exp(-sum D)`` alone, PAPER_FIRST_SHARE, the whole model the rest).
FIRST_SHARE = 0.85
PAPER_FIRST_SHARE = 0.5
#: of the time the first step leaves, the price rounds get this share (docs/style.md, "Coherence":
#: on the suite they rarely raise the bound, so they are kept short); the whole coupled model gets
#: the rest.
DUAL_SHARE = 0.3
#: the whole coupled model runs only with at least this share of the limit left (or no answer yet).
MIN_WHOLE_SHARE = 0.02
#: the family-harmonising local search (:func:`harmonise`) stops after this share of the limit.
HARMONISE_SHARE = 0.05
#: the Polyak step factor starts here and halves after this many rounds without a better bound.
STEP_START = 1.0
STALL_ROUNDS = 2
#: the rounds stop when the step factor falls below this.
STEP_MIN = 1.0 / 64
#: a room takes part in the price rounds when the first step certified it within this share of its
#: G (a room far from its proof would spend the rounds re-proving; its prices stay 0, its bound is
#: the first step's).
PRICED_ROOM_GAP = 0.01

#: (category, family) of a price.
Key = tuple[str, str]


def relaxed(problem: Problem, coherent: bool = False) -> Problem:
    """The problem without its coupling terms, a separable lower bound of the coupled G: G4 off
    and, under the paper's G3 ``exp(-sum_i D_i) + 1/n sum_i F_i`` (both parts >= 0), mu3 = 0.
    ``coherent``: G4 stays on (the priced rooms: a single room's G4 is 0, and the model keeps the
    instance families apart)."""
    form = problem.formulation
    changes: dict[str, object] = {} if coherent else {"coherence.variant": "off"}
    if form.g3.variant == "paper" and form.weights.mu3 > 0:
        changes["weights.mu3"] = 0.0
    return dataclasses.replace(problem, formulation=form.replace(**changes)) if changes else problem


@dataclass(frozen=True)
class Coupling:
    """What G4 couples: ``per_family`` (K, G units per extra family), and per category offered in
    two or more rooms the indices of those rooms."""

    per_family: float
    rooms: Mapping[str, tuple[int, ...]]

    @classmethod
    def of(cls, problem: Problem) -> Coupling:
        form = problem.formulation
        k = form.coherence.weight * coherence_strength(form) / max(1, len(problem.rooms)) if form.coherent else 0.0
        by_cat: dict[str, list[int]] = {}
        for i, room in enumerate(problem.rooms):
            for s in room.categories:
                if s.instances:
                    by_cat.setdefault(s.category, []).append(i)
        return cls(k, {c: tuple(rs) for c, rs in sorted(by_cat.items()) if len(set(rs)) >= 2})


def family_dual(per_family: float, totals: Mapping[str, float]) -> tuple[float, frozenset[str]]:
    """``h_c``: the minimum over sets U of families of ``K (|U| - 1)^+ - sum_{f in U} totals[f]``
    and a minimising U: the family of the largest total (if positive) and every other family whose
    total exceeds K."""
    ranked = sorted(((v, f) for f, v in totals.items() if v > 0), reverse=True)
    if not ranked:
        return 0.0, frozenset()
    top_v, top_f = ranked[0]
    chosen = {top_f} | {f for v, f in ranked[1:] if v > per_family}
    return -top_v - sum(v - per_family for v, f in ranked[1:] if v > per_family), frozenset(chosen)


def dual_value(coupling: Coupling, bounds: Sequence[float], prices: Sequence[Mapping[Key, float]]) -> float:
    """``L``: the rooms' certified bounds under their prices plus every category's ``h_c``."""
    total = float(sum(bounds))
    for c in coupling.rooms:
        total += family_dual(coupling.per_family, _totals(coupling, prices, c))[0]
    return total


def _totals(coupling: Coupling, prices: Sequence[Mapping[Key, float]], c: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for r in set(coupling.rooms[c]):
        for (cat, f), v in prices[r].items():
            if cat == c:
                out[f] = out.get(f, 0.0) + v
    return out


def scene_families(room: RoomScene, problem: Problem, index: int) -> dict[str, str]:
    """category -> instance family of every present placement of room ``index``."""
    fam = {i.id: i.family_id for s in problem.rooms[index].categories for i in s.instances}
    return {p.category: fam[p.instance_id] for p in room.placements
            if p.theta >= 1 and p.instance_id is not None and p.instance_id in fam}


@dataclass
class PricedAnswer:
    """One priced solve of a room: its certified bound on ``min G_r + price``, the prices the
    model used (rounded to its integer units), the families of the model's last solution and the
    best verified answer (with its G_r without the prices)."""

    bound: float
    prices: dict[Key, float]
    families: dict[str, str]
    scene: RoomScene | None
    g: float
    complete: bool
    det_time: float = 0.0


@dataclass
class PricedRoom:
    """Room ``index`` alone (its share of G, ``room_subproblem``) with a price per (category,
    family) of its coupled categories on the family literals ``sum_{j in f} x_j``. The model is
    built once; every solve re-sets its objective. The formulation stays coherent so that the
    model keeps instances of different families apart (a single room's G4 is 0)."""

    problem: Problem
    index: int
    coupling: Coupling
    sub: Problem = field(init=False)
    model: Any = field(init=False)
    base: list[tuple[int, Any]] = field(init=False)
    literals: dict[Key, list[Any]] = field(init=False)

    def __post_init__(self) -> None:
        from cpscene.models.instances import build_instance_model
        from cpscene.solve.rooms import room_subproblem

        self.sub = room_subproblem(relaxed(self.problem, coherent=True), self.index)
        self.model = build_instance_model(self.sub)
        (block,) = self.model.blocks
        self.base = list(block.objective)
        coupled = {c for c, rs in self.coupling.rooms.items() if self.index in rs}
        self.literals = {}
        for sv in block.slots:
            if sv.slot.category in coupled:
                for cand, xv in zip(sv.cands, sv.x, strict=True):
                    self.literals.setdefault((sv.slot.category, cand.family_id), []).append(xv)

    def units(self, prices: Mapping[Key, float]) -> dict[Key, int]:
        """The prices in the model's integer units (rounded down, never negative)."""
        s = self.model.scale
        return {k: int(math.floor(max(0.0, v) * s + 1e-9)) for k, v in prices.items() if k in self.literals}

    def solve(self, prices: Mapping[Key, float], params: SolveParams, time_limit: float,
              hint: RoomScene | None, stop_event: threading.Event | None, floor: float = 0.0) -> PricedAnswer:
        """``floor``: a certified bound of the room without prices (prices only add, so it bounds
        the priced room too)."""
        from cpscene.solve.search import _run

        im = self.model
        units = self.units(prices)
        eff = {k: u / im.scale for k, u in units.items() if u > 0}
        price_terms = [(u, xv) for k, u in units.items() if u > 0 for xv in self.literals[k]]
        im.model.minimize(sum(c * v for c, v in (*self.base, *price_terms)))
        im.model.clear_hints()
        if hint is not None:
            im.add_hint(Scene((hint,)))
        last: dict[str, dict[str, str]] = {"families": {}}

        def priced(room: RoomScene) -> float:
            fams = scene_families(room, self.problem, self.index)
            return sum(eff.get((c, f), 0.0) for c, f in fams.items())

        def score(values: list[int]) -> tuple[float, Scene, Any, Any] | None:
            sc = im.decode_values(values)
            last["families"] = scene_families(sc.rooms[0], self.problem, self.index)
            ev = evaluate(self.sub, sc)
            if not ev.feasible:
                return None
            return ev.g + priced(sc.rooms[0]), sc, ev, None

        out = _run(im.model, im.variables, im.scale, im.lower_bound_slack, score, params, time_limit, None, stop_event)
        bound = floor if out.bound is None else max(floor, out.bound - im.lower_bound_slack)
        scene = out.best.scene.rooms[0] if out.best.scene is not None else None
        g = out.best.evaluation.g if out.best.evaluation is not None else math.inf
        if scene is not None:
            bound = min(bound, g + priced(scene))
        return PricedAnswer(bound, eff, dict(last["families"]), scene, g, out.status == "OPTIMAL", out.det_time)


@dataclass
class DualState:
    """The subgradient ascent's state: per room its prices, certified bound and the families of
    its current solution; the best bound and the best verified house so far."""

    coupling: Coupling
    prices: list[dict[Key, float]]
    bounds: list[float]
    families: list[dict[str, str]]
    best_bound: float = -math.inf
    rounds: int = 0

    def value(self) -> float:
        return dual_value(self.coupling, self.bounds, self.prices)

    def subgradient(self) -> list[dict[Key, float]]:
        """``z_rcf - u_cf`` at the current prices (u: the minimiser of every h_c)."""
        out: list[dict[Key, float]] = [{} for _ in self.prices]
        for c, rooms in self.coupling.rooms.items():
            _, chosen = family_dual(self.coupling.per_family, _totals(self.coupling, self.prices, c))
            fams = {f for (cat, f) in (k for r in rooms for k in self.prices[r]) if cat == c}
            fams |= {self.families[r][c] for r in rooms if c in self.families[r]} | set(chosen)
            for r in set(rooms):
                for f in fams:
                    s = (1.0 if self.families[r].get(c) == f else 0.0) - (1.0 if f in chosen else 0.0)
                    if s != 0.0:
                        out[r][(c, f)] = s
        return out

    def step(self, gap: float, factor: float) -> None:
        """A Polyak step ``factor * gap / |s|^2`` along the subgradient s (``gap``: the best
        coupled G found minus the best bound, an over-estimate of what the dual can still gain),
        projected on ``0 <= lambda <= K`` (K, the price of an extra family, bounds the useful
        prices; restricting them keeps every L a valid bound)."""
        k = self.coupling.per_family
        sub = self.subgradient()
        norm = sum(v * v for s in sub for v in s.values())
        if norm <= 0 or gap <= 0:
            return
        t = factor * gap / norm
        for r, s in enumerate(sub):
            for key, v in s.items():
                new = min(k, self.prices[r].get(key, 0.0) + t * v)
                if new > 0:
                    self.prices[r][key] = new
                else:
                    self.prices[r].pop(key, None)


def solve_coupled(
    problem: Problem,
    params: SolveParams,
    tl: float,
    on_incumbent: Callable[[Incumbent], None] | None,
    stop_event: threading.Event | None,
) -> Result:
    from cpscene.solve.rooms import _solve_by_rooms
    from cpscene.solve.whole import _solve_whole

    t0 = time.perf_counter()
    share = FIRST_SHARE if problem.formulation.coherent else PAPER_FIRST_SHARE
    first = _solve_by_rooms(relaxed(problem), params, share * tl, None, stop_event)
    if first.status == "infeasible":
        return dataclasses.replace(first, problem=problem)
    candidates: list[tuple[float, Scene, Any]] = []
    if first.scene is not None:
        ev = evaluate(problem, first.scene)
        if ev.feasible:
            candidates.append((ev.g, first.scene, ev))
    bounds = [first.certified_lower_bound] if first.certified_lower_bound is not None else []
    dual_note = "no price rounds"
    if first.scene is not None and first.room_bounds and not (stop_event is not None and stop_event.is_set()):
        now = time.perf_counter()
        found, dual_lb, dual_note = _price_rounds(problem, params, first, now + DUAL_SHARE * (t0 + tl - now),
                                                  stop_event, candidates, on_incumbent, t0)
        if dual_lb is not None:
            bounds.append(dual_lb)
    if candidates and not (stop_event is not None and stop_event.is_set()):
        polished = harmonise(problem, min(candidates, key=lambda c: c[0])[1],
                             time.perf_counter() + HARMONISE_SHARE * tl)
        if polished is not None:
            candidates.append(polished)
    g_best = min((c[0] for c in candidates), default=math.inf)
    lb_now = max(bounds, default=-math.inf)
    whole: Result | None = None
    left = tl - (time.perf_counter() - t0)
    proven = gaps(g_best, lb_now)[1] is not None and gaps(g_best, lb_now)[1] <= params.rel_gap  # type: ignore[operator]
    # the whole model for the time left (at least a tenth of the limit only when nothing was found)
    if not proven and (left > MIN_WHOLE_SHARE * tl or not candidates):
        left = max(left, 0.1 * tl)
        hint = min(candidates, key=lambda c: c[0])[1] if candidates else None
        whole = _solve_whole(problem, params, left, on_incumbent, stop_event, hint_scene=hint)
        if whole.scene is not None and whole.evaluation is not None:
            candidates.append((whole.evaluation.g, whole.scene, whole.evaluation))
        if whole.certified_lower_bound is not None:
            bounds.append(whole.certified_lower_bound)
    if not candidates:
        base = whole if whole is not None else first
        return dataclasses.replace(base, time_s=time.perf_counter() - t0, problem=problem)
    g, scene, ev = min(candidates, key=lambda c: c[0])
    lb = min(max(bounds), g) if bounds else -math.inf
    gap, rel = gaps(g, lb)
    # the coupled search is complete when the whole model's was (its CP-SAT status was OPTIMAL)
    complete = whole is not None and whole.status in ("proven_optimal", "optimal_within_gap")
    status = status_of(rel, complete or (rel is not None and rel <= params.rel_gap), params.rel_gap)
    whole_lb = None if whole is None else whole.certified_lower_bound
    form = problem.formulation
    coupling = " and ".join(t for t, on in (("G4", form.coherent),
                                           ("exp(-sum D)", form.g3.variant == "paper" and form.weights.mu3 > 0)) if on)
    note = (f"coupled ({coupling}): bound = max(rooms without {coupling} {first.certified_lower_bound}, "
            f"{dual_note}, whole model {whole_lb if whole is not None else 'not run'})")
    base = whole if whole is not None and whole.scene is not None else first
    incumbents = first.incumbents + (whole.incumbents if whole is not None else 0)
    det = first.deterministic_time + (whole.deterministic_time if whole is not None else 0.0)
    return dataclasses.replace(
        base, status=status, g_exact=g, terms=dict(ev.terms), certified_lower_bound=lb, gap_abs=gap,
        gap_rel=rel, scene=scene, evaluation=ev, tolerance=params.rel_gap, problem=problem,
        time_s=time.perf_counter() - t0, incumbents=incumbents, deterministic_time=det,
        explanation=(*_gap_line(rel, params), note), room_bounds={},
    )


def harmonise(problem: Problem, scene: Scene, deadline: float) -> tuple[float, Scene, Any] | None:
    """First-improvement local search under the exact coupled G from ``scene``: in one room, the
    instance of a coupled category is replaced by one of a family another room uses for it (the
    other room's instance, or another member of that family the room can use), with the other
    room's finishes or the room's own ones, class by class where the room offers them. Returns the
    best verified house (None if ``scene`` is not feasible)."""
    from cpscene.problem import usable_instances
    from cpscene.scene import Placement

    ev = evaluate(problem, scene)
    if not ev.feasible:
        return None
    best = (ev.g, scene, ev)
    coupling = Coupling.of(problem)
    if coupling.per_family <= 0:
        return best
    index = {r.room_id: i for i, r in enumerate(problem.rooms)}
    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        rooms = list(best[1].rooms)
        for c, members in coupling.rooms.items():
            placed = {i: p for i in set(members) if (p := rooms[i].placement(c)) is not None
                      and p.theta >= 1 and p.instance_id is not None}
            fam = {i: scene_families(rooms[i], problem, index[rooms[i].room_id]).get(c) for i in placed}
            if len(set(fam.values())) < 2:
                continue
            for i, p in placed.items():
                room = problem.rooms[i]
                slot = next(s for s in room.categories if s.category == c)
                usable = usable_instances(room, slot)
                for j, q in placed.items():
                    if fam[j] == fam[i] or time.perf_counter() >= deadline:
                        continue
                    same = [u for u in usable if u.id == q.instance_id]
                    others = [u for u in usable if u.family_id == fam[j] and u.id != q.instance_id][:2]
                    for inst in (*same, *others):
                        for source in (q.finishes, p.finishes):
                            fin = {}
                            for k in inst.classes:
                                names = [f.name for f in room.finishes.get(k, ())]
                                fin[k] = next((n for n in (source.get(k), p.finishes.get(k), q.finishes.get(k))
                                               if n in names), names[0] if names else "")
                            new = Placement(c, p.theta, inst.id, fin)
                            cand = dataclasses.replace(rooms[i], placements=tuple(
                                new if x.category == c else x for x in rooms[i].placements))
                            house = Scene(tuple(cand if k == i else r for k, r in enumerate(rooms)))
                            e = evaluate(problem, house)
                            if e.feasible and e.g < best[0] - 1e-12:
                                best, improved = (e.g, house, e), True
                                break
                        if improved:
                            break
                    if improved:
                        break
                if improved:
                    break
            if improved:
                break
    return best


def _gap_line(rel: float | None, params: SolveParams) -> tuple[str, ...]:
    if rel is None or rel <= params.rel_gap:
        return ()
    return (f"the house's certified gap is {rel:.3%} of G (tolerance {params.rel_gap:.3%})",)


def _price_rounds(problem: Problem, params: SolveParams, first: Result, deadline: float,
                  stop_event: threading.Event | None, candidates: list[tuple[float, Scene, Any]],
                  on_incumbent: Callable[[Incumbent], None] | None, t0: float) -> tuple[int, float | None, str]:
    """Step 2 of the module docstring. Appends every verified house to ``candidates``; returns
    (rounds, best Lagrangian bound or None, a note for the explanation)."""
    from cpscene.solve.rooms import _identical_rooms, room_subproblem

    coupling = Coupling.of(problem)
    if not coupling.rooms or coupling.per_family <= 0:
        return 0, None, "nothing coupled"
    n = len(problem.rooms)
    assert first.scene is not None
    rooms = list(first.scene.rooms)
    floors = [max(0.0, first.room_bounds.get(r.room_id, 0.0)) for r in problem.rooms]
    state = DualState(coupling, [{} for _ in range(n)], list(floors),
                      [scene_families(rooms[i], problem, i) for i in range(n)])
    state.best_bound = state.value()
    subs = [room_subproblem(relaxed(problem, coherent=True), i) for i in range(n)]
    members = _identical_rooms(subs)
    reps = [i for i in range(n) if members[i][0] == i and any(i in rs for rs in coupling.rooms.values())
            and evaluate(subs[i], Scene((rooms[i],))).g - floors[i] <= PRICED_ROOM_GAP * max(floors[i], 1e-12)]
    if not reps:
        return 0, None, f"no price rounds (no coupled room certified within {PRICED_ROOM_GAP:.0%} by the first step)"
    weight = {i: 25.0 + sum(len(s.instances) for s in problem.rooms[i].categories) for i in reps}
    priced: dict[int, PricedRoom] = {}
    # the first step's house moved onto common families: the steps aim at the gap to it
    polished = harmonise(problem, first.scene, min(deadline, time.perf_counter() + HARMONISE_SHARE * (deadline - time.perf_counter())))
    if polished is not None:
        candidates.append(polished)
    g_best = min((c[0] for c in candidates), default=math.inf)
    factor, stall = STEP_START, 0
    while factor >= STEP_MIN and time.perf_counter() < deadline and not (stop_event is not None and stop_event.is_set()):
        if g_best < math.inf and gaps(g_best, state.best_bound)[1] is not None and \
                gaps(g_best, state.best_bound)[1] <= params.rel_gap:  # type: ignore[operator]
            break
        solved_prices = [dict(p) for p in state.prices]
        state.step(g_best - state.best_bound, factor)
        cut = False
        for pos, i in enumerate(reps):
            left = deadline - time.perf_counter()
            if left <= 0.05 or (stop_event is not None and stop_event.is_set()):
                # the rooms not solved this round keep the prices their bounds are for
                for k in reps[pos:]:
                    for j in members[k]:
                        state.prices[j] = solved_prices[j]
                cut = True
                break
            budget = max(0.05, left * weight[i] / sum(weight[k] for k in reps[pos:]))
            if i not in priced:
                priced[i] = PricedRoom(problem, i, coupling)
            ans = priced[i].solve(state.prices[i], params, budget, rooms[i], stop_event, floors[i])
            for j in members[i]:
                state.prices[j] = dict(ans.prices)
                state.bounds[j] = ans.bound
                state.families[j] = dict(ans.families)
                if ans.scene is not None:
                    rooms[j] = dataclasses.replace(ans.scene, room_id=problem.rooms[j].room_id)
        if not cut:
            state.rounds += 1
            value = state.value()
            if value > state.best_bound + 1e-12:
                state.best_bound, stall = value, 0
            else:
                stall += 1
                if stall >= STALL_ROUNDS:
                    factor, stall = factor / 2, 0
            polished = harmonise(problem, Scene(tuple(rooms)), deadline)
            if polished is not None:
                candidates.append(polished)
                if polished[0] < g_best - 1e-15:
                    g_best, house = polished[0], polished[1]
                    if on_incumbent is not None:
                        lb = min(state.best_bound, g_best)
                        notify(on_incumbent, Incumbent.of(g_best, lb, time.perf_counter() - t0, house))
            logger.debug("price round %d: L = %.6g (best %.6g), G = %.6g", state.rounds, value, state.best_bound, g_best)
            continue
        break
    # a round cut short still holds valid bounds: each room's bound is for the prices it was solved with
    state.best_bound = max(state.best_bound, state.value())
    return state.rounds, state.best_bound, f"Lagrangian over the families ({state.rounds} price rounds) {state.best_bound}"


__all__ = ["Coupling", "DualState", "PricedRoom", "dual_value", "family_dual", "harmonise", "relaxed", "scene_families", "solve_coupled"]
