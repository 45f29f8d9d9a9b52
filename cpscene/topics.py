"""Labeled LDA over rooms, room-type prediction, knowledge scores and count priors.

Rooms are documents (``cpscene.corpus.Document``); a room's words are its **distinct
categories** plus its built-in fixtures (``counter``, ``sink``, ``bathtub``, ``shower``), see
:data:`DISTINCT_TOKENS`. The paper defines ``N_r`` as "the number of object categories in
the room"; with one token per instance the three or four paintings of every RoboTHOR
apartment would outweigh its bed or desk. How many of a category a room gets is the count
prior's job (:func:`count_priors`). Fixtures are context tokens that carry the kitchen and
bathroom topics, whose movable furniture is nearly empty.

Training set: the strong-label iTHOR rooms plus the RoboTHOR apartments with their weak,
anchor-derived labels (the only source of ``dining_room`` and ``study``). Apartments without
any label are skipped (PLDA with no latent topic cannot place their tokens). Tokens that are
constant over every document of a source (the RoboTHOR ObjectNav targets, e.g. exactly one
``television`` and one ``house_plant`` in each of the 75 apartments) are stop tokens of that
source: they carry no information about the room type.

The model is ``tomotopy.PLDAModel(latent_topics=0, topics_per_label=1)`` (exactly L-LDA),
trained with one worker, a fixed seed and a fixed number of iterations, so it is
deterministic. ``p(w | t)`` is tomotopy's ``get_topic_word_dist`` (``(n_tw + eta) /
(n_t + V eta)``, indices of ``used_vocabs``); words never seen anywhere get probability 0.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from cpscene.corpus import Corpus, Document, load_corpus
from cpscene.errors import DataError
from cpscene.log import logger
from cpscene.vocab import FIXTURES, ROOM_TYPES

#: Words are the distinct categories (and fixtures) present in a room, as in the paper's
#: definition of N_r ("the number of object categories in the room"); counts are modelled
#: separately by the count priors. ``False`` gives one token per object instance.
DISTINCT_TOKENS = True

#: L-LDA hyper-parameters (tomotopy defaults for alpha and eta).
ALPHA = 0.1
ETA = 0.01
SEED = 20240601
ITERATIONS = 300
INFER_ITERATIONS = 200

#: A label is predicted for an unlabelled room when its posterior share is at least this.
#: Chosen a priori: a label must explain at least a fifth of the room's tokens (a room
#: with four equal labels gives 0.25 each). The arg-max label is always predicted.
LABEL_THRESHOLD = 0.2

#: Anchor furniture that defines the weak RoboTHOR labels (data survey section 3).
ANCHORS: dict[str, tuple[str, ...]] = {
    "bedroom": ("bed",),
    "living_room": ("sofa", "coffee_table", "tv_stand"),
    "dining_room": ("dining_table",),
    "study": ("desk",),
}

#: ProcTHOR placement-annotation keys of the four annotated room types.
ANNOTATION_KEYS: dict[str, str] = {
    "kitchen": "inKitchens",
    "living_room": "inLivingRooms",
    "bedroom": "inBedrooms",
    "bathroom": "inBathrooms",
}

#: Placement annotation 0 / 1 / 2 (never / sometimes / typical) -> knowledge score 1 / 3 / 5.
ANNOTATION_SCORE: dict[int, float] = {0: 1.0, 1: 3.0, 2: 5.0}

#: Percentile of the per-room counts (rooms where the category is present) used as the
#: count prior n(c, t).
COUNT_PERCENTILE = 90.0


# --------------------------------------------------------------------------- words
def stop_tokens(corpus: Corpus, fine: bool = False, min_docs: int = 10) -> dict[str, frozenset[str]]:
    """Per source, the tokens whose count is the same non-zero number in every document."""
    by_source: dict[str, list[Document]] = defaultdict(list)
    for d in corpus:
        by_source[d.source].append(d)
    out: dict[str, frozenset[str]] = {}
    for source, docs in by_source.items():
        if len(docs) < min_docs:
            out[source] = frozenset()
            continue
        counts = [Counter(d.words(fine=fine)) for d in docs]
        vocab = set().union(*counts)
        out[source] = frozenset(w for w in vocab if len({c.get(w, 0) for c in counts}) == 1)
    return out


def document_words(
    doc: Document, fine: bool = False, stop: Mapping[str, frozenset[str]] | None = None,
    drop: Iterable[str] = (), distinct: bool | None = None,
) -> list[str]:
    """The document's tokens (instances + fixtures), without stop tokens and without the
    objects whose coarse category is in ``drop``."""
    dropped = set(drop)
    words = [o.fine_category if fine else o.category for o in doc.objects if o.category not in dropped]
    for name, n in doc.fixtures:
        words.extend([name] * n)
    banned = (stop or {}).get(doc.source, frozenset())
    out = [w for w in words if w not in banned]
    if DISTINCT_TOKENS if distinct is None else distinct:
        out = sorted(set(out))
    return out


# --------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class TopicTable:
    """The trained L-LDA result: labels (topic order) and ``p[label][word]``."""

    labels: tuple[str, ...]
    vocab: tuple[str, ...]
    p: Mapping[str, Mapping[str, float]]
    fine: bool

    def prob(self, word: str, label: str) -> float:
        return float(self.p.get(label, {}).get(word, 0.0))

    def room(self, labels: Sequence[str], multilabel: str = "sum") -> dict[str, float]:
        """p(word | room labels): the paper's sum over labels, or their mean (``normalised``)."""
        out: dict[str, float] = defaultdict(float)
        known = [lab for lab in labels if lab in self.p]
        for lab in known:
            for w, v in self.p[lab].items():
                out[w] += v
        if multilabel == "normalised" and known:
            for w in out:
                out[w] /= len(known)
        return dict(out)

    def top(self, label: str, n: int = 10) -> list[tuple[str, float]]:
        items = sorted(self.p.get(label, {}).items(), key=lambda kv: (-kv[1], kv[0]))
        return items[:n]


