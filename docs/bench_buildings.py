"""Building-scale benchmark: ``cpscene solve`` end to end on instances/buildings/*.json.

Run from the repository root::

    python docs/bench_buildings.py [--houses b025 b050 ... | PATH.json ...] [--time-limit S | --per-room S]
        [--jobs 1 2] [--dask] [--workers N] [-o results.csv]

(``--houses instances/s/*.json --time-limit 10`` measures the wall-clock limit's overshoot.)

Every run is one ``cpscene solve HOUSE -t T --json`` child process (its wall time includes the
interpreter start, preparation, both stages and writing the outputs; its peak memory is the
child's maximum resident set from ``os.wait4``). Per run one CSV row: house, rooms, jobs, dask,
workers, time limit, wall time, peak RSS (MB), status, G, certified bound, relative gap,
exit code; a Markdown table is printed at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cpscene.bench.files import write_rows_csv

ROOT = Path(__file__).resolve().parent.parent


def run_one(house: Path, t: float, jobs: int, dask: bool, workers: int) -> dict[str, object]:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "cpscene.cli", "solve", str(house), "-t", f"{t:g}", "--json",
               "--workers", str(workers), "--jobs", str(jobs), "-o", str(Path(tmp) / "out")]
        if dask:
            cmd += ["--dask", "local"]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, cwd=ROOT)
        assert proc.stdout is not None
        out = proc.stdout.read()
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
    try:
        data = json.loads(out)
    except json.JSONDecodeError:
        data = {}
    rooms = len(json.loads(house.read_text(encoding="utf-8"))["rooms"])
    return {"house": house.stem, "rooms": rooms, "jobs": jobs, "dask": dask, "workers": workers, "time_limit_s": t,
            "wall_s": round(wall, 2), "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),
            "status": data.get("status"), "g_exact": data.get("g_exact"),
            "certified_lower_bound": data.get("certified_lower_bound"), "gap_rel": data.get("gap_rel"),
            "exit": proc.returncode}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--houses", nargs="+", default=["b025", "b050", "b100", "b200", "b500"])
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per run (default: --per-room)")
    ap.add_argument("--per-room", type=float, default=0.6, help="limit = max(60, this x rooms) s (default 0.6)")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1])
    ap.add_argument("--dask", action="store_true", help="also run each house over a Dask LocalCluster of 2 workers")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("-o", "--output", default="bench_buildings.csv")
    args = ap.parse_args(argv)
    rows = []
    for name in args.houses:
        # a name of instances/buildings/, or the path of any house file
        house = Path(name) if name.endswith(".json") else ROOT / "instances" / "buildings" / f"{name}.json"
        rooms = len(json.loads(house.read_text(encoding="utf-8"))["rooms"])
        t = args.time_limit if args.time_limit is not None else max(60.0, args.per_room * rooms)
        variants = [(j, False) for j in args.jobs] + ([(2, True)] if args.dask else [])
        for jobs, dask in variants:
            row = run_one(house, t, jobs, dask, args.workers)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
            write_rows_csv(Path(args.output), rows)
    print("| house | rooms | jobs | dask | -t (s) | wall (s) | peak RSS (MB) | status | G | certified gap |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        gap = "" if r["gap_rel"] is None else f"{100 * float(r['gap_rel']):.3f} %"  # type: ignore[arg-type]
        g = "" if r["g_exact"] is None else f"{float(r['g_exact']):.6f}"  # type: ignore[arg-type]
        print(f"| {r['house']} | {r['rooms']} | {r['jobs']} | {'yes' if r['dask'] else 'no'} | {r['time_limit_s']:g} | "
              f"{r['wall_s']} | {r['peak_rss_mb']} | {r['status']} | {g} | {gap} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
