"""The sunlight map read where each sun ray meets the real scene below the object (issue 32 item 4,
round 2): a block behind the object along the sun, checked against a numpy ray trace of the scene."""
import numpy as np

from sunlit.geometry.camera import Camera, K_from_fov
from sunlit.geometry.plane import Plane
from sunlit.lighting.sunlight_map import (
    build_sunlight_map,
    build_sunlight_map_at_receivers,
    receiver_sunlight,
)

W, H = 160, 120
CAM = Camera(K=K_from_fov(W, H, 60.0), width=W, height=H)
FLOOR_Y = 1.2                                   # camera space, y down: the floor 1.2 below the camera
FLOOR = Plane(point=[0.0, FLOOR_Y, 0.0], normal=[0.0, -1.0, 0.0])
SUN = np.array([0.0, -0.5, -1.0]) / np.linalg.norm([0.0, -0.5, -1.0])   # behind the camera, 26.6 deg up
E = 2.0                                         # the sun's shading on a surface facing it
BLOCK = (np.array([-0.6, FLOOR_Y - 0.5, 4.0]), np.array([0.6, FLOOR_Y, 4.6]))   # its face to the camera at z = 4
OBJ = (np.array([-0.15, FLOOR_Y - 0.3, 3.55]), np.array([0.15, FLOOR_Y, 3.85]))  # 0.15 before the face
# stripes of a window far towards the sun: constant along each sun ray, varying along the floor's normal as
# the sun sees it (so the fill of the plane-only map, which runs along that line, cannot guess them)
STRIPE_AXIS = FLOOR.normal - (FLOOR.normal @ SUN) * SUN
STRIPE_AXIS /= np.linalg.norm(STRIPE_AXIS)
PERIOD = 0.3


def _corners(box):
    lo, hi = box
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def _box_hit(o, d, box):
    """Ray-box slab test: (t_near, t_far, normal at t_near), t_near = inf where missed."""
    lo, hi = box
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = (lo - o) / d, (hi - o) / d
    t0, t1 = np.minimum(a, b), np.maximum(a, b)
    t0 = np.where(np.isnan(t0), -np.inf, t0)
    t1 = np.where(np.isnan(t1), np.inf, t1)
    near, far = t0.max(axis=-1), t1.min(axis=-1)
    axis = t0.argmax(axis=-1)
    normal = np.zeros(o.shape if o.shape == d.shape else d.shape)
    np.put_along_axis(normal, axis[..., None], -np.sign(np.take_along_axis(d, axis[..., None], -1)), -1)
    hit = (near <= far) & (far > 0)
    return np.where(hit, np.maximum(near, 0.0), np.inf), far, normal


def _window(X):
    return np.where(np.sin(2 * np.pi * (X @ STRIPE_AXIS) / PERIOD) > 0, 1.0, 0.15)


def _scene(block=True):
    """Depth, normals and the sun's direct shading of the floor (and the block) by ray tracing."""
    rays = CAM.pixel_rays()
    d = rays / rays[..., 2:3]                                        # z = 1: t is the z-depth
    o = np.zeros_like(d)
    t_floor = np.where(d[..., 1] > 0, FLOOR_Y / np.where(d[..., 1] > 0, d[..., 1], 1.0), np.inf)
    depth, normal = t_floor, np.broadcast_to(FLOOR.normal, d.shape).copy()
    if block:
        t_box, _, n_box = _box_hit(o, d, BLOCK)
        front = t_box < depth
        depth = np.where(front, t_box, depth)
        normal[front] = n_box[front]
    X = d * np.where(np.isfinite(depth), depth, 0.0)[..., None]     # no surface (above the horizon): 0
    vis = np.ones(depth.shape)
    if block:                                                        # the block's own shadow
        t_b, _, _ = _box_hit(X + 1e-6 * SUN, np.broadcast_to(SUN, X.shape), BLOCK)
        vis = np.where(np.isfinite(t_b), 0.0, 1.0)
    S = E * _window(X) * vis * np.clip(normal @ SUN, 0.0, None)
    return np.where(np.isfinite(depth), depth, 0.0), normal, np.repeat(S[..., None], 3, axis=2).astype(np.float32)


