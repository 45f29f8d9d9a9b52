"""Ctrl-C during a decomposed solve, in a child process (a failure kills the process, so it must
not be the test runner's): it stops the whole solve, and works even after a CP-SAT solve with
CP-SAT's own SIGINT handling (the 9.15 default, as the list stage uses) left SIGINT at SIG_DFL."""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import importlib, os, signal, threading
    from ortools.sat.python import cp_model

    m = cp_model.CpModel()
    m.maximize(m.new_int_var(0, 3, "x"))
    cp_model.CpSolver().solve(m)  # catch_sigint_signal on: SIGINT is SIG_DFL afterwards

    from cpscene.models import cpsat
    from cpscene.synthetic import random_problem

    solve = importlib.import_module("cpscene.solve")
    real = cpsat.solve_interruptibly
    fired = []

    def first_search_gets_ctrl_c(*args, **kwargs):
        if not fired:
            fired.append(1)
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
        return real(*args, **kwargs)

    cpsat.solve_interruptibly = first_search_gets_ctrl_c
    from cpscene.formulation import Formulation

    # a problem still searching at 0.3 s (under the CIEDE2000 default this one is solved sooner)
    p = random_problem(7, n_rooms=3, n_categories=10, n_instances=8, n_finishes=10,
                       formulation=Formulation().replace(**{"g3.distance": "hsv"}))
    res = solve.solve_problem(p, solve.SolveParams(mode="instances", workers=1, time_limit_s=60,
                                                   rel_gap=0.0, abs_gap=0.0))
    stopped = any("interrupted" in e or "stopped before" in e for e in res.explanation)
    print("RESULT", res.status, res.scene is not None, stopped, round(res.time_s, 1))
    """
)


def test_ctrl_c_after_a_default_cpsat_solve_still_stops_the_search() -> None:
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"killed or failed ({proc.returncode}): {proc.stderr[-2000:]}"
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT"))
    _, status, has_scene, stopped, secs = line.split()
    assert status == "feasible" and has_scene == "True" and stopped == "True"
    assert float(secs) < 30
