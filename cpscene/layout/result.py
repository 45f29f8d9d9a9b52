"""What a heuristic layout search returns (the constructive packing ``layout.pack`` and the random
sampling ``baselines.layout_random``): one record, so both are read the same way; the subclasses
only say which search made it."""

from __future__ import annotations

from dataclasses import dataclass

from cpscene.scene import Pose


@dataclass(frozen=True)
class HeuristicLayout:
    poses: tuple[Pose, ...]
    #: relation cost (m) of the best valid layout, None when none was valid.
    cost: float | None
    attempts: int
    complete: int
    valid: int
    time_s: float
    #: the best valid layout on the grid: (shape, x, y) of every copy of the spec (as
    #: ``cpscene.models.layout.LayoutModel.placement``), to hint the CP-SAT model with; () if none.
    placement: tuple[tuple[int, int, int], ...] = ()


__all__ = ["HeuristicLayout"]
