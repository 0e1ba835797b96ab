"""The studio's endpoints through FastAPI's test client, with real renders: the
preview is ``sunlit insert`` (its command line replays it to the same pixels),
the final render reports its samples, is queued behind others and can be
cancelled with nothing left behind."""
import json
import shlex
import time
from pathlib import Path

import numpy as np
import pytest

from sunlit.cli import build_parser, insert_request
from sunlit.io.images import read_image, read_mask
from sunlit.studio.session import Placement, build_request


def _open(client):
    r = client.post("/api/open", json={"path": "demo"})
    assert r.status_code == 200, r.text
    return r.json()


def test_open_gives_overlays_in_photo_coordinates(studio):
    st, client, info = studio
    s = _open(client)
    assert (s["width"], s["height"]) == (96, 72) and s["kind"] == "scene"
    ov = s["overlays"]
    cal = ov["calibration"]
    assert cal["focal_source"] == "camera.json" and len(cal["segments"]) > 5
    pts = np.array([seg[:4] for seg in cal["segments"]])
    assert pts.min() >= -1 and pts[:, [0, 2]].max() <= 97 and pts[:, [1, 3]].max() <= 73
    # the demo's lighting.json sun, drawn from the plane point upwards in the image (the sun is above)
    assert ov["sun"]["source"] == "lighting.json"
    a = ov["sun"]["arrow"]
    assert a[3] < a[1]
    for name in (cal["layout"], ov["sun"]["sunlit"], ov["matte"]["image"]):
        r = client.get(f"/api/session/{s['id']}/{name}")
        assert r.status_code == 200 and r.content[:4] == b"\x89PNG"


def test_preview_is_the_cli_run_it_shows(studio, tmp_path, plain_request):
    st, client, info = studio
    s = _open(client)
    at = [info["pixel"][0] + 0.37, info["pixel"][1] - 0.21]          # sub-pixel
    r = client.post("/api/preview", json={"session": s["id"], "at": at, "height": 0.45, "mesh": "bunny"})
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["state"] == "done" and job["kind"] == "preview"
    assert job["record"]["pixel"] == pytest.approx(at)
    comp = read_image(st.out / job["files"]["composite"].removeprefix("/api/files/"))
    photo = read_image(st.root / "demo" / "image.png")
    mask = read_mask(st.out / job["files"]["mask"].removeprefix("/api/files/")) > 0.5
    assert mask.sum() > 10
    assert np.abs(comp - photo)[mask].mean() > 0.02              # the object is there
    # the command line shown makes the same request, and replays to the same pixels
    argv = shlex.split(job["command_line"])
    assert argv[:2] == ["sunlit", "insert"]
    out = tmp_path / "replay.png"
    argv[argv.index("-o") + 1] = str(out)
    args = build_parser().parse_args(argv[1:])
    sess = st.session(s["id"])
    req, _ = build_request(sess, Placement(mesh=st.mesh("bunny"), at=tuple(at), height=0.45), out, preview=True)
    assert plain_request(insert_request(args)) == plain_request(req)
    from sunlit.cli import main
    assert main(argv[1:]) == 0
    again = read_image(out)
    assert np.abs(again - comp).max() <= 1.5 / 255
    rec = json.loads(out.with_suffix(".json").read_text())
    assert rec["pixel"] == job["record"]["pixel"]


def test_sun_line_sets_the_sun_and_reaches_the_render(studio):
    st, client, info = studio
    s = _open(client)
    r = client.post("/api/sun", json={"session": s["id"], "lines": [[40.2, 20.7, 44.5, 60.1]]})
    assert r.status_code == 200, r.text
    sun = r.json()
    assert sun["source"] == "--sun-lines" and abs(np.linalg.norm(sun["direction"]) - 1) < 1e-9
    r = client.post("/api/preview", json={"session": s["id"], "at": info["pixel"], "height": 0.3,
                                          "sun_lines": [[40.2, 20.7, 44.5, 60.1]]})
    job = r.json()
    assert r.status_code == 200, job
    assert job["record"]["sun_direction_source"] == "--sun-lines"
    assert np.allclose(job["record"]["sun_direction"], sun["direction"], atol=1e-9)
    assert "--sun-lines 40.2,20.7,44.5,60.1" in job["command_line"]
    # a line whose sun lies below the plane is refused with the pipeline's one-line reason
    r = client.post("/api/preview", json={"session": s["id"], "at": info["pixel"], "height": 0.3,
                                          "sun_lines": [[44.5, 60.1, 40.2, 20.7]]})
    assert r.status_code == 400 and "below the proxy plane" in r.json()["error"]


def test_final_render_progress_blend_and_downloads(studio):
    st, client, info = studio
    s = _open(client)
    r = client.post("/api/render", json={"session": s["id"], "at": info["pixel"], "height": 0.45, "samples": 6,
                                         "blend": True})
    assert r.status_code == 200, r.text
    jid = r.json()["id"]
    seen = set()
    for _ in range(600):
        j = client.get(f"/api/jobs/{jid}").json()
        seen.add(j["state"])
        if j["state"] in ("done", "error", "cancelled"):
            break
        time.sleep(0.1)
    assert j["state"] == "done", j
    assert j["samples_total"] == 6 and j["samples_done"] == 6
    assert set(j["files"]) >= {"composite", "mask", "json", "blend"}
    for k, url in j["files"].items():
        got = client.get(url)
        assert got.status_code == 200 and len(got.content) > 100, k
    assert "--blend" in j["command_line"] and "--samples 6" in j["command_line"]
    # the record's run is the line the page shows (the request the studio ran is the one it makes)
    run = json.loads(client.get(j["files"]["json"]).content)["run"]
    assert run["called_as"] == "studio" and run["call"] is None
    assert run["command_line"] == shlex.split(j["command_line"])


