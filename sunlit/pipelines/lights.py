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
renderer reads it with ``sunlit insert --lights``.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import cv2
import numpy as np

from sunlit.colour import LUMA, linear_to_srgb
from sunlit.errors import ParameterError, SunlitWarning
from sunlit.geometry.raycast import MeshRaycaster
from sunlit.lighting.envmap import direction_to_equirect
from sunlit.lighting.hdr_relight import (
    ExposureConfidence,
    Observations,
    camera_centre,
    directional_panorama,
    frame_observations,
    inverse_response,
    project_points,
    solve_exposures,
    vertex_panorama,
    vertex_radiance,
)
from sunlit.lighting.light_detection import (
    DetectionParams,
    PanoramaLight,
    detect_lights,
    emitter_core,
    saturated_sun_core,
    sunlit_fraction,
)

LIGHTS_FILE_VERSION = 1


@dataclass
class LightsResult:
    """Everything ``sunlit lights`` found: ``lights`` (the file's records),
    ``exposures`` (frame file -> t_j, scans only), the panorama the lights
    were detected on (``panorama``, ``distance``) seen from ``origin``, the
    detected :class:`PanoramaLight` s (``found``), and ``timings``."""

    lights: list
    panorama: np.ndarray
    origin: np.ndarray
    found: list
    distance: np.ndarray | None = None
    exposures: dict = field(default_factory=dict)
    frame: str = "world"
    timings: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """The lights file (docs/SPEC.md); a valid ``lighting.json`` too (``sun_*`` keys)."""
        out = {"version": LIGHTS_FILE_VERSION, "frame": self.frame,
               "units": "radiance in the panorama's units (scans: frame 0's linear pixel values, exposure 1); "
                        "intensity: W for point lights, W/m^2 (irradiance on a facing surface) otherwise",
               "origin": self.origin.tolist(), "lights": self.lights}
        sun = next((rec for rec in self.lights if rec["type"] == "directional"), None)
        if sun is not None:
            out["sun_direction"] = sun["direction"]
            out["sun_irradiance"] = (np.asarray(sun["color"]) * sun["intensity"]).tolist()
            out["sun_angle_deg"] = sun["cone_deg"]
        if self.exposures:
            out["exposure"] = self.exposures
        out["stats"] = self.stats
        out["timings"] = self.timings
        return out


def light_record(light: PanoramaLight, kind: str, origin) -> dict:
    """One lights-file record of a detected light.

    ``point``: ``position = origin + distance * direction`` and ``intensity`` its power
    ``4 pi E d^2`` W; ``directional`` / ``sg``: ``direction`` and ``intensity`` the
    irradiance ``E`` (W/m^2). All carry ``color`` (luminance 1), ``ev = log2 E``, the cone
    and the spherical Gaussian of Eqs. 4–5.
    """
    rec = {"type": kind, "direction": light.direction.tolist(), "color": light.colour.tolist(),
           "ev": light.ev, "irradiance": light.illuminance, "cone_deg": light.cone_deg,
           "solid_angle_sr": light.solid_angle_sr,
           "sg": {"axis": light.direction.tolist(), "sharpness": light.sg_sharpness,
                  "amplitude": light.sg_amplitude.tolist()}}
    if kind == "point":
        rec["position"] = (np.asarray(origin, dtype=np.float64) + light.distance * light.direction).tolist()
        rec["distance"] = light.distance
        rec["intensity"] = light.power_w
    else:
        rec["intensity"] = light.illuminance
    return rec


def check_panorama(radiance, hdr: bool, where: str = "the panorama") -> np.ndarray:
    """A 2:1 equirectangular HDR panorama, or a ParameterError saying what is wrong."""
    H, W = radiance.shape[:2]
    if W != 2 * H:
        raise ParameterError(f"{where} is {W}x{H}, not 2:1: give an equirectangular panorama (width = 2 x height)")
    if not hdr:
        raise ParameterError(f"{where} is LDR (8/16-bit codes clip the lights): give an HDR panorama (.hdr/.exr), "
                             "or linearise it with --response (its intensities are then lower bounds)")
    return radiance


