"""Designer rules derived from the corpus: which size variants may share a room, and how many
of a coarse category a room may hold.

Both rules are counted over the **strongly labelled** corpus rooms (the 120 iTHOR rooms: one
room each; a RoboTHOR apartment is a whole flat, so two variants in one apartment say nothing
about one room). ``docs/evaluation.md`` lists the counts (this prints
them: ``python -c "import json; from cpscene.rules import packaged_rules, rules_report; print(json.dumps(rules_report(packaged_rules()), indent=1))"``).

- **Size variants.** Two fine categories of one coarse category (``desk_compact`` and
  ``desk_large``) are *compatible* when at least :data:`MIN_ROOMS` strong rooms hold both and
  they are more than ``max_share`` of the strong rooms holding either (the share ``both / either``, as the
  substitutes' co-occurrence share of :mod:`cpscene.lists`); otherwise they are substitutes:
  a room holds at most one of them.
- **Counts.** ``count_max[label][coarse]`` is the largest count of the coarse category (summed
  over its fine variants) in a strong room of the label; labels without strong rooms
  (dining_room, study) have the largest count of their weakly labelled apartments. A room's
  cap is the largest over its labels that have strong rooms (over all its labels when none has;
  a living + dining room gets the living room's one dining table), at least 1 (presence is the
  list's business, not the count's). Where the count
  grows with floor area (Spearman rho > 0 with p < :data:`AREA_P_VALUE` over the label's strong
  rooms, zeros included), the cap is also at most ``ceil(area * density)``, ``density`` the
  largest count per m2 of a strong room of the label that holds the category.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

from cpscene.corpus import Corpus, Document, load_corpus
from cpscene.vocab import ROOM_TYPES

#: default share above which two size variants count as "shown together" (the lists'
#: ``max_cooccurrence`` default).
MAX_SHARE = 0.1
#: ... and in at least this many strong rooms (a pair in one or two of 120 rooms is an exception:
#: the two kitchens with dining_table_small and dining_table_medium).
MIN_ROOMS = 3
STRONG = "strong rooms"
WEAK = "weakly labelled apartments"
#: significance level of the count-area dependence.
AREA_P_VALUE = 0.01


@dataclass(frozen=True)
class VariantPair:
    """Two fine categories of one coarse category and how often strong rooms hold them."""

    a: str
    b: str
    coarse: str
    #: strong rooms holding both / either.
    together: int
    either: int
    compatible: bool

    @property
    def share(self) -> float:
        return self.together / self.either if self.either else 0.0


@dataclass(frozen=True)
class AreaDependence:
    label: str
    coarse: str
    rho: float
    p_value: float
    #: largest count per m2 over the label's strong rooms that hold the category.
    density: float
    rooms: int


@dataclass(frozen=True)
class Rules:
    #: fine category -> coarse category.
    coarse: Mapping[str, str]
    pairs: tuple[VariantPair, ...]
    #: count_max[label][coarse].
    count_max: Mapping[str, Mapping[str, int]]
    #: where the counts of count_max come from, per label.
    count_source: Mapping[str, str]
    area: tuple[AreaDependence, ...]
    max_share: float = MAX_SHARE

    def coarse_of(self, token: str) -> str:
        return self.coarse.get(token, token)

    def compatible(self, a: str, b: str) -> bool:
        """False only for two distinct variants of one coarse category that the corpus does not
        show together."""
        if a == b or self.coarse_of(a) != self.coarse_of(b):
            return True
        key = (a, b) if a < b else (b, a)
        for p in self.pairs:
            if (p.a, p.b) == key:
                return p.compatible
        return False

    def conflicts(self, tokens: Iterable[str]) -> list[tuple[str, str]]:
        """Pairs of ``tokens`` (sorted, each pair sorted) that may not share a room."""
        toks = sorted(set(tokens))
        return [(a, b) for a, b in itertools.combinations(toks, 2) if not self.compatible(a, b)]

    def incompatible_pairs(self) -> list[tuple[str, str]]:
        return [(p.a, p.b) for p in self.pairs if not p.compatible]

    def count_labels(self, labels: Sequence[str]) -> list[str]:
        """The labels whose counts bound a room: those with strong rooms, or all of them when
        none has (a dining room, a study)."""
        strong = [lab for lab in labels if self.count_source.get(lab) == STRONG]
        return strong or list(labels)

    def corpus_max(self, coarse: str, labels: Sequence[str]) -> int:
        """The largest count of ``coarse`` in a corpus room of the room's labels
        (:meth:`count_labels`), at least 1."""
        return max([1] + [int(self.count_max.get(lab, {}).get(coarse, 0)) for lab in self.count_labels(labels)])

    def cap(self, coarse: str, labels: Sequence[str], area: float | None = None) -> int:
        """The count cap of ``coarse`` in a room with ``labels`` and floor ``area`` (m2): the
        corpus maximum over the labels, for each label lowered by its area dependence."""
        best = 1
        for lab in self.count_labels(labels):
            n = int(self.count_max.get(lab, {}).get(coarse, 0))
            if area is not None:
                for dep in self.area:
                    if dep.label == lab and dep.coarse == coarse:
                        n = min(n, max(1, math.ceil(area * dep.density - 1e-9)))
            best = max(best, n)
        return best


def _strong(corpus: Corpus) -> tuple[Document, ...]:
    return corpus.labelled()


def variant_pairs(corpus: Corpus, max_share: float = MAX_SHARE) -> tuple[VariantPair, ...]:
    """Every pair of fine variants of one coarse category with its strong-room counts."""
    coarse: dict[str, str] = {}
    for d in corpus:
        for o in d.objects:
            coarse.setdefault(o.fine_category, o.category)
    strong = [set(d.counts(fine=True)) for d in _strong(corpus)]
    out = []
    for a, b in itertools.combinations(sorted(coarse), 2):
        if coarse[a] != coarse[b]:
            continue
        together = sum(1 for s in strong if a in s and b in s)
        either = sum(1 for s in strong if a in s or b in s)
        share = together / either if either else 0.0
        out.append(VariantPair(a, b, coarse[a], together, either, together >= MIN_ROOMS and share > max_share))
    return tuple(out)


def count_maxima(corpus: Corpus) -> tuple[dict[str, dict[str, int]], dict[str, str]]:
    """(count_max[label][coarse], source per label)."""
    out: dict[str, dict[str, int]] = {}
    source: dict[str, str] = {}
    for t in ROOM_TYPES:
        docs = corpus.by_label(t, strong_only=True)
        source[t] = STRONG
        if not docs:
            docs = tuple(d for d in corpus.weak() if t in d.labels)
            source[t] = WEAK
        row: Counter[str] = Counter()
        for d in docs:
            for c, n in d.counts().items():
                row[c] = max(row[c], n)
        out[t] = dict(sorted(row.items()))
    return out, source


def area_dependences(corpus: Corpus, p_value: float = AREA_P_VALUE) -> tuple[AreaDependence, ...]:
    """(label, coarse) pairs whose count grows with floor area in the strong rooms."""
    from scipy.stats import spearmanr

    out = []
    for t in ROOM_TYPES:
        docs = [d for d in corpus.by_label(t, strong_only=True) if d.area > 0]
        if len(docs) < 5 or len({d.area for d in docs}) < 2:
            continue
        cats = sorted({c for d in docs for c in d.counts()})
        for c in cats:
            ys = [d.counts().get(c, 0) for d in docs]
            if len(set(ys)) < 2:
                continue
            res = spearmanr([d.area for d in docs], ys)
            rho, p = float(res.statistic), float(res.pvalue)
            if rho > 0 and p < p_value:
                density = max(n / d.area for d, n in zip(docs, ys, strict=True) if n > 0)
                out.append(AreaDependence(t, c, rho, p, density, sum(1 for n in ys if n > 0)))
    return tuple(out)


def derive_rules(corpus: Corpus, max_share: float = MAX_SHARE) -> Rules:
    coarse: dict[str, str] = {}
    for d in corpus:
        for o in d.objects:
            coarse.setdefault(o.fine_category, o.category)
            coarse.setdefault(o.category, o.category)
    counts, source = count_maxima(corpus)
    return Rules(
        coarse=coarse, pairs=variant_pairs(corpus, max_share), count_max=counts, count_source=source,
        area=area_dependences(corpus), max_share=max_share,
    )


@lru_cache(maxsize=4)
def packaged_rules(max_share: float = MAX_SHARE) -> Rules:
    """The rules of the packaged corpus (cached)."""
    return derive_rules(load_corpus(), max_share)


def rules_report(rules: Rules) -> dict[str, object]:
    """The rules' counts as plain data (for the docs and ``cpscene lists --rules``)."""
    return {
        "max_share": rules.max_share,
        "variant_pairs": [
            {"a": p.a, "b": p.b, "coarse": p.coarse, "together": p.together, "either": p.either,
             "share": round(p.share, 4), "compatible": p.compatible}
            for p in rules.pairs
        ],
        "count_max": {t: dict(row) for t, row in rules.count_max.items()},
        "count_source": dict(rules.count_source),
        "area": [
            {"label": a.label, "coarse": a.coarse, "rho": round(a.rho, 3), "p_value": round(a.p_value, 5),
             "density_per_m2": round(a.density, 4), "rooms": a.rooms}
            for a in rules.area
        ],
    }


__all__ = [
    "AREA_P_VALUE",
    "MAX_SHARE",
    "MIN_ROOMS",
    "AreaDependence",
    "Rules",
    "VariantPair",
    "area_dependences",
    "count_maxima",
    "derive_rules",
    "packaged_rules",
    "rules_report",
    "variant_pairs",
]
