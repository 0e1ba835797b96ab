"""Output files that appear together or not at all.

An insertion writes ``OUT.png``, ``OUT.mask.png``, ``OUT.json`` (and the
outdoor method's ``OUT.envmap.exr``, ``OUT.matte.png``); a half-finished
set would mislead whoever reads it. :class:`OutputGroup` checks every path
before any work starts (not a folder, its folder exists and is writable,
not one of the inputs nor inside an input folder), then writes all files to
temporaries beside their targets and renames them as a group; on any
failure the temporaries, and whatever was already renamed, are removed.
"""
from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

from sunlit.errors import OutputFileError
from sunlit.io.atomic import output_error, temporary


def _real(p) -> Path:
    return Path(os.path.realpath(p))


def check_output_path(path, flag: str = "-o", inputs=(), input_folders=()) -> Path:
    """Refuse an output that cannot or must not be written, before any work.

    Parameters
    ----------
    path : the output file
    flag : the option that named it, for the message
    inputs : files the run reads (the output must not be one of them)
    input_folders : folders the run reads (the output must not be inside one)
    """
    path = Path(path)
    if path.is_dir():
        raise OutputFileError(f"{flag} {path}: is a folder; give a file name, e.g. {path / 'out.png'}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputFileError(f"{flag} {path}: folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputFileError(f"{flag} {path}: folder {parent} is not writable; choose another -o")
    real = _real(path)
    for f in inputs:
        if f is not None and _real(f) == real:
            raise OutputFileError(f"{flag} {path}: is an input of this run ({f}); writing it would destroy "
                                  "the input - choose another name")
    for d in input_folders:
        if d is not None and (real == _real(d) or _real(d) in real.parents):
            raise OutputFileError(f"{flag} {path}: is inside the input folder {d}; write the outputs elsewhere")
    return path


def check_output_folder(path, flag: str = "-o", inputs=(), input_folders=()) -> Path:
    """Refuse an output folder that cannot or must not be written: a file,
    a missing or read-only parent, an input folder or inside one, or a
    folder holding an input."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputFileError(f"{flag} {path}: exists and is not a folder")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputFileError(f"{flag} {path}: folder {parent} does not exist; create it first")
    if not os.access(path if path.exists() else parent, os.W_OK | os.X_OK):
        raise OutputFileError(f"{flag} {path}: is not writable; choose another folder")
    real = _real(path)
    for d in input_folders:
        if d is not None and (real == _real(d) or _real(d) in real.parents or real in _real(d).parents):
            raise OutputFileError(f"{flag} {path}: overlaps the input folder {d}; write the outputs elsewhere")
    for f in inputs:
        if f is not None and real in _real(f).parents:
            raise OutputFileError(f"{flag} {path}: holds an input of this run ({f}); write the outputs elsewhere")
    return path


def write_folder_atomically(path, write) -> list:
    """``write(tmp_folder)`` fills a temporary folder beside ``path``; then
    the folder is renamed onto ``path`` (new or empty), or its files are
    moved into the existing ``path``. On any failure the temporary folder is
    removed and ``path`` is as it was. Returns the names written."""
    import shutil
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp-{secrets.token_hex(4)}")
    try:
        with temporary(tmp):
            tmp.mkdir()
            write(tmp)
            names = sorted(p.name for p in tmp.iterdir())
            if not path.exists() or (path.is_dir() and not any(path.iterdir())):
                if path.exists():
                    path.rmdir()
                os.replace(tmp, path)
            else:
                for name in names:
                    os.replace(tmp / name, path / name)
                tmp.rmdir()
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise output_error(path, exc) from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return names


class OutputGroup:
    """Files written all or none: ``group.write({path: writer})`` calls each
    ``writer(tmp_path)`` to write its file at a temporary path, then renames
    every file onto its target."""

    def __init__(self, paths, flag: str = "-o", inputs=(), input_folders=()):
        self.paths = [check_output_path(p, flag, inputs, input_folders) for p in paths]

    def write(self, writers: dict) -> list:
        token = secrets.token_hex(4)
        staged, published = [], []
        try:
            with contextlib.ExitStack() as stack:
                for target, write in writers.items():
                    target = Path(target)
                    tmp = target.with_name(f"{target.stem}.tmp-{token}{target.suffix}")
                    stack.enter_context(temporary(tmp))
                    staged.append((tmp, target))
                    write(tmp)
                for tmp, target in staged:
                    os.replace(tmp, target)
                    published.append(target)
        except BaseException as exc:
            for tmp, _ in staged:
                with contextlib.suppress(OSError):
                    tmp.unlink()
            for target in published:
                with contextlib.suppress(OSError):
                    target.unlink()
            if isinstance(exc, OSError):
                raise output_error(staged[-1][1] if staged else "output", exc) from exc
            raise
        return published


__all__ = ["OutputGroup", "check_output_folder", "check_output_path", "write_folder_atomically"]
