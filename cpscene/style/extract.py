"""Palette extraction: histogram, Chang and k-means++ starts, Lloyd, Weiszfeld (steps in ``cpscene.style``)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from cpscene.errors import InputError
from cpscene.problem import Colour
from cpscene.style.image import image_pixels
from cpscene.style.palette import Palette, _ordered

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


#: histogram bins per sRGB channel.
BINS = 16
#: Chang et al.'s attenuation scale (CIELAB units).
CHANG_SIGMA = 80.0
#: extra k-means++ starts besides the Chang start.
N_RESTARTS = 3
MAX_ITER = 60
WEISZFELD_STEPS = 8


def _histogram(rgb: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Occupied sRGB bins: (mean CIELAB per bin, pixel count per bin)."""
    import numpy as np
    from skimage.color import rgb2lab

    q = np.minimum((rgb * BINS).astype(np.int64), BINS - 1)
    idx = (q[:, 0] * BINS + q[:, 1]) * BINS + q[:, 2]
    lab = rgb2lab(rgb.reshape(-1, 1, 3)).reshape(-1, 3)
    n = BINS**3
    counts = np.bincount(idx, minlength=n).astype(np.float64)
    sums = np.stack([np.bincount(idx, weights=lab[:, j], minlength=n) for j in range(3)], axis=1)
    occ = counts > 0
    return sums[occ] / counts[occ, None], counts[occ]


def _sq_dist(x: NDArray[np.float64], c: NDArray[np.float64]) -> NDArray[np.float64]:
    import numpy as np

    d = np.sum(x * x, axis=1)[:, None] - 2.0 * x @ c.T + np.sum(c * c, axis=1)[None, :]
    return np.maximum(d, 0.0)


