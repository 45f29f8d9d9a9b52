"""Residence-level coherence G4 (docs/formulation.md, "G4: coherence")."""

from __future__ import annotations

import dataclasses
import math

import pytest

from cpscene.baselines.exhaustive import solve_exhaustive
from cpscene.coherence import family_sharing, instance_family
from cpscene.formulation import Formulation
from cpscene.problem import Problem
from cpscene.scene import Placement, RoomScene, Scene
from cpscene.solve import SolveParams, solve_problem
from cpscene.synthetic import random_problem
from cpscene.verify import evaluate

EXACT = SolveParams(mode="instances", workers=1, deterministic=True, time_limit_s=30, rel_gap=0.0, abs_gap=0.0)
#: G4 at the first weight, 1/3 (coherence-strong.toml): on the tiny fixtures an extra family then
#: costs more than a room's G (the tests that need a soft coupling lower the strength)
COHERENT = Formulation().replace(**{"coherence.variant": "family", "coherence.strength": 0.5,
                                    "coherence.weight": 1.0 / 3.0})


def test_instance_family_rule() -> None:
    assert instance_family("Chair_210_3") == "Chair_210"
    assert instance_family("Side_Table_302_1_4") == "Side_Table_302_1"
    assert instance_family("Floor_Lamp_16") == "Floor_Lamp_16"
    assert instance_family("RoboTHOR_chair_liatorp") == "RoboTHOR_chair_liatorp"


def test_strength_is_the_log_ratio_of_within_to_across_apartment_sharing() -> None:
    s = family_sharing()
    assert s["within"] > s["across"] > 0
    assert s["strength"] == pytest.approx(math.log(s["within"] / s["across"]))
    assert Formulation().replace(**{"coherence.variant": "family"}).coherent


def shared_families(problem: Problem) -> Problem:
    """Room 0 and a copy of it (ids suffixed "b"), each instance in the family of its original id,
    so both rooms offer the same families of the same categories."""
    r0 = problem.rooms[0]
    fam = [dataclasses.replace(s, instances=tuple(dataclasses.replace(i, family=i.id) for i in s.instances))
           for s in r0.categories]
    copy = [dataclasses.replace(s, instances=tuple(dataclasses.replace(i, id=i.id + "b") for i in s.instances))
            for s in fam]
    a = dataclasses.replace(r0, categories=tuple(fam))
    b = dataclasses.replace(r0, room_id=r0.room_id + "b", list_id=r0.list_id + "b", categories=tuple(copy))
    return dataclasses.replace(problem, rooms=(a, b))


def test_g4_by_hand() -> None:
    p = shared_families(random_problem(2, n_rooms=1, n_categories=1, n_instances=2, n_finishes=1, formulation=COHERENT))
    slot0, slot1 = p.rooms[0].categories[0], p.rooms[1].categories[0]
    c = slot0.category
    assert slot0.category == slot1.category

    def answer(j0: int, j1: int) -> Scene:
        out = []
        for room, slot, j in ((p.rooms[0], slot0, j0), (p.rooms[1], slot1, j1)):
            inst = slot.instances[j]
            fin = {k: room.finishes[k][0].name for k in inst.classes}
            out.append(RoomScene(room.room_id, room.list_id, (Placement(c, max(1, slot.theta_min), inst.id, fin),)))
        return Scene(tuple(out))

    same, differ = evaluate(p, answer(0, 0)), evaluate(p, answer(0, 1))
    assert same.terms["G4"] == 0.0
    # two families for one category over 2 rooms: strength 0.5 * (2 - 1) / 2 rooms = 0.25
    assert differ.terms["G4"] == pytest.approx(0.25)
    assert differ.terms["mu4*G4"] == pytest.approx(0.25 / 3)
    assert differ.g == pytest.approx(differ.terms["mu1*G1"] + differ.terms["mu2*G2"] + differ.terms["mu3*G3"] + 0.25 / 3)
    # off by default: no G4 term at all
    assert "G4" not in evaluate(dataclasses.replace(p, formulation=Formulation()), answer(0, 1)).terms


@pytest.mark.parametrize("seed", range(4))
def test_coherent_model_brackets_the_exhaustive_optimum(seed: int) -> None:
    p = shared_families(random_problem(seed, n_rooms=1, n_categories=2, n_instances=2, n_finishes=2, formulation=COHERENT))
    _, best = solve_exhaustive(p)
    res = solve_problem(p, EXACT)
    assert res.g_exact is not None and res.certified_lower_bound is not None
    err = res.discretisation_error
    assert "G4" in err
    assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
    assert res.g_exact <= best.g + err["total"] + err["lower_bound_slack"] + 1e-12


@pytest.mark.parametrize("seed", range(2))
def test_coupled_decomposition_bound_is_valid(seed: int) -> None:
    """The non-deterministic path (cpscene/solve/coupled.py): rooms without G4, price rounds,
    harmonise, the coupled whole model; the largest of their bounds is the certificate's."""
    p = shared_families(random_problem(seed, n_rooms=1, n_categories=2, n_instances=2, n_finishes=2, formulation=COHERENT))
    _, best = solve_exhaustive(p)
    res = solve_problem(p, SolveParams(mode="instances", workers=1, time_limit_s=10, rel_gap=0.0, abs_gap=0.0))
    assert res.g_exact is not None and res.certified_lower_bound is not None
    assert res.certified_lower_bound <= best.g + 1e-12 <= res.g_exact + 2e-12
    assert any("coupled (G4)" in line for line in res.explanation)
