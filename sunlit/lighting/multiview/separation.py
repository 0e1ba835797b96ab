"""Light source separation (multi-view paper §7.2) and the shadow-boundary
inpainting that follows it.

The propagated total illumination ``S_total`` (§7.1) is split into a sun and a
*diffuse* (sky + indirect) image, and the diffuse one into sky and indirect,
each as a matting problem (after Hsu et al.'s white balance under mixed
lighting, the paper's [19]):

- Eqs. 18-19: every term is an intensity ``s = ||S||`` times a chromaticity;
  with ``alpha = s_sun / (s_sun + s_diff)`` the total is the compositing
  ``S_total = alpha F + (1 - alpha) B``, ``F = (s_sun + s_diff) C_sun`` and
  ``B = (s_sun + s_diff) C_diff``;
- ``alpha`` at the points from their §5-§6 values, propagated over the
  ``S_total`` image by Levin et al.'s matting Laplacian
  (:func:`sunlit.lighting.multiview.propagation.propagate_fraction`);
- Eq. 20's least squares (:func:`solve_foreground_background`) for F and B
  given alpha at every pixel: the compositing term, a smoothness term
  ``lambda (F_x^2 + F_y^2 + B_x^2 + B_y^2)`` and the points'
  ``w ((alpha F - S_sun)^2 + ((1 - alpha) B - S_diff)^2)`` with the paper's
  ``lambda = 0.1``, ``w = 0.01`` (:data:`LAMBDA`, :data:`W_POINTS`); then
  ``S_sun = alpha F``, ``S_diff = (1 - alpha) B``. So the sun and the diffuse
  layers take their own colours (the points'), not the total's. By default
  the least squares is solved on the total's chromaticity image and F, B
  scaled back by ``|S|`` (:data:`SMOOTH_COLOURS`): the smoothness then acts on
  the lights' colours, which are smooth across shadow edges as the
  regulariser (and Hsu et al.'s light colours) assume, where the paper's F and
  B, intensity included, step at every one (:func:`split`);
- the same on ``S_diff`` for sky and indirect (:func:`separate`).

Inpainting (§7.2, last paragraph; :func:`inpaint_shadow_boundaries`): the
pixels on edges of the sun image that are not edges of the normal image (the
points' normals propagated over the photo, :func:`propagate_normals`) and their
immediate neighbours are taken out of the reflectance, sky and indirect
images and filled from their neighbours.

Where the paper leaves a detail open, the choices here (each in the docstring
of the function that makes it): the soft compositing term's residual goes back
to the two layers in their shares so that the layers sum to the total exactly;
derivatives are forward differences between pixels of the solved image; the
normals are propagated by the photo's matting Laplacian (Okabe et al.'s
propagation is also image guided); the edge detector is Canny; the holes are
filled harmonically (Laplace's equation, the boundary pixels fixed); the sun
layer takes what the filled layers leave of the total, so the layers still
multiply back to the photo.
"""
from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp

log = logging.getLogger(__name__)

#: Eq. 20's smoothness weight and the points' weight, "for all our results" (§7.2)
LAMBDA = 0.1
W_POINTS = 0.01
#: Eq. 20's F and B smoothed as colours (the default: the least squares on the total's chromaticity image
#: S / |S|, F and B multiplied back by |S|) or in the paper's units (False: F = (s_sun + s_diff) C_sun,
#: which steps at every shadow edge); see :func:`split` and docs/benchmarks.md "§7.2's sun / sky
#: separation" for both measured
SMOOTH_COLOURS = True
#: Canny's hysteresis thresholds on the sun image scaled to 8 bits by its 99th percentile: a step of
#: about 10% (high) / 5% (low) of the sunlit level between neighbouring pixels (Sobel gives 4x the step)
SUN_EDGE_THRESHOLDS = (50, 100)
#: the same on the normal image, each component (n + 1) / 2 in 8 bits: a component changing by 0.16
#: (high) / 0.08 (low) between neighbouring pixels, a crease of about 9 / 4.5 degrees
NORMAL_EDGE_THRESHOLDS = (40, 80)


