"""The environment light at the insertion point, from the photo and its depth
(used when the scene folder has no envmap: ``intrinsics`` mode, photo-only).

1. ``reproject_photo``      for every envmap direction, march a screen-space
   ray from the insertion point through the depth map
   (:mod:`sunlit.geometry.screen_space`); the radiance is the photo at the
   surface it hits, or at the opening (window, sky) it is seen leaving through.
2. ``fill_unseen_from_room`` directions the camera never saw (behind it, out
   of frame) take the radiance of the face of the completed room (a Manhattan
   box, :func:`radiance_box`) their ray meets (indoors, with a normal map);
   ``fill_unseen`` the mean radiance of the seen ones (outdoors); then the
   map is smoothed by a 1-pixel Gaussian.
3. ``calibrate_unseen_to_shadow`` the map is scaled per channel so that its
   shading on the proxy plane (Eq. 2) equals the median shading of the
   shadowed plane pixels nearest the insertion point - the one place where
   the photo shows the environment term alone. With the photo's own shading
   (``intrinsics`` mode) only the directions the photo does not show are
   scaled: the seen ones already hold the radiance the camera measured
   (``calibrate_to_shadow``, the whole map, with an estimated shading).
   Scale factors are kept within [1/20, 20].

The direct sun is not in the map: it is the sunlight map's job (§3.2).
Resolution 64 x 32 (the shading it feeds is low-frequency; the object's
reflections see this map, which is why glossy objects lose most here).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sunlit.colour import LUMA, luminance
from sunlit.geometry.pixels import median_near
from sunlit.geometry.screen_space import DepthField
from sunlit.lighting.envmap.equirect import equirect_directions, equirect_solid_angle
from sunlit.lighting.envmap.irradiance import shading_from_envmap


def reproject_photo(camera, depth, image, point, normal, width: int = 64, max_width: int = 192):
    """(envmap H x W x 3, seen H x W bool) around ``point`` from the photo.

    Parameters
    ----------
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) array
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
    (the frame's edge is often a sunlit wall or the window; docs/history.md,
    "Intrinsics mode", 2026-12-14).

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


#: The room-completion priors of :func:`fill_unseen_from_room`: the ceiling this far above the floor
#: when no ceiling is in view (metres; residential rooms are 2.4-3.0 m high), and an unseen wall at
#: least this far from the camera along its axis (one stands with a little room behind).
CEILING_HEIGHT_M = 2.6
MIN_WALL_DISTANCE_M = 1.0
#: The sky seen through a window out of view, when the photo shows no sky: its radiance is this times
#: the sun's irradiance (per steradian). A clear sky near the horizon is ~5-10 kcd/m^2 under ~100 klx of
#: direct sun (0.05-0.1 sr^-1); hazier skies are brighter.
SKY_PER_SUN_IRRADIANCE = 0.1
#: A window traced from the sunlit patch along a sun known otherwise (``window_in_room`` without a
#: wall) must lie on its wall between the floor and the ceiling, within this much (metres): the trace
#: of a patch that came another way (a skylight, a window in view, a shadow misread) does not.
WINDOW_TOLERANCE_M = 0.3


@dataclass
class RadianceBox:
    """A Manhattan box completing the room beyond the frame: six faces ``axes[i] . X = offsets[i]``
    (``axes`` outward unit normals, camera space), each with the radiance it is given and whether the
    photo shows it."""

    axes: np.ndarray             # (6, 3): floor (down), ceiling (up), +a1, -a1, +a2, -a2
    offsets: np.ndarray          # (6,)
    radiance: np.ndarray         # (6, 3)
    seen: np.ndarray             # (6,) bool
    names: tuple = ("floor", "ceiling", "wall +a1", "wall -a1", "wall +a2", "wall -a2")
    window: tuple | None = None  # (face, centre (3,), half-extents along the wall and up, radiance (3,))

    def first_face(self, point, dirs):
        """The face each ray from ``point`` along ``dirs`` (K, 3) meets first, and the distances along
        the rays to every face (inf where a ray leaves through the face's back or runs parallel).

        Returns
        -------
        face : (K,) int; t : (K, 6) float64
        """
        p = np.asarray(point, np.float64)
        den = np.asarray(dirs, np.float64) @ self.axes.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.offsets[None] - self.axes @ p) / den
        t = np.where((den > 1e-9) & (t > 0), t, np.inf)
        return np.argmin(t, axis=1), t


