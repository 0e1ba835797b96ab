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


# Read in a fresh Blender (a subprocess): only Blender's own data and functions.
_BLENDER_DUMP = r'''
import json, sys
import bpy, mathutils
from bpy_extras.object_utils import world_to_camera_view
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
sc = bpy.context.scene
cam = sc.camera
plane = sc.objects["proxy_plane"]
points = [mathutils.Vector(p) for p in json.loads(sys.argv[2])]
mapping = [n for n in sc.world.node_tree.nodes if n.type == "MAPPING"]
env = [n for n in sc.world.node_tree.nodes if n.type == "TEX_ENVIRONMENT"]
deps = bpy.context.evaluated_depsgraph_get()
obj_z = [(o.matrix_world @ v.co).z for o in sc.objects if o.type == "MESH" and o.pass_index == 1
         for v in o.evaluated_get(deps).data.vertices]
print("BLENDER:" + json.dumps({
    "plane_vertices": [list(plane.matrix_world @ v.co) for v in plane.data.vertices],
    "plane_normal": list(plane.matrix_world.to_3x3() @ plane.data.polygons[0].normal),
    "camera_matrix": [list(r) for r in cam.matrix_world], "camera_type": cam.data.type,
    "lens": cam.data.lens, "sensor_width": cam.data.sensor_width, "sensor_fit": cam.data.sensor_fit,
    "shift": [cam.data.shift_x, cam.data.shift_y],
    "resolution": [sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage],
    "pixel_aspect": [sc.render.pixel_aspect_x, sc.render.pixel_aspect_y],
    "units": [sc.unit_settings.system, sc.unit_settings.scale_length],
    "view": [list(world_to_camera_view(sc, cam, p)) for p in points],
    "lights": {o.name: [list(r) for r in o.matrix_world] for o in sc.objects if o.type == "LIGHT"},
    "mapping": [mapping[0].vector_type, [list(r) for r in mathutils.Euler(
        mapping[0].inputs["Rotation"].default_value, "XYZ").to_matrix()]] if mapping else None,
    "environment_projection": env[0].projection if env else None,
    "object_z_min": min(obj_z),
}))
'''


def _blender_dump(blend, points):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-c", _BLENDER_DUMP, str(blend), json.dumps([list(p) for p in points])],
                       capture_output=True, text=True, timeout=300)
    lines = [x for x in r.stdout.splitlines() if x.startswith("BLENDER:")]
    assert r.returncode == 0 and lines, r.stderr[-2000:]
    line = lines[0]
    return json.loads(line[len("BLENDER:"):])


def _blender_pixel(d, P):
    """Blender's pinhole: camera-local X right, Y up, looking down -Z; with a horizontal sensor fit
    the frame is W wide at lens / sensor_width, and the shift moves it by shift * W (both axes in
    units of the width). Returns continuous pixel coordinates (0 at the top-left corner) and depth."""
    W, H = d["resolution"][:2]
    Xc = np.linalg.inv(np.array(d["camera_matrix"])) @ np.append(P, 1.0)
    f = d["lens"] / d["sensor_width"]
    x, y = Xc[0] / -Xc[2], Xc[1] / -Xc[2]
    sx, sy = d["shift"]
    return np.array([W * (0.5 + f * x - sx), H / 2 - W * (f * y - sy)]), -Xc[2]


