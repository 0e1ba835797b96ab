"""Atomic file output: a file either appears complete or not at all.

Every writer in sunlit writes to a temporary file beside the target (same
directory, same extension, so format-by-extension writers such as OpenCV and
OpenEXR still pick the right format) and renames it onto the target with
:func:`os.replace`, which is atomic on POSIX and Windows within one file
system. An interrupted or failing write leaves the old file (or nothing)
in place, never a half-written one.
"""
from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import secrets
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from sunlit.errors import OutputFileError

#: Temporary files and folders to remove if the process is interrupted
#: (SIGINT / SIGTERM during a render: see :func:`remove_temporaries`).
_TEMPORARIES: set = set()


@contextlib.contextmanager
def temporary(path) -> Iterator[Path]:
    """Register ``path`` (a temporary file or folder) for removal on an
    interruption while the block runs; it is not removed on normal exit."""
    p = Path(path)
    _TEMPORARIES.add(p)
    if _GUARD.get("stopping"):
        # the signal watchdog is already removing the temporaries and ending the process: a
        # temporary made now (after it listed them) would be left behind, so it goes at once
        remove_temporaries()
        wait_for_exit()
    try:
        yield p
    finally:
        _TEMPORARIES.discard(p)


def made_temporary(path) -> None:
    """Call right after making a registered temporary: if the signal watchdog has started
    meanwhile (it may have removed the temporaries before this one existed), remove it now
    and wait for the process to end."""
    if _GUARD.get("stopping"):
        remove_temporaries()
        wait_for_exit()


def register_temporary(path) -> Path:
    """Register ``path`` for removal on an interruption for the rest of the process (a
    worker's own temporary folder); see :func:`temporary` for a block."""
    p = Path(path)
    _TEMPORARIES.add(p)
    return p


def remove_temporaries(attempts: int = 10) -> None:
    """Remove every registered temporary (best effort; safe from a signal
    watchdog thread). A folder is removed again while it still exists (up to
    ``attempts`` times, 20 ms apart): the main thread may still be writing
    into it (a render writing its textures) while the watchdog removes it,
    and a file created after ``rmtree`` listed the folder keeps it alive."""
    import time
    for p in list(_TEMPORARIES):
        if p.is_dir() and not p.is_symlink():
            for _ in range(attempts):
                shutil.rmtree(p, ignore_errors=True)
                if not p.exists():
                    break
                time.sleep(0.02)
        else:
            with contextlib.suppress(OSError):
                p.unlink()


_GUARD: dict = {}


def _blender_session_folder():
    bpy = sys.modules.get("bpy")
    try:
        return getattr(getattr(bpy, "app", None), "tempdir", None) or None
    except Exception:      # a half-imported bpy: nothing to remove
        return None


def _watch(r, err, signals):
    """The watchdog: on SIGINT / SIGTERM remove the temporaries (and
    Blender's session folder) and end the process at once."""
    while True:
        b = os.read(r, 1)
        if not b or b[0] == 0:                 # 0: a local guard's block ended normally
            return
        if b[0] in signals:
            break
    _GUARD["stopping"] = True
    _stop_children(b[0])
    remove_temporaries()
    folder = _blender_session_folder()
    if folder:
        shutil.rmtree(folder, ignore_errors=True)
    os.write(err, b"\nsunlit: interrupted; temporary files removed, nothing written\n")
    os._exit(128 + b[0])


def _stop_children(signum, wait_s: float = 10.0) -> None:
    """Pass the signal on to this process's worker processes (each removes
    its own temporaries and exits) and wait for them."""
    if "multiprocessing" not in sys.modules:
        return
    import multiprocessing as mp
    kids = mp.active_children()
    for k in kids:
        with contextlib.suppress(OSError):
            os.kill(k.pid, signum)
    for k in kids:
        k.join(wait_s)


def stopping() -> bool:
    """Whether a signal is being handled: the process is about to end (the
    main thread should wait instead of reporting the errors this causes,
    e.g. its worker processes ending)."""
    return bool(_GUARD.get("stopping"))


def wait_for_exit(timeout_s: float = 30.0) -> None:
    """Block while the signal watchdog cleans up and ends the process."""
    import time
    time.sleep(timeout_s)


