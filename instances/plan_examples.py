"""Print the room table and a coarse text plan of each example house.

Run from the repository root: ``python instances/plan_examples.py [FILE ...]``.
Each character cell is 0.25 m wide and 0.5 m tall (about square on screen); a cell shows the
letter of the room that contains its centre, ``.`` where no room is (hall, stairs, walls).
"""

from __future__ import annotations

import sys
from pathlib import Path

from shapely.geometry import Point, Polygon

from cpscene.house import House, load_house

CELL_X, CELL_Y = 0.25, 0.5


def plan(house: House) -> str:
    polys = [Polygon(r.polygon) for r in house.rooms]
    xs = [x for r in house.rooms for x, _ in r.polygon]
    ys = [y for r in house.rooms for _, y in r.polygon]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    nx, ny = round((x1 - x0) / CELL_X), round((y1 - y0) / CELL_Y)
    letters = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
    rows = []
    for j in reversed(range(ny)):  # north (large y) at the top
        row = ""
        for i in range(nx):
            p = Point(x0 + (i + 0.5) * CELL_X, y0 + (j + 0.5) * CELL_Y)
            row += next((letters[k] for k, poly in enumerate(polys) if poly.contains(p)), ".")
        rows.append(row)
    return "\n".join(rows)


def main(paths: list[str]) -> None:
    files = [Path(p) for p in paths] or sorted((Path(__file__).resolve().parent / "examples").glob("*.json"))
    for f in files:
        h = load_house(f)
        xs = [x for r in h.rooms for x, _ in r.polygon]
        ys = [y for r in h.rooms for _, y in r.polygon]
        print(f"### {f.name}: {h.name}, style {h.style or '-'}, "
              f"{max(xs) - min(xs):.1f} m x {max(ys) - min(ys):.1f} m, rooms {h.area:.2f} m2\n")
        print("| key | id | labels | area m2 | corners | required | forbidden |")
        print("|---|---|---|---|---|---|---|")
        for k, r in enumerate(h.rooms):
            print(f"| {chr(65 + k)} | {r.id} | {', '.join(r.labels)} | {r.area:.2f} | {len(r.polygon)} | "
                  f"{', '.join(r.required) or '-'} | {', '.join(r.forbidden) or '-'} |")
        print("\n```\n" + plan(h) + "\n```\n")


if __name__ == "__main__":
    main(sys.argv[1:])
