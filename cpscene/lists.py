"""Category lists: GloVe similarity, substitute splits, candidate lists, the list problem.

Steps (see ``docs/recommendation.md``):

1. Co-occurrence ``X[i, j]`` = number of rooms (documents) in which tokens i and j are both
   present (i != j; the diagonal is 0, several copies of a category are not "context").
   Tokens are the list tokens (fine categories, see :data:`FINE_LISTS`) plus fixtures, as
   in the topic model, without the per-source stop tokens.
2. GloVe on ``X`` in numpy: full-batch AdaGrad, ``f(x) = min(1, x / x_max) ** 0.75``,
   ``x_max`` = the 75th percentile of the non-zero counts (the paper's / GloVe's 100 is
   larger than almost every count here), dimension 8, fixed seed; vectors ``W + C``.
3. Substitutes: pairs of recommendable tokens with cosine >= ``similarity_threshold`` and
   direct co-occurrence share ``X[i, j] / |rooms with i or j|`` <= ``max_cooccurrence``.
4. A room type's candidate list: tokens with ``p(c | t) >= min_probability``, ranked by the
   contribution ``p(c | t) * s(c, t)``, the first ``max_categories``. Iterated pairwise
   checks split it: while some variant holds a substitute pair (a, b) it is replaced by the
   two variants without b and without a.
5. A room's options: the cartesian product of its labels' variants (union of categories),
   scored with the match expectation ``E = sum_c sum_l p(c | l) s(c, l)`` (``sum``) or that
   divided by the number of labels (``normalised``).
"""

from __future__ import annotations

import itertools
import math
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from cpscene.corpus import Corpus, load_corpus
from cpscene.errors import InfeasibleError, InputError
from cpscene.formulation import Formulation, HParams, ListParams
from cpscene.house import House
from cpscene.listform import interchangeable_rooms
from cpscene.problem import ListOption, ListProblem, ListRoom
from cpscene.rules import Rules, derive_rules
from cpscene.topics import (
    TopicTable,
    count_priors,
    document_words,
    fit,
    knowledge_scores,
    load_annotations,
    stop_tokens,
    topic_table,
)
from cpscene.vocab import CATEGORIES, FIXTURES, ROOM_TYPES

#: Lists are made of fine categories (``fine_category`` of corpus objects and catalog
#: instances, e.g. bed_single / bed_double); categories without a split keep their name.
FINE_LISTS = True

GLOVE_DIM = 8
GLOVE_ITERATIONS = 3000
GLOVE_LR = 0.05
GLOVE_ALPHA = 0.75
GLOVE_XMAX_PERCENTILE = 75.0
GLOVE_SEED = 7

#: Fallback when GloVe finds no substitute pair at the threshold (it does not on the packaged
#: corpus, see docs/recommendation.md): the PPMI + truncated-SVD cosine (dimension
#: :data:`GLOVE_DIM`) at the same threshold, among sibling fine categories (variants of one
#: coarse category) only, since on 195 rooms PPMI-SVD also rates rare tokens (4 rooms) as
#: near-identical to unrelated ones.
FALLBACK = True

#: One size variant per coarse category per room unless the corpus shows the pair together
#: (:mod:`cpscene.rules`): the lists are split at those pairs, the count caps bound theta_max.
VARIANT_RULE = True

#: A room type's variants also come without one or two of their optional (non-typical)
#: categories (:func:`reduced_variants`), so that rooms of one type can differ where the type
#: has few variants (a bathroom: toilet, side table, tall dresser) or many rooms (16-20 bedrooms
#: of a hotel floor). With the default distinct H2 a reduced list pays already for two rooms
#: (the expectation H2 alone: only from three rooms on, docs/formulation.md).
SUBLISTS = True
#: the most optional categories one reduced variant drops (every subset of 1..MAX_DROPPED).
MAX_DROPPED = 2
#: the knowledge score of a typical category (never dropped by :func:`reduced_variants`).
TYPICAL_SCORE = 5.0

#: A category enters a room type's list only with knowledge score >= this (2 is midway
#: between "never" (1) and "possible" (3)).
MIN_LIST_SCORE = 2.0


# --------------------------------------------------------------------------- co-occurrence
@dataclass(frozen=True)
class Cooccurrence:
    tokens: tuple[str, ...]
    #: X[i, j] = rooms where both are present (diagonal 0).
    counts: np.ndarray
    #: rooms where token i is present.
    df: np.ndarray
    n_docs: int

    def index(self, token: str) -> int:
        return self.tokens.index(token)

    def share(self, a: str, b: str) -> float:
        i, j = self.index(a), self.index(b)
        union = self.df[i] + self.df[j] - self.counts[i, j]
        return float(self.counts[i, j] / union) if union > 0 else 0.0


def cooccurrence(corpus: Corpus, fine: bool = FINE_LISTS) -> Cooccurrence:
    stop = stop_tokens(corpus, fine=fine)
    sets = [set(document_words(d, fine=fine, stop=stop)) for d in corpus]
    tokens = tuple(sorted(set().union(*sets))) if sets else ()
    idx = {t: i for i, t in enumerate(tokens)}
    n = len(tokens)
    x = np.zeros((n, n))
    df = np.zeros(n)
    for s in sets:
        ids = sorted(idx[t] for t in s)
        for i in ids:
            df[i] += 1
        for i, j in itertools.combinations(ids, 2):
            x[i, j] += 1
            x[j, i] += 1
    return Cooccurrence(tokens, x, df, len(sets))


