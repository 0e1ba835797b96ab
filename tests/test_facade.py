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
    rec = sunlit.estimate_sun(floor_scene)
    assert main(["sun", "--scene", str(floor_scene)]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(rec))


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
