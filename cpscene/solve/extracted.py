"""The paper-literal palette term (``g3.matching = "extracted"``, docs/formulation.md, "G3"):
a surrogate, a local search under the exact score, and a certificate that claims only what is
proven.

The paper compares each room's target palette with ``p_i(o)``, the five-colour palette extracted
from the furnished room (``cpscene.verify.room_palette``: weighted k-means of the surface colours,
weighted by area), colour i with colour i. The extraction is a discontinuous function of the
answer (cluster assignments jump), so no CP-SAT model encodes it exactly. The solve, within the
time limit:

1. **relaxation** (a share ``RELAX_SHARE`` of the time): the problem without its palette term
   (``mu3 = 0``, coherence off; both dropped terms are >= 0), solved by rooms with CP-SAT and
   certified as usual. Its certified bound bounds G without those two terms from below;
2. **surrogate** (``SURROGATE_SHARE``): the same problem with the encodable nearest-colour coverage
   (``matching = "nearest"``), exactly encoded, warm-started from step 1;
3. **local search** (the time left; steps 2 and 3 are skipped once the bound below proves the best
   answer within the tolerance): the annealer of ``cpscene.baselines.anneal`` under the exact
   score (its index-based evaluator extracts the room palettes as the verifier does) from the
   best answer of steps 1 and 2 under the exact G.

The answer is the best of the three under the verifier's G. The certified lower bound is step 1's
bound plus ``mu3`` times the smallest value the palette term can take: ``exp(-sum_i Mbar_i)`` for
the paper's sign, with ``Mbar_i`` the largest M any furnishing of room i can have
(``cpscene.verify.extracted_distance_bound``), and 0 for the corrected transform. It is valid for
every answer; the search is never called complete, so the status is ``proven_optimal`` when that
bound closes the gap to the tolerance and ``feasible`` otherwise, with the explanation saying what
the bound consists of.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable

from cpscene.certificate import gaps, status_of
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.solve.result import Incumbent, Result, SolveParams, notify
from cpscene.verify import Evaluation, evaluate, extracted_distance_bound

#: shares of the time limit of the relaxation and the surrogate; the local search gets the rest.
RELAX_SHARE = 0.6
SURROGATE_SHARE = 0.2
#: deterministic mode: the local search runs this many moves instead of reading the clock.
LOCAL_SEARCH_MOVES = 20_000
#: below this much time (s) the surrogate is skipped; the local search keeps at least the other.
SURROGATE_MIN_S = 0.5
LOCAL_SEARCH_MIN_S = 0.5


def extracted(problem: Problem) -> bool:
    """Whether the problem's G3 is the paper-literal extracted palette (and weighs anything)."""
    form = problem.formulation
    return form.g3.matching == "extracted" and form.weights.mu3 > 0


def surrogate(problem: Problem) -> Problem:
    """The encodable surrogate: the nearest-colour coverage instead of the extracted palette."""
    return dataclasses.replace(problem, formulation=problem.formulation.replace(**{"g3.matching": "nearest"}))


def without_palette(problem: Problem) -> Problem:
    """The problem without G3 and G4 (``mu3 = 0``, coherence off): its optimum is at most
    ``min G - mu3 * min G3``, and it separates by room. (Its G3 weighs nothing, so it is scored
    with the cheap nearest-colour coverage instead of extracting palettes for every answer.)"""
    form = problem.formulation.replace(**{"weights.mu3": 0.0, "coherence.variant": "off", "g3.matching": "nearest"})
    return dataclasses.replace(problem, formulation=form)


def palette_floor(problem: Problem) -> float:
    """The smallest value G3's palette part can take over every answer: ``exp(-sum_i Mbar_i)``
    (paper sign; ``Mbar_i`` from :func:`cpscene.verify.extracted_distance_bound`) or 0
    (corrected: ``1 - exp(-M / sigma3) >= 0``). The fidelity part is >= 0 and left out."""
    form = problem.formulation
    if form.g3.variant != "paper":
        return 0.0
    return math.exp(-sum(extracted_distance_bound(r.target_palette, form) for r in problem.rooms))


def _stage(problem: Problem, params: SolveParams, tl: float, stop_event: threading.Event | None,
           hint: Scene | None = None) -> Result:
    """The instance stage of an encodable problem (rooms alone when it separates)."""
    from cpscene.solve.rooms import _solve_by_rooms, separable
    from cpscene.solve.whole import _solve_whole

    if params.decompose and len(problem.rooms) > 1 and separable(problem):
        return _solve_by_rooms(problem, params, tl, None, stop_event)
    return _solve_whole(problem, params, tl, None, stop_event, hint_scene=hint)


