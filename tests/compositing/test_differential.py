"""Compositing that keeps the photograph (ratio Eq. 19, shadow catcher, Debevec)."""
import numpy as np
import pytest

from sunlit.compositing.differential import (
    composite_additive,
    composite_ratio,
    composite_shadow_catcher,
    visible_object_mask,
)
from sunlit.errors import ParameterError

H, W = 6, 8
RNG = np.random.default_rng(3)
PHOTO = RNG.uniform(0.05, 0.9, (H, W, 3)).astype(np.float32)
OBJ = RNG.uniform(0.1, 0.7, (H, W, 3)).astype(np.float32)


def _rgba(rgb, a):
    a = np.broadcast_to(np.float32(a), (H, W))[..., None]
    return np.concatenate([rgb * a, a], axis=2).astype(np.float32)   # premultiplied


def test_shadow_catcher_identity():
    out = composite_shadow_catcher(PHOTO, _rgba(OBJ, 0.0), np.ones((H, W, 3), np.float32))
    np.testing.assert_allclose(out, PHOTO, atol=1e-6)


def test_shadow_catcher_opaque_object_and_ratio():
    out = composite_shadow_catcher(PHOTO, _rgba(OBJ, 1.0), np.full((H, W, 3), 0.5, np.float32))
    np.testing.assert_allclose(out, OBJ, atol=1e-6)
    out = composite_shadow_catcher(PHOTO, _rgba(OBJ, 0.0), np.full((H, W, 3), 0.5, np.float32))
    np.testing.assert_allclose(out, 0.5 * PHOTO, atol=1e-6)
    # Partial coverage: v*C.rgb + (1 - a) I R with C premultiplied.
    out = composite_shadow_catcher(PHOTO, _rgba(OBJ, 0.25), np.full((H, W, 3), 0.8, np.float32))
    np.testing.assert_allclose(out, 0.25 * OBJ + 0.75 * 0.8 * PHOTO, atol=1e-6)


def test_shadow_catcher_receiver_and_visibility():
    ratio = np.full((H, W, 3), 0.5, np.float32)
    receiver = np.zeros((H, W), np.float32)
    receiver[:, :4] = 1.0
    out = composite_shadow_catcher(PHOTO, _rgba(OBJ, 0.0), ratio, receiver=receiver)
    np.testing.assert_allclose(out[:, :4], 0.5 * PHOTO[:, :4], atol=1e-6)
    np.testing.assert_allclose(out[:, 4:], PHOTO[:, 4:], atol=1e-6)   # ratio ignored
    # Hidden object (v = 0): the photo (with its shadow ratio) shows through.
    visible = np.ones((H, W), np.float32)
    visible[2, 3] = 0.0
    out = composite_shadow_catcher(PHOTO, _rgba(OBJ, 1.0), ratio, visible=visible)
    np.testing.assert_allclose(out[2, 3], 0.5 * PHOTO[2, 3], atol=1e-6)
    np.testing.assert_allclose(out[0, 0], OBJ[0, 0], atol=1e-6)


def test_shadow_catcher_bad_ratio_values():
    ratio = np.ones((H, W, 3), np.float32)
    ratio[0, 0] = np.nan
    ratio[0, 1] = np.inf
    ratio[0, 2] = -2.0
    out = composite_shadow_catcher(PHOTO, _rgba(OBJ, 0.0), ratio)
    np.testing.assert_allclose(out[0, 0], PHOTO[0, 0], atol=1e-6)   # NaN -> 1
    np.testing.assert_allclose(out[0, 1], PHOTO[0, 1], atol=1e-6)   # inf -> 1
    np.testing.assert_allclose(out[0, 2], 0.0, atol=1e-6)           # clipped at 0


def test_visible_object_mask_occlusion():
    alpha = np.full((1, 6), 0.8, np.float32)
    obj_z = np.full((1, 6), 5.0, np.float32)
    depth = np.array([[3.0, 4.99, 5.5, 0.0, np.nan, np.inf]], np.float32)
    v = visible_object_mask(alpha, obj_z, depth)
    # Real surface nearer by > 1%: hidden; within 1% or behind: kept; unknown: kept.
    np.testing.assert_allclose(v, [[0.0, 0.8, 0.8, 0.8, 0.8, 0.8]], atol=1e-7)
    np.testing.assert_allclose(visible_object_mask(np.array([[1.5, -0.2]]), np.ones((1, 2))),
                               [[1.0, 0.0]])
    # No object at the pixel (object depth inf): nothing to hide.
    np.testing.assert_allclose(visible_object_mask(alpha, np.full((1, 6), np.inf), depth), alpha)


def test_composite_ratio():
    mask = np.zeros((H, W), np.float32)
    mask[1:3, 2:5] = 1.0
    mask[4, 4] = 0.5
    ratio = np.full((H, W, 3), 0.5, np.float32)
    out = composite_ratio(PHOTO, OBJ, mask, ratio)
    np.testing.assert_allclose(out[1:3, 2:5], OBJ[1:3, 2:5], atol=1e-6)
    np.testing.assert_allclose(out[0], 0.5 * PHOTO[0], atol=1e-6)
    np.testing.assert_allclose(out[4, 4], 0.5 * OBJ[4, 4] + 0.25 * PHOTO[4, 4], atol=1e-6)
    np.testing.assert_allclose(composite_ratio(PHOTO, OBJ, np.zeros((H, W)), np.ones((H, W, 3))),
                               PHOTO, atol=1e-6)


def test_composite_additive():
    mask = np.zeros((H, W), np.float32)
    mask[0, 0] = 1.0
    P = RNG.uniform(0.0, 1.0, (H, W, 3)).astype(np.float32)
    out = composite_additive(PHOTO, OBJ, mask, P, P)
    np.testing.assert_allclose(out[0, 0], OBJ[0, 0], atol=1e-6)
    np.testing.assert_allclose(out[1:], PHOTO[1:], atol=1e-6)
    out = composite_additive(PHOTO, OBJ, np.zeros((H, W)), P, P + 0.05)
    np.testing.assert_allclose(out, np.clip(PHOTO - 0.05, 0, None), atol=1e-6)
    out = composite_additive(PHOTO, OBJ, np.zeros((H, W)), P, P + 2.0)
    np.testing.assert_allclose(out, 0.0)   # clipped at 0


def test_size_mismatch_raises():
    small3 = np.ones((H - 1, W, 3), np.float32)
    with pytest.raises(ParameterError, match="differs"):
        composite_shadow_catcher(PHOTO, np.zeros((H, W + 1, 4), np.float32), np.ones((H, W, 3)))
    with pytest.raises(ParameterError, match="differs"):
        composite_shadow_catcher(PHOTO, _rgba(OBJ, 0.0), small3)
    with pytest.raises(ParameterError):
        composite_ratio(PHOTO, small3, np.zeros((H, W)), np.ones((H, W, 3)))
    with pytest.raises(ParameterError):
        composite_additive(PHOTO, OBJ, np.zeros((H, W)), small3, np.ones((H, W, 3)))
