"""Sun-direction estimation (§3.1.2) on scenes whose answer is known in closed
form: a floor and a back wall with a window hole, the sun shining through it."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sunlit.geometry.camera import Camera
from sunlit.geometry.directions import angular_error_deg, normalize
from sunlit.geometry.layout import wall_normals
from sunlit.geometry.pixels import valid_geometry
from sunlit.lighting.envmap.equirect import direction_to_equirect
from sunlit.lighting.sun.envmap import sun_from_envmap
from sunlit.lighting.sun.estimate import estimate_sun, limit_to_normal
from sunlit.lighting.sun.evidence import gather_evidence
from sunlit.lighting.sun.regions import SunlitRegions, sunlit_mask
from sunlit.lighting.sun.shading_fit import sun_from_shading
from sunlit.lighting.sun.shadow_edges import ShadowEdge, refine_with_edges

W, H, F = 240, 180, 150.0
V_TRUE = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
FLOOR_N = np.array([0.0, -1.0, 0.0])
HOLE = (-0.5, 1.5, -1.5, -0.3)          # x0, x1, y0, y1 of the window in the wall z = 6


def window_room(v=V_TRUE, texture=False):
    """Camera at the origin, floor y = 1, back wall z = 6 with a hole (depth 0).
    Shading = 0.1 ambient + 0.8 (n . v) where the sun reaches through the hole."""
    K = np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1.0]])
    cam = Camera(K=K, width=W, height=H)
    rays = cam.pixel_rays()
    rays = rays / rays[..., 2:3]                       # z = 1
    with np.errstate(divide="ignore"):
        z_floor = np.where(rays[..., 1] > 0, 1.0 / rays[..., 1], np.inf)
    floor = z_floor < 6.0
    depth = np.where(floor, z_floor, 6.0)
    pts = rays * depth[..., None]
    in_hole = (~floor & (pts[..., 0] >= HOLE[0]) & (pts[..., 0] < HOLE[1])
               & (pts[..., 1] >= HOLE[2]) & (pts[..., 1] < HOLE[3]))
    depth = np.where(in_hole, 0.0, depth).astype(np.float32)
    normal = np.where(floor[..., None], FLOOR_N, np.array([0.0, 0.0, -1.0])).astype(np.float32)
    t = (6.0 - pts[..., 2]) / v[2]
    q = pts + t[..., None] * v
    lit = floor & (q[..., 0] >= HOLE[0]) & (q[..., 0] < HOLE[1]) & (q[..., 1] >= HOLE[2]) & (q[..., 1] < HOLE[3])
    S = 0.1 + 0.8 * lit * max(float(FLOOR_N @ v), 0.0)
    shading = np.repeat(S[..., None], 3, axis=2).astype(np.float32)
    image = shading * (0.3 + 0.4 * ((np.arange(W)[None, :] // 7 + np.arange(H)[:, None] // 7) % 2))[..., None] \
        if texture else shading * 0.5
    return cam, depth, normal, shading, image.astype(np.float32), lit


def test_sunlit_mask_is_the_lit_region():
    cam, depth, normal, shading, _, lit = window_room()
    regions = sunlit_mask(shading, valid_geometry(depth, normal))
    assert regions is not None
    inter = (regions.lit & lit).sum()
    assert inter / (regions.lit | lit).sum() > 0.99
    assert regions.contrast == pytest.approx((0.1 + 0.8 * FLOOR_N @ V_TRUE) / 0.1, rel=1e-3)


def test_no_sunlit_region_in_uniform_shading():
    assert sunlit_mask(np.full((20, 20, 3), 0.5, np.float32)) is None


def test_estimate_through_the_window():
    cam, depth, normal, shading, _, _ = window_room()
    est = estimate_sun(gather_evidence(cam, depth, normal, shading, FLOOR_N))
    assert est.initial_source.startswith("visibility search")
    assert list(est.results) == ["from_envmap", "from_visibility"]     # each estimator tried, by name
    assert angular_error_deg(est.initial, V_TRUE) < 4.0
    assert est.refined and sum(est.inliers) >= 2
    assert angular_error_deg(est.direction, V_TRUE) < 2.5
    # inliers are the shadows of the window's vertical sides: their plane holds the sun
    for e, inlier in zip(est.edges, est.inliers):
        if inlier:
            assert abs(e.m @ V_TRUE) < np.sin(np.radians(3))


def test_estimate_is_independent_of_the_photo_texture():
    cam, depth, normal, shading, _, _ = window_room(texture=True)
    a = estimate_sun(gather_evidence(cam, depth, normal, shading, FLOOR_N)).direction
    b = estimate_sun(gather_evidence(cam, depth, normal, shading * 3.0, FLOOR_N)).direction   # exposure
    assert angular_error_deg(a, b) < 0.5


def test_sun_from_envmap_peak_and_no_sun():
    env = np.full((64, 128, 3), 0.2, np.float32)
    u, v = direction_to_equirect(V_TRUE[None], 128, 64)
    env[int(v[0]), int(u[0])] = 500.0
    d = sun_from_envmap(env)
    assert angular_error_deg(d, V_TRUE) < 360.0 / 128 * 1.5
    assert sun_from_envmap(np.full((64, 128, 3), 0.2, np.float32)) is None


def test_shading_fit_three_normals_is_exact():
    """Floor and two walls, each half lit: S_lit - S_shadow = L n.v recovers v."""
    normals = [FLOOR_N, np.array([1.0, 0, 0]), np.array([0, 0, -1.0])]
    v = np.array([0.5, -0.7, -0.5]) / np.linalg.norm([0.5, -0.7, -0.5])
    n_map = np.zeros((60, 60, 3), np.float32)
    S = np.zeros((60, 60), np.float32)
    lit = np.zeros((60, 60), bool)
    for i, n in enumerate(normals):
        n_map[i * 20:(i + 1) * 20] = n
        lit[i * 20:(i + 1) * 20, :30] = True
        S[i * 20:(i + 1) * 20] = 0.2 + 0.1 * i + 2.0 * lit[i * 20:(i + 1) * 20] * max(n @ v, 0)
    regions = SunlitRegions(lit, ~lit, 0.0, 2.0)
    fit = sun_from_shading(np.repeat(S[..., None], 3, 2), n_map, regions, k=3, min_pixels=10)
    assert fit.rank == 3
    assert angular_error_deg(fit.direction, v) < 0.1
    assert fit.strength == pytest.approx(2.0, rel=1e-3)


def _edge(m):
    return ShadowEdge(np.zeros(2), np.ones(2), np.zeros(3), np.zeros(3), m / np.linalg.norm(m), 10.0)


def test_refinement_projects_onto_the_inlier_plane():
    """Edges whose plane holds the sun pull v' onto that plane (keeping its
    in-plane part); an outlier plane is ignored."""
    v = V_TRUE
    t = v - (v @ FLOOR_N) * FLOOR_N
    m = np.cross(FLOOR_N, t / np.linalg.norm(t))
    edges = [_edge(m), _edge(-m), _edge(np.array([0.3, 0.0, 1.0]))]
    v0 = v * np.cos(np.radians(8)) + m * np.sin(np.radians(8))     # 8 deg out of the plane
    ref = refine_with_edges(v0, edges)
    assert ref.used_edges == 2 and ref.inliers == (True, True, False)
    assert angular_error_deg(ref.direction, v) < 1e-6


def test_refinement_without_edges_keeps_the_initial_direction():
    ref = refine_with_edges(V_TRUE, [])
    assert ref.used_edges == 0 and np.allclose(ref.direction, V_TRUE)


def test_limit_to_normal():
    t = np.array([1.0, 0, 0])
    v = np.cos(np.radians(80)) * np.array([0, -1.0, 0]) + np.sin(np.radians(80)) * t
    out = limit_to_normal(v, FLOOR_N, 70.0)
    assert angular_error_deg(out, FLOOR_N) == pytest.approx(70.0, abs=1e-6)
    assert out @ t > 0                                   # same azimuth
    assert np.allclose(limit_to_normal(V_TRUE, FLOOR_N, 70.0), V_TRUE)


DATA = Path(__file__).resolve().parents[2] / "data"


def test_sun_from_real_panoramas():
    """spruit_sunrise: the sun ~8 degrees above the horizon (data README)."""
    from sunlit.io.images import read_image
    d = sun_from_envmap(read_image(DATA / "spruit_sunrise_1k.hdr"))
    assert np.degrees(np.arcsin(-d[1])) == pytest.approx(8.0, abs=1.5)


def test_a_window_of_sky_is_not_a_sun():
    """A room's envmap (the sun lamp invisible): a 20 x 30 degree window 200x
    brighter than the walls is too large to be the sun."""
    env = np.full((90, 180, 3), 0.05, np.float32)
    env[25:35, 80:95] = 10.0
    assert sun_from_envmap(env) is None
    env[30, 120] = 5000.0
    assert sun_from_envmap(env) is not None


def test_estimate_does_not_depend_on_opencv_rng_state():
    """The normal clusters (k-means++ in wall_normals and the shading fit) draw from OpenCV's
    global RNG; seeded, the estimate is the same whatever ran before (it was not: the first and
    second estimate of one photo differed by up to 2 degrees)."""
    import cv2
    cam, depth, normal, shading, _, _ = window_room()
    rng = np.random.default_rng(3)
    noisy = normal + rng.normal(0, 0.15, normal.shape).astype(np.float32)
    noisy /= np.linalg.norm(noisy, axis=2, keepdims=True)
    valid = valid_geometry(depth, noisy)
    regions = sunlit_mask(shading, valid)
    runs = []
    for draws in (0, 7, 1000):
        junk = rng.random((200, 3)).astype(np.float32)
        for _ in range(draws % 50):           # advance OpenCV's RNG by other k-means calls
            cv2.kmeans(junk, 3, None, (cv2.TERM_CRITERIA_MAX_ITER, 2, 0), 1, cv2.KMEANS_PP_CENTERS)
        cv2.randu(np.zeros((draws + 1, 1), np.float32), 0, 1)
        walls = wall_normals(noisy, valid, FLOOR_N)
        fit = sun_from_shading(shading, noisy, regions)
        runs.append((np.array(walls), fit.direction))
    for walls, d in runs[1:]:
        assert np.array_equal(walls, runs[0][0])
        assert (d is None and runs[0][1] is None) or np.array_equal(d, runs[0][1])


def _with_scorer(ev, scores):
    """``ev`` whose visibility scorer gives each direction of ``scores`` ((3,) direction, score) its score
    (the nearest one's) and blocks nothing."""
    dirs = np.array([d for d, _ in scores])
    vals = np.array([s for _, s in scores])

    def scorer(d):
        d = np.atleast_2d(d)
        return vals[np.argmax(d @ dirs.T, axis=1)], np.zeros(len(d))
    ev.__dict__["scorer"] = scorer          # the cached property's slot
    return ev


def test_a_contradicted_rival_does_not_make_an_unsupported_answer_confident():
    """The mirrored azimuth contradicted (score -0.36) and the answer unsupported (0.0, below the search's
    0.3 bar, as an untested direction scores): margin 1.8 / 0.2 would be 1.0, the confidence is at most
    0.3 (PENALISED_CONFIDENCE); the same margin over an answer the geometry supports (0.6 against 0.24)
    keeps 1.0. The development room 6 gave 1.0 to a 56-degree error this way."""
    from sunlit.lighting.sun.estimate import PENALISED_CONFIDENCE, rivals_and_confidence
    from sunlit.lighting.sun.search import mirrored_azimuth
    cam, depth, normal, shading, _, _ = window_room()
    v = normalize(np.array([-0.4, -0.8, 0.45]))
    m = mirrored_azimuth(v, FLOOR_N)
    ev = _with_scorer(gather_evidence(cam, depth, normal, shading, FLOOR_N), [(v, 0.0), (m, -0.36)])
    rivals, conf = rivals_and_confidence(ev, v)
    assert conf == pytest.approx(PENALISED_CONFIDENCE)
    assert angular_error_deg(rivals[0].direction, m) < 1e-6
    ev = _with_scorer(gather_evidence(cam, depth, normal, shading, FLOOR_N), [(v, 0.6), (m, 0.24)])
    assert rivals_and_confidence(ev, v)[1] == pytest.approx(1.0)


def test_the_edge_plane_with_an_elevation_prior_is_never_confident():
    """One shadow edge on the floor and a scorer that strongly prefers one sign: the answer lies in the
    edge's plane (m . v = 0) at the 45-degree prior, and its confidence is at most PRIOR_CONFIDENCE
    (0.3, under CONFIDENT): the elevation was not measured, so the estimate warns with the remedy."""
    from sunlit.lighting.sun.edge_plane import PRIOR_CONFIDENCE, from_edge_plane_prior
    from sunlit.lighting.sun.estimate import CONFIDENT
    cam, depth, normal, shading, _, _ = window_room()
    ev = gather_evidence(cam, depth, normal, shading, FLOOR_N)
    e_s = normalize(np.array([1.0, 0.0, 1.0]))
    m = normalize(np.cross(FLOOR_N, e_s))
    edge = ShadowEdge(np.array([10.0, 150.0]), np.array([60.0, 150.0]), e_s, FLOOR_N.copy(), m, 50.0)
    ev = replace(ev, edges=(edge,))
    good = normalize(np.cos(np.radians(45)) * FLOOR_N + np.sin(np.radians(45)) * e_s)
    bad = normalize(np.cos(np.radians(45)) * FLOOR_N - np.sin(np.radians(45)) * e_s)
    ev = _with_scorer(ev, [(good, 0.9), (bad, -0.9)])
    res = from_edge_plane_prior(ev)
    assert abs(res.direction @ m) < 1e-9 and angular_error_deg(res.direction, good) < 1e-6
    assert res.confidence == pytest.approx(PRIOR_CONFIDENCE) and res.confidence < CONFIDENT
    est = estimate_sun(ev, estimators=(from_edge_plane_prior,), refine=False, checks=())
    assert est.confidence <= PRIOR_CONFIDENCE and "--sun-dir" in est.uncertainty()
