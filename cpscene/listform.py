"""The category form of the list objective: H with the expectation H2 written over category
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
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from cpscene.problem import ListProblem

#: a score equals the sum of its contributions within this (floats).
SUM_TOLERANCE = 1e-9


def interchangeable_rooms(lp: ListProblem) -> list[list[int]]:
    """Groups of room indices with equal label sets and equal option lists (singletons
    included, in order of first room)."""
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, r in enumerate(lp.rooms):
        key = (tuple(sorted(r.labels)), tuple((o.id, o.categories, o.score, o.contributions) for o in r.options))
        groups.setdefault(key, []).append(i)
    return list(groups.values())


@dataclass(frozen=True)
class CategoryForm:
    #: room indices per group.
    groups: tuple[tuple[int, ...], ...]
    #: per group and option: s(o) (1 + lambda deg / 2).
    unary: tuple[tuple[float, ...], ...]
    #: (group, category) -> lambda E_g(c), the coefficient of C(n_gc, 2) (groups of 2+ rooms).
    within: Mapping[tuple[int, str], float]
    #: (group, group, category) -> lambda / 2 (E_g(c) + E_h(c)), the coefficient of n_gc n_hc.
    cross: Mapping[tuple[int, int, str], float]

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
    """The category form of ``lp``'s H, or None when it does not apply."""
    from cpscene.lists import label_pairs

    if lp.formulation.h.h2 != "expectation":
        return None
    contrib = [_contributions(lp, k) for k in range(len(lp.rooms))]
    if any(c is None for c in contrib):
        return None
    lam = lp.formulation.weights.lam
    pairs = label_pairs(lp)
    deg = [0] * len(lp.rooms)
    for i, j in pairs:
        deg[i] += 1
        deg[j] += 1
    groups = interchangeable_rooms(lp)
    group_of = {i: g for g, rooms in enumerate(groups) for i in rooms}
    unary = tuple(
        tuple(o.score * (1.0 + lam * deg[rooms[0]] / 2.0) for o in lp.rooms[rooms[0]].options) for rooms in groups
    )
    within: dict[tuple[int, str], float] = {}
    cross: dict[tuple[int, int, str], float] = {}
    for i, j in pairs:
        g, h = group_of[i], group_of[j]
        ci, cj = contrib[i], contrib[j]
        assert ci is not None and cj is not None
        for c in sorted(set(ci) & set(cj)):
            if g == h:
                within[(g, c)] = lam * ci[c]
            else:
                key = (g, h, c) if g < h else (h, g, c)
                cross[key] = lam / 2.0 * (ci[c] + cj[c])
    return CategoryForm(tuple(tuple(g) for g in groups), unary, within, cross)


def _counts(lp: ListProblem, form: CategoryForm, option_index: Sequence[int]) -> list[dict[str, int]]:
    out: list[dict[str, int]] = []
    for rooms in form.groups:
        n: dict[str, int] = {}
        for i in rooms:
            for c in lp.rooms[i].options[option_index[i]].categories:
                n[c] = n.get(c, 0) + 1
        out.append(n)
    return out


def form_objective(lp: ListProblem, form: CategoryForm, option_index: Sequence[int], resolution: int | None) -> float:
    """The form's value of a choice (room -> option index): exact floats when ``resolution``
    is None, else the integer objective with every coefficient rounded to 1/resolution."""

    def r(v: float) -> float:
        return v if resolution is None else round(resolution * v)

    group_of = {i: g for g, rooms in enumerate(form.groups) for i in rooms}
    n = _counts(lp, form, option_index)
    total = sum(r(form.unary[group_of[i]][option_index[i]]) for i in range(len(lp.rooms)))
    total -= sum(r(w) * math.comb(n[g].get(c, 0), 2) for (g, c), w in form.within.items())
    total -= sum(r(w) * n[g].get(c, 0) * n[h].get(c, 0) for (g, h, c), w in form.cross.items())
    return total


def form_rounding_error(form: CategoryForm, resolution: int) -> float:
    """A bound on |form_objective(exact) - form_objective(integer) / resolution| over every
    choice: each coefficient's rounding error times the largest value of its term."""

    def err(v: float) -> float:
        return abs(resolution * v - round(resolution * v)) / resolution

    total = sum(form.size(g) * max((err(v) for v in row), default=0.0) for g, row in enumerate(form.unary))
    total += sum(err(w) * math.comb(form.size(g), 2) for (g, _), w in form.within.items())
    total += sum(err(w) * form.size(g) * form.size(h) for (g, h, _), w in form.cross.items())
    return total


__all__ = [
    "CategoryForm",
    "category_form",
    "form_objective",
    "form_rounding_error",
    "interchangeable_rooms",
]
