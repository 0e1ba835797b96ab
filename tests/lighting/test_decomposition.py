"""Intrinsic decomposition: the Poisson solve, Retinex on a piecewise-constant
albedo, and the sun matte on an analytic room photo with a sun patch."""
import numpy as np
import pytest

from sunlit.bench.metrics import lmse, si_mse
from sunlit.lighting.decomposition import decompose, poisson_integrate, retinex, sun_matte_decomposition


def test_poisson_round_trip():
    rng = np.random.default_rng(0)
    s = rng.normal(size=(30, 40))
    gx, gy = np.zeros_like(s), np.zeros_like(s)
    gx[:, :-1], gy[:-1, :] = s[:, 1:] - s[:, :-1], s[1:, :] - s[:-1, :]
    r = poisson_integrate(gx, gy)
    assert np.allclose(r - r.mean(), s - s.mean(), atol=1e-9)


def test_retinex_separates_colour_edges_from_smooth_shading():
    h, w = 60, 80
    yy, xx = np.mgrid[0:h, 0:w]
    shading = (0.3 + 0.7 * xx / w)[..., None].repeat(3, axis=2).astype(np.float32)
    albedo = np.where((yy < 30)[..., None], [0.7, 0.3, 0.2], [0.2, 0.4, 0.7]).astype(np.float32)
    dec = retinex(albedo * shading)
    assert si_mse(dec.shading, shading) < 1e-4 * np.mean(shading ** 2)
    assert si_mse(dec.albedo, albedo) < 1e-3 * np.mean(albedo ** 2)


def test_metrics_closed_forms():
    rng = np.random.default_rng(1)
    g = rng.uniform(0.1, 1, (40, 40, 3))
    assert si_mse(3.0 * g, g) == pytest.approx(0.0, abs=1e-12)
    assert lmse(2.0 * g, g) == pytest.approx(0.0, abs=1e-12)
    assert lmse(np.zeros_like(g), g) == pytest.approx(1.0)


def test_sun_matte_finds_the_sun_patch_and_its_ratio(box_room):
    labels = np.where(box_room.window, -1, box_room.labels)     # the window is an opening, as in a layout
    dec = sun_matte_decomposition(box_room.image, labels=labels)
    sun = dec.sun_alpha > 0.5
    assert (sun & box_room.sun).sum() / (sun | box_room.sun).sum() > 0.9
    # the sun / shadow ratio on the floor, measured across the patch edge
    floor = box_room.labels == 0
    ratio = np.median((dec.shading[floor & sun] / dec.shading_env[floor & sun])[:, 1])
    assert ratio == pytest.approx(box_room.sun_ratio, rel=0.15)
    # the layers add up and reproduce the photo where the albedo is not clipped
    assert np.allclose(dec.shading, dec.shading_sun + dec.shading_env, atol=1e-6)
    ok = dec.albedo.max(axis=2) < 0.999
    assert np.allclose((dec.albedo * dec.shading)[ok], box_room.image[ok], rtol=1e-3, atol=1e-6)
    # away from the patch (matte < 0.05) at most a trace of sun
    away = ~sun & (dec.sun_alpha < 0.05)
    assert (dec.shading_sun[away] / dec.shading_env[away]).max() < 0.2


def test_no_sun_patch_is_said():
    img = np.full((40, 60, 3), 0.3, np.float32)
    img[:, 30:] = [0.2, 0.35, 0.4]
    dec = decompose(img)
    assert dec.method == "sun_matte"
    assert any("no sunlit patch" in n for n in dec.notes)
    assert np.all(dec.shading_sun == 0)


def test_most_frequent_row_is_numpys_unique_argmax():
    """The bincount of mixed-radix row codes gives the row np.unique's counts give (ties: the
    lexicographically first, as np.unique sorts), negative and wide ranges included."""
    from sunlit.lighting.decomposition import _most_frequent_row
    rng = np.random.default_rng(5)
    for trial in range(200):
        lo, hi = rng.integers(-9, 0), rng.integers(1, 10)
        q = rng.integers(lo, hi, size=(rng.integers(1, 300), 3)).astype(np.float64)
        if trial % 3 == 0:                       # many ties
            q = np.repeat(q[:4], 5, axis=0)
        vals, counts = np.unique(q, axis=0, return_counts=True)
        assert np.array_equal(_most_frequent_row(q), vals[np.argmax(counts)])
    q = np.array([[0.0, np.inf, 1.0], [0.0, np.inf, 1.0], [1.0, 1.0, 1.0]])
    assert np.array_equal(_most_frequent_row(q), [0.0, np.inf, 1.0])