def share(a, b) -> np.ndarray:
    """Eqs. 18-19's ``alpha = ||a|| / (||a|| + ||b||)`` per row of the (K, 3) arrays (0.5 where both are 0)."""
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    s = na + nb
    return np.where(s > 0, na / np.maximum(s, 1e-12), 0.5)


def gradient_operator(H: int, W: int) -> sp.csr_matrix:
    """``Dx^T Dx + Dy^T Dy`` of forward differences between 4-neighbours (no difference across the border)."""
    def d(n):
        return sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    Dx = sp.kron(sp.eye(H), d(W))
    Dy = sp.kron(d(H), sp.eye(W))
    return (Dx.T @ Dx + Dy.T @ Dy).tocsr()


def solve_foreground_background(S, alpha, idx, fg, bg, lam: float = LAMBDA, w: float = W_POINTS):
    """Eq. 20: the F and B images (H, W, 3) minimising

        sum_i (S^i - (alpha^i F^i + (1 - alpha^i) B^i))^2 + lam (F_x^2 + F_y^2 + B_x^2 + B_y^2)
          + w sum_p (alpha^p F^p - fg^p)^2 + ((1 - alpha^p) B^p - bg^p)^2

    for ``S`` (H, W, 3), ``alpha`` (H, W) and the points' layer values ``fg``, ``bg`` (K, 3) at flat
    pixel indices ``idx`` (several points on one pixel: their mean; ``alpha^p`` is the pixel's).
    Derivatives are forward differences between the solved image's pixels (none across the border). Each
    colour channel is its own problem with one matrix (F and B of a pixel side by side), solved by
    conjugate gradients preconditioned by smoothed-aggregation multigrid (pyamg; set up once for the
    three channels, the two unknowns of a pixel its near-null space) from F = B = S to a relative residual
    of 1e-6. A ridge of 1e-9 keeps F defined where alpha = 0 everywhere around (and B where alpha = 1);
    there ``alpha F`` is 0 whatever F is."""
    import pyamg
    from scipy.sparse.linalg import cg
    H, W = alpha.shape
    n = H * W
    a = np.asarray(alpha, np.float64).ravel()
    b1 = 1.0 - a
    from sunlit.lighting.multiview.propagation import pixel_means
    uniq, vals_f = pixel_means(idx, np.asarray(fg, np.float64))
    _, vals_b = pixel_means(idx, np.asarray(bg, np.float64))
    P = np.zeros(n)
    P[uniq] = w
    # unknowns 2i = F_i, 2i + 1 = B_i: the 2 x 2 block of pixel i is the compositing term's
    # [a^2, a b; a b, b^2] plus the point's w [a^2, 0; 0, b^2], and lam G couples F with F, B with B
    i = np.arange(n)
    rows = np.concatenate([2 * i, 2 * i, 2 * i + 1, 2 * i + 1])
    cols = np.concatenate([2 * i, 2 * i + 1, 2 * i, 2 * i + 1])
    vals = np.concatenate([a * a * (1 + P) + 1e-9, a * b1, a * b1, b1 * b1 * (1 + P) + 1e-9])
    A = (sp.csr_matrix((vals, (rows, cols)), shape=(2 * n, 2 * n))
         + sp.kron(lam * gradient_operator(H, W), sp.eye(2), format="csr")).tocsr()
    s = np.asarray(S, np.float64).reshape(n, 3)
    rhs = np.zeros((2 * n, 3))
    rhs[0::2], rhs[1::2] = a[:, None] * s, b1[:, None] * s
    rhs[2 * uniq] += w * a[uniq, None] * vals_f
    rhs[2 * uniq + 1] += w * b1[uniq, None] * vals_b
    M = pyamg.smoothed_aggregation_solver(A, B=np.kron(np.ones((n, 1)), np.eye(2)), max_coarse=500,
                                           coarse_solver="splu").aspreconditioner()
    x0 = np.repeat(s, 2, axis=0)          # F = B = S: the compositing term met exactly
    x = np.column_stack([cg(A, rhs[:, c], x0=x0[:, c], rtol=1e-6, M=M, maxiter=200)[0] for c in range(3)])
    return x[0::2].reshape(H, W, 3), x[1::2].reshape(H, W, 3)


