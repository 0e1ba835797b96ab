"""Camera calibration from vanishing points (the outdoor paper's calibration
step, made automatic), as named steps:

1. ``detect_segments``   OpenCV's LSD on the photo (at most 1024 px wide)
2. ``vp_candidates``     sequential RANSAC over segment pairs: the vanishing
                         point each pair's lines meet in, kept when the
                         length of the segments pointing at it is largest
3. ``manhattan_hypotheses`` every pair of finite candidates orthogonal under a
                         centred pinhole gives ``f^2 = -(v1-c).(v2-c)`` and a
                         rotation; with a known focal length any pair gives one
4. ``score_frame``       summed length of segments within 2 deg of one of the
                         frame's three vanishing points
5. ``refine_frame``      robust least squares (soft-L1) over rotation and log f
                         on the assigned segments
6. ``calibrate``         all of it; "up" (pointing to the top of the image),
                         the floor normal, is the frame's axis whose roll and
                         pitch the prior likes best (``upright_prior``: the
                         pitch about 15 deg down, sigma 25 deg; the roll's
                         below), kept through the refinement; the horizon is
                         ``K^-T up``.

Choices the papers leave open: the principal point is the image centre and
pixels are square (both true of phone and DSLR JPEGs after the usual
processing); segments shorter than 4% of the image diagonal are ignored;
the inlier angle is 2 deg; a segment that ends within a quarter of its
length of a candidate point does not vote for it (where a room's corner
edges meet, three directions cross in one image point that is no vanishing
point); 4 segments are enough to try (a plain room shows few); when the lines fit a wide range of focal lengths
equally (within 2% of the best score over more than 15 deg of field of
view: two vanishing directions, one nearly at infinity, no verticals) the
one nearest the camera prior's median is taken and said; the lines' focal
length is kept otherwise (combining it with the prior as a MAP estimate
measured better on the development rooms but worse on the wide test profile
and the real photos: docs/benchmarks.md), with the spread
:mod:`sunlit.geometry.focal_prior` computes, recorded as ``focal_evidence``
"strong" or "weak"; frames
whose up direction is rolled more than 25 deg from the image's vertical are
dropped when any other frame fits and the others' scores are weighted by a
Gaussian prior on roll (sigma 20 deg): photos are taken roughly upright, and
two vanishing points of which one is far away leave the roll loose. Metric scale comes from the camera height above
the floor (default 1.6 m, eye level). Measured on the benchmark's rooms in
docs/benchmarks.md (focal length error, floor normal error).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from sunlit.errors import ParameterError
from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.geometry.focal_prior import (
    STRONG_SIGMA_LOG,
    FocalEstimate,
    bootstrap_focal,
    focal_evidence,
    focal_prior,
    given_focal,
    lines_focal_sigma,
)
from sunlit.geometry.plane import Plane

INLIER_DEG = 2.0
REACH_FRACTION = 0.25     # a segment ending this close (x its length) to a candidate point does not vote for it
MAX_ROLL_DEG = 25.0       # photos are taken roughly upright
ROLL_SIGMA_DEG = 20.0     # and a frame's score is weighted by exp(-roll^2 / 2 sigma^2)
PITCH_CENTRE_DEG = -15.0  # which axis is up: photos of a floor or a table look down more often than up
PITCH_SIGMA_DEG = 25.0


@dataclass
class Segments:
    """Line segments in pixel coordinates: ends ``p0``, ``p1`` (N, 2)."""

    p0: np.ndarray
    p1: np.ndarray

    @property
    def mid(self):
        """(N, 2) midpoints."""
        return 0.5 * (self.p0 + self.p1)

    @property
    def length(self):
        """(N,) lengths in pixels."""
        return np.linalg.norm(self.p1 - self.p0, axis=1)

    @property
    def direction(self):
        """(N, 2) unit directions from ``p0`` to ``p1``."""
        d = self.p1 - self.p0
        return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)

    @property
    def lines(self):
        """Homogeneous lines through each segment, unit normal part."""
        a = np.c_[self.p0, np.ones(len(self.p0))]
        b = np.c_[self.p1, np.ones(len(self.p1))]
        ln = np.cross(a, b)
        return ln / np.maximum(np.linalg.norm(ln[:, :2], axis=1, keepdims=True), 1e-12)

    def __len__(self):
        """Number of segments."""
        return len(self.p0)

    def subset(self, keep):
        """The segments selected by ``keep``.

        Parameters
        ----------
        keep : array_like
            Boolean mask of shape (N,), or integer indices.

        Returns
        -------
        Segments
        """
        return Segments(self.p0[keep], self.p1[keep])


def detect_segments(image, min_length_rel: float = 0.04, max_width: int = 1024) -> Segments:
    """LSD segments of a linear RGB photo: sRGB-encoded grey, local contrast
    equalised (CLAHE, so edges in dark shadow count) and blurred by 1 px (so
    fine texture such as wood grain does not break into short segments).

    Parameters
    ----------
    image : array_like, shape (H, W, 3) or (H, W)
        Linear RGB, clipped to [0, 1]; a single-channel image is used as sRGB-encoded grey, clipped to
        [0, 1] (not encoded).
    min_length_rel : float
        Drop segments shorter than this fraction of the image diagonal (full size).
    max_width : int
        LSD runs on the grey image shrunk (area interpolation) to at most this width; the blur's sigma is
        ``max(1, width / 512)`` px at that size.

    Returns
    -------
    Segments
        End points in the photo's pixels: OpenCV's coordinates at the working size divided by the scale ``s``.
        They are ``0.625 / s`` px above and left of SPEC continuous coordinates (measured on a band of known
        centre: OpenCV's pixel centres are at integers, 0.5, and LSD_REFINE_STD works on the image scaled by 0.8
        and maps back by x / 0.8, 0.5 / 0.8 = 0.625); left uncorrected until the photo-only benchmarks that
        depend on it are rerun (docs/status.md). Empty when LSD finds nothing.

    References
    ----------
    R. Grompone von Gioi, J. Jakubowicz, J.-M. Morel and G. Randall, "LSD: a fast line segment detector with a
    false detection control", IEEE TPAMI 32(4), 2010. K. Zuiderveld, "Contrast limited adaptive histogram
    equalization", Graphics Gems IV, 1994 (CLAHE).
    """
    from sunlit.colour import linear_to_srgb
    img = np.asarray(image, np.float32)
    grey = linear_to_srgb(np.clip(img, 0, 1)).mean(axis=2) if img.ndim == 3 else np.clip(img, 0, 1)
    h, w = grey.shape
    s = min(1.0, max_width / w)
    if s < 1.0:
        grey = cv2.resize(grey, (int(round(w * s)), int(round(h * s))), interpolation=cv2.INTER_AREA)
    g8 = cv2.createCLAHE(clipLimit=3.0, tileGridSize=(8, 8)).apply((grey * 255).astype(np.uint8))
    g8 = cv2.GaussianBlur(g8, (0, 0), 1.0 * max(1.0, grey.shape[1] / 512))
    lsd = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD)
    found = lsd.detect(g8)[0]
    if found is None:
        return Segments(np.zeros((0, 2)), np.zeros((0, 2)))
    seg = found.reshape(-1, 4).astype(np.float64) / s
    segs = Segments(seg[:, :2], seg[:, 2:])
    return segs.subset(segs.length >= min_length_rel * np.hypot(w, h))


def vp_residual_deg(segs: Segments, vp) -> np.ndarray:
    """Angle (deg, 0-90) between each segment and the line from its midpoint
    to the homogeneous vanishing point ``vp`` (finite or at infinity).

    Parameters
    ----------
    segs : Segments
    vp : array_like, shape (3,)
        Homogeneous pixel coordinates ``(x, y, w)``, ``w = 0`` at infinity; scale and sign do not matter.

    Returns
    -------
    ndarray, shape (N,), float64
        Degrees in [0, 90].
    """
    vp = np.asarray(vp, np.float64)
    to_vp = vp[:2][None] - segs.mid * vp[2]
    n = np.linalg.norm(to_vp, axis=1)
    cos = np.abs(np.sum(to_vp * segs.direction, axis=1)) / np.maximum(n, 1e-12)
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def _vp_residuals_deg(segs: Segments, vps) -> np.ndarray:
    """:func:`vp_residual_deg` for many vanishing points (C, 3) at once: (C, N), the same numbers."""
    vps = np.asarray(vps, np.float64)
    to_vp = vps[:, None, :2] - segs.mid[None] * vps[:, None, 2:3]
    n = np.linalg.norm(to_vp, axis=2)
    cos = np.abs(np.sum(to_vp * segs.direction[None], axis=2)) / np.maximum(n, 1e-12)
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def _reach(segs: Segments, vps, frac: float = REACH_FRACTION) -> np.ndarray:
    """(C, N): whether segment n ends within ``frac`` of its length of finite vanishing point c (a junction
    where edges of several directions meet, not a point they converge to)."""
    vps = np.asarray(vps, np.float64)
    fin = np.abs(vps[:, 2]) > 1e-9
    pts = vps[:, :2] / np.where(fin, vps[:, 2], 1.0)[:, None]
    d = np.minimum(np.linalg.norm(pts[:, None] - segs.p0[None], axis=2),
                   np.linalg.norm(pts[:, None] - segs.p1[None], axis=2))
    return fin[:, None] & (d < frac * segs.length[None])


def _normalise(vp):
    return vp / np.linalg.norm(vp)


def vp_candidates(segs: Segments, n_vps: int = 4, iters: int = 400, inlier_deg: float = INLIER_DEG,
                  seed: int = 0) -> list:
    """Up to ``n_vps`` vanishing points by sequential RANSAC, each with the
    summed length of its inlier segments (strongest first).

    Each round samples ``iters`` pairs of the segments not yet taken (weighted by length), scores the point their
    lines meet in by the summed length of the segments within ``inlier_deg`` of it, refits the best by least
    squares on its inliers (smallest singular vector of their length-weighted lines) and takes the refit point's
    inliers out. It stops early when fewer than 3 segments are left or the best point has fewer than 3 inliers.

    Parameters
    ----------
    segs : Segments
    n_vps : int
        Most vanishing points.
    iters : int
        RANSAC samples per vanishing point.
    inlier_deg : float
        Inlier threshold on :func:`vp_residual_deg`, degrees.
    seed : int
        Seed of the sampler (same seed, same result).

    Returns
    -------
    list of (ndarray (3,), float)
        Unit homogeneous vanishing point and its support: summed inlier length in pixels (before the refit).

    References
    ----------
    M. A. Fischler and R. C. Bolles, "Random sample consensus", Comm. ACM 24(6), 1981.
    """
    rng = np.random.default_rng(seed)
    lines, length = segs.lines, segs.length
    free = np.ones(len(segs), bool)
    out = []
    for _ in range(n_vps):
        idx = np.flatnonzero(free)
        if len(idx) < 3:
            break
        p = length[idx] / length[idx].sum()
        free_segs, free_len = segs.subset(idx), length[idx]
        # the samples first (the sampler's draws do not depend on the scores), then every candidate's
        # residuals at once: the same numbers as one candidate at a time, faster (docs/history.md)
        pairs = np.array([rng.choice(idx, 2, replace=False, p=p) for _ in range(iters)])
        vps = np.cross(lines[pairs[:, 0]], lines[pairs[:, 1]])
        ok = np.linalg.norm(vps, axis=1) >= 1e-12
        vps = vps[ok] / np.linalg.norm(vps[ok], axis=1, keepdims=True)
        inl = (_vp_residuals_deg(free_segs, vps) < inlier_deg) & ~_reach(free_segs, vps)
        best, best_score = None, 0.0
        for vp, m in zip(vps, inl):
            score = free_len[m].sum()
            if score > best_score:
                best, best_score = vp, score
        if best is None:
            break
        inl_all = free & (vp_residual_deg(segs, best) < inlier_deg) & ~_reach(segs, best[None])[0]
        if inl_all.sum() < 3:
            break
        best = _fit_vp(segs.subset(inl_all))
        out.append((best, float(length[inl_all].sum())))
        free &= ~(vp_residual_deg(segs, best) < inlier_deg)
    return out


def _fit_vp(segs: Segments):
    """Least-squares vanishing point of segments (smallest singular vector of
    their length-weighted lines)."""
    A = segs.lines * segs.length[:, None]
    return _normalise(np.linalg.svd(A)[2][-1])


def frame_vps(K, R) -> np.ndarray:
    """Homogeneous vanishing points (3, 3) of the frame's axes (columns of R).

    Parameters
    ----------
    K : array_like, shape (3, 3)
    R : array_like, shape (3, 3)
        Columns: the frame's axes in camera space.

    Returns
    -------
    ndarray, shape (3, 3)
        Row ``k`` is ``K @ R[:, k]`` scaled to unit norm, the vanishing point of axis ``k``.

    References
    ----------
    Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §8.6 (``v = K d``).
    """
    vps = (K @ R).T
    return vps / np.linalg.norm(vps, axis=1, keepdims=True)


def _rotation_from_dirs(d1, d2):
    d1, d2 = d1 / np.linalg.norm(d1), d2 / np.linalg.norm(d2)
    # symmetric orthogonalisation of two nearly orthogonal directions
    b = d1 + d2
    b /= np.linalg.norm(b)
    c = d1 - d2
    c /= np.linalg.norm(c)
    e1, e2 = (b + c) / np.sqrt(2), (b - c) / np.sqrt(2)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=1)


def _K(f, c):
    return np.array([[f, 0, c[0]], [0, f, c[1]], [0, 0, 1.0]])


def manhattan_hypotheses(candidates, width, height, K=None, fov_range=(30.0, 110.0),
                         fov_step=2.0) -> list:
    """(K, R) hypotheses from pairs of candidate vanishing points: the focal
    length the pair's orthogonality gives (both finite), plus, since that one
    equation is noisy when a point is far away, every focal length of a
    horizontal field of view in ``fov_range`` (``fov_step`` apart); with a
    known ``K`` one hypothesis per pair.

    With the principal point ``c`` at the image centre and square pixels, the vanishing points of two orthogonal
    directions satisfy ``(v1 - c) . (v2 - c) + f^2 = 0``; that ``f`` is kept when its field of view lies in
    ``fov_range``. A (pair, K) whose back-projected directions are more than about 15 deg from orthogonal
    (``|cos| > 0.26``) is skipped; R is the symmetric orthogonalisation of the two directions, third column
    their cross product.

    Parameters
    ----------
    candidates : list of (ndarray (3,), float)
        Homogeneous vanishing points with their support (:func:`vp_candidates`).
    width, height : int
        Image size in pixels.
    K : array_like, shape (3, 3), optional
        Known intrinsics.
    fov_range : (float, float)
        Horizontal fields of view tried, degrees (both ends included).
    fov_step : float
        Degrees between the fields of view tried.

    Returns
    -------
    list of (ndarray (3, 3), ndarray (3, 3))
        ``(K, R)``, R's columns the frame's axes in camera space.

    References
    ----------
    Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §8.8 (K from the vanishing points of orthogonal
    directions); B. Caprile and V. Torre, "Using vanishing points for camera calibration", IJCV 4(2), 1990.
    """
    c = np.array([0.5 * width, 0.5 * height])
    f_lo, f_hi = (0.5 * width / np.tan(np.radians(a) / 2) for a in fov_range[::-1])
    grid = [0.5 * width / np.tan(np.radians(a) / 2)
            for a in np.arange(fov_range[0], fov_range[1] + 1e-6, fov_step)]
    out = []
    for a in range(len(candidates)):
        for b in range(a + 1, len(candidates)):
            v1, v2 = candidates[a][0], candidates[b][0]
            if K is not None:
                focals = [None]
            else:
                focals = list(grid)
                if abs(v1[2]) > 1e-9 and abs(v2[2]) > 1e-9:
                    f2 = -float((v1[:2] / v1[2] - c) @ (v2[:2] / v2[2] - c))
                    if f2 > 0 and f_lo <= np.sqrt(f2) <= f_hi:
                        focals.append(np.sqrt(f2))
            for f in focals:
                Kh = np.asarray(K, np.float64) if f is None else _K(f, c)
                Ki = np.linalg.inv(Kh)
                d1, d2 = Ki @ v1, Ki @ v2
                if abs(d1 @ d2) / (np.linalg.norm(d1) * np.linalg.norm(d2)) > 0.26:   # > 15 deg from 90
                    continue
                out.append((Kh, _rotation_from_dirs(d1, d2)))
    return out


def score_frame(segs: Segments, K, R, inlier_deg: float = INLIER_DEG):
    """Summed inlier length and each segment's axis (-1 = none).

    A segment goes to the axis whose vanishing point it points at most nearly, if within ``inlier_deg``.

    Parameters
    ----------
    segs : Segments
    K, R : array_like, shape (3, 3)
        Intrinsics and the frame's axes (columns of R).
    inlier_deg : float
        Degrees.

    Returns
    -------
    score : float
        Summed length of the assigned segments, pixels.
    axis : ndarray, shape (N,), int
        Column of ``R`` per segment, -1 for none.
    """
    res = np.stack([vp_residual_deg(segs, vp) for vp in frame_vps(K, R)], axis=1)
    axis = np.argmin(res, axis=1)
    axis[res[np.arange(len(segs)), axis] >= inlier_deg] = -1
    return float(segs.length[axis >= 0].sum()), axis


def refine_frame(segs: Segments, K, R, axis, fix_focal: bool = False, fit: dict | None = None):
    """Soft-L1 least squares on (rotation vector, log f) of the segments'
    angular residuals to their assigned vanishing points.

    Residuals (degrees, :func:`vp_residual_deg`) are weighted by ``sqrt(length / mean length)``; the soft-L1
    scale is 1 deg. The principal point stays fixed and the refined K has square pixels.

    Parameters
    ----------
    segs : Segments
    K, R : ndarray, shape (3, 3)
        Start values.
    axis : ndarray, shape (N,), int
        Assigned axis per segment (:func:`score_frame`); segments with -1 are left out.
    fix_focal : bool
        Refine the rotation only.
    fit : dict, optional
        Filled with the solution's ``jac`` (scipy's, robust-loss scaled; columns rotation vector, then log f)
        and ``residuals_deg`` (unweighted), for :func:`~sunlit.geometry.focal_prior.lines_focal_sigma`; left
        empty when fewer than 4 segments are assigned.

    Returns
    -------
    K, R : ndarray, shape (3, 3)
        Refined; the inputs unchanged when fewer than 4 segments are assigned.
    """
    use = axis >= 0
    s, ax = segs.subset(use), axis[use]
    if len(s) < 4:
        return K, R
    c = K[:2, 2]
    f0 = K[0, 0]
    w = np.sqrt(s.length / s.length.mean())

    def unpack(x):
        Rx = Rotation.from_rotvec(x[:3]).as_matrix() @ R
        f = f0 if fix_focal else f0 * np.exp(x[3])
        return _K(f, c), Rx

    def resid(x):
        Kx, Rx = unpack(x)
        vps = frame_vps(Kx, Rx)
        r = np.empty(len(s))
        for k in range(3):
            m = ax == k
            if m.any():
                r[m] = vp_residual_deg(s.subset(m), vps[k])
        return w * r

    x0 = np.zeros(3 if fix_focal else 4)
    sol = least_squares(resid, x0, loss="soft_l1", f_scale=1.0)
    if fit is not None:
        fit.update(jac=sol.jac, residuals_deg=resid(sol.x) / w)
    return unpack(sol.x)


@dataclass
class Calibration:
    """The camera and the floor's orientation from one photo."""

    camera: Camera
    rotation: np.ndarray          # columns: Manhattan axes in camera space
    up: np.ndarray                # world up in camera space (towards the image top)
    up_axis: int                  # which column of ``rotation`` is up
    focal_source: str             # "vanishing points" | "--fov" | "--K" | "prior" (camera.json, EXIF: set by callers)
    segments: int                 # segments detected
    inliers: int                  # segments on the three vanishing points
    inlier_fraction: float        # of the detected segment length
    notes: list = field(default_factory=list)
    camera_height: float | None = None   # known above the floor (an fSpy reference distance), scene units
    focal: FocalEstimate | None = None   # the focal length's spread and evidence (None: given, not said)

    @property
    def focal_sigma_log(self) -> float:
        """The spread of ``ln f`` (0 when the focal length was given)."""
        return 0.0 if self.focal is None else float(self.focal.sigma_log)

    @property
    def floor_normal(self):
        """The floor's normal: a copy of ``up``."""
        return self.up.copy()

    def horizon(self):
        """Homogeneous image line of the horizon (``K^-T up``)."""
        ln = np.linalg.inv(self.camera.K).T @ self.up
        return ln / np.linalg.norm(ln[:2])

    def horizon_segment(self):
        """The horizon across the image, ``(0, y0, width, y1)`` in continuous pixel
        coordinates, or None when it is (nearly) vertical."""
        hz, w = self.horizon(), self.camera.width
        if abs(hz[1]) <= 1e-9:
            return None
        return 0.0, float(-hz[2] / hz[1]), float(w), float(-(hz[0] * w + hz[2]) / hz[1])

    def floor_plane(self, camera_height: float = 1.6) -> Plane:
        """The floor ``camera_height`` below the camera (scene units).

        Parameters
        ----------
        camera_height : float
            Positive, scene units (default 1.6, eye level in metres).

        Returns
        -------
        Plane
            Through ``-camera_height * up`` with normal ``up`` (facing the camera).

        Raises
        ------
        ParameterError
            If ``camera_height`` is not positive.
        """
        if not camera_height > 0:
            raise ParameterError(f"--camera-height must be positive, got {camera_height}")
        return Plane(point=-camera_height * self.up, normal=self.up)

    def vanishing_points(self):
        """(3, 3) unit homogeneous vanishing points of the Manhattan axes, one per row (:func:`frame_vps`)."""
        return frame_vps(self.camera.K, self.rotation)

    def to_json(self) -> dict:
        """JSON-ready dict: camera, horizontal fov, up, rotation, horizon, vanishing points, counts and notes;
        with a :class:`~sunlit.geometry.focal_prior.FocalEstimate` also ``focal_evidence`` ("strong", "weak" or
        "given") and ``focal`` (its numbers and reason)."""
        return {"camera": self.camera.to_json(), "fov_deg": self.camera.fov_deg("horizontal"),
                "focal_source": self.focal_source, "up": self.up.tolist(),
                "floor_normal": self.floor_normal.tolist(), "rotation": self.rotation.tolist(),
                "up_axis": self.up_axis, "horizon": self.horizon().tolist(),
                "vanishing_points": self.vanishing_points().tolist(),
                "segments": self.segments, "inliers": self.inliers,
                "inlier_fraction": self.inlier_fraction, "notes": self.notes,
                **(self.focal.to_json() if self.focal is not None else {})}


