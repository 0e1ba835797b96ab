"""Compositing that keeps the photograph.

Ratio form (outdoor paper, Eqs. 18-19; the default)::

    I_final = M * I_obj + (1 - M) * I_S * I

with ``I_S`` the ratio of the proxy plane rendered with and without the object.
Cycles' shadow-catcher pass is that ratio from a single render, and with a
premultiplied object render ``C`` (proxy plane transparent) Eq. 19 reads::

    I_final = v * C.rgb + (1 - v * C.a) * I * I_S

where ``v`` is 1 where the object is visible (not behind a real surface).
Because the ratio only divides out what the object removes from the plane's
*own* lighting, a virtual shadow falling on a real shadow (where the sunlight
map is already zero) leaves the photograph almost unchanged: no double shadow.

Additive form (Debevec 1998, differential rendering), as an option::

    I_final = M * I_obj + (1 - M) * (I + P_with - P_without)
"""
from __future__ import annotations

import numpy as np

from sunlit.errors import ParameterError


def _check_same_size(photo, *arrays):
    H, W = photo.shape[:2]
    for a in arrays:
        if a is not None and a.shape[:2] != (H, W):
            raise ParameterError(f"render size {a.shape[1]}x{a.shape[0]} differs from the photo's {W}x{H}")


def visible_object_mask(alpha, object_depth_z, depth_z=None, rel_tol=0.01):
    """Object coverage with real occluders in front removed (SPEC "Occlusion").

    Where the depth map puts a real surface nearer than the object (by more
    than ``rel_tol`` relative depth) the object is hidden. Depth 0 or
    non-finite = unknown: the object is kept.

    Parameters
    ----------
    alpha : (H, W) object coverage, clipped to [0, 1]
    object_depth_z : (H, W) camera z of the object's surface (non-finite
        where there is none)
    depth_z : (H, W) camera z of the photo's scene, optional
        None: nothing hides the object.
    rel_tol : float

    Returns
    -------
    (H, W) float32: ``alpha``, 0 where a real surface is in front.

    References
    ----------
    Debevec, "Rendering synthetic objects into real scenes", SIGGRAPH 1998
    (local scene geometry occluding the object).
    """
    alpha = np.clip(alpha, 0.0, 1.0)
    if depth_z is None:
        return alpha.astype(np.float32)
    d = np.asarray(depth_z, dtype=np.float32)
    known = np.isfinite(d) & (d > 0)
    hidden = known & np.isfinite(object_depth_z) & (d < object_depth_z * (1.0 - rel_tol))
    return np.where(hidden, 0.0, alpha).astype(np.float32)


def composite_shadow_catcher(photo, combined_rgba, shadow_ratio, visible=None, receiver=None):
    """Eq. 19 with the shadow-catcher pass: ``v*C.rgb + (1 - v*C.a) * I * R``.

    Parameters
    ----------
    photo : (H, W, 3) linear background ``I``
    combined_rgba : (H, W, 4) premultiplied object render ``C``
    shadow_ratio : (H, W, 3) ratio ``R`` (plane with / without the object)
        NaN and +inf count as 1; negative values as 0.
    visible : (H, W), optional visibility ``v`` of the object (default C.a > 0)
        Thresholded at 0. Without it ``v`` is 1 everywhere, which for a
        premultiplied ``C`` amounts to C.a > 0.
    receiver : (H, W), optional; where 0 the ratio is not applied (pixels that
        are not the proxy plane in the photo)
        Fractional values blend: ``R' = w R + (1 - w)``.

    Returns
    -------
    (H, W, 3) float32 composite.

    Raises
    ------
    ParameterError
        ``combined_rgba`` or ``shadow_ratio`` differs in size from the photo.

    References
    ----------
    Outdoor legacy-photo paper, Eqs. 18-19.
    """
    _check_same_size(photo, combined_rgba, shadow_ratio)
    C = np.asarray(combined_rgba, dtype=np.float32)
    a = C[..., 3:4]
    vis = np.ones_like(a) if visible is None else (np.asarray(visible, np.float32)[..., None] > 0)
    R = np.clip(np.nan_to_num(np.asarray(shadow_ratio, np.float32), nan=1.0, posinf=1.0), 0.0, None)
    if receiver is not None:
        w = np.asarray(receiver, np.float32)[..., None]
        R = w * R + (1.0 - w)
    cov = a * vis
    out = vis * C[..., :3] + (1.0 - cov) * photo * R
    return out.astype(np.float32)


