"""``cpscene lists HOUSE.json [--json] [--formulation F]``: the chosen category list per room."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from cpscene.errors import InputError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "lists",
        help="recommend one category list per room of a house (CP-SAT, H1 + lambda * H2)",
        description="Category-level recommendation of a house: candidate lists per room from "
        "the topic model and the split lists, one chosen per room by CP-SAT maximising "
        "H1 + lambda * H2; see docs/recommendation.md.",
    )
    p.add_argument("house", help="house JSON (cpscene schema or AI2-THOR/ProcTHOR house)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--formulation", help="formulation name or .toml file (default cpscene)")
    p.add_argument("--lambda", dest="lam", type=float, help="override weights.lambda")
    p.add_argument("--time-limit", type=float, default=10.0, help="CP-SAT time limit in seconds")
    from cpscene.commands.solve import add_data_options

    add_data_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cpscene.data.bundle import load_bundle
    from cpscene.formulation import load_formulation
    from cpscene.house import load_house
    from cpscene.models.lists import solve_lists
    from cpscene.prepare import build_list_problem

    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise InputError(f"must be a positive number of seconds, got {args.time_limit!r}", "--time-limit")
    f = load_formulation(args.formulation)
    if args.lam is not None:
        try:
            f = f.replace(**{"weights.lambda": args.lam})
        except InputError as exc:  # the formulation names its own key path; the user typed --lambda
            raise InputError(exc.message, "--lambda") from exc
    house = load_house(args.house)
    lp = build_list_problem(house, f, data=load_bundle(args.catalog, args.corpus, merge=args.merge))
    sol = solve_lists(lp, time_limit=args.time_limit)
    rooms: list[dict[str, Any]] = []
    for r in lp.rooms:
        opt = next(o for o in r.options if o.id == sol.choice[r.room_id])
        rooms.append({
            "room_id": r.room_id,
            "labels": list(r.labels),
            "list_id": opt.id,
            "categories": list(opt.categories),
            "score": opt.score,
            "options": len(r.options),
        })
    out = {
        "house": house.name,
        "formulation": f.name,
        "lambda": f.weights.lam,
        "h2": f.h.h2,
        "rooms": rooms,
        "H1": sol.H1,
        "H2": sol.H2,
        "objective": sol.objective,
        "bound": sol.bound,
        "status": sol.status,
        "certified_status": sol.certified_status,
        "certified_bound": sol.certified_bound,
        "gap_abs": sol.gap_abs,
        "gap_rel": sol.gap_rel,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for entry in rooms:
        print(f"{entry['room_id']} [{'+'.join(entry['labels'])}] {entry['list_id']} (E {entry['score']:.3f}, "
              f"{entry['options']} options): {', '.join(entry['categories'])}")
    print(f"H1 {sol.H1:.4f}  H2 {sol.H2:.4f}  H = H1 + {f.weights.lam:g} * H2 = {sol.objective:.4f}  "
          f"({sol.certified_status}: certified bound on the exact H {sol.certified_bound:.6f}, "
          f"gap {sol.gap_rel:.1e}; CP-SAT {sol.status})")
    return 0
