"""Coarse room layout from one calibrated photo: a Manhattan box (floor,
ceiling and four walls aligned with the vanishing directions) whose faces
give depth and normals for the major surfaces.

Steps:

1. ``layout_edges``  evidence for surface boundaries: the segments that point
                     at one of the three vanishing points, drawn into a map
                     and blurred (Gaussian, 1 px at the working size);
2. ``box_labels``    which face of a box every pixel ray meets first;
3. ``fit_box``       coordinate ascent over the five unknown distances
                     (four walls, ceiling; the floor is ``camera_height``
                     below) on log-spaced grids, maximising the boundary
                     score ``sum over label boundaries of (edge - 0.3)``:
                     boundaries on detected lines gain, boundaries through
                     blank image lose, faces out of view cost nothing; and
                     minus the length of lines lying in a face they are
                     normal to (a line towards wall a's vanishing point
                     cannot be on wall a; a vertical one not on the floor:
                     the orientation-map constraint of Lee et al. 2009),
                     which keeps shadow edges and floor patterns that point
                     at a vanishing point from passing for the foot of a wall;
4. ``openings``      windows and other openings: pixels on a wall or the
                     ceiling more than 2x brighter than the 75th percentile
                     of all wall and ceiling pixels (or near saturation) get
                     unknown depth, as SPEC's depth maps mark sky and window
                     glass. Chosen on the benchmark's image-mode sun
                     estimates (experiments/photo_sun_eval.py --openings-ratio):
                     a per-face reference missed windows that fill most of
                     their face, and 2x has the most suns within 10 deg
                     (docs/history.md, "Geometry and image modes:
                     insertion"). Sunlit wall patches are as bright and are
                     taken for openings.

Outdoors, ``ground_layout`` is the outdoor paper's coarse geometry: the
ground plane ``camera_height`` below the camera and vertical planes where
the user drew lines on the ground.

This is the classical box-layout idea (Hedau et al. 2009) with lines only —
no learned surface labels. What it cannot see (furniture, a table top) stays
on the box faces; ``--plane-normal`` overrides the normal at the clicked
pixel. Measured against the benchmark's true depth in docs/benchmarks.md.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sunlit.errors import ParameterError
from sunlit.geometry.camera import Camera
from sunlit.geometry.directions import normalize
from sunlit.geometry.pixels import label_boundaries
from sunlit.geometry.vanishing import Calibration, Segments, score_frame

FACE_NAMES = ("floor", "ceiling", "wall +a", "wall -a", "wall +b", "wall -b")
EDGE_THRESHOLD = 0.3
GRID = np.geomspace(0.4, 40.0, 56)
MIN_WALL = 0.6          # walls at least 0.6 x the camera height away (about 1 m)
ORIENTATION_WEIGHT = 1.0  # score lost per pixel of a line lying in a face it is normal to


@dataclass
class Layout:
    """Box faces as planes ``n . X = d`` (camera space, n pointing out of the box)."""

    camera: Camera
    normals: np.ndarray       # (6, 3) outward normals: floor, ceiling, walls
    distances: np.ndarray     # (6,) distance of each face from the camera
    labels: np.ndarray        # (H, W) face index per pixel, -1 = opening
    depth: np.ndarray         # (H, W) z-depth, 0 at openings
    normal: np.ndarray        # (H, W, 3) camera-facing normals, 0 at openings
    score: float

    def to_json(self) -> dict:
        """JSON-ready summary: each face's name, outward normal and distance, the opening fraction, the score."""
        return {"faces": [{"name": n, "normal_out": self.normals[i].tolist(),
                           "distance": float(self.distances[i])} for i, n in enumerate(FACE_NAMES)],
                "opening_fraction": float(np.mean(self.labels < 0)), "score": self.score}


def face_normals(cal: Calibration) -> np.ndarray:
    """Outward normals of the six faces from the Manhattan frame.

    Parameters
    ----------
    cal : Calibration
        Gives ``up`` and the two other columns ``a``, ``b`` of ``cal.rotation``.

    Returns
    -------
    ndarray, shape (6, 3)
        Unit camera-space normals in ``FACE_NAMES`` order: floor ``-up``, ceiling ``up``, walls ``a``, ``-a``,
        ``b``, ``-b``.
    """
    up = cal.up
    others = [k for k in range(3) if k != cal.up_axis]
    a, b = cal.rotation[:, others[0]], cal.rotation[:, others[1]]
    return np.stack([-up, up, a, -a, b, -b])


