"""Photo-only mode through the CLI as a user calls it: `sunlit calibrate`,
`sunlit decompose` and `sunlit insert photo.png` on a bare photograph (the
analytic box room, written as an sRGB PNG), and its error messages."""
import json

import numpy as np
import pytest

from sunlit.cli import main
from sunlit.data import bundled_mesh
from sunlit.geometry.directions import angular_error_deg
from sunlit.io.images import write_image
from sunlit.io.scene_folder import load_scene_folder
from sunlit.lighting.sun import reliability

BUNNY = bundled_mesh()


@pytest.fixture(scope="module")
def photo(tmp_path_factory, box_room):
    path = tmp_path_factory.mktemp("photo") / "room.png"
    write_image(path, np.clip(box_room.image, 0, 1))
    return path



def test_calibrate_command(photo, box_room, tmp_path, capsys):
    overlay, folder = tmp_path / "cal.png", tmp_path / "scene"
    assert main(["calibrate", str(photo), "--camera-height", "1.5", "-o", str(overlay),
                 "--scene-out", str(folder)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["fov_deg"] == pytest.approx(62.0, abs=1.5)
    assert angular_error_deg(rec["floor_normal"], box_room.up) < 1.5
    assert rec["focal_evidence"] == "strong" and 0 < rec["focal"]["sigma_log"] <= rec["focal"]["sigma_log_lines"]
    assert rec["focal"]["f_px"] == pytest.approx(rec["camera"]["K"][0][0])
    assert overlay.is_file()
    scene = load_scene_folder(folder)           # a SPEC scene folder another command can use
    assert scene.camera is not None and scene.depth is not None and scene.normal is not None
    m = (scene.depth > 0) & ~box_room.window
    assert np.median(np.abs(scene.depth[m] - box_room.depth[m]) / box_room.depth[m]) < 0.06


def test_decompose_command(photo, tmp_path, capsys):
    out = tmp_path / "layers"
    assert main(["decompose", str(photo), "-o", str(out)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["decomposition"] == "sun_matte"
    scene = load_scene_folder(out)
    for name in ("albedo", "shading", "shading_sun", "shading_env"):
        assert getattr(scene, name) is not None, name
    ok = scene.albedo.max(axis=2) < 0.999
    assert np.allclose((scene.albedo * scene.shading)[ok], scene.image[ok], rtol=2e-2, atol=2e-3)
    assert (out / "decomposition.png").is_file()
    assert rec["sun_fraction"] > 0.02


def test_insert_from_the_photo_alone(photo, box_room, tmp_path, capsys):
    out = tmp_path / "out.png"
    code = main(["insert", str(photo), "--object", str(BUNNY), "--at", "150,200", "--height", "0.3",
                 "--camera-height", "1.5", "--samples", "4", "--max-size", "160", "-o", str(out)])
    assert code == 0, capsys.readouterr().err
    rec = json.loads(out.with_suffix(".json").read_text())
    est = rec["photo_only"]["estimated"]
    assert {"camera", "depth", "normal", "albedo", "shading"} <= set(est)
    assert angular_error_deg(rec["plane_normal"], box_room.up) < 2.5      # calibrated at the 160 px working size
    # the plane point is the floor 1.5 below the camera, seen at the pixel
    assert np.dot(rec["plane_point"], box_room.up) == pytest.approx(-1.5, rel=0.05)
    assert out.is_file() and out.with_suffix(".mask.png").is_file()


def test_sun_from_the_photo_alone(photo, tmp_path, capsys):
    """`sunlit sun PHOTO` completes a bare photo as `sunlit insert PHOTO` does (the same camera, layout and
    layers) and finds the same sun on the clicked surface (one sun per photo); its record says what was
    estimated from the photo."""
    overlay = tmp_path / "sun.png"
    flags = ["--at", "150,200", "--camera-height", "1.5", "--max-size", "160"]
    assert main(["sun", str(photo), *flags, "-o", str(overlay)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert {"camera", "depth", "normal", "albedo", "shading"} <= set(rec["photo_only"]["estimated"])
    assert rec["pixel"] == [150, 200] and overlay.is_file()
    # the confidence is discounted for the calibration's focal spread (sunlit.estimation.photo_only)
    sigma = rec["photo_only"]["calibration"]["focal"]["sigma_log"]
    focal = rec["photo_only"]["sun_confidence_focal"]
    assert focal["factor"] == pytest.approx(np.exp(-0.5 * (200.0 * sigma / 20.0) ** 2))
    # then calibrated per estimator family on the development set (sunlit.lighting.sun.reliability)
    cal = rec["photo_only"]["sun_confidence_calibration"]
    assert cal["raw"] == pytest.approx(focal["confidence_before"] * focal["factor"])
    assert cal["family"] == reliability.family(rec["sun_direction_source"])
    assert rec["sun_confidence"] == pytest.approx(reliability.calibrated(cal["raw"], rec["sun_direction_source"]))
    out = tmp_path / "out.png"
    assert main(["insert", str(photo), "--object", str(BUNNY), "--height", "0.3", "--samples", "1", *flags,
                 "-o", str(out)]) == 0
    inserted = json.loads(out.with_suffix(".json").read_text())
    assert angular_error_deg(rec["sun_direction"], inserted["sun_direction"]) < 0.01
    assert inserted["sun_confidence"] == pytest.approx(rec["sun_confidence"])       # the same discount
    assert rec["sun_direction_source"] == inserted["sun_direction_source"]


def test_sun_needs_a_photo_or_a_scene_and_refuses_what_its_method_ignores(photo, capsys):
    assert main(["sun"]) == 2
    assert "give the photo (IMAGE) or --scene DIR" in _error_line(capsys)
    assert main(["sun", str(photo), "--no-sky-sun"]) == 2
    assert "--method projective ignores it" in _error_line(capsys)


def _error_line(capsys):
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("sunlit: error:")]
    assert len(lines) == 1, err
    return lines[0]


def test_no_lines_says_what_helps(tmp_path, capsys):
    """A photo without straight lines: calibrate says it needs them; insert
    points to what its flags offer (a scene folder or a depth model), never to
    --fov, which does not rescue it (asked again with --fov given)."""
    blank = tmp_path / "blank.png"
    write_image(blank, np.full((90, 120, 3), 0.3, np.float32))
    assert main(["calibrate", str(blank)]) == 2
    assert "straight lines" in _error_line(capsys)
    out = tmp_path / "o.png"
    for extra in ([], ["--fov", "60"]):
        assert main(["insert", str(blank), "--object", str(BUNNY), "--at", "60,80", "--height", "0.3",
                     "-o", str(out), *extra]) == 2
        line = _error_line(capsys)
        assert "--scene DIR" in line and "--fov" not in line
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_pixel_on_an_opening_names_what_helps(photo, box_room, tmp_path, capsys):
    """A click on the window has no depth, so a normal there cannot help (``--plane-normal`` needs a surface
    at the pixel): the message names the geometry's inputs, and with ``--plane-normal`` it is the same."""
    rows, cols = np.nonzero(box_room.window)
    at = f"{int(np.median(cols))},{int(np.median(rows))}"
    out = tmp_path / "o.png"
    for extra in ([], ["--plane-normal", "0,-1,0"]):
        assert main(["insert", str(photo), "--object", str(BUNNY), "--at", at, "--height", "0.3",
                     "-o", str(out), *extra]) == 2
        line = _error_line(capsys)
        assert "no detected surface" in line and "--scene DIR" in line and "--plane-normal" not in line
    assert not out.exists()


def test_exif_focal_length_is_used(box_room, tmp_path, capsys):
    """A JPEG's 35 mm-equivalent focal length fixes the camera (phone photos)."""
    from PIL import Image

    from sunlit.colour import linear_to_srgb
    w, h = box_room.camera.width, box_room.camera.height
    diag = 2 * np.arctan(0.5 * np.hypot(w, h) / box_room.camera.K[0, 0])
    f35 = int(round(0.5 * np.hypot(36, 24) / np.tan(diag / 2)))
    exif = Image.Exif()
    exif.get_ifd(0x8769)[0xA405] = f35
    path = tmp_path / "room.jpg"
    Image.fromarray((linear_to_srgb(np.clip(box_room.image, 0, 1)) * 255).round().astype(np.uint8)).save(
        path, quality=95, exif=exif)
    assert main(["calibrate", str(path)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["focal_source"] == "EXIF focal length"
    assert rec["focal_evidence"] == "given" and rec["focal"]["sigma_log"] == 0.03     # EXIF's rounding
    fov_exif = np.degrees(2 * np.arctan(w / 2 / (0.5 * np.hypot(w, h) / (0.5 * np.hypot(36, 24) / f35))))
    assert rec["fov_deg"] == pytest.approx(fov_exif, abs=1e-6)
    assert rec["fov_deg"] == pytest.approx(62.0, abs=1.5)        # f35 is whole millimetres
    assert angular_error_deg(rec["floor_normal"], box_room.up) < 1.5


def test_ground_layout_depth_closed_form():
    """layout="ground": the centre pixel of a camera pitched down by p at
    height h sees the ground at z-depth h / sin(p); the sky has no depth;
    a click above the horizon is refused with the user's coordinates."""
    from types import SimpleNamespace

    from sunlit.errors import ParameterError
    from sunlit.estimation.photo_only import geometry_step
    from sunlit.geometry.camera import Camera, K_from_fov
    from sunlit.geometry.layout import ground_layout
    from sunlit.geometry.plane import Plane
    from sunlit.options import PhotoOptions
    p, h = np.radians(20.0), 1.5
    up = np.array([0.0, -np.cos(p), -np.sin(p)])          # camera looks down by p
    cam = Camera(K=K_from_fov(81, 61, 60.0), width=81, height=61)
    g = ground_layout(cam, up, h)
    assert g.depth[30, 40] == pytest.approx(h / np.sin(p), rel=1e-3)
    assert g.depth[0, 40] == 0 and g.labels[0, 40] == -1          # above the horizon
    assert np.allclose(g.normal[50, 40], up, atol=1e-6)
    cal = SimpleNamespace(floor_plane=lambda ch: Plane(point=-ch * up, normal=up))
    scene = SimpleNamespace(camera=cam, depth=None, normal=None, scale=0.5)
    rec, labels = geometry_step(scene, cal, (40, 50), PhotoOptions(camera_height=h), "--at 80.5,100.5", "ground")
    assert scene.depth[30, 40] == pytest.approx(h / np.sin(p), rel=1e-3) and labels[50, 40] == 0
    with pytest.raises(ParameterError, match="--at 80.5,0.5 is above the horizon"):
        geometry_step(SimpleNamespace(camera=cam, depth=None, normal=None, scale=0.5), cal, (40, 0),
                      PhotoOptions(camera_height=h), "--at 80.5,0.5", "ground")


def test_ground_layout_with_a_wall_line():
    """A line drawn on the ground where a wall stands, 6 m ahead across the
    view: pixels above it see the wall at z-depth 6 with the normal facing
    the camera; the ground in front keeps its depth."""
    from sunlit.errors import ParameterError
    from sunlit.geometry.camera import Camera, K_from_fov
    from sunlit.geometry.layout import ground_layout
    h, D = 1.5, 6.0
    up = np.array([0.0, -1.0, 0.0])                      # a level camera
    cam = Camera(K=K_from_fov(81, 61, 70.0), width=81, height=61)
    ends = cam.project(np.array([[-2.0, h, D], [2.0, h, D]]))
    g = ground_layout(cam, up, h, wall_lines=[ends])
    assert g.labels[20, 40] == 1 and g.depth[20, 40] == pytest.approx(D, rel=1e-4)
    assert np.allclose(g.normal[20, 40], [0, 0, -1], atol=1e-6)
    assert g.labels[58, 40] == 0 and g.depth[58, 40] < D
    assert g.labels[20, 2] == -1                             # beyond the wall's end: sky
    with pytest.raises(ParameterError, match="above the horizon"):
        ground_layout(cam, up, h, wall_lines=[np.array([[10.0, 5.0], [70.0, 5.0]])])


def test_plane_normal_outdoors_is_the_ground_and_the_horizon():
    """Outdoors a wrong vertical (the camera taken as looking up 29 deg, its horizon below the photo) puts a
    ground click above the horizon; ``--plane-normal`` at the click is the ground's normal, so it replaces the
    up: the horizon crosses the centre column at ``cy - f tan(p)`` and the click's ground lies at z-depth
    ``h / (sin(p) + cos(p) (y - cy) / f)`` for the true pitch p, the frame stays a rotation with the given up
    as its up column."""
    from types import SimpleNamespace

    from sunlit.errors import ParameterError
    from sunlit.estimation.photo_only import geometry_step, ground_up_step
    from sunlit.geometry.camera import Camera, K_from_fov
    from sunlit.geometry.vanishing import Calibration
    from sunlit.options import PhotoOptions

    def pitched(deg):                      # up of a camera looking down by deg (no roll), and its frame
        p = np.radians(deg)
        up = np.array([0.0, -np.cos(p), -np.sin(p)])
        fwd = np.array([0.0, -np.sin(p), np.cos(p)])
        return up, np.stack([np.array([1.0, 0.0, 0.0]), fwd, up], axis=1)

    cam = Camera(K=K_from_fov(160, 120, 60.0), width=160, height=120)
    f, cy, h = cam.K[0, 0], cam.K[1, 2], 1.6
    up_wrong, R_wrong = pitched(-29.0)
    cal = Calibration(camera=cam, rotation=R_wrong, up=up_wrong, up_axis=2, focal_source="--fov", segments=9,
                      inliers=9, inlier_fraction=1.0)
    at = (80, 70)
    with pytest.raises(ParameterError, match="the calibration's vertical is wrong.*--plane-normal"):
        geometry_step(SimpleNamespace(camera=cam, depth=None, normal=None, scale=1.0), cal, at,
                      PhotoOptions(camera_height=h), "--at 80,70", "ground")
    up_true, _ = pitched(8.0)
    new = ground_up_step(cal, cam, at, -up_true)          # the sign is turned to face the camera
    assert np.allclose(new.up, up_true, atol=1e-12) and np.array_equal(cal.up, up_wrong)
    assert np.allclose(new.rotation.T @ new.rotation, np.eye(3), atol=1e-12)
    assert np.linalg.det(new.rotation) == pytest.approx(1.0) and np.allclose(new.rotation[:, 2], up_true)
    hz = new.horizon()
    assert -(hz[0] * cam.K[0, 2] + hz[2]) / hz[1] == pytest.approx(cy - f * np.tan(np.radians(8.0)), abs=1e-6)
    assert "37.0 deg from the vanishing points' up" in new.notes[-1]
    scene = SimpleNamespace(camera=cam, depth=None, normal=None, scale=1.0)
    geometry_step(scene, new, at, PhotoOptions(camera_height=h), "--at 80,70", "ground")
    p = np.radians(8.0)
    y = at[1] + 0.5 - cy                                  # the pixel's centre below the principal point
    assert scene.depth[at[1], at[0]] == pytest.approx(h / (np.sin(p) + np.cos(p) * y / f), rel=1e-4)
