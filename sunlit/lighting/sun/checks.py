"""Physical checks of a sun hypothesis: what no sun can do, tested on the evidence before the driver
chooses (issue 27, item 6).

Each check is a function ``(evidence, directions (K, 3)) -> list of Check`` (one per direction), named
in the record; its answer is ``"pass"``, ``"fail"`` or ``"unknown"`` (the evidence it needs is absent or
too thin), with the number it measured and the threshold it compared it with:

- :func:`below_horizon`           the sun must stand above the receiving plane's horizon:
                                  elevation ``asin(v . up) > HORIZON_MARGIN_DEG``;
- :func:`lit_vs_shadow`           sunlit samples must see the sun and shadowed ones must not: among the
                                  visibility scorer's rays with a known outcome (blocked by a surface in
                                  view, or seen to escape through an opening or into the sky;
                                  :func:`~sunlit.lighting.sun.visibility.visibility_scorer`), the share
                                  that agrees with the photo's sunlit/shadow classification must be at
                                  least :data:`LIT_SHADOW_MIN_AGREEMENT`;
- :func:`shadow_edge_directions`  a normal-aligned occluder's shadow runs along the sun's azimuth on the
                                  surface (projective-shading paper Fig. 5): the dominant families of
                                  straight shadow edges
                                  (:func:`~sunlit.lighting.sun.shadow_edges.shadow_edges`) must run along
                                  the hypothesis's cast-shadow direction at the edges, within
                                  :data:`EDGE_DIRECTION_TOL_DEG` for at least one of them;
- :func:`through_opaque_wall`     the ray towards the sun from a sunlit point on the receiver must leave
                                  through an opening, not through a seen opaque wall: where it meets the
                                  nearest wall plane in view (:func:`~sunlit.geometry.layout.wall_normals`)
                                  at a pixel that shows that wall, it is blocked; at most
                                  :data:`OPAQUE_WALL_MAX_SHARE` of the rays with a known outcome may be;
- :func:`lit_faces_sun`           a surface the sun lights faces it: the clearly sunlit pixels off the
                                  receiver (a wall, a box's side) must have ``n . v > 0``; at most
                                  :data:`FACING_AWAY_MAX_SHARE` of them may face away (not in
                                  :data:`SUN_CHECKS`: see there).

The driver (:func:`sunlit.lighting.sun.estimate.estimate_sun`) runs :data:`SUN_CHECKS` on its estimate
and its rivals with :func:`check_hypotheses` and chooses (:func:`~sunlit.lighting.sun.estimate.apply_checks`):
a failing rival is dropped; a failing estimate is dropped for a check of the direction alone
(:data:`CERTAIN_CHECKS`), else kept and penalised (its confidence capped), as the evidence checks read the
same, possibly wrong, geometry the estimate came from. Where the evidence is thin a check answers
unknown, not fail. The thresholds were set on the development benchmark's true suns (docs/benchmarks.md,
"Physical checks of the sun").
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sunlit.colour import luminance
from sunlit.geometry.directions import normalize
from sunlit.geometry.pixels import valid_geometry
from sunlit.lighting.sun.evidence import SunEvidence
from sunlit.lighting.sun.shadow_edges import parallel_families

#: :func:`below_horizon`: the least elevation above the receiving plane, degrees.
HORIZON_MARGIN_DEG = 1.0
#: :func:`lit_vs_shadow`: the least share of the sunlit samples' known rays that escape.
LIT_SHADOW_MIN_AGREEMENT = 0.5
#: :func:`lit_vs_shadow`: fewer known rays than this: unknown.
LIT_SHADOW_MIN_KNOWN = 12
#: :func:`shadow_edge_directions`: the largest angle on the surface, degrees, between a dominant family's
#: edges and the hypothesis's cast-shadow direction (the family's length-weighted median).
EDGE_DIRECTION_TOL_DEG = 12.0
#: :func:`shadow_edge_directions`: a family is dominant when it holds this share of the edges' weight.
EDGE_DOMINANT_SHARE = 0.10
#: :func:`shadow_edge_directions`: a disagreement fails only when the heaviest family holds this share.
EDGE_STRONG_SHARE = 0.4
#: :func:`shadow_edge_directions`: fewer edges than this: unknown.
EDGE_MIN_COUNT = 2
#: :func:`through_opaque_wall`: the largest share of the known rays that may pass through a seen wall.
OPAQUE_WALL_MAX_SHARE = 0.5
#: :func:`through_opaque_wall`: fewer known rays than this: unknown.
OPAQUE_WALL_MIN_KNOWN = 24
#: :func:`through_opaque_wall`: its samples are the receiver's pixels this many times brighter than the
#: sunlit threshold (clearly sunlit: not the penumbra's edge, nor a bright shadow near the threshold).
CLEARLY_LIT = 1.25
#: :func:`through_opaque_wall`: a ray is blocked only where it meets a wall at least this share of the
#: image width inside the wall's pixels and the frame (a window's frame, a layout's guessed wall edge).
WALL_MARGIN = 0.03
#: :func:`lit_faces_sun`: the largest share of the clearly sunlit pixels off the receiver that may face away
#: from the sun (``n . v < -sin 3 deg``; normals near the boundary of a surface, a bright paint).
FACING_AWAY_MAX_SHARE = 0.5
#: :func:`lit_faces_sun`: fewer such pixels than this: unknown.
FACING_MIN_PIXELS = 50


@dataclass(frozen=True)
class Check:
    """One physical check's answer for one hypothesis."""

    name: str
    result: str                  # "pass", "fail" or "unknown"
    value: float | None          # what was measured (None when unknown for want of evidence)
    threshold: float

    @property
    def failed(self) -> bool:
        return self.result == "fail"

    def record(self) -> dict:
        """``name``, ``result``, ``value``, ``threshold`` (JSON-serialisable)."""
        return {"name": self.name, "result": self.result,
                "value": None if self.value is None else float(self.value), "threshold": float(self.threshold)}


