"""The camera-response mask and the shadow-edge test (issue 27 items 4-5): closed-form synthetic floors."""
import numpy as np
import pytest

from sunlit.colour import luminance, srgb_to_linear
from sunlit.geometry.pixels import valid_geometry
from sunlit.lighting.sun.regions import drop_material_patches, sunlit_mask
from sunlit.lighting.sun.response import channel_mask, ratio_mask, shadow_edge_test
from sunlit.lighting.sun.shadow_edges import shadow_edges

R_SHADOW = np.array([3.2, 3.0, 2.4])       # lit / shadow per channel: the shadow a little bluer (sky light)
H, W, TILE = 160, 224, 20
P0, P1 = (60 + 0.3 * 90, 0.3 * 160), (60 + 0.9 * 90, 0.9 * 160)   # on the shadow's edge (the line below)


def tile_floor(seed=0, warm=False):
    """A floor of painted tiles (each its own colour, 15% per-pixel texture, dark grout every 20 px), in
    the sun right of the line (60, 0) - (150, 160) and in a shadow of ratio :data:`R_SHADOW` left of it."""
    rng = np.random.default_rng(seed)
    ny, nx = H // TILE + 1, W // TILE + 1
    if warm:       # terracotta: red near clipping in the sun, green and blue well below it
        cols = np.stack([rng.uniform(0.6, 0.8, (ny, nx)), rng.uniform(0.25, 0.35, (ny, nx)),
                         rng.uniform(0.12, 0.18, (ny, nx))], axis=-1)
    else:
        cols = rng.uniform(0.15, 0.7, (ny, nx, 3)) * rng.uniform(0.6, 1.0, (ny, nx, 1))
    rr, cc = np.mgrid[0:H, 0:W]
    albedo = cols[rr // TILE, cc // TILE] * (1 + 0.15 * rng.standard_normal((H, W, 1)))
    albedo[(rr % TILE == 0) | (cc % TILE == 0)] = 0.08
    lit = (cc - 60) * 160 - rr * 90 > 0
    return (albedo * np.where(lit[..., None], 1.0, 1.0 / R_SHADOW) * 0.9).astype(np.float32), lit


def camera_jpeg(linear, exposure):
    """A camera that is not sRGB: exposure, clipping at 1, a 1/2.2 power curve, 8-bit codes; read back as
    the reader does (sRGB decoded)."""
    codes = np.round(np.clip(exposure * linear, 0, 1) ** (1 / 2.2) * 255)
    return srgb_to_linear(codes / 255.0).astype(np.float32)


def test_ratio_mask_thresholds_are_the_documented_codes():
    codes = np.array([[[249, 128, 128], [250, 128, 128], [128, 11, 128], [128, 128, 10]]], np.float64)
    img = srgb_to_linear(codes / 255.0)
    assert ratio_mask(img).tolist() == [[True, False, True, False]]
    assert channel_mask(img)[0, 1].tolist() == [False, True, True]
    assert channel_mask(img * 10, ldr=False).all()        # an EXR: nothing is clipped


def test_shadow_edge_is_kept_with_its_ratio_and_tile_edges_are_dropped():
    img, _ = tile_floor()
    t = shadow_edge_test(img, P0, P1)
    assert t.is_shadow, t.why
    np.testing.assert_allclose(t.ratio, R_SHADOW, rtol=0.12)
    assert t.chroma[1] > 0.1                                # bluer in shadow, along the sun/sky line
    tile_edges = [((200.5, 10), (200.5, 150)), ((160, 40.5), (222, 40.5)), ((20.5, 10), (20.5, 150)),
                  ((170, 120.5), (222, 120.5)), ((180.5, 5), (180.5, 100)), ((5, 100.5), (50, 100.5))]
    for p0, p1 in tile_edges:
        t = shadow_edge_test(img, p0, p1)
        assert t.measured and not t.is_shadow, (p0, p1, t)


def test_grey_tile_edges_fail_along_the_edge():
    # grey tiles: the chromaticity is kept across every seam, but the ratio changes from tile to tile
    rr, cc = np.mgrid[0:H, 0:W]
    checker = np.where(((rr // TILE) + (cc // TILE)) % 2 == 0, 0.6, 0.3)
    img = np.repeat(checker[..., None], 3, axis=2).astype(np.float32)
    for sign in (+1, -1):        # half the seam's ratios are 2, half 1/2
        assert not shadow_edge_test(img, (100.0, 5), (100.0, 155), lit_sign=sign).is_shadow
    # left of the seam 0.6, right of it 0.3 and 0.15 by turns: ratios 2 and 4, always the same side lighter
    steps = np.where(cc < 100, 0.6, np.where((rr // TILE) % 2 == 0, 0.3, 0.15))
    t = shadow_edge_test(np.repeat(steps[..., None], 3, axis=2).astype(np.float32), (100.0, 5), (100.0, 155))
    assert "varies along" in t.why, t


def test_the_same_texture_scaled_across_the_edge_is_a_shadow():
    rng = np.random.default_rng(1)
    tex = 0.25 * (1 + 0.35 * rng.standard_normal((H, W)))         # gravel: per-pixel texture, 35%
    y = np.where(np.arange(W)[None, :] < 100, 2.4 * tex, tex)
    t = shadow_edge_test(np.repeat(y[..., None], 3, axis=2).astype(np.float32), (100.0, 5), (100.0, 155))
    assert t.is_shadow, t.why
    assert luminance(t.ratio) == pytest.approx(2.4, rel=0.1)


def test_a_tone_curved_clipped_photo_keeps_its_ratio_after_the_mask():
    img, _ = tile_floor(warm=True)
    lin = shadow_edge_test(img, P0, P1)
    assert lin.is_shadow
    # over-exposed: the sunlit terracotta clips in red. Without the mask the clipped red ratio reads as a
    # chromaticity change (a material edge); with it the test does not call the edge a material edge
    over = camera_jpeg(img, 2.0)
    everything = np.ones(img.shape, bool)
    assert "chromaticity" in shadow_edge_test(over, P0, P1, usable=everything).why
    assert shadow_edge_test(over, P0, P1).is_shadow or not shadow_edge_test(over, P0, P1).measured
    # mildly exposed (8% of the pixels clipped): the masked ratio keeps the linear one's chromaticity
    mild = shadow_edge_test(camera_jpeg(img, 1.3), P0, P1)
    assert mild.is_shadow, mild.why
    np.testing.assert_allclose(mild.chroma, lin.chroma, atol=0.03)


def test_shadow_edges_drop_a_painted_stripe_the_shading_kept():
    """The shading (what the decomposition left) shows the sun patch and a painted stripe as light;
    the photo shows the stripe is paint (another colour), so its edges go and the patch's stay."""
    from sunlit.geometry.camera import Camera
    img, lit = tile_floor()
    K = np.array([[150.0, 0, W / 2], [0, 150.0, H / 2], [0, 0, 1]])
    cam = Camera(K=K, width=W, height=H)
    rays = cam.pixel_rays()
    depth = (1.0 / np.maximum(rays[..., 1] / rays[..., 2] + 0.6, 0.05)).astype(np.float32)   # a tilted plane
    n = np.array([0.0, -1.0, -0.6]) / np.linalg.norm([0.0, -1.0, -0.6])
    normal = np.broadcast_to(n, (H, W, 3)).astype(np.float32)
    stripe = (np.arange(W)[None, :] >= 8) & (np.arange(W)[None, :] < 40) & (np.arange(H)[:, None] > 20)
    photo = img.copy()
    photo[stripe] = (img[stripe] * np.array([2.2, 0.9, 0.5])).astype(np.float32)     # red paint
    shading = np.where((lit | stripe)[..., None], 1.0, 0.3).astype(np.float32) * np.ones(3, np.float32)
    regions = sunlit_mask(shading, valid_geometry(depth, normal))
    plain = shadow_edges(regions, cam, depth, normal)
    tested = shadow_edges(regions, cam, depth, normal, image=photo)

    def on_stripe(e):
        return max(e.p0[0], e.p1[0]) < 45

    assert any(on_stripe(e) for e in plain) and any(not on_stripe(e) for e in plain)
    assert not any(on_stripe(e) for e in tested)
    assert sum(not on_stripe(e) for e in tested) == sum(not on_stripe(e) for e in plain)


def test_clipped_pixels_take_no_part_in_the_regions_contrast():
    # sun patch 1.0, shadow 0.2; a third of the patch clipped in the photo reads as 0.6 in the shading
    shading = np.full((60, 80), 0.2, np.float32)
    shading[:, 40:] = 1.0
    shading[:20, 40:] = 0.6
    usable = np.ones((60, 80), bool)
    usable[:20, 40:] = False
    plain = sunlit_mask(shading)
    masked = sunlit_mask(shading, usable=usable)
    assert masked.contrast == pytest.approx(5.0, rel=1e-5)
    assert plain.contrast < 4.7
    assert masked.lit[:20, 40:].all()                       # still classified: only the ratios leave it out
    assert not masked.lit_usable[:20, 40:].any() and masked.lit_usable[20:, 40:].all()


def test_sun_ratio_of_an_8bit_photo_is_taken_below_its_clipping():
    """A sun patch whose brighter half clips: the plain medians compare the clipped value with the shadow's
    median (ratio 2.5 read for 3); the matched quantiles below the clipping give 3 again."""
    from sunlit.lighting.decomposition import sun_ratio
    rng = np.random.default_rng(2)
    albedo = np.where(rng.random((80, 80)) < 0.6, 0.4, 0.2)          # 60% of the texture is the lighter
    E = np.where(np.arange(80)[None, :] >= 40, 3.0, 1.0)              # sun right, shadow left: ratio 3
    img = np.repeat(np.clip(albedo * E, 0, 1)[..., None], 3, axis=2).astype(np.float32)   # 1.2 clips at 1
    alpha = np.broadcast_to((np.arange(80)[None, :] >= 40).astype(np.float32), (80, 80))
    assert sun_ratio(img, alpha)[0] == pytest.approx(2.5, rel=1e-3)
    np.testing.assert_allclose(sun_ratio(img, alpha, ldr=True), 3.0, rtol=1e-3)


def test_a_painted_patch_the_shading_calls_lit_is_dropped():
    img, lit = tile_floor()
    stripe = (np.arange(W)[None, :] >= 8) & (np.arange(W)[None, :] < 40) & (np.arange(H)[:, None] > 20)
    photo = img.copy()
    photo[stripe] = (img[stripe] * np.array([2.2, 0.9, 0.5])).astype(np.float32)     # red paint in the shadow
    shading = np.where((lit | stripe)[..., None], 1.0, 0.3).astype(np.float32) * np.ones(3, np.float32)
    regions = sunlit_mask(shading)
    kept, dropped = drop_material_patches(regions, photo)
    assert dropped == 1
    assert not (kept.lit & stripe).any()
    assert (kept.lit == (regions.lit & ~stripe)).all()       # the sun patch stays whole
    assert not (kept.shadow & stripe).any()                  # the paint is in neither class


def test_the_largest_lit_patch_is_never_dropped():
    img, lit = tile_floor()
    photo = img * np.where(lit[..., None], np.array([0.75, 1.0, 0.75]), 1.0).astype(np.float32)   # a green "patch"
    regions = sunlit_mask(np.where(lit[..., None], 1.0, 0.3).astype(np.float32) * np.ones(3, np.float32))
    assert not shadow_edge_test(photo, P0, P1).is_shadow            # its edge reads as a material's
    kept, dropped = drop_material_patches(regions, photo)
    assert dropped == 0 and (kept.lit == regions.lit).all()
