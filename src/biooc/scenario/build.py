"""Scenario spec -> model and problem objects. The one place that knows every layer."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.joints import CardanJoint, FreeJoint, Joint, RevoluteJoint, SphericalJoint
from biooc.scenario.schema import JointSpec, ModelSpec, Scenario, SimulationSpec


def build_joint(spec: JointSpec, formulation: str) -> Joint:
    """One joint of the model; ``parent: ground`` becomes ``None``."""
    parent = None if spec.parent == "ground" else spec.parent
    common = {
        "name": spec.name,
        "parent": parent,
        "child": spec.child,
        "point_parent": np.asarray(spec.point_parent, float),
        "point_child": np.asarray(spec.point_child, float),
        "formulation": formulation,
    }
    if spec.type == "free":
        return FreeJoint(**common)
    if spec.type == "spherical":
        return SphericalJoint(**common)
    if spec.type == "revolute":
        return RevoluteJoint(**common, axis=np.asarray(spec.unit_axis, float))
    n1, n2 = spec.unit_axes
    return CardanJoint(
        **common, axis_parent=np.asarray(n1, float), axis_child=np.asarray(n2, float)
    )


def build_chain(model: ModelSpec) -> Chain:
    """The :class:`Chain` of a model section."""
    bodies = []
    for b in model.bodies:
        mass, inertia = b.mass_properties()
        bodies.append(RigidBody(b.name, float(mass), tuple(float(x) for x in inertia)))
    joints = [build_joint(j, model.formulation) for j in model.joints]
    return Chain(
        bodies,
        joints,
        gravity=np.asarray(model.gravity, float),
        reference_point=np.asarray(model.reference_point, float),
    )


@dataclass(frozen=True)
class SimulationSetup:
    """Everything a forward simulation needs, in SI units."""

    chain: Chain
    q0: np.ndarray
    nu0: np.ndarray
    dt: float
    n_steps: int
    torque: Callable[[float], np.ndarray]
    integrator: str
    options: dict

    def run(self, dm=None, progress=None, compile=None):
        """Simulate this setup with its integrator and options; returns the Trajectory.
        ``compile`` (variational integrator) maps the Newton step's arithmetic to compiled C."""
        from biooc.mechanics.simulate import simulate

        return simulate(
            self.chain,
            self.q0,
            self.nu0,
            self.dt,
            self.n_steps,
            self.torque,
            integrator=self.integrator,
            dm=dm,
            progress=progress,
            compile=compile,
            **self.options,
        )


def initial_theta(chain: Chain, sim: SimulationSpec) -> np.ndarray:
    """Minimal coordinates (rad, m) of the initial configuration."""
    theta = np.zeros(chain.n_dof)
    for j in chain.joints:
        sl = chain.dof_slices[j.name]
        angles = np.radians(np.asarray(sim.initial.angles_deg.get(j.name, []), float))
        if isinstance(j, FreeJoint):
            theta[sl.start : sl.start + 3] = np.asarray(sim.initial.position.get(j.name, (0, 0, 0)))
            if angles.size:
                theta[sl.start + 3 : sl.stop] = angles
        elif angles.size:
            theta[sl] = angles
    return theta


def build_simulation(
    spec: Scenario,
    integrator: str | None = None,
    dt: float | None = None,
    duration: float | None = None,
) -> SimulationSetup:
    """Chain, initial state, loads and options of a scenario's ``simulation`` section.

    ``integrator``, ``dt`` and ``duration`` override the scenario's values (CLI options).
    """
    from biooc.errors import ScenarioError

    sim = spec.simulation
    if sim is None:
        msg = "the scenario has no 'simulation' section"
        raise ScenarioError(msg, path="simulation")
    from biooc.scenario.budget import check_simulation_budget

    step = float(dt if dt is not None else sim.dt)
    total = float(duration if duration is not None else sim.duration)
    # before anything is built or allocated (a --dt 1e-9 would ask for 37 GiB)
    n_steps = check_simulation_budget(len(spec.model.bodies), step, total, where="simulation")
    chain = build_chain(spec.model)
    q0 = np.asarray(chain.configuration_function()(initial_theta(chain, sim)))
    nu0 = np.zeros(chain.n_dof)
    for name, values in sim.initial.velocity.items():
        nu0[chain.dof_slices[name]] = values
    if n_steps < 1 or abs(n_steps * step - total) > 1e-9 * total:
        msg = f"duration {total} s is not a positive integer multiple of dt {step} s"
        raise ScenarioError(msg, path="simulation.duration")
    loads = [(chain.dof_slices[ld.joint], ld.torque) for ld in sim.loads]

    def torque(t: float) -> np.ndarray:
        tau = np.zeros(chain.n_dof)
        for sl, law in loads:
            tau[sl] += law.value(t)
        return tau

    options = {
        "tol": sim.newton_tol,
        "max_iter": sim.newton_max_iter,
        "rtol": sim.rtol,
        "atol": sim.atol,
    }
    return SimulationSetup(
        chain=chain,
        q0=q0.ravel(),
        nu0=nu0,
        dt=step,
        n_steps=n_steps,
        torque=torque,
        integrator=integrator or sim.integrator,
        options=options,
    )