def _train(
    docs: Sequence[tuple[list[str], tuple[str, ...]]], seed: int = SEED, iterations: int = ITERATIONS
) -> Any:
    import tomotopy as tp

    mdl = tp.PLDAModel(latent_topics=0, topics_per_label=1, alpha=ALPHA, eta=ETA, seed=seed)
    n = 0
    for words, labels in docs:
        if not words or not labels:
            continue
        mdl.add_doc(words=list(words), labels=list(labels))
        n += 1
    if n == 0:
        raise DataError("no labelled document with words to train the topic model on")
    mdl.optim_interval = 0  # keep alpha fixed: no re-optimisation, fully reproducible
    mdl.train(iterations, workers=1)
    return mdl


def _table(mdl: Any, fine: bool) -> TopicTable:
    labels = tuple(str(x) for x in mdl.topic_label_dict)
    vocab = tuple(str(w) for w in mdl.used_vocabs)
    p: dict[str, dict[str, float]] = {}
    for k, lab in enumerate(labels):
        dist = mdl.get_topic_word_dist(k, normalize=True)
        p[lab] = {w: float(dist[i]) for i, w in enumerate(vocab)}
    return TopicTable(labels=labels, vocab=vocab, p=p, fine=fine)


def training_docs(
    corpus: Corpus, fine: bool = False, include_weak: bool = True, exclude: Iterable[str] = (),
    distinct: bool | None = None,
) -> list[tuple[list[str], tuple[str, ...]]]:
    stop = stop_tokens(corpus, fine=fine)
    skip = set(exclude)
    out = []
    for d in corpus:
        if d.id in skip or not d.labels or (d.weak and not include_weak):
            continue
        out.append((document_words(d, fine=fine, stop=stop, distinct=distinct), d.labels))
    return out


