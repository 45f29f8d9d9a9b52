"""``cpscene verify HOUSE_OR_PROBLEM.json SCENE.json [--formulation F] [--catalog C] [--corpus C] [--json]``.

Re-scores a scene with the exact objective of ``docs/formulation.md`` and lists every violated
hard constraint. The first file is either a prepared Problem JSON (``Problem.to_json_dict``;
recognised by ``rooms`` whose entries have ``categories``) or a house file, from which the
problem of the scene's lists is rebuilt (``cpscene.prepare.build_problem_for_scene``).

When SCENE.json records claims (a ``scene.json`` written by ``cpscene solve``, or the
``--json`` result of a solve), every claim is checked against the re-score
(:func:`cpscene.certificate.check_claims`): the recorded G and terms, the feasibility, the
certified lower bound (not above the exact value), the gaps (the formula of
``cpscene.certificate.GAP_FORMULA``) and the status (``proven_optimal`` needs the relative gap
within the recorded tolerance). The formulation defaults to the one the document records.

Exit code: 0 when the scene is feasible and every recorded claim holds, 3 when it violates a hard
constraint, 4 when a recorded claim does not hold (each is named), 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from cpscene.errors import InputError

EXIT_VIOLATIONS = 3
EXIT_FALSE_CLAIM = 4


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "verify",
        help="score a scene exactly and check its hard constraints",
        description="Score SCENE.json with the exact objective G (docs/formulation.md) and list "
        "every violated hard constraint; check every claim the file records (G, terms, status, certified "
        "bound, gaps). Exit code 0: feasible and every claim holds; 3: violations; 4: a false claim.",
    )
    p.add_argument("problem", metavar="HOUSE_OR_PROBLEM.json", help="a house file or a prepared problem JSON")
    p.add_argument("scene", metavar="SCENE.json", help="the scene to verify")
    p.add_argument("--formulation", "-f", default=None,
                   help="formulation name or .toml path (default: the problem's own, else the one "
                        "the scene.json records, else cpscene)")
    p.add_argument("--style", default=None,
                   help="style of a house file's target palettes (image, sample:NAME); default: the style "
                        "the scene.json records, else the house's own")
    from cpscene.commands.solve import add_data_options

    add_data_options(p)
    p.add_argument("--json", action="store_true", help="print the evaluation as JSON")
    from cpscene.commands.solve import add_units_option

    add_units_option(p)
    p.set_defaults(func=run)


def _read_json(path: str) -> Any:
    from cpscene.io import read_user_json

    return read_user_json(path)


def is_problem_json(data: Any) -> bool:
    rooms = data.get("rooms") if isinstance(data, dict) else None
    return isinstance(rooms, list) and bool(rooms) and all(isinstance(r, dict) and "categories" in r for r in rooms)


def load_problem_and_scene(
    problem_path: str, scene_path: str, formulation: str | None, style: str | None = None,
    bundle: Any = None, units: str | None = None,
) -> tuple[Any, Any]:
    """The problem and the scene; a house file is prepared with ``bundle`` (a DataBundle,
    default the packaged data), which should be the data the scene.json records."""
    problem, scene, _ = load_with_claims(problem_path, scene_path, formulation, style, bundle, units)
    return problem, scene


def load_with_claims(
    problem_path: str, scene_path: str, formulation: str | None, style: str | None = None,
    bundle: Any = None, units: str | None = None,
) -> tuple[Any, Any, Any]:
    """(problem, scene, the scene file's JSON)."""
    import dataclasses

    from cpscene.formulation import load_formulation
    from cpscene.problem import Problem
    from cpscene.scene import Scene

    scene_data = _read_json(scene_path)
    try:
        scene = Scene.from_json_dict(scene_data)
    except InputError as exc:
        raise InputError(f"not a scene JSON: {exc}", scene_path) from exc
    data = _read_json(problem_path)
    if is_problem_json(data):
        try:
            problem = Problem.from_json_dict(data)
        except InputError as exc:
            raise InputError(f"not a problem JSON: {exc}", problem_path) from exc
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise InputError(f"not a problem JSON ({type(exc).__name__}: {exc})", problem_path) from exc
        if formulation is not None:
            problem = dataclasses.replace(problem, formulation=load_formulation(formulation))
        return problem, scene, scene_data
    try:
        from cpscene.prepare import build_problem_for_scene
    except ImportError as exc:
        raise InputError(
            "verifying against a house file needs cpscene.prepare.build_problem_for_scene, which is "
            "not available in this build; pass a prepared problem JSON instead",
            problem_path,
        ) from exc
    from pathlib import Path

    from cpscene.house import parse_house

    house = parse_house(data, source=problem_path, default_name=Path(problem_path).stem, units=units)
    recorded_status = scene_data.get("house", {}).get("status") if isinstance(scene_data, dict) else None
    if recorded_status == "partial":
        # a partial answer furnishes a house of the rooms it lists (the others are named in it)
        house = dataclasses.replace(house, rooms=tuple(r for r in house.rooms if scene.room(r.id) is not None))
    form = load_formulation(formulation) if formulation is not None else recorded_formulation(scene_data, scene_path)
    if style is None:
        # a scene.json written by `cpscene solve` records the style it was solved against
        recorded = scene_data.get("house", {}).get("style") if isinstance(scene_data, dict) else None
        style = recorded if isinstance(recorded, str) else None
    _check_recorded_data(scene_data, bundle, scene_path)
    problem = build_problem_for_scene(house, scene, form, style=style, data=bundle)
    return problem, scene, scene_data


def _check_recorded_data(scene_data: Any, bundle: Any, scene_path: str) -> None:
    """Warn when the scene.json records other data than the scene is verified against."""
    from cpscene.data.bundle import packaged_data
    from cpscene.log import logger

    recorded = scene_data.get("data") if isinstance(scene_data, dict) else None
    if not isinstance(recorded, dict) or "fingerprint" not in recorded:
        return
    bundle = bundle or packaged_data()
    if recorded["fingerprint"] != bundle.fingerprint():
        files = ", ".join(f"--{s.get('kind')} {s.get('path')}" for s in recorded.get("user", []) if isinstance(s, dict))
        logger.warning("%s was prepared with other data (%s); verify with the same files: %s", scene_path,
                       recorded.get("mode"), files or "the packaged data (no --catalog / --corpus)")


def recorded_formulation(scene_data: Any, where: str) -> Any:
    """The formulation a scene.json written by ``cpscene solve`` records
    (``house.formulation_values``, every weight and variant), else the default ``cpscene``."""
    from cpscene.formulation import Formulation, load_formulation

    house = scene_data.get("house") if isinstance(scene_data, dict) else None
    values = house.get("formulation_values") if isinstance(house, dict) else None
    if isinstance(values, dict):
        try:
            return Formulation.from_dict(values, f"{where}: house.formulation_values")
        except InputError as exc:
            raise InputError(f"the scene's recorded formulation is not valid: {exc}", where) from exc
    return load_formulation(None)


def format_evaluation(ev: Any) -> str:
    lines = [f"G = {ev.g:.9g}   ({'feasible' if ev.feasible else 'INFEASIBLE'}, formulation {ev.formulation})"]
    t = ev.terms
    for k in ("1", "2", "3"):
        lines.append(f"  G{k} = {t['G' + k]:.9g}   mu{k}*G{k} = {t[f'mu{k}*G{k}']:.9g}")
    lines.append("rooms:")
    for rid, r in ev.rooms.items():
        g3 = "-" if r.g3 is None else f"{r.g3:.6g}"
        lines.append(
            f"  {rid}: occupation {r.occupation:.4f} (deviation {r.deviation:+.4f}) g1 {r.g1:.6g} | "
            f"g2 {r.g2:.6g} | D {r.palette_distance:.6g} g3 {g3} | colours {', '.join(r.used_finishes) or '-'}"
        )
    if ev.violations:
        lines.append(f"violations ({len(ev.violations)}):")
        for v in ev.violations:
            lines.append(f"  {v.room_id}: {v.code}: {v.message}")
    else:
        lines.append("violations: none")
    return "\n".join(lines)


def format_claims(claims: list[Any]) -> str:
    if not claims:
        return "claims: none recorded (a bare scene)"
    false = [c for c in claims if not c.holds]
    lines = [f"claims: {len(claims) - len(false)} of {len(claims)} hold"]
    for c in false:
        lines.append(f"  FALSE {c.name}: {c.message}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from cpscene.certificate import check_claims, recorded_claims
    from cpscene.data.bundle import load_bundle
    from cpscene.verify import evaluate

    bundle = load_bundle(args.catalog, args.corpus, merge=args.merge)
    problem, scene, scene_data = load_with_claims(args.problem, args.scene, args.formulation, args.style, bundle,
                                                  getattr(args, "units", None))
    ev = evaluate(problem, scene)
    recorded = recorded_claims(scene_data) if isinstance(scene_data, dict) else None
    claims = check_claims(recorded, ev.g, ev.terms, ev.feasible) if recorded is not None else []
    if args.json:
        data = ev.to_json_dict()
        data["claims"] = [{"name": c.name, "holds": c.holds, "message": c.message} for c in claims]
        print(json.dumps(data, indent=2, sort_keys=True))
    else:
        print(format_evaluation(ev))
        print(format_claims(claims))
    if not ev.feasible:
        return EXIT_VIOLATIONS
    return EXIT_FALSE_CLAIM if any(not c.holds for c in claims) else 0
