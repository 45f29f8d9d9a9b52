"""Rooms as documents: the typed, immutable view of ``cpscene/data/corpus.json``.

File format (written by ``cpscene.data.build``)::

    {"source": {...}, "documents": [
        {"id": "FloorPlan1", "source": "ithor" | "robothor", "labels": ["kitchen"],
         "weak": false, "area": 24.2, "fixtures": {"counter": 3, "sink": 1},
         "objects": [{"category": "stool", "fine_category": "stool", "asset_id": "Stool_1",
                      "footprint": [w, d], "position": [x, z], "yaw": 90.0, "floor": true,
                      "materials": [["wood", "DarkWood2"], ...]}, ...]}, ...]}

``footprint`` is the asset's width x depth in metres (the scene AABB when the asset is
unknown); ``materials`` are (generic class, THOR material name) of the asset's part slots.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache

from cpscene.data import load_json


@dataclass(frozen=True)
class ObjectRecord:
    category: str
    fine_category: str
    asset_id: str
    footprint: tuple[float, float]
    position: tuple[float, float]
    yaw: float
    floor: bool
    materials: tuple[tuple[str, str], ...]

    @property
    def area(self) -> float:
        return self.footprint[0] * self.footprint[1]


@dataclass(frozen=True)
class Document:
    id: str
    source: str
    labels: tuple[str, ...]
    weak: bool
    area: float
    fixtures: tuple[tuple[str, int], ...]
    objects: tuple[ObjectRecord, ...]

    def counts(self, fine: bool = False) -> Counter[str]:
        """Category (or fine-category) counts of the document's objects."""
        return Counter(o.fine_category if fine else o.category for o in self.objects)

    def words(self, fine: bool = False, fixtures: bool = True) -> list[str]:
        """The document as a bag of tokens: one token per object instance plus fixtures."""
        out = [o.fine_category if fine else o.category for o in self.objects]
        if fixtures:
            for name, n in self.fixtures:
                out.extend([name] * n)
        return out

    @property
    def occupation(self) -> float:
        """Floor-standing footprints over floor area."""
        return sum(o.area for o in self.objects if o.floor) / self.area if self.area > 0 else 0.0


@dataclass(frozen=True)
class Corpus:
    documents: tuple[Document, ...]

    def __iter__(self) -> Iterator[Document]:
        return iter(self.documents)

    def __len__(self) -> int:
        return len(self.documents)

    def labelled(self) -> tuple[Document, ...]:
        """Documents with strong labels (iTHOR)."""
        return tuple(d for d in self.documents if not d.weak and d.labels)

    def weak(self) -> tuple[Document, ...]:
        return tuple(d for d in self.documents if d.weak)

    def by_label(self, label: str, strong_only: bool = True) -> tuple[Document, ...]:
        return tuple(d for d in self.documents if label in d.labels and (not strong_only or not d.weak))

    def get(self, doc_id: str) -> Document:
        for d in self.documents:
            if d.id == doc_id:
                return d
        raise KeyError(doc_id)


def corpus_from_json(data: dict) -> Corpus:  # type: ignore[type-arg]
    docs = []
    for d in data["documents"]:
        objs = tuple(
            ObjectRecord(
                category=o["category"],
                fine_category=o.get("fine_category", o["category"]),
                asset_id=o.get("asset_id", ""),
                footprint=(float(o["footprint"][0]), float(o["footprint"][1])),
                position=(float(o["position"][0]), float(o["position"][1])),
                yaw=float(o.get("yaw", 0.0)),
                floor=bool(o.get("floor", True)),
                materials=tuple((str(c), str(n)) for c, n in o.get("materials", [])),
            )
            for o in d["objects"]
        )
        docs.append(
            Document(
                id=d["id"],
                source=d["source"],
                labels=tuple(d["labels"]),
                weak=bool(d["weak"]),
                area=float(d["area"]),
                fixtures=tuple(sorted((str(k), int(v)) for k, v in d.get("fixtures", {}).items())),
                objects=objs,
            )
        )
    return Corpus(tuple(docs))


