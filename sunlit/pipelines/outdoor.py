"""Outdoor insertion from one photograph (outdoor legacy-photo paper): the sun,
a Perez sky and the surroundings estimated from the photo, real shadows cast
onto the object and the object's shadow blended with the real ones.

The method as named steps (:func:`insert`; :func:`estimate_lighting` is
steps 2-7, which ``sunlit animate`` runs once for all frames):

1. ``prepare``            inputs, photo-only completion with a *ground-plane*
                          layout (§2.2 "we set the ground plane as z = 0"; walls
                          from ``--wall-lines``), the proxy plane and the
                          placed object (shared steps).
2. ``sun_step``           ``--sun-dir`` / lighting.json, two user lines (a
                          vertical object and its shadow, §2.2,
                          :func:`sunlit.lighting.sun.user_lines.sun_from_shadow_lines`),
                          or automatically: the shadows' estimate checked
                          against the Perez fit of the visible sky
                          (:mod:`sunlit.lighting.sun.sky`).
                          A sun below the horizon is an error.
3. ``matte_step``         ``s_sun`` = ``M_S^img`` (Eq. 12): closed-form matting
                          of ``--sun-scribbles``/``--shadow-scribbles``, read
                          off a given ``shading_sun.exr``, or from an automatic
                          trimap (:mod:`sunlit.lighting.outdoor.shadow_matte`).
4. ``material_step``      which samples share ``1/rho``: ``--material-strokes``,
                          else k-means of the given albedo, or of the photo
                          with the shadows lifted by the matte (an estimated
                          albedo keeps shadow colour: Retinex takes the blue
                          shadow edges for reflectance) (:mod:`sunlit.lighting.outdoor.materials`).
5. the surroundings       ``E_obj`` (Eqs. 6, 10): the photo reprojected around
                          the insertion point, upper hemisphere removed.
6. ``solve_step``         Eq. 14 (:func:`sunlit.lighting.outdoor.solve.solve_illumination`):
                          the sky's ``L_z`` and turbidity fitted to the sky
                          pixels, then ``L_sun`` and ``1/rho`` per material,
                          ``P_sky`` scaled by the visible sky (the depth as a
                          height field); ``--specular`` then alternates
                          Eqs. 15-16 (:func:`sunlit.lighting.outdoor.specular.refine_specular_window`).
7. the HDR environment    Fig. 4 (:func:`sunlit.lighting.sky.perez.hdr_envmap`): ``L_z F``
                          above the horizon, the surroundings below; the sun
                          is a separate directional light of irradiance ``L_sun``.
8. render + composite     ``--shadows sunlight_map`` (default): the indoor
                          method's sunlight map of ``s_sun L_sun (n.l)``, one
                          render, shadow-catcher ratio (Eq. 18 with Eq. 17's
                          texture replaced by a light, so glossy and glass
                          objects see the real shadows where their rays go);
                          ``--shadows texture``: Eqs. 17-19 literally.

Anything the scene folder gives is used as given (the '*' rows); the solve
then only goes in the record. A given envmap that shows the sun (a probe shot
in sunlight) has lost its disk in ``prepare`` (:mod:`sunlit.estimation.probe_sun`):
the sun is the separate light, its direction and, when the disk is not
clipped, its irradiance the probe's unless the folder gives them. Units:
``L_sun`` is the sun's irradiance (SPEC ``sun_irradiance``), ``L_z`` the
zenith radiance, Eq. 14 in shading units.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from sunlit.compositing.texture import composite_texture
from sunlit.errors import ParameterError, SunlitWarning
from sunlit.estimation.probe_sun import sun_irradiance
from sunlit.estimation.sun import check_against_sky, no_sun_found, scene_sky
from sunlit.geometry.screen_space import DepthField
from sunlit.io.images import read_drawing, write_exr, write_mask_png
from sunlit.lighting.decomposition import albedo_for_plane, shadow_free
from sunlit.lighting.envmap.from_photo import surroundings_envmap
from sunlit.lighting.envmap.irradiance import shading_from_envmap
from sunlit.lighting.outdoor.materials import kmeans_materials, labels_from_strokes
from sunlit.lighting.outdoor.shadow_matte import (
    auto_trimap,
    matte_from_sun_shading,
    shadow_matte,
    trimap_from_scribbles,
)
from sunlit.lighting.outdoor.solve import DEFAULT_TURBIDITY, model_shading, solve_illumination
from sunlit.lighting.sky.perez import ground_sun_sky_ratio, hdr_envmap
from sunlit.lighting.sun.user_lines import sun_from_shadow_lines
from sunlit.lighting.sunlight_map import build_sunlight_map
from sunlit.pipelines import insertion as ins
from sunlit.pipelines.insertion import render as rend
from sunlit.scene import Sun

EXTRAS = (("envmap", "envmap.exr"), ("matte", "matte.png"))   # OUT.envmap.exr, OUT.matte.png
SOLVE_FAILURES = {
    "samples": "too few material samples on known geometry: draw --material-strokes over lit and shadowed "
               "parts of the same materials",
    "lit and shadowed": "the illumination solve needs sunlit and shadowed pixels of the same material: check "
                        "the shadow matte, or draw --material-strokes over both",
    "no sun": "the illumination solve found no sunlight: the samples need both sunlit and shadowed pixels "
              "(check the shadow matte / scribbles)"}

#: The material step's answer when nothing in the photo is shadowed (and no strokes or albedo are given).
NO_SHADOW_EDGE = ("no material strokes, no albedo.exr, and no sun/shadow edge to remove the shadows with: give "
                  "--material-strokes IMAGE (one colour per material)")


@dataclass
class OutdoorLighting:
    """What the estimation steps found: enough to light and composite any object."""

    sun_dir: np.ndarray
    matte: np.ndarray               # s_sun = M_S^img (H, W)
    envmap: np.ndarray              # HDR environment without the sun (Fig. 4)
    sun_irradiance: np.ndarray      # L_sun (RGB)
    surroundings: np.ndarray        # E_obj's envmap
    turbidity: float
    solve: object                   # DiffuseSolve or None
    record: dict
    sun_estimate: object = None     # SunEstimate when the direction was estimated


def sun_step(prep, receiver):
    """Sets ``prep.sun_dir``; returns (record, the estimate or None). The sun is given (``--sun-dir``,
    lighting.json), drawn (``--sun-lines``: an object and its shadow, §2.2), or estimated from the shadows
    with the outdoor list of estimators -- the visible sky alone last -- and then checked against the sky's
    Perez fit (:mod:`sunlit.estimation.sun`). A sun below the horizon is an error."""
    req, scene, up = prep.req, prep.scene, prep.plane.normal
    est, rec = None, {}
    lines = req.outdoor.sun_lines
    if lines is not None:            # the user's lines beat lighting.json and a lights file, as indoors
        obj, shd = (scene.to_working(ln) for ln in lines)      # photo pixels -> continuous working coordinates
        prep.sun_dir, prep.sun_dir_source = sun_from_shadow_lines(scene.camera, prep.plane, obj, shd), "--sun-lines"
    elif prep.sun_dir is None:
        est = ins.estimate_sun_step(prep, outdoor=True)
        if prep.no_direct_sun:
            return {"sun_elevation_deg": None}, None
        if req.outdoor.sky_sun:
            v, source, rec["sun_from_sky"] = check_against_sky(est, scene, prep.plane, receiver)
            if v is not None:
                prep.sun_dir, prep.sun_dir_source = v, source
        else:
            rec["sun_from_sky"] = {"used": False, "why": "--no-sky-sun"}
    if prep.no_direct_sun:
        return {"sun_elevation_deg": None}, None
    if float(prep.sun_dir @ up) <= 0:
        raise ParameterError("the sun direction is below the horizon (sun . ground normal <= 0): "
                             "check --sun-dir/--sun-lines, or give the sun direction")
    rec["sun_elevation_deg"] = float(np.degrees(np.arcsin(np.clip(prep.sun_dir @ up, -1, 1))))
    return rec, est


def matte_step(prep, receiver):
    """``s_sun`` (H, W) and where it came from."""
    o, scene, v = prep.req.outdoor, prep.scene, prep.sun_dir
    if o.sun_scribbles is not None:
        size = (scene.width, scene.height)
        sun = read_drawing(o.sun_scribbles, "--sun-scribbles", scene.original_size, size).max(axis=2) > 0.5
        shadow = read_drawing(o.shadow_scribbles, "--shadow-scribbles", scene.original_size, size).max(axis=2) > 0.5
        return shadow_matte(scene.image, trimap_from_scribbles(sun, shadow)), "scribbles (closed-form matting)"
    E, _ = sun_irradiance(scene, prep.probe_sun)
    if "shading_sun" in scene.given and E is not None:
        return (matte_from_sun_shading(scene.shading_sun, scene.normal, v, E),
                "shading_sun.exr / (sun_irradiance n.l / pi)")
    labels = np.where(receiver, 0, -1).astype(np.int32) if receiver is not None else None
    tri = auto_trimap(scene.image, labels)
    if tri is None:
        warnings.warn("no sunlit/shadowed ground found for the automatic shadow matte; the ground is taken "
                      "as fully sunlit (give --sun-scribbles/--shadow-scribbles)", SunlitWarning, stacklevel=2)
        return np.ones((scene.height, scene.width), np.float32), "none found (all sunlit)"
    return shadow_matte(scene.image, tri), "automatic trimap (closed-form matting)"


def albedo_estimated(prep) -> bool:
    """Whether the scene's albedo came from the photo-only decomposition."""
    return bool(prep.estimated and "albedo" in prep.estimated.get("estimated", []))


