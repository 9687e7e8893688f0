"""Shared fixtures: one walker per test session (building the Pinocchio models takes ~10 ms)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import lcw
from lcw.model.closed_form import ClosedFormWalker


@pytest.fixture(scope="session")
def walker() -> lcw.Walker:
    return lcw.load_walker()


@pytest.fixture(scope="session")
def closed_form() -> ClosedFormWalker:
    return ClosedFormWalker(lcw.PAPER)


@pytest.fixture(scope="session")
def inertia_walker(tmp_path_factory) -> lcw.Walker:
    """The walker with a torso of real rotational inertia (0.5 kg m^2): not the point-mass walker of
    lcw.model.point_mass, so nothing compiled may stand in for Pinocchio on it."""
    from lcw.model.urdf import walker_urdf

    text, n = re.subn(
        r'(<link name="torso">.*?<inertia ixx=")[^"]*(" ixy="0" ixz="0" iyy=")[^"]*',
        r"\g<1>0.5\g<2>0.5",
        walker_urdf(),
        count=1,
        flags=re.S,
    )
    assert n == 1
    path = tmp_path_factory.mktemp("inertia") / "inertia.urdf"
    path.write_text(text)
    return lcw.load_walker(path)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def default_gait(walker: lcw.Walker):
    """The default RHC gait (lcw.gait.design_gait), designed once per session (~3 s)."""
    from lcw.gait import design_gait

    return design_gait(walker)


@pytest.fixture(scope="session")
def hzd_spec(walker):
    """The HZD baseline of the registry on the packaged walker."""
    from lcw.controllers import controller

    return controller("hzd", walker)


@pytest.fixture(scope="session")
def hzd_orbit(walker, hzd_spec):
    """The HZD's periodic orbit (Newton on the step map, default options: the compiled path)."""
    return hzd_spec.orbit(walker)


@pytest.fixture(scope="session")
def rhc_spec(walker, default_gait):
    """The default RHC of the registry on the default gait."""
    from lcw.controllers import controller

    return controller("rhc", walker, gait=default_gait)


@pytest.fixture(scope="session")
def speed_family(walker, tmp_path_factory):
    """A short segment of the gait family (0.9 and 1.0 m/s, continued from a start at 0.95 m/s), built once
    per session into a temporary cache directory (about 18 s of CPU): (family, its settings, the cache
    directory)."""
    from lcw.gait import FamilySettings, GaitParameters, gait_family

    settings = FamilySettings(
        speed_range=(0.9, 1.0), speed_step=0.1, start=GaitParameters(0.4011, 0.822, (1.965, 1.49))
    )
    cache = tmp_path_factory.mktemp("lcw-cache")
    return gait_family(walker, settings, cache), settings, cache


@pytest.fixture()
def family_cache(walker, speed_family, monkeypatch, tmp_path):
    """The short family segment (``speed_family``) cached as the default family, in a temporary cache
    directory that ``LCW_CACHE_DIR`` points at: what the scripts load."""
    import json

    from lcw.gait import CACHE_ENV, FamilySettings, family_path
    from lcw.gait.store import family_key, save_family

    family, _, _ = speed_family
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    save_family(
        family_path(walker, FamilySettings()),
        json.loads(json.dumps(family_key(walker, FamilySettings()))),
        family,
    )
    return tmp_path
