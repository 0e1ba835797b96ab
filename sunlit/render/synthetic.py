"""Render a :class:`sunlit.scene.synthetic.SyntheticScene` into a SPEC scene
folder with exact ground truth (photo, camera, depth, normal, albedo, shading,
shading_sun, shading_env, envmap at the insertion point, lighting.json), and
the path-traced ground-truth insertion of an object.

Imports ``bpy``: it belongs to the renderer package. The room is parented to
an empty holding the room -> camera transform, so every pass (Position,
Normal) comes out in SPEC camera space directly.

Ground truth: shading = Diffuse Direct + Diffuse Indirect (radiance units,
FACTS.md), albedo = Diffuse Color; shading_sun = Diffuse Direct of a render
lit by the sun alone with no bounces; shading_env = shading - shading_sun.
All surfaces are Lambertian (Principled with no specular), so I = A * S.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import bpy
import numpy as np

from sunlit.geometry.camera import Camera
from sunlit.geometry.placement import Placement, placement_matrix
from sunlit.io.scene_folder import SceneFolder
from sunlit.render import cycles as cy
from sunlit.scene.description import RenderSettings


def _lambert(name, color):
    """A Lambertian material (Principled, no specular) and its BSDF node."""
    from sunlit.scene.description import Material
    mat = cy.principled_material(name, Material(base_color=color, roughness=1.0, specular=0.0))
    return mat, next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")


def _box_mesh(name, center, size):
    c, s = np.asarray(center, float), np.asarray(size, float) / 2
    v = [tuple(c + s * np.array([x, y, z])) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    me = bpy.data.meshes.new(name)
    me.from_pydata(v, [], faces)
    me.update()
    me.validate()
    # outward normals
    for p in me.polygons:
        if np.dot(np.array(p.center) - c, np.array(p.normal)) < 0:
            p.flip()
    me.update()
    return me


def build_room(sc, spec, tmpdir, sky=True, lamps=True):
    """Floor, boxes, lamps, window portals, sun and sky, parented under the
    room -> camera empty. ``sky=False, lamps=False`` leaves the sun alone.
    ``tmpdir`` holds the Perez sky's image until the render is done."""
    root = bpy.data.objects.new("room", None)
    sc.collection.objects.link(root)
    root.matrix_world = cy._matrix(spec.world_to_camera())
    me = bpy.data.meshes.new("floor")
    s = 60.0
    me.from_pydata([(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [], [(0, 1, 2, 3)])
    me.update()
    floor = bpy.data.objects.new("floor", me)
    sc.collection.objects.link(floor)
    floor.parent = root
    mat, bsdf = _lambert("floor", spec.floor_albedo)
    _floor_texture(mat.node_tree, bsdf, spec)
    me.materials.append(mat)
    for i, b in enumerate(spec.boxes):
        bm = _box_mesh(f"box{i}", b.center, b.size)
        bm.materials.append(_lambert(f"box{i}", b.albedo)[0])
        o = bpy.data.objects.new(f"box{i}", bm)
        sc.collection.objects.link(o)
        o.parent = root
    M = spec.world_to_camera()
    for i, (pos, power, colour) in enumerate(spec.lamps if lamps else []):
        from sunlit.scene.description import PointLight
        cy.add_lamp(sc, PointLight(position=spec.to_cam(pos), power_w=power, color=colour, radius=0.05), i)
    for i, (centre, size, normal) in enumerate(spec.portals):
        # Cycles portal over a window: no light of its own, guides sky sampling
        data = bpy.data.lights.new(f"portal{i}", "AREA")
        data.shape = "RECTANGLE"
        data.size, data.size_y = size
        data.cycles.is_portal = True
        obj = bpy.data.objects.new(f"portal{i}", data)
        sc.collection.objects.link(obj)
        n_cam = M[:3, :3] @ np.asarray(normal, float)        # emits along -Z: into the room
        R = cy._rotation_with_z(-n_cam, M[:3, :3] @ np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9
                                else None)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = spec.to_cam(centre)
        obj.matrix_world = cy._matrix(T)
    sun_cam = spec.sun_direction_cam()
    from sunlit.scene.description import Sun
    cy.add_sun(sc, Sun(direction=sun_cam, irradiance=tuple(spec.sun_irradiance_rgb()),
                       angle_deg=spec.sun_angle_deg))
    if spec.sky_model == "perez":
        from sunlit.scene.description import Envmap
        cy.set_world_envmap(sc, Envmap(spec.perez_sky_envmap()), Path(tmpdir))
    else:
        _sky_world(sc, spec)
    if not sky:
        sc.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    return root


def _floor_texture(nt, bsdf, spec):
    """Base colour of the floor: checker tiles, wood-like bands, or plain."""
    if spec.floor_texture == "plain":
        return
    tc = nt.nodes.new("ShaderNodeTexCoord")
    if spec.floor_texture == "tiles":
        tex = nt.nodes.new("ShaderNodeTexChecker")
        tex.inputs["Color1"].default_value = (*spec.floor_albedo, 1)
        tex.inputs["Color2"].default_value = (*spec.floor_albedo2, 1)
        tex.inputs["Scale"].default_value = 1.0 / spec.floor_checker_size  # squares of side 1/scale
        nt.links.new(tc.outputs["Object"], tex.inputs["Vector"])
        nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
        return
    # wood: planks along x, grain bands from a distorted wave texture
    wave = nt.nodes.new("ShaderNodeTexWave")
    wave.wave_type = "BANDS"
    wave.bands_direction = "Y"
    wave.inputs["Scale"].default_value = 1.0 / spec.floor_checker_size
    wave.inputs["Distortion"].default_value = 6.0
    wave.inputs["Detail"].default_value = 2.0
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.inputs["A"].default_value = (*spec.floor_albedo, 1)
    mix.inputs["B"].default_value = (*spec.floor_albedo2, 1)
    nt.links.new(tc.outputs["Object"], wave.inputs["Vector"])
    nt.links.new(wave.outputs["Fac"], mix.inputs["Factor"])
    nt.links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])


