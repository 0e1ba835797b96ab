"""The sun through an opening out of view: the sunlit patch a window casts on the floor.

Its sill and head edges run along a wall (the more Manhattan-aligned edge family), its jamb edges along
the sun's azimuth; the side comes from the penumbra gradient, the elevation from the patch's depth across
the wall and a window-height prior (:func:`opening_hypotheses`; where the frame cuts the patch that depth is a
lower bound, the elevation an upper one, :func:`patch_ends`, :func:`cut_elevation_deg`); the four hypotheses are
the rivals.
This estimator and its cues are sunlit's, built on the projective-shading paper's §3.1.2 (the sunlit
region is the opening's projection; Fig. 5's planes of the jamb edges contain the sun); docs/method.md
and docs/benchmarks.md measure the cues alone and together.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sunlit.colour import luminance
from sunlit.geometry.directions import normalize
from sunlit.geometry.plane import Plane, ray_plane_intersection
from sunlit.lighting.sun.checks import wall_planes
from sunlit.lighting.sun.evidence import SunEvidence
from sunlit.lighting.sun.irradiance import sun_irradiance_from_shading
from sunlit.lighting.sun.regions import SunlitRegions
from sunlit.lighting.sun.result import Rival, SunResult
from sunlit.lighting.sun.shadow_edges import parallel_families

#: The window height (head minus sill) the elevation prior assumes, metres: residential windows are
#: mostly 1.0-1.6 m tall (the projective paper's rooms and the benchmark's are in that range).
WINDOW_HEIGHT_M = 1.3


#: The sun's angular diameter, radians (0.53 degrees): a penumbra is this times the distance to the occluder.
SUN_DIAMETER_RAD = np.radians(0.53)


#: The most an estimate from a window's patch cut by the frame is trusted (:func:`from_opening_patch`):
#: below the driver's ``CONFIDENT`` (0.5), so the user is told, with the remedy.
CUT_CONFIDENCE = 0.3
#: A cut patch's elevation: the ``q`` quantiles of its posterior (:func:`cut_elevation_deg`) taken as the
#: estimate (the median) and as its likely range (the quartiles).
CUT_QUANTILES = (0.5, 0.25, 0.75)


#: The cues :func:`from_opening_patch` scores (:func:`opening_hypotheses`; experiments/sun_photo_eval.py's
#: ablation changes it). The ``window`` cue (:func:`window_fit`) is built and tested but not among them: on
#: the wide test set it vetoed the true hypothesis of room 1 (0.7 -> 28.2 degrees; docs/benchmarks.md, "Never
#: confidently wrong indoors").
OPENING_CUES = ("family", "penumbra", "visibility")

#: Where a window stands in its wall, metres above the floor (:func:`window_fit`; architecture, not fitted):
#: its sill at most :data:`SILL_MAX_M` (0.3-1.2 m in most rooms, a bathroom's high sill 1.5 m), its head
#: (lintel) between :data:`HEAD_MIN_M` and :data:`HEAD_MAX_M` (at about a door's height, 2.0-2.2 m; a tall
#: room's ceiling).
SILL_MAX_M = 1.5
HEAD_MIN_M = 1.8
HEAD_MAX_M = 3.5
#: An uncut patch's window heights (head minus sill, metres) :func:`window_fit` weighs its elevations by:
#: residential windows are mostly this tall (:data:`WINDOW_HEIGHT_M` is their middle).
WINDOW_HEIGHT_RANGE_M = (1.0, 1.6)
#: The window cue vetoes, it does not grade (:func:`opening_hypotheses`): a hypothesis whose seen wall gives a
#: plausible window on at least this share of its elevations scores 0, as one whose wall is out of view does;
#: below it the term falls linearly to -3 at share 0. Graded as ``ln share``, a plausible window in a seen wall
#: (share 0.78) lost to the mirrored hypothesis with its wall unseen (development room 14, geometry mode).
WINDOW_SHARE_MIN = 0.25


@dataclass
class PatchFamily:
    """Parallel shadow edges on the receiving plane (one direction, in the plane)."""

    direction: np.ndarray        # (3,) unit, in the plane (sign arbitrary)
    members: np.ndarray          # indices into the edge list
    weight: float                # total length, pixels
    manhattan_deg: float         # angle to the nearest wall base direction or its perpendicular (90 = no wall)


def patch_families(edges: list, plane_normal, walls: list, tol_deg: float = 6.0) -> list:
    """The two longest families of parallel shadow edges lying on the receiving plane, each with its
    angle to the room's Manhattan directions (the seen walls' bases and their perpendiculars).

    Parameters
    ----------
    edges : list of ShadowEdge
        Those whose surface normal ``e_a`` is within 10 degrees of ``plane_normal`` are used.
    plane_normal : (3,) array
    walls : list of (3,) arrays
        Unit wall normals (:func:`wall_normals`); without walls every ``manhattan_deg`` is 90.
    tol_deg : float
        Directions within this angle (either sign) are one family.

    Returns
    -------
    list of PatchFamily
        At most two, heaviest first.
    """
    n = normalize(plane_normal)
    idx = [i for i, e in enumerate(edges) if abs(e.e_a @ n) > np.cos(np.radians(10.0))]
    if not idx:
        return []
    D = np.array([edges[i].e_s for i in idx])
    D = D - (D @ n)[:, None] * n
    D /= np.maximum(np.linalg.norm(D, axis=1, keepdims=True), 1e-12)
    w = np.array([edges[i].length for i in idx])
    bases = [normalize(np.cross(n, wn)) for wn in walls if np.linalg.norm(np.cross(n, wn)) > 0.5]
    fams = []
    for total, f, mem in parallel_families(D, w, 2, tol_deg):
        ang = [np.degrees(np.arcsin(min(1.0, abs(float(f @ b))))) for b in bases]
        man = min([min(a, 90.0 - a) for a in ang], default=90.0)
        fams.append(PatchFamily(f, np.asarray(idx)[mem], total, float(man)))
    return fams


def _plane_points(camera, plane_normal, offset, pix):
    """Where the rays through continuous pixels ``pix`` (N, 2) meet the plane ``n . X = offset``
    (:func:`~sunlit.geometry.plane.ray_plane_intersection`; NaN where a ray misses it)."""
    plane = Plane(point=offset * np.asarray(plane_normal, np.float64), normal=plane_normal)
    return ray_plane_intersection(np.zeros(3), camera.rays(np.atleast_2d(np.asarray(pix, np.float64))), plane)[1]


def penumbra_samples(edges: list, members, shading, camera, plane_normal, offset, n_along: int = 7,
                     half_px: float = 7.0):
    """Penumbra widths across shadow edges on a plane: at ``n_along`` places along each edge the
    shading's luminance is read across it (+-``half_px`` pixels, bilinear, 4 samples per pixel) and
    the distance between its 20% and 80% levels (of the 5th-95th percentile range) is converted to
    metres on the plane. For a uniform disk sun the 20-80% rise is 0.4919 of the full penumbra (the
    disk's segment areas), so the width is 0.49 x the sun's diameter x the distance to the occluder
    (tests/lighting/test_sun_opening.py checks it in closed form).

    Returns
    -------
    (points, widths, footprints)
        (K, 3) plane points of the samples, (K,) widths in metres and (K,) metres per pixel across the
        edge there (the part of a width the image's own blur makes); a sample is dropped when the lit
        side is not 1.3x the shadowed side or a ray misses the plane.
    """
    Y = luminance(shading).astype(np.float32)
    Y = np.where(np.isfinite(Y), Y, 0.0).astype(np.float32)
    s = np.linspace(-half_px, half_px, int(4 * half_px) + 1)
    P, W, F = [], [], []
    for k in members:
        e = edges[k]
        t = (e.p1 - e.p0) / max(np.linalg.norm(e.p1 - e.p0), 1e-9)
        nn = np.array([-t[1], t[0]])
        for a in np.linspace(0.15, 0.85, n_along):
            c = e.p0 + a * (e.p1 - e.p0)
            q = c[None] + s[:, None] * nn[None]
            # LSD endpoints are continuous coordinates; remap samples at pixel centres (c - 0.5)
            prof = cv2.remap(Y, (q[:, 0] - 0.5).astype(np.float32)[None], (q[:, 1] - 0.5).astype(np.float32)[None],
                             cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0]
            lo, hi = np.percentile(prof, 5), np.percentile(prof, 95)
            if not hi >= 1.3 * max(lo, 1e-9):
                continue
            f = (prof - lo) / (hi - lo)
            ss = s
            if f[0] > f[-1]:
                f, ss = f[::-1], -s[::-1]
            f = np.maximum.accumulate(f)
            x20, x80 = np.interp(0.2, f, ss), np.interp(0.8, f, ss)
            X = _plane_points(camera, plane_normal, offset, [c + x20 * nn, c + x80 * nn, c - nn, c + nn])
            P.append(_plane_points(camera, plane_normal, offset, [c])[0])
            W.append(float(np.linalg.norm(X[1] - X[0])))
            F.append(float(np.linalg.norm(X[3] - X[2])) / 2.0)
    P, W, F = np.array(P).reshape(-1, 3), np.array(W), np.array(F)
    keep = np.isfinite(P).all(axis=1) & np.isfinite(W) & np.isfinite(F)      # rays that meet the plane
    return P[keep], W[keep], F[keep]


def penumbra_gradient(points, widths, footprints, direction):
    """How the penumbra widens along ``direction``: the least-squares slope of ``width ~ b0 + b1 (p .
    direction) + b2 footprint`` and its t statistic (``b1 / se(b1)``). Positive: wider towards
    ``+direction``, so the occluders (and the sun) lie towards ``-direction``. (0, 0) with fewer than 8
    samples."""
    if len(widths) < 8:
        return 0.0, 0.0
    A = np.stack([np.ones_like(widths), points @ direction, footprints], axis=1)
    coef, *_ = np.linalg.lstsq(A, widths, rcond=None)
    resid = widths - A @ coef
    dof = max(len(widths) - 3, 1)
    cov = np.linalg.pinv(A.T @ A) * float(resid @ resid) / dof
    se = float(np.sqrt(max(cov[1, 1], 1e-30)))
    return float(coef[1]), float(coef[1] / se)


@dataclass
class PatchEnds:
    """Where a window's sunlit patch ends along the wall's inward normal ``n_in`` (:func:`patch_ends`)."""

    cut: tuple                   # (near end, far end): True where the patch runs out of view there
    edge_fraction: tuple         # (near, far): the share of the end's marches that stopped at a shadow edge
    extension_m: tuple           # (near, far): the sunlit run beyond the patch's pixels, metres along n_in


def patch_ends(camera, plane_normal, offset, lit_points, n_in, along, lit, receiver, band_frac: float = 0.05,
               max_points: int = 600, min_edge_fraction: float = 0.5, gap_frac: float = 0.04) -> PatchEnds:
    """Whether the patch's two ends along ``n_in`` (towards the window's wall and away from it) are seen.

    From lit points of the patch (a subsample of ``max_points``) a march goes on in the image, a pixel at
    a time, along the line on the plane through the point in the jamb edges' direction ``along`` (along
    the patch's sides, so a stripe between mullions' shadows is not left sideways), towards each end,
    until the pixel is not a sunlit receiver pixel. It stops at a shadow edge when that pixel is on the
    receiver (shadowed or in the penumbra: the head's or the sill's shadow; a shadow narrower than
    ``gap_frac`` of the image's width with sunlight beyond it is a bar's between two panes and is
    crossed), else where the photo stops showing the plane: the frame, or a surface off the plane (a wall
    the patch climbs, an object in front). At each end the marches that get farthest (within ``band_frac`` of the
    patch's extent of the farthest, the 99th percentile) decide: the end is cut when fewer than
    ``min_edge_fraction`` of them stop at an edge, and its ``extension`` is how far past the patch's
    pixels (1st / 99th percentile along ``n_in``, as :func:`opening_hypotheses`' ``L``; they end at the
    hull of the edges, :func:`patch_pixels`) the sunlit run goes, in metres along ``n_in``.

    Parameters
    ----------
    camera : Camera
    plane_normal : (3,) array; offset : float
        The receiving plane ``n . X = offset``.
    lit_points : (K, 3) array
        The patch's lit points on the plane.
    n_in : (3,) array
        The window wall's inward normal (in the plane).
    along : (3,) array
        The jamb edges' direction on the plane (either sign).
    lit, receiver : (H, W) bool
        The sunlit pixels and the receiving surface's.

    Returns
    -------
    PatchEnds
    """
    n_in = normalize(n_in)
    a = normalize(np.asarray(along, np.float64))
    a = a if a @ n_in > 0 else -a                      # marching along +a increases X . n_in
    H, W = lit.shape
    ok = lit & receiver
    pts = np.asarray(lit_points, np.float64)
    s = pts @ n_in
    lo, hi = np.percentile(s, [1, 99])
    span = max(hi - lo, 1e-6)
    pts = pts[:: max(1, len(pts) // max_points)]
    steps = np.arange(1, H + W + 1, dtype=np.float64)
    gap = max(2, int(round(gap_frac * W)))
    cut, frac, ext = [], [], []
    for sign, end in ((-1.0, lo), (1.0, hi)):
        p0 = camera.project(pts)
        d = camera.project(pts + sign * 0.01 * span * a) - p0
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        good = np.isfinite(p0).all(axis=1) & np.isfinite(d).all(axis=1)
        p0, d = p0[good], d[good]
        if len(p0) == 0:
            cut.append(True), frac.append(0.0), ext.append(0.0)
            continue
        Q = p0[:, None, :] + steps[None, :, None] * d[:, None, :]
        c, r = np.floor(Q[..., 0]).astype(int), np.floor(Q[..., 1]).astype(int)
        inside = (c >= 0) & (c < W) & (r >= 0) & (r < H)
        cc, rr = np.clip(c, 0, W - 1), np.clip(r, 0, H - 1)
        on = inside & ok[rr, cc]
        shade = inside & receiver[rr, cc] & ~on
        cs = np.concatenate([np.zeros((len(p0), 1), int), np.cumsum(on, axis=1)], axis=1)
        ahead = cs[:, np.minimum(np.arange(len(steps)) + 1 + gap, len(steps))] - cs[:, 1:] > 0
        first = np.argmax(~(on | (shade & ahead)), axis=1)          # a bar's narrow shadow is crossed
        k = np.arange(len(p0))
        at_edge = inside[k, first] & receiver[rr[k, first], cc[k, first]]
        idx = np.arange(len(steps))[None]
        last = np.where(on & (idx < first[:, None]), idx, -1).max(axis=1)      # the last sunlit pixel
        X = _plane_points(camera, plane_normal, offset, Q[k, np.maximum(last, 0)])
        reach = sign * np.where(last >= 0, X @ n_in, pts[good] @ n_in)   # how far along the end's way
        fin = np.isfinite(reach)
        if not fin.any():
            cut.append(True), frac.append(0.0), ext.append(0.0)
            continue
        far = np.percentile(reach[fin], 99)
        top = fin & (reach >= far - band_frac * span)
        f = float(at_edge[top].mean())
        cut.append(f < min_edge_fraction), frac.append(f), ext.append(float(max(far - sign * end, 0.0)))
    return PatchEnds(tuple(cut), tuple(frac), tuple(ext))


def window_fit(d_near: float, d_far: float, cut: tuple, bound_deg: float | None = None,
               along_factor: float = 1.0, patch_length: float | None = None) -> float:
    """How plausible a window in a seen wall is for a sun hypothesis: the share of the hypothesis's
    elevations at which the window stands where windows stand (:data:`SILL_MAX_M`, :data:`HEAD_MIN_M`,
    :data:`HEAD_MAX_M`).

    A sun ray from a point of the patch at horizontal distance ``D`` from the window's wall, along the
    sun's azimuth, meets the wall ``D tan(e)`` above the floor at elevation ``e``. The patch's near end
    (``d_near``, towards the wall) is the sill's shadow and its far end (``d_far``) the head's: a seen end
    gives the sill's (head's) height; an end the frame cuts (``cut``, near then far, as
    :class:`PatchEnds`) only a bound (the sill lower, the head higher than what is seen). The elevations
    weighed: a cut patch's posterior under its bound ``bound_deg`` (``p(e) ~ tan(e)``,
    :func:`cut_elevation_deg`); an uncut one's from its length ``patch_length`` along the wall's normal with
    the window heights of :data:`WINDOW_HEIGHT_RANGE_M` (``tan(e) = h c / L``, ``c`` = ``along_factor``, as
    :func:`opening_hypotheses`).

    Returns
    -------
    float
        In [0, 1]: 1 when every weighed elevation gives a plausible window, 0 when none does.
    """
    if bound_deg is not None:
        e = np.radians((np.arange(120) + 0.5) / 120 * float(np.clip(bound_deg, 0.5, 89.0)))   # midpoints
        w = np.tan(e)
    else:
        h = np.linspace(*WINDOW_HEIGHT_RANGE_M, 25)
        e = np.arctan2(h * along_factor, max(float(patch_length), 1e-6))
        w = np.ones_like(e)
    t = np.tan(e)
    sill, head = d_near * t, d_far * t
    ok = np.ones(len(e), bool)
    if not cut[0]:
        ok &= (sill >= -0.05) & (sill <= SILL_MAX_M)
    if cut[1]:
        ok &= head <= HEAD_MAX_M
    else:
        ok &= (head >= HEAD_MIN_M) & (head <= HEAD_MAX_M)
    return float((w * ok).sum() / w.sum())


def _window_distances(walls, n_in, h, lit_points):
    """The patch's near and far horizontal distances (1st and 99th percentiles) along the azimuth ``h`` to
    the seen wall the window would be in: of ``walls`` ((normal, offset) pairs, ``w . X = offset``, the
    normal into the room) the one within 12 degrees of ``n_in`` that the sun rays meet first ahead, with
    the patch in front of it. None when no such wall is seen."""
    best = None
    for w, off in walls:
        w = normalize(w)
        hw = float(h @ w)
        if w @ n_in < np.cos(np.radians(12.0)) or hw > -0.05:
            continue
        D = (off - lit_points @ w) / hw
        lo, hi = np.percentile(D, [1, 99])
        if lo < -0.05:
            continue
        if best is None or lo < best[0]:
            best = (float(max(lo, 0.0)), float(hi))
    return best


def cut_elevation_deg(bound_deg: float, q: float = 0.5) -> float:
    """The ``q`` quantile of a cut patch's elevation, degrees, given its upper bound ``bound_deg`` (the
    elevation from the length seen, :func:`opening_hypotheses`): ``arccos(cos(bound) ** q)``.

    With the elevation a priori uniform (nothing before the photo favours one) and the cut anywhere along
    the patch (``p(l | L) = 1 / L`` for the length seen ``l`` of a patch ``L`` long, and ``L = H tan(zenith)
    c`` ~ ``1 / tan(elevation)``), the posterior is ``p(e) ~ tan(e)`` on ``0 < e < bound``; its CDF is
    ``ln cos(e) / ln cos(bound)``. The median of a 41-degree bound is 29.7 degrees, its quartiles 21.2 and
    35.9 (tests/lighting/sun/test_sun_opening.py)."""
    b = np.radians(float(np.clip(bound_deg, 0.0, 90.0)))
    return float(np.degrees(np.arccos(np.cos(b) ** q)))


@dataclass
class OpeningHypothesis:
    """A sun through an out-of-view opening whose sill and head cast the ``sill`` family's edges and
    whose jambs (vertical) cast the ``jamb`` family's."""

    direction: np.ndarray
    jamb: int                    # index of the jamb family (0 or 1)
    sign: int                    # +1: the sun's azimuth along +families[jamb].direction
    zenith_deg: float
    patch_depth_m: float         # the patch's extent perpendicular to the window wall
    family_term: float
    penumbra_term: float
    visibility_term: float
    wall_inward: np.ndarray | None = None     # (3,) the window wall's inward normal n_in
    patch_points: np.ndarray | None = None    # (K, 3) lit points of the patch (a subsample)
    ends: PatchEnds | None = None             # where the patch ends along n_in (:func:`patch_ends`)
    zenith_bound_deg: float | None = None     # a cut patch: the zenith from what is seen (a lower bound)
    zenith_range_deg: tuple | None = None     # a cut patch: the zenith from the length's quartiles
    window_term: float = 0.0                  # the window's place in a seen wall (:func:`window_fit`)
    window_share: float | None = None         # its share of plausible elevations (None: the wall not seen)

    @property
    def cut(self) -> bool:
        """The frame (or a surface off the plane) cuts the patch along ``n_in``: its extent is a lower bound."""
        return self.ends is not None and any(self.ends.cut)

    @property
    def score(self) -> float:
        """The sum of the four terms (log-odds-like; see :func:`opening_hypotheses`)."""
        return self.family_term + self.penumbra_term + self.visibility_term + self.window_term


