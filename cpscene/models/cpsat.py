"""The adapter between cpscene and OR-Tools CP-SAT (9.15 snake_case API).

Everything the instance and joint models need from ortools goes through here: the model
type, solver parameter setup, a solution callback that only copies values into a queue,
status mapping and version / fingerprint reporting.
"""

from __future__ import annotations

import hashlib
import queue
import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import ortools
from ortools.sat.python import cp_model

CpModel = cp_model.CpModel
CpSolver = cp_model.CpSolver
IntVar = cp_model.IntVar
LinearExpr = cp_model.LinearExpr

#: CP-SAT status name per status code.
STATUS_NAMES: dict[int, str] = {
    int(cp_model.OPTIMAL): "OPTIMAL",
    int(cp_model.FEASIBLE): "FEASIBLE",
    int(cp_model.INFEASIBLE): "INFEASIBLE",
    int(cp_model.MODEL_INVALID): "MODEL_INVALID",
    int(cp_model.UNKNOWN): "UNKNOWN",
}

#: the scale is chosen so that 8 x (an upper estimate of the reachable objective) stays below
#: this. It bounds the reachable objective, not the naive activity sum(|coef| x max|var|): the
#: G2 class-pair literals of one table are mutually exclusive but all count in that sum, which
#: is 1.9e9 - 2.3e9 (around 2^31 = 2.15e9) on the example and l/ houses, whole-house and per-room
#: models alike. Single coefficients stay below ~1e7, linear constraints' activities below ~1.4e8.
COEFFICIENT_BUDGET = 2**30


def ortools_version() -> str:
    return str(getattr(ortools, "__version__", "unknown"))


