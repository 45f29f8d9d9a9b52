"""Exhaustive enumeration of the instance-selection problem, scored by the exact verifier.

A room's answer is a choice per slot of ``theta`` and, when ``theta >= 1``, an instance and one
finish per part class of that instance (``enumerate_room_answers``). Hard constraints are
checked by :func:`cpscene.verify.evaluate_room`, the same code that verifies any answer.

G separates by room except for G3 ``paper`` and the coherence term G4 (for G4 every feasible answer
of every room is kept and the product over rooms is enumerated)::

    G = sum_i a_i + mu3 * T(D_1, ..., D_n)
    a_i = mu1 * sq_i / (2 n) + mu2 * G2_i   (+ mu3 * (1 - exp(-D_i / sigma3)) / n, corrected)
    T = 0 (corrected; folded into a_i)  or  exp(-sum_i D_i) (paper)

So ``solve_exhaustive`` enumerates every room on its own (``sum_i |room_i|`` evaluations,
bounded by ``max_states``), keeps per room the feasible answers that are Pareto-optimal for
(a_i low, D_i high) - for ``corrected`` only the best one - and minimises over the product of
those fronts. This is exact: exp(-sum D) decreases in every D_i, so an answer dominated in
(a_i, D_i) can never be part of a strictly better combination. Ties keep the first answer in
enumeration order (theta ascending, instances and finishes in problem order).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Hashable, Iterator
from dataclasses import dataclass

from cpscene.errors import InfeasibleError, InputError
from cpscene.formulation import Formulation
from cpscene.geometry import rectangle_fits
from cpscene.problem import CategorySlot, Colour, InstanceOption, Problem, RoomProblem
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.synthetic import slot_options
from cpscene.verify import (
    Evaluation,
    evaluate,
    g1_square,
    g4_value,
    palette_distances,
    palette_fidelity,
    room_distances,
)


def slot_placements(room: RoomProblem, slot: CategorySlot) -> Iterator[Placement]:
    """Every placement of one slot within its theta bounds and candidate domains."""
    if slot.theta_min <= 0:
        yield Placement(slot.category, 0, None, {})
    for theta in range(max(slot.theta_min, 1), slot.theta_max + 1):
        for inst in slot.instances:
            choices = [[f.name for f in room.finishes.get(k, ())] for k in inst.classes]
            for combo in itertools.product(*choices):
                yield Placement(slot.category, theta, inst.id, dict(zip(inst.classes, combo, strict=True)))


def room_space_size(room: RoomProblem) -> int:
    return math.prod(slot_options(room, s) for s in room.categories)


def enumerate_room_answers(room: RoomProblem) -> Iterator[RoomScene]:
    """Every answer of one room in its domains (ceiling, footprint, required and forbidden are
    not applied here; ``evaluate_room`` checks them)."""
    per_slot = [list(slot_placements(room, s)) for s in room.categories]
    for combo in itertools.product(*per_slot):
        yield RoomScene(room.room_id, room.list_id, tuple(combo))


def enumerate_scenes(problem: Problem) -> Iterator[Scene]:
    """Every scene of the problem in its domains (the full product over rooms; for tests).
    Filter with ``evaluate(problem, scene).feasible``."""
    per_room = [list(enumerate_room_answers(r)) for r in problem.rooms]
    for combo in itertools.product(*per_room):
        yield Scene(tuple(combo))


def _pareto(items: list[tuple[float, float, int]]) -> list[tuple[float, float, int]]:
    """Answers not dominated for (a low, D high); input (a, D, index)."""
    items = sorted(items, key=lambda t: (t[0], -t[1], t[2]))
    front: list[tuple[float, float, int]] = []
    best_d = -math.inf
    for a, d, i in items:
        if d > best_d:
            front.append((a, d, i))
            best_d = d
    return front


@dataclass(frozen=True)
class _Option:
    placement: Placement
    area: float
    inst: InstanceOption | None
    finishes: frozenset[str]
    #: the placement's share of the palette fidelity (additive over placements).
    fidelity: float = 0.0
    #: (finish name, visible surface in m2) of every part class, in the placement's class order.
    surfaces: tuple[tuple[str, float], ...] = ()


def room_candidates(room: RoomProblem, form: Formulation) -> list[tuple[float, float, float, float, RoomScene]]:
    """``(squared_deviation, g2, D, F, answer)`` of every feasible answer of one room (D the
    palette coverage, F the fidelity), in enumeration order.

    A fast path of :func:`cpscene.verify.evaluate_room`: the enumeration only produces
    in-domain placements, so the checks left are footprint, forbidden, required, exclusive
    pairs and the ceiling; pair costs are tabulated per option pair and palette distances cached per set of
    used finishes. ``tests/test_exhaustive.py`` checks it against ``evaluate`` on every answer.
    """
    slots = list(room.categories)
    names = {s.category for s in slots}
    colour_of = {f.name: f.colour for k in sorted(room.finishes) for f in room.finishes[k]}
    if any(c not in names for c in room.required):
        return []
    per_slot: list[list[_Option]] = []
    for slot in slots:
        opts: list[_Option] = []
        for p in slot_placements(room, slot):
            if p.theta == 0:
                if slot.category not in room.required:
                    opts.append(_Option(p, 0.0, None, frozenset()))
                continue
            if slot.category in room.forbidden:
                continue
            inst = next(i for i in slot.instances if i.id == p.instance_id)
            if not rectangle_fits(room.polygon, inst.width, inst.depth):
                continue
            area = p.theta * inst.area if inst.floor else 0.0
            surf = inst.class_surfaces()
            fid = palette_fidelity(room, [colour_of[p.finishes[k]] for k in inst.classes],
                                   [p.theta * surf[k] for k in inst.classes], form)
            opts.append(_Option(p, area, inst, frozenset(p.finishes.values()), fid,
                                tuple((p.finishes[k], p.theta * surf.get(k, 0.0)) for k in p.finishes)))
        if not opts:
            return []
        per_slot.append(opts)
    index = {s.category: i for i, s in enumerate(slots)}
    pair_tables: list[tuple[int, int, dict[tuple[int, int], float]]] = []
    for gp in room.group_pairs:
        if gp.cat_a not in index or gp.cat_b not in index:
            continue
        ia, ib = index[gp.cat_a], index[gp.cat_b]
        table: dict[tuple[int, int], float] = {}
        for xa, oa in enumerate(per_slot[ia]):
            for xb, ob in enumerate(per_slot[ib]):
                if oa.inst is None or ob.inst is None:
                    continue
                cost = 0.0
                for ka in oa.inst.classes:
                    for kb in ob.inst.classes:
                        tab = gp.cost.get((ka, kb))
                        if tab is not None:
                            cost += tab.get((oa.placement.finishes[ka], ob.placement.finishes[kb]), 0.0)
                table[(xa, xb)] = gp.weight * cost
        pair_tables.append((ia, ib, table))
    colours: dict[str, Colour] = {}
    for k in sorted(room.finishes):
        for f in room.finishes[k]:
            colours.setdefault(f.name, f.colour)
    d_cache: dict[Hashable, float] = {}
    extracted = form.g3.matching == "extracted"
    out: list[tuple[float, float, float, float, RoomScene]] = []
    exclusive = [(index[a], index[b]) for a, b in room.exclusive if a in index and b in index]
    for combo in itertools.product(*(range(len(o)) for o in per_slot)):
        opts = [per_slot[i][x] for i, x in enumerate(combo)]
        if any(opts[ia].inst is not None and opts[ib].inst is not None for ia, ib in exclusive):
            continue  # two size variants the room may not hold together
        occupation = sum(o.area for o in opts) / room.area if room.area > 0 else 0.0
        if occupation > room.ceiling + 1e-12:
            continue
        used = frozenset().union(*(o.finishes for o in opts))
        acc: dict[str, float] = {}
        if extracted:  # the room palette depends on the surfaces, summed as the verifier does
            for o in opts:
                for nm, a in o.surfaces:
                    acc[nm] = acc.get(nm, 0.0) + a
        key: Hashable = tuple(sorted(acc.items())) if extracted else used
        d = d_cache.get(key)
        if d is None:
            order = sorted(used)
            if extracted:
                d = room_distances(room.target_palette, [colours[u] for u in order], [acc[u] for u in order], form)[1]
            else:
                d = palette_distances(room.target_palette, [colours[u] for u in order], form)[1]
            d_cache[key] = d
        fid = sum(o.fidelity for o in opts)
        g2 = 0.0
        for ia, ib, table in pair_tables:
            g2 += table.get((combo[ia], combo[ib]), 0.0)
        scene = RoomScene(room.room_id, room.list_id, tuple(o.placement for o in opts))
        out.append((g1_square(room, occupation, form), g2, d, fid, scene))
    return out


def families(room: RoomProblem, answer: RoomScene) -> tuple[tuple[str, str], ...]:
    """(category, instance family) of every present placement of a room's answer (G4)."""
    fam = {i.id: i.family_id for s in room.categories for i in s.instances}
    return tuple(sorted((p.category, fam[p.instance_id]) for p in answer.placements
                        if p.theta >= 1 and p.instance_id is not None))


