"""The per-room layout model in CP-SAT (docs/arrangement.md).

Variables per copy ``i``: the lower-left cell ``(x_i, y_i)`` of its rounded box and one Boolean
per allowed rotation (exactly one is true). Per rotation an optional fixed-size interval on each
axis carries the footprint; ``AddNoOverlap2D`` keeps the footprints apart and off the fixed
obstacles (the floor outside the polygon, door zones). A window zone has its own
``AddNoOverlap2D`` with the copies taller than its sill. Every clearance requirement of a copy
picks one of its alternative zones, which must be free of every other copy's footprint (except
the exempt categories) and inside the room: one ``AddNoOverlap2D`` per (copy, requirement,
alternative) holding the zone and the other footprints. A copy of a category that stands
against a wall picks one wall slot of its rotation (its back on that wall). Identical copies are
ordered (symmetry breaking). The objective is the relations' soft cost in half-cells; costs are
reported in metres.

``no_good`` cuts an exact placement of a subset of copies (the reachability loop);
:func:`solve_layout` returns a :class:`LayoutOutcome`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ortools.sat.python.cp_model import CpModel, CpSolver

from cpscene.layout.rules import direction
from cpscene.layout.spec import RoomSpec, disjoint
from cpscene.scene import Pose

#: the cost (m) of a relation pair whose rotations disagree (``beside_head``).
ROTATION_MISMATCH_M = 1.0


@dataclass
class LayoutModel:
    spec: RoomSpec
    model: CpModel
    x: list[Any]
    y: list[Any]
    #: per copy, one Boolean per shape (rotation) of its spec.
    b: list[list[Any]]
    #: objective terms (coefficient, variable) in half-cells.
    objective: list[tuple[int, Any]] = field(default_factory=list)
    cuts: int = 0

    def decode(self, solver: CpSolver) -> tuple[Pose, ...]:
        out = []
        for i in range(len(self.spec.items)):
            s = next(k for k, v in enumerate(self.b[i]) if solver.boolean_value(v))
            out.append(self.spec.pose(i, s, int(solver.value(self.x[i])), int(solver.value(self.y[i]))))
        return tuple(out)

    def placement(self, solver: CpSolver) -> list[tuple[int, int, int]]:
        """(shape, x, y) of every copy in the solver's answer."""
        return [(next(k for k, v in enumerate(self.b[i]) if solver.boolean_value(v)), int(solver.value(self.x[i])),
                 int(solver.value(self.y[i]))) for i in range(len(self.spec.items))]

    def hint(self, placement: Sequence[tuple[int, int, int]]) -> None:
        """Hint CP-SAT with a placement (shape, x, y) of every copy (replacing earlier hints)."""
        self.model.clear_hints()
        for i, (s, gx, gy) in enumerate(placement):
            self.model.add_hint(self.x[i], gx)
            self.model.add_hint(self.y[i], gy)
            for k, v in enumerate(self.b[i]):
                self.model.add_hint(v, k == s)

    def no_good(self, assignment: Sequence[tuple[int, tuple[int, int, int]]]) -> None:
        """Forbid the copies ``i`` standing at (shape, x, y) all at once."""
        m = self.model
        lits = []
        for i, (s, gx, gy) in assignment:
            for var, val in ((self.x[i], gx), (self.y[i], gy)):
                eq = m.new_bool_var("")
                m.add(var == val).only_enforce_if(eq)
                m.add(var != val).only_enforce_if(~eq)
                lits.append(~eq)
            lits.append(~self.b[i][s])
        m.add_bool_or(lits)
        self.cuts += 1


def _and(m: CpModel, a: Any, b: Any) -> Any:
    v = m.new_bool_var("")
    m.add_bool_and([a, b]).only_enforce_if(v)
    m.add_bool_or([~a, ~b, v])
    return v


