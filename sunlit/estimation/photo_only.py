"""Photo-only estimation (projective-shading paper, its fully estimated
mode; outdoor paper §2.2 for the ground plane): what a scene folder lacks,
estimated from the photo with classical methods (no downloaded weights),
as named steps over the scene, each calling its role folder's algorithm:

1. ``camera_step``       camera (focal length) and up direction from vanishing
                         points (:mod:`sunlit.geometry.vanishing`), unless
                         camera.json, ``--fov``, ``--K`` or the EXIF focal
                         length gives the focal length;
2. ``geometry_step``     depth and normals: a Manhattan box layout
                         (:mod:`sunlit.geometry.layout`) with the floor
                         the camera height below the camera (``--camera-height``,
                         else estimated: :mod:`sunlit.geometry.scale`), or outdoors the ground plane and walls from
                         ``--wall-lines`` (:func:`~sunlit.geometry.layout.ground_layout`),
                         or a local ``--depth-model`` (:mod:`sunlit.adapters`);
3. ``plane_normal_step`` ``--plane-normal`` at the clicked pixel (outdoors, with the ground
                         layout, ``ground_up_step`` makes it the ground's normal: the up);
4. ``intrinsics_step``   albedo, shading and the sun / environment split
                         (:mod:`sunlit.lighting.decomposition`), or a local
                         ``--intrinsics-model``.

One photo cannot tell a bright surface in dim light from a dark one in
bright light: the shading's scale is the decomposition's albedo prior (90th
percentile of the albedo's largest channel 0.8). Setting it instead from the
photo's radiance (the reprojected envmap's shading on the floor, unseen
directions the mean of those seen above the floor) was tried on the first
benchmark cases and put the environment shading next to the object further
from the truth than the prior did (an informal check; no script kept), so
the prior stays. The estimated envmap is scaled to the decomposition in
luminance only (its colour is the photo's; the estimated shading is grey).

Maps given in the scene folder are used as given; learned estimates enter
through ``--scene DIR`` or the optional adapters. The sun direction and
envmap are then estimated by the insertion method from these maps, as in
``intrinsics`` mode.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from sunlit.errors import InputFileError, ParameterError
from sunlit.options import PhotoOptions
from sunlit.validate import check_pixel


def photo_is_ldr(scene) -> bool:
    """Whether the scene's photo is an 8-bit one (clipped at 255, a near-black floor; not an EXR): its
    ratios leave those pixels out (:func:`~sunlit.colour.ratio_mask`)."""
    return scene.image_path is not None and scene.image_path.suffix.lower() != ".exr"


def needs_estimation(scene, plane_normal=None, camera=None) -> bool:
    """Whether the scene lacks a camera, geometry or intrinsic layers (or the
    plane normal is overridden, or an fSpy ``camera`` is given): what
    :func:`complete_scene` would do."""
    return (scene.camera is None or scene.depth is None or scene.normal is None
            or (scene.shading is None and scene.shading_sun is None) or plane_normal is not None
            or camera is not None)


def fspy_calibration(scene, path):
    """``--camera FILE.fspy``: the camera matched in fSpy as the calibration
    (:func:`sunlit.io.fspy.read_fspy`): its K scaled to the working size, the
    rotation's columns fSpy's world axes, up its +Z, and the camera height
    when the project has a reference distance. The project must be for the
    photo's size."""
    from sunlit.geometry.camera import Camera
    from sunlit.geometry.vanishing import Calibration
    from sunlit.io.fspy import read_fspy
    if scene.camera is not None:
        raise ParameterError(f"--camera {path} and the scene folder's camera.json both give the camera; leave "
                             "one out")
    fs = read_fspy(path, image_size=scene.original_size or (scene.width, scene.height))
    K = fs.camera.K.copy()
    K[:2] *= scene.scale
    R = fs.camera.world_to_camera[:3, :3]
    height = fs.camera_height
    if height is not None and not height > 0:
        raise InputFileError(f"--camera {path}: the camera is {height:.3g} m from fSpy's ground (z = 0), not above "
                             "it; put the origin on the floor in fSpy")
    return Calibration(camera=Camera(K=K, width=scene.width, height=scene.height), rotation=R.copy(),
                       up=R[:, 2].copy(), up_axis=2, focal_source=f"fSpy {path}", segments=0, inliers=0,
                       inlier_fraction=0.0, camera_height=height)


