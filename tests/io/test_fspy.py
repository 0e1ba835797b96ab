"""fSpy project files, tested from fSpy's own definition (its project file layout and solver, described in
sunlit/io/fspy.py; nothing here calls sunlit's camera code to get the expected numbers):

- the 16-byte header (b"fspy", uint32 LE version 1, JSON length, image length), the state JSON, the image;
- ``principalPoint`` in fSpy's image-plane frame (centre 0, y up, half the longer side = 1);
- ``horizontalFieldOfView`` = 2 atan(d / (2 f_rel)), d = 2 for a wide image, 2 W/H for a tall one;
- ``cameraTransform`` camera -> world with an OpenGL camera (y up, looking down -z); fSpy projects a
  world point with the projection [[s, 0, -pp.x], [0, s, -pp.y], [0, 0, -1]], s = 1 / tan(hfov / 2),
  onto the image plane (a wide image's);
- opening a project, fSpy re-solves the camera from its control points (2 vanishing points: the focal
  length from f^2 = |Fv Puv| |Fu Puv| - |P Puv|^2, the rotation's columns (Fu - P, -f), (Fv - P, -f)).
"""
import json
import math
import struct

import numpy as np
import pytest

from sunlit.errors import InputFileError
from sunlit.io.fspy import read_fspy, write_fspy


def _look_at(C, target, up=(0.0, 0.0, 1.0)):
    """An OpenGL camera -> world 4x4 at C looking at target (columns: right, up, back)."""
    C, target, up = (np.asarray(v, float) for v in (C, target, up))
    back = (C - target) / np.linalg.norm(C - target)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    M = np.eye(4)
    M[:3, :3] = np.stack([right, np.cross(back, right), back], axis=1)
    M[:3, 3] = C
    return M


def _project_fspy(c2w, hfov, pp, W, H, X):
    """fSpy's projection of world point X, then its image plane -> relative -> pixels (wide image)."""
    v = np.linalg.inv(c2w) @ np.append(X, 1.0)
    s = 1.0 / math.tan(hfov / 2)
    x_ip = (s * v[0] - pp[0] * v[2]) / -v[2]
    y_ip = (s * v[1] - pp[1] * v[2]) / -v[2]
    aspect = W / H
    return np.array([0.5 * (x_ip + 1) * W, 0.5 * (-y_ip * aspect + 1) * H])


def _project_spec(cam, X):
    x = cam.K @ (cam.world_to_camera[:3, :3] @ X + cam.world_to_camera[:3, 3])
    return x[:2] / x[2]


def _state(W, H, hfov, pp, c2w, unit="Meters", axis="xPositive"):
    aspect = W / H
    d = 2.0 if aspect >= 1 else 2.0 * aspect
    f_rel = d / (2 * math.tan(hfov / 2))
    return {"calibrationSettingsBase": {"referenceDistanceAxis": axis, "referenceDistance": 1.0,
                                        "referenceDistanceUnit": unit},
            "cameraParameters": {"principalPoint": {"x": pp[0], "y": pp[1]},
                                 "cameraTransform": {"rows": c2w.tolist()},
                                 "viewTransform": {"rows": np.linalg.inv(c2w).tolist()},
                                 "horizontalFieldOfView": hfov, "verticalFieldOfView": 0.0,
                                 "relativeFocalLength": f_rel, "imageWidth": W, "imageHeight": H}}


def _fspy_file(path, state, image=b"\x89PNG fake image bytes", version=1, magic=b"fspy"):
    blob = json.dumps(state).encode()
    path.write_bytes(struct.pack("<4sIII", magic, version, len(blob), len(image)) + blob + image)
    return path


C = np.array([1.2, -3.5, 1.6])
C2W = _look_at(C, [0.3, 0.5, 0.2])


def test_reads_focal_principal_point_and_rotation_of_a_hand_made_project(tmp_path):
    W, H, hfov, pp = 640, 480, math.radians(62.0), (0.06, -0.035)
    f = _fspy_file(tmp_path / "room.fspy", _state(W, H, hfov, pp, C2W))
    fs = read_fspy(f, image_size=(W, H))
    K = fs.camera.K
    assert K[0, 0] == pytest.approx(320 / math.tan(hfov / 2)) and K[1, 1] == pytest.approx(K[0, 0])
    assert K[0, 2] == pytest.approx(320 + 0.06 * 320) and K[1, 2] == pytest.approx(240 + 0.035 * 320)
    # world points project where fSpy's own projection puts them
    rng = np.random.default_rng(1)
    for X in rng.uniform([-1, -1, 0], [1.5, 2, 1.2], size=(10, 3)):
        assert np.allclose(_project_spec(fs.camera, X), _project_fspy(C2W, hfov, pp, W, H, X), atol=1e-6)
    # OpenCV camera axes: the camera centre and its looking direction
    R, t = fs.camera.world_to_camera[:3, :3], fs.camera.world_to_camera[:3, 3]
    assert np.allclose(-R.T @ t, C) and np.allclose(R.T @ [0, 0, 1], -C2W[:3, 2])
    assert fs.metres_per_unit == 1.0 and fs.camera_height == pytest.approx(1.6)
    assert np.allclose(fs.up, R @ [0, 0, 1])
    assert fs.image == b"\x89PNG fake image bytes"


