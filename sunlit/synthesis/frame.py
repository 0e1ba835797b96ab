"""One image of the dataset (the worker): physics, render, composite, masks, annotations.

:func:`make_frame` takes a :class:`sunlit.synthesis.job.FrameJob` to its files: the objects
settle (:func:`sunlit.synthesis.settle.settle`), :func:`build_frame_scene` describes the
frame's Cycles scene, the render is multiplied by the frame's exposure (§4.3: "the
per-frame exposure is also used during post processing of the rendered objects") and
composited into the real frame (differential compositing with the shadow-catcher ratio),
and the BOP files and the frame's record are written, atomically, the record last.

Choices the paper leaves open (measured in docs/benchmarks.md):

* the room (the scan as a shadow catcher) shows every ray but the camera's its measured
  radiance (the relit mesh, §4.1, times the frame's exposure): the objects get the room's
  real inter-reflections with parallax, and their shadows in that light; camera rays see a
  Lambertian surface of albedo 0.5 (the grey-world value the lights' strengths were fitted
  with) lit by the detected lights, whose with/without-objects ratio darkens the frame; the
  scan's faces within 0.2 m of a point light (its bulb and shade, which wrap the light) are
  left out (the light stands for them);
* the sky: the window's sky panorama (:func:`sunlit.synthesis.scan_lights.sky_panorama`)
  as the world light, or a uniform one with fixed lights.
"""
from __future__ import annotations

import resource
import time
from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError
from sunlit.geometry.mesh import submesh
from sunlit.geometry.silhouette import posed_silhouette
from sunlit.io import bop
from sunlit.io.atomic import atomic_write_json
from sunlit.synthesis.job import FrameJob
from sunlit.synthesis.settle import settle

_MESHES: dict = {}
_RENDERED: dict = {}


def _scan_mesh(path):
    """The scan's mesh (V, F), kept for the worker's next frame of the same scan."""
    if path not in _MESHES:
        from sunlit.io.scan import read_scan_mesh
        _MESHES.clear()
        _MESHES[path] = read_scan_mesh(path)[:2]
    return _MESHES[path]


def rendered_models(job: FrameJob, poses) -> dict:
    """What the renderer made of each object in the frame (Blender's import,
    :func:`sunlit.render.mesh_stats`, kept for the worker's next frames), in BOP's millimetres:
    ``{obj_id: {file, vertices, triangles, distinct_triangles, min_mm, max_mm}}`` - what ``dataset check`` compares
    the model files with."""
    from sunlit.render import mesh_stats
    out = {}
    for i, _ in poses:
        o = job.objects[i]
        if o.path not in _RENDERED:
            _RENDERED[o.path] = mesh_stats(o.path)
        st = _RENDERED[o.path]
        out[str(o.obj_id)] = {"file": Path(o.path).name, "vertices": st["vertices"], "triangles": st["triangles"],
                              "distinct_triangles": st["distinct_triangles"],
                              "min_mm": [v * o.scale * 1000.0 for v in st["min"]],
                              "max_mm": [v * o.scale * 1000.0 for v in st["max"]]}
    return out


def build_frame_scene(job: FrameJob, poses, scan_V, scan_F):
    """The Cycles scene of one frame (camera space): objects, the scan as shadow catcher
    without the bulbs, the lights, the sky."""
    from sunlit.geometry.camera import Camera
    from sunlit.io.images import read_exr
    from sunlit.lighting.envmap.equirect import rotate_envmap
    from sunlit.scene import Envmap, Material, Mesh, PointLight, RenderSettings, Scene, SceneObject, Sun
    from sunlit.scene.description import ShadowCatcher
    M = np.asarray(job.cam_from_world)
    R, t = M[:3, :3], M[:3, 3]
    W, H = job.size
    objects = []
    for k, (i, pose) in enumerate(poses):
        o = job.objects[i]
        S = np.diag([o.scale] * 3 + [1.0])
        mat = None if o.material is None else Material(**o.material)
        objects.append(SceneObject(mesh_path=Path(o.path), transform=M @ pose @ S, material=mat,
                                   pass_index=k + 1))
    keep = np.ones(len(scan_F), bool)
    for lt in job.lights:
        near = np.linalg.norm(scan_V - np.asarray(lt.position), axis=1) < 0.2
        keep &= ~near[scan_F].any(axis=1)
    cV, cF, used = submesh(scan_V, scan_F, keep)
    radiance = None if job.relit is None else np.load(job.relit)[used] * job.exposure
    catcher = ShadowCatcher(mesh=Mesh(cV @ R.T + t, cF), albedo=job.albedo, radiance=radiance)
    lights = [PointLight(position=R @ np.asarray(lt.position) + t, power_w=lt.power_w * job.exposure,
                         color=tuple(lt.color), radius=0.02) for lt in job.lights]
    sun = None
    if job.sun is not None:
        sun = Sun(direction=R @ np.asarray(job.sun.direction),
                  irradiance=tuple(np.asarray(job.sun.irradiance) * job.exposure), angle_deg=0.53)
    if job.sky is not None:
        env = rotate_envmap(read_exr(job.sky), R) * job.exposure
    else:
        env = np.full((8, 16, 3), job.sky_uniform * job.exposure, np.float32)
    settings = RenderSettings(samples=job.samples, seed=job.seed % (1 << 30), denoise=job.denoise,
                              threads=job.threads, transparent_film=True, passes=("object_index", "position"))
    return Scene(camera=Camera(np.asarray(job.K), W, H), objects=objects, catchers=[catcher], lights=lights,
                 sun=sun, envmap=Envmap(env), settings=settings)


