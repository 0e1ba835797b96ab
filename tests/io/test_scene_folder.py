"""Tests for sunlit.io.scene_folder: round trip and the input checks."""
import json

import numpy as np
import pytest

from sunlit.errors import InputFileError, ParameterError
from sunlit.geometry.camera import Camera
from sunlit.io.images import read_exr_channels, write_exr, write_ldr
from sunlit.io.scene_folder import SceneFolder, load_scene_folder, write_scene_folder

H, W = 6, 8


def _camera():
    return Camera(K=[[10.0, 0, W / 2], [0, 10.0, H / 2], [0, 0, 1]], width=W, height=H)


def _full_scene():
    rng = np.random.default_rng(1)
    n = rng.standard_normal((H, W, 3)).astype(np.float32)
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    n[0, 0] = 0  # unknown normal
    depth = (rng.random((H, W)) * 5 + 1).astype(np.float32)
    depth[1, 2] = 0  # unknown depth
    rgb = lambda s: (rng.random((H, W, 3)) * s).astype(np.float32)
    sun, env = rgb(3), rgb(1)
    return SceneFolder(
        path=None, image=rgb(1), camera=_camera(), depth=depth, normal=n,
        albedo=rgb(1), shading=sun + env, shading_sun=sun, shading_env=env,
        envmap=(rng.random((4, 8, 3)) * 100).astype(np.float32),
        lighting={"sun_direction": [0.0, -1.0, 0.0], "sun_irradiance": [3.0, 3.0, 2.5],
                  "sun_angle_deg": 0.53})


def test_round_trip_all_maps_equal(tmp_path):
    scene = _full_scene()
    folder = write_scene_folder(tmp_path / "scene", scene, image_format="exr")
    names = sorted(p.name for p in folder.iterdir())
    assert names == sorted(["image.exr", "camera.json", "depth.exr", "normal.exr", "albedo.exr",
                            "shading.exr", "shading_sun.exr", "shading_env.exr", "envmap.exr",
                            "lighting.json"])
    assert read_exr_channels(folder / "depth.exr")[0] == ["Y"]  # single channel per SPEC
    back = load_scene_folder(folder)
    assert back.path == folder and back.image_path == folder / "image.exr"
    assert (back.height, back.width) == (H, W)
    for name in ("image", "depth", "albedo", "shading", "shading_sun", "shading_env", "envmap"):
        np.testing.assert_array_equal(getattr(back, name), getattr(scene, name), err_msg=name)
    np.testing.assert_allclose(back.normal, scene.normal, atol=1e-6)
    assert np.all(back.normal[0, 0] == 0)
    np.testing.assert_array_equal(back.camera.K, scene.camera.K)
    assert (back.camera.width, back.camera.height) == (W, H)
    assert back.lighting == scene.lighting
    assert all(back.has(n) for n in ("camera", "depth", "envmap", "lighting"))


def test_round_trip_png_image_and_minimal_folder(tmp_path):
    scene = SceneFolder(path=None, image=np.full((H, W, 3), 0.5, np.float32))
    folder = write_scene_folder(tmp_path / "s", scene)
    assert sorted(p.name for p in folder.iterdir()) == ["image.png"]
    back = load_scene_folder(folder)
    # 0.5 linear -> sRGB 0.735357 -> code 188 -> linear 0.5029
    np.testing.assert_allclose(back.image, ((188 / 255 + 0.055) / 1.055) ** 2.4, atol=1e-6)
    assert back.camera is None and back.depth is None and back.lighting == {}
    assert not back.has("depth") and not back.has("lighting")
    with pytest.raises(InputFileError, match=r"s/envmap\.exr is missing: needed for the given mode"):
        back.require("envmap", why="the given mode")
    with pytest.raises(InputFileError, match=r"camera\.json, .*depth\.exr are missing"):
        back.require("camera", "depth")
    with pytest.raises(ParameterError):
        back.has("nonsense")


def _folder_with_image(tmp_path, name="scene"):
    folder = tmp_path / name
    folder.mkdir()
    write_ldr(folder / "image.png", np.full((H, W, 3), 0.25, np.float32))
    return folder


def test_size_mismatch_names_the_file(tmp_path):
    folder = _folder_with_image(tmp_path)
    write_exr(folder / "albedo.exr", np.ones((H, W + 1, 3), np.float32))
    with pytest.raises(InputFileError, match=rf"albedo\.exr: is {W + 1}x{H} .* image .*image\.png is {W}x{H}"):
        load_scene_folder(folder)


def test_depth_nonfinite_and_nonpositive_become_zero(tmp_path):
    folder = _folder_with_image(tmp_path)
    depth = np.full((H, W), 2.0, np.float32)
    depth[0, 0], depth[0, 1], depth[0, 2], depth[0, 3] = np.nan, np.inf, -1.0, 0.0
    write_exr(folder / "depth.exr", np.repeat(depth[..., None], 3, axis=2))  # three equal channels
    d = load_scene_folder(folder).depth
    assert d.shape == (H, W) and d.dtype == np.float32
    assert d[0, :4].tolist() == [0, 0, 0, 0]
    assert np.all(d[1:] == 2.0)


