"""``cpscene bench INSTANCES... --seed K [--methods cpsat,anneal,greedy,milp] [--time-limit S]
[--workers N] [--num-procs P] -o DIR [--formulation F] [--solu FILE]``.

Runs the list stage once per instance, then every method on the same Problem, each run in its
own child process (peak RSS recorded). Writes ``DIR/summary.csv``, ``DIR/summary.md``,
``DIR/runs/<instance>__<method>.csv`` (incumbent exact G and bound over time),
``DIR/plots/*.png`` and ``DIR/environment.json``. Protocol: docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from cpscene.errors import InputError
from cpscene.limits import check_seed


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "bench",
        help="benchmark CP-SAT and the baselines on house instances",
        description="Benchmark methods on house instances (files or folders); see docs/benchmarks.md.",
    )
    p.add_argument("instances", nargs="+", metavar="INSTANCES", help="house JSON files or folders of them")
    p.add_argument("--methods", default="cpsat,anneal,greedy,milp",
                   help="comma-separated methods: cpsat, anneal, greedy, milp, exhaustive (default: %(default)s)")
    p.add_argument("--time-limit", type=float, default=10.0, help="seconds per run (default: %(default)s)")
    p.add_argument("--seed", type=int, required=True, help="random seed of every method (required)")
    p.add_argument("--workers", type=int, default=1, help="CP-SAT workers per run (default: %(default)s)")
    p.add_argument("--num-procs", type=int, default=1, help="instances run in parallel (default: %(default)s)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.add_argument("--formulation", "-f", default=None, help="formulation name or .toml (default: cpscene)")
    p.add_argument("--solu", default=None,
                   help="reference values (default: the cpscene.solu found above the instances, if any)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cpscene.bench import KNOWN_METHODS, BenchConfig, run_bench

    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    if not methods:
        raise InputError("no method given", "--methods")
    for m in methods:
        if m not in KNOWN_METHODS:
            raise InputError(f"unknown method {m!r}; known: {', '.join(KNOWN_METHODS)}", "--methods")
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise InputError(f"the time limit must be a positive number of seconds, got {args.time_limit:g}",
                         "--time-limit")
    if args.workers < 1:
        raise InputError(f"must be at least 1, got {args.workers}", "--workers")
    if args.num_procs < 1:
        raise InputError(f"must be at least 1, got {args.num_procs}", "--num-procs")
    check_seed(args.seed, "--seed")
    config = BenchConfig(methods=methods, time_limit_s=float(args.time_limit), seed=int(args.seed),
                         workers=int(args.workers), num_procs=int(args.num_procs), formulation=args.formulation,
                         solu=args.solu)

    def progress(line: str) -> None:
        if getattr(args, "verbosity", 0) >= 0:  # -q: no progress lines
            print(line, file=sys.stderr, flush=True)

    records = run_bench(args.instances, config, args.output, progress=progress, argv=sys.argv)
    errors = [r for r in records if r.status in ("error", "killed")]
    print(f"{len(records)} runs; summary: {args.output}/summary.md" + (f"; {len(errors)} failed" if errors else ""))
    return 1 if errors else 0