def _theta_from_angles(chain: Chain, angles_deg: dict[str, list[float]]) -> np.ndarray:
    theta = np.zeros(chain.n_dof)
    for j in chain.joints:
        values = np.radians(np.asarray(angles_deg.get(j.name, []), float))
        if values.size:
            sl = chain.dof_slices[j.name]
            if isinstance(j, FreeJoint):
                theta[sl.start + 3 : sl.stop] = values
            else:
                theta[sl] = values
    return theta


def _director_bound(d, nodes: str | None = None):
    from biooc.transcription.problem import DirectorBound

    direction = None
    if d.direction is not None:
        direction = np.asarray(d.direction, float) / np.linalg.norm(d.direction)
    return DirectorBound(
        body=d.body,
        director=d.director,
        direction=direction,
        toward=None if d.toward is None else np.asarray(d.toward, float),
        lower=-np.inf if d.min is None else float(d.min),
        upper=np.inf if d.max is None else float(d.max),
        nodes=nodes or d.nodes,
    )


def _wrap_surfaces(model: ModelSpec, muscle, index: int):
    """The cylinders of the origin's and insertion's bodies and the sphere at their joint."""
    from biooc.errors import ScenarioError
    from biooc.muscles.geometry import BodyCylinder, WrapSurfaces

    def cylinder(end: str) -> BodyCylinder:
        body = model.body(getattr(muscle, end).body)
        shape = body.shape
        if shape is None or shape.kind != "cylinder":
            msg = f"a wrapping path needs a cylinder body, {body.name!r} is not one"
            raise ScenarioError(msg, path=f"model.muscles[{index}].{end}.body")
        radius = float(body.bone_radius if body.bone_radius is not None else shape.radius)
        point = np.asarray(getattr(muscle, end).point, float)
        axis = int(shape.axis)
        radial = np.delete(point, axis - 1)
        if np.linalg.norm(radial) < radius * (1 - 1e-9):
            msg = (
                f"the {end} lies {1e3 * np.linalg.norm(radial):.1f} mm from the axis of "
                f"{body.name!r}, inside its bone cylinder of radius {1e3 * radius:.1f} mm "
                "(set the body's bone_radius or move the point)"
            )
            raise ScenarioError(msg, path=f"model.muscles[{index}].{end}.point")
        return BodyCylinder(body.name, axis, radius, float(shape.length) / 2)

    c1, c2 = cylinder("origin"), cylinder("insertion")
    joint = next((j for j in model.joints if j.parent == c1.body and j.child == c2.body), None)
    if joint is None:
        msg = f"no joint connects {c1.body!r} to {c2.body!r} for the wrapping sphere"
        raise ScenarioError(msg, path=f"model.muscles[{index}].path")
    return WrapSurfaces(c1, c2, joint.name, float(muscle.sphere_radius))


