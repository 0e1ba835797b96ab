"""Infinite planes: the proxy plane an object stands on (SPEC "Object insertion").

A plane is stored as a point and a unit normal; its implicit form is
``n . X + d = 0`` with ``d = -n . point``. All in camera space (OpenCV axes)
unless the caller says otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.errors import ParameterError
from sunlit.geometry.camera import Camera

_PARALLEL_EPS = 1e-12


def _vec3(value, name: str) -> np.ndarray:
    v = np.asarray(value, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ParameterError(f"{name} must be 3 finite numbers, got {value!r}")
    return v


@dataclass
class Plane:
    """Plane through ``point`` with unit ``normal`` (normalised on construction).

    Parameters
    ----------
    point : array_like, shape (3,)
    normal : array_like, shape (3,), non-zero
    """

    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self):
        """Check ``point`` and ``normal`` (3 finite numbers, normal non-zero) and normalise ``normal``."""
        self.point = _vec3(self.point, "point")
        n = _vec3(self.normal, "normal")
        norm = np.linalg.norm(n)
        if norm == 0.0:
            raise ParameterError("normal must be non-zero")
        self.normal = n / norm

    @property
    def d(self) -> float:
        """Offset ``d`` of the implicit form ``n . X + d = 0`` (``d = -n . point``)."""
        return float(-self.normal @ self.point)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """``n . X + d`` for points of shape (..., 3): positive on the normal's side.

        Parameters
        ----------
        points : array_like, shape (..., 3)

        Returns
        -------
        ndarray, shape (...), float64
            In the points' units (``normal`` is unit length).

        Raises
        ------
        ParameterError
            If the last axis of ``points`` is not 3.
        """
        p = np.asarray(points, dtype=np.float64)
        if p.shape[-1:] != (3,):
            raise ParameterError(f"points must have shape (..., 3), got {p.shape}")
        return p @ self.normal + self.d

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """Two unit tangent vectors ``(t1, t2)`` with ``t1 x t2 = normal``.

        ``t1`` is the cross product of the coordinate axis least aligned with
        the normal and the normal, so it is well conditioned for every normal.
        """
        n = self.normal
        helper = np.zeros(3)
        helper[np.argmin(np.abs(n))] = 1.0
        t1 = np.cross(helper, n)
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)  # t1 x (n x t1) = n for unit orthogonal t1, n
        return t1, t2


def z_up_frame(plane: Plane) -> np.ndarray:
    """``world_from_camera`` (4 x 4, rigid): camera space (OpenCV axes) to a
    Z-up world in the camera's units whose ground is ``plane`` at z = 0, the
    origin at ``plane.point`` and +Y the camera's viewing direction along the
    ground (its -y, "up in the photo", when it looks straight down), +X to its
    right. +Z is the normal on the camera's side, so the camera stands at
    ``z = |n . C + d|``, its height above the ground (Blender's convention,
    and fSpy's importer's).
    """
    n = plane.normal if plane.signed_distance(np.zeros(3)) >= 0 else -plane.normal
    f = np.array([0.0, 0.0, 1.0]) - n[2] * n
    if np.linalg.norm(f) < 1e-6:
        f = np.array([0.0, -1.0, 0.0]) - (-n[1]) * n
    f /= np.linalg.norm(f)
    R = np.stack([np.cross(f, n), f, n])      # rows: the world's axes in camera space (r x f = n)
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = -R @ plane.point
    return M


def ray_plane_intersection(origins: np.ndarray, directions: np.ndarray,
                           plane: Plane) -> tuple[np.ndarray, np.ndarray]:
    """Intersect rays ``X(t) = o + t dir`` with a plane.

    ``t = -(n . o + d) / (n . dir)``. ``t`` is in units of ``|dir|``.

    Parameters
    ----------
    origins, directions : array_like, shape (..., 3), broadcastable
    plane : Plane

    Returns
    -------
    t : ndarray, shape (...)
        NaN where the ray is parallel to the plane (``|n . dir| < 1e-12``) or
        the hit is behind the origin (``t < 0``).
    points : ndarray, shape (..., 3)
        Hit points, NaN where ``t`` is NaN.

    Raises
    ------
    ParameterError
        If the last axis of ``origins`` or ``directions`` is not 3.
    """
    o = np.asarray(origins, dtype=np.float64)
    v = np.asarray(directions, dtype=np.float64)
    if o.shape[-1:] != (3,) or v.shape[-1:] != (3,):
        raise ParameterError(
            f"origins and directions must have shape (..., 3), got {o.shape} and {v.shape}")
    denom = v @ plane.normal
    num = -(o @ plane.normal + plane.d)
    parallel = np.abs(denom) < _PARALLEL_EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / np.where(parallel, 1.0, denom)
    t = np.where(parallel | (t < 0), np.nan, t)
    points = o + t[..., None] * v
    return t, points


def plane_from_depth_normal(camera: Camera, depth_z: np.ndarray, normal_map: np.ndarray,
                            col: int, row: int) -> Plane:
    """Proxy plane through the 3D point seen at pixel ``(col, row)`` (SPEC).

    The point is the pixel centre ``(col + 0.5, row + 0.5)`` unprojected at
    the depth there; the normal is read from the normal map and flipped if
    needed so that it faces the camera (``n . point < 0``).

    Parameters
    ----------
    camera : Camera
    depth_z : array_like, shape (H, W) or (H, W, C)
        z-depth; the first channel is used.
    normal_map : array_like, shape (H, W, 3)
        Camera-space normals.
    col, row : int
        Integer pixel indices.

    Returns
    -------
    Plane

    Raises
    ------
    ParameterError
        If the pixel is outside the image, the depth there is 0 or
        non-finite, or the normal there is zero or non-finite; also if
        the maps do not match the camera's size or ``col``, ``row`` are
        not integers.

    References
    ----------
    The projective-shading paper, §3.1.1: the proxy plane is defined by the normal and depth at the
    user-specified pixel ``x_o``.
    """
    depth = np.asarray(depth_z)
    if depth.ndim == 3:
        depth = depth[..., 0]
    normals = np.asarray(normal_map)
    if depth.shape != (camera.height, camera.width):
        raise ParameterError(
            f"depth_z must have shape ({camera.height}, {camera.width}), got {np.shape(depth_z)}")
    if normals.shape[:2] != (camera.height, camera.width) or normals.ndim != 3 \
            or normals.shape[2] < 3:
        raise ParameterError(
            f"normal_map must have shape ({camera.height}, {camera.width}, 3), "
            f"got {normals.shape}")
    if int(col) != col or int(row) != row:
        raise ParameterError(f"col, row must be integer pixel indices, got ({col}, {row})")
    col, row = int(col), int(row)
    if not camera.contains(col, row):
        raise ParameterError(
            f"pixel (col={col}, row={row}) is outside the {camera.width}x{camera.height} image")
    z = float(depth[row, col])
    if not np.isfinite(z) or z == 0.0:
        raise ParameterError(
            f"depth_z at pixel (col={col}, row={row}) is unknown ({z}); pick another pixel")
    n = np.asarray(normals[row, col, :3], dtype=np.float64)
    if not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0.0:
        raise ParameterError(
            f"normal_map at pixel (col={col}, row={row}) is invalid ({n.tolist()})")
    point = camera.unproject(np.array([col + 0.5, row + 0.5]), z)
    if n @ point > 0.0:
        n = -n
    return Plane(point=point, normal=n)


def plane_depth_map(camera: Camera, plane: Plane) -> np.ndarray:
    """z-depth of ``plane`` along every pixel ray (through the pixel centres).

    Parameters
    ----------
    camera : Camera
    plane : Plane
        In camera space.

    Returns
    -------
    (H, W) float32, inf where the ray misses the plane (parallel or behind).
    """
    rays = camera.pixel_rays()
    t, pts = ray_plane_intersection(np.zeros(3), rays, plane)
    z = pts[..., 2]
    return np.where(np.isfinite(t), z, np.inf).astype(np.float32)


def plane_receiver_mask(depth_z, plane_depth_z, rel_tol: float = 0.05):
    """Where the photo shows the plane itself (depth agrees within
    ``rel_tol``; 5% absorbs the noise of estimated depth maps), or the
    depth is unknown: where virtual shadows may fall.

    Parameters
    ----------
    depth_z : (H, W) array or None
        The scene's z-depth (0 or non-finite = unknown).
    plane_depth_z : (H, W) array
        :func:`plane_depth_map` of the plane.
    rel_tol : float
        A pixel shows the plane where ``|depth_z - plane_depth_z| <= rel_tol * plane_depth_z``.

    Returns
    -------
    (H, W) float32 in {0, 1}, or None without a depth map.
    """
    if depth_z is None:
        return None
    d = np.asarray(depth_z, dtype=np.float32)
    known = np.isfinite(d) & (d > 0)
    p = np.asarray(plane_depth_z, dtype=np.float32)
    on_plane = np.isfinite(p) & (np.abs(d - p) <= rel_tol * p)
    return (~known | on_plane).astype(np.float32)


def receiver_pixels(camera: Camera, depth_z, plane: Plane):
    """Pixels that show ``plane``: known depth that agrees with it
    (:func:`plane_receiver_mask` without the unknown pixels).

    Parameters
    ----------
    camera : Camera
    depth_z : (H, W) array or None
        The scene's z-depth (0 or non-finite = unknown).
    plane : Plane
        In camera space.

    Returns
    -------
    (H, W) bool, or None without a depth map.
    """
    if depth_z is None:
        return None
    d = np.asarray(depth_z)
    known = np.isfinite(d) & (d > 0)
    return known & (plane_receiver_mask(d, plane_depth_map(camera, plane)) > 0)


def _depth_edge(w: np.ndarray, rel: float) -> np.ndarray:
    """Pixels of inverse depth ``w`` (0 unknown) where the surface breaks: on a plane ``1/z`` is affine in
    the pixel coordinates, so its second difference across the pixel (left-right or up-down) is 0; a
    step to another surface makes it a large part of ``w``. Image borders and unknown pixels count."""
    e = np.ones(w.shape, bool)
    inner = w[1:-1, 1:-1]
    ok = (inner > 0) & (w[1:-1, :-2] > 0) & (w[1:-1, 2:] > 0) & (w[:-2, 1:-1] > 0) & (w[2:, 1:-1] > 0)
    d2 = np.maximum(np.abs(w[1:-1, :-2] + w[1:-1, 2:] - 2 * inner), np.abs(w[:-2, 1:-1] + w[2:, 1:-1] - 2 * inner))
    with np.errstate(invalid="ignore", divide="ignore"):
        e[1:-1, 1:-1] = ~ok | (d2 > rel * inner)
    return e


def surface_normal_at(depth_z, normal_map, col: int, row: int, radius: int = 2, edge_rel: float = 0.02,
                      same_rel: float = 0.03) -> np.ndarray:
    """The normal of the surface seen at pixel ``(col, row)``, safe at depth edges.

    A renderer's normal pass is filtered like its colour: a pixel that a silhouette crosses holds the
    average of the normals of the surfaces it straddles (Cycles' pass at a pillar's edge: far off the
    ground it stands on; docs/history.md, "Insertion on reconstructed views"), while its depth is one
    surface's. So at a depth edge (the second difference of ``1/z`` over 2% of it, :func:`_depth_edge`)
    the normal is the mean of the nearest pixels within ``radius`` that are on the same surface (depth
    within ``same_rel``) and at no edge; elsewhere, or when there is none, the pixel's own normal (unit
    length, as stored otherwise)."""
    d = np.asarray(depth_z, np.float64)
    H, W = d.shape
    r0, r1 = max(row - radius - 1, 0), min(row + radius + 2, H)
    c0, c1 = max(col - radius - 1, 0), min(col + radius + 2, W)
    win = d[r0:r1, c0:c1]
    with np.errstate(divide="ignore"):
        w = np.where(np.isfinite(win) & (win > 0), 1.0 / np.where(win > 0, win, 1.0), 0.0)
    edge = _depth_edge(w, edge_rel)
    own = np.asarray(normal_map[row, col, :3], np.float64)
    if not edge[row - r0, col - c0]:
        return own
    z = float(d[row, col])
    rr, cc = np.mgrid[r0:r1, c0:c1]
    dist = np.maximum(np.abs(rr - row), np.abs(cc - col))
    good = ~edge & (dist <= radius) & (dist > 0) & (np.abs(win - z) <= same_rel * z)
    if not good.any():
        return own
    near = good & (dist == dist[good].min())
    n = np.asarray(normal_map, np.float64)[rr[near], cc[near], :3]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    n = np.where((n @ own < 0)[:, None], -n, n).mean(axis=0)
    return n / np.linalg.norm(n) if np.linalg.norm(n) > 0 else own


def plane_at(camera: Camera, depth_z, normal_map, at, max_angle_deg: float = 10.0,
             max_offset_rel: float = 0.02) -> tuple[Plane, np.ndarray]:
    """The proxy plane at a continuous image coordinate, and the 3D point
    seen there exactly (SPEC "Object insertion": ``--at c,r`` is the
    coordinate ``(c + 0.5, r + 0.5)``).

    The pixel holding ``at`` gives the reference plane (its depth and
    normal, :func:`plane_from_depth_normal`; at a depth edge the normal of
    the nearest pixels on its surface, :func:`surface_normal_at`, as a
    filtered normal pass mixes the surfaces there). The four pixel centres around
    ``at`` are then blended bilinearly - their unit normals and their 3D
    points - keeping only those on the reference plane's surface (normal
    within ``max_angle_deg``, point within ``max_offset_rel`` of its depth
    from the reference plane), so a depth edge beside the pixel does not
    tilt or shift the plane. The point is the ray through ``at`` meeting that
    plane. At a pixel centre the result is the pixel's own plane and point
    (away from depth edges, its own normal).

    Parameters
    ----------
    camera : Camera
    depth_z : (H, W) array, z-depth (0 / non-finite unknown)
    normal_map : (H, W, 3) array, camera-space normals
    at : (2,) continuous image coordinate (SPEC: pixel centres at +0.5)
    max_angle_deg, max_offset_rel : float
        What counts as the same surface.

    Returns
    -------
    (Plane, point): the plane (through ``point``, normal facing the camera)
    and the (3,) camera-space point seen at ``at``.

    Raises
    ------
    ParameterError
        As :func:`plane_from_depth_normal` for the pixel holding ``at``, or
        when the ray through ``at`` does not meet the plane.

    References
    ----------
    Projective-shading paper, §3.1.1 (the proxy plane through the point the
    user clicks, with the normal there).
    """
    at = np.asarray(at, np.float64).reshape(2)
    depth = np.asarray(depth_z)
    col = int(np.clip(np.floor(at[0]), 0, camera.width - 1))
    row = int(np.clip(np.floor(at[1]), 0, camera.height - 1))
    ref = plane_from_depth_normal(camera, depth, normal_map, col, row)
    n_ref = surface_normal_at(depth, normal_map, col, row)
    ref = Plane(point=ref.point, normal=n_ref if n_ref @ ref.point < 0 else -n_ref)
    if at[0] == col + 0.5 and at[1] == row + 0.5:
        return ref, ref.point                                   # a pixel centre: exactly its own plane
    c0, r0 = np.floor(at - 0.5).astype(int)
    fx, fy = at - 0.5 - np.array([c0, r0])
    cos_max = np.cos(np.radians(max_angle_deg))
    normals, points, weights = [], [], []
    for dr, wy in ((0, 1 - fy), (1, fy)):
        for dc, wx in ((0, 1 - fx), (1, fx)):
            c, r = c0 + dc, r0 + dr
            w = wx * wy
            if w <= 0 or not (0 <= c < camera.width and 0 <= r < camera.height):
                continue
            z, n = float(depth[r, c]), np.asarray(normal_map[r, c, :3], np.float64)
            nn = float(np.linalg.norm(n))
            if not (np.isfinite(z) and z > 0 and np.isfinite(nn) and nn > 0):
                continue
            n = n / nn
            n = -n if n @ ref.normal < 0 else n
            p = camera.unproject(np.array([c + 0.5, r + 0.5]), z)
            if n @ ref.normal < cos_max or abs(ref.signed_distance(p)) > max_offset_rel * z:
                continue
            normals.append(n)
            points.append(p)
            weights.append(w)
    plane = ref
    if weights:
        w = np.asarray(weights) / np.sum(weights)
        n = (w[:, None] * np.asarray(normals)).sum(axis=0)
        plane = Plane(point=(w[:, None] * np.asarray(points)).sum(axis=0), normal=n / np.linalg.norm(n))
    t, p = ray_plane_intersection(np.zeros(3), camera.rays(at[None]), plane)
    if not np.isfinite(t[0]):
        raise ParameterError(f"the ray through {at.tolist()} does not meet the plane there")
    return Plane(point=p[0], normal=plane.normal), p[0]


def surface_plane(camera: Camera, depth_z, plane: Plane, normal_map=None, max_rounds: int = 4,
                  max_angle_deg: float = 15.0) -> tuple[Plane, np.ndarray]:
    """The plane of the whole surface that ``plane`` (a click's plane) selects, and its pixels: the
    least-squares plane of the pixels :func:`receiver_pixels` finds on it (with ``normal_map``, only
    those whose normal is within ``max_angle_deg`` of the plane's: a wall meeting the floor agrees
    with the floor's depth along their junction), refitted to the pixels it finds in turn until they
    stop changing (at most ``max_rounds`` fits). Any click on the surface gives
    the same pixels and so the same plane, which is what makes an estimate made on it independent of the
    clicked pixel (no estimate may depend on the clicked pixel beyond the plane it selects).

    Parameters
    ----------
    camera : Camera
    depth_z : (H, W) array
        z-depth; 0 or non-finite is unknown.
    plane : Plane
        The starting plane (:func:`plane_at`).
    normal_map : (H, W, 3) array, optional
        Camera-space normals.
    max_rounds : int
        Least-squares fits at most.
    max_angle_deg : float
        With ``normal_map``: the largest angle between a pixel's normal and the plane's.

    Returns
    -------
    (Plane, receiver)
        The fitted plane (through the pixels' centroid, normal facing the camera) and its (H, W) bool
        pixels; ``plane`` itself and its pixels when fewer than 3 pixels show it.

    Notes
    -----
    The fit is the smallest singular vector of the centred 3D points (total least squares), the points
    of the pixel centres ``(c + 0.5, r + 0.5)`` at their depth.
    """
    d = np.asarray(depth_z)
    nm = None if normal_map is None else np.asarray(normal_map, np.float64)[..., :3]
    cos_max = np.cos(np.radians(max_angle_deg))

    def pixels(pl):
        m = receiver_pixels(camera, d, pl)
        if nm is not None:
            with np.errstate(invalid="ignore"):
                m &= np.abs(nm @ pl.normal) > cos_max * np.linalg.norm(nm, axis=-1)
        return m

    mask = pixels(plane)
    for _ in range(max_rounds):
        rows, cols = np.nonzero(mask)
        if rows.size < 3:
            break
        pts = camera.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), d[rows, cols])
        c = pts.mean(axis=0)
        n = np.linalg.svd(pts - c, full_matrices=False)[2][2]
        n = -n if n @ c > 0 else n
        plane = Plane(point=c, normal=n)
        new = pixels(plane)
        if np.array_equal(new, mask):
            break
        mask = new
    return plane, mask
