"""The colour of the multi-view layers (issue 29 item 4) against closed forms: the exposure check finds a
view photographed 1.5x brighter (and another with its own white balance) from the points seen in
several views and divides it back; the gray card in the sun and in shadow under a roof gives the
environment's colour transfer K (Eq. 21) and the sun's irradiance E (Eq. 22) that made the photos; the
daylight white balance makes the light on sunlit ground neutral."""
import warnings

import numpy as np
import pytest

from sunlit.errors import ParameterError, SunlitWarning
from sunlit.estimation.reconstruction import View
from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.lighting.envmap.equirect import equirect_directions
from sunlit.lighting.multiview.colour import (
    EXPOSURE_TOLERANCE,
    daylight_white_balance,
    gray_card,
    normalise_exposures,
    view_exposures,
    white_balance,
)
from sunlit.lighting.multiview.illumination import PointIllumination, point_radiance
from sunlit.options.commands import check_gray_card

UP = np.array([0.0, 0.0, 1.0])


def albedo(x, y):
    """A smooth texture on the ground z = 0 (RGB in 0.1-0.7)."""
    return np.stack([0.4 + 0.25 * np.sin(3.1 * x) * np.cos(2.3 * y), 0.35 + 0.2 * np.cos(1.7 * x + 0.5 * y),
                     0.3 + 0.15 * np.sin(2.9 * y - x)], -1)


def look(C, target, w=80, h=60, fov=60.0):
    z = np.asarray(target, float) - C
    z /= np.linalg.norm(z)
    x = np.cross(z, UP)
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, -R @ C
    cam = Camera(K_from_fov(w, h, fov), w, h)
    d = cam.pixel_rays()
    return cam, M, d / np.linalg.norm(d, axis=2, keepdims=True) @ R        # world rays


def ground_view(name, C, target, light=(1.0, 1.0, 1.0)):
    """The textured ground seen from ``C`` (sky pixels 0.9), lit uniformly: I = albedo x ``light``."""
    cam, M, d = look(np.asarray(C, float), target)
    t = -C[2] / np.minimum(d[..., 2], -1e-9)
    P = C + t[..., None] * d
    img = np.where((d[..., 2] < 0)[..., None], albedo(P[..., 0], P[..., 1]) * light, 0.9)
    return View(name, cam, M, img.astype(np.float32))


@pytest.fixture
def capture():
    rng = np.random.default_rng(3)
    views = [ground_view(f"v{k}.png", (4.0 * np.cos(a), 4.0 * np.sin(a), 1.6), (0.0, 0.0, 0.0))
             for k, a in enumerate(np.radians(np.linspace(-120, -60, 5)))]
    P = np.column_stack([rng.uniform(-1.5, 1.5, 3000), rng.uniform(-1.5, 1.5, 3000), np.zeros(3000)])
    vis = np.zeros((len(P), len(views)), bool)
    for j, v in enumerate(views):
        Xc = P @ v.world_to_camera[:3, :3].T + v.world_to_camera[:3, 3]
        q = v.camera.project(Xc)
        vis[:, j] = (q[:, 0] >= 1) & (q[:, 0] < v.camera.width - 1) & (q[:, 1] >= 1) & (q[:, 1] < v.camera.height - 1)
    return P, vis, views


class _Rec:
    def __init__(self, points, visibility, views):
        self.points, self.visibility, self.views = points, visibility, views


def test_equal_exposures_are_found_equal(capture):
    P, vis, views = capture
    ex = view_exposures(P, vis, views, reference=0)
    assert np.allclose(ex.gains, 1.0, atol=0.005) and ex.shared.min() > 1000


