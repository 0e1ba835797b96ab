"""Tests for sunlit.io.images and sunlit.io.atomic: colour maths and round trips."""
import json

import cv2
import numpy as np
import OpenEXR
import pytest

from sunlit.colour import linear_to_srgb, srgb_to_linear
from sunlit.errors import InputFileError, ParameterError
from sunlit.io.atomic import atomic_output, atomic_write_json, atomic_write_text
from sunlit.io.images import (
    check_finite,
    read_exr,
    read_exr_channels,
    read_hdr,
    read_image,
    read_ldr,
    read_ldr_rgba,
    read_mask,
    write_exr,
    write_hdr,
    write_image,
    write_ldr,
    write_mask_png,
)


def _rng():
    return np.random.default_rng(0)


# --- sRGB ------------------------------------------------------------------

def test_srgb_round_trip_over_unit_interval():
    x = np.linspace(0.0, 1.0, 100001, dtype=np.float32)
    assert np.abs(srgb_to_linear(linear_to_srgb(x)) - x).max() < 1e-6
    assert np.abs(linear_to_srgb(srgb_to_linear(x)) - x).max() < 1e-6
    assert srgb_to_linear(x).dtype == np.float32


def test_srgb_known_values():
    assert linear_to_srgb(0.5) == pytest.approx(0.735357, abs=1e-6)
    assert srgb_to_linear(0.735357) == pytest.approx(0.5, abs=1e-6)
    assert srgb_to_linear(0.04045) == pytest.approx(0.04045 / 12.92, rel=1e-12)
    assert linear_to_srgb(0.0031308) == pytest.approx(0.0031308 * 12.92, rel=1e-12)
    assert srgb_to_linear(1.0) == pytest.approx(1.0)
    # Not a bare 2.2 gamma: 0.5 ** 2.2 = 0.2176, the sRGB EOTF gives 0.2140.
    assert srgb_to_linear(0.5) == pytest.approx(0.21404114, abs=1e-7)
    # Negatives mirrored.
    assert srgb_to_linear(-0.5) == pytest.approx(-0.21404114, abs=1e-7)


# --- LDR -------------------------------------------------------------------

def test_png_round_trip_to_8bit_quantisation(tmp_path):
    lin = _rng().random((7, 9, 3), dtype=np.float32)
    p = tmp_path / "a.png"
    write_ldr(p, lin)
    back = read_ldr(p)
    assert back.shape == (7, 9, 3) and back.dtype == np.float32
    # Exact: the file holds round(255 * OETF(x)).
    expected = srgb_to_linear(np.rint(linear_to_srgb(lin) * 255) / 255)
    np.testing.assert_allclose(back, expected, atol=1e-6)
    # Half a code step in sRGB space.
    assert np.abs(linear_to_srgb(back) - linear_to_srgb(lin)).max() <= 0.5 / 255 + 1e-6
    # Row 0 at the top, RGB order: the file's first pixel in BGR equals our RGB reversed.
    raw = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    assert raw[0, 0, ::-1].tolist() == np.rint(linear_to_srgb(lin[0, 0]) * 255).astype(int).tolist()
    np.testing.assert_allclose(read_ldr(p, linear=False), raw[..., ::-1] / 255.0, atol=1e-7)


def test_png_16bit_and_grey_and_rgba(tmp_path):
    lin = _rng().random((5, 6, 3), dtype=np.float32)
    p16 = tmp_path / "b16.png"
    write_ldr(p16, lin, bits=16)
    assert cv2.imread(str(p16), cv2.IMREAD_UNCHANGED).dtype == np.uint16
    assert np.abs(linear_to_srgb(read_ldr(p16)) - linear_to_srgb(lin)).max() <= 0.5 / 65535 + 1e-6

    # A 16-bit file written by someone else.
    codes = (_rng().random((4, 4, 3)) * 65535).astype(np.uint16)
    cv2.imwrite(str(tmp_path / "ext16.png"), codes)
    np.testing.assert_allclose(read_ldr(tmp_path / "ext16.png", linear=False),
                               codes[..., ::-1] / 65535.0, atol=1e-7)

    grey = _rng().random((4, 5), dtype=np.float32)
    pg = tmp_path / "g.png"
    write_ldr(pg, grey)
    assert cv2.imread(str(pg), cv2.IMREAD_UNCHANGED).ndim == 2
    g3 = read_ldr(pg)
    assert g3.shape == (4, 5, 3)
    np.testing.assert_array_equal(g3[..., 0], g3[..., 2])
    assert np.abs(linear_to_srgb(g3[..., 0]) - linear_to_srgb(grey)).max() <= 0.5 / 255 + 1e-6

    rgba = np.concatenate([lin[:4, :5], np.full((4, 5, 1), 0.25, np.float32)], axis=2)
    pa = tmp_path / "a.png"
    write_ldr(pa, rgba)
    rgb, alpha = read_ldr_rgba(pa)
    assert rgb.shape == (4, 5, 3)
    np.testing.assert_allclose(alpha, np.rint(0.25 * 255) / 255, atol=1e-7)  # alpha stays linear