def split(S, idx, fg, bg, lam: float = LAMBDA, w: float = W_POINTS, colours: bool | None = None, alpha=None):
    """One of §7.2's two matting problems: ``S`` (H, W, 3) as ``fg_layer + bg_layer`` from the points'
    values ``fg``, ``bg`` (K, 3) at ``idx``: alpha at the points (:func:`share`), propagated over ``S``
    by the matting Laplacian (the points' weight w = 1, as Eq. 17's: §7.2 gives none for this step), F and B
    by Eq. 20, the layers ``alpha F`` and ``(1 - alpha) B``.

    Eq. 20's compositing term is soft, so ``alpha F + (1 - alpha) B`` misses ``S`` by a small residual
    ``r``; the paper does not say where it goes. Here F and B both take ``r`` (the layers ``alpha r`` and
    ``(1 - alpha) r``, each its share), then the foreground is clipped to ``[0, S]`` per channel and the
    background is the rest: the layers are non-negative and sum to ``S`` exactly, which the reflectance
    ``I / S`` needs to multiply back to the photo.

    ``colours`` (default :data:`SMOOTH_COLOURS`): the paper's F and B carry the intensity
    ``s_sun + s_diff``, which steps wherever the sun's visibility does; Eq. 20's smoothness then pulls
    B across every shadow edge (and F into the shadows where alpha is not quite 0), against points
    weighted only ``w (1 - alpha)^2``: the layers relax over ~20 px from each edge (the paper's 3.2 MP
    views: ~1% of the width), and where the visibility is blotchy they cannot be smooth at all. With
    ``colours`` the same least squares is solved for ``f = F / |S|`` and ``b = B / |S|`` (the data term
    and the points' terms divided by ``|S|^2`` pixel by pixel, the smoothness on the colours f and b):
    the sun's and the diffuse light's chromaticities, which are smooth across shadow edges as Eq. 20's
    regulariser assumes.

    ``alpha`` (H, W): the foreground's share at every pixel, given (§6's visibility at the pixels,
    :func:`sunlit.lighting.multiview.visibility.sun_share_at_pixels`) instead of propagated."""
    from sunlit.lighting.multiview.propagation import propagate_fraction
    S = np.asarray(S, np.float64)
    alpha = (propagate_fraction(S, idx, share(fg, bg)) if alpha is None else np.clip(alpha, 0, 1)).astype(np.float64)
    # the points' two layers scaled to sum to the image at their pixel (their colours and shares kept):
    # the image is a propagated solution (the diffuse image the rest of the first split), and a point
    # whose own total differs from it would pull F or B past S, clipped there, the other layer left 0
    fg, bg = np.asarray(fg, np.float64), np.asarray(bg, np.float64)
    k = S.reshape(-1, 3)[idx].sum(1) / np.maximum((fg + bg).sum(1), 1e-12)
    fg, bg = fg * k[:, None], bg * k[:, None]
    if SMOOTH_COLOURS if colours is None else colours:
        s = np.maximum(np.linalg.norm(S, axis=-1), 1e-9)
        sp_ = s.ravel()[idx][:, None]
        F, B = solve_foreground_background(S / s[..., None], alpha, idx, fg / sp_, bg / sp_, lam, w)
        F, B = F * s[..., None], B * s[..., None]
    else:
        F, B = solve_foreground_background(S, alpha, idx, fg, bg, lam, w)
    a = alpha[..., None]
    r = S - (a * F + (1 - a) * B)
    front = np.clip(a * (F + r), 0, S)
    return front, S - front