def material_step(prep, receiver, matte):
    """Material labels (H, W; -1 = not a sample) and their source, or
    (None, why) when no grouping is possible without strokes."""
    o, scene = prep.req.outdoor, prep.scene
    if o.material_strokes is not None:
        labels = labels_from_strokes(read_drawing(o.material_strokes, "--material-strokes", scene.original_size,
                                                       (scene.width, scene.height)))
        if labels.max() < 0:
            raise ParameterError(f"--material-strokes {o.material_strokes}: no strokes found (draw each "
                                 "material in its own colour on black)")
        return labels, "--material-strokes"
    if receiver is None or receiver.sum() < 50:
        return None, ("no material strokes and no ground to group by: give --material-strokes IMAGE (one "
                      "colour per material, over lit and shadowed pixels)")
    if scene.albedo is not None and not albedo_estimated(prep):
        values, source = scene.albedo[receiver], "albedo.exr"
    else:
        free = shadow_free(scene.image, matte, receiver)
        if free is None:
            return None, NO_SHADOW_EDGE
        values, source = free[receiver], "the shadow-free photo"
    labels = np.full(receiver.shape, -1, np.int32)
    labels[receiver] = kmeans_materials(values)
    return labels, f"k-means of {source} on the ground ({int(labels.max()) + 1} materials)"


