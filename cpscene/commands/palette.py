"""``cpscene palette IMAGE [--json] [-o FILE.svg|FILE.png] [-k 5]``: an image's palette."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from cpscene.errors import InputError
from cpscene.limits import check_seed


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "palette",
        help="extract the k-colour palette of an image",
        description="Extract the palette of an image (a path or sample:NAME, a scikit-image "
        "photo such as sample:coffee). Deterministic; see docs/style.md.",
    )
    p.add_argument("image", help="image file (PNG, JPEG, TIFF, ...) or sample:NAME")
    p.add_argument("-k", type=int, default=5, help="number of colours (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the k-means++ restarts")
    p.add_argument("--json", action="store_true", help="print the palette as JSON")
    p.add_argument("-o", "--output", help="draw swatches to FILE.svg or FILE.png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cpscene.style import palette_of

    if args.k < 1:
        raise InputError("k must be at least 1", "-k")
    check_seed(args.seed, "--seed")
    palette = palette_of(args.image, k=args.k, seed=args.seed)  # sample:NAME from the disk cache
    if args.output:
        draw_swatches(palette, args.output)
    if args.json:
        print(json.dumps(palette.to_json_dict(), indent=2))
    else:
        for c in palette.colours:
            r, g, b = (int(round(x * 255)) for x in c.rgb)
            h, s, v = c.hsv
            print(f"#{r:02x}{g:02x}{b:02x}  weight {c.weight:.3f}  "
                  f"hsv ({h:.3f}, {s:.3f}, {v:.3f})  lab ({c.lab[0]:.1f}, {c.lab[1]:.1f}, {c.lab[2]:.1f})")
        if args.output:
            print(f"wrote {args.output}")
    return 0


def draw_swatches(palette: Any, output: str) -> None:
    """Swatches with widths proportional to the weights, written atomically."""
    out = Path(output)
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in ("svg", "png"):
        raise InputError("output must end in .svg or .png", output)
    if not out.parent.exists():
        raise InputError("output folder does not exist", str(out.parent))
    from matplotlib.figure import Figure  # no pyplot: the backend of a host program is left alone
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(6, 1.2))
    ax = fig.subplots()
    x = 0.0
    for c in palette.colours:
        ax.add_patch(Rectangle((x, 0), c.weight, 1, facecolor=c.rgb, edgecolor="none"))
        x += c.weight
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.axis("off")
    from cpscene.io import atomic_path

    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=fmt, bbox_inches="tight", pad_inches=0, dpi=100)
