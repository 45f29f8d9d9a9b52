"""Plane geometry of rooms: polygon area and whether a footprint fits inside a room.

:func:`rectangle_fits` is exact (up to ``tol``) for simple, possibly non-convex polygons.
For one orientation the set of feasible centres of a ``w x d`` axis-aligned rectangle ``R``
inside the polygon ``P`` is the erosion ``P - R``. A centre ``x`` is feasible iff ``x`` lies in
``P`` and ``x + R`` meets no boundary point of ``P`` (a connected set that contains a point
of ``P`` and avoids the boundary stays inside). So::

    P - R = P minus (boundary(P) + R),   boundary(P) + R = union_e hull(e + R),

where ``e`` runs over the edges and ``hull(e + R)`` is the convex hull of the eight points
"edge end + rectangle corner" (the Minkowski sum of a segment and a convex set). To accept
exact fits (a 3 x 4 table in a 3 x 4 room) the rectangle is shrunk by ``tol`` on each side
before the test. Orientations tried: 0 and 90 degrees, and every edge direction of the
polygon (with its 90-degree turn), which is where a maximal rectangle touches a wall.

Rectilinear rooms (every edge axis-parallel: all rooms of the suite and of the buildings) have
only the 0 and 90 degree orientations and a closed form without shapely (hand-written because
it is about a hundred times faster than the erosion, which dominated preparation at building
scale): an axis-aligned box fits a ``W x H`` rectangle when the centres' box
``(W - w) x (H - d)`` of the shrunk footprint has area above ``tol**2`` (as the erosion's test);
for other rectilinear polygons a fitting footprint can be slid left and down until its lower
left corner has a vertex's x and a vertex's y (a rectilinear boundary only blocks it there), so
the candidate corners are the vertex grid, and a candidate fits when every cell of that grid
it overlaps lies inside the polygon (:func:`_grid_fits`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from functools import lru_cache

Point = tuple[float, float]

#: tolerance in metres for exact fits.
FIT_TOLERANCE = 1e-6


def polygon_area(polygon: Sequence[Sequence[float]]) -> float:
    """Absolute shoelace area of a simple polygon given by its vertices (closing edge implied)."""
    n = len(polygon)
    if n < 3:
        return 0.0
    s = 0.0
    for i in range(n):
        x0, y0 = polygon[i][0], polygon[i][1]
        x1, y1 = polygon[(i + 1) % n][0], polygon[(i + 1) % n][1]
        s += x0 * y1 - x1 * y0
    return abs(s) / 2.0


def _normalise(polygon: Iterable[Sequence[float]]) -> tuple[Point, ...]:
    pts = [(float(p[0]), float(p[1])) for p in polygon]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts.pop()
    return tuple(pts)


def edge_directions(polygon: Sequence[Sequence[float]]) -> tuple[float, ...]:
    """Distinct edge directions in radians modulo 90 degrees, always including 0."""
    pts = _normalise(polygon)
    angles = [0.0]
    quarter = math.pi / 2
    for i in range(len(pts)):
        (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % len(pts)]
        if (x0, y0) == (x1, y1):
            continue
        a = math.atan2(y1 - y0, x1 - x0) % quarter
        if quarter - a < 1e-9:
            a = 0.0
        if all(abs(a - b) > 1e-9 for b in angles):
            angles.append(a)
    return tuple(angles)


def _rotate(pts: Sequence[Point], angle: float) -> list[Point]:
    c, s = math.cos(angle), math.sin(angle)
    return [(c * x - s * y, s * x + c * y) for x, y in pts]


def feasible_centres(polygon: Sequence[Sequence[float]], width: float, depth: float):  # type: ignore[no-untyped-def]
    """The shapely geometry of centres at which an axis-aligned ``width x depth`` rectangle
    (x extent ``width``) lies inside ``polygon`` (exact erosion, no tolerance)."""
    from shapely.geometry import MultiPoint, Polygon
    from shapely.ops import unary_union

    pts = _normalise(polygon)
    poly = Polygon(pts)
    if not poly.is_valid:
        poly = poly.buffer(0)
    hw, hd = width / 2.0, depth / 2.0
    corners = ((-hw, -hd), (hw, -hd), (hw, hd), (-hw, hd))
    pieces = []
    for i in range(len(pts)):
        (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % len(pts)]
        cloud = [(x0 + cx, y0 + cy) for cx, cy in corners] + [(x1 + cx, y1 + cy) for cx, cy in corners]
        pieces.append(MultiPoint(cloud).convex_hull)
    return poly.difference(unary_union(pieces))


@lru_cache(maxsize=4096)
def _area(pts: tuple[Point, ...]) -> float:
    return polygon_area(pts)


@lru_cache(maxsize=65536)
def _fits_cached(pts: tuple[Point, ...], width: float, depth: float, tol: float) -> bool:
    if tol <= 0:
        raise ValueError("tol must be positive")
    w, d = width - 2 * tol, depth - 2 * tol
    if w <= 0 or d <= 0:
        w, d = max(w, tol), max(d, tol)
    if w * d > _area(pts) + 1e-12:
        return False
    grid = _vertex_grid(pts)
    if grid is not None:
        return _rectilinear_fits(grid, w, d, tol)
    for angle in edge_directions(pts):
        rotated = _rotate(pts, -angle)
        for ww, dd in ((w, d), (d, w)):
            centres = feasible_centres(rotated, ww, dd)
            # a true fit leaves at least a 2 tol x 2 tol square of centres; float slivers are far smaller
            if not centres.is_empty and centres.area > tol * tol:
                return True
    return False


#: coordinates equal within this (metres) in the rectilinear test.
_EPS = 1e-12


def _rectilinear(pts: tuple[Point, ...]) -> bool:
    """Whether every edge is parallel to an axis."""
    n = len(pts)
    return n >= 4 and all(
        abs(pts[i][0] - pts[(i + 1) % n][0]) <= _EPS or abs(pts[i][1] - pts[(i + 1) % n][1]) <= _EPS
        for i in range(n)
    )


_Grid = tuple[list[float], list[float], list[list[bool]]]


@lru_cache(maxsize=4096)
def _vertex_grid(pts: tuple[Point, ...]) -> _Grid | None:
    """A rectilinear polygon's vertex grid and which of its cells lie inside (None when some
    edge is not axis-parallel)."""
    if not _rectilinear(pts):
        return None
    xs = sorted({x for x, _ in pts})
    ys = sorted({y for _, y in pts})
    inside = [[_contains(pts, (xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2) for j in range(len(ys) - 1)]
              for i in range(len(xs) - 1)]
    return xs, ys, inside


def _rectilinear_fits(grid: _Grid, w: float, d: float, tol: float) -> bool:
    """The rectilinear polygon's fit test for the shrunk footprint ``w x d`` (0 or 90 degrees)."""
    xs, ys, inside = grid
    if len(xs) == 2 and len(ys) == 2 and inside[0][0]:  # a box: the centres form a box too
        bw, bh = xs[1] - xs[0], ys[1] - ys[0]
        return any(bw - a > 0 and bh - b > 0 and (bw - a) * (bh - b) > tol * tol for a, b in ((w, d), (d, w)))
    # the erosion's test asks for centres of positive area: the footprint plus tol must fit
    return any(_grid_fits(xs, ys, inside, a + tol, b + tol) for a, b in ((w, d), (d, w)))


