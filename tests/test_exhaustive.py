"""The exhaustive baseline against a naive enumeration of the full product."""

from __future__ import annotations

import dataclasses
import math

import pytest

from cpscene.baselines.exhaustive import (
    enumerate_room_answers,
    enumerate_scenes,
    room_candidates,
    room_space_size,
    solve_exhaustive,
)
from cpscene.errors import InputError
from cpscene.formulation import Formulation
from cpscene.scene import RoomScene
from cpscene.synthetic import random_problem, search_space_size
from cpscene.verify import evaluate, evaluate_room


def _naive(problem):  # type: ignore[no-untyped-def]
    best = math.inf
    count = 0
    for scene in enumerate_scenes(problem):
        count += 1
        ev = evaluate(problem, scene)
        if ev.feasible and ev.g < best:
            best = ev.g
    return best, count


@pytest.mark.parametrize(
    ("seed", "changes"),
    [
        (0, {}),
        (1, {"g3.variant": "paper"}),
        (2, {"g1.variant": "sigma", "g3.hue": "linear"}),
        (3, {"g3.variant": "paper", "g3.matching": "weighted", "weights.mu3": 2.0}),
    ],
)
def test_exhaustive_matches_naive_product(seed: int, changes: dict[str, object]) -> None:
    problem = random_problem(seed, 2, 2, 2, 2, 1, formulation=Formulation().replace(**changes))
    best, count = _naive(problem)
    assert count == search_space_size(problem)
    scene, ev = solve_exhaustive(problem)
    assert ev.feasible
    assert ev.g == pytest.approx(best, abs=1e-12)
    assert evaluate(problem, scene).g == ev.g


def test_paper_g3_couples_the_rooms() -> None:
    """G3 paper = exp(-sum D) does not split by room: the exhaustive optimum (Pareto fronts) equals
    the naive one, and the answer that ignores G3 is strictly worse."""
    form = Formulation().replace(**{"g3.variant": "paper", "weights.mu3": 5.0})
    problem = random_problem(7, 2, 2, 2, 2, 1, formulation=form)
    best, _ = _naive(problem)
    _, ev = solve_exhaustive(problem)
    assert ev.g == pytest.approx(best, abs=1e-12)
    no_g3 = dataclasses.replace(problem, formulation=form.replace(**{"weights.mu3": 0.0}))
    scene0, _ = solve_exhaustive(no_g3)
    assert evaluate(problem, scene0).g > ev.g + 1e-6


def test_two_class_instances() -> None:
    problem = random_problem(4, n_categories=2, n_instances=1, n_finishes=2, n_classes=2)
    assert any(len(i.classes) == 2 for r in problem.rooms for s in r.categories for i in s.instances)
    best, count = _naive(problem)
    assert count == search_space_size(problem)
    _, ev = solve_exhaustive(problem)
    assert ev.g == pytest.approx(best, abs=1e-12)


def test_synthetic_is_deterministic_and_feasible() -> None:
    a, b = random_problem(11), random_problem(11)
    assert a.dumps() == b.dumps()
    assert random_problem(12).dumps() != a.dumps()
    for room in a.rooms:
        assert 6.0 - 1e-6 <= room.area <= 30.0 + 1e-6
        assert len(room.target_palette) == 5
        for gp in room.group_pairs:
            for table in gp.cost.values():
                assert min(table.values()) == 0.0
    _, ev = solve_exhaustive(random_problem(11, n_instances=2, n_finishes=2))
    assert ev.feasible


def _key(rs: RoomScene) -> tuple[object, ...]:
    return tuple((p.category, p.theta, p.instance_id, tuple(sorted(p.finishes.items()))) for p in rs.placements)


@pytest.mark.parametrize("variant", ["corrected", "paper"])
def test_fast_room_path_agrees_with_evaluate_room(variant: str) -> None:
    form = Formulation().replace(**{"g3.variant": variant, "g1.variant": "sigma"})
    problem = random_problem(5, 2, 3, 2, 2, 2, formulation=form)
    for room in problem.rooms:
        fast = {_key(rs): (sq, g2, d, fid) for sq, g2, d, fid, rs in room_candidates(room, form)}
        feasible = 0
        for rs in enumerate_room_answers(room):
            parts = evaluate_room(room, rs, form)
            if parts.violations:
                assert _key(rs) not in fast
                continue
            feasible += 1
            sq, g2, d, fid = fast[_key(rs)]
            assert sq == pytest.approx(parts.squared_deviation, abs=1e-12)
            assert g2 == pytest.approx(parts.g2, abs=1e-12)
            assert d == pytest.approx(parts.palette_distance, abs=1e-12)
            assert fid == pytest.approx(parts.palette_fidelity, abs=1e-12)
        assert feasible == len(fast) > 0


def test_max_states() -> None:
    problem = random_problem(0)
    with pytest.raises(InputError, match="too large"):
        solve_exhaustive(problem, max_states=sum(room_space_size(r) for r in problem.rooms) - 1)
