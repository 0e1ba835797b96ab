"""Multi-view reconstruction (multi-view paper §4.2) with a real engine:
``pycolmap`` (COLMAP's CPU build) for SIFT features, exhaustive matching and
incremental mapping, or an existing COLMAP model (``--colmap``, text or
binary).

Choices where the paper is silent or used other tools:

- One shared camera (``SIMPLE_RADIAL``: focal length, principal point, one
  radial term): the paper's photos come from one camera; the images are
  undistorted with that term (OpenCV) and the views keep a pinhole camera.
- The paper's PMVS dense points: PyPI's pycolmap has no CPU dense stereo,
  so :func:`densify` adds points triangulated from dense optical flow
  between neighbouring views (OpenCV's DIS flow, checked both ways and by
  reprojection) to COLMAP's SfM points. How many points a view gets is in
  the record and docs/benchmarks.md.
- A point's visibility: its SfM track or its flow pair, then a depth test
  against the proxy in every view (:func:`update_visibility`).
- Bad input: fewer than three registered views is an error naming the
  photos that did not register; a photo that did not register among others
  that did is named in ``unregistered``.
"""
from __future__ import annotations

import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError, MissingDependencyError, ParameterError
from sunlit.geometry.camera import Camera

PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")


@dataclass
class View:
    """One registered, undistorted photo."""

    name: str
    camera: Camera                # pinhole, the undistorted image's
    world_to_camera: np.ndarray   # 4 x 4 (OpenCV camera: x right, y down, z forward)
    image: np.ndarray             # (H, W, 3) linear RGB, undistorted

    @property
    def centre(self) -> np.ndarray:
        """The camera's centre in the world frame."""
        R, t = self.world_to_camera[:3, :3], self.world_to_camera[:3, 3]
        return -R.T @ t


@dataclass
class Reconstruction:
    """Registered views and the triangulated points (world frame)."""

    views: list
    points: np.ndarray            # (N, 3)
    colors: np.ndarray            # (N, 3) 8-bit colours of the engine (for PLY output)
    visibility: np.ndarray        # (N, V) bool: point i is in view j's track
    unregistered: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    colmap: object = None         # the engine's model (a pycolmap.Reconstruction, COLMAP's world), kept for output
    scale: float = 1.0            # this world's scale over the COLMAP model's (:meth:`scaled`)

    def view(self, name: str) -> int:
        """The index of the view called ``name``."""
        for i, v in enumerate(self.views):
            if v.name == name:
                return i
        raise ParameterError(f"view {name!r} did not register; registered: "
                             f"{', '.join(v.name for v in self.views)}")

    def scaled(self, s: float) -> Reconstruction:
        """The reconstruction with the world scaled by ``s`` (camera centres and points)."""
        views = []
        for v in self.views:
            M = v.world_to_camera.copy()
            M[:3, 3] *= s
            views.append(View(v.name, v.camera, M, v.image))
        return Reconstruction(views, self.points * s, self.colors, self.visibility, self.unregistered,
                              self.timings, self.colmap, self.scale * s)


def photo_paths(folder) -> list:
    """The photos of ``folder`` (PNG, JPEG, TIFF), sorted by name."""
    d = Path(folder)
    if not d.is_dir():
        raise InputFileError(f"{d}: not a folder of photos")
    out = sorted(p for p in d.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES)
    if len(out) < 3:
        raise InputFileError(f"{d}: {len(out)} photos; multi-view reconstruction needs at least 3")
    from sunlit.io.image_headers import read_image_header
    for p in out:            # before COLMAP's own image reader sees them: regular files, PNG/JPEG, sane sizes
        read_image_header(p)
    return out


def _pycolmap():
    try:
        import pycolmap
    except ImportError as e:   # pragma: no cover - a dependency of sunlit
        raise MissingDependencyError(f"multi-view reconstruction needs pycolmap ({e}); pip install pycolmap") from e
    pycolmap.logging.minloglevel = pycolmap.logging.Level.FATAL     # its errors become ours (one line)
    pycolmap.logging.verbose_level = 0
    return pycolmap


