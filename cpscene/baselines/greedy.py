"""Greedy iterative selection (the paper's instance-level recommendation, 5.3).

The paper selects category instances one by one according to the category's occurrence
probability, the number of instances already placed and the empty space left. Here, per room:

1. **Order.** Slots are taken in list order. ``cpscene.prepare`` builds each list ranked by
   the category's contribution to the match expectation (probability times knowledge score), so
   list order is the occurrence-probability order; the Problem carries no probabilities.
2. **Minimum counts first.** Every slot with an (effective) ``theta_min >= 1`` gets
   ``theta_min`` copies of the instance with the best marginal exact G among the instances that
   still fit the free space, where the free space keeps a reserve for the smallest instances of
   the minimum counts still to place. So the minima are always satisfied when any answer
   satisfies them (the all-smallest answer is then under the ceiling).
3. **Adding.** Passes over the slots in list order add one copy at a time (a slot at theta 0
   first picks its best instance) while theta < theta_max, the copy fits the ceiling and it
   lowers G; passes repeat until one adds nothing.
4. **Finishes.** A new instance's finishes are chosen per part class, each by the best marginal
   G given everything placed so far; a final sweep re-chooses every finish the same way.

Deterministic: no randomness; ties keep the first candidate in problem order. Marginal G is the
exact objective of ``docs/formulation.md`` computed on index states (``_fast``), including the
non-separable G3 ``paper`` term; the result is re-scored by :func:`cpscene.verify.evaluate`.
"""

from __future__ import annotations

from cpscene.baselines._fast import FastProblem, FastRoom, RoomState, usable_instances
from cpscene.baselines.result import BaselineResult, IncumbentCallback, Tracker
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.verify import evaluate


class _Ctx:
    """The house total with one room replaced (handles the non-separable paper G3)."""

    def __init__(self, fp: FastProblem, states: list[RoomState]) -> None:
        self.fp = fp
        self.states = states
        self.parts = [fr.parts(st) for fr, st in zip(fp.rooms, states, strict=True)]

    def total_with(self, r: int, st: RoomState) -> float:
        parts = list(self.parts)
        parts[r] = self.fp.rooms[r].parts(st)
        return self.fp.total(parts)

    def commit(self, r: int, st: RoomState) -> None:
        self.states[r] = st
        self.parts[r] = self.fp.rooms[r].parts(st)

    def total(self) -> float:
        return self.fp.total(self.parts)


def _best_finishes(ctx: _Ctx, r: int, st: RoomState, i: int) -> RoomState:
    """Re-choose slot i's finishes class by class, each by the best marginal G."""
    fr = ctx.fp.rooms[r]
    t, j, fs = st.items[i]
    cur = list(fs)
    for x, k in enumerate(fr.slots[i].cls[j]):
        best_v, best_f = float("inf"), cur[x]
        for f in range(len(fr.fnames[k])):
            cur[x] = f
            trial = st.copy()
            trial.items[i] = (t, j, tuple(cur))
            v = ctx.total_with(r, trial)
            if v < best_v - 1e-15:
                best_v, best_f = v, f
        cur[x] = best_f
    out = st.copy()
    out.items[i] = (t, j, tuple(cur))
    return out


def _place(ctx: _Ctx, r: int, st: RoomState, i: int, theta: int, limit: float) -> RoomState | None:
    """Slot i at ``theta`` with its best fitting instance (finishes chosen greedily), or None."""
    fr = ctx.fp.rooms[r]
    sd = fr.slots[i]
    base_area = fr.occupation_area(st) - (st.items[i][0] * sd.farea[st.items[i][1]] if st.items[i][0] > 0 else 0.0)
    # finishes per class, chosen once for the current room (instance-independent first pick)
    cache: dict[int, int] = {}
    best: tuple[float, RoomState] | None = None
    for j in range(len(sd.insts)):
        if base_area + theta * sd.farea[j] > limit:
            continue
        fs = []
        for k in sd.cls[j]:
            if k not in cache:
                cache[k] = _class_pick(ctx, r, st, i, theta, j, k)
            fs.append(cache[k])
        trial = st.copy()
        trial.items[i] = (theta, j, tuple(fs))
        v = ctx.total_with(r, trial)
        if best is None or v < best[0] - 1e-15:
            best = (v, trial)
    if best is None:
        return None
    return _best_finishes(ctx, r, best[1], i)


def _class_pick(ctx: _Ctx, r: int, st: RoomState, i: int, theta: int, j: int, k: int) -> int:
    """The best finish of class k for slot i, with the slot's other classes at their first finish."""
    fr = ctx.fp.rooms[r]
    cls = fr.slots[i].cls[j]
    best_v, best_f = float("inf"), 0
    for f in range(len(fr.fnames[k])):
        fs = tuple(f if c == k else 0 for c in cls)
        trial = st.copy()
        trial.items[i] = (theta, j, fs)
        v = ctx.total_with(r, trial)
        if v < best_v - 1e-15:
            best_v, best_f = v, f
    return best_f


