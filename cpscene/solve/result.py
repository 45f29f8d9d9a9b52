"""What a solve takes and returns: :class:`SolveParams`, :class:`Incumbent`, :class:`Result`, the statuses and the gap formula."""

from __future__ import annotations

import dataclasses
import math
import platform
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from cpscene.certificate import ANSWER_STATUSES, gaps
from cpscene.certificate import GAP_FORMULA as GAP_FORMULA
from cpscene.certificate import STATUSES as STATUSES
from cpscene.errors import InfeasibleError, InputError
from cpscene.layout.params import LayoutParams
from cpscene.limits import check_seed
from cpscene.log import logger
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.values import typed
from cpscene.verify import Evaluation

Mode = Literal["sequential", "joint", "instances", "lists"]


@dataclass(frozen=True)
class SolveParams:
    mode: Mode = "sequential"
    time_limit_s: float = 30.0
    det_time_limit: float | None = None
    rel_gap: float = 1e-4
    abs_gap: float = 1e-6
    workers: int = 2
    seed: int = 0
    deterministic: bool = False
    hint: bool = True
    presolve: bool = True
    log: bool = False
    #: solve the rooms one at a time when the objective separates over rooms (every variant but
    #: the paper's exp(-sum D)); the house's certified bound is the sum of the rooms' bounds.
    decompose: bool = True
    #: when CP-SAT proves its surrogate optimal but the certified gap is above ``rel_gap``,
    #: re-solve a finer surrogate around the answer (``cpscene.models.scale.Refinement``).
    refine: bool = True
    #: furnish every room that can be furnished and report the others (status ``partial``)
    #: instead of failing the whole house (``strict``).
    strict: bool = False
    #: rooms solved at once under the per-room decomposition: 1 in this process; more in a pool of
    #: processes (each room's CP-SAT with ``workers`` workers). Ignored in deterministic mode.
    jobs: int = 1
    #: under the per-room decomposition in this process (``jobs`` = 1, not deterministic), solve up
    #: to ``workers`` rooms at a time in threads, the ``workers`` CP-SAT workers shared among them,
    #: instead of one room at a time with all of them: a small room's proof comes from CP-SAT's LP
    #: worker alone, and one room's Python model building overlaps another's search.
    room_threads: bool = True
    #: spread the rooms over a Dask cluster: a scheduler address, or "local" for a LocalCluster of
    #: ``jobs`` workers ("" = no Dask).
    dask: str = ""
    #: the arrangement stage after the instance stage (``[solve.layout]`` in a TOML file); None:
    #: no arrangement (the library default; ``cpscene solve`` and ``cpscene demo`` arrange).
    layout: LayoutParams | None = None

    def __post_init__(self) -> None:
        if self.mode not in ("sequential", "joint", "instances", "lists"):
            raise InputError(f"mode {self.mode!r} is not one of sequential, joint, instances, lists", "mode")
        if not self.time_limit_s > 0:
            raise InputError(f"time limit must be positive, got {self.time_limit_s}", "time_limit_s")
        if self.det_time_limit is not None and not self.det_time_limit > 0:
            raise InputError(f"deterministic time limit must be positive, got {self.det_time_limit}", "det_time_limit")
        if self.rel_gap < 0 or self.abs_gap < 0:
            raise InputError("gap limits must be non-negative", "rel_gap")
        if self.workers < 1:
            raise InputError(f"workers must be >= 1, got {self.workers}", "workers")
        check_seed(self.seed, "seed")
        if self.jobs < 1:
            raise InputError(f"jobs must be >= 1, got {self.jobs}", "jobs")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "params") -> SolveParams:
        fields = {f.name: f for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {}
        for k, v in data.items():
            if k not in fields:
                raise InputError(f"unknown key {k!r} (allowed: {', '.join(sorted(fields))})", f"{source}.{k}")
            default = fields[k].default
            if k == "layout":
                kwargs[k] = v if v is None or isinstance(v, LayoutParams) else LayoutParams.from_dict(v, f"{source}.{k}")
            elif k == "det_time_limit":
                if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
                    raise InputError(f"expected a number, got {v!r}", f"{source}.{k}")
                kwargs[k] = None if v is None else float(v)
            else:
                kwargs[k] = typed(default, v, f"{source}.{k}")
        return cls(**kwargs)

    @classmethod
    def from_toml(cls, path: str | Path) -> SolveParams:
        from cpscene.io import read_user_text

        p = Path(path)
        text = read_user_text(p, "parameter file")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"not valid TOML: {exc}", str(p)) from exc
        return cls.from_dict(data.get("solve", data), str(p))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Incumbent:
    g_exact: float
    certified_lower_bound: float
    gap_abs: float
    gap_rel: float
    elapsed_s: float
    scene: Scene

    @classmethod
    def of(cls, g_exact: float, lower_bound: float, elapsed_s: float, scene: Scene) -> Incumbent:
        """An answer of exact G with a certified lower bound; the gaps are infinite when the
        bound is not finite (``cpscene.certificate.gaps``)."""
        gap, rel = gaps(g_exact, lower_bound)
        return cls(g_exact, lower_bound, math.inf if gap is None else gap, math.inf if rel is None else rel,
                   elapsed_s, scene)


