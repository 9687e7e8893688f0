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


def test_a_c_function_called_by_address_is_the_function() -> None:
    # libm's sin and pow through lcw.kernels.ccall, from compiled code, against Python's math.sin and **
    # (which call the same libm): the same doubles, also where pow(x, 2) is not x * x.
    import ctypes
    import ctypes.util
    import math
    import random

    import numpy as np

    from lcw.kernels import njit
    from lcw.kernels.ccall import call_d_d, call_d_dd

    libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
    sin, pow_ = (ctypes.cast(f, ctypes.c_void_p).value for f in (libm.sin, libm.pow))

    @njit
    def both(fs, fp, xs, out):
        for i in range(xs.shape[0]):
            out[i, 0] = call_d_d(fs, xs[i])
            out[i, 1] = call_d_dd(fp, out[i, 0], 2.0)

    rng = random.Random(3)
    xs = np.array([math.pi * rng.random() for _ in range(20000)])
    out = np.empty((len(xs), 2))
    both(sin, pow_, xs, out)
    assert [math.sin(x) for x in xs] == out[:, 0].tolist()
    assert [math.sin(x) ** 2 for x in xs] == out[:, 1].tolist()
    assert any(s**2 != s * s for s in out[:, 0])  # (so the call matters)
