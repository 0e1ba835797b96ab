"""A bare photo in the studio: estimated once per click at the preview size
(the step ``sunlit insert PHOTO`` runs), clicks converted to the preview
scene's pixels by the SPEC convention, the final run is ``sunlit insert PHOTO``
at full size; the command lines shown make the very requests."""
import shlex
from pathlib import Path

import numpy as np
import pytest

from sunlit.cli import build_parser, insert_request
from sunlit.io.images import write_image
from sunlit.studio.session import Placement, build_request


@pytest.fixture(autouse=True)
def small_previews(monkeypatch):
    """Previews at a long side of 256: the 320 x 240 room is then reduced (scale 0.8)."""
    from sunlit.studio import session
    monkeypatch.setattr(session, "PREVIEW_SIZE", 256)


@pytest.fixture(scope="module")
def room(studio, box_room):
    st, client, info = studio
    write_image(st.root / "room.png", box_room.image)
    rows, cols = np.nonzero(box_room.labels == 0)                      # floor pixels
    k = np.argsort(np.abs(cols - 160) + np.abs(rows - 200))[0]
    return box_room, (float(cols[k]) + 0.3, float(rows[k]) - 0.4)


def test_photo_session_estimates_and_previews(studio, room, plain_request):
    st, client, info = studio
    r, at = room
    s = client.post("/api/open", json={"path": "room.png"}).json()
    assert s["kind"] == "photo" and (s["width"], s["height"]) == (320, 240)
    assert s["preview_scale"] == pytest.approx(0.8)
    assert "camera" in s["estimates"]["photo_only"]["estimated"]
    assert len(s["overlays"]["calibration"]["segments"]) > 5
    job = client.post("/api/preview", json={"session": s["id"], "at": list(at), "height": 0.3}).json()
    assert job["state"] == "done", job
    # the preview scene's pixels: continuous (at + 0.5) * 0.8, back to the CLI's convention
    want = [(v + 0.5) * 0.8 - 0.5 for v in at]
    assert job["record"]["pixel"] == pytest.approx(want, abs=1e-9)
    argv = shlex.split(job["command_line"])
    assert "--scene" in argv and "--max-size" not in argv
    sess = st.session(s["id"])
    out = Path(argv[argv.index("-o") + 1])
    req, argv2 = build_request(sess, Placement(mesh=st.mesh("bunny"), at=at, height=0.3), out, preview=True)
    assert argv2 == argv
    assert plain_request(insert_request(build_parser().parse_args(argv[1:]))) == plain_request(req)
    # a floor click reuses the estimate made when opening; the same click turned too; a click on a wall
    # (off that estimate's floor) or another layout is estimated anew
    assert len(sess.scenes) == 1
    client.post("/api/preview", json={"session": s["id"], "at": list(at), "height": 0.3, "rotate": 30})
    assert len(sess.scenes) == 1
    rows, cols = np.nonzero(r.labels == 4)                       # the back wall
    wall = (float(cols[len(cols) // 2]), float(rows[len(rows) // 2]))
    sess.scene_for(wall, "box")
    assert len(sess.scenes) == 2
    sess.scene_for(at, "ground")
    assert len(sess.scenes) == 3
    sess.scene_for(at, "box")
    assert len(sess.scenes) == 3


def test_final_of_a_photo_is_the_plain_cli_run(studio, room, plain_request):
    st, client, info = studio
    r, at = room
    s = client.post("/api/open", json={"path": "room.png"}).json()
    sess = st.session(s["id"])
    out = sess.folder / "renders" / "final.png"
    p = Placement(mesh=st.mesh("bunny"), at=at, height=0.3, samples=16, blend=True,
                  sun_lines=[[150.25, 60.5, 155.0, 200.75]], wall_lines=[[5, 235, 300, 150]])
    req, argv = build_request(sess, p, out, preview=False)
    assert argv[2] == str(st.root / "room.png") and "--scene" not in argv
    assert argv[argv.index("--at") + 1] == f"{at[0]:.6g},{at[1]:.6g}"          # the photo's own pixels
    assert "--layout" in argv and "--wall-lines" in argv and "--blend" in argv
    assert plain_request(insert_request(build_parser().parse_args(argv[1:]))) == plain_request(req)


def test_wall_lines_on_a_scene_folder_refused(studio):
    st, client, info = studio
    s = client.post("/api/open", json={"path": "demo"}).json()
    r = client.post("/api/preview", json={"session": s["id"], "at": info["pixel"], "wall_lines": [[1, 60, 90, 50]]})
    assert r.status_code == 400 and "wall lines shape the estimated ground layout" in r.json()["error"]
