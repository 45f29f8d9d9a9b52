"""Print the fixture measurements of docs/arrangement.md ("Fixtures") from the packaged data.

The figures are derived by ``cpscene data build`` from the iTHOR kitchens and bathrooms of the procthor
wheel (``cpscene/data/derive_fixtures.py``) and stored in ``cpscene/data/thor.json`` ``fixtures``;
``cpscene data build --check`` rebuilds them from the wheel. Usage: ``python docs/fixture_stats.py``.
"""

from __future__ import annotations

from cpscene.corpus import occupation_stats
from cpscene.layout.fixtures import fixture_data


def main() -> None:
    data = fixture_data()
    print("| room type | fixture | rooms holding it (of 30) | objects | median length x depth (m) | median top (m) "
          "| median gap to the room's extent (m) | share within 0.15 m | share without an assetId |")
    print("|---|---|---|---|---|---|---|---|---|")
    for rt, m in data["corpus"].items():
        for name, f in m["fixtures"].items():
            print(f"| {rt} | {name} | {f['rooms']} | {f['objects']} | {f['length']:.2f} x {f['depth']:.2f} | "
                  f"{f['top']:.2f} | {f['wall_gap']:.3f} | {f['against_wall']:.2f} | {f['empty_asset_id']:.2f} |")
    print()
    for rt, m in data["corpus"].items():
        extra = {k: v for k, v in m.items() if k not in ("fixtures", "rooms")}
        print(f"{rt}: {extra}")
        print(f"{rt}: smallest objects: " + ", ".join(f"{n} {f['smallest'][0]:.2f} x {f['smallest'][1]:.2f}"
                                                       for n, f in m["fixtures"].items()))
    print()
    print("| room type | corpus occupation (G1's measure) | delta / sigma used by G1 | fixtures' share | with fixtures |")
    print("|---|---|---|---|---|")
    occ = occupation_stats()
    for rt, o in data["occupation"].items():
        print(f"| {rt} | {o['corpus_f']:.3f} | {occ[rt]['delta']:.3f} / {occ[rt]['sigma']:.3f} | {o['fixtures']:.3f} "
              f"| {o['with_fixtures']:.3f} |")
    print()
    a = data["assets"]
    print("straight counters:", ", ".join(f"{c['assetId']} {c['width']:.2f} x {c['depth']:.2f}" for c in a["counter"]))
    basins = [s for s in a["sink"] if s["basin"]]
    print(f"sinks: {len(a['sink'])} ({len(basins)} basins, {len(a['sink']) - len(basins)} free-standing), every one "
          f"from a bathroom scene: {all(all(sc.startswith('FloorPlan4') for sc in s['scenes']) for s in a['sink'])}")
    print("shower heads:", [h["assetId"] for h in a["shower_head"]], "curtains:", [h["assetId"] for h in a["shower_curtain"]])


if __name__ == "__main__":
    main()
