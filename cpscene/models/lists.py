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

from ortools.sat.python import cp_model

from cpscene.errors import InfeasibleError, InputError
from cpscene.limits import check_seed
from cpscene.lists import evaluate_lists, integer_coefficients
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

    @property
    def optimal(self) -> bool:
        return self.status == "OPTIMAL"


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
    unary, pairwise = integer_coefficients(lp)
    m = cp_model.CpModel()
    x = [[m.new_bool_var(f"x[{r.room_id},{o.id}]") for o in r.options] for r in lp.rooms]
    for r, row in zip(lp.rooms, x, strict=True):
        m.add_exactly_one(row)
        for o, v in zip(r.options, row, strict=True):
            if lp.option_conflicts(o):
                m.add(v == 0)  # two size variants the corpus does not show together
    # rooms with the same labels and the same options are interchangeable in H (their pairs
    # with every other room are alike): order their choices (option index non-decreasing)
    for group in interchangeable_rooms(lp):
        idx = [sum(k * v for k, v in enumerate(x[i])) for i in group]
        for a, b in zip(idx, idx[1:], strict=False):
            m.add(a <= b)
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
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        raise InfeasibleError(f"list model: {name}", [f"house {lp.name}"])
    choice = {}
    cats = {}
    for r, row in zip(lp.rooms, x, strict=True):
        k = next(i for i, v in enumerate(row) if solver.value(v))
        choice[r.room_id] = r.options[k].id
        cats[r.room_id] = r.options[k].categories
    ev = evaluate_lists(lp, choice)
    res = lp.formulation.h.resolution
    return ListSolution(
        choice=choice,
        H1=ev["H1"],
        H2=ev["H2"],
        objective=ev["H"],
        objective_units=int(round(solver.objective_value)),
        bound_units=int(round(solver.best_objective_bound)),
        bound=solver.best_objective_bound / res,
        status=name,
        wall_time=wall,
        categories=cats,
    )


__all__ = ["ListSolution", "interchangeable_rooms", "solve_lists"]
