"""The sun-occlusion coefficient ``s_sun`` (outdoor paper Eq. 12) as a
shadow matte: the photo is the shadow-free image (foreground) over the
shadow image (background), so Levin et al.'s closed-form matting
(``pymatting``) of a trimap gives ``s_sun`` in [0, 1].

- ``read_scribbles``        a scribble image (any non-black pixel marks)
- ``trimap_from_scribbles`` sun scribbles 1, shadow scribbles 0, the rest unknown
- ``auto_trimap``           without scribbles: two light levels >= 2x apart
                            per surface, in the photo's luminance (or a
                            first Retinex shading); the paper notes automatic
                            matting is less stable than scribbles
- ``shadow_matte``          the matte (``sunlit.lighting.decomposition.sun_matte``)
"""
from __future__ import annotations

import cv2
import numpy as np

from sunlit.errors import InputFileError, ParameterError
from sunlit.lighting.decomposition import (_resize, _work_size, retinex_log_shading, shadow_trimap,
                                           sun_matte)
from sunlit.lighting.sun_estimation import luminance


def read_scribbles(path, shape) -> np.ndarray:
    """(H, W) bool of the marked pixels of a scribble image the photo's size."""
    from sunlit.io.images import read_image
    img = read_image(path, linear=False)
    if img.shape[:2] != tuple(shape[:2]):
        raise InputFileError(f"{path}: is {img.shape[1]}x{img.shape[0]}, the photo {shape[1]}x{shape[0]}; "
                             "draw the scribbles on an image the photo's size")
    return img.max(axis=2) > 0.5


def trimap_from_scribbles(sun, shadow) -> np.ndarray:
    sun, shadow = np.asarray(sun, bool), np.asarray(shadow, bool)
    if (sun & shadow).any():
        raise ParameterError("a pixel is marked both sunlit and shadowed; the scribbles must not overlap")
    if not sun.any() or not shadow.any():
        raise ParameterError("the shadow matte needs both sunlit and shadowed scribbles "
                             "(--sun-scribbles and --shadow-scribbles)")
    tri = np.full(sun.shape, 0.5, np.float32)
    tri[sun], tri[shadow] = 1.0, 0.0
    return tri


def auto_trimap(image, labels=None, max_width: int = 512, min_fraction: float = 0.005,
                cue: str = "luminance", median_px: int = 3, erode_px: int = 1):
    """An automatic trimap, or None when no two light levels are found.

    ``cue`` "luminance": two light levels >= 2x apart in the photo's own log
    luminance (median-filtered), per surface - outdoors the sun/shadow
    contrast (4-13x on the benchmark) dwarfs most ground texture, and a
    shadow edge also changes colour (warm sun, blue sky), which Retinex takes
    for a reflectance edge; "retinex": on a first Retinex shading (the indoor
    decomposition's cue), which keeps achromatic texture such as grey
    paving as shading. Either falls back to the other when it finds nothing.
    ``min_fraction``: the least share of a surface either light level must
    cover (0.5%: a single pole's shadow on open ground; the indoor
    decomposition asks for 2%). ``median_px`` 3 and ``erode_px`` 1 (the
    indoor decomposition: 5 and 3) keep the lit gaps of a fence's shadow,
    a few pixels wide, in the trimap: with 5 and 3 a slatted shadow was matted
    as one dark block on the benchmark (an object in it came out unlit)."""
    if cue not in ("luminance", "retinex"):
        raise ParameterError(f"cue must be 'luminance' or 'retinex', got {cue!r}")
    img = np.asarray(image, np.float32)
    h, w = img.shape[:2]
    labels = np.zeros((h, w), np.int32) if labels is None else labels

    def by_luminance():
        return shadow_trimap(np.log(np.maximum(luminance(img), 1e-5)), labels, min_fraction=min_fraction,
                             constrained=True, median_px=median_px, erode_px=erode_px)

    def by_retinex():
        log_s = retinex_log_shading(_resize(img, _work_size(img.shape, max_width)))
        return shadow_trimap(_resize(log_s, (w, h), cv2.INTER_LINEAR), labels, min_fraction=min_fraction,
                             constrained=True, median_px=median_px, erode_px=erode_px)
    first, second = (by_luminance, by_retinex) if cue == "luminance" else (by_retinex, by_luminance)
    tri = first()
    return tri if tri is not None else second()


def shadow_matte(image, trimap, max_width: int = 512) -> np.ndarray:
    """``s_sun`` (H, W) in [0, 1] from a trimap (1 sun, 0 shadow, 0.5 unknown)."""
    return sun_matte(image, np.asarray(trimap, np.float32), max_width=max_width)


__all__ = ["read_scribbles", "trimap_from_scribbles", "auto_trimap", "shadow_matte"]
