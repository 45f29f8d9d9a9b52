"""Preparation: a House, the packaged data and a formulation become the two problems.

- :func:`build_list_problem` - the list stage (`ListProblem`): candidate lists per room.
- :func:`build_problem` - the instance stage (`Problem`) for a chosen list per room:
  theta bounds from the category model, fitting catalog instances, the finishes of their
  part classes, occupation targets from the corpus, CSR group pairs with their cost tables,
  and the target palettes.
- :func:`build_room_options` - every option of every room as a `RoomProblem` (joint mode).

Everything is deterministic; the expensive parts (topic model, CSR tests, material statistics)
are cached by their modules. Every builder takes ``data``, a :class:`DataBundle` (default: the
packaged data, :func:`packaged_data`): an imported catalog and corpus plug in there.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

from cpscene.catalog import Catalog, Instance
from cpscene.coherence import instance_family
from cpscene.data.bundle import DataBundle, packaged_data
from cpscene.errors import InputError
from cpscene.finishes import Finishes
from cpscene.formulation import Formulation, load_formulation
from cpscene.geometry import fitter
from cpscene.house import House, Opening, Room
from cpscene.lists import CategoryModel, category_model
from cpscene.lists import build_list_problem as _build_list_problem
from cpscene.log import logger
from cpscene.problem import (
    CategorySlot,
    Colour,
    FinishOption,
    GroupPair,
    InstanceOption,
    ListOption,
    ListProblem,
    Problem,
    RoomProblem,
    part_surfaces,
    visible_surface,
)
from cpscene.scene import Scene


def category_model_for(formulation: Formulation, data: DataBundle | None = None) -> CategoryModel:
    """The category model of ``data``: the packaged one (cached by ``cpscene.lists``) for the
    packaged corpus, else one trained on the bundle's corpus (cached per bundle); lists keep
    only the tokens the bundle's catalog has instances for."""
    if data is None or data.is_packaged:
        return category_model(formulation)
    return _user_model(data, formulation.lists, formulation.h)


@lru_cache(maxsize=8)
def _user_model(data: DataBundle, lists: Any, h: Any) -> CategoryModel:
    import dataclasses

    from cpscene.lists import FINE_LISTS, build_category_model
    from cpscene.topics import load_annotations

    if data.corpus is None:
        model = category_model(Formulation(lists=lists, h=h))
    else:
        model = build_category_model(data.corpus, load_annotations(), lists, h, FINE_LISTS)
    if data.packaged_catalog:
        return model
    have = {i.fine_category for i in data.catalog} | {i.category for i in data.catalog}

    def keep(token: str) -> bool:
        return token in have or model.coarse.get(token, token) in have

    lists_: dict[str, tuple[tuple[str, ...], ...]] = {}
    for rt, variants in model.lists.items():
        out: list[tuple[str, ...]] = []
        for v in variants:
            kept = tuple(t for t in v if keep(t))
            if kept and kept not in out:
                out.append(kept)
        if out:
            lists_[rt] = tuple(out)
    return dataclasses.replace(model, lists=lists_)


def resolve_formulation(formulation: Formulation | str | None) -> Formulation:
    if isinstance(formulation, Formulation):
        return formulation
    return load_formulation(formulation)


