"""``sunlit sun``: the sun-direction estimate on its own (projective-shading §3.1.2; outdoors with the
sky's check, outdoor paper §2.2), with a picture of the shadow edges it used (Fig. 6: inliers red, the
rest cyan).

The steps: the scene folder and/or photo; what it lacks estimated from the photo as ``sunlit insert``
does (:func:`sunlit.estimation.photo_only.complete_scene`: the camera, a box or ground layout, the
intrinsic layers); the plane at ``--at`` (default :func:`default_pixel`); the photo's estimate on that
surface with the method's list of estimators (:func:`estimate_at`); outdoors the check against the sky
(:func:`sunlit.estimation.sun.check_against_sky`); the record and the overlay."""
from __future__ import annotations

import warnings
from pathlib import Path

import cv2
import numpy as np

from sunlit.colour import linear_to_srgb
from sunlit.errors import ParameterError, SunlitWarning
from sunlit.estimation.photo_only import complete_scene, needs_estimation, photo_is_ldr, photo_sun_confidence
from sunlit.estimation.sun import check_against_sky, estimators_for
from sunlit.geometry.directions import angular_error_deg
from sunlit.geometry.pixels import valid_geometry, working_to_photo
from sunlit.geometry.plane import Plane, plane_from_depth_normal
from sunlit.io.images import write_picture
from sunlit.io.outputs import check_output_path
from sunlit.io.scene_folder import load_scene_folder
from sunlit.lighting.sun.estimate import SunEstimate, estimate_photo_sun
from sunlit.lighting.sun.shadow_length import refine_estimate
from sunlit.options import PhotoOptions
from sunlit.validate import check_pixel


