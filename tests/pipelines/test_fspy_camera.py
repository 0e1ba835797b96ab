"""``--camera FILE.fspy`` (calibrate, insert, sun) and ``sunlit calibrate --fspy-out``: a project written
by hand from fSpy's layout (16-byte header, state JSON, image) for the box room's true camera replaces the
automatic calibration; ours written for fSpy reads back to the same camera; bad projects are refused in one
line with nothing written."""
import json
import math
import struct

import numpy as np
import pytest

from sunlit.cli import main
from sunlit.data import bundled_mesh
from sunlit.io.fspy import read_fspy
from sunlit.io.images import write_image

GL_FROM_CV = np.diag([1.0, -1.0, -1.0])


@pytest.fixture(scope="module")
def photo(tmp_path_factory, box_room):
    path = tmp_path_factory.mktemp("photo") / "room.png"
    write_image(path, np.clip(box_room.image, 0, 1))
    return path


def _project(path, box_room, W=320, H=240, height=1.5, image=b"png bytes"):
    """fSpy's project for the box room's camera: world axes (right, forward, up) of the room, the origin on
    the floor below the camera, metres; cameraTransform = camera (OpenGL axes) -> world."""
    R_wc = box_room.rotation                         # world -> OpenCV camera (columns: the world's axes)
    c2w = np.eye(4)
    c2w[:3, :3] = (GL_FROM_CV @ R_wc).T
    c2w[:3, 3] = [0.0, 0.0, height]
    hfov = math.radians(62.0) if W == 320 else math.radians(50.0)
    state = {"calibrationSettingsBase": {"referenceDistanceAxis": "xPositive", "referenceDistance": 2.0,
                                         "referenceDistanceUnit": "Meters"},
             "cameraParameters": {"principalPoint": {"x": 0.0, "y": 0.0}, "cameraTransform": {"rows": c2w.tolist()},
                                  "viewTransform": {"rows": np.linalg.inv(c2w).tolist()},
                                  "horizontalFieldOfView": hfov, "verticalFieldOfView": 0.8,
                                  "relativeFocalLength": 1.0 / math.tan(hfov / 2), "imageWidth": W,
                                  "imageHeight": H}}
    blob = json.dumps(state).encode()
    path.write_bytes(struct.pack("<4sIII", b"fspy", 1, len(blob), len(image)) + blob + image)
    return path


