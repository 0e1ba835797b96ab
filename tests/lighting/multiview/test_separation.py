"""§7.2's light source separation and the shadow-boundary inpainting (multi-view paper): a flat ground of
white reflectance under an orange sun and a blue sky with a cast shadow, the true layers given at 30% of
the pixels (the benchmark's views have 37% of their pixels constrained); the sun and sky layers come
back in their own colours, where the total's chromaticity (the split before Eq. 20 was built) is 60%
off the sky in the sun."""
import numpy as np
import pytest

from sunlit.lighting.multiview import separation as sep

SUN = np.array([1.0, 0.62, 0.30])          # orange
SKY = np.array([0.10, 0.16, 0.30])         # blue


def ground(h=72, w=96, seed=0, frac=0.3):
    """The true layers of a white ground, the sky brighter towards the bottom, a band of shadow."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    shadow = (xx - 0.5 * yy > 0.4 * w) & (xx - 0.5 * yy < 0.7 * w)
    sky = SKY * (1 + 0.2 * yy / h)[..., None]
    sun = np.where(shadow[..., None], 0.0, SUN)
    idx = rng.choice(h * w, int(frac * h * w), replace=False)
    return sun + sky, sun, sky, shadow, idx


def rel(a, b, m):
    return np.linalg.norm(a[m] - b[m], axis=-1) / np.linalg.norm(b[m], axis=-1)


def far_from(mask, d):
    """Pixels further than ``d`` pixels from any pixel of ``mask`` (and not in it)."""
    import cv2
    return cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 5) > d


def test_sun_and_sky_take_their_own_colours():
    S, sun, sky, shadow, idx = ground()
    S_sun, S_sky, S_ind = sep.separate(S.astype(np.float32), idx, sun.reshape(-1, 3)[idx], sky.reshape(-1, 3)[idx],
                                       np.zeros((len(idx), 3)), colours=False)
    lit = ~shadow

    def angle(X, Y, m):
        c = (X[m] * Y[m]).sum(-1) / np.linalg.norm(X[m], axis=-1) / np.linalg.norm(Y[m], axis=-1)
        return np.degrees(np.median(np.arccos(np.clip(c, -1, 1))))
    # before: the sky as the total's chromaticity times its share (the exact share, even): 61% off in
    # sun, its colour 36.7 degrees from the sky's
    a = np.linalg.norm(sun, axis=-1) / (np.linalg.norm(sun, axis=-1) + np.linalg.norm(sky, axis=-1))
    old = (1 - a)[..., None] * S
    assert np.median(rel(old, sky, lit)) > 0.55
    # Eq. 20: in shadow the diffuse layer is the total (alpha = 0)
    assert np.median(rel(S_sky, sky, shadow)) < 0.002
    # in sun the sky has the sky's colour (measured 0.04 degrees) and the sun the sun's (3.0 degrees: the
    # sun layer takes its share of the compositing's residual)
    assert angle(S_sky, sky, lit) < 0.5 and angle(S_sun, sun, lit) < 5 and angle(old, sky, lit) > 30
    # its intensity: B = (s_sun + s_diff) C_diff steps up 4.3x at the shadow's edge and Eq. 20's
    # lambda = 0.1 smooths it against the points' w (1 - alpha)^2 = 5e-4 each, so the layers relax over
    # ~20 px from the edge (the paper's 3.2 MP views: ~1% of the width; this 96 px view: most of it).
    # Measured: the sky 23% median over the sunlit pixels, 9.1% beyond 30 px; the sun 7.5% and 3.0%
    assert np.median(rel(S_sky, sky, lit)) < 0.3 and np.median(rel(S_sun, sun, lit)) < 0.1
    far = lit & far_from(shadow, 30)
    assert far.sum() > 1500
    assert np.median(rel(S_sky, sky, far)) < 0.12 and np.median(rel(S_sun, sun, far)) < 0.04
    # the layers sum to the total, non-negative, and nothing is left for a zero indirect
    assert np.allclose(S_sun + S_sky + S_ind, S, atol=1e-6)
    assert S_sun.min() >= 0 and S_sky.min() >= 0 and np.abs(S_ind).max() < 1e-3


def test_smoothing_colours_keeps_the_intensity_off_the_smoothness():
    """Eq. 20 on the total's chromaticity image (``colours=True``): F and B are then the sun's and the
    diffuse light's colours, smooth across the shadow's edge, and the layers are right up to it; also
    where the points' sun visibility is blotchy (0-0.3 in shadow, 0.7-1 in sun, the propagated total
    following it), where the paper's F and B (intensity included) cannot be smooth."""
    import cv2
    S, sun, sky, shadow, idx = ground()
    lit = ~shadow
    rng = np.random.default_rng(5)
    blot = cv2.GaussianBlur(rng.random(shadow.shape), (0, 0), 4)
    blot = (blot - blot.min()) / (blot.max() - blot.min())
    for noise, lit_tol, lit_paper in ((0.0, 0.03, 0.2), (0.3, 0.02, 0.2)):
        v = np.where(shadow, noise * blot, 1 - noise * blot)
        sun_v = v[..., None] * SUN
        Sv = sun_v + sky
        args = (Sv.astype(np.float32), idx, sun_v.reshape(-1, 3)[idx], sky.reshape(-1, 3)[idx],
                np.zeros((len(idx), 3)))
        S_sun, S_sky, _ = sep.separate(*args, colours=True)
        # measured: the sky 1.9% / 0.7% off in sun, the sun 0.6% / 0.3%; the paper's F and B 23% / 23%
        assert np.median(rel(S_sky, sky, lit)) < lit_tol and np.median(rel(S_sun, sun_v, lit)) < 0.01
        assert np.median(rel(S_sky, sky, shadow)) < 0.02                # measured 0.0% / 1.0% (paper's 56%)
        _, P_sky, _ = sep.separate(*args, colours=False)
        assert np.median(rel(P_sky, sky, lit)) > lit_paper


