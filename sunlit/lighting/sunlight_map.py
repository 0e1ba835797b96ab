"""Sunlight-map computation (projective-shading paper §3.2.2), as named steps
(:func:`build_sunlight_map` runs them in order).

1. ``direct_shading``        Eq. 1: S_direct = S - S_env_o
2. ``camera_view_sunlight``  Eq. 3: L_cam = S_direct / (N_o . v) where N_o . v > 0
3. ``sunlight_map_frame``    where the map sits (translation t above the object)
                             and how large it is (object + shadow footprint)
4. ``warp_to_sun_view``      camera view -> sun view by the homography induced
                             by the proxy plane (Hartley-Zisserman 13.1), so
                             occluders in the image never cover their shadows.
5. ``trace_to_receivers``    (:func:`build_sunlight_map_at_receivers`) each sun
                             ray followed through the depth map below the object:
                             where it meets a real surface off the plane first,
                             the texel is Eq. 3 at that surface
                             (``receiver_sunlight``, its own normal).

Choices the paper leaves open (measured in docs/benchmarks.md):
- Pixels of the camera-view map that do not show the proxy plane (depth off
  the plane by > 5%) and sun-view pixels outside the photo are unknown; they
  take the value of the nearest known pixel on their line along the plane's
  normal as the sun sees it (:func:`fill_along`: the shadows of upright
  occluder edges continue along it), else of the nearest known pixel. The
  nearest pixel alone smeared the photo's last row across the upper half of
  tall objects whose sunlight comes from floor behind the camera
  (docs/history.md, "Rendering fidelity and speed").
- The map covers the object's bounding box, its shadow on the plane
  projected along v, and the plane within 4 bounding radii of the object's
  foot (the sunlit floor around the object lights it by reflection), plus
  25% margin; its pixels are half the camera's footprint at the object
  (capped at 1024 px a side). Covering only the object and its shadow did
  worse on the benchmark's given mode (docs/history.md, "Indoor benchmark:
  Table 1 analogue").
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from sunlit.errors import ParameterError
from sunlit.geometry.homography import homography_from_projections, warp_image
from sunlit.geometry.plane import Plane, plane_depth_map, plane_receiver_mask, receiver_pixels
from sunlit.scene.description import SunlightMap


def direct_shading(shading, shading_env_o):
    """Eq. 1: direct sun shading as total shading minus the (constant, Eq. 2)
    environment shading at the insertion point, clipped at 0.

    Parameters
    ----------
    shading : (H, W, 3) array, SPEC radiance units
    shading_env_o : (3,) array, Eq. 2's ``S_env_o``

    Returns
    -------
    (H, W, 3) float32

    References
    ----------
    Projective-shading paper, Eq. 1.
    """
    return np.clip(np.asarray(shading, np.float32) - np.asarray(shading_env_o, np.float32), 0.0, None)


def camera_view_sunlight(shading_direct, plane_normal, sun_dir):
    """Eq. 3: ``L_cam = S_direct / (N_o . v)``.

    Parameters
    ----------
    shading_direct : (H, W, 3) array
    plane_normal, sun_dir : (3,) unit vectors (camera space)

    Returns
    -------
    (H, W, 3) float32

    Raises
    ------
    ParameterError
        When the sun is below the plane (``N_o . v <= 0``).

    References
    ----------
    Projective-shading paper, Eq. 3.
    """
    cos = float(np.dot(plane_normal, sun_dir))
    if cos <= 1e-6:
        raise ParameterError(
            f"the sun direction {np.round(sun_dir, 4).tolist()} is below the proxy plane "
            f"(N_o . v = {cos:.3f} <= 0): the sun must light the plane the object stands on; "
            "check the sun direction and the plane normal at the insertion pixel")
    return (np.asarray(shading_direct, np.float32) / cos).astype(np.float32)


def shadow_on_plane(points, plane: Plane, sun_dir):
    """Where points cast their shadow on ``plane`` along -v (sun direction v).

    Parameters
    ----------
    points : (..., 3) array
        Camera-space points.
    plane : Plane
        The receiving (proxy) plane.
    sun_dir : (3,) array
        Direction towards the sun; its length does not matter.

    Returns
    -------
    (..., 3) float64
        The points' shadows on the plane (non-finite when ``sun_dir`` is parallel to the plane).
    """
    p = np.asarray(points, dtype=np.float64)
    s = (p - plane.point) @ plane.normal / float(np.dot(plane.normal, sun_dir))
    return p - s[..., None] * sun_dir


def sunlight_map_frame(plane: Plane, sun_dir, object_corners, camera,
                       margin=0.25, oversample=2.0, max_res=1024, bounce_radius=4.0):
    """Centre, x axis, size and resolution of the sunlight map.

    The rectangle is perpendicular to v, above the object (distance: twice the
    object's bounding radius from its centre, so the light plane lies between
    any real occluder and the object as in Fig. 4), and covers the object and
    its shadow footprint.

    Parameters
    ----------
    plane : Plane
        The proxy plane, camera space.
    sun_dir : (3,) array
        Unit direction v towards the sun, camera space.
    object_corners : (N, 3) array
        Camera-space points bounding the placed object (e.g. its 8 bounding-box corners).
    camera : Camera
        Its focal length ``K[0, 0]`` sets the pixel size.
    margin : float
        Added on each side, as a fraction of the covered extent.
    oversample : float
        Map pixels per camera-pixel footprint at the object's depth (2: half the footprint).
    max_res : int
        Largest resolution per side (the least is 16).
    bounce_radius : float
        Radius, in object bounding radii, of the disc of the plane around the object's foot that is
        covered too.

    Returns
    -------
    center : (3,) float64
        Centre of the rectangle (the map's translation t).
    axis_x : (3,) float64
        Unit image x axis, perpendicular to v: camera x made perpendicular to v (camera z when v is
        nearly along x).
    size : (float, float)
        Width and height in scene units.
    resolution : (int, int)
        Width and height in pixels.

    References
    ----------
    Projective-shading paper, §3.2.1 and Fig. 4 (sunlight-map placement).
    """
    v = np.asarray(sun_dir, dtype=np.float64)
    corners = np.asarray(object_corners, dtype=np.float64).reshape(-1, 3)
    centre = corners.mean(axis=0)
    radius = float(np.linalg.norm(corners - centre, axis=1).max())
    shadows = shadow_on_plane(corners, plane, v)
    # the sunlit plane around the object lights it by reflection: cover a disc of
    # bounce_radius x the object's radius around its foot too
    foot = centre - ((centre - plane.point) @ plane.normal) * plane.normal
    t1 = np.cross(plane.normal, [1.0, 0.0, 0.0] if abs(plane.normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(plane.normal, t1)
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    disc = foot + bounce_radius * radius * (np.cos(ang)[:, None] * t1 + np.sin(ang)[:, None] * t2)
    pts = np.concatenate([corners, shadows, disc], axis=0)
    ax = np.array([1.0, 0.0, 0.0]) - v[0] * v
    if np.linalg.norm(ax) < 1e-3:
        ax = np.array([0.0, 0.0, 1.0]) - v[2] * v
    ax /= np.linalg.norm(ax)
    ay = np.cross(v, ax)
    origin = centre + 2.0 * max(radius, 1e-6) * v
    rel = pts - origin
    xs, ys = rel @ ax, rel @ ay
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    sx = (x1 - x0) * (1 + 2 * margin) + 1e-6
    sy = (y1 - y0) * (1 + 2 * margin) + 1e-6
    center = origin + 0.5 * (x0 + x1) * ax + 0.5 * (y0 + y1) * ay
    z = max(float(centre[2]), 1e-6)
    pixel = z / float(camera.K[0, 0]) / oversample
    res = (int(np.clip(np.ceil(sx / pixel), 16, max_res)), int(np.clip(np.ceil(sy / pixel), 16, max_res)))
    return center, ax, (sx, sy), res


def _fill_unknown(image, known):
    """Give unknown pixels the value of the nearest known one."""
    if known.all():
        return image
    if not known.any():
        raise ParameterError("no pixel of the sunlight map is known: the proxy plane is not visible")
    idx = ndimage.distance_transform_edt(~known, return_distances=False, return_indices=True)
    return image[idx[0], idx[1]]


def _nearest_along_rows(known):
    """Per pixel, the column of the nearest known pixel in its row (-1: none)."""
    h, w = known.shape
    cols = np.broadcast_to(np.arange(w), (h, w))
    left = np.maximum.accumulate(np.where(known, cols, -1), axis=1)
    right = np.minimum.accumulate(np.where(known, cols, w)[:, ::-1], axis=1)[:, ::-1]
    use_right = (right < w) & ((left < 0) | (right - cols < cols - left))
    return np.where(use_right, right, left)


def fill_along(image, known, direction):
    """Give unknown pixels the value of the nearest known pixel on the line
    through them along ``direction`` (col, row), either way; pixels whose
    line meets no known pixel take the nearest known one.

    Used by :func:`warp_to_sun_view` with the proxy plane's normal as seen
    from the sun: shadows of occluder edges along the normal (window
    mullions, door and furniture edges, the paper's anchor occluders, §3.1.2)
    run along that line, so the fill continues them where the photo stops.

    Parameters
    ----------
    image : (H, W, C) array
    known : (H, W) bool array
    direction : (2,) direction in pixel units (col, row)

    Returns
    -------
    (H, W, C) array, ``image`` where known.
    """
    import cv2
    if known.all() or not known.any():
        return _fill_unknown(image, known)
    d = np.asarray(direction, np.float64)
    if not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
        return _fill_unknown(image, known)
    h, w = known.shape
    angle = np.degrees(np.arctan2(d[1], d[0]))
    side = int(np.ceil(np.hypot(w, h))) + 2
    R = cv2.getRotationMatrix2D((w / 2.0, h / 2.0), angle, 1.0)      # direction -> +x
    R[:, 2] += (side - w) / 2.0, (side - h) / 2.0
    rot = lambda a, flags: cv2.warpAffine(a, R, (side, side), flags=flags, borderMode=cv2.BORDER_CONSTANT,
                                          borderValue=0)
    k_rot = rot(known.astype(np.uint8), cv2.INTER_NEAREST) > 0
    col = _nearest_along_rows(k_rot)
    # where each rotated pixel's value comes from, back in the original pixels
    rows = np.broadcast_to(np.arange(side)[:, None], (side, side))
    Rinv = cv2.invertAffineTransform(R)
    src_x = Rinv[0, 0] * col + Rinv[0, 1] * rows + Rinv[0, 2]
    src_y = Rinv[1, 0] * col + Rinv[1, 1] * rows + Rinv[1, 2]
    src = np.stack([src_x, src_y], axis=-1).astype(np.float32)
    src[col < 0] = -1
    back = cv2.warpAffine(src, R, (w, h), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=-1)
    sx, sy = np.rint(back[..., 0]).astype(int), np.rint(back[..., 1]).astype(int)
    ok = (sx >= 0) & (sy >= 0) & (sx < w) & (sy < h)
    ok[ok] &= known[sy[ok], sx[ok]]
    out = _fill_unknown(image, known)
    take = ~known & ok
    out[take] = image[sy[take], sx[take]]
    return out


def warp_to_sun_view(L_cam, camera, plane: Plane, sun_dir, frame, known_cam=None, fill: bool = True) -> SunlightMap:
    """Transform the camera-view map ``L_cam`` (H x W x 3) to the sun's view.

    The sun view is the orthographic projection of the map rectangle
    (:meth:`SunlightMap.projection_matrix`); camera and sun view are related
    through the proxy plane by ``H = (P_sun M)(P_cam M)^-1``. ``known_cam``
    (H x W bool) marks camera pixels that show the plane.

    Parameters
    ----------
    L_cam : (H, W), (H, W, 1) or (H, W, 3) array, SPEC radiance units
        The camera-view sunlight map (Eq. 3); one channel is repeated to three.
    camera : Camera
        The photo's camera; its frame is the world frame (``P_cam = K [I | 0]``).
    plane : Plane
        The proxy plane, camera space.
    sun_dir : (3,) array
        Unit direction v towards the sun.
    frame : tuple
        ``(center, axis_x, size, (width, height))`` from :func:`sunlight_map_frame`.
    known_cam : (H, W) bool array, optional
        Camera pixels to read; all when None.
    fill : bool
        False: unknown sun-view pixels are left NaN (for :func:`fill_sun_view` after more is known).

    Returns
    -------
    SunlightMap
        ``image`` (height, width, 3) float32. Sun-view pixels whose bilinearly warped known-weight is at most
        0.5 (outside the photo or not showing the plane) take the value of the nearest known pixel.

    Raises
    ------
    ParameterError
        When ``L_cam`` has another shape, when no sun-view pixel is known, or when the camera sees the
        plane edge-on.

    References
    ----------
    Projective-shading paper, §3.2.2 ("Sunlight map in the sun's view") and Fig. 7; Hartley & Zisserman,
    Multiple View Geometry, §13.1 (the plane-induced homography).
    """
    center, ax, size, (w, h) = frame
    slm = SunlightMap(image=np.zeros((h, w, 3), np.float32), direction=sun_dir,
                      center=center, axis_x=ax, size=size)
    P_cam = camera.K @ np.hstack([np.eye(3), np.zeros((3, 1))])
    H = homography_from_projections(P_cam, slm.projection_matrix(), plane)
    L = np.asarray(L_cam, np.float32)
    if L.ndim == 2:
        L = L[..., None]
    if L.ndim != 3 or L.shape[2] not in (1, 3):
        raise ParameterError(f"L_cam must be H x W or H x W x 3, got shape {L.shape}")
    if L.shape[2] == 1:
        L = np.repeat(L, 3, axis=2)
    known = np.ones(L.shape[:2], np.float32) if known_cam is None else known_cam.astype(np.float32)
    stacked = np.concatenate([L * known[..., None], known[..., None]], axis=2)
    warped = warp_image(stacked, H, w, h, interpolation="linear", border=0.0)
    weight = warped[..., 3]
    good = weight > 0.5
    img = np.where(good[..., None], warped[..., :3] / np.maximum(weight, 1e-6)[..., None], 0.0)
    slm.image = img.astype(np.float32)
    if not fill:
        slm.image[~good] = np.nan
        return slm
    return fill_sun_view(slm, plane, good)


def fill_sun_view(slm: SunlightMap, plane: Plane, known) -> SunlightMap:
    """The sun-view pixels not ``known`` (h x w bool) filled in place (:func:`fill_along`, along the
    plane's normal as the sun sees it); returns ``slm``."""
    w, h = slm.resolution
    size = slm.size
    n = np.asarray(plane.normal, np.float64)
    p = n - (n @ slm.direction) * slm.direction               # the normal as the sun sees it
    direction = (p @ slm.axis_x * w / size[0], -(p @ slm.axis_y) * h / size[1])
    slm.image = fill_along(np.where(known[..., None], slm.image, 0.0).astype(np.float32), known,
                           direction).astype(np.float32)
    return slm


def receiver_sunlight(shading_direct, normal, sun_dir, min_cos: float = 0.1):
    """Eq. 3 at each pixel's own surface: ``L_x = S_direct_x / (N_x . v)`` where ``N_x . v >= min_cos``,
    NaN elsewhere (a surface turned from the sun, or so grazing that the division only amplifies noise).

    Parameters
    ----------
    shading_direct : (H, W, 3) array, ``S_direct`` (Eq. 1)
    normal : (H, W, 3) camera-space unit normals (non-finite: unknown)
    sun_dir : (3,) unit vector towards the sun
    min_cos : float

    Returns
    -------
    (H, W, 3) float32
    """
    cos = np.asarray(normal, np.float64)[..., :3] @ np.asarray(sun_dir, np.float64)
    ok = np.isfinite(cos) & (cos >= min_cos)
    S = np.asarray(shading_direct, np.float32)[..., :3]
    return np.where(ok[..., None], S / np.where(ok, cos, 1.0)[..., None], np.nan).astype(np.float32)


def _box_entry(T, v, corners):
    """Where rays ``T - t v`` (N x 3) enter the box of ``corners`` (8 x 3, :func:`object_corners`'s order:
    index 4 i_x + 2 i_y + i_z): (N,) t, NaN for rays that miss it."""
    c = np.asarray(corners, np.float64).reshape(8, 3)
    centre = c.mean(axis=0)
    t0 = np.full(len(T), -np.inf)
    t1 = np.full(len(T), np.inf)
    for edge in (c[4] - c[0], c[2] - c[0], c[1] - c[0]):
        half = 0.5 * float(np.linalg.norm(edge))
        e = edge / max(2.0 * half, 1e-12)
        o = (T - centre) @ e
        d = -float(v @ e)
        if abs(d) < 1e-12:
            outside = np.abs(o) > half
            t0[outside], t1[outside] = np.inf, -np.inf
            continue
        a, b = (-half - o) / d, (half - o) / d
        t0, t1 = np.maximum(t0, np.minimum(a, b)), np.minimum(t1, np.maximum(a, b))
    return np.where(t0 <= t1, t0, np.nan)


def _pixel_of(camera, X):
    """(col, row) int64 pixels holding camera-space points ``X`` (N x 3) and their z."""
    K = camera.K
    z = X[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (K[0, 0] * X[:, 0] + K[0, 1] * X[:, 1]) / z + K[0, 2]
        r = K[1, 1] * X[:, 1] / z + K[1, 2]
    ok = np.isfinite(u) & np.isfinite(r) & (np.abs(u) < 1e9) & (np.abs(r) < 1e9)
    return np.where(ok, np.floor(u), -1).astype(np.int64), np.where(ok, np.floor(r), -1).astype(np.int64), z


def _march(camera, depth, T, v, t_start, t_end, ds, max_jump, max_steps):
    """The first crossing of rays ``T - t v`` (t from ``t_start`` to ``t_end``, steps ``ds``) from in front
    of the depth map's surface to just behind it (``0 <= z - D <= max_jump D``), interpolated where
    ``z - D`` changes sign; NaN where none."""
    t_hit = np.full(len(T), np.nan)
    active = np.nonzero(t_end > t_start)[0]
    if len(active) == 0:
        return t_hit
    n_steps = min(int(np.ceil((t_end[active] - t_start[active]).max() / ds)) + 1, max_steps)
    prev = np.full(len(T), np.nan)            # z - D at the previous step (NaN: unknown)
    for k in range(n_steps):
        if len(active) == 0:
            break
        t = np.minimum(t_start[active] + k * ds, t_end[active])
        f, D, _, _ = _behind(camera, T[active] - t[:, None] * v, depth)
        f_prev = prev[active]
        crossed = (f_prev < 0) & (f >= 0) & (f <= max_jump * D)
        a = f_prev[crossed] / (f_prev[crossed] - f[crossed])
        t_hit[active[crossed]] = t[crossed] - (1.0 - a) * np.minimum(ds, t[crossed] - t_start[active][crossed])
        prev[active] = f
        active = active[~(crossed | (t >= t_end[active]))]
    return t_hit


def _behind(camera, X, depth):
    """How far camera-space points ``X`` (N x 3) are behind the depth map's surface, ``z - D`` (NaN
    outside the photo or where the depth is unknown), ``D``, and their pixels (col, row; -1 outside)."""
    H, W = depth.shape
    col, row, z = _pixel_of(camera, X)
    inside = (z > 0) & (col >= 0) & (col < W) & (row >= 0) & (row < H)
    D = np.where(inside, depth[np.where(inside, row, 0), np.where(inside, col, 0)], np.nan)
    return z - D, D, np.where(inside, col, -1), np.where(inside, row, -1)


def _may_meet_off_plane(slm: SunlightMap, camera, depth, on_plane, plane: Plane, d_start, pad: int = 3):
    """Sun-view pixels whose ray may meet a surface off the plane below its start (``d_start``, (h w,)
    distance along v): those an off-plane depth pixel above the plane and below the start projects
    to, grown by ``pad`` pixels (a camera pixel covers about two map pixels)."""
    import cv2
    w, h = slm.resolution
    known = np.isfinite(depth) & ~on_plane
    mask = np.zeros((h, w), np.uint8)
    if not known.any():
        return mask > 0
    P = camera.points_from_depth(np.where(known, depth, 1.0))[known]
    P = P[(P - plane.point) @ plane.normal > 0]
    uv = P @ slm.projection_matrix()[:2, :3].T + slm.projection_matrix()[:2, 3]
    c, r = np.floor(uv[:, 0]).astype(np.int64), np.floor(uv[:, 1]).astype(np.int64)
    inside = (c >= 0) & (c < w) & (r >= 0) & (r < h)
    c, r, P = c[inside], r[inside], P[inside]
    below = P @ slm.direction <= d_start.reshape(h, w)[r, c] + 1e-9
    mask[r[below], c[below]] = 1
    return cv2.dilate(mask, np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)) > 0


def trace_to_receivers(slm: SunlightMap, camera, depth_z, plane: Plane, object_corners, normal=None,
                       max_jump: float = 0.05, step: float = 2.0, max_steps: int = 512, plane_cos: float = 0.9,
                       stride: int = 2):
    """Where each sun-view pixel's ray meets a real surface off the plane before the plane.

    The ray of pixel (col, row) leaves the map rectangle along -v. It is followed from below the
    object's top - from where it enters the object's bounding box, or, if it misses the box, from where
    it is below both the plane perpendicular to v through the box's highest corner and the box's top
    height above the plane - down to the proxy plane, in steps of
    ``step`` map pixels, and projected into the camera at each step (a screen-space ray march): its
    hit is the first step where it passes from in front of the depth map's visible surface to behind
    it while that surface is continuous (``0 <= z - D <= max_jump D``; passing behind an occluding
    edge is no hit, the ray goes on in the space the camera does not see). A hit on a pixel that shows
    the plane is no hit (the plane's own value, by the homography, stands): its depth within 5 % of the
    plane's (:func:`receiver_pixels`) and, with ``normal``, its normal within ``acos(plane_cos)`` of
    the plane's (the foot of a wall or a step is within 5 % of the floor's depth, but not its normal).
    Rays are marched for one map pixel in ``stride`` x ``stride`` (the map has about two pixels per
    camera pixel); the others of a block whose marched ray met a surface are marched over three steps
    either side of its crossing, then, where that finds none, over their whole ray, as are those of the
    blocks beside such a block; the others are taken to meet none.

    Real surfaces above the object's top along the ray are skipped on purpose: they shadow the
    object, and the shadow they cast is what the surface below the object shows.

    Parameters
    ----------
    slm : SunlightMap
        Its frame (image size, centre, axes, direction).
    camera : Camera
    depth_z : (H, W) z-depth (0 or non-finite: unknown)
    plane : Plane
    object_corners : (8, 3) the placed object's bounding box (:func:`object_corners`)
    normal : (H, W, 3) camera-space normals, optional
    max_jump, step, plane_cos : float
    max_steps, stride : int

    Returns
    -------
    hit : (h, w) bool
    pixel : (h, w, 2) int (col, row) of the camera pixel hit (-1 where no hit)
    """
    w, h = slm.resolution
    sx, sy = slm.size
    v = slm.direction
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    x = (jj.ravel() + 0.5 - 0.5 * w) * sx / w
    y = -(ii.ravel() + 0.5 - 0.5 * h) * sy / h
    T = slm.center + x[:, None] * slm.axis_x + y[:, None] * slm.axis_y
    n, p0 = np.asarray(plane.normal, np.float64), np.asarray(plane.point, np.float64)
    t_end = ((T - p0) @ n) / float(n @ v)
    corners = np.asarray(object_corners, np.float64).reshape(-1, 3)
    t_top = float(slm.center @ v - (corners @ v).max())       # the plane perpendicular to v through the top
    t_high = t_end - float(((corners - p0) @ n).max()) / float(n @ v)   # as high above the plane as the top
    t_start = _box_entry(T, v, corners)
    t_start = np.where(np.isfinite(t_start), np.maximum(t_start, 0.0), np.maximum(t_top, t_high))
    d = np.asarray(depth_z, np.float64)
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan)
    on_plane = receiver_pixels(camera, np.nan_to_num(d), plane)
    if normal is not None:
        cos = np.asarray(normal, np.float64)[..., :3] @ n
        on_plane &= ~(np.isfinite(cos) & (cos < plane_cos))
    ds = step * min(sx / w, sy / h)
    cand = _may_meet_off_plane(slm, camera, d, on_plane, plane, T @ v - t_start).ravel() & (t_end > t_start)
    coarse = np.zeros((h, w), bool)
    coarse[::stride, ::stride] = True
    t_hit = np.full(len(T), np.nan)
    idx = np.nonzero(cand & coarse.ravel())[0]
    t_hit[idx] = _march(camera, d, T[idx], v, t_start[idx], t_end[idx], ds, max_jump, max_steps)
    # the others start from the crossing of the marched pixel of their stride x stride block: a march over
    # a few steps around it, then over their whole ray where that finds none
    jj, ii = np.meshgrid(np.arange(w) // stride * stride, np.arange(h) // stride * stride)
    t_parent = t_hit[(ii * w + jj).ravel()]
    idx = np.nonzero(cand & ~coarse.ravel() & np.isfinite(t_parent))[0]
    lo = np.maximum(t_parent[idx] - 3 * ds, t_start[idx])
    t_hit[idx] = _march(camera, d, T[idx], v, lo, np.minimum(t_parent[idx] + 3 * ds, t_end[idx]), ds, max_jump, 8)
    # those that found none, and those of the blocks beside a block whose marched ray met a surface
    import cv2
    met = np.isfinite(t_hit.reshape(h, w)[::stride, ::stride]).astype(np.uint8)
    near = cv2.dilate(met, np.ones((3, 3), np.uint8)) > 0
    near = np.repeat(np.repeat(near, stride, axis=0), stride, axis=1)[:h, :w].ravel()
    again = np.zeros(len(T), bool)
    again[idx[~np.isfinite(t_hit[idx])]] = True
    again |= cand & ~coarse.ravel() & near & ~np.isfinite(t_parent)
    idx = np.nonzero(again)[0]
    t_hit[idx] = _march(camera, d, T[idx], v, t_start[idx], t_end[idx], ds, max_jump, max_steps)
    idx = np.nonzero(np.isfinite(t_hit))[0]
    _, _, ci, ri = _behind(camera, T[idx] - t_hit[idx][:, None] * v, d)
    keep = (ci >= 0) & ~on_plane[np.maximum(ri, 0), np.maximum(ci, 0)]
    hit = np.zeros(len(T), bool)
    pixel = np.full((len(T), 2), -1, np.int64)
    hit[idx[keep]] = True
    pixel[idx[keep]] = np.stack([ci[keep], ri[keep]], axis=1)
    return hit.reshape(h, w), pixel.reshape(h, w, 2)


def build_sunlight_map(camera, plane: Plane, sun_dir, object_corners, shading_direct,
                       depth=None) -> SunlightMap:
    """The sunlight map X = {L_sun, v, t} of §3.2: Eq. 3 on the direct
    shading, the frame over the object and its shadow, and the camera ->
    sun view warp.

    Parameters
    ----------
    camera : Camera
    plane : Plane
        The proxy plane.
    sun_dir : (3,) unit vector towards the sun.
    object_corners : (8, 3) world points of the placed object's bounding box.
    shading_direct : (H, W, 3) array
        ``S_direct`` (Eq. 1): ``shading_sun.exr``, or :func:`direct_shading`.
    depth : (H, W) array, optional
        With it, only pixels that show the plane are read (the rest is
        filled from the nearest known pixel).

    Returns
    -------
    SunlightMap

    Raises
    ------
    ParameterError
        When the sun is below the plane (:func:`camera_view_sunlight`), or as :func:`warp_to_sun_view`.

    References
    ----------
    Projective-shading paper, §3.2.1-3.2.2, Eqs. 1-3; Hartley & Zisserman,
    Multiple View Geometry, §13.1 (the plane-induced homography).
    """
    L_cam = camera_view_sunlight(shading_direct, plane.normal, sun_dir)
    known = None if depth is None else plane_receiver_mask(depth, plane_depth_map(camera, plane)) > 0
    frame = sunlight_map_frame(plane, sun_dir, object_corners, camera)
    return warp_to_sun_view(L_cam, camera, plane, sun_dir, frame, known_cam=known)


def build_sunlight_map_at_receivers(camera, plane: Plane, sun_dir, object_corners, shading_direct, depth,
                                    normal, min_cos: float = 0.1):
    """:func:`build_sunlight_map` with each sun ray's light read where it meets the real scene below
    the object, not where it meets the plane (the projective paper's non-planar receivers, §4 Fig. 15b).

    The paper warps the camera-view map through the plane's homography (§3.2.2), so a ray that
    passes the object and then meets a block, a step or a wall before the floor takes the texel of
    the floor point behind it - which the photo shows in the block's shadow, or not at all (the fill
    then guesses). The light the object receives along that ray is what the real surface it meets
    first below the object receives: that surface is lit by exactly the rays that passed the object
    (nothing lies between them). So each ray is traced through the depth map
    (:func:`trace_to_receivers`) and, where it meets a surface off the plane, the texel is Eq. 3 at
    that surface with its own normal (:func:`receiver_sunlight`: ``S_direct_x / (N_x . v)``, the
    generalisation of Eq. 3's ``N_o`` to a surface that is not the plane); surfaces too grazing to the
    sun (``N_x . v < min_cos``) leave the texel unknown, filled as the plane's unknown texels are.
    Texels whose ray meets no surface off the plane are the paper's, bit for bit.

    Parameters
    ----------
    As :func:`build_sunlight_map`, and
    normal : (H, W, 3) camera-space unit normals of the depth map's surfaces
    min_cos : float

    Returns
    -------
    (SunlightMap, hit) : the map and the (h, w) bool sun-view pixels read off the plane.
    """
    L_cam = camera_view_sunlight(shading_direct, plane.normal, sun_dir)
    known = plane_receiver_mask(depth, plane_depth_map(camera, plane)) > 0
    frame = sunlight_map_frame(plane, sun_dir, object_corners, camera)
    slm = warp_to_sun_view(L_cam, camera, plane, sun_dir, frame, known_cam=known, fill=False)
    hit, pixel = trace_to_receivers(slm, camera, depth, plane, object_corners, normal=normal)
    if hit.any():
        L_own = receiver_sunlight(shading_direct, normal, slm.direction, min_cos)
        slm.image[hit] = L_own[pixel[hit][:, 1], pixel[hit][:, 0]]
    good = np.all(np.isfinite(slm.image), axis=2)
    return fill_sun_view(slm, plane, good), hit
