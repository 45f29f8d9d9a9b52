"""Spatial groups (CSR tests) and the material statistics of the group term G2.

Two parts, both derived from the packaged corpus (see ``docs/groups.md``):

1. **CSR tests.** For every ordered category pair (A, B) that co-occurs in at least
   :data:`MIN_ROOMS` rooms of the chosen source, the observed layout is compared with a
   Monte Carlo null in which the B objects are re-placed uniformly in the room window
   (with a random 0/90 degree footprint swap) while A stays fixed; :data:`SIMULATIONS`
   draws from ``numpy.random.default_rng(seed)``.

   * proximity: for each A, the edge-to-edge gap between A's footprint box and the nearest
     B; averaged per room, then over rooms (``D``). ``R = D_obs / E[D_null]`` and the
     one-sided p ``(1 + #{D_null <= D_obs}) / (S + 1)``. The symmetric version adds both
     directions: ``R_sym = (D_ab + D_ba)_obs / E[(D_ab + D_ba)_null]``.
   * relative position: the nearest B's centre in A's frame, folded to
     ``(|lateral|, |longitudinal|)``; ``T`` = mean distance of these offsets to their
     coordinate-wise median; ``Q = T_obs / E[T_null]``, one-sided p as above.

   An unordered pair passes (:func:`passes_rule`) when ``R_sym < 0.6`` with ``p_sym < 0.05``,
   or when one direction has ``Q < 0.7`` with ``p_Q < 0.01`` and a mean gap below 1.5 m.
   Spatial groups are the connected components of the passing pairs.

2. **Material statistics.** In every passing pair, each A is matched with its nearest B
   within :data:`MATCH_GAP` and each B with its nearest A; the part materials of matched
   objects are mapped to finishes (``Finishes.material_map``) and counted per class pair at
   finish or tone level. :func:`g2_cost_table` turns the smoothed counts into the paper's
   ``g2`` and the non-negative cost ``-log(g2 + xi) - min``.

Footprint boxes are the axis-aligned boxes of the yaw-rotated footprints. The room window
is the box of the room's object footprints, grown by the same margin on every side until
its area equals the document's floor area (at least :data:`WINDOW_MARGIN`).
"""

from __future__ import annotations

import math
import threading
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from cpscene.corpus import Corpus, Document
from cpscene.errors import InputError
from cpscene.formulation import G2Params
from cpscene.log import logger
from cpscene.problem import GroupPair

#: Monte Carlo draws of the null (shared by both tests).
SIMULATIONS = 500
#: a category pair is tested only if it co-occurs in at least this many rooms.
MIN_ROOMS = 5
#: minimal margin (m) between the object extent and the window.
WINDOW_MARGIN = 0.25
#: pass rule thresholds (see :func:`passes_rule`).
R_SYM_MAX = 0.6
P_SYM_MAX = 0.05
Q_MAX = 0.7
P_Q_MAX = 0.01
GAP_MAX = 1.5
#: matched pairs for the material statistics: nearest partner within this gap (m).
MATCH_GAP = 1.5
#: below this many part pairs a grouped category pair falls back to the room-level table.
MIN_OBSERVATIONS = 5

SOURCES = ("ithor", "robothor", "all")


class FinishLike(Protocol):
    """Anything with a finish name, material class and tone (Finish, FinishOption)."""

    @property
    def name(self) -> str: ...

    @property
    def cls(self) -> str: ...

    @property
    def tone(self) -> str: ...


# --------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class _Room:
    id: str
    cats: tuple[str, ...]
    #: per category: array (n, 5) of x, z, half-width, half-depth (AABB), yaw (rad).
    objs: Mapping[str, np.ndarray]
    window: tuple[float, float, float, float]  # xmin, xmax, zmin, zmax


def _aabb_half(w: float, d: float, yaw_deg: float) -> tuple[float, float]:
    t = math.radians(yaw_deg)
    c, s = abs(math.cos(t)), abs(math.sin(t))
    return 0.5 * (w * c + d * s), 0.5 * (w * s + d * c)


def _window(doc: Document, boxes: np.ndarray) -> tuple[float, float, float, float]:
    """Object extent grown by a common margin so that its area is the floor area."""
    xmin = float(np.min(boxes[:, 0] - boxes[:, 2]))
    xmax = float(np.max(boxes[:, 0] + boxes[:, 2]))
    zmin = float(np.min(boxes[:, 1] - boxes[:, 3]))
    zmax = float(np.max(boxes[:, 1] + boxes[:, 3]))
    w, d = xmax - xmin, zmax - zmin
    margin = WINDOW_MARGIN
    if doc.area > (w + 2 * margin) * (d + 2 * margin):
        # (w + 2t)(d + 2t) = area
        b = w + d
        margin = (-b + math.sqrt(b * b - 4.0 * (w * d - doc.area))) / 4.0
    return xmin - margin, xmax + margin, zmin - margin, zmax + margin


