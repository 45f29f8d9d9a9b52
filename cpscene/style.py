"""Style: palette extraction, the palette distance M and hybrid D, and target palettes.

Heavy libraries (scikit-image, colour-science, PIL, scipy) are imported inside functions,
so ``from cpscene.style import colour_distance`` stays cheap. See ``docs/style.md``.

Extraction (:func:`extract_palette`), deterministic:

1. decode (PIL, falling back to ``skimage.io.imread``); refuse images above
   :data:`MAX_PIXELS` from the header, before decoding; large JPEGs are decoded at a
   reduced scale (``draft``);
2. subsample with a fixed stride to at most :data:`SAMPLE_PIXELS` pixels (no blending, so
   no colour that is not in the image is created);
3. grayscale -> 3 channels; drop pixels with alpha < 0.5;
4. a 16x16x16 sRGB histogram (Chang et al.); each occupied bin is represented by the mean CIELAB of its
   pixels and weighted by its pixel count;
5. initial centres: Chang et al. 2015 (heaviest bin, then attenuate all weights by
   ``1 - exp(-d^2 / sigma^2)``, sigma = 80), plus :data:`N_RESTARTS` k-means++ starts drawn
   from ``numpy.random.default_rng(seed)``;
6. weighted Lloyd iterations in CIELAB for each start; the run with the lowest weighted SSE
   wins, followed by a few weighted Weiszfeld (k-medians) steps, which lower the mean
   distance rather than the squared one;
7. colours ordered by weight (pixel share, summing to 1), ties by L.

An image with fewer than ``k`` distinct colours (after the histogram) yields fewer colours.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from cpscene.errors import InputError
from cpscene.log import logger
from cpscene.problem import Colour

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from cpscene.house import House, Room

#: images above this many pixels are refused (checked from the header before decoding).
MAX_PIXELS = 200_000_000
#: the stride subsample keeps at most this many pixels.
SAMPLE_PIXELS = 262_144
#: histogram bins per sRGB channel.
BINS = 16
#: Chang et al.'s attenuation scale (CIELAB units).
CHANG_SIGMA = 80.0
#: extra k-means++ starts besides the Chang start.
N_RESTARTS = 3
MAX_ITER = 60
WEISZFELD_STEPS = 8
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".gif")

Hue = Literal["circular", "linear"]
Matching = Literal["assignment", "ordered"]
Metric = Literal["hsv", "ciede2000"]


# ---------------------------------------------------------------------------- palettes
@dataclass(frozen=True)
class Palette:
    """Colours ordered by weight (descending), weights summing to 1."""

    colours: tuple[Colour, ...]

    def __len__(self) -> int:
        return len(self.colours)

    @property
    def hsv(self) -> list[tuple[float, float, float]]:
        return [c.hsv for c in self.colours]

    @property
    def lab(self) -> list[tuple[float, float, float]]:
        return [c.lab for c in self.colours]

    @property
    def weights(self) -> list[float]:
        return [c.weight for c in self.colours]

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "colors": [
                {
                    "rgb": [int(round(min(max(x, 0.0), 1.0) * 255)) for x in c.rgb],
                    "hsv": [round(float(x), 6) for x in c.hsv],
                    "lab": [round(float(x), 4) for x in c.lab],
                    "weight": round(float(c.weight), 6),
                }
                for c in self.colours
            ]
        }

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> Palette:
        cols = data.get("colors") if isinstance(data, Mapping) else None
        if not isinstance(cols, list) or not cols:
            raise InputError("a palette needs a non-empty list 'colors'", "colors")
        rgbs = []
        weights = []
        for i, c in enumerate(cols):
            if not isinstance(c, Mapping) or "rgb" not in c:
                raise InputError("each colour needs 'rgb' (three 0-255 numbers)", f"colors[{i}]")
            rgbs.append(_rgb255(c["rgb"], f"colors[{i}].rgb"))
            weights.append(float(c.get("weight", 1.0)))
        return palette_from_rgb(rgbs, weights)


def _rgb255(value: Any, where: str) -> tuple[float, float, float]:
    if (
        not isinstance(value, list | tuple)
        or len(value) != 3
        or any(isinstance(x, bool) or not isinstance(x, int | float) for x in value)
        or any(not 0 <= x <= 255 for x in value)
    ):
        raise InputError(f"expected [r, g, b] with numbers in 0-255, got {value!r}", where)
    return (value[0] / 255.0, value[1] / 255.0, value[2] / 255.0)


def make_colour(rgb: Sequence[float], weight: float = 1.0) -> Colour:
    """A :class:`Colour` from sRGB in [0, 1] (HSV and CIELAB D65 derived with scikit-image)."""
    import numpy as np
    from skimage.color import rgb2hsv, rgb2lab

    a = np.clip(np.asarray(rgb, dtype=float).reshape(1, 1, 3), 0.0, 1.0)
    hsv = rgb2hsv(a)[0, 0]
    lab = rgb2lab(a)[0, 0]
    return Colour(
        rgb=(float(a[0, 0, 0]), float(a[0, 0, 1]), float(a[0, 0, 2])),
        hsv=(float(hsv[0]), float(hsv[1]), float(hsv[2])),
        lab=(float(lab[0]), float(lab[1]), float(lab[2])),
        weight=float(weight),
    )


def _ordered(colours: Iterable[Colour]) -> Palette:
    cols = list(colours)
    total = sum(c.weight for c in cols)
    if total <= 0:
        total = float(len(cols)) or 1.0
        cols = [Colour(c.rgb, c.hsv, c.lab, 1.0) for c in cols]
    cols = [Colour(c.rgb, c.hsv, c.lab, c.weight / total) for c in cols]
    # stable: weight descending, then lightness descending, then rgb
    cols.sort(key=lambda c: (-round(c.weight, 12), -round(c.lab[0], 9), c.rgb))
    return Palette(tuple(cols))


def palette_from_rgb(
    rgbs: Sequence[Sequence[float]], weights: Sequence[float] | None = None
) -> Palette:
    """A palette from sRGB triples in [0, 1] (equal weights unless given)."""
    ws = list(weights) if weights is not None else [1.0] * len(rgbs)
    return _ordered(make_colour(c, w) for c, w in zip(rgbs, ws, strict=True))


def palette_from_rgb255(rgbs: Sequence[Sequence[float]]) -> Palette:
    """A palette from an explicit list of [r, g, b] in 0-255, equal weights (ordered by L)."""
    if not isinstance(rgbs, list | tuple) or not rgbs:
        raise InputError("an explicit palette is a non-empty list of [r, g, b] (0-255)", "palette")
    return palette_from_rgb([_rgb255(c, f"palette[{i}]") for i, c in enumerate(rgbs)])


# ---------------------------------------------------------------------------- images
SAMPLE_PREFIX = "sample:"


def _sample_names() -> list[str]:
    return ["astronaut", "coffee", "chelsea", "rocket", "cat", "colorwheel", "logo",
            "immunohistochemistry", "hubble_deep_field", "retina", "camera", "moon"]


def load_image(spec: str | os.PathLike[str]) -> NDArray[Any]:
    """Decode an image path or ``sample:NAME`` (a scikit-image data photo) to an array.

    Returns the array as stored: (H, W) grayscale or (H, W, C) with C in {2, 3, 4}, of
    dtype bool, uint8, uint16 or float. Raises :class:`InputError` naming the file when it
    is missing, not an image, empty, or larger than :data:`MAX_PIXELS`.
    """
    return _load(spec, target_pixels=None)


def _load(spec: str | os.PathLike[str], target_pixels: int | None) -> NDArray[Any]:
    import numpy as np

    text = os.fspath(spec)
    if text.startswith(SAMPLE_PREFIX):
        name = text[len(SAMPLE_PREFIX):]
        import skimage.data

        fn = getattr(skimage.data, name, None)
        if name.startswith("_") or not callable(fn) or name in ("download_all", "data_dir"):
            raise InputError(
                f"unknown scikit-image sample {name!r}; try one of {', '.join(_sample_names())}", text
            )
        try:
            arr = np.asarray(fn())
        except Exception as exc:  # e.g. samples that need a download
            raise InputError(f"scikit-image sample {name!r} is not available offline: {exc}", text) from exc
        return _check_array(arr, text)
    path = Path(text)
    if not path.exists():
        raise InputError("image file not found", text)
    if path.is_dir():
        raise InputError("expected an image file, got a directory", text)
    decoded = _load_pil(path, target_pixels)
    if decoded is not None:
        arr = decoded
    else:
        try:
            import warnings

            from skimage import io as skio

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                arr = np.asarray(skio.imread(str(path)))
        except Exception as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise InputError(f"not a readable image ({type(exc).__name__}: {first})", text) from exc
        if arr.dtype == object:
            raise InputError("not a readable image", text)
    return _check_array(arr, text)


def _load_pil(path: Path, target_pixels: int | None) -> NDArray[Any] | None:
    """Decode with PIL; None when PIL cannot (skimage is tried next)."""
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    try:
        img: Image.Image = Image.open(path)
    except UnidentifiedImageError:
        return None
    except OSError as exc:
        raise InputError(f"cannot open image: {exc}", str(path)) from exc
    with img:
        w, h = img.size
        if w * h > MAX_PIXELS:
            raise InputError(
                f"image is {w}x{h} = {w * h / 1e6:.0f} MP, above the {MAX_PIXELS / 1e6:.0f} MP cap; "
                "downscale it first",
                str(path),
            )
        if w * h == 0:
            raise InputError("image has no pixels", str(path))
        if target_pixels and img.format == "JPEG" and w * h > 4 * target_pixels:
            scale = math.sqrt(w * h / target_pixels)
            img.draft("RGB", (max(1, int(w / scale)), max(1, int(h / scale))))
        old = Image.MAX_IMAGE_PIXELS
        try:
            Image.MAX_IMAGE_PIXELS = MAX_PIXELS + 1
            mode = img.mode
            if mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                return None  # high bit depth: leave to skimage/imageio
            if mode == "1":
                img = img.convert("L")
            elif mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif mode not in ("L", "LA", "RGB", "RGBA"):
                img = img.convert("RGBA" if "A" in mode else "RGB")
            img.load()
            return np.asarray(img)
        except (OSError, ValueError, Image.DecompressionBombError) as exc:
            raise InputError(f"cannot decode image: {exc}", str(path)) from exc
        finally:
            Image.MAX_IMAGE_PIXELS = old


def _check_array(arr: NDArray[Any], where: str) -> NDArray[Any]:
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (2, 3, 4)):
        raise InputError(f"unsupported image shape {arr.shape} (expected HxW, HxWx3 or HxWx4)", where)
    if arr.shape[0] * arr.shape[1] == 0:
        raise InputError("image has no pixels", where)
    if arr.shape[0] * arr.shape[1] > MAX_PIXELS:
        raise InputError(f"image is above the {MAX_PIXELS / 1e6:.0f} MP cap", where)
    return arr


def _to_unit(arr: NDArray[Any]) -> NDArray[np.float64]:
    import numpy as np

    if arr.dtype == bool:
        return arr.astype(np.float64)
    if np.issubdtype(arr.dtype, np.integer):
        info = np.iinfo(arr.dtype)
        top = float(info.max)
        if arr.dtype in (np.int32, np.int64, np.uint32, np.uint64):
            top = 65535.0 if arr.max(initial=0) > 255 else 255.0
        return np.clip(arr.astype(np.float64) / top, 0.0, 1.0)
    out = arr.astype(np.float64)
    if not np.all(np.isfinite(out)):
        out = np.nan_to_num(out, nan=0.0, posinf=1.0, neginf=0.0)
    return np.clip(out, 0.0, 1.0)


def image_pixels(
    image: str | os.PathLike[str] | NDArray[Any], max_pixels: int = SAMPLE_PIXELS
) -> NDArray[np.float64]:
    """The stride-subsampled opaque pixels of an image as an (N, 3) sRGB array in [0, 1]."""
    import numpy as np

    where = "image"
    if isinstance(image, str | os.PathLike):
        where = os.fspath(image)
        arr = _load(image, target_pixels=max_pixels)
    else:
        arr = _check_array(np.asarray(image), where)
    h, w = arr.shape[:2]
    stride = max(1, math.ceil(math.sqrt(h * w / max_pixels)))
    if stride > 1:
        arr = arr[::stride, ::stride]
    px = _to_unit(arr)
    if px.ndim == 2:
        px = px[:, :, None]
    c = px.shape[2]
    if c in (2, 4):  # with alpha
        alpha = px[:, :, -1]
        px = px[:, :, :-1][alpha >= 0.5]
        if px.shape[0] == 0:
            raise InputError("every pixel is transparent (alpha < 0.5)", where)
    else:
        px = px.reshape(-1, c)
    if px.shape[1] == 1:
        px = np.repeat(px, 3, axis=1)
    return np.ascontiguousarray(px.reshape(-1, 3))


# ---------------------------------------------------------------------------- extraction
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
    import numpy as np

    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InputError(f"k must be a positive integer, got {k!r}", "k")
    rgb = image_pixels(image_or_path)
    x, w = _histogram(rgb)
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
        hit = extract_palette(text, k=k, seed=seed)
        if len(_CACHE) > 4096:
            _CACHE.clear()
        _CACHE[key] = hit
    return hit


# ---------------------------------------------------------------------------- distances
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
    """CIEDE2000 colour difference (colour-science)."""
    import colour
    import numpy as np

    return float(colour.delta_E(np.asarray(lab_a, float), np.asarray(lab_b, float), method="CIE 2000"))


def _cost_matrix(
    p: Palette, q: Palette, w: Sequence[float], hue: Hue, metric: Metric
) -> NDArray[np.float64]:
    import numpy as np

    if metric == "hsv":
        return np.array([[colour_distance(a.hsv, b.hsv, w, hue) for b in q.colours] for a in p.colours])
    if metric == "ciede2000":
        import colour

        la = np.array(p.lab, dtype=float)[:, None, :]
        lb = np.array(q.lab, dtype=float)[None, :, :]
        de = colour.delta_E(np.broadcast_to(la, (len(p), len(q), 3)),
                            np.broadcast_to(lb, (len(p), len(q), 3)), method="CIE 2000")
        return np.asarray((np.asarray(de) / 100.0) ** 2, dtype=float)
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


def hybrid_palette(p: Palette, q: Palette, *more: Palette, hue: Hue = "circular") -> Palette:
    """The paper's D(p, q) after matching: RMS of s and v, circular mean of hue.

    Colours are matched by optimal assignment on the HSV distance (every further palette is
    matched against ``p``). Per matched group: s = sqrt(mean s^2), v = sqrt(mean v^2) as
    printed, h = the saturation-weighted circular mean of the hues (``hue="linear"``: the
    RMS of h as printed), weight = the mean weight. RGB and CIELAB follow from the HSV.
    """
    import numpy as np
    from skimage.color import hsv2rgb

    groups: dict[int, list[Colour]] = {i: [c] for i, c in enumerate(p.colours)}
    extra: list[list[Colour]] = []
    for other in (q, *more):
        pairs = match_palettes(p, other, hue=hue)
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


# ---------------------------------------------------------------------------- templates
@dataclass(frozen=True)
class TemplateImage:
    house: str
    room_type: str
    path: str
    room_id: str = ""


@dataclass(frozen=True)
class TemplateLibrary:
    """Style templates grouped by house, each image tagged with a room type.

    Formats (:func:`load_templates`): Structured3D
    (``scene_<NNNNN>/2D_rendering/<room_id>/panorama/full/rgb_rawlight.png`` with the room
    types from ``scene_<NNNNN>/annotation_3d.json`` ``semantics``) or the simple layout
    ``<house>/<room_type>[_anything].png|jpg|...``.
    """

    root: str
    images: tuple[TemplateImage, ...]

    def houses(self) -> list[str]:
        return sorted({t.house for t in self.images})

    def of_type(self, room_type: str) -> list[TemplateImage]:
        return [t for t in self.images if t.room_type == room_type]

    def of_house(self, house: str) -> list[TemplateImage]:
        return [t for t in self.images if t.house == house]


def _type_from_stem(stem: str) -> str | None:
    from cpscene.vocab import normalise_room_type

    parts = stem.lower().replace("-", "_").replace(" ", "_").split("_")
    for n in range(len(parts), 0, -1):
        t = normalise_room_type("_".join(parts[:n]))
        if t is not None:
            return t
    return None


def load_templates(root: str | os.PathLike[str], lighting: str = "rawlight") -> TemplateLibrary:
    """Scan a template library folder (Structured3D or the simple layout)."""
    from cpscene.vocab import normalise_room_type

    base = Path(root)
    if not base.is_dir():
        raise InputError("template library folder not found", str(base))
    images: list[TemplateImage] = []
    scenes = [base] if (base / "2D_rendering").is_dir() else sorted(
        d for d in base.iterdir() if d.is_dir() and (d / "2D_rendering").is_dir()
    )
    for scene in scenes:
        ann = scene / "annotation_3d.json"
        types: dict[str, str] = {}
        if ann.is_file():
            try:
                data = json.loads(ann.read_text(encoding="utf-8"))
                for sem in data.get("semantics", []):
                    t = normalise_room_type(str(sem.get("type", "")))
                    if t is not None:
                        types[str(sem.get("ID"))] = t
            except (OSError, ValueError, AttributeError) as exc:
                raise InputError(f"cannot read Structured3D annotation: {exc}", str(ann)) from exc
        else:
            logger.warning("%s: no annotation_3d.json, room types unknown; scene skipped", scene)
            continue
        for room_dir in sorted((scene / "2D_rendering").iterdir()):
            t = types.get(room_dir.name)
            if t is None:
                continue
            for setting in ("full", "simple", "empty"):
                img = room_dir / "panorama" / setting / f"rgb_{lighting}.png"
                if img.is_file():
                    images.append(TemplateImage(scene.name, t, str(img), room_dir.name))
                    break
    if not scenes:
        for house in sorted(d for d in base.iterdir() if d.is_dir()):
            for f in sorted(house.iterdir()):
                if f.is_file() and f.suffix.lower() in IMAGE_SUFFIXES:
                    t = _type_from_stem(f.stem)
                    if t is None:
                        logger.warning("%s: file name names no known room type; skipped", f)
                        continue
                    images.append(TemplateImage(house.name, t, str(f)))
    if not images:
        raise InputError(
            "no template images found (expected Structured3D scene_* folders or "
            "<house>/<room_type>*.png|jpg)",
            str(base),
        )
    return TemplateLibrary(str(base), tuple(images))


@dataclass(frozen=True)
class TemplateMatch:
    house: str
    query_type: str | None
    image: str
    distance: float
    palettes: Mapping[str, Palette]


def match_template(
    library: TemplateLibrary,
    query: Palette,
    room_type: str | None = None,
    k: int = 5,
    **distance: Any,
) -> TemplateMatch:
    """The template house whose ``room_type`` image is closest to ``query`` (palette distance).

    ``room_type=None`` compares against every image. The result carries one palette per room
    type of that house (several images of one type are merged with :func:`hybrid_palette`).
    """
    cands = library.of_type(room_type) if room_type else list(library.images)
    if not cands:
        raise InputError(f"the template library has no {room_type} image", library.root)
    scored = sorted(
        (palette_distance(query, palette_of(t.path, k), **distance), t.house, t.path) for t in cands
    )
    dist, house, image = scored[0]
    by_type: dict[str, list[Palette]] = {}
    for t in library.of_house(house):
        by_type.setdefault(t.room_type, []).append(palette_of(t.path, k))
    palettes = {
        rt: ps[0] if len(ps) == 1 else hybrid_palette(ps[0], ps[1], *ps[2:])
        for rt, ps in by_type.items()
    }
    if room_type is not None:
        palettes[room_type] = query  # the user's own image stands for its room type
    return TemplateMatch(house, room_type, image, float(dist), palettes)


# ---------------------------------------------------------------------------- style spec
@dataclass(frozen=True)
class StyleSpec:
    """Where the target palettes come from.

    - ``image``: one image for the whole house (path or ``sample:NAME``);
    - ``rooms``: room id or room type -> image (room ids win over types);
    - ``templates``: a template library folder; with ``query_type`` (the room type the
      user's image shows; default: the type of the first room with its own style, else any
      type), the closest template house supplies the other room types' palettes;
    - ``palette``: an explicit palette used where nothing more specific applies.
    """

    image: str | None = None
    rooms: Mapping[str, str] = field(default_factory=dict)
    templates: str | None = None
    query_type: str | None = None
    palette: Palette | None = None
    k: int = 5

    @classmethod
    def parse(cls, value: Any, where: str = "style") -> StyleSpec:
        """From None, a StyleSpec, an image spec string, a list of [r, g, b] (0-255), or a
        mapping with keys ``image``, ``rooms``, ``templates``, ``query_type``, ``palette``, ``k``."""
        if value is None:
            return cls()
        if isinstance(value, StyleSpec):
            return value
        if isinstance(value, Palette):
            return cls(palette=value)
        if isinstance(value, str | os.PathLike):
            text = os.fspath(value)
            if not text.startswith(SAMPLE_PREFIX) and Path(text).is_dir():
                return cls(templates=text)
            return cls(image=text)
        if isinstance(value, list | tuple):
            return cls(palette=_explicit(value, where))
        if not isinstance(value, Mapping):
            raise InputError(f"a style is an image, a palette or a table, got {type(value).__name__}", where)
        allowed = {"image", "rooms", "templates", "query_type", "palette", "k"}
        unknown = set(value) - allowed
        if unknown:
            raise InputError(f"unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}", where)
        rooms = value.get("rooms") or {}
        if not isinstance(rooms, Mapping) or not all(isinstance(v, str) for v in rooms.values()):
            raise InputError("'rooms' maps room ids or room types to image paths", f"{where}.rooms")
        k = value.get("k", 5)
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise InputError("k must be a positive integer", f"{where}.k")
        for key in ("image", "templates", "query_type"):
            if value.get(key) is not None and not isinstance(value[key], str):
                raise InputError(f"'{key}' must be a string", f"{where}.{key}")
        qt = value.get("query_type")
        if qt is not None:
            qt = _room_type(qt, f"{where}.query_type")
        pal = value.get("palette")
        return cls(
            image=value.get("image"),
            rooms=dict(rooms),
            templates=value.get("templates"),
            query_type=qt,
            palette=_explicit(pal, f"{where}.palette") if pal is not None else None,
            k=k,
        )


def _explicit(value: Any, where: str) -> Palette:
    if isinstance(value, Mapping):
        return Palette.from_json_dict(value)
    try:
        return palette_from_rgb255(value)
    except InputError as exc:
        raise InputError(str(exc), where) from exc


def _room_type(name: str, where: str) -> str:
    from cpscene.vocab import ROOM_TYPES, normalise_room_type

    t = normalise_room_type(name)
    if t is None:
        raise InputError(f"unknown room type {name!r}; known: {', '.join(ROOM_TYPES)}", where)
    return t


def target_palettes(house: House, style: Any = None) -> dict[str, Palette]:
    """One target palette per room id.

    Per room, the first that applies: the room's own ``style``; ``style.rooms[room id]``;
    else per label: ``style.rooms[type]``, the matched template house's palette of that type,
    the house image (``style.image`` or ``house.style``), the explicit ``style.palette``.
    A room with several labels and no own reference gets the hybrid D of its labels'
    palettes. Raises :class:`InputError` when a room has no reference at all.
    """
    spec = StyleSpec.parse(style)
    k = spec.k
    room_ids = {r.id for r in house.rooms}
    type_images: dict[str, str] = {}
    for key, img in spec.rooms.items():
        if key in room_ids:
            continue
        type_images[_room_type(key, f"style.rooms.{key}")] = img

    def own(room: Room) -> str | None:
        return room.style or spec.rooms.get(room.id)

    house_image = spec.image or house.style
    house_palette = palette_of(house_image, k) if house_image else spec.palette

    by_type: dict[str, Palette] = {t: palette_of(img, k) for t, img in type_images.items()}
    if spec.templates:
        library = load_templates(spec.templates)
        query_type = spec.query_type
        query: Palette | None = None
        if query_type is not None and query_type in by_type:
            query = by_type[query_type]
        if query is None:
            for room in house.rooms:
                ref = own(room)
                if ref and len(room.labels) == 1 and (query_type in (None, room.labels[0])):
                    query, query_type = palette_of(ref, k), room.labels[0]
                    break
        if query is None and type_images and query_type is None:
            query_type = sorted(type_images)[0]
            query = by_type[query_type]
        if query is None and house_palette is not None:
            query = house_palette
        if query is None:
            raise InputError("a template library needs a query image (style.image, a room style "
                             "or style.rooms)", "style.templates")
        m = match_template(library, query, query_type, k)
        logger.info("style template: house %s (distance %.4f to %s)", m.house, m.distance, m.image)
        for t, p in m.palettes.items():
            by_type.setdefault(t, p)

    out: dict[str, Palette] = {}
    for room in house.rooms:
        ref = own(room)
        if ref:
            out[room.id] = palette_of(ref, k)
            continue
        label_palettes = []
        for label in room.labels:
            lp = by_type.get(label, house_palette)
            if lp is None:
                raise InputError(
                    f"room {room.id!r} ({label}) has no style reference: give the room a style, "
                    "style.rooms, a house image, a template library or a palette",
                    f"rooms.{room.id}",
                )
            label_palettes.append(lp)
        out[room.id] = (
            label_palettes[0]
            if len(label_palettes) == 1
            else hybrid_palette(label_palettes[0], label_palettes[1], *label_palettes[2:])
        )
    return out


#: the name the architecture document uses for the result of :func:`target_palettes`.
TargetPalettes = dict[str, Palette]

__all__ = [
    "MAX_PIXELS",
    "SAMPLE_PIXELS",
    "Palette",
    "StyleSpec",
    "TargetPalettes",
    "TemplateImage",
    "TemplateLibrary",
    "TemplateMatch",
    "ciede2000",
    "colour_distance",
    "extract_palette",
    "hybrid_palette",
    "image_pixels",
    "load_image",
    "load_templates",
    "make_colour",
    "match_palettes",
    "match_template",
    "palette_distance",
    "palette_from_rgb",
    "palette_from_rgb255",
    "palette_of",
    "target_palettes",
]
