"""ProjectiveShading insertion (projective-shading paper, §3): the object is lit
by the environment map seen from the insertion point plus the *sunlight map*,
a spread-0 area light projecting the camera-view direct shading, warped into
the sun's view, onto the scene; it is composited with the shadow-catcher ratio.

This module is the method as a sequence of named steps: the sun direction
(given, or estimated by :mod:`sunlit.lighting.sun_estimation`, §3.1.2), the
environment map (given, or reprojected from the photo by
:mod:`sunlit.lighting.envmap_from_photo`), the sunlight map (§3.2.2), one
path-traced render, shadow refinement (§3.3,
:mod:`sunlit.compositing.shadow_refinement`) and compositing. Maps in the
scene folder are used as given (the paper's '*' rows).

``S_direct`` (Eq. 1) is taken from ``shading_sun.exr`` when the folder has it;
otherwise ``shading.exr`` minus ``S_env_o`` from the envmap (Eq. 2). With
neither, but ``sun_irradiance`` in lighting.json, an unoccluded Blender SUN is
used instead of the sunlight map (a warning says real shadows are then
missing). The plane's albedo is the albedo map projected from the camera (the
photo divided by the shading where no albedo map is given): FACTS.md measured
~0.01 SSIM gained by it over a constant albedo.
"""
from __future__ import annotations

import sys

import numpy as np

from sunlit.compositing.shadow_refinement import (diffusion_inpaint, match_shadow_darkness,
                                                  real_shadow_ratio, require_diffusion,
                                                  virtual_shadow_mask)
from sunlit.io.images import linear_to_srgb, srgb_to_linear
from sunlit.lighting.envmap_from_photo import calibrate_to_shadow, envmap_from_photo
from sunlit.lighting.irradiance import shading_from_envmap
from sunlit.lighting.sun_estimation import estimate_sun, median_near, sunlit_mask, valid_geometry
from sunlit.lighting.sunlight_map import (camera_view_sunlight, direct_shading, sunlight_map_frame,
                                          warp_to_sun_view)
from sunlit.pipelines import insertion as ins
from sunlit.scene import Envmap, ProxyPlane, RenderSettings, Scene, SceneObject, Sun


def plane_albedo(scene):
    if scene.albedo is not None:
        return np.clip(scene.albedo, 0.0, 1.0), "albedo.exr"
    if scene.shading is not None:
        return np.clip(scene.image / np.maximum(scene.shading, 1e-4), 0.0, 1.0), "image / shading"
    return (0.5, 0.5, 0.5), "constant 0.5"


def build_sunlight_map(scene, plane, v, corners, S_env_o):
    """Eqs. 1-3 and the camera -> sun view homography."""
    if scene.shading_sun is not None:
        S_direct, source = scene.shading_sun, "shading_sun.exr"
    else:
        scene.require("shading", why="the sunlight map (Eq. 1: S_direct = S - S_env_o)")
        S_direct, source = direct_shading(scene.shading, S_env_o), "shading.exr - S_env_o"
    L_cam = camera_view_sunlight(S_direct, plane.normal, v)
    known = None
    if scene.depth is not None:
        known = ins.plane_receiver_mask(scene.depth, ins.plane_depth_map(scene.camera, plane)) > 0
    frame = sunlight_map_frame(plane, v, corners, scene.camera)
    return warp_to_sun_view(L_cam, scene.camera, plane, v, frame, known_cam=known), source


def receiver_pixels(scene, plane):
    """Pixels that show the proxy plane (known depth on the plane)."""
    if scene.depth is None:
        return None
    d = scene.depth[..., 0] if scene.depth.ndim == 3 else scene.depth
    known = np.isfinite(d) & (d > 0)
    return known & (ins.plane_receiver_mask(scene.depth, ins.plane_depth_map(scene.camera, plane)) > 0)


