"""lcw.model.urdf: the walker's URDF, and clear errors for URDFs that are not the three-link walker."""

from __future__ import annotations

import re

import pytest

import lcw
from lcw.errors import ModelError
from lcw.model.urdf import POINT_INERTIA, check_urdf, walker_urdf

GOOD = walker_urdf(lcw.PAPER)


def write(tmp_path, text: str):
    path = tmp_path / "walker.urdf"
    path.write_text(text)
    return path


def test_good_urdf_summary():
    summary = check_urdf(GOOD)
    assert summary.params == lcw.PAPER
    assert summary.telescope_retraction >= 0.1


def test_point_inertia_is_negligible_but_positive():
    assert 0.0 < POINT_INERTIA <= 1e-10


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (
            lambda s: s.replace('<link name="torso">', '<link name="body">').replace(
                '<child link="torso"/>', '<child link="body"/>'
            ),
            "joint 'torso_hip' connects",
        ),
        (
            lambda s: re.sub(r'  <joint name="torso_hip".*?</joint>\n', "", s, flags=re.S),
            "no joint 'torso_hip'",
        ),
        (
            lambda s: s.replace(
                '<joint name="swing_hip" type="revolute">', '<joint name="swing_hip" type="prismatic">'
            ),
            "joint 'swing_hip' is of type 'prismatic', expected 'revolute'",
        ),
        (
            lambda s: s.replace(
                '<joint name="stance_pivot" type="revolute">', '<joint name="stance_pivot" type="continuous">'
            ),
            "is of type 'continuous', expected 'revolute'",
        ),
        (lambda s: s.replace('<mass value="10"/>', '<mass value="-10"/>'), "mass -10.0 kg"),
        (lambda s: s.replace('<mass value="15"/>', '<mass value="0"/>'), "must be > 0 kg"),
        (lambda s: s.replace('ixx="1e-12"', 'ixx="-1"', 1), "not positive definite"),
        (
            lambda s: s.replace(
                'ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"',
                'ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="5"',
                1,
            ),
            "triangle inequality",
        ),
        (
            lambda s: s.replace(
                '<joint name="swing_hip" type="revolute">\n    <parent link="hip"/>',
                '<joint name="swing_hip" type="revolute">\n    <parent link="torso"/>',
            ),
            "connects 'torso' -> 'swing_leg'",
        ),
        (lambda s: s.replace("<robot ", "<robt ").replace("</robot>", "</robt>"), "root element"),
        (lambda s: s[: len(s) // 2], "not well-formed XML"),
    ],
    ids=[
        "renamed-link",
        "missing-joint",
        "wrong-type",
        "continuous",
        "negative-mass",
        "zero-mass",
        "non-pd-inertia",
        "triangle",
        "wrong-parent",
        "not-a-robot",
        "truncated",
    ],
)
def test_bad_urdf_is_rejected_with_a_named_problem(tmp_path, mutate, message):
    bad = mutate(GOOD)
    assert bad != GOOD
    with pytest.raises(ModelError, match=re.escape(message)):
        lcw.load_walker(write(tmp_path, bad))


def test_missing_link_is_named(tmp_path):
    bad = re.sub(r'  <link name="swing_leg">.*?</link>\n', "", GOOD, flags=re.S)
    with pytest.raises(ModelError, match="swing_leg"):
        lcw.load_walker(write(tmp_path, bad))


def test_misplaced_mass_is_named(tmp_path):
    bad = GOOD.replace(
        '<origin xyz="0 0 0.5" rpy="0 0 0"/>\n      <mass value="5"/>',
        '<origin xyz="0 0 0.4" rpy="0 0 0"/>\n      <mass value="5"/>',
        1,
    )
    assert bad != GOOD
    with pytest.raises(ModelError, match="stance_leg' has its mass at"):
        lcw.load_walker(write(tmp_path, bad))


def test_missing_file():
    with pytest.raises(ModelError, match="not found"):
        lcw.load_walker("/nonexistent/walker.urdf")


@pytest.mark.parametrize("field", ["m", "MH", "MT", "r", "l", "g"])
def test_parameters_reject_non_positive(field):
    with pytest.raises(ModelError, match=f"{field} must be > 0"):
        lcw.PAPER.replace(**{field: -1.0})
    with pytest.raises(ModelError, match="finite"):
        lcw.PAPER.replace(**{field: float("nan")})


def test_a_urdf_that_passed_is_not_checked_again(tmp_path, monkeypatch):
    # The verdict of a text that passed is kept in the cache directory: the same text later gives the same
    # summary without yourdfpy (its loader made to fail here); another text, and a text that fails, are
    # checked (and the failure is not kept).
    import yourdfpy

    monkeypatch.setenv("LCW_CACHE_DIR", str(tmp_path))
    text = walker_urdf()
    first = check_urdf(text)
    assert len(list((tmp_path / "urdf-checked").glob("*.json"))) == 1

    def no_yourdfpy(*args, **kwargs):
        raise RuntimeError("yourdfpy was asked")

    monkeypatch.setattr(yourdfpy.URDF, "load", no_yourdfpy)
    assert check_urdf(text) == first
    assert check_urdf(text, g=9.81) == first
    with pytest.raises(ModelError, match="yourdfpy cannot load the URDF"):
        check_urdf(text, g=9.8)  # another g: another verdict, checked
    monkeypatch.undo()
    monkeypatch.setenv("LCW_CACHE_DIR", str(tmp_path))
    bad = text.replace('type="prismatic"', 'type="fixed"', 1)
    for _ in range(2):
        with pytest.raises(ModelError, match="base_x"):
            check_urdf(bad)
    assert len(list((tmp_path / "urdf-checked").glob("*.json"))) == 1
