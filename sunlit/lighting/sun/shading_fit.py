"""The sun from the shading alone: a directional light plus ambient fitted per normal cluster
(``S_lit - S_shadow = n . (L v)``), the closed-form alternative to the projective-shading paper's
§3.1.2 estimate. It only fixes the components of v along the normals present, so it is a fallback,
alone (rank 3) or with the plane of a family of shadow edges (a lit wall and the floor).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from sunlit.colour import luminance
from sunlit.geometry.directions import normalize
from sunlit.lighting.sun.evidence import SunEvidence
from sunlit.lighting.sun.regions import SunlitRegions
from sunlit.lighting.sun.result import SunResult
from sunlit.lighting.sun.shadow_edges import edge_families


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
        Only its ``lit`` and ``shadow`` pixels are clustered; the medians use its usable ones
        (:attr:`~sunlit.lighting.sun.regions.SunlitRegions.lit_usable`: not clipped or near-black in the photo).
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
        lit, sh = m & regions.lit_usable, m & regions.shadow_usable     # no clipped / near-black pixel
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


def from_shading_fit(ev: SunEvidence) -> SunResult:
    """The closed-form shading fit, when the normals in view fix all three components (rank 3) and it
    points above the plane.

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions``; uses its ``shading_fit``.

    Returns
    -------
    SunResult
        ``source`` ``"shading fit"``.
    """
    fit = ev.shading_fit
    if fit is not None and fit.direction is not None and fit.direction @ ev.plane_normal > 0 and fit.rank >= 3:
        return SunResult(fit.direction, "shading fit")
    return SunResult.nothing()


def from_shading_and_edge_plane(ev: SunEvidence) -> SunResult:
    """The shading fit's components combined with the plane of a family of shadow edges (a lit wall and
    the floor).

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions``; uses its ``shading_fit``, ``edges`` (:func:`edge_families`) and ``scorer``
        (:func:`sun_from_shading_and_edges`).

    Returns
    -------
    SunResult
        ``source`` ``"shading fit + shadow-edge plane"``.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (v lies in the edge plane Pi).
    """
    if ev.regions is None:
        return SunResult.nothing()
    v = sun_from_shading_and_edges(ev.shading_fit, edge_families(ev.edges), ev.plane_normal, ev.scorer)
    return SunResult.nothing() if v is None else SunResult(v, "shading fit + shadow-edge plane")


def from_low_rank_shading_fit(ev: SunEvidence) -> SunResult:
    """Last: the shading fit even when the normals leave a component open.

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions``; uses its ``shading_fit``; the direction must point above the plane
        (``v . plane_normal > 0``).

    Returns
    -------
    SunResult
        ``source`` ``"shading fit (rank R)"``.
    """
    fit = ev.shading_fit
    if fit is not None and fit.direction is not None and fit.direction @ ev.plane_normal > 0:
        return SunResult(fit.direction, f"shading fit (rank {fit.rank})")
    return SunResult.nothing()


__all__ = ["ShadingFit", "from_low_rank_shading_fit", "from_shading_and_edge_plane", "from_shading_fit",
           "sun_from_shading", "sun_from_shading_and_edges"]
