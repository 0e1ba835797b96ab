"""One sun per photo (issue 16, items 1-2, 4, 6): the sun through a window out of view, from the
sunlit patch it casts on the floor, in a room built in closed form (planes, a window in the
right wall that no pixel sees, a sun of finite size); its rivals, confidence and irradiance; the
same estimate for every click on the floor; and the envmap's unseen half from the completed room
with that window in it."""
import numpy as np
import pytest

from sunlit.geometry.camera import Camera
from sunlit.geometry.directions import angular_error_deg, normalize
from sunlit.geometry.layout import wall_normals
from sunlit.geometry.pixels import valid_geometry
from sunlit.geometry.plane import plane_at
from sunlit.lighting.sun.estimate import estimate_photo_sun
from sunlit.lighting.sun.irradiance import sun_irradiance_from_shading
from sunlit.lighting.sun.opening import (
    WINDOW_HEIGHT_M,
    opening_hypotheses,
    patch_families,
    patch_pixels,
    penumbra_gradient,
    penumbra_samples,
)
from sunlit.lighting.sun.regions import sunlit_mask
from sunlit.lighting.sun.search import mirrored_azimuth
from sunlit.lighting.sun.shadow_edges import shadow_edges

W, H, F = 240, 180, 150.0
CAM = Camera(K=np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1.0]]), width=W, height=H)
PITCH = np.radians(25.0)
# world: OpenCV-like axes (x right, y down, z forward) of the unpitched camera at the origin;
# the floor 1.6 m below it, walls x = -4 (left), x = 2 (right, with the window), z = 8 (back)
R_CW = np.stack([[1.0, 0, 0], [0, np.cos(PITCH), -np.sin(PITCH)], [0, np.sin(PITCH), np.cos(PITCH)]], axis=1)
FLOOR_Y, X_LEFT, X_RIGHT, Z_BACK, Y_CEIL = 1.6, -4.0, 2.0, 8.0, 1.6 - 2.7
UP_W = np.array([0.0, -1.0, 0.0])
V_SUN_W = normalize(np.array([0.45, -0.6, -0.66]))        # towards the sun: right, up, behind


def window_room(v_w=V_SUN_W, sill=0.8, window_h=1.3, z_win=(0.8, 2.0), sun_deg=0.53, n_sun=61):
    """Depth, normals and shading (ambient 0.15 + 0.8 n . v x the visible fraction of the sun's
    disk through the window) of the room; all in camera space. Returns (depth, normal, shading,
    v_cam, window_seen_pixels)."""
    rays_c = CAM.pixel_rays()
    rays_w = rays_c @ R_CW.T
    planes = [(1, FLOOR_Y, np.array([0, -1.0, 0])), (0, X_LEFT, np.array([1.0, 0, 0])),
              (0, X_RIGHT, np.array([-1.0, 0, 0])), (2, Z_BACK, np.array([0, 0, -1.0])),
              (1, Y_CEIL, np.array([0, 1.0, 0]))]
    t_best = np.full((H, W), np.inf)
    n_best = np.zeros((H, W, 3))
    for axis, val, nrm in planes:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = val / rays_w[..., axis]
        t = np.where(t > 0, t, np.inf)
        closer = t < t_best
        t_best = np.where(closer, t, t_best)
        n_best[closer] = nrm
    pts_w = rays_w * t_best[..., None]
    floor = np.isclose(pts_w[..., 1], FLOOR_Y)
    on_right = np.isclose(pts_w[..., 0], X_RIGHT)
    y_top, y_bot = FLOOR_Y - sill - window_h, FLOOR_Y - sill
    seen_window = on_right & (pts_w[..., 2] > z_win[0]) & (pts_w[..., 2] < z_win[1]) \
        & (pts_w[..., 1] > y_top) & (pts_w[..., 1] < y_bot)
    # the sun's disk: n_sun directions within its radius (a spiral)
    k = np.arange(n_sun) + 0.5
    r = np.radians(sun_deg / 2) * np.sqrt(k / n_sun)
    a = k * np.pi * (3 - np.sqrt(5))
    e1 = normalize(np.cross(v_w, [0.0, 0.0, 1.0]))
    e2 = np.cross(v_w, e1)
    dirs = normalize(v_w[None] + r[:, None] * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2))
    frac = np.zeros((H, W))
    P = pts_w[floor]
    for d in dirs:
        t = (X_RIGHT - P[:, 0]) / d[0]
        Q = P + t[:, None] * d
        frac[floor] += ((Q[:, 2] > z_win[0]) & (Q[:, 2] < z_win[1]) & (Q[:, 1] > y_top) & (Q[:, 1] < y_bot))
    frac /= n_sun
    S = 0.15 + 0.8 * frac * max(float(-v_w[1]), 0.0)
    shading = np.repeat(S[..., None], 3, axis=2).astype(np.float32)
    depth = (t_best * rays_c[..., 2]).astype(np.float32)
    normal = (n_best @ R_CW).astype(np.float32)                # world -> camera: R_CW^T n
    return depth, normal, shading, R_CW.T @ v_w, seen_window


