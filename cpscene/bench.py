"""Benchmarking: the instance suite, reference values (``.solu``) and ``cpscene bench``.

- :func:`find_instances` expands files and folders into house JSON files.
- :func:`read_solu` / :func:`write_solu` handle MIPLIB-style reference values
  (``=opt=``, ``=best=``, ``=inf=``, ``=unkn=``, ``=bestdual=``; ``#`` starts a comment).
- :func:`prepare_instance` runs the list stage once (CP-SAT lists) and builds the Problem every
  method then solves.
- :func:`run_bench` runs every (instance, method) pair in a child process and writes the per-run
  traces, the summary CSV / Markdown table, plots and ``environment.json`` (docs/benchmarks.md).

Reference values are exact G from :func:`cpscene.verify.evaluate`, never a surrogate.
"""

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
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.house import House, load_house
from cpscene.io import atomic_path
from cpscene.io import atomic_write_text as io_atomic_write_text
from cpscene.log import logger
from cpscene.problem import ListProblem, Problem

#: methods ``cpscene bench`` knows; ``cpsat`` is cpscene.solve, the rest cpscene.baselines.
KNOWN_METHODS = ("cpsat", "anneal", "greedy", "milp", "exhaustive")
SOLU_TAGS = ("=opt=", "=best=", "=inf=", "=unkn=", "=bestdual=")
SUMMARY_COLUMNS = ("instance", "method", "status", "g_exact", "certified_lower_bound", "gap", "time_s", "peak_rss_mb")


# ------------------------------------------------------------------ files
def atomic_write_text(path: Path, text: str) -> None:
    """:func:`cpscene.io.atomic_write_text`, creating the parent folders first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    io_atomic_write_text(path, text)


def _save_figure(fig: Any, path: Path, dpi: int) -> None:
    """``fig.savefig`` through a temporary file next to ``path`` (atomic, like every output)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)


def find_instances(paths: Iterable[str | Path]) -> list[Path]:
    """House files named by ``paths``: files as given, folders searched recursively for
    ``*.json`` (skipping ``solutions/`` and ``*.scene.json``), sorted, without duplicates."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(
                f for f in p.rglob("*.json")
                if "solutions" not in f.relative_to(p).parts and not f.name.endswith(".scene.json")
            )
            if not found:
                raise InputError("folder holds no house JSON files", str(p))
            out.extend(found)
        elif p.is_file():
            out.append(p)
        else:
            raise InputError("no such instance file or folder", str(p))
    seen: set[Path] = set()
    uniq = []
    for f in out:
        r = f.resolve()
        if r not in seen:
            seen.add(r)
            uniq.append(f)
    return uniq


def instance_name(path: Path) -> str:
    """The instance's name: its file stem (unique across the suite)."""
    return path.stem


# ------------------------------------------------------------------ .solu
@dataclass
class SoluEntry:
    name: str
    #: "opt", "best", "inf" or "unkn".
    kind: str
    value: float | None = None
    bestdual: float | None = None


def parse_solu(text: str, source: str = "solu") -> dict[str, SoluEntry]:
    """Parse MIPLIB-style lines ``=opt= NAME G``, ``=best= NAME G``, ``=inf= NAME``,
    ``=unkn= NAME``, ``=bestdual= NAME LB``; ``#`` starts a comment. Unknown tags, missing or
    non-finite values and contradicting lines are :class:`InputError` with the line number."""
    out: dict[str, SoluEntry] = {}
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        where = f"{source}:{lineno}"
        parts = line.split()
        tag = parts[0]
        if tag not in SOLU_TAGS:
            raise InputError(f"unknown tag {tag!r} (known: {', '.join(SOLU_TAGS)})", where)
        needs_value = tag in ("=opt=", "=best=", "=bestdual=")
        if len(parts) != (3 if needs_value else 2):
            form = f"{tag} NAME VALUE" if needs_value else f"{tag} NAME"
            raise InputError(f"expected '{form}', got {line!r}", where)
        name = parts[1]
        value: float | None = None
        if needs_value:
            try:
                value = float(parts[2])
            except ValueError:
                raise InputError(f"value {parts[2]!r} is not a number", where) from None
            if not math.isfinite(value):
                raise InputError(f"value {parts[2]!r} is not finite", where)
        entry = out.get(name)
        if tag == "=bestdual=":
            if entry is None:
                entry = out[name] = SoluEntry(name, "unkn")
            entry.bestdual = value
            continue
        kind = tag.strip("=")
        if entry is not None and entry.kind != "unkn":
            raise InputError(f"instance {name!r} has two primal lines ({entry.kind} and {kind})", where)
        if entry is None:
            out[name] = SoluEntry(name, kind, value)
        else:
            entry.kind, entry.value = kind, value
    for e in out.values():
        if e.kind == "inf" and e.bestdual is not None:
            raise InputError(f"instance {e.name!r} is infeasible but has a =bestdual= line", source)
    return out


