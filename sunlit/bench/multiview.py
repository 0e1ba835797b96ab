"""Multi-view benchmark cases (the multi-view paper's capture, §4.1):
a sunlit courtyard - ground, a back wall and a side wall, steps, a pillar and
a pergola beam on two posts casting shadows, all Lambertian with stone-like
noise textures (features for structure from motion) - photographed from
``views`` positions in an arc at one sun position, with the true layers of
every view.

A case folder::

    case_000/
      photos/view_00.png ...   8-bit sRGB photos: what the method is given
      probe.exr                the environment at the scene's centre (Perez sky above the
                               horizon, the distant ground below), SPEC equirect in the
                               camera space of view_00 (the light probe of §4.1)
      truth/view_00/ ...       a SPEC scene folder per view (image.exr, camera.json, depth,
                               normal, albedo = reflectance, shading, shading_sun, shading_env,
                               envmap, lighting.json) plus sky.exr and indirect.exr
      cameras.json             per view: K, width, height, world_to_camera (the true cameras)
      case.json

The layers, in SPEC shading units (irradiance / pi), with ``I = R (S_sun +
S_sky + S_ind)`` exact for the Lambertian surfaces: ``S_sun`` the Diffuse
Direct pass of the sun alone, no bounces (as ``shading_sun``); ``S_sky`` the
Diffuse Direct pass of the sky alone - the probe above the horizon, nothing
below it - no bounces; ``S_ind = S - S_sun - S_sky``: every bounce and the
distant ground (the paper's "distant indirect" part of the environment map).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from sunlit.bench.cases import write_complete
from sunlit.bench.synthetic import Box, SyntheticScene, render_scene_folder, room_scene
from sunlit.io.atomic import atomic_write_json
from sunlit.io.images import write_exr, write_image
from sunlit.io.scene_folder import write_scene_folder
from sunlit.scene import NoiseTexture, RenderSettings

STONES = (((0.55, 0.48, 0.38), (0.36, 0.30, 0.24)), ((0.50, 0.50, 0.48), (0.30, 0.31, 0.30)),
          ((0.58, 0.42, 0.32), (0.38, 0.25, 0.18)), ((0.45, 0.47, 0.52), (0.26, 0.28, 0.33)))


def _stone(rng):
    a, b = STONES[rng.integers(len(STONES))]
    k = rng.uniform(0.85, 1.1)
    return NoiseTexture(tuple(np.array(a) * k), tuple(np.array(b) * k), scale_size=float(rng.uniform(0.08, 0.2)))


def random_courtyard(rng, width=400, height=300, samples=32, views: int = 12):
    """One courtyard and its ``views`` camera placements (position, yaw, pitch): an arc of 50-80 degrees
    round the scene's centre, 6-8 m away, at eye level, each looking at the centre."""
    tex = [_stone(rng) for _ in range(7)]
    boxes = [
        Box((0.0, 3.2, 1.4), (8.0, 0.4, 2.8), texture=tex[0]),                      # back wall
        Box((-3.8, 0.6, 1.1), (0.4, 5.0, 2.2), texture=tex[1]),                     # side wall
        Box((1.6, 2.4, 0.15), (2.4, 1.2, 0.3), texture=tex[2]),                     # steps
        Box((1.6, 2.7, 0.45), (2.4, 0.6, 0.3), texture=tex[2]),
        Box((-1.4, 1.2, 1.0), (0.5, 0.5, 2.0), texture=tex[3]),                     # pillar
        Box((0.4, -0.2, 1.1), (0.15, 0.15, 2.2), texture=tex[4]),                   # pergola posts
        Box((2.4, -0.2, 1.1), (0.15, 0.15, 2.2), texture=tex[4]),
        Box((1.4, -0.2, 2.25), (2.6, 0.3, 0.15), texture=tex[4]),                   # and beam
    ]
    e, a = np.radians(rng.uniform(35, 60)), np.radians(rng.uniform(200, 320))
    sun = (np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e))
    g = _stone(rng)
    spec = SyntheticScene(
        width=width, height=height, fov_deg=float(rng.uniform(55, 65)),
        floor_texture="noise", floor_albedo=g.color1, floor_albedo2=g.color2, floor_checker_size=g.scale_size,
        boxes=boxes, sun_dir_room=sun, sun_irradiance=float(rng.uniform(1.6, 2.2)),
        sun_color=(1.0, float(rng.uniform(0.92, 0.97)), float(rng.uniform(0.82, 0.9))),
        sky_model="perez", sky_turbidity=float(rng.uniform(2.0, 4.0)),
        sky_zenith=tuple(np.array([0.55, 0.72, 1.0]) * rng.uniform(0.1, 0.16)),
        ground_color=(0.15, 0.14, 0.12), insert_point=(0.6, 0.9, 0.0), envmap_height=0.8,
        samples=samples, seed=int(rng.integers(1 << 30)))
    centre = np.array([0.2, 1.0, 0.7])
    span, radius = np.radians(rng.uniform(50, 80)), rng.uniform(6.0, 8.0)
    start = np.radians(270.0) - span / 2 + np.radians(rng.uniform(-10, 10))
    placements = []
    for k in range(views):
        phi = start + span * k / max(views - 1, 1)
        C = centre + radius * np.array([np.cos(phi), np.sin(phi), 0.0])
        C[2] = rng.uniform(1.5, 1.8)
        d = centre - C
        yaw = float(np.degrees(np.arctan2(-d[0], d[1])))
        pitch = float(np.degrees(np.arctan2(d[2], np.hypot(d[0], d[1]))))
        placements.append((tuple(C), yaw, pitch))
    return spec, placements


