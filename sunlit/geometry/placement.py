"""Object placement on the proxy plane (SPEC, "Object insertion").

The mesh's bottom centre (along its up axis) is put on the plane point, the up
axis along the plane normal, the front turned towards the camera along the
plane, then turned by ``rotate_deg`` about the up axis, counter-clockwise seen
from above. ``height`` scales the mesh so its extent along the up axis is
``height`` scene units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.errors import ParameterError
from sunlit.validate import check_choice, check_number

#: Per up-axis convention: (right, up, front) unit vectors in the mesh's frame.
#: +Y up (glTF, PLY scans): front +Z.  +Z up (Blender): front -Y.
MESH_AXES = {
    "y": (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])),
    "z": (np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), np.array([0, -1.0, 0])),
}


@dataclass
class Placement:
    """Where and how large an object stands, in camera (world) space."""

    point: np.ndarray          # plane point under the object's bottom centre
    normal: np.ndarray         # plane normal = object's up direction
    height: float              # extent along the up axis, scene units
    up_axis: str = "y"         # the mesh file's up axis, 'y' or 'z'
    rotate_deg: float = 0.0    # about the up axis, counter-clockwise from above
    camera_center: np.ndarray = None  # defaults to the origin (single view)

    def __post_init__(self):
        """Normalise ``normal``, check ``height`` and ``up_axis``, and default ``camera_center`` to the origin."""
        self.point = np.asarray(self.point, dtype=np.float64).reshape(3)
        n = np.asarray(self.normal, dtype=np.float64).reshape(3)
        norm = np.linalg.norm(n)
        if not np.isfinite(norm) or norm < 1e-12:
            raise ParameterError(f"placement normal {n.tolist()} is not a direction")
        self.normal = n / norm
        self.height = check_number("--height", self.height, 0, None, lo_open=True)
        self.up_axis = check_choice("--up", str(self.up_axis).lower(), tuple(MESH_AXES))
        self.camera_center = (np.zeros(3) if self.camera_center is None
                              else np.asarray(self.camera_center, dtype=np.float64).reshape(3))


def rotation_about_axis(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rodrigues' rotation matrix, counter-clockwise about ``axis`` seen from its tip.

    ``R = I + sin(a) [k]_x + (1 - cos(a)) [k]_x^2`` with ``k`` the unit axis.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Non-zero; need not be unit length.
    angle_rad : float
        Radians.

    Returns
    -------
    ndarray, shape (3, 3), float64
        The rotation matrix (``R @ x`` turns ``x``).

    References
    ----------
    O. Rodrigues, J. Math. Pures Appl. 5 (1840) (Rodrigues' rotation formula).
    """
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * k + (1 - np.cos(angle_rad)) * (k @ k)


def facing_direction(placement: Placement) -> np.ndarray:
    """Unit vector along the plane from the object towards the camera, turned by
    ``rotate_deg`` about the normal.

    Parameters
    ----------
    placement : Placement

    Returns
    -------
    ndarray, shape (3,)
        The object's front, unit length and perpendicular to ``placement.normal``. When the camera lies on the
        normal through the point, it faces the image's bottom edge (+y projected onto the plane; -z when the
        normal is along y).
    """
    n = placement.normal
    to_cam = placement.camera_center - placement.point
    d = to_cam - np.dot(to_cam, n) * n
    if np.linalg.norm(d) < 1e-9 * max(1.0, np.linalg.norm(to_cam)):
        # Camera straight along the normal: face the image's bottom edge (+y).
        d = np.array([0.0, 1.0, 0.0]) - n[1] * n
        if np.linalg.norm(d) < 1e-9:
            d = np.array([0.0, 0.0, -1.0]) - n[2] * n
    d = d / np.linalg.norm(d)
    return rotation_about_axis(n, np.deg2rad(placement.rotate_deg)) @ d


