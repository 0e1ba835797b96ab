"""Image-guided propagation of the points' illumination to every pixel
(multi-view paper §7).

- ``propagate_illumination`` (§7.1, Eq. 17): Bousseau et al.'s planar
  reflectance assumption makes the illumination of a small window a linear
  function of the image's colour (``s = a^T I`` per window), whose
  least-squares energy is a matting-Laplacian-type quadratic form ``M``;
  here ``M`` is Levin et al.'s closed-form matting Laplacian of the image
  (``pymatting.cf_laplacian``, 3 x 3 windows, which adds an offset to the
  per-window linear model: a superset of Bousseau's), and the points'
  ``S_total`` constrain the pixels they project to with the paper's
  ``w = 1``. Each colour channel is solved separately, as in the paper.
  Bousseau's own form (no offset, :func:`illumination_laplacian`) was
  measured against it (docs/benchmarks.md, "§7.1 with Bousseau's model"):
  better on the benchmark's three cases and the real capture's patches,
  but outside its planar model it fails - a reflectance textured in
  intensity alone comes back 9.6% off (Levin's 2.4%), and a constant
  illumination at the points does not come back constant (up to 0.5 off
  at 0.7) - so it is not the default.
- ``propagate_fraction`` (§7.2's matting step): a fraction at the points
  propagated by the matting Laplacian of a guide; the separation itself (Eq. 20's
  least squares, the shadow-boundary inpainting) is
  :mod:`sunlit.lighting.multiview.separation`.
"""
from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import cg, splu

from sunlit.errors import ParameterError

log = logging.getLogger(__name__)


def constraint_pixels(view_camera, world_to_camera, points, visible):
    """Pixel indices (row-major, flat) of the ``visible`` points in the view, and which points they are."""
    P = np.asarray(points, np.float64)[visible]
    Xc = P @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
    q = view_camera.project(Xc)
    W, H = view_camera.width, view_camera.height
    ok = (Xc[:, 2] > 0) & (q[:, 0] >= 0) & (q[:, 0] < W) & (q[:, 1] >= 0) & (q[:, 1] < H)
    col, row = np.floor(q[ok, 0]).astype(int), np.floor(q[ok, 1]).astype(int)
    return row * W + col, np.nonzero(visible)[0][ok]


def pixel_means(idx, values):
    """The constrained pixels (sorted flat indices) and the mean of the values (K, C) of the points on each."""
    uniq, inv = np.unique(idx, return_inverse=True)
    vals = np.zeros((len(uniq), values.shape[1]))
    np.add.at(vals, inv, values)
    return uniq, vals / np.bincount(inv)[:, None]


#: conjugate gradients' relative residual for the large systems (``constrained_solver``)
RTOL = 1e-6


def constrained_solver(L, idx, w: float, n: int, guide=None, rtol: float = RTOL):
    """The solver of ``argmin x^T L x + w sum_p (x_p - v_p)^2`` for the constrained pixels ``idx``: a function
    of the values (K, C) at ``idx`` (several points on a pixel: their mean) returning x (n, C). The matrix
    ``L + w D`` is set up once, so that several right-hand sides with the same Laplacian and constraints
    (§7.1's S_total and the normals' propagation over the same photo) share it.

    Small systems (n <= 20 000) are solved directly. Larger ones by conjugate gradients from the nearest
    constraint's value, preconditioned by smoothed-aggregation multigrid (pyamg) whose near-null space is
    the matting Laplacian's own: a constant and the ``guide``'s three channels (H, W, 3, scaled to [0, 1]
    as :func:`matting_laplacian` scales it), the per-window ``a^T I + b`` that the Laplacian leaves free.
    Against the incomplete Cholesky preconditioner this replaces (pymatting's, the factorisation alone as
    costly as the iterations), on the 3.2 MP view's 300k-pixel systems: 2.2 s of setup instead of 3.5-4 s,
    and at the same ``rtol`` (1e-6) an error against a tight solve 5-10x smaller at the 99th percentile
    (docs/benchmarks.md, "Multi-view rich intrinsics at 3.2 MP, round 3"). Without a guide the candidates
    are the constant alone (pyamg's default, which converges slowly on the matting Laplacian). Should the
    multigrid-preconditioned solve not converge in 400 iterations, the incomplete Cholesky one is used."""
    if len(idx) == 0:
        raise ParameterError("no reconstructed point projects into the view: nothing to propagate")
    uniq = np.unique(idx)
    d = np.zeros(n)
    d[uniq] = w
    A = (L + sp.diags(d)).tocsr()
    if n <= 20_000:
        lu = splu(A.tocsc())
        direct = True
    else:
        direct = False
        ml = _multigrid(A, n, guide)

    def solve(values):
        u, vals = pixel_means(idx, np.asarray(values, np.float64))
        b = np.zeros((n, vals.shape[1]))
        b[u] = w * vals
        if direct:
            return lu.solve(b)
        x0 = _nearest_fill(u, vals, n)
        out = np.empty_like(b)
        M = ml.aspreconditioner()
        for c in range(b.shape[1]):
            out[:, c], info = cg(A, b[:, c], x0=_galerkin_start(A, b[:, c], [x0[:, c]] + solved[-8:]), rtol=rtol,
                                 M=M, maxiter=400)
            if info != 0:
                log.warning("the multigrid-preconditioned solve did not converge (%d); incomplete Cholesky instead",
                            info)
                return _ichol_solve(A, b, x0, rtol)
            solved.append(out[:, c])
        return out
    solved = []
    return solve


