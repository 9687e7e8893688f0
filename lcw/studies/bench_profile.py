"""cProfile of a short RHC walk (``scripts/bench.py``), the own time by component.

Boost.Python functions (Pinocchio, ProxSuite) are invisible to cProfile: their time is in the own time of the
lcw function calling them (:func:`lcw.studies.bench_costs.model_call_costs` gives their cost per call).
"""

from __future__ import annotations

import cProfile
import pstats
from pathlib import Path

import numpy as np

from lcw.analysis.section import from_section
from lcw.controllers import ControllerSpec
from lcw.model.walker import Walker
from lcw.sim import simulate

COMPONENTS = (
    (
        "prediction (RK4 + sensitivities)",
        ("lcw/planning/prediction/", "lcw/planning/horizon.py", "lcw/kernels/"),
    ),
    ("reference family", ("lcw/planning/reference.py",)),
    ("QP (ProxSuite + rows)", ("lcw/rhc/qp.py", "lcw/rhc/terms.py", "lcw/rhc/problem.py", "proxsuite")),
    ("RHC decision logic", ("lcw/rhc/", "lcw/gait/")),
    ("tracking (IO linearization)", ("lcw/planning/tracking.py",)),
    ("stance dynamics / model", ("lcw/model/",)),
    ("simulator (SciPy or compiled integrator)", ("lcw/sim/", "scipy/integrate")),
    ("NumPy", ("numpy",)),
)
"""Each component and the parts of a function's "file:name" that put it there (the first match counts)."""


def profile_rhc(walker: Walker, spec: ControllerSpec, steps: int, offset: float, rate: float) -> dict:
    """The profile of an N-step walk of ``spec`` from its orbit with the torso off by
    (offset rad, rate rad/s): the total own time (s), the own time by component of :data:`COMPONENTS`
    (the rest: "other Python"), and the 15 functions of the most own time."""
    q, dq = from_section(spec.z_guess + np.array([0.0, offset, 0.0, 0.0, rate]))
    ctrl = spec.build(walker)
    prof = cProfile.Profile()
    prof.enable()
    simulate(walker, ctrl, q, dq, steps)
    prof.disable()
    # the table pstats reads the profile into (typeshed's stubs of pstats do not declare it)
    stats: dict[tuple[str, int, str], tuple] = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in stats.values())  # tottime
    by = dict.fromkeys([c[0] for c in COMPONENTS] + ["other Python"], 0.0)
    for (fname, _line, func), (_cc, _nc, tt, _ct, _callers) in stats.items():
        where = f"{fname}:{func}"
        for comp, keys in COMPONENTS:
            if any(k in where for k in keys):
                by[comp] += tt
                break
        else:
            if fname == "~" and "numpy" in func:
                by["NumPy"] += tt
            else:
                by["other Python"] += tt
    top = sorted(stats.items(), key=lambda kv: -kv[1][2])[:15]
    return {
        "steps": steps,
        "total_s": total,
        "by_component_s": by,
        "top_functions": [
            {"function": f"{Path(k[0]).name}:{k[1]}:{k[2]}", "tottime_s": v[2], "calls": v[1]} for k, v in top
        ],
    }


def profile_lines(prof: dict) -> list[str]:
    """The profile, as printed: the components by own time, then the ten functions of the most own time."""
    lines = [
        f"  {comp:42s} {tt:7.2f} s  {100 * tt / prof['total_s']:5.1f}%"
        for comp, tt in sorted(prof["by_component_s"].items(), key=lambda kv: -kv[1])
    ]
    lines.append("  top functions by own time:")
    lines += [
        f"    {f['tottime_s']:7.3f} s  {f['calls']:8d} calls  {f['function']}"
        for f in prof["top_functions"][:10]
    ]
    return lines
