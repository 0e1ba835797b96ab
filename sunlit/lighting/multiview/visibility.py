"""Sun visibility at the reconstructed points (multi-view paper §6), and carried to the pixels for §7
(:func:`lights_at_pixels`, :func:`sun_share_at_pixels`; the end of this module).

Each point's candidate reflectances ``R(v) = I / (v S_sun_hat + S_sky + S_ind)``
(Eq. 9), ``v`` in [0, 1], form a curve; points sharing a reflectance have
curves that (nearly) intersect there. The curves are taken to CIE L*a*b*
(sRGB-encoded first, as Lab expects), made piecewise linear (``CURVE_SAMPLES``
samples of ``v``) and parameterised by arc length ``t`` from the shadowed end.
A curve's influence on a colour ``x`` is ``h_perp(d_perp^2 / s_perp^2)
h_par((t_c - proj_t(x))^2 / s_par^2)`` (Eq. 10, Gaussian profiles, ``h_perp``
truncated at ``lambda = 3``); the energy is the overlap of pairs of curves summed
over a 60 x 36 x 36 grid of Lab samples (L* 5-95, a*, b* -25-25: Eqs. 11-12),
maximised by the mean-shift-like update of Eq. 15 with the paper's safeguard
(a step that lowers the energy is halved).

Before the optimisation, as the paper does:

- **orientation separation**: the points' normals are split into three groups,
  the two most frequent orientations and the rest. The paper runs 3-D
  mean-shift on the normals; here the modes are the two highest peaks of the
  normals' histogram over 400 near-uniform directions smoothed by a 15-degree
  kernel (a mean-shift density with that bandwidth, read at fixed directions),
  at least 30 degrees apart, each taking the points within 30 degrees;
- **curve clustering**: each curve's 6-D feature (the Lab of its two ends) is
  clustered by mean-shift with a flat kernel of ``CLUSTER_BANDWIDTH`` Lab
  units (seeds on a grid of that size, as in bin-seeded mean-shift); clusters
  smaller than 1% of the largest are dropped (their points take no part
  further: :attr:`SunVisibility.used` is False); each cluster is replaced by
  its member nearest the cluster's median feature, initialised at its
  members' median ``v_sun_init``; its final ``t`` is given to every member
  (each member's ``v`` is read off its own curve at that arc length).

Parameters: ``(s_par^2, s_perp^2) = (0.1, 5)`` - the paper's Table 1 used
0.01-0.3 and 1-20, scene by scene; 0.1 and 5 are the values two of its four
scenes used. The paper gives no clustering bandwidth ("fixed"): 12 Lab units
was chosen between 6 and 12 on the first multi-view benchmark case (at 6 a
textured wall seen only in the sun split into several clusters whose nearly
parallel curves pulled each other towards the shadowed end: the false
intersections of §6); the other cases check it (docs/benchmarks.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunlit.geometry.pointcloud import orientation_groups

CURVE_SAMPLES = 16
GRID = (60, 36, 36)
GRID_RANGE = ((5.0, 95.0), (-25.0, 25.0), (-25.0, 25.0))
LAMBDA = 3.0
SIGMA_PAR2, SIGMA_PERP2 = 0.1, 5.0
CLUSTER_BANDWIDTH = 12.0


@dataclass
class SunVisibility:
    v_sun: np.ndarray          # (N,) in [0, 1]
    used: np.ndarray           # (N,) bool: in a kept cluster
    group: np.ndarray          # (N,) orientation group 0, 1, 2
    cluster: np.ndarray        # (N,) cluster id within the group (-1: dropped)
    iterations: list           # per group
    n_clusters: list           # per group (kept)


def to_lab(rgb_linear) -> np.ndarray:
    """Linear RGB (..., 3) to CIE L*a*b* (sRGB-encoded, clipped to [0, 1])."""
    from skimage.color import rgb2lab

    from sunlit.colour import linear_to_srgb
    x = np.asarray(rgb_linear, np.float64)
    shp = x.shape
    lab = rgb2lab(linear_to_srgb(np.clip(x, 0, 1)).reshape(-1, 1, 3))
    return lab.reshape(shp)


def candidate_curves(I, sun_hat, diffuse, n: int = CURVE_SAMPLES):
    """Each point's Eq. 9 curve at ``n`` values of v in [0, 1], in Lab: (N, n, 3), the v values, and the
    normalised arc length (N, n) from the shadowed end (v = 0)."""
    v = np.linspace(0.0, 1.0, n)
    R = I[:, None, :] / np.maximum(v[None, :, None] * sun_hat[:, None, :] + diffuse[:, None, :], 1e-9)
    lab = to_lab(R)
    seg = np.linalg.norm(np.diff(lab, axis=1), axis=2)
    s = np.concatenate([np.zeros((len(I), 1)), np.cumsum(seg, axis=1)], axis=1)
    t = s / np.maximum(s[:, -1:], 1e-9)
    return lab, v, t


def _ball_means(tree, data, seeds, radius: float, dense_max: int = 10_000_000):
    """The mean of ``data`` (``tree``: its k-d tree) within ``radius`` of each seed (closed ball) and the
    count; a seed whose ball is empty keeps its place. Vectorised two ways, the same sums: with up to
    ``dense_max`` seed-point distances, by blocks of seeds (``|s|^2 + |x|^2 - 2 s.x`` on centred points,
    the 0/1 membership matrix times ``[data, 1]``: BLAS); beyond, the pairs from the k-d trees and
    ``bincount`` over them (many seeds with small balls)."""
    out, counts = seeds.copy(), np.zeros(len(seeds), np.int64)
    if len(seeds) * len(data) <= dense_max:
        c = data.mean(axis=0)
        X, S = data - c, seeds - c
        x2 = np.einsum("ij,ij->i", X, X)
        X1 = np.concatenate([X, np.ones((len(X), 1))], axis=1)
        for b in range(0, len(S), 512):
            s = S[b:b + 512]
            d2 = np.einsum("ij,ij->i", s, s)[:, None] + x2[None] - 2.0 * (s @ X.T)
            acc = (d2 <= radius * radius).astype(np.float64) @ X1
            n = np.round(acc[:, -1]).astype(np.int64)
            ok = n > 0
            out[b:b + 512][ok] = acc[ok, :-1] / n[ok, None] + c
            counts[b:b + 512] = n
        return out, counts
    from scipy.spatial import cKDTree
    for b in range(0, len(seeds), 2048):
        s = seeds[b:b + 2048]
        pairs = cKDTree(s).sparse_distance_matrix(tree, radius, output_type="ndarray")
        i, x = pairs["i"], data[pairs["j"]]
        n = np.bincount(i, minlength=len(s))
        acc = np.stack([np.bincount(i, weights=x[:, k], minlength=len(s)) for k in range(data.shape[1])], 1)
        ok = n > 0
        out[b:b + 2048][ok] = acc[ok] / n[ok, None]
        counts[b:b + 2048] = n
    return out, counts


def mean_shift(X, bandwidth: float, max_iter: int = 30, max_points: int = 20000, seed: int = 0):
    """Flat-kernel mean-shift with bin seeding: modes and each point's nearest mode.

    Every seed moves to the mean of the points within ``bandwidth`` of it until none moves more than
    1e-3 bandwidth; the seeds, by decreasing count, become modes unless within bandwidth / 2 of a mode
    already taken. Seeds that coincide move together, so each distinct one is moved once."""
    from scipy.spatial import cKDTree
    X = np.asarray(X, np.float64)
    data = X if len(X) <= max_points else X[np.random.default_rng(seed).choice(len(X), max_points, replace=False)]
    tree = cKDTree(data)
    seeds = np.unique(np.round(data / bandwidth), axis=0) * bandwidth
    for _ in range(max_iter):
        uniq, inv = np.unique(seeds, axis=0, return_inverse=True)
        moved, _ = _ball_means(tree, data, uniq, bandwidth)
        new = moved[inv.ravel()]
        done = np.max(np.linalg.norm(new - seeds, axis=1)) < 1e-3 * bandwidth
        seeds = new
        if done:
            break
    counts = tree.query_ball_point(seeds, bandwidth, return_length=True)
    order = np.argsort(-counts)
    _, first = np.unique(seeds[order], axis=0, return_index=True)     # a repeated seed decides as its first
    modes = np.zeros((0, X.shape[1]))
    for k in order[np.sort(first)]:
        if not len(modes) or np.min(np.linalg.norm(modes - seeds[k], axis=1)) > bandwidth / 2:
            modes = np.concatenate([modes, seeds[k][None]])
    label = cKDTree(modes).query(X)[1]
    return modes, label


def _grid():
    axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(GRID_RANGE, GRID)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def _curve_tubes(curves_lab, t_curves, samples, sigma_perp2):
    """For each curve the grid samples within its truncated kernel: (indices, d_perp^2, proj_t)."""
    from scipy.spatial import cKDTree
    tree = cKDTree(samples)
    r = np.sqrt(LAMBDA * sigma_perp2)
    out = []
    for lab, t in zip(curves_lab, t_curves):
        a, b = lab[:-1], lab[1:]
        seg_len = np.linalg.norm(b - a, axis=1)
        # candidates: samples within r of the polyline's points (dense enough: segments are short)
        pts = np.concatenate([a + (b - a) * f for f in np.linspace(0, 1, 4)[:, None, None]])
        idx = np.unique(np.concatenate([np.asarray(i, int) for i in tree.query_ball_point(pts, r + 1e-9)]
                                       + [np.zeros(0, int)]))
        if idx.size == 0:
            out.append((idx, np.zeros(0), np.zeros(0)))
            continue
        x = samples[idx]
        ab = b - a
        rel = x[:, None, :] - a[None]                                   # (S, K, 3)
        u = np.clip(np.einsum("skj,kj->sk", rel, ab) / np.maximum(seg_len ** 2, 1e-12), 0, 1)
        proj = a[None] + u[..., None] * ab[None]
        d2 = np.sum((x[:, None, :] - proj) ** 2, axis=2)
        k = np.argmin(d2, axis=1)
        dp2 = d2[np.arange(len(idx)), k]
        pt = t[k] + u[np.arange(len(idx)), k] * (t[k + 1] - t[k])
        keep = dp2 <= LAMBDA * sigma_perp2
        out.append((idx[keep], dp2[keep], pt[keep]))
    return out


def optimise(tubes, t0, sigma_par2=SIGMA_PAR2, sigma_perp2=SIGMA_PERP2, n_samples=None, max_iter: int = 100,
             tol: float = 1e-3):
    """Eq. 15's iterations from ``t0``; returns the final t and the number of iterations."""
    n_samples = n_samples or int(np.prod(GRID))
    t = np.asarray(t0, np.float64).copy()
    h_perp = [np.exp(-dp2 / sigma_perp2) for _, dp2, _ in tubes]

    def weights(tc):
        A = [hp * np.exp(-(tc[c] - pt) ** 2 / sigma_par2) for c, (hp, (_, _, pt)) in enumerate(zip(h_perp, tubes))]
        T = np.zeros(n_samples)
        T2 = np.zeros(n_samples)
        for (idx, _, _), a in zip(tubes, A):
            np.add.at(T, idx, a)
            np.add.at(T2, idx, a * a)
        return A, T, float(np.sum(T * T - T2))

    A, T, E = weights(t)
    n_it = 0
    for it in range(1, max_iter + 1):
        n_it = it
        new = t.copy()
        for c, ((idx, _, pt), a) in enumerate(zip(tubes, A)):
            w = a * (T[idx] - a)
            if w.sum() > 1e-12:
                new[c] = float(np.sum(pt * w) / w.sum())
        A2, T2_, E2 = weights(new)
        while E2 < E and np.max(np.abs(new - t)) > tol:
            new = 0.5 * (new + t)
            A2, T2_, E2 = weights(new)
        step = np.max(np.abs(new - t))
        t, A, T, E = new, A2, T2_, E2
        if step < tol:
            break
    return t, n_it