def test_cancel_a_running_render_leaves_nothing(studio):
    st, client, info = studio
    s = _open(client)
    first = client.post("/api/render", json={"session": s["id"], "at": info["pixel"], "height": 0.45,
                                             "samples": 4000, "blend": True}).json()
    second = client.post("/api/render", json={"session": s["id"], "at": info["pixel"], "height": 0.45,
                                              "samples": 4}).json()
    assert second["state"] == "queued" and second["queue_position"] >= 1       # one render at a time
    for _ in range(600):
        j = client.get(f"/api/jobs/{first['id']}").json()
        if j["state"] == "running" and j["samples_done"] > 0:
            break
        time.sleep(0.1)
    assert j["samples_done"] > 0 and j["eta_s"] is not None and j["eta_s"] > 0
    r = client.post(f"/api/jobs/{first['id']}/cancel")
    assert r.json()["state"] == "cancelled"
    job = st.queue.get(first["id"])
    assert not list(job.output.parent.glob(f"{job.output.stem}*"))           # no half-written outputs
    for _ in range(600):                   # the queue goes on with a fresh worker
        j = client.get(f"/api/jobs/{second['id']}").json()
        if j["state"] in ("done", "error"):
            break
        time.sleep(0.1)
    assert j["state"] == "done"


def test_bad_input_is_a_one_line_4xx(studio):
    st, client, info = studio
    s = _open(client)
    r = client.post("/api/preview", json={"session": s["id"], "at": [1e6, 3], "height": 0.3})
    assert r.status_code == 400 and "outside the 96x72 photo" in r.json()["error"]
    r = client.post("/api/preview", json={"session": s["id"], "at": [10, 10], "height": -1})
    assert r.status_code == 400 and "--height" in r.json()["error"]
    r = client.post("/api/preview", json={"session": "nope", "at": [10, 10]})
    assert r.status_code == 404
    r = client.post("/api/preview", json={"session": s["id"]})
    assert r.status_code == 422 and r.json()["error"].startswith("malformed request: at")
    r = client.post("/api/open", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "Traceback" not in r.text
    r = client.get("/api/nothing-here")
    assert r.status_code == 404 and "error" in r.json()


def test_outdoor_preview_with_scribbles_and_lines(studio, plain_request):
    """The outdoor method's interactions: sunlit / shadow scribbles uploaded as the canvas sends them
    (strokes on transparent), the two sun lines; the run writes its envmap and matte, and its command
    line names the scribbles the server stored."""
    import base64

    import cv2
    st, client, info = studio
    s = _open(client)
    H, W = s["height"], s["width"]
    sun = np.zeros((H, W, 4), np.uint8)
    cv2.line(sun, (5, 65), (30, 65), (255, 255, 255, 255), 3)
    shadow = np.zeros((H, W, 4), np.uint8)
    cv2.line(shadow, (55, 45), (70, 60), (255, 255, 255, 255), 3)
    names = {}
    for kind, img in (("sun_scribbles", sun), ("shadow_scribbles", shadow)):
        data = "data:image/png;base64," + base64.b64encode(cv2.imencode(".png", img)[1]).decode()
        r = client.post("/api/drawing", json={"session": s["id"], "kind": kind, "png": data})
        assert r.status_code == 200, r.text
        names[kind] = r.json()["name"]
    body = {"session": s["id"], "at": info["pixel"], "height": 0.3, "method": "outdoor", "drawings": names}
    r = client.post("/api/preview", json=body)
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["record"]["method"] == "outdoor" and {"envmap", "matte"} <= set(job["files"])
    argv = shlex.split(job["command_line"])
    assert argv[argv.index("--method") + 1] == "outdoor"
    stored = Path(argv[argv.index("--sun-scribbles") + 1])
    marks = cv2.imread(str(stored), cv2.IMREAD_UNCHANGED)
    assert marks.shape[:2] == (H, W) and marks[65, 10].max() == 255 and marks[10, 10].max() == 0
    # the matte the scribbles gave: the sunlit scribble's pixels are sunlit
    matte = read_mask(st.out / job["files"]["matte"].removeprefix("/api/files/"))
    assert matte[65, 10:25].mean() > 0.5
    args = build_parser().parse_args(argv[1:])
    sess = st.session(s["id"])
    req, _ = build_request(sess, Placement(mesh=st.mesh("bunny"), at=tuple(info["pixel"]), height=0.3,
                                           method="outdoor", sun_scribbles=sess.folder / names["sun_scribbles"],
                                           shadow_scribbles=sess.folder / names["shadow_scribbles"]),
                           Path(argv[argv.index("-o") + 1]), preview=True)
    assert plain_request(insert_request(args)) == plain_request(req)


def test_listing_names_photos_scenes_meshes_and_the_initial_one(studio):
    st, client, info = studio
    (st.root / "meshes" / "cube.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    hidden = st.root / ".cache" / "demo-512"          # where the walk does not look (as the demo under --out)
    hidden.mkdir(parents=True, exist_ok=True)
    (hidden / "camera.json").write_text("{}")
    saved = st.initial
    try:
        st.initial = ".cache/demo-512"
        listing = client.get("/api/list").json()
    finally:
        st.initial = saved
    assert listing["scenes"][0] == ".cache/demo-512"            # the initial folder is offered first
    assert client.get("/api/list").json()["scenes"].count(".cache/demo-512") == 0
    assert "demo" in listing["scenes"] and "meshes/cube.obj" in listing["meshes"]
    assert listing["bundled_meshes"] == ["bunny", "suzanne"]
    assert not any(p.startswith("demo/") for p in listing["photos"])      # a scene folder's image is not a photo