def _rooms(corpus: Corpus, source: str) -> tuple[_Room, ...]:
    if source not in SOURCES:
        raise InputError(f"unknown source {source!r}; expected one of {', '.join(SOURCES)}", "source")
    out = []
    for doc in corpus:
        if source != "all" and doc.source != source:
            continue
        if not doc.objects:
            continue
        rows: dict[str, list[list[float]]] = defaultdict(list)
        for o in doc.objects:
            hw, hd = _aabb_half(o.footprint[0], o.footprint[1], o.yaw)
            rows[o.category].append([o.position[0], o.position[1], hw, hd, math.radians(o.yaw)])
        objs = {c: np.asarray(v, dtype=float) for c, v in sorted(rows.items())}
        window = _window(doc, np.concatenate(list(objs.values())))
        out.append(_Room(doc.id, tuple(objs), objs, window))
    return tuple(out)


def _gaps(a: np.ndarray, bx: np.ndarray, bz: np.ndarray, bhw: np.ndarray, bhd: np.ndarray) -> np.ndarray:
    """Edge-to-edge gaps between A boxes (nA, 5) and B boxes (..., nB) -> (..., nA, nB)."""
    dx = np.abs(a[:, 0, None] - bx[..., None, :]) - (a[:, 2, None] + bhw[..., None, :])
    dz = np.abs(a[:, 1, None] - bz[..., None, :]) - (a[:, 3, None] + bhd[..., None, :])
    return np.hypot(np.maximum(dx, 0.0), np.maximum(dz, 0.0))


