"""Exporters of a solved scene: ``scene.json``, ``plan.svg`` / ``plan.png``, ``scene.glb``, and on
request the AI2-THOR / ProcTHOR ``house.json`` (:func:`to_ai2thor`, which takes the house too).

Every exporter takes ``(problem, result)``: the prepared :class:`cpscene.problem.Problem`
(``Result.problem`` carries it) and a :class:`cpscene.solve.Result`, its JSON dict, or a
bare :class:`cpscene.scene.Scene`, and returns bytes. :func:`write_outputs` writes all four
files into a folder atomically. Object positions are an indicative display packing
(:mod:`cpscene.export.layout`), not an arrangement. Heavy libraries (matplotlib, trimesh)
are imported only when an exporter runs.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.export.ai2thor import ai2thor_json, to_ai2thor, validate_ai2thor
from cpscene.export.glb import scene_glb
from cpscene.export.plan import plan_files, plan_png, plan_svg

# binds the function over the submodule attribute of the same name
from cpscene.export.scene_json import scene_document, scene_json
from cpscene.problem import Problem

#: the files :func:`write_outputs` writes, in order.
OUTPUT_FILES: tuple[str, ...] = ("scene.json", "plan.svg", "plan.png", "scene.glb")


def check_output_dir(outdir: str | os.PathLike[str]) -> Path:
    """Fail early (:class:`InputError`) unless ``outdir`` can receive the outputs.

    ``outdir`` may exist (a writable folder; the four files in it are replaced, other files
    are kept) or not (its parent must exist and be writable: the files are staged in a
    temporary folder there and moved in place). The check creates and removes a temporary
    folder in the parent, so it tests real permissions, not mode bits.
    """
    out = Path(outdir).expanduser()
    absolute = Path(os.path.abspath(out))
    parent = absolute.parent
    shown = str(out.parent)  # as the user wrote it, for messages
    if absolute.exists() and not absolute.is_dir():
        raise InputError("the output path exists and is not a folder", str(out))
    if parent.exists() and not parent.is_dir():
        raise InputError(f"{shown!r} is a file, not a folder", str(out))
    if not parent.is_dir():
        raise InputError(f"the output folder's parent {shown!r} does not exist", str(out))
    try:
        probe = tempfile.mkdtemp(prefix=".cpscene-check-", dir=parent)
        os.rmdir(probe)
    except OSError as exc:
        raise InputError(f"cannot create files in {shown!r} ({exc.strerror or exc})", str(out)) from exc
    if absolute.exists() and not os.access(absolute, os.W_OK | os.X_OK):
        raise InputError("the output folder is not writable", str(out))
    return absolute


def render_outputs(
    problem: Problem, result: Any, *, params: dict[str, Any] | None = None, style: str | None = None,
    data: dict[str, Any] | None = None,
) -> dict[str, bytes]:
    """File name -> bytes of every output (nothing is written); ``data`` is the provenance
    recorded in ``scene.json`` (:meth:`cpscene.data.bundle.DataBundle.provenance`)."""
    makers: dict[str, Callable[[], bytes]] = {
        "scene.json": lambda: scene_json(problem, result, params=params, style=style, data=data),
        "scene.glb": lambda: scene_glb(problem, result),
    }
    blobs = {name: maker() for name, maker in makers.items()}
    blobs.update(plan_files(problem, result))  # one drawing, printed as SVG and as PNG
    return {name: blobs[name] for name in OUTPUT_FILES}


def write_outputs(
    problem: Problem,
    result: Any,
    outdir: str | os.PathLike[str],
    *,
    params: dict[str, Any] | None = None,
    style: str | None = None,
    extra: Mapping[str, bytes] | None = None,
    data: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write ``scene.json``, ``plan.svg``, ``plan.png`` and ``scene.glb`` into ``outdir``, plus the
    already rendered ``extra`` files (name -> bytes, e.g. ``house.json`` of :func:`ai2thor_json`).

    All files are rendered in memory, written into a temporary folder next to ``outdir`` and
    then moved: a missing ``outdir`` is created by one rename of the whole folder; into an
    existing one each file is moved by ``os.replace``. On any failure the temporary folder
    is removed and ``outdir`` is left as it was. Returns name -> final path.
    """
    out = check_output_dir(outdir)
    for name in extra or {}:
        if name in OUTPUT_FILES or os.path.basename(name) != name or name in ("", ".", ".."):
            raise InputError(f"extra output {name!r} must be a plain file name other than {', '.join(OUTPUT_FILES)}",
                             "extra")
    blobs = render_outputs(problem, result, params=params, style=style, data=data)
    blobs.update(extra or {})
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    except OSError as exc:
        raise InputError(f"cannot create a temporary folder: {exc.strerror or exc}", str(out.parent)) from exc
    try:
        for name, blob in blobs.items():
            with open(stage / name, "wb") as fh:
                fh.write(blob)
                fh.flush()
                os.fsync(fh.fileno())
        if not out.exists():
            os.chmod(stage, 0o777 & ~_umask())
            os.rename(stage, out)
        else:
            for name in blobs:
                os.replace(stage / name, out / name)
    except OSError as exc:
        raise InputError(f"cannot write the outputs: {exc.strerror or exc}", str(out)) from exc
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return {name: out / name for name in blobs}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


__all__ = [
    "OUTPUT_FILES",
    "ai2thor_json",
    "check_output_dir",
    "plan_files",
    "plan_png",
    "plan_svg",
    "render_outputs",
    "scene_document",
    "scene_glb",
    "scene_json",
    "to_ai2thor",
    "validate_ai2thor",
    "write_outputs",
]
