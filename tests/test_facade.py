"""The Python facade does what the command line does, in as many steps."""
import json

import numpy as np
import pytest

import sunlit
from sunlit.cli import main
from sunlit.data import bundled_mesh
from sunlit.errors import ParameterError, SunlitWarning
from sunlit.io.images import read_image, write_exr


def test_insert_matches_the_command_line(floor_scene, tmp_path):
    rec = sunlit.insert(object=bundled_mesh(), at=(16, 20), height=0.3, output=tmp_path / "py.png",
                        scene=floor_scene, samples=2, seed=3, rotate_deg=30)
    assert main(["insert", "--scene", str(floor_scene), "--object", str(bundled_mesh()), "--at", "16,20",
                 "--height", "0.3", "--samples", "2", "--seed", "3", "--rotate", "30",
                 "-o", str(tmp_path / "cli.png")]) == 0
    cli = json.loads((tmp_path / "cli.json").read_text())
    for key in ("plane_point", "plane_normal", "object_to_camera", "sun_direction", "samples", "seed"):
        np.testing.assert_allclose(rec[key], cli[key], atol=1e-12)
    np.testing.assert_array_equal(read_image(tmp_path / "py.png"), read_image(tmp_path / "cli.png"))
    with pytest.raises(ParameterError, match="unknown insertion option 'sampels'"):
        sunlit.insert(object=bundled_mesh(), at=(16, 20), height=0.3, output=tmp_path / "x.png",
                      scene=floor_scene, sampels=2)
    with pytest.raises(ParameterError, match="method"):
        sunlit.insert(object=bundled_mesh(), at=(16, 20), height=0.3, output=tmp_path / "x.png",
                      scene=floor_scene, method="magic")


def test_subpixel_click_moves_the_plane_point(floor_scene, tmp_path):
    """SPEC: --at c,r is the continuous coordinate (c + 0.5, r + 0.5); the
    plane point is the floor point on that exact ray (closed form: y = 1)."""
    rec = sunlit.insert(object=bundled_mesh(), at=(16.25, 19.75), height=0.3, output=tmp_path / "o.png",
                        scene=floor_scene, samples=1)
    x, y = 16.25 + 0.5, 19.75 + 0.5
    ray = np.array([(x - 16) / 30.0, (y - 12) / 30.0, 1.0])
    np.testing.assert_allclose(rec["plane_point"], ray / ray[1], rtol=1e-6)   # (depth.exr is float32)
    assert rec["pixel"] == [16.25, 19.75]


def test_load_scene_and_estimate_sun(floor_scene, capsys):
    sf = sunlit.load_scene(floor_scene)
    assert sf.image.shape == (24, 32, 3) and sf.given >= {"camera", "depth", "normal", "envmap", "lighting"}
    small = sunlit.load_scene(floor_scene, max_size=16)
    assert small.image.shape == (12, 16, 3) and small.camera.width == 16 and small.scale == 0.5
    # a sun patch on the floor: the right half lit 3x
    s = np.full((24, 32, 3), 0.3, np.float32)
    s[12:, 16:] = 0.9
    write_exr(floor_scene / "shading.exr", s)
    rec = sunlit.estimate_sun(scene=floor_scene)
    assert main(["sun", "--scene", str(floor_scene)]) == 0
    printed = json.loads(capsys.readouterr().out)
    run, run_py = printed.pop("run"), rec.pop("run")        # how each was called: the only difference
    assert printed == json.loads(json.dumps(rec))
    assert (run["called_as"], run_py["called_as"]) == ("command line", "python")
    assert run["inputs"] == run_py["inputs"] and run["options"] == run_py["options"]


def test_render_is_the_renderer(floor_scene):
    from sunlit.scene import Envmap, RenderSettings, Scene
    sf = sunlit.load_scene(floor_scene)
    r = sunlit.render(Scene(camera=sf.camera, envmap=Envmap(np.full((8, 16, 3), 0.5, np.float32)),
                            settings=RenderSettings(samples=1, denoise=False, transparent_film=False)))
    assert r.combined.shape == (24, 32, 4)
    np.testing.assert_allclose(r.combined[..., :3], 0.5, atol=1e-3)     # the camera sees the uniform world


