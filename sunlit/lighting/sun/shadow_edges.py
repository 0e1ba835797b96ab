"""Straight shadow edges and the refinement of a sun direction by them (projective-shading paper
§3.1.2 and Fig. 5).

- :func:`shadow_edges`       OpenCV LSD on the sunlit mask; each edge on one surface, with the occluder
                             direction of a normal-aligned occluder (the mean normal) and the plane
                             ``Pi = span(e_a, e_s)`` the sun lies in;
- :func:`mark_wall_parallel` edges along a wall seen in the photo (a sill, a lintel) weigh a tenth;
- :func:`edge_families`, :func:`parallel_families`  edges grouped by their planes / directions;
- :func:`refine_with_edges`  Fig. 5: a RANSAC over the edges' planes keeps the family whose planes hold
                             the projection of the initial direction, which is then projected onto the
                             inliers' mean plane.

Choices the paper leaves open: an edge counts when it is >= 2% of the image diagonal long and both sides
lie on one surface (normals within 15 degrees, the 3D points 3 px either side within 2% of their depth of
one plane). RANSAC: inlier when ``|m_i . v_h| < sin 4 deg``; hypotheses whose plane is more than 12
degrees from v' are rejected (a shadow edge cast by a bar parallel to the floor spans a plane the sun is
not in).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from sunlit.geometry.directions import normalize
from sunlit.geometry.pixels import point_seen_at, valid_geometry
from sunlit.lighting.sun.regions import SunlitRegions
from sunlit.lighting.sun.response import channel_mask, shadow_edge_test


@dataclass(frozen=True, eq=False)
class ShadowEdge:
    p0: np.ndarray               # pixel endpoints (col, row), working resolution
    p1: np.ndarray
    e_s: np.ndarray              # shadow direction (3D, unit)
    e_a: np.ndarray              # assumed occluder direction (mean normal, unit)
    m: np.ndarray                # normal of the plane Pi = span(e_a, e_s)
    length: float                # pixels
    wall_parallel: bool = False  # runs along a wall seen in the photo (see mark_wall_parallel)

    @property
    def weight(self) -> float:
        """The edge's RANSAC and family weight: its length in pixels, a tenth of it when wall-parallel."""
        return self.length * (0.1 if self.wall_parallel else 1.0)


def shadow_edges(regions: SunlitRegions, camera, depth, normal, min_frac: float = 0.02, image=None,
                 usable=None) -> list:
    """Straight shadow edges (OpenCV LSD on the blurred sunlit mask) that lie on
    one surface; each with its occluder direction (normal-aligned occluder).

    Parameters
    ----------
    regions : SunlitRegions
        Its ``lit`` mask, blurred by a 1-pixel Gaussian, is what LSD sees.
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) array
        z-depth.
    normal : (H, W, 3) array
        Unit normals, camera space.
    min_frac : float
        Least edge length, as a fraction of the image diagonal.
    image : (H, W, 3) linear photo, optional
        Of the depth map's resolution. When given, an edge the photo shows to be a paint, tile or material
        edge (:func:`~sunlit.lighting.sun.response.shadow_edge_test` measured it and it failed, the lit side
        the mask's) is dropped; an edge the test cannot measure (clipped, near-black) is kept.
    usable : (H, W, 3) bool, optional
        Where the photo's channels can be measured (default
        :func:`~sunlit.lighting.sun.response.channel_mask` of an 8-bit photo).

    Returns
    -------
    list of ShadowEdge
        ``p0``, ``p1``: LSD endpoints (col, row) in depth-map pixels; ``e_s``: unit 3D shadow direction
        (between the points at 10% and 90% of the edge, projected into the surface); ``e_a``: the mean
        normal of six samples 3 px either side at 10%, 50% and 90% of the edge; ``m``: unit ``e_a x e_s``;
        ``length`` in pixels.

    Notes
    -----
    An edge is kept when the photo's test does not reject it (issue 27 item 5), all six samples have valid
    geometry, their normals are within 15 degrees of their
    mean, and the 3D points across the edge are within 2% of their depth of one plane.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (shadow edges e_s, normal-aligned occluders e_a).
    R. Grompone von Gioi et al., "LSD: a Fast Line Segment Detector with a False Detection Control",
    IEEE TPAMI 32(4), 2010 (OpenCV's ``createLineSegmentDetector``).
    """
    d = np.asarray(depth, np.float32)
    h, w = d.shape
    img = cv2.GaussianBlur(regions.lit.astype(np.float32), (0, 0), 1.0)
    img = (img * 255).astype(np.uint8)
    lsd = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD)
    lines = lsd.detect(img)[0]
    if lines is None:
        return []
    min_len = min_frac * np.hypot(w, h)
    valid = valid_geometry(d, normal)
    photo = None
    if image is not None and np.shape(image)[:2] == (h, w):
        photo = np.asarray(image, np.float32)[..., :3]
        usable = channel_mask(photo) if usable is None else usable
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
            pts.append(point_seen_at(camera, d, (c + 0.5, r + 0.5)))
        if not ok:
            continue
        nrm, pts = np.array(nrm, np.float64), np.array(pts)
        mean_n = normalize(nrm.mean(axis=0))
        # one surface: the same normal, and the points across the edge on one plane
        off = np.abs((pts[1::2] - pts[0::2]) @ mean_n) / pts[0::2, 2]
        if (nrm @ mean_n).min() < np.cos(np.radians(15)) or (off > 0.02).any():
            continue
        X0 = point_seen_at(camera, d, p0 + 0.1 * (p1 - p0))
        X1 = point_seen_at(camera, d, p0 + 0.9 * (p1 - p0))
        e_s = X1 - X0
        e_s = e_s - (e_s @ mean_n) * mean_n        # keep it in the receiving surface
        if np.linalg.norm(e_s) < 1e-9:
            continue
        e_s = normalize(e_s)
        m = np.cross(mean_n, e_s)
        if photo is not None and not _shadow_in_photo(photo, usable, regions.lit, p0, p1):
            continue
        out.append(ShadowEdge(p0, p1, e_s, mean_n, normalize(m), L))
    return out


