"""The shadow's length under a low sun (issue 32 item 3): a floor with a box on it, drawn in closed
form (ray-plane and ray-box intersections; the box's shadow is where the ray towards the sun meets the
box), lit by a sun 20 degrees high. From an initial sun 4 degrees too high or too low the refinement
finds the elevation within 1 degree; where the shadow's far end is not in view the estimate stays as
it was; the penumbra's length on the plane in closed form."""
import numpy as np
import pytest

from sunlit.geometry.camera import Camera
from sunlit.geometry.directions import angular_error_deg, normalize
from sunlit.lighting.sun.estimate import estimate_sun
from sunlit.lighting.sun.evidence import gather_evidence
from sunlit.lighting.sun.regions import SunlitRegions
from sunlit.lighting.sun.result import SunResult
from sunlit.lighting.sun.shadow_length import (
    ELEVATION_RANGE_DEG,
    candidate_suns,
    elevation_azimuth_frame,
    penumbra_length_m,
    refine_estimate,
    refine_shadow_length,
)

W, H, F = 240, 180, 170.0
CAM = Camera(K=np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1.0]]), width=W, height=H)
PITCH = np.radians(30.0)
# world: x right, y down, z forward (the unpitched camera's axes), the floor 1.6 m below the camera
R_CW = np.stack([[1.0, 0, 0], [0, np.cos(PITCH), -np.sin(PITCH)], [0, np.sin(PITCH), np.cos(PITCH)]], axis=1)
FLOOR_Y = 1.6
Z_BACK = 9.0                # the back wall: an opening (unknown depth) the sun comes in through
UP_W = np.array([0.0, -1.0, 0.0])
ELEV = np.radians(20.0)


def sun_w(elev=ELEV, azim_deg=20.0):
    """Towards the sun, world: ``elev`` above the floor, azimuth from +z (forward) towards +x."""
    a = np.radians(azim_deg)
    return normalize(np.cos(elev) * np.array([np.sin(a), 0.0, np.cos(a)]) + np.sin(elev) * UP_W)


