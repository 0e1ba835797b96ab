"""Plane-induced homographies vs. projecting real 3D points; warp_image positions."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sunlit.errors import ParameterError
from sunlit.geometry.camera import K_from_fov
from sunlit.geometry.homography import (
    apply_homography,
    homography_from_projections,
    plane_induced_homography,
    warp_image,
)
from sunlit.geometry.plane import Plane


def _project(P, X):
    h = X @ P[:, :3].T + P[:, 3]
    return h[:, :2] / h[:, 2:3]


def _scene(seed):
    rng = np.random.default_rng(seed)
    K1 = K_from_fov(640, 480, 60.0)
    K2 = np.array([[500.0, 0.0, 300.0], [0.0, 510.0, 250.0], [0.0, 0.0, 1.0]])
    R = Rotation.from_rotvec(rng.normal(scale=0.2, size=3)).as_matrix()
    t = rng.normal(scale=0.5, size=3)
    plane = Plane(point=[0.0, 1.0, 5.0] + rng.normal(scale=0.3, size=3),
                  normal=[0.0, -1.0, -0.5] + rng.normal(scale=0.2, size=3))
    t1, t2 = plane.basis()
    ab = rng.uniform(-1.5, 1.5, size=(50, 2))
    X = plane.point + ab[:, :1] * t1 + ab[:, 1:] * t2
    return K1, K2, R, t, plane, X


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_plane_induced_homography_matches_projected_points(seed):
    K1, K2, R, t, plane, X = _scene(seed)
    x1 = _project(K1 @ np.hstack([np.eye(3), np.zeros((3, 1))]), X)
    x2 = _project(K2 @ np.hstack([R, t[:, None]]), X)
    H = plane_induced_homography(K1, K2, R, t, plane.normal, plane.d)
    np.testing.assert_allclose(apply_homography(H, x1), x2, atol=1e-8)
    # Scaling n and d together describes the same plane.
    H2 = plane_induced_homography(K1, K2, R, t, 3 * plane.normal, 3 * plane.d)
    np.testing.assert_allclose(H2, H, atol=1e-12)


def test_plane_induced_homography_rejects_plane_through_camera():
    with pytest.raises(ParameterError, match="d "):
        plane_induced_homography(np.eye(3), np.eye(3), np.eye(3), np.ones(3), [0, 0, 1], 0.0)


@pytest.mark.parametrize("seed", [0, 3])
def test_homography_from_projections_perspective_agrees(seed):
    K1, K2, R, t, plane, X = _scene(seed)
    P1 = K1 @ np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = K2 @ np.hstack([R, t[:, None]])
    H = homography_from_projections(P1, P2, plane)
    H_hz = plane_induced_homography(K1, K2, R, t, plane.normal, plane.d)
    np.testing.assert_allclose(H, H_hz / H_hz[2, 2], rtol=1e-9, atol=1e-9)
    H4 = homography_from_projections(P1, P2, np.r_[plane.normal, plane.d])
    np.testing.assert_allclose(H4, H, atol=1e-9)


def _sun_view(sun_dir, px_per_unit=40.0, offset=(100.0, 80.0)):
    """Orthographic projection along -sun_dir: rows (s e1, ox), (s e2, oy), (0,0,0,1)."""
    w = -np.asarray(sun_dir, float) / np.linalg.norm(sun_dir)
    e1 = np.cross([0.0, 1.0, 0.0], w)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(w, e1)
    return np.array([np.r_[px_per_unit * e1, offset[0]],
                     np.r_[px_per_unit * e2, offset[1]],
                     [0.0, 0.0, 0.0, 1.0]])


def test_homography_with_orthographic_view_both_ways():
    K1, _, _, _, plane, X = _scene(4)
    P_cam = K1 @ np.hstack([np.eye(3), np.zeros((3, 1))])
    P_sun = _sun_view([0.4, -0.8, 0.3])
    x_cam, x_sun = _project(P_cam, X), _project(P_sun, X)
    H_cam_to_sun = homography_from_projections(P_cam, P_sun, plane)
    np.testing.assert_allclose(apply_homography(H_cam_to_sun, x_cam), x_sun, atol=1e-8)
    H_sun_to_cam = homography_from_projections(P_sun, P_cam, plane)
    np.testing.assert_allclose(apply_homography(H_sun_to_cam, x_sun), x_cam, atol=1e-7)
    # An affine view of a plane seen by an affine view is affine: last row (0, 0, 1).
    P_sun2 = _sun_view([-0.2, -1.0, 0.1], 25.0, (10.0, 20.0))
    H_aff = homography_from_projections(P_sun, P_sun2, plane)
    np.testing.assert_allclose(H_aff[2], [0, 0, 1], atol=1e-12)


def test_homography_from_projections_edge_on_plane():
    P1 = np.hstack([np.eye(3), np.zeros((3, 1))])
    with pytest.raises(ParameterError, match="edge-on"):
        homography_from_projections(P1, P1, Plane(point=[0, 0, 2], normal=[1, 0, 0]))


def test_apply_homography_translation_and_projective():
    H = np.array([[2.0, 0.0, 3.0], [0.0, 2.0, -1.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(apply_homography(H, [[1.0, 2.0], [0.5, 0.5]]),
                               [[5.0, 3.0], [4.0, 0.0]])
    Hp = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.0, 1.0]])
    np.testing.assert_allclose(apply_homography(Hp, [2.0, 4.0]), [1.0, 2.0])


def _centroid(img):
    rows, cols = np.indices(img.shape[:2])
    w = img.sum() if img.ndim == 2 else img[..., 0].sum()
    img0 = img if img.ndim == 2 else img[..., 0]
    return np.array([((cols + 0.5) * img0).sum() / w, ((rows + 0.5) * img0).sum() / w])


@pytest.mark.parametrize("H", [
    np.array([[1.0, 0.0, 3.25], [0.0, 1.0, -1.5], [0.0, 0.0, 1.0]]),
    np.array([[1.0, 0.0, 0.4], [0.0, 1.0, 0.7], [0.0, 0.0, 1.0]]),
    np.array([[2.0, 0.0, 1.3], [0.0, 2.0, 2.6], [0.0, 0.0, 1.0]]),
])
def test_warp_image_moves_bright_pixel_where_homography_says(H):
    img = np.zeros((24, 32), np.float32)
    col, row = 10, 7
    img[row, col] = 1.0
    out = warp_image(img, H, 64, 48)
    assert out.dtype == np.float32 and out.shape == (48, 64)
    expected = apply_homography(H, [col + 0.5, row + 0.5])
    np.testing.assert_allclose(_centroid(out), expected, atol=0.05)


def test_warp_image_integer_shift_is_exact_and_identity_is_copy():
    rng = np.random.default_rng(0)
    img = rng.random((6, 9, 3)).astype(np.float32)
    np.testing.assert_array_equal(warp_image(img, np.eye(3), 9, 6), img)
    H = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])
    out = warp_image(img, H, 9, 6, interpolation="nearest", border=-1.0)
    np.testing.assert_array_equal(out[1:, 2:], img[:-1, :-2])
    assert np.all(out[0] == -1.0) and np.all(out[:, :2] == -1.0)


@pytest.mark.parametrize("channels", [1, 4, 7])
def test_warp_image_keeps_channels_and_dtype(channels):
    rng = np.random.default_rng(1)
    img = rng.random((10, 12, channels)).astype(np.float32)
    H = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    border = np.arange(channels, dtype=float) + 10.0
    out = warp_image(img, H, 12, 10, border=border)
    assert out.shape == (10, 12, channels) and out.dtype == np.float32
    np.testing.assert_allclose(out[:, 1:], img[:, :-1], atol=1e-6)
    np.testing.assert_allclose(out[:, 0], np.broadcast_to(border, (10, channels)))


def test_warp_image_bad_arguments():
    with pytest.raises(ParameterError, match="interpolation"):
        warp_image(np.zeros((4, 4)), np.eye(3), 4, 4, interpolation="area")
    with pytest.raises(ParameterError, match="border"):
        warp_image(np.zeros((4, 4, 3)), np.eye(3), 4, 4, border=[1.0, 2.0])


def test_sunlight_map_lands_on_the_camera_pixel_of_its_3d_point():
    """Sun view -> camera through the proxy plane: a lit texel lands where its 3D point projects."""
    K = K_from_fov(160, 120, 60.0)
    P_cam = K @ np.hstack([np.eye(3), np.zeros((3, 1))])
    plane = Plane(point=[0.0, 1.0, 4.0], normal=[0.0, -1.0, 0.0])
    P_sun = _sun_view([0.3, -1.0, 0.2], 2.0, (0.0, 0.0))  # texels magnified
    # Put the floor point (0.3, 1, 4) at sun-view (60.3, 58.8), lit texel (60, 58).
    P_sun[:2, 3] = [60.3, 58.8] - _project(P_sun, np.array([[0.3, 1.0, 4.0]]))[0]
    col, row = 60, 58
    X = _plane_point_seen_by(P_sun, plane, [col + 0.5, row + 0.5])
    x_cam = _project(P_cam, X[None])[0]
    assert 0 < x_cam[0] < 160 and 0 < x_cam[1] < 120
    sun_img = np.zeros((120, 120, 3), np.float32)
    sun_img[row, col] = [1.0, 2.0, 3.0]
    H = homography_from_projections(P_sun, P_cam, plane)
    cam_img = warp_image(sun_img, H, 160, 120)
    # The brightest camera pixel is the one containing the 3D point's projection ...
    peak_row, peak_col = np.unravel_index(np.argmax(cam_img[..., 0]), (120, 160))
    assert (peak_col, peak_row) == tuple(np.floor(x_cam).astype(int))
    # ... and every pixel is the bilinear sample of the sun view at H^-1(pixel centre).
    src = apply_homography(np.linalg.inv(H), _pixel_centres(160, 120)) - 0.5
    f = np.clip(1.0 - np.abs(src - [col, row]), 0.0, None).prod(axis=-1)  # bilinear tent
    # OpenCV rounds source positions to 1/32 px: error <= 3 * 2/64 ~ 0.09 here,
    # whereas a half-pixel convention slip would be ~1.5.
    np.testing.assert_allclose(cam_img, f[..., None] * [1.0, 2.0, 3.0], atol=0.1)


def _pixel_centres(width, height):
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    return np.stack([cols, rows], axis=-1)


def _plane_point_seen_by(P, plane, pixel):
    """Solve P X ~ (pixel, 1), n . X + d = 0 for the 3D point X (4 linear equations)."""
    x = np.r_[pixel, 1.0]
    A = np.vstack([P[:2, :3] - np.outer(x[:2], P[2, :3]), plane.normal])
    b = np.r_[-(P[:2, 3] - x[:2] * P[2, 3]), -plane.d]
    return np.linalg.solve(A[[0, 1, 2]], b[[0, 1, 2]])
