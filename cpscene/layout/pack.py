"""A constructive layout: wall packing on the layout grid (pure geometry, numpy; no ortools).

The copies are placed one by one (against-wall copies first, then the free-standing ones, the
subjects of a relation after their targets, largest footprint first within each group). For
each copy every position of every rotation on the grid is tested at once (prefix sums over the
blocked cells): the box must be inside the room, off the door zones, the window zones (when
taller than the sill), the placed footprints and the clearance zones already chosen (unless its
category is exempt from them), on a wall slot when its category stands against a wall, and one
alternative of each of its clearance requirements must be inside the room and off the placed
footprints. Among the positions that pass, the copy takes the one that touches the most walls
and furniture (it keeps the free floor in one piece, so a person can walk through it) and lies
nearest to its relation's target, with a random perturbation that differs between attempts.
Every complete layout is scored by the verifier (``cpscene.layout.check.check_room``,
reachability included) and the relation cost; the best valid one wins. This finds layouts of
crowded rooms that random sampling (``cpscene.baselines.layout_random``) does not: a copy takes
the free spot if there is one, rather than one of a few hundred random draws.
"""

from __future__ import annotations

import dataclasses
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cpscene.layout import rules
from cpscene.layout.result import HeuristicLayout
from cpscene.layout.spec import RoomSpec, build_spec
from cpscene.problem import RoomProblem
from cpscene.scene import Pose, RoomScene


@dataclass(frozen=True)
class PackResult(HeuristicLayout):
    """A layout found by the constructive packing."""


#: per rotation, this many random feasible positions join a copy's candidates.
RANDOM_PICKS = 6
#: the reachability prune's grid is this many times finer than the layout grid.
FINE = 2


def _prefix(a: Any) -> Any:
    """Prefix sums with a zero row and column in front: s[i, j] = a[:i, :j].sum()."""
    s = np.zeros((a.shape[0] + 1, a.shape[1] + 1), dtype=np.int32)
    s[1:, 1:] = a.cumsum(0).cumsum(1)
    return s


def _free(s: Any, pad: int, px: int, py: int, ox: int, oy: int, w: int, h: int) -> Any:
    """For every position (x, y), 0 <= x < px, 0 <= y < py: whether the rectangle
    [x + ox, x + ox + w) x [y + oy, y + oy + h) holds no blocked cell (``s`` the prefix sums of a
    grid padded by ``pad`` blocked cells on every side)."""
    x0, y0 = ox + pad, oy + pad
    if x0 < 0 or y0 < 0 or x0 + px - 1 + w >= s.shape[0] or y0 + py - 1 + h >= s.shape[1]:
        return np.zeros((px, py), dtype=bool)
    if w <= 0 or h <= 0:
        return np.ones((px, py), dtype=bool)
    tot = (s[x0 + w:x0 + w + px, y0 + h:y0 + h + py] - s[x0:x0 + px, y0 + h:y0 + h + py]
           - s[x0 + w:x0 + w + px, y0:y0 + py] + s[x0:x0 + px, y0:y0 + py])
    return tot == 0


def _count(s: Any, pad: int, px: int, py: int, ox: int, oy: int, w: int, h: int) -> Any:
    x0, y0 = ox + pad, oy + pad
    return (s[x0 + w:x0 + w + px, y0 + h:y0 + h + py] - s[x0:x0 + px, y0 + h:y0 + h + py]
            - s[x0 + w:x0 + w + px, y0:y0 + py] + s[x0:x0 + px, y0:y0 + py])


def _order(spec: RoomSpec) -> list[int]:
    subjects = {i for r in spec.relations for i in r.subjects}
    return sorted(range(len(spec.items)), key=lambda i: (i in subjects, not spec.items[i].against_wall,
                                                         -(spec.items[i].width * spec.items[i].depth), i))


