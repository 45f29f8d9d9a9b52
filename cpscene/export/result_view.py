"""A uniform read-only view of what the exporters need from a solve result.

The exporters take ``(problem, result)``. ``result`` may be

- a :class:`cpscene.solve.Result` (anything with ``to_json_dict()`` and/or the attributes
  ``status``, ``scene``, ``g_exact``, ``certified_lower_bound``, ``gap_abs``, ``gap_rel``,
  ``time_s``),
- the JSON dict of such a result (``Result.to_json_dict()``),
- a bare :class:`cpscene.scene.Scene` (status ``"given"``, no bound).

Whatever the source, the exact objective is recomputed here with
:func:`cpscene.verify.evaluate`, the ground truth, so an export never shows a number the
verifier would not reproduce.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from cpscene.errors import InputError
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.verify import Evaluation, evaluate

#: keys of the result JSON that are reported elsewhere in scene.json (not copied to ``solver``).
_BULKY = ("scene", "evaluation", "problem", "log", "status", "g_exact", "terms", "certified_lower_bound",
          "gap_abs", "gap_rel", "time_s", "objective_exact")


@dataclass(frozen=True)
class ResultView:
    scene: Scene
    evaluation: Evaluation
    status: str
    g_exact: float
    certified_lower_bound: float | None
    gap_abs: float | None
    gap_rel: float | None
    time_s: float | None
    #: solver parameters (``SolveParams`` as a dict) when known.
    params: dict[str, Any] = field(default_factory=dict)
    #: every other scalar / small field of the result JSON (mode, list-stage H, ...).
    solver: dict[str, Any] = field(default_factory=dict)
    #: what the certificate bounds: "G", or "J" (= G - h_weight * H) in joint mode.
    certified_objective: str = "G"
    #: the exact value of the certified objective (equals g_exact for "G").
    objective_exact: float | None = None


def _finite(x: Any) -> float | None:
    if x is None or isinstance(x, bool):
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _plain(value: Any) -> Any:
    """JSON-safe copy (dataclasses, tuples, non-finite floats -> None)."""
    import dataclasses

    if hasattr(value, "to_json_dict"):
        return _plain(value.to_json_dict())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, str | int | bool) or value is None:
        return value
    if hasattr(value, "item"):
        return _plain(value.item())
    return str(value)


def result_json(result: Any) -> dict[str, Any]:
    """The result as a plain dict (``to_json_dict()`` when it has one)."""
    if isinstance(result, Mapping):
        return dict(result)
    if hasattr(result, "to_json_dict"):
        data = result.to_json_dict()
        if isinstance(data, Mapping):
            return dict(data)
    import dataclasses

    if dataclasses.is_dataclass(result) and not isinstance(result, type):
        return {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
    return {}


def _scene_of(result: Any, data: Mapping[str, Any]) -> Scene | None:
    scene = getattr(result, "scene", None) if not isinstance(result, Mapping) else None
    if isinstance(scene, Scene):
        return scene
    raw = data.get("scene")
    if isinstance(raw, Scene):
        return raw
    if isinstance(raw, Mapping):
        try:
            return Scene.from_json_dict(raw)
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"the result's scene is malformed ({exc})", "result.scene") from exc
    return None


def result_scene(result: Any) -> Scene:
    """The :class:`Scene` of ``result`` (a Result, its JSON, or a Scene); InputError when it has none."""
    if isinstance(result, Scene):
        return result
    data = result_json(result)
    scene = _scene_of(result, data)
    if scene is None:
        raise InputError("the result holds no scene to export (status "
                         f"{data.get('status', 'unknown')!r})", "result.scene")
    return scene


#: the last views by (id(problem), id(result)) with both objects: scene.json, the plan and the
#: GLB of one answer re-scored the whole house each (immutable results only, not JSON dicts).
_VIEWS: dict[tuple[int, int], tuple[Problem, Any, ResultView]] = {}


def view(problem: Problem, result: Any) -> ResultView:
    """Normalise ``result`` (Result, its JSON, or a Scene) against ``problem`` (memoised for a
    Result or a Scene: the exporters of one answer share the re-score)."""
    if isinstance(result, Mapping):
        return _view(problem, result)
    key = (id(problem), id(result))
    hit = _VIEWS.get(key)
    if hit is None or hit[0] is not problem or hit[1] is not result:
        if len(_VIEWS) >= 4:
            _VIEWS.clear()
        hit = _VIEWS[key] = (problem, result, _view(problem, result))
    return hit[2]


def _view(problem: Problem, result: Any) -> ResultView:
    if isinstance(result, Scene):
        scene: Scene | None = result
        data: dict[str, Any] = {"status": "given"}
    else:
        data = result_json(result)
        scene = _scene_of(result, data)
    if scene is None:
        raise InputError("the result holds no scene to export (status "
                         f"{data.get('status', 'unknown')!r})", "result.scene")
    ev = evaluate(problem, scene)
    params = data.get("params", data.get("parameters", {}))
    j = _finite(data.get("objective_exact"))
    solver = {k: _plain(v) for k, v in data.items() if k not in _BULKY and k != "params"}
    return ResultView(
        scene=scene,
        evaluation=ev,
        status=str(data.get("status", "unknown")),
        g_exact=ev.g,
        certified_lower_bound=_finite(data.get("certified_lower_bound")),
        gap_abs=_finite(data.get("gap_abs")),
        gap_rel=_finite(data.get("gap_rel")),
        time_s=_finite(data.get("time_s")),
        params=_plain(params) if isinstance(params, Mapping) or hasattr(params, "__dataclass_fields__") else {},
        solver=solver,
        certified_objective="J" if j is not None else "G",
        objective_exact=j if j is not None else ev.g,
    )


__all__ = ["ResultView", "result_json", "result_scene", "view"]