@dataclass(frozen=True)
class LabelPredictor:
    """Room-type posteriors of unlabelled rooms from a trained model."""

    model: Any
    labels: tuple[str, ...]

    def posterior(self, words: Sequence[str]) -> dict[str, float]:
        vocab = set(self.model.used_vocabs)
        known = [w for w in words if w in vocab]
        if not known:
            return {lab: 1.0 / len(self.labels) for lab in self.labels}
        doc = self.model.make_doc(words=known)
        theta, _ = self.model.infer(doc, iterations=INFER_ITERATIONS, workers=1)
        return {lab: float(theta[i]) for i, lab in enumerate(self.labels)}

    def predict(self, words: Sequence[str], threshold: float = LABEL_THRESHOLD) -> tuple[str, ...]:
        post = self.posterior(words)
        best = max(self.labels, key=lambda lab: (post[lab], -self.labels.index(lab)))
        chosen = {lab for lab, v in post.items() if v >= threshold} | {best}
        return tuple(lab for lab in ROOM_TYPES if lab in chosen) + tuple(
            sorted(lab for lab in chosen if lab not in ROOM_TYPES)
        )


def fit(
    corpus: Corpus, fine: bool = False, include_weak: bool = True, exclude: Iterable[str] = (),
    seed: int = SEED, iterations: int = ITERATIONS, distinct: bool | None = None,
) -> tuple[TopicTable, LabelPredictor]:
    """Train L-LDA on ``corpus`` (labelled rooms; weak ones when ``include_weak``)."""
    docs = training_docs(corpus, fine, include_weak, exclude, distinct)
    mdl = _train(docs, seed=seed, iterations=iterations)
    table = _table(mdl, fine)
    return table, LabelPredictor(mdl, table.labels)


@lru_cache(maxsize=4)
def _packaged(fine: bool) -> tuple[TopicTable, LabelPredictor]:
    logger.debug("training L-LDA on the packaged corpus (fine=%s)", fine)
    return fit(load_corpus(), fine=fine)


@lru_cache(maxsize=4)
def topic_table(fine: bool = False) -> TopicTable:
    """The L-LDA result on the packaged corpus (trained once, kept in the disk cache, see
    :mod:`cpscene.cache`)."""
    from cpscene.cache import cached

    return cached("topic_table", (fine,), lambda: _packaged(fine)[0])


def label_predictor(fine: bool = False) -> LabelPredictor:
    return _packaged(fine)[1]


# --------------------------------------------------------------------------- evaluation
def _layout(doc_id: str) -> str:
    # FloorPlan_Train3_2 -> Train3 ; anything else -> the id itself
    parts = doc_id.split("_")
    return parts[1] if len(parts) >= 3 else doc_id


