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


def spawned_entry(path, target, *args):
    """The entry point of a long-lived spawned worker (the studio's render worker):
    the parent's ``sys.path`` less Blender's folders (``path``: :func:`clean_path` in
    the parent), the signal guard and a temporary folder of its own, then ``target(*args)``."""
    _init(path, None, ())
    return target(*args)


def clean_path() -> list:
    """``sys.path`` without the folders ``import bpy`` added (for a spawned worker)."""
    return _clean_path()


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


def ray_connect(address: str, num_cpus: int) -> bool:
    """Start or join Ray: ``local`` starts an instance on this machine with ``num_cpus``;
    ``auto`` joins the cluster this machine belongs to; ``HOST:PORT`` joins that head. An
    address that does not answer within 5 s is a ParameterError (ray.init itself would keep
    retrying). Returns whether this call connected (False: Ray was initialised already)."""
    import socket

    from sunlit.errors import MissingDependencyError, ParameterError
    try:
        import ray
    except ImportError as e:  # pragma: no cover - a dependency of sunlit
        raise MissingDependencyError(f"--ray needs the ray package ({e}); pip install 'ray[default]'") from e
    if ray.is_initialized():
        return False
    quiet = {"include_dashboard": False, "log_to_driver": False, "logging_level": "ERROR"}
    if address == "local":
        ray.init(num_cpus=max(1, int(num_cpus)), **quiet)
        return True
    if address != "auto":
        host, _, port = address.rpartition(":")
        host = host.replace("ray://", "") or "127.0.0.1"
        try:
            with socket.create_connection((host, int(port)), timeout=5):
                pass
        except (OSError, ValueError):
            raise ParameterError(f"--ray {address}: no Ray head answers there (give HOST:PORT of a running "
                                 "cluster's head, 'auto' on a cluster node, or 'local')") from None
    try:
        ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise ParameterError(f"--ray {address}: cannot join a Ray cluster ({str(e).splitlines()[0]}); start one "
                             "with `ray start --head` or use --ray local") from None
    return True


def map_in_ray(fn, items, num_cpus: int = 1, retries: int = 3) -> Iterator:
    """``fn(item)`` for every item as Ray tasks of ``num_cpus`` CPUs each (retried ``retries``
    times when a worker dies), yielded as they complete. Workers are reused: ``fn`` must reset
    any state it keeps (the renderer starts every scene from factory settings). On an error or
    interruption the pending tasks are cancelled."""
    import ray
    task = ray.remote(num_cpus=num_cpus, max_retries=retries)(fn)
    pending = [task.remote(it) for it in items]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise


__all__ = ["clean_path", "map_in_processes", "map_in_ray", "ray_connect", "spawned_entry"]
