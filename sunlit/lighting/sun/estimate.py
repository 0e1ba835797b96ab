"""The sun's direction from one view, as an ordered list of estimators (projective-shading paper
§3.1.2; outdoor legacy-photo paper §2.2 for the sky).

The driver :func:`estimate_sun` takes the :class:`~sunlit.lighting.sun.evidence.SunEvidence` and tries the
estimators of a list in order -- each a function ``evidence -> SunResult`` in a file of its own -- keeping
each result by the estimator's name; the first direction is the initial direction v'. Then, as the
paper does:

1. refinement by the straight shadow edges (Fig. 5, :func:`~sunlit.lighting.sun.shadow_edges.refine_with_edges`;
   the opening's own jamb edges when the opening estimator answered), kept only if the visibility score,
   when the visibility search answered, does not drop by more than 0.05;
2. at most 70 degrees from the plane normal (:func:`limit_to_normal`);
3. the rivals and a confidence in [0, 1] (:func:`rivals_and_confidence`, unless the estimator ranked its
   own);
4. the physical checks of the estimate and its rivals (:mod:`sunlit.lighting.sun.checks`: not below the
   horizon, not contradicting the sunlit and shadowed pixels, along the dominant shadow edges, not
   through a seen opaque wall): a rival that fails one is dropped; an estimate below the horizon gives way
   to its best rival that passes them all, one that fails a check of the evidence is kept at most
   :data:`PENALISED_CONFIDENCE` confident; when no hypothesis passes, confidence 0, said
   (:func:`apply_checks`);
5. the sun's irradiance from the shading (:func:`~sunlit.lighting.sun.irradiance.sun_irradiance_from_shading`).

The lists:

- :data:`INDOOR_ESTIMATORS`: the envmap's brightest direction (the paper), the visibility search through
  the depth map, the opening out of view, then the shading fits and the edges' plane;
- :data:`OUTDOOR_ESTIMATORS`: the envmap, the occluders in view, the indoor ones but the opening, and the
  visible sky alone last.

:func:`estimate_photo_sun` is the photo's estimate: all that on the whole surface a click selects
(:func:`~sunlit.geometry.plane.surface_plane`), focused on its sunlit region's boundary
(:func:`sun_focus_point`), so any click on one surface gives the same sun.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from sunlit.errors import NoDirectSun, ParameterError
from sunlit.geometry.directions import normalize
from sunlit.geometry.pixels import valid_geometry
from sunlit.geometry.plane import surface_plane
from sunlit.lighting.sun.checks import CERTAIN_CHECKS, SUN_CHECKS, check_hypotheses, describe_failures, failed
from sunlit.lighting.sun.edge_plane import from_edge_plane_prior
from sunlit.lighting.sun.envmap import from_envmap
from sunlit.lighting.sun.evidence import SunEvidence, gather_evidence, photo_regions
from sunlit.lighting.sun.irradiance import sun_irradiance_from_shading
from sunlit.lighting.sun.occluders import from_occluder_projection
from sunlit.lighting.sun.opening import OpeningHypothesis, from_opening_patch
from sunlit.lighting.sun.regions import SunlitRegions, boundary_band
from sunlit.lighting.sun.response import channel_mask
from sunlit.lighting.sun.result import Rival, SunResult
from sunlit.lighting.sun.search import VisibilitySearch, mirrored_azimuth, visibility_rivals
from sunlit.lighting.sun.shading_fit import (
    ShadingFit,
    from_low_rank_shading_fit,
    from_shading_and_edge_plane,
    from_shading_fit,
)
from sunlit.lighting.sun.shadow_edges import refine_with_edges
from sunlit.lighting.sun.sky import from_sky_alone
from sunlit.lighting.sun.visibility import from_visibility

#: An estimate at least this confident is not flagged as uncertain (:meth:`SunEstimate.uncertainty`).
CONFIDENT = 0.5
#: The confidence, at most, of an estimate that failed a physical check, or of the rival that replaced
#: it (:func:`apply_checks`): the estimator preferred a sun the evidence calls impossible, so its ranking
#: is not to be trusted, and the user is asked for a sun line (below :data:`CONFIDENT`).
PENALISED_CONFIDENCE = 0.3

#: The one-line remedies of an uncertain sun, by the method's meaning of ``--sun-lines``.
REMEDY = {"projective": "give one sun line: --sun-lines XO,YO,XS,YS (a point on an occluder to its shadow's "
                        "point), or --sun-side left|right, or --sun-dir X,Y,Z",
          "outdoor": "give one object and its shadow: --sun-lines XB,YB,XT,YT;XB,YB,XS,YS (an upright object "
                     "base to top; base to its shadow's tip), or --sun-side left|right, or --sun-dir X,Y,Z"}


@dataclass
class SunEstimate:
    """The driver's answer (:func:`estimate_sun`): the refined direction and what it rests on."""

    direction: np.ndarray
    initial: np.ndarray
    initial_source: str
    refined: bool
    notes: list
    regions: SunlitRegions | None = None
    edges: list = field(default_factory=list)
    search: VisibilitySearch | None = None
    shading_fit: ShadingFit | None = None
    tried: list = field(default_factory=list)    # names of the estimators tried, in order
    rivals: list = field(default_factory=list)   # Rival: the best other hypotheses, best first
    confidence: float = 0.0                      # in [0, 1]: how clearly the answer beats its rivals
    irradiance: np.ndarray | None = None         # the sun's irradiance from the shading (SPEC units, RGB)
    inliers: tuple = ()                          # one bool per edge: the edges that refined the direction
    results: dict = field(default_factory=dict)  # estimator name -> its SunResult, in the order tried
    evidence: SunEvidence | None = None          # what the estimators looked at
    checks: list = field(default_factory=list)   # Check: the chosen sun's physical checks (sunlit.lighting.sun.checks)
    rejected: list = field(default_factory=list)  # (Rival, its checks): the hypotheses a check dropped
    all_rejected: bool = False                   # every hypothesis failed a check (the confidence is 0)
    shadow_length: dict | None = None            # the shadow-length refinement's record (.shadow_length)

    @property
    def answered_by(self) -> str:
        """The name of the estimator that gave the initial direction (the last one tried)."""
        return self.tried[-1]

    @property
    def answer(self) -> SunResult:
        """The :class:`~sunlit.lighting.sun.result.SunResult` that gave the initial direction."""
        return self.results[self.answered_by]

    @property
    def opening(self) -> OpeningHypothesis | None:
        """The opening estimator's hypothesis when it answered (the window out of view)."""
        return self.answer.opening

    @property
    def occluder_score(self):
        """The occluder projection's scorer when it answered (the sky check reuses it)."""
        return self.answer.occluder_score

    @property
    def warning(self) -> str | None:
        """The answer's own warning (a fallback's), if any."""
        return self.answer.warning

    @property
    def extra(self) -> dict | None:
        """The answer's record fields (e.g. the sky alone's ``sun_from_sky``)."""
        return self.answer.extra

    def on_side(self, side: str) -> SunEstimate:
        """The estimate with the sun on ``side`` (``"left"`` or ``"right"`` of the view: the sign of the
        direction's camera-space x): itself when it is, else its best rival that is (the estimate then
        becomes a rival). For an uncertain estimate whose rivals are the answer's mirror images.

        Raises
        ------
        ParameterError
            When neither the estimate nor any rival puts the sun there.
        """
        sign = {"left": -1.0, "right": 1.0}[side]
        if sign * self.direction[0] > 0:
            return self
        for i, r in enumerate(self.rivals):
            if sign * r.direction[0] > 0:
                me = Rival(self.direction, float("nan"), f"the estimate ({self.initial_source})", tuple(self.checks))
                rivals = [me] + self.rivals[:i] + self.rivals[i + 1:]
                return replace(self, direction=normalize(r.direction), initial=normalize(r.direction),
                               initial_source=f"{r.source} (--sun-side {side})", refined=False,
                               notes=self.notes + [f"--sun-side {side}: the best hypothesis on that side"],
                               rivals=rivals, checks=list(r.checks))
        raise ParameterError(f"--sun-side {side}: neither the estimate nor its rivals put the sun on the "
                             f"{side}; give --sun-lines or --sun-dir X,Y,Z")

    def uncertainty(self, confident: float | None = None, method: str = "projective") -> str | None:
        """The one-line warning for an estimate whose confidence is below ``confident`` (default
        :data:`CONFIDENT`): the confidence, why (every hypothesis failed a physical check; a rival close
        behind) and the method's one-line remedy (:data:`REMEDY`: ``method`` "projective" or "outdoor",
        the two meanings of ``--sun-lines``); None for a confident one."""
        if self.confidence >= (CONFIDENT if confident is None else confident):
            return None
        why = ""
        if self.all_rejected:
            why = "; every hypothesis fails a physical check"
        elif self.rivals:
            r = self.rivals[0]
            ang = float(np.degrees(np.arccos(np.clip(r.direction @ self.direction, -1, 1))))
            why = f"; a rival {ang:.0f} deg away fits nearly as well"
        return f"the sun is uncertain (confidence {self.confidence:.2f}{why}); {REMEDY[method]}"

    def warnings(self, sun_side: str | None = None, method: str = "projective") -> list:
        """What a user should be told about this estimate, one line: the answer's own warning (a fallback's);
        else, unless ``sun_side`` picked the hypothesis, the :meth:`uncertainty` warning, or for a
        confident estimate the edges did not refine, the notes."""
        if self.warning is not None:
            return [self.warning]
        if sun_side is not None:
            return []
        message = self.uncertainty(method=method)
        if message is not None:
            return [message]
        return [] if self.refined else ["; ".join(self.notes)]

    def record(self) -> dict:
        """The estimate as a JSON-serialisable dict for the run record.

        Returns
        -------
        dict
            ``sun_direction``, ``sun_direction_initial``, ``sun_direction_source``, ``sun_refined``,
            ``sun_estimators_tried``, ``sun_notes``, ``shadow_edges`` (``total``, ``inliers``); with sunlit
            regions ``sunlit_threshold`` and ``sunlit_contrast``; with a search ``visibility_score``; with a
            shading-fit direction ``shading_fit_direction`` and ``shading_fit_rank``; always ``sun_confidence``
            and ``sun_rivals`` (each ``direction``, ``score``, ``source``, ``angle_to_sun_deg``); with an
            irradiance ``sun_irradiance_estimate`` (:func:`sun_irradiance_from_shading`); and the answer's own
            fields (``SunResult.extra``, e.g. ``sun_from_sky``); ``sun_checks``, the chosen sun's physical checks
            (each ``name``, ``result`` pass / fail / unknown, ``value``, ``threshold``;
            :mod:`sunlit.lighting.sun.checks`), ``sun_rejected``, the hypotheses a check dropped (each
            ``direction``, ``score``, ``source``, ``angle_to_sun_deg`` and its failed ``sun_checks``), and
            ``sun_all_rejected``; after the shadow-length refinement ``sun_shadow_length``
            (:meth:`~sunlit.lighting.sun.shadow_length.ShadowLength.record`).
        """
        rec = {"sun_direction": self.direction.tolist(), "sun_direction_initial": self.initial.tolist(),
               "sun_direction_source": self.initial_source, "sun_refined": self.refined,
               "sun_estimators_tried": list(self.tried), "sun_notes": list(self.notes),
               "shadow_edges": {"total": len(self.edges), "inliers": int(sum(self.inliers))}}
        if self.regions is not None:
            rec["sunlit_threshold"] = self.regions.threshold
            rec["sunlit_contrast"] = self.regions.contrast
        if self.search is not None:
            rec["visibility_score"] = self.search.score
        if self.shading_fit is not None and self.shading_fit.direction is not None:
            rec["shading_fit_direction"] = self.shading_fit.direction.tolist()
            rec["shading_fit_rank"] = self.shading_fit.rank
        rec["sun_confidence"] = float(self.confidence)
        if self.irradiance is not None:
            rec["sun_irradiance_estimate"] = self.irradiance.tolist()
        rec["sun_rivals"] = [r.record() | {"angle_to_sun_deg": float(np.degrees(np.arccos(np.clip(
            r.direction @ self.direction, -1, 1))))} for r in self.rivals]
        rec["sun_checks"] = [c.record() for c in self.checks]
        rec["sun_rejected"] = [r.record() | {"angle_to_sun_deg": float(np.degrees(np.arccos(np.clip(
            r.direction @ self.direction, -1, 1)))), "sun_checks": [c.record() for c in failed(cs)]}
            for r, cs in self.rejected]
        rec["sun_all_rejected"] = bool(self.all_rejected)
        if self.shadow_length is not None:
            rec["sun_shadow_length"] = self.shadow_length
        if self.extra:
            rec.update(self.extra)
        return rec


