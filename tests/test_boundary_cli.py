"""The command line's boundary, round 2 (issue 31, classes 2-5 and 8): every path and number is
checked before it reaches native code; an error is one line whatever the message or the library
around it; no output ever overwrites an input or mixes into a folder; a refused or interrupted
run leaves nothing. Each option class is generated from the option schema, so a new option is
covered without a new test."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import sunlit
from sunlit import options as opt
from sunlit.cli import main
from sunlit.errors import InputFileError, ParameterError
from sunlit.io.images import write_image
from sunlit.options.schema import argv_of
from sunlit.validate import NAME_MAX, PATH_MAX, check_path

SUNLIT = [sys.executable, "-m", "sunlit"]

#: Every command's options, and the values of a request it would accept (paths need not exist:
#: each test below is refused before anything is read).
TABLES = {"insert": opt.INSERT, "animate": opt.ANIMATE, "sun": opt.SUN, "calibrate": opt.CALIBRATE,
          "decompose": opt.DECOMPOSE, "intrinsics": opt.INTRINSICS, "edit": opt.EDIT, "lights": opt.LIGHTS,
          "demo": opt.DEMO, "bench make": opt.BENCH_MAKE, "bench run": opt.BENCH_RUN,
          "dataset make": opt.DATASET_MAKE, "dataset check": opt.DATASET_CHECK, "dataset show": opt.DATASET_SHOW}
BASE = {"insert": {"image": "photo.png", "object": "m.obj", "at": (1, 1), "height": 1.0, "output": "out.png"},
        "animate": {"image": "photo.png", "object": "m.obj", "height": 1.0, "path": "p.json", "output": "out.mp4"},
        "sun": {"image": "photo.png"}, "calibrate": {"image": "photo.png"},
        "decompose": {"image": "photo.png", "output": "layers"},
        "intrinsics": {"photos": "photos", "sky": "perez", "sun": "auto", "output": "layers"},
        "edit": {"layers": "layers", "view": "a.jpg", "sunset": 0.5, "output": "out.png"},
        "lights": {"source": "pano.exr", "output": "lights.json"}, "demo": {"output": "demo"},
        "bench make": {"out": "bench"}, "bench run": {"dir": "bench"},
        "dataset make": {"scans": "scans", "objects": "objects", "output": "ds"},
        "dataset check": {"dir": "ds"}, "dataset show": {"dir": "ds", "output": "sheet.png"}}
#: Values a path option needs beside it (options that go together or exclude another).
WITH = {"sun_scribbles": {"shadow_scribbles": "shadow.png", "method": "outdoor"},
        "shadow_scribbles": {"sun_scribbles": "sunlit.png", "method": "outdoor"},
        "material_strokes": {"method": "outdoor"}, "envmap": {"sky": None}, "recolour": {"albedo": (0.5, 0.5, 0.5)}}


def _argv(cmd: str, **values) -> list:
    """The command line of ``cmd`` with its base values and ``values`` (by keyword; None drops one)."""
    merged = {k: v for k, v in {**BASE[cmd], **values}.items() if v is not None}
    return [*cmd.split(), *argv_of(TABLES[cmd], merged)]


def _path_options(output: bool):
    return [(cmd, o) for cmd, table in TABLES.items() for o in table
            if o.kind == "path" and o.cli and o.output == output]


def _one_error(capsys, argv, *words):
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("sunlit: error:"), (argv, err)
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _left(folder: Path) -> list:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# --- class 2: paths native code cannot take, checked at the boundary ----------------------------------

def _undecodable(raw: bytes) -> bool:
    try:
        raw.decode("utf-8")
        return False
    except UnicodeDecodeError:
        return True


#: Names no native library can be handed: bytes of another encoding (surrogate escapes in Python),
#: a NUL character, a name or a path longer than the file system takes.
hostile_names = st.one_of(
    st.binary(min_size=1, max_size=24).filter(lambda b: b"\0" not in b and _undecodable(b)).map(os.fsdecode),
    st.builds(lambda a, b: f"{a}\0{b}", st.text("abc.", max_size=5), st.text("xyz.", max_size=5)),
    st.integers(NAME_MAX + 1, NAME_MAX + 40).map(lambda n: "a" * n + ".png"),
    st.integers(PATH_MAX // 2 + 1, PATH_MAX).map(lambda n: "d/" * n + "x.png"))


PATHS = _path_options(True) + _path_options(False)


@pytest.mark.parametrize("cmd, o", PATHS, ids=[f"{c}:{o.label}" for c, o in PATHS])
@settings(max_examples=int(os.environ.get("SUNLIT_FUZZ_EXAMPLES", "8")), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=hostile_names)
@example(name=os.fsdecode(b"ph\xffoto.png")).via("the probe's")
@example(name="a\0b.png").via("a NUL")
@example(name="a" * 300 + ".png").via("a name of 304 bytes")
@example(name="d/" * 2100 + "x.png").via("a path of 4205 bytes")
def test_every_path_option_refuses_names_native_code_cannot_take(capsys, in_tmp, cmd, o, name):
    """Any path option of any command, given such a name: one line naming the option, exit 2,
    nothing written - never a native crash (the check is made before any file is opened)."""
    extra = {k: v for k, v in WITH.get(o.key, {}).items() if k != o.key}
    _one_error(capsys, _argv(cmd, **{o.key: name}, **extra), o.label)
    assert not _left(in_tmp)


@settings(max_examples=60, deadline=None)
@given(name=st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\0/"), min_size=1,
                    max_size=60))
def test_ordinary_names_pass_the_path_check(name):
    """Any UTF-8 name (accents, CJK, emoji, spaces, newlines) is a path as before."""
    assert check_path("-o", name) == Path(name)
    assert check_path("-o", os.fsencode(name)) == Path(name)


def _crash_free(argv, tmp, **kw):
    r = subprocess.run(SUNLIT + argv, capture_output=True, timeout=300, cwd=tmp,
                       env=dict(os.environ, TMPDIR=str(tmp / "tmp")), **kw)
    err = r.stderr.decode("utf-8", "replace")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("sunlit: error:"), (r.returncode, err)
    assert not list((tmp / "tmp").iterdir()), "a temporary folder was left"
    return lines[0]


def test_non_utf8_input_and_output_names_end_in_one_line_not_sigsegv(tmp_path, floor_scene):
    """OpenCV crashed on such a name (SIGSEGV, nothing on stderr); Blender left its temporary folder."""
    (tmp_path / "tmp").mkdir()
    bad = os.fsdecode(b"ph\xffoto.png")
    write_image(tmp_path / "photo.png", np.full((24, 32, 3), 0.4, np.float32))
    os.rename(tmp_path / "photo.png", tmp_path / bad)          # (OpenCV cannot even write such a name)
    line = _crash_free(["calibrate", bad], tmp_path)
    assert "ph\\xffoto.png" in line and "UTF-8" in line
    from sunlit.data import bundled_mesh
    _crash_free(["insert", "--scene", str(floor_scene), "--object", str(bundled_mesh()), "--at", "16,20",
                 "--height", "0.3", "-o", os.fsdecode(b"out\xfe.png")], tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["tmp", bad, "scene"])


def test_sfm_threads_beyond_what_colmap_can_start(capsys, in_tmp):
    """100000 threads aborted COLMAP with a C++ dump and left its temporary folder."""
    _one_error(capsys, _argv("intrinsics", sfm_threads=100_000), "--sfm-threads", "1024")
    assert not _left(in_tmp)


# --- class 3: finite but absurd numbers, bounded where they enter (every numeric option) -----------

#: Every numeric option of every command (and the Python-only ones), each once.
NUMERIC = list({id(o): o for table in [*TABLES.values(), opt.INSERT_KEYWORDS, opt.DatasetOptions.OPTIONS]
                for o in table if o.kind in ("int", "float", "numbers", "lines", "refs")
                or o.name in ("sun_irradiance", "gray_card_reflectance")}.values())
#: The magnitude no option's value may reach: every number is bounded far below overflow.
SANE = 1e10

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**40, 10**40),
                    st.sampled_from([1e308, -1e308, 1.7e308, 5e-324, -5e-324, 1e-300, 2.0**63, -(2.0**63)]))


def _text(o, vals) -> str:
    k = {"numbers": o.count, "lines": 4, "refs": 5}.get(o.kind, 1)
    vals = (vals * k)[:k] if o.kind != "lines" else (vals * 4)[:4]
    return ",".join(repr(v) for v in vals)


def _flat(value) -> list:
    if isinstance(value, (int, float)):
        return [float(value)]
    return [float(x) for part in value for x in np.ravel(np.asarray(part, np.float64))]


@pytest.mark.parametrize("o", NUMERIC, ids=[f"{o.label}-{i}" for i, o in enumerate(NUMERIC)])
@settings(max_examples=int(os.environ.get("SUNLIT_FUZZ_EXAMPLES", "12")), deadline=None)
@given(vals=st.lists(numbers, min_size=1, max_size=5))
def test_every_numeric_option_is_finite_and_bounded(o, vals):
    """Whatever numbers a numeric option is given (flag text or Python values): refused in one
    message, or finite and of a sane magnitude - no 1e308 reaches the geometry or the renderer."""
    for given_value in (_text(o, vals), vals[0] if o.kind in ("int", "float") else None):
        if given_value is None:
            continue
        try:
            value = o.parse(given_value) if isinstance(given_value, str) else given_value
            value = o.validate(value)
        except (ValueError, ParameterError, OverflowError, TypeError):
            continue
        except Exception as exc:              # argparse's ArgumentTypeError: a one-line flag error
            assert type(exc).__name__ == "ArgumentTypeError", exc
            continue
        if value is None:
            continue
        flat = _flat(value)
        assert all(np.isfinite(flat)) and all(abs(x) <= SANE for x in flat), (o.name, given_value, value)


@pytest.mark.parametrize("argv, flag", [
    (dict(height=1e308), "--height"), (dict(K=(30, 30, 1e308, 12)), "--K"), (dict(K=(30, 30, -1e308, 12)), "--K"),
    (dict(K=(1e-300, 30, 16, 12)), "--K"), (dict(sun_dir=(1e308, -1e308, 0)), "--sun-dir"),
    (dict(at=(1e300, 5)), "--at"), (dict(fov_deg=179), "--fov")])
def test_absurd_numbers_through_the_command_line(capsys, in_tmp, argv, flag):
    """``--height 1e308`` was a NaN traceback in the sunlight map; ``--K`` with 1e308 one in the calibration."""
    _one_error(capsys, _argv("insert", **argv), flag)


def _startup_child(hook_module: str) -> str:
    """A ``sunlit`` process (the console script's entry, sunlit.__main__.run) whose import of
    ``hook_module`` says so and then takes a while: the parent's Ctrl-C lands inside the import."""
    return ("import builtins, sys, time\n"
            "real = builtins.__import__\n"
            "def slow(name, *a, **k):\n"
            f"    if name == {hook_module!r} and not getattr(slow, 'done', False):\n"
            "        slow.done = True\n"
            "        print('importing', flush=True)\n"
            "        time.sleep(30)\n"
            "    return real(name, *a, **k)\n"
            "builtins.__import__ = slow\n"
            "sys.argv = ['sunlit', 'calibrate', 'photo.png']\n"
            "from sunlit.__main__ import run\n"
            "sys.exit(run())\n")


@pytest.mark.parametrize("module", ["sunlit.cli", "numpy"])
def test_ctrl_c_while_python_is_still_importing(tmp_path, module):
    """Ctrl-C while the command line is imported (sunlit.cli), or while main() imports numpy before
    the signal guard is in place: one line and 130, not a KeyboardInterrupt traceback."""
    p = subprocess.Popen([sys.executable, "-c", _startup_child(module)], cwd=tmp_path, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "importing"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert err.strip().splitlines() == ["sunlit: interrupted; nothing written"], err


def test_the_console_script_is_the_guarded_entry():
    import tomllib
    root = Path(__file__).resolve().parents[1]
    scripts = tomllib.loads((root / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"sunlit": "sunlit.__main__:run"}


# --- class 4: accepted bad input, errors on two lines, library lines before our error -------------

def test_height_refs_outside_the_photo(capsys, tmp_path, box_room):
    photo = tmp_path / "room.png"
    write_image(photo, np.clip(box_room.image, 0, 1))               # 320 x 240
    _one_error(capsys, ["calibrate", str(photo), "--height-refs", "100,200,100,120,1.5;1000,1000,1000,-1000,1.5"],
               "--height-refs (reference 2) foot", "outside the 320x240 photo")
    _one_error(capsys, ["calibrate", str(photo), "--height-refs", "100,200,100,-3,1.5"],
               "--height-refs (reference 1) top")


@pytest.mark.parametrize("limit", ["-1", "0"])
def test_dataset_check_limit_must_be_positive(capsys, tmp_path, limit):
    _one_error(capsys, ["dataset", "check", str(tmp_path), "--limit", limit], "--limit")


def test_an_error_that_spans_lines_is_printed_on_one(capsys, monkeypatch):
    """OpenCV's messages hold newlines; the one error line joins them."""
    def fail(*a, **k):
        raise InputFileError("photo.png: cannot be decoded (OpenCV(4.10.0) error: (-215:Assertion failed)\n"
                             "> !_src.empty() in function 'cvtColor'\n)")
    monkeypatch.setattr(sunlit, "calibrate", fail)
    line = _one_error(capsys, ["calibrate", "photo.png"], "photo.png", "cvtColor")
    assert line.endswith("in function 'cvtColor' )")


def test_other_libraries_print_nothing_around_our_lines(capfd, monkeypatch):
    """What native code writes on the descriptors, and what a library prints on Python's stdout
    (Open3D's warnings), is kept apart: stdout holds the JSON only, stderr our lines only;
    --verbose shows it."""
    def chatty(*a, **k):
        os.write(2, b"libpng warning: iCCP: known incorrect sRGB profile\n")
        os.write(1, b"RPly: Unable to open file\n")
        print("\x1b[1;33m[Open3D WARNING] Read PLY failed\x1b[0;m")
        import logging
        logging.getLogger("sunlit.test").info("a line of ours")
        return {"camera": {"width": 4}}
    monkeypatch.setattr(sunlit, "calibrate", chatty)
    assert main(["calibrate", "photo.png"]) == 0
    out, err = capfd.readouterr()
    assert json.loads(out) == {"camera": {"width": 4}}
    assert err.splitlines() == ["sunlit: a line of ours"], err
    assert main(["-v", "calibrate", "photo.png"]) == 0
    out, err = capfd.readouterr()
    assert "libpng warning" in err and "RPly" in out and "[Open3D WARNING]" in out


def _fake_scans(root: Path) -> Path:
    (root / "scans" / "room").mkdir(parents=True)
    (root / "scans" / "room" / "frames.json").write_text('{"frames": []}')
    return root / "scans"


def test_open3d_and_rply_lines_before_our_error(tmp_path):
    """A point cloud as an object: Open3D warned on stdout (RPly on stderr for a cut PLY) before
    our one line; now only our line."""
    scans = _fake_scans(tmp_path)
    objects = tmp_path / "objects"
    objects.mkdir()
    (objects / "cloud.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                       "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                       "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1")
    r = subprocess.run(SUNLIT + ["dataset", "make", "--scans", str(scans), "--objects", str(objects), "-o",
                                 str(tmp_path / "ds")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and r.stdout == "", r.stdout
    assert len(r.stderr.splitlines()) == 1 and "cloud.ply" in r.stderr and "RPly" not in r.stderr, r.stderr
    assert not (tmp_path / "ds").exists()


# --- class 5: no output destroys an input or mixes into a folder ---------------------------------

#: Options a request refuses together whatever their paths (--blend cannot hold the diffusion inpainting).
EXCLUSIVE = {("blend", "diffusion_model")}
PAIRS = [(cmd, out, src) for cmd, out in _path_options(True) for c, src in _path_options(False)
         if c == cmd and (out.key, src.key) not in EXCLUSIVE]


@pytest.mark.parametrize("how", ["same", "inside", "holds", "link"])
@pytest.mark.parametrize("cmd, out, src", PAIRS, ids=[f"{c}:{o.label}:{s.label}" for c, o, s in PAIRS])
def test_no_output_may_touch_an_input(capsys, in_tmp, cmd, out, src, how):
    """Every output option of every command against every input option of it: the same file (or a
    link to it), a file inside the input folder, a folder holding the input. One line, the input
    untouched, nothing written - before any work."""
    keep, ext = b"the user's file", ".blend" if out.key == "blend" else ".dat"      # (--blend: a .blend)
    folder = "folder" + ext
    kept = in_tmp / ("in" + ext if how in ("same", "link") else f"{folder}/in.dat")
    kept.parent.mkdir(exist_ok=True)
    kept.write_bytes(keep)
    if how == "link":
        (in_tmp / ("alias" + ext)).symlink_to(kept)
    src_path, out_path = {"same": ("in" + ext, "in" + ext), "link": ("in" + ext, "alias" + ext),
                          "inside": (folder, f"{folder}/out{ext}"), "holds": (f"{folder}/in.dat", folder)}[how]
    before = _left(in_tmp)
    extra = {k: v for k, v in WITH.get(src.key, {}).items() if k not in (src.key, out.key)}
    _one_error(capsys, _argv(cmd, **{src.key: src_path, out.key: out_path}, **extra), out.label, "input")
    assert _left(in_tmp) == before and kept.read_bytes() == keep


def test_two_outputs_may_not_be_one_file(capsys, in_tmp):
    _one_error(capsys, _argv("lights", overlay="lights.json"), "--overlay", "also")
    _one_error(capsys, _argv("calibrate", overlay="x.png", scene_out="x.png"), "also")


def test_hard_link_to_an_input(capsys, in_tmp):
    (in_tmp / "photo.png").write_bytes(b"keep")
    os.link(in_tmp / "photo.png", in_tmp / "twin.png")
    _one_error(capsys, _argv("sun", overlay="twin.png"), "-o", "photo.png")
    assert (in_tmp / "photo.png").read_bytes() == b"keep"


def test_animate_keeps_its_keyframes_file(capsys, in_tmp, floor_scene):
    """``-o p.mp4`` writes p.json beside it: the keyframes file p.json was overwritten."""
    from sunlit.data import bundled_mesh
    path = in_tmp / "p.json"
    path.write_text(json.dumps({"keyframes": [{"frame": 0, "at": [16, 20]}, {"frame": 3, "at": [10, 20]}]}))
    before = path.read_bytes()
    t0 = time.perf_counter()
    _one_error(capsys, ["animate", "--scene", str(floor_scene), "--object", str(bundled_mesh()), "--height", "0.3",
                        "--path", "p.json", "-o", "p.mp4"], "p.json", "input")
    assert time.perf_counter() - t0 < 5 and path.read_bytes() == before and not (in_tmp / "p.mp4").exists()


def test_dataset_show_into_the_dataset(capsys, in_tmp):
    (in_tmp / "ds" / "train_pbr" / "000000" / "rgb").mkdir(parents=True)
    image = in_tmp / "ds" / "train_pbr" / "000000" / "rgb" / "000000.jpg"
    image.write_bytes(b"an image")
    _one_error(capsys, ["dataset", "show", "ds", "-o", str(image)], "-o", "input folder")
    assert image.read_bytes() == b"an image"


@pytest.mark.parametrize("argv", [
    ["calibrate", "photo.png", "--scene-out", "scene"], ["decompose", "photo.png", "-o", "scene"],
    ["intrinsics", "photos", "--sky", "perez", "--sun", "auto", "-o", "scene"], ["demo", "-o", "scene"],
    ["animate", "photo.png", "--object", "m.obj", "--height", "1", "--path", "p.json", "-o", "scene"]])
def test_a_folder_output_refuses_a_folder_that_holds_files(capsys, in_tmp, argv):
    """Writing a scene folder into an existing one left a mix that no longer loads."""
    (in_tmp / "scene").mkdir()
    (in_tmp / "scene" / "image.png").write_bytes(b"keep")
    (in_tmp / "scene" / "albedo.exr").write_bytes(b"keep too")
    (in_tmp / "photo.png").write_bytes(b"x")
    (in_tmp / "photos").mkdir()
    (in_tmp / "p.json").write_text("{}")
    _one_error(capsys, argv, "scene", "not empty")
    assert sorted(os.listdir(in_tmp / "scene")) == ["albedo.exr", "image.png"]
    assert (in_tmp / "scene" / "image.png").read_bytes() == b"keep"


def test_calibrate_still_writes_into_a_new_or_empty_folder(capsys, tmp_path, box_room):
    photo = tmp_path / "room.png"
    write_image(photo, np.clip(box_room.image, 0, 1))
    (tmp_path / "empty").mkdir()
    for d in ("new", "empty"):
        assert main(["calibrate", str(photo), "--max-size", "160", "--scene-out", str(tmp_path / d)]) == 0
        assert sorted(os.listdir(tmp_path / d)) == ["camera.json", "depth.exr", "image.png", "normal.exr"]
    capsys.readouterr()


# --- class 8: nothing partial - objects checked first, an interrupted bench make leaves nothing ------

@pytest.mark.parametrize("mesh", [
    "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n",                 # flat: Qhull traceback
    "v 0 0 0\nv 0.1 0 0\nv 0.2 0 0\nf 1 2 3\n",                                      # a line
    "v 0 0 0\nv 0.1 0 0\nv nan 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"])  # NaN
def test_dataset_make_checks_every_object_before_writing(capsys, tmp_path, mesh):
    scans = _fake_scans(tmp_path)
    objects = tmp_path / "objects"
    objects.mkdir()
    (objects / "a_box.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\n"
                                       "f 2 3 4\n")
    (objects / "bad.obj").write_text(mesh)
    _one_error(capsys, ["dataset", "make", "--scans", str(scans), "--objects", str(objects), "-o",
                        str(tmp_path / "ds")], "bad.obj")
    assert not (tmp_path / "ds").exists()


@pytest.mark.parametrize("existing", [False, True])
def test_an_interrupted_bench_make_leaves_nothing(tmp_path, existing):
    """Ctrl-C before the first case is whole: exit 130, and neither the new benchmark folder nor
    the objects/ it made is left (the run says nothing was written)."""
    out = tmp_path / "bench"
    if existing:
        out.mkdir()
    p = subprocess.Popen(SUNLIT + ["bench", "make", str(out), "--cases", "1", "--res", "64", "--samples", "1"],
                         stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not (out / "objects").exists() and time.time() - t0 < 120 and p.poll() is None:
        time.sleep(0.02)
    assert (out / "objects").exists(), "bench make did not start"
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=60)[1]
    assert p.returncode == 130, err
    assert "nothing written" in err
    assert _left(tmp_path) == (["bench"] if existing else [])