def evaluate(
    corpus: Corpus | None = None, folds: int = 5, threshold: float = LABEL_THRESHOLD, distinct: bool | None = None,
) -> dict[str, Any]:
    """(a) k-fold on the strong-label rooms with their labels hidden (arg-max posterior vs
    truth; training = the other folds plus all weak rooms); (b) weak-label rooms with their
    anchor furniture removed, folds grouped by layout (training = all strong rooms plus the
    weak rooms of the other layouts), labels with posterior >= ``threshold``."""
    corpus = corpus if corpus is not None else load_corpus()
    strong = list(corpus.labelled())
    # (a) stratified deterministic folds: i-th room of each type goes to fold i % k
    fold_of: dict[str, int] = {}
    seen: Counter[str] = Counter()
    for d in sorted(strong, key=lambda d: d.id):
        key = d.labels[0]
        fold_of[d.id] = seen[key] % folds
        seen[key] += 1
    per_type_total: Counter[str] = Counter()
    per_type_ok: Counter[str] = Counter()
    stop = stop_tokens(corpus)
    for f in range(folds):
        test = [d for d in strong if fold_of[d.id] == f]
        if not test:
            continue
        _, pred = fit(corpus, exclude=[d.id for d in test], distinct=distinct)
        for d in test:
            post = pred.posterior(document_words(d, stop=stop, distinct=distinct))
            guess = max(pred.labels, key=lambda lab: (post[lab], -pred.labels.index(lab)))
            per_type_total[d.labels[0]] += 1
            per_type_ok[d.labels[0]] += int(guess in d.labels)
    total = sum(per_type_total.values())
    acc = sum(per_type_ok.values()) / total if total else 0.0
    per_type = {t: per_type_ok[t] / per_type_total[t] for t in ROOM_TYPES if per_type_total[t]}

    # (b) weak rooms, anchors removed, grouped by layout
    weak = [d for d in corpus.weak() if d.labels]
    layouts = sorted({_layout(d.id) for d in weak})
    group = {lay: i % folds for i, lay in enumerate(layouts)}
    anchors = {c for cs in ANCHORS.values() for c in cs}
    tp_: Counter[str] = Counter()
    fp_: Counter[str] = Counter()
    fn_: Counter[str] = Counter()
    n_eval = 0
    for f in range(folds):
        test = [d for d in weak if group[_layout(d.id)] == f]
        if not test:
            continue
        _, pred = fit(corpus, exclude=[d.id for d in test], distinct=distinct)
        for d in test:
            words = document_words(d, stop=stop, drop=anchors, distinct=distinct)
            guessed = set(pred.predict(words, threshold))
            truth = set(d.labels)
            n_eval += 1
            for lab in guessed | truth:
                if lab in guessed and lab in truth:
                    tp_[lab] += 1
                elif lab in guessed:
                    fp_[lab] += 1
                else:
                    fn_[lab] += 1

    def prf(t: int, fp: int, fn: int) -> dict[str, float]:
        p = t / (t + fp) if t + fp else 0.0
        r = t / (t + fn) if t + fn else 0.0
        return {"precision": p, "recall": r, "f1": 2 * p * r / (p + r) if p + r else 0.0}

    labels_b = sorted(set(tp_) | set(fp_) | set(fn_), key=lambda x: (ROOM_TYPES + (x,)).index(x))
    per_label = {lab: {**prf(tp_[lab], fp_[lab], fn_[lab]), "support": tp_[lab] + fn_[lab]} for lab in labels_b}
    micro = prf(sum(tp_.values()), sum(fp_.values()), sum(fn_.values()))
    return {
        "ithor_kfold_accuracy": acc,
        "ithor_kfold": {"folds": folds, "rooms": total, "per_type": per_type},
        "robothor": {
            "micro_f1": micro["f1"],
            "micro_precision": micro["precision"],
            "micro_recall": micro["recall"],
            "per_label": per_label,
            "rooms": n_eval,
            "threshold": threshold,
            "split": f"{folds} folds grouped by layout",
            "anchors_removed": sorted(anchors),
        },
    }


# --------------------------------------------------------------------------- knowledge
def _percentile(values: Sequence[int], q: float) -> int:
    """Nearest-rank percentile of integer values (>= 1 when values is non-empty)."""
    if not values:
        return 0
    s = sorted(values)
    k = max(1, math.ceil(q / 100.0 * len(s)))
    return int(s[k - 1])


def presence_rates(corpus: Corpus, fine: bool = False) -> dict[str, dict[str, float]]:
    """Share of the rooms with label t (strong labels; weak ones for types without strong
    rooms) that contain category c."""
    out: dict[str, dict[str, float]] = {}
    for t in ROOM_TYPES:
        docs = corpus.by_label(t, strong_only=True) or corpus.by_label(t, strong_only=False)
        if not docs:
            continue
        n = len(docs)
        c: Counter[str] = Counter()
        for d in docs:
            c.update(set(d.counts(fine=fine)))
        out[t] = {k: v / n for k, v in c.items()}
    return out


