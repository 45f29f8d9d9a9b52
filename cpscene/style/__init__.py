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

The package's modules: :mod:`~cpscene.style.palette` (``Palette``, ``make_colour``,
``palette_from_rgb*``), :mod:`~cpscene.style.image` (decoding, ``sample:`` specs, the pixel
cap), :mod:`~cpscene.style.extract` (the extraction above, ``palette_of``),
:mod:`~cpscene.style.distance` (colour distances, matching, M and D),
:mod:`~cpscene.style.templates` (template libraries and matching) and
:mod:`~cpscene.style.targets` (``StyleSpec``, ``target_palettes``). Every name is importable
from ``cpscene.style``; patch a constant such as ``MAX_PIXELS`` in the module that uses it.
"""

from __future__ import annotations

from cpscene.style.distance import Hue as Hue
from cpscene.style.distance import Matching as Matching
from cpscene.style.distance import Metric as Metric
from cpscene.style.distance import (
    ciede2000,
    ciede2000_array,
    colour_distance,
    hybrid_palette,
    match_palettes,
    palette_distance,
)
from cpscene.style.extract import BINS as BINS
from cpscene.style.extract import CHANG_SIGMA as CHANG_SIGMA
from cpscene.style.extract import MAX_ITER as MAX_ITER
from cpscene.style.extract import N_RESTARTS as N_RESTARTS
from cpscene.style.extract import WEISZFELD_STEPS as WEISZFELD_STEPS
from cpscene.style.extract import extract_palette, palette_of
from cpscene.style.image import IMAGE_SUFFIXES as IMAGE_SUFFIXES
from cpscene.style.image import MAX_PIXELS, SAMPLE_PIXELS, image_pixels, load_image
from cpscene.style.image import SAMPLE_PREFIX as SAMPLE_PREFIX
from cpscene.style.image import _sample_names as _sample_names  # cpscene.service.request
from cpscene.style.palette import Palette, make_colour, palette_from_rgb, palette_from_rgb255
from cpscene.style.targets import (
    StyleSpec,
    TargetPalettes,
    target_palettes,
    target_palettes_with_sources,
)
from cpscene.style.templates import (
    TemplateImage,
    TemplateLibrary,
    TemplateMatch,
    load_templates,
    match_template,
)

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
    "ciede2000_array",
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
    "target_palettes_with_sources",
]
