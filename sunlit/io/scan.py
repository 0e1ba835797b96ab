"""A scanned room on disk: a mesh, LDR frames, their poses and intrinsics, optional depth.

The folder (docs/SPEC.md, "A scan folder")::

    scan/
      mesh.ply | mesh.obj        the reconstructed mesh (vertex colours optional, ignored)
      frames.json                {"frames": [{"file", "K", "cam_from_world", "depth"?}, ...],
                                  "depth_scale": metres per depth-PNG unit (default 0.001),
                                  "mesh": "mesh.ply" (optional)}
      frames/…                   PNG / JPEG frames, auto-exposed, sRGB-encoded
      depth/…                    optional 16-bit PNG depth (z along the camera axis), 0 = none

``cam_from_world`` is the 4x4 world-to-camera pose with OpenCV axes (SPEC);
``K`` the 3x3 intrinsics in pixels, pixel centres at +0.5.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError
from sunlit.geometry.directions import rotation_from_quaternion
from sunlit.io.colmap import model_format, read_colmap_files
from sunlit.io.files import json_field, json_numbers, json_value, read_json
from sunlit.io.image_headers import LDR_EXTENSIONS, read_image_header
from sunlit.io.images import read_ldr, read_png_codes
from sunlit.io.objects import read_mesh_arrays

MESH_NAMES = ("mesh.ply", "mesh.obj")


@dataclass
class ScanFrame:
    """One frame: its image file, intrinsics, world-to-camera pose and optional depth file."""

    file: Path
    K: np.ndarray
    cam_from_world: np.ndarray
    depth: Path | None = None


@dataclass
class Scan:
    """A scan read from its folder: the mesh as arrays and the frames."""

    folder: Path
    mesh_path: Path
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    frames: list = field(default_factory=list)
    depth_scale: float = 0.001


def _intrinsics(value, where: str) -> np.ndarray:
    """A frame's K: 3x3 finite, positive focal lengths, last row (0, 0, 1)."""
    K = json_numbers(value, (3, 3), f"{where} 'K'")
    if not (K[0, 0] > 0 and K[1, 1] > 0) or np.any(K[2] != [0, 0, 1]) or K[1, 0] != 0:
        raise InputFileError(f"{where}: K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with positive focal "
                             f"lengths (fx {K[0, 0]:g}, fy {K[1, 1]:g}); give the frame's intrinsics in pixels")
    return K


def _rigid(M: np.ndarray, where: str, key: str) -> np.ndarray:
    """A 4x4 pose that is a rotation and a translation (checked before it is inverted)."""
    R = M[:3, :3]
    if np.any(np.abs(M[3] - [0, 0, 0, 1]) > 1e-6) or abs(np.linalg.det(R) - 1.0) > 1e-3 \
            or not np.allclose(R @ R.T, np.eye(3), atol=1e-3):
        raise InputFileError(f"{where}: {key}'s rotation is not a rotation (det {np.linalg.det(R):.3f}) or its last "
                             "row is not 0 0 0 1; give a rigid world-to-camera pose")
    return M


def _check_frame(file: Path, K: np.ndarray, where: str, size=None) -> tuple[int, int]:
    """A frame's image header (a regular PNG/JPEG file, a sane size), its size that of
    ``size`` (a COLMAP camera's) and holding K's principal point; returns the size."""
    if file.suffix.lower() not in LDR_EXTENSIONS:
        raise InputFileError(f"{where}: {file.name} is not a PNG/JPEG frame")
    w, h = read_image_header(file).size
    if size is not None and (w, h) != tuple(size):
        raise InputFileError(f"{file}: is {w}x{h}, its COLMAP camera {size[0]}x{size[1]}; give the images the "
                             "model was made from (undistorted)")
    if not (0 <= K[0, 2] <= w and 0 <= K[1, 2] <= h):
        raise InputFileError(f"{where}: K's principal point ({K[0, 2]:g}, {K[1, 2]:g}) is outside the {w}x{h} "
                             f"frame {file.name}; K must be this frame's intrinsics in pixels")
    return w, h


def _check_depth(depth: Path, frame_size, where: str) -> None:
    header = read_image_header(depth)
    if header.format != "png" or header.colour_type != 0 or header.bit_depth != 16:
        raise InputFileError(f"{depth}: is not a one-channel 16-bit PNG depth map (millimetres by default)")
    if header.size != tuple(frame_size):
        raise InputFileError(f"{depth}: is {header.width}x{header.height}, its frame {frame_size[0]}x"
                             f"{frame_size[1]} ({where}); register the depth to the colour frame or leave "
                             "'depth' out")