def read_solu(path: str | Path) -> dict[str, SoluEntry]:
    from cpscene.io import read_user_text

    return parse_solu(read_user_text(path, "solu file"), str(Path(path)))


def format_solu(entries: Mapping[str, SoluEntry], header: Sequence[str] = ()) -> str:
    lines = [f"# {h}" if h else "#" for h in header]
    for name in sorted(entries):
        e = entries[name]
        if e.kind in ("opt", "best"):
            lines.append(f"={e.kind}= {name} {e.value!r}")
        else:
            lines.append(f"={e.kind}= {name}")
        if e.bestdual is not None:
            lines.append(f"=bestdual= {name} {e.bestdual!r}")
    return "\n".join(lines) + "\n"


def write_solu(path: str | Path, entries: Mapping[str, SoluEntry], header: Sequence[str] = ()) -> None:
    atomic_write_text(Path(path), format_solu(entries, header))


# ------------------------------------------------------------------ preparation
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


# ------------------------------------------------------------------ methods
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


@dataclass
class RunRecord:
    """One (instance, method) run, as written to ``summary.csv``."""

    instance: str
    method: str
    status: str
    g_exact: float | None = None
    certified_lower_bound: float | None = None
    gap_abs: float | None = None
    gap_rel: float | None = None
    time_s: float | None = None
    peak_rss_mb: float | None = None
    incumbents: int = 0
    family: str = ""
    rooms: int = 0
    best_known: float | None = None
    ratio_to_best: float | None = None
    time_to_best_s: float | None = None
    explanation: str = ""
    trace: list[tuple[float, float | None, float | None]] = field(default_factory=list)

    @property
    def gap(self) -> float | None:
        return self.gap_rel


def _gaps(g: float | None, lb: float | None) -> tuple[float | None, float | None]:
    if g is None or lb is None or not math.isfinite(g):
        return None, None
    gap = max(0.0, g - lb)
    return gap, gap / max(1.0, abs(g))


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


# ------------------------------------------------------------------ reference values
def reference_for(path: Path, solu: Mapping[str, SoluEntry] | None) -> tuple[SoluEntry | None, dict[str, str] | None]:
    """The instance's solu entry and the list choice its stored solution answers (from
    ``solutions/NAME.scene.json`` next to the solu file), when known."""
    name = instance_name(path)
    if solu is None or name not in solu:
        return None, None
    for parent in path.resolve().parents:
        sol = parent / "solutions" / f"{name}.scene.json"
        if sol.exists():
            data = json.loads(sol.read_text(encoding="utf-8"))
            return solu[name], {r["room_id"]: r["list_id"] for r in data["rooms"]}
    return solu[name], None


def default_solu(paths: Sequence[Path]) -> Path | None:
    for p in paths:
        for parent in p.resolve().parents:
            cand = parent / "cpscene.solu"
            if cand.exists():
                return cand
    return None


# ------------------------------------------------------------------ the benchmark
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
        "gap": "gap = (g_exact - certified_lower_bound) / max(1, |g_exact|)",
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


def finalise(records: list[RunRecord]) -> None:
    """Best known per instance (solu value or the best of this run), ratios and time to best."""
    by_inst: dict[str, list[RunRecord]] = {}
    for r in records:
        by_inst.setdefault(r.instance, []).append(r)
    for recs in by_inst.values():
        vals = [r.g_exact for r in recs if r.g_exact is not None]
        known = [r.best_known for r in recs if r.best_known is not None]
        best = min(vals + known) if vals or known else None
        for r in recs:
            r.best_known = best
            if best is not None and r.g_exact is not None:
                r.ratio_to_best = r.g_exact / best if best > 1e-12 else (1.0 if r.g_exact <= 1e-12 else math.inf)
                hit = [t for t, g, _ in r.trace if g is not None and g <= r.g_exact + 1e-12]
                r.time_to_best_s = hit[0] if hit else r.time_s


def _fmt(x: float | None, spec: str = ".6g") -> str:
    return "" if x is None else format(x, spec)


def _full(x: float | None) -> str:
    return "" if x is None else repr(float(x))


def summary_csv(records: Sequence[RunRecord]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*SUMMARY_COLUMNS, "gap_abs", "family", "rooms", "best_known", "ratio_to_best", "time_to_best_s",
                "incumbents", "explanation"])
    for r in records:
        w.writerow([r.instance, r.method, r.status, _full(r.g_exact), _full(r.certified_lower_bound),
                    _fmt(r.gap_rel, ".6g"), _fmt(r.time_s, ".3f"), _fmt(r.peak_rss_mb, ".1f"),
                    _fmt(r.gap_abs, ".6g"), r.family, r.rooms, _full(r.best_known),
                    _fmt(r.ratio_to_best, ".6f"), _fmt(r.time_to_best_s, ".3f"), r.incumbents, r.explanation])
    return buf.getvalue()


