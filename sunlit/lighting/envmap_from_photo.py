"""The environment light at the insertion point, from the photo and its depth
(used when the scene folder has no envmap: ``intrinsics`` mode, photo-only).

1. ``reproject_photo``      for every envmap direction, march a screen-space
   ray from the insertion point through the depth map
   (:mod:`sunlit.geometry.screen_space`); the radiance is the photo at the
   surface it hits, or at the opening (window, sky) it is seen leaving through.
2. ``fill_unseen``          directions the camera never saw (behind it, out of
   frame) take the mean radiance of the seen ones, then the map is smoothed
   by a 1-pixel Gaussian.
3. ``calibrate_to_shadow``  the map is scaled per channel so that its shading
   on the proxy plane (Eq. 2) equals the median shading of the shadowed plane
   pixels nearest the insertion point - the one place where the photo shows
   the environment term alone. Scale factors are kept within [1/20, 20].

The direct sun is not in the map: it is the sunlight map's job (§3.2).
Resolution 64 x 32 (the shading it feeds is low-frequency; the object's
reflections see this map, which is why glossy objects lose most here).
"""
from __future__ import annotations

import cv2
import numpy as np

from sunlit.colour import luminance
from sunlit.geometry.pixels import median_near
from sunlit.geometry.screen_space import DepthField
from sunlit.lighting.envmap import equirect_directions, equirect_solid_angle
from sunlit.lighting.irradiance import shading_from_envmap


