"""§6's visibility carried to the pixels (:func:`sunlit.lighting.multiview.visibility.sun_share_at_pixels`,
``layers_for_view(v_pts=..., sun_hat_pts=...)``): a brick wall (its reflectance textured brick by brick, in
intensity and colour) in the sun, crossed by the shadow of a caster no proxy holds (a disc and a thin
pole's band: the points' §6 visibility says 0 there), the points on a fifth of the pixels with the
unshadowed sun scattered by 10% (the PCA normals' noise). The shadow must end up in the sun layer and the
bricks in the reflectance."""
from types import SimpleNamespace

import numpy as np

from sunlit.lighting.multiview.visibility import pixel_visibility, smooth_at_pixels

SUN = np.array([1.0, 0.9, 0.75])
DIFF = np.array([0.20, 0.24, 0.32])


def wall(h=60, w=80, seed=1, frac=0.2):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    row = yy // 6
    brick = row * 7 + (xx + 5 * (row % 2)) // 12
    nb = brick.max() + 1
    R = ((0.25 + 0.5 * rng.random((nb, 1))) * np.array([0.9, 0.45, 0.3]) + 0.1 * rng.random((nb, 3)))[brick]
    mortar = (yy % 6 == 0) | ((xx + 5 * (row % 2)) % 12 == 0)
    R[mortar] = [0.7, 0.7, 0.68]
    shadow = ((yy - 25) ** 2 + (xx - 30) ** 2 < 14 ** 2) | ((xx > 60) & (xx < 64))
    v = (~shadow).astype(np.float64)
    S = v[..., None] * SUN + DIFF
    idx = rng.choice(h * w, int(frac * h * w), replace=False)
    hole = (yy >= 42) & (xx < 58)                 # a lit stretch of wall with no point (a hole in the cloud)
    idx = idx[~hole.ravel()[idx]]
    return R, S, v, shadow, idx, rng


def test_an_all_lit_textured_region_comes_back_lit_everywhere():
    """v = 1 at every point: the matting Laplacian's null space holds the constant, so v is 1 at every
    pixel, the bricks' texture whatever (1e-6)."""
    R, S, v, shadow, idx, _ = wall()
    vp = pixel_visibility((R * (SUN + DIFF)).astype(np.float32), idx, np.ones(len(idx)))
    assert np.abs(vp - 1).max() < 1e-6


def test_a_membrane_fill_of_a_constant_is_that_constant_and_averages_noise():
    R, S, v, shadow, idx, rng = wall()
    h, w = v.shape
    c = smooth_at_pixels(idx, np.tile([0.3, 0.7], (len(idx), 1)), h, w)
    assert np.abs(c - [0.3, 0.7]).max() < 1e-6
    noisy = smooth_at_pixels(idx, (1 + 0.1 * rng.standard_normal(len(idx)))[:, None], h, w)
    assert np.std(noisy) < 0.02          # the points' 10% scatter averaged over ~22 px


def layers(with_visibility: bool, total: bool = True):
    from sunlit.geometry.camera import Camera
    from sunlit.lighting.multiview.layers import layers_for_view
    R, S, v, shadow, idx, rng = wall()
    h, w = v.shape
    I = (R * S).astype(np.float32)
    cam = Camera(K=np.array([[80.0, 0, w / 2], [0, 80.0, h / 2], [0, 0, 1]]), width=w, height=h)
    rows, cols = np.divmod(idx, w)
    pts = cam.unproject(np.stack([cols + 0.5, rows + 0.5], 1), np.ones(len(idx)))     # on z = 1, camera = world
    view = SimpleNamespace(image=I, camera=cam, world_to_camera=np.eye(4))
    rec = SimpleNamespace(views=[view], points=pts, visibility=np.ones((len(idx), 1), bool))
    sun_hat = SUN * (1 + 0.25 * rng.standard_normal(len(idx)))[:, None]
    vk = v.ravel()[idx]
    sun_pts = vk[:, None] * sun_hat
    sky = np.tile(DIFF, (len(idx), 1))
    ind = np.zeros((len(idx), 3))
    extra = {"v_pts": vk, "sun_hat_pts": sun_hat, "total_from_visibility": total} if with_visibility else {}
    out, _ = layers_for_view(view, rec, sun_pts + sky + ind, sun_pts, sky, ind, np.ones(len(idx), bool), **extra)
    return out, R, S, v, shadow


