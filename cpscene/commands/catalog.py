"""``cpscene catalog import DIR -o CATALOG [--categories MAP.csv] [--alternatives ALT.csv]``.

A folder of GLB / glTF / OBJ / PLY / STL / OFF meshes becomes a catalog file with measured
part colours (``cpscene.data.import_mesh``, format in docs/data.md). Every file that cannot be
read or categorised is reported with its reason; the rest is imported.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser("catalog", help="import your own meshes as a catalog")
    sub = parser.add_subparsers(dest="catalog_command", metavar="ACTION")
    p = sub.add_parser(
        "import",
        help="a folder of meshes -> a catalog file (sizes, parts, measured colours)",
        description="Measure every mesh under DIR with trimesh (footprint and height in metres, one part "
        "slot per material, each part's colour from its base colour factor or its texture's palette) and "
        "write a catalog that `cpscene solve --catalog` uses. The category of a file comes from --categories, "
        "its folder name or its file name.",
    )
    add_mesh_options(p)
    p.add_argument("folder", metavar="DIR", help="folder of mesh files (searched recursively)")
    p.add_argument("-o", "--output", metavar="CATALOG", required=True, help="catalog file to write (JSON)")
    p.add_argument("--categories", metavar="MAP.csv", default=None,
                   help="rows file,category (file: relative path, file name or stem)")
    p.add_argument("--json", action="store_true", help="print the import report as JSON")
    p.set_defaults(func=_import)
    parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])


def add_mesh_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--up", choices=("auto", "y", "z"), default="auto",
                   help="up axis of the meshes (default auto: Y for glTF/GLB/OBJ, Z otherwise)")
    p.add_argument("--units", choices=("auto", "m", "cm", "mm"), default="auto",
                   help="unit of the mesh coordinates (default auto: from the largest extent)")
    p.add_argument("--alternatives", metavar="ALT.csv", default=None,
                   help="rows material,alternative (a packaged finish name or #rrggbb): extra finish "
                   "options of the parts with that material name (* for every part)")


def write_catalog(doc: dict[str, Any], output: str) -> None:
    from cpscene.io import atomic_write_text

    atomic_write_text(output, json.dumps(doc, indent=1, sort_keys=True) + "\n")


def print_report(doc: dict[str, Any], output: str, json_out: bool) -> None:
    rep = doc["import"]
    if json_out:
        print(json.dumps({"output": output, **rep}, indent=2, sort_keys=True))
        return
    from collections import Counter

    cats = Counter(i["category"] for i in doc["instances"])
    print(f"imported {rep['imported']} instances into {output}: " + ", ".join(f"{k} {v}" for k, v in sorted(cats.items())))
    for w in rep["warnings"]:
        print(f"warning: {w['file']}: {w['warning']}")
    for s in rep["skipped"]:
        print(f"skipped: {s['file']}: {s['reason']}")


def _import(args: argparse.Namespace) -> int:
    from cpscene.data.import_mesh import MeshOptions, import_meshes

    doc = import_meshes(args.folder, categories=args.categories, alternatives=args.alternatives,
                        options=MeshOptions(up=args.up, units=args.units))
    write_catalog(doc, args.output)
    print_report(doc, args.output, args.json)
    return 0