def radiance_box(camera, depth, normal, image, up, floor_point, min_frac: float = 0.02) -> RadianceBox:
    """The room completed as a Manhattan box: the up axis and two horizontal axes
    from the seen walls' normals (the camera's right, levelled, when none is seen); a face the photo
    shows (at least ``min_frac`` of the known pixels face into the room along it and lie within 5% of
    their depth of its plane) sits at their median offset and gets their median radiance; an unseen
    wall sits beyond every seen point and at least :data:`MIN_WALL_DISTANCE_M` from the camera, an
    unseen ceiling :data:`CEILING_HEIGHT_M` above the floor (or above every seen point), and both get
    the median radiance of the seen walls (the same paint, lit by the same room).

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth; normal : (H, W, 3) camera-facing unit normals; image : (H, W, 3) linear photo
    up : (3,) the floor's normal; floor_point : (3,) a point on the floor

    Returns
    -------
    RadianceBox
    """
    from sunlit.geometry.directions import normalize
    from sunlit.geometry.layout import wall_normals
    from sunlit.geometry.pixels import valid_geometry
    d = np.asarray(depth, np.float32)
    up = normalize(np.asarray(up, np.float64))
    valid = valid_geometry(d, normal)
    walls = wall_normals(normal, valid, up)
    if walls:
        a1 = walls[0] - (walls[0] @ up) * up
    else:
        a1 = np.array([1.0, 0.0, 0.0]) - up[0] * up
    a1 = normalize(a1)
    a2 = np.cross(up, a1)
    axes = np.stack([-up, up, a1, -a1, a2, -a2])
    pts = camera.points_from_depth(np.where(valid, d, 0.0))[valid]
    nrm = np.asarray(normal, np.float64)[valid]
    rad = np.asarray(image, np.float64)[..., :3][valid]
    n_valid = max(len(pts), 1)
    offsets, radiance, seen = np.zeros(6), np.zeros((6, 3)), np.zeros(6, bool)
    proj = pts @ axes.T                                      # (N, 6)
    floor_off = float(-up @ np.asarray(floor_point, np.float64))
    members = {}
    for i, u in enumerate(axes):
        facing = nrm @ u < -0.9                              # inward normal = -u
        if i == 0:
            off = floor_off
        elif facing.sum() >= min_frac * n_valid:
            off = float(np.median(proj[facing, i]))
        else:
            off = None
        if off is not None:
            on = facing & (np.abs(proj[:, i] - off) < 0.05 * np.maximum(pts[:, 2], 1e-6))
            if on.sum() >= min_frac * n_valid:
                offsets[i], radiance[i], seen[i] = off, np.median(rad[on], axis=0), True
                members[i] = on
                continue
        seen_max = float(proj[:, i].max()) if len(pts) else 0.0
        if i == 1:
            offsets[i] = max(seen_max, CEILING_HEIGHT_M - floor_off)
        else:
            offsets[i] = max(seen_max, MIN_WALL_DISTANCE_M)
    wall_seen = [i for i in range(2, 6) if seen[i]]
    if wall_seen:
        wall_rad = np.median(np.concatenate([rad[members[i]] for i in wall_seen]), axis=0)
    else:
        wall_rad = np.median(rad, axis=0) if len(rad) else np.zeros(3)
    for i in range(1, 6):
        if not seen[i]:
            radiance[i] = wall_rad
    return RadianceBox(axes, offsets, radiance, seen)


def window_in_room(box: RadianceBox, sun_dir, wall_inward, patch_points, up, radiance):
    """Put the window a sunlit patch came through (the opening estimator's) into the
    room: the patch's points traced back along the sun to the box face facing ``-wall_inward``, their
    2nd-98th percentile rectangle on it (along the wall and up), given ``radiance`` (the sky).
    ``wall_inward`` None (a sun direction known otherwise: given, or from another estimator): the
    wall most of the patch's rays towards the sun meet first (:meth:`RadianceBox.first_face`).

    Returns
    -------
    RadianceBox
        ``box`` with ``window`` set, or unchanged when the sun does not reach that face.
    """
    from sunlit.geometry.directions import normalize
    v = normalize(np.asarray(sun_dir, np.float64))
    X = np.asarray(patch_points, np.float64)
    if wall_inward is None:
        if len(X) == 0:
            return box
        den = box.axes @ v                                    # (6,)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (box.offsets[None] - X @ box.axes.T) / den[None]
        t = np.where((den[None] > 1e-9) & (t > 0), t, np.inf)
        face = int(np.bincount(np.argmin(t, axis=1), minlength=6).argmax())
    else:
        face = int(np.argmax(box.axes @ -np.asarray(wall_inward, np.float64)))
    a, o = box.axes[face], box.offsets[face]
    if a @ v < 0.05 or face < 2:
        return box
    t = (o - X @ a) / float(a @ v)
    Wp = X + t[:, None] * v
    up = normalize(np.asarray(up, np.float64))               # the faces are vertical: a . up = 0
    along = normalize(np.cross(up, a))
    cu, cz = np.percentile(Wp @ along, [2, 98]), np.percentile(Wp @ up, [2, 98])
    if wall_inward is None and (cz[0] < -box.offsets[0] - WINDOW_TOLERANCE_M
                                or cz[1] > box.offsets[1] + WINDOW_TOLERANCE_M):
        return box       # not a window in that wall: the patch's trace leaves it below the floor or above the ceiling
    centre = a * o + along * cu.mean() + up * cz.mean()        # on the face: a . centre = o
    box.window = (face, centre, (float(cu[1] - cu[0]) / 2, float(cz[1] - cz[0]) / 2),
                  np.asarray(radiance, np.float64))
    return box


