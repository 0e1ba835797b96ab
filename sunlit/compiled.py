"""Libraries that compile code the first time they are imported, announced instead of stalling.

pymatting (the closed-form matte of the sun matte, the multi-view propagation's Laplacian and
preconditioner) declares its numba kernels with signatures and ``cache=True``: numba compiles all of
them when ``pymatting`` is first imported and caches the machine code beside the sources (or in
``NUMBA_CACHE_DIR``). Measured on this project's 2-core machine: the first import after installing
takes 49 s, every later one 1.0 s (docs/benchmarks.md, "The first bare photo"). So sunlit imports it
through :func:`import_pymatting`, which says so on the first use, and ``sunlit demo`` (the README's
set-up command) imports it once so the first bare photo starts at once.
"""
from __future__ import annotations

import importlib.util
import logging
import os
import sys
import time
from pathlib import Path

log = logging.getLogger(__name__)

#: One kernel of pymatting's that sunlit calls (the matting Laplacian): its numba cache index file
#: (``<module>.<function>-<line>.py<ver>.nbi``) is present once pymatting's kernels were compiled.
PROBE = ("laplacian", "cf_laplacian._cf_laplacian-*.nbi")


def _cache_dirs(package: Path):
    """Where numba keeps pymatting's cache: beside the sources, else ``NUMBA_CACHE_DIR`` or the user's
    cache folder (numba's fallback when site-packages is not writable)."""
    yield package / PROBE[0] / "__pycache__"
    for root in (os.environ.get("NUMBA_CACHE_DIR"), Path.home() / ".cache" / "numba"):
        if root and Path(root).is_dir():
            yield from (p.parent for p in Path(root).rglob(PROBE[1]))


def pymatting_compiled() -> bool:
    """Whether pymatting's numba kernels are in a cache already (importing it is then quick). Decided
    from the files alone, without importing pymatting or numba."""
    spec = importlib.util.find_spec("pymatting")
    if spec is None or not spec.submodule_search_locations:
        return True                  # not installed: nothing to compile (the import's error says so)
    package = Path(next(iter(spec.submodule_search_locations)))
    return any(any(d.glob(PROBE[1])) for d in _cache_dirs(package) if d.is_dir())


def import_pymatting():
    """``import pymatting``, with one ``sunlit: ...`` line before a first import that compiles its
    kernels (about a minute on two cores, once per installation) and one after it."""
    if "pymatting" in sys.modules:
        return sys.modules["pymatting"]
    announce = not pymatting_compiled()
    if announce:
        log.info("first use of pymatting: compiling its numba kernels, once per installation "
                 "(about a minute on two cores)...")
    t0 = time.perf_counter()
    import pymatting
    if announce:
        log.info("pymatting compiled in %.0f s; later runs start at once", time.perf_counter() - t0)
    return pymatting


__all__ = ["import_pymatting", "pymatting_compiled"]