def box_labels(rays, normals, distances):
    """Index of the face each ray (..., 3) meets first, and the ray parameter.

    Face ``k`` is the plane ``normals[k] . X = distances[k]`` (the camera at the origin, inside the box); a ray
    meets it at ``t = distances[k] / (normals[k] . ray)`` where ``normals[k] . ray > 1e-9``.

    Parameters
    ----------
    rays : ndarray, shape (..., 3)
        Camera-space directions (unit rays make ``t`` the Euclidean distance).
    normals : ndarray, shape (6, 3)
        Outward face normals (:func:`face_normals`).
    distances : ndarray, shape (6,)
        Positive distances of the faces from the camera, scene units.

    Returns
    -------
    labels : ndarray, shape (...), int
        Face index (``FACE_NAMES`` order); 0 for a ray that meets no face.
    t : ndarray, shape (...)
        Ray parameter of that hit, in units of ``|ray|``; inf for a ray that meets no face.
    """
    den = rays @ normals.T                        # (..., 6)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(den > 1e-9, distances / den, np.inf)
    lab = np.argmin(t, axis=-1)
    return lab, np.take_along_axis(t, lab[..., None], axis=-1)[..., 0]


def layout_edges(segs: Segments, cal: Calibration, size, blur_px: float = 1.0, axis=None):
    """Edge evidence in [0, 1] at the working ``size`` (w, h); ``axis`` is
    each segment's vanishing direction (``score_frame``), computed when None.

    The segments that point at one of the frame's vanishing points (``axis >= 0``) are drawn 1 px wide,
    anti-aliased, between their end points scaled by ``w / cal.camera.width`` and rounded; the map is blurred by a
    Gaussian and divided by its maximum.

    Parameters
    ----------
    segs : Segments
        In the photo's pixel coordinates.
    cal : Calibration
    size : (int, int)
        Working ``(w, h)`` in pixels.
    blur_px : float
        Gaussian sigma in working pixels.
    axis : ndarray, shape (N,), int, optional
        Per segment 0-2 or -1 (none), as :func:`score_frame` returns.

    Returns
    -------
    (h, w) float32 in [0, 1]; all 0 without assigned segments.

    References
    ----------
    Hedau, Hoiem and Forsyth, "Recovering the spatial layout of cluttered rooms", ICCV 2009 (line evidence for the
    boundaries of the box faces).
    """
    w, h = size
    s = w / cal.camera.width
    if axis is None:
        _, axis = score_frame(segs, cal.camera.K, cal.rotation)
    img = np.zeros((h, w), np.float32)
    for p0, p1, ax in zip(segs.p0 * s, segs.p1 * s, axis):
        if ax >= 0:
            cv2.line(img, (int(round(p0[0])), int(round(p0[1]))), (int(round(p1[0])), int(round(p1[1]))),
                     1.0, 1, cv2.LINE_AA)
    img = cv2.GaussianBlur(img, (0, 0), blur_px)
    return np.clip(img / max(float(img.max()), 1e-6), 0, 1)


def boundary_score(lab, edges, threshold=EDGE_THRESHOLD) -> float:
    """Boundary score of a labelling: the sum over label boundaries of ``edges - threshold``.

    Parameters
    ----------
    lab : ndarray, shape (H, W), int
        Face labels (:func:`box_labels`); boundaries as :func:`~sunlit.geometry.pixels.label_boundaries`
        (``side="second"``).
    edges : ndarray, shape (H, W)
        Edge evidence in [0, 1] (:func:`layout_edges`).
    threshold : float
        Boundary pixels with less evidence lose, those with more gain (default ``EDGE_THRESHOLD`` = 0.3).

    Returns
    -------
    float
    """
    b = label_boundaries(lab)
    return float(np.sum(edges[b] - threshold))


FACE_AXIS = np.array([0, 0, 1, 1, 2, 2])    # the axis of each face's normal: up, a, b


def _segment_orientations(segs, cal, axis, scale, size):
    """Midpoint pixels (working size), face axis (0 up, 1 a, 2 b; -1 none)
    and working-size length of every segment, from its vanishing direction."""
    others = [k for k in range(3) if k != cal.up_axis]
    remap = {cal.up_axis: 0, others[0]: 1, others[1]: 2}
    face_axis = np.array([remap.get(int(a), -1) for a in axis])
    px = np.clip(np.round(segs.mid * scale - 0.5).astype(int), 0, [size[0] - 1, size[1] - 1]) \
        if len(segs) else np.zeros((0, 2), int)
    return px, face_axis, segs.length * scale


