"""The colour and exposure of the multi-view layers (multi-view paper §4 and the appendix; issue 29 item 4).

``I = R (S_sun + S_sky + S_ind)`` splits the photo's colour between the reflectance and the light; what
fixes the split is the light's calibration. Three steps of `sunlit intrinsics`:

- :func:`view_exposures` / :func:`normalise_exposures`: **the exposure difference between views**. The
  paper captures its views in one session at fixed settings; a camera left on automatic exposure (or
  white balance) gives views whose colours differ by a factor per channel, and §5's point radiance (the
  mean over the views) and §7's constraints then disagree between views. The same 3D point's colour in
  two views is the same (Lambertian), so each view's gain per channel is found from the points seen in
  several views: ``log I_pj = log c_p + log g_j`` by alternating means over a point's views and medians
  over a view's points (robust to occlusions the proxy misses and to highlights), the reference view's
  gain 1, observations clipped (any channel at least :data:`CLIPPED`) or dark (below :data:`DARK`) left
  out. A view whose gain differs from 1 by more than :data:`EXPOSURE_TOLERANCE` in a channel is divided
  by it (its photo is then at the reference view's exposure: the layers multiply back to that); beyond
  :data:`EXPOSURE_WARNING` a :class:`~sunlit.errors.SunlitWarning` names it.
- :func:`gray_card`: **the appendix's calibration** with a gray card of known reflectance ``rho``
  photographed in shadow and in the sun, on reconstructed geometry. At the card's proxy points (the
  boxes' pixels cast onto the proxy) §5 gives the environment's share ``S^env = S_sky^env +
  S_ind^env`` and the proxy's ``S_ind^proxy``; Eq. 21, ``I_shadow = rho (K S^env + S_ind^proxy)``,
  gives the environment's colour transfer ``K`` (RGB: the probe's, or here the fitted sky's, scale
  and colour), and Eq. 22, ``I_sun = rho (E cos / pi + K S^env + S_ind^proxy)`` (SPEC shading units),
  the sun's irradiance ``E``. The environment is then multiplied by ``K``.
- :func:`daylight_white_balance`: **without a card**, the default. The ground's sun / shadow ratio
  (:func:`sunlit.lighting.multiview.illumination.sun_irradiance_from_points`) gives the sun's strength
  and colour relative to the sky's, but the sky fitted to an LDR photo's sky pixels (tone curve,
  clipping, the camera's processing) has an unknown colour, and every reflectance takes its error:
  on the real set the whole reflectance was orange. A camera's daylight white balance is set so that
  a gray card in the sun photographs gray: the light on sunlit ground is the photo's white. So the
  layers are scaled per channel (``S / g``, the reflectance ``R g``) so that the median chromaticity
  of the total light on the sunlit ground points (the points §6 puts in the sun, normal within 25
  degrees of up, facing the sun) is neutral; ``g`` has mean 1 (the brightness is kept). This is
  Eq. 22 with a virtual card whose photo is neutral; Eq. 21's card (the sky's own colour) has no
  stand-in, so the sky's colour relative to the sun's stays the fitted one. docs/benchmarks.md
  measures it against the truth ("The reflectance's colour").
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from sunlit.errors import ParameterError, SunlitWarning
from sunlit.lighting.multiview.illumination import bilinear, illumination_at_points

#: An LDR observation with a channel at or above this is clipped (left out of the exposure fit).
CLIPPED = 0.98
#: An observation with a channel below this (linear) is too dark to compare.
DARK = 0.005
#: A view whose exposure gain differs from the reference view's by more than this (any channel) is
#: normalised; on the benchmark's equally exposed views the fit's gains are within 0.01 of 1.
EXPOSURE_TOLERANCE = 0.03
#: ... and beyond this a warning names it.
EXPOSURE_WARNING = 0.10
#: A view sharing fewer points than this with the others keeps gain 1 (not measured).
MIN_SHARED = 50


@dataclass
class Exposures:
    """Each view's gain per channel relative to the reference view."""

    names: list
    gains: np.ndarray          # (V, 3)
    shared: np.ndarray         # (V,) observations of points seen in other views too, used
    reference: str
    normalised: list           # the views divided by their gain

    @property
    def record(self) -> dict:
        return {"method": "the points seen in several views: each view's gain per channel (log least squares by "
                          "alternating means over a point's views and medians over a view's points)",
                "reference_view": self.reference, "tolerance": EXPOSURE_TOLERANCE, "warn_above": EXPOSURE_WARNING,
                "gains": {n: [round(float(x), 4) for x in g] for n, g in zip(self.names, self.gains)},
                "shared_points": {n: int(k) for n, k in zip(self.names, self.shared)},
                "normalised": list(self.normalised)}


