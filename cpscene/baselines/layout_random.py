"""A ProcTHOR-style layout baseline: random rectangle sampling under the same rules.

For ``time_limit_s`` seconds: place the copies one by one, largest footprint first; for each,
draw up to ``tries`` random poses (a rotation, and a position on the layout grid; a copy that
stands against a wall draws a wall slot and a position along it, as ProcTHOR samples
rectangles along walls) and keep the first whose footprint is inside the room, off the other
footprints, off the door zones (and window zones, when taller than the sill) and whose
clearances are free; restart from scratch when a copy finds no pose. Every complete layout is
scored by the same verifier (``cpscene.layout.check``: every violation, reachability included)
and the relation cost of :func:`cpscene.layout.check.relation_cost`; the best valid layout wins.
"""

from __future__ import annotations

import dataclasses
import random
import time
from dataclasses import dataclass

from cpscene.layout.check import check_room, relation_cost
from cpscene.layout.result import HeuristicLayout
from cpscene.layout.spec import RoomSpec, build_spec
from cpscene.problem import RoomProblem
from cpscene.scene import Pose, RoomScene


@dataclass(frozen=True)
class RandomLayoutResult(HeuristicLayout):
    """A layout found by random sampling."""


Rect = tuple[int, int, int, int]


def _meet(a: Rect, b: Rect) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _fits(spec: RoomSpec, placed: list[Rect], box: Rect, zones: list[Rect], blocked: list[Rect],
          outside: list[Rect]) -> bool:
    """The box is on the grid, off the blocked floor and the placed boxes; its zones are inside
    the room and off the placed boxes (later copies are kept out of them by the check below)."""
    x0, y0, x1, y1 = box
    if x0 < 0 or y0 < 0 or x1 > spec.nx or y1 > spec.ny:
        return False
    if any(_meet(box, o) for o in blocked) or any(_meet(box, p) for p in placed):
        return False
    return all(0 <= z[0] and 0 <= z[1] and z[2] <= spec.nx and z[3] <= spec.ny
               and not any(_meet(z, o) for o in outside) and not any(_meet(z, p) for p in placed) for z in zones)


def random_layout(room: RoomProblem, rs: RoomScene, time_limit_s: float = 2.0, seed: int = 0, tries: int = 200,
                  grid: float = 0.05, max_attempts: int | None = None, settle_s: float | None = None) -> RandomLayoutResult:
    """The best valid layout found by random sampling within ``time_limit_s`` (see the module);
    ``max_attempts`` also caps the attempts (with a large time limit: the same inputs give the same
    layout); ``settle_s``: stop after that many seconds once a valid layout is found."""
    from cpscene.layout.mounted import place_mounted

    rng = random.Random(seed)
    spec = build_spec(room, rs, grid, reach=False)
    order = sorted(range(len(spec.items)), key=lambda i: -(spec.items[i].width * spec.items[i].depth))
    outside = [o.rect for o in spec.obstacles if o.kind == "outside"]
    t0 = time.perf_counter()
    best: tuple[float, tuple[Pose, ...], tuple[tuple[int, int, int], ...]] | None = None
    attempts = complete = valid = 0
    while time.perf_counter() - t0 < time_limit_s and (max_attempts is None or attempts < max_attempts):
        if best is not None and settle_s is not None and time.perf_counter() - t0 >= settle_s:
            break
        attempts += 1
        placed: list[tuple[int, int, int, int]] = []
        poses: list[Pose] = []
        grid_at: dict[int, tuple[int, int, int]] = {}
        ok = True
        for i in order:
            it = spec.items[i]
            blocked = [o.rect for o in spec.obstacles if o.kind in ("outside", "door")
                       or (o.kind == "window" and it.height > o.sill)]
            found = None
            for _ in range(tries):
                si = rng.randrange(len(it.shapes))
                s = it.shapes[si]
                if it.against_wall:
                    if not s.walls:
                        continue
                    w = rng.choice(s.walls)
                    along = rng.randint(w.lo, w.hi)
                    gx, gy = (w.value, along) if w.axis == "x" else (along, w.value)
                else:
                    if spec.nx - s.w < 0 or spec.ny - s.h < 0:
                        continue
                    gx, gy = rng.randint(0, spec.nx - s.w), rng.randint(0, spec.ny - s.h)
                box = (gx, gy, gx + s.w, gy + s.h)
                zones = [(gx + z[0], gy + z[1], gx + z[2], gy + z[3]) for z in (rng.choice(alts) for alts in s.zones)]
                if _fits(spec, placed, box, zones, blocked, outside):
                    found = (si, gx, gy, box)
                    break
            if found is None:
                ok = False
                break
            si, gx, gy, box = found
            placed.append(box)
            poses.append(spec.pose(i, si, gx, gy))
            grid_at[i] = (si, gx, gy)
        if not ok:
            continue
        complete += 1
        mounted, missing = place_mounted(spec, tuple(poses))
        if missing:
            continue
        trial = dataclasses.replace(rs, poses=tuple(poses) + mounted)
        if check_room(room, trial):
            continue
        valid += 1
        cost = relation_cost(room, trial)
        if best is None or cost < best[0]:
            best = (cost, trial.poses, tuple(grid_at[i] for i in range(len(spec.items))))
    return RandomLayoutResult(best[1] if best else (), best[0] if best else None, attempts, complete, valid,
                              time.perf_counter() - t0, best[2] if best else ())


__all__ = ["RandomLayoutResult", "random_layout"]