#: Indoors, tried in this order; the first answer is refined.
INDOOR_ESTIMATORS = (from_envmap, from_visibility, from_opening_patch, from_shading_fit,
                     from_shading_and_edge_plane, from_edge_plane_prior, from_low_rank_shading_fit)
#: Outdoors there is no window, and the occluders are usually in view: the envmap, then
#: :func:`~sunlit.lighting.sun.occluders.from_occluder_projection`, then the indoor estimators but
#: :func:`~sunlit.lighting.sun.opening.from_opening_patch`, and last the visible sky alone
#: (:func:`~sunlit.lighting.sun.sky.from_sky_alone`, when the evidence has sky pixels).
OUTDOOR_ESTIMATORS = (from_envmap, from_occluder_projection) + tuple(
    f for f in INDOOR_ESTIMATORS if f not in (from_envmap, from_opening_patch)) + (from_sky_alone,)


def rivals_and_confidence(ev: SunEvidence, v, search: VisibilitySearch | None = None):
    """The rivals and confidence of an answer whose estimator did not rank its own hypotheses.

    - the visibility search's answer (``search`` given): its best directions 20 degrees away
      (:func:`~sunlit.lighting.sun.search.visibility_rivals`), confidence ``clip((s - s_rival) / 0.2, 0, 1)``;
    - the others: the mirrored azimuth (:func:`~sunlit.lighting.sun.search.mirrored_azimuth`) scored by the
      visibility scorer, the same formula (0 without a scorer: nothing in view tells them apart), at most
      :data:`PENALISED_CONFIDENCE` when the answer's own score is below ``ev.min_score`` (the visibility
      search's bar for an answer): then the margin says the rival is contradicted, not that the answer is
      right -- the geometry in view explains the shadows no better with it than with any untested
      direction (on the development room 6 a 56-degree error scored 0, as did the true sun, against its
      mirror's -0.36, and was 1.0 confident).

    Returns
    -------
    (list of Rival, float)
    """
    if search is not None:
        rivals = visibility_rivals(search, v)
        if not rivals:
            return [], 1.0
        return rivals, _margin(search.score, rivals[0].score)
    m = mirrored_azimuth(v, ev.plane_normal)
    if ev.scorer is None:
        return [Rival(m, 0.0, "mirrored azimuth")], 0.0
    s_v, s_m = ev.scorer(np.stack([v, m]))[0]
    margin = _margin(s_v, s_m)
    if not float(s_v) >= ev.min_score:
        margin = min(margin, PENALISED_CONFIDENCE)
    return [Rival(m, float(s_m), "mirrored azimuth")], margin


