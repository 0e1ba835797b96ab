"""End to end through the CLI on a scene sunlit renders itself: the composite
must match the fully path-traced insertion (rendered ground truth), with
exactly one path-traced render per insertion."""
import json

import bpy  # noqa: F401  (a hard dependency: fail, do not skip, if it is broken)
import numpy as np
import pytest

from sunlit.bench.metrics import masked_mse, masked_ssim
from sunlit.bench.synthetic import demo_scene, insertion_pixel, render_insertion_ground_truth, render_scene_folder
from sunlit.cli import main
from sunlit.data import bundled_mesh
from sunlit.geometry.directions import angular_error_deg
from sunlit.io.images import read_image, read_mask
from sunlit.io.scene_folder import write_scene_folder
from sunlit.render.cycles import scene as cycles_scene
from sunlit.scene import Material


@pytest.fixture(scope="module")
def tiny_scene(tmp_path_factory):
    spec = demo_scene(128, 96, samples=16)
    folder = write_scene_folder(tmp_path_factory.mktemp("scene") / "scene", render_scene_folder(spec))
    return spec, folder


def test_insert_matches_path_traced_ground_truth(tiny_scene, tmp_path, monkeypatch):
    spec, folder = tiny_scene
    col, row = insertion_pixel(spec)
    calls = []
    real = cycles_scene.render_passes          # the one render_scene calls
    monkeypatch.setattr(cycles_scene, "render_passes", lambda *a, **k: calls.append(1) or real(*a, **k))
    out = tmp_path / "out.png"
    rc = main(["insert", "--scene", str(folder), "--object", str(bundled_mesh()),
               "--at", f"{col},{row}", "--height", "0.45", "--albedo", "0.75,0.75,0.75",
               "--roughness", "0.4", "--samples", "16", "-o", str(out)])
    assert rc == 0
    assert len(calls) == 1                      # exactly one path-traced render
    record = json.loads(out.with_suffix(".json").read_text())
    for key in ("sun_direction", "sun_direction_initial", "plane_normal", "plane_point",
                "method", "samples", "timings"):
        assert key in record
    np.testing.assert_allclose(record["sun_direction"], spec.sun_direction_cam(), atol=1e-6)
    up = spec.world_to_camera()[:3, :3] @ [0, 0, 1]
    np.testing.assert_allclose(record["plane_normal"], up, atol=1e-3)

    gt, gt_mask, _ = render_insertion_ground_truth(
        spec, bundled_mesh(), 0.45, (col, row),
        material=Material(base_color=(0.75, 0.75, 0.75), roughness=0.4), samples=16)
    comp = read_image(out)
    mask = read_mask(out.with_suffix("").as_posix() + ".mask.png") > 0.5
    iou = (mask & (gt_mask > 0.5)).sum() / (mask | (gt_mask > 0.5)).sum()
    assert iou > 0.85
    assert masked_ssim(comp, gt, gt_mask) > 0.85
    assert masked_mse(comp, gt, gt_mask) < 0.01
    # away from the object and its shadow the photograph itself is kept (only
    # path-tracing noise of the light the object bounces makes the ratio != 1)
    photo = read_image(folder / "image.png")
    far = np.zeros(mask.shape, bool)
    far[:, :20] = True
    diff = np.abs(comp[far] - photo[far])
    assert np.median(diff) < 1e-6 and np.percentile(diff, 95) < 0.01


def test_region_render_equals_the_full_frame(tiny_scene, tmp_path):
    """By default only the region the object, its shadow and its bounce can
    change is path-traced: inside it the composite is the full-frame one
    (bit-identical without the denoiser, same seed), outside it the photo,
    which the full-frame composite also is there but for its noise (8
    samples, no denoiser: scattered fireflies of the shadow-catcher ratio)."""
    spec, folder = tiny_scene
    col, row = insertion_pixel(spec)
    args = ["insert", "--scene", str(folder), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
            "--height", "0.45", "--samples", "8", "--no-denoise"]
    assert main([*args, "-o", str(tmp_path / "region.png")]) == 0
    assert main([*args, "--full-frame", "-o", str(tmp_path / "full.png")]) == 0
    rec = json.loads((tmp_path / "region.json").read_text())
    x0, y0, x1, y1 = rec["render_region"]
    assert 0 < (x1 - x0) * (y1 - y0) < 0.6 * 128 * 96
    assert json.loads((tmp_path / "full.json").read_text())["render_region"] is None
    reg, full = read_image(tmp_path / "region.png"), read_image(tmp_path / "full.png")
    photo = read_image(folder / "image.png")
    np.testing.assert_array_equal(reg[y0:y1, x0:x1], full[y0:y1, x0:x1])
    outside = np.ones(reg.shape[:2], bool)
    outside[y0:y1, x0:x1] = False
    np.testing.assert_array_equal(reg[outside], photo[outside])
    d = np.abs(full[outside] - photo[outside])
    assert d.mean() < 2e-3 and np.percentile(d, 99) < 0.05
    mask = read_mask(tmp_path / "region.mask.png")
    assert mask.sum() > 20 and mask[outside].sum() == 0          # the whole object is in the region


# ---------------------------------------------------------------------------
# a given envmap that shows the sun (issue 28, item 1)
# ---------------------------------------------------------------------------