def placement_matrix(bbox_min, bbox_max, placement: Placement) -> np.ndarray:
    """4x4 matrix taking mesh-file coordinates to camera (world) coordinates.

    Parameters
    ----------
    bbox_min, bbox_max : (3,) array
        Axis-aligned bounds of the mesh in its own file frame.
    placement : Placement

    Returns
    -------
    (4, 4) array ``M`` with ``x_world = M @ [x_mesh, 1]``.

    Raises
    ------
    ParameterError
        If the mesh has zero extent along its up axis.
    """
    lo = np.asarray(bbox_min, dtype=np.float64)
    hi = np.asarray(bbox_max, dtype=np.float64)
    right_f, up_f, front_f = MESH_AXES[placement.up_axis]
    extent_up = float(np.dot(hi - lo, np.abs(up_f)))
    if not extent_up > 0:
        raise ParameterError("the mesh has zero extent along its up axis; try the other --up axis")
    up_w = placement.normal
    front_w = facing_direction(placement)
    right_w = np.cross(up_w, front_w)
    R = np.stack([right_w, up_w, front_w], axis=1) @ np.stack([right_f, up_f, front_f], axis=0)
    s = placement.height / extent_up
    centre = 0.5 * (lo + hi)
    # bottom centre: centre in the horizontal axes, minimum along +up.
    bottom_f = centre + (np.dot(lo, up_f) - np.dot(centre, up_f)) * up_f
    M = np.eye(4)
    M[:3, :3] = s * R
    M[:3, 3] = placement.point - s * R @ bottom_f
    return M


def object_corners(bbox_min, bbox_max, M) -> np.ndarray:
    """The 8 corners of a mesh's bounding box after the placement ``M``.

    Parameters
    ----------
    bbox_min, bbox_max : (3,) array, mesh-file frame
    M : (4, 4) array, mesh file -> world (:func:`placement_matrix`)

    Returns
    -------
    (8, 3) world points.
    """
    lo, hi = np.asarray(bbox_min), np.asarray(bbox_max)
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return c @ M[:3, :3].T + M[:3, 3]


def with_plane_shadows(points, plane, sun_dir=None) -> np.ndarray:
    """``points`` (N x 3, camera space) and, with the sun above ``plane``, their shadows on it
    along ``sun_dir`` (towards the sun): (N or 2N) x 3."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    if sun_dir is None:
        return points
    v = np.asarray(sun_dir, np.float64)
    vn = float(v @ plane.normal)
    if vn <= 1e-3:
        return points
    return np.concatenate([points, points - (((points - plane.point) @ plane.normal) / vn)[:, None] * v])


def changed_region(camera, plane, corners, sun_dir=None, pad_rel: float = 0.5, pad_px: int = 8,
                   max_fraction: float = 0.6):
    """The image rectangle an inserted object can change: its bounding box
    (``corners``, camera space) and their shadows on ``plane`` along the sun
    direction, projected, padded by ``pad_rel`` of the object's extent in the
    image plus ``pad_px`` pixels (the light the object bounces onto the
    plane, the denoiser's reach).

    Parameters
    ----------
    camera : Camera
    plane : Plane
    corners : (N, 3) camera-space points bounding the object
    sun_dir : (3,) towards the sun, or None (no shadow to cover)
    pad_rel, pad_px : float, int
    max_fraction : float
        Above this share of the frame the rectangle is not worth it.

    Returns
    -------
    (x0, y0, x1, y1) in whole pixels (x1, y1 exclusive), or None - the whole
    frame - when it would cover more than ``max_fraction`` of the image, or
    when a point lies behind the camera.
    """
    corners = np.asarray(corners, np.float64).reshape(-1, 3)
    pts = with_plane_shadows(corners, plane, sun_dir)
    if np.any(pts[:, 2] < 1e-3 * max(float(np.abs(pts[:, 2]).max()), 1e-6)):
        return None
    uv, obj = camera.project(pts), camera.project(corners)
    pad = pad_rel * float(max(np.ptp(obj[:, 0]), np.ptp(obj[:, 1]))) + pad_px
    x0, y0 = np.floor(uv.min(axis=0) - pad).astype(int)
    x1, y1 = np.ceil(uv.max(axis=0) + pad).astype(int)
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, camera.width), min(y1, camera.height)
    if x1 <= x0 or y1 <= y0 or (x1 - x0) * (y1 - y0) > max_fraction * camera.width * camera.height:
        return None
    return int(x0), int(y0), int(x1), int(y1)