def _unknown(name: str, threshold: float, k: int) -> list:
    return [Check(name, "unknown", None, threshold) for _ in range(k)]


def below_horizon(ev: SunEvidence, dirs) -> list:
    """The sun below the receiving plane's horizon (``ev.sky_up``: the ground's up, else the plane's
    normal): value the elevation in degrees, fail at or below :data:`HORIZON_MARGIN_DEG`."""
    up = normalize(ev.sky_up)
    elev = np.degrees(np.arcsin(np.clip(np.atleast_2d(dirs) @ up, -1.0, 1.0)))
    return [Check("below_horizon", "fail" if e <= HORIZON_MARGIN_DEG else "pass", float(e), HORIZON_MARGIN_DEG)
            for e in elev]


def lit_vs_shadow(ev: SunEvidence, dirs) -> list:
    """A hypothesis that leaves in shadow what the photo shows sunlit.

    The visibility scorer's samples (sunlit and shadowed pixels on the receiver, half along the sunlit
    region's boundary) are traced towards the sun through the depth map; a ray is known when it is
    blocked by a surface in view or seen to escape (through an opening or into the sky in view). The value
    is the sunlit samples' agreement: the share of their known rays that escape. Fail below
    :data:`LIT_SHADOW_MIN_AGREEMENT`; unknown with fewer than :data:`LIT_SHADOW_MIN_KNOWN` known rays or
    without sunlit regions.

    Notes
    -----
    The shadowed samples' agreement (blocked rays) is recorded in no decision: a shadowed point's ray
    "escapes" whenever its occluder is out of view or thinner than the march's steps -- it passes behind
    the sky in view -- so for the true sun of the outdoor benchmark's cases 4 and 5 (256 px) 89 of 104 and
    36 of 47 of them escaped; a sunlit ray is blocked only by a surface the depth map has.
    """
    dirs = np.atleast_2d(dirs)
    name, thr = "lit_vs_shadow", LIT_SHADOW_MIN_AGREEMENT
    if ev.regions is None or ev.scorer is None:
        return _unknown(name, thr, len(dirs))
    out = []
    for lit_esc, lit_blk, _, _ in ev.scorer.outcomes(dirs):
        known = int(lit_esc + lit_blk)
        if known < LIT_SHADOW_MIN_KNOWN:
            out.append(Check(name, "unknown", None, thr))
            continue
        value = float(lit_esc) / known
        out.append(Check(name, "fail" if value < thr else "pass", value, thr))
    return out