def floor_plane(depth, normal, col=120, row=150):
    return plane_at(CAM, depth, normal, (col + 0.5, row + 0.5))[0]


def test_the_scene_hides_the_window_and_shows_the_patch():
    depth, normal, shading, v, seen = window_room()
    assert not seen.any()
    lit = shading[..., 0] > 0.3
    assert lit.sum() > 1000                                  # the patch is in view


def test_sun_through_a_window_out_of_view():
    """The visibility search cannot see the opening; the patch's sill/head and jamb edges, the
    penumbrae and the walls in view give the sun, with the window-height prior (1.3 m here too)
    fixing the elevation."""
    depth, normal, shading, v, _ = window_room()
    est, surf, _ = estimate_photo_sun(CAM, depth, normal, shading, floor_plane(depth, normal))
    assert est.initial_source.startswith("opening out of view")
    assert angular_error_deg(est.direction, v) < 3.0
    # the mirrored azimuth (the wrong sign) is a rival and scores lower
    assert any(angular_error_deg(r.direction, mirrored_azimuth(v, surf.normal)) < 10.0 for r in est.rivals)
    assert 0.0 < est.confidence <= 1.0
    rec = est.record()
    assert rec["sun_confidence"] == est.confidence and len(rec["sun_rivals"]) == len(est.rivals)


def test_the_window_height_prior_sets_the_elevation_in_closed_form():
    """A 1.6 m window read with the 1.3 m prior: tan(zenith) comes out 1.6 / 1.3 times the true
    one (the patch's depth across the wall is height x tan(zenith) x cos(azimuth to the wall))."""
    depth, normal, shading, v, _ = window_room(window_h=1.6, sill=0.6)
    hyps = opening_hypotheses(*_opening_inputs(depth, normal, shading))
    best = hyps[0]
    up = R_CW.T @ UP_W
    z_true = np.arccos(v @ up)
    z_expected = np.arctan(np.tan(z_true) * 1.6 / WINDOW_HEIGHT_M)
    assert best.zenith_deg == pytest.approx(np.degrees(z_expected), abs=1.5)
    # the azimuth is the jamb edges' and right
    h_true, h_est = normalize(v - (v @ up) * up), normalize(best.direction - (best.direction @ up) * up)
    assert angular_error_deg(h_est, h_true) < 2.0


def _opening_inputs(depth, normal, shading, cam=CAM, plane=None):
    plane = floor_plane(depth, normal) if plane is None else plane
    from sunlit.geometry.plane import surface_plane
    surf, rec = surface_plane(cam, depth, plane, normal)
    regions = sunlit_mask(shading, valid_geometry(depth, normal), region=rec)
    edges = shadow_edges(regions, cam, depth, normal)
    walls = wall_normals(normal, valid_geometry(depth, normal), surf.normal)
    fams = patch_families(edges, surf.normal, walls)
    offset = float(surf.normal @ surf.point)
    rows, cols = np.nonzero(patch_pixels(regions, rec, [edges[k] for f in fams for k in f.members]))
    lit = cam.rays(np.stack([cols + 0.5, rows + 0.5], 1))
    lit = lit * (offset / (lit @ surf.normal))[:, None]
    return edges, fams, cam, shading, surf.normal, offset, lit


