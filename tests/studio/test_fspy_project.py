"""An fSpy project opened in the studio: the photo it embeds is opened as a bare photo whose camera is
the project's, in the calibration overlay, the estimates and the final render's ``--camera``. The
project is written by hand from fSpy's layout (16-byte header: b"fspy", uint32 LE version 1, the
state JSON's length, the image's length; the state; the photo's file bytes), its camera from fSpy's
definitions (``horizontalFieldOfView`` in radians, ``principalPoint`` in the image plane: centre 0;
``cameraTransform`` camera -> world with an OpenGL camera), never through sunlit's fSpy reader."""
import json
import math
import struct
import time

import cv2
import numpy as np
import pytest

from sunlit.cli import build_parser, insert_request
from sunlit.io.images import write_image
from sunlit.io.scene_folder import load_scene_folder
from sunlit.studio.files import sniff
from sunlit.studio.session import Placement, build_request

GL_FROM_CV = np.diag([1.0, -1.0, -1.0])
W, H, HFOV_DEG = 96, 72, 62.0


def fspy_project(rotation, image: bytes, W=W, H=H, hfov_deg=HFOV_DEG, height=1.5) -> bytes:
    """fSpy's project for a camera ``height`` m above the floor's origin, the world's axes the columns of
    ``rotation`` (world -> OpenCV camera), the principal point at the centre."""
    c2w = np.eye(4)
    c2w[:3, :3] = (GL_FROM_CV @ rotation).T
    c2w[:3, 3] = [0.0, 0.0, height]
    hfov = math.radians(hfov_deg)
    state = {"calibrationSettingsBase": {"referenceDistanceAxis": "xPositive", "referenceDistance": 1.0,
                                         "referenceDistanceUnit": "Meters"},
             "cameraParameters": {"principalPoint": {"x": 0.0, "y": 0.0}, "cameraTransform": {"rows": c2w.tolist()},
                                  "viewTransform": {"rows": np.linalg.inv(c2w).tolist()},
                                  "horizontalFieldOfView": hfov, "verticalFieldOfView": 2 * math.atan(
                                      math.tan(hfov / 2) * H / W),
                                  "relativeFocalLength": 1.0 / math.tan(hfov / 2), "imageWidth": W,
                                  "imageHeight": H}}
    blob = json.dumps(state).encode()
    return struct.pack("<4sIII", b"fspy", 1, len(blob), len(image)) + blob + image


@pytest.fixture(scope="module")
def room(box_room, tmp_path_factory):
    """The box room reduced to 96 x 72 (x 0.3: its camera's field of view unchanged, the principal point
    at the centre) as PNG bytes, and its fSpy project."""
    img = cv2.resize(np.clip(box_room.image, 0, 1), (W, H), interpolation=cv2.INTER_AREA)
    png = tmp_path_factory.mktemp("fspy-photo") / "room.png"
    write_image(png, img)
    data = png.read_bytes()
    return data, fspy_project(box_room.rotation, data)


def _sessions(st):
    d = st.out / "sessions"
    return sorted(d.iterdir()) if d.is_dir() else []


def test_sniff_knows_fspy(room):
    assert sniff(room[1][:64]) == ".fspy"


def test_open_fspy_uses_its_camera_everywhere(studio, room, plain_request):
    st, client, info = studio
    photo, project = room
    (st.root / "room.fspy").write_bytes(project)
    r = client.post("/api/open", json={"path": "room.fspy"})
    assert r.status_code == 200, r.text
    s = r.json()
    assert s["kind"] == "photo" and (s["width"], s["height"]) == (W, H)
    assert s["camera"] == str(st.root / "room.fspy")
    cal = s["overlays"]["calibration"]
    assert cal["fov_deg"] == pytest.approx(HFOV_DEG, abs=1e-6)
    assert cal["focal_source"].startswith("fSpy")
    sess = st.session(s["id"])
    assert sess.photo.parent == sess.folder and sess.photo.read_bytes() == photo    # the embedded file, unchanged
    # the estimate previews insert into has fSpy's camera: f = (W/2) / tan(hfov/2), principal point the centre
    f = (W / 2) / math.tan(math.radians(HFOV_DEG) / 2)
    K = load_scene_folder(sess.preview_scene).camera.K
    assert np.allclose(K, [[f, 0, W / 2], [0, f, H / 2], [0, 0, 1]], atol=1e-6)
    # the final render: the embedded photo with --camera the project, the request the command line makes
    at = (48.0, 63.0)                          # the studio's default pixel: its first estimate is reused
    out = sess.folder / "renders" / "final.png"
    req, argv = build_request(sess, Placement(mesh=st.mesh("bunny"), at=at, height=0.3), out, preview=False)
    assert argv[2] == str(sess.photo) and "--scene" not in argv
    assert argv[argv.index("--camera") + 1] == str(st.root / "room.fspy")
    assert req.photo.camera == st.root / "room.fspy" and req.image == sess.photo
    assert plain_request(insert_request(build_parser().parse_args(argv[1:]))) == plain_request(req)
    # a preview inserts into that estimate (its camera.json is fSpy's): no second camera on its line
    req, argv = build_request(sess, Placement(mesh=st.mesh("bunny"), at=at, height=0.3), out, preview=True)
    assert "--camera" not in argv and req.photo.camera is None
    assert np.allclose(load_scene_folder(argv[argv.index("--scene") + 1]).camera.K, K, atol=1e-6)
    assert len(sess.scenes) == 1


