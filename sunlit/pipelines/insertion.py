"""The steps every insertion method shares, in the order a method calls them:

1. ``prepare``            the inputs (photo and scene folder, at most
                          ``--max-size``), the photo-only completion of what
                          they lack (``complete_scene``: the camera, the
                          geometry, the plane normal, the intrinsic layers),
                          the proxy plane at the clicked pixel and the placed
                          object, the sun a given envmap shows taken out of it
                          (``probe_sun_step``), and the output files checked
                          before any work;
2. ``estimate_sun_step``  the sun direction from the shadows when it is not
                          given (projective-shading §3.1.2), and
   ``shadow_length_step`` its elevation and azimuth refined by where the
                          shadows of occluders in view end (issue 32 item 3);
3. ``insertion_scene``    the one place an insertion :class:`~sunlit.scene.Scene`
                          is assembled: object, proxy plane, envmap, sunlight
                          map or sun, backdrop, settings;
4. ``render_insertion``   the scene rendered with the object (and, for the
                          additive and light-group forms, without it);
5. ``composite``          Eq. 19 (shadow-catcher ratio) or Debevec's additive form;
6. ``finish``             ``OUT``, ``OUT.mask.png``, ``OUT.json`` (and extras)
                          written as a group: all or none.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sunlit.adapters import require_torch
from sunlit.compositing.differential import composite_insertion
from sunlit.errors import InputFileError, NoDirectSun, ParameterError
from sunlit.estimation.lights import lights_from_file, without_lamps
from sunlit.estimation.photo_only import complete_scene, needs_estimation
from sunlit.estimation.probe_sun import PROBE_SOURCE, probe_sun_step
from sunlit.estimation.sun import check_sun_lines, given_sun_direction, no_sun_found, scene_sun, sun_from_lines
from sunlit.geometry.layout import room_box
from sunlit.geometry.placement import Placement, changed_region, object_corners, placement_matrix
from sunlit.geometry.plane import Plane, plane_at, plane_depth_map, plane_receiver_mask, receiver_pixels, z_up_frame
from sunlit.io.atomic import atomic_write_json
from sunlit.io.images import check_drawing, write_image, write_mask_png
from sunlit.io.meshes import check_mesh_file
from sunlit.io.outputs import OutputGroup
from sunlit.io.run_record import run_record
from sunlit.io.scene_folder import SceneFolder, load_scene_folder
from sunlit.lighting.sun.shadow_length import refine_estimate
from sunlit.options import InsertRequest
from sunlit.scene import Backdrop, Envmap, PhotoComposite, ProxyPlane, RenderSettings, Scene, SceneObject
from sunlit.validate import check_pixel

OUTPUT_EXTENSIONS = (".png", ".jpg", ".jpeg", ".exr")


class Timer:
    """Seconds per named stage, for the JSON record."""

    def __init__(self):
        self.timings: dict = {}

    @contextmanager
    def stage(self, name):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - t0


def output_paths(path: Path, extras=()) -> dict:
    """``OUT``, ``OUT.mask.png``, ``OUT.json`` and ``OUT.<extra>`` by name."""
    stem = Path(path).with_suffix("")
    return {"image": Path(path), "mask": Path(f"{stem}.mask.png"), "json": Path(f"{stem}.json"),
            **{k: Path(f"{stem}.{name}") for k, name in extras}}


@dataclass
class Prepared:
    """Everything an insertion method needs before choosing its lights."""

    req: InsertRequest
    timer: Timer
    outputs: dict                  # name -> path (output_paths), checked
    scene: SceneFolder
    pixel: tuple                   # (col, row) of the working image holding the clicked point
    plane: Plane                   # through the 3D point seen at the exact clicked coordinate
    sun_dir: np.ndarray | None
    sun_dir_source: str | None
    bounds: tuple                  # the mesh's (bbox_min, bbox_max, n_vertices), file frame
    object_to_camera: np.ndarray = None
    corners: np.ndarray = None
    estimated: dict | None = None  # what complete_scene estimated
    lamps: list = field(default_factory=list)   # PointLights from --lights (camera space, photo's exposure)
    lamps_info: dict | None = None
    refined: tuple | None = None   # (lit mask, k) of the shadow refinement applied to the ratio
    rendered: Scene | None = None  # the insertion scene as rendered (for --blend)
    sun_lines: object = None       # SunFromPairs of --sun-lines (projective), found once in prepare
    sun_lines_check: dict | None = None   # the lines' sun against the estimate from the shadows
    probe_sun: object = None       # ProbeSun: the sun a given envmap showed, taken out of it
    no_direct_sun: str | None = None    # why the object has no direct sun (--no-sun; none found); None: it has
    receivers: np.ndarray | None = None  # H x W weights: the depth map's receivers of the shadow off the plane

    @property
    def scale(self) -> float:
        return self.scene.scale


def _inputs(req: InsertRequest) -> list:
    """Every file and folder the insertion reads (its path options)."""
    return [p for _, p in req.paths(output=False)]


def prepare(req: InsertRequest, mesh_bounds, extras=(), layout: str = "box",
            needs_envmap: bool = False) -> Prepared:
    """Steps 1: check the outputs, load the inputs, complete the scene from
    the photo where it lacks maps, build the proxy plane at ``--at`` and
    place the object. ``extras``: further ``(name, suffix)`` outputs of the
    method; ``layout``: the photo-only geometry ("box" or "ground") when
    ``--layout`` is not given; ``needs_envmap``: the method cannot estimate
    the envmap (the baselines)."""
    timer = Timer()
    if req.output.suffix.lower() not in OUTPUT_EXTENSIONS:
        raise ParameterError(f"-o {req.output}: output must end in {', '.join(OUTPUT_EXTENSIONS)}")
    outputs = output_paths(req.output, extras)
    if req.blend is not None:
        outputs["blend"] = req.blend
    OutputGroup(outputs.values(), inputs=_inputs(req), input_folders=[req.scene_dir])
    check_mesh_file(req.placement.mesh)
    for flag, model in (("--depth-model", req.photo.depth_model), ("--intrinsics-model", req.photo.intrinsics_model)):
        if model is not None:           # asked for: checked even if the scene needs no estimate
            require_torch(flag, model)
    with timer.stage("load"):
        if req.scene_dir is not None and not Path(req.scene_dir).is_dir():
            raise InputFileError(f"--scene {req.scene_dir}: not a folder")
        scene = load_scene_folder(req.scene_dir, image=req.image, max_size=req.max_size)
        check_pixel(req.placement.at_name, req.placement.at, *scene.original_size)
        o = req.outdoor
        for flag, drawing in (("--sun-scribbles", o.sun_scribbles), ("--shadow-scribbles", o.shadow_scribbles),
                              ("--material-strokes", o.material_strokes)):
            if drawing is not None:
                check_drawing(drawing, flag, scene.original_size)
        at = scene.to_working(req.placement.at)   # continuous, working image
        pixel = (min(int(at[0]), scene.width - 1), min(int(at[1]), scene.height - 1))
        if needs_envmap:
            scene.require("envmap", why="the environment light at the insertion point")
    estimated = None
    if needs_estimation(scene, req.photo.plane_normal, req.photo.camera):
        with timer.stage("photo_only"):
            estimated = complete_scene(scene, pixel, req.photo, req.placement.at_label, req.photo.layout or layout)
    with timer.stage("plane"):
        plane = proxy_plane(scene, pixel, at, req.placement.at_label)
        lines = None if req.estimation.sun_lines is None else sun_from_lines(req.estimation.sun_lines, scene)
        sun_dir, source = given_sun_direction(req.estimation, scene, lines)
    lamps, lamps_info = [], None
    if req.estimation.lights is not None:
        with timer.stage("lights"):
            lamps, file_sun, lamps_info = lights_from_file(req.estimation.lights, scene, req.image,
                                                           req.estimation.lights_exposure)
            if sun_dir is None and file_sun is not None:
                sun_dir, source = file_sun, "--lights"
    with timer.stage("envmap_sun"):   # the given envmap's sun taken out: counted once, by the sun's light
        probe = probe_sun_step(scene, sun_dir)
        if sun_dir is None and probe is not None and probe.direction is not None:
            sun_dir, source = probe.direction, PROBE_SOURCE
    with timer.stage("mesh"):
        bounds = mesh_bounds(req.placement.mesh)
    prep = Prepared(req, timer, outputs, scene, pixel, plane, sun_dir, source, bounds, estimated=estimated,
                    lamps=lamps, lamps_info=lamps_info, sun_lines=lines, probe_sun=probe)
    if req.estimation.no_sun:
        without_sun(prep, "--no-sun: the photo has no direct sun")
    place_object(prep, plane.point, req.placement.rotate_deg)
    return prep


def without_sun(prep: Prepared, why: str) -> None:
    """No direct sun (``why``): lit by the environment alone; the sun a nominal direction (the plane's
    normal) without light; the record's ``sun_direction`` null, ``no_direct_sun`` why."""
    prep.sun_dir, prep.sun_dir_source, prep.no_direct_sun = prep.plane.normal.copy(), "none", why


