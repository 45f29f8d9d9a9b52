"""Reports of a benchmark: run records, best-known ratios, the summary CSV and Markdown, performance profiles and plots."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cpscene.io import atomic_path

SUMMARY_COLUMNS = ("instance", "method", "status", "g_exact", "certified_lower_bound", "gap", "time_s", "peak_rss_mb")


def _save_figure(fig: Any, path: Path, dpi: int) -> None:
    """``fig.savefig`` through a temporary file next to ``path`` (atomic, like every output)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)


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
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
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
    return path


def write_plots(records: Sequence[RunRecord], plot_dir: Path) -> list[Path]:
    # matplotlib.figure.Figure without pyplot: no backend switch, no global figure registry
    from matplotlib.figure import Figure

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
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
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
    written.append(p)
    # 4. incumbent G (solid) and certified bound (dashed) over time, one panel per instance
    per_page = 12
    for page in range(0, len(instances), per_page):
        chunk = instances[page:page + per_page]
        cols = 4
        rows = math.ceil(len(chunk) / cols)
        fig = Figure(figsize=(4 * cols, 3 * rows))
        axes = fig.subplots(rows, cols, squeeze=False)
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
        written.append(p)
    return written