def test_penumbrae_widen_away_from_the_window():
    """With a 4-degree sun the penumbra is resolved: its full width grows along the wall's inward
    normal at theta / (sin(zenith) c) per metre (c = -h . n_in), and the 20-80% rise of a uniform
    disk's edge is 0.4919 of the full width (the disk's segment area; closed form)."""
    depth, normal, shading, v, _ = window_room(sun_deg=4.0, n_sun=151)
    edges, fams, cam, shading, n, offset, _ = _opening_inputs(depth, normal, shading)
    P, Wd, Fp = penumbra_samples(edges, np.concatenate([f.members for f in fams]), shading, cam, n, offset)
    n_in = R_CW.T @ np.array([-1.0, 0, 0])              # into the room from the right wall
    slope, t = penumbra_gradient(P, Wd, Fp, n_in)
    up = R_CW.T @ UP_W
    z = np.arccos(v @ up)
    h = normalize(v - (v @ up) * up)
    predicted = 0.4919 * np.radians(4.0) / (np.sin(z) * float(-h @ n_in))
    assert t > 3.0
    assert slope == pytest.approx(predicted, rel=0.1)
    # and the penumbra cue alone picks the right side of the room
    hyps = opening_hypotheses(*_opening_inputs(depth, normal, shading), use=("family", "penumbra"))
    assert angular_error_deg(hyps[0].direction, v) < 5.0


def test_one_sun_for_any_click_on_the_floor():
    """Issue 16's test: the same photo, five clicks on one surface, one sun (the same numbers)."""
    depth, normal, shading, _, _ = window_room()
    clicks = [(120.0, 150.0), (40.3, 170.7), (200.5, 120.5), (90.0, 100.2), (150.7, 175.1)]
    dirs = []
    for c, r in clicks:
        plane = plane_at(CAM, depth, normal, (c, r))[0]
        dirs.append(estimate_photo_sun(CAM, depth, normal, shading, plane)[0].direction)
    for d in dirs[1:]:
        np.testing.assert_array_equal(d, dirs[0])


def test_uncertain_estimates_say_so_and_name_the_remedy():
    depth, normal, shading, v, _ = window_room()
    est = estimate_photo_sun(CAM, depth, normal, shading, floor_plane(depth, normal))[0]
    assert est.uncertainty(confident=est.confidence) is None               # at the threshold: confident
    msg = est.uncertainty(confident=est.confidence + 1e-6)
    assert "--sun-lines" in msg and "--sun-dir" in msg and f"{est.confidence:.2f}" in msg


def test_sun_irradiance_from_the_shading_in_closed_form():
    """shading = 0.15 + 0.8 n . v in the sun (SPEC: irradiance / pi), so the sun's irradiance on a
    surface facing it is 0.8 pi; with the estimate's own direction it is within its n . v error."""
    depth, normal, shading, v, _ = window_room()
    est, surf, rec = estimate_photo_sun(CAM, depth, normal, shading, floor_plane(depth, normal))
    E = sun_irradiance_from_shading(shading, normal, est.regions, rec, v)
    np.testing.assert_allclose(E, 0.8 * np.pi, rtol=0.03)
    cos_ratio = float(surf.normal @ v) / float(surf.normal @ est.direction)
    np.testing.assert_allclose(est.irradiance, 0.8 * np.pi * cos_ratio, rtol=0.03)
    assert est.record()["sun_irradiance_estimate"] == est.irradiance.tolist()


# ---------------------------------------------------------------------------
# The envmap's unseen half from the completed room (issue 16, item 4)
# ---------------------------------------------------------------------------

