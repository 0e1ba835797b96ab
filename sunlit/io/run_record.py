"""The record of a run that reproduces it: the ``run`` object every JSON record carries.

Every record sunlit writes or prints (``OUT.json`` of an insertion, a layers
folder's ``record.json``, ``lights.json``, ``dataset.json``, a benchmark case's ``case.json``, the JSON of
``sunlit sun`` / ``calibrate`` / ``decompose``, the benchmarks' results) holds
``"run"`` (docs/SPEC.md, "The run record")::

    {"called_as": "command line" | "studio" | "python",
     "command_line": ["sunlit", "insert", ...],     # sys.argv as run (the studio: its line), else null
     "call": "sunlit.insert(...)",                  # the facade's call (python), else null
     "cwd": "/home/me/photos",                      # where it ran (relative paths are from there)
     "sunlit_version": "0.1.0",
     "inputs": [{"option": "--object", "path": "bunny.ply", "sha256": "...", "bytes": 1234}, ...],
     "options": {...}}                              # the request after defaults, as JSON

The command line sets :func:`command_line` around the command; the facade's
functions set :func:`facade_call` (the outermost call wins: the command line's
call of the facade is recorded as the command line). Inputs are the request's
input paths (:meth:`sunlit.options.schema.OptionGroup.paths`); a folder is
the files read in it (a scene folder's SPEC files; otherwise every file under
it, at most :data:`MAX_FOLDER_FILES`), each hashed streaming.
"""
from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import hashlib
import math
import os
import sys
from pathlib import Path

#: How the current run was called: ("command line" or "studio", argv) or ("python", call text); None: not known.
_CALLED: contextvars.ContextVar = contextvars.ContextVar("sunlit_run_called", default=None)
#: The most files of one input folder listed (a larger folder lists these and says how many it holds).
MAX_FOLDER_FILES = 10_000
#: The files of a SPEC scene folder (docs/SPEC.md "A scene folder"): what ``--scene DIR`` reads.
SCENE_FILES = ("image.png", "image.exr", "image.jpg", "image.jpeg", "camera.json", "depth.exr", "normal.exr",
               "albedo.exr", "shading.exr", "shading_sun.exr", "shading_env.exr", "envmap.exr", "envmap.hdr",
               "lighting.json")


@contextlib.contextmanager
def command_line(argv, called_as: str = "command line"):
    """While the command runs: it was called as ``argv`` (``["sunlit", "insert", ...]``); ``called_as``
    "studio" for a studio render, which runs the request that command line makes."""
    token = _CALLED.set((called_as, [str(a) for a in argv]))
    try:
        yield
    finally:
        _CALLED.reset(token)


@contextlib.contextmanager
def facade_call(name: str, args=(), kwargs=None):
    """While ``sunlit.NAME(*args, **kwargs)`` runs (unless the command line or an outer call
    is already recorded): it was called so."""
    if _CALLED.get() is not None:
        yield
        return
    parts = [repr(_plain(a)) for a in args] + [f"{k}={_plain(v)!r}" for k, v in (kwargs or {}).items()]
    token = _CALLED.set(("python", f"sunlit.{name}({', '.join(parts)})"))
    try:
        yield
    finally:
        _CALLED.reset(token)


def file_sha256(path, block: int = 1 << 20) -> str:
    """The SHA-256 of the file's bytes (hex), read in blocks; a path that is not a regular file is
    refused (:func:`sunlit.io.files.open_input`: a FIFO would never end)."""
    from sunlit.io.files import open_input
    h = hashlib.sha256()
    with open_input(path, "input file") as f:
        for chunk in iter(lambda: f.read(block), b""):
            h.update(chunk)
    return h.hexdigest()


def _plain(v):
    """``v`` as JSON values: dataclasses as objects, paths as text, tuples and arrays as lists,
    non-finite numbers as null; anything else as its text."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if v is None or isinstance(v, (bool, str, int)):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if hasattr(v, "tolist"):                     # numpy arrays and scalars
        return _plain(v.tolist())
    if isinstance(v, (list, tuple, set, frozenset)):
        return [_plain(x) for x in v]
    return str(v)


def options_json(request) -> dict:
    """The request (an option-group dataclass, nested groups included) after defaults, as JSON."""
    return _plain(request)


def folder_files(folder: Path, option: str = "") -> list[Path]:
    """The files a run reads in an input folder: a scene folder's SPEC files (``--scene``; a benchmark
    case's ``scene``), else
    every regular file under it (sorted, at most :data:`MAX_FOLDER_FILES`)."""
    if option in ("--scene", "scene"):
        return [folder / n for n in SCENE_FILES if (folder / n).is_file()]
    out = []
    for root, dirs, files in os.walk(folder):
        dirs.sort()
        out += [Path(root) / f for f in sorted(files) if (Path(root) / f).is_file()]
        if len(out) >= MAX_FOLDER_FILES:
            break
    return out[:MAX_FOLDER_FILES]


def input_entry(option: str, path) -> dict:
    """One input file: the option that named it (or its folder), its path, SHA-256 and size."""
    p = Path(path)
    return {"option": option, "path": os.fspath(p), "sha256": file_sha256(p), "bytes": p.stat().st_size}


def inputs_json(inputs) -> list[dict]:
    """``(option, path)`` pairs as :func:`input_entry` rows, folders as their files, a mesh with the
    files it names (an OBJ's MTL and textures, a glTF's buffers and images); paths that are not
    there (a folder's missing optional file, a name that is not a file) are left out."""
    from sunlit.io.meshes import referenced_files
    rows, seen = [], set()
    for option, path in inputs:
        if path is None:
            continue
        p = Path(path)
        files = folder_files(p, option) if p.is_dir() else [p, *referenced_files(p)] if p.is_file() else []
        for f in files:
            key = os.path.realpath(f)
            if key in seen:
                continue
            seen.add(key)
            with contextlib.suppress(OSError):
                rows.append(input_entry(option, f))
    return rows


def run_record(request=None, inputs=None, options=None) -> dict:
    """The ``run`` object (module docstring) of ``request`` (an option group): its input paths
    (``inputs``: (option, path) pairs instead, or besides when ``request`` is given) and its options
    (``options``: a JSON-ready dict instead)."""
    # sunlit.__version__: the package is imported before any of its modules (read so, not imported, since
    # the package's facade imports the layers above this one)
    __version__ = sys.modules["sunlit"].__version__
    called = _CALLED.get()
    how, what = called if called is not None else ("python", None)
    pairs = list(request.paths(output=False)) if request is not None and hasattr(request, "paths") else []
    pairs += list(inputs or [])
    return {"called_as": how, "command_line": what if how in ("command line", "studio") else None,
            "call": what if how == "python" else None, "cwd": os.getcwd(), "sunlit_version": __version__,
            "inputs": inputs_json(pairs),
            "options": _plain(options) if options is not None else options_json(request) if request is not None
            else {}}


__all__ = ["MAX_FOLDER_FILES", "SCENE_FILES", "command_line", "facade_call", "file_sha256", "folder_files",
           "input_entry", "inputs_json", "options_json", "run_record"]