@lru_cache(maxsize=1)
def load_corpus() -> Corpus:
    """The packaged corpus (cached)."""
    return corpus_from_json(load_json("corpus.json"))


#: Proxy documents for room types without single-label rooms: the RoboTHOR apartments that
#: carry the weak label (whole-apartment occupation).
OCCUPATION_PROXY: dict[str, str] = {
    "dining_room": "robothor apartments with the weak label dining_room",
    "study": "robothor apartments with the weak label study",
}


def _fit(values: list[float]) -> dict[str, object]:
    """Normal vs log-normal, chosen by the larger Shapiro-Wilk p-value."""
    import numpy as np
    from scipy import stats

    x = np.asarray(values, dtype=float)
    p_norm = float(stats.shapiro(x).pvalue) if len(x) >= 3 else float("nan")
    pos = bool(np.all(x > 0))
    p_log = float(stats.shapiro(np.log(x)).pvalue) if len(x) >= 3 and pos else float("nan")
    if pos and not np.isnan(p_log) and (np.isnan(p_norm) or p_log > p_norm):
        mu, sg = float(np.mean(np.log(x))), float(np.std(np.log(x), ddof=1))
        mean = float(np.exp(mu + sg * sg / 2))
        std = float(mean * np.sqrt(np.expm1(sg * sg)))
        return {"family": "lognormal", "mu_log": mu, "sigma_log": sg, "mean": mean, "std": std,
                "shapiro_p": p_log, "shapiro_p_normal": p_norm, "shapiro_p_lognormal": p_log}
    mu, sg = float(np.mean(x)), float(np.std(x, ddof=1)) if len(x) > 1 else 0.0
    return {"family": "normal", "mu": mu, "sigma": sg, "mean": mu, "std": sg,
            "shapiro_p": p_norm, "shapiro_p_normal": p_norm, "shapiro_p_lognormal": p_log}


def occupation_stats(corpus: Corpus | None = None) -> dict[str, dict[str, object]]:
    """Occupation proportion per room type: n, mean, std, median and the fitted distribution.

    kitchen, living_room, bedroom and bathroom use the strongly labelled iTHOR rooms;
    dining_room and study use the proxy of ``OCCUPATION_PROXY``. ``delta``/``sigma`` are the
    fitted distribution's mean and standard deviation (what the solver uses).
    """
    if corpus is None:  # the packaged corpus: from the disk cache (no scipy.stats import on a hit)
        from cpscene.cache import cached

        return cached("occupation_stats", (), lambda: _occupation_stats(load_corpus()))
    return _occupation_stats(corpus)


def _occupation_stats(c: Corpus) -> dict[str, dict[str, object]]:
    import numpy as np

    from cpscene.vocab import ROOM_TYPES

    out: dict[str, dict[str, object]] = {}
    for rt in ROOM_TYPES:
        docs = c.by_label(rt, strong_only=True)
        source = "strong labels"
        if not docs:
            docs = tuple(d for d in c.weak() if rt in d.labels)
            source = OCCUPATION_PROXY.get(rt, "weak labels")
        vals = [d.occupation for d in docs if d.area > 0]
        if len(vals) < 2:
            continue
        x = np.asarray(vals)
        fit = _fit(vals)
        out[rt] = {
            "n": len(vals),
            "source": source,
            "mean": float(np.mean(x)),
            "std": float(np.std(x, ddof=1)),
            "median": float(np.median(x)),
            "min": float(np.min(x)),
            "max": float(np.max(x)),
            "fit": fit,
            "delta": fit["mean"],
            "sigma": fit["std"],
        }
    return out


__all__ = [
    "OCCUPATION_PROXY",
    "Corpus",
    "Document",
    "ObjectRecord",
    "corpus_from_json",
    "load_corpus",
    "occupation_stats",
]