def fill_unseen_from_room(env, seen, box: RadianceBox, point, blur: bool = True):
    """Unseen directions take the radiance of the :class:`RadianceBox` face their ray from ``point`` meets
    first, then the map is smoothed by a 1-pixel Gaussian (as :func:`fill_unseen`; ``blur`` False: not,
    for :func:`calibrate_unseen_to_shadow`, which blurs the seen and unseen parts itself).

    Returns
    -------
    (h, w, 3) float32
    """
    if seen.all():
        return env
    h, w = seen.shape
    dirs = equirect_directions(w, h).reshape(-1, 3).astype(np.float64)
    p = np.asarray(point, np.float64)
    face, t = box.first_face(p, dirs)
    filled = env.reshape(-1, 3).copy()
    unseen = ~seen.reshape(-1)
    rad = box.radiance[face]
    if box.window is not None:
        f, centre, (hu, hz), sky = box.window
        hit = p[None] + t[:, f:f + 1] * dirs
        up = box.axes[1]
        along = np.cross(up, box.axes[f])
        rel = np.where(np.isfinite(hit), hit, 0.0) - centre[None]
        inside = (face == f) & np.isfinite(t[:, f]) & (np.abs(rel @ along) <= hu) & (np.abs(rel @ up) <= hz)
        rad = np.where(inside[:, None], sky[None], rad)
    filled[unseen] = rad[unseen].astype(np.float32)
    if not blur:
        return filled.reshape(h, w, 3)
    return cv2.GaussianBlur(filled.reshape(h, w, 3), (0, 0), 1.0, borderType=cv2.BORDER_REFLECT)


def split_seen(filled, seen):
    """The filled map (not yet smoothed) as the sum of its seen and unseen parts, each smoothed by the
    fill's 1-pixel Gaussian: ``blur(filled * seen)`` and ``blur(filled * ~seen)``. The blur is linear, so
    ``seen_part + f * unseen_part`` is the map whose unseen directions were scaled by ``f`` before the
    smoothing, and with ``f`` = 1 the map :func:`fill_unseen_from_room` returns.

    Returns
    -------
    seen_part, unseen_part : (h, w, 3) float32
    """
    m = np.asarray(seen, bool)[..., None]
    f = np.asarray(filled, np.float32)
    blur = lambda x: cv2.GaussianBlur(x, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT)
    return blur(np.where(m, f, 0.0).astype(np.float32)), blur(np.where(m, 0.0, f).astype(np.float32))


