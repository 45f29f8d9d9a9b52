"""Exhaustive enumeration of the instance-selection problem, scored by the exact verifier.

A room's answer is a choice per slot of ``theta`` and, when ``theta >= 1``, an instance and one
finish per part class of that instance (``enumerate_room_answers``). Hard constraints are
checked by :func:`cpscene.verify.evaluate_room`, the same code that verifies any answer.

G separates by room except for G3 ``paper``::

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
from collections.abc import Iterator

from cpscene.errors import InfeasibleError, InputError
from cpscene.problem import CategorySlot, Problem, RoomProblem
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.synthetic import slot_options
from cpscene.verify import Evaluation, RoomParts, evaluate, evaluate_room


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
    fronts: list[list[tuple[float, float, RoomScene, RoomParts]]] = []
    reasons: list[str] = []
    for room in problem.rooms:
        answers: list[tuple[RoomScene, RoomParts]] = []
        items: list[tuple[float, float, int]] = []
        for rs in enumerate_room_answers(room):
            parts = evaluate_room(room, rs, form)
            if parts.violations:
                continue
            a = w.mu1 * parts.squared_deviation / (2 * n) + w.mu2 * parts.g2
            if not paper:
                a += w.mu3 * (1.0 - math.exp(-parts.palette_distance / form.g3.sigma)) / n
            items.append((a, parts.palette_distance, len(answers)))
            answers.append((rs, parts))
        if not answers:
            reasons.append(f"room {room.room_id}: no feasible answer among {room_space_size(room)}")
            continue
        if paper:
            front = _pareto(items)
        else:
            best = min(items, key=lambda t: (t[0], t[2]))
            front = [best]
        fronts.append([(a, d, answers[i][0], answers[i][1]) for a, d, i in front])
    if reasons:
        raise InfeasibleError(f"problem {problem.name!r} has no feasible answer", reasons)
    combos = math.prod(len(f) for f in fronts)
    if combos > max_states:
        raise InputError(f"product of Pareto fronts too large: {combos} > max_states = {max_states}", problem.name)
    best_val = math.inf
    best_combo: tuple[tuple[float, float, RoomScene, RoomParts], ...] | None = None
    for combo in itertools.product(*fronts):
        val = sum(c[0] for c in combo)
        if paper:
            val += w.mu3 * math.exp(-sum(c[1] for c in combo))
        if val < best_val - 1e-15:
            best_val = val
            best_combo = combo
    assert best_combo is not None
    scene = Scene(tuple(c[2] for c in best_combo))
    return scene, evaluate(problem, scene)


__all__ = [
    "enumerate_room_answers",
    "enumerate_scenes",
    "room_space_size",
    "slot_placements",
    "solve_exhaustive",
]