def test_nan_in_other_maps_is_an_error(tmp_path):
    folder = _folder_with_image(tmp_path)
    s = np.ones((H, W, 1), np.float32)
    write_exr(folder / "shading.exr", s)
    assert load_scene_folder(folder).shading.shape == (H, W, 3)  # 1 channel expanded
    s[2, 2] = np.nan
    write_exr(folder / "shading.exr", s)
    with pytest.raises(InputFileError, match=r"shading\.exr: contains 1 NaN/inf"):
        load_scene_folder(folder)


def test_normals_renormalised(tmp_path):
    folder = _folder_with_image(tmp_path)
    n = np.zeros((H, W, 3), np.float32)
    n[..., 2] = -3.0
    n[0, 0] = 0
    write_exr(folder / "normal.exr", n)
    back = load_scene_folder(folder).normal
    assert np.all(back[0, 0] == 0)
    np.testing.assert_allclose(back[1:, :, 2], -1.0)


def _write_camera(folder, **data):
    (folder / "camera.json").write_text(json.dumps(data))


def test_camera_json_checks(tmp_path):
    folder = _folder_with_image(tmp_path)
    K = [[10.0, 0, 4], [0, 10.0, 3], [0, 0, 1]]
    _write_camera(folder, width=W * 2, height=H * 2, K=K)
    with pytest.raises(InputFileError, match=rf"camera\.json: says the image is {2 * W}x{2 * H} .* {W}x{H}"):
        load_scene_folder(folder)
    _write_camera(folder, width=W, height=H, K=[[-10.0, 0, 4], [0, 10.0, 3], [0, 0, 1]])
    with pytest.raises(InputFileError, match=r"camera\.json: focal lengths"):
        load_scene_folder(folder)
    _write_camera(folder, width=W, height=H, K=[[10.0, 0], [0, 10.0]])
    with pytest.raises(InputFileError, match=r"camera\.json: K must be a 3x3"):
        load_scene_folder(folder)
    _write_camera(folder, width=W, height=H)
    with pytest.raises(InputFileError, match=r"camera\.json: lacks K"):
        load_scene_folder(folder)
    (folder / "camera.json").write_text('{"width": 8, "height": ')
    with pytest.raises(InputFileError, match=r"camera\.json: is not valid JSON"):
        load_scene_folder(folder)
    _write_camera(folder, width=W, height=H, K=K)
    assert load_scene_folder(folder).camera.K[0, 0] == 10.0


def test_lighting_json(tmp_path):
    folder = _folder_with_image(tmp_path)
    (folder / "lighting.json").write_text(json.dumps({"sun_direction": [0, -3, 4], "exposure": 2}))
    lighting = load_scene_folder(folder).lighting
    assert lighting["sun_direction"] == pytest.approx([0.0, -0.6, 0.8])
    assert lighting["exposure"] == 2
    (folder / "lighting.json").write_text(json.dumps({"sun_direction": [0, 0, 0]}))
    with pytest.raises(InputFileError, match=r"lighting\.json: sun_direction"):
        load_scene_folder(folder)
    (folder / "lighting.json").write_text("{not json")
    with pytest.raises(InputFileError, match=r"lighting\.json: is not valid JSON"):
        load_scene_folder(folder)


def test_image_argument_and_missing_image(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputFileError, match="no image.png or image.exr"):
        load_scene_folder(empty)
    other = _folder_with_image(tmp_path, "other")
    scene = load_scene_folder(empty, image=other / "image.png")
    assert scene.image_path == other / "image.png" and scene.image.shape == (H, W, 3)
    scene = load_scene_folder(None, image=np.zeros((H, W, 3), np.float32))
    assert scene.path is None and scene.image_path is None
    with pytest.raises(InputFileError, match="not found"):
        load_scene_folder(tmp_path / "nowhere")
    # Both photographs present: ambiguous.
    write_exr(other / "image.exr", np.zeros((H, W, 3), np.float32))
    with pytest.raises(InputFileError, match="both image.png and image.exr"):
        load_scene_folder(other)
    # Writing a PNG scene over it removes the stale EXR photograph.
    write_scene_folder(other, SceneFolder(path=None, image=np.zeros((H, W, 3), np.float32)))
    assert not (other / "image.exr").exists()
    assert load_scene_folder(other).image_path.name == "image.png"


def test_envmap_that_is_not_equirectangular_is_named(tmp_path):
    import numpy as np
    import pytest

    from sunlit.errors import InputFileError
    from sunlit.io.images import write_exr, write_ldr
    from sunlit.io.scene_folder import load_scene_folder
    write_ldr(tmp_path / "image.png", np.full((8, 8, 3), 0.5, np.float32))
    write_exr(tmp_path / "envmap.exr", np.ones((16, 16, 3), np.float32))
    with pytest.raises(InputFileError, match="envmap.exr.*16x16"):
        load_scene_folder(tmp_path)
