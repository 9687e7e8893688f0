"""The URDF of the telescopic-leg walker: writing it from parameters, and checking a given one.

Tree (rooted at the stance foot, see ``robots/threelink.urdf`` and the README for why)::

    world --base_x (prismatic x)--> base_x_link --base_z (prismatic z)--> stance_foot
      stance_foot --stance_pivot (revolute y, = q1)--> stance_leg          [m at r/2 above the foot]
        stance_leg --stance_telescope (prismatic, along the leg)--> hip    [MH at the hip]
          hip --swing_hip (revolute y, = q2 - q1)--> swing_leg
            swing_leg --swing_telescope (prismatic, along the leg)--> swing_foot  [m at r/2 above the foot]
          hip --torso_hip (revolute y, = q3 - q1)--> torso                 [MT at l from the hip]

Every link's frame has its z axis along the link, pointing from the foot to the hip (legs) or from the
hip to the torso mass, so that a revolute-y angle of 0 is "upright" and a positive angle leans the link
toward +x: exactly the paper's absolute angles, measured from the upward vertical, positive forward.
The telescope joints' positive direction shortens the leg (retraction, for ground clearance).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from lcw.errors import ModelError
from lcw.model.parameters import LIMITS, PAPER, WalkerParameters

POINT_INERTIA = 1e-12
"""Rotational inertia (kg m^2) given to each point mass: strictly positive, so that every inertia is a
valid, positive-definite rigid-body inertia for Pinocchio and yourdfpy, and 1e3 times below the 1e-9
agreement required between the URDF dynamics and the point-mass model."""

TELESCOPE_RETRACTION = 0.3
"""Range of each telescope joint in m: from 0 (nominal length r) to this retraction."""

REVOLUTE_LIMIT = 2.0 * math.pi
"""Limit (rad) of the revolute joints: wide, since the paper's model has no joint limits."""

REQUIRED_JOINTS: dict[str, tuple[str, str, str, tuple[float, float, float]]] = {
    # name: (type, parent, child, axis)
    "base_x": ("prismatic", "world", "base_x_link", (1.0, 0.0, 0.0)),
    "base_z": ("prismatic", "base_x_link", "stance_foot", (0.0, 0.0, 1.0)),
    "stance_pivot": ("revolute", "stance_foot", "stance_leg", (0.0, 1.0, 0.0)),
    "stance_telescope": ("prismatic", "stance_leg", "hip", (0.0, 0.0, -1.0)),
    "swing_hip": ("revolute", "hip", "swing_leg", (0.0, 1.0, 0.0)),
    "swing_telescope": ("prismatic", "swing_leg", "swing_foot", (0.0, 0.0, 1.0)),
    "torso_hip": ("revolute", "hip", "torso", (0.0, 1.0, 0.0)),
}
"""The joints lcw needs, by name, with their type, parent link, child link and axis."""

MASS_LINKS = ("stance_leg", "hip", "swing_foot", "torso")
"""Links that carry the four point masses (stance leg m, hip MH, swing leg m, torso MT)."""

LEG_COLOURS = {"stance": (0.85, 0.20, 0.15, 1.0), "swing": (0.15, 0.40, 0.85, 1.0)}
"""RGBA colours of the two legs in the URDF (red: the leg that is stance at t = 0, blue: the other)."""


def _fmt(x: float) -> str:
    return f"{x:.12g}"


def _vec(v: tuple[float, ...]) -> str:
    return " ".join(_fmt(x) for x in v)


def _inertial(mass: float, origin: tuple[float, float, float]) -> str:
    i = _fmt(POINT_INERTIA)
    return (
        f'    <inertial>\n      <origin xyz="{_vec(origin)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_fmt(mass)}"/>\n'
        f'      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>\n    </inertial>\n'
    )


def _cylinder(name: str, length: float, radius: float, z: float, colour: str) -> str:
    return (
        f'    <visual name="{name}">\n      <origin xyz="0 0 {_fmt(z)}" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder radius="{_fmt(radius)}" length="{_fmt(length)}"/></geometry>\n'
        f'      <material name="{colour}"/>\n    </visual>\n'
    )


def _sphere(name: str, radius: float, z: float, colour: str) -> str:
    return (
        f'    <visual name="{name}">\n      <origin xyz="0 0 {_fmt(z)}" rpy="0 0 0"/>\n'
        f'      <geometry><sphere radius="{_fmt(radius)}"/></geometry>\n'
        f'      <material name="{colour}"/>\n    </visual>\n'
    )


