"""Run one solve request: the function the worker process, Dask tasks and
:func:`cpscene.service.solve_batch` all call.

The solver is :func:`cpscene.solve.solve`. The environment variable ``CPSCENE_SOLVE_FUNC``
(``module:function``, same signature) replaces it; it is a test hook (the service tests use
it to exercise crashes and hangs) and is not meant for production use.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import re
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cpscene.service.request import build_inputs

SOLVE_FUNC_ENV = "CPSCENE_SOLVE_FUNC"


def _solve_func() -> Callable[..., Any]:
    spec = os.environ.get(SOLVE_FUNC_ENV)
    if spec:
        mod, _, name = spec.partition(":")
        return getattr(importlib.import_module(mod), name)  # type: ignore[no-any-return]
    from cpscene.solve import solve

    return solve


def to_jsonable(value: Any) -> Any:
    """Plain JSON values from results, incumbents, scenes (``to_json_dict`` or dataclasses)."""
    if hasattr(value, "to_json_dict"):
        return to_jsonable(value.to_json_dict())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, str | int | float | bool) or value is None:
        return value
    if hasattr(value, "item"):  # numpy scalars
        return to_jsonable(value.item())
    return str(value)


INCUMBENT_FIELDS = ("g_exact", "certified_lower_bound", "gap_abs", "gap_rel", "elapsed_s", "scene")


def incumbent_to_json(inc: Any) -> dict[str, Any]:
    if isinstance(inc, dict):
        data = dict(inc)
    elif hasattr(inc, "to_json_dict"):
        data = inc.to_json_dict()
    else:
        data = {k: getattr(inc, k) for k in INCUMBENT_FIELDS if hasattr(inc, k)}
        for extra in ("terms", "g_surrogate"):
            if hasattr(inc, extra):
                data[extra] = getattr(inc, extra)
    out: dict[str, Any] = to_jsonable(data)
    return out


def run_request(
    request: dict[str, Any],
    on_incumbent: Callable[[dict[str, Any]], None] | None = None,
    stop_event: threading.Event | None = None,
    style_root: Path | None = None,
) -> dict[str, Any]:
    """Solve a validated request; returns ``Result.to_json_dict()``.

    ``on_incumbent`` receives every verified incumbent as a JSON dict; ``stop_event``
    stops the search, keeping the incumbent. Raises what ``solve`` raises.
    """
    solve = _solve_func()
    with tempfile.TemporaryDirectory(prefix="cpscene-job-") as tmp:
        subject, style, formulation, params = build_inputs(request, tmp, style_root)

        def relay(inc: Any) -> None:
            if on_incumbent is not None:
                on_incumbent(incumbent_to_json(inc))

        result = solve(
            subject, style, formulation, params,
            on_incumbent=relay if on_incumbent is not None else None,
            stop_event=stop_event,
        )
    out: dict[str, Any] = to_jsonable(result)
    prepared: Any = getattr(result, "problem", None)
    if "house" in request and "problem" not in out and prepared is not None \
            and hasattr(prepared, "to_json_dict"):
        # the prepared problem of a house request, for the exporters (stored apart from the result)
        out["problem"] = prepared.to_json_dict()
    return out


_ADDRESS = re.compile(r" (?:object )?at 0x[0-9a-fA-F]+")
_TEMP = re.compile(r"[^\s'\"]*cpscene-job-[^\s'\"]*")


def public_error(exc: BaseException) -> str:
    """The message of a refused solve, fit for a client: no temporary paths (an uploaded image
    is named ``the uploaded image``) and no object addresses."""
    text = f"{type(exc).__name__}: {exc}"
    return _ADDRESS.sub("", _TEMP.sub("<uploaded image>", text))


def outcome(result: dict[str, Any]) -> tuple[str, str | None]:
    """Job status and error of a finished solve: ``succeeded`` when the result holds an answer
    (a scene, or the lists of a lists-only solve); else ``failed`` with the reason (the result
    is kept either way)."""
    if result.get("scene") or (result.get("mode") == "lists" and result.get("lists")):
        return "succeeded", None
    status = result.get("status", "unknown")
    if status == "infeasible":
        reasons = "; ".join(str(r) for r in result.get("explanation") or [])
        return "failed", "infeasible: no answer exists" + (f" ({reasons})" if reasons else "")
    return "failed", f"no answer found (solver status {status!r}), e.g. the time limit was too short"


__all__ = ["SOLVE_FUNC_ENV", "incumbent_to_json", "outcome", "public_error", "run_request", "to_jsonable"]