def fit_box(cal: Calibration, segs: Segments, camera_height: float = 1.6, work_width: int = 160,
            rounds: int = 3, floor_at=None):
    """Distances of the five unknown faces maximising the boundary score.

    Walls start out of view (40 m) and stay at least ``MIN_WALL`` x the camera
    height away; with ``floor_at`` (col, row in the photo's pixels: where the
    user stands the object) no box may hide the floor there.

    Coordinate ascent at ``work_width`` pixels across: each round tries every value of the log-spaced ``GRID``
    (0.4 to 40, 56 values) for the ceiling (at least 0.3 x the camera height away) and each wall in turn, keeping a
    change that raises the score by more than 1e-6; it stops after ``rounds`` rounds or a round without change.
    The score is :func:`boundary_score` minus ``ORIENTATION_WEIGHT`` x the working-size length of the segments
    whose midpoint lies in a face their vanishing direction is normal to.

    Parameters
    ----------
    cal : Calibration
    segs : Segments
        In the photo's pixel coordinates.
    camera_height : float
        Height of the camera above the floor, scene units (metres): the floor's distance and the scale.
    work_width : int
        Width in pixels of the working image the score is computed on.
    rounds : int
        Most rounds of coordinate ascent.
    floor_at : (col, row), optional
        Photo pixel that must stay on the floor.

    Returns
    -------
    normals : ndarray, shape (6, 3)
        :func:`face_normals`.
    distances : ndarray, shape (6,)
        Face distances in scene units, floor first (``camera_height``).
    score : float
        The best score; ``-inf`` when no box tried keeps the floor at ``floor_at``.

    References
    ----------
    Hedau, Hoiem and Forsyth, "Recovering the spatial layout of cluttered rooms", ICCV 2009 (a box layout scored
    against image evidence); Lee, Hebert and Kanade, "Geometric reasoning for single image structure recovery",
    CVPR 2009 (the orientation-map constraint).
    """
    cam = cal.camera.scaled(work_width / cal.camera.width)
    rays = cam.pixel_rays()
    _, axis = score_frame(segs, cal.camera.K, cal.rotation)
    edges = layout_edges(segs, cal, (cam.width, cam.height), axis=axis)
    normals = face_normals(cal)
    seg_px, seg_face_axis, seg_len = _segment_orientations(segs, cal, axis, work_width / cal.camera.width,
                                                           (cam.width, cam.height))
    d = np.array([camera_height, 40.0, 40.0, 40.0, 40.0, 40.0])
    wall = GRID[MIN_WALL * camera_height <= GRID]
    grids = [None, GRID[0.3 * camera_height <= GRID], wall, wall, wall, wall]
    keep = None
    if floor_at is not None:
        s = work_width / cal.camera.width
        keep = (min(int(floor_at[1] * s), cam.height - 1), min(int(floor_at[0] * s), cam.width - 1))

    def score(lab):
        if keep is not None and lab[keep] != 0:
            return -np.inf
        # a line along a face's normal cannot lie in that face (orientation map)
        wrong = FACE_AXIS[lab[seg_px[:, 1], seg_px[:, 0]]] == seg_face_axis
        return boundary_score(lab, edges) - ORIENTATION_WEIGHT * float(seg_len[wrong].sum())

    # box_labels for one face moved: the rays' hit parameters of the other five faces do not change, so
    # each trial divides one column and compares it with their minimum (the same numbers and the same
    # first-index tie-break as box_labels' argmin over all six)
    den = rays @ normals.T

    def face_t(k, dist):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(den[..., k] > 1e-9, dist / den[..., k], np.inf)
    T = np.stack([face_t(k, d[k]) for k in range(6)], axis=-1)
    best = score(np.argmin(T, axis=-1))
    for _ in range(rounds):
        changed = False
        for k in range(1, 6):
            others = [j for j in range(6) if j != k]
            m = T[..., others].min(axis=-1)
            a = np.asarray(others)[np.argmin(T[..., others], axis=-1)]
            for val in grids[k]:
                tk = face_t(k, val)
                lab = np.where((tk < m) | ((tk == m) & (k < a)), k, a)
                sc = score(lab)
                if sc > best + 1e-6:
                    best, changed = sc, True
                    d = d.copy()
                    d[k] = val
                    T[..., k] = tk
        if not changed:
            break
    return normals, d, best


