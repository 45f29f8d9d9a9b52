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

#: image formats a style image may have (PIL names); anything else is refused from its header.
IMAGE_FORMATS = ("PNG", "JPEG", "WEBP", "TIFF", "BMP")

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
    headers: dict[str, str] | None = None

    def __str__(self) -> str:
        return f"{self.status} {self.error}: {self.detail}"

    def to_json(self) -> dict[str, Any]:
        return {"error": self.error, "detail": self.detail}


def canonical_json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def request_hash(body: Any) -> str:
    """sha256 of the canonical JSON of the decoded body (key order and spacing do not matter)."""
    return "sha256:" + hashlib.sha256(canonical_json(body).encode("utf-8")).hexdigest()


_JSON_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"')


def json_depth(raw: bytes) -> int:
    """Largest nesting depth of the brackets of a JSON text, strings skipped (numpy, linear)."""
    import numpy as np

    bare = np.frombuffer(_JSON_STRING.sub(b'""', raw), dtype=np.uint8)
    if bare.size == 0:
        return 0
    step = ((bare == ord("[")) | (bare == ord("{"))).astype(np.int64) - \
        ((bare == ord("]")) | (bare == ord("}"))).astype(np.int64)
    return int(np.cumsum(step).max(initial=0))


class _JsonFault(ValueError):
    pass


def parse_json(raw: bytes, limits: Limits) -> Any:
    """Decode a request body with limits: nesting depth (checked before parsing), integer
    literal length, no NaN / Infinity, no duplicate keys. Faults are 400 RequestErrors."""
    depth = json_depth(raw)
    if depth > limits.max_json_depth:
        raise RequestError(400, "json_too_deep",
                           f"the body nests {depth} levels deep; the limit is {limits.max_json_depth}")

    from cpscene.io import _no_duplicate_keys  # the JSON reader's hook (ValueError)

    def integer(text: str) -> int:
        if len(text.lstrip("-")) > limits.max_int_digits:
            raise _JsonFault(f"an integer literal of {len(text.lstrip('-'))} digits (at most "
                             f"{limits.max_int_digits})")
        return int(text)

    def number(text: str) -> float:
        x = float(text)
        if not math.isfinite(x):
            raise _JsonFault(f"the number {text[:30]} is out of range")
        return x

    def constant(text: str) -> Any:
        raise _JsonFault(f"{text} is not JSON")

    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RequestError(400, "malformed_json", "the body is not UTF-8") from exc
    try:
        return json.loads(text, object_pairs_hook=_no_duplicate_keys, parse_int=integer,
                          parse_float=number, parse_constant=constant)
    except _JsonFault as exc:
        raise RequestError(400, "malformed_json", f"the body has {exc}") from exc
    except json.JSONDecodeError as exc:
        raise RequestError(400, "malformed_json",
                           f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from exc
    except ValueError as exc:
        if "duplicate key" in str(exc):
            raise RequestError(400, "duplicate_key", f"the body has a {exc}") from exc
        raise RequestError(400, "malformed_json", "the body is not valid JSON") from exc
    except RecursionError as exc:
        raise RequestError(400, "malformed_json", "the body is not valid JSON") from exc


def _bad(detail: str, error: str = "invalid_request", status: int = 422) -> RequestError:
    return RequestError(status, error, detail)


def _input_error(exc: InputError, where: str) -> RequestError:
    return RequestError(422, f"invalid_{where}", str(exc))


def _check_sample(name: str, jpath: str) -> None:
    """A scikit-image sample must be one of the allow-listed photos (never a download)."""
    from cpscene.style import _sample_names

    names = _sample_names()
    if not _NAME.match(name) or name not in names:
        raise _bad(f"{jpath}: unknown sample {name!r}; known: {', '.join(names)}", "invalid_style")


def _check_style_string(value: str | None, jpath: str, style_root: Path | None,
                        limits: Limits) -> None:
    """A house or room ``style`` string must be an allow-listed sample or an image under the
    style root."""
    if value is None:
        return
    if value.startswith(_SAMPLE_PREFIX):
        _check_sample(value[len(_SAMPLE_PREFIX):], jpath)
        return
    path = resolve_style_path(value, jpath, style_root)
    _check_image_header(Path(path), limits, jpath)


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
    _check_image_header(raw, limits, "style.image_base64")


def _check_image_header(raw: bytes | Path, limits: Limits, jpath: str) -> str:
    """The format (allow-listed, from the header) and pixel count of an image; never decoded.
    Returns the PIL format name."""
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(raw) if isinstance(raw, bytes) else raw,
                            formats=IMAGE_FORMATS) as img:
                w, h = img.size
                fmt = str(img.format)
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise RequestError(413, "image_too_large",
                           f"{jpath}: the image exceeds the limit of {limits.max_image_pixels} pixels") from exc
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise _bad(f"{jpath}: not a decodable image of an allowed format "
                   f"({', '.join(IMAGE_FORMATS)})", "invalid_style") from exc
    if w * h > limits.max_image_pixels:
        raise RequestError(
            413,
            "image_too_large",
            f"{jpath}: {w}x{h} = {w * h} pixels exceeds the limit of "
            f"{limits.max_image_pixels} pixels",
        )
    return fmt