def default_pixel(scene) -> tuple[int, int]:
    """The lowest pixel with known geometry in the middle column band (a floor pixel
    in most photos)."""
    ok = valid_geometry(scene.depth, scene.normal)
    w = scene.width
    band = ok[:, w // 3: 2 * w // 3]
    rows = np.nonzero(band.any(axis=1))[0]
    if rows.size == 0:
        raise ParameterError("no pixel with depth and normal; check depth.exr / normal.exr or give --at")
    r = int(rows[int(0.9 * (rows.size - 1))])
    c = w // 3 + int(np.nonzero(band[r])[0].mean())
    return c, r


def estimate_at(scene, col: int, row: int, refine: bool = True, outdoor: bool = False, sky_sun: bool = True):
    """The §3.1.2 estimate on the surface of working pixel (``col``, ``row``): the plane its
    depth and normal give selects the surface, and the photo's sun is estimated on all of it
    (:func:`~sunlit.lighting.sun.estimate.estimate_photo_sun`; any pixel of the surface gives the
    same estimate, as ``sunlit insert`` does), with the indoor list of estimators or ``outdoor`` the
    outdoor one (the visible sky alone last when ``sky_sun``). Returns (SunEstimate, the click's
    plane, Plane): the plane through the pixel's point with the surface's normal."""
    click = plane_from_depth_normal(scene.camera, scene.depth, scene.normal, col, row)
    estimators, sky = estimators_for(scene, click, outdoor, sky_sun)
    est, surf, _ = estimate_photo_sun(scene.camera, scene.depth, scene.normal, scene.shading, click,
                                      envmap=scene.envmap, refine=refine, estimators=estimators, sky=sky,
                                      up=click.normal, image=scene.image, ldr=photo_is_ldr(scene))
    return est, click, Plane(point=click.point, normal=surf.normal)


def draw_overlay(scene, est: SunEstimate, plane, path):
    """Photo with the sunlit region tinted, the shadow edges (inliers red,
    others cyan) and the initial (magenta) and final (red) sun directions
    drawn from the plane point (lighting.json's, if any, in green)."""
    img = (linear_to_srgb(np.clip(scene.image[..., :3], 0, 1)) * 255).astype(np.uint8)[..., ::-1].copy()
    if est.regions is not None:
        tint = img.copy()
        tint[est.regions.lit] = (0.6 * tint[est.regions.lit] + 0.4 * np.array([0, 220, 255])).astype(np.uint8)
        img = tint
    lw = max(1, round(scene.width / 400))
    inliers = est.inliers or (False,) * len(est.edges)
    for e, inlier in sorted(zip(est.edges, inliers), key=lambda ei: ei[1]):
        cv2.line(img, tuple(int(x) for x in e.p0), tuple(int(x) for x in e.p1),
                 (0, 0, 255) if inlier else (255, 255, 0), lw + 1, cv2.LINE_AA)
    scale = 0.3 * float(np.linalg.norm(plane.point))
    arrows = [(est.initial, (255, 0, 255)), (est.direction, (0, 0, 255))]
    legend = "edges: inliers red, others cyan; sun: initial magenta, final red"
    if est.rivals:                        # the best rival hypothesis, in orange
        arrows.insert(0, (est.rivals[0].direction, (0, 140, 255)))
        legend += f", best rival orange (confidence {est.confidence:.2f})"
    if "sun_direction" in scene.lighting:      # a reference answer: drawn in green
        arrows.insert(0, (np.asarray(scene.lighting["sun_direction"], float), (0, 200, 0)))
        legend += ", lighting.json green"
    for v, col in arrows:
        q = scene.camera.project(np.array([plane.point, plane.point + scale * v]))
        if np.all(np.isfinite(q)):
            cv2.arrowedLine(img, tuple(int(x) for x in q[0]), tuple(int(x) for x in q[1]), col, lw + 1,
                            cv2.LINE_AA, tipLength=0.15)
    for i, line in enumerate(legend.replace("; ", ";\n").replace(", best", ",\nbest").split("\n")):
        cv2.putText(img, line.strip(), (8, 18 + 16 * lw * i),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4 * lw, (255, 255, 255), 1, cv2.LINE_AA)
    write_picture(path, img[..., ::-1])


def estimate_sun(image, scene_dir, at=None, refine=True, overlay=None, max_size=None, sun_side=None,
                 method: str = "projective", sky_sun: bool = True, photo: PhotoOptions | None = None) -> dict:
    """``sunlit sun``: the estimate at the plane under ``at`` (the photo's pixels; default
    :func:`default_pixel`), as a record (module docstring); ``overlay`` draws it; ``sun_side``
    (``"left"`` / ``"right"``) keeps its best hypothesis on that side; ``method`` "outdoor" uses the
    outdoor estimators and the sky's check (``sky_sun``); ``photo``: the photo-only options for what the
    scene lacks."""
    photo = photo or PhotoOptions()
    if overlay is not None:
        if Path(overlay).suffix.lower() not in (".png", ".jpg", ".jpeg"):
            raise ParameterError(f"-o {overlay}: the overlay must be .png or .jpg")
        check_output_path(overlay, inputs=[image, photo.camera], input_folders=[scene_dir])
    scene = load_scene_folder(scene_dir, image=image, max_size=max_size)
    outdoor = method == "outdoor"
    pixel = None
    if at is not None:
        check_pixel("--at", at, *scene.original_size)
        x, y = scene.to_working(at)
        pixel = (min(int(x), scene.width - 1), min(int(y), scene.height - 1))
    estimated = None
    if needs_estimation(scene, photo.plane_normal, photo.camera):
        # a bare photo: the floor (or ground) kept at the clicked pixel; without one, the best-scoring layout
        label = "--at" if at is None else f"--at {at[0]:g},{at[1]:g}"
        estimated = complete_scene(scene, pixel, photo, label, photo.layout or ("ground" if outdoor else "box"))
    if pixel is None:
        pixel = default_pixel(scene)
        at = tuple(working_to_photo(np.add(pixel, 0.5), scene.scale))
    col, row = pixel
    if not valid_geometry(scene.depth, scene.normal)[row, col]:
        raise ParameterError(f"--at {at[0]:g},{at[1]:g} has no depth/normal; pick a pixel on a visible surface")
    if scene.shading is None:
        scene.require("shading", why="estimating the sun direction")
    est, click, plane = estimate_at(scene, col, row, refine, outdoor=outdoor, sky_sun=sky_sun)
    est = photo_sun_confidence(est, estimated)
    if sun_side is not None:
        est = est.on_side(sun_side)
    if not outdoor:         # the shadow's length, as `sunlit insert`'s projective method refines it
        est = refine_estimate(est)
    message = est.warning or (est.uncertainty(method=method) if sun_side is None else None)
    if message is not None:
        warnings.warn(message, SunlitWarning, stacklevel=2)
    rec = {"pixel": [int(v) if float(v).is_integer() else float(v) for v in at],
           "plane_normal": plane.normal.tolist(), **est.record()}
    direction = est.direction
    if outdoor and sky_sun:
        from sunlit.geometry.plane import receiver_pixels
        v, source, rec["sun_from_sky"] = check_against_sky(est, scene, click,
                                                           receiver_pixels(scene.camera, scene.depth, click))
        if v is not None:
            direction = v
            rec.update({"sun_direction": v.tolist(), "sun_direction_source": source,
                        "sun_direction_shadows": est.direction.tolist()})
    if estimated is not None:
        rec["photo_only"] = estimated
    if "sun_direction" in scene.lighting:
        rec["error_vs_lighting_json_deg"] = angular_error_deg(direction, scene.lighting["sun_direction"])
    if overlay is not None:
        draw_overlay(scene, est, plane, overlay)
        rec["overlay"] = str(overlay)
    return rec


__all__ = ["default_pixel", "draw_overlay", "estimate_at", "estimate_sun"]
