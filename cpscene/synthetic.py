"""Deterministic small synthetic instance-selection problems for tests and baselines.

``random_problem(seed, ...)`` builds a :class:`~cpscene.problem.Problem` with rectangular
rooms (areas 6-30 m2), realistic footprints, random HSV target palettes of five colours,
``n_finishes`` finishes per material class with random colours, theta bounds drawn from
``[0, 1]``, ``[0, 2]`` and ``[1, 2]``, and (``with_groups``) one group pair per room with a
random non-negative cost table per class pair whose minimum is 0.

Feasible by construction: every instance fits its rectangular room, and the answer that puts
every slot at ``theta_min`` with its smallest instance is under the occupation ceiling (slots
whose ``theta_min`` would break that are relaxed to ``theta_min = 0``).

Search-space size (what ``cpscene.baselines.exhaustive`` enumerates). For slot ``c`` with
bounds ``[lo, hi]`` and instances ``j`` with class sets ``K_j``::

    n_c = [lo == 0] + (hi - max(lo, 1) + 1) * sum_j prod_{k in K_j} n_finishes

A room has ``prod_c n_c`` answers and the problem ``prod_rooms prod_c n_c``. Each instance
has one class (probability 0.6) or two, so with the defaults (3 categories, 3 instances,
3 finishes) ``n_c`` is at most ``1 + 2 * 3 * 9 = 55``; tests that enumerate the full product
use 2 categories, 2 instances and 2 finishes. :func:`search_space_size` computes it.
"""

from __future__ import annotations

import colorsys
import math
import random

from cpscene.formulation import Formulation
from cpscene.problem import (
    CategorySlot,
    Colour,
    FinishOption,
    GroupPair,
    InstanceOption,
    Problem,
    RoomProblem,
)
from cpscene.vocab import CATEGORIES, MATERIAL_CLASSES, NON_FLOOR_CATEGORIES, ROOM_TYPES

#: nominal (width, depth, height) in metres of each category; instances vary it by +-25 %.
FOOTPRINTS: dict[str, tuple[float, float, float]] = {
    "bed": (1.4, 2.0, 0.6),
    "side_table": (0.45, 0.4, 0.55),
    "dresser": (1.0, 0.5, 0.9),
    "desk": (1.2, 0.6, 0.75),
    "chair": (0.5, 0.5, 0.9),
    "armchair": (0.8, 0.8, 0.9),
    "sofa": (1.9, 0.9, 0.85),
    "coffee_table": (1.0, 0.6, 0.45),
    "tv_stand": (1.4, 0.45, 0.55),
    "dining_table": (1.4, 0.9, 0.75),
    "floor_lamp": (0.35, 0.35, 1.6),
    "shelving_unit": (0.9, 0.4, 1.8),
    "stool": (0.4, 0.4, 0.65),
    "ottoman": (0.6, 0.6, 0.45),
    "fridge": (0.7, 0.7, 1.8),
    "toilet": (0.4, 0.7, 0.8),
    "laundry_hamper": (0.45, 0.35, 0.6),
    "house_plant": (0.4, 0.4, 1.0),
    "television": (1.2, 0.1, 0.7),
    "wall_art": (0.8, 0.05, 0.6),
}

THETA_BOUNDS: tuple[tuple[int, int], ...] = ((0, 1), (0, 2), (1, 2))
TONES: tuple[str, ...] = ("light", "medium", "dark")


def hsv_colour(h: float, s: float, v: float, weight: float = 1.0) -> Colour:
    """A :class:`Colour` from HSV in [0, 1], with its sRGB and CIELAB (D65) values."""
    r, g, b = colorsys.hsv_to_rgb(h, s, v)
    return Colour((r, g, b), (h, s, v), _srgb_to_lab(r, g, b), weight)


def _srgb_to_lab(r: float, g: float, b: float) -> tuple[float, float, float]:
    def lin(c: float) -> float:
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    rl, gl, bl = lin(r), lin(g), lin(b)
    x = (0.4124564 * rl + 0.3575761 * gl + 0.1804375 * bl) / 0.95047
    y = 0.2126729 * rl + 0.7151522 * gl + 0.0721750 * bl
    z = (0.0193339 * rl + 0.1191920 * gl + 0.9503041 * bl) / 1.08883

    def f(t: float) -> float:
        return t ** (1.0 / 3.0) if t > (6.0 / 29.0) ** 3 else t / (3 * (6.0 / 29.0) ** 2) + 4.0 / 29.0

    fx, fy, fz = f(x), f(y), f(z)
    return (116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz))


def _random_colour(rng: random.Random, weight: float = 1.0) -> Colour:
    return hsv_colour(round(rng.random(), 4), round(rng.random(), 4), round(rng.random(), 4), weight)