def composite_ratio(photo, object_rgb, mask, ratio):
    """Eq. 19 of the outdoor paper: ``M * I_obj + (1 - M) * I_S * I``.

    Parameters
    ----------
    photo : (H, W, 3) linear background ``I``
    object_rgb : (H, W, 3) object render ``I_obj``
    mask : (H, W) object mask ``M`` in [0, 1]
    ratio : (H, W, 3) shadow ratio ``I_S`` (Eq. 18)

    Returns
    -------
    (H, W, 3) float32

    Raises
    ------
    ParameterError
        ``object_rgb`` or ``ratio`` differs in size from the photo.

    References
    ----------
    Outdoor legacy-photo paper, Eq. 19.
    """
    _check_same_size(photo, object_rgb, ratio)
    M = np.asarray(mask, np.float32)[..., None]
    return (M * object_rgb + (1.0 - M) * ratio * photo).astype(np.float32)


def composite_additive(photo, object_rgb, mask, plane_with, plane_without):
    """Debevec's differential rendering: ``M*I_obj + (1-M)*(I + P_with - P_without)``.

    Parameters
    ----------
    photo : (H, W, 3) linear background ``I``
    object_rgb : (H, W, 3) object render ``I_obj``
    mask : (H, W) object mask ``M`` in [0, 1]
    plane_with, plane_without : (H, W, 3) local scene (proxy plane) rendered
        with and without the object

    Returns
    -------
    (H, W, 3) float32, clipped at 0.

    Raises
    ------
    ParameterError
        A render differs in size from the photo.

    References
    ----------
    Debevec, "Rendering synthetic objects into real scenes", SIGGRAPH 1998
    (differential rendering).
    """
    _check_same_size(photo, object_rgb, plane_with, plane_without)
    M = np.asarray(mask, np.float32)[..., None]
    out = M * object_rgb + (1.0 - M) * (photo + plane_with - plane_without)
    return np.clip(out, 0.0, None).astype(np.float32)


def composite_insertion(photo, with_object, without_object=None, depth=None, receiver=None):
    """The insertion composite from the render(s) of the insertion scene.

    Parameters
    ----------
    photo : (H, W, 3) linear background
    with_object : RenderResult
        The scene with the object; with a shadow-catcher plane its
        ``shadow_catcher`` pass is the ratio of Eq. 18.
    without_object : RenderResult, optional
        The scene without the object (opaque plane): given, Debevec's
        additive form is used instead of the ratio.
    depth : (H, W) array, optional
        The scene's depth: real surfaces in front of the object hide it.
    receiver : (H, W) array, optional
        Where virtual shadows may fall (:func:`sunlit.geometry.plane.plane_receiver_mask`).

    Returns
    -------
    (image, visible) : (H, W, 3) composite and (H, W) visible object mask.

    References
    ----------
    Outdoor legacy-photo paper, Eqs. 18-19 (ratio); Debevec, "Rendering
    synthetic objects into real scenes", SIGGRAPH 1998 (additive).
    """
    visible = visible_object_mask(with_object.alpha, with_object.object_depth_z, depth)
    if without_object is not None:
        w = 1.0 if receiver is None else receiver[..., None]
        rgb_with, rgb_without = with_object.combined[..., :3], without_object.combined[..., :3]
        out = composite_additive(photo, rgb_with, visible, w * rgb_with + (1 - w) * rgb_without, rgb_without)
        return out, visible
    out = composite_shadow_catcher(photo, with_object.combined, with_object.shadow_catcher,
                                   visible=visible, receiver=receiver)
    return out, visible
