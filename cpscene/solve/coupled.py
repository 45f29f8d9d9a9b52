"""Coupled objectives solved with a decomposition bound (docs/solver.md, "Coupled objectives").

The coherence term G4 >= 0 and the paper's palette term ``exp(-sum_i D_i)`` >= 0 couple the rooms.
Such a house is solved in two steps within the time limit: first every room on its own without the
coupling terms (``_solve_by_rooms`` on the :func:`relaxed` problem, half of the time), whose
certified bounds add up to a lower bound on the coupled optimum (dropping a non-negative term can
only lower the optimum); then the coupled whole-house model, warm-started from that answer, for the
time left. The answer is the better of the two under the exact coupled
G, and the certified lower bound the larger of the two bounds.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable

from cpscene.certificate import gaps, status_of
from cpscene.problem import Problem
from cpscene.solve.result import Incumbent, Result, SolveParams
from cpscene.verify import evaluate

#: the share of the time limit the separable first step gets.
FIRST_SHARE = 0.5


def relaxed(problem: Problem) -> Problem:
    """The problem without its coupling terms, a separable lower bound of the coupled G: G4 off
    and, under the paper's G3 ``exp(-sum_i D_i) + 1/n sum_i F_i`` (both parts >= 0), mu3 = 0."""
    form = problem.formulation
    changes: dict[str, object] = {"coherence.variant": "off"}
    if form.g3.variant == "paper" and form.weights.mu3 > 0:
        changes["weights.mu3"] = 0.0
    return dataclasses.replace(problem, formulation=form.replace(**changes))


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
    first = _solve_by_rooms(relaxed(problem), params, FIRST_SHARE * tl, None, stop_event)
    if first.status == "infeasible":
        return dataclasses.replace(first, problem=problem)
    left = max(tl - (time.perf_counter() - t0), 0.1 * tl)
    whole = _solve_whole(problem, params, left, on_incumbent, stop_event, hint_scene=first.scene)
    candidates = []
    if whole.scene is not None and whole.evaluation is not None:
        candidates.append((whole.evaluation.g, whole.scene, whole.evaluation))
    if first.scene is not None:
        ev = evaluate(problem, first.scene)
        if ev.feasible:
            candidates.append((ev.g, first.scene, ev))
    if not candidates:
        return dataclasses.replace(whole, time_s=time.perf_counter() - t0)
    g, scene, ev = min(candidates, key=lambda c: c[0])
    bounds = [b for b in (whole.certified_lower_bound, first.certified_lower_bound) if b is not None]
    lb = min(max(bounds), g) if bounds else -math.inf
    gap, rel = gaps(g, lb)
    # the coupled search is complete when the whole model's was (its CP-SAT status was OPTIMAL)
    complete = whole.status in ("proven_optimal", "optimal_within_gap")
    status = status_of(rel, complete, params.rel_gap)
    form = problem.formulation
    coupling = " and ".join(t for t, on in (("G4", form.coherent),
                                           ("exp(-sum D)", form.g3.variant == "paper" and form.weights.mu3 > 0)) if on)
    note = (f"coupled ({coupling}): bound = max(whole model {whole.certified_lower_bound}, rooms without "
            f"{coupling} {first.certified_lower_bound})")
    base = whole if whole.scene is not None else first
    return dataclasses.replace(
        base, status=status, g_exact=g, terms=dict(ev.terms), certified_lower_bound=lb, gap_abs=gap,
        gap_rel=rel, scene=scene, evaluation=ev, tolerance=params.rel_gap, problem=problem,
        time_s=time.perf_counter() - t0, incumbents=first.incumbents + whole.incumbents,
        deterministic_time=first.deterministic_time + whole.deterministic_time,
        explanation=(*base.explanation, note),
    )


__all__ = ["relaxed", "solve_coupled"]
