"""``cpscene data build|stats|groups|import-3dfuture|import-3dfront``: build and inspect the
packaged data, import 3D-FUTURE models as a catalog and 3D-FRONT houses as a corpus."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
from collections import Counter
from typing import Any

from cpscene.errors import DataError


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser("data", help="build and inspect the packaged data")
    sub = parser.add_subparsers(dest="data_command", metavar="ACTION")
    b = sub.add_parser("build", help="derive cpscene/data/* from the pinned procthor wheel")
    b.add_argument("--wheel", default=None, help="use this local wheel instead of pip download")
    b.add_argument("--out", default=None, help="output folder (default: the package's data folder)")
    b.add_argument("--check", action="store_true", help="rebuild into a temp folder and compare")
    b.set_defaults(func=_build)
    s = sub.add_parser("stats", help="statistics of the packaged data (or of imported data)")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.add_argument("--catalog", metavar="CATALOG", default=None, help="an imported catalog instead of the packaged one")
    s.add_argument("--corpus", metavar="CORPUS", default=None, help="an imported corpus instead of the packaged one")
    s.add_argument("--merge", action="store_true", help="merge --catalog / --corpus with the packaged data")
    s.set_defaults(func=_stats)
    f = sub.add_parser(
        "import-3dfuture", help="3D-FUTURE models -> a catalog (labels, measured meshes)",
        description="Read 3D-FUTURE's model_info.json and MODELS_DIR/<model_id>/raw_model.obj: category, "
        "super-category, style, theme and material labels into the catalog, each mesh measured as by "
        "`cpscene catalog import` (docs/data.md).")
    f.add_argument("model_info", metavar="model_info.json")
    f.add_argument("models_dir", metavar="MODELS_DIR", help="the folder of <model_id>/raw_model.obj")
    f.add_argument("-o", "--output", metavar="CATALOG", required=True, help="catalog file to write")
    f.add_argument("--categories", metavar="MAP.csv", default=None,
                   help="rows label,category for 3D-FUTURE categories cpscene does not map")
    f.add_argument("--alternatives", metavar="ALT.csv", default=None,
                   help="rows material,alternative (see cpscene catalog import)")
    f.add_argument("--json", action="store_true", help="print the import report as JSON")
    f.set_defaults(func=_import_3dfuture)
    r = sub.add_parser(
        "import-3dfront", help="3D-FRONT houses -> a corpus (rooms as documents)",
        description="Read every 3D-FRONT house JSON under HOUSES_DIR: each room of a known type becomes a "
        "corpus document with its labels, floor area and furniture (docs/data.md), for the topic model, "
        "counts, occupation and spatial groups (`cpscene solve --corpus`).")
    r.add_argument("houses_dir", metavar="HOUSES_DIR")
    r.add_argument("-o", "--output", metavar="CORPUS", required=True, help="corpus file to write")
    r.add_argument("--catalog", metavar="CATALOG", default=None,
                   help="the imported 3D-FUTURE catalog (sizes, categories and measured materials by jid)")
    r.add_argument("--model-info", metavar="model_info.json", default=None,
                   help="3D-FUTURE model_info.json (categories by jid, when no --catalog has the model)")
    r.add_argument("--json", action="store_true", help="print the import report as JSON")
    r.set_defaults(func=_import_3dfront)
    g = sub.add_parser("groups", help="the spatial group table (cpscene.groups)")
    g.add_argument("--json", action="store_true", help="print JSON")
    g.set_defaults(func=_groups)
    parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])


def _build(args: argparse.Namespace) -> int:
    from cpscene.data.build import build, check

    if args.check:
        diff = check(wheel=args.wheel, out_dir=args.out)
        if diff:
            print("packaged data differs from a fresh build:")
            for name in diff:
                print(f"  {name}")
            return 1
        print("packaged data is byte-identical to a fresh build")
        return 0
    from cpscene.data.build import package_data_dir

    paths = build(args.out or package_data_dir(), wheel=args.wheel)
    for p in paths:
        print(f"wrote {p} ({p.stat().st_size} bytes)")
    return 0


def _dist(counts: list[int]) -> dict[str, Any]:
    import numpy as np

    x = np.asarray(counts, dtype=float)
    return {
        "mean": round(float(x.mean()), 3),
        "std": round(float(x.std(ddof=1)) if len(x) > 1 else 0.0, 3),
        "min": int(x.min()),
        "max": int(x.max()),
    }


def collect_stats(bundle: Any = None) -> dict[str, Any]:
    """Everything ``cpscene data stats`` reports, as a JSON-ready dict, for the packaged data
    or a :class:`cpscene.data.bundle.DataBundle` of imported data."""
    from cpscene.corpus import load_corpus, occupation_stats
    from cpscene.data import load_json
    from cpscene.data.bundle import packaged_data
    from cpscene.vocab import ROOM_TYPES

    b = bundle or packaged_data()
    corpus = b.corpus if b.corpus is not None else load_corpus()
    catalog = b.catalog
    fins = b.finishes
    raw = load_json("corpus.json") if b.corpus is None else {}
    types = ROOM_TYPES[:4] if b.corpus is None else ROOM_TYPES
    groups: dict[str, list[Any]] = {rt: list(corpus.by_label(rt)) for rt in types}
    groups = {k: v for k, v in groups.items() if v}
    if corpus.weak():
        groups["robothor"] = list(corpus.weak())
    categories: dict[str, Any] = {}
    for key, docs in groups.items():
        cats: dict[str, Any] = {}
        for cat in sorted({o.category for d in docs for o in d.objects} | {f for d in docs for f, _ in d.fixtures}):
            hist: Counter[int] = Counter()
            for d in docs:
                n = d.counts().get(cat, 0) or dict(d.fixtures).get(cat, 0)
                if n:
                    hist[n] += 1
            cats[cat] = {"rooms": sum(hist.values()), "of": len(docs), "hist": dict(sorted(hist.items()))}
        categories[key] = cats
    occ = occupation_stats(corpus)
    mm = fins.material_map
    kw = sum(1 for m in mm.values() if m.rule != "default")
    slots = [p for i in catalog for p in i.parts]
    slot_kw = sum(1 for p in slots if p.material and mm.get(p.material) and mm[p.material].rule != "default")
    return {
        "documents": len(corpus),
        "data": b.provenance(),
        "labelled": {rt: len(corpus.by_label(rt)) for rt in types},
        "weak": len(corpus.weak()),
        "weak_labels": dict(sorted(Counter(lab for d in corpus.weak() for lab in d.labels).items())),
        "weak_labels_per_doc": dict(sorted(Counter(len(d.labels) for d in corpus.weak()).items())),
        "objects": sum(len(d.objects) for d in corpus),
        "area": {k: _dist_f([d.area for d in docs]) for k, docs in groups.items()},
        "occupation": {rt: _rounded(s) for rt, s in occ.items()},
        "objects_per_room": {k: _dist([len(d.objects) for d in docs]) for k, docs in groups.items()},
        "categories": categories,
        "instances": dict(sorted(Counter(i.category for i in catalog).items())),
        "instances_total": len(catalog),
        "finishes": dict(sorted(Counter(f.cls for f in fins).items())),
        "coverage": {
            "names": len(mm),
            "keyword": kw,
            "default": len(mm) - kw,
            "keyword_share": round(kw / max(1, len(mm)), 4),
            "catalog_slots": len(slots),
            "catalog_slots_keyword_share": round(slot_kw / max(1, len(slots)), 4),
        },
        "fine_categories": raw.get("fine_categories", {}),
        "stopwords": raw.get("stopwords", {}),
        "dropped": raw.get("dropped", {}),
    }


def _rounded(obj: Any) -> Any:
    if isinstance(obj, float):
        return round(obj, 4)
    if isinstance(obj, dict):
        return {k: _rounded(v) for k, v in obj.items()}
    return obj


def _dist_f(values: list[float]) -> dict[str, float]:
    import numpy as np

    x = np.asarray(values, dtype=float)
    return {"mean": round(float(x.mean()), 2), "min": round(float(x.min()), 2), "max": round(float(x.max()), 2)}


def _stats(args: argparse.Namespace) -> int:
    from cpscene.data.bundle import load_bundle

    st = collect_stats(load_bundle(args.catalog, args.corpus, merge=args.merge))
    if args.json:
        print(json.dumps(st, indent=2, sort_keys=True))
        return 0
    print(f"documents: {st['documents']} (weak: {st['weak']}, objects: {st['objects']})")
    print("labelled: " + ", ".join(f"{k} {v}" for k, v in st["labelled"].items()))
    print("weak labels: " + ", ".join(f"{k} {v}" for k, v in st["weak_labels"].items()))
    print("objects per room (mean/std/min/max):")
    for k, v in st["objects_per_room"].items():
        a = st["area"][k]
        print(f"  {k:12s} {v['mean']:6.2f} {v['std']:5.2f} {v['min']:3d} {v['max']:3d}   area mean {a['mean']} m2")
    print("occupation (n, mean, std, median; fit family, delta, sigma, Shapiro p):")
    for k, v in st["occupation"].items():
        f = v["fit"]
        print(
            f"  {k:12s} {v['n']:3d} {v['mean']:.3f} {v['std']:.3f} {v['median']:.3f}  "
            f"{f['family']:9s} {v['delta']:.3f} {v['sigma']:.3f} p={f['shapiro_p']:.3f}"
        )
    print("categories (rooms containing / rooms):")
    for k, cats in st["categories"].items():
        print(f"  {k}: " + ", ".join(f"{c} {v['rooms']}/{v['of']}" for c, v in cats.items()))
    print(f"instances: {st['instances_total']}: " + ", ".join(f"{k} {v}" for k, v in st["instances"].items()))
    print("finishes: " + ", ".join(f"{k} {v}" for k, v in st["finishes"].items()))
    c = st["coverage"]
    print(
        f"coverage: {c['keyword']}/{c['names']} material names by keyword ({c['keyword_share']:.1%}), "
        f"{c['default']} class default; catalog slots by keyword {c['catalog_slots_keyword_share']:.1%}"
    )
    print("fine categories:")
    for k, v in st["fine_categories"].items():
        print(f"  {k}: {v.get('measure')} thresholds {v.get('thresholds', '-')} catalog {v.get('catalog_counts')} corpus {v.get('corpus_counts')}")
    return 0


def _import_3dfuture(args: argparse.Namespace) -> int:
    from cpscene.commands.catalog import print_report, write_catalog
    from cpscene.data.import_3dfuture import import_3dfuture

    doc = import_3dfuture(args.model_info, args.models_dir, categories=args.categories,
                          alternatives=args.alternatives)
    write_catalog(doc, args.output)
    print_report(doc, args.output, args.json)
    return 0


def _import_3dfront(args: argparse.Namespace) -> int:
    from cpscene.data.import_3dfront import import_3dfront
    from cpscene.io import atomic_write_text

    doc = import_3dfront(args.houses_dir, catalog=args.catalog, model_info=args.model_info)
    atomic_write_text(args.output, json.dumps(doc, indent=1, sort_keys=True) + "\n")
    rep = doc["import"]
    if args.json:
        print(json.dumps({"output": args.output, **rep}, indent=2, sort_keys=True))
        return 0
    print(f"imported {rep['documents']} rooms ({rep['objects']} objects) into {args.output}: "
          + ", ".join(f"{k} {v}" for k, v in rep["labels"].items()))
    if rep["dropped"]:
        print("dropped: " + ", ".join(f"{k} {v}" for k, v in rep["dropped"].items()))
    for s in rep["skipped"]:
        print(f"skipped: {s['file']}: {s['reason']}")
    return 0


def _groups(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("cpscene.groups") is None:
        raise DataError("cpscene.groups is not available yet: the group table cannot be computed")
    groups = importlib.import_module("cpscene.groups")
    rows = groups.group_table()
    if args.json:
        print(json.dumps(rows, indent=2, sort_keys=True))
    else:
        print(groups.format_group_table(rows))
    return 0