def solve_step(prep, matte, labels, E_env):
    """Eq. 14 with the sky fitted to the sky pixels first, ``P_sky`` scaled
    by the visible sky through the depth as a height field (whatever the
    photo shows is solid behind it: walls, fences and trunks stand on the
    ground; with the thin shells the sun search uses, rays slipped behind
    walls and shadowed ground beside a wall saw far too much sky;
    docs/history.md, "Outdoor method"). Returns the IlluminationSolve."""
    scene, up, o = prep.scene, prep.plane.normal, prep.req.outdoor
    field = points = None
    if scene.depth is not None:
        field = DepthField(scene.camera, scene.depth, max_width=256, thickness_rel=1e3, thickness_abs=1e3)
        points = scene.camera.points_from_depth(scene.depth)
    return solve_illumination(scene.image, scene.normal, points, labels, matte, prep.sun_dir, up, E_env,
                              sky=scene_sky(scene, up), field=field, min_inv_rho=o.min_inv_rho)


def specular_step(prep, matte, labels, E_env, solved) -> dict:
    """``--specular``: Eqs. 15-16 after the diffuse solve; updates the solve
    and its record in place and returns the step's record."""
    from sunlit.lighting.outdoor.specular import refine_specular_window
    scene, up, v, sol, rec = prep.scene, prep.plane.normal, prep.sun_dir, solved.solve, solved.record
    points = scene.camera.points_from_depth(scene.depth)
    res, spec = refine_specular_window(scene.image, scene.normal, points, labels, matte, v, up, E_env, sol,
                                       solved.turbidity, sky_fixed=rec["sky_zenith_source"].startswith("fit"),
                                       alpha=prep.req.outdoor.specular_exponent)
    sol.sun, sol.sky = res.sun, res.sky
    rec.update({"sun_irradiance": res.sun.tolist(), "sky_zenith_radiance": res.sky.tolist(),
                "ground_sun_sky_ratio": ground_sun_sky_ratio(res.sun, res.sky, v, up, solved.turbidity)})
    return spec