# --------------------------------------------------------------------------- GloVe
def glove(
    x: np.ndarray, dim: int = GLOVE_DIM, iterations: int = GLOVE_ITERATIONS, lr: float = GLOVE_LR,
    alpha: float = GLOVE_ALPHA, x_max: float | None = None, seed: int = GLOVE_SEED,
) -> np.ndarray:
    """GloVe vectors ``W + C`` of the square count matrix ``x`` (zeros carry no weight)."""
    n = x.shape[0]
    mask = x > 0
    if x_max is None:
        nz = x[mask]
        x_max = float(np.percentile(nz, GLOVE_XMAX_PERCENTILE)) if nz.size else 1.0
    rng = np.random.default_rng(seed)
    w = (rng.random((n, dim)) - 0.5) / dim
    c = (rng.random((n, dim)) - 0.5) / dim
    bw = np.zeros(n)
    bc = np.zeros(n)
    log_x = np.where(mask, np.log(np.where(mask, x, 1.0)), 0.0)
    f = np.where(mask, np.minimum(1.0, x / x_max) ** alpha, 0.0)
    gw2 = np.full_like(w, 0.1)
    gc2 = np.full_like(c, 0.1)
    gbw2 = np.full(n, 0.1)
    gbc2 = np.full(n, 0.1)
    for _ in range(iterations):
        diff = (w @ c.T + bw[:, None] + bc[None, :] - log_x) * mask
        fd = 2.0 * f * diff
        g_w = fd @ c
        g_c = fd.T @ w
        g_bw = fd.sum(axis=1)
        g_bc = fd.sum(axis=0)
        gw2 += g_w**2
        gc2 += g_c**2
        gbw2 += g_bw**2
        gbc2 += g_bc**2
        w -= lr * g_w / np.sqrt(gw2)
        c -= lr * g_c / np.sqrt(gc2)
        bw -= lr * g_bw / np.sqrt(gbw2)
        bc -= lr * g_bc / np.sqrt(gbc2)
    return w + c


