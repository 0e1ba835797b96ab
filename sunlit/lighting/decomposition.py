"""Intrinsic decomposition of one photo without learned weights (SPEC
``I = A * S``), with the shading split into direct sun and the rest.

Two methods, as named steps:

``retinex`` (the baseline; colour Retinex, Grosse et al. 2009): gradients of
log luminance where the chromaticity also changes (> ``chroma_threshold``)
are reflectance edges and are removed; what remains is integrated (a DCT
Poisson solve, Neumann boundary) into grey log shading.

``sun_matte`` (the default), for sunlit scenes: the sun's patches are found
and matted, the sun's share of the shading is measured across their
boundaries, and only the shadow-free rest goes through Retinex:

1. ``shadow_trimap``   per surface (layout faces or normal clusters), Otsu on
                       the median-filtered log shading of a first Retinex pass
                       (texture mostly removed); when the two modes are at
                       least 2x apart (direct sun indoors is 3-20x the sky
                       light; wood grain and tiles were split at 1.6x), their
                       eroded interiors are the "sun" and "shadow" seeds;
2. ``sun_matte``       closed-form matting (``pymatting``, Levin et al.) of the
                       trimap on the sRGB photo at <= 320 px: the sun
                       visibility ``alpha`` in [0, 1];
3. ``sun_ratio``       per channel, ``r = median I(lit) / median I(shadow)``
                       over pixels within 12 px of the patch boundary on each
                       side (the same texture on both sides, statistically);
                       in an 8-bit photo, of matched quantiles clear of the
                       clipped and near-black shares (:func:`sun_ratio`);
4. the shadow-free photo ``F = I / (1 + (r - 1) alpha)`` goes through
   ``retinex`` for the environment shading ``S_env`` (grey; blurring
   ``log F`` within each surface, or adding a luminance threshold to
   Retinex, each traded albedo error for shading error on the first
   benchmark cases - an informal check, no script kept), and
   ``S_sun = (r - 1) alpha S_env``, ``S = S_env + S_sun``, ``A = I / S``.

The scale of ``A`` and ``S`` is not observable from one photo; the 90th
percentile of the albedo's largest channel is set to 0.8 (the brightest
large surfaces indoors are near-white walls and ceilings; the largest
channel, so saturated colours are not clipped). ``sunlit.estimation.photo_only``
records why the photo's own radiance did not give a better scale.
Scored against the benchmark's albedo and shading (scale-invariant MSE and
LMSE) beside ``retinex`` in docs/benchmarks.md.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.fft import dctn, idctn

from sunlit.colour import DARK_CODE, SATURATED_CODE, linear_to_srgb, luminance, srgb_to_linear
from sunlit.errors import MissingDependencyError, ParameterError
from sunlit.geometry.pixels import label_boundaries, resize_map, work_size

ALBEDO_P90 = 0.8


@dataclass
class Decomposition:
    albedo: np.ndarray          # (H, W, 3) in [0, 1]
    shading: np.ndarray         # (H, W, 3) = shading_sun + shading_env
    shading_sun: np.ndarray
    shading_env: np.ndarray
    sun_alpha: np.ndarray       # (H, W) sun visibility from the matte (0 without sun)
    method: str
    notes: list

    def record(self) -> dict:
        """The decomposition's entry for a run record.

        Returns
        -------
        dict
            ``decomposition`` (the method), ``decomposition_notes`` and
            ``sun_fraction``, the share of pixels with ``sun_alpha > 0.5``.
        """
        return {"decomposition": self.method, "decomposition_notes": self.notes,
                "sun_fraction": float(np.mean(self.sun_alpha > 0.5))}


def poisson_integrate(gx, gy):
    """Least-squares ``s`` with forward differences ``(dx s, dy s) ~ (gx, gy)``
    (Neumann boundary, DCT solve); zero mean.

    Parameters
    ----------
    gx, gy : (H, W) arrays
        Target forward differences ``s[:, j+1] - s[:, j]`` and
        ``s[i+1] - s[i]``; the last column of ``gx`` and the last row of
        ``gy`` are not used.

    Returns
    -------
    (H, W) float64, zero mean (the constant is not observable).

    Notes
    -----
    Solves the Poisson equation ``lap s = div g`` by a type-II DCT, whose
    basis satisfies the Neumann boundary condition.

    References
    ----------
    Horn, "Determining lightness from an image", CGIP 1974 (Retinex as the
    integration of a thresholded gradient field).
    """
    h, w = gx.shape
    div = np.zeros((h, w), np.float64)
    div[:, :-1] += gx[:, :-1]
    div[:, 1:] -= gx[:, :-1]
    div[:-1, :] += gy[:-1, :]
    div[1:, :] -= gy[:-1, :]
    ky = 2 * np.cos(np.pi * np.arange(h) / h) - 2
    kx = 2 * np.cos(np.pi * np.arange(w) / w) - 2
    lam = ky[:, None] + kx[None, :]
    lam[0, 0] = 1.0
    s = dctn(div, type=2, norm="ortho") / lam
    s[0, 0] = 0.0
    return idctn(s, type=2, norm="ortho")


def retinex_log_shading(image, chroma_threshold: float = 0.075, boundaries=None):
    """Grey log shading of colour Retinex; ``boundaries`` (H, W) bool marks
    extra reflectance edges (e.g. between layout faces).

    Parameters
    ----------
    image : (H, W, 3) linear photo
        Values below 1e-4 are raised to 1e-4 before the log.
    chroma_threshold : float
        A neighbour step whose chromaticity ``rgb / (r + g + b)`` changes by
        more than this (L2 norm) is a reflectance edge: its log-luminance
        gradient is set to 0.
    boundaries : (H, W) bool, optional
        Further reflectance edges; both the horizontal and the vertical
        gradient leaving a marked pixel are set to 0.

    Returns
    -------
    (H, W) float64 log luminance shading, zero mean (:func:`poisson_integrate`).

    References
    ----------
    Land & McCann, "Lightness and Retinex theory", JOSA 1971; Horn,
    "Determining lightness from an image", CGIP 1974; Grosse et al., "Ground
    truth dataset and baseline evaluations for intrinsic image algorithms",
    ICCV 2009 (colour Retinex).
    """
    img = np.maximum(np.asarray(image, np.float32), 1e-4)
    L = np.log(luminance(img))
    chrom = img / img.sum(axis=2, keepdims=True)
    gx, gy = np.zeros_like(L), np.zeros_like(L)
    gx[:, :-1], gy[:-1, :] = L[:, 1:] - L[:, :-1], L[1:, :] - L[:-1, :]
    cx = np.zeros_like(L)
    cy = np.zeros_like(L)
    cx[:, :-1] = np.linalg.norm(chrom[:, 1:] - chrom[:, :-1], axis=2)
    cy[:-1, :] = np.linalg.norm(chrom[1:, :] - chrom[:-1, :], axis=2)
    rx, ry = cx > chroma_threshold, cy > chroma_threshold
    if boundaries is not None:
        rx |= boundaries
        ry |= boundaries
    gx[rx], gy[ry] = 0.0, 0.0
    return poisson_integrate(gx, gy)


def _finish(image, S_env, S_sun, alpha, method, notes):
    S = S_env + S_sun
    A = np.asarray(image, np.float32) / np.maximum(S, 1e-6)
    p90 = np.percentile(A.max(axis=2), 90)
    k = p90 / ALBEDO_P90 if p90 > 0 else 1.0
    S_env, S_sun, S = S_env * k, S_sun * k, S * k
    A = np.clip(A / k, 0.0, 1.0)
    return Decomposition(A.astype(np.float32), S.astype(np.float32), S_sun.astype(np.float32),
                         S_env.astype(np.float32), alpha.astype(np.float32), method, notes)


def retinex(image, max_width: int = 512, labels=None) -> Decomposition:
    """The baseline: colour Retinex shading (grey), no sun/environment split.

    Parameters
    ----------
    image : (H, W, 3) linear photo
    max_width : int
        Retinex runs at this width at most (aspect kept); the log shading
        is resized back bilinearly.
    labels : (H, W) int, optional
        Surface labels; their boundaries are reflectance edges.

    Returns
    -------
    Decomposition
        ``shading = shading_env`` grey (H, W, 3) float32, ``shading_sun`` and
        ``sun_alpha`` zero, ``albedo = I / S`` scaled so its largest channel's
        90th percentile is :data:`ALBEDO_P90`, clipped to [0, 1];
        ``method`` "retinex".

    References
    ----------
    Land & McCann, "Lightness and Retinex theory", JOSA 1971; Horn,
    "Determining lightness from an image", CGIP 1974; Grosse et al. 2009
    (colour Retinex).
    """
    img = np.asarray(image, np.float32)
    h, w = img.shape[:2]
    size = work_size(img.shape, max_width)
    small = resize_map(img, size)
    b = None if labels is None else label_boundaries(cv2.resize(labels.astype(np.int16), size,
                                                                interpolation=cv2.INTER_NEAREST),
                                                     side="first")
    logS = retinex_log_shading(small, boundaries=b)
    S = np.exp(resize_map(logS, (w, h), cv2.INTER_LINEAR))[..., None].repeat(3, axis=2)
    return _finish(img, S, np.zeros_like(S), np.zeros((h, w), np.float32), "retinex", [])


def _most_frequent_row(q):
    """The most frequent row of an (N, 3) array of whole numbers (the lexicographically first among
    ties): ``np.unique(q, axis=0, return_counts=True)`` and its argmax, as one bincount of the rows
    coded in mixed radix (faster, the same row: docs/history.md, "Sun estimation speed and determinism")."""
    if not np.all(np.isfinite(q)):
        vals, counts = np.unique(q, axis=0, return_counts=True)
        return vals[np.argmax(counts)]
    lo = q.min(axis=0)
    span = (q.max(axis=0) - lo).astype(np.int64) + 1
    d = (q - lo).astype(np.int64)
    code = (d[:, 0] * span[1] + d[:, 1]) * span[2] + d[:, 2]
    best = int(np.argmax(np.bincount(code)))
    row = np.array([best // (span[1] * span[2]), (best // span[2]) % span[1], best % span[2]], np.float64)
    return (row + lo).astype(q.dtype)


def surfaces_from_normals(normal, min_pixels: int = 200):
    """Integer surface labels from a normal map: pixels whose normals are
    within ~15 deg share a label (greedy clustering of the dominant normals);
    -1 where the normal is unknown.

    Parameters
    ----------
    normal : (H, W, 3) normals
        Vectors shorter than 0.5 are unknown.
    min_pixels : int
        Clustering stops when fewer free pixels remain, or when the next
        cluster would be smaller.

    Returns
    -------
    (H, W) int32 labels 0..k-1 with k <= 8; -1 for unknown normals and
    pixels left in no cluster.

    Notes
    -----
    Each round takes the most frequent normal (components rounded to
    0.25) of the unassigned pixels and labels all unassigned pixels within
    15 deg of it.
    """
    n = np.asarray(normal, np.float32).reshape(-1, 3)
    valid = np.linalg.norm(n, axis=1) > 0.5
    lab = -np.ones(len(n), np.int32)
    free = valid.copy()
    k = 0
    while free.sum() >= min_pixels and k < 8:
        c = _most_frequent_row(np.round(n[free] * 4)) / 4
        c /= max(np.linalg.norm(c), 1e-6)
        m = free & (n @ c > np.cos(np.radians(15)))
        if m.sum() < min_pixels:
            break
        lab[m] = k
        free &= ~m
        k += 1
    return lab.reshape(np.shape(normal)[:2])


def _otsu(x, min_fraction=None, min_gap=None):
    """Otsu's threshold over 91 quantile candidates (5%-95%). With
    ``min_fraction`` the candidates reach down to that tail share, and with
    ``min_gap`` only splits whose medians are at least that far apart count
    (a shadow under 5% of the ground, beside stronger texture)."""
    x = np.sort(x)
    n = len(x)
    best, thr = -1.0, x[n // 2]
    qs = np.linspace(0.05, 0.95, 91)
    if min_fraction is not None and min_fraction < 0.05:
        edge = np.geomspace(min_fraction, 0.05, 12)[:-1]
        qs = np.r_[edge, qs, 1.0 - edge[::-1]]
    cand = np.quantile(x, qs)
    for t in cand:
        a, b = x[x <= t], x[x > t]
        if len(a) == 0 or len(b) == 0:
            continue
        if min_gap is not None and np.median(b) - np.median(a) < min_gap:
            continue
        v = len(a) * len(b) * (a.mean() - b.mean()) ** 2
        if v > best:
            best, thr = v, t
    return thr


def shadow_trimap(log_shading, labels, min_ratio: float = 2.0, erode_px: int = 3, min_pixels: int = 200,
                  min_fraction: float = 0.02, constrained: bool = False, median_px: int = 5):
    """Trimap (1 sun, 0 shadow, 0.5 unknown) per surface from a first
    (Retinex) log shading, where most texture is already gone; None when no
    surface shows two light levels ``min_ratio`` apart. ``constrained``: the
    threshold is the best Otsu split among those ``min_ratio`` apart, down to
    ``min_fraction`` tails (outdoors, :mod:`sunlit.lighting.outdoor.shadow_matte`);
    otherwise plain Otsu, then the ratio test. ``median_px``: the median
    filter applied first (5; thin light stripes between fence slats need 3
    or less) and ``erode_px`` the erosion of each side.

    Parameters
    ----------
    log_shading : (H, W) float log shading (or log luminance)
    labels : (H, W) int surfaces, -1 = opening (window, sky)
    min_ratio : float
        The two light levels' medians must be at least this factor apart.
    erode_px : int
        Each side is eroded by a (2 erode_px + 1) square before it is a seed.
    min_pixels : int
        Surfaces with fewer pixels are skipped.
    min_fraction : float
        Each side must cover at least this share of its surface.
    constrained : bool
    median_px : int
        Median filter size; 1 or less: none.

    Returns
    -------
    (H, W) float32 trimap (1 sun, 0 shadow, 0.5 unknown; 0 where
    ``labels < 0``), or None.

    References
    ----------
    Otsu, "A threshold selection method from gray-level histograms",
    IEEE SMC 1979; the trimap feeds the shadow matte of the outdoor
    legacy-photo paper, Eq. 12.
    """
    Lm = np.asarray(log_shading, np.float32)
    if median_px > 1:
        Lm = cv2.medianBlur(Lm, median_px)
    tri = np.full(Lm.shape, 0.5, np.float32)
    lit_any = False
    k = np.ones((2 * erode_px + 1, 2 * erode_px + 1), np.uint8)
    for lab in np.unique(labels):
        if lab < 0:
            continue
        m = labels == lab
        if m.sum() < min_pixels:
            continue
        t = _otsu(Lm[m], min_fraction, np.log(min_ratio)) if constrained else _otsu(Lm[m])
        hi, lo = Lm[m] > t, Lm[m] <= t
        if hi.sum() < min_fraction * m.sum() or lo.sum() < min_fraction * m.sum():
            continue
        if np.median(Lm[m][hi]) - np.median(Lm[m][lo]) < np.log(min_ratio):
            continue
        lit = m & (Lm > t)
        shd = m & (Lm <= t)
        tri[cv2.erode(lit.astype(np.uint8), k) > 0] = 1.0
        tri[cv2.erode(shd.astype(np.uint8), k) > 0] = 0.0
        lit_any = True
    if not lit_any:
        return None
    tri[labels < 0] = 0.0        # openings (windows, sky) carry no sun patch
    return tri


def sun_matte(image, trimap, max_width: int = 320):
    """Closed-form matting of the trimap: sun visibility in [0, 1].

    Parameters
    ----------
    image : (H, W, 3) linear photo
        Matted sRGB-encoded (clipped to [0, 1]), at ``max_width``.
    trimap : (H, W) 1 sun, 0 shadow, 0.5 unknown
    max_width : int
        Matting width at most (aspect kept); the matte is resized back
        bilinearly.

    Returns
    -------
    (H, W) float32 ``alpha`` in [0, 1]. Without both a sun and a shadow
    seed at the working size: the resized trimap thresholded at 0.75 (no
    matting).

    Raises
    ------
    MissingDependencyError
        pymatting is not installed.

    Notes
    -----
    The matting Laplacian uses ``epsilon = 1e-6``; pymatting's printed
    preconditioner warnings are silenced.

    References
    ----------
    Levin, Lischinski & Weiss, "A closed-form solution to natural image
    matting", IEEE PAMI 2008; outdoor legacy-photo paper, Eq. 12 (the sun
    occlusion coefficient as a matte).
    """
    from sunlit.compiled import import_pymatting
    try:
        estimate_alpha_cf = import_pymatting().estimate_alpha_cf
    except ImportError as exc:   # a declared dependency; say how to get it
        raise MissingDependencyError("the sun matte needs pymatting: pip install pymatting") from exc
    h, w = trimap.shape
    size = work_size(trimap.shape, max_width)
    img = linear_to_srgb(np.clip(resize_map(image, size), 0, 1)).astype(np.float64)
    tri = cv2.resize(trimap, size, interpolation=cv2.INTER_NEAREST).astype(np.float64)
    if not ((tri == 0).any() and (tri == 1).any()):
        return (cv2.resize(tri, (w, h), interpolation=cv2.INTER_LINEAR) > 0.75).astype(np.float32)
    import contextlib
    import io
    with contextlib.redirect_stdout(io.StringIO()):   # pymatting prints preconditioner warnings
        alpha = estimate_alpha_cf(img, tri, laplacian_kwargs={"epsilon": 1e-6})
    return np.clip(resize_map(alpha, (w, h), cv2.INTER_LINEAR), 0, 1)


def sun_ratio(image, alpha, band_px: int = 12, region=None, ldr: bool = False):
    """Per-channel lit / shadow ratio across the matte's boundary (inside
    ``region`` when given).

    Parameters
    ----------
    image : (H, W, 3) linear photo
    alpha : (H, W) sun matte; lit ``> 0.8``, shadow ``< 0.2``
    band_px : int
        Only lit pixels within ``band_px`` of a shadow pixel, and shadow
        pixels within ``band_px`` of a lit one, are compared.
    region : (H, W) bool, optional
    ldr : bool
        ``image`` is an 8-bit photo: per channel, the ratio is of matched
        quantiles ``Q_lit(p) / Q_shadow(p)`` with ``p`` the nearest to 0.5
        that is 5 points clear of the lit side's clipped share (codes >=
        :data:`~sunlit.colour.SATURATED_CODE`) and of the shadow side's
        near-black share (<= :data:`~sunlit.colour.DARK_CODE`). The two sides
        hold the same texture, so a quantile below the clipping compares like
        with like; leaving the clipped pixels out of one side's median would
        compare the lit side's darker materials with all of the shadow's.

    Returns
    -------
    (3,) float32 ``median I(lit) / median I(shadow)`` (the matched quantiles
    with ``ldr``; the median where no quantile is clear of both), at least
    1; None when either side of the band has fewer than 20 pixels.

    References
    ----------
    Outdoor legacy-photo paper, Eq. 12: ``r - 1`` is ``C_sun / I_env``,
    the sun's share relative to the environment light.
    """
    lit, shd = alpha > 0.8, alpha < 0.2
    if region is not None:
        lit, shd = lit & region, shd & region
    k = np.ones((2 * band_px + 1, 2 * band_px + 1), np.uint8)
    near_lit = cv2.dilate(lit.astype(np.uint8), k) > 0
    near_shd = cv2.dilate(shd.astype(np.uint8), k) > 0
    a, b = lit & near_shd, shd & near_lit
    if a.sum() < 20 or b.sum() < 20:
        return None
    img = np.asarray(image, np.float32)
    if not ldr:
        r = np.median(img[a], axis=0) / np.maximum(np.median(img[b], axis=0), 1e-6)
        return np.maximum(r, 1.0)
    hi, lo = float(srgb_to_linear(SATURATED_CODE / 255.0)), float(srgb_to_linear(DARK_CODE / 255.0))
    r = np.ones(3, np.float32)
    for c in range(3):
        x, y = img[a, c], img[b, c]
        p_lo, p_hi = float(np.mean(y <= lo)) + 0.05, 1.0 - float(np.mean(x >= hi)) - 0.05
        p = float(np.clip(0.5, p_lo, p_hi)) if p_lo <= p_hi else 0.5
        r[c] = np.quantile(x, p) / max(float(np.quantile(y, p)), 1e-6)
    return np.maximum(r, 1.0)


def sun_matte_decomposition(image, labels=None, normal=None, max_width: int = 512,
                            ldr: bool = False) -> Decomposition:
    """The default method (module docstring); falls back to Retinex, with a
    note, when no sun patch is found.

    Parameters
    ----------
    image : (H, W, 3) linear photo
    labels : (H, W) int surfaces, optional
        -1 = opening. Default: :func:`surfaces_from_normals` of ``normal``,
        else the whole image as one surface.
    normal : (H, W, 3) normals, optional
    max_width : int
        Width of the Retinex passes at most.
    ldr : bool
        ``image`` is an 8-bit photo: the sun/shadow ratios are of quantiles
        clear of its clipped and near-black pixels (:func:`sun_ratio`; a
        clipped sunlit pixel would lower them).

    Returns
    -------
    Decomposition
        (H, W, 3) float32 ``albedo``, ``shading = shading_env + shading_sun``,
        ``sun_alpha`` the matte, ``method`` "sun_matte"; ``notes`` gives the
        per-channel sun/shadow ratio and, when no patch was found, why all
        shading is environment light.

    Raises
    ------
    MissingDependencyError
        A trimap was found but pymatting is not installed (:func:`sun_matte`).

    Notes
    -----
    The sun/shadow ratio is measured once over the image and again per
    surface (the sun's share differs per surface: cosine, environment); a
    surface without a measurable boundary keeps the global ratio.

    References
    ----------
    Outdoor legacy-photo paper, Eq. 12; Levin et al. 2008 (closed-form
    matting); Land & McCann 1971 / Horn 1974 (Retinex).
    """
    img = np.asarray(image, np.float32)
    h, w = img.shape[:2]
    notes = []
    if labels is None:
        labels = surfaces_from_normals(normal) if normal is not None else np.zeros((h, w), np.int32)
    size = work_size(img.shape, max_width)
    lab_small = cv2.resize(labels.astype(np.int16), size, interpolation=cv2.INTER_NEAREST)
    log_s0 = retinex_log_shading(resize_map(img, size), boundaries=label_boundaries(lab_small, side="first"))
    tri = shadow_trimap(resize_map(log_s0, (w, h), cv2.INTER_LINEAR), labels)
    alpha, r = np.zeros((h, w), np.float32), None
    if tri is not None:
        alpha = sun_matte(img, tri)
        r = sun_ratio(img, alpha, ldr=ldr)
    if r is None:
        notes.append("no sunlit patch found (no surface with two light levels 2x apart): "
                     "all shading is environment light")
        alpha = np.zeros((h, w), np.float32)
        r = np.ones(3, np.float32)
    # the sun's share differs per surface (cosine, environment): one ratio per label
    ratio = np.broadcast_to(r, (h, w, 3)).copy()
    for lab in np.unique(labels):
        if lab < 0:
            continue
        m = labels == lab
        r_l = sun_ratio(img, alpha, region=m, ldr=ldr)
        if r_l is not None:
            ratio[m] = r_l
    gain = 1.0 + (ratio - 1.0) * alpha[..., None]
    free = img / gain
    logS = retinex_log_shading(resize_map(free, size), boundaries=label_boundaries(lab_small, side="first"))
    S_env = np.exp(resize_map(logS, (w, h), cv2.INTER_LINEAR))[..., None].repeat(3, axis=2)
    S_sun = S_env * (gain - 1.0)
    out = _finish(img, S_env, S_sun, alpha, "sun_matte", notes)
    out.notes.append(f"sun/shadow ratio per channel {np.round(r, 3).tolist()}")
    return out


def shadow_free(image, matte, region=None):
    """The photo with its shadows lifted: ``I r / (1 + (r - 1) s_sun)``.

    Parameters
    ----------
    image : (H, W, 3) linear photo
    matte : (H, W) ``s_sun`` in [0, 1] (1 sunlit)
    region : (H, W) bool, optional
        Where to measure ``r``, the per-channel sunlit / shadowed ratio
        across the matte's edges (:func:`sun_ratio`).

    Returns
    -------
    (H, W, 3) array, or None when the matte has no sun/shadow edge.

    References
    ----------
    Outdoor legacy-photo paper, Eq. 12 (``I = rho (s_sun E_sun + E_env)``):
    dividing by ``1 + (r - 1) s_sun`` leaves the shadowed level everywhere.
    """
    r = sun_ratio(image, matte, region=region)
    if r is None:
        return None
    s = np.clip(matte, 0, 1)[..., None]
    return image[..., :3] * r / (1.0 + (r - 1.0) * s)


def albedo_for_plane(image, albedo=None, shading=None):
    """The proxy plane's albedo seen from the camera, and its source.

    Parameters
    ----------
    image : (H, W, 3) linear photo
    albedo : (H, W, 3) albedo map, optional
    shading : (H, W, 3) shading map, optional

    Returns
    -------
    (albedo, source): the albedo map clipped to [0, 1], else the photo
    divided by the shading, else a constant 0.5; and which one.

    References
    ----------
    Projective-shading paper, §3.2 (the proxy plane reflects light onto the
    object). Projecting the albedo did better than a constant one on
    rendered rooms when the method was built (docs/history.md, "Indoor
    benchmark: Table 1 analogue").
    """
    if albedo is not None:
        return np.clip(albedo, 0.0, 1.0), "albedo.exr"
    if shading is not None:
        return np.clip(image / np.maximum(shading, 1e-4), 0.0, 1.0), "image / shading"
    return (0.5, 0.5, 0.5), "constant 0.5"


METHODS = {"sun_matte": sun_matte_decomposition, "retinex": retinex}


def decompose(image, method: str = "sun_matte", labels=None, normal=None, ldr: bool = False) -> Decomposition:
    """Intrinsic decomposition ``I = A * S`` by the named method.

    Parameters
    ----------
    image : (H, W, 3) linear photo
    method : {"sun_matte", "retinex"}
        :func:`sun_matte_decomposition` (default) or :func:`retinex`.
    labels : (H, W) int surfaces, optional (-1 = opening)
    normal : (H, W, 3) normals, optional
        Used by "sun_matte" for surfaces when ``labels`` is None.
    ldr : bool
        ``image`` is an 8-bit photo ("sun_matte": the ratios are taken clear
        of its clipped and near-black pixels).

    Returns
    -------
    Decomposition

    Raises
    ------
    ParameterError
        ``method`` is not in :data:`METHODS`.
    MissingDependencyError
        "sun_matte" found sun patches but pymatting is not installed.

    References
    ----------
    Land & McCann 1971 / Horn 1974 (Retinex); Levin et al. 2008 (closed-form
    matting); outdoor legacy-photo paper, Eq. 12.
    """
    if method not in METHODS:
        raise ParameterError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "retinex":
        return retinex(image, labels=labels)
    return sun_matte_decomposition(image, labels=labels, normal=normal, ldr=ldr)


__all__ = ["METHODS", "Decomposition", "albedo_for_plane", "decompose", "poisson_integrate", "retinex",
           "retinex_log_shading", "shadow_free", "shadow_trimap", "sun_matte", "sun_matte_decomposition",
           "sun_ratio", "surfaces_from_normals"]
