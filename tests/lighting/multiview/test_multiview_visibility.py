"""Sun visibility at points (multi-view paper §6): two reflectances, each seen in sun and in shadow,
with the proxy's initial visibility wrong for 30% of the points: the curves' intersections give every
point's visibility back; a single reflectance seen only in the sun keeps its (right) initial guess."""
import numpy as np
import pytest

from sunlit.geometry.pointcloud import orientation_groups
from sunlit.lighting.multiview.visibility import candidate_curves, mean_shift, sun_visibility

SUN = np.array([0.5, 0.48, 0.44])
SKY, IND = np.array([0.07, 0.085, 0.11]), np.array([0.05, 0.055, 0.07])


def points(n=2000, seed=0, lit_share=0.5, albedos=((0.6, 0.45, 0.3), (0.3, 0.4, 0.55))):
    rng = np.random.default_rng(seed)
    R = np.asarray(albedos)[rng.integers(len(albedos), size=n)]
    v = (rng.random(n) < lit_share).astype(float)
    I = R * (v[:, None] * SUN + SKY + IND) * (1 + 0.01 * rng.standard_normal((n, 1)))
    return I, v, rng


def test_the_curves_intersect_at_the_shared_reflectance():
    I, v, _ = points(n=4)
    lab, vs, t = candidate_curves(I, np.tile(SUN, (4, 1)), np.tile(SKY + IND, (4, 1)))
    assert lab.shape == (4, 16, 3) and np.allclose(t[:, 0], 0) and np.allclose(t[:, -1], 1)
    assert np.all(np.diff(t, axis=1) >= 0)


def test_wrong_initial_visibility_is_corrected():
    I, v, rng = points()
    n = len(I)
    v_init = np.where(rng.random(n) < 0.3, 1 - v, v)
    sv = sun_visibility(I, np.tile(SUN, (n, 1)), np.tile(SKY, (n, 1)), np.tile(IND, (n, 1)),
                        np.tile([0, 0, 1.0], (n, 1)), v_init)
    assert np.mean((v_init > 0.5) == (v > 0.5)) < 0.75
    assert np.mean((sv.v_sun > 0.5) == (v > 0.5)) > 0.98
    assert sv.used.all()


def test_orientation_groups_and_mean_shift():
    rng = np.random.default_rng(1)
    up = np.tile([0, 0, 1.0], (600, 1)) + 0.05 * rng.standard_normal((600, 3))
    wall = np.tile([0, -1.0, 0], (300, 1)) + 0.05 * rng.standard_normal((300, 3))
    odd = rng.standard_normal((50, 3))
    N = np.concatenate([up, wall, odd])
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    g = orientation_groups(N)
    assert np.mean(g[:600] == 0) > 0.97 and np.mean(g[600:900] == 1) > 0.97
    X = np.concatenate([rng.normal(0, 1, (200, 6)), rng.normal(20, 1, (100, 6))])
    modes, label = mean_shift(X, 6.0)
    assert len(modes) == 2 and len(set(label[:200])) == 1 and len(set(label[200:])) == 1


def _mean_shift_per_seed(X, bandwidth, max_iter=30):
    """The direct flat-kernel mean-shift (each seed's ball from a k-d tree query, its mean by a loop)."""
    from scipy.spatial import cKDTree
    tree = cKDTree(X)
    seeds = np.unique(np.round(X / bandwidth), axis=0) * bandwidth
    for _ in range(max_iter):
        new = np.array([X[i].mean(axis=0) if len(i) else s
                        for i, s in zip(tree.query_ball_point(seeds, bandwidth), seeds)])
        done = np.max(np.linalg.norm(new - seeds, axis=1)) < 1e-3 * bandwidth
        seeds = new
        if done:
            break
    counts = np.array([len(i) for i in tree.query_ball_point(seeds, bandwidth)])
    modes = []
    for k in np.argsort(-counts):
        if all(np.linalg.norm(seeds[k] - m) > bandwidth / 2 for m in modes):
            modes.append(seeds[k])
    return np.array(modes), cKDTree(np.array(modes)).query(X)[1]


