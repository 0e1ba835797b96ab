"""The sun in an HDR light probe: found, taken out and measured.

A probe shot at the insertion point in sunlight shows the sun's disk (0.53 degrees, most of the
light). The projective-shading paper's Eq. 2 integrates the environment *excluding* the sun
(``S_env`` must not hold the light the sunlight map carries), and the outdoor paper lights the
object with an HDR environment and the sun as a separate directional light (Fig. 4): either way a
given envmap must lose its sun before it lights anything, or the sun is counted twice. The steps:

1. :func:`sun_candidates` -- the lights of the panorama by the light-source paper's detector
   (§4.2.3, :func:`~sunlit.lighting.sources.detection.detect_lights`: blur, brightest spot, flood
   fill over 40% of the peak, halos merged), kept when *compact* (a fitted cone of at most
   ``max_cone_deg``, or four pixels) and *bright* (the peak at least ``min_contrast`` times the
   map's median radiance);
2. :func:`find_sun_disk` -- which candidate is the sun (the rules of :class:`SunDiskParams`): the one
   nearest a given sun direction, else the brightest when no other carries a comparable share of
   light; two comparable ones that each carry much of the map's light are two suns (the caller
   asks the user which); several comparable weak ones are lamps, not a sun;
3. :func:`remove_sun_disk` -- the disk (the detector's pixels, a clipped plateau included) and its
   halo (the connected pixels still ``halo_ratio`` times brighter than the sky around, within
   ``halo_max_deg``) replaced by a harmonic fill from the pixels around them
   (:func:`fill_from_surroundings`), and what was removed measured: its irradiance on a surface
   facing it ``sum (L - L_fill) max(0, n . w) dOmega``, its direction (the removed radiance's
   centroid; the plateau's centre when clipped), its solid angle, whether it was clipped.

:func:`without_sun` runs the three. The paper leaves every threshold open; the defaults are the
values that separate the suns from the lamps on the six panoramas of ``../shared/data/hdri`` and
keep the benchmark's rendered probes' suns (docs/benchmarks.md, "A probe that shows the sun").
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

from sunlit.colour import LUMA
from sunlit.errors import ParameterError
from sunlit.lighting.envmap.equirect import (
    as_hwc,
    equirect_directions,
    equirect_solid_angle,
    equirect_to_direction,
)
from sunlit.lighting.sources.detection import DetectionParams, PanoramaLight, detect_lights
from sunlit.validate import check_number

#: The sun's angular diameter (degrees) and the solid angle of its disk (sr).
SUN_ANGLE_DEG = 0.53
SUN_SOLID_ANGLE_SR = float(2.0 * np.pi * (1.0 - np.cos(np.radians(SUN_ANGLE_DEG) / 2.0)))


@dataclass
class SunDiskParams:
    """The choices the papers leave open, with the values measured on the panoramas and probes.

    Candidates (:func:`sun_candidates`): ``max_cone_deg`` -- the detector's fitted cone at most this
    wide (or four pixels, so a one-pixel sun on a coarse map counts): the suns of quarry and spruit
    fit in 1.1-1.2 deg, lamps in 0.7-4.5 deg, the windows and glows that are no sun in 10-62 deg;
    ``min_contrast`` -- the peak radiance at least this many times the map's median (luminance):
    the suns stand 2,300x (spruit at sunrise) and 375,000x (quarry) above it.

    The choice (:func:`find_sun_disk`): ``match_deg`` -- with a given sun direction, the candidate
    nearest it within this angle is the sun (a direction from ``--sun-lines`` may be some degrees
    off; a lamp rarely stands this close to the sun); ``rival_ratio`` -- another candidate carrying at
    least ``1 / rival_ratio`` of the brightest one's light is its rival; ``sun_share`` -- among
    rivals, a sun carries at least this share of the whole map's light ``sum L dOmega``: quarry's sun
    0.48, the brightest lamps of royal_esplanade 0.20 and 0.18, of moonless_golf 0.13 and 0.11.

    The removal (:func:`remove_sun_disk`): ``halo_ratio`` -- the halo is the pixels connected to the
    disk still this many times brighter than the sky around it (the median radiance in a ring
    ``halo_max_deg`` to twice that from the sun), ``halo_max_deg`` -- and no farther than this from
    it (quarry: 4.21 removed against 3.97 for the detector's pixels alone, whose ring keeps 10% of the
    sun's light above the sky; the rendered probes' sharp disks: the plane's ``S_env`` from the filled
    map within 1.4% of the sunless render's, 0.14% without a halo); ``clip_rel`` and
    ``clip_min_pixels`` -- a disk is clipped when at least that many of its pixels sit within
    ``clip_rel`` of its peak in every channel and together cover more than
    ``clip_min_sr_factor`` times the sun's solid angle (a disk at one value over more than the sun
    covers was cut at the sensor's limit; a sharp unclipped disk is at most the sun's size).
    """

    max_cone_deg: float = 6.0
    min_contrast: float = 100.0
    match_deg: float = 10.0
    rival_ratio: float = 4.0
    sun_share: float = 0.25
    halo_ratio: float = 4.0
    halo_max_deg: float = 5.0
    clip_rel: float = 1e-3
    clip_min_pixels: int = 3
    clip_min_sr_factor: float = 2.0
    detection: DetectionParams = field(default_factory=DetectionParams)

    def __post_init__(self):
        self.max_cone_deg = check_number("max cone", self.max_cone_deg, 0, 180, lo_open=True)
        self.min_contrast = check_number("min contrast", self.min_contrast, 0, 1e12)
        self.match_deg = check_number("match angle", self.match_deg, 0, 180, lo_open=True)
        self.rival_ratio = check_number("rival ratio", self.rival_ratio, 1, 1e6)
        self.sun_share = check_number("sun share", self.sun_share, 0, 1)
        self.halo_ratio = check_number("halo ratio", self.halo_ratio, 1, 1e6)
        self.halo_max_deg = check_number("halo radius", self.halo_max_deg, 0, 45, lo_open=True)
        self.clip_min_pixels = check_number("clip pixels", self.clip_min_pixels, 1, 1e6, integer=True)


@dataclass
class SunDisk:
    """What :func:`remove_sun_disk` took out of the envmap.

    ``direction``: unit vector towards the sun (SPEC envmap axes). ``irradiance``: RGB
    ``sum (L - L_fill) max(0, n . w) dOmega`` over the replaced pixels, ``n`` the direction -- the
    irradiance the removed light gives a surface facing it (lighting.json's ``sun_irradiance``, in
    the envmap's units; a lower bound when ``clipped``). ``solid_angle_sr``: of the replaced pixels;
    ``pixels`` / ``disk_pixels``: how many were replaced / belonged to the detector's light;
    ``cone_deg``: the detector's fitted cone; ``share``: the light's share of the map's
    ``sum L dOmega`` (luminance); ``peak_radiance``: RGB of its brightest pixel; ``mask``: the
    replaced pixels (H, W).
    """

    direction: np.ndarray
    irradiance: np.ndarray
    solid_angle_sr: float
    pixels: int
    disk_pixels: int
    cone_deg: float
    clipped: bool
    share: float
    peak_radiance: np.ndarray
    mask: np.ndarray = field(repr=False, default=None)

    def record(self) -> dict:
        return {"direction": self.direction.tolist(), "irradiance": self.irradiance.tolist(),
                "solid_angle_sr": self.solid_angle_sr, "pixels": self.pixels, "disk_pixels": self.disk_pixels,
                "cone_deg": self.cone_deg, "clipped": self.clipped, "share": self.share,
                "peak_radiance": self.peak_radiance.tolist()}


@dataclass
class SunDiskSearch:
    """What :func:`find_sun_disk` decided. ``status``: ``"sun"`` (``sun`` is it), ``"none"`` (no
    compact bright light), ``"lamps"`` (several comparable ones, none carrying ``sun_share`` of the
    light), ``"two suns"`` (two or more comparable ones that each do: ``rivals``), or
    ``"not at the given sun"`` (a direction was given and no candidate is within ``match_deg``;
    ``unmatched`` is what the rules alone would have taken, or None). ``candidates``: the compact
    bright lights, most light first, with their ``shares``."""

    status: str
    sun: PanoramaLight | None
    candidates: list
    shares: list
    note: str
    rivals: list = field(default_factory=list)
    unmatched: PanoramaLight | None = None

    def record(self, limit: int = 4) -> dict:
        return {"status": self.status, "note": self.note,
                "candidates": [{"direction": c.direction.tolist(), "irradiance": c.irradiance.tolist(),
                                "share": s, "cone_deg": c.cone_deg}
                               for c, s in zip(self.candidates[:limit], self.shares[:limit])]}


def _luminance(env: np.ndarray) -> np.ndarray:
    return env @ LUMA.astype(np.float64) if env.shape[-1] >= 3 else env[..., 0].astype(np.float64)


def _as_radiance(env) -> np.ndarray:
    e, _ = as_hwc(env, "envmap")
    e = np.asarray(e, np.float64)
    if not np.all(np.isfinite(e)):
        raise ParameterError("the envmap holds NaN/inf values; replace them before looking for the sun")
    return np.maximum(e, 0.0)


def _angle_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))))


def sun_candidates(env, params: SunDiskParams | None = None) -> tuple[list, list]:
    """The panorama's compact bright lights (step 1), most light first, and each one's share of the
    map's ``sum L dOmega`` (luminance).

    Parameters
    ----------
    env : (H, W, C) radiance, SPEC equirect axes
    params : SunDiskParams

    Returns
    -------
    (list of PanoramaLight, list of float)
    """
    params = params or SunDiskParams()
    e = _as_radiance(env)
    H, W = e.shape[:2]
    rgb = e[..., :3] if e.shape[-1] >= 3 else np.repeat(e[..., :1], 3, axis=-1)
    lum = _luminance(e)
    total = float((lum * equirect_solid_angle(W, H)).sum())
    median = float(np.median(lum))
    max_cone = max(params.max_cone_deg, 4 * 360.0 / W)
    lights = [lt for lt in detect_lights(rgb, params=params.detection)
              if lt.cone_deg <= max_cone and float(lt.peak_radiance @ LUMA) >= params.min_contrast * median]
    lights.sort(key=lambda lt: -lt.illuminance)
    return lights, [lt.illuminance / max(total, 1e-30) for lt in lights]


def find_sun_disk(env, near=None, params: SunDiskParams | None = None) -> SunDiskSearch:
    """Which light of the panorama is the sun (steps 1-2).

    With ``near`` (a given sun direction): the candidate nearest it within ``match_deg``. Without:
    the candidate with the most light when no other carries ``1 / rival_ratio`` of it; when some do,
    the one of them carrying ``sun_share`` of the map's light, if it is the only one -- two or more
    that do are two suns, none are lamps (an indoor probe lit by several bulbs).

    Parameters
    ----------
    env : (H, W, C) radiance, SPEC equirect axes
    near : (3,) or None
        A sun direction given otherwise (``--sun-dir``, lighting.json), towards the sun.
    params : SunDiskParams

    Returns
    -------
    SunDiskSearch
    """
    params = params or SunDiskParams()
    cands, shares = sun_candidates(env, params)
    share = dict(zip(map(id, cands), shares))
    status, sun, note, rivals = "none", None, "no compact bright light: the probe does not show the sun", []
    if cands:
        c1 = cands[0]
        rivals = [c for c in cands[1:] if c.illuminance * params.rival_ratio >= c1.illuminance]
        strong = [c for c in [c1] + rivals if share[id(c)] >= params.sun_share]
        if not rivals:
            status, sun, note = "sun", c1, "the one compact bright light"
        elif len(strong) == 1:
            status, sun, note = "sun", strong[0], (f"the only compact light carrying {params.sun_share:g} of the "
                                                   "map's light among comparable ones")
        elif strong:
            status, note, rivals = "two suns", "compact lights of comparable strength, each much of the light", strong
        else:
            status, note = "lamps", (f"{1 + len(rivals)} compact lights of comparable strength, none carrying "
                                     f"{params.sun_share:g} of the map's light: lamps, not a sun")
    if near is None:
        return SunDiskSearch(status, sun, cands, shares, note, rivals)
    near = np.asarray(near, np.float64)
    by_angle = sorted(cands, key=lambda c: _angle_deg(c.direction, near))
    if by_angle and _angle_deg(by_angle[0].direction, near) <= params.match_deg:
        return SunDiskSearch("sun", by_angle[0], cands, shares,
                             f"the compact light nearest the given sun direction (within {params.match_deg:g} deg)")
    return SunDiskSearch("not at the given sun", None, cands, shares,
                         f"no compact bright light within {params.match_deg:g} deg of the given sun direction: the "
                         "probe does not see the sun (or the direction is wrong)",
                         unmatched=sun)


def fill_from_surroundings(env, mask) -> np.ndarray:
    """The pixels under ``mask`` replaced by the harmonic fill of the pixels around them: each the mean
    of its four neighbours (longitude wraps around the seam; the top and bottom rows have three), the
    unmasked pixels fixed -- Laplace's equation, solved exactly (a sparse LU per map). A uniform
    surrounding fills uniformly; a gradient (the sky brightening towards the horizon) fills as the
    smooth surface it spans.

    Parameters
    ----------
    env : (H, W, C) radiance
    mask : (H, W) bool

    Returns
    -------
    ndarray float32, (H, W, C)
    """
    e, was_2d = as_hwc(env, "envmap")
    e = np.asarray(e, np.float64)
    mask = np.asarray(mask, bool)
    H, W, C = e.shape
    out = e.copy()
    rr, cc = np.nonzero(mask)
    n = len(rr)
    if n == 0:
        return (out[..., 0] if was_2d else out).astype(np.float32)
    if n == H * W:
        raise ParameterError("fill_from_surroundings: the mask covers the whole map; nothing to fill from")
    index = -np.ones((H, W), np.int64)
    index[rr, cc] = np.arange(n)
    degree = np.zeros(n)
    b = np.zeros((n, C))
    ii, jj = [], []
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        r2, c2 = rr + dr, (cc + dc) % W
        ok = (r2 >= 0) & (r2 < H)
        r2 = np.clip(r2, 0, H - 1)
        j = index[r2, c2]
        degree += ok
        inside, outside = ok & (j >= 0), ok & (j < 0)
        ii.append(np.nonzero(inside)[0])
        jj.append(j[inside])
        np.add.at(b, np.nonzero(outside)[0], e[r2[outside], c2[outside]])
    i_all, j_all = np.concatenate(ii), np.concatenate(jj)
    A = sparse.coo_matrix((np.concatenate([degree, -np.ones(len(i_all))]),
                           (np.concatenate([np.arange(n), i_all]), np.concatenate([np.arange(n), j_all]))),
                          shape=(n, n)).tocsc()
    x = spsolve(A, b)
    out[rr, cc] = np.asarray(x).reshape(n, C)
    return (out[..., 0] if was_2d else out).astype(np.float32)


def _disk_ring(direction, dirs, r_in_deg: float, r_out_deg: float) -> np.ndarray:
    cosang = dirs @ direction
    return (cosang <= np.cos(np.radians(r_in_deg))) & (cosang >= np.cos(np.radians(r_out_deg)))


def _grow_halo(lum, seed, allowed, threshold) -> np.ndarray:
    """The pixels connected (8-neighbours) to ``seed`` through ``allowed`` pixels brighter than
    ``threshold``, the seed itself always; the map is turned in longitude so the seed sits in the
    middle column first (a halo across the seam stays in one piece)."""
    from scipy import ndimage
    W = lum.shape[1]
    shift = W // 2 - int(np.median(np.nonzero(seed)[1]))
    bright = np.roll(((lum > threshold) & allowed) | seed, shift, axis=1)
    grown = ndimage.binary_propagation(np.roll(seed, shift, axis=1), structure=np.ones((3, 3), bool), mask=bright)
    return np.roll(grown, -shift, axis=1)


def remove_sun_disk(env, light: PanoramaLight, params: SunDiskParams | None = None,
                    share: float = float("nan")) -> tuple[np.ndarray, SunDisk]:
    """Step 3: ``light`` (a :func:`find_sun_disk` sun) and its halo taken out of ``env`` and
    measured.

    The replaced pixels: the detector's light pixels (its flood fill: a clipped plateau is all at the
    peak, so all in) grown by the halo -- the connected pixels within ``halo_max_deg`` of the light
    still ``halo_ratio`` times the median radiance of the ring ``halo_max_deg`` to ``2 halo_max_deg``
    around it. They are filled from the pixels around them (:func:`fill_from_surroundings`).

    Parameters
    ----------
    env : (H, W, C) radiance, SPEC equirect axes
    light : PanoramaLight
    params : SunDiskParams
    share : float
        The light's share of the map's light, for the record (:func:`sun_candidates`).

    Returns
    -------
    (envmap float32 without the sun, SunDisk)
    """
    params = params or SunDiskParams()
    e = _as_radiance(env)
    H, W, C = e.shape
    rows, cols = light.pixels
    r_halo = max(params.halo_max_deg, 3 * 360.0 / W)
    # the work stays in the band of rows the ring around the light reaches (a large probe stays cheap)
    vc = int(np.clip((0.5 - np.degrees(np.arcsin(np.clip(-light.direction[1], -1, 1))) / 180.0) * H, 0, H - 1))
    reach = int(np.ceil(2 * r_halo / (180.0 / H))) + 2
    r0, r1 = max(0, min(int(rows.min()), vc - reach) - 2), min(H, max(int(rows.max()), vc + reach) + 3)
    band = e[r0:r1]
    lum = _luminance(band)
    dirs = equirect_directions(W, H)[r0:r1] if H * W <= 1 << 20 else \
        equirect_to_direction((np.arange(W) + 0.5)[None, :], (np.arange(r0, r1) + 0.5)[:, None], W, H)
    sr = equirect_solid_angle(W, H)[r0:r1]
    rows = rows - r0
    seed = np.zeros(band.shape[:2], bool)
    seed[rows, cols] = True
    ring = _disk_ring(light.direction, dirs, r_halo, 2 * r_halo)
    sky = float(np.median(lum[ring])) if ring.any() else float(np.median(_luminance(e)))
    near = dirs @ light.direction >= np.cos(np.radians(r_halo))
    mask_band = _grow_halo(lum, seed, near, params.halo_ratio * sky)
    filled_band = fill_from_surroundings(band, mask_band).astype(np.float64)
    excess = (band - filled_band)[mask_band]                       # (n, C)
    w_dirs, w_sr = dirs[mask_band], sr[mask_band]
    peak = float(lum[rows, cols].max())
    top = np.all(band[rows, cols] >= (1.0 - params.clip_rel) * band[rows, cols].max(axis=0), axis=1)
    top &= lum[rows, cols] >= (1.0 - params.clip_rel) * peak
    clipped = bool(top.sum() >= params.clip_min_pixels
                   and sr[rows[top], cols[top]].sum() > params.clip_min_sr_factor * SUN_SOLID_ANGLE_SR)
    if clipped:         # the plateau's centre: its pixels all read the same clipped value
        v = dirs[rows[top], cols[top]].sum(axis=0)
    else:               # the removed radiance's centroid on the sphere
        wl = np.maximum(_luminance(excess[None])[0], 0.0) * w_sr
        v = (w_dirs * wl[:, None]).sum(axis=0) if wl.sum() > 0 else light.direction
    v = v / np.linalg.norm(v)
    irr = (excess * (np.maximum(w_dirs @ v, 0.0) * w_sr)[:, None]).sum(axis=0)
    if C == 1:
        irr = np.repeat(irr, 3)
    i_peak = int(np.argmax(lum[rows, cols]))
    peak_rgb = band[rows[i_peak], cols[i_peak]]
    mask = np.zeros((H, W), bool)
    mask[r0:r1] = mask_band
    filled = e.copy()
    filled[r0:r1] = filled_band
    disk = SunDisk(direction=v, irradiance=irr, solid_angle_sr=float(w_sr.sum()), pixels=int(mask_band.sum()),
                   disk_pixels=int(len(rows)), cone_deg=float(light.cone_deg), clipped=clipped, share=float(share),
                   peak_radiance=np.repeat(peak_rgb, 3) if C == 1 else peak_rgb[:3].copy(), mask=mask)
    return filled.astype(np.float32), disk


def without_sun(env, near=None, params: SunDiskParams | None = None):
    """Steps 1-3: the envmap without its sun, the sun removed (or None) and the search's decision.

    Parameters
    ----------
    env : (H, W, C) radiance, SPEC equirect axes
    near : (3,) or None
        A sun direction given otherwise (towards the sun).
    params : SunDiskParams

    Returns
    -------
    (envmap, SunDisk or None, SunDiskSearch)
        The envmap without the sun (float32), or ``env`` itself when nothing is removed: no sun
        found, or two suns (the caller decides).

    Examples
    --------
    >>> env = np.full((256, 512, 3), 0.5, np.float32)
    >>> env[64, 100] = 5000.0                                # a one-pixel sun
    >>> out, sun, search = without_sun(env)
    >>> search.status, round(float(out[64, 100, 0]), 3)
    ('sun', 0.5)
    """
    params = params or SunDiskParams()
    search = find_sun_disk(env, near, params)
    if search.sun is None:
        return np.asarray(env), None, search
    share = search.shares[[id(c) for c in search.candidates].index(id(search.sun))]
    out, disk = remove_sun_disk(env, search.sun, params, share=share)
    return out, disk, search


__all__ = ["SUN_ANGLE_DEG", "SUN_SOLID_ANGLE_SR", "SunDisk", "SunDiskParams", "SunDiskSearch", "fill_from_surroundings",
           "find_sun_disk", "remove_sun_disk", "sun_candidates", "without_sun"]
