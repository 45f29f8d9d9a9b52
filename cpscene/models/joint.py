"""List choice and instance selection in one CP-SAT model (issue 6 item 5).

For each room one Boolean ``l[r, o]`` per list option (exactly one per room); each option has
its own prepared :class:`~cpscene.problem.RoomProblem`, encoded by the instance model's room
block with ``l[r, o]`` as its activation literal (an inactive block places nothing and costs
nothing). The objective minimises ``J = G - h_weight * H`` with H the list-level objective of
``cpscene.lists`` (``H1 + lambda * H2``; the Jaccard H2 through the same aggregated
transportation constraints as the list model), all in one integer objective of
``scale`` units per 1.0 of J. Discretisation errors are tracked per term as in
``cpscene.models.instances`` (per room the largest over its options) plus the rounding of every
H coefficient to ``1 / scale`` (0.5 / scale per room and per label-sharing room pair).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from cpscene.errors import InputError
from cpscene.formulation import Formulation
from cpscene.lists import evaluate_lists, exact_coefficients
from cpscene.models.cpsat import CpModel, CpSolver
from cpscene.models.instances import (
    Builder,
    CertifiedModel,
    RoomBlock,
    check_encodable,
)
from cpscene.models.scale import scale_for, upper_bounds
from cpscene.problem import ListOption, ListProblem, Problem, RoomProblem
from cpscene.scene import Scene


@dataclass(frozen=True)
class JointRoom:
    room_id: str
    #: (list option, its prepared room problem), in the list problem's option order.
    options: tuple[tuple[ListOption, RoomProblem], ...]


@dataclass(frozen=True)
class JointProblem:
    name: str
    rooms: tuple[JointRoom, ...]
    list_problem: ListProblem
    formulation: Formulation

    def problem_for(self, choice: Mapping[str, str]) -> Problem:
        """The instance-stage Problem of a choice {room id: option id}."""
        rooms = []
        for jr in self.rooms:
            opt = choice[jr.room_id]
            rp = next((rp for o, rp in jr.options if o.id == opt), None)
            if rp is None:
                raise InputError(f"room {jr.room_id!r} has no list option {opt!r}")
            rooms.append(rp)
        return Problem(name=self.name, rooms=tuple(rooms), formulation=self.formulation)


def joint_problem_from_options(
    list_problem: ListProblem,
    options: Mapping[str, Mapping[str, RoomProblem]],
    formulation: Formulation | None = None,
    name: str | None = None,
) -> JointProblem:
    """A JointProblem from ``cpscene.prepare.build_room_options`` output."""
    rooms = []
    for lr in list_problem.rooms:
        per = options.get(lr.room_id)
        if per is None:
            raise InputError(f"no prepared room problems for room {lr.room_id!r}")
        rooms.append(JointRoom(lr.room_id, tuple((o, per[o.id]) for o in lr.options if o.id in per)))
    return JointProblem(name or list_problem.name, tuple(rooms), list_problem, formulation or list_problem.formulation)


@dataclass
class JointModel(CertifiedModel):
    problem: JointProblem
    model: CpModel
    builder: Builder
    #: room index -> option index -> literal / block (option order of the list problem).
    lits: list[list[Any]]
    blocks: list[list[RoomBlock]]
    scale: int
    errors: dict[str, float]
    over: dict[str, float]

    def decode_values(self, values: Sequence[int]) -> tuple[dict[str, str], Scene]:
        b = self.builder
        choice: dict[str, str] = {}
        rooms = []
        for jr, lits, blocks in zip(self.problem.rooms, self.lits, self.blocks, strict=True):
            k = next(i for i, lit in enumerate(lits) if values[b.track(lit)])
            choice[jr.room_id] = jr.options[k][0].id
            rooms.append(b.decode_block(blocks[k], values))
        return choice, Scene(tuple(rooms))

    def decode(self, solver: CpSolver) -> tuple[dict[str, str], Scene]:
        return self.decode_values([int(solver.value(v)) for v in self.variables])

    def exact_objective(self, g: float, choice: Mapping[str, str]) -> tuple[float, dict[str, float]]:
        """(J = G - h_weight * H, H terms) of a decoded answer."""
        h = evaluate_lists(self.problem.list_problem, choice)
        return g - self.problem.formulation.joint.h_weight * h["H"], h

    def add_hint(self, choice: Mapping[str, str], scene: Scene) -> None:
        for jr, lits, blocks in zip(self.problem.rooms, self.lits, self.blocks, strict=True):
            for (o, _), lit, blk in zip(jr.options, lits, blocks, strict=True):
                on = choice.get(jr.room_id) == o.id
                self.model.add_hint(lit, 1 if on else 0)
                self.builder.hint_block(blk, scene.room(jr.room_id) if on else None)


#: H = sum of the unary terms of the chosen options + sum of the pair terms of the chosen
#: option pairs (floats; the split of ``cpscene.lists.integer_coefficients``).
h_coefficients = exact_coefficients


def build_joint_model(jp: JointProblem) -> JointModel:
    form = jp.formulation
    check_encodable(form)
    lp = ListProblem(jp.list_problem.name, jp.list_problem.rooms, form)
    if [jr.room_id for jr in jp.rooms] != [lr.room_id for lr in lp.rooms]:
        raise InputError("the joint problem's rooms differ from its list problem's rooms")
    for jr, lr in zip(jp.rooms, lp.rooms, strict=True):
        if [o.id for o, _ in jr.options] != [o.id for o in lr.options]:
            raise InputError(f"room {jr.room_id!r}: prepared options differ from the list options")
        if not jr.options:
            raise InputError(f"room {jr.room_id!r} has no list option")
    n = max(1, len(jp.rooms))
    hw = form.joint.h_weight
    unit, pair_unit = h_coefficients(lp)
    hmax = sum(max(u, default=0.0) for u in unit) + sum(max(max(r) for r in t) for t in pair_unit.values() if t)
    total = sum(max(upper_bounds(rp, form, n) for _, rp in jr.options) for jr in jp.rooms) + form.weights.mu3
    total += hw * max(hmax, 0.0) + 1e-9
    S = scale_for(total)
    model = CpModel()
    b = Builder(model, form, n, S)
    lits: list[list[Any]] = []
    blocks: list[list[RoomBlock]] = []
    for jr in jp.rooms:
        row = [model.new_bool_var(f"l[{jr.room_id},{o.id}]") for o, _ in jr.options]
        model.add_exactly_one(row)
        for lit in row:
            b.track(lit)
        lits.append(row)
        blocks.append([b.room_block(rp, lit) for (_, rp), lit in zip(jr.options, row, strict=True)])
    objective: list[tuple[int, Any]] = [t for row in blocks for blk in row for t in blk.objective]
    errors = {t: sum(max(blk.errors.get(t, 0.0) for blk in row) for row in blocks) for t in ("G1", "G2", "G3F")}
    over = {t: sum(max(blk.over.get(t, 0.0) for blk in row) for row in blocks) for t in ("G1", "G2", "G3F")}
    if form.g3.variant == "corrected":
        errors["G3"] = sum(max(blk.errors.get("G3", 0.0) for blk in row) for row in blocks)
        over["G3"] = sum(max(blk.over.get("G3", 0.0) for blk in row) for row in blocks)
    else:
        terms, errors["G3"], over["G3"] = b.g3_paper([blk for row in blocks for blk in row])
        objective.extend(terms)
    if form.coherent:  # the inactive options' instance literals are 0
        terms, errors["G4"], over["G4"] = b.coherence([blk for row in blocks for blk in row])
        objective.extend(terms)
    # H: every option's and option pair's contribution to h_weight * H rounded to 1 / S
    h_terms: list[tuple[int, Any]] = []
    n_coef = 0
    for k, row in enumerate(lits):
        n_coef += 1
        h_terms.extend((round(S * hw * u), v) for u, v in zip(unit[k], row, strict=True))
    for (a, bb), table in pair_unit.items():
        na, nb = len(lits[a]), len(lits[bb])
        y = [[model.new_bool_var(f"hy[{a},{bb},{i},{j}]") for j in range(nb)] for i in range(na)]
        for i in range(na):
            model.add(sum(y[i]) == lits[a][i])
        for j in range(nb):
            model.add(sum(y[i][j] for i in range(na)) == lits[bb][j])
        for i in range(na):
            for j in range(nb):
                h_terms.append((round(S * hw * table[i][j]), y[i][j]))
        n_coef += 1
    errors["H"] = over["H"] = 0.5 * n_coef / S * (1 + 1e-9) if hw else 0.0
    objective.extend((-c, v) for c, v in h_terms if c)
    model.minimize(sum(c * v for c, v in objective))
    return JointModel(jp, model, b, lits, blocks, S, errors, over)


__all__ = ["JointModel", "JointProblem", "JointRoom", "build_joint_model", "joint_problem_from_options"]
