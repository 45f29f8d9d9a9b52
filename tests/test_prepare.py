"""Preparation of the list and instance problems from a house and the packaged data."""

from __future__ import annotations

from pathlib import Path

import pytest

from cpscene.errors import InputError
from cpscene.formulation import Formulation
from cpscene.geometry import rectangle_fits
from cpscene.house import load_house
from cpscene.prepare import (
    build_list_problem,
    build_problem,
    build_problem_for_scene,
    occupation_target,
)
from cpscene.scene import RoomScene, Scene

EXAMPLES = Path(__file__).resolve().parent.parent / "instances" / "examples"


@pytest.fixture(scope="module")
def house():  # type: ignore[no-untyped-def]
    return load_house(EXAMPLES / "two-bedroom.json")


@pytest.fixture(scope="module")
def problem(house):  # type: ignore[no-untyped-def]
    lp = build_list_problem(house)
    choice = {r.room_id: r.options[0].id for r in lp.rooms}
    return build_problem(house, choice, palettes=None, style="sample:coffee", list_problem=lp)


def test_every_room_has_options(house) -> None:  # type: ignore[no-untyped-def]
    lp = build_list_problem(house)
    assert [r.room_id for r in lp.rooms] == [r.id for r in house.rooms]
    assert all(r.options for r in lp.rooms)


def test_candidates_fit_and_match_their_category(house, problem) -> None:  # type: ignore[no-untyped-def]
    for rp in problem.rooms:
        room = house.room(rp.room_id)
        assert rp.area == pytest.approx(room.area)
        for slot in rp.categories:
            assert 0 <= slot.theta_min <= slot.theta_max
            for inst in slot.instances:
                assert rectangle_fits(room.polygon, inst.width, inst.depth)
                assert set(inst.classes) <= set(rp.finishes)


def test_group_tables_are_normalised(problem) -> None:  # type: ignore[no-untyped-def]
    seen = 0
    for rp in problem.rooms:
        cats = {s.category for s in rp.categories}
        for gp in rp.group_pairs:
            assert gp.cat_a in cats and gp.cat_b in cats and gp.weight > 0
            for table in gp.cost.values():
                if table:
                    seen += 1
                    assert min(table.values()) == pytest.approx(0.0)
                    assert all(v >= 0 for v in table.values())
    assert seen > 0


def test_target_palettes_have_five_colours(problem) -> None:  # type: ignore[no-untyped-def]
    """An image gives five colours; a corpus template room as many as its finishes have (1-5)."""
    for rp in problem.rooms:
        kinds = {rp.palette_source.get("kind")} | {s.get("kind") for s in rp.palette_source.get("of", ())}
        assert rp.palette_source, rp.room_id
        assert 1 <= len(rp.target_palette) <= 5
        if kinds <= {"image", "room_style"}:
            assert len(rp.target_palette) == 5


def test_occupation_target_multilabel_mean_and_max() -> None:
    f = Formulation()
    d1, s1, _ = occupation_target(("living_room",), f)
    d2, s2, _ = occupation_target(("bathroom",), f)
    dm, _, _ = occupation_target(("living_room", "bathroom"), f)
    assert dm == pytest.approx((d1 + d2) / 2)
    dx, _, _ = occupation_target(("living_room", "bathroom"), f.replace(**{"g1.multilabel": "max"}))
    assert dx == pytest.approx(max(d1, d2))
    _, _, ceil = occupation_target(("bathroom",), f.replace(**{"g1.ceiling_sigmas": 2.0}))
    assert ceil == pytest.approx(min(f.g1.ceiling, d2 + 2 * s2))


def test_scene_list_ids_pick_the_options(house, problem) -> None:  # type: ignore[no-untyped-def]
    scene = Scene(tuple(RoomScene(rp.room_id, rp.list_id, ()) for rp in problem.rooms))
    again = build_problem_for_scene(house, scene, style="sample:coffee")
    assert [r.list_id for r in again.rooms] == [r.list_id for r in problem.rooms]
    bad = Scene((RoomScene(problem.rooms[0].room_id, "no-such-list", ()),))
    with pytest.raises(InputError):
        build_problem_for_scene(house, bad, style="sample:coffee")


def test_required_categories_name_a_slot_that_must_be_present(house, problem) -> None:  # type: ignore[no-untyped-def]
    for rp in problem.rooms:
        room = house.room(rp.room_id)
        assert len(rp.required) == len(room.required)
        for token in rp.required:
            assert rp.slot(token).theta_min >= 1


@pytest.mark.parametrize("name", ["two-bedroom", "loft"])
def test_every_option_respects_the_corpus_rules(name: str) -> None:
    """Every list option of every example room (multi-label unions included) holds one size
    variant per coarse category, and the prepared theta_max of a coarse category (summed over
    the list's variants) stays within the corpus cap for the room's labels and area."""
    from collections import Counter

    from cpscene.lists import category_model
    from cpscene.prepare import build_room_problem
    from cpscene.rules import packaged_rules

    h = load_house(EXAMPLES / f"{name}.json")
    lp = build_list_problem(h)
    rules, model = packaged_rules(), category_model()
    for lr in lp.rooms:
        room = h.room(lr.room_id)
        for o in lr.options:
            assert not rules.conflicts(o.categories), (lr.room_id, o.id)
            rp = build_room_problem(room, o, Formulation(), (), model)
            assert rp.exclusive == ()
            total: Counter[str] = Counter()
            for s in rp.categories:
                total[rules.coarse_of(s.category)] += s.theta_max
            for coarse, n in total.items():
                assert n <= max(rules.cap(coarse, room.labels, room.area), 1), (lr.room_id, o.id, coarse)


def test_list_options_that_cannot_fit_the_room_are_left_out() -> None:
    """A 6.3 m2 bedroom cannot hold a double bed and a large desk with the other mandatory
    categories under the 60 % ceiling: those options are not offered; a room where nothing
    fits keeps every option (the instance stage explains the infeasibility)."""
    from cpscene.house import House, Room
    from cpscene.lists import build_list_problem as all_options

    small = Room("b", ("bedroom",), ((0.0, 0.0), (2.5, 0.0), (2.5, 2.52), (0.0, 2.52)))
    house = House("small", (small,))
    every = all_options(house).rooms[0].options
    kept = build_list_problem(house).rooms[0].options
    assert 0 < len(kept) < len(every)
    # the full variants with both do not fit; reduced ones (without two optional categories) may
    full = max(len(o.categories) for o in every)
    kept_ids = {o.id for o in kept}
    both = [o for o in every if {"bed_double", "desk_large"} <= set(o.categories)]
    assert any(len(o.categories) == full for o in both)
    assert all(o.id not in kept_ids for o in both if len(o.categories) == full)
    tiny = House("tiny", (Room("b", ("bedroom",), ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))),))
    assert len(build_list_problem(tiny).rooms[0].options) == len(all_options(tiny).rooms[0].options)
