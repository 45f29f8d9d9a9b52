"""The formulation value object: weights, term variants and discretisation.

A formulation file (``formulations/*.toml``) is the only place a weight or a variant is
chosen. Loading is strict: an unknown key or a value of the wrong type or outside its
allowed set is an :class:`~cpscene.errors.InputError` that names the key.

Sections and keys (all optional; defaults are the corrected cpscene formulation):

``name``, ``description``
``[weights]`` mu1, mu2, mu3 (instance level G), lambda (list level H2)
``[g1]`` variant (squared|sigma), encoding (tangents|product|coarse), resolution,
    ceiling, ceiling_sigmas, delta (mean|median), multilabel (mean|max)
``[g2]`` variant (csr|magic_decorator), xi, level (tone|finish), smoothing, shift, resolution,
    encoding (classes|transport|pairs)
``[g3]`` variant (corrected|paper), hue (circular|linear), distance (hsv|ciede2000),
    w (3 floats), sigma, matching (nearest|weighted|extracted), fidelity, resolution, pwl_breakpoints,
    hybrid (matched|literal)
``[h]`` h2 (expectation|distinct|jaccard|paper), multilabel (sum|normalised), score_threshold, resolution
``[lists]`` similarity_threshold, max_cooccurrence, min_probability, max_categories
``[joint]`` h_weight
``[coherence]`` variant (off|family), strength, weight
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

from cpscene.errors import InputError


@dataclass(frozen=True)
class Weights:
    mu1: float = 1.0 / 3.0
    mu2: float = 1.0 / 3.0
    mu3: float = 1.0 / 3.0
    lam: float = 1.0  # written ``lambda`` in TOML


@dataclass(frozen=True)
class G1Params:
    #: squared: (g1 - delta)^2 as in the paper; sigma: ((g1 - delta) / sigma)^2.
    variant: Literal["squared", "sigma"] = "squared"
    #: CP-SAT encoding of the square: exact tangent set, multiplication constraint, coarse tangents.
    encoding: Literal["tangents", "product", "coarse"] = "tangents"
    #: integer units per 1.0 of occupation proportion.
    resolution: int = 1000
    #: hard ceiling on the occupation proportion of every room.
    ceiling: float = 0.6
    #: if set, the ceiling is also at most delta + ceiling_sigmas * sigma of the room.
    ceiling_sigmas: float | None = None
    #: which statistic of the fitted distribution is the target delta.
    delta: Literal["mean", "median"] = "mean"
    #: multi-label rooms: mean or max of their labels' delta.
    multilabel: Literal["mean", "max"] = "mean"


@dataclass(frozen=True)
class G2Params:
    #: csr: the paper's CSR groups with co-occurrence statistics; magic_decorator: binary rule.
    variant: Literal["csr", "magic_decorator"] = "csr"
    xi: float = 1e-5
    #: similarity s(m, m'): same tone family, or same finish.
    level: Literal["tone", "finish"] = "tone"
    #: additive smoothing of the co-occurrence counts.
    smoothing: float = 0.5
    #: shift every cost table so that its best pair costs 0 (false: the paper's -log(g2 + xi), under
    #: which leaving a grouped object out is cheaper than any material for it).
    shift: bool = True
    #: integer units per 1.0 of cost.
    resolution: int = 1000
    #: CP-SAT encoding of the pair costs (all exact, docs/solver.md): one literal per finish pair
    #: with a cost (pairs), per pair of finish classes with identical cost rows / columns
    #: (classes), or classes with transportation constraints (transport).
    encoding: Literal["classes", "transport", "pairs"] = "transport"


@dataclass(frozen=True)
class G3Params:
    #: corrected: minimise 1 - exp(-D / sigma) per room; paper: minimise exp(-sum D) (pushes away).
    variant: Literal["corrected", "paper"] = "corrected"
    hue: Literal["circular", "linear"] = "circular"
    #: colour distance M of the coverage and the fidelity: ciede2000, (Delta E00 / 100)^2 on
    #: CIELAB (default: the perceptual distance the scene evaluation measures); hsv: the
    #: paper's w_h dh^2 + w_s ds^2 + w_v dv^2 (``hue`` and ``w`` apply to hsv only).
    distance: Literal["hsv", "ciede2000"] = "ciede2000"
    w: tuple[float, float, float] = (1.0, 1.0, 3.0)
    sigma: float = 1.0
    #: nearest: every target colour is matched to its nearest used finish colour and the room's
    #: distance is the plain sum over target colours (the paper's sum over 5); weighted: the same
    #: with each target colour's term scaled by 5 * its pixel share; extracted: the paper's M between
    #: the target and the five-colour palette extracted from the furnished room's surface colours
    #: weighted by area (``cpscene.style.extract_surface_palette``), colour i paired with colour i.
    #: Not exactly encodable: solved through an encodable surrogate and a local search under the
    #: exact score (``cpscene.solve.extracted``).
    matching: Literal["nearest", "weighted", "extracted"] = "nearest"
    #: weight of the area-weighted palette fidelity in D_i (0: coverage only, the pre-0.2 G3):
    #: D_i = coverage_i + fidelity * n_t * sum_u a_u min_t M(t, u) / A_ref_i (docs/formulation.md).
    fidelity: float = 1.0
    #: integer units per 1.0 of palette distance M.
    resolution: int = 1000
    #: breakpoints of the piecewise-linear under-estimator of the exp transform.
    pwl_breakpoints: int = 64
    #: the hybrid palette D of a multi-label room: colours matched by optimal assignment with the
    #: formulation's hue rule (matched), or as printed: colour i with colour i (palettes ordered by
    #: weight) and the RMS on every channel including hue (literal).
    hybrid: Literal["matched", "literal"] = "matched"


@dataclass(frozen=True)
class HParams:
    #: expectation: H2 rewards, for every pair of rooms sharing a label, the match expectation
    #: of the categories in which their lists differ (half of each side's E over the symmetric
    #: difference; same units as H1); jaccard: the Jaccard distance of the two category sets;
    #: paper: H2 as printed (does not reward dissimilarity); distinct: the expectation distance
    #: plus, for two different lists, one mean category of the two rooms
    #: (:func:`cpscene.lists.pair_unit`), which pays for a difference already for two rooms.
    h2: Literal["expectation", "distinct", "jaccard", "paper"] = "distinct"
    #: multi-label rooms: the paper's sum of label probabilities, or their mean.
    multilabel: Literal["sum", "normalised"] = "sum"
    #: knowledge score above which a category must appear at least once (theta >= 1).
    score_threshold: float = 2.5
    #: integer units per 1.0 of H.
    resolution: int = 1000


@dataclass(frozen=True)
class ListParams:
    #: GloVe cosine similarity at or above which two categories are substitutes.
    similarity_threshold: float = 0.95
    #: maximal share of rooms in which substitutes co-occur directly.
    max_cooccurrence: float = 0.1
    #: categories below this probability are cut from a room type's list.
    min_probability: float = 0.005
    max_categories: int = 12


@dataclass(frozen=True)
class CoherenceParams:
    #: off: rooms are independent; family: a category present in several rooms of the house costs
    #: ``strength`` for every instance family beyond the first (G4, docs/formulation.md).
    variant: Literal["off", "family"] = "off"
    #: nats per extra family; None: derived from the corpus (cpscene.coherence.family_strength).
    strength: float | None = None
    #: weight of G4 in G (G = mu1 G1 + mu2 G2 + mu3 G3 + weight G4): fitted so that the S/M suite's
    #: cross-room same-family odds rise by the RoboTHOR apartments' odds ratio (docs/formulation.md,
    #: "G4"); the first weight, 1/3, is ``formulations/coherence-strong.toml``.
    weight: float = 0.0003


@dataclass(frozen=True)
class JointParams:
    #: weight of H against G in the joint mode objective (minimise G - h_weight * H).
    h_weight: float = 0.1


@dataclass(frozen=True)
class Formulation:
    name: str = "cpscene"
    description: str = ""
    weights: Weights = field(default_factory=Weights)
    g1: G1Params = field(default_factory=G1Params)
    g2: G2Params = field(default_factory=G2Params)
    g3: G3Params = field(default_factory=G3Params)
    h: HParams = field(default_factory=HParams)
    lists: ListParams = field(default_factory=ListParams)
    joint: JointParams = field(default_factory=JointParams)
    coherence: CoherenceParams = field(default_factory=CoherenceParams)

    @property
    def coherent(self) -> bool:
        """Whether G4 couples the rooms (variant on, positive weight and strength)."""
        c = self.coherence
        if c.variant == "off" or c.weight == 0:
            return False
        return c.strength is None or c.strength > 0

    # ----------------------------------------------------------------- loading
    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "formulation") -> Formulation:
        return _build(cls, data, source)

    @classmethod
    def from_toml(cls, path: str | Path) -> Formulation:
        from cpscene.io import read_user_text

        p = Path(path)
        text = read_user_text(p, "formulation file")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"not valid TOML: {exc}", str(p)) from exc
        return cls.from_dict(data, str(p))

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["weights"]["lambda"] = out["weights"].pop("lam")
        out["g3"]["w"] = list(out["g3"]["w"])
        return out

    def replace(self, **changes: Any) -> Formulation:
        """A copy with dotted-key changes, e.g. ``replace(**{"weights.mu2": 0.0})``."""
        data = self.to_dict()
        for key, value in changes.items():
            parts = key.split(".")
            target = data
            for part in parts[:-1]:
                if part not in target or not isinstance(target[part], dict):
                    raise InputError(f"unknown formulation section {part!r}", key)
                target = target[part]
            target[parts[-1]] = value
        return Formulation.from_dict(data, "replace()")


_ALIASES = {"lambda": "lam"}


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise InputError(f"expected a table, got {type(data).__name__}", where)
    hints = get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        attr = _ALIASES.get(key, key)
        if attr not in names:
            allowed = ", ".join(sorted(k if k != "lam" else "lambda" for k in names))
            raise InputError(f"unknown key {key!r} (allowed: {allowed})", f"{where}.{key}" if where else key)
        kwargs[attr] = _coerce(hints[attr], value, f"{where}.{key}")
    obj = cls(**kwargs)
    _check_ranges(obj, where)
    return obj


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = get_origin(tp)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return _build(tp, value, where)
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise InputError(f"{value!r} is not one of {', '.join(map(repr, allowed))}", where)
        return value
    if origin in (typing.Union, types.UnionType):
        members = [a for a in get_args(tp) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() == "none"):
            return None
        return _coerce(members[0], value, where)
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise InputError(f"expected a list of {len(args)} numbers", where)
        return tuple(_coerce(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if tp is bool:
        if not isinstance(value, bool):
            raise InputError(f"expected true or false, got {value!r}", where)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"expected a number, got {value!r}", where)
        if not math.isfinite(value):
            raise InputError(f"expected a finite number, got {value!r}", where)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"expected an integer, got {value!r}", where)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise InputError(f"expected a string, got {value!r}", where)
        return value
    raise InputError(f"unsupported value {value!r}", where)  # pragma: no cover


def _check_ranges(obj: Any, where: str) -> None:
    def bad(key: str, msg: str) -> None:
        raise InputError(msg, f"{where}.{key}")

    if isinstance(obj, Weights):
        for k in ("mu1", "mu2", "mu3", "lam"):
            if getattr(obj, k) < 0:
                bad("lambda" if k == "lam" else k, "weights must be non-negative")
    if isinstance(obj, G1Params | G2Params | G3Params | HParams) and not 1 <= obj.resolution <= 1_000_000:
        bad("resolution", "resolution must be between 1 and 1000000")
    if isinstance(obj, G1Params) and not 0 < obj.ceiling <= 1:
        bad("ceiling", "ceiling must be in (0, 1]")
    if isinstance(obj, G2Params):
        if not 0 < obj.xi < 1:
            bad("xi", "xi must be in (0, 1)")
        if obj.smoothing < 0:
            bad("smoothing", "smoothing must be non-negative")
    if isinstance(obj, G3Params):
        if obj.sigma <= 0:
            bad("sigma", "sigma must be positive")
        if obj.fidelity < 0:
            bad("fidelity", "fidelity must be non-negative")
        if any(x < 0 for x in obj.w):
            bad("w", "channel weights must be non-negative")
        if obj.pwl_breakpoints < 2:
            bad("pwl_breakpoints", "at least 2 breakpoints")
    if isinstance(obj, CoherenceParams):
        if obj.weight < 0:
            bad("weight", "the coherence weight must be non-negative")
        if obj.strength is not None and obj.strength < 0:
            bad("strength", "the coherence strength must be non-negative")
    if isinstance(obj, ListParams):
        if not -1 <= obj.similarity_threshold <= 1:
            bad("similarity_threshold", "a cosine similarity is in [-1, 1]")
        if obj.max_categories < 1:
            bad("max_categories", "at least one category")


FORMULATIONS_DIR = Path(__file__).resolve().parent.parent / "formulations"


def formulation_dirs() -> list[Path]:
    """Where named formulations are looked up: the checkout's ``formulations/`` and the installed
    data package ``cpscene.formulations`` (the same files, installed by ``pip install .``)."""
    dirs = [FORMULATIONS_DIR] if FORMULATIONS_DIR.is_dir() else []
    installed = Path(__file__).resolve().parent / "formulations"
    if installed.is_dir() and installed not in dirs:
        dirs.append(installed)
    return dirs


def known_formulations() -> list[str]:
    return sorted({q.stem for d in formulation_dirs() for q in d.glob("*.toml")})


def load_formulation(name_or_path: str | Path | None = None) -> Formulation:
    """Load a formulation by file path or by name of a file in ``formulations/``.

    ``None`` gives the default (``formulations/cpscene.toml``, else the built-in defaults, which
    are the same values).
    """
    if name_or_path is None:
        name_or_path = "cpscene"
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.exists():
        return Formulation.from_toml(p)
    for base in formulation_dirs():
        cand = base / f"{name_or_path}.toml"
        if cand.exists():
            return Formulation.from_toml(cand)
    if str(name_or_path) == "cpscene":
        return Formulation()
    known = known_formulations()
    raise InputError(f"unknown formulation {str(name_or_path)!r}; known: {', '.join(known) or '(none)'}")


__all__ = [
    "FORMULATIONS_DIR",
    "CoherenceParams",
    "Formulation",
    "G1Params",
    "G2Params",
    "G3Params",
    "HParams",
    "JointParams",
    "ListParams",
    "Weights",
    "formulation_dirs",
    "known_formulations",
    "load_formulation",
]
