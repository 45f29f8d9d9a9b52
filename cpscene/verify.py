"""The exact verifier: re-scores an answer with the continuous objective of
``docs/formulation.md`` and checks every hard constraint.

It is the ground truth of cpscene and imports nothing of ortools. ``evaluate`` never stops at
the first violation: it returns all of them, and still computes a best-effort G (a placement
whose instance or finish cannot be resolved contributes nothing to the term that needs it).

Conventions of :class:`Evaluation`:

- ``terms["G1"]``, ``terms["G2"]``, ``terms["G3"]``: the terms after their transforms,
  unweighted; ``terms["mu1*G1"]``, ``terms["mu2*G2"]``, ``terms["mu3*G3"]``: the weighted
  contributions, whose sum is ``g``.
- ``rooms[id].g1`` and ``rooms[id].g2`` are the room's additive shares of ``G1`` and ``G2``
  (unweighted; they sum to the terms). ``rooms[id].g3`` is the room's share of ``G3`` for the
  ``corrected`` variant and ``None`` for ``paper`` (``exp(-sum D)`` does not split by room).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from cpscene.errors import InputError
from cpscene.formulation import Formulation
from cpscene.geometry import rectangle_fits
from cpscene.problem import (
    CategorySlot,
    Colour,
    FinishOption,
    InstanceOption,
    Problem,
    RoomProblem,
    surface_reference,
)
from cpscene.scene import Placement, RoomScene, Scene

#: violation codes (``Violation.code``).
VIOLATION_CODES: tuple[str, ...] = (
    "unknown_room",  # the scene names a room the problem does not have
    "duplicate_room",  # the scene lists a room twice
    "missing_room",  # a problem room is absent from the scene (scored as empty)
    "list_mismatch",  # the room's list_id differs from the problem's
    "missing_placement",  # a slot of the list has no placement (scored as theta = 0)
    "duplicate_placement",  # two placements for one category (the first is scored)
    "unknown_category",  # a placement names a category outside the list
    "theta_bounds",  # theta outside [theta_min, theta_max]
    "instance_missing",  # theta >= 1 without an instance
    "instance_when_absent",  # theta == 0 with an instance or finishes
    "instance_wrong_category",  # the instance is a candidate of another category
    "instance_not_candidate",  # the instance is not among the slot's candidates
    "finish_missing",  # a part class of the instance has no finish
    "finish_extra_class",  # a finish for a class the instance does not have
    "finish_unknown",  # the finish is not available in the room at all
    "finish_wrong_class",  # the finish is available, but for another class
    "ceiling",  # occupation above the room's ceiling
    "footprint",  # the instance's footprint does not fit inside the room polygon
    "required_absent",  # a required category has theta == 0
    "forbidden_present",  # a forbidden category is placed
    "variant_conflict",  # two categories of an exclusive pair (size variants) are both placed
    # the arrangement (a room with poses), cpscene.layout.check; the message names the copies and the amount
    "layout_pose_missing", "layout_pose_extra", "layout_pose_instance", "layout_outside", "layout_overlap",
    "layout_clearance", "layout_door_blocked", "layout_window_blocked", "layout_not_against_wall",
    "layout_unreachable", "layout_support",
)


@dataclass(frozen=True)
class Violation:
    room_id: str
    code: str
    message: str


@dataclass(frozen=True)
class RoomEvaluation:
    room_id: str
    #: occupation proportion g1_i.
    occupation: float
    #: g1_i - delta_i.
    deviation: float
    #: (g1_i - delta_i)^2 (squared) or ((g1_i - delta_i) / sigma_i)^2 (sigma).
    squared_deviation: float
    #: the room's share of G1: squared_deviation / (2 n_r).
    g1: float
    #: the room's share of G2 (sum over its group pairs of weight * cost).
    g2: float
    #: "cat_a|cat_b" -> weight * cost of that pair.
    pair_costs: dict[str, float]
    #: D_i, the coverage of the target palette by the used colours.
    palette_distance: float
    #: d_it per target colour, in target order.
    target_distances: tuple[float, ...]
    #: the room's share of G3 (corrected), None for the paper variant.
    g3: float | None
    #: names of the finishes whose colours form U_i (sorted).
    used_finishes: tuple[str, ...]
    #: HSV of the used colours, in the order of ``used_finishes``.
    used_colours: tuple[tuple[float, float, float], ...]
    #: F_i, the area-weighted fidelity: g3.fidelity * n_t * sum_u a_u m_u / A_ref (added to G3
    #: linearly, outside the exp transform).
    palette_fidelity: float = 0.0
    #: visible surface (m2) of each used finish, in the order of ``used_finishes``.
    used_areas: tuple[float, ...] = ()
    #: HSV of the palette extracted from the room's surfaces (``g3.matching = "extracted"``, in
    #: the order paired with the target; empty otherwise).
    room_palette: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True)
class Evaluation:
    g: float
    terms: dict[str, float]
    rooms: dict[str, RoomEvaluation]
    violations: tuple[Violation, ...] = ()
    feasible: bool = True
    formulation: str = field(default="")

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "g": self.g,
            "feasible": self.feasible,
            "formulation": self.formulation,
            "terms": dict(self.terms),
            "rooms": {
                rid: {
                    **{k: v for k, v in asdict(r).items()
                   if k not in ("target_distances", "used_finishes", "used_colours", "used_areas", "room_palette")},
                    "target_distances": list(r.target_distances),
                    "used_finishes": list(r.used_finishes),
                    "used_colours": [list(c) for c in r.used_colours],
                    "used_areas": list(r.used_areas),
                    "room_palette": [list(c) for c in r.room_palette],
                }
                for rid, r in self.rooms.items()
            },
            "violations": [asdict(v) for v in self.violations],
        }


# ------------------------------------------------------------------ colours
def colour_distance(a: Colour, b: Colour, form: Formulation) -> float:
    """M(t, u) of two colours under ``form.g3``.

    ``distance = "hsv"``: ``w_h dh^2 + w_s ds^2 + w_v dv^2`` on HSV in [0, 1], hue circular
    or linear (``cpscene.style.colour_distance``); ``"ciede2000"``: ``(Delta E00 / 100)^2`` on
    CIELAB (``cpscene.style.ciede2000``, colour-science).
    """
    from cpscene import style

    g3 = form.g3
    if g3.distance == "ciede2000":
        return (_ciede2000(tuple(a.lab), tuple(b.lab)) / 100.0) ** 2
    return style.colour_distance(a.hsv, b.hsv, g3.w, g3.hue)


#: memo of CIEDE2000 per pair of CIELAB tuples (a room's few colours meet again in every answer
#: the verifier, the baselines and the models score; colour-science takes about 0.1 ms a pair).
_DE00: dict[tuple[tuple[float, ...], tuple[float, ...]], float] = {}
_DE00_MAX = 1 << 20


def _ciede2000(lab_a: tuple[float, ...], lab_b: tuple[float, ...]) -> float:
    key = (lab_a, lab_b)
    v = _DE00.get(key)
    if v is None:
        from cpscene import style

        if len(_DE00) >= _DE00_MAX:
            _DE00.clear()
        v = _DE00[key] = style.ciede2000(lab_a, lab_b)
    return v


def prime_colour_distances(problem: Problem) -> None:
    """Compute, in one vectorised call, the CIEDE2000 of every (target colour, finish colour) pair
    of the problem's rooms that is not memoised yet (``g3.distance = "ciede2000"`` only). The
    values are those :func:`colour_distance` computes pair by pair; this only saves time."""
    if problem.formulation.g3.distance != "ciede2000":
        return
    pairs: dict[tuple[tuple[float, ...], tuple[float, ...]], None] = {}
    for room in problem.rooms:
        labs = {tuple(f.colour.lab) for fs in room.finishes.values() for f in fs}
        for t in room.target_palette:
            for u in labs:
                key = (tuple(t.lab), u)
                if key not in _DE00:
                    pairs[key] = None
    if not pairs:
        return
    from cpscene import style

    keys = list(pairs)
    if len(_DE00) + len(keys) >= _DE00_MAX:
        _DE00.clear()
    de = style.ciede2000_array([a for a, _ in keys], [b for _, b in keys])
    _DE00.update((k, float(v)) for k, v in zip(keys, de, strict=True))


#: an upper bound on CIEDE2000 between sRGB colours (the largest found is about 119).
CIEDE2000_MAX = 120.0


def max_colour_distance(form: Formulation) -> float:
    """M_max: the distance of every target colour of a room without any used colour.

    hsv: ``w_h * (0.25 circular | 1 linear) + w_s + w_v`` (the largest value M can take);
    ciede2000: ``(CIEDE2000_MAX / 100)^2`` with CIEDE2000_MAX = 120, above the largest Delta E00
    between two sRGB colours (about 119, see docs/formulation.md), so an empty room is never
    better than a furnished one in any colours.
    """
    if form.g3.distance == "ciede2000":
        return (CIEDE2000_MAX / 100.0) ** 2
    wh, ws, wv = form.g3.w
    return wh * (0.25 if form.g3.hue == "circular" else 1.0) + ws + wv


def palette_distances(
    targets: tuple[Colour, ...], used: list[Colour], form: Formulation
) -> tuple[tuple[float, ...], float]:
    """(d_it per target, D_i) for a room's target palette and its used colours."""
    if used:
        d = tuple(min(colour_distance(t, u, form) for u in used) for t in targets)
    else:
        m = max_colour_distance(form)
        d = tuple(m for _ in targets)
    if form.g3.matching == "weighted":
        n = len(targets)
        total = sum(n * t.weight * x for t, x in zip(targets, d, strict=True))
    else:
        total = sum(d)
    return d, total


