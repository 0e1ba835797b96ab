"""Light sources from a scanned room or an HDR panorama (light-source paper §4.1–4.2).

``sunlit lights scan/``: HDR relighting of the scan's mesh from its frames
(§4.1: exposures by Eq. 1, vertex radiance by Eq. 2), a panorama of the relit
mesh from the capture pose nearest the mesh's centre, point lights detected
on it with their positions from its distance map (§4.2.3), and the sun from
the frames' depth-less pixels (§4.2.2). ``sunlit lights room.hdr``: the
detection on one HDR panorama; its brightest light is taken as the sun (the
paper's assumption for its directional map), the others are distant lights
with their spherical Gaussians (there is no depth to place them).

The result is one light description (docs/SPEC.md, "A lights file"): the
renderer reads it with ``sunlit insert --lights``. The steps live in
:mod:`sunlit.estimation.lights` (the dataset generator calls them too); this
module draws the overlay and runs the command.
"""
from __future__ import annotations

import time

import cv2
import numpy as np

from sunlit.colour import LUMA, linear_to_srgb
from sunlit.errors import ParameterError
from sunlit.estimation.lights import (  # noqa: F401  (the steps, re-exported for callers of the pipeline)
    LIGHTS_FILE_VERSION,
    LightsResult,
    ScanParams,
    check_panorama,
    find_sun,
    fitted_intensities,
    light_record,
    lights_from_panorama,
    lights_from_scan,
    reproject_frames,
)
from sunlit.lighting.envmap.equirect import direction_to_equirect
from sunlit.lighting.sources.detection import DetectionParams
from sunlit.lighting.sources.hdr_relight import inverse_response


def draw_lights(result: LightsResult, width: int = 1024) -> np.ndarray:
    """An 8-bit sRGB picture of the panorama (Reinhard's global tone mapping) with each
    light's fitted ellipse (or a circle) and its rank (the lights file's order) drawn on it;
    the directional light (the sun) in yellow, point and distant lights in cyan."""
    pano = np.asarray(result.panorama, dtype=np.float64)[..., :3]
    H0, W0 = pano.shape[:2]
    lum = pano @ LUMA.astype(np.float64)
    pos = lum[lum > 0]
    log_mean = float(np.exp(np.mean(np.log(pos)))) if pos.size else 1.0
    scaled = pano * (0.18 / max(log_mean, 1e-12))                    # Reinhard's key: the log-average at 0.18
    lum_s = scaled @ LUMA.astype(np.float64)
    img = linear_to_srgb(np.clip(scaled / (1.0 + lum_s[..., None]), 0, 1))     # and his global operator
    scale = width / W0
    img = cv2.resize((img * 255).astype(np.uint8), (width, int(round(H0 * scale))), interpolation=cv2.INTER_AREA)
    img = np.ascontiguousarray(img[..., ::-1])
    for k, (rec, lt) in enumerate(zip(result.lights, result.found)):
        colour = (0, 220, 255) if rec["type"] == "directional" else (255, 220, 0)
        u, v = direction_to_equirect(np.asarray(rec["direction"]), W0, H0)
        c = (int(round(float(u) * scale)), int(round(float(v) * scale)))
        if lt.ellipse is not None:
            (cx, cy), (d1, d2), ang = lt.ellipse
            cv2.ellipse(img, ((cx * scale % width, cy * scale), (max(d1 * scale, 14), max(d2 * scale, 14)), ang),
                        colour, 2, cv2.LINE_AA)
        else:
            cv2.circle(img, c, 7, colour, 2, cv2.LINE_AA)
        label = f"{k + 1}"
        cv2.putText(img, label, (c[0] + 9, max(c[1] - 9, 14)), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1,
                    cv2.LINE_AA)
    return img[..., ::-1]


def _read_response(response):
    """``--response``: None (sRGB), a gamma number, or a text/NPY table of the inverse response."""
    if response is None:
        return None
    try:
        return float(response)
    except ValueError:
        pass
    from sunlit.io.files import check_input_file
    path = check_input_file(response, "response curve", flag="--response")
    try:
        table = np.load(path) if path.suffix == ".npy" else np.loadtxt(path, ndmin=1)
    except (ValueError, OSError) as e:
        raise ParameterError(f"--response {path}: not a table of numbers ({e}); give a gamma or a "
                             "text file with one inverse-response value per code (per channel: columns)") from None
    return table


def find_lights(source, output, overlay=None, panorama_out=None, response=None, max_lights: int = 16,
               panorama_width: int = 1024, progress: bool = True, run: dict | None = None) -> dict:
    """``sunlit lights``: a scan folder or one HDR panorama -> a lights file (+ overlay, panorama);
    ``max_lights`` and ``panorama_width`` as :class:`sunlit.options.LightsRequest` checked them;
    ``run``: the record of the run (:func:`sunlit.io.run_record.run_record`), kept in the file.

    Everything is checked before anything is written; the outputs are written all or none.
    """
    from pathlib import Path

    from tqdm import tqdm

    from sunlit.io.atomic import atomic_write_json
    from sunlit.io.images import EXR_EXTENSIONS, HDR_EXTENSIONS, LDR_EXTENSIONS, read_image, write_exr, write_picture
    from sunlit.io.outputs import OutputGroup
    from sunlit.io.scan import read_depth_png, read_frame_codes, read_scan

    source = Path(source)
    paths = [output] + [p for p in (overlay, panorama_out) if p is not None]
    for p, ext in ((output, (".json",)), (overlay, (".png", ".jpg", ".jpeg")), (panorama_out, (".exr",))):
        if p is not None and Path(p).suffix.lower() not in ext:
            raise ParameterError(f"{p}: must end in {' or '.join(ext)}")
    response_file = Path(response) if response is not None and Path(response).is_file() else None
    group = OutputGroup(paths, inputs=[source, response_file])
    resp = _read_response(response)
    params = DetectionParams(max_lights=max_lights)
    t_all = time.perf_counter()
    if source.is_dir():
        scan = read_scan(source)
        bar = (lambda it, desc: tqdm(it, desc=desc, unit="frame", leave=False)) if progress else None
        result = lights_from_scan(
            scan, read_frame_codes,
            lambda fr: None if fr.depth is None else read_depth_png(fr.depth, scan.depth_scale),
            ScanParams(panorama_width=panorama_width, response=resp, detection=params), progress=bar)
    else:
        ext = source.suffix.lower()
        if ext not in HDR_EXTENSIONS + EXR_EXTENSIONS + LDR_EXTENSIONS:
            raise ParameterError(f"{source}: give a scan folder or a panorama (.hdr, .exr; .png/.jpg with --response)")
        hdr = ext in HDR_EXTENSIONS + EXR_EXTENSIONS
        if hdr:
            pano = read_image(source)
        else:
            pano = read_image(source, linear=False)
            check_panorama(pano, hdr=resp is not None, where=str(source))
            pano = inverse_response(pano, resp).astype(np.float32) if resp is not None else pano
        check_panorama(pano, hdr=True, where=str(source))
        result = lights_from_panorama(pano, params)
    result.timings["total"] = time.perf_counter() - t_all
    rec = result.to_json()
    if run is not None:
        rec["run"] = run
    writers = {output: lambda p: atomic_write_json(p, rec)}
    if overlay is not None:
        writers[overlay] = lambda p: write_picture(p, draw_lights(result))
    if panorama_out is not None:
        writers[panorama_out] = lambda p: write_exr(p, result.panorama)
    group.write(writers)
    return rec