# ------------------------------------------------------------------ occupation targets
def occupation_target(
    labels: Sequence[str], formulation: Formulation, data: DataBundle | None = None
) -> tuple[float, float, float]:
    """(delta, sigma, ceiling) of a room with ``labels``.

    delta is the fitted distribution's mean (``g1.delta = "mean"``) or median of each label;
    multi-label rooms take the mean of their labels' deltas (``g1.multilabel = "mean"``) or the
    largest (``"max"``), and the matching sigma (mean of sigmas, or the sigma of the max label).
    The ceiling is ``g1.ceiling``, lowered to ``delta + ceiling_sigmas * sigma`` when set.
    """
    d = data or packaged_data()
    stats = [(d.occupation[lab], lab) for lab in labels if lab in d.occupation]
    if not stats:
        raise InputError(f"no occupation statistics for labels {list(labels)}")
    key = "delta" if formulation.g1.delta == "mean" else "median"
    pairs = [(float(s[key]), float(s["sigma"])) for s, _ in stats]  # type: ignore[arg-type]
    if formulation.g1.multilabel == "max":
        delta, sigma = max(pairs)
    else:
        delta = sum(p[0] for p in pairs) / len(pairs)
        sigma = sum(p[1] for p in pairs) / len(pairs)
    ceiling = formulation.g1.ceiling
    if formulation.g1.ceiling_sigmas is not None:
        ceiling = min(ceiling, delta + formulation.g1.ceiling_sigmas * sigma)
    return delta, max(sigma, 1e-6), ceiling


# ------------------------------------------------------------------ candidates
def instances_for(token: str, catalog: Catalog, model: CategoryModel) -> tuple[Instance, ...]:
    """Catalog instances of a list token: by fine category, else by (coarse) category."""
    fine = catalog.by_fine_category(token)
    if fine:
        return fine
    return catalog.by_category(model.coarse.get(token, token))


#: the InstanceOption of every catalog instance asked for, by id(instance) (with the instance,
#: which keeps the id valid): the same few hundred instances fit most rooms of a building.
_OPTIONS: dict[int, tuple[Instance, InstanceOption]] = {}


def _instance_option(inst: Instance) -> InstanceOption:
    hit = _OPTIONS.get(id(inst))
    if hit is None or hit[0] is not inst:
        if len(_OPTIONS) > 200_000:  # many catalogs loaded in one process (a service)
            _OPTIONS.clear()
        hit = _OPTIONS[id(inst)] = (inst, _make_instance_option(inst))
    return hit[1]


def _make_instance_option(inst: Instance) -> InstanceOption:
    surfaces = part_surfaces(inst.width, inst.depth, inst.height, inst.floor, tuple(p.key for p in inst.parts))
    return InstanceOption(inst.id, inst.width, inst.depth, inst.height, inst.floor, inst.classes, surfaces,
                          instance_family(inst.id))


def catalog_surface_ratio(catalog: Catalog | None = None) -> float:
    """The median visible surface per m2 of footprint over the catalog's floor-standing
    instances (the source of ``cpscene.problem.SURFACE_PER_FOOTPRINT``)."""
    import statistics

    cat = catalog or packaged_data().catalog
    return float(statistics.median(visible_surface(i.width, i.depth, i.height, True) / i.area
                                   for i in cat if i.floor and i.area > 0))


def _finish_options(finishes: Finishes, cls: str, catalog: Catalog | None = None) -> tuple[FinishOption, ...]:
    """The finishes of a finish class: a part-specific slot's own finishes (imported catalogs:
    its measured colour and alternatives), else the shared library of the class."""
    own = catalog.slot_options(cls) if catalog is not None else ()
    fs = tuple(finishes.get(n) for n in own) if own else finishes.by_class(cls)
    return tuple(FinishOption(f.name, f.cls, f.tone, f.colour) for f in fs)