#: colours of the palette extracted from a furnished room (the paper's five-colour p_i(o)).
ROOM_PALETTE_SIZE = 5


def room_palette(colours: list[Colour], areas: list[float]) -> tuple[Colour, ...]:
    """p_i(o): the :data:`ROOM_PALETTE_SIZE`-colour palette of a room's surfaces, extracted by
    ``cpscene.style.extract_surface_palette`` (the image extractor's weighted k-means in CIELAB, on
    the surface colours weighted by their areas; deterministic, seed 0). Empty when no surface has
    a positive area."""
    if not any(a > 0 for a in areas):
        return ()
    # the extraction depends only on the multiset of (CIELAB, area): memoised on it
    key = tuple(sorted((tuple(c.lab), float(a)) for c, a in zip(colours, areas, strict=True) if a > 0))
    hit = _ROOM_PALETTES.get(key)
    if hit is None:
        from cpscene.style.extract import extract_surface_palette

        hit = extract_surface_palette(colours, areas, k=ROOM_PALETTE_SIZE, seed=0).colours
        if len(_ROOM_PALETTES) >= 100_000:
            _ROOM_PALETTES.clear()
        _ROOM_PALETTES[key] = hit
    return hit


_ROOM_PALETTES: dict[tuple[tuple[tuple[float, ...], float], ...], tuple[Colour, ...]] = {}


