"""§7.1's quadratic form (Bousseau et al.'s no-offset local model, ``s = a^T I`` in each 3 x 3 window):
assembled by offsets it is the sum of the windows' ``Id - X (X^T X + eps Id)^-1 X^T`` built one window at a
time, symmetric and positive semi-definite; an illumination whose reflectance lies on a plane off the
origin (n^T R = 1) costs (nearly) nothing, a noisy one much more (the propagation itself:
tests/lighting/multiview/test_propagation.py)."""
import numpy as np

from sunlit.lighting.multiview.propagation import illumination_laplacian


def test_the_offsets_assemble_the_windows_sum():
    rng = np.random.default_rng(0)
    img = rng.uniform(0.05, 1.0, (7, 9, 3))
    L = illumination_laplacian(img, 1e-4).toarray()
    g = np.clip(img / np.percentile(img, 99), 0, 1).reshape(-1, 3)
    B = np.zeros((63, 63))
    for y in range(5):
        for x in range(7):
            ids = [(y + dy) * 9 + x + dx for dy in range(3) for dx in range(3)]
            X = g[ids]
            B[np.ix_(ids, ids)] += np.eye(9) - X @ np.linalg.inv(X.T @ X + 1e-4 * np.eye(3)) @ X.T
    np.testing.assert_allclose(L, B, atol=1e-12)
    assert np.allclose(L, L.T) and np.linalg.eigvalsh(L).min() > -1e-10


def test_reflectance_on_a_plane_through_the_origin_costs_nothing():
    rng = np.random.default_rng(1)
    n = np.array([1.2, 0.9, 1.5])
    R = rng.uniform(0.1, 0.9, (20, 24, 3))
    R[..., 2] = (1 - R[..., 0] * n[0] - R[..., 1] * n[1]) / n[2]      # n^T R = 1
    R = np.abs(R) + 0.05 * (R[..., 2:] < 0)
    R /= (R @ n)[..., None]
    s = 0.5 + 0.3 * np.linspace(0, 1, 24)[None].repeat(20, 0)         # a smooth illumination
    I = R * s[..., None]
    L = illumination_laplacian(I, 1e-7)
    s_flat = s.ravel()
    assert s_flat @ (L @ s_flat) < 1e-3 * (s_flat @ s_flat)            # s = n^T I in every window
    noise = s_flat * (1 + 0.2 * rng.standard_normal(s_flat.size))
    assert noise @ (L @ noise) > 50 * (s_flat @ (L @ s_flat))
