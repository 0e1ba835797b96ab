"""Opening input files safely: what a path points to is checked before it is
read (a missing file, a dangling or looping symbolic link, a folder, a FIFO
or device that would block or never end, a file too large to be what it
claims), text is read with a size limit, and JSON with a bounded nesting
depth. Every problem is an :class:`~sunlit.errors.InputFileError` naming the
file and saying what to do.
"""
from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

from sunlit.errors import InputFileError

#: Largest JSON file sunlit reads (camera.json, lighting.json, keyframes, records).
MAX_JSON_BYTES = 16 << 20
#: Deepest JSON nesting sunlit reads (its own files nest 4 levels or fewer).
MAX_JSON_DEPTH = 32


def check_input_file(path, what: str = "file", max_bytes: int | None = None, flag: str | None = None) -> Path:
    """``path`` as a Path, after checking that it is a readable regular file
    (following symbolic links) of at most ``max_bytes``.

    Raises
    ------
    InputFileError
        ``"[<flag>] <path>: <what> not found; ..."``, a dangling or looping link,
        a folder, a FIFO / socket / device, unreadable, or too large.
    """
    path = Path(path)
    label = f"{flag} {path}" if flag else str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if os.path.islink(path):
            raise InputFileError(f"{label}: is a symbolic link to {os.readlink(path)!r}, which does not "
                                 f"exist; fix or remove the link") from None
        raise InputFileError(f"{label}: {what} not found; check the path") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputFileError(f"{label}: symbolic links loop; fix or remove the link") from None
        raise InputFileError(f"{label}: cannot be read ({exc.strerror}); check the path") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{label}: is a folder; give the path of the {what}")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{label}: is not a regular file (a FIFO, socket or device); "
                             f"give the path of the {what} on disk")
    if not os.access(path, os.R_OK):
        raise InputFileError(f"{label}: is not readable (permission denied); check its permissions")
    if max_bytes is not None and st.st_size > max_bytes:
        raise InputFileError(f"{label}: is {st.st_size / 1e6:.1f} MB, more than a {what} should be "
                             f"({max_bytes / 1e6:.0f} MB at most); check that it is the right file")
    return path


def optional_input(path) -> Path | None:
    """``path`` if something is there (a file, or a link, even a broken
    one, which :func:`check_input_file` then reports), else None: for the
    optional files of a scene folder, where "absent" must not hide a broken
    link."""
    path = Path(path)
    return path if (os.path.lexists(path)) else None


def read_text(path, what: str = "text file", max_bytes: int = MAX_JSON_BYTES, flag: str | None = None) -> str:
    """The UTF-8 text of a file of at most ``max_bytes``."""
    path = check_input_file(path, what, max_bytes=max_bytes, flag=flag)
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise InputFileError(f"{path}: cannot be read ({exc.strerror}); replace the file") from None
    if len(data) > max_bytes:
        raise InputFileError(f"{path}: is larger than {max_bytes / 1e6:.0f} MB; check that it is the right file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{path}: is not UTF-8 text ({exc.reason} at byte {exc.start}); "
                             "replace the file") from None


def _depth(obj, limit: int) -> int:
    """Nesting depth of parsed JSON, iteratively (stops past ``limit``)."""
    deepest, stack = 0, [(obj, 1)]
    while stack:
        o, d = stack.pop()
        if isinstance(o, (dict, list)):
            deepest = max(deepest, d)
            if deepest > limit:
                return deepest
            stack.extend((v, d + 1) for v in (o.values() if isinstance(o, dict) else o))
    return deepest


def read_json(path, what: str = "JSON file", max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH,
              flag: str | None = None):
    """Parse a JSON file (at most ``max_bytes``, nested at most
    ``max_depth`` deep); anything else is an InputFileError naming it."""
    text = read_text(path, what, max_bytes, flag=flag)
    label = f"{flag} {path}" if flag else str(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputFileError(f"{label}: is not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno}); "
                             "fix the syntax") from None
    except RecursionError:
        data = None
    if data is None and text.strip() != "null" or _depth(data, max_depth) > max_depth:
        raise InputFileError(f"{label}: nests deeper than {max_depth} levels; this is not a sunlit {what}")
    return data


__all__ = ["MAX_JSON_BYTES", "MAX_JSON_DEPTH", "check_input_file", "optional_input", "read_json", "read_text"]
