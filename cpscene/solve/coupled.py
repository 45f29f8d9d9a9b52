"""Coupled objectives solved with a decomposition bound (docs/solver.md, "Coupled objectives").

The coherence term G4 >= 0 and the paper's palette term ``exp(-sum_i D_i)`` >= 0 couple the rooms.
Every room on its own without the coupling terms (``_solve_by_rooms`` on the :func:`relaxed`
problem) bounds the coupled optimum from below (dropping a non-negative term can only lower the
optimum); under the paper's term alone the coupled whole-house model then runs for the time left,
warm-started from that answer. Under G4 the decomposition goes further.

The coherence term ``mu4 G4 = K sum_c (|F_c| - 1)^+`` (``K = weight * strength / n_r`` per extra
instance family of category c over the house) couples the rooms. Let ``B_r`` be room r's
certified bound without G4 (``L(0) = sum_r B_r``). Every house either uses one family for c (or
none) in every room, a *consensus* on some family f, or pays at least K for c. Under a consensus
on f, room r costs at least ``v_rc(f)``, a certified lower bound on its G share over its answers
that use f for c or omit c; a room coupled in several categories splits itself by weights
``w_rc >= 0``, ``sum_c w_rc <= 1`` (``G_r >= sum_c w_rc v_rc(f_c)``, a convex combination of valid
bounds). So, for all weights,

    G >= L(0) + sum_c min(K, min_f sum_r w_rc (v_rc(f) - B_r))        (consensus_bound)

:class:`FamilyTable` holds what the priced solves of a room proved: ``v_rc(f)`` for the families
entered, and one common value ``rest`` for all the others. Two kinds of solve of the room's own
model (:class:`PricedRoom`, built once, its objective re-set; a price on a family literal
``sum_{j in f} x_j``; its certified bound is CP-SAT's bound minus the surrogate's slack):

- *avoid*: a price on every entered family; its bound bounds every answer outside them (the new
  ``rest``) and its answer's family enters at that value (the room's next-best family);
- *target f*: a price on every family but f; its bound is ``v_rc(f)``.

The weights come from a small LP (:func:`best_weights`). The house is solved in four steps
within the time limit:

1. every room on its own without G4 (``_solve_by_rooms`` on the relaxed problem, up to
   :data:`FIRST_SHARE` of the time; it returns early when the rooms are proven): its answer,
   and ``L(0)``;
2. :func:`_sequential_house` (a house with one family per category where the rooms allow it),
   then consensus rounds (for :data:`DUAL_SHARE` of the time left), a best-first search over the
   families: per category, the family f* of the least ``sum_r (v_rc(f) - B_r)`` (unweighted);
   if f* is one no room has entered, every room takes an *avoid* step, else every room that has
   not entered f* a *target* step. A category whose f* every room has entered is settled (the
   bound is its value); a round ends with the bound and a house on the settled families (a room
   coupled in one category takes its answer for it, one in several is solved once with a price
   on every other family), harmonised;
3. :func:`harmonise`, a local search under the exact coupled G that moves rooms onto the
   families other rooms use (on the first step's house and on every round's; at most
   :data:`HARMONISE_SHARE` of the limit at a time);
4. the coupled whole-house model, warm-started from the best answer, for the time left (only
   while the certified gap is above the tolerance).

The answer is the best verified house under the exact coupled G; the certified lower bound the
largest of the three bounds (``L(0)``, the consensus bound, the whole model's).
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
FIRST_SHARE = 0.75
PAPER_FIRST_SHARE = 0.5
#: of the time the first step leaves, the consensus rounds get this share; the whole coupled model
#: gets the rest.
DUAL_SHARE = 0.75
#: the whole coupled model runs only with at least this share of the limit left (or no answer yet).
MIN_WHOLE_SHARE = 0.02
#: the family-harmonising local search (:func:`harmonise`) stops after this share of the limit.
HARMONISE_SHARE = 0.05
#: of the consensus rounds' time, the sequential house (:func:`_sequential_house`) may take this share.
SEQUENTIAL_SHARE = 0.3
#: a room takes part in the consensus rounds when the first step certified it within this share of
#: L(0) (a room far from its proof would spend the rounds re-proving; it counts 0 in the consensus
#: bound, its bound is the first step's).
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
    #: a verified answer of the room and the most any solve adds to it in prices: the model is then
    #: the refined surrogate around it (``models.instances.Refinement``, finer roundings; its window
    #: ``g_cap`` = the answer's G + ``extra`` bounds every priced optimum, so the bound stays valid).
    start: RoomScene | None = None
    extra: float = 0.0
    sub: Problem = field(init=False)
    model: Any = field(init=False)
    base: list[tuple[int, Any]] = field(init=False)
    literals: dict[Key, list[Any]] = field(init=False)

    def __post_init__(self) -> None:
        from cpscene.models.instances import build_instance_model
        from cpscene.solve.rooms import room_subproblem

        self.sub = room_subproblem(relaxed(self.problem, coherent=True), self.index)
        refine = None
        if self.start is not None:
            from cpscene.models.instances import Refinement

            ev = evaluate(self.sub, Scene((self.start,)))
            if ev.feasible:
                refine = Refinement(g_cap=ev.g + max(0.0, self.extra),
                                    anchors={rid: r.palette_distance for rid, r in ev.rooms.items()})
        self.model = build_instance_model(self.sub, refine=refine)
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
    dual_note = "no consensus rounds"
    if first.scene is not None and first.room_bounds and not (stop_event is not None and stop_event.is_set()):
        now = time.perf_counter()
        found, dual_lb, dual_note = _consensus_rounds(problem, params, first, now + DUAL_SHARE * (t0 + tl - now),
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
    room's finishes or the room's own ones, class by class where the room offers them; before
    those, every room placing the category moves to one family at once (:func:`_unify`). Returns
    the best verified house (None if ``scene`` is not feasible)."""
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
            unified = _unify(problem, rooms, c, placed, fam, best[0], deadline)
            if unified is not None:
                best, improved = unified, True
                break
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