def opening_hypotheses(edges: list, families: list, camera, shading, plane_normal, offset, lit_points,
                       scorer=None, window_height: float | None = None, use=OPENING_CUES, lit=None,
                       receiver=None, walls=()):
    """The sun from a sunlit patch cast on the receiving plane through an opening out of view: four
    hypotheses (which family is the sill's, which way the sun is), each scored.

    A window in a wall casts a parallelogram: its sill and head cast edges parallel to the wall's base
    (so to one of the room's Manhattan directions), its vertical jambs cast edges along the sun's
    azimuth. For a hypothesis (sill family ``s``, jamb family ``a``, sign) the azimuth is ``h = +-a``,
    the wall's inward normal ``n_in`` is perpendicular to ``s`` and faces away from the sun, and the lit
    patch's extent along ``n_in``, ``L`` (1st to 99th percentile of ``lit_points``), is the window's
    height times ``tan(zenith) (-h . n_in)``; the window-height prior ``window_height`` gives the zenith.

    A patch the frame cuts (``lit`` and ``receiver`` given; :func:`patch_ends`: an end along ``n_in``
    runs out of the image, or onto a surface off the plane, instead of ending at the head's or the sill's
    shadow): what is seen, ``l`` (``L`` and the sunlit run beyond the patch's pixels), is a lower bound of
    the length, so the zenith from it is a lower bound and the elevation an upper bound
    (``zenith_bound_deg``). The projective-shading paper takes the elevation from a separate estimate (the
    envmap's brightest direction) and lets the jamb edges fix only the plane ``Pi`` the sun lies in (§3.1.2,
    Fig. 5), and names shadows out of view as its limit (§5); with no separate elevation in view here, the
    elevation is the median of its posterior under the bound (:func:`cut_elevation_deg`: the elevation a
    priori uniform, the cut anywhere along the patch; ``zenith_range_deg`` from the quartiles), and the
    azimuth (the plane ``Pi``) is
    unchanged. Extrapolating the seen shape cannot replace this: the jamb edges' shadows are parallel on
    the plane (the sun is a direction), so the part in view says nothing of where the patch ends.

    Scores (summed; which ``use`` includes):

    - ``family``: the sill family is the more Manhattan-aligned one: ``clip((m_jamb - m_sill) / 2 deg,
      -3, 3) / 2`` (no walls in view: 0);
    - ``penumbra``: a penumbra is the distance to its occluder times the sun's 0.53 degrees, and that
      distance grows with the distance from the window's wall, so penumbrae widen along ``n_in``:
      ``clip(t / 2, -3, 3)`` with ``t`` the t statistic of :func:`penumbra_gradient` along ``n_in`` over
      both families' edges (the image's own blur regressed out);
    - ``visibility``: ``-10 x`` the fraction of sunlit samples whose ray towards the sun a surface in
      view blocks (:func:`visibility_scorer`; a seen wall cannot hold the opening);
    - ``window``: where the window's wall is seen (``walls``, the plane facing ``n_in``), the window
      must stand where windows do: ``-3 clip((m - share) / m, 0, 1)`` (``m`` =
      :data:`WINDOW_SHARE_MIN`: a veto of the implausible, 0 for a plausible window as for a wall out of
      view) with ``share`` the plausible share of the hypothesis's elevations (:func:`window_fit`: the
      sill at most 1.5 m, the head 1.8-3.5 m above the floor). The two signs of one jamb family cast the
      same patch, with the window in opposite walls; the wrong wall, seen near the patch, asks for a
      window whose head is below a door's.

    Parameters
    ----------
    edges : list of ShadowEdge
    families : list of PatchFamily
        :func:`patch_families`.
    camera : Camera
    shading : (H, W, 3) array
        Where the penumbrae are measured.
    plane_normal : (3,) array; offset : float
        The receiving plane ``n . X = offset``.
    lit_points : (K, 3) array
        Sunlit points on the plane.
    scorer : callable, optional
        :func:`visibility_scorer`.
    window_height : float
        Metres (:data:`WINDOW_HEIGHT_M`).
    use : tuple of str
        The cues scored (an ablation leaves some out).
    lit, receiver : (H, W) bool, optional
        The sunlit pixels and the receiving plane's; with both, a patch the frame cuts is found and read
        as above (without them every ``L`` is taken as the patch's whole length, as before).
    walls : sequence of ((3,) normal, offset)
        The walls in view as planes ``normal . X = offset``, normals into the room
        (:func:`~sunlit.lighting.sun.checks.wall_planes`); empty: the ``window`` cue scores 0.

    Returns
    -------
    list of OpeningHypothesis
        Best first; empty when there are not two families at least 20 degrees apart, fewer than 20 lit
        points, or no hypothesis has a patch extent of at least 2% of the plane's distance.

    References
    ----------
    Projective-shading paper, §3.1.2 (the sunlit region is the opening's projection; Fig. 5's planes of
    the jamb edges contain the sun). The family, penumbra and visibility cues and the window-height prior
    are this implementation's, measured alone and together in docs/benchmarks.md.
    """
    n = normalize(plane_normal)
    window_height = WINDOW_HEIGHT_M if window_height is None else window_height
    lit_points = np.asarray(lit_points, np.float64).reshape(-1, 3)
    if (len(families) < 2 or len(lit_points) < 20
            or abs(families[0].direction @ families[1].direction) > np.cos(np.radians(20.0))):
        return []
    P = W = F = None
    if "penumbra" in use:
        P, W, F = penumbra_samples(edges, np.concatenate([f.members for f in families]), shading, camera, n,
                                   offset)
    out = []
    for j in (0, 1):
        a, sill = families[j], families[1 - j]
        fam = 0.0
        if "family" in use and min(a.manhattan_deg, sill.manhattan_deg) < 90.0:
            fam = float(np.clip((a.manhattan_deg - sill.manhattan_deg) / 2.0, -3, 3)) / 2.0
        for sign in (1, -1):
            h = sign * a.direction
            n_in = normalize(np.cross(n, sill.direction))
            n_in = n_in if n_in @ h < 0 else -n_in
            c = float(-h @ n_in)
            lo, hi = np.percentile(lit_points @ n_in, [1, 99])
            L = float(hi - lo)
            if 0.02 * abs(offset) > L or c < 0.05:
                continue
            z = np.arctan2(L, window_height * c)
            ends = z_bound = z_range = None
            if lit is not None and receiver is not None:
                ends = patch_ends(camera, n, offset, lit_points, n_in, a.direction, lit, receiver)
                if any(ends.cut):
                    seen = L + sum(x for x, k in zip(ends.extension_m, ends.cut) if k)
                    z_bound = float(np.degrees(np.arctan2(seen, window_height * c)))
                    q50, q25, q75 = (cut_elevation_deg(90.0 - z_bound, q) for q in CUT_QUANTILES)
                    z_range = (90.0 - q75, 90.0 - q25)
                    z = np.radians(90.0 - q50)
            v = np.cos(z) * n + np.sin(z) * h
            pt = 0.0
            if P is not None:
                pt = float(np.clip(penumbra_gradient(P, W, F, n_in)[1] / 2.0, -3, 3))
            vt = 0.0
            if scorer is not None and "visibility" in use:
                vt = -10.0 * float(scorer(v[None])[1][0])
            wt, share = 0.0, None
            dist = _window_distances(walls, n_in, h, lit_points) if "window" in use else None
            if dist is not None:
                share = window_fit(dist[0], dist[1], ends.cut if ends is not None else (False, False),
                                   None if z_bound is None else 90.0 - z_bound, c, L)
                wt = -3.0 * float(np.clip((WINDOW_SHARE_MIN - share) / WINDOW_SHARE_MIN, 0.0, 1.0))
            out.append(OpeningHypothesis(v, j, sign, float(np.degrees(z)), L, fam, pt, vt, n_in,
                                         lit_points[:: max(1, len(lit_points) // 2000)], ends, z_bound, z_range,
                                         wt, share))
    return sorted(out, key=lambda hy: -hy.score)


def patch_pixels(regions: SunlitRegions, receiver, edges: list, grow_frac: float = 0.01):
    """The sunlit patch the edges bound: the receiver's sunlit pixels inside the convex hull of the
    edges' endpoints, grown by ``grow_frac`` of the width (the hull's own edges are the patch's).

    Returns
    -------
    (H, W) bool
    """
    lit = regions.lit & (receiver if receiver is not None else True)
    if len(edges) < 2:
        return lit
    pts = np.array([p for e in edges for p in (e.p0, e.p1)], np.float32) - 0.5
    hull = cv2.convexHull(pts)
    mask = np.zeros(lit.shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(hull[:, 0]).astype(np.int32), 1)
    r = max(1, int(grow_frac * lit.shape[1]))
    mask = cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
    return lit & (mask > 0)


def from_opening_patch(ev: SunEvidence) -> SunResult:
    """A sunlit patch on the receiving plane cast through an opening out of view
    (:func:`opening_hypotheses`): the jamb edges give the azimuth's line, the Manhattan-aligned sill and
    head edges the wall, the penumbrae and the geometry in view the sign, the patch's extent with the
    window-height prior the elevation.

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions``, ``offset`` and two families of edges on the plane; uses ``walls`` and ``scorer``.

    Returns
    -------
    SunResult
        ``source`` ``"opening out of view (sill/head and jamb edges)"``; the other three hypotheses as its
        rivals, confidence ``tanh((s_best - s_second) / 2)``; the jamb family's edges refine it
        (``refine_edges``), and its hypothesis is kept (``opening``: the envmap's window). When the frame
        cuts the best hypothesis's patch (``OpeningHypothesis.cut``) the confidence is at most
        :data:`CUT_CONFIDENCE`, a note gives the elevation's bound and range, and ``warning`` the remedy
        (``--sun-dir``; ``--sun-lines`` where an occluder and its shadow are in view).
    """
    if ev.regions is None or ev.offset is None:
        return SunResult.nothing()
    fams = patch_families(ev.edges, ev.plane_normal, ev.walls)
    if len(fams) < 2:
        return SunResult.nothing()
    rows, cols = np.nonzero(patch_pixels(ev.regions, ev.receiver, [ev.edges[k] for f in fams for k in f.members]))
    if rows.size > 20000:
        keep = np.linspace(0, rows.size - 1, 20000).astype(int)
        rows, cols = rows[keep], cols[keep]
    lit_points = _plane_points(ev.camera, ev.plane_normal, ev.offset, np.stack([cols + 0.5, rows + 0.5], axis=1))
    hyps = opening_hypotheses(ev.edges, fams, ev.camera, ev.shading, ev.plane_normal, ev.offset, lit_points,
                              ev.scorer, window_height=WINDOW_HEIGHT_M, use=OPENING_CUES, lit=ev.regions.lit,
                              receiver=ev.receiver if ev.receiver is not None else np.ones_like(ev.regions.lit),
                              walls=[(w, off) for w, off, _ in wall_planes(ev)] if "window" in OPENING_CUES else ())
    if not hyps:
        return SunResult.nothing()
    best = hyps[0]
    rivals = tuple(Rival(hy.direction, hy.score, f"opening, jamb family {hy.jamb}, sign {hy.sign:+d}")
                   for hy in hyps[1:])
    note = (f"opening out of view: zenith {best.zenith_deg:.0f} deg from the patch's {best.patch_depth_m:.2f} m "
            f"and a {WINDOW_HEIGHT_M:g} m window (prior); cues family {best.family_term:+.1f}, penumbra "
            f"{best.penumbra_term:+.1f}, visibility {best.visibility_term:+.1f}, window {best.window_term:+.1f}")
    confidence = float(np.tanh(0.5 * (best.score - hyps[1].score))) if len(hyps) > 1 else 0.5
    notes, warning = (note,), None
    if best.cut:
        e_hi, e_lo = 90.0 - best.zenith_range_deg[0], 90.0 - best.zenith_range_deg[1]
        which = " and ".join(w for w, k in zip(("near the window's wall", "far from it"), best.ends.cut) if k)
        cut = (f"the window's sunlit patch runs out of view ({which}): its elevation is at most "
               f"{90.0 - best.zenith_bound_deg:.0f} deg, taken as {90.0 - best.zenith_deg:.0f} deg (the median "
               f"under that bound; {e_lo:.0f}-{e_hi:.0f} deg as likely)")
        confidence = min(confidence, CUT_CONFIDENCE)
        notes = (note, cut)
        warning = (f"the sun's elevation is uncertain: {cut}; give --sun-dir X,Y,Z, or one sun line --sun-lines "
                   "XO,YO,XS,YS where an occluder and its shadow are both in view")
    return SunResult(best.direction, "opening out of view (sill/head and jamb edges)", score=best.score,
                     rivals=rivals, confidence=confidence, notes=notes,
                     refine_edges=tuple(int(k) for k in fams[best.jamb].members), opening=best, warning=warning)


def opening_from_sunlit_patch(scene, regions, receiver, v, max_points: int = 2000):
    """The window out of view for :func:`sunlit.lighting.envmap.from_photo.envmap_from_photo` when the
    sun's direction ``v`` was found otherwise (given, or by another estimator; the opening estimator
    keeps its own, ``OpeningHypothesis.patch_points``): ``(v, None, points, E)``, the sunlit receiver
    pixels (a subsample of ``max_points``) at their depth, to be traced back along ``v`` to the wall
    they meet (``wall_inward`` None), and the sun's irradiance from the shading across the patch's
    boundary (:func:`sun_irradiance_from_shading`). ``scene`` needs ``camera``, ``depth``, ``normal``
    and ``shading``. None without a sunlit patch or shading."""
    if regions is None or receiver is None or scene.shading is None or scene.normal is None:
        return None
    E = sun_irradiance_from_shading(scene.shading, scene.normal, regions, receiver, v)
    lit = regions.lit & receiver
    if E is None or lit.sum() < 20:
        return None
    rows, cols = np.nonzero(lit)
    step = max(1, len(rows) // max_points)
    rows, cols = rows[::step], cols[::step]
    X = scene.camera.unproject(np.stack([cols + 0.5, rows + 0.5], 1), scene.depth[rows, cols])
    return (np.asarray(v, np.float64), None, X, E)


__all__ = ["CUT_CONFIDENCE", "CUT_QUANTILES", "OPENING_CUES", "OpeningHypothesis", "PatchEnds", "PatchFamily",
           "HEAD_MAX_M", "HEAD_MIN_M", "SILL_MAX_M", "SUN_DIAMETER_RAD", "WINDOW_HEIGHT_M",
           "WINDOW_HEIGHT_RANGE_M", "WINDOW_SHARE_MIN", "cut_elevation_deg", "from_opening_patch",
           "opening_from_sunlit_patch", "opening_hypotheses", "patch_ends", "patch_families", "patch_pixels",
           "penumbra_gradient", "penumbra_samples", "window_fit"]
