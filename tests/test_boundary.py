"""The boundary holds: every kind of bad input, output, signal and resource
problem ends in one line ``sunlit: error: ...`` naming the flag or file,
exit status 2 (130 / 143 for Ctrl-C / SIGTERM), and no output or temporary
file left behind. One test per class of the core-hardening issue."""
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sunlit.cli import main
from sunlit.data import bundled_mesh
from sunlit.io.images import read_image, write_exr, write_image

BUNNY = bundled_mesh()
SUNLIT = [sys.executable, "-m", "sunlit"]


def _one_error(capsys, argv, *words, code=2, chatter=False):
    """Exit ``code`` with one error line (the last; with ``chatter`` progress
    lines may come before it) holding ``words``."""
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    errors = [ln for ln in lines if "error:" in ln]
    assert rc == code, err
    assert len(errors) == 1 and lines[-1].startswith("sunlit: error:"), err
    assert chatter or len(lines) == 1, err
    for w in words:
        assert w in lines[-1], lines[-1]
    return lines[-1]


def _no_outputs(folder: Path, stem="out"):
    left = [p.name for p in folder.iterdir() if p.name.startswith(stem) or ".tmp-" in p.name]
    assert not left, left


def _insert(scene, out, *extra, at="16,20"):
    return ["insert", "--scene", str(scene), "--object", str(BUNNY), "--at", at, "--height", "0.3",
            "--samples", "1", "-o", str(out), *extra]


# --- numbers in flags: non-finite or out of range ---------------------------------------------------

@pytest.mark.parametrize("flag, value", [
    ("--at", "nan,20"), ("--at", "16,inf"), ("--at", "1e400,3"), ("--rotate", "nan"), ("--rotate", "-inf"),
    ("--samples", "0"), ("--samples", "-3"), ("--samples", "100000000"), ("--seed", "-1"),
    ("--seed", "99999999999"), ("--K", "nan,30,16,12"), ("--K", "0,30,16,12"), ("--K", "30,30,inf,12"),
    ("--specular-exponent", "nan"), ("--specular-exponent", "-2"), ("--height", "inf"), ("--max-size", "3"),
    ("--camera-height", "nan"), ("--fov", "0"), ("--fov", "inf"), ("--min-inv-rho", "nan"),
    ("--sun-dir", "0,0,0"), ("--sun-dir", "nan,1,0"), ("--plane-normal", "inf,0,0"), ("--roughness", "nan"),
    ("--metallic", "2"), ("--albedo", "nan,0.5,0.5"),
])
def test_numeric_flags_are_checked(capsys, floor_scene, tmp_path, flag, value):
    argv = _insert(floor_scene, tmp_path / "out.png")
    if flag == "--at":
        argv[argv.index("--at") + 1] = value
    else:
        argv += [f"{flag}={value}"]
    _one_error(capsys, argv, flag)
    _no_outputs(tmp_path)


@pytest.mark.parametrize("argv, flag", [
    (["animate", "--object", "m.obj", "--height", "0.3", "--path", "p.json", "--jobs", "-1", "-o", "a.mp4"],
     "--jobs"),
    (["animate", "--object", "m.obj", "--height", "nan", "--path", "p.json", "-o", "a.mp4"], "--height"),
    (["bench", "make", "b", "--cases", "0"], "--cases"), (["bench", "make", "b", "--res", "8"], "--res"),
    (["bench", "run", "b", "--jobs", "0"], "--jobs"), (["bench", "run", "b", "--samples", "0"], "--samples"),
    (["demo", "--size", "4"], "--size"), (["insert", "--samples", "many"], "--samples"),
    (["sun", "--scene", "s", "--at", "nan,1"], "--at"), (["calibrate", "p.png", "--fov", "-5"], "--fov"),
])
def test_numeric_flags_of_other_commands(capsys, tmp_path, monkeypatch, argv, flag):
    monkeypatch.chdir(tmp_path)
    _one_error(capsys, [*argv, "--scene", "s"] if argv[0] == "animate" else argv, flag)
    assert not any(tmp_path.iterdir())


# --- output paths: folders, read-only, full disk; inputs never overwritten ---------------------------

def test_output_that_is_a_folder(capsys, floor_scene, tmp_path):
    (tmp_path / "out.png").mkdir()
    _one_error(capsys, _insert(floor_scene, tmp_path / "out.png"), "-o", "is a folder")


def test_output_folder_not_writable(capsys, floor_scene, tmp_path, monkeypatch):
    """(root ignores permission bits, so the check is made to see a read-only folder)"""
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m, *a, **k: False if Path(p) == tmp_path / "ro" else real(p, m))
    (tmp_path / "ro").mkdir()
    _one_error(capsys, _insert(floor_scene, tmp_path / "ro" / "out.png"), "-o", "not writable")