def _undistort(image, K, k1: float):
    import cv2
    if abs(k1) < 1e-12:
        return image
    return cv2.undistort(image, K, np.array([k1, 0.0, 0.0, 0.0]), None, K)


def from_pycolmap(rec, photos: dict, read_image) -> Reconstruction:
    """A :class:`Reconstruction` from a ``pycolmap.Reconstruction`` whose image names are keys of
    ``photos`` (name -> path); ``read_image(path)`` gives linear RGB at the photo's size."""
    views, ids = [], {}
    for iid, im in sorted(rec.images.items(), key=lambda kv: kv[1].name):
        if not im.has_pose or im.name not in photos:
            continue
        cam = rec.cameras[im.camera_id]
        model, p = cam.model.name, np.asarray(cam.params, np.float64)
        if model == "SIMPLE_RADIAL":
            f, cx, cy, k1 = p
            K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
        elif model in ("PINHOLE", "SIMPLE_PINHOLE"):
            fx, fy, cx, cy = (p[0], p[0], p[1], p[2]) if model == "SIMPLE_PINHOLE" else p
            K, k1 = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]]), 0.0
        else:
            raise InputFileError(f"camera model {model} is not supported; use SIMPLE_RADIAL or PINHOLE")
        if not (K[0, 0] > 0 and K[1, 1] > 0 and np.all(np.isfinite(K)) and np.isfinite(k1)):
            raise InputFileError(f"camera {im.camera_id} of the model has focal lengths {K[0, 0]:g}, {K[1, 1]:g}; "
                                 "they must be positive - export the model again")
        pose = im.cam_from_world()
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = pose.rotation.matrix(), np.asarray(pose.translation)
        img = read_image(photos[im.name])
        if img.shape[:2] != (cam.height, cam.width):
            raise InputFileError(f"{photos[im.name]}: {img.shape[1]} x {img.shape[0]} pixels, the model's camera "
                                 f"is {cam.width} x {cam.height}")
        # COLMAP centres the top-left pixel at (0.5, 0.5), as SPEC does
        views.append(View(im.name, Camera(K=K, width=cam.width, height=cam.height), M,
                          _undistort(img, K, k1).astype(np.float32)))
        ids[iid] = len(views) - 1
    pts, cols, vis = [], [], []
    for _, p3 in rec.points3D.items():
        row = np.zeros(len(views), bool)
        for e in p3.track.elements:
            if e.image_id in ids:
                row[ids[e.image_id]] = True
        if row.any():
            pts.append(np.asarray(p3.xyz, np.float64))
            cols.append(np.asarray(p3.color, np.uint8))
            vis.append(row)
    unregistered = sorted(set(photos) - {v.name for v in views})
    return Reconstruction(views, np.array(pts).reshape(-1, 3), np.array(cols, np.uint8).reshape(-1, 3),
                          np.array(vis, bool).reshape(len(vis), len(views)), unregistered, colmap=rec)


