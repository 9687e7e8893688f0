"""Compiled (Numba) arithmetic: the bottom layer, imported by the model, the prediction and the simulator.

- :mod:`lcw.kernels.point_mass`: the point-mass dynamics of the walker (eqs. 1-3 with the stance foot at
  rest, their partial derivatives, the impact of eq. 7): the one implementation shared by the compiled
  prediction (:mod:`lcw.planning.prediction`) and the compiled integrator (:mod:`lcw.sim.dopri`).
- :mod:`lcw.kernels.polynomial`: the leg reference polynomial and its derivatives.
- :mod:`lcw.kernels.laws`: the closed-loop right-hand sides of the two control laws that can be integrated
  compiled (the RHC's leg tracking, the HZD baseline's output zeroing), chosen by the type of their
  arguments. The Python law objects that own these arguments live with their controllers
  (:class:`lcw.planning.TrackingLaw`, :class:`lcw.baselines.hzd.HZDLaw`).
- :mod:`lcw.kernels.contact`: the stance contact's limits on the hip torques (the tracking's feedback scale,
  and the contact-feasible torque nearest a command), shared by the compiled laws and the Python tracker.
- :mod:`lcw.kernels.telescope`: the swing telescope's retraction from the legs' kinematics (the MuJoCo
  engine's swing clearance, the replay's telescopes).

Every kernel here has an independent reference implementation on Pinocchio, and the tests compare them.
The kernels are compiled once per machine and cached next to the sources (``cache=True``). Numba checks a
cached kernel only against its own file, not against the kernels it calls from other files, so this module
keeps a fingerprint of every compiled source of the package and drops all the package's caches when any of
them changes (see :func:`refresh_caches`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent
FINGERPRINT = Path(__file__).resolve().parent / "__pycache__" / "compiled-sources.sha256"


def compiled_sources(package: Path = PACKAGE) -> list[Path]:
    """The source files under ``package`` that define compiled kernels."""
    return sorted(p for p in package.rglob("*.py") if "njit" in p.read_text(encoding="utf-8"))


def refresh_caches(package: Path = PACKAGE, fingerprint: Path = FINGERPRINT) -> bool:
    """Delete the Numba caches under ``package`` if any compiled source changed since they were written.

    Returns True when the caches were dropped. An install that cannot be written to is left alone.
    """
    digest = hashlib.sha256()
    for path in compiled_sources(package):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    current = digest.hexdigest()
    try:
        if fingerprint.is_file() and fingerprint.read_text().strip() == current:
            return False
        for cache in package.rglob("__pycache__/*.nb[ic]"):
            cache.unlink(missing_ok=True)
        fingerprint.parent.mkdir(parents=True, exist_ok=True)
        fingerprint.write_text(current + "\n")
    except OSError:  # a read-only install: its sources do not change either
        return False
    return True


try:  # Numba is a dependency of lcw; without it the Pinocchio paths are used
    from numba import njit

    AVAILABLE = True
    refresh_caches()
except ImportError:  # pragma: no cover - exercised only on installs without numba
    AVAILABLE = False

    def njit(*args, **kwargs):  # type: ignore[no-redef]  # noqa: ANN201 - stand-in decorator
        def wrap(f):  # noqa: ANN001
            return f

        return wrap if not args or not callable(args[0]) else args[0]


__all__ = ["AVAILABLE", "njit", "refresh_caches"]
