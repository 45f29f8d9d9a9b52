"""``cpscene demo [-o DIR] [--time-limit S] [--json]``: solve the bundled two-bedroom flat.

The house ships inside the package (``cpscene/resources/examples/two-bedroom.json``), so the
demo works from any installation. Style: the ``sample:coffee`` photo of scikit-image.
Same outputs, exit codes and atomicity as ``cpscene solve`` (docs/cli.md).
"""

from __future__ import annotations

import argparse
from importlib import resources
from typing import Any

DEMO_HOUSE = "two-bedroom.json"
DEMO_STYLE = "sample:coffee"
DEMO_OUTDIR = "cpscene-demo"
DEMO_TIME_LIMIT = 30.0


def register(subparsers: Any) -> None:
    from cpscene.commands.solve import EXIT_CODES_HELP, add_solve_options

    p = subparsers.add_parser(
        "demo",
        help="solve the bundled two-bedroom example and write its scene, plan and 3D model",
        description=f"Solve the bundled example house {DEMO_HOUSE} (5 rooms, an L-shaped living-dining "
        f"room) with the style photo {DEMO_STYLE}, and write scene.json, plan.svg, plan.png and "
        f"scene.glb into DIR (default ./{DEMO_OUTDIR}).",
        epilog=EXIT_CODES_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--output", metavar="DIR", default=DEMO_OUTDIR,
                   help=f"output folder (default ./{DEMO_OUTDIR})")
    add_solve_options(p, style=False, time_limit=DEMO_TIME_LIMIT)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cpscene.commands.solve import run_pipeline

    house = resources.files("cpscene").joinpath("resources", "examples", DEMO_HOUSE)
    with resources.as_file(house) as path:
        code = run_pipeline(
            str(path),
            style=DEMO_STYLE,
            formulation=None,
            time_limit=args.time_limit,
            workers=2,
            seed=0,
            deterministic=False,
            mode="sequential",
            outdir=args.output,
            json_out=args.json,
        )
    if not args.json:
        print(f"open {args.output}/plan.png to see the plan; load {args.output}/scene.glb in any glTF viewer")
    return code
