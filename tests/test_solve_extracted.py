"""The paper-literal palette term (``g3.matching = "extracted"``): the verifier's M against the
palette extracted from the furnished room, the exhaustive optimum, and the solver's honest
certificate (cpscene/solve/extracted.py)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from cpscene.baselines._fast import FastProblem
from cpscene.baselines.exhaustive import enumerate_scenes, solve_exhaustive
from cpscene.baselines.greedy import greedy_states
from cpscene.errors import InputError
from cpscene.formulation import Formulation, load_formulation
from cpscene.models.instances import build_instance_model
from cpscene.problem import Colour
from cpscene.solve import SolveParams, solve_problem
from cpscene.solve.extracted import palette_floor
from cpscene.synthetic import hsv_colour, random_problem
from cpscene.verify import (
    evaluate,
    evaluate_room,
    extracted_distance_bound,
    extracted_distances,
    room_palette,
)

#: the paper's palette term on a random problem, weighted up so that it matters in G.
EXTRACTED = Formulation().replace(**{"g3.variant": "paper", "g3.matching": "extracted", "g3.hue": "linear", "g3.distance": "hsv",
                                     "g3.fidelity": 0.0, "weights.mu3": 5.0})


def _colour(h: float, s: float, v: float) -> Colour:
    c = hsv_colour(h, s, v)
    # an exact grey in CIELAB (a* = b* = 0), so that its hue survives the extractor's round trip
    return Colour(c.rgb, c.hsv, (c.lab[0], 0.0, 0.0), c.weight) if s == 0 else c


def test_room_palette_of_few_colours_is_those_colours_ordered_by_area() -> None:
    # (a pure red would come back from the CIELAB round trip with hue 0.99999: 1.0 away from 0
    # under the paper's linear hue)
    grey, red = _colour(0.0, 0.0, 0.5), _colour(0.08, 0.8, 0.6)
    pal = room_palette([grey, red], [1.0, 3.0])
    assert len(pal) == 2
    assert pal[0].hsv == pytest.approx(red.hsv, abs=1e-4)
    # a grey's hue is whatever the round trip's last bits make it (the paper's HSV distance still counts it)
    assert pal[1].hsv[1:] == pytest.approx(grey.hsv[1:], abs=1e-4)
    assert [c.weight for c in pal] == pytest.approx([0.75, 0.25])
    assert room_palette([grey], [0.0]) == ()


def test_extracted_distance_pairs_colour_i_with_colour_i_by_hand() -> None:
    """Targets (orange, blue, green) against a room showing orange on 3 m2 and blue on 1 m2:
    orange-orange and blue-blue pair by order, the leftover green takes its nearest room colour."""
    form = EXTRACTED
    orange, blue = _colour(0.08, 0.8, 0.6), _colour(0.6, 0.5, 0.4)
    targets = (orange, blue, _colour(0.3, 0.6, 0.9))
    pal = room_palette([blue, orange], [1.0, 3.0])
    per, total = extracted_distances(targets, pal, form)
    # green (0.3, 0.6, 0.9): to orange 0.22^2 + 0.2^2 + 3 * 0.3^2 = 0.3584, to blue 0.09 + 0.01 + 0.75
    assert per == pytest.approx((0.0, 0.0, 0.3584), abs=1e-4)
    assert total == pytest.approx(0.3584, abs=1e-4)
    # the order matters (the paper's pairing): with the areas swapped orange pairs with blue,
    # 2 * (0.52^2 + 0.3^2 + 3 * 0.2^2) + 0.3584
    swapped = room_palette([blue, orange], [3.0, 1.0])
    assert extracted_distances(targets, swapped, form)[1] == pytest.approx(1.3192, abs=1e-4)
    # an empty room: M_max = 1 + 1 + 3 (linear hue) per target colour
    assert extracted_distances(targets, (), form) == ((5.0, 5.0, 5.0), 15.0)


def test_exhaustive_matches_naive_and_the_bound_holds_under_extracted() -> None:
    problem = random_problem(1, 2, 2, 2, 2, 1, formulation=EXTRACTED)
    best = math.inf
    for scene in enumerate_scenes(problem):
        ev = evaluate(problem, scene)
        for room in problem.rooms:  # the palette term's floor: no furnishing exceeds Mbar
            assert ev.rooms[room.room_id].palette_distance <= extracted_distance_bound(room.target_palette,
                                                                                      EXTRACTED) + 1e-12
        if ev.feasible:
            best = min(best, ev.g)
    _, ev = solve_exhaustive(problem)
    assert ev.g == pytest.approx(best, abs=1e-12)


def test_fast_evaluator_scores_the_extracted_palette_as_the_verifier() -> None:
    problem = random_problem(5, 2, 3, 2, 2, 2, formulation=EXTRACTED)
    fp = FastProblem(problem)
    states, _ = greedy_states(fp)
    scene = fp.scene(states)
    for fr, st in zip(fp.rooms, states, strict=True):
        want = evaluate_room(fr.room, scene.room(fr.room.room_id), EXTRACTED).palette_distance
        assert fr.parts(st)[1] == pytest.approx(want, abs=1e-12)


def test_no_cpsat_model_claims_to_encode_it() -> None:
    with pytest.raises(InputError, match="not exactly encodable"):
        build_instance_model(random_problem(0, 1, 2, 2, 2, 1, formulation=EXTRACTED))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_solver_reaches_the_exhaustive_optimum_with_a_valid_bound(seed: int) -> None:
    """Tiny fixtures whose exact optimum under the literal G3 is known by exhaustive search: the
    solver's answer is that optimum, its G is the verifier's, and its bound is below the optimum."""
    problem = random_problem(seed, 2, 2, 2, 2, 1, formulation=EXTRACTED)
    _, best = solve_exhaustive(problem)
    res = solve_problem(problem, SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=5))
    assert res.scene is not None and res.g_exact is not None and res.certified_lower_bound is not None
    assert evaluate(problem, res.scene).g == res.g_exact
    assert res.g_exact == pytest.approx(best.g, abs=1e-12)
    assert res.certified_lower_bound <= best.g + 1e-12
    # the floor of the palette term is part of the bound, and the bound does not claim more
    assert res.certified_lower_bound >= EXTRACTED.weights.mu3 * palette_floor(problem)
    assert res.status in ("feasible", "proven_optimal")
    assert "extracted" in res.explanation[0] and "certified bound" in res.explanation[1]


def test_paper_toml_is_the_extracted_form_and_paper_encodable_is_encodable() -> None:
    paper, enc = load_formulation("paper"), load_formulation("paper-encodable")
    assert paper.g3.matching == "extracted" and enc.g3.matching == "nearest"
    assert dataclasses.replace(paper, name=enc.name, description=enc.description,
                               g3=dataclasses.replace(paper.g3, matching="nearest")) == enc
