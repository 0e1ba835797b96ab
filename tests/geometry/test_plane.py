"""Planes, ray-plane intersection and the proxy plane from depth + normals."""
import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.geometry.plane import (
    Plane,
    plane_depth_map,
    plane_from_depth_normal,
    plane_receiver_mask,
    ray_plane_intersection,
    receiver_pixels,
)


def test_plane_normalises_and_offsets():
    p = Plane(point=[0.0, 2.0, 0.0], normal=[0.0, -3.0, 0.0])
    np.testing.assert_allclose(p.normal, [0, -1, 0])
    assert p.d == pytest.approx(2.0)
    np.testing.assert_allclose(p.signed_distance([[0, 0, 0], [5, 2, 7], [1, 3, 1]]),
                               [2.0, 0.0, -1.0])
    with pytest.raises(ParameterError, match="normal"):
        Plane(point=[0, 0, 0], normal=[0, 0, 0])


@pytest.mark.parametrize("normal", [[0, 0, 1], [1, 0, 0], [0, -1, 0], [0.3, -0.8, 0.2]])
def test_basis_is_right_handed_orthonormal(normal):
    p = Plane(point=np.zeros(3), normal=normal)
    t1, t2 = p.basis()
    B = np.stack([t1, t2, p.normal])
    np.testing.assert_allclose(B @ B.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.cross(t1, t2), p.normal, atol=1e-12)


def test_ray_plane_intersection_known_rays():
    plane = Plane(point=[0, 0, 5], normal=[0, 0, 1])
    origins = np.zeros((4, 3))
    dirs = np.array([[1.0, 2.0, 5.0],     # hits at t=1
                     [0.0, 0.0, 0.5],     # hits at t=10
                     [1.0, 0.0, 0.0],     # parallel
                     [0.0, 0.0, -1.0]])   # plane behind
    t, pts = ray_plane_intersection(origins, dirs, plane)
    np.testing.assert_allclose(t[:2], [1.0, 10.0])
    np.testing.assert_allclose(pts[:2], [[1, 2, 5], [0, 0, 5]])
    assert np.isnan(t[2]) and np.isnan(t[3])
    assert np.all(np.isnan(pts[2:]))


def test_ray_plane_intersection_offset_origin_broadcast():
    plane = Plane(point=[0, 1.5, 0], normal=[0, -1, 0])  # floor, y down
    t, pts = ray_plane_intersection(np.array([0.0, -1.0, 0.0]),
                                    np.array([[0.0, 1.0, 1.0], [0.0, 0.5, 2.0]]), plane)
    np.testing.assert_allclose(t, [2.5, 5.0])
    np.testing.assert_allclose(pts[:, 1], 1.5)


def _synthetic_plane_scene(normal_sign=1.0):
    cam = Camera(K=K_from_fov(80, 60, 70.0), width=80, height=60)
    n_true = np.array([0.1, -1.0, -0.3])
    n_true /= np.linalg.norm(n_true)
    p_true = np.array([0.2, 1.5, 4.0])
    d_true = -n_true @ p_true
    r = cam.unproject(cam.pixel_grid(), np.ones((60, 80)))     # rays with z = 1
    with np.errstate(divide="ignore"):
        depth = -d_true / (r @ n_true)
    depth[~(depth > 0)] = 0.0                                  # no hit: unknown
    normals = np.broadcast_to(normal_sign * n_true, (60, 80, 3)).copy()
    return cam, depth, normals, n_true, d_true


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_plane_from_depth_normal_recovers_plane(sign):
    cam, depth, normals, n_true, d_true = _synthetic_plane_scene(sign)
    col, row = 41, 50
    assert depth[row, col] > 0
    plane = plane_from_depth_normal(cam, depth, normals, col, row)
    np.testing.assert_allclose(plane.normal, n_true, atol=1e-12)  # faces the camera
    assert plane.normal @ plane.point < 0
    assert plane.d == pytest.approx(d_true)
    np.testing.assert_allclose(cam.project(plane.point), [col + 0.5, row + 0.5])
    # Every other valid pixel of the depth map lies on the recovered plane.
    pts = cam.points_from_depth(depth)[depth > 0]
    np.testing.assert_allclose(plane.signed_distance(pts), 0.0, atol=1e-9)


def test_plane_from_depth_normal_errors():
    cam, depth, normals, _, _ = _synthetic_plane_scene()
    with pytest.raises(ParameterError, match="outside"):
        plane_from_depth_normal(cam, depth, normals, 80, 10)
    with pytest.raises(ParameterError, match="depth"):
        plane_from_depth_normal(cam, depth, normals, 40, 0)    # sky: depth 0
    depth[30, 40] = np.nan
    with pytest.raises(ParameterError, match="depth"):
        plane_from_depth_normal(cam, depth, normals, 40, 30)