def _joint(name: str, origin_z: float, lower: float, upper: float, effort: float) -> str:
    kind, parent, child, axis = REQUIRED_JOINTS[name]
    return (
        f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="0 0 {_fmt(origin_z)}" rpy="0 0 0"/>\n    <axis xyz="{_vec(axis)}"/>\n'
        f'    <limit lower="{_fmt(lower)}" upper="{_fmt(upper)}" effort="{_fmt(effort)}" velocity="100"/>\n'
        f"  </joint>\n"
    )


def walker_urdf(params: WalkerParameters = PAPER, *, u_max: float = LIMITS.u_max) -> str:
    """The URDF text of the walker with the given point-mass parameters.

    ``robots/threelink.urdf`` is exactly ``walker_urdf(PAPER)`` (a test checks it). ``u_max`` (N m) is
    written as the effort limit of the two hip joints.
    """
    p = params
    r, l = p.r, p.l
    big = 1e3  # m, range of the base prismatic joints
    wide = REVOLUTE_LIMIT
    materials = "".join(
        f'  <material name="{name}"><color rgba="{_vec(rgba)}"/></material>\n'
        for name, rgba in (
            ("stance_red", LEG_COLOURS["stance"]),
            ("swing_blue", LEG_COLOURS["swing"]),
            ("torso_grey", (0.55, 0.55, 0.6, 1.0)),
            ("hip_black", (0.15, 0.15, 0.15, 1.0)),
        )
    )
    outer, inner = 0.035 * r, 0.022 * r
    links = [
        '  <link name="world"/>\n',
        '  <link name="base_x_link"/>\n',
        '  <link name="stance_foot"/>\n',
        '  <link name="stance_leg">\n'
        + _inertial(p.m, (0.0, 0.0, r / 2))
        + _cylinder("stance_inner_tube", 0.65 * r, inner, 0.325 * r, "stance_red")
        + _sphere("stance_leg_mass", 0.05 * r, r / 2, "stance_red")
        + _sphere("stance_foot_ball", 0.03 * r, 0.0, "stance_red")
        + "  </link>\n",
        '  <link name="hip">\n'
        + _inertial(p.MH, (0.0, 0.0, 0.0))
        + _cylinder("stance_outer_tube", 0.55 * r, outer, -0.275 * r, "stance_red")
        + _sphere("hip_mass", 0.08 * r, 0.0, "hip_black")
        + "  </link>\n",
        '  <link name="swing_leg">\n'
        + _cylinder("swing_outer_tube", 0.55 * r, outer, -0.275 * r, "swing_blue")
        + "  </link>\n",
        '  <link name="swing_foot">\n'
        + _inertial(p.m, (0.0, 0.0, r / 2))
        + _cylinder("swing_inner_tube", 0.65 * r, inner, 0.325 * r, "swing_blue")
        + _sphere("swing_leg_mass", 0.05 * r, r / 2, "swing_blue")
        + _sphere("swing_foot_ball", 0.03 * r, 0.0, "swing_blue")
        + "  </link>\n",
        '  <link name="torso">\n'
        + _inertial(p.MT, (0.0, 0.0, l))
        + _cylinder("torso_rod", l, 0.03 * r, l / 2, "torso_grey")
        + _sphere("torso_mass", 0.07 * r, l, "torso_grey")
        + "  </link>\n",
    ]
    joints = [
        _joint("base_x", 0.0, -big, big, 0.0),
        _joint("base_z", 0.0, -big, big, 0.0),
        _joint("stance_pivot", 0.0, -wide, wide, 0.0),
        _joint("stance_telescope", r, 0.0, TELESCOPE_RETRACTION * r, 1e4),
        _joint("swing_hip", 0.0, -wide, wide, u_max),
        _joint("swing_telescope", -r, 0.0, TELESCOPE_RETRACTION * r, 1e4),
        _joint("torso_hip", 0.0, -wide, wide, u_max),
    ]
    header = (
        '<?xml version="1.0"?>\n'
        "<!-- Planar three-link walker with telescopic legs (lcw). Generated by lcw.model.urdf.walker_urdf:\n"
        f"     m = {_fmt(p.m)} kg at mid-leg, MH = {_fmt(p.MH)} kg at the hip, MT = {_fmt(p.MT)} kg at"
        f" l = {_fmt(l)} m, r = {_fmt(r)} m.\n"
        "     Rooted at the stance foot: base_x, base_z (prismatic) and stance_pivot (revolute y) are the\n"
        "     sagittal planar root that a URDF cannot express as one joint. -->\n"
        '<robot name="threelink_walker">\n'
    )
    return header + materials + "".join(links) + "".join(joints) + "</robot>\n"


