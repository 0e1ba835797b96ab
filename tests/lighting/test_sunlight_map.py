"""Sunlight-map steps (projective-shading §3.2.2): Eqs. 1 and 3, frame, warp."""
import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.geometry.plane import Plane, ray_plane_intersection
from sunlit.lighting.sunlight_map import (
    camera_view_sunlight,
    direct_shading,
    shadow_on_plane,
    sunlight_map_frame,
    warp_to_sun_view,
)
from sunlit.scene import SunlightMap

FLOOR = Plane(point=[0.0, 1.0, 0.0], normal=[0.0, -1.0, 0.0])      # 1 unit below the camera


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def test_direct_shading_eq1():
    S = np.array([[[0.5, 0.2, 1.0]]], np.float32)
    out = direct_shading(S, np.array([0.3, 0.3, 0.25]))
    np.testing.assert_allclose(out, [[[0.2, 0.0, 0.75]]], atol=1e-6)


def test_camera_view_sunlight_eq3():
    n = np.array([0.0, -1.0, 0.0])
    v = np.array([np.sqrt(0.75), -0.5, 0.0])        # 30 deg elevation: N.v = 0.5
    out = camera_view_sunlight(np.full((2, 3, 3), 0.4, np.float32), n, v)
    np.testing.assert_allclose(out, 0.8, atol=1e-6)
    assert out.dtype == np.float32
    for bad in ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.6, 0.8, 0.0]):   # grazing / below
        with pytest.raises(ParameterError, match="below the proxy plane"):
            camera_view_sunlight(np.ones((1, 1, 3)), n, np.array(bad))


@pytest.mark.parametrize("elev_deg", [15.0, 40.0, 75.0])
def test_shadow_on_plane_distance(elev_deg):
    e = np.radians(elev_deg)
    az = np.radians(25.0)
    # Towards the sun: up is -y; horizontal azimuth in the x-z plane.
    v = np.array([np.cos(e) * np.cos(az), -np.sin(e), np.cos(e) * np.sin(az)])
    h = 0.7
    P = np.array([0.3, 1.0 - h, 4.0])
    S = shadow_on_plane(P, FLOOR, v)
    assert FLOOR.signed_distance(S) == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(S - (P + h * np.array([0, 1.0, 0]))) == pytest.approx(h / np.tan(e))
    # The shadow lies away from the sun, along the sun ray through P.
    np.testing.assert_allclose(np.cross(S - P, v), 0.0, atol=1e-12)
    assert (P - S) @ v > 0
    # Points on the plane are their own shadow; works on arrays of points.
    pts = np.array([[1.0, 1.0, 3.0], [0.0, 0.0, 5.0]])
    out = shadow_on_plane(pts, FLOOR, v)
    np.testing.assert_allclose(out[0], pts[0], atol=1e-12)
    assert out.shape == (2, 3)


def _box_corners(centre_bottom, half=0.2, height=0.5):
    c = np.asarray(centre_bottom, float)
    return np.array([c + [dx, -dy, dz] for dx in (-half, half) for dy in (0.0, height)
                     for dz in (-half, half)])


def test_sunlight_map_frame_covers_object_and_shadow():
    cam = Camera(K=K_from_fov(64, 48, 60.0), width=64, height=48)
    v = _unit([0.4, -0.6, 0.3])
    corners = _box_corners([0.2, 1.0, 4.0])
    center, ax, size, (w, h) = sunlight_map_frame(FLOOR, v, corners, cam, bounce_radius=0.0)
    m = SunlightMap(image=np.zeros((h, w, 3)), direction=v, center=center, axis_x=ax, size=size)
    pts = np.concatenate([corners, shadow_on_plane(corners, FLOOR, v)])
    P = m.projection_matrix()
    px = pts @ P[:2, :3].T + P[:2, 3]
    assert px[:, 0].min() > 0 and px[:, 0].max() < w
    assert px[:, 1].min() > 0 and px[:, 1].max() < h
    # 25% margin each side: the points span the middle 1/1.5 of the map.
    np.testing.assert_allclose([px[:, 0].min(), px[:, 0].max()], [w / 6, 5 * w / 6], atol=1e-3)
    np.testing.assert_allclose([px[:, 1].min(), px[:, 1].max()], [h / 6, 5 * h / 6], atol=1e-3)
    # Perpendicular to v, twice the bounding radius above the object's centre.
    assert abs(ax @ v) < 1e-12
    centroid = corners.mean(axis=0)
    radius = np.linalg.norm(corners - centroid, axis=1).max()
    assert (center - centroid) @ v == pytest.approx(2 * radius)
    # Pixels half the camera's footprint at the object's depth.
    pixel = centroid[2] / cam.K[0, 0] / 2.0
    assert w == int(np.ceil(size[0] / pixel)) and h == int(np.ceil(size[1] / pixel))


