"""Running the benchmark: the list stage once per instance, every method in a spawned child process, the environment record."""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing as mp
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cpscene.bench.files import atomic_write_text, find_instances, instance_name
from cpscene.bench.report import RunRecord, finalise, summary_csv, summary_markdown, write_plots
from cpscene.bench.solu import SoluEntry, default_solu, read_solu, reference_for
from cpscene.errors import InputError
from cpscene.house import House, load_house
from cpscene.log import logger
from cpscene.problem import ListProblem, Problem

#: methods ``cpscene bench`` knows; ``cpsat`` is cpscene.solve, the rest cpscene.baselines.
KNOWN_METHODS = ("cpsat", "anneal", "greedy", "milp", "exhaustive")


@dataclass
class Prepared:
    """One instance after the list stage: the Problem every method solves (``problem`` is
    None when the list stage or the preparation already shows there is no answer)."""

    name: str
    path: Path
    house: House
    list_problem: ListProblem | None
    choice: dict[str, str]
    problem: Problem | None
    list_status: str
    list_time_s: float
    prepare_time_s: float
    explanation: list[str] = field(default_factory=list)


def prepare_instance(
    path: str | Path,
    formulation: Any = None,
    *,
    list_time_limit_s: float = 10.0,
    workers: int = 1,
    seed: int = 0,
) -> Prepared:
    """Load the house, run the CP-SAT list stage once, build the instance-stage Problem with the
    house's own style, and collect the reasons visible before search why it has no answer
    (:func:`cpscene.solve.explain_problem`)."""
    from cpscene import prepare
    from cpscene.errors import InfeasibleError
    from cpscene.models.lists import solve_lists
    from cpscene.solve import explain_problem

    p = Path(path)
    t0 = time.perf_counter()
    house = load_house(p)
    form = prepare.resolve_formulation(formulation)
    lp = prepare.build_list_problem(house, form)
    t1 = time.perf_counter()
    try:
        ls = solve_lists(lp, time_limit=list_time_limit_s, workers=workers, seed=seed)
    except InfeasibleError as exc:
        return Prepared(instance_name(p), p, house, lp, {}, None, "INFEASIBLE", time.perf_counter() - t1,
                        time.perf_counter() - t0, list(exc.reasons) or [str(exc)])
    t2 = time.perf_counter()
    problem = prepare.build_problem(house, ls.choice, form, None, style=house.style, list_problem=lp)
    reasons = explain_problem(problem)
    return Prepared(instance_name(p), p, house, lp, dict(ls.choice), problem, ls.status, t2 - t1,
                    time.perf_counter() - t0, reasons)


def problem_for_scene(house: House, scene: Any, formulation: Any = None) -> Problem:
    """The Problem a stored scene answers (its list ids pick the options; the house's style)."""
    from cpscene.prepare import build_problem_for_scene

    return build_problem_for_scene(house, scene, formulation, style=house.style)


def method_runner(method: str) -> Callable[..., Any]:
    """The baseline ``solve_<method>(problem, *, time_limit_s, seed, on_incumbent)``: from
    ``cpscene.baselines.BASELINES`` when the registry exists, else ``cpscene.baselines.<method>``."""
    import importlib

    try:
        from cpscene import baselines

        registry = getattr(baselines, "BASELINES", None)
        if isinstance(registry, Mapping) and method in registry:
            return registry[method]  # type: ignore[no-any-return]
        module = importlib.import_module(f"cpscene.baselines.{method}")
    except ImportError as exc:
        raise InputError(f"unknown method {method!r} ({exc}); known: {', '.join(KNOWN_METHODS)}", "--methods") from exc
    fn = getattr(module, f"solve_{method}", None)
    if fn is None:
        raise InputError(f"cpscene.baselines.{method} has no solve_{method}", "--methods")
    return fn  # type: ignore[no-any-return]


def _gaps(g: float | None, lb: float | None) -> tuple[float | None, float | None]:
    """(gap_abs, gap_rel) by cpscene.certificate (relative to |G|, as MIPLIB)."""
    from cpscene.certificate import gaps

    if g is None or lb is None or not math.isfinite(g):
        return None, None
    return gaps(g, min(lb, g))


