"""Reading and writing images: sRGB PNG/JPEG, OpenEXR and Radiance HDR.

Conventions (SPEC "Colour and images"): every array handed to or returned by
this module is linear RGB, ``float32``, ``H x W x C`` with row 0 at the top.
PNG/JPEG are sRGB-encoded on disk: they are decoded with the exact sRGB EOTF
(IEC 61966-2-1) on reading and encoded with the sRGB OETF on writing.
EXR and HDR hold linear values as they are.

Every problem with an input file raises :class:`~sunlit.errors.InputFileError`
whose message names the file, says what is wrong and what to do; every output
is written atomically (see :mod:`sunlit.io.atomic`).
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import OpenEXR

from sunlit.colour import linear_to_srgb, srgb_to_linear
from sunlit.errors import InputFileError, ParameterError
from sunlit.io.atomic import atomic_output
from sunlit.io.image_headers import (
    EXR_EXTENSIONS,
    HDR_EXTENSIONS,
    IMAGE_EXTENSIONS,
    LDR_EXTENSIONS,
    ImageHeader,
    read_image_header,
)
from sunlit.io.image_strips import AreaResampler, exr_strips, hdr_strips, png_strips, working_size
from sunlit.io.native import captured_native_output

_HALF_MAX = float(np.finfo(np.float16).max)  # 65504

# ---------------------------------------------------------------------------
# Shared checks
# ---------------------------------------------------------------------------


def check_finite(array: np.ndarray, path, what: str = "the image") -> None:
    """Raise :class:`InputFileError` if ``array`` holds NaN or inf values.

    The message reads ``"<path>: contains N NaN/inf values in <what>; ..."``.
    """
    bad = int(np.size(array) - np.count_nonzero(np.isfinite(array)))
    if bad:
        raise InputFileError(
            f"{path}: contains {bad} NaN/inf values in {what}; "
            "fix or re-export the file (e.g. replace them with 0), "
            "or read it with allow_nonfinite=True if they are meaningful")


_FORMAT_NAMES = {"png": "a PNG image", "jpeg": "a JPEG image", "exr": "an OpenEXR image", "hdr": "a Radiance HDR image"}


def _header(path: Path, allowed: tuple[str, ...], kind: str, flag: str | None = None) -> ImageHeader:
    """The file's header (:func:`read_image_header`: a FIFO, a folder, a dangling or
    looping link, another format than the extension's, a hostile declared size are
    refused before anything is decoded), of an extension in ``allowed``."""
    if path.suffix.lower() not in allowed:
        from sunlit.io.files import check_input_file
        check_input_file(path, "image file", flag=flag)
        raise InputFileError(
            f"{f'{flag} ' if flag else ''}{path}: unsupported extension {path.suffix!r} for {kind}; "
            f"use one of {', '.join(allowed)}")
    return read_image_header(path, flag=flag)


# libjpeg's warnings for damaged data (the decoder goes on and fills the rest)
_CORRUPT = ("Premature end of JPEG file", "Corrupt JPEG data")


def _imread(path: Path, flags: int, kind: str) -> np.ndarray:
    """OpenCV's decode of a file whose header was checked (:func:`_header`); its
    messages captured, a damaged JPEG refused."""
    try:
        with captured_native_output() as err:
            img = cv2.imread(str(path), flags)
    except cv2.error as exc:  # pragma: no cover - OpenCV rarely raises here
        img = None
        detail = f" ({str(exc).strip().splitlines()[-1]})"
    else:
        detail = ""
    warnings = err[0] if err else ""
    damaged = [ln.strip() for ln in warnings.splitlines() if ln.strip().startswith(_CORRUPT)]
    if damaged:
        raise InputFileError(f"{path}: is damaged ({damaged[0]}); the file is truncated or corrupt - "
                             "re-export or copy it again")
    if img is None or img.size == 0:
        raise InputFileError(
            f"{path}: cannot be decoded as {kind}{detail}; the file is corrupt, "
            "truncated or not really this format - re-export or replace it")
    return img


def _bgr_to_rgb(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3 and img.shape[2] >= 3:
        return np.concatenate([img[..., 2::-1], img[..., 3:]], axis=2)
    return img


# ---------------------------------------------------------------------------
# LDR: PNG / JPEG (sRGB)
# ---------------------------------------------------------------------------

_REDUCED = {2: (cv2.IMREAD_REDUCED_COLOR_2, cv2.IMREAD_REDUCED_GRAYSCALE_2),
            4: (cv2.IMREAD_REDUCED_COLOR_4, cv2.IMREAD_REDUCED_GRAYSCALE_4),
            8: (cv2.IMREAD_REDUCED_COLOR_8, cv2.IMREAD_REDUCED_GRAYSCALE_8)}


def _to_float(codes: np.ndarray, scale: float, linear: bool, rows: int = 256) -> np.ndarray:
    """Integer codes / scale (sRGB-decoded when ``linear``), in row strips so
    a large photo never has more than one float copy plus a strip."""
    out = np.empty(codes.shape, np.float32)
    for r0 in range(0, codes.shape[0], rows):
        strip = codes[r0:r0 + rows].astype(np.float32) / np.float32(scale)
        out[r0:r0 + rows] = srgb_to_linear(strip) if linear else strip
    return out


def read_ldr_rgba(path, linear: bool = True, reduce: int = 1) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a PNG/JPEG (8 or 16 bit; grey, grey+alpha, RGB or RGBA).

    Parameters
    ----------
    path : path-like
    linear : bool
        Decode the colour with the sRGB EOTF (default). ``False`` returns the
        encoded values scaled to [0,1].
    reduce : 1, 2, 4 or 8
        Decode at 1/reduce of the size (JPEG: DCT scaling in the decoder;
        PNG: decoded, then averaged), for photos much larger than needed
        (``--max-size``). Reduced reads have no alpha.

    Returns
    -------
    rgb : (H, W, 3) float32
    alpha : (H, W) float32 in [0,1], or None when the file has no alpha.
        Alpha is never sRGB-decoded.

    JPEGs are read with their EXIF orientation applied (what image viewers
    show); PNGs are read as stored. A JPEG the decoder reports as truncated
    or corrupt is refused (InputFileError) instead of being half-filled.
    """
    path = Path(path)
    header = _header(path, LDR_EXTENSIONS, "an LDR image (PNG/JPEG)")
    if reduce not in (1, 2, 4, 8):
        raise ParameterError(f"reduce must be 1, 2, 4 or 8, got {reduce}")
    kind = _FORMAT_NAMES[header.format]
    if reduce > 1:
        img = _imread(path, _REDUCED[reduce][0], kind)
    elif header.format == "png":
        img = _imread(path, cv2.IMREAD_UNCHANGED, kind)
    else:
        img = _imread(path, cv2.IMREAD_COLOR | cv2.IMREAD_ANYDEPTH, kind)
    rgb, alpha, scale = _split_codes(img, path)
    rgb = _to_float(rgb, scale, linear)
    if rgb.shape[2] == 1:
        rgb = np.repeat(rgb, 3, axis=2)
    if alpha is not None:
        alpha = alpha.astype(np.float32) / np.float32(scale)
    return np.ascontiguousarray(rgb, dtype=np.float32), alpha