def separate(S_total, idx, sun, sky, ind, lam: float = LAMBDA, w: float = W_POINTS, colours: bool | None = None,
             sun_alpha=None):
    """§7.2: the (S_sun, S_sky, S_ind) images from the total illumination image (H, W, 3) and the points'
    components (K, 3) at flat pixel indices ``idx``: sun against diffuse (sky + indirect), then the
    diffuse image's sky against indirect, each by :func:`split`. The three sum to ``S_total``.
    ``sun_alpha`` (H, W): the sun's share at every pixel, given to the first split."""
    S_sun, S_diff = split(S_total, idx, sun, np.asarray(sky) + np.asarray(ind), lam, w, colours, alpha=sun_alpha)
    S_sky, S_ind = split(S_diff, idx, sky, ind, lam, w, colours)
    return S_sun.astype(np.float32), S_sky.astype(np.float32), S_ind.astype(np.float32)


def propagate_normals(image, idx, normals, solver=None) -> np.ndarray:
    """The points' unit normals (K, 3) at ``idx`` propagated over ``image`` (H, W, 3): the photo's
    matting Laplacian with the points as constraints (§7.1's propagation, ``w = 1``), renormalised. The
    paper propagates them with Okabe et al.'s method, also guided by the photo's edges. ``solver``: the
    :func:`sunlit.lighting.multiview.propagation.photo_solver` of ``image`` and ``idx`` when one was
    made already (§7.1's S_total has the same matrix)."""
    from sunlit.lighting.multiview.propagation import photo_solver
    H, W = image.shape[:2]
    normals = np.asarray(normals, np.float64)
    if len(normals) and np.ptp(normals, axis=0).max() < 1e-12:
        # one normal (a flat scene): the propagation is that constant, which the iterative solve's
        # start already is (pymatting's conjugate gradients then divide 0 by 0)
        return np.broadcast_to(normals[0] / max(np.linalg.norm(normals[0]), 1e-9), (H, W, 3)).copy()
    solver = photo_solver(image, idx) if solver is None else solver
    N = solver(normals).reshape(H, W, 3)
    return N / np.maximum(np.linalg.norm(N, axis=-1, keepdims=True), 1e-9)


def shadow_boundaries(S_sun, normal_image) -> np.ndarray:
    """§7.2's shadow boundaries (H, W) bool: Canny edges of the sun image (its luminance over its 99th
    percentile, 8 bits, :data:`SUN_EDGE_THRESHOLDS`) that are not within a pixel of an edge of the normal
    image (any component, :data:`NORMAL_EDGE_THRESHOLDS`), and their immediate neighbours (3 x 3)."""
    import cv2
    lum = np.asarray(S_sun, np.float64).mean(axis=-1)
    scale = max(float(np.percentile(lum, 99)), 1e-9)
    sun8 = np.clip(255 * lum / scale, 0, 255).astype(np.uint8)
    edges = cv2.Canny(sun8, *SUN_EDGE_THRESHOLDS) > 0
    n8 = np.clip(255 * (np.asarray(normal_image, np.float64) + 1) / 2, 0, 255).astype(np.uint8)
    crease = np.zeros_like(edges)
    for c in range(3):
        crease |= cv2.Canny(np.ascontiguousarray(n8[..., c]), *NORMAL_EDGE_THRESHOLDS) > 0
    k = np.ones((3, 3), np.uint8)
    crease = cv2.dilate(crease.astype(np.uint8), k) > 0
    return cv2.dilate((edges & ~crease).astype(np.uint8), k) > 0