def _run_method(problem: Problem, method: str, time_limit_s: float, seed: int, workers: int) -> dict[str, Any]:
    """Run one method on ``problem``; the trace rows are (elapsed_s, g_exact, bound)."""
    trace: list[tuple[float, float | None, float | None]] = []
    t0 = time.perf_counter()
    if method == "cpsat":
        from cpscene.solve import Incumbent, SolveParams, solve

        def on_inc(inc: Incumbent) -> None:
            trace.append((float(inc.elapsed_s), float(inc.g_exact), inc.certified_lower_bound))

        res = solve(problem, params=SolveParams(mode="instances", time_limit_s=time_limit_s, workers=workers, seed=seed),
                    on_incumbent=on_inc)
        g, lb = res.g_exact, res.certified_lower_bound
        status, explanation, scene = res.status, list(res.explanation), res.scene
        elapsed = float(res.time_s)
    else:
        fn = method_runner(method)

        def on_base(elapsed_s: float, g_exact: float, _scene: Any) -> None:
            trace.append((float(elapsed_s), float(g_exact), None))

        res = fn(problem, time_limit_s=time_limit_s, seed=seed, on_incumbent=on_base)
        g = res.g_exact if res.scene is not None and math.isfinite(res.g_exact) else None
        lb = res.lower_bound
        status, explanation, scene = res.status, [], res.scene
        if res.trace:
            trace = [(float(t), float(v), b) for t, v, b in res.trace]
        elapsed = float(res.time_s)
    feasible = False
    if scene is not None:
        from cpscene.verify import evaluate

        ev = evaluate(problem, scene)
        feasible = ev.feasible
        if g is not None and abs(ev.g - g) > 1e-9:
            explanation.append(f"method reported G {g!r}, the verifier {ev.g!r}")
        g = ev.g
        if not feasible:
            explanation.append("; ".join(f"{v.room_id}: {v.code}" for v in ev.violations[:5]))
            status = "infeasible_answer"
    if g is not None:
        trace.append((elapsed, g, lb))
    return {
        "status": status, "g_exact": g if feasible else None, "certified_lower_bound": lb, "time_s": elapsed,
        "wall_s": time.perf_counter() - t0, "explanation": explanation, "trace": trace,
        "scene": scene.to_json_dict() if scene is not None and feasible else None,
    }


