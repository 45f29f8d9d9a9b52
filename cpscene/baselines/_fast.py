"""A fast, index-based re-implementation of the exact objective for local-search baselines.

The greedy and simulated-annealing baselines score thousands of candidate answers; building a
:class:`~cpscene.scene.Scene` and calling :func:`cpscene.verify.evaluate` for each is too slow.
:class:`FastProblem` precomputes, per room, the usable instances of every slot (footprint fits
and a finish exists for every part class), their floor areas, the finish indices per class, the
colour-distance matrix ``M[target, finish]`` and the group pairs as index tables. A room's answer
is a :class:`RoomState` (per slot: theta, instance index, finish index per class of that
instance). :meth:`FastProblem.room_parts` returns the room's separable contribution ``a_i`` and
its palette distance ``D_i`` with the same formulas as ``docs/formulation.md``; the baselines
always report the final G with :func:`cpscene.verify.evaluate` (tests check both agree).

Hard constraints kept by construction: theta bounds (required categories have an effective
minimum of 1, forbidden ones a maximum of 0), instance among the usable candidates, one finish
of the right class per part class. The occupation ceiling is checked by :meth:`FastRoom.fits`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cpscene.problem import (
    CategorySlot,
    InstanceOption,
    Problem,
    RoomProblem,
    surface_reference,
    usable_instances,
)
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.verify import colour_distance, max_colour_distance, room_distances

#: tolerance of the occupation ceiling (the verifier's).
CEILING_TOL = 1e-12


def effective_bounds(room: RoomProblem, slot: CategorySlot, n_usable: int) -> tuple[int, int]:
    """(lo, hi) of theta after required, forbidden and the absence of usable instances.
    ``lo > hi`` means the slot cannot be satisfied."""
    lo, hi = slot.theta_min, slot.theta_max
    if slot.category in room.required:
        lo = max(lo, 1)
    if slot.category in room.forbidden or n_usable == 0:
        hi = 0
    return lo, hi


@dataclass
class SlotData:
    slot: CategorySlot
    lo: int
    hi: int
    insts: list[InstanceOption]
    #: floor area of each usable instance (0 for wall/ceiling objects).
    farea: list[float]
    #: class indices (into FastRoom.classes) of each usable instance.
    cls: list[tuple[int, ...]]
    #: visible surface (m2) of each usable instance per class, parallel to ``cls``.
    surf: list[tuple[float, ...]]


class FastRoom:
    def __init__(self, room: RoomProblem, problem: Problem) -> None:
        form = problem.formulation
        self.room = room
        self.classes: list[str] = sorted(room.finishes)
        cidx = {k: i for i, k in enumerate(self.classes)}
        #: per class: finish names.
        self.fnames: list[list[str]] = [[f.name for f in room.finishes[k]] for k in self.classes]
        # global finish colour index by finish name (verify keys used colours by name)
        names: list[str] = []
        colours = []
        for k in self.classes:
            for f in room.finishes[k]:
                if f.name not in names:
                    names.append(f.name)
                    colours.append(f.colour)
        gidx = {n: i for i, n in enumerate(names)}
        #: per class: global colour index of each finish.
        self.fglob: list[list[int]] = [[gidx[n] for n in fn] for fn in self.fnames]
        self.n_colours = len(names)
        self.colours = colours
        self.form = form
        #: matching = "extracted": D_i from the palette extracted from the room's surfaces,
        #: memoised per multiset of (colour, area).
        self.extracted = form.g3.matching == "extracted"
        self._d_memo: dict[tuple[tuple[int, float], ...], float] = {}
        t = room.target_palette
        self.mdist = np.array(
            [[colour_distance(tc, u, form) for u in colours] for tc in t], dtype=float
        ).reshape(len(t), len(colours))
        self.mmax = max_colour_distance(form)
        if form.g3.matching == "weighted":
            self.tweights = np.array([len(t) * tc.weight for tc in t], dtype=float)
        else:
            self.tweights = np.ones(len(t), dtype=float)
        self.d_empty = float(self.mmax * self.tweights.sum())
        #: m_u = min_t M(t, u) per colour, and the fidelity's factor fidelity * n_t / A_ref.
        self.mnear = self.mdist.min(axis=0) if len(t) else np.full(len(colours), self.mmax)
        self.fid = form.g3.fidelity * max(len(t), 1) / surface_reference(room)
        self.slots: list[SlotData] = []
        for s in room.categories:
            insts = usable_instances(room, s)
            lo, hi = effective_bounds(room, s, len(insts))
            surfs = [i.class_surfaces() for i in insts]
            self.slots.append(
                SlotData(
                    s, lo, hi, insts,
                    [i.area if i.floor else 0.0 for i in insts],
                    [tuple(cidx[k] for k in i.classes) for i in insts],
                    [tuple(sf[k] for k in i.classes) for i, sf in zip(insts, surfs, strict=True)],
                )
            )

        sidx = {s.category: i for i, s in enumerate(room.categories)}
        #: (slot a, slot b, weight, {(class a, class b): matrix[fa, fb]}).
        self.pairs: list[tuple[int, int, float, dict[tuple[int, int], np.ndarray]]] = []
        for gp in room.group_pairs:
            if gp.cat_a not in sidx or gp.cat_b not in sidx:
                continue
            tabs: dict[tuple[int, int], np.ndarray] = {}
            for (ka, kb), tab in gp.cost.items():
                if ka not in cidx or kb not in cidx:
                    continue
                ia, ib = cidx[ka], cidx[kb]
                m = np.zeros((len(self.fnames[ia]), len(self.fnames[ib])))
                pa = {n: j for j, n in enumerate(self.fnames[ia])}
                pb = {n: j for j, n in enumerate(self.fnames[ib])}
                for (fa, fb), v in tab.items():
                    if fa in pa and fb in pb:
                        m[pa[fa], pb[fb]] = v
                tabs[(ia, ib)] = m
            self.pairs.append((sidx[gp.cat_a], sidx[gp.cat_b], gp.weight, tabs))
        #: pairs touching each slot.
        self.pairs_of: list[list[int]] = [[] for _ in self.slots]
        for pi, (a, b, _, _) in enumerate(self.pairs):
            self.pairs_of[a].append(pi)
            if b != a:
                self.pairs_of[b].append(pi)
        self.limit = room.ceiling * room.area + CEILING_TOL * room.area
        n = max(len(problem.rooms), 1)
        w = form.weights
        self.c1 = w.mu1 / (2 * n)
        self.c2 = w.mu2
        self.paper = form.g3.variant == "paper"
        self.c3 = w.mu3 / n
        self.sigma3 = form.g3.sigma
        self.g1_sigma = room.sigma if form.g1.variant == "sigma" else 1.0

    # ------------------------------------------------------------ pieces
    def occupation_area(self, st: RoomState) -> float:
        return sum(t * self.slots[i].farea[j] for i, (t, j, _) in enumerate(st.items) if t > 0)

    def fits(self, st: RoomState) -> bool:
        return self.occupation_area(st) <= self.limit

    def parts(self, st: RoomState) -> tuple[float, float, float]:
        """(a_i, D_i, occupied area): a_i holds the fidelity share of G3, and the coverage share
        except for the paper variant."""
        area = 0.0
        used: set[int] = set()
        surface: dict[int, float] = {}
        fidelity = 0.0
        for i, (t, j, fs) in enumerate(st.items):
            if t <= 0:
                continue
            sd = self.slots[i]
            area += t * sd.farea[j]
            for k, f, sf in zip(sd.cls[j], fs, sd.surf[j], strict=True):
                u = self.fglob[k][f]
                used.add(u)
                surface[u] = surface.get(u, 0.0) + t * sf
                fidelity += t * sf * float(self.mnear[u])
        dev = (area / self.room.area - self.room.delta) / self.g1_sigma
        g2 = 0.0
        for a, b, wgt, tabs in self.pairs:
            ta, ja, fa = st.items[a]
            tb, jb, fb = st.items[b]
            if ta <= 0 or tb <= 0:
                continue
            ca = self.slots[a].cls[ja]
            cb = self.slots[b].cls[jb]
            c = 0.0
            for xa, ka in enumerate(ca):
                for xb, kb in enumerate(cb):
                    m = tabs.get((ka, kb))
                    if m is not None:
                        c += float(m[fa[xa], fb[xb]])
            g2 += wgt * c
        if self.extracted:
            d = self.extracted_distance(surface)
        else:
            d = float(self.mdist[:, sorted(used)].min(axis=1) @ self.tweights) if used else self.d_empty
        a_i = self.c1 * dev * dev + self.c2 * g2 + self.c3 * self.fid * fidelity
        if not self.paper:
            a_i += self.c3 * (1.0 - math.exp(-d / self.sigma3))
        return a_i, d, area


    def extracted_distance(self, surface: dict[int, float]) -> float:
        """The paper's M against the palette extracted from the room's surfaces (colour index ->
        visible m2), as :func:`cpscene.verify.room_distances` computes it; memoised."""
        key = tuple(sorted((u, round(a, 12)) for u, a in surface.items()))
        d = self._d_memo.get(key)
        if d is None:
            us = sorted(surface)
            d = room_distances(self.room.target_palette, [self.colours[u] for u in us],
                               [surface[u] for u in us], self.form)[1]
            if len(self._d_memo) > 100_000:
                self._d_memo.clear()
            self._d_memo[key] = d
        return d


@dataclass
class RoomState:
    """Per slot (theta, usable-instance index, finish index per class of the instance)."""

    items: list[tuple[int, int, tuple[int, ...]]]

    def copy(self) -> RoomState:
        return RoomState(list(self.items))


class FastProblem:
    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.rooms = [FastRoom(r, problem) for r in problem.rooms]
        self.paper = problem.formulation.g3.variant == "paper"
        self.mu3 = problem.formulation.weights.mu3

    def total(self, parts: Sequence[tuple[float, float, float]]) -> float:
        g = sum(p[0] for p in parts)
        if self.paper:
            g += self.mu3 * math.exp(-sum(p[1] for p in parts))
        return g

    def scene(self, states: Sequence[RoomState]) -> Scene:
        rooms = []
        for fr, st in zip(self.rooms, states, strict=True):
            pls = []
            for sd, (t, j, fs) in zip(fr.slots, st.items, strict=True):
                if t <= 0:
                    pls.append(Placement(sd.slot.category, 0, None, {}))
                    continue
                inst = sd.insts[j]
                fin = {fr.classes[k]: fr.fnames[k][f] for k, f in zip(sd.cls[j], fs, strict=True)}
                pls.append(Placement(sd.slot.category, t, inst.id, fin))
            rooms.append(RoomScene(fr.room.room_id, fr.room.list_id, tuple(pls)))
        return Scene(tuple(rooms))

    def states_from_scene(self, scene: Scene) -> list[RoomState] | None:
        """The index state of a scene whose choices are all in the usable domains, else None."""
        out = []
        for fr in self.rooms:
            rs = scene.room(fr.room.room_id)
            if rs is None:
                return None
            items: list[tuple[int, int, tuple[int, ...]]] = []
            for sd in fr.slots:
                p = rs.placement(sd.slot.category)
                if p is None or p.theta <= 0:
                    items.append((0, 0, ()))
                    continue
                ids = [i.id for i in sd.insts]
                if p.instance_id not in ids:
                    return None
                j = ids.index(p.instance_id)
                fs = []
                for k in sd.cls[j]:
                    name = p.finishes.get(fr.classes[k])
                    if name not in fr.fnames[k]:
                        return None
                    fs.append(fr.fnames[k].index(name))
                items.append((p.theta, j, tuple(fs)))
            out.append(RoomState(items))
        return out


__all__ = ["CEILING_TOL", "FastProblem", "FastRoom", "RoomState", "SlotData", "effective_bounds", "usable_instances"]
