"""``cpscene solve HOUSE.json --style IMAGE|sample:NAME [...] [-o OUTDIR] [--json]``.

From a floor plan and a style image to ``scene.json``, ``plan.svg``, ``plan.png`` and
``scene.glb`` in OUTDIR (docs/cli.md). All four files appear together or not at all.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

from cpscene.errors import CpsceneError, InfeasibleError, InputError
from cpscene.limits import SEED_MAX, check_seed
from cpscene.log import logger


class SolveDefaults:
    """Option defaults that equal ``cpscene.solve.SolveParams``'s (tests/test_cli_solve.py checks
    it; importing the solver here would slow down every ``cpscene --help``)."""

    rel_gap = 1e-4

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INFEASIBLE = 3
EXIT_NO_ANSWER = 4
EXIT_DATA = 5
EXIT_PARTIAL = 6

EXIT_CODES_HELP = """exit codes:
  0  solved: proven optimal, optimal within the gap limit, or a feasible answer at the limit
  2  bad input (house file, style image, option value, output folder)
  3  infeasible: no answer exists; the reasons are printed per room
  4  no answer found within the time limit
  5  data error (packaged data missing or corrupt)
  6  partial: the rooms that can be furnished are, the others are named with their reason
     (the outputs are written; --strict makes such a house infeasible, exit 3)"""

SOLVED_STATUSES = ("proven_optimal", "optimal_within_gap", "feasible", "partial")
#: ``--export`` formats (ai2thor writes house.json).
EXPORTS = ("ai2thor",)
#: time kept for writing the outputs at the end of the limit: this plus EXPORT_S_PER_ROOM per room
#: (0.07 s per room measured at 500 rooms on the shared machine: docs/benchmarks.md), at most a quarter of the limit.
EXPORT_RESERVE_S = 1.0
EXPORT_S_PER_ROOM = 0.07


class NoAnswerError(CpsceneError):
    """The solver stopped (time limit) without any feasible answer."""

    exit_code = EXIT_NO_ANSWER


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "solve",
        help="solve a house: scene.json, plan.svg, plan.png, scene.glb",
        description="Choose category lists, object instances, counts and finishes for every room of "
        "HOUSE.json so that the exact objective G is minimal, certify the answer with a lower bound, "
        "and write scene.json, plan.svg, plan.png and scene.glb into OUTDIR (all or nothing).",
        epilog=EXIT_CODES_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("house", metavar="HOUSE.json", help="floor plan in the cpscene house schema (docs/house.md) "
                   "or an AI2-THOR / ProcTHOR house JSON; - reads it from standard input")
    add_solve_options(p)
    add_data_options(p)
    add_units_option(p)
    p.add_argument("-o", "--output", metavar="OUTDIR", default=None,
                   help="output folder (default: ./<house file name>-scene)")
    p.add_argument("--export", action="append", choices=EXPORTS, default=[], metavar="FORMAT",
                   help="also write FORMAT into OUTDIR (repeatable): ai2thor = house.json, the answer as an "
                   "AI2-THOR / ProcTHOR house (docs/house.md)")
    p.set_defaults(func=run)


def add_solve_options(p: argparse.ArgumentParser, *, style: bool = True, time_limit: float = 30.0) -> None:
    if style:
        p.add_argument("--style", "-s", metavar="IMAGE|sample:NAME", default=None,
                       help="style image (PNG, JPEG, ...) or a built-in sample such as sample:coffee "
                       "(default: the house file's own style)")
        p.add_argument("--formulation", "-f", default=None,
                       help="formulation name (formulations/*.toml) or .toml path (default: cpscene)")
    p.add_argument("--time-limit", "-t", type=float, metavar="S", default=time_limit,
                   help=f"wall-clock limit in seconds for the whole solve (default {time_limit:g})")
    if style:
        p.add_argument("--workers", "-w", type=int, default=2, metavar="N", help="CP-SAT workers (default 2)")
        p.add_argument("--seed", type=int, default=0, metavar="K",
                       help=f"CP-SAT random seed, 0..{SEED_MAX} (default 0)")
    p.add_argument("--deterministic", action="store_true",
                   help="reproducible search (one worker per stage where needed; same seed, same answer)")
    if style:
        p.add_argument("--det-time-limit", type=float, metavar="T", default=None,
                       help="CP-SAT deterministic time limit per search (with --deterministic it replaces "
                       "the wall-clock limit of each search)")
        p.add_argument("--rel-gap", type=float, metavar="R", default=SolveDefaults.rel_gap,
                       help=f"stop when (G - bound) / |G| <= R (default {SolveDefaults.rel_gap:g})")
        p.add_argument("--mode", choices=("sequential", "joint"), default="sequential",
                       help="sequential: lists first, then instances (default); joint: both in one model")
        p.add_argument("--strict", action="store_true",
                       help="all or nothing: a room that cannot be furnished makes the house infeasible "
                       "(default: furnish the other rooms and report it, status partial, exit 6)")
        p.add_argument("--jobs", "-j", type=int, default=1, metavar="N",
                       help="rooms solved at once in a pool of N processes, each room's CP-SAT with --workers "
                       "workers (default 1: in this process)")
        p.add_argument("--dask", metavar="SCHEDULER", default=None,
                       help="spread the rooms over a Dask cluster (a scheduler address, or 'local' for a "
                       "LocalCluster of --jobs workers)")
    p.add_argument("--log", action="store_true", help="stream CP-SAT's search log to stderr")
    p.add_argument("--layout-time", type=float, metavar="S", default=2.0,
                   help="time limit of each room's layout solve in seconds (default 2; docs/arrangement.md)")
    p.add_argument("--no-layout", action="store_true",
                   help="skip the arrangement stage (the plan then shows an indicative packing)")
    p.add_argument("--json", action="store_true", help="print the solver result as JSON on stdout")


def add_data_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--catalog", metavar="CATALOG", default=None,
                   help="an imported catalog (cpscene catalog import, cpscene data import-3dfuture) used "
                   "instead of the packaged one (with --merge: in addition to it)")
    p.add_argument("--corpus", metavar="CORPUS", default=None,
                   help="an imported corpus (cpscene data import-3dfront) for the category lists, counts, "
                   "occupation and spatial groups, instead of the packaged one (with --merge: added to it)")
    p.add_argument("--merge", action="store_true",
                   help="merge --catalog / --corpus with the packaged data instead of replacing it")


def add_units_option(p: argparse.ArgumentParser) -> None:
    from cpscene.house import MAX_ROOM_AREA_M2, MAX_ROOM_SIDE_M, UNITS

    p.add_argument("--units", choices=tuple(UNITS), default=None,
                   help="length unit of the house file's coordinates (default: metres, and a room above "
                   f"{MAX_ROOM_AREA_M2:g} m2 or with a side above {MAX_ROOM_SIDE_M:g} m is refused as probably "
                   "centimetres; an explicit --units m accepts any size)")


# ------------------------------------------------------------------- progress
def live_terminal(stream: TextIO) -> bool:
    """Whether ``stream`` is a terminal that understands the carriage return and erase-line codes
    of the progress line (a TTY whose ``TERM`` is not ``dumb``)."""
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        return False
    return tty and os.environ.get("TERM", "") != "dumb"


class Progress:
    """One live status line on a terminal (stderr); silent when stderr is not a live terminal."""

    def __init__(self, stream: TextIO | None = None, enabled: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = live_terminal(self.stream) if enabled is None else enabled
        self.t0 = time.monotonic()
        self.best: Any = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def line(self) -> str:
        elapsed = time.monotonic() - self.t0
        inc = self.best
        if inc is None:
            return f"  {elapsed:6.1f} s  preparing and searching (no answer yet)"
        gap = "n/a" if inc.gap_rel is None else f"{inc.gap_rel:.2%}"
        return (f"  {elapsed:6.1f} s  incumbent G = {inc.g_exact:.6f}  bound {inc.certified_lower_bound:.6f}  "
                f"gap {gap}")

    def _write(self, text: str) -> None:
        with self._lock:
            self.stream.write("\r\x1b[K" + text)
            self.stream.flush()

    def start(self, message: str) -> None:
        if not self.enabled:
            return
        self.stream.write(message + "\n")
        self._thread = threading.Thread(target=self._tick, daemon=True)
        self._thread.start()

    def _tick(self) -> None:
        while not self._stop.wait(0.5):
            self._write(self.line())

    def incumbent(self, inc: Any) -> None:
        self.best = inc
        if self.enabled:
            self._write(self.line())

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self.enabled:
            self._write(self.line() + "\n")


# ------------------------------------------------------------------- pipeline
def _check_numbers(time_limit: float, workers: int, seed: int, rel_gap: float, det_time_limit: float | None) -> None:
    import math

    if not math.isfinite(time_limit) or time_limit <= 0:
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit:g}", "--time-limit")
    if workers < 1:
        raise InputError(f"workers must be at least 1, got {workers}", "--workers")
    check_seed(seed, "--seed")
    if not (math.isfinite(rel_gap) and rel_gap >= 0):
        raise InputError(f"the relative gap must be a non-negative number, got {rel_gap:g}", "--rel-gap")
    if det_time_limit is not None and not (math.isfinite(det_time_limit) and det_time_limit > 0):
        raise InputError(f"the deterministic time limit must be positive, got {det_time_limit:g}", "--det-time-limit")


def _check_style(style: str | None, house: Any, house_path: str) -> None:
    if style is None:
        if house.style is None and any(r.style is None for r in house.rooms):
            raise InputError("no style reference: pass --style IMAGE or --style sample:NAME (e.g. sample:coffee), "
                             "or give the house a \"style\"", "--style")
        return
    from cpscene.style import load_image

    if not style.startswith("sample:"):
        p = Path(style)
        if not p.exists():
            raise InputError("no such image file", style)
        if p.is_dir():
            raise InputError("expected an image file, got a folder", style)
        if not os.access(p, os.R_OK):
            raise InputError("the image file is not readable (permission denied)", style)
    try:
        load_image(style)
    except InputError:
        raise
    except (OSError, ValueError) as exc:  # a decoder failure the style module did not wrap
        raise InputError(f"cannot read the image: {exc}", style) from exc


def _summary(result: Any, outputs: dict[str, Path], out: Path) -> str:
    gap = "n/a" if result.gap_rel is None else f"{result.gap_rel:.3%}"
    lb = "n/a" if result.certified_lower_bound is None else f"{result.certified_lower_bound:.6f}"
    if result.objective_exact is not None:  # joint mode: the certificate is on J = G - h_weight * H
        head = f"G = {result.g_exact:.6f}   J = G - h*H = {result.objective_exact:.6f}   certified lower bound on J"
    else:
        head = f"G = {result.g_exact:.6f}   certified lower bound"
    lines = [f"status: {result.status}   {head} {lb}   gap {gap}   time {result.time_s:.1f} s"]
    if result.status != "proven_optimal":
        lines += [f"  {line}" for line in result.explanation[:12]]
        if len(result.explanation) > 12:
            lines.append(f"  ... {len(result.explanation) - 12} more lines in the JSON (--json)")
    if result.scene is not None:
        for rs in result.scene.rooms:
            objs = ", ".join(f"{p.category} x{p.theta}" if p.theta > 1 else p.category
                             for p in rs.placements if p.theta > 0)
            lines.append(f"  {rs.room_id}: {objs or '(nothing)'}")
    lines.append(f"wrote {out}{os.sep}: {', '.join(outputs)}")
    return "\n".join(lines)


def run_pipeline(
    house_path: str,
    *,
    style: str | None,
    formulation: str | None,
    time_limit: float,
    workers: int = 2,
    seed: int = 0,
    deterministic: bool = False,
    mode: str = "sequential",
    rel_gap: float = SolveDefaults.rel_gap,
    det_time_limit: float | None = None,
    log: bool = False,
    outdir: str,
    json_out: bool = False,
    progress: Progress | None = None,
    exports: tuple[str, ...] | list[str] = (),
    catalog: str | None = None,
    corpus: str | None = None,
    merge: bool = False,
    units: str | None = None,
    strict: bool = False,
    jobs: int = 1,
    dask: str | None = None,
    started: float | None = None,
    layout_time: float | None = 2.0,
) -> int:
    """Validate everything, solve, export atomically; returns the exit code (raises CpsceneError).

    ``time_limit`` is the wall clock of the whole command from ``started`` (a
    ``time.perf_counter()`` value; default: now): the solve gets what reading the inputs left,
    minus the time kept for writing the outputs."""
    started = time.perf_counter() if started is None else started
    from cpscene.export import check_output_dir, write_outputs
    from cpscene.formulation import load_formulation
    from cpscene.house import load_house

    _check_numbers(time_limit, workers, seed, rel_gap, det_time_limit)
    out = check_output_dir(outdir)
    house = load_house(house_path, units=units)
    _check_style(style, house, house_path)
    form = load_formulation(formulation)
    logger.info("house %s: %d rooms; formulation %s; style %s", house.name, len(house.rooms), form.name,
                style if style is not None else house.style)
    from cpscene.data.bundle import load_bundle

    bundle = load_bundle(catalog, corpus, merge=merge)
    if "ai2thor" in exports and not bundle.packaged_catalog:
        raise InputError("--export ai2thor needs AI2-THOR assets: the packaged catalog, or --merge with it "
                         "(the imported instances are not AI2-THOR assets)", "--export")

    from cpscene.layout.params import LayoutParams
    from cpscene.solve import SolveParams, solve

    # the arrangement stage runs after the instance stage, with its own limits (layout_time None: off)
    layout = LayoutParams(time_limit_s=float(layout_time)) if layout_time is not None else None
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}", "--jobs")
    n_rooms = len(house.rooms)
    reserve = min(0.25 * time_limit, EXPORT_RESERVE_S + EXPORT_S_PER_ROOM * n_rooms)
    budget = time_limit if deterministic else max(0.05, time_limit - reserve - (time.perf_counter() - started))
    params = SolveParams(mode=mode, time_limit_s=float(budget), workers=workers, seed=seed,  # type: ignore[arg-type]
                         deterministic=deterministic, rel_gap=float(rel_gap), det_time_limit=det_time_limit,
                         log=log, strict=strict, jobs=jobs, dask=dask or "",
                         layout=layout)
    logger.info("solver parameters: %s", params.to_dict())
    # the search log and a live status line would overwrite each other on stderr
    prog = progress or Progress(enabled=False if log else None)
    n = len(house.rooms)
    prog.start(f"cpscene: solving {house.name} ({n} room{'s' if n != 1 else ''}, {mode}, limit {time_limit:g} s)")
    # In the main thread on purpose: during the search (every room's, when the house is solved
    # room by room) cpscene.models.cpsat.solve_interruptibly turns Ctrl-C into "stop and return
    # the best answer so far" (the outputs are then written as usual); during preparation Ctrl-C
    # raises KeyboardInterrupt (exit 130, nothing written).
    # the exporters' libraries load while CP-SAT searches (it releases the GIL), not after the limit
    threading.Thread(target=_warm_exporters, name="cpscene-warm-exporters", daemon=True).start()
    try:
        result = solve(house, style=style, formulation=form, params=params, on_incumbent=prog.incumbent,
                       data=bundle)
    finally:
        prog.stop()
    logger.info("%s: status %s, G %s, certified lower bound %s, %.1f s", house.name, result.status,
                result.g_exact, result.certified_lower_bound, result.time_s)
    from cpscene.export.result_view import _plain

    data = _plain(result.to_json_dict())
    if result.status == "infeasible":
        if json_out:
            print(json.dumps(data, indent=2, sort_keys=True))
        raise InfeasibleError(f"no answer exists for {house.name!r}", list(result.explanation))
    if result.scene is None or result.status not in SOLVED_STATUSES:
        if json_out:
            print(json.dumps(data, indent=2, sort_keys=True))
        raise NoAnswerError(
            f"no answer found within the time limit of {time_limit:g} s (status {result.status}, CP-SAT "
            f"{result.cpsat_status or 'n/a'}); try a longer --time-limit or more --workers; nothing was written"
        )
    problem = result.problem
    if problem is None:
        from cpscene.prepare import build_problem_for_scene

        problem = build_problem_for_scene(house, result.scene, form, style=style, data=bundle)
    extra: dict[str, bytes] = {}
    if "ai2thor" in exports:
        from cpscene.export import ai2thor_json

        extra["house.json"] = ai2thor_json(house, result, problem)
    recorded = {**params.to_dict(), "time_limit_s": float(time_limit), "solve_budget_s": params.time_limit_s}
    outputs = write_outputs(problem, result, out, params=recorded,
                            style=style if style is not None else house.style, extra=extra,
                            data=bundle.provenance())
    if json_out:
        data["outputs"] = {k: str(v) for k, v in outputs.items()}
        print(json.dumps(data, indent=2, sort_keys=True))
    else:
        print(_summary(result, outputs, out))
    return EXIT_PARTIAL if result.status == "partial" else EXIT_OK


def _warm_exporters() -> None:
    """Import what writing the outputs needs (matplotlib with Agg, trimesh): about 1-3 s that
    would otherwise come after the search, outside the wall-clock limit."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401
        import trimesh  # noqa: F401
    except Exception:  # noqa: BLE001 - warming up must never fail the command
        pass


def default_outdir(house_path: str) -> str:
    from cpscene.io import STDIN

    stem = "stdin" if house_path == STDIN else (Path(house_path).stem or "house")
    return f"{stem}-scene"


def progress_for(args: argparse.Namespace) -> Progress | None:
    """No progress line under -q; otherwise the default (on a live terminal only)."""
    return Progress(enabled=False) if getattr(args, "verbosity", 0) < 0 else None


def run(args: argparse.Namespace) -> int:
    return run_pipeline(
        args.house,
        style=args.style,
        formulation=args.formulation,
        time_limit=args.time_limit,
        workers=args.workers,
        seed=args.seed,
        deterministic=args.deterministic,
        mode=args.mode,
        rel_gap=args.rel_gap,
        det_time_limit=args.det_time_limit,
        log=args.log,
        outdir=args.output if args.output is not None else default_outdir(args.house),
        json_out=args.json,
        progress=progress_for(args),
        exports=args.export,
        catalog=args.catalog,
        corpus=args.corpus,
        merge=args.merge,
        units=args.units,
        strict=args.strict,
        jobs=args.jobs,
        dask=args.dask,
        started=getattr(args, "started", None),
        layout_time=None if args.no_layout else args.layout_time,
    )