def _group_pairs(
    tokens: Sequence[str],
    classes_of: Mapping[str, Sequence[str]],
    finishes_by_class: Mapping[str, Sequence[FinishOption]],
    model: CategoryModel,
    formulation: Formulation,
    data: DataBundle | None = None,
) -> tuple[GroupPair, ...]:
    """Group pairs over list tokens: the CSR pairs are coarse categories; a token pair is a
    group pair when its coarse pair passes. Components, weights and tables follow
    :func:`cpscene.groups.group_pairs_for_room` on the tokens. A bundle with its own corpus
    supplies the spatial groups and material statistics."""
    from cpscene.groups import group_pairs_for_room, grouped_pairs, material_stats

    params = formulation.g2
    corpus = data.group_corpus if data is not None else None
    source = "ithor" if corpus is None else "all"
    stats = None
    if data is not None and not data.is_packaged:
        stats = material_stats(corpus, data.finishes, source=source, level=params.level)
    coarse = {t: model.coarse.get(t, t) for t in tokens}
    if params.variant == "magic_decorator":
        pairs: frozenset[tuple[str, str]] | None = None
    else:
        passing = grouped_pairs(corpus, source)
        pairs = frozenset(
            (a, b) if a < b else (b, a)
            for i, a in enumerate(tokens)
            for b in tokens[i + 1:]
            if coarse[a] != coarse[b] and tuple(sorted((coarse[a], coarse[b]))) in passing
        )
    by_token = group_pairs_for_room(tokens, classes_of, finishes_by_class, params, pairs=pairs, stats=stats)
    if all(coarse[t] == t for t in tokens):
        return by_token
    # cost tables are looked up by the coarse categories the statistics are counted over
    from cpscene.groups import g2_cost_table, relative_to_available

    out = []
    for gp in by_token:
        ca, cb = coarse[gp.cat_a], coarse[gp.cat_b]
        tables = {
            cls_pair: g2_cost_table(
                ca, cb, cls_pair[0], cls_pair[1],
                finishes_by_class[cls_pair[0]], finishes_by_class[cls_pair[1]], params, stats=stats,
            )
            for cls_pair in gp.cost
        }
        out.append(GroupPair(gp.cat_a, gp.cat_b, gp.weight, relative_to_available(tables)))
    return tuple(out)


def build_room_problem(
    room: Room,
    option: ListOption,
    formulation: Formulation,
    palette: Sequence[Colour],
    model: CategoryModel | None = None,
    data: DataBundle | None = None,
    palette_source: Mapping[str, Any] | None = None,
    openings: Sequence[Opening] = (),
) -> RoomProblem:
    """The instance-stage problem of one room for one of its list options (``openings``: the
    house's doors and windows on the room's boundary, kept for the layout stage)."""
    d = data or packaged_data()
    m = model or category_model_for(formulation, d)
    delta, sigma, ceiling = occupation_target(room.labels, formulation, d)
    tmins = {t: m.theta_min(t, room.labels, option.categories) for t in option.categories}
    for req in room.required:
        # a required (coarse) category needs one of its tokens, not all of them: the
        # category model's representative, else the list's first token of that category
        tokens = [t for t in option.categories if t == req or m.coarse.get(t, t) == req]
        if tokens and max(tmins[t] for t in tokens) == 0:
            tmins[tokens[0]] = 1
    # the verifier checks required categories by slot name: name the token that carries it
    required = tuple(
        next((t for t in option.categories if (t == req or m.coarse.get(t, t) == req) and tmins[t] >= 1), req)
        for req in room.required
    )
    slots = []
    classes_of: dict[str, list[str]] = {}
    fits = fitter(room.polygon)
    for token in option.categories:
        cands = instances_for(token, d.catalog, m)
        fitting = tuple(_instance_option(i) for i in cands if fits(i.width, i.depth))
        tmin = tmins[token]
        tmax = max(m.theta_max(token, room.labels, option.categories, room.area), tmin)
        slots.append(CategorySlot(token, tmin, tmax, fitting, catalog_count=len(cands)))
        seen: list[str] = []
        for inst in fitting:
            for c in inst.classes:
                if c not in seen:
                    seen.append(c)
        classes_of[token] = seen
    classes = sorted({c for cs in classes_of.values() for c in cs})
    finishes_by_class = {c: _finish_options(d.finishes, c, d.catalog) for c in classes}
    groups = _group_pairs(list(option.categories), classes_of, finishes_by_class, m, formulation, d)
    return RoomProblem(
        room_id=room.id,
        labels=tuple(room.labels),
        polygon=tuple(room.polygon),
        area=room.area,
        delta=delta,
        sigma=sigma,
        ceiling=ceiling,
        categories=tuple(slots),
        finishes=finishes_by_class,
        target_palette=tuple(palette),
        group_pairs=groups,
        list_id=option.id,
        required=required,
        forbidden=tuple(room.forbidden),
        exclusive=tuple(m.conflicts(option.categories)),
        palette_source=dict(palette_source or {}),
        openings=tuple(openings),
    )


