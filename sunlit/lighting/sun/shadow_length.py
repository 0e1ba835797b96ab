"""The shadow's length: the sun's elevation (and azimuth) refined by where the shadows of occluders in
view end on the receiving plane (issue 32 item 3).

Under a low sun a shadow's length is ``h / tan(elevation)`` for an occluder edge at height ``h``: at 20
degrees one degree moves the far end of a 0.5 m box's shadow by 7 cm, so a sun whose elevation is a few
degrees off (the opening estimator's elevation rests on a window-height prior) casts an inserted shadow
of visibly the wrong length. The far ends of the real shadows of occluders the depth map shows (a box's
top edge, a sill or bar in view) say where the sun is:

1. samples on the receiving plane in a band along the sunlit region's boundary (both sides); each
   sample's ray starts where it has risen a little above the surface, on its own line (a lifted origin
   would shorten every shadow by the lift over ``tan(elevation)``: 15 cm at 20 degrees for a 5 cm lift);
2. candidate suns around the estimate: elevations within :data:`ELEVATION_RANGE_DEG` (steps of
   :data:`ELEVATION_STEP_DEG`), azimuths within :data:`AZIMUTH_RANGE_DEG` (steps of 1 degree) about the
   plane normal;
3. each sample's ray towards each candidate marched through the depth map
   (:class:`~sunlit.geometry.screen_space.DepthField`): *blocked* by a surface in view predicts shadow,
   anything else (escaped, or out of the image: the opening the sun comes through) predicts light;
4. the samples the candidates disagree on are the far ends (and sides) of in-view occluders' shadows.
   A sunlit one counts always (a sun that shadows a lit pixel is wrong); a shadowed one counts only
   where the photo shows light beyond it along the shadow direction (the far end is visible: a shadow
   that runs into the shadow of the wall out of view says nothing of its length);
5. the penumbra as a distance cue: at a far end the penumbra on the plane is ``0.53 deg x d /
   sin(elevation)`` long along the shadow direction (``d`` the distance to the occluder the ray
   meets); a counted shadow sample whose edge is much blurrier than that was cast by something farther
   away (the window out of view) and is dropped (:func:`penumbra_length_m`);
6. the candidates with the fewest disagreements (within ``sqrt`` of the least: its counting noise) are
   averaged; the refinement is kept only when it removes at least :data:`MIN_GAIN` standard deviations
   of the initial sun's disagreements (and :data:`MIN_GAIN_SAMPLES`), from at least :data:`MIN_SAMPLES`
   far-end samples, and its best elevations do not touch the range's ends (the minimum is bracketed).
   Otherwise the estimate stays as it was, with a note saying why (never confidently wrong).

This refinement is sunlit's, built on the projective-shading paper's §3.1.2 (screen-space visibility
through the depth map stands in for the averaged environment maps; Fig. 5's occluder-shadow geometry).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sunlit.colour import luminance
from sunlit.geometry.directions import normalize
from sunlit.geometry.screen_space import DepthField
from sunlit.lighting.sun.checks import SUN_CHECKS, check_hypotheses, describe_failures, failed
from sunlit.lighting.sun.estimate import SunEstimate
from sunlit.lighting.sun.irradiance import sun_irradiance_from_shading
from sunlit.lighting.sun.opening import SUN_DIAMETER_RAD
from sunlit.lighting.sun.regions import SunlitRegions, boundary_band

#: The elevations tried, degrees either side of the estimate's.
ELEVATION_RANGE_DEG = 8.0
#: Their step, degrees.
ELEVATION_STEP_DEG = 0.25
#: The azimuths tried, degrees either side of the estimate's (steps of 1 degree).
AZIMUTH_RANGE_DEG = 2.0
#: The least number of far-end samples (samples the candidates disagree on) for a refinement.
MIN_SAMPLES = 15
#: The refinement must remove at least this many standard deviations of the initial sun's disagreements
#: (counted as Poisson: ``MIN_GAIN x sqrt(n0)``) ...
MIN_GAIN = 2.0
#: ... and at least this many.
MIN_GAIN_SAMPLES = 4
#: A counted shadow sample is dropped when its edge's penumbra is more than this times the one the
#: occluder in view would cast (plus the image's own blur, one pixel's footprint).
PENUMBRA_FACTOR = 3.0


@dataclass
class ShadowLength:
    """What :func:`refine_shadow_length` found.

    Attributes
    ----------
    direction : (3,) unit
        The refined sun (the initial one when not ``refined``).
    refined : bool
    note : str
        What it did, or why it left the estimate.
    samples : int
        The far-end samples counted.
    disagreements : (int, int)
        The initial sun's and the refined sun's.
    elevation_shift_deg, azimuth_shift_deg : float
        Refined minus initial.
    penumbra_dropped : int
        Shadow samples dropped by the penumbra's distance cue.
    """

    direction: np.ndarray
    refined: bool
    note: str
    samples: int = 0
    disagreements: tuple = (0, 0)
    elevation_shift_deg: float = 0.0
    azimuth_shift_deg: float = 0.0
    penumbra_dropped: int = 0
    profile: tuple | None = None    # (d_elevation_deg (K,), d_azimuth_deg (K,), disagreements (K,)) when counted

    def record(self) -> dict:
        """JSON-serialisable fields for the run record (``sun_shadow_length``)."""
        return {"refined": bool(self.refined), "note": self.note, "samples": int(self.samples),
                "disagreements": [int(x) for x in self.disagreements],
                "elevation_shift_deg": float(self.elevation_shift_deg),
                "azimuth_shift_deg": float(self.azimuth_shift_deg), "penumbra_dropped": int(self.penumbra_dropped)}


def elevation_azimuth_frame(v, n):
    """(elevation radians, h, b): ``v = cos(e) h + sin(e) n`` with ``h`` the unit horizontal part of
    ``v`` on the plane of normal ``n`` and ``b = n x h``."""
    v, n = normalize(v), normalize(n)
    h = v - (v @ n) * n
    h = normalize(h) if np.linalg.norm(h) > 1e-9 else normalize(np.cross(n, [1.0, 0.0, 0.0]))
    return float(np.arcsin(np.clip(v @ n, -1.0, 1.0))), h, np.cross(n, h)


def candidate_suns(v, n, elevation_range_deg: float = ELEVATION_RANGE_DEG,
                   elevation_step_deg: float = ELEVATION_STEP_DEG, azimuth_range_deg: float = AZIMUTH_RANGE_DEG):
    """The candidates around ``v``: ``(dirs (K, 3), d_elevation_deg (K,), d_azimuth_deg (K,))``, elevations
    kept between 1 and 89 degrees above the plane of normal ``n``."""
    e0, h, b = elevation_azimuth_frame(v, n)
    de = np.arange(-elevation_range_deg, elevation_range_deg + 1e-9, elevation_step_deg)
    da = np.arange(-azimuth_range_deg, azimuth_range_deg + 1e-9, 1.0)
    E, A = np.meshgrid(de, da, indexing="ij")
    E, A = E.ravel(), A.ravel()
    e = np.clip(e0 + np.radians(E), np.radians(1.0), np.radians(89.0))
    a = np.radians(A)
    dirs = (np.cos(e)[:, None] * (np.cos(a)[:, None] * h + np.sin(a)[:, None] * b) + np.sin(e)[:, None] * n)
    return dirs, np.degrees(e) - np.degrees(e0), A


def penumbra_length_m(distance_m, elevation_rad):
    """The full penumbra on the plane along the shadow direction at a far end: the sun's 0.53 degrees
    times the distance to the occluder edge, stretched by ``1 / sin(elevation)`` where the rays meet
    the plane at a grazing angle."""
    return SUN_DIAMETER_RAD * np.asarray(distance_m, np.float64) / max(np.sin(elevation_rad), 1e-3)


def _plane_pixels(camera, pts, shape):
    """Integer pixels (row, col) of camera-space points, and whether each is inside ``shape``."""
    q = camera.project(pts)
    ok = np.isfinite(q).all(axis=1)
    c = np.where(ok, np.floor(np.nan_to_num(q[:, 0])), -1).astype(int)
    r = np.where(ok, np.floor(np.nan_to_num(q[:, 1])), -1).astype(int)
    ok &= (c >= 0) & (c < shape[1]) & (r >= 0) & (r < shape[0])
    return r, c, ok


def _edge_blur_m(camera, Y, pts, s, step_m, n_steps: int = 12):
    """The 20-80% rise of the luminance ``Y`` read along the plane direction ``s`` (+-``n_steps`` steps of
    ``step_m`` metres) around each point, in metres times 1/0.6 (a linear ramp's full width); NaN where the
    profile leaves the image or has no contrast."""
    k = np.arange(-n_steps, n_steps + 1) * step_m
    line = pts[:, None, :] + k[None, :, None] * s[None, None, :]
    r, c, ok = _plane_pixels(camera, line.reshape(-1, 3), Y.shape)
    prof = np.where(ok, Y[np.clip(r, 0, Y.shape[0] - 1), np.clip(c, 0, Y.shape[1] - 1)], np.nan)
    prof = prof.reshape(len(pts), -1)
    out = np.full(len(pts), np.nan)
    for i, p in enumerate(prof):
        if not np.isfinite(p).all():
            continue
        lo, hi = np.percentile(p, 5), np.percentile(p, 95)
        if not hi >= 1.3 * max(lo, 1e-9):
            continue
        f = (p - lo) / (hi - lo)
        if f[0] > f[-1]:
            f = f[::-1]
        f = np.maximum.accumulate(f)
        out[i] = (np.interp(0.8, f, k) - np.interp(0.2, f, k)) / 0.6
    return out


def far_end_samples(camera, depth, normal, regions: SunlitRegions, receiver, n_points: int = 800, seed: int = 0,
                    band_frac: float = 0.03):
    """Samples in the band along the sunlit region's boundary on ``receiver`` (both sides):
    ``(points (N, 3) on the surface, their lift (N,), is_lit (N,))``, the lift ``0.01 z + 0.01`` being the
    height above the surface at which a ray starts (:func:`refine_shadow_length`)."""
    d = np.asarray(depth, np.float32)
    ok = np.isfinite(d) & (d > 0)
    if receiver is not None:
        ok &= receiver
    lit, shadow = regions.lit & ok, regions.shadow & ok
    eroded, dilated = boundary_band(regions.lit & ok, band_frac)
    band = (lit & ~eroded) | (shadow & dilated)
    rows, cols = np.nonzero(band)
    if rows.size > n_points:
        pick = np.random.default_rng(seed).choice(rows.size, n_points, replace=False)
        rows, cols = rows[pick], cols[pick]
    on = camera.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), d[rows, cols])
    return on, 0.01 * on[:, 2] + 0.01, lit[rows, cols]


def refine_shadow_length(camera, depth, normal, shading, regions: SunlitRegions | None, receiver, plane_normal, v0,
                         n_points: int = 800, seed: int = 0) -> ShadowLength:
    """The module docstring's refinement of the sun ``v0`` (towards the sun, camera space) on the
    receiving plane of normal ``plane_normal`` and pixels ``receiver``.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth; normal : (H, W, 3); shading : (H, W, 3)
    regions : SunlitRegions or None
    receiver : (H, W) bool or None
    plane_normal : (3,)
    v0 : (3,)
    n_points : int
        Boundary samples.
    seed : int

    Returns
    -------
    ShadowLength
    """
    v0 = normalize(np.asarray(v0, np.float64))
    n = normalize(np.asarray(plane_normal, np.float64))
    if regions is None or not regions.lit.any() or not regions.shadow.any():
        return ShadowLength(v0, False, "shadow length: no sunlit region's boundary; the estimate is kept")
    d = np.asarray(depth, np.float32)
    on, lift, is_lit = far_end_samples(camera, d, normal, regions, receiver, n_points, seed)
    if len(on) < MIN_SAMPLES:
        return ShadowLength(v0, False, f"shadow length: {len(on)} boundary samples; the estimate is kept")
    dirs, de, da = candidate_suns(v0, n)
    field = DepthField(camera, d, max_width=320)
    finite = d[np.isfinite(d) & (d > 0)]
    max_dist = 3.0 * float(np.percentile(finite, 95))
    # each ray starts where it has risen ``lift`` above the surface (clear of the surface's own depth),
    # on the ray from the surface point itself: lifting the origin instead would shorten every shadow
    t0 = lift[None, :] / np.maximum(dirs @ n, 0.02)[:, None]                       # (K, N)
    origins = on[None, :, :] + t0[..., None] * dirs[:, None, :]
    blocked, _, t_hit, _, _ = field.march(origins, dirs[:, None, :], max_dist, n_steps=64)
    t_hit = t_hit + t0
    varies = blocked.any(axis=0) & ~blocked.all(axis=0)
    e0, h, _ = elevation_azimuth_frame(v0, n)
    s = -h                                      # the shadow direction on the plane (away from the sun)
    # a shadowed sample counts only where the photo shows light beyond it along s (the far end is visible)
    shadow_ok = np.zeros(len(on), bool)
    span = 3.0 * np.tan(np.radians(ELEVATION_RANGE_DEG)) * np.median(np.abs(on @ n))   # generous
    steps = np.linspace(0.01, max(span, 0.05), 24)
    for i in np.nonzero(varies & ~is_lit)[0]:
        r, c, ok = _plane_pixels(camera, on[i][None] + steps[:, None] * s[None], regions.lit.shape)
        shadow_ok[i] = bool(np.any(regions.lit[r[ok], c[ok]]))
    count = varies & (is_lit | shadow_ok)
    # the penumbra as a distance cue: a counted shadow sample whose edge is far blurrier than an occluder
    # in view would cast was cast by one farther away (the opening out of view)
    dropped = 0
    idx = np.nonzero(count & ~is_lit)[0]
    if idx.size:
        Y = np.nan_to_num(luminance(shading).astype(np.float32))
        px = float(np.median(on[idx, 2])) / float(camera.K[0, 0])          # a pixel's footprint, metres
        step = max(px / max(np.sin(e0), 0.05) / 2.0, 1e-3)
        blur = _edge_blur_m(camera, Y, on[idx], s, step)
        hit = np.where(blocked[:, idx], t_hit[:, idx], np.nan)
        with np.errstate(all="ignore"):
            dist = np.nanmin(hit, axis=0)
        expected = penumbra_length_m(dist, e0) + px / max(np.sin(e0), 0.05)
        far = np.isfinite(blur) & np.isfinite(expected) & (blur > PENUMBRA_FACTOR * expected)
        count[idx[far]] = False
        dropped = int(far.sum())
    m = int(count.sum())
    if m < MIN_SAMPLES:
        return ShadowLength(v0, False, f"shadow length: {m} far-end samples of occluders in view (< {MIN_SAMPLES}: "
                                       "no far end visible); the estimate is kept", m, penumbra_dropped=dropped)
    predicted_shadow = blocked[:, count]
    wrong = (predicted_shadow != ~is_lit[count][None, :]).sum(axis=1)
    k0 = int(np.argmin(np.abs(de) + np.abs(da)))
    profile = (de, da, wrong)
    best = int(wrong.min())
    sel = wrong <= best + max(1.0, np.sqrt(best))      # the minimum's noise: the candidates within it
    e_sel, a_sel = de[sel], da[sel]
    if e_sel.max() >= ELEVATION_RANGE_DEG - 1e-6 or e_sel.min() <= -ELEVATION_RANGE_DEG + 1e-6:
        return ShadowLength(v0, False, f"shadow length: the best elevations reach the {ELEVATION_RANGE_DEG:g} deg "
                                       "range's end (not bracketed); the estimate is kept", m,
                            (int(wrong[k0]), best), penumbra_dropped=dropped, profile=profile)
    gain = int(wrong[k0]) - best
    if gain < max(MIN_GAIN_SAMPLES, MIN_GAIN * np.sqrt(int(wrong[k0]))):
        return ShadowLength(v0, False, f"shadow length: {m} far-end samples, {int(wrong[k0])} disagree with the "
                                       f"estimate and {best} at best (too small a gain); the estimate is kept", m,
                            (int(wrong[k0]), best), penumbra_dropped=dropped, profile=profile)
    d_e, d_a = float(e_sel.mean()), float(a_sel.mean())
    e = np.clip(e0 + np.radians(d_e), np.radians(1.0), np.radians(89.0))
    _, hh, bb = elevation_azimuth_frame(v0, n)
    a = np.radians(d_a)
    v = normalize(np.cos(e) * (np.cos(a) * hh + np.sin(a) * bb) + np.sin(e) * n)
    note = (f"shadow length: {m} far-end samples of occluders in view, disagreements {int(wrong[k0])} -> {best}; "
            f"elevation {np.degrees(e0):.1f} -> {np.degrees(e):.1f} deg, azimuth {d_a:+.1f} deg")
    return ShadowLength(v, True, note, m, (int(wrong[k0]), best), float(np.degrees(e) - np.degrees(e0)), d_a,
                        dropped, profile)


def refine_estimate(est: SunEstimate, checks=SUN_CHECKS) -> SunEstimate:
    """The estimate with its sun refined by :func:`refine_shadow_length` on its own evidence (the
    receiving surface's pixels and sunlit regions), its irradiance recomputed for the new direction and
    the refinement's record (``shadow_length``) and note added. Unchanged (but for the note and record)
    when the refinement cannot be checked, when the answer is to be used as found (``SunResult.refine``
    False), or when the refined sun fails a physical check (``checks``) the estimate passed; the
    confidence is kept either way."""
    ev = est.evidence
    if ev is None or not est.answer.refine:
        return est
    r = refine_shadow_length(ev.camera, ev.depth, ev.normal, ev.shading, ev.regions, ev.receiver, ev.plane_normal,
                             est.direction)
    note = r.note
    after = None
    if r.refined and checks:
        before, after = check_hypotheses(ev, np.stack([est.direction, r.direction]), checks)
        new = {c.name for c in failed(after)} - {c.name for c in failed(before)}
        if new:
            note += f"; rejected: it fails {describe_failures([c for c in after if c.name in new])}"
            r = replace(r, refined=False, direction=est.direction, note=note)
    rec = r.record()
    if not r.refined:
        return replace(est, notes=est.notes + [note], shadow_length=rec)
    v = r.direction
    irradiance = sun_irradiance_from_shading(ev.shading, ev.normal, ev.regions, ev.receiver, v)
    return replace(est, direction=v, notes=est.notes + [note], shadow_length=rec, irradiance=irradiance,
                   refined=True, checks=list(after) if after is not None else est.checks)


__all__ = ["AZIMUTH_RANGE_DEG", "ELEVATION_RANGE_DEG", "ELEVATION_STEP_DEG", "MIN_GAIN", "MIN_GAIN_SAMPLES",
           "MIN_SAMPLES", "PENUMBRA_FACTOR", "ShadowLength", "candidate_suns", "elevation_azimuth_frame",
           "far_end_samples", "penumbra_length_m", "refine_estimate", "refine_shadow_length"]