def _sky_world(sc, spec):
    """Sky radiance above the room's horizon, ground colour below, blended
    over +-3 degrees (world directions are camera space)."""
    nt = sc.world.node_tree
    bg = next(n for n in nt.nodes if n.type == "BACKGROUND")
    up_cam = spec.world_to_camera()[:3, :3] @ np.array([0.0, 0.0, 1.0])
    tc = nt.nodes.new("ShaderNodeTexCoord")
    dot = nt.nodes.new("ShaderNodeVectorMath")
    dot.operation = "DOT_PRODUCT"
    dot.inputs[1].default_value = tuple(up_cam)
    ramp = nt.nodes.new("ShaderNodeMapRange")
    ramp.inputs["From Min"].default_value = -0.05
    ramp.inputs["From Max"].default_value = 0.05
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.inputs["A"].default_value = (*spec.ground_color, 1)
    mix.inputs["B"].default_value = (*spec.sky_color, 1)
    nt.links.new(tc.outputs["Generated"], dot.inputs[0])
    nt.links.new(dot.outputs["Value"], ramp.inputs["Value"])
    nt.links.new(ramp.outputs["Result"], mix.inputs["Factor"])
    nt.links.new(mix.outputs["Result"], bg.inputs["Color"])
    bg.inputs["Strength"].default_value = 1.0


def spec_camera(spec) -> Camera:
    return spec.camera()


def _fresh(spec, samples=None, denoise=True, max_bounces=8):
    sc = cy.reset_scene()
    cam = spec_camera(spec)
    cy.setup_camera(sc, cam)
    cy.configure_render(sc, RenderSettings(samples=samples or spec.samples, seed=spec.seed,
                                           denoise=denoise, max_bounces=max_bounces),
                        film_transparent=False)
    return sc, cam