def camera_step(scene, fov_deg=None, K=None, hint: str | None = None, fspy=None):
    """Vanishing-point calibration; the focal length is taken as known from
    camera.json, ``--K``/``--fov``, or a JPEG's EXIF 35 mm-equivalent focal
    length (in that order), else estimated from the lines. ``hint``: what the
    calling command offers instead when the lines give no up direction (the
    calibration's message is then ``"<why>; <hint>"``). ``fspy``: an fSpy
    project giving the whole calibration instead (:func:`fspy_calibration`)."""
    from sunlit.geometry.camera import K_from_fov
    from sunlit.geometry.vanishing import calibrate
    from sunlit.io.images import exif_fov_deg
    if fspy is not None:
        cal = fspy_calibration(scene, fspy)
        scene.camera = cal.camera
        return cal
    source = None
    if K is None and scene.camera is not None:
        K, source = scene.camera.K, "camera.json"
    if K is None and fov_deg is None and scene.image_path is not None:
        exif = exif_fov_deg(scene.image_path)
        if exif is not None:
            K, source = K_from_fov(scene.width, scene.height, exif, axis="diagonal"), "EXIF focal length"
    try:
        cal = calibrate(scene.image, fov_deg=fov_deg, K=K)
    except ParameterError as exc:
        if hint is None:
            raise
        raise ParameterError(f"{exc}; {hint}") from None
    if source is not None:
        from sunlit.geometry.focal_prior import given_focal
        cal.focal_source = source
        # EXIF's 35 mm equivalent is rounded to 1 mm and the makers' crops differ: about 3%
        cal.focal = given_focal(cal.camera.K[0, 0], 0.03 if source == "EXIF focal length" else 0.0, source)
    if scene.camera is None:
        scene.camera = cal.camera
    return cal


#: How many degrees the photo-only sun moves per unit error of ``ln f``. Measured on the first 13 development
#: rooms at 256 px (experiments/focal_sun_sensitivity.py, ``sunlit sun`` on the bare image with the true focal
#: length x e^+-0.1): the median move is 14 deg (135 deg per unit of ``ln f``), but 12 of the 26 moves exceed
#: 20 deg (3 of 14 among the rooms whose sun is right with the true focal length); on the issue's held-out
#: plain rooms focal errors of 17% and 82% came with suns 47 and 134 deg off. 200 puts a 10% spread, where a
#: fifth to a half of the moves exceed 20 deg, at a factor of 0.61: under the confidence rule's 0.7.
SUN_DEG_PER_LOG_FOCAL = 200.0
#: The sun error the confidence is about (issue 27 item 7: confident estimates within 20 deg).
SUN_TOLERANCE_DEG = 20.0


def focal_spread_confidence(est, estimated: dict | None):
    """The sun's confidence discounted for the focal length's spread (the one place the calibration enters it).

    The sun found from a calibrated photo moves with the focal length; with ``sigma`` the spread of ``ln f``
    the calibration reports (``estimated["calibration"]["focal"]["sigma_log"]``, :mod:`sunlit.geometry.focal_prior`)
    the sun's spread from the calibration alone is about ``d = SUN_DEG_PER_LOG_FOCAL * sigma`` degrees, and
    the confidence is multiplied by ``exp(-(d / SUN_TOLERANCE_DEG)^2 / 2)``: 0.88 at a 5% spread, 0.61 at 10%,
    0.11 at 20%. A known focal length (camera.json, ``--K``, ``--fov``; EXIF's 3%) leaves it (nearly) as it is.

    Parameters
    ----------
    est : SunEstimate
    estimated : dict or None
        The photo-only record (:func:`complete_scene`); None or without a calibration: nothing to discount.

    Returns
    -------
    (SunEstimate, dict or None)
        The estimate with its confidence discounted and a note, and the record's ``sun_confidence_focal``
        (``focal_sigma_log``, ``sun_spread_deg``, ``factor``, ``confidence_before``); ``(est, None)`` when
        there is no spread.
    """
    focal = ((estimated or {}).get("calibration") or {}).get("focal") or {}
    sigma = focal.get("sigma_log") or 0.0
    if not sigma > 0:
        return est, None
    spread = SUN_DEG_PER_LOG_FOCAL * float(sigma)
    factor = float(np.exp(-0.5 * (spread / SUN_TOLERANCE_DEG) ** 2))
    note = (f"confidence x{factor:.2f} for the focal length's spread ({100 * (np.exp(sigma) - 1):.0f}%, about "
            f"{spread:.0f} deg of sun direction)")
    rec = {"focal_sigma_log": float(sigma), "sun_spread_deg": spread, "factor": factor,
           "confidence_before": float(est.confidence)}
    return replace(est, confidence=float(est.confidence) * factor, notes=list(est.notes) + [note]), rec