def test_jpeg_round_trip(tmp_path):
    lin = np.full((16, 16, 3), 0.2, np.float32)
    p = tmp_path / "a.jpg"
    write_image(p, lin)
    assert np.abs(read_image(p) - 0.2).max() < 0.01


def test_mask_png(tmp_path):
    m = np.array([[0.0, 1.0], [0.5, 0.2]], np.float32)
    p = tmp_path / "m.png"
    write_mask_png(p, m)
    raw = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    assert raw.ndim == 2 and raw.tolist() == [[0, 255], [128, 51]]
    np.testing.assert_allclose(read_mask(p), raw / 255.0)
    write_mask_png(p, m > 0.4)
    assert cv2.imread(str(p), cv2.IMREAD_UNCHANGED).tolist() == [[0, 255], [255, 0]]


def test_write_ldr_rejects_bad_input(tmp_path):
    with pytest.raises(ParameterError):
        write_ldr(tmp_path / "a.png", np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(ParameterError):
        write_ldr(tmp_path / "a.png", np.full((2, 2, 3), np.nan, np.float32))
    assert not list(tmp_path.iterdir())


# --- EXR -------------------------------------------------------------------

def test_exr_round_trip_float32_exact(tmp_path):
    img = (_rng().standard_normal((6, 7, 3)) * 1e3).astype(np.float32)
    p = tmp_path / "a.exr"
    write_exr(p, img)
    back = read_exr(p)
    assert back.dtype == np.float32 and back.shape == (6, 7, 3)
    np.testing.assert_array_equal(back, img)
    rgba = np.concatenate([img, img[..., :1] * 0 + 0.5], axis=2)
    write_exr(p, rgba)
    names, back = read_exr_channels(p)
    assert names == ["R", "G", "B", "A"]
    np.testing.assert_array_equal(back, rgba)
    np.testing.assert_array_equal(read_image(p), img)  # alpha dropped


def test_exr_half_precision(tmp_path):
    img = _rng().random((5, 5, 3), dtype=np.float32) * 100
    p = tmp_path / "h.exr"
    write_exr(p, img, half=True)
    assert OpenEXR.File(str(p), separate_channels=True).channels()["R"].pixels.dtype == np.float16
    back = read_exr(p)
    assert back.dtype == np.float32
    np.testing.assert_allclose(back, img, rtol=2 ** -11)
    assert np.any(back != img)  # really stored as half
    with pytest.raises(ParameterError, match="half"):
        write_exr(p, img * 1e4, half=True)


def test_exr_single_and_named_channels(tmp_path):
    d = _rng().random((4, 6), dtype=np.float32)
    p = tmp_path / "d.exr"
    write_exr(p, d)
    names, arr = read_exr_channels(p)
    assert names == ["Y"] and arr.shape == (4, 6, 1)
    np.testing.assert_array_equal(arr[..., 0], d)
    rgb = read_image(p)
    assert rgb.shape == (4, 6, 3)
    np.testing.assert_array_equal(rgb[..., 1], d)

    # A file written elsewhere: arbitrary names, OpenEXR stores them sorted.
    q = tmp_path / "z.exr"
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {"depth.Z": d}).write(str(q))
    np.testing.assert_array_equal(read_exr(q)[..., 0], d)
    xyz = np.stack([d, 2 * d, 3 * d], axis=2)
    write_exr(q, xyz, channel_names=["N.X", "N.Y", "N.Z"])
    names, arr = read_exr_channels(q)
    assert names == ["N.X", "N.Y", "N.Z"]
    np.testing.assert_array_equal(arr, xyz)
    np.testing.assert_array_equal(read_exr(q, channels=["N.Z"])[..., 0], 3 * d)


