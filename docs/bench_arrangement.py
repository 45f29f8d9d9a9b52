"""Benchmark of the arrangement stage (docs/arrangement.md): per house the end-to-end solve time,
per room the layout status, time, relation cost and the verifier's layout violations, and the
random-sampling baseline at equal time on the same answers.

Run from the repository root, for example::

    python docs/bench_arrangement.py instances/examples/*.json instances/thor/*.json --out bench.json

``--time-limit`` is the wall clock of the whole solve (lists, instances and layout; the CLI's
``-t``). ``--baseline`` also runs ``cpscene.baselines.layout_random`` on every room, with the time
the CP-SAT stage spent on it (at least 0.5 s). Prints the summary tables in Markdown, per family
(the houses' directory) and in total; ``--summary bench.json`` prints them again from a saved run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("houses", nargs="*", type=Path)
    ap.add_argument("--time-limit", type=float, default=20.0, help="wall clock of each house's solve (s)")
    ap.add_argument("--layout-time", type=float, default=2.0, help="layout time limit per solve (s)")
    ap.add_argument("--polish", type=float, default=None, help="LayoutParams.polish_s (default: its default)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline", action="store_true")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--style", default="sample:coffee", help="style of a house without one")
    ap.add_argument("--summary", type=Path, help="print the tables of a saved --out file and stop")
    args = ap.parse_args(argv)
    if args.summary:
        saved = json.loads(args.summary.read_text(encoding="utf-8"))
        summary(saved["houses"], saved["rooms"])
        return 0

    from cpscene.baselines.layout_random import random_layout
    from cpscene.errors import InputError
    from cpscene.layout.check import relation_cost
    from cpscene.layout.params import LayoutParams
    from cpscene.solve import SolveParams, solve

    params = SolveParams(time_limit_s=args.time_limit, workers=args.workers,
                         layout=LayoutParams(time_limit_s=args.layout_time, **({} if args.polish is None else
                                                                                {"polish_s": args.polish})))
    houses, rooms = [], []
    for path in args.houses:
        t0 = time.perf_counter()
        try:
            res = solve(path, params=params)
        except InputError as exc:  # a house without a style reference: the solve command's default sample
            if "style" not in str(exc):
                raise
            res = solve(path, style=args.style, params=params)
        wall = time.perf_counter() - t0
        lay = res.layout or {"rooms": {}, "benders_cuts": [], "time_s": 0.0}
        vio: dict[str, int] = {}
        for v in (res.evaluation.violations if res.evaluation else ()):
            if v.code.startswith("layout_"):
                vio[v.code] = vio.get(v.code, 0) + 1
        houses.append({"house": path.stem, "family": path.parent.name, "status": res.status, "time_s": wall, "layout_time_s": lay["time_s"],
                       "rooms": len(lay["rooms"]), "arranged": sum(1 for r in lay["rooms"].values() if r["status"] == "solved"),
                       "benders_cuts": len(lay["benders_cuts"]),
                       "unproven_cuts": sum(1 for c in lay["benders_cuts"] if not c.get("proven", True)),
                       "fixture_steps": len(lay.get("fixture_steps", [])),
                       "violations": vio})
        for rid, r in lay["rooms"].items():
            row = dict(r, house=path.stem, family=path.parent.name, copies=0)
            rs = res.scene.room(rid) if res.scene else None
            room = res.problem.room(rid) if res.problem else None
            if rs is not None:
                row["copies"] = sum(p.theta for p in rs.placements)
            if rs is not None and room is not None and r["status"] in ("solved", "sampled"):
                row["exact_cost"] = relation_cost(room, rs)
            if args.baseline and rs is not None and room is not None:
                b = random_layout(room, dataclasses.replace(rs, poses=()), max(0.5, r["time_s"]), seed=0)
                row["baseline"] = {"valid": b.valid, "complete": b.complete, "attempts": b.attempts, "cost": b.cost,
                                   "time_s": b.time_s}
            rooms.append(row)
        print(f"{path.stem}: {res.status} {wall:.1f} s, arranged {houses[-1]['arranged']}/{houses[-1]['rooms']}, "
              f"cuts {houses[-1]['benders_cuts']}, layout violations {vio or 0}", file=sys.stderr)
        if args.out:  # after every house, so an interrupted run keeps what it measured
            args.out.write_text(json.dumps({"houses": houses, "rooms": rooms, "params": params.to_dict()}, indent=1)
                                + "\n", encoding="utf-8")
    summary(houses, rooms)
    return 0


STATUSES = ("solved", "sampled", "infeasible", "unknown", "unreachable")


def summary(houses: list[dict], rooms: list[dict]) -> None:  # type: ignore[type-arg]
    def q(xs: list[float]) -> str:
        return f"{statistics.median(xs):.2f} / {max(xs):.2f}" if xs else "-"

    def unproven(hs: list[dict]) -> str:  # type: ignore[type-arg]
        if not any("unproven_cuts" in h for h in hs):  # a run from before the unproven cuts
            return ""
        return f" ({sum(h.get('unproven_cuts', 0) for h in hs)} unproven)"

    families = sorted({h.get("family", "") for h in houses})
    print("| family | houses | rooms | " + " | ".join(STATUSES) + " | of which proven for the room | Benders cuts "
          "| fixture steps | layout violations | layout per room, median / max (s) | whole house, median / max (s) |")
    print("|---|---|---|" + "---|" * len(STATUSES) + "---|---|---|---|---|---|")
    for fam in [*families, None] if len(families) > 1 else families:
        hs = [h for h in houses if fam is None or h.get("family", "") == fam]
        rs = [r for r in rooms if fam is None or r.get("family", "") == fam]
        vio = sum(v for h in hs for v in h["violations"].values())
        counts = " | ".join(str(sum(1 for r in rs if r["status"] == k)) for k in STATUSES)
        final = sum(1 for r in rs if r["status"] == "infeasible" and r.get("final"))
        print(f"| {fam if fam is not None else '**all**'} | {len(hs)} | {len(rs)} | {counts} | {final} | "
              f"{sum(h['benders_cuts'] for h in hs)}{unproven(hs)} | {sum(h.get('fixture_steps', 0) for h in hs)} | "
              f"{vio} | {q([r['time_s'] for r in rs])} | "
              f"{q([h['time_s'] for h in hs])} |")
    base = [r for r in rooms if "baseline" in r and r["status"] in ("solved", "sampled")]
    if base:
        print()
        print("| method (same rooms, same time) | rooms with a valid layout | mean relation cost (m) on rooms both "
              "solve |")
        print("|---|---|---|")
        for label, subset in (("CP-SAT layout", [r for r in base if r["status"] == "solved"]),
                              ("the stage (CP-SAT, else sampled)", base)):
            ok = [r for r in subset if r["baseline"]["valid"]]
            both = [r for r in ok if r.get("exact_cost") is not None and r["baseline"]["cost"] is not None]
            print(f"| {label} | {len(subset)}/{len(subset)} | "
                  f"{statistics.mean([r['exact_cost'] for r in both]) if both else 0:.3f} |")
            print(f"| random rectangle sampling, on the same rooms | {len(ok)}/{len(subset)} | "
                  f"{statistics.mean([r['baseline']['cost'] for r in both]) if both else 0:.3f} |")


if __name__ == "__main__":
    sys.exit(main())
