"""The depth map as a triangle mesh: one triangulation of a grid of back-projected pixels, shared by
the shadow's receivers off the plane (:mod:`sunlit.geometry.receivers`) and the near field that
reflections see (the renderer's backdrop, :class:`sunlit.scene.Backdrop`).

Each pixel with a point is a vertex; each 2 x 2 block gives two triangles split along its
top-left / bottom-right diagonal (the split Blender makes of the quad top-left, bottom-left,
bottom-right, top-right), each kept when its three vertices are usable, their depths differ by at
most ``max_jump`` relative to the nearest (an occluding edge is no surface), and it is not seen
edge-on (``|cos|`` between its normal and the ray from the camera to it at least ``min_cos``: the
skin an occluding edge would stretch over the gap at a depth step below ``max_jump``).
"""
from __future__ import annotations

import numpy as np


def depth_map_triangles(points, use, max_jump: float = 0.05, min_cos: float = 0.08):
    """Triangles over an H x W x 3 grid of camera-space points.

    Parameters
    ----------
    points : (H, W, 3) array
        The depth map back-projected (:meth:`Camera.points_from_depth`), camera at the origin.
    use : (H, W) bool array
        The pixels that may be vertices.
    max_jump : float
        Largest ``(z_max - z_min) / z_min`` over a triangle (``inf``: no test).
    min_cos : float
        Smallest ``|cos|`` between a triangle's normal and the ray to its centroid (0: no test).

    Returns
    -------
    vertices : (N, 3) float64, the points of the pixels that are a vertex of a kept triangle
    triangles : (M, 3) int64 indices into ``vertices``, counter-clockwise as the camera sees them
    pixels : (N, 2) int64 (col, row) of each vertex
    mask : (H, W) bool, the pixels that are a vertex

    Examples
    --------
    >>> P = np.dstack(np.meshgrid([-1.0, 0.0, 1.0], [-1.0, 0.0, 1.0]) + [np.full((3, 3), 4.0)])
    >>> V, F, pix, mask = depth_map_triangles(P, np.ones((3, 3), bool))
    >>> len(V), len(F)
    (9, 8)
    """
    P = np.asarray(points, np.float64)
    use = np.asarray(use, bool)
    H, W = use.shape
    idx = np.arange(H * W).reshape(H, W)
    a, b, c, e = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]     # top-left, top-right, ...
    # image rows grow downwards, so (a, c, e) and (a, e, b) turn counter-clockwise as the camera sees them
    tris = np.concatenate([np.stack([a, c, e], -1).reshape(-1, 3), np.stack([a, e, b], -1).reshape(-1, 3)])
    flat_use, flat_p = use.ravel(), P.reshape(-1, 3)
    tris = tris[flat_use[tris].all(axis=1)]
    z = flat_p[tris, 2]
    zmin = z.min(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        jump = (z.max(axis=1) - zmin) / np.maximum(zmin, 1e-6)
    ok = jump <= max_jump
    if min_cos > 0:
        p0, p1, p2 = flat_p[tris[:, 0]], flat_p[tris[:, 1]], flat_p[tris[:, 2]]
        n = np.cross(p1 - p0, p2 - p0)
        ray = (p0 + p1 + p2) / 3.0
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.abs(np.sum(n * ray, axis=1)) / (np.linalg.norm(n, axis=1) * np.linalg.norm(ray, axis=1))
        ok &= np.nan_to_num(cos) >= min_cos
    tris = tris[ok]
    used, inverse = np.unique(tris.ravel(), return_inverse=True)
    rows, cols = np.divmod(used, W)
    mask = np.zeros((H, W), bool)
    mask[rows, cols] = True
    return (flat_p[used], inverse.reshape(-1, 3).astype(np.int64), np.stack([cols, rows], axis=1).astype(np.int64),
            mask)


__all__ = ["depth_map_triangles"]