def extracted_distances(targets: tuple[Colour, ...], palette: tuple[Colour, ...],
                        form: Formulation) -> tuple[tuple[float, ...], float]:
    """(per target colour, M) of the paper's ``M(p_t, p_i(o))`` with the paper's pairing: target
    colour i with room colour i (both ordered by weight); a target colour left over when the room
    has fewer colours is paired with its nearest room colour, a room colour left over with its
    nearest target colour (``cpscene.style.match_palettes(..., matching="ordered")``), and each
    pair's distance is added to its target colour. No room colour: M_max per target colour."""
    if not targets:
        return (), 0.0
    if not palette:
        m = max_colour_distance(form)
        return tuple(m for _ in targets), m * len(targets)
    from cpscene.style import Palette, match_palettes

    g3 = form.g3
    pairs = match_palettes(Palette(targets), Palette(palette), g3.w, g3.hue, matching="ordered", metric=g3.distance)
    per = [0.0] * len(targets)
    for i, j in pairs:
        per[i] += colour_distance(targets[i], palette[j], form)
    return tuple(per), float(sum(per))


def room_distances(targets: tuple[Colour, ...], colours: list[Colour], areas: list[float],
                   form: Formulation) -> tuple[tuple[float, ...], float, tuple[Colour, ...]]:
    """(d_it per target, D_i, the room palette) under ``g3.matching``: the nearest-colour coverage
    (``nearest``, ``weighted``; no room palette) or the paper's M against the palette extracted
    from the room (``extracted``)."""
    if form.g3.matching == "extracted":
        pal = room_palette(colours, areas)
        d, total = extracted_distances(targets, pal, form)
        return d, total, pal
    d, total = palette_distances(targets, colours, form)
    return d, total, ()


