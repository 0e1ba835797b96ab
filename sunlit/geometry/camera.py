"""Pinhole camera in OpenCV axes (x right, y down, z forward), SPEC conventions.

The centre of pixel (col, row) is at continuous image coordinate
(col + 0.5, row + 0.5).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from sunlit.errors import ParameterError

_FOV_AXES = ("horizontal", "vertical", "diagonal")


def _check_axis(axis: str) -> None:
    if axis not in _FOV_AXES:
        raise ParameterError(f"axis must be one of {_FOV_AXES}, got {axis!r}")


def K_from_fov(width: int, height: int, fov_deg: float, axis: str = "horizontal") -> np.ndarray:
    """Intrinsics of a centred pinhole camera with square pixels.

    The principal point is the image centre in continuous coordinates,
    ``(cx, cy) = (W/2, H/2)`` (SPEC: pixel (col, row) is centred at
    (col + 0.5, row + 0.5)), and ``f = (L/2) / tan(fov/2)`` where ``L`` is the
    width, height or diagonal of the image for ``axis`` ``"horizontal"``,
    ``"vertical"`` or ``"diagonal"``.

    Parameters
    ----------
    width, height : int
        Image size in pixels (> 0).
    fov_deg : float
        Full field of view in degrees, in (0, 180).
    axis : {"horizontal", "vertical", "diagonal"}
        Which extent of the image ``fov_deg`` spans.

    Returns
    -------
    K : ndarray, shape (3, 3), float64

    Raises
    ------
    ParameterError
        If ``axis`` is not one of the three, a size is not > 0 or ``fov_deg`` is outside (0, 180).

    Examples
    --------
    >>> K_from_fov(640, 480, 90.0)[0, 0]
    320.0
    """
    _check_axis(axis)
    if int(width) <= 0:
        raise ParameterError(f"width must be > 0, got {width}")
    if int(height) <= 0:
        raise ParameterError(f"height must be > 0, got {height}")
    if not (0.0 < float(fov_deg) < 180.0):
        raise ParameterError(f"fov_deg must be in (0, 180), got {fov_deg}")
    width, height = int(width), int(height)
    extent_px = {"horizontal": width, "vertical": height,
                 "diagonal": float(np.hypot(width, height))}[axis]
    f_px = 0.5 * extent_px / np.tan(0.5 * np.radians(float(fov_deg)))
    return np.array([[f_px, 0.0, 0.5 * width],
                     [0.0, f_px, 0.5 * height],
                     [0.0, 0.0, 1.0]])


@dataclass
class Camera:
    """Intrinsics ``K`` (3x3, pixels), image size, optional world->camera 4x4."""

    K: np.ndarray
    width: int
    height: int
    world_to_camera: np.ndarray | None = field(default=None)

    def __post_init__(self):
        """Coerce ``K`` to (3, 3) and ``world_to_camera`` to (4, 4) float64, and the sizes to int."""
        self.K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        self.width = int(self.width)
        self.height = int(self.height)
        if self.world_to_camera is not None:
            self.world_to_camera = np.asarray(self.world_to_camera, dtype=np.float64).reshape(4, 4)

    @classmethod
    def from_json(cls, data: dict) -> Camera:
        """Camera from the dict that :meth:`to_json` writes.

        Parameters
        ----------
        data : dict
            ``"K"`` (3x3 nested lists, pixels), ``"width"``, ``"height"`` and optionally ``"world_to_camera"``
            (4x4 nested lists).

        Returns
        -------
        Camera

        Raises
        ------
        KeyError
            If ``"K"``, ``"width"`` or ``"height"`` is missing.
        """
        return cls(K=data["K"], width=data["width"], height=data["height"],
                   world_to_camera=data.get("world_to_camera"))

    def to_json(self) -> dict:
        """JSON-ready dict: ``width``, ``height``, ``K`` (nested lists) and ``world_to_camera`` when set."""
        out = {"width": self.width, "height": self.height, "K": self.K.tolist()}
        if self.world_to_camera is not None:
            out["world_to_camera"] = self.world_to_camera.tolist()
        return out

    # ------------------------------------------------------------------ optics
    def fov_deg(self, axis: str = "horizontal") -> float:
        """Full field of view in degrees, ``2 atan(L / (2 f))``.

        ``"diagonal"`` uses the half-diagonal in normalised image coordinates,
        ``sqrt((W/2fx)^2 + (H/2fy)^2)``, so it is exact for non-square pixels
        too. Assumes a centred principal point (as :func:`K_from_fov`).

        Parameters
        ----------
        axis : {"horizontal", "vertical", "diagonal"}

        Returns
        -------
        float
            Degrees.

        Raises
        ------
        ParameterError
            If ``axis`` is not one of the three.
        """
        _check_axis(axis)
        tan_x = 0.5 * self.width / self.K[0, 0]
        tan_y = 0.5 * self.height / self.K[1, 1]
        tan_half = {"horizontal": tan_x, "vertical": tan_y,
                    "diagonal": np.hypot(tan_x, tan_y)}[axis]
        return float(np.degrees(2.0 * np.arctan(tan_half)))

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Continuous pixel coordinates of camera-space points.

        ``(u, v) = (K X)_{xy} / (K X)_z``, i.e. ``u = fx x/z + cx`` for a
        skew-free K. Points with ``z = 0`` give inf/nan; points behind the
        camera (``z < 0``) are projected through the centre as well (no culling).

        Parameters
        ----------
        points_cam : array_like, shape (..., 3)

        Returns
        -------
        pixels : ndarray, shape (..., 2), continuous coordinates (SPEC)

        Raises
        ------
        ParameterError
            If the last axis of ``points_cam`` is not 3.
        """
        p = np.asarray(points_cam, dtype=np.float64)
        if p.shape[-1:] != (3,):
            raise ParameterError(f"points_cam must have shape (..., 3), got {p.shape}")
        h = p @ self.K.T
        with np.errstate(divide="ignore", invalid="ignore"):
            return h[..., :2] / h[..., 2:3]

    def unproject(self, pixels: np.ndarray, depth_z: np.ndarray) -> np.ndarray:
        """Camera-space points at z-depth ``depth_z`` seen at continuous ``pixels``.

        ``X = depth_z * K^{-1} [u, v, 1]^T`` (the ray has z = 1, so ``depth_z``
        is the distance along +z, as in SPEC ``depth.exr``).

        Parameters
        ----------
        pixels : array_like, shape (..., 2)
        depth_z : array_like, shape (...) (broadcast against pixels[..., 0])

        Returns
        -------
        points_cam : ndarray, shape (..., 3)

        Raises
        ------
        ParameterError
            If the last axis of ``pixels`` is not 2.
        """
        pix = np.asarray(pixels, dtype=np.float64)
        if pix.shape[-1:] != (2,):
            raise ParameterError(f"pixels must have shape (..., 2), got {pix.shape}")
        z = np.asarray(depth_z, dtype=np.float64)
        return self._rays_z1(pix) * z[..., None]

    def __getstate__(self):
        """Pickled without the cached ``K^-1`` and pixel rays (recomputed on use)."""
        state = self.__dict__.copy()
        state.pop("_k_inv", None)
        state.pop("_pixel_rays", None)
        return state

    def _K_inv(self) -> np.ndarray:
        """``K^-1``, computed once per value of ``K`` (kept with the bytes it was computed from, so a
        changed ``K`` is inverted again; the same numbers as ``np.linalg.inv(K)`` every time)."""
        key = self.K.tobytes()
        cached = self.__dict__.get("_k_inv")
        if cached is None or cached[0] != key:
            cached = (key, np.linalg.inv(self.K))
            self.__dict__["_k_inv"] = cached
        return cached[1]

    def _rays_z1(self, pix: np.ndarray) -> np.ndarray:
        hom = np.concatenate([pix, np.ones(pix.shape[:-1] + (1,))], axis=-1)
        r = hom @ self._K_inv().T
        return r / r[..., 2:3]

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Unit viewing directions (camera space) through continuous ``pixels``.

        Parameters
        ----------
        pixels : array_like, shape (..., 2)
            Continuous SPEC coordinates (pixel centres at +0.5).

        Returns
        -------
        dirs : ndarray, shape (..., 3), unit length, z > 0

        Raises
        ------
        ParameterError
            If the last axis of ``pixels`` is not 2.
        """
        pix = np.asarray(pixels, dtype=np.float64)
        if pix.shape[-1:] != (2,):
            raise ParameterError(f"pixels must have shape (..., 2), got {pix.shape}")
        r = self._rays_z1(pix)
        return r / np.linalg.norm(r, axis=-1, keepdims=True)

    def pixel_grid(self) -> np.ndarray:
        """``H x W x 2`` continuous coordinates ``(col + 0.5, row + 0.5)`` of pixel centres."""
        u = np.arange(self.width, dtype=np.float64) + 0.5
        v = np.arange(self.height, dtype=np.float64) + 0.5
        uu, vv = np.meshgrid(u, v)
        return np.stack([uu, vv], axis=-1)

    def pixel_rays(self) -> np.ndarray:
        """``H x W x 3`` unit rays through the pixel centres (computed once per ``K`` and size; a
        copy is returned, so callers may change it)."""
        key = (self.K.tobytes(), self.width, self.height)
        cached = self.__dict__.get("_pixel_rays")
        if cached is None or cached[0] != key:
            cached = (key, self.rays(self.pixel_grid()))
            self.__dict__["_pixel_rays"] = cached
        return cached[1].copy()

    def points_from_depth(self, depth_z: np.ndarray) -> np.ndarray:
        """Back-project a ``H x W`` z-depth map to ``H x W x 3`` camera-space points.

        Unknown depth (0 or non-finite, SPEC) gives the point 0 or non-finite
        values; mask them with the depth map.

        Parameters
        ----------
        depth_z : array_like, shape (H, W) or (H, W, C)
            z-depth in scene units; the first channel is used.

        Returns
        -------
        points_cam : ndarray, shape (H, W, 3), float64
            Through the pixel centres.

        Raises
        ------
        ParameterError
            If the depth map is not ``height`` x ``width``.
        """
        z = np.asarray(depth_z, dtype=np.float64)
        if z.ndim == 3 and z.shape[2] >= 1:
            z = z[..., 0]
        if z.shape != (self.height, self.width):
            raise ParameterError(
                f"depth_z must have shape ({self.height}, {self.width}), got {np.shape(depth_z)}")
        return self.unproject(self.pixel_grid(), z)

    def contains(self, col, row):
        """Whether integer pixel indices ``(col, row)`` lie inside the image.

        Works element-wise on arrays; returns a bool (or bool array).

        Parameters
        ----------
        col, row : int or array_like of int
            Pixel indices (values are compared as given: ``0 <= col < width``, ``0 <= row < height``).

        Returns
        -------
        bool or ndarray of bool
            A bool for scalar input, else the broadcast shape of ``col`` and ``row``.
        """
        c = np.asarray(col)
        r = np.asarray(row)
        inside = (c >= 0) & (c < self.width) & (r >= 0) & (r < self.height)
        return bool(inside) if inside.ndim == 0 else inside

    def scaled(self, factor: float) -> Camera:
        """The camera of the same view resized by ``factor``.

        Continuous pixel coordinates scale by ``factor`` (SPEC centres at +0.5
        make this exact: the image edges map to the image edges), so rows 0 and
        1 of K are multiplied by ``factor``; width and height are rounded.

        Parameters
        ----------
        factor : float
            Positive and finite; < 1 shrinks.

        Returns
        -------
        Camera
            A new camera; ``world_to_camera`` is copied unchanged.

        Raises
        ------
        ParameterError
            If ``factor`` is not a positive finite number.
        """
        factor = float(factor)
        if not (factor > 0.0 and np.isfinite(factor)):
            raise ParameterError(f"factor must be a positive finite number, got {factor}")
        K = self.K.copy()
        K[:2] *= factor
        return replace(self, K=K, width=int(round(self.width * factor)),
                       height=int(round(self.height * factor)),
                       world_to_camera=None if self.world_to_camera is None
                       else self.world_to_camera.copy())