def estimate_lighting(prep, solve: bool = True) -> OutdoorLighting:
    """Steps 2-7 on a prepared scene (the sun direction is set on ``prep``).
    ``solve`` False skips Eq. 14 when the folder gives the lighting."""
    scene, plane, timer = prep.scene, prep.plane, prep.timer
    up = plane.normal
    receiver = ins.receiver(prep)
    with timer.stage("sun"):
        sun_rec, est = sun_step(prep, receiver)
        v = prep.sun_dir
    if prep.no_direct_sun:
        return overcast_lighting(prep, sun_rec)
    with timer.stage("matte"):
        matte, matte_source = matte_step(prep, receiver)
    with timer.stage("surroundings"):
        E_env, env_info = surroundings_envmap(scene.camera, scene.depth, scene.image, plane.point, up)
    with timer.stage("solve"):
        solve_rec, sol, T = {"skipped": "the given lighting is used"}, None, DEFAULT_TURBIDITY
        L_given, L_source = sun_irradiance(scene, prep.probe_sun)
        given_light = scene.envmap is not None and L_given is not None
        if solve or not given_light:
            labels, mat_source = material_step(prep, receiver, matte)
            solved = solve_step(prep, matte, labels, E_env) if labels is not None else None
            failure = mat_source if labels is None else SOLVE_FAILURES.get(solved.failure)
            if failure is not None and not given_light:
                unshadowed = (solved.failure in ("lit and shadowed", "no sun") if solved is not None
                              else failure == NO_SHADOW_EDGE)
                if est is not None and unshadowed:
                    # an estimated sun the photo shows no sunlight or shadow edge of: lit by the sky alone
                    ins.without_sun(prep, no_sun_found(failure))
                    return overcast_lighting(prep, {"sun_elevation_deg": None})
                raise ParameterError(failure)
            if failure is not None:
                solve_rec = {"skipped": f"{failure}; the given lighting is used"}
            else:
                sol, T, solve_rec = solved.solve, solved.turbidity, {**solved.record, "materials_source": mat_source}
                solved.record = solve_rec
                if prep.req.outdoor.specular:
                    solve_rec["specular"] = specular_step(prep, matte, labels, E_env, solved)
    with timer.stage("envmap"):
        if given_light:
            env, L_sun = scene.envmap, L_given
            light_source = f"envmap.exr + {L_source}"
        else:
            env, L_sun = hdr_envmap(v, up, sol.sky, T, E_env), sol.sun
            light_source = "solved: Perez sky + sun + surroundings"
    record = {**sun_rec, "shadow_matte_source": matte_source, "lighting_source": light_source,
              "sun_irradiance_used": [float(x) for x in L_sun], "solve": solve_rec,
              "surroundings": env_info, "mode": "given" if given_light and est is None else "estimated"}
    return OutdoorLighting(v, matte, env, L_sun, E_env, T, sol, record, est)