def model_fingerprint(model: cp_model.CpModel) -> str:
    """A stable hash of the model proto's text form (sha256, first 16 hex digits); taken before
    hints are added, so it identifies the model, not the hint."""
    return hashlib.sha256(str(model.proto).encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class SolverSetup:
    time_limit_s: float
    det_time_limit: float | None
    rel_gap: float
    abs_gap: float
    workers: int
    seed: int
    deterministic: bool
    presolve: bool
    log: bool
    #: CP-SAT ``linearization_level``; 2 (CP-SAT's default is 1) puts every constraint's linear
    #: relaxation into the LP and proves the example rooms about twice as fast (docs/solver.md).
    linearization_level: int = 2
    #: CP-SAT ``cp_model_probing_level`` (its default 2). The instance stage sets 1: on the suite's
    #: room models the level-2 probing took most of each presolve, and level 1 proved the S, M and
    #: multi-label houses in 30-60 % less deterministic time (docs/solver.md, "CP-SAT parameters").
    probing_level: int = 2


def make_solver(setup: SolverSetup) -> cp_model.CpSolver:
    """A CpSolver with cpscene's parameter conventions.

    deterministic: one worker, the given seed, a deterministic time limit (``det_time_limit``
    or ``time_limit_s``) and no wall-clock limit, so two runs are identical.
    """
    solver = cp_model.CpSolver()
    p = solver.parameters
    p.random_seed = int(setup.seed)
    p.relative_gap_limit = float(setup.rel_gap)
    p.absolute_gap_limit = float(setup.abs_gap)
    if setup.deterministic:
        p.num_workers = 1
        p.max_deterministic_time = float(setup.det_time_limit if setup.det_time_limit is not None else setup.time_limit_s)
    else:
        p.num_workers = max(1, int(setup.workers))
        p.max_time_in_seconds = float(setup.time_limit_s)
        if setup.det_time_limit is not None:
            p.max_deterministic_time = float(setup.det_time_limit)
    if not setup.presolve:
        p.cp_model_presolve = False
    # google/or-tools#5293 (9.15): the at-most-one/linear inclusion presolve sums activities in a
    # 32-bit int and can certify a wrong optimum; constraint activities stay far below 2^31, but
    # the objective's naive activity can exceed it (see COEFFICIENT_BUDGET), and this switch
    # removes that code path entirely. Keep it until a release carries the int64 fix.
    p.presolve_inclusion_work_limit = 0
    if setup.log:
        stream_log_to_stderr(solver)
    # Ctrl-C is handled in Python by solve_interruptibly (CP-SAT's own handler would swallow it:
    # a decomposed solve would stop one room's search and carry on with the next rooms)
    p.catch_sigint_signal = False
    p.linearization_level = int(setup.linearization_level)
    p.cp_model_probing_level = int(setup.probing_level)
    return solver


def _stderr_line(line: str) -> None:
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


def stream_log_to_stderr(solver: cp_model.CpSolver) -> None:
    """Turn on CP-SAT's search log and send it to stderr, line by line (CP-SAT writes it to
    stdout by default, where it would mix with a command's JSON output)."""
    solver.parameters.log_search_progress = True
    solver.parameters.log_to_stdout = False
    solver.log_callback = _stderr_line


class QueueCallback(cp_model.CpSolverSolutionCallback):
    """Copies (objective, bound, wall time, values of ``variables``) into a queue; and, with
    ``stop_below``, stops the search at the first solution whose objective is below it
    (``stopped_early``). The stop is taken inside the callback, so with one worker it happens at
    the same point of the search in every run (deterministic mode stays reproducible)."""

    def __init__(self, variables: Sequence[Any], out: queue.Queue[Any], stop_below: float | None = None) -> None:
        super().__init__()
        self._vars = list(variables)
        self._out = out
        self._stop_below = stop_below
        self.count = 0
        self.stopped_early = False

    def on_solution_callback(self) -> None:
        self.count += 1
        self._out.put(
            (float(self.objective_value), float(self.best_objective_bound), float(self.wall_time),
             [int(self.value(v)) for v in self._vars])
        )
        if self._stop_below is not None and not self.stopped_early and self.objective_value < self._stop_below:
            self.stopped_early = True
            self.stop_search()


def stop_when_set(solver: cp_model.CpSolver, event: threading.Event, done: threading.Event) -> threading.Thread:
    """A daemon thread that calls ``solver.stop_search()`` (repeatedly) once ``event`` is set."""

    def run() -> None:
        while not done.is_set():
            if event.wait(0.05):
                while not done.is_set():
                    solver.stop_search()
                    time.sleep(0.05)
                return

    t = threading.Thread(target=run, name="cpscene-stop", daemon=True)
    t.start()
    return t


def _rearm_sigint() -> None:
    """Re-install Python's SIGINT handler (main thread only). A CP-SAT 9.15 solve with
    ``catch_sigint_signal`` on (its default, e.g. another module's CpSolver) leaves SIGINT at
    SIG_DFL when it returns, so a later Ctrl-C would kill the process without a KeyboardInterrupt."""
    if threading.current_thread() is not threading.main_thread():
        return
    handler = signal.getsignal(signal.SIGINT)
    if handler is not None:  # None: a handler not installed from Python; leave it
        signal.signal(signal.SIGINT, handler)


#: deterministic seconds the hint completion may spend (it fixes every hinted variable, so
#: presolve and propagation usually finish it in well under 0.1).
HINT_COMPLETION_DET_S = 1.0
#: complete every hint before a solve (:func:`complete_hint`); the benchmark switches it off for comparison.
COMPLETE_HINTS = True


def hint_coverage(model: cp_model.CpModel) -> tuple[int, int]:
    """(variables with a hint, variables of the model)."""
    proto = model.proto
    return len({int(v) for v in proto.solution_hint.vars}), len(proto.variables)


def complete_hint(model: cp_model.CpModel, det_limit_s: float = HINT_COMPLETION_DET_S) -> bool:
    """Replace the model's solution hint by a complete and feasible one, or remove it.

    CP-SAT 9.15 can abort the whole process during presolve when a hinted value falls outside a
    domain that presolve reduced (google/or-tools#5288, ``std::out_of_range:
    absl::btree_map::at`` in ``SolutionCrush::SetOrUpdateVarToDomainWithOptionalEscapeValue``; the
    crush only runs on variables that carry a hint value). cpscene's hints set the decisions only
    (instances, counts, finishes), and one that a layout cut or a refinement window excludes is
    infeasible. So the hint is completed by a separate, hint-free solve of a copy of the model
    with every hinted variable fixed to its value (one worker, at most ``det_limit_s``
    deterministic seconds): its optimum becomes the hint of every variable. If the copy is
    infeasible or not solved in time, the hint is removed (a solve without a hint never runs
    the crush). Returns True when the model ends with a complete hint. The model's fingerprint
    (:func:`model_fingerprint`) is taken before hints and does not change."""
    proto = model.proto
    hint = dict(zip((int(v) for v in proto.solution_hint.vars), (int(x) for x in proto.solution_hint.values),
                    strict=True))
    if not hint:
        return False
    values = _fixed_solution(model, hint, det_limit_s)
    model.clear_hints()
    if values is None:
        return False
    for i, value in enumerate(values):
        model.add_hint(model.get_int_var_from_proto_index(i), value)
    return True


def _fixed_solution(model: cp_model.CpModel, fixed: dict[int, int], det_limit_s: float) -> list[int] | None:
    """Every variable's value in the optimum of ``model`` with the variables ``fixed`` (proto index
    -> value) fixed, solved without a hint by one worker within ``det_limit_s`` deterministic
    seconds; None if a value lies outside its domain, the copy is infeasible or not solved."""
    copy = model.clone()
    cproto = copy.proto
    for i, value in fixed.items():
        dom = list(cproto.variables[i].domain)
        if not any(lo <= value <= hi for lo, hi in zip(dom[::2], dom[1::2], strict=True)):
            return None
        cproto.variables[i].domain.clear()
        cproto.variables[i].domain.extend([value, value])
    copy.clear_hints()
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    solver.parameters.max_deterministic_time = float(det_limit_s)
    solver.parameters.presolve_inclusion_work_limit = 0  # as make_solver (google/or-tools#5293)
    solver.parameters.catch_sigint_signal = False
    if solver.solve(copy) not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return None
    return [int(solver.value(copy.get_int_var_from_proto_index(i))) for i in range(len(cproto.variables))]


def solve_interruptibly(solver: cp_model.CpSolver, model: cp_model.CpModel,
                        callback: cp_model.CpSolverSolutionCallback | None = None) -> tuple[Any, bool]:
    """``solver.solve(model, callback)`` in a helper thread while this thread waits; a
    KeyboardInterrupt (Ctrl-C) during the wait stops the search instead of propagating.
    Returns (status code, whether it was interrupted). An exception of ``solve`` is re-raised."""
    _rearm_sigint()
    out: dict[str, Any] = {}
    finished = threading.Event()

    def work() -> None:
        try:
            if COMPLETE_HINTS:  # in the helper thread too: a Ctrl-C meanwhile stops the search below
                complete_hint(model)
            out["code"] = solver.solve(model, callback)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
            out["exc"] = exc
        finally:
            finished.set()

    threading.Thread(target=work, name="cpscene-cpsat", daemon=True).start()
    interrupted = False
    while True:
        try:
            if finished.wait(0.05 if interrupted else 1.0):
                break
            if interrupted:  # stop_search before the search started is lost: repeat it
                solver.stop_search()
        except KeyboardInterrupt:
            interrupted = True
            solver.stop_search()
    if "exc" in out:
        raise out["exc"]
    return out["code"], interrupted


def status_name(code: Any) -> str:
    return STATUS_NAMES.get(int(code), "UNKNOWN")


__all__ = [
    "COEFFICIENT_BUDGET",
    "CpModel",
    "CpSolver",
    "IntVar",
    "LinearExpr",
    "QueueCallback",
    "STATUS_NAMES",
    "SolverSetup",
    "make_solver",
    "model_fingerprint",
    "ortools_version",
    "complete_hint",
    "hint_coverage",
    "solve_interruptibly",
    "status_name",
    "stop_when_set",
    "stream_log_to_stderr",
]