def _texel_rays(slm):
    w, h = slm.resolution
    jj, ii = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    x = (jj - 0.5 * w) * slm.size[0] / w
    y = -(ii - 0.5 * h) * slm.size[1] / h
    return slm.center + x[..., None] * slm.axis_x + y[..., None] * slm.axis_y


def test_receiver_sunlight_is_eq3_with_the_surfaces_own_normal():
    S = np.full((1, 3, 3), 0.6, np.float32)
    N = np.array([[[0.0, 0.0, -1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]])
    L = receiver_sunlight(S, N, SUN)
    np.testing.assert_allclose(L[0, 0], 0.6 / (1.0 / np.linalg.norm([0.5, 1.0])), rtol=1e-6)
    np.testing.assert_allclose(L[0, 1], 0.6 / (0.5 / np.linalg.norm([0.5, 1.0])), rtol=1e-6)
    assert np.all(np.isnan(L[0, 2]))                                # turned from the sun: unknown


def test_the_light_through_the_object_is_what_the_block_behind_it_receives():
    """Rays that pass the object and then meet the block's face before the floor carry the window's
    stripes as a numpy ray trace has them there; the plane-only map (the floor behind the face: hidden
    under the block, filled) does not."""
    depth, normal, S = _scene(block=True)
    corners = _corners(OBJ)
    slm, hit = build_sunlight_map_at_receivers(CAM, FLOOR, SUN, corners, S, depth, normal)
    old = build_sunlight_map(CAM, FLOOR, SUN, corners, S, depth=depth)
    T = _texel_rays(slm)
    flat = T.reshape(-1, 3)
    minus = np.broadcast_to(-SUN, flat.shape)
    t_obj, _, _ = _box_hit(flat, minus, OBJ)
    t_blk, _, n_blk = _box_hit(flat, minus, BLOCK)
    t_floor = ((flat - FLOOR.point) @ FLOOR.normal) / (FLOOR.normal @ SUN)
    # through the object, then the block's face (towards the camera, lit) before the floor
    onto_face = np.isfinite(t_obj) & (t_blk > t_obj) & (t_blk < t_floor) & (n_blk[:, 2] < -0.5)
    X = flat + np.where(np.isfinite(t_blk), t_blk, 0.0)[:, None] * minus
    phase = np.sin(2 * np.pi * (X @ STRIPE_AXIS) / PERIOD)
    away = np.abs(phase) > 0.35                                      # a camera pixel or more from an edge
    sel = (onto_face & away).reshape(slm.image.shape[:2])
    assert sel.sum() > 200
    truth = E * _window(X).reshape(sel.shape)                        # the sun the object gets there
    new_err = np.abs(slm.image[..., 0] - truth)[sel] / truth[sel]
    old_err = np.abs(old.image[..., 0] - truth)[sel] / truth[sel]
    assert np.mean(new_err < 0.05) > 0.97
    assert np.mean(old_err < 0.05) < 0.6                             # the test tells the two apart
    assert hit[sel].mean() > 0.97
    # the lit and the dark stripes are both there (not one value everywhere)
    assert np.ptp(truth[sel]) > 1.0


def test_without_a_surface_off_the_plane_the_map_is_the_papers():
    depth, normal, S = _scene(block=False)
    corners = _corners(OBJ)
    slm, hit = build_sunlight_map_at_receivers(CAM, FLOOR, SUN, corners, S, depth, normal)
    old = build_sunlight_map(CAM, FLOOR, SUN, corners, S, depth=depth)
    assert not hit.any()
    np.testing.assert_array_equal(slm.image, old.image)
