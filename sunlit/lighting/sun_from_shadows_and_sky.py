"""The automatic outdoor sun: the shadows' estimate (the projective-shading
method's §3.1.2 estimator) checked against the Perez fit of the visible sky
(Lalonde et al.'s cue, which the outdoor paper cites for the sun)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.lighting.sky import sky_fit_error, sun_from_sky
from sunlit.lighting.sun_estimation import refine_with_edges, visibility_scorer


@dataclass
class SkyCheckedSun:
    direction: np.ndarray | None      # None when the sky could not be used (``record["why"]``)
    choice: str | None
    record: dict


def sun_from_shadows_and_sky(est, camera, depth, normal, sky, up, receiver=None, point=None,
                             min_sky_pixels: int = 200, sky_weight: float = 0.1,
                             sky_weight_occluders: float = 0.02) -> SkyCheckedSun:
    """Pick the sun among the shadows' and the sky's candidates.

    Candidates: the shadow estimate (refined and initial), the four suns
    whose Perez skies fit the sky pixels best, 15 degrees apart or more
    (:func:`sunlit.lighting.sky.sun_from_sky`), and each of them refined with
    the shadow edges. Each is scored by how well the shadows are explained,
    minus a weight per doubling of its sky-fit error over the best
    candidate's; the best score wins (without a usable shadow score: the
    sky's best, refined).

    How the shadows score a candidate, and the sky's weight, depend on what
    the shadows' estimate rests on (issue 16, item 7):

    - it came from the occluders in view
      (:func:`~sunlit.lighting.sun_estimation.from_occluder_projection`):
      their projection's score (``est.occluder_score``) relative to the best candidate's, and the sky
      weighs ``sky_weight_occluders`` (0.02: it only breaks near-ties). The
      occluders' shadows do not depend on the sky model; the Perez fit does,
      and on skies of other models, cloudy skies and other camera responses
      its best sun is 9-88 degrees off in each of the 11 benchmark cases
      with enough sky
      (docs/benchmarks.md, ``bench/outdoor_sun_eval.py``);
    - otherwise (no occluder in view: the shadows give at best the azimuth's
      line): screen-space visibility through the depth map (a height field),
      and the sky weighs ``sky_weight``.

    Parameters
    ----------
    est : SunEstimate
        The shadows' estimate (:func:`sunlit.lighting.sun_estimation.estimate_sun`).
    camera, depth, normal : the scene's camera, z-depth and normals
    sky : (dirs, rgb, n_sky) from :func:`sunlit.lighting.sky.sky_pixels`
    up : (3,) ground normal
    receiver : (H, W) bool, the ground pixels; point : (3,) the insertion point
    min_sky_pixels : int
        With fewer sky pixels the sky is not used.
    sky_weight : float
        0.1, chosen among 0.05 / 0.1 / 0.2 on the 12 outdoor benchmark
        cases (docs/benchmarks.md), whose skies *are* Perez skies: the sky
        cue is stronger there than on photographs.

    Returns
    -------
    SkyCheckedSun

    References
    ----------
    Outdoor legacy-photo paper, §2.2; Lalonde, Efros & Narasimhan,
    "Estimating the natural illumination conditions from a single outdoor
    image", IJCV 2012.
    """
    dirs, rgb, n_sky = sky
    if n_sky < min_sky_pixels:
        return SkyCheckedSun(None, None, {"used": False, "why": f"{n_sky} sky pixels (< {min_sky_pixels})"})
    skies, _ = sun_from_sky(dirs, rgb, up, n_candidates=4)
    cands = {"shadows": est.direction, "shadows (initial)": est.initial}
    for i, vs in enumerate(skies):
        cands[f"sky {i + 1}"] = vs
        if est.edges:
            cands[f"sky {i + 1} + shadow edges"] = refine_with_edges(vs, est.edges).direction
    names = list(cands)
    V = np.stack([cands[k] for k in names])
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    sky_err = sky_fit_error(dirs, rgb, up, V)
    vis, weight, scored_by = None, sky_weight, "visibility"
    if est.occluder_score is not None:
        s = est.occluder_score(V)
        # relative to the shadows' (refined) answer, capped at 1: a candidate must explain the shadows
        # as well as it does before the sky's fit can choose it
        ref = max(float(s[names.index("shadows")]), 1e-9)
        vis, weight, scored_by = np.minimum(s / ref, 1.0), sky_weight_occluders, "occluder projection"
        if est.refined:
            vis[names.index("shadows (initial)")] = -1.0
    elif est.regions is not None and depth is not None:
        scorer = visibility_scorer(camera, depth, normal, est.regions, receiver=receiver, point=point, solid=True)
        vis = scorer(V)[0]
    if vis is not None and vis.max() > 0:
        score = vis - weight * np.log2(np.maximum(sky_err, 1e-12) / max(float(sky_err.min()), 1e-12))
        pick = int(np.argmax(score))
    else:
        pick = names.index("sky 1 + shadow edges" if "sky 1 + shadow edges" in cands else "sky 1")
    record = {"used": True, "sky_pixels": n_sky, "sky_direction": skies[0].tolist(), "choice": names[pick],
              "scored_by": scored_by, "sky_weight": float(weight), "sky_fit_residual": float(sky_err.min()),
              "candidates": {k: {"direction": V[i].tolist(), "sky_fit_error": float(sky_err[i]),
                                 "visibility_score": None if vis is None else float(vis[i])}
                             for i, k in enumerate(names)}}
    return SkyCheckedSun(V[pick], names[pick], record)


__all__ = ["SkyCheckedSun", "sun_from_shadows_and_sky"]


def sun_from_sky_alone(sky, up, min_sky_pixels: int = 200):
    """The sun from the visible sky alone, when the shadows give none (issue 16, item 7: a bare outdoor
    photo whose shadows the estimate cannot use still gets a sun): the best-fitting Perez sun
    (:func:`sunlit.lighting.sky.sun_from_sky`, two candidates at least 15 degrees apart), with a
    confidence from how much better it fits than the best rival: ``clip(log2(e_rival / e_best) / 2, 0,
    1)`` (a rival fitting half as well gives 0.5).

    Parameters
    ----------
    sky : (dirs, rgb, n_sky) from :func:`sunlit.lighting.sky.sky_pixels`
    up : (3,) the ground normal, camera space
    min_sky_pixels : int
        With fewer sky pixels: None.

    Returns
    -------
    (direction (3,), confidence, record) or None
    """
    dirs, rgb, n_sky = sky
    if n_sky < min_sky_pixels:
        return None
    suns, errs = sun_from_sky(dirs, rgb, up, n_candidates=2)
    if not suns or not np.isfinite(errs[0]):
        return None
    conf = 1.0
    if len(errs) > 1 and np.isfinite(errs[1]):
        conf = float(np.clip(np.log2(max(errs[1], 1e-12) / max(errs[0], 1e-12)) / 2.0, 0.0, 1.0))
    rec = {"used": True, "choice": "the sky alone (the shadows gave no direction)", "sky_pixels": int(n_sky),
           "sky_fit_error": float(errs[0]), "rival": np.asarray(suns[1]).tolist() if len(suns) > 1 else None,
           "rival_sky_fit_error": float(errs[1]) if len(errs) > 1 else None, "confidence": conf}
    return np.asarray(suns[0], np.float64), conf, rec

