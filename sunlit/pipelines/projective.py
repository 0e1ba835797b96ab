"""ProjectiveShading insertion (projective-shading paper, §3): the object is lit
by the environment map seen from the insertion point plus the *sunlight map*,
a spread-0 area light projecting the camera-view direct shading, warped into
the sun's view, onto the scene; it is composited with the shadow-catcher ratio.

The method as a sequence of named steps (:func:`insert`):

1. ``prepare``                the inputs, the photo-only completion, the proxy
                              plane and the placed object (shared steps);
2. ``estimate_sun_step``      the sun direction from the shadows (§3.1.2,
                              :mod:`sunlit.lighting.sun`) unless given;
3. ``estimate_envmap_step``   the envmap reprojected from the photo
                              (:mod:`sunlit.lighting.envmap.from_photo`) unless
                              given, else ``calibrate_envmap_step``;
4. ``sunlight_map_step``      Eqs. 1-3 and the camera -> sun warp (§3.2.2,
                              :func:`sunlit.lighting.sunlight_map.build_sunlight_map`);
                              with the depth map's receivers, each sun ray read
                              where it meets the real scene below the object
                              (:func:`~sunlit.lighting.sunlight_map.build_sunlight_map_at_receivers`);
   ``receivers_step``         the depth map's surfaces the shadow can reach, off
                              the plane, as shadow catchers beside it;
5. render (one path trace), ``refine_shadows_step`` (§3.3 step 1,
   :mod:`sunlit.compositing.shadow_refinement`), composite, write.

``S_direct`` (Eq. 1) is taken from ``shading_sun.exr`` when the folder has it;
otherwise ``shading.exr`` minus ``S_env_o`` from the envmap (Eq. 2). A given
envmap that shows the sun (a probe shot in sunlight) has lost it in ``prepare``
(:mod:`sunlit.estimation.probe_sun`): Eq. 2 integrates the environment
excluding the sun, which the sunlight map carries. With neither shading map,
but the sun's irradiance (lighting.json's ``sun_irradiance``, else the probe's
unclipped disk), an unoccluded Blender SUN is used instead of the sunlight map
(a warning says real shadows are then missing). The plane's albedo is the
albedo map projected from the camera (the photo divided by the shading where
no albedo map is given), which did better than a constant albedo on rendered
rooms when the method was built.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from sunlit.colour import linear_to_srgb, srgb_to_linear
from sunlit.compositing.shadow_refinement import (
    diffusion_inpaint,
    match_shadow_darkness,
    real_shadow_ratio,
    require_diffusion,
    virtual_shadow_mask,
)
from sunlit.errors import SunlitWarning
from sunlit.estimation.probe_sun import sun_irradiance
from sunlit.geometry.pixels import median_near, valid_geometry
from sunlit.geometry.receivers import confirmed_sun, depth_receiver_mesh, shadow_reach
from sunlit.io.images import write_exr
from sunlit.lighting.decomposition import albedo_for_plane
from sunlit.lighting.envmap.from_photo import calibrate_to_shadow, envmap_from_photo, local_shadow
from sunlit.lighting.envmap.irradiance import shading_from_envmap
from sunlit.lighting.sun.opening import opening_from_sunlit_patch
from sunlit.lighting.sun.regions import sunlit_mask
from sunlit.lighting.sunlight_map import build_sunlight_map, build_sunlight_map_at_receivers, direct_shading
from sunlit.pipelines import insertion as ins
from sunlit.pipelines.insertion import render as rend
from sunlit.scene import ShadowCatcher, Sun


@dataclass
class ProjectiveLighting:
    """What the estimation steps found: enough to light and composite any object
    standing on the same plane (the animation renders many from one)."""

    envmap: np.ndarray
    regions: object                 # SunlitRegions or None
    receiver: np.ndarray | None
    env_estimated: bool
    record: dict
    sun_estimate: object = None


def estimate_envmap_step(prep, regions, receiver, sun_estimate=None):
    """The envmap from the photo (reprojected and calibrated) when none is
    given; returns its record, or None when the envmap was given. The
    directions the photo does not show are filled from the room completed as
    a box, with the window out of view the sun estimate
    found (``sun_estimate.opening``) showing the sky."""
    scene = prep.scene
    if scene.envmap is not None:
        return None
    scene.require("camera", "depth", why="the environment light from the photo (or give envmap.exr)")
    shadow = None if regions is None or receiver is None else regions.shadow & receiver
    # An estimated (photo-only) shading is grey: scale the envmap to it in
    # luminance only, keeping the photo's colour (sunlit.estimation.photo_only).
    estimated = prep.estimated is not None and "shading" in prep.estimated.get("estimated", [])
    opening = None
    est = sun_estimate
    if est is not None and est.opening is not None and est.irradiance is not None:
        opening = (est.direction, est.opening.wall_inward, est.opening.patch_points, est.irradiance)
    elif prep.sun_dir is not None:     # given, or another estimator's: the window the sunlit patch came through
        opening = opening_from_sunlit_patch(scene, regions, receiver, prep.sun_dir)
    shading = scene.shading
    if shading is not None and receiver is not None:     # the shadow near the object, split there
        shadow = local_shadow(shading, receiver, prep.pixel, shadow)
    if scene.shading_env is not None and receiver is not None:
        # the environment's own shading given (bench run --oracle-strength): calibrate to it near the
        # object on the plane, as calibrate_envmap_step does a given envmap
        shading, shadow = scene.shading_env, receiver
    env, info = envmap_from_photo(scene.camera, scene.depth, scene.image, prep.plane.point, prep.plane.normal,
                                  shading=shading, shadow=shadow, at=prep.pixel,
                                  per_channel=not estimated, opening=opening,
                                  normal=scene.normal if prep.req.estimation.unseen_fill == "room" else None)
    scene.envmap = env
    return info


def calibrate_envmap_step(prep, regions, receiver):
    """Scale a given envmap per channel so its plane shading (Eq. 2) equals the
    environment shading the photo shows near the object: ``shading_env.exr``
    there when given, else the shading of the shadowed plane pixels nearest it.
    A probe's envmap and the plane's measured indirect light disagree (by
    a factor per case on the benchmark: parallax, nearby bright surfaces);
    the sunlight map (Eq. 1) and the rendered object then start from the
    photo's own number. It helps a little in given mode (docs/history.md,
    "Indoor benchmark: Table 1 analogue" and "Ablations"). Returns the record,
    or None when nothing was changed."""
    scene, pixel = prep.scene, prep.pixel
    if not prep.req.estimation.calibrate_envmap or receiver is None:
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
    scene.envmap, f = calibrate_to_shadow(scene.envmap, prep.plane.normal, target)
    return {"envmap_calibration": np.asarray(f).tolist(), "envmap_calibration_source": source}


def estimate_lighting(prep) -> ProjectiveLighting:
    """Steps 2-3 on a prepared scene: the sun direction, the sunlit regions and
    the envmap (the scene's envmap is set in place)."""
    scene, timer = prep.scene, prep.timer
    receiver = ins.receiver(prep)
    with timer.stage("sun"):
        est = ins.shadow_length_step(prep, ins.estimate_sun_step(prep))
        regions = est.regions if est is not None else None
        if regions is None and scene.shading is not None and not prep.no_direct_sun:
            regions = sunlit_mask(scene.shading, valid_geometry(scene.depth, scene.normal)
                                  if scene.depth is not None and scene.normal is not None else None,
                                  region=receiver)
    with timer.stage("envmap"):
        env_info = estimate_envmap_step(prep, regions, receiver, est)
        calib = calibrate_envmap_step(prep, regions, receiver) if env_info is None else None
    given = [n for n in ("sun_direction",) if n in scene.lighting] + (["envmap"] if env_info is None else [])
    record = {**(est.record() if est is not None else {}),
              "mode": "estimated" if (est is not None or env_info is not None) else "given", "given": given,
              "envmap_source": "envmap.exr" if env_info is None else "reprojected photo",
              "envmap_estimate": env_info, **(calib or {})}
    return ProjectiveLighting(scene.envmap, regions, receiver, env_info is not None, record, est)


def sunlight_map_step(prep, envmap):
    """Eq. 2's ``S_env_o``, then the sunlight map from ``S_direct`` (Eqs. 1, 3);
    without any shading but a known ``sun_irradiance``, an unoccluded SUN.
    Returns (sunlight map or None, sun or None, S_env_o, direct source)."""
    scene, plane, v = prep.scene, prep.plane, prep.sun_dir
    S_env_o = shading_from_envmap(envmap, plane.normal[None])[0]   # Eq. 2
    if prep.no_direct_sun:       # lit by the environment alone: no sunlight map, no sun
        return None, None, S_env_o, "none (no direct sun)"
    if scene.shading_sun is not None:
        S_direct, source = scene.shading_sun, "shading_sun.exr"
    elif scene.shading is not None:
        S_direct, source = direct_shading(scene.shading, S_env_o), "shading.exr - S_env_o"
    elif sun_irradiance(scene, prep.probe_sun)[0] is not None:
        warnings.warn("no shading_sun.exr or shading.exr: the sun is not occluded by real objects "
                      "(no real shadows on the object)", SunlitWarning, stacklevel=2)
        E, source = sun_irradiance(scene, prep.probe_sun)
        sun = Sun(direction=v, irradiance=tuple(E), angle_deg=scene.lighting.get("sun_angle_deg", 0.53))
        return None, sun, S_env_o, f"{source} (unoccluded sun: no shading map given)"
    else:
        scene.require("shading", why="the sunlight map (Eq. 1: S_direct = S - S_env_o)")
    if at_receivers(prep):       # each sun ray's light where it meets the real scene below the object
        slm, _ = build_sunlight_map_at_receivers(scene.camera, plane, v, prep.corners, S_direct, scene.depth,
                                                 scene.normal)
        return slm, None, S_env_o, source
    slm = build_sunlight_map(scene.camera, plane, v, prep.corners, S_direct, depth=scene.depth)
    return slm, None, S_env_o, source


def at_receivers(prep) -> bool:
    """Whether the depth map's surfaces receive (``--shadow-receivers depth`` with the ratio form,
    a depth and a normal map): then the sunlight map is read at them too
    (:func:`~sunlit.lighting.sunlight_map.build_sunlight_map_at_receivers`)."""
    r, scene = prep.req.render, prep.scene
    return r.shadow_receivers == "depth" and r.composite == "ratio" and scene.depth is not None \
        and scene.normal is not None


def receivers_step(prep, albedo, sunlight_map=None, shading_direct=None):
    """The real surfaces off the plane the object's shadow can reach, from the depth map
    (:mod:`sunlit.geometry.receivers`), as a catch-only :class:`~sunlit.scene.ShadowCatcher` with
    ``albedo`` (constant or seen from the camera); sets ``prep.receivers`` (its pixels, where the
    composite takes its shadow: with the ``sunlight_map`` and the photo's direct shading
    ``shading_direct`` and normals, weighted by the share of the map's sun there that the photo
    confirms, :func:`~sunlit.geometry.receivers.confirmed_sun`; with the map read at the receivers
    (:func:`at_receivers`) a surface the sun's rays meet first has its own texel, so the weight is about 1
    there). Returns ([catcher] or [], record)."""
    scene = prep.scene
    if scene.depth is None:
        return [], {"shadow_receivers": "plane"}
    centre, radius = shadow_reach(prep.plane, prep.corners, None if prep.no_direct_sun else prep.sun_dir)
    region = None if prep.req.render.full_frame or prep.lamps else rend.insertion_region(prep)
    mesh = depth_receiver_mesh(scene.camera, scene.depth, prep.plane, centre, radius, region=region)
    if mesh is None:
        return [], {"shadow_receivers": "plane"}
    weight = mesh.mask.astype(np.float32)
    if sunlight_map is not None and shading_direct is not None and scene.normal is not None:
        cols, rows = mesh.pixels[:, 0], mesh.pixels[:, 1]
        weight[rows, cols] = confirmed_sun(mesh.vertices, scene.normal[rows, cols, :3], sunlight_map.direction,
                                           sunlight_map.image, sunlight_map.projection_matrix(),
                                           shading_direct[rows, cols, :3])
    prep.receivers = weight
    return [ShadowCatcher.from_receiver(mesh, albedo)], {
        "shadow_receivers": "plane+depth", "receiver_triangles": int(len(mesh.triangles)),
        "receiver_pixels": int(mesh.mask.sum()),
        "receiver_sun_confirmed": float(weight[mesh.mask].mean())}


def refine_shadows_step(prep, result, light: ProjectiveLighting):
    """§3.3 step 1 on the shadow-catcher ratio (in place); returns the record.
    "auto" runs it only when the envmap was estimated: with a given envmap it
    made shadows worse on the benchmark (docs/benchmarks.md)."""
    scene, regions, receiver = prep.scene, light.regions, light.receiver
    mode = prep.req.estimation.shadow_refine
    if mode == "auto":
        mode = "global" if light.env_estimated else "none"
    if mode == "none" or regions is None or scene.shading is None or receiver is None:
        return {"shadow_refinement": "none"}
    lit = regions.lit & receiver
    real = real_shadow_ratio(scene.shading, lit, regions.shadow & receiver, prep.pixel)
    R, k = match_shadow_darkness(result.shadow_catcher, lit, real)
    prep.refined = (lit.astype(np.float32), k)
    result.shadow_catcher = np.concatenate([R, result.shadow_catcher[..., 3:]], axis=2) \
        if result.shadow_catcher.shape[2] > 3 else R
    return {"shadow_refinement": "global", "shadow_darkness_k": np.asarray(k).tolist(),
            "real_shadow_ratio": None if real is None else np.asarray(real).tolist()}


def render_and_composite(prep, light: ProjectiveLighting, render):
    """Steps 4-5 for the object as placed in ``prep``; returns (image, visible, record)."""
    req, scene, timer = prep.req, prep.scene, prep.timer
    with timer.stage("near_field"):
        kind = req.render.near_field
        backdrop, near_rec = rend.near_field(prep, kind, box=rend.room_of(prep) if kind == "room" else None)
        if backdrop is not None and "envmap_calibration" in light.record:   # reflections: the envmap's own radiance
            backdrop.room_scale = tuple(1.0 / np.asarray(light.record["envmap_calibration"], float))
    with timer.stage("sunlight_map"):
        slm, sun, S_env_o, direct_source = sunlight_map_step(prep, light.envmap)
        albedo, albedo_source = albedo_for_plane(scene.image, scene.albedo, scene.shading)
        direct = scene.shading_sun if scene.shading_sun is not None else \
            None if scene.shading is None else direct_shading(scene.shading, S_env_o)
        plane_only = req.render.shadow_receivers == "plane" or req.render.composite != "ratio"
        catchers, receivers_rec = ([], {"shadow_receivers": "plane"}) if plane_only \
            else receivers_step(prep, albedo, slm, direct)
    desc = rend.insertion_scene(prep, light.envmap, albedo, sunlight_map=slm, sun=sun, backdrop=backdrop,
                               catchers=catchers)
    with timer.stage("render"):
        renders = rend.render_insertion(desc, render, req.render.progress, form=req.render.composite)
    with timer.stage("shadow_refinement"):
        refine_rec = {"shadow_refinement": "none"}
        if renders.without_object is None:
            refine_rec = refine_shadows_step(prep, renders.with_object, light)
    with timer.stage("composite"):
        image, visible = rend.composite(prep, renders)
        if req.estimation.diffusion_model:
            virt = virtual_shadow_mask(renders.with_object.shadow_catcher) & ~(visible > 0)
            image = srgb_to_linear(diffusion_inpaint(linear_to_srgb(np.clip(image, 0, 1)), virt,
                                                     req.estimation.diffusion_model, seed=req.render.seed))
            refine_rec["shadow_refinement"] += "+diffusion"
    record = {"shading_env_o": np.asarray(S_env_o).tolist(), "direct_shading_source": direct_source,
              "plane_albedo_source": albedo_source,
              "sunlight_map": None if slm is None else {
                  "center": slm.center.tolist(), "axis_x": slm.axis_x.tolist(),
                  "size": list(slm.size), "resolution": list(slm.resolution)},
              **refine_rec, **near_rec, **receivers_rec,
              "compositing": req.render.composite, **renders.record()}
    prep.rendered = desc
    return image, visible, record


def insert(req: ins.InsertRequest, render=None) -> dict:
    """Run the whole insertion; returns the JSON record (also written)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    if req.estimation.diffusion_model:
        require_diffusion(req.estimation.diffusion_model)     # fail before minutes of rendering
    extras = (("envmap", "envmap.exr"),) if req.save_envmap else ()
    prep = ins.prepare(req, render_mod.mesh_bounds, extras=extras)
    light = estimate_lighting(prep)
    image, visible, render_rec = render_and_composite(prep, light, render)
    record = rend.base_record(prep, "projective")
    record.update({**light.record, **render_rec})
    writers = rend.blend_extras(prep)
    if req.save_envmap:          # the envmap the object was lit with (camera space, SPEC axes, calibrated)
        record["extra_outputs"] = {"envmap": prep.outputs["envmap"].name}
        writers["envmap"] = lambda p: write_exr(p, light.envmap)
    return rend.finish(prep, image, visible, record, extras=writers)


__all__ = ["ProjectiveLighting", "calibrate_envmap_step", "estimate_envmap_step", "estimate_lighting", "insert",
           "receivers_step", "refine_shadows_step", "render_and_composite", "sunlight_map_step"]