def random_problem(
    seed: int,
    n_rooms: int = 2,
    n_categories: int = 3,
    n_instances: int = 3,
    n_finishes: int = 3,
    n_classes: int = 2,
    formulation: Formulation | None = None,
    with_groups: bool = True,
) -> Problem:
    """A deterministic small :class:`Problem` (same arguments, same problem)."""
    if n_rooms < 1 or n_categories < 1 or n_instances < 1 or n_finishes < 1:
        raise ValueError("n_rooms, n_categories, n_instances and n_finishes must be >= 1")
    if not 1 <= n_classes <= len(MATERIAL_CLASSES):
        raise ValueError(f"n_classes must be in [1, {len(MATERIAL_CLASSES)}]")
    if n_categories > len(CATEGORIES):
        raise ValueError(f"n_categories must be <= {len(CATEGORIES)}")
    form = formulation if formulation is not None else Formulation()
    rng = random.Random(seed)
    classes = tuple(sorted(rng.sample(MATERIAL_CLASSES, n_classes)))
    rooms: list[RoomProblem] = []
    for r in range(n_rooms):
        area = round(rng.uniform(6.0, 30.0), 2)
        aspect = rng.uniform(1.0, 1.5)
        width = round(math.sqrt(area * aspect), 3)
        depth = round(area / width, 3)
        area = width * depth
        polygon = ((0.0, 0.0), (width, 0.0), (width, depth), (0.0, depth))
        short = min(width, depth)
        cats = rng.sample(CATEGORIES, n_categories)
        ceiling = form.g1.ceiling
        slots: list[CategorySlot] = []
        for c in cats:
            w0, d0, h0 = FOOTPRINTS[c]
            insts = []
            for j in range(n_instances):
                f = rng.uniform(0.75, 1.25)
                w = round(min(w0 * f, short * 0.95), 3)
                d = round(min(d0 * rng.uniform(0.8, 1.2) * f, short * 0.95), 3)
                k = 1 if rng.random() < 0.6 or n_classes == 1 else 2
                insts.append(
                    InstanceOption(
                        id=f"{c}_{r}_{j}",
                        width=w,
                        depth=d,
                        height=round(h0 * f, 3),
                        floor=c not in NON_FLOOR_CATEGORIES,
                        classes=tuple(sorted(rng.sample(classes, k))),
                    )
                )
            lo, hi = THETA_BOUNDS[rng.randrange(len(THETA_BOUNDS))]
            slots.append(CategorySlot(c, lo, hi, tuple(insts)))
        # feasible by construction: theta_min with the smallest instance is under the ceiling
        used = 0.0
        fixed: list[CategorySlot] = []
        for s in slots:
            smallest = min(i.area for i in s.instances if i.floor) if s.instances[0].floor else 0.0
            need = s.theta_min * smallest
            if used + need > ceiling * area:
                s = CategorySlot(s.category, 0, s.theta_max, s.instances)
                need = 0.0
            used += need
            fixed.append(s)
        finishes = {
            k: tuple(FinishOption(f"{k}_{j}", k, rng.choice(TONES), _random_colour(rng)) for j in range(n_finishes))
            for k in classes
        }
        raw = [rng.random() + 0.2 for _ in range(5)]
        palette = tuple(_random_colour(rng, round(x / sum(raw), 6)) for x in raw)
        pairs: list[GroupPair] = []
        if with_groups and len(fixed) >= 2:
            a, b = fixed[0], fixed[1]
            cost: dict[tuple[str, str], dict[tuple[str, str], float]] = {}
            ka_all = sorted({k for i in a.instances for k in i.classes})
            kb_all = sorted({k for i in b.instances for k in i.classes})
            for ka in ka_all:
                for kb in kb_all:
                    tab = {
                        (fa.name, fb.name): rng.uniform(0.0, 2.0) for fa in finishes[ka] for fb in finishes[kb]
                    }
                    low = min(tab.values())
                    cost[(ka, kb)] = {key: round(v - low, 6) for key, v in tab.items()}
            pairs.append(GroupPair(a.category, b.category, 1.0, cost))
        delta = round(rng.uniform(0.1, 0.4), 4)
        rooms.append(
            RoomProblem(
                room_id=f"room{r}",
                labels=(rng.choice(ROOM_TYPES),),
                polygon=polygon,
                area=area,
                delta=delta,
                sigma=round(rng.uniform(0.05, 0.15), 4),
                ceiling=ceiling,
                categories=tuple(fixed),
                finishes=finishes,
                target_palette=palette,
                group_pairs=tuple(pairs),
                list_id=f"list{r}",
                required=tuple(s.category for s in fixed if s.theta_min >= 1),
                forbidden=(),
            )
        )
    return Problem(name=f"synthetic-{seed}", rooms=tuple(rooms), formulation=form)


def slot_options(room: RoomProblem, slot: CategorySlot) -> int:
    """The number of answers of one slot (see the module docstring)."""
    n = 1 if slot.theta_min == 0 else 0
    counts = slot.theta_max - max(slot.theta_min, 1) + 1
    if counts <= 0:
        return n
    per = 0
    for inst in slot.instances:
        p = 1
        for k in inst.classes:
            p *= len(room.finishes.get(k, ()))
        per += p
    return n + counts * per


def search_space_size(problem: Problem) -> int:
    """The number of answers of the whole problem (product over rooms and slots)."""
    total = 1
    for room in problem.rooms:
        for s in room.categories:
            total *= slot_options(room, s)
    return total


__all__ = ["FOOTPRINTS", "hsv_colour", "random_problem", "search_space_size", "slot_options"]