def build_layout_model(spec: RoomSpec) -> LayoutModel:
    m = CpModel()
    n = len(spec.items)
    xs, ys, bs = [], [], []
    fx: list[list[Any]] = []  # footprint intervals per copy (one per shape)
    fy: list[list[Any]] = []
    for it in spec.items:
        x = m.new_int_var(0, max(0, spec.nx - min(s.w for s in it.shapes)), f"x[{it.key}]")
        y = m.new_int_var(0, max(0, spec.ny - min(s.h for s in it.shapes)), f"y[{it.key}]")
        b = [m.new_bool_var(f"r[{it.key},{s.rotation}]") for s in it.shapes]
        m.add_exactly_one(b)
        ix, iy = [], []
        for s, lit in zip(it.shapes, b, strict=True):
            if s.w > spec.nx or s.h > spec.ny or (it.against_wall and not s.walls):
                m.add(lit == 0)
            m.add(x + s.w <= spec.nx).only_enforce_if(lit)
            m.add(y + s.h <= spec.ny).only_enforce_if(lit)
            ix.append(m.new_optional_fixed_size_interval_var(x, s.w, lit, ""))
            iy.append(m.new_optional_fixed_size_interval_var(y, s.h, lit, ""))
            if it.against_wall and s.walls:
                wl = [m.new_bool_var("") for _ in s.walls]
                m.add(sum(wl) == lit)
                for w, wv in zip(s.walls, wl, strict=True):
                    on_axis, across = (x, y) if w.axis == "x" else (y, x)
                    m.add(on_axis >= w.value - w.slack).only_enforce_if(wv)
                    m.add(on_axis <= w.value + w.slack).only_enforce_if(wv)
                    m.add(across >= w.lo).only_enforce_if(wv)
                    m.add(across <= w.hi).only_enforce_if(wv)
        xs.append(x)
        ys.append(y)
        bs.append(b)
        fx.append(ix)
        fy.append(iy)
    # fixed boxes in one AddNoOverlap2D must not overlap each other (two doors by a corner do, and
    # a door zone may reach into the floor outside): their union as disjoint rectangles
    blocked = disjoint([o.rect for o in spec.obstacles if o.kind in ("outside", "door")], spec.nx, spec.ny)
    ox = [m.new_fixed_size_interval_var(r[0], r[2] - r[0], "") for r in blocked]
    oy = [m.new_fixed_size_interval_var(r[1], r[3] - r[1], "") for r in blocked]
    m.add_no_overlap_2d([v for iv in fx for v in iv] + ox, [v for iv in fy for v in iv] + oy)
    for o in spec.obstacles:
        if o.kind != "window":
            continue
        tall = [i for i, it in enumerate(spec.items) if it.height > o.sill]
        if tall:
            wx = m.new_fixed_size_interval_var(o.rect[0], o.rect[2] - o.rect[0], "")
            wy = m.new_fixed_size_interval_var(o.rect[1], o.rect[3] - o.rect[1], "")
            m.add_no_overlap_2d([wx] + [v for i in tall for v in fx[i]], [wy] + [v for i in tall for v in fy[i]])
    outside = [(m.new_fixed_size_interval_var(o.rect[0], o.rect[2] - o.rect[0], ""),
                m.new_fixed_size_interval_var(o.rect[1], o.rect[3] - o.rect[1], ""))
               for o in spec.obstacles if o.kind == "outside"]  # disjoint by construction (outside_cells)
    for i, it in enumerate(spec.items):
        for q, exempt in enumerate(it.exempt):
            # one alternative per requirement is chosen and kept free: its zone (one optional interval
            # per shape and alternative, exactly one present) and the other copies' footprints share
            # one AddNoOverlap2D
            alts = len(it.shapes[0].zones[q])
            z = [m.new_bool_var(f"zone[{it.key},{q},{a}]") for a in range(alts)]
            m.add_exactly_one(z)
            others = [j for j, jt in enumerate(spec.items) if j != i and jt.category not in exempt]
            zx, zy = [], []
            for a in range(alts):
                for s, lit in zip(it.shapes, bs[i], strict=True):
                    r = s.zones[q][a]
                    p = _and(m, lit, z[a])
                    m.add(xs[i] + r[0] >= 0).only_enforce_if(p)
                    m.add(ys[i] + r[1] >= 0).only_enforce_if(p)
                    m.add(xs[i] + r[2] <= spec.nx).only_enforce_if(p)
                    m.add(ys[i] + r[3] <= spec.ny).only_enforce_if(p)
                    zx.append(m.new_optional_fixed_size_interval_var(xs[i] + r[0], r[2] - r[0], p, ""))
                    zy.append(m.new_optional_fixed_size_interval_var(ys[i] + r[1], r[3] - r[1], p, ""))
            m.add_no_overlap_2d(zx + [v for j in others for v in fx[j]] + [a_ for a_, _ in outside],
                                zy + [v for j in others for v in fy[j]] + [c for _, c in outside])
    # identical copies in order (their keys x * (ny + 1) + y differ: two boxes cannot share a corner)
    for i in range(n - 1):
        one, two = spec.items[i], spec.items[i + 1]
        if one.token == two.token and one.instance_id == two.instance_id:
            ka, kc = xs[i] * (spec.ny + 1) + ys[i], xs[i + 1] * (spec.ny + 1) + ys[i + 1]
            if all(s.w > 0 and s.h > 0 for s in one.shapes):
                m.add(ka < kc)
            else:  # zero-size boxes of a relaxation may coincide
                m.add(ka <= kc)
    lm = LayoutModel(spec, m, xs, ys, bs)
    if spec.corridors:
        _walkway(lm, fx, fy, outside)
    _relations(lm)
    if lm.objective:
        m.minimize(sum(c * v for c, v in lm.objective))
    return lm