def edge_direction_errors(ev: SunEvidence, dirs) -> np.ndarray:
    """(K, E) angles, degrees in [0, 90], on each shadow edge's surface between the edge (``e_s``) and the
    shadow a normal-aligned occluder casts there for each hypothesis, ``v - (v . n) n`` (``n`` the
    surface's normal ``e_a``; projective-shading paper Fig. 5). NaN where the sun is within 3 degrees of
    the normal (the shadow is a point).

    Notes
    -----
    The angle is measured on the surface, not in the image: on a floor seen at a grazing angle the image
    compresses directions (30 degrees on the floor of tests/lighting/sun/test_sun_checks.py's room are
    about 10 in the image), so an image threshold would mean a different sun error in every photo. An
    edge's image direction and its direction on the surface are the same line through the depth map.
    """
    dirs = np.atleast_2d(np.asarray(dirs, np.float64))
    out = np.full((len(dirs), len(ev.edges)), np.nan)
    for j, e in enumerate(ev.edges):
        n = normalize(e.e_a)
        t = e.e_s - (e.e_s @ n) * n
        if np.linalg.norm(t) < 1e-9:
            continue
        t = normalize(t)
        s = dirs - (dirs @ n)[:, None] * n[None]
        ok = np.linalg.norm(s, axis=1) >= np.sin(np.radians(3.0))
        c = np.abs(s @ t) / np.maximum(np.linalg.norm(s, axis=1), 1e-12)
        out[ok, j] = np.degrees(np.arccos(np.clip(c[ok], 0.0, 1.0)))
    return out


def _weighted_median(x, w) -> float:
    order = np.argsort(x)
    cw = np.cumsum(w[order])
    return float(x[order][np.searchsorted(cw, 0.5 * cw[-1])])


def shadow_edge_directions(ev: SunEvidence, dirs) -> list:
    """A hypothesis whose cast shadows run across the photo's dominant shadow edges.

    The edges are grouped into families by their planes ``span(e_a, e_s)`` (4 degrees,
    :func:`~sunlit.lighting.sun.shadow_edges.parallel_families`; the wall-parallel ones, cast by a sill or a
    lintel, weigh a tenth); a family holding at least :data:`EDGE_DOMINANT_SHARE` of the weight is dominant.
    For each dominant family the length-weighted median of :func:`edge_direction_errors`; the value is
    the smallest of them (one dominant family cast by normal-aligned occluders suffices: the others may
    be a sill's). Above :data:`EDGE_DIRECTION_TOL_DEG` it fails when the heaviest family is clearly the
    photo's shadow direction (at least :data:`EDGE_STRONG_SHARE` of the weight, two edges or more), else
    it is unknown (scattered short edges: at 128 px the development room's true sun is 26 degrees from
    every family); unknown also with fewer than :data:`EDGE_MIN_COUNT` edges.

    Notes
    -----
    The check cannot tell the sun from its mirrored azimuth (both cast shadows along the same line);
    :func:`lit_vs_shadow` can, where the occluders are in view.
    """
    dirs = np.atleast_2d(dirs)
    name, thr = "shadow_edge_directions", EDGE_DIRECTION_TOL_DEG
    if len(ev.edges) < EDGE_MIN_COUNT:
        return _unknown(name, thr, len(dirs))
    M = np.array([e.m for e in ev.edges])
    w = np.array([e.weight for e in ev.edges])
    families = parallel_families(M, w, 3, 4.0)
    fams = [mem for total, _, mem in families if total >= EDGE_DOMINANT_SHARE * w.sum()]
    strong = families[0][0] >= EDGE_STRONG_SHARE * w.sum() and families[0][2].sum() >= 2
    err = edge_direction_errors(ev, dirs)
    out = []
    for row in err:
        vals = []
        for mem in fams:
            ok = mem & np.isfinite(row)
            if ok.any():
                vals.append(_weighted_median(row[ok], w[ok]))
        if not vals:
            out.append(Check(name, "unknown", None, thr))
            continue
        value = min(vals)
        out.append(Check(name, "pass" if value <= thr else ("fail" if strong else "unknown"), value, thr))
    return out


def wall_planes(ev: SunEvidence, tol_deg: float = 10.0, min_pixels: int = 200) -> list:
    """The walls in view as planes ``(w, offset, mask)``: for each of ``ev.walls`` the pixels whose normal
    is within ``tol_deg`` of it (at least ``min_pixels``) and the median of ``w . X`` over them."""
    valid = valid_geometry(ev.depth, ev.normal)
    pts = ev.camera.points_from_depth(np.where(valid, ev.depth, 0.0))
    out = []
    for w in ev.walls:
        w = normalize(w)
        mask = valid & (ev.normal @ w > np.cos(np.radians(tol_deg)))
        if mask.sum() >= min_pixels:
            out.append((w, float(np.median(pts[mask] @ w)), mask))
    return out


