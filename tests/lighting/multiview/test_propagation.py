"""Image-guided propagation (multi-view paper §7): a photo of two textured reflectances under a smooth
illumination with a hard shadow, the true illumination given at 3% of the pixels, recovered everywhere
(§7.2's separation: tests/lighting/multiview/test_separation.py)."""
import numpy as np

from sunlit.lighting.multiview.propagation import propagate_illumination


def scene(h=48, w=64, seed=0):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w] / max(h, w)
    R = np.where((xx < 0.5)[..., None], [0.6, 0.4, 0.3], [0.3, 0.5, 0.6]) * (0.8 + 0.4 * rng.random((h, w, 1)))
    shadow = (xx + 0.3 * yy > 0.7)
    sky = np.stack([0.20 + 0.1 * yy, 0.25 + 0.1 * yy, 0.35 + 0.1 * yy], -1)
    sun = np.where(shadow[..., None], 0.0, [1.0, 0.95, 0.85] * (0.9 + 0.1 * xx[..., None]))
    S = sun + sky
    idx = rng.choice(h * w, int(0.03 * h * w), replace=False)
    return R * S, S, sun, sky, idx


def test_illumination_is_propagated_from_sparse_points():
    I, S, sun, sky, idx = scene()
    est = propagate_illumination(I, idx, S.reshape(-1, 3)[idx])
    rel = np.abs(est - S) / S
    assert np.median(rel) < 0.05
    R_est, R = I / est, I / S
    assert np.median(np.abs(R_est - R) / R) < 0.05


def test_guided_upsample_carries_a_local_linear_model_to_full_size():
    """A target that is a linear function of the guide (s = a^T I + b, the propagation's local model)
    comes back exactly at four times the size, sharp edges and all; a smooth target that is not stays
    near its bilinear resize on average (the guide's texture is imprinted locally, as the matting
    Laplacian's propagation imprints it)."""
    import cv2

    from sunlit.lighting.multiview.propagation import guided_upsample
    rng = np.random.default_rng(0)
    H, W = 96, 128
    big = np.zeros((H, W, 3))
    big[:, W // 2:] = [0.8, 0.3, 0.2]                           # a hard edge
    big += 0.2 * rng.random((H, W, 3))                          # texture
    small = cv2.resize(big.astype(np.float32), (W // 4, H // 4), interpolation=cv2.INTER_AREA)
    coef, off = np.array([0.5, -0.2, 0.9]), 0.1
    out = guided_upsample(small, small @ coef + off, big, epsilon=1e-8)
    assert np.abs(out - (big @ coef + off)).max() < 1e-3
    yy, xx = np.mgrid[0:H // 4, 0:W // 4] / 16.0
    smooth = (np.sin(xx) + np.cos(yy)).astype(np.float32)
    up = guided_upsample(small, smooth, big)
    ref = cv2.resize(smooth, (W, H), interpolation=cv2.INTER_LINEAR)
    assert np.abs(up - ref).mean() < 0.05


def test_guided_upsample_of_several_targets_is_each_target_upsampled():
    """k targets sharing a guide (the guide's statistics computed once) give what k calls give."""
    from sunlit.lighting.multiview.propagation import guided_upsample
    rng = np.random.default_rng(1)
    big = rng.random((40, 56, 3)).astype(np.float32)
    small = big[::2, ::2]
    targets = rng.random((20, 28, 3)).astype(np.float32)
    both = guided_upsample(small, targets, big)
    assert both.shape == (40, 56, 3)
    for c in range(3):
        assert np.abs(both[..., c] - guided_upsample(small, targets[..., c], big)).max() < 1e-6


def test_a_solve_at_a_quarter_of_the_pixels_carried_back_matches_the_full_solve():
    """layers_for_view's large-view path: the propagation solved on the view halved in each direction and
    carried back by guided_upsample is within 0.5% (median; 0.15% measured) of the full-size solve; a
    constant illumination at the points comes back constant (the closed form: a = 0, b = the constant)."""
    import cv2

    from sunlit.lighting.multiview.propagation import guided_upsample
    h, w = 192, 256
    I, S, sun, sky, idx = scene(h, w)
    full = propagate_illumination(I, idx, S.reshape(-1, 3)[idx])
    small = cv2.resize(I.astype(np.float32), (w // 2, h // 2), interpolation=cv2.INTER_AREA)
    sidx = (idx // w // 2) * (w // 2) + (idx % w) // 2
    up = guided_upsample(small, propagate_illumination(small, sidx, S.reshape(-1, 3)[idx]), I)
    assert np.median(np.abs(up - full) / full) < 0.005
    const = np.array([0.7, 0.5, 0.3])
    flat = guided_upsample(small, propagate_illumination(small, sidx, np.tile(const, (len(idx), 1))), I)
    assert np.abs(flat - const).max() < 1e-3


def test_the_multigrid_preconditioned_solve_is_the_direct_solution():
    """The large-system path (n > 20 000: conjugate gradients preconditioned by smoothed aggregation with
    the guide's colours as near-null space) solves the same system as a direct factorisation: on a
    160 x 192 photo of the scene above, within 1e-4 of the illumination's mean (the solve's relative
    residual 1e-6); a wrong right-hand side, constraint weight or a preconditioner that is not symmetric
    positive definite would miss by far more. The solver set up once solves a second set of values (the
    normals' propagation over the same photo) as exactly."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    from sunlit.lighting.multiview.propagation import constrained_solver, matting_laplacian, photo_solver, pixel_means
    h, w = 160, 192
    I, S, sun, sky, idx = scene(h, w)
    n = h * w
    L = matting_laplacian(I)
    solver = photo_solver(I, idx)
    est = solver(S.reshape(-1, 3)[idx])
    uniq, vals = pixel_means(idx, S.reshape(-1, 3)[idx])
    d = np.zeros(n)
    d[uniq] = 1.0
    A = (L + sp.diags(d)).tocsc()
    b = np.zeros((n, 3))
    b[uniq] = vals
    ref = np.column_stack([spsolve(A, b[:, c]) for c in range(3)])
    assert np.abs(est - ref).max() < 1e-4 * np.abs(ref).mean()
    other = np.random.default_rng(3).random((len(idx), 3))
    _, vals2 = pixel_means(idx, other)
    b[uniq] = vals2
    ref2 = np.column_stack([spsolve(A, b[:, c]) for c in range(3)])
    assert np.abs(solver(other) - ref2).max() < 1e-4 * np.abs(ref2).mean()
    # without the colour candidates (pyamg's constant alone) the same solution, only slower
    plain = constrained_solver(L, idx, 1.0, n)(S.reshape(-1, 3)[idx])
    assert np.abs(plain - ref).max() < 1e-4 * np.abs(ref).mean()


def test_a_uniform_guide_still_solves():
    """A guide of one colour (its three channels the constant candidate again, linearly dependent) still
    gives the harmonic-like propagation: a constant at the points comes back constant (within 1e-5)."""
    from sunlit.lighting.multiview.propagation import photo_solver
    h, w = 150, 150
    I = np.full((h, w, 3), 0.4)
    idx = np.random.default_rng(0).choice(h * w, 300, replace=False)
    out = photo_solver(I, idx)(np.full((len(idx), 1), 0.7))
    assert np.abs(out - 0.7).max() < 1e-5