def knowledge_scores(
    corpus: Corpus, annotations: Mapping[str, Mapping[str, Any]], categories: Iterable[str],
) -> dict[str, dict[str, float]]:
    """s(c, t) on 1..5.

    Annotated types (kitchen, living_room, bedroom, bathroom): the ProcTHOR annotation 0/1/2
    mapped to 1/3/5, raised to the corpus presence score ``1 + 4 * presence`` where the corpus
    shows the category more often (ProcTHOR annotates televisions and paintings 0 everywhere
    because it places them by separate wall/receptacle rules). Categories without annotation use
    the presence score alone.

    dining_room and study (no annotation, weak labels only): the contrast of presence between
    weak rooms with and without the label, ``1 + 4 * max(0, (P(c|t) - P(c|not t)) /
    (1 - P(c|not t)))``: 5 for the anchor itself, 1 for a category no more frequent with the
    label than without it.
    """
    cats = list(categories)
    pres = presence_rates(corpus)
    scores: dict[str, dict[str, float]] = {}
    for t in ROOM_TYPES:
        row: dict[str, float] = {}
        key = ANNOTATION_KEYS.get(t)
        if key is not None:
            for c in cats:
                data_score = 1.0 + 4.0 * pres.get(t, {}).get(c, 0.0)
                ann = _annotation(annotations, c, t, key)
                if ann is None:
                    row[c] = data_score
                else:
                    row[c] = max(ANNOTATION_SCORE[int(ann)], data_score)
        else:
            weak = [d for d in corpus.weak() if d.labels]
            with_t = [d for d in weak if t in d.labels]
            without = [d for d in weak if t not in d.labels]
            for c in cats:
                if not with_t:
                    row[c] = 1.0
                    continue
                p_in = sum(1 for d in with_t if any(o.category == c for o in d.objects)) / len(with_t)
                p_out = (
                    sum(1 for d in without if any(o.category == c for o in d.objects)) / len(without)
                    if without else 0.0
                )
                lift = (p_in - p_out) / (1.0 - p_out) if p_out < 1.0 else 0.0
                row[c] = 1.0 + 4.0 * max(0.0, lift)
        scores[t] = row
    return scores


def _annotation(annotations: Mapping[str, Mapping[str, Any]], category: str, room_type: str, key: str) -> int | None:
    """The 0/1/2 annotation of ``category`` for ``room_type``; None when not annotated.

    Accepts the packaged form ``{"types": [...], "rooms": {room_type: 0|1|2}}`` (no THOR type
    behind the category -> not annotated) and the raw form ``{"inKitchens": 0|1|2, ...}``."""
    entry = annotations.get(category)
    if not entry:
        return None
    if "rooms" in entry:
        if "types" in entry and not entry["types"]:
            return None
        v = entry["rooms"].get(room_type)
    else:
        v = entry.get(key)
    return None if v is None else int(v)


def count_priors(corpus: Corpus, fine: bool = False, q: float = COUNT_PERCENTILE) -> dict[str, dict[str, int]]:
    """n(c, t): the ``q``-th (nearest-rank) percentile of c's count over rooms with label t that
    contain c (strong rooms; weak rooms for dining_room and study)."""
    out: dict[str, dict[str, int]] = {}
    for t in ROOM_TYPES:
        docs = corpus.by_label(t, strong_only=True) or corpus.by_label(t, strong_only=False)
        per: dict[str, list[int]] = defaultdict(list)
        for d in docs:
            for c, n in d.counts(fine=fine).items():
                per[c].append(n)
        out[t] = {c: _percentile(v, q) for c, v in per.items()}
    return out


def load_annotations() -> dict[str, dict[str, Any]]:
    """Per category ``{"inKitchens": 0|1|2, ..., "onFloor": bool, "multiplePerRoom": bool}``."""
    from cpscene.data import load_json

    data = load_json("annotations.json")
    if isinstance(data, Mapping) and "categories" in data and isinstance(data["categories"], Mapping):
        data = data["categories"]
    if not isinstance(data, Mapping):
        raise DataError("annotations.json: expected an object keyed by category")
    return {str(k): dict(v) for k, v in data.items() if isinstance(v, Mapping)}


def is_fixture(word: str) -> bool:
    return word in FIXTURES


__all__ = [
    "ANCHORS",
    "ANNOTATION_SCORE",
    "LABEL_THRESHOLD",
    "LabelPredictor",
    "TopicTable",
    "count_priors",
    "document_words",
    "evaluate",
    "fit",
    "knowledge_scores",
    "label_predictor",
    "load_annotations",
    "presence_rates",
    "stop_tokens",
    "topic_table",
]