def _split_codes(img: np.ndarray, path) -> tuple[np.ndarray, np.ndarray | None, float]:
    """OpenCV's decode of a PNG/JPEG (grey, grey+alpha, BGR, BGRA; 8 or 16 bit) as
    (H, W, 1 or 3) RGB codes, the alpha codes or None, and the codes' full scale."""
    if img.dtype == np.uint8:
        scale = 255.0
    elif img.dtype == np.uint16:
        scale = 65535.0
    else:
        raise InputFileError(
            f"{path}: unsupported sample type {img.dtype}; "
            "save it as an 8- or 16-bit PNG/JPEG, or as EXR for float data")
    if img.ndim == 2:
        img = img[..., None]
    img = _bgr_to_rgb(img)
    c = img.shape[2]
    if c == 1:
        return img, None, scale
    if c == 2:   # grey + alpha
        return img[..., :1], img[..., 1], scale
    if c == 3:
        return img, None, scale
    if c == 4:
        return img[..., :3], img[..., 3], scale
    raise InputFileError(f"{path}: has {c} channels; expected 1 to 4")  # pragma: no cover


def read_ldr(path, linear: bool = True) -> np.ndarray:
    """Read a PNG/JPEG as (H, W, 3) float32, sRGB-decoded to linear unless
    ``linear=False``; alpha is dropped (see :func:`read_ldr_rgba`)."""
    return read_ldr_rgba(path, linear=linear)[0]


