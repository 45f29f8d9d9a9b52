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

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ortools.sat.python import cp_model

from cpscene.errors import InfeasibleError, InputError
from cpscene.limits import check_seed
from cpscene.listform import (
    CategoryForm,
    Item,
    category_form,
    form_objective,
    form_rounding_error,
    holds,
    interchangeable_rooms,
)
from cpscene.lists import (
    evaluate_lists,
    greedy_lists,
    integer_coefficients,
    integer_objective,
    rounding_error,
)
from cpscene.log import logger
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
    #: CP-SAT's time of the parts' searches (s); ``wall_time`` is the whole call's.
    search_time: float = 0.0
    #: independent parts of the house solved apart (:func:`components`).
    parts: int = 1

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


def certifying_resolution(lp: ListProblem, form: CategoryForm | None = None) -> int:
    """The smallest ``h.resolution * 10**k`` (k <= 3) whose rounding error
    (:func:`cpscene.lists.rounding_error`) is at most ``ROUNDING_SHARE * LIST_TOLERANCE * |H|``
    of the best-score choice (a lower bound on the optimum's H for lambda >= 0). ``form``: the
    category form of ``lp`` when it is already built."""
    base = lp.formulation.h.resolution
    ref = abs(evaluate_lists(lp, {r.room_id: max(r.options, key=lambda o: o.score).id for r in lp.rooms})["H"])
    res = base
    for k in range(4):
        res = base * 10**k
        error = form_rounding_error(form, res) if form is not None else rounding_error(lp, res)
        if error <= ROUNDING_SHARE * LIST_TOLERANCE * ref:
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
    # per item, the objective's penalty terms (coef, var) of its H2 (the objective holds -coef * var)
    penalty: dict[Item, list[tuple[int, Any]]] = {}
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
        else:  # a variable of its own (also for one room): the cuts' many lines name it, not the sum
            nv = m.new_int_var(0, form.size(g), f"n[{g},{_name(item)}]")
            m.add(nv == sum(held))
            n[(g, item)] = nv

    def at_hint(g: int, item: Item) -> int:
        """The count of ``(g, item)`` in the hint."""
        return sum(holds(lp.rooms[i].options[hinted[i]].categories, item) for i in form.groups[g])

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
        penalty.setdefault(c, []).append((coef, p))
    for (g, c), coef in within.items():
        if coef and form.size(g) > 1:
            penalty.setdefault(c, []).append(
                (coef, _comb2(m, n[(g, c)], form.size(g), coef, f"{g},{_name(c)}", at_hint(g, c))))
    for (g, h, c), coef in joined.items():
        both = n[(g, c)] + n[(h, c)]
        penalty.setdefault(c, []).append(
            (coef, _comb2(m, both, form.size(g) + form.size(h), coef, f"{g}+{h},{_name(c)}",
                          at_hint(g, c) + at_hint(h, c))))
    for pen in penalty.values():
        terms.extend(-coef * v for coef, v in pen)
    if CONVEX_CUTS and coupled_groups(form):
        crossed = dict.fromkeys(c for _, _, c in form.cross)
        assignments = _label_assignments(lp, form)
        for c in crossed:
            _convex_cut(m, lp, form, c, n, penalty.get(c, []), res, assignments, hinted)
    m.maximize(sum(terms) + round(res * form.constant))

    def decode(value: Callable[[Any], int]) -> list[int]:
        out = [0] * len(lp.rooms)
        for g, rooms in enumerate(form.groups):
            taken = [o for o, v in enumerate(counts[g]) for _ in range(value(v))]
            for i, o in zip(rooms, taken, strict=True):
                out[i] = o
        return out

    return decode


#: add the convex lower bound of every coupled item's penalty (:func:`_convex_cut`) to the
#: category model: redundant for the integers, it closes the LP bound at building scale.
CONVEX_CUTS = True


def coupled_groups(form: CategoryForm) -> bool:
    """Whether two groups of two or more rooms each share a label and an item: then the category
    model gets the convex cuts (:func:`_convex_cut`) and stops at :data:`BUILDING_GAP`. On the
    suite's houses (single rooms and a few repeated ones) the products' own relaxation proves the
    optimum faster without them (0.2-0.4 s against 0.7-1.3 s)."""
    return any(form.size(g) > 1 and form.size(h) > 1 for g, h, _ in form.cross)