def _galerkin_start(A, b, basis):
    """The start of an iterative solve of ``A x = b``: the combination of the ``basis`` vectors (the nearest
    constraint's fill and the solutions of earlier right-hand sides with the same matrix) nearest to the
    solution in A's norm (``Z^T A Z y = Z^T b``). Never farther from it in that norm than the first basis
    vector alone; the three channels of an illumination are much alike, so the second and third channels
    start near their solution (16, 9, 7 iterations instead of 16 each on the 3.2 MP view's S_total)."""
    Z = np.column_stack(basis)
    if Z.shape[1] == 1:
        return Z[:, 0]
    Z = Z / np.maximum(np.linalg.norm(Z, axis=0), 1e-300)
    y = np.linalg.lstsq(Z.T @ (A @ Z), Z.T @ b, rcond=1e-10)[0]
    return Z @ y


def _multigrid(A, n, guide):
    """pyamg's smoothed-aggregation hierarchy of ``A`` with the constant and the ``guide``'s channels as its
    near-null space (:func:`constrained_solver`), symmetric Gauss-Seidel smoothing."""
    import pyamg
    B = np.ones((n, 1))
    if guide is not None:
        g = np.asarray(guide, np.float64).reshape(n, -1)
        g = np.clip(g / max(float(np.percentile(g, 99)), 1e-6), 0, 1)
        B = np.column_stack([B, g])
    sgs = ("gauss_seidel", {"sweep": "symmetric"})
    return pyamg.smoothed_aggregation_solver(A, B=B, max_coarse=500, coarse_solver="splu",
                                             presmoother=sgs, postsmoother=sgs)


def _ichol_solve(A, b, x0, rtol):
    """Conjugate gradients with pymatting's incomplete Cholesky preconditioner (the solver of its
    closed-form matting), one column of ``b`` at a time."""
    from sunlit.compiled import import_pymatting
    pm = import_pymatting()
    M = pm.ichol(A.tocsc())
    return np.column_stack([pm.cg(A, b[:, c], x0=x0[:, c], rtol=rtol, M=M) for c in range(b.shape[1])])


def constrained_solve(L, idx, values, w: float, n: int, guide=None):
    """argmin x^T L x + w sum_p (x_p - v_p)^2 per column of ``values`` (several points on a pixel: their
    mean); :func:`constrained_solver` for one set of values."""
    return constrained_solver(L, idx, w, n, guide)(values)


def _nearest_fill(idx, vals, n, width=None):
    """A start for the iterative solve: each pixel the value of the constraint with the nearest flat index."""
    order = np.argsort(idx)
    pos = np.clip(np.searchsorted(idx[order], np.arange(n)), 0, len(idx) - 1)
    return vals[order][pos]


