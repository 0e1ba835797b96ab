"""Work in spawned processes that stops cleanly: the frames of an animation,
the cases of a benchmark.

``import bpy`` appends Blender's script folders (holding a pure-Python
``bpy`` package) to ``sys.path``; a spawned worker inherits the parent's
path and would then import that one and fail on ``_bpy``, so workers start
without those folders. On any error or interruption (Ctrl-C, SIGTERM as
``SystemExit``) the pending work is cancelled and the workers are
terminated at once instead of finishing their renders (each worker's own
render guard removes its temporary files).
"""
from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed


def _clean_path() -> list:
    marks = (f"{os.sep}bpy{os.sep}", f"{os.sep}blender{os.sep}")
    return [p for p in sys.path if not any(m in p for m in marks)]


def _own_temporary_folder() -> None:
    """Give this worker a folder of its own for every temporary file, Blender's session
    folder included (``TMPDIR``, read when ``bpy`` is imported), registered before anything
    is made in it: a worker stopped at any moment — even while importing ``bpy`` or between
    making a folder and registering it — then leaves nothing behind. Removed at exit."""
    import shutil
    import tempfile
    from multiprocessing import util

    from sunlit.io.atomic import register_temporary
    folder = tempfile.mkdtemp(prefix="sunlit-worker-")
    register_temporary(folder)
    os.environ["TMPDIR"] = folder
    tempfile.tempdir = folder
    util.Finalize(None, shutil.rmtree, args=(folder, True), exitpriority=0)


def _init(path, initializer, initargs):
    from sunlit.io.atomic import install_exit_on_signal
    sys.path[:] = path
    install_exit_on_signal()          # terminated mid-work: the worker's temporaries go too
    _own_temporary_folder()
    if initializer is not None:
        initializer(*initargs)


def map_in_processes(fn, items, jobs: int, initializer=None, initargs=(), ordered: bool = True) -> Iterator:
    """``fn(item)`` for every item in ``jobs`` spawned processes; yields the
    results in order (or as they complete, ``ordered=False``)."""
    import multiprocessing as mp
    ex = ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"), initializer=_init,
                             initargs=(_clean_path(), initializer, initargs))
    try:
        futures = [ex.submit(fn, item) for item in items]
        for fut in (futures if ordered else as_completed(futures)):
            yield fut.result()
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        for child in mp.active_children():
            child.terminate()
        for child in mp.active_children():
            child.join(5)
        raise
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


__all__ = ["map_in_processes"]