def greedy_states(fp: FastProblem, max_moves: int | None = None) -> tuple[list[RoomState], int]:
    """The greedy answer as index states, and the number of greedy steps taken.

    ``max_moves`` caps the adding steps (phase 3) per room; the minimum counts are always placed."""
    states = [RoomState([(0, 0, ()) for _ in fr.slots]) for fr in fp.rooms]
    ctx = _Ctx(fp, states)
    steps = 0
    for r, fr in enumerate(fp.rooms):
        st = ctx.states[r]
        # 2. minimum counts, with a reserve for the minima still to place
        order = [i for i, sd in enumerate(fr.slots) if sd.lo >= 1 and sd.hi >= sd.lo]
        for pos, i in enumerate(order):
            reserve = sum(
                fr.slots[q].lo * min(fr.slots[q].farea) for q in order[pos + 1:] if fr.slots[q].insts
            )
            new = _place(ctx, r, st, i, fr.slots[i].lo, fr.limit - reserve)
            steps += 1
            if new is None:
                new = _place(ctx, r, st, i, fr.slots[i].lo, float("inf"))  # infeasible room: still answer
            if new is not None:
                st = new
                ctx.commit(r, st)
        # 3. add copies while they fit and improve
        added = 0
        changed = True
        while changed:
            changed = False
            for i, sd in enumerate(fr.slots):
                while st.items[i][0] < sd.hi and (max_moves is None or added < max_moves):
                    t, j, fs = st.items[i]
                    cur = ctx.total()
                    if t == 0:
                        cand = _place(ctx, r, st, i, 1, fr.limit)
                    else:
                        cand = st.copy()
                        cand.items[i] = (t + 1, j, fs)
                        if not fr.fits(cand):
                            cand = None
                    steps += 1
                    if cand is None or ctx.total_with(r, cand) >= cur - 1e-12:
                        break
                    st = cand
                    ctx.commit(r, st)
                    added += 1
                    changed = True
        # 4. final finish sweep
        for i in range(len(fr.slots)):
            if st.items[i][0] > 0:
                st = _best_finishes(ctx, r, st, i)
                ctx.commit(r, st)
    return ctx.states, steps


def _room_feasible_shape(fr: FastRoom) -> bool:
    return all(sd.lo <= sd.hi for sd in fr.slots)


def solve_greedy(
    problem: Problem,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    on_incumbent: IncumbentCallback | None = None,
    max_moves: int | None = None,
) -> BaselineResult:
    """The greedy answer (``time_limit_s`` and ``seed`` are accepted for the common interface;
    the greedy is deterministic and runs to completion). ``max_moves`` caps the adding steps per
    room. The result also unpacks as ``scene, evaluation = solve_greedy(problem)``."""
    del time_limit_s, seed
    tr = Tracker(on_incumbent)
    fp = FastProblem(problem)
    states, steps = greedy_states(fp, max_moves)
    scene = fp.scene(states)
    ev = evaluate(problem, scene)
    tr.offer(ev.g, lambda: scene)
    ok = ev.feasible
    status = "feasible" if ok else ("infeasible" if not all(_room_feasible_shape(fr) for fr in fp.rooms) else "unknown")
    return BaselineResult(
        method="greedy",
        scene=scene,
        evaluation=ev,
        g_exact=ev.g,
        feasible=ok,
        time_s=tr.elapsed(),
        iterations=steps,
        lower_bound=None,
        status=status,
        trace=tuple(tr.trace),
    )


#: rounds of :func:`descend` at most (each a pass of its three moves over every room)
DESCENT_ROUNDS = 6


def _uniform_class(ctx: _Ctx, r: int, st: RoomState) -> RoomState:
    """The best of the moves "every part of class k in room r takes finish f" (and st itself):
    a group-pair table prices the *pair* of finishes, so one part's finish alone often cannot
    move off a mismatched pair that the greedy's one-at-a-time choices left."""
    fr = ctx.fp.rooms[r]
    best_v, best = ctx.total_with(r, st), st
    for k in range(len(fr.fnames)):
        for f in range(len(fr.fnames[k])):
            trial = st.copy()
            changed = False
            for i, (t, j, fs) in enumerate(st.items):
                cls = fr.slots[i].cls[j] if t > 0 else ()
                if k in cls:
                    trial.items[i] = (t, j, tuple(f if c == k else x for c, x in zip(cls, fs, strict=True)))
                    changed = True
            if changed:
                v = ctx.total_with(r, trial)
                if v < best_v - 1e-15:
                    best_v, best = v, trial
    return best