def test_eq20_is_minimised_with_the_papers_weights():
    """The F and B of :func:`solve_foreground_background` (defaults) zero the gradient of Eq. 20's energy
    written out here with lambda = 0.1 and w = 0.01 (forward differences by np.diff); the same energy with
    lambda = 1 is not minimised by them."""
    S, sun, sky, shadow, idx = ground(h=24, w=32, frac=0.3)
    rng = np.random.default_rng(3)
    alpha = np.clip(np.linalg.norm(sun, axis=-1) / (np.linalg.norm(sun, axis=-1) + np.linalg.norm(sky, axis=-1))
                    + 0.05 * rng.standard_normal(S.shape[:2]), 0, 1)
    fg, bg = sun.reshape(-1, 3)[idx], sky.reshape(-1, 3)[idx]
    F, B = sep.solve_foreground_background(S, alpha, idx, fg, bg)

    def grad(lam, w):
        a = alpha[..., None]
        r = S - (a * F + (1 - a) * B)
        gF, gB = -2 * a * r, -2 * (1 - a) * r
        for X, g in ((F, gF), (B, gB)):
            for ax in (0, 1):
                d = np.diff(X, axis=ax)
                pad = [(0, 0)] * 3
                pad[ax] = (1, 0)
                g -= 2 * lam * np.diff(np.pad(d, pad), axis=ax, append=0)
        P = np.zeros(S.shape[:2]).ravel()
        P[np.unique(idx)] = 1
        P = P.reshape(S.shape[:2])[..., None]
        gF += 2 * w * P * a * (a * F - sun)
        gB += 2 * w * P * (1 - a) * ((1 - a) * B - sky)
        return np.abs(np.concatenate([gF.ravel(), gB.ravel()])).max()
    assert grad(0.1, 0.01) < 1e-5                  # CG to a relative residual of 1e-6
    assert grad(1.0, 0.01) > 1e-3 and grad(0.1, 0.1) > 1e-3
    assert sep.LAMBDA == 0.1 and sep.W_POINTS == 0.01


def test_harmonic_fill_is_exact_on_a_ramp():
    yy, xx = np.mgrid[0:20, 0:30].astype(float)
    ramp = np.stack([0.1 * xx + 0.05 * yy, 1 - 0.02 * xx, 0.3 + 0 * xx], -1)
    hole = np.zeros((20, 30), bool)
    hole[5:12, 8:20] = True
    broken = np.where(hole[..., None], 7.0, ramp)
    assert np.abs(sep.harmonic_fill(broken, hole) - ramp).max() < 1e-9