def overcast_lighting(prep, sun_rec) -> OutdoorLighting:
    """No direct sun (``--no-sun``, or none found): the CIE overcast sky
    (:mod:`sunlit.lighting.sky.overcast`) above the horizon, its zenith radiance from the photo's sky
    pixels (else from the ground near the object and an albedo prior), the surroundings below; no sun,
    no shadow matte (all ones) and no solve: the object is lit by the sky and the surroundings and
    its contact shadow is the sky's occlusion."""
    from sunlit.geometry.pixels import median_near
    from sunlit.lighting.sky.overcast import overcast_envmap, overcast_irradiance, zenith_from_ground, zenith_from_sky
    scene, plane, up = prep.scene, prep.plane, prep.plane.normal
    with prep.timer.stage("surroundings"):
        E_env, env_info = surroundings_envmap(scene.camera, scene.depth, scene.image, plane.point, up)
    sky = scene_sky(scene, up)
    L_z, source = (zenith_from_sky(sky[0], sky[1], up), "the photo's sky pixels") if sky is not None else (None, None)
    if L_z is None:
        near = median_near(scene.image, ins.receiver(prep), prep.pixel, n=400)
        ground = near if near is not None else scene.image[prep.pixel[1], prep.pixel[0]]
        L_z, source = zenith_from_ground(ground), "the ground near the object (albedo prior)"
    env = overcast_envmap(up, L_z, E_env)
    record = {**sun_rec, "no_direct_sun": prep.no_direct_sun, "shadow_matte_source": "none (no direct sun)",
              "lighting_source": "CIE overcast sky + surroundings", "sun_irradiance_used": [0.0, 0.0, 0.0],
              "overcast_sky": {"zenith_radiance": [float(x) for x in L_z], "source": source,
                               "ground_irradiance": [float(x) for x in overcast_irradiance(L_z)]},
              "solve": {"skipped": "no direct sun"}, "surroundings": env_info, "mode": "estimated"}
    matte = np.ones((scene.height, scene.width), np.float32)
    return OutdoorLighting(prep.sun_dir, matte, env, np.zeros(3), E_env, DEFAULT_TURBIDITY, None, record, None)


def light_scene(prep, light: OutdoorLighting):
    """Fill the scene's plane albedo and direct sun shading from the estimate
    (in place; the same on every call): an estimated albedo is replaced by
    the photo over Eq. 11's shading, and ``shading_sun = s_sun L_sun (n.l) / pi``."""
    scene, v = prep.scene, light.sun_dir
    if light.solve is not None and (scene.albedo is None or albedo_estimated(prep)):
        S = model_shading(scene.normal, light.matte, v, light.sun_irradiance, light.solve.sky, light.turbidity,
                          light.surroundings, prep.plane.normal)
        scene.albedo = np.clip(scene.image / np.maximum(S, 1e-4), 0, 1).astype(np.float32)
        scene.albedo[S.max(axis=2) <= 1e-4] = 0.5
    ny = scene.normal.reshape(-1, 3) @ v
    S_sun = (light.matte.reshape(-1) * np.maximum(ny, 0.0))[:, None] * light.sun_irradiance / np.pi
    scene.shading_sun = S_sun.reshape(scene.image.shape[:2] + (3,)).astype(np.float32)


