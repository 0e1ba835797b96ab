"""Object placement on the proxy plane (SPEC "Object insertion")."""
import numpy as np
import pytest

from sunlit.errors import ParameterError
from sunlit.geometry.placement import MESH_AXES, Placement, facing_direction, placement_matrix, rotation_about_axis

# A mesh box that is neither centred nor symmetric, so swapped axes show.
LO = np.array([-1.0, 0.5, -2.0])
HI = np.array([3.0, 2.5, 1.0])


def _apply(M, p):
    return np.asarray(p, float) @ M[:3, :3].T + M[:3, 3]


def _corners(lo, hi):
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def _floor_placement(**kw):
    # A floor below the camera (OpenCV y down): normal -y points up, towards the camera.
    args = dict(point=[0.6, 1.2, 4.0], normal=[0.0, -2.0, 0.0], height=0.8)
    args.update(kw)
    return Placement(**args)


def test_rotation_about_axis_closed_form():
    # 90 deg about +z maps x -> y (counter-clockwise seen from the tip of z).
    R = rotation_about_axis([0, 0, 3.0], np.pi / 2)
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    axis = np.array([0.2, -0.9, 0.4]) / np.linalg.norm([0.2, -0.9, 0.4])
    R = rotation_about_axis(axis, 0.7)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ axis, axis, atol=1e-12)
    assert np.trace(R) == pytest.approx(1 + 2 * np.cos(0.7))


@pytest.mark.parametrize("up_axis", ["y", "z"])
@pytest.mark.parametrize("rotate_deg", [0.0, 37.0])
def test_bottom_centre_top_and_frame(up_axis, rotate_deg):
    pl = _floor_placement(up_axis=up_axis, rotate_deg=rotate_deg)
    M = placement_matrix(LO, HI, pl)
    right_f, up_f, front_f = MESH_AXES[up_axis]
    centre = 0.5 * (LO + HI)
    bottom = centre.copy()
    bottom[np.argmax(np.abs(up_f))] = np.dot(LO, up_f)
    top = centre.copy()
    top[np.argmax(np.abs(up_f))] = np.dot(HI, up_f)
    np.testing.assert_allclose(_apply(M, bottom), pl.point, atol=1e-12)
    np.testing.assert_allclose(_apply(M, top), pl.point + 0.8 * np.array([0, -1, 0]), atol=1e-12)
    # Extent along the normal after placement is the height; the box sits on the plane.
    heights = (_apply(M, _corners(LO, HI)) - pl.point) @ pl.normal
    assert heights.min() == pytest.approx(0.0, abs=1e-12)
    assert heights.max() == pytest.approx(0.8)
    # 3x3 = s R with R a proper rotation, s = height / extent along up.
    s = 0.8 / np.dot(HI - LO, np.abs(up_f))
    R = M[:3, :3] / s
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ up_f, pl.normal, atol=1e-12)
    np.testing.assert_allclose(R @ front_f, facing_direction(pl), atol=1e-12)
    np.testing.assert_allclose(M[3], [0, 0, 0, 1])


def test_front_faces_camera_along_plane():
    pl = _floor_placement()
    f = facing_direction(pl)
    to_cam = -pl.point
    expected = np.array([to_cam[0], 0.0, to_cam[2]])   # to_cam with the normal (y) part removed
    np.testing.assert_allclose(f, expected / np.linalg.norm(expected), atol=1e-12)
    M = placement_matrix(LO, HI, pl)
    front_w = M[:3, :3] @ np.array([0, 0, 1.0])        # +Z front of a +Y-up mesh
    np.testing.assert_allclose(front_w / np.linalg.norm(front_w), f, atol=1e-12)


def test_z_up_front_is_minus_y():
    pl = _floor_placement(up_axis="z")
    M = placement_matrix(LO, HI, pl)
    A = M[:3, :3] / np.linalg.norm(M[:3, 0])
    np.testing.assert_allclose(A @ [0, -1.0, 0], facing_direction(pl), atol=1e-12)
    np.testing.assert_allclose(A @ [0, 0, 1.0], pl.normal, atol=1e-12)
    # Scale from the z extent (3), not y.
    assert np.linalg.norm(M[:3, 0]) == pytest.approx(0.8 / 3.0)


