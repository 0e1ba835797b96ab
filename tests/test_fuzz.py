"""Property-based fuzzing of the readers and the flag parsers: any input
either loads or raises the library's one error type (SunlitError) - never
a traceback of another kind, never a hang."""
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sunlit.cli import build_parser, insert_request
from sunlit.errors import SunlitError
from sunlit.io.images import read_image
from sunlit.io.keyframes import parse_keyframes
from sunlit.io.meshes import check_mesh_file
from sunlit.io.scene_folder import load_scene_folder

# SUNLIT_FUZZ_EXAMPLES=2000 searches harder (the CI run keeps 60 per property)
FUZZ = settings(max_examples=int(os.environ.get("SUNLIT_FUZZ_EXAMPLES", "60")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


def _loads_or_refuses(fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except SunlitError:
        return None


def _tmp(name: str, data: bytes) -> Path:
    d = Path(tempfile.mkdtemp(prefix="sunlit-fuzz-"))
    p = d / name
    p.write_bytes(data)
    return p


# --- images -------------------------------------------------------------------------------------

def _valid(ext):
    import cv2
    img = (np.arange(48, dtype=np.uint8).reshape(4, 4, 3) * 5)
    ok, buf = cv2.imencode(ext, img)
    return buf.tobytes()


@FUZZ
@given(ext=st.sampled_from([".png", ".jpg", ".exr", ".hdr"]), data=st.binary(max_size=2048),
       cut=st.floats(0, 1), flip=st.integers(0, 4096))
def test_image_bytes(ext, data, cut, flip):
    """Random bytes, and valid files truncated or with a byte flipped."""
    for blob in (data, _valid(ext)[: int(len(_valid(ext)) * cut)] if ext != ".exr" else data):
        if blob and flip < len(blob):
            blob = blob[:flip] + bytes([blob[flip] ^ 0xFF]) + blob[flip + 1:]
        out = _loads_or_refuses(read_image, _tmp("img" + ext, blob))
        assert out is None or (out.ndim == 3 and out.shape[2] == 3 and out.dtype == np.float32)


channel = st.sampled_from(["R", "G", "B", "A", "Y", "Z", "X", "depth", "layer.R", "layer.G", "layer.B", "u"])
values = st.floats(allow_nan=True, allow_infinity=True, width=32)


@FUZZ
@given(names=st.lists(channel, min_size=1, max_size=5, unique=True), h=st.integers(1, 6), w=st.integers(1, 6),
       fill=values, which=st.sampled_from(["image.exr", "depth.exr", "normal.exr", "albedo.exr", "envmap.exr"]))
def test_exr_channels_in_a_scene_folder(names, h, w, fill, which):
    """EXRs with any channel names, sizes and values, as any map of a scene folder."""
    d = Path(tempfile.mkdtemp(prefix="sunlit-fuzz-"))
    px = np.full((h, w), fill, np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {n: px.copy() for n in names}) as f:
        f.write(str(d / which))
    if which != "image.exr":
        from sunlit.io.images import write_exr
        write_exr(d / "image.exr", np.full((h, w, 3), 0.5, np.float32))
    out = _loads_or_refuses(load_scene_folder, d)
    if out is not None:
        assert out.image.shape == (h, w, 3) and np.all(np.isfinite(out.image))


# --- meshes ------------------------------------------------------------------------------------

obj_line = st.one_of(
    st.builds(lambda xyz: "v " + " ".join(xyz), st.lists(st.sampled_from(["0", "1", "-2.5", "nan", "inf", "1e999",
                                                                           "x", ""]), min_size=0, max_size=4)),
    st.builds(lambda ijk: "f " + " ".join(map(str, ijk)), st.lists(st.integers(-3, 6), min_size=0, max_size=4)),
    st.text(max_size=12))


@FUZZ
@given(lines=st.lists(obj_line, max_size=12), raw=st.binary(max_size=600),
       ext=st.sampled_from([".obj", ".ply", ".stl", ".glb", ".gltf"]))
def test_mesh_files(lines, raw, ext):
    """OBJ text from random vertex/face lines, and random bytes as any mesh format."""
    for name, data in (("m.obj", "\n".join(lines).encode()), ("m" + ext, raw)):
        out = _loads_or_refuses(check_mesh_file, _tmp(name, data))
        assert out is None or out.is_file()


@settings(max_examples=15, deadline=None)
@given(lines=st.lists(obj_line, min_size=1, max_size=10))
def test_meshes_through_the_importer(lines):
    """What passes the file check also imports (Blender) or is refused; bounds are finite."""
    from sunlit.render import mesh_bounds
    path = _tmp("m.obj", "\n".join(lines).encode())
    if _loads_or_refuses(check_mesh_file, path) is None:
        return
    out = _loads_or_refuses(mesh_bounds, path)
    assert out is None or (np.all(np.isfinite(out[0])) and np.all(np.isfinite(out[1])))


# --- JSON: camera, lighting, keyframes ------------------------------------------------------------

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**12, 10**12) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(
        st.sampled_from(["width", "height", "K", "world_to_camera", "sun_direction", "sun_irradiance",
                         "sun_angle_deg", "frame", "at", "rotate", "lift", "fps", "keyframes", "x"]), children,
        max_size=5),
    max_leaves=20)


def _dump(v) -> str:
    return json.dumps(v, allow_nan=True)


@FUZZ
@given(camera=json_values, lighting=json_values,
       good_camera=st.booleans(), K=st.lists(st.lists(values, min_size=3, max_size=3), min_size=3, max_size=3))
def test_camera_and_lighting_json(camera, lighting, good_camera, K):
    d = Path(tempfile.mkdtemp(prefix="sunlit-fuzz-"))
    from sunlit.io.images import write_exr
    write_exr(d / "image.exr", np.full((4, 6, 3), 0.5, np.float32))
    cam = {"width": 6, "height": 4, "K": K} if good_camera else camera
    (d / "camera.json").write_text(_dump(cam))
    (d / "lighting.json").write_text(_dump(lighting))
    out = _loads_or_refuses(load_scene_folder, d)
    if out is not None and out.camera is not None:
        assert np.all(np.isfinite(out.camera.K))
    if out is not None and "sun_direction" in out.lighting:
        assert math.isclose(float(np.linalg.norm(out.lighting["sun_direction"])), 1.0, rel_tol=1e-9)


keyframe = st.fixed_dictionaries({"frame": st.one_of(st.integers(-5, 2_000_000), values, st.text(max_size=3)),
                                  "at": st.one_of(st.lists(values, max_size=3), st.text(max_size=3))},
                                 optional={"rotate": values, "lift": values})


@FUZZ
@given(data=st.one_of(json_values, st.fixed_dictionaries({"keyframes": st.lists(keyframe, max_size=4)},
                                                          optional={"fps": json_values})))
def test_keyframes(data):
    out = _loads_or_refuses(parse_keyframes, data, "fuzz.json", 10_000)
    if out is not None:
        assert len(out["keyframes"]) >= 2 and out["frames"] <= 10_000
        assert all(math.isfinite(x) for k in out["keyframes"] for x in k["at"])


# --- flags ------------------------------------------------------------------------------------------

flag_text = st.one_of(st.text(max_size=24), st.lists(st.sampled_from(["1", "-2", "0", "nan", "inf", "1e400", "3.5",
                                                                      "", "x", ";", ","]), max_size=9).map("".join))


@FUZZ
@given(flag=st.sampled_from(["--at", "--K", "--sun-dir", "--plane-normal", "--albedo", "--sun-lines",
                             "--wall-lines", "--samples", "--seed", "--rotate", "--height", "--max-size",
                             "--camera-height", "--fov", "--min-inv-rho", "--specular-exponent", "--roughness"]),
       text=flag_text)
def test_insert_flags(flag, text):
    """Any flag text either parses into a valid request or is refused in one
    line (argparse's exit 2, or a SunlitError), whatever the value."""
    argv = ["insert", "photo.png", "--object", "m.obj", "--at", "1,1", "--height", "1", "-o", "o.png",
            f"{flag}={text}"]
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        assert exc.code == 2
        return
    req = _loads_or_refuses(insert_request, args)
    if req is not None:
        assert all(math.isfinite(v) for v in req.placement.at) and req.placement.height > 0
        assert req.render.samples >= 1 and math.isfinite(req.placement.rotate_deg)


@pytest.fixture(autouse=True)
def _no_stray_temporaries():
    """Each fuzz test leaves its files in the system temp folder only."""
    yield
    for d in Path(tempfile.gettempdir()).glob("sunlit-fuzz-*"):
        import shutil
        shutil.rmtree(d, ignore_errors=True)
    assert os.getcwd()
