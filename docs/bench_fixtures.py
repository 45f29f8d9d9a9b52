"""Benchmark (not a test) of the fixtures in the arrangement (docs/arrangement.md, "Fixtures"): for every
kitchen and bathroom of the given houses, the instance stage's answer arranged twice side by side, with
its fixtures and without them (the fixture rule switched off for the second run only), with the layout
status, the time and the verifier's layout violations of each.

    python docs/bench_fixtures.py instances/examples/*.json instances/thor/*.json --out fixtures.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from contextlib import nullcontext
from unittest import mock

from cpscene.layout.check import check_room
from cpscene.layout.fixtures import fixtures_for
from cpscene.layout.params import LayoutParams
from cpscene.solve import SolveParams, solve
from cpscene.solve.arrange import arrange_room


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("houses", nargs="+")
    ap.add_argument("--time-limit", type=float, default=10.0, help="instance-stage time limit (s)")
    ap.add_argument("--layout-time", type=float, default=2.0, help="layout time limit per solve (s)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--style", default="sample:coffee")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    lp = LayoutParams(time_limit_s=args.layout_time)
    rows = []
    for path in args.houses:
        res = solve(path, style=args.style, params=SolveParams(time_limit_s=args.time_limit, workers=args.workers,
                                                              layout=LayoutParams(enabled=False)))
        if res.scene is None or res.problem is None:
            print(f"{path}: no answer ({res.status})")
            continue
        for room in res.problem.rooms:
            if not fixtures_for(room):
                continue
            rs = res.scene.room(room.room_id)
            if rs is None:
                continue
            row: dict[str, object] = {"house": path, "room": room.room_id, "labels": list(room.labels),
                                      "area": round(room.area, 2),
                                      "fixtures": [f"{f.name}:{f.instance_id}" for f in fixtures_for(room)],
                                      "copies": sum(p.theta for p in rs.placements if p.instance_id)}
            for name, off in (("with", False), ("without", True)):
                with mock.patch("cpscene.layout.fixtures.fixtures_for", return_value=()) if off else nullcontext():
                    t0 = time.perf_counter()
                    a = arrange_room(room, rs, lp, workers=args.workers)
                    dt = time.perf_counter() - t0
                    bad = check_room(room, dataclasses.replace(rs, poses=a.poses)) if a.poses else []
                row[name] = {"status": a.status, "reason": a.reason, "time_s": round(dt, 2), "violations": len(bad),
                             "core": [list(map(str, c)) for c in a.core]}
            rows.append(row)
            w, wo = row["with"], row["without"]  # type: ignore[index]
            print(f"{path} {room.room_id} ({row['area']} m2, {row['copies']} copies): with fixtures "
                  f"{w['status']} {w['time_s']} s, without {wo['status']} {wo['time_s']} s"  # type: ignore[index]
                  + (f"  [{w['reason']}]" if w["status"] != "solved" else ""), flush=True)  # type: ignore[index]
    print()
    print("| arranged with fixtures | without fixtures | rooms |")
    print("|---|---|---|")
    pairs: dict[tuple[str, str], int] = {}
    for r in rows:
        key = (r["with"]["status"], r["without"]["status"])  # type: ignore[index]
        pairs[key] = pairs.get(key, 0) + 1
    for (a, b), n in sorted(pairs.items()):
        print(f"| {a} | {b} | {n} |")
    both = [r for r in rows if r["with"]["status"] == r["without"]["status"] == "solved"]  # type: ignore[index]
    if both:
        ratio = [r["with"]["time_s"] / max(r["without"]["time_s"], 1e-3) for r in both]  # type: ignore[index]
        print(f"\nrooms solved both ways: {len(both)}; layout time with / without fixtures: median ratio "
              f"{statistics.median(ratio):.2f}, max {max(ratio):.2f}")
    print(f"layout violations with fixtures: {sum(r['with']['violations'] for r in rows)}")  # type: ignore[index]
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
