"""Plane-induced homographies and image warping (SPEC pixel convention).

All pixel coordinates are continuous SPEC coordinates: the centre of pixel
(col, row) is at (col + 0.5, row + 0.5).  This is how a sunlight map rendered
from an orthographic 'sun view' is carried onto the camera image through the
proxy plane.

References
----------
.. [HZ] R. Hartley and A. Zisserman, *Multiple View Geometry in Computer
   Vision*, 2nd ed., Cambridge University Press, 2004. Sec. 13.1.
"""
from __future__ import annotations

import cv2
import numpy as np

from sunlit.errors import ParameterError
from sunlit.geometry.plane import Plane

_INTERPOLATION = {
    "nearest": cv2.INTER_NEAREST,
    "linear": cv2.INTER_LINEAR,
    "cubic": cv2.INTER_CUBIC,
    "lanczos": cv2.INTER_LANCZOS4,
}


def _mat(value, shape, name: str) -> np.ndarray:
    m = np.asarray(value, dtype=np.float64)
    if m.shape != shape or not np.all(np.isfinite(m)):
        raise ParameterError(f"{name} must be a finite {shape} array, got shape {m.shape}")
    return m


def plane_induced_homography(K1, K2, R, t, n, d) -> np.ndarray:
    """Homography induced by a plane between two pinhole views [HZ]_ result 13.1.

    Cameras ``P1 = K1 [I | 0]`` and ``P2 = K2 [R | t]``; the plane is
    ``n^T X + d = 0`` in camera-1 coordinates. Then

    ``H = K2 (R - t n^T / d) K1^{-1}``

    maps homogeneous pixel coordinates of view 1 to those of view 2
    (``x2 ~ H x1``) for points on the plane. Sign convention: HZ write the
    plane as ``pi = (v^T, 1)^T``, i.e. ``v^T X + 1 = 0``, and
    ``H = K'(R - t v^T) K^{-1}``; dividing ``n^T X + d = 0`` by ``d`` gives
    ``v = n / d``. Derivation: on the plane ``-n^T X / d = 1``, so
    ``R X + t = (R - t n^T / d) X``.

    Parameters
    ----------
    K1, K2 : array_like, shape (3, 3)
    R : array_like, shape (3, 3)
        Rotation camera 1 -> camera 2.
    t : array_like, shape (3,)
        Translation camera 1 -> camera 2 (``X2 = R X1 + t``).
    n : array_like, shape (3,)
        Plane normal in camera-1 coordinates (need not be unit; ``d`` is
        taken with the same scale).
    d : float
        Plane offset, non-zero (the plane must not pass through camera 1).

    Returns
    -------
    H : ndarray, shape (3, 3), not rescaled.

    Raises
    ------
    ParameterError
        If a matrix or vector has the wrong shape or non-finite entries, or ``d`` is 0 or non-finite.

    References
    ----------
    Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §13.1, result 13.1. The projective-shading paper,
    §3.2.2 ("Sunlight map in the sun's view"), carries the sunlight map between the views with such a homography.
    """
    K1 = _mat(K1, (3, 3), "K1")
    K2 = _mat(K2, (3, 3), "K2")
    R = _mat(R, (3, 3), "R")
    t = _mat(np.reshape(t, -1), (3,), "t")
    n = _mat(np.reshape(n, -1), (3,), "n")
    d = float(d)
    if d == 0.0 or not np.isfinite(d):
        raise ParameterError(f"d must be finite and non-zero (plane through camera 1), got {d}")
    return K2 @ (R - np.outer(t, n) / d) @ np.linalg.inv(K1)


def _plane_points_matrix(plane) -> np.ndarray:
    """4x3 matrix M whose columns span the plane in homogeneous 3D coordinates.

    ``X = M (a, b, 1)^T = point + a t1 + b t2`` runs over the plane.
    """
    if not isinstance(plane, Plane):
        pi = np.asarray(plane, dtype=np.float64).reshape(-1)
        if pi.shape != (4,) or not np.all(np.isfinite(pi)) or not np.any(pi[:3]):
            raise ParameterError(
                "plane must be a Plane or 4 numbers (a, b, c, d) of a X + b Y + c Z + d = 0")
        nrm = pi[:3]
        plane = Plane(point=-pi[3] * nrm / (nrm @ nrm), normal=nrm)
    t1, t2 = plane.basis()
    M = np.zeros((4, 3))
    M[:3, 0] = t1
    M[:3, 1] = t2
    M[:3, 2] = plane.point
    M[3, 2] = 1.0
    return M


