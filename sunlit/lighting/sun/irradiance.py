"""The sun's strength from the shading on both sides of its shadows' boundary."""
from __future__ import annotations

import cv2
import numpy as np

from sunlit.geometry.directions import normalize
from sunlit.lighting.sun.regions import SunlitRegions, boundary_band


def sun_irradiance_from_shading(shading, normal, regions: SunlitRegions | None, receiver, v,
                                band_frac: float = 0.03):
    """The sun's irradiance on a surface facing it (lighting.json's ``sun_irradiance``, SPEC units) from
    the shading: ``pi (S_lit - S_shadow) / (n . v)`` per channel, the medians of the receiver's sunlit
    and shadowed pixels within ``band_frac`` of the width of the sunlit region's boundary (where the
    light from everything else is the same on both sides; SPEC: shading is irradiance / pi), leaving out
    the pixels the photo clipped or left near-black (``regions.usable``).

    Returns
    -------
    (3,) float64 or None
        None without regions, with fewer than 20 pixels on either side, or when ``n . v < 0.05``.
    """
    if regions is None:
        return None
    rec = receiver if receiver is not None else np.ones(regions.lit.shape, bool)
    lit_u8 = (regions.lit & rec).astype(np.uint8)
    eroded, dilated = boundary_band(lit_u8, band_frac)
    # inside the lit region but not at its edge (the penumbra: 2 px), and just outside it
    disc5 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    lit = (cv2.erode(lit_u8, disc5) > 0) & ~eroded
    shadow = regions.shadow & rec & dilated & ~(cv2.dilate(lit_u8, disc5) > 0)
    if regions.usable is not None:           # clipped or near-black in the photo: no ratio (response.ratio_mask)
        lit, shadow = lit & regions.usable, shadow & regions.usable
    if lit.sum() < 20 or shadow.sum() < 20:
        return None
    S = np.asarray(shading, np.float64)[..., :3]
    cos = float(np.median(np.asarray(normal, np.float64)[lit] @ normalize(v)))
    if cos < 0.05:
        return None
    return np.pi * (np.median(S[lit], axis=0) - np.median(S[shadow], axis=0)) / cos


__all__ = ["sun_irradiance_from_shading"]
