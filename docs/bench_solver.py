"""Time to proven optimality on the example houses, at 1 and 2 workers, and the joint mode
against the sequential pipeline (issue: CP-SAT models with certified bounds).

Run from the repository root::

    python docs/bench_solver.py [--time-limit 60] [--houses instances/examples/*.json]

It prints two Markdown tables (copied into docs/solver.md). Each (house, workers) pair is solved
once in a fresh process-free run, side by side in one invocation, with the style ``sample:coffee``
and the default formulation. Times are wall-clock seconds on this machine.
"""

from __future__ import annotations

import argparse
import glob
import platform
import time

from cpscene.house import load_house
from cpscene.solve import SolveParams, solve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--houses", nargs="*", default=sorted(glob.glob("instances/examples/*.json")))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    print(f"machine: {platform.machine()}, Python {platform.python_version()}, time limit {args.time_limit:g} s\n")
    print("| house | rooms | workers | status | G exact | certified LB | gap_abs | time (s) |")
    print("|---|---|---|---|---|---|---|---|")
    seq: dict[str, float] = {}
    for path in args.houses:
        house = load_house(path)
        for workers in (1, 2):
            t0 = time.perf_counter()
            r = solve(house, "sample:coffee", "cpscene",
                      SolveParams(time_limit_s=args.time_limit, workers=workers, seed=args.seed))
            wall = time.perf_counter() - t0
            if workers == 2 and r.g_exact is not None:
                seq[path] = r.g_exact
            print(f"| {house.name} | {len(house.rooms)} | {workers} | {r.status} | {fmt(r.g_exact)} | "
                  f"{fmt(r.certified_lower_bound)} | {fmt(r.gap_abs)} | {wall:.1f} |", flush=True)

    print("\n| house | sequential G (2 workers) | joint G | joint J = G - h H | joint certified bound on J "
          "| joint status | difference (joint - sequential) | joint time (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for path in args.houses:
        house = load_house(path)
        t0 = time.perf_counter()
        r = solve(house, "sample:coffee", "cpscene",
                  SolveParams(mode="joint", time_limit_s=args.time_limit, workers=2, seed=args.seed))
        wall = time.perf_counter() - t0
        diff = (r.g_exact - seq[path]) if (r.g_exact is not None and path in seq) else None
        print(f"| {house.name} | {fmt(seq.get(path))} | {fmt(r.g_exact)} | {fmt(r.objective_exact)} | "
              f"{fmt(r.certified_lower_bound)} | {r.status} | {fmt(diff)} | {wall:.1f} |", flush=True)


def fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.6f}"


if __name__ == "__main__":
    main()
