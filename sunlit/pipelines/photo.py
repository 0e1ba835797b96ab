"""Photo-only estimation: what a scene folder lacks, estimated from the photo
with classical methods (no downloaded weights), as named steps:

1. ``calibrate_step``    camera (focal length) and up direction from vanishing
                         points (:mod:`sunlit.geometry.vanishing`), unless
                         camera.json, ``--fov`` or ``--K`` gives the camera;
2. ``layout_step``       depth and normals from a Manhattan box layout
                         (:mod:`sunlit.geometry.layout`), the floor
                         ``--camera-height`` (default 1.6 m) below the camera
                         and kept visible at the insertion pixel;
3. ``decompose_step``    albedo, shading and the sun / environment split
                         (:mod:`sunlit.lighting.decomposition`);

One photo cannot tell a bright surface in dim light from a dark one in
bright light: the shading's scale is the decomposition's albedo prior (90th
percentile of the albedo's largest channel 0.8). Setting it instead from the photo's
radiance (the reprojected envmap's shading on the floor, unseen directions
the mean of those seen above the floor) was tried on the first benchmark
cases and put the environment shading next to the object further from the
truth than the prior did (an informal check; no script kept), so the prior
stays. The
estimated envmap is scaled to the decomposition in luminance only (its
colour is the photo's; the estimated shading is grey).

Maps given in the scene folder are used as given; learned estimates enter
through ``--scene DIR`` or the optional adapters (:mod:`sunlit.adapters`).
The sun direction and envmap are then estimated by the insertion method
from these maps, as in ``intrinsics`` mode.
"""
from __future__ import annotations

import time

import numpy as np

from sunlit.errors import ParameterError


def calibrate_step(scene, fov_deg=None, K=None):
    """Vanishing-point calibration; the focal length is taken as known from
    camera.json, ``--K``/``--fov``, or a JPEG's EXIF 35 mm-equivalent focal
    length (in that order), else estimated from the lines."""
    from sunlit.geometry.camera import K_from_fov
    from sunlit.geometry.vanishing import calibrate
    from sunlit.io.images import exif_fov_deg
    source = None
    if K is None and scene.camera is not None:
        K, source = scene.camera.K, "camera.json"
    if K is None and fov_deg is None and scene.image_path is not None:
        exif = exif_fov_deg(scene.image_path)
        if exif is not None:
            K, source = K_from_fov(scene.width, scene.height, exif, axis="diagonal"), "EXIF focal length"
    cal = calibrate(scene.image, fov_deg=fov_deg, K=K)
    if source is not None:
        cal.focal_source = source
    if scene.camera is None:
        scene.camera = cal.camera
    return cal


def layout_step(scene, cal, pixel, camera_height):
    from sunlit.geometry.layout import estimate_layout
    lay = estimate_layout(cal, scene.image, camera_height=camera_height, floor_at=pixel)
    if scene.depth is None:
        scene.depth = lay.depth
    if scene.normal is None:
        scene.normal = lay.normal
    return lay


def ground_step(scene, cal, pixel, camera_height, wall_lines=None):
    """Outdoors (``layout="ground"``): the ground plane, ``camera_height``
    below the camera with the calibrated up (outdoor paper §2.2: "we set the
    ground plane as z = 0"), and optionally vertical planes from user lines
    drawn on the ground where each meets it (``wall_lines``: (2, 2) pixel
    endpoints each; §2.2's coarse geometry). A wall covers the pixels whose
    ray meets it above the ground between its two endpoints, nearer than the
    ground (its height is unbounded). Everything else above the horizon
    (sky, trees) gets unknown depth. Returns the labels (0 ground, 1.. the
    walls, -1 unknown)."""
    plane = cal.floor_plane(camera_height)
    up = plane.normal
    rays = scene.camera.pixel_rays()
    down = -(rays @ up)
    hit = down > 1e-3
    t = np.where(hit, camera_height / np.where(hit, down, 1.0), np.inf)
    labels = np.where(hit, 0, -1).astype(np.int32)
    normal = np.where(hit[..., None], up, 0.0)
    for i, line in enumerate(wall_lines or []):
        ends = np.asarray(line, np.float64).reshape(2, 2)
        r = scene.camera.rays(ends)
        dn = -(r @ up)
        if np.any(dn <= 1e-3):
            raise ParameterError(f"--wall-lines line {i + 1}: an endpoint is above the horizon; draw each "
                                 "line on the ground, where the wall stands on it")
        A, B = (r * (camera_height / dn)[:, None])
        n = np.cross(B - A, up)
        if np.linalg.norm(n) < 1e-9:
            raise ParameterError(f"--wall-lines line {i + 1}: its two endpoints are the same ground point")
        n /= np.linalg.norm(n)
        if n @ A > 0:
            n = -n                                    # SPEC: facing the camera
        denom = rays @ n
        tw = np.where(np.abs(denom) > 1e-9, (n @ A) / np.where(np.abs(denom) > 1e-9, denom, 1.0), np.inf)
        X = rays * tw[..., None]
        along = ((X - A) @ (B - A)) / float((B - A) @ (B - A))
        on = (tw > 0) & (tw < t) & (along >= 0) & (along <= 1) & ((X - A) @ up >= 0)
        t = np.where(on, tw, t)
        labels[on] = i + 1
        normal[on] = n
    known = np.isfinite(t)
    depth = np.where(known, t * rays[..., 2], 0.0).astype(np.float32)
    if scene.depth is None:
        scene.depth = depth
    if scene.normal is None:
        scene.normal = normal.astype(np.float32)
    col, row = pixel
    if labels[row, col] < 0:
        raise ParameterError(f"--at {col},{row} is above the horizon of the calibrated camera; "
                             "pick a ground pixel or give --plane-normal X,Y,Z")
    return labels


