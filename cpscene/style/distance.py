"""Colour distances, palette matching, the palette distance M and the hybrid palette D."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

from cpscene.errors import InputError
from cpscene.problem import Colour
from cpscene.style.palette import Palette, _ordered, make_colour

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


Hue = Literal["circular", "linear"]
Matching = Literal["assignment", "ordered"]
Metric = Literal["hsv", "ciede2000"]


def colour_distance(
    hsv_a: Sequence[float],
    hsv_b: Sequence[float],
    w: Sequence[float] = (1.0, 1.0, 3.0),
    hue: Hue = "circular",
) -> float:
    """``w_h dh^2 + w_s ds^2 + w_v dv^2`` with channels in [0, 1].

    ``hue="circular"``: dh = min(|d|, 1 - |d|) (so dh <= 0.5); ``"linear"``: dh = d (paper).
    """
    dh = abs(float(hsv_a[0]) - float(hsv_b[0]))
    if hue == "circular":
        dh = dh % 1.0
        dh = min(dh, 1.0 - dh)
    elif hue != "linear":
        raise InputError(f"hue must be 'circular' or 'linear', got {hue!r}", "hue")
    ds = float(hsv_a[1]) - float(hsv_b[1])
    dv = float(hsv_a[2]) - float(hsv_b[2])
    return float(w[0]) * dh * dh + float(w[1]) * ds * ds + float(w[2]) * dv * dv


def ciede2000(lab_a: Sequence[float], lab_b: Sequence[float]) -> float:
    """CIEDE2000 colour difference (scikit-image ``deltaE_ciede2000``; see :func:`ciede2000_array`)."""
    return float(ciede2000_array(lab_a, lab_b))


def ciede2000_array(labs_a: Any, labs_b: Any) -> NDArray[np.float64]:
    """CIEDE2000 element-wise over two arrays of CIELAB triples (last axis 3, numpy broadcasting:
    ``a[:, None]`` against ``b[None, :]`` gives every pair) in one vectorised call.

    scikit-image's ``deltaE_ciede2000`` rather than colour-science's ``delta_E``: the two agree to
    1e-13 (``tests/test_style.py``), and importing colour-science (which imports matplotlib) costs
    seconds that a solve would otherwise spend inside its time limit."""
    import numpy as np
    from skimage.color import deltaE_ciede2000

    a, b = np.asarray(labs_a, dtype=float), np.asarray(labs_b, dtype=float)
    shape = np.broadcast_shapes(a.shape, b.shape)
    return np.asarray(deltaE_ciede2000(np.broadcast_to(a, shape), np.broadcast_to(b, shape)), dtype=float)


def _cost_matrix(
    p: Palette, q: Palette, w: Sequence[float], hue: Hue, metric: Metric
) -> NDArray[np.float64]:
    import numpy as np

    if metric == "hsv":
        return np.array([[colour_distance(a.hsv, b.hsv, w, hue) for b in q.colours] for a in p.colours])
    if metric == "ciede2000":
        return (ciede2000_array(np.array(p.lab, dtype=float)[:, None, :],
                                np.array(q.lab, dtype=float)[None, :, :]) / 100.0) ** 2
    raise InputError(f"metric must be 'hsv' or 'ciede2000', got {metric!r}", "metric")


def match_palettes(
    p: Palette,
    q: Palette,
    w: Sequence[float] = (1.0, 1.0, 3.0),
    hue: Hue = "circular",
    matching: Matching = "assignment",
    metric: Metric = "hsv",
) -> list[tuple[int, int]]:
    """Index pairs (i into p, j into q) covering every colour of both palettes.

    ``assignment``: a minimum-cost one-to-one matching (scipy's linear_sum_assignment);
    ``ordered``: colour i with colour i (palettes are ordered by weight; the paper's form).
    When the sizes differ, each colour left over in the larger palette is paired with its
    nearest colour of the smaller one.
    """
    if not p.colours or not q.colours:
        raise InputError("cannot match an empty palette", "palette")
    return _match(_cost_matrix(p, q, w, hue, metric), matching)


def _match(cost: NDArray[np.float64], matching: Matching) -> list[tuple[int, int]]:
    """:func:`match_palettes` on a cost matrix (rows: p's colours, columns: q's)."""
    n, m = cost.shape
    if matching == "assignment":
        from scipy.optimize import linear_sum_assignment

        rows, cols = linear_sum_assignment(cost)
        pairs = [(int(i), int(j)) for i, j in zip(rows, cols, strict=True)]
    elif matching == "ordered":
        pairs = [(i, i) for i in range(min(n, m))]
    else:
        raise InputError(f"matching must be 'assignment' or 'ordered', got {matching!r}", "matching")
    used_p = {i for i, _ in pairs}
    used_q = {j for _, j in pairs}
    for i in range(n):
        if i not in used_p:
            pairs.append((i, int(cost[i].argmin())))
    for j in range(m):
        if j not in used_q:
            pairs.append((int(cost[:, j].argmin()), j))
    return sorted(pairs)


def palette_distance(
    p: Palette,
    q: Palette,
    w: Sequence[float] = (1.0, 1.0, 3.0),
    hue: Hue = "circular",
    matching: Matching = "assignment",
    metric: Metric = "hsv",
) -> float:
    """The paper's M(p, q): the sum over matched colour pairs of the pair distance.

    ``metric="hsv"``: :func:`colour_distance`; ``"ciede2000"``: (Delta E00 / 100)^2.
    Symmetric, zero for identical palettes, and (with ``assignment``) invariant to the
    order of the colours.
    """
    if not p.colours or not q.colours:
        raise InputError("cannot match an empty palette", "palette")
    cost = _cost_matrix(p, q, w, hue, metric)
    return float(sum(cost[i, j] for i, j in _match(cost, matching)))


def _mix_hues(hues: Sequence[float], sats: Sequence[float]) -> float:
    """Saturation-weighted circular mean of hues in [0, 1) (0 when all are grey)."""
    sx = sum(s * math.cos(2 * math.pi * h) for h, s in zip(hues, sats, strict=True))
    sy = sum(s * math.sin(2 * math.pi * h) for h, s in zip(hues, sats, strict=True))
    if abs(sx) < 1e-12 and abs(sy) < 1e-12:
        # grey, or exactly opposite hues: keep the first colour's hue (deterministic)
        return float(hues[0]) if any(s > 0 for s in sats) else 0.0
    return (math.atan2(sy, sx) / (2 * math.pi)) % 1.0


def hybrid_palette(p: Palette, q: Palette, *more: Palette, hue: Hue = "circular",
                   matching: Matching = "assignment") -> Palette:
    """The paper's D(p, q) after matching: RMS of s and v, circular mean of hue.

    Colours are matched by optimal assignment on the HSV distance (every further palette is
    matched against ``p``). Per matched group: s = sqrt(mean s^2), v = sqrt(mean v^2) as
    printed, h = the saturation-weighted circular mean of the hues (``hue="linear"``: the
    RMS of h as printed), weight = the mean weight. RGB and CIELAB follow from the HSV.
    ``matching="ordered"`` pairs colour i with colour i (the printed D, palettes ordered by weight).
    """
    import numpy as np
    from skimage.color import hsv2rgb

    groups: dict[int, list[Colour]] = {i: [c] for i, c in enumerate(p.colours)}
    extra: list[list[Colour]] = []
    for other in (q, *more):
        pairs = match_palettes(p, other, hue=hue, matching=matching)
        seen_p: set[int] = set()
        for i, j in pairs:
            if i in seen_p:  # a leftover of `other` paired again with p[i]: its own group
                extra.append([p.colours[i], other.colours[j]])
            else:
                groups[i].append(other.colours[j])
                seen_p.add(i)
    mixed = []
    for grp in [*groups.values(), *extra]:
        hs = [c.hsv[0] for c in grp]
        ss = [c.hsv[1] for c in grp]
        vs = [c.hsv[2] for c in grp]
        h = _mix_hues(hs, ss) if hue == "circular" else math.sqrt(sum(x * x for x in hs) / len(hs))
        s = math.sqrt(sum(x * x for x in ss) / len(ss))
        v = math.sqrt(sum(x * x for x in vs) / len(vs))
        rgb = hsv2rgb(np.array([[[h, s, v]]], dtype=float))[0, 0]
        c = make_colour(rgb, sum(x.weight for x in grp) / len(grp))
        mixed.append(Colour(c.rgb, (h, s, v), c.lab, c.weight))
    return _ordered(mixed)
