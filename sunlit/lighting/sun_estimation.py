"""Sun-direction estimation (projective-shading paper §3.1.2), as named steps.

1. ``sunlit_mask``          sunlit vs shadowed pixels by thresholding the shading.
2. Initial direction v': the first answer of the estimators in
   :data:`INITIAL_ESTIMATORS` (functions of one :class:`SunEvidence`, tried in
   order and recorded by name), which use
   - ``sun_from_envmap``        the brightest direction of a given envmap (the paper);
   - ``sun_visibility_search``  with no envmap: the paper averages spatially
     varying environment maps over the sunlit region and takes the brightest
     direction. We build those maps from the scene's own geometry: for a
     direction w, a sunlit pixel "sees the sky" along w when a screen-space
     ray through the depth map escapes (:mod:`sunlit.geometry.screen_space`).
     Rays that leave the image say nothing (the occluder or opening is out of
     view). There are two pieces of evidence: the sunlit pixels' (rays seen
     to escape minus rays blocked) and the shadowed pixels' (blocked minus
     escaped), each over the rays whose outcome is known plus 10% of all.
     The score of w is their mean when both are positive and the smaller one
     otherwise, so both the opening and the occluders must be
     in view; v' is its maximum when the score >= 0.3.
   - ``from_opening_patch``     the opening out of view (issue 16): the
     sunlit patch a window casts on the plane - its sill / head edges along a
     wall (the more Manhattan-aligned edge family), its jamb edges along the
     sun's azimuth, the side from the penumbra gradient, the elevation from
     the patch's depth across the wall and a 1.3 m window-height prior
     (:func:`opening_hypotheses`); its four hypotheses are the rivals;
   - ``sun_from_shading``       the closed-form alternative: a
     directional light plus ambient fitted to the shading per normal cluster
     (``S_lit - S_shadow = n . (L v)``). It only fixes the components of v along
     the normals present, so it is a fallback (reported, measured).
3. ``shadow_edges`` + ``refine_with_edges`` (Fig. 5): straight shadow edges
   on the sunlit mask (OpenCV LSD), occluder direction = mean normal at the
   edge's endpoints, plane Pi = span(e_a, e_s); a RANSAC over edges keeps the
   family whose planes contain the projection of v', and v' is projected onto
   the inliers' mean plane (kept only if the visibility score, when there is
   one, does not drop by more than 0.05).
4. ``limit_to_normal``      at most 70 degrees from the plane normal.
5. ``rivals_and_confidence``  the best other hypotheses and a confidence in [0, 1]
   (:attr:`SunEstimate.rivals`, :attr:`SunEstimate.confidence`), and the sun's
   irradiance from the shading (:func:`sun_irradiance_from_shading`).

:func:`estimate_photo_sun` is the photo's estimate: steps 1-5 on the whole surface a click
selects (:func:`~sunlit.geometry.plane.surface_plane`), focused on its sunlit region's boundary, so
any click on one surface gives the same sun.

Choices the paper leaves open (measured in docs/benchmarks.md):
- The threshold is Otsu's on the log-luminance histogram of the shading of
  the pixels with known geometry (log makes it independent of exposure; the
  shading, not the photo, makes it independent of texture). If the two
  classes' mean shading differ by less than 1.5x there is no sunlit region.
- An edge counts when it is >= 2% of the image diagonal long and both sides
  lie on one surface (normals within 15 degrees, the 3D points 3 px either
  side within 2% of their depth of one plane). RANSAC: inlier when
  |m_i . v_h| < sin 4 deg; hypotheses whose plane is more than 12 degrees from
  v' are rejected (a shadow edge cast by a bar parallel to the floor spans a
  plane the sun is not in).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from sunlit.colour import luminance
from sunlit.errors import ParameterError
from sunlit.geometry.directions import hemisphere_directions, normalize
from sunlit.geometry.pixels import valid_geometry
from sunlit.geometry.plane import Plane, ray_plane_intersection, surface_plane
from sunlit.geometry.screen_space import DepthField
from sunlit.lighting.envmap import equirect_directions, equirect_solid_angle


@dataclass
class SunlitRegions:
    lit: np.ndarray          # H x W bool
    shadow: np.ndarray       # H x W bool
    threshold: float         # shading luminance at the split
    contrast: float          # mean lit / mean shadow shading


def sunlit_mask(shading, valid=None, min_contrast: float = 1.5, region=None) -> SunlitRegions | None:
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
    return SunlitRegions(lit, shadow, thr, contrast)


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


@dataclass
class VisibilitySearch:
    direction: np.ndarray
    score: float                 # best visibility score (see visibility_scorer)
    directions: np.ndarray       # every direction tried
    scores: np.ndarray
    n_lit: int
    n_shadow: int


def _sample_points(mask, depth, normal, camera, n, rng):
    rows, cols = np.nonzero(mask)
    if rows.size > n:
        pick = rng.choice(rows.size, n, replace=False)
        rows, cols = rows[pick], cols[pick]
    pix = np.stack([cols + 0.5, rows + 0.5], axis=1)
    pts = camera.unproject(pix, depth[rows, cols])
    nrm = normal[rows, cols].astype(np.float64)
    return pts + nrm * (0.01 * pts[:, 2:3] + 0.01)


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


def visibility_scorer(camera, depth, normal, regions: SunlitRegions, receiver=None, n_points: int = 192,
                      seed: int = 0, max_width: int = 320, point=None, solid: bool = False):
    """A function scoring sun directions (K x 3) by how well screen-space sun
    visibility explains the sunlit and shadowed pixels; see the module docstring.
    Returns ``(score, lit_blocked_fraction)``, each of length K. ``solid``:
    the depth map as a height field (whatever is seen is solid behind it:
    outdoors, walls and fences stand on the ground) instead of thin shells.

    Parameters
    ----------
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) or (H, W, 1) array
        z-depth; 0 or non-finite is unknown (an opening: window glass, sky).
    normal : (H, W, 3) array
        Unit normals, camera space; sample points are lifted off the surface along them by
        ``0.01 z + 0.01``.
    regions : SunlitRegions
        The sunlit and shadowed pixels (:func:`sunlit_mask`).
    receiver : (H, W) bool array, optional
        The receiving plane's pixels. Samples come from the receiver near ``point``
        (:func:`near_point_mask`) when both classes have >= 30 pixels there, else from the whole receiver
        under the same condition, else from all pixels.
    n_points : int
        Samples per class: half from a band along the sunlit region's boundary (3% of the width wide),
        half from the whole class.
    seed : int
        Seed of the sample choice.
    max_width : int
        Width of the :class:`~sunlit.geometry.screen_space.DepthField` the rays march through.
    point : (3,) array, optional
        The insertion point, camera space.
    solid : bool
        Treat the depth map as a height field (see above).

    Returns
    -------
    callable
        ``score(dirs)``: ``dirs`` (K, 3) or (3,) directions towards the sun, camera space; returns ``score``,
        (K,) in [-1, 1] (the module docstring's rule), and ``lit_blocked_fraction``, (K,), the fraction of
        sunlit samples whose ray is blocked. Its attributes ``n_lit`` and ``n_shadow`` are the sample counts.

    Notes
    -----
    Pixels at or beyond the depth field's far limit (seen through an opening) are not sampled. Rays march
    48 steps up to 3 x the 95th percentile of the known depth.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 6: this visibility evidence stands in for the spatially
    varying environment maps averaged over the sunlit region.
    """
    d = np.asarray(depth, np.float32)
    d = d[..., 0] if d.ndim == 3 else d
    rng = np.random.default_rng(seed)
    lit, shadow = regions.lit, regions.shadow
    # samples: the receiving plane near the object if it has both classes, else the
    # whole plane, else everything
    near = receiver
    if receiver is not None and point is not None:
        near = receiver & near_point_mask(camera, d, point)
    for region in (near, receiver):
        if region is not None and (lit & region).sum() >= 30 and (shadow & region).sum() >= 30:
            lit, shadow = lit & region, shadow & region
            break
    field = DepthField(camera, d, max_width=max_width, **({"thickness_rel": 1e3, "thickness_abs": 1e3}
                                                          if solid else {}))
    # pixels seen through an opening (the ground outside a window) are not part
    # of the geometry the rays test, so they are not samples
    inside = np.isfinite(d) & (d > 0) & (d < field.far)
    lit, shadow = lit & inside, shadow & inside
    # half of each class from a band along the sunlit region's boundary, where
    # a direction's errors show first
    eroded, dilated = boundary_band(lit)
    near_in = lit & ~eroded
    near_out = shadow & dilated
    h = n_points // 2
    p_lit = np.concatenate([_sample_points(near_in, d, normal, camera, h, rng),
                            _sample_points(lit, d, normal, camera, n_points - h, rng)])
    p_sh = np.concatenate([_sample_points(near_out, d, normal, camera, h, rng),
                           _sample_points(shadow, d, normal, camera, n_points - h, rng)])
    pts = np.concatenate([p_lit, p_sh])
    is_lit = np.arange(len(pts)) < len(p_lit)
    finite = d[np.isfinite(d) & (d > 0)]
    max_dist = 3.0 * float(np.percentile(finite, 95)) if finite.size else 10.0

    def score(dirs):
        dirs = np.atleast_2d(dirs)
        blocked, escaped, _, _, _ = field.march(pts[None, :, :], dirs[:, None, :], max_dist, n_steps=48)
        b = blocked.astype(np.float32) - escaped.astype(np.float32)   # +1 blocked, -1 seen to escape
        known = np.abs(b)

        def evidence(sel, sign):
            # consistent minus inconsistent, over the rays with a known outcome
            # (plus 10% of all, so a handful of known rays cannot score high)
            return sign * b[:, sel].sum(axis=1) / (known[:, sel].sum(axis=1) + 0.1 * sel.sum())

        lit_evidence = evidence(is_lit, -1.0)
        shadow_evidence = evidence(~is_lit, 1.0)
        both = np.minimum(lit_evidence, shadow_evidence)
        score = np.where(both > 0, 0.5 * (lit_evidence + shadow_evidence), both)
        return score, blocked[:, is_lit].mean(axis=1)

    score.n_lit, score.n_shadow = len(p_lit), len(p_sh)
    return score


def search_hemisphere(score, plane_normal, plateau: float = 0.01, n_coarse: int = 450, n_fine: int = 100,
                      cone_deg: float = 6.0):
    """The best of ``score`` (directions (K, 3) -> (K,)) over the hemisphere above the plane:
    ``n_coarse`` directions (450: ~5 degrees apart), then ``n_fine`` within ``cone_deg`` of each of the
    best three; the answer is the
    score-weighted mean of the directions scoring within ``plateau`` of the best (a flat top, as from a
    shadow a few pixels long, would otherwise give one edge of it).

    Returns
    -------
    (direction (3,), best score, every direction tried (K, 3), their scores (K,))
    """
    coarse = hemisphere_directions(plane_normal, n_coarse)
    s = score(coarse)
    best = coarse[np.argsort(-s)[:3]]
    fine = np.concatenate([hemisphere_directions(plane_normal, n_fine, cone=(b, cone_deg)) for b in best])
    all_d = np.concatenate([coarse, fine])
    all_s = np.concatenate([s, score(fine)])
    top = all_s >= all_s.max() - plateau
    v = normalize((all_d[top] * (all_s[top, None] + 1e-6)).sum(axis=0))
    return v, float(all_s.max()), all_d, all_s


def sun_visibility_search(scorer, plane_normal) -> VisibilitySearch:
    """Initial sun direction from the geometry (see the module docstring): :func:`search_hemisphere` of
    the visibility score.

    Parameters
    ----------
    scorer : callable
        From :func:`visibility_scorer` (its ``n_lit`` and ``n_shadow`` are copied into the result).
    plane_normal : (3,) array
        The receiving plane's normal, camera space; directions are kept within 87 degrees of it.

    Returns
    -------
    VisibilitySearch
        ``direction``: (3,) unit vector towards the sun, the score-weighted mean of the directions scoring
        within 0.01 of the best; ``score``: the best score; ``directions`` (K, 3) and ``scores`` (K,): every
        direction tried; ``n_lit``, ``n_shadow``: the scorer's sample counts.

    References
    ----------
    Projective-shading paper, §3.1.2 (the initial direction v' as the brightest direction).
    """
    v, best, all_d, all_s = search_hemisphere(lambda d: scorer(d)[0], plane_normal)
    return VisibilitySearch(v, best, all_d, all_s, scorer.n_lit, scorer.n_shadow)


def wall_normals(normal, valid, plane_normal, k: int = 4, min_frac: float = 0.02) -> list:
    """Normals of the large surfaces perpendicular to the receiving plane (walls).

    Parameters
    ----------
    normal : (H, W, 3) array
        Unit normals, camera space.
    valid : (H, W) bool array
        Pixels with known geometry.
    plane_normal : (3,) array
        The receiving plane's normal.
    k : int
        Clusters of k-means over the normals with ``|n . N_o| < 0.2``.
    min_frac : float
        Least size of a wall, as a fraction of the valid pixels.

    Returns
    -------
    list of (3,) float64 unit vectors
        The cluster centres holding at least ``min_frac`` of the valid pixels; empty when fewer than
        ``max(50, min_frac x valid pixels)`` normals are near-perpendicular to the plane.
    """
    n_o = normalize(plane_normal)
    N = normal[valid].astype(np.float32)
    N = N[np.abs(N @ n_o) < 0.2]
    if len(N) < max(50, int(min_frac * valid.sum())):
        return []
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-3)
    sub = N[:: max(1, len(N) // 20000)]
    k = min(k, len(sub))
    cv2.setRNGSeed(0)      # k-means++ draws from OpenCV's global RNG: seeded, the estimate is the same every call
    labels, centers = cv2.kmeans(sub, k, None, crit, 2, cv2.KMEANS_PP_CENTERS)[1:]
    counts = np.bincount(labels.ravel(), minlength=k) * (len(N) / len(sub))
    return [normalize(c) for c, n in zip(centers, counts) if n >= min_frac * valid.sum()]


def mark_wall_parallel(edges: list, walls: list, tol_deg: float = 5.0) -> None:
    """Flag shadow edges that run parallel to a wall (Manhattan-world prior): in
    a room they are usually cast by a bar parallel to that wall (a sill, a
    lintel, a blind slat), which breaks the normal-aligned-occluder
    assumption; they keep a tenth of their weight.

    Parameters
    ----------
    edges : list of ShadowEdge
        Updated in place: ``wall_parallel`` is set when ``|e_s . w| < sin(tol_deg)`` for a wall normal ``w``.
    walls : list of (3,) arrays
        Unit wall normals (:func:`wall_normals`).
    tol_deg : float
        Angular tolerance in degrees.

    Returns
    -------
    None
    """
    for e in edges:
        e.wall_parallel = any(abs(e.e_s @ w) < np.sin(np.radians(tol_deg)) for w in walls)


def edge_families(edges: list, max_families: int = 3, tol_deg: float = 4.0) -> list:
    """Group edges whose planes Pi agree (|m_i . m_j| > cos tol); the families'
    mean plane normals, most total edge length first.

    Parameters
    ----------
    edges : list of ShadowEdge
    max_families : int
    tol_deg : float
        The tolerance, in degrees, between two planes of a family.

    Returns
    -------
    list of (3,) float64 unit vectors
        At most ``max_families`` plane normals m, each the weighted mean (signs aligned) of its members;
        empty without edges.

    Notes
    -----
    Greedy: each family is seeded by the free edge whose plane the most weight of free edges shares.
    Lengths count by :attr:`ShadowEdge.weight` (a tenth for wall-parallel edges).
    """
    if not edges:
        return []
    M = np.array([e.m for e in edges])
    w = np.array([e.weight for e in edges])
    return [m for _, m, _ in parallel_families(M, w, max_families, tol_deg)]


def parallel_families(V, w, max_families: int, tol_deg: float) -> list:
    """Greedy grouping of unit vectors up to sign: each family is seeded by the free vector that the
    most weight of free vectors is parallel to (within ``tol_deg``, either sign; ties to the later
    index), and takes all of them.

    Parameters
    ----------
    V : (N, 3) unit vectors; w : (N,) weights
    max_families : int
    tol_deg : float

    Returns
    -------
    list of (total weight, (3,) weighted mean of the members with their signs aligned to the seed's,
    (N,) bool members), heaviest first.
    """
    cos_t = np.cos(np.radians(tol_deg))
    free, fams = np.ones(len(V), bool), []
    while free.any() and len(fams) < max_families:
        total, h = max((w[free & (np.abs(V @ V[h]) > cos_t)].sum(), h) for h in np.flatnonzero(free))
        member = free & (np.abs(V @ V[h]) > cos_t)
        signs = np.sign(V[member] @ V[h])
        fams.append((float(total), normalize((V[member] * (signs * w[member])[:, None]).sum(axis=0)), member))
        free &= ~member
    return fams


def sun_from_shading_and_edges(fit: ShadingFit, families: list, plane_normal, scorer=None):
    """The shading fit's rows ``n_k . b = d_k`` plus one edge family's plane
    (``m . b = 0``): with two surface orientations lit (floor and a wall) this
    fixes all three components of ``b = L v``. Every family is tried; the
    solution above the plane whose rays from sunlit pixels are blocked least
    (then the longest family) wins. Returns None if no system has rank 3.

    Parameters
    ----------
    fit : ShadingFit or None
        Its ``rows`` (cluster normals) and ``rhs`` (direct shading); None or no rows gives None.
    families : list of (3,) arrays
        Edge-family plane normals m (:func:`edge_families`), longest first.
    plane_normal : (3,) array
        The receiving plane's normal; a solution counts as above it when ``v . N_o > 0.05``.
    scorer : callable, optional
        From :func:`visibility_scorer`; without it the first candidate wins.

    Returns
    -------
    (3,) float64 or None
        Unit direction towards the sun, camera space.

    Notes
    -----
    A system has rank 3 here when its third singular value is at least a tenth of the first.
    """
    if fit is None or not fit.rows:
        return None
    A0, r0 = np.array(fit.rows), np.array(fit.rhs)
    cands = []
    for m in families:
        A = np.vstack([A0, m])
        sv = np.linalg.svd(A, compute_uv=False)
        if len(sv) < 3 or sv[2] < 0.1 * sv[0]:
            continue
        b, *_ = np.linalg.lstsq(A, np.append(r0, 0.0), rcond=None)
        if np.linalg.norm(b) == 0:
            continue
        v = normalize(b)
        if v @ normalize(plane_normal) > 0.05:
            cands.append(v)
    if not cands:
        return None
    if scorer is None or len(cands) == 1:
        return cands[0]
    blocked = scorer(np.array(cands))[1]
    return cands[int(np.argmin(blocked + 1e-3 * np.arange(len(cands))))]


def sun_from_edge_plane(edges: list, plane_normal, scorer=None, zenith_deg: float = 45.0):
    """Fallback when neither an envmap nor the geometry gives v': the plane Pi
    with the most shadow-edge length (normal-aligned occluders) fixes the sun's
    azimuth up to sign; sign and zenith (20-75 degrees) are those the visible
    geometry explains best (visibility score minus the fraction of sunlit
    pixels whose rays it blocks), ties going to the prior ``zenith_deg``.
    Returns None without edges.

    Parameters
    ----------
    edges : list of ShadowEdge
    plane_normal : (3,) array
        The receiving plane's normal; zenith angles are measured from it.
    scorer : callable, optional
        From :func:`visibility_scorer`. Without it the answer is the ``+`` sign at ``zenith_deg``.
    zenith_deg : float
        The prior zenith angle, in degrees.

    Returns
    -------
    (3,) float64 or None
        Unit direction towards the sun, camera space; None also when the chosen edge plane is parallel to
        the receiving plane (``m x N_o`` ~ 0).

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (v lies in the plane Pi = span(e_a, e_s)).
    """
    if not edges:
        return None
    n = normalize(plane_normal)
    M = np.array([e.m for e in edges])
    w = np.array([e.weight for e in edges])
    # the edge whose plane the most edge weight shares (its own plane, not the
    # family mean of edge_families: the recorded benchmark used this)
    support = [(w[np.abs(M @ M[h]) > np.cos(np.radians(4.0))].sum(), h) for h in range(len(edges))]
    t = np.cross(M[max(support)[1]], n)
    if np.linalg.norm(t) < 1e-6:
        return None
    t = normalize(t)
    a = np.radians(zenith_deg)
    if scorer is None:
        return np.cos(a) * n + np.sin(a) * t
    # both signs and zeniths 20-75 degrees: the visible geometry may rule some out
    # (rays from sunlit pixels that would hit a wall in view); ties go to the prior
    zen = np.radians(np.arange(20.0, 76.0, 5.0))
    cands = np.concatenate([np.cos(zen)[:, None] * n + sg * np.sin(zen)[:, None] * t for sg in (1, -1)])
    score, blocked = scorer(cands)
    key = score - blocked - 1e-3 * np.abs(np.degrees(np.concatenate([zen, zen])) - zenith_deg)
    return cands[int(np.argmax(key))]


@dataclass
class ShadingFit:
    direction: np.ndarray | None
    strength: float              # |L v| in shading units
    rank: int                    # independent normals used (3 = fully determined)
    clusters: list = field(default_factory=list)
    rows: list = field(default_factory=list)     # cluster normals n_k
    rhs: list = field(default_factory=list)      # direct shading d_k = n_k . (L v)


def sun_from_shading(shading, normal, regions: SunlitRegions, k: int = 6, min_pixels: int = 40) -> ShadingFit:
    """Directional light + ambient per normal cluster: for each cluster with
    both sunlit and shadowed pixels, ``median S_lit - median S_shadow = n . b``;
    ``b = L v`` by least squares (minimum norm where the normals do not span).

    Parameters
    ----------
    shading : (H, W, 3) or (H, W) array, SPEC radiance units
        Its luminance is fitted.
    normal : (H, W, 3) array
        Unit normals, camera space.
    regions : SunlitRegions
        Only its ``lit`` and ``shadow`` pixels are clustered.
    k : int
        Number of k-means clusters of the normals.
    min_pixels : int
        Least sunlit and least shadowed pixels for a cluster to count.

    Returns
    -------
    ShadingFit
        ``direction``: (3,) unit ``b / |b|`` towards the sun, or None (fewer than ``k`` pixels, or no cluster
        with a positive lit-minus-shadow difference); ``strength``: ``|b|`` in shading (luminance) units;
        ``rank``: of the cluster normals used (tolerance 0.1; 3 = fully determined); ``clusters``, ``rows``
        (cluster normals, the mean normal of their sunlit pixels) and ``rhs`` (direct shading).
    """
    Y = luminance(shading)
    ok = regions.lit | regions.shadow
    N = normal[ok].astype(np.float32)
    if len(N) < k:
        return ShadingFit(None, 0.0, 0)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-3)
    sub = N[:: max(1, len(N) // 20000)]
    cv2.setRNGSeed(0)      # as in wall_normals: the same clusters every call
    _, _, centers = cv2.kmeans(sub, k, None, crit, 2, cv2.KMEANS_PP_CENTERS)
    labels = np.argmax(normal.reshape(-1, 3).astype(np.float32) @ centers.T, axis=1).reshape(Y.shape)
    rows, rhs, clusters = [], [], []
    for j in range(k):
        m = labels == j
        lit, sh = m & regions.lit, m & regions.shadow
        if lit.sum() < min_pixels or sh.sum() < min_pixels:
            continue
        n = normalize(normal[lit].mean(axis=0))
        dlt = float(np.median(Y[lit]) - np.median(Y[sh]))
        if dlt <= 0:
            continue
        rows.append(n)
        rhs.append(dlt)
        clusters.append({"normal": n.tolist(), "direct": dlt, "pixels": int(lit.sum())})
    if not rows:
        return ShadingFit(None, 0.0, 0)
    A = np.array(rows)
    b, *_ = np.linalg.lstsq(A, np.array(rhs), rcond=None)
    rank = int(np.linalg.matrix_rank(A, tol=0.1))
    L = float(np.linalg.norm(b))
    return ShadingFit(b / L if L > 0 else None, L, rank, clusters, rows, rhs)


@dataclass
class ShadowEdge:
    p0: np.ndarray               # pixel endpoints (col, row), working resolution
    p1: np.ndarray
    e_s: np.ndarray              # shadow direction (3D, unit)
    e_a: np.ndarray              # assumed occluder direction (mean normal, unit)
    m: np.ndarray                # normal of the plane Pi = span(e_a, e_s)
    length: float                # pixels
    inlier: bool = False
    wall_parallel: bool = False  # runs along a wall seen in the photo (see mark_wall_parallel)

    @property
    def weight(self) -> float:
        """The edge's RANSAC and family weight: its length in pixels, a tenth of it when wall-parallel."""
        return self.length * (0.1 if self.wall_parallel else 1.0)


def _pixel_3d(camera, depth, p):
    """The 3D point seen at continuous pixel ``p`` (depth of the pixel it falls in)."""
    c, r = int(np.clip(p[0], 0, depth.shape[1] - 1)), int(np.clip(p[1], 0, depth.shape[0] - 1))
    return camera.unproject(np.array([[p[0], p[1]]], np.float64), np.array([depth[r, c]]))[0]


@dataclass
class SunFromPairs:
    """The sun from the user's occluder / shadow point pairs (:func:`sun_from_point_pairs`)."""

    direction: np.ndarray        # camera space, towards the sun
    per_pair: list               # each pair's direction
    spread_deg: float            # the largest angle between a pair's direction and the mean

    def record(self) -> dict:
        """Each line's direction and the spread, for the run record (the direction is its ``sun_direction``)."""
        return {"sun_lines_directions": [d.tolist() for d in self.per_pair], "sun_lines_spread_deg": self.spread_deg}


def sun_from_point_pairs(camera, depth, pairs) -> SunFromPairs:
    """The sun direction from pairs (occluder point, its shadow's point) in an
    image with depth: a point on an occluder (a window corner, a table corner)
    and the point where its shadow falls, both on the depth map's surfaces,
    give the direction ``X_occluder - X_shadow`` exactly (the ray from the
    shadow to the sun passes the occluder). Several pairs are averaged (the
    mean of the unit directions) and their disagreement is reported.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth, 0 or non-finite = unknown
    pairs : sequence of (x_o, y_o, x_s, y_s), continuous pixel coordinates of the
        working image (pixel centres at +0.5); each point takes the depth of the
        pixel it falls in, along its exact ray.

    Returns
    -------
    SunFromPairs

    Raises
    ------
    ParameterError
        A point without depth, or a pair whose points coincide in 3D.
    """
    dirs = []
    for i, (xo, yo, xs, ys) in enumerate(pairs):
        pts = []
        for name, (x, y) in (("occluder", (xo, yo)), ("shadow", (xs, ys))):
            c, r = int(np.floor(x)), int(np.floor(y))
            z = depth[r, c] if 0 <= r < depth.shape[0] and 0 <= c < depth.shape[1] else np.nan
            if not (np.isfinite(z) and z > 0):
                raise ParameterError(f"sun line {i + 1}: the {name} point has no depth; "
                                     "draw it on a visible surface")
            pts.append(_pixel_3d(camera, depth, (x, y)))
        d = pts[0] - pts[1]
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            raise ParameterError(f"sun line {i + 1}: the occluder and shadow points are the same 3D point")
        dirs.append(d / n)
    if not dirs:
        raise ParameterError("no sun line given")
    mean = np.mean(dirs, axis=0)
    mean /= np.linalg.norm(mean)
    spread = max(float(np.degrees(np.arccos(np.clip(d @ mean, -1, 1)))) for d in dirs)
    return SunFromPairs(direction=mean, per_pair=dirs, spread_deg=spread)


def shadow_edges(regions: SunlitRegions, camera, depth, normal, min_frac: float = 0.02) -> list:
    """Straight shadow edges (OpenCV LSD on the blurred sunlit mask) that lie on
    one surface; each with its occluder direction (normal-aligned occluder).

    Parameters
    ----------
    regions : SunlitRegions
        Its ``lit`` mask, blurred by a 1-pixel Gaussian, is what LSD sees.
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) or (H, W, 1) array
        z-depth.
    normal : (H, W, 3) array
        Unit normals, camera space.
    min_frac : float
        Least edge length, as a fraction of the image diagonal.

    Returns
    -------
    list of ShadowEdge
        ``p0``, ``p1``: LSD endpoints (col, row) in depth-map pixels; ``e_s``: unit 3D shadow direction
        (between the points at 10% and 90% of the edge, projected into the surface); ``e_a``: the mean
        normal of six samples 3 px either side at 10%, 50% and 90% of the edge; ``m``: unit ``e_a x e_s``;
        ``length`` in pixels.

    Notes
    -----
    An edge is kept when all six samples have valid geometry, their normals are within 15 degrees of their
    mean, and the 3D points across the edge are within 2% of their depth of one plane.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (shadow edges e_s, normal-aligned occluders e_a).
    R. Grompone von Gioi et al., "LSD: a Fast Line Segment Detector with a False Detection Control",
    IEEE TPAMI 32(4), 2010 (OpenCV's ``createLineSegmentDetector``).
    """
    d = np.asarray(depth, np.float32)
    d = d[..., 0] if d.ndim == 3 else d
    h, w = d.shape
    img = cv2.GaussianBlur(regions.lit.astype(np.float32), (0, 0), 1.0)
    img = (img * 255).astype(np.uint8)
    lsd = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD)
    lines = lsd.detect(img)[0]
    if lines is None:
        return []
    min_len = min_frac * np.hypot(w, h)
    valid = valid_geometry(d, normal)
    out = []
    for x0, y0, x1, y1 in lines.reshape(-1, 4):
        p0, p1 = np.array([x0, y0]), np.array([x1, y1])
        L = float(np.linalg.norm(p1 - p0))
        if min_len > L:
            continue
        t = (p1 - p0) / L
        side = np.array([-t[1], t[0]]) * 3.0
        samples = [p0 + (p1 - p0) * a + s * side for a in (0.1, 0.5, 0.9) for s in (-1, 1)]
        ok = True
        nrm, pts = [], []
        for q in samples:
            c, r = int(q[0]), int(q[1])
            if not (0 <= c < w and 0 <= r < h and valid[r, c]):
                ok = False
                break
            nrm.append(normal[r, c])
            pts.append(_pixel_3d(camera, d, (c + 0.5, r + 0.5)))
        if not ok:
            continue
        nrm, pts = np.array(nrm, np.float64), np.array(pts)
        mean_n = normalize(nrm.mean(axis=0))
        # one surface: the same normal, and the points across the edge on one plane
        off = np.abs((pts[1::2] - pts[0::2]) @ mean_n) / pts[0::2, 2]
        if (nrm @ mean_n).min() < np.cos(np.radians(15)) or (off > 0.02).any():
            continue
        X0 = _pixel_3d(camera, d, p0 + 0.1 * (p1 - p0))
        X1 = _pixel_3d(camera, d, p0 + 0.9 * (p1 - p0))
        e_s = X1 - X0
        e_s = e_s - (e_s @ mean_n) * mean_n        # keep it in the receiving surface
        if np.linalg.norm(e_s) < 1e-9:
            continue
        e_s = normalize(e_s)
        m = np.cross(mean_n, e_s)
        out.append(ShadowEdge(p0, p1, e_s, mean_n, normalize(m), L))
    return out


@dataclass
class Refinement:
    direction: np.ndarray
    used_edges: int
    note: str


def refine_with_edges(v_init, edges: list, inlier_deg: float = 4.0,
                      max_plane_dev_deg: float = 12.0) -> Refinement:
    """RANSAC over the edges' planes Pi (hypothesis: v' projected onto one
    edge's plane; inliers: edges whose plane holds that direction within
    ``inlier_deg``; most weight wins), then v' projected onto the inliers'
    mean plane.

    Parameters
    ----------
    v_init : (3,) array
        The initial direction v' towards the sun, camera space.
    edges : list of ShadowEdge
        Every edge is a hypothesis; ``inlier`` is set in place.
    inlier_deg : float
        An edge is an inlier when ``|m . v_h| < sin(inlier_deg)``.
    max_plane_dev_deg : float
        Hypotheses whose projected direction ``v_h`` is more than this many degrees from v' are skipped.

    Returns
    -------
    Refinement
        ``direction``: (3,) float64 unit vector (v' normalised when nothing is refined); ``used_edges``: the
        number of inliers (0 = not refined); ``note``: a sentence for the record.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (projection of v' onto the planes Pi of the inliers of a
    RANSAC-like search; Fischler & Bolles 1981).
    """
    v0 = normalize(v_init)
    if not edges:
        return Refinement(v0, 0, "no usable shadow edges")
    M = np.array([e.m for e in edges])
    wts = np.array([e.weight for e in edges])
    sin_in = np.sin(np.radians(inlier_deg))
    best, best_w = None, 0.0
    for h in range(len(edges)):
        mh = M[h]
        vh = v0 - (v0 @ mh) * mh
        if np.linalg.norm(vh) < 1e-9:
            continue
        vh = normalize(vh)
        if np.degrees(np.arccos(np.clip(vh @ v0, -1, 1))) > max_plane_dev_deg:
            continue
        inl = np.abs(M @ vh) < sin_in
        wsum = float(wts[inl].sum())
        if wsum > best_w:
            best, best_w = inl, wsum
    for e in edges:
        e.inlier = False
    if best is None:
        return Refinement(v0, 0, f"no shadow-edge plane within {max_plane_dev_deg:g} deg of the initial direction")
    for e, flag in zip(edges, best):
        e.inlier = bool(flag)
    # project v' onto the inliers' plane: their weighted mean normal (signs aligned)
    Mi, wi = M[best], wts[best]
    ref = Mi[np.argmax(wi)]
    m = normalize((Mi * (np.sign(Mi @ ref) * wi)[:, None]).sum(axis=0))
    v = normalize(v0 - (v0 @ m) * m)
    return Refinement(v, int(best.sum()), f"{int(best.sum())} of {len(edges)} shadow edges")


def limit_to_normal(v, normal, max_deg: float = 70.0) -> np.ndarray:
    """Rotate v towards the plane normal so that it is at most ``max_deg`` from it.

    Parameters
    ----------
    v : (3,) array
        Direction towards the sun.
    normal : (3,) array
        The proxy plane's normal N_o.
    max_deg : float
        Largest angle from the normal, in degrees.

    Returns
    -------
    (3,) float64
        Unit vector: ``v`` normalised when within ``max_deg``, else the direction ``max_deg`` from the
        normal in the plane of ``v`` and the normal (the normal itself when ``v`` is antiparallel to it).

    References
    ----------
    Projective-shading paper, §3.1.2 (deviation from N_o limited to 70 degrees).
    """
    v, n = normalize(v), normalize(normal)
    ang = np.degrees(np.arccos(np.clip(v @ n, -1, 1)))
    if ang <= max_deg:
        return v
    t = v - (v @ n) * n
    if np.linalg.norm(t) < 1e-9:
        return n
    t = normalize(t)
    a = np.radians(max_deg)
    return np.cos(a) * n + np.sin(a) * t


# ---------------------------------------------------------------------------
# A sunlit patch cast through an opening out of view (issue 16, item 2)
# ---------------------------------------------------------------------------

#: The window height (head minus sill) the elevation prior assumes, metres: residential windows are
#: mostly 1.0-1.6 m tall (the projective paper's rooms and the benchmark's are in that range).
WINDOW_HEIGHT_M = 1.3
#: The sun's angular diameter, radians (0.53 degrees): a penumbra is this times the distance to the occluder.
SUN_DIAMETER_RAD = np.radians(0.53)
#: The cues :func:`from_opening_patch` scores (:func:`opening_hypotheses`; bench/sun_photo_eval.py's
#: ablation changes it).
OPENING_CUES = ("family", "penumbra", "visibility")
#: An estimate at least this confident is not flagged as uncertain (:meth:`SunEstimate.uncertainty`): on
#: the benchmark the confident estimates' median error is under 5 degrees (docs/benchmarks.md, issue 16).
CONFIDENT = 0.5


@dataclass
class Rival:
    """A sun hypothesis and its score (higher is better; each estimator's own scale), for the record."""

    direction: np.ndarray
    score: float
    source: str

    def record(self) -> dict:
        """``direction``, ``score``, ``source`` (JSON-serialisable)."""
        return {"direction": self.direction.tolist(), "score": float(self.score), "source": self.source}


@dataclass
class PatchFamily:
    """Parallel shadow edges on the receiving plane (one direction, in the plane)."""

    direction: np.ndarray        # (3,) unit, in the plane (sign arbitrary)
    members: np.ndarray          # indices into the edge list
    weight: float                # total length, pixels
    manhattan_deg: float         # angle to the nearest wall base direction or its perpendicular (90 = no wall)


def patch_families(edges: list, plane_normal, walls: list, tol_deg: float = 6.0) -> list:
    """The two longest families of parallel shadow edges lying on the receiving plane, each with its
    angle to the room's Manhattan directions (the seen walls' bases and their perpendiculars).

    Parameters
    ----------
    edges : list of ShadowEdge
        Those whose surface normal ``e_a`` is within 10 degrees of ``plane_normal`` are used.
    plane_normal : (3,) array
    walls : list of (3,) arrays
        Unit wall normals (:func:`wall_normals`); without walls every ``manhattan_deg`` is 90.
    tol_deg : float
        Directions within this angle (either sign) are one family.

    Returns
    -------
    list of PatchFamily
        At most two, heaviest first.
    """
    n = normalize(plane_normal)
    idx = [i for i, e in enumerate(edges) if abs(e.e_a @ n) > np.cos(np.radians(10.0))]
    if not idx:
        return []
    D = np.array([edges[i].e_s for i in idx])
    D = D - (D @ n)[:, None] * n
    D /= np.maximum(np.linalg.norm(D, axis=1, keepdims=True), 1e-12)
    w = np.array([edges[i].length for i in idx])
    bases = [normalize(np.cross(n, wn)) for wn in walls if np.linalg.norm(np.cross(n, wn)) > 0.5]
    fams = []
    for total, f, mem in parallel_families(D, w, 2, tol_deg):
        ang = [np.degrees(np.arcsin(min(1.0, abs(float(f @ b))))) for b in bases]
        man = min([min(a, 90.0 - a) for a in ang], default=90.0)
        fams.append(PatchFamily(f, np.asarray(idx)[mem], total, float(man)))
    return fams


def _plane_points(camera, plane_normal, offset, pix):
    """Where the rays through continuous pixels ``pix`` (N, 2) meet the plane ``n . X = offset``
    (:func:`~sunlit.geometry.plane.ray_plane_intersection`; NaN where a ray misses it)."""
    plane = Plane(point=offset * np.asarray(plane_normal, np.float64), normal=plane_normal)
    return ray_plane_intersection(np.zeros(3), camera.rays(np.atleast_2d(np.asarray(pix, np.float64))), plane)[1]


def penumbra_samples(edges: list, members, shading, camera, plane_normal, offset, n_along: int = 7,
                     half_px: float = 7.0):
    """Penumbra widths across shadow edges on a plane: at ``n_along`` places along each edge the
    shading's luminance is read across it (+-``half_px`` pixels, bilinear, 4 samples per pixel) and
    the distance between its 20% and 80% levels (of the 5th-95th percentile range) is converted to
    metres on the plane. For a uniform disk sun the 20-80% rise is 0.4919 of the full penumbra (the
    disk's segment areas), so the width is 0.49 x the sun's diameter x the distance to the occluder
    (tests/lighting/test_sun_opening.py checks it in closed form).

    Returns
    -------
    (points, widths, footprints)
        (K, 3) plane points of the samples, (K,) widths in metres and (K,) metres per pixel across the
        edge there (the part of a width the image's own blur makes); a sample is dropped when the lit
        side is not 1.3x the shadowed side or a ray misses the plane.
    """
    Y = luminance(shading).astype(np.float32)
    Y = np.where(np.isfinite(Y), Y, 0.0).astype(np.float32)
    s = np.linspace(-half_px, half_px, int(4 * half_px) + 1)
    P, W, F = [], [], []
    for k in members:
        e = edges[k]
        t = (e.p1 - e.p0) / max(np.linalg.norm(e.p1 - e.p0), 1e-9)
        nn = np.array([-t[1], t[0]])
        for a in np.linspace(0.15, 0.85, n_along):
            c = e.p0 + a * (e.p1 - e.p0)
            q = c[None] + s[:, None] * nn[None]
            # LSD endpoints are continuous coordinates; remap samples at pixel centres (c - 0.5)
            prof = cv2.remap(Y, (q[:, 0] - 0.5).astype(np.float32)[None], (q[:, 1] - 0.5).astype(np.float32)[None],
                             cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0]
            lo, hi = np.percentile(prof, 5), np.percentile(prof, 95)
            if not hi >= 1.3 * max(lo, 1e-9):
                continue
            f = (prof - lo) / (hi - lo)
            ss = s
            if f[0] > f[-1]:
                f, ss = f[::-1], -s[::-1]
            f = np.maximum.accumulate(f)
            x20, x80 = np.interp(0.2, f, ss), np.interp(0.8, f, ss)
            X = _plane_points(camera, plane_normal, offset, [c + x20 * nn, c + x80 * nn, c - nn, c + nn])
            P.append(_plane_points(camera, plane_normal, offset, [c])[0])
            W.append(float(np.linalg.norm(X[1] - X[0])))
            F.append(float(np.linalg.norm(X[3] - X[2])) / 2.0)
    P, W, F = np.array(P).reshape(-1, 3), np.array(W), np.array(F)
    keep = np.isfinite(P).all(axis=1) & np.isfinite(W) & np.isfinite(F)      # rays that meet the plane
    return P[keep], W[keep], F[keep]


def penumbra_gradient(points, widths, footprints, direction):
    """How the penumbra widens along ``direction``: the least-squares slope of ``width ~ b0 + b1 (p .
    direction) + b2 footprint`` and its t statistic (``b1 / se(b1)``). Positive: wider towards
    ``+direction``, so the occluders (and the sun) lie towards ``-direction``. (0, 0) with fewer than 8
    samples."""
    if len(widths) < 8:
        return 0.0, 0.0
    A = np.stack([np.ones_like(widths), points @ direction, footprints], axis=1)
    coef, *_ = np.linalg.lstsq(A, widths, rcond=None)
    resid = widths - A @ coef
    dof = max(len(widths) - 3, 1)
    cov = np.linalg.pinv(A.T @ A) * float(resid @ resid) / dof
    se = float(np.sqrt(max(cov[1, 1], 1e-30)))
    return float(coef[1]), float(coef[1] / se)


@dataclass
class OpeningHypothesis:
    """A sun through an out-of-view opening whose sill and head cast the ``sill`` family's edges and
    whose jambs (vertical) cast the ``jamb`` family's."""

    direction: np.ndarray
    jamb: int                    # index of the jamb family (0 or 1)
    sign: int                    # +1: the sun's azimuth along +families[jamb].direction
    zenith_deg: float
    patch_depth_m: float         # the patch's extent perpendicular to the window wall
    family_term: float
    penumbra_term: float
    visibility_term: float
    wall_inward: np.ndarray | None = None     # (3,) the window wall's inward normal n_in
    patch_points: np.ndarray | None = None    # (K, 3) lit points of the patch (a subsample)

    @property
    def score(self) -> float:
        """The sum of the three terms (log-odds-like; see :func:`opening_hypotheses`)."""
        return self.family_term + self.penumbra_term + self.visibility_term


def opening_hypotheses(edges: list, families: list, camera, shading, plane_normal, offset, lit_points,
                       scorer=None, window_height: float | None = None, use=OPENING_CUES):
    """The sun from a sunlit patch cast on the receiving plane through an opening out of view: four
    hypotheses (which family is the sill's, which way the sun is), each scored.

    A window in a wall casts a parallelogram: its sill and head cast edges parallel to the wall's base
    (so to one of the room's Manhattan directions), its vertical jambs cast edges along the sun's
    azimuth. For a hypothesis (sill family ``s``, jamb family ``a``, sign) the azimuth is ``h = +-a``,
    the wall's inward normal ``n_in`` is perpendicular to ``s`` and faces away from the sun, and the lit
    patch's extent along ``n_in``, ``L`` (1st to 99th percentile of ``lit_points``), is the window's
    height times ``tan(zenith) (-h . n_in)``; the window-height prior ``window_height`` gives the zenith.

    Scores (summed; which ``use`` includes):

    - ``family``: the sill family is the more Manhattan-aligned one: ``clip((m_jamb - m_sill) / 2 deg,
      -3, 3) / 2`` (no walls in view: 0);
    - ``penumbra``: a penumbra is the distance to its occluder times the sun's 0.53 degrees, and that
      distance grows with the distance from the window's wall, so penumbrae widen along ``n_in``:
      ``clip(t / 2, -3, 3)`` with ``t`` the t statistic of :func:`penumbra_gradient` along ``n_in`` over
      both families' edges (the image's own blur regressed out);
    - ``visibility``: ``-10 x`` the fraction of sunlit samples whose ray towards the sun a surface in
      view blocks (:func:`visibility_scorer`; a seen wall cannot hold the opening).

    Parameters
    ----------
    edges : list of ShadowEdge
    families : list of PatchFamily
        :func:`patch_families`.
    camera : Camera
    shading : (H, W, 3) array
        Where the penumbrae are measured.
    plane_normal : (3,) array; offset : float
        The receiving plane ``n . X = offset``.
    lit_points : (K, 3) array
        Sunlit points on the plane.
    scorer : callable, optional
        :func:`visibility_scorer`.
    window_height : float
        Metres (:data:`WINDOW_HEIGHT_M`).
    use : tuple of str
        The cues scored (an ablation leaves some out).

    Returns
    -------
    list of OpeningHypothesis
        Best first; empty when there are not two families at least 20 degrees apart, fewer than 20 lit
        points, or no hypothesis has a patch extent of at least 2% of the plane's distance.

    References
    ----------
    Projective-shading paper, §3.1.2 (the sunlit region is the opening's projection; Fig. 5's planes of
    the jamb edges contain the sun). The family, penumbra and visibility cues and the window-height prior
    are this implementation's (issue 16, item 2), measured alone and together in docs/benchmarks.md.
    """
    n = normalize(plane_normal)
    window_height = WINDOW_HEIGHT_M if window_height is None else window_height
    lit_points = np.asarray(lit_points, np.float64).reshape(-1, 3)
    if (len(families) < 2 or len(lit_points) < 20
            or abs(families[0].direction @ families[1].direction) > np.cos(np.radians(20.0))):
        return []
    P = W = F = None
    if "penumbra" in use:
        P, W, F = penumbra_samples(edges, np.concatenate([f.members for f in families]), shading, camera, n,
                                   offset)
    out = []
    for j in (0, 1):
        a, sill = families[j], families[1 - j]
        fam = 0.0
        if "family" in use and min(a.manhattan_deg, sill.manhattan_deg) < 90.0:
            fam = float(np.clip((a.manhattan_deg - sill.manhattan_deg) / 2.0, -3, 3)) / 2.0
        for sign in (1, -1):
            h = sign * a.direction
            n_in = normalize(np.cross(n, sill.direction))
            n_in = n_in if n_in @ h < 0 else -n_in
            c = float(-h @ n_in)
            lo, hi = np.percentile(lit_points @ n_in, [1, 99])
            L = float(hi - lo)
            if 0.02 * abs(offset) > L or c < 0.05:
                continue
            z = np.arctan2(L, window_height * c)
            v = np.cos(z) * n + np.sin(z) * h
            pt = 0.0
            if P is not None:
                pt = float(np.clip(penumbra_gradient(P, W, F, n_in)[1] / 2.0, -3, 3))
            vt = 0.0
            if scorer is not None and "visibility" in use:
                vt = -10.0 * float(scorer(v[None])[1][0])
            out.append(OpeningHypothesis(v, j, sign, float(np.degrees(z)), L, fam, pt, vt, n_in,
                                         lit_points[:: max(1, len(lit_points) // 2000)]))
    return sorted(out, key=lambda hy: -hy.score)


@dataclass
class SunEstimate:
    direction: np.ndarray
    initial: np.ndarray
    initial_source: str
    refined: bool
    notes: list
    regions: SunlitRegions | None = None
    edges: list = field(default_factory=list)
    search: VisibilitySearch | None = None
    shading_fit: ShadingFit | None = None
    tried: list = field(default_factory=list)    # names of the initial estimators tried, in order
    rivals: list = field(default_factory=list)   # Rival: the best other hypotheses, best first
    confidence: float = 0.0                      # in [0, 1]: how clearly the answer beats its rivals
    irradiance: np.ndarray | None = None         # the sun's irradiance from the shading (SPEC units, RGB)
    opening: OpeningHypothesis | None = None     # from_opening_patch's answer (the window out of view)
    occluder_score: object = None                # from_occluder_projection's scorer (the sky check reuses it)

    def on_side(self, side: str) -> SunEstimate:
        """The estimate with the sun on ``side`` (``"left"`` or ``"right"`` of the view: the sign of the
        direction's camera-space x): itself when it is, else its best rival that is (the estimate then
        becomes a rival). For an uncertain estimate whose rivals are the answer's mirror images.

        Raises
        ------
        ParameterError
            When neither the estimate nor any rival puts the sun there.
        """
        sign = {"left": -1.0, "right": 1.0}[side]
        if sign * self.direction[0] > 0:
            return self
        for i, r in enumerate(self.rivals):
            if sign * r.direction[0] > 0:
                me = Rival(self.direction, float("nan"), f"the estimate ({self.initial_source})")
                rivals = [me] + self.rivals[:i] + self.rivals[i + 1:]
                return replace(self, direction=normalize(r.direction), initial=normalize(r.direction),
                               initial_source=f"{r.source} (--sun-side {side})", refined=False,
                               notes=self.notes + [f"--sun-side {side}: the best hypothesis on that side"],
                               rivals=rivals)
        raise ParameterError(f"--sun-side {side}: neither the estimate nor its rivals put the sun on the "
                             f"{side}; give --sun-lines or --sun-dir X,Y,Z")

    def uncertainty(self, confident: float | None = None) -> str | None:
        """The warning for an estimate whose confidence is below ``confident`` (default
        :data:`CONFIDENT`): its best rival and the remedies; None for a confident one."""
        if self.confidence >= (CONFIDENT if confident is None else confident):
            return None
        rival = ""
        if self.rivals:
            r = self.rivals[0]
            ang = float(np.degrees(np.arccos(np.clip(r.direction @ self.direction, -1, 1))))
            rival = f"; a rival ({r.source}) {ang:.0f} deg away fits nearly as well"
        return (f"the sun direction is uncertain (confidence {self.confidence:.2f}{rival}): check it with "
                "`sunlit sun --scene DIR -o overlay.png`, or give --sun-side left|right (its best hypothesis "
                "on that side), --sun-lines (a point on an occluder, then its shadow's) or --sun-dir X,Y,Z")

    def record(self) -> dict:
        """The estimate as a JSON-serialisable dict for the run record.

        Returns
        -------
        dict
            ``sun_direction``, ``sun_direction_initial``, ``sun_direction_source``, ``sun_refined``,
            ``sun_estimators_tried``, ``sun_notes``, ``shadow_edges`` (``total``, ``inliers``); with sunlit
            regions ``sunlit_threshold`` and ``sunlit_contrast``; with a search ``visibility_score``; with a
            shading-fit direction ``shading_fit_direction`` and ``shading_fit_rank``; always ``sun_confidence``
            and ``sun_rivals`` (each ``direction``, ``score``, ``source``, ``angle_to_sun_deg``); with an
            irradiance ``sun_irradiance_estimate`` (:func:`sun_irradiance_from_shading`).
        """
        rec = {"sun_direction": self.direction.tolist(), "sun_direction_initial": self.initial.tolist(),
               "sun_direction_source": self.initial_source, "sun_refined": self.refined,
               "sun_estimators_tried": list(self.tried), "sun_notes": list(self.notes),
               "shadow_edges": {"total": len(self.edges), "inliers": sum(e.inlier for e in self.edges)}}
        if self.regions is not None:
            rec["sunlit_threshold"] = self.regions.threshold
            rec["sunlit_contrast"] = self.regions.contrast
        if self.search is not None:
            rec["visibility_score"] = self.search.score
        if self.shading_fit is not None and self.shading_fit.direction is not None:
            rec["shading_fit_direction"] = self.shading_fit.direction.tolist()
            rec["shading_fit_rank"] = self.shading_fit.rank
        rec["sun_confidence"] = float(self.confidence)
        if self.irradiance is not None:
            rec["sun_irradiance_estimate"] = self.irradiance.tolist()
        rec["sun_rivals"] = [r.record() | {"angle_to_sun_deg": float(np.degrees(np.arccos(np.clip(
            r.direction @ self.direction, -1, 1))))} for r in self.rivals]
        return rec


@dataclass
class SunEvidence:
    """What the initial estimators look at: the scene, the sunlit regions,
    the shadow edges, and what earlier estimators computed (the visibility
    scorer, the shading fit), shared so that each is computed once."""

    camera: object
    depth: np.ndarray            # (H, W) z-depth
    normal: np.ndarray
    shading: np.ndarray
    plane_normal: np.ndarray     # unit
    envmap: np.ndarray | None
    receiver: np.ndarray | None
    point: np.ndarray | None
    min_score: float
    regions: SunlitRegions | None
    edges: list
    notes: list
    scorer: object = None
    search: VisibilitySearch | None = None
    fit: ShadingFit | None = None
    offset: float | None = None  # the receiving plane n . X = offset (camera space; negative)
    walls: list = field(default_factory=list)      # wall normals in view (wall_normals)
    rivals: list | None = None   # set by an estimator that ranks its own hypotheses
    jamb_edges: list = field(default_factory=list)   # from_opening_patch: indices of the jamb family's edges
    opening: object = None       # from_opening_patch: its best OpeningHypothesis
    confidence: float | None = None
    occluder_score: object = None  # from_occluder_projection: its scorer

    def shading_fit(self) -> ShadingFit:
        """The closed-form shading fit, computed once (:func:`sun_from_shading`) and kept in ``fit``.

        Returns
        -------
        ShadingFit
        """
        if self.fit is None:
            self.fit = sun_from_shading(self.shading, self.normal, self.regions)
        return self.fit


def from_envmap(ev: SunEvidence):
    """The paper's initial direction: the envmap's brightest direction.

    Parameters
    ----------
    ev : SunEvidence
        Reads ``envmap`` (None gives None); appends to ``notes`` when the map shows no sun.

    Returns
    -------
    (direction, source) or None
        ``direction``: (3,) float64 unit vector towards the sun, camera space (OpenCV axes).
        ``source``: the name recorded in ``SunEstimate.initial_source``, ``"envmap brightest direction"``.
        None when this estimator gives no direction; :func:`estimate_sun` then tries the next one.

    References
    ----------
    Projective-shading paper, §3.1.2 (:func:`sun_from_envmap`).
    """
    if ev.envmap is None:
        return None
    v = sun_from_envmap(ev.envmap)
    if v is None:
        ev.notes.append("the envmap shows no sun (no small peak 50x its mean)")
        return None
    return v, "envmap brightest direction"


def from_visibility(ev: SunEvidence):
    """The visibility search through the depth map (the opening the sun
    comes through and the occluders in view).

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions`` (None gives None); sets ``scorer`` and ``search``, and appends to ``notes``
        when the best score is below ``min_score``.

    Returns
    -------
    (direction, source) or None
        ``direction``: (3,) float64 unit vector towards the sun, camera space (OpenCV axes).
        ``source``: the name recorded in ``SunEstimate.initial_source``, ``"visibility search (score S)"``.
        None when this estimator gives no direction; :func:`estimate_sun` then tries the next one.

    References
    ----------
    Projective-shading paper, §3.1.2 (:func:`visibility_scorer`, :func:`sun_visibility_search`).
    """
    if ev.regions is None:
        return None
    ev.scorer = visibility_scorer(ev.camera, ev.depth, ev.normal, ev.regions, receiver=ev.receiver,
                                  point=ev.point)
    ev.search = sun_visibility_search(ev.scorer, ev.plane_normal)
    if ev.search.score >= ev.min_score:
        return ev.search.direction, f"visibility search (score {ev.search.score:.2f})"
    ev.notes.append(f"visibility search inconclusive (score {ev.search.score:.2f} < {ev.min_score})")
    return None


def occluder_projection_scorer(camera, depth, regions: SunlitRegions, receiver, plane_normal, offset: float,
                               n_points: int = 1500, min_height: float = 0.05, cell_frac: float = 1 / 64,
                               precision_exponent: float = 4.0, seed: int = 0):
    """A function scoring sun directions by where the occluders in view throw their shadows (issue 16,
    item 7: outdoors, the occluders are usually seen). Every pixel standing more than ``min_height``
    above the receiving plane ``n . X = offset`` (``n`` up) is an occluder point ``Q`` of height ``h``;
    for a sun ``v`` it shadows the plane at ``Q - h / (n . v) v``. A direction is right when

    - *precision*: the points land on shadowed receiver pixels, not sunlit ones (among those that land
      on a receiver pixel showing that ground point, i.e. not hidden behind something):
      ``p = (n_shadow - n_lit) / (n_shadow + n_lit + 0.05 M + 1)`` (``M`` points; few landings score low);
    - *coverage*: the shadowed receiver is explained by them: ``c`` = the share of the receiver's
      shadowed cells (``cell_frac`` of the width square, more than half shadow) that some landing point hits;

    the score is ``max(p, 0)^precision_exponent c``: coverage grows with a longer shadow, and the
    exponent makes the few points such a shadow throws onto sunlit ground cost more than the cells it
    gains (4, chosen among 1 / 4 / 10 on the closed-form pole of tests/lighting/test_sun_occluders.py
    and the 24 outdoor benchmark cases in development runs: 1 left the peak 1-2 degrees low, 10 lost
    cases whose shadows the decomposition blurs). Unlike screen-space visibility it needs no assumption about what lies
    behind a seen surface (a pole is not a wall reaching away from the camera), and the occluders'
    tops fix the elevation through the shadows' length. Occluders out of view (a tree above the frame)
    add shadow no point explains: they lower every direction's coverage alike.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth (0 / non-finite unknown)
    regions : SunlitRegions
    receiver : (H, W) bool, the plane's pixels
    plane_normal : (3,) unit, towards the side the occluders stand on
    offset : float
        The plane ``plane_normal . X = offset``.
    n_points : int
        At most this many occluder points (a fixed random choice).
    min_height : float
        Metres (scene units) above the plane.
    cell_frac : float
        The coverage cells' side over the image width.
    precision_exponent : float
        See above.
    seed : int

    Returns
    -------
    callable
        ``score(dirs)``, dirs (K, 3) -> (K,) in [0, 1]; its attribute ``n_occluders`` is M.
    """
    d = np.asarray(depth, np.float32)
    d = d[..., 0] if d.ndim == 3 else d
    H, W = d.shape
    n = normalize(plane_normal)
    rays = camera.pixel_rays()
    P = rays / rays[..., 2:3] * d[..., None]
    valid = np.isfinite(d) & (d > 0)
    h = np.where(valid, P @ n - offset, 0.0)
    idx = np.flatnonzero(valid & ~receiver & (h > min_height))
    if idx.size > n_points:
        idx = np.sort(np.random.default_rng(seed).choice(idx, n_points, replace=False))
    Q, hq = P.reshape(-1, 3)[idx], h.reshape(-1)[idx]
    cls = np.zeros((H, W), np.int8)
    cls[regions.shadow & receiver] = 1
    cls[regions.lit & receiver] = -1
    cell = max(2, int(round(cell_frac * W)))
    Hc, Wc = -(-H // cell), -(-W // cell)
    sh = np.zeros((Hc * cell, Wc * cell), np.float32)
    sh[:H, :W] = regions.shadow & receiver
    shadow_cells = sh.reshape(Hc, cell, Wc, cell).mean(axis=(1, 3)).ravel() > 0.5
    n_cells = max(int(shadow_cells.sum()), 1)
    K_ = camera.K

    def score(dirs):
        V = np.atleast_2d(np.asarray(dirs, np.float64))
        out = np.zeros(len(V))
        if len(hq) == 0:
            return out
        for i0 in range(0, len(V), 128):
            Vc = V[i0:i0 + 128]
            t = hq[None, :] / np.maximum(Vc @ n, 1e-3)[:, None]
            G = Q[None] - t[..., None] * Vc[:, None, :]
            z = G[..., 2]
            zs = np.maximum(z, 1e-6)
            u = (K_[0, 0] * G[..., 0] + K_[0, 1] * G[..., 1]) / zs + K_[0, 2]
            v = K_[1, 1] * G[..., 1] / zs + K_[1, 2]
            c, r = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
            ok = (z > 1e-3) & (c >= 0) & (c < W) & (r >= 0) & (r < H)
            c, r = np.clip(c, 0, W - 1), np.clip(r, 0, H - 1)
            seen = ok & (np.abs(d[r, c] - z) < 0.05 * z + 0.05)     # the pixel shows that ground point
            k = np.where(seen, cls[r, c], 0)
            ns, nl = (k == 1).sum(axis=1), (k == -1).sum(axis=1)
            prec = (ns - nl) / (ns + nl + 0.05 * len(hq) + 1.0)
            cid = (r // cell) * Wc + (c // cell) + (np.arange(len(Vc)) * Hc * Wc)[:, None]
            hit = np.bincount(cid[k == 1], minlength=len(Vc) * Hc * Wc).reshape(len(Vc), -1) > 0
            cov = (hit & shadow_cells[None]).sum(axis=1) / n_cells
            out[i0:i0 + len(Vc)] = np.maximum(prec, 0.0) ** precision_exponent * cov
        return out

    score.n_occluders = int(len(hq))
    return score


#: The fewest occluder points :func:`from_occluder_projection` works with.
MIN_OCCLUDER_POINTS = 50


def from_occluder_projection(ev: SunEvidence):
    """The sun whose projection of the occluders in view best explains the shadows on the receiving
    plane (:func:`occluder_projection_scorer`, searched over the hemisphere by :func:`search_hemisphere`
    three times as densely as the visibility search: 1500 directions, then 200 within 3 degrees of each
    of the best three, as the projection's peak is sharper; chosen on the 24 outdoor benchmark cases);
    outdoors first after the envmap (:data:`OUTDOOR_ESTIMATORS`). Its rivals are the best directions
    20 degrees or more away; confidence ``clip((s - s_rival) / (0.2 s), 0, 1)`` (a rival scoring 20%
    less: confident). Sets ``ev.occluder_score`` to the scorer (the estimate keeps it for the sky
    check). Its answer's refinement by the shadow edges is not checked against the score: the score's
    peak can lie off the sun (the visible faces' points cover the shadow unevenly), while the edges'
    plane holds it exactly.

    Returns
    -------
    (direction, source) or None
        None without sunlit regions, a receiver, or :data:`MIN_OCCLUDER_POINTS` occluder points, or when
        no direction scores above 0.05.
    """
    if ev.regions is None or ev.receiver is None or ev.offset is None:
        return None
    n = ev.plane_normal
    scorer = occluder_projection_scorer(ev.camera, ev.depth, ev.regions, ev.receiver, n, ev.offset)
    if scorer.n_occluders < MIN_OCCLUDER_POINTS:
        ev.notes.append(f"{scorer.n_occluders} occluder points in view (< {MIN_OCCLUDER_POINTS})")
        return None
    v, s, C, sc = search_hemisphere(scorer, n, n_coarse=1500, n_fine=200, cone_deg=3.0)
    if s < 0.05:
        ev.notes.append(f"the occluders in view explain no shadow (score {s:.2f})")
        return None
    ev.occluder_score = scorer
    rivals = visibility_rivals(VisibilitySearch(v, s, C, sc, 0, 0), v)
    for r in rivals:
        r.source = "occluder projection"
    ev.rivals = rivals
    ev.confidence = 1.0 if not rivals else float(np.clip((s - rivals[0].score) / (0.2 * s), 0.0, 1.0))
    return v, f"occluder projection (score {s:.2f}, {scorer.n_occluders} points)"


def patch_pixels(regions: SunlitRegions, receiver, edges: list, grow_frac: float = 0.01):
    """The sunlit patch the edges bound: the receiver's sunlit pixels inside the convex hull of the
    edges' endpoints, grown by ``grow_frac`` of the width (the hull's own edges are the patch's).

    Returns
    -------
    (H, W) bool
    """
    lit = regions.lit & (receiver if receiver is not None else True)
    if len(edges) < 2:
        return lit
    pts = np.array([p for e in edges for p in (e.p0, e.p1)], np.float32) - 0.5
    hull = cv2.convexHull(pts)
    mask = np.zeros(lit.shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(hull[:, 0]).astype(np.int32), 1)
    r = max(1, int(grow_frac * lit.shape[1]))
    mask = cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
    return lit & (mask > 0)


def from_opening_patch(ev: SunEvidence):
    """A sunlit patch on the receiving plane cast through an opening out of view
    (:func:`opening_hypotheses`): the jamb edges give the azimuth's line, the Manhattan-aligned sill and
    head edges the wall, the penumbrae and the geometry in view the sign, the patch's extent with the
    window-height prior the elevation.

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions``, ``offset`` and two families of edges on the plane (else None); uses ``walls`` and
        ``scorer`` (made here when no earlier estimator made it); sets ``rivals`` and ``confidence``.

    Returns
    -------
    (direction, source) or None
        ``source``: ``"opening out of view (sill/head and jamb edges)"``.
    """
    if ev.regions is None or ev.offset is None:
        return None
    fams = patch_families(ev.edges, ev.plane_normal, ev.walls)
    if len(fams) < 2:
        return None
    if ev.scorer is None:
        ev.scorer = visibility_scorer(ev.camera, ev.depth, ev.normal, ev.regions, receiver=ev.receiver,
                                      point=ev.point)
    rows, cols = np.nonzero(patch_pixels(ev.regions, ev.receiver, [ev.edges[k] for f in fams for k in f.members]))
    if rows.size > 20000:
        keep = np.linspace(0, rows.size - 1, 20000).astype(int)
        rows, cols = rows[keep], cols[keep]
    lit_points = _plane_points(ev.camera, ev.plane_normal, ev.offset, np.stack([cols + 0.5, rows + 0.5], axis=1))
    hyps = opening_hypotheses(ev.edges, fams, ev.camera, ev.shading, ev.plane_normal, ev.offset, lit_points,
                              ev.scorer, window_height=WINDOW_HEIGHT_M, use=OPENING_CUES)
    if not hyps:
        return None
    best = hyps[0]
    ev.jamb_edges = [int(k) for k in fams[best.jamb].members]
    ev.opening = best
    ev.rivals = [Rival(hy.direction, hy.score, f"opening, jamb family {hy.jamb}, sign {hy.sign:+d}")
                 for hy in hyps[1:]]
    ev.confidence = float(np.tanh(0.5 * (best.score - hyps[1].score))) if len(hyps) > 1 else 0.5
    ev.notes.append(f"opening out of view: zenith {best.zenith_deg:.0f} deg from the patch's "
                    f"{best.patch_depth_m:.2f} m and a {WINDOW_HEIGHT_M:g} m window (prior); cues family "
                    f"{best.family_term:+.1f}, penumbra {best.penumbra_term:+.1f}, visibility "
                    f"{best.visibility_term:+.1f}")
    return best.direction, "opening out of view (sill/head and jamb edges)"


def from_shading_fit(ev: SunEvidence):
    """The closed-form shading fit, when the normals in view fix all three
    components (rank 3) and it points above the plane.

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions`` (None gives None); computes or reuses ``fit`` (:meth:`SunEvidence.shading_fit`).

    Returns
    -------
    (direction, source) or None
        ``direction``: (3,) float64 unit vector towards the sun, camera space (OpenCV axes).
        ``source``: the name recorded in ``SunEstimate.initial_source``, ``"shading fit"``.
        None when this estimator gives no direction; :func:`estimate_sun` then tries the next one.
    """
    if ev.regions is None:
        return None
    fit = ev.shading_fit()
    if fit.direction is not None and fit.direction @ ev.plane_normal > 0 and fit.rank >= 3:
        return fit.direction, "shading fit"
    return None


def from_shading_and_edge_plane(ev: SunEvidence):
    """The shading fit's components combined with the plane of a family of
    shadow edges (a lit wall and the floor).

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions`` (None gives None); uses ``fit``, ``edges`` (:func:`edge_families`) and, when an
        earlier estimator set it, ``scorer`` (:func:`sun_from_shading_and_edges`).

    Returns
    -------
    (direction, source) or None
        ``direction``: (3,) float64 unit vector towards the sun, camera space (OpenCV axes).
        ``source``: the name recorded in ``SunEstimate.initial_source``, ``"shading fit + shadow-edge plane"``.
        None when this estimator gives no direction; :func:`estimate_sun` then tries the next one.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (v lies in the edge plane Pi).
    """
    if ev.regions is None:
        return None
    v = sun_from_shading_and_edges(ev.shading_fit(), edge_families(ev.edges), ev.plane_normal, ev.scorer)
    return None if v is None else (v, "shading fit + shadow-edge plane")


def from_edge_plane_prior(ev: SunEvidence):
    """The shadow edges' plane with a 45-degree elevation prior (the floor
    alone: the elevation is not observable).

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions`` (None gives None); uses ``edges`` and ``scorer`` (:func:`sun_from_edge_plane`) and
        appends to ``notes`` that the elevation is a prior.

    Returns
    -------
    (direction, source) or None
        ``direction``: (3,) float64 unit vector towards the sun, camera space (OpenCV axes).
        ``source``: the name recorded in ``SunEstimate.initial_source``,
        ``"shadow-edge plane with a 45-degree elevation prior"``.
        None when this estimator gives no direction; :func:`estimate_sun` then tries the next one.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (v lies in the edge plane Pi).
    """
    if ev.regions is None:
        return None
    v = sun_from_edge_plane(ev.edges, ev.plane_normal, ev.scorer)
    if v is None:
        return None
    ev.notes.append("the sun's elevation is a prior: neither an envmap nor the geometry in view determines it")
    return v, "shadow-edge plane with a 45-degree elevation prior"


def from_low_rank_shading_fit(ev: SunEvidence):
    """Last: the shading fit even when the normals leave a component open.

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions`` (None gives None); computes or reuses ``fit``; the direction must point above
        the plane (``v . plane_normal > 0``).

    Returns
    -------
    (direction, source) or None
        ``direction``: (3,) float64 unit vector towards the sun, camera space (OpenCV axes).
        ``source``: the name recorded in ``SunEstimate.initial_source``, ``"shading fit (rank R)"``.
        None when this estimator gives no direction; :func:`estimate_sun` then tries the next one.
    """
    if ev.regions is None:
        return None
    fit = ev.shading_fit()
    if fit.direction is not None and fit.direction @ ev.plane_normal > 0:
        return fit.direction, f"shading fit (rank {fit.rank})"
    return None


def sun_irradiance_from_shading(shading, normal, regions: SunlitRegions | None, receiver, v,
                                band_frac: float = 0.03):
    """The sun's irradiance on a surface facing it (lighting.json's ``sun_irradiance``, SPEC units) from
    the shading: ``pi (S_lit - S_shadow) / (n . v)`` per channel, the medians of the receiver's sunlit
    and shadowed pixels within ``band_frac`` of the width of the sunlit region's boundary (where the
    light from everything else is the same on both sides; SPEC: shading is irradiance / pi).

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
    if lit.sum() < 20 or shadow.sum() < 20:
        return None
    S = np.asarray(shading, np.float64)[..., :3]
    cos = float(np.median(np.asarray(normal, np.float64)[lit] @ normalize(v)))
    if cos < 0.05:
        return None
    return np.pi * (np.median(S[lit], axis=0) - np.median(S[shadow], axis=0)) / cos


#: The initial estimators, tried in this order; the first answer is refined.
INITIAL_ESTIMATORS = (from_envmap, from_visibility, from_opening_patch, from_shading_fit,
                      from_shading_and_edge_plane, from_edge_plane_prior, from_low_rank_shading_fit)
#: Outdoors there is no window, and the occluders are usually in view: the envmap, then
#: :func:`from_occluder_projection`, then the indoor estimators but :func:`from_opening_patch`.
OUTDOOR_ESTIMATORS = (from_envmap, from_occluder_projection) + tuple(
    f for f in INITIAL_ESTIMATORS if f not in (from_envmap, from_opening_patch))


def visibility_rivals(search: VisibilitySearch, direction, min_sep_deg: float = 20.0, k: int = 3) -> list:
    """The best directions of a visibility search at least ``min_sep_deg`` from ``direction`` and from
    each other (greedy, best first): the search's rival hypotheses.

    Returns
    -------
    list of Rival
    """
    order = np.argsort(-search.scores)
    picked, out = [normalize(direction)], []
    cos_sep = np.cos(np.radians(min_sep_deg))
    for i in order:
        d = search.directions[i]
        if all(d @ q < cos_sep for q in picked):
            picked.append(d)
            out.append(Rival(normalize(d), float(search.scores[i]), "visibility search"))
            if len(out) == k:
                break
    return out


def mirrored_azimuth(v, plane_normal) -> np.ndarray:
    """``v`` with its component in the plane reversed (the single-floor ambiguity's rival)."""
    n = normalize(plane_normal)
    return normalize((v @ n) * n - (v - (v @ n) * n))


def rivals_and_confidence(ev: SunEvidence, v, source: str):
    """The rivals and confidence of an answer whose estimator did not rank its own hypotheses.

    - envmap: no rival, confidence 1 (the map shows the sun);
    - visibility search: its best directions 20 degrees away (:func:`visibility_rivals`), confidence
      ``clip((s - s_rival) / 0.2, 0, 1)``;
    - the others: the mirrored azimuth (:func:`mirrored_azimuth`) scored by the visibility scorer, the
      same formula (0 without a scorer: nothing in view tells them apart).

    Returns
    -------
    (list of Rival, float)
    """
    if source.startswith("envmap"):
        return [], 1.0
    if ev.search is not None and source.startswith("visibility"):
        rivals = visibility_rivals(ev.search, v)
        if not rivals:
            return [], 1.0
        return rivals, float(np.clip((ev.search.score - rivals[0].score) / 0.2, 0.0, 1.0))
    m = mirrored_azimuth(v, ev.plane_normal)
    if ev.scorer is None:
        return [Rival(m, 0.0, "mirrored azimuth")], 0.0
    s_v, s_m = ev.scorer(np.stack([v, m]))[0]
    return [Rival(m, float(s_m), "mirrored azimuth")], float(np.clip((s_v - s_m) / 0.2, 0.0, 1.0))


def estimate_sun(camera, depth, normal, shading, plane_normal, envmap=None, receiver=None,
                 refine: bool = True, estimators=INITIAL_ESTIMATORS, max_deg: float = 70.0,
                 min_score: float = 0.3, point=None, plane_offset: float | None = None) -> SunEstimate:
    """The whole §3.1.2 estimate: sunlit regions, an initial direction from
    the first of ``estimators`` that gives one, refinement by the shadow
    edges, and at most ``max_deg`` from the plane normal.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth; normal : (H, W, 3); shading : (H, W, 3)
    plane_normal : (3,) the receiving plane's normal
    envmap : equirect envmap, optional (:func:`from_envmap` uses it)
    receiver : (H, W) bool, optional; the plane's pixels (the threshold is
        chosen there)
    refine : bool
        Project the initial direction onto the shadow edges' plane (Fig. 5).
    estimators : sequence of functions ``f(SunEvidence) -> (direction, source) | None``
        Tried in order (default :data:`INITIAL_ESTIMATORS`); the names of
        those tried are recorded in ``SunEstimate.tried`` (the last one gave
        the direction).
    max_deg, min_score : float
        The elevation limit and the visibility search's least score.
    point : (3,) the insertion point (samples near it weigh more)
    plane_offset : float, optional
        The receiving plane ``plane_normal . X = plane_offset``; default: the median over ``receiver``'s
        pixels, else ``plane_normal . point`` (:func:`from_opening_patch` needs it).

    Returns
    -------
    SunEstimate

    Raises
    ------
    ParameterError
        When no estimator gives a direction (no sunlit region, envmap or
        usable geometry).

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5.
    """
    n_o = normalize(plane_normal)
    d = np.asarray(depth, np.float32)
    d = d[..., 0] if d.ndim == 3 else d
    notes = []
    regions = sunlit_mask(shading, valid_geometry(d, normal), region=receiver)
    if regions is None:
        notes.append("no sunlit region found in the shading")
    edges, walls = [], []
    if regions is not None:
        edges = shadow_edges(regions, camera, d, normal)
        walls = wall_normals(normal, valid_geometry(d, normal), n_o)
        mark_wall_parallel(edges, walls)
    if plane_offset is None and receiver is not None and receiver.any():
        rows, cols = np.nonzero(receiver)
        pts = camera.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), d[rows, cols])
        plane_offset = float(np.median(pts @ n_o))
    elif plane_offset is None and point is not None:
        plane_offset = float(np.asarray(point) @ n_o)
    ev = SunEvidence(camera, d, normal, shading, n_o, envmap, receiver, point, min_score, regions, edges, notes,
                     offset=plane_offset, walls=walls)
    v0, source, tried = None, None, []
    for estimator in estimators:
        found = estimator(ev)
        tried.append(estimator.__name__)
        if found is not None:
            v0, source = found
            break
    if v0 is None:
        raise ParameterError("could not estimate the sun direction (no sunlit region, envmap or usable "
                             "geometry)")
    v0 = normalize(v0)
    v, refined = v0, False
    if refine and ev.jamb_edges:
        # the opening's answer lies in its jamb edges' plane by construction (Fig. 5's refinement
        # with the edges it used; the sill and head edges' occluders are not normal-aligned)
        for e in edges:
            e.inlier = False
        for k in ev.jamb_edges:
            edges[k].inlier = True
        refined = True
        notes.append(f"{len(ev.jamb_edges)} of {len(edges)} shadow edges (the opening's jambs)")
    elif refine and regions is not None:
        ref = refine_with_edges(v0, edges)
        notes.append(ref.note)
        if ref.used_edges:
            v, refined = ref.direction, True
            if ev.search is not None and ev.search.score >= min_score:
                # the geometry in view can check the refinement: keep it only if it
                # explains the shadows about as well as the initial direction
                s0, s1 = ev.scorer(np.stack([v0, v]))[0]
                if s1 < s0 - 0.05:
                    v, refined = v0, False
                    notes.append(f"refinement rejected: visibility score {s0:.2f} -> {s1:.2f}")
    if not refined:
        notes.append("using the initial sun direction")
    v = limit_to_normal(v, n_o, max_deg)
    fit = ev.shading_fit() if regions is not None else None   # for the record: the closed-form alternative
    if ev.rivals is not None:
        rivals, confidence = ev.rivals, ev.confidence
    else:
        rivals, confidence = rivals_and_confidence(ev, v, source)
    irradiance = sun_irradiance_from_shading(shading, normal, regions, receiver, v)
    opening = ev.opening if source.startswith("opening") else None
    return SunEstimate(v, v0, source, refined, notes, regions, edges, ev.search, fit, tried, rivals, confidence,
                       irradiance, opening, ev.occluder_score if source.startswith("occluder") else None)


def sun_focus_point(camera, depth, regions: SunlitRegions | None, receiver, band_frac: float = 0.03):
    """Where the photo's estimate looks: the 3D centroid of the largest connected piece (8-connected) of
    the band ``band_frac`` of the width wide around the sunlit region's boundary on ``receiver`` - where
    the shadows' evidence is (the visibility search samples near it, :func:`near_point_mask`). Indoors
    that is the outline of the patch a window casts, outdoors the outline of the shadows. None without
    regions or a boundary.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth
    regions : SunlitRegions or None
    receiver : (H, W) bool or None
    band_frac : float

    Returns
    -------
    (3,) float64 or None

    Notes
    -----
    Measured against the centroid of the largest sunlit patch (docs/benchmarks.md, issue 16): indoors
    about the same, and outdoors, where the largest sunlit patch is most of the ground, better (from
    the shadows alone 26.2 -> 19.7 degrees median, with the sky 2.7 -> 1.9).
    """
    if regions is None or receiver is None:
        return None
    eroded, dilated = boundary_band(regions.lit & receiver, band_frac)
    band = (dilated & ~eroded & receiver).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(band, connectivity=8)
    if n < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    rows, cols = np.nonzero(lab == k)
    return camera.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), depth[rows, cols]).mean(axis=0)


def estimate_photo_sun(camera, depth, normal, shading, plane, envmap=None, refine: bool = True,
                       estimators=None):
    """One sun per photo: :func:`estimate_sun` on the whole surface a click's ``plane`` selects
    (:func:`~sunlit.geometry.plane.surface_plane`: its least-squares plane and all its pixels), focused
    on the longest stretch of its sunlit region's boundary (:func:`sun_focus_point`) rather than on the
    click. Any click on one surface gives the same estimate (issue 16, item 1).

    Parameters
    ----------
    camera : Camera
    depth : (H, W) or (H, W, 1) z-depth; normal : (H, W, 3); shading : (H, W, 3)
    plane : Plane
        A plane on the receiving surface (a click's, :func:`~sunlit.geometry.plane.plane_at`).
    envmap : equirect envmap, optional
    refine : bool
        As :func:`estimate_sun`.
    estimators : sequence, optional
        As :func:`estimate_sun` (default :data:`INITIAL_ESTIMATORS`; outdoors
        :data:`OUTDOOR_ESTIMATORS`).

    Returns
    -------
    (SunEstimate, Plane, receiver)
        The estimate, the surface's plane and its (H, W) bool pixels.

    Raises
    ------
    ParameterError
        As :func:`estimate_sun`.

    Notes
    -----
    Measured on the benchmark (docs/benchmarks.md, issue 16; ``bench/sun_photo_eval.py``): four more
    clicks on each case's surface move no case's sun at all. Round 1 estimated at the click's
    neighbourhood; issue 16 reports a held-out room whose sun changed by 70 degrees between clicks.
    """
    d = np.asarray(depth, np.float32)
    d = d[..., 0] if d.ndim == 3 else d
    surf, receiver = surface_plane(camera, d, plane, normal)
    regions = sunlit_mask(shading, valid_geometry(d, normal), region=receiver)
    point = sun_focus_point(camera, d, regions, receiver)
    est = estimate_sun(camera, d, normal, shading, surf.normal, envmap=envmap, receiver=receiver, refine=refine,
                       point=point, plane_offset=float(surf.normal @ surf.point),
                       estimators=INITIAL_ESTIMATORS if estimators is None else estimators)
    return est, surf, receiver


__all__ = ["CONFIDENT", "INITIAL_ESTIMATORS", "OPENING_CUES", "OUTDOOR_ESTIMATORS", "OpeningHypothesis",
           "PatchFamily", "Rival", "ShadingFit", "ShadowEdge", "SunEstimate", "SunEvidence", "SunFromPairs",
           "SunlitRegions", "VisibilitySearch", "boundary_band", "estimate_photo_sun", "estimate_sun",
           "from_edge_plane_prior", "from_envmap", "from_low_rank_shading_fit", "from_occluder_projection",
           "from_opening_patch", "MIN_OCCLUDER_POINTS", "occluder_projection_scorer", "search_hemisphere",
           "from_shading_and_edge_plane", "from_shading_fit", "from_visibility", "limit_to_normal",
           "mirrored_azimuth", "opening_hypotheses", "parallel_families", "patch_families", "patch_pixels",
           "penumbra_gradient", "penumbra_samples", "refine_with_edges", "rivals_and_confidence", "shadow_edges",
           "sun_focus_point", "sun_from_edge_plane", "sun_from_envmap", "sun_from_point_pairs", "sun_from_shading",
           "sun_from_shading_and_edges", "sun_irradiance_from_shading", "sun_visibility_search", "sunlit_mask",
           "visibility_rivals", "visibility_scorer"]
