"""Palette fidelity of solved scenes, before and after (docs/style.md, "Room palette").

Every house is solved under each formulation (sequential mode, the same ``--time-limit`` and
workers for all), one after the other in one run, and every answer is measured by
``cpscene.evaluate_scene`` (issue #12's scene evaluation, docs/evaluation.md), which reads only
the scene, the house, the packaged data and the rooms' target palettes, never G:

- ``de00``: ``palette_de00_mean``, the area-weighted mean CIEDE2000 from the objects' surfaces
  (per part class, finish colour) to the nearest target colour of the room, over the house;
- ``off``: ``palette_off_area``, the share of that area farther than 25 from every target colour;
- ``cover``: ``target_coverage_de00_mean``, the mean over the rooms' target colours of the
  CIEDE2000 to the nearest used colour (lower is better);
- ``status``, ``gap``: the solve's status and certified gap (G - LB) / G under its own formulation.

The target palettes passed to the evaluation are the prepared problem's (the same for every
formulation: the per-type palettes of the house image). Usage (from the repository root)::

    python docs/bench_style.py -t 30 -f no-fidelity -f cpscene instances/s/*.json instances/m/m0[1-4].json

``-f`` takes a formulation name or file, optionally with dotted overrides:
``cpscene:g3.distance=hsv,g3.fidelity=2``. ``no-fidelity`` is the G3 before the room palette
(issue #13): the default with ``g3.fidelity = 0`` and ``g3.distance = "hsv"``, coverage of the
target by the set of used colours only, under the HSV distance. The first ``-f`` is the "before" column, the last the "after" column of the
side-by-side table printed at the end.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

METRICS = ("palette_de00_mean", "palette_off_area", "target_coverage_de00_mean")


def formulation(spec: str) -> Any:
    """A formulation from ``NAME[:key=value,...]`` (values parsed as JSON, else kept as strings)."""
    from cpscene.formulation import load_formulation

    name, _, rest = spec.partition(":")
    changes: dict[str, Any] = {}
    if name == "no-fidelity":
        name, changes = "cpscene", {"g3.fidelity": 0.0, "g3.distance": "hsv"}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        try:
            changes[key] = json.loads(value)
        except json.JSONDecodeError:
            changes[key] = value
    form = load_formulation(name)
    return form.replace(**changes, name=spec) if changes else form


def measure(house: Any, res: Any) -> dict[str, float]:
    from cpscene import evaluate_scene

    palettes = {r.room_id: r.target_palette for r in res.problem.rooms}
    total = evaluate_scene(res.scene, house, palettes=palettes)["total"]
    return {k: float(total[k]) if total[k] is not None else float("nan") for k in METRICS}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("houses", nargs="+")
    ap.add_argument("-f", "--formulation", action="append", default=None,
                    help="NAME[:key=value,...]; repeat (first = before, last = after)")
    ap.add_argument("-t", "--time-limit", type=float, default=10.0)
    ap.add_argument("-w", "--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from cpscene.house import load_house
    from cpscene.solve import SolveParams, solve

    specs = args.formulation or ["no-fidelity", "cpscene"]
    forms = {s: formulation(s) for s in specs}
    rows: dict[str, dict[str, dict[str, Any]]] = {}
    print("| house | formulation | status | G | gap | de00 | off | cover | time s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path in args.houses:
        house = load_house(path)
        stem = Path(path).stem
        rows[stem] = {}
        for spec, form in forms.items():
            t0 = time.perf_counter()
            res = solve(house, formulation=form,
                        params=SolveParams(time_limit_s=args.time_limit, workers=args.workers))
            wall = time.perf_counter() - t0
            if res.scene is None or res.problem is None:
                print(f"| {stem} | {spec} | {res.status} | - | - | - | - | - | {wall:.1f} |", flush=True)
                continue
            m = measure(house, res)
            g, lb = res.g_exact or 0.0, res.certified_lower_bound or 0.0
            gap = (g - lb) / abs(g) if g else 0.0
            rows[stem][spec] = {**m, "status": res.status, "gap": gap}
            print(f"| {stem} | {spec} | {res.status} | {g:.5f} | {gap:.2%} | {m['palette_de00_mean']:.2f} | "
                  f"{m['palette_off_area']:.1%} | {m['target_coverage_de00_mean']:.2f} | {wall:.1f} |", flush=True)
    before, after = specs[0], specs[-1]
    both = {h: r for h, r in rows.items() if before in r and after in r}
    print()
    print(f"before: {before}; after: {after}")
    print()
    print("| house | de00 before | de00 after | off before | off after | cover before | cover after "
          "| status after (gap) |")
    print("|---|---|---|---|---|---|---|---|")
    for h, r in both.items():
        b, a = r[before], r[after]
        print(f"| {h} | {b['palette_de00_mean']:.2f} | {a['palette_de00_mean']:.2f} | {b['palette_off_area']:.1%} | "
              f"{a['palette_off_area']:.1%} | {b['target_coverage_de00_mean']:.2f} | "
              f"{a['target_coverage_de00_mean']:.2f} | {a['status']} ({a['gap']:.2%}) |")
    if both:
        mean = {(s, k): statistics.fmean(r[s][k] for r in both.values()) for s in (before, after) for k in METRICS}
        print(f"| **mean** | **{mean[before, METRICS[0]]:.2f}** | **{mean[after, METRICS[0]]:.2f}** | "
              f"**{mean[before, METRICS[1]]:.1%}** | **{mean[after, METRICS[1]]:.1%}** | "
              f"**{mean[before, METRICS[2]]:.2f}** | **{mean[after, METRICS[2]]:.2f}** | |")
        fall = 1 - mean[after, METRICS[0]] / mean[before, METRICS[0]] if mean[before, METRICS[0]] else 0.0
        print()
        print(f"mean de00 falls by {fall:.1%}; mean cover {mean[before, METRICS[2]]:.2f} -> "
              f"{mean[after, METRICS[2]]:.2f} over {len(both)} houses")
    return 0


if __name__ == "__main__":
    sys.exit(main())