def openings(image, labels, ratio: float = 2.0, saturated: float = 0.95):
    """Pixels of walls/ceiling much brighter than the walls as a whole: more
    than ``ratio`` x the 75th percentile of all wall and ceiling pixels, or
    near saturation - windows, sky. (The reference is over every wall, not
    per face: a window can fill most of the face it is in.)

    Parameters
    ----------
    image : array_like, shape (H, W, C)
        Linear RGB; the luminance is the channel mean.
    labels : ndarray, shape (H, W), int
        Face labels (0 floor, 1 ceiling, 2-5 walls).
    ratio : float
        Brightness ratio to the 75th percentile of the wall and ceiling luminance.
    saturated : float
        Luminance at or above which a wall or ceiling pixel is an opening.

    Returns
    -------
    (H, W) bool
        After a 3x3 morphological opening; all False with fewer than 20 wall and ceiling pixels.
    """
    lum = np.asarray(image, np.float32).mean(axis=2)
    walls = labels >= 1
    if walls.sum() < 20:
        return np.zeros(labels.shape, bool)
    ref = np.percentile(lum[walls], 75)
    out = walls & ((lum > ratio * ref) | (lum >= saturated))
    out = cv2.morphologyEx(out.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0
    return out


def estimate_layout(cal: Calibration, image, segs: Segments | None = None,
                    camera_height: float = 1.6, floor_at=None) -> Layout:
    """The box layout, depth and normals at the photo's size.

    Parameters
    ----------
    cal : Calibration
        Of this photo (:func:`~sunlit.geometry.vanishing.calibrate`).
    image : array_like, shape (H, W, 3)
        Linear RGB, at the size of ``cal.camera``.
    segs : Segments, optional
        The photo's line segments; detected with :func:`~sunlit.geometry.vanishing.detect_segments` when None.
    camera_height : float
        Height of the camera above the floor, scene units (metres).
    floor_at : (col, row), optional
        Photo pixel that must stay on the floor (:func:`fit_box`).

    Returns
    -------
    Layout
        ``depth`` (H, W) float32 z-depth and ``normal`` (H, W, 3) float32 camera-facing (inward) normals, both 0
        where ``labels`` is -1 (:func:`openings`, or no face hit).

    References
    ----------
    Hedau et al. 2009 and Lee et al. 2009, as in :func:`fit_box`.
    """
    from sunlit.geometry.vanishing import detect_segments
    segs = detect_segments(image) if segs is None else segs
    normals, dist, score = fit_box(cal, segs, camera_height, floor_at=floor_at)
    cam = cal.camera
    rays = cam.pixel_rays()
    lab, t = box_labels(rays, normals, dist)
    pts = rays * t[..., None]
    depth = pts[..., 2].astype(np.float32)
    normal = (-normals[lab]).astype(np.float32)
    hole = openings(image, lab) | ~np.isfinite(depth) | (depth <= 0)
    lab = np.where(hole, -1, lab)
    depth[hole] = 0.0
    normal[hole] = 0.0
    return Layout(camera=cam, normals=normals, distances=dist, labels=lab, depth=depth,
                  normal=normal, score=score)





@dataclass
class GroundLayout:
    """Depth, normals and labels of the ground plane and vertical planes
    (0 ground, 1.. the walls, -1 unknown: sky, trees)."""

    depth: np.ndarray
    normal: np.ndarray
    labels: np.ndarray


def ground_layout(camera: Camera, up, camera_height: float, wall_lines=None) -> GroundLayout:
    """Outdoor coarse geometry: the ground plane ``camera_height`` below the
    camera (normal ``up``), and optionally vertical planes standing on it
    where the user drew lines on the ground.

    Parameters
    ----------
    camera : Camera
    up : (3,) unit ground normal in camera space (the calibrated up)
    camera_height : float
        The camera's height above the ground: the scene's metric scale.
    wall_lines : sequence of (2, 2) arrays, optional
        Pixel endpoints (continuous coordinates) of lines on the ground
        where walls, fences or facades meet it. A wall covers the pixels
        whose ray meets it above the ground between its two endpoints,
        nearer than the ground (its height is unbounded).

    Returns
    -------
    GroundLayout; depth 0 where no plane is seen (above the horizon).

    Raises
    ------
    ParameterError
        A wall line's endpoint above the horizon, or its two endpoints the
        same ground point.

    References
    ----------
    Outdoor legacy-photo paper, §2.2 ("we set the ground plane as z = 0";
    vertical planes as the coarse geometry).
    """
    up = np.asarray(up, np.float64)
    rays = camera.pixel_rays()
    down = -(rays @ up)
    hit = down > 1e-3
    t = np.where(hit, camera_height / np.where(hit, down, 1.0), np.inf)
    labels = np.where(hit, 0, -1).astype(np.int32)
    normal = np.where(hit[..., None], up, 0.0)
    for i, line in enumerate(wall_lines or []):
        ends = np.asarray(line, np.float64).reshape(2, 2)
        r = camera.rays(ends)
        dn = -(r @ up)
        if np.any(dn <= 1e-3):
            raise ParameterError(f"--wall-lines line {i + 1}: an endpoint is above the horizon; draw each "
                                 "line on the ground, where the wall stands on it")
        A, B = (r * (camera_height / dn)[:, None])
        n = np.cross(B - A, up)
        if np.linalg.norm(n) < 1e-9:
            raise ParameterError(f"--wall-lines line {i + 1}: its two endpoints are the same ground point")
        n /= np.linalg.norm(n)
        if n @ A > 0:
            n = -n                                    # SPEC: facing the camera
        denom = rays @ n
        tw = np.where(np.abs(denom) > 1e-9, (n @ A) / np.where(np.abs(denom) > 1e-9, denom, 1.0), np.inf)
        X = rays * tw[..., None]
        along = ((X - A) @ (B - A)) / float((B - A) @ (B - A))
        on = (tw > 0) & (tw < t) & (along >= 0) & (along <= 1) & ((X - A) @ up >= 0)
        t = np.where(on, tw, t)
        labels[on] = i + 1
        normal[on] = n
    known = np.isfinite(t)
    depth = np.where(known, t * rays[..., 2], 0.0).astype(np.float32)
    return GroundLayout(depth, normal.astype(np.float32), labels)


@dataclass
class RoomBox:
    """A Manhattan box in camera space: ``axes`` (3 x 3) has the room's up
    axis and its two wall directions as columns; the box spans ``lo`` to
    ``hi`` in those coordinates (``X @ axes``), the camera (the origin)
    inside it."""

    axes: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def corners(self) -> np.ndarray:
        """The 8 camera-space corners; index bit k set = ``hi`` along axis k."""
        c = np.array([[(self.hi if i >> k & 1 else self.lo)[k] for k in range(3)] for i in range(8)])
        return c @ self.axes.T

    def to_json(self) -> dict:
        """JSON-ready: the axes (columns up, a, b) and the extents along them."""
        return {"axes": self.axes.T.tolist(), "lo": self.lo.tolist(), "hi": self.hi.tolist()}


def room_box(camera: Camera, depth_z, normal_map, up, floor_point, min_points: int = 500,
             wall_cos: float = 0.25, percentile: float = 99.0, push: float = 0.02) -> RoomBox | None:
    """The room as a box fitted to a depth and normal map (the near field's
    extension beyond the view).

    The up axis is ``up`` (the floor's normal, towards the camera side); the
    wall directions are the circular mean of the horizontal normals' angles
    modulo 90 degrees (the Manhattan assumption), or the camera's viewing
    direction flattened when no wall is seen. Along each axis the box spans
    the ``percentile`` of the points' coordinates (robust to stray depth),
    its floor through ``floor_point``, widened to hold the camera with a
    margin of a tenth of the room's largest span, and pushed out by ``push``
    of each span so that a mesh of the visible walls lies just inside it.

    Parameters
    ----------
    camera : Camera
    depth_z : (H, W) z-depth (0 / non-finite unknown)
    normal_map : (H, W, 3) camera-space normals
    up : (3,) floor normal
    floor_point : (3,) a point on the floor (the proxy plane's point)

    Returns
    -------
    RoomBox, or None with fewer than ``min_points`` known pixels.
    """
    d = np.asarray(depth_z, np.float64)
    n = np.asarray(normal_map, np.float64)[..., :3]
    known = np.isfinite(d) & (d > 0) & np.all(np.isfinite(n), axis=-1)
    if known.sum() < min_points:
        return None
    P = camera.points_from_depth(np.where(known, d, 1.0))[known]
    N = n[known]
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    t1 = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 0.0, 1.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(up, t1)
    walls = np.abs(N @ up) < wall_cos
    if walls.sum() >= min_points // 5:
        theta = np.arctan2(N[walls] @ t2, N[walls] @ t1)
        phi = np.angle(np.exp(4j * theta).sum()) / 4.0
        a = np.cos(phi) * t1 + np.sin(phi) * t2
    else:
        z = np.array([0.0, 0.0, 1.0]) - up[2] * up
        a = z / np.linalg.norm(z) if np.linalg.norm(z) > 1e-6 else t1
    axes = np.stack([up, a, np.cross(up, a)], axis=1)
    Q = P @ axes
    lo, hi = np.percentile(Q, 100 - percentile, axis=0), np.percentile(Q, percentile, axis=0)
    lo[0] = float(np.asarray(floor_point, np.float64) @ up)
    margin = 0.1 * float(np.max(hi - lo))
    lo, hi = np.minimum(lo, -margin), np.maximum(hi, margin)
    span = hi - lo
    return RoomBox(axes=axes, lo=np.array([lo[0], *(lo[1:] - push * span[1:])]), hi=hi + push * span)


def seen_room(room: RoomBox, points, valid, tol: float = 0.05, min_points: int = 20,
              far: float = 50.0) -> RoomBox:
    """``room`` with each wall or ceiling that no surface of the view
    supports moved ``far`` (scene units) from the camera along its axis; the
    floor stays.

    A box side fitted to the points' extent is a wall only where surfaces
    facing along its axis (normals from the ``points`` grid, H x W x 3 camera
    space, where ``valid``: the view off the floor) lie on it, within ``tol``
    of the box's span; elsewhere the extent is the photo's frame (the floor's
    last visible row, the end of a side wall, the camera's margin). Emitting
    the envmap there with a near wall's parallax bends the directions the
    object sees by up to offset / distance (a side 0.3 m from an object 0.15 m
    across: ~27 deg); moved far, the box shows the envmap along the ray,
    which is what the envmap seen from the object's place holds."""
    P = np.asarray(points, np.float64)
    du, dv = np.gradient(P, axis=1), np.gradient(P, axis=0)
    n = np.cross(du, dv)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    ok = np.asarray(valid, bool) & np.all(np.isfinite(n), axis=-1)
    Q, N = P[ok] @ room.axes, n[ok] @ room.axes
    lo, hi = room.lo.astype(np.float64).copy(), room.hi.astype(np.float64).copy()
    span = hi - lo
    for k in range(3):
        facing = np.abs(N[:, k]) > 0.9
        for side, ext in ((0, lo), (1, hi)):
            if k == 0 and side == 0:
                continue                        # the floor: the proxy plane
            on = facing & (np.abs(Q[:, k] - ext[k]) < tol * span[k])
            if on.sum() < min_points:
                ext[k] = far if side else -far
    return RoomBox(axes=room.axes, lo=lo, hi=hi)


def wall_normals(normal, valid, plane_normal, k: int = 4, min_frac: float = 0.02) -> list:
    """Normals of the large surfaces perpendicular to the receiving plane (walls).

    Parameters
    ----------
    normal : (H, W, 3) array
        Unit normals, camera space.
    valid : (H, W) bool array
        Pixels with known geometry.
    plane_normal : (3,) array
        The receiving plane's normal.
    k : int
        Clusters of k-means over the normals with ``|n . N_o| < 0.2``.
    min_frac : float
        Least size of a wall, as a fraction of the valid pixels.

    Returns
    -------
    list of (3,) float64 unit vectors
        The cluster centres holding at least ``min_frac`` of the valid pixels; empty when fewer than
        ``max(50, min_frac x valid pixels)`` normals are near-perpendicular to the plane.
    """
    n_o = normalize(plane_normal)
    N = normal[valid].astype(np.float32)
    N = N[np.abs(N @ n_o) < 0.2]
    if len(N) < max(50, int(min_frac * valid.sum())):
        return []
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-3)
    sub = N[:: max(1, len(N) // 20000)]
    k = min(k, len(sub))
    cv2.setRNGSeed(0)      # k-means++ draws from OpenCV's global RNG: seeded, the estimate is the same every call
    labels, centers = cv2.kmeans(sub, k, None, crit, 2, cv2.KMEANS_PP_CENTERS)[1:]
    counts = np.bincount(labels.ravel(), minlength=k) * (len(N) / len(sub))
    return [normalize(c) for c, n in zip(centers, counts) if n >= min_frac * valid.sum()]


__all__ = ["FACE_NAMES", "GroundLayout", "Layout", "RoomBox", "boundary_score", "box_labels", "estimate_layout",
           "face_normals", "fit_box", "ground_layout", "layout_edges", "openings", "room_box",
           "wall_normals"]
