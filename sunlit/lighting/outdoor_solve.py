"""The outdoor paper's illumination solve for diffuse materials (§2.3.1,
Eq. 14), as one bounded linear least-squares problem.

For every sample pixel p of material stroke k and channel c:

    P_sun[p] L_sun[c] + P_sky[p] L_sky[c] - I[p, c] (1 / rho[k, c]) = -E_obj[p, c]

with ``P_sun = s_sun (n . l)`` (sun visibility times cosine), ``P_sky`` the
sky's SH irradiance factor (Eq. 10) and ``E_obj`` the surroundings' term.
The daylight colour constraints ``L_sun(R) >= L_sun(G) >= L_sun(B) >= 0``
and ``0 <= L_sky(R) <= L_sky(G) <= L_sky(B)`` become bounds by writing the
ordered channels as sums of non-negative increments (``L_sun(B) = u0``,
``L_sun(G) = u0 + u1``, ``L_sun(R) = u0 + u1 + u2``; likewise the sky from R
up); ``1 / rho >= min_inv_rho`` is a bound (the paper: >= 1 physically,
5 as its visual default).

The problem has only ``6 + 3K`` unknowns, so it is solved on its normal
equations: ``A^T A`` (small, dense) through a Cholesky factor ``R``, and
``scipy.optimize.lsq_linear`` on ``min ||R x - R^-T A^T b||`` with the bounds
- the same minimiser as on ``A`` itself, without the 3N-row matrix in the
bounded solver (measured in docs/benchmarks.md against the paper's 3.0 s for
340 x 340 samples).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.linalg import cho_factor, solve_triangular
from scipy.optimize import lsq_linear

from sunlit.errors import ParameterError


@dataclass
class DiffuseSolve:
    sun: np.ndarray          # L_sun (RGB)
    sky: np.ndarray          # L_z^sky (RGB)
    albedo: np.ndarray       # (K, 3) rho per stroke
    rms: float               # residual of Eq. 14, root mean square over the samples


def _increments_to_channels(x, reverse):
    c = np.cumsum(x)          # (u0, u0+u1, u0+u1+u2)
    return c[::-1] if reverse else c


def solve_diffuse(I, P_sun, P_sky, E_obj, stroke, min_inv_rho: float = 1.0) -> DiffuseSolve:
    """Eq. 14 for samples (N) with RGB values ``I`` (N, 3), ``P_sun``,
    ``P_sky`` (N,), ``E_obj`` (N, 3) and integer material labels ``stroke``
    (N,) in 0..K-1. Returns the sun and sky (RGB) and one albedo per stroke."""
    I = np.asarray(I, np.float64).reshape(-1, 3)
    n = len(I)
    P_sun = np.asarray(P_sun, np.float64).reshape(n)
    P_sky = np.asarray(P_sky, np.float64).reshape(n)
    E_obj = np.asarray(E_obj, np.float64).reshape(n, 3)
    stroke = np.asarray(stroke).reshape(n)
    if n == 0:
        raise ParameterError("no samples: give material strokes over lit and shadowed pixels")
    if not all(np.all(np.isfinite(a)) for a in (I, P_sun, P_sky, E_obj)):
        raise ParameterError("the samples contain NaN/inf values")
    labels, k_of = np.unique(stroke, return_inverse=True)
    K = len(labels)
    # columns: u0..u2 (sun increments from B up to R), w0..w2 (sky increments
    # from R up to B), inv_rho[k, c]. Channel c (0 R, 1 G, 2 B) of the sun is
    # u0 + ... + u_(2-c); of the sky w0 + ... + w_c.
    rows, cols, vals = [], [], []
    idx = np.arange(n)

    def add(r, col, v):
        rows.append(r)
        cols.append(np.broadcast_to(col, r.shape))
        vals.append(v)

    for c in range(3):
        r = 3 * idx + c
        for j in range(3 - c):
            add(r, j, P_sun)
        for j in range(c + 1):
            add(r, 3 + j, P_sky)
        add(r, 6 + 3 * k_of + c, -I[:, c])
    A = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(3 * n, 6 + 3 * K))
    b = -E_obj.reshape(-1)
    G = (A.T @ A).toarray()
    g = A.T @ b
    G += np.eye(G.shape[0]) * 1e-12 * max(np.trace(G), 1.0)
    R, _ = cho_factor(G, lower=False)
    R = np.triu(R)
    rhs = solve_triangular(R, g, trans="T", lower=False)
    lo = np.r_[np.zeros(6), np.full(3 * K, float(min_inv_rho))]
    sol = lsq_linear(R, rhs, bounds=(lo, np.full(6 + 3 * K, np.inf)), method="bvls")
    x = sol.x
    sun = _increments_to_channels(x[0:3], reverse=True)    # (R, G, B) with R largest
    sky = _increments_to_channels(x[3:6], reverse=False)   # (R, G, B) with B largest
    inv_rho = x[6:].reshape(K, 3)
    res = A @ x - b
    return DiffuseSolve(sun=sun, sky=sky, albedo=1.0 / inv_rho, rms=float(np.sqrt(np.mean(res ** 2))))


__all__ = ["DiffuseSolve", "solve_diffuse"]
