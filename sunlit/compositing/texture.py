"""The outdoor paper's texture-mapped real shadows (Eqs. 17-19): the
ground's shadow matte projected along the sun onto the object, and the
background scaled by the ratio of (sun * matte + environment) with and
without the object, so that a virtual shadow only darkens what the sun
reaches (Valença et al.'s 'shadow matte on the object').

It needs the sun's and the environment's contributions apart (two
light-group renders, with and without the object). It cannot shadow what a
glossy or glass object reflects or refracts: the matte is applied where the
surface is, not where its rays go (measured in docs/benchmarks.md).
"""
from __future__ import annotations

import cv2
import numpy as np

from sunlit.compositing.differential import composite_ratio, visible_object_mask
from sunlit.lighting.sunlight_map import shadow_on_plane


def project_matte_onto_object(matte, camera, plane, sun_dir, positions) -> np.ndarray:
    """Eq. 17's ``M_S^obj``: the ground matte read where the sun ray through
    each object point meets the plane.

    Parameters
    ----------
    matte : (H, W) float array, ``M_S^img`` (1 sunlit, 0 shadow)
    camera : Camera
    plane : Plane
    sun_dir : (3,) unit vector towards the sun
    positions : (H, W, 3) world position of the surface seen at each pixel
        (the object render's Position pass)

    Returns
    -------
    (H, W) float32, 1 where the shadow point falls outside the image.

    References
    ----------
    Outdoor legacy-photo paper, Eq. 17.
    """
    G = shadow_on_plane(positions.reshape(-1, 3), plane, sun_dir)
    uv = camera.project(G).reshape(positions.shape[:2] + (2,)).astype(np.float32) - 0.5
    inside = (uv[..., 0] >= 0) & (uv[..., 0] <= camera.width - 1) & (uv[..., 1] >= 0) & \
             (uv[..., 1] <= camera.height - 1)
    sampled = cv2.remap(matte, uv[..., 0], uv[..., 1], interpolation=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
    return np.where(inside, sampled, 1.0).astype(np.float32)


def composite_texture(photo, camera, plane, sun_dir, matte, with_object, without_object,
                      depth=None, receiver=None):
    """Eqs. 17-19 from two light-group renders.

    Parameters
    ----------
    photo : (H, W, 3) linear background
    camera, plane, sun_dir : the scene's camera, proxy plane and sun direction
    matte : (H, W) ``M_S^img``
    with_object, without_object : RenderResult
        Light-group renders ("Combined_sun", "Combined_env", "Position" in
        ``extra``) with and without the object.
    depth : (H, W) array, optional
        The scene's depth: real surfaces in front of the object hide it.
    receiver : (H, W) array, optional
        Where the ratio applies (:func:`sunlit.geometry.plane.plane_receiver_mask`).

    Returns
    -------
    (image, visible) : (H, W, 3) composite and (H, W) visible object mask.

    References
    ----------
    Outdoor legacy-photo paper, Eqs. 17 (object), 18 (background ratio) and 19.
    """
    A, B = with_object, without_object
    a_sun, a_env = A.extra["Combined_sun"], A.extra["Combined_env"]
    b_sun, b_env = B.extra["Combined_sun"], B.extra["Combined_env"]
    m_obj = project_matte_onto_object(matte, camera, plane, sun_dir, A.extra["Position"])
    obj = m_obj[..., None] * a_sun + a_env                                  # Eq. 17
    m = matte[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (a_sun * m + a_env) / (b_sun * m + b_env)                   # Eq. 18
    ratio = np.clip(np.nan_to_num(ratio, nan=1.0, posinf=1.0), 0.0, 4.0)
    visible = visible_object_mask(A.alpha, A.object_depth_z, depth)
    if receiver is not None:
        w = receiver[..., None]
        ratio = w * ratio + (1 - w)
    return composite_ratio(photo, obj, visible, ratio), visible        # Eq. 19


__all__ = ["composite_texture", "project_matte_onto_object"]
