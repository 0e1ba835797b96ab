"""Equirect mapping (SPEC values), solid angles, sampling, rotation, resampling."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sunlit.errors import ParameterError
from sunlit.lighting.envmap.equirect import (
    direction_to_equirect,
    equirect_directions,
    equirect_solid_angle,
    equirect_to_direction,
    resample_envmap,
    rotate_envmap,
    sample_envmap,
)

W, H = 64, 32


@pytest.mark.parametrize("direction, uv", [
    ((0, 0, 1), (W / 2, H / 2)),        # forward: centre
    ((1, 0, 0), (0.75 * W, H / 2)),     # camera right
    ((-1, 0, 0), (0.25 * W, H / 2)),    # camera left
    ((0, 0, -1), (W, H / 2)),           # behind: the seam
    ((0, -1, 0), (W / 2, 0.0)),         # up: top row
    ((0, 1, 0), (W / 2, H)),            # down: bottom row
    ((0, -1, 1), (W / 2, H / 4)),       # 45 deg above forward
])
def test_direction_to_equirect_spec_values(direction, uv):
    u, v = direction_to_equirect(np.array(direction, float), W, H)
    assert (u, v) == pytest.approx(uv, abs=1e-12)


def test_equirect_round_trip():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(100, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    u, v = direction_to_equirect(d, W, H)
    np.testing.assert_allclose(equirect_to_direction(u, v, W, H), d, atol=1e-12)
    uu = rng.uniform(0, W, 50)
    vv = rng.uniform(0, H, 50)
    u2, v2 = direction_to_equirect(equirect_to_direction(uu, vv, W, H), W, H)
    np.testing.assert_allclose(np.c_[u2, v2], np.c_[uu, vv], atol=1e-10)


def test_equirect_directions_at_pixel_centres():
    d = equirect_directions(W, H)
    assert d.shape == (H, W, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    np.testing.assert_allclose(d[3, 5], equirect_to_direction(5.5, 3.5, W, H))
    # Row centre latitude: theta = (0.5 - (row + 0.5) / H) pi.
    np.testing.assert_allclose(-d[0, 0, 1], np.sin((0.5 - 0.5 / H) * np.pi))


def test_solid_angle_sums_to_4pi_and_matches_caps():
    sr = equirect_solid_angle(W, H)
    assert sr.shape == (H, W)
    assert sr.sum() == pytest.approx(4 * np.pi, rel=1e-12)
    for k in (1, 5, 16, 27):
        theta_k = (0.5 - k / H) * np.pi   # latitude of the k-th row edge
        assert sr[:k].sum() == pytest.approx(2 * np.pi * (1 - np.sin(theta_k)), rel=1e-12)
    np.testing.assert_allclose(sr, sr[::-1])  # north/south symmetric


def test_sample_envmap_centres_neighbours_wrap_and_clamp():
    rng = np.random.default_rng(1)
    env = rng.random((H, W, 3)).astype(np.float32)
    d = equirect_to_direction(np.array([5.5, 6.0, 0.0]), np.array([3.5, 3.5, 10.5]), W, H)
    out = sample_envmap(env, d)
    np.testing.assert_allclose(out[0], env[3, 5], atol=1e-6)                       # centre
    np.testing.assert_allclose(out[1], 0.5 * (env[3, 5] + env[3, 6]), atol=1e-6)   # between
    np.testing.assert_allclose(out[2], 0.5 * (env[10, 0] + env[10, W - 1]), atol=1e-6)  # wrap
    up = sample_envmap(env, np.array([0.0, -1.0, 0.0]))  # u = W/2, above row 0's centre
    np.testing.assert_allclose(up, 0.5 * (env[0, W // 2 - 1] + env[0, W // 2]), atol=1e-6)
    near = sample_envmap(env, equirect_to_direction(6.2, 3.9, W, H), interpolation="nearest")
    np.testing.assert_array_equal(near, env[3, 6])
    assert out.dtype == np.float32


def test_sample_envmap_reproduces_linear_ramp_and_2d_maps():
    cols = np.arange(W) + 0.5
    env = np.tile(cols, (H, 1)).astype(np.float32)          # L = u at pixel centres
    u = np.array([1.3, 20.77, 40.01])
    v = np.array([4.2, 16.0, 30.9])
    out = sample_envmap(env, equirect_to_direction(u, v, W, H))
    assert out.shape == (3,)
    np.testing.assert_allclose(out, u, atol=1e-4)
    with pytest.raises(ParameterError, match="interpolation"):
        sample_envmap(env, np.array([0.0, 0.0, 1.0]), interpolation="cubic")


def _blob(direction, width=128, height=64, sharpness=200.0):
    a = np.asarray(direction, float) / np.linalg.norm(direction)
    return np.exp(sharpness * (equirect_directions(width, height) @ a - 1.0))[..., None]


def _mean_direction(env):
    h, w = env.shape[:2]
    m = (env[..., :1] * equirect_solid_angle(w, h)[..., None] * equirect_directions(w, h))
    m = m.reshape(-1, 3).sum(axis=0)
    return m / np.linalg.norm(m)


def test_rotate_envmap_moves_blob_to_rotated_direction():
    a = np.array([0.3, -0.5, 0.8])
    env = np.repeat(_blob(a), 3, axis=-1).astype(np.float32)
    R = Rotation.from_rotvec([0.4, -1.1, 0.3]).as_matrix()
    out = rotate_envmap(env, R)
    assert out.shape == env.shape
    expected = R @ (a / np.linalg.norm(a))
    angle = np.degrees(np.arccos(np.clip(_mean_direction(out) @ expected, -1, 1)))
    assert angle < 0.5
    # Identity keeps the map; a yaw by whole pixels is a column roll (forward turns right).
    np.testing.assert_allclose(rotate_envmap(env, np.eye(3)), env, atol=1e-6)
    alpha = 2 * np.pi * 5 / 128
    Ry = np.array([[np.cos(alpha), 0, np.sin(alpha)], [0, 1, 0], [-np.sin(alpha), 0, np.cos(alpha)]])
    np.testing.assert_allclose(rotate_envmap(env, Ry), np.roll(env, 5, axis=1), atol=1e-5)
    with pytest.raises(ParameterError, match="R must"):
        rotate_envmap(env, 2 * np.eye(3))


def _integral(env):
    h, w = env.shape[:2]
    return (env.astype(np.float64) * equirect_solid_angle(w, h)[..., None]).sum(axis=(0, 1))


@pytest.mark.parametrize("size", [(16, 8), (24, 10), (64, 5), (7, 32)])
def test_resample_down_preserves_integral(size):
    rng = np.random.default_rng(2)
    env = (rng.random((H, W, 2)) * 10).astype(np.float32)
    out = resample_envmap(env, *size)
    assert out.shape == (size[1], size[0], 2) and out.dtype == np.float32
    np.testing.assert_allclose(_integral(out), _integral(env), rtol=1e-6)


def test_resample_down_is_solid_angle_mean():
    env = np.zeros((H, W), np.float32)
    env[:2] = 1.0                                  # top two rows lit
    out = resample_envmap(env, 32, 16)            # 2x2 blocks
    sr = equirect_solid_angle(W, H)
    assert out.shape == (16, 32)
    np.testing.assert_allclose(out[0], 1.0, atol=1e-6)
    np.testing.assert_allclose(out[1:], 0.0, atol=1e-7)
    env[0] = 0.0                                   # only row 1 lit: its share of the block
    out = resample_envmap(env, 32, 16)
    np.testing.assert_allclose(out[0], sr[1, 0] / (sr[0, 0] + sr[1, 0]), rtol=1e-6)


def test_resample_up_bilinear_and_constant():
    const = np.full((8, 16, 3), 2.5, np.float32)
    np.testing.assert_allclose(resample_envmap(const, 64, 32), 2.5, rtol=1e-6)
    smooth = (1.0 + 0.5 * equirect_directions(16, 8)[..., 2:3]).astype(np.float32)
    up = resample_envmap(smooth, 64, 32)
    assert up.shape == (32, 64, 1)
    np.testing.assert_allclose(_integral(up), 4 * np.pi, rtol=1e-2)   # integral of 1 + 0.5 z


def _gradient_floor_with_a_patch(H=200, W=300, at=(225, 100)):
    """Shading 0.1 + 0.4 col / (W - 1) (the environment brighter towards the window) plus 1.0 in a
    41 x 41 sun patch centred on ``at``: the environment at ``at`` is 0.1 + 0.4 * 225 / 299."""
    cols = np.arange(W)[None].repeat(H, 0)
    env = 0.1 + 0.4 * cols / (W - 1)
    patch = (np.abs(cols - at[0]) <= 20) & (np.abs(np.arange(H)[:, None] - at[1]) <= 20)
    return np.repeat((env + patch)[..., None], 3, 2).astype(np.float32), env[at[1], at[0]]


def test_otsu_splits_two_clusters_between_them():
    from sunlit.lighting.envmap.from_photo import otsu_threshold
    v = np.concatenate([np.full(900, 1.0), np.full(100, 3.0)])
    assert 1.0 < otsu_threshold(v) < 3.0


def test_the_local_shadow_gives_the_environment_at_the_object_where_the_plane_split_does_not():
    """Split over the whole floor (Otsu on log shading), the gradient is split at ~0.27 and the
    shadow nearest the object is the far floor (target 0.26, 35% low); split on the 4000 receiver
    pixels nearest it, the shadow is the floor around the patch: the median of the 400 nearest is
    the environment at the object, 0.401, by the ring's symmetry."""
    from sunlit.geometry.pixels import median_near
    from sunlit.lighting.envmap.from_photo import local_shadow, otsu_threshold
    S, env_at = _gradient_floor_with_a_patch()
    at, rec = (225, 100), np.ones(S.shape[:2], bool)
    whole = np.log(S[..., 0]) <= otsu_threshold(np.log(S[..., 0][rec]))
    assert median_near(S, whole, at)[0] < 0.7 * env_at
    local = local_shadow(S, rec, at, whole)
    np.testing.assert_allclose(median_near(S, local, at), env_at, rtol=0.01)
    assert not (local & (S[..., 0] > 0.6)).any()                    # no sunlit pixel in it


def test_the_local_shadow_keeps_the_plane_split_without_a_sun_patch_near_the_object():
    from sunlit.lighting.envmap.from_photo import local_shadow
    S, _ = _gradient_floor_with_a_patch()
    whole = np.zeros(S.shape[:2], bool)
    whole[:, :10] = True
    # far from the patch the 4000 nearest pixels hold only the gradient (contrast < 1.5)
    assert local_shadow(S, np.ones(S.shape[:2], bool), (40, 100), whole) is whole
