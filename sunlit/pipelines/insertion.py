"""The steps every insertion method shares, in the order a method calls them:

1. ``prepare``            the inputs (photo and scene folder, at most
                          ``--max-size``), the photo-only completion of what
                          they lack (``complete_scene``: the camera, the
                          geometry, the plane normal, the intrinsic layers),
                          the proxy plane at the clicked pixel and the placed
                          object, and the output files checked before any work;
2. ``estimate_sun_step``  the sun direction from the shadows when it is not
                          given (projective-shading §3.1.2);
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
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sunlit.adapters import require_torch
from sunlit.compositing.differential import composite_insertion
from sunlit.errors import InputFileError, ParameterError, SunlitWarning
from sunlit.estimation.photo_only import complete_scene, needs_estimation
from sunlit.geometry.layout import room_box
from sunlit.geometry.placement import Placement, changed_region, object_corners, placement_matrix
from sunlit.geometry.plane import Plane, plane_at, plane_depth_map, plane_receiver_mask, receiver_pixels
from sunlit.io.atomic import atomic_write_json
from sunlit.io.images import check_drawing, write_image, write_mask_png
from sunlit.io.meshes import check_mesh_file
from sunlit.io.outputs import OutputGroup
from sunlit.io.scene_folder import SceneFolder, load_scene_folder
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

    @property
    def scale(self) -> float:
        return self.scene.scale


def _inputs(req: InsertRequest) -> list:
    o = req.outdoor
    return [req.image, req.placement.mesh, o.sun_scribbles, o.shadow_scribbles, o.material_strokes,
            req.estimation.lights]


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
        at = (np.asarray(req.placement.at, np.float64) + 0.5) * scene.scale   # continuous, working image
        pixel = (min(int(at[0]), scene.width - 1), min(int(at[1]), scene.height - 1))
        if needs_envmap:
            scene.require("envmap", why="the environment light at the insertion point")
    estimated = None
    if needs_estimation(scene, req.photo.plane_normal):
        with timer.stage("photo_only"):
            estimated = complete_scene(scene, pixel, req.photo, req.placement.at_label, req.photo.layout or layout)
    with timer.stage("plane"):
        plane = proxy_plane(scene, pixel, at, req.placement.at_label)
        lines = None if req.estimation.sun_lines is None else sun_from_lines(req.estimation.sun_lines, scene)
        sun_dir, source = given_sun_direction(req, scene, lines)
    lamps, lamps_info = [], None
    if req.estimation.lights is not None:
        with timer.stage("lights"):
            lamps, file_sun, lamps_info = lights_from_file(req.estimation.lights, scene, req.image,
                                                           req.estimation.lights_exposure)
            if sun_dir is None and file_sun is not None:
                sun_dir, source = file_sun, "--lights"
    with timer.stage("mesh"):
        bounds = mesh_bounds(req.placement.mesh)
    prep = Prepared(req, timer, outputs, scene, pixel, plane, sun_dir, source, bounds, estimated=estimated,
                    lamps=lamps, lamps_info=lamps_info, sun_lines=lines)
    place_object(prep, plane.point, req.placement.rotate_deg)
    return prep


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


def lights_from_file(path, scene: SceneFolder, photo=None, exposure: float | None = None):
    """``--lights``: the point lights and the sun of a lights file (docs/SPEC.md) in the
    photo's camera space and exposure.

    Positions and directions in the file's ``frame``: ``world`` (a scan) goes through the
    scene camera's ``world_to_camera``; ``panorama`` and ``camera`` are camera space already
    (SPEC envmap axes). Powers are in the file's radiance units (a scan: frame 0's), so they
    are multiplied by the photo's exposure in those units: ``exposure``, else the file's
    exposure of the frame whose file name is the photo's, else 1. ``sg`` lights (distant
    lobes of a panorama) are left out: they are the envmap's own pixels; so is a scan's
    directional light whose disk no frame saw (``sun_disk_seen`` false: the brightest window
    direction, not a measured sun).

    Returns
    -------
    lamps : list of PointLight
    sun_dir : ndarray or None, camera space, towards the sun
    info : dict for the record
    """
    from sunlit.geometry.directions import normalize
    from sunlit.io.files import read_json
    from sunlit.scene import PointLight
    rec = read_json(path, "lights file", flag="--lights")
    if not isinstance(rec, dict) or not isinstance(rec.get("lights"), list):
        raise InputFileError(f"--lights {path}: not a lights file (no 'lights' list); make one with `sunlit lights`")
    frame = rec.get("frame", "camera")
    R, t = np.eye(3), np.zeros(3)
    if frame == "world":
        M = scene.camera.world_to_camera
        if M is None:
            raise ParameterError(f"--lights {path} is in a scan's world frame, but the scene's camera.json has no "
                                 "world_to_camera: add the photo's pose (4x4 world-to-camera) to camera.json")
        R, t = np.asarray(M, float)[:3, :3], np.asarray(M, float)[:3, 3]
    elif frame not in ("camera", "panorama"):
        raise InputFileError(f"--lights {path}: unknown frame {frame!r} (world, camera or panorama)")
    source = "--lights-exposure"
    if exposure is None:
        table = rec.get("exposure") or {}
        name = Path(photo).name if photo is not None else None
        hit = [v for k, v in table.items() if name is not None and Path(k).name == name]
        exposure, source = (float(hit[0]), "the lights file's frame") if hit else (1.0, "default 1")
    lamps, sun = [], None
    for k, lt in enumerate(rec["lights"]):
        kind = lt.get("type") if isinstance(lt, dict) else None
        try:
            if kind == "point":
                p = R @ np.asarray(lt["position"], float) + t
                colour = np.asarray(lt.get("color", (1, 1, 1)), float)
                power = float(lt["intensity"]) * exposure
                if not (np.all(np.isfinite(p)) and np.isfinite(power) and power >= 0 and np.all(colour >= 0)):
                    raise ValueError
                radius = float(lt.get("distance", 1.0)) * np.tan(np.radians(float(lt.get("cone_deg", 1.0))) / 2)
                lamps.append(PointLight(position=p, color=tuple(colour), power_w=power,
                                        radius=float(np.clip(radius, 0.005, 0.5))))
            elif kind == "directional" and sun is None and lt.get("sun_disk_seen", True):
                sun = normalize(R @ np.asarray(lt["direction"], float))
        except (KeyError, TypeError, ValueError):
            raise InputFileError(f"--lights {path}: light {k} ({kind}) lacks a finite position/direction, "
                                 "colour or intensity") from None
    info = {"lights_file": str(path), "lights_frame": frame, "lamps_added": len(lamps),
            "lights_exposure": exposure, "lights_exposure_source": source}
    return lamps, sun, info


def without_lamps(envmap, lamps, point) -> np.ndarray:
    """The envmap seen from ``point`` with each lamp's disc (its radius at its distance, plus
    one pixel) replaced by the median of the ring around it: the lamp is rendered as a light,
    so its pixels must not light the object a second time."""
    from sunlit.lighting.envmap import equirect_directions
    env = np.array(envmap, dtype=np.float32, copy=True)
    H, W = env.shape[:2]
    dirs = equirect_directions(W, H)
    pix = np.pi / H
    for lamp in lamps:
        v = np.asarray(lamp.position, float) - np.asarray(point, float)
        d = float(np.linalg.norm(v))
        if d <= 1e-9:
            continue
        half = np.arctan2(lamp.radius, d) + pix
        cosang = dirs @ (v / d)
        disc = cosang > np.cos(half)
        ring = (cosang > np.cos(2 * half + 2 * pix)) & ~disc
        if disc.any() and ring.any():
            env[disc] = np.median(env[ring], axis=0)
    return env


def sun_from_lines(lines, scene: SceneFolder):
    """The sun from lines (occluder point -> its shadow's point) in the user's photo pixels
    (integers are pixel centres, SPEC) through the scene's depth
    (:func:`~sunlit.lighting.sun_estimation.sun_from_point_pairs`)."""
    from sunlit.lighting.sun_estimation import sun_from_point_pairs
    scene.require("camera", "depth", why="the sun from --sun-lines")
    pairs = [((np.asarray(ln, np.float64) + 0.5) * scene.scale).ravel() for ln in lines]
    return sun_from_point_pairs(scene.camera, scene.depth, pairs)


def given_sun_direction(req: InsertRequest, scene: SceneFolder, lines=None):
    """``--sun-dir``, else the sun of ``--sun-lines`` (``lines``: :func:`sun_from_lines`),
    else lighting.json's ``sun_direction``, with its source; ``(None, None)`` when none
    is given (the method estimates it)."""
    if req.estimation.sun_dir is not None:
        return np.asarray(req.estimation.sun_dir, np.float64), "--sun-dir"
    if lines is not None:
        return lines.direction, "--sun-lines"
    if "sun_direction" in scene.lighting:
        return np.asarray(scene.lighting["sun_direction"], dtype=np.float64), "lighting.json"
    return None, None


# ---------------------------------------------------------------------------
# Estimation shared by the methods
# ---------------------------------------------------------------------------


def receiver(prep: Prepared):
    """The pixels that show the proxy plane (None without depth)."""
    return receiver_pixels(prep.scene.camera, prep.scene.depth, prep.plane)


#: ``--sun-lines`` are checked against the estimate from the shadows: a warning when they are more than
#: this many degrees apart and the estimate's confidence is at least
#: :data:`~sunlit.lighting.sun_estimation.CONFIDENT`. 15 degrees is the
#: 90th percentile of the confident estimates' error on the benchmark (docs/benchmarks.md, issue 16).
SUN_LINES_TOLERANCE_DEG = 15.0


def estimate_sun_step(prep: Prepared, outdoor: bool = False):
    """§3.1.2 when the sun direction is not given: sets ``prep.sun_dir`` and
    returns the :class:`~sunlit.lighting.sun_estimation.SunEstimate` (None
    when the direction was given). One sun per photo: the estimate is made on the
    whole surface the click selects (:func:`~sunlit.lighting.sun_estimation.estimate_photo_sun`),
    so any click on it gives the same sun. Warns when the edges did not refine it and
    when its confidence is below :data:`~sunlit.lighting.sun_estimation.CONFIDENT` (naming the
    remedies). With ``--sun-lines`` the estimate is made only to check the lines
    (``prep.sun_lines_check``). ``outdoor``: without the opening-out-of-view estimator
    (:data:`~sunlit.lighting.sun_estimation.OUTDOOR_ESTIMATORS`)."""
    from sunlit.lighting.sun_estimation import INITIAL_ESTIMATORS, OUTDOOR_ESTIMATORS, estimate_photo_sun
    scene = prep.scene
    if prep.sun_dir is not None:
        if prep.sun_lines is not None and prep.sun_dir_source == "--sun-lines":
            prep.sun_lines_check = check_sun_lines(prep)
        return None
    scene.require("camera", "depth", "normal", "shading",
                  why="estimating the sun direction (or give --sun-dir X,Y,Z)")
    try:
        est = estimate_photo_sun(scene.camera, scene.depth, scene.normal, scene.shading, prep.plane,
                                 envmap=scene.envmap,
                                 estimators=OUTDOOR_ESTIMATORS if outdoor else INITIAL_ESTIMATORS)[0]
    except ParameterError as exc:
        raise ParameterError(f"{exc}; give --sun-dir X,Y,Z") from None
    side = prep.req.estimation.sun_side
    if side is not None:
        est = est.on_side(side)
    prep.sun_dir, prep.sun_dir_source = est.direction, est.initial_source
    if side is None and not est.refined:
        warnings.warn("; ".join(est.notes), SunlitWarning, stacklevel=2)
    message = est.uncertainty() if side is None else None
    if message is not None:
        warnings.warn(message, SunlitWarning, stacklevel=2)
    return est


def check_sun_lines(prep: Prepared) -> dict | None:
    """The ``--sun-lines`` sun against the estimate from the shadows (when the scene has what the
    estimate needs): ``sun_lines_vs_estimate_deg``, ``sun_estimate_direction`` and
    ``sun_estimate_confidence``; warns when they are more than :data:`SUN_LINES_TOLERANCE_DEG` apart and
    the estimate is confident (:data:`~sunlit.lighting.sun_estimation.CONFIDENT`). None when nothing can
    be estimated."""
    from sunlit.lighting.sun_estimation import CONFIDENT, estimate_photo_sun
    scene = prep.scene
    if any(getattr(scene, n) is None for n in ("depth", "normal", "shading")):
        return None
    try:
        est = estimate_photo_sun(scene.camera, scene.depth, scene.normal, scene.shading, prep.plane,
                                 envmap=scene.envmap)[0]
    except ParameterError:
        return None
    ang = float(np.degrees(np.arccos(np.clip(est.direction @ prep.sun_dir, -1, 1))))
    if ang > SUN_LINES_TOLERANCE_DEG and est.confidence >= CONFIDENT:
        warnings.warn(f"the sun of --sun-lines is {ang:.0f} deg from the one the shadows give (confidence "
                      f"{est.confidence:.2f}); check that each line goes from a point on the occluder to the "
                      "point of its shadow", SunlitWarning, stacklevel=2)
    return {"sun_lines_vs_estimate_deg": ang, "sun_estimate_direction": est.direction.tolist(),
            "sun_estimate_confidence": float(est.confidence)}


# ---------------------------------------------------------------------------
# Assembly, rendering, compositing, outputs
# ---------------------------------------------------------------------------


def insertion_scene(prep: Prepared, envmap, albedo, sunlight_map=None, sun=None, shadow_catcher: bool = True,
                    plane_radiance=None, backdrop=None, lights=()) -> Scene:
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
    return Scene(camera=prep.scene.camera,
                 objects=[SceneObject(mesh_path=req.placement.mesh, transform=prep.object_to_camera,
                                      material=req.placement.material)],
                 plane=ProxyPlane(point=plane.point, normal=plane.normal, albedo=albedo,
                                  shadow_catcher=shadow_catcher, radiance=plane_radiance,
                                  radiance_beyond=beyond, radiance_valid=valid),
                 envmap=Envmap(envmap), sunlight_map=sunlight_map, sun=sun, lights=list(lights) + list(prep.lamps),
                 backdrop=backdrop,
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
                      **({"room_box": box.to_json()} if box is not None else {})}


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
    (:func:`~sunlit.geometry.plane.plane_receiver_mask`; None without depth)."""
    scene = prep.scene
    return None if scene.depth is None else plane_receiver_mask(scene.depth, plane_depth_map(scene.camera, prep.plane))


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
        "sun_direction": prep.sun_dir.tolist(),
        "sun_direction_initial": prep.sun_dir.tolist(),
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
        writers[o["json"]] = lambda p: atomic_write_json(p, record)
        OutputGroup(writers, inputs=_inputs(prep.req), input_folders=[prep.req.scene_dir]).write(writers)
    record["timings"] = dict(prep.timer.timings)
    return record