def place_object(prep: Prepared, point, rotate_deg: float) -> None:
    """The object standing at ``point`` on the plane, turned ``rotate_deg``
    (SPEC "Object insertion"); sets ``object_to_camera`` and ``corners``."""
    lo, hi, _ = prep.bounds
    p = prep.req.placement
    prep.object_to_camera = placement_matrix(lo, hi, Placement(point=point, normal=prep.plane.normal,
                                                               height=p.height, up_axis=p.up_axis,
                                                               rotate_deg=rotate_deg))
    prep.corners = object_corners(lo, hi, prep.object_to_camera)


def proxy_plane(scene: SceneFolder, pixel, at, label: str = "--at") -> Plane:
    """The plane at the working pixel holding the clicked point (its depth
    and normal), through the 3D point seen at the exact continuous
    coordinate ``at`` of the working image (SPEC); ``label`` names the click
    in the photo's pixels, for messages ("--at 412,388")."""
    scene.require("camera", "depth", "normal", why=f"the proxy plane at {label}")
    col, row = pixel
    where = {n: (scene.path / f"{n}.exr" if n in scene.given else f"the estimated {n}") for n in ("depth", "normal")}
    if not (np.isfinite(scene.depth[row, col]) and scene.depth[row, col] > 0):
        raise ParameterError(f"{label} has no depth in {where['depth']}; "
                             "pick a pixel on a visible surface")
    n = scene.normal[row, col]
    if not (np.all(np.isfinite(n)) and np.linalg.norm(n) > 0):
        raise ParameterError(f"{label} has no normal in {where['normal']}; "
                             "pick a pixel on a visible surface or give --plane-normal X,Y,Z")
    return plane_at(scene.camera, scene.depth, scene.normal, at)[0]


