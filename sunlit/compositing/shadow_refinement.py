"""Shadow refinement (projective-shading paper §3.3), two steps.

1. ``match_shadow_darkness`` (global, after Valença et al.): the rendered
   shadow-catcher ratio R is rescaled as ``R' = 1 - k (1 - R)`` per channel on
   pixels the photo shows sunlit, with ``k`` chosen so the core of the virtual
   shadow (the 5th percentile of R over it) is as dark as the real shadows
   nearby: ``1 - k (1 - R_core) = S_shadow / S_lit`` (medians of the shading
   of the 400 shadowed / sunlit plane pixels nearest the object). ``k`` is
   kept within [0.5, 2] so a bad estimate cannot erase or blacken a shadow.
   Pixels in real shadow are left alone (the sunlight map is already dark
   there, which is what keeps shadows from doubling).
2. ``diffusion_inpaint`` (optional): SDEdit-style guided inpainting of the
   virtual-shadow mask with a local latent-diffusion inpainting model through
   ``diffusers`` - noise for the last 20 of 100 steps (strength 0.2), prompt
   "A photorealistic, highly detailed image with hard shadows", guidance 7.5.
   Nothing is downloaded: the user gives a model folder. Without it the
   default keeps the photo's own texture (the ratio multiplies the photo; it
   is never replaced by estimated albedo).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sunlit.errors import InputFileError, MissingDependencyError
from sunlit.geometry.pixels import median_near

PROMPT = "A photorealistic, highly detailed image with hard shadows"


def real_shadow_ratio(shading, lit, shadow, at, n: int = 400):
    """``S_shadow / S_lit`` per channel from the plane pixels nearest ``at``; None if
    either class is missing.

    Parameters
    ----------
    shading : (H, W, 3) shading of the photo
    lit, shadow : (H, W) bool sunlit / shadowed plane pixels
    at : (col, row) pixel, the object's insertion point
    n : int
        Each median is over the ``n`` pixels of the class nearest ``at``.

    Returns
    -------
    (3,) float array in [0, 1], or None when either class has fewer than 20
    pixels.

    References
    ----------
    Projective-shading paper, §3.3 (first step: align virtual shadows with
    nearby real shadows).
    """
    if shadow.sum() < 20 or lit.sum() < 20:
        return None
    s_shadow, s_lit = (median_near(shading, mask, at, n) for mask in (shadow, lit))
    return np.clip(s_shadow / np.maximum(s_lit, 1e-9), 0.0, 1.0)


def virtual_shadow_mask(ratio, threshold: float = 0.98):
    """Where the rendered ratio darkens the plane: the virtual shadow.

    Parameters
    ----------
    ratio : (H, W, C >= 3) shadow-catcher ratio ``R``
    threshold : float
        A pixel is in the shadow when the mean of ``R``'s RGB is below it.

    Returns
    -------
    (H, W) bool

    References
    ----------
    Projective-shading paper, §3.3 (the shadow mask ``M^T``).
    """
    R = np.asarray(ratio, np.float32)[..., :3]
    return R.mean(axis=2) < threshold


def match_shadow_darkness(ratio, lit, real_ratio, k_range=(0.5, 2.0)):
    """Step 1; returns ``(R', k)`` (k per channel, 1 where nothing was changed).

    Parameters
    ----------
    ratio : (H, W, C >= 3) shadow-catcher ratio ``R``; RGB is used
    lit : (H, W) bool plane pixels the photo shows sunlit
    real_ratio : (3,) ``S_shadow / S_lit`` (:func:`real_shadow_ratio`), or None
    k_range : (float, float)
        Bounds on ``k``.

    Returns
    -------
    R' : (H, W, 3) float32 ratio; only sunlit pixels with ``R < 1`` change,
        ``1 - k (1 - R)`` clipped to [0, 1]
    k : (3,) float; all 1 (``R`` unchanged) when ``real_ratio`` is None or
        fewer than 20 sunlit pixels are in the virtual shadow

    References
    ----------
    Projective-shading paper, §3.3 (first step, after Valença et al.).
    """
    R = np.asarray(ratio, np.float32)[..., :3].copy()
    virt = virtual_shadow_mask(R) & lit
    if real_ratio is None or virt.sum() < 20:
        return R, np.ones(3)
    core = np.percentile(R[virt], 5, axis=0)
    k = np.clip((1.0 - np.asarray(real_ratio)) / np.maximum(1.0 - core, 1e-3), *k_range)
    lit3 = lit[..., None] & (R < 1.0)
    R = np.where(lit3, np.clip(1.0 - k * (1.0 - R), 0.0, 1.0), R)
    return R.astype(np.float32), k


def require_diffusion(model_path):
    """Check, before any rendering, that step 2 can run: the model folder exists
    and diffusers / torch import. Raises a one-line error otherwise.

    Parameters
    ----------
    model_path : str or Path
        Folder of a local diffusers inpainting model.

    Returns
    -------
    None

    Raises
    ------
    InputFileError
        ``model_path`` is not a folder.
    MissingDependencyError
        torch or diffusers cannot be found (checked without importing them).

    References
    ----------
    Projective-shading paper, §3.3 (second step).
    """
    model_path = Path(model_path)
    if not model_path.is_dir():
        raise InputFileError(f"--diffusion-model {model_path}: not a folder (a local diffusers "
                             "inpainting model, e.g. a saved StableDiffusionInpaintPipeline)")
    import importlib.util
    for name in ("torch", "diffusers"):
        if importlib.util.find_spec(name) is None:
            raise MissingDependencyError(
                f"shadow inpainting needs diffusers and torch ({name} is missing): "
                "pip install diffusers torch transformers, or leave out --diffusion-model")


def diffusion_inpaint(image_srgb, mask, model_path, seed: int = 0, steps: int = 100,
                      strength: float = 0.2, guidance: float = 7.5, prompt: str = PROMPT):
    """Step 2 with a local ``diffusers`` inpainting model; returns the sRGB image
    with the masked region replaced. Raises a one-line error when diffusers /
    torch or the model folder is missing.

    Parameters
    ----------
    image_srgb : (H, W, 3) sRGB-encoded guidance image, clipped to [0, 1]
    mask : (H, W) inpainting region ``M^T`` (non-zero = inpaint)
    model_path : str or Path
        Local ``StableDiffusionInpaintPipeline`` folder (loaded with
        ``local_files_only``; nothing is downloaded).
    seed : int
        Seed of the torch generator.
    steps : int
        Denoising steps (100).
    strength : float
        Share of the steps that are noised and denoised (0.2: the last 20).
    guidance : float
        Classifier-free guidance scale (7.5).
    prompt : str

    Returns
    -------
    (H, W, 3) float32 sRGB in [0, 1]: the model's output inside ``mask``,
    ``image_srgb`` elsewhere.

    Raises
    ------
    InputFileError
        ``model_path`` is not a folder.
    MissingDependencyError
        torch, diffusers or PIL is missing.

    Notes
    -----
    Runs on CUDA when available, else on the CPU. The image is resized to
    a multiple of 8 (at least 64) a side for the model, and the output back
    to (H, W) before it is pasted.

    References
    ----------
    Projective-shading paper, §3.3 (guided inpainting); Meng et al.,
    "SDEdit: guided image synthesis and editing with stochastic
    differential equations", ICLR 2022; Rombach et al., "High-resolution
    image synthesis with latent diffusion models", CVPR 2022.
    """
    require_diffusion(model_path)
    try:
        import torch
        from diffusers import StableDiffusionInpaintPipeline
        from PIL import Image
    except ImportError as exc:
        raise MissingDependencyError(
            f"shadow inpainting needs diffusers and torch ({exc.name} is missing): "
            "pip install diffusers torch transformers, or leave out --diffusion-model") from None
    device = "cuda" if torch.cuda.is_available() else "cpu"
    pipe = StableDiffusionInpaintPipeline.from_pretrained(str(model_path), local_files_only=True).to(device)
    img = np.clip(np.asarray(image_srgb, np.float32), 0, 1)
    h, w = img.shape[:2]
    W8, H8 = max(64, w // 8 * 8), max(64, h // 8 * 8)
    pil = Image.fromarray((img * 255).astype(np.uint8)).resize((W8, H8))
    pm = Image.fromarray((np.asarray(mask) > 0).astype(np.uint8) * 255).resize((W8, H8))
    out = pipe(prompt=prompt, image=pil, mask_image=pm, num_inference_steps=steps, strength=strength,
               guidance_scale=guidance, height=H8, width=W8,
               generator=torch.Generator(device).manual_seed(seed)).images[0]
    res = np.asarray(out.resize((w, h)), np.float32) / 255.0
    m = (np.asarray(mask) > 0)[..., None]
    return np.where(m, res, img)