def colour_distance_bound(t: Colour, form: Formulation) -> float:
    """The largest M(t, c) over every colour c: per HSV channel the farther end of [0, 1] (every
    HSV triple in [0, 1]^3 is a colour; circular hue: 0.5), under CIEDE2000 M_max."""
    if form.g3.distance == "ciede2000":
        return max_colour_distance(form)
    h, sat, v = (float(x) for x in t.hsv)
    wh, ws, wv = form.g3.w
    dh = 0.5 if form.g3.hue == "circular" else max(h, 1.0 - h)
    return wh * dh * dh + ws * max(sat, 1.0 - sat) ** 2 + wv * max(v, 1.0 - v) ** 2


def extracted_distance_bound(targets: tuple[Colour, ...], form: Formulation) -> float:
    """An upper bound on M(p_t, p_i(o)) over every furnishing of the room (``matching =
    "extracted"``): the pairs are the target colours and at most ROOM_PALETTE_SIZE - n_t room
    colours left over, each at most its colour's :func:`colour_distance_bound`; an empty room
    scores n_t * M_max."""
    if not targets:
        return 0.0
    b = [colour_distance_bound(t, form) for t in targets]
    furnished = sum(b) + max(0, ROOM_PALETTE_SIZE - len(targets)) * max(b)
    return max(furnished, len(targets) * max_colour_distance(form))


def nearest_target_distance(targets: tuple[Colour, ...], colour: Colour, form: Formulation) -> float:
    """m_u = min_t M(t, u): how far a surface colour is from the room's target palette (M_max
    when the room has no target colour)."""
    if not targets:
        return max_colour_distance(form)
    return min(colour_distance(t, colour, form) for t in targets)


def palette_fidelity(room: RoomProblem, colours: list[Colour], areas: list[float], form: Formulation) -> float:
    """The area-weighted fidelity F_i of G3: ``g3.fidelity * n_t * sum_u a_u m_u / A_ref`` with
    ``a_u`` the visible surface (m2) in colour u, ``m_u`` its distance to the nearest target
    colour and ``A_ref`` the room's fixed :func:`~cpscene.problem.surface_reference` (so the term
    is linear in the answer: a unit of off-palette surface always costs the same)."""
    fid = form.g3.fidelity
    if fid == 0 or not colours:
        return 0.0
    targets = room.target_palette
    total = sum(a * nearest_target_distance(targets, c, form) for c, a in zip(colours, areas, strict=True))
    return fid * max(len(targets), 1) * total / surface_reference(room)


def g1_square(room: RoomProblem, occupation: float, form: Formulation) -> float:
    dev = occupation - room.delta
    if form.g1.variant == "sigma":
        if room.sigma <= 0:
            raise InputError("sigma must be positive for g1.variant = 'sigma'", f"rooms[{room.room_id}].sigma")
        dev /= room.sigma
    return dev * dev


def g3_combine(distances: list[float], form: Formulation,
               fidelities: list[float] | None = None) -> tuple[float, list[float] | None]:
    """G3 from the rooms' coverage D_i and fidelity F_i, and the per-room shares (corrected only):
    corrected ``1/n_r sum_i (1 - exp(-D_i / sigma3) + F_i)``, paper ``exp(-sum_i D_i) + 1/n_r sum_i F_i``."""
    n = max(len(distances), 1)
    fid = fidelities if fidelities is not None else [0.0] * len(distances)
    if form.g3.variant == "paper":
        return math.exp(-sum(distances)) + sum(fid) / n, None
    shares = [(1.0 - math.exp(-d / form.g3.sigma) + f) / n for d, f in zip(distances, fid, strict=True)]
    return sum(shares), shares


# ------------------------------------------------------------------ rooms
@dataclass(frozen=True)
class RoomParts:
    """The separable parts of one room's answer (used by the exhaustive baseline)."""

    occupation: float
    squared_deviation: float
    g2: float
    pair_costs: dict[str, float]
    target_distances: tuple[float, ...]
    palette_distance: float
    used_finishes: tuple[str, ...]
    used_colours: tuple[tuple[float, float, float], ...]
    violations: tuple[Violation, ...]
    palette_fidelity: float = 0.0
    used_areas: tuple[float, ...] = ()
    #: (category, instance family) of every present placement (G4).
    families: tuple[tuple[str, str], ...] = ()
    #: HSV of the extracted room palette (``g3.matching = "extracted"``).
    room_palette: tuple[tuple[float, float, float], ...] = ()


