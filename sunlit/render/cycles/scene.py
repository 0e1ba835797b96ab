"""A :class:`sunlit.scene.Scene` as a Cycles scene (:func:`build_scene`),
path-traced once into the passes compositing needs (:func:`render_scene`)."""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from sunlit.errors import ParameterError
from sunlit.render.cycles.camera import setup_camera, setup_equirect_camera, square_pixel_camera
from sunlit.render.cycles.frame import add_camera_space, move_to_world
from sunlit.render.cycles.lights import add_lamp, add_sun, add_sunlight_map
from sunlit.render.cycles.near_field import add_backdrop, add_room_box
from sunlit.render.cycles.objects import add_catcher, add_object
from sunlit.render.cycles.passes import render_passes, uncrop
from sunlit.render.cycles.plane import add_plane
from sunlit.render.cycles.session import render_folder, reset_scene
from sunlit.render.cycles.settings import configure_render, select_device
from sunlit.render.cycles.world import set_world_envmap, set_world_sky
from sunlit.render.result import RenderResult


def build_scene(sc, scene, tmpdir: Path, light_groups: bool = False, world_from_camera=None):
    """Translate a :class:`sunlit.scene.Scene` into the (fresh) Cycles scene
    ``sc``: camera, settings and passes, scenery, objects, proxy plane,
    backdrop, lamps and portals, sunlight map, sun and the world; in camera
    space, or moved by ``world_from_camera`` (4 x 4) into that world (see
    :mod:`.frame`). Returns whether the camera was stretched to square pixels
    (see :func:`square_pixel_camera`)."""
    from sunlit.scene.description import PanoramaCamera
    stretched = False
    if world_from_camera is not None:
        add_camera_space(sc, world_from_camera)
    if isinstance(scene.camera, PanoramaCamera):
        setup_equirect_camera(sc, scene.camera.position, scene.camera.width, scene.camera.height)
    else:
        render_camera, stretched = square_pixel_camera(scene.camera)
        setup_camera(sc, render_camera)
    configure_render(sc, scene.settings, film_transparent=scene.settings.transparent_film)
    sc["sunlit_device"] = select_device(sc, scene.settings.device)
    vl = sc.view_layers[0]
    vl.use_pass_position = True
    vl.use_pass_object_index = True
    vl.cycles.use_pass_shadow_catcher = True
    for p in scene.settings.passes:
        setattr(vl, f"use_pass_{p}", True)
    for i, obj in enumerate(scene.scenery):
        add_object(sc, obj, i, name="scenery", pass_index=0)
    for i, obj in enumerate(scene.objects):
        add_object(sc, obj, i, pass_index=obj.pass_index)
    for i, catcher in enumerate(scene.catchers):
        add_catcher(sc, catcher, i)
    if scene.plane is not None:
        add_plane(sc, scene.plane, scene.camera, tmpdir)
    if scene.backdrop is not None:
        add_backdrop(sc, scene.backdrop, tmpdir)
    for i, light in enumerate(scene.lights):
        add_lamp(sc, light, i)
    if scene.sunlight_map is not None:
        add_sunlight_map(sc, scene.sunlight_map, tmpdir)
    if scene.sun is not None:
        add_sun(sc, scene.sun)
    if scene.sky is not None:
        set_world_sky(sc, scene.sky)
    else:
        set_world_envmap(sc, scene.envmap, tmpdir)
    if scene.backdrop is not None and scene.backdrop.room is not None:
        add_room_box(sc, scene.backdrop.room, scene.backdrop.origin, scene.envmap, tmpdir,
                     scale=scene.backdrop.room_scale)
    if light_groups:
        vl.lightgroups.add(name="sun")
        vl.lightgroups.add(name="env")
        sc.world.lightgroup = "env"
        for obj in sc.objects:
            if obj.type == "LIGHT":
                obj.lightgroup = "sun" if obj.name in ("sun", "sunlight_map") else "env"
    if world_from_camera is not None:
        sc.view_layers[0].update()      # matrix_world of what was placed by rotation_euler / parent
        move_to_world(sc)
    return stretched