# ------------------------------------------------------------------ the public builders
def build_list_problem(
    house: House, formulation: Formulation | str | None = None, *, data: DataBundle | None = None
) -> ListProblem:
    """The list stage's problem: every room's options, without those whose mandatory categories
    cannot fit the room (:func:`fitting_options`)."""
    f = resolve_formulation(formulation)
    model = category_model_for(f, data)
    if data is not None and not data.packaged_catalog:
        for r in house.rooms:
            if not any(lab in model.lists for lab in r.labels):
                raise InputError(
                    f"the catalog has no instance of any category listed for {'/'.join(r.labels)} rooms "
                    f"(it has {', '.join(data.catalog.categories())}); import some, or pass --merge",
                    f"room {r.id}",
                )
    lp = _build_list_problem(house, f, model)
    memo: dict[tuple[object, ...], frozenset[str]] = {}  # rooms of equal labels share the mandatory sets
    rooms = tuple(
        dataclasses.replace(lr, options=fitting_options(house.room(lr.room_id), lr.options, f, model, data,
                                                        mandatory_memo=memo))
        for lr in lp.rooms
    )
    return dataclasses.replace(lp, rooms=rooms)


def fitting_options(
    room: Room, options: Sequence[ListOption], formulation: Formulation, model: CategoryModel,
    data: DataBundle | None = None, *, mandatory_memo: dict[tuple[object, ...], frozenset[str]] | None = None,
) -> tuple[ListOption, ...]:
    """The options whose mandatory categories (theta_min >= 1, and one token of each required
    category) each have a catalog instance that fits the room polygon, with the smallest
    floor-standing ones together under the occupation ceiling: a necessary condition of a
    feasible instance stage (the list stage does not see the rooms' sizes otherwise). When no
    option passes, all are kept, and the instance stage explains the infeasibility.
    ``mandatory_memo`` keeps the mandatory categories of an option across rooms of equal labels
    and required categories (they do not depend on the polygon)."""
    d = data or packaged_data()
    ceiling = occupation_target(room.labels, formulation, d)[2] * room.area
    smallest: dict[str, float | None] = {}
    fits_room = fitter(room.polygon)

    def need(token: str) -> float | None:
        """The smallest floor area of a fitting instance (0 when one hangs on the wall), None
        when none fits."""
        if token not in smallest:
            fits = [i for i in instances_for(token, d.catalog, model) if fits_room(i.width, i.depth)]
            smallest[token] = None if not fits else (0.0 if not all(i.floor for i in fits) else min(i.area for i in fits))
        return smallest[token]

    memo = {} if mandatory_memo is None else mandatory_memo

    def mandatory_of(option: ListOption) -> frozenset[str]:
        key = (option.categories, tuple(room.labels), tuple(room.required))
        if key not in memo:
            cats = option.categories
            mandatory = {t for t in cats if model.theta_min(t, room.labels, cats) >= 1}
            for req in room.required:
                toks = [t for t in cats if t == req or model.coarse.get(t, t) == req]
                if toks and not mandatory & set(toks):
                    mandatory.add(toks[0])
            memo[key] = frozenset(mandatory)
        return memo[key]

    def fits(option: ListOption) -> bool:
        mandatory = mandatory_of(option)
        total = 0.0
        for t in sorted(mandatory):
            a = need(t)
            if a is None:
                return False
            total += a
        return total <= ceiling + 1e-9

    kept = tuple(o for o in options if fits(o))
    return kept or tuple(options)


