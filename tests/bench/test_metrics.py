"""The papers' metrics: masked MSE / SSIM on clipped sRGB, angular error."""
import numpy as np
import pytest

from sunlit.bench.metrics import masked_mse, masked_ssim
from sunlit.colour import srgb_to_linear
from sunlit.geometry.directions import angular_error_deg

RNG = np.random.default_rng(7)
ENC = RNG.uniform(0.2, 0.6, (24, 32, 3))          # sRGB-encoded values
GT = srgb_to_linear(ENC).astype(np.float32)
MASK = np.zeros((24, 32), np.float32)
MASK[4:20, 6:26] = 1.0


def test_masked_mse_identical_and_constant_offset():
    assert masked_mse(GT, GT, MASK) == 0.0
    pred = srgb_to_linear(ENC + 0.1).astype(np.float32)   # +0.1 in sRGB space
    assert masked_mse(pred, GT, MASK) == pytest.approx(0.01, rel=1e-4)
    # Only masked pixels count: an error outside the mask changes nothing.
    pred2 = pred.copy()
    pred2[0, 0] = 1.0
    assert masked_mse(pred2, GT, MASK) == pytest.approx(0.01, rel=1e-4)
    # Offset in half the masked pixels only: mean over the mask = 0.01 / 2.
    half = GT.copy()
    half[4:12, 6:26] = pred[4:12, 6:26]
    assert masked_mse(half, GT, MASK) == pytest.approx(0.005, rel=1e-4)


def test_masked_mse_clips_to_unit_range():
    a = np.full((4, 4, 3), 1.0, np.float32)
    assert masked_mse(a * 5.0, a, np.ones((4, 4))) == 0.0        # both clip to 1
    assert masked_mse(a, -a, np.ones((4, 4))) == pytest.approx(1.0)   # 1 vs 0
    assert np.isnan(masked_mse(a, a, np.zeros((4, 4))))


def test_masked_ssim():
    assert masked_ssim(GT, GT, MASK) == pytest.approx(1.0, abs=1e-6)
    noisy = np.clip(GT + RNG.normal(0, 0.05, GT.shape), 0, 1).astype(np.float32)
    s = masked_ssim(noisy, GT, MASK)
    assert 0.0 < s < 0.95
    # Brightness shift of a constant region: SSIM's luminance term alone,
    # (2 mu1 mu2 + C1) / (mu1^2 + mu2^2 + C1), C1 = (0.01)^2.
    a, b = 0.4, 0.6
    img_a = np.full((16, 16, 3), srgb_to_linear(np.float32(a)), np.float32)
    img_b = np.full((16, 16, 3), srgb_to_linear(np.float32(b)), np.float32)
    C1 = 1e-4
    expected = (2 * a * b + C1) / (a * a + b * b + C1)
    assert masked_ssim(img_a, img_b, np.ones((16, 16))) == pytest.approx(expected, rel=1e-4)
    assert np.isnan(masked_ssim(GT, GT, np.zeros_like(MASK)))


@pytest.mark.parametrize("a, b, deg", [
    ([1, 0, 0], [0, 2, 0], 90.0),
    ([1, 0, 0], [-3, 0, 0], 180.0),
    ([0, 0, 1], [0, 0, 5], 0.0),
    ([1, 1, 0], [1, 0, 0], 45.0),
    ([0, -1, 0], [0, -np.cos(np.radians(10)), np.sin(np.radians(10))], 10.0),
])
def test_angular_error_deg(a, b, deg):
    assert angular_error_deg(a, b) == pytest.approx(deg, abs=1e-6)