def test_library_warns_instead_of_printing(floor_scene, tmp_path, capsys):
    """No sun/shadow edge on the (uniform) ground for the outdoor shadow
    matte is a SunlitWarning; the CLI prints it as one line, the library
    prints nothing."""
    (floor_scene / "shading_sun.exr").unlink()
    lighting = json.loads((floor_scene / "lighting.json").read_text())
    (floor_scene / "lighting.json").write_text(json.dumps({**lighting, "sun_irradiance": [3, 3, 3]}))
    with pytest.warns(SunlitWarning, match="no sunlit/shadowed ground"):
        sunlit.insert(object=bundled_mesh(), at=(16, 20), height=0.3, output=tmp_path / "o.png",
                      scene=floor_scene, samples=1, method="outdoor")
    assert capsys.readouterr().err == ""
    assert main(["insert", "--scene", str(floor_scene), "--method", "outdoor", "--object", str(bundled_mesh()),
                 "--at", "16,20", "--height", "0.3", "--samples", "1", "-o", str(tmp_path / "c.png")]) == 0
    warn = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(warn) == 1 and warn[0].startswith("sunlit: warning: no sunlit/shadowed ground")


def test_lights_facade_equals_the_command_line(tmp_path):
    pano = np.zeros((64, 128, 3), np.float32)
    pano[20, 30] = 500.0
    pano[40, 100] = 200.0
    write_exr(tmp_path / "p.exr", pano)
    rec = sunlit.lights(tmp_path / "p.exr", tmp_path / "a.json")
    assert main(["lights", str(tmp_path / "p.exr"), "-o", str(tmp_path / "b.json")]) == 0
    cli = json.loads((tmp_path / "b.json").read_text())
    assert [r["direction"] for r in rec["lights"]] == [r["direction"] for r in cli["lights"]]
    assert len(rec["lights"]) == 2 and rec["lights"][0]["type"] == "directional"


# --- every command has its facade function: the same result, the same one-line error -------------

def _same_error(capsys, call, argv, *words):
    """``call()`` raises a SunlitError whose message is the command line's one error line."""
    from sunlit.errors import SunlitError
    with pytest.raises(SunlitError) as exc:
        call()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"sunlit: error: {exc.value}"], err
    for w in words:
        assert w in err[0], err
    return err[0]