def test_tall_image_and_units(tmp_path):
    """A tall image: the image plane's unit is half the height; the translation in centimetres."""
    W, H, hfov, pp = 300, 400, math.radians(48.0), (-0.05, 0.1)
    f = _fspy_file(tmp_path / "tall.fspy", _state(W, H, hfov, pp, C2W, unit="Centimeters"))
    fs = read_fspy(f)
    K = fs.camera.K
    assert K[0, 0] == pytest.approx(150 / math.tan(hfov / 2))
    # relativeFocalLength is f in image-plane units (H / 2 here)
    assert K[0, 0] == pytest.approx(_state(W, H, hfov, pp, C2W)["cameraParameters"]["relativeFocalLength"] * 200)
    assert K[0, 2] == pytest.approx(150 - 0.05 * 200) and K[1, 2] == pytest.approx(200 - 0.1 * 200)
    assert fs.metres_per_unit == 0.01 and fs.camera_height == pytest.approx(0.016)
    assert np.allclose(-fs.camera.world_to_camera[:3, :3].T @ fs.camera.world_to_camera[:3, 3], C * 0.01)


def test_no_reference_distance_means_no_scale(tmp_path):
    f = _fspy_file(tmp_path / "a.fspy", _state(640, 480, 1.0, (0, 0), C2W, axis=None))
    fs = read_fspy(f)
    assert fs.metres_per_unit is None and fs.camera_height is None


def _solve_2vp(state):
    """fSpy's 2-vanishing-point solve of a project's control points (relative coordinates -> image plane;
    f from the two vanishing points and the principal point; the rotation from their directions; the
    axes as the project assigns them). Returns (f_rel, pp, world -> OpenGL camera rotation)."""
    cp, cp2 = state["controlPointsStateBase"], state["controlPointsState2VP"]
    W, H = state["cameraParameters"]["imageWidth"], state["cameraParameters"]["imageHeight"]
    a = W / H

    def plane(p):
        return np.array([-1 + 2 * p["x"], (1 - 2 * p["y"]) / a]) if a > 1 else \
            np.array([(-1 + 2 * p["x"]) * a, 1 - 2 * p["y"]])

    def vp(ctrl):
        (p1, p2), (p3, p4) = [[plane(p) for p in seg] for seg in ctrl["lineSegments"]]
        l1, l2 = np.cross([*p1, 1], [*p2, 1]), np.cross([*p3, 1], [*p4, 1])
        x = np.cross(l1, l2)
        return x[:2] / x[2]
    Fu, Fv, P = vp(cp["firstVanishingPoint"]), vp(cp2["secondVanishingPoint"]), plane(cp["principalPoint"])
    d = (Fu - Fv) / np.linalg.norm(Fu - Fv)
    Puv = Fv + d * np.dot(d, P - Fv)
    f = math.sqrt(np.linalg.norm(Fv - Puv) * np.linalg.norm(Fu - Puv) - np.linalg.norm(P - Puv) ** 2)
    u = np.array([*(Fu - P), -f])
    v = np.array([*(Fv - P), -f])
    u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
    Mc = np.stack([u, v, np.cross(u, v)], axis=1)
    axes = {"xPositive": [1, 0, 0], "xNegative": [-1, 0, 0], "yPositive": [0, 1, 0], "yNegative": [0, -1, 0]}
    base = state["calibrationSettingsBase"]
    r1, r2 = np.array(axes[base["firstVanishingPointAxis"]]), np.array(axes[base["secondVanishingPointAxis"]])
    A = np.stack([r1, r2, np.cross(r1, r2)])
    return f, P, Mc @ A


