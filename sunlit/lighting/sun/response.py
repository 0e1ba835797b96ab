"""Ratios that survive a camera's response, and the test that tells a shadow edge from a material edge
(issue 27 items 4-5).

A camera JPEG is not linear sRGB: the camera's tone curve is not the sRGB curve the reader inverts, the
brightest pixels clip at code 255 and the darkest sink into the quantisation and noise floor. A ratio of two
pixels of one material, one in sun and one in shadow, is ``r = E_lit / E_shadow`` only where both are
measured; so every ratio and fit the sun estimators take leaves out the pixels :func:`ratio_mask` marks:

- :func:`~sunlit.colour.ratio_mask`  pixels with every channel inside ``(DARK_CODE, SATURATED_CODE)`` 8-bit
                            codes (in :mod:`sunlit.colour`, for the decomposition too; re-exported here);
- :func:`shadow_edge_test`  across one straight edge, whether it is a shadow's (pairs of the photo's
                            samples either side, :class:`EdgeTest`).

A shadow edge on one material multiplies the photo by one illuminant ratio ``r_c = 1 + E_sun,c / E_sky,c``
per channel: the chromaticity of ``r`` is nearly grey (a little lower in blue: the shadow is lit by the
bluer sky), and the same ``r`` holds all along the edge whatever the texture (each pair of samples across
it sees one material, scaled). A paint, tile or material edge changes the chromaticity, or flips or
changes its ratio from tile to tile along the edge. :func:`shadow_edge_test` checks the three (a clear
ratio, a grey-or-bluish chromaticity, one ratio along the edge); the thresholds are documented on its
constants, set on synthetic floors and the development renders, never on the real photos.

The inverse response itself is not estimated: with the clipped and near-black pixels left out, a power-law
mismatch between the camera's curve and sRGB (``V = E ** (1 / g)`` read as sRGB) scales every channel's log
ratio by the same factor, so the chromaticity's direction and the consistency along the edge are unchanged
by it (the chromaticity's size scales with the factor), and the estimators use the split and the edges, not
the ratio's size. An S-shaped curve
bends ratios by their level; a one-parameter curve fitted from the edges' consistency across the channels
was not built (not needed by the tests here; docs/benchmarks.md, "Camera response and textured ground").

References
----------
Finlayson, Hordley, Lu & Drew, "On the removal of shadows from images", IEEE PAMI 28(1), 2006 (a shadow
edge keeps the illumination-invariant chromaticity; the sun/sky change moves along one line in log
chromaticity). Grossberg & Nayar, "Modeling the space of camera response functions", IEEE PAMI 26(10), 2004
(camera curves; not fitted here). Lalonde, Efros & Narasimhan, "Detecting ground shadows in outdoor consumer
photographs", ECCV 2010 (ratios across an edge on one material, the same on both sides' textures).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import map_coordinates

from sunlit.colour import DARK_CODE, SATURATED_CODE, channel_mask, luminance, ratio_mask

#: Least luminance ratio (lit / shadow) of a shadow edge: the sunlit regions need 1.5 (regions.py) and the
#: decomposition 2 between its modes; at 1.25 the edge is either a faint penumbra or not a shadow.
MIN_RATIO = 1.25
#: Largest departure of the ratio's log chromaticity from grey, across the sun/sky line (green against
#: magenta): daylight's sun and sky both lie near the Planckian locus, so a shadow stays on that line.
CHROMA_TOL = 0.12
#: How much bluer (``(log r_R - log r_B) / sqrt 2``) a shadow may be than its lit side. Where the sun
#: outshines the sky many times, ``r_c`` tends to ``E_sun,c / E_sky,c`` and the limit is the two lights'
#: colours: the sun's red/blue about 1.25 against a clear sky's about 0.5 gives ``log 2.5 / sqrt 2 = 0.65``;
#: 0.8 leaves room for a deeper sky (the development set's strongest shadows, ratio 22 in red under a clear
#: Perez sky, measured 0.62). -CHROMA_TOL the other way (a warmer shadow: light bounced off a warm wall).
BLUE_TOL = 0.8
#: Along the edge, the share of its segments whose log luminance ratio is within :data:`ALONG_TOL` of the
#: median (and on the same side): a checker of tiles flips the sign segment by segment.
ALONG_SHARE = 0.7
ALONG_TOL = np.log(1.35)


@dataclass(frozen=True)
class EdgeTest:
    """What :func:`shadow_edge_test` measured across one edge.

    ``ratio``: (3,) lit / shadow, the median over the pairs across the edge (nan when not measured);
    ``chroma``: the ratio's log chromaticity, (across, along) the sun/sky line; ``along``: the share of
    consistent segments;
    ``segments``: how many segments were measured; ``why``: "" for a shadow edge, else the first test failed."""
    ratio: np.ndarray
    chroma: tuple
    along: float
    segments: int
    why: str

    @property
    def is_shadow(self) -> bool:
        """The edge passed every test."""
        return not self.why

    @property
    def measured(self) -> bool:
        """Enough of the edge was measurable for a verdict."""
        return bool(np.isfinite(self.ratio).all())


def _side_samples(img, p0, p1, sign, n_seg, offsets, per_seg):
    """Bilinear samples of ``img`` (H, W, C) on one side of the edge: (n_seg, per_seg * len(offsets), C)."""
    p0, p1 = np.asarray(p0, np.float64), np.asarray(p1, np.float64)
    t = p1 - p0
    L = float(np.linalg.norm(t))
    t /= L
    nrm = np.array([-t[1], t[0]]) * sign
    a = (np.arange(n_seg * per_seg) + 0.5) / (n_seg * per_seg)          # along the edge, 0..1
    pts = p0[None, None] + (a[:, None, None] * (p1 - p0)[None, None]) + np.asarray(offsets)[None, :, None] * nrm
    cols, rows = pts[..., 0].ravel() - 0.5, pts[..., 1].ravel() - 0.5   # pixel centres at +0.5
    out = np.stack([map_coordinates(img[..., c], [rows, cols], order=1, mode="nearest")
                    for c in range(img.shape[2])], axis=-1)
    return out.reshape(n_seg, per_seg * len(offsets), img.shape[2])


def shadow_edge_test(image, p0, p1, usable=None, gap_px: float = 1.5, depth_px: float = 3.0, n_seg: int = 8,
                     lit_sign: int | None = None) -> EdgeTest:
    """Whether the straight edge ``p0 -> p1`` in the photo is a shadow's edge on one material.

    The photo is sampled in two strips beside the edge, ``gap_px`` to ``gap_px + depth_px`` away on each side
    (clear of the penumbra and the edge's own blur), at 3 distances and 32 places along it in ``n_seg``
    segments of 4; a *pair* is the two samples at one place and one distance, and it counts in a channel
    where that channel is usable (:func:`ratio_mask`, per channel) under both bilinear samples. A pair
    straddling a tile's seam is an outlier the medians ignore. The lit side is ``lit_sign`` (+1: the left
    normal ``(-t_y, t_x)`` of the direction ``t`` from p0 to p1) or, when None, the brighter side (in green).
    Then, in order:

    1. ``ratio``: per channel the median of the pairs' lit / shadow; its luminance at least :data:`MIN_RATIO`;
    2. chromaticity: ``l = log r - mean(log r)``; across the sun/sky line ``|l . (1, -2, 1)/sqrt 6|`` at
       most :data:`CHROMA_TOL`, along it ``l . (1, 0, -1)/sqrt 2`` in ``[-CHROMA_TOL, BLUE_TOL]``;
    3. along the edge: at least :data:`ALONG_SHARE` of the segments' median log ratio within
       :data:`ALONG_TOL` of the edge's (in luminance, over the pairs that count in every channel; in green
       when fewer than 4 segments keep 3 such pairs).

    A fourth test, the two sides' texture contrast (coefficient of variation) equal, was built and dropped:
    on the development renders the shadow side's noise raised its contrast 3-10x across true shadow edges.

    A segment is measured when at least 3 of its 12 pairs count in green; the test abstains ("too few
    measurable segments", not a verdict) with fewer than 4 (or half of ``n_seg``) measured segments or
    fewer than 12 pairs in a channel: a sun patch clipped at 255 is not called a material edge.

    Parameters
    ----------
    image : (H, W, 3) linear photo
    p0, p1 : (2,) pixel (col, row) end points, the image's resolution
    usable : (H, W) or (H, W, 3) bool, optional
        Default :func:`ratio_mask` of ``image``, per channel.
    gap_px, depth_px : float
    n_seg : int
        Segments along the edge (at least 4 must be measured).
    lit_sign : {+1, -1} or None

    Returns
    -------
    EdgeTest
        ``why`` names the first failed test ("" = a shadow edge), or "too few measurable segments";
        :attr:`EdgeTest.measured` tells the two apart.

    References
    ----------
    Finlayson et al., IEEE PAMI 2006 (the shadow keeps the invariant chromaticity); Lalonde et al., ECCV 2010
    (the ratio across an edge of one material).
    """
    img = np.asarray(image, np.float32)[..., :3]
    if usable is None:
        usable = ratio_mask(img, per_channel=True)
    usable = np.asarray(usable, bool)
    if usable.ndim == 2:
        usable = np.repeat(usable[..., None], 3, axis=2)
    per_seg = 4
    offsets = gap_px + (np.arange(3) + 0.5) * depth_px / 3.0
    stacked = np.concatenate([img, usable.astype(np.float32)], axis=2)
    sides = [_side_samples(stacked, p0, p1, s, n_seg, offsets, per_seg) for s in (+1, -1)]
    if lit_sign is None:
        lit_sign = 1 if np.median(sides[0][..., 1]) >= np.median(sides[1][..., 1]) else -1
    lit, shd = (sides[0], sides[1]) if lit_sign > 0 else (sides[1], sides[0])
    # a pair: the samples at one place along the edge and one distance either side of it; it counts in a
    # channel when that channel of every pixel under both bilinear samples is usable
    pair = (lit[..., 3:] > 0.999) & (shd[..., 3:] > 0.999)                 # (seg, pairs, 3)
    log_r = np.log(np.maximum(lit[..., :3], 1e-6)) - np.log(np.maximum(shd[..., :3], 1e-6))
    seg_ok = pair[..., 1].sum(axis=1) >= 3
    n_ch = pair.reshape(-1, 3).sum(axis=0)
    if seg_ok.sum() < max(4, n_seg // 2) or n_ch.min() < 12:
        return EdgeTest(np.full(3, np.nan), (np.nan, np.nan), 0.0, int(seg_ok.sum()), "too few measurable segments")
    ratio = np.exp(np.array([np.median(log_r[..., c][pair[..., c]]) for c in range(3)]))
    l = np.log(ratio) - np.log(ratio).mean()
    chroma = (float(l @ np.array([1.0, -2.0, 1.0]) / np.sqrt(6.0)),
              float(l @ np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)))
    # along the edge: in luminance where every channel of the pair counts, else in green
    # (the luminance's largest share) where too few do
    all3 = pair.all(axis=2)
    if (all3.sum(axis=1) >= 3).sum() >= max(4, n_seg // 2):
        seg_ok, pair_ok = all3.sum(axis=1) >= 3, all3
        y_l, y_s = luminance(lit[..., :3]), luminance(shd[..., :3])
    else:
        pair_ok, y_l, y_s = pair[..., 1], lit[..., 1], shd[..., 1]
    use = pair_ok & seg_ok[:, None]
    g = np.log(np.maximum(y_l, 1e-6)) - np.log(np.maximum(y_s, 1e-6))
    seg_log = np.array([np.median(g[k][use[k]]) for k in np.flatnonzero(seg_ok)])
    along = float(np.mean(np.abs(seg_log - np.median(g[use])) <= ALONG_TOL))
    why = ""
    if not float(luminance(ratio)) >= MIN_RATIO:
        why = f"lit / shadow ratio {float(luminance(ratio)):.2f} < {MIN_RATIO}"
    elif abs(chroma[0]) > CHROMA_TOL or not -CHROMA_TOL <= chroma[1] <= BLUE_TOL:
        why = (f"the chromaticity changes (log-chromaticity {chroma[0]:+.2f} across, {chroma[1]:+.2f} along the "
               "sun/sky line)")
    elif along < ALONG_SHARE:
        why = f"the ratio varies along the edge ({along:.0%} of segments agree)"
    return EdgeTest(ratio, chroma, along, int(seg_ok.sum()), why)


__all__ = ["ALONG_SHARE", "ALONG_TOL", "BLUE_TOL", "CHROMA_TOL", "DARK_CODE", "EdgeTest", "MIN_RATIO",
           "SATURATED_CODE", "channel_mask", "ratio_mask", "shadow_edge_test"]
