"""Rectangle fitting (exact erosion) on rectangles, rotated rectangles and non-convex rooms."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cpscene.geometry import edge_directions, feasible_centres, polygon_area, rectangle_fits

RECT = ((0.0, 0.0), (3.0, 0.0), (3.0, 4.0), (0.0, 4.0))
# an L: a 4 x 1 bottom arm and a 1 x 4 left arm sharing the unit square at the origin
L_SHAPE = ((0.0, 0.0), (4.0, 0.0), (4.0, 1.0), (1.0, 1.0), (1.0, 4.0), (0.0, 4.0))
# a U: two 1 x 3 legs joined by a 3 x 1 base
U_SHAPE = ((0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (2.0, 3.0), (2.0, 1.0), (1.0, 1.0), (1.0, 3.0), (0.0, 3.0))


def _rotate(poly: tuple[tuple[float, float], ...], deg: float) -> tuple[tuple[float, float], ...]:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return tuple((c * x - s * y + 10.0, s * x + c * y - 5.0) for x, y in poly)


def test_polygon_area() -> None:
    assert polygon_area(RECT) == pytest.approx(12.0)
    assert polygon_area(L_SHAPE) == pytest.approx(4 + 3)  # 4 x 1 arm + 1 x 3 rest of the other arm
    assert polygon_area(U_SHAPE) == pytest.approx(9 - 2)  # 3 x 3 minus the 1 x 2 notch
    assert polygon_area(tuple(reversed(L_SHAPE))) == pytest.approx(7.0)


def test_rectangle_room() -> None:
    assert rectangle_fits(RECT, 3.0, 4.0)  # exact fit
    assert rectangle_fits(RECT, 4.0, 3.0)  # rotated by 90 degrees
    assert not rectangle_fits(RECT, 3.01, 4.0)
    assert not rectangle_fits(RECT, 3.5, 3.5)
    assert rectangle_fits(RECT, 0.5, 0.5)


def test_l_shape_is_not_its_bounding_box() -> None:
    assert rectangle_fits(L_SHAPE, 4.0, 1.0)  # the bottom arm
    assert rectangle_fits(L_SHAPE, 1.0, 4.0)
    assert rectangle_fits(L_SHAPE, 1.0, 1.0)
    assert not rectangle_fits(L_SHAPE, 2.0, 2.0)  # fits the 4 x 4 bounding box, not the L
    assert not rectangle_fits(L_SHAPE, 1.01, 1.01)
    assert not rectangle_fits(L_SHAPE, 1.5, 3.0)


def test_u_shape_legs_only() -> None:
    assert rectangle_fits(U_SHAPE, 1.0, 3.0)  # a leg
    assert rectangle_fits(U_SHAPE, 3.0, 1.0)  # the base
    assert not rectangle_fits(U_SHAPE, 2.0, 2.0)
    assert not rectangle_fits(U_SHAPE, 3.0, 1.5)


def test_rotated_room_uses_edge_directions() -> None:
    room = _rotate(RECT, 30.0)
    assert len(edge_directions(room)) == 2  # 0 and the 30-degree wall direction
    assert rectangle_fits(room, 3.0, 4.0)
    assert rectangle_fits(room, 2.9, 3.9)
    assert not rectangle_fits(room, 3.1, 3.9)
    l_rot = _rotate(L_SHAPE, 17.0)
    assert rectangle_fits(l_rot, 4.0, 1.0)
    assert not rectangle_fits(l_rot, 2.0, 2.0)


def test_erosion_area_of_rectangle() -> None:
    # centres of a 1 x 2 box in a 3 x 4 room form a (3 - 1) x (4 - 2) rectangle
    assert feasible_centres(RECT, 1.0, 2.0).area == pytest.approx(2.0 * 2.0)
    # in the L: centres of a 1 x 1 box lie on two segments (zero area) but exist
    centres = feasible_centres(L_SHAPE, 0.5, 0.5)
    # bottom arm: x in [0.25, 3.75], y in [0.25, 0.75]; left arm: x in [0.25, 0.75], y in [0.75, 3.75]
    assert centres.area == pytest.approx(3.5 * 0.5 + 0.5 * 3.0)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(1.0, 6.0), st.floats(1.0, 6.0), st.floats(0.05, 7.0), st.floats(0.05, 7.0)
)
def test_axis_rectangle_property(wr: float, dr: float, w: float, d: float) -> None:
    room = ((0.0, 0.0), (wr, 0.0), (wr, dr), (0.0, dr))
    expected = (w <= wr and d <= dr) or (w <= dr and d <= wr)
    margin = 1e-5
    near = any(abs(a - b) < margin for a in (w, d) for b in (wr, dr))
    if not near:
        assert rectangle_fits(room, w, d) == expected


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(1, 6), min_size=4, max_size=4), st.floats(0.05, 6.0), st.floats(0.05, 6.0),
)
def test_rectilinear_fast_path_matches_erosion(cuts: list[int], w: float, d: float) -> None:
    """The closed form for rectilinear rooms agrees with the shapely erosion (L shapes: a box
    with one corner cut out), away from the tolerance band."""
    import cpscene.geometry as geo

    bw, bh, cw, ch = (0.5 * c for c in cuts)
    bw, bh = bw + 1.0, bh + 1.0
    cw, ch = min(cw, bw - 0.5), min(ch, bh - 0.5)
    room = ((0.0, 0.0), (bw, 0.0), (bw, bh - ch), (bw - cw, bh - ch), (bw - cw, bh), (0.0, bh))
    assert geo._rectilinear(geo._normalise(room))
    slow = False
    tol = geo.FIT_TOLERANCE
    for ww, dd in ((w - 2 * tol, d - 2 * tol), (d - 2 * tol, w - 2 * tol)):
        c = feasible_centres(room, ww, dd)
        slow = slow or (not c.is_empty and c.area > tol * tol)
    near = any(abs(a - b) < 1e-5 for a in (w, d) for b in (bw, bh, bw - cw, bh - ch, cw, ch))
    if not near:
        assert geo._fits_cached(geo._at_origin(geo._normalise(room)), w, d, tol) == slow
