"""Screen-space marching against a scene whose answer is known in closed form:
a wall at z = 4 facing the camera with a square hole (depth unknown there)."""
import numpy as np

from sunlit.geometry.camera import Camera
from sunlit.geometry.screen_space import DepthField

W = H = 64
K = np.array([[32.0, 0, 32], [0, 32.0, 32], [0, 0, 1]])


def wall_with_hole():
    depth = np.full((H, W), 4.0, np.float32)
    depth[24:40, 24:40] = 0.0          # hole: x, y in [-1, 1) at z = 4
    return Camera(K=K, width=W, height=H), depth


def test_rays_through_the_hole_escape_and_others_are_blocked():
    cam, depth = wall_with_hole()
    field = DepthField(cam, depth, max_width=64)
    origin = np.array([0.0, 0.0, 2.0])
    # targets on the wall plane: inside the hole, and on the wall
    targets = np.array([[0.0, 0.0, 4.0], [0.5, -0.5, 4.0], [2.5, 0.0, 4.0], [0.0, 2.5, 4.0]])
    dirs = targets - origin
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    blocked, escaped, t_hit, col, row = field.march(origin[None], dirs, 8.0, n_steps=200)
    assert list(blocked) == [False, False, True, True]
    assert list(escaped) == [True, True, False, False]
    # the hit distance is where the ray meets the wall (within one step of 8/200^1.5-spaced steps)
    expected = np.linalg.norm(targets[2:] - origin, axis=1)
    assert np.all(np.abs(t_hit[2:] - expected) < 0.15)
    # the pixel it was blocked at is the projection of the wall point
    px = cam.project(targets[2:])
    assert np.all(np.abs(col[2:] - px[:, 0]) <= 2) and np.all(np.abs(row[2:] - px[:, 1]) <= 2)


def test_rays_leaving_the_image_are_neither_blocked_nor_seen_to_escape():
    cam, depth = wall_with_hole()
    field = DepthField(cam, depth, max_width=64)
    # below the hole, moving sideways in front of the wall until it leaves the frame
    blocked, escaped, *_ = field.march(np.array([[0.0, 1.5, 2.0]]), np.array([[1.0, 0.0, 0.0]]), 8.0)
    assert not blocked[0] and not escaped[0]


def test_downscaling_keeps_a_pole_and_the_hole():
    cam = Camera(K=K, width=W, height=H)
    depth = np.full((H, W), 10.0, np.float32)
    depth[:, 30:34] = 2.0              # a 4-px pole at z = 2 in front of a far wall
    field = DepthField(cam, depth, max_width=32)
    assert field.z.shape == (32, 32)
    assert np.isclose(field.z.min(axis=0), 2.0).sum() >= 1
    origin = np.array([-0.5, 0.0, 2.04])  # 4 cm behind the pole's front face: inside its 6 cm shell
    blocked, *_ = field.march(origin[None], np.array([[1.0, 0.0, 0.0]]), 1.0, n_steps=64)
    assert blocked[0]                 # it crosses the pole (x = 0 at z = 2)
    cam2, hole = wall_with_hole()
    field = DepthField(cam2, hole, max_width=32)
    assert field.open.sum() == (16 // 2) ** 2     # the 16 x 16 hole is 8 x 8, not smaller


def test_a_ray_ends_the_same_whatever_else_is_marched():
    """The live rays are compacted as others end: each ray's outcome must not depend on the batch
    (here a room-like depth map with an opening, many rays, and subsets of them marched alone)."""
    cam, depth = wall_with_hole()
    rows = np.arange(H)[:, None] + 0.5
    depth = np.where(rows > 44, 4.0 * 20 / (rows - 32.0), depth).astype(np.float32)     # a floor in front
    field = DepthField(cam, depth, max_width=64)
    rng = np.random.default_rng(1)
    origins = np.stack([rng.uniform(-1.5, 1.5, 600), rng.uniform(-0.5, 1.4, 600), rng.uniform(1.5, 3.5, 600)], 1)
    dirs = rng.normal(size=(600, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dist = rng.uniform(2.0, 9.0, 600)
    full = field.march(origins, dirs, dist, n_steps=40)
    ended = full[0] | full[1]
    assert 50 < ended.sum() < 550 and full[0].any() and full[1].any()   # the batch mixes every outcome
    for sub in (np.arange(0, 600, 7), rng.choice(600, 40, replace=False), np.array([int(np.flatnonzero(ended)[0])])):
        part = field.march(origins[sub], dirs[sub], dist[sub], n_steps=40)
        for a, b in zip(full, part):
            assert np.array_equal(a[sub], b)