def test_sunlight_map_frame_covers_the_plane_around_the_object():
    """With bounce_radius r, the plane within r bounding radii of the object's
    foot is lit too (it reflects sunlight onto the object)."""
    cam = Camera(K=K_from_fov(64, 48, 60.0), width=64, height=48)
    v = _unit([0.4, -0.6, 0.3])
    corners = _box_corners([0.2, 1.0, 4.0])
    center, ax, size, (w, h) = sunlight_map_frame(FLOOR, v, corners, cam, bounce_radius=4.0)
    m = SunlightMap(image=np.zeros((h, w, 3)), direction=v, center=center, axis_x=ax, size=size)
    c = corners.mean(axis=0)
    radius = np.linalg.norm(corners - c, axis=1).max()
    foot = c - ((c - FLOOR.point) @ FLOOR.normal) * FLOOR.normal
    a = np.linspace(0, 2 * np.pi, 50)
    ring = foot + 3.9 * radius * np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], axis=1)
    P = m.projection_matrix()
    px = ring @ P[:2, :3].T + P[:2, 3]
    assert px[:, 0].min() > 0 and px[:, 0].max() < w and px[:, 1].min() > 0 and px[:, 1].max() < h


# --------------------------------------------------------------------- warp
CAM = Camera(K=K_from_fov(64, 48, 60.0), width=64, height=48)
# A plane tilted towards the camera so that every pixel ray hits it.
TILTED = Plane(point=[0.0, 1.0, 4.0], normal=[0.0, -1.0, -1.0])
SUN = _unit([0.3, -1.0, -0.2])
A_LIN = np.array([[0.30, 0.10, -0.20], [-0.15, 0.25, 0.05], [0.05, -0.10, 0.40]])  # rows: R, G, B
B_LIN = np.array([1.0, 2.0, 1.5])


def _camera_floor_points():
    _, X = ray_plane_intersection(np.zeros(3), CAM.pixel_rays(), TILTED)
    assert np.all(np.isfinite(X))
    return X


def _sun_pixel_floor_points(m):
    """The plane point under each sun-map pixel centre, along -v (inverse of
    projection_matrix, then shadow_on_plane)."""
    w, h = m.resolution
    cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    Q = (m.center + ((cols - w / 2) * m.size[0] / w)[..., None] * m.axis_x
         - ((rows - h / 2) * m.size[1] / h)[..., None] * m.axis_y)
    return shadow_on_plane(Q, TILTED, m.direction)


def _frame():
    corners = _box_corners(TILTED.point, half=0.25, height=0.4)
    return sunlight_map_frame(TILTED, SUN, corners, CAM, bounce_radius=0.0)


def test_warp_to_sun_view_carries_plane_function():
    X = _camera_floor_points()
    L_cam = (X @ A_LIN.T + B_LIN).astype(np.float32)
    frame = _frame()
    m = warp_to_sun_view(L_cam, CAM, TILTED, SUN, frame)
    center, ax, size, (w, h) = frame
    assert m.image.shape == (h, w, 3)
    np.testing.assert_allclose(m.center, center)
    np.testing.assert_allclose(m.direction, SUN, atol=1e-12)
    Xs = _sun_pixel_floor_points(m)
    expected = Xs @ A_LIN.T + B_LIN
    # Only sun pixels whose plane point is seen well inside the photo.
    uv = CAM.project(Xs)
    inside = (uv[..., 0] > 1.5) & (uv[..., 0] < CAM.width - 1.5) & \
             (uv[..., 1] > 1.5) & (uv[..., 1] < CAM.height - 1.5)
    assert inside.mean() > 0.5
    err = np.abs(m.image - expected)[inside]
    # Linear interpolation of a function linear on the plane (perspective makes it
    # slightly non-linear in the image): tiny error against a range of ~1 unit.
    assert err.max() < 5e-3
    # A wrong frame (e.g. rows not flipped) would be off by the function's variation.
    assert np.ptp(expected[inside][:, 0]) > 0.3


def test_warp_fills_unknown_from_known():
    X = _camera_floor_points()
    frame = _frame()
    known = np.ones((CAM.height, CAM.width), bool)
    known[:, :32] = False                          # left half of the photo is not the plane
    L_cam = np.where(known[..., None], np.full((CAM.height, CAM.width, 3), 2.0),
                     1000.0).astype(np.float32)
    m = warp_to_sun_view(L_cam, CAM, TILTED, SUN, frame, known_cam=known)
    # Unknown pixels (and sun pixels outside the photo) take a known value: 2 everywhere.
    np.testing.assert_allclose(m.image, 2.0, atol=1e-5)
    # Without the mask the 1000s leak in.
    assert warp_to_sun_view(L_cam, CAM, TILTED, SUN, frame).image.max() > 100
    # Linear function on the known part: the known sun pixels still hold it; filled
    # ones take the value of a known pixel (within the known values' range).
    L_cam = (X @ A_LIN.T + B_LIN).astype(np.float32)
    m = warp_to_sun_view(np.where(known[..., None], L_cam, 1000.0), CAM, TILTED, SUN, frame,
                         known_cam=known)
    Xs = _sun_pixel_floor_points(m)
    uv = CAM.project(Xs)
    good = (uv[..., 0] > 33.5) & (uv[..., 0] < CAM.width - 1.5) & \
           (uv[..., 1] > 1.5) & (uv[..., 1] < CAM.height - 1.5)
    assert good.any() and (~good).any()
    assert np.abs(m.image - (Xs @ A_LIN.T + B_LIN))[good].max() < 5e-3
    lo = L_cam[known].min(axis=0) - 1e-3
    hi = L_cam[known].max(axis=0) + 1e-3
    assert np.all((m.image >= lo) & (m.image <= hi))
    # The fill: a sun pixel is known where its plane point is seen at
    # 32 < u < 64, 0 < v < 48 (bilinear weight of the known pixels > 0.5). Known
    # edge); every other one copies a known value (where from:
    # test_warp_fill_continues_the_shadows_of_upright_edges).
    known_sun = (uv[..., 0] > 32.0) & (uv[..., 0] < 64.0) & (uv[..., 1] > 0.0) & (uv[..., 1] < 48.0)
    f_sun = Xs @ A_LIN.T + B_LIN
    assert np.abs(m.image - f_sun)[known_sun].max() < 0.03
    values = m.image[known_sun]
    lo_v, hi_v = values.min(axis=0) - 1e-6, values.max(axis=0) + 1e-6
    assert np.all((m.image >= lo_v) & (m.image <= hi_v))
    # ... and is far from the function there (the fill is a copy, not extrapolation).
    assert np.abs(m.image - f_sun)[~known_sun].max() > 0.1