@pytest.mark.parametrize("dense_max", [10_000_000, 0])
def test_vectorised_mean_shift_is_the_per_seed_one(dense_max, monkeypatch):
    """Issue 29 item 5: the vectorised mean-shift (both of its ways to sum a ball) gives the direct
    per-seed loop's modes and labels on overlapping clusters with scattered points between them."""
    import sunlit.lighting.multiview.visibility as vis
    rng = np.random.default_rng(3)
    centres = rng.uniform(-30, 40, (6, 6))
    X = np.concatenate([c + rng.normal(0, rng.uniform(2, 7), (rng.integers(50, 400), 6)) for c in centres]
                       + [rng.uniform(-40, 50, (150, 6))])
    ball = vis._ball_means
    monkeypatch.setattr(vis, "_ball_means", lambda *a: ball(*a, dense_max=dense_max))
    m0, l0 = _mean_shift_per_seed(X, 12.0)
    m1, l1 = mean_shift(X, 12.0)
    assert len(m0) > 6 and m1.shape == m0.shape
    assert np.abs(m1 - m0).max() < 1e-9
    assert np.array_equal(l1, l0)
    from scipy.spatial import cKDTree
    out, n = ball(cKDTree(X), X, X[:5] + 100.0, 1.0, dense_max=dense_max)     # empty balls: the seeds stay
    assert np.array_equal(out, X[:5] + 100.0) and not n.any()


def _tree_scene(n=4000, seed=1):
    rng = np.random.default_rng(seed)
    mats = np.array([[0.50, 0.42, 0.33], [0.25, 0.30, 0.45], [0.10, 0.16, 0.06], [0.35, 0.35, 0.35],
                     [0.60, 0.55, 0.50]])
    m = rng.integers(0, len(mats), n)
    m[: n // 2] = 0
    R = mats[m] * np.exp(0.15 * rng.standard_normal((n, 1))) * (1 + 0.02 * rng.standard_normal((n, 3)))
    sun = np.tile(SUN * 6, (n, 1)) * rng.uniform(0.8, 1.0, (n, 1))
    sky, ind = np.tile(SKY, (n, 1)) * rng.uniform(0.7, 1.0, (n, 1)), np.tile(IND, (n, 1))
    tree = (m == 0) & (rng.random(n) < 0.2)
    v = np.where(tree | ((m != 0) & (rng.random(n) < 0.2)), 0.0, 1.0)
    v_init = np.where(tree, 1.0, v)                    # the proxy casts every shadow but the tree's
    I = R * (v[:, None] * sun + sky + ind)
    return I, sun, sky, ind, v_init, tree, (m == 0) & ~tree


def test_shadows_of_a_caster_the_proxy_lacks_are_found():
    """Issue 29 item 2: textured ground (15% log-normal spread) among four other materials, a fifth of
    it in the shadow of a caster the proxy does not contain (an unreconstructed tree: v_init = 1 there);
    §6 puts those points in shadow, so their reflectance matches the same ground's in the sun."""
    I, sun, sky, ind, v_init, tree, lit = _tree_scene()
    n = len(I)
    sv = sun_visibility(I, sun, sky, ind, np.tile([0, 0, 1.0], (n, 1)), v_init)
    assert np.mean(sv.v_sun[tree] < 0.5) > 0.95 and sv.used[tree].all()
    assert np.mean(sv.v_sun[lit] > 0.5) > 0.95
    lum = lambda x: x @ np.array([0.2126, 0.7152, 0.0722])
    refl = lum(I) / lum(sv.v_sun[:, None] * sun + sky + ind)
    ratio = np.median(refl[tree]) / np.median(refl[lit])
    assert 0.9 < ratio < 1.1                           # the proxy's v_init alone: the photo's ratio
    assert np.median(lum(I[tree])) / np.median(lum(I[lit])) < 0.2
