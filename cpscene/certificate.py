"""What a certificate proves, in one place: the gap formula, the statuses, and the check of
the claims a recorded answer makes (docs/solver.md, "Certificate, gap, statuses").

The solver (``cpscene.solve``), the benchmark, the service and ``cpscene verify`` all use these
functions, so the numbers they print agree. Nothing here imports ortools.

Gap. For an exact objective value ``v`` (the verifier's G of the answer, or J in joint mode)
and a certified lower bound ``lb`` on the exact optimum::

    gap_abs = v - lb
    gap_rel = gap_abs / |v|        (v != 0)
    gap_rel = 0 if gap_abs <= 0, else +inf   (v == 0; JSON writes +inf as null)

as MIPLIB, Gurobi and CPLEX do (relative to the primal value). With G about 0.1 on real
houses, the former ``gap_abs / max(1, |v|)`` understated the gap about ten times.

Statuses of an answer with a certificate (the tolerance is relative, default 1e-4):

- ``proven_optimal``: ``gap_rel <= tolerance`` on the exact objective of the whole house;
- ``optimal_within_gap``: the search is complete (CP-SAT proved its integer surrogate optimal,
  refined where needed) but what remains of the certified gap is discretisation error above the
  tolerance; ``gap_rel`` is the real figure;
- ``feasible``: a verified answer; the search stopped (time limit, stop request) before it
  was complete;
- ``partial``: some rooms are furnished and certified, others have no answer (each named with
  its reason); only when the caller allowed partial answers;
- ``infeasible``, ``unknown``: no answer.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: the default relative tolerance of ``proven_optimal``.
DEFAULT_TOLERANCE = 1e-4

STATUSES = ("proven_optimal", "optimal_within_gap", "feasible", "partial", "infeasible", "unknown")
#: statuses of an answer that covers every room.
COMPLETE_STATUSES = ("proven_optimal", "optimal_within_gap", "feasible")
#: statuses that come with a scene (``partial``: some rooms are empty).
ANSWER_STATUSES = (*COMPLETE_STATUSES, "partial")

GAP_FORMULA = (
    "gap_abs = value - certified_lower_bound; gap_rel = gap_abs / |value| (value = 0: gap_rel = 0 if "
    "gap_abs <= 0, else infinite, written null); value = g_exact (J = objective_exact in joint mode); "
    "certified_lower_bound = cpsat_bound - discretisation_error.lower_bound_slack (per-room decomposition: "
    "the sum of the rooms' certified bounds); proven_optimal needs gap_rel <= tolerance (relative) on the "
    "exact objective of the whole house"
)


def gaps(value: float, lower_bound: float | None) -> tuple[float | None, float | None]:
    """(gap_abs, gap_rel) of an exact objective value against a certified lower bound."""
    if lower_bound is None or not math.isfinite(lower_bound):
        return None, None
    gap = value - lower_bound
    return gap, relative_gap(value, gap)


def relative_gap(value: float, gap_abs: float) -> float:
    """``gap_abs / |value|``; for ``value == 0``: 0 if the gap is closed, else infinite."""
    if value == 0:
        return 0.0 if gap_abs <= 0 else math.inf
    return gap_abs / abs(value)


def is_proven(gap_rel: float | None, tolerance: float = DEFAULT_TOLERANCE) -> bool:
    return gap_rel is not None and gap_rel <= tolerance


def status_of(gap_rel: float | None, search_complete: bool, tolerance: float = DEFAULT_TOLERANCE) -> str:
    """The status of a verified answer: proven by the certificate, else complete search or not."""
    if is_proven(gap_rel, tolerance):
        return "proven_optimal"
    return "optimal_within_gap" if search_complete else "feasible"


# ------------------------------------------------------------------ claims
@dataclass(frozen=True)
class Claim:
    """One recorded claim and whether the re-score supports it."""

    name: str
    holds: bool
    message: str


#: two floats recorded in JSON and recomputed agree when within this relative difference.
CLAIM_RTOL = 1e-9


def _close(a: float, b: float, rtol: float = CLAIM_RTOL) -> bool:
    return abs(a - b) <= rtol * max(1.0, abs(a), abs(b)) + 1e-15


def _num(x: Any) -> float | None:
    if isinstance(x, bool) or not isinstance(x, int | float):
        return None
    return float(x)


def _mapping(x: Any) -> Mapping[str, Any]:
    return x if isinstance(x, Mapping) else {}


def recorded_claims(data: Mapping[str, Any]) -> dict[str, Any] | None:
    """The claims of a ``scene.json`` document (its ``house`` block) or of a solver result JSON
    (``Result.to_json_dict()``), normalised; None for a bare scene (nothing is claimed)."""
    house = data.get("house")
    if isinstance(house, Mapping) and "status" in house:
        solver, params = _mapping(house.get("solver")), _mapping(house.get("parameters"))
        return {
            "status": house.get("status"),
            "g": house.get("g"),
            "terms": house.get("terms"),
            "feasible": house.get("feasible"),
            "objective_exact": house.get("objective_exact"),
            "certified_lower_bound": house.get("certified_lower_bound"),
            "gap_abs": house.get("gap_abs"),
            "gap_rel": house.get("gap_rel"),
            "tolerance": params.get("rel_gap", solver.get("tolerance")),
            "lists": solver.get("lists"),
        }
    if "g_exact" in data and "status" in data:
        params, ev = _mapping(data.get("params")), _mapping(data.get("evaluation"))
        return {
            "status": data.get("status"),
            "g": data.get("g_exact"),
            "terms": data.get("terms"),
            "feasible": ev.get("feasible"),
            "objective_exact": data.get("objective_exact"),
            "certified_lower_bound": data.get("certified_lower_bound"),
            "gap_abs": data.get("gap_abs"),
            "gap_rel": data.get("gap_rel"),
            "tolerance": params.get("rel_gap", data.get("tolerance")),
            "lists": data.get("lists"),
        }
    return None


def check_claims(claims: Mapping[str, Any], g: float, terms: Mapping[str, float], feasible: bool) -> list[Claim]:
    """Every recorded claim against the exact re-score (``g``, ``terms``, ``feasible`` of
    :func:`cpscene.verify.evaluate`). The certified lower bound cannot be re-derived without
    solving; what is checked is everything the numbers must satisfy: the bound is not above the
    exact value, the gaps follow :data:`GAP_FORMULA`, and the status is the one the gap supports."""
    out: list[Claim] = []

    def claim(name: str, holds: bool, message: str) -> None:
        out.append(Claim(name, holds, message))

    rg = _num(claims.get("g"))
    if rg is None:
        claim("g", False, f"no numeric G is recorded (got {claims.get('g')!r})")
    else:
        claim("g", _close(rg, g), f"recorded G = {rg:.12g}, the exact re-score gives {g:.12g}"
              + ("" if _close(rg, g) else f" (difference {rg - g:+.3g})"))
    rterms = claims.get("terms")
    if isinstance(rterms, Mapping):
        for k, v in sorted(terms.items()):
            r = _num(rterms.get(k))
            ok = r is not None and _close(r, v)
            claim(f"terms.{k}", ok, f"recorded {k} = {rterms.get(k)!r}, the re-score gives {v:.12g}")
    status = claims.get("status")
    rfeas = claims.get("feasible")
    if isinstance(rfeas, bool):
        claim("feasible", rfeas == feasible,
              f"recorded feasible = {rfeas}, the re-score finds the scene {'feasible' if feasible else 'infeasible'}")
    if status in ANSWER_STATUSES and status != "partial":
        claim("status", feasible, f"status {status!r} claims a feasible answer; the re-score finds it "
              f"{'feasible' if feasible else 'infeasible'}")
    # the certified objective: G, or J = G - h_weight * H in joint mode
    j = _num(claims.get("objective_exact"))
    value = g
    lists = claims.get("lists") if isinstance(claims.get("lists"), Mapping) else None
    if j is not None and not _close(j, g):
        value = j
        if lists is not None and _num(lists.get("H")) is not None and _num(lists.get("h_weight")) is not None:
            jj = g - float(lists["h_weight"]) * float(lists["H"])
            claim("objective_exact", _close(j, jj), f"recorded J = {j:.12g}; G - h_weight * H from the "
                  f"recorded H gives {jj:.12g}")
    lb = _num(claims.get("certified_lower_bound"))
    if lb is None:
        if status in ("proven_optimal", "optimal_within_gap"):
            claim("status", False, f"status {status!r} needs a certified lower bound; none is recorded")
        return out
    claim("certified_lower_bound", lb <= value + 1e-12 * max(1.0, abs(value)),
          f"certified lower bound {lb:.12g} {'<=' if lb <= value + 1e-12 * max(1.0, abs(value)) else 'is above'} "
          f"the exact value {value:.12g}")
    gap_abs, gap_rel = gaps(value, lb)
    assert gap_abs is not None and gap_rel is not None
    ra = _num(claims.get("gap_abs"))
    if "gap_abs" in claims and claims.get("gap_abs") is not None:
        claim("gap_abs", ra is not None and _close(ra, gap_abs),
              f"recorded gap_abs = {claims.get('gap_abs')!r}, value - bound = {gap_abs:.6g}")
    rr = claims.get("gap_rel")
    if rr is not None or not math.isfinite(gap_rel):
        rrn = _num(rr)
        ok = (rrn is None and not math.isfinite(gap_rel)) or (rrn is not None and math.isfinite(gap_rel)
                                                              and _close(rrn, gap_rel, 1e-6))
        claim("gap_rel", ok, f"recorded gap_rel = {rr!r}, (value - bound) / |value| = {gap_rel:.6g}")
    tol = _num(claims.get("tolerance"))
    tol = DEFAULT_TOLERANCE if tol is None else tol
    if status == "proven_optimal":
        claim("status", is_proven(gap_rel, tol),
              f"status 'proven_optimal' needs gap_rel <= {tol:g}; the recorded bound gives {gap_rel:.3g}")
    return out


__all__ = [
    "ANSWER_STATUSES",
    "COMPLETE_STATUSES",
    "DEFAULT_TOLERANCE",
    "GAP_FORMULA",
    "STATUSES",
    "Claim",
    "check_claims",
    "gaps",
    "is_proven",
    "recorded_claims",
    "relative_gap",
    "status_of",
]
