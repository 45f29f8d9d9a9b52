"""Solve a house or a prepared problem with CP-SAT and certify the answer (docs/solver.md).

``solve_problem(problem, params)`` runs the instance stage; ``solve(house_or_problem, ...)``
runs the chosen mode: ``sequential`` (list stage, then instance stage), ``joint`` (both in one
model), ``instances`` (a prepared Problem, or a house through the list stage's answer) or
``lists`` (list stage only). Every incumbent is decoded and scored by the exact verifier outside
the CP-SAT callback; the returned scene is the incumbent with the lowest exact objective.

Certificate: ``certified_lower_bound = CP-SAT bound / scale - the surrogate's worst excess`` is a
lower bound on the exact optimum; ``gap_abs = g_exact - certified_lower_bound`` and
``gap_rel = gap_abs / |g_exact|`` (:mod:`cpscene.certificate`, which also states the statuses).

Infeasibility is returned, not raised: ``Result(status="infeasible", explanation=[...])``
where every line names the room and the reason (the CLI prints it and exits with code 3;
:meth:`Result.raise_if_infeasible` turns it into :class:`~cpscene.errors.InfeasibleError`).

The package's modules: :mod:`~cpscene.solve.result` (``SolveParams``, ``Incumbent``,
``Result``, ``STATUSES``, ``GAP_FORMULA``, ``versions``), :mod:`~cpscene.solve.api`
(``solve``, ``solve_problem``), :mod:`~cpscene.solve.whole` (one model for the instance
stage), :mod:`~cpscene.solve.rooms` (the per-room decomposition), :mod:`~cpscene.solve.joint`
(``solve_joint``), :mod:`~cpscene.solve.search` (running one CP-SAT model, status and
certificate) and :mod:`~cpscene.solve.explain` (infeasibility explanations). Every name is
importable from ``cpscene.solve``; patch a helper in the module that looks it up (for example
``cpscene.solve.rooms._solve_whole`` for the per-room solves).
"""

from __future__ import annotations

from cpscene.solve.api import solve, solve_problem
from cpscene.solve.explain import _explain_by_rooms as _explain_by_rooms
from cpscene.solve.explain import explain_problem, explain_room
from cpscene.solve.joint import solve_joint
from cpscene.solve.result import GAP_FORMULA, STATUSES, Incumbent, Result, SolveParams, versions
from cpscene.solve.result import Mode as Mode
from cpscene.solve.rooms import _identical_rooms as _identical_rooms
from cpscene.solve.rooms import room_subproblem as room_subproblem
from cpscene.solve.rooms import separable as separable
from cpscene.solve.whole import _solve_whole as _solve_whole

__all__ = [
    "GAP_FORMULA",
    "STATUSES",
    "Incumbent",
    "Result",
    "SolveParams",
    "explain_problem",
    "explain_room",
    "solve",
    "solve_joint",
    "solve_problem",
    "versions",
]