def view_observations(points, visibility, views):
    """Every (point, view) pair of ``visibility`` whose projection falls in the view: (point index (M,),
    view index (M,), linear RGB (M, 3), bilinear at the projection)."""
    P = np.asarray(points, np.float64)
    pi, vj, rgb = [], [], []
    for j, v in enumerate(views):
        sel = np.nonzero(visibility[:, j])[0]
        if sel.size == 0:
            continue
        Xc = P[sel] @ v.world_to_camera[:3, :3].T + v.world_to_camera[:3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            q = v.camera.project(Xc)
        ok = (Xc[:, 2] > 0) & np.all(np.isfinite(q), axis=1) & (q[:, 0] >= 0) & (q[:, 0] < v.camera.width) \
            & (q[:, 1] >= 0) & (q[:, 1] < v.camera.height)
        pi.append(sel[ok])
        vj.append(np.full(int(ok.sum()), j))
        rgb.append(bilinear(v.image, q[ok]))
    if not pi:
        return np.zeros(0, int), np.zeros(0, int), np.zeros((0, 3))
    return np.concatenate(pi), np.concatenate(vj), np.concatenate(rgb)


def view_exposures(points, visibility, views, reference: int = 0, iterations: int = 25) -> Exposures:
    """The views' gains per channel from the points seen in several of them (module docstring);
    ``reference`` the view whose gain is 1. Nothing is changed."""
    V = len(views)
    p, j, rgb = view_observations(points, visibility, views)
    ok = np.all(rgb < CLIPPED, axis=1) & np.all(rgb > DARK, axis=1)
    p, j, rgb = p[ok], j[ok], rgb[ok]
    n_views = np.bincount(p, minlength=len(points)) if len(p) else np.zeros(len(points), int)
    multi = n_views[p] >= 2
    p, j, L = p[multi], j[multi], np.log(rgb[multi])
    shared = np.bincount(j, minlength=V)
    b = np.zeros((V, 3))
    measured = shared >= MIN_SHARED
    if len(p) and measured[reference]:
        cnt = np.bincount(p, minlength=len(points)).astype(np.float64)
        for _ in range(iterations):
            a = np.stack([np.bincount(p, L[:, c] - b[j, c], len(points)) for c in range(3)], 1) \
                / np.maximum(cnt, 1)[:, None]
            r = L - a[p]
            for k in np.nonzero(measured)[0]:
                b[k] = np.median(r[j == k], axis=0)
            b -= b[reference]
    b[~measured] = 0.0
    gains = np.exp(b)
    return Exposures([v.name for v in views], gains, shared, views[reference].name, [])


def normalise_exposures(rec, reference) -> Exposures:
    """:func:`view_exposures` of a reconstruction (its points, visibility and views; ``reference`` the
    reference :class:`~sunlit.estimation.reconstruction.View`), and each view whose gain differs from
    1 by more than :data:`EXPOSURE_TOLERANCE` divided by it in place (a warning beyond
    :data:`EXPOSURE_WARNING`)."""
    ex = view_exposures(rec.points, rec.visibility, rec.views, rec.views.index(reference))
    for v, g in zip(rec.views, ex.gains):
        off = float(np.max(np.abs(g - 1.0)))
        if off <= EXPOSURE_TOLERANCE:
            continue
        v.image = (v.image / g).astype(v.image.dtype)
        ex.normalised.append(v.name)
        if off > EXPOSURE_WARNING:
            warnings.warn(f"{v.name}: exposed {float(np.mean(g)):.2f}x {ex.reference} (R,G,B "
                          f"{', '.join(f'{x:.2f}' for x in g)}, from {int(ex.shared[rec.views.index(v)])} points "
                          "seen in other views too): normalised to it", SunlitWarning, stacklevel=2)
    return ex


# ---------------------------------------------------------------------------
# The gray card (appendix, Eqs. 21-22)
# ---------------------------------------------------------------------------


@dataclass
class CardCalibration:
    """What the gray card gave."""

    env_gain: np.ndarray        # (3,) K of Eq. 21: the environment's colour transfer
    sun_irradiance: np.ndarray  # (3,) E of Eq. 22, on a surface facing the sun
    cos_sun: float              # the card in the sun: its normal . the sun's direction
    sun_rgb: np.ndarray         # the card's mean linear colour in the sun
    shadow_rgb: np.ndarray      # ... and in shadow
    on_proxy: tuple             # the share of each box's pixels whose ray meets the proxy
    record: dict


def card_surface(view, box, raycaster, faces_normals, label: str, which: str, max_points: int = 64):
    """The card's box of ``view`` (pixels x0, y0, x1, y1, inside the view) cast onto the proxy: (points (n, 3) world,
    the mean face normal (3,) facing the camera, the share of the box's pixels on the proxy, the box's
    mean linear colour)."""
    x0, y0, x1, y1 = box
    c0, r0, c1, r1 = int(np.floor(x0)), int(np.floor(y0)), int(np.ceil(x1)), int(np.ceil(y1))
    px = np.asarray(view.image[r0:r1, c0:c1], np.float64).reshape(-1, 3)
    if np.max(view.image) <= 1.0 and np.mean(px.max(axis=1) >= CLIPPED) > 0.05:
        raise ParameterError(f"{label}: the card {which} in {view.name} is clipped (over-exposed) in "
                             f"{np.mean(px.max(axis=1) >= CLIPPED):.0%} of its pixels: mark an unclipped card")
    rays = view.camera.pixel_rays()[r0:r1, c0:c1].reshape(-1, 3)
    rays = rays[np.linspace(0, len(rays) - 1, min(len(rays), max_points)).astype(int)]
    R, t = view.world_to_camera[:3, :3], view.world_to_camera[:3, 3]
    d = rays / np.linalg.norm(rays, axis=1, keepdims=True) @ R             # camera -> world
    centre = -R.T @ t
    tt, tri, _ = raycaster.cast(np.broadcast_to(centre, d.shape), d)
    hit = np.isfinite(tt)
    share = float(hit.mean())
    if share < 0.5:
        raise ParameterError(f"{label}: the card {which} in {view.name} is not on the reconstructed proxy ({share:.0%} "
                             "of its pixels meet it): mark a card lying on reconstructed ground")
    n = faces_normals[tri[hit]]
    n = n * -np.sign(np.sum(n * d[hit], axis=1, keepdims=True))             # facing the camera
    n = n.mean(axis=0)
    return centre + tt[hit, None] * d[hit], n / np.linalg.norm(n), share, px.mean(axis=0)


def check_card_views(views: dict, card, label: str = "--gray-card") -> tuple:
    """The card's two views registered (``views``: name -> registered view) and its boxes inside them, or a
    ParameterError naming which; the pipeline checks this right after the reconstruction, before the
    steps that take minutes. Returns the ((which, view name, box), ...) pairs, sun first."""
    boxes = (("in the sun", card.sun_view, card.sun_box), ("in shadow", card.shadow_view, card.shadow_box))
    for which, name, box in boxes:
        if name not in views:
            raise ParameterError(f"{label}: view {name!r} did not register; registered: {', '.join(views)}")
        H, W = views[name].image.shape[:2]
        if np.ceil(box[2]) > W or np.ceil(box[3]) > H:
            raise ParameterError(f"{label}: the box {which} {','.join(f'{v:g}' for v in box)} is outside {name} "
                                 f"({W} x {H} pixels)")
    return boxes


def gray_card(views: dict, card, reflectance, vertices, faces, vertex_radiance, envmap_world, up, sun_dir,
              n_rays: int = 64, label: str = "--gray-card") -> CardCalibration:
    """Eqs. 21-22 (module docstring). ``views``: name -> registered view; ``card`` has ``sun_view``,
    ``sun_box``, ``shadow_view``, ``shadow_box`` (:class:`sunlit.options.commands.GrayCard`);
    ``reflectance`` the card's (RGB); the proxy, its vertices' radiance and the environment (world
    axes) as for :func:`sunlit.lighting.multiview.illumination.illumination_at_points`."""
    from sunlit.geometry.raycast import MeshRaycaster
    V, F = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-12)
    rc = MeshRaycaster(V, F)
    rho = np.asarray(reflectance, np.float64) * np.ones(3)
    l = np.asarray(sun_dir, np.float64) / np.linalg.norm(sun_dir)
    boxes = check_card_views(views, card, label)
    parts = {}
    for which, name, box in boxes:
        P, n, share, rgb = card_surface(views[name], box, rc, fn, label, which)
        N = np.broadcast_to(n, P.shape)
        full = illumination_at_points(P, N, V, F, vertex_radiance, envmap_world, up, l, 1.0, n_rays=n_rays)
        prox = illumination_at_points(P, N, V, F, vertex_radiance, np.zeros_like(envmap_world), up, l, 1.0,
                                      n_rays=n_rays)          # the same rays: the proxy's share alone
        s_env = (full.sky + full.indirect - prox.indirect).mean(axis=0)
        parts[which] = (rgb, s_env, prox.indirect.mean(axis=0), float(n @ l), share, n)
    rgb_sh, env_sh, prox_sh, _, _, _ = parts["in shadow"]
    if not np.all(env_sh > 1e-9):
        raise ParameterError(f"{label}: the card in shadow sees no sky or distant light through the proxy: mark a "
                             "card in open shadow")
    K = (rgb_sh / rho - prox_sh) / env_sh                                   # Eq. 21
    if not np.all(K > 0):
        raise ParameterError(f"{label}: the card in shadow (linear {', '.join(f'{x:.3f}' for x in rgb_sh)}) is "
                             "darker than the light the proxy alone sends it: is it the card, and its reflectance "
                             "right (--gray-card-reflectance)?")
    rgb_sun, env_sun, prox_sun, cos, _, _ = parts["in the sun"]
    if cos < 0.1:
        raise ParameterError(f"{label}: the card in the sun faces away from the sun (its proxy normal . the sun's "
                             f"direction is {cos:.2f}): mark a card the sun lights")
    E = np.pi * (rgb_sun / rho - K * env_sun - prox_sun) / cos              # Eq. 22
    if not np.all(E > 0):
        raise ParameterError(f"{label}: the card in the sun (linear {', '.join(f'{x:.3f}' for x in rgb_sun)}) is no "
                             "brighter than its sky and indirect light give: is it in the sun?")
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    record = {"sun_view": card.sun_view, "sun_box": list(card.sun_box), "shadow_view": card.shadow_view,
              "shadow_box": list(card.shadow_box), "reflectance": rho.tolist(),
              "environment_gain": K.tolist(), "sun_irradiance": E.tolist(), "cos_sun": cos,
              "card_in_sun_rgb": rgb_sun.tolist(), "card_in_shadow_rgb": rgb_sh.tolist(),
              "on_proxy": [parts["in the sun"][4], share],
              "tilt_deg": [float(np.degrees(np.arccos(np.clip(parts[w][5] @ up, -1, 1))))
                           for w in ("in the sun", "in shadow")]}
    return CardCalibration(K, E, cos, rgb_sun, rgb_sh, (parts["in the sun"][4], share), record)


