"""The envmap's calibration to the shadowed plane scales only the directions the photo does not show
(sunlit.lighting.envmap.from_photo.calibrate_unseen_to_shadow; issue 32 item 5): closed forms and a
box room whose true envmap is known."""
import numpy as np
import pytest

from sunlit.geometry.camera import Camera
from sunlit.lighting.envmap.equirect import equirect_directions
from sunlit.lighting.envmap.from_photo import (
    calibrate_to_shadow,
    calibrate_unseen_to_shadow,
    envmap_from_photo,
    split_seen,
)
from sunlit.lighting.envmap.irradiance import shading_from_envmap

UP = np.array([0.0, -1.0, 0.0])          # camera space: y down
SIDE = np.array([1.0, 0.0, 0.0])


def _hemispheres(lower, upper, w=64, h=32):
    """Radiance ``upper`` above the horizon (rows 0 .. h/2 - 1), ``lower`` below; seen = the lower half."""
    env = np.zeros((h, w, 3), np.float32)
    env[: h // 2], env[h // 2:] = upper, lower
    seen = np.zeros((h, w), bool)
    seen[h // 2:] = True
    return env, seen


def test_the_seen_half_keeps_the_photos_radiance_and_the_unseen_half_takes_the_rest():
    """Seen floor 0.2 (what the photo shows), unseen sky 0.6 but guessed 0.1. The plane's (up normal)
    shading is the upper half's radiance, 0.6 (S = L_u (1 + n.up) / 2 + L_s (1 - n.up) / 2). Scaling the
    unseen half alone gives f = 6, the map exactly the truth: a vertical surface 0.4, the underside 0.2.
    The whole map scaled by the same 6 would light a vertical surface 0.9 and the underside 1.2."""
    truth, seen = _hemispheres(0.2, 0.6)
    guess, _ = _hemispheres(0.2, 0.1)
    target = shading_from_envmap(truth, UP[None])[0]
    np.testing.assert_allclose(target, 0.6, rtol=0.01)
    env, f, part = calibrate_unseen_to_shadow(guess, seen, UP, target)
    assert part == "unseen directions"
    np.testing.assert_allclose(f, 6.0, rtol=0.01)
    s = shading_from_envmap(env, np.stack([UP, SIDE, -UP]))
    np.testing.assert_allclose(s[:, 0], [0.6, 0.4, 0.2], rtol=0.015)    # the 1-px blur at the horizon
    whole, f_whole = calibrate_to_shadow(guess, UP, target)
    np.testing.assert_allclose(f_whole, 0.6 / 0.1, rtol=0.01)
    np.testing.assert_allclose(shading_from_envmap(whole, np.stack([SIDE, -UP]))[:, 0], [0.9, 1.2], rtol=0.02)


def test_split_seen_adds_up_and_a_seen_part_past_the_target_scales_the_whole_map():
    """The two parts sum to the smoothed map; where the seen directions alone already give more than
    the target (a horizontal plane sees half the seen 0.2 floor: 0.1 from it alone, more than the
    target 0.05: not the photo's units), the whole map is scaled as before, to the target."""
    import cv2
    guess, seen = _hemispheres(0.2, 0.1)
    a, b = split_seen(guess, seen)
    np.testing.assert_allclose(a + b, cv2.GaussianBlur(guess, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT),
                               atol=1e-6)
    n = np.array([0.0, 0.0, 1.0])                    # horizontal: half upper, half lower
    env, f, part = calibrate_unseen_to_shadow(guess, seen, n, np.full(3, 0.05))
    assert part == "whole map"
    np.testing.assert_allclose(f, 0.05 / 0.15, rtol=0.02)
    np.testing.assert_allclose(shading_from_envmap(env, n[None])[0], 0.05, rtol=0.01)


# --- a box room: camera 1.6 m above the floor, pitched 25 deg down; the ceiling and the wall behind
# the camera are not in view ---------------------------------------------------------------------
W, H, F = 96, 72, 70.0
CAM = Camera(K=np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1.0]]), width=W, height=H)
PITCH = np.radians(25.0)
R_CW = np.stack([[1.0, 0, 0], [0, np.cos(PITCH), -np.sin(PITCH)], [0, np.sin(PITCH), np.cos(PITCH)]], axis=1)
# world: y down, z forward; faces (axis, offset, inward normal, radiance)
FACES = [(1, 1.6, (0, -1.0, 0), 0.2),      # floor
         (1, -1.1, (0, 1.0, 0), 1.5),      # ceiling (unseen, lit by the sun's patch: brighter than the walls)
         (0, -2.0, (1.0, 0, 0), 0.5), (0, 2.0, (-1.0, 0, 0), 0.5),
         (2, 5.0, (0, 0, -1.0), 0.5), (2, -1.5, (0, 0, 1.0), 0.5)]