def _finish_index(room: RoomProblem) -> dict[str, FinishOption]:
    out: dict[str, FinishOption] = {}
    for fs in room.finishes.values():
        for f in fs:
            out.setdefault(f.name, f)
    return out


def _find_instance(room: RoomProblem, slot: CategorySlot, inst_id: str) -> tuple[InstanceOption | None, str | None]:
    """(instance, category it belongs to) searching the slot first, then the whole room."""
    for i in slot.instances:
        if i.id == inst_id:
            return i, slot.category
    for s in room.categories:
        for i in s.instances:
            if i.id == inst_id:
                return i, s.category
    return None, None


def evaluate_room(room: RoomProblem, scene: RoomScene | None, form: Formulation) -> RoomParts:
    """Exact separable parts and all violations of one room's answer."""
    rid = room.room_id
    vio: list[Violation] = []

    def bad(code: str, msg: str) -> None:
        vio.append(Violation(rid, code, msg))

    placements: dict[str, Placement] = {}
    if scene is None:
        bad("missing_room", "the scene has no entry for this room; scored as empty")
    else:
        if room.list_id and scene.list_id and scene.list_id != room.list_id:
            bad("list_mismatch", f"scene list {scene.list_id!r} differs from the problem's list {room.list_id!r}")
        slot_names = {s.category for s in room.categories}
        for p in scene.placements:
            if p.category in placements:
                bad("duplicate_placement", f"category {p.category!r} has more than one placement; the first is scored")
                continue
            placements[p.category] = p
            if p.category not in slot_names:
                bad("unknown_category", f"placement of {p.category!r}, which is not in the room's list")
                if p.category in room.forbidden and p.theta >= 1:
                    bad("forbidden_present", f"forbidden category {p.category!r} is placed (theta = {p.theta})")

    finishes = _finish_index(room)
    area_sum = 0.0
    chosen: dict[str, tuple[int, InstanceOption | None, Mapping[str, str]]] = {}
    used: dict[str, Colour] = {}
    used_area: dict[str, float] = {}
    for slot in room.categories:
        c = slot.category
        found = placements.get(c)
        if found is None:
            if scene is not None:
                bad("missing_placement", f"slot {c!r} has no placement; scored as theta = 0")
            theta = 0
            if slot.theta_min > 0:
                bad("theta_bounds", f"{c!r}: theta = 0 (missing) is outside [{slot.theta_min}, {slot.theta_max}]")
            chosen[c] = (0, None, {})
            continue
        p = found
        theta = p.theta
        if not slot.theta_min <= theta <= slot.theta_max:
            bad("theta_bounds", f"{c!r}: theta = {theta} is outside [{slot.theta_min}, {slot.theta_max}]")
        if theta <= 0:
            if p.instance_id is not None or p.finishes:
                bad("instance_when_absent", f"{c!r}: theta = {theta} but an instance or finishes are given")
            chosen[c] = (0, None, {})
            continue
        if c in room.forbidden:
            bad("forbidden_present", f"forbidden category {c!r} is placed (theta = {theta})")
        if p.instance_id is None:
            bad("instance_missing", f"{c!r}: theta = {theta} but no instance is chosen")
            chosen[c] = (theta, None, {})
            continue
        inst, owner = _find_instance(room, slot, p.instance_id)
        if inst is None:
            bad("instance_not_candidate", f"{c!r}: instance {p.instance_id!r} is not among the slot's candidates")
        elif owner != c:
            bad("instance_wrong_category", f"{c!r}: instance {p.instance_id!r} is a candidate of {owner!r}")
        if inst is not None:
            if not rectangle_fits(room.polygon, inst.width, inst.depth):
                bad("footprint", f"{c!r}: instance {inst.id!r} ({inst.width} x {inst.depth} m) does not fit the room polygon")
            if inst.floor:
                area_sum += theta * inst.area
            for k in inst.classes:
                if k not in p.finishes:
                    bad("finish_missing", f"{c!r}: instance {inst.id!r} has a {k!r} part but no {k!r} finish")
            for k in p.finishes:
                if k not in inst.classes:
                    bad("finish_extra_class", f"{c!r}: finish for class {k!r}, which instance {inst.id!r} does not have")
        for k, fname in p.finishes.items():
            f = finishes.get(fname)
            in_class = any(x.name == fname for x in room.finishes.get(k, ()))
            if f is None and not in_class:
                bad("finish_unknown", f"{c!r}: finish {fname!r} (class {k!r}) is not available in the room")
                continue
            if not in_class:
                assert f is not None
                bad("finish_wrong_class", f"{c!r}: finish {fname!r} is of class {f.cls!r}, not {k!r}")
            src = next((x for x in room.finishes.get(k, ()) if x.name == fname), f)
            if src is not None and (inst is None or k in inst.classes):
                used[src.name] = src.colour
                surface = inst.class_surfaces().get(k, 0.0) if inst is not None else 0.0
                used_area[src.name] = used_area.get(src.name, 0.0) + theta * surface
        chosen[c] = (theta, inst, p.finishes)

    vio.extend(exclusive_violations(room, {c: t for c, (t, _, _) in chosen.items()}))
    for c in room.required:
        t = chosen.get(c, (placements[c].theta if c in placements else 0, None, {}))[0]
        if t < 1:
            bad("required_absent", f"required category {c!r} is absent")

    occupation = area_sum / room.area if room.area > 0 else 0.0
    if occupation > room.ceiling + 1e-12:
        bad("ceiling", f"occupation {occupation:.6g} exceeds the ceiling {room.ceiling:.6g}")
    sq = g1_square(room, occupation, form)

    pair_costs: dict[str, float] = {}
    g2 = 0.0
    for gp in room.group_pairs:
        ta, ia, fa = chosen.get(gp.cat_a, (0, None, {}))
        tb, ib, fb = chosen.get(gp.cat_b, (0, None, {}))
        cost = 0.0
        if ta >= 1 and tb >= 1 and ia is not None and ib is not None:
            for ka in ia.classes:
                for kb in ib.classes:
                    tab = gp.cost.get((ka, kb))
                    if tab is None or ka not in fa or kb not in fb:
                        continue
                    cost += tab.get((fa[ka], fb[kb]), 0.0)
        contribution = gp.weight * cost
        pair_costs[f"{gp.cat_a}|{gp.cat_b}"] = contribution
        g2 += contribution

    names = tuple(sorted(used))
    colours = [used[n] for n in names]
    areas = [used_area.get(n, 0.0) for n in names]
    d, coverage, pal = room_distances(room.target_palette, colours, areas, form)
    fidelity = palette_fidelity(room, colours, areas, form)
    hsv = tuple(c.hsv for c in colours)
    families = tuple(sorted((c, inst.family_id) for c, (t, inst, _) in chosen.items() if t >= 1 and inst is not None))
    return RoomParts(occupation, sq, g2, pair_costs, d, coverage, names, hsv, tuple(vio),
                     fidelity, tuple(areas), families, tuple(c.hsv for c in pal))


