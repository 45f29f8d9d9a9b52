"""CP-SAT model of the house-level list recommendation (paper 5.2.2).

Variables: ``x[r, o]`` (room r takes option o), exactly one per room.
For ``h2 = "expectation"`` (default) or ``"jaccard"`` every room pair (a, b) that shares a label gets ``y[a, b, i, j]`` with the
aggregated transportation constraints ``sum_j y[i, j] = x[a, i]`` and ``sum_i y[i, j] =
x[b, j]``; with Booleans this forces ``y[i, j] = x[a, i] * x[b, j]`` exactly, whatever the
sign of lambda. The objective maximises the integer form of ``H1 + lambda * H2`` built by
:func:`cpscene.lists.integer_coefficients` (``h.resolution`` units per 1.0), which the
exhaustive enumerator uses too. ``h2 = "paper"`` is the paper-literal form: H1 sums the
match expectations of rooms whose labels occur once in the house, H2 those of rooms whose
labels occur more than once (no pair variables).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from ortools.sat.python import cp_model

from cpscene.errors import InfeasibleError, InputError
from cpscene.limits import check_seed
from cpscene.lists import evaluate_lists, integer_coefficients, integer_objective, rounding_error
from cpscene.problem import ListProblem


@dataclass(frozen=True)
class ListSolution:
    #: room id -> chosen option id.
    choice: dict[str, str]
    H1: float
    H2: float
    #: exact H = H1 + lambda * H2 of the choice (floats).
    objective: float
    #: the solver's integer objective and bound (units of 1 / h.resolution).
    objective_units: int
    bound_units: int
    bound: float
    status: str
    wall_time: float
    categories: dict[str, tuple[str, ...]] = field(default_factory=dict)
    #: integer units per 1.0 of H the model used (:func:`certifying_resolution`).
    resolution: int = 0
    #: the certificate on the exact H (:func:`list_certificate`).
    rounding_error: float = 0.0
    certified_bound: float = math.inf
    gap_abs: float = math.inf
    gap_rel: float = math.inf

    @property
    def optimal(self) -> bool:
        """Proven optimal on the exact H: within :data:`LIST_TOLERANCE` of the certified bound."""
        return self.gap_rel <= LIST_TOLERANCE

    @property
    def certified_status(self) -> str:
        """``proven_optimal`` (certified on the exact H) or ``feasible``."""
        return "proven_optimal" if self.optimal else "feasible"

    def summary(self) -> dict[str, Any]:
        """The list stage as reported in ``Result.lists``."""
        return {"H1": self.H1, "H2": self.H2, "H": self.objective, "choice": dict(self.choice),
                "status": self.status, "certified_status": self.certified_status, "bound": self.bound,
                "certified_bound": self.certified_bound, "gap_abs": self.gap_abs, "gap_rel": self.gap_rel,
                "rounding_error": self.rounding_error, "resolution": self.resolution}


#: the list stage is proven optimal when gap_abs / |H| is at most this.
LIST_TOLERANCE = 1e-4
#: the model's resolution is h.resolution times the smallest power of ten (at most 10**3) that
#: keeps the rounding error within this share of the tolerance.
ROUNDING_SHARE = 0.1


def certifying_resolution(lp: ListProblem) -> int:
    """The smallest ``h.resolution * 10**k`` (k <= 3) whose rounding error
    (:func:`cpscene.lists.rounding_error`) is at most ``ROUNDING_SHARE * LIST_TOLERANCE * |H|``
    of the best-score choice (a lower bound on the optimum's H for lambda >= 0)."""
    base = lp.formulation.h.resolution
    ref = abs(evaluate_lists(lp, {r.room_id: max(r.options, key=lambda o: o.score).id for r in lp.rooms})["H"])
    res = base
    for k in range(4):
        res = base * 10**k
        if rounding_error(lp, res) <= ROUNDING_SHARE * LIST_TOLERANCE * ref:
            break
    return res


def list_certificate(h_exact: float, bound_units: int, resolution: int, error: float) -> dict[str, float]:
    """The certificate of a list-stage answer on the exact H (maximised).

    Every choice's exact H is within ``error`` of its integer objective / ``resolution``, so
    ``certified_bound = bound_units / resolution + error`` bounds the exact optimum from above;
    ``gap_abs = certified_bound - h_exact`` (>= 0), ``gap_rel = gap_abs / |h_exact|``."""
    bound = bound_units / resolution + error
    gap_abs = max(0.0, bound - h_exact)
    gap_rel = gap_abs / abs(h_exact) if h_exact != 0 else (0.0 if gap_abs == 0 else math.inf)
    return {"certified_bound": bound, "gap_abs": gap_abs, "gap_rel": gap_rel, "rounding_error": error}


def interchangeable_rooms(lp: ListProblem) -> list[list[int]]:
    """Groups (two or more) of room indices with equal label sets and equal option lists."""
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, r in enumerate(lp.rooms):
        key = (tuple(sorted(r.labels)), tuple((o.id, o.categories, o.score, o.contributions) for o in r.options))
        groups.setdefault(key, []).append(i)
    return [g for g in groups.values() if len(g) > 1]


def solve_lists(lp: ListProblem, time_limit: float = 10.0, workers: int = 1, seed: int = 0,
                log: bool = False) -> ListSolution:
    """Choose one option per room maximising H1 + lambda * H2 (``log``: CP-SAT's search log on stderr)."""
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit!r}", "time_limit")
    check_seed(seed, "seed")
    for r in lp.rooms:
        if not r.options:
            raise InfeasibleError("no list option", [f"room {r.room_id} has no candidate list"])
    res = certifying_resolution(lp)
    unary, pairwise = integer_coefficients(lp, res)
    m = cp_model.CpModel()
    x = [[m.new_bool_var(f"x[{r.room_id},{o.id}]") for o in r.options] for r in lp.rooms]
    hinted: list[int] = []
    for k, (r, row) in enumerate(zip(lp.rooms, x, strict=True)):
        m.add_exactly_one(row)
        for o, v in zip(r.options, row, strict=True):
            if lp.option_conflicts(o):
                m.add(v == 0)  # two size variants the corpus does not show together
        # hint: the best-scoring allowed option (interchangeable rooms agree, so the hint
        # satisfies their ordering), so that a short limit still ends with an answer
        allowed = [i for i, o in enumerate(r.options) if not lp.option_conflicts(o)] or list(range(len(row)))
        hinted.append(max(allowed, key=lambda i: (unary[k][i], -i)))
        for i, v in enumerate(row):
            m.add_hint(v, int(i == hinted[k]))
    # rooms with the same labels and the same options are interchangeable in H (their pairs
    # with every other room are alike): order their choices (option index non-decreasing)
    for group in interchangeable_rooms(lp):
        idx = [sum(k * v for k, v in enumerate(x[i])) for i in group]
        for lo, hi in zip(idx, idx[1:], strict=False):
            m.add(lo <= hi)
    terms: list[cp_model.LinearExprT] = []
    for k, row in enumerate(x):
        terms.extend(c * v for c, v in zip(unary[k], row, strict=True) if c != 0)
    for (a, b), table in pairwise.items():
        na, nb = len(x[a]), len(x[b])
        y = [[m.new_bool_var(f"y[{a},{b},{i},{j}]") for j in range(nb)] for i in range(na)]
        for i in range(na):
            m.add(sum(y[i]) == x[a][i])
        for j in range(nb):
            m.add(sum(y[i][j] for i in range(na)) == x[b][j])
        for i in range(na):
            for j in range(nb):
                m.add_hint(y[i][j], int(i == hinted[a] and j == hinted[b]))
                if table[i][j] != 0:
                    terms.append(table[i][j] * y[i][j])
    m.maximize(sum(terms))
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.num_workers = int(workers)
    solver.parameters.random_seed = int(seed)
    # Ctrl-C is cpscene's to handle (cpsat.solve_interruptibly), not CP-SAT's: its own handler would
    # swallow the interrupt here and leave SIGINT at the system default for the later searches
    solver.parameters.catch_sigint_signal = False
    if log:
        from cpscene.models.cpsat import stream_log_to_stderr

        stream_log_to_stderr(solver)
    t0 = time.perf_counter()
    status = solver.solve(m)
    wall = time.perf_counter() - t0
    name = solver.status_name(status)
    if status == cp_model.INFEASIBLE or status == cp_model.MODEL_INVALID:
        raise InfeasibleError(f"list model: {name}", [f"house {lp.name}"])
    found = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    choice = {}
    cats = {}
    for k, (r, row) in enumerate(zip(lp.rooms, x, strict=True)):
        # no answer within the limit (a very large house): the hinted best-score choice
        i = next(i for i, v in enumerate(row) if solver.value(v)) if found else hinted[k]
        choice[r.room_id] = r.options[i].id
        cats[r.room_id] = r.options[i].categories
    ev = evaluate_lists(lp, choice)
    raw_bound = solver.best_objective_bound
    bound_units = int(round(raw_bound)) if math.isfinite(raw_bound) else sum(max(row) for row in unary) + sum(
        max(max(r) for r in t) for t in pairwise.values())
    cert = list_certificate(ev["H"], bound_units, res, rounding_error(lp, res))
    return ListSolution(
        choice=choice,
        H1=ev["H1"],
        H2=ev["H2"],
        objective=ev["H"],
        objective_units=int(round(solver.objective_value)) if found else integer_objective(lp, choice, res),
        bound_units=bound_units,
        bound=bound_units / res,
        status=name,
        wall_time=wall,
        categories=cats,
        resolution=res,
        **cert,
    )


__all__ = [
    "LIST_TOLERANCE",
    "ListSolution",
    "certifying_resolution",
    "interchangeable_rooms",
    "list_certificate",
    "solve_lists",
]
