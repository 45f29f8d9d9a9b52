"""Scene quality of cpscene's answers (the table of ``docs/evaluation.md``).

Run from the repository root::

    python docs/eval_quality.py plans DIR                       # the 20 outside floor plans
    python docs/eval_quality.py solve DIR/default [--lambda L]   # solve suite + examples + outside
    python docs/eval_quality.py table DIR/default DIR/lambda0 ...
    python docs/eval_quality.py lists --plans DIR [--lambda L]   # the list stage alone

``plans`` writes 20 floor plans that the suite does not contain: the suite generator's guillotine
layouts (``instances/generate.py``) with seeds ``seed_of(9, k)`` (family index 9 is unused by the
suite's seven families), 5-12 rooms each, 2-4 bedrooms and 1-3 bathrooms, plus a living area, a
kitchen and 0-3 further rooms (study, dining room, study-bedroom).

``solve`` solves every house of the suite's feasible families, the examples and the outside plans
(``--plans DIR``) with the ``cpscene`` formulation (``--lambda`` overrides ``weights.lambda``),
1 worker, seed 0 and ``--time-limit`` seconds, and writes ``NAME.scene.json`` (the bare scene)
next to ``index.json`` (house file per scene). It uses only ``cpscene.solve``, so a checkout of an
earlier version (``PYTHONPATH=that/checkout``) produces the "before" scenes the same way.

``table`` scores every scene with :func:`cpscene.evaluate_scene` (the version on the path) and
prints one markdown row per folder.
"""

from __future__ import annotations

import argparse
import itertools
import json
import random
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "instances"))

import generate as gen  # noqa: E402  (instances/generate.py)

OUTSIDE_FAMILY_INDEX = 9
OUTSIDE_COUNT = 20
SUITE_FAMILIES = ("s", "m", "l", "xl", "multilabel", "tight")
DEFAULT_STYLE = "sample:coffee"


def outside_plan(k: int) -> gen.Plan:
    rng = random.Random(gen.seed_of(OUTSIDE_FAMILY_INDEX, k))
    n = rng.randint(5, 12)
    n_bed = rng.randint(2, min(4, n - 3))
    n_bath = rng.randint(1, min(3, n - 2 - n_bed))
    specs = [
        gen.spec(rng, "living", rng.choice([("living_room",), ("living_room", "dining_room")])),
        gen.spec(rng, "kitchen", rng.choice([("kitchen",), ("kitchen", "dining_room")])),
    ]
    specs += [gen.spec(rng, f"bathroom_{i + 1}", ("bathroom",)) for i in range(n_bath)]
    specs += [gen.spec(rng, f"bedroom_{i + 1}", ("bedroom",)) for i in range(n_bed)]
    extras = [("study",), ("dining_room",), ("study", "bedroom")]
    for i in range(n - len(specs)):
        labs = rng.choice(extras)
        specs.append(gen.spec(rng, f"{'_'.join(labs)}_{i + 1}", labs))
    cells = gen.layout(rng, specs, l_shape=rng.random() < 0.5, hall=round(rng.uniform(3.0, 9.0), 1),
                       ext_of="living" if rng.random() < 0.3 else None)
    return gen.Plan(f"out{k + 1:02d}", f"sample:{rng.choice(gen.STYLES)}", cells)


def cmd_plans(args: argparse.Namespace) -> int:
    from cpscene.house import parse_house
    from cpscene.io import atomic_write_text

    out = Path(args.dir)
    out.mkdir(parents=True, exist_ok=True)
    for k in range(OUTSIDE_COUNT):
        plan = outside_plan(k)
        text = gen.dumps(gen.plan_to_json(plan))
        parse_house(json.loads(text))
        atomic_write_text(out / f"{plan.name}.json", text)
    print(f"{OUTSIDE_COUNT} plans in {out}")
    return 0