def test_output_must_not_overwrite_an_input(capsys, floor_scene, tmp_path):
    _one_error(capsys, _insert(floor_scene, floor_scene / "image.png"), "input")
    _one_error(capsys, _insert(floor_scene, floor_scene / "out.png"), "inside the input folder")
    photo = tmp_path / "photo.png"
    write_image(photo, np.full((24, 32, 3), 0.4, np.float32))
    _one_error(capsys, ["calibrate", str(photo), "-o", str(photo)], "input")
    _one_error(capsys, ["decompose", "--scene", str(floor_scene), "-o", str(floor_scene)], "input folder")
    assert read_image(photo).shape == (24, 32, 3)


def _box_photo(path, room):
    write_image(path, np.clip(room.image, 0, 1))        # conftest's analytic box room, 320 x 240
    return path


def _limited_run(argv, limit_bytes, **kw):
    import resource

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)          # writes past the limit fail with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return subprocess.run(SUNLIT + argv, preexec_fn=limit, capture_output=True, text=True, timeout=300, **kw)


def test_full_disk_leaves_nothing(tmp_path, box_room):
    """A disk that fills up while the outputs are written (a file-size limit
    in the child): one line, exit 2, no overlay, no scene folder, no temporaries."""
    photo = _box_photo(tmp_path / "room.png", box_room)
    out = tmp_path / "out"
    out.mkdir()
    r = _limited_run(["calibrate", str(photo), "-o", str(out / "lines.png"), "--scene-out", str(out / "scene")],
                     20_000)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("sunlit: error:"), r.stderr
    assert "cannot be written" in lines[0]
    assert not list(out.iterdir())


def test_outputs_appear_together_or_not_at_all(capsys, floor_scene, tmp_path, monkeypatch):
    """The mask cannot be written (the disk is full): neither OUT.png nor
    OUT.json is left, nor any temporary."""
    from sunlit.pipelines.insertion import render as insertion_render

    def full(path, mask):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(insertion_render, "write_mask_png", full)
    _one_error(capsys, _insert(floor_scene, tmp_path / "out.png"), "out", "no space left")
    _no_outputs(tmp_path)


# --- hostile files: nesting, endless, FIFOs, links, truncation, bad channels, bad meshes ------------

@pytest.mark.parametrize("make", ["nested", "endless", "fifo", "device", "dangling", "loop"])
def test_hostile_camera_json(capsys, floor_scene, tmp_path, alarm, make):
    cam = floor_scene / "camera.json"
    cam.unlink()
    if make == "nested":
        cam.write_text("[" * 100_000 + "]" * 100_000)
    elif make == "endless":
        with open(cam, "wb") as f:
            f.truncate(100 << 20)                       # 100 MB of zeros
    elif make == "fifo":
        os.mkfifo(cam)
    elif make == "device":
        cam.symlink_to("/dev/zero")
    elif make == "dangling":
        cam.symlink_to(floor_scene / "no-such-camera.json")
    else:
        cam.symlink_to(cam)
    _one_error(capsys, _insert(floor_scene, tmp_path / "out.png"), "camera.json")
    _no_outputs(tmp_path)


@pytest.mark.parametrize("name", ["albedo.exr", "shading.exr", "envmap.exr"])
def test_dangling_link_in_a_scene_folder_is_an_error(capsys, floor_scene, tmp_path, name):
    target = floor_scene / name
    target.unlink(missing_ok=True)
    target.symlink_to(tmp_path / "gone.exr")
    _one_error(capsys, _insert(floor_scene, tmp_path / "out.png"), name, "link")


