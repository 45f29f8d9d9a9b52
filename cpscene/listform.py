"""The category form of the list objective: H with the expectation (or distinct) H2 written over category
counts of groups of interchangeable rooms (what the CP-SAT list model solves; the enumerator
evaluates the same integers).

For ``h2 = "expectation"`` the distance of two rooms' lists A and B is
``d = 1/2 (sum_{c in A - B} E_i(c) + sum_{c in B - A} E_j(c))``, where ``E_i(c)`` is category
c's contribution in room i (it depends on the room's labels, not on the option). With
``s_i(A) = sum_{c in A} E_i(c)`` (the option's score),
``d = 1/2 (s_i(A) + s_j(B) - sum_{c in A and B} (E_i(c) + E_j(c)))``, so

    H = sum_i s_i(o_i) (1 + lambda deg_i / 2)
        - sum_g sum_c lambda E_g(c) C(n_gc, 2)
        - sum_{g < h sharing a label} sum_c lambda/2 (E_g(c) + E_h(c)) n_gc n_hc

with ``deg_i`` the number of rooms sharing a label with room i, groups g of rooms with equal
labels and options (every pair inside a group shares a label), and ``n_gc`` the number of
rooms of g whose list holds c. The form applies when every option carries contributions,
its score is their sum and a category's contribution does not depend on the option; otherwise
(and for ``jaccard`` / ``paper``) the list model uses the pairwise form of
:func:`cpscene.lists.integer_coefficients`.

``h2 = "distinct"`` adds ``u_ij [L_i != L_j]`` to each pair's distance (``u_ij`` the pair's
:func:`cpscene.lists.pair_unit`). Options of a room are distinct category sets, so the pairs of
equal lists inside a group are ``sum_S C(n_gS, 2)`` and between two groups ``sum_S n_gS n_hS``,
``n_gS`` the number of rooms of g whose list *is* S: the same two kinds of terms as the
categories', with items "list equals S" besides "list holds c", and a constant
``lambda sum_pairs u_ij``:

    + lambda sum_{i<j} u_ij - sum_g sum_S lambda u_g C(n_gS, 2) - sum_{g<h} sum_S lambda u_gh n_gS n_hS
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from cpscene.problem import ListProblem

#: a score equals the sum of its contributions within this (floats).
SUM_TOLERANCE = 1e-9


def interchangeable_rooms(lp: ListProblem) -> list[list[int]]:
    """Groups of room indices with equal label sets and equal option lists (singletons
    included, in order of first room)."""
    groups: dict[tuple[object, ...], list[int]] = {}
    # a building's rooms of one kind share one options tuple (build_list_problem): its key once
    keys: dict[int, tuple[object, ...]] = {}
    for i, r in enumerate(lp.rooms):
        if id(r.options) not in keys:
            keys[id(r.options)] = tuple((o.id, o.categories, o.score, o.contributions) for o in r.options)
        groups.setdefault((tuple(sorted(r.labels)), keys[id(r.options)]), []).append(i)
    return list(groups.values())


#: what a term counts per group: a category (the rooms whose list holds it) or a category set
#: (the rooms whose list is exactly that set, ``h2 = "distinct"``).
Item = str | frozenset[str]


def holds(categories: Sequence[str], item: Item) -> bool:
    """Whether a list with ``categories`` counts for ``item``."""
    return item in categories if isinstance(item, str) else frozenset(categories) == item


@dataclass(frozen=True)
class CategoryForm:
    #: room indices per group.
    groups: tuple[tuple[int, ...], ...]
    #: per group and option: s(o) (1 + lambda deg / 2).
    unary: tuple[tuple[float, ...], ...]
    #: (group, item) -> the coefficient of C(n_g,item, 2) (groups of 2+ rooms): lambda E_g(c)
    #: for a category, lambda u_g for a category set.
    within: Mapping[tuple[int, Item], float]
    #: (group, group, item) -> the coefficient of n_g,item n_h,item: lambda / 2 (E_g(c) + E_h(c))
    #: for a category, lambda u_gh for a category set.
    cross: Mapping[tuple[int, int, Item], float]
    #: lambda sum_pairs u_ij (``distinct``; 0 otherwise).
    constant: float = 0.0
    #: (group, item) -> lambda E_g(c) for a category, lambda u_g for a category set, for every
    #: item of a term: ``within`` is this weight, ``cross`` the mean of the two groups' weights
    #: (what the list model's convex bound, :func:`cpscene.models.lists.convex_cuts`, is built of).
    weights: Mapping[tuple[int, Item], float] = field(default_factory=dict)

    def size(self, g: int) -> int:
        return len(self.groups[g])


def _contributions(lp: ListProblem, k: int) -> dict[str, float] | None:
    out: dict[str, float] = {}
    for o in lp.rooms[k].options:
        if not o.contributions or abs(sum(v for _, v in o.contributions) - o.score) > SUM_TOLERANCE:
            return None
        for c, v in o.contributions:
            if c in out and out[c] != v:
                return None
            out[c] = v
    return out


def category_form(lp: ListProblem) -> CategoryForm | None:
    """The category form of ``lp``'s H, or None when it does not apply. Built per pair of groups
    (:func:`cpscene.lists.group_pairs`), never per pair of rooms."""
    from cpscene.lists import distinct_unit, group_pairs

    if lp.formulation.h.h2 not in ("expectation", "distinct"):
        return None
    groups = interchangeable_rooms(lp)
    contrib = [_contributions(lp, rooms[0]) for rooms in groups]
    if any(c is None for c in contrib):
        return None
    lam = lp.formulation.weights.lam
    pairs = group_pairs(lp, groups)
    # deg of a room: the rooms it shares a label with (its own group's others included)
    deg = [0] * len(groups)
    for g, h in pairs:
        deg[g] += len(groups[h]) - (1 if g == h else 0)
        if h != g:
            deg[h] += len(groups[g])
    distinct = lp.formulation.h.h2 == "distinct"
    units = [distinct_unit(lp.rooms[rooms[0]]) if distinct else 0.0 for rooms in groups]
    unary = tuple(
        tuple(o.score * (1.0 + lam * deg[g] / 2.0) for o in lp.rooms[rooms[0]].options)
        for g, rooms in enumerate(groups)
    )
    within: dict[tuple[int, Item], float] = {}
    cross: dict[tuple[int, int, Item], float] = {}
    weights: dict[tuple[int, Item], float] = {}
    constant = 0.0
    for g, h in pairs:
        cg, ch = contrib[g], contrib[h]
        assert cg is not None and ch is not None
        coef: dict[Item, float] = {c: lam / 2.0 * (cg[c] + ch[c]) for c in sorted(set(cg) & set(ch))}
        unit = 0.5 * (units[g] + units[h])
        if unit:
            n_pairs = math.comb(len(groups[g]), 2) if g == h else len(groups[g]) * len(groups[h])
            constant += lam * unit * n_pairs
            sets_h = {frozenset(o.categories) for o in lp.rooms[groups[h][0]].options}
            sets_g = dict.fromkeys(frozenset(o.categories) for o in lp.rooms[groups[g][0]].options)
            coef.update({s: lam * unit for s in sets_g if s in sets_h})
        for item, w in coef.items():
            if g == h:
                within[(g, item)] = w
            else:
                cross[(g, h, item)] = w
            for k, ck in ((g, cg), (h, ch)):
                weights[(k, item)] = lam * (ck[item] if isinstance(item, str) else units[k])
    return CategoryForm(tuple(tuple(g) for g in groups), unary, within, cross, constant, weights)


def _counts(lp: ListProblem, form: CategoryForm, option_index: Sequence[int]) -> dict[tuple[int, Item], int]:
    items = [*form.within, *((g, item) for g, _, item in form.cross), *((h, item) for _, h, item in form.cross)]
    return {
        (g, item): sum(holds(lp.rooms[i].options[option_index[i]].categories, item) for i in form.groups[g])
        for g, item in items
    }


def form_objective(lp: ListProblem, form: CategoryForm, option_index: Sequence[int], resolution: int | None) -> float:
    """The form's value of a choice (room -> option index): exact floats when ``resolution``
    is None, else the integer objective with every coefficient rounded to 1/resolution."""

    def r(v: float) -> float:
        return v if resolution is None else round(resolution * v)

    group_of = {i: g for g, rooms in enumerate(form.groups) for i in rooms}
    n = _counts(lp, form, option_index)
    total = r(form.constant) + sum(r(form.unary[group_of[i]][option_index[i]]) for i in range(len(lp.rooms)))
    total -= sum(r(w) * math.comb(n[(g, item)], 2) for (g, item), w in form.within.items())
    total -= sum(r(w) * n[(g, item)] * n[(h, item)] for (g, h, item), w in form.cross.items())
    return total


def form_rounding_error(form: CategoryForm, resolution: int) -> float:
    """A bound on |form_objective(exact) - form_objective(integer) / resolution| over every
    choice: each coefficient's rounding error times the largest value of its term."""

    def err(v: float) -> float:
        return abs(resolution * v - round(resolution * v)) / resolution

    total = err(form.constant)
    total += sum(form.size(g) * max((err(v) for v in row), default=0.0) for g, row in enumerate(form.unary))
    total += sum(err(w) * math.comb(form.size(g), 2) for (g, _), w in form.within.items())
    total += sum(err(w) * form.size(g) * form.size(h) for (g, h, _), w in form.cross.items())
    return total


__all__ = [
    "CategoryForm",
    "category_form",
    "form_objective",
    "form_rounding_error",
    "holds",
    "interchangeable_rooms",
]
