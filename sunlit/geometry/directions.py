"""Unit directions: normalising, validating, comparing and sampling them.

Directions follow SPEC: camera space (OpenCV axes), light directions from
the surface towards the light.
"""
from __future__ import annotations

import numpy as np

from sunlit.errors import ParameterError


def normalize(v) -> np.ndarray:
    """``v / |v|`` along the last axis (float64; no check for zero length).

    Parameters
    ----------
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)
    """
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def unit_vector(v, name: str) -> np.ndarray:
    """One direction, checked: finite, three components, not zero.

    Parameters
    ----------
    v : array_like, 3 values
    name : str
        What the vector is, for the error message ("sun direction", "--plane-normal").

    Returns
    -------
    ndarray, shape (3,), float64, unit length

    Raises
    ------
    ParameterError
        ``"<name> [x, y, z] is not a direction"``.
    """
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    n = float(np.linalg.norm(a)) if a.size == 3 and np.all(np.isfinite(a)) else 0.0
    if not n > 1e-12:
        raise ParameterError(f"{name} {a.tolist()} is not a direction")
    return a / n


def angular_error_deg(a, b) -> float:
    """The angle between two directions in degrees (SPEC "Metrics": sun
    direction error). Neither needs to be normalised.

    Parameters
    ----------
    a, b : array_like, shape (3,)
        Non-zero vectors (a zero one gives nan).

    Returns
    -------
    float
        Degrees, in [0, 180].

    Examples
    --------
    >>> angular_error_deg([1, 0, 0], [0, 0, 2])
    90.0
    """
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))))


def hemisphere_directions(normal, n: int, max_zenith_deg: float = 87.0, cone=None) -> np.ndarray:
    """Quasi-uniform directions around ``normal`` (a Fibonacci spiral).

    Parameters
    ----------
    normal : array_like, shape (3,)
        The hemisphere's axis.
    n : int
        Number of spiral points (equal solid angle each) on the cap.
    max_zenith_deg : float
        Keep directions within this angle of ``normal``.
    cone : (axis, deg), optional
        Spiral over this cone instead, then keep the directions within
        ``max_zenith_deg`` of ``normal``.

    Returns
    -------
    ndarray, shape (m, 3), unit directions (m = n without ``cone``).

    References
    ----------
    González, "Measurement of areas on a sphere using Fibonacci and
    latitude-longitude lattices", Math. Geosciences 42 (2010).
    """
    axis, half = (normal, max_zenith_deg) if cone is None else cone
    axis = normalize(axis)
    k = np.arange(n) + 0.5
    cos_max = np.cos(np.radians(half))
    z = 1.0 - k / n * (1.0 - cos_max)
    r = np.sqrt(np.clip(1 - z * z, 0, 1))
    phi = np.pi * (3 - np.sqrt(5)) * k
    local = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    a = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
    t1 = normalize(np.cross(axis, a))
    t2 = np.cross(axis, t1)
    d = local @ np.stack([t1, t2, axis])
    if cone is not None:
        d = d[d @ normalize(normal) > np.cos(np.radians(max_zenith_deg))]
    return d


def rotation_from_quaternion(qw, qx, qy, qz) -> np.ndarray:
    """The 3x3 rotation of the quaternion ``(w, x, y, z)`` (normalised first; COLMAP's order and
    convention, Hamilton). A uniformly random rotation is this of four normal draws."""
    q = np.array([qw, qx, qy, qz], float)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


__all__ = ["angular_error_deg", "hemisphere_directions", "normalize", "rotation_from_quaternion", "unit_vector"]
