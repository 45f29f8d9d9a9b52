"""Start-up and derived-data cost of CLI commands: warm disk cache vs. no cache, optionally vs.
another source tree (an older checkout), measured side by side in one run.

    python docs/bench_startup.py [--runs 5] [--baseline OTHER_SOURCE_TREE] [--solve]

Every variant runs each command ``--runs`` times, interleaved (variant A, B, C, A, B, C, ...), so
machine load hits them alike; the table gives the median wall time and the ratio to the first
variant. Variants: ``cache`` (this tree, warm disk cache in a temporary folder), ``no-cache``
(this tree, ``CPSCENE_CACHE=off``), ``baseline`` (the other tree on ``PYTHONPATH``). ``--solve``
adds ``cpscene solve`` of the two-bedroom example with ``--deterministic -t 10`` (a fixed amount of
search, so the difference is preparation and start-up).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def commands(work: Path, solve: bool) -> dict[str, list[str]]:
    house = str(HERE / "instances" / "examples" / "two-bedroom.json")
    out = {
        "--version": ["--version"],
        "palette sample:coffee": ["palette", "sample:coffee"],
        "lists two-bedroom": ["lists", house],
        "verify two-bedroom": ["verify", house, str(work / "scene.json"), "--style", "sample:coffee"],
    }
    if solve:
        out["solve two-bedroom (deterministic, -t 10)"] = [
            "solve", house, "-s", "sample:coffee", "--deterministic", "-t", "10", "-o", str(work / "solve-out")]
    return out


def run(tree: Path, argv: list[str], env: dict[str, str]) -> float:
    e = {**os.environ, **env, "PYTHONPATH": str(tree)}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cpscene.cli", *argv], env=e, cwd=tree, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: cpscene {' '.join(argv)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--baseline", type=Path, default=None, help="another cpscene source tree to compare with")
    ap.add_argument("--solve", action="store_true", help="also time a deterministic solve of the demo house")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="cpscene-startup-") as tmp:
        work = Path(tmp)
        cache = {"CPSCENE_CACHE_DIR": str(work / "cache")}
        variants: list[tuple[str, Path, dict[str, str]]] = [
            ("cache", HERE, cache), ("no-cache", HERE, {"CPSCENE_CACHE": "off"})]
        if args.baseline is not None:
            variants.append(("baseline", args.baseline.resolve(), {}))
        # a scene to verify, and a warm cache
        run(HERE, ["solve", str(HERE / "instances/examples/two-bedroom.json"), "-s", "sample:coffee", "-t", "10",
                   "-o", str(work / "first")], cache)
        (work / "scene.json").write_bytes((work / "first" / "scene.json").read_bytes())
        times: dict[tuple[str, str], list[float]] = {}
        cmds = commands(work, args.solve)
        for _ in range(args.runs):
            for label, argv in cmds.items():
                for name, tree, env in variants:
                    times.setdefault((label, name), []).append(run(tree, argv, env))
        names = [v[0] for v in variants]
        print("| command | " + " | ".join(f"{n} (s)" for n in names) + " | " +
              " | ".join(f"{n} / {names[0]}" for n in names[1:]) + " |")
        print("|---" * (1 + 2 * len(names) - 1) + "|")
        for label in cmds:
            med = [statistics.median(times[(label, n)]) for n in names]
            print(f"| `cpscene {label}` | " + " | ".join(f"{m:.2f}" for m in med) + " | " +
                  " | ".join(f"{m / med[0]:.2f}" for m in med[1:]) + " |")
        print(f"\nmedian of {args.runs} interleaved runs each; Python {sys.version.split()[0]}")


if __name__ == "__main__":
    main()
