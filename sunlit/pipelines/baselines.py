"""The two classic baselines the benchmark compares against.

``envmap`` — the paper's "Environment light" row (projective-shading Table 1):
the object is lit by the envmap seen from the insertion point plus the sun,
with no occlusion of the sunlight, and composited with the same shadow-catcher
ratio as the method. The sun is a Blender SUN lamp of the given irradiance and
angular diameter: the same light as a bright disk folded into the envmap (a
0.53 deg disk is far below one envmap pixel), sampled without the noise.

``texture`` — sun rendered unoccluded, then darkened by the ground's shadow
matte projected along the sun direction (outdoor paper §3.1 and Eq. 17;
Valença et al.): :mod:`sunlit.compositing.texture` (Eqs. 17-19, two
light-group renders). It cannot render glossy or glass objects correctly
(the matte is applied where the surface is, not where the reflected or
refracted ray goes); the benchmark shows that.

Both take everything from the scene folder (the '*' rows): the envmap, the
sun direction and ``sun_irradiance`` -- a probe's sun (an envmap that shows its
disk) standing in for a missing direction or irradiance, and taken out of the
envmap, which would otherwise light the object with it a second time
(:mod:`sunlit.estimation.probe_sun`).
"""
from __future__ import annotations

from sunlit.compositing.texture import composite_texture
from sunlit.errors import InputFileError
from sunlit.estimation.probe_sun import sun_irradiance
from sunlit.lighting.decomposition import albedo_for_plane
from sunlit.lighting.outdoor.shadow_matte import matte_from_sun_shading
from sunlit.pipelines import insertion as ins
from sunlit.pipelines.insertion import render as rend
from sunlit.scene import Sun


def given_sun(prep) -> Sun:
    """The sun of lighting.json (direction, ``sun_irradiance``, angle), or
    ``--sun-dir`` for the direction, or the probe's disk for either."""
    scene = prep.scene
    if prep.sun_dir is None:
        scene.require("lighting", why="the sun direction (lighting.json 'sun_direction'), or give --sun-dir")
        raise InputFileError(f"{scene.path}/lighting.json has no 'sun_direction'; add it or give --sun-dir")
    E, _ = sun_irradiance(scene, prep.probe_sun)
    if E is None:
        scene.require("lighting", why="the sun's strength (lighting.json 'sun_irradiance')")
        raise InputFileError(f"{scene.path}/lighting.json has no 'sun_irradiance'; the baselines need it")
    return Sun(direction=prep.sun_dir, irradiance=tuple(E), angle_deg=scene.lighting.get("sun_angle_deg", 0.53))


def insert_envmap(req: ins.InsertRequest, render=None) -> dict:
    """Envmap + unoccluded sun (the "Environment light" baseline)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    prep = ins.prepare(req, render_mod.mesh_bounds, needs_envmap=True)
    scene = prep.scene
    albedo, _ = albedo_for_plane(scene.image, scene.albedo, scene.shading)
    desc = rend.insertion_scene(prep, scene.envmap, albedo, sun=given_sun(prep))
    with prep.timer.stage("render"):
        renders = rend.render_insertion(desc, render, req.render.progress)
    with prep.timer.stage("composite"):
        image, visible = rend.composite(prep, renders)
    record = rend.base_record(prep, "envmap")
    record.update({"mode": "given", **renders.record()})
    return rend.finish(prep, image, visible, record)


def insert_texture(req: ins.InsertRequest, render=None) -> dict:
    """Unoccluded sun darkened by the projected ground shadow matte (Eqs. 17-19)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    prep = ins.prepare(req, render_mod.mesh_bounds, needs_envmap=True)
    scene, plane = prep.scene, prep.plane
    sun = given_sun(prep)
    with prep.timer.stage("matte"):
        scene.require("shading_sun", why="the texture baseline's ground shadow matte")
        matte = matte_from_sun_shading(scene.shading_sun, scene.normal, prep.sun_dir, sun.irradiance)
    albedo, _ = albedo_for_plane(scene.image, scene.albedo, scene.shading)
    desc = rend.insertion_scene(prep, scene.envmap, albedo, sun=sun)
    with prep.timer.stage("render"):
        renders = rend.render_insertion(desc, render, req.render.progress, form="light_groups")
    with prep.timer.stage("composite"):
        image, visible = composite_texture(scene.image, scene.camera, plane, prep.sun_dir, matte,
                                           renders.with_object, renders.without_object, depth=scene.depth,
                                           receiver=rend.shadow_receiver(prep))
    record = rend.base_record(prep, "texture")
    record.update({"mode": "given", **renders.record()})
    return rend.finish(prep, image, visible, record)


__all__ = ["given_sun", "insert_envmap", "insert_texture"]