def calibrated_sun_confidence(est, estimated: dict | None):
    """The photo-only sun's confidence as calibrated on the development set
    (:func:`sunlit.lighting.sun.reliability.calibrated`: per estimator family, the share of estimates
    within 20 degrees at that confidence), after the focal spread's discount. Only where the geometry
    was estimated from the photo (the map was fit on such estimates); given maps keep the estimator's.

    Returns
    -------
    (SunEstimate, dict or None)
        The estimate with the calibrated confidence, and the record's ``sun_confidence_calibration``
        (``raw``, ``family``, ``calibrated``); ``(est, None)`` with given geometry.
    """
    from sunlit.lighting.sun.reliability import calibrated, family
    if not estimated or "depth" not in estimated.get("estimated", []):
        return est, None
    raw = float(est.confidence)
    c = calibrated(raw, est.initial_source)
    return replace(est, confidence=c), {"raw": raw if np.isfinite(raw) else None,
                                        "family": family(est.initial_source), "calibrated": c}


def photo_sun_confidence(est, estimated: dict | None):
    """The photo-only sun's confidence as the user sees it: discounted for the focal spread
    (:func:`focal_spread_confidence`), then calibrated (:func:`calibrated_sun_confidence`); each step's
    numbers go into the photo-only record ``estimated`` (``sun_confidence_focal``,
    ``sun_confidence_calibration``). Returns the estimate."""
    est, focal = focal_spread_confidence(est, estimated)
    if focal is not None:
        estimated["sun_confidence_focal"] = focal
    est, calibration = calibrated_sun_confidence(est, estimated)
    if calibration is not None:
        estimated["sun_confidence_calibration"] = calibration
    return est


def camera_height_step(scene, cal, photo: PhotoOptions, layout=None):
    """The metric scale: ``--camera-height`` as given, else the camera's height above the floor from the
    photo's cues (:func:`sunlit.geometry.scale.estimate_camera_height`: the eye-level prior, the
    ceiling when the layout sees it, the user's ``--height-refs`` in photo pixels)."""
    from sunlit.geometry.scale import CameraHeight, estimate_camera_height
    if photo.camera_height is not None:
        return CameraHeight(float(photo.camera_height), 0.0, [], "--camera-height")
    if cal.camera_height is not None and not photo.height_refs:
        return CameraHeight(float(cal.camera_height), 0.0, [], "fSpy reference distance")
    size = scene.original_size or (scene.width, scene.height)
    for i, (fx, fy, tx, ty, _) in enumerate(photo.height_refs or (), 1):      # clicks in the user's photo
        check_pixel(f"--height-refs (reference {i}) foot", (fx, fy), *size)
        check_pixel(f"--height-refs (reference {i}) top", (tx, ty), *size)
    refs = [(*scene.to_working((fx, fy)), *scene.to_working((tx, ty)), H)
            for fx, fy, tx, ty, H in photo.height_refs or ()]
    est = estimate_camera_height(scene.camera, cal.up, layout=layout, references=refs,
                                 focal_source=cal.focal_source,
                                 focal_sigma=None if cal.focal is None else cal.focal_sigma_log)
    if est.notes:
        import warnings

        from sunlit.errors import SunlitWarning
        warnings.warn("; ".join(est.notes), SunlitWarning, stacklevel=2)
    return est


