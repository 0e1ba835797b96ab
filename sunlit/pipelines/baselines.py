"""The two classic baselines the benchmark compares against.

``envmap`` — the paper's "Environment light" row (projective-shading Table 1):
the object is lit by the envmap seen from the insertion point plus the sun,
with no occlusion of the sunlight, and composited with the same shadow-catcher
ratio as the method. The sun is a Blender SUN lamp of the given irradiance and
angular diameter: the same light as a bright disk folded into the envmap (a
0.53 deg disk is far below one envmap pixel), sampled without the noise.

``texture`` — sun rendered unoccluded, then darkened by the ground's shadow
matte projected along the sun direction (outdoor paper §3.1 and Eq. 17;
Valença et al.): for an object point X the matte is read where the sun ray
through X meets the proxy plane. The background follows Eq. 18: the ratio of
(sun * matte + env) with and without the object, so real shadows are not
darkened twice; then Eq. 19. It needs the sun and env contributions apart
(Cycles light groups) with and without the object: two renders. It cannot
render glossy or glass objects correctly (the matte is applied where the
surface is, not where the reflected or refracted ray goes); the benchmark
shows that.
"""
from __future__ import annotations

import cv2
import numpy as np

from sunlit.compositing.differential import (composite_ratio, plane_receiver_mask,
                                             visible_object_mask)
from sunlit.lighting.sunlight_map import shadow_on_plane
from sunlit.pipelines import insertion as ins
from sunlit.pipelines.projective import plane_albedo
from sunlit.scene import Envmap, ProxyPlane, RenderSettings, Scene, SceneObject, Sun


def given_sun(prep) -> Sun:
    scene = prep.scene
    if "sun_irradiance" not in scene.lighting:
        scene.require("lighting", why="the sun's strength (lighting.json 'sun_irradiance')")
        from sunlit.errors import InputFileError
        raise InputFileError(f"{scene.path}/lighting.json has no 'sun_irradiance'; the baselines need it")
    return Sun(direction=prep.sun_dir, irradiance=scene.lighting["sun_irradiance"],
               angle_deg=scene.lighting.get("sun_angle_deg", 0.53))


def _describe(prep, sun, shadow_catcher=True):
    scene, plane, req = prep.scene, prep.plane, prep.req
    albedo, _ = plane_albedo(scene)
    return Scene(camera=scene.camera,
                 objects=[SceneObject(mesh_path=req.mesh, transform=prep.object_to_camera,
                                      material=req.material)],
                 plane=ProxyPlane(point=plane.point, normal=plane.normal, albedo=albedo,
                                  shadow_catcher=shadow_catcher),
                 envmap=Envmap(scene.envmap), sun=sun,
                 settings=RenderSettings(samples=req.samples, seed=req.seed, denoise=req.denoise,
                                         threads=req.threads))


def insert_envmap(req: ins.InsertRequest, render=None) -> dict:
    """Envmap + unoccluded sun (the "Environment light" baseline)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    prep = ins.prepare(req, render_mod.mesh_bounds)
    desc = _describe(prep, given_sun(prep))
    with prep.timer.stage("render"):
        result = render(desc, progress=req.progress)
    with prep.timer.stage("composite"):
        image, visible = ins.composite(prep.scene, result, prep.plane)
    record = ins.base_record(prep, "envmap")
    record.update({"mode": "given", "path_traced_renders": 1, "render_timings": result.timings})
    return ins.finish(prep, image, visible, record)


def sun_visibility_matte(scene, sun_dir, irradiance) -> np.ndarray:
    """M_S^img: the fraction of the sun each pixel receives, from the direct
    shading: pi * S_sun / (E * N.v), in [0, 1] (1 where unknown)."""
    E = float(np.mean(irradiance))
    if scene.shading_sun is None:
        scene.require("shading_sun", why="the texture baseline's ground shadow matte")
    cos = np.einsum("hwc,c->hw", scene.normal, sun_dir) if scene.normal is not None else None
    S = scene.shading_sun.mean(axis=2)
    if cos is None:
        return np.ones(S.shape, np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.pi * S / (E * cos)
    m = np.where(cos > 0.05, m, 0.0)
    return np.clip(np.nan_to_num(m, nan=1.0), 0.0, 1.0).astype(np.float32)


def project_matte_onto_object(matte, camera, plane, sun_dir, positions) -> np.ndarray:
    """Eq. 17's M_S^obj: the ground matte read at the point where the sun ray
    through each object point meets the plane (1 outside the image)."""
    G = shadow_on_plane(positions.reshape(-1, 3), plane, sun_dir)
    uv = camera.project(G).reshape(positions.shape[:2] + (2,)).astype(np.float32) - 0.5
    inside = (uv[..., 0] >= 0) & (uv[..., 0] <= camera.width - 1) & (uv[..., 1] >= 0) & \
             (uv[..., 1] <= camera.height - 1)
    sampled = cv2.remap(matte, uv[..., 0], uv[..., 1], interpolation=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
    return np.where(inside, sampled, 1.0).astype(np.float32)


def texture_composite(scene, plane, sun_dir, matte, A, B):
    """Eqs. 17-19 from two light-group renders, with (``A``) and without
    (``B``) the object: the object's sun term darkened by the ground matte
    projected along the sun (Eq. 17), the background scaled by the ratio of
    (sun * matte + env) with and without the object (Eq. 18), so a virtual
    shadow only darkens what the sun reaches; returns (image, visible)."""
    a_sun, a_env = A.extra["Combined_sun"], A.extra["Combined_env"]
    b_sun, b_env = B.extra["Combined_sun"], B.extra["Combined_env"]
    m_obj = project_matte_onto_object(matte, scene.camera, plane, sun_dir, A.extra["Position"])
    obj = m_obj[..., None] * a_sun + a_env                                  # Eq. 17
    m = matte[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (a_sun * m + a_env) / (b_sun * m + b_env)                   # Eq. 18
    ratio = np.clip(np.nan_to_num(ratio, nan=1.0, posinf=1.0), 0.0, 4.0)
    visible = visible_object_mask(A.alpha, A.object_depth_z, scene.depth)
    if scene.depth is not None:
        w = plane_receiver_mask(scene.depth, ins.plane_depth_map(scene.camera, plane))[..., None]
        ratio = w * ratio + (1 - w)
    return composite_ratio(scene.image, obj, visible, ratio), visible        # Eq. 19


def insert_texture(req: ins.InsertRequest, render=None) -> dict:
    """Unoccluded sun darkened by the projected ground shadow matte (Eqs. 17-19)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    prep = ins.prepare(req, render_mod.mesh_bounds)
    scene, plane, v = prep.scene, prep.plane, prep.sun_dir
    sun = given_sun(prep)
    with prep.timer.stage("matte"):
        matte = sun_visibility_matte(scene, v, sun.irradiance)
    desc = _describe(prep, sun, shadow_catcher=False)
    with prep.timer.stage("render"):
        A = render(desc, progress=req.progress, light_groups=True)
        desc.objects = []
        B = render(desc, progress=req.progress, light_groups=True)
    with prep.timer.stage("composite"):
        image, visible = texture_composite(scene, plane, v, matte, A, B)
    record = ins.base_record(prep, "texture")
    record.update({"mode": "given", "path_traced_renders": 2,
                   "render_timings": {"with_object": A.timings, "without_object": B.timings}})
    return ins.finish(prep, image, visible, record)