def _painted(depth, normal):
    """A photo whose radiance is one value per face: floor 0.2, walls 0.5, ceiling 0.8."""
    n_w = normal @ R_CW.T                                   # camera -> world
    img = np.full(depth.shape + (3,), 0.5, np.float32)
    img[n_w[..., 1] < -0.9] = 0.2                           # floor (normal up = -y)
    img[n_w[..., 1] > 0.9] = 0.8                            # ceiling
    return img


def test_room_box_completes_the_room_in_closed_form():
    from sunlit.lighting.envmap.from_photo import MIN_WALL_DISTANCE_M, radiance_box
    depth, normal, _, _, _ = window_room()
    img = _painted(depth, normal)
    plane = floor_plane(depth, normal)
    box = radiance_box(CAM, depth, normal, img, plane.normal, plane.point)
    up = R_CW.T @ UP_W
    assert angular_error_deg(box.axes[1], up) < 0.5
    assert box.offsets[0] == pytest.approx(FLOOR_Y, abs=1e-3)          # the camera's height
    # the seen walls sit where they are (distance from the camera along their axes), the wall behind
    # the camera at the prior's least distance; the ceiling is out of view: the prior height
    by_dir = {tuple(np.round(R_CW @ a, 3)): (o, s, r) for a, o, s, r in
              zip(box.axes, box.offsets, box.seen, box.radiance)}
    assert by_dir[(-1.0, 0.0, 0.0)][0] == pytest.approx(-X_LEFT, abs=0.02) and by_dir[(-1.0, 0.0, 0.0)][1]
    assert by_dir[(1.0, 0.0, 0.0)][0] == pytest.approx(X_RIGHT, abs=0.02) and by_dir[(1.0, 0.0, 0.0)][1]
    assert by_dir[(0.0, 0.0, 1.0)][0] == pytest.approx(Z_BACK, abs=0.02)
    assert by_dir[(0.0, 0.0, -1.0)] [0] == pytest.approx(MIN_WALL_DISTANCE_M) and not by_dir[(0.0, 0.0, -1.0)][1]
    np.testing.assert_allclose(box.radiance[0], 0.2, atol=1e-6)
    np.testing.assert_allclose(by_dir[(0.0, 0.0, -1.0)][2], 0.5, atol=1e-6)   # unseen: the seen walls'


def test_unseen_directions_see_the_completed_room_and_the_window():
    """From a point 0.8 m above the floor with nothing seen, every direction takes the face its ray
    meets: the floor 0.2, the walls 0.5, the unseen ceiling the walls' 0.5; and the directions through
    the window the sun estimate found (out of view, in the right wall) the sky."""
    from sunlit.lighting.envmap.equirect import direction_to_equirect, equirect_directions
    from sunlit.lighting.envmap.from_photo import (
        SKY_PER_SUN_IRRADIANCE,
        fill_unseen_from_room,
        radiance_box,
        window_in_room,
    )
    depth, normal, shading, v, _ = window_room()
    img = _painted(depth, normal)
    est, surf, _ = estimate_photo_sun(CAM, depth, normal, shading, floor_plane(depth, normal))
    box = radiance_box(CAM, depth, normal, img, surf.normal, surf.point)
    sky = SKY_PER_SUN_IRRADIANCE * est.irradiance
    box = window_in_room(box, est.direction, est.opening.wall_inward, est.opening.patch_points, surf.normal, sky)
    face, centre, (hu, hz), _ = box.window
    c_w = R_CW @ centre                                                 # world
    assert c_w[0] == pytest.approx(X_RIGHT, abs=1e-6)
    assert c_w[2] == pytest.approx(1.4, abs=0.2) and FLOOR_Y - c_w[1] == pytest.approx(0.8 + 0.65, abs=0.2)
    assert hz == pytest.approx(0.65, abs=0.15)
    point = surf.point + 0.8 * surf.normal
    filled = fill_unseen_from_room(np.zeros((32, 64, 3), np.float32), np.zeros((32, 64), bool), box, point)
    dirs = equirect_directions(64, 32) @ R_CW.T                         # world directions
    down = dirs[..., 1] > 0.9
    level_back = (dirs[..., 2] < -0.95) & (np.abs(dirs[..., 1]) < 0.1)
    up = dirs[..., 1] < -0.95
    # (the 1-pixel blur mixes a little across the faces' edges)
    assert np.median(filled[down][:, 0]) == pytest.approx(0.2, abs=0.01)
    assert np.median(filled[level_back][:, 0]) == pytest.approx(0.5, abs=0.01)
    assert np.median(filled[up][:, 0]) == pytest.approx(0.5, abs=0.01)
    u, r = direction_to_equirect(normalize(centre - point)[None], 64, 32)
    assert filled[int(r[0]), int(u[0]), 0] == pytest.approx(sky[0], rel=0.15)     # not the wall's 0.5