def _check_image_array(image, path, what: str = "image") -> np.ndarray:
    image = np.asarray(image)
    if image.dtype == bool:
        image = image.astype(np.float32)
    if not np.issubdtype(image.dtype, np.number):
        raise ParameterError(f"{path}: cannot write {what} of dtype {image.dtype}")
    if image.ndim not in (2, 3) or image.size == 0 or (image.ndim == 3 and not 1 <= image.shape[2] <= 4):
        raise ParameterError(
            f"{path}: {what} must be H x W or H x W x C with C in 1..4; got shape {image.shape}")
    return image


def write_ldr(path, image_linear, bits: int = 8, jpeg_quality: int = 95) -> Path:
    """Write a linear float image as sRGB PNG/JPEG, atomically.

    The colour channels are sRGB-encoded (OETF), clipped to [0,1] and rounded
    to ``bits`` (8, or 16 for PNG). A 2D (or H x W x 1) array is written as a
    single grey channel; a 4th channel is written as (linear) alpha.

    Raises
    ------
    ParameterError
        Integer input (already quantised?), NaN/inf values, bad shape or bits.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in LDR_EXTENSIONS:
        raise ParameterError(f"{path}: write_ldr writes {', '.join(LDR_EXTENSIONS)}; got {path.suffix!r}")
    img = _check_image_array(image_linear, path)
    if not np.issubdtype(img.dtype, np.floating):
        raise ParameterError(
            f"{path}: write_ldr expects linear float values in [0,1], got {img.dtype}; "
            "convert with image.astype(np.float32) / 255 and srgb_to_linear first")
    if bits not in (8, 16) or (bits == 16 and ext != ".png"):
        raise ParameterError(f"{path}: bits must be 8, or 16 for PNG; got {bits}")
    if not np.all(np.isfinite(img)):
        raise ParameterError(f"{path}: image to write contains NaN/inf values")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if img.ndim == 3 and img.shape[2] == 2:
        raise ParameterError(f"{path}: cannot write a 2-channel image; give 1, 3 or 4 channels")
    if ext != ".png" and img.ndim == 3 and img.shape[2] == 4:
        raise ParameterError(f"{path}: JPEG has no alpha channel; write a PNG or drop the alpha")
    img = img.astype(np.float32)
    if img.ndim == 3 and img.shape[2] == 4:
        enc = np.concatenate([linear_to_srgb(img[..., :3]), img[..., 3:]], axis=2)
    else:
        enc = linear_to_srgb(img)
    enc = _quantise(enc, bits)
    enc = _bgr_to_rgb(enc)  # RGB(A) -> BGR(A); the swap is its own inverse
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if ext != ".png" else []
    _imwrite(path, enc, params)
    return path


def _quantise(x: np.ndarray, bits: int) -> np.ndarray:
    top = (1 << bits) - 1
    q = np.rint(np.clip(x, 0.0, 1.0) * np.float32(top))
    return q.astype(np.uint8 if bits == 8 else np.uint16)


def _imwrite(path: Path, img: np.ndarray, params=()) -> None:
    with atomic_output(path) as tmp:
        ok = cv2.imwrite(str(tmp), np.ascontiguousarray(img), list(params))
        if not ok:
            raise OSError("OpenCV could not write the image")


def write_picture(path, rgb8) -> Path:
    """Write an already sRGB-encoded 8-bit RGB picture (an overlay drawn with OpenCV) as
    PNG/JPEG, atomically; no colour conversion."""
    path = Path(path)
    if path.suffix.lower() not in LDR_EXTENSIONS:
        raise ParameterError(f"{path}: a picture is written as {', '.join(LDR_EXTENSIONS)}; got {path.suffix!r}")
    img = np.asarray(rgb8)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise ParameterError(f"{path}: write_picture expects an (H, W, 3) uint8 RGB picture")
    _imwrite(path, img[..., ::-1])
    return path


def write_mask_png(path, mask) -> Path:
    """Write a mask in [0,1] (bool or float, soft values allowed) as a
    single-channel 8-bit PNG holding round(255 * mask); no sRGB encoding."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ParameterError(f"{path}: masks are written as .png; got {path.suffix!r}")
    m = _check_image_array(mask, path, "mask")
    if m.ndim == 3:
        if m.shape[2] != 1:
            raise ParameterError(f"{path}: mask must be H x W (or H x W x 1); got shape {m.shape}")
        m = m[..., 0]
    m = m.astype(np.float32)
    if not np.all(np.isfinite(m)):
        raise ParameterError(f"{path}: mask contains NaN/inf values")
    _imwrite(path, _quantise(m, 8))
    return path


