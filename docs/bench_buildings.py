"""Building-scale benchmark: ``cpscene solve`` end to end on instances/buildings/*.json.

Run from the repository root::

    python docs/bench_buildings.py [--houses b025 b050 ... | PATH.json ...] [--time-limit S | --per-room S]
        [--jobs 1 2] [--dask] [--workers N] [-o results.csv]

(``--houses instances/s/*.json instances/m/*.json --time-limit 5`` measures the wall-clock
limit's overshoot over the suite: issue 16 allows at most 10 % + 1 s.)

Every run is one ``cpscene solve HOUSE -t T --json`` child process (its wall time includes the
interpreter start, preparation, both stages and writing the outputs; its peak memory is the
child's maximum resident set and its CPU time the child's user + system time, both from
``os.wait4``). The arrangement stage is off (``--no-layout``) unless ``--layout`` is given. Per
run one CSV row: house, rooms, jobs, dask, workers, time limit, wall time, overshoot
(wall - limit), CPU time, the 1-minute load average when the run started (the machine may be
shared: compare ratios of one run), peak RSS (MB), status, G, certified bound, relative gap,
list-stage gap, exit code; a Markdown table and the overshoot summary are printed at the end.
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


def run_one(house: Path, t: float, jobs: int, dask: bool, workers: int, layout: bool = False) -> dict[str, object]:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "cpscene.cli", "solve", str(house), "-t", f"{t:g}", "--json",
               "--workers", str(workers), "--jobs", str(jobs), "-o", str(Path(tmp) / "out")]
        if dask:
            cmd += ["--dask", "local"]
        if not layout:
            cmd += ["--no-layout"]
        load = os.getloadavg()[0]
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
    lists = data.get("lists") or {}
    return {"house": house.stem, "rooms": rooms, "jobs": jobs, "dask": dask, "workers": workers, "time_limit_s": t,
            "wall_s": round(wall, 2), "overshoot_s": round(wall - t, 2),
            "cpu_s": round(usage.ru_utime + usage.ru_stime, 1), "load": round(load, 1),
            "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),
            "status": data.get("status"), "g_exact": data.get("g_exact"),
            "certified_lower_bound": data.get("certified_lower_bound"), "gap_rel": data.get("gap_rel"),
            "list_gap_rel": lists.get("gap_rel"), "exit": proc.returncode}


def allowed_overshoot(t: float) -> float:
    """Issue 16: the whole command within the limit plus 10 % plus 1 s."""
    return 0.1 * t + 1.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--houses", nargs="+", default=["b025", "b050", "b100", "b200", "b500"])
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per run (default: --per-room)")
    ap.add_argument("--per-room", type=float, default=0.6, help="limit = max(60, this x rooms) s (default 0.6)")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1])
    ap.add_argument("--dask", action="store_true", help="also run each house over a Dask LocalCluster of 2 workers")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--layout", action="store_true", help="with the arrangement stage (default --no-layout)")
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
            row = run_one(house, t, jobs, dask, args.workers, args.layout)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
            write_rows_csv(Path(args.output), rows)
    print("| house | rooms | jobs | dask | -t (s) | wall (s) | over (s) | CPU (s) | load | peak RSS (MB) | status "
          "| G | certified gap | list gap |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")

    def pct(v: object) -> str:
        return "" if v is None else f"{100 * float(v):.3f} %"  # type: ignore[arg-type]

    for r in rows:
        g = "" if r["g_exact"] is None else f"{float(r['g_exact']):.6f}"  # type: ignore[arg-type]
        print(f"| {r['house']} | {r['rooms']} | {r['jobs']} | {'yes' if r['dask'] else 'no'} | {r['time_limit_s']:g} | "
              f"{r['wall_s']} | {r['overshoot_s']} | {r['cpu_s']} | {r['load']} | {r['peak_rss_mb']} | {r['status']} | "
              f"{g} | {pct(r['gap_rel'])} | {pct(r['list_gap_rel'])} |")
    over = [r for r in rows if float(r["overshoot_s"]) > allowed_overshoot(float(r["time_limit_s"]))]  # type: ignore[arg-type]
    worst = max(rows, key=lambda r: float(r["overshoot_s"]) - allowed_overshoot(float(r["time_limit_s"])))  # type: ignore[arg-type]
    print(f"\novershoot: largest {worst['overshoot_s']} s ({worst['house']}, -t {worst['time_limit_s']:g}); "
          f"{len(rows) - len(over)} of {len(rows)} runs within 10 % + 1 s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