def ppmi_svd(x: np.ndarray, dim: int = GLOVE_DIM) -> np.ndarray:
    """Deterministic cross-check: rows of U * sqrt(S) of the truncated SVD of PPMI(x)."""
    total = x.sum()
    if total <= 0:
        return np.zeros((x.shape[0], dim))
    row = x.sum(axis=1, keepdims=True)
    col = x.sum(axis=0, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        pmi = np.log(x * total / (row @ col))
    ppmi = np.where(np.isfinite(pmi) & (pmi > 0), pmi, 0.0)
    u, s, _ = np.linalg.svd(ppmi)
    k = min(dim, len(s))
    return np.asarray(u[:, :k] * np.sqrt(s[:k]))


def cosine_matrix(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    u = v / np.where(norm > 0, norm, 1.0)
    return np.asarray(u @ u.T)


@dataclass(frozen=True)
class Substitute:
    a: str
    b: str
    cosine: float
    cooccurrence: float
    ppmi_svd_cosine: float


def similarities(co: Cooccurrence, candidates: Sequence[str]) -> list[Substitute]:
    """GloVe and PPMI-SVD cosines and co-occurrence shares of every candidate pair."""
    cos_g = cosine_matrix(glove(co.counts))
    cos_p = cosine_matrix(ppmi_svd(co.counts))
    cands = [c for c in candidates if c in co.tokens]
    out = []
    for a, b in itertools.combinations(sorted(cands), 2):
        i, j = co.index(a), co.index(b)
        out.append(Substitute(a, b, float(cos_g[i, j]), co.share(a, b), float(cos_p[i, j])))
    return out


def substitutes(
    pairs: Sequence[Substitute], params: ListParams, coarse: Mapping[str, str] | None = None,
    fallback: bool = FALLBACK,
) -> tuple[list[Substitute], str]:
    """Substitute pairs and the method that found them (``glove``, ``ppmi_svd_siblings`` or
    ``none``)."""
    low = [s for s in pairs if s.cooccurrence <= params.max_cooccurrence]
    found = [s for s in low if s.cosine >= params.similarity_threshold]
    if found:
        return found, "glove"
    if fallback and coarse is not None:
        found = [
            s for s in low
            if s.ppmi_svd_cosine >= params.similarity_threshold and coarse.get(s.a, s.a) == coarse.get(s.b, s.b)
        ]
        if found:
            return found, "ppmi_svd_siblings"
    return [], "none"


def split_list(
    categories: Sequence[str], subs: Sequence[Substitute | tuple[str, str]]
) -> list[tuple[str, ...]]:
    """Iterated pairwise substitutional checks: variants with no substitute pair inside
    (``subs``: Substitute records or plain pairs of tokens)."""
    pairs = [(s.a, s.b) if isinstance(s, Substitute) else (s[0], s[1]) for s in subs]
    variants: list[tuple[str, ...]] = [tuple(categories)]
    done: list[tuple[str, ...]] = []
    while variants:
        v = variants.pop(0)
        hit = next(((a, b) for a, b in pairs if a in v and b in v), None)
        if hit is None:
            if v not in done:
                done.append(v)
            continue
        a, b = hit
        variants.append(tuple(c for c in v if c != b))
        variants.append(tuple(c for c in v if c != a))
    # drop variants that are subsets of another (they can only score less)
    return [v for v in done if not any(set(v) < set(w) for w in done)]


# --------------------------------------------------------------------------- category model
@dataclass(frozen=True)
class CategoryModel:
    """What the list and instance stages need, all keyed by list token (fine category)."""

    fine: bool
    #: p[room_type][token] from L-LDA (fixtures included, they are never listed).
    p: Mapping[str, Mapping[str, float]]
    #: scores[room_type][token] on 1..5.
    scores: Mapping[str, Mapping[str, float]]
    #: count_max[room_type][token] = n(c, t).
    count_max: Mapping[str, Mapping[str, int]]
    #: lists[room_type] = the split variants (ranked categories).
    lists: Mapping[str, tuple[tuple[str, ...], ...]]
    #: list token -> coarse category of cpscene.vocab.CATEGORIES.
    coarse: Mapping[str, str]
    substitutes: tuple[Substitute, ...] = ()
    score_threshold: float = 2.5
    multilabel: str = "sum"
    #: which similarity found the substitutes (glove | ppmi_svd_siblings | none).
    similarity_method: str = "glove"
    #: similarity figures of every pair of recommendable tokens (for reports).
    pairs: tuple[Substitute, ...] = ()
    #: the corpus rules (size variants that may share a room, count caps); None: no rules.
    rules: Rules | None = None

    def conflicts(self, tokens: Iterable[str]) -> list[tuple[str, str]]:
        """Pairs of ``tokens`` that may not share a room (size variants the corpus does not
        show together)."""
        return self.rules.conflicts(tokens) if self.rules is not None else []

    def score(self, category: str, label: str) -> float:
        return float(self.scores.get(label, {}).get(category, 1.0))

    def prob(self, category: str, label: str) -> float:
        return float(self.p.get(label, {}).get(category, 0.0))

    def theta_min(self, category: str, labels: Sequence[str], categories: Sequence[str] | None = None) -> int:
        """1 when the category's knowledge score exceeds the threshold for any label and it is
        the representative of its coarse category: the most probable of the coarse category's
        tokens in ``categories`` (the room's list; default all tokens), so that a list with
        dining_table_small and dining_table_large requires one dining table, not two."""
        if not any(self.score(category, lab) > self.score_threshold for lab in labels):
            return 0
        base = self.coarse.get(category, category)
        pool = [c for c in (categories if categories is not None else self.coarse) if self.coarse.get(c, c) == base]
        if category not in pool:
            pool.append(category)
        rep = max(pool, key=lambda c: (sum(self.prob(c, lab) for lab in labels), c))
        return int(rep == category)

    def theta_max(
        self, category: str, labels: Sequence[str], categories: Sequence[str] | None = None,
        area: float | None = None,
    ) -> int:
        """The largest count prior over the room's labels (at least 1), within the corpus cap
        of its coarse category (:meth:`cpscene.rules.Rules.cap` for the labels and ``area``).
        Variants of one coarse category in ``categories`` (the list) share the cap: in
        representative order (:meth:`theta_min`'s), each takes what its prior asks, leaving
        the later ones their theta_min."""
        tmin = self.theta_min(category, labels, categories)
        n = max(1, max((int(self.count_max.get(lab, {}).get(category, 0)) for lab in labels), default=0), tmin)
        if self.rules is None:
            return n
        base = self.coarse.get(category, category)
        cap = self.rules.cap(base, labels, area)
        pool = [c for c in (categories if categories is not None else [category]) if self.coarse.get(c, c) == base]
        if category not in pool:
            pool.append(category)
        pool.sort(key=lambda c: (-sum(self.prob(c, lab) for lab in labels), c))
        left = cap
        for k, c in enumerate(pool):
            reserve = sum(self.theta_min(d, labels, categories) for d in pool[k + 1:])
            prior = max(1, max((int(self.count_max.get(lab, {}).get(c, 0)) for lab in labels), default=0))
            mine = max(self.theta_min(c, labels, categories), min(prior, left - reserve))
            if c == category:
                return max(tmin, mine)
            left -= mine
        return n

    def expectation(self, categories: Sequence[str], labels: Sequence[str]) -> float:
        """E(L, R) = sum_c sum_l p(c | l) s(c, l); divided by |labels| when normalised."""
        labs = [lab for lab in labels if lab in self.p]
        total = sum(self.prob(c, lab) * self.score(c, lab) for c in sorted(set(categories)) for lab in labs)
        if self.multilabel == "normalised" and labs:
            total /= len(labs)
        return total

    def room_p(self, labels: Sequence[str]) -> dict[str, float]:
        out: dict[str, float] = defaultdict(float)
        labs = [lab for lab in labels if lab in self.p]
        for lab in labs:
            for c, v in self.p[lab].items():
                out[c] += v
        if self.multilabel == "normalised" and labs:
            out = defaultdict(float, {c: v / len(labs) for c, v in out.items()})
        return dict(out)

    def tokens_of(self, category: str) -> tuple[str, ...]:
        """List tokens that belong to coarse ``category`` (or the token itself)."""
        return tuple(sorted(t for t, c in self.coarse.items() if c == category or t == category))


def coarse_map(corpus: Corpus) -> dict[str, str]:
    out: dict[str, str] = {}
    for d in corpus:
        for o in d.objects:
            out.setdefault(o.fine_category, o.category)
            out.setdefault(o.category, o.category)
    return out


def candidate_list(
    table: TopicTable, scores: Mapping[str, Mapping[str, float]], coarse: Mapping[str, str],
    room_type: str, params: ListParams,
) -> list[str]:
    """Recommendable tokens with p >= min_probability and s >= MIN_LIST_SCORE, ranked by
    p * s, at most max_categories."""
    p = table.p.get(room_type, {})
    cands = [
        (p[t] * scores.get(room_type, {}).get(t, 1.0), t) for t in p
        if t not in FIXTURES and coarse.get(t, t) in CATEGORIES and p[t] >= params.min_probability
        and scores.get(room_type, {}).get(t, 1.0) >= MIN_LIST_SCORE
    ]
    cands.sort(key=lambda x: (-x[0], x[1]))
    return [t for _, t in cands[: params.max_categories]]


def reduced_variants(
    variants: Sequence[tuple[str, ...]], p: Mapping[str, float], scores: Mapping[str, float],
    coarse: Mapping[str, str], grouped: frozenset[tuple[str, str]], score_threshold: float,
    max_dropped: int = MAX_DROPPED,
) -> list[tuple[str, ...]]:
    """Per variant, the variants without every set of 1..``max_dropped`` of its optional
    categories: those that are not typical of the type (knowledge score < 5) but required once
    listed (score above ``score_threshold``, so the lists really differ in what is placed) and not
    in a spatial group (``grouped``: sorted coarse pairs, :func:`cpscene.groups.grouped_pairs`)
    with another category of the variant (the desk's chair, the sofa's coffee table stay); at
    least one category stays, and a list that is a variant already is not repeated. Ordered by
    variant, then by the number dropped, then by the dropped categories' value (p * s, least
    valuable first)."""

    def in_group(c: str, v: Sequence[str]) -> bool:
        a = coarse.get(c, c)
        return any(tuple(sorted((a, coarse.get(d, d)))) in grouped for d in v if d != c)

    def value(c: str) -> float:
        return p.get(c, 0.0) * scores.get(c, 1.0)

    out: list[tuple[str, ...]] = []
    for v in variants:
        optional = sorted(
            (c for c in v if score_threshold < scores.get(c, 1.0) < TYPICAL_SCORE and not in_group(c, v)),
            key=lambda c: (value(c), c),
        )
        drops = [d for k in range(1, max_dropped + 1) for d in itertools.combinations(optional, k)]
        drops.sort(key=lambda d: (len(d), sum(value(c) for c in d), d))
        for d in drops:
            w = tuple(c for c in v if c not in d)
            if w and w not in variants and w not in out:
                out.append(w)
    return out


def build_category_model(
    corpus: Corpus, annotations: Mapping[str, Mapping[str, Any]], params: ListParams | None = None,
    h: HParams | None = None, fine: bool = FINE_LISTS, table: TopicTable | None = None,
) -> CategoryModel:
    params = params or ListParams()
    h = h or HParams()
    if table is None:
        table, _ = fit(corpus, fine=fine)
    coarse = coarse_map(corpus)
    tokens = sorted({t for t in coarse if coarse[t] in CATEGORIES})
    coarse_scores = knowledge_scores(corpus, annotations, sorted(set(coarse.values())))
    scores = {t: {tok: coarse_scores[t].get(coarse[tok], 1.0) for tok in tokens} for t in coarse_scores}
    counts = count_priors(corpus, fine=fine)
    co = cooccurrence(corpus, fine=fine)
    rec = [t for t in tokens if t in co.tokens]
    all_pairs = similarities(co, rec)
    subs, method = substitutes(all_pairs, params, coarse)
    rules = derive_rules(corpus, params.max_cooccurrence) if VARIANT_RULE else None
    split_by: list[Substitute | tuple[str, str]] = [*subs, *(rules.incompatible_pairs() if rules else [])]
    lists: dict[str, tuple[tuple[str, ...], ...]] = {}
    grouped: frozenset[tuple[str, str]] | None = None
    for t in ROOM_TYPES:
        if t not in table.p:
            continue
        base = candidate_list(table, scores, coarse, t, params)
        variants = split_list(base, split_by)
        if SUBLISTS:
            if grouped is None:
                from cpscene.groups import grouped_pairs

                grouped = grouped_pairs(corpus)
            variants += reduced_variants(variants, table.p.get(t, {}), scores.get(t, {}), coarse, grouped,
                                         h.score_threshold)
        lists[t] = tuple(variants)
    return CategoryModel(
        fine=fine, p=table.p, scores=scores, count_max=counts, lists=lists, coarse=coarse,
        substitutes=tuple(subs), score_threshold=h.score_threshold, multilabel=h.multilabel,
        similarity_method=method, pairs=tuple(all_pairs), rules=rules,
    )


@lru_cache(maxsize=8)
def _packaged_model(params: ListParams, h: HParams, fine: bool) -> CategoryModel:
    from cpscene.cache import cached

    return cached("category_model", (params, h, fine), lambda: build_category_model(
        load_corpus(), load_annotations(), params, h, fine, table=topic_table(fine)
    ))


def category_model(formulation: Formulation | None = None, fine: bool = FINE_LISTS) -> CategoryModel:
    """The category model of the packaged data for ``formulation`` (cached)."""
    f = formulation or Formulation()
    return _packaged_model(f.lists, f.h, fine)


# --------------------------------------------------------------------------- list problem
def room_options(
    model: CategoryModel, labels: Sequence[str], required: Sequence[str] = (), forbidden: Sequence[str] = (),
) -> tuple[ListOption, ...]:
    """The cartesian product of the labels' variants, with required/forbidden applied."""
    labs = [lab for lab in labels if lab in model.lists]
    if not labs:
        raise InputError(f"no category list for room labels {list(labels)}")
    banned = set(forbidden)
    opts: dict[frozenset[str], ListOption] = {}
    for combo_idx in itertools.product(*(range(len(model.lists[lab])) for lab in labs)):
        cats: list[str] = []
        for lab, k in zip(labs, combo_idx, strict=True):
            for c in model.lists[lab][k]:
                if c not in cats:
                    cats.append(c)
        cats = [c for c in cats if c not in banned and model.coarse.get(c, c) not in banned]
        for r in required:
            if any(c == r or model.coarse.get(c, c) == r for c in cats):
                continue
            toks = [t for t in model.tokens_of(r) if t not in banned] or [r]
            best = max(toks, key=lambda t: (sum(model.prob(t, lab) for lab in labs), t))
            cats.append(best)
        oid = "+".join(f"{lab}.{k}" for lab, k in zip(labs, combo_idx, strict=True))
        # the labels' variants may bring two size variants of one category together (a living
        # room's dining_table_small with a dining room's dining_table_large): split again
        variants = split_list(cats, model.conflicts(cats)) if len(labs) > 1 else [tuple(cats)]
        variants = [
            v for v in variants
            if all(any(c == r or model.coarse.get(c, c) == r for c in v) for r in required)
        ] or variants
        for j, v in enumerate(variants):
            key = frozenset(v)
            vid = oid if len(variants) == 1 else f"{oid}.{chr(ord('a') + j)}"
            contrib = tuple((c, model.expectation([c], labs)) for c in v)
            opt = ListOption(id=vid, categories=tuple(v), score=model.expectation(v, labs), contributions=contrib)
            if key not in opts:
                opts[key] = opt
    return tuple(opts.values())


def build_list_problem(
    house: House, formulation: Formulation | None = None, model: CategoryModel | None = None
) -> ListProblem:
    """One :class:`ListRoom` per house room, its options from the category model."""
    f = formulation or Formulation()
    m = model or category_model(f)
    rooms = []
    # the options depend on the labels, required and forbidden categories only: a building's
    # many bedrooms share one computation
    seen: dict[tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]], tuple[ListOption, ...]] = {}
    for r in house.rooms:
        key = (tuple(r.labels), tuple(r.required), tuple(r.forbidden))
        try:
            opts = seen[key] if key in seen else seen.setdefault(key, room_options(m, *key))
        except InputError as exc:
            raise InputError(str(exc), f"room {r.id}") from exc
        rooms.append(ListRoom(room_id=r.id, labels=tuple(r.labels), options=opts))
    conflicts = tuple(m.rules.incompatible_pairs()) if m.rules is not None else ()
    return ListProblem(name=house.name, rooms=tuple(rooms), formulation=f, conflicts=conflicts)


