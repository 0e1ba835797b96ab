"""pymatting's first import compiles its numba kernels (about a minute): sunlit announces it instead
of stalling silently, and knows from the cache files when it will not happen."""
import logging
import sys

import pytest

from sunlit import compiled


def test_the_probe_finds_the_cache_the_import_wrote():
    """After one import in this environment the kernels are cached where the probe looks (a probe of
    the wrong file name or folder is False here and would announce a compilation on every run)."""
    pytest.importorskip("pymatting")
    assert compiled.pymatting_compiled()


def test_a_compiling_first_import_is_announced_before_and_after(monkeypatch, caplog):
    pm = pytest.importorskip("pymatting")
    monkeypatch.delitem(sys.modules, "pymatting")              # as in a fresh process (restored after)
    monkeypatch.setattr(compiled, "pymatting_compiled", lambda: False)
    with caplog.at_level(logging.INFO, logger="sunlit"):
        got = compiled.import_pymatting()
    assert got.estimate_alpha_cf.__module__ == pm.estimate_alpha_cf.__module__
    lines = [r.getMessage() for r in caplog.records if r.name == "sunlit.compiled"]
    assert len(lines) == 2 and lines[0].startswith("first use of pymatting: compiling")
    assert "compiled in" in lines[1]


def test_a_cached_or_loaded_pymatting_says_nothing(monkeypatch, caplog):
    pytest.importorskip("pymatting")
    with caplog.at_level(logging.INFO, logger="sunlit"):
        compiled.import_pymatting()                          # loaded already: nothing to say
        monkeypatch.delitem(sys.modules, "pymatting")
        monkeypatch.setattr(compiled, "pymatting_compiled", lambda: True)
        compiled.import_pymatting()                          # cached: quick, nothing to say
    assert not [r for r in caplog.records if r.name == "sunlit.compiled"]


def test_an_empty_cache_is_not_taken_for_a_compiled_one(tmp_path, monkeypatch):
    """The probe decides from the files: a copy of pymatting's sources without ``__pycache__`` (a
    fresh installation) is not compiled; with the index file of the probed kernel it is."""
    import importlib.util
    import shutil
    src = importlib.util.find_spec("pymatting")
    if src is None:
        pytest.skip("pymatting not installed")
    pkg = tmp_path / "site" / "pymatting"
    shutil.copytree(next(iter(src.submodule_search_locations)), pkg,
                    ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delitem(sys.modules, "pymatting", raising=False)
    importlib.invalidate_caches()
    assert importlib.util.find_spec("pymatting").origin == str(pkg / "__init__.py")
    assert not compiled.pymatting_compiled()
    (pkg / "laplacian" / "__pycache__").mkdir()
    (pkg / "laplacian" / "__pycache__" / "cf_laplacian._cf_laplacian-5.py311.nbi").write_bytes(b"")
    assert compiled.pymatting_compiled()
