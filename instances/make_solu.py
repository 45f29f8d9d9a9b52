"""Compute the reference values of the suite: ``instances/cpscene.solu`` and ``instances/solutions/``.

Run from the repository root::

    python instances/make_solu.py [--time-limit S] [--workers N] [--only NAME ...] [--family F ...]
    python instances/make_solu.py --merge-bench DIR [DIR ...]   # fold in cpscene bench answers
    python instances/make_solu.py --reclassify                # re-apply the =opt= rule, no solving

Per instance: the house's CP-SAT list stage (10 s, seed 0), the Problem with the house's style and
the ``cpscene`` formulation, then CP-SAT on the instance stage (``cpscene.solve.solve`` in mode
``instances``, seed 0, 1 worker by default) for the family's time limit (``--time-limit`` scales:
S, tight, infeasible 15 s; M and multilabel 20 s; L 45 s; XL 60 s at the default 1.0; a number
overrides all), then the baselines named by ``--also`` (default: greedy, and anneal for a third
of the limit); the best verified answer is kept and its method recorded in ``solutions/index.json``. The answer is re-checked by the verifier on the Problem rebuilt from the house and
the stored scene (``cpscene.prepare.build_problem_for_scene``). Existing values are kept when
they are better (lower G, higher bound) for the same list choice, so reruns only improve them.

Output: ``=opt= NAME G`` (proven: the relative gap (G - best certified bound) / |G| is at most 1e-4, ``cpscene.certificate``), ``=best= NAME G`` (best known),
``=bestdual= NAME LB`` (best certified lower bound), ``=inf= NAME`` (no answer: the reasons are
in ``solutions/index.json``), ``=unkn= NAME`` (no answer found in time);
``solutions/NAME.scene.json`` holds the scene of every =opt=/=best= value.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from cpscene.bench import (
    SoluEntry,
    atomic_write_text,
    find_instances,
    method_runner,
    prepare_instance,
    problem_for_scene,
    read_solu,
    write_solu,
)
from cpscene.certificate import DEFAULT_TOLERANCE, gaps, is_proven
from cpscene.house import load_house
from cpscene.scene import Scene
from cpscene.verify import evaluate

HERE = Path(__file__).resolve().parent
FAMILY_ORDER = ("s", "tight", "infeasible", "m", "multilabel", "l", "xl")
#: =opt= when the relative gap (G - best certified bound) / |G| is at most this (cpscene.certificate).
OPT_TOLERANCE = DEFAULT_TOLERANCE
BASE_LIMITS = {"s": 15.0, "tight": 15.0, "infeasible": 15.0, "m": 20.0, "multilabel": 20.0, "l": 45.0, "xl": 60.0}


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def verified_g(house_path: Path, scene: Scene) -> tuple[float, bool, list[str]]:
    house = load_house(house_path)
    ev = evaluate(problem_for_scene(house, scene), scene)
    return ev.g, ev.feasible, [f"{v.room_id}: {v.code}: {v.message}" for v in ev.violations]


def main(argv: list[str] | None = None) -> int:
    from cpscene.solve import SolveParams, solve

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--time-limit", type=float, default=None,
                    help="seconds per instance for every family (default: the family limits above)")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply the family limits (default 1.0)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", default=None, help="instance names to (re)compute")
    ap.add_argument("--family", action="append", default=None, help="families to (re)compute")
    ap.add_argument("--root", default=str(HERE), help="suite root (default: instances/)")
    ap.add_argument("--also", default="greedy,anneal", help="baselines also run (a third of the limit each); "
                    "the best answer and the best bound are kept")
    ap.add_argument("--reclassify", action="store_true",
                    help="only re-apply the =opt= rule to the stored values and bounds (no solving)")
    ap.add_argument("--merge-bench", nargs="+", type=Path, default=None, metavar="DIR",
                    help="only fold the verified answers and bounds of these cpscene bench folders in")
    args = ap.parse_args(argv)

    root = Path(args.root)
    solu_path = root / "cpscene.solu"
    sol_dir = root / "solutions"
    index_path = sol_dir / "index.json"
    entries: dict[str, SoluEntry] = read_solu(solu_path) if solu_path.exists() else {}
    index: dict[str, Any] = json.loads(index_path.read_text()) if index_path.exists() else {}
    if args.reclassify:
        for e in entries.values():
            if e.kind in ("opt", "best") and e.value is not None:
                e.kind = "opt" if is_proven(gaps(e.value, e.bestdual)[1], OPT_TOLERANCE) else "best"
        write_solu(solu_path, entries, _header())
        return 0
    if args.merge_bench:
        n = merge_bench(root, args.merge_bench, entries, index)
        write_solu(solu_path, entries, _header())
        atomic_write_text(index_path, json.dumps(index, indent=1, sort_keys=True) + "\n")
        print(f"{n} values or bounds improved", file=sys.stderr)
        return 0
    families = [f for f in FAMILY_ORDER if (root / f).is_dir() and (not args.family or f in args.family)]
    for fam in families:
        for path in find_instances([root / fam]):
            name = path.stem
            if args.only is not None and name not in args.only:
                continue
            limit = args.time_limit if args.time_limit is not None else BASE_LIMITS[fam] * args.scale
            t0 = time.perf_counter()
            prep = prepare_instance(path, None, list_time_limit_s=10.0, workers=args.workers, seed=args.seed)
            old = index.get(name, {})
            same_lists = old.get("choice") == prep.choice
            meta: dict[str, Any] = {
                "family": fam, "file": f"{fam}/{path.name}", "choice": prep.choice, "list_status": prep.list_status,
                "time_limit_s": limit, "workers": args.workers, "seed": args.seed, "method": "cpsat",
                "formulation": "cpscene", "date": dt.date.today().isoformat(), "commit": _commit(),
            }
            if prep.problem is None or prep.explanation:
                entries[name] = SoluEntry(name, "inf")
                meta.update(status="infeasible", explanation=prep.explanation)
                index[name] = meta
                print(f"{name}: infeasible ({'; '.join(prep.explanation)})", file=sys.stderr)
            else:
                res = solve(prep.problem, params=SolveParams(mode="instances", time_limit_s=limit,
                                                             workers=args.workers, seed=args.seed))
                method = "cpsat"
                for alt in [m for m in args.also.split(",") if m]:
                    b = method_runner(alt)(prep.problem, time_limit_s=max(1.0, limit / 3), seed=args.seed)
                    if b.lower_bound is not None and math.isfinite(b.lower_bound) and (
                            res.certified_lower_bound is None or b.lower_bound > res.certified_lower_bound):
                        res = dataclasses.replace(res, certified_lower_bound=b.lower_bound)
                    if b.scene is not None and b.feasible and (res.g_exact is None or b.g_exact < res.g_exact - 1e-12):
                        res = dataclasses.replace(res, scene=b.scene, g_exact=b.g_exact,
                                                  status="proven_optimal" if b.status == "optimal" else "feasible")
                        method = alt
                new_entry: SoluEntry
                if res.status == "infeasible":
                    entries[name] = SoluEntry(name, "inf")
                    meta.update(status="infeasible", explanation=list(res.explanation))
                    index[name] = meta
                    print(f"{name}: infeasible (CP-SAT: {'; '.join(res.explanation)})", file=sys.stderr)
                elif res.scene is None or res.g_exact is None:
                    if not (same_lists and name in entries and entries[name].kind in ("opt", "best")):
                        entries[name] = SoluEntry(name, "unkn")
                        meta.update(status="unknown", explanation=list(res.explanation))
                        index[name] = meta
                else:
                    g, ok, vio = verified_g(path, res.scene)
                    if not ok or abs(g - res.g_exact) > 1e-9:
                        raise SystemExit(f"{name}: the verifier disagrees with the solver (G {g} vs {res.g_exact}; {vio})")
                    lb = res.certified_lower_bound
                    prev = entries.get(name)
                    keep_old = (same_lists and prev is not None and prev.kind in ("opt", "best")
                                and prev.value is not None and prev.value <= g)
                    if keep_old:
                        assert prev is not None and prev.value is not None
                        g_best = prev.value
                        meta.update({k: old[k] for k in ("time_limit_s", "status", "g_exact", "date", "commit") if k in old})
                    else:
                        g_best = g
                        atomic_write_text(sol_dir / f"{name}.scene.json",
                                          json.dumps(res.scene.to_json_dict(), indent=1, sort_keys=True) + "\n")
                        meta.update(status=res.status, g_exact=g, method=method)
                    if same_lists and prev is not None and prev.bestdual is not None:
                        lb = prev.bestdual if lb is None else max(lb, prev.bestdual)
                    if lb is not None:
                        lb = min(lb, g_best)
                    proven = is_proven(gaps(g_best, lb)[1], OPT_TOLERANCE)
                    new_entry = SoluEntry(name, "opt" if proven else "best", g_best, lb)
                    entries[name] = new_entry
                    meta.update(certified_lower_bound=lb, run={"status": res.status, "g_exact": g,
                                "certified_lower_bound": res.certified_lower_bound, "time_s": res.time_s})
                    index[name] = meta
                    print(f"{name}: {new_entry.kind} G={g_best:.6f} LB={lb if lb is None else round(lb, 6)} "
                          f"(run {res.status}, {res.time_s:.1f} s)", file=sys.stderr)
            meta["wall_s"] = round(time.perf_counter() - t0, 1)
            write_solu(solu_path, entries, _header())
            atomic_write_text(index_path, json.dumps(index, indent=1, sort_keys=True) + "\n")
    return 0


def merge_bench(root: Path, dirs: list[Path], entries: dict[str, SoluEntry], index: dict[str, Any]) -> int:
    """Fold verified answers and certified bounds of ``cpscene bench`` output folders into the
    reference values (no solving). A run counts only when its Problem came from the same list
    choice as the stored reference; its scene is re-verified on the Problem rebuilt from the house."""
    import csv

    changed = 0
    sol_dir = root / "solutions"
    for d in dirs:
        with (d / "summary.csv").open(encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        for r in rows:
            name, method = r["instance"], r["method"]
            house_path = root / r["family"] / f"{name}.json"
            if name not in entries or not house_path.exists() or entries[name].kind == "inf":
                continue
            prob = d / "problems" / f"{name}.json"
            choice = json.loads(prob.read_text(encoding="utf-8")).get("choice") if prob.exists() else None
            if index.get(name, {}).get("choice") != choice:
                print(f"{name} {method} ({d.name}): other list choice, skipped", file=sys.stderr)
                continue
            e = entries[name]
            meta = index[name]
            scene_file = d / "solutions" / f"{name}__{method}.scene.json"
            if r["g_exact"] and scene_file.exists():
                scene = Scene.from_json_dict(json.loads(scene_file.read_text(encoding="utf-8")))
                g, ok, vio = verified_g(house_path, scene)
                if not ok or abs(g - float(r["g_exact"])) > 1e-9:
                    raise SystemExit(f"{name} {method} ({d.name}): the verifier disagrees (G {g}; {vio})")
                if e.value is None or g < e.value - 1e-12:
                    atomic_write_text(sol_dir / f"{name}.scene.json",
                                      json.dumps(scene.to_json_dict(), indent=1, sort_keys=True) + "\n")
                    e.value = g
                    meta.update(g_exact=g, method=f"{method} (cpscene bench, {meta_of(d)})")
                    changed += 1
            run_file = d / "runs" / f"{name}__{method}.json"  # full precision (the CSV rounds)
            lb = json.loads(run_file.read_text(encoding="utf-8")).get("certified_lower_bound") if run_file.exists() else None
            if lb is not None and math.isfinite(lb) and (e.bestdual is None or lb > e.bestdual):
                if e.value is not None and lb > e.value + 1e-9:
                    print(f"{name} {method} ({d.name}): bound {lb} above the best value {e.value}, skipped",
                          file=sys.stderr)
                    continue
                e.bestdual = lb if e.value is None else min(lb, e.value)
                meta.update(certified_lower_bound=e.bestdual, bound_from=f"{method} (cpscene bench, {meta_of(d)})")
                changed += 1
            if e.value is not None:
                proven = is_proven(gaps(e.value, e.bestdual)[1], OPT_TOLERANCE)
                e.kind = "opt" if proven else "best"
    return changed


def meta_of(d: Path) -> str:
    env = json.loads((d / "environment.json").read_text(encoding="utf-8"))
    cfg = env["config"]
    return f"{cfg['time_limit_s']} s, {cfg['workers']} worker(s), seed {cfg['seed']}, {env['date'][:10]}"


def _header() -> list[str]:
    return [
        "cpscene benchmark suite: reference values (exact G of the verifier, formulation cpscene)",
        "=opt= NAME G: proven optimal; =best= NAME G: best known; =bestdual= NAME LB: best certified lower bound;",
        "=inf= NAME: no answer (reasons in solutions/index.json); =unkn= NAME: no answer known",
        "regenerate: python instances/make_solu.py [--time-limit S]",
        "",
    ]


if __name__ == "__main__":
    sys.exit(main())
