"""The sun from an environment map: its brightest direction (projective-shading paper §3.1.2,
the initial direction v', from an envmap estimated as Li et al.'s is).

A *given* envmap (a light probe) is not an estimate: the insertion methods find its sun's disk
with the light detector, take it out and use its direction as measured
(:mod:`sunlit.estimation.probe_sun`, :mod:`sunlit.lighting.sources.sun_disk`), and hand the
estimators no envmap; :func:`from_envmap` answers for callers that give it one."""
from __future__ import annotations

import cv2
import numpy as np

from sunlit.colour import luminance
from sunlit.lighting.envmap.equirect import equirect_directions, equirect_solid_angle
from sunlit.lighting.sun.evidence import SunEvidence
from sunlit.lighting.sun.result import SunResult


def sun_from_envmap(env, blur_deg: float = 0.5, min_peak: float = 50.0, max_sr: float = 0.01):
    """The brightest direction of an equirect envmap (SPEC axes), after a small
    Gaussian blur so a single hot pixel does not decide; None when the map
    shows no sun: a blurred peak below ``min_peak`` x the mean, or a bright
    region (above half the peak) larger than ``max_sr`` steradians (a window
    of sky, e.g. in a rendered envmap where the sun lamp is invisible to
    camera rays).

    Parameters
    ----------
    env : (H, W, C) or (H, W) array
        Equirectangular radiance (longitude ``phi = atan2(x, z)``, latitude ``theta = asin(-y)``, top row =
        up); its luminance is searched.
    blur_deg : float
        Gaussian sigma in degrees of longitude (at least 0.5 px); the blur wraps around in longitude.
    min_peak : float
        Least blurred peak, as a multiple of the map's (unblurred) mean luminance.
    max_sr : float
        Largest solid angle, in steradians, of the pixels brighter than half the blurred peak.

    Returns
    -------
    (3,) float64 or None
        Unit direction towards the sun through the centre of the peak pixel, camera space (OpenCV axes).

    References
    ----------
    Projective-shading paper, §3.1.2 (the envmap's brightest pixel as the initial direction v').
    """
    e = luminance(np.asarray(env, np.float32))
    h, w = e.shape
    sigma = max(0.5, blur_deg / 360.0 * w)
    pad = int(np.ceil(3 * sigma))
    wrapped = np.concatenate([e[:, -pad:], e, e[:, :pad]], axis=1)
    b = cv2.GaussianBlur(wrapped, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)[:, pad:pad + w]
    r, c = np.unravel_index(int(np.argmax(b)), b.shape)
    if b[r, c] < min_peak * max(float(e.mean()), 1e-12):
        return None
    if equirect_solid_angle(w, h)[b > 0.5 * b[r, c]].sum() > max_sr:
        return None
    return equirect_directions(w, h)[r, c].astype(np.float64)


def from_envmap(ev: SunEvidence) -> SunResult:
    """The paper's initial direction: the envmap's brightest direction.

    Parameters
    ----------
    ev : SunEvidence
        Reads ``envmap``.

    Returns
    -------
    SunResult
        ``source`` ``"envmap brightest direction"``, no rival, confidence 1 (the map shows the sun);
        no direction without an envmap, or with a note when the map shows no sun.

    References
    ----------
    Projective-shading paper, §3.1.2 (:func:`sun_from_envmap`).
    """
    if ev.envmap is None:
        return SunResult.nothing()
    v = sun_from_envmap(ev.envmap)
    if v is None:
        return SunResult.nothing("the envmap shows no sun (no small peak 50x its mean)")
    return SunResult(v, "envmap brightest direction", rivals=(), confidence=1.0)


__all__ = ["from_envmap", "sun_from_envmap"]