# --------------------------------------------------------------------------- evaluation
def jaccard_distance(a: Sequence[str], b: Sequence[str]) -> float:
    sa, sb = set(a), set(b)
    union = sa | sb
    return 1.0 - len(sa & sb) / len(union) if union else 0.0


def expectation_distance(a: ListOption, b: ListOption) -> float:
    """Half the match expectation of the lists' symmetric difference: categories only in ``a``
    valued by ``a``'s contributions, only in ``b`` by ``b``'s. 0 for identical lists; in the
    units of H1, so lambda = 1 trades one unit of dissimilarity for one of match expectation.
    Options without contributions fall back to a uniform share of their score."""

    def value(o: ListOption, cats: set[str]) -> float:
        if o.contributions:
            return sum(o.contribution(c) for c in sorted(cats))
        return o.score * len(cats) / len(o.categories) if o.categories else 0.0

    sa, sb = set(a.categories), set(b.categories)
    return 0.5 * (value(a, sa - sb) + value(b, sb - sa))


def distinct_unit(room: ListRoom) -> float:
    """The value of one mean category of the room: its best-scoring option's score divided by
    its number of categories (first such option; 0 without categories)."""
    if not room.options:
        return 0.0
    best = max(room.options, key=lambda o: o.score)
    return best.score / len(best.categories) if best.categories else 0.0


