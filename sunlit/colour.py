"""Colour maths shared by every layer: the sRGB transfer functions,
luminance (SPEC "Colour and images": all computation is in linear RGB), and
the pixels of an 8-bit photo whose ratios can be measured (:func:`ratio_mask`:
neither clipped nor near-black; issue 27 item 4).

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


#: An 8-bit channel at or above this code is clipped or on the shoulder of the camera's curve (JPEG
#: ringing spreads 255 a few codes down): its ratio to anything is a lower bound, not a measurement.
SATURATED_CODE = 250
#: An 8-bit channel at or below this code is in the noise and quantisation floor: one code step there is
#: 10% of the value (sRGB's linear toe ends at code 10.3), so a ratio to it is not a measurement.
DARK_CODE = 10


def ratio_mask(image, saturated_code: float = SATURATED_CODE, dark_code: float = DARK_CODE,
               per_channel: bool = False):
    """The pixels whose ratios can be measured: every channel strictly between the near-black and the
    saturated codes.

    Parameters
    ----------
    image : (H, W, 3) linear photo (SPEC: decoded from sRGB, so 8-bit code ``c`` is ``srgb_to_linear(c / 255)``)
    saturated_code, dark_code : float
        The 8-bit codes (:data:`SATURATED_CODE`, :data:`DARK_CODE`); a channel at or above the first, or at or
        below the second, leaves its pixel out.
    per_channel : bool
        Each channel's own mask instead, (H, W, 3): a pixel clipped in red still measures green and blue.

    Returns
    -------
    (H, W) bool, or (H, W, 3) with ``per_channel``
        False also where a channel is not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from sunlit.colour import srgb_to_linear
    >>> px = srgb_to_linear(np.array([[[0.5, 0.5, 0.5], [1.0, 0.5, 0.5], [0.5, 0.5, 0.02]]]))
    >>> ratio_mask(px).tolist()
    [[True, False, False]]
    """
    img = np.asarray(image, np.float32)[..., :3]
    hi = float(srgb_to_linear(saturated_code / 255.0))
    lo = float(srgb_to_linear(dark_code / 255.0))
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(img) & (img < hi) & (img > lo)
    return ok if per_channel else ok.all(axis=2)


def channel_mask(image, ldr: bool = True):
    """Per channel, where a ratio of ``image`` can be measured: :func:`ratio_mask` per channel for an 8-bit
    photo (``ldr``), else (an EXR: nothing clipped, no 8-bit floor) where the channel is finite and positive.

    Returns
    -------
    (H, W, 3) bool
    """
    img = np.asarray(image, np.float32)[..., :3]
    if ldr:
        return ratio_mask(img, per_channel=True)
    with np.errstate(invalid="ignore"):
        return np.isfinite(img) & (img > 0)


__all__ = ["DARK_CODE", "LUMA", "SATURATED_CODE", "channel_mask", "linear_to_srgb", "luminance", "ratio_mask",
           "srgb_to_linear"]
