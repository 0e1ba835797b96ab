"""Steps every insertion method shares: reading the inputs, resizing them,
the proxy plane and object placement, compositing the render, and writing
the SPEC outputs (OUT, OUT.mask.png, OUT.json) without half-written files."""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sunlit.compositing.differential import (composite_additive, composite_shadow_catcher,
                                             plane_receiver_mask, visible_object_mask)
from sunlit.errors import InputFileError, ParameterError
from sunlit.geometry.placement import Placement, placement_matrix
from sunlit.geometry.plane import Plane, plane_from_depth_normal, ray_plane_intersection
from sunlit.io.atomic import atomic_write_json
from sunlit.io.images import write_image, write_mask_png
from sunlit.io.scene_folder import SceneFolder, load_scene_folder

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


@dataclass
class InsertRequest:
    """What the user asked for (``sunlit insert`` flags)."""

    image: Path | None
    mesh: Path
    at: tuple                     # (col, row) in the original photo's pixels
    height: float
    output: Path
    scene_dir: Path | None = None
    up_axis: str = "y"
    rotate_deg: float = 0.0
    material: object = None       # sunlit.scene.Material or None (file's own)
    samples: int = 64
    max_size: int | None = None
    seed: int = 0
    denoise: bool = True
    sun_dir: tuple | None = None  # overrides the scene's sun direction
    progress: bool = False        # a samples bar on stderr while path tracing
    composite: str = "ratio"      # "ratio" (shadow catcher, Eq. 19) or "additive" (Debevec)
    threads: int = 0              # render threads, 0 = every core
    near_geometry: bool = False   # the visible scene as a mesh for reflections/refraction
    shadow_refine: str = "auto"    # "global" (§3.3 step 1), "none", or "auto": global when the envmap is estimated
    calibrate_envmap: bool = True  # scale a given envmap to the photo's environment shading at the object
    diffusion_model: Path | None = None  # local diffusers inpainting model (§3.3 step 2)
    camera_height: float = 1.6     # photo-only: the floor this far below the camera (scene units)
    fov_deg: float | None = None   # photo-only: horizontal field of view instead of vanishing points
    K: tuple | None = None         # photo-only: fx, fy, cx, cy
    plane_normal: tuple | None = None  # overrides the normal at the --at pixel
    decomposition: str = "sun_matte"   # photo-only intrinsic layers: "sun_matte" or "retinex"
    depth_model: Path | None = None    # optional local TorchScript depth(/normal) model
    intrinsics_model: Path | None = None  # optional local TorchScript albedo/shading model
    layout: str | None = None      # photo-only geometry: "box" (room) or "ground"; None = the method's default
    wall_lines: tuple | None = None  # layout "ground": lines on the ground where vertical planes stand
    # outdoor method (outdoor paper)
    sun_lines: tuple | None = None         # ((x1, y1, x2, y2), (x3, y3, x4, y4)): object base->top, base->shadow tip
    sun_scribbles: Path | None = None      # image marking sunlit pixels
    shadow_scribbles: Path | None = None   # image marking shadowed pixels
    material_strokes: Path | None = None   # image: one colour per material
    shadows: str = "sunlight_map"          # real shadows on the object: "sunlight_map" or "texture" (Eq. 17)
    min_inv_rho: float | None = None       # bound 1/rho >= this (None: 1 with sky pixels, else 5)
    sky_sun: bool = True                   # automatic sun: check the shadows' estimate against the sky
    plane_reflects_photo: bool = False     # outdoor: glossy/glass objects reflect the photo's ground
    specular: bool = False                 # alternate Eqs. 15-16 after the diffuse solve
    specular_exponent: float | None = None  # the constant alpha (None: sunlit.lighting.specular.DEFAULT_ALPHA)
    extra: dict = field(default_factory=dict)


def check_output_path(path) -> Path:
    path = Path(path)
    if path.suffix.lower() not in OUTPUT_EXTENSIONS:
        raise ParameterError(f"-o {path}: output must end in {', '.join(OUTPUT_EXTENSIONS)}")
    if not path.parent.exists():
        raise ParameterError(f"-o {path}: folder {path.parent} does not exist")
    return path


def output_paths(path: Path) -> dict:
    stem = path.with_suffix("")
    return {"image": path, "mask": Path(f"{stem}.mask.png"), "json": Path(f"{stem}.json")}


def load_inputs(req: InsertRequest) -> SceneFolder:
    """The photo and scene folder, checked against each other (SPEC)."""
    if req.scene_dir is None and req.image is None:
        raise ParameterError("give the photo (IMAGE) or --scene DIR")
    if req.scene_dir is not None and not Path(req.scene_dir).is_dir():
        raise InputFileError(f"--scene {req.scene_dir}: not a folder")
    return load_scene_folder(req.scene_dir, image=req.image)


