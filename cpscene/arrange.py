"""The arrangement stage: a layout for every room of an answer (docs/arrangement.md).

:func:`arrange_room` builds the room's layout problem (``cpscene.layout.spec``), solves the CP-SAT
model (``cpscene.models.layout``), checks reachability exactly (``cpscene.layout.check``) and adds
a no-good cut and re-solves while a copy is unreachable, then places the objects that do not
stand on the floor (``cpscene.layout.mounted``). A room whose model CP-SAT proves infeasible gets
a *core*: the (category, instance, count) combinations that cannot be placed together, shrunk by a
deletion filter where every dropped category is justified by another infeasibility proof. The
solve pipeline turns a core into a cut of the instance stage (logic-based Benders).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

from cpscene.layout.params import LayoutParams
from cpscene.log import logger
from cpscene.problem import RoomProblem
from cpscene.scene import ARRANGEMENT_SOLVED, Placement, Pose, RoomScene, Scene

#: a core entry: (slot category, instance id, count): "this instance with at least this many copies".
Core = tuple[tuple[str, str, int], ...]


@dataclass(frozen=True)
class RoomArrangement:
    room_id: str
    #: "solved", "infeasible" (proven), "unknown" (no layout within the time limit) or
    #: "unreachable" (the reachability cuts ran out).
    status: str
    poses: tuple[Pose, ...] = ()
    reason: str = ""
    #: the relations' soft cost of the layout and CP-SAT's bound on it (m).
    cost: float | None = None
    bound: float | None = None
    #: CP-SAT's status of the last layout solve.
    cpsat_status: str = ""
    time_s: float = 0.0
    reach_cuts: int = 0
    #: infeasible: the combination proven unplaceable (after the deletion filter).
    core: Core = ()
    #: layout solves spent on the deletion filter.
    core_solves: int = 0

    @property
    def arrangement(self) -> str:
        """The ``RoomScene.arrangement`` value: "solved" or the reason there is no layout."""
        return ARRANGEMENT_SOLVED if self.status == "solved" else f"{self.status}: {self.reason}"

    def to_json_dict(self) -> dict[str, object]:
        return {"room_id": self.room_id, "status": self.status, "reason": self.reason, "cost": self.cost,
                "bound": self.bound, "cpsat_status": self.cpsat_status, "time_s": self.time_s,
                "reach_cuts": self.reach_cuts, "core": [list(c) for c in self.core], "core_solves": self.core_solves}


def _floor_placements(room: RoomProblem, rs: RoomScene) -> list[Placement]:
    from cpscene.layout.spec import build_spec

    spec = build_spec(room, rs)
    tokens = {it.token for it in spec.items}
    return [p for p in rs.placements if p.category in tokens and p.theta > 0]


def _layout_status(room: RoomProblem, rs: RoomScene, params: LayoutParams, workers: int, seed: int,
                   time_limit: float) -> str:
    from cpscene.layout.spec import build_spec
    from cpscene.models.layout import build_layout_model, solve_layout

    spec = build_spec(room, rs, params.grid_m)
    return solve_layout(build_layout_model(spec), time_limit, workers, seed).status


def find_core(room: RoomProblem, rs: RoomScene, params: LayoutParams, workers: int = 1, seed: int = 0,
              deadline: float | None = None) -> tuple[Core, int]:
    """A combination of the room's floor placements that cannot be placed together (the whole
    set is already proven infeasible): a category is dropped, or its count lowered, only when the
    model without it is proven infeasible again. Returns the core and the number of solves."""
    keep = {p.category: p for p in _floor_placements(room, rs)}
    solves = 0
    if params.minimise_cuts:
        order = sorted(keep.values(), key=lambda p: (p.theta, p.category))
        for p in order:
            if deadline is not None and time.perf_counter() > deadline:
                break
            for t in range(0, p.theta):  # fewest copies first: drop the category, then one copy, ...
                trial = {**keep, p.category: dataclasses.replace(p, theta=t)}
                sub = dataclasses.replace(rs, placements=tuple(trial.values()))
                solves += 1
                if _layout_status(room, sub, params, workers, seed, params.time_limit_s) == "INFEASIBLE":
                    if t == 0:
                        del keep[p.category]
                    else:
                        keep[p.category] = dataclasses.replace(p, theta=t)
                    break
    core = tuple(sorted((p.category, str(p.instance_id), p.theta) for p in keep.values() if p.theta > 0))
    return core, solves


def arrange_room(room: RoomProblem, rs: RoomScene, params: LayoutParams | None = None, *, workers: int = 1,
                 seed: int = 0, core: bool = True) -> RoomArrangement:
    """The layout of one room's answer ``rs`` (see the module docstring)."""
    from cpscene.layout.check import blocking_set, footprints, reachability
    from cpscene.layout.mounted import place_mounted
    from cpscene.layout.spec import build_spec
    from cpscene.models.layout import build_layout_model, solve_layout

    params = params or LayoutParams()
    t0 = time.perf_counter()
    rid = room.room_id
    spec = build_spec(room, rs, params.grid_m)
    lm = build_layout_model(spec)
    out = None
    unreachable: list[str] = []
    for _ in range(params.reach_cuts + 1):
        out = solve_layout(lm, params.time_limit_s, workers, seed)
        if out.status == "INFEASIBLE":
            found: Core = ()
            solves = 0
            if core:
                found, solves = find_core(room, rs, params, workers, seed)
            names = ", ".join(f"{t} x {c} ({i})" for c, i, t in found) or "the floor objects"
            return RoomArrangement(rid, "infeasible", (), f"{names} cannot be placed together (CP-SAT proof)",
                                   cpsat_status=out.status, time_s=time.perf_counter() - t0, reach_cuts=lm.cuts,
                                   core=found, core_solves=solves)
        if not out.poses and spec.items:
            return RoomArrangement(rid, "unknown", (), f"no layout within {params.time_limit_s:g} s ({out.status})",
                                   cpsat_status=out.status, time_s=time.perf_counter() - t0, reach_cuts=lm.cuts)
        trial = dataclasses.replace(rs, poses=out.poses)
        floor = [f for f in footprints(room, trial) if f.floor]
        bad = [v for v in reachability(room, floor) if v.code == "unreachable"]
        unreachable = sorted({k for v in bad for k in v.objects})
        if not bad:
            break
        index = {it.key: i for i, it in enumerate(spec.items)}
        cut_sets = {tuple(blocking_set(room, floor, k)) for k in unreachable if k in index}
        for keys in sorted(cut_sets) or [tuple(index)]:
            logger.debug("room %s: %s unreachable; no-good cut on %s", rid, unreachable, keys)
            lm.no_good([(index[k], out.placement[index[k]]) for k in keys if k in index])
    assert out is not None
    if unreachable:
        return RoomArrangement(rid, "unreachable", (), f"{', '.join(unreachable)} still unreachable after "
                               f"{lm.cuts} cuts", cpsat_status=out.status, time_s=time.perf_counter() - t0,
                               reach_cuts=lm.cuts)
    mounted, missing = place_mounted(spec, out.poses)
    if missing:
        return RoomArrangement(rid, "unknown", (), f"no free wall for {', '.join(missing)}", cpsat_status=out.status,
                               time_s=time.perf_counter() - t0, reach_cuts=lm.cuts)
    return RoomArrangement(rid, "solved", tuple(sorted(out.poses + mounted, key=lambda q: (q.category, q.copy))),
                           cost=out.cost, bound=out.bound, cpsat_status=out.status, time_s=time.perf_counter() - t0,
                           reach_cuts=lm.cuts)


def with_arrangements(scene: Scene, arrangements: dict[str, RoomArrangement]) -> Scene:
    """``scene`` with every arranged room's poses and each room's ``arrangement`` value."""
    rooms = []
    for r in scene.rooms:
        a = arrangements.get(r.room_id)
        rooms.append(r if a is None else dataclasses.replace(r, poses=a.poses, arrangement=a.arrangement))
    return Scene(tuple(rooms))


__all__ = ["Core", "RoomArrangement", "arrange_room", "find_core", "with_arrangements"]
