"""Generate AI2-THOR / ProcTHOR-format houses with interior doors (for the export and layout checks).

Run from the repository root::

    python instances/thor_houses.py -o DIR            # 20 houses, DIR/thor-house-00.json ...
    python instances/thor_houses.py -o DIR --count 5 --first 100

:func:`thor_house` is the one function: ``thor_house(seed) -> dict``, a ProcTHOR house dict (schema
1.0.0) of 3-6 rooms of ProcTHOR's four room types (one living room, one kitchen, one or two bathrooms,
bedrooms), laid out by the suite generator's guillotine cuts (``instances/generate.py``: a rectangular
or L-shaped footprint, cells sized by the room type's area range, 5 cm grid) with no hall, so every
room touches others. Rooms get ProcTHOR ids ``room|2``, ``room|3``, ... and the structure
(:func:`cpscene.export.ai2thor.house_structure`: clockwise floor polygons, ``wall|<n>|x0|z0|x1|z1``
walls, exterior walls, interior doors along a spanning tree of the rooms, an exterior door, windows,
lights, default materials); ``objects`` is empty and ``metadata.roomSpecId`` names the generator and
seed. The houses are not in the benchmark suite; the same seed always gives the same house.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import generate as suite  # noqa: E402  (instances/generate.py: the guillotine layout)

#: seeds of the default houses: BASE + index.
BASE = 5000
DEFAULT_COUNT = 20


def _program(rng: random.Random, n: int) -> list[suite.Spec]:
    labels: list[tuple[str, ...]] = [("living_room",), ("kitchen",), ("bathroom",)]
    for i in range(n - 3):
        labels.append(("bathroom",) if i == 2 else ("bedroom",))
    return [suite.spec(rng, f"room|{i + 2}", labs) for i, labs in enumerate(labels)]


def thor_house(seed: int) -> dict[str, Any]:
    """A ProcTHOR-format house dict with interior doors, a pure function of ``seed``."""
    from cpscene.export.ai2thor import house_structure
    from cpscene.house import parse_house

    rng = random.Random(seed)
    n = 3 + seed % 4
    cells = suite.layout(rng, _program(rng, n), l_shape=seed % 2 == 1, hall=0.0, ext_of=None)
    native = parse_house({"name": f"thor-{seed}", "rooms": [
        {"id": s.id, "labels": list(s.labels), "polygon": suite._ring(p)} for s, p in cells]})
    data = house_structure(native)
    data["metadata"]["roomSpecId"] = f"cpscene-instances-thor_houses-{seed}"
    parse_house(data, source=f"thor_house({seed})")  # it reads back as an AI2-THOR house
    return data


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", required=True, type=Path, help="output folder")
    ap.add_argument("--count", type=int, default=DEFAULT_COUNT, help=f"number of houses (default {DEFAULT_COUNT})")
    ap.add_argument("--first", type=int, default=BASE, help=f"first seed (default {BASE})")
    args = ap.parse_args(argv)
    args.output.mkdir(parents=True, exist_ok=True)
    for i in range(args.count):
        data = thor_house(args.first + i)
        path = args.output / f"thor-house-{i:02d}.json"
        path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        doors = sum(1 for d in data["doors"] if d["room0"] != d["room1"])
        print(f"{path}: {len(data['rooms'])} rooms, {doors} interior doors")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