def test_a_view_exposed_1_5x_is_found_and_divided_back(capture):
    """v3 photographed 1.5x brighter (clipped at 1 as an LDR photo is), v1 with a warmer white balance: each
    view's gain is found within 1% per channel, relative to the reference v0; both are divided by it, a
    warning names v3, and then every point has one colour in all the views that see it."""
    P, vis, views = capture
    truth = {v.name: v.image.copy() for v in views}
    views[3].image = np.clip(views[3].image * 1.5, 0, 1).astype(np.float32)
    views[1].image = (views[1].image * np.array([1.06, 1.0, 0.94], np.float32)).astype(np.float32)
    ex = view_exposures(P, vis, views, reference=0)
    assert np.allclose(ex.gains[3], 1.5, rtol=0.01)
    assert np.allclose(ex.gains[1], [1.06, 1.0, 0.94], rtol=0.01)
    assert np.allclose(ex.gains[[0, 2, 4]], 1.0, atol=0.01)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        done = normalise_exposures(_Rec(P, vis, views), views[0])
    assert done.normalised == ["v1.png", "v3.png"]
    msgs = [str(w.message) for w in caught if issubclass(w.category, SunlitWarning)]
    assert len(msgs) == 1 and msgs[0].startswith("v3.png: exposed 1.50x v0.png")
    ok = truth["v3.png"] * 1.5 < 0.98
    assert np.allclose(views[3].image[ok], truth["v3.png"][ok], rtol=0.011)
    assert np.allclose(views[1].image, truth["v1.png"], rtol=0.011)
    # one colour per point: each view's samples against the mean over the views
    from sunlit.lighting.multiview.colour import view_observations
    p, j, rgb = view_observations(P, vis, views)
    mean = point_radiance(P, vis, views)
    good = np.all(rgb < 0.6, axis=1)
    assert np.median(np.abs(rgb[good] / mean[p[good]] - 1)) < 0.01
    assert EXPOSURE_TOLERANCE < 0.06                    # v1's 6% is beyond the tolerance


# --- the gray card (appendix Eqs. 21-22) ------------------------------------------------------------

SKY, GROUND = np.array([0.20, 0.26, 0.40]), np.array([0.08, 0.07, 0.05])
K_TRUE, E_TRUE, RHO = np.array([1.3, 1.1, 0.8]), np.array([2.4, 2.2, 1.9]), 0.18
SUN = np.array([0.5, 0.3, 0.8]) / np.linalg.norm([0.5, 0.3, 0.8])
ROOF_RADIANCE = 0.5


def env(h=64):
    d = equirect_directions(2 * h, h)
    return np.where((d @ UP > 0)[..., None], SKY, GROUND).astype(np.float32)