def geometry_step(scene, cal, pixel, photo: PhotoOptions, at_label: str, layout: str) -> tuple:
    """Depth and normals: the ``--depth-model``, the ground plane (+ walls,
    outdoor paper §2.2), or the box layout, at the camera height of
    :func:`camera_height_step` (the box is fitted at the prior's height and
    scaled: its labels do not depend on the scale). ``at_label`` names the
    click in the photo's pixels, for messages. Returns (record, surface
    labels or None)."""
    from sunlit import adapters
    from sunlit.geometry.scale import CAMERA_HEIGHT_PRIOR
    if photo.depth_model is not None:
        depth, normal = adapters.run_depth_model(photo.depth_model, scene.image, scene.camera)
        rec, labels = {"depth_source": f"--depth-model {photo.depth_model}"}, None
    elif layout == "ground":
        from sunlit.geometry.layout import ground_layout
        scale = camera_height_step(scene, cal, photo)
        h = scale.height
        lines = [np.asarray(ln) * scene.scale for ln in photo.wall_lines or []]
        g = ground_layout(scene.camera, cal.floor_plane(h).normal, h, lines)
        depth, normal, labels = g.depth, g.normal, g.labels
        rec = {"layout": {"kind": "ground plane" + (f" + {len(lines)} walls" if lines else ""),
                          "camera_height": h}, "camera_height": h, "camera_height_estimate": scale.to_json()}
        if pixel is not None and labels[pixel[1], pixel[0]] < 0:
            raise ParameterError(f"{at_label} is above the horizon of the calibrated camera; pick a ground pixel, "
                                 "or if it is on the ground the calibration's vertical is wrong: give the "
                                 "ground's --plane-normal X,Y,Z or the camera (--camera FILE.fspy)")
    else:
        from sunlit.geometry.layout import estimate_layout
        h0 = photo.camera_height if photo.camera_height is not None else CAMERA_HEIGHT_PRIOR[0]
        lay = estimate_layout(cal, scene.image, camera_height=h0, floor_at=pixel)
        scale = camera_height_step(scene, cal, photo, lay)
        f = scale.height / h0
        lay.depth, lay.distances = lay.depth * np.float32(f), lay.distances * f
        depth, normal, labels = lay.depth, lay.normal, lay.labels
        rec = {"layout": lay.to_json(), "camera_height": scale.height, "camera_height_estimate": scale.to_json()}
        if pixel is not None and labels[pixel[1], pixel[0]] < 0:
            raise ParameterError(f"{at_label} is on no detected surface (an opening or the sky); "
                                 "pick a floor pixel, or give the geometry with --scene DIR (depth.exr, "
                                 "normal.exr) or a --depth-model FILE")
    scene.depth = scene.depth if scene.depth is not None else depth
    scene.normal = scene.normal if scene.normal is not None else normal
    return rec, labels


def ground_up_step(cal, camera, pixel, plane_normal):
    """Outdoors (the ground layout) ``--plane-normal`` at ``--at`` is the ground's normal, so it is the world's
    up: it replaces the calibration's (and with it the horizon and the ground plane) instead of only the
    clicked pixel's normal, which the ground plane of a wrong vertical would not even reach when the click is
    above that horizon. The normal is turned to face the camera from the click's ray (the ground is below
    the camera), the Manhattan frame turned by the least rotation taking the old up to it; a note records
    how far the calibration's up was. Returns the new calibration (the old one is not changed)."""
    from scipy.spatial.transform import Rotation
    n = np.asarray(plane_normal, np.float64)
    n = n / np.linalg.norm(n)
    if float(n @ camera.pixel_rays()[pixel[1], pixel[0]]) > 0:
        n = -n                                         # SPEC: normals face the camera
    turn = Rotation.align_vectors(n[None], np.asarray(cal.up, np.float64)[None])[0]   # the least rotation
    note = f"up from --plane-normal, {np.degrees(turn.magnitude()):.1f} deg from the vanishing points' up"
    return replace(cal, rotation=turn.as_matrix() @ cal.rotation, up=n, notes=[*cal.notes, note])