# ---------------------------------------------------------------------------
# Estimation shared by the methods
# ---------------------------------------------------------------------------


def receiver(prep: Prepared):
    """The pixels that show the proxy plane (None without depth)."""
    return receiver_pixels(prep.scene.camera, prep.scene.depth, prep.plane)


def estimate_sun_step(prep: Prepared, outdoor: bool = False):
    """§3.1.2 when the sun direction is not given: sets ``prep.sun_dir`` and returns the
    :class:`~sunlit.lighting.sun.estimate.SunEstimate` (None when the direction was given), made on the
    whole surface the click selects, so any click on it gives the same sun
    (:func:`sunlit.estimation.sun.scene_sun`: the indoor list of estimators, or ``outdoor`` the outdoor
    one, with the sky alone last unless ``--no-sky-sun``). With ``--sun-lines`` the estimate is made only
    to check the lines (``prep.sun_lines_check``)."""
    if prep.sun_dir is not None:
        if prep.sun_lines is not None and prep.sun_dir_source == "--sun-lines":
            prep.sun_lines_check = check_sun_lines(prep.scene, prep.plane, prep.sun_dir)
        return None
    try:
        est = scene_sun(prep.scene, prep.plane, outdoor=outdoor, sky_sun=prep.req.outdoor.sky_sun,
                        sun_side=prep.req.estimation.sun_side, estimated=prep.estimated)
    except NoDirectSun as exc:     # an overcast or shadow-free photo: lit by the environment, not refused
        without_sun(prep, no_sun_found(exc))
        return None
    prep.sun_dir, prep.sun_dir_source = est.direction, est.initial_source
    return est


def shadow_length_step(prep: Prepared, est):
    """The estimated sun's elevation and azimuth refined by where the shadows of occluders in view end
    on the receiving plane (:func:`sunlit.lighting.sun.shadow_length.refine_estimate`; issue 32 item 3):
    sets ``prep.sun_dir`` and returns the estimate; None (a given sun, or none found) stays None."""
    if est is None:
        return None
    est = refine_estimate(est)
    prep.sun_dir = est.direction
    return est


# ---------------------------------------------------------------------------
# Assembly, rendering, compositing, outputs
# ---------------------------------------------------------------------------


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
        OutputGroup(writers, inputs=_inputs(prep.req), input_folders=[prep.req.scene_dir]).write(writers)
    record["timings"] = dict(prep.timer.timings)
    return record
