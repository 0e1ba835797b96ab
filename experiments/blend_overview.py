"""The hand-off .blend seen in Blender from a second camera (the README picture).

`sunlit insert --blend` on a rendered courtyard, then the saved file opened in Blender and seen from
a second camera beside the photo's, so its Z-up world shows: the ground at z = 0 (a 0.5 m grid drawn
on it, the ground itself grey), the world axes at the object's foot (X red, Y green, Z blue), the
photo's camera as a yellow frustum from its centre (the ball) at its height with a line down to its
foot, the object, and the scene's own geometry textured with the photo. Left the composite sunlit
wrote, right the overview.

    .venv/bin/python experiments/blend_overview.py --out /tmp/blend_overview   # ~1 min on 2 cores

Writes docs/images/blend_zup.jpg and prints what Blender's own data says (camera height, up axis,
lens, shift, the ground's largest |z|); the re-render's numbers are in docs/benchmarks.md, "The Z-up
.blend and fSpy cameras". The overview's extra objects are added to a copy in memory; the
.blend on disk is the one `sunlit insert` wrote.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PICTURE = ROOT / "docs" / "images" / "blend_zup.jpg"


def make_blend(out: Path, size: int = 256) -> tuple[Path, Path]:
    from sunlit.bench.synthetic import demo_scene, insertion_pixel, render_scene_folder
    from sunlit.cli import main
    from sunlit.data import bundled_mesh
    from sunlit.io.scene_folder import write_scene_folder
    spec = demo_scene(size, size * 3 // 4, samples=16)
    folder = out / "scene"
    if not (folder / "camera.json").is_file():
        write_scene_folder(folder, render_scene_folder(spec))
    col, row = insertion_pixel(spec)
    comp = out / "composite.png"
    assert main(["insert", "--scene", str(folder), "--object", str(bundled_mesh()), "--at", f"{col},{row}",
                 "--height", "0.45", "--rotate", "30", "--samples", "32", "-o", str(comp),
                 "--blend", str(out / "scene.blend")]) == 0
    return out / "scene.blend", comp


def _emission(name, rgb, strength=1.0):
    import bpy
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    nt.nodes.clear()
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (*rgb, 1.0)
    em.inputs["Strength"].default_value = strength
    nt.links.new(em.outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    return m


def _wire(name, verts, edges, rgb, thickness):
    """A mesh of edges made solid by a Wireframe modifier (Cycles renders no bare edges)."""
    import bpy
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in verts], [tuple(e) for e in edges], [])
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    # the Wireframe modifier needs faces: give each edge a degenerate quad
    me.clear_geometry()
    V, F = [], []
    for a, b in edges:
        k = len(V)
        V += [verts[a], verts[b], verts[b], verts[a]]
        F.append((k, k + 1, k + 2, k + 3))
    me.from_pydata([tuple(v) for v in V], [], F)
    mod = ob.modifiers.new("wire", "WIREFRAME")
    mod.thickness = thickness
    mod.use_replace = True
    ob.data.materials.append(_emission(name, rgb, 2.0))
    ob.visible_shadow = False
    return ob


def overview(blend: Path, picture_path: Path, width=512, height=384, samples=32) -> dict:
    import bpy
    from mathutils import Vector
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    sc = bpy.context.scene
    cam = sc.camera
    facts = {"camera_height_m": round(cam.matrix_world.translation.z, 4), "up": "+Z",
             "lens_mm": round(cam.data.lens, 3), "shift": [round(cam.data.shift_x, 4), round(cam.data.shift_y, 4)]}
    plane = bpy.data.objects["proxy_plane"]
    ground = np.array([plane.matrix_world @ v.co for v in plane.data.vertices])
    facts["ground_z_max_abs"] = float(np.abs(ground[:, 2]).max())
    # what the overview shows: the scene's geometry with the photo on it, no shadow catcher, no room box
    for ob in sc.objects:
        if ob.name == "backdrop":
            ob.visible_camera = True
        if ob.name == "room_box":         # the envmap's room still lights the scene, unseen
            ob.visible_camera = False
    plane.is_shadow_catcher = False
    plane.data.materials.clear()          # the shadow catcher shows nothing from another camera: grey
    plane.data.materials.append(_emission("ground_grey", (0.22, 0.22, 0.24)))
    xs, ys = np.arange(-2.0, 2.01, 0.5), np.arange(-3.0, 2.01, 0.5)
    verts, edges = [], []
    for x in xs:
        edges.append((len(verts), len(verts) + 1))
        verts += [(x, ys[0], 0.002), (x, ys[-1], 0.002)]
    for y in ys:
        edges.append((len(verts), len(verts) + 1))
        verts += [(xs[0], y, 0.002), (xs[-1], y, 0.002)]
    _wire("grid_z0", verts, edges, (0.9, 0.9, 0.9), 0.008)
    for axis, rgb in ((0, (1, 0.1, 0.1)), (1, (0.1, 1, 0.1)), (2, (0.2, 0.4, 1))):
        tip = [0.0, 0.0, 0.0]
        tip[axis] = 0.6
        _wire(f"axis_{'xyz'[axis]}", [(0, 0, 0.004), tuple(tip)], [(0, 1)], rgb, 0.025)
    # the photo camera's frustum, 1.2 m deep, from Blender's own camera data
    frame = [cam.matrix_world @ (v * 1.2) for v in cam.data.view_frame(scene=sc)]
    c = cam.matrix_world.translation
    _wire("photo_camera", [tuple(c)] + [tuple(v) for v in frame] + [(c.x, c.y, 0.0)],
          [(0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1), (0, 5)], (1, 0.85, 0.1), 0.015)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.06, location=c)
    bpy.context.object.data.materials.append(_emission("camera_centre", (1, 0.85, 0.1), 2.0))
    view = bpy.data.objects.new("overview", bpy.data.cameras.new("overview"))
    sc.collection.objects.link(view)
    view.data.lens = 24
    target = Vector((0.0, -1.1, 0.6))
    a = math.radians(-75)
    view.location = target + Vector((4.2 * math.sin(a), -4.2 * math.cos(a), 1.3))
    view.rotation_euler = (target - view.location).to_track_quat("-Z", "Y").to_euler()
    sc.camera = view
    sc.render.film_transparent = False
    sc.render.use_compositing = False
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = width, height, 100
    sc.render.use_border = False
    sc.cycles.samples = samples
    sc.render.image_settings.file_format = "PNG"
    sc.render.filepath = str(picture_path)
    bpy.ops.render.render(write_still=True)
    return facts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--picture", type=Path, default=PICTURE)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    blend, comp = make_blend(args.out)
    facts = overview(blend, args.out / "overview.png")
    import cv2
    a, b = cv2.imread(str(comp)), cv2.imread(str(args.out / "overview.png"))
    a = cv2.resize(a, (round(a.shape[1] * b.shape[0] / a.shape[0]), b.shape[0]), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(args.picture), np.concatenate([a, b], axis=1), [cv2.IMWRITE_JPEG_QUALITY, 88])
    print(json.dumps(facts))


if __name__ == "__main__":
    main()
