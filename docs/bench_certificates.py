"""Certified relative gaps of the instance stage, load-independent: deterministic CP-SAT time.

Run from the repository root::

    python docs/bench_certificates.py [--families s m multilabel tight] [--det-time 10]
        [--problems DIR] [-o results.csv]

Per instance of the families: the house's list stage (10 s, seed 0, or the Problem a
``cpscene bench`` folder stored under ``--problems DIR/problems/NAME.json``), then
``solve_problem(problem, SolveParams(mode="instances", deterministic=True, time_limit_s=T))``
(one worker, at most T deterministic seconds: the same on a loaded or an idle machine). Prints
per instance the status, the exact G, the certified bound, the honest relative gap (G - bound) / G,
the deterministic time used and the wall time; and a Markdown table.
"""

from __future__ import annotations

import argparse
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
    args = ap.parse_args(argv)
    rows = []
    for fam in args.families:
        for path in find_instances([ROOT / "instances" / fam]):
            stored = args.problems / "problems" / f"{path.stem}.json" if args.problems else None
            if stored is not None and stored.exists():
                problem = Problem.from_json_dict(json.loads(stored.read_text(encoding="utf-8"))["problem"])
            else:
                problem = prepare_instance(path).problem
            if problem is None:
                continue
            t0 = time.perf_counter()
            res = solve_problem(problem, SolveParams(mode="instances", deterministic=True,
                                                     time_limit_s=args.det_time, workers=1))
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