def test_calibrate_takes_the_fspy_camera(photo, box_room, tmp_path, capsys):
    f = _project(tmp_path / "room.fspy", box_room)
    assert main(["calibrate", str(photo), "--camera", str(f)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["focal_source"].startswith("fSpy")
    assert rec["fov_deg"] == pytest.approx(62.0, abs=1e-9)
    assert np.allclose(rec["up"], box_room.up, atol=1e-9)
    assert rec["camera_height"] == pytest.approx(1.5) and \
        rec["camera_height_estimate"]["source"] == "fSpy reference distance"
    # --camera-height still wins over the project's scale
    assert main(["calibrate", str(photo), "--camera", str(f), "--camera-height", "1.2"]) == 0
    assert json.loads(capsys.readouterr().out)["camera_height"] == pytest.approx(1.2)


def test_calibrate_fspy_out_reads_back_and_passes_back(photo, tmp_path, capsys):
    out = tmp_path / "ours.fspy"
    assert main(["calibrate", str(photo), "--camera-height", "1.5", "--fspy-out", str(out)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["fspy"] == str(out)
    fs = read_fspy(out, image_size=(320, 240))
    assert np.allclose(fs.camera.K, rec["camera"]["K"], atol=1e-6)
    assert np.allclose(fs.up, rec["up"], atol=1e-6)
    assert fs.camera_height == pytest.approx(1.5, rel=1e-6)
    assert fs.image == photo.read_bytes()
    # the world origin is on the floor in view, below the middle of the photo
    M = fs.camera.world_to_camera
    o = fs.camera.K @ M[:3, 3]
    assert 0 < o[0] / o[2] < 320 and 120 < o[1] / o[2] < 240
    # and back: the project as --camera gives the same calibration
    assert main(["calibrate", str(photo), "--camera", str(out)]) == 0
    back = json.loads(capsys.readouterr().out)
    assert back["fov_deg"] == pytest.approx(rec["fov_deg"], abs=1e-6)
    assert np.allclose(back["up"], rec["up"], atol=1e-6) and back["camera_height"] == pytest.approx(1.5)


def test_insert_and_sun_take_the_fspy_camera(photo, box_room, tmp_path, capsys):
    f = _project(tmp_path / "room.fspy", box_room)
    out = tmp_path / "out.png"
    # (the box layout fitted to the room's true rotation finds no sunlit floor here; the ground layout does)
    flags = ["--at", "150,200", "--max-size", "160", "--camera", str(f), "--layout", "ground"]
    assert main(["insert", str(photo), "--object", str(bundled_mesh()), "--height", "0.3", "--samples", "1",
                 *flags, "-o", str(out)]) == 0, capsys.readouterr().err
    rec = json.loads(out.with_suffix(".json").read_text())
    cal = rec["photo_only"]["calibration"]
    assert cal["focal_source"].startswith("fSpy") and cal["fov_deg"] == pytest.approx(62.0, abs=1e-6)
    K = np.array(rec["camera_K"])                   # at the 160 px working size
    assert K[0, 0] == pytest.approx(80 / math.tan(math.radians(31.0)), rel=1e-9)
    assert np.dot(rec["plane_point"], box_room.up) == pytest.approx(-1.5, rel=1e-3)   # fSpy's scale
    capsys.readouterr()
    assert main(["sun", str(photo), *flags]) == 0
    srec = json.loads(capsys.readouterr().out)
    assert srec["photo_only"]["calibration"]["focal_source"].startswith("fSpy")


@pytest.mark.parametrize("cmd", ["calibrate", "insert"])
def test_bad_projects_exit_2_in_one_line_and_write_nothing(photo, box_room, tmp_path, capsys, cmd):
    good = _project(tmp_path / "good.fspy", box_room).read_bytes()
    cases = {"corrupt": (good[:-4], "truncated or corrupt"),
             "size": (_project(tmp_path / "big.fspy", box_room, W=640, H=480).read_bytes(),
                      "is for a 640 x 480 image, the photo is 320 x 240")}
    for name, (data, words) in cases.items():
        f = tmp_path / f"{name}.fspy"
        f.write_bytes(data)
        (tmp_path / "out").mkdir(exist_ok=True)
        out = tmp_path / "out" / "o.png"
        argv = (["calibrate", str(photo), "--camera", str(f), "-o", str(out)] if cmd == "calibrate" else
                ["insert", str(photo), "--object", str(bundled_mesh()), "--at", "150,200", "--height", "0.3",
                 "--samples", "1", "--camera", str(f), "-o", str(out)])
        assert main(argv) == 2
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert len(err) == 1 and err[0].startswith("sunlit: error:") and words in err[0], err
        assert not any((tmp_path / "out").iterdir())
        assert f.read_bytes() == data


def test_camera_option_checks(photo, box_room, tmp_path, capsys):
    f = _project(tmp_path / "room.fspy", box_room)
    assert main(["calibrate", str(photo), "--camera", str(f), "--fov", "60"]) == 2
    assert "leave out --fov and --K" in capsys.readouterr().err
    (tmp_path / "camera.json").write_text('{"width": 320, "height": 240, "K": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}')
    assert main(["calibrate", str(photo), "--camera", str(tmp_path / "camera.json")]) == 2
    assert "not an fSpy project" in capsys.readouterr().err
    assert main(["calibrate", str(photo), "--camera", str(f), "--fspy-out", str(tmp_path / "o.json")]) == 2
    assert "ends in .fspy" in capsys.readouterr().err
    exr = tmp_path / "room.exr"
    write_image(exr, np.clip(box_room.image, 0, 1))
    assert main(["calibrate", str(exr), "--fspy-out", str(tmp_path / "o.fspy")]) == 2
    assert "fSpy opens PNG and JPEG photos" in capsys.readouterr().err
    assert not (tmp_path / "o.fspy").exists()
