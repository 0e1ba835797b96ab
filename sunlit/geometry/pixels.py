"""Per-pixel helpers on the image grid: which pixels have geometry, robust
local statistics around a pixel, resizing maps, label boundaries."""
from __future__ import annotations

import cv2
import numpy as np


def valid_geometry(depth, normal) -> np.ndarray:
    """Pixels with a known depth (finite, > 0) and a unit normal.

    Parameters
    ----------
    depth : (H, W) or (H, W, 1) array or None
    normal : (H, W, 3) array or None

    Returns
    -------
    (H, W) bool; with both None, all True (for the shape of ``depth``).
    """
    ok = np.ones(np.asarray(depth).shape[:2], bool)
    if depth is not None:
        d = np.asarray(depth)[..., 0] if np.asarray(depth).ndim == 3 else np.asarray(depth)
        ok &= np.isfinite(d) & (d > 0)
    if normal is not None:
        ok &= np.isfinite(normal).all(axis=2) & (np.linalg.norm(normal, axis=2) > 0.5)
    return ok


def median_near(values, mask, at, n: int = 400):
    """Per-channel median of ``values`` over the ``n`` pixels of ``mask``
    nearest the pixel ``at``.

    Parameters
    ----------
    values : (H, W[, C]) array
    mask : (H, W) bool
    at : (col, row)
    n : int

    Returns
    -------
    (C,) array (or a scalar for H x W values), or None when ``mask`` is empty.
    """
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return None
    k = np.argsort((cols - at[0]) ** 2 + (rows - at[1]) ** 2)[:n]
    return np.median(np.asarray(values)[rows[k], cols[k]], axis=0)


def work_size(shape, max_width: int) -> tuple[int, int]:
    """(width, height) of an image of ``shape`` scaled down so its width is
    at most ``max_width`` (aspect kept; never enlarged)."""
    h, w = shape[:2]
    f = min(1.0, max_width / w)
    return round(w * f), round(h * f)


def resize_map(a, size, interp=cv2.INTER_AREA) -> np.ndarray:
    """``cv2.resize`` to ``size`` = (width, height) keeping a trailing
    channel axis of length 1 (OpenCV drops it)."""
    a = np.asarray(a, np.float32)
    out = cv2.resize(a, size, interpolation=interp)
    return out[..., None] if a.ndim == 3 and out.ndim == 2 else out


def label_boundaries(labels, side: str = "second") -> np.ndarray:
    """(H, W) bool: where the label changes between horizontal or vertical
    neighbours.

    Parameters
    ----------
    labels : (H, W) int array
    side : "second" or "first"
        Mark the pixel right of / below the change ("second", as drawn in
        overlays and scored against edges), or the one left of / above it
        ("first": aligned with forward differences, as Retinex's gradients).
    """
    lab = np.asarray(labels)
    b = np.zeros(lab.shape, bool)
    change_x, change_y = lab[:, 1:] != lab[:, :-1], lab[1:, :] != lab[:-1, :]
    if side == "second":
        b[:, 1:] |= change_x
        b[1:, :] |= change_y
    else:
        b[:, :-1] |= change_x
        b[:-1, :] |= change_y
    return b


__all__ = ["label_boundaries", "median_near", "resize_map", "valid_geometry", "work_size"]
