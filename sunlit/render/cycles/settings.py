"""Render settings and devices: samples, seed, adaptive sampling, denoising,
bounces, film, threads, the border (region) render, and Cycles on the GPU
when one is found (else the CPU)."""
from __future__ import annotations

import bpy

from sunlit.errors import ParameterError
from sunlit.render.cycles.foliage import TRANSPARENT_BOUNCES
from sunlit.render.cycles.session import quiet_blender


def gpu_devices(kinds=("OPTIX", "CUDA", "HIP", "ONEAPI", "METAL")) -> tuple:
    """(compute device type, [device names]) of the first GPU back end with
    a device, or (None, []) - on a CPU-only machine."""
    prefs = bpy.context.preferences.addons["cycles"].preferences
    for kind in kinds:
        try:
            with quiet_blender():         # the device queries warn about missing CUDA/HIP libraries
                prefs.compute_device_type = kind
                prefs.get_devices()
        except (TypeError, ValueError, RuntimeError):
            continue
        devs = [d for d in prefs.get_devices_for_type(kind) if d.type != "CPU"]
        if devs:
            for d in prefs.devices:
                d.use = d.type != "CPU"
            return kind, [d.name for d in devs]
    return None, []


def select_device(sc, device: str) -> str:
    """Cycles on the GPU for ``device`` "gpu" / "auto" when one is there,
    else the CPU ("auto"; "gpu" without one is an error). Returns what is used."""
    if device == "cpu":
        sc.cycles.device = "CPU"
        return "cpu"
    kind, names = gpu_devices()
    if kind is None:
        if device == "gpu":
            raise ParameterError("--device gpu: Cycles finds no GPU (CUDA, OptiX, HIP); use --device cpu or auto")
        sc.cycles.device = "CPU"
        return "cpu"
    sc.cycles.device = "GPU"
    return f"gpu ({kind}: {', '.join(names)})"


def configure_render(sc, settings, film_transparent=True):
    sc.cycles.samples = settings.samples
    sc.cycles.seed = settings.seed
    sc.cycles.use_adaptive_sampling = settings.adaptive_threshold > 0
    if settings.adaptive_threshold > 0:
        sc.cycles.adaptive_threshold = settings.adaptive_threshold
    sc.cycles.use_denoising = bool(settings.denoise)
    if settings.denoise:
        with quiet_blender():   # the device query warns about CUDA on CPU-only machines
            sc.cycles.denoiser = "OPENIMAGEDENOISE"
        if settings.denoise_quality == "fast":      # the studio's previews (timings: docs/history.md)
            sc.cycles.denoising_quality = "FAST"
            sc.cycles.denoising_prefilter = "FAST"
    sc.cycles.max_bounces = settings.max_bounces
    sc.cycles.transparent_max_bounces = TRANSPARENT_BOUNCES    # leaf cut-outs (foliage.py): a canopy's cards
    sc.render.film_transparent = film_transparent
    if settings.region is not None:
        set_region(sc, settings.region)
    if settings.threads:
        sc.render.threads_mode = "FIXED"
        sc.render.threads = settings.threads
    else:
        sc.render.threads_mode = "AUTO"


def set_region(sc, region):
    """Border render of the pixels ``x0 <= x < x1``, ``y0 <= y < y1`` (top-left
    origin), cropped. Blender truncates ``border * size`` to whole pixels and
    counts y from the bottom: the half-pixel offsets make the truncation land
    on the intended rows and columns."""
    x0, y0, x1, y1 = region
    W, H = sc.render.resolution_x, sc.render.resolution_y
    sc.render.use_border = True
    sc.render.use_crop_to_border = True
    sc.render.border_min_x, sc.render.border_max_x = (x0 + 0.5) / W, min(x1 + 0.5, W) / W
    sc.render.border_min_y, sc.render.border_max_y = (H - y1 + 0.5) / H, min(H - y0 + 0.5, H) / H
