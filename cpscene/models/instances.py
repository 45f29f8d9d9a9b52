"""The instance-selection CP-SAT model (docs/formulation.md, docs/solver.md).

``build_instance_model(problem)`` encodes the exact objective ``G = mu1 G1 + mu2 G2 + mu3 G3``
as one integer objective in units of ``1 / scale`` of G. Every term's integer surrogate is
tabulated over its whole integer domain when the model is built, and its worst-case absolute
difference from the exact term (over every answer, including the rounding of the inputs) is
recorded in ``InstanceModel.errors``; so for every feasible answer ``x``

    |objective(x) / scale - G(x)| <= sum(errors.values())

and ``CP-SAT bound / scale - total error`` is a lower bound on the exact optimum.

The room block builder (:class:`RoomBlock`) takes an optional activation literal, so the
joint model (``cpscene.models.joint``) reuses it once per (room, list option).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cpscene.formulation import Formulation
from cpscene.models.cpsat import CpModel, CpSolver, model_fingerprint
from cpscene.models.pwl import (
    _g3_breakpoints,
    paper_envelope,
    paper_tangent,
    segment_line,
    segment_values,
    upper_envelope,
)
from cpscene.models.scale import Refinement, choose_scale
from cpscene.problem import (
    CategorySlot,
    Colour,
    InstanceOption,
    Problem,
    RoomProblem,
    surface_reference,
    usable_instances,
)
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.verify import (
    colour_distance,
    max_colour_distance,
    nearest_target_distance,
    prime_colour_distances,
)

#: fine sub-grid of the occupation sum (units per G1 resolution unit).
OCC_FINE = 100
#: resolution of the (relaxed or strict) occupation ceiling constraint.
CEILING_RES = 1_000_000
#: palette distances are rounded to units of 1 / (g3.resolution * G3_FINE).
G3_FINE = 10
#: under a Refinement, a room's palette distance window holds at most this many units.
REFINED_DISTANCE_UNITS = 200_000
#: under a Refinement with a cap, a room's fine occupation-deviation window holds at most this many units.
REFINED_OCC_UNITS = 2_000_000
#: G1 windows of more fine units than this get their error bounds in closed form, not over a grid.
G1_GRID_UNITS = 20_000
#: offer one instance per group of interchangeable candidates (docs/solver.md, "Interchangeable
#: instances"); the benchmark switches it off for comparison.
MERGE_INTERCHANGEABLE = True
#: the palette fidelity's CP-SAT encoding (docs/solver.md, "Palette fidelity"): "finish" (the
#: enforced costs with the cheapest-finish cut and the finish-aware cut), "cut" (without the
#: finish-aware cut, the encoding before) or "product" (per instance and finish the copies in that
#: finish); the benchmark switches it for comparison.
FIDELITY_ENCODING = "finish"


def interchangeable_groups(room: RoomProblem, cands: Sequence[InstanceOption], form: Formulation,
                           merge: bool = True, occ_fine: int = OCC_FINE) -> list[list[InstanceOption]]:
    """The usable candidates grouped by everything the model reads of an instance: its set of
    part classes, its floor flag and (floor-standing only) its integer area coefficients in the
    relaxed and strict ceiling and in the G1 occupation sum. The first member of a group (smallest
    area, then id) is its representative; groups are in the order of their first candidate."""
    rf = form.g1.resolution * occ_fine
    groups: dict[tuple[Any, ...], list[InstanceOption]] = {}
    for i in cands:
        key: tuple[Any, ...] = (frozenset(i.classes), bool(i.floor))
        if i.floor and room.area > 0:
            key += (int(math.floor(CEILING_RES * i.area / room.area)), int(math.ceil(CEILING_RES * i.area / room.area)),
                    int(round(rf * i.area / room.area)))
        if form.g3.fidelity > 0 and form.weights.mu3 > 0:
            # the palette fidelity reads each class's visible surface (to 1 cm2; the error of
            # sharing the representative's coefficient is part of the stated G3 error)
            key += tuple(sorted((k, round(a, 4)) for k, a in i.class_surfaces().items()))
        if form.coherent:
            key += (i.family_id,)  # G4 reads the family
        if not merge:
            key += (i.id,)
        groups.setdefault(key, []).append(i)
    return [sorted(g, key=lambda i: (i.area, i.id)) for g in groups.values()]


@dataclass
class SlotVars:
    slot: CategorySlot
    #: the offered instances (one representative per interchangeable group).
    cands: list[InstanceOption]
    present: Any
    theta: Any
    x: list[Any]
    n: list[Any]
    #: class -> finish name -> Boolean.
    y: dict[str, dict[str, Any]]
    #: the interchangeable group of every offered instance (all usable candidates).
    groups: list[list[InstanceOption]] = field(default_factory=list)

    def group_of(self, instance_id: str) -> int | None:
        """Index of the offered instance whose group holds ``instance_id`` (None: not usable)."""
        for j, g in enumerate(self.groups or [[i] for i in self.cands]):
            if any(i.id == instance_id for i in g):
                return j
        return None


@dataclass
class RoomBlock:
    room: RoomProblem
    active: Any
    slots: list[SlotVars]
    #: (integer coefficient, variable) objective terms.
    objective: list[tuple[int, Any]] = field(default_factory=list)
    #: worst-case absolute error (G units) per term of this block.
    errors: dict[str, float] = field(default_factory=dict)
    #: worst-case amount by which the surrogate can exceed the exact term (the lower-bound slack).
    over: dict[str, float] = field(default_factory=dict)
    #: integer palette distance D_i (expression) and its upper bound / rounding error (D units).
    distance: Any = 0
    distance_max: int = 0
    distance_error: float = 0.0
    #: distance units per G3_FINE-th of the resolution (G3_FINE, or finer under a Refinement).
    g3_fine: int = G3_FINE


class Builder:
    """Builds room blocks into one CpModel with a shared scale and decode registry."""

    def __init__(self, model: CpModel, form: Formulation, n_rooms: int, scale: int, strict_ceiling: bool = False,
                 refine: Refinement | None = None) -> None:
        self.m = model
        self.form = form
        self.n_rooms = max(1, n_rooms)
        self.S = scale
        self.strict = strict_ceiling
        self.merge = MERGE_INTERCHANGEABLE
        self.refine = refine
        self.occ_fine = OCC_FINE * (refine.occ_fine if refine is not None else 1)
        # the paper variant's tangent slopes are integers per distance unit: a finer distance
        # would round them away, so its distances keep their resolution
        corrected = form.g3.variant == "corrected"
        self.g3_fine = G3_FINE * (refine.fine if refine is not None and corrected else 1)
        self.tracked: list[Any] = []
        self._index: dict[int, int] = {}

    def track(self, v: Any) -> int:
        key = id(v)
        if key not in self._index:
            self._index[key] = len(self.tracked)
            self.tracked.append(v)
        return self._index[key]

    # ------------------------------------------------------------ structure
    def room_block(self, room: RoomProblem, active: Any = None) -> RoomBlock:
        m = self.m
        act: Any = 1 if active is None else active
        rid = room.room_id
        slots: list[SlotVars] = []
        self.occ_fine = self._occ_fine_for(room)
        for s in room.categories:
            groups = interchangeable_groups(room, usable_instances(room, s), self.form, self.merge, self.occ_fine)
            cands = [g[0] for g in groups]
            c = s.category
            tmax = s.theta_max if cands else 0
            theta = m.new_int_var(0, max(0, tmax), f"theta[{rid},{c}]")
            present = m.new_bool_var(f"present[{rid},{c}]")
            x = [m.new_bool_var(f"x[{rid},{c},{i.id}]") for i in cands]
            m.add(sum(x) == present)
            m.add(theta <= tmax * present)
            m.add(theta >= present)
            if s.theta_min > 0:
                m.add(theta >= s.theta_min * act)
            if active is not None:
                m.add_implication(present, active)
            elif s.theta_min > 0:
                m.add(present == 1)
            n: list[Any] = []
            if any(i.floor for i in cands) or (cands and self.form.g3.fidelity > 0 and self.form.weights.mu3 > 0):
                if len(cands) == 1:
                    n = [theta]
                else:
                    n = [m.new_int_var(0, tmax, f"n[{rid},{c},{i.id}]") for i in cands]
                    for xi, ni in zip(x, n, strict=True):
                        m.add(ni <= tmax * xi)
                        m.add(ni >= xi)
                    m.add(sum(n) == theta)
            y: dict[str, dict[str, Any]] = {}
            for k in sorted({k for i in cands for k in i.classes}):
                has = [xi for xi, i in zip(x, cands, strict=True) if k in i.classes]
                y[k] = {f.name: m.new_bool_var(f"y[{rid},{c},{k},{f.name}]") for f in room.finishes.get(k, ())}
                m.add(sum(y[k].values()) == sum(has))
            for v in (theta, present, *x, *[yy for d in y.values() for yy in d.values()]):
                self.track(v)
            slots.append(SlotVars(s, cands, present, theta, x, n, y, groups))
        present_of = {sv.slot.category: sv.present for sv in slots}
        for a, b in room.exclusive:  # size variants the corpus does not show in one room
            if a in present_of and b in present_of:
                m.add(present_of[a] + present_of[b] <= 1)
        block = RoomBlock(room, active, slots)
        self._ceiling(block)
        self._g1(block)
        self._g2(block)
        self._palette(block)
        return block

    def _floor_terms(self, block: RoomBlock, res: int, rounder: Any) -> tuple[list[tuple[int, Any]], float]:
        """(coefficient, count) pairs of the occupation sum at ``res`` units per 1.0, and the
        worst-case rounding error of the sum (in those units)."""
        room = block.room
        terms: list[tuple[int, Any]] = []
        err = 0.0
        for sv in block.slots:
            worst = 0.0
            for g, ni in zip(sv.groups, sv.n, strict=False):
                i = g[0]
                if not i.floor or room.area <= 0:
                    continue
                a = int(rounder(res * i.area / room.area))
                # the group's members share the coefficient; the error covers all of them
                worst = max(worst, max(abs(a - res * j.area / room.area) for j in g))
                if a:
                    terms.append((a, ni))
            err += sv.slot.theta_max * worst
        return terms, err

    def _ceiling(self, block: RoomBlock) -> None:
        room = block.room
        rounder = math.ceil if self.strict else math.floor
        terms, _ = self._floor_terms(block, CEILING_RES, rounder)
        if terms:
            self.m.add(sum(a * v for a, v in terms) <= math.floor(CEILING_RES * room.ceiling + 1e-9))

    # ----------------------------------------------------------------- G1
    def _g1(self, block: RoomBlock) -> None:
        m, form, room = self.m, self.form, block.room
        if form.weights.mu1 == 0:
            block.errors["G1"] = block.over["G1"] = 0.0
            return
        R = form.g1.resolution
        K = self.occ_fine
        Rf = R * K
        terms, err_f = self._floor_terms(block, Rf, round)
        t_f = round(Rf * room.delta)
        err_f += abs(t_f - Rf * room.delta)
        omax = sum(a * sv.slot.theta_max for sv in block.slots for a, i in
                   [(round(Rf * i.area / room.area), i) for i in sv.cands if i.floor and room.area > 0])
        omax_ceil = math.ceil(Rf * room.ceiling + 0.5 * sum(sv.slot.theta_max for sv in block.slots)) + 1
        omax = min(omax, omax_ceil) if omax else 0
        rid = room.room_id
        occ = sum(a * v for a, v in terms) if terms else 0
        sig2 = room.sigma**2 if form.g1.variant == "sigma" else 1.0
        w = form.weights.mu1 / (2 * self.n_rooms) / (R * R * sig2)  # G units per (R units)^2
        alpha = self.S * w
        enforce = [block.active] if block.active is not None else []
        if form.g1.encoding == "tangents":
            self._g1_tangents(block, occ, t_f, omax, err_f, w, enforce)
            return
        lo = math.floor((0 - t_f) / K - 0.5) - 1
        hi = math.ceil((omax - t_f) / K + 0.5) + 1
        dev = m.new_int_var(lo, hi, f"dev[{rid}]")
        m.add(K * dev >= occ - t_f - K // 2)
        m.add(K * dev <= occ - t_f + K // 2)
        E = 0.5 + err_f / K
        u = np.arange(lo, hi + 1, dtype=np.float64)
        enc = form.g1.encoding
        if enc == "product":
            sqmax = max(lo * lo, hi * hi)
            sq = m.new_int_var(0, sqmax, f"sq[{rid}]")
            m.add_multiplication_equality(sq, [dev, dev])
            q = int(max(1, min(10**6, (2**28) // max(1, int(alpha * sqmax) + 1))))
            N = round(alpha * q)
            Y = np.maximum(0, np.ceil((N * u * u - (q - 1)) / q))
            y = m.new_int_var(0, int(Y.max()) + 1, f"g1[{rid}]")
            ct = m.add(q * y >= N * sq - (q - 1))
            if enforce:
                ct.only_enforce_if(*enforce)
        else:
            if True:  # coarse: true tangents at 0, +-1, +-2, +-4, ... and the ends
                pts = {0, lo, hi}
                p = 1
                while p <= max(-lo, hi):
                    pts.update({p, -p})
                    p *= 2
                lines = [(round(2 * alpha * k), math.floor(-alpha * k * k)) for k in sorted(pts) if lo <= k <= hi]
            Y = np.zeros_like(u)
            for sl, ic in lines:
                Y = np.maximum(Y, sl * u + ic)
            y = m.new_int_var(0, int(Y.max()) + 1, f"g1[{rid}]")
            for sl, ic in lines:
                ct = m.add(y >= int(sl) * dev + int(ic))
                if enforce:
                    ct.only_enforce_if(*enforce)
        block.objective.append((1, y))
        self._g1_errors(block, Y, u - E, u + E, w)

    def _g1_errors(self, block: RoomBlock, Y: Any, lo_x: Any, hi_x: Any, w: float) -> None:
        """G1's worst-case error and lower-bound slack: the surrogate ``Y`` (objective units) at
        each grid point against ``w * dev^2`` for every exact deviation in ``[lo_x, hi_x]``
        (coarse units)."""
        minsq = np.where((lo_x <= 0) & (hi_x >= 0), 0.0, np.minimum(lo_x * lo_x, hi_x * hi_x))
        maxsq = np.maximum(lo_x * lo_x, hi_x * hi_x)
        over = Y / self.S - w * minsq
        under = w * maxsq - Y / self.S
        block.errors["G1"] = float(np.maximum(np.abs(over), np.abs(under)).max()) * (1 + 1e-9) + 1e-12
        block.over["G1"] = max(0.0, float(over.max())) * (1 + 1e-9) + 1e-12

    def _g1_tangents(self, block: RoomBlock, occ: Any, t_f: int, omax: int, err_f: float, w: float,
                     enforce: list[Any]) -> None:
        """Exact-at-grid-points encoding on the fine occupation: for every pair of consecutive
        coarse points k, k+1 (units 1 / g1.resolution) the secant of F(k) = round(alpha k^2),
        written in fine units (OCC_FINE per coarse unit): ``K y >= K F(k) + (F(k+1) - F(k)) (dev_f - K k)``.
        Between grid points the secant exceeds the parabola by at most alpha / 4."""
        m, K = self.m, self.occ_fine
        rid = block.room.room_id
        alpha = self.S * w
        lof, hif = -t_f, omax - t_f
        cap = self._cap(block)
        if cap is not None and w > 0:
            # w * dev^2 <= g_cap at an optimum (coarse units), widened by the input rounding
            reach = K * math.sqrt(cap / w) + err_f + 1
            lo_c, hi_c = max(lof, -math.ceil(reach)), min(hif, math.ceil(reach))
            if lo_c < hi_c:
                lof, hif = lo_c, hi_c
        klo, khi = math.floor(lof / K), math.ceil(hif / K)
        if khi <= klo:
            khi = klo + 1
        ks = np.arange(klo, khi + 1, dtype=np.float64)
        F = np.round(alpha * ks * ks)
        ds = (F[1:] - F[:-1]).astype(np.int64)
        cs = (K * F[:-1] - ds * K * ks[:-1]).astype(np.int64)
        if err_f > 0:
            # the exact deviation lies within err_f fine units of devf: every secant moves that far
            # towards the parabola's minimum (its intercept lowered by |slope| * err_f), so the
            # surrogate stays under the exact G1 for every deviation the rounding allows. The
            # lower-bound slack is then the secants' own excess (about alpha / 4), not
            # |slope| * err_f at the window's edge; the cost moves to the two-sided error at the
            # answer's own (small) slope
            cs = np.floor(cs - np.abs(ds) * err_f).astype(np.int64)
        lines = list(zip(ds.tolist(), cs.tolist(), strict=True))
        E = err_f  # fine units
        if hif - lof > G1_GRID_UNITS:
            # a fine window (a capped Refinement): the error bounds in closed form per secant
            ymax = self._g1_tangent_errors(block, ds, cs, klo, lof, hif, E, w)
        else:
            grid = np.arange(lof, hif + 1, dtype=np.float64)
            Y = np.zeros_like(grid)
            if alpha >= 0.5 and len(lines) > 1 and err_f <= 0:
                # F is discrete-convex (second differences >= 2 alpha - 1 >= 0), so at a fine point the
                # largest secant is the one of its own coarse interval or a neighbour's
                own = np.clip(np.floor(grid / K).astype(np.int64) - klo, 0, len(lines) - 1)
                for shift in (-1, 0, 1):
                    j = np.clip(own + shift, 0, len(lines) - 1)
                    Y = np.maximum(Y, np.ceil((ds[j] * grid + cs[j]) / K))
            else:
                Y = np.maximum(Y, np.ceil(upper_envelope(ds, cs, grid) / K))
            self._g1_errors(block, Y, (grid - E) / K, (grid + E) / K, w)  # coarse units
            ymax = int(Y.max())
        y = m.new_int_var(0, ymax + 1, f"g1[{rid}]")
        devf = m.new_int_var(lof, hif, f"devf[{rid}]")
        m.add(devf == occ - t_f)
        for d, c in lines:
            ct = m.add(K * y >= d * devf + c)
            if enforce:
                ct.only_enforce_if(*enforce)
        block.objective.append((1, y))

    def _g1_tangent_errors(self, block: RoomBlock, ds: Any, cs: Any, klo: int, lof: int, hif: int,
                           E: float, w: float) -> int:
        """G1's error and lower-bound slack for the secants ``K y >= d_j g + c_j`` over the fine
        deviations g in [lof, hif], in closed form instead of over every fine point (a capped
        window holds up to REFINED_OCC_UNITS of them). The exact deviation lies within E fine
        units of g, so the exact term is between ``w ((|g| - E)+ / K)^2`` and ``w ((|g| + E) / K)^2``
        and the surrogate is ``Y(g) = max(0, ceil(max_j l_j(g)))`` with ``l_j = (d_j g + c_j) / K``.

        - slack: ``max_g Y/S - w ((|g|-E)+/K)^2 <= max_j max_g (l_j(g) + 1)/S - w ((|g|-E)+/K)^2``
          (the maxima commute); for one line that is linear minus a convex piecewise quadratic of
          g, maximal at its stationary points or at the ends of its pieces, all evaluated;
        - error below: ``w ((|g|+E)/K)^2 - Y(g)/S <= w ((|g|+E)/K)^2 - l_j(g)/S`` for the secant j
          of g's own coarse interval, convex in g on the interval, so maximal at its ends.

        Both are valid upper bounds over the real window (so over its integers). Returns the
        largest Y on the window (the domain of y)."""
        K, S = self.occ_fine, float(self.S)
        d = np.asarray(ds, dtype=np.float64)
        c = np.asarray(cs, dtype=np.float64)
        a = w / (K * K)  # G units per fine unit^2
        lo, hi = float(lof), float(hif)

        # candidate points per line: the window's ends, +-E, and the stationary points of both
        # quadratic pieces (g = +-E + d K / (2 S w), clipped to their pieces)
        stat = d * K / (2.0 * S * w)
        cand = np.stack([np.full_like(d, lo), np.full_like(d, hi), np.full_like(d, E), np.full_like(d, -E),
                         np.clip(E + stat, max(E, lo), hi), np.clip(-E + stat, lo, min(-E, hi))], axis=1)
        best = -np.inf
        for col in range(cand.shape[1]):
            g = np.clip(cand[:, col], lo, hi)
            v = (d * g + c) / (K * S) + 1.0 / S - a * np.maximum(np.abs(g) - E, 0.0) ** 2
            best = max(best, float(v.max()))
        over = max(0.0, best)
        # below: each coarse interval [K k, K (k+1)] (clipped to the window) with its own secant
        ks = klo + np.arange(len(d), dtype=np.float64)
        g0 = np.clip(K * ks, lo, hi)
        g1 = np.clip(K * (ks + 1), lo, hi)
        under = 0.0
        for g in (g0, g1):
            v = a * (np.abs(g) + E) ** 2 - (d * g + c) / (K * S)
            under = max(under, float(v.max()))
        block.errors["G1"] = max(over, under) * (1 + 1e-9) + 1e-12
        block.over["G1"] = over * (1 + 1e-9) + 1e-12
        ends = np.array([lo, hi])
        return int(max(0.0, math.ceil(float(((d[:, None] * ends + c[:, None]) / K).max()))))

    # ----------------------------------------------------------------- G2
    def _g2(self, block: RoomBlock) -> None:
        m, form, room = self.m, self.form, block.room
        mu2 = form.weights.mu2
        total_err = 0.0
        if mu2 == 0:
            block.errors["G2"] = block.over["G2"] = 0.0
            return
        enc = form.g2.encoding
        tables = 0
        by_cat = {sv.slot.category: sv for sv in block.slots}
        for gp in room.group_pairs:
            sa, sb = by_cat.get(gp.cat_a), by_cat.get(gp.cat_b)
            if sa is None or sb is None or gp.cat_a == gp.cat_b:
                continue
            for (ka, kb), tab in sorted(gp.cost.items()):
                ya, yb = sa.y.get(ka), sb.y.get(kb)
                if not ya or not yb:
                    continue
                worst = 0.0
                cost: dict[tuple[str, str], int] = {}
                for (fa, fb), value in sorted(tab.items()):
                    if fa not in ya or fb not in yb:
                        continue
                    exact = self.S * mu2 * gp.weight * value
                    c = int(math.floor(exact + 1e-9))  # rounded down: never above the exact cost
                    worst = max(worst, abs(c - exact))
                    if c < 0:  # pragma: no cover - costs are non-negative by contract
                        raise ValueError("negative G2 cost")
                    if c > 0:
                        cost[fa, fb] = c
                total_err += worst / self.S
                tables += 1
                if not cost:
                    continue
                name = f"{room.room_id},{gp.cat_a},{gp.cat_b},{ka},{kb}"
                if enc == "pairs":
                    for (fa, fb), c in cost.items():
                        p = m.new_bool_var(f"p[{name},{fa},{fb}]")
                        m.add_bool_or([ya[fa].Not(), yb[fb].Not(), p])
                        block.objective.append((c, p))
                else:
                    self._g2_classes(block, name, ya, yb, cost, transport=enc == "transport")
        block.errors["G2"] = total_err * (1 + 1e-9)
        # a cost is floor(exact + 1e-9): at most 1e-9 units above the exact cost, once per table
        block.over["G2"] = 1e-9 * tables / self.S

    def _g2_classes(self, block: RoomBlock, name: str, ya: dict[str, Any], yb: dict[str, Any],
                    cost: dict[tuple[str, str], int], transport: bool) -> None:
        """One (group pair, class pair) table on finish *classes*: finishes of a whose rows of
        the integer cost table are identical form one class (likewise the columns of b), so the
        table is ``C[A, B]`` on the classes and the indicator of class A is ``Y_A = sum_{f in A}
        y[a,k_a,f]`` (at most one y is 1). ``classes``: ``p_AB >= Y_A + Y_B - 1`` for C > 0.
        ``transport``: a literal for every class pair with ``sum_B p_AB <= Y_A``,
        ``sum_A p_AB <= Y_B`` and ``sum p >= sum_A Y_A + sum_B Y_B - 1``: when both parts are
        present exactly the chosen class pair is 1 (the LP relaxation is a transportation
        problem between the two marginals instead of a McCormick bound per pair)."""
        m = self.m
        fas, fbs = sorted(ya), sorted(yb)
        row_of: dict[tuple[int, ...], list[str]] = {}
        for fa in fas:
            row_of.setdefault(tuple(cost.get((fa, fb), 0) for fb in fbs), []).append(fa)
        col_of: dict[tuple[int, ...], list[str]] = {}
        for fb in fbs:
            col_of.setdefault(tuple(cost.get((fa, fb), 0) for fa in fas), []).append(fb)
        rows = sorted(row_of.values())
        cols = sorted(col_of.values())
        ysum_a = [sum(ya[f] for f in A) for A in rows]
        ysum_b = [sum(yb[f] for f in B) for B in cols]
        if not transport:
            for i, A in enumerate(rows):
                for j, B in enumerate(cols):
                    c = cost.get((A[0], B[0]), 0)
                    if c > 0:
                        p = m.new_bool_var(f"p[{name},{i},{j}]")
                        m.add(p >= ysum_a[i] + ysum_b[j] - 1)
                        block.objective.append((c, p))
            return
        p_ij = [[m.new_bool_var(f"p[{name},{i},{j}]") for j in range(len(cols))] for i in range(len(rows))]
        for i in range(len(rows)):
            m.add(sum(p_ij[i]) <= ysum_a[i])
        for j in range(len(cols)):
            m.add(sum(p_ij[i][j] for i in range(len(rows))) <= ysum_b[j])
        m.add(sum(v for r in p_ij for v in r) >= sum(ysum_a) + sum(ysum_b) - 1)
        for i, A in enumerate(rows):
            for j, B in enumerate(cols):
                c = cost.get((A[0], B[0]), 0)
                if c > 0:
                    block.objective.append((c, p_ij[i][j]))

    # ------------------------------------------------------------- palette
    def _palette(self, block: RoomBlock) -> None:
        """Assignment structure for D_i = sum_t min_u M(t, u) (M_max if nothing is used)."""
        m, form, room = self.m, self.form, block.room
        rid = room.room_id
        block.g3_fine = self._g3_fine_for(block)
        R3 = form.g3.resolution * block.g3_fine
        act: Any = 1 if block.active is None else block.active
        #: G3 decreasing in D (paper): D must be exactly the nearest-colour sum, not an upper bound.
        exact_min = form.g3.variant == "paper" and form.weights.mu3 > 0

        # distances are rounded towards the side where G3 is smaller (down for the increasing
        # corrected transform, up for the decreasing paper one): the surrogate never exceeds G3
        def rnd(v: float) -> int:
            return int(math.ceil(v - 1e-9)) if form.g3.variant == "paper" else int(math.floor(v + 1e-9))

        nodes: dict[str, tuple[Colour, list[Any]]] = {}
        for sv in block.slots:
            for k, d in sv.y.items():
                for f in room.finishes.get(k, ()):
                    if f.name in d:
                        nodes.setdefault(f.name, (f.colour, []))[1].append(d[f.name])
        names = sorted(nodes)
        used = {}
        for nm in names:
            u = m.new_bool_var(f"used[{rid},{nm}]")
            m.add(u <= sum(nodes[nm][1]))
            if exact_min:
                for yv in nodes[nm][1]:
                    m.add_implication(yv, u)
            used[nm] = u
        empty = m.new_bool_var(f"empty[{rid}]")
        # a required slot whose every usable instance has a part class always brings a colour
        never_empty = bool(names) and any(
            sv.slot.theta_min >= 1 and sv.cands and all(i.classes for i in sv.cands) for sv in block.slots
        )
        if never_empty:
            m.add(empty == 0)
        targets = room.target_palette
        nt = len(targets)
        mmax = max_colour_distance(form)
        terms: list[Any] = []
        dmax = 0
        derr = 0.0
        for ti, t in enumerate(targets):
            mult = nt * t.weight if form.g3.matching == "weighted" else 1.0
            z = []
            codes: list[int] = []
            worst_err = 0.0
            worst_val = 0
            for nm in names:
                exact = R3 * mult * colour_distance(t, nodes[nm][0], form)
                c = rnd(exact)
                worst_err = max(worst_err, abs(c - exact))
                worst_val = max(worst_val, c)
                codes.append(c)
                zv = m.new_bool_var(f"z[{rid},{ti},{nm}]")
                m.add(zv <= used[nm])
                z.append(zv)
                if c:
                    terms.append(c * zv)
            if not never_empty:
                exact = R3 * mult * mmax
                c = rnd(exact)
                worst_err = max(worst_err, abs(c - exact))
                worst_val = max(worst_val, c)
                if c:
                    terms.append(c * empty)
            m.add(sum(z) + empty == act)
            if exact_min:
                # the paper variant rewards a large D: force the assignment to the nearest used colour
                for a, nm in enumerate(names):
                    for b, other in enumerate(names):
                        if codes[b] < codes[a]:
                            m.add_bool_or([z[a].Not(), used[other].Not()])
                    m.add_bool_or([empty.Not(), used[nm].Not()])
            dmax += worst_val
            derr += worst_err
        cap = self._cap(block)
        if cap is not None and form.g3.variant == "corrected" and form.weights.mu3 > 0:
            share = cap * self.n_rooms / form.weights.mu3
            if share < 1:
                # mu3/n (1 - exp(-D/sigma3)) <= g_cap at an optimum; the model's D is at most R3 D
                dmax = min(dmax, int(math.floor(R3 * -form.g3.sigma * math.log1p(-share) * (1 + 1e-9))) + 1)
        dvar = m.new_int_var(0, max(dmax, 0), f"D[{rid}]")
        m.add(dvar == sum(terms)) if terms else m.add(dvar == 0)
        block.distance = dvar
        block.distance_max = dmax
        block.distance_error = derr
        if form.g3.variant == "corrected":
            self._g3_corrected(block)
        self._fidelity(block)

    def fidelity_rows(self, block: RoomBlock, sv: SlotVars, k: str) -> tuple[list[tuple[Any, dict[str, int]]], float]:
        """The integer coefficients of the palette fidelity of part class ``k`` in slot ``sv``: per
        offered instance j with that class its count variable and ``c_jf`` (objective units of one
        copy of j in finish f, the exact ``mu3 / n_r * g3.fidelity * n_t * a_jk * m_f / A_ref``
        rounded down over j's interchangeable group), and the worst-case rounding error of one copy.
        Only the coefficients; :meth:`_fidelity` encodes them."""
        form, room = self.form, block.room
        targets = room.target_palette
        fmul = (self.S * form.weights.mu3 / self.n_rooms * form.g3.fidelity * max(len(targets), 1)
                / surface_reference(room))
        near = {f.name: nearest_target_distance(targets, f.colour, form) for f in room.finishes.get(k, ())}
        counts = sv.n if sv.n else [sv.theta]
        rows: list[tuple[Any, dict[str, int]]] = []
        worst = 0.0
        for j, cnt in enumerate(counts):
            if k not in sv.cands[j].classes:
                continue
            group = sv.groups[j] if sv.groups else [sv.cands[j]]
            surf = [g.class_surfaces()[k] for g in group]
            coef: dict[str, int] = {}
            for fname in sv.y[k]:
                exact = [fmul * a * near[fname] for a in surf]
                c = math.floor(min(exact) + 1e-9)
                worst = max(worst, max(abs(c - e) for e in exact))
                coef[fname] = int(c)
            rows.append((cnt, coef))
        return rows, worst

    def _fidelity(self, block: RoomBlock) -> None:
        """The area-weighted fidelity F_i of G3 (``mu3 / n_r * g3.fidelity * n_t * sum_u a_u m_u /
        A_ref``), linear in the objective: per slot and part class k the integer costs ``c_jf`` of
        :meth:`fidelity_rows`, encoded by :data:`FIDELITY_ENCODING` (docs/solver.md, "Palette
        fidelity"; every encoding is exact at an integer answer, they differ in their LP relaxation
        and size). The error is recorded under ``G3F``."""
        form = self.form
        if form.g3.fidelity == 0 or form.weights.mu3 == 0:
            block.errors["G3F"] = block.over["G3F"] = 0.0
            return
        err = 0.0
        tables = 0
        for sv in block.slots:
            if not sv.cands or sv.slot.theta_max <= 0:
                continue
            for k in sv.y:
                rows, worst = self.fidelity_rows(block, sv, k)
                if not any(c for _, cf in rows for c in cf.values()):
                    continue
                if FIDELITY_ENCODING == "product":
                    self._fidelity_product(block, sv, k, rows)
                else:
                    self._fidelity_cut(block, sv, k, rows, finish=FIDELITY_ENCODING == "finish")
                err += sv.slot.theta_max * worst
                tables += 1
        block.errors["G3F"] = err / self.S * (1 + 1e-9) + 1e-12
        # a coefficient is floor(exact + 1e-9): at most 1e-9 units above the exact value per copy
        block.over["G3F"] = 1e-9 * tables / self.S

    def _fidelity_cut(self, block: RoomBlock, sv: SlotVars, k: str, rows: list[tuple[Any, dict[str, int]]],
                      finish: bool) -> None:
        """``cut`` / ``finish``: an integer ``fid`` with ``fid >= sum_j c_jf n_j`` enforced by the
        chosen finish f (minimisation makes it exact) and the cut ``fid >= sum_j min_f c_jf n_j``,
        valid whatever the finish; alone (``cut``) the LP relaxation sees only the cheapest finish
        of every part. ``finish`` adds ``fid >= sum_f m_f y_kf + sum_j cmin_j (n_j - x_j)`` with
        ``m_f = min_j c_jf`` and ``cmin_j = min_f c_jf``: the first copy of the chosen instance
        costs at least m_f in the chosen finish f, every further copy at least its cheapest finish;
        valid at every integer answer, it shows the LP which finish the fractions y_kf choose."""
        m = self.m
        yk = sv.y[k]
        top = sv.slot.theta_max * max((c for _, cf in rows for c in cf.values()), default=0)
        fv = m.new_int_var(0, top, f"fid[{block.room.room_id},{sv.slot.category},{k}]")
        for fname, yv in yk.items():
            expr = sum(cf[fname] * cnt for cnt, cf in rows if cf[fname])
            if not isinstance(expr, int):
                m.add(fv >= expr).only_enforce_if(yv)
        cut = sum(min(cf.values()) * cnt for cnt, cf in rows if min(cf.values()))
        if not isinstance(cut, int):
            m.add(fv >= cut)
        if finish:
            xs = [xv for xv, i in zip(sv.x, sv.cands, strict=True) if k in i.classes]
            terms = [min(cf[f] for _, cf in rows) * yv for f, yv in yk.items() if min(cf[f] for _, cf in rows)]
            terms += [min(cf.values()) * (cnt - xv) for (cnt, cf), xv in zip(rows, xs, strict=True)
                      if min(cf.values())]
            if terms:
                m.add(fv >= sum(terms))
        block.objective.append((1, fv))

    def _fidelity_product(self, block: RoomBlock, sv: SlotVars, k: str, rows: list[tuple[Any, dict[str, int]]]) -> None:
        """``product``: per offered instance j with class k and finish f an integer ``w_jf`` (the
        copies of j whose part k has finish f) with ``sum_f w_jf = n_j``, ``w_jf <= theta_max *
        y_kf`` and ``sum_j w_jf >= y_kf``, and the cost ``sum c_jf w_jf``. At an integer answer
        exactly one ``y_kf`` is on, so ``w_jf = n_j`` for it and 0 otherwise (the product of count
        and finish, exactly); in the LP relaxation with theta_max = 1 the w are a transportation
        plan between instances and finishes. Three times the variables of a room model."""
        m = self.m
        tmax = sv.slot.theta_max
        yk = sv.y[k]
        names = sorted(yk)
        per_f: dict[str, list[Any]] = {f: [] for f in names}
        for j, (cnt, coef) in enumerate(rows):
            ws = []
            for fname in names:
                label = f"w[{block.room.room_id},{sv.slot.category},{k},{j},{fname}]"
                w = m.new_bool_var(label) if tmax == 1 else m.new_int_var(0, tmax, label)
                m.add(w <= tmax * yk[fname])
                ws.append(w)
                per_f[fname].append(w)
                if coef[fname]:
                    block.objective.append((coef[fname], w))
            m.add(sum(ws) == cnt)
        for fname in names:  # a chosen finish holds a copy of the chosen instance
            m.add(sum(per_f[fname]) >= yk[fname])

    def _g3_corrected(self, block: RoomBlock) -> None:
        m, form = self.m, self.form
        rid = block.room.room_id
        mu3 = form.weights.mu3
        if mu3 == 0:
            block.errors["G3"] = block.over["G3"] = 0.0
            return
        R3, sig = form.g3.resolution * block.g3_fine, form.g3.sigma
        dmax = block.distance_max
        scale = self.S * mu3 / self.n_rooms

        def f(d: Any) -> Any:
            return scale * (1.0 - np.exp(-np.asarray(d, dtype=np.float64) / (R3 * sig)))

        dgrid = np.arange(0, dmax + 1, dtype=np.float64)
        fv = f(dgrid)
        k = block.g3_fine // G3_FINE
        if k > 1:
            # a refined (finer) distance grid: the base grid's breakpoints, scaled (choosing them on
            # the fine grid would cost seconds; the anchors below make the surrogate exact where it matters)
            base = _g3_breakpoints(scale, R3 * sig / k, max(1, dmax // k), max(1, form.g3.pwl_breakpoints - 1))
            fine = sorted({min(dmax, b * k) for b in base} | {0, dmax})
        else:
            fine = _g3_breakpoints(scale, R3 * sig, dmax, max(1, form.g3.pwl_breakpoints - 1))
        anchor = self.refine.anchors.get(block.room.room_id) if self.refine is not None else None
        if anchor is not None and dmax > 0:
            # unit-wide segments around the answer's model distance (at most one unit below the
            # exact distance per target colour): the surrogate is exact there
            top = int(math.floor(R3 * anchor + 1e-9))
            extra = range(max(0, top - len(block.room.target_palette) - 1), min(dmax, top + 1) + 1)
            fine = sorted({*fine, *extra})
        Y = np.full_like(dgrid, np.inf)
        y = m.new_int_var(0, int(math.ceil(scale)) + 1, f"g3[{rid}]")
        dvar = block.distance
        if len(fine) == 1:
            Y[:] = 0.0
        else:
            sel = []
            for j in range(len(fine) - 1):
                b0, b1 = fine[j], fine[j + 1]
                F0, num, q = segment_line(fv, b0, b1)
                s = m.new_bool_var(f"seg[{rid},{j}]")
                sel.append(s)
                m.add(dvar >= b0).only_enforce_if(s)
                m.add(dvar <= b1).only_enforce_if(s)
                m.add(q * y >= q * F0 + num * (dvar - b0)).only_enforce_if(s)
                seg = dgrid[b0 : b1 + 1]
                Y[b0 : b1 + 1] = np.minimum(Y[b0 : b1 + 1], segment_values(F0, num, q, b0, seg))
            m.add_exactly_one(sel)
            # the chord of the whole range lies under the concave f: a valid cut that gives the LP
            # relaxation a bound in terms of D (the segment selection alone relaxes to almost 0)
            f_end = math.floor(float(fv[dmax]))
            qc = int(max(1, min(1000, (2**26) // max(1, f_end + 1))))
            num_c = (qc * f_end) // dmax
            if num_c > 0:
                m.add(qc * y >= num_c * dvar)
                Y = np.maximum(Y, np.ceil(num_c * dgrid / qc))
        block.objective.append((1, y))
        E = block.distance_error
        flo = fv  # the exact distance lies in [D, D + E] (rounded down)
        fhi = f(dgrid + E)
        err = np.maximum(np.abs(Y - flo), np.abs(Y - fhi)) / self.S
        block.errors["G3"] = float(err.max()) * (1 + 1e-9) + 1e-12
        block.over["G3"] = max(0.0, float((Y - flo).max()) / self.S) * (1 + 1e-9) + 1e-12

    def _g3_fine_for(self, block: RoomBlock) -> int:
        """The room's distance sub-grid: G3_FINE, or under a Refinement up to ``fine`` times finer,
        as fine as keeps the distance window (what the cap allows, else the whole range) within
        REFINED_DISTANCE_UNITS (the error tables are arrays over it)."""
        form = self.form
        if self.g3_fine == G3_FINE or form.weights.mu3 == 0:
            return G3_FINE
        r3 = form.g3.resolution * G3_FINE
        targets = block.room.target_palette
        nt = len(targets)
        mult = sum(nt * t.weight if form.g3.matching == "weighted" else 1.0 for t in targets)
        window = r3 * max_colour_distance(form) * mult
        cap = self._cap(block)
        if cap is not None and cap * self.n_rooms / form.weights.mu3 < 1:
            window = min(window, r3 * -form.g3.sigma * math.log1p(-cap * self.n_rooms / form.weights.mu3))
        k = int(min(self.g3_fine // G3_FINE, max(1, REFINED_DISTANCE_UNITS // max(1.0, window))))
        return G3_FINE * k

    def _occ_fine_for(self, room: RoomProblem) -> int:
        """The room's occupation sub-grid (fine units per G1 resolution unit): OCC_FINE without a
        Refinement, ``OCC_FINE * occ_fine`` under one, and with a cap up to ``OCC_FINE *
        occ_fine_max``, as fine as keeps the deviation window the cap allows (``w dev^2 <= g_cap``)
        within REFINED_OCC_UNITS (the G1 error tables are arrays over it). The input rounding of
        the occupation, and so G1's error at the answer, shrinks by the same factor."""
        if self.refine is None:
            return OCC_FINE
        base = OCC_FINE * self.refine.occ_fine
        form = self.form
        if self.refine.g_cap is None or form.weights.mu1 == 0 or room.area <= 0:
            return base
        R = form.g1.resolution
        sig2 = room.sigma**2 if form.g1.variant == "sigma" and room.sigma > 0 else 1.0
        w = form.weights.mu1 / (2 * self.n_rooms) / (R * R * sig2)
        reach = math.sqrt(max(0.0, float(self.refine.g_cap)) / w) + 2.0  # coarse units
        k = int(REFINED_OCC_UNITS // (OCC_FINE * 2 * reach))
        return OCC_FINE * max(self.refine.occ_fine, min(self.refine.occ_fine_max, k))

    def _cap(self, block: RoomBlock) -> float | None:
        """The refinement's cap on the room's G share (None: no cap; never in the joint model)."""
        if self.refine is None or self.refine.g_cap is None or block.active is not None:
            return None
        return max(0.0, float(self.refine.g_cap))

    def g3_paper(self, blocks: Sequence[RoomBlock]) -> tuple[list[tuple[int, Any]], float, float]:
        """exp(-sum_i D_i): convex decreasing in the total distance; tangent under-estimator.

        Every tangent is written ``q * y >= a * P + b`` with its own multiplier q (a power of two
        that makes |a| >= TANGENT_SLOPE_UNITS, so the slope keeps about four significant digits
        instead of being rounded to an integer: slopes below 0.5 used to become 0, an error floor of
        about R3 / (2 S)) and b the largest integer that keeps the line below the exact curve
        for every real P >= 0 (:func:`paper_tangent`)."""
        m, form = self.m, self.form
        mu3 = form.weights.mu3
        if mu3 == 0:
            return [], 0.0, 0.0
        R3 = form.g3.resolution * self.g3_fine
        pmax = sum(b.distance_max for b in blocks)
        E = sum(b.distance_error for b in blocks)
        scale = self.S * mu3
        ptot = m.new_int_var(0, pmax, "P")
        m.add(ptot == sum(b.distance for b in blocks))
        step = max(1, R3 // 40)
        reach = int(R3 * math.log(max(2.0, scale))) + step  # beyond it the term is below one unit
        pts = sorted({*range(0, min(pmax, reach) + 1, step), pmax})
        lines = sorted({paper_tangent(scale, R3, p0, pmax) for p0 in pts}, key=lambda t: (t[1] / t[0], t))
        grid = np.arange(0, pmax + 1, dtype=np.float64)
        Y = paper_envelope(lines, scale, R3, grid)
        y = m.new_int_var(0, int(math.ceil(scale)) + 1, "g3")
        for q, a, b in lines:
            m.add(q * y >= a * ptot + b)
        # the exact total distance lies in [P - E, P] (rounded up)
        fhi = scale * np.exp(-np.maximum(0.0, grid - E) / R3)
        flo = scale * np.exp(-grid / R3)
        err = np.maximum(np.abs(Y - flo), np.abs(Y - fhi)) / self.S
        # every line stays under q f for real P (paper_tangent), so the smallest y the lines allow is
        # at most ceil(f(P)) < f(P) + 1 <= f(exact P) + 1: the surrogate exceeds the term by under a unit
        over = 1.0 / self.S
        return [(1, y)], float(err.max()) * (1 + 1e-9) + 1e-12, over * (1 + 1e-9) + 1e-12

    def coherence(self, blocks: Sequence[RoomBlock]) -> tuple[list[tuple[int, Any]], float, float]:
        """G4 = strength / n_r * sum_c (families used for category c - 1)^+, exactly: per
        category present in two or more blocks and per instance family a literal ``u_f`` implied
        by every chosen instance of that family, an integer ``e_c >= sum_f u_f - 1, >= 0`` and the
        cost ``coef * e_c``. The coefficient is rounded down; returns (terms, worst-case error,
        lower-bound slack)."""
        m, form = self.m, self.form
        if not form.coherent:
            return [], 0.0, 0.0
        from cpscene.verify import coherence_strength

        exact = self.S * form.coherence.weight * coherence_strength(form) / self.n_rooms
        coef = int(math.floor(exact + 1e-9))
        by_cat: dict[str, list[SlotVars]] = {}
        for blk in blocks:
            for sv in blk.slots:
                if sv.cands:
                    by_cat.setdefault(sv.slot.category, []).append(sv)
        terms: list[tuple[int, Any]] = []
        err = 0.0
        rooms_of = {id(sv): blk.room.room_id for blk in blocks for sv in blk.slots}
        for c, svs in sorted(by_cat.items()):
            if len({rooms_of[id(sv)] for sv in svs}) < 2 or coef <= 0:
                continue
            fams: dict[str, list[Any]] = {}
            for sv in svs:
                for cand, xv in zip(sv.cands, sv.x, strict=True):
                    fams.setdefault(cand.family_id, []).append(xv)
            us = []
            for f, xs in sorted(fams.items()):
                u = m.new_bool_var(f"fam[{c},{f}]")
                for xv in xs:
                    m.add_implication(xv, u)
                us.append(u)
            # the extra families e >= sum u - 1, e >= 0 (minimisation makes it exact); a positive
            # coefficient, so an open search's bound never goes below 0 through this term
            e = m.new_int_var(0, max(0, len(us) - 1), f"fam_extra[{c}]")
            m.add(e >= sum(us) - 1)
            terms.append((coef, e))
            err += (exact - coef) * max(0, min(len(us), len(svs)) - 1) / self.S
        return terms, err * (1 + 1e-9) + 1e-12, 1e-12

    # -------------------------------------------------------------- decode
    def decode_block(self, block: RoomBlock, values: Sequence[int]) -> RoomScene:
        def val(v: Any) -> int:
            return int(values[self._index[id(v)]])

        placements = []
        for sv in block.slots:
            c = sv.slot.category
            theta = val(sv.theta)
            if theta <= 0:
                placements.append(Placement(c, 0, None, {}))
                continue
            inst = next(i for i, xv in zip(sv.cands, sv.x, strict=True) if val(xv))
            fin = {}
            for k in inst.classes:
                fin[k] = next(nm for nm, yv in sv.y[k].items() if val(yv))
            placements.append(Placement(c, theta, inst.id, fin))
        return RoomScene(block.room.room_id, block.room.list_id, tuple(placements))

    def hint_block(self, block: RoomBlock, rs: RoomScene | None) -> None:
        m = self.m
        for sv in block.slots:
            p = rs.placement(sv.slot.category) if rs is not None else None
            theta = p.theta if p is not None and p.instance_id is not None else 0
            j = sv.group_of(p.instance_id) if theta > 0 and p is not None and p.instance_id is not None else None
            if j is None:
                theta = 0
            m.add_hint(sv.theta, theta)
            m.add_hint(sv.present, 1 if theta > 0 else 0)
            for a, xv in enumerate(sv.x):
                m.add_hint(xv, 1 if theta > 0 and a == j else 0)
            if len(sv.n) > 1:
                for a, nv in enumerate(sv.n):
                    m.add_hint(nv, theta if theta > 0 and a == j else 0)
            for k, d in sv.y.items():
                for nm, yv in d.items():
                    on = theta > 0 and p is not None and p.finishes.get(k) == nm
                    m.add_hint(yv, 1 if on else 0)


class CertifiedModel:
    """What the instance and the joint model share: the error tables' totals, the variables a
    solution callback copies and the fingerprint."""

    model: CpModel
    builder: Builder
    #: worst-case absolute discretisation error per term (weighted, objective units / scale).
    errors: dict[str, float]
    #: worst-case excess of the surrogate over the exact term (what the lower bound subtracts).
    over: dict[str, float]

    @property
    def total_error(self) -> float:
        return float(sum(self.errors.values()))

    @property
    def lower_bound_slack(self) -> float:
        return float(sum(self.over.values()))

    @property
    def variables(self) -> list[Any]:
        """The variables a solution callback copies (decode reads only these)."""
        return self.builder.tracked

    def fingerprint(self) -> str:
        return model_fingerprint(self.model)


@dataclass
class InstanceModel(CertifiedModel):
    problem: Problem
    model: CpModel
    builder: Builder
    blocks: list[RoomBlock]
    #: integer objective units per 1.0 of G.
    scale: int
    #: worst-case absolute discretisation error per term, in G units (weighted).
    errors: dict[str, float]
    #: worst-case excess of the surrogate over the exact term (what the lower bound subtracts).
    over: dict[str, float]
    strict_ceiling: bool = False
    refine: Refinement | None = None

    def decode_values(self, values: Sequence[int]) -> Scene:
        return Scene(tuple(self.builder.decode_block(b, values) for b in self.blocks))

    def decode(self, solver: CpSolver) -> Scene:
        return self.decode_values([int(solver.value(v)) for v in self.variables])

    def add_hint(self, scene: Scene) -> None:
        for b in self.blocks:
            self.builder.hint_block(b, scene.room(b.room.room_id))

    def add_layout_cut(self, room_id: str, core: Sequence[tuple[str, Sequence[str], int]]) -> bool:
        """A logic-based Benders cut from the layout stage: in room ``room_id``, not every entry
        (category, instances, count) of ``core`` at once, i.e. for some entry the category takes
        none of those instances or fewer than ``count`` copies. Valid when a relaxation of the
        layout problem is proven infeasible for the core: more copies, or more objects, never make
        a room easier to arrange (and, for the footprint relaxation, neither do larger instances).
        The model offers one instance per interchangeable group, its representative: a group is cut
        when its representative is among the instances.
        Returns False when the core cannot occur in this model (nothing to cut)."""
        block = next((b for b in self.blocks if b.room.room_id == room_id), None)
        if block is None:
            return False
        m = self.model
        lits = []
        for token, instance_ids, count in core:
            sv = next((sv for sv in block.slots if sv.slot.category == token), None)
            # the offered instance of a group is its representative (what an answer decodes to)
            groups = [j for j, inst in enumerate(sv.cands) if inst.id in set(instance_ids)] if sv is not None else []
            if sv is None or not groups or count > sv.slot.theta_max:
                return False
            fewer = m.new_bool_var(f"cut[{room_id},{token}<{count}]")
            m.add(sv.theta <= count - 1).only_enforce_if(fewer)
            other = m.new_bool_var(f"cut[{room_id},{token}:other]")
            for j in groups:
                m.add_implication(other, ~sv.x[j])
            lits.extend([other, fewer])
        m.add_bool_or(lits)
        return True


def check_encodable(form: Formulation) -> None:
    """Refuse a formulation no CP-SAT model encodes exactly: G3 with the palette extracted from the
    furnished room (``g3.matching = "extracted"``; ``cpscene.solve`` solves it through a surrogate)."""
    if form.g3.matching == "extracted" and form.weights.mu3 > 0:
        from cpscene.errors import InputError

        raise InputError("g3.matching = 'extracted' (the palette extracted from the furnished room) is not "
                         "exactly encodable in CP-SAT; cpscene.solve solves it through the nearest-colour "
                         "surrogate and a local search (cpscene.solve.extracted)", "g3.matching")


def build_instance_model(problem: Problem, *, strict_ceiling: bool = False, scale: int | None = None,
                         refine: Refinement | None = None) -> InstanceModel:
    """The CP-SAT model of ``problem`` (see the module docstring).

    ``strict_ceiling``: the occupation ceiling uses rounded-up coefficients (every model answer
    satisfies the exact ceiling) instead of the default rounded-down ones (a relaxation: no
    exactly feasible answer is cut off, so the bound is valid).
    ``refine``: a finer surrogate around a known answer (:class:`Refinement`).
    """
    form = problem.formulation
    check_encodable(form)
    prime_colour_distances(problem)
    n = max(1, len(problem.rooms))
    cap = refine.g_cap if refine is not None else None
    S = scale if scale is not None else choose_scale(problem.rooms, form, n, cap)
    model = CpModel()
    b = Builder(model, form, n, S, strict_ceiling, refine)
    blocks = [b.room_block(r) for r in problem.rooms]
    objective: list[tuple[int, Any]] = [t for blk in blocks for t in blk.objective]
    errors = {t: sum(blk.errors.get(t, 0.0) for blk in blocks) for t in ("G1", "G2", "G3F")}
    over = {t: sum(blk.over.get(t, 0.0) for blk in blocks) for t in ("G1", "G2", "G3F")}
    if form.g3.variant == "corrected":
        errors["G3"] = sum(blk.errors.get("G3", 0.0) for blk in blocks)
        over["G3"] = sum(blk.over.get("G3", 0.0) for blk in blocks)
    else:
        terms, errors["G3"], over["G3"] = b.g3_paper(blocks)
        objective.extend(terms)
    if form.coherent:
        terms, errors["G4"], over["G4"] = b.coherence(blocks)
        objective.extend(terms)
    obj = sum(c * v for c, v in objective)
    if cap is not None and objective:
        # an optimum x* has exact G(x*) <= g_cap and its surrogate at most G(x*) + the lower-bound
        # slack, plus under one unit per term of rounding: x* stays feasible, the bound valid, and
        # the reachable objective is what choose_scale budgeted for
        slack = sum(over.values())
        model.add(obj <= math.floor((max(0.0, cap) + slack) * S * (1 + 1e-9)) + len(objective) + 1)
    model.minimize(obj)
    return InstanceModel(problem, model, b, blocks, S, errors, over, strict_ceiling, refine)


__all__ = ["Builder", "CertifiedModel", "check_encodable", "InstanceModel", "Refinement", "RoomBlock", "SlotVars", "build_instance_model", "interchangeable_groups",
           "usable_instances"]