def _grid_fits(xs: list[float], ys: list[float], inside: list[list[bool]], a: float, b: float) -> bool:
    """Whether an ``a x b`` box with its lower left corner on the vertex grid lies in the cells
    marked ``inside`` (``inside[i][j]``: the cell between xs[i], xs[i + 1] and ys[j], ys[j + 1])."""
    for x0 in xs:
        x1 = x0 + a
        if x1 > xs[-1] + _EPS:
            break
        cols = [i for i in range(len(xs) - 1) if xs[i] < x1 - _EPS and xs[i + 1] > x0 + _EPS]
        for y0 in ys:
            y1 = y0 + b
            if y1 > ys[-1] + _EPS:
                break
            rows = [j for j in range(len(ys) - 1) if ys[j] < y1 - _EPS and ys[j + 1] > y0 + _EPS]
            if all(inside[i][j] for i in cols for j in rows):
                return True
    return False


def _contains(pts: tuple[Point, ...], x: float, y: float) -> bool:
    """Even-odd point in polygon (the point is never on the boundary here: a cell's centre)."""
    n = len(pts)
    inside = False
    for k in range(n):
        (x0, y0), (x1, y1) = pts[k], pts[(k + 1) % n]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def rectangle_fits(
    polygon: Sequence[Sequence[float]], width: float, depth: float, tol: float = FIT_TOLERANCE
) -> bool:
    """Whether a ``width x depth`` rectangle fits inside ``polygon`` at some position, rotated by
    0 or 90 degrees or aligned with an edge of the polygon (exact fits accepted within ``tol``)."""
    if width < 0 or depth < 0:
        raise ValueError("width and depth must be non-negative")
    return _fits_cached(_at_origin(_normalise(polygon)), float(width), float(depth), float(tol))


def fitter(polygon: Sequence[Sequence[float]], tol: float = FIT_TOLERANCE) -> Callable[[float, float], bool]:
    """``rectangle_fits`` of one polygon as a function of ``(width, depth)``: the polygon is
    normalised once (preparation asks it for every catalog instance of every list token)."""
    pts = _at_origin(_normalise(polygon))
    known: dict[tuple[float, float], bool] = {}

    def fits(width: float, depth: float) -> bool:
        hit = known.get((width, depth))
        if hit is None:
            if width < 0 or depth < 0:
                raise ValueError("width and depth must be non-negative")
            hit = known[(width, depth)] = _fits_cached(pts, float(width), float(depth), float(tol))
        return hit

    return fits


def _at_origin(pts: tuple[Point, ...]) -> tuple[Point, ...]:
    """The polygon translated so its bounding box starts at the origin (rounded to 1e-9 m):
    fitting is translation-invariant, so identical rooms of a hotel floor share cache entries."""
    if not pts:
        return pts
    x0 = min(p[0] for p in pts)
    y0 = min(p[1] for p in pts)
    return tuple((round(x - x0, 9), round(y - y0, 9)) for x, y in pts)


def fitting(polygon: Sequence[Sequence[float]], footprints: Iterable[tuple[str, float, float]]) -> list[str]:
    """The ids of ``(id, width, depth)`` footprints that fit inside ``polygon`` (for filtering
    catalog candidates in preparation)."""
    fits = fitter(polygon)
    return [i for i, w, d in footprints if fits(w, d)]


__all__ = [
    "FIT_TOLERANCE",
    "edge_directions",
    "feasible_centres",
    "fitter",
    "fitting",
    "polygon_area",
    "rectangle_fits",
]
