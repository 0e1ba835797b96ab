"""The silhouette of a posed mesh in a pinhole camera, two ways.

* :func:`posed_silhouette` — ray cast through every pixel centre (the annotations' masks and
  depth);
* :func:`projected_silhouette` — the triangles projected with ``K`` and the pose alone and
  filled (independent of any ray caster or renderer: what ``sunlit dataset check`` compares
  the masks with).

Pixel centres are at ``(col + 0.5, row + 0.5)`` (SPEC).
"""
from __future__ import annotations

import numpy as np


def posed_silhouette(V, F, K, W, H):
    """Ray cast of a mesh in camera coordinates through every pixel centre: (H, W) hit mask and
    z-depth (in the mesh's units, inf where the ray misses)."""
    from sunlit.geometry.camera import Camera
    from sunlit.geometry.raycast import MeshRaycaster
    rays = Camera(K, W, H).pixel_rays().reshape(-1, 3)
    t, _, _ = MeshRaycaster(V, F).cast(np.zeros((1, 3)), rays)
    return np.isfinite(t).reshape(H, W), (t * rays[:, 2]).reshape(H, W)


def projected_silhouette(V_mm, F, R, t_mm, K, W, H, supersample: int = 16) -> np.ndarray:
    """The model projected with ``cam_R_m2c``, ``cam_t_m2c`` and ``K`` alone (SPEC's K: a BOP
    ``cam_K`` goes through :func:`sunlit.io.bop.spec_K` first): a pixel is in
    when its centre (SPEC: ``(col + 0.5, row + 0.5)``) falls in a projected triangle in front
    of the camera. The triangles are filled by OpenCV at ``supersample`` times the resolution
    (its fill also takes the pixels an edge crosses, so at 1x the silhouette grows by about a
    pixel all round) and each pixel reads the sample at its centre (1/32 px away at 16x); each
    triangle is filled alone (several polygons in one fill follow the even-odd rule, which
    empties where triangles overlap)."""
    import cv2
    P = np.asarray(V_mm, np.float64) @ np.asarray(R).T + np.asarray(t_mm)
    F = np.asarray(F)
    front = P[:, 2] > 1.0
    uv = P[:, :2] / np.maximum(P[:, 2:3], 1e-9) @ np.diag([K[0, 0], K[1, 1]]) + [K[0, 2], K[1, 2]]
    tris = F[front[F].all(axis=1)]
    S = int(supersample)
    img = np.zeros((H * S, W * S), np.uint8)
    pts = np.rint((uv[tris] * S - 0.5) * 16).astype(np.int64)      # OpenCV: integer = a pixel's centre
    ok = np.all(np.abs(pts) < (1 << 26), axis=(1, 2))
    for tri in pts[ok].astype(np.int32):        # one by one: fillPoly's even-odd rule cancels overlaps
        cv2.fillConvexPoly(img, tri, 1, lineType=cv2.LINE_8, shift=4)
    return img[S // 2::S, S // 2::S][:H, :W] > 0


__all__ = ["posed_silhouette", "projected_silhouette"]