def test_envmap_from_photo_records_its_fill():
    from sunlit.lighting.envmap.from_photo import envmap_from_photo
    depth, normal, shading, v, _ = window_room()
    img = _painted(depth, normal)
    est, surf, _ = estimate_photo_sun(CAM, depth, normal, shading, floor_plane(depth, normal))
    opening = (est.direction, est.opening.wall_inward, est.opening.patch_points, est.irradiance)
    env_m, info_m = envmap_from_photo(CAM, depth, img, surf.point, surf.normal)
    env_r, info_r = envmap_from_photo(CAM, depth, img, surf.point, surf.normal, normal=normal, opening=opening)
    assert info_m["unseen_fill"] == "seen mean" and info_r["unseen_fill"] == "room box"
    assert info_r["window_out_of_view"]["radiance_source"] == "prior x sun irradiance"
    assert not np.array_equal(env_m, env_r)


def test_sun_side_picks_the_best_hypothesis_on_that_side():
    """``--sun-side``: the estimate when it is on that side, else its best rival that is (the estimate
    becomes a rival); a side no hypothesis has is a one-line error, as is --sun-side with --sun-dir."""
    import dataclasses

    from sunlit.errors import ParameterError
    from sunlit.options import EstimationOptions
    depth, normal, shading, v, _ = window_room()
    est = estimate_photo_sun(CAM, depth, normal, shading, floor_plane(depth, normal))[0]
    assert v[0] > 0 and est.direction[0] > 0                       # the sun is to the right
    assert est.on_side("right") is est
    left = est.on_side("left")
    first_left = next(r for r in est.rivals if r.direction[0] < 0)
    np.testing.assert_allclose(left.direction, first_left.direction)
    assert "--sun-side left" in left.record()["sun_direction_source"]
    assert np.allclose(left.rivals[0].direction, est.direction)
    only_right = dataclasses.replace(est, rivals=[r for r in est.rivals if r.direction[0] > 0])
    with pytest.raises(ParameterError, match="--sun-side left"):
        only_right.on_side("left")
    with pytest.raises(ParameterError, match="--sun-side"):
        EstimationOptions(sun_side="left", sun_dir=(0.0, -1.0, 0.0))


# ---------------------------------------------------------------------------
# The window from the sunlit patch when the sun's direction is known (issue 32, item 5)
# ---------------------------------------------------------------------------

def _sunlit_patch_inputs():
    """The window room as the pipeline's envmap step sees it: (scene, regions, receiver, v, plane)."""
    from types import SimpleNamespace
    depth, normal, shading, v, _ = window_room()
    plane = floor_plane(depth, normal)
    valid = valid_geometry(depth, normal)
    receiver = valid & (normal @ plane.normal > 0.99)
    regions = sunlit_mask(shading, valid, region=receiver)
    return SimpleNamespace(camera=CAM, depth=depth, normal=normal, shading=shading), regions, receiver, v, plane