def read_png_codes(path, what: str = "PNG image") -> np.ndarray:
    """The samples of a PNG as stored (uint8 or uint16; grey (H, W), colour (H, W, 3 or 4)
    in RGB(A) order), for files that hold numbers rather than a picture: depth maps,
    masks, BOP's images. The header is checked first; InputFileError naming ``what``."""
    path = Path(path)
    header = _header(path, (".png",), f"a {what}")
    if header.format != "png":
        raise InputFileError(f"{path}: is a JPEG file, not a PNG ({what}); give the PNG")
    img = _imread(path, cv2.IMREAD_UNCHANGED, f"a PNG ({what})")
    return img[..., [2, 1, 0, 3][:img.shape[2]]] if img.ndim == 3 else img


def read_mask(path) -> np.ndarray:
    """Read a mask PNG as (H, W) float32 in [0,1] (no sRGB decoding; a colour
    file is reduced to its first channel, alpha ignored)."""
    path = Path(path)
    _header(path, (".png",), "a mask")
    img = _imread(path, cv2.IMREAD_UNCHANGED, "a PNG mask")
    scale = 65535.0 if img.dtype == np.uint16 else 255.0
    if img.ndim == 3:
        img = img[..., 0]
    return img.astype(np.float32) / np.float32(scale)


# ---------------------------------------------------------------------------
# OpenEXR
# ---------------------------------------------------------------------------

# Channel order within a layer: colour first, then vectors, then the rest
# alphabetically. OpenEXR itself stores channels sorted by name.
_CHANNEL_RANK = {"R": 0, "G": 1, "B": 2, "A": 3, "X": 4, "Y": 5, "Z": 6}


def _channel_sort_key(name: str):
    layer, _, base = name.rpartition(".")
    return (layer, _CHANNEL_RANK.get(base.upper(), len(_CHANNEL_RANK)), base)


