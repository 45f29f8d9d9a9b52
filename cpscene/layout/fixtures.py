"""The built-in fixtures of a room (counters, sinks, showers), placed by the layout stage like
furniture (docs/arrangement.md, "Fixtures").

Fixtures are not recommended: the instance stage never chooses them (they are context tokens of the
corpus, ``cpscene.vocab.FIXTURES``) and they are not part of occupation (G1): the corpus's occupation
target ``delta`` counts furniture, fridges and toilets only (``thor.json`` ``fixtures.occupation``
gives both measures). A room gets its fixtures deterministically from its room type and its
geometry, before the arrangement, from the packaged measurements and assets (``thor.json``
``fixtures``, built by ``cpscene.data.derive_fixtures``):

- a **kitchen**: a counter run along a wall (the longest straight ``Countertop_I_*`` asset no longer
  than the corpus kitchens' median counter and than the room's longest wall, and long enough for the
  sink) with the sink in it (29 of the 30 corpus kitchen sinks stand in a counter run; every one is
  part of the room's mesh, without an asset, and the 30 ``Sink`` assets all come from the
  bathrooms: a reserved ``zone:sink`` of the corpus kitchen sinks' median size);
- a **bathroom**: a vanity counter (the longest straight counter no longer than half the longest
  wall and than the corpus bathrooms' median counter) with a basin ``Sink`` asset in it (35 of the
  44 corpus bathroom sinks stand in a counter run, 6 on the floor), and a shower: a reserved
  ``zone:shower`` stall as wide and deep as the corpus's median shower door, against a wall, its
  ``ShowerHead`` asset on the back wall in the AI2-THOR export; a bathroom at least as large as the
  smallest corpus bathroom with a bathtub (:func:`bathtub_min_area`) gets a ``zone:bathtub`` of the
  corpus's smallest bathtub instead, with the shower over it (its ``ShowerHead`` on the tub's back
  wall): no bathtub asset exists.

A room whose fixtures are proven not to fit steps down :func:`fixture_ladder` (the shortest counter
that holds the sink; the shortest vanity and a stall instead of a tub; a half bath without a shower);
``RoomScene.fixture_step`` records the step and :func:`fixtures_for` takes it.

The counters and the shower zone are floor items of the layout model (against a wall, a clearance in
front, kept off doors and windows, reachable); the sink stands on its counter (``support``
``counter#0``). Each fixture is an :class:`~cpscene.catalog.Instance` (:func:`fixture_instance`)
so the verifier and the exports read its size like any catalog instance; an ``instance_id``
starting with ``zone:`` names a reserved zone without an asset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from cpscene.catalog import Catalog, Instance
from cpscene.problem import RoomProblem

#: the instance id prefix of a reserved fixture zone (no asset in the wheel's database).
ZONE_PREFIX = "zone:"
#: a sink zone (no asset) is this high: the basin below the counter top (m).
SINK_ZONE_HEIGHT = 0.2
#: a basin keeps this margin (m) to the counter's ends and front.
BASIN_MARGIN = 0.02
#: the THOR object type of each fixture asset kind.
THOR_TYPES = {"counter": "CounterTop", "sink": "Sink", "shower_head": "ShowerHead"}


@dataclass(frozen=True)
class Fixture:
    """One fixture of a room: ``name`` (a ``FIXTURES`` token), its copy, its instance id (a wheel
    asset id, or ``zone:<name>``), its size and what it stands on (``floor`` or ``counter#0``)."""

    name: str
    copy: int
    instance_id: str
    width: float
    depth: float
    height: float
    support: str = "floor"

    @property
    def key(self) -> str:
        return f"{self.name}#{self.copy}"

    @property
    def zone(self) -> bool:
        return self.instance_id.startswith(ZONE_PREFIX)


@lru_cache(maxsize=1)
def fixture_data() -> dict[str, Any]:
    """``thor.json`` ``fixtures`` (see :mod:`cpscene.data.derive_fixtures`)."""
    from cpscene.data import load_json

    data: dict[str, Any] = load_json("thor.json")["fixtures"]
    return data


def _measure(room_type: str, name: str, key: str) -> float:
    return float(fixture_data()["corpus"][room_type]["fixtures"][name][key])


def longest_wall(polygon: Sequence[tuple[float, float]]) -> float:
    """The longest axis-parallel edge of the polygon (m); 0 without one."""
    n = len(polygon)
    best = 0.0
    for i in range(n):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % n]
        if abs(x0 - x1) < 1e-9 or abs(y0 - y1) < 1e-9:
            best = max(best, math.hypot(x1 - x0, y1 - y0))
    return best