def _nearest(a: np.ndarray, bx: np.ndarray, bz: np.ndarray, bhw: np.ndarray, bhd: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest B of every A: (gap, index, folded offset in A's frame).

    Ties in the gap (touching boxes) go to the nearer centre.
    """
    g = _gaps(a, bx, bz, bhw, bhd)
    cx = bx[..., None, :] - a[:, 0, None]
    cz = bz[..., None, :] - a[:, 1, None]
    idx = np.argmin(g + 1e-3 * np.hypot(cx, cz), axis=-1)
    gap = np.take_along_axis(g, idx[..., None], axis=-1)[..., 0]
    ox = np.take_along_axis(cx, idx[..., None], axis=-1)[..., 0]
    oz = np.take_along_axis(cz, idx[..., None], axis=-1)[..., 0]
    cy, sy = np.cos(a[:, 4]), np.sin(a[:, 4])
    lateral = np.abs(ox * cy - oz * sy)
    longitudinal = np.abs(ox * sy + oz * cy)
    return gap, idx, np.stack([lateral, longitudinal], axis=-1)


def _spread(off: np.ndarray) -> np.ndarray:
    """Mean distance to the coordinate-wise median over axis -2: (..., N, 2) -> (...)."""
    med = np.median(off, axis=-2, keepdims=True)
    return np.asarray(np.mean(np.hypot(*np.moveaxis(off - med, -1, 0)), axis=-1))


def _p(null: np.ndarray, obs: float) -> float:
    return float((1 + np.count_nonzero(null <= obs)) / (null.size + 1))


# ------------------------------------------------------------------ CSR tests
@dataclass
class _Acc:
    rooms: int = 0
    gap_obs: list[float] | None = None
    gap_null: list[np.ndarray] | None = None
    off_obs: list[np.ndarray] | None = None
    off_null: list[np.ndarray] | None = None


def passes_rule(r_sym: float, p_sym: float, directions: Sequence[tuple[float | None, float | None, float]]
                ) -> str:
    """The pass rule of an unordered pair: ``"proximity"``, ``"relative"`` or ``""``.

    ``directions`` holds (Q, p_Q, mean gap) of both ordered directions.
    """
    if r_sym < R_SYM_MAX and p_sym < P_SYM_MAX:
        return "proximity"
    for q, p_q, gap in directions:
        if q is not None and p_q is not None and q < Q_MAX and p_q < P_Q_MAX and gap < GAP_MAX:
            return "relative"
    return ""


def _resolve(corpus: Corpus | None) -> Corpus:
    if corpus is None:
        from cpscene.corpus import load_corpus

        return load_corpus()
    return corpus


_CACHE: dict[tuple[Any, ...], tuple[Any, ...]] = {}
_CACHE_LOCK = threading.Lock()  # rooms are built in threads (cpscene.solve.rooms)


def _cached(key: tuple[Any, ...], refs: tuple[Any, ...], make: Any) -> Any:
    """A small cache keyed by object identity (the referenced objects are kept alive)."""
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
    if hit is None:
        hit = (refs, make())
        with _CACHE_LOCK:
            if len(_CACHE) >= 16:
                _CACHE.pop(next(iter(_CACHE)))
            _CACHE[key] = hit
    return hit[1]


def _group_table(corpus: Corpus, source: str, seed: int, simulations: int) -> tuple[dict[str, Any], ...]:
    def make() -> tuple[dict[str, Any], ...]:
        from cpscene.corpus import load_corpus

        if corpus is not load_corpus():
            return _compute_group_table(corpus, source, seed, simulations)
        # the packaged corpus: the table depends only on the data, the code and the seed
        from cpscene.cache import cached

        return cached("group_table", (source, seed, simulations),
                      lambda: _compute_group_table(corpus, source, seed, simulations))

    return _cached(("table", id(corpus), source, seed, simulations), (corpus,), make)  # type: ignore[no-any-return]


def _compute_group_table(corpus: Corpus, source: str, seed: int, simulations: int) -> tuple[dict[str, Any], ...]:
    rooms = _rooms(corpus, source)
    together: Counter[tuple[str, str]] = Counter()
    for room in rooms:
        for a in room.cats:
            for b in room.cats:
                if a != b:
                    together[(a, b)] += 1
    tested = {p for p, n in together.items() if n >= MIN_ROOMS}
    rng = np.random.default_rng(seed)
    s = simulations
    acc: dict[tuple[str, str], _Acc] = {}
    for room in rooms:
        bcats = sorted({b for (a, b) in tested if a in room.objs and b in room.objs})
        if not bcats:
            continue
        x0, x1, z0, z1 = room.window
        sims: dict[str, tuple[np.ndarray, ...]] = {}
        for b in bcats:
            arr = room.objs[b]
            n = len(arr)
            swap = rng.random((s, n)) < 0.5
            hw = np.where(swap, arr[:, 3], arr[:, 2])
            hd = np.where(swap, arr[:, 2], arr[:, 3])
            lo_x, hi_x = x0 + hw, x1 - hw
            lo_z, hi_z = z0 + hd, z1 - hd
            lo_x, hi_x = np.minimum(lo_x, 0.5 * (x0 + x1)), np.maximum(hi_x, 0.5 * (x0 + x1))
            lo_z, hi_z = np.minimum(lo_z, 0.5 * (z0 + z1)), np.maximum(hi_z, 0.5 * (z0 + z1))
            bx = lo_x + (hi_x - lo_x) * rng.random((s, n))
            bz = lo_z + (hi_z - lo_z) * rng.random((s, n))
            sims[b] = (bx, bz, hw, hd)
        for a in room.cats:
            aa = room.objs[a]
            for b in bcats:
                if (a, b) not in tested:
                    continue
                bb = room.objs[b]
                g_obs, _, o_obs = _nearest(aa, bb[:, 0], bb[:, 1], bb[:, 2], bb[:, 3])
                g_null, _, o_null = _nearest(aa, *sims[b])
                ac = acc.setdefault((a, b), _Acc(0, [], [], [], []))
                ac.rooms += 1
                assert ac.gap_obs is not None and ac.gap_null is not None
                assert ac.off_obs is not None and ac.off_null is not None
                ac.gap_obs.append(float(np.mean(g_obs)))
                ac.gap_null.append(np.mean(g_null, axis=-1))
                ac.off_obs.append(o_obs)
                ac.off_null.append(o_null)
    stats: dict[tuple[str, str], dict[str, Any]] = {}
    for pair, ac in acc.items():
        assert ac.gap_obs is not None and ac.gap_null is not None
        assert ac.off_obs is not None and ac.off_null is not None
        d_obs = float(np.mean(ac.gap_obs))
        d_null = np.mean(np.stack(ac.gap_null), axis=0)
        t_obs = float(_spread(np.concatenate(ac.off_obs)))
        t_null = _spread(np.concatenate(ac.off_null, axis=1))
        e_d, e_t = float(np.mean(d_null)), float(np.mean(t_null))
        stats[pair] = {
            "rooms": ac.rooms,
            "d_obs": d_obs,
            "d_null": d_null,
            "gap_null": e_d,
            "R": d_obs / e_d if e_d > 0 else None,
            "p_R": _p(d_null, d_obs),
            "Q": t_obs / e_t if e_t > 0 else None,
            "p_Q": _p(t_null, t_obs) if e_t > 0 else None,
        }
    rows = []
    for (a, b), st in sorted(stats.items()):
        other = stats.get((b, a))
        if other is None:  # pragma: no cover - co-occurrence is symmetric
            continue
        sym_obs = st["d_obs"] + other["d_obs"]
        sym_null = st["d_null"] + other["d_null"]
        e_sym = float(np.mean(sym_null))
        r_sym = sym_obs / e_sym if e_sym > 0 else math.inf
        p_sym = _p(sym_null, sym_obs)
        rule = passes_rule(
            r_sym, p_sym, [(st["Q"], st["p_Q"], st["d_obs"]), (other["Q"], other["p_Q"], other["d_obs"])]
        )
        rows.append(
            {
                "pair": (a, b),
                "rooms": st["rooms"],
                "gap": _round(st["d_obs"]),
                "gap_null": _round(st["gap_null"]),
                "R": _round(st["R"]),
                "p_R": _round(st["p_R"], 4),
                "R_sym": _round(r_sym),
                "p_sym": _round(p_sym, 4),
                "Q": _round(st["Q"]),
                "p_Q": _round(st["p_Q"], 4),
                "passes": bool(rule),
                "rule": rule,
            }
        )
    logger.debug("group table: %d rooms, %d ordered pairs tested", len(rooms), len(rows))
    return tuple(rows)


def _round(v: float | None, nd: int = 3) -> float | None:
    if v is None or not math.isfinite(v):
        return None
    return round(float(v), nd)


def group_table(corpus: Corpus | None = None, source: str = "ithor", seed: int = 0,
                simulations: int = SIMULATIONS) -> list[dict[str, Any]]:
    """CSR test results, one row per ordered category pair (A -> B) that was tested.

    Keys: ``pair`` (A, B), ``rooms`` (co-occurring rooms), ``gap`` (mean nearest gap, m),
    ``gap_null``, ``R``, ``p_R`` (proximity, A -> B), ``R_sym``, ``p_sym`` (both directions),
    ``Q``, ``p_Q`` (relative position, A -> B), ``passes`` and ``rule`` (of the unordered
    pair, the same in both directions). Cached per (corpus, source, seed, simulations).
    """
    return [dict(r) for r in _group_table(_resolve(corpus), source, seed, simulations)]


def format_group_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """A fixed-width text table of :func:`group_table` rows (passing pairs marked ``*``)."""

    def f(v: Any, nd: int = 2) -> str:
        return "-" if v is None else f"{v:.{nd}f}"

    head = f"{'pair (A -> B)':34} {'rooms':>5} {'gap':>5} {'null':>5} {'R':>5} {'p_R':>6} " \
           f"{'R_sym':>5} {'p_sym':>6} {'Q':>5} {'p_Q':>6}  pass"
    lines = [head, "-" * len(head)]
    for r in rows:
        a, b = r["pair"]
        lines.append(
            f"{a + ' -> ' + b:34} {r['rooms']:>5} {f(r['gap']):>5} {f(r['gap_null']):>5} {f(r['R']):>5} "
            f"{f(r['p_R'], 3):>6} {f(r['R_sym']):>5} {f(r['p_sym'], 3):>6} {f(r['Q']):>5} "
            f"{f(r['p_Q'], 3):>6}  {'* ' + r['rule'] if r['passes'] else ''}"
        )
    return "\n".join(lines)


def grouped_pairs(corpus: Corpus | None = None, source: str = "ithor", seed: int = 0,
                  simulations: int = SIMULATIONS) -> frozenset[tuple[str, str]]:
    """Sorted category pairs (a < b) that pass the CSR rule."""
    return frozenset(
        tuple(sorted(r["pair"]))  # type: ignore[misc]
        for r in _group_table(_resolve(corpus), source, seed, simulations)
        if r["passes"]
    )


def components(pairs: frozenset[tuple[str, str]] | set[tuple[str, str]],
               nodes: Sequence[str] | None = None) -> tuple[frozenset[str], ...]:
    """Connected components (size >= 2) of the graph of ``pairs`` restricted to ``nodes``."""
    names = sorted({c for p in pairs for c in p} if nodes is None else set(nodes))
    index = {c: i for i, c in enumerate(names)}
    edges = [(index[a], index[b]) for a, b in pairs if a in index and b in index and a != b]
    if not edges:
        return ()
    rows, cols = zip(*edges, strict=True)
    graph = coo_matrix((np.ones(len(edges)), (rows, cols)), shape=(len(names), len(names)))
    _, labels = connected_components(graph, directed=False)
    groups: dict[int, set[str]] = defaultdict(set)
    for c, lab in zip(names, labels, strict=True):
        groups[int(lab)].add(c)
    out = [frozenset(g) for g in groups.values() if len(g) >= 2]
    return tuple(sorted(out, key=lambda g: sorted(g)))


def spatial_groups(corpus: Corpus | None = None, source: str = "ithor", seed: int = 0,
                   simulations: int = SIMULATIONS) -> tuple[frozenset[str], ...]:
    """Connected components of the passing category pairs (sorted by their least member)."""
    return components(grouped_pairs(corpus, source, seed, simulations))


# ------------------------------------------------------- material statistics
CountTable = Mapping[tuple[str, str], Mapping[tuple[str, str], Mapping[tuple[str, str], int]]]


@dataclass(frozen=True)
class MaterialStats:
    """Co-occurrence counts of part materials, at ``level`` (finish names or tones).

    ``pair[(cat_a, cat_b)][(cls_a, cls_b)][(m_a, m_b)]`` counts matched object pairs of a
    grouped pair (cat_a < cat_b); ``room`` the same over every (a, b) object pair of a room;
    ``pooled[(cls_a, cls_b)]`` all grouped pairs together (both orientations).
    ``domain[cls]`` is the material support of a class (every finish / tone of the library).
    """

    level: str
    pair: CountTable
    room: CountTable
    pooled: Mapping[tuple[str, str], Mapping[tuple[str, str], int]]
    domain: Mapping[str, tuple[str, ...]]
    matched: Mapping[tuple[str, str], int]

    def counts(self, cat_a: str, cat_b: str, cls_a: str, cls_b: str) -> tuple[dict[tuple[str, str], int], str]:
        """The count table used for (cat_a, cls_a) x (cat_b, cls_b), oriented that way, and
        its origin: ``pair``, ``room``, ``pooled`` or ``none`` (the first with at least
        :data:`MIN_OBSERVATIONS` counts)."""
        flip = cat_a > cat_b
        key = (cat_b, cat_a) if flip else (cat_a, cat_b)
        ckey = (cls_b, cls_a) if flip else (cls_a, cls_b)
        for name, table in (("pair", self.pair), ("room", self.room)):
            tab = table.get(key, {}).get(ckey, {})
            if sum(tab.values()) >= MIN_OBSERVATIONS:
                return ({(m2, m1): n for (m1, m2), n in tab.items()} if flip else dict(tab)), name
        tab = self.pooled.get((cls_a, cls_b), {})
        if sum(tab.values()) >= MIN_OBSERVATIONS:
            return dict(tab), "pooled"
        return {}, "none"


def _object_materials(obj: Any, finishes: Any, level: str) -> set[tuple[str, str]]:
    out = set()
    for _cls, name in obj.materials:
        m = finishes.for_material(name)
        if m is None:
            continue
        if level == "tone":
            try:
                key = finishes.get(m.finish).tone
            except KeyError:
                continue
        else:
            key = m.finish
        out.add((m.cls, key))
    return out


def _add(table: dict, key: tuple[str, str], ma: set[tuple[str, str]], mb: set[tuple[str, str]]) -> None:  # type: ignore[type-arg]
    for ca, xa in ma:
        for cb, xb in mb:
            table[key][(ca, cb)][(xa, xb)] += 1


def _freeze(t: dict) -> dict:  # type: ignore[type-arg]
    return {k: {ck: dict(v) for ck, v in sub.items()} for k, sub in t.items()}


def _material_stats(corpus: Corpus, finishes: Any, source: str, level: str, seed: int) -> MaterialStats:
    return _cached(  # type: ignore[no-any-return]
        ("materials", id(corpus), id(finishes), source, level, seed), (corpus, finishes),
        lambda: _compute_material_stats(corpus, finishes, source, level, seed),
    )


def _compute_material_stats(corpus: Corpus, finishes: Any, source: str, level: str, seed: int) -> MaterialStats:
    pairs = grouped_pairs(corpus, source, seed)
    pair_t: dict = defaultdict(lambda: defaultdict(Counter))  # type: ignore[type-arg]
    room_t: dict = defaultdict(lambda: defaultdict(Counter))  # type: ignore[type-arg]
    matched: Counter[tuple[str, str]] = Counter()
    for doc in corpus:
        if source != "all" and doc.source != source:
            continue
        by_cat: dict[str, list[Any]] = defaultdict(list)
        for o in doc.objects:
            by_cat[o.category].append(o)
        mats = {id(o): _object_materials(o, finishes, level) for o in doc.objects}
        for a, b in pairs:
            if a not in by_cat or b not in by_cat:
                continue
            oa, ob = by_cat[a], by_cat[b]
            for x in oa:
                for y in ob:
                    _add(room_t, (a, b), mats[id(x)], mats[id(y)])
            arr_a = _boxes(oa)
            arr_b = _boxes(ob)
            links: set[tuple[int, int]] = set()
            g, idx, _ = _nearest(arr_a, arr_b[:, 0], arr_b[:, 1], arr_b[:, 2], arr_b[:, 3])
            links.update((i, int(j)) for i, j in enumerate(idx) if g[i] <= MATCH_GAP)
            g, idx, _ = _nearest(arr_b, arr_a[:, 0], arr_a[:, 1], arr_a[:, 2], arr_a[:, 3])
            links.update((int(i), j) for j, i in enumerate(idx) if g[j] <= MATCH_GAP)
            for i, j in sorted(links):
                matched[(a, b)] += 1
                _add(pair_t, (a, b), mats[id(oa[i])], mats[id(ob[j])])
    pooled: dict[tuple[str, str], Counter[tuple[str, str]]] = defaultdict(Counter)
    for sub in pair_t.values():
        for (ca, cb), tab in sub.items():
            for (xa, xb), n in tab.items():
                pooled[(ca, cb)][(xa, xb)] += n
                if (ca, cb) != (cb, ca) or xa != xb:
                    pooled[(cb, ca)][(xb, xa)] += n
    domain: dict[str, set[str]] = defaultdict(set)
    for f in finishes:
        domain[f.cls].add(f.tone if level == "tone" else f.name)
    return MaterialStats(
        level=level,
        pair=_freeze(pair_t),
        room=_freeze(room_t),
        pooled={k: dict(v) for k, v in pooled.items()},
        domain={k: tuple(sorted(v)) for k, v in domain.items()},
        matched=dict(matched),
    )


def _boxes(objs: Sequence[Any]) -> np.ndarray:
    return np.asarray(
        [[o.position[0], o.position[1], *_aabb_half(o.footprint[0], o.footprint[1], o.yaw), math.radians(o.yaw)]
         for o in objs],
        dtype=float,
    )


def material_stats(corpus: Corpus | None = None, finishes: Any = None, source: str = "ithor",
                   level: str = "tone", seed: int = 0) -> MaterialStats:
    """Material co-occurrence counts of the grouped pairs (cached).

    ``finishes`` is a :class:`cpscene.finishes.Finishes` (default: the packaged library).
    """
    if level not in ("tone", "finish"):
        raise InputError(f"unknown level {level!r}; expected 'tone' or 'finish'", "g2.level")
    if finishes is None:
        from cpscene.finishes import load_finishes

        finishes = load_finishes()
    return _material_stats(_resolve(corpus), finishes, source, level, seed)


def format_material_stats(stats: MaterialStats, top: int = 3) -> str:
    """Per grouped pair and class pair: part-pair count ``n``, share with the same material
    key (tone or finish) on both sides, that share expected if the two sides were independent
    (product of the table's marginals), the room-level count, and the top pairs."""
    lines = [f"level {stats.level}; matched object pairs in brackets",
             f"{'pair':28} {'classes':16} {'n':>4} {'same':>5} {'indep':>5} {'room n':>6}  top"]
    for key in sorted(stats.pair):
        for ck, tab in sorted(stats.pair[key].items(), key=lambda kv: (-sum(kv[1].values()), kv[0])):
            n = sum(tab.values())
            same = sum(v for (a, b), v in tab.items() if a == b) / n
            pa: Counter[str] = Counter()
            pb: Counter[str] = Counter()
            for (a, b), v in tab.items():
                pa[a] += v
                pb[b] += v
            indep = sum(pa[k] * pb[k] for k in pa) / (n * n)
            rn = sum(stats.room.get(key, {}).get(ck, {}).values())
            best = ", ".join(f"{a}+{b} {v}" for (a, b), v in sorted(tab.items(), key=lambda kv: (-kv[1], kv[0]))[:top])
            label = f"{key[0]}-{key[1]} [{stats.matched.get(key, 0)}]"
            lines.append(f"{label:28} {ck[0] + '+' + ck[1]:16} {n:>4} {same:>5.2f} {indep:>5.2f} {rn:>6}  {best}")
    return "\n".join(lines)


def _key(f: FinishLike, level: str) -> str:
    return f.tone if level == "tone" else f.name


def g2_values(cat_a: str, cat_b: str, cls_a: str, cls_b: str, finishes_a: Sequence[FinishLike],
              finishes_b: Sequence[FinishLike], params: G2Params, *, stats: MaterialStats | None = None
              ) -> dict[tuple[str, str], float]:
    """The paper's g2(fa, fb) for every candidate finish pair, from smoothed counts.

    ``g2(fa, fb) = sum_{m1', m2'} n(m1', m2') / n * s(fa, m1') * s(fb, m2')`` with
    ``s`` = same tone (level tone) or same finish (level finish); counts are smoothed by
    adding ``params.smoothing`` to every (m1', m2') of the domain.
    """
    counts, total = _smoothed_counts(cat_a, cat_b, cls_a, cls_b, finishes_a, finishes_b, params, stats)
    out: dict[tuple[str, str], float] = {}
    for fa in finishes_a:
        for fb in finishes_b:
            ka, kb = _key(fa, params.level), _key(fb, params.level)
            num = counts.get((ka, kb), 0) + params.smoothing
            out[(fa.name, fb.name)] = num / total if total > 0 else 0.0
    return out


def _smoothed_counts(cat_a: str, cat_b: str, cls_a: str, cls_b: str, finishes_a: Sequence[FinishLike],
                     finishes_b: Sequence[FinishLike], params: G2Params, stats: MaterialStats | None
                     ) -> tuple[dict[tuple[str, str], int], float]:
    """The count table of a class pair and its smoothed total. Part-specific finish slots
    (``"<class>:<instance>:<part>"``, imported catalogs) count as their material class."""
    from cpscene.catalog import material_class

    if stats is None:
        stats = material_stats(level=params.level)
    if stats.level != params.level:
        raise InputError(f"material statistics are at level {stats.level!r}, params ask {params.level!r}", "g2.level")
    base_a, base_b = material_class(cls_a), material_class(cls_b)
    counts, _ = stats.counts(cat_a, cat_b, base_a, base_b)
    dom_a = set(stats.domain.get(base_a, ())) | {_key(f, params.level) for f in finishes_a}
    dom_b = set(stats.domain.get(base_b, ())) | {_key(f, params.level) for f in finishes_b}
    dom_a |= {m for m, _ in counts}
    dom_b |= {m for _, m in counts}
    return counts, sum(counts.values()) + params.smoothing * len(dom_a) * len(dom_b)


def _normalise(g2: Mapping[tuple[str, str], float], xi: float, shift: bool = True) -> dict[tuple[str, str], float]:
    """``-log(g2 + xi)`` minus its minimum (``shift``), else as printed with the values below 0
    (at most ``log(1 + xi)`` in magnitude, for a pair seen in every co-occurrence) set to 0."""
    cost = {k: -math.log(v + xi) for k, v in g2.items()}
    if not cost:
        return {}
    low = min(cost.values()) if shift else 0.0
    return {k: max(0.0, c - low) for k, c in cost.items()}


#: the packaged statistics' cost tables by their arguments (a building's rooms ask for the same
#: few thousand tables: computing them again took 40 ms per room)
_PACKAGED_TABLES: dict[tuple[object, ...], dict[tuple[str, str], float]] = {}


def g2_cost_table(cat_a: str, cat_b: str, cls_a: str, cls_b: str, finishes_a: Sequence[FinishLike],
                  finishes_b: Sequence[FinishLike], params: G2Params, *, stats: MaterialStats | None = None
                  ) -> dict[tuple[str, str], float]:
    """Cost of every finish pair of a group pair's class pair: ``-log(g2 + xi) - min``
    (memoised for the packaged statistics, ``stats`` None; a fresh dict every call)."""
    if stats is not None:
        return _g2_cost_table(cat_a, cat_b, cls_a, cls_b, finishes_a, finishes_b, params, stats=stats)
    key = (cat_a, cat_b, cls_a, cls_b, tuple((f.name, f.tone) for f in finishes_a),
           tuple((f.name, f.tone) for f in finishes_b), params)
    hit = _PACKAGED_TABLES.get(key)
    if hit is None:
        hit = _PACKAGED_TABLES[key] = _g2_cost_table(cat_a, cat_b, cls_a, cls_b, finishes_a, finishes_b, params)
    return dict(hit)


def _g2_cost_table(cat_a: str, cat_b: str, cls_a: str, cls_b: str, finishes_a: Sequence[FinishLike],
                   finishes_b: Sequence[FinishLike], params: G2Params, *, stats: MaterialStats | None = None
                   ) -> dict[tuple[str, str], float]:
    """Cost of every finish pair of a group pair's class pair: ``-log(g2 + xi) - min``.

    Every cost is >= 0 and the best pair costs 0, so an absent pair (cost 0) is never better
    than the grouped object in its best material. For ``variant = "magic_decorator"`` the
    binary rule: g2 = 1 for the same finish (same class only), else 0, normalised the same
    way (same finish 0, different ``log((1 + xi) / xi)``); different classes give ``{}``.
    A part-specific finish slot of an imported catalog (:func:`cpscene.catalog.part_slot`) is
    counted as its material class, and its costs are relative to the best pair of the class
    pair's domain instead of the table's own best pair (the table holds only the measured
    finishes, so its own best would always cost 0).
    """
    if params.variant == "magic_decorator":
        if cls_a != cls_b:
            return {}
        g2 = {(fa.name, fb.name): 1.0 if fa.name == fb.name else 0.0 for fa in finishes_a for fb in finishes_b}
        return _normalise(g2, params.xi, params.shift)
    from cpscene.catalog import material_class

    g2 = g2_values(cat_a, cat_b, cls_a, cls_b, finishes_a, finishes_b, params, stats=stats)
    if material_class(cls_a) == cls_a and material_class(cls_b) == cls_b:
        return _normalise(g2, params.xi, params.shift)
    # A part-specific slot offers only the part's own finishes (its measured colour): the
    # costs are relative to the best material pair of the class pair's whole domain, so a
    # measured pair that the corpus rarely shows costs more than a frequent one.
    counts, total = _smoothed_counts(cat_a, cat_b, cls_a, cls_b, finishes_a, finishes_b, params, stats)
    best = (max(counts.values(), default=0) + params.smoothing) / total if total > 0 else 0.0
    low = -math.log(best + params.xi) if params.shift else 0.0
    return {k: max(0.0, -math.log(v + params.xi) - low) for k, v in g2.items()}


def group_pairs_for_room(categories: Sequence[str], classes_of: Mapping[str, Sequence[str]],
                         finishes_by_class: Mapping[str, Sequence[FinishLike]], params: G2Params, *,
                         pairs: frozenset[tuple[str, str]] | None = None,
                         stats: MaterialStats | None = None) -> tuple[GroupPair, ...]:
    """The G2 group pairs of a room's chosen category list.

    csr: the room's groups are the connected components of the passing pairs restricted to
    the room's categories; every passing pair (a, b) of a component with ``n_k`` categories
    gets weight ``2 / (n_k (n_k - 1))`` and a cost table for every class pair of
    ``classes_of[a] x classes_of[b]`` (classes without finishes are skipped).
    magic_decorator: the room is one group of its ``n`` categories; every pair of categories
    sharing a class gets weight ``2 / (n (n - 1))`` and same-class tables.
    ``pairs`` overrides :func:`grouped_pairs` of the packaged corpus.
    """
    cats = sorted(set(categories))
    out: list[GroupPair] = []
    if params.variant == "magic_decorator":
        n = len(cats)
        for i, a in enumerate(cats):
            for b in cats[i + 1:]:
                shared = sorted(set(classes_of.get(a, ())) & set(classes_of.get(b, ())))
                tables = {
                    (c, c): g2_cost_table(a, b, c, c, finishes_by_class[c], finishes_by_class[c], params)
                    for c in shared if finishes_by_class.get(c)
                }
                if tables:
                    out.append(GroupPair(a, b, 2.0 / (n * (n - 1)), tables))
        return tuple(out)
    if pairs is None:
        pairs = grouped_pairs()
    local = frozenset(p for p in pairs if p[0] in cats and p[1] in cats and p[0] != p[1])
    for comp in components(local, cats):
        n_k = len(comp)
        for a, b in sorted(p for p in local if p[0] in comp):
            tables = {}
            for ca in classes_of.get(a, ()):
                for cb in classes_of.get(b, ()):
                    if finishes_by_class.get(ca) and finishes_by_class.get(cb):
                        tables[(ca, cb)] = g2_cost_table(
                            a, b, ca, cb, finishes_by_class[ca], finishes_by_class[cb], params, stats=stats
                        )
            out.append(GroupPair(a, b, 2.0 / (n_k * (n_k - 1)), relative_to_available(tables)))
    return tuple(out)


def relative_to_available(tables: Mapping[tuple[str, str], Mapping[tuple[str, str], float]]
                          ) -> dict[tuple[str, str], dict[tuple[str, str], float]]:
    """A group pair's tables with the part-specific slots' costs made relative to the best pair
    available: per material-class pair, the smallest cost over every slot table of that class
    pair is subtracted, so the best measured pair among the room's candidates costs 0 (as the
    best library pair does), and an absent pair is never better than every present one."""
    from cpscene.catalog import material_class

    low: dict[tuple[str, str], float] = {}
    for (ca, cb), tab in tables.items():
        if tab and (material_class(ca) != ca or material_class(cb) != cb):
            key = (material_class(ca), material_class(cb))
            low[key] = min(low.get(key, math.inf), min(tab.values()))
    out: dict[tuple[str, str], dict[tuple[str, str], float]] = {}
    for (ca, cb), tab in tables.items():
        m = low.get((material_class(ca), material_class(cb)), 0.0) if (
            material_class(ca) != ca or material_class(cb) != cb) else 0.0
        out[(ca, cb)] = {k: max(0.0, v - m) for k, v in tab.items()} if m else dict(tab)
    return out


__all__ = [
    "MaterialStats",
    "components",
    "format_group_table",
    "format_material_stats",
    "g2_cost_table",
    "g2_values",
    "group_pairs_for_room",
    "group_table",
    "grouped_pairs",
    "material_stats",
    "passes_rule",
    "relative_to_available",
    "spatial_groups",
]