def _screen_smooth_paths(chain, muscles: list, limits: list) -> list:
    """Smooth paths over a joint with finite limits on both its angles keep only the
    surfaces they can touch within those limits (exact: the others contribute nothing)."""
    import dataclasses

    from biooc.muscles.geometry import PathKind
    from biooc.muscles.smooth_path import screen_surfaces
    from biooc.transcription.cache_compile import compiled_function
    from biooc.transcription.cache_store import cached_value

    smooth = [m for m in muscles if m.geometry.path is PathKind.SMOOTH]
    if not smooth:
        return muscles
    bounds = {lim.joint: (lim.lower, lim.upper) for lim in limits}
    out = list(muscles)
    for joint in {m.geometry.wrap.joint for m in smooth}:
        lo, hi = bounds.get(joint, (None, None))
        if lo is None or lo.size != 2 or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            continue
        group = [
            i
            for i, m in enumerate(out)
            if m.geometry.path is PathKind.SMOOTH and m.geometry.wrap.joint == joint
        ]
        sl = chain.dof_slices[joint]

        def inputs(theta, group=group, sl=sl):
            th = ca.SX.zeros(chain.n_dof)
            th[sl] = theta
            q = chain.configuration(th)
            return [out[i].geometry.smooth_inputs(chain, q) for i in group]

        # compiled through the cache (64 kB of C for the arm's 7 muscles), and the verdict
        # kept there: a warm command reads it (0.25 s of throw's evaluations saved)
        flags = screen_surfaces(
            inputs, (lo[0], hi[0]), (lo[1], hi[1]), compiled_function, cached_value
        )
        for i, active in zip(group, flags, strict=True):
            geometry = dataclasses.replace(out[i].geometry, surfaces=active)
            out[i] = dataclasses.replace(out[i], geometry=geometry)
    return out


def build_muscles(model: ModelSpec) -> list:
    """The model's muscles as :class:`~biooc.muscles.actuation.Muscle` (geometry and Hill
    parameters); PCSA converted from cm^2 to m^2."""
    if not model.muscles:
        return []
    from biooc.muscles.actuation import Muscle
    from biooc.muscles.geometry import Attachment, MuscleGeometry, PathKind

    out = []
    chain_of = functools.cache(lambda: build_chain(model))
    for i, m in enumerate(model.muscles):
        if m.via or m.wraps:
            from biooc.scenario.build_paths import point_path_geometry

            out.append(Muscle(point_path_geometry(model, m, chain_of), _hill_parameters(m)))
            continue
        if model.muscle_path is not None:
            m = m.model_copy(update={"path": model.muscle_path})
        path = PathKind(m.path)
        geometry = MuscleGeometry(
            m.name,
            Attachment(m.origin.body, np.asarray(m.origin.point, float), m.origin.joint),
            Attachment(m.insertion.body, np.asarray(m.insertion.point, float), m.insertion.joint),
            path,
            None if path is PathKind.LINE else _wrap_surfaces(model, m, i),
        )
        out.append(Muscle(geometry, _hill_parameters(m)))
    return out


def _hill_parameters(m):
    """The Hill parameters of a muscle spec (PCSA from cm^2 to m^2)."""
    from biooc.muscles import hill

    extra = {}
    if m.v_max is not None:
        extra["v_max"] = m.v_max
    if m.l_min_ratio is not None:
        extra["l_min_ratio"] = m.l_min_ratio
    return hill.MuscleParameters(
        name=m.name,
        l_opt=m.l_opt,
        F_max=m.f_max,
        PCSA=0.0 if m.pcsa_cm2 is None else m.pcsa_cm2 * 1e-4,
        k_p=m.k_p,
        tendon_slack_length=m.tendon_slack_length,
        pennation_at_optimal=m.pennation_at_optimal,
        **extra,
    )


@dataclass
class ProblemSetup:
    """An optimal control problem with the start posture it was built from."""

    problem: object  # OptimalControlProblem
    theta_start: np.ndarray
    theta_reference: np.ndarray