def reproject_photo(camera, depth, image, point, normal, width: int = 64, max_width: int = 192):
    """(envmap H x W x 3, seen H x W bool) around ``point`` from the photo.

    Parameters
    ----------
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) or (H, W, 1) array
        z-depth; 0 or non-finite is unknown (an opening).
    image : (H, W, C) array, C >= 3
        The linear photo; resized (area) to the depth field's working resolution.
    point : (3,) array
        The insertion point, camera space; rays start ``0.01 z + 0.01`` off it along ``normal``.
    normal : (3,) array
        Unit surface normal at ``point``.
    width : int
        Envmap width; its height is ``width // 2``.
    max_width : int
        Width of the :class:`~sunlit.geometry.screen_space.DepthField` the rays march through.

    Returns
    -------
    env : (width // 2, width, 3) float32
        Equirectangular radiance (SPEC axes, top row = up): the photo where each ray was blocked or
        escaped, 0 elsewhere.
    seen : (width // 2, width) bool
        Directions whose ray was blocked or escaped within 96 steps and 3 x the 95th percentile of the
        known depth.
    """
    d = np.asarray(depth, np.float32)
    d = d[..., 0] if d.ndim == 3 else d
    field = DepthField(camera, d, max_width=max_width)
    h, w = field.z.shape
    img = cv2.resize(np.asarray(image, np.float32)[..., :3], (w, h), interpolation=cv2.INTER_AREA)
    dirs = equirect_directions(width, width // 2).reshape(-1, 3)
    origin = np.asarray(point, np.float64) + np.asarray(normal, np.float64) * (0.01 * point[2] + 0.01)
    finite = d[np.isfinite(d) & (d > 0)]
    max_dist = 3.0 * float(np.percentile(finite, 95)) if finite.size else 10.0
    blocked, escaped, _, col, row = field.march(origin[None], dirs, max_dist, n_steps=96)
    seen = blocked | escaped
    env = np.zeros((dirs.shape[0], 3), np.float32)
    env[seen] = img[row[seen], col[seen]]
    return env.reshape(width // 2, width, 3), seen.reshape(width // 2, width)


def fill_unseen(env, seen):
    """Unseen directions take the mean radiance of the seen ones (solid-angle
    weighted): the room behind the camera is guessed to look like the rest.
    Measured against the true envmaps of the benchmark, copying the nearest
    seen direction instead overestimated the irradiance on vertical surfaces
    by 30-60% (the frame's edge is often a sunlit wall or the window).

    Parameters
    ----------
    env : (h, w, 3) float32 array
        Equirectangular radiance (:func:`reproject_photo`).
    seen : (h, w) bool array

    Returns
    -------
    (h, w, 3) float32
        ``env`` unchanged when every direction was seen; all zeros when none was; otherwise the filled map
        smoothed by a Gaussian of sigma 1 px (reflected borders).
    """
    if seen.all():
        return env
    if not seen.any():
        return np.full_like(env, 0.0)
    h, w = seen.shape
    wts = equirect_solid_angle(w, h) * seen
    mean = (env * wts[..., None]).sum(axis=(0, 1)) / wts.sum()
    filled = np.where(seen[..., None], env, mean.astype(np.float32))
    return cv2.GaussianBlur(filled, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT)


def calibrate_to_shadow(env, plane_normal, target, per_channel: bool = True):
    """Scale ``env`` per channel (or by one factor on luminance) so its plane
    shading (Eq. 2) equals ``target``.

    Parameters
    ----------
    env : (h, w, 3) array
        Equirectangular radiance.
    plane_normal : (3,) array
        The proxy plane's normal.
    target : (3,) array, SPEC radiance units
        The shading the plane should get.
    per_channel : bool
        One factor per channel, or one factor from the luminances.

    Returns
    -------
    env : (h, w, 3) float32
        The scaled map.
    factors : (3,) float64
        The scale factors, clipped to [1/20, 20].

    Raises
    ------
    ParameterError
        When ``env`` is not an envmap shape (:func:`~sunlit.lighting.irradiance.shading_from_envmap`).

    References
    ----------
    Projective-shading paper, Eq. 2 (``S_env``).
    """
    s = shading_from_envmap(env, np.asarray(plane_normal)[None])[0]
    if per_channel:
        f = np.clip(np.asarray(target, np.float64) / np.maximum(s, 1e-9), 1 / 20, 20)
    else:
        f = np.full(3, np.clip(float(luminance(target)) / max(float(luminance(s)), 1e-9), 1 / 20, 20))
    return (env * f.astype(np.float32)).astype(np.float32), f


def envmap_from_photo(camera, depth, image, point, plane_normal, shading=None, shadow=None, at=None,
                      width: int = 64, per_channel: bool = True):
    """Steps 1-3; returns ``(envmap, info)``. ``per_channel`` False scales by
    one factor (for an estimated, grey shading).

    Parameters
    ----------
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) or (H, W, 1) array
        z-depth.
    image : (H, W, C) array, C >= 3
        The linear photo.
    point : (3,) array
        The insertion point, camera space.
    plane_normal : (3,) array
        The proxy plane's unit normal (the rays' offset direction and the calibration's normal).
    shading : (H, W, 3) array, SPEC radiance units, optional
    shadow : (H, W) bool array, optional
        Shadowed plane pixels.
    at : (col, row), optional
        The insertion pixel. With ``shading`` and ``shadow``, the calibration target is the per-channel
        median shading of the 400 ``shadow`` pixels nearest it.
    width : int
        Envmap width; its height is ``width // 2``.
    per_channel : bool

    Returns
    -------
    envmap : (width // 2, width, 3) float32
        Equirectangular radiance, SPEC axes; no direct sun.
    info : dict
        ``seen_fraction``, ``resolution`` ``[width, height]``; when calibrated, ``calibration`` (the
        factors) and ``shading_env_o_target``.

    References
    ----------
    Projective-shading paper, §3.1.1 (the environment map ``E_o``) and Eq. 2 (``S_env_o``, matched to the
    shadowed plane).
    """
    env, seen = reproject_photo(camera, depth, image, point, plane_normal, width=width)
    env = fill_unseen(env, seen)
    info = {"seen_fraction": float(seen.mean()), "resolution": [width, width // 2]}
    target = None
    if shading is not None and shadow is not None and at is not None:
        target = median_near(shading, shadow, at)
    if target is not None and luminance(env).max() > 0:
        env, f = calibrate_to_shadow(env, plane_normal, target, per_channel=per_channel)
        info["calibration"] = np.asarray(f).tolist()
        info["shading_env_o_target"] = np.asarray(target).tolist()
    return env, info


def surroundings_envmap(camera, depth, image, point, up, width: int = 64):
    """``E_obj``'s environment: the photo reprojected around ``point``
    (:func:`envmap_from_photo`) with the upper hemisphere removed (that is
    the sky's term).

    Parameters
    ----------
    camera, depth, image : the scene's camera, z-depth and linear photo
    point : (3,) the insertion point
    up : (3,) the ground normal
    width : int

    Returns
    -------
    (envmap (width / 2, width, 3), info dict)

    References
    ----------
    Outdoor legacy-photo paper, Eqs. 6 and 10 (``E_p^obj``).
    """
    env, info = envmap_from_photo(camera, depth, image, point, up, width=width)
    above = equirect_directions(width, width // 2) @ up > 0
    env[above] = 0.0
    return env, info
