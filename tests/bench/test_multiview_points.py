"""The multi-view benchmark's truth at the reconstructed points (``points_truth``): each point takes the
true lit/shadow of the pixel it projects to in the views of its track, a truth image smaller than the
photo read at the scaled pixel, the strict majority over the views that see it facing the sun."""
from types import SimpleNamespace

import numpy as np

from sunlit.bench.multiview_run import iou, points_truth
from sunlit.geometry.camera import Camera


def _view(tx):
    W2C = np.eye(4)
    W2C[0, 3] = tx
    return SimpleNamespace(name=f"v{tx}", camera=Camera(np.array([[100, 0, 32], [0, 100, 24], [0, 0, 1.0]]), 64, 48),
                           world_to_camera=W2C)


def test_points_take_the_majority_of_their_pixels_truth():
    # u = 100 x / 2 + 32 in view 0; view 1 is moved 0.2 along x: u + 10 px; its truth is at half size
    us = np.array([10.5, 50.5, 28.5, 5.5])
    P = np.stack([(us - 32) * 2 / 100, np.zeros(4), np.full(4, 2.0)], 1)
    vis = np.array([[1, 1], [1, 1], [1, 1], [1, 0]], bool)
    rec = SimpleNamespace(points=P, visibility=vis, views=[_view(0.0), _view(0.2)])
    cols0, cols1 = np.arange(64)[None].repeat(48, 0), np.arange(32)[None].repeat(24, 0)
    lit0, lit1 = cols0 < 32, cols1 < 16                  # the left half lit in both
    facing0 = np.ones((48, 64), bool)
    facing0[:, :8] = False                               # point 3 (u = 5.5) faces away in view 0, its only view
    alb0, alb1 = np.full((48, 64), 0.3), np.full((24, 32), 0.5)
    lit, seen, alb = points_truth(rec, [(lit0, facing0, alb0), (lit1, np.ones((24, 32), bool), alb1)])
    # point 0: lit at u 10.5 and at 20.5 (half size: column 10 < 16); point 1: shadow in both;
    # point 2: lit at 28.5 in view 0, shadow at 38.5 (column 19) in view 1: a tie is not a majority
    assert lit.tolist() == [True, False, False, False]
    assert seen.tolist() == [2, 2, 2, 0]
    assert alb.tolist() == [0.5, 0.5, 0.5, 0.3]


def test_iou_of_point_calls():
    a = np.array([1, 1, 0, 0, 1], bool)
    b = np.array([1, 0, 1, 0, 1], bool)
    assert iou(a, b) == 2 / 4
