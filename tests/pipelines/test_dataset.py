"""`sunlit dataset make / check / show` on a ray-cast scan: physics, BOP files, resume, Ray, bad input."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sunlit.cli import main
from sunlit.io import bop
from sunlit.io.scan import write_ply_mesh

pytest.importorskip("open3d")


@pytest.fixture(scope="module")
def inputs(synth_scan, tmp_path_factory, write_scan):
    root = tmp_path_factory.mktemp("dataset_inputs")
    write_scan(synth_scan, root / "scans" / "room")
    objects = root / "objects"
    objects.mkdir()
    from sunlit.bench.scans import grid_box, uv_sphere
    V, F = grid_box((0, 0, 0), (0.3, 0.2, 0.4), 0.1)
    write_ply_mesh(objects / "box.ply", V, F)
    V, F = uv_sphere((0.0, 0.0, 0.0), 0.18, 8, 12)
    write_ply_mesh(objects / "ball.ply", V, F)
    return root / "scans", objects


ARGS = ["--frames-per-scan", "2", "--objects-per-frame", "1-2", "--samples", "4", "--threads", "1", "--no-progress"]


def _make(inputs, out, *extra):
    scans, objects = inputs
    return main(["dataset", "make", "--scans", str(scans), "--objects", str(objects), "-o", str(out), *ARGS, *extra])


@pytest.fixture(scope="module")
def made(inputs, tmp_path_factory, synth_scan):
    out = tmp_path_factory.mktemp("ds") / "dataset"
    assert _make(inputs, out) == 0
    return out


def test_dataset_json_records_the_run(inputs, made):
    """dataset.json's run (docs/SPEC.md "The run record"): the command line, the version, every input file
    with its SHA-256, the options after defaults; the recipe's fields as they were."""
    import hashlib

    import sunlit
    from sunlit import options as opt
    from sunlit.cli import build_parser
    from sunlit.io.run_record import options_json
    from sunlit.options.schema import values_from_args
    rec = json.loads((made / "dataset.json").read_text())
    assert {"version", "options", "scans", "objects"} <= set(rec)
    run = rec["run"]
    assert run["called_as"] == "command line" and run["sunlit_version"] == sunlit.__version__
    scans, objects = inputs
    files = [p for p in [*sorted(scans.rglob("*")), *sorted(objects.rglob("*"))] if p.is_file()]
    rows = {r["path"]: r for r in run["inputs"]}
    assert len(files) > 3 and set(rows) == {str(p) for p in files}
    for p in files:
        assert rows[str(p)]["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest(), p
    o = run["options"]
    assert o["options"]["frames_per_scan"] == 2 and o["options"]["seed"] == rec["options"]["seed"] and o["jobs"] == 1
    values = values_from_args(build_parser().parse_args(run["command_line"][1:]), opt.DATASET_MAKE)
    lo, hi = opt.parse_range(values.pop("objects_per_frame"))     # as `dataset make` turns its flags into a request
    req = opt.DatasetMakeRequest(scans=values.pop("scans"), objects=values.pop("objects"), output=values.pop("output"),
                                 jobs=values.pop("jobs"), ray=values.pop("ray"), progress=values.pop("progress"),
                                 options=opt.DatasetOptions.of(objects_min=lo, objects_max=hi, **values))
    assert json.loads(json.dumps(options_json(req))) == o


def test_bop_layout_poses_on_the_floor_and_a_clean_check(made, synth_scan, capsys):
    d = bop.chunk_dir(made, 0)
    gt = json.loads((d / "scene_gt.json").read_text())
    cams = json.loads((d / "scene_camera.json").read_text())
    info = json.loads((d / "scene_gt_info.json").read_text())
    assert sorted(gt) == ["0", "1"] and sorted(cams) == ["0", "1"]
    models = json.loads((made / "models" / "models_info.json").read_text())
    assert models["2"]["diameter"] == pytest.approx(1000 * np.sqrt(0.3 ** 2 + 0.2 ** 2 + 0.4 ** 2), rel=1e-6)
    assert models["1"]["diameter"] == pytest.approx(360.0, rel=1e-6)          # ball.ply before box.ply
    cam = json.loads((made / "camera.json").read_text())
    assert (cam["width"], cam["height"], cam["depth_scale"]) == (96, 72, 1.0)
    from sunlit.io.objects import read_mesh_arrays
    for im, objs in gt.items():
        Rw = np.asarray(cams[im]["cam_R_w2c"]).reshape(3, 3)
        tw = np.asarray(cams[im]["cam_t_w2c"])
        for g, inf in zip(objs, info[im]):
            V, _ = read_mesh_arrays(made / "models" / f"obj_{g['obj_id']:06d}.ply")
            P = V @ np.asarray(g["cam_R_m2c"]).reshape(3, 3).T + g["cam_t_m2c"]     # camera, mm
            W = (P - tw) @ Rw                                                      # world, mm (y down)
            # settled by physics on the floor (y = +1.3 m): the lowest point on it, within 1 mm
            assert W[:, 1].max() == pytest.approx(1300.0, abs=1.0)
            assert 0 < inf["visib_fract"] <= 1 and inf["px_count_visib"] <= inf["px_count_all"]
    # the frame's exposure from the lights file multiplies the render
    rec = json.loads((d / "frames" / "000000.json").read_text())
    lights = json.loads((made / "work" / "scan_000000" / "lights.json").read_text())
    assert rec["exposure"] == pytest.approx(lights["exposure"][rec["frame"]])
    assert main(["dataset", "check", str(made), "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["problems_count"] == 0 and report["iou_min"] >= 0.9 and report["objects"] >= 2
    coco = json.loads((d / "scene_gt_coco.json").read_text())
    assert len({a["id"] for a in coco["annotations"]}) == len(coco["annotations"]) >= 2


def test_check_finds_a_wrong_pose_and_a_wrong_count(made, tmp_path, capsys):
    import shutil
    bad = tmp_path / "bad"
    shutil.copytree(made, bad)
    d = bop.chunk_dir(bad, 0)
    gt = json.loads((d / "scene_gt.json").read_text())
    gt["0"][0]["cam_t_m2c"][0] += 150.0                      # 15 cm off
    (d / "scene_gt.json").write_text(json.dumps(gt))
    info = json.loads((d / "scene_gt_info.json").read_text())
    info["1"][0]["px_count_all"] += 1
    (d / "scene_gt_info.json").write_text(json.dumps(info))
    assert main(["dataset", "check", str(bad), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "000000 object 0" in err and "IoU" in err and "px_count_all" in err


def test_the_facade_resumes_the_command_lines_dataset(inputs, made):
    import sunlit
    scans, objects = inputs
    s = sunlit.make_dataset(scans, objects, made, frames_per_scan=2, objects_min=1, objects_max=2, samples=4,
                            threads=2)                          # other threads: the same dataset
    assert s["frames_made"] == 0 and s["frames_skipped"] == 2      # the same recipe as the CLI's


def test_progress_is_logged(inputs, tmp_path, caplog):
    import logging

    from sunlit.pipelines.dataset import DatasetOptions, make_dataset
    scans, objects = inputs
    opts = DatasetOptions(frames_per_scan=2, objects_min=1, objects_max=2, samples=4)
    with caplog.at_level(logging.INFO, logger="sunlit.synthesis"):
        s = make_dataset(scans, objects, tmp_path / "planned", opts, progress=False, limit=0)
    line = f"{scans / 'room'}: no lights.json - running sunlit lights on it"
    assert s["frames_made"] == 0 and s["frames"] == 0
    assert [(r.name, r.levelname, r.getMessage()) for r in caplog.records] == [
        ("sunlit.synthesis.scan_lights", "INFO", line)]
    assert len(json.loads((tmp_path / "planned" / "work" / "scan_000000" / "plan.json").read_text())) == 2


def test_show_draws_a_sheet(made, tmp_path):
    import cv2
    assert main(["dataset", "show", str(made), "-o", str(tmp_path / "s.png"), "--columns", "2",
                 "--width", "96"]) == 0
    assert cv2.imread(str(tmp_path / "s.png")).shape == (72, 192, 3)


def test_a_rerun_skips_every_frame_and_another_recipe_is_refused(inputs, made, capsys):
    rgb = bop.chunk_dir(made, 0) / "rgb" / "000000.png"
    before = (rgb.stat().st_mtime_ns, rgb.read_bytes())
    assert _make(inputs, made) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames_made"] == 0 and summary["frames_skipped"] == 2 and summary["frames"] == 2
    assert (rgb.stat().st_mtime_ns, rgb.read_bytes()) == before
    assert _make(inputs, made, "--seed", "5") == 2
    assert "holds a different dataset" in capsys.readouterr().err
    assert (rgb.stat().st_mtime_ns, rgb.read_bytes()) == before


def test_a_killed_run_resumes_without_duplicates_or_gaps(inputs, tmp_path):
    scans, objects = inputs
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "sunlit.cli", "dataset", "make", "--scans", str(scans), "--objects", str(objects),
           "-o", str(out), "--frames-per-scan", "3", "--objects-per-frame", "1-2", "--samples", "4",
           "--threads", "1", "--no-progress"]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    marker = bop.chunk_dir(out, 0) / "frames" / "000000.json"
    t0 = time.time()
    while not marker.exists() and time.time() - t0 < 240 and p.poll() is None:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)                    # no clean-up at all: a crash
    p.wait()
    assert marker.exists()
    done = sorted(f.name for f in (bop.chunk_dir(out, 0) / "frames").glob("*.json"))
    assert len(done) < 3
    stale = bop.chunk_dir(out, 0) / "rgb" / "000002.tmp-deadbeef.png"   # as a kill mid-write leaves it
    stale.parent.mkdir(parents=True, exist_ok=True)
    stale.write_bytes(b"half a png")
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    d = bop.chunk_dir(out, 0)
    assert sorted(json.loads((d / "scene_gt.json").read_text())) == ["0", "1", "2"]
    assert sorted(f.name for f in (d / "rgb").iterdir()) == ["000000.png", "000001.png", "000002.png"]
    leftovers = [f for f in out.rglob("*") if ".tmp-" in f.name]
    assert not leftovers
    assert main(["dataset", "check", str(out), "--no-progress"]) == 0


def test_ray_tasks_write_the_same_bytes_as_the_process_pool(inputs, made, tmp_path):
    ray = pytest.importorskip("ray")
    try:
        assert _make(inputs, tmp_path / "pool", "--jobs", "2") == 0
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        assert _make(inputs, tmp_path / "ray", "--ray", "local") == 0
    finally:
        ray.shutdown()
    files = sorted(p.relative_to(made) for p in (made / "train_pbr").rglob("*") if p.is_file()
                   and p.parent.name != "frames")
    assert len(files) > 10
    for rel in files:          # the serial run, the pool and Ray: byte for byte
        assert (tmp_path / "pool" / rel).read_bytes() == (made / rel).read_bytes(), rel
        assert (tmp_path / "ray" / rel).read_bytes() == (made / rel).read_bytes(), rel


def _err(capsys):
    return capsys.readouterr().err.strip().splitlines()[-1]


def test_bad_inputs_are_one_line_errors_and_write_nothing(inputs, tmp_path, capsys):
    scans, objects = inputs
    bad = tmp_path / "objs"
    bad.mkdir()
    (bad / "cloud.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                   "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")
    run = lambda objs, out, *x: main(["dataset", "make", "--scans", str(scans), "--objects", str(objs), "-o",
                                      str(out), *ARGS, *x])
    assert run(bad, tmp_path / "o1") == 2
    assert "cloud.ply" in _err(capsys) and not (tmp_path / "o1").exists()
    (bad / "cloud.ply").unlink()
    from sunlit.bench.scans import grid_box
    write_ply_mesh(bad / "cad.ply", *grid_box((0, 0, 0), (120.0, 80.0, 60.0), 40.0))   # millimetres
    assert run(bad, tmp_path / "o2") == 2
    msg = _err(capsys)
    assert "cad.ply" in msg and "--units mm" in msg and not (tmp_path / "o2").exists()
    write_ply_mesh(bad / "cad.ply", *grid_box((0, 0, 0), (1200.0, 800.0, 600.0), 400.0))   # 1.2 m long
    assert run(bad, tmp_path / "o2", "--units", "mm", "--objects-per-frame", "12-12") == 2
    assert "fit" in _err(capsys) and not (tmp_path / "o2").exists()
    t0 = time.time()
    assert run(objects, tmp_path / "o3", "--ray", "127.0.0.1:1") == 2
    assert "no Ray head answers" in _err(capsys) and time.time() - t0 < 30 and not (tmp_path / "o3").exists()
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "mine.txt").write_text("keep")
    assert run(objects, busy) == 2
    assert "not empty" in _err(capsys) and sorted(os.listdir(busy)) == ["mine.txt"]
    wall = tmp_path / "wall" / "scan"
    wall.mkdir(parents=True)
    for f in ("frames", "depth"):
        os.symlink(scans / "room" / f, wall / f)
    (wall / "frames.json").write_text((scans / "room" / "frames.json").read_text())
    write_ply_mesh(wall / "mesh.ply", *grid_box((0, 0, 2.5), (4, 2.6, 0.01), 0.2))   # one wall: no floor
    assert main(["dataset", "make", "--scans", str(wall.parent), "--objects", str(objects), "-o",
                 str(tmp_path / "o4"), *ARGS, "--lights", "fixed"]) == 2
    assert "no floor" in _err(capsys)
    assert not any((tmp_path / "o4").rglob("*.png"))


def test_a_gltf_object_keeps_its_material_and_its_frame(inputs, tmp_path, capsys):
    # glTF is +Y up; Blender imports it +Z up and the renderer maps it back. The physics and the
    # annotations read the file's own frame (trimesh), so a frame mix-up would put the rendered
    # object away from its annotated pose: `dataset check` compares the two.
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_cube_add(size=1)
    o = bpy.context.active_object
    o.scale, o.location = (0.4, 0.2, 0.1), (0.05, 0.02, 0.01)           # flat and off-centre: axes show
    bpy.ops.object.transform_apply(location=True, scale=True)
    m = bpy.data.materials.new("red")
    m.use_nodes = True
    m.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.8, 0.05, 0.05, 1)
    o.data.materials.append(m)
    objs = tmp_path / "objs"
    objs.mkdir()
    bpy.ops.export_scene.gltf(filepath=str(objs / "slab.glb"), export_format="GLB")
    scans, _ = inputs
    out = tmp_path / "gltf"
    assert main(["dataset", "make", "--scans", str(scans), "--objects", str(objs), "-o", str(out),
                 "--frames-per-scan", "1", "--objects-per-frame", "2", "--samples", "4", "--threads", "1",
                 "--no-progress"]) == 0
    plan = json.loads((out / "work" / "scan_000000" / "plan.json").read_text())
    assert all(ob["material"] is None for ob in plan[0]["objects"])          # the file's own material
    capsys.readouterr()
    assert main(["dataset", "check", str(out), "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["objects"] == 2 and report["iou_min"] >= 0.9 and report["visib_inside_min"] >= 0.98
    d = bop.chunk_dir(out, 0)
    rgb = bop.read_png(d / "rgb" / "000000.png", "rgb").astype(float)
    vis = bop.read_png(d / "mask_visib" / "000000_000000.png", "m") > 0
    r, g, b = rgb[vis].mean(axis=0)
    assert r > 1.5 * g and r > 1.5 * b                                         # red, as the file says


def _independent():
    """experiments/bop_independent_check.py: the masks against the models rasterised from BOP's
    definition (x = cam_K (R X + t), integer coordinates at pixel centres), nothing of sunlit."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "experiments" / "bop_independent_check.py"
    spec = importlib.util.spec_from_file_location("bop_independent_check", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_cam_K_is_bops_a_rasteriser_from_bops_definition_finds_the_masks(made):
    ind = _independent()
    cam = json.loads((made / "camera.json").read_text())
    plan = json.loads((made / "work" / "scan_000000" / "plan.json").read_text())
    K = np.asarray(plan[0]["K"])                                    # SPEC's: pixel centres at +0.5
    assert (cam["cx"], cam["cy"]) == pytest.approx((K[0, 2] - 0.5, K[1, 2] - 0.5), abs=1e-12)
    cams = json.loads((bop.chunk_dir(made, 0) / "scene_camera.json").read_text())
    assert (cams["0"]["cam_K"][2], cams["0"]["cam_K"][5]) == pytest.approx((K[0, 2] - 0.5, K[1, 2] - 0.5))
    # read back: SPEC's camera again
    back = bop.read_scene_camera(bop.chunk_dir(made, 0) / "scene_camera.json")["0"]["K"]
    assert np.allclose(back, K)
    right = ind.check(made)
    wrong = ind.check(made, shift=0.5)                                  # the half pixel the old writer left in
    assert right["objects"] >= 2
    # measured at 96x72 (2 objects of 64 and 160 px): IoU 1.000 and 1.000, all of mask_visib inside;
    # half a pixel off (the old writer): IoU 0.786 and 0.839, 86% and 89% of mask_visib inside
    assert right["iou_median"] >= 0.98 and right["iou_min"] >= 0.95
    assert wrong["iou_median"] < 0.9
    assert right["visib_inside_min"] >= 0.97 and wrong["visib_inside_min"] < 0.95
    if right["unhidden_objects"]:                       # the render itself, where nothing hides the object
        assert right["iou_visib_unhidden_min"] >= 0.95 and wrong["iou_visib_unhidden_min"] < 0.9


# --- one mesh reader: quads and n-gons into the BOP model exactly -----------------------------------------

QUAD_OBJ = """# a 0.3 x 0.2 x 0.1 m box of six quads
v 0 0 0
v 0.3 0 0
v 0.3 0.2 0
v 0 0.2 0
v 0 0 0.1
v 0.3 0 0.1
v 0.3 0.2 0.1
v 0 0.2 0.1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
"""

# a hexagonal prism: two hexagons (4 triangles each) and six quads (2 each), with texture coordinates
NGON_OBJ = "".join(f"v {0.1 * np.cos(a):.6f} {0.1 * np.sin(a):.6f} {z}\n"
                   for z in (0.0, 0.15) for a in np.arange(6) * np.pi / 3) \
    + "".join(f"vt {u} {v}\n" for u, v in ((0, 0), (1, 0), (1, 1), (0, 1))) \
    + "f " + " ".join(f"{k}/{k % 4 + 1}" for k in range(6, 0, -1)) + "\n" \
    + "f " + " ".join(str(k) for k in range(7, 13)) + "\n" \
    + "".join(f"f {k + 1} {(k + 1) % 6 + 1} {(k + 1) % 6 + 7} {k + 7}\n" for k in range(6))


def _obj_text_vertices_and_polygons(text):
    """The OBJ's own positions (its ``v`` lines) and each face's vertex count, read from the text."""
    V = [[float(x) for x in ln.split()[1:4]] for ln in text.splitlines() if ln.startswith("v ")]
    sides = [len(ln.split()) - 1 for ln in text.splitlines() if ln.startswith("f ")]
    return np.array(V), sides


@pytest.mark.parametrize("text", [QUAD_OBJ, NGON_OBJ], ids=["quads", "ngons"])
def test_quad_and_ngon_objs_round_trip_exactly_into_the_bop_model(text, tmp_path):
    from sunlit.io.objects import read_object_library
    folder = tmp_path / "objs"
    folder.mkdir()
    (folder / "thing.obj").write_text(text)
    models = read_object_library(folder)
    bop.write_models(tmp_path / "ds", models)
    V_mm, F = _independent().read_ascii_ply(tmp_path / "ds" / "models" / "obj_000001.ply")
    V, sides = _obj_text_vertices_and_polygons(text)
    assert len(V_mm) == len(V)                                     # every vertex, in the file's order
    assert len(F) == sum(n - 2 for n in sides)                     # quads: 2, hexagons: 4 triangles
    assert np.allclose(V_mm, V * 1000.0, atol=1e-5, rtol=0)
    # the triangles cover the polygons: their area is the polygons' (Newell's formula on the text's positions)
    area = 0.5 * np.linalg.norm(np.cross(V_mm[F[:, 1]] - V_mm[F[:, 0]], V_mm[F[:, 2]] - V_mm[F[:, 0]]), axis=1).sum()
    polys = [[int(w.split("/")[0]) - 1 for w in ln.split()[1:]] for ln in text.splitlines() if ln.startswith("f ")]
    newell = sum(0.5 * np.linalg.norm(sum(np.cross(V[p[j]], V[p[(j + 1) % len(p)]]) for j in range(len(p))))
                 for p in polys)
    assert area == pytest.approx(newell * 1e6, rel=1e-9)
    # Blender's importer (what is rendered) sees the same mesh
    from sunlit.render import mesh_stats
    s = mesh_stats(folder / "thing.obj")
    assert (s["vertices"], s["triangles"], s["distinct_triangles"]) == (len(V), len(F), len(F))
    assert np.allclose(s["min"], V.min(axis=0), atol=1e-6) and np.allclose(s["max"], V.max(axis=0), atol=1e-6)


def test_a_face_given_twice_is_one_surface_for_the_renderer_and_the_check(tmp_path):
    # Blender's importers drop a polygon given twice (bunny_lowres.ply has 40 such triangles: 908 of 948
    # rendered); the check compares distinct triangles, which the duplicate does not change
    head = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 5\nproperty list uchar int vertex_indices\nend_header\n")
    p = tmp_path / "tet.ply"
    p.write_text(head + "0 0 0\n0.1 0 0\n0 0.1 0\n0 0 0.1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 2 1 0\n")
    from sunlit.render import mesh_stats
    s = mesh_stats(p)
    assert (s["vertices"], s["triangles"], s["distinct_triangles"]) == (4, 4, 4)
    from sunlit.io.objects import read_mesh_arrays
    V, F = read_mesh_arrays(p)
    assert len(F) == 5 and len({frozenset(f) for f in F.tolist()}) == 4


def test_a_quad_obj_dataset_has_the_rendered_model_and_check_finds_one_that_is_not(inputs, tmp_path, capsys):
    scans, _ = inputs
    objs = tmp_path / "objs"
    objs.mkdir()
    (objs / "crate.obj").write_text(QUAD_OBJ)
    out = tmp_path / "quads"
    assert main(["dataset", "make", "--scans", str(scans), "--objects", str(objs), "-o", str(out),
                 "--frames-per-scan", "1", "--objects-per-frame", "1", "--samples", "1", "--threads", "1",
                 "--no-progress"]) == 0
    rendered = json.loads((out / "models" / "models_rendered.json").read_text())
    assert (rendered["1"]["vertices"], rendered["1"]["triangles"], rendered["1"]["distinct_triangles"]) == (8, 12, 12)
    assert rendered["1"]["max_mm"] == pytest.approx([300, 200, 100], abs=1e-3)
    V_mm, F = _independent().read_ascii_ply(out / "models" / "obj_000001.ply")
    assert (len(V_mm), len(F)) == (8, 12)
    coco = json.loads((bop.chunk_dir(out, 0) / "scene_gt_coco.json").read_text())
    assert [c["name"] for c in coco["categories"]] == ["crate"]              # the file's stem
    capsys.readouterr()
    assert main(["dataset", "check", str(out), "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["problems_count"] == 0 and report["models_match_render"] is True
    # a model that lost faces (as Open3D's reader left a quad mesh's): named, with what was rendered
    bop.write_ply_mm(out / "models" / "obj_000001.ply", V_mm, F[:4])
    assert main(["dataset", "check", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "obj_000001.ply" in err and "4 triangles" in err and "12" in err


# --- COCO by pycocotools, category names, images without objects, JSON alone on stdout --------------------

def test_coco_masks_decode_with_pycocotools_to_mask_visib(made):
    from pycocotools import mask as coco_mask
    d = bop.chunk_dir(made, 0)
    coco = json.loads((d / "scene_gt_coco.json").read_text())
    names = {c["id"]: c["name"] for c in coco["categories"]}
    assert set(names.values()) <= {"ball", "box"} and all(names[a["category_id"]] for a in coco["annotations"])
    assert names.get(1, "ball") == "ball" and names.get(2, "box") == "box"           # obj_id by file name order
    info = json.loads((d / "scene_gt_info.json").read_text())
    assert coco["annotations"]
    for a in coco["annotations"]:
        rle = {"size": a["segmentation"]["size"], "counts": a["segmentation"]["counts"].encode("ascii")}
        m = coco_mask.decode(rle).astype(bool)
        vis = bop.read_png(d / "mask_visib" / f"{a['image_id']:06d}_{a['gt_index']:06d}.png", "m") > 0
        assert np.array_equal(m, vis)
        assert coco_mask.area(rle) == a["area"] == info[str(a["image_id"])][a["gt_index"]]["px_count_visib"]
        x, y, w, h = coco_mask.toBbox(rle)
        assert [int(x), int(y), int(w), int(h)] == a["bbox"]


def test_check_flags_an_image_without_a_visible_object(made, tmp_path, capsys):
    import shutil

    from sunlit.io.images import write_mask_png
    bad = tmp_path / "empty"
    shutil.copytree(made, bad)
    d = bop.chunk_dir(bad, 0)
    info = json.loads((d / "scene_gt_info.json").read_text())
    for k, inf in enumerate(info["1"]):                 # image 1: every object hidden, consistently
        write_mask_png(d / "mask_visib" / f"000001_{k:06d}.png", np.zeros((72, 96), bool))
        inf.update(px_count_visib=0, bbox_visib=[-1, -1, 0, 0], visib_fract=0.0)
    (d / "scene_gt_info.json").write_text(json.dumps(info))
    coco = json.loads((d / "scene_gt_coco.json").read_text())
    coco["annotations"] = [a for a in coco["annotations"] if a["image_id"] != 1]
    (d / "scene_gt_coco.json").write_text(json.dumps(coco))
    assert main(["dataset", "check", str(bad), "--no-progress"]) == 1
    out, err = capsys.readouterr()
    assert json.loads(out)["images_without_objects"] == ["000000/000001"]
    assert [ln for ln in err.splitlines() if "problem" in ln] == [
        "sunlit: problem: 000000/000001: no object is visible in the image (every mask_visib is empty)"]


@pytest.mark.parametrize("verbosity", [[], ["-v"]], ids=["default", "verbose"])
def test_the_json_on_stdout_is_all_of_stdout(inputs, made, tmp_path, verbosity):
    """A fresh `dataset make` of a quad OBJ (Open3D's reader printed "[Open3D INFO] Skipping
    non-triangle primitive" on stdout for it; lights found on the scan with Open3D, Blender
    rendering) and `dataset check`, run as the program: stdout parses as one JSON document, with
    -v too."""
    scans, _ = inputs
    objects = tmp_path / "objs"
    objects.mkdir()
    (objects / "crate.obj").write_text(QUAD_OBJ)
    runs = [["dataset", "make", "--scans", str(scans), "--objects", str(objects), "-o", str(tmp_path / "ds"),
             "--frames-per-scan", "1", "--objects-per-frame", "1", "--samples", "1", "--threads", "1",
             "--no-progress"],
            ["dataset", "check", str(made), "--no-progress"]]
    for cmd in runs:
        r = subprocess.run([sys.executable, "-m", "sunlit.cli", *verbosity, *cmd], capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 0, r.stderr
        report = json.loads(r.stdout)                      # the whole of stdout: no library line in it
        assert report["frames_made"] == 1 if cmd[1] == "make" else report["problems_count"] == 0


def test_check_names_a_dataset_made_before_the_half_pixel_fix(made, tmp_path, capsys):
    import shutil
    old = tmp_path / "v1"
    shutil.copytree(made, old)
    rec = json.loads((old / "dataset.json").read_text())
    assert rec["version"] == 2
    (old / "dataset.json").write_text(json.dumps(dict(rec, version=1)))
    assert main(["dataset", "check", str(old), "--no-progress"]) == 1
    assert "before issue 28" in capsys.readouterr().err