class _Packer:
    def __init__(self, spec: RoomSpec) -> None:
        self.spec = spec
        nx, ny = spec.nx, spec.ny
        self.pad = 2 + max([max(0, -r[0], -r[1], r[2] - s.w, r[3] - s.h) for it in spec.items for s in it.shapes
                            for alts in s.zones for r in alts] or [0])
        self.outside = np.zeros((nx, ny), dtype=bool)
        self.door = np.zeros((nx, ny), dtype=bool)
        self.windows: list[tuple[float, Any]] = []
        for o in spec.obstacles:
            x0, y0, x1, y1 = max(0, o.rect[0]), max(0, o.rect[1]), min(nx, o.rect[2]), min(ny, o.rect[3])
            if o.kind == "outside":
                self.outside[x0:x1, y0:y1] = True
            elif o.kind == "door":
                self.door[x0:x1, y0:y1] = True
            elif o.kind == "window":
                g = np.zeros((nx, ny), dtype=bool)
                g[x0:x1, y0:y1] = True
                self.windows.append((o.sill, g))
        self.relations = {i: r for r in spec.relations for i in r.subjects}
        self._reach_setup()

    def _reach_setup(self) -> None:
        """The grid version of the verifier's reachability (``cpscene.layout.check.reachability``),
        to prune the search: a disc of PASSAGE_WIDTH on the cells, the doors' entry cells, and per
        copy and rotation the bands beside its access sides where the disc's centre touches them."""
        from cpscene.catalog import load_catalog
        from cpscene.layout.spec import inward_normal

        spec, g = self.spec, self.spec.grid
        r = rules.PASSAGE_WIDTH / 2
        h = g / FINE  # the reachability grid: FINE x finer, the real footprints on it
        self.radius = r / h
        self.outside_fine = np.repeat(np.repeat(self.outside, FINE, 0), FINE, 1)
        self.entries: list[tuple[int, int]] = []
        for op in spec.openings:
            if op.kind != "door":
                continue
            n = inward_normal(spec.polygon, op.segment)
            (x0, y0), (x1, y1) = op.segment
            ex = (x0 + x1) / 2 + n[0] * (r + h) - spec.origin[0]
            ey = (y0 + y1) / 2 + n[1] * (r + h) - spec.origin[1]
            self.entries.append((min(FINE * spec.nx - 1, max(0, int(ex / h))),
                                 min(FINE * spec.ny - 1, max(0, int(ey / h)))))
        catalog = load_catalog()
        cats = set()
        for it in spec.items:
            try:
                cats.add(catalog.get(it.instance_id).category)
            except KeyError:
                cats.add(it.category)
        self.bands: list[list[list[tuple[int, int, int, int]]] | None] = []
        for it in spec.items:
            reqs = rules.clearances(it.category, it.width)
            seats = {e for q in reqs for e in q.exempt}
            if seats & cats:  # reached through a seat (the verifier's seats_of): not pruned on
                self.bands.append(None)
                continue
            sides = [sd for q in reqs for sd in q.sides] or list(rules.SIDES)
            per_shape = []
            for sh in it.shapes:
                out = []
                for side in dict.fromkeys(sides):
                    zx0, zy0, zx1, zy1 = rules.rotate_rect(rules.side_rect(side, it.width, it.depth, r + h),
                                                           sh.rotation)
                    out.append((int(np.floor((sh.centre[0] + zx0) / h)), int(np.floor((sh.centre[1] + zy0) / h)),
                                int(np.ceil((sh.centre[0] + zx1) / h)), int(np.ceil((sh.centre[1] + zy1) / h))))
                per_shape.append(out)
            self.bands.append(per_shape)

    def reachable(self, st: _State) -> bool:
        """Whether, on the grid, the disc reaches every door's entry and every placed copy's access
        side (placing more copies only takes floor away: a False here stays False)."""
        from scipy import ndimage

        spec = self.spec
        fx, fy = FINE * spec.nx, FINE * spec.ny
        free = np.zeros((fx + 2, fy + 2), dtype=bool)
        free[1:-1, 1:-1] = ~(self.outside_fine | st.real)
        # a disc of radius r centred on a cell's centre stays clear of the blocked cells
        centres = ndimage.distance_transform_edt(free)[1:-1, 1:-1] >= self.radius + 0.5 - 1e-9
        labels, n = ndimage.label(centres)
        if n == 0:
            return not st.at
        if self.entries:
            reached = set()
            for ex, ey in self.entries:
                near = labels[max(0, ex - 1):ex + 2, max(0, ey - 1):ey + 2]
                hit = set(int(v) for v in near.ravel() if v)
                if not hit:
                    return False
                reached |= hit
        else:
            sizes = np.bincount(labels.ravel())
            sizes[0] = 0
            reached = {int(np.argmax(sizes))}
        lut = np.zeros(n + 1, dtype=bool)
        lut[list(reached)] = True
        mask = lut[labels]
        for i, (si, x, y) in st.at.items():
            bands = self.bands[i]
            if bands is None:
                continue
            x, y = FINE * x, FINE * y
            if not any(mask[max(0, x + b[0]):max(0, min(fx, x + b[2])),
                            max(0, y + b[1]):max(0, min(fy, y + b[3]))].any() for b in bands[si]):
                return False
        return True

    def padded(self, grid: Any) -> Any:
        p = self.pad
        out = np.ones((grid.shape[0] + 2 * p, grid.shape[1] + 2 * p), dtype=bool)
        out[p:-p, p:-p] = grid
        return _prefix(out)

    def candidates(self, st: _State, i: int, noise: float, rng: random.Random
                   ) -> list[tuple[float, int, int, int, list[int]]]:
        """Positions (score, shape, x, y, chosen zone alternatives) of copy ``i`` in state ``st``,
        best first: per rotation the best-scored one, the ones furthest in each corner and
        RANDOM_PICKS random ones."""
        spec = self.spec
        it = spec.items[i]
        nx, ny = spec.nx, spec.ny
        block = self.outside | self.door | st.foot
        for sill, g in self.windows:
            if it.height > sill:
                block = block | g
        for exempt, g in st.zones.items():
            if it.category not in exempt:
                block = block | g
        sb = self.padded(block)
        solid = self.padded(self.outside | st.foot)
        zone_block: dict[frozenset[str], Any] = {}

        def zb(exempt: frozenset[str]) -> Any:
            if exempt not in zone_block:
                g = np.zeros((nx, ny), dtype=bool)
                for c, (x0, y0, x1, y1) in st.cats:
                    if c not in exempt:
                        g[x0:x1, y0:y1] = True
                zone_block[exempt] = self.padded(self.outside | g)
            return zone_block[exempt]

        found: list[tuple[float, int, int, int, list[int]]] = []
        for si, s in enumerate(it.shapes):
            px, py = nx - s.w + 1, ny - s.h + 1
            if px <= 0 or py <= 0 or (it.against_wall and not s.walls):
                continue
            ok = _free(sb, self.pad, px, py, 0, 0, s.w, s.h)
            if it.against_wall:
                wall = np.zeros((px, py), dtype=bool)
                for w in s.walls:
                    lo, hi = max(0, w.lo - w.slack), w.hi + w.slack
                    for v in range(w.value - w.slack, w.value + w.slack + 1):
                        if w.axis == "x" and 0 <= v < px:
                            wall[v, lo:min(py, hi + 1)] = True
                        elif w.axis == "y" and 0 <= v < py:
                            wall[lo:min(px, hi + 1), v] = True
                ok &= wall
            for q, alts in enumerate(s.zones):
                if not ok.any():
                    break
                z = zb(it.exempt[q])
                any_alt = np.zeros((px, py), dtype=bool)
                for r in alts:
                    any_alt |= _free(z, self.pad, px, py, r[0], r[1], r[2] - r[0], r[3] - r[1])
                ok &= any_alt
            if not ok.any():
                continue
            # the ring of cells around the box: how much of it is wall or furniture
            ring = (_count(solid, self.pad, px, py, -1, -1, s.w + 2, s.h + 2)
                    - _count(solid, self.pad, px, py, 0, 0, s.w, s.h)).astype(float) / (2 * (s.w + s.h) + 4)
            score = -ring
            rel = self.relations.get(i)
            if rel is not None:
                d = None
                for j in rel.targets:
                    if j not in st.boxes:
                        continue
                    a0, b0, a1, b1 = st.boxes[j]
                    xs = np.arange(px)[:, None]
                    ys = np.arange(py)[None, :]
                    gx = np.maximum(0, np.maximum(a0 - (xs + s.w), xs - a1))
                    gy = np.maximum(0, np.maximum(b0 - (ys + s.h), ys - b1))
                    dj = (gx + gy) * spec.grid
                    d = dj if d is None else np.minimum(d, dj)
                if d is not None:
                    score = score + 2.0 * np.abs(d - rel.relation.gap)
            if noise > 0:
                score = score + noise * np.random.default_rng(rng.randrange(1 << 30)).random((px, py))
            score = np.where(ok, score, np.inf)
            # the best position of this shape and the feasible positions pushed furthest into
            # each corner (the rest of the floor stays in one piece)
            xs, ys = np.nonzero(ok)
            picks = {int(np.argmin(score))}
            for key in (xs + ys, xs - ys, -xs + ys, -xs - ys):
                j = int(np.argmin(key))
                picks.add(int(xs[j]) * py + int(ys[j]))
            for _ in range(RANDOM_PICKS):  # and a few anywhere: the search's diversity
                j = rng.randrange(len(xs))
                picks.add(int(xs[j]) * py + int(ys[j]))
            for flat in sorted(picks):
                x, y = divmod(flat, py)
                chosen = []
                for q, alts in enumerate(s.zones):
                    z = zb(it.exempt[q])
                    chosen.append(next(a for a, r in enumerate(alts)
                                       if _free(z, self.pad, 1, 1, x + r[0], y + r[1], r[2] - r[0], r[3] - r[1])[0, 0]))
                found.append((float(score[x, y]), si, x, y, chosen))
        found.sort(key=lambda c: c[0])
        return found

    def place(self, st: _State, i: int, si: int, x: int, y: int, chosen: list[int]) -> _State:
        it = self.spec.items[i]
        s = it.shapes[si]
        nx, ny = self.spec.nx, self.spec.ny
        foot = st.foot.copy()
        foot[x:x + s.w, y:y + s.h] = True
        zones = {e: g.copy() for e, g in st.zones.items()}
        for q, a in enumerate(chosen):
            r = s.zones[q][a]
            g = zones.setdefault(it.exempt[q], np.zeros((nx, ny), dtype=bool))
            g[max(0, x + r[0]):max(0, x + r[2]), max(0, y + r[1]):max(0, y + r[3])] = True
        real = st.real.copy()
        h = self.spec.grid / FINE
        ex, ey = rules.extent(it.width, it.depth, s.rotation)
        cx, cy = s.centre
        real[FINE * x + int(np.floor((cx - ex / 2) / h + 1e-6)):FINE * x + int(np.ceil((cx + ex / 2) / h - 1e-6)),
             FINE * y + int(np.floor((cy - ey / 2) / h + 1e-6)):FINE * y + int(np.ceil((cy + ey / 2) / h - 1e-6))] = True
        return _State(foot, real, zones, (*st.cats, (it.category, (x, y, x + s.w, y + s.h))),
                      {**st.boxes, i: (x, y, x + s.w, y + s.h)}, {**st.at, i: (si, x, y)})

    def attempt(self, rng: random.Random, noise: float, accept: Callable[[list[tuple[int, int, int]]], bool],
                nodes: int = 400, k: int = 3, deadline: float | None = None
                ) -> tuple[list[tuple[int, int, int]] | None, int]:
        """A depth-first search over the copies in order, trying each copy's best positions (more
        for the first two), within ``nodes`` placements: the first complete layout that
        ``accept`` takes (the verifier), or None; and the number of complete layouts tried."""
        spec = self.spec
        order = _order(spec)
        left = [nodes]
        tried = [0]
        empty = _State(np.zeros((spec.nx, spec.ny), dtype=bool),
                       np.zeros((FINE * spec.nx, FINE * spec.ny), dtype=bool), {}, (), {}, {})

        def dfs(depth: int, st: _State) -> list[tuple[int, int, int]] | None:
            if depth == len(order):
                tried[0] += 1
                at = [st.at[i] for i in range(len(spec.items))]
                return at if accept(at) else None
            i = order[depth]
            # the large copies first, with more alternatives: their place decides the rest; a
            # position that leaves a placed copy or a door unreachable does not count
            width = 2 * k if depth < 2 else k
            for _, si, x, y, chosen in self.candidates(st, i, noise, rng):
                if width <= 0 or left[0] <= 0 or (deadline is not None and time.perf_counter() >= deadline):
                    return None
                left[0] -= 1
                nxt = self.place(st, i, si, x, y, chosen)
                if not self.reachable(nxt):
                    continue
                width -= 1
                got = dfs(depth + 1, nxt)
                if got is not None:
                    return got
            return None

        return dfs(0, empty), tried[0]


