"""``sunlit insert --blend``: the assembled Cycles scene saved as a .blend must
re-render in Blender (reopened with ``bpy``, its own settings and compositor)
to the composite sunlit wrote, and hold what a Blender user needs (the
photo's intrinsics, the photo as background, every image packed)."""
import json

import bpy
import numpy as np
import pytest

from sunlit.bench.metrics import masked_ssim
from sunlit.bench.synthetic import demo_scene, insertion_pixel, render_scene_folder
from sunlit.cli import main
from sunlit.data import bundled_mesh
from sunlit.io.images import read_image, read_mask
from sunlit.io.scene_folder import write_scene_folder
from sunlit.render import render_blend


@pytest.fixture(scope="module")
def small_scene(tmp_path_factory):
    spec = demo_scene(96, 72, samples=8)
    folder = write_scene_folder(tmp_path_factory.mktemp("scene") / "scene", render_scene_folder(spec))
    return spec, folder


def _insert(spec, folder, out, *flags):
    col, row = insertion_pixel(spec)
    return main(["insert", "--scene", str(folder), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
                 "--height", "0.45", "--samples", "8", "-o", str(out), "--blend", str(out.with_suffix(".blend")),
                 *flags])


@pytest.mark.parametrize("flags", [["--full-frame"], ["--full-frame", "--shadow-refine", "global"]])
def test_blend_rerenders_to_the_composite(small_scene, tmp_path, flags):
    spec, folder = small_scene
    out = tmp_path / "out.png"
    assert _insert(spec, folder, out, *flags) == 0
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["blend"] == str(out.with_suffix(".blend"))
    render_blend(out.with_suffix(".blend"), tmp_path / "again.png")
    a, b = read_image(out), read_image(tmp_path / "again.png")
    mask = read_mask(out.with_suffix(".mask.png")) > 0.5
    assert mask.sum() > 20
    assert masked_ssim(a, b, mask) >= 0.99
    # the whole frame, shadow and the untouched photo included: 8-bit rounding and denoising only
    diff = np.abs(a - b).max(axis=2)
    assert diff.mean() < 0.004
    assert np.percentile(diff, 99.5) < 0.03
    # what a Blender user opens
    sc = bpy.context.scene
    K = np.array(record["camera_K"])
    cam = sc.camera.data
    assert cam.lens / cam.sensor_width * spec.width == pytest.approx(K[0, 0], rel=1e-4)
    assert (sc.render.resolution_x, sc.render.resolution_y) == (spec.width, spec.height)
    assert not sc.render.use_border
    assert cam.background_images[0].image.name == "photo"
    assert all(img.packed_file is not None for img in bpy.data.images if img.source == "FILE")
    assert any(o.is_shadow_catcher for o in sc.objects if o.type == "MESH")
    assert sc.cycles.samples == 8


def test_blend_of_a_region_render_is_the_full_frame(small_scene, tmp_path):
    """The default (region) render: the .blend renders every pixel; the object is the same
    within the denoiser's difference at the region's border."""
    spec, folder = small_scene
    out = tmp_path / "out.png"
    assert _insert(spec, folder, out) == 0
    render_blend(out.with_suffix(".blend"), tmp_path / "again.png")
    a, b = read_image(out), read_image(tmp_path / "again.png")
    mask = read_mask(out.with_suffix(".mask.png")) > 0.5
    assert masked_ssim(a, b, mask) >= 0.98


@pytest.mark.parametrize("flags, message", [
    (["--composite", "additive"], "--blend needs --composite ratio"),
    (["--shadows", "texture", "--method", "outdoor"], "--blend needs --shadows sunlight_map"),
])
def test_blend_refused_where_it_cannot_hold_the_composite(small_scene, tmp_path, capsys, flags, message):
    spec, folder = small_scene
    out = tmp_path / "out.png"
    assert _insert(spec, folder, out, *flags) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())


def test_blend_suffix_checked(small_scene, tmp_path, capsys):
    spec, folder = small_scene
    col, row = insertion_pixel(spec)
    rc = main(["insert", "--scene", str(folder), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
               "--height", "0.45", "-o", str(tmp_path / "o.png"), "--blend", str(tmp_path / "o.txt")])
    assert rc == 2
    assert "must end in .blend" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_save_envmap_writes_the_envmap_the_object_was_lit_with(small_scene, tmp_path):
    """--save-envmap: OUT.envmap.exr is the scene's envmap times the record's calibration factors."""
    from sunlit.io.images import read_exr
    spec, folder = small_scene
    col, row = insertion_pixel(spec)
    out = tmp_path / "o.png"
    rc = main(["insert", "--scene", str(folder), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
               "--height", "0.45", "--samples", "2", "-o", str(out), "--save-envmap"])
    assert rc == 0
    rec = json.loads(out.with_suffix(".json").read_text())
    assert rec["extra_outputs"]["envmap"] == "o.envmap.exr"
    got = read_exr(tmp_path / "o.envmap.exr")
    given = read_exr(folder / "envmap.exr")
    f = np.asarray(rec["envmap_calibration"])
    assert got.shape == given.shape and np.allclose(got, given * f, rtol=1e-4, atol=1e-6)
    assert main(["insert", "--scene", str(folder), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
                 "--height", "0.45", "--samples", "2", "-o", str(tmp_path / "p.png")]) == 0
    assert not (tmp_path / "p.envmap.exr").exists()
