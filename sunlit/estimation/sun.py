"""The sun of a scene folder, for the insertion methods: given, drawn by the user, or estimated.

The steps a method calls, in order (:mod:`sunlit.pipelines.insertion` wraps them for its ``Prepared``):

1. :func:`given_sun_direction`  ``--sun-dir``, else the sun of ``--sun-lines`` (:func:`sun_from_lines`),
                                else lighting.json's ``sun_direction`` (then ``--lights``' sun and a given
                                envmap's sun disk, :mod:`sunlit.estimation.probe_sun`);
2. :func:`scene_sun`            otherwise the photo's estimate on the clicked surface
                                (:func:`sunlit.lighting.sun.estimate.estimate_photo_sun`, the indoor or
                                the outdoor list of estimators), ``--sun-side``, and the warnings it
                                carries;
3. :func:`check_against_sky`    outdoors: the shadows' estimate checked against the visible sky's Perez
                                fit (:func:`sunlit.lighting.sun.sky.sun_from_shadows_and_sky`);
4. :func:`check_sun_lines`      the ``--sun-lines`` sun against the estimate from the shadows.
"""
from __future__ import annotations

import warnings

import numpy as np

from sunlit.errors import ParameterError, SunlitWarning
from sunlit.estimation.photo_only import photo_is_ldr, photo_sun_confidence
from sunlit.io.scene_folder import SceneFolder
from sunlit.lighting.sky.pixels import sky_pixels
from sunlit.lighting.sun.estimate import (
    CONFIDENT,
    INDOOR_ESTIMATORS,
    OUTDOOR_ESTIMATORS,
    SunEstimate,
    estimate_photo_sun,
)
from sunlit.lighting.sun.sky import from_sky_alone, sun_from_shadows_and_sky
from sunlit.lighting.sun.user_lines import sun_from_point_pairs

#: ``--sun-lines`` are checked against the estimate from the shadows: a warning when they are more than
#: this many degrees apart and the estimate's confidence is at least
#: :data:`~sunlit.lighting.sun.estimate.CONFIDENT` (about the 90th percentile of the confident estimates'
#: error on the development benchmark; docs/benchmarks.md).
SUN_LINES_TOLERANCE_DEG = 15.0


def sun_from_lines(lines, scene: SceneFolder):
    """The sun from lines (occluder point -> its shadow's point) in the user's photo pixels (integers are
    pixel centres, SPEC) through the scene's depth (:func:`~sunlit.lighting.sun.user_lines.sun_from_point_pairs`)."""
    scene.require("camera", "depth", why="the sun from --sun-lines")
    pairs = [scene.to_working(np.asarray(ln, np.float64)).ravel() for ln in lines]
    return sun_from_point_pairs(scene.camera, scene.depth, pairs)


def given_sun_direction(estimation, scene: SceneFolder, lines=None):
    """``--sun-dir`` (``estimation.sun_dir``), else the sun of ``--sun-lines`` (``lines``:
    :func:`sun_from_lines`), else lighting.json's ``sun_direction``, with its source; ``(None, None)``
    when none is given (the method estimates it)."""
    if estimation.sun_dir is not None:
        return np.asarray(estimation.sun_dir, np.float64), "--sun-dir"
    if lines is not None:
        return lines.direction, "--sun-lines"
    if "sun_direction" in scene.lighting:
        return np.asarray(scene.lighting["sun_direction"], dtype=np.float64), "lighting.json"
    return None, None


def scene_sky(scene: SceneFolder, up, max_pixels: int = 4000):
    """The photo's sky pixels (:func:`~sunlit.lighting.sky.pixels.sky_pixels`); an 8-bit photo's clipped
    pixels are left out."""
    return sky_pixels(scene.camera, scene.image, scene.depth, up, ldr=photo_is_ldr(scene), max_pixels=max_pixels)


def no_sun_found(exc) -> str:
    """What an insertion records when no estimator finds the sun (``exc``, a
    :class:`~sunlit.errors.NoDirectSun`), warning that the object is lit by the environment alone
    and naming the remedy if the photo does have sun."""
    why = str(exc).split(";")[0]
    warnings.warn(f"no direct sun found in the photo ({why}): the object is lit by the environment alone, with a "
                  "soft contact shadow; if the photo has sun, give one sun line --sun-lines XO,YO,XS,YS (a point on "
                  "an occluder, then its shadow's) or --sun-dir X,Y,Z", SunlitWarning, stacklevel=3)
    return f"no sun found in the photo: {why}"


def estimators_for(scene: SceneFolder, plane, outdoor: bool = False, sky_sun: bool = True):
    """The list of estimators and the sky pixels of one photo's estimate: indoors
    :data:`~sunlit.lighting.sun.estimate.INDOOR_ESTIMATORS`; outdoors
    :data:`~sunlit.lighting.sun.estimate.OUTDOOR_ESTIMATORS` with the photo's sky pixels (taken with the
    click's plane as up), or without its last entry, the sky alone, when not ``sky_sun``.

    Returns
    -------
    (estimators, sky or None)
    """
    if not outdoor:
        return INDOOR_ESTIMATORS, None
    if not sky_sun:
        return tuple(f for f in OUTDOOR_ESTIMATORS if f is not from_sky_alone), None
    return OUTDOOR_ESTIMATORS, scene_sky(scene, plane.normal, max_pixels=400)