def _first_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def read_exr_channels(path, allow_nonfinite: bool = False,
                      channels: list[str] | None = None) -> tuple[list[str], np.ndarray]:
    """Read an OpenEXR file; return ``(channel_names, array H x W x C float32)``.

    Channels are ordered R, G, B, A (then X, Y, Z, then the rest
    alphabetically), within each layer (``"layer.R"``); ``channels`` selects
    and orders them explicitly. Half and uint channels become float32.
    Only the first part of a multi-part file is read.
    """
    path = Path(path)
    _header(path, EXR_EXTENSIONS, "an OpenEXR image")
    what_to_do = "the file is corrupt, truncated or not an EXR - re-export or replace it"
    try:
        with captured_native_output():
            f = OpenEXR.File(str(path), separate_channels=True)
            chans = f.channels()
            pixels = {name: np.asarray(ch.pixels) for name, ch in chans.items()}
            sampling = {name: (ch.xSampling, ch.ySampling) for name, ch in chans.items()}
    except Exception as exc:  # OpenEXR raises RuntimeError/ValueError/...
        raise InputFileError(f"{path}: cannot be read as OpenEXR ({_first_line(exc)}); {what_to_do}") from None
    if not pixels:
        raise InputFileError(f"{path}: has no image channels (deep or empty EXR?); {what_to_do}")
    sub = [n for n, s in sampling.items() if tuple(s) != (1, 1)]
    if sub:
        raise InputFileError(
            f"{path}: channels {sub} are subsampled, which sunlit does not read; "
            "re-export with full-resolution channels")
    if channels is None:
        names = sorted(pixels, key=_channel_sort_key)
    else:
        missing = [c for c in channels if c not in pixels]
        if missing:
            raise InputFileError(
                f"{path}: has no channel(s) {missing}; it has {sorted(pixels)} - "
                "re-export with the expected channel names")
        names = list(channels)
    shapes = {pixels[n].shape for n in names}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise InputFileError(f"{path}: channels have inconsistent shapes {sorted(shapes)}; re-export the file")
    array = np.stack([pixels[n].astype(np.float32, copy=False) for n in names], axis=2)
    if not allow_nonfinite:
        check_finite(array, path, f"channels {''.join(names) if all(len(n) == 1 for n in names) else names}")
    return names, np.ascontiguousarray(array)


def read_exr(path, allow_nonfinite: bool = False, channels: list[str] | None = None) -> np.ndarray:
    """Read an OpenEXR file as (H, W, C) float32 (see :func:`read_exr_channels`).

    RGB -> C=3 (R, G, B), RGBA -> C=4, a single channel (``Y``, ``Z``, any
    name) -> C=1. NaN/inf values raise :class:`InputFileError` unless
    ``allow_nonfinite=True``.
    """
    return read_exr_channels(path, allow_nonfinite=allow_nonfinite, channels=channels)[1]