def pair_unit(lp: ListProblem, i: int, j: int) -> float:
    """The ``distinct`` H2's reward for rooms i and j holding different lists: the mean of the
    two rooms' :func:`distinct_unit` (0 for the other forms)."""
    if lp.formulation.h.h2 != "distinct":
        return 0.0
    return 0.5 * (distinct_unit(lp.rooms[i]) + distinct_unit(lp.rooms[j]))


def pair_distance(a: ListOption, b: ListOption, h2: str, unit: float = 0.0) -> float:
    """The H2 dissimilarity of two rooms' options for ``h2`` in {expectation, distinct,
    jaccard}; ``distinct`` adds ``unit`` (:func:`pair_unit`) when the category sets differ."""
    if h2 == "jaccard":
        return jaccard_distance(a.categories, b.categories)
    d = expectation_distance(a, b)
    if h2 == "distinct" and set(a.categories) != set(b.categories):
        d += unit
    return d


def label_pairs(lp: ListProblem) -> list[tuple[int, int]]:
    """Index pairs of rooms that share at least one label."""
    return [
        (i, j) for i, j in itertools.combinations(range(len(lp.rooms)), 2)
        if set(lp.rooms[i].labels) & set(lp.rooms[j].labels)
    ]


def group_pairs(lp: ListProblem, groups: Sequence[Sequence[int]]) -> list[tuple[int, int]]:
    """Index pairs ``g <= h`` of ``groups`` (of interchangeable rooms, :func:`cpscene.listform.interchangeable_rooms`)
    whose rooms share a label: ``(g, g)`` when the group holds two or more rooms with a label. The room pairs
    of :func:`label_pairs` are exactly the pairs inside and between these groups, without a loop over pairs of
    rooms."""
    labels = [set(lp.rooms[rooms[0]].labels) for rooms in groups]
    return [
        (g, h) for g in range(len(groups)) for h in range(g, len(groups))
        if labels[g] & labels[h] and (g != h or len(groups[g]) > 1)
    ]