def matting_laplacian(image, epsilon: float = 1e-4):
    """Levin et al.'s matting Laplacian of ``image`` (3 x 3 windows)."""
    from sunlit.compiled import import_pymatting
    cf_laplacian = import_pymatting().cf_laplacian
    img = np.asarray(image, np.float64)
    scale = max(float(np.percentile(img, 99)), 1e-6)      # the guide in [0, 1]: epsilon is relative to it
    return cf_laplacian(np.clip(img / scale, 0, 1), epsilon=epsilon, radius=1)


def _inv3(G):
    """The inverses of a stack of 3 x 3 matrices (..., 3, 3) by their adjugates (numpy's batched inverse
    is many times slower on small matrices)."""
    a, b, c = G[..., 0, 0], G[..., 0, 1], G[..., 0, 2]
    d, e, f = G[..., 1, 0], G[..., 1, 1], G[..., 1, 2]
    g, h, i = G[..., 2, 0], G[..., 2, 1], G[..., 2, 2]
    A = np.stack([np.stack([e * i - f * h, c * h - b * i, b * f - c * e], -1),
                  np.stack([f * g - d * i, a * i - c * g, c * d - a * f], -1),
                  np.stack([d * h - e * g, b * g - a * h, a * e - b * d], -1)], -2)
    det = a * A[..., 0, 0] + b * A[..., 1, 0] + c * A[..., 2, 0]
    return A / det[..., None, None]


def illumination_laplacian(image, epsilon: float = 1e-4):
    """Bousseau et al.'s quadratic form for §7.1 (3 x 3 windows): in each window the illumination is
    ``s = a^T I`` - no offset - so that ``s^T M s = sum_w min_a |s_w - X_w a|^2 + epsilon |a|^2`` with
    ``M_w = Id - X_w (X_w^T X_w + epsilon Id)^-1 X_w^T`` (``X_w`` the window's 9 colours, the guide scaled
    to [0, 1] by its 99th percentile as :func:`matting_laplacian`'s). Its null space is an illumination
    whose reflectance ``I / s`` lies on a plane off the origin (``n^T R = 1``: ``s = n^T I``), the
    planar reflectance assumption the paper takes from Bousseau et al. Built by the 25 offsets
    between a window's pixels (each pixel pair's sum over the windows holding both)."""
    img = np.asarray(image, np.float64)
    img = np.clip(img / max(float(np.percentile(img, 99)), 1e-6), 0, 1)
    H, W = img.shape[:2]
    h, w = H - 2, W - 2
    X = np.stack([img[dy:dy + h, dx:dx + w] for dy in range(3) for dx in range(3)], axis=2)   # (h, w, 9, 3)
    Xt = np.swapaxes(X, -1, -2)
    G = Xt @ X + epsilon * np.eye(3)
    M = -((X @ _inv3(G)) @ Xt)                                                  # (h, w, 9, 9)
    M[..., np.arange(9), np.arange(9)] += 1.0
    rows, cols, vals = [], [], []
    pix = np.arange(H * W).reshape(H, W)
    acc = {}
    for k in range(9):
        ky, kx = divmod(k, 3)
        for m in range(9):
            my, mx = divmod(m, 3)
            off = (my - ky, mx - kx)
            a = acc.setdefault(off, np.zeros((H, W)))
            a[ky:ky + h, kx:kx + w] += M[..., k, m]          # the entry (p, p + off), p = window origin + k
    for (oy, ox), a in acc.items():
        y0, y1 = max(0, -oy), min(H, H - oy)
        x0, x1 = max(0, -ox), min(W, W - ox)
        rows.append(pix[y0:y1, x0:x1].ravel())
        cols.append(pix[y0 + oy:y1 + oy, x0 + ox:x1 + ox].ravel())
        vals.append(a[y0:y1, x0:x1].ravel())
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(H * W, H * W))


def photo_solver(image, idx, w: float = 1.0, L=None):
    """:func:`constrained_solver` of ``image``'s matting Laplacian (or ``L``) with the pixels ``idx``
    constrained: one set-up for every propagation over the same photo and pixels (§7.1's S_total, the
    normals of §7.2's inpainting)."""
    H, W = image.shape[:2]
    L = matting_laplacian(image) if L is None else L
    return constrained_solver(L, idx, w, H * W, guide=image)