def calibrate_unseen_to_shadow(filled, seen, plane_normal, target, min_unseen: float = 0.05):
    """Scale only the directions the photo does not show, per channel, so the map's plane shading
    (Eq. 2) equals ``target``: ``S_seen + f S_unseen = target``, ``f = (target - S_seen) / S_unseen``.

    Why. Eq. 2 integrates the environment's radiance over the plane's hemisphere. Where a ray from the
    insertion point meets a surface (or leaves through an opening) the photo shows, the map holds that
    surface's radiance as the camera measured it - the same linear pixel values the shading and the
    sunlight map are in (Eq. 1), so those directions are not unknown. What the photo does not give is the
    room behind the camera and above the frame (the ceiling, the window the sun came through, lamps):
    their radiance is a prior (the box's faces take the seen walls' median, the window a sky prior), and
    the shadowed plane's shading is the measurement that fixes its level. Scaling the whole map instead
    multiplies the seen floor and walls by the factor the unseen ceiling needs; on the development rooms
    that factor is 1.3-3.3 (the plane sees mostly the unseen upper hemisphere: the seen directions give
    1-14% of its true environment shading, while they hold 0.85-1.08 x the true envmap's radiance),
    so the median normal of a sphere at the object got 1.3-1.9 x the true map's irradiance (dev cases
    0, 4, 7, 15; 0.87-1.01 x with the unseen part alone scaled).

    When the seen part alone reaches the target in some channel (``target - S_seen`` below
    ``min_unseen`` x target: the shadowed pixels see less of the room than the insertion point, or the
    shading is not in the photo's units), there is nothing left to give the unseen part and the
    whole map is scaled as :func:`calibrate_to_shadow` does.

    Parameters
    ----------
    filled : (h, w, 3) array
        The filled map before its smoothing (:func:`fill_unseen_from_room` with ``blur`` False).
    seen : (h, w) bool array
        The directions :func:`reproject_photo` saw.
    plane_normal : (3,) array
    target : (3,) array, SPEC radiance units
    min_unseen : float

    Returns
    -------
    env : (h, w, 3) float32
        Smoothed by the fill's 1-pixel Gaussian.
    factors : (3,) float64
        The unseen part's factors (or the whole map's), clipped to [1/20, 20].
    part : str
        ``"unseen directions"`` or ``"whole map"``.

    References
    ----------
    Projective-shading paper, Eq. 2 (``S_env``) and §3.1.1 (``E_o``).
    """
    seen_part, unseen_part = split_seen(filled, seen)
    n = np.asarray(plane_normal, np.float64)[None]
    s_seen = shading_from_envmap(seen_part, n)[0].astype(np.float64)
    s_unseen = shading_from_envmap(unseen_part, n)[0].astype(np.float64)
    t = np.asarray(target, np.float64)
    rest = t - s_seen
    if not seen.any() or np.any(rest < min_unseen * t) or np.any(s_unseen <= 1e-9):
        out, f = calibrate_to_shadow(seen_part + unseen_part, plane_normal, target)
        return out, f, "whole map"
    f = np.clip(rest / s_unseen, 1 / 20, 20)
    return (seen_part + unseen_part * f.astype(np.float32)).astype(np.float32), f, "unseen directions"