def test_shadow_boundaries_are_inpainted_and_creases_kept():
    """A floor (normal up) and a wall (normal sideways) meeting at column 60; the floor has a cast shadow
    edge at column 30, the wall is in attached shadow (a sun edge on the crease). The sky layer carries a
    residual bump on the cast shadow's edge, as the paper's Fig. 8; the inpainting finds that edge and not
    the crease, the sky there comes back to the truth and the layers still multiply back to the photo."""
    h, w = 40, 90
    yy, xx = np.mgrid[0:h, 0:w]
    wall = xx >= 60
    N = np.where(wall[..., None], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    sun = np.where(((xx >= 30) & ~wall)[..., None], SUN, 0.0)
    sky = np.where(wall[..., None], 0.5, 1.0) * SKY * (1 + 0.01 * xx)[..., None]   # the wall sees half the sky
    R = np.where(wall[..., None], [0.3, 0.5, 0.4], [0.6, 0.6, 0.6])
    I = R * (sun + sky)
    bump = np.exp(-((xx - 29.5) ** 2) / 0.5)[..., None] * 0.3 * SKY            # the residual border
    S_sky = sky + bump
    S_sun = np.maximum(sun - bump, 0)
    S = S_sun + S_sky
    hole = sep.shadow_boundaries(S_sun, N)
    assert hole[:, 29:32].mean() > 0.9                        # the cast shadow's edge and its neighbours
    assert not hole[:, 55:].any()                             # not the crease where the wall is unlit
    S2, sun2, sky2, ind2, _ = sep.inpaint_shadow_boundaries(I, S, S_sun, S_sky, np.zeros_like(S), N)
    assert np.abs(S_sky - sky).max() > 0.08 * SKY.max()       # before
    assert np.abs(sky2 - sky)[:, 20:40].max() < 0.03 * SKY.max()
    assert np.abs(sun2 - sun)[:, 20:40].max() < 0.03 * SUN.max()       # the sun keeps its sharp edge
    assert np.allclose(I / S2 * (sun2 + sky2 + ind2), I, rtol=1e-5)
    assert sun2.min() >= 0


@pytest.mark.parametrize("with_normals", [False, True])
def test_light_layers_sum_to_the_total(with_normals):
    S, sun, sky, shadow, idx = ground(h=32, w=40)
    I = 0.5 * S
    normals = np.tile([0.0, 0.0, 1.0], (len(idx), 1)) if with_normals else None
    S2, S_sun, S_sky, S_ind = sep.light_layers(I, S.astype(np.float32), idx, sun.reshape(-1, 3)[idx],
                                               sky.reshape(-1, 3)[idx], np.zeros((len(idx), 3)), normals)
    assert np.allclose(S_sun + S_sky + S_ind, S2, rtol=1e-5, atol=1e-6)
    assert np.allclose(I / S2 * (S_sun + S_sky + S_ind), I, rtol=1e-5)


def test_a_view_solved_small_keeps_the_lights_colours_at_full_size():
    """``layers_for_view`` on a view over ``max_solve_pixels``: solved at a quarter of the pixels and carried
    back by the guided upsampling, the sun and sky layers keep their own colours (the shares carried per
    channel); a scalar share per pixel would give both the total's colour in the sun (36.7 degrees off the
    sky's, test above)."""
    from types import SimpleNamespace

    from sunlit.geometry.camera import Camera
    from sunlit.pipelines.rich_intrinsics import layers_for_view
    h, w = 72, 96
    S, sun, sky, shadow, idx = ground(h, w, frac=0.5)
    cam = Camera(K=np.array([[80.0, 0, w / 2], [0, 80.0, h / 2], [0, 0, 1]]), width=w, height=h)
    rows, cols = np.divmod(idx, w)
    pts = cam.unproject(np.stack([cols + 0.5, rows + 0.5], 1), np.ones(len(idx)))     # on z = 1, camera = world
    view = SimpleNamespace(image=S.astype(np.float32), camera=cam, world_to_camera=np.eye(4))
    rec = SimpleNamespace(views=[view], points=pts, visibility=np.ones((len(idx), 1), bool))
    flat = lambda a: a.reshape(-1, 3)[idx]
    keep = np.ones(len(idx), bool)
    layers, _ = layers_for_view(view, rec, flat(S), flat(sun), flat(sky), np.zeros((len(idx), 3)), keep,
                                max_solve_pixels=h * w // 4)
    lit = ~shadow & far_from(shadow, 3)

    def angle(X, Y):
        c = (X[lit] * Y[lit]).sum(-1) / np.linalg.norm(X[lit], axis=-1) / np.linalg.norm(Y[lit], axis=-1)
        return np.degrees(np.median(np.arccos(np.clip(c, -1, 1))))
    assert angle(layers["sky"], sky) < 5 and angle(layers["sun"], sun) < 5
    assert np.allclose(layers["sun"] + layers["sky"] + layers["indirect"], layers["total"], rtol=1e-4, atol=1e-5)


def test_points_whose_total_is_not_the_images_keep_their_shares():
    """The points' layers are scaled to the image at their pixel before Eq. 20 (the diffuse image of the
    second split is a propagated solution, not the points' own sum): points 1.5x too bright give the same
    layers as exact ones; unscaled, the sun layer would be pulled 1.5x over the total and clipped there,
    the sky left nothing (the real capture's indirect layer was 0 on 66% of its pixels that way)."""
    S, sun, sky, shadow, idx = ground()
    flat = lambda a: a.reshape(-1, 3)[idx]
    zero = np.zeros((len(idx), 3))
    exact = sep.separate(S.astype(np.float32), idx, flat(sun), flat(sky), zero)
    bright = sep.separate(S.astype(np.float32), idx, 1.5 * flat(sun), 1.5 * flat(sky), zero)
    for a, b in zip(exact, bright):
        assert np.abs(a - b).max() < 1e-4
    assert np.median(rel(bright[1], sky, ~shadow)) < 0.1