def _position_in_camera_space(position: np.ndarray, world_from_camera) -> np.ndarray:
    """A world Position pass in camera space, ``R^T (P - t)``; where no surface
    was hit (Position 0) it stays 0, as in a camera-space render."""
    M = np.asarray(world_from_camera, np.float64)
    P = position[..., :3].astype(np.float64)
    cam = (P - M[:3, 3]) @ M[:3, :3]
    cam[np.all(P == 0.0, axis=-1)] = 0.0
    out = position.copy()
    out[..., :3] = cam
    return out


def render_scene(scene, tmpdir: str | os.PathLike | None = None, progress: bool = False,
                 light_groups: bool = False) -> RenderResult:
    """Build ``scene`` in Cycles and path-trace it exactly once.

    Returns the passes for compositing: premultiplied object RGBA (with a
    transparent film and a shadow-catcher plane, the object alone), the
    shadow-catcher ratio, object alpha and the object's z-depth (Position
    pass; the Blender world is camera space), and in ``extra`` the passes
    ``scene.settings.passes`` asks for, by their names in
    :data:`sunlit.scene.PASS_NAMES` ("Diffuse Color", ...).
    ``light_groups`` also returns the radiance due to the sun (SUN lamp and
    sunlight map: "Combined_sun") and to everything else ("Combined_env"),
    and the "Position" pass.
    """
    from sunlit.scene.description import PASS_NAMES
    timings = {}
    t0 = time.perf_counter()
    with render_folder(tmpdir) as td:
        sc = reset_scene()
        stretched = build_scene(sc, scene, td, light_groups=light_groups, world_from_camera=scene.world_from_camera)
        timings["build"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        passes = render_passes(sc, td, progress=progress)
        if scene.world_from_camera is not None:
            passes["Position"] = _position_in_camera_space(passes["Position"], scene.world_from_camera)
        timings["path_trace"] = time.perf_counter() - t1
        device = sc.get("sunlit_device", "cpu")
    if scene.settings.region is not None:
        if stretched:
            raise ParameterError("region rendering needs square pixels (fx = fy)")
        passes = uncrop(passes, scene.settings.region, scene.camera.width, scene.camera.height)
    if stretched:   # back to the photo's rows (see square_pixel_camera)
        import cv2
        size = (scene.camera.width, scene.camera.height)
        passes = {k: (cv2.resize(v, size, interpolation=cv2.INTER_NEAREST if k in ("Object Index", "Position")
                                 else cv2.INTER_AREA).reshape(size[1], size[0], -1))
                  for k, v in passes.items()}
    combined = passes["Combined"]
    H, W = combined.shape[:2]
    catcher = passes.get("Shadow Catcher")
    catcher = np.ones((H, W, 3), np.float32) if catcher is None else catcher[..., :3]
    index_mask = passes["Object Index"][..., 0] >= 0.5      # any virtual object (pass_index >= 1)
    catcher_plane = (scene.settings.transparent_film and not scene.scenery
                     and (scene.plane is None or scene.plane.shadow_catcher))
    # With a shadow-catcher plane the film is transparent but for the object, so
    # alpha is its antialiased coverage; an opaque plane, scenery or an opaque
    # film leave only the index pass.
    alpha = combined[..., 3] if catcher_plane else index_mask.astype(np.float32)
    z = passes["Position"][..., 2]
    obj_z = np.where(index_mask | (catcher_plane & (alpha > 0)), z, np.inf).astype(np.float32)
    extra = {PASS_NAMES[p]: passes[PASS_NAMES[p]][..., :3] for p in scene.settings.passes}
    if light_groups:
        extra.update({k: passes[k][..., :3] for k in ("Combined_sun", "Combined_env") if k in passes})
        extra["Position"] = passes["Position"][..., :3]
    return RenderResult(combined=combined, shadow_catcher=np.nan_to_num(catcher, nan=1.0),
                        alpha=alpha, object_depth_z=obj_z, extra=extra, timings=timings, device=device)