def sun_visibility(I, sun_hat, sky, indirect, normals, v_init, usable=None, min_share: float = 0.01):
    """§6 at the points: (N,) arrays of §5 and the proxy's ``v_init``; ``usable`` (N,) limits the points
    taken (e.g. those with a normal). Returns :class:`SunVisibility`."""
    N = len(I)
    usable = np.ones(N, bool) if usable is None else np.asarray(usable, bool)
    lab, vs, tt = candidate_curves(np.asarray(I, np.float64), np.asarray(sun_hat, np.float64),
                                   np.asarray(sky, np.float64) + np.asarray(indirect, np.float64))
    group = orientation_groups(normals)
    v_out = np.asarray(v_init, np.float64).copy()
    used = np.zeros(N, bool)
    cluster = np.full(N, -1)
    samples = _grid()
    iters, ncl = [], []
    lit_end = lab[:, -1]                       # features: the two ends
    feats = np.concatenate([lab[:, 0], lit_end], axis=1)
    for g in range(3):
        members = np.nonzero((group == g) & usable)[0]
        if len(members) < 10:
            iters.append(0)
            ncl.append(0)
            continue
        modes, label = mean_shift(feats[members], CLUSTER_BANDWIDTH)
        sizes = np.bincount(label, minlength=len(modes))
        kept = np.nonzero(sizes >= min_share * sizes.max())[0]
        reps, t0 = [], []
        for k in kept:
            m = members[label == k]
            med = np.median(feats[m], axis=0)
            r = m[np.argmin(np.linalg.norm(feats[m] - med, axis=1))]
            reps.append(r)
            v0 = float(np.median(v_init[m]))
            t0.append(float(np.interp(v0, vs, tt[r])))
        tubes = _curve_tubes(lab[reps], tt[reps], samples, SIGMA_PERP2)
        t_fin, it = optimise(tubes, t0)
        for k, tf in zip(kept, t_fin):
            m = members[label == k]
            # each member's v at arc length tf on its own curve
            v_out[m] = np.array([np.interp(tf, tt[i], vs) for i in m])
            used[m] = True
            cluster[m] = k
        iters.append(it)
        ncl.append(len(kept))
    return SunVisibility(np.clip(v_out, 0, 1), used, group, cluster, iters, ncl)


