"""The gait family's cache (lcw.gait.store): a second call loads what the first built, bit for bit; a file
for other walker parameters, settings or lcw version is not used; the directory can be relocated."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

import lcw
from lcw.gait import CACHE_ENV, cache_directory, family_path, gait_family, store


def _same(a, b):
    assert len(a.members) == len(b.members) and a.stopped == b.stopped
    for x, y in zip(a.members, b.members, strict=True):
        for f in dataclasses.fields(x.gait):
            if f.name != "cycle":
                np.testing.assert_array_equal(
                    np.asarray(getattr(x.gait, f.name)), np.asarray(getattr(y.gait, f.name))
                )
        assert (x.speed, x.cost_of_transport, x.correction_torque, x.peak_torque) == (
            y.speed,
            y.cost_of_transport,
            y.correction_torque,
            y.peak_torque,
        )


def test_a_second_call_loads_the_family_without_building_it(walker, speed_family, monkeypatch):
    family, settings, cache = speed_family
    assert family_path(walker, settings, cache).is_file()

    def fail(*args, **kwargs):
        raise AssertionError("the family was rebuilt")

    monkeypatch.setattr(store, "build_family", fail)
    _same(gait_family(walker, settings, cache), family)


def test_a_file_for_another_key_is_rebuilt(walker, speed_family, monkeypatch, tmp_path):
    family, settings, cache = speed_family
    path = family_path(walker, settings, tmp_path)
    data = json.loads(family_path(walker, settings, cache).read_text())
    data["key"]["lcw"] = "0.0.0"  # a file written by another version under the same name
    path.write_text(json.dumps(data))
    built = []
    monkeypatch.setattr(store, "build_family", lambda w, s, progress=None: built.append(s) or family)
    gait_family(walker, settings, tmp_path)
    assert built == [settings]
    assert json.loads(path.read_text())["key"]["lcw"] == lcw.__version__  # replaced
    path.write_text("{not json")
    gait_family(walker, settings, tmp_path)
    assert len(built) == 2


def test_the_key_follows_walker_settings_and_version(walker, speed_family, monkeypatch):
    family, settings, cache = speed_family
    heavier = lcw.load_walker()
    heavier.params = heavier.params.replace(MT=11.0)
    paths = {
        family_path(walker, settings, cache),
        family_path(heavier, settings, cache),
        family_path(walker, dataclasses.replace(settings, speed_step=0.05), cache),
    }
    monkeypatch.setattr(lcw.version, "__version__", "99.0")
    paths.add(family_path(walker, settings, cache))
    assert len(paths) == 4


def test_the_cache_directory_can_be_relocated(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "elsewhere"))
    assert cache_directory() == tmp_path / "elsewhere"
    assert cache_directory(tmp_path / "given") == tmp_path / "given"
    monkeypatch.delenv(CACHE_ENV)
    assert cache_directory().name == "lcw"