def roll_deg(up) -> float:
    """Camera roll: the angle of the world's up from the image's up.

    Parameters
    ----------
    up : array_like, shape (3,)
        World up in camera space.

    Returns
    -------
    float
        Degrees in [-180, 180], ``atan2(up_x, -up_y)``: 0 when up points to the image's top, positive when it
        leans towards the image's right.
    """
    return float(np.degrees(np.arctan2(up[0], -up[1])))


def roll_prior(up, sigma_deg: float = ROLL_SIGMA_DEG) -> float:
    """Weak Gaussian prior on the camera roll, multiplying a frame's score.

    Parameters
    ----------
    up : array_like, shape (3,)
        World up in camera space.
    sigma_deg : float
        Degrees.

    Returns
    -------
    float
        ``exp(-roll^2 / (2 sigma^2))`` with the roll of :func:`roll_deg`, in (0, 1].
    """
    return float(np.exp(-0.5 * (roll_deg(up) / sigma_deg) ** 2))


def _towards_top(axis):
    """The unit axis turned towards the top of the image (-y)."""
    up = axis * (-np.sign(axis[1]) if axis[1] != 0 else 1.0)
    return up / np.linalg.norm(up)


def pitch_deg(up) -> float:
    """Camera pitch: the optical axis's angle above the horizon, ``asin(up_z)`` for ``up`` in camera space
    (negative when the camera looks down)."""
    u = np.asarray(up, np.float64)
    return float(np.degrees(np.arcsin(np.clip(u[2] / np.linalg.norm(u), -1.0, 1.0))))


