"""``sunlit animate``: an object moving through an outdoor photo (outdoor
paper §4, Fig. 9), lit and shadowed consistently in every frame.

1. ``read_path``        the keyframes (JSON): pixels where the object stands
                        at given frames, optionally ``rotate`` (degrees about
                        the up axis) and ``lift`` (scene units above the
                        ground: a bouncing ball); interpolated linearly *on the
                        ground plane* (3D), not in the image.
2. ``estimate_once``    the outdoor method's estimation at the first keyframe
                        (sun, shadow matte, sky, surroundings), written as a
                        SPEC scene folder (photo, camera, depth, normals, plane
                        albedo, ``shading_sun = s_sun L_sun n.l / pi``, HDR
                        envmap, lighting.json) - so every frame is lit by the
                        same estimate, and is a ``given``-mode insertion of it.
3. ``render_frames``    frames in parallel worker processes (each renders with
                        its share of the cores), a progress bar.
4. ``write_video``      MP4 (H.264 through ``imageio-ffmpeg``) or a PNG
                        sequence; written next to the target and renamed when
                        complete, so no half-written output is left.
"""
from __future__ import annotations

import json
import os
import sys
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError, MissingDependencyError, ParameterError

# ``import bpy`` appends Blender's script folders (holding a pure-Python
# ``bpy`` package) to sys.path; a spawned worker inherits the parent's
# sys.path and would then import that one and fail on ``_bpy``. Workers start
# from the path as it was before Blender was loaded.
_SYS_PATH = list(sys.path)


def _worker_init(path):
    sys.path[:] = path


@dataclass
class Frame:
    index: int
    point: np.ndarray      # camera space, on the ground (+ lift along its normal)
    rotate_deg: float


