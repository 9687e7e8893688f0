"""lcw.kernels: the compiled caches are dropped when any compiled source changes."""

from __future__ import annotations

from pathlib import Path

from lcw.kernels import compiled_sources, refresh_caches


def _package(root: Path) -> tuple[Path, Path]:
    (root / "a" / "__pycache__").mkdir(parents=True)
    (root / "b" / "__pycache__").mkdir(parents=True)
    (root / "a" / "callee.py").write_text("from numba import njit\n@njit\ndef f(x):\n    return x\n")
    (root / "b" / "caller.py").write_text("from numba import njit\n@njit\ndef g(x):\n    return x + 1\n")
    (root / "b" / "plain.py").write_text("def h(x):\n    return x\n")
    return root / "b" / "__pycache__" / "caller.g-3.py311.nbi", root / "fingerprint"


def test_compiled_sources_are_the_files_with_kernels(tmp_path: Path) -> None:
    _package(tmp_path)
    assert [p.name for p in compiled_sources(tmp_path)] == ["callee.py", "caller.py"]


def test_a_change_in_a_callee_drops_the_callers_cache(tmp_path: Path) -> None:
    cache, fingerprint = _package(tmp_path)
    assert refresh_caches(tmp_path, fingerprint)  # no fingerprint yet: caches of unknown origin go
    cache.write_bytes(b"cached")
    assert not refresh_caches(tmp_path, fingerprint)  # nothing changed: the cache stays
    assert cache.exists()
    (tmp_path / "b" / "plain.py").write_text("def h(x):\n    return 2 * x\n")
    assert not refresh_caches(tmp_path, fingerprint)  # a file without kernels does not count
    assert cache.exists()
    (tmp_path / "a" / "callee.py").write_text("from numba import njit\n@njit\ndef f(x):\n    return -x\n")
    assert refresh_caches(tmp_path, fingerprint)  # Numba itself would keep the caller's stale cache
    assert not cache.exists()
    assert not refresh_caches(tmp_path, fingerprint)


def test_the_installed_package_is_up_to_date() -> None:
    assert not refresh_caches()