def render_scene_folder(spec, envmap_size=(256, 128)) -> SceneFolder:
    """Photo and every ground-truth map of ``spec`` (three renders).

    The photo is denoised; the shading is ``photo / albedo`` (exact for the
    Lambertian surfaces, and clean where the Diffuse Direct/Indirect passes,
    which are not denoised, are noisy), falling back to those passes where the
    albedo is ~0. ``shading_sun`` is the Diffuse Direct pass of a render lit by
    the sun alone with no bounces; ``shading_env = shading - shading_sun``
    clipped at 0, and ``shading`` is then their sum, so both SPEC identities
    hold (``bench make`` checks them on every case).
    """
    with tempfile.TemporaryDirectory(prefix="sunlit-synth-") as td:
        td = Path(td)
        # 1. the photo and its intrinsic layers
        sc, cam = _fresh(spec, denoise=True)
        build_room(sc, spec, td)
        vl = sc.view_layers[0]
        for p in ("position", "normal", "diffuse_color", "diffuse_direct", "diffuse_indirect"):
            setattr(vl, f"use_pass_{p}", True)
        passes = cy.render_passes(sc, td)
        photo = passes["Combined"][..., :3]
        albedo = passes["Diffuse Color"][..., :3]
        pass_shading = passes["Diffuse Direct"][..., :3] + passes["Diffuse Indirect"][..., :3]
        shading = np.where(albedo > 1e-3, photo / np.maximum(albedo, 1e-3), pass_shading)
        depth = passes["Position"][..., 2].copy()
        normal = passes["Normal"][..., :3].copy()
        sky = np.linalg.norm(normal, axis=2) < 0.5
        depth[sky] = 0.0
        normal[sky] = 0.0
        # 2. direct sunlight only (sky and lamps off, no bounces)
        sc, _ = _fresh(spec, samples=max(64, spec.samples), denoise=False, max_bounces=0)
        build_room(sc, spec, td, sky=False, lamps=False)
        sc.view_layers[0].use_pass_diffuse_direct = True
        shading_sun = cy.render_passes(sc, td)["Diffuse Direct"][..., :3]
        # 3. the envmap seen from the insertion point, object absent
        envmap = render_envmap(spec, td, envmap_size)
    keep = ~sky[..., None]
    shading_sun = np.where(keep, shading_sun, 0.0)
    # Not clipped: along sun-patch edges the denoised photo is a little softer
    # than the (sharp, noise-free) sun pass, so shading_env dips slightly below 0
    # just inside a patch; keeping it makes shading = shading_sun + shading_env
    # and I = A * S hold exactly.
    shading = np.where(keep, shading, 0.0)
    shading_env = shading - shading_sun
    albedo = np.where(keep, albedo, 0.0)
    sun_dir = spec.sun_direction_cam()
    return SceneFolder(
        path=None, image=photo.astype(np.float32), camera=cam,
        depth=depth.astype(np.float32), normal=normal.astype(np.float32),
        albedo=albedo.astype(np.float32), shading=shading.astype(np.float32),
        shading_sun=shading_sun.astype(np.float32), shading_env=shading_env.astype(np.float32),
        envmap=envmap.astype(np.float32),
        lighting={"sun_direction": sun_dir.tolist(), "sun_irradiance": spec.sun_irradiance_rgb().tolist(),
                  "sun_angle_deg": spec.sun_angle_deg})


def render_envmap(spec, td, size=(256, 128)):
    """Equirect panorama (SPEC axes) from ``envmap_height`` above the insertion point."""
    sc, _ = _fresh(spec, samples=max(16, spec.samples // 2))
    build_room(sc, spec, td)
    probe = np.asarray(spec.insert_point, float) + np.array([0, 0, spec.envmap_height])
    cy.setup_equirect_camera(sc, spec.to_cam(probe), *size)
    return cy.render_passes(sc, td)["Combined"][..., :3]


def floor_point_at_pixel(spec, col, row):
    """Camera-space point of the floor (room z = 0) seen at pixel centre (col, row),
    and the floor normal: the proxy plane the insertion pipeline builds there."""
    p = spec.floor_point_room(col, row)
    if p is None:
        raise ValueError(f"pixel {col},{row} does not see the floor")
    return spec.to_cam(p), spec.world_to_camera()[:3, :3] @ np.array([0.0, 0.0, 1.0])


def render_insertion_ground_truth(spec, mesh_path, height, pixel, up_axis="y", rotate_deg=0.0,
                                  material=None, samples=None):
    """The fully path-traced insertion (object really in the room, standing on
    the floor seen at ``pixel``) and its object mask (Object Index pass)."""
    lo, hi, _ = cy.mesh_bounds(mesh_path)
    point, normal = floor_point_at_pixel(spec, *pixel)
    M = placement_matrix(lo, hi, Placement(point=point, normal=normal, height=height,
                                           up_axis=up_axis, rotate_deg=rotate_deg))
    with tempfile.TemporaryDirectory(prefix="sunlit-gt-") as td:
        sc, cam = _fresh(spec, samples=samples)
        build_room(sc, spec, td)
        from sunlit.scene.description import SceneObject
        cy.add_object(sc, SceneObject(mesh_path=mesh_path, transform=M, material=material), 0)
        sc.view_layers[0].use_pass_object_index = True
        passes = cy.render_passes(sc, Path(td))
    mask = (np.abs(passes["Object Index"][..., 0] - 1.0) < 0.5).astype(np.float32)
    return passes["Combined"][..., :3].astype(np.float32), mask, M


def insertion_pixel(spec):
    """(col, row) where the insertion point is seen."""
    cam = spec_camera(spec)
    uv = cam.project(spec.to_cam(spec.insert_point)[None])[0]
    return int(np.floor(uv[0])), int(np.floor(uv[1]))
