"""Hostile input files, through the command line: images whose header lies or whose format
is not their extension's, scans, layers records, BOP datasets and COLMAP models of the wrong
shape, FIFOs where files should be, meshes without a final newline, huge images under
``--max-size``. Each ends in one line ``sunlit: error: ...`` naming the file, exit 2, no
traceback, no library line, nothing written, inputs untouched, no hang; the large input
spaces (image headers, JSON trees, COLMAP bytes) are searched with Hypothesis."""
import json
import os
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sunlit.cli import main
from sunlit.errors import SunlitError

FUZZ = settings(max_examples=int(os.environ.get("SUNLIT_FUZZ_EXAMPLES", "40")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
SUNLIT = [sys.executable, "-m", "sunlit"]
HOSTILE = Path(__file__).parent / "data" / "hostile"


def _one_error(capsys, argv, *words):
    """Exit 2 with exactly one stderr line, ``sunlit: error: ...`` holding ``words``."""
    rc = main(argv)
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.replace("\r", "\n").splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("sunlit: error:"), cap.err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def _loads_or_refuses(fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except SunlitError:
        return None


def _snapshot(folder: Path) -> dict:
    return {p: p.read_bytes() for p in sorted(Path(folder).rglob("*")) if p.is_file() and not p.is_symlink()}


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def _png(w, h, depth=8, colour=2, data=b"", interlace=0):
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, interlace))
            + _chunk(b"IDAT", zlib.compress(data)) + _chunk(b"IEND", b""))


# --- images: the format is the extension's, checked before any decoder sees the file ----------------

OTHER_FORMATS = [".bmp", ".tiff", ".webp", ".jp2", ".pfm", ".ras", ".ppm"]


@pytest.mark.parametrize("fmt", OTHER_FORMATS)
def test_another_format_named_png_never_reaches_a_decoder(capsys, tmp_path, monkeypatch, fmt):
    """OpenCV picks its decoder from the bytes: a BMP, TIFF, WebP, JPEG 2000, PFM, Sun raster
    or PNM named photo.png went to decoders sunlit never meant to use (one of them crashes,
    below). Now the header is read first and such a file refused in one line."""
    img = (np.random.default_rng(0).random((48, 64, 3)) * 255).astype(np.uint8)
    ok, buf = cv2.imencode(fmt, img.astype(np.float32) / 255 if fmt == ".pfm" else img)
    photo = tmp_path / "photo.png"
    photo.write_bytes(buf.tobytes())
    monkeypatch.setattr(cv2, "imread", lambda *a: pytest.fail("a decoder saw the file"))
    line = _one_error(capsys, ["calibrate", str(photo), "--scene-out", str(tmp_path / "s")], "photo.png",
                      "not PNG or JPEG")
    assert "PFM" in line or "PNM" in line or "file" in line
    assert not (tmp_path / "s").exists()