def read_scan_mesh(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (N, 3), triangles (M, 3) and unit vertex normals (N, 3) of a PLY/OBJ mesh
    (trimesh, :func:`sunlit.io.objects.read_mesh_arrays`; normals from the faces'
    winding when the file has none)."""
    return read_mesh_arrays(path, "scan mesh", normals=True,
                            empty="holds no triangles (a point cloud, or not a mesh); give the scan's surface "
                                  "mesh as PLY or OBJ")


#: COLMAP camera models without distortion, and where their parameters put fx, fy, cx, cy
_COLMAP_PINHOLE = {"SIMPLE_PINHOLE": (0, 0, 1, 2), "PINHOLE": (0, 1, 2, 3)}
#: models whose extra parameters are distortion: accepted when those are all zero
_COLMAP_DISTORTED = {"SIMPLE_RADIAL": ((0, 0, 1, 2), 3), "RADIAL": ((0, 0, 1, 2), 3),
                     "OPENCV": ((0, 1, 2, 3), 4), "FULL_OPENCV": ((0, 1, 2, 3), 4)}


def _colmap_K(model: str, params, where) -> np.ndarray:
    if model in _COLMAP_PINHOLE:
        idx = _COLMAP_PINHOLE[model]
    elif model in _COLMAP_DISTORTED:
        idx, first = _COLMAP_DISTORTED[model]
        if np.any(np.abs(np.asarray(params[first:], float)) > 1e-9):
            raise InputFileError(f"{where}: camera model {model} has lens distortion; undistort the frames first "
                                 "(colmap image_undistorter writes a PINHOLE model)")
    else:
        raise InputFileError(f"{where}: camera model {model} is not supported; use PINHOLE / SIMPLE_PINHOLE "
                             "(undistorted) frames")
    fx, fy, cx, cy = (float(params[i]) for i in idx)
    if not (fx > 0 and fy > 0):
        raise InputFileError(f"{where}: camera model {model} has focal lengths {fx:g}, {fy:g}; they must be "
                             "positive - export the model again")
    # COLMAP's pixel convention is SPEC's: the top-left pixel's centre is at (0.5, 0.5)
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def _pose(q, t) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = rotation_from_quaternion(*q)
    M[:3, 3] = t
    return M


def read_colmap_model(model_dir) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``[(image name, K, cam_from_world)]`` of a COLMAP sparse model (``cameras`` and ``images``,
    ``.txt`` or ``.bin``, checked by :func:`sunlit.io.colmap.read_colmap_files`). COLMAP stores
    world-to-camera poses (``x_cam = R(q) x + t``) and centres the top-left pixel at (0.5, 0.5),
    as SPEC does; distortion must be zero."""
    return [(name, K, M) for name, K, M, _ in _colmap_frames(model_dir)]


def _colmap_frames(model_dir):
    model = read_colmap_files(model_dir, points=False)
    where = model.files(points=False)[0]
    cams = {cid: (_colmap_K(c.model, c.params, where), (c.width, c.height)) for cid, c in model.cameras.items()}
    return [(im.name, cams[im.camera_id][0], _pose(im.qvec, im.tvec), cams[im.camera_id][1])
            for im in model.images.values()]


def _frames_from_colmap(folder: Path) -> list[dict] | None:
    """frames.json entries from a COLMAP model in ``folder``, ``sparse/0`` or ``sparse`` (images in
    ``images/``), or None when there is none."""
    for sub in (folder, folder / "sparse" / "0", folder / "sparse"):
        if model_format(sub) is not None:
            return [{"file": f"images/{name}", "K": K.tolist(), "cam_from_world": M.tolist(), "colmap_size": size}
                    for name, K, M, size in sorted(_colmap_frames(sub), key=lambda r: r[0])]
    return None


def read_scan(folder) -> Scan:
    """Read a scan folder (see the module docstring); InputFileError naming what is wrong.

    Without ``frames.json`` a COLMAP model (text or binary) in the folder, ``sparse/0`` or
    ``sparse`` gives the frames (files under ``images/``, no depth)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputFileError(f"{folder}: is not a folder; a scan is a folder with a mesh and frames.json")
    meta_path = folder / "frames.json"
    given = os.path.lexists(meta_path)
    colmap = None if given else _frames_from_colmap(folder)
    if not given and colmap is None:
        raise InputFileError(f"{folder}: has no frames.json (the frames' files, K and cam_from_world) and no "
                             "COLMAP model; see docs/SPEC.md 'A scan folder'")
    meta = read_json(meta_path, "scan frames file") if colmap is None else {"frames": colmap}
    top = str(meta_path)
    if not isinstance(meta, dict) or not isinstance(meta.get("frames"), list) or not meta["frames"]:
        raise InputFileError(f"{meta_path}: needs a non-empty list 'frames'")
    entries = meta["frames"]
    mesh_name = json_field(meta, "mesh", "string", top, default=None)
    mesh_path = folder / mesh_name if mesh_name else next((folder / n for n in MESH_NAMES if (folder / n).exists()),
                                                         None)
    if mesh_path is None:
        raise InputFileError(f"{folder}: has no mesh.ply or mesh.obj (or a 'mesh' entry in frames.json)")
    try:
        scale = json_field(meta, "depth_scale", "positive number", top, default=0.001)
    except InputFileError:
        raise InputFileError(f"{meta_path}: depth_scale must be a positive number (metres per depth unit)") from None
    frames = []
    for k, fr in enumerate(entries):
        where = f"{meta_path if colmap is None else folder} frame {k}"
        json_value(fr, "object", where)
        if "file" not in fr:
            raise InputFileError(f"{where}: needs 'file'")
        name = json_field(fr, "file", "string", where)
        pose_key = next((k for k in ("cam_from_world", "world_to_camera", "camera_to_world") if k in fr), None)
        if "K" not in fr or pose_key is None:
            raise InputFileError(f"{where} ({name}): has no pose; every frame needs 'K' and "
                                 "'cam_from_world' (4x4 world-to-camera, OpenCV axes)")
        K = _intrinsics(fr["K"], where)
        M = _rigid(json_numbers(fr[pose_key], (4, 4), f"{where} '{pose_key}'"), where, pose_key)
        if pose_key == "camera_to_world":            # a camera's pose in the world: invert it
            M = np.linalg.inv(M)
        file = folder / name
        size = _check_frame(file, K, where, fr["colmap_size"] if colmap is not None else None)
        depth_name = json_field(fr, "depth", "string", where, default=None)
        depth = folder / depth_name if depth_name else None
        if depth is not None:
            _check_depth(depth, size, where)
        frames.append(ScanFrame(file=file, K=K, cam_from_world=M, depth=depth))
    V, F, N = read_scan_mesh(mesh_path)
    return Scan(folder=folder, mesh_path=mesh_path, vertices=V, faces=F, normals=N, frames=frames,
                depth_scale=float(scale))


def find_scans(folder) -> list[Path]:
    """The scan folders under ``folder`` (sub-folders with frames.json or a COLMAP model, or
    ``scan/`` inside a benchmark case folder), sorted; the folder itself if it is one."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputFileError(f"--scans {folder}: is not a folder of scans")
    is_scan = lambda d: (d / "frames.json").exists() or (d / "sparse").exists() or (d / "cameras.txt").exists()
    if is_scan(folder):
        return [folder]
    out = []
    for d in sorted(p for p in folder.iterdir() if p.is_dir()):
        if is_scan(d):
            out.append(d)
        elif is_scan(d / "scan"):
            out.append(d / "scan")
    if not out:
        raise InputFileError(f"--scans {folder}: holds no scan folders (sub-folders with frames.json and a mesh; "
                             "see docs/SPEC.md 'A scan folder')")
    return out


def read_frame_codes(frame: ScanFrame) -> np.ndarray:
    """The frame's codes in [0, 1] (H, W, 3), not linearised (the response is applied later)."""
    return read_ldr(frame.file, linear=False)


def read_depth_png(path, depth_scale: float) -> np.ndarray:
    """A 16-bit depth PNG in metres (``value * depth_scale``), 0 where unknown."""
    img = read_png_codes(path, "depth PNG")
    if img.ndim != 2 or img.dtype != np.uint16:
        raise InputFileError(f"{path}: is not a one-channel 16-bit PNG depth map (millimetres by default)")
    return img.astype(np.float64) * depth_scale


def write_ply_mesh(path, vertices, faces) -> Path:
    """A binary little-endian PLY of float32 vertices and triangle faces (no colours)."""
    V = np.asarray(vertices, dtype="<f4").reshape(-1, 3)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(V)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    faces = np.zeros(len(F), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"] = 3
    faces["i"] = F
    path = Path(path)
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(V.tobytes())
        f.write(faces.tobytes())
    return path


__all__ = ["Scan", "ScanFrame", "find_scans", "read_depth_png", "read_frame_codes", "read_scan", "read_scan_mesh",
           "write_ply_mesh"]
