"""Write the results section of ``docs/benchmarks.md`` from ``cpscene bench`` output folders.

Run from the repository root::

    python instances/report.py DIR [DIR ...] [--doc docs/benchmarks.md]

Reads ``DIR/summary.csv`` and ``DIR/environment.json`` of every folder, checks the targets of
docs/benchmarks.md (optimality on S and M within 10 s, CP-SAT vs annealing on L and XL, certified
gap where there is a proof) and replaces the text between ``<!-- results:start -->`` and
``<!-- results:end -->`` in the doc with the tables.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

from cpscene.io import atomic_write_text

START, END = "<!-- results:start -->", "<!-- results:end -->"
PROVEN = ("proven_optimal", "optimal")


def _f(x: str) -> float | None:
    return float(x) if x not in ("", None) else None


def _num(x: str, spec: str) -> str:
    return "" if x in ("", None) else format(float(x), spec)


def _pct(x: str) -> str:
    return "-" if x in ("", None) else f"{100 * float(x):.2f}%"


def load(dirs: list[Path]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    rows: list[dict[str, Any]] = []
    envs = []
    for d in dirs:
        env = json.loads((d / "environment.json").read_text(encoding="utf-8"))
        envs.append(env)
        with (d / "summary.csv").open(encoding="utf-8") as fh:
            for r in csv.DictReader(fh):
                r["_dir"] = d.name
                r["_workers"] = env["config"]["workers"]
                r["_limit"] = env["config"]["time_limit_s"]
                rows.append(r)
    return rows, envs


def table(rows: list[dict[str, Any]]) -> list[str]:
    cols = ("instance", "method", "status", "g_exact", "certified_lower_bound", "gap", "time_s", "peak_rss_mb")
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        g, lb, gap = _f(r["g_exact"]), _f(r["certified_lower_bound"]), _f(r["gap"])
        out.append(
            f"| {r['instance']} | {r['method']} | {r['status']} | {'' if g is None else f'{g:.6f}'} | "
            f"{'' if lb is None else f'{lb:.6f}'} | {'' if gap is None else f'{100 * gap:.2f}%'} | "
            f"{_num(r['time_s'], '.1f')} | {_num(r['peak_rss_mb'], '.0f')} |"
        )
    return out


def targets(rows: list[dict[str, Any]]) -> list[str]:
    out: list[str] = []
    # 1. S and M: CP-SAT proves optimality within 10 s at 2 workers
    sm = [r for r in rows if r["method"] == "cpsat" and r["family"] in ("s", "m")]
    if sm:
        ok = [r for r in sm if r["status"] in PROVEN and float(r["time_s"] or 1e9) <= 10.0 and int(r["_workers"]) == 2]
        out.append(f"- **Optimality on S and M within 10 s at 2 workers**: {len(ok)} of {len(sm)} CP-SAT runs "
                   f"proved optimality (runs at {sorted({r['_workers'] for r in sm})} worker(s), limit "
                   f"{sorted({r['_limit'] for r in sm})} s). Not proved: "
                   + (", ".join(f"{r['instance']} ({r['status']}, gap "
                                f"{_pct(r['gap'])})"
                                for r in sm if r not in ok) or "none") + ".")
    # 2. L and XL: CP-SAT's exact G <= annealing's at equal wall time
    lx = sorted({r["instance"] for r in rows if r["family"] in ("l", "xl")})
    pairs = []
    for inst in lx:
        by = {r["method"]: r for r in rows if r["instance"] == inst}
        if "cpsat" in by and "anneal" in by:
            gc, ga = _f(by["cpsat"]["g_exact"]), _f(by["anneal"]["g_exact"])
            pairs.append((inst, gc, ga))
    if pairs:
        wins = [p for p in pairs if p[1] is not None and p[2] is not None and p[1] <= p[2] + 1e-12]
        out.append(f"- **CP-SAT vs simulated annealing on L and XL (equal time limit)**: CP-SAT's exact G is at most "
                   f"annealing's on {len(wins)} of {len(pairs)} instances ({100 * len(wins) / len(pairs):.0f}%; "
                   "target >= 90%). Ratio G_cpsat / G_anneal per instance: "
                   + ", ".join(f"{i} {'-' if gc is None or ga is None else f'{gc / ga:.3f}'}" for i, gc, ga in pairs)
                   + " (`-`: a method returned no answer).")
    # 3. certified gap where there is a proof
    cp = [r for r in rows if r["method"] == "cpsat" and r["g_exact"]]
    if cp:
        with_lb = [r for r in cp if r["gap"]]
        small = [r for r in with_lb if float(r["gap"]) <= 0.01]
        proven = [r for r in cp if r["status"] in PROVEN or r["status"] == "optimal_within_gap"]
        out.append(f"- **Certified gap <= 1%**: of {len(cp)} CP-SAT runs with an answer, {len(with_lb)} have a certified "
                   f"lower bound, {len(small)} a gap <= 1%; {len(proven)} ended with a proof (optimal or within "
                   "the gap limit)"
                   + ("." if not proven else ", all with gap <= 1%." if all(r in small for r in proven) else
                      ", not all of them with gap <= 1%.")
                   + (" Largest gaps: " + ", ".join(f"{r['instance']} {_pct(r['gap'])}"
                                                    for r in sorted(with_lb, key=lambda r: -float(r['gap']))[:6]) + "."
                      if with_lb else ""))
    return out


def render(dirs: list[Path]) -> str:
    rows, envs = load(dirs)
    lines = [START, ""]
    env = envs[0]
    lines.append(f"Measured {env['date']} on {env['cpu']} ({env['cores']} cores, {env['memory_gb']} GB), "
                 f"Python {env['python']}, ortools {env['ortools']}, cpscene {env['cpscene']}; produced by "
                 f"`python instances/report.py {' '.join('DIR/' + d.name for d in dirs)}`.")
    lines += ["", "### Targets", "", *targets(rows), ""]
    for d, e in zip(dirs, envs, strict=True):
        cfg = e["config"]
        args = list(e.get("command") or [])[1:]
        for k in range(len(args) - 1):  # the output folder is machine-specific: call it DIR/NAME
            if args[k] in ("-o", "--output"):
                args[k + 1] = f"DIR/{d.name}"
        cmd = " ".join(args)
        lines += [f"### {d.name}", "",
                  f"`cpscene {cmd}`" if cmd else "",
                  "",
                  f"(methods {', '.join(cfg['methods'])}; {cfg['time_limit_s']} s per run, seed {cfg['seed']}, "
                  f"{cfg['workers']} CP-SAT worker(s), {cfg['num_procs']} instance(s) in parallel)",
                  ""]
        lines += table([r for r in rows if r["_dir"] == d.name])
        lines.append("")
    lines.append(END)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--doc", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md")
    ap.add_argument("--print", action="store_true", help="print the section instead of writing the doc")
    args = ap.parse_args(argv)
    text = render(args.dirs)
    if args.print:
        print(text)
        return 0
    doc = args.doc.read_text(encoding="utf-8")
    if START not in doc or END not in doc:
        print(f"{args.doc}: markers {START} / {END} not found", file=sys.stderr)
        return 2
    head, rest = doc.split(START, 1)
    _, tail = rest.split(END, 1)
    atomic_write_text(args.doc, head + text + tail)
    return 0


if __name__ == "__main__":
    sys.exit(main())