def solve_exhaustive(problem: Problem, max_states: int = 2_000_000) -> tuple[Scene, Evaluation]:
    """The exact optimum of G over all feasible answers.

    Raises :class:`InputError` when the rooms' answers together exceed ``max_states`` (or the
    product of Pareto fronts does), :class:`InfeasibleError` when a room has no feasible answer.
    """
    sizes = [room_space_size(r) for r in problem.rooms]
    if sum(sizes) > max_states:
        raise InputError(
            f"exhaustive search space too large: {sum(sizes)} room answers (per room {sizes}) > max_states = {max_states}",
            problem.name,
        )
    form = problem.formulation
    w = form.weights
    n = max(len(problem.rooms), 1)
    paper = form.g3.variant == "paper"
    coupled = form.coherent and len(problem.rooms) > 1
    fronts: list[list[tuple[float, float, RoomScene]]] = []
    reasons: list[str] = []
    for room, size in zip(problem.rooms, sizes, strict=True):
        answers = room_candidates(room, form)
        if not answers:
            reasons.append(f"room {room.room_id}: no feasible answer among {size}")
            continue
        items: list[tuple[float, float, int]] = []
        for idx, (sq, g2, d, fid, _) in enumerate(answers):
            a = w.mu1 * sq / (2 * n) + w.mu2 * g2 + w.mu3 * fid / n
            if not paper:
                a += w.mu3 * (1.0 - math.exp(-d / form.g3.sigma)) / n
            items.append((a, d, idx))
        if coupled:  # G4 couples the rooms through their instance families: keep every answer
            front = items
        else:
            front = _pareto(items) if paper else [min(items, key=lambda t: (t[0], t[2]))]
        fronts.append([(a, d, answers[i][4]) for a, d, i in front])
    if reasons:
        raise InfeasibleError(f"problem {problem.name!r} has no feasible answer", reasons)
    combos = math.prod(len(f) for f in fronts)
    if combos > max_states:
        raise InputError(f"product of Pareto fronts too large: {combos} > max_states = {max_states}", problem.name)
    best_val = math.inf
    best_combo: tuple[tuple[float, float, RoomScene], ...] | None = None
    for combo in itertools.product(*fronts):
        val = sum(c[0] for c in combo)
        if paper:
            val += w.mu3 * math.exp(-sum(c[1] for c in combo))
        if coupled:
            val += form.coherence.weight * g4_value([families(problem.rooms[i], c[2]) for i, c in enumerate(combo)], form)
        if val < best_val - 1e-15:
            best_val = val
            best_combo = combo
    assert best_combo is not None
    scene = Scene(tuple(c[2] for c in best_combo))
    ev = evaluate(problem, scene)
    if not ev.feasible or abs(ev.g - best_val) > 1e-9:
        raise AssertionError(f"exhaustive fast path disagrees with the verifier: {best_val} vs {ev.g} {ev.violations}")
    return scene, ev


__all__ = [
    "enumerate_room_answers",
    "enumerate_scenes",
    "room_candidates",
    "room_space_size",
    "slot_placements",
    "solve_exhaustive",
]