def calibrate_with_card(views, card, reflectance, vertices, faces, vertex_radiance, envmap_world, up, sun_dir,
                        n_rays: int = 64):
    """The pipeline's card step: :func:`gray_card` on the registered ``views`` (a list). Returns (the
    environment multiplied by ``K``, the sun's irradiance ``E``, the record)."""
    cal = gray_card({v.name: v for v in views}, card, reflectance, vertices, faces, vertex_radiance, envmap_world,
                    up, sun_dir, n_rays=n_rays)
    return (envmap_world * cal.env_gain.astype(np.float32)).astype(envmap_world.dtype), cal.sun_irradiance, cal.record


# ---------------------------------------------------------------------------
# Without a card: the daylight white balance
# ---------------------------------------------------------------------------


@dataclass
class WhiteBalance:
    """The layers' per-channel gain (the reflectance is multiplied by it, the light divided)."""

    method: str
    gains: np.ndarray          # (3,), mean 1
    points: int                # the sunlit points it was measured on

    @property
    def record(self) -> dict:
        return {"method": self.method, "gains": [round(float(x), 4) for x in self.gains], "points": self.points}


def daylight_white_balance(illum, v_sun, normals, used, up, sun_dir, min_points: int = 20) -> WhiteBalance:
    """The gains that make the median chromaticity of the total light on the sunlit ground points neutral
    (module docstring): the points ``used`` with ``v_sun`` above 0.5 facing the sun (cos > 0.2) whose
    normal is within 25 degrees of ``up`` (all such sunlit points when fewer than ``min_points`` are
    ground); gains 1 when fewer than ``min_points`` are sunlit."""
    N = np.asarray(normals, np.float64)
    cos = N @ (np.asarray(sun_dir, np.float64) / np.linalg.norm(sun_dir))
    lit = np.asarray(used, bool) & (np.asarray(v_sun) > 0.5) & (cos > 0.2)
    ground = lit & (N @ (np.asarray(up, np.float64) / np.linalg.norm(up)) > np.cos(np.radians(25)))
    sel = ground if ground.sum() >= min_points else lit
    if sel.sum() < min_points:
        return WhiteBalance(f"none: fewer than {min_points} sunlit points", np.ones(3), int(sel.sum()))
    S = np.asarray(v_sun)[sel, None] * illum.sun_hat[sel] + illum.sky[sel] + illum.indirect[sel]
    g = np.median(S / np.maximum(S.mean(axis=1, keepdims=True), 1e-12), axis=0)
    what = "the sunlit ground" if sel is ground else "the sunlit points (too little sunlit ground)"
    return WhiteBalance(f"daylight: the light on {what} made neutral", g / g.mean(), int(sel.sum()))