def estimate_sun_step(prep, receiver):
    """§3.1.2 when the sun direction is not given; updates ``prep`` and
    returns the estimate (None when the direction was given)."""
    if prep.sun_dir is not None:
        return None
    scene = prep.scene
    scene.require("camera", "depth", "normal", "shading",
                  why="estimating the sun direction (or give --sun-dir X,Y,Z)")
    est = estimate_sun(scene.camera, scene.depth, scene.normal, scene.shading, prep.plane.normal,
                       envmap=scene.envmap, receiver=receiver, point=prep.plane.point)
    prep.sun_dir, prep.sun_dir_source = est.direction, est.initial_source
    if not est.refined:
        print(f"sunlit: warning: {'; '.join(est.notes)}", file=sys.stderr)
    return est


def estimate_envmap_step(prep, regions, receiver):
    """The envmap from the photo (reprojected and calibrated) when none is given."""
    scene = prep.scene
    if scene.envmap is not None:
        return None
    scene.require("camera", "depth", why="the environment light from the photo (or give envmap.exr)")
    shadow = None if regions is None or receiver is None else regions.shadow & receiver
    # An estimated (photo-only) shading is grey: scale the envmap to it in
    # luminance only, keeping the photo's colour (sunlit.pipelines.photo).
    estimated = prep.estimated is not None and "shading" in prep.estimated.get("estimated", [])
    env, info = envmap_from_photo(scene.camera, scene.depth, scene.image, prep.plane.point, prep.plane.normal,
                                  shading=scene.shading, shadow=shadow, at=prep.pixel,
                                  per_channel=not estimated)
    scene.envmap = env
    return info


def calibrate_envmap_step(req, scene, plane, regions, receiver, pixel):
    """Scale a given envmap per channel so its plane shading (Eq. 2) equals the
    environment shading the photo shows near the object: ``shading_env.exr``
    there when given, else the shading of the shadowed plane pixels nearest it.
    A probe's envmap and the plane's measured indirect light disagree (the
    per-case factors on the benchmark average 0.85-1.43: parallax, nearby
    bright surfaces); the sunlight map
    (Eq. 1) and the rendered object then start from the photo's own number.
    Measured in given mode: object SSIM 0.9322 with it, 0.9303 without
    (docs/benchmarks.md). Returns the record, or None when nothing was changed."""
    if not req.calibrate_envmap or receiver is None:
        return None
    target, source = None, None
    if scene.shading_env is not None:
        target = median_near(scene.shading_env, receiver, pixel, n=200)
        source = "shading_env.exr near the object"
    elif scene.shading is not None and regions is not None:
        target = median_near(scene.shading, regions.shadow & receiver, pixel, n=200)
        source = "shadowed plane shading near the object"
    if target is None:
        return None
    scene.envmap, f = calibrate_to_shadow(scene.envmap, plane.normal, target)
    return {"envmap_calibration": np.asarray(f).tolist(), "envmap_calibration_source": source}


def refine_shadows_step(req, scene, result, regions, receiver, pixel, env_estimated):
    """§3.3 step 1 on the shadow-catcher ratio (in place); returns the record.
    "auto" runs it only when the envmap was estimated: with a given envmap it
    made shadows worse on the benchmark (docs/benchmarks.md)."""
    mode = req.shadow_refine
    if mode == "auto":
        mode = "global" if env_estimated else "none"
    if mode == "none" or regions is None or scene.shading is None:
        return {"shadow_refinement": "none"}
    lit = regions.lit & receiver
    real = real_shadow_ratio(scene.shading, lit, regions.shadow & receiver, pixel)
    R, k = match_shadow_darkness(result.shadow_catcher, lit, real)
    result.shadow_catcher = np.concatenate([R, result.shadow_catcher[..., 3:]], axis=2) \
        if result.shadow_catcher.shape[2] > 3 else R
    return {"shadow_refinement": "global", "shadow_darkness_k": np.asarray(k).tolist(),
            "real_shadow_ratio": None if real is None else np.asarray(real).tolist()}


