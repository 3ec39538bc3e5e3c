"""The ``model`` section of a scenario: rigid bodies, joints (a tree rooted at ground),
muscles and wrap surfaces, and the model's own consistency (unique names, one parent joint per
body, no cycle, muscle attachments on known bodies).

References
----------
Maas (2014), sec. 5.2 (joints, velocity formulations: eqs. (5.24)/(5.26) relative,
(5.32)/(5.34) independent).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from biooc.scenario._base import (
    GROUND,
    Name,
    Positive,
    Spec,
    Vec3,
    field_error,
    unknown_name,
)
from biooc.scenario.activation import ActivationDynamicsSpec
from biooc.scenario.limits import MAX_BODIES, MAX_MUSCLES
from biooc.scenario.muscle import MuscleSpec
from biooc.scenario.path_spec import CoordinateSpec, WrapSurfaceSpec, check_point_paths
from biooc.scenario.shapes import ShapeSpec

_ZERO_AXIS = 1e-12
_ORTHOGONAL_TOL = 1e-9
_TRIANGLE_TOL = 1e-12


class BodySpec(Spec):
    """A rigid body. Its frame (directors d1, d2, d3) sits at the centre of mass along the
    principal axes; in the reference configuration the directors equal the global axes."""

    name: Name = Field(description="Unique body name, referenced by joints.")
    shape: ShapeSpec | None = Field(
        None, description="Geometry; mass and inertia follow from it and `density`."
    )
    density: Positive = Field(1100.0, description="Density used with `shape`, in kg/m^3.")
    mass: Positive | None = Field(None, description="Explicit mass, in kg (instead of shape).")
    inertia: tuple[Positive, Positive, Positive] | None = Field(
        None,
        description="Explicit principal inertia (J11, J22, J33) about the centre of mass, "
        "in kg m^2 (instead of shape).",
    )
    payload: float = Field(
        0.0, ge=0, description="A point mass at the centre of mass (a held weight, ball), kg."
    )
    bone_radius: Positive | None = Field(
        None,
        description="Radius (m) of the bone cylinder that wrapping muscle paths go around, "
        "along the shape's axis; default: the shape's radius.",
    )

    @model_validator(mode="after")
    def _check_mass_source(self) -> BodySpec:
        explicit = (self.mass is not None, self.inertia is not None)
        if self.shape is not None and any(explicit):
            key = "mass" if self.mass is not None else "inertia"
            msg = f"body {self.name!r} has a shape and an explicit {key}; give one or the other"
            raise field_error((key,), msg)
        if self.shape is None and not all(explicit):
            if not any(explicit):
                msg = f"body {self.name!r} needs a shape, or mass and inertia"
                raise field_error((), msg)
            missing = "inertia" if self.inertia is None else "mass"
            msg = (
                f"body {self.name!r}: mass and inertia must be given together; {missing} is missing"
            )
            raise field_error((), msg)
        if self.inertia is not None:
            J = self.inertia
            for i in range(3):
                j, k = (i + 1) % 3, (i + 2) % 3
                if J[i] > (J[j] + J[k]) * (1 + _TRIANGLE_TOL):
                    msg = (
                        f"J{i + 1}{i + 1} = {J[i]:g} exceeds J{j + 1}{j + 1} + J{k + 1}{k + 1} = "
                        f"{J[j] + J[k]:g}; principal inertias of a rigid body satisfy the "
                        "triangle inequality"
                    )
                    raise field_error(("inertia",), msg)
        return self

    def mass_properties(self) -> tuple[float, Vec3]:
        """Mass and principal inertia about the centre of mass.

        Returns
        -------
        mass : float
            In kg.
        inertia : tuple of 3 float
            (J11, J22, J33) about d1, d2, d3 at the centre of mass, in kg m^2.
        """
        if self.shape is not None:
            mass, inertia = self.shape.mass_properties(self.density)
        else:
            assert self.mass is not None and self.inertia is not None  # by the validator
            mass, inertia = self.mass, self.inertia
        # a payload at the centre of mass adds mass but no inertia about it
        return mass + self.payload, inertia


_N_DOF = {"free": 6, "spherical": 3, "revolute": 1, "cardan": 2}
_N_ANGLES = {"free": 3, "spherical": 3, "revolute": 1, "cardan": 2}


def _unit(v: Vec3) -> Vec3:
    n = math.sqrt(sum(c * c for c in v))
    return (v[0] / n, v[1] / n, v[2] / n)


class JointSpec(Spec):
    """A joint between a parent (a body or ground) and a child body.

    Points and axes on a body are in its directors from its centre of mass; on ground they are
    global. In the reference configuration every body's directors equal the global axes.
    """

    name: Name = Field(description="Unique joint name.")
    type: Literal["free", "spherical", "revolute", "cardan"] = Field(
        description="free (6 dof), spherical (3), revolute (1), cardan (2)."
    )
    parent: Name = Field(GROUND, description="Parent body name, or 'ground'.")
    child: Name = Field(description="Child body name.")
    point_parent: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="Joint point in the parent's directors from its centre of mass, in m "
        "(a global point when the parent is ground).",
    )
    point_child: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="Joint point in the child's directors from its centre of mass, in m.",
    )
    axis: Vec3 | None = Field(
        None,
        description="Revolute only: rotation axis in the parent's directors (global when the "
        "parent is ground); any non-zero length.",
    )
    axes: tuple[Vec3, Vec3] | None = Field(
        None,
        description="Cardan only: first axis fixed in the parent (global when ground), second "
        "fixed in the child; orthogonal, any non-zero length.",
    )
    coordinates: list[CoordinateSpec] | None = Field(
        None,
        description="OpenSim coordinates of the joint's angles, in order (imported models): "
        "names for export, ranges as joint limits, defaults as the initial posture.",
    )

    @model_validator(mode="after")
    def _check_type_fields(self) -> JointSpec:
        t = self.type
        if t == "revolute" and self.axis is None:
            raise field_error(("axis",), f"revolute joint {self.name!r} needs an axis")
        if t != "revolute" and self.axis is not None:
            msg = f"axis is used by revolute joints only; joint {self.name!r} is {t}"
            raise field_error(("axis",), msg)
        if t == "cardan" and self.axes is None:
            msg = f"cardan joint {self.name!r} needs axes: [first (parent), second (child)]"
            raise field_error(("axes",), msg)
        if t != "cardan" and self.axes is not None:
            msg = f"axes is used by cardan joints only; joint {self.name!r} is {t}"
            raise field_error(("axes",), msg)
        if t == "free":
            if self.parent != GROUND:
                msg = (
                    f"a free joint makes its child free in space, so its parent must be "
                    f"{GROUND!r}, not {self.parent!r}"
                )
                raise field_error(("parent",), msg)
            if any(self.point_parent):
                msg = f"free joint {self.name!r} has no joint point; remove point_parent"
                raise field_error(("point_parent",), msg)
        vectors: list[tuple[tuple[str | int, ...], Vec3]] = []
        if self.axis is not None:
            vectors.append((("axis",), self.axis))
        if self.axes is not None:
            vectors += [(("axes", i), a) for i, a in enumerate(self.axes)]
        for loc, v in vectors:
            if math.sqrt(sum(c * c for c in v)) <= _ZERO_AXIS:
                raise field_error(loc, f"joint {self.name!r}: an axis must be non-zero")
        if self.axes is not None:
            a, b = (_unit(v) for v in self.axes)
            dot = sum(x * y for x, y in zip(a, b, strict=True))
            if abs(dot) > _ORTHOGONAL_TOL:
                msg = (
                    f"cardan joint {self.name!r}: the two axes must be orthogonal, "
                    f"their unit vectors have dot product {dot:.3g}"
                )
                raise field_error(("axes",), msg)
        return self

    @property
    def n_dof(self) -> int:
        """Degrees of freedom: free 6, spherical 3, revolute 1, cardan 2."""
        return _N_DOF[self.type]

    @property
    def n_angles(self) -> int:
        """Number of angles in ``initial.angles_deg``: free 3, spherical 3, revolute 1,
        cardan 2."""
        return _N_ANGLES[self.type]

    @property
    def unit_axis(self) -> Vec3 | None:
        """Normalised revolute axis, or None for other joint types."""
        return None if self.axis is None else _unit(self.axis)

    @property
    def unit_axes(self) -> tuple[Vec3, Vec3] | None:
        """Normalised cardan axes (first in parent, second in child), or None."""
        return None if self.axes is None else (_unit(self.axes[0]), _unit(self.axes[1]))


class ModelSpec(Spec):
    """The multibody model: bodies connected by joints into a tree rooted at ground."""

    gravity: Vec3 = Field((0.0, 0.0, -9.81), description="Gravitational acceleration, in m/s^2.")
    formulation: Literal["relative", "independent"] = Field(
        "relative",
        description="Velocity formulation of the joints: relative (Maas 2014, eqs. 5.24/5.26) "
        "or independent (eqs. 5.32/5.34).",
    )
    reference_point: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="Global point about which angular momentum is reported, in m.",
    )
    bodies: list[BodySpec] = Field(min_length=1, description="Rigid bodies, unique names.")
    joints: list[JointSpec] = Field(
        default_factory=list, description="Joints, unique names; one per body."
    )
    muscles: list[MuscleSpec] = Field(
        default_factory=list, description="Hill-type muscles, unique names."
    )
    muscle_path: Literal["line", "wrap", "smooth"] | None = Field(
        None,
        description="Path mode of every two-point muscle, overriding each muscle's `path`.",
    )
    wrap_surfaces: list[WrapSurfaceSpec] = Field(
        default_factory=list, description="Surfaces that muscle paths with wraps go around."
    )
    source: str = Field("", description="Where the model comes from (an imported .osim).")
    activation_dynamics: ActivationDynamicsSpec | None = Field(
        None,
        description="Excitation-driven muscles: activations follow first-order dynamics "
        "(time constants in s); without it the activations are the controls.",
    )

    @field_validator("bodies", "muscles")
    @classmethod
    def _check_size(cls, v: list, info) -> list:
        most = MAX_BODIES if info.field_name == "bodies" else MAX_MUSCLES
        if len(v) > most:
            msg = f"at most {most} {info.field_name} are supported (got {len(v)})"
            raise PydanticCustomError("biooc_limit", msg)
        return v

    @model_validator(mode="after")
    def _check_muscles(self) -> ModelSpec:
        bodies = [b.name for b in self.bodies]
        joints = {j.name: j for j in self.joints}
        seen: set[str] = set()
        check_point_paths(self)
        for i, m in enumerate(self.muscles):
            if m.name in seen:
                raise field_error(("muscles", i, "name"), f"duplicate muscle name {m.name!r}")
            seen.add(m.name)
            for end in ("origin", "insertion"):
                a = getattr(m, end)
                if a.body == GROUND and (m.via or m.wraps) and a.joint is None:
                    continue  # a path through points may start or end on ground
                if a.body not in bodies:
                    msg = unknown_name("body", "bodies", a.body, bodies)
                    raise field_error(("muscles", i, end, "body"), msg)
                if a.joint is not None:
                    j = joints.get(a.joint)
                    if j is None or j.type != "cardan" or j.child != a.body:
                        msg = (
                            f"frame joint {a.joint!r} must be a cardan joint whose child is "
                            f"{a.body!r}"
                        )
                        raise field_error(("muscles", i, end, "joint"), msg)
        dyn = self.activation_dynamics
        if dyn is not None:
            if not self.muscles:
                msg = "activation dynamics need muscles, but the model has none"
                raise field_error(("activation_dynamics",), msg)
            for name in dyn.muscles:
                if name not in seen:
                    msg = unknown_name("muscle", "muscles", name, sorted(seen))
                    raise field_error(("activation_dynamics", "muscles", name), msg)
            for name in sorted(seen):
                tau_act, tau_deact, _ = dyn.resolved(name)
                if tau_act > tau_deact:
                    where = ("muscles", name) if name in dyn.muscles else ()
                    msg = (
                        f"muscle {name!r}: tau_act {tau_act:g} s exceeds tau_deact "
                        f"{tau_deact:g} s; a muscle activates faster than it deactivates"
                    )
                    raise field_error(("activation_dynamics", *where), msg)
        return self

    @model_validator(mode="after")
    def _check_graph(self) -> ModelSpec:
        bodies: dict[str, int] = {}
        for i, body in enumerate(self.bodies):
            if body.name == GROUND:
                msg = f"{GROUND!r} is reserved for the inertial frame; rename the body"
                raise field_error(("bodies", i, "name"), msg)
            if body.name in bodies:
                msg = f"duplicate body name {body.name!r} (also bodies[{bodies[body.name]}])"
                raise field_error(("bodies", i, "name"), msg)
            bodies[body.name] = i
        joints: dict[str, int] = {}
        for k, joint in enumerate(self.joints):
            if joint.name in joints:
                msg = f"duplicate joint name {joint.name!r} (also joints[{joints[joint.name]}])"
                raise field_error(("joints", k, "name"), msg)
            joints[joint.name] = k
        known_parents = [GROUND, *bodies]
        parent_joint: dict[str, int] = {}
        for k, joint in enumerate(self.joints):
            if joint.parent not in bodies and joint.parent != GROUND:
                msg = unknown_name("body", "bodies", joint.parent, known_parents)
                raise field_error(("joints", k, "parent"), msg)
            if joint.child == GROUND:
                msg = f"{GROUND!r} cannot be a child; it is the fixed frame"
                raise field_error(("joints", k, "child"), msg)
            if joint.child not in bodies:
                msg = unknown_name("body", "bodies", joint.child, list(bodies))
                raise field_error(("joints", k, "child"), msg)
            if joint.child == joint.parent:
                msg = f"joint {joint.name!r} connects body {joint.child!r} to itself"
                raise field_error(("joints", k, "child"), msg)
            if joint.child in parent_joint:
                other = self.joints[parent_joint[joint.child]].name
                msg = (
                    f"body {joint.child!r} is the child of joints {other!r} and "
                    f"{joint.name!r}; each body has exactly one parent joint"
                )
                raise field_error(("joints", k, "child"), msg)
            parent_joint[joint.child] = k
        for name, i in bodies.items():
            if name not in parent_joint:
                msg = (
                    f"body {name!r} is the child of no joint; connect it with a joint "
                    "(type: free if it moves freely in space)"
                )
                raise field_error(("bodies", i, "name"), msg)
        for name in bodies:
            seen = [name]
            current = name
            while current != GROUND:
                current = self.joints[parent_joint[current]].parent
                if current in seen:
                    cycle = " -> ".join([*seen[seen.index(current) :], current])
                    k = parent_joint[current]
                    msg = f"the joints form a cycle not connected to ground: {cycle}"
                    raise field_error(("joints", k, "parent"), msg)
                seen.append(current)
        return self

    def body(self, name: str) -> BodySpec:
        """The body called ``name``."""
        return next(b for b in self.bodies if b.name == name)

    def joint(self, name: str) -> JointSpec:
        """The joint called ``name``."""
        return next(j for j in self.joints if j.name == name)