def through_opaque_wall(ev: SunEvidence, dirs, n_samples: int = 300) -> list:
    """A sun that reaches the sunlit receiver only through a seen opaque wall.

    From up to ``n_samples`` clearly sunlit receiver pixels (:data:`CLEARLY_LIT`; an even subsample)
    the ray towards the sun meets the nearest wall plane ahead of it (:func:`wall_planes`) at ``H``.
    Where ``H`` projects into the image: a pixel of that wall at ``H``'s depth (within 3% + 2 cm), at
    least :data:`WALL_MARGIN` of the width inside the wall's pixels and the frame, is a seen opaque wall
    -- blocked; a pixel of unknown depth or seen farther than ``H`` is an opening (a
    window, the sky) -- passed; a pixel seen nearer hides ``H`` -- unknown, as is ``H`` out of view. The
    value is the blocked share of the known rays; fail above :data:`OPAQUE_WALL_MAX_SHARE`, unknown with
    fewer than :data:`OPAQUE_WALL_MIN_KNOWN` known rays, without sunlit regions or walls in view.
    """
    dirs = np.atleast_2d(np.asarray(dirs, np.float64))
    name, thr = "through_opaque_wall", OPAQUE_WALL_MAX_SHARE
    if ev.regions is None or not ev.walls:
        return _unknown(name, thr, len(dirs))
    lit = ev.regions.lit & (ev.receiver if ev.receiver is not None else True) & valid_geometry(ev.depth, ev.normal)
    lit &= luminance(ev.shading) >= CLEARLY_LIT * ev.regions.threshold     # not the penumbra's edge
    rows, cols = np.nonzero(lit)
    planes = wall_planes(ev)
    if rows.size < OPAQUE_WALL_MIN_KNOWN or not planes:
        return _unknown(name, thr, len(dirs))
    pick = np.linspace(0, rows.size - 1, min(n_samples, rows.size)).astype(int)
    rows, cols = rows[pick], cols[pick]
    P = ev.camera.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), ev.depth[rows, cols])
    H_, W_ = ev.depth.shape
    r_er = max(1, int(WALL_MARGIN * W_))
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r_er + 1, 2 * r_er + 1))
    cores = [cv2.erode(mask.astype(np.uint8), ker) > 0 for _, _, mask in planes]
    out = []
    for v in dirs:
        t_best = np.full(len(P), np.inf)
        k_best = np.full(len(P), -1)
        for k, (w, off, _) in enumerate(planes):
            vw = float(v @ w)
            if vw > -1e-6:        # the ray runs along or away from this wall's front
                continue
            t = (off - P @ w) / vw
            better = (t > 1e-3) & (t < t_best)
            t_best[better], k_best[better] = t[better], k
        hit = k_best >= 0
        Hp = P + np.where(hit, t_best, 0.0)[:, None] * v[None]        # no hit: t = inf, and inf * 0 is NaN
        pix = ev.camera.project(np.where(hit[:, None], Hp, 1.0))
        c, r = np.floor(pix[:, 0]), np.floor(pix[:, 1])
        m = WALL_MARGIN * W_        # away from the frame, where a layout's walls are guessed
        inside = hit & np.isfinite(c) & np.isfinite(r) & (Hp[:, 2] > 1e-3) & (c >= m) & (c < W_ - m) & (r >= m) \
            & (r < H_ - m)
        ci, ri = np.where(inside, c, 0).astype(int), np.where(inside, r, 0).astype(int)
        d = ev.depth[ri, ci]
        z = Hp[:, 2]
        tol = 0.03 * z + 0.02
        unknown_d = ~(np.isfinite(d) & (d > 0))
        wall_n = np.array([planes[k][0] if k >= 0 else np.zeros(3) for k in k_best])
        same_wall = np.einsum("ij,ij->i", ev.normal[ri, ci].astype(np.float64), wall_n) > np.cos(np.radians(20.0))
        core = np.array([cores[k][ri[i], ci[i]] if k >= 0 else False for i, k in enumerate(k_best)])
        blocked = inside & ~unknown_d & (np.abs(d - z) < tol) & same_wall & core
        opening = inside & (unknown_d | (d > z + tol))
        known = int(blocked.sum() + opening.sum())
        if known < OPAQUE_WALL_MIN_KNOWN:
            out.append(Check(name, "unknown", None if known == 0 else float(blocked.sum()) / known, thr))
            continue
        share = float(blocked.sum()) / known
        out.append(Check(name, "fail" if share > thr else "pass", share, thr))
    return out