def _counter(limit: float, least: float = 0.0) -> dict[str, Any]:
    """The longest straight counter asset no longer than ``limit`` and at least ``least`` long (the
    shortest at least ``least`` long otherwise)."""
    runs = [a for a in fixture_data()["assets"]["counter"] if a["width"] >= least - 1e-9]
    fit = [a for a in runs if a["width"] <= limit + 1e-9]
    return max(fit, key=lambda a: (a["width"], a["assetId"])) if fit else min(runs, key=lambda a: (a["width"], a["assetId"]))


def _basin(counter: dict[str, Any], target: float) -> dict[str, Any] | None:
    """The basin sink that fits in ``counter`` whose width is nearest ``target``."""
    fit = [s for s in fixture_data()["assets"]["sink"] if s["basin"]
           and s["width"] <= counter["width"] - 2 * BASIN_MARGIN and s["depth"] <= counter["depth"] - BASIN_MARGIN]
    return min(fit, key=lambda s: (abs(s["width"] - target), s["assetId"])) if fit else None


def room_type(room: RoomProblem) -> str | None:
    """The fixture room type of ``room``: ``kitchen`` or ``bathroom`` (its first such label)."""
    return next((lab for lab in room.labels if lab in ("kitchen", "bathroom")), None)


def bathtub_min_area() -> float:
    """The area (m2) of the smallest corpus bathroom with a bathtub: a bathroom at least this large
    gets a bathtub (70 % of the corpus bathrooms at least that large have one), a smaller one a
    shower stall."""
    return float(fixture_data()["corpus"]["bathroom"]["bathtub_min_area"])


def fixtures_for(room: RoomProblem, step: int = 0) -> tuple[Fixture, ...]:
    """The fixtures of ``room`` at fixture ``step`` (see the module docstring and
    :func:`fixture_ladder`; a step past the last is the last); () for other room types."""
    ladder = fixture_ladder(room)
    return ladder[min(max(step, 0), len(ladder) - 1)]


def fixture_ladder(room: RoomProblem) -> tuple[tuple[Fixture, ...], ...]:
    """The room's fixture sets, from the full one (step 0) to the smallest, each a strict
    reduction of the one before (duplicates dropped). The layout stage steps down only when the
    room's fixtures alone are proven not to fit, or when no placeable answer is left under the
    cuts proven with the larger set (docs/arrangement.md, "Fixture steps"). A kitchen: the rule's
    counter run, then the shortest counter that still holds the sink. A bathroom: the rule's
    vanity and shower (or bathtub), then the shortest counter with its basin and a shower stall
    (never a tub), then that vanity alone (a half bath: a basin and the room's toilet, no shower)."""
    kind = room_type(room)
    wall = longest_wall(room.polygon)
    tub = kind == "bathroom" and room.area >= bathtub_min_area()
    out: list[tuple[Fixture, ...]] = []
    for step in range(FIXTURE_STEPS.get(kind or "", 1)):
        f = _fixtures(kind, wall, tub, step)
        if not out or f != out[-1]:
            out.append(f)
    return tuple(out)


#: the number of fixture steps of each room type (:func:`fixture_ladder`).
FIXTURE_STEPS = {"kitchen": 2, "bathroom": 3}


@lru_cache(maxsize=256)
def _fixtures(kind: str | None, wall: float, tub: bool = False, step: int = 0) -> tuple[Fixture, ...]:
    if kind is None:
        return ()
    if kind == "kitchen":
        sw, sd = _measure(kind, "sink", "length"), _measure(kind, "sink", "depth")
        # step 1: the shortest counter run that holds the sink
        c = _counter(min(_measure(kind, "counter", "length"), wall) if step == 0 else 0.0, sw + 2 * BASIN_MARGIN)
        sink = Fixture("sink", 0, f"{ZONE_PREFIX}sink", sw, min(sd, c["depth"] - BASIN_MARGIN), SINK_ZONE_HEIGHT,
                       "counter#0")
        return (Fixture("counter", 0, c["assetId"], c["width"], c["depth"], c["height"]), sink)
    # steps 1 and 2: the shortest counter (the smallest vanity)
    c = _counter(min(_measure(kind, "counter", "length"), wall / 2) if step == 0 else 0.0)
    out = [Fixture("counter", 0, c["assetId"], c["width"], c["depth"], c["height"])]
    b = _basin(c, _measure(kind, "sink", "length"))
    if b is not None:
        out.append(Fixture("sink", 0, b["assetId"], b["width"], b["depth"], b["height"], "counter#0"))
    if step >= 2:  # a half bath: no shower
        return tuple(out)
    if tub and step == 0:  # the corpus's smallest bathtub, as tall as its median one; the shower is over it
        length, depth = fixture_data()["corpus"][kind]["fixtures"]["bathtub"]["smallest"]
        out.append(Fixture("bathtub", 0, f"{ZONE_PREFIX}bathtub", length, depth, _measure(kind, "bathtub", "top")))
    else:
        side = _measure(kind, "shower_door", "length")
        out.append(Fixture("shower", 0, f"{ZONE_PREFIX}shower", side, side, _measure(kind, "shower_head", "top")))
    return tuple(out)