def _walkway(lm: LayoutModel, fx: list[list[Any]], fy: list[list[Any]], outside: list[tuple[Any, Any]]) -> None:
    """A sufficient condition for reachability: ``spec.corridors`` rectangles at least
    PASSAGE_WIDTH wide in both directions, free of footprints and inside the room; every later one
    overlaps the first by a PASSAGE_WIDTH square, every door's entry square lies in one, and one
    access square of every copy lies in one. A disc of diameter PASSAGE_WIDTH then moves from any
    door through the rectangles to every copy's access side."""
    from cpscene.layout.rules import PASSAGE_WIDTH

    m, spec = lm.model, lm.spec
    P = int(round(PASSAGE_WIDTH / spec.grid + 0.4999))
    K = spec.corridors
    rects = []
    for k in range(K):
        x0, x1 = m.new_int_var(0, spec.nx, f"walk{k}.x0"), m.new_int_var(0, spec.nx, f"walk{k}.x1")
        y0, y1 = m.new_int_var(0, spec.ny, f"walk{k}.y0"), m.new_int_var(0, spec.ny, f"walk{k}.y1")
        sx, sy = m.new_int_var(P, max(P, spec.nx), f"walk{k}.w"), m.new_int_var(P, max(P, spec.ny), f"walk{k}.h")
        ix = m.new_interval_var(x0, sx, x1, "")
        iy = m.new_interval_var(y0, sy, y1, "")
        m.add_no_overlap_2d([ix] + [v for iv in fx for v in iv] + [a for a, _ in outside],
                            [iy] + [v for iv in fy for v in iv] + [c for _, c in outside])
        rects.append((x0, y0, x1, y1))
        if k:  # a chain: each overlaps the one before by a PASSAGE_WIDTH square (an L, a U, a zigzag)
            a0, b0, a1, b1 = rects[k - 1]
            for lo_k, hi_k, lo_0, hi_0 in ((x0, x1, a0, a1), (y0, y1, b0, b1)):
                olo = m.new_int_var(0, max(spec.nx, spec.ny), "")
                ohi = m.new_int_var(0, max(spec.nx, spec.ny), "")
                m.add(olo >= lo_k)
                m.add(olo >= lo_0)
                m.add(ohi <= hi_k)
                m.add(ohi <= hi_0)
                m.add(ohi - olo >= P)

    def inside(r: tuple[Any, Any, Any, Any], k: int, enf: list[Any]) -> None:
        x0, y0, x1, y1 = rects[k]
        m.add(r[0] >= x0).only_enforce_if(enf)
        m.add(r[1] >= y0).only_enforce_if(enf)
        m.add(r[2] <= x1).only_enforce_if(enf)
        m.add(r[3] <= y1).only_enforce_if(enf)

    for d, e in enumerate(spec.entries):
        pick = [m.new_bool_var(f"door{d}@walk{k}") for k in range(K)]
        m.add_exactly_one(pick)
        for k in range(K):
            inside(e, k, [pick[k]])
    for i, it in enumerate(spec.items):
        n_sq = len(it.shapes[0].access)
        if not n_sq:
            continue
        sq = [m.new_bool_var(f"access[{it.key},{a}]") for a in range(n_sq)]
        m.add_exactly_one(sq)
        on = [m.new_bool_var(f"access[{it.key}]@walk{k}") for k in range(K)]
        m.add_exactly_one(on)
        for s, lit in zip(it.shapes, lm.b[i], strict=True):
            for a, r in enumerate(s.access):
                box = (lm.x[i] + r[0], lm.y[i] + r[1], lm.x[i] + r[2], lm.y[i] + r[3])
                for k in range(K):
                    inside(box, k, [lit, sq[a], on[k]])


