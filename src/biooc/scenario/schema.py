"""Schema of a biooc scenario file (version 1): pydantic models, one per YAML section.

Top-level sections map one-to-one to classes: ``model`` -> :class:`ModelSpec`,
``simulation`` -> :class:`SimulationSpec`, ``output`` -> :class:`OutputSpec`. An optimal
control ``problem`` section will be added next to ``simulation`` as its own class.
Every model forbids unknown keys. SI units throughout; a key in another unit says so
(``angles_deg``, ``frequency_hz``, ``phase_deg``).

Errors that a validator finds across fields (an unknown body name, a load of the wrong width)
are raised as :class:`pydantic_core.PydanticCustomError` of type ``biooc_field`` whose context
carries ``loc``, the location of the offending value relative to the model that raised it, and
``detail``, the message without the location. :mod:`biooc.scenario.load` uses both to point
at file:line:col.

References
----------
Maas (2014), sec. 5.2 (joints, velocity formulations: eqs. (5.24)/(5.26) relative,
(5.32)/(5.34) independent) and sec. 4.3 (the three-body pendulum).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, StringConstraints, field_validator, model_validator
from pydantic_core import PydanticCustomError

from biooc.scenario._base import (
    GROUND,
    Name,
    Positive,
    Spec,
    Vec3,
    field_error,
    field_path,
    unknown_name,
)
from biooc.scenario.activation import ActivationDynamicsSpec
from biooc.scenario.limits import MAX_BODIES, MAX_MUSCLES, MAX_SIMULATION_STEPS
from biooc.scenario.loads import ConstantLoad, HarmonicLoad, LoadSpec, TableLoad
from biooc.scenario.muscle import MuscleSpec
from biooc.scenario.path_spec import CoordinateSpec, WrapSurfaceSpec, check_point_paths
from biooc.scenario.problem import ProblemSpec, SolverSpec
from biooc.scenario.references import check_problem_references
from biooc.scenario.shapes import ConeShape, CuboidShape, CylinderShape, PyramidShape, ShapeSpec

__all__ = [
    "GROUND",
    "BodySpec",
    "ConeShape",
    "ConstantLoad",
    "CuboidShape",
    "CylinderShape",
    "HarmonicLoad",
    "InitialSpec",
    "JointSpec",
    "LoadSpec",
    "ModelSpec",
    "OutputSpec",
    "PyramidShape",
    "Scenario",
    "ShapeSpec",
    "SimulationSpec",
    "TableLoad",
    "Vec3",
    "field_path",
]

_ZERO_AXIS = 1e-12
_ORTHOGONAL_TOL = 1e-9
_TRIANGLE_TOL = 1e-12
_STEP_TOL = 1e-9


# --------------------------------------------------------------------------- model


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


# --------------------------------------------------------------------------- simulation


class InitialSpec(Spec):
    """Initial configuration and velocity; joints not named start at the reference
    configuration, at rest."""

    angles_deg: dict[str, list[float]] = Field(
        default_factory=dict,
        description="Joint name -> minimal coordinates in degrees: revolute 1 angle; cardan 2 "
        "(about the first, then the second axis); spherical 3 (intrinsic X-Y-Z Cardan angles "
        "about the parent's axes); free 3 (X-Y-Z Cardan orientation of the body).",
    )
    position: dict[str, Vec3] = Field(
        default_factory=dict,
        description="Free joints only: joint name -> centre of mass position, in m "
        "(default (0, 0, 0), the reference configuration).",
    )
    velocity: dict[str, list[float]] = Field(
        default_factory=dict,
        description="Joint name -> generalised velocities: free 6 (v in m/s, omega in rad/s, "
        "global); spherical 3, revolute 1, cardan 2, in rad/s.",
    )


class SimulationSpec(Spec):
    """Forward simulation: integrator, time grid, initial state and applied loads."""

    integrator: Literal["variational", "rk4", "dop853", "radau"] = Field(
        "variational",
        description="variational (DEL with the discrete null space method), or a minimal "
        "coordinate baseline: rk4 (fixed step), dop853 or radau (adaptive).",
    )
    dt: Positive = Field(description="Time step, in s (output step of adaptive baselines).")
    duration: Positive = Field(description="Simulated time, in s; an integer multiple of dt.")
    initial: InitialSpec = Field(default_factory=InitialSpec)
    loads: list[LoadSpec] = Field(default_factory=list, description="Applied joint loads.")
    newton_tol: Positive = Field(1e-13, description="Newton residual tolerance per step.")
    newton_max_iter: int = Field(30, ge=1, description="Newton iterations per step.")
    rtol: Positive = Field(1e-10, description="Relative tolerance of adaptive baselines.")
    atol: Positive = Field(1e-12, description="Absolute tolerance of adaptive baselines.")

    @model_validator(mode="after")
    def _check_grid(self) -> SimulationSpec:
        if self.duration / self.dt > MAX_SIMULATION_STEPS:
            msg = (
                f"duration / dt = {self.duration / self.dt:.3g} steps; at most "
                f"{MAX_SIMULATION_STEPS} are supported"
            )
            raise field_error(("dt",), msg)
        n = round(self.duration / self.dt)
        if n < 1 or abs(n * self.dt - self.duration) > _STEP_TOL * self.duration:
            msg = (
                f"duration {self.duration:g} s is not an integer multiple of dt {self.dt:g} s "
                f"(ratio {self.duration / self.dt:.6g})"
            )
            raise field_error(("duration",), msg)
        return self

    @property
    def n_steps(self) -> int:
        """Number of time steps, duration / dt."""
        return round(self.duration / self.dt)


class OutputSpec(Spec):
    """Where results go."""

    file: Annotated[str, StringConstraints(min_length=1)] | None = Field(
        None,
        description="Result file (HDF5), relative to the working directory and inside it; "
        "the loader fills in results/<name>.h5.",
    )

    @field_validator("file")
    @classmethod
    def _check_file(cls, v: str | None) -> str | None:
        # a shared scenario must not write outside the directory biooc runs in
        if v is None:
            return v
        parts = v.replace("\\", "/").split("/")
        if v.startswith(("/", "\\", "~")) or ":" in parts[0] or ".." in parts:
            msg = (
                f"must be a relative path inside the working directory, without '..' "
                f"(got {v!r}); use -o to write elsewhere"
            )
            raise PydanticCustomError("biooc_output", msg)
        if not v.endswith(".h5"):
            raise PydanticCustomError("biooc_output", f"must end in .h5 (got {v!r})")
        return v


# --------------------------------------------------------------------------- scenario


class Scenario(Spec):
    """A scenario file, schema version 1."""

    biooc: Literal[1] = Field(description="Schema version (the integer 1).")
    name: Name = Field(description="Scenario name, letters, digits, '_' and '-'.")
    description: str = ""
    applied_variant: Name | None = Field(
        None, description="Variant applied to produce this resolved scenario; set by the loader."
    )
    model: ModelSpec
    simulation: SimulationSpec | None = None
    problem: ProblemSpec | None = None
    solver: SolverSpec = Field(default_factory=SolverSpec)
    output: OutputSpec = Field(default_factory=OutputSpec)
    criterion_overrides: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="Criterion name -> override mapping, deep-merged into the document by the "
        "loader when that criterion is selected (e.g. torque bounds for joint_reaction).",
    )
    variants: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="Variant name -> override mapping, deep-merged into the document by the "
        "loader (mappings merge, other values replace).",
    )

    @field_validator("biooc", mode="before")
    @classmethod
    def _check_version_type(cls, v: Any) -> Any:
        if isinstance(v, bool):
            msg = f"schema version must be the integer 1, found {v!r}"
            raise PydanticCustomError("biooc_version", msg)
        return v

    @model_validator(mode="after")
    def _check_references(self) -> Scenario:
        from biooc.transcription.criteria import CRITERIA

        for name in self.criterion_overrides:
            if name not in CRITERIA:
                msg = unknown_name("criterion", "criteria", name, list(CRITERIA))
                raise field_error(("criterion_overrides", name), msg)
        if self.problem is not None:
            check_problem_references(self.model, self.problem)
        if self.simulation is None:
            return self
        joints = {j.name: j for j in self.model.joints}
        base = ("simulation", "initial")
        initial = self.simulation.initial
        sections: list[tuple[str, dict[str, Any], str]] = [
            ("angles_deg", initial.angles_deg, "n_angles"),
            ("position", initial.position, ""),
            ("velocity", initial.velocity, "n_dof"),
        ]
        for key, entries, count in sections:
            for name, values in entries.items():
                loc = (*base, key, name)
                if name not in joints:
                    raise field_error(loc, unknown_name("joint", "joints", name, list(joints)))
                joint = joints[name]
                if not count:
                    if joint.type != "free":
                        msg = f"position is for free joints only; joint {name!r} is {joint.type}"
                        raise field_error(loc, msg)
                    continue
                expected = getattr(joint, count)
                if len(values) != expected:
                    msg = (
                        f"{joint.type} joint {name!r} takes {expected} {key} values, "
                        f"found {len(values)}"
                    )
                    raise field_error(loc, msg)
        for i, load in enumerate(self.simulation.loads):
            loc = ("simulation", "loads", i)
            if load.joint not in joints:
                msg = unknown_name("joint", "joints", load.joint, list(joints))
                raise field_error((*loc, "joint"), msg)
            joint = joints[load.joint]
            n = joint.n_dof
            torque = load.torque
            widths: list[tuple[tuple[str | int, ...], int]]
            if isinstance(torque, TableLoad):
                widths = [(("values", r), len(row)) for r, row in enumerate(torque.values)]
            elif isinstance(torque, HarmonicLoad):
                widths = [(("amplitude",), len(torque.amplitude))]
                if torque.offset is not None:
                    widths.append((("offset",), len(torque.offset)))
            else:
                widths = [((), torque.width())]
            for sub, width in widths:
                if width != n:
                    msg = (
                        f"{joint.type} joint {load.joint!r} has {n} dof, so its load needs "
                        f"{n} components, found {width}"
                    )
                    raise field_error((*loc, "torque", *sub), msg)
        return self

    @model_validator(mode="after")
    def _check_ranges(self) -> Scenario:
        from biooc.scenario.ranges import check_scenario

        check_scenario(self)
        return self