#: the unifying move of :func:`harmonise` tries at most this many families a room does not use.
UNIFY_FAMILIES = 6


def _unify(problem: Problem, rooms: list[RoomScene], c: str, placed: Mapping[int, Any], fam: Mapping[int, str | None],
           g: float, deadline: float) -> tuple[float, Scene, Any] | None:
    """:func:`harmonise`'s bulk move: every room that places ``c`` moves to one family f at once
    (the instance another room uses for it where the room can use it, else the family's smallest
    member the room can use; the room's own finishes where it offers them, else the first). The
    families tried: those in use (most used first), then up to :data:`UNIFY_FAMILIES` that every
    such room can use, smallest footprint first. Returns the first better verified house."""
    from cpscene.problem import usable_instances
    from cpscene.scene import Placement

    usable = {i: usable_instances(problem.rooms[i], next(s for s in problem.rooms[i].categories if s.category == c))
              for i in placed}
    used = sorted({f for f in fam.values() if f}, key=lambda f: (-sum(1 for v in fam.values() if v == f), f))
    common = set.intersection(*({u.family_id for u in us} for us in usable.values())) - set(used)
    size = {f: max(min(u.area for u in us if u.family_id == f) for us in usable.values()) for f in common}
    for f in (*used, *sorted(common, key=lambda f: (size[f], f))[:UNIFY_FAMILIES]):
        if time.perf_counter() >= deadline:
            return None
        ids = [p.instance_id for i, p in placed.items() if fam[i] == f]
        house = list(rooms)
        for i, p in placed.items():
            if fam[i] == f:
                continue
            options = [u for u in usable[i] if u.family_id == f]
            if not options:
                break
            inst = next((u for u in options if u.id in ids), min(options, key=lambda u: (u.area, u.id)))
            offered = problem.rooms[i].finishes
            fin = {}
            for k in inst.classes:
                names = [x.name for x in offered.get(k, ())]
                fin[k] = p.finishes.get(k) if p.finishes.get(k) in names else (names[0] if names else "")
            new = Placement(c, p.theta, inst.id, fin)
            house[i] = dataclasses.replace(rooms[i], placements=tuple(new if x.category == c else x
                                                                       for x in rooms[i].placements))
        else:
            cand = Scene(tuple(house))
            e = evaluate(problem, cand)
            if e.feasible and e.g < g - 1e-12:
                return e.g, cand, e
    return None