def test_blend_is_a_z_up_metric_world_with_the_photos_camera(small_scene, tmp_path):
    """The .blend as an artist opens it: Z up, metres, the ground (proxy plane) at z = 0 with the
    object standing on it at the origin, the camera above it at its height, Blender's camera
    (matrix_world, lens, sensor, shift) projecting world points where sunlit's K and plane put them,
    the sun and the envmap turned with the world. Checked from Blender's data in a fresh Blender."""
    spec, folder = small_scene
    out = tmp_path / "out.png"
    assert _insert(spec, folder, out, "--full-frame") == 0
    rec = json.loads(out.with_suffix(".json").read_text())
    K = np.array(rec["camera_K"])
    p, n = np.array(rec["plane_point"]), np.array(rec["plane_normal"])
    n = n if n @ -p > 0 else -n                      # the normal on the camera's side: "up"
    height = float(n @ -p)                           # the camera centre (origin) above the plane
    d0 = _blender_dump(out.with_suffix(".blend"), [])
    C = np.array(d0["camera_matrix"])
    assert d0["camera_type"] == "PERSP" and d0["sensor_fit"] in ("HORIZONTAL", "AUTO")
    assert d0["resolution"] == [spec.width, spec.height, 100] and d0["pixel_aspect"] == [1.0, 1.0]
    assert d0["units"] == ["METRIC", 1.0]
    # the ground at z = 0, facing +Z; the camera above it, upright, at its height
    assert np.abs(np.array(d0["plane_vertices"])[:, 2]).max() < 1e-3
    assert np.allclose(d0["plane_normal"], [0, 0, 1], atol=1e-6)
    assert height > 0.1 and C[2, 3] == pytest.approx(height, rel=1e-5)
    assert C[2, 1] > 0                               # the camera's local +Y (up in the photo) points up
    assert d0["object_z_min"] == pytest.approx(0.0, abs=2e-3)    # the object stands on the ground
    # world points in front of the camera: on the ground, and above it
    fwd = -C[:3, 2]
    fwd_h = fwd[:2] / np.linalg.norm(fwd[:2])
    right_h = np.array([fwd_h[1], -fwd_h[0]])
    pts = [np.array([*(C[:2, 3] + r * fwd_h + s * right_h), z])
           for r in (1.5 * height, 3 * height) for s in (-0.3 * height, 0.4 * height) for z in (0.0, 0.3)]
    pts.append(np.zeros(3))                          # the origin: where the object stands
    d = _blender_dump(out.with_suffix(".blend"), pts)
    W, H = spec.width, spec.height
    for P, view in zip(pts, d["view"]):
        uv, depth = _blender_pixel(d, P)
        # Blender's own world_to_camera_view (normalised, y up from the bottom) agrees with the model above
        assert np.allclose(uv, [view[0] * W, (1 - view[1]) * H], atol=1e-3)
        assert depth == pytest.approx(view[2], rel=1e-6)
        # sunlit's K: the camera-space point seen at that pixel and depth is the same world point --
        # its height over sunlit's plane is P.z and its distance to the plane point is |P|
        X = depth * np.linalg.solve(K, [uv[0], uv[1], 1.0])
        assert float(n @ (X - p)) == pytest.approx(P[2], abs=1e-4)
        assert np.linalg.norm(X - p) == pytest.approx(np.linalg.norm(P), rel=1e-5, abs=1e-5)
    # the origin projects through K where --at pointed (integer --at = a pixel centre)
    col, row = insertion_pixel(spec)
    uv0, _ = _blender_pixel(d, np.zeros(3))
    assert np.allclose(uv0, [col + 0.5, row + 0.5], atol=1e-3)
    kp = K @ p
    assert np.allclose(uv0, kp[:2] / kp[2], atol=1e-3)
    # the sun: the sunlight map's light points away from the sun, at the sun's elevation over the ground
    s = np.array(rec["sun_direction"])
    L = np.array(d["lights"]["sunlight_map"])
    towards_sun = L[:3, 2] / np.linalg.norm(L[:3, 2])
    assert towards_sun[2] == pytest.approx(float(n @ s), abs=1e-5)
    # the envmap: a Mapping node turns it; each camera-space direction looks up SPEC's pixel for it
    assert d["mapping"][0] == "VECTOR" and d["environment_projection"] == "EQUIRECTANGULAR"
    Rmap = np.array(d["mapping"][1])
    cam_to_world = C[:3, :3] @ np.diag([1.0, -1.0, -1.0])     # OpenCV camera axes (y down, z forward)
    rng = np.random.default_rng(0)
    for dc in rng.normal(size=(8, 3)):
        dc /= np.linalg.norm(dc)
        lk = Rmap @ cam_to_world @ dc
        # Blender's equirectangular lookup (Cycles' direction_to_equirectangular), v from the top
        u_b = (0.5 - np.arctan2(lk[1], lk[0]) / (2 * np.pi)) % 1.0
        v_b = 0.5 - np.arcsin(np.clip(lk[2], -1, 1)) / np.pi
        # SPEC: phi = atan2(x, z), theta = asin(-y), u = phi / 2pi + 0.5, v = 0.5 - theta / pi
        u_s = (np.arctan2(dc[0], dc[2]) / (2 * np.pi) + 0.5) % 1.0
        v_s = 0.5 - np.arcsin(-dc[1]) / np.pi
        assert min(abs(u_b - u_s), 1 - abs(u_b - u_s)) < 1e-5 and v_b == pytest.approx(v_s, abs=1e-5)


def test_the_overview_draws_the_saved_world_and_leaves_the_file(small_scene, tmp_path):
    """``render_blend_overview`` (the README's picture): it reports the camera height sunlit's plane
    gives and a ground at z = 0, writes a picture with the ground's grid and the camera's frustum in
    it (not the photo camera's view: another image than the composite), and the .blend is unchanged."""
    import hashlib

    from sunlit.render import render_blend_overview
    spec, folder = small_scene
    out = tmp_path / "out.png"
    assert _insert(spec, folder, out, "--full-frame") == 0
    rec = json.loads(out.with_suffix(".json").read_text())
    p, n = np.array(rec["plane_point"]), np.array(rec["plane_normal"])
    blend = out.with_suffix(".blend")
    before = hashlib.sha256(blend.read_bytes()).hexdigest()
    facts = render_blend_overview(blend, tmp_path / "view.png", width=192, height=144, samples=2)
    assert facts["camera_height_m"] == pytest.approx(abs(float(n @ p)), rel=1e-3)
    assert facts["ground_z_max_abs"] < 1e-3
    view = read_image(tmp_path / "view.png")
    assert view.shape[:2] == (144, 192)
    # the yellow frustum (about 100 pixels at this size; the composite has no such pixel)
    assert ((view[..., 0] - view[..., 2]) > 0.3).sum() > 30
    comp = read_image(out)
    assert ((comp[..., 0] - comp[..., 2]) > 0.3).sum() == 0
    assert hashlib.sha256(blend.read_bytes()).hexdigest() == before
