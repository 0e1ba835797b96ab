"""Calibration from vanishing points: closed forms on exact segments, and the
whole chain (LSD -> RANSAC -> Manhattan frame) on an analytic room photo."""
import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.geometry.camera import K_from_fov
from sunlit.geometry.directions import angular_error_deg
from sunlit.geometry.vanishing import Segments, calibrate, calibrate_segments, frame_vps, roll_deg, vp_residual_deg


def test_residual_is_zero_towards_the_point_and_ninety_across():
    segs = Segments(np.array([[0.0, 0.0], [0.0, 10.0]]), np.array([[10.0, 10.0], [10.0, 0.0]]))
    r = vp_residual_deg(segs, np.array([100.0, 100.0, 1.0]))
    assert r[0] == pytest.approx(0.0, abs=1e-4)
    assert r[1] == pytest.approx(90.0, abs=1e-6)
    # a point at infinity: the direction itself
    assert vp_residual_deg(segs, np.array([1.0, 1.0, 0.0]))[0] == pytest.approx(0.0, abs=1e-4)


def _box_segments(K, R, rng, n=40):
    """Exact projections of random 3D segments along the frame's three axes."""
    p0, p1 = [], []
    for k in range(3):
        for _ in range(n):
            c = rng.uniform([-3, -2, 2], [3, 2, 8])
            a, b = c - 0.4 * R[:, k], c + 0.4 * R[:, k]
            if a[2] < 0.5 or b[2] < 0.5:
                continue
            pa, pb = K @ a, K @ b
            p0.append(pa[:2] / pa[2])
            p1.append(pb[:2] / pb[2])
    return Segments(np.array(p0), np.array(p1))


def _frame(pitch, yaw, roll):
    from scipy.spatial.transform import Rotation
    base = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    return (Rotation.from_euler("z", roll, degrees=True) * Rotation.from_euler("x", -pitch, degrees=True)
            * Rotation.from_euler("y", yaw, degrees=True)).as_matrix() @ base


@pytest.mark.parametrize("fov,pitch,yaw,roll", [(60, -25, 20, 0), (45, -10, -35, 4), (75, -40, 5, -3)])
def test_exact_segments_give_the_focal_length_and_up(fov, pitch, yaw, roll):
    w, h = 640, 480
    K = K_from_fov(w, h, fov)
    R = _frame(pitch, yaw, roll)
    segs = _box_segments(K, R, np.random.default_rng(1))
    cal = calibrate_segments(segs, w, h)
    assert cal.camera.K[0, 0] == pytest.approx(K[0, 0], rel=0.005)
    assert angular_error_deg(cal.up, R[:, 2]) < 0.2
    assert roll_deg(cal.up) == pytest.approx(roll, abs=0.3)
    # the estimated vanishing points are the true ones (as lines through them)
    true_vps = frame_vps(K, R)
    for vp in cal.vanishing_points():
        assert min(angular_error_deg(vp, t) for t in np.vstack([true_vps, -true_vps])) < 0.5


@pytest.mark.parametrize("pitch", [-58, -50, -46, 20, 28])
@pytest.mark.parametrize("known_focal", [True, False])
def test_up_beyond_45_degrees_of_pitch(pitch, known_focal):
    """A camera pitched past 45 deg sees its forward horizontal axis more vertical in the image than its up;
    the up is still the frame's up axis from 60 deg down to 30 deg up (the pitch's prior), within 0.2 deg
    on exact segments, with the focal length known or found."""
    w, h = 640, 480
    K = K_from_fov(w, h, 60)
    R = _frame(pitch, 15, 2)
    cal = calibrate_segments(_box_segments(K, R, np.random.default_rng(3)), w, h, K=K if known_focal else None)
    assert angular_error_deg(cal.up, R[:, 2]) < 0.2
    assert abs(cal.rotation[:, cal.up_axis] @ cal.up) == pytest.approx(1.0)     # the up column, either sign


def test_known_focal_length_is_kept():
    w, h = 640, 480
    K = K_from_fov(w, h, 60)
    R = _frame(-20, 10, 0)
    cal = calibrate_segments(_box_segments(K, R, np.random.default_rng(2)), w, h, K=K, source="--fov")
    assert np.allclose(cal.camera.K, K)
    assert cal.focal_source == "--fov"
    assert angular_error_deg(cal.up, R[:, 2]) < 0.2


def test_rendered_room_photo(box_room):
    cal = calibrate(box_room.image)
    assert cal.focal_source == "vanishing points"
    assert cal.camera.K[0, 0] == pytest.approx(box_room.camera.K[0, 0], rel=0.03)
    assert angular_error_deg(cal.floor_normal, box_room.up) < 1.5
    # the horizon passes through the (finite) horizontal vanishing points
    hz = cal.horizon()
    for k in range(3):
        if k != cal.up_axis:
            vp = cal.vanishing_points()[k]
            assert abs(hz @ vp) / np.linalg.norm(vp[:2] if abs(vp[2]) < 1e-9 else vp / vp[2]) < 1e-6
    # the floor plane: camera_height below the camera along up
    plane = cal.floor_plane(1.5)
    assert plane.point @ cal.up == pytest.approx(-1.5)


def test_fov_flag_is_used(box_room):
    cal = calibrate(box_room.image, fov_deg=62.0)
    assert cal.camera.K[0, 0] == pytest.approx(box_room.camera.K[0, 0], rel=1e-9)
    assert angular_error_deg(cal.floor_normal, box_room.up) < 1.5


def test_blank_photo_says_what_is_missing():
    """No lines: the up direction is unknown, whatever the focal length - so
    the message does not ask for --fov (which would not help)."""
    img = np.full((120, 160, 3), 0.3, np.float32)
    for kw in ({}, {"fov_deg": 60.0}):
        with pytest.raises(ParameterError, match="too few for vanishing points") as exc:
            calibrate(img, **kw)
        assert "--fov" not in str(exc.value)
    with pytest.raises(ParameterError, match="--fov must be between"):
        calibrate(img, fov_deg=0.0)


def test_horizon_segment_of_a_level_and_a_rolled_camera():
    """A level camera's horizon is the row through the principal point; rolled by 10 degrees about
    the optical axis it tilts by tan(10 deg) across the image (closed form)."""
    from sunlit.geometry.camera import Camera
    from sunlit.geometry.vanishing import Calibration
    K = np.array([[200.0, 0, 160.5], [0, 200.0, 118.25], [0, 0, 1]])
    cam = Camera(K=K, width=320, height=240)
    level = Calibration(camera=cam, rotation=np.eye(3), up=np.array([0.0, -1.0, 0.0]), up_axis=1,
                        focal_source="test", segments=0, inliers=0, inlier_fraction=0.0)
    assert level.horizon_segment() == pytest.approx((0.0, 118.25, 320.0, 118.25))
    a = np.radians(10)
    rolled = Calibration(camera=cam, rotation=np.eye(3), up=np.array([np.sin(a), -np.cos(a), 0.0]), up_axis=1,
                         focal_source="test", segments=0, inliers=0, inlier_fraction=0.0)
    x0, y0, x1, y1 = rolled.horizon_segment()
    assert (y1 - y0) / (x1 - x0) == pytest.approx(np.tan(a), rel=1e-9)
    assert y0 + (160.5 - x0) * np.tan(a) == pytest.approx(118.25)          # through the principal point
    side = Calibration(camera=cam, rotation=np.eye(3), up=np.array([1.0, 0.0, 0.0]), up_axis=0,
                       focal_source="test", segments=0, inliers=0, inlier_fraction=0.0)
    assert side.horizon_segment() is None