#: the membrane's weight against the points (w = 1) when the unshadowed sun, the sky and the indirect light
#: are spread over the pixels (:func:`lights_at_pixels`): a smoothing length of about sqrt(30 / 0.2) = 12 px
#: where a fifth of the pixels hold points (the benchmark's views); measured from 1 to 100 on the
#: foliage case (docs/benchmarks.md, "§6's visibility at the pixels")
SMOOTH_LIGHT = 30.0


def pixel_visibility(image, idx, v, epsilon: float = 1e-4) -> np.ndarray:
    """§6's sun visibility at every pixel (H, W) in [0, 1]: the points' ``v`` (K,) at flat pixel indices
    ``idx`` propagated over the photo ``image`` (H, W, 3) by its matting Laplacian (w = 1, as §7.1's
    constraints). The visibility is the one quantity of the lights with the photo's edges (the shadows'),
    and it is nearly constant elsewhere: where all the points of a region are lit, ``v = 1`` is in the
    Laplacian's null space and comes back exactly, whatever the region's texture."""
    from sunlit.lighting.multiview.propagation import constrained_solve, matting_laplacian
    H, W = image.shape[:2]
    x = constrained_solve(matting_laplacian(image, epsilon), idx, np.asarray(v, np.float64)[:, None], 1.0, H * W)
    return np.clip(x[:, 0], 0, 1).reshape(H, W)