def _box_hit(o, d, lo, hi):
    """Slab test: the entry t of rays o + t d (..., 3) into the axis-aligned box [lo, hi] (inf on a miss)
    and the entry face's outward normal."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
    tmin = np.where(np.isnan(tmin), -np.inf, tmin)
    tmax = np.where(np.isnan(tmax), np.inf, tmax)
    t_in, t_out = tmin.max(axis=-1), tmax.min(axis=-1)
    hit = (t_in <= t_out) & (t_out > 1e-6)
    axis = tmin.argmax(axis=-1)
    nrm = np.zeros(o.shape[:-1] + (3,)) if np.ndim(o) == np.ndim(d) else np.zeros(d.shape)
    sign = -np.sign(np.take_along_axis(d, axis[..., None], axis=-1)[..., 0])
    np.put_along_axis(nrm, axis[..., None], sign[..., None], axis=-1)
    return np.where(hit & (t_in > 1e-6), t_in, np.where(hit, 0.0, np.inf)), nrm


def box_scene(v_w, centre=(0.5, 4.5), size=(0.8, 0.5, 0.8)):
    """Depth, normals, shading (ambient 0.1 + n . v where the sun is seen), the floor's pixels and the
    sun, camera space, for the floor, the back wall's opening (unknown depth) and a box of ``size``
    (x, height, z) standing on the floor at ``centre`` (x, z)."""
    sx, sh, sz = size
    lo = np.array([centre[0] - sx / 2, FLOOR_Y - sh, centre[1] - sz / 2])
    hi = np.array([centre[0] + sx / 2, FLOOR_Y, centre[1] + sz / 2])
    rays_w = CAM.pixel_rays() @ R_CW.T
    with np.errstate(divide="ignore"):
        t_floor = np.where(rays_w[..., 1] > 0, FLOOR_Y / rays_w[..., 1], np.inf)
        t_wall = np.where(rays_w[..., 2] > 0, Z_BACK / rays_w[..., 2], np.inf)
    on_wall = t_wall < t_floor
    t_floor = np.minimum(t_floor, t_wall)
    t_box, n_box = _box_hit(np.zeros(3), rays_w, lo, hi)
    on_box = t_box < t_floor
    t = np.where(on_box, t_box, t_floor)
    pts = rays_w * t[..., None]
    n_w = np.where(on_box[..., None], n_box, np.where(on_wall[..., None], np.array([0.0, 0.0, -1.0]), UP_W))
    # the sun is seen from a floor point when its ray towards the sun misses the box
    t_sun, _ = _box_hit(pts + 1e-4 * n_w, np.broadcast_to(v_w, pts.shape), lo, hi)
    seen = np.where(on_box | on_wall, n_w @ v_w > 0, ~np.isfinite(t_sun))
    shading = 0.1 + np.where(seen, np.maximum(n_w @ v_w, 0.0), 0.0)
    finite = np.isfinite(t)
    depth = np.where(finite & ~on_wall, (pts @ R_CW)[..., 2], 0.0).astype(np.float32)
    normal = (n_w @ R_CW).astype(np.float32)
    floor = finite & ~on_box & ~on_wall
    return depth, normal, np.repeat(shading[..., None], 3, axis=2).astype(np.float32), floor, R_CW.T @ v_w


def regions_of(shading, floor):
    lit = (shading[..., 0] > 0.2) & floor
    return SunlitRegions(lit=lit, shadow=floor & ~lit, threshold=0.2, contrast=3.0)


def elevation_deg(v):
    return float(np.degrees(np.arcsin(np.clip(normalize(v) @ (R_CW.T @ UP_W), -1, 1))))


def test_candidates_keep_the_azimuth_and_step_the_elevation():
    n = R_CW.T @ UP_W
    v = R_CW.T @ sun_w()
    dirs, de, da = candidate_suns(v, n)
    e0, h, _ = elevation_azimuth_frame(v, n)
    assert np.degrees(e0) == pytest.approx(20.0, abs=1e-9)
    k = np.nonzero((da == 0) & np.isclose(de, -4.0))[0][0]
    assert elevation_deg(dirs[k]) == pytest.approx(16.0, abs=1e-9)
    assert angular_error_deg(dirs[k], v) == pytest.approx(4.0, abs=1e-9)    # along the meridian only
    k = np.nonzero((de == 0) & (da == 2.0))[0][0]
    # 2 degrees of azimuth at 20 degrees' elevation: acos(cos^2 e cos 2deg + sin^2 e)
    want = np.degrees(np.arccos(np.cos(ELEV) ** 2 * np.cos(np.radians(2.0)) + np.sin(ELEV) ** 2))
    assert angular_error_deg(dirs[k], v) == pytest.approx(want, abs=1e-9)


def test_penumbra_length_on_the_plane():
    # an edge 0.6 m above the floor, sun 20 degrees high: the ray meets it after 0.6 / sin 20 m, and the
    # 0.53-degree cone lands spread along the shadow over d theta / sin e = 0.6 theta / sin^2 e
    d = 0.6 / np.sin(ELEV)
    assert penumbra_length_m(d, ELEV) == pytest.approx(0.6 * np.radians(0.53) / np.sin(ELEV) ** 2, rel=1e-12)


@pytest.mark.parametrize("off_deg", [4.0, -4.0])
def test_low_sun_elevation_from_the_box_shadow_far_end(off_deg):
    v_w = sun_w()
    depth, normal, shading, floor, v = box_scene(v_w)
    n = R_CW.T @ UP_W
    regions = regions_of(shading, floor)
    assert regions.lit.sum() > 1000 and regions.shadow.sum() > 300      # the box's whole shadow is in view
    v0 = R_CW.T @ sun_w(ELEV + np.radians(off_deg))
    assert angular_error_deg(v0, v) == pytest.approx(abs(off_deg), abs=1e-6)
    r = refine_shadow_length(CAM, depth, normal, shading, regions, floor, n, v0)
    assert r.refined, r.note
    assert elevation_deg(r.direction) == pytest.approx(20.0, abs=1.0)
    assert angular_error_deg(r.direction, v) < 1.2
    assert r.disagreements[1] < r.disagreements[0]


def test_no_far_end_in_view_leaves_the_estimate():
    # the box close to the camera: its shadow runs out of the bottom of the image, so no candidate's
    # far end is seen, and the shadow's sides say nothing of the elevation
    v_w = sun_w()
    depth, normal, shading, floor, v = box_scene(v_w, centre=(0.0, 2.2), size=(0.6, 1.2, 0.6))
    n = R_CW.T @ UP_W
    regions = regions_of(shading, floor)
    assert regions.shadow[-1].any()                                     # the shadow leaves the image
    v0 = R_CW.T @ sun_w(ELEV + np.radians(4.0))
    r = refine_shadow_length(CAM, depth, normal, shading, regions, floor, n, v0)
    assert not r.refined, r.note
    np.testing.assert_array_equal(r.direction, normalize(v0))


def test_a_window_patch_without_occluders_in_view_leaves_the_estimate():
    # a lit strip cast through an opening out of view, nothing in view to cast it: no far end to match
    v_w = sun_w()
    depth, normal, shading, floor, v = box_scene(v_w, centre=(30.0, 4.5))    # the box far out of view
    rows, cols = np.mgrid[0:H, 0:W]
    lit = floor & (np.abs(cols - 0.6 * rows - 40) < 30)
    regions = SunlitRegions(lit=lit, shadow=floor & ~lit, threshold=0.2, contrast=3.0)
    shading = np.where(lit[..., None], shading, 0.1).astype(np.float32)
    v0 = R_CW.T @ sun_w(ELEV + np.radians(4.0))
    r = refine_shadow_length(CAM, depth, normal, shading, regions, floor, R_CW.T @ UP_W, v0)
    assert not r.refined and r.samples < 15, r.note
    np.testing.assert_array_equal(r.direction, normalize(v0))
    assert ELEVATION_RANGE_DEG > 4.0          # the range holds the 4-degree error the tests start from


def test_refined_estimate_carries_the_record_and_the_irradiance():
    # the driver's estimate from an estimator 4 degrees too high, then the step: the record says what it
    # did, and the sun's irradiance follows the new direction. The shading's sunlit minus shadowed step is
    # n . v = sin 20 deg (E / pi = 1), so the irradiance read with a sun at elevation e is pi sin 20 / sin e:
    # pi (the truth) within 5% after, 2.64 (16% low) with the 24-degree sun
    depth, normal, shading, floor, v = box_scene(sun_w())
    ev = gather_evidence(CAM, depth, normal, shading, R_CW.T @ UP_W, receiver=floor, regions=regions_of(shading, floor))
    v0 = R_CW.T @ sun_w(ELEV + np.radians(4.0))
    est = estimate_sun(ev, (lambda _: SunResult(v0, "4 degrees too high"),), refine=False, checks=())
    assert est.irradiance[0] == pytest.approx(np.pi * np.sin(ELEV) / np.sin(ELEV + np.radians(4.0)), rel=0.02)
    out = refine_estimate(est)
    assert out.record()["sun_shadow_length"]["refined"] is True
    assert angular_error_deg(out.direction, v) < 1.2
    assert out.irradiance[0] == pytest.approx(np.pi, rel=0.05)
    assert out.confidence == est.confidence and out.initial_source == est.initial_source