def test_plane_receiver_mask():
    plane_z = np.full((1, 5), 4.0, np.float32)
    depth = np.array([[4.0, 4.1, 3.0, 0.0, np.nan]], np.float32)   # 4.1 is within 3%
    np.testing.assert_allclose(plane_receiver_mask(depth, plane_z), [[1, 1, 0, 1, 1]])
    assert plane_receiver_mask(None, plane_z) is None
    # Plane not hit by the ray (inf): a known depth there is not the plane.
    np.testing.assert_allclose(plane_receiver_mask(np.array([[2.0]]), np.array([[np.inf]])), [[0]])


def test_plane_depth_map_and_receiver_pixels():
    """A floor y = 1 below a pinhole camera: the plane's depth along the ray
    through pixel centre (c + 0.5, r + 0.5) is F / (r + 0.5 - cy) (closed form),
    and only known depths agreeing with it are receiver pixels."""
    K = np.array([[10.0, 0, 4.0], [0, 10.0, 3.0], [0, 0, 1]])
    cam = Camera(K=K, width=8, height=6)
    floor = Plane(point=[0, 1.0, 0], normal=[0, -1.0, 0])
    z = plane_depth_map(cam, floor)
    rows = np.arange(6) + 0.5 - 3.0
    expect = np.where(rows > 0, 10.0 / np.where(rows > 0, rows, 1), np.inf)
    np.testing.assert_allclose(z, np.repeat(expect[:, None], 8, axis=1).astype(np.float32), rtol=1e-6)
    depth = np.where(np.isfinite(z), z, 0.0).astype(np.float32)
    depth[5, 0] *= 1.5                      # a surface above the floor there
    rec = receiver_pixels(cam, depth, floor)
    assert rec[3:, 1:].all() and not rec[5, 0] and not rec[:3].any()
    assert receiver_pixels(cam, None, floor) is None


def _tilted_plane_maps(cam, n, p0):
    rays = cam.pixel_rays()                               # through the pixel centres, z = 1
    t = float(n @ p0) / (rays @ n)
    depth = (t * rays[..., 2]).astype(np.float32)
    normal = np.broadcast_to(n, depth.shape + (3,)).astype(np.float32).copy()
    return depth, normal


def test_plane_at_a_fractional_pixel_is_the_exact_ray_point():
    """SPEC: --at c,r is the continuous coordinate (c + 0.5, r + 0.5); the
    plane point is where that exact ray meets the surface (closed form for a
    tilted plane), also with a depth edge on a neighbouring pixel."""
    from sunlit.geometry.plane import plane_at
    cam = Camera(K=np.array([[50.0, 0, 32], [0, 50.0, 24], [0, 0, 1]]), width=64, height=48)
    n = np.array([0.2, -1.0, -0.3]) / np.linalg.norm([0.2, -1.0, -0.3])
    p0 = np.array([0.0, 1.0, 4.0])
    depth, normal = _tilted_plane_maps(cam, n, p0)
    for at in ([20.3, 30.7], [41.9, 40.05], [10.5, 35.5]):
        ray = cam.rays(np.array([at]))[0]
        expect = ray * float(n @ p0) / float(ray @ n)
        plane, point = plane_at(cam, depth, normal, at)
        np.testing.assert_allclose(point, expect, rtol=1e-6)
        np.testing.assert_allclose(plane.normal, n, atol=1e-6)
    # a box edge right of the pixel: other depth and normal there, the plane does not move
    d2, n2 = depth.copy(), normal.copy()
    d2[:, 21:] *= 0.7
    n2[:, 21:] = [0.0, 0.0, -1.0]
    _, point = plane_at(cam, d2, n2, [20.9, 30.7])
    ray = cam.rays(np.array([[20.9, 30.7]]))[0]
    np.testing.assert_allclose(point, ray * float(n @ p0) / float(ray @ n), rtol=1e-6)
    # at a pixel centre: the pixel's own plane and point, unchanged
    plane, point = plane_at(cam, depth, normal, [12.5, 40.5])
    ref = plane_from_depth_normal(cam, depth, normal, 12, 40)
    np.testing.assert_array_equal(point, ref.point)
    np.testing.assert_array_equal(plane.normal, ref.normal)


