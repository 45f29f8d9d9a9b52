"""Piecewise-linear and tangent encodings of the instance model's concave and convex terms, in
integer arithmetic (no ortools): the G3 segments and their breakpoints, the paper G3's scaled
tangents, and upper envelopes of integer lines. ``cpscene.models.instances`` builds them into
CP-SAT constraints and re-exports these names."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np


def segment_line(fv: Any, b0: int, b1: int) -> tuple[int, int, int]:
    """(F0, numerator, q) of the segment's integer line ``q * y >= q * F0 + num * (D - b0)``
    for the concave increasing values ``fv[D]`` (objective units): through floor(fv[b0]) with
    slope num / q, rounded down from the chord of the floored values; q (<= 1000) keeps
    num * max(D) and q * y well below 2^31."""
    dmax = len(fv) - 1
    F0 = math.floor(float(fv[b0]))
    F1 = math.floor(float(fv[b1]))
    chord = (F1 - F0) / (b1 - b0)
    top = max(1.0, float(fv[dmax]))
    q = int(max(1, min(1000, (2**26) // int(max(1.0, (math.ceil(chord) + 1) * dmax + top)))))
    num = math.floor(q * (F1 - F0) / (b1 - b0))
    return F0, num, q


def segment_values(F0: int, num: int, q: int, b0: int, grid: Any) -> Any:
    """The smallest integer y the segment's line allows at each D of ``grid``."""
    return np.maximum(0.0, F0 + np.ceil(num * (grid - b0) / q))


#: a paper-G3 tangent's slope is scaled to at least this many integer units: the line stays a
#: tangent (b is recomputed for the rounded slope), only its touching point moves, by at most
#: about R3 / (2 * TANGENT_SLOPE_UNITS) distance units.
TANGENT_SLOPE_UNITS = 256


def paper_tangent(scale: float, R3: float, p0: float, pmax: int) -> tuple[int, int, int]:
    """(q, a, b) of the line ``q * y >= a * P + b`` under ``f(P) = scale * exp(-P / R3)`` near
    its tangent at ``p0``: a = round(q * f'(p0)) with q a power of two such that
    |a| >= TANGENT_SLOPE_UNITS (at most 2^30), and b = floor(min over real P in [0, pmax] of
    q f(P) - a P), so the line never exceeds q f anywhere (an exact under-estimator whatever the
    rounding of a). The minimum of the convex q f(P) - a P is at f'(P) = a / q."""
    slope = -scale * math.exp(-p0 / R3) / R3
    q = 1
    while q < 2**30 and abs(q * slope) < TANGENT_SLOPE_UNITS:
        q *= 2
    a = int(round(q * slope))
    if a < 0:
        pstar = min(max(-R3 * math.log(-a * R3 / (q * scale)), 0.0), float(pmax))
    else:
        pstar = float(pmax)
    low = q * scale * math.exp(-pstar / R3) - a * pstar
    b = int(math.floor(low - 1e-6 * max(1.0, abs(low))))
    return q, a, b


def paper_envelope(lines: Sequence[tuple[int, int, int]], scale: float, R3: float, grid: Any) -> Any:
    """A lower estimate of ``max_j ceil((a_j P + b_j) / q_j)`` over the :func:`paper_tangent` lines
    (sorted by slope) at every P of ``grid``, in O(len(grid)): at each P only the lines whose
    touching points are nearest (where the convex curve's tangents dominate). Never above the true
    maximum, so an error computed from it against the curve's upper side is conservative."""
    Q = np.array([t[0] for t in lines], dtype=np.float64)
    A = np.array([t[1] for t in lines], dtype=np.float64)
    B = np.array([t[2] for t in lines], dtype=np.float64)
    with np.errstate(divide="ignore"):
        touch = np.where(A < 0, -R3 * np.log(np.maximum(-A * R3 / (Q * scale), 1e-300)), np.inf)
    touch = np.maximum.accumulate(np.maximum(touch, 0.0))
    j = np.searchsorted(touch, grid)
    Y = np.zeros_like(grid)
    for shift in (-2, -1, 0, 1):
        k = np.clip(j + shift, 0, len(lines) - 1)
        Y = np.maximum(Y, np.ceil((A[k] * grid + B[k]) / Q[k]))
    return Y


