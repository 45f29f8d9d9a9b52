"""Certified gaps of whole houses under one formulation (docs/style.md, "Coherence").

Per house: ``cpscene.solve`` in sequential mode with ``--time-limit`` seconds and 2 workers, then one
table row: status, exact G, certified lower bound, ``gap_abs / G``, G4 at the answer and three
``cpscene evaluate`` metrics of the answer (``cpscene.evaluate``: the same-family and same-finish
shares of same-category pairs across rooms, with the number of such pairs, and the area-weighted
CIEDE2000 to the nearest target colour). A last line pools the cross-room pairs of all the houses
and counts the houses within 1 % of G. ``--set KEY=VALUE`` (repeatable, before the formulation)
changes one dotted formulation key, for example ``--set coherence.weight=0.01``. Usage (from the
repository root)::

    python docs/bench_gaps.py coherence 60 instances/s/*.json instances/m/*.json
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any


def main(argv: list[str]) -> int:
    from cpscene.evaluate import evaluate_scene
    from cpscene.house import load_house
    from cpscene.prepare import resolve_formulation
    from cpscene.solve import SolveParams, solve

    changes: dict[str, Any] = {}
    while argv and argv[0] == "--set":
        key, _, value = argv[1].partition("=")
        changes[key] = _value(value)
        argv = argv[2:]
    name, tl, houses = argv[0], float(argv[1]), argv[2:]
    form = resolve_formulation(name)
    if changes:
        form = form.replace(**changes)
        name += "".join(f" {k}={v}" for k, v in changes.items())
    print(f"load average at the start: {os.getloadavg()[0]:.2f}")
    print("| house | formulation | status | G | LB | gap_abs / G | G4 | same family across rooms (pairs) "
          "| same finish across rooms | palette dE00 | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    same = pairs = within = 0
    for h in houses:
        t0 = time.perf_counter()
        house = load_house(h)
        r = solve(house, formulation=form, params=SolveParams(time_limit_s=tl, workers=2))
        stem, wall = Path(h).stem, time.perf_counter() - t0
        g, lb = r.g_exact, r.certified_lower_bound
        if g is None or lb is None:
            print(f"| {stem} | {name} | {r.status} | - | - | - | - | - | - | - | {wall:.1f} |", flush=True)
            continue
        q = evaluate_scene(r.scene, house)["total"] if r.scene is not None else {}
        n = int(q.get("cross_room_pairs") or 0)
        share = q.get("cross_room_same_family_share")
        pairs += n
        same += round((share or 0.0) * n)
        gap = (g - lb) / abs(g)
        within += gap <= 0.01
        fam = f"{_pct(share)} ({n})" if n else "-"
        de = q.get("palette_de00_mean")
        print(f"| {stem} | {name} | {r.status} | {g:.6f} | {lb:.6f} | {gap:.3%} | "
              f"{r.terms.get('G4', 0.0):.4f} | {fam} | {_pct(q.get('cross_room_same_finish_share'))} | "
              f"{'-' if de is None else f'{de:.2f}'} | {wall:.1f} |", flush=True)
    print(f"\npooled same family across rooms: {same} / {pairs} = {_pct(same / pairs if pairs else None)}; "
          f"within 1 % of G: {within} of {len(houses)}; load average at the end: {os.getloadavg()[0]:.2f}")
    return 0


def _value(text: str) -> Any:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:.1%}"


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
