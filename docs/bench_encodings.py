"""Time-to-proof of the CP-SAT instance model per room, by G2 encoding and CP-SAT parameters.

Every room of every example house (its first list option, style ``sample:coffee``) is solved
alone (``room_subproblem``) for each variant; the table gives the model size and the wall time
until CP-SAT proves its surrogate optimal (``-`` when the time limit hit first), and CP-SAT's
deterministic time (load-independent with one worker, so the fairer comparison on a shared machine).

    python docs/bench_encodings.py                      # all rooms, every encoding, 2 workers
    python docs/bench_encodings.py --rooms two-bedroom:0 --seeds 0 1 2 --workers 1 2
    python docs/bench_encodings.py --param linearization_level=2 --encodings transport
    python docs/bench_encodings.py --set weights.mu3=0 --no-merge

Run from the repository root.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from cpscene.house import load_house
from cpscene.models import instances
from cpscene.models.cpsat import SolverSetup, make_solver, status_name
from cpscene.models.instances import build_instance_model
from cpscene.prepare import build_list_problem, build_problem
from cpscene.problem import Problem
from cpscene.solve import room_subproblem

ENCODINGS = ("classes", "transport", "pairs")


def rooms(selection: list[str] | None) -> list[tuple[str, Problem]]:
    out = []
    for path in sorted(Path("instances/examples").glob("*.json")):
        h = load_house(str(path))
        lp = build_list_problem(h)
        p = build_problem(h, {r.room_id: r.options[0].id for r in lp.rooms}, style="sample:coffee", list_problem=lp)
        for i, r in enumerate(p.rooms):
            key = f"{path.stem}:{i}"
            if selection is None or key in selection or path.stem in selection:
                out.append((f"{key}:{r.room_id}", room_subproblem(p, i)))
    return out


def run(problem: Problem, encoding: str, workers: int, seed: int, limit: float, extra: dict[str, Any],
        changes: dict[str, Any] | None = None) -> dict[str, Any]:
    form = problem.formulation.replace(**{**(changes or {}), "g2.encoding": encoding})
    prob = dataclasses.replace(problem, formulation=form)
    t0 = time.perf_counter()
    im = build_instance_model(prob)
    build = time.perf_counter() - t0
    solver = make_solver(SolverSetup(limit, None, 0.0, 0.0, workers, seed, False, True, False))
    for k, v in extra.items():
        setattr(solver.parameters, k, v)
    t0 = time.perf_counter()
    st = status_name(solver.solve(im.model))
    wall = time.perf_counter() - t0
    return {"vars": len(im.model.proto.variables), "cons": len(im.model.proto.constraints), "build": build,
            "status": st, "time": wall, "dtime": float(solver.response_proto.deterministic_time), "obj": solver.objective_value / im.scale,
            "bound": solver.best_objective_bound / im.scale}


def parse_param(s: str) -> tuple[str, Any]:
    k, v = s.split("=", 1)
    for cast in (int, float):
        try:
            return k, cast(v)
        except ValueError:
            pass
    return k, {"true": True, "false": False}.get(v.lower(), v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rooms", nargs="*", help="house stems or house:index keys (default: all rooms)")
    ap.add_argument("--encodings", nargs="*", default=list(ENCODINGS))
    ap.add_argument("--seeds", nargs="*", type=int, default=[0])
    ap.add_argument("--workers", nargs="*", type=int, default=[2])
    ap.add_argument("--limit", type=float, default=60.0)
    ap.add_argument("--param", action="append", default=[], help="CP-SAT parameter key=value (repeatable)")
    ap.add_argument("--set", action="append", default=[], help="formulation change key=value, e.g. weights.mu3=0")
    ap.add_argument("--no-merge", action="store_true", help="offer every usable instance (no interchangeable groups)")
    a = ap.parse_args(argv)
    instances.MERGE_INTERCHANGEABLE = not a.no_merge
    extra = dict(parse_param(s) for s in a.param)
    changes = dict(parse_param(s) for s in a.set)
    print(f"params {extra or 'default'}; formulation changes {changes or 'none'}; merge {not a.no_merge}; limit {a.limit:g} s; seeds {a.seeds}")
    print("| room | encoding | workers | vars | constraints | status | time to proof (s) per seed | median | "
          "median det. time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for key, prob in rooms(a.rooms):
        objs: set[float] = set()
        for enc in a.encodings:
            for w in a.workers:
                rs = [run(prob, enc, w, s, a.limit, extra, changes) for s in a.seeds]
                times = [r["time"] if r["status"] == "OPTIMAL" else float("inf") for r in rs]
                objs.update(round(r["obj"], 9) for r in rs if r["status"] == "OPTIMAL")
                cells = " ".join("-" if t == float("inf") else f"{t:.2f}" for t in times)
                med = statistics.median(times)
                dmed = statistics.median(r["dtime"] if r["status"] == "OPTIMAL" else float("inf") for r in rs)
                print(f"| {key} | {enc} | {w} | {rs[0]['vars']} | {rs[0]['cons']} | {rs[-1]['status']} | {cells} | "
                      f"{'-' if med == float('inf') else f'{med:.2f}'} | {'-' if dmed == float('inf') else f'{dmed:.2f}'} |",
                      flush=True)
        if len(objs) > 1:
            print(f"WARNING: {key}: different optima {sorted(objs)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
