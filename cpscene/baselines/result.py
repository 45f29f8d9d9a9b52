"""The common result type of every baseline and a small incumbent tracker."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from cpscene.scene import Scene
from cpscene.verify import Evaluation

#: on_incumbent(elapsed_s, g_exact, scene), called on each improvement.
IncumbentCallback = Callable[[float, float, Scene], None]

STATUSES: tuple[str, ...] = ("optimal", "feasible", "infeasible", "unknown")


@dataclass(frozen=True)
class BaselineResult:
    """What every ``solve_<name>`` returns.

    ``scene``/``evaluation`` are None when no answer was found; ``g_exact`` is then ``inf``.
    ``g_exact`` is always ``cpscene.verify.evaluate(problem, scene).g``. ``lower_bound`` is a
    valid lower bound on the exact optimum in G units, or None when the method proves none.
    ``trace`` holds (elapsed_s, incumbent g_exact, bound or None) at each improvement (and at
    the end), for gap-over-time plots.
    """

    method: str
    scene: Scene | None
    evaluation: Evaluation | None
    g_exact: float
    feasible: bool
    time_s: float
    iterations: int
    lower_bound: float | None
    status: str
    trace: tuple[tuple[float, float, float | None], ...]

    def __iter__(self) -> Iterator[Any]:
        """Unpacks as ``(scene, evaluation)`` (the older ``solve_greedy`` return shape)."""
        return iter((self.scene, self.evaluation))


class Tracker:
    """Keeps the elapsed time, the best exact G and the trace; fires ``on_incumbent``."""

    def __init__(self, on_incumbent: IncumbentCallback | None = None) -> None:
        self.start = time.perf_counter()
        self.best = math.inf
        self.trace: list[tuple[float, float, float | None]] = []
        self.on_incumbent = on_incumbent

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def offer(self, g: float, scene_fn: Callable[[], Scene], bound: float | None = None) -> bool:
        """Record ``g`` if it improves; ``scene_fn`` builds the scene only when needed."""
        if g < self.best - 1e-12:
            self.best = g
            t = self.elapsed()
            self.trace.append((t, g, bound))
            if self.on_incumbent is not None:
                self.on_incumbent(t, g, scene_fn())
            return True
        return False


__all__ = ["STATUSES", "BaselineResult", "IncumbentCallback", "Tracker"]