def lights_from_panorama(radiance, params: DetectionParams | None = None) -> LightsResult:
    """§4.2.3 on one HDR panorama (SPEC equirectangular axes: the file's own frame)."""
    t0 = time.perf_counter()
    found = detect_lights(radiance, params=params)
    origin = np.zeros(3)
    recs = [light_record(lt, "directional" if k == 0 else "sg", origin) for k, lt in enumerate(found)]
    return LightsResult(lights=recs, panorama=np.asarray(radiance, np.float32), origin=origin, found=found,
                        frame="panorama", timings={"detect": time.perf_counter() - t0})


@dataclass
class ScanParams:
    """Choices of the scan path: the panorama size, the response (None = sRGB), the
    confidence thresholds, the relative depth tolerance of the visibility test with depth
    maps and the detection constants. ``drop_sunlit_patches``: a bright region of the relit
    mesh that the found sun shines on (see :func:`sunlit_fraction`) is a sunlit patch, not a
    lamp, and is left out of the point lights (the paper keeps every bright region; on our
    scans the sun's patches on floor and walls outshine the lamps' clipped bulbs).
    ``sun_max_cone_deg``: see :func:`saturated_sun_core`. ``require_saturated``: when some
    vertices were seen only over-exposed, point lights must hold such vertices — in
    auto-exposed LDR frames an emitter is hundreds of times brighter than the room the
    exposure is set for and clips, while a bright but unclipped region is a lit surface (a
    wall beside the window); with no clipped vertex at all (an HDR capture, or dim lamps) every
    region is kept, as in the paper."""

    panorama_width: int = 1024
    response: object = None
    confidence: ExposureConfidence = field(default_factory=ExposureConfidence)
    depth_rel_tol: float = 0.03
    detection: DetectionParams = field(default_factory=DetectionParams)
    drop_sunlit_patches: bool = True
    sun_max_cone_deg: float = 5.0
    require_saturated: bool = True


def reproject_frames(scan, rc: MeshRaycaster, read_codes, read_depth, params, wrap) -> Observations:
    """§4.1: every vertex reprojected into every frame (visibility from the frame's depth map,
    else a ray cast against the mesh); ParameterError for a pose that sees no vertex."""
    V, N = scan.vertices, scan.normals
    parts = []
    for j, fr in enumerate(wrap(scan.frames, "reprojecting frames")):
        codes = read_codes(fr)
        depth = read_depth(fr)
        uv, z = project_points(V, fr.K, fr.cam_from_world)
        if not np.any(z > 0):
            raise ParameterError(f"frame {j} ({fr.file.name}): its pose puts every mesh vertex behind the camera; "
                                 "cam_from_world must map world to camera (not camera to world)")
        visible = None
        if depth is None:
            H, W = codes.shape[:2]
            cand = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
            visible = rc.visible_points(V, camera_centre(fr.cam_from_world), cand)
        parts.append(frame_observations(j, V, N, codes, fr.K, fr.cam_from_world, visible=visible, depth=depth,
                                        depth_rel_tol=params.depth_rel_tol, response=params.response,
                                        confidence=params.confidence))
    return Observations.concatenate(parts)


def relit_vertices(obs: Observations, t, n_vertices: int):
    """§4.1 Eq. 2 vertex radiance, with what the exposures cannot recover marked.

    Returns ``(radiance, weight, only_clipped, saturated)``: vertices seen only over-exposed get
    their largest exposure-corrected sample (a lower bound); ``saturated`` marks the vertices
    over-exposed in most of their samples (emitters: a lamp's limb mixes with what is behind it
    and is not clipped, so "every sample" would miss them)."""
    rad, wsum = vertex_radiance(obs, t, n_vertices)
    n_obs = np.bincount(obs.vertex, minlength=n_vertices)
    only_clipped = (wsum <= 0) & (n_obs > 0)
    saturated = (np.bincount(obs.vertex, obs.clipped.astype(np.float64), n_vertices) >= 0.5 * np.maximum(n_obs, 1))
    saturated &= n_obs > 0
    if only_clipped.any():
        corrected = obs.value @ LUMA.astype(np.float64) / t[obs.frame]
        order = np.argsort(corrected)
        best = np.zeros(n_vertices, dtype=np.int64)
        best[obs.vertex[order]] = order          # the last write per vertex is its largest sample
        rad[only_clipped] = obs.value[best[only_clipped]] / t[obs.frame[best[only_clipped]]][:, None]
    return rad, wsum, only_clipped, saturated


