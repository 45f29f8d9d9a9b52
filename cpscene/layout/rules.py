"""The arrangement rules: clearance zones, which categories stand against a wall, door and window
zones, and the spatial relations with their targets (docs/arrangement.md).

Local frame of an object (the :class:`~cpscene.scene.Pose` convention): origin at the centre of
its footprint, the catalog ``width`` along +x, the ``depth`` along y, the front (access side) at
``y = -depth / 2``, the back at ``y = +depth / 2``.

Two things are measured in the corpus (:func:`wall_stats`, :func:`relation_fits`, cached); the
clearance depths are cited figures (sources in the table's comments and in docs/arrangement.md).
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

#: free floor a person needs to pass (m): the reachability width and the depth of a door's
#: passage zone on the side its leaf does not swing to (ADA 2010 403.5.1: 36 in = 0.915 m clear
#: width for an accessible route; 0.6 m is the 24 in minimum of IRC R311.7.1-style walkways and
#: the body breadth of Panero & Zelnik's "Human Dimension", 1979, used here for a home).
PASSAGE_WIDTH = 0.6
#: a window is covered by furniture taller than its sill standing this close to it (m).
WINDOW_DEPTH = 0.5
#: wall art hangs with its centre this high (m) (the 57-60 in gallery convention).
ART_CENTRE_HEIGHT = 1.45
#: a back within this distance of the room boundary counts as "against the wall" (m), in the
#: corpus measurement and in the verifier (the layout grid snaps backs to within half a cell).
WALL_TOLERANCE = 0.15
#: a category stands against a wall when at least this share of its axis-aligned corpus
#: objects has its back within WALL_TOLERANCE of the room's extent.
AGAINST_WALL_SHARE = 0.55

SIDES = ("front", "back", "left", "right")


@dataclass(frozen=True)
class Clearance:
    """Free floor an object needs on one of ``sides`` (alternatives: one of them suffices),
    ``depth`` metres deep, along the whole side except ``trim`` metres at the back end (a bed's
    head, where its side tables stand). Objects of the ``exempt`` categories may stand in it
    (the chairs at a table)."""

    sides: tuple[str, ...]
    depth: float
    trim: float = 0.0
    exempt: frozenset[str] = frozenset()


_SEATS = frozenset({"chair", "stool", "armchair"})

#: category -> its clearance requirements (every requirement must hold, each by one alternative).
#: Depths: Panero & Zelnik (1979) for beds (0.6 m beside a bed), sofas and armchairs (0.40 m knee
#: space to a coffee table), dining and desk chairs (0.6 m pull-out space at a table, 0.3 m
#: behind a pulled-in chair); NKBA Kitchen Planning Guideline 6 (30 in = 0.76 m clear floor in
#: front of an appliance) for fridges; IPC 405.3.1 (21 in = 0.53 m in front of a water closet)
#: for toilets; 0.6 m to open a dresser's drawers or a wardrobe, 0.5 m in front of shelves.
CLEARANCES: Mapping[str, tuple[Clearance, ...]] = {
    "bed": (Clearance(("left", "right"), 0.6, trim=0.5),),
    "sofa": (Clearance(("front",), 0.40),),
    "armchair": (Clearance(("front",), 0.40),),
    "chair": (Clearance(("back",), 0.30),),
    "desk": (Clearance(("front",), 0.60, exempt=_SEATS),),
    "dining_table": (Clearance(("front", "back", "left", "right"), 0.60, exempt=_SEATS),),
    "fridge": (Clearance(("front",), 0.76),),
    "dresser": (Clearance(("front",), 0.60),),
    "shelving_unit": (Clearance(("front",), 0.50),),
    "toilet": (Clearance(("front",), 0.53),),
    "tv_stand": (Clearance(("front",), 0.30),),
    "laundry_hamper": (Clearance(("front",), 0.30),),
    # fixtures (cpscene.layout.fixtures): NKBA Kitchen Planning Guideline 6 (30 in = 0.76 m clear
    # floor in front of a sink or appliance) for a counter run, kitchen or vanity; NKBA Bathroom
    # Planning Guidelines (30 in = 0.76 m clear floor in front of a shower or along a bathtub)
    "counter": (Clearance(("front",), 0.76),),
    "shower": (Clearance(("front",), 0.76),),
    "bathtub": (Clearance(("front",), 0.76),),
}

#: a double bed (at least this wide, m) needs free floor on both long sides.
DOUBLE_BED_WIDTH = 1.2


def clearances(category: str, width: float) -> tuple[Clearance, ...]:
    """The clearance requirements of an object of ``category`` (coarse) and catalog width."""
    rules = CLEARANCES.get(category, ())
    if category == "bed" and width >= DOUBLE_BED_WIDTH:
        (c,) = rules
        return (Clearance(("left",), c.depth, c.trim, c.exempt), Clearance(("right",), c.depth, c.trim, c.exempt))
    return rules


def side_rect(side: str, width: float, depth: float, clear: float, trim: float = 0.0) -> tuple[float, float, float, float]:
    """The local rectangle (x0, y0, x1, y1) ``clear`` metres deep beside ``side`` of a
    ``width x depth`` footprint, shortened by ``trim`` at the back end for the left/right sides."""
    hw, hd = width / 2.0, depth / 2.0
    if side == "front":
        return (-hw, -hd - clear, hw, -hd)
    if side == "back":
        return (-hw, hd, hw, hd + clear)
    y1 = max(-hd, hd - trim)
    if side == "left":
        return (-hw - clear, -hd, -hw, y1)
    if side == "right":
        return (hw, -hd, hw + clear, y1)
    raise ValueError(f"unknown side {side!r}")


def rotate_rect(rect: tuple[float, float, float, float], rotation: int) -> tuple[float, float, float, float]:
    """A local rectangle turned ``rotation`` degrees counter-clockwise about the origin."""
    x0, y0, x1, y1 = rect
    corners = [(x0, y0), (x1, y1)]
    r = rotation % 360
    if r == 0:
        pts = corners
    elif r == 90:
        pts = [(-y, x) for x, y in corners]
    elif r == 180:
        pts = [(-x, -y) for x, y in corners]
    elif r == 270:
        pts = [(y, -x) for x, y in corners]
    else:
        raise ValueError(f"rotation must be a multiple of 90, got {rotation}")
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return (min(xs), min(ys), max(xs), max(ys))


def direction(rotation: int, side: str = "front") -> tuple[int, int]:
    """The outward unit vector of ``side`` of an object at ``rotation`` (front at 0 is -y)."""
    local = {"front": (0, -1), "back": (0, 1), "left": (-1, 0), "right": (1, 0)}[side]
    r = (rotation // 90) % 4
    x, y = local
    for _ in range(r):
        x, y = -y, x
    return x, y


def extent(width: float, depth: float, rotation: int) -> tuple[float, float]:
    """(x extent, y extent) of a footprint on the plan at ``rotation``."""
    return (width, depth) if rotation % 180 == 0 else (depth, width)


# ------------------------------------------------------------------ corpus measurements
@dataclass(frozen=True)
class WallStat:
    category: str
    #: axis-aligned floor objects of the category in the iTHOR rooms.
    n: int
    #: median distance of the back from the room's extent (m).
    median: float
    #: share of objects whose back is within WALL_TOLERANCE of it.
    share: float
    #: which AI2-THOR local axis is the object's front at yaw 0: +1 for +z, -1 for -z.
    thor_front: int


def _object_box(o: object) -> tuple[float, float, float, float]:
    w, d = o.footprint  # type: ignore[attr-defined]
    a = math.radians(o.yaw)  # type: ignore[attr-defined]
    ex = abs(w * math.cos(a)) + abs(d * math.sin(a))
    ey = abs(w * math.sin(a)) + abs(d * math.cos(a))
    x, y = o.position  # type: ignore[attr-defined]
    return (x - ex / 2, y - ey / 2, x + ex / 2, y + ey / 2)


@lru_cache(maxsize=1)
def wall_stats() -> dict[str, WallStat]:
    """Per category, how far the back of its objects stands from the room boundary in the iTHOR
    rooms of the corpus. The corpus keeps no room polygons, so the boundary is the extent of the
    room's floor objects (the box the corpus's room area is measured on); objects turned off the
    axes by more than 5 degrees are skipped. AI2-THOR assets do not share one front axis, so each
    category's front is the axis (+z or -z at yaw 0) under which its backs stand closer to the
    boundary (reported as ``thor_front``)."""
    from cpscene.corpus import load_corpus

    dist: dict[int, dict[str, list[float]]] = {1: defaultdict(list), -1: defaultdict(list)}
    for doc in load_corpus():
        if doc.source != "ithor":
            continue
        floor = [o for o in doc.objects if o.floor]
        if not floor:
            continue
        boxes = [_object_box(o) for o in floor]
        X0, Y0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
        X1, Y1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
        for o in floor:
            if abs(o.yaw - 90 * round(o.yaw / 90)) > 5:
                continue
            half = o.footprint[1] / 2
            a = math.radians(o.yaw)
            for s in (1, -1):
                bx, bz = -s * math.sin(a), -s * math.cos(a)
                if abs(bx) > 0.5:
                    gap = X1 - (o.position[0] + half) if bx > 0 else (o.position[0] - half) - X0
                else:
                    gap = Y1 - (o.position[1] + half) if bz > 0 else (o.position[1] - half) - Y0
                dist[s][o.category].append(gap)
    out = {}
    for cat in sorted(set(dist[1]) | set(dist[-1])):
        best = min((1, -1), key=lambda s: (statistics.median(dist[s][cat]), s))
        v = dist[best][cat]
        out[cat] = WallStat(cat, len(v), round(statistics.median(v), 3),
                            round(sum(x <= WALL_TOLERANCE for x in v) / len(v), 3), best)
    return out


#: fixtures that stand with their back against a wall: the corpus's counters (89 % of the kitchen
#: and 90 % of the bathroom counters within WALL_TOLERANCE of the room's extent, ``thor.json``
#: ``fixtures.corpus``), the bathtubs (86 %) and the shower stall, built against walls (60 % of the
#: shower heads within it).
FIXTURES_AGAINST_WALL = frozenset({"counter", "shower", "bathtub"})


def against_wall(category: str) -> bool:
    """Whether ``category`` stands with its back against a wall (measured: :func:`wall_stats`;
    fixtures: :data:`FIXTURES_AGAINST_WALL`)."""
    if category in FIXTURES_AGAINST_WALL:
        return True
    st = wall_stats().get(category)
    return st is not None and st.n >= 5 and st.share >= AGAINST_WALL_SHARE


# ------------------------------------------------------------------ relations
@dataclass(frozen=True)
class Relation:
    """A soft spatial relation of every copy of ``subject`` to one copy of ``target``.

    ``kind``: ``"at"`` (the subject's front faces the target, their footprints at most ``gap``
    apart: chairs at a table), ``"beside_head"`` (beside the target, its back in line with the
    target's back: side tables at a bed's head), ``"in_front"`` (on the target's front axis,
    ``gap`` in front of it: the coffee table before the sofa), ``"facing"`` (each front faces the
    other: the TV stand and the sofa). The cost is in metres (``docs/arrangement.md``)."""

    subject: str
    target: str
    kind: str
    gap: float
    weight: float = 1.0


#: (subject, target, kind): the CSR tests' structured groups and ProcTHOR's asset groups
#: (DiningTable + chairs, Desk + Chair, TVStand + TV + Sofa, Bed + side tables). ProcTHOR's ArmChair +
#: FloorLamp group is left out: the corpus lamps stand a median 2.4 m from the nearest armchair.
RELATION_KINDS: tuple[tuple[str, str, str], ...] = (
    ("chair", "dining_table", "at"),
    ("chair", "desk", "at"),
    ("stool", "dining_table", "at"),
    ("side_table", "bed", "beside_head"),
    ("coffee_table", "sofa", "in_front"),
    ("tv_stand", "sofa", "facing"),
)


def _gap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> float:
    dx = max(0.0, a[0] - b[2], b[0] - a[2])
    dy = max(0.0, a[1] - b[3], b[1] - a[3])
    return math.hypot(dx, dy)


@lru_cache(maxsize=1)
def relation_fits() -> dict[tuple[str, str], tuple[int, float, float]]:
    """Per (subject, target) of :data:`RELATION_KINDS`: the number of subject objects in iTHOR
    rooms that hold the target, and the median and 75th percentile of the footprint gap (m) of
    each to its nearest target."""
    from cpscene.corpus import load_corpus

    gaps: dict[tuple[str, str], list[float]] = defaultdict(list)
    for doc in load_corpus():
        if doc.source != "ithor":
            continue
        for subj, tgt, _ in RELATION_KINDS:
            ts = [_object_box(o) for o in doc.objects if o.category == tgt]
            if not ts:
                continue
            for o in doc.objects:
                if o.category == subj:
                    b = _object_box(o)
                    gaps[(subj, tgt)].append(min(_gap(b, t) for t in ts))
    out = {}
    for key, v in gaps.items():
        v = sorted(v)
        out[key] = (len(v), round(statistics.median(v), 3), round(v[min(len(v) - 1, int(0.75 * len(v)))], 3))
    return out


@lru_cache(maxsize=1)
def relations() -> tuple[Relation, ...]:
    """The relations with their learned gaps: the corpus median (a pair the corpus never shows
    keeps gap 0)."""
    fits = relation_fits()
    return tuple(Relation(s, t, k, fits.get((s, t), (0, 0.0, 0.0))[1]) for s, t, k in RELATION_KINDS)


__all__ = [
    "AGAINST_WALL_SHARE",
    "ART_CENTRE_HEIGHT",
    "CLEARANCES",
    "FIXTURES_AGAINST_WALL",
    "PASSAGE_WIDTH",
    "RELATION_KINDS",
    "SIDES",
    "WALL_TOLERANCE",
    "WINDOW_DEPTH",
    "Clearance",
    "Relation",
    "WallStat",
    "against_wall",
    "clearances",
    "direction",
    "extent",
    "relation_fits",
    "relations",
    "rotate_rect",
    "side_rect",
    "wall_stats",
]
