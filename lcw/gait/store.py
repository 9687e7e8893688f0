"""The gait family on disk: built once (:func:`lcw.gait.build_family`, minutes: ``scripts/bench.py
--family``), then loaded.

The file is JSON, ``gait_family-<key>.json`` in the cache directory, where the key is a hash of what the
family depends on: the walker's parameters, the :class:`lcw.gait.FamilySettings`, the prediction the
orbits are solved with, lcw's version and the file format. The file repeats that material; a file whose
material differs from the request's, or that cannot be read, is rebuilt and replaced. The floats are
written as Python prints them, so a loaded family is the built one to the last bit (only the simulated
cycles, :attr:`lcw.gait.Gait.cycle`, are not kept).

The cache directory: the ``cache_dir`` argument, else the environment variable ``LCW_CACHE_DIR``, else the
user's cache directory (``platformdirs.user_cache_dir("lcw")``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from lcw import version
from lcw.errors import GaitError
from lcw.gait.continuation import build_family
from lcw.gait.design import DESIGN_PREDICTION, Gait, GaitParameters
from lcw.gait.family import FamilyMember, FamilySettings, GaitFamily
from lcw.model.parameters import PhysicalLimits
from lcw.model.walker import Walker

CACHE_ENV = "LCW_CACHE_DIR"
"""The environment variable that relocates the cache directory."""

FORMAT = 1
"""Version of the file layout."""

_ARRAYS = (
    "q_minus",
    "dq_minus",
    "q_plus",
    "dq_plus",
    "torso_post",
    "z2_final",
    "dz2_final",
    "monodromy",
    "impulse",
)
_FLOATS = (
    "peak_torque",
    "min_normal_force",
    "max_friction_ratio",
    "impulse_friction_ratio",
    "trailing_foot_speed",
    "fixed_point_residual",
    "cycle_error",
)


def cache_directory(cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache directory (module doc)."""
    if cache_dir is not None:
        return Path(cache_dir)
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("lcw"))


def family_key(walker: Walker, settings: FamilySettings) -> dict:
    """What the family depends on (module doc), JSON-ready."""
    return {
        "format": FORMAT,
        "lcw": version.__version__,
        "walker": dataclasses.asdict(walker.params),
        "settings": dataclasses.asdict(settings),
        "prediction": dataclasses.asdict(DESIGN_PREDICTION),
    }


def family_path(
    walker: Walker, settings: FamilySettings | None = None, cache_dir: str | os.PathLike | None = None
) -> Path:
    """The file the family of ``walker`` and ``settings`` is cached in."""
    material = json.dumps(family_key(walker, settings or FamilySettings()), sort_keys=True)
    digest = hashlib.sha256(material.encode()).hexdigest()[:16]
    return cache_directory(cache_dir) / f"gait_family-{digest}.json"


def gait_family(
    walker: Walker,
    settings: FamilySettings | None = None,
    cache_dir: str | os.PathLike | None = None,
    progress: Callable[[FamilyMember], None] | None = None,
) -> GaitFamily:
    """The gait family of ``walker``: loaded from the cache, or built (:func:`lcw.gait.build_family`) and
    cached (a cache directory that cannot be written only costs the rebuild next time).

    Raises:
        GaitError: the family cannot be built (see :func:`lcw.gait.build_family`).
    """
    s = settings or FamilySettings()
    path = family_path(walker, s, cache_dir)
    key = _plain(family_key(walker, s))
    family = load_family(path, key, s)
    if family is None:
        family = build_family(walker, s, progress)
        try:
            save_family(path, key, family)
        except OSError:
            pass
    return family


def load_family(path: Path, key: dict, settings: FamilySettings) -> GaitFamily | None:
    """The family in ``path`` if it is there, readable and built for ``key``; else None."""
    try:
        data = json.loads(path.read_text())
        if data.get("key") != key:
            return None
        members = tuple(_member(m, settings.limits) for m in data["members"])
        stopped = tuple(str(r) for r in data["stopped"])
    except (OSError, ValueError, KeyError, TypeError, GaitError):
        return None
    if not members or len(stopped) != 2:
        return None
    return GaitFamily(members, settings, (stopped[0], stopped[1]))


def save_family(path: Path, key: dict, family: GaitFamily) -> None:
    """Write the family to ``path`` (atomically: a reader never sees half a file)."""
    data = {"key": key, "members": [_member_json(m) for m in family.members], "stopped": list(family.stopped)}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)


def _plain(x: dict) -> dict:
    """The JSON round trip of x (tuples become lists), so that a key compares equal to a loaded one."""
    return json.loads(json.dumps(x))


def _member_json(m: FamilyMember) -> dict:
    g, p = m.gait, m.gait.params
    gait = {name: np.asarray(getattr(g, name)).tolist() for name in _ARRAYS}
    gait.update({name: float(getattr(g, name)) for name in _FLOATS})
    gait["newton_iterations"] = int(g.newton_iterations)
    gait["params"] = [p.step_angle, p.step_time, list(p.final_velocities)]
    return {
        "speed": m.speed,
        "gait": gait,
        "cost_of_transport": m.cost_of_transport,
        "correction_torque": m.correction_torque,
        "peak_torque": m.peak_torque,
        "simulated_peak_torque": m.simulated_peak_torque,
        "simulated_cost_of_transport": m.simulated_cost_of_transport,
    }


def _member(d: dict, limits: PhysicalLimits) -> FamilyMember:
    g = d["gait"]
    a, tf, (v1, v2) = g["params"]
    params = GaitParameters(float(a), float(tf), (float(v1), float(v2)), limits)
    fields: dict[str, Any] = {name: np.array(g[name], dtype=float) for name in _ARRAYS}
    fields.update({name: float(g[name]) for name in _FLOATS})
    gait = Gait(params=params, newton_iterations=int(g["newton_iterations"]), **fields)
    return FamilyMember(
        float(d["speed"]),
        gait,
        float(d["cost_of_transport"]),
        float(d["correction_torque"]),
        float(d["peak_torque"]),
        float(d["simulated_peak_torque"]),
        float(d["simulated_cost_of_transport"]),
    )
