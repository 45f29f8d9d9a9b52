"""``cpscene topics``: the L-LDA category distributions per room type.

- ``cpscene topics [--json] [--top N] [--plot FILE.png|FILE.svg]``:
  ``{"room_types": [...], "p": {room_type: {category: probability}}}``
- ``cpscene topics evaluate [--json]``: room-type prediction figures (k-fold on iTHOR,
  anchor-removed RoboTHOR by layout).
- ``cpscene topics lists [--json] [--formulation F]``: substitute pairs and split lists.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from cpscene.errors import InputError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "topics",
        help="L-LDA category probabilities per room type (and their evaluation)",
        description="Category probabilities p(category | room type) of the Labeled LDA model "
        "trained on the packaged corpus; see docs/recommendation.md.",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--top", type=int, default=8, help="categories per room type in text/plot output")
    p.add_argument("--plot", metavar="FILE", help="bar charts to FILE.png or FILE.svg")
    p.set_defaults(func=run)
    sub = p.add_subparsers(dest="topics_command", metavar="SUBCOMMAND")
    e = sub.add_parser("evaluate", help="room-type prediction accuracy and F1")
    e.add_argument("--json", action="store_true", help="print JSON")
    e.add_argument("--folds", type=int, default=5, help="number of folds (default 5)")
    e.set_defaults(func=run_evaluate)
    li = sub.add_parser("lists", help="substitute pairs and the split lists per room type")
    li.add_argument("--json", action="store_true", help="print JSON")
    li.add_argument("--formulation", help="formulation name or .toml file")
    li.set_defaults(func=run_lists)


def run(args: argparse.Namespace) -> int:
    from cpscene.topics import topic_table

    if args.top < 1:
        raise InputError("--top must be at least 1", "--top")
    table = topic_table()
    p = {
        t: dict(sorted(table.p[t].items(), key=lambda kv: (-kv[1], kv[0])))
        for t in table.labels
    }
    if args.plot:
        plot(p, args.plot, args.top)
    if args.json:
        print(json.dumps({"room_types": list(table.labels), "p": p}, indent=2))
    else:
        for t, dist in p.items():
            items = list(dist.items())[: args.top]
            print(f"{t}: " + ", ".join(f"{c} {v:.3f}" for c, v in items))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0


def run_evaluate(args: argparse.Namespace) -> int:
    from cpscene.topics import evaluate

    if args.folds < 2:
        raise InputError("--folds must be at least 2", "--folds")
    res = evaluate(folds=args.folds)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"iTHOR {res['ithor_kfold']['folds']}-fold accuracy: {res['ithor_kfold_accuracy']:.3f} "
          f"over {res['ithor_kfold']['rooms']} rooms")
    for t, v in res["ithor_kfold"]["per_type"].items():
        print(f"  {t}: {v:.3f}")
    rb = res["robothor"]
    print(f"RoboTHOR (anchors removed, {rb['split']}, threshold {rb['threshold']}): "
          f"micro F1 {rb['micro_f1']:.3f} (P {rb['micro_precision']:.3f}, R {rb['micro_recall']:.3f}) "
          f"over {rb['rooms']} apartments")
    for t, v in rb["per_label"].items():
        print(f"  {t}: P {v['precision']:.3f} R {v['recall']:.3f} F1 {v['f1']:.3f} (support {v['support']})")
    return 0


def run_lists(args: argparse.Namespace) -> int:
    from cpscene.formulation import load_formulation
    from cpscene.lists import category_model, split_report

    f = load_formulation(args.formulation)
    rep = split_report(category_model(f), f.lists.max_cooccurrence)
    rep["similarity_threshold"] = f.lists.similarity_threshold
    rep["max_cooccurrence"] = f.lists.max_cooccurrence
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(f"substitutes ({rep['similarity_method']}, threshold {f.lists.similarity_threshold}, "
          f"max co-occurrence {f.lists.max_cooccurrence}):")
    for s in rep["substitutes"]:
        print(f"  {s['a']} / {s['b']}: GloVe {s['cosine']:.3f}, PPMI-SVD {s['ppmi_svd_cosine']:.3f}, "
              f"co-occurrence {s['cooccurrence']:.3f}")
    print("sibling pairs (GloVe cosine, PPMI-SVD cosine, co-occurrence share):")
    for s in rep["siblings"]:
        print(f"  {s['a']} / {s['b']}: {s['cosine']:.3f}, {s['ppmi_svd_cosine']:.3f}, {s['cooccurrence']:.3f}")
    print(f"GloVe-closest pairs with co-occurrence share <= {f.lists.max_cooccurrence}:")
    for s in rep["glove_closest_low_cooccurrence"]:
        print(f"  {s['a']} / {s['b']}: {s['cosine']:.3f}, {s['ppmi_svd_cosine']:.3f}, {s['cooccurrence']:.3f}")
    for t, variants in rep["lists"].items():
        for k, v in enumerate(variants):
            print(f"{t}.{k}: {', '.join(v)}")
    return 0


def plot(p: dict[str, dict[str, float]], output: str, top: int) -> None:
    out = Path(output)
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in ("svg", "png"):
        raise InputError("plot file must end in .svg or .png", output)
    if not out.parent.exists():
        raise InputError("output folder does not exist", str(out.parent))
    from matplotlib.figure import Figure  # no pyplot: the backend of a host program is left alone

    types = list(p)
    cols = 3
    rows = (len(types) + cols - 1) // cols
    fig = Figure(figsize=(4.2 * cols, 3.0 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, t in zip(axes.flat, types, strict=False):
        items = list(p[t].items())[:top][::-1]
        ax.barh([c for c, _ in items], [v for _, v in items], color="#4a7ab0")
        ax.set_title(t)
        ax.set_xlabel("p(category | room type)")
    for ax in list(axes.flat)[len(types):]:
        ax.axis("off")
    fig.tight_layout()
    from cpscene.io import atomic_path

    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=fmt)
