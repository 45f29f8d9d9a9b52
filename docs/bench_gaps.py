"""Certified gaps of whole houses under one formulation (docs/style.md, "Coherence").

Per house: ``cpscene.solve`` in sequential mode with ``--time-limit`` seconds and 2 workers, then one
table row: status, exact G, certified lower bound, ``gap_abs / G`` and G4 at the answer. Usage (from
the repository root)::

    python docs/bench_gaps.py coherence 60 instances/s/*.json instances/m/*.json
"""

from __future__ import annotations

import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    from cpscene.house import load_house
    from cpscene.solve import SolveParams, solve

    form, tl, houses = argv[0], float(argv[1]), argv[2:]
    print("| house | formulation | status | G | LB | gap_abs / G | G4 | wall s |")
    print("|---|---|---|---|---|---|---|---|")
    for h in houses:
        t0 = time.perf_counter()
        r = solve(load_house(h), formulation=form, params=SolveParams(time_limit_s=tl, workers=2))
        name, wall = Path(h).stem, time.perf_counter() - t0
        g, lb = r.g_exact, r.certified_lower_bound
        if g is None or lb is None:
            print(f"| {name} | {form} | {r.status} | - | - | - | - | {wall:.1f} |", flush=True)
            continue
        print(f"| {name} | {form} | {r.status} | {g:.6f} | {lb:.6f} | {(g - lb) / abs(g):.3%} | "
              f"{r.terms.get('G4', 0.0):.4f} | {wall:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