def houses(plans: str | None) -> list[tuple[str, Path]]:
    out = []
    for fam in SUITE_FAMILIES:
        out += [(fam, p) for p in sorted((ROOT / "instances" / fam).glob("*.json"))]
    out += [("examples", p) for p in sorted((ROOT / "instances" / "examples").glob("*.json"))]
    if plans:
        out += [("outside", p) for p in sorted(Path(plans).glob("*.json"))]
    return out


def cmd_solve(args: argparse.Namespace) -> int:
    from cpscene.formulation import load_formulation
    from cpscene.house import load_house
    from cpscene.solve import SolveParams, solve

    form = load_formulation(args.formulation)
    if args.lam is not None:
        form = form.replace(**{"weights.lambda": args.lam})
    out = Path(args.dir)
    out.mkdir(parents=True, exist_ok=True)
    index: dict[str, Any] = {}
    for fam, path in houses(args.plans):
        if args.only and path.stem not in args.only:
            continue
        house = load_house(path)
        t0 = time.perf_counter()
        # a house without a style of its own (two examples) gets the demo's sample:coffee
        res = solve(house, style=house.style or DEFAULT_STYLE, formulation=form,
                    params=SolveParams(time_limit_s=args.time_limit, workers=1, seed=0))
        entry = {"family": fam, "house": str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path),
                 "style": house.style or DEFAULT_STYLE, "status": res.status, "wall_s": round(time.perf_counter() - t0, 1),
                 "list_status": (res.lists or {}).get("status")}
        if res.scene is not None:
            (out / f"{house.name}.scene.json").write_text(json.dumps(res.scene.to_json_dict(), indent=1) + "\n")
            entry["scene"] = f"{house.name}.scene.json"
        index[house.name] = entry
        (out / "index.json").write_text(json.dumps(index, indent=1, sort_keys=True) + "\n")
        print(house.name, entry["status"], entry["wall_s"], flush=True)
    return 0


def score_folder(folder: Path) -> dict[str, Any]:
    from cpscene import evaluate_scene
    from cpscene.house import load_house
    from cpscene.scene import Scene

    index = json.loads((folder / "index.json").read_text())
    per_group: dict[str, dict[str, float]] = {}
    for _name, entry in sorted(index.items()):
        if "scene" not in entry:
            continue
        house_path = Path(entry["house"])
        house = load_house(house_path if house_path.is_absolute() else ROOT / house_path)
        scene = Scene.from_json_dict(json.loads((folder / entry["scene"]).read_text()))
        full = evaluate_scene(scene, house, style=entry.get("style"))
        q = full["total"]
        group = "outside" if entry["family"] == "outside" else "suite + examples"
        for g in (group, "all"):
            acc = per_group.setdefault(g, {"houses": 0, "rooms": 0, "variant_conflicts": 0, "over_corpus_max": 0,
                                           "identical_same_type_pairs": 0, "same_type_pairs": 0, "by_type": {}})
            acc["houses"] += 1
            acc["rooms"] += q["rooms"]
            for k in ("variant_conflicts", "over_corpus_max", "identical_same_type_pairs", "same_type_pairs"):
                acc[k] += q[k]
            rooms = full["rooms"]
            identical = {tuple(p) for p in q["identical_pairs"]}
            for a, b in itertools.combinations(list(rooms), 2):
                shared = sorted(set(rooms[a]["labels"]) & set(rooms[b]["labels"]))
                if shared:
                    row = acc["by_type"].setdefault("+".join(shared), [0, 0])
                    row[0] += int((a, b) in identical)
                    row[1] += 1
    return per_group


