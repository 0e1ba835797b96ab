"""What the studio opens, checked before it is opened: paths under the root (each
member of a scene folder as well as the folder), uploads by their content, and
the size an image declares in its header, read without decoding it.

- :func:`resolve_under`: a path the browser names, as a real path under a folder
  (``..`` and symbolic links out refused, 403);
- :func:`check_members`: every entry of a scene folder a real file or folder
  under the root (a member that is a link out, a FIFO or a device: 403);
- :func:`sniff`: the file type from its first bytes (an upload's name is ignored);
- :func:`check_fspy`: an fSpy project (``.fspy``: its state JSON, then the photo's
  file) read as fSpy lays it out, its solved camera, and the photo it embeds
  checked as a photo is (a PNG or JPEG by content, its header's size);
- :func:`declared_size`: (width, height) from a PNG, JPEG, OpenEXR, Radiance HDR or
  TIFF header; :func:`check_pixels` refuses more than a pixel limit (413) before
  anything decodes the file, so a small file declaring 16000 x 16000 costs nothing.
"""
from __future__ import annotations

import io
import os
import re
import stat
import struct
from pathlib import Path

#: The most pixels an image the studio decodes may declare (8192 x 8192).
DEFAULT_MAX_PIXELS = 1 << 26
#: The most entries of a scene folder (and its sub-folders) checked before opening it.
MAX_MEMBERS = 4096