def _cast(origin_w, dirs_w):
    """(t, radiance, inward normal) of the box face each world ray from ``origin_w`` meets first."""
    t_best = np.full(dirs_w.shape[:-1], np.inf)
    rad = np.zeros(dirs_w.shape[:-1])
    nrm = np.zeros(dirs_w.shape)
    for axis, off, n, L in FACES:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (off - origin_w[axis]) / dirs_w[..., axis]
        t = np.where(t > 1e-9, t, np.inf)
        closer = t < t_best
        t_best, rad = np.where(closer, t, t_best), np.where(closer, L, rad)
        nrm[closer] = n
    return t_best, rad, nrm


def test_a_box_room_envmap_lights_the_objects_sides_as_the_true_one():
    """The photo shows the floor and three walls; the ceiling (1.5, lit by a sunlit patch) and the
    wall behind the camera are out of view and the box fills them with the seen walls' 0.5. The target
    is the true envmap's plane shading. Scaling the unseen directions only, a vertical surface facing
    the camera's way (it sees the seen far wall and floor) gets its true shading within 8% (0.500
    against 0.469); the whole map scaled (factor 2.0) overestimates it by over 40% (0.719: the seen
    walls and floor multiplied by the ceiling's factor). The surface facing the unseen wall behind the
    camera is too bright either way (+39% / +55%): the box gives that wall the ceiling's factor too,
    the fill's shape, which no calibration of its level fixes."""
    rays_c = CAM.pixel_rays()
    t, rad, n_w = _cast(np.zeros(3), rays_c @ R_CW.T)
    depth = (t * rays_c[..., 2]).astype(np.float32)
    normal = (n_w @ R_CW).astype(np.float32)
    img = np.repeat(rad[..., None], 3, axis=2).astype(np.float32)
    floor = normal @ (R_CW.T @ np.array([0, -1.0, 0])) > 0.9
    col, row = W // 2, int(H * 0.8)
    assert floor[row, col]
    point = CAM.unproject(np.array([[col + 0.5, row + 0.5]]), depth[row, col])[0]
    up = R_CW.T @ np.array([0, -1.0, 0])
    # the true envmap at the insertion point (rays start where reproject_photo starts them)
    origin_c = point + up * (0.01 * point[2] + 0.01)
    dirs_c = equirect_directions(64, 32)
    _, true_rad, _ = _cast(R_CW @ origin_c, dirs_c @ R_CW.T)
    truth = np.repeat(true_rad[..., None], 3, axis=2).astype(np.float32)
    target = shading_from_envmap(truth, up[None])[0]
    shading = np.broadcast_to(target, img.shape).astype(np.float32)
    kw = dict(shading=shading, shadow=floor, at=(col, row), normal=normal)
    env, info = envmap_from_photo(CAM, depth, img, point, up, **kw)
    old, info_old = envmap_from_photo(CAM, depth, img, point, up, seen_absolute=False, **kw)
    assert info["calibration_of"] == "unseen directions" and info_old["calibration_of"] == "whole map"
    np.testing.assert_allclose(shading_from_envmap(env, up[None])[0], target, rtol=0.01)
    forward = R_CW.T @ np.array([0, 0, -1.0])            # a surface facing back at the camera's wall
    away = R_CW.T @ np.array([0, 0, 1.0])                # facing the seen far wall
    s_true = shading_from_envmap(truth, np.stack([away, forward]))[:, 0]
    s_new = shading_from_envmap(env, np.stack([away, forward]))[:, 0]
    s_old = shading_from_envmap(old, np.stack([away, forward]))[:, 0]
    assert s_new[0] == pytest.approx(s_true[0], rel=0.08)      # 0.500 against 0.469 (+6.5%)
    assert s_old[0] > 1.4 * s_true[0]                       # 0.719: +53%
    # the surface facing the unseen wall behind the camera: both scale that wall by the ceiling's factor
    assert abs(s_new[1] / s_true[1] - 1) < abs(s_old[1] / s_true[1] - 1) + 1e-6