def _ground_and_pillar(ss=8):
    """A camera 1.6 m above a ground plane (camera y down: the ground is y = 1.6), tilted 10 degrees
    down, and a pillar face (z = 6, x < 0.02: its edge inside a pixel) in front of it. Depth at the
    pixel centres (what a renderer's z pass holds), normals averaged over ss x ss sub-pixel samples
    (a filtered normal pass)."""
    W, H, f = 96, 72, 80.0
    cam = Camera(K=np.array([[f, 0, W / 2], [0, f, H / 2], [0, 0, 1.0]]), width=W, height=H)
    t = np.radians(-10)
    R = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])   # camera -> level frame
    n_ground, n_pillar = R.T @ [0, -1.0, 0], R.T @ [0, 0, -1.0]

    def trace(u, v):
        d = np.stack([(u - W / 2) / f, (v - H / 2) / f, np.ones_like(u)], -1) @ R.T   # level frame
        lam_g = np.where(d[..., 1] > 0, 1.6 / np.where(d[..., 1] > 0, d[..., 1], 1), np.inf)
        lam_p = 6.0 / d[..., 2]
        on_p = (d[..., 0] * lam_p < 0.02) & (d[..., 1] * lam_p < 1.6)
        lam = np.where(on_p & (lam_p < lam_g), lam_p, lam_g)
        z_cam = lam * (d @ R)[..., 2]
        n = np.where((on_p & (lam_p < lam_g))[..., None], n_pillar, n_ground)
        return np.where(np.isfinite(lam), z_cam, 0.0), n
    u, v = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    depth, _ = trace(u, v)
    o = (np.arange(ss) + 0.5) / ss - 0.5
    normal = np.mean([trace(u + a, v + b)[1] for a in o for b in o], axis=0)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return cam, depth, normal, n_ground, n_pillar


def test_plane_at_a_silhouette_takes_the_surface_normal_not_the_filtered_mix():
    from sunlit.geometry.plane import plane_at
    cam, depth, normal, n_ground, n_pillar = _ground_and_pillar()
    row = 30
    cols = np.nonzero(np.abs(normal[row] @ n_ground) < np.cos(np.radians(3)))[0]
    edge = [c for c in cols if abs(normal[row, c] @ n_pillar) < np.cos(np.radians(3))]
    ground_side = [c for c in edge if abs(depth[row, c] - depth[row, -1]) < 0.05 * depth[row, -1]]
    assert ground_side                                          # a pixel on the ground with a mixed normal
    c = ground_side[0]
    assert np.degrees(np.arccos(abs(normal[row, c] @ n_ground))) > 5
    pl, p = plane_at(cam, depth, normal, (c + 0.5, row + 0.5))
    assert pl.normal @ n_ground > np.cos(np.radians(0.5))
    np.testing.assert_allclose(p, cam.unproject(np.array([c + 0.5, row + 0.5]), depth[row, c]), atol=1e-9)
    # away from the silhouette, on the ground near and far (grazing, ~50 m), the pixel's own normal
    for cc, rr in ((80, 30), (80, 24), (10, 70)):
        np.testing.assert_allclose(plane_at(cam, depth, normal, (cc + 0.5, rr + 0.5))[0].normal, normal[rr, cc],
                                   atol=1e-12)
    # the depth-edge test: 1/z is affine on a plane, so the ground is no edge even where it grazes
    from sunlit.geometry.plane import _depth_edge
    w = np.where(depth > 0, 1 / np.where(depth > 0, depth, 1), 0)
    e = _depth_edge(w, 0.02)
    assert not e[24:-1, 60:-1].any() and e[30, c]


@pytest.mark.parametrize("normal", [[0.0, -1.0, -0.3], [0.2, -0.9, 0.1], [0.0, 0.0, -1.0], [0.0, 1.0, 0.4]])
def test_z_up_frame_puts_the_ground_at_z0_and_the_camera_above_it(normal):
    from sunlit.geometry.plane import z_up_frame
    plane = Plane(point=[0.3, 1.2, 4.0], normal=normal)
    M = z_up_frame(plane)
    R = M[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    t1, t2 = plane.basis()
    ground = plane.point + np.outer([2.0, -1.0, 0.5], t1) + np.outer([1.0, 3.0, -2.0], t2)
    assert np.allclose((ground @ R.T + M[:3, 3])[:, 2], 0.0)
    assert np.allclose(M[:3, 3] - (-R @ plane.point), 0.0) and np.allclose(R @ plane.point + M[:3, 3], 0.0)
    cam = M[:3, 3]                                   # the camera centre (the origin) in the world
    assert cam[2] == pytest.approx(abs(plane.signed_distance(np.zeros(3))))
    forward = R @ [0.0, 0.0, 1.0]
    if abs(forward[2]) < 0.999:                      # the view along the ground is +Y
        assert forward[0] == pytest.approx(0.0, abs=1e-12) and forward[1] > 0
    else:                                            # looking straight down: up in the photo is +Y
        assert (R @ [0.0, -1.0, 0.0])[1] > 0.99
