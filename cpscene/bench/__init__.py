"""Benchmarking: the instance suite, reference values (``.solu``) and ``cpscene bench``.

- :func:`find_instances` expands files and folders into house JSON files.
- :func:`read_solu` / :func:`write_solu` handle MIPLIB-style reference values
  (``=opt=``, ``=best=``, ``=inf=``, ``=unkn=``, ``=bestdual=``; ``#`` starts a comment).
- :func:`prepare_instance` runs the list stage once (CP-SAT lists) and builds the Problem every
  method then solves.
- :func:`run_bench` runs every (instance, method) pair in a child process and writes the per-run
  traces, the summary CSV / Markdown table, plots and ``environment.json`` (docs/benchmarks.md).

Reference values are exact G from :func:`cpscene.verify.evaluate`, never a surrogate.

The package's modules: :mod:`~cpscene.bench.files` (``find_instances``, ``instance_name``,
``atomic_write_text``), :mod:`~cpscene.bench.solu` (the ``.solu`` format and an instance's
reference), :mod:`~cpscene.bench.run` (preparation, methods in child processes,
``bench_instance``, ``run_bench``, ``environment``) and :mod:`~cpscene.bench.report`
(``RunRecord``, the summary tables, performance profiles, plots). Every name is importable
from ``cpscene.bench``.
"""

from __future__ import annotations

from cpscene.bench.files import atomic_write_text, find_instances, instance_name
from cpscene.bench.report import (
    SUMMARY_COLUMNS,
    RunRecord,
    performance_profile,
    shifted_geomean,
    summary_csv,
    summary_markdown,
    write_plots,
)
from cpscene.bench.report import finalise as finalise
from cpscene.bench.run import (
    KNOWN_METHODS,
    BenchConfig,
    Prepared,
    environment,
    method_runner,
    prepare_instance,
    problem_for_scene,
    run_bench,
)
from cpscene.bench.run import bench_instance as bench_instance
from cpscene.bench.solu import SOLU_TAGS as SOLU_TAGS
from cpscene.bench.solu import (
    SoluEntry,
    format_solu,
    parse_solu,
    read_solu,
    reference_for,
    write_solu,
)
from cpscene.bench.solu import default_solu as default_solu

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
