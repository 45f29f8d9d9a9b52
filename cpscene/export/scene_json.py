"""``scene.json``: the answer with everything needed to read, check and reuse it.

The document follows ``cpscene/export/scene.schema.json`` (JSON Schema draft 2020-12,
``SCENE_DOCUMENT_VERSION``). Its ``rooms[*]`` entries are also valid
:class:`cpscene.scene.RoomScene` JSON (``room_id``, ``list_id``, ``placements`` with
``category``, ``theta``, ``instance_id``, ``finishes``), so ``cpscene verify HOUSE.json
scene.json`` re-scores an exported file directly. All other keys add information:

- ``data``: the data the answer was prepared with (packaged and user files with their sha256);
- ``house``: exact G and its terms (recomputed by :func:`cpscene.verify.evaluate`), the
  certified lower bound, the gaps, the status, the feasibility and violations, the formulation
  (name and every value), the solver parameters and the other fields of the solver result;
- per room: labels, area, polygon, the chosen list, per-room shares of G1/G2/G3, occupation,
  palette distance, target palette and achieved palette (colours as hex, sRGB and HSV);
- per placement: the instance's footprint, each part's finish with its colour, and the
  position and rotation of every copy (``cpscene.export.layout``: the layout stage's pose in an
  arranged room, else the indicative packing); an arranged room also carries its
  ``arrangement`` and ``poses`` (the ``RoomScene`` fields, so ``cpscene verify`` re-checks them).
"""

from __future__ import annotations

import json
import platform
from importlib import resources
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from cpscene.export.layout import FinishInfo, RoomLayout, arrange, finish_infos, hex_of
from cpscene.export.result_view import ResultView, view
from cpscene.problem import Colour, Problem, RoomProblem

SCENE_DOCUMENT_VERSION = "1.0"
SCHEMA_ID = "urn:cpscene:scene-document:1.0"


def colour_json(c: Colour, *, weight: bool = False) -> dict[str, Any]:
    d: dict[str, Any] = {
        "hex": hex_of(c.rgb),
        "rgb": [round(x, 6) for x in c.rgb],
        "hsv": [round(x, 6) for x in c.hsv],
    }
    if weight:
        d["weight"] = round(c.weight, 6)
    return d


def _finish_json(f: FinishInfo) -> dict[str, Any]:
    d: dict[str, Any] = {"class": f.cls, "finish": f.name, "tone": f.tone}
    if f.colour is not None:
        d.update(colour_json(f.colour))
    else:
        d.update({"hex": None, "rgb": None, "hsv": None})
    return d