def _gap_line(rel: float | None, params: SolveParams) -> tuple[str, ...]:
    if rel is None or rel <= params.rel_gap:
        return ()
    return (f"the house's certified gap is {rel:.3%} of G (tolerance {params.rel_gap:.3%})",)


@dataclass
class FamilyTable:
    """What the priced solves of one room (a class of identical rooms) proved about one coupled
    category c: ``entries[f]``, a certified lower bound on the room's G share over its answers that
    use family f, and ``rest``, one over its answers that use none of the entered families (or omit
    c). So every answer consistent with "the house uses only family f for c" costs the room at least
    :meth:`value` (f). A step (:func:`_step`) solves the room with a price on every entered family:
    its certified bound is the new ``rest`` and the family of its answer enters at that value."""

    entries: dict[str, float]
    rest: float
    scenes: dict[str, RoomScene] = field(default_factory=dict)
    #: no further step can enter a family (the answer omitted c or used an entered family).
    closed: bool = False

    def value(self, family: str | None) -> float:
        return self.rest if family is None else self.entries.get(family, self.rest)


def consensus_bound(per_family: float, tables: Mapping[str, Mapping[int, FamilyTable]], mult: Mapping[int, int],
                    floors: Mapping[int, float], weights: Mapping[tuple[int, str], float]) -> float:
    """``sum_c min(K, min_f sum_i mult_i w_ic (value_ic(f) - floor_i))``: a lower bound on how much
    the coupled optimum exceeds the sum of the rooms' bounds (docs/solver.md, "Coupled objectives").
    ``weights`` ``w_ic >= 0`` with ``sum_c w_ic <= 1`` per class i (rescaled here if they are not)."""
    norm: dict[int, float] = {}
    for (i, _), w in weights.items():
        norm[i] = norm.get(i, 0.0) + max(0.0, w)
    total = 0.0
    for c, by_class in tables.items():
        fams: set[str | None] = {None} | {f for t in by_class.values() for f in t.entries}
        best = math.inf
        for f in fams:
            v = 0.0
            for i, t in by_class.items():
                w = max(0.0, weights.get((i, c), 0.0)) / max(1.0, norm.get(i, 0.0))
                v += mult[i] * w * max(0.0, t.value(f) - floors[i])
            best = min(best, v)
        total += min(per_family, best)
    return total


