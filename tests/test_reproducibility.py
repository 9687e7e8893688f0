"""Bit-reproducible runs: the same QP gives the same bits on every ProxSuite object (lcw.rhc.qp loads
ProxSuite's portable build), and two identical runs of walk.py and analyze.py in two processes write the
same JSON, apart from the wall times in its ``timing`` field."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from lcw.rhc import qp as qp_module
from lcw.rhc.qp import LeastSquaresQP

ROOT = Path(__file__).resolve().parent.parent


def _ill_conditioned(n=11, m=60, seed=3):
    """An 11-unknown problem with a Hessian condition of 1e10 (as the 2-step horizon's) and 60 rows."""
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = U * np.logspace(0, -5, n)
    C = rng.standard_normal((m, n))
    lo, up = -0.3 * np.abs(rng.standard_normal(m)), 0.3 * np.abs(rng.standard_normal(m))
    return A, rng.standard_normal(n), np.ones(n), 1e-10, C, lo, up


def test_proxsuite_build_is_the_portable_one():
    assert qp_module.PROXSUITE_BUILD == "proxsuite_pywrap"


def test_same_problem_same_bits_on_every_qp_object():
    """Each LeastSquaresQP owns a ProxSuite workspace; the objects are created between allocations of
    different sizes, so their buffers sit at different addresses modulo 32 / 64. With ProxSuite's
    AVX2 / AVX-512 build (LCW_PROXSUITE_SIMD=1) the 24 solutions of this problem fall into 2 classes a few
    ulps apart (measured: 10 / 14 on a Xeon with AVX-512, also with AVX2); polishing is off so that ProxQP's
    own x is compared."""
    args = _ill_conditioned()
    keep, solutions = [], set()
    for k in range(24):
        keep.append(bytearray(16 * (k + 1)))
        qp = LeastSquaresQP(11, 60, polish=False)
        keep.append(qp)
        res = qp.solve(*args)
        assert res.ok
        solutions.add(res.x.tobytes())
    assert len(solutions) == 1


def _run_twice(tmp_path: Path, script: str, *argv: str) -> list[dict]:
    """Two runs of ``script`` in two processes whose heaps differ (hash seeds and environment sizes)."""
    outs = []
    for k, seed in enumerate(("0", "12345")):
        env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONHASHSEED": seed, "LCW_PAD": "x" * (37 * k)}
        path = tmp_path / f"{script}{k}.json"
        proc = subprocess.run(
            [sys.executable, str(ROOT / "scripts" / script), *argv, "--json", str(path)],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert proc.returncode == 0, proc.stderr
        data = json.loads(path.read_text())
        assert "timing" in data
        outs.append(data)
    return outs


def _without_timing(text: str) -> str:
    data = json.loads(text)
    data.pop("timing")
    return json.dumps(data)


def test_two_walks_write_the_same_json(tmp_path):
    a, b = _run_twice(tmp_path, "walk.py", "--no-viz", "--steps", "4", "--settings", "rhc2")
    assert a["timing"].keys() == b["timing"].keys()
    texts = [(tmp_path / f"walk.py{k}.json").read_text() for k in (0, 1)]
    assert _without_timing(texts[0]) == _without_timing(texts[1])  # byte for byte, floats included


def test_two_certificates_write_the_same_json(tmp_path):
    _run_twice(tmp_path, "analyze.py", "--controller", "rhc", "--no-basin")
    texts = [(tmp_path / f"analyze.py{k}.json").read_text() for k in (0, 1)]
    assert _without_timing(texts[0]) == _without_timing(texts[1])