def test_the_window_from_the_sunlit_patch_and_a_known_sun_in_closed_form():
    """With the true sun (given, or from an estimator other than the opening's), the sunlit floor
    traced back along it meets the right wall (x = 2) in the window: z 0.8-2.0, 0.8-2.1 m above the
    floor. The patch's 2nd-98th percentile rectangle is 96% of it (half-extents 0.96 x 0.6 and
    0.96 x 0.65 m), centred on (1.4, 1.45 m); the sun's irradiance from the patch's boundary is the
    shading's 0.8 pi."""
    from sunlit.lighting.envmap.from_photo import radiance_box, window_in_room
    from sunlit.lighting.sun.opening import opening_from_sunlit_patch
    scene, regions, receiver, v, plane = _sunlit_patch_inputs()
    depth, normal = scene.depth, scene.normal
    v_given, wall, points, E = opening_from_sunlit_patch(scene, regions, receiver, v)
    assert wall is None
    np.testing.assert_allclose(E, 0.8 * np.pi, rtol=0.01)
    np.testing.assert_allclose(points @ plane.normal, plane.point @ plane.normal, atol=1e-4)   # on the floor
    box = radiance_box(CAM, depth, normal, _painted(depth, normal), plane.normal, plane.point)
    box = window_in_room(box, v_given, wall, points, plane.normal, np.ones(3))
    face, centre, (hu, hz), _ = box.window
    c_w = R_CW @ centre
    assert angular_error_deg(box.axes[face], R_CW.T @ np.array([1.0, 0, 0])) < 0.5         # the right wall
    assert c_w[0] == pytest.approx(X_RIGHT, abs=1e-6)
    assert c_w[2] == pytest.approx(1.4, abs=0.03) and FLOOR_Y - c_w[1] == pytest.approx(1.45, abs=0.03)
    assert hu == pytest.approx(0.96 * 0.6, abs=0.02) and hz == pytest.approx(0.96 * 0.65, abs=0.02)


def test_no_window_without_a_sunlit_patch():
    from types import SimpleNamespace

    from sunlit.lighting.sun.opening import opening_from_sunlit_patch
    depth, normal, shading, v, _ = window_room()
    scene = SimpleNamespace(camera=CAM, depth=depth, normal=normal, shading=shading)
    assert opening_from_sunlit_patch(scene, None, np.ones(depth.shape, bool), v) is None


def test_no_window_where_the_patch_traced_back_leaves_the_wall():
    """With the room's ceiling 1.6 m above the floor, most of the patch's rays towards the sun still
    meet the right wall first, but the window they came through (0.8-2.1 m) reaches 0.5 m above that
    ceiling, more than the 0.3 m tolerance: that is no window in this room, and none is put there;
    with the ceiling at 2.7 m it is."""
    from sunlit.lighting.envmap.from_photo import radiance_box, window_in_room
    from sunlit.lighting.sun.opening import opening_from_sunlit_patch
    scene, regions, receiver, v, plane = _sunlit_patch_inputs()
    depth, normal = scene.depth, scene.normal
    _, _, points, _ = opening_from_sunlit_patch(scene, regions, receiver, v)
    box = radiance_box(CAM, depth, normal, _painted(depth, normal), plane.normal, plane.point)
    box.offsets[1] = -box.offsets[0] + 2.7
    assert window_in_room(box, v, None, points, plane.normal, np.ones(3)).window is not None
    box.window = None
    box.offsets[1] = -box.offsets[0] + 1.6
    assert window_in_room(box, v, None, points, plane.normal, np.ones(3)).window is None


# --- a window's sunlit patch cut by the frame (issue 32 item 3, round 2) -----------------------------------------

def _cropped(top):
    """The window room with its top ``top`` rows cut off (the frame moved down: the same rays, K's cy
    shifted): the far end of the patch (rows 78-139 of the whole frame) runs out of view."""
    depth, normal, shading, v, _ = window_room()
    K = CAM.K.copy()
    K[1, 2] -= top
    cam = Camera(K=K, width=W, height=H - top)
    d, n, s = depth[top:], normal[top:], shading[top:]
    plane = plane_at(cam, d, n, (120.5, 150.5 - top))[0]
    return cam, d, n, s, plane, v


