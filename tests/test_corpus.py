"""The packaged corpus: counts, labels, vocabulary, fine categories, occupation statistics."""

from __future__ import annotations

from collections import Counter

import pytest

from cpscene.corpus import corpus_from_json, load_corpus, occupation_stats
from cpscene.data import load_json
from cpscene.data.derive import ANCHORS, TYPE_TO_CATEGORY, fine_of, largest_gap_threshold
from cpscene.vocab import CATEGORIES, FIXTURES, NON_FLOOR_CATEGORIES


def test_document_counts() -> None:
    c = load_corpus()
    assert len(c) == 195
    assert len(c.labelled()) == 120
    assert len(c.weak()) == 75
    per = Counter(d.labels[0] for d in c.labelled())
    assert per == {"kitchen": 30, "living_room": 30, "bedroom": 30, "bathroom": 30}
    assert all(len(d.labels) == 1 and d.source == "ithor" for d in c.labelled())
    assert len({d.id for d in c}) == 195


def test_scene_names_follow_ithor_numbering() -> None:
    c = load_corpus()
    base = {"kitchen": 0, "living_room": 200, "bedroom": 300, "bathroom": 400}
    for d in c.labelled():
        n = int(d.id.removeprefix("FloorPlan"))
        assert base[d.labels[0]] < n <= base[d.labels[0]] + 30, d.id
    assert all(d.id.startswith("FloorPlan_") for d in c.weak())


def test_vocabulary_and_fixtures() -> None:
    c = load_corpus()
    for d in c:
        for o in d.objects:
            assert o.category in CATEGORIES
            assert o.category not in FIXTURES
            assert o.footprint[0] > 0 and o.footprint[1] > 0
            if o.category in NON_FLOOR_CATEGORIES:
                assert not o.floor
        assert all(f in FIXTURES for f, _ in d.fixtures)
    # fixtures are context tokens: kitchens have a sink and a counter, bathrooms a sink
    assert all(dict(d.fixtures).get("sink", 0) >= 1 for d in c.by_label("bathroom"))
    assert all(dict(d.fixtures).get("counter", 0) >= 1 for d in c.by_label("kitchen"))


def test_objectnav_stopwords_removed_from_robothor() -> None:
    raw = load_json("corpus.json")
    removed = set(raw["stopwords"]["robothor_removed_categories"])
    assert {"television", "house_plant"} <= removed
    for d in load_corpus().weak():
        assert not removed & set(d.counts())


def test_weak_labels_follow_anchors() -> None:
    for d in load_corpus().weak():
        expected = {lab for cat, lab in ANCHORS.items() if cat in d.counts()}
        assert set(d.labels) == expected, d.id


def test_type_mapping() -> None:
    assert TYPE_TO_CATEGORY["Footstool"] == "ottoman"
    assert TYPE_TO_CATEGORY["Poster"] == TYPE_TO_CATEGORY["Painting"] == "wall_art"
    assert "GarbageCan" not in TYPE_TO_CATEGORY
    assert set(TYPE_TO_CATEGORY.values()) == set(CATEGORIES)


def test_largest_gap_threshold_hand_example() -> None:
    vals = [1.0, 1.1, 1.2, 1.6, 1.7, 2.5]
    t, g = largest_gap_threshold(vals, 1.0, 2.0)  # type: ignore[misc]
    assert t == pytest.approx(1.4) and g == pytest.approx(0.4)
    # the gap 1.7 -> 2.5 has its midpoint 2.1 outside the window
    assert largest_gap_threshold([1.0, 1.01], 2.0, 3.0) is None


def test_fine_of_uses_thresholds_in_order() -> None:
    th = {"dining_table": [1.2, 1.7]}
    assert fine_of("dining_table", 1.0, th) == "dining_table_small"
    assert fine_of("dining_table", 1.2, th) == "dining_table_medium"
    assert fine_of("dining_table", 1.9, th) == "dining_table_large"
    assert fine_of("stool", 0.4, th) == "stool"


def test_fine_categories_consistent_with_packaged_thresholds() -> None:
    raw = load_json("corpus.json")["fine_categories"]
    assert 1.0 < raw["bed"]["thresholds"][0] < 1.6
    assert 1.9 < raw["sofa"]["thresholds"][0] < 2.6
    a, b = raw["dining_table"]["thresholds"]
    assert a < b
    for cat, entry in raw.items():
        assert sum(entry["catalog_counts"].values()) >= 1, cat
    chairs = Counter(
        o.fine_category for d in load_corpus() for o in d.objects if o.category == "chair"
    )
    assert chairs["desk_chair"] > 0 and chairs["dining_chair"] > 0


def test_occupation_stats_shape_and_consistency() -> None:
    c = load_corpus()
    st = occupation_stats(c)
    assert set(st) == {"kitchen", "living_room", "bedroom", "bathroom", "dining_room", "study"}
    for rt in ("kitchen", "living_room", "bedroom", "bathroom"):
        vals = [d.occupation for d in c.by_label(rt)]
        assert st[rt]["n"] == 30
        assert st[rt]["mean"] == pytest.approx(sum(vals) / len(vals))
        assert 0 < st[rt]["delta"] < 1 and st[rt]["sigma"] > 0  # type: ignore[operator]
        assert st[rt]["fit"]["family"] in ("normal", "lognormal")  # type: ignore[index]
    assert st["dining_room"]["n"] == sum(1 for d in c.weak() if "dining_room" in d.labels)


def test_occupation_lognormal_fit_on_hand_corpus() -> None:
    """A tiny corpus whose occupations are exactly log-symmetric picks the right moments."""
    docs = []
    for i, occ in enumerate([0.05, 0.1, 0.2, 0.1, 0.4, 0.025, 0.1, 0.2, 0.05]):
        docs.append(
            {
                "id": f"R{i}",
                "source": "ithor",
                "labels": ["kitchen"],
                "weak": False,
                "area": 10.0,
                "fixtures": {},
                "objects": [
                    {
                        "category": "stool",
                        "footprint": [1.0, occ * 10.0],
                        "position": [0, 0],
                        "floor": True,
                    }
                ],
            }
        )
    st = occupation_stats(corpus_from_json({"documents": docs}))["kitchen"]
    assert st["n"] == 9
    assert st["median"] == pytest.approx(0.1)
    fit = st["fit"]
    if fit["family"] == "lognormal":  # type: ignore[index]
        import math

        assert fit["mu_log"] == pytest.approx(math.log(0.1))  # type: ignore[index]