def lit_faces_sun(ev: SunEvidence, dirs) -> list:
    """A sun that lights a surface turned away from it.

    Direct sunlight on a surface of normal ``n`` is ``E max(0, n . v) / pi`` (SPEC's shading): a pixel the
    sun lights faces it. The samples are the clearly sunlit pixels (:data:`CLEARLY_LIT`) off the receiver
    with valid geometry, 2 pixels inside their region (not a normal's edge); the value is the share with
    ``n . v < -sin 3 deg``. Fail above :data:`FACING_AWAY_MAX_SHARE`; unknown with fewer than
    :data:`FACING_MIN_PIXELS` samples or without sunlit regions (the receiver's own pixels say nothing
    here: every hypothesis above the horizon lights them).
    """
    dirs = np.atleast_2d(np.asarray(dirs, np.float64))
    name, thr = "lit_faces_sun", FACING_AWAY_MAX_SHARE
    if ev.regions is None:
        return _unknown(name, thr, len(dirs))
    lit = ev.regions.lit & valid_geometry(ev.depth, ev.normal)
    lit &= luminance(ev.shading) >= CLEARLY_LIT * ev.regions.threshold
    if ev.receiver is not None:
        lit &= ~ev.receiver
    lit = cv2.erode(lit.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    if lit.sum() < FACING_MIN_PIXELS:
        return _unknown(name, thr, len(dirs))
    N = ev.normal[lit].astype(np.float64)
    away = np.sin(np.radians(3.0))
    share = (N @ dirs.T + away < 0).mean(axis=0)
    return [Check(name, "fail" if s > thr else "pass", float(s), thr) for s in share]


#: The checks the driver runs, in this order. :func:`lit_faces_sun` is built and tested but not among them: on
#: the wide test set's room 1 it rejected the true sun's rival (997 of 1000 of its "clearly sunlit" pixels off
#: the receiver faced away: bright without the sun; docs/benchmarks.md, "Never confidently wrong indoors").
SUN_CHECKS = (below_horizon, lit_vs_shadow, shadow_edge_directions, through_opaque_wall)
#: The checks of the direction alone: their failure is certain, whatever the geometry's errors (the
#: others read the depth, normals and shading the estimate came from).
CERTAIN_CHECKS = ("below_horizon",)


def check_hypotheses(ev: SunEvidence, dirs, checks=SUN_CHECKS) -> list:
    """Every check on every direction: one list of :class:`Check` (in ``checks``' order) per direction."""
    dirs = np.atleast_2d(np.asarray(dirs, np.float64))
    per_check = [check(ev, dirs) for check in checks]
    return [[pc[i] for pc in per_check] for i in range(len(dirs))]


def failed(checks: list) -> list:
    """The failed ones among one hypothesis's checks."""
    return [c for c in checks if c.failed]


def describe_failures(checks: list) -> str:
    """``"lit_vs_shadow 0.31 < 0.5, ..."`` for the failed checks."""
    def one(c):
        op = {"below_horizon": "<=", "lit_vs_shadow": "<", "shadow_edge_directions": ">",
              "through_opaque_wall": ">", "lit_faces_sun": ">"}.get(c.name, "vs")
        return f"{c.name} {c.value:.2f} {op} {c.threshold:g}"
    return ", ".join(one(c) for c in failed(checks))


__all__ = ["CERTAIN_CHECKS", "CLEARLY_LIT", "Check", "EDGE_DIRECTION_TOL_DEG", "EDGE_DOMINANT_SHARE",
           "EDGE_MIN_COUNT", "EDGE_STRONG_SHARE", "FACING_AWAY_MAX_SHARE", "FACING_MIN_PIXELS", "HORIZON_MARGIN_DEG",
           "LIT_SHADOW_MIN_AGREEMENT",
           "LIT_SHADOW_MIN_KNOWN",
           "OPAQUE_WALL_MAX_SHARE", "OPAQUE_WALL_MIN_KNOWN", "SUN_CHECKS", "WALL_MARGIN", "below_horizon",
           "check_hypotheses", "describe_failures", "edge_direction_errors", "failed", "lit_faces_sun", "lit_vs_shadow",
           "shadow_edge_directions", "through_opaque_wall", "wall_planes"]