def test_cut_elevation_is_the_median_of_its_posterior():
    """The posterior p(e) ~ tan(e) on (0, bound), integrated numerically: its CDF is 0.5 at the median
    and 0.25 / 0.75 at the quartiles the closed form arccos(cos(bound) ** q) gives (41 deg: 29.69,
    21.24, 35.93)."""
    from sunlit.lighting.sun.opening import cut_elevation_deg
    bound = 41.0
    e = np.linspace(0.0, np.radians(bound), 200001)
    cdf = np.cumsum(np.tan(e))
    cdf /= cdf[-1]
    for q, expected in ((0.5, 29.69), (0.25, 21.24), (0.75, 35.93)):
        got = cut_elevation_deg(bound, q)
        assert got == pytest.approx(expected, abs=0.01)
        assert np.interp(np.radians(got), e, cdf) == pytest.approx(q, abs=1e-3)
    assert cut_elevation_deg(bound, 1.0) == pytest.approx(bound) and cut_elevation_deg(bound, 1e-9) < 0.1


def test_a_patch_in_view_is_read_as_before():
    """The whole patch in view (its head's and sill's shadows seen): no end cut, and the same zenith as
    the window-height prior gives without the ends looked at."""
    depth, normal, shading, v, _ = window_room()
    inputs = _opening_inputs(depth, normal, shading)
    plain = opening_hypotheses(*inputs)[0]
    from sunlit.geometry.plane import surface_plane
    surf, rec = surface_plane(CAM, depth, floor_plane(depth, normal), normal)
    lit = sunlit_mask(shading, valid_geometry(depth, normal), region=rec).lit
    ended = opening_hypotheses(*inputs, lit=lit, receiver=rec)[0]
    assert not ended.cut and ended.ends.edge_fraction[0] > 0.9 and ended.ends.edge_fraction[1] > 0.9
    assert ended.zenith_deg == plain.zenith_deg
    np.testing.assert_array_equal(ended.direction, plain.direction)
    est = estimate_photo_sun(CAM, depth, normal, shading, floor_plane(depth, normal))[0]
    assert not est.opening.cut and angular_error_deg(est.direction, v) < 3.0 and est.confidence > 0.5


def test_a_patch_cut_by_the_frame_bounds_the_elevation_from_above():
    """The frame cuts the patch's far end (the top 100 rows gone): read as whole, the length seen gives
    an elevation more than 3 deg too high (the truth is 36.9); with the cut seen, the length seen (with
    the sunlit run past the edges' hull) gives the upper bound (41.1: the truth is below it), the
    estimate is the median under it (29.7 deg: not above the truth, 7 deg below), the azimuth's plane is
    the jamb edges' as before, the confidence at most 0.3 and the warning names --sun-dir."""
    from sunlit.lighting.sun.opening import CUT_CONFIDENCE, cut_elevation_deg
    cam, d, n, s, plane, v = _cropped(100)
    up = R_CW.T @ UP_W
    el_true = 90.0 - np.degrees(np.arccos(v @ up))                       # 36.9
    est = estimate_photo_sun(cam, d, n, s, plane)[0]
    op = est.opening
    assert op is not None and op.cut and op.ends.cut == (False, True)    # the far end, not the wall's
    bound = 90.0 - op.zenith_bound_deg
    assert bound > el_true + 3.0                                         # an upper bound, and 4 deg high
    # the plain reading (the length seen taken as the whole): above the truth
    plain = opening_hypotheses(*_opening_inputs(d, n, s, cam, plane))[0]
    assert 90.0 - plain.zenith_deg > el_true + 3.0
    el = 90.0 - np.degrees(np.arccos(est.direction @ up))
    assert el == pytest.approx(cut_elevation_deg(bound), abs=0.05)
    assert el_true - 8.0 < el <= el_true
    h_true, h_est = normalize(v - (v @ up) * up), normalize(est.direction - (est.direction @ up) * up)
    assert angular_error_deg(h_est, h_true) < 2.0
    assert est.confidence <= CUT_CONFIDENCE
    (warning,) = est.warnings()
    assert "runs out of view" in warning and "--sun-dir" in warning and f"at most {bound:.0f} deg" in warning


