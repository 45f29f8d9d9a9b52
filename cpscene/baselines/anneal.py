"""Simulated annealing over instances, finishes and counts (Magic Decorator lineage).

Magic Decorator (Chen et al. 2015) assigns materials by simulated annealing over a factor-graph
energy; here the energy is the exact G of ``docs/formulation.md`` and the state is a complete
answer (per slot: theta, instance, one finish per part class).

**Start.** The greedy answer (:mod:`cpscene.baselines.greedy`), or a given answer (``start``, the
CP-SAT surrogate's answer under ``g3.matching = "extracted"``); the best state is never worse
than it, since the best is only replaced by a strictly better one.

**Moves** (one room, one slot chosen uniformly among the slots that can be present):

- ``instance`` (p = 0.3): another usable instance for a present slot; finishes of classes the
  old instance also had are kept, new classes get a uniform random finish;
- ``finish`` (p = 0.4): another finish for one part class of a present slot;
- ``theta`` (p = 0.2): theta +- 1 within the effective bounds; 0 -> 1 draws an instance and
  finishes uniformly, 1 -> 0 removes the slot;
- ``swap`` (p = 0.1): for a group pair of the room with both categories present and a class in
  common, exchange the two finishes of that class (falls back to ``finish`` when none).

A move whose result is over the room's occupation ceiling is rejected (never accepted); theta
bounds, required and forbidden categories and the footprint hold by construction.

**Acceptance and schedule.** Metropolis: accept a delta <= 0 always, a delta > 0 with
probability ``exp(-delta / T)``. ``T0`` is set from 200 random moves of the start state so that
the mean uphill delta is accepted with probability 1/2 (``T0 = mean(delta > 0) / ln 2``; fewer
samples when a clock-bounded run's time is up first). Geometric
cooling ``T <- alpha T`` with ``alpha = 0.95`` every ``moves_per_temp = max(100, 5 * slots)``
moves. When ``T < 1e-3 T0`` the search reheats from the best state to ``T0 / 2^k`` (k-th reheat).
The run stops at ``time_limit_s`` or after ``max_iterations`` moves, whichever comes first.

**Speed.** A move changes one room; only that room's part (``a_i``, ``D_i``) is recomputed
(``_fast``); G3 ``paper`` (``exp(-sum D)``) is recombined from cached room distances. The final
answer is re-scored with :func:`cpscene.verify.evaluate`.

**Seed.** All randomness comes from ``numpy.random.default_rng(seed)``; runs bounded by
``max_iterations`` (not by time) are reproducible.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cpscene.baselines._fast import FastProblem, RoomState
from cpscene.baselines.greedy import greedy_states
from cpscene.baselines.result import BaselineResult, IncumbentCallback, Tracker
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.verify import evaluate

ALPHA = 0.95
T_MIN_RATIO = 1e-3
P_INSTANCE, P_FINISH, P_THETA = 0.3, 0.4, 0.2  # swap: the rest (0.1)
T0_SAMPLES = 200


class _Rand:
    """Batched uniform draws from a numpy Generator (scalar Generator calls are slow)."""

    def __init__(self, seed: int) -> None:
        self.gen = np.random.default_rng(seed)
        self.buf = self.gen.random(8192).tolist()
        self.pos = 0

    def u(self) -> float:
        if self.pos >= len(self.buf):
            self.buf = self.gen.random(8192).tolist()
            self.pos = 0
        x: float = self.buf[self.pos]
        self.pos += 1
        return x

    def below(self, n: int) -> int:
        return min(int(self.u() * n), n - 1)


def _propose(fp: FastProblem, states: list[RoomState], movable: list[tuple[int, int]], rnd: _Rand) -> tuple[int, RoomState] | None:
    """A random neighbour (room index, new room state), or None for a null move."""
    r, i = movable[rnd.below(len(movable))]
    fr = fp.rooms[r]
    sd = fr.slots[i]
    st = states[r]
    t, j, fs = st.items[i]
    x = rnd.u()
    if t == 0:
        x = P_INSTANCE + P_FINISH  # only theta can move an absent slot
    new = st.copy()

    def random_finishes(jj: int) -> tuple[int, ...]:
        return tuple(rnd.below(len(fr.fnames[k])) for k in sd.cls[jj])

    if x < P_INSTANCE:
        if len(sd.insts) < 2:
            return None
        jj = rnd.below(len(sd.insts) - 1)
        jj = jj + 1 if jj >= j else jj
        old = dict(zip(sd.cls[j], fs, strict=True))
        nf = tuple(old[k] if k in old else rnd.below(len(fr.fnames[k])) for k in sd.cls[jj])
        new.items[i] = (t, jj, nf)
    elif x < P_INSTANCE + P_FINISH or (x >= P_INSTANCE + P_FINISH + P_THETA and not fr.pairs_of[i]):
        if not fs:
            return None
        pos = rnd.below(len(fs))
        n = len(fr.fnames[sd.cls[j][pos]])
        if n < 2:
            return None
        f = rnd.below(n - 1)
        f = f + 1 if f >= fs[pos] else f
        nfs = list(fs)
        nfs[pos] = f
        new.items[i] = (t, j, tuple(nfs))
    elif x < P_INSTANCE + P_FINISH + P_THETA:
        up = rnd.u() < 0.5
        if t >= sd.hi:
            up = False
        if t <= sd.lo:
            up = True
        if up and t >= sd.hi:
            return None
        if up:
            if t == 0:
                jj = rnd.below(len(sd.insts))
                new.items[i] = (1, jj, random_finishes(jj))
            else:
                new.items[i] = (t + 1, j, fs)
        else:
            if t <= sd.lo:
                return None
            new.items[i] = (t - 1, j, fs) if t > 1 else (0, 0, ())
    else:
        pi = fr.pairs_of[i][rnd.below(len(fr.pairs_of[i]))]
        a, b, _, _ = fr.pairs[pi]
        ta, ja, fa = st.items[a]
        tb, jb, fb = st.items[b]
        if ta <= 0 or tb <= 0 or a == b:
            return None
        ca, cb = fr.slots[a].cls[ja], fr.slots[b].cls[jb]
        shared = [k for k in ca if k in cb]
        if not shared:
            return None
        k = shared[rnd.below(len(shared))]
        xa, xb = ca.index(k), cb.index(k)
        if fa[xa] == fb[xb]:
            return None
        nfa, nfb = list(fa), list(fb)
        nfa[xa], nfb[xb] = fb[xb], fa[xa]
        new.items[a] = (ta, ja, tuple(nfa))
        new.items[b] = (tb, jb, tuple(nfb))
    if not fr.fits(new):
        return None
    return r, new


def solve_anneal(
    problem: Problem,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    on_incumbent: IncumbentCallback | None = None,
    max_iterations: int | None = None,
    start: Scene | None = None,
) -> BaselineResult:
    """Simulated annealing from the greedy answer, or from ``start`` when its choices are all in
    the usable domains (see the module docstring)."""
    tr = Tracker(on_incumbent)
    fp = FastProblem(problem)
    given = fp.states_from_scene(start) if start is not None else None
    states = given if given is not None else greedy_states(fp)[0]
    rnd = _Rand(seed)
    parts = [fr.parts(st) for fr, st in zip(fp.rooms, states, strict=True)]
    sum_a = sum(p[0] for p in parts)
    sum_d = sum(p[1] for p in parts)

    def total(sa: float, sd: float) -> float:
        return sa + (fp.mu3 * math.exp(-sd) if fp.paper else 0.0)

    cur = total(sum_a, sum_d)
    best_states = [s.copy() for s in states]
    tr.offer(cur, lambda: fp.scene(best_states))
    start_feasible = all(fr.fits(st) for fr, st in zip(fp.rooms, states, strict=True))
    movable = [(r, i) for r, fr in enumerate(fp.rooms) for i, sd in enumerate(fr.slots) if sd.hi >= 1 and sd.insts]
    iterations = 0
    deadline = tr.start + time_limit_s
    if movable and start_feasible:
        # T0 from the deltas of random moves of the start state (fewer when the time is up first)
        ups = []
        for n_sample in range(T0_SAMPLES):
            if (n_sample & 15) == 15 and max_iterations is None and time.perf_counter() >= deadline:
                break
            mv = _propose(fp, states, movable, rnd)
            if mv is None:
                continue
            r, ns = mv
            pa, pd, _ = fp.rooms[r].parts(ns)
            d = total(sum_a - parts[r][0] + pa, sum_d - parts[r][1] + pd) - cur
            if d > 0:
                ups.append(d)
        t0 = (sum(ups) / len(ups)) / math.log(2.0) if ups else 1e-3
        temp = t0
        per_temp = max(100, 5 * len(movable))
        reheats = 0
        in_temp = 0
        while True:
            if max_iterations is not None and iterations >= max_iterations:
                break
            if (iterations & 63) == 0 and time.perf_counter() >= deadline:
                break
            iterations += 1
            in_temp += 1
            if in_temp >= per_temp:
                in_temp = 0
                temp *= ALPHA
                if temp < T_MIN_RATIO * t0:
                    reheats += 1
                    # halve the restart temperature on every reheat, back to t0 after 30
                    # (2.0**reheats overflows a float after 1023 reheats on long runs)
                    temp = t0 / (2.0 ** (reheats % 30))
                    states = [s.copy() for s in best_states]
                    parts = [fr.parts(st) for fr, st in zip(fp.rooms, states, strict=True)]
                    sum_a = sum(p[0] for p in parts)
                    sum_d = sum(p[1] for p in parts)
                    cur = total(sum_a, sum_d)
            mv = _propose(fp, states, movable, rnd)
            if mv is None:
                continue
            r, ns = mv
            pr = fp.rooms[r].parts(ns)
            na = sum_a - parts[r][0] + pr[0]
            nd = sum_d - parts[r][1] + pr[1]
            new = total(na, nd)
            delta = new - cur
            if delta <= 0 or rnd.u() < math.exp(-delta / temp):
                states[r] = ns
                parts[r] = pr
                sum_a, sum_d, cur = na, nd, new
                if cur < tr.best - 1e-12:
                    best_states = [s.copy() for s in states]
                    tr.offer(cur, lambda snap=best_states: fp.scene(snap))  # type: ignore[misc]
    scene = fp.scene(best_states)
    ev = evaluate(problem, scene)
    t_end = tr.elapsed()
    tr.trace.append((t_end, ev.g, None))
    return BaselineResult(
        method="anneal",
        scene=scene,
        evaluation=ev,
        g_exact=ev.g,
        feasible=ev.feasible,
        time_s=t_end,
        iterations=iterations,
        lower_bound=None,
        status="feasible" if ev.feasible else "unknown",
        trace=tuple(tr.trace),
    )


__all__ = ["solve_anneal"]
