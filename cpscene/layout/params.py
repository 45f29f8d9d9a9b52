"""``LayoutParams``: the arrangement stage's parameters (a value object; ``[solve.layout]`` in a
parameter TOML file)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from cpscene.errors import InputError
from cpscene.values import typed


@dataclass(frozen=True)
class LayoutParams:
    #: run the layout stage after the instance stage.
    enabled: bool = True
    #: CP-SAT time limit of one room's layout model (s), for each solve of it.
    time_limit_s: float = 2.0
    #: wall-clock budget of one room's layout (s): the reachability cuts stop when it is spent
    #: (not in deterministic mode, where every solve gets ``time_limit_s`` of deterministic time).
    room_budget_s: float = 10.0
    #: wall-clock limit (s) of the solve with the relations' objective, hinted by the first layout
    #: (the first layout comes without the objective, within ``time_limit_s``).
    polish_s: float = 2.0
    #: random sampling's search (s) for a valid layout before CP-SAT, the CP-SAT model's hint
    #: (0: none).
    warm_s: float = 0.3
    #: at least this long (s) for the fallback of a room CP-SAT neither arranges nor proves
    #: infeasible: random sampling's first valid layout (``arrangement`` "sampled: ..."); 0: none.
    fallback_s: float = 1.0
    #: share of the solve's wall-clock limit kept for the layout stage (the instance stage gets
    #: the rest; the layout stage also gets what the instance stage leaves over).
    time_share: float = 0.5
    #: grid resolution (m): positions are multiples of it from the room's lower-left corner.
    grid_m: float = 0.05
    #: walkway rectangles of the layout model (0: reachability by no-good cuts alone).
    corridors: int = 3
    #: at most this many no-good cuts per room when the verifier finds an unreachable copy.
    reach_cuts: int = 8
    #: at most this many Benders cuts into the instance stage per room (0: report the room as
    #: infeasible instead of re-solving its instances).
    benders_rounds: int = 6
    #: shrink a proven-infeasible set of categories to a minimal one before cutting (a stronger
    #: cut, one more layout solve per category).
    minimise_cuts: bool = True
    #: a room that gets no layout at all (neither CP-SAT, nor its infeasibility proof, nor the
    #: heuristics' fallback within its budget) also gets a Benders cut, labelled *unproven*: its
    #: floor placements and every instance as large or larger; the room's lower bound stays the
    #: one from before the cut (a cut without a proof may remove placeable answers).
    unproven_cuts: bool = True

    def __post_init__(self) -> None:
        if not self.polish_s > 0 or self.fallback_s < 0 or self.warm_s < 0 or not 0 < self.time_share < 1:
            raise InputError("polish_s must be positive, fallback_s non-negative and time_share in (0, 1), got "
                             f"{self.polish_s}, {self.fallback_s}, {self.time_share}", "layout")
        if not self.time_limit_s > 0 or not self.room_budget_s > 0:
            raise InputError(f"layout time limit must be positive, got {self.time_limit_s}", "layout.time_limit_s")
        if not 0.005 <= self.grid_m <= 0.5:
            raise InputError(f"layout grid must be between 0.005 and 0.5 m, got {self.grid_m}", "layout.grid_m")
        if self.reach_cuts < 0 or self.benders_rounds < 0 or self.corridors < 0:
            raise InputError("reach_cuts, benders_rounds and corridors must be non-negative", "layout")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "layout") -> LayoutParams:
        if not isinstance(data, Mapping):
            raise InputError(f"layout parameters must be a table, got {type(data).__name__}", source)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {}
        for k, v in data.items():
            if k not in fields:
                raise InputError(f"unknown key {k!r} (allowed: {', '.join(sorted(fields))})", f"{source}.{k}")
            kwargs[k] = typed(fields[k].default, v, f"{source}.{k}")
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


__all__ = ["LayoutParams"]
