"""Print the corpus measurements the arrangement rules use (docs/arrangement.md):

    python docs/layout_stats.py
"""

from __future__ import annotations

from cpscene.layout.rules import (
    RELATION_KINDS,
    WALL_TOLERANCE,
    against_wall,
    relation_fits,
    wall_stats,
)


def main() -> None:
    print(f"| category | objects | median back-to-boundary (m) | share within {WALL_TOLERANCE} m | "
          "AI2-THOR front at yaw 0 | stands against a wall |")
    print("|---|---|---|---|---|---|")
    for k, v in wall_stats().items():
        print(f"| {k} | {v.n} | {v.median:.3f} | {v.share:.2f} | {'+z' if v.thor_front > 0 else '-z'} | "
              f"{'yes' if against_wall(k) else 'no'} |")
    print()
    print("| subject | target | kind | corpus objects | median gap (m) | 75th percentile (m) |")
    print("|---|---|---|---|---|---|")
    fits = relation_fits()
    for s, t, kind in RELATION_KINDS:
        n, med, q = fits.get((s, t), (0, 0.0, 0.0))
        print(f"| {s} | {t} | {kind} | {n} | {med:.3f} | {q:.3f} |")


if __name__ == "__main__":
    main()