def upright_prior(up) -> float:
    """How likely a frame's up is: :func:`roll_prior` times ``exp(-(pitch - PITCH_CENTRE_DEG)^2 /
    (2 PITCH_SIGMA_DEG^2))`` with the pitch of :func:`pitch_deg`; in (0, 1]."""
    return roll_prior(up) * float(np.exp(-0.5 * ((pitch_deg(up) - PITCH_CENTRE_DEG) / PITCH_SIGMA_DEG) ** 2))


def _up_from_rotation(R):
    """Which of the frame's axes is up, turned towards the image's top: the one :func:`upright_prior`
    likes best. A camera pitched by 45 deg sees its up and its forward horizontal axis equally vertical in
    the image, so taking the axis most vertical in the image (as this did) turns every camera looking down
    more than 45 deg by 90 deg; the pitch's prior is centred below the horizon (photos for inserting objects
    look down at a floor or a table more often than up), which moves the switch to 60 deg down and 30 deg
    up."""
    ups = [(upright_prior(_towards_top(R[:, k])), k) for k in range(3) if abs(R[1, k]) > 1e-9]
    k = max(ups)[1]
    return _towards_top(R[:, k]), k


def _single_vp_fallback(cands, segs, w, h, K_given, source) -> Calibration:
    """No two vanishing points are orthogonal: the known focal length or the camera prior's median
    (:func:`~sunlit.geometry.focal_prior.focal_prior`, evidence "weak"), and up from the strongest vanishing
    point (a vertical one gives up directly; a horizontal one gives the horizon, with zero roll)."""
    if K_given is not None:
        K, focal = K_given, given_focal(K_given[0, 0], source=source)
    else:
        focal = focal_evidence(None, float("inf"), w, h, [], [], None,
                               reason_weak="no two orthogonal vanishing points")
        K = _K(focal.f, (0.5 * w, 0.5 * h))
    Ki = np.linalg.inv(K)
    dirs = [Ki @ vp for vp, _ in cands]
    dirs = [d / np.linalg.norm(d) for d in dirs]
    vertical = [d for d in dirs if abs(d[1]) > 0.8]
    if vertical:
        up = vertical[0] * -np.sign(vertical[0][1])
        how = "a vertical vanishing point"
    else:
        d = dirs[0]
        up = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 0.0, 1.0])
        up -= (up @ d) * d
        up = up * -np.sign(up[1]) / np.linalg.norm(up)
        how = "the strongest vanishing point taken as horizontal, zero roll"
    e1 = np.cross(up, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    R = np.stack([e1, np.cross(up, e1), up], axis=1)
    total, axis = score_frame(segs, K, R)
    notes = [f"no two orthogonal vanishing points; up from {how}" +
             (f", focal length the camera prior's median ({np.degrees(2 * np.arctan(0.5 * w / K[0, 0])):.0f} deg; "
              "give --fov if you know it)" if K_given is None else "")]
    return Calibration(camera=Camera(K=K, width=w, height=h), rotation=R, up=up, up_axis=2,
                       focal_source=source if K_given is not None else "prior", segments=len(segs),
                       inliers=int(np.sum(axis >= 0)),
                       inlier_fraction=total / float(segs.length.sum()), notes=notes, focal=focal)


def calibrate(image, fov_deg: float | None = None, K=None, min_segments: int = 4,
              seed: int = 0) -> Calibration:
    """Focal length (unless ``fov_deg``/``K`` given), Manhattan rotation and up
    direction of a photo; raises a ParameterError asking for ``--fov`` when
    the lines do not give vanishing points.

    Parameters
    ----------
    image : array_like, shape (H, W, 3)
        Linear RGB photo (:func:`detect_segments`).
    fov_deg : float, optional
        Known horizontal field of view, degrees in (1, 179); fixes the focal length.
    K : array_like, shape (3, 3), optional
        Known intrinsics, pixels; takes precedence over ``fov_deg``.
    min_segments : int
        Fewest detected segments to go on with.
    seed : int
        RANSAC seed (:func:`vp_candidates`).

    Returns
    -------
    Calibration

    Raises
    ------
    ParameterError
        If ``fov_deg`` is outside (1, 179), or as :func:`calibrate_segments`.

    References
    ----------
    The outdoor legacy-photo paper, §2.2 ("Geometry Estimation": the camera is calibrated from vanishing points
    found automatically [HHF09] or interactively); Hedau, Hoiem and Forsyth, "Recovering the spatial layout of
    cluttered rooms", ICCV 2009; Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §8.6-8.8.
    """
    img = np.asarray(image, np.float32)
    h, w = img.shape[:2]
    K_given, source = None, "vanishing points"
    if K is not None:
        K_given, source = np.asarray(K, np.float64).reshape(3, 3), "--K"
    elif fov_deg is not None:
        if not 1.0 < fov_deg < 179.0:
            raise ParameterError(f"--fov must be between 1 and 179 degrees, got {fov_deg}")
        K_given, source = K_from_fov(w, h, fov_deg), "--fov"
    return calibrate_segments(detect_segments(img), w, h, K=K_given, source=source,
                              min_segments=min_segments, seed=seed)


def calibrate_segments(segs: Segments, w: int, h: int, K=None, source: str = "vanishing points",
                       min_segments: int = 4, seed: int = 0) -> Calibration:
    """:func:`calibrate` on given segments (``K`` known, or None to estimate f).

    Among the :func:`manhattan_hypotheses`, frames rolled more than ``MAX_ROLL_DEG`` are dropped when any other
    is left; the best by :func:`score_frame` x :func:`roll_prior` is taken (with f free, when the frames within 2%
    of the best span more than 15 deg of field of view, the one nearest the camera prior's median, its focal
    length then kept fixed) and refined twice by :func:`refine_frame`; the lines' ``ln f`` spread (and the camera
    prior's, :mod:`sunlit.geometry.focal_prior`) is the evidence the calibration reports. Without an orthogonal
    pair, up comes from one vanishing point (the first vertical one, else the strongest taken as horizontal with
    zero roll) with the known focal length or the camera prior's median (``focal_source`` ``"prior"``).

    Parameters
    ----------
    segs : Segments
    w, h : int
        Image size in pixels.
    K : array_like, shape (3, 3), optional
        Known intrinsics, pixels.
    source : str
        Recorded as ``focal_source`` (``"vanishing points"``, ``"--fov"``, ``"--K"``).
    min_segments : int
        Fewest segments to go on with.
    seed : int
        RANSAC seed (:func:`vp_candidates`).

    Returns
    -------
    Calibration
        Its notes say when the focal length came from the prior or is weakly determined.

    Raises
    ------
    ParameterError
        With fewer than ``min_segments`` segments, or when no vanishing point is found (a known focal length
        does not help then; the caller adds what its command offers instead).
    """
    K_given = None if K is None else np.asarray(K, np.float64)
    # A known focal length does not rescue these cases (the up direction needs vanishing points), so
    # the message names what is missing and the caller says what its command offers instead.
    if len(segs) < min_segments:
        raise ParameterError(f"only {len(segs)} straight line segments found in the photo; too few for "
                             "vanishing points (the camera's up direction)")
    cands = vp_candidates(segs, n_vps=6, seed=seed)
    hyps = manhattan_hypotheses(cands, w, h, K=K_given)
    if not hyps and cands:
        return _single_vp_fallback(cands, segs, w, h, K_given, source)
    if not hyps:
        raise ParameterError(f"no vanishing points found among {len(segs)} segments (the camera's up direction)")
    upright = [(Kh, Rh) for Kh, Rh in hyps if abs(roll_deg(_up_from_rotation(Rh)[0])) <= MAX_ROLL_DEG]
    hyps = upright or hyps
    scored = []
    for Kh, Rh in hyps:
        total, axis = score_frame(segs, Kh, Rh)
        rp = roll_prior(_up_from_rotation(Rh)[0])
        scored.append((total * rp, Kh, Rh, axis >= 0, rp))
    best, Kb, Rb = max(scored, key=lambda t: t[0])[:3]
    notes, boot, flat = [], None, None
    if K_given is None:
        # When the frames within 2% of the best span more than 15 deg of field of view (two vanishing
        # directions, one far away) the lines leave f open: the one nearest the prior's median, f then fixed.
        good = [t for t in scored if t[0] >= 0.98 * best]
        ln_good = np.log([t[1][0, 0] for t in good])
        fovs = [np.degrees(2 * np.arctan(0.5 * w / t[1][0, 0])) for t in good]
        if max(fovs) - min(fovs) > 15.0:
            i = int(np.argmin(np.abs(ln_good - focal_prior(w, h)[0])))
            Kb, Rb = good[i][1:3]
            flat = float(np.ptp(ln_good))
            notes.append(f"the lines fit fields of view from {min(fovs):.0f} to {max(fovs):.0f} deg "
                         f"equally well; took {fovs[i]:.0f} deg, nearest the camera prior's median "
                         "(give --fov if you know it)")
        # the evidence: how far the best frame's focal length moves when the segments are resampled
        ln_f = np.log([t[1][0, 0] for t in scored])
        samples = bootstrap_focal(np.array([t[3] for t in scored]), segs.length, np.array([t[4] for t in scored]),
                                  ln_f, seed=seed)
        boot = (float(np.log(Kb[0, 0])), float(np.std(samples)), flat)
    loose = flat is not None
    fit = {}
    _, k = _up_from_rotation(Rb)              # the frame's up: refining it does not make another axis up
    for _ in range(2):
        _, axis = score_frame(segs, Kb, Rb)
        fit.clear()
        Kb, Rb = refine_frame(segs, Kb, Rb, axis, fix_focal=K_given is not None or loose, fit=fit)
    total, axis = score_frame(segs, Kb, Rb)
    up = _towards_top(Rb[:, k])
    if K_given is not None:
        focal = given_focal(Kb[0, 0], source=source)
    else:
        focal = _focal_from_fit(Kb, fit, boot, w, h, segs, axis, k)
        if abs(np.log(focal.f / Kb[0, 0])) > 1e-3:   # the lines gave no focal length: the prior's, its rotation
            Kb = _K(focal.f, Kb[:2, 2])
            for _ in range(2):
                _, axis = score_frame(segs, Kb, Rb)
                Kb, Rb = refine_frame(segs, Kb, Rb, axis, fix_focal=True)
            total, axis = score_frame(segs, Kb, Rb)
            up = _towards_top(Rb[:, k])
        if focal.evidence == "weak":
            notes.append(f"the focal length is weakly determined: {focal.reason} (give --fov if you know it)")
    return Calibration(camera=Camera(K=Kb, width=w, height=h), rotation=Rb, up=up, up_axis=k,
                       focal_source=source, segments=len(segs), inliers=int(np.sum(axis >= 0)),
                       inlier_fraction=total / float(segs.length.sum()), notes=notes, focal=focal)


def _focal_from_fit(K, fit, boot, w, h, segs, axis, up_axis) -> FocalEstimate:
    """The focal length's estimate and evidence (:func:`~sunlit.geometry.focal_prior.focal_evidence`): the
    refined fit's ``ln f``, its spread the bootstrap's (``boot``: ``(ln f, sigma, flat)``, the standard
    deviation of the best frame's ``ln f`` over resampled segments,
    :func:`~sunlit.geometry.focal_prior.bootstrap_focal`) and the fit's own
    (:func:`~sunlit.geometry.focal_prior.lines_focal_sigma`) in quadrature, times the camera prior. When the
    lines fit a wide range equally (``flat``: that range's width in ``ln f``), its standard deviation (a uniform
    likelihood: width / sqrt(12)) takes the fit's place."""
    per_axis = [int(np.sum(axis == k)) for k in range(3)]
    length = [float(segs.length[axis == k].sum()) for k in range(3)]
    _, s_boot, flat = boot
    if flat is not None:
        s_fit = flat / np.sqrt(12.0)
    else:
        s_fit = lines_focal_sigma(fit["jac"], fit["residuals_deg"]) if "jac" in fit else float("inf")
    sigma = float(np.hypot(s_boot, s_fit))
    reason = ""
    if flat is not None:
        reason = "the lines fit a wide range of focal lengths equally well"
    elif s_boot > STRONG_SIGMA_LOG and s_boot >= s_fit:
        reason = f"resampling the segments moves the best frame's focal length by {100 * s_boot:.0f}% (1 sigma)"
    return focal_evidence(float(np.log(K[0, 0])), sigma, w, h, per_axis, length, up_axis, reason_weak=reason)


__all__ = ["Calibration", "Segments", "calibrate", "calibrate_segments", "detect_segments", "frame_vps",
           "manhattan_hypotheses", "pitch_deg", "refine_frame", "score_frame", "upright_prior", "vp_candidates",
           "vp_residual_deg"]