def make_frame(job: FrameJob) -> dict:
    """One image of the dataset (module docstring); returns its record. Idempotent: a frame
    whose record exists is read back, and the record is written after every other file."""
    from sunlit.colour import linear_to_srgb, srgb_to_linear
    from sunlit.compositing.differential import composite_shadow_catcher
    from sunlit.geometry.raycast import MeshRaycaster
    from sunlit.io.images import read_ldr, write_mask_png, write_picture
    from sunlit.io.objects import read_mesh_arrays
    from sunlit.render import render_scene
    paths = bop.frame_paths(job.root, job.chunk, job.im)
    if paths["record"].exists():
        from sunlit.io.files import read_json
        return read_json(paths["record"], "frame record")
    t0 = time.perf_counter()
    scan_V, scan_F = _scan_mesh(job.mesh)
    rc = MeshRaycaster(scan_V, scan_F)
    meshes = []
    for o in job.objects:
        V, F = read_mesh_arrays(o.path)
        meshes.append((V * o.scale, F))
    poses, rejected, phys = settle(job, meshes, scan_V, scan_F, rc)
    t1 = time.perf_counter()
    W, H = job.size
    K, M = np.asarray(job.K), np.asarray(job.cam_from_world)
    codes = read_ldr(job.frame_file, linear=False)
    if codes.shape[:2] != (H, W):
        raise InputFileError(f"{job.frame_file}: is {codes.shape[1]}x{codes.shape[0]}, the plan said {W}x{H}")
    photo = srgb_to_linear(codes)
    if poses:
        r = render_scene(build_frame_scene(job, poses, scan_V, scan_F))
        out = composite_shadow_catcher(photo, r.combined, r.shadow_catcher)   # the exposure is in the lights
        index = np.rint(r.extra["Object Index"][..., 0]).astype(int)
        z = r.extra["Position"][..., 2]
        rendered = rendered_models(job, poses)
    else:
        out, index, z, rendered = photo, np.zeros((H, W), int), np.zeros((H, W)), {}
    t2 = time.perf_counter()
    rgb = np.clip(np.rint(linear_to_srgb(np.clip(out, 0, 1)) * 255), 0, 255).astype(np.uint8)
    depth_m = np.where(np.isfinite(z) & (z > 0), z, 0.0)
    depth = np.clip(np.rint(depth_m * 1000 / bop.DEPTH_SCALE), 0, 65535).astype(np.uint16)
    d = bop.chunk_dir(job.root, job.chunk)
    gt, info, rles = [], [], []
    for k, (i, pose) in enumerate(poses):
        o = job.objects[i]
        V, F = meshes[i]
        CM = M @ pose
        full, _ = posed_silhouette(V @ CM[:3, :3].T + CM[:3, 3], F, K, W, H)
        visib = index == k + 1
        write_mask_png(d / "mask" / f"{job.im:06d}_{k:06d}.png", full)            # 0 / 255
        write_mask_png(d / "mask_visib" / f"{job.im:06d}_{k:06d}.png", visib)
        n_all, n_vis = int(full.sum()), int(visib.sum())
        gt.append({"cam_R_m2c": CM[:3, :3].ravel().tolist(), "cam_t_m2c": (CM[:3, 3] * 1000).tolist(),
                   "obj_id": o.obj_id})
        info.append({"bbox_obj": bop.mask_bbox(full), "bbox_visib": bop.mask_bbox(visib), "px_count_all": n_all,
                     "px_count_valid": int((full & (depth > 0)).sum()), "px_count_visib": n_vis,
                     "visib_fract": n_vis / n_all if n_all else 0.0})
        rles.append(bop.coco_rle(visib))
    write_picture(paths["rgb"], rgb)
    bop.write_depth_png(paths["depth"], depth)
    camera = {"cam_K": bop.bop_K(K).ravel().tolist(),                       # BOP: pixel centres at integers
              "depth_scale": bop.DEPTH_SCALE,
              "cam_R_w2c": M[:3, :3].ravel().tolist(), "cam_t_w2c": (M[:3, 3] * 1000).tolist()}
    rec = {"im": job.im, "chunk": job.chunk, "size": [W, H], "camera": camera, "gt": gt, "gt_info": info,
           "rle_visib": rles, "rendered_models": rendered, "job_objects": [i for i, _ in poses],
           "frame": job.frame_key, "scan": job.scan,
           "exposure": job.exposure,
           "dropped": len(job.objects), "accepted": len(poses), "rejected": rejected, "physics": phys,
           "seconds": {"physics": t1 - t0, "render": t2 - t1, "total": time.perf_counter() - t0},
           "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    atomic_write_json(paths["record"], rec)
    return rec


__all__ = ["build_frame_scene", "make_frame", "rendered_models"]