def _margin(s, s_rival) -> float:
    """``clip((s - s_rival) / 0.2, 0, 1)``; 0 when either score is unknown (NaN: nothing in view scores)."""
    c = (float(s) - float(s_rival)) / 0.2
    return float(np.clip(c, 0.0, 1.0)) if np.isfinite(c) else 0.0


@dataclass
class Checked:
    """What :func:`apply_checks` chose."""

    direction: np.ndarray
    source: str
    rivals: list
    confidence: float
    checks: list                 # the chosen direction's
    rejected: list               # (Rival, checks) dropped
    all_rejected: bool
    note: str | None


def apply_checks(ev: SunEvidence, v, source: str, rivals: list, confidence: float, checks=SUN_CHECKS) -> Checked:
    """The physical checks (:mod:`sunlit.lighting.sun.checks`) on the estimate ``v`` and its ``rivals``, and
    the choice.

    - a rival that fails any check is dropped (to ``rejected``);
    - the estimate passes: it stays, with its confidence;
    - it fails a check of the direction alone (:data:`~sunlit.lighting.sun.checks.CERTAIN_CHECKS`: below
      the horizon): it is dropped, its best rival that passes becomes the estimate, at most
      :data:`PENALISED_CONFIDENCE` confident;
    - it fails a check of the evidence (lit and shadowed pixels, shadow edges, walls, all read from the
      same depth the estimate came from): it is kept, penalised: at most :data:`PENALISED_CONFIDENCE`
      confident. Penalised rather than replaced because on the development benchmark an estimate of the
      photo alone failed such a check about as often from the estimated geometry's errors as from its own
      (a 0.5 and a 16 degree estimate would have given way to rivals 127 and 130 degrees off; docs/
      benchmarks.md, "Physical checks of the sun");
    - no hypothesis passes: the estimate stays, with confidence 0 and a note saying so.

    Returns
    -------
    Checked
    """
    if not checks:
        return Checked(v, source, list(rivals), confidence, [], [], False, None)
    results = check_hypotheses(ev, np.stack([v] + [r.direction for r in rivals]), checks)
    mine = results[0]
    kept = [(replace(r, checks=tuple(c)), c) for r, c in zip(rivals, results[1:]) if not failed(c)]
    dropped = [(r, c) for r, c in zip(rivals, results[1:]) if failed(c)]
    if not failed(mine):
        return Checked(v, source, [r for r, _ in kept], confidence, mine, dropped, False, None)
    why = describe_failures(mine)
    me = Rival(np.asarray(v, np.float64), float("nan"), f"the estimate ({source})")
    if not kept:
        return Checked(v, source, [], 0.0, mine, [(me, mine)] + dropped, True,
                       f"every sun hypothesis fails a physical check (the estimate: {why}); confidence 0")
    capped = min(float(confidence), PENALISED_CONFIDENCE)
    if any(c.name in CERTAIN_CHECKS for c in failed(mine)):
        (r, c), rest = kept[0], kept[1:]
        return Checked(normalize(r.direction), f"{r.source} (the estimate failed {why})", [x for x, _ in rest],
                       capped, c, [(me, mine)] + dropped, False,
                       f"the estimate failed a physical check ({why}); its best rival that passes them is used")
    return Checked(v, source, [r for r, _ in kept], capped, mine, dropped, False,
                   f"the estimate failed a physical check ({why}): kept, at most {PENALISED_CONFIDENCE:g} confident")