def _segment_error(fv: Any, b0: int, b1: int) -> float:
    F0, num, q = segment_line(fv, b0, b1)
    grid = np.arange(b0, b1 + 1, dtype=np.float64)
    return float(np.max(np.abs(fv[b0 : b1 + 1] - segment_values(F0, num, q, b0, grid))))


def upper_envelope(slopes: Any, intercepts: Any, grid: Any) -> Any:
    """``max_j (slopes[j] * x + intercepts[j])`` at every integer x of ``grid`` (float64 array
    of exact integers below 2^53), in O((J + X) log J): the lines' upper hull (monotone chain,
    exact integer arithmetic), then at each x the hull line found by bisection and, against any
    rounding of the breakpoints, its two neighbours."""
    by_slope: dict[int, int] = {}
    for a, b in zip(np.asarray(slopes).tolist(), np.asarray(intercepts).tolist(), strict=True):
        a, b = int(a), int(b)
        if a not in by_slope or b > by_slope[a]:
            by_slope[a] = b
    hull: list[tuple[int, int]] = []
    for a, b in sorted(by_slope.items()):
        while len(hull) >= 2:
            (a1, b1), (a2, b2) = hull[-2], hull[-1]
            # line 2 is never strictly on top when lines 1 and 3 meet left of where 1 and 2 meet
            if (b - b1) * (a2 - a1) >= (b2 - b1) * (a - a1):
                hull.pop()
            else:
                break
        hull.append((a, b))
    ha = np.array([h[0] for h in hull], dtype=np.float64)
    hb = np.array([h[1] for h in hull], dtype=np.float64)
    if len(hull) == 1:
        return ha[0] * grid + hb[0]
    cross = (hb[:-1] - hb[1:]) / (ha[1:] - ha[:-1])  # x where line j+1 overtakes line j
    j = np.searchsorted(cross, grid)
    out = np.full(np.shape(grid), -np.inf)
    for shift in (-1, 0, 1):
        k = np.clip(j + shift, 0, len(hull) - 1)
        out = np.maximum(out, ha[k] * grid + hb[k])
    return out


def segment_breakpoints(fv: Any, max_segments: int) -> list[int]:
    """Breakpoints 0 = b_0 < ... < b_K = dmax of the concave increasing values ``fv[D]``
    (objective units), each segment the widest whose line stays within a tolerance of f; the
    tolerance starts at the equal-error estimate f(dmax) / (2 K^2) and grows by 1.5 until
    K <= ``max_segments``."""
    dmax = len(fv) - 1
    if dmax <= 0:
        return [0]
    tol = max(1.0, float(fv[dmax]) / (2.0 * max_segments * max_segments))
    while True:
        pts = [0]
        ok = True
        while pts[-1] < dmax:
            b0 = pts[-1]
            w = 1
            while b0 + w < dmax and _segment_error(fv, b0, min(dmax, b0 + 2 * w)) <= tol:
                w *= 2
            lo, hi = w, min(2 * w, dmax - b0)
            if lo > hi or _segment_error(fv, b0, b0 + hi) <= tol:
                lo = hi
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if _segment_error(fv, b0, b0 + mid) <= tol:
                    lo = mid
                else:
                    hi = mid
            pts.append(b0 + lo)
            if len(pts) - 1 > max_segments:
                ok = False
                break
        if ok:
            return pts
        tol *= 1.5


#: the breakpoints of the G3 transform are searched on a grid of at most this many points (the
#: segments' lines and their exact error are then computed on the full integer grid).
BREAKPOINT_GRID = 50_000


@functools.lru_cache(maxsize=64)
def _g3_breakpoints(scale: float, r3sig: float, dmax: int, max_segments: int) -> list[int]:
    step = max(1, dmax // BREAKPOINT_GRID)
    pts = np.arange(0, dmax + 1, step, dtype=np.float64)
    fv = scale * (1.0 - np.exp(-pts / r3sig))
    coarse = segment_breakpoints(fv, max_segments)
    out = sorted({min(dmax, b * step) for b in coarse} | {0, dmax})
    return out if dmax > 0 else [0]