def read_path(path) -> dict:
    """``{"fps": 24, "keyframes": [{"frame": 0, "at": [col, row], "rotate": 0, "lift": 0}, ...]}``
    (or the keyframe list alone); checked, keyframes sorted by frame."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputFileError(f"--path {path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise InputFileError(f"--path {path}: not readable JSON ({exc})") from None
    if isinstance(data, list):
        data = {"keyframes": data}
    keys = data.get("keyframes") if isinstance(data, dict) else None
    if not isinstance(keys, list) or len(keys) < 2:
        raise InputFileError(f"--path {path}: needs 'keyframes', a list of at least two "
                             '{"frame": N, "at": [col, row]} entries')
    out = []
    for i, k in enumerate(keys):
        try:
            f = int(k["frame"])
            at = [float(x) for x in k["at"]]
            rot = float(k.get("rotate", 0.0))
            lift = float(k.get("lift", 0.0))
        except (KeyError, TypeError, ValueError):
            raise InputFileError(f"--path {path}: keyframe {i} must have an integer 'frame' and "
                                 "'at': [col, row] (optional 'rotate', 'lift' numbers)") from None
        if len(at) != 2 or f < 0 or not np.all(np.isfinite(at + [rot, lift])):
            raise InputFileError(f"--path {path}: keyframe {i} has a bad frame or position")
        out.append({"frame": f, "at": at, "rotate": rot, "lift": lift})
    out.sort(key=lambda k: k["frame"])
    if len({k["frame"] for k in out}) != len(out):
        raise InputFileError(f"--path {path}: two keyframes share a frame number")
    fps = float(data.get("fps", 24))
    if not 1 <= fps <= 120:
        raise InputFileError(f"--path {path}: fps must be between 1 and 120, got {fps}")
    return {"fps": fps, "keyframes": out}


def ground_point(camera, plane, at):
    """The plane point seen at pixel ``at`` (col, row)."""
    from sunlit.geometry.plane import ray_plane_intersection
    ray = camera.rays(np.array([[at[0] + 0.5, at[1] + 0.5]]))
    t, p = ray_plane_intersection(np.zeros(3), ray, plane)
    if not (np.isfinite(t[0]) and t[0] > 0):
        raise ParameterError(f"keyframe at {at[0]:.0f},{at[1]:.0f} does not see the ground plane "
                             "(above its horizon)")
    return p[0]


def interpolate(camera, plane, keys, scale: float = 1.0) -> list:
    """One :class:`Frame` per frame number from the first keyframe to the
    last: ground points, rotation and lift interpolated linearly."""
    pts = [ground_point(camera, plane, np.asarray(k["at"]) * scale) for k in keys]
    frames = []
    for a, b, pa, pb in zip(keys[:-1], keys[1:], pts[:-1], pts[1:]):
        last = b is keys[-1]
        for f in range(a["frame"], b["frame"] + (1 if last else 0)):
            w = (f - a["frame"]) / (b["frame"] - a["frame"])
            lift = (1 - w) * a["lift"] + w * b["lift"]
            p = (1 - w) * pa + w * pb + lift * plane.normal
            frames.append(Frame(f - keys[0]["frame"], p, (1 - w) * a["rotate"] + w * b["rotate"]))
    return frames


def estimate_once(req, folder: Path):
    """The outdoor estimation at the first keyframe, written as a scene folder;
    returns (prep, lighting)."""
    from sunlit.io.scene_folder import SceneFolder, write_scene_folder
    from sunlit.pipelines import insertion as ins
    from sunlit.pipelines import outdoor
    from sunlit.pipelines.projective import plane_albedo
    from sunlit.render import mesh_bounds
    outdoor.check_request(req)
    prep = ins.prepare(req, mesh_bounds, estimates_lighting=True)
    light = outdoor.estimate_lighting(prep)
    outdoor.light_scene(prep, light)
    scene = prep.scene
    albedo, _ = plane_albedo(scene)
    albedo = np.broadcast_to(np.asarray(albedo, np.float32), scene.image.shape).copy()
    lighting = {"sun_direction": light.sun_dir.tolist(), "sun_irradiance": [float(x) for x in light.sun_irradiance],
                "sun_angle_deg": float(scene.lighting.get("sun_angle_deg", 0.53))}
    sf = SceneFolder(path=None, image=scene.image, camera=scene.camera, depth=scene.depth, normal=scene.normal,
                     albedo=albedo, shading_sun=scene.shading_sun, envmap=light.envmap, lighting=lighting)
    write_scene_folder(folder, sf, image_format="exr")
    return prep, light


def render_frame(args):
    """Worker: one frame as a given-mode outdoor insertion of the estimate."""
    req, folder, frame, key0_at, out_png = args
    from sunlit import render as render_mod
    from sunlit.geometry.placement import Placement, placement_matrix
    from sunlit.pipelines import insertion as ins
    from sunlit.pipelines import outdoor
    req = replace(req, image=None, scene_dir=Path(folder), at=tuple(key0_at), output=Path(out_png),
                  max_size=None, sun_dir=None, sun_lines=None, sun_scribbles=None, shadow_scribbles=None,
                  material_strokes=None, rotate_deg=frame.rotate_deg, progress=False)
    bounds = render_mod.mesh_bounds(req.mesh)                 # read the mesh once per frame
    prep = ins.prepare(req, lambda _mesh: bounds, estimates_lighting=True)
    lo, hi, _ = bounds
    prep.object_to_camera = placement_matrix(lo, hi, Placement(point=frame.point, normal=prep.plane.normal,
                                                               height=req.height, up_axis=req.up_axis,
                                                               rotate_deg=frame.rotate_deg))
    prep.corners = ins.object_corners(lo, hi, prep.object_to_camera)
    light = outdoor.estimate_lighting(prep, solve=False)
    image, visible, _ = outdoor.render_and_composite(prep, light, render_mod.render_scene)
    from sunlit.io.images import write_image
    write_image(out_png, image)
    return frame.index


def require_video_writer(output: Path):
    if output.suffix.lower() != ".mp4":
        return None
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MissingDependencyError("-o *.mp4 needs imageio-ffmpeg: pip install imageio-ffmpeg, or give "
                                     "-o FOLDER/ for a PNG sequence") from None
    return imageio_ffmpeg


def output_kind(output: Path) -> str:
    output = Path(output)
    if output.suffix.lower() == ".mp4":
        if not output.parent.exists():
            raise ParameterError(f"-o {output}: folder {output.parent} does not exist")
        return "mp4"
    if output.suffix:
        raise ParameterError(f"-o {output}: give OUT.mp4 or a folder for PNG frames")
    if output.exists() and (not output.is_dir() or any(output.iterdir())):
        raise ParameterError(f"-o {output}: exists and is not an empty folder")
    if not output.parent.exists():
        raise ParameterError(f"-o {output}: folder {output.parent} does not exist")
    return "frames"


def write_video(frames_dir: Path, n: int, output: Path, fps: float):
    """Encode frame_%05d.png into ``output`` (MP4) atomically."""
    import cv2
    writer_mod = require_video_writer(output)
    first = cv2.imread(str(frames_dir / "frame_00000.png"))
    h, w = first.shape[:2]
    tmp = output.with_name(output.name + ".partial.mp4")
    writer = writer_mod.write_frames(str(tmp), (w + w % 2, h + h % 2), fps=fps, codec="libx264",
                                     pix_fmt_out="yuv420p", quality=8, macro_block_size=1)
    writer.send(None)
    for i in range(n):
        img = cv2.imread(str(frames_dir / f"frame_{i:05d}.png"))[..., ::-1]
        img = np.pad(img, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        writer.send(np.ascontiguousarray(img))
    writer.close()
    os.replace(tmp, output)


def animate(req, path_file, output, jobs: int = 0, progress: bool = True) -> dict:
    """The whole animation; returns a record (also written as OUT.json)."""
    import time
    from tqdm import tqdm
    t0 = time.perf_counter()
    output = Path(output)
    kind = output_kind(output)
    require_video_writer(output)
    path = read_path(path_file)
    keys = path["keyframes"]
    cores = os.cpu_count() or 1
    jobs = min(jobs or min(4, cores), cores)
    work = Path(tempfile.mkdtemp(prefix="sunlit-animate-", dir=output.parent if kind == "frames" else None))
    try:
        folder = work / "scene"
        req = replace(req, at=tuple(int(round(x)) for x in keys[0]["at"]), output=work / "estimate.png")
        prep, light = estimate_once(req, folder)
        frames = interpolate(prep.scene.camera, prep.plane, keys, scale=prep.scale)
        key0 = tuple(int(x) for x in prep.pixel)
        req = replace(req, threads=max(1, cores // jobs), samples=req.samples)
        fdir = work / "frames"
        fdir.mkdir()
        args = [(req, folder, f, key0, fdir / f"frame_{f.index:05d}.png") for f in frames]
        t1 = time.perf_counter()
        bar = tqdm(total=len(frames), desc="sunlit animate", unit="frame", disable=not progress)
        if jobs == 1:
            for a in args:
                render_frame(a)
                bar.update(1)
        else:
            import multiprocessing as mp
            with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"),
                                     initializer=_worker_init, initargs=(_SYS_PATH,)) as ex:
                for fut in as_completed([ex.submit(render_frame, a) for a in args]):
                    fut.result()
                    bar.update(1)
        bar.close()
        t_render = time.perf_counter() - t1
        record = {"frames": len(frames), "fps": path["fps"], "jobs": jobs, "threads_per_job": req.threads,
                  "sun_direction": light.sun_dir.tolist(), "lighting": light.record,
                  "timings": {"estimate": t1 - t0, "render": t_render}}
        if kind == "mp4":
            write_video(fdir, len(frames), output, path["fps"])
            json_path = output.with_suffix(".json")
        else:
            if output.exists():
                output.rmdir()
            os.replace(fdir, output)
            json_path = output / "animation.json"
        record["timings"]["total"] = time.perf_counter() - t0
        from sunlit.io.atomic import atomic_write_json
        atomic_write_json(json_path, record)
        return record
    finally:
        shutil.rmtree(work, ignore_errors=True)


__all__ = ["Frame", "read_path", "ground_point", "interpolate", "estimate_once", "render_frame",
           "output_kind", "write_video", "animate"]
