"""Palettes: :class:`Palette`, colours from sRGB (:func:`make_colour`) and explicit palettes."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from cpscene.errors import InputError
from cpscene.problem import Colour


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
