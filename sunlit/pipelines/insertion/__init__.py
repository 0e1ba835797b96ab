"""The steps package every insertion method shares (the one module the pipelines import besides their
own role folders); here the steps before its lights, in the order a method calls them (steps 3-6, the
scene assembled, rendered, composited and written, are :mod:`sunlit.pipelines.insertion.render`):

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
                          shadows of occluders in view end (issue 32 item 3).
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sunlit.adapters import require_torch
from sunlit.errors import InputFileError, NoDirectSun, ParameterError
from sunlit.estimation.lights import lights_from_file
from sunlit.estimation.photo_only import complete_scene, needs_estimation
from sunlit.estimation.probe_sun import PROBE_SOURCE, probe_sun_step
from sunlit.estimation.sun import check_sun_lines, given_sun_direction, no_sun_found, scene_sun, sun_from_lines
from sunlit.geometry.placement import Placement, object_corners, placement_matrix
from sunlit.geometry.plane import Plane, plane_at, receiver_pixels
from sunlit.io.images import check_drawing
from sunlit.io.meshes import check_mesh_file
from sunlit.io.outputs import OutputGroup
from sunlit.io.scene_folder import SceneFolder, load_scene_folder
from sunlit.lighting.sun.shadow_length import refine_estimate
from sunlit.options import InsertRequest
from sunlit.scene import Scene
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


def input_paths(req: InsertRequest) -> list:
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
    OutputGroup(outputs.values(), inputs=input_paths(req), input_folders=[req.scene_dir])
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