def structure_from_motion(paths, read_image, max_size: int = 1600, max_features: int = 8192,
                          threads: int = 1, progress=None) -> Reconstruction:
    """§4.2 with COLMAP: SIFT on the CPU (images at most ``max_size`` px), exhaustive matching, incremental
    mapping; the model with the most registered views is kept. ``progress(stage)`` is called per stage.
    ``threads`` are COLMAP's (-1: all cores). Our default is one: with more, COLMAP's extraction,
    matching and mapping each gave another model on a second run of the same photos (their
    outcomes depend on the threads' order), and the same photos should give the same layers; the
    time this costs is in docs/benchmarks.md.

    Raises
    ------
    InputFileError
        Fewer than three photos register (the ones that did not are named).
    """
    pycolmap = _pycolmap()
    paths = [Path(p) for p in paths]
    names = [p.name for p in paths]
    if len(set(names)) != len(names):
        raise InputFileError("two photos have the same file name; give each view its own name")
    photos = dict(zip(names, paths))
    t = {}
    with tempfile.TemporaryDirectory(prefix="sunlit-sfm-") as td:
        td = Path(td)
        (td / "images").mkdir()
        for p in paths:
            shutil.copy(p, td / "images" / p.name)
        db = td / "database.db"
        pycolmap.set_random_seed(0)
        reader = pycolmap.ImageReaderOptions()
        reader.camera_model = "SIMPLE_RADIAL"
        ext = pycolmap.FeatureExtractionOptions()
        ext.num_threads, ext.use_gpu, ext.max_image_size = threads, False, max_size
        ext.sift.max_num_features = max_features
        t0 = time.perf_counter()
        pycolmap.extract_features(db, td / "images", camera_mode=pycolmap.CameraMode.SINGLE, reader_options=reader,
                                  extraction_options=ext, device=pycolmap.Device.cpu)
        t["features"] = time.perf_counter() - t0
        progress and progress("features")
        m = pycolmap.FeatureMatchingOptions()
        m.num_threads, m.use_gpu = threads, False
        t0 = time.perf_counter()
        pycolmap.match_exhaustive(db, matching_options=m, device=pycolmap.Device.cpu)
        t["matching"] = time.perf_counter() - t0
        progress and progress("matching")
        opt = pycolmap.IncrementalPipelineOptions()
        opt.num_threads, opt.min_model_size, opt.random_seed = threads, 3, 0
        t0 = time.perf_counter()
        recs = pycolmap.incremental_mapping(db, td / "images", td / "sparse", options=opt)
        t["mapping"] = time.perf_counter() - t0
        progress and progress("mapping")
    if not recs:
        raise InputFileError(f"no two photos could be registered ({', '.join(names)}): they need overlap and "
                             "texture (10-30 photos of one scene from nearby viewpoints)")
    best = max(recs.values(), key=lambda r: r.num_reg_images())
    out = from_pycolmap(best, photos, read_image)
    if len(out.views) < 3:
        raise InputFileError(f"only {len(out.views)} photos registered; these did not: {', '.join(out.unregistered)}"
                             " (give more overlapping photos)")
    out.timings = t
    return out


def _gray8(image):
    from sunlit.colour import linear_to_srgb
    g = linear_to_srgb(np.clip(np.asarray(image, np.float32), 0, 1)).mean(axis=2)
    return np.clip(g * 255 + 0.5, 0, 255).astype(np.uint8)


def neighbour_pairs(rec: Reconstruction, min_angle_deg: float = 2.0) -> list:
    """Each view and the view sharing the most SfM points with it whose viewing directions differ by at
    least ``min_angle_deg`` (as seen from the shared points' centre), as (i, j) pairs without repeats."""
    co = rec.visibility.T.astype(np.int64) @ rec.visibility.astype(np.int64)
    np.fill_diagonal(co, -1)
    pairs = set()
    for i, vi in enumerate(rec.views):
        for j in np.argsort(-co[i]):
            if co[i, j] <= 0:
                break
            shared = rec.visibility[:, i] & rec.visibility[:, j]
            c = rec.points[shared].mean(axis=0)
            a, b = vi.centre - c, rec.views[j].centre - c
            ang = np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1)))
            if ang >= min_angle_deg:
                pairs.add((min(i, int(j)), max(i, int(j))))
                break
    return sorted(pairs)