def coherence_strength(form: Formulation) -> float:
    """G4's nats per extra instance family: ``coherence.strength``, else the corpus-derived one."""
    if form.coherence.strength is not None:
        return form.coherence.strength
    from cpscene.coherence import family_strength

    return family_strength()


def g4_value(families: list[tuple[tuple[str, str], ...]], form: Formulation) -> float:
    """G4 = strength / n_r * sum over categories of (number of instance families the house uses
    for it - 1)^+ (0 unless the formulation is coherent)."""
    if not form.coherent:
        return 0.0
    used: dict[str, set[str]] = {}
    for fam in families:
        for c, f in fam:
            used.setdefault(c, set()).add(f)
    extra = sum(len(fs) - 1 for fs in used.values() if len(fs) > 1)
    return coherence_strength(form) * extra / max(len(families), 1)


def exclusive_violations(room: RoomProblem, theta: Mapping[str, int]) -> list[Violation]:
    """The list rule as a hard constraint: of every exclusive pair of the room (two size
    variants the corpus does not show in one room) at most one is placed."""
    return [
        Violation(room.room_id, "variant_conflict",
                  f"{a!r} and {b!r} are both placed (theta {theta[a]} and {theta[b]}); the room may hold one of them")
        for a, b in room.exclusive
        if theta.get(a, 0) >= 1 and theta.get(b, 0) >= 1
    ]


