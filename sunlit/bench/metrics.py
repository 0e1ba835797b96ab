"""The papers' metrics (SPEC "Metrics"): MSE and SSIM inside a mask, on linear
images clipped to [0, 1] then sRGB-encoded; angular error of directions."""
from __future__ import annotations

import numpy as np
from skimage.metrics import structural_similarity

from sunlit.colour import linear_to_srgb


def _encode(img):
    return linear_to_srgb(np.clip(np.asarray(img, np.float32), 0.0, 1.0))


def masked_mse(pred, gt, mask) -> float:
    """Mean squared error over the pixels (and channels) where ``mask`` > 0.5."""
    m = np.asarray(mask) > 0.5
    if not m.any():
        return float("nan")
    d = _encode(pred)[m] - _encode(gt)[m]
    return float(np.mean(d ** 2))


def masked_ssim(pred, gt, mask) -> float:
    """Mean of the SSIM map (7x7 window, per channel) over ``mask`` > 0.5."""
    m = np.asarray(mask) > 0.5
    if not m.any():
        return float("nan")
    _, smap = structural_similarity(_encode(pred), _encode(gt), channel_axis=2,
                                    data_range=1.0, full=True)
    return float(smap.mean(axis=2)[m].mean())


def si_mse(pred, gt, mask=None) -> float:
    """Scale-invariant MSE (intrinsic images): ``min_a mean((a pred - gt)^2)``
    over the mask's pixels and all channels (linear values)."""
    p, g = np.asarray(pred, np.float64), np.asarray(gt, np.float64)
    m = np.ones(p.shape[:2], bool) if mask is None else np.asarray(mask) > 0.5
    p, g = p[m].ravel(), g[m].ravel()
    if not p.size:
        return float("nan")
    a = float(p @ g / max(p @ p, 1e-12))
    return float(np.mean((a * p - g) ** 2))


def lmse(pred, gt, mask=None, window: int = 20) -> float:
    """Local MSE (Grosse et al. 2009): scale-invariant squared error summed
    over windows of ``window`` px (stride window/2), each with its own scale,
    divided by the same sum for an all-zero prediction (0 = perfect, 1 = as
    bad as predicting black)."""
    p, g = np.asarray(pred, np.float64), np.asarray(gt, np.float64)
    if p.ndim == 2:
        p, g = p[..., None], g[..., None]
    m = np.ones(p.shape[:2], bool) if mask is None else np.asarray(mask) > 0.5
    h, w = m.shape
    num = den = 0.0
    step = window // 2
    for y in range(0, max(h - window, 0) + 1, step):
        for x in range(0, max(w - window, 0) + 1, step):
            mm = m[y:y + window, x:x + window]
            if mm.sum() < window:
                continue
            pw, gw = p[y:y + window, x:x + window][mm].ravel(), g[y:y + window, x:x + window][mm].ravel()
            a = pw @ gw / max(pw @ pw, 1e-12)
            num += np.sum((a * pw - gw) ** 2)
            den += np.sum(gw ** 2)
    return float(num / den) if den > 0 else float("nan")