def harmonic_fill(image, hole) -> np.ndarray:
    """``image`` (H, W, C) with the ``hole`` pixels (H, W) bool replaced by the solution of Laplace's
    equation there, the pixels around the hole fixed (4-neighbours; the image's border has none beyond).
    A linear ramp is filled exactly."""
    from scipy.sparse.linalg import spsolve
    img = np.array(image, np.float64)
    H, W = hole.shape
    ys, xs = np.nonzero(hole)
    if not len(ys):
        return img
    num = -np.ones((H, W), int)
    num[ys, xs] = np.arange(len(ys))
    rows, cols, vals = [], [], []
    rhs = np.zeros((len(ys), img.shape[2]))
    deg = np.zeros(len(ys))
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        y2, x2 = ys + dy, xs + dx
        inside = (y2 >= 0) & (y2 < H) & (x2 >= 0) & (x2 < W)
        deg += inside
        i, y2, x2 = np.nonzero(inside)[0], y2[inside], x2[inside]
        j = num[y2, x2]
        unknown = j >= 0
        rows += [i[unknown]]
        cols += [j[unknown]]
        vals += [-np.ones(unknown.sum())]
        np.add.at(rhs, i[~unknown], img[y2[~unknown], x2[~unknown]])
    rows.append(np.arange(len(ys)))
    cols.append(np.arange(len(ys)))
    vals.append(deg)
    A = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(len(ys), len(ys)))
    sol = spsolve(A, rhs)
    img[ys, xs] = sol.reshape(len(ys), -1)
    return img


def inpaint_shadow_boundaries(image, S_total, S_sun, S_sky, S_ind, normal_image):
    """§7.2's inpainting: the :func:`shadow_boundaries` pixels taken out of the reflectance
    ``image / S_total``, the sky and the indirect images and filled from their neighbours
    (:func:`harmonic_fill`). The paper does not say what becomes of the sun layer; here it takes what the
    filled layers leave of the total the filled reflectance implies (``image / R``), so the sun keeps the
    shadow's edge and the layers still multiply back to the photo (where that rest would be negative the
    sky and indirect are scaled down to the total). Returns (S_total, S_sun, S_sky, S_ind) and the mask."""
    hole = shadow_boundaries(S_sun, normal_image)
    if not hole.any():
        return S_total, S_sun, S_sky, S_ind, hole
    img = np.asarray(image, np.float64)
    S = np.asarray(S_total, np.float64)
    R = harmonic_fill(img / np.maximum(S, 1e-6), hole)
    sky, ind = harmonic_fill(np.clip(S_sky, 0, None), hole), harmonic_fill(np.clip(S_ind, 0, None), hole)
    S_new = np.where(hole[..., None], img / np.maximum(R, 1e-6), S)
    S_new = np.where(hole[..., None] & ~(S_new > 1e-6), S, S_new)       # a black photo pixel keeps its total
    diff = sky + ind
    k = np.where(diff > S_new, S_new / np.maximum(diff, 1e-12), 1.0)
    sky, ind = sky * k, ind * k
    sun = np.where(hole[..., None], np.maximum(S_new - sky - ind, 0), S_sun)
    sky, ind = np.where(hole[..., None], sky, S_sky), np.where(hole[..., None], ind, S_ind)
    f = np.float32
    return S_new.astype(f), sun.astype(f), sky.astype(f), ind.astype(f), hole


def light_layers(image, S_total, idx, sun, sky, ind, normals=None, solver=None, sun_alpha=None):
    """§7.2 on one view: (S_total, S_sun, S_sky, S_ind) from the propagated total (H, W, 3) and the
    points' components (K, 3) at ``idx``: :func:`separate` (``sun_alpha``: the sun's share at the pixels,
    given), then, given the points' ``normals`` (K, 3, any one frame), :func:`inpaint_shadow_boundaries`
    on the normals :func:`propagate_normals` gives (``solver``: the photo's, as there)."""
    S_sun, S_sky, S_ind = separate(S_total, idx, sun, sky, ind, sun_alpha=sun_alpha)
    if normals is None:
        return S_total, S_sun, S_sky, S_ind
    N = propagate_normals(image, idx, normals, solver)
    S_total, S_sun, S_sky, S_ind, hole = inpaint_shadow_boundaries(image, S_total, S_sun, S_sky, S_ind, N)
    log.debug("shadow boundaries inpainted: %d pixels (%.1f%%)", hole.sum(), 100 * hole.mean())
    return S_total, S_sun, S_sky, S_ind


__all__ = ["LAMBDA", "W_POINTS", "gradient_operator", "harmonic_fill", "inpaint_shadow_boundaries", "light_layers",
           "propagate_normals", "separate", "shadow_boundaries", "share", "solve_foreground_background",
           "split"]
