"""Certified gaps of whole houses under one formulation (docs/style.md, "Coherence").

Per house: ``cpscene.solve`` in sequential mode with ``--time-limit`` seconds and 2 workers, then one
table row: status, exact G, certified lower bound, ``gap_abs / G``, G4 at the answer and three
``cpscene evaluate`` metrics of the answer (``cpscene.evaluate``: the same-family and same-finish
shares of same-category pairs across rooms, and the area-weighted CIEDE2000 to the nearest target
colour). Usage (from the repository root)::

    python docs/bench_gaps.py coherence 60 instances/s/*.json instances/m/*.json
"""

from __future__ import annotations

import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    from cpscene.evaluate import evaluate_scene
    from cpscene.house import load_house
    from cpscene.solve import SolveParams, solve

    form, tl, houses = argv[0], float(argv[1]), argv[2:]
    print("| house | formulation | status | G | LB | gap_abs / G | G4 | same family across rooms "
          "| same finish across rooms | palette dE00 | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for h in houses:
        t0 = time.perf_counter()
        house = load_house(h)
        r = solve(house, formulation=form, params=SolveParams(time_limit_s=tl, workers=2))
        name, wall = Path(h).stem, time.perf_counter() - t0
        g, lb = r.g_exact, r.certified_lower_bound
        if g is None or lb is None:
            print(f"| {name} | {form} | {r.status} | - | - | - | - | - | - | - | {wall:.1f} |", flush=True)
            continue
        q = evaluate_scene(r.scene, house)["total"] if r.scene is not None else {}
        cells = [_pct(q.get(k)) for k in ("cross_room_same_family_share", "cross_room_same_finish_share")]
        de = q.get("palette_de00_mean")
        print(f"| {name} | {form} | {r.status} | {g:.6f} | {lb:.6f} | {(g - lb) / abs(g):.3%} | "
              f"{r.terms.get('G4', 0.0):.4f} | {cells[0]} | {cells[1]} | {'-' if de is None else f'{de:.2f}'} | "
              f"{wall:.1f} |", flush=True)
    return 0


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:.1%}"


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