def propagate_illumination(image, idx, s_total, w: float = 1.0, L=None, solver=None) -> np.ndarray:
    """§7.1: ``S_total`` at every pixel from the points' values ``s_total`` (K, 3) at flat pixel indices
    ``idx`` (K,), guided by ``image`` (H, W, 3); ``L`` another quadratic form (e.g.
    :func:`illumination_laplacian`); ``solver`` one :func:`photo_solver` made for these (set up once for
    several propagations)."""
    H, W = image.shape[:2]
    solver = photo_solver(image, idx, w, L) if solver is None else solver
    out = solver(np.asarray(s_total, np.float64))
    return np.clip(out, 1e-6, None).reshape(H, W, 3).astype(np.float32)


def propagate_fraction(guide, idx, fraction, w: float = 1.0) -> np.ndarray:
    """§7.2's matting step: a fraction in [0, 1] at the points (K,) propagated over ``guide`` (H, W, 3)."""
    H, W = guide.shape[:2]
    a = constrained_solve(matting_laplacian(guide), idx, np.asarray(fraction, np.float64)[:, None], w, H * W,
                          guide=guide)
    return np.clip(a[:, 0], 0, 1).reshape(H, W).astype(np.float32)


def guided_upsample(guide_low, target_low, guide_full, radius: int = 2, epsilon: float = 1e-4) -> np.ndarray:
    """``target_low`` (h, w), or (h, w, k): k targets sharing the guide, carried to the size of ``guide_full``
    (H, W, 3) by the propagation's own local model: in each (2 radius + 1)^2 window of the small image the
    target is ``a^T I + b`` in the guide (He et al.'s guided filter with a colour guide, ``epsilon`` relative
    to the guide's 99th percentile, as :func:`matting_laplacian`'s), the mean coefficients are resized to the
    full image (bilinear, pixel centres aligned) and applied to the full-resolution guide: He & Sun's fast
    guided filter. Edges of the full image come back sharp where the small solution follows the guide.
    The guide's window statistics are computed once for all k targets."""
    import cv2
    I = np.asarray(guide_low, np.float32)
    Ifull = np.asarray(guide_full, np.float32)
    scale = max(float(np.percentile(I, 99)), 1e-6)
    I, Ifull = I / np.float32(scale), Ifull / np.float32(scale)
    p = np.asarray(target_low, np.float32)
    flat = p.ndim == 2
    p = p[..., None] if flat else p
    k = (2 * radius + 1, 2 * radius + 1)

    def box(x):     # float64 sums: the variances are differences of near-equal means
        return cv2.boxFilter(np.asarray(x, np.float64), -1, k, normalize=True, borderType=cv2.BORDER_REFLECT)
    mI = np.stack([box(I[..., c]) for c in range(3)], -1)
    mp = np.stack([box(p[..., t]) for t in range(p.shape[-1])], -1)
    cov = np.stack([np.stack([box(I[..., c] * p[..., t]) for t in range(p.shape[-1])], -1) for c in range(3)], -2)
    cov -= mI[..., :, None] * mp[..., None, :]                    # (h, w, 3, k)
    var = np.empty(I.shape[:2] + (3, 3))
    for i in range(3):
        for j in range(i, 3):
            var[..., i, j] = var[..., j, i] = box(I[..., i] * I[..., j]) - mI[..., i] * mI[..., j]
    var += epsilon * np.eye(3)
    # one (3, 1) right-hand side per call: numpy's batched solve with a square (3, 3) one is many times slower
    a = np.stack([np.linalg.solve(var, cov[..., t:t + 1])[..., 0] for t in range(p.shape[-1])], -1)   # (h, w, 3, k)
    b = mp - np.einsum("hwc,hwck->hwk", mI, a)
    H, W = Ifull.shape[:2]

    def up(x):
        return cv2.resize(box(x).astype(np.float32), (W, H), interpolation=cv2.INTER_LINEAR)
    out = np.empty((H, W, p.shape[-1]), np.float32)
    for t in range(p.shape[-1]):
        out[..., t] = up(b[..., t])
        for c in range(3):
            out[..., t] += up(a[..., c, t]) * Ifull[..., c]
    return out[..., 0] if flat else out


__all__ = ["RTOL", "constrained_solve", "constrained_solver", "constraint_pixels", "guided_upsample",
           "illumination_laplacian", "matting_laplacian", "photo_solver", "pixel_means", "propagate_fraction",
           "propagate_illumination"]
