"""Certified relative gaps of the instance stage, load-independent: deterministic CP-SAT time.

Run from the repository root::

    python docs/bench_certificates.py [--families s m multilabel tight] [--det-time 10]
        [--problems DIR] [-o results.csv]
        [--workers 2 --time-limit 10] [--fidelity F] [--fidelity-encoding product|finish|cut]
        [--g2-encoding classes|transport] [--instances m01 ml05] [--no-complete-hints] [--no-room-threads]

Per instance of the families: the house's list stage (10 s, seed 0, or the Problem a
``cpscene bench`` folder stored under ``--problems DIR/problems/NAME.json``), then
``solve_problem(problem, SolveParams(mode="instances", deterministic=True, time_limit_s=T))``
(one worker, at most T deterministic seconds: the same on a loaded or an idle machine). Prints
per instance the status, the exact G, the certified bound, the honest relative gap (G - bound) / G,
the deterministic time used and the wall time; and a Markdown table.

``--workers 2 --time-limit 10``: the acceptance run instead, ``SolveParams(mode="instances",
workers=2, time_limit_s=10)`` on the wall clock (depends on the machine's load);
``--no-room-threads`` solves the rooms one at a time with both workers instead of side by side.
``--fidelity F`` overrides ``g3.fidelity`` (0: the coverage-only G3, for a side-by-side run),
``--fidelity-encoding`` the palette fidelity's CP-SAT encoding
(``cpscene.models.instances.FIDELITY_ENCODING``) and ``--g2-encoding`` ``g2.encoding``; none of
them changes the exact objective except ``--fidelity``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from cpscene.bench.files import write_rows_csv

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    from cpscene.bench import find_instances, prepare_instance
    from cpscene.problem import Problem
    from cpscene.solve import SolveParams, solve_problem

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--families", nargs="+", default=["s", "m", "multilabel", "tight"])
    ap.add_argument("--det-time", type=float, default=10.0)
    ap.add_argument("--problems", type=Path, default=None)
    ap.add_argument("-o", "--output", default="bench_certificates.csv")
    ap.add_argument("--workers", type=int, default=1, help="more than 1: a wall-clock run (--time-limit)")
    ap.add_argument("--time-limit", type=float, default=10.0, help="wall-clock seconds with --workers > 1")
    ap.add_argument("--fidelity", type=float, default=None, help="override g3.fidelity")
    ap.add_argument("--fidelity-encoding", choices=["product", "finish", "cut"], default=None)
    ap.add_argument("--g2-encoding", choices=["classes", "transport", "pairs"], default=None)
    ap.add_argument("--instances", nargs="*", default=None, help="only these instance names")
    ap.add_argument("--no-complete-hints", action="store_true",
                    help="give CP-SAT the partial hints as they are (cpscene.models.cpsat.COMPLETE_HINTS)")
    ap.add_argument("--no-room-threads", action="store_true",
                    help="solve the rooms one at a time with all the workers (SolveParams.room_threads = False)")
    args = ap.parse_args(argv)
    if args.no_complete_hints:
        from cpscene.models import cpsat

        cpsat.COMPLETE_HINTS = False
    if args.fidelity_encoding:
        from cpscene.models import instances

        instances.FIDELITY_ENCODING = args.fidelity_encoding
    overrides: dict[str, object] = {}
    if args.fidelity is not None:
        overrides["g3.fidelity"] = args.fidelity
    if args.g2_encoding:
        overrides["g2.encoding"] = args.g2_encoding
    if args.workers > 1:
        params = SolveParams(mode="instances", workers=args.workers, time_limit_s=args.time_limit,
                             room_threads=not args.no_room_threads)
    else:
        params = SolveParams(mode="instances", deterministic=True, time_limit_s=args.det_time, workers=1)
    rows = []
    for fam in args.families:
        for path in find_instances([ROOT / "instances" / fam]):
            if args.instances and path.stem not in args.instances:
                continue
            stored = args.problems / "problems" / f"{path.stem}.json" if args.problems else None
            if stored is not None and stored.exists():
                problem = Problem.from_json_dict(json.loads(stored.read_text(encoding="utf-8"))["problem"])
            else:
                problem = prepare_instance(path).problem
            if problem is None:
                continue
            if overrides:
                problem = dataclasses.replace(problem, formulation=problem.formulation.replace(**overrides))
            t0 = time.perf_counter()
            res = solve_problem(problem, params)
            g, lb = res.g_exact, res.certified_lower_bound
            rel = None if g is None or lb is None else (g - lb) / abs(g)
            row = {"instance": path.stem, "rooms": len(problem.rooms), "status": res.status, "g_exact": g,
                   "certified_lower_bound": lb, "gap_rel": rel, "det_time": round(res.deterministic_time, 2),
                   "wall_s": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
            write_rows_csv(Path(args.output), rows)
    print("| instance | rooms | status | G | certified bound | gap (G - bound) / G | det. time | wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        gap = "" if r["gap_rel"] is None else f"{100 * float(r['gap_rel']):.4f} %"  # type: ignore[arg-type]
        g = "" if r["g_exact"] is None else f"{float(r['g_exact']):.6f}"  # type: ignore[arg-type]
        lb = "" if r["certified_lower_bound"] is None else f"{float(r['certified_lower_bound']):.6f}"  # type: ignore[arg-type]
        print(f"| {r['instance']} | {r['rooms']} | {r['status']} | {g} | {lb} | {gap} | {r['det_time']} | {r['wall_s']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