def _shadow_in_photo(photo, usable, lit, p0, p1) -> bool:
    """Whether the photo's test (:func:`~sunlit.lighting.sun.response.shadow_edge_test`) leaves the edge in:
    not measured, or measured a shadow's, with the lit side the one the sunlit mask holds 3 px from the
    edge's middle."""
    h, w = lit.shape
    t = (p1 - p0) / max(float(np.linalg.norm(p1 - p0)), 1e-9)
    q = 0.5 * (p0 + p1) + 3.0 * np.array([-t[1], t[0]])
    c, r = int(np.clip(q[0], 0, w - 1)), int(np.clip(q[1], 0, h - 1))
    test = shadow_edge_test(photo, p0, p1, usable, lit_sign=1 if lit[r, c] else -1)
    return test.is_shadow or not test.measured


def mark_wall_parallel(edges: list, walls: list, tol_deg: float = 5.0) -> list:
    """Flag shadow edges that run parallel to a wall (Manhattan-world prior): in
    a room they are usually cast by a bar parallel to that wall (a sill, a
    lintel, a blind slat), which breaks the normal-aligned-occluder
    assumption; they keep a tenth of their weight.

    Parameters
    ----------
    edges : list of ShadowEdge
    walls : list of (3,) arrays
        Unit wall normals (:func:`~sunlit.geometry.layout.wall_normals`).
    tol_deg : float
        Angular tolerance in degrees.

    Returns
    -------
    list of ShadowEdge
        The edges, ``wall_parallel`` set where ``|e_s . w| < sin(tol_deg)`` for a wall normal ``w``.
    """
    return [replace(e, wall_parallel=any(abs(e.e_s @ w) < np.sin(np.radians(tol_deg)) for w in walls))
            for e in edges]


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


@dataclass(frozen=True, eq=False)
class Refinement:
    direction: np.ndarray
    used_edges: int
    note: str
    inliers: tuple = ()          # one bool per edge: its plane holds the refined direction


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
        Every edge is a hypothesis.
    inlier_deg : float
        An edge is an inlier when ``|m . v_h| < sin(inlier_deg)``.
    max_plane_dev_deg : float
        Hypotheses whose projected direction ``v_h`` is more than this many degrees from v' are skipped.

    Returns
    -------
    Refinement
        ``direction``: (3,) float64 unit vector (v' normalised when nothing is refined); ``used_edges``: the
        number of inliers (0 = not refined); ``note``: a sentence for the record; ``inliers``: one bool per
        edge.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (projection of v' onto the planes Pi of the inliers of a
    RANSAC-like search; Fischler & Bolles 1981).
    """
    v0 = normalize(v_init)
    if not edges:
        return Refinement(v0, 0, "no usable shadow edges")
    none = (False,) * len(edges)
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
    if best is None:
        return Refinement(v0, 0, f"no shadow-edge plane within {max_plane_dev_deg:g} deg of the initial direction",
                          none)
    # project v' onto the inliers' plane: their weighted mean normal (signs aligned)
    Mi, wi = M[best], wts[best]
    ref = Mi[np.argmax(wi)]
    m = normalize((Mi * (np.sign(Mi @ ref) * wi)[:, None]).sum(axis=0))
    v = normalize(v0 - (v0 @ m) * m)
    return Refinement(v, int(best.sum()), f"{int(best.sum())} of {len(edges)} shadow edges",
                      tuple(bool(f) for f in best))


__all__ = ["Refinement", "ShadowEdge", "edge_families", "mark_wall_parallel", "parallel_families", "refine_with_edges",
           "shadow_edges"]