@dataclass(frozen=True)
class _State:
    #: every placed footprint; per exempt set the chosen clearance zones; the placed boxes.
    foot: Any
    #: the real footprints on the reachability grid (FINE x finer)
    real: Any
    zones: dict[frozenset[str], Any]
    cats: tuple[tuple[str, tuple[int, int, int, int]], ...]
    boxes: dict[int, tuple[int, int, int, int]]
    at: dict[int, tuple[int, int, int]]


def pack_layout(room: RoomProblem, rs: RoomScene, time_limit_s: float = 1.0, seed: int = 0, grid: float = 0.05,
                max_attempts: int | None = None, settle_s: float | None = None) -> PackResult:
    """The best valid constructive layout (see the module) found within ``time_limit_s``: the first
    attempt is greedy, later ones perturb the choice; ``max_attempts`` also caps the attempts (with
    a large time limit: the same inputs give the same layout); ``settle_s``: stop after that many
    seconds once a valid layout is found."""
    from cpscene.layout.check import check_room, relation_cost
    from cpscene.layout.mounted import place_mounted

    rng = random.Random(seed)
    spec = build_spec(room, rs, grid, reach=False)
    packer = _Packer(spec)
    t0 = time.perf_counter()
    best: tuple[float, tuple[Pose, ...], tuple[tuple[int, int, int], ...]] | None = None
    attempts = complete = valid = 0
    found: list[tuple[float, tuple[Pose, ...]]] = []

    def accept(placement: list[tuple[int, int, int]]) -> bool:
        poses = tuple(spec.pose(i, *placement[i]) for i in range(len(spec.items)))
        mounted, missing = place_mounted(spec, poses)
        if missing:
            return False
        trial = dataclasses.replace(rs, poses=poses + mounted)
        if check_room(room, trial):
            return False
        found.append((relation_cost(room, trial), trial.poses))
        return True

    while time.perf_counter() - t0 < time_limit_s and (max_attempts is None or attempts < max_attempts):
        if best is not None and settle_s is not None and time.perf_counter() - t0 >= settle_s:
            break
        noise = 0.0 if attempts == 0 else min(2.0, 0.1 * attempts)
        attempts += 1
        placement, tried = packer.attempt(rng, noise, accept, deadline=None if max_attempts is not None else t0 + time_limit_s)
        complete += tried
        if placement is None:
            continue
        valid += 1
        cost, poses = found[-1]
        if best is None or cost < best[0]:
            best = (cost, poses, tuple(placement))
    return PackResult(best[1] if best else (), best[0] if best else None, attempts, complete, valid,
                      time.perf_counter() - t0, best[2] if best else ())


__all__ = ["PackResult", "pack_layout"]
