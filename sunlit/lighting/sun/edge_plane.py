"""The sun from the shadow edges' plane alone (projective-shading paper Fig. 5: the sun lies in the
plane ``Pi`` of a normal-aligned occluder's shadow edges), with an elevation prior when nothing in view
determines it (the floor alone).
"""
from __future__ import annotations

import numpy as np

from sunlit.geometry.directions import normalize
from sunlit.lighting.sun.evidence import SunEvidence
from sunlit.lighting.sun.result import Rival, SunResult
from sunlit.lighting.sun.search import mirrored_azimuth

#: The most the edges' plane with the elevation prior is trusted (:func:`from_edge_plane_prior`): below the
#: driver's ``CONFIDENT`` (0.5), so the user is told, with the remedy. Its elevation is a prior, and which
#: plane holds the sun rests on one edge family being a normal-aligned occluder's (a sill's or a lintel's
#: edge spans a plane the sun is not in): nothing in view measured either.
PRIOR_CONFIDENCE = 0.3


def sun_from_edge_plane(edges: list, plane_normal, scorer=None, zenith_deg: float = 45.0):
    """Fallback when neither an envmap nor the geometry gives v': the plane Pi
    with the most shadow-edge length (normal-aligned occluders) fixes the sun's
    azimuth up to sign; sign and zenith (20-75 degrees) are those the visible
    geometry explains best (visibility score minus the fraction of sunlit
    pixels whose rays it blocks), ties going to the prior ``zenith_deg``.
    Returns None without edges.

    Parameters
    ----------
    edges : list of ShadowEdge
    plane_normal : (3,) array
        The receiving plane's normal; zenith angles are measured from it.
    scorer : callable, optional
        From :func:`visibility_scorer`. Without it the answer is the ``+`` sign at ``zenith_deg``.
    zenith_deg : float
        The prior zenith angle, in degrees.

    Returns
    -------
    (3,) float64 or None
        Unit direction towards the sun, camera space; None also when the chosen edge plane is parallel to
        the receiving plane (``m x N_o`` ~ 0).

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (v lies in the plane Pi = span(e_a, e_s)).
    """
    if not edges:
        return None
    n = normalize(plane_normal)
    M = np.array([e.m for e in edges])
    w = np.array([e.weight for e in edges])
    # the edge whose plane the most edge weight shares (its own plane, not the
    # family mean of edge_families: the recorded benchmark used this)
    support = [(w[np.abs(M @ M[h]) > np.cos(np.radians(4.0))].sum(), h) for h in range(len(edges))]
    t = np.cross(M[max(support)[1]], n)
    if np.linalg.norm(t) < 1e-6:
        return None
    t = normalize(t)
    a = np.radians(zenith_deg)
    if scorer is None:
        return np.cos(a) * n + np.sin(a) * t
    # both signs and zeniths 20-75 degrees: the visible geometry may rule some out
    # (rays from sunlit pixels that would hit a wall in view); ties go to the prior
    zen = np.radians(np.arange(20.0, 76.0, 5.0))
    cands = np.concatenate([np.cos(zen)[:, None] * n + sg * np.sin(zen)[:, None] * t for sg in (1, -1)])
    score, blocked = scorer(cands)
    key = score - blocked - 1e-3 * np.abs(np.degrees(np.concatenate([zen, zen])) - zenith_deg)
    return cands[int(np.argmax(key))]


def from_edge_plane_prior(ev: SunEvidence) -> SunResult:
    """The shadow edges' plane with a 45-degree elevation prior (the floor alone: the elevation is not
    observable).

    Parameters
    ----------
    ev : SunEvidence
        Needs ``regions``; uses ``edges`` and ``scorer`` (:func:`sun_from_edge_plane`).

    Returns
    -------
    SunResult
        ``source`` ``"shadow-edge plane with a 45-degree elevation prior"``, with a note that the elevation
        is a prior; its rival the mirrored azimuth, confidence the visibility margin over it
        (``clip((s - s_m) / 0.2, 0, 1)``, as the driver's) at most :data:`PRIOR_CONFIDENCE`.

    References
    ----------
    Projective-shading paper, §3.1.2 and Fig. 5 (v lies in the edge plane Pi).
    """
    if ev.regions is None:
        return SunResult.nothing()
    v = sun_from_edge_plane(ev.edges, ev.plane_normal, ev.scorer)
    if v is None:
        return SunResult.nothing()
    m = mirrored_azimuth(v, ev.plane_normal)
    margin = 0.0
    if ev.scorer is not None:
        s_v, s_m = ev.scorer(np.stack([v, m]))[0]
        c = (float(s_v) - float(s_m)) / 0.2
        margin = float(np.clip(c, 0.0, 1.0)) if np.isfinite(c) else 0.0
    return SunResult(v, "shadow-edge plane with a 45-degree elevation prior",
                     rivals=(Rival(m, float("nan") if ev.scorer is None else float(s_m), "mirrored azimuth"),),
                     confidence=min(margin, PRIOR_CONFIDENCE),
                     notes=("the sun's elevation is a prior: neither an envmap nor the geometry in view "
                            f"determines it (at most {PRIOR_CONFIDENCE:g} confident)",))


__all__ = ["PRIOR_CONFIDENCE", "from_edge_plane_prior", "sun_from_edge_plane"]