def best_weights(per_family: float, tables: Mapping[str, Mapping[int, FamilyTable]], mult: Mapping[int, int],
                 floors: Mapping[int, float]) -> dict[tuple[int, str], float]:
    """The weights that maximise :func:`consensus_bound` (a small LP: ``max sum_c t_c`` with
    ``t_c <= K`` and ``t_c <= sum_i mult_i w_ic delta_ic(f)`` for every family f); a class in one
    coupled category puts its whole weight there. Falls back to equal weights."""
    import numpy as np
    from scipy.optimize import linprog

    pairs = sorted({(i, c) for c, by in tables.items() for i in by})
    cats = sorted(tables)
    classes = sorted({i for i, _ in pairs})
    equal = {(i, c): 1.0 / sum(1 for j, _ in pairs if j == i) for i, c in pairs}
    if not pairs:
        return {}
    nw, nt = len(pairs), len(cats)
    widx = {p: k for k, p in enumerate(pairs)}
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    for q, c in enumerate(cats):
        by = tables[c]
        for f in {None} | {f for t in by.values() for f in t.entries}:
            row = np.zeros(nw + nt)
            row[nw + q] = 1.0
            for i, t in by.items():
                row[widx[(i, c)]] = -mult[i] * max(0.0, t.value(f) - floors[i])
            rows.append(row)
            rhs.append(0.0)
    for i in classes:
        row = np.zeros(nw + nt)
        for (j, _c), k in widx.items():
            if j == i:
                row[k] = 1.0
        rows.append(row)
        rhs.append(1.0)
    cost = np.concatenate([np.zeros(nw), -np.ones(nt)])
    bounds = [(0.0, 1.0)] * nw + [(0.0, per_family)] * nt
    res = linprog(cost, A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    if res.status != 0 or res.x is None:
        return equal
    return {p: float(max(0.0, res.x[k])) for p, k in widx.items()}


def _sequential_house(problem: Problem, params: SolveParams, rooms: list[RoomScene], shares: Sequence[float],
                      members: list[list[int]], coupling: Coupling, room: Callable[[int], PricedRoom], deadline: float,
                      stop_event: threading.Event | None) -> Scene | None:
    """The coupled rooms solved one after the other, the largest share of G first: each with the
    price K (an extra family's cost in G) on every family of a coupled category other than the one
    the rooms before it placed, so each room minimises its G plus its exact G4 increment given
    them. Returns the house (the other rooms keep their answers), or None if no room was solved."""
    order = sorted((i for i in range(len(rooms)) if members[i][0] == i and any(i in rs for rs in coupling.rooms.values())),
                   key=lambda i: -shares[i])
    fixed: dict[str, str] = {}
    house = list(rooms)
    solved = False
    k = coupling.per_family
    for pos, i in enumerate(order):
        left = deadline - time.perf_counter()
        if left <= 0.05 or (stop_event is not None and stop_event.is_set()):
            break
        pr = room(i)
        prices = {key: k for key in pr.literals if key[0] in fixed and key[1] != fixed[key[0]]}
        if prices:
            ans = pr.solve(prices, params, max(0.05, left / (len(order) - pos)), rooms[i], stop_event)
            if ans.scene is None:
                continue
            scene = ans.scene
        else:  # nothing fixed yet (the first room): its first-step answer is its unpriced optimum
            scene = rooms[i]
        solved = True
        for c, f in scene_families(scene, problem, i).items():
            if c in coupling.rooms:
                fixed.setdefault(c, f)
        for j in members[i]:
            house[j] = dataclasses.replace(scene, room_id=problem.rooms[j].room_id)
    return Scene(tuple(house)) if solved else None


def _cheapest(by: Mapping[int, FamilyTable], mult: Mapping[int, int], floors: Mapping[int, float],
              known: bool = False) -> tuple[str | None, float]:
    """The family (None: one no room has entered) of the least ``sum_i mult_i (value_i(f) -
    floor_i)`` over the classes of one category and that sum; ``known``: only families every
    class has entered."""
    fams: set[str | None] = {f for t in by.values() for f in t.entries}
    if known:
        fams = {f for f in fams if all(f in t.entries for t in by.values())}
    else:
        fams.add(None)
    if not fams:
        return None, math.inf
    cost = {f: sum(mult[i] * (t.value(f) - floors[i]) for i, t in by.items()) for f in fams}
    star = min(fams, key=lambda f: (cost[f], f is None, f or ""))
    return star, cost[star]


def _consensus_rounds(problem: Problem, params: SolveParams, first: Result, deadline: float,
                  stop_event: threading.Event | None, candidates: list[tuple[float, Scene, Any]],
                  on_incumbent: Callable[[Incumbent], None] | None, t0: float) -> tuple[int, float | None, str]:
    """Step 2 of the module docstring. Appends every verified house to ``candidates``; returns
    (steps, the consensus bound or None, a note for the explanation)."""
    from cpscene.solve.rooms import _identical_rooms, room_subproblem

    coupling = Coupling.of(problem)
    if not coupling.rooms or coupling.per_family <= 0:
        return 0, None, "nothing coupled"
    n = len(problem.rooms)
    assert first.scene is not None
    rooms = list(first.scene.rooms)
    floors = [max(0.0, first.room_bounds.get(r.room_id, 0.0)) for r in problem.rooms]
    base = float(sum(floors))
    subs = [room_subproblem(relaxed(problem, coherent=True), i) for i in range(n)]
    members = _identical_rooms(subs)
    g_sub = [evaluate(subs[i], Scene((rooms[i],))).g for i in range(n)]
    priced: dict[int, PricedRoom] = {}

    def room(i: int) -> PricedRoom:
        if i not in priced:
            ncat = sum(1 for rs in coupling.rooms.values() if i in rs)
            priced[i] = PricedRoom(problem, i, coupling, rooms[i], ncat * (coupling.per_family * 1.05 + 1e-9))
        return priced[i]

    g_best = math.inf

    def offer(house: Scene | None, until: float) -> None:
        nonlocal g_best
        polished = harmonise(problem, house, until) if house is not None else None
        if polished is not None:
            candidates.append(polished)
            if polished[0] < g_best - 1e-15:
                g_best = polished[0]
                if on_incumbent is not None:
                    notify(on_incumbent, Incumbent.of(g_best, min(bound, g_best), time.perf_counter() - t0, polished[1]))

    bound = base
    offer(first.scene, min(deadline, time.perf_counter() + HARMONISE_SHARE * (deadline - t0)))
    # a house with (nearly) one family per category: the rooms in turn, largest first, each priced
    # K on every family other than the one the rooms before it chose (its exact G4 increment)
    offer(_sequential_house(problem, params, rooms, g_sub, members, coupling, room,
                            time.perf_counter() + SEQUENTIAL_SHARE * (deadline - time.perf_counter()), stop_event),
          min(deadline, time.perf_counter() + HARMONISE_SHARE * (deadline - t0)))
    reps = [i for i in range(n) if members[i][0] == i and any(i in rs for rs in coupling.rooms.values())
            and g_sub[i] - floors[i] <= PRICED_ROOM_GAP * max(base, 1e-12)]
    if not reps:
        return 0, None, f"no priced rooms (no coupled room certified within {PRICED_ROOM_GAP:.0%} of L(0) by the first step)"
    mult = {i: len(members[i]) for i in reps}
    fl = {i: floors[i] for i in reps}
    tables: dict[str, dict[int, FamilyTable]] = {}
    for c, rs in coupling.rooms.items():
        for i in reps:
            if i in rs:
                f0 = scene_families(rooms[i], problem, i).get(c)
                # a room whose answer omits c is consistent with every family: nothing to learn
                t = FamilyTable({} if f0 is None else {f0: floors[i]}, floors[i], closed=f0 is None)
                if f0 is not None:
                    t.scenes[f0] = rooms[i]
                tables.setdefault(c, {})[i] = t
    weights = best_weights(coupling.per_family, tables, mult, fl)
    bound = base + consensus_bound(coupling.per_family, tables, mult, fl, weights)
    steps = rounds = 0
    weight = {i: 25.0 + sum(len(s.instances) for s in problem.rooms[i].categories) for i in reps}
    mixed: dict[int, tuple[tuple[str, str], ...]] = {}
    while time.perf_counter() < deadline and not (stop_event is not None and stop_event.is_set()):
        rel = gaps(g_best, bound)[1] if g_best < math.inf else None
        if rel is not None and rel <= params.rel_gap:
            break
        # the price of a family the solve must avoid: enough to prove the gap (a dearer family is
        # never needed), at most K
        price = min(coupling.per_family, max(0.0, g_best - base)) * 1.05 + 1e-9 if g_best < math.inf \
            else coupling.per_family
        todo: list[tuple[int, str, str | None]] = []  # (class, category, family to evaluate or None: avoid)
        for c, by in tables.items():
            star = _cheapest(by, mult, fl)
            if star[1] >= coupling.per_family:
                continue
            if star[0] is None:
                todo.extend((i, c, None) for i, t in by.items() if not t.closed)
            else:
                todo.extend((i, c, star[0]) for i, t in by.items() if star[0] not in t.entries)
        if not todo:
            break
        cut = False
        for pos, (i, c, target) in enumerate(todo):
            left = deadline - time.perf_counter()
            if left <= 0.05 or (stop_event is not None and stop_event.is_set()):
                cut = True
                break
            budget = max(0.05, left * weight[i] / sum(weight[k] for k, _, _ in todo[pos:]))
            t = tables[c][i]
            pr = room(i)
            if target is None:  # avoid every entered family: the room's next family and a higher rest
                prices = {(c, f): price for f in t.entries if (c, f) in pr.literals}
            else:  # only the target family (or none): the room's value for it
                prices = {k: price for k in pr.literals if k[0] == c and k[1] != target}
            hint = t.scenes.get(target or "") or next(iter(t.scenes.values()), rooms[i])
            ans = pr.solve(prices, params, budget, hint, stop_event, floors[i])
            steps += 1
            fam = scene_families(ans.scene, problem, i).get(c) if ans.scene is not None else None
            if target is None:
                t.rest = max(t.rest, ans.bound)
                if ans.scene is None or fam is None or fam in t.entries:
                    t.closed = ans.scene is not None
                else:
                    t.entries[fam] = ans.bound
                    t.scenes[fam] = ans.scene
            else:
                t.entries[target] = max(t.rest, ans.bound)
                if ans.scene is not None and fam in (target, None):
                    t.scenes[target] = ans.scene
        rounds += 1
        weights = best_weights(coupling.per_family, tables, mult, fl)
        bound = max(bound, base + consensus_bound(coupling.per_family, tables, mult, fl, weights))
        # a house on the cheapest fully evaluated family of every category: a room coupled in one
        # category takes its answer for that family, a room coupled in several is solved once on
        # all of them; then harmonised
        house = list(rooms)
        for i in reps:
            choice = {c: f for c, by in tables.items() if i in by
                      and (f := _cheapest(by, mult, fl, known=True)[0]) is not None}
            pick: RoomScene | None = None
            if len(choice) == 1:
                (c, f), = choice.items()
                pick = tables[c][i].scenes.get(f)
            elif choice and time.perf_counter() < deadline - 0.1:
                key = tuple(sorted(choice.items()))
                if mixed.get(i) != key:
                    mixed[i] = key
                    pr = room(i)
                    prices = {k: price for k in pr.literals if k[0] in choice and k[1] != choice[k[0]]}
                    ans = pr.solve(prices, params, max(0.05, 0.1 * (deadline - time.perf_counter())), rooms[i],
                                   stop_event, floors[i])
                    steps += 1
                    if ans.scene is not None:
                        fams = scene_families(ans.scene, problem, i)
                        if all(fams.get(c) in (f, None) for c, f in choice.items()):
                            pick = ans.scene
            if pick is not None:
                for j in members[i]:
                    house[j] = dataclasses.replace(pick, room_id=problem.rooms[j].room_id)
        offer(Scene(tuple(house)), min(deadline, time.perf_counter() + HARMONISE_SHARE * (deadline - t0)))
        logger.debug("consensus round %d (%d steps): bound %.6g, G = %.6g", rounds, steps, bound, g_best)
        if cut:
            break
    return steps, bound, f"consensus over the families ({steps} priced room solves) {bound}"


__all__ = ["Coupling", "FamilyTable", "PricedRoom", "best_weights", "consensus_bound", "harmonise", "relaxed", "scene_families", "solve_coupled"]