@dataclass(frozen=True)
class UrdfSummary:
    """What :func:`check_urdf` read from a URDF: the point-mass parameters and the leg length."""

    params: WalkerParameters
    telescope_retraction: float


def _parse(source: str | Path) -> tuple[ET.Element, str]:
    text = Path(source).read_text() if not str(source).lstrip().startswith("<") else str(source)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the URDF is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"the URDF's root element is <{root.tag}>, expected <robot>")
    return root, text


def _floats(text: str | None, n: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in (text or "").split())
    except ValueError as exc:
        raise ModelError(f"{what}: cannot read numbers from {text!r}") from exc
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ModelError(f"{what}: expected {n} finite numbers, got {text!r}")
    return values


CACHE_ENV = "LCW_CACHE_DIR"
"""The environment variable that relocates lcw's cache directory (also :mod:`lcw.gait.store`'s)."""


def _verdict_file(text: str, g: float) -> Path:
    """Where the verdict of :func:`check_urdf` on ``text`` is kept: a file in the cache directory keyed by
    the text, g, this module's checks and yourdfpy's version."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        checker = version("yourdfpy")
    except PackageNotFoundError:
        checker = "none"
    material = {
        "urdf": hashlib.sha256(text.encode()).hexdigest(),
        "g": repr(float(g)),
        "checks": hashlib.sha256(Path(__file__).read_bytes()).hexdigest(),
        "yourdfpy": checker,
    }
    digest = hashlib.sha256(json.dumps(material, sort_keys=True).encode()).hexdigest()[:24]
    env = os.environ.get(CACHE_ENV)
    if env:
        folder = Path(env)
    else:
        import platformdirs

        folder = Path(platformdirs.user_cache_dir("lcw"))
    return folder / "urdf-checked" / f"{digest}.json"


def check_urdf(source: str | Path, g: float = 9.81) -> UrdfSummary:
    """Check that ``source`` (a path or URDF text) describes lcw's walker, and read its parameters.

    yourdfpy checks the URDF's structure (parse, links, joints, tree); lcw then checks what neither
    yourdfpy nor Pinocchio checks: every joint of :data:`REQUIRED_JOINTS` with its type, parent, child and
    axis; masses > 0 kg; inertias symmetric positive definite and satisfying the triangle inequality;
    the point masses where the point-mass model puts them. Raises :class:`ModelError` naming the problem.

    A text that passes is remembered in the cache directory (``LCW_CACHE_DIR``, else the user's cache
    directory), keyed by the text, g, these checks and yourdfpy's version: a later process reads the verdict
    instead of importing yourdfpy (and the libraries it imports, about a second) to check the same text
    again. A text that fails is checked every time.
    """
    root, text = _parse(source)
    where = _verdict_file(text, g)
    try:
        kept = json.loads(where.read_text())
        return UrdfSummary(WalkerParameters(**kept["params"]), float(kept["telescope_retraction"]))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    summary = _check(root, text, g)
    try:
        where.parent.mkdir(parents=True, exist_ok=True)
        record = {
            "params": dataclasses.asdict(summary.params),
            "telescope_retraction": summary.telescope_retraction,
        }
        where.write_text(json.dumps(record))
    except OSError:  # a cache that cannot be written: checked again next time
        pass
    return summary


def _check(root: ET.Element, text: str, g: float) -> UrdfSummary:
    """:func:`check_urdf` itself, on the parsed ``root`` of ``text``."""
    import yourdfpy

    try:
        import io

        robot = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises many types; report them as a model error
        raise ModelError(f"yourdfpy cannot load the URDF: {exc}") from exc
    if not robot.validate():
        raise ModelError("yourdfpy reports an invalid URDF (see its log for details)")
    links = {link.name: link for link in robot.robot.links}
    joints = {joint.name: joint for joint in robot.robot.joints}
    for name, (kind, parent, child, axis) in REQUIRED_JOINTS.items():
        if name not in joints:
            raise ModelError(f"the URDF has no joint '{name}' (a {kind} joint from '{parent}' to '{child}')")
        joint = joints[name]
        if joint.type != kind:
            raise ModelError(f"joint '{name}' is of type '{joint.type}', expected '{kind}'")
        if joint.parent != parent or joint.child != child:
            raise ModelError(
                f"joint '{name}' connects '{joint.parent}' -> '{joint.child}', "
                f"expected '{parent}' -> '{child}'"
            )
        got_axis = tuple(float(a) for a in joint.axis)
        if max(abs(a - b) for a, b in zip(got_axis, axis, strict=True)) > 1e-9:
            raise ModelError(f"joint '{name}' has axis {got_axis}, expected {axis}")
        if joint.origin is not None and abs(joint.origin[:3, :3] - _identity()).max() > 1e-12:
            raise ModelError(f"joint '{name}' has a rotated origin; lcw expects rpy = 0 0 0")
        for link_name in (parent, child):
            if link_name not in links:
                raise ModelError(f"the URDF has no link '{link_name}' (needed by joint '{name}')")
    # Physical checks on every link's inertial block (also the ones lcw does not use).
    for element in root.iter("link"):
        inertial = element.find("inertial")
        if inertial is None:
            continue
        link = element.get("name")
        mass_el = inertial.find("mass")
        mass = _floats(mass_el.get("value") if mass_el is not None else None, 1, f"link '{link}' mass")[0]
        if mass <= 0.0:
            raise ModelError(f"link '{link}' has mass {mass} kg; masses must be > 0 kg")
        _check_inertia(link, inertial.find("inertia"))
    masses = {}
    offsets = {}
    for name in MASS_LINKS:
        inertial = links[name].inertial
        if inertial is None:
            raise ModelError(f"link '{name}' has no <inertial>: it must carry a point mass")
        masses[name] = float(inertial.mass)
        offsets[name] = inertial.origin[:3, 3].copy() if inertial.origin is not None else _zeros()
    r_stance = float(joints["stance_telescope"].origin[2, 3])
    r_swing = -float(joints["swing_telescope"].origin[2, 3])
    if r_stance <= 0.0 or abs(r_stance - r_swing) > 1e-12:
        raise ModelError(
            f"leg lengths differ or are not positive: stance {r_stance} m, swing {r_swing} m "
            "(the telescope joints' origins set them)"
        )
    r = r_stance
    expected = {"stance_leg": (0.0, 0.0, r / 2), "hip": (0.0, 0.0, 0.0), "swing_foot": (0.0, 0.0, r / 2)}
    for name, where in expected.items():
        if max(abs(a - b) for a, b in zip(offsets[name], where, strict=True)) > 1e-12:
            raise ModelError(f"link '{name}' has its mass at {tuple(offsets[name])} m, expected {where} m")
    torso = offsets["torso"]
    if abs(torso[0]) > 1e-12 or abs(torso[1]) > 1e-12 or torso[2] <= 0.0:
        raise ModelError(f"the torso mass must lie on the torso's +z axis, got {tuple(torso)} m")
    if abs(masses["stance_leg"] - masses["swing_foot"]) > 1e-12:
        raise ModelError(f"the legs' masses differ: {masses['stance_leg']} kg and {masses['swing_foot']} kg")
    for name in ("stance_telescope", "swing_telescope"):
        lim = joints[name].limit
        if lim is None or lim.lower is None or lim.upper is None or lim.lower > 0.0 or lim.upper < 0.1 * r:
            raise ModelError(
                f"joint '{name}' must allow 0 (nominal length) to at least 0.1 r = {0.1 * r} m of retraction"
            )
    retraction = min(float(joints[n].limit.upper) for n in ("stance_telescope", "swing_telescope"))
    params = WalkerParameters(
        m=masses["stance_leg"], MH=masses["hip"], MT=masses["torso"], r=r, l=float(torso[2]), g=g
    )
    return UrdfSummary(params=params, telescope_retraction=retraction)


def _identity():
    import numpy as np

    return np.eye(3)


def _zeros():
    import numpy as np

    return np.zeros(3)


def _check_inertia(link: str | None, element: ET.Element | None) -> None:
    import numpy as np

    if element is None:
        raise ModelError(f"link '{link}' has an <inertial> without <inertia>")
    try:
        v = {k: float(element.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    except ValueError as exc:
        raise ModelError(f"link '{link}': cannot read the inertia tensor: {exc}") from exc
    inertia = np.array(
        [[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]]
    )
    if not np.all(np.isfinite(inertia)):
        raise ModelError(f"link '{link}' has a non-finite inertia tensor")
    eig = np.linalg.eigvalsh(inertia)
    if eig.min() <= 0.0:
        raise ModelError(
            f"link '{link}' has an inertia tensor that is not positive definite "
            f"(eigenvalues {np.array2string(eig, precision=3)} kg m^2)"
        )
    a, b, c = sorted(eig)
    if a + b < c * (1.0 - 1e-9):
        raise ModelError(
            f"link '{link}' violates the triangle inequality of principal inertias "
            f"({a:.3g} + {b:.3g} < {c:.3g} kg m^2): no rigid body has that inertia"
        )
