"""The depth map's triangulation shared by the receivers and the near field (sunlit.geometry.depth_mesh)."""
import numpy as np

from sunlit.geometry.camera import Camera
from sunlit.geometry.depth_mesh import depth_map_triangles

W, H, F = 12, 10, 100.0
CAM = Camera(K=[[F, 0, W / 2], [0, F, H / 2], [0, 0, 1]], width=W, height=H)


def _plane_points(normal, point, cam=CAM):
    """The depth map of the plane through ``point`` with ``normal``, back-projected (ray-plane, numpy)."""
    rays = cam.pixel_rays()
    t = (np.asarray(point) @ normal) / (rays @ normal)
    return rays * t[..., None]


def test_two_triangles_per_block_facing_the_camera_split_top_left_to_bottom_right():
    P = _plane_points(np.array([0.0, 0.0, -1.0]), [0.0, 0.0, 3.0])
    V, T, pix, mask = depth_map_triangles(P, np.ones((H, W), bool))
    assert len(T) == 2 * (H - 1) * (W - 1) and len(V) == H * W and mask.all()
    p = V[T]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(np.sum(n * p.mean(axis=1), axis=1) < 0)          # counter-clockwise as the camera sees it
    # the first block: (0,0), (0,1), (1,1) and (0,0), (1,1), (1,0) in (col, row): its diagonal
    one, two = ({tuple(pix[i]) for i in T[k]} for k in (0, (H - 1) * (W - 1)))
    assert one & two == {(0, 0), (1, 1)} and one | two == {(0, 0), (1, 0), (0, 1), (1, 1)}


def test_a_surface_seen_edge_on_is_left_out_and_a_depth_step_breaks_it():
    """A plane whose normal is about 87 deg from every pixel's ray (|cos| < 0.06 < min_cos, closed
    form) gives no triangle though its depth changes by less than max_jump per pixel; with the test
    off it is all there. A 10 % step between two fronto-parallel planes breaks the mesh at the step."""
    narrow = Camera(K=[[1000.0, 0, W / 2], [0, 1000.0, H / 2], [0, 0, 1]], width=W, height=H)
    a = np.radians(87.0)
    n = np.array([0.0, np.sin(a), -np.cos(a)])
    P = _plane_points(n, [0.0, 0.0, 3.0], narrow)
    cos = np.abs(narrow.pixel_rays() @ n)
    assert cos.max() < 0.06
    z = P[..., 2]
    assert np.abs(np.diff(z, axis=0) / z[1:]).max() < 0.05
    assert len(depth_map_triangles(P, np.ones((H, W), bool))[1]) == 0
    assert len(depth_map_triangles(P, np.ones((H, W), bool), min_cos=0.0)[1]) == 2 * (H - 1) * (W - 1)
    step = _plane_points(np.array([0.0, 0.0, -1.0]), [0.0, 0.0, 3.0])
    step[H // 2:] *= 1.1
    T = depth_map_triangles(step, np.ones((H, W), bool))[1]
    assert len(T) == 2 * (H - 2) * (W - 1)                          # the row of blocks across the step is gone