def test_calibrate_and_decompose_match_the_command_line(floor_scene, box_room, tmp_path, capsys):
    from sunlit.io.images import write_image
    photo = tmp_path / "room.png"
    write_image(photo, np.clip(box_room.image, 0, 1))
    rec = sunlit.calibrate(photo, max_size=160, camera_height=1.4)
    assert main(["calibrate", str(photo), "--max-size", "160", "--camera-height", "1.4"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed.pop("run")["options"] == rec.pop("run")["options"]      # how each was called differs
    assert printed == json.loads(json.dumps(rec))
    assert rec["camera_height"] == 1.4
    _same_error(capsys, lambda: sunlit.calibrate(photo, fov_deg=50, K=(30, 30, 16, 12)),
                ["calibrate", str(photo), "--fov", "50", "--K", "30,30,16,12"], "--fov or --K")
    rec = sunlit.decompose(output=tmp_path / "py", scene=floor_scene, method="retinex")
    assert main(["decompose", "--scene", str(floor_scene), "--method", "retinex", "-o", str(tmp_path / "cli")]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert {k: v for k, v in cli.items() if k not in ("folder", "run")} == {
        k: v for k, v in json.loads(json.dumps(rec)).items() if k not in ("folder", "run")}
    np.testing.assert_array_equal(read_image(tmp_path / "py" / "albedo.exr"),
                                  read_image(tmp_path / "cli" / "albedo.exr"))
    _same_error(capsys, lambda: sunlit.decompose(output=tmp_path / "x"), ["decompose", "-o", str(tmp_path / "x")],
                "IMAGE")


def test_each_command_s_facade_refuses_as_the_command_does(floor_scene, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bunny = str(bundled_mesh())
    _same_error(capsys, lambda: sunlit.animate(object=bunny, height=0.3, path="p.json", output="a.mp4",
                                               scene=floor_scene, jobs=-1),
                ["animate", "--scene", str(floor_scene), "--object", bunny, "--height", "0.3", "--path", "p.json",
                 "--jobs", "-1", "-o", "a.mp4"], "--jobs")
    with pytest.raises(ParameterError, match="--shadow-refine is an option of --method projective; "
                                             "--method outdoor ignores it"):      # animate: the outdoor method
        sunlit.animate(object=bunny, height=0.3, path="p.json", output="a.mp4", scene=floor_scene,
                       shadow_refine="none")
    _same_error(capsys, lambda: sunlit.intrinsics("photos", "out", sky="perez", sun="auto", rays=2),
                ["intrinsics", "photos", "--sky", "perez", "--sun", "auto", "--rays", "2", "-o", "out"], "--rays")
    _same_error(capsys, lambda: sunlit.edit(tmp_path / "layers", "a.jpg", "o.png"),
                ["edit", str(tmp_path / "layers"), "--view", "a.jpg", "-o", "o.png"], "no edit asked for")
    _same_error(capsys, lambda: sunlit.make_dataset("scans", "objects", "ds", jobs=0),
                ["dataset", "make", "--scans", "scans", "--objects", "objects", "-o", "ds", "--jobs", "0"], "--jobs")
    _same_error(capsys, lambda: sunlit.check_dataset(tmp_path), ["dataset", "check", str(tmp_path)],
                "not a BOP dataset")
    _same_error(capsys, lambda: sunlit.show_dataset(tmp_path, "s.png", count=0),
                ["dataset", "show", str(tmp_path), "-o", "s.png", "--count", "0"], "--count")
    _same_error(capsys, lambda: sunlit.make_benchmark("b", cases=0), ["bench", "make", "b", "--cases", "0"],
                "--cases")
    _same_error(capsys, lambda: sunlit.run_benchmark(tmp_path), ["bench", "run", str(tmp_path)],
                "no benchmark cases")
    _same_error(capsys, lambda: sunlit.run_benchmark(tmp_path, method="outdoor", unseen_fill="mean"),
                ["bench", "run", str(tmp_path), "--method", "outdoor", "--unseen-fill", "mean"],
                "--unseen-fill is an option of --method projective; --method outdoor ignores it")
    _same_error(capsys, lambda: sunlit.demo(size=4), ["demo", "--size", "4"], "--size")
    _same_error(capsys, lambda: sunlit.serve_studio(root=tmp_path / "missing"),
                ["studio", "--root", str(tmp_path / "missing")], "not a folder")
    _same_error(capsys, lambda: sunlit.lights(tmp_path / "p.exr", "l.json", panorama_width=1001),
                ["lights", str(tmp_path / "p.exr"), "-o", "l.json", "--panorama-width", "1001"], "must be even")
    _same_error(capsys, lambda: sunlit.estimate_sun(scene=floor_scene, at=(float("nan"), 3.0)),
                ["sun", "--scene", str(floor_scene), "--at", "nan,3"], "--at")
    with pytest.raises(ParameterError, match="unknown option 'sampels'"):
        sunlit.demo(sampels=3)
    assert not [p for p in tmp_path.iterdir() if p.name != "scene"]


def test_every_command_has_a_documented_facade_function():
    from sunlit import cli
    for name in ("insert", "animate", "estimate_sun", "calibrate", "decompose", "intrinsics", "edit", "lights",
                 "make_dataset", "check_dataset", "show_dataset", "make_benchmark", "run_benchmark", "demo",
                 "serve_studio", "load_scene", "run_insertion"):
        fn = getattr(sunlit, name)
        assert "Parameters\n" in fn.__doc__ and "Examples\n" in fn.__doc__ and "{options}" not in fn.__doc__, name
        assert name in sunlit.__all__
    assert "samples : int, default 64; ``--samples``" in sunlit.insert.__doc__      # generated from the schema
    assert "sun_scribbles : path" in sunlit.insert.__doc__ and "rays : int, default 64" in sunlit.intrinsics.__doc__
    assert set(cli.COMMANDS) >= {"insert", "animate", "sun", "calibrate", "decompose", "intrinsics", "edit", "lights",
                                 "demo", "bench make", "bench run", "dataset make", "dataset check", "dataset show",
                                 "studio"}


# --- logging: the library logs, the command line shows it (or not) ----------------------------------

def _pano(tmp_path):
    pano = np.zeros((64, 128, 3), np.float32)
    pano[20, 30] = 500.0
    write_exr(tmp_path / "p.exr", pano)
    return tmp_path / "p.exr"


def test_quiet_and_verbose(tmp_path, capsys):
    import logging
    pano = _pano(tmp_path)
    assert main(["lights", str(pano), "-o", str(tmp_path / "a.json")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"sunlit: wrote {tmp_path / 'a.json'}: 1 lights")
    for argv in (["--quiet", "lights", str(pano), "-o", str(tmp_path / "b.json")],
                 ["lights", str(pano), "-o", str(tmp_path / "c.json"), "-q"]):
        assert main(argv) == 0
        assert capsys.readouterr().err == ""
    assert main(["-q", "lights", str(pano), "-o", str(tmp_path / "d.json"), "-v"]) == 2
    assert capsys.readouterr().err.strip() == "sunlit: error: give --quiet or --verbose, not both"
    # errors still show with --quiet; the handler is gone after each run
    assert main(["-q", "lights", str(pano), "-o", str(tmp_path / "e.txt")]) == 2
    assert capsys.readouterr().err.startswith("sunlit: error:")
    assert [type(h) for h in logging.getLogger("sunlit").handlers] == [logging.NullHandler]
    assert logging.getLogger("sunlit").propagate


def test_other_libraries_warnings_and_logs_only_with_verbose(tmp_path, capsys, monkeypatch):
    import logging
    import warnings

    def noisy(image, **options):
        warnings.warn("a deprecation somewhere", DeprecationWarning, stacklevel=1)
        warnings.warn("the estimate is weak", SunlitWarning, stacklevel=1)
        logging.getLogger("somelib").warning("somelib chatter")
        logging.getLogger("sunlit.pipelines.photo").debug("a debug note")
        return {"ok": True}
    monkeypatch.setattr(sunlit, "calibrate", noisy)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        assert main(["calibrate", "p.png"]) == 0
        out = capsys.readouterr()
        assert json.loads(out.out) == {"ok": True}
        assert out.err.splitlines() == ["sunlit: warning: the estimate is weak"]
        assert main(["calibrate", "p.png", "--verbose"]) == 0
        err = capsys.readouterr().err.splitlines()
        assert "sunlit: warning: the estimate is weak" in err and "sunlit: debug: a debug note" in err
        assert "sunlit: debug: somelib: somelib chatter" in err
        assert any(ln.startswith("sunlit: debug: DeprecationWarning: a deprecation somewhere") for ln in err)
        assert main(["calibrate", "p.png", "--quiet"]) == 0
        assert capsys.readouterr().err.splitlines() == ["sunlit: warning: the estimate is weak"]


def test_library_code_never_prints():
    """No print() and no `say` callbacks in the library (the command line and its reports aside)."""
    import ast
    from pathlib import Path
    root = Path(sunlit.__file__).parent
    bad = []
    for p in root.rglob("*.py"):
        rel = p.relative_to(root).as_posix()
        if rel in ("cli.py", "pipelines/dataset.py"):
            continue            # the command line reports; the dataset driver is converted in its own branch
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
                bad.append(f"{rel}:{node.lineno} print")
            if isinstance(node, ast.arg) and node.arg == "say":
                bad.append(f"{rel}:{node.lineno} say=")
    assert not bad, bad