def otsu_threshold(values, bins: int = 128) -> float:
    """Otsu's threshold of ``values`` (1-D): the split of a ``bins``-bin histogram maximising the
    between-class variance ``w0 w1 (mu0 - mu1)^2``; the value at the upper edge of the lower class."""
    v = np.asarray(values, np.float64)
    hist, edges = np.histogram(v, bins=bins)
    p = hist / max(hist.sum(), 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(p)
    m0 = np.cumsum(p * centres)
    w1, total = 1.0 - w0, m0[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (total * w0 - m0) ** 2 / (w0 * w1)
    between = np.where((w0 > 0) & (w1 > 0), between, -1.0)
    return float(edges[int(np.argmax(between)) + 1])


def local_shadow(shading, receiver, at, shadow=None, n: int = 4000, min_contrast: float = 1.5, margin: int = 2):
    """The shadowed receiver pixels near ``at`` for the calibration target, split again on the ``n``
    receiver pixels nearest it (Otsu on log luminance): a split of the whole plane follows the
    environment light's own gradient across a large floor (brighter near the window and the sunlit
    patch, darker far from it) and takes the far, darker floor for shadow, which left the
    environment ~30% too dark on the benchmark's rooms. Kept only where the two sides' median
    luminances differ by ``min_contrast`` (a sun patch near the object); otherwise ``shadow``.

    Returns
    -------
    (H, W) bool array, or ``shadow`` unchanged.
    """
    rec = np.asarray(receiver, bool)
    rows, cols = np.nonzero(rec)
    if rows.size < 50:
        return shadow
    k = np.argsort((cols - at[0]) ** 2 + (rows - at[1]) ** 2)[:n]
    rows, cols = rows[k], cols[k]
    lum = np.log(np.maximum(np.asarray(shading, np.float64)[rows, cols, :3] @ LUMA, 1e-6))
    t = otsu_threshold(lum)
    low, high = lum <= t, lum > t
    if low.sum() < 20 or high.sum() < 20 or np.exp(np.median(lum[high]) - np.median(lum[low])) < min_contrast:
        return shadow
    out = np.zeros(rec.shape, bool)
    out[rows[low], cols[low]] = True
    if margin:            # not the penumbra (nor a blind's slat shadow narrower than it): sun still reaches it
        lit = np.zeros(rec.shape, np.uint8)
        lit[rows[high], cols[high]] = 1
        near_lit = cv2.dilate(lit, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin + 1,) * 2)) > 0
        if (out & ~near_lit).sum() >= 20:
            out &= ~near_lit
    return out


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
        When ``env`` is not an envmap shape (:func:`~sunlit.lighting.envmap.irradiance.shading_from_envmap`).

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
                      width: int = 64, per_channel: bool = True, normal=None, opening=None,
                      seen_absolute: bool = True):
    """Steps 1-3; returns ``(envmap, info)``. ``per_channel`` False scales the whole map by
    one factor (for an estimated, grey shading).

    Parameters
    ----------
    camera : Camera
        Of the depth map's resolution.
    depth : (H, W) array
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
    normal : (H, W, 3) array, optional
        The normal map. Given, the unseen directions are filled from the room completed as a box
        (:func:`radiance_box`, :func:`fill_unseen_from_room`; indoors, ``plane_normal`` the floor's); without
        it, with the seen mean (:func:`fill_unseen`; outdoors).
    opening : (sun_dir, wall_inward, patch_points, sun_irradiance), optional
        The window out of view the sun came through (the sun estimate's opening, or with ``wall_inward``
        None the wall the sunlit patch's rays meet, :func:`window_in_room`): its directions see the
        sky (:func:`window_in_room`), of the photo's median radiance where rays escape through an
        opening in view, else :data:`SKY_PER_SUN_IRRADIANCE` x the sun's irradiance.
    seen_absolute : bool
        The photo's radiance and ``shading`` are in the same linear units (the photo's own shading):
        with the room box's fill (``normal`` given) the calibration scales only the unseen directions
        (:func:`calibrate_unseen_to_shadow`); else (or with ``per_channel`` False, or the seen mean's
        fill) the whole map (:func:`calibrate_to_shadow`).

    Returns
    -------
    envmap : (width // 2, width, 3) float32
        Equirectangular radiance, SPEC axes; no direct sun.
    info : dict
        ``seen_fraction``, ``resolution`` ``[width, height]``; when calibrated, ``calibration`` (the
        factors), ``calibration_of`` (``"unseen directions"`` or ``"whole map"``) and
        ``shading_env_o_target``.

    References
    ----------
    Projective-shading paper, §3.1.1 (the environment map ``E_o``) and Eq. 2 (``S_env_o``, matched to the
    shadowed plane).
    """
    env, seen = reproject_photo(camera, depth, image, point, plane_normal, width=width)
    info = {"seen_fraction": float(seen.mean()), "resolution": [width, width // 2]}
    if normal is not None and not seen.all():
        box = radiance_box(camera, depth, normal, image, plane_normal, point)
        if opening is not None:
            sun_dir, wall_inward, patch_points, sun_E = opening
            d = np.asarray(depth, np.float32)
            hole = ~(np.isfinite(d) & (d > 0))
            img = np.asarray(image, np.float64)[..., :3]
            if hole.sum() >= 20:
                sky, src = np.median(img[hole], axis=0), "the photo's openings"
            else:
                sky, src = SKY_PER_SUN_IRRADIANCE * np.asarray(sun_E, np.float64), "prior x sun irradiance"
            box = window_in_room(box, sun_dir, wall_inward, patch_points, plane_normal, sky)
            if box.window is not None:
                info["window_out_of_view"] = {"radiance": np.asarray(sky).tolist(), "radiance_source": src,
                                              "half_extents_m": list(box.window[2])}
        env = fill_unseen_from_room(env, seen, box, point, blur=False)
        info["unseen_fill"] = "room box"
        info["room_faces_seen"] = [n for n, f in zip(box.names, box.seen) if f]
        filled = env
        seen_part, unseen_part = split_seen(filled, seen)
        env = seen_part + unseen_part                # smoothed as fill_unseen_from_room does
    else:
        env = fill_unseen(env, seen)
        info["unseen_fill"] = "seen mean"
        filled = None
    target = None
    if shading is not None and shadow is not None and at is not None:
        target = median_near(shading, shadow, at)
    if target is not None and luminance(env).max() > 0:
        if per_channel and seen_absolute and filled is not None:
            env, f, part = calibrate_unseen_to_shadow(filled, seen, plane_normal, target)
        else:
            (env, f), part = calibrate_to_shadow(env, plane_normal, target, per_channel=per_channel), "whole map"
        info["calibration"] = np.asarray(f).tolist()
        info["calibration_of"] = part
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