#: per group-pair table, the cheapest finish pairs :func:`_pair_moves` tries (of those cheaper than now)
PAIR_MOVE_CANDIDATES = 64


def _pair_moves(ctx: _Ctx, r: int, st: RoomState) -> RoomState:
    """The best of the moves "the two parts of a priced group pair take finishes (f_a, f_b)" (and
    st itself), over every group pair of room r whose current finish pair costs more than 0 and
    its PAIR_MOVE_CANDIDATES cheapest pairs: a study's chair in grey plastic and desk in cherry
    wood cost 2.56 of G2 where some plastic and wood finishes cost 0 together, yet changing either
    part alone kept a priced pair."""
    fr = ctx.fp.rooms[r]
    slot_of = {sd.slot.category: i for i, sd in enumerate(fr.slots)}
    cidx = {name: k for k, name in enumerate(fr.classes)}
    findex = [{n: f for f, n in enumerate(names)} for names in fr.fnames]
    best_v, best = ctx.total_with(r, st), st
    for gp in fr.room.group_pairs:
        ia, ib = slot_of.get(gp.cat_a), slot_of.get(gp.cat_b)
        if ia is None or ib is None or ia == ib:
            continue
        (ta, ja, fa), (tb, jb, fb) = st.items[ia], st.items[ib]
        if ta <= 0 or tb <= 0:
            continue
        ca, cb = fr.slots[ia].cls[ja], fr.slots[ib].cls[jb]
        for (ka, kb), tab in sorted(gp.cost.items()):
            xa, xb = cidx.get(ka), cidx.get(kb)
            if xa is None or xb is None or xa not in ca or xb not in cb:
                continue
            pa, pb = ca.index(xa), cb.index(xb)
            now = tab.get((fr.fnames[xa][fa[pa]], fr.fnames[xb][fb[pb]]), 0.0)
            if now <= 0:
                continue
            cheaper = sorted((v, na, nb) for (na, nb), v in tab.items()
                             if v < now and na in findex[xa] and nb in findex[xb])
            for _, na, nb in cheaper[:PAIR_MOVE_CANDIDATES]:
                trial = st.copy()
                nfa = tuple(findex[xa][na] if q == pa else f for q, f in enumerate(fa))
                nfb = tuple(findex[xb][nb] if q == pb else f for q, f in enumerate(fb))
                trial.items[ia] = (ta, ja, nfa)
                trial.items[ib] = (tb, jb, nfb)
                v = ctx.total_with(r, trial)
                if v < best_v - 1e-15:
                    best_v, best = v, trial
    return best


def descend(fp: FastProblem, states: list[RoomState], rounds: int = DESCENT_ROUNDS) -> list[RoomState]:
    """A local descent from ``states`` under the exact G (``_fast``), room by room: per round the
    best uniform-finish move of :func:`_uniform_class`, the best group-pair move of
    :func:`_pair_moves`, then per slot with copies its best
    instance at its count (``_place``, within the ceiling) and its best finishes; rounds repeat
    while one improves, at most ``rounds``. Deterministic. Not part of the paper's greedy
    (:func:`solve_greedy` does not call it): it makes the CP-SAT hint (``cpscene.solve.search``),
    whose G sets the instance model's cap and scale (``cpscene.models.scale``)."""
    ctx = _Ctx(fp, [st.copy() for st in states])
    for r, fr in enumerate(fp.rooms):
        st = ctx.states[r]
        for _ in range(rounds):
            before = ctx.total()
            st = _uniform_class(ctx, r, st)
            ctx.commit(r, st)
            st = _pair_moves(ctx, r, st)
            ctx.commit(r, st)
            for i in range(len(fr.slots)):
                if st.items[i][0] <= 0:
                    continue
                cand = _place(ctx, r, st, i, st.items[i][0], fr.limit)
                if cand is not None and fr.fits(cand) and ctx.total_with(r, cand) < ctx.total() - 1e-15:
                    st = cand
                    ctx.commit(r, st)
                cand = _best_finishes(ctx, r, st, i)
                if ctx.total_with(r, cand) < ctx.total() - 1e-15:
                    st = cand
                    ctx.commit(r, st)
            if not ctx.total() < before - 1e-15:
                break
    return ctx.states


def greedy_scene(problem: Problem) -> Scene:
    """Only the greedy scene (for solution hints)."""
    fp = FastProblem(problem)
    return fp.scene(greedy_states(fp)[0])


__all__ = ["descend", "greedy_scene", "greedy_states", "solve_greedy", "usable_instances"]
