"""Write the example user data of ``docs/data.md`` ("Your own data") into a folder (not a test).

Run: ``python docs/user_data_example.py OUTDIR``

Writes, with the fixture builders the tests use (``tests/_user_data.py``): ``meshes/`` (32
generated pieces of furniture over 8 categories: GLB in metres and centimetres, OBJ with MTL),
``3dfuture/model_info.json`` and ``3dfuture/3D-FUTURE-model/<model_id>/raw_model.obj``,
``3dfront/house-*.json``, ``structured3d/scene_*`` and ``house.json`` (a bedroom and a living
room). The commands of docs/data.md then run on them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from _user_data import (  # noqa: E402
    small_house,
    write_3dfront,
    write_3dfuture,
    write_mesh_library,
    write_structured3d,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", type=Path)
    out = ap.parse_args().outdir
    out.mkdir(parents=True, exist_ok=True)
    specs = write_mesh_library(out / "meshes")
    write_3dfuture(out / "3dfuture")
    houses = write_3dfront(out / "3dfront")
    write_structured3d(out / "structured3d")
    small_house(out / "house.json")
    print(f"wrote {len(specs)} meshes, 3D-FUTURE, {len(houses)} 3D-FRONT houses, Structured3D and "
          f"house.json under {out}")


if __name__ == "__main__":
    main()
