"""Generate the building-scale houses: many rooms taken from the suite's L and XL houses.

Run from the repository root::

    python instances/buildings.py                      # instances/buildings/b025.json ... b500.json
    python instances/buildings.py --sizes 50 100 -o DIR
    python instances/buildings.py --check              # regenerate into a temp dir, compare bytes

A building of ``n`` rooms (``random.Random(BASE_SEED * 1000 + n)``) draws ``n`` rooms from the
pool of every room of ``instances/l/*.json`` and ``instances/xl/*.json`` (with replacement, in a
shuffled order), rescales each polygon about its corner by a factor drawn from [0.85, 1.15]
(rounded to the 5 cm grid, so the rooms are varied, not copies), gives it a fresh id
(``r0001-bedroom``, ...) and places the rooms on a grid of cells with 1 m between them (halls
stay unmodelled, as in the suite). ``b100-identical.json`` is 100 copies of one guest bedroom
(the twin shortcut of docs/solver.md solves it once). Every file is validated by
:func:`cpscene.house.parse_house` as it is written; the style is ``sample:coffee``.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import random
import sys
import tempfile
from pathlib import Path
from typing import Any

from cpscene.house import parse_house

HERE = Path(__file__).resolve().parent
BASE_SEED = 2026
SIZES = (25, 50, 100, 200, 500)
GRID = 0.05


def _pool(root: Path) -> list[dict[str, Any]]:
    rooms: list[dict[str, Any]] = []
    for fam in ("l", "xl"):
        for path in sorted((root / fam).glob("*.json")):
            for r in json.loads(path.read_text(encoding="utf-8"))["rooms"]:
                rooms.append({k: r[k] for k in ("labels", "polygon") if k in r})
    return rooms


def _snap(v: float) -> float:
    return round(round(v / GRID) * GRID, 2)


def _normalised(room: dict[str, Any], factor: float) -> list[list[float]]:
    xs = [p[0] for p in room["polygon"]]
    ys = [p[1] for p in room["polygon"]]
    x0, y0 = min(xs), min(ys)
    return [[_snap((x - x0) * factor), _snap((y - y0) * factor)] for x, y in room["polygon"]]


def building(n: int, pool: list[dict[str, Any]], identical: bool = False) -> dict[str, Any]:
    rnd = random.Random(BASE_SEED * 1000 + n + (7 if identical else 0))
    if identical:
        base = next(r for r in pool if r["labels"] == ["bedroom"])
        picks = [(base, 1.0)] * n
    else:
        picks = [(rnd.choice(pool), rnd.uniform(0.85, 1.15)) for _ in range(n)]
    polys = [_normalised(r, f) for r, f in picks]
    cell = max(max(max(p[0] for p in poly), max(p[1] for p in poly)) for poly in polys) + 1.0
    cols = max(1, int(n**0.5 + 0.999))
    rooms = []
    for k, ((room, _), poly) in enumerate(zip(picks, polys, strict=True)):
        ox, oy = (k % cols) * cell, (k // cols) * cell
        rooms.append({
            "id": f"r{k + 1:04d}-{room['labels'][0]}",
            "labels": list(room["labels"]),
            "polygon": [[_snap(x + ox), _snap(y + oy)] for x, y in poly],
        })
    name = f"b{n:03d}" + ("-identical" if identical else "")
    return {"name": name, "style": "sample:coffee", "rooms": rooms}


def write_all(out: Path, sizes: tuple[int, ...], root: Path) -> list[Path]:
    pool = _pool(root)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for n, identical in [(n, False) for n in sizes] + [(100, True)]:
        doc = building(n, pool, identical)
        parse_house(doc, source=doc["name"])
        path = out / f"{doc['name']}.json"
        path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("-o", "--output", default=str(HERE / "buildings"))
    ap.add_argument("--check", action="store_true", help="regenerate into a temp dir and compare bytes")
    args = ap.parse_args(argv)
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            fresh = write_all(Path(tmp), tuple(args.sizes), HERE)
            bad = [p.name for p in fresh if not filecmp.cmp(p, Path(args.output) / p.name, shallow=False)]
        print("identical" if not bad else f"differ: {', '.join(bad)}")
        return 1 if bad else 0
    for p in write_all(Path(args.output), tuple(args.sizes), HERE):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