def versions() -> dict[str, str]:
    def v(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "unknown"

    from cpscene import __version__

    return {"cpscene": __version__, "ortools": v("ortools"), "python": platform.python_version()}


def _room_json(room: RoomProblem, rv: ResultView, layout: RoomLayout) -> dict[str, Any]:
    ev = rv.evaluation.rooms.get(room.room_id)
    rs = rv.scene.room(room.room_id)
    finishes_by_name = {f.name: f for fs in room.finishes.values() for f in fs}
    placements = []
    for slot in room.categories:
        p = rs.placement(slot.category) if rs else None
        theta = p.theta if p else 0
        inst_id = p.instance_id if p else None
        inst = next((i for i in slot.instances if i.id == inst_id), None)
        entry: dict[str, Any] = {
            "category": slot.category,
            "theta": theta,
            "theta_bounds": [slot.theta_min, slot.theta_max],
            "instance_id": inst_id if theta > 0 else None,
            "finishes": dict(sorted((p.finishes if p else {}).items())),
        }
        if inst is not None and theta > 0 and p is not None:
            entry["footprint"] = {
                "width": inst.width,
                "depth": inst.depth,
                "height": inst.height,
                "floor": inst.floor,
                "area_m2": round(inst.area, 6),
            }
            infos = finish_infos(room, inst, dict(p.finishes))
            entry["parts"] = [_finish_json(f) for f in infos]
            entry["main_finish"] = infos[0].name if infos else None
            entry["copies"] = [
                {"copy": it.copy, "x": it.x, "y": it.y, "rotated": it.rotated, "fits": it.fits,
                 "rotation": it.rotation, "elevation": it.elevation}
                for it in layout.items
                if it.category == slot.category
            ]
        placements.append(entry)
    achieved = []
    if ev is not None:
        for name in ev.used_finishes:
            f = finishes_by_name.get(name)
            if f is not None:
                achieved.append({"finish": name, "class": f.cls, **colour_json(f.colour)})
    out: dict[str, Any] = {
        "room_id": room.room_id,
        "labels": list(room.labels),
        "list_id": rs.list_id if rs and rs.list_id else room.list_id,
        "area_m2": round(room.area, 6),
        "polygon": [[round(x, 6), round(y, 6)] for x, y in room.polygon],
        "required": list(room.required),
        "forbidden": list(room.forbidden),
        "placements": placements,
        **({"arrangement": rs.arrangement,
            "poses": [{"category": q.category, "copy": q.copy, "instance_id": q.instance_id, "x": q.x, "y": q.y,
                       "rotation": q.rotation, "support": q.support, "elevation": q.elevation} for q in rs.poses]}
           if rs is not None and (rs.poses or rs.arrangement != "none") else {}),
        **({"fixture_step": rs.fixture_step} if rs is not None and rs.fixture_step else {}),
        "target_palette": [colour_json(c, weight=True) for c in room.target_palette],
        "target_source": dict(room.palette_source),
        "achieved_palette": achieved,
    }
    if ev is not None:
        out["objective"] = {
            "g1": ev.g1,
            "g2": ev.g2,
            "g3": ev.g3,
            "occupation": ev.occupation,
            "delta": room.delta,
            "deviation": ev.deviation,
            "palette_distance": ev.palette_distance,
            "palette_fidelity": ev.palette_fidelity,
            "target_distances": list(ev.target_distances),
            "pair_costs": dict(sorted(ev.pair_costs.items())),
        }
        if ev.room_palette:  # g3.matching = "extracted": the palette extracted from the room
            out["objective"]["room_palette"] = [list(c) for c in ev.room_palette]
    return out


def scene_document(
    problem: Problem, result: Any, *, params: dict[str, Any] | None = None, style: str | None = None,
    data: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``scene.json`` document of ``result`` (a Result, its JSON, or a Scene) on ``problem``.

    ``style`` is the style reference the target palettes came from (an image path or
    ``sample:NAME``), recorded for reproduction; the palettes themselves are in every room.
    ``data`` is the provenance of the data the problem was prepared with
    (:meth:`cpscene.data.bundle.DataBundle.provenance`; default: the packaged data's).
    """
    if data is None:
        from cpscene.data.bundle import packaged_data

        data = packaged_data().provenance()
    rv = view(problem, result)
    layouts = arrange(problem, rv.scene)
    ev = rv.evaluation
    house: dict[str, Any] = {
        "name": problem.name,
        "style": style,
        "status": rv.status,
        "g": ev.g,
        "terms": dict(ev.terms),
        "certified_objective": rv.certified_objective,
        "objective_exact": rv.objective_exact,
        "certified_lower_bound": rv.certified_lower_bound,
        "gap_abs": rv.gap_abs,
        "gap_rel": rv.gap_rel,
        "time_s": rv.time_s,
        "feasible": ev.feasible,
        "violations": [{"room_id": v.room_id, "code": v.code, "message": v.message} for v in ev.violations],
        "formulation": problem.formulation.name,
        "formulation_values": problem.formulation.to_dict(),
        "parameters": dict(params) if params is not None else dict(rv.params),
        "solver": rv.solver,
    }
    return {
        "$schema": SCHEMA_ID,
        "schema_version": SCENE_DOCUMENT_VERSION,
        "generator": versions(),
        "arrangement": ("solved" if layouts and all(lay.arranged for lay in layouts.values())
                        else "partial" if any(lay.arranged for lay in layouts.values()) else "indicative"),
        "house": house,
        "data": data,
        "rooms": [_room_json(room, rv, layouts[room.room_id]) for room in problem.rooms],
    }


def scene_json(
    problem: Problem, result: Any, *, params: dict[str, Any] | None = None, style: str | None = None,
    data: dict[str, Any] | None = None,
) -> bytes:
    """``scene.json`` as UTF-8 bytes (indented, keys in a stable order)."""
    doc = scene_document(problem, result, params=params, style=style, data=data)
    return (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode("utf-8")


def load_schema() -> dict[str, Any]:
    """The JSON Schema of ``scene.json`` (``cpscene/export/scene.schema.json``)."""
    from cpscene.errors import DataError

    try:
        text = resources.files("cpscene.export").joinpath("scene.schema.json").read_text(encoding="utf-8")
    except (FileNotFoundError, OSError) as exc:
        raise DataError("cpscene/export/scene.schema.json is missing from this installation "
                        "(package data 'export/*.json')") from exc
    data: dict[str, Any] = json.loads(text)
    return data


__all__ = [
    "SCENE_DOCUMENT_VERSION",
    "SCHEMA_ID",
    "colour_json",
    "load_schema",
    "scene_document",
    "scene_json",
    "versions",
]