def decompose_step(scene, labels=None, method="sun_matte"):
    from sunlit.lighting.decomposition import decompose
    dec = decompose(scene.image, method, labels=labels, normal=scene.normal)
    scene.albedo, scene.shading = dec.albedo, dec.shading
    if dec.method != "retinex":
        scene.shading_sun, scene.shading_env = dec.shading_sun, dec.shading_env
    return dec


def needs_estimation(scene, plane_normal=None) -> bool:
    """Whether the scene lacks a camera, geometry or intrinsic layers (or the
    plane normal is overridden): what :func:`complete_scene` would do."""
    return (scene.camera is None or scene.depth is None or scene.normal is None
            or (scene.shading is None and scene.shading_sun is None) or plane_normal is not None)


def complete_scene(scene, pixel, camera_height: float = 1.6, fov_deg=None, K=None,
                   plane_normal=None, decomposition: str = "sun_matte", depth_model=None,
                   intrinsics_model=None, layout: str = "box", wall_lines=None) -> dict | None:
    """Estimate the camera, geometry and intrinsic layers the scene lacks (in
    place); returns the record of what was estimated, or None when nothing was.
    ``depth_model`` / ``intrinsics_model``: local TorchScript files used instead
    of the layout / the decomposition (:mod:`sunlit.adapters`). ``layout``:
    "box" (a Manhattan room, :mod:`sunlit.geometry.layout`) or "ground" (the
    ground plane only, outdoors: :func:`ground_step`)."""
    if layout not in ("box", "ground"):
        raise ParameterError(f"layout must be 'box' or 'ground', got {layout!r}")
    from sunlit import adapters
    if depth_model is not None:
        adapters.require_torch("--depth-model", depth_model)
    if intrinsics_model is not None:
        adapters.require_torch("--intrinsics-model", intrinsics_model)
    if not needs_estimation(scene, plane_normal):
        return None
    need_cam = scene.camera is None
    need_geo = scene.depth is None or scene.normal is None
    need_int = scene.shading is None and scene.shading_sun is None   # a given sun shading is used as is
    rec, t = {"estimated": []}, {}
    cal = lay = ground_labels = None
    if need_cam or (need_geo and depth_model is None):
        t0 = time.perf_counter()
        cal = calibrate_step(scene, fov_deg, K)
        t["calibrate"] = time.perf_counter() - t0
        rec["calibration"] = cal.to_json()
        rec["estimated"] += (["camera"] if need_cam else [])
        if cal.notes:
            rec["calibration_notes"] = cal.notes
    if need_geo and depth_model is not None:
        t0 = time.perf_counter()
        depth, normal = adapters.run_depth_model(depth_model, scene.image, scene.camera)
        scene.depth = scene.depth if scene.depth is not None else depth
        scene.normal = scene.normal if scene.normal is not None else normal
        t["depth_model"] = time.perf_counter() - t0
        rec["estimated"] += ["depth", "normal"]
        rec["depth_source"] = f"--depth-model {depth_model}"
    elif need_geo and layout == "ground":
        t0 = time.perf_counter()
        ground_labels = ground_step(scene, cal, pixel, camera_height, wall_lines)
        t["layout"] = time.perf_counter() - t0
        rec["layout"] = {"kind": "ground plane" + (f" + {len(wall_lines)} walls" if wall_lines else ""),
                         "camera_height": camera_height}
        rec["camera_height"] = camera_height
        rec["estimated"] += ["depth", "normal"]
    elif need_geo:
        t0 = time.perf_counter()
        lay = layout_step(scene, cal, pixel, camera_height)
        t["layout"] = time.perf_counter() - t0
        rec["layout"] = lay.to_json()
        rec["camera_height"] = camera_height
        rec["estimated"] += ["depth", "normal"]
        col, row = pixel
        if lay.labels[row, col] < 0:
            raise ParameterError(f"--at {col},{row} is on no detected surface (an opening or the sky); "
                                 "pick a floor pixel or give --plane-normal X,Y,Z")
    if plane_normal is not None:
        nv = np.asarray(plane_normal, np.float64)
        if not (np.all(np.isfinite(nv)) and np.linalg.norm(nv) > 0):
            raise ParameterError(f"--plane-normal {plane_normal} is not a direction")
        nv /= np.linalg.norm(nv)
        col, row = pixel
        if not scene.depth[row, col] > 0:
            raise ParameterError(f"--at {col},{row} has no depth; pick a pixel on a visible surface")
        rays = scene.camera.pixel_rays()
        if float(nv @ rays[row, col]) > 0:
            nv = -nv                       # SPEC: normals face the camera
        scene.normal = scene.normal.copy()
        scene.normal[row, col] = nv
        rec["plane_normal_given"] = nv.tolist()
    if need_int and intrinsics_model is not None:
        t0 = time.perf_counter()
        scene.albedo, scene.shading = adapters.run_intrinsics_model(intrinsics_model, scene.image)
        t["intrinsics_model"] = time.perf_counter() - t0
        rec["estimated"] += ["albedo", "shading"]
        rec["decomposition"] = f"--intrinsics-model {intrinsics_model}"
    elif need_int:
        t0 = time.perf_counter()
        labels = lay.labels if lay is not None else ground_labels
        dec = decompose_step(scene, labels=labels, method=decomposition)
        t["decompose"] = time.perf_counter() - t0
        rec.update(dec.record())
        rec["estimated"] += ["albedo", "shading"] + (["shading_sun", "shading_env"]
                                                     if dec.method != "retinex" else [])
    rec["timings"] = t
    return rec


__all__ = ["calibrate_step", "layout_step", "decompose_step", "needs_estimation", "complete_scene"]
