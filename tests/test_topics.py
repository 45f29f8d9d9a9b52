"""Topic model, room-type prediction, knowledge scores and count priors."""

from __future__ import annotations

import pytest
from _synthetic_corpus import SYNTHETIC_ANNOTATIONS, synthetic_corpus

from cpscene import topics
from cpscene.corpus import load_corpus
from cpscene.vocab import CATEGORIES

ANCHOR = {
    "kitchen": "fridge",
    "living_room": "sofa",
    "bedroom": "bed",
    "bathroom": "toilet",
    "dining_room": "dining_table",
    "study": "desk",
}


def _top_recommendable(table: topics.TopicTable, label: str, n: int) -> list[str]:
    return [w for w, _ in table.top(label, 100) if w in CATEGORIES][:n]


def test_synthetic_topics_put_anchors_first() -> None:
    table, _ = topics.fit(synthetic_corpus())
    assert set(table.labels) == set(ANCHOR)
    for label, anchor in {"kitchen": "fridge", "bedroom": "bed", "bathroom": "toilet"}.items():
        assert _top_recommendable(table, label, 1) == [anchor], label
    # weak types share chairs and the television of every apartment: anchor in the top two
    for label, anchor in {"dining_room": "dining_table", "study": "desk"}.items():
        assert anchor in _top_recommendable(table, label, 2), label
        assert table.prob(anchor, label) == max(table.prob(anchor, t) for t in table.labels)
    for label in table.labels:
        assert sum(table.p[label].values()) == pytest.approx(1.0, abs=1e-4)


def test_training_is_deterministic() -> None:
    a, pa = topics.fit(synthetic_corpus())
    b, pb = topics.fit(synthetic_corpus())
    assert a.p == b.p
    words = ["bed", "dresser", "side_table"]
    assert pa.posterior(words) == pb.posterior(words)


def test_room_multilabel_sum_and_normalised() -> None:
    table, _ = topics.fit(synthetic_corpus())
    s = table.room(["bedroom", "study"], "sum")
    n = table.room(["bedroom", "study"], "normalised")
    assert s["bed"] == pytest.approx(table.prob("bed", "bedroom") + table.prob("bed", "study"))
    assert n["bed"] == pytest.approx(s["bed"] / 2)
    assert sum(n.values()) == pytest.approx(1.0, abs=1e-4)


def test_prediction_of_unlabelled_rooms() -> None:
    _, pred = topics.fit(synthetic_corpus())
    assert pred.predict(["bed", "dresser", "side_table"]) == ("bedroom",)
    assert pred.predict(["toilet", "sink", "shower"]) == ("bathroom",)
    both = pred.predict(["dining_table", "chair", "desk"], threshold=0.2)
    assert "dining_room" in both and "study" in both


def test_distinct_tokens_and_drop() -> None:
    doc = synthetic_corpus().get("B0")  # bed, dresser, 2 side tables
    assert topics.document_words(doc, distinct=False).count("side_table") == 2
    assert topics.document_words(doc, distinct=True).count("side_table") == 1
    assert "bed" not in topics.document_words(doc, drop=["bed"])
    assert "bed_double" in topics.document_words(doc, fine=True)


def test_knowledge_scores_rules() -> None:
    c = synthetic_corpus()
    s = topics.knowledge_scores(c, SYNTHETIC_ANNOTATIONS, ["bed", "fridge", "television", "wall_art",
                                                           "dining_table", "chair", "desk", "sofa"])
    assert s["kitchen"]["fridge"] == 5.0
    assert s["bedroom"]["fridge"] == 1.0
    assert s["bedroom"]["sofa"] == 3.0
    # annotated 0, but present in every living room -> raised to the presence score 5
    assert s["living_room"]["television"] == 5.0
    # not annotated -> presence score 1 + 4 * 0 in bedrooms
    assert s["bedroom"]["wall_art"] == 1.0
    # weak types: the anchor is 5, a category in every apartment (television) is 1
    assert s["dining_room"]["dining_table"] == 5.0
    assert s["study"]["desk"] == 5.0
    assert s["dining_room"]["television"] == 1.0
    assert 1.0 <= s["study"]["chair"] <= 5.0


def test_count_priors_percentile() -> None:
    assert topics._percentile([1, 1, 2, 3], 90) == 3
    assert topics._percentile([1, 1, 1, 1, 1, 1, 1, 1, 1, 2], 90) == 1
    n = topics.count_priors(synthetic_corpus())
    assert n["bedroom"]["side_table"] == 2  # 3 of 8 bedrooms hold two
    assert n["kitchen"]["fridge"] == 1


# ------------------------------------------------------------------ packaged data
def test_packaged_top_categories_are_plausible() -> None:
    table = topics.topic_table()
    assert set(table.labels) == set(ANCHOR)
    for label, anchor in ANCHOR.items():
        assert anchor in _top_recommendable(table, label, 5), label
        # and the anchor is more probable in its own type than in any other
        assert table.prob(anchor, label) == max(table.prob(anchor, t) for t in table.labels), label
    assert topics.topic_table() is table  # cached


def test_packaged_evaluation() -> None:
    res = topics.evaluate()
    assert res["ithor_kfold_accuracy"] >= 0.95
    assert res["ithor_kfold"]["rooms"] == len(load_corpus().labelled())
    rb = res["robothor"]
    weak = [d for d in load_corpus().weak() if d.labels]
    assert rb["rooms"] == len(weak)
    assert sum(v["support"] for v in rb["per_label"].values()) == sum(len(d.labels) for d in weak)
    assert 0.0 <= rb["micro_f1"] <= 1.0