def smooth_at_pixels(idx, values, H: int, W: int, lam: float = SMOOTH_LIGHT) -> np.ndarray:
    """The points' ``values`` (K, C) spread over an H x W view as a membrane: ``argmin lam |grad x|^2 + sum_p
    (x_p - v_p)^2`` (forward differences; several points on a pixel: their mean). No image guide: it
    keeps the photo's texture out and averages the points' noise (their normals' scatter). A column that
    is one constant at every point is that constant everywhere (the solution; the iterative solve would
    divide 0 by 0 on an all-zero one)."""
    from sunlit.lighting.multiview.propagation import constrained_solve
    from sunlit.lighting.multiview.separation import gradient_operator
    vals = np.asarray(values, np.float64)
    out = np.broadcast_to(vals[:1] if len(vals) else np.zeros((1, vals.shape[1])), (H * W, vals.shape[1])).copy()
    vary = np.ptp(vals, axis=0) > 1e-12 if len(vals) else np.zeros(vals.shape[1], bool)
    if vary.any():
        out[:, vary] = constrained_solve(lam * gradient_operator(H, W), idx, vals[:, vary], 1.0, H * W)
    return out.reshape(H, W, -1)


def lights_at_pixels(image, idx, v, sun_hat, sky, ind, lam: float = SMOOTH_LIGHT):
    """The sun, sky and indirect layers (H, W, 3) of a view from its points' §5-§6 values at flat pixel
    indices ``idx``: ``S_sun = v S_sun_hat`` with §6's visibility ``v`` (K,) propagated over the photo
    (:func:`pixel_visibility`), the unshadowed sun ``sun_hat``, the sky and the indirect light (K, 3)
    spread without the photo (:func:`smooth_at_pixels`, clipped at 0).

    The paper (§7.1, Eq. 17) propagates ``S_total = v S_sun_hat + S_sky + S_ind`` over the photo with
    Bousseau et al.'s planar-reflectance model, then splits it by two matting problems (§7.2). With
    COLMAP's sparse points instead of PMVS's dense ones, ``S_total`` between the points follows the
    photo's texture (the local linear model has no term against it), the points' own scatter (their
    normals' noise in ``S_sun_hat``) is carried to the pixels, and §7.2's share propagated over that
    total takes both along: on the foliage benchmark the sunlit brick facades got the bricks' pattern in
    the sun layer and the pixels' sun IoU was 0.70 where §6's at the points was 0.92 (docs/benchmarks.md,
    "§6's visibility at the pixels"). Of the lights only the visibility has the photo's edges (the
    shadows'); the unshadowed sun (a cosine), the sky and the indirect light are smooth. So here the
    visibility alone is propagated over the photo, the rest is spread as a smooth membrane, and the layers
    come out with their own colours (what §7.2's separation is for)."""
    H, W = image.shape[:2]
    vp = pixel_visibility(image, idx, v)
    light = np.clip(smooth_at_pixels(idx, np.concatenate([np.asarray(a, np.float64) for a in (sun_hat, sky, ind)], 1),
                                     H, W, lam), 0, None)
    f = np.float32
    return (vp[..., None] * light[..., :3]).astype(f), light[..., 3:6].astype(f), light[..., 6:].astype(f)


def sun_share_at_pixels(lights) -> np.ndarray:
    """§7.2's ``alpha = s_sun / (s_sun + s_diff)`` (H, W) of the (sun, sky, indirect) layers
    :func:`lights_at_pixels` gives (0.5 where all are 0): the sun's share from §6's visibility at the
    pixels, for §7.2's separation of the propagated total in place of the share at the points propagated
    over that total (which takes the total's texture along)."""
    sun = np.linalg.norm(lights[0], axis=-1)
    diff = np.linalg.norm(lights[1] + lights[2], axis=-1)
    tot = sun + diff
    return np.where(tot > 0, sun / np.maximum(tot, 1e-12), 0.5)


__all__ = ["SMOOTH_LIGHT", "SunVisibility", "candidate_curves", "lights_at_pixels", "mean_shift", "optimise",
           "pixel_visibility", "smooth_at_pixels", "sun_share_at_pixels", "sun_visibility", "to_lab"]