def limit_to_normal(v, normal, max_deg: float = 70.0) -> np.ndarray:
    """Rotate v towards the plane normal so that it is at most ``max_deg`` from it.

    Parameters
    ----------
    v : (3,) array
        Direction towards the sun.
    normal : (3,) array
        The proxy plane's normal N_o.
    max_deg : float
        Largest angle from the normal, in degrees.

    Returns
    -------
    (3,) float64
        Unit vector: ``v`` normalised when within ``max_deg``, else the direction ``max_deg`` from the
        normal in the plane of ``v`` and the normal (the normal itself when ``v`` is antiparallel to it).

    References
    ----------
    Projective-shading paper, §3.1.2 (deviation from N_o limited to 70 degrees).
    """
    v, n = normalize(v), normalize(normal)
    ang = np.degrees(np.arccos(np.clip(v @ n, -1, 1)))
    if ang <= max_deg:
        return v
    t = v - (v @ n) * n
    if np.linalg.norm(t) < 1e-9:
        return n
    t = normalize(t)
    a = np.radians(max_deg)
    return np.cos(a) * n + np.sin(a) * t


def estimate_sun(ev: SunEvidence, estimators=INDOOR_ESTIMATORS, refine: bool = True,
                 max_deg: float = 70.0, checks=SUN_CHECKS) -> SunEstimate:
    """The whole §3.1.2 estimate on one evidence: an initial direction from the first of ``estimators``
    that gives one, refinement by the shadow edges, at most ``max_deg`` from the plane normal, the rivals
    and the confidence (module docstring).

    Parameters
    ----------
    ev : SunEvidence
        :func:`~sunlit.lighting.sun.evidence.gather_evidence`.
    estimators : sequence of functions ``f(SunEvidence) -> SunResult``
        Tried in order (default :data:`INDOOR_ESTIMATORS`); each result is kept by the function's name
        (``SunEstimate.results``; ``tried`` lists the names, the last one gave the direction).
    refine : bool
        Project the initial direction onto the shadow edges' plane (Fig. 5).
    max_deg : float
        The elevation limit: at most this far from the plane normal.
    checks : sequence of check functions
        The physical checks (default :data:`~sunlit.lighting.sun.checks.SUN_CHECKS`; empty: none), applied by
        :func:`apply_checks`.

    Returns
    -------
    SunEstimate

    Raises
    ------
    NoDirectSun
        When no estimator gives a direction (no sunlit region, envmap or usable geometry).

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5.
    """
    notes, results, win = list(ev.notes), {}, None
    for estimator in estimators:
        result = estimator(ev)
        results[estimator.__name__] = result
        notes.extend(result.notes)
        if result.direction is not None:
            win = result
            break
    if win is None:
        raise NoDirectSun("could not estimate the sun direction (no sunlit region, envmap or usable "
                          "geometry)")
    # the visibility search, when it ran (it decides whether a refinement is checked, and is recorded)
    search = next((r.search for r in results.values() if r.search is not None), None)
    edges = list(ev.edges)
    v0 = normalize(win.direction) if win.refine else np.asarray(win.direction, np.float64)
    v, refined, inliers = v0, False, (False,) * len(edges)
    if refine and win.refine and win.refine_edges:
        # the opening's answer lies in its jamb edges' plane by construction (Fig. 5's refinement
        # with the edges it used; the sill and head edges' occluders are not normal-aligned)
        inliers = tuple(k in set(win.refine_edges) for k in range(len(edges)))
        refined = True
        notes.append(f"{len(win.refine_edges)} of {len(edges)} shadow edges (the opening's jambs)")
    elif refine and win.refine and ev.regions is not None:
        ref = refine_with_edges(v0, edges)
        notes.append(ref.note)
        inliers = ref.inliers or inliers
        if ref.used_edges:
            v, refined = ref.direction, True
            if search is not None and search.score >= ev.min_score:
                # the geometry in view can check the refinement: keep it only if it
                # explains the shadows about as well as the initial direction
                s0, s1 = ev.scorer(np.stack([v0, v]))[0]
                if s1 < s0 - 0.05:
                    v, refined = v0, False
                    notes.append(f"refinement rejected: visibility score {s0:.2f} -> {s1:.2f}")
    if not refined:
        notes.append("using the initial sun direction")
    if win.refine:
        v = limit_to_normal(v, ev.plane_normal, max_deg)
    if win.rivals is not None:
        rivals, confidence = list(win.rivals), win.confidence
    else:
        rivals, confidence = rivals_and_confidence(ev, v, win.search)
    chosen = apply_checks(ev, v, win.source, rivals, confidence, checks)
    if chosen.note is not None:
        notes.append(chosen.note)
    if chosen.direction is not v:
        v, refined = chosen.direction, False
    irradiance = sun_irradiance_from_shading(ev.shading, ev.normal, ev.regions, ev.receiver, v)
    return SunEstimate(v, v0, chosen.source, refined, notes, ev.regions, edges, search, ev.shading_fit,
                       list(results), chosen.rivals, chosen.confidence, irradiance, inliers, results, ev,
                       chosen.checks, chosen.rejected, chosen.all_rejected)