def plane_normal_step(scene, pixel, plane_normal, at_label: str) -> dict:
    """``--plane-normal`` at the clicked pixel (turned to face the camera)."""
    nv = np.asarray(plane_normal, np.float64)
    col, row = pixel
    if not scene.depth[row, col] > 0:
        raise ParameterError(f"{at_label} has no depth; pick a pixel on a visible surface")
    if float(nv @ scene.camera.pixel_rays()[row, col]) > 0:
        nv = -nv                       # SPEC: normals face the camera
    scene.normal = scene.normal.copy()
    scene.normal[row, col] = nv
    return {"plane_normal_given": nv.tolist()}


def intrinsics_step(scene, photo, labels=None) -> dict:
    """Albedo and shading: the ``--intrinsics-model`` or the decomposition (an 8-bit photo's clipped and
    near-black pixels kept out of its sun/shadow ratios: :func:`~sunlit.lighting.decomposition.sun_ratio`)."""
    if photo.intrinsics_model is not None:
        from sunlit import adapters
        scene.albedo, scene.shading = adapters.run_intrinsics_model(photo.intrinsics_model, scene.image)
        return {"decomposition": f"--intrinsics-model {photo.intrinsics_model}", "estimated": ["albedo", "shading"]}
    from sunlit.lighting.decomposition import decompose
    dec = decompose(scene.image, photo.decomposition, labels=labels, normal=scene.normal, ldr=photo_is_ldr(scene))
    scene.albedo, scene.shading = dec.albedo, dec.shading
    split = dec.method != "retinex"
    if split:
        scene.shading_sun, scene.shading_env = dec.shading_sun, dec.shading_env
    return {**dec.record(), "estimated": ["albedo", "shading"] + (["shading_sun", "shading_env"] if split else [])}


def complete_scene(scene, pixel, photo: PhotoOptions, at_label: str = "--at", layout: str = "box") -> dict:
    """Estimate the camera, geometry and intrinsic layers the scene lacks (in
    place; maps given in the folder are used as given) at the working pixel
    ``pixel`` (``at_label``: the click as the user gave it, for messages); with
    ``pixel`` None (no click) the box layout keeps no pixel on the floor and
    its best-scoring box is taken. Returns the record of what was estimated,
    with seconds per step."""
    if pixel is None and photo.plane_normal is not None:
        raise ParameterError("--plane-normal is the normal at --at: give the pixel with --at COL,ROW")
    need_cam = scene.camera is None or photo.camera is not None
    need_geo = scene.depth is None or scene.normal is None
    need_int = scene.shading is None and scene.shading_sun is None   # a given sun shading is used as is
    rec, t = {"estimated": []}, {}
    cal = labels = None

    def timed(name, fn, *args):
        t0 = time.perf_counter()
        out = fn(*args)
        t[name] = time.perf_counter() - t0
        return out
    if need_cam or (need_geo and photo.depth_model is None):
        cal = timed("calibrate", camera_step, scene, photo.fov_deg, photo.K_matrix(scene.scale),
                    "give the camera and geometry with --scene DIR (camera.json, depth.exr, normal.exr) "
                    "or a --depth-model FILE", photo.camera)
        if layout == "ground" and photo.plane_normal is not None and pixel is not None:
            cal = ground_up_step(cal, scene.camera, pixel, photo.plane_normal)
        rec.update(calibration=cal.to_json(), estimated=["camera"] if need_cam else [],
                   **({"calibration_notes": cal.notes} if cal.notes else {}))
    if need_geo:
        geo, labels = timed("layout" if photo.depth_model is None else "depth_model", geometry_step,
                            scene, cal, pixel, photo, at_label, layout)
        rec.update(geo)
        rec["estimated"] += ["depth", "normal"]
    if photo.plane_normal is not None:
        rec.update(plane_normal_step(scene, pixel, photo.plane_normal, at_label))
    if need_int:
        intr = timed("decompose" if photo.intrinsics_model is None else "intrinsics_model",
                     intrinsics_step, scene, photo, labels)
        rec["estimated"] += intr.pop("estimated")
        rec.update(intr)
    rec["timings"] = t
    return rec


__all__ = ["SUN_DEG_PER_LOG_FOCAL", "SUN_TOLERANCE_DEG", "calibrated_sun_confidence", "camera_height_step",
           "camera_step", "complete_scene", "focal_spread_confidence", "fspy_calibration", "geometry_step",
           "ground_up_step", "intrinsics_step", "needs_estimation", "photo_sun_confidence", "plane_normal_step"]