def repeated_rooms(lp: ListProblem) -> set[int]:
    """Rooms that share a label with another room."""
    groups = interchangeable_rooms(lp)
    return {k for g, h in group_pairs(lp, groups) for k in (*groups[g], *groups[h])}


def evaluate_lists(lp: ListProblem, choice: Mapping[str, str]) -> dict[str, float]:
    """Exact H1, H2 and H = H1 + lambda * H2 (floats) of a choice {room_id: option_id}.

    H2 is summed over the room pairs of :func:`label_pairs` grouped by what a pair's distance
    depends on (the two rooms' interchangeable groups and chosen options): each distinct pair of
    lists is valued once and counted with its multiplicity, so the cost grows with groups and
    options, not with pairs of rooms."""
    lam = lp.formulation.weights.lam
    chosen_index = []
    for r in lp.rooms:
        if r.room_id not in choice:
            raise InputError("no option chosen", f"room {r.room_id}")
        chosen_index.append(_option_index(r, choice[r.room_id]))
    chosen = [r.options[i] for r, i in zip(lp.rooms, chosen_index, strict=True)]
    if lp.formulation.h.h2 == "paper":
        rep = repeated_rooms(lp)
        h1 = sum(o.score for k, o in enumerate(chosen) if k not in rep)
        h2 = sum(o.score for k, o in enumerate(chosen) if k in rep)
    else:
        h1 = sum(o.score for o in chosen)
        h2 = _grouped_h2(lp, chosen_index)
    return {"H1": h1, "H2": h2, "H": h1 + lam * h2, "lambda": lam}


def _grouped_h2(lp: ListProblem, index: Sequence[int]) -> float:
    """H2 of a choice (option index per room) for the pairwise forms, by groups (see
    :func:`evaluate_lists`)."""
    form = lp.formulation.h.h2
    groups = interchangeable_rooms(lp)
    counts = [Counter(index[i] for i in rooms) for rooms in groups]
    units = [distinct_unit(lp.rooms[rooms[0]]) for rooms in groups] if form == "distinct" else [0.0] * len(groups)
    total = 0.0
    for g, h in group_pairs(lp, groups):
        og, oh = lp.rooms[groups[g][0]].options, lp.rooms[groups[h][0]].options
        unit = 0.5 * (units[g] + units[h])
        for a, ma in sorted(counts[g].items()):
            for b, mb in sorted(counts[h].items()):
                if g == h and a > b:
                    continue
                mult = math.comb(ma, 2) if g == h and a == b else ma * mb
                if mult:
                    total += mult * pair_distance(og[a], oh[b], form, unit)
    return total


def _option_index(room: ListRoom, option_id: str) -> int:
    for i, o in enumerate(room.options):
        if o.id == option_id:
            return i
    raise InputError(f"unknown option {option_id!r}", f"room {room.room_id}")