def _our_camera():
    from sunlit.geometry.camera import Camera
    W, H = 400, 300
    K = np.array([[360.0, 0, 212.5], [0, 360.0, 141.0], [0, 0, 1]])
    w2c_gl = np.linalg.inv(_look_at([1.5, -2.5, 1.4], [0.2, 0.4, 0.0]))
    M = np.diag([1.0, -1.0, -1.0, 1.0]) @ w2c_gl           # OpenCV camera axes
    return Camera(K=K, width=W, height=H, world_to_camera=M)


def test_round_trip_and_fspys_own_solve_of_the_written_control_points(tmp_path):
    cam = _our_camera()
    out = tmp_path / "ours.fspy"
    photo = b"\xff\xd8 jpeg bytes \xff\xd9"
    write_fspy(out, cam, photo)
    data = out.read_bytes()
    magic, version, n_json, n_img = struct.unpack_from("<4sIII", data)
    assert (magic, version) == (b"fspy", 1) and 16 + n_json + n_img == len(data) and data[-n_img:] == photo
    state = json.loads(data[16:16 + n_json])
    fs = read_fspy(out, image_size=(400, 300))
    assert np.allclose(fs.camera.K, cam.K, atol=1e-9)
    assert np.allclose(fs.camera.world_to_camera, cam.world_to_camera, atol=1e-9)
    assert fs.camera_height == pytest.approx(1.4) and fs.image == photo
    # fSpy re-solves the camera from the control points when it opens the project: the same camera
    f, P, R_gl = _solve_2vp(state)
    s = 200.0
    assert f * s == pytest.approx(360.0, rel=1e-6)
    assert np.allclose([200 + P[0] * s, 150 - P[1] * s], [212.5, 141.0], atol=1e-6)
    assert np.allclose(R_gl, np.diag([1.0, -1.0, -1.0]) @ cam.world_to_camera[:3, :3], atol=1e-6)
    # the origin control point is where the world origin is seen; the reference handle 1 m along +X
    cp = state["controlPointsStateBase"]
    o = _project_spec(cam, np.zeros(3))
    assert np.allclose([cp["origin"]["x"] * 400, cp["origin"]["y"] * 300], o, atol=1e-6)
    x1 = _project_spec(cam, np.array([1.0, 0, 0]))
    off = np.linalg.norm([x1[0] / 400 - cp["origin"]["x"], x1[1] / 300 - cp["origin"]["y"]])
    assert abs(cp["referenceDistanceHandleOffsets"][1]) == pytest.approx(off, rel=1e-6)
    base = state["calibrationSettingsBase"]
    sign = {"P": 1, "N": -1}
    third = sign[base["firstVanishingPointAxis"][1]] * sign[base["secondVanishingPointAxis"][1]]
    assert state["cameraParameters"]["vanishingPointAxes"][2] == ("zPositive" if third > 0 else "zNegative")
    assert (base["referenceDistanceAxis"], base["referenceDistance"], base["referenceDistanceUnit"]) == \
        ("xPositive", 1.0, "Meters")


@pytest.mark.parametrize("mangle, words", [
    (lambda b: b"fspz" + b[4:], "not an fSpy project"),
    (lambda b: b[:4] + struct.pack("<I", 2) + b[8:], "version 2"),
    (lambda b: b[:-3], "truncated or corrupt"),
    (lambda b: b[:10], "shorter than"),
    (lambda b: b[:16] + b"[" + b[17:], "not JSON"),
])
def test_corrupt_projects_are_refused(tmp_path, mangle, words):
    good = _fspy_file(tmp_path / "g.fspy", _state(640, 480, 1.0, (0, 0), C2W)).read_bytes()
    bad = tmp_path / "bad.fspy"
    bad.write_bytes(mangle(good))
    with pytest.raises(InputFileError, match=words):
        read_fspy(bad)


def test_unsolved_or_other_size_projects_are_refused(tmp_path):
    st = _state(640, 480, 1.0, (0, 0), C2W)
    st["cameraParameters"] = None
    with pytest.raises(InputFileError, match="no solved camera"):
        read_fspy(_fspy_file(tmp_path / "u.fspy", st))
    with pytest.raises(InputFileError, match="640 x 480 image, the photo is 320 x 240"):
        read_fspy(_fspy_file(tmp_path / "s.fspy", _state(640, 480, 1.0, (0, 0), C2W)), image_size=(320, 240))
    st = _state(640, 480, 1.0, (0, 0), C2W)
    st["cameraParameters"]["viewTransform"]["rows"][0][3] += 1.0
    with pytest.raises(InputFileError, match="not the inverse"):
        read_fspy(_fspy_file(tmp_path / "v.fspy", st))