def sun_focus_point(camera, depth, regions: SunlitRegions | None, receiver, band_frac: float = 0.03):
    """Where the photo's estimate looks: the 3D centroid of the largest connected piece (8-connected) of
    the band ``band_frac`` of the width wide around the sunlit region's boundary on ``receiver`` - where
    the shadows' evidence is (the visibility search samples near it, :func:`near_point_mask`). Indoors
    that is the outline of the patch a window casts, outdoors the outline of the shadows. None without
    regions or a boundary.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth
    regions : SunlitRegions or None
    receiver : (H, W) bool or None
    band_frac : float

    Returns
    -------
    (3,) float64 or None

    Notes
    -----
    Measured against the centroid of the largest sunlit patch: indoors about the same, and outdoors,
    where the largest sunlit patch is most of the ground, far from the occluders, better, both from the
    shadows alone and with the sky (docs/history.md, "Single-view estimation, round 2", "Outdoors").
    """
    if regions is None or receiver is None:
        return None
    eroded, dilated = boundary_band(regions.lit & receiver, band_frac)
    band = (dilated & ~eroded & receiver).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(band, connectivity=8)
    if n < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    rows, cols = np.nonzero(lab == k)
    return camera.unproject(np.stack([cols + 0.5, rows + 0.5], axis=1), depth[rows, cols]).mean(axis=0)