def _relations(lm: LayoutModel) -> None:
    m, spec = lm.model, lm.spec
    big = 2 * (spec.nx + spec.ny) + 4
    half = 2.0 / spec.grid  # half-cells per metre

    def ext(i: int, axis: int) -> Any:
        return sum((s.w if axis == 0 else s.h) * v for s, v in zip(spec.items[i].shapes, lm.b[i], strict=True))

    def lo(i: int, axis: int) -> Any:
        return lm.x[i] if axis == 0 else lm.y[i]

    def centre2(i: int, axis: int) -> Any:  # twice the box centre, in cells
        return 2 * lo(i, axis) + ext(i, axis)

    def pos(name: str) -> Any:
        return m.new_int_var(0, 4 * big, name)

    for rs in spec.relations:
        rel = rs.relation
        w = max(1, int(round(rel.weight * 10)))
        gaps = rs.gaps or tuple(rel.gap for _ in rs.targets)
        for i in rs.subjects:
            tg = [(j, g) for j, g in zip(rs.targets, gaps, strict=True) if j != i]
            if not tg:
                continue
            assign: list[Any] = [m.new_bool_var("") for _ in tg] if len(tg) > 1 else [None]
            if len(tg) > 1:
                m.add_exactly_one(assign)
            for (j, g), a in zip(tg, assign, strict=True):
                target_gap = int(round(g * half))
                enf = [] if a is None else [a]
                cost = pos(f"cost[{spec.items[i].key}->{spec.items[j].key}]")
                lm.objective.append((w, cost))
                if rel.kind == "beside_head":
                    gx, gy = pos(""), pos("")
                    for g, axis in ((gx, 0), (gy, 1)):
                        m.add(g >= 2 * (lo(i, axis) - lo(j, axis) - ext(j, axis)))
                        m.add(g >= 2 * (lo(j, axis) - lo(i, axis) - ext(i, axis)))
                    m.add(cost >= gx + gy - target_gap).only_enforce_if(enf)
                if rel.kind == "at":
                    # the subject's front faces the target across a gap of about ``gap`` and its box lies
                    # within the target's span across that direction
                    for s, lit in zip(spec.items[i].shapes, lm.b[i], strict=True):
                        fx, fy = direction(s.rotation, "front")
                        axis = 0 if fx else 1
                        other = 1 - axis
                        if (fx or fy) < 0:
                            gap = 2 * (lo(i, axis) - lo(j, axis) - ext(j, axis))
                        else:
                            gap = 2 * (lo(j, axis) - lo(i, axis) - ext(i, axis))
                        over_lo = pos("")
                        over_hi = pos("")
                        m.add(over_lo >= 2 * (lo(j, other) - lo(i, other))).only_enforce_if([lit, *enf])
                        m.add(over_hi >= 2 * (lo(i, other) + ext(i, other) - lo(j, other) - ext(j, other)))\
                            .only_enforce_if([lit, *enf])
                        for expr in (gap - target_gap, target_gap - gap):
                            m.add(cost >= expr + over_lo + over_hi).only_enforce_if([lit, *enf])
                elif rel.kind == "beside_head":
                    same = []
                    for si, li in zip(spec.items[i].shapes, lm.b[i], strict=True):
                        for sj, lj in zip(spec.items[j].shapes, lm.b[j], strict=True):
                            if si.rotation != sj.rotation:
                                continue
                            e = _and(m, li, lj)
                            same.append(e)
                            bx, by = direction(si.rotation, "back")
                            axis = 0 if bx else 1
                            sign = bx or by
                            back_i = 2 * lo(i, axis) + (2 * ext(i, axis) if sign > 0 else 0)
                            back_j = 2 * lo(j, axis) + (2 * ext(j, axis) if sign > 0 else 0)
                            dev = pos("")
                            m.add(dev >= back_i - back_j).only_enforce_if([e, *enf])
                            m.add(dev >= back_j - back_i).only_enforce_if([e, *enf])
                            lm.objective.append((w, dev))
                    mismatch = m.new_bool_var("")
                    m.add_bool_or([*same, mismatch] + ([~a] if a is not None else []))
                    lm.objective.append((w * int(round(ROTATION_MISMATCH_M * half)), mismatch))
                elif rel.kind == "in_front":
                    for sj, lj in zip(spec.items[j].shapes, lm.b[j], strict=True):
                        fx, fy = direction(sj.rotation, "front")
                        axis = 0 if fx else 1
                        other = 1 - axis
                        sign = fx or fy
                        # the gap between the target's front side and the subject's facing side
                        if sign < 0:
                            gap = 2 * (lo(j, axis) - lo(i, axis) - ext(i, axis))
                        else:
                            gap = 2 * (lo(i, axis) - lo(j, axis) - ext(j, axis))
                        lat = centre2(i, other) - centre2(j, other)
                        for expr in (gap - target_gap, target_gap - gap):
                            m.add(cost >= expr + lat).only_enforce_if([lj, *enf])
                            m.add(cost >= expr - lat).only_enforce_if([lj, *enf])
                elif rel.kind == "facing":
                    for k, t in ((i, j), (j, i)):
                        for s, lit in zip(spec.items[k].shapes, lm.b[k], strict=True):
                            fx, fy = direction(s.rotation, "front")
                            d = fx * (centre2(t, 0) - centre2(k, 0)) + fy * (centre2(t, 1) - centre2(k, 1))
                            m.add(cost >= -d).only_enforce_if([lit, *enf])