def card_scene():
    """A ground quad (40 m) and a 2 x 2 roof 1 m up over (0, 0), its vertices' radiance 0.5 (the ground's
    0.1); the card in shadow under the roof's centre, the card in the sun at (6, 0) in open ground. The
    views are rendered with the true K and E: I = rho (E cos / pi + K SKY) in the sun, and under the roof
    I = rho (K SKY (1 - ff) + 0.5 ff) with ff the roof's form factor (Howell C-3)."""
    V = np.array([[-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0],
                  [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    rad = np.array([[0.1] * 3] * 4 + [[ROOF_RADIANCE] * 3] * 4)
    x = 1.0
    ff = (2 / np.pi) * (x / np.sqrt(1 + x * x) * np.arctan(x / np.sqrt(1 + x * x))) * 2
    i_sun = RHO * (E_TRUE * (SUN @ UP) / np.pi + K_TRUE * SKY)
    i_shadow = RHO * (K_TRUE * SKY * (1 - ff) + ROOF_RADIANCE * ff)
    views = {}
    for name, C, target, rgb in (("sun.png", (8.5, 0.0, 0.6), (6.0, 0.0, 0.0), i_sun),
                                 ("shade.png", (1.9, 0.0, 0.9), (0.0, 0.0, 0.0), i_shadow)):
        cam, M, d = look(np.asarray(C, float), target)
        views[name] = View(name, cam, M, np.broadcast_to(rgb, d.shape).astype(np.float32).copy())
    return V, F, rad, views


def centre_box(view, half=2):
    cx, cy = view.camera.width // 2, view.camera.height // 2
    return f"{cx - half},{cy - half},{cx + half},{cy + half}"


def test_the_gray_card_gives_the_environments_K_and_the_suns_E():
    V, F, rad, views = card_scene()
    card = check_gray_card("--gray-card", f"sun.png:{centre_box(views['sun.png'])}:shade.png:"
                                          f"{centre_box(views['shade.png'])}")
    cal = gray_card(views, card, RHO, V, F, rad, env(), UP, SUN, n_rays=1024)
    assert np.allclose(cal.env_gain, K_TRUE, rtol=0.03)
    assert np.allclose(cal.sun_irradiance, E_TRUE, rtol=0.03)
    assert cal.cos_sun == pytest.approx(SUN @ UP, abs=1e-6) and cal.on_proxy == (1.0, 1.0)
    assert cal.record["tilt_deg"][0] < 0.01


def test_a_gray_card_that_cannot_calibrate_is_refused():
    V, F, rad, views = card_scene()
    sun_box, shade_box = centre_box(views["sun.png"]), centre_box(views["shade.png"])
    cases = [(f"sun.png:{sun_box}:nope.png:{shade_box}", "did not register"),
             (f"sun.png:{sun_box}:shade.png:70,50,90,58", "outside shade.png"),
             (f"shade.png:{shade_box}:sun.png:{sun_box}", "no brighter than its sky"),      # swapped
             (f"sun.png:{sun_box}:sun.png:0,0,4,4", "not on the reconstructed proxy")]      # the sky
    for text, words in cases:
        with pytest.raises(ParameterError, match=words):
            gray_card(views, check_gray_card("--gray-card", text), RHO, V, F, rad, env(), UP, SUN, n_rays=64)
    with pytest.raises(ParameterError, match="darker than the light the proxy alone"):          # rho 0.9
        gray_card(views, check_gray_card("--gray-card", f"sun.png:{sun_box}:shade.png:{shade_box}"), 0.9, V, F,
                  rad, env(), UP, SUN, n_rays=64)
    views["sun.png"].image[:] = 1.0
    with pytest.raises(ParameterError, match="clipped"):
        gray_card(views, check_gray_card("--gray-card", f"sun.png:{sun_box}:shade.png:{shade_box}"), RHO, V, F,
                  rad, env(), UP, SUN, n_rays=64)


# --- the daylight white balance ------------------------------------------------------------------------

def test_daylight_white_balance_makes_the_light_on_sunlit_ground_neutral():
    """Ground points lit by a warm sun and a blue sky, a wall in shadow: the gains are the sunlit ground's
    light's chromaticity (mean 1), and after them that light is neutral; the wall does not count."""
    n = 200
    normals = np.vstack([np.tile(UP, (n, 1)), np.tile([1.0, 0, 0], (n, 1))])
    sun_hat = np.vstack([np.tile([0.5, 0.45, 0.36], (n, 1)), np.zeros((n, 3))])
    sky = np.tile([0.05, 0.07, 0.12], (2 * n, 1))
    ind = np.tile([0.02, 0.018, 0.012], (2 * n, 1))
    v = np.r_[np.ones(n), np.zeros(n)]
    ill = PointIllumination(sun_hat.copy(), sky.copy(), ind.copy(), v, np.ones(2 * n))
    wb = daylight_white_balance(ill, v, normals, np.ones(2 * n, bool), UP, SUN)
    S = np.array([0.57, 0.538, 0.492])
    assert np.allclose(wb.gains, S / S.mean(), rtol=1e-6) and wb.points == n
    E, envw, record = white_balance("daylight", ill, v, normals, np.ones(2 * n, bool), UP, SUN, np.ones(3),
                                    env())
    lit = ill.sun_hat[0] + ill.sky[0] + ill.indirect[0]
    assert np.allclose(lit, lit.mean(), rtol=1e-6) and np.allclose(E * wb.gains, 1.0)
    assert np.allclose(envw[0, 0] * wb.gains, env()[0, 0], rtol=1e-6) and record["points"] == n
    # none: nothing changes
    ill2 = PointIllumination(sun_hat.copy(), sky.copy(), ind.copy(), v, np.ones(2 * n))
    E2, _, rec2 = white_balance("none", ill2, v, normals, np.ones(2 * n, bool), UP, SUN, np.ones(3), env())
    assert np.array_equal(ill2.sky, sky) and rec2["gains"] == [1.0, 1.0, 1.0]