def shifted_geomean(values: Sequence[float], shift: float = 1.0) -> float | None:
    if not values:
        return None
    return math.exp(sum(math.log(v + shift) for v in values) / len(values)) - shift


def summary_markdown(records: Sequence[RunRecord], env: Mapping[str, Any] | None = None) -> str:
    lines = ["| " + " | ".join(SUMMARY_COLUMNS) + " |", "|" + "---|" * len(SUMMARY_COLUMNS)]
    for r in records:
        status = r.status
        if r.status == "infeasible" and r.explanation:
            status = "infeasible"
        gap = "" if r.gap_rel is None else f"{100 * r.gap_rel:.2f}%"
        lines.append(f"| {r.instance} | {r.method} | {status} | {_fmt(r.g_exact, '.6f')} | "
                     f"{_fmt(r.certified_lower_bound, '.6f')} | {gap} | {_fmt(r.time_s, '.1f')} | "
                     f"{_fmt(r.peak_rss_mb, '.0f')} |")
    methods = list(dict.fromkeys(r.method for r in records))
    lines += ["", "| method | runs | with an answer | proven optimal | best (= best known) | shifted geo. mean time_s (s = 1) | mean G / best known |",
              "|---|---|---|---|---|---|---|"]
    for m in methods:
        rs = [r for r in records if r.method == m]
        ans = [r for r in rs if r.g_exact is not None]
        opt = [r for r in rs if r.status in ("proven_optimal", "optimal")]
        best = [r for r in ans if r.ratio_to_best is not None and r.ratio_to_best <= 1 + 1e-9]
        ratios = [r.ratio_to_best for r in ans if r.ratio_to_best is not None and math.isfinite(r.ratio_to_best)]
        sg = shifted_geomean([r.time_s for r in rs if r.time_s is not None])
        lines.append(f"| {m} | {len(rs)} | {len(ans)} | {len(opt)} | {len(best)} | {_fmt(sg, '.2f')} | "
                     f"{_fmt(sum(ratios) / len(ratios) if ratios else None, '.4f')} |")
    infeasible = [r for r in records if r.status == "infeasible" and r.explanation]
    if infeasible:
        lines += ["", "Infeasible instances (reasons):", ""]
        seen: set[str] = set()
        for r in infeasible:
            if r.instance not in seen:
                seen.add(r.instance)
                lines.append(f"- {r.instance}: {r.explanation}")
    if env is not None:
        cfg = env.get("config", {})
        lines += ["", f"Environment: {env.get('cpu')}, {env.get('cores')} cores, Python {env.get('python')}, "
                  f"ortools {env.get('ortools')}; time limit {cfg.get('time_limit_s')} s, seed {cfg.get('seed')}, "
                  f"workers {cfg.get('workers')}, {cfg.get('num_procs')} instance(s) in parallel; {env.get('date')}."]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ plots
def performance_profile(ratios: Mapping[str, Sequence[float]], taus: Sequence[float]) -> dict[str, list[float]]:
    """Dolan-More: rho_s(tau) = share of instances with ratio <= tau (inf = failure)."""
    out = {}
    for m, rs in ratios.items():
        n = len(rs)
        out[m] = [sum(1 for r in rs if r <= t) / n if n else 0.0 for t in taus]
    return out