#: tangents of a clique's square over its whole range, and near the hint's value.
CUT_TANGENTS = 16
CUT_TANGENTS_NEAR = 8


def _label_assignments(lp: ListProblem, form: CategoryForm) -> list[list[str]]:
    """Ways of giving every group one of its labels, each a partition of the groups into cliques
    (two groups with one label share it) for :func:`_convex_cut`: first each group's label held by
    the most rooms of the house (ties: by name), then for every label that some group holds besides
    another one, that label wherever a group holds it."""
    held: dict[str, int] = {}
    for r in lp.rooms:
        for lab in set(r.labels):
            held[lab] = held.get(lab, 0) + 1
    labels = [sorted(set(lp.rooms[rooms[0]].labels)) for rooms in form.groups]
    primary = [max(labs, key=lambda lab: held[lab]) if labs else "" for labs in labels]
    out = [primary]
    for lab in sorted({lab for labs in labels if len(labs) > 1 for lab in labs}):
        other = [lab if lab in labs else p for labs, p in zip(labels, primary, strict=True)]
        if other not in out:
            out.append(other)
    return out


def _convex_cut(
    m: cp_model.CpModel, lp: ListProblem, form: CategoryForm, item: Item, n: dict[tuple[int, Item], Any],
    penalty: list[tuple[int, Any]], res: int, assignments: list[list[str]], hinted: list[int],
) -> None:
    """Valid convex lower bounds on one item's H2 penalty, added as constraints (one per label
    assignment of :func:`_label_assignments`).

    The item's penalty is ``P(n) = sum_g w_g C(n_g, 2) + sum_{g<h sharing a label} (w_g + w_h) / 2 n_g n_h``
    (``w_g`` = :attr:`CategoryForm.weights`, ``n_g`` the group's rooms holding the item): a quadratic form
    whose off-diagonal is the arithmetic mean of the diagonal's and is indefinite when the weights differ,
    so the products' LP relaxation is weak (12 % of H at 200 rooms). With the groups partitioned into
    cliques by an assignment of labels (two groups of one clique share that label), Cauchy-Schwarz
    (``sqrt(w_g w_h) <= (w_g + w_h) / 2``) gives, for n >= 0 and w >= 0,

        P(n) >= sum_L 1/2 (sum_{g in L} sqrt(w_g) n_g)^2 - 1/2 sum_g w_g n_g
                + sum_{g<h} r_gh max(0, k_h n_g + k_g n_h - k_g k_h),

    exact when a clique's weights are equal: ``r_gh`` is what the squares leave of the pair's weight,
    ``(w_g + w_h) / 2 - sqrt(w_g w_h)`` in a clique and all of it between cliques, on the product's
    McCormick envelope. Each square is bounded below by tangents ``2 t q - t^2``; every coefficient is
    rounded towards a smaller right-hand side and the item's rounding error (integer against exact
    penalty) plus one unit per clique is subtracted, so no integer choice is cut off: the model stays
    exact, its LP bound tightens."""
    groups = [g for g in range(len(form.groups)) if (g, item) in n and (g, item) in form.weights]
    w = {g: form.weights[(g, item)] for g in groups}
    if not penalty or any(v < 0 for v in w.values()):
        return
    root = {g: math.sqrt(w[g]) for g in groups}
    # the item's rounding error in units: |integer - res * exact penalty| over every choice
    error = sum(abs(res * v - round(res * v)) * math.comb(form.size(g), 2)
                for (g, c), v in form.within.items() if c == item)
    error += sum(abs(res * v - round(res * v)) * form.size(g) * form.size(h)
                 for (g, h, c), v in form.cross.items() if c == item)
    pairs = [(g, h) for (g, h, c) in form.cross if c == item and g in w and h in w]
    linear = sum(math.ceil(res * w[g] / 2) * n[(g, item)] for g in groups)
    exact = sum(coef * v for coef, v in penalty)
    products: dict[tuple[int, int], Any] = {}
    squares: dict[tuple[int, ...], Any] = {}
    for labels in assignments:
        cliques: dict[str, list[int]] = {}
        for g in groups:
            cliques.setdefault(labels[g], []).append(g)
        rhs = []
        for members in cliques.values():
            key = tuple(members)
            if key not in squares:
                squares[key] = _square(m, lp, form, item, n, members, root, res, hinted)
            if squares[key] is not None:
                rhs.append(squares[key])
        for g, h in pairs:
            mean = (w[g] + w[h]) / 2
            coef = math.floor(res * (mean - root[g] * root[h] if labels[g] == labels[h] else mean))
            if coef <= 0:
                continue
            if (g, h) not in products:
                kg, kh = form.size(g), form.size(h)
                mc = m.new_int_var(0, kg * kh, f"mc[{_name(item)},{g},{h}]")
                m.add(mc >= kh * n[(g, item)] + kg * n[(h, item)] - kg * kh)
                products[(g, h)] = mc
            rhs.append(coef * products[(g, h)])
        if rhs:
            m.add(exact >= sum(rhs) - linear - (math.ceil(error) + len(cliques)))