def _peak_rss_mb(fallback: float) -> float:
    """This process's peak RSS: ``VmHWM`` of /proc/self/status (it starts afresh at exec, unlike
    ``ru_maxrss``, which a spawned child inherits from its parent), else ``fallback``."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return fallback


def _child_method(problem_file: str, method: str, time_limit_s: float, seed: int, workers: int, out_file: str) -> None:
    """Child-process entry: load the Problem JSON, run ``method``, write the result JSON with
    the child's own peak RSS."""
    import resource

    try:
        data = json.loads(Path(problem_file).read_text(encoding="utf-8"))
        problem = Problem.from_json_dict(data["problem"])
        out = _run_method(problem, method, time_limit_s, seed, workers)
    except Exception as exc:  # recorded, not raised: one failing run must not stop the bench
        out = {"status": "error", "explanation": [f"{type(exc).__name__}: {exc}"], "trace": []}
    out["peak_rss_mb"] = _peak_rss_mb(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
    atomic_write_text(Path(out_file), json.dumps(out) + "\n")


def _child_prepare(path: str, formulation: str | None, seed: int, workers: int, out_file: str) -> None:
    """The list stage and the Problem, written as JSON (errors are recorded, not raised)."""
    try:
        prep = prepare_instance(path, formulation, workers=workers, seed=seed)
        out: dict[str, Any] = {
            "name": prep.name, "choice": prep.choice, "list_status": prep.list_status,
            "list_time_s": prep.list_time_s, "prepare_time_s": prep.prepare_time_s,
            "explanation": prep.explanation, "rooms": len(prep.house.rooms),
            "problem": prep.problem.to_json_dict() if prep.problem is not None else None,
        }
    except Exception as exc:
        out = {"name": Path(path).stem, "error": f"{type(exc).__name__}: {exc}", "explanation": [], "problem": None}
    atomic_write_text(Path(out_file), json.dumps(out) + "\n")


def _in_child(target: Callable[..., None], args: tuple[Any, ...], timeout_s: float) -> bool:
    """Run ``target(*args)`` in a fresh (spawned) process; False when it had to be killed."""
    ctx = mp.get_context("spawn")
    proc = ctx.Process(target=target, args=args)
    proc.start()
    proc.join(timeout_s)
    if proc.is_alive():
        proc.terminate()
        proc.join(10)
        if proc.is_alive():
            proc.kill()
            proc.join()
        return False
    return proc.exitcode == 0


@dataclass(frozen=True)
class BenchConfig:
    methods: tuple[str, ...]
    time_limit_s: float
    seed: int
    workers: int = 1
    num_procs: int = 1
    formulation: str | None = None
    solu: str | None = None


def environment(config: BenchConfig, argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Machine, cores, versions and the run configuration."""
    import numpy

    import cpscene

    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem_gb = round(int(line.split()[1]) / 1024 / 1024, 1)
    except OSError:
        pass
    try:
        from cpscene.models.cpsat import ortools_version

        ortools = ortools_version()
    except ImportError:
        ortools = "unavailable"
    commit = "unknown"
    try:
        import subprocess

        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=here, capture_output=True, text=True,
                             timeout=10, check=False)
        if out.returncode == 0:
            commit = out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 1
    return {
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": platform.machine(),
        "platform": platform.platform(),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "memory_gb": mem_gb,
        "python": platform.python_version(),
        "ortools": ortools,
        "numpy": numpy.__version__,
        "cpscene": getattr(cpscene, "__version__", "unknown"),
        "commit": commit,
        "command": list(argv) if argv is not None else sys.argv,
        "config": {
            "methods": list(config.methods), "time_limit_s": config.time_limit_s, "seed": config.seed,
            "workers": config.workers, "num_procs": config.num_procs,
            "formulation": config.formulation or "cpscene", "solu": config.solu,
        },
        "peak_rss": "VmHWM (peak resident set) of the spawned child process that ran the method, in MB",
        "gap": "gap = (g_exact - certified_lower_bound) / |g_exact| (cpscene.certificate.GAP_FORMULA)",
    }


def _write_trace(path: Path, trace: Sequence[tuple[float, float | None, float | None]]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["elapsed_s", "g_exact", "bound"])
    for t, g, b in trace:
        w.writerow([f"{t:.4f}", "" if g is None else repr(g), "" if b is None else repr(b)])
    atomic_write_text(path, buf.getvalue())


def bench_instance(
    path: Path, config: BenchConfig, out_dir: Path, solu: Mapping[str, SoluEntry] | None,
    progress: Callable[[str], None] = lambda s: None,
) -> list[RunRecord]:
    """Prepare one instance (list stage and Problem, in this process), then run every method on
    that Problem, each in its own spawned child process."""
    name = instance_name(path)
    family = path.parent.name
    prob_file = out_dir / "problems" / f"{name}.json"
    prob_file.parent.mkdir(parents=True, exist_ok=True)
    _child_prepare(str(path), config.formulation, config.seed, config.workers, str(prob_file))
    prep = json.loads(prob_file.read_text(encoding="utf-8"))
    ref, ref_choice = reference_for(path, solu)
    records: list[RunRecord] = []
    for method in config.methods:
        rec = RunRecord(name, method, "error", family=family, rooms=int(prep.get("rooms", 0)))
        if prep.get("error"):
            rec.explanation = str(prep["error"])
        elif prep.get("problem") is None or prep.get("explanation"):
            rec.status = "infeasible"
            rec.explanation = "; ".join(prep.get("explanation") or [])
        else:
            res_file = out_dir / "runs" / f"{name}__{method}.json"
            res_file.parent.mkdir(parents=True, exist_ok=True)
            res_file.unlink(missing_ok=True)
            finished = _in_child(
                _child_method,
                (str(prob_file), method, config.time_limit_s, config.seed, config.workers, str(res_file)),
                timeout_s=config.time_limit_s * 3 + 120.0,
            )
            if not res_file.exists():
                rec.status = "error" if finished else "killed"
                rec.explanation = "the run process failed" if finished else "killed after 3 x the time limit + 120 s"
            else:
                out = json.loads(res_file.read_text(encoding="utf-8"))
                rec.status = str(out.get("status"))
                rec.g_exact = out.get("g_exact")
                rec.certified_lower_bound = out.get("certified_lower_bound")
                rec.time_s = out.get("time_s")
                rec.peak_rss_mb = out.get("peak_rss_mb")
                rec.explanation = "; ".join(e for e in out.get("explanation", []) if e)
                rec.trace = [tuple(r) for r in out.get("trace", [])]  # type: ignore[misc]
                rec.incumbents = max(0, len(rec.trace) - 1) if rec.trace else 0
                rec.gap_abs, rec.gap_rel = _gaps(rec.g_exact, rec.certified_lower_bound)
                if out.get("scene") is not None:
                    atomic_write_text(out_dir / "solutions" / f"{name}__{method}.scene.json",
                                      json.dumps(out["scene"], indent=1, sort_keys=True) + "\n")
            _write_trace(out_dir / "runs" / f"{name}__{method}.csv", rec.trace)
        if ref is not None and ref.kind in ("opt", "best") and ref_choice == prep.get("choice"):
            rec.best_known = ref.value
        progress(f"{name} {method}: {rec.status}" + (f" G={rec.g_exact:.6g}" if rec.g_exact is not None else "")
                 + (f" ({rec.time_s:.1f} s)" if rec.time_s is not None else "")
                 + (f" - {rec.explanation[:160]}" if rec.explanation and rec.g_exact is None else ""))
        records.append(rec)
    return records


def run_bench(
    paths: Sequence[str | Path],
    config: BenchConfig,
    out_dir: str | Path,
    *,
    progress: Callable[[str], None] | None = None,
    argv: Sequence[str] | None = None,
) -> list[RunRecord]:
    """The whole benchmark; returns the records and writes ``out_dir`` (docs/benchmarks.md)."""
    from concurrent.futures import ThreadPoolExecutor

    for m in config.methods:
        if m != "cpsat":
            method_runner(m)  # fail early on an unknown method
    files = find_instances(paths)
    names = [instance_name(f) for f in files]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InputError(f"instance names must be unique, repeated: {', '.join(sorted(dup))}")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder: {exc.strerror or exc}", str(out)) from exc
    solu_path = Path(config.solu) if config.solu else default_solu(files)
    solu = read_solu(solu_path) if solu_path is not None and solu_path.exists() else None
    config = BenchConfig(**{**config.__dict__, "solu": str(solu_path) if solu_path else None})
    env = environment(config, argv)
    atomic_write_text(out / "environment.json", json.dumps(env, indent=1) + "\n")
    total = len(files)
    done = [0]
    say = progress or (lambda s: None)
    t0 = time.perf_counter()

    def one(path: Path) -> list[RunRecord]:
        recs = bench_instance(path, config, out, solu, progress=lambda s: say(f"[{done[0]}/{total} done, "
                                                                              f"{time.perf_counter() - t0:.0f} s] {s}"))
        done[0] += 1
        return recs

    with ThreadPoolExecutor(max_workers=max(1, config.num_procs)) as pool:
        results = list(pool.map(one, files))
    records = [r for rs in results for r in rs]
    finalise(records)
    atomic_write_text(out / "summary.csv", summary_csv(records))
    atomic_write_text(out / "summary.md", summary_markdown(records, env))
    try:
        write_plots(records, out / "plots")
    except Exception as exc:  # plots are a convenience; the tables are the record
        logger.warning("plots not written: %s", exc)
    logger.info("bench: %d runs in %.1f s -> %s", len(records), time.perf_counter() - t0, out)
    return records
