"""Side-by-side run of the arrangement stage's warm start and polish time (docs/arrangement.md,
"Benchmark"): the same instance-stage answers of a few houses, each room laid out with every
configuration (10 s per room, 2 workers), and the exact relation cost of each layout.

Run from the repository root: ``python docs/bench_polish.py``. Prints one line per room and
configuration, then per configuration the rooms solved, the median time and the mean relation
cost on the rooms every configuration arranged.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time

HOUSES = ("instances/thor/thor03.json", "instances/thor/thor05.json", "instances/examples/two-bedroom.json")


def main() -> int:
    from cpscene.errors import InputError
    from cpscene.layout.check import relation_cost
    from cpscene.layout.params import LayoutParams
    from cpscene.solve import SolveParams, solve
    from cpscene.solve.arrange import arrange_room

    rooms = []
    for h in HOUSES:
        try:
            res = solve(h, params=SolveParams(time_limit_s=6, workers=2))
        except InputError:  # a house without a style reference: the solve command's default sample
            res = solve(h, style="sample:coffee", params=SolveParams(time_limit_s=6, workers=2))
        assert res.problem is not None and res.scene is not None
        rooms += [(res.problem.room(r.room_id), r) for r in res.scene.rooms]
    cfgs = {"warm+polish1": LayoutParams(polish_s=1.0), "nowarm+polish1": LayoutParams(warm_s=0.0, polish_s=1.0),
            "nowarm+polish2": LayoutParams(warm_s=0.0, polish_s=2.0)}
    out: dict[str, list[tuple[str, float, float | None]]] = {k: [] for k in cfgs}
    for room, rs in rooms:
        for k, lp in cfgs.items():
            t = time.perf_counter()
            a = arrange_room(room, rs, lp, workers=2, budget_s=10)
            dt = time.perf_counter() - t
            c = relation_cost(room, dataclasses.replace(rs, poses=a.poses)) if a.poses else None
            out[k].append((a.status, dt, c))
            print(room.room_id, k, a.status, round(dt, 2), None if c is None else round(c, 3), flush=True)
    both = [i for i in range(len(rooms)) if all(out[q][i][2] is not None for q in cfgs)]
    for k, v in out.items():
        print(k, "solved", sum(s == "solved" for s, _, _ in v), "of", len(v), "median time",
              round(statistics.median(t for _, t, _ in v), 2), "mean relation cost", round(statistics.mean(
                  v[i][2] or 0.0 for i in both), 3), "on", len(both), "rooms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