def _probe_folder(folder, dest, env, lighting=True):
    import shutil

    from sunlit.io.images import write_exr
    shutil.copytree(folder, dest)
    write_exr(dest / "envmap.exr", env)
    if not lighting:
        (dest / "lighting.json").unlink()
    return dest


@pytest.fixture(scope="module")
def probe_scene(tiny_scene, tmp_path_factory):
    """The tiny scene's envmap as a probe shot in sunlight shows it: the sun's disk drawn in (0.53 deg,
    the scene's sun irradiance; the courtyard's probe sees it whole)."""
    from sunlit.bench.synthetic import probe_sun_disk
    spec, folder = tiny_scene
    env, info = probe_sun_disk(spec, read_image(folder / "envmap.exr"))
    assert info["visible_fraction"] == 1.0
    return _probe_folder(folder, tmp_path_factory.mktemp("probe") / "scene", env), env, info


def test_a_probe_that_shows_the_sun_gives_the_sunless_composite(tiny_scene, probe_scene, tmp_path):
    """Eq. 2 integrates the environment *excluding* the sun: with the disk in the given envmap, the
    insertion (the calibrated envmap, S_env_o, the sunlight map, the composite) is the sunless
    envmap's within the fill's difference, and the record says what was removed; left in, the sun
    would be counted twice (the envmap calibration alone shows it)."""
    spec, folder = tiny_scene
    probe, env, info = probe_scene
    col, row = insertion_pixel(spec)
    args = ["insert", "--object", str(bundled_mesh()), "--at", f"{col},{row}", "--height", "0.45",
            "--samples", "8"]
    assert main([*args, "--scene", str(folder), "-o", str(tmp_path / "sunless.png")]) == 0
    assert main([*args, "--scene", str(probe), "-o", str(tmp_path / "probe.png")]) == 0
    a, b = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("sunless", "probe"))
    sun = b["envmap_sun"]
    assert sun["status"] == "sun" and sun["removed"] and not sun["clipped"]
    assert angular_error_deg(sun["direction"], spec.sun_direction_cam()) < 1.0
    np.testing.assert_allclose(sun["irradiance"], info["irradiance_rgb"], rtol=0.02)
    assert sun["angle_to_given_deg"] < 1.0
    assert a["envmap_sun"]["status"] == "not at the given sun" and not a["envmap_sun"]["removed"]
    np.testing.assert_allclose(b["envmap_calibration"], a["envmap_calibration"], rtol=0.01)
    np.testing.assert_allclose(b["shading_env_o"], a["shading_env_o"], rtol=0.01)
    assert b["sunlight_map"] == a["sunlight_map"]
    mask = read_mask(tmp_path / "sunless.mask.png") > 0.5
    assert masked_ssim(read_image(tmp_path / "probe.png"), read_image(tmp_path / "sunless.png"), mask) > 0.99
    # the sun left in: the calibration (S_env of the plane to the photo's) would take it for sky light
    from sunlit.lighting.envmap.from_photo import calibrate_to_shadow
    from sunlit.lighting.envmap.irradiance import shading_from_envmap
    target = np.asarray(a["envmap_calibration"]) * shading_from_envmap(read_image(folder / "envmap.exr"),
                                                                       np.asarray(a["plane_normal"])[None])[0]
    _, f_with_sun = calibrate_to_shadow(env, np.asarray(a["plane_normal"]), target)
    assert np.all(np.asarray(f_with_sun) < 0.5 * np.asarray(a["envmap_calibration"]))


def test_the_probe_gives_the_sun_when_the_folder_does_not(tiny_scene, probe_scene, tmp_path):
    """No lighting.json: the sun's direction is the probe's disk (sun_direction_source says so), not
    an estimate from the shadows."""
    spec, _ = tiny_scene
    probe = _probe_folder(probe_scene[0], tmp_path / "scene", probe_scene[1], lighting=False)
    col, row = insertion_pixel(spec)
    out = tmp_path / "out.png"
    assert main(["insert", "--scene", str(probe), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
                 "--height", "0.45", "--samples", "2", "-o", str(out)]) == 0
    rec = json.loads(out.with_suffix(".json").read_text())
    assert rec["sun_direction_source"] == "envmap sun disk"
    assert angular_error_deg(rec["sun_direction"], spec.sun_direction_cam()) < 1.0


def test_a_probe_with_two_suns_is_refused(tiny_scene, tmp_path, capsys):
    """Two comparable suns and no direction: one line naming --sun-dir, exit 2, nothing written."""
    from sunlit.bench.synthetic import probe_sun_disk
    spec, folder = tiny_scene
    env, _ = probe_sun_disk(spec, read_image(folder / "envmap.exr"))
    v, u = np.argwhere(env.max(axis=2) > 1000)[0]
    patch = env[v - 2:v + 3, u - 2:u + 3]
    env[v - 2:v + 3, u + 62:u + 67] = np.maximum(patch * 0.9, env[v - 2:v + 3, u + 62:u + 67])   # 90 deg away
    probe = _probe_folder(folder, tmp_path / "scene", env, lighting=False)
    col, row = insertion_pixel(spec)
    out = tmp_path / "out.png"
    assert main(["insert", "--scene", str(probe), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
                 "--height", "0.45", "--samples", "2", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sunlit: error:") and "--sun-dir" in err[0], err
    assert not any(tmp_path.glob("out*"))