def _check_style(style: Any, limits: Limits, style_root: Path | None) -> None:
    if style is None:
        return
    if not isinstance(style, dict) or len(style) != 1 or next(iter(style)) not in STYLE_KEYS:
        raise _bad(
            "style: expected an object with exactly one of " + ", ".join(STYLE_KEYS), "invalid_style"
        )
    kind, value = next(iter(style.items()))
    if kind == "sample":
        _check_sample(value, "style.sample")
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
        path = resolve_style_path(value, "style.path", style_root)
        _check_image_header(Path(path), limits, "style.path")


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


def normalise_limits(limits: Any, lim: Limits, default_time_limit_s: float) -> dict[str, Any]:
    """The ``limits`` object (already checked by the request model) with the default time
    limit filled in and unset keys dropped."""
    out = {k: v for k, v in dict(limits or {}).items() if v is not None}
    out["time_limit_s"] = float(out.get("time_limit_s", default_time_limit_s))
    if not 0 < out["time_limit_s"] <= lim.max_time_limit_s:
        raise _bad(f"$.limits.time_limit_s: {out['time_limit_s']:g} is outside (0, "
                   f"{lim.max_time_limit_s:g}] seconds", "invalid_limits")
    if "seed" in out:  # the model's bounds come from the same constant; this is the shared check
        from cpscene.limits import check_seed

        try:
            check_seed(out["seed"], "$.limits.seed")
        except InputError as exc:
            raise _bad(str(exc), "invalid_limits") from exc
    return out


_MODEL_ERRORS = {"limits": "invalid_limits", "style": "invalid_style", "house": "invalid_house",
                 "problem": "invalid_problem", "formulation": "invalid_formulation"}
_MODELS: dict[Limits, Any] = {}


def check_model(body: Any, limits: Limits) -> None:
    """Structure, types, ranges and unknown keys of a body, by the request model (422)."""
    from pydantic import ValidationError

    from cpscene.service.models import first_error, request_model

    if not isinstance(body, dict):
        raise _bad("the body must be a JSON object", "invalid_request", 400)
    model = _MODELS.get(limits)
    if model is None:
        model = _MODELS[limits] = request_model(limits)
    try:
        model.model_validate(body)
    except ValidationError as exc:
        path, msg = first_error(exc)
        top = path[2:].split(".")[0].split("[")[0] if path != "$" else ""
        if msg.startswith("unknown key") and path.count(".") == 1:
            msg += f"; allowed: {', '.join(TOP_KEYS)}"
        elif msg.startswith("unknown key") and top == "limits":
            msg += f"; allowed: {', '.join(PARAM_KEYS)}"
        raise _bad(f"{path}: {msg}", _MODEL_ERRORS.get(top, "invalid_request")) from exc


def _count_rooms(data: Any) -> int:
    rooms = data.get("rooms") if isinstance(data, dict) else None
    return len(rooms) if isinstance(rooms, list) else 0


def unknown_keys(given: Any, known: Any, jpath: str) -> str | None:
    """The first key of ``given`` that the round trip ``known`` does not have (None: none)."""
    if isinstance(given, dict) and isinstance(known, dict):
        for k, v in given.items():
            if k not in known:
                if v is None:
                    continue
                return f"{jpath}.{k}"
            hit = unknown_keys(v, known[k], f"{jpath}.{k}")
            if hit:
                return hit
    elif isinstance(given, list) and isinstance(known, list) and len(given) == len(known):
        for i, (a, b) in enumerate(zip(given, known, strict=True)):
            hit = unknown_keys(a, b, f"{jpath}[{i}]")
            if hit:
                return hit
    return None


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

    The request model first (structure, ranges, unknown keys), then the room cap (before any
    geometry), then the house / problem, style, formulation and solver parameters. Raises
    :class:`RequestError` (4xx) with a message naming the JSON path of the fault.
    """
    check_model(body, limits)
    n = _count_rooms(body.get("house") if "house" in body else body.get("problem"))
    if n > limits.max_rooms:
        raise _bad(f"{n} rooms exceeds the limit of {limits.max_rooms} rooms", "too_many_rooms")
    if "house" in body:
        from cpscene.house import parse_house

        try:
            house = parse_house(body["house"], source="house")
        except InputError as exc:
            raise _input_error(exc, "house") from exc
        _check_style_string(house.style, "$.house.style", style_root, limits)
        for i, room in enumerate(house.rooms):
            _check_style_string(room.style, f"$.house.rooms[{i}].style", style_root, limits)
    else:
        problem = load_problem(body["problem"])
        hit = unknown_keys(body["problem"], problem.to_json_dict(), "$.problem")
        if hit:
            raise _bad(f"{hit}: unknown key", "invalid_problem")
    _check_style(body.get("style"), limits, style_root)
    _check_formulation(body.get("formulation"))
    norm = normalise_limits(body.get("limits"), limits, default_time_limit_s)
    if "problem" in body and norm.get("mode") in ("joint", "lists"):
        raise _bad(f"$.limits.mode: {norm['mode']!r} needs a house, not a prepared problem",
                   "invalid_limits")
    try:
        make_params(norm)
    except ImportError:
        pass  # solver not installed in this process; the worker will report it
    except (InputError, TypeError, ValueError) as exc:
        raise _bad(f"$.limits: {exc}", "invalid_limits") from exc
    out = {k: body[k] for k in TOP_KEYS if k in body and body[k] is not None}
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

            with Image.open(io.BytesIO(raw), formats=IMAGE_FORMATS) as img:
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