def _resize(a, w, h, interp):
    if a is None:
        return None
    out = cv2.resize(a, (w, h), interpolation=interp)
    if a.ndim == 3 and out.ndim == 2:
        out = out[..., None]
    return out


def resize_scene(scene: SceneFolder, max_size: int | None) -> tuple[SceneFolder, float]:
    """Downscale every per-pixel map so the long side is at most ``max_size``.

    Depth and normals use nearest-neighbour (no blending across edges); the
    rest area averaging. Returns the scene and the scale factor applied.
    """
    if not max_size or max(scene.width, scene.height) <= max_size:
        return scene, 1.0
    f = max_size / max(scene.width, scene.height)
    w, h = int(round(scene.width * f)), int(round(scene.height * f))
    area, near = cv2.INTER_AREA, cv2.INTER_NEAREST
    scene.image = _resize(scene.image, w, h, area)
    for name in ("albedo", "shading", "shading_sun", "shading_env"):
        setattr(scene, name, _resize(getattr(scene, name), w, h, area))
    scene.depth = _resize(scene.depth, w, h, near)
    scene.normal = _resize(scene.normal, w, h, near)
    if scene.camera is not None:
        scene.camera = scene.camera.scaled(w / scene.camera.width)
    return scene, f


def insertion_pixel(req: InsertRequest, scene: SceneFolder, scale: float) -> tuple[int, int]:
    """The --at pixel, checked, in the (possibly resized) working image."""
    col, row = req.at
    W0, H0 = round(scene.width / scale), round(scene.height / scale)
    if not (0 <= col < W0 and 0 <= row < H0):
        raise ParameterError(f"--at {col},{row} is outside the {W0}x{H0} image")
    c = min(int((col + 0.5) * scale), scene.width - 1)
    r = min(int((row + 0.5) * scale), scene.height - 1)
    return c, r


def proxy_plane(scene: SceneFolder, col: int, row: int) -> Plane:
    scene.require("camera", "depth", "normal", why="the proxy plane at the --at pixel")
    d = scene.depth[row, col]
    if not (np.isfinite(d) and d > 0):
        raise ParameterError(
            f"--at pixel has no depth in {scene.path / 'depth.exr' if scene.path else 'depth'}; "
            "pick a pixel on a visible surface")
    return plane_from_depth_normal(scene.camera, scene.depth, scene.normal, col, row)


def object_corners(bbox_min, bbox_max, M) -> np.ndarray:
    """The 8 bounding-box corners of the placed mesh, world space."""
    lo, hi = np.asarray(bbox_min), np.asarray(bbox_max)
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return c @ M[:3, :3].T + M[:3, 3]


def plane_depth_map(camera, plane: Plane) -> np.ndarray:
    """z-depth of the proxy plane along every pixel ray (inf where missed)."""
    rays = camera.pixel_rays()
    t, pts = ray_plane_intersection(np.zeros(3), rays, plane)
    z = pts[..., 2]
    return np.where(np.isfinite(t), z, np.inf).astype(np.float32)


def composite(scene: SceneFolder, result, plane: Plane, empty=None):
    """Eq. 19 with the shadow-catcher ratio; real surfaces in front of the
    object hide it, and virtual shadows only fall on pixels of the plane.
    With ``empty`` (the scene rendered without the object, opaque plane) the
    additive differential form is used instead."""
    visible = visible_object_mask(result.alpha, result.object_depth_z, scene.depth)
    receiver = None
    if scene.depth is not None:
        receiver = plane_receiver_mask(scene.depth, plane_depth_map(scene.camera, plane))
    if empty is not None:
        w = 1.0 if receiver is None else receiver[..., None]
        rgb_with, rgb_without = result.combined[..., :3], empty.combined[..., :3]
        out = composite_additive(scene.image, rgb_with, visible,
                                 w * rgb_with + (1 - w) * rgb_without, rgb_without)
        return out, visible
    out = composite_shadow_catcher(scene.image, result.combined, result.shadow_catcher,
                                   visible=visible, receiver=receiver)
    return out, visible


@dataclass
class Prepared:
    """Everything an insertion method needs before choosing its lights."""

    req: InsertRequest
    timer: Timer
    out_path: Path
    scene: SceneFolder
    pixel: tuple                   # (col, row) in the working image
    plane: Plane
    sun_dir: np.ndarray
    sun_dir_source: str
    object_to_camera: np.ndarray
    corners: np.ndarray
    estimated: dict | None = None  # what the photo-only steps estimated (sunlit.pipelines.photo)
    scale: float = 1.0             # working image / photo (--max-size)


