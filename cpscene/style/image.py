"""Images: decoding a path or ``sample:NAME``, the pixel cap, the stride subsample."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cpscene.errors import InputError

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


#: images above this many pixels are refused (checked from the header before decoding).
MAX_PIXELS = 200_000_000
#: the stride subsample keeps at most this many pixels.
SAMPLE_PIXELS = 262_144


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".gif")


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
    """Decode with PIL; None when PIL cannot (skimage is tried next).

    Pillow's own decompression-bomb limit (about 179 MP, checked when the file is opened) is
    raised to cpscene's :data:`MAX_PIXELS` for the call, so cpscene's cap, with its message,
    is the one that applies; anything beyond even that is an :class:`InputError` too."""
    import warnings

    from PIL import Image

    old = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = MAX_PIXELS + 1
    try:
        with warnings.catch_warnings():  # Pillow warns between its limit and twice it: cpscene's cap decides
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            return _load_pil_capped(path, target_pixels)
    except Image.DecompressionBombError as exc:
        raise InputError(f"image is above the {MAX_PIXELS / 1e6:.0f} MP cap ({exc}); downscale it first",
                         str(path)) from exc
    finally:
        Image.MAX_IMAGE_PIXELS = old


def _load_pil_capped(path: Path, target_pixels: int | None) -> NDArray[Any] | None:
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
        try:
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
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot decode image: {exc}", str(path)) from exc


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