def floor_fixtures(room: RoomProblem, step: int = 0) -> tuple[Fixture, ...]:
    """The fixtures of ``room`` that stand on the floor (the layout model's items)."""
    return tuple(f for f in fixtures_for(room, step) if f.support == "floor")


def fixture_names(room: RoomProblem, step: int = 0) -> str:
    """The room's fixtures for a message: ``counter Countertop_I_6x2, sink zone:sink``."""
    return ", ".join(f"{f.name} {f.instance_id}" for f in fixtures_for(room, step)) or "none"


def expected(room: RoomProblem, step: int = 0) -> dict[tuple[str, int], str]:
    """(name, copy) -> instance id of every fixture of ``room`` at fixture ``step`` (what the
    verifier expects posed; ``RoomScene.fixture_step``)."""
    return {(f.name, f.copy): f.instance_id for f in fixtures_for(room, step)}


@lru_cache(maxsize=512)
def fixture_instance(instance_id: str) -> Instance | None:
    """The fixture ``instance_id`` (an asset of ``thor.json`` ``fixtures.assets`` or a zone that
    some room type gets) as a catalog instance without part slots; None when it is no fixture."""
    assets = fixture_data()["assets"]
    for kind, lst in assets.items():
        for a in lst:
            if a["assetId"] == instance_id:
                cat = "shower" if kind == "shower_head" else kind
                return Instance(instance_id, cat, cat, a["width"], a["depth"], a["height"], kind == "counter", (),
                                THOR_TYPES.get(kind, ""))
    if instance_id.startswith(ZONE_PREFIX):
        for kind, tub in (("kitchen", False), ("bathroom", False), ("bathroom", True)):
            for wall in (10.0,):
                for f in _fixtures(kind, wall, tub):
                    if f.instance_id == instance_id:
                        return Instance(instance_id, f.name, f.name, f.width, f.depth, f.height, f.support == "floor", ())
    return None


#: the THOR material whose finish colours a fixture in the plan and the GLB: the top of every
#: ``CounterTop`` asset is ``Wall:marbleBase2``; the sinks and the zones have no materials.
FIXTURE_MATERIALS: dict[str, str] = {"counter": "marbleBase2"}


def fixture_finish(name: str) -> Any:
    """The :class:`~cpscene.finishes.Finish` that colours fixture ``name`` (None without one)."""
    from cpscene.finishes import load_finishes

    fin = load_finishes()
    m = fin.material_map.get(FIXTURE_MATERIALS.get(name, ""))
    return fin.get(m.finish) if m is not None else None


def with_fixture_assets(catalog: Catalog) -> Catalog:
    """``catalog`` plus every fixture asset (counters, sinks, shower heads) as an instance, for the
    exports that look assets up by id (the AI2-THOR house); zones are not assets."""
    have = {i.id for i in catalog}
    extra = []
    for lst in fixture_data()["assets"].values():
        for a in lst:
            inst = fixture_instance(a["assetId"])
            if inst is not None and inst.id not in have:
                extra.append(inst)
    return Catalog(catalog.instances + tuple(extra))


def shower_head() -> dict[str, Any]:
    """The ``ShowerHead`` asset the AI2-THOR export mounts on a shower zone's back wall (the first,
    ``Shower_Head_1``)."""
    heads = fixture_data()["assets"]["shower_head"]
    return dict(heads[0])


__all__ = ["FIXTURE_MATERIALS", "SINK_ZONE_HEIGHT", "bathtub_min_area", "fixture_finish", "ZONE_PREFIX", "Fixture", "expected", "fixture_data", "fixture_instance",
           "fixture_ladder", "fixture_names", "fixtures_for", "FIXTURE_STEPS", "floor_fixtures", "longest_wall", "room_type", "shower_head", "with_fixture_assets"]