def solve_extracted(
    problem: Problem,
    params: SolveParams,
    tl: float,
    on_incumbent: Callable[[Incumbent], None] | None,
    stop_event: threading.Event | None,
) -> Result:
    """Solve a problem whose G3 is the extracted palette (see the module docstring)."""
    from cpscene.baselines.anneal import solve_anneal

    t0 = time.perf_counter()

    def left() -> float:
        return tl if params.deterministic else max(0.1, tl - (time.perf_counter() - t0))

    first = _stage(without_palette(problem), params, RELAX_SHARE * tl, stop_event)
    if first.status == "infeasible" or first.scene is None:
        return dataclasses.replace(first, problem=problem, time_s=time.perf_counter() - t0)
    candidates: list[tuple[float, Scene, Evaluation, str]] = []
    mu3 = problem.formulation.weights.mu3
    floor = palette_floor(problem)

    def offer(scene: Scene | None, source: str) -> None:
        if scene is None:
            return
        ev = evaluate(problem, scene)
        if not ev.feasible:
            return
        candidates.append((ev.g, scene, ev, source))
        best = min(candidates, key=lambda c: c[0])
        if on_incumbent is not None and best[3] == source:
            lb = first.certified_lower_bound
            low = -math.inf if lb is None else min(lb + mu3 * floor, ev.g)
            notify(on_incumbent, Incumbent.of(ev.g, low, time.perf_counter() - t0, scene))

    def proven() -> bool:
        """The relaxation's bound already closes the gap of the best answer to the tolerance."""
        if first.certified_lower_bound is None or not candidates:
            return False
        g = min(c[0] for c in candidates)
        return status_of(gaps(g, min(first.certified_lower_bound + mu3 * floor, g))[1], False,
                         params.rel_gap) == "proven_optimal"

    offer(first.scene, "relaxation")
    if not candidates:  # pragma: no cover - the relaxation has the same hard constraints
        return dataclasses.replace(first, problem=problem, time_s=time.perf_counter() - t0)
    sur_time = SURROGATE_SHARE * tl if params.deterministic else min(SURROGATE_SHARE * tl, left() - LOCAL_SEARCH_MIN_S)
    sur: Result | None = None
    if sur_time >= SURROGATE_MIN_S and not proven() and (stop_event is None or not stop_event.is_set()):
        sur = _stage(surrogate(problem), params, sur_time, stop_event, hint=first.scene)
        offer(sur.scene, "surrogate")
    start = min(candidates, key=lambda c: c[0])[1]
    if not proven() and (stop_event is None or not stop_event.is_set()):
        if params.deterministic:
            ls = solve_anneal(problem, time_limit_s=3600.0, seed=params.seed, max_iterations=LOCAL_SEARCH_MOVES,
                              start=start)
        else:
            ls = solve_anneal(problem, time_limit_s=max(0.05, tl - (time.perf_counter() - t0) - 0.05),
                              seed=params.seed, start=start)
        offer(ls.scene, "local search")
    g, scene, ev, source = min(candidates, key=lambda c: c[0])
    lb = None if first.certified_lower_bound is None else min(first.certified_lower_bound + mu3 * floor, g)
    gap, rel = gaps(g, lb)
    status = status_of(rel, False, params.rel_gap)
    what = (f"G3 compares each target with the palette extracted from the furnished room (g3.matching = "
            f"'extracted'), which no CP-SAT model encodes exactly: CP-SAT solved the problem without G3 "
            f"({first.status}) and the nearest-colour surrogate "
            f"({sur.status if sur is not None else 'skipped'}), then a local search under the exact score "
            f"(skipped once the bound proves the answer); the answer is the {source}'s")
    bound = ("no certified bound (the relaxation has none)" if lb is None else
             f"certified bound = the relaxation's bound {first.certified_lower_bound:.6g} + mu3 * {floor:.3g} "
             f"(the least value of the palette term over every palette); gap {rel:.3%} of G")
    return dataclasses.replace(
        first, status=status, g_exact=g, terms=dict(ev.terms), certified_lower_bound=lb, gap_abs=gap,
        gap_rel=rel, scene=scene, evaluation=ev, tolerance=params.rel_gap, problem=problem,
        time_s=time.perf_counter() - t0, incumbents=first.incumbents + (sur.incumbents if sur else 0),
        deterministic_time=first.deterministic_time + (sur.deterministic_time if sur else 0.0), room_bounds={},
        explanation=(what, bound),
    )


__all__ = ["LOCAL_SEARCH_MOVES", "palette_floor", "solve_extracted", "surrogate", "without_palette"]