def install_exit_on_signal() -> bool:
    """For the rest of the process, SIGINT / SIGTERM remove the registered
    temporaries (and Blender's session folder) and end the process at once
    with status 130 / 143, wherever the main thread is.

    Python runs signal handlers only in the main thread between bytecodes:
    not during a Cycles render (a C call that holds no Python frame, seconds
    or minutes long), and a KeyboardInterrupt or SystemExit raised inside
    one of Blender's Python callbacks is swallowed, or ends the process
    without running ``finally`` blocks. A watchdog thread, woken through
    :func:`signal.set_wakeup_fd`, does the cleanup and ``os._exit`` instead
    (the render releases the GIL). Every temporary file or folder sunlit
    makes is registered (:func:`temporary`), so nothing is left. The CLI
    installs it; so do worker processes. Returns False off the main thread.
    """
    import signal
    import threading
    if _GUARD:
        return True
    if threading.current_thread() is not threading.main_thread():
        return False
    signals = (signal.SIGINT, signal.SIGTERM)
    r, w = os.pipe()
    os.set_blocking(w, False)
    signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    for sig in signals:
        signal.signal(sig, lambda *_: None)
    threading.Thread(target=_watch, args=(r, os.dup(2), signals), daemon=True).start()
    _GUARD["pipe"] = (r, w)
    return True


@contextlib.contextmanager
def exit_on_signal() -> Iterator[None]:
    """:func:`install_exit_on_signal` for the block only (a library user's
    render); nothing to do when the process-wide guard is installed.
    Only usable from the main thread; elsewhere the block runs unguarded."""
    import signal
    import threading
    if _GUARD or threading.current_thread() is not threading.main_thread():
        yield
        return
    signals = (signal.SIGINT, signal.SIGTERM)
    err = os.dup(2)                       # the real stderr, even if the block redirects fd 2
    r, w = os.pipe()
    os.set_blocking(w, False)
    old_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    old = {s: signal.signal(s, lambda *_: None) for s in signals}
    t = threading.Thread(target=_watch, args=(r, err, signals), daemon=True)
    t.start()
    try:
        yield
    finally:
        signal.set_wakeup_fd(old_fd)
        for sig, handler in old.items():
            signal.signal(sig, handler)
        os.write(w, b"\0")
        t.join()
        for fd in (r, w, err):
            os.close(fd)


def output_error(path, exc: OSError) -> OutputFileError:
    """A one-line OutputFileError for an OSError writing ``path``."""
    why = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded",
           errno.EROFS: "the file system is read-only", errno.EACCES: "permission denied",
           errno.EPERM: "permission denied", errno.EFBIG: "the file is too large for the device",
           errno.EISDIR: "it is a folder", errno.ENOENT: "its folder does not exist"}.get(
        exc.errno, exc.strerror or str(exc))
    return OutputFileError(f"{path}: cannot be written ({why}); nothing was written - free space, "
                           "fix the permissions or choose another -o")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` on success.

    The temporary name keeps the extension: ``out.png`` -> ``out.tmp-1a2b3c4d.png``.
    The body must create the file at the yielded path. If the body raises, the
    temporary file is removed and the exception propagates; ``path`` is left
    untouched. Missing parent directories are created.

    Example
    -------
    >>> with atomic_output("out.png") as tmp:   # doctest: +SKIP
    ...     cv2.imwrite(str(tmp), image)
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise output_error(path, exc) from exc
    # Not created here (mkstemp would give the final file mode 0600): the
    # writer creates it with the usual umask-derived permissions.
    tmp = path.with_name(f"{path.stem}.tmp-{secrets.token_hex(4)}{path.suffix}")
    try:
        with temporary(tmp):
            yield tmp
            if not tmp.exists():
                raise OutputFileError(f"{path}: the writer produced no file; nothing was written - "
                                      "check the free space and permissions of the folder")
            os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise output_error(path, exc) from exc
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return ``path``."""
    path = Path(path)
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    return path


def to_jsonable(obj: Any) -> Any:
    """Turn numpy arrays/scalars, tuples and paths into plain JSON values.

    Non-finite floats (NaN, inf) become ``null`` so that the output is strict
    JSON that every reader accepts.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as JSON (indent=2) to ``path`` atomically; return ``path``.

    numpy arrays become (nested) lists, numpy scalars Python numbers; NaN/inf
    become ``null`` (see :func:`to_jsonable`).
    """
    text = json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n"
    return atomic_write_text(path, text)