def _plot_profile(
    taus: Sequence[float], prof: Mapping[str, Sequence[float]], methods: Sequence[str], path: Path, *,
    xlabel: str, ylabel: str, title: str, log_x: bool = False,
) -> Path:
    """One Dolan-More performance profile (a step line per method), saved to ``path``."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for m in methods:
        ax.step(taus, prof[m], where="post", label=m)
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.set_ylim(0, 1.02)
    ax.legend()
    fig.tight_layout()
    _save_figure(fig, path, 110)
    plt.close(fig)
    return path


def write_plots(records: Sequence[RunRecord], plot_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    methods = list(dict.fromkeys(r.method for r in records))
    instances = list(dict.fromkeys(r.instance for r in records if r.best_known is not None))
    if not instances:
        return written
    by = {(r.instance, r.method): r for r in records}
    # 1. performance profile over exact G relative to the best known
    def ratio(i: str, m: str) -> float:
        r = by.get((i, m))
        return r.ratio_to_best if r is not None and r.ratio_to_best is not None else math.inf

    ratios: dict[str, list[float]] = {m: [ratio(i, m) for i in instances] for m in methods}
    finite = [x for rs in ratios.values() for x in rs if math.isfinite(x)]
    tmax = max([1.05, *finite]) * 1.05
    taus = [1 + (tmax - 1) * k / 400 for k in range(401)]
    prof = performance_profile(ratios, taus)
    written.append(_plot_profile(
        taus, prof, methods, plot_dir / "profile_g.png", xlabel="tau (exact G / best known G)",
        ylabel="share of instances with ratio <= tau",
        title=f"Performance profile over exact G ({len(instances)} instances)",
    ))
    # 2. performance profile over time to best (time at which a method reached its final answer,
    #    counted only where that answer is the best known)
    tratios: dict[str, list[float]] = {}
    for m in methods:
        tratios[m] = []
    for i in instances:
        ts: dict[str, float] = {}
        for m in methods:
            r = by.get((i, m))
            if r is not None and r.time_to_best_s is not None and ratio(i, m) <= 1 + 1e-9:
                ts[m] = r.time_to_best_s
        tmin = min(ts.values(), default=None)
        for m in methods:
            t = ts.get(m)
            tratios[m].append((max(t, 1e-3) / max(tmin, 1e-3)) if t is not None and tmin is not None else math.inf)
    fin = [x for rs in tratios.values() for x in rs if math.isfinite(x)]
    tm = max([2.0, *fin]) * 1.1
    taus2 = [math.exp(math.log(tm) * k / 400) for k in range(401)]
    prof2 = performance_profile(tratios, taus2)
    written.append(_plot_profile(
        taus2, prof2, methods, plot_dir / "profile_time.png", log_x=True,
        xlabel="tau (time to best known / fastest time to best known)", ylabel="share of instances",
        title="Performance profile over time to the best known G",
    ))
    # 3. exact G relative to the best known, per method
    fig, ax = plt.subplots(figsize=(6, 4))
    data = [[x for x in ratios[m] if math.isfinite(x)] for m in methods]
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(methods) + 1), methods)
    for k, d in enumerate(data, 1):
        ax.plot([k] * len(d), d, ".", alpha=0.5)
    ax.set_ylabel("exact G / best known G")
    ax.set_title("Exact G relative to the best known")
    fig.tight_layout()
    p = plot_dir / "g_ratio.png"
    _save_figure(fig, p, 110)
    plt.close(fig)
    written.append(p)
    # 4. incumbent G (solid) and certified bound (dashed) over time, one panel per instance
    per_page = 12
    for page in range(0, len(instances), per_page):
        chunk = instances[page:page + per_page]
        cols = 4
        rows = math.ceil(len(chunk) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
        for ax, inst in zip([a for row in axes for a in row], chunk, strict=False):
            for k, m in enumerate(methods):
                r = by.get((inst, m))
                if r is None or not r.trace:
                    continue
                tx = [t for t, g, _ in r.trace if g is not None]
                gs = [g for _, g, _ in r.trace if g is not None]
                colour = f"C{k}"
                if tx:
                    ax.step(tx, gs, where="post", color=colour, label=m)
                    ax.plot(tx[-1:], gs[-1:], "o", color=colour, markersize=3)
                bs = [(t, b) for t, _, b in r.trace if b is not None]
                if bs:
                    ax.step([t for t, _ in bs], [b for _, b in bs], where="post", color=colour, linestyle="--")
            if by.get((inst, methods[0])) is not None and by[(inst, methods[0])].best_known is not None:
                ax.axhline(by[(inst, methods[0])].best_known, color="grey", linewidth=0.6)  # type: ignore[arg-type]
            ax.set_title(inst, fontsize=9)
            ax.set_xlabel("s", fontsize=8)
            ax.tick_params(labelsize=7)
        for ax in [a for row in axes for a in row][len(chunk):]:
            ax.axis("off")
        axes[0][0].legend(fontsize=7)
        fig.suptitle("Incumbent exact G (solid) and certified lower bound (dashed) over time; grey: best known")
        fig.tight_layout()
        p = plot_dir / f"gap_over_time_{page // per_page + 1}.png"
        _save_figure(fig, p, 90)
        plt.close(fig)
        written.append(p)
    return written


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
    out.mkdir(parents=True, exist_ok=True)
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


__all__ = [
    "KNOWN_METHODS",
    "SUMMARY_COLUMNS",
    "BenchConfig",
    "Prepared",
    "RunRecord",
    "SoluEntry",
    "atomic_write_text",
    "environment",
    "find_instances",
    "format_solu",
    "instance_name",
    "method_runner",
    "parse_solu",
    "performance_profile",
    "prepare_instance",
    "problem_for_scene",
    "read_solu",
    "reference_for",
    "run_bench",
    "shifted_geomean",
    "summary_csv",
    "summary_markdown",
    "write_plots",
    "write_solu",
]