def white_balance(mode: str, illum, v_sun, normals, used, up, sun_dir, sun_irradiance, envmap_world):
    """The pipeline's colour step after §6: ``mode`` "daylight" (:func:`daylight_white_balance`: the
    points' sun, sky and indirect light divided by the gains in place) or "none" / "gray card" (nothing
    changed). Returns (the sun's irradiance, the environment, the record), both divided by the gains."""
    if mode != "daylight":
        why = "the gray card's (appendix Eqs. 21-22)" if mode == "gray card" else "none: the light as estimated"
        return sun_irradiance, envmap_world, {"method": why, "gains": [1.0, 1.0, 1.0]}
    wb = daylight_white_balance(illum, v_sun, normals, used, up, sun_dir)
    g = wb.gains
    illum.sun_hat, illum.sky, illum.indirect = illum.sun_hat / g, illum.sky / g, illum.indirect / g
    return (np.asarray(sun_irradiance) / g, (envmap_world / g.astype(np.float32)).astype(envmap_world.dtype),
            wb.record)


__all__ = ["CLIPPED", "DARK", "EXPOSURE_TOLERANCE", "EXPOSURE_WARNING", "CardCalibration", "Exposures",
           "WhiteBalance", "calibrate_with_card", "card_surface", "check_card_views", "daylight_white_balance",
           "gray_card", "normalise_exposures", "view_exposures", "view_observations", "white_balance"]