def _palettes(
    house: House, palettes: Mapping[str, Any] | None, style: Any, formulation: Formulation | None = None
) -> tuple[dict[str, tuple[Colour, ...]], dict[str, dict[str, Any]]]:
    """Per room its target colours and where they came from (``{}`` for given palettes)."""
    sources: dict[str, dict[str, Any]] = {}
    if palettes is None:
        from cpscene.style import target_palettes_with_sources

        hybrid = formulation.g3.hybrid if formulation is not None else "matched"
        palettes, sources = target_palettes_with_sources(house, style, hybrid=hybrid)
    out: dict[str, tuple[Colour, ...]] = {}
    for r in house.rooms:
        if r.id not in palettes:
            raise InputError(f"no target palette for room {r.id!r}")
        p = palettes[r.id]
        out[r.id] = tuple(p.colours) if hasattr(p, "colours") else tuple(p)  # type: ignore[arg-type]
    return out, sources


def _option(list_problem: ListProblem, room_id: str, option_id: str) -> ListOption:
    for lr in list_problem.rooms:
        if lr.room_id == room_id:
            for o in lr.options:
                if o.id == option_id:
                    return o
            known = ", ".join(o.id for o in lr.options)
            raise InputError(f"room {room_id!r} has no list option {option_id!r} (options: {known})")
    raise InputError(f"unknown room {room_id!r}")


def build_problem(
    house: House,
    choice: Mapping[str, str],
    formulation: Formulation | str | None = None,
    palettes: Mapping[str, Any] | None = None,
    *,
    style: Any = None,
    list_problem: ListProblem | None = None,
    data: DataBundle | None = None,
) -> Problem:
    """The instance-stage Problem for ``choice`` (room id -> list option id)."""
    f = resolve_formulation(formulation)
    lp = list_problem or build_list_problem(house, f, data=data)
    pals, sources = _palettes(house, palettes, style, f)
    m = category_model_for(f, data)
    rooms = tuple(
        build_room_problem(r, _option(lp, r.id, choice[r.id]), f, pals[r.id], m, data, palette_source=sources.get(r.id),
                           openings=house.openings_of(r.id))
        for r in house.rooms
    )
    logger.debug("prepared %s: %d rooms", house.name, len(rooms))
    return Problem(name=house.name, rooms=rooms, formulation=f)


def build_room_options(
    house: House,
    formulation: Formulation | str | None = None,
    palettes: Mapping[str, Any] | None = None,
    *,
    style: Any = None,
    list_problem: ListProblem | None = None,
    data: DataBundle | None = None,
) -> tuple[ListProblem, dict[str, dict[str, RoomProblem]]]:
    """Every list option of every room as a RoomProblem (for the joint mode)."""
    f = resolve_formulation(formulation)
    lp = list_problem or build_list_problem(house, f, data=data)
    pals, sources = _palettes(house, palettes, style, f)
    m = category_model_for(f, data)
    out: dict[str, dict[str, RoomProblem]] = {}
    for lr in lp.rooms:
        room = house.room(lr.room_id)
        out[lr.room_id] = {o.id: build_room_problem(room, o, f, pals[room.id], m, data,
                                                    palette_source=sources.get(room.id),
                                                    openings=house.openings_of(room.id))
                           for o in lr.options}
    return lp, out


def build_problem_for_scene(
    house: House,
    scene: Scene,
    formulation: Formulation | str | None = None,
    style: Any = None,
    palettes: Mapping[str, Any] | None = None,
    *,
    data: DataBundle | None = None,
) -> Problem:
    """The Problem a scene answers: its rooms' list ids pick the options."""
    choice: dict[str, str] = {}
    for r in house.rooms:
        rs = scene.room(r.id)
        if rs is None:
            raise InputError(f"the scene has no room {r.id!r}", "$.rooms")
        choice[r.id] = rs.list_id
    return build_problem(house, choice, formulation, palettes, style=style, data=data)


__all__ = [
    "DataBundle",
    "build_list_problem",
    "build_problem",
    "build_problem_for_scene",
    "build_room_options",
    "build_room_problem",
    "category_model_for",
    "fitting_options",

    "catalog_surface_ratio",
    "instances_for",
    "occupation_target",
    "packaged_data",
    "resolve_formulation",
]