def test_rotate_counter_clockwise_seen_from_above():
    # Plane z = const with normal +z ("above" = looking down -z onto x right, y up).
    # The object at (-5, 0, 0) faces the camera at the origin: +x. Counter-clockwise
    # by 90 deg turns +x into +y (= normal x front).
    base = Placement(point=[-5.0, 0.0, 0.0], normal=[0, 0, 1.0], height=1.0)
    np.testing.assert_allclose(facing_direction(base), [1, 0, 0], atol=1e-12)
    turned = Placement(point=[-5.0, 0.0, 0.0], normal=[0, 0, 1.0], height=1.0, rotate_deg=90.0)
    np.testing.assert_allclose(facing_direction(turned), [0, 1, 0], atol=1e-12)
    # General plane: 90 deg gives n x f0, 180 deg gives -f0.
    pl0 = _floor_placement()
    f0 = facing_direction(pl0)
    f90 = facing_direction(_floor_placement(rotate_deg=90.0))
    np.testing.assert_allclose(f90, np.cross(pl0.normal, f0), atol=1e-12)
    np.testing.assert_allclose(facing_direction(_floor_placement(rotate_deg=180.0)), -f0, atol=1e-12)
    # The rotation leaves the bottom centre on the plane point.
    M = placement_matrix(LO, HI, _floor_placement(rotate_deg=90.0))
    np.testing.assert_allclose(_apply(M, [1.0, 0.5, -0.5]), pl0.point, atol=1e-12)


def test_camera_straight_above_and_camera_center():
    # Camera looking straight down the normal: facing falls back to the image's +y
    # (projected on the plane), still unit and in the plane.
    pl = Placement(point=[0, 0, 5.0], normal=[0, 0, -1.0], height=1.0)
    f = facing_direction(pl)
    np.testing.assert_allclose(f, [0, 1, 0], atol=1e-12)
    pl = Placement(point=[0, 2.0, 0], normal=[0, -1.0, 0], height=1.0)
    f = facing_direction(pl)
    assert np.linalg.norm(f) == pytest.approx(1.0)
    assert abs(f @ pl.normal) < 1e-12
    # A camera centre elsewhere (multi-view): face that centre.
    pl = Placement(point=[0, 1.0, 0], normal=[0, -1.0, 0], height=1.0, camera_center=[3.0, -2.0, 4.0])
    np.testing.assert_allclose(facing_direction(pl), [0.6, 0, 0.8], atol=1e-12)


@pytest.mark.parametrize("kw, match", [
    (dict(normal=[0, 0, 0]), "normal"),
    (dict(normal=[np.nan, 1, 0]), "normal"),
    (dict(height=0.0), "--height"),
    (dict(height=-1.0), "--height"),
    (dict(height=float("nan")), "--height"),
    (dict(up_axis="x"), "--up"),
])
def test_bad_placement_raises(kw, match):
    with pytest.raises(ParameterError, match=match):
        _floor_placement(**kw)


def test_flat_mesh_along_up_raises():
    with pytest.raises(ParameterError, match="--up"):
        placement_matrix([0, 1, 0], [1, 1, 1], _floor_placement())   # zero y extent


def test_changed_region_covers_the_box_and_its_shadow_closed_form():
    """A unit cube standing on the floor 5 units ahead: without a sun the
    region is the projected cube padded; with the sun 45 deg from the
    vertical, towards +x, the shadow's far corners (x + height) widen it
    to the left, by the cube's height."""
    from sunlit.geometry.camera import Camera
    from sunlit.geometry.placement import changed_region
    from sunlit.geometry.plane import Plane
    cam = Camera(K=[[100, 0, 100], [0, 100, 75], [0, 0, 1]], width=200, height=150)
    floor = Plane(point=[0.0, 1.0, 5.0], normal=[0.0, -1.0, 0.0])
    lo, hi = np.array([-0.5, 0.0, 4.5]), np.array([0.5, 1.0, 5.5])   # y down: the cube from the floor up
    C = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    uv = cam.project(C)
    size = max(np.ptp(uv[:, 0]), np.ptp(uv[:, 1]))
    pad = 0.5 * size + 8
    r = changed_region(cam, floor, C, None)
    assert r == (int(np.floor(uv[:, 0].min() - pad)), int(np.floor(uv[:, 1].min() - pad)),
                 int(np.ceil(uv[:, 0].max() + pad)), min(150, int(np.ceil(uv[:, 1].max() + pad))))
    v = np.array([1.0, -1.0, 0.0]) / np.sqrt(2)                    # up and to the right: shadows go left
    r2 = changed_region(cam, floor, C, v)
    shadow_far = np.array([[-0.5 - 1.0, 1.0, 4.5]])                 # the top-left-near corner's shadow
    assert r2[0] == int(np.floor(cam.project(shadow_far)[0, 0] - pad))
    assert r2[1:] == r[1:]
    assert changed_region(cam, floor, C, v, max_fraction=0.05) is None      # too much of the frame
    assert changed_region(cam, floor, C - [0, 0, 6.0], None) is None        # behind the camera