def greedy_lists(lp: ListProblem) -> list[int]:
    """A good choice without a solver (option index per room, conflicting options skipped): the
    better by exact H of every room's best-scoring option and a sequential greedy, in which each
    room takes the option with the largest exact gain of H given the rooms before it (its score,
    weighted by lambda for a repeated room under ``paper``, plus lambda times its distance to
    every earlier room sharing a label). The list model's hint and its fallback.

    The earlier rooms are counted per interchangeable group and chosen option, and an option's
    distances to a (group, option) are computed once, so the cost grows with rooms times the
    options in use, not with pairs of rooms."""
    lam = lp.formulation.weights.lam
    h2 = lp.formulation.h.h2
    allowed = [[i for i, o in enumerate(r.options) if not lp.option_conflicts(o)] or list(range(len(r.options)))
               for r in lp.rooms]

    def top(r: ListRoom, a: list[int]) -> int:
        return max(a, key=lambda i: (r.options[i].score, -i))

    best = [top(r, a) for r, a in zip(lp.rooms, allowed, strict=True)]
    if h2 == "paper" or lam == 0:
        return best
    groups = interchangeable_rooms(lp)
    group_of = {i: g for g, rooms in enumerate(groups) for i in rooms}
    partners: dict[int, list[int]] = defaultdict(list)
    for g, h in group_pairs(lp, groups):
        partners[g].append(h)
        if h != g:
            partners[h].append(g)
    units = [distinct_unit(lp.rooms[rooms[0]]) for rooms in groups] if h2 == "distinct" else [0.0] * len(groups)
    taken: list[Counter[int]] = [Counter() for _ in groups]
    columns: dict[tuple[int, int, int], np.ndarray] = {}
    tables = _distance_tables(lp, groups, allowed) if h2 in ("expectation", "distinct") else None

    def column(g: int, h: int, b: int) -> np.ndarray:
        """Distances of group g's allowed options to option b of group h."""
        key = (g, h, b)
        if key not in columns:
            unit = 0.5 * (units[g] + units[h])
            tg, th = (tables[g], tables[h]) if tables is not None else (None, None)
            if tg is not None and th is not None:
                (inc_g, val_g, score_g, size_g), (inc_h, val_h, score_h, size_h) = tg, th
                rows = allowed[groups[g][0]]
                shared = inc_g[rows] * inc_h[b]  # the categories each of g's options shares with b
                d = 0.5 * (score_g[rows] + score_h[b] - shared @ (val_g + val_h))
                if unit:
                    same = (shared.sum(axis=1) == size_g[rows]) & (size_g[rows] == size_h[b])
                    d = d + unit * ~same
                columns[key] = d
            else:
                other = lp.rooms[groups[h][0]].options[b]
                opts = lp.rooms[groups[g][0]].options
                columns[key] = np.array([pair_distance(other, opts[i], h2, unit) for i in allowed[groups[g][0]]])
        return columns[key]

    greedy: list[int] = []
    for k, r in enumerate(lp.rooms):
        g = group_of[k]
        gain = np.array([r.options[i].score for i in allowed[k]], dtype=float)
        dist = np.zeros_like(gain)
        for h in partners[g]:
            for b, m in sorted(taken[h].items()):
                dist += m * column(g, h, b)
        gain += lam * dist
        choice = allowed[k][int(np.argmax(gain))]
        greedy.append(choice)
        taken[g][choice] += 1

    def value(index: list[int]) -> float:
        return evaluate_lists(lp, {r.room_id: r.options[i].id for r, i in zip(lp.rooms, index, strict=True)})["H"]

    return greedy if value(greedy) > value(best) else best


def _distance_tables(
    lp: ListProblem, groups: Sequence[Sequence[int]], allowed: Sequence[Sequence[int]],
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None]:
    """Per group, for :func:`greedy_lists`' vectorised distances: the incidence matrix (the group's
    options x the house's categories), the categories' contributions, the options' scores and
    sizes; None for a group whose options do not carry consistent contributions (its distances are
    computed one by one). With those, :func:`expectation_distance` of options A and B is
    ``1/2 (s_A + s_B - sum_{c in A and B} (E_A(c) + E_B(c)))`` (equal up to float rounding)."""
    from cpscene.listform import _contributions

    cats = sorted({c for r in lp.rooms for o in r.options for c in o.categories})
    col = {c: k for k, c in enumerate(cats)}
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None] = []
    for rooms in groups:
        contrib = _contributions(lp, rooms[0])
        if contrib is None:
            out.append(None)
            continue
        opts = lp.rooms[rooms[0]].options
        inc = np.zeros((len(opts), len(cats)))
        for i, o in enumerate(opts):
            inc[i, [col[c] for c in set(o.categories)]] = 1.0
        val = np.zeros(len(cats))
        for c, v in contrib.items():
            val[col[c]] = v
        out.append((inc, val, np.array([o.score for o in opts]), inc.sum(axis=1)))
    return out


def exact_coefficients(lp: ListProblem) -> tuple[list[list[float]], dict[tuple[int, int], list[list[float]]]]:
    """The objective's coefficients as floats (units of H): per room and option, and per
    label-sharing room pair and option pair; H of a choice is the sum of its coefficients."""
    lam = lp.formulation.weights.lam
    paper = lp.formulation.h.h2 == "paper"
    rep = repeated_rooms(lp)
    unary = [[(lam if paper and k in rep else 1.0) * o.score for o in r.options] for k, r in enumerate(lp.rooms)]
    pairwise: dict[tuple[int, int], list[list[float]]] = {}
    if not paper:
        for i, j in label_pairs(lp):
            unit = pair_unit(lp, i, j)
            pairwise[(i, j)] = [
                [lam * pair_distance(a, b, lp.formulation.h.h2, unit) for b in lp.rooms[j].options]
                for a in lp.rooms[i].options
            ]
    return unary, pairwise


