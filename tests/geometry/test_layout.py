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