def view_spec(spec: SyntheticScene, placement) -> SyntheticScene:
    """The scene seen from one placement (position, yaw, pitch)."""
    pos, yaw, pitch = placement
    return dataclasses.replace(spec, camera_position=pos, camera_yaw_deg=yaw, camera_pitch_deg=pitch)


def sky_direct(spec: SyntheticScene, samples: int) -> np.ndarray:
    """``S_sky``: the Diffuse Direct pass of the sky alone (the Perez sky above the horizon, nothing
    below, no sun), no bounces."""
    from sunlit.lighting.envmap.equirect import equirect_directions
    from sunlit.render import render_scene
    env = spec.perez_sky_envmap()
    env[equirect_directions(env.shape[1], env.shape[0]) @ spec.up_cam() <= 0] = 0.0
    sky_only = dataclasses.replace(spec, sky_model="image", sky_image=env)
    scene = room_scene(sky_only, lamps=False, settings=RenderSettings(
        samples=samples, seed=spec.seed, denoise=False, max_bounces=0, transparent_film=False,
        passes=("diffuse_direct",)))
    scene = dataclasses.replace(scene, sun=None)
    return render_scene(scene).extra["Diffuse Direct"][..., :3]


def sun_direct(spec: SyntheticScene, samples: int) -> np.ndarray:
    """The Diffuse Direct pass of the sun alone, no bounces (as ``shading_sun``)."""
    from sunlit.render import render_scene
    scene = room_scene(spec, sky=False, lamps=False, settings=RenderSettings(
        samples=samples, seed=spec.seed, denoise=False, max_bounces=0, transparent_film=False,
        passes=("diffuse_direct",)))
    return render_scene(scene).extra["Diffuse Direct"][..., :3]


