"""Check the AI2-THOR export on every example house and on generated AI2-THOR houses with doors.

Run from the repository root (about 2 s per house on one core)::

    python instances/thor_export_check.py                 # the examples and 20 generated houses
    python instances/thor_export_check.py --count 5 --time-limit 2
    python instances/thor_export_check.py --count 0 --thor    # the examples and instances/thor/ houses

Every solve arranges its rooms with the CP-SAT layout stage (``--no-layout``: the display packing).

Per house: solve (``--time-limit``, 1 worker, any feasible answer), export with
:func:`cpscene.export.ai2thor.check_export` (object count = the scene's copies, every ``assetId`` in
the packaged catalog, :func:`~cpscene.export.ai2thor.validate_ai2thor`: footprints inside their room, no
two floor objects overlapping, children on their parents; the round trip through the AI2-THOR reader
keeps rooms, labels, areas and polygons), then re-solve the read-back house. One line per house; the
exit code is 1 when any house fails.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import thor_houses  # noqa: E402


def main(argv: Sequence[str] | None = None) -> int:
    from cpscene.export.ai2thor import check_export
    from cpscene.house import House, load_house, parse_house
    from cpscene.layout.params import LayoutParams
    from cpscene.solve import SolveParams, solve

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=thor_houses.DEFAULT_COUNT, help="generated houses (default 20)")
    ap.add_argument("--time-limit", type=float, default=1.0, help="seconds per solve (default 1)")
    ap.add_argument("--no-layout", action="store_true",
                    help="export the display packing instead of the CP-SAT arrangement (LayoutParams())")
    ap.add_argument("--thor", action="store_true",
                    help="also the 20 AI2-THOR houses with doors of instances/thor/ (instances/thor/generate.py)")
    args = ap.parse_args(argv)
    layout = None if args.no_layout else LayoutParams()
    params = SolveParams(time_limit_s=args.time_limit, workers=1, rel_gap=1.0, layout=layout)
    houses: list[tuple[str, House]] = [(p.stem, load_house(p)) for p in sorted((HERE / "examples").glob("*.json"))]
    if args.thor:
        houses += [(p.stem, load_house(p)) for p in sorted((HERE / "thor").glob("thor*.json"))]
    for i in range(args.count):
        seed = thor_houses.BASE + i
        houses.append((f"thor-{seed}", parse_house(thor_houses.thor_house(seed))))
    failed = 0
    print(f"{'house':22s} {'rooms':>5s} {'doors':>5s} {'objects':>7s} {'children':>8s}  {'problems':8s} re-solve  time")
    for name, house in houses:
        t0 = time.perf_counter()
        style = house.style or "sample:coffee"
        result = solve(house, style=style, params=params)
        data, problems = check_export(house, result)
        back = parse_house(copy.deepcopy(data))
        again = solve(back, style=style, params=params)
        ok_again = again.scene is not None
        children = sum(len(o.get("children", [])) for o in data["objects"])
        doors = sum(1 for d in data.get("doors", []) if d["room0"] != d["room1"])
        failed += bool(problems) or not ok_again
        print(f"{name:22s} {len(data['rooms']):5d} {doors:5d} {len(data['objects']) + children:7d} {children:8d}  "
              f"{len(problems):8d} {'ok' if ok_again else 'FAILED':8s} {time.perf_counter() - t0:5.1f}")
        for p in problems[:5]:
            print(f"    {p}")
    print(f"{len(houses) - failed} of {len(houses)} houses pass")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
