"""The walker's visual geometry for the replay: its URDF's cylinders and spheres per body, the swing chain's
parts paired with their stance twins (so that the two physical legs can swap roles at every impact)."""

from __future__ import annotations

from dataclasses import dataclass

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from lcw.errors import ModelError
from lcw.model import Walker

SWING_CHAIN_JOINTS = ("swing_hip", "swing_telescope")
"""Joints of the full model whose bodies make up the model's swing leg."""

Y_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
"""Rotation that maps three.js' cylinder axis (y) onto the URDF/hpp-fcl cylinder axis (z)."""


@dataclass(frozen=True)
class Part:
    """One visual geometry: its index in the GeometryModel, its joint, and what to draw."""

    index: int
    joint: int
    local: np.ndarray  # 4x4 placement relative to the joint frame, with the cylinder axis fix
    geometry: mg.Geometry
    colour: int


@dataclass(frozen=True)
class WalkerGeometry:
    """The walker's visual geometry sorted into the two legs and the body.

    Attributes:
        model: the visual GeometryModel (from the URDF, on ``walker.full_model``).
        segments: for each leg segment, ``(name, stance_joint, swing_joint)``: the full-model joints that
            carry that segment of the model's stance and swing legs (lower = foot side, upper = hip side).
        leg_parts: per segment, the parts drawn for physical leg A (stance-chain geometry and colour) and
            for physical leg B (swing-chain geometry and colour), placed relative to the segment's joint.
        body_parts: per body joint (hip, torso), the parts attached to it.
        frame_names: names of the full model's frames (to name the body nodes after their links).
    """

    model: pin.GeometryModel
    segments: tuple[tuple[str, int, int], ...]
    leg_parts: dict[str, tuple[list[Part], list[Part]]]
    body_parts: dict[int, list[Part]]
    frame_names: tuple[str, ...]


def _shape(geom: pin.GeometryObject) -> tuple[str, tuple[float, ...], mg.Geometry]:
    g = geom.geometry
    kind = type(g).__name__
    if kind == "Cylinder":
        return kind, (g.radius, g.halfLength), mg.Cylinder(2.0 * g.halfLength, g.radius)
    if kind == "Sphere":
        return kind, (g.radius,), mg.Sphere(g.radius)
    if kind == "Box":
        half = tuple(float(x) for x in g.halfSide)
        return kind, half, mg.Box([2.0 * x for x in half])
    raise ModelError(
        f"visual geometry {geom.name!r} is a {kind}; the replay draws cylinders, spheres and boxes"
    )


def _colour(geom: pin.GeometryObject) -> int:
    rgb = np.clip(np.asarray(geom.meshColor[:3], dtype=float), 0.0, 1.0)
    r, g, b = (int(round(255 * c)) for c in rgb)
    return (r << 16) | (g << 8) | b


def walker_geometry(walker: Walker) -> WalkerGeometry:
    """Load the URDF's visual geometry and pair the stance-chain and swing-chain parts.

    The swing chain is the set of bodies under the joints :data:`SWING_CHAIN_JOINTS`. In the neutral
    configuration (all angles and retractions zero) both legs are vertical and coincide, so every
    swing-chain part has a stance-chain twin of the same shape and size at the same place: that twin is
    the same part of the other physical leg. Everything else (hip mass, torso) is the body.

    Raises :class:`lcw.errors.ModelError` if a swing-leg part has no twin, or if the twins are not placed
    alike on their joints.
    """
    model = walker.full_model
    try:
        gmodel = pin.buildGeomFromUrdf(model, str(walker.urdf_path), pin.GeometryType.VISUAL)
    except Exception as exc:  # pinocchio raises RuntimeError/ValueError with C++ messages
        raise ModelError(f"Pinocchio cannot read the visual geometry of {walker.urdf_path}: {exc}") from exc
    data = model.createData()
    gdata = pin.GeometryData(gmodel)
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateGeometryPlacements(model, data, gmodel, gdata)
    swing_joints = {model.getJointId(n) for n in SWING_CHAIN_JOINTS}
    objects = list(gmodel.geometryObjects)

    def part(i: int, joint: int | None = None) -> Part:
        obj = objects[i]
        kind, _, geometry = _shape(obj)
        local = obj.placement.homogeneous
        if kind == "Cylinder":
            local = local @ Y_TO_Z
        return Part(i, obj.parentJoint if joint is None else joint, local, geometry, _colour(obj))

    swing = [i for i, o in enumerate(objects) if o.parentJoint in swing_joints]
    others = [i for i, o in enumerate(objects) if o.parentJoint not in swing_joints]
    twins: dict[int, int] = {}
    for i in swing:
        kind, dims, _ = _shape(objects[i])
        matches = [
            j
            for j in others
            if j not in twins.values()
            and _shape(objects[j])[:2] == (kind, dims)
            and np.allclose(gdata.oMg[j].homogeneous, gdata.oMg[i].homogeneous, atol=1e-9)
        ]
        if not matches:
            raise ModelError(
                f"swing-leg visual {objects[i].name!r} ({kind} {dims} m) has no stance-leg twin at the same "
                "place in the neutral configuration: the two legs of the URDF must have the same visuals"
            )
        twins[i] = matches[0]
    joint_pairs: dict[int, int] = {}  # stance-chain joint -> swing-chain joint
    for i, j in twins.items():
        js, jw = objects[j].parentJoint, objects[i].parentJoint
        if joint_pairs.setdefault(js, jw) != jw:
            raise ModelError(
                f"stance-leg visuals on joint {model.names[js]} have twins on two swing-leg joints"
            )
        if not np.allclose(data.oMi[js].homogeneous, data.oMi[jw].homogeneous, atol=1e-9):
            raise ModelError(
                f"joints {model.names[js]} and {model.names[jw]} carry twin leg visuals but do not coincide "
                "in the neutral configuration"
            )
    order = sorted(joint_pairs, key=lambda js: data.oMi[js].translation[2])
    names = ("lower", "upper") if len(order) == 2 else tuple(f"segment{k}" for k in range(len(order)))
    segments = tuple((name, js, joint_pairs[js]) for name, js in zip(names, order, strict=True))
    leg_parts: dict[str, tuple[list[Part], list[Part]]] = {}
    for name, js, _ in segments:
        pairs = [(j, i) for i, j in twins.items() if objects[j].parentJoint == js]
        leg_parts[name] = ([part(j) for j, _ in pairs], [part(i) for _, i in pairs])
    body_parts: dict[int, list[Part]] = {}
    for j in others:
        if j not in twins.values():
            body_parts.setdefault(objects[j].parentJoint, []).append(part(j))
    return WalkerGeometry(gmodel, segments, leg_parts, body_parts, tuple(f.name for f in model.frames))


def body_name(geo: WalkerGeometry, joint: int) -> str:
    """Name of the link (URDF) that carries a body joint's visuals: "hip", "torso"."""
    obj = geo.model.geometryObjects[geo.body_parts[joint][0].index]
    return geo.frame_names[obj.parentFrame]


# ---------------------------------------------------------------------------------------------- frames