def _room_walls():
    """The room's walls as planes ``n . X = offset`` in camera space, normals into the room."""
    return [(R_CW.T @ np.array([1.0, 0, 0]), X_LEFT), (R_CW.T @ np.array([-1.0, 0, 0]), -X_RIGHT),
            (R_CW.T @ np.array([0, 0, -1.0]), -Z_BACK)]


def test_the_window_must_stand_in_its_wall_where_windows_do():
    """The two signs of the jamb family cast the same patch (with the family cue alone they tie); the
    wrong one puts the window in the left wall, 4-5 m from the patch, whose sill would then stand
    over 3 m above the floor (the sun 37 degrees high): the window cue gives it share 0 (term -3) and
    the true side (the right wall, a 0.8 m sill and 2.1 m head) wins."""
    from sunlit.lighting.sun.opening import SILL_MAX_M
    depth, normal, shading, v, _ = window_room()
    inputs = _opening_inputs(depth, normal, shading)
    tied = opening_hypotheses(*inputs, use=("family",), walls=_room_walls())
    assert tied[0].score == tied[1].score and {tied[0].sign, tied[1].sign} == {1, -1}
    hyps = opening_hypotheses(*inputs, use=("family", "window"), walls=_room_walls())
    assert angular_error_deg(hyps[0].direction, v) < 3.0
    assert hyps[0].window_share > 0.5 and hyps[0].window_term == 0.0       # plausible: no penalty
    flipped = next(h for h in hyps if h.jamb == hyps[0].jamb and h.sign != hyps[0].sign)
    assert angular_error_deg(flipped.direction, mirrored_azimuth(v, R_CW.T @ UP_W)) < 5.0
    assert flipped.window_share == 0.0 and flipped.window_term == -3.0
    # the reason: its sill, 4-5 m from the wall at the true elevation, is far above SILL_MAX_M
    up = R_CW.T @ UP_W
    assert 4.0 * np.tan(np.arcsin(v @ up)) > 2 * SILL_MAX_M


def test_window_fit_in_closed_form():
    """An uncut patch 2.252 m long across the wall (c = 1), its near end 1.559 m and far end 3.811 m
    from the wall: ``tan(e) = h / 2.252`` for the window heights h = 1.0, 1.025, ..., 1.6; the sill
    0.692 h is always plausible, the head 1.692 h reaches 1.8 m from h = 1.0638 on: 22 of the 25
    heights. A cut patch (near end cut, far end seen 2.3 m from the wall, elevation bound 40 deg):
    the head 2.3 tan(e) >= 1.8 m needs e >= 38.05 deg, whose posterior share (p(e) ~ tan e) is
    1 - ln cos 38.05 / ln cos 40 = 0.16."""
    from sunlit.lighting.sun.opening import window_fit
    assert window_fit(1.559, 3.811, (False, False), None, 1.0, 2.252) == pytest.approx(22 / 25)
    e_star = np.arctan(1.8 / 2.3)
    expected = 1 - np.log(np.cos(e_star)) / np.log(np.cos(np.radians(40.0)))
    assert window_fit(0.5, 2.3, (True, False), 40.0) == pytest.approx(expected, abs=0.01)
    # the same patch seen from the other wall (near end seen 2.3 m away, far end cut): the sill
    # 2.3 tan(e) <= 1.5 m holds for e <= 33.1 deg, share ln cos 33.1 / ln cos 40
    expected = np.log(np.cos(np.arctan(1.5 / 2.3))) / np.log(np.cos(np.radians(40.0)))
    assert window_fit(2.3, 3.7, (False, True), 40.0) == pytest.approx(expected, abs=0.01)