def cmd_table(args: argparse.Namespace) -> int:
    print("| answers | houses | rooms | variant conflicts | over corpus max | identical same-type pairs |")
    print("|---|---|---|---|---|---|")
    scored = {d: score_folder(Path(d)) for d in args.dirs}
    for d, groups in scored.items():
        for group, acc in groups.items():
            pairs = acc["same_type_pairs"]
            share = 100.0 * acc["identical_same_type_pairs"] / pairs if pairs else 0.0
            print(f"| {Path(d).name}: {group} | {acc['houses']} | {acc['rooms']} | {acc['variant_conflicts']} | "
                  f"{acc['over_corpus_max']} | {acc['identical_same_type_pairs']} / {pairs} ({share:.0f} %) |")
    print()
    print("identical / same-type pairs by shared labels:")
    print()
    types = sorted({t for groups in scored.values() for acc in groups.values() for t in acc["by_type"]})
    print("| answers | " + " | ".join(types) + " |")
    print("|---|" + "---|" * len(types))
    for d, groups in scored.items():
        for group, acc in groups.items():
            if group == "all":
                continue
            cells = [("{} / {}".format(*acc["by_type"][t]) if t in acc["by_type"] else "-") for t in types]
            print(f"| {Path(d).name}: {group} | " + " | ".join(cells) + " |")
    return 0


def cmd_lists(args: argparse.Namespace) -> int:
    """The list stage alone (no instance stage): identical category lists of same-type pairs,
    in total and by the labels the two rooms share, and the houses whose list stage is not
    proven optimal on the exact H within the time limit."""
    from cpscene.formulation import load_formulation
    from cpscene.house import load_house
    from cpscene.models.lists import solve_lists
    from cpscene.prepare import build_list_problem

    form = load_formulation(args.formulation)
    if args.lam is not None:
        form = form.replace(**{"weights.lambda": args.lam})
    acc: dict[str, list[int]] = {}
    by_type: dict[str, dict[str, list[int]]] = {}
    unproven: list[str] = []
    for fam, path in houses(args.plans):
        group = "outside" if fam == "outside" else "suite + examples"
        lp = build_list_problem(load_house(path), form)
        sol = solve_lists(lp, time_limit=args.time_limit)
        if sol.certified_status != "proven_optimal":
            unproven.append(f"{lp.name} ({len(lp.rooms)} rooms, gap {sol.gap_rel:.2g})")
        for a, b in itertools.combinations(lp.rooms, 2):
            shared = sorted(set(a.labels) & set(b.labels))
            if shared:
                same = int(set(sol.categories[a.room_id]) == set(sol.categories[b.room_id]))
                for row in (acc.setdefault(group, [0, 0]), by_type.setdefault(group, {}).setdefault("+".join(shared), [0, 0])):
                    row[0] += same
                    row[1] += 1
    for group, (same, pairs) in acc.items():
        print(f"{form.name}, lambda {form.weights.lam:g}, {group}: {same} / {pairs} identical lists "
              f"({100.0 * same / pairs:.0f} %); by shared labels: "
              + ", ".join(f"{t} {a} / {b}" for t, (a, b) in sorted(by_type[group].items())))
    print(f"not proven optimal in {args.time_limit:g} s: {', '.join(unproven) or 'none'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("plans")
    p.add_argument("dir")
    p.set_defaults(func=cmd_plans)
    p = sub.add_parser("solve")
    p.add_argument("dir")
    p.add_argument("--plans", default=None, help="folder of the outside plans (from `plans`)")
    p.add_argument("--lambda", dest="lam", type=float, default=None)
    p.add_argument("--time-limit", type=float, default=5.0)
    p.add_argument("--only", nargs="*", default=None)
    p.add_argument("--formulation", default="cpscene", help="formulation name or TOML file")
    p.set_defaults(func=cmd_solve)
    p = sub.add_parser("lists")
    p.add_argument("--plans", default=None)
    p.add_argument("--lambda", dest="lam", type=float, default=None)
    p.add_argument("--time-limit", type=float, default=10.0)
    p.add_argument("--formulation", default="cpscene", help="formulation name or TOML file")
    p.set_defaults(func=cmd_lists)
    p = sub.add_parser("table")
    p.add_argument("dirs", nargs="+")
    p.set_defaults(func=cmd_table)
    args = ap.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