def homography_from_projections(P1, P2, plane) -> np.ndarray:
    """Homography carrying view-1 pixels of points on ``plane`` to view-2 pixels.

    Works for any 3x4 projection matrices, projective (``K [R | t]``) or affine
    (last row ``[0, 0, 0, 1]``, e.g. an orthographic sun view). With ``M`` a
    4x3 matrix spanning the plane in homogeneous coordinates
    (``X = M y``, ``y`` plane coordinates), ``P_i M`` is the homography from
    the plane to view ``i``; back-projecting view 1 onto the plane
    [HZ]_ Sec. 13.1 gives

    ``H = (P2 M) (P1 M)^{-1}``.

    Parameters
    ----------
    P1, P2 : array_like, shape (3, 4)
        Projections from a common 3D frame to continuous SPEC pixel coords.
    plane : Plane or array_like (4,)
        The plane in that frame, as a :class:`Plane` or ``(a, b, c, d)``.

    Returns
    -------
    H : ndarray, shape (3, 3), scaled so that ``H[2, 2] = 1`` where possible.

    Raises
    ------
    ParameterError
        If view 1 sees the plane edge-on (``P1 M`` singular), a projection is not a finite 3x4 array, or
        ``plane`` is neither a :class:`Plane` nor 4 finite numbers with a non-zero normal.

    References
    ----------
    Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §13.1. The projective-shading paper, §3.2.2
    ("Sunlight map in the sun's view"): camera view to orthographic sun view through the proxy plane.
    """
    P1 = _mat(P1, (3, 4), "P1")
    P2 = _mat(P2, (3, 4), "P2")
    M = _plane_points_matrix(plane)
    A1 = P1 @ M
    A2 = P2 @ M
    if np.linalg.cond(A1) > 1e12:
        raise ParameterError("plane is seen edge-on by P1: no homography from view 1")
    H = A2 @ np.linalg.inv(A1)
    scale = H[2, 2] if abs(H[2, 2]) > 1e-12 * np.abs(H).max() else np.linalg.norm(H)
    return H / scale


def apply_homography(H, pts) -> np.ndarray:
    """Map continuous pixel coordinates ``pts`` (..., 2) by ``H``: ``x' ~ H [x, y, 1]``.

    Points mapped to infinity come back as inf/nan.

    Parameters
    ----------
    H : array_like, shape (3, 3)
    pts : array_like, shape (..., 2)
        Continuous SPEC coordinates in the source view.

    Returns
    -------
    ndarray, shape (..., 2), float64
        Continuous coordinates in the destination view.

    Raises
    ------
    ParameterError
        If ``H`` is not a finite 3x3 array or the last axis of ``pts`` is not 2.
    """
    H = _mat(H, (3, 3), "H")
    p = np.asarray(pts, dtype=np.float64)
    if p.shape[-1:] != (2,):
        raise ParameterError(f"pts must have shape (..., 2), got {p.shape}")
    h = p @ H[:, :2].T + H[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return h[..., :2] / h[..., 2:3]


def _shift(offset: float) -> np.ndarray:
    return np.array([[1.0, 0.0, offset], [0.0, 1.0, offset], [0.0, 0.0, 1.0]])


def warp_image(image, H, out_width: int, out_height: int,
               interpolation: str = "linear", border=0.0) -> np.ndarray:
    """Warp ``image`` so that source point ``x`` lands on ``H x`` in the output.

    ``H`` maps SOURCE continuous SPEC coordinates (pixel centres at +0.5) to
    DESTINATION continuous coordinates. OpenCV puts pixel centres at integers,
    so ``cv2.warpPerspective`` is given ``H_cv = T(-0.5) H T(+0.5)`` where
    ``T(s)`` translates by ``(s, s)``. OpenCV interpolates with 1/32-pixel
    fixed-point weights, so positions are good to ~0.03 px.

    Parameters
    ----------
    image : array_like, shape (H, W) or (H, W, C)
        Any number of channels (split into groups of at most 4 for OpenCV).
    H : array_like, shape (3, 3)
    out_width, out_height : int
    interpolation : {"nearest", "linear", "cubic", "lanczos"}
    border : float or array_like (C,)
        Value outside the source image.

    Returns
    -------
    warped : ndarray, float32, shape (out_height, out_width[, C]) — same
        number of dimensions and channels as ``image``.

    Raises
    ------
    ParameterError
        If ``H`` is not a finite 3x3 array, ``interpolation`` is unknown, an output size is not > 0, ``image`` is
        not a non-empty H x W or H x W x C array, or ``border`` has neither 1 nor C values.
    """
    H = _mat(H, (3, 3), "H")
    if interpolation not in _INTERPOLATION:
        raise ParameterError(
            f"interpolation must be one of {tuple(_INTERPOLATION)}, got {interpolation!r}")
    if int(out_width) <= 0 or int(out_height) <= 0:
        raise ParameterError(
            f"out_width and out_height must be > 0, got {out_width}x{out_height}")
    img = np.asarray(image, dtype=np.float32)
    if img.ndim not in (2, 3) or img.shape[0] == 0 or img.shape[1] == 0:
        raise ParameterError(f"image must be H x W or H x W x C, got shape {img.shape}")
    was_2d = img.ndim == 2
    if was_2d:
        img = img[..., None]
    C = img.shape[2]
    border_c = np.broadcast_to(np.asarray(border, dtype=np.float64).reshape(-1), (C,)) \
        if np.size(border) in (1, C) else None
    if border_c is None:
        raise ParameterError(f"border must be a scalar or {C} values, got {np.size(border)}")

    H_cv = _shift(-0.5) @ H @ _shift(0.5)
    size = (int(out_width), int(out_height))
    out = np.empty((size[1], size[0], C), dtype=np.float32)
    for c0 in range(0, C, 4):
        chunk = np.ascontiguousarray(img[..., c0:c0 + 4])
        bv = tuple(float(b) for b in border_c[c0:c0 + 4]) + (0.0,) * (4 - chunk.shape[2])
        warped = cv2.warpPerspective(chunk, H_cv, size, flags=_INTERPOLATION[interpolation],
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=bv)
        out[..., c0:c0 + 4] = warped.reshape(size[1], size[0], -1)
    return out[..., 0] if was_2d else out
