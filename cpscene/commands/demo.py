"""``cpscene demo [EXAMPLE] [--list] [-o DIR] [--time-limit S] [--deterministic] [--log] [--json]``:
solve a bundled example house (default: the two-bedroom flat).

The example houses ship inside the package (the data-only package ``cpscene.examples``, from
``instances/examples/`` of the source tree), so the demo works from any installation. Style:
the ``sample:coffee`` photo of scikit-image. Same outputs, exit codes and atomicity as
``cpscene solve`` (docs/cli.md).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from cpscene.errors import InputError

DEMO_HOUSE = "two-bedroom"
DEMO_STYLE = "sample:coffee"
DEMO_OUTDIR = "cpscene-demo"
DEMO_TIME_LIMIT = 30.0


def register(subparsers: Any) -> None:
    from cpscene.commands.solve import EXIT_CODES_HELP, add_solve_options

    p = subparsers.add_parser(
        "demo",
        help="solve a bundled example house and write its scene, plan and 3D model",
        description=f"Solve a bundled example house (default {DEMO_HOUSE}: 5 rooms, an L-shaped "
        f"living-dining room; --list shows the others) with the style photo {DEMO_STYLE}, and write "
        f"scene.json, plan.svg, plan.png and scene.glb into DIR (default ./{DEMO_OUTDIR}).",
        epilog=EXIT_CODES_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("example", nargs="?", default=DEMO_HOUSE, metavar="EXAMPLE",
                   help=f"name of a bundled example house (default {DEMO_HOUSE})")
    p.add_argument("--list", action="store_true", help="list the bundled example houses and exit")
    p.add_argument("-o", "--output", metavar="DIR", default=DEMO_OUTDIR,
                   help=f"output folder (default ./{DEMO_OUTDIR})")
    add_solve_options(p, style=False, time_limit=DEMO_TIME_LIMIT)
    p.set_defaults(func=run)


def examples() -> dict[str, Any]:
    """The bundled example houses: name -> resource (a Traversable). From the installed data
    package ``cpscene.examples``, else (a source tree on ``PYTHONPATH``) ``instances/examples``."""
    from importlib import resources

    folder: Any
    try:
        folder = resources.files("cpscene.examples")
    except ModuleNotFoundError:
        from pathlib import Path

        folder = Path(__file__).resolve().parents[2] / "instances" / "examples"
    return {f.name.removesuffix(".json"): f for f in sorted(folder.iterdir(), key=lambda f: f.name)
            if f.name.endswith(".json")}


def _describe(name: str, resource: Any) -> str:
    from cpscene.house import parse_house

    house = parse_house(json.loads(resource.read_text(encoding="utf-8")), source=name, default_name=name)
    labels = ", ".join("+".join(r.labels) for r in house.rooms)
    return f"{name}: {len(house.rooms)} rooms ({labels})"


def run(args: argparse.Namespace) -> int:
    from importlib import resources

    from cpscene.commands.solve import progress_for, run_pipeline

    known = examples()
    if args.list:
        for name, res in known.items():
            print(_describe(name, res))
        return 0
    if args.example not in known:
        raise InputError(f"no bundled example {args.example!r}; known: {', '.join(known)}", "EXAMPLE")
    with resources.as_file(known[args.example]) as path:
        code = run_pipeline(
            str(path),
            style=DEMO_STYLE,
            formulation=None,
            time_limit=args.time_limit,
            workers=2,
            seed=0,
            deterministic=args.deterministic,
            mode="sequential",
            log=args.log,
            outdir=args.output,
            json_out=args.json,
            progress=progress_for(args),
            layout_time=None if args.no_layout else args.layout_time,
        )
    if not args.json:
        print(f"open {args.output}/plan.png to see the plan; load {args.output}/scene.glb in any glTF viewer")
    return code
