"""Sunlit and shadowed pixels (projective-shading paper §3.1.2: "the shading is thresholded into
sunlight and shadow regions"), and the places near them that the estimators look at.

- :func:`sunlit_mask`      Otsu's threshold on the log shading, chosen on the receiving plane;
- :func:`drop_material_patches`  "lit" patches whose outline the photo shows to be a material's edge
                           (issue 27 item 5), taken out of the sunlit class;
- :func:`near_point_mask`  the pixels near the insertion point;
- :func:`boundary_band`    the band along the sunlit region's boundary (where a direction's errors
                           show first, where the sun's irradiance is measured, where the photo's
                           estimate looks).

Pixels a camera clipped or left near-black (:func:`~sunlit.lighting.sun.response.ratio_mask`) take no part
in the threshold, the contrast, or the ratios and fits downstream (issue 27 item 4).

Choice the paper leaves open: the threshold is Otsu's on the log-luminance histogram of the shading of
the pixels with known geometry (log makes it independent of exposure; the shading, not the photo, makes
it independent of texture). If the two classes' mean shading differ by less than 1.5x there is no sunlit
region.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from sunlit.colour import channel_mask, luminance
from sunlit.lighting.sun.response import shadow_edge_test


@dataclass
class SunlitRegions:
    lit: np.ndarray          # H x W bool
    shadow: np.ndarray       # H x W bool
    threshold: float         # shading luminance at the split
    contrast: float          # mean lit / mean shadow shading
    usable: np.ndarray | None = None   # H x W bool: the photo's pixels a ratio may use (response.ratio_mask)

    @property
    def lit_usable(self) -> np.ndarray:
        """The sunlit pixels a ratio or a fit may use (neither clipped nor near-black in the photo)."""
        return self.lit if self.usable is None else self.lit & self.usable

    @property
    def shadow_usable(self) -> np.ndarray:
        """The shadowed pixels a ratio or a fit may use."""
        return self.shadow if self.usable is None else self.shadow & self.usable


def sunlit_mask(shading, valid=None, min_contrast: float = 1.5, region=None, usable=None) -> SunlitRegions | None:
    """Split pixels into sunlit and shadowed by Otsu's threshold on log shading.

    The threshold is chosen on ``region`` (the receiving plane, where the
    environment light varies least) when it has enough pixels, and applied
    everywhere. Returns None when there is no clear sunlit region (contrast
    < min_contrast).

    Parameters
    ----------
    shading : (H, W, 3) or (H, W) array, SPEC radiance units
        Its luminance is split; pixels of non-finite or non-positive luminance are in neither class.
    valid : (H, W) bool array, optional
        Pixels with known geometry (:func:`~sunlit.geometry.pixels.valid_geometry`); the others are in neither
        class.
    min_contrast : float
        Least ratio of the two classes' mean luminance.
    region : (H, W) bool array, optional
        Where the threshold is chosen and the contrast measured; used when it holds >= 200 usable pixels,
        else all usable pixels are.
    usable : (H, W) bool, optional
        The photo's pixels whose ratios can be measured (:func:`~sunlit.lighting.sun.response.ratio_mask`:
        neither clipped nor near-black). The threshold and the contrast are taken on them alone (when at
        least 200 remain where the threshold is chosen); every pixel is still classified (a clipped pixel
        is usually sunlit), and the mask is kept for the ratios and fits downstream
        (:attr:`SunlitRegions.lit_usable`).

    Returns
    -------
    SunlitRegions or None
        ``lit`` (luminance above the threshold) and ``shadow`` (at or below it), (H, W) bool; ``threshold``,
        a luminance of the shading; ``contrast``, mean lit / mean shadow luminance over the pixels the
        threshold was chosen on. None also when there are fewer than 50 usable pixels, the log luminance is
        flat, or either class has fewer than 20 of those pixels.

    Notes
    -----
    Otsu runs on a 256-bin histogram of log luminance between its 0.5th and 99.5th percentiles.

    References
    ----------
    Projective-shading paper, §3.1.2 (thresholding the shading into sunlight and shadow regions).
    """
    Y = luminance(shading)
    ok = np.isfinite(Y) & (Y > 0)
    if valid is not None:
        ok &= valid
    if ok.sum() < 50:
        return None
    pick = ok & region if region is not None and (ok & region).sum() >= 200 else ok
    if usable is not None and (pick & usable).sum() >= 200:
        pick = pick & usable
    logy = np.log(Y[pick])
    lo, hi = np.percentile(logy, [0.5, 99.5])
    if hi - lo < 1e-6:
        return None
    q = np.clip((logy - lo) / (hi - lo) * 255.0, 0, 255).astype(np.uint8)
    t, _ = cv2.threshold(q.reshape(-1, 1), 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    thr = float(np.exp(lo + (t + 0.5) / 255.0 * (hi - lo)))
    lit = ok & (thr < Y)
    shadow = ok & (thr >= Y)
    if (lit & pick).sum() < 20 or (shadow & pick).sum() < 20:
        return None
    contrast = float(Y[lit & pick].mean() / max(Y[shadow & pick].mean(), 1e-12))
    if contrast < min_contrast:
        return None
    return SunlitRegions(lit, shadow, thr, contrast, usable)


def drop_material_patches(regions: SunlitRegions, image, usable=None, min_pixels: int = 30, max_patches: int = 64,
                          approx_px: float = 2.0, min_piece_px: float = 8.0) -> tuple:
    """The sunlit regions without the "lit" patches the photo shows to be a material's (a pale tile, a paint
    line, a light stone), not the sun's: a patch goes when the straight pieces of its outline that
    :func:`~sunlit.lighting.sun.response.shadow_edge_test` measures are at least twice as long failing (a
    material edge) as passing (a shadow edge). Its pixels are then in neither class. The largest patch is
    never dropped: on the development set the one misjudged outline (a shadow lit warmer than its sun side,
    by bounced light) took the whole sunlit region, and the estimate with it; its edges still go through
    the shadow-edge test (:func:`~sunlit.lighting.sun.shadow_edges.shadow_edges`).

    Parameters
    ----------
    regions : SunlitRegions
    image : (H, W, 3) linear photo, of the regions' resolution
    usable : (H, W, 3) bool, optional
        Where the photo's channels can be measured (default :func:`~sunlit.colour.channel_mask`, 8-bit).
    min_pixels : int
        Smaller patches are left as they are (too short an outline to measure).
    max_patches : int
        Only the largest this many patches are considered (the largest of all kept).
    approx_px : float
        The outline's polygon (``cv2.approxPolyDP``) tolerance.
    min_piece_px : float
        Shorter polygon sides are not tested; sides on the image's border never are (the frame cuts the
        patch there).

    Returns
    -------
    (SunlitRegions, int)
        The regions and how many patches were dropped.

    References
    ----------
    Lalonde, Efros & Narasimhan, ECCV 2010 (ground shadows told from material edges by the ratios across
    them); :mod:`sunlit.lighting.sun.response`.
    """
    photo = np.asarray(image, np.float32)[..., :3]
    usable = channel_mask(photo) if usable is None else usable
    h, w = regions.lit.shape
    n, lab, stats, _ = cv2.connectedComponentsWithStats(regions.lit.astype(np.uint8), connectivity=8)
    order = [k for k in np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1 if stats[k, cv2.CC_STAT_AREA] >= min_pixels]
    lit, dropped = regions.lit.copy(), 0
    for k in order[1:max_patches]:
        x, y, bw, bh = (int(v) for v in stats[k, :4])
        x0, y0 = max(x - 1, 0), max(y - 1, 0)
        comp = (lab[y0:y + bh + 1, x0:x + bw + 1] == k).astype(np.uint8)
        contours, _ = cv2.findContours(comp, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        passed = failed = 0.0
        for c in contours:
            poly = cv2.approxPolyDP(c, approx_px, True).reshape(-1, 2).astype(np.float64) + (x0 + 0.5, y0 + 0.5)
            for p0, p1 in zip(poly, np.roll(poly, -1, axis=0)):
                L = float(np.linalg.norm(p1 - p0))
                on_border = any(max(p0[i], p1[i]) < 1.5 or min(p0[i], p1[i]) > s - 1.5 for i, s in ((0, w), (1, h)))
                if min_piece_px > L or on_border:
                    continue
                t = (p1 - p0) / L
                q = 0.5 * (p0 + p1) + 2.0 * np.array([-t[1], t[0]])
                cq, rq = int(np.clip(q[0], 0, w - 1)), int(np.clip(q[1], 0, h - 1))
                test = shadow_edge_test(photo, p0, p1, usable, lit_sign=1 if lab[rq, cq] == k else -1)
                if test.measured:
                    passed, failed = passed + L * test.is_shadow, failed + L * (not test.is_shadow)
        if failed > 0 and failed >= 2.0 * passed:
            lit[lab == k] = False
            dropped += 1
    if not dropped:
        return regions, 0
    return replace(regions, lit=lit), dropped


def near_point_mask(camera, depth, point, radius_factor: float = 0.75):
    """Pixels whose 3D point is within ``radius_factor`` x |point| of ``point``.

    Parameters
    ----------
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) array
        z-depth; pixels of unknown depth (0 or non-finite) are never in the mask.
    point : (3,) array
        Camera-space point (the insertion point).
    radius_factor : float
        Radius as a fraction of the point's distance from the camera.

    Returns
    -------
    (H, W) bool

    Raises
    ------
    ParameterError
        When ``depth`` does not have the camera's shape (:meth:`Camera.points_from_depth`).
    """
    pts = camera.points_from_depth(np.where(np.isfinite(depth) & (depth > 0), depth, 0.0))
    dist = np.linalg.norm(pts - np.asarray(point)[None, None], axis=2)
    return (dist <= radius_factor * float(np.linalg.norm(point))) & np.isfinite(depth) & (depth > 0)


def boundary_band(mask, frac: float = 0.03):
    """The band along a region's boundary, as the region eroded and dilated by a disc ``frac`` of the
    width in radius (at least 2 px): ``mask & ~eroded`` is its inner half, ``dilated & ~mask`` its outer
    half. Where a sun direction's errors show first (:func:`visibility_scorer`), where the light from
    everything else is the same on both sides (:func:`sun_irradiance_from_shading`), and where the
    photo's estimate looks (:func:`sun_focus_point`).

    Returns
    -------
    (eroded, dilated) : (H, W) bool arrays
    """
    m = np.asarray(mask).astype(np.uint8)
    r = max(2, int(frac * m.shape[1]))
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    return cv2.erode(m, ker) > 0, cv2.dilate(m, ker) > 0


__all__ = ["SunlitRegions", "boundary_band", "drop_material_patches", "near_point_mask", "sunlit_mask"]
