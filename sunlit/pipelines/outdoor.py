"""Outdoor insertion from one photograph (outdoor legacy-photo paper): the sun,
a Perez sky and the surroundings estimated from the photo, real shadows cast
onto the object and the object's shadow blended with the real ones.

The method as named steps (each reusable on its own):

1. ``prepare``            inputs, photo-only completion with a *ground-plane*
                          layout (§2.2 "we set the ground plane as z = 0"; walls
                          from ``--wall-lines``, :func:`sunlit.pipelines.photo.ground_step`),
                          the proxy plane and the placed object (shared steps).
2. ``sun_step``           the sun direction: ``--sun-dir`` / lighting.json, two
                          user lines (a vertical object and its shadow,
                          ``--sun-lines``, §2.2), or automatically: the
                          shadows' estimate (the indoor method's
                          :func:`sunlit.lighting.sun_estimation.estimate_sun`)
                          checked against the Perez fit of the visible sky
                          (:func:`combine_with_sky`). A sun below the horizon
                          is an error.
3. ``matte_step``         ``s_sun`` = ``M_S^img`` (Eq. 12): closed-form matting
                          from ``--sun-scribbles``/``--shadow-scribbles``, or
                          read off a given ``shading_sun.exr``, or from an
                          automatic trimap.
4. ``material_step``      which samples share ``1/rho``: ``--material-strokes``
                          (one colour per material), else k-means (k <= 4) of
                          the given albedo on the ground pixels, or of the
                          photo with the shadows lifted by the matte (an
                          estimated albedo keeps shadow colour: Retinex takes
                          the blue shadow edges for reflectance, and k-means
                          then put lit and shadowed ground in different
                          materials); neither possible is an error.
5. ``surroundings_step``  ``E_obj`` (Eqs. 6, 10): the photo reprojected around
                          the insertion point (:mod:`sunlit.lighting.envmap_from_photo`)
                          with the upper hemisphere removed (that is the sky's
                          term).
6. ``solve_step``         Eq. 14 (:func:`sunlit.lighting.outdoor_solve.solve_diffuse`)
                          on every 5th stroke pixel (the paper's sampling; at
                          most 4000, half sunlit, half shadowed), with
                          ``P_sun = s_sun (n.l) / pi`` and ``P_sky`` from
                          ``R_lm^sky`` through the SH code (Eq. 10) times the
                          visible sky fraction (Eq. 8's ``Omega_p^sky``,
                          :func:`sunlit.lighting.sky.visible_sky_fraction`).
                          When the photo shows sky, ``L_z`` and the turbidity
                          are first fitted to the sky pixels (``F L_z = I``,
                          :func:`~sunlit.lighting.outdoor_solve.fit_turbidity`)
                          and Eq. 14 solves ``L_sun`` and ``1/rho`` with that
                          sky (as joint rows, the ground's model errors pulled
                          ``L_z`` 15% off on the benchmark). Samples are
                          averaged per material, light, normal and sky factor
                          first (:func:`~sunlit.lighting.outdoor_solve.aggregate_samples`:
                          texture inside a stroke otherwise biases ``1/rho``)
                          and each material's sunlit and shadowed bins weigh
                          the same (:func:`~sunlit.lighting.outdoor_solve.balanced_weights`).
                          Units: ``L_sun`` is the sun's irradiance (SPEC
                          ``sun_irradiance``), ``L_z`` the zenith radiance, and
                          Eq. 14 reads in shading units (``I / rho = S``,
                          SPEC). ``--specular`` then alternates Eqs. 15-16 on
                          the strokes' box (:func:`specular_step`).
7. ``hdr_envmap``         the HDR environment (Fig. 4): ``L_z F`` above the
                          horizon, ``E_obj``'s surroundings below; the sun is a
                          separate directional light of irradiance ``L_sun``.
8. render + composite     ``--shadows sunlight_map`` (default): the indoor
                          method's sunlight map built from ``s_sun L_sun (n.l)``,
                          one render, shadow-catcher ratio - which *is* Eq. 18
                          with Eq. 17's texture replaced by a light, so glossy
                          and glass objects see the real shadows where their
                          rays go; ``--shadows texture``: Eq. 17 literally (two
                          light-group renders, the matte projected along the
                          sun onto the object) and Eqs. 18-19.

Anything the scene folder gives is used as given (the '*' rows): a given
envmap and ``sun_irradiance`` light the object; the solve then only goes in
the record.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sunlit.errors import InputFileError, ParameterError
from sunlit.lighting.envmap import equirect_directions
from sunlit.lighting.envmap_from_photo import envmap_from_photo
from sunlit.lighting.irradiance import shading_from_envmap
from sunlit.lighting.outdoor_solve import aggregate_samples, balanced_weights, fit_turbidity, solve_diffuse
from sunlit.lighting.sh import irradiance_sh, project_envmap_sh
from sunlit.lighting.shadow_matte import auto_trimap, read_scribbles, shadow_matte, trimap_from_scribbles
from sunlit.lighting.sky import sky_shading, sun_from_shadow_lines, visible_sky_fraction
from sunlit.lighting.sun_estimation import luminance
from sunlit.pipelines import insertion as ins
from sunlit.pipelines.baselines import sun_visibility_matte, texture_composite
from sunlit.pipelines.projective import build_sunlight_map, estimate_sun_step, receiver_pixels
from sunlit.scene import Envmap, ProxyPlane, RenderSettings, Scene, SceneObject, Sun

DEFAULT_TURBIDITY = 2.5     # Preetham's clear sky, when no sky pixel is seen
SAMPLE_STRIDE = 5           # "one for every 5 pixels" (§4)


def parse_lines(text, flag: str, count: int | None = None):
    """``x1,y1,x2,y2;x3,y3,x4,y4;...`` -> a tuple of (2, 2) arrays."""
    try:
        parts = [[float(v) for v in p.split(",")] for p in str(text).strip().strip(";").split(";")]
    except ValueError:
        parts = []
    if (not parts or any(len(p) != 4 for p in parts) or not np.all(np.isfinite(parts))
            or (count is not None and len(parts) != count)):
        what = f"{count} lines" if count else "one or more lines"
        raise ParameterError(f"{flag} {text!r}: give {what} as x1,y1,x2,y2;x3,y3,x4,y4 (photo pixels)")
    return tuple(np.asarray(p).reshape(2, 2) for p in parts)


def parse_sun_lines(text):
    """``x1,y1,x2,y2;x3,y3,x4,y4`` -> two (2, 2) arrays (object base->top,
    shadow base->tip)."""
    try:
        return parse_lines(text, "--sun-lines", 2)
    except ParameterError:
        raise ParameterError(f"--sun-lines {text!r}: give two lines as x1,y1,x2,y2;x3,y3,x4,y4 "
                             "(a vertical object base->top; its shadow base->tip)") from None


def sun_step(prep, receiver):
    """Sets ``prep.sun_dir``; returns (record, estimate or None)."""
    req, scene, up = prep.req, prep.scene, prep.plane.normal
    est = None
    if prep.sun_dir is None and req.sun_lines is not None:
        obj, shd = req.sun_lines if not isinstance(req.sun_lines, str) else parse_sun_lines(req.sun_lines)
        scale = prep.scale               # lines are in the photo's pixels; the working image may be smaller
        prep.sun_dir = sun_from_shadow_lines(scene.camera, prep.plane, np.asarray(obj) * scale,
                                             np.asarray(shd) * scale)
        prep.sun_dir_source = "--sun-lines"
    elif prep.sun_dir is None:
        est = estimate_sun_step(prep, receiver)
        rec_sky = combine_with_sky(prep, est, receiver) if req.sky_sun else {"used": False, "why": "--no-sky-sun"}
    if float(prep.sun_dir @ up) <= 0:
        raise ParameterError("the sun direction is below the horizon (sun . ground normal <= 0): "
                             "check --sun-dir/--sun-lines, or give the sun direction")
    rec = {"sun_elevation_deg": float(np.degrees(np.arcsin(np.clip(prep.sun_dir @ up, -1, 1))))}
    if est is not None:
        rec["sun_from_sky"] = rec_sky
    return rec, est


def combine_with_sky(prep, est, receiver, min_sky_pixels: int = 200, sky_weight: float = 0.1):
    """The automatic sun: the shadows' estimate (``est``, the indoor method's
    §3.1.2 estimator) checked against the visible sky. Candidates: the
    shadow estimate (refined and initial), the four suns whose Perez skies
    fit the sky pixels best, 15 degrees apart or more
    (:func:`sunlit.lighting.sky.sun_from_sky`), and each of them refined with
    the shadow edges. Each is scored by how well screen-space visibility
    through the depth map (a height field) explains the sunlit and shadowed
    pixels, minus ``sky_weight`` per doubling of its sky-fit error over the
    best candidate's; the best score wins (without a usable visibility
    score: the sky's best, refined). A real sky that no Perez sky fits well
    (clouds, haze) gives every candidate a similar error and so little say.
    ``sky_weight`` = 0.1 was chosen among 0.05 / 0.1 / 0.2 on the 12 outdoor
    benchmark cases (docs/benchmarks.md), whose skies *are* Perez skies: the
    sky cue is stronger there than on photos. Sets ``prep.sun_dir``; returns
    the record."""
    from sunlit.lighting.sky import sky_fit_error, sun_from_sky
    from sunlit.lighting.sun_estimation import refine_with_edges, visibility_scorer
    scene, up = prep.scene, prep.plane.normal
    dirs, rgb, n_sky = sky_pixels(scene, up, max_pixels=400)
    if n_sky < min_sky_pixels:
        return {"used": False, "why": f"{n_sky} sky pixels (< {min_sky_pixels})"}
    skies, _ = sun_from_sky(dirs, rgb, up, n_candidates=4)
    v_sky = skies[0]
    cands = {"shadows": est.direction, "shadows (initial)": est.initial}
    for i, vs in enumerate(skies):
        cands[f"sky {i + 1}"] = vs
        if est.edges:
            cands[f"sky {i + 1} + shadow edges"] = refine_with_edges(vs, est.edges).direction
    names = list(cands)
    V = np.stack([cands[k] for k in names])
    V = V[:, :] / np.linalg.norm(V, axis=1, keepdims=True)
    sky_err = sky_fit_error(dirs, rgb, up, V)
    vis = None
    if est.regions is not None and scene.depth is not None:
        scorer = visibility_scorer(scene.camera, scene.depth, scene.normal, est.regions, receiver=receiver,
                                   point=prep.plane.point, solid=True)
        vis = scorer(V)[0]
    if vis is not None and vis.max() > 0:
        score = vis - sky_weight * np.log2(np.maximum(sky_err, 1e-12) / max(float(sky_err.min()), 1e-12))
        pick = int(np.argmax(score))
    else:
        pick = names.index("sky 1 + shadow edges" if "sky 1 + shadow edges" in cands else "sky 1")
    prep.sun_dir = V[pick]
    prep.sun_dir_source = f"{est.initial_source}; checked against the sky: {names[pick]}"
    return {"used": True, "sky_pixels": n_sky, "sky_direction": v_sky.tolist(), "choice": names[pick],
            "candidates": {k: {"direction": V[i].tolist(), "sky_fit_error": float(sky_err[i]),
                               "visibility_score": None if vis is None else float(vis[i])}
                           for i, k in enumerate(names)}}


def matte_step(req, scene, sun_dir, receiver):
    """``s_sun`` (H, W) and where it came from."""
    h, w = scene.height, scene.width
    if (req.sun_scribbles is None) != (req.shadow_scribbles is None):
        raise ParameterError("give both --sun-scribbles and --shadow-scribbles (sunlit and shadowed pixels)")
    if req.sun_scribbles is not None:
        sun = _scribbles(req.sun_scribbles, scene, "--sun-scribbles")
        shadow = _scribbles(req.shadow_scribbles, scene, "--shadow-scribbles")
        return shadow_matte(scene.image, trimap_from_scribbles(sun, shadow)), "scribbles (closed-form matting)"
    if scene.path is not None and (scene.path / "shading_sun.exr").exists() and "sun_irradiance" in scene.lighting:
        return (sun_visibility_matte(scene, sun_dir, scene.lighting["sun_irradiance"]),
                "shading_sun.exr / (sun_irradiance n.l / pi)")
    labels = np.where(receiver, 0, -1).astype(np.int32) if receiver is not None else None
    tri = auto_trimap(scene.image, labels)
    if tri is None:
        print("sunlit: warning: no sunlit/shadowed ground found for the automatic shadow matte; "
              "the ground is taken as fully sunlit (give --sun-scribbles/--shadow-scribbles)",
              file=sys.stderr)
        return np.ones((h, w), np.float32), "none found (all sunlit)"
    return shadow_matte(scene.image, tri), "automatic trimap (closed-form matting)"


def _scribbles(path, scene, flag):
    if not path or not Path(path).is_file():
        raise InputFileError(f"{flag} {path}: no such file")
    img_shape = scene.image.shape
    try:
        return read_scribbles(path, img_shape)
    except InputFileError:
        from sunlit.io.images import read_image
        m = read_image(path, linear=False).max(axis=2) > 0.5     # drawn on the full-size photo
        return cv2.resize(m.astype(np.uint8), (img_shape[1], img_shape[0]),
                          interpolation=cv2.INTER_NEAREST) > 0


def shadow_free(image, matte, region):
    """The photo with the shadows lifted: ``I r / (1 + (r - 1) s_sun)`` with
    ``r`` the per-channel sunlit/shadowed ratio across the matte's edges
    (:func:`sunlit.lighting.decomposition.sun_ratio`); None without an edge."""
    from sunlit.lighting.decomposition import sun_ratio
    r = sun_ratio(image, matte, region=region)
    if r is None:
        return None
    s = np.clip(matte, 0, 1)[..., None]
    return image[..., :3] * r / (1.0 + (r - 1.0) * s)


def material_step(req, scene, receiver, matte=None, albedo_estimated: bool = False, max_k: int = 4):
    """Material labels (H, W; -1 = not a sample) and their source."""
    if req.material_strokes is not None:
        from sunlit.io.images import read_image
        if not Path(req.material_strokes).is_file():
            raise InputFileError(f"--material-strokes {req.material_strokes}: no such file")
        img = read_image(req.material_strokes, linear=False)
        img = cv2.resize(img, (scene.width, scene.height), interpolation=cv2.INTER_NEAREST)
        q = np.round(np.clip(img[..., :3], 0, 1) * 15).astype(np.int32)
        key = q[..., 0] * 256 + q[..., 1] * 16 + q[..., 2]
        key[img[..., :3].max(axis=2) <= 0.5 / 15] = -1
        keys = [k for k in np.unique(key) if k >= 0 and (key == k).sum() >= 20]
        if not keys:
            raise ParameterError(f"--material-strokes {req.material_strokes}: no strokes found (draw each "
                                 "material in its own colour on black)")
        labels = np.full(key.shape, -1, np.int32)
        for i, k in enumerate(keys):
            labels[key == k] = i
        return labels, "--material-strokes"
    if receiver is None or receiver.sum() < 50:
        raise ParameterError("no material strokes and no ground to group by: give --material-strokes "
                             "IMAGE (one colour per material, over lit and shadowed pixels)")
    if scene.albedo is not None and not albedo_estimated:
        a, source = scene.albedo[receiver], "albedo.exr"
    else:
        free = shadow_free(scene.image, matte, receiver)
        if free is None:
            raise ParameterError("no material strokes, no albedo.exr, and no sun/shadow edge to remove the "
                                 "shadows with: give --material-strokes IMAGE (one colour per material)")
        a, source = free[receiver], "the shadow-free photo"
    a = np.log(np.maximum(a, 1e-3)).astype(np.float32)
    best = None
    for k in range(1, max_k + 1):
        if len(a) < 10 * k:
            break
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
        cv2.setRNGSeed(0)
        compact, lab, _ = cv2.kmeans(a, k, None, crit, 3, cv2.KMEANS_PP_CENTERS)
        # another cluster only when it explains a quarter of what is left
        if best is not None and compact > 0.75 * best[0]:
            break
        best = (compact, lab.ravel())
    labels = np.full(receiver.shape, -1, np.int32)
    labels[receiver] = best[1]
    return labels, f"k-means of {source} on the ground ({int(best[1].max()) + 1} materials)"


def sky_pixels(scene, up, max_pixels: int = 4000):
    """(directions, RGB) of pixels that show the sky: no depth, above the
    horizon, not saturated, bluer than red (the sky colour constraint)."""
    rays = scene.camera.pixel_rays()
    rays = rays / np.linalg.norm(rays, axis=2, keepdims=True)
    d = scene.depth[..., 0] if scene.depth is not None and scene.depth.ndim == 3 else scene.depth
    unknown = np.ones(rays.shape[:2], bool) if d is None else ~(np.isfinite(d) & (d > 0))
    I = scene.image[..., :3]
    m = unknown & (rays @ up > 0.02) & (I.max(axis=2) < 0.98 if scene.image_path is not None and
                                        scene.image_path.suffix.lower() != ".exr" else True)
    m &= (I[..., 2] >= I[..., 0]) & (luminance(I) > 1e-4)
    m = cv2.erode(m.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0   # not the skyline's mixed pixels
    idx = np.flatnonzero(m)
    if len(idx) > max_pixels:
        idx = idx[np.linspace(0, len(idx) - 1, max_pixels).astype(int)]
    return rays.reshape(-1, 3)[idx], I.reshape(-1, 3)[idx].astype(np.float64), int(m.sum())


def surroundings_step(scene, plane, width: int = 64):
    """``E_obj``'s envmap: the reprojected photo below the horizon, 0 above."""
    env, info = envmap_from_photo(scene.camera, scene.depth, scene.image, plane.point, plane.normal,
                                  width=width)
    above = equirect_directions(width, width // 2) @ plane.normal > 0
    env[above] = 0.0
    return env, info


def sample_pixels(labels, matte=None, stride: int = SAMPLE_STRIDE, max_samples: int = 4000):
    """Every ``stride``-th labelled pixel (flat indices), at most ``max_samples``:
    half from the sunlit and half from the shadowed pixels when ``matte`` is
    given (a pole's shadow is under 1% of the ground)."""
    idx = np.flatnonzero(labels.ravel() >= 0)[::stride]
    if matte is None:
        groups = [idx]
    else:
        s = np.asarray(matte).reshape(-1)[idx]
        groups = [idx[s >= 0.5], idx[s < 0.5]]
    out = []
    for g in groups:
        cap = max_samples // len(groups)
        out.append(g[np.linspace(0, len(g) - 1, cap).astype(int)] if len(g) > cap else g)
    return np.sort(np.concatenate(out))


def solve_step(req, scene, plane, sun_dir, matte, labels, E_env, sky_occlusion: bool = True):
    """Eq. 14 with the sky fitted to the sky pixels first; returns
    (DiffuseSolve, turbidity, record)."""
    up = plane.normal
    idx = sample_pixels(labels, matte)
    if len(idx) < 10:
        raise ParameterError("too few material samples on known geometry: draw --material-strokes "
                             "over lit and shadowed parts of the same materials")
    n = scene.normal.reshape(-1, 3)[idx].astype(np.float64)
    I = scene.image[..., :3].reshape(-1, 3)[idx]
    dirs, I_sky, n_sky = sky_pixels(scene, up)
    if len(dirs) >= 20:
        T, sky_fixed, sky_rms, _ = fit_turbidity(I_sky, dirs, sun_dir, up)
        bound = 1.0 if req.min_inv_rho is None else req.min_inv_rho
    else:
        T, sky_rms, sky_fixed = DEFAULT_TURBIDITY, None, None
        bound = 5.0 if req.min_inv_rho is None else req.min_inv_rho
    P_sky = sky_shading(sun_dir, up, n, turbidity=T)
    vis = None
    if sky_occlusion and scene.depth is not None:
        from sunlit.geometry.screen_space import DepthField
        # a height field: whatever the photo shows is solid behind it (walls,
        # fences and trunks stand on the ground); with the thin shells the
        # sun search uses, rays slipped behind walls (shadowed ground saw 96%
        # of the sky beside a wall where the truth is ~70%; 75% like this)
        field = DepthField(scene.camera, scene.depth, max_width=256, thickness_rel=1e3, thickness_abs=1e3)
        d2 = scene.depth[..., 0] if scene.depth.ndim == 3 else scene.depth
        pts = scene.camera.points_from_depth(d2).reshape(-1, 3)[idx]
        vis = visible_sky_fraction(field, pts, n, sun_dir, up, turbidity=T)
        P_sky = P_sky * vis
    P_sun = matte.reshape(-1)[idx] * np.maximum(n @ sun_dir, 0.0) / np.pi
    E_obj = obj_shading(E_env, n)
    k = labels.reshape(-1)[idx]
    Ia, Psa, Pka, Ea, ka, lit, _ = aggregate_samples(I, P_sun, P_sky, E_obj, k, matte.reshape(-1)[idx], n)
    both = [m for m in np.unique(ka) if lit[ka == m].any() and (~lit[ka == m]).any()]
    if not both:
        raise ParameterError("the illumination solve needs sunlit and shadowed pixels of the same "
                             "material: check the shadow matte, or draw --material-strokes over both")
    sol = solve_diffuse(Ia, Psa, Pka, Ea, ka, min_inv_rho=bound, weights=balanced_weights(Psa, ka),
                        sky_fixed=sky_fixed)
    if not (luminance(sol.sun) > 0):
        raise ParameterError("the illumination solve found no sunlight: the samples need both sunlit "
                             "and shadowed pixels (check the shadow matte / scribbles)")
    rec = {"samples": int(len(idx)), "sample_bins": int(len(ka)), "sky_pixels": n_sky,
           "sky_zenith_source": "fit to the sky pixels" if sky_fixed is not None else "Eq. 14 (no sky seen)",
           "turbidity": T, "turbidity_source": "fit to the sky pixels" if sky_rms is not None else "default (no sky seen)",
           "sky_fit_rel_rms": sky_rms, "min_inv_rho": bound,
           "visible_sky_mean": None if vis is None else float(vis.mean()),
           "sun_irradiance": sol.sun.tolist(), "sky_zenith_radiance": sol.sky.tolist(),
           "albedo_per_material": sol.albedo.tolist(), "solve_rms": sol.rms,
           "ground_sun_sky_ratio": ground_ratio(sol.sun, sol.sky, sun_dir, up, T)}
    return sol, T, rec


def obj_shading(E_env, normals):
    """``E_p^obj / pi`` (Eq. 10) through the nine SH coefficients of the
    surroundings' envmap, as the paper does for both environment terms."""
    return irradiance_sh(project_envmap_sh(E_env), np.asarray(normals, np.float64)) / np.pi


def specular_step(scene, plane, sun_dir, matte, labels, E_env, sol, turbidity, sky_fixed: bool,
                  max_side: int = 340, alpha: float | None = None):
    """§2.3.1's specular case on the strokes' bounding box (at most
    ``max_side`` pixels a side): the alternation of Eqs. 15-16
    (:func:`sunlit.lighting.specular.refine_specular`) from the diffuse
    solution, ``rho0`` each material's albedo. Returns (result, record)."""
    from sunlit.io.images import linear_to_srgb
    from sunlit.lighting.specular import DEFAULT_ALPHA, refine_specular
    alpha = DEFAULT_ALPHA if alpha is None else float(alpha)
    rows, cols = np.nonzero(labels >= 0)
    r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    f = min(1.0, max_side / max(r1 - r0, c1 - c0))
    size = (max(2, int(round((c1 - c0) * f))), max(2, int(round((r1 - r0) * f))))

    def crop(a, interp=cv2.INTER_AREA):
        return cv2.resize(np.ascontiguousarray(a[r0:r1, c0:c1]).astype(np.float32), size, interpolation=interp)
    I = crop(scene.image[..., :3]).astype(np.float64)
    lab = crop(labels.astype(np.float32), cv2.INTER_NEAREST).astype(np.int64)
    n = crop(scene.normal, cv2.INTER_NEAREST).astype(np.float64)
    d2 = scene.depth[..., 0] if scene.depth.ndim == 3 else scene.depth
    pts = crop(scene.camera.points_from_depth(d2), cv2.INTER_NEAREST).astype(np.float64)
    s_sun = crop(matte).astype(np.float64)
    view = -pts / np.maximum(np.linalg.norm(pts, axis=-1, keepdims=True), 1e-9)
    hv = view + sun_dir
    hv /= np.maximum(np.linalg.norm(hv, axis=-1, keepdims=True), 1e-9)
    nn = n.reshape(-1, 3)
    cos_l = np.maximum(nn @ sun_dir, 0).reshape(lab.shape)
    cos_h = np.maximum(np.einsum("ij,ij->i", nn, hv.reshape(-1, 3)), 0).reshape(lab.shape)
    P_sky = sky_shading(sun_dir, plane.normal, nn, turbidity=turbidity).reshape(lab.shape)
    E = obj_shading(E_env, nn).reshape(lab.shape + (3,))
    row = np.searchsorted(sol.labels, lab)
    row = np.clip(row, 0, len(sol.labels) - 1)
    mask = (lab >= 0) & (sol.labels[row] == lab)          # materials the diffuse solve had samples of
    rho0 = np.where(mask[..., None], sol.albedo[row], 0.5)
    luma = linear_to_srgb(np.clip(luminance(I), 0, 1))
    res = refine_specular(I, s_sun, cos_l, cos_h, P_sky, E, sol.sun, sol.sky, mask, rho0, luma, alpha=alpha,
                          sky_fixed=sky_fixed)
    rec = {"window": [int(c0), int(r0), int(c1), int(r1)], "window_size": list(size), "alpha": alpha,
           "iterations": res.iterations, "seconds_per_iteration": res.seconds_per_iteration,
           "sun_diffuse": np.asarray(sol.sun).tolist(), "sun_specular": res.sun.tolist(),
           "k_median": np.median(res.k[mask], axis=0).tolist()}
    return res, rec


def specular_update(scene, plane, sun_dir, matte, labels, E_env, sol, turbidity, solve_rec, alpha=None):
    """``--specular``: :func:`specular_step` after the diffuse solve; updates
    ``sol`` and the solve's record in place and returns the step's record."""
    res, rec = specular_step(scene, plane, sun_dir, matte, labels, E_env, sol, turbidity,
                             sky_fixed=solve_rec["sky_zenith_source"].startswith("fit"), alpha=alpha)
    sol.sun, sol.sky = res.sun, res.sky
    solve_rec.update({"sun_irradiance": res.sun.tolist(), "sky_zenith_radiance": res.sky.tolist(),
                      "ground_sun_sky_ratio": ground_ratio(res.sun, res.sky, sun_dir, plane.normal, turbidity)})
    return rec


def ground_ratio(L_sun, L_sky, sun_dir, up, turbidity):
    """Sun / sky irradiance on the open ground, in luminance."""
    E_sun = luminance(np.asarray(L_sun)) * max(float(sun_dir @ up), 0.0)
    E_sky = np.pi * float(sky_shading(sun_dir, up, up[None], turbidity=turbidity)[0])
    return float(E_sun / max(luminance(np.asarray(L_sky)) * E_sky, 1e-12))


def hdr_envmap(sun_dir, up, L_sky, turbidity, E_env, width: int = 256):
    """Fig. 4: ``L_z F`` above the horizon, the surroundings below (no sun disk)."""
    from sunlit.lighting.envmap import resample_envmap
    from sunlit.lighting.sky import sky_envmap
    sky = sky_envmap(sun_dir, up, L_sky, turbidity=turbidity, width=width)
    below = equirect_directions(width, width // 2) @ up <= 0
    ground = resample_envmap(E_env, width, width // 2)
    return np.where(below[..., None], ground, sky).astype(np.float32)


def model_shading(scene, matte, sun_dir, L_sun, L_sky, turbidity, E_env, up):
    """Eq. 11's diffuse shading per pixel (known normals): the plane's albedo
    is the photo divided by it."""
    n = scene.normal.reshape(-1, 3).astype(np.float64)
    ok = np.linalg.norm(n, axis=1) > 0.5
    S = np.zeros((len(n), 3))
    nn = n[ok]
    S_sun = (matte.reshape(-1)[ok] * np.maximum(nn @ sun_dir, 0))[:, None] * np.asarray(L_sun) / np.pi
    P = sky_shading(sun_dir, up, nn, turbidity=turbidity)
    S[ok] = S_sun + P[:, None] * np.asarray(L_sky) + obj_shading(E_env, nn)
    return S.reshape(scene.image.shape[:2] + (3,)).astype(np.float32)


@dataclass
class OutdoorLighting:
    """What the estimation steps found: enough to light and composite any object."""

    sun_dir: np.ndarray
    matte: np.ndarray               # s_sun = M_S^img (H, W)
    envmap: np.ndarray              # HDR environment without the sun (Fig. 4)
    sun_irradiance: np.ndarray      # L_sun (RGB)
    surroundings: np.ndarray        # E_obj's envmap
    turbidity: float
    solve: object                   # DiffuseSolve or None
    record: dict
    sun_estimate: object = None     # SunEstimate when the direction was estimated


def estimate_lighting(prep, solve: bool = True) -> OutdoorLighting:
    """Steps 2-7 on a prepared scene (the sun direction is set on ``prep``).
    ``solve`` False skips Eq. 14 when the folder gives the lighting (the
    animation's frames)."""
    req, scene, plane, timer = prep.req, prep.scene, prep.plane, prep.timer
    up = plane.normal
    receiver = receiver_pixels(scene, plane)
    with timer.stage("sun"):
        sun_rec, est = sun_step(prep, receiver)
        v = prep.sun_dir
    with timer.stage("matte"):
        matte, matte_source = matte_step(req, scene, v, receiver)
    with timer.stage("surroundings"):
        E_env, env_info = surroundings_step(scene, plane)
    with timer.stage("solve"):
        solve_rec, sol, T = {}, None, DEFAULT_TURBIDITY
        given_light = scene.envmap is not None and "sun_irradiance" in scene.lighting
        if solve or not given_light:
            try:
                labels, mat_source = material_step(req, scene, receiver, matte,
                                                   albedo_estimated=albedo_estimated(prep))
                sol, T, solve_rec = solve_step(req, scene, plane, v, matte, labels, E_env)
                solve_rec["materials_source"] = mat_source
                if req.specular:
                    solve_rec["specular"] = specular_update(scene, plane, v, matte, labels, E_env, sol, T,
                                                            solve_rec, req.specular_exponent)
            except ParameterError as exc:
                if not given_light:
                    raise
                solve_rec = {"skipped": f"{exc}; the given lighting is used"}
        else:
            solve_rec = {"skipped": "the given lighting is used"}
    with timer.stage("envmap"):
        if given_light:
            env, L_sun = scene.envmap, np.asarray(scene.lighting["sun_irradiance"], np.float64)
            light_source = "envmap.exr + lighting.json sun_irradiance"
        else:
            env, L_sun = hdr_envmap(v, up, sol.sky, T, E_env), sol.sun
            light_source = "solved: Perez sky + sun + surroundings"
    record = {**sun_rec, "shadow_matte_source": matte_source, "lighting_source": light_source,
              "sun_irradiance_used": [float(x) for x in L_sun], "solve": solve_rec,
              "surroundings": env_info, "mode": "given" if given_light and est is None else "estimated"}
    return OutdoorLighting(v, matte, env, L_sun, E_env, T, sol, record, est)


def albedo_estimated(prep) -> bool:
    """Whether the scene's albedo came from the photo-only decomposition."""
    return bool(prep.estimated and "albedo" in prep.estimated.get("estimated", []))


def light_scene(prep, light: OutdoorLighting):
    """Fill the scene's plane albedo and direct sun shading from the estimate
    (in place): an estimated albedo is replaced by the photo over Eq. 11's
    shading, and ``shading_sun = s_sun L_sun (n.l) / pi``."""
    scene, v = prep.scene, light.sun_dir
    if light.solve is not None and (scene.albedo is None or albedo_estimated(prep)):
        S = model_shading(scene, light.matte, v, light.sun_irradiance, light.solve.sky, light.turbidity,
                          light.surroundings, prep.plane.normal)
        scene.albedo = np.clip(scene.image / np.maximum(S, 1e-4), 0, 1).astype(np.float32)
        scene.albedo[S.max(axis=2) <= 1e-4] = 0.5
    ny = scene.normal.reshape(-1, 3) @ v
    S_sun = (light.matte.reshape(-1) * np.maximum(ny, 0.0))[:, None] * light.sun_irradiance / np.pi
    scene.shading_sun = S_sun.reshape(scene.image.shape[:2] + (3,)).astype(np.float32)


def render_and_composite(prep, light: OutdoorLighting, render):
    """Step 8: one sunlight-map render (shadow catcher) or the two texture
    renders (Eqs. 17-19); returns (image, visible, record)."""
    from sunlit.pipelines.projective import plane_albedo
    req, scene, plane, timer, v = prep.req, prep.scene, prep.plane, prep.timer, light.sun_dir
    with timer.stage("sunlight_map"):
        light_scene(prep, light)
        albedo, albedo_source = plane_albedo(scene)
        S_env_o = shading_from_envmap(light.envmap, plane.normal[None])[0]
        slm = None
        if req.shadows == "sunlight_map":
            slm, _ = build_sunlight_map(scene, plane, v, prep.corners, S_env_o)
    sun = Sun(direction=v, irradiance=tuple(float(x) for x in light.sun_irradiance),
              angle_deg=scene.lighting.get("sun_angle_deg", 0.53))
    desc = Scene(camera=scene.camera,
                 objects=[SceneObject(mesh_path=req.mesh, transform=prep.object_to_camera, material=req.material)],
                 plane=ProxyPlane(point=plane.point, normal=plane.normal, albedo=albedo,
                                  shadow_catcher=slm is not None,
                                  radiance=scene.image if req.plane_reflects_photo else None),
                 envmap=Envmap(light.envmap), sunlight_map=slm, sun=None if slm is not None else sun,
                 settings=RenderSettings(samples=req.samples, seed=req.seed, denoise=req.denoise,
                                         threads=req.threads))
    with timer.stage("render"):
        if slm is not None:
            result = render(desc, progress=req.progress)
            renders, timings = result.path_traced_renders, result.timings
        else:
            A = render(desc, progress=req.progress, light_groups=True)
            desc.objects = []
            B = render(desc, progress=req.progress, light_groups=True)
            renders, timings = 2, {"with_object": A.timings, "without_object": B.timings}
    with timer.stage("composite"):
        if slm is not None:
            image, visible = ins.composite(scene, result, plane)
        else:
            image, visible = texture_composite(scene, plane, v, light.matte, A, B)
    return image, visible, {"shading_env_o": np.asarray(S_env_o).tolist(), "plane_albedo_source": albedo_source,
                            "shadows": req.shadows, "path_traced_renders": renders, "render_timings": timings}


def check_request(req):
    if req.shadows not in ("sunlight_map", "texture"):
        raise ParameterError(f"--shadows must be sunlight_map or texture, got {req.shadows!r}")
    if req.min_inv_rho is not None and not req.min_inv_rho >= 1:
        raise ParameterError(f"--min-inv-rho must be >= 1 (an albedo is at most 1), got {req.min_inv_rho}")
    if req.layout is None:
        req.layout = "ground"
    if req.sun_lines is not None and isinstance(req.sun_lines, str):
        req.sun_lines = parse_sun_lines(req.sun_lines)
    if req.wall_lines is not None and isinstance(req.wall_lines, str):
        req.wall_lines = parse_lines(req.wall_lines, "--wall-lines")


def insert(req: ins.InsertRequest, render=None) -> dict:
    """Run the outdoor insertion; returns the JSON record (also written, with
    OUT.envmap.exr, the HDR environment, and OUT.matte.png, the shadow matte)."""
    from sunlit import render as render_mod
    render = render or render_mod.render_scene
    check_request(req)
    prep = ins.prepare(req, render_mod.mesh_bounds, estimates_lighting=True)
    light = estimate_lighting(prep)
    image, visible, render_rec = render_and_composite(prep, light, render)
    record = ins.base_record(prep, "outdoor")
    if light.sun_estimate is not None:
        record.update(light.sun_estimate.record())
        # the shadows' estimate may have been overruled by the sky check
        record.update({"sun_direction": prep.sun_dir.tolist(), "sun_direction_source": prep.sun_dir_source,
                       "sun_direction_shadows": light.sun_estimate.direction.tolist()})
    record.update({**light.record, **render_rec})
    stem = prep.out_path.with_suffix("")
    with prep.timer.stage("write"):
        from sunlit.io.images import write_exr, write_mask_png
        write_exr(f"{stem}.envmap.exr", light.envmap)          # Fig. 4's HDR environment (no sun disk)
        write_mask_png(f"{stem}.matte.png", light.matte)       # M_S^img: 0 shadow, 1 sunlit
    record["extra_outputs"] = {"envmap": f"{stem.name}.envmap.exr", "shadow_matte": f"{stem.name}.matte.png"}
    return ins.finish(prep, image, visible, record)


__all__ = ["OutdoorLighting", "parse_lines", "parse_sun_lines", "sun_step", "matte_step", "material_step", "sky_pixels",
           "surroundings_step", "sample_pixels", "solve_step", "ground_ratio", "hdr_envmap", "model_shading",
           "estimate_lighting", "albedo_estimated", "light_scene", "render_and_composite", "check_request", "insert"]
