"""Coarse against refined surrogate, room by room (docs/solver.md, "Refinement near the incumbent").

Run from the repository root::

    python docs/bench_refine.py instances/m/m01.json [--time-limit S] [--workers N]

For every room of the house (its list stage's answer, the house's style, formulation cpscene,
``room_subproblem``): CP-SAT on the coarse model and on the refined model around the greedy
answer, both hinted with it; then one refinement round around the best answer. Prints per room
the CP-SAT status, the wall time, the exact G and the certified relative gap (G - bound) / G.
"""

from __future__ import annotations

import argparse
import sys
import time

from cpscene import prepare
from cpscene.baselines.greedy import solve_greedy
from cpscene.house import load_house
from cpscene.models.instances import build_instance_model
from cpscene.models.lists import solve_lists
from cpscene.models.scale import Refinement
from cpscene.problem import Problem
from cpscene.scene import Scene
from cpscene.solve import SolveParams, room_subproblem
from cpscene.solve.search import _run
from cpscene.verify import evaluate


def around(sub: Problem, scene: Scene) -> Refinement:
    ev = evaluate(sub, scene)
    return Refinement(g_cap=ev.g, anchors={r: e.palette_distance for r, e in ev.rooms.items()})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("house")
    ap.add_argument("--time-limit", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    house = load_house(args.house)
    form = prepare.resolve_formulation(None)
    lp = prepare.build_list_problem(house, form)
    ls = solve_lists(lp, time_limit=10, workers=args.workers)
    prob = prepare.build_problem(house, ls.choice, form, None, style=house.style, list_problem=lp)
    params = SolveParams(time_limit_s=args.time_limit, workers=args.workers, rel_gap=2.5e-5, abs_gap=0.0)
    print("| room | model | CP-SAT | time (s) | G | certified gap |")
    print("|---|---|---|---|---|---|")
    for i in range(len(prob.rooms)):
        sub = room_subproblem(prob, i)
        hint, _ = solve_greedy(sub)
        best = hint
        for label in ("coarse", "refined (greedy)", "refined (best)"):
            t0 = time.perf_counter()
            ref = None if label == "coarse" else around(sub, hint if label == "refined (greedy)" else best)
            im = build_instance_model(sub, refine=ref)
            im.add_hint(best if label == "refined (best)" else hint)

            def score(values: list[int], im=im, sub=sub):  # type: ignore[no-untyped-def]
                sc = im.decode_values(values)
                e = evaluate(sub, sc)
                return (e.g, sc, e, None) if e.feasible else None

            out = _run(im.model, im.variables, im.scale, im.lower_bound_slack, score, params, args.time_limit,
                       None, None)
            g = out.best.exact
            lb = out.bound - im.lower_bound_slack if out.bound is not None else float("nan")
            if out.best.scene is not None and g < evaluate(sub, best).g:
                best = out.best.scene
            print(f"| {sub.name} | {label} | {out.status} | {time.perf_counter() - t0:.2f} | {g:.7f} | "
                  f"{(g - lb) / g:.2e} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