def write_exr(path, image, half: bool = False, channel_names: list[str] | None = None) -> Path:
    """Write a float image as OpenEXR (ZIP compression), atomically.

    Parameters
    ----------
    image : (H, W) or (H, W, C) array
    half : bool
        Store 16-bit half floats instead of float32. Finite values beyond the
        half range (|x| > 65504) raise ParameterError instead of becoming inf.
    channel_names : list of str, optional
        Defaults: H x W or C=1 -> ``Y``; C=3 -> ``R, G, B``; C=4 -> ``R, G, B, A``.
        Required for other channel counts.
    """
    path = Path(path)
    if path.suffix.lower() not in EXR_EXTENSIONS:
        raise ParameterError(f"{path}: write_exr writes .exr; got {path.suffix!r}")
    img = np.asarray(image)
    if img.dtype == bool or not np.issubdtype(img.dtype, np.number):
        raise ParameterError(f"{path}: cannot write an EXR from dtype {img.dtype}")
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3 or img.size == 0:
        raise ParameterError(f"{path}: image must be H x W or H x W x C; got shape {np.shape(image)}")
    c = img.shape[2]
    if channel_names is None:
        defaults = {1: ["Y"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}
        if c not in defaults:
            raise ParameterError(f"{path}: give channel_names for a {c}-channel image")
        channel_names = defaults[c]
    channel_names = list(channel_names)
    if len(channel_names) != c or len(set(channel_names)) != c:
        raise ParameterError(f"{path}: need {c} distinct channel_names; got {channel_names}")
    if half:
        finite = img[np.isfinite(img)]
        if finite.size and float(np.abs(finite).max()) > _HALF_MAX:
            raise ParameterError(
                f"{path}: values up to {float(np.abs(finite).max()):g} exceed the half-float "
                f"range ({_HALF_MAX:g}); write with half=False")
    dtype = np.float16 if half else np.float32
    data = {name: np.ascontiguousarray(img[..., i].astype(dtype)) for i, name in enumerate(channel_names)}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_output(path) as tmp, OpenEXR.File(header, data) as f:
        try:
            f.write(str(tmp))
        except RuntimeError as exc:      # OpenEXR reports I/O failures (a full disk) this way
            raise OSError(f"OpenEXR could not write the file: {exc}") from exc
    return path


# ---------------------------------------------------------------------------
# Radiance HDR (RGBE)
# ---------------------------------------------------------------------------


def read_hdr(path, allow_nonfinite: bool = False) -> np.ndarray:
    """Read a Radiance ``.hdr``/``.pic`` (RGBE) file as (H, W, 3) float32 RGB."""
    path = Path(path)
    _header(path, HDR_EXTENSIONS, "a Radiance HDR image")
    img = _imread(path, cv2.IMREAD_ANYDEPTH | cv2.IMREAD_COLOR, "a Radiance HDR image")
    if img.ndim == 2:  # pragma: no cover - IMREAD_COLOR always gives 3 channels
        img = np.repeat(img[..., None], 3, axis=2)
    rgb = np.ascontiguousarray(_bgr_to_rgb(img).astype(np.float32, copy=False))
    if not allow_nonfinite:
        check_finite(rgb, path, "the image")
    return rgb


def write_hdr(path, image) -> Path:
    """Write a linear (H, W, 3) (or H x W grey) image as Radiance RGBE, atomically."""
    path = Path(path)
    if path.suffix.lower() not in HDR_EXTENSIONS:
        raise ParameterError(f"{path}: write_hdr writes .hdr/.pic; got {path.suffix!r}")
    img = _check_image_array(image, path).astype(np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    if img.shape[2] != 3:
        raise ParameterError(f"{path}: Radiance HDR holds RGB; got {img.shape[2]} channels")
    _imwrite(path, _bgr_to_rgb(img))
    return path


# ---------------------------------------------------------------------------
# Dispatch on extension
# ---------------------------------------------------------------------------


def rgb_channels(c: int, path, names: list[str] | None = None) -> list[int]:
    """Which of ``c`` channels make RGB (:func:`to_rgb`): indices, one repeated for grey."""
    if c == 1:
        return [0, 0, 0]
    if c == 3 and names is None:
        return [0, 1, 2]
    if names is not None:
        bases = [n.rpartition(".")[2].upper() for n in names]
        if c == 2 and "A" in bases:  # grey + alpha
            return [1 - bases.index("A")] * 3
        for trio in (("R", "G", "B"), ("X", "Y", "Z")):
            if all(bases.count(b) == 1 for b in trio):
                return [bases.index(b) for b in trio]
    elif c == 4:
        return [0, 1, 2]
    raise InputFileError(
        f"{path}: has {c} channels {names if names else ''} and no R, G, B; expected 1 (grey), "
        "3 (RGB) or 4 (RGBA) - re-export it as RGB")


def to_rgb(image: np.ndarray, path, names: list[str] | None = None) -> np.ndarray:
    """Reduce an (H, W, C) array read from ``path`` to (H, W, 3): one channel is
    repeated, alpha dropped. With ``names`` (an EXR's channels) three or more
    channels must include R, G, B (or X, Y, Z, as normal passes are named),
    picked by name; a file with other channels only is refused."""
    idx = rgb_channels(image.shape[2], path, names)
    if idx == [0, 1, 2] and image.shape[2] == 3:
        return image
    if idx[0] == idx[1] == idx[2]:
        return np.repeat(image[..., idx[:1]], 3, axis=2)
    return np.ascontiguousarray(image[..., idx])


def reduction_for(size, max_size: int | None) -> int:
    """The largest JPEG decode reduction (1, 2, 4, 8) that keeps the long
    side of an image of ``size`` = (width, height) at least ``max_size``."""
    if not max_size:
        return 1
    k = 1
    while k < 8 and max(size) // (2 * k) >= max_size:
        k *= 2
    return k


def _read_reduced(path: Path, header: ImageHeader, size, linear: bool, allow_nonfinite: bool) -> np.ndarray:
    """A PNG, EXR or HDR image area-averaged to ``size`` while it is decoded, a strip
    of rows at a time (:mod:`sunlit.io.image_strips`): the pixels of ``read_image``
    followed by ``cv2.resize(..., INTER_AREA)``, to float rounding."""
    W, H = header.width, header.height
    acc = None
    bgr = header.format != "exr"              # OpenCV's channel order, put right on the small result
    if header.format == "png":
        for rows, cols, pixels in png_strips(path, header):
            codes = pixels[..., None] if pixels.ndim == 2 else pixels
            codes = codes[..., :1] if codes.shape[2] == 2 else codes[..., :3]     # no alpha (as read_image)
            strip = _to_float(codes, 65535.0 if codes.dtype == np.uint16 else 255.0, linear)
            acc = acc or AreaResampler(W, H, size, strip.shape[2])
            acc.add(rows, cols, strip)
    elif header.format == "exr":
        names = sorted(header.channel_names, key=_channel_sort_key)
        idx = rgb_channels(len(names), path, names)
        bad = 0
        acc = AreaResampler(W, H, size, 3)
        for rows, channels in exr_strips(path, header, names):
            bad += int(channels.size - np.count_nonzero(np.isfinite(channels)))
            acc.add(rows, slice(None), channels[..., idx])
        if bad and not allow_nonfinite:
            what = "".join(names) if all(len(n) == 1 for n in names) else names
            raise InputFileError(
                f"{path}: contains {bad} NaN/inf values in channels {what}; "
                "fix or re-export the file (e.g. replace them with 0), "
                "or read it with allow_nonfinite=True if they are meaningful")
    else:                                   # RGBE holds finite values only
        acc = AreaResampler(W, H, size, 3)
        for rows, pixels in hdr_strips(path, header):
            acc.add(rows, slice(None), pixels)
    img = acc.result()
    if img.shape[2] == 1:
        return np.ascontiguousarray(np.repeat(img, 3, axis=2))
    return np.ascontiguousarray(img[..., ::-1] if bgr else img)


def read_image(path, linear: bool = True, allow_nonfinite: bool = False, max_size: int | None = None) -> np.ndarray:
    """Read any supported image as (H, W, 3) float32, dispatching on its format.

    ``.png .jpg .jpeg`` -> sRGB-decoded to linear (unless ``linear=False``);
    ``.exr`` -> as stored; ``.hdr .pic`` -> as stored. One channel is expanded
    to three, alpha is dropped. The header is checked first
    (:func:`~sunlit.io.image_headers.read_image_header`).

    ``max_size``: an image whose long side is larger is read reduced, which
    bounds the memory of huge photos: a JPEG is decoded at 1/2, 1/4 or 1/8 in
    the decoder (still at least ``max_size``, :func:`reduction_for`; the caller
    resizes to the exact size); a PNG, EXR or HDR is area-averaged to
    :func:`working_size` while it is decoded, a strip of rows at a time
    (what ``cv2.resize(read_image(path), working_size, INTER_AREA)`` gives, to
    float rounding, without the full image in memory).
    """
    path = Path(path)
    header = _header(path, IMAGE_EXTENSIONS, "an image")
    if max_size and max(header.size) > max_size and header.format != "jpeg":
        return _read_reduced(path, header, working_size(*header.size, max_size), linear, allow_nonfinite)
    if header.format == "jpeg" and max_size:
        return read_ldr_rgba(path, linear=linear, reduce=reduction_for(header.size, max_size))[0]
    if header.format in ("png", "jpeg"):
        return read_ldr(path, linear=linear)
    if header.format == "exr":
        names, img = read_exr_channels(path, allow_nonfinite=allow_nonfinite)
        return to_rgb(img, path, names)
    return read_hdr(path, allow_nonfinite=allow_nonfinite)


def write_image(path, image_linear, **kwargs) -> Path:
    """Write a linear image, the format chosen by extension: ``.png .jpg .jpeg``
    -> sRGB LDR (:func:`write_ldr`), ``.exr`` -> :func:`write_exr`,
    ``.hdr .pic`` -> :func:`write_hdr`. Extra keyword arguments go to the writer."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext in LDR_EXTENSIONS:
        return write_ldr(path, image_linear, **kwargs)
    if ext in EXR_EXTENSIONS:
        return write_exr(path, image_linear, **kwargs)
    if ext in HDR_EXTENSIONS:
        return write_hdr(path, image_linear, **kwargs)
    raise ParameterError(
        f"{path}: cannot choose an image format for extension {path.suffix!r}; "
        f"use one of {', '.join(IMAGE_EXTENSIONS)}")


def check_drawing(path, flag: str, photo_size, size=None) -> None:
    """An image the user drew on the photo (scribbles, strokes) must have the
    photo's size ``photo_size`` = (width, height) (``size``: the drawing's,
    read from its header when not given)."""
    w, h = size or image_size(path, flag=flag)
    if (w, h) != tuple(photo_size):
        raise InputFileError(f"{flag} {path}: is {w}x{h}, the photo {photo_size[0]}x{photo_size[1]}; "
                             "draw on an image the photo's size")


def read_drawing(path, flag: str, photo_size, working_size=None) -> np.ndarray:
    """An image the user drew on the photo (scribbles, material strokes):
    (H, W, 3) sRGB-encoded values in [0, 1], at ``working_size`` (nearest
    neighbour). Its size must be the photo's, ``photo_size`` = (width,
    height) (:func:`check_drawing`)."""
    img = read_image(path, linear=False)
    w0, h0 = photo_size
    check_drawing(path, flag, photo_size, (img.shape[1], img.shape[0]))
    if working_size is not None and tuple(working_size) != (w0, h0):
        img = cv2.resize(img, tuple(working_size), interpolation=cv2.INTER_NEAREST)
    return img


def image_size(path, flag: str | None = None) -> tuple[int, int]:
    """(width, height) of an image file as :func:`read_image` returns it,
    from its checked header (EXIF orientation applied for JPEG), without decoding."""
    return _header(Path(path), IMAGE_EXTENSIONS, "an image", flag=flag).size


def exif_fov_deg(path) -> float | None:
    """Diagonal field of view (deg) from a photo's EXIF ``FocalLengthIn35mmFilm``
    (the 35 mm-equivalent focal length, defined on the 43.27 mm diagonal), or
    None when the file has no such tag (PNG, EXR, edited or cropped images
    usually have none)."""
    from sunlit.io.image_headers import read_exif
    block = read_exif(path)             # from the header: PIL's own open would decode a PNG to find it
    if block is None:
        return None
    try:
        from PIL import Image
        exif = Image.Exif()
        exif.load(block)
        f35 = exif.get_ifd(0x8769).get(0xA405)
    except Exception:   # an EXIF block PIL cannot read: simply no prior
        return None
    try:
        f35 = float(f35)
    except (TypeError, ValueError):
        return None
    if not 8.0 <= f35 <= 2000.0:
        return None
    return float(np.degrees(2.0 * np.arctan(0.5 * np.hypot(36.0, 24.0) / f35)))


def write_sheet(path, images):
    """Linear images side by side as one sRGB picture, each tone-mapped by its own 99th percentile
    (the layers of a view: photo, reflectance, sun, sky, indirect)."""
    tiles = []
    for a in images:
        s = max(float(np.percentile(a, 99)), 1e-6)
        tiles.append(np.clip(linear_to_srgb(np.clip(a / s, 0, 1)) * 255 + 0.5, 0, 255).astype(np.uint8))
    write_picture(path, np.concatenate(tiles, axis=1))