def rounding_error(lp: ListProblem, resolution: int | None = None) -> float:
    """A bound on |H(choice) - integer_objective(choice) / resolution| over every choice: for
    the pairwise form the sum over rooms and room pairs of the largest rounding error of their
    coefficients (:func:`cpscene.listform.form_rounding_error` for the category form)."""
    res = resolution or lp.formulation.h.resolution
    from cpscene.listform import category_form, form_rounding_error

    form = category_form(lp)
    if form is not None:
        return form_rounding_error(form, res)
    unary, pairwise = exact_coefficients(lp)

    def worst(values: Iterable[float]) -> float:
        return max((abs(res * v - round(res * v)) for v in values), default=0.0) / res

    return sum(worst(row) for row in unary) + sum(worst(v for r in t for v in r) for t in pairwise.values())


def integer_coefficients(
    lp: ListProblem, resolution: int | None = None,
) -> tuple[list[list[int]], dict[tuple[int, int], list[list[int]]]]:
    """Objective coefficients in integer units (``resolution``, default ``h.resolution``, per
    1.0 of H): per room and option, and per label-sharing room pair and option pair. CP-SAT
    and the enumerator use exactly these."""
    res = resolution or lp.formulation.h.resolution
    unary, pairwise = exact_coefficients(lp)
    return (
        [[round(res * v) for v in row] for row in unary],
        {key: [[round(res * v) for v in row] for row in table] for key, table in pairwise.items()},
    )


def integer_objective(lp: ListProblem, choice: Mapping[str, str], resolution: int | None = None) -> int:
    """The objective the list model maximises, in integer units: the category form
    (:mod:`cpscene.listform`) when it applies, else the pairwise coefficients."""
    from cpscene.listform import category_form, form_objective

    idx = [[o.id for o in r.options].index(choice[r.room_id]) for r in lp.rooms]
    form = category_form(lp)
    if form is not None:
        return int(form_objective(lp, form, idx, resolution or lp.formulation.h.resolution))
    unary, pairwise = integer_coefficients(lp, resolution)
    total = sum(unary[k][idx[k]] for k in range(len(lp.rooms)))
    total += sum(tab[idx[i]][idx[j]] for (i, j), tab in pairwise.items())
    return total


def enumerate_lists(lp: ListProblem, resolution: int | None = None) -> tuple[dict[str, str], int]:
    """Exhaustive optimum of the integer objective over the options without conflicting size
    variants (ties: first in enumeration order)."""
    for r in lp.rooms:
        if not r.options:
            raise InfeasibleError("no list option", [f"room {r.room_id} has no candidate list"])
    allowed = [tuple(o for o in r.options if not lp.option_conflicts(o)) for r in lp.rooms]
    for r, opts in zip(lp.rooms, allowed, strict=True):
        if not opts:
            raise InfeasibleError("no list option", [f"room {r.room_id}: every option holds conflicting size variants"])
    best: tuple[dict[str, str], int] | None = None
    for combo in itertools.product(*allowed):
        choice = {r.room_id: o.id for r, o in zip(lp.rooms, combo, strict=True)}
        val = integer_objective(lp, choice, resolution)
        if best is None or val > best[1]:
            best = (choice, val)
    assert best is not None
    return best


def split_report(model: CategoryModel, max_cooccurrence: float | None = None, top: int = 5) -> dict[str, Any]:
    """The variants per room type, the substitute pairs, the figures of every sibling pair
    (variants of one coarse category) and the GloVe-closest pairs with co-occurrence share
    <= ``max_cooccurrence`` (for docs and the CLI)."""

    def row(s: Substitute) -> dict[str, Any]:
        return {"a": s.a, "b": s.b, "cosine": s.cosine, "cooccurrence": s.cooccurrence,
                "ppmi_svd_cosine": s.ppmi_svd_cosine}

    low = [s for s in model.pairs if max_cooccurrence is None or s.cooccurrence <= max_cooccurrence]
    low.sort(key=lambda s: (-s.cosine, s.a, s.b))
    siblings = [s for s in model.pairs if s.a != s.b and model.coarse.get(s.a, s.a) == model.coarse.get(s.b, s.b)]
    return {
        "similarity_method": model.similarity_method,
        "substitutes": [row(s) for s in model.substitutes],
        "siblings": [row(s) for s in siblings],
        "glove_closest_low_cooccurrence": [row(s) for s in low[:top]],
        "lists": {t: [list(v) for v in vs] for t, vs in model.lists.items()},
        "scores": {t: dict(sorted(row.items())) for t, row in model.scores.items()},
        "count_max": {t: dict(sorted(row.items())) for t, row in model.count_max.items()},
    }


__all__ = [
    "FINE_LISTS",
    "CategoryModel",
    "Cooccurrence",
    "Substitute",
    "build_category_model",
    "build_list_problem",
    "candidate_list",
    "category_model",
    "cooccurrence",
    "cosine_matrix",
    "distinct_unit",
    "enumerate_lists",
    "evaluate_lists",
    "exact_coefficients",
    "glove",
    "greedy_lists",
    "integer_coefficients",
    "integer_objective",
    "jaccard_distance",
    "label_pairs",
    "pair_distance",
    "pair_unit",
    "ppmi_svd",
    "reduced_variants",
    "room_options",
    "rounding_error",
    "similarities",
    "split_list",
    "split_report",
]