def test_the_opencv_crash_pair_is_refused_in_one_process():
    """A damaged BMP then a damaged JPEG 2000 file (both named .png): OpenCV 4.10 decoding the
    two in one process dies with SIGSEGV (a long-running studio would). sunlit refuses both by
    their header; the child exits normally."""
    code = ("import sys\nfrom sunlit.io.images import read_image\nfrom sunlit.errors import SunlitError\n"
            "for p in sys.argv[1:]:\n    try:\n        read_image(p)\n    except SunlitError as e:\n"
            "        print(e)\n")
    files = sorted(str(p) for p in HOSTILE.glob("opencv-bmp-then-jp2-*.png"))
    r = subprocess.run([sys.executable, "-c", code, *files, *files], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and not r.stderr, (r.returncode, r.stderr)
    assert r.stdout.count("not PNG or JPEG") == 4, r.stdout


@pytest.mark.parametrize("name, data, words", [
    ("bomb.png", _png(16000, 16000, data=b"\0" * 48001 * 20), ("bomb.png",)),
    ("huge.png", _png(100000, 100000), ("huge.png", "more than sunlit decodes")),
    ("zero.png", _png(0, 5), ("zero.png", "0x5")),
    ("depth3.png", _png(8, 8, depth=3), ("depth3.png", "does not exist")),
    ("noihdr.png", b"\x89PNG\r\n\x1a\n" + _chunk(b"IDAT", b"x"), ("noihdr.png", "IHDR")),
    ("badcrc.png", _png(8, 8)[:29] + b"\0\0\0\0" + _png(8, 8)[33:], ("badcrc.png", "checksum")),
    ("dnl.jpg", b"\xff\xd8\xff\xc0\x00\x11\x08\x00\x00\x00\x10\x03" + b"\x01\x11\x00" * 3, ("dnl.jpg", "height")),
    ("big.jpg", b"\xff\xd8\xff\xc0\x00\x11\x08\xff\xff\xff\xff\x03" + b"\x01\x11\x00" * 3, ("big.jpg", "more than")),
    ("xyze.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 4 +X 4\n" + b"\0" * 64, ("xyze.hdr", "XYZE")),
    ("flip.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n+Y 4 +X 4\n" + b"\0" * 64, ("flip.hdr", "-Y")),
    ("huge.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 99999 +X 99999\n", ("huge.hdr", "more than")),
    ("cut.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 40 +X 40\n" + b"\2\2\0\x28\x05", ("cut.hdr",)),
    ("garbage.exr", b"\x76\x2f\x31\x01" + bytes(range(256)) * 4, ("garbage.exr", "OpenEXR")),
])
@pytest.mark.parametrize("max_size", [None, 512])
def test_header_bombs_and_lies(capsys, tmp_path, name, data, words, max_size):
    """Declared sizes that are lies (a 16000² PNG of a few kB: PIL's DecompressionBombError
    traceback under --max-size before), sizes beyond the limits, layouts PNG does not define,
    truncated or damaged headers: one line, before any decoding, with or without --max-size."""
    photo = tmp_path / name
    photo.write_bytes(data)
    extra = [] if max_size is None else ["--max-size", str(max_size)]
    line = _one_error(capsys, ["calibrate", str(photo), *extra], *words)
    assert "Decompression" not in line
    assert photo.read_bytes() == data


png_header = st.builds(
    lambda w, h, depth, colour, interlace, tail, crc_ok: (
        _png(w, h, depth, colour, tail, interlace) if crc_ok else
        _png(w, h, depth, colour, tail, interlace)[:29] + b"\xde\xad\xbe\xef" + _png(w, h, depth, colour, tail,
                                                                                   interlace)[33:]),
    st.integers(0, 70000) | st.sampled_from([1, 7, 33, 2 ** 31 - 1, 2 ** 32 - 1]), st.integers(0, 70000) |
    st.sampled_from([1, 5, 2 ** 31]), st.sampled_from([1, 2, 3, 4, 8, 16, 0, 255]),
    st.sampled_from([0, 2, 3, 4, 6, 1, 7]), st.sampled_from([0, 1, 2]), st.binary(max_size=600), st.booleans())
jpeg_header = st.builds(
    lambda marker, prec, h, w, comps, tail: (b"\xff\xd8\xff" + bytes([marker]) + struct.pack(">HBHHB", 8 + 3 * comps,
                                                                                            prec, h, w, comps)
                                             + bytes(3 * comps) + tail),
    st.sampled_from([0xC0, 0xC2, 0xC4, 0xE1, 0xDA, 0xD9]), st.sampled_from([8, 12, 16, 0]),
    st.integers(0, 65535), st.integers(0, 65535), st.integers(0, 5), st.binary(max_size=600))
hdr_header = st.builds(
    lambda fmt, res, tail: b"#?RADIANCE\n" + fmt + b"\n" + res + b"\n" + tail,
    st.sampled_from([b"FORMAT=32-bit_rle_rgbe\n", b"FORMAT=32-bit_rle_xyze\n", b"EXPOSURE=2\nFORMAT=32-bit_rle_rgbe\n",
                     b"FORMAT=32-bit_rle_rgbe\nEXPOSURE=1\n", b""]),
    st.builds(lambda a, h, b, w: b"%s %d %s %d" % (a, h, b, w), st.sampled_from([b"-Y", b"+Y", b"-X"]),
              st.integers(-5, 40000), st.sampled_from([b"+X", b"-X"]), st.integers(-5, 40000)),
    st.binary(max_size=600) | st.builds(lambda w, b: b"\x02\x02" + struct.pack(">H", w) + b, st.integers(0, 70),
                                        st.binary(max_size=400)))
exr_header = st.builds(lambda tail: b"\x76\x2f\x31\x01" + tail, st.binary(max_size=800))


@FUZZ
@given(kind=st.sampled_from(["png", "jpeg", "hdr", "exr"]), data=st.data(), max_size=st.sampled_from([None, 16]))
def test_image_headers(kind, data, max_size):
    """Random headers: a valid signature, then random sizes, depths, layouts and bytes. Any
    file loads (the size it declares, or at most ``max_size``) or is refused as SunlitError."""
    from sunlit.io.image_headers import MAX_IMAGE_PIXELS
    from sunlit.io.images import image_size, read_image
    blob = data.draw({"png": png_header, "jpeg": jpeg_header, "hdr": hdr_header, "exr": exr_header}[kind])
    ext = {"png": ".png", "jpeg": ".jpg", "hdr": ".hdr", "exr": ".exr"}[kind]
    path = Path(tempfile.mkdtemp(prefix="sunlit-fuzz-")) / f"img{ext}"
    path.write_bytes(blob)
    size = _loads_or_refuses(image_size, path)
    if size is not None:
        assert 0 < size[0] * size[1] <= MAX_IMAGE_PIXELS
    out = _loads_or_refuses(read_image, path, max_size=max_size)
    if out is not None:
        assert out.ndim == 3 and out.shape[2] == 3 and out.dtype == np.float32
        assert size is not None and max(out.shape[:2]) <= max(max_size or 0, max(size))


def test_damaged_images_in_a_child_process(tmp_path):
    """Images of every format with random bytes flipped and cut, read in one child process
    (a native crash would kill it, not pytest): the child ends normally."""
    code = r"""
import random, sys
from pathlib import Path
import cv2, numpy as np
from sunlit.io.images import read_image, write_exr
from sunlit.errors import SunlitError
rng = random.Random(1)
img = (np.random.default_rng(0).random((21, 34, 3)) * 255).astype(np.uint8)
d = Path(sys.argv[2])
seeds = {".png": cv2.imencode(".png", img)[1].tobytes(), ".jpg": cv2.imencode(".jpg", img)[1].tobytes(),
         ".hdr": cv2.imencode(".hdr", img.astype(np.float32))[1].tobytes()}
write_exr(d / "s.exr", img.astype(np.float32))
seeds[".exr"] = (d / "s.exr").read_bytes()
for i in range(int(sys.argv[1])):
    ext = rng.choice(sorted(seeds))
    b = bytearray(seeds[ext])
    for _ in range(rng.randint(1, 6)):
        k = rng.randrange(len(b))
        if rng.random() < 0.8:
            b[k] = rng.randrange(256)
        else:
            b = b[:max(k, 8)]
    p = d / f"{i}{ext}"
    p.write_bytes(bytes(b))
    for m in (None, 8):
        try:
            read_image(p, max_size=m)
        except SunlitError:
            pass
print("done")
"""
    # its own folder: the other tests' clean-up of sunlit-fuzz-* in the system temp folder (another run's
    # too) must not take it away while the child writes there
    r = subprocess.run([sys.executable, "-c", code, "150", str(tmp_path)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "done" and not r.stderr, (r.returncode, r.stderr[-2000:])


def _peak_rss_mb(path, max_size):
    code = ("import sys\nfrom sunlit.io.scene_folder import load_scene_folder\n"
            "import scipy.sparse\n"
            "def hwm():\n"
            "    return [int(ln.split()[1]) for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0]\n"
            "base = hwm()\nimg = load_scene_folder(None, image=sys.argv[1], max_size=int(sys.argv[2])).image\n"
            "print(img.shape[1], img.shape[0], (hwm() - base) / 1024)\n")
    r = subprocess.run([sys.executable, "-c", code, str(path), str(max_size)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    w, h, mb = r.stdout.split()
    return (int(w), int(h)), float(mb)


@pytest.mark.parametrize("ext", [".png", ".exr", ".hdr"])
def test_max_size_bounds_the_memory_of_every_format(tmp_path, ext):
    """A 3000 x 2400 image under --max-size 256: the full decode took the image in memory
    (PNG: 22 MB of codes + 86 MB of floats; EXR, HDR: 86 MB and more); now it is read a
    strip at a time, well under the image's size."""
    from sunlit.io.images import write_image
    yy, xx = np.mgrid[0:2400, 0:3000].astype(np.float32)
    img = np.stack([xx / 3000, yy / 2400, 0.5 + 0.4 * np.sin(xx / 50)], axis=2).astype(np.float32)
    write_image(tmp_path / f"big{ext}", img)
    del img, xx, yy
    size, mb = _peak_rss_mb(tmp_path / f"big{ext}", 256)
    assert size == (256, 205)
    assert mb < 40, f"{ext}: peak grew by {mb:.0f} MB"


# --- scans (`sunlit lights`): frames.json of the wrong types, poses, K, sizes --------------------------

def _tiny_scan(folder, n=3, w=16, h=12):
    from sunlit.bench.scans import box_room_mesh, pose_looking
    from sunlit.io.scan import write_ply_mesh
    (folder / "frames").mkdir(parents=True)
    (folder / "depth").mkdir()
    V, F = box_room_mesh(n=3)
    write_ply_mesh(folder / "mesh.ply", V, F)
    frames = []
    for k in range(n):
        cv2.imwrite(str(folder / f"frames/{k}.png"), np.full((h, w, 3), 60 + 40 * k, np.uint8))
        cv2.imwrite(str(folder / f"depth/{k}.png"), np.full((h, w), 2000, np.uint16))
        frames.append({"file": f"frames/{k}.png", "depth": f"depth/{k}.png",
                       "K": [[14.0, 0, w / 2], [0, 14.0, h / 2], [0, 0, 1]],
                       "cam_from_world": pose_looking(0.3 * k, 0.0, [0, 0, -0.5]).tolist()})
    (folder / "frames.json").write_text(json.dumps({"frames": frames}))
    return folder


def _set(key, value, frame=0):
    def change(d, meta):
        meta["frames"][frame][key] = value
    return change


def _camera_to_world(d, meta):
    meta["frames"][0]["camera_to_world"] = [[0.0] * 4] * 4
    del meta["frames"][0]["cam_from_world"]


def _write_frame(name, shape, dtype=np.uint8, key="file"):
    def change(d, meta):
        cv2.imwrite(str(d / meta["frames"][1][key]), np.zeros(shape, dtype))
    return change


def _fifo(key):
    def change(d, meta):
        p = d / (meta["frames"][1][key] if key != "mesh" else "mesh.ply")
        p.unlink()
        os.mkfifo(p)
    return change


SCAN_CASES = {
    "file is a number": (_set("file", 5), ["'file'", "string"]),
    "K is a string": (_set("K", "abc"), ["'K'", "3x3"]),
    "K of lists in lists": (_set("K", [[1, [2]], 3]), ["'K'"]),
    "zero focal lengths": (_set("K", [[0, 0, 8], [0, 0, 6], [0, 0, 1]]), ["positive focal"]),
    "negative focal length": (_set("K", [[-14, 0, 8], [0, 14, 6], [0, 0, 1]]), ["positive focal"]),
    "all-zero pose": (_set("cam_from_world", [[0] * 4] * 4), ["not a rotation"]),
    "all-zero camera_to_world": (_camera_to_world, ["camera_to_world", "not a rotation"]),
    "pose of booleans": (_set("cam_from_world", [[True] * 4] * 4), ["'cam_from_world'"]),
    "depth is a list": (_set("depth", [1]), ["'depth'", "string"]),
    "frame is a string": (lambda d, m: m["frames"].__setitem__(0, "x"), ["frame 0", "JSON object"]),
    "mesh is a number": (lambda d, m: m.update(mesh=3), ["'mesh'"]),
    "depth_scale true": (lambda d, m: m.update(depth_scale=True), ["depth_scale"]),
    "depth_scale infinite": (lambda d, m: m.update(depth_scale=float("inf")), ["depth_scale"]),
    "frame of another size": (_write_frame("file", (30, 40, 3)), ["40x30"]),
    "smaller frame, no depth": (lambda d, m: (m["frames"][1].pop("depth"), _write_frame("file", (4, 5, 3))(d, m)),
                                ["principal point", "5x4"]),
    "depth of another size": (_write_frame("depth", (30, 40), np.uint16, "depth"), ["is 40x30", "16x12"]),
    "8-bit depth": (_write_frame("depth", (12, 16), np.uint8, "depth"), ["16-bit"]),
    "frame is a FIFO": (_fifo("file"), ["not a regular file"]),
    "depth is a FIFO": (_fifo("depth"), ["not a regular file"]),
    "mesh is a FIFO": (_fifo("mesh"), ["not a regular file"]),
    "mesh ends at end_header": (lambda d, m: (d / "mesh.ply").write_bytes(
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        b"element face 1\nproperty list uchar int vertex_indices\nend_header"), ["mesh.ply", "no triangles"]),
    "mesh faces out of range": (lambda d, m: (d / "mesh.ply").write_bytes(
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n"),
        ["mesh.ply"]),
    "nested 5000 deep": (lambda d, m: (d / "frames.json").write_text("[" * 5000 + "]" * 5000), ["nests deeper"]),
}


@pytest.mark.parametrize("case", list(SCAN_CASES))
def test_hostile_scan(capsys, tmp_path, alarm, case):
    mutate, words = SCAN_CASES[case]
    scan = _tiny_scan(tmp_path / "scan")
    meta = json.loads((scan / "frames.json").read_text())
    mutate(scan, meta)
    if "nested" not in case:
        (scan / "frames.json").write_text(json.dumps(meta, allow_nan=True))
    before = _snapshot(scan)
    _one_error(capsys, ["lights", str(scan), "-o", str(tmp_path / "l.json"), "--no-progress"], *words)
    assert not (tmp_path / "l.json").exists() and _snapshot(scan) == before


def test_a_ply_without_a_final_newline_is_read(tmp_path):
    """The last face line without its newline: the scan's and the dataset objects' reader
    (Open3D) read it whole."""
    from sunlit.io.objects import read_mesh_arrays
    from sunlit.io.scan import read_scan_mesh
    p = tmp_path / "m.ply"
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2")
    V, F, N = read_scan_mesh(p)
    assert V.shape == (3, 3) and F.tolist() == [[0, 1, 2]] and np.allclose(np.abs(N[:, 2]), 1)
    assert read_mesh_arrays(p)[1].tolist() == [[0, 1, 2]]


def test_insert_object_ply_ending_at_end_header(capsys, floor_scene, tmp_path):
    mesh = tmp_path / "m.ply"
    mesh.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                     b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header")
    _one_error(capsys, ["insert", "--scene", str(floor_scene), "--object", str(mesh), "--at", "16,20",
                        "--height", "0.3", "-o", str(tmp_path / "o.png")], "m.ply")


json_tree = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=6),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(
        st.sampled_from(["frames", "file", "K", "cam_from_world", "camera_to_world", "depth", "depth_scale", "mesh",
                         "views", "folder", "x"]), children, max_size=5),
    max_leaves=24)


@FUZZ
@given(tree=json_tree, frame=st.dictionaries(st.sampled_from(["file", "K", "cam_from_world", "camera_to_world",
                                                               "depth"]), json_tree, max_size=5),
       keep=st.sets(st.sampled_from(["file", "K", "cam_from_world", "depth"])))
def test_frames_json_trees(tmp_path_factory, tree, frame, keep):
    """frames.json as any JSON tree, or the good frame with random keys replaced: a Scan or
    an InputFileError, never another exception."""
    from sunlit.io.scan import read_scan
    scan = tmp_path_factory.mktemp("scan")
    _tiny_scan(scan, n=1)
    good = json.loads((scan / "frames.json").read_text())["frames"][0]
    mixed = {**{k: good[k] for k in keep}, **frame}
    for data in (tree, {"frames": [mixed]}, {"frames": [good], "depth_scale": tree, "mesh": tree}):
        (scan / "frames.json").write_text(json.dumps(data, allow_nan=True))
        out = _loads_or_refuses(read_scan, scan)
        if out is not None:
            fr = out.frames[0]
            assert fr.K[0, 0] > 0 and fr.K[1, 1] > 0 and np.allclose(fr.cam_from_world[3], [0, 0, 0, 1])


# --- a layers folder (`sunlit edit`): record.json of the wrong shape -------------------------------------

def _layers(folder):
    from sunlit.io.images import write_exr
    v = folder / "a"
    v.mkdir(parents=True)
    for k, val in (("reflectance", 0.5), ("sun", 1.0), ("sky", 0.2), ("indirect", 0.1), ("depth", 2.0)):
        write_exr(v / f"{k}.exr", np.full((6, 8, 3), val, np.float32))
    (folder / "record.json").write_text(json.dumps({"views": {"a.png": {"folder": "a"}}}))
    return folder


@pytest.mark.parametrize("record, words", [
    ("[" * 5000 + "]" * 5000, ["record.json", "nests deeper"]),
    ('{"views": [1, 2]}', ["record.json", "'views'", "JSON object"]),
    ('{"views": {"a.png": 7}}', ["record.json", "view a.png", "JSON object"]),
    ('{"views": {"a.png": {"folder": 3}}}', ["'folder'", "string"]),
    ('{"views": {"a.png": {"folder": "../.."}}}', ["not a folder inside"]),
    ('"just text"', ["record.json", "JSON object"]),
    ("{not json", ["record.json", "not valid JSON"]),
])
def test_hostile_layers_record(capsys, tmp_path, record, words):
    layers = _layers(tmp_path / "layers")
    (layers / "record.json").write_text(record)
    before = _snapshot(layers)
    _one_error(capsys, ["edit", str(layers), "--view", "a.png", "--sunset", "0.5", "-o", str(tmp_path / "e.png")],
               *words)
    assert not (tmp_path / "e.png").exists() and _snapshot(layers) == before


def test_layers_of_different_sizes(capsys, tmp_path):
    from sunlit.io.images import write_exr
    layers = _layers(tmp_path / "layers")
    write_exr(layers / "a" / "sky.exr", np.full((5, 8, 3), 0.2, np.float32))
    _one_error(capsys, ["edit", str(layers), "--view", "a.png", "--sunset", "0.5", "-o", str(tmp_path / "e.png")],
               "sky.exr", "8x5")


@FUZZ
@given(tree=json_tree)
def test_layers_record_trees(tmp_path_factory, tree):
    from sunlit.pipelines.rich_intrinsics import edit_view
    layers = _layers(tmp_path_factory.mktemp("layers") / "l")
    (layers / "record.json").write_text(json.dumps(tree, allow_nan=True))
    out = layers.parent / "e.exr"
    done = _loads_or_refuses(edit_view, layers, "a.png", out, sunset=0.5)
    assert (done is None) == (not out.exists())


# --- a BOP dataset (`dataset check / show`): damaged files, FIFOs ----------------------------------------

def write_bop(root: Path, W=64, H=48):
    """A one-image BOP dataset made without a renderer: a box posed in front of the camera, its
    masks and depth ray cast, the annotations from them (a clean `dataset check`)."""
    from sunlit.bench.scans import grid_box
    from sunlit.geometry.silhouette import posed_silhouette, projected_silhouette
    from sunlit.io import bop
    V, F = grid_box((0, 0, 0), (60, 40, 80), 20)
    K = np.array([[80.0, 0, W / 2], [0, 80.0, H / 2], [0, 0, 1]])
    R, t = np.eye(3), np.array([5.0, -3.0, 400.0])
    m = projected_silhouette(V, F, R, t, K, W, H)
    z = posed_silhouette(V @ R.T + t, F, K, W, H)[1]
    depth = np.where(np.isfinite(z), np.round(z), 0).astype(np.uint16)
    d = bop.chunk_dir(root, 0)
    for sub in ("rgb", "depth", "mask", "mask_visib"):
        (d / sub).mkdir(parents=True)
    cv2.imwrite(str(d / "rgb/000000.png"), np.full((H, W, 3), 90, np.uint8))
    cv2.imwrite(str(d / "depth/000000.png"), depth)
    for sub in ("mask", "mask_visib"):
        cv2.imwrite(str(d / sub / "000000_000000.png"), m.astype(np.uint8) * 255)
    (root / "camera.json").write_text(json.dumps({"cx": (W - 1) / 2, "cy": (H - 1) / 2, "fx": 80.0, "fy": 80.0,
                                                  "width": W, "height": H, "depth_scale": 1.0}))
    (root / "models").mkdir()
    bop.write_ply_mm(root / "models/obj_000001.ply", V, F)
    (root / "models/models_info.json").write_text(json.dumps({"1": bop.models_info(V)}))
    cam_K = K - [[0, 0, 0.5], [0, 0, 0.5], [0, 0, 0]]     # BOP: integer coordinates are pixel centres
    (d / "scene_camera.json").write_text(json.dumps({"0": {"cam_K": cam_K.ravel().tolist(), "depth_scale": 1.0,
                                                           "cam_R_w2c": np.eye(3).ravel().tolist(),
                                                           "cam_t_w2c": [0, 0, 0]}}))
    (d / "scene_gt.json").write_text(json.dumps({"0": [{"cam_R_m2c": R.ravel().tolist(), "cam_t_m2c": t.tolist(),
                                                        "obj_id": 1}]}))
    box = bop.mask_bbox(m)
    (d / "scene_gt_info.json").write_text(json.dumps({"0": [{
        "bbox_obj": box, "bbox_visib": box, "px_count_all": int(m.sum()),
        "px_count_valid": int((m & (depth > 0)).sum()), "px_count_visib": int(m.sum()), "visib_fract": 1.0}]}))
    (d / "scene_gt_coco.json").write_text(json.dumps({"annotations": [{
        "id": 1, "image_id": 0, "category_id": 1, "iscrowd": 0, "area": int(m.sum()), "bbox": box,
        "segmentation": bop.coco_rle(m), "gt_index": 0}]}))
    return root


@pytest.fixture
def bop_dataset(tmp_path):
    return write_bop(tmp_path / "ds")


def test_the_handmade_dataset_checks_clean(bop_dataset, capsys, tmp_path):
    assert main(["dataset", "check", str(bop_dataset), "--no-progress"]) == 0
    assert json.loads(capsys.readouterr().out)["problems_count"] == 0
    assert main(["dataset", "show", str(bop_dataset), "-o", str(tmp_path / "s.png")]) == 0


def _edit_json(name, change):
    def edit(root):
        p = root / ("models" if name == "models_info.json" else "train_pbr/000000") / name
        data = json.loads(p.read_text())
        p.write_text(json.dumps(change(data)))
    return edit


def _replace(rel, make):
    def edit(root):
        p = root / rel
        p.unlink()
        make(p)
    return edit


BOP_CASES = {
    "cam_K a string": _edit_json("scene_camera.json", lambda d: {"0": {**d["0"], "cam_K": "K"}}),
    "cam_K zero focal": _edit_json("scene_camera.json", lambda d: {"0": {**d["0"], "cam_K": [0] * 9}}),
    "depth_scale missing": _edit_json("scene_camera.json", lambda d: {"0": {"cam_K": d["0"]["cam_K"]}}),
    "image key not a number": _edit_json("scene_camera.json", lambda d: {"a": d["0"]}),
    "scene_gt a list": _edit_json("scene_gt.json", lambda d: [d]),
    "obj_id a string": _edit_json("scene_gt.json", lambda d: {"0": [{**d["0"][0], "obj_id": "1"}]}),
    "cam_R_m2c of 8": _edit_json("scene_gt.json", lambda d: {"0": [{**d["0"][0], "cam_R_m2c": [1] * 8}]}),
    "visib_fract a string": _edit_json("scene_gt_info.json", lambda d: {"0": [{**d["0"][0], "visib_fract": "x"}]}),
    "bbox of 3": _edit_json("scene_gt_info.json", lambda d: {"0": [{**d["0"][0], "bbox_visib": [1, 2, 3]}]}),
    "diameter negative": _edit_json("models_info.json", lambda d: {"1": {**d["1"], "diameter": -1}}),
    "models_info nested 5000": lambda root: (root / "models/models_info.json").write_text("[" * 5000 + "]" * 5000),
    "coco annotations an object": _edit_json("scene_gt_coco.json", lambda d: {"annotations": {"a": 1}}),
    "rgb is a FIFO": _replace("train_pbr/000000/rgb/000000.png", os.mkfifo),
    "mask is a FIFO": _replace("train_pbr/000000/mask_visib/000000_000000.png", os.mkfifo),
    "scene_gt is a FIFO": _replace("train_pbr/000000/scene_gt.json", os.mkfifo),
    "model is a FIFO": _replace("models/obj_000001.ply", os.mkfifo),
    "rgb is a BMP": _replace("train_pbr/000000/rgb/000000.png",
                             lambda p: p.write_bytes(cv2.imencode(".bmp", np.zeros((4, 4, 3), np.uint8))[1])),
    "model is garbage": _replace("models/obj_000001.ply", lambda p: p.write_bytes(b"ply\nformat ascii 1.0\nxx")),
}


@pytest.mark.parametrize("case", list(BOP_CASES))
@pytest.mark.parametrize("command", ["check", "show"])
def test_damaged_bop_files(capsys, bop_dataset, tmp_path, alarm, case, command):
    BOP_CASES[case](bop_dataset)
    if command == "show" and case.startswith(("coco", "depth_scale", "model is")):
        pytest.skip("show does not read it")
    before = _snapshot(bop_dataset)
    out = tmp_path / "sheet.png"
    argv = ["dataset", command, str(bop_dataset), *(["--no-progress"] if command == "check" else ["-o", str(out)])]
    _one_error(capsys, argv)
    assert not out.exists() and _snapshot(bop_dataset) == before


def test_dataset_make_with_a_fifo_frames_json(capsys, tmp_path, alarm):
    """The recipe hashes each scan's frames.json before anything is planned: a FIFO there
    waited forever."""
    from sunlit.bench.scans import grid_box
    from sunlit.io.scan import write_ply_mesh
    scan = _tiny_scan(tmp_path / "scans" / "room")
    (scan / "frames.json").unlink()
    os.mkfifo(scan / "frames.json")
    (tmp_path / "objects").mkdir()
    write_ply_mesh(tmp_path / "objects" / "box.ply", *grid_box((0, 0, 0), (0.3, 0.2, 0.4), 0.1))
    _one_error(capsys, ["dataset", "make", "--scans", str(tmp_path / "scans"), "--objects", str(tmp_path / "objects"),
                        "-o", str(tmp_path / "out"), "--no-progress"], "frames.json", "not a regular file")
    assert not (tmp_path / "out").exists()


@FUZZ
@given(which=st.sampled_from(["scene_camera.json", "scene_gt.json", "scene_gt_info.json", "models_info.json",
                              "scene_gt_coco.json"]),
       tree=json_tree, inner=json_tree,
       key=st.sampled_from(["cam_K", "depth_scale", "cam_R_w2c", "cam_R_m2c", "cam_t_m2c", "obj_id", "bbox_obj",
                            "bbox_visib", "px_count_all", "visib_fract", "diameter", "counts", "size"]))
def test_bop_json_trees(tmp_path_factory, which, tree, inner, key):
    """A BOP file as any JSON tree, or one of its entries with a key given any value: the
    check reports or refuses (SunlitError), never another exception."""
    from sunlit.io.bop_check import check_dataset
    root = write_bop(tmp_path_factory.mktemp("bop") / "ds")
    p = root / ("models" if which == "models_info.json" else "train_pbr/000000") / which
    data = json.loads(p.read_text())
    for variant in (tree, _with_key(data, key, inner)):
        p.write_text(json.dumps(variant, allow_nan=True))
        report = _loads_or_refuses(check_dataset, root, progress=False)
        assert report is None or isinstance(report["problems"], list)


def _with_key(data, key, value):
    """``data`` with ``key`` set to ``value`` in its first entry (and in a COCO segmentation)."""
    data = json.loads(json.dumps(data))
    if "annotations" in data:
        data["annotations"][0]["segmentation"][key if key in ("counts", "size") else "counts"] = value
        return data
    first = next(iter(data.values()))
    (first[0] if isinstance(first, list) else first)[key] = value
    return data


# --- COLMAP models: garbage bytes and the files that hang or abort pycolmap --------------------------

def _colmap_bin(folder, cams=None, imgs=None, pts=None):
    folder.mkdir(parents=True, exist_ok=True)
    cams = cams if cams is not None else (struct.pack("<Q", 1) + struct.pack("<iiQQ", 1, 1, 16, 12)
                                          + struct.pack("<4d", 20, 20, 8, 6))
    imgs = imgs if imgs is not None else (struct.pack("<Q", 1) + struct.pack("<i7di", 1, 1, 0, 0, 0, 0, 0, 0, 1)
                                          + b"a.png\0" + struct.pack("<Q", 0))
    pts = pts if pts is not None else struct.pack("<Q", 0)
    for name, data in (("cameras", cams), ("images", imgs), ("points3D", pts)):
        (folder / f"{name}.bin").write_bytes(data)
    return folder


_IMAGE = struct.pack("<i7di", 1, 1, 0, 0, 0, 0, 0, 0, 1)
COLMAP_KILLERS = {
    # pycolmap 4.2: reads the name until a NUL that never comes - forever
    "name without its end": dict(imgs=struct.pack("<Q", 1) + _IMAGE + b"abc"),
    # pycolmap: reserves 2^31 points (48 GB): std::bad_alloc, or the OOM killer
    "2^31 2-D points": dict(imgs=struct.pack("<Q", 1) + _IMAGE + b"a.png\0" + struct.pack("<Q", 2 ** 31)),
    "2^40 cameras": dict(cams=struct.pack("<Q", 2 ** 40)),
    "unknown camera id": dict(imgs=struct.pack("<Q", 1) + struct.pack("<i7di", 1, 1, 0, 0, 0, 0, 0, 0, 77)
                              + b"a.png\0" + struct.pack("<Q", 0)),
    "zero quaternion": dict(imgs=struct.pack("<Q", 1) + struct.pack("<i7di", 1, 0, 0, 0, 0, 0, 0, 0, 1)
                            + b"a.png\0" + struct.pack("<Q", 0)),
    "track to nowhere": dict(pts=struct.pack("<Q", 1) + struct.pack("<Q3d3BdQ", 1, 0, 0, 1, 1, 2, 3, 0.5, 1)
                             + struct.pack("<ii", 9, 0)),
    "NaN focal length": dict(cams=struct.pack("<Q", 1) + struct.pack("<iiQQ", 1, 1, 16, 12)
                             + struct.pack("<4d", float("nan"), 20, 8, 6)),
}


@pytest.mark.parametrize("case", list(COLMAP_KILLERS))
def test_colmap_models_that_hang_or_abort_pycolmap(tmp_path, case):
    """`sunlit intrinsics --colmap` on them (a child process: a hang or an abort would take
    pytest along): one line, exit 2, within seconds."""
    model = _colmap_bin(tmp_path / "model", **COLMAP_KILLERS[case])
    photos = tmp_path / "photos"
    photos.mkdir()
    for k in range(3):
        cv2.imwrite(str(photos / f"{k}.png"), np.full((12, 16, 3), 80, np.uint8))
    r = subprocess.run(SUNLIT + ["-q", "intrinsics", str(photos), "--sky", "perez", "--sun", "auto",
                                 "--colmap", str(model), "-o", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("sunlit: error:"), r.stderr[-3000:]
    assert str(model) in lines[0] and not (tmp_path / "out").exists()


@pytest.mark.parametrize("case", ["name without its end", "zero quaternion", "NaN focal length"])
def test_a_scans_colmap_model(capsys, tmp_path, case):
    scan = _tiny_scan(tmp_path / "scan", n=1)
    (scan / "frames.json").unlink()
    (scan / "images").mkdir()
    cv2.imwrite(str(scan / "images/a.png"), np.full((12, 16, 3), 80, np.uint8))
    _colmap_bin(scan, **COLMAP_KILLERS[case])
    _one_error(capsys, ["lights", str(scan), "-o", str(tmp_path / "l.json"), "--no-progress"], str(scan))


@FUZZ
@given(which=st.sampled_from(["cameras", "images", "points3D"]), raw=st.binary(max_size=300),
       count=st.sampled_from([0, 1, 2, 3, 2 ** 31, 2 ** 63]), text=st.lists(
           st.lists(st.sampled_from(["1", "0", "-1", "2.5", "nan", "inf", "1e999", "PINHOLE", "SIMPLE_RADIAL",
                                     "x", "a.png", "99999999999999999999"]), max_size=14).map(" ".join), max_size=6))
def test_colmap_bytes(tmp_path_factory, which, raw, count, text):
    """Random bytes after a random count in one binary file, random lines in one text file:
    a checked model or an InputFileError, never another exception."""
    from sunlit.io.colmap import read_colmap_files
    d = _colmap_bin(tmp_path_factory.mktemp("colmap") / "bin")
    (d / f"{which}.bin").write_bytes(struct.pack("<Q", count) + raw)
    out = _loads_or_refuses(read_colmap_files, d)
    if out is not None:
        assert all(np.isfinite(c.params).all() for c in out.cameras.values())
    t = tmp_path_factory.mktemp("colmap") / "txt"
    t.mkdir()
    (t / "cameras.txt").write_text("1 PINHOLE 16 12 20 20 8 6\n")
    (t / "images.txt").write_text("1 1 0 0 0 0 0 0 1 a.png\n\n")
    (t / "points3D.txt").write_text("")
    (t / f"{which}.txt").write_text("\n".join(text) + "\n")
    out = _loads_or_refuses(read_colmap_files, t)
    if out is not None:
        assert all(im.camera_id in out.cameras for im in out.images.values())


@pytest.fixture(autouse=True)
def _no_stray_temporaries():
    yield
    import shutil
    for d in Path(tempfile.gettempdir()).glob("sunlit-fuzz-*"):
        shutil.rmtree(d, ignore_errors=True)