def render_and_composite(prep, light: OutdoorLighting, render):
    """Step 8 for the object as placed in ``prep``: one sunlight-map render
    (shadow catcher) or the two texture renders (Eqs. 17-19); returns
    (image, visible, record)."""
    req, scene, plane, timer, v = prep.req, prep.scene, prep.plane, prep.timer, light.sun_dir
    sunlight = req.outdoor.shadows == "sunlight_map"
    with timer.stage("sunlight_map"):
        light_scene(prep, light)
        albedo, albedo_source = albedo_for_plane(scene.image, scene.albedo, scene.shading)
        S_env_o = shading_from_envmap(light.envmap, plane.normal[None])[0]
        slm = build_sunlight_map(scene.camera, plane, v, prep.corners, scene.shading_sun, depth=scene.depth) \
            if sunlight else None
        # outdoors "room" (the default) is the plane part only: the visible-scene mesh measured worse
        # there (docs/history.md, "Rendering fidelity and speed"); "mesh" asks for it
        kind = "plane" if req.render.near_field == "room" else req.render.near_field
        backdrop, near_rec = rend.near_field(prep, kind)
    sun = Sun(direction=v, irradiance=tuple(float(x) for x in light.sun_irradiance),
              angle_deg=scene.lighting.get("sun_angle_deg", 0.53))
    desc = rend.insertion_scene(prep, light.envmap, albedo, sunlight_map=slm, sun=None if sunlight else sun,
                               shadow_catcher=sunlight,
                               plane_radiance=scene.image if req.outdoor.plane_reflects_photo else None,
                               backdrop=backdrop)
    with timer.stage("render"):
        renders = rend.render_insertion(desc, render, req.render.progress,
                                       form="ratio" if sunlight else "light_groups")
    with timer.stage("composite"):
        if sunlight:
            image, visible = rend.composite(prep, renders)
        else:
            image, visible = composite_texture(scene.image, scene.camera, plane, v, light.matte,
                                               renders.with_object, renders.without_object,
                                               depth=scene.depth, receiver=rend.shadow_receiver(prep))
    prep.rendered = desc
    return image, visible, {"shading_env_o": np.asarray(S_env_o).tolist(), "plane_albedo_source": albedo_source,
                            "shadows": req.outdoor.shadows, **near_rec, **renders.record()}


def insert(req: ins.InsertRequest, render=None) -> dict:
    """Run the outdoor insertion; returns the JSON record (also written, with
    OUT.envmap.exr, the HDR environment, and OUT.matte.png, the shadow matte)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    prep = ins.prepare(req, render_mod.mesh_bounds, extras=EXTRAS, layout="ground")
    light = estimate_lighting(prep)
    image, visible, render_rec = render_and_composite(prep, light, render)
    record = rend.base_record(prep, "outdoor")
    if light.sun_estimate is not None:
        record.update(light.sun_estimate.record())
        # the shadows' estimate may have been overruled by the sky check
        record.update({"sun_direction": prep.sun_dir.tolist(), "sun_direction_source": prep.sun_dir_source})
        if light.sun_estimate.answered_by != "from_sky_alone":       # the estimate is the shadows'
            record["sun_direction_shadows"] = light.sun_estimate.direction.tolist()
    record.update({**light.record, **render_rec})
    out = prep.outputs
    record["extra_outputs"] = {"envmap": out["envmap"].name, "shadow_matte": out["matte"].name}
    return rend.finish(prep, image, visible, record, extras={
        "envmap": lambda p: write_exr(p, light.envmap),          # Fig. 4's HDR environment (no sun disk)
        "matte": lambda p: write_mask_png(p, light.matte),       # M_S^img: 0 shadow, 1 sunlit
        **rend.blend_extras(prep)})


__all__ = ["EXTRAS", "OutdoorLighting", "albedo_estimated", "estimate_lighting", "insert", "light_scene",
           "material_step", "matte_step", "render_and_composite", "solve_step", "specular_step",
           "sun_step"]
