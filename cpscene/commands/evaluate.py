"""``cpscene evaluate SCENE.json... [--house HOUSE.json] [--style S] [--json]``.

Designer-facing quality of answers, independent of the objective G (``docs/evaluation.md``):
size-variant conflicts, counts over the corpus maximum, identical lists of same-type rooms,
occupation z-scores, palette fidelity and material consistency, per room and in total.

A ``scene.json`` written by ``cpscene solve`` carries the rooms' labels, areas and target
palettes; a bare scene (``instances/solutions/*.scene.json``) needs ``--house``.
Exit code: 0, or 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from cpscene.commands.verify import _read_json

#: total metrics printed in the text summary, with their format.
SUMMARY: tuple[tuple[str, str], ...] = (
    ("variant_conflicts", "{}"),
    ("over_corpus_max", "{}"),
    ("identical_same_type_pairs", "{}"),
    ("same_type_pairs", "{}"),
    ("same_type_jaccard_mean", "{:.3f}"),
    ("occupation_abs_z_mean", "{:.2f}"),
    ("palette_de00_mean", "{:.1f}"),
    ("palette_off_area", "{:.3f}"),
    ("target_coverage_de00_mean", "{:.1f}"),
    ("same_finish_share", "{:.3f}"),
    ("group_same_finish_share", "{:.3f}"),
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="designer-facing quality metrics of scenes (not G)",
        description="Quality metrics of SCENE.json files, independent of G (docs/evaluation.md).",
    )
    p.add_argument("scenes", metavar="SCENE.json", nargs="+", help="scene.json of cpscene solve, or a bare scene")
    p.add_argument("--house", default=None, metavar="HOUSE.json",
                   help="the house (needed for a bare scene; overrides the rooms a scene.json carries)")
    p.add_argument("--style", default=None, help="style of the target palettes with --house (default: the "
                   "style the scene.json records, else the house's own)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.set_defaults(func=run)


def _fmt(value: Any, spec: str) -> str:
    return "n/a" if value is None else spec.format(value)


def run(args: argparse.Namespace) -> int:
    from cpscene.evaluate import evaluate_scene

    house = None
    if args.house is not None:
        from cpscene.house import load_house

        house = load_house(args.house)
    out: dict[str, Any] = {}
    for path in args.scenes:
        out[path] = evaluate_scene(_read_json(path), house, style=args.style)
    if args.json:
        print(json.dumps(out if len(out) > 1 else next(iter(out.values())), indent=2, sort_keys=True))
        return 0
    for path, q in out.items():
        t = q["total"]
        print(f"{path}: {t['rooms']} rooms")
        for key, spec in SUMMARY:
            print(f"  {key}: {_fmt(t[key], spec)}")
        for rid, r in q["rooms"].items():
            flags = [f"{a}+{b}" for a, b in r["variant_conflicts"]]
            flags += [f"{o['category']} x{o['count']} > {o['corpus_max']}" for o in r["over_corpus_max"]]
            if r["identical_to"]:
                flags.append("same list as " + ", ".join(r["identical_to"]))
            if flags:
                print(f"  {rid}: " + "; ".join(flags))
    return 0
