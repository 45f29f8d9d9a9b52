"""Infeasibility explanations: reasons visible before search, and per-room solves naming the infeasible rooms."""

from __future__ import annotations

from typing import Any

from cpscene.problem import Problem, RoomProblem, usable_instances
from cpscene.solve.result import SolveParams
from cpscene.solve.search import _setup


def explain_room(room: RoomProblem) -> list[str]:
    """Reasons the room has no answer that are visible before search (empty when none found)."""
    out: list[str] = []
    rid = room.room_id
    need = 0.0
    parts: list[str] = []
    def needed(s: Any) -> str:
        """Why the category must be there: the user required it, or the chosen list's minimum."""
        if s.category in room.required:
            return f"required category {s.category!r}"
        return f"category {s.category!r} (the list {room.list_id or '?'!r} asks for at least {s.theta_min})"

    for s in room.categories:
        if s.theta_min > s.theta_max:
            out.append(f"room {rid}: {s.category!r} needs at least {s.theta_min} but at most {s.theta_max} copies")
            continue
        if s.theta_min < 1:
            continue
        cands = usable_instances(room, s)
        if not cands:
            if not s.instances and s.catalog_count:
                why = (f"none of the catalog's {s.catalog_count} instances of it fits the room polygon "
                       f"(room area {room.area:.2f} m2)")
            elif not s.instances:
                why = "the catalog has no candidate instance"
            else:
                missing = sorted({k for i in s.instances for k in i.classes if not room.finishes.get(k)})
                why = f"none of its {len(s.instances)} candidate instances fits the room polygon"
                if missing:
                    why += f" or has finishes available (no finishes for class {', '.join(missing)})"
            out.append(f"room {rid}: {needed(s)} has no usable instance: {why}")
            continue
        smallest = min((i.area for i in cands if i.floor), default=0.0)
        if all(i.floor for i in cands) and smallest > 0:
            need += s.theta_min * smallest
            who = "required" if s.category in room.required else f"at least {s.theta_min} in the list"
            parts.append(f"the smallest {s.category.replace('_', ' ')} ({who}) needs "
                         f"{s.theta_min * smallest:.2f} m2" if s.theta_min == 1 else
                         f"{s.theta_min} x the smallest {s.category.replace('_', ' ')} ({who}) need "
                         f"{s.theta_min * smallest:.2f} m2")
    allow = room.ceiling * room.area
    if need > allow + 1e-9:
        out.append(
            f"room {rid}: {'; '.join(parts)}"
            + (f" ({need:.2f} m2 in all)" if len(parts) > 1 else "")
            + f"; the room has {room.area:.2f} m2 of which {allow:.2f} m2 ({room.ceiling:.0%}) may be furnished"
        )
    for forbidden in room.forbidden:
        if any(s.category == forbidden and s.theta_min >= 1 for s in room.categories):
            out.append(f"room {rid}: category {forbidden!r} is both required and forbidden")
    return out


def explain_problem(problem: Problem) -> list[str]:
    return [r for room in problem.rooms for r in explain_room(room)]


def _explain_by_rooms(problem: Problem, params: SolveParams) -> list[str]:
    """Solve every room on its own to name the infeasible ones."""
    from cpscene.models.cpsat import make_solver, status_name
    from cpscene.models.instances import build_instance_model

    out = []
    for room in problem.rooms:
        sub = Problem(problem.name, (room,), problem.formulation)
        im = build_instance_model(sub)
        solver = make_solver(_setup(params, min(params.time_limit_s, 5.0)))
        st = status_name(solver.solve(im.model))
        if st == "INFEASIBLE":
            out.append(f"room {room.room_id}: no combination of counts, instances and finishes satisfies the "
                       f"occupation ceiling {room.ceiling:.0%} and the required categories "
                       f"({', '.join(room.required) or 'none'})")
        elif st not in ("OPTIMAL", "FEASIBLE"):
            out.append(f"room {room.room_id}: undecided on its own ({st})")
    return out or ["every room is feasible on its own but CP-SAT reports the whole problem infeasible (report this)"]