def sun_direction(req: InsertRequest, scene: SceneFolder, required: bool = True):
    """The sun direction (camera space, towards the sun) and where it came from;
    ``(None, None)`` when neither is given and ``required`` is False (the
    method estimates it)."""
    if req.sun_dir is not None:
        v = np.asarray(req.sun_dir, dtype=np.float64)
        if not (np.all(np.isfinite(v)) and np.linalg.norm(v) > 0):
            raise ParameterError(f"--sun-dir {req.sun_dir} is not a direction")
        return v / np.linalg.norm(v), "--sun-dir"
    if "sun_direction" in scene.lighting:
        return np.asarray(scene.lighting["sun_direction"], dtype=np.float64), "lighting.json"
    if not required:
        return None, None
    scene.require("lighting", why="the sun direction (lighting.json 'sun_direction'), or give --sun-dir")
    raise InputFileError(f"{scene.path}/lighting.json has no 'sun_direction'; add it or give --sun-dir")


def prepare(req: InsertRequest, mesh_bounds, estimates_lighting: bool = False) -> Prepared:
    """Load and check the inputs, build the proxy plane and place the object.
    With ``estimates_lighting`` the envmap and sun direction may be missing
    (``sun_dir`` is then None: the method estimates them)."""
    timer = Timer()
    out_path = check_output_path(req.output)
    with timer.stage("load"):
        scene = load_inputs(req)
        scene, scale = resize_scene(scene, req.max_size)
        col, row = insertion_pixel(req, scene, scale)
        if not estimates_lighting:
            scene.require("envmap", why="the environment light at the insertion point")
    from sunlit.pipelines.photo import complete_scene, needs_estimation
    estimated = None
    if needs_estimation(scene, req.plane_normal):
        with timer.stage("photo_only"):
            K = None
            if req.K is not None:
                fx, fy, cx, cy = (float(x) for x in req.K)
                K = np.array([[fx * scale, 0, cx * scale], [0, fy * scale, cy * scale], [0, 0, 1.0]])
            estimated = complete_scene(scene, (col, row), camera_height=req.camera_height,
                                       fov_deg=req.fov_deg, K=K, plane_normal=req.plane_normal,
                                       decomposition=req.decomposition, depth_model=req.depth_model,
                                       intrinsics_model=req.intrinsics_model,
                                       layout=req.layout or "box",
                                       wall_lines=None if req.wall_lines is None else
                                       [np.asarray(ln, np.float64) * scale for ln in req.wall_lines])
    with timer.stage("plane"):
        plane = proxy_plane(scene, col, row)
        v, v_source = sun_direction(req, scene, required=not estimates_lighting)
    with timer.stage("mesh"):
        lo, hi, _ = mesh_bounds(req.mesh)
        M = placement_matrix(lo, hi, Placement(point=plane.point, normal=plane.normal,
                                               height=req.height, up_axis=req.up_axis,
                                               rotate_deg=req.rotate_deg))
    return Prepared(req, timer, out_path, scene, (col, row), plane, v, v_source, M,
                    object_corners(lo, hi, M), estimated, scale)


def backdrop_from_depth(scene: SceneFolder, plane: Plane, max_width: int = 256):
    """The visible scene off the proxy plane as a :class:`Backdrop` mesh
    (depth map unprojected, at most ``max_width`` vertices across), textured
    with the photo; None without a depth map."""
    from sunlit.scene import Backdrop
    if scene.depth is None or scene.camera is None:
        return None
    f = min(1.0, max_width / scene.width)
    w, h = max(2, int(round(scene.width * f))), max(2, int(round(scene.height * f)))
    depth = cv2.resize(scene.depth, (w, h), interpolation=cv2.INTER_NEAREST)
    cam = scene.camera.scaled(w / scene.width)
    on_plane = plane_receiver_mask(depth, plane_depth_map(cam, plane)) > 0
    known = np.isfinite(depth) & (depth > 0)
    return Backdrop(points=cam.points_from_depth(np.where(known, depth, 1.0)),
                    radiance=scene.image, valid=known & ~on_plane)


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
        "pixel": [int(req.at[0]), int(req.at[1])],
        "working_size": [prep.scene.width, prep.scene.height],
        "height": req.height,
        "object_to_camera": prep.object_to_camera.tolist(),
        "samples": req.samples,
        "seed": req.seed,
        "camera_K": prep.scene.camera.K.tolist(),
        **({"photo_only": prep.estimated} if prep.estimated else {}),
    }


def finish(prep: Prepared, image, visible, record: dict) -> dict:
    """Write OUT, OUT.mask.png, OUT.json; returns the record with timings."""
    with prep.timer.stage("write"):
        record["timings"] = dict(prep.timer.timings)
        write_outputs(prep.out_path, image, visible, record)
    record["timings"] = dict(prep.timer.timings)
    return record


def write_outputs(path: Path, image, mask, record: dict) -> dict:
    """OUT, OUT.mask.png and OUT.json, each written atomically (temp + rename)."""
    paths = output_paths(path)
    write_image(paths["image"], image)
    write_mask_png(paths["mask"], mask)
    atomic_write_json(paths["json"], record)
    return paths
