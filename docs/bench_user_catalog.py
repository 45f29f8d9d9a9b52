"""How an imported catalog's size drives preparation and solving (not a test).

Run: ``python docs/bench_user_catalog.py 4 8 16 48``

For each number N: N generated meshes per category over the 8 categories of
``tests/_user_data.py`` (``write_mesh_library``) are imported with ``import_meshes`` and the
example house (a bedroom and a living room) is solved against them alone (``sample:coffee``,
60 s limit, 2 workers, seed 0). Prints per N: instances, import and solve wall time, status, G,
and the number of G2 class-pair tables of the prepared problem (part-specific finish slots
make them grow with the square of the candidates per category). Times are wall clock on a
shared machine: compare them within one run.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from _user_data import small_house, write_mesh_library  # noqa: E402

from cpscene.data.bundle import load_bundle  # noqa: E402
from cpscene.data.import_mesh import import_meshes  # noqa: E402
from cpscene.solve import SolveParams, solve  # noqa: E402


def main() -> None:
    sizes = [int(a) for a in sys.argv[1:]] or [4, 8, 16]
    print("| per category | instances | import s | solve s | status | G | G2 class-pair tables |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="cpscene-bench-catalog-") as tmp:
        for n in sizes:
            root = Path(tmp) / str(n)
            write_mesh_library(root / "lib", variants=n)
            t = time.perf_counter()
            doc = import_meshes(root / "lib")
            t_import = time.perf_counter() - t
            (root / "catalog.json").write_text(json.dumps(doc))
            bundle = load_bundle(catalog=root / "catalog.json")
            house = small_house(root / "house.json")
            t = time.perf_counter()
            res = solve(str(house), style="sample:coffee", data=bundle,
                        params=SolveParams(time_limit_s=60, workers=2, seed=0))
            t_solve = time.perf_counter() - t
            tables = sum(len(g.cost) for r in res.problem.rooms for g in r.group_pairs) if res.problem else 0
            print(f"| {n} | {len(bundle.catalog)} | {t_import:.1f} | {t_solve:.1f} | {res.status} | "
                  f"{res.g_exact:.6f} | {tables} |", flush=True)


if __name__ == "__main__":
    main()
