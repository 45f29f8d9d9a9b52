"""Validation of a solve request and its translation into ``solve()`` arguments.

A request body (``POST /v1/solves``) is a JSON object::

    {"house": {...}} | {"problem": {...}},
    "style": {"sample": NAME} | {"image_base64": B64} | {"palette": [[r, g, b], ...]} | {"path": P},
    "formulation": NAME | {...},
    "limits": {"time_limit_s": 20, "workers": 1, "seed": 0, ...}   (SolveParams keys)

:func:`validate_request` runs in the server before a job is accepted, so that every
malformed body is refused with a 4xx message instead of becoming a failed job;
:func:`build_inputs` runs in the worker and returns the arguments of
:func:`cpscene.solve.solve`. Both are pure functions of the request dict, which is what the
job store keeps and what Dask tasks receive.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import io
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.service.config import Limits

TOP_KEYS = ("house", "problem", "style", "formulation", "limits")
STYLE_KEYS = ("sample", "image_base64", "palette", "path")
#: keys of cpscene.solve.SolveParams accepted in ``limits``.
PARAM_KEYS = (
    "mode",
    "time_limit_s",
    "det_time_limit",
    "rel_gap",
    "abs_gap",
    "workers",
    "seed",
    "deterministic",
    "hint",
    "presolve",
    "log",
)
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
_SAMPLE_PREFIX = "sample:"


@dataclass
class RequestError(Exception):
    """A refused request: HTTP ``status``, a short ``error`` code and a human ``detail``."""

    status: int
    error: str
    detail: str

    def __str__(self) -> str:
        return f"{self.status} {self.error}: {self.detail}"

    def to_json(self) -> dict[str, Any]:
        return {"error": self.error, "detail": self.detail}


def canonical_json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def request_hash(body: Any) -> str:
    """sha256 of the canonical JSON of the decoded body (key order and spacing do not matter)."""
    return "sha256:" + hashlib.sha256(canonical_json(body).encode("utf-8")).hexdigest()


def _bad(detail: str, error: str = "invalid_request", status: int = 422) -> RequestError:
    return RequestError(status, error, detail)


def _input_error(exc: InputError, where: str) -> RequestError:
    return RequestError(422, f"invalid_{where}", str(exc))


def _check_style_string(value: str | None, jpath: str, style_root: Path | None) -> None:
    """A house or room ``style`` string must be a sample or lie under the style root."""
    if value is None or value.startswith(_SAMPLE_PREFIX):
        return
    resolve_style_path(value, jpath, style_root)


def resolve_style_path(value: Any, jpath: str, style_root: Path | None) -> str:
    if not isinstance(value, str) or not value:
        raise _bad(f"{jpath}: expected a non-empty string path", "invalid_style")
    if style_root is None:
        raise _bad(
            f"{jpath}: server-side image paths are disabled (start the server with --style-root "
            "DIR); send the image as style.image_base64 or use a sample / palette",
            "invalid_style",
        )
    root = Path(style_root).resolve()
    p = (root / value).resolve()
    if root != p and root not in p.parents:
        raise _bad(f"{jpath}: path {value!r} is outside the style root", "invalid_style")
    if not p.is_file():
        raise _bad(f"{jpath}: no such image {value!r} under the style root", "invalid_style")
    return str(p)


def _check_image(data: str, limits: Limits) -> None:
    if not isinstance(data, str) or not data:
        raise _bad("style.image_base64: expected a non-empty base64 string", "invalid_style")
    if len(data) > 4 * (limits.max_image_bytes // 3 + 2) + 16:
        raise RequestError(
            413, "image_too_large", f"style.image_base64: the image exceeds {limits.max_image_bytes} bytes"
        )
    try:
        raw = base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise _bad(f"style.image_base64: not valid base64 ({exc})", "invalid_style") from exc
    if len(raw) > limits.max_image_bytes:
        raise RequestError(
            413,
            "image_too_large",
            f"style.image_base64: {len(raw)} bytes exceeds the limit of {limits.max_image_bytes} bytes",
        )
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(raw)) as img:
            w, h = img.size
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise _bad(f"style.image_base64: not a decodable image ({exc})", "invalid_style") from exc
    if w * h > limits.max_image_pixels:
        raise RequestError(
            413,
            "image_too_large",
            f"style.image_base64: {w}x{h} = {w * h} pixels exceeds the limit of "
            f"{limits.max_image_pixels} pixels",
        )


def _check_style(style: Any, limits: Limits, style_root: Path | None) -> None:
    if style is None:
        return
    if not isinstance(style, dict) or len(style) != 1 or next(iter(style)) not in STYLE_KEYS:
        raise _bad(
            "style: expected an object with exactly one of " + ", ".join(STYLE_KEYS), "invalid_style"
        )
    kind, value = next(iter(style.items()))
    if kind == "sample":
        if not isinstance(value, str) or not _NAME.match(value):
            raise _bad("style.sample: expected a sample name such as 'coffee'", "invalid_style")
        from cpscene import style as style_mod

        names: list[str] = getattr(style_mod, "_sample_names", lambda: [])()
        if names and value not in names:
            raise _bad(
                f"style.sample: unknown sample {value!r}; known: {', '.join(names)}", "invalid_style"
            )
    elif kind == "image_base64":
        _check_image(value, limits)
    elif kind == "palette":
        if not isinstance(value, list) or not value:
            raise _bad("style.palette: expected a non-empty list of [r, g, b] (0-255)", "invalid_style")
        if len(value) > limits.max_palette_colours:
            raise _bad(
                f"style.palette: {len(value)} colours exceeds the limit of {limits.max_palette_colours}",
                "invalid_style",
            )
        for i, c in enumerate(value):
            if (
                not isinstance(c, list)
                or len(c) != 3
                or any(isinstance(x, bool) or not isinstance(x, int | float) for x in c)
                or any(not (math.isfinite(x) and 0 <= x <= 255) for x in c)
            ):
                raise _bad(f"style.palette[{i}]: expected [r, g, b] with numbers in 0-255, got {c!r}",
                           "invalid_style")
    else:
        resolve_style_path(value, "style.path", style_root)


def _check_formulation(value: Any) -> None:
    if value is None:
        return
    from cpscene.formulation import Formulation, load_formulation

    try:
        if isinstance(value, str):
            if not _NAME.match(value) or value.endswith(".toml"):
                raise _bad(f"formulation: {value!r} is not a formulation name", "invalid_formulation")
            load_formulation(value)
        elif isinstance(value, dict):
            Formulation.from_dict(value, "formulation")
        else:
            raise _bad("formulation: expected a name or an object", "invalid_formulation")
    except InputError as exc:
        raise _input_error(exc, "formulation") from exc


def _number(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _bad(f"limits.{key}: expected a finite number, got {value!r}", "invalid_limits")
    return float(value)


def normalise_limits(limits: Any, lim: Limits, default_time_limit_s: float) -> dict[str, Any]:
    """The ``limits`` object checked against the service limits, with the default time limit."""
    if limits is None:
        limits = {}
    if not isinstance(limits, dict):
        raise _bad("limits: expected an object", "invalid_limits")
    unknown = sorted(set(limits) - set(PARAM_KEYS))
    if unknown:
        raise _bad(
            f"limits: unknown key(s) {unknown}; allowed: {', '.join(PARAM_KEYS)}", "invalid_limits"
        )
    out = dict(limits)
    tl = _number(out.get("time_limit_s", default_time_limit_s), "time_limit_s")
    if not 0 < tl <= lim.max_time_limit_s:
        raise _bad(
            f"limits.time_limit_s: {tl:g} is outside (0, {lim.max_time_limit_s:g}] seconds",
            "invalid_limits",
        )
    out["time_limit_s"] = tl
    if "workers" in out:
        w = out["workers"]
        if isinstance(w, bool) or not isinstance(w, int) or not 1 <= w <= lim.max_solver_workers:
            raise _bad(
                f"limits.workers: expected an integer in [1, {lim.max_solver_workers}], got {w!r}",
                "invalid_limits",
            )
    if "seed" in out:
        from cpscene.limits import check_seed

        try:
            check_seed(out["seed"], "limits.seed")
        except InputError as exc:
            raise _bad(str(exc), "invalid_limits") from exc
    for key in ("rel_gap", "abs_gap", "det_time_limit"):
        if out.get(key) is not None and _number(out[key], key) < 0:
            raise _bad(f"limits.{key}: must be non-negative", "invalid_limits")
    return out


def make_params(limits: dict[str, Any]) -> Any:
    """``cpscene.solve.SolveParams`` from a normalised ``limits`` dict."""
    import importlib

    hook = os.environ.get("CPSCENE_SOLVE_FUNC")  # test hook, see cpscene.service.runner
    mod = importlib.import_module(hook.partition(":")[0] if hook else "cpscene.solve")
    cls = mod.SolveParams
    factory = getattr(cls, "from_dict", None)
    return factory(limits, "limits") if callable(factory) else cls(**limits)


def validate_request(
    body: Any, limits: Limits, *, default_time_limit_s: float = 20.0, style_root: Path | None = None
) -> dict[str, Any]:
    """Check a decoded body; return the request to store (``limits`` normalised).

    Raises :class:`RequestError` (4xx) with a message naming the JSON path of the fault.
    """
    if not isinstance(body, dict):
        raise _bad("the body must be a JSON object", "invalid_request", 400)
    unknown = sorted(set(body) - set(TOP_KEYS))
    if unknown:
        raise _bad(f"unknown key(s) {unknown}; allowed: {', '.join(TOP_KEYS)}")
    if ("house" in body) == ("problem" in body):
        raise _bad("give exactly one of 'house' or 'problem'")
    if "house" in body:
        from cpscene.house import parse_house

        try:
            house = parse_house(body["house"], source="house")
        except InputError as exc:
            raise _input_error(exc, "house") from exc
        n = len(house.rooms)
        _check_style_string(house.style, "$.style", style_root)
        for i, room in enumerate(house.rooms):
            _check_style_string(room.style, f"$.rooms[{i}].style", style_root)
    else:
        problem = load_problem(body["problem"])
        n = len(problem.rooms)
    if n > limits.max_rooms:
        raise _bad(f"{n} rooms exceeds the limit of {limits.max_rooms} rooms", "too_many_rooms")
    _check_style(body.get("style"), limits, style_root)
    _check_formulation(body.get("formulation"))
    norm = normalise_limits(body.get("limits"), limits, default_time_limit_s)
    if "problem" in body and norm.get("mode") in ("joint", "lists"):
        raise _bad(f"limits.mode: {norm['mode']!r} needs a house, not a prepared problem",
                   "invalid_limits")
    try:
        make_params(norm)
    except ImportError:
        pass  # solver not installed in this process; the worker will report it
    except (InputError, TypeError, ValueError) as exc:
        raise _bad(f"limits: {exc}", "invalid_limits") from exc
    out = {k: body[k] for k in TOP_KEYS if k in body}
    out["limits"] = norm
    return out


def load_problem(data: Any) -> Any:
    """``Problem.from_json_dict`` with every decoding fault turned into a 422."""
    from cpscene.problem import Problem

    if not isinstance(data, dict):
        raise _bad("$.problem: a problem must be a JSON object", "invalid_problem")
    try:
        return Problem.from_json_dict(data)
    except InputError as exc:
        raise _input_error(exc, "problem") from exc
    except KeyError as exc:
        raise _bad(f"$.problem: missing key {exc}", "invalid_problem") from exc
    except (TypeError, ValueError, AttributeError, IndexError) as exc:
        raise _bad(f"$.problem: malformed problem ({exc})", "invalid_problem") from exc


def build_inputs(request: dict[str, Any], workdir: str | os.PathLike[str],
                 style_root: Path | None = None) -> tuple[Any, Any, Any, Any]:
    """``(house_or_problem, style, formulation, params)`` for :func:`cpscene.solve.solve`.

    An uploaded style image is written into ``workdir`` (which the caller removes).
    """
    from cpscene.formulation import Formulation, load_formulation

    if "house" in request:
        from cpscene.house import parse_house

        subject: Any = parse_house(request["house"], source="house")
    else:
        subject = load_problem(request["problem"])
    style: Any = None
    spec = request.get("style")
    if spec:
        kind, value = next(iter(spec.items()))
        if kind == "sample":
            style = _SAMPLE_PREFIX + value
        elif kind == "palette":
            style = [list(c) for c in value]
        elif kind == "path":
            style = resolve_style_path(value, "style.path", style_root)
        else:
            raw = base64.b64decode(value, validate=True)
            from PIL import Image

            with Image.open(io.BytesIO(raw)) as img:
                fmt = (img.format or "png").lower()
            suffix = {"jpeg": ".jpg"}.get(fmt, "." + fmt)
            path = Path(workdir) / f"style{suffix}"
            path.write_bytes(raw)
            style = str(path)
    form = request.get("formulation")
    formulation: Any = None
    if isinstance(form, str):
        formulation = load_formulation(form)
    elif isinstance(form, dict):
        formulation = Formulation.from_dict(form, "formulation")
    params = make_params(dict(request.get("limits") or {}))
    return subject, style, formulation, params


__all__ = [
    "RequestError",
    "build_inputs",
    "canonical_json",
    "load_problem",
    "make_params",
    "normalise_limits",
    "request_hash",
    "resolve_style_path",
    "validate_request",
]
