"""List-stage benchmark: ``solve_lists`` alone on houses, this checkout against another one, side by side.

Run from the repository root::

    python docs/bench_lists.py [--houses NAME|PATH ...] [--time-limit S] [--workers N]
        [--before DIR] [-o results.csv]

``--houses`` takes names of ``instances/buildings/`` (``b200``), suite groups (``s``, ``m``,
``multilabel``: every house of ``instances/<group>/``) or paths of house files; the default is the
S, M and multilabel houses and b025..b500. Every run is one child process that builds the house's
list problem (not timed: preparation) and times ``solve_lists(lp, time_limit, workers)`` (the list
stage as ``cpscene solve`` runs it, model building included). The limit is ``--time-limit`` or the
list stage's share of the ``-t`` that ``docs/bench_buildings.py`` (buildings: max(60, 0.6 x rooms) s)
and ``cpscene bench sm`` (10 s) give: ``max(0.1, min(10, t / 4))``. With ``--before DIR`` (a checkout
of another commit, e.g. ``git worktree add --detach ../before main``) each house is run with that code and
then with this one, one after the other, so both see the same machine; a row per house and code
(``code`` = before | after) with the 1-minute load when the run started. A Markdown table at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, sys, time
from cpscene import prepare
from cpscene.house import load_house
from cpscene.models.lists import solve_lists
lp = prepare.build_list_problem(load_house(sys.argv[1]), prepare.resolve_formulation(None))
t0 = time.perf_counter()
s = solve_lists(lp, time_limit=float(sys.argv[2]), workers=int(sys.argv[3]))
wall = time.perf_counter() - t0
import cpscene
print(json.dumps({"code_dir": str(__import__("pathlib").Path(cpscene.__file__).parent.parent), "rooms": len(lp.rooms), "wall_s": wall, "status": s.status, "certified_status": s.certified_status,
                  "H": s.objective, "certified_bound": s.certified_bound, "gap_rel": s.gap_rel,
                  "parts": getattr(s, "parts", 1)}))
"""


def houses(names: list[str]) -> list[Path]:
    out: list[Path] = []
    for name in names:
        if name.endswith(".json"):
            out.append(Path(name))
        elif (ROOT / "instances" / name).is_dir():
            out.extend(sorted((ROOT / "instances" / name).glob("*.json")))
        else:
            out.append(ROOT / "instances" / "buildings" / f"{name}.json")
    return out


def list_time(house: Path) -> float:
    """The list stage's share (``cpscene.solve.api``) of the command limit the benchmarks use."""
    rooms = len(json.loads(house.read_text(encoding="utf-8"))["rooms"])
    t = max(60.0, 0.6 * rooms) if house.parent.name == "buildings" else 10.0
    return max(0.1, min(10.0, t / 4))


def run(code: Path, house: Path, t: float, workers: int) -> dict[str, object]:
    env = dict(os.environ, PYTHONPATH=str(code))
    load = os.getloadavg()[0]
    # run in the code's directory: ``python -c`` puts the working directory first on sys.path
    proc = subprocess.run([sys.executable, "-c", CHILD, str(house.resolve()), f"{t:g}", str(workers)], cwd=code,
                          env=env, capture_output=True, text=True, check=False)
    try:
        row: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        row = {"error": (proc.stderr.strip().splitlines() or ["no output"])[-1]}
    return {"house": house.stem, "time_limit_s": t, "workers": workers, "load": round(load, 1), **row}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--houses", nargs="+", default=["s", "m", "multilabel", "b025", "b050", "b100", "b200", "b500"])
    ap.add_argument("--time-limit", type=float, default=None, help="the list stage's limit (default: its share)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--before", type=Path, default=None, help="a checkout of the code to compare with")
    ap.add_argument("-o", "--output", default="bench_lists.csv")
    args = ap.parse_args(argv)
    codes = ([("before", args.before.resolve())] if args.before else []) + [("after", ROOT)]
    rows = []
    for house in houses(args.houses):
        t = args.time_limit if args.time_limit is not None else list_time(house)
        for name, code in codes:
            row = {"code": name, **run(code, house, t, args.workers)}
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    from cpscene.bench.files import write_rows_csv

    write_rows_csv(Path(args.output), rows)

    def cell(r: dict[str, object] | None) -> str:
        if r is None or "error" in r:
            return f" {'' if r is None else r['error']} | | |"
        gap = float(r["gap_rel"])  # type: ignore[arg-type]
        return f" {float(r['wall_s']):.2f} | {r['status']} ({r['certified_status']}) | {100 * gap:.4f} % |"  # type: ignore[arg-type]

    head = "| house | rooms | limit (s) | load |"
    cols = "".join(f" {n}: wall (s) | {n}: status | {n}: gap of H |" for n, _ in codes)
    print(head + cols)
    print("|---" * (4 + 3 * len(codes)) + "|")
    for house in dict.fromkeys(str(r["house"]) for r in rows):
        mine = {str(r["code"]): r for r in rows if r["house"] == house}
        first = next(iter(mine.values()))
        line = f"| {house} | {first.get('rooms', '')} | {first['time_limit_s']:g} | {first['load']} |"
        print(line + "".join(cell(mine.get(n)) for n, _ in codes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