def insert(req: ins.InsertRequest, render=None) -> dict:
    """Run the whole insertion; returns the JSON record (also written)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    if req.diffusion_model:
        require_diffusion(req.diffusion_model)     # fail before minutes of rendering
    prep = ins.prepare(req, render_mod.mesh_bounds, estimates_lighting=True)
    scene, plane, timer = prep.scene, prep.plane, prep.timer
    receiver = receiver_pixels(scene, plane)
    with timer.stage("sun"):
        est = estimate_sun_step(prep, receiver)
        v = prep.sun_dir
        regions = est.regions if est is not None else None
        if regions is None and scene.shading is not None:
            regions = sunlit_mask(scene.shading, valid_geometry(scene.depth, scene.normal)
                                  if scene.depth is not None and scene.normal is not None else None,
                                  region=receiver)
    with timer.stage("envmap"):
        env_info = estimate_envmap_step(prep, regions, receiver)
        calib = calibrate_envmap_step(req, scene, plane, regions, receiver, prep.pixel) \
            if env_info is None else None
    with timer.stage("sunlight_map"):
        S_env_o = shading_from_envmap(scene.envmap, plane.normal[None])[0]   # Eq. 2
        slm, sun = None, None
        if scene.shading_sun is None and scene.shading is None and "sun_irradiance" in scene.lighting:
            # No shading to read occlusion from: an unoccluded sun of the given strength.
            sun = Sun(direction=v, irradiance=scene.lighting["sun_irradiance"],
                      angle_deg=scene.lighting.get("sun_angle_deg", 0.53))
            direct_source = "lighting.json sun_irradiance (unoccluded sun: no shading map given)"
            print("sunlit: warning: no shading_sun.exr or shading.exr: the sun is not occluded "
                  "by real objects (no real shadows on the object)", file=sys.stderr)
        else:
            slm, direct_source = build_sunlight_map(scene, plane, v, prep.corners, S_env_o)
        albedo, albedo_source = plane_albedo(scene)
    desc = Scene(camera=scene.camera,
                 objects=[SceneObject(mesh_path=req.mesh, transform=prep.object_to_camera,
                                      material=req.material)],
                 plane=ProxyPlane(point=plane.point, normal=plane.normal, albedo=albedo),
                 envmap=Envmap(scene.envmap), sunlight_map=slm, sun=sun,
                 backdrop=ins.backdrop_from_depth(scene, plane) if req.near_geometry else None,
                 settings=RenderSettings(samples=req.samples, seed=req.seed, denoise=req.denoise,
                                         threads=req.threads))
    with timer.stage("render"):
        result = render(desc, progress=req.progress)
        if req.composite == "additive":   # Debevec: plane rendered with and without the object
            desc.plane.shadow_catcher = False
            result = render(desc, progress=req.progress)
            desc.objects = []
            empty = render(desc, progress=req.progress)
            renders = 2
        else:
            empty, renders = None, result.path_traced_renders
    with timer.stage("shadow_refinement"):
        refine_rec = {"shadow_refinement": "none"}
        if empty is None and receiver is not None:
            refine_rec = refine_shadows_step(req, scene, result, regions, receiver, prep.pixel,
                                             env_estimated=env_info is not None)
    with timer.stage("composite"):
        image, visible = ins.composite(scene, result, plane, empty=empty)
        if req.diffusion_model:
            virt = virtual_shadow_mask(result.shadow_catcher) & ~(visible > 0)
            image = srgb_to_linear(diffusion_inpaint(linear_to_srgb(np.clip(image, 0, 1)), virt,
                                                     req.diffusion_model, seed=req.seed))
            refine_rec["shadow_refinement"] += "+diffusion"
    record = ins.base_record(prep, "projective")
    if est is not None:
        record.update(est.record())
    given = [n for n in ("sun_direction",) if n in scene.lighting] + (["envmap"] if env_info is None else [])
    record.update({
        "mode": "estimated" if (est is not None or env_info is not None) else "given",
        "given": given,
        "envmap_source": "envmap.exr" if env_info is None else "reprojected photo",
        "envmap_estimate": env_info,
        **(calib or {}),
        "shading_env_o": np.asarray(S_env_o).tolist(),
        "direct_shading_source": direct_source,
        "plane_albedo_source": albedo_source,
        "sunlight_map": None if slm is None else {
            "center": slm.center.tolist(), "axis_x": slm.axis_x.tolist(),
            "size": list(slm.size), "resolution": list(slm.resolution)},
        **refine_rec,
        "near_geometry": bool(req.near_geometry and desc.backdrop is not None),
        "compositing": req.composite,
        "path_traced_renders": renders,
        "render_timings": result.timings,
    })
    return ins.finish(prep, image, visible, record)