def notify(on_incumbent: Callable[[Incumbent], None] | None, incumbent: Incumbent | None) -> None:
    """Hand an incumbent to the user's callback; a failing callback is logged, never kills the solve."""
    if on_incumbent is None or incumbent is None:
        return
    try:
        on_incumbent(incumbent)
    except Exception:  # noqa: BLE001 - a user callback must not kill the solve
        logger.exception("on_incumbent callback failed")


@dataclass(frozen=True)
class Result:
    status: str
    g_exact: float | None = None
    terms: dict[str, float] = field(default_factory=dict)
    certified_lower_bound: float | None = None
    gap_abs: float | None = None
    gap_rel: float | None = None
    time_s: float = 0.0
    deterministic_time: float = 0.0
    scene: Scene | None = None
    evaluation: Evaluation | None = None
    cpsat_status: str = ""
    #: CP-SAT objective and bound divided by the scale (objective units: G, or J in joint mode).
    cpsat_objective: float | None = None
    cpsat_bound: float | None = None
    discretisation_error: dict[str, float] = field(default_factory=dict)
    scale: int = 0
    seed: int = 0
    workers: int = 1
    deterministic: bool = False
    mode: str = "instances"
    model_fingerprint: str = ""
    incumbents: int = 0
    #: the list stage (when it ran): H1, H2, H, choice {room: option}, status.
    lists: dict[str, Any] | None = None
    #: joint mode: the exact J = G - h_weight * H the certificate refers to.
    objective_exact: float | None = None
    explanation: tuple[str, ...] = ()
    problem: Problem | None = None
    #: the relative gap a proof must reach (``gap_rel <= tolerance``; ``SolveParams.rel_gap``).
    tolerance: float | None = None
    #: status ``partial``: room id -> why the room has no answer (it is left empty in ``scene``).
    unfurnished: dict[str, str] = field(default_factory=dict)
    #: the per-room decomposition: every room's certified lower bound (its share of G).
    room_bounds: dict[str, float] = field(default_factory=dict)
    #: the arrangement stage (when it ran): per room its status, reason, relation cost and time,
    #: and the Benders cuts added to the instance stage with their infeasibility proofs.
    layout: dict[str, Any] | None = None

    @property
    def feasible(self) -> bool:
        return self.scene is not None and self.status in ANSWER_STATUSES

    def raise_if_infeasible(self) -> None:
        if self.status == "infeasible":
            raise InfeasibleError("no answer exists", list(self.explanation))

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "g_exact": self.g_exact,
            "objective_exact": self.objective_exact,
            "terms": dict(self.terms),
            "certified_lower_bound": self.certified_lower_bound,
            "gap_abs": self.gap_abs,
            "gap_rel": self.gap_rel,
            "gap_formula": GAP_FORMULA,
            "tolerance": self.tolerance,
            "time_s": self.time_s,
            "deterministic_time": self.deterministic_time,
            "scene": self.scene.to_json_dict() if self.scene is not None else None,
            "evaluation": self.evaluation.to_json_dict() if self.evaluation is not None else None,
            "cpsat_status": self.cpsat_status,
            "cpsat_objective": self.cpsat_objective,
            "cpsat_bound": self.cpsat_bound,
            "discretisation_error": dict(self.discretisation_error),
            "scale": self.scale,
            "seed": self.seed,
            "workers": self.workers,
            "deterministic": self.deterministic,
            "mode": self.mode,
            "versions": versions(),
            "model_fingerprint": self.model_fingerprint,
            "incumbents": self.incumbents,
            "lists": self.lists,
            "explanation": list(self.explanation),
            "unfurnished": dict(self.unfurnished),
            "layout": self.layout,
        }


def versions() -> dict[str, str]:
    import numpy

    import cpscene
    from cpscene.models.cpsat import ortools_version

    return {
        "python": platform.python_version(),
        "ortools": ortools_version(),
        "numpy": str(numpy.__version__),
        "cpscene": str(getattr(cpscene, "__version__", "unknown")),
    }