def build_problem(spec: Scenario) -> ProblemSetup:
    """The :class:`OptimalControlProblem` of a scenario's ``problem`` section.

    N is ``problem.steps`` (``--nodes`` sets it in the loader,
    :func:`biooc.scenario.load.load_scenario`). The start posture is ``initial.angles_deg``
    or, with ``initial.point``, the posture
    closest to it that puts the point at its target (inverse kinematics).
    """
    from biooc.errors import ScenarioError
    from biooc.transcription.guess import inverse_kinematics
    from biooc.transcription.problem import (
        Circle,
        Criterion,
        HalfSpace,
        JointLimit,
        OptimalControlProblem,
        PointTarget,
    )

    ps = spec.problem
    if ps is None:
        msg = "the scenario has no 'problem' section"
        raise ScenarioError(msg, path="problem")
    from biooc.scenario.budget import check_nlp_budget

    check_nlp_budget(len(spec.model.bodies), ps.steps, len(spec.model.muscles), where="problem")
    chain = build_chain(spec.model)
    dt, dt_bounds = ps.time_step()

    def point_target(p):
        return PointTarget(p.body, np.asarray(p.point, float), np.asarray(p.target, float))

    limits = []
    for name, lim in ps.joint_limits.items():
        lo = np.array([np.nan if v is None else np.radians(v) for v in lim.min_deg])
        hi = np.array([np.nan if v is None else np.radians(v) for v in lim.max_deg])
        limits.append(JointLimit(name, lo, hi))
    from biooc.scenario.build_paths import coordinate_defaults_deg, coordinate_limits

    limits += [JointLimit(*lim) for lim in coordinate_limits(spec.model, set(ps.joint_limits))]
    directors = [_director_bound(d) for d in ps.directors]
    directors += [_director_bound(d, "final") for d in ps.final.directors]
    problem = OptimalControlProblem(
        chain=chain,
        n_steps=ps.steps,
        q_init=np.zeros(chain.n_q),
        dt=dt,
        dt_bounds=dt_bounds,
        final_rest=ps.final.rest,
        actuated={k: (np.inf if v is None else float(v)) for k, v in ps.actuation.items()},
        final_points=[point_target(p) for p in ps.final.points],
        joint_limits=limits,
        circles=[]
        if ps.circle is None
        else [
            Circle(
                ps.circle.body,
                np.asarray(ps.circle.point, float),
                np.asarray(ps.circle.center, float),
                float(ps.circle.radius),
                np.asarray(ps.circle.normal, float) / np.linalg.norm(ps.circle.normal),
            )
        ],
        half_spaces=[
            HalfSpace(
                h.body,
                np.asarray(h.point, float),
                np.asarray(h.normal, float) / np.linalg.norm(h.normal),
                float(h.offset),
                h.nodes,
            )
            for h in ps.half_spaces
        ],
        director_bounds=directors,
        effort_max=ps.effort_max,
        criteria=[Criterion(n, w, o) for n, w, o in ps.criterion_list()],
        muscles=_screen_smooth_paths(chain, build_muscles(spec.model), limits),
        activation_bounds=tuple(ps.activation_bounds),
        max_increment=None if ps.max_increment_deg is None else np.radians(ps.max_increment_deg),
        activation_dynamics=_activation_dynamics(spec.model, tuple(ps.activation_bounds)),
    )
    theta_ref = _theta_from_angles(
        chain, {**coordinate_defaults_deg(spec.model), **ps.initial.angles_deg}
    )
    theta_start = theta_ref
    if ps.initial.point is not None:
        theta_start = inverse_kinematics(
            problem,
            theta_ref,
            targets=[point_target(ps.initial.point)],
            director_bounds=[_director_bound(d, "final") for d in ps.initial.directors],
        )
    problem.q_init = np.asarray(chain.configuration_function()(theta_start)).ravel()
    return ProblemSetup(problem=problem, theta_start=theta_start, theta_reference=theta_ref)


def _activation_dynamics(model: ModelSpec, bounds: tuple[float, float]):
    """The model's :class:`~biooc.muscles.activation.ActivationDynamics`, or None."""
    dyn = model.activation_dynamics
    if dyn is None or not model.muscles:
        return None
    from biooc.errors import ScenarioError
    from biooc.muscles.activation import ActivationDynamics

    values = np.array([dyn.resolved(m.name) for m in model.muscles], dtype=object)
    initial = np.array([bounds[0] if v is None else v for v in values[:, 2]], float)
    lo, hi = bounds
    for m, a0 in zip(model.muscles, initial, strict=True):
        if not lo <= a0 <= hi:
            where = f".muscles.{m.name}" if m.name in dyn.muscles else ""
            msg = (
                f"initial activation {a0:g} of muscle {m.name!r} outside the activation "
                f"bounds [{lo:g}, {hi:g}]"
            )
            raise ScenarioError(msg, path=f"model.activation_dynamics{where}.initial")
    return ActivationDynamics(np.array(values[:, 0], float), np.array(values[:, 1], float), initial)