def densify(rec: Reconstruction, stride: int = 2, max_fb_px: float = 0.75, max_reproj_px: float = 1.0,
            min_angle_deg: float = 1.5, max_points: int = 120_000, seed: int = 0) -> Reconstruction:
    """The CPU densification standing in for PMVS (§4.2): for each view and its best neighbour
    (:func:`neighbour_pairs`) dense optical flow (OpenCV's DIS, both ways) at every ``stride``-th
    pixel, kept where the flow is consistent forward and backward within ``max_fb_px``, then
    triangulated with the SfM cameras (OpenCV) and kept where it reprojects into both views within
    ``max_reproj_px`` in front of both with a triangulation angle of at least ``min_angle_deg``.
    The SfM points are kept too; at most ``max_points`` dense points (a random subset). Visibility:
    the two views of the pair (depth tests against the proxy come later,
    :func:`update_visibility`)."""
    import cv2
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    pts, cols, vis = [rec.points], [rec.colors], [rec.visibility]
    V = len(rec.views)
    for i, j in neighbour_pairs(rec):
        a, b = rec.views[i], rec.views[j]
        ga, gb = _gray8(a.image), _gray8(b.image)
        f_ab = dis.calc(ga, gb, None)
        f_ba = dis.calc(gb, ga, None)
        H, W = ga.shape
        rr, cc = np.mgrid[stride // 2:H:stride, stride // 2:W:stride]
        rr, cc = rr.ravel(), cc.ravel()
        xa = np.stack([cc + 0.5, rr + 0.5], 1)
        xb = xa + f_ab[rr, cc]
        ib = np.floor(xb).astype(int)
        inside = (ib[:, 0] >= 0) & (ib[:, 0] < W) & (ib[:, 1] >= 0) & (ib[:, 1] < H)
        xa, xb, ib, rr, cc = xa[inside], xb[inside], ib[inside], rr[inside], cc[inside]
        back = xb + f_ba[ib[:, 1], ib[:, 0]]
        ok = np.linalg.norm(back - xa, axis=1) < max_fb_px
        xa, xb, rr, cc = xa[ok], xb[ok], rr[ok], cc[ok]
        if len(xa) == 0:
            continue
        Pa = a.camera.K @ a.world_to_camera[:3]
        Pb = b.camera.K @ b.world_to_camera[:3]
        X = cv2.triangulatePoints(Pa, Pb, xa.T.astype(np.float64), xb.T.astype(np.float64))
        X = (X[:3] / X[3]).T
        good = np.ones(len(X), bool)
        for P, x in ((Pa, xa), (Pb, xb)):
            h = X @ P[:, :3].T + P[:, 3]
            good &= h[:, 2] > 0
            with np.errstate(divide="ignore", invalid="ignore"):
                good &= np.linalg.norm(h[:, :2] / h[:, 2:3] - x, axis=1) < max_reproj_px
        ra, rb = X - a.centre, X - b.centre
        cosang = np.einsum("ij,ij->i", ra, rb) / (np.linalg.norm(ra, axis=1) * np.linalg.norm(rb, axis=1))
        good &= cosang < np.cos(np.radians(min_angle_deg))
        X, rr, cc = X[good], rr[good], cc[good]
        from sunlit.colour import linear_to_srgb
        col = np.clip(linear_to_srgb(np.clip(a.image[rr, cc], 0, 1)) * 255 + 0.5, 0, 255).astype(np.uint8)
        row = np.zeros((len(X), V), bool)
        row[:, [i, j]] = True
        pts.append(X)
        cols.append(col)
        vis.append(row)
    P, C, Vis = np.concatenate(pts), np.concatenate(cols), np.concatenate(vis)
    n_sfm = len(rec.points)
    if len(P) - n_sfm > max_points:
        keep = np.random.default_rng(seed).choice(len(P) - n_sfm, max_points, replace=False) + n_sfm
        sel = np.concatenate([np.arange(n_sfm), np.sort(keep)])
        P, C, Vis = P[sel], C[sel], Vis[sel]
    return Reconstruction(rec.views, P, C, Vis, rec.unregistered, rec.timings, rec.colmap, rec.scale)


def update_visibility(rec: Reconstruction, vertices, faces, tol: float = 0.01) -> np.ndarray:
    """Per-point visibility in every view by a depth test against the proxy (the point is in the view's
    image and the ray from the camera first meets the proxy within ``tol`` of the point's distance),
    or'd with the tracks."""
    from sunlit.geometry.raycast import MeshRaycaster
    rc = MeshRaycaster(vertices, faces)
    vis = rec.visibility.copy()
    for j, v in enumerate(rec.views):
        Xc = rec.points @ v.world_to_camera[:3, :3].T + v.world_to_camera[:3, 3]
        q = v.camera.project(Xc)
        inside = (Xc[:, 2] > 0) & (q[:, 0] >= 0) & (q[:, 0] < v.camera.width) & (q[:, 1] >= 0) \
            & (q[:, 1] < v.camera.height)
        idx = np.nonzero(inside & ~vis[:, j])[0]
        if len(idx) == 0:
            continue
        d = rec.points[idx] - v.centre
        dist = np.linalg.norm(d, axis=1)
        t, _, _ = rc.cast(np.broadcast_to(v.centre, d.shape), d / dist[:, None])
        vis[idx, j] = np.abs(t - dist) < tol * dist
    return vis


def write_colmap_model(rec: Reconstruction, folder) -> Path:
    """The engine's model of ``rec`` in COLMAP's binary format (``cameras.bin``, ``images.bin``,
    ``points3D.bin``: what COLMAP's GUI imports and ``--colmap`` reads back) in ``folder``, in
    ``rec``'s world (COLMAP's scaled by ``rec.scale``); its cameras as COLMAP estimated them (the
    photos' distortion kept), its images only those among the views."""
    pycolmap = _pycolmap()
    model = pycolmap.Reconstruction(rec.colmap)
    names = {v.name for v in rec.views}
    for iid in [i for i, im in model.images.items() if im.name not in names]:
        model.deregister_image(iid)
    model.transform(pycolmap.Sim3d(float(rec.scale), pycolmap.Rotation3d(), np.zeros(3)))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model.write_binary(str(folder))
    return folder


def _check_model_matches(model, d: Path, photos: dict) -> None:
    """Every image of a ``--colmap`` model (:class:`sunlit.io.colmap.ColmapModel`) is one of the
    photos, at its camera's size - else one InputFileError before any photo is read."""
    from sunlit.io.images import image_size
    for im in sorted(model.images.values(), key=lambda im: im.name):
        if im.name not in photos:
            raise InputFileError(f"--colmap {d}: its image {im.name!r} is not among the photos "
                                 f"({', '.join(sorted(photos))}); give the model of these photos")
        cam = model.cameras[im.camera_id]
        w, h = image_size(photos[im.name])
        if (w, h) != (cam.width, cam.height):
            raise InputFileError(f"--colmap {d}: its image {im.name!r} is {cam.width} x {cam.height} pixels, the "
                                 f"photo {photos[im.name]} is {w} x {h}; give the model of these photos")


def read_colmap(model_dir, paths, read_image) -> Reconstruction:
    """An existing COLMAP model (``cameras``, ``images``, ``points3D``; text or binary) of the photos
    ``paths`` (matched by file name). Its files are checked in Python first
    (:func:`sunlit.io.colmap.read_colmap_files`: pycolmap's reader trusts them, and loops, aborts or
    allocates without bound on damaged ones); pycolmap then reads those three files only."""
    import os

    from sunlit.io.colmap import model_format, read_colmap_files
    from sunlit.io.native import captured_native_output
    pycolmap = _pycolmap()
    d = Path(model_dir)
    if model_format(d) is None:
        raise InputFileError(f"--colmap {d}: no COLMAP model (cameras/images/points3D .txt or .bin)")
    model = read_colmap_files(d, points=True, flag="--colmap")
    photos = {Path(p).name: Path(p) for p in paths}
    _check_model_matches(model, d, photos)
    with tempfile.TemporaryDirectory(prefix="sunlit-colmap-") as td:
        for f in model.files():
            os.symlink(f.resolve(), Path(td) / f.name)
        try:
            with captured_native_output():
                rec = pycolmap.Reconstruction(td)
        except Exception as e:     # pycolmap raises its own error types
            text = str(e).strip().splitlines()
            raise InputFileError(f"--colmap {d}: not a readable COLMAP model ({text[0] if text else type(e).__name__})"
                                 ) from None
    out = from_pycolmap(rec, photos, read_image)
    if len(out.views) < 3:
        raise InputFileError(f"--colmap {d}: {len(out.views)} of its images are among the photos; need 3")
    return out


__all__ = ["PHOTO_SUFFIXES", "Reconstruction", "View", "densify", "from_pycolmap", "neighbour_pairs", "photo_paths",
           "read_colmap", "structure_from_motion", "update_visibility", "write_colmap_model"]
