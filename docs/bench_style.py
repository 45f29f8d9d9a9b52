"""Palette fidelity of solved scenes under several formulations (docs/style.md, "Room palette").

For every house and formulation: solve (sequential mode, ``--time-limit`` s, 2 workers), then
measure the answer with the palette metrics of issue #12's scene evaluation:

- ``de00``: the footprint-area-weighted mean CIEDE2000 from each object's surface colours to the
  nearest target colour of its room (per object the mean over its part classes' finish colours;
  weight theta * width * depth; pooled over the house's rooms);
- ``off``: the share of that footprint area farther than 25 from every target colour;
- ``cover``: target coverage, the mean over the rooms' target colours of the CIEDE2000 to the
  nearest used colour of the room (lower is better);
- ``G``, ``gap``: the exact G under the formulation solved and its certified gap (G - LB) / G.

The metrics read only the scene, the prepared problem's instances, finish colours and target
palettes; they do not use G. Usage (from the repository root)::

    python docs/bench_style.py -f cpscene -f no-fidelity -t 10 instances/s/*.json instances/m/*.json

A formulation name ``no-fidelity`` is the default with ``g3.fidelity = 0`` (the G3 before the
room palette: coverage of the target by the set of used colours only).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

OFF_PALETTE = 25.0


def palette_metrics(problem: Any, scene: Any) -> dict[str, float]:
    """(de00, off, cover) of ``scene`` on ``problem`` (see the module docstring)."""
    from cpscene.style import ciede2000

    num = den = off = 0.0
    cover: list[float] = []
    for room in problem.rooms:
        rs = scene.room(room.room_id)
        colour_of = {f.name: f.colour for fs in room.finishes.values() for f in fs}
        inst_of = {i.id: i for s in room.categories for i in s.instances}
        targets = [t.lab for t in room.target_palette]
        used = set()
        for p in rs.placements if rs is not None else ():
            if p.theta <= 0 or p.instance_id is None:
                continue
            inst = inst_of[p.instance_id]
            des = []
            for name in p.finishes.values():
                used.add(name)
                des.append(min(ciede2000(colour_of[name].lab, t) for t in targets))
            if not des:
                continue
            w = p.theta * inst.width * inst.depth
            de = sum(des) / len(des)
            num += w * de
            den += w
            off += w if de > OFF_PALETTE else 0.0
        for t in targets:
            cover.append(min((ciede2000(t, colour_of[u].lab) for u in used), default=100.0))
    return {"de00": num / den if den else 0.0, "off": off / den if den else 0.0,
            "cover": statistics.fmean(cover) if cover else 0.0}


def formulation(name: str) -> Any:
    from cpscene.formulation import load_formulation

    if name == "no-fidelity":
        return load_formulation("cpscene").replace(**{"g3.fidelity": 0.0, "name": "no-fidelity"})
    return load_formulation(name)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("houses", nargs="+")
    ap.add_argument("-f", "--formulation", action="append", default=None)
    ap.add_argument("-t", "--time-limit", type=float, default=10.0)
    ap.add_argument("-w", "--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from cpscene.house import load_house
    from cpscene.solve import SolveParams, solve

    forms = args.formulation or ["no-fidelity", "cpscene"]
    totals: dict[str, list[dict[str, float]]] = {f: [] for f in forms}
    print("| house | formulation | status | G | gap | de00 | off | cover | time s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path in args.houses:
        house = load_house(path)
        for name in forms:
            t0 = time.perf_counter()
            res = solve(house, formulation=formulation(name),
                        params=SolveParams(time_limit_s=args.time_limit, workers=args.workers))
            wall = time.perf_counter() - t0
            if res.scene is None or res.problem is None:
                print(f"| {Path(path).stem} | {name} | {res.status} | - | - | - | - | - | {wall:.1f} |")
                continue
            m = palette_metrics(res.problem, res.scene)
            g, lb = res.g_exact or 0.0, res.certified_lower_bound or 0.0
            gap = (g - lb) / abs(g) if g else 0.0
            totals[name].append(m)
            print(f"| {Path(path).stem} | {name} | {res.status} | {g:.5f} | {gap:.3%} | {m['de00']:.2f} | "
                  f"{m['off']:.1%} | {m['cover']:.2f} | {wall:.1f} |", flush=True)
    print()
    print("| formulation | houses | mean de00 | mean off | mean cover |")
    print("|---|---|---|---|---|")
    for name, ms in totals.items():
        if ms:
            print(f"| {name} | {len(ms)} | {statistics.fmean(m['de00'] for m in ms):.2f} | "
                  f"{statistics.fmean(m['off'] for m in ms):.1%} | {statistics.fmean(m['cover'] for m in ms):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
