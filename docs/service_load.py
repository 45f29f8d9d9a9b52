"""Bounded load test of ``cpscene serve`` on loopback (not a unit test).

Starts a server on 127.0.0.1 with a fresh job store, submits N small synthetic jobs at once
(concurrent POSTs), waits until every job is accounted for (bounded by --timeout), and prints
throughput, submit->done latency percentiles (server timestamps: finished_at - created_at),
the accounting by final status and how many jobs ran more than once.

    python docs/service_load.py --jobs 100 --workers 2 --time-limit 5
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

import httpx

from cpscene.synthetic import random_problem


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def ts(text: str) -> float:
    return datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%fZ").timestamp()


def percentile(xs: list[float], q: float) -> float:
    ys = sorted(xs)
    k = max(0, min(len(ys) - 1, int(round(q / 100 * (len(ys) - 1)))))
    return ys[k]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2, help="concurrent solves of the server")
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--rooms", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=600.0, help="give up after this many seconds")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="cpscene-load-"))
    db = tmp / "jobs.sqlite"
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    server = subprocess.Popen(
        [sys.executable, "-m", "cpscene.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
         "--db", str(db), "--workers", str(args.workers), "--max-queue", str(max(100, args.jobs))],
        stdout=subprocess.DEVNULL,
    )
    try:
        t0 = time.monotonic()
        while True:
            try:
                if httpx.get(base + "/v1/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() - t0 > 30 or server.poll() is not None:
                print("server did not start", file=sys.stderr)
                return 1
            time.sleep(0.1)

        bodies = [
            {"problem": random_problem(seed, args.rooms, n_categories=3, n_instances=3,
                                       n_finishes=3).to_json_dict(),
             "limits": {"time_limit_s": args.time_limit, "workers": 1, "seed": 0}}
            for seed in range(args.jobs)
        ]

        def submit(body: dict) -> tuple[int, str]:  # type: ignore[type-arg]
            r = httpx.post(base + "/v1/solves", json=body, timeout=60)
            return r.status_code, r.json().get("id", "")

        t_submit = time.time()
        with ThreadPoolExecutor(max_workers=16) as pool:
            answers = list(pool.map(submit, bodies))
        t_accepted = time.time()
        codes = [c for c, _ in answers]
        ids = {i for c, i in answers if c == 202}
        print(f"submitted {args.jobs} jobs in {t_accepted - t_submit:.2f} s: "
              f"{codes.count(202)} accepted (202), {len(codes) - codes.count(202)} refused")

        deadline = time.monotonic() + args.timeout
        jobs: dict[str, dict] = {}  # type: ignore[type-arg]
        while time.monotonic() < deadline:
            r = httpx.get(base + "/v1/solves", params={"limit": 200}, timeout=30).json()
            jobs = {j["id"]: j for j in r["items"] if j["id"] in ids}
            if len(jobs) == len(ids) and all(
                    j["status"] in ("succeeded", "failed", "cancelled") for j in jobs.values()):
                break
            time.sleep(0.25)
        t_done = time.time()
        by_status: dict[str, int] = {}
        for j in jobs.values():
            by_status[j["status"]] = by_status.get(j["status"], 0) + 1
        missing = len(ids) - len(jobs)
        lat = [ts(j["finished_at"]) - ts(j["created_at"]) for j in jobs.values() if j["finished_at"]]
        run = [ts(j["finished_at"]) - ts(j["started_at"]) for j in jobs.values()
               if j["finished_at"] and j["started_at"]]
        wall = t_done - t_submit
        print(f"accounting: {json.dumps(by_status, sort_keys=True)}, missing {missing}, "
              f"unfinished {len(ids) - len(lat)}")
        print(f"wall {wall:.1f} s, throughput {len(lat) / wall:.2f} jobs/s with {args.workers} worker(s)")
        if lat:
            print(f"submit->done latency s: p50 {percentile(lat, 50):.2f}  p90 {percentile(lat, 90):.2f}  p99 {percentile(lat, 99):.2f}  max {max(lat):.2f}")
            print(f"start->done (one solve incl. worker start-up) s: mean {statistics.mean(run):.2f}  "
                  f"p50 {percentile(run, 50):.2f}  max {max(run):.2f}")
        again = sum(1 for j in jobs.values() if j["attempts"] != 1)
        print(f"jobs run more than once (attempts != 1): {again}")
        gs = [j["progress"]["best_g_exact"] for j in jobs.values() if j["status"] == "succeeded"]
        print(f"succeeded jobs with an incumbent G: {sum(g is not None for g in gs)}/{len(gs)}")
        ok = missing == 0 and again == 0 and len(lat) == len(ids) == args.jobs
        return 0 if ok else 1
    finally:
        if server.poll() is None:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(timeout=15)
            except subprocess.TimeoutExpired:
                server.kill()
        for p in tmp.iterdir():
            p.unlink()
        os.rmdir(tmp)


if __name__ == "__main__":
    sys.exit(main())
