"""The real surfaces besides the proxy plane that an inserted object's shadow
can fall on (projective-shading paper, non-planar receivers): the depth map
around the object as a triangle mesh in camera space, limited to the part its
shadow can reach.

:func:`shadow_reach` bounds that part (a ball around the object holding its
bounding box and the box's shadow on the plane: a shadow ray from the object
meets a surface before it meets the plane, so on the segment between them);
:func:`depth_receiver_mesh` triangulates the depth map's pixels inside it, off
the plane (which receives for itself), broken where the depth jumps (an
occluding edge is no surface) or the surface is seen edge-on
(:mod:`sunlit.geometry.depth_mesh`, the near field's triangulation too).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.geometry.depth_mesh import depth_map_triangles
from sunlit.geometry.placement import with_plane_shadows
from sunlit.geometry.plane import Plane, receiver_pixels


def shadow_reach(plane: Plane, corners, sun_dir=None, pad_rel: float = 0.25):
    """Centre and radius of the ball an object's shadow stays in.

    Parameters
    ----------
    plane : Plane
        The proxy plane the object stands on.
    corners : (N, 3) camera-space points bounding the object
    sun_dir : (3,) towards the sun, or None
        With the sun above the plane the corners' shadows on the plane count.
    pad_rel : float
        Added to the radius, as a fraction of the object's bounding radius
        (the penumbra, the light the object occludes from the sky near it).

    Returns
    -------
    (centre (3,), radius float)
    """
    corners = np.asarray(corners, np.float64).reshape(-1, 3)
    centre = corners.mean(axis=0)
    r_obj = float(np.linalg.norm(corners - centre, axis=1).max())
    pts = with_plane_shadows(corners, plane, sun_dir)
    radius = float(np.linalg.norm(pts - centre, axis=1).max()) + pad_rel * r_obj
    return centre, max(radius, 2.0 * r_obj)


@dataclass
class ReceiverMesh:
    """A triangle mesh of the depth map: ``vertices`` (N x 3, camera space),
    ``triangles`` (M x 3 indices, counter-clockwise seen from the camera),
    ``pixels`` (N x 2 (col, row) of each vertex) and ``mask`` (H x W bool:
    the pixels that are a vertex of a triangle, where the mesh stands for
    the photo's surface)."""

    vertices: np.ndarray
    triangles: np.ndarray
    pixels: np.ndarray
    mask: np.ndarray


def depth_receiver_mesh(camera, depth_z, plane: Plane, centre, radius: float, region=None,
                        max_jump: float = 0.05, min_cos: float = 0.08) -> ReceiverMesh | None:
    """The depth map's surface within ``radius`` of ``centre``, off ``plane``.

    The depth map's triangles (:func:`sunlit.geometry.depth_mesh.depth_map_triangles`: two per
    2 x 2 block of pixels, broken where the depth jumps by more than ``max_jump`` or the surface is
    seen edge-on, ``|cos| < min_cos``) whose three vertices are inside the ball and off the plane
    (:func:`receiver_pixels`): the skin an occluding edge would stretch over the gap is left out.

    Parameters
    ----------
    camera : Camera
    depth_z : (H, W) z-depth (0 or non-finite: unknown)
    plane : Plane
    centre, radius : the ball (:func:`shadow_reach`)
    region : (x0, y0, x1, y1) or None
        Only these pixels (the render's region).
    max_jump, min_cos : float

    Returns
    -------
    ReceiverMesh, or None when no triangle is kept.
    """
    d = np.asarray(depth_z, np.float64)
    known = np.isfinite(d) & (d > 0)
    P = camera.points_from_depth(np.where(known, d, 1.0))
    near = np.linalg.norm(P - np.asarray(centre, np.float64), axis=2) <= radius
    use = known & near & ~receiver_pixels(camera, np.where(known, d, 0.0), plane)
    if region is not None:
        x0, y0, x1, y1 = region
        box = np.zeros_like(use)
        box[y0:y1, x0:x1] = True
        use &= box
    vertices, triangles, pixels, mask = depth_map_triangles(P, use, max_jump, min_cos)
    if len(triangles) == 0:
        return None
    return ReceiverMesh(vertices=vertices, triangles=triangles, pixels=pixels, mask=mask)


def confirmed_sun(points, normals, sun_dir, map_image, map_projection, measured) -> np.ndarray:
    """The share of the sun a sunlight map brings to receiver points that the photo confirms.

    The map, built from the plane's pixels, lights a point off the plane with the texel of the
    plane point behind it along the sun, which the photo need not show lit: a wall in a real
    shadow would be lit in the render, and the object's shadow on it would darken the photo's
    shadow twice. The rendered direct shading there is ``L(texel) (n . v)``; the photo's is
    ``measured``; their ratio, clipped to [0, 1], is the weight the shadow-catcher ratio gets
    there (``R' = w R + 1 - w``). Points the map does not light keep weight 1 (the render
    holds no sun to take away there).

    Parameters
    ----------
    points, normals : (N, 3) camera space (unit normals)
    sun_dir : (3,) towards the sun
    map_image : (h, w, 3) the sunlight map's image (shading values)
    map_projection : (3, 4) world point -> map pixel (continuous)
    measured : (N,) or (N, 3) the photo's direct shading at the points

    Returns
    -------
    (N,) float32 in [0, 1]
    """
    X = np.asarray(points, np.float64)
    P = np.asarray(map_projection, np.float64)
    uv = X @ P[:2, :3].T + P[:2, 3]
    h, w = map_image.shape[:2]
    col, row = np.floor(uv[:, 0]).astype(np.int64), np.floor(uv[:, 1]).astype(np.int64)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    L = np.zeros(len(X))
    L[inside] = np.asarray(map_image, np.float64)[row[inside], col[inside]].reshape(inside.sum(), -1).mean(axis=1)
    cos = np.clip(np.asarray(normals, np.float64) @ np.asarray(sun_dir, np.float64), 0.0, None)
    expected = L * cos
    m = np.asarray(measured, np.float64)
    m = m.mean(axis=1) if m.ndim == 2 else m
    out = np.ones(len(X))
    lit = expected > 1e-3 * max(float(expected.max(initial=0.0)), 1e-12)
    out[lit] = np.clip(m[lit] / expected[lit], 0.0, 1.0)
    return out.astype(np.float32)