def find_sun(scan, t, read_codes, read_depth, params, wrap, width: int):
    """§4.2.2: the sun among the frames' depth-less pixels (:func:`saturated_sun_core`).

    Returns ``(lights, disk_seen)``: the detected directional light (at most one) and whether
    it is the sun's over-exposed disk; no light (and a warning) when window pixels clipped but
    none of them is a compact spot; the paper's brightest spot when nothing clipped."""
    if not any(fr.depth is not None for fr in scan.frames):
        return [], False

    def corrected_frames():
        for j, fr in enumerate(wrap(scan.frames, "directions without depth")):
            depth = read_depth(fr)
            if depth is None:
                continue
            codes = read_codes(fr)
            lin = inverse_response(codes, params.response) / t[j]
            yield lin, depth, fr.K, fr.cam_from_world, codes.max(axis=-1) >= params.confidence.over
    dpano, _, dir_clipped = directional_panorama(corrected_frames(), width, width // 2)
    one = DetectionParams(**{**params.detection.__dict__, "max_lights": 1})
    core = saturated_sun_core(dir_clipped > 0.5, width, params.sun_max_cone_deg)
    if core.any():
        return detect_lights(np.where(core[..., None], dpano, 0.0), params=one), True
    if (dir_clipped > 0.5).any():
        warnings.warn("the frames' window pixels are over-exposed but no compact over-exposed spot is the "
                      "sun: no frame looks at it, so no directional light is reported (film the sun through "
                      "the window once to have it)", SunlitWarning, stacklevel=3)
        return [], False
    # nothing clipped: the paper's brightest spot; in 8-bit frames the sun's disk would have
    # clipped, so this is the brightest window direction (sun_disk_seen false), not a measured sun
    return detect_lights(dpano, params=one), False


def lights_from_scan(scan, read_codes, read_depth, params: ScanParams | None = None,
                     progress=None) -> LightsResult:
    """§4.1–4.2 on a scan: exposures, relit mesh, panorama, point lights and the sun.

    ``scan`` is a :class:`sunlit.io.scan.Scan`; ``read_codes(frame)`` and
    ``read_depth(frame)`` read a frame's codes in [0, 1] and its depth in metres (or None).
    ``progress(iterable, desc)`` wraps the frame loops (a progress bar), or None.
    """
    params = params or ScanParams()
    wrap = progress or (lambda it, desc: it)
    timings = {}

    def stage(name, t0):
        timings[name] = time.perf_counter() - t0
        return time.perf_counter()
    V, F = scan.vertices, scan.faces
    nV, nF, W = len(V), len(scan.frames), params.panorama_width
    t0 = time.perf_counter()
    rc = MeshRaycaster(V, F)
    t0 = stage("raycaster", t0)
    obs = reproject_frames(scan, rc, read_codes, read_depth, params, wrap)
    t0 = stage("reproject", t0)
    t, _ = solve_exposures(obs, nF, nV)                                   # Eq. 1
    t0 = stage("exposures", t0)
    rad, wsum, only_clipped, saturated_v = relit_vertices(obs, t, nV)    # Eq. 2
    t0 = stage("vertex_radiance", t0)
    centres = np.array([camera_centre(fr.cam_from_world) for fr in scan.frames])
    mid = 0.5 * (V.min(axis=0) + V.max(axis=0))
    origin = centres[int(np.argmin(np.linalg.norm(centres - mid, axis=1)))]   # the pose nearest the centre
    pano, dist = vertex_panorama(rc, F, rad, origin, W, W // 2)
    clipped_pano = np.zeros(pano.shape[:2], bool)
    if saturated_v.any():
        flag = np.repeat(saturated_v[:, None], 3, axis=1).astype(np.float64)
        clipped_pano = vertex_panorama(rc, F, flag, origin, W, W // 2)[0][..., 0] > 0.5
    t0 = stage("panorama", t0)
    found = detect_lights(pano, distance=dist, params=params.detection)   # §4.2.3
    t0 = stage("point_lights", t0)
    sun_found, disk_seen = find_sun(scan, t, read_codes, read_depth, params, wrap, W)
    t0 = stage("sun", t0)
    sunlit = []
    if sun_found and disk_seen and params.drop_sunlit_patches:   # only a sun whose disk was seen
        lit = sunlit_fraction(rc, found, origin, sun_found[0].direction, W)
        sunlit = [lt for lt, f in zip(found, lit) if f > 0.5]
        found = [lt for lt, f in zip(found, lit) if f <= 0.5]
    # a light with over-exposed pixels is an emitter only if some of them form a lamp-sized piece
    saturated = [int(clipped_pano[lt.pixels].sum()) >= 2 and emitter_core(lt, dist, clipped_pano, W)
                 for lt in found]
    unsaturated = 0
    if params.require_saturated and any(saturated):
        unsaturated = len(found) - sum(saturated)
        found, saturated = [lt for lt, f in zip(found, saturated) if f], [True] * sum(saturated)
    recs = [dict(light_record(lt, "directional", origin), intensity_is_lower_bound=disk_seen,
                 sun_disk_seen=disk_seen) for lt in sun_found]
    recs += [dict(light_record(lt, "point" if lt.distance is not None else "sg", origin),
                  intensity_is_lower_bound=f) for lt, f in zip(found, saturated)]
    exposures = {str(fr.file.relative_to(scan.folder)): float(tj) for fr, tj in zip(scan.frames, t)}
    stats = {"vertices": nV, "frames": nF, "samples": len(obs.vertex),
             "vertices_seen": int(np.count_nonzero(wsum > 0)), "vertices_only_clipped": int(only_clipped.sum()),
             "vertices_mostly_clipped": int(saturated_v.sum()),
             "sunlit_patches_dropped": len(sunlit), "unsaturated_regions_dropped": unsaturated}
    return LightsResult(lights=recs, panorama=pano, distance=dist, origin=origin, found=sun_found + found,
                        exposures=exposures, frame="world", timings=timings, stats=stats)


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


def lights_cli(source, output, overlay=None, panorama_out=None, response=None, max_lights: int = 16,
               panorama_width: int = 1024, progress: bool = True) -> dict:
    """``sunlit lights``: a scan folder or one HDR panorama -> a lights file (+ overlay, panorama).

    Everything is checked before anything is written; the outputs are written all or none.
    """
    from pathlib import Path

    from tqdm import tqdm

    from sunlit.io.atomic import atomic_write_json
    from sunlit.io.images import EXR_EXTENSIONS, HDR_EXTENSIONS, LDR_EXTENSIONS, read_image, write_exr, write_picture
    from sunlit.io.outputs import OutputGroup
    from sunlit.io.scan import read_depth_png, read_frame_codes, read_scan
    from sunlit.validate import check_number

    source = Path(source)
    max_lights = check_number("--max-lights", max_lights, 1, 1000, integer=True)
    panorama_width = check_number("--panorama-width", panorama_width, 16, 16384, integer=True)
    if panorama_width % 2:
        raise ParameterError(f"--panorama-width must be even (the panorama is 2:1), got {panorama_width}")
    paths = [output] + [p for p in (overlay, panorama_out) if p is not None]
    for p, ext in ((output, (".json",)), (overlay, (".png", ".jpg", ".jpeg")), (panorama_out, (".exr",))):
        if p is not None and Path(p).suffix.lower() not in ext:
            raise ParameterError(f"{p}: must end in {' or '.join(ext)}")
    group = OutputGroup(paths, inputs=[source] if source.is_file() else [],
                        input_folders=[source] if source.is_dir() else [])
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
    writers = {output: lambda p: atomic_write_json(p, rec)}
    if overlay is not None:
        writers[overlay] = lambda p: write_picture(p, draw_lights(result))
    if panorama_out is not None:
        writers[panorama_out] = lambda p: write_exr(p, result.panorama)
    group.write(writers)
    return rec