def _square(
    m: cp_model.CpModel, lp: ListProblem, form: CategoryForm, item: Item, n: dict[tuple[int, Item], Any],
    members: list[int], root: dict[int, float], res: int, hinted: list[int],
) -> Any:
    """A variable at most ``res / 2 (sum_g sqrt(w_g) n_g)^2`` (plus one unit) in every integer choice and at
    least the tangents of that square (rounded down) at :data:`CUT_TANGENTS` points of its range and
    :data:`CUT_TANGENTS_NEAR` points about the hint's value; None for an empty range."""
    top = sum(root[g] * form.size(g) for g in members)
    if top <= 0:
        return None
    near = sum(root[g] * sum(holds(lp.rooms[i].options[hinted[i]].categories, item) for i in form.groups[g])
               for g in members)
    points = {top * k / CUT_TANGENTS for k in range(CUT_TANGENTS + 1)}
    step = top / (CUT_TANGENTS * CUT_TANGENTS_NEAR)
    points |= {min(top, max(0.0, near + step * (k - CUT_TANGENTS_NEAR // 2))) for k in range(CUT_TANGENTS_NEAR)}
    sq = m.new_int_var(0, math.ceil(res * top * top / 2), f"cs[{_name(item)},{'+'.join(map(str, members))}]")
    for t in sorted(points):
        m.add(sq >= sum(math.floor(res * t * root[g]) * n[(g, item)] for g in members) - math.ceil(res * t * t / 2))
    return sq


#: C(n, 2) of a count in [0, k] gets a line at every integer below this, then at a geometric
#: sequence (ratio COMB2_RATIO): at 268 rooms of one kind the lines at every integer were 30 000
#: constraints and made the first LP solve take 3 s.
COMB2_DENSE = 16
COMB2_RATIO = 1.25


def comb2_points(k: int, near: int = 0) -> list[int]:
    """The integers q whose lines ``C(q, 2) + q (n - q)`` bound C(n, 2) from below for n in [0, k]
    (:func:`_comb2`): all of 0..k-1 when k <= COMB2_DENSE, else those below COMB2_DENSE, those
    within COMB2_DENSE / 2 of ``near`` (the hint's count) and a geometric sequence up to k - 1."""
    points = sorted(set(range(min(k, COMB2_DENSE)))
                    | set(range(max(0, near - COMB2_DENSE // 2), min(k, near + COMB2_DENSE // 2))))
    q = float(COMB2_DENSE)
    while int(q) < k - 1:
        points.append(int(q))
        q = max(q * COMB2_RATIO, q + 1)
    return sorted(set(points) | ({k - 1} if k > 0 else set()))


def _comb2(m: cp_model.CpModel, count: Any, k: int, coef: int, name: str, near: int = 0) -> Any:
    """A variable equal to C(count, 2) where the objective term ``-coef * t`` needs it, for an
    integer ``count`` in [0, k]: for ``coef > 0`` (minimised) the lines through C(n, 2) at the
    integers q and q + 1 (:func:`comb2_points`: all of them for a small k, exact and the convex
    envelope; for a large k the dense start and a geometric sequence beyond, each line below C(n, 2)
    at every integer, so the model is a relaxation, exact where the lines are), else the product
    ``count * count``."""
    t = m.new_int_var(0, math.comb(k, 2), f"t[{name}]")
    if coef > 0:
        for q in comb2_points(k, near):
            m.add(t >= math.comb(q, 2) + q * (count - q))
    else:
        sq = m.new_int_var(0, k * k, f"sq[{name}]")
        m.add_multiplication_equality(sq, [count, count])
        m.add(2 * t == sq - count)
    return t


def _name(item: Item) -> str:
    return item if isinstance(item, str) else "=" + "+".join(sorted(item))


#: a part with coupled groups (:func:`coupled_groups`) or a group of more than COMB2_DENSE rooms
#: stops when CP-SAT's relative gap (integer units) is this.
BUILDING_GAP = 0.5 * LIST_TOLERANCE
#: CP-SAT's presolve on the category model (off: at 200 rooms it took longer than the search).
CATEGORY_PRESOLVE = False
#: further CP-SAT parameters of the list searches (experiments).
EXTRA_PARAMETERS: dict[str, Any] = {}
#: the share of the time limit, and the seconds, kept for scoring the answer after the searches
#: (and for CP-SAT stopping a little after its limit).
FINISH_SHARE = 0.03
FINISH_S = 0.2
#: the least time a component's search is given (s), however little is left.
MIN_COMPONENT_TIME = 0.05


def components(lp: ListProblem) -> list[list[int]]:
    """Room indices of the independent parts of the list problem: rooms linked by shared labels
    (H2 only pairs rooms that share one, H1 is per room), in order of first room. H is the sum of
    the parts' H, so each part is solved alone and the bounds add up."""
    parent = list(range(len(lp.rooms)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    first: dict[str, int] = {}
    for i, r in enumerate(lp.rooms):
        for lab in r.labels:
            if lab in first:
                parent[find(i)] = find(first[lab])
            else:
                first[lab] = i
    parts: dict[int, list[int]] = {}
    for i in range(len(lp.rooms)):
        parts.setdefault(find(i), []).append(i)
    return list(parts.values())


@dataclass(frozen=True)
class _Part:
    index: list[int]
    objective_units: int
    #: CP-SAT's bound in integer units (None: no answer or no finite bound).
    bound_units: int | None
    status: str
    error: float
    wall: float


def _solve_part(sub: ListProblem, form: CategoryForm | None, res: int, hinted: list[int], end: float,
                workers: int, seed: int, log: bool) -> _Part:
    """One model (the category form when it applies, else the pairwise form) of ``sub``, solved
    until the ``end`` (``time.perf_counter()``) that includes building it."""
    m = cp_model.CpModel()
    decode = _pairwise_model(m, sub, res, hinted) if form is None else _category_model(m, sub, form, res, hinted)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = int(workers)
    solver.parameters.random_seed = int(seed)
    # Ctrl-C is cpscene's to handle (cpsat.solve_interruptibly), not CP-SAT's: its own handler would
    # swallow the interrupt here and leave SIGINT at the system default for the later searches
    solver.parameters.catch_sigint_signal = False
    if form is not None:
        # the category model's LP bound is what certifies it: every constraint (the convex cuts)
        # in the LP from the start, and no presolve (at building scale it took the whole limit)
        solver.parameters.cp_model_presolve = CATEGORY_PRESOLVE
        solver.parameters.add_lp_constraints_lazily = False
        if coupled_groups(form) or any(len(g) > COMB2_DENSE for g in form.groups):
            # a building's part (cuts, or sparse lines) stops once it is proven within the tolerance
            # (the rounding error takes at most ROUNDING_SHARE of it): without presolve the last
            # units of a proof can take the whole limit (b025's 19 bedrooms: 2 units of 254 million
            # open after 9.4 s). A small house's search runs to its full proof
            solver.parameters.relative_gap_limit = BUILDING_GAP
    for key, value in EXTRA_PARAMETERS.items():
        setattr(solver.parameters, key, value)
    if log:
        from cpscene.models.cpsat import stream_log_to_stderr

        stream_log_to_stderr(solver)
    t0 = time.perf_counter()
    if cpsat.COMPLETE_HINTS:
        cpsat.complete_hint(m)  # google/or-tools#5288: only a complete, feasible hint reaches presolve
    solver.parameters.max_time_in_seconds = max(MIN_COMPONENT_TIME, end - time.perf_counter())
    status = solver.solve(m)
    wall = time.perf_counter() - t0
    name = solver.status_name(status)
    if status in (cp_model.INFEASIBLE, cp_model.MODEL_INVALID):
        raise InfeasibleError(f"list model: {name}", [f"house {sub.name}"])
    found = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    # no answer within the limit (a very large house): the hint (greedy_lists)
    index = decode(solver.value) if found else list(hinted)
    if form is not None:
        units = int(form_objective(sub, form, index, res))
        error = form_rounding_error(form, res)
    else:
        units = integer_objective(sub, {r.room_id: r.options[i].id for r, i in zip(sub.rooms, index, strict=True)},
                                  res)
        error = rounding_error(sub, res)
    raw = solver.best_objective_bound
    # without a finite bound nothing is certified (gap infinite)
    bound = int(round(raw)) if found and math.isfinite(raw) else None
    return _Part(index, units, bound, name, error, wall)


def solve_lists(lp: ListProblem, time_limit: float = 10.0, workers: int = 1, seed: int = 0,
                log: bool = False) -> ListSolution:
    """Choose one option per room maximising H1 + lambda * H2 (the category form when it
    applies, else the pairwise form); the answer is certified on the exact H. ``log``: CP-SAT's
    search log on stderr.

    ``time_limit`` covers the whole call (model building included). The house's independent
    parts (:func:`components`) are solved one after another, smallest first, each given the time
    left in proportion to its rooms (a part that finishes early leaves its time to the next); the
    certified bound is the sum of the parts' bounds plus their rounding errors."""
    t_start = time.perf_counter()
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit!r}", "time_limit")
    check_seed(seed, "seed")
    for r in lp.rooms:
        if not r.options:
            raise InfeasibleError("no list option", [f"room {r.room_id} has no candidate list"])
    # what follows the searches (the exact H of the choice) is kept out of their time
    deadline = t_start + max(time_limit / 2, time_limit * (1.0 - FINISH_SHARE) - FINISH_S)
    whole_form = category_form(lp)
    res = certifying_resolution(lp, whole_form)
    hinted = _hint(lp)
    parts = components(lp) if whole_form is not None else [list(range(len(lp.rooms)))]
    parts.sort(key=len)
    index = list(hinted)
    bound_units: int | None = 0
    units = 0
    error = 0.0
    statuses = []
    search = 0.0
    for k, part in enumerate(parts):
        sub = lp if len(parts) == 1 else dataclasses.replace(lp, rooms=tuple(lp.rooms[i] for i in part))
        form = whole_form if len(parts) == 1 else category_form(sub)
        now = time.perf_counter()
        share = (deadline - now) * len(part) / sum(len(p) for p in parts[k:])
        got = _solve_part(sub, form, res, [hinted[i] for i in part], now + share, workers, seed, log)
        for i, o in zip(part, got.index, strict=True):
            index[i] = o
        units += got.objective_units
        error += got.error
        bound_units = None if bound_units is None or got.bound_units is None else bound_units + got.bound_units
        statuses.append(got.status)
        search += got.wall
        logger.debug("list part %d/%d: %d rooms, %.2f s of %.2f s, %s, %d units, bound %s", k + 1, len(parts),
                   len(part), got.wall, share, got.status, got.objective_units, got.bound_units)
    status = next((s for s in ("UNKNOWN", "FEASIBLE") if s in statuses), statuses[0] if statuses else "OPTIMAL")
    choice = {r.room_id: r.options[i].id for r, i in zip(lp.rooms, index, strict=True)}
    cats = {r.room_id: r.options[i].categories for r, i in zip(lp.rooms, index, strict=True)}
    ev = evaluate_lists(lp, choice)
    cert = (list_certificate(ev["H"], bound_units, res, error) if bound_units is not None else
            {"certified_bound": math.inf, "gap_abs": math.inf, "gap_rel": math.inf, "rounding_error": error})
    return ListSolution(
        choice=choice,
        H1=ev["H1"],
        H2=ev["H2"],
        objective=ev["H"],
        objective_units=units,
        bound_units=bound_units if bound_units is not None else units,
        bound=(bound_units if bound_units is not None else math.inf) / res,
        status=status,
        wall_time=time.perf_counter() - t_start,
        categories=cats,
        resolution=res,
        search_time=search,
        parts=len(parts),
        **cert,
    )


__all__ = [
    "LIST_TOLERANCE",
    "ListSolution",
    "certifying_resolution",
    "components",
    "interchangeable_rooms",
    "list_certificate",
    "solve_lists",
]