class StudioError(Exception):
    """A request the studio refuses: HTTP ``status`` and a one-line message."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


def resolve_under(root: Path, name: str) -> Path:
    """``name`` (relative to ``root``, or absolute inside it) as a real path inside
    ``root``; ``..`` components, and anything that resolves outside (a symlink
    out), are refused with 403. The file must exist (404)."""
    if not isinstance(name, str) or not name or "\x00" in name:
        raise StudioError(400, "give a path under the studio's folder")
    p = Path(name)
    if ".." in p.parts:
        raise StudioError(403, f"{name}: '..' is not allowed; give a path under the studio's folder")
    full = p if p.is_absolute() else root / p
    try:
        real = full.resolve(strict=True)
    except (FileNotFoundError, NotADirectoryError):
        raise StudioError(404, f"{name}: no such file or folder under the studio's folder") from None
    except (OSError, RuntimeError) as exc:
        raise StudioError(400, f"{name}: {exc}") from None
    if not real.is_relative_to(root.resolve()):
        raise StudioError(403, f"{name}: outside the studio's folder {root}")
    return real


def inside(path: Path, root: Path) -> bool:
    """Whether ``path`` resolves (links followed) to a regular file or folder under ``root``."""
    try:
        real = path.resolve()
        mode = os.stat(real).st_mode
    except (OSError, RuntimeError):
        return False
    return real.is_relative_to(root.resolve()) and (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def check_members(folder: Path, root: Path, label: str) -> None:
    """Every entry of the scene folder ``folder`` (and of its sub-folders, links not
    followed) resolves to a regular file or folder under ``root``, else 403: a member
    that is a link out of the root (dangling or not: the message is the same), a FIFO
    or a device is never opened."""
    count = 0
    for top, dirs, names in os.walk(folder):
        for n in dirs + names:
            count += 1
            if count > MAX_MEMBERS:
                raise StudioError(403, f"{label}: holds more than {MAX_MEMBERS} files; open a scene folder")
            if not inside(Path(top) / n, root):
                rel = (Path(top) / n).relative_to(folder)
                raise StudioError(403, f"{label}/{rel}: leads outside the studio's folder or is not a regular "
                                       "file; copy the file into the scene folder")


def sniff(head: bytes, size: int | None = None) -> str | None:
    """The file type from its first bytes ``head`` (64 KiB is enough) and its
    ``size`` in bytes (default ``len(head)``): an image or mesh suffix, or None."""
    size = len(head) if size is None else size
    if head.startswith(b"\x89PNG\r\n\x1a\n"):
        return ".png"
    if head.startswith(b"\xff\xd8\xff"):
        return ".jpg"
    if head.startswith(b"\x76\x2f\x31\x01"):
        return ".exr"
    if head.startswith((b"#?RADIANCE", b"#?RGBE")):
        return ".hdr"
    if head.startswith((b"II*\x00", b"MM\x00*")):
        return ".tif"
    if head.startswith(b"ply") and head[3:4] in (b"\n", b"\r"):
        return ".ply"
    if head.startswith(b"glTF"):
        return ".glb"
    if head.startswith(b"fspy"):                     # fSpy's project header (sunlit.io.fspy)
        return ".fspy"
    text = head[:512].lstrip()
    if text.startswith(b"{") and b'"asset"' in head[:65536]:
        return ".gltf"
    if text.startswith(b"solid"):
        return ".stl"
    if len(head) >= 84 and size == 84 + 50 * int.from_bytes(head[80:84], "little"):
        return ".stl"
    try:
        lines = [ln.strip() for ln in head[:65536].decode("ascii").splitlines() if ln.strip()]
    except UnicodeDecodeError:
        return None
    keys = ("v ", "vn ", "vt ", "f ", "#", "o ", "g ", "s ", "mtllib", "usemtl", "l ")
    if lines and all(ln.startswith(keys) for ln in lines[:200]) and any(ln.startswith("v ") for ln in lines):
        return ".obj"
    return None


# ---------------------------------------------------------------------------
# Image sizes from headers
# ---------------------------------------------------------------------------

_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
_HDR_SIZE = re.compile(rb"^[-+]([XY])\s+(\d+)\s+[-+]([XY])\s+(\d+)\s*$")


def _read(f, n: int) -> bytes:
    data = f.read(n)
    if len(data) != n:
        raise ValueError("the header ends early")
    return data


def _png(f):
    head = _read(f, 24)                  # signature, IHDR length and type, width, height (PNG 11.2.2)
    if head[12:16] != b"IHDR":
        raise ValueError("no IHDR chunk first")
    return struct.unpack(">II", head[16:24])


def _jpeg(f):
    f.seek(2)
    for _ in range(10000):               # the segments before the frame header (APPn, DQT, ...)
        marker = _read(f, 2)
        while marker[1] == 0xFF:         # fill bytes
            marker = marker[1:] + _read(f, 1)
        if marker[0] != 0xFF:
            raise ValueError("a segment does not start with a marker")
        m = marker[1]
        if m in (0x01, *range(0xD0, 0xD8)):
            continue
        if m in (0xD9, 0xDA):
            break
        (length,) = struct.unpack(">H", _read(f, 2))
        if m in _JPEG_SOF:               # SOFn: precision, height, width (ITU T.81 B.2.2)
            _, h, w = struct.unpack(">BHH", _read(f, 5))
            return w, h
        f.seek(length - 2, io.SEEK_CUR)
    raise ValueError("no frame header before the image data")


def _exr(f):
    (version,) = struct.unpack("<I", _read(f, 8)[4:])
    multipart = bool(version & 0x1000)
    best = None
    for _ in range(64):                  # headers: one, or one per part, ended by an empty one
        window = None
        for _ in range(10000):           # attributes: name, type, size, value (OpenEXR file layout)
            name = _cstring(f)
            if not name:
                break
            _cstring(f)
            (size,) = struct.unpack("<i", _read(f, 4))
            if size < 0:
                raise ValueError("an attribute of negative size")
            if name == b"dataWindow" and size == 16:
                x0, y0, x1, y1 = struct.unpack("<iiii", _read(f, 16))
                window = (x1 - x0 + 1, y1 - y0 + 1)
            else:
                f.seek(size, io.SEEK_CUR)
        if window is None:
            if best is None:
                raise ValueError("no dataWindow")
            break
        best = window if best is None or window[0] * window[1] > best[0] * best[1] else best
        if not multipart:
            break
    return best


def _cstring(f) -> bytes:
    out = bytearray()
    while len(out) <= 256:
        c = _read(f, 1)
        if c == b"\x00":
            return bytes(out)
        out += c
    raise ValueError("a name longer than 255 bytes")


def _hdr(f):
    for _ in range(256):                 # header lines, a blank line, then the resolution (Radiance RGBE)
        line = f.readline(4096)
        if not line:
            break
        m = _HDR_SIZE.match(line)
        if m:
            a, b = int(m.group(2)), int(m.group(4))
            return (b, a) if m.group(1) == b"Y" else (a, b)
    raise ValueError("no resolution line")


def _tiff(f):
    order = {b"II": "<", b"MM": ">"}[_read(f, 2)]
    _, offset = struct.unpack(order + "HI", _read(f, 6))
    f.seek(offset)
    (count,) = struct.unpack(order + "H", _read(f, 2))
    size = {}
    for _ in range(min(count, 4096)):    # IFD0 entries: tag, type, count, value (TIFF 6.0 section 2)
        tag, kind, _n, value = struct.unpack(order + "HHI4s", _read(f, 12))
        if tag in (256, 257):
            size[tag] = struct.unpack(order + ("H" if kind == 3 else "I"), value[:2 if kind == 3 else 4])[0]
    if len(size) != 2:
        raise ValueError("no ImageWidth and ImageLength")
    return size[256], size[257]


_READERS = {".png": _png, ".jpg": _jpeg, ".exr": _exr, ".hdr": _hdr, ".tif": _tiff}


def declared_size(f, kind: str) -> tuple[int, int]:
    """(width, height) the header of an image declares, read from the binary file
    ``f`` (seekable; left at its start) without decoding: ``kind`` is the suffix
    :func:`sniff` gave (".png", ".jpg", ".exr", ".hdr", ".tif"). An OpenEXR of
    several parts gives its largest. Raises ValueError when the header declares
    none (truncated, damaged)."""
    try:
        f.seek(0)
        w, h = _READERS[kind](f)
    except (KeyError, struct.error) as exc:
        raise ValueError(f"unreadable header ({exc})") from None
    finally:
        f.seek(0)
    if w <= 0 or h <= 0:
        raise ValueError(f"declares {w}x{h} pixels")
    return int(w), int(h)


def check_pixels(f, kind: str, max_pixels: int, label: str) -> tuple[int, int]:
    """The declared size of an image (:func:`declared_size`), refused (413) when it
    is over ``max_pixels``, and (415) when the header declares none."""
    try:
        w, h = declared_size(f, kind)
    except ValueError as exc:
        raise StudioError(415, f"{label}: not a readable {kind[1:].upper()} header ({exc})") from None
    if w * h > max_pixels:
        raise StudioError(413, f"{label}: declares {w}x{h} pixels, more than the studio decodes "
                               f"({max_pixels / 1e6:.0f} megapixels); reduce it first")
    return w, h


def check_image_file(path: Path, max_pixels: int, label: str) -> tuple[int, int]:
    """:func:`check_pixels` of an image file on disk (a photo or a scene folder's image)."""
    with open(path, "rb") as f:
        kind = sniff(f.read(65536), os.fstat(f.fileno()).st_size)
        if kind not in _READERS:
            raise StudioError(415, f"{label}: not a picture (PNG, JPEG, EXR, HDR, TIFF) by its content")
        return check_pixels(f, kind, max_pixels, label)


# ---------------------------------------------------------------------------
# fSpy projects
# ---------------------------------------------------------------------------

#: The most bytes of an fSpy project the studio reads (its state is kilobytes, the rest the photo's file).
MAX_FSPY_BYTES = 256 << 20


def check_fspy(data: bytes, max_pixels: int, label: str) -> tuple[bytes, str]:
    """The photo an fSpy project's bytes ``data`` embed, and its suffix (".png", ".jpg"):
    fSpy's header, lengths and state JSON and its solved camera
    (:func:`sunlit.io.fspy.parse_fspy`, :func:`~sunlit.io.fspy.camera_from_state`), the
    photo a PNG or JPEG by its content (:func:`sniff`) whose header declares the
    camera's image size and at most ``max_pixels`` (:func:`check_pixels`). A project
    that is not so is refused (415, one line naming ``label``; 413 over the pixels)."""
    from sunlit.errors import InputFileError
    from sunlit.io.fspy import camera_from_state, parse_fspy
    try:
        state, image = parse_fspy(data, label)
        camera, _ = camera_from_state(state, label)
    except InputFileError as exc:            # its messages name the command line's flag: the file here
        raise StudioError(415, str(exc).removeprefix("--camera ")) from None
    kind = sniff(image[:65536], len(image))
    if kind not in (".png", ".jpg"):
        raise StudioError(415, f"{label}: the photo the fSpy project embeds is not a PNG or JPEG by its content")
    w, h = check_pixels(io.BytesIO(image), kind, max_pixels, f"{label} (its photo)")
    if (w, h) != (camera.width, camera.height):
        raise StudioError(415, f"{label}: its photo is {w} x {h} pixels, its camera is for "
                               f"{camera.width} x {camera.height}")
    return image, kind


def check_fspy_file(path: Path, max_pixels: int, label: str) -> tuple[bytes, str]:
    """:func:`check_fspy` of a project file on disk (refused over ``MAX_FSPY_BYTES``, 413)."""
    with open(path, "rb") as f:
        if os.fstat(f.fileno()).st_size > MAX_FSPY_BYTES:
            raise StudioError(413, f"{label}: an fSpy project larger than {MAX_FSPY_BYTES >> 20} MiB")
        return check_fspy(f.read(MAX_FSPY_BYTES + 1), max_pixels, label)


__all__ = ["DEFAULT_MAX_PIXELS", "MAX_FSPY_BYTES", "StudioError", "check_fspy", "check_fspy_file", "check_image_file",
           "check_members", "check_pixels", "declared_size", "inside", "resolve_under", "sniff"]