@pytest.mark.parametrize("ext", [".png", ".jpg"])
def test_truncated_photo(capsys, floor_scene, tmp_path, ext):
    rng = np.random.default_rng(0)
    photo = tmp_path / f"photo{ext}"
    write_image(photo, rng.uniform(0, 1, (24, 32, 3)).astype(np.float32))
    data = photo.read_bytes()
    photo.write_bytes(data[: len(data) * 2 // 3])
    _one_error(capsys, [*_insert(floor_scene, tmp_path / "out.png")[:1], str(photo),
                        *_insert(floor_scene, tmp_path / "out.png")[1:]], photo.name)
    _no_outputs(tmp_path)


def test_exr_without_rgb_channels(capsys, floor_scene, tmp_path):
    write_exr(floor_scene / "albedo.exr", np.full((24, 32, 3), 0.5, np.float32), channel_names=["u", "v", "w"])
    _one_error(capsys, _insert(floor_scene, tmp_path / "out.png"), "albedo.exr", "R, G, B")


@pytest.mark.parametrize("name, text", [
    ("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n"),
    ("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 1e999 0\nf 1 2 3\n"),
    ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
    ("points.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                   "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"),
])
def test_bad_meshes(capsys, floor_scene, tmp_path, name, text):
    mesh = tmp_path / name
    mesh.write_text(text)
    argv = _insert(floor_scene, tmp_path / "out.png")
    argv[argv.index("--object") + 1] = str(mesh)
    _one_error(capsys, argv, "--object", name)


def test_binary_stl_with_nan_vertices(capsys, floor_scene, tmp_path):
    tri = np.zeros(1, np.dtype([("n", "<f4", 3), ("v", "<f4", 9), ("a", "<u2")]))
    tri["v"] = [0, 0, 0, 1, 0, 0, np.nan, 1, 0]
    mesh = tmp_path / "tri.stl"
    mesh.write_bytes(b"\0" * 80 + np.uint32(1).tobytes() + tri.tobytes())
    argv = _insert(floor_scene, tmp_path / "out.png")
    argv[argv.index("--object") + 1] = str(mesh)
    _one_error(capsys, argv, "tri.stl", "NaN")


def test_scribbles_of_another_size(capsys, floor_scene, tmp_path):
    for name in ("sun.png", "shadow.png"):
        write_image(tmp_path / name, np.ones((12, 16, 3), np.float32))
    _one_error(capsys, _insert(floor_scene, tmp_path / "out.png", "--method", "outdoor", "--sun-scribbles",
                               str(tmp_path / "sun.png"), "--shadow-scribbles", str(tmp_path / "shadow.png")),
               "--sun-scribbles", "16x12", "32x24")
    write_image(tmp_path / "strokes.png", np.ones((24, 31, 3), np.float32))
    _one_error(capsys, _insert(floor_scene, tmp_path / "out.png", "--method", "outdoor", "--material-strokes",
                               str(tmp_path / "strokes.png")), "--material-strokes")


@pytest.mark.parametrize("content", ["[" * 50_000 + "]" * 50_000, "fifo"])
def test_hostile_keyframes(capsys, floor_scene, tmp_path, alarm, content):
    path = tmp_path / "path.json"
    if content == "fifo":
        os.mkfifo(path)
    else:
        path.write_text(content)
    _one_error(capsys, ["animate", "--scene", str(floor_scene), "--object", str(BUNNY), "--height", "0.3",
                        "--path", str(path), "-o", str(tmp_path / "a.mp4")], "--path", "path.json")
    assert not (tmp_path / "a.mp4").exists()


def test_animation_frame_count_checked_before_any_work(capsys, floor_scene, tmp_path):
    path = tmp_path / "path.json"
    path.write_text(json.dumps({"keyframes": [{"frame": 0, "at": [16, 20]}, {"frame": 500_000, "at": [10, 20]}]}))
    t0 = time.perf_counter()
    _one_error(capsys, ["animate", "--scene", str(floor_scene), "--object", str(BUNNY), "--height", "0.3",
                        "--path", str(path), "-o", str(tmp_path / "a.mp4")], "500001 frames")
    assert time.perf_counter() - t0 < 5          # refused before the mesh import or any estimate


# --- nothing left behind: calibrate --scene-out, bench make, bench run ------------------------------

def test_calibrate_scene_out_left_absent_on_error(capsys, tmp_path):
    flat = tmp_path / "flat.png"
    write_image(flat, np.full((60, 80, 3), 0.5, np.float32))       # no lines: calibration fails
    _one_error(capsys, ["calibrate", str(flat), "--scene-out", str(tmp_path / "scene")], "straight line")
    assert not (tmp_path / "scene").exists()


def test_bench_make_leaves_nothing_on_error(capsys, tmp_path):
    _one_error(capsys, ["bench", "make", str(tmp_path / "b"), "--cases", "1", "--meshes", str(tmp_path / "none")],
               "--meshes")
    assert not (tmp_path / "b").exists()


def test_bench_run_writes_no_table_when_nothing_is_scored(capsys, floor_scene, tmp_path):
    case = tmp_path / "bench" / "case_000"
    (case / "gt").mkdir(parents=True)
    os.replace(floor_scene, case / "scene")
    (case / "scene" / "lighting.json").write_text(json.dumps({"sun_direction": [0.3, -1, 0.2]}))
    write_exr(case / "gt" / "insert.exr", np.full((24, 32, 3), 0.4, np.float32))
    write_image(case / "gt" / "mask.png", np.zeros((24, 32), np.float32))
    (case / "gt" / "insert.json").write_text(json.dumps({"pixel": [16, 20], "height": 0.3,
                                                         "object": "no-such-mesh.obj"}))
    _one_error(capsys, ["bench", "run", str(tmp_path / "bench")], "no case could be scored", chatter=True)
    assert not (tmp_path / "bench" / "results").exists() or not any((tmp_path / "bench" / "results").rglob("*.md"))


# --- signals: Ctrl-C and SIGTERM during a render --------------------------------------------------

@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_a_render(floor_scene, tmp_path, sig, code):
    """The render stops within seconds, with nothing written and the
    temporary folders (ours and Blender's) removed."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    p = subprocess.Popen(SUNLIT + _insert(floor_scene, tmp_path / "out.png")[:-4] +
                         ["--samples", "50000", "--no-denoise", "-o", str(tmp_path / "out.png")],
                         env=dict(os.environ, TMPDIR=str(tmp)), stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not list(tmp.glob("sunlit-render-*")) and time.time() - t0 < 120 and p.poll() is None:
        time.sleep(0.05)
    assert list(tmp.glob("sunlit-render-*")), "the render did not start"
    time.sleep(0.5)
    t_sig = time.time()
    p.send_signal(sig)
    err = p.communicate(timeout=60)[1]
    assert p.returncode == code, err
    assert time.time() - t_sig < 10
    assert not list(tmp.iterdir())
    _no_outputs(tmp_path)


# --- memory: large photos decoded reduced -----------------------------------------------------------

def test_max_size_decodes_a_large_jpeg_reduced(tmp_path, capsys, box_room):
    from sunlit.io.images import read_image, reduction_for
    big = tmp_path / "big.jpg"
    yy, xx = np.mgrid[0:1200, 0:1600]
    write_image(big, (np.stack([xx / 1600, yy / 1200, 0.5 + 0 * xx], axis=2) ** 2.2).astype(np.float32))
    assert reduction_for((1600, 1200), 300) == 4 and reduction_for((1600, 1200), 1600) == 1
    small = read_image(big, max_size=300)
    assert small.shape == (300, 400, 3)               # 1/4 in the decoder, still >= 300 px
    full = read_image(big)
    import cv2
    ref = cv2.resize(full, (400, 300), interpolation=cv2.INTER_AREA)
    assert np.abs(small - ref).mean() < 0.01          # the same picture
    rc = main(["calibrate", str(_box_photo(tmp_path / "room.png", box_room)), "--max-size", "160"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["camera"]["width"] == 160


# --- messages that mislead ------------------------------------------------------------------------

def test_sun_command_is_not_told_to_give_sun_dir(capsys, floor_scene):
    write_exr(floor_scene / "shading.exr", np.full((24, 32, 3), 0.8, np.float32))
    line = _one_error(capsys, ["sun", "--scene", str(floor_scene)], "sun direction")
    assert "--sun-dir" not in line


def test_messages_use_the_users_pixels(capsys, floor_scene, tmp_path):
    line = _one_error(capsys, _insert(floor_scene, tmp_path / "out.png", "--max-size", "16", at="16,5"), "depth")
    assert "--at 16,5" in line                          # the photo's pixel, not the resized image's 8,2


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigterm_during_an_animation_removes_its_folders(floor_scene, tmp_path, jobs):
    """SIGTERM while frames render (in this process, or in two spawned
    workers): exit 143, the animation's work folder and every render folder
    gone, no output, no worker left running."""
    path = tmp_path / "path.json"
    path.write_text(json.dumps({"keyframes": [{"frame": 0, "at": [14, 20]}, {"frame": 3, "at": [18, 20]}]}))
    (floor_scene / "lighting.json").write_text(json.dumps({"sun_direction": [0.3, -1, 0.2],
                                                          "sun_irradiance": [3, 3, 3]}))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "anim"
    p = subprocess.Popen(SUNLIT + ["animate", "--scene", str(floor_scene), "--object", str(BUNNY), "--height",
                                   "0.3", "--path", str(path), "--samples", "50000", "--no-denoise",
                                   "--sun-dir", "0.3,-1,0.2", "--jobs", str(jobs), "-o", str(out)],
                         env=dict(os.environ, TMPDIR=str(tmp)), stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while len(list(tmp.rglob("sunlit-render-*"))) < jobs and time.time() - t0 < 180 and p.poll() is None:
        time.sleep(0.1)
    assert list(tmp.rglob("sunlit-render-*")), "no frame started rendering"
    assert list(tmp_path.glob("sunlit-animate-*"))
    p.send_signal(signal.SIGTERM)
    err = p.communicate(timeout=60)[1]
    assert p.returncode == 143, err
    time.sleep(1.0)                       # terminated workers' watchdogs finish their cleanup
    assert not list(tmp_path.glob("sunlit-animate-*")) and not out.exists()
    left = list(tmp.iterdir())
    assert not left, [(q, list(q.rglob("*"))) for q in left]       # ours and Blender's session folders