def test_exr_nan_is_an_error_naming_the_file(tmp_path):
    img = np.ones((3, 3, 3), np.float32)
    img[1, 1, 0] = np.nan
    img[2, 2, 2] = np.inf
    p = tmp_path / "bad_values.exr"
    write_exr(p, img)
    with pytest.raises(InputFileError, match=r"bad_values\.exr.*2 NaN/inf"):
        read_exr(p)
    with pytest.raises(InputFileError, match=r"bad_values\.exr"):
        read_image(p)
    assert np.isnan(read_exr(p, allow_nonfinite=True)[1, 1, 0])


def test_check_finite_message():
    with pytest.raises(InputFileError, match=r"^x\.exr: contains 1 NaN/inf values in depth;"):
        check_finite(np.array([1.0, np.nan]), "x.exr", "depth")
    check_finite(np.zeros(3), "x.exr", "depth")


# --- HDR -------------------------------------------------------------------

def test_hdr_round_trip(tmp_path):
    rgb = (_rng().random((8, 10, 3)) * 50 + 0.01).astype(np.float32)
    p = tmp_path / "env.hdr"
    assert cv2.imwrite(str(p), rgb[..., ::-1].copy())  # OpenCV writes BGR
    back = read_hdr(p)
    assert back.shape == (8, 10, 3) and back.dtype == np.float32
    # RGBE: 8-bit mantissa shared by the largest channel -> ~1% of that channel.
    assert np.all(np.abs(back - rgb) <= 0.01 * rgb.max(axis=2, keepdims=True))
    write_hdr(tmp_path / "b.hdr", rgb)
    assert np.all(np.abs(read_image(tmp_path / "b.hdr") - rgb) <= 0.01 * rgb.max(axis=2, keepdims=True))


# --- reading errors ----------------------------------------------------------

@pytest.mark.parametrize("name", ["garbage.png", "garbage.jpg", "garbage.exr", "garbage.hdr"])
def test_unreadable_file_is_input_file_error(tmp_path, name):
    p = tmp_path / name
    p.write_bytes(b"this is not an image" * 10)
    with pytest.raises(InputFileError, match=name.replace(".", r"\.")):
        read_image(p)


def test_truncated_exr_is_input_file_error(tmp_path):
    p = tmp_path / "t.exr"
    write_exr(p, _rng().random((64, 64, 3), dtype=np.float32))
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputFileError, match=r"t\.exr"):
        read_exr(p)


def test_missing_file_and_wrong_extension(tmp_path):
    with pytest.raises(InputFileError, match="not found"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "a.tif").write_bytes(b"x")
    with pytest.raises(InputFileError, match=r"a\.tif.*unsupported extension"):
        read_image(tmp_path / "a.tif")
    with pytest.raises(InputFileError, match="unsupported extension"):
        read_exr(tmp_path / "a.tif")
    with pytest.raises(ParameterError):
        write_image(tmp_path / "a.tif", np.zeros((2, 2, 3), np.float32))


# --- atomic ----------------------------------------------------------------

def test_atomic_output_leaves_no_file_when_body_raises(tmp_path):
    target = tmp_path / "out.png"
    with pytest.raises(RuntimeError, match="boom"), atomic_output(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png" and tmp != target
        tmp.write_bytes(b"half written")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []

    # An existing file survives a failed rewrite untouched.
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_output(target) as tmp:
        tmp.write_bytes(b"new")
        raise RuntimeError("boom")
    assert target.read_bytes() == b"old" and list(tmp_path.iterdir()) == [target]

    with atomic_output(target) as tmp:
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new" and list(tmp_path.iterdir()) == [target]


def test_atomic_write_json_converts_numpy(tmp_path):
    p = atomic_write_json(tmp_path / "sub" / "r.json",
                          {"a": np.arange(3), "b": np.float32(0.5), "c": (1, 2), "n": float("nan")})
    text = p.read_text()
    assert json.loads(text) == {"a": [0, 1, 2], "b": 0.5, "c": [1, 2], "n": None}
    assert '\n  "a"' in text  # indent=2
    atomic_write_text(tmp_path / "t.txt", "hi")
    assert (tmp_path / "t.txt").read_text() == "hi"
