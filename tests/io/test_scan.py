"""Scan folders: frames.json, COLMAP models (text and binary), depth PNGs, bad input."""
import json
import struct

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sunlit.errors import InputFileError
from sunlit.io.scan import read_colmap_model, read_depth_png, read_scan, write_ply_mesh


def _folder(tmp_path, n=2):
    import cv2
    (tmp_path / "images").mkdir()
    (tmp_path / "frames").mkdir()
    for k in range(n):
        cv2.imwrite(str(tmp_path / f"images/{k:03d}.png"), np.full((12, 16, 3), 100, np.uint8))
        cv2.imwrite(str(tmp_path / f"frames/{k:03d}.png"), np.full((12, 16, 3), 100, np.uint8))
    write_ply_mesh(tmp_path / "mesh.ply", [[0, 0, 1], [1, 0, 1], [0, 1, 1]], [[0, 1, 2]])
    return tmp_path


def _truth(k):
    q = Rotation.from_euler("xyz", [0.1 * k, -0.2, 0.3 + k]).as_quat()        # x, y, z, w
    return np.array([q[3], q[0], q[1], q[2]]), np.array([0.5 * k, -1.0, 2.0])


def _expected(k):
    q, t = _truth(k)
    M = np.eye(4)
    M[:3, :3] = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    M[:3, 3] = t
    return M


def test_colmap_text_model(tmp_path):
    d = _folder(tmp_path)
    (d / "sparse" / "0").mkdir(parents=True)
    (d / "sparse/0/cameras.txt").write_text("# c\n1 PINHOLE 16 12 20 21 8.5 6.25\n2 SIMPLE_RADIAL 16 12 30 8 6 0\n")
    lines = ["# images"]
    for k in range(2):
        q, t = _truth(k)
        lines += [f"{k + 1} {' '.join(map(str, q))} {' '.join(map(str, t))} {k + 1} {k:03d}.png", "1.0 2.0 -1"]
    (d / "sparse/0/images.txt").write_text("\n".join(lines) + "\n")
    scan = read_scan(d)
    assert [f.file.name for f in scan.frames] == ["000.png", "001.png"]
    assert np.allclose(scan.frames[0].K, [[20, 0, 8.5], [0, 21, 6.25], [0, 0, 1]])
    assert np.allclose(scan.frames[1].K, [[30, 0, 8], [0, 30, 6], [0, 0, 1]])
    for k in range(2):
        assert np.allclose(scan.frames[k].cam_from_world, _expected(k))


def test_colmap_binary_model_and_distortion(tmp_path):
    d = _folder(tmp_path)
    cams = struct.pack("<Q", 1) + struct.pack("<iiQQ", 7, 1, 16, 12) + struct.pack("<4d", 20, 21, 8.5, 6.25)
    (d / "cameras.bin").write_bytes(cams)
    imgs = struct.pack("<Q", 2)
    for k in range(2):
        q, t = _truth(k)
        imgs += struct.pack("<i7di", k + 1, *q, *t, 7) + f"{k:03d}.png".encode() + b"\0"
        imgs += struct.pack("<Q", 1) + struct.pack("<ddq", 1.0, 2.0, -1)
    (d / "images.bin").write_bytes(imgs)
    model = read_colmap_model(d)
    assert [m[0] for m in model] == ["000.png", "001.png"]
    assert np.allclose(model[1][2], _expected(1)) and np.allclose(model[0][1][0], [20, 0, 8.5])
    (d / "cameras.txt").write_text("1 OPENCV 16 12 20 20 8 6 0.1 0 0 0\n")
    (d / "images.txt").write_text("1 1 0 0 0 0 0 0 1 000.png\n\n")
    with pytest.raises(InputFileError, match="distortion"):
        read_colmap_model(d)


def test_frames_json_errors(tmp_path):
    d = _folder(tmp_path)
    good = {"file": "frames/000.png", "K": np.eye(3).tolist(), "cam_from_world": np.eye(4).tolist()}
    (d / "frames.json").write_text(json.dumps({"frames": [good, {"file": "frames/001.png", "K": good["K"]}]}))
    with pytest.raises(InputFileError, match="frame 1 .*has no pose"):
        read_scan(d)
    bad = dict(good, cam_from_world=(2 * np.eye(4)).tolist())
    (d / "frames.json").write_text(json.dumps({"frames": [bad]}))
    with pytest.raises(InputFileError, match="not a rotation"):
        read_scan(d)


def test_depth_png_in_metres(tmp_path):
    import cv2
    cv2.imwrite(str(tmp_path / "d.png"), np.array([[0, 1500], [65535, 2]], np.uint16))
    assert np.allclose(read_depth_png(tmp_path / "d.png", 0.001), [[0, 1.5], [65.535, 0.002]])
    cv2.imwrite(str(tmp_path / "e.png"), np.zeros((2, 2), np.uint8))
    with pytest.raises(InputFileError, match="16-bit"):
        read_depth_png(tmp_path / "e.png", 0.001)


def test_frames_json_pose_names_and_flat_matrices(tmp_path):
    d = _folder(tmp_path)
    M = _expected(1)
    frames = [{"file": "frames/000.png", "K": [20, 0, 8, 0, 20, 6, 0, 0, 1], "world_to_camera": M.ravel().tolist()},
              {"file": "frames/001.png", "K": np.eye(3).tolist(), "camera_to_world": np.linalg.inv(M).tolist()}]
    (d / "frames.json").write_text(json.dumps({"frames": frames}))
    scan = read_scan(d)
    assert np.allclose(scan.frames[0].K, [[20, 0, 8], [0, 20, 6], [0, 0, 1]])
    assert np.allclose(scan.frames[0].cam_from_world, M) and np.allclose(scan.frames[1].cam_from_world, M)
