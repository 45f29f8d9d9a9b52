"""Benchmark cpscene's palette extraction against Pylette and colorthief (not a test).

Run: ``python docs/bench_palette.py [--large-mp 12] [--repeat 3]``

For each image (scikit-image photos plus a synthetic large image: ``coffee`` upscaled
bilinearly to at least ``--large-mp`` megapixels and saved as PNG in a temporary folder),
every extractor runs from the same file path with k = 5 (so decoding counts for everyone).
Time: the best of ``--repeat`` runs (wall clock). Error: the mean CIEDE2000 from each pixel of
a fixed evaluation subsample (a stride sample of ~100k pixels) to its nearest palette colour.
Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import colour
import numpy as np
from skimage import data as skdata
from skimage import io as skio
from skimage.color import rgb2lab
from skimage.transform import resize

from cpscene.style import extract_palette

PHOTOS = ("coffee", "astronaut", "chelsea", "rocket", "cat", "immunohistochemistry",
          "hubble_deep_field", "colorwheel")


def ours(path: str) -> np.ndarray:
    return np.array([c.rgb for c in extract_palette(path, k=5).colours])


def pylette(path: str) -> np.ndarray:
    from pylette import extract_colors

    pal = extract_colors(path, palette_size=5)
    return np.array([c.rgb for c in pal.colors], dtype=float) / 255.0


def colorthief(path: str) -> np.ndarray:
    from colorthief import ColorThief

    # get_palette(color_count=5) can return 4-6 colours (MMCQ quirk); keep the first 5
    pal = ColorThief(path).get_palette(color_count=5, quality=10)[:5]
    return np.array(pal, dtype=float) / 255.0


def eval_lab(path: str, n: int = 100_000) -> np.ndarray:
    img = skio.imread(path)[:, :, :3]
    stride = max(1, math.ceil(math.sqrt(img.shape[0] * img.shape[1] / n)))
    sub = img[::stride, ::stride].reshape(-1, 3).astype(float) / 255.0
    return rgb2lab(sub.reshape(-1, 1, 3)).reshape(-1, 3)


def error(lab: np.ndarray, rgb_palette: np.ndarray) -> float:
    pal = rgb2lab(np.clip(rgb_palette, 0, 1).reshape(-1, 1, 3)).reshape(-1, 3)
    de = np.stack([colour.delta_E(lab, np.broadcast_to(c, lab.shape), method="CIE 2000") for c in pal])
    return float(de.min(axis=0).mean())


def timed(fn: Callable[[str], np.ndarray], path: str, repeat: int) -> tuple[float, np.ndarray]:
    best = math.inf
    out = np.zeros((0, 3))
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn(path)
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--large-mp", type=float, default=12.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    methods = {"cpscene": ours, "Pylette": pylette, "colorthief": colorthief}
    with tempfile.TemporaryDirectory() as tmp:
        images: list[tuple[str, str]] = []
        for name in PHOTOS:
            p = Path(tmp) / f"{name}.png"
            skio.imsave(p, getattr(skdata, name)()[:, :, :3], check_contrast=False)
            images.append((name, str(p)))
        base = skdata.coffee()
        scale = math.sqrt(args.large_mp * 1e6 / (base.shape[0] * base.shape[1]))
        h, w = math.ceil(base.shape[0] * scale), math.ceil(base.shape[1] * scale)
        big = (resize(base, (h, w), order=1, anti_aliasing=False) * 255).round().astype(np.uint8)
        p = Path(tmp) / "coffee_large.png"
        skio.imsave(p, big, check_contrast=False)
        images.append((f"coffee upscaled {w}x{h} ({w * h / 1e6:.1f} MP)", str(p)))

        rows = []
        totals = {m: [0.0, 0.0] for m in methods}
        for name, path in images:
            lab = eval_lab(path)
            row = [name]
            for m, fn in methods.items():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    t, pal = timed(fn, path, args.repeat if "MP" not in name else 1)
                e = error(lab, pal)
                totals[m][0] += t
                totals[m][1] += e
                row.append(f"{e:.2f} / {t * 1000:.0f} ms")
            rows.append(row)
        n = len(images)
        rows.append(["**mean**"] + [f"**{totals[m][1] / n:.2f} / {totals[m][0] / n * 1000:.0f} ms**" for m in methods])
    print("| image | " + " | ".join(f"{m} (error / time)" for m in methods) + " |")
    print("|---|" + "---|" * len(methods))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    ours_e, ours_t = totals["cpscene"][1], totals["cpscene"][0]
    for m in ("Pylette", "colorthief"):
        print(f"\ncpscene / {m}: error ratio {ours_e / totals[m][1]:.2f}, time ratio {ours_t / totals[m][0]:.2f}")


if __name__ == "__main__":
    main()