def _chang_init(x: NDArray[np.float64], w: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    import numpy as np

    ww = w.astype(np.float64).copy()
    centres = []
    for _ in range(k):
        i = int(np.argmax(ww))
        centres.append(x[i])
        d2 = np.sum((x - x[i]) ** 2, axis=1)
        ww *= 1.0 - np.exp(-d2 / CHANG_SIGMA**2)
    return np.array(centres)


def _kpp_init(
    x: NDArray[np.float64], w: NDArray[np.float64], k: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    import numpy as np

    p = w / w.sum()
    centres = [x[int(rng.choice(len(x), p=p))]]
    d2 = np.sum((x - centres[0]) ** 2, axis=1)
    for _ in range(1, k):
        prob = w * d2
        s = prob.sum()
        i = int(rng.choice(len(x), p=prob / s)) if s > 0 else int(np.argmax(w))
        centres.append(x[i])
        d2 = np.minimum(d2, np.sum((x - x[i]) ** 2, axis=1))
    return np.array(centres)


def _lloyd(
    x: NDArray[np.float64], w: NDArray[np.float64], c: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float]:
    import numpy as np

    c = c.copy()
    labels = None
    for _ in range(MAX_ITER):
        d = _sq_dist(x, c)
        new = np.argmin(d, axis=1)
        if labels is not None and np.array_equal(new, labels):
            break
        labels = new
        for j in range(len(c)):
            m = labels == j
            if m.any():
                c[j] = np.average(x[m], axis=0, weights=w[m])
            else:  # empty cluster: move it to the worst-served bin
                far = int(np.argmax(w * d[np.arange(len(x)), labels]))
                c[j] = x[far]
    sse = float(np.sum(w * np.min(_sq_dist(x, c), axis=1)))
    return c, sse


def _weiszfeld(
    x: NDArray[np.float64], w: NDArray[np.float64], c: NDArray[np.float64]
) -> NDArray[np.float64]:
    """A few k-medians steps: minimise the weighted sum of (not squared) distances."""
    import numpy as np

    c = c.copy()
    for _ in range(WEISZFELD_STEPS):
        labels = np.argmin(_sq_dist(x, c), axis=1)
        for j in range(len(c)):
            m = labels == j
            if not m.any():
                continue
            d = np.sqrt(np.sum((x[m] - c[j]) ** 2, axis=1))
            ww = w[m] / np.maximum(d, 0.5)
            c[j] = np.average(x[m], axis=0, weights=ww)
    return c


def extract_palette(
    image_or_path: str | os.PathLike[str] | NDArray[Any], k: int = 5, seed: int = 0
) -> Palette:
    """The ``k``-colour palette of an image (path, ``sample:NAME`` or array); deterministic.

    Returns fewer than ``k`` colours when the image has fewer distinct colours.
    """

    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InputError(f"k must be a positive integer, got {k!r}", "k")
    rgb = image_pixels(image_or_path)
    x, w = _histogram(rgb)
    return _cluster(x, w, k, seed)


def extract_surface_palette(colours: Sequence[Colour], areas: Sequence[float], k: int = 5, seed: int = 0) -> Palette:
    """The ``k``-colour palette of a set of surfaces (the paper's p_i(o) of a furnished room):
    the same weighted k-means in CIELAB as :func:`extract_palette`, on the surfaces' colours
    weighted by their areas instead of an image's histogram bins. Surfaces of one colour are
    merged first; fewer than ``k`` distinct colours give fewer colours."""
    import numpy as np

    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InputError(f"k must be a positive integer, got {k!r}", "k")
    acc: dict[tuple[float, ...], float] = {}
    for c, a in zip(colours, areas, strict=True):
        if a > 0:
            key = tuple(round(float(v), 9) for v in c.lab)
            acc[key] = acc.get(key, 0.0) + float(a)
    if not acc:
        raise InputError("no surface with a positive area", "surfaces")
    keys = sorted(acc)
    x = np.array(keys, dtype=np.float64)
    w = np.array([acc[key] for key in keys], dtype=np.float64)
    return _cluster(x, w, k, seed)


def _cluster(x: NDArray[np.float64], w: NDArray[np.float64], k: int, seed: int) -> Palette:
    """Weighted k-means (Chang start plus k-means++ restarts, then Weiszfeld steps) of CIELAB
    points ``x`` with weights ``w``."""
    import numpy as np

    kk = min(k, len(x))
    if kk == len(x):
        centres = x.copy()
    else:
        rng = np.random.default_rng(seed)
        starts = [_chang_init(x, w, kk)] + [_kpp_init(x, w, kk, rng) for _ in range(N_RESTARTS)]
        best: tuple[float, NDArray[np.float64]] | None = None
        for s in starts:
            c, sse = _lloyd(x, w, s)
            if best is None or sse < best[0] - 1e-9:
                best = (sse, c)
        assert best is not None
        centres = _weiszfeld(x, w, best[1])
    labels = np.argmin(_sq_dist(x, centres), axis=1)
    share = np.bincount(labels, weights=w, minlength=len(centres))
    keep = share > 0
    return _palette_from_lab(centres[keep], share[keep] / share.sum())


def _palette_from_lab(lab: NDArray[np.float64], weights: NDArray[np.float64]) -> Palette:
    import warnings

    import numpy as np
    from skimage.color import lab2rgb, rgb2hsv, rgb2lab

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rgb = np.clip(lab2rgb(lab.reshape(-1, 1, 3)), 0.0, 1.0)
    hsv = rgb2hsv(rgb).reshape(-1, 3)
    lab2 = rgb2lab(rgb).reshape(-1, 3)
    rgb = rgb.reshape(-1, 3)
    cols = [
        Colour(
            rgb=(float(r[0]), float(r[1]), float(r[2])),
            hsv=(float(h[0]), float(h[1]), float(h[2])),
            lab=(float(lb[0]), float(lb[1]), float(lb[2])),
            weight=float(wt),
        )
        for r, h, lb, wt in zip(rgb, hsv, lab2, weights, strict=True)
    ]
    return _ordered(cols)


_CACHE: dict[tuple[str, float, int, int, int], Palette] = {}


def palette_of(spec: str | os.PathLike[str], k: int = 5, seed: int = 0) -> Palette:
    """:func:`extract_palette` of a path or ``sample:NAME``, memoised by file mtime and size."""
    text = os.fspath(spec)
    try:
        st = os.stat(text)
        key = (os.path.abspath(text), st.st_mtime, st.st_size, k, seed)
    except OSError:
        key = (text, 0.0, 0, k, seed)
    hit = _CACHE.get(key)
    if hit is None:
        if text.startswith("sample:"):  # a packaged photo: from the disk cache (cpscene.cache)
            from cpscene.cache import cached

            hit = cached("sample_palette", (text, k, seed), lambda: extract_palette(text, k=k, seed=seed))
        else:
            hit = extract_palette(text, k=k, seed=seed)
        if len(_CACHE) > 4096:
            _CACHE.clear()
        _CACHE[key] = hit
    return hit
