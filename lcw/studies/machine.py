"""What a measurement was taken on: the CPU, the cores, the library versions, the revision."""

from __future__ import annotations

import os
import platform
import subprocess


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
    import scipy

    from lcw.rhc.qp import PROXSUITE_BUILD, proxsuite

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
        "proxsuite": f"{proxsuite.__version__} ({PROXSUITE_BUILD})",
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
