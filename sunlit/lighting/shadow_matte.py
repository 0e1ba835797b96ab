"""The sun-occlusion coefficient ``s_sun`` (outdoor paper Eq. 12) as a
shadow matte: the photo is the shadow-free image (foreground) over the
shadow image (background), so Levin et al.'s closed-form matting
(``pymatting``) of a trimap gives ``s_sun`` in [0, 1].

- ``read_scribbles``        a scribble image (any non-black pixel marks)
- ``trimap_from_scribbles`` sun scribbles 1, shadow scribbles 0, the rest unknown
- ``auto_trimap``           without scribbles: the sun matte decomposition's
                            trimap (two light levels >= 2x apart on a first
                            Retinex shading, else on the photo's luminance;
                            the paper notes automatic matting is less stable
                            than scribbles)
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


def auto_trimap(image, labels=None, max_width: int = 512):
    """An automatic trimap, or None when no two light levels are found."""
    img = np.asarray(image, np.float32)
    h, w = img.shape[:2]
    labels = np.zeros((h, w), np.int32) if labels is None else labels
    log_s = retinex_log_shading(_resize(img, _work_size(img.shape, max_width)))
    tri = shadow_trimap(_resize(log_s, (w, h), cv2.INTER_LINEAR), labels)
    if tri is None:
        # outdoors the shadow edge also changes colour (blue sky vs warm sun), so
        # Retinex may take it for a reflectance edge: try the photo's own luminance
        tri = shadow_trimap(np.log(np.maximum(luminance(img), 1e-5)), labels)
    return tri


def shadow_matte(image, trimap, max_width: int = 512) -> np.ndarray:
    """``s_sun`` (H, W) in [0, 1] from a trimap (1 sun, 0 shadow, 0.5 unknown)."""
    return sun_matte(image, np.asarray(trimap, np.float32), max_width=max_width)


__all__ = ["read_scribbles", "trimap_from_scribbles", "auto_trimap", "shadow_matte"]
