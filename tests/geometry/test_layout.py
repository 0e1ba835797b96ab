"""Box layout: ray/face closed forms and the fit on an analytic room photo."""
import numpy as np
import pytest

from sunlit.geometry.layout import box_labels, estimate_layout, openings
from sunlit.geometry.vanishing import calibrate


def test_first_face_hit_closed_form():
    normals = np.array([[0, 1.0, 0], [0, -1.0, 0], [1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0], [0, 0, -1.0]])
    d = np.array([1.5, 1.0, 2.0, 2.0, 5.0, 1.0])
    rays = np.array([[0, 1.0, 1.0], [0, -0.1, 1.0], [1.0, 0, 0.1]])
    lab, t = box_labels(rays, normals, d)
    assert lab.tolist() == [0, 4, 2]            # floor, back wall, right wall
    assert t[0] == pytest.approx(1.5) and t[1] == pytest.approx(5.0) and t[2] == pytest.approx(2.0)


def test_layout_of_a_room_photo(box_room):
    cal = calibrate(box_room.image)
    lay = estimate_layout(cal, box_room.image, camera_height=1.5)
    floor_true, floor_est = box_room.labels == 0, lay.labels == 0
    assert (floor_true & floor_est).sum() / (floor_true | floor_est).sum() > 0.85
    m = (lay.depth > 0) & ~box_room.window
    assert np.median(np.abs(lay.depth[m] - box_room.depth[m]) / box_room.depth[m]) < 0.06
    # the window is an opening (unknown depth, as SPEC marks sky)
    hole = lay.labels < 0
    assert (hole & box_room.window).sum() / (hole | box_room.window).sum() > 0.8
    assert np.all(lay.depth[hole] == 0) and np.all(lay.normal[hole] == 0)
    # floor normals are the calibrated up and face the camera
    assert np.allclose(lay.normal[floor_est], cal.up, atol=1e-6)


def test_floor_kept_at_the_insertion_pixel(box_room):
    cal = calibrate(box_room.image)
    col, row = 160, 230
    lay = estimate_layout(cal, box_room.image, camera_height=1.5, floor_at=(col, row))
    assert lay.labels[row, col] == 0


def test_openings_need_a_much_brighter_patch():
    labels = np.full((40, 40), 4)
    img = np.full((40, 40, 3), 0.2, np.float32)
    img[10:20, 10:20] = 0.36                     # 1.8x: a brighter patch of wall, not an opening
    assert not openings(img, labels).any()
    img[10:20, 10:20] = 0.9                      # 4.5x: a window
    assert openings(img, labels)[12:18, 12:18].all()


def test_room_box_recovers_a_turned_room_from_its_depth_and_normals():
    """Depth and normals ray-cast from a box room turned 20 deg about the up
    axis: the fit finds the axes and the distances of the faces it sees."""
    from sunlit.geometry.camera import Camera
    from sunlit.geometry.layout import room_box
    cam = Camera(K=[[120, 0, 80], [0, 120, 60], [0, 0, 1]], width=160, height=120)
    tilt = np.radians(15.0)                                   # camera looks 15 deg down
    up = np.array([0.0, -np.cos(tilt), -np.sin(tilt)])
    yaw = np.radians(20.0)
    t1 = np.cross(up, [1.0, 0, 0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(up, t1)
    a = np.cos(yaw) * t1 + np.sin(yaw) * t2
    b = np.cross(up, a)
    normals = np.stack([-up, up, a, -a, b, -b])
    dist = np.array([1.5, 1.2, 2.0, 3.0, 4.0, 2.5])
    rays = cam.pixel_rays()
    lab, t = box_labels(rays.reshape(-1, 3), normals, dist)
    depth = (t * rays.reshape(-1, 3)[:, 2]).reshape(120, 160)
    normal = (-normals[lab]).reshape(120, 160, 3)
    floor_point = -1.5 * up
    box = room_box(cam, depth, normal, up, floor_point, push=0.0)
    U, A = box.axes[:, 0], box.axes[:, 1]
    assert abs(U @ up) > 1 - 1e-9
    # the wall axis up to the Manhattan symmetry (a, -a, b, -b)
    assert max(abs(A @ a), abs(A @ b)) > np.cos(np.radians(0.5))
    coords = {"floor": box.lo[0], "ceiling": box.hi[0]}
    assert coords["floor"] == pytest.approx(-1.5, abs=1e-9)
    seen = sorted(set(lab.tolist()))
    for k in seen:
        if k < 2:
            continue
        n = normals[k]
        j = 1 + int(np.argmax(np.abs(box.axes[:, 1:].T @ n)))
        s = float(box.axes[:, j] @ n)
        got = box.hi[j] if s > 0 else -box.lo[j]
        assert got == pytest.approx(dist[k], rel=0.01), (k, got, dist[k])
    assert np.all(box.lo < 0) and np.all(box.hi > 0)          # the camera inside


def test_seen_room_keeps_the_walls_the_view_sees_and_moves_the_rest_far():
    """A box room photographed 40 deg down: the floor and some walls seen,
    the ceiling and the walls behind the camera not. The fit bounds the
    unseen sides by the photo's frame (the floor's last row, the camera's
    margin); seen_room keeps every side whose wall the view shows at its true
    distance and moves the others ``far``. A side kept at the frame's extent
    (the fit's ~0.1-1 m) or a seen wall moved would fail."""
    from sunlit.geometry.camera import Camera
    from sunlit.geometry.layout import room_box, seen_room
    cam = Camera(K=[[120, 0, 80], [0, 120, 60], [0, 0, 1]], width=160, height=120)
    tilt = np.radians(40.0)
    up = np.array([0.0, -np.cos(tilt), -np.sin(tilt)])
    t1 = np.cross(up, [1.0, 0, 0])
    t1 /= np.linalg.norm(t1)
    a, b = t1, np.cross(up, t1)
    normals = np.stack([-up, up, a, -a, b, -b])          # floor, ceiling, then the walls
    dist = np.array([1.5, 1.2, 2.0, 3.0, 4.0, 2.5])
    rays = cam.pixel_rays().reshape(-1, 3)
    lab, t = box_labels(rays, normals, dist)
    depth = (t * rays[:, 2]).reshape(120, 160)
    normal = (-normals[lab]).reshape(120, 160, 3)
    box = room_box(cam, depth, normal, up, -1.5 * up)
    pts = (rays * t[:, None]).reshape(120, 160, 3)       # the backdrop: the view off the floor
    seen = set(lab.tolist()) - {0}
    assert 1 not in seen and len(seen) >= 1 and len(set(range(2, 6)) - seen) >= 2
    room = seen_room(box, pts, (lab != 0).reshape(120, 160), far=50.0)
    assert room.lo[0] == box.lo[0]                       # the floor stays
    assert room.hi[0] == 50.0                            # the ceiling is not seen
    for k in range(2, 6):
        n = normals[k]
        j = 1 + int(np.argmax(np.abs(box.axes[:, 1:].T @ n)))
        s = float(box.axes[:, j] @ n)
        got = room.hi[j] if s > 0 else -room.lo[j]
        if k in seen:
            assert got == pytest.approx(dist[k], rel=0.05), (k, got)   # the fit's push: 2% of the span
        else:
            fitted = box.hi[j] if s > 0 else -box.lo[j]
            assert fitted < 1.6 and got == 50.0, (k, fitted, got)   # the fit: the frame, not the wall