def combine(problem: Problem, parts: list[RoomParts], extra: tuple[Violation, ...] = ()) -> Evaluation:
    """An :class:`Evaluation` from the rooms' parts, in the order of ``problem.rooms``."""
    form = problem.formulation
    n = max(len(problem.rooms), 1)
    g1_shares = [p.squared_deviation / (2 * n) for p in parts]
    G1 = sum(g1_shares)
    G2 = sum(p.g2 for p in parts)
    G3, g3_shares = g3_combine([p.palette_distance for p in parts], form, [p.palette_fidelity for p in parts])
    w = form.weights
    terms = {
        "G1": G1,
        "G2": G2,
        "G3": G3,
        "mu1*G1": w.mu1 * G1,
        "mu2*G2": w.mu2 * G2,
        "mu3*G3": w.mu3 * G3,
    }
    if form.coherent:
        G4 = g4_value([p.families for p in parts], form)
        terms["G4"] = G4
        terms["mu4*G4"] = form.coherence.weight * G4
    g = terms["mu1*G1"] + terms["mu2*G2"] + terms["mu3*G3"] + terms.get("mu4*G4", 0.0)
    rooms: dict[str, RoomEvaluation] = {}
    violations: list[Violation] = list(extra)
    for i, (room, p) in enumerate(zip(problem.rooms, parts, strict=True)):
        rooms[room.room_id] = RoomEvaluation(
            room_id=room.room_id,
            occupation=p.occupation,
            deviation=p.occupation - room.delta,
            squared_deviation=p.squared_deviation,
            g1=g1_shares[i],
            g2=p.g2,
            pair_costs=p.pair_costs,
            palette_distance=p.palette_distance,
            target_distances=p.target_distances,
            g3=None if g3_shares is None else g3_shares[i],
            used_finishes=p.used_finishes,
            used_colours=p.used_colours,
            palette_fidelity=p.palette_fidelity,
            used_areas=p.used_areas,
            room_palette=p.room_palette,
        )
        violations.extend(p.violations)
    return Evaluation(
        g=g,
        terms=terms,
        rooms=rooms,
        violations=tuple(violations),
        feasible=not violations,
        formulation=form.name,
    )


def evaluate(problem: Problem, scene: Scene) -> Evaluation:
    """Exact G of ``scene`` for ``problem`` (weights and variants from ``problem.formulation``)
    with every violated hard constraint."""
    extra: list[Violation] = []
    by_id: dict[str, RoomScene] = {}
    known = {r.room_id for r in problem.rooms}
    for rs in scene.rooms:
        if rs.room_id not in known:
            extra.append(Violation(rs.room_id, "unknown_room", f"room {rs.room_id!r} is not in the problem"))
        elif rs.room_id in by_id:
            extra.append(Violation(rs.room_id, "duplicate_room", f"room {rs.room_id!r} appears twice; the first is scored"))
        else:
            by_id[rs.room_id] = rs
    parts = [evaluate_room(room, by_id.get(room.room_id), problem.formulation) for room in problem.rooms]
    extra.extend(layout_violations(problem, by_id))
    return combine(problem, parts, tuple(extra))


def layout_violations(problem: Problem, rooms: Mapping[str, RoomScene]) -> list[Violation]:
    """The exact geometry checks (``cpscene.layout.check``) of every room that has poses; each
    violation's code is ``layout_<code>``."""
    from cpscene.layout.check import check_room

    out: list[Violation] = []
    for room in problem.rooms:
        rs = rooms.get(room.room_id)
        if rs is not None and rs.poses:
            out.extend(Violation(v.room_id, f"layout_{v.code}", v.message) for v in check_room(room, rs))
    return out


__all__ = [
    "ROOM_PALETTE_SIZE",
    "VIOLATION_CODES",
    "Evaluation",
    "RoomEvaluation",
    "RoomParts",
    "Violation",
    "colour_distance",
    "colour_distance_bound",
    "coherence_strength",
    "combine",
    "evaluate",
    "evaluate_room",
    "exclusive_violations",
    "extracted_distance_bound",
    "extracted_distances",
    "g1_square",
    "layout_violations",
    "g3_combine",
    "g4_value",
    "max_colour_distance",
    "nearest_target_distance",
    "palette_distances",
    "palette_fidelity",
    "room_distances",
    "room_palette",
    "prime_colour_distances",
]