def test_an_unmodelled_casters_shadow_goes_to_the_sun_layer_and_the_bricks_to_the_reflectance():
    """With the layers from §6's visibility at the pixels (``total_from_visibility``): the sun layer is lit (> half its
    median) on the lit wall and dark in the caster's shadow (IoU >= 0.97 against the truth; its core under a tenth
    of the lit level); it holds no bricks: its scatter over the lit wall is 4.0% where the points' unshadowed sun
    scatters by 25% (the paper's S_total propagated over the photo and split by §7.2, the same points: 11.7%); and
    the reflectance takes the bricks and not the shadow: over the truth it is the same in the shadow's core and on
    the lit wall (within 5%; 0.97) and scatters by under 5% (log) on either."""
    import cv2
    out, R, S, v, shadow = layers(True)
    paper, *_ = layers(False)
    inner = cv2.erode((~shadow).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0       # lit, 2 px from the edge
    core = cv2.erode(shadow.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    s = out["sun"].mean(-1)
    lit = s > 0.5 * np.median(s[inner])
    assert (lit & ~shadow).sum() / (lit | ~shadow).sum() >= 0.97
    assert s[core].max() < 0.1 * np.median(s[inner])

    def scatter(lay):
        x = lay["sun"].mean(-1)[inner]
        return np.std(x) / np.mean(x)
    assert scatter(out) < 0.06
    assert scatter(paper) > 2 * scatter(out)
    r = out["reflectance"].mean(-1) / R.mean(-1)
    assert abs(np.median(r[core]) / np.median(r[inner]) - 1) < 0.05
    assert np.std(np.log(r[inner])) < 0.05 and np.std(np.log(r[core])) < 0.06


def test_the_default_keeps_the_papers_total_and_takes_the_suns_share_from_the_visibility():
    """``layers_for_view``'s default with §6's visibility (``TOTAL_FROM_VISIBILITY`` False): S_total and so
    the reflectance are §7.1's exactly (the same as without the visibility), and §7.2's sun layer is
    split off it by the share from the visibility at the pixels: dark in the caster's shadow (IoU >= 0.97,
    the core under a tenth) and less textured than the paper's share propagated over S_total (7.7%
    against 11.7% scatter over the lit bricks)."""
    import cv2

    from sunlit.lighting.multiview.layers import TOTAL_FROM_VISIBILITY
    assert TOTAL_FROM_VISIBILITY is False
    out, R, S, v, shadow = layers(True, total=False)
    paper, *_ = layers(False)
    np.testing.assert_allclose(out["reflectance"], paper["reflectance"], rtol=1e-6)
    inner = cv2.erode((~shadow).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    core = cv2.erode(shadow.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    s = out["sun"].mean(-1)
    lit = s > 0.5 * np.median(s[inner])
    assert (lit & ~shadow).sum() / (lit | ~shadow).sum() >= 0.97
    assert s[core].max() < 0.1 * np.median(s[inner])
    sp = paper["sun"].mean(-1)[inner]
    assert np.std(s[inner]) / np.mean(s[inner]) < 0.75 * np.std(sp) / np.mean(sp)


def test_a_view_solved_small_keeps_the_visibility_at_full_size():
    """Both ways on a view over ``max_solve_pixels`` (solved at a quarter of the pixels, carried back by the
    guided upsampling): the layers sum to the total and the caster's shadow core stays dark (under a tenth
    of the lit level)."""
    import cv2

    from sunlit.geometry.camera import Camera
    from sunlit.lighting.multiview.layers import layers_for_view
    R, S, v, shadow, idx, rng = wall()
    h, w = v.shape
    cam = Camera(K=np.array([[80.0, 0, w / 2], [0, 80.0, h / 2], [0, 0, 1]]), width=w, height=h)
    rows, cols = np.divmod(idx, w)
    pts = cam.unproject(np.stack([cols + 0.5, rows + 0.5], 1), np.ones(len(idx)))
    view = SimpleNamespace(image=(R * S).astype(np.float32), camera=cam, world_to_camera=np.eye(4))
    rec = SimpleNamespace(views=[view], points=pts, visibility=np.ones((len(idx), 1), bool))
    vk, sky, ind = v.ravel()[idx], np.tile(DIFF, (len(idx), 1)), np.zeros((len(idx), 3))
    sun_hat = np.tile(SUN, (len(idx), 1))
    core = cv2.erode(shadow.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    inner = cv2.erode((~shadow).astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    for total in (False, True):
        out, _ = layers_for_view(view, rec, vk[:, None] * sun_hat + sky, vk[:, None] * sun_hat, sky, ind,
                                 np.ones(len(idx), bool), max_solve_pixels=h * w // 4, v_pts=vk, sun_hat_pts=sun_hat,
                                 total_from_visibility=total)
        assert out["sun"].shape == (h, w, 3)
        assert np.allclose(out["sun"] + out["sky"] + out["indirect"], out["total"], rtol=1e-4, atol=1e-5)
        s = out["sun"].mean(-1)
        assert np.median(s[core]) < 0.1 * np.median(s[inner])


def test_a_large_view_with_an_unlit_channel_gives_finite_lights():
    """Over 20 000 pixels the membrane is solved iteratively; an all-zero column (no indirect light) must come
    back 0, not 0 / 0."""
    rng = np.random.default_rng(3)
    h, w = 150, 150
    idx = rng.choice(h * w, h * w // 5, replace=False)
    vals = np.column_stack([1 + 0.1 * rng.standard_normal(len(idx)), np.zeros(len(idx))])
    out = smooth_at_pixels(idx, vals, h, w)
    assert np.isfinite(out).all() and np.abs(out[..., 1]).max() == 0
    assert abs(out[..., 0].mean() - 1) < 0.01
