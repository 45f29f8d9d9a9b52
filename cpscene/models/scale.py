"""The instance model's scale (integer objective units per 1.0 of G) and the refinement around a
known answer (docs/solver.md, "Global scale" and "Refinement near the incumbent"); no ortools."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from cpscene.formulation import Formulation
from cpscene.models.cpsat import COEFFICIENT_BUDGET
from cpscene.problem import RoomProblem, surface_reference
from cpscene.verify import max_colour_distance

#: default global scale: integer objective units per 1.0 of G.
DEFAULT_SCALE = 10_000_000
#: the largest scale of a model whose objective is capped by a known answer's G (a Refinement):
#: the reachable objective is then at most about CAP_MARGIN x g_cap x scale (choose_scale).
CAPPED_SCALE = 10**13
#: the capped scale budgets for an objective of up to this many times the cap (the cap itself,
#: the lower-bound slack and every term's rounding up to one unit).
CAP_MARGIN = 4.0


def upper_bounds(room: RoomProblem, form: Formulation, n_rooms: int) -> float:
    """A cheap upper bound on the room's weighted G1 + G2 share and its G3 fidelity (the coverage
    part of G3 is at most mu3 over the house)."""
    sig2 = room.sigma**2 if form.g1.variant == "sigma" and room.sigma > 0 else 1.0
    dev = max(room.delta, room.ceiling - room.delta) + 0.05
    g1 = form.weights.mu1 * dev * dev / (2 * n_rooms * sig2)
    g2 = 0.0
    for gp in room.group_pairs:
        g2 += form.weights.mu2 * gp.weight * sum(max(t.values(), default=0.0) for t in gp.cost.values())
    fid = 0.0
    if form.g3.fidelity > 0 and form.weights.mu3 > 0:
        most = sum(s.theta_max * max((sum(i.class_surfaces().values()) for i in s.instances), default=0.0)
                   for s in room.categories)
        fid = (form.weights.mu3 / n_rooms * form.g3.fidelity * max(len(room.target_palette), 1)
               * most * max_colour_distance(form) / surface_reference(room))
    return g1 + g2 + fid


def scale_for(total: float, top: int = DEFAULT_SCALE) -> int:
    """Objective units per 1.0 for an objective estimated at most ``total``: ``top``
    (DEFAULT_SCALE), lowered so that 8 x total x scale stays within COEFFICIENT_BUDGET, and at
    least 1000."""
    return int(max(1000, min(top, COEFFICIENT_BUDGET // (8 * total))))


def choose_scale(rooms: Sequence[RoomProblem], form: Formulation, n_rooms: int, cap: float | None = None) -> int:
    """The model's scale. Without a cap: from the rooms' cheap upper bounds (at most DEFAULT_SCALE).
    With the cap of a :class:`Refinement` (the exact G of a verified answer, which the model's
    objective is constrained to, see :func:`build_instance_model`): from the cap, up to
    CAPPED_SCALE, so that one objective unit is about 1e-8 of G or less whatever G's magnitude
    (docs/solver.md, "Scale relative to the answer")."""
    total = sum(upper_bounds(r, form, n_rooms) for r in rooms) + form.weights.mu3 + 1e-9
    if form.coherent:
        from cpscene.verify import coherence_strength

        total += form.coherence.weight * coherence_strength(form) * sum(len(r.categories) for r in rooms) / max(1, n_rooms)
    if cap is not None and cap > 0 and CAP_MARGIN * cap < total:
        return scale_for(CAP_MARGIN * cap, CAPPED_SCALE)
    return scale_for(total)


@dataclass(frozen=True)
class Refinement:
    """A finer surrogate around a known answer (docs/solver.md, "Refinement near the incumbent").

    - ``fine`` and ``occ_fine``: the palette distances and the occupation sum are rounded that
      many times finer (``G3_FINE * fine``, ``OCC_FINE * occ_fine``), which shrinks the
      input-rounding share of the G3 and G1 errors by that factor; with a cap the occupation
      goes up to ``occ_fine_max`` times finer where the room's deviation window allows it;
    - ``g_cap``: the exact G of a verified answer. Every term is >= 0, so an optimum x* has
      ``mu3/n (1 - exp(-D_i/sigma3)) <= g_cap`` and ``mu1/(2n) dev_i^2 / sigma_i^2 <= g_cap`` in
      every room: the model's palette distance and occupation deviation are restricted to those
      windows (widened by the rounding error), so x* stays feasible and the bound stays valid,
      while the tabulated errors and the integer slopes only need to cover the window;
    - ``anchors``: room id -> the exact palette distance D_i of the answer; G3's segments get
      unit-wide breakpoints there, so the surrogate is exact (up to the input rounding) at it.

    Used only without activation literals (the instance model, not the joint model). Under the
    paper's G3 the distances keep their resolution (``fine`` applies to the corrected variant).
    """

    fine: int = 10_000
    occ_fine: int = 10
    #: with a cap, the occupation is rounded up to this many times finer than OCC_FINE, as fine as
    #: keeps the deviation window within REFINED_OCC_UNITS fine units (Builder._occ_fine_for).
    occ_fine_max: int = 1000
    g_cap: float | None = None
    anchors: Mapping[str, float] = field(default_factory=dict)