def scene_sun(scene: SceneFolder, plane, outdoor: bool = False, sky_sun: bool = True,
              sun_side: str | None = None, estimated: dict | None = None) -> SunEstimate:
    """§3.1.2 on a scene folder: the photo's estimate on the whole surface the click's ``plane`` selects
    (one sun per photo), the hypothesis on ``sun_side`` when given, and its warnings (raised as
    :class:`~sunlit.errors.SunlitWarning`: the edges did not refine it, it is uncertain, or it came from a
    fallback).

    Parameters
    ----------
    scene : SceneFolder
        Needs camera, depth, normal and shading.
    plane : Plane
        The click's plane (:func:`~sunlit.geometry.plane.plane_at`).
    outdoor : bool
        :data:`~sunlit.lighting.sun.estimate.OUTDOOR_ESTIMATORS` (with the sky alone last when ``sky_sun``)
        instead of the indoor list.
    sky_sun : bool
        Outdoors: the visible sky may give the sun when the shadows do not.
    sun_side : "left", "right" or None
    estimated : dict, optional
        The photo-only record (:func:`~sunlit.estimation.photo_only.complete_scene`): the confidence is
        discounted for its calibration's focal spread
        (:func:`~sunlit.estimation.photo_only.focal_spread_confidence`, before the warnings), and the record
        gets ``sun_confidence_focal``.

    Returns
    -------
    SunEstimate

    Raises
    ------
    ParameterError
        When the scene lacks a map, or no estimator gives a direction (naming ``--sun-dir``).
    """
    scene.require("camera", "depth", "normal", "shading",
                  why="estimating the sun direction (or give --sun-dir X,Y,Z)")
    estimators, sky = estimators_for(scene, plane, outdoor, sky_sun)
    try:   # no envmap: a given one's sun is the probe step's (sunlit.estimation.probe_sun), its lamps no sun
        est = estimate_photo_sun(scene.camera, scene.depth, scene.normal, scene.shading, plane, envmap=None,
                                 estimators=estimators, sky=sky, up=plane.normal, image=scene.image,
                                 ldr=photo_is_ldr(scene))[0]
    except ParameterError as exc:     # NoDirectSun stays itself: the insertion lights by the environment alone
        raise type(exc)(f"{exc}; give --sun-dir X,Y,Z") from None
    est = photo_sun_confidence(est, estimated)
    if sun_side is not None:
        est = est.on_side(sun_side)
    for message in est.warnings(sun_side, method="outdoor" if outdoor else "projective"):
        warnings.warn(message, SunlitWarning, stacklevel=2)
    return est


def check_against_sky(est: SunEstimate, scene: SceneFolder, plane, receiver):
    """Outdoors: the shadows' estimate checked against the visible sky's Perez fit
    (:func:`~sunlit.lighting.sun.sky.sun_from_shadows_and_sky`), unless the estimate already is the sky's.

    Returns
    -------
    (direction, source, record)
        The chosen direction and its source (None, None when the sky could not be used) and the record's
        ``sun_from_sky``.
    """
    if est.answered_by == "from_sky_alone":
        return None, None, est.extra["sun_from_sky"]
    up = plane.normal
    sky = est.evidence.sky if est.evidence is not None and est.evidence.sky is not None else scene_sky(scene, up, 400)
    checked = sun_from_shadows_and_sky(est, scene.camera, scene.depth, scene.normal, sky, up, receiver=receiver,
                                       point=plane.point)
    if checked.direction is None:
        return None, None, checked.record
    return checked.direction, f"{est.initial_source}; checked against the sky: {checked.choice}", checked.record


def check_sun_lines(scene: SceneFolder, plane, sun_dir) -> dict | None:
    """The ``--sun-lines`` sun against the estimate from the shadows (when the scene has what the estimate
    needs): ``sun_lines_vs_estimate_deg``, ``sun_estimate_direction`` and ``sun_estimate_confidence``;
    warns when they are more than :data:`SUN_LINES_TOLERANCE_DEG` apart and the estimate is confident
    (:data:`~sunlit.lighting.sun.estimate.CONFIDENT`). None when nothing can be estimated."""
    if any(getattr(scene, n) is None for n in ("depth", "normal", "shading")):
        return None
    try:
        est = estimate_photo_sun(scene.camera, scene.depth, scene.normal, scene.shading, plane, image=scene.image,
                                 ldr=photo_is_ldr(scene))[0]
    except ParameterError:
        return None
    ang = float(np.degrees(np.arccos(np.clip(est.direction @ sun_dir, -1, 1))))
    if ang > SUN_LINES_TOLERANCE_DEG and est.confidence >= CONFIDENT:
        warnings.warn(f"the sun of --sun-lines is {ang:.0f} deg from the one the shadows give (confidence "
                      f"{est.confidence:.2f}); check that each line goes from a point on the occluder to the "
                      "point of its shadow", SunlitWarning, stacklevel=2)
    return {"sun_lines_vs_estimate_deg": ang, "sun_estimate_direction": est.direction.tolist(),
            "sun_estimate_confidence": float(est.confidence)}


__all__ = ["SUN_LINES_TOLERANCE_DEG", "check_against_sky", "check_sun_lines", "estimators_for", "given_sun_direction",
           "scene_sky",
           "scene_sun", "sun_from_lines"]
