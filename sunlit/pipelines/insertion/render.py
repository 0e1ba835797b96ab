"""The steps every insertion method shares after choosing its lights, in the order a method calls
them (steps 1-2, the inputs, the plane, the object and the sun, are this package's ``__init__``):

3. ``insertion_scene``    the one place an insertion :class:`~sunlit.scene.Scene`
                          is assembled: object, proxy plane, envmap, sunlight
                          map or sun, backdrop, settings (with ``near_field``
                          and ``room_of``, what reflections see);
4. ``render_insertion``   the scene rendered with the object (and, for the
                          additive and light-group forms, without it);
5. ``composite``          Eq. 19 (shadow-catcher ratio) or Debevec's additive form;
6. ``finish``             ``OUT``, ``OUT.mask.png``, ``OUT.json`` (and extras)
                          written as a group: all or none.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sunlit.compositing.differential import composite_insertion
from sunlit.estimation.lights import without_lamps
from sunlit.geometry.layout import room_box
from sunlit.geometry.placement import changed_region
from sunlit.geometry.plane import plane_depth_map, plane_receiver_mask, receiver_pixels, z_up_frame
from sunlit.io.atomic import atomic_write_json
from sunlit.io.images import write_image, write_mask_png
from sunlit.io.outputs import OutputGroup
from sunlit.io.run_record import run_record
from sunlit.pipelines.insertion import Prepared, input_paths
from sunlit.scene import Backdrop, Envmap, PhotoComposite, ProxyPlane, RenderSettings, Scene, SceneObject


def insertion_scene(prep: Prepared, envmap, albedo, sunlight_map=None, sun=None, shadow_catcher: bool = True,
                    plane_radiance=None, backdrop=None, lights=(), catchers=()) -> Scene:
    """The insertion :class:`~sunlit.scene.Scene`: the placed object, the
    proxy plane (albedo seen from the camera; a shadow catcher for the ratio
    form), the environment, the sunlight map or sun, and the settings.

    ``plane_radiance`` is what reflections and refractions see on the plane
    everywhere; without it and with a near field (``--near-field`` other
    than none) and a sunlight map, they see the photo on the plane beyond
    the patch the sunlight map lights (:class:`~sunlit.scene.ProxyPlane`)."""
    req, plane = prep.req, prep.plane
    r = req.render
    # lamps from --lights cast shadows the region (built for the sun's) does not bound: full frame
    region = None if r.full_frame or prep.lamps else insertion_region(prep)
    beyond = valid = None
    if plane_radiance is None and r.near_field != "none" and sunlight_map is not None:
        plane_radiance, beyond = prep.scene.image, sunlight_map
        if prep.scene.depth is not None:
            valid = receiver_pixels(prep.scene.camera, prep.scene.depth, plane)
    if prep.lamps:
        envmap = without_lamps(envmap, prep.lamps, plane.point)
    # with --blend the render is built in the .blend's Z-up world, so that the .blend re-renders it
    # sample for sample (a turned world samples its lights differently: the same image, other noise)
    world = z_up_frame(plane) if req.blend is not None else None
    return Scene(camera=prep.scene.camera, world_from_camera=world,
                 objects=[SceneObject(mesh_path=req.placement.mesh, transform=prep.object_to_camera,
                                      material=req.placement.material)],
                 plane=ProxyPlane(point=plane.point, normal=plane.normal, albedo=albedo,
                                  shadow_catcher=shadow_catcher, radiance=plane_radiance,
                                  radiance_beyond=beyond, radiance_valid=valid),
                 envmap=Envmap(envmap), sunlight_map=sunlight_map, sun=sun, lights=list(lights) + list(prep.lamps),
                 backdrop=backdrop, catchers=list(catchers),
                 settings=RenderSettings(samples=r.samples, seed=r.seed, denoise=r.denoise, threads=r.threads,
                                         region=region, adaptive_threshold=r.adaptive_threshold, device=r.device,
                                         denoise_quality=r.denoise_quality))


def insertion_region(prep: Prepared):
    """The pixels the insertion can change (:func:`changed_region`: the
    object, its shadow, padding), None for the whole frame. Outside it the
    composite is the photo, as a full-frame render gives within noise
    (docs/benchmarks.md measures both)."""
    return changed_region(prep.scene.camera, prep.plane, prep.corners, prep.sun_dir)


def room_of(prep: Prepared):
    """The room as a box fitted to the depth and normals
    (:func:`sunlit.geometry.layout.room_box`, up = the plane's normal), or
    None without them."""
    scene, plane = prep.scene, prep.plane
    if scene.depth is None or scene.normal is None:
        return None
    return room_box(scene.camera, scene.depth, scene.normal, plane.normal, plane.point)


def near_field(prep: Prepared, kind: str, box=None):
    """What reflections and refractions see near the object (``kind`` as
    ``--near-field``): None for "none" or without a depth map; else the
    visible scene meshed from the depth map and textured with the photo
    (:class:`sunlit.scene.Backdrop`), and for "room" with a ``box``
    (:func:`room_of`; an indoor method) inside it, the walls showing the
    envmap as seen from the insertion point. Returns (backdrop or None,
    record)."""
    scene, plane = prep.scene, prep.plane
    if kind in ("none", "plane") or scene.depth is None:
        return None, {"near_field": kind if kind == "none" else "plane"}
    box = box if kind == "room" else None
    backdrop = Backdrop.from_depth(scene.camera, scene.depth, scene.image, plane, room=box, origin=plane.point)
    return backdrop, {"near_field": "room" if box is not None else "mesh",
                      **({"room_box": backdrop.room.to_json()} if backdrop.room is not None else {})}


@dataclass
class Renders:
    with_object: object
    without_object: object = None
    count: int = 1
    timings: dict = field(default_factory=dict)
    device: str = "cpu"
    region: tuple | None = None

    def record(self) -> dict:
        return {"path_traced_renders": self.count, "render_timings": self.timings, "render_device": self.device,
                "render_region": None if self.region is None else list(self.region)}


def render_insertion(desc: Scene, render, progress: bool = False, form: str = "ratio") -> Renders:
    """The insertion rendered: "ratio" once with the shadow-catcher plane;
    "additive" and "light_groups" (the sun's and the environment's light
    apart, Eqs. 17-18) with and without the object, the plane opaque."""
    region = desc.settings.region
    if form == "ratio":
        a = render(desc, progress=progress)
        return Renders(a, None, a.path_traced_renders, a.timings, getattr(a, "device", "cpu"), region)
    desc.plane.shadow_catcher = False
    kw = {"light_groups": True} if form == "light_groups" else {}
    a = render(desc, progress=progress, **kw)
    desc.objects = []
    b = render(desc, progress=progress, **kw)
    return Renders(a, b, 2, {"with_object": a.timings, "without_object": b.timings}, getattr(a, "device", "cpu"),
                   region)


def shadow_receiver(prep: Prepared):
    """Where virtual shadows may fall: the plane's pixels and unknown depth
    (:func:`~sunlit.geometry.plane.plane_receiver_mask`; None without depth), and the depth map's
    receivers the render had (``prep.receivers``)."""
    scene = prep.scene
    if scene.depth is None:
        return None
    mask = plane_receiver_mask(scene.depth, plane_depth_map(scene.camera, prep.plane))
    return mask if prep.receivers is None else np.where(prep.receivers > 0, prep.receivers, mask)


def composite(prep: Prepared, renders: Renders):
    """Eq. 19 with the shadow-catcher ratio (or the additive form with two
    renders); real surfaces in front hide the object, virtual shadows only
    fall on pixels of the plane. Returns (image, visible mask)."""
    return composite_insertion(prep.scene.image, renders.with_object, renders.without_object,
                               depth=prep.scene.depth, receiver=shadow_receiver(prep))


def base_record(prep: Prepared, method: str) -> dict:
    req = prep.req
    return {
        "method": method,
        "sun_direction": None if prep.no_direct_sun else prep.sun_dir.tolist(),
        "sun_direction_initial": None if prep.no_direct_sun else prep.sun_dir.tolist(),
        **({"no_direct_sun": prep.no_direct_sun} if prep.no_direct_sun else {}),
        "sun_refined": False,
        "sun_direction_source": prep.sun_dir_source,
        "plane_normal": prep.plane.normal.tolist(),
        "plane_point": prep.plane.point.tolist(),
        "pixel": [float(v) if not float(v).is_integer() else int(v) for v in req.placement.at],
        "working_size": [prep.scene.width, prep.scene.height],
        "height": req.placement.height,
        "object_to_camera": prep.object_to_camera.tolist(),
        "samples": req.render.samples,
        "seed": req.render.seed,
        "camera_K": prep.scene.camera.K.tolist(),
        **({"photo_only": prep.estimated} if prep.estimated else {}),
        **(prep.lamps_info or {}),
        **({"sun_lines": [np.ravel(ln).tolist() for ln in req.estimation.sun_lines], **prep.sun_lines.record()}
           if prep.sun_lines is not None else {}),
        **(prep.sun_lines_check or {}),
        **({"blend": str(req.blend)} if req.blend is not None else {}),
        **({"envmap_sun": prep.probe_sun.record} if prep.probe_sun is not None else {}),
    }


def blend_extras(prep: Prepared) -> dict:
    """``--blend``: the writer of the insertion scene as rendered (``prep.rendered``) as a .blend
    whose compositor gives the composite (:class:`~sunlit.scene.PhotoComposite`), for
    :func:`finish`; {} without ``--blend``."""
    if prep.req.blend is None:
        return {}
    from sunlit import render as render_mod
    desc = prep.rendered
    lit, k = prep.refined if prep.refined is not None else (None, (1.0, 1.0, 1.0))
    desc.composite = PhotoComposite(photo=prep.scene.image[..., :3], depth=prep.scene.depth,
                                    receiver=shadow_receiver(prep), lit=lit, k=tuple(np.ravel(k)))
    return {"blend": lambda path: render_mod.save_blend(desc, path)}


def finish(prep: Prepared, image, visible, record: dict, extras: dict | None = None) -> dict:
    """Write OUT, OUT.mask.png, OUT.json and the method's ``extras``
    ({name: writer(path)}) as one group; returns the record with timings."""
    o = prep.outputs
    writers = {o["image"]: lambda p: write_image(p, image), o["mask"]: lambda p: write_mask_png(p, visible)}
    writers.update({o[k]: w for k, w in (extras or {}).items()})
    with prep.timer.stage("write"):
        record["timings"] = dict(prep.timer.timings)
        record["run"] = run_record(prep.req)
        writers[o["json"]] = lambda p: atomic_write_json(p, record)
        OutputGroup(writers, inputs=input_paths(prep.req), input_folders=[prep.req.scene_dir]).write(writers)
    record["timings"] = dict(prep.timer.timings)
    return record