def test_warp_fill_continues_the_shadows_of_upright_edges():
    """Shadows of edges along the plane normal (upright mullions on a floor)
    are stripes running along v's projection on the plane; the sun-view
    pixels the photo does not show continue them (closed form: the stripe
    value of each pixel's own plane point)."""
    X = _camera_floor_points()
    n = TILTED.normal / np.linalg.norm(TILTED.normal)
    along = SUN - (SUN @ n) * n                                  # shadows of upright edges run along this
    across = np.cross(n, along / np.linalg.norm(along))
    stripe = lambda P: 1.0 + (np.floor((P @ across) / 0.25) % 2)  # 0.25-unit stripes: 1 or 2
    known = np.ones((CAM.height, CAM.width), bool)
    known[:, :30] = False                                        # the photo's left part is not the plane
    L_cam = np.repeat(stripe(X)[..., None], 3, axis=2).astype(np.float32)
    frame = _frame()
    m = warp_to_sun_view(np.where(known[..., None], L_cam, 1000.0), CAM, TILTED, SUN, frame, known_cam=known)
    Xs = _sun_pixel_floor_points(m)
    uv = CAM.project(Xs)
    truth = stripe(Xs)
    unknown = ~((uv[..., 0] > 30) & (uv[..., 0] < CAM.width) & (uv[..., 1] > 0) & (uv[..., 1] < CAM.height))
    inner = np.abs(((Xs @ across) / 0.25) % 1.0 - 0.5) < 0.3     # away from stripe edges
    # pixels whose line along the stripes crosses the known part of the photo
    span = Xs[~unknown] @ across
    crosses = ((Xs @ across) > span.min() + 0.05) & ((Xs @ across) < span.max() - 0.05)
    sel = unknown & inner & crosses
    assert sel.sum() > 30
    assert np.mean(np.abs(m.image[..., 0][sel] - truth[sel]) < 1e-4) > 0.95


def test_warp_no_known_pixel_raises():
    with pytest.raises(ParameterError, match="not visible"):
        warp_to_sun_view(np.ones((48, 64, 3), np.float32), CAM, TILTED, SUN, _frame(),
                         known_cam=np.zeros((48, 64), bool))


@pytest.mark.parametrize("angle_deg", [90.0, 30.0, -60.0])
def test_fill_along_continues_stripes_that_run_along_the_direction(angle_deg):
    """Stripes constant along ``direction``: a pixel the known disc does not
    cover takes the stripe value its line carries; the nearest-pixel fill
    would not."""
    from sunlit.lighting.sunlight_map import _fill_unknown, fill_along
    h, w = 120, 160
    d = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    rows, cols = np.mgrid[0:h, 0:w] + 0.5
    across = cols * -d[1] + rows * d[0]                     # coordinate across the stripes
    truth = (np.floor(across / 10.0) % 2).astype(np.float32)[..., None].repeat(3, axis=2)
    known = (cols - 80) ** 2 + (rows - 60) ** 2 < 45 ** 2
    filled = fill_along(np.where(known[..., None], truth, 0), known, d)
    assert np.array_equal(filled[known], truth[known])
    # unknown pixels whose line crosses the disc well inside a stripe (not at a stripe edge)
    centre_across = 80 * -d[1] + 60 * d[0]
    crosses = np.abs(across - centre_across) < 40
    inside_stripe = np.abs((across % 10.0) - 5.0) < 3.5
    sel = ~known & crosses & inside_stripe
    assert sel.sum() > 1000
    assert np.mean(filled[sel, 0] == truth[sel, 0]) > 0.98
    nearest = _fill_unknown(np.where(known[..., None], truth, 0), known)
    assert np.mean(nearest[sel, 0] == truth[sel, 0]) < 0.8   # what the old fill gave
