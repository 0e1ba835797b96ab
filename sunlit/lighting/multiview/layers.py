"""§7 on one view (multi-view paper): the points' illumination propagated over the view's pixels
(:mod:`sunlit.lighting.multiview.propagation`, §7.1) and split into the sun, sky and indirect layers
(:mod:`sunlit.lighting.multiview.separation`, §7.2); the reflectance is the photo over their sum.
The pipeline's step ``layers_for_view`` (:mod:`sunlit.pipelines.rich_intrinsics`)."""
from __future__ import annotations

import numpy as np

MAX_SOLVE_PIXELS = 300_000          # §7's sparse solves at most this size (layers_for_view)
#: with §6's visibility given to ``layers_for_view``: False (the default) keeps §7.1's S_total and gives
#: §7.2 the sun's share from the visibility at the pixels; True takes the layers (and S_total) from it
#: (:func:`sunlit.lighting.multiview.visibility.lights_at_pixels`). True wins on the foliage benchmark
#: (reflectance 1.03x -> 0.77x the single view's, sun IoU 0.93) but loses on the dev cases' thin poles
#: (reflectance 0.47x -> 0.50x): docs/benchmarks.md, "§6's visibility at the pixels"
TOTAL_FROM_VISIBILITY = False


def layers_for_view(view, rec, S_pts, sun_pts, sky_pts, ind_pts, keep, max_solve_pixels: int = MAX_SOLVE_PIXELS,
                    normals=None, v_pts=None, sun_hat_pts=None, total_from_visibility: bool | None = None):
    """§7 on one view: the propagated S_total and its three components, and the reflectance.

    Views over ``max_solve_pixels`` are solved on the view resized to that many pixels (the camera
    scaled with it, SPEC centres exact) and carried back by the propagation's own local linear model
    (:func:`sunlit.lighting.multiview.propagation.guided_upsample`): S_total guided by the photo, the sun's share
    by S_total and the sky's share of the rest by that rest, as §7.2's matting problems are guided.
    Our choice for speed (the paper solves at full size): the full-size solves took most of a 1.5 MP
    view's time (docs/history.md, "Speed at full resolution"); 300k pixels rather than 500k is 1.9x
    faster at 3.2 MP and scores the same against the truth (docs/benchmarks.md, "Multi-view rich
    intrinsics at 3.2 MP"); the benchmark's 400 x 300 views and the real set's 640 x 427 are solved at
    full size. ``normals`` (the points', world) turn on §7.2's shadow-boundary inpainting.

    ``v_pts`` (§6's visibility) with ``sun_hat_pts`` (§5's unshadowed sun), the points' (N,) and (N, 3):
    §7.2's sun share from the visibility propagated over the photo and the smooth lights spread without
    it (:func:`sunlit.lighting.multiview.visibility.lights_at_pixels`, whose docstring says why it
    departs from §7.2), or, with :data:`TOTAL_FROM_VISIBILITY`, the layers themselves from there (then
    §7.2's inpainting); without them §7.1-§7.2 as the paper writes them. ``total_from_visibility``:
    :data:`TOTAL_FROM_VISIBILITY` unless given."""
    import cv2

    from sunlit.lighting.multiview.propagation import (
        constraint_pixels,
        guided_upsample,
        photo_solver,
        propagate_illumination,
    )
    from sunlit.lighting.multiview.separation import light_layers
    j = rec.views.index(view)
    vis = rec.visibility[:, j] & keep
    img = view.image
    H, W = img.shape[:2]
    f = min(1.0, float(np.sqrt(max_solve_pixels / (H * W))))
    cam, small = view.camera, img
    if f < 1.0:
        cam = view.camera.scaled(f)
        small = cv2.resize(np.asarray(img, np.float32), (cam.width, cam.height), interpolation=cv2.INTER_AREA)
    idx, which = constraint_pixels(cam, view.world_to_camera, rec.points, vis)
    solver = photo_solver(small, idx)         # set up once: S_total and the normals share the matrix
    lights = None
    if v_pts is not None and sun_hat_pts is not None:                  # §6's visibility at the pixels
        from sunlit.lighting.multiview.visibility import lights_at_pixels, sun_share_at_pixels
        lights = lights_at_pixels(small, idx, np.asarray(v_pts)[which], np.asarray(sun_hat_pts)[which],
                                  sky_pts[which], ind_pts[which])
    if lights is not None and (TOTAL_FROM_VISIBILITY if total_from_visibility is None else total_from_visibility):
        from sunlit.lighting.multiview.separation import inpaint_shadow_boundaries, propagate_normals
        S_sun, S_sky, S_ind = lights
        S = np.clip(S_sun + S_sky + S_ind, 1e-6, None)
        if normals is not None:
            S, S_sun, S_sky, S_ind, _ = inpaint_shadow_boundaries(small, S, S_sun, S_sky, S_ind,
                                                                   propagate_normals(small, idx, normals[which],
                                                                                     solver))
    else:
        S = propagate_illumination(small, idx, S_pts[which], solver=solver)                             # §7.1
        S, S_sun, S_sky, S_ind = light_layers(small, S, idx, sun_pts[which], sky_pts[which], ind_pts[which],
                                              None if normals is None else normals[which], solver,
                                              sun_alpha=None if lights is None else sun_share_at_pixels(lights))
    if f < 1.0:     # the shares per channel, so the lights keep §7.2's colours at full size
        a = S_sun / np.maximum(S, 1e-9)
        diff = S_sky + S_ind
        b = S_sky / np.maximum(diff, 1e-9)
        S_low = S
        S = np.clip(guided_upsample(small, S_low, img), 1e-6, None)          # the three channels, one guide
        A = np.clip(guided_upsample(S_low, a, S), 0, 1)
        D = (1 - A) * S
        Bf = np.clip(guided_upsample(diff, b, D), 0, 1)
        S_sun, S_sky, S_ind = (A * S).astype(np.float32), (Bf * D).astype(np.float32), ((1 - Bf) * D).astype(np.float32)
        S = S.astype(np.float32)
    R = (img / np.maximum(S, 1e-6)).astype(np.float32)
    return {"reflectance": R, "sun": S_sun, "sky": S_sky, "indirect": S_ind, "total": S}, int(len(np.unique(idx)))


__all__ = ["MAX_SOLVE_PIXELS", "TOTAL_FROM_VISIBILITY", "layers_for_view"]
