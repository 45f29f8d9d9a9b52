"""Measure the baselines on example houses: python docs/bench_baselines.py [seconds]

Prints a Markdown table: per house, exact G of greedy, anneal and MILP (time limit in seconds,
default 5), the MILP lower bound and statuses. First list option of every room, style
sample:coffee, default formulation, seed 0.
"""

from __future__ import annotations

import sys
from pathlib import Path

from cpscene.baselines import BASELINES
from cpscene.house import load_house
from cpscene.prepare import build_list_problem, build_problem

EXAMPLES = Path(__file__).resolve().parent.parent / "instances" / "examples"


def main() -> None:
    limit = float(sys.argv[1]) if len(sys.argv) > 1 else 5.0
    print(f"| house | rooms | greedy G | anneal G ({limit:g} s) | anneal moves | MILP G ({limit:g} s) | MILP bound | MILP status |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("studio", "loft", "three-bedroom-study"):
        house = load_house(EXAMPLES / f"{name}.json")
        lp = build_list_problem(house)
        choice = {r.room_id: r.options[0].id for r in lp.rooms}
        p = build_problem(house, choice, style="sample:coffee", list_problem=lp)
        g = BASELINES["greedy"](p)
        a = BASELINES["anneal"](p, time_limit_s=limit, seed=0)
        m = BASELINES["milp"](p, time_limit_s=limit, seed=0)

        def fmt(r):  # type: ignore[no-untyped-def]
            return f"{r.g_exact:.4f}" + ("" if r.feasible else " (infeasible)") if r.scene is not None else "none"

        lb = "-" if m.lower_bound is None else f"{m.lower_bound:.4f}"
        print(f"| {name} | {len(p.rooms)} | {fmt(g)} | {fmt(a)} | {a.iterations} | {fmt(m)} | {lb} | {m.status} |")


if __name__ == "__main__":
    main()