def foliage_courtyard(rng, width, height, samples, views):
    """``--profile foliage``: a courtyard of :func:`random_courtyard` (its draws unchanged) with the casters
    the proxy lacks (:func:`sunlit.bench.casters.add_casters`), the sun turned to within 20 degrees of
    the arc's middle (behind the cameras, the building between it and the courtyard). Returns (spec,
    placements, the courtyard alone: what a proxy can hold, extra)."""
    from sunlit.bench.casters import add_casters
    spec, placements = random_courtyard(rng, width, height, samples, views)
    centre = np.array([0.2, 1.0, 0.7])
    mid = np.asarray(placements[len(placements) // 2][0]) - centre
    radius = float(np.hypot(mid[0], mid[1]))
    s = spec.sun_direction_room()
    e, a = np.arcsin(s[2]), np.arctan2(mid[1], mid[0]) + np.radians(rng.uniform(-20, 20))
    spec = dataclasses.replace(spec, sun_dir_room=(np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)))
    full, extra = add_casters(spec, rng, centre, radius)
    proxy = dataclasses.replace(full, boxes=extra["proxy_boxes"], cards=[])
    return full, placements, proxy, extra


def make_multiview_case(case_dir: Path, index: int, seed: int, res: int, samples: int, views: int = 12,
                        progress=None, profile: str = "dev", run: dict | None = None) -> dict:
    """Render one multi-view case into ``case_dir`` (complete or not at all: :func:`write_complete`);
    ``profile`` "foliage": :func:`foliage_courtyard`; ``run``: the record of the run making it, kept in its
    case.json. Returns its checks."""
    return write_complete(case_dir, lambda tmp: _write_multiview_case(tmp, index, seed, res, samples, views,
                                                                      progress, profile, run))


def _room_points(sf, vs) -> np.ndarray:
    """The room-frame point of every pixel (H x W x 3) from the true depth (0 where the sky is)."""
    M = vs.world_to_camera()
    X = sf.camera.unproject(sf.camera.pixel_grid().reshape(-1, 2), sf.depth.reshape(-1))
    return ((X - M[:3, 3]) @ M[:3, :3]).reshape(*sf.depth.shape, 3)


def _write_multiview_case(tmp: Path, index: int, seed: int, res: int, samples: int, views: int,
                          progress, profile: str = "dev", run: dict | None = None) -> dict:
    rng = np.random.default_rng([seed, index, 13])
    width, height = res, res * 3 // 4
    proxy = extra = None
    if profile == "foliage":
        spec, placements, proxy, extra = foliage_courtyard(rng, width, height, samples, views)
    else:
        spec, placements = random_courtyard(rng, width, height, samples, views)
    (tmp / "photos").mkdir(parents=True)
    cams, worst, seen_building, building_shadow = [], 0.0, 0, 0
    for k, placement in enumerate(placements):
        vs = view_spec(spec, placement)
        sf = render_scene_folder(vs)
        if proxy is not None:
            from sunlit.bench.casters import sun_blocked
            S_proxy = np.where(sf.depth[..., None] > 0, sun_direct(view_spec(proxy, placement), max(64, samples)),
                               0.0).astype(np.float32)
            b = extra["building"]
            P = _room_points(sf, vs)[sf.depth > 0]
            local = np.abs(b.to_local(P)) <= np.asarray(b.size) / 2 + 0.02
            seen_building += int(np.all(local, axis=1).sum())
            ground = np.abs(P[:, 2]) < 1e-3
            building_shadow += int(sun_blocked(P[ground], spec.sun_direction_room(), [b]).sum())
        S_sky = np.where(sf.depth[..., None] > 0, sky_direct(vs, max(64, samples)), 0.0).astype(np.float32)
        S_ind = (sf.shading - sf.shading_sun - S_sky).astype(np.float32)
        worst = max(worst, float(-S_ind.min()))
        name = f"view_{k:02d}"
        write_scene_folder(tmp / "truth" / name, sf, image_format="exr")
        write_exr(tmp / "truth" / name / "sky.exr", S_sky)
        write_exr(tmp / "truth" / name / "indirect.exr", S_ind)
        if proxy is not None:
            write_exr(tmp / "truth" / name / "shading_sun_proxy.exr", S_proxy)
        write_image(tmp / "photos" / f"{name}.png", np.clip(sf.image, 0, 1))
        if k == 0:
            write_exr(tmp / "probe.exr", sf.envmap)
        cams.append({"name": f"{name}.png", "K": sf.camera.K.tolist(), "width": width, "height": height,
                     "world_to_camera": vs.world_to_camera().tolist()})
        if progress is not None:
            progress(1)
    atomic_write_json(tmp / "cameras.json", {"frame": "world: +Z up, metres", "views": cams})
    # S_ind = S - S_sun - S_sky is a difference of noisy passes: slightly negative where they disagree
    checks = {"indirect_min": -worst, "indirect_ok": worst < 0.1}
    casters = None
    if extra is not None:
        checks.update(building_pixels_seen=seen_building, building_shadow_ground_pixels=building_shadow)
        b = extra["building"]
        casters = {"ground": extra["ground"], "trees": [{"trunk_base": list(t.center[:2]), "cards": len(c)}
                                                        for t, c in extra["trees"]],
                   "poles_and_wires": len(extra["wires"]), "building": {"center": list(b.center), "size": list(b.size),
                                                                       "yaw_deg": b.yaw_deg},
                   "in_the_proxy": "the back and side walls, steps, pillar and pergola "
                                   "(truth/VIEW/shading_sun_proxy.exr: the sun with those alone)"}
    atomic_write_json(tmp / "case.json", {
        "index": index, "seed": seed, "kind": "multiview", "size": [width, height], "samples": samples,
        "views": len(placements), "profile": profile, **({"casters": casters} if casters else {}),
        "sun_direction_world": list(spec.sun_direction_room()),
        "sun_irradiance_rgb": spec.sun_irradiance_rgb().tolist(),
        "sky": {"model": "perez", "turbidity": spec.sky_turbidity, "zenith_radiance": list(spec.sky_zenith)},
        "probe": {"file": "probe.exr", "frame": "camera space of view_00",
                  "position_world": list(np.asarray(spec.insert_point) + [0, 0, spec.envmap_height])},
        "checks": checks, **({"run": run} if run is not None else {})})
    return checks


__all__ = ["foliage_courtyard", "make_multiview_case", "random_courtyard", "sky_direct", "sun_direct", "view_spec"]
