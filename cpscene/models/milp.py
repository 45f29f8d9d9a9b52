"""The instance model as a MILP for SCIP through OR-Tools' linear-solver wrapper (pywraplp).

Same decisions as the CP-SAT instance model (``docs/formulation.md``), linearised so that for
every feasible integer answer ``x`` the MILP objective minimised over its auxiliary variables,
``L(x)``, satisfies ``G(x) - error <= L(x) <= G(x)``: every surrogate is an *under-estimator*,
so SCIP's dual bound is a valid lower bound on the exact optimum without any correction, and
``error`` (``MilpModel.errors``) bounds how far below G the surrogate can be.

Per room ``i`` and usable slot ``c`` (effective bounds ``[lo, hi]``, ``hi >= 1``):

- ``x_cj`` binary (instance j chosen), ``sum_j x_cj <= 1`` (``= 1`` when ``lo >= 1``);
- ``n_cj`` integer copies of instance j, ``x_cj <= n_cj <= hi x_cj``, ``theta_c = sum_j n_cj``
  in ``[lo, hi]`` (the exact product theta * [instance j]);
- ``y_ckf`` binary finish f of class k, ``sum_f y_ckf = sum_{j has k} x_cj``.

G1: occupied area ``A_i = sum n_cj area_j [floor]`` (linear, exact), ``A_i <= ceiling_i area_i``;
the square of ``dev_i = (A_i / area_i - delta_i) / s_i`` (s_i = sigma_i or 1) is replaced by
``q_i >= 2 a dev_i - a^2`` over a uniform grid of tangent points ``a`` spanning the reachable
deviations; error ``(h/2)^2`` for grid step h.

G2: for a group pair (a, b) and class pair (k_a, k_b) with table ``c``, either (``"pairs"``)
``z_ff' >= y_a f + y_b f' - 1`` for every entry with ``c > 0`` (cost ``sum c z``), or
(``"aggregated"``, fewer rows) ``v_f >= sum_f' c_ff' y_b f' - max_f' c_ff' (1 - y_a f)``,
``v_f >= 0`` (cost ``sum_f v_f``). Both are exact at integer points because every cost is >= 0.
``"auto"`` picks ``pairs`` when a room has at most ``PAIRS_LIMIT`` product variables.

G3 (corrected): ``used_u`` in [0, 1] with ``y_ckf <= used_u <= sum y_ckf`` over the finishes of
colour u; the assignment ``z_tu <= used_u``, ``sum_u z_tu + z_t0 = 1`` gives
``d_t = sum_u M(t, u) z_tu + M_max z_t0``, whose minimum over z is the nearest used colour
(``M_max`` when the room is empty). ``D_i = sum_t w_t d_t``. The concave transform
``phi(D) = 1 - exp(-D / sigma3)`` is replaced by its piecewise-linear interpolation on
``g3.pwl_breakpoints`` breakpoints (uniform in ``exp(-D / (2 sigma3))``, i.e. denser where phi
bends), selected with one binary per segment; chords lie below a concave function, and the error
is the largest chord gap, computed exactly per segment.

G3 (paper, ``exp(-sum D)``, which rewards distance): ``d_t <= M(t, u) + (M_max - M(t, u))(1 -
used_u)``, ``d_t <= M_max``, so maximising D gives exactly the nearest used colour; the convex
``exp(-S)`` is under-estimated by tangents (exact gap at the tangents' intersections).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from ortools.linear_solver import pywraplp

from cpscene.baselines._fast import FastProblem, FastRoom
from cpscene.errors import InputError
from cpscene.models.instances import check_encodable
from cpscene.problem import Problem
from cpscene.scene import Placement, RoomScene, Scene

#: target worst-case error of one room's G1 tangent set (in squared-deviation units).
G1_TANGENT_ERROR = 1e-6
#: most tangent points per room.
G1_MAX_TANGENTS = 400
#: "auto" uses pairwise products when a room has at most this many.
PAIRS_LIMIT = 20_000
#: tangent points of exp(-S) (paper G3).
PAPER_TANGENTS = 200

#: SCIP settings: few separation rounds (on these models SCIP's default cut loop takes seconds at
#: the root of even a 2-room toy problem without moving the bound; measured in docs/baselines.md).
SCIP_PARAMS = "separating/maxrounds = 0\nseparating/maxroundsroot = 5\n"

G2Mode = Literal["auto", "pairs", "aggregated"]


def phi_breakpoints(d_max: float, sigma: float, n: int) -> list[float]:
    """``n`` breakpoints on [0, d_max], uniform in exp(-D / (2 sigma))."""
    if d_max <= 0:
        return [0.0, 0.0]
    lo = math.exp(-d_max / (2 * sigma))
    out = [-2 * sigma * math.log(1 - s * (1 - lo)) for s in np.linspace(0.0, 1.0, n)]
    out[0], out[-1] = 0.0, d_max
    return out


def chord_error(a: float, b: float, sigma: float) -> float:
    """max over [a, b] of phi - chord, phi(D) = 1 - exp(-D / sigma) (concave)."""
    if b <= a:
        return 0.0

    def phi(d: float) -> float:
        return 1.0 - math.exp(-d / sigma)

    m = (phi(b) - phi(a)) / (b - a)
    xs = -sigma * math.log(sigma * m) if m > 0 else a
    xs = min(max(xs, a), b)
    return max(0.0, phi(xs) - (phi(a) + m * (xs - a)))


def exp_tangent_error(points: list[float]) -> float:
    """max gap of exp(-S) over the max of its tangents at ``points`` on [points[0], points[-1]]."""
    worst = 0.0
    for a, b in zip(points, points[1:], strict=False):
        fa, fb = math.exp(-a), math.exp(-b)
        # tangents t_a(s) = fa (1 - (s - a)), t_b(s) = fb (1 - (s - b)); intersection s*
        denom = fa - fb
        if denom <= 0:
            continue
        s = (fa * (1 + a) - fb * (1 + b)) / denom
        worst = max(worst, math.exp(-s) - fa * (1 - (s - a)))
    return worst


@dataclass
class _SlotVars:
    x: list[Any]
    n: list[Any]
    #: class index -> list of finish binaries.
    y: dict[int, list[Any]]


@dataclass
class MilpModel:
    solver: Any
    fp: FastProblem
    slots: list[list[_SlotVars | None]]
    #: worst-case G(x) - L(x) per term (G units, weighted).
    errors: dict[str, float] = field(default_factory=dict)
    g2_mode: str = "aggregated"

    @property
    def total_error(self) -> float:
        return sum(self.errors.values())

    def size(self) -> tuple[int, int]:
        return int(self.solver.NumVariables()), int(self.solver.NumConstraints())

    def add_hint(self, scene: Scene) -> bool:
        """Hint SCIP with ``scene`` (instances, counts, finishes); False if it is off-domain."""
        states = self.fp.states_from_scene(scene)
        if states is None:
            return False
        vs: list[Any] = []
        vals: list[float] = []
        for r, st in enumerate(states):
            for i, sv in enumerate(self.slots[r]):
                if sv is None:
                    continue
                t, j, fs = st.items[i]
                cls = self.fp.rooms[r].slots[i].cls[j] if t > 0 else ()
                chosen = dict(zip(cls, fs, strict=True))
                for jj, (xv, nv) in enumerate(zip(sv.x, sv.n, strict=True)):
                    on = t > 0 and jj == j
                    vs += [xv, nv]
                    vals += [1.0 if on else 0.0, float(t) if on else 0.0]
                for k, ys in sv.y.items():
                    for f, yv in enumerate(ys):
                        vs.append(yv)
                        vals.append(1.0 if chosen.get(k) == f else 0.0)
        self.solver.SetHint(vs, vals)
        return True

    def decode(self) -> Scene:
        rooms = []
        for r, fr in enumerate(self.fp.rooms):
            pls = []
            for i, sd in enumerate(fr.slots):
                sv = self.slots[r][i]
                if sv is None:
                    pls.append(Placement(sd.slot.category, 0, None, {}))
                    continue
                xs = [v.solution_value() for v in sv.x]
                j = int(np.argmax(xs)) if xs else 0
                if not xs or xs[j] < 0.5:
                    pls.append(Placement(sd.slot.category, 0, None, {}))
                    continue
                t = int(round(sv.n[j].solution_value()))
                fin = {}
                for k in sd.cls[j]:
                    ys = [v.solution_value() for v in sv.y[k]]
                    fin[fr.classes[k]] = fr.fnames[k][int(np.argmax(ys))]
                pls.append(Placement(sd.slot.category, t, sd.insts[j].id, fin))
            rooms.append(RoomScene(fr.room.room_id, fr.room.list_id, tuple(pls)))
        return Scene(tuple(rooms))


def _room_block(
    s: Any, r: int, fr: FastRoom, g2_mode: G2Mode, pwl: int, objective: list[tuple[Any, float]],
    errors: dict[str, float], paper_d: list[Any],
) -> list[_SlotVars | None]:
    inf = s.infinity()
    pre = f"r{r}"
    out: list[_SlotVars | None] = []
    area_terms: list[tuple[Any, float]] = []
    min_area = 0.0
    for i, sd in enumerate(fr.slots):
        if sd.lo > sd.hi:
            raise InputError(f"room {fr.room.room_id}: slot {sd.slot.category!r} cannot meet its bounds", "milp")
        if sd.hi < 1:
            out.append(None)
            continue
        xs = [s.BoolVar(f"{pre}_x{i}_{j}") for j in range(len(sd.insts))]
        ns = [s.IntVar(0, sd.hi, f"{pre}_n{i}_{j}") for j in range(len(sd.insts))]
        for xv, nv in zip(xs, ns, strict=True):
            s.Add(nv <= sd.hi * xv)
            s.Add(nv >= xv)
        theta = s.Sum(ns)
        s.Add(theta >= sd.lo)
        s.Add(theta <= sd.hi)
        if sd.lo >= 1:
            s.Add(s.Sum(xs) == 1)
            min_area += sd.lo * min(sd.farea)
        else:
            s.Add(s.Sum(xs) <= 1)
        ys: dict[int, list[Any]] = {}
        for k in sorted({k for c in sd.cls for k in c}):
            has = [xs[j] for j in range(len(sd.insts)) if k in sd.cls[j]]
            yk = [s.BoolVar(f"{pre}_y{i}_{k}_{f}") for f in range(len(fr.fnames[k]))]
            s.Add(s.Sum(yk) == s.Sum(has))
            ys[k] = yk
        area_terms += [(nv, a) for nv, a in zip(ns, sd.farea, strict=True) if a > 0]
        out.append(_SlotVars(xs, ns, ys))
    room = fr.room
    # ---- G1
    area_expr = s.Sum([v * a for v, a in area_terms]) if area_terms else 0.0
    if area_terms:
        s.Add(area_expr <= fr.limit)
    lo_dev = (min_area / room.area - room.delta) / fr.g1_sigma
    hi_dev = (fr.limit / room.area - room.delta) / fr.g1_sigma
    q = s.NumVar(0.0, inf, f"{pre}_q")
    dev = (area_expr * (1.0 / room.area) - room.delta) * (1.0 / fr.g1_sigma) if area_terms else None
    if dev is None:
        c = (0.0 - room.delta) / fr.g1_sigma
        s.Add(q >= c * c)
        err1 = 0.0
    else:
        span = max(hi_dev - lo_dev, 0.0)
        k = min(G1_MAX_TANGENTS, max(2, int(math.ceil(span / (2 * math.sqrt(G1_TANGENT_ERROR)))) + 1))
        pts = np.linspace(lo_dev, hi_dev, k)
        for a in pts:
            s.Add(q >= 2 * float(a) * dev - float(a) ** 2)
        h = span / (k - 1) if k > 1 else 0.0
        err1 = (h / 2) ** 2
    objective.append((q, fr.c1))
    errors["G1"] = errors.get("G1", 0.0) + fr.c1 * err1
    # ---- G2
    n_products = 0
    for _a, _b, _, tabs in fr.pairs:
        for m in tabs.values():
            n_products += int((m > 0).sum())
    mode = g2_mode if g2_mode != "auto" else ("pairs" if n_products <= PAIRS_LIMIT else "aggregated")
    for pi, (a, b, wgt, tabs) in enumerate(fr.pairs):
        sa, sb = out[a], out[b]
        if sa is None or sb is None or a == b:
            continue
        for (ka, kb), m in tabs.items():
            if ka not in sa.y or kb not in sb.y or not (m > 0).any():
                continue
            ya, yb = sa.y[ka], sb.y[kb]
            coef = fr.c2 * wgt
            if mode == "pairs":
                for fa in range(m.shape[0]):
                    for fb in range(m.shape[1]):
                        c = float(m[fa, fb])
                        if c <= 0:
                            continue
                        z = s.NumVar(0.0, 1.0, f"{pre}_z{pi}_{ka}_{kb}_{fa}_{fb}")
                        s.Add(z >= ya[fa] + yb[fb] - 1)
                        objective.append((z, coef * c))
            else:
                for fa in range(m.shape[0]):
                    cmax = float(m[fa].max())
                    if cmax <= 0:
                        continue
                    v = s.NumVar(0.0, inf, f"{pre}_v{pi}_{ka}_{kb}_{fa}")
                    s.Add(v >= s.Sum([float(m[fa, fb]) * yb[fb] for fb in range(m.shape[1]) if m[fa, fb] > 0]) - cmax * (1 - ya[fa]))
                    objective.append((v, coef))
    # ---- G3
    by_colour: dict[int, list[Any]] = {}
    for sv in out:
        if sv is None:
            continue
        for k, yk in sv.y.items():
            for f, yv in enumerate(yk):
                by_colour.setdefault(fr.fglob[k][f], []).append(yv)
    used = {}
    for u, yl in by_colour.items():
        uv = s.NumVar(0.0, 1.0, f"{pre}_u{u}")
        for yv in yl:
            s.Add(uv >= yv)
        s.Add(uv <= s.Sum(yl))
        used[u] = uv
    n_t = fr.mdist.shape[0]
    d_terms = []
    for t in range(n_t):
        if not fr.paper:
            zs = {u: s.NumVar(0.0, 1.0, f"{pre}_a{t}_{u}") for u in used}
            z0 = s.NumVar(0.0, 1.0, f"{pre}_a{t}_e")
            s.Add(s.Sum(list(zs.values())) + z0 == 1)
            for u, zv in zs.items():
                s.Add(zv <= used[u])
            d_t = s.Sum([float(fr.mdist[t, u]) * zv for u, zv in zs.items()]) + fr.mmax * z0
        else:
            dv = s.NumVar(0.0, fr.mmax, f"{pre}_d{t}")
            for u, uv in used.items():
                mtu = float(fr.mdist[t, u])
                s.Add(dv <= mtu + (fr.mmax - mtu) * (1 - uv))
            d_t = dv
        d_terms.append(float(fr.tweights[t]) * d_t)
    # fidelity (linear in G3): per slot, class and finish w >= (sum_j c_j n_j) - top (1 - y), which
    # minimisation makes exact
    for i, sv in enumerate(out):
        if sv is None or fr.fid == 0:
            continue
        sd = fr.slots[i]
        for k, yk in sv.y.items():
            for f, yv in enumerate(yk):
                mu = float(fr.mnear[fr.fglob[k][f]])
                coefs = [(nv, fr.fid * sd.surf[j][sd.cls[j].index(k)] * mu)
                         for j, nv in enumerate(sv.n) if k in sd.cls[j]]
                top = sd.hi * max((c for _, c in coefs), default=0.0)
                if top <= 0:
                    continue
                expr = s.Sum([nv * c for nv, c in coefs])
                wv = s.NumVar(0.0, top, f"{pre}_fid{i}_{k}_{f}")
                s.Add(wv >= expr - top * (1 - yv))
                objective.append((wv, fr.c3))
    d_expr = s.Sum(d_terms)
    if fr.paper:
        paper_d.append(d_expr)
        return out
    bps = phi_breakpoints(fr.d_empty, fr.sigma3, max(pwl, 2))
    # incremental (delta) formulation: D = sum_k delta_k, segment k filled only after k - 1 is full
    lens = [b - a for a, b in zip(bps, bps[1:], strict=False)]
    slopes = [
        ((1.0 - math.exp(-b / fr.sigma3)) - (1.0 - math.exp(-a / fr.sigma3))) / (b - a) if b > a else 0.0
        for a, b in zip(bps, bps[1:], strict=False)
    ]
    deltas = [s.NumVar(0.0, ln, f"{pre}_dl{k}") for k, ln in enumerate(lens)]
    full = [s.BoolVar(f"{pre}_w{k}") for k in range(len(lens) - 1)]
    for k, wv in enumerate(full):
        s.Add(deltas[k] >= lens[k] * wv)
        s.Add(deltas[k + 1] <= lens[k + 1] * wv)
    s.Add(d_expr == s.Sum(deltas))
    for dv, sl in zip(deltas, slopes, strict=True):
        objective.append((dv, fr.c3 * sl))
    err3 = max(chord_error(a, b, fr.sigma3) for a, b in zip(bps, bps[1:], strict=False))
    errors["G3"] = errors.get("G3", 0.0) + fr.c3 * err3
    return out


def build_milp(problem: Problem, *, g2_mode: G2Mode = "auto") -> MilpModel:
    """The SCIP MILP of ``problem`` (see the module docstring)."""
    if problem.formulation.coherent:
        raise InputError("the MILP baseline does not encode the coherence term G4 (coherence.variant)", "milp")
    check_encodable(problem.formulation)
    s = pywraplp.Solver.CreateSolver("SCIP")
    if s is None:
        raise InputError("SCIP is not available in this OR-Tools build", "milp")
    fp = FastProblem(problem)
    objective: list[tuple[Any, float]] = []
    errors: dict[str, float] = {"G1": 0.0, "G2": 0.0, "G3": 0.0}
    paper_d: list[Any] = []
    slots = []
    for r, fr in enumerate(fp.rooms):
        slots.append(_room_block(s, r, fr, g2_mode, problem.formulation.g3.pwl_breakpoints, objective, errors, paper_d))
    if fp.paper:
        s_max = sum(fr.d_empty for fr in fp.rooms)
        pts = list(np.linspace(0.0, s_max, PAPER_TANGENTS)) if s_max > 0 else [0.0]
        e = s.NumVar(0.0, s.infinity(), "paper_e")
        total_d = s.Sum(paper_d)
        for p in pts:
            fp_ = math.exp(-p)
            s.Add(e >= fp_ * (1 - (total_d - p)))
        objective.append((e, fp.mu3))
        errors["G3"] = fp.mu3 * exp_tangent_error([float(p) for p in pts])
    obj = s.Objective()
    for v, c in objective:
        obj.SetCoefficient(v, obj.GetCoefficient(v) + c)
    obj.SetMinimization()
    return MilpModel(s, fp, slots, errors, g2_mode)


@dataclass(frozen=True)
class MilpSolve:
    status: str
    objective: float | None
    bound: float | None
    scene: Scene | None
    wall_s: float
    nodes: int


def solve_milp_model(
    model: MilpModel, time_limit_s: float, seed: int = 0, log: Callable[[str], None] | None = None
) -> MilpSolve:
    """Run SCIP; ``status`` is one of optimal, feasible, infeasible, unknown."""
    s = model.solver
    s.SetTimeLimit(max(1, int(time_limit_s * 1000)))
    s.SetSolverSpecificParametersAsString(f"randomization/randomseedshift = {int(seed)}\n" + SCIP_PARAMS)
    code = s.Solve()
    names = {
        pywraplp.Solver.OPTIMAL: "optimal",
        pywraplp.Solver.FEASIBLE: "feasible",
        pywraplp.Solver.INFEASIBLE: "infeasible",
    }
    status = names.get(code, "unknown")
    has_sol = status in ("optimal", "feasible")
    bound = float(s.Objective().BestBound()) if status != "infeasible" else None
    if bound is not None and (not math.isfinite(bound) or abs(bound) >= 1e19):
        bound = None
    if log is not None:
        log(f"SCIP status {status}, objective {s.Objective().Value() if has_sol else None}, bound {bound}")
    return MilpSolve(
        status=status,
        objective=float(s.Objective().Value()) if has_sol else None,
        bound=bound,
        scene=model.decode() if has_sol else None,
        wall_s=s.wall_time() / 1000.0,
        nodes=int(s.nodes()),
    )


__all__ = ["MilpModel", "MilpSolve", "build_milp", "chord_error", "exp_tangent_error", "phi_breakpoints", "solve_milp_model"]
