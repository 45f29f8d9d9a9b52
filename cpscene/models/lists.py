"""CP-SAT model of the house-level list recommendation (paper 5.2.2).

Two exact forms of H = H1 + lambda * H2, both maximised in integer units:

- the **category form** (``h2 = "distinct"`` (default) and ``"expectation"``, :mod:`cpscene.listform`): per group of
  interchangeable rooms (equal labels and options) the number of rooms taking each option, per
  category (and, for ``distinct``, per category set) the number of the group's lists holding it
  (being it), and H2 through C(n, 2) inside a group and n_g * n_h between groups that share a
  label. Its size grows with categories and options, not with pairs of options, and identical
  rooms carry no symmetry;
- the **pairwise form** (``jaccard``, ``paper`` and options without per-category contributions):
  ``x[r, o]`` per room and option, and for every label-sharing room pair ``y[a, b, i, j]`` with the
  aggregated transportation constraints ``sum_j y[i, j] = x[a, i]``, ``sum_i y[i, j] = x[b, j]``
  (with Booleans ``y[i, j] = x[a, i] * x[b, j]`` exactly, whatever the sign of lambda), the
  coefficients of :func:`cpscene.lists.integer_coefficients`; ``h2 = "paper"`` has no pairs.

Options holding a conflict pair of ``ListProblem.conflicts`` are fixed to 0. The exhaustive
enumerator evaluates the same integers (:func:`cpscene.lists.integer_objective`). The resolution
is refined until the rounding error is small against the tolerance, and the answer's status is
certified on the exact H (:func:`list_certificate`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ortools.sat.python import cp_model

from cpscene.errors import InfeasibleError, InputError
from cpscene.limits import check_seed
from cpscene.listform import CategoryForm, Item, category_form, holds, interchangeable_rooms
from cpscene.lists import (
    evaluate_lists,
    greedy_lists,
    integer_coefficients,
    integer_objective,
    rounding_error,
)
from cpscene.models import cpsat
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


def _hint(lp: ListProblem) -> list[int]:
    """:func:`cpscene.lists.greedy_lists` with the rooms of each interchangeable group in option
    order (the models' symmetry breaking): the hint and the fallback."""
    index = greedy_lists(lp)
    for group in interchangeable_rooms(lp):
        for i, o in zip(group, sorted(index[i] for i in group), strict=True):
            index[i] = o
    return index


def _pairwise_model(
    m: cp_model.CpModel, lp: ListProblem, res: int, hinted: list[int]
) -> Callable[[Callable[[Any], int]], list[int]]:
    """Per-room option Booleans, per label-sharing pair the product Booleans y[i, j] with the
    aggregated transportation constraints (exact for any sign of lambda); rooms with equal
    labels and options ordered (they are interchangeable in H). Returns the decoder."""
    unary, pairwise = integer_coefficients(lp, res)
    x = [[m.new_bool_var(f"x[{r.room_id},{o.id}]") for o in r.options] for r in lp.rooms]
    for k, (r, row) in enumerate(zip(lp.rooms, x, strict=True)):
        m.add_exactly_one(row)
        for o, v in zip(r.options, row, strict=True):
            if lp.option_conflicts(o):
                m.add(v == 0)  # two size variants the corpus does not show together
            m.add_hint(v, int(v is row[hinted[k]]))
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

    def decode(value: Callable[[Any], int]) -> list[int]:
        return [next(i for i, v in enumerate(row) if value(v)) for row in x]

    return decode


def _category_model(
    m: cp_model.CpModel, lp: ListProblem, form: CategoryForm, res: int, hinted: list[int]
) -> Callable[[Callable[[Any], int]], list[int]]:
    """The category form (:mod:`cpscene.listform`): per group of interchangeable rooms the
    number of rooms taking each option, per item (category or category set) its count; C(n, 2)
    of a group by :func:`_comb2`, a count times a single room's Boolean by one linear
    inequality, the counts of two groups through C(n_g + n_h, 2). Returns the decoder (rooms of
    a group take the group's options in option order)."""
    terms: list[cp_model.LinearExprT] = []
    counts: list[list[Any]] = []
    n: dict[tuple[int, Item], Any] = {}
    for g, rooms in enumerate(form.groups):
        k = len(rooms)
        room = lp.rooms[rooms[0]]
        row = []
        for o_idx, o in enumerate(room.options):
            v = m.new_bool_var(f"m[{g},{o.id}]") if k == 1 else m.new_int_var(0, k, f"m[{g},{o.id}]")
            if lp.option_conflicts(o):
                m.add(v == 0)  # two size variants the corpus does not show together
            m.add_hint(v, sum(hinted[i] == o_idx for i in rooms))
            row.append(v)
            coef = round(res * form.unary[g][o_idx])
            if coef:
                terms.append(coef * v)
        m.add(sum(row) == k)
        counts.append(row)
    items = [*form.within, *((g, item) for g, _, item in form.cross), *((h, item) for _, h, item in form.cross)]
    for g, item in dict.fromkeys(items):
        row, room = counts[g], lp.rooms[form.groups[g][0]]
        held = [v for v, o in zip(row, room.options, strict=True) if holds(o.categories, item)]
        if len(held) == 1:
            n[(g, item)] = held[0]
        elif form.size(g) == 1:
            n[(g, item)] = sum(held)
        else:
            nv = m.new_int_var(0, form.size(g), f"n[{g},{_name(item)}]")
            m.add(nv == sum(held))
            n[(g, item)] = nv
    # n_g n_h of two groups of 2+ rooms is C(n_g + n_h, 2) - C(n_g, 2) - C(n_h, 2) (exact on the
    # integers): the two C(n, 2) join the groups' own terms, so a product only remains where that
    # leaves a negative coefficient, and then with the (small) difference of the two weights
    within = {key: round(res * w) for key, w in form.within.items()}
    joined: dict[tuple[int, int, Item], int] = {}
    for (g, h, c), w in form.cross.items():
        coef = round(res * w)
        kg, kh = form.size(g), form.size(h)
        if coef == 0:
            continue
        if min(kg, kh) > 1:
            joined[(g, h, c)] = coef
            within[(g, c)] = within.get((g, c), 0) - coef
            within[(h, c)] = within.get((h, c), 0) - coef
            continue
        p = m.new_int_var(0, kg * kh, f"p[{g},{h},{_name(c)}]")
        # a count times a Boolean: linear and exact (an AND for two Booleans)
        b, cnt, big = (n[(g, c)], n[(h, c)], kh) if kg == 1 else (n[(h, c)], n[(g, c)], kg)
        if coef > 0:  # minimised: p = cnt * b is the least p >= cnt - big (1 - b)
            m.add(p >= cnt - big * (1 - b))
        else:  # maximised: the largest p <= cnt, p <= big * b
            m.add(p <= cnt)
            m.add(p <= big * b)
        terms.append(-coef * p)
    for (g, c), coef in within.items():
        if coef and form.size(g) > 1:
            terms.append(-coef * _comb2(m, n[(g, c)], form.size(g), coef, f"{g},{_name(c)}"))
    for (g, h, c), coef in joined.items():
        both = n[(g, c)] + n[(h, c)]
        terms.append(-coef * _comb2(m, both, form.size(g) + form.size(h), coef, f"{g}+{h},{_name(c)}"))
    m.maximize(sum(terms) + round(res * form.constant))

    def decode(value: Callable[[Any], int]) -> list[int]:
        out = [0] * len(lp.rooms)
        for g, rooms in enumerate(form.groups):
            taken = [o for o, v in enumerate(counts[g]) for _ in range(value(v))]
            for i, o in zip(rooms, taken, strict=True):
                out[i] = o
        return out

    return decode


def _comb2(m: cp_model.CpModel, count: Any, k: int, coef: int, name: str) -> Any:
    """A variable equal to C(count, 2) where the objective term ``-coef * t`` needs it, for an
    integer ``count`` in [0, k]: for ``coef > 0`` (minimised) the tangents of C(n, 2) at the
    integers (exact and the convex envelope), else the product ``count * count``."""
    t = m.new_int_var(0, math.comb(k, 2), f"t[{name}]")
    if coef > 0:
        for q in range(k):
            m.add(t >= math.comb(q, 2) + q * (count - q))
    else:
        sq = m.new_int_var(0, k * k, f"sq[{name}]")
        m.add_multiplication_equality(sq, [count, count])
        m.add(2 * t == sq - count)
    return t


def _name(item: Item) -> str:
    return item if isinstance(item, str) else "=" + "+".join(sorted(item))


def solve_lists(lp: ListProblem, time_limit: float = 10.0, workers: int = 1, seed: int = 0,
                log: bool = False) -> ListSolution:
    """Choose one option per room maximising H1 + lambda * H2 (the category form when it
    applies, else the pairwise form); the answer is certified on the exact H. ``log``: CP-SAT's
    search log on stderr."""
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit!r}", "time_limit")
    check_seed(seed, "seed")
    for r in lp.rooms:
        if not r.options:
            raise InfeasibleError("no list option", [f"room {r.room_id} has no candidate list"])
    res = certifying_resolution(lp)
    form = category_form(lp)
    m = cp_model.CpModel()
    hinted = _hint(lp)
    decode = _pairwise_model(m, lp, res, hinted) if form is None else _category_model(m, lp, form, res, hinted)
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
    if cpsat.COMPLETE_HINTS:
        cpsat.complete_hint(m)  # google/or-tools#5288: only a complete, feasible hint reaches presolve
    status = solver.solve(m)
    wall = time.perf_counter() - t0
    name = solver.status_name(status)
    if status in (cp_model.INFEASIBLE, cp_model.MODEL_INVALID):
        raise InfeasibleError(f"list model: {name}", [f"house {lp.name}"])
    found = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    # no answer within the limit (a very large house): the hint (greedy_lists)
    index = decode(solver.value) if found else hinted
    choice = {r.room_id: r.options[i].id for r, i in zip(lp.rooms, index, strict=True)}
    cats = {r.room_id: r.options[i].categories for r, i in zip(lp.rooms, index, strict=True)}
    ev = evaluate_lists(lp, choice)
    units = integer_objective(lp, choice, res)
    raw_bound = solver.best_objective_bound
    # without a finite bound nothing is certified (gap infinite)
    bound_units = int(round(raw_bound)) if found and math.isfinite(raw_bound) else None
    err = rounding_error(lp, res)
    cert = (list_certificate(ev["H"], bound_units, res, err) if bound_units is not None else
            {"certified_bound": math.inf, "gap_abs": math.inf, "gap_rel": math.inf, "rounding_error": err})
    return ListSolution(
        choice=choice,
        H1=ev["H1"],
        H2=ev["H2"],
        objective=ev["H"],
        objective_units=units,
        bound_units=bound_units if bound_units is not None else units,
        bound=(bound_units if bound_units is not None else math.inf) / res,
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