def estimate_photo_sun(camera, depth, normal, shading, plane, envmap=None, refine: bool = True,
                       estimators=INDOOR_ESTIMATORS, sky=None, up=None, checks=SUN_CHECKS, image=None,
                       ldr: bool = True):
    """One sun per photo: :func:`estimate_sun` on the whole surface a click's ``plane`` selects
    (:func:`~sunlit.geometry.plane.surface_plane`: its least-squares plane and all its pixels), focused
    on the longest stretch of its sunlit region's boundary (:func:`sun_focus_point`) rather than on the
    click. Any click on one surface gives the same estimate.

    Parameters
    ----------
    camera : Camera
    depth : (H, W) z-depth; normal : (H, W, 3); shading : (H, W, 3)
    plane : Plane
        A plane on the receiving surface (a click's, :func:`~sunlit.geometry.plane.plane_at`).
    envmap : equirect envmap, optional
    refine : bool
        As :func:`estimate_sun`.
    estimators : sequence
        As :func:`estimate_sun` (outdoors :data:`OUTDOOR_ESTIMATORS`).
    sky, up : optional
        The photo's sky pixels and the up they were taken with
        (:func:`~sunlit.lighting.sun.sky.from_sky_alone`).
    checks : sequence
        As :func:`estimate_sun`.
    image : (H, W, 3) linear photo, optional
        Of the depth map's resolution: its clipped and near-black pixels take no part in the ratios and
        fits, and its shadow-edge test drops material edges (:func:`~sunlit.lighting.sun.evidence.gather_evidence`).
    ldr : bool
        ``image`` is an 8-bit photo (clipped at 255, a near-black floor); False for an EXR
        (:func:`~sunlit.lighting.sun.response.channel_mask`).

    Returns
    -------
    (SunEstimate, Plane, receiver)
        The estimate, the surface's plane and its (H, W) bool pixels.

    Raises
    ------
    ParameterError
        As :func:`estimate_sun`.
    """
    d = np.asarray(depth, np.float32)
    surf, receiver = surface_plane(camera, d, plane, normal)
    if image is not None and np.shape(image)[:2] != d.shape:
        image = None
    usable = None if image is None else channel_mask(image, ldr)
    regions = photo_regions(shading, valid_geometry(d, normal), receiver, image, usable)
    point = sun_focus_point(camera, d, regions, receiver)
    ev = gather_evidence(camera, d, normal, shading, surf.normal, envmap=envmap, receiver=receiver, point=point,
                         plane_offset=float(surf.normal @ surf.point), regions=regions, sky=sky, up=up, image=image,
                         usable=usable)
    return estimate_sun(ev, estimators, refine=refine, checks=checks), surf, receiver


__all__ = ["CONFIDENT", "INDOOR_ESTIMATORS", "OUTDOOR_ESTIMATORS", "PENALISED_CONFIDENCE", "REMEDY", "Checked",
           "SunEstimate", "apply_checks", "estimate_photo_sun", "estimate_sun", "limit_to_normal",
           "rivals_and_confidence", "sun_focus_point"]
