"""Shared by scripts/analyze.py, disturb.py and bench.py: the controllers by name, and machine info.

A controller is given as a *builder* ``Walker -> Controller`` (the walker is the controller's model) and
a guess of its orbit's post-impact section state; ``hzd`` is the 2001 baseline (:mod:`lcw.hzd`), ``rhc``
the receding-horizon controller (:mod:`lcw.rhc`, gait of :mod:`lcw.gait`) with its default 1-step horizon,
``rhc2`` the same controller with a 2-step horizon and the step end (step angle, final leg rates) free
(``RHCSettings(horizon=2, family=ReferenceFamily(end_parameters=True))``), and the named profiles of
:mod:`lcw.profiles` (``rhc-p``, ``rhc-n``, ...).
"""

from __future__ import annotations

import os
import platform
import subprocess
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lcw.hybrid import Controller
from lcw.model import Walker
from lcw.poincare import to_section
from lcw.profiles import BASES, PROFILES, profile

CONTROLLERS = ("hzd", *BASES)
"""The base controllers: the HZD baseline and the two RHCs of :data:`lcw.profiles.BASES`."""

ALL_CONTROLLERS = (*CONTROLLERS, *PROFILES)
"""Those and the named RHC profiles of :mod:`lcw.profiles` (with their default options)."""


@dataclass
class ControllerSpec:
    """name, label (for tables), builder (model walker -> fresh controller), z_guess (section state)."""

    name: str
    label: str
    builder: Callable[[Walker], Controller]
    z_guess: np.ndarray


def rhc_spec(name: str, label: str, walker: Walker, settings) -> ControllerSpec:
    """An RHC with ``settings`` (lcw.rhc.RHCSettings) on the default gait of each model walker (designed
    once per walker)."""
    from lcw.gait import design_gait
    from lcw.rhc import RHCController

    gaits: dict[int, tuple] = {}

    def builder(w: Walker) -> Controller:
        key = id(w)
        if key not in gaits:
            gaits[key] = (w, design_gait(w))  # keep w alive so that its id stays unique
        return RHCController(w, gaits[key][1], settings)

    gait = design_gait(walker)
    gaits[id(walker)] = (walker, gait)
    return ControllerSpec(name, label, builder, to_section(gait.q_plus, gait.dq_plus))


def controller_spec(
    name: str, walker: Walker, decisions: int | None = None, approach: float | None = None, **options
) -> ControllerSpec:
    """The controller ``name`` (one of ALL_CONTROLLERS) with its defaults (N_c for the RHC, k for the HZD);
    ``options``: those of an RHC profile's function (:func:`lcw.profiles.profile`)."""
    if name == "hzd":
        from lcw.hzd import HZDController, HZDGains, initial_guess

        gains = HZDGains() if approach is None else HZDGains(approach=approach)
        q, dq = initial_guess(walker, gains)
        return ControllerSpec(
            "hzd", "HZD (Grizzle et al. 2001)", lambda w: HZDController(w, gains), to_section(q, dq)
        )
    if name in ALL_CONTROLLERS:
        settings, label = profile(name, decisions, **options)
        return rhc_spec(name, label, walker, settings)
    raise SystemExit(f"unknown controller {name!r}; choose one of {ALL_CONTROLLERS}")


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo or platform)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict:
    """CPU, cores, affinity, Python and library versions."""
    import numpy
    import pinocchio
    import proxsuite
    import scipy

    try:
        affinity = sorted(os.sched_getaffinity(0))
    except AttributeError:
        affinity = []
    return {
        "cpu": cpu_model(),
        "logical_cpus": os.cpu_count(),
        "affinity": affinity,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "pinocchio": pinocchio.__version__,
        "proxsuite": proxsuite.__version__,
        "platform": platform.platform(),
    }


def pin_to_one_core(core: int = 0) -> bool:
    """Restrict this process to one core (like ``taskset -c core``); False if not possible."""
    try:
        os.sched_setaffinity(0, {core})
        return True
    except (AttributeError, OSError):
        return False


def git_revision() -> str:
    """Short git revision of the working tree, or "unknown"."""
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
