"""Colour maths shared by every layer: the sRGB transfer functions and
luminance (SPEC "Colour and images": all computation is in linear RGB).

These are pure functions on arrays; the image readers and writers in
:mod:`sunlit.io.images` use them, and so do the estimators that need an
sRGB-encoded or a luminance view of a linear image.
"""
from __future__ import annotations

import numpy as np

#: Rec. 709 / sRGB luminance weights of linear R, G, B.
LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)


def _as_float(x) -> np.ndarray:
    x = np.asarray(x)
    if not np.issubdtype(x.dtype, np.floating):
        x = x.astype(np.float32)
    return x


def srgb_to_linear(x) -> np.ndarray:
    """sRGB EOTF: encoded value in [0, 1] -> linear value.

    Parameters
    ----------
    x : array_like
        sRGB-encoded values (scale 8-bit codes by 1/255 first). A float
        dtype is kept (float32 stays float32); other input becomes float32.

    Returns
    -------
    ndarray
        ``L = V / 12.92`` for ``V <= 0.04045``, else
        ``((V + 0.055) / 1.055) ** 2.4``; values outside [0, 1] follow the
        same curve, mirrored for negatives (``f(-V) = -f(V)``).

    References
    ----------
    IEC 61966-2-1:1999, the sRGB standard.

    Examples
    --------
    >>> float(srgb_to_linear(0.04045)) == 0.04045 / 12.92
    True
    """
    v = _as_float(x)
    t = v.dtype.type
    a = np.abs(v)
    out = np.where(a <= t(0.04045), a / t(12.92), ((a + t(0.055)) / t(1.055)) ** t(2.4))
    return np.copysign(out, v).astype(v.dtype, copy=False)


def linear_to_srgb(x) -> np.ndarray:
    """sRGB OETF: linear value -> encoded value (inverse of :func:`srgb_to_linear`).

    Parameters
    ----------
    x : array_like
        Linear values; no clipping (values above 1 follow the curve,
        negatives are mirrored).

    Returns
    -------
    ndarray
        ``V = 12.92 L`` for ``L <= 0.0031308``, else ``1.055 L ** (1/2.4) - 0.055``.

    References
    ----------
    IEC 61966-2-1:1999, the sRGB standard.

    Examples
    --------
    >>> round(float(linear_to_srgb(0.5)), 6)
    0.735357
    """
    lin = _as_float(x)
    t = lin.dtype.type
    a = np.abs(lin)
    out = np.where(a <= t(0.0031308), a * t(12.92), t(1.055) * a ** t(1.0 / 2.4) - t(0.055))
    return np.copysign(out, lin).astype(lin.dtype, copy=False)


def luminance(rgb) -> np.ndarray:
    """Relative luminance ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` of linear RGB.

    Parameters
    ----------
    rgb : array_like, shape (..., C)
        Linear colour; with C >= 3 the first three channels are weighted by
        :data:`LUMA`, with C < 3 the first channel is returned. A 2-D array
        is taken as luminance already and returned as float32.

    Returns
    -------
    ndarray, float32, shape (...)

    References
    ----------
    ITU-R BT.709-6, the luminance coefficients of the sRGB primaries.
    """
    a = np.asarray(rgb, np.float32)
    return a if a.ndim == 2 else (a[..., :3] @ LUMA if a.shape[-1] >= 3 else a[..., 0])


__all__ = ["LUMA", "linear_to_srgb", "luminance", "srgb_to_linear"]