@dataclass(frozen=True)
class LayoutOutcome:
    #: OPTIMAL, FEASIBLE, INFEASIBLE, UNKNOWN or MODEL_INVALID (CP-SAT's names).
    status: str
    poses: tuple[Pose, ...] = ()
    #: the relations' soft cost and CP-SAT's bound on it (m).
    cost: float | None = None
    bound: float | None = None
    time_s: float = 0.0
    placement: tuple[tuple[int, int, int], ...] = ()


def solve_layout(lm: LayoutModel, time_limit_s: float, workers: int = 1, seed: int = 0,
                 deterministic: bool = False) -> LayoutOutcome:
    """Solve ``lm`` (its cuts included) within ``time_limit_s`` (``deterministic``: one worker and
    a deterministic time limit of ``time_limit_s``, so the same inputs give the same layout)."""
    from cpscene.models.cpsat import SolverSetup, make_solver, solve_interruptibly, status_name

    # cpscene's solver conventions (CP-SAT's SIGINT handler off, the 9.15 presolve workaround);
    # Ctrl-C stops this search and keeps its best layout (solve_interruptibly)
    solver = make_solver(SolverSetup(time_limit_s=float(time_limit_s), det_time_limit=None, rel_gap=0.0,
                                     abs_gap=0.0, workers=int(workers), seed=int(seed), deterministic=deterministic,
                                     presolve=True, log=False, linearization_level=1))
    t0 = time.perf_counter()
    code, _interrupted = solve_interruptibly(solver, lm.model)
    st = status_name(code)
    dt = time.perf_counter() - t0
    if st not in ("OPTIMAL", "FEASIBLE"):
        return LayoutOutcome(st, time_s=dt)
    per_m = 2.0 / lm.spec.grid * 10
    return LayoutOutcome(st, lm.decode(solver), float(solver.objective_value) / per_m if lm.objective else 0.0,
                         float(solver.best_objective_bound) / per_m if lm.objective else 0.0, dt,
                         tuple(lm.placement(solver)))


__all__ = ["LayoutModel", "LayoutOutcome", "build_layout_model", "solve_layout"]