@pytest.mark.parametrize("damage", ["truncated", "not-fspy-json", "photo-not-png", "other-size"])
def test_corrupt_fspy_refused_in_one_line_leaving_nothing(studio, room, damage, box_room):
    st, client, info = studio
    photo, project = room
    bad = {"truncated": project[:-10],
           "not-fspy-json": struct.pack("<4sIII", b"fspy", 1, 5, len(photo)) + b"{oops" + photo,
           "photo-not-png": fspy_project(box_room.rotation, b"GIF89a" + bytes(100)),
           "other-size": fspy_project(box_room.rotation, photo, W=100, H=75)}[damage]
    (st.root / "bad.fspy").write_bytes(bad)
    before, uploads = _sessions(st), sorted(st.uploads.iterdir()) if st.uploads.is_dir() else []
    r = client.post("/api/open", json={"path": "bad.fspy"})
    assert 400 <= r.status_code < 500, r.text
    msg = r.json()["error"]
    assert "\n" not in msg and msg.startswith("bad.fspy: ") and "Traceback" not in msg
    r = client.post("/api/upload", files={"file": ("bad.fspy", bad, "application/octet-stream")})
    assert r.status_code == 415, r.text
    assert "\n" not in r.json()["error"]
    assert _sessions(st) == before and sorted(st.uploads.iterdir()) == uploads


def test_fspy_camera_below_the_floor_refused_leaving_nothing(studio, room, box_room):
    st, client, info = studio
    (st.root / "under.fspy").write_bytes(fspy_project(box_room.rotation, room[0], height=-1.5))
    before = _sessions(st)
    r = client.post("/api/open", json={"path": "under.fspy"})
    assert r.status_code == 400 and "not above it" in r.json()["error"] and "\n" not in r.json()["error"]
    assert _sessions(st) == before


def test_fspy_outside_the_root_refused(studio, room, tmp_path):
    st, client, info = studio
    outside = tmp_path / "elsewhere.fspy"
    outside.write_bytes(room[1])
    before = _sessions(st)
    r = client.post("/api/open", json={"path": str(outside)})
    assert r.status_code == 403 and "outside the studio's folder" in r.json()["error"]
    link = st.root / "link.fspy"
    link.symlink_to(outside)
    try:
        r = client.post("/api/open", json={"path": "link.fspy"})
        assert r.status_code == 403
    finally:
        link.unlink()
    assert _sessions(st) == before


def test_fspy_upload_opens_with_its_camera(studio, room):
    st, client, info = studio
    r = client.post("/api/upload", files={"file": ("room.fspy", room[1], "application/octet-stream")})
    assert r.status_code == 200, r.text
    up = r.json()
    assert up["kind"] == "photo" and up["path"].endswith(".fspy")
    assert [p.name for p in st.uploads.iterdir() if p.name.startswith(".")] == []
    s = client.post("/api/open", json={"path": up["path"]}).json()
    assert s["overlays"]["calibration"]["fov_deg"] == pytest.approx(HFOV_DEG, abs=1e-6)
    assert "room.fspy" in client.get("/api/list").json()["photos"]


def test_final_render_of_fspy_runs_with_its_camera(studio, room):
    st, client, info = studio
    (st.root / "room.fspy").write_bytes(room[1])
    s = client.post("/api/open", json={"path": "room.fspy"}).json()
    j = client.post("/api/render", json={"session": s["id"], "at": [48, 63], "height": 0.3, "samples": 4,
                                         "sun_dir": [0.3, -0.8, 0.5]}).json()
    for _ in range(600):
        j = client.get(f"/api/jobs/{j['id']}").json()
        if j["state"] in ("done", "error", "cancelled"):
            break
        time.sleep(0.2)
    assert j["state"] == "done", j
    cal = j["record"]["photo_only"]["calibration"]
    assert cal["focal_source"].startswith("fSpy") and cal["fov_deg"] == pytest.approx(HFOV_DEG, abs=1e-6)
    assert f"--camera {st.root / 'room.fspy'}" in j["command_line"]
