"""Example E2 of Maas (2014) sec. 6.1.1.5, eq. (6.18), Figs. 6.11-6.14: an arm on a spherical
shoulder joint lifted by the three-component rat muscle scaled in force (see
:mod:`biooc.examples`).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.errors import SimulationError
from biooc.examples import three_component as tc
from biooc.examples.integrators import (
    GRAVITY,
    NEWTON_TOL,
    MuscleRun,
    _check_step,
    _energy_check,
    _integrate_ode,
)
from biooc.mechanics.bodies import RigidBody
from biooc.mechanics.chain import Chain
from biooc.mechanics.discrete import DiscreteMechanics
from biooc.mechanics.joints import SphericalJoint
from biooc.mechanics.newton import PackedStep, rootfinder_step


@dataclass(frozen=True)
class ArmLift:
    """Geometry and muscle of example E2 (our choice; the thesis' Fig. 6.11 gives none).

    The arm is a homogeneous cylinder (length 0.3 m, radius 0.02 m, density 1100 kg/m^3, so
    0.415 kg) hanging from a spherical shoulder joint at the origin, d3 along its axis
    pointing up. The insertion is on the anterior surface 0.05 m below the shoulder, body
    point (0, 0.02, 0.10); the origin is fixed on the trunk 0.1 m above the shoulder,
    slightly lateral and anterior, (0.02, 0.03, 0.10) m, so the straight line muscle
    (0.153 m) flexes the shoulder with a 23 mm moment arm and also abducts and rotates it a
    little: the motion is three-dimensional. The rat muscle's forces are scaled by
    ``force_scale`` (F_im 11.2 -> 44.8 N) so that it can lift the arm; a tendon, rigid,
    takes up the rest of the path so that the muscle starts at ``l_m = 52 mm`` (thesis
    E2b), with the CC in isometric equilibrium at A0 and the arm at rest.
    """

    length: float = 0.3
    radius: float = 0.02
    density: float = 1100.0
    insertion: tuple[float, float, float] = (0.0, 0.02, 0.10)
    origin: tuple[float, float, float] = (0.02, 0.03, 0.10)
    muscle_start_length: float = 0.052
    force_scale: float = 4.0
    base: tc.ThreeComponentParameters = tc.RAT_GASTROCNEMIUS

    @property
    def params(self) -> tc.ThreeComponentParameters:
        return self.base.scaled(self.force_scale)

    @property
    def mass(self) -> float:
        return self.density * np.pi * self.radius**2 * self.length

    def chain(self) -> Chain:
        m, r, L = self.mass, self.radius, self.length
        J1 = m * (3 * r**2 + L**2) / 12
        arm = RigidBody("arm", m, (J1, J1, m * r**2 / 2))
        shoulder = SphericalJoint("shoulder", None, "arm", np.zeros(3), np.array([0, 0, L / 2]))
        return Chain([arm], [shoulder], gravity=np.array([0.0, 0.0, -GRAVITY]))

    def hanging(self) -> np.ndarray:
        """Configuration (12,) of the hanging arm."""
        return np.concatenate([[0, 0, -self.length / 2], np.eye(3).ravel()])


class _ArmGeometry:
    """Muscle path quantities of :class:`ArmLift` as CasADi expressions."""

    def __init__(self, model: ArmLift, chain: Chain) -> None:
        self.model, self.chain = model, chain
        self.origin = ca.SX(np.asarray(model.origin, float))
        self.rho = np.asarray(model.insertion, float)
        qs = ca.SX.sym("q", 12)
        self.path_fn = ca.Function("arm_muscle_path", [qs], [self.path(qs)], ["q"], ["path"])
        self.tendon = float(self.path_fn(model.hanging())) - model.muscle_start_length

    def path(self, q):
        return ca.norm_2(self.origin - self.chain.body_point(q, "arm", self.rho))

    def direction(self, q):
        d = self.origin - self.chain.body_point(q, "arm", self.rho)
        return d / ca.norm_2(d)

    def muscle_length(self, q):
        return self.path(q) - self.tendon

    def unit_force(self, q):
        """Redundant force (12,) of a unit tension (N s / N s: per newton)."""
        return self.chain.point_force(q, "arm", self.rho, self.direction(q))


def _arm_step(model: ArmLift, chain: Chain, dm: DiscreteMechanics, geo: _ArmGeometry):
    p = model.params
    z = ca.SX.sym("z", 4)  # u_next (3, rad), dl_cc_next (m)
    names = ["q_now", "p_now", "F_now", "x_now", "v_now", "act_next", "dt"]
    params = [ca.SX.sym("q_now", 12), ca.SX.sym("p_now", 12)]
    params += [ca.SX.sym(n) for n in names[2:]]
    q_now, p_now, F_now, x_now, v_now, act_next, dt = params
    u, x = z[0:3], z[3]
    q_next = chain.reparametrise(u, q_now)
    node = tc.evaluate_node(geo.muscle_length(q_next), x, act_next, p)
    F_bar = 0.5 * (F_now + node.force)
    f_minus = dt / 2 * F_bar * geo.unit_force(q_now)  # (6.24)
    f_plus = dt / 2 * F_bar * geo.unit_force(q_next)  # (6.23), at the next node
    P = chain.null_space(q_now)
    r_mech = P.T @ (p_now + dm.d1_lagrangian(q_now, q_next, dt) + f_minus)  # (4.14), (A.12)
    r_cc = x - x_now - dt / 2 * (v_now + node.v_cc)  # (6.10)
    p_next = dm.d2_lagrangian(q_now, q_next, dt) + f_plus  # p+_n+1 (4.9), before projection
    return rootfinder_step(
        "arm_lift_step",
        z,
        params,
        names,
        ca.vertcat(r_mech, r_cc),
        {"q_next": q_next, "F_next": node.force, "v_next": node.v_cc, "p_next": p_next},
        tol=NEWTON_TOL,
    )


def _arm_observables(model: ArmLift, chain: Chain, geo: _ArmGeometry) -> ca.Function:
    q, mom = ca.SX.sym("q", 12), ca.SX.sym("p", 12)
    gravity_f = chain.gravity_force()
    G = chain.constraint_jacobian(q)
    Minv = ca.DM(np.diag(1.0 / np.diag(chain.mass_matrix)))
    # M^-1-orthogonal projection onto the hidden constraint G M^-1 p = 0
    p_t = mom - G.T @ ca.solve(G @ Minv @ G.T, G @ Minv @ mom)
    energy = 0.5 * ca.dot(p_t, Minv @ p_t) + chain.potential(q)
    return ca.Function(
        "arm_lift_observables",
        [q, mom],
        [
            energy,
            chain.angular_momentum(q, p_t),
            chain.moment(q, gravity_f),
            chain.moment(q, geo.unit_force(q)),
            geo.muscle_length(q),
        ],
        ["q", "p"],
        ["energy", "L", "moment_gravity", "moment_unit_muscle", "l_m"],
    )


def _arm_ode(model: ArmLift, chain: Chain, geo: _ArmGeometry):
    p = model.params
    th, thd = ca.SX.sym("theta", 3), ca.SX.sym("theta_dot", 3)
    x, W, act = ca.SX.sym("x"), ca.SX.sym("W"), ca.SX.sym("act")
    q = chain.configuration(th)
    J = ca.jacobian(q, th)
    qdot = J @ thd
    M = ca.DM(chain.mass_matrix)
    gravity_f = chain.gravity_force()
    l_m = geo.muscle_length(q)
    node = tc.evaluate_node(l_m, x, act, p)
    bias = ca.jacobian(qdot, th) @ thd
    rhs = J.T @ (gravity_f + node.force * geo.unit_force(q) - M @ bias)
    thdd = ca.solve(J.T @ M @ J, rhs)
    l_dot = ca.jacobian(l_m, th) @ thd
    y = ca.vertcat(th, thd, x, W)
    ydot = ca.vertcat(thd, thdd, node.v_cc, -node.force * l_dot)
    f = ca.Function("arm_lift_ode", [y, act], [ydot], ["y", "act"], ["y_dot"])
    jac = ca.Function(
        "arm_lift_ode_jacobian", [y, act], [ca.jacobian(ydot, y)], ["y", "act"], ["jac"]
    )
    nodes = ca.Function(
        "arm_lift_ode_nodes", [y], [q, M @ qdot, node.force], ["y"], ["q", "p", "force"]
    )
    return f, jac, nodes


def simulate_arm_lift(
    dt: float = 1e-4,
    t_end: float = 1.0,
    integrator: str = "variational",
    model: ArmLift | None = None,
    stimulus: str = "single",
    period: float = 1.0,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    progress: Callable[[int], None] | None = None,
) -> MuscleRun:
    """Example E2: a muscle lifts an arm on a spherical joint, Maas (2014) (6.18), Fig. 6.11.

    Parameters
    ----------
    dt : step (and output step), s. t_end : s. integrator : one of :data:`INTEGRATORS`.
    model : geometry and muscle, default :class:`ArmLift`.
    stimulus : ``"single"`` (E2a: (6.4) from t = 0) or ``"square"`` (E2b: on for half of
        each ``period`` s, :func:`~biooc.examples.three_component.square_wave_activation`).
    rtol, atol : tolerances of dop853 and radau.

    Returns
    -------
    MuscleRun with ``coordinates`` (N+1, 12), ``angular_momentum`` and ``lchec``.
    """
    model = model or ArmLift()
    p = model.params
    start = _time.perf_counter()
    chain = model.chain()
    geo = _ArmGeometry(model, chain)
    n_steps = round(t_end / dt)
    times = dt * np.arange(n_steps + 1)
    if stimulus == "single":

        def act_of_t(t):
            return tc.activation(t, p)
    elif stimulus == "square":

        def act_of_t(t):
            return tc.square_wave_activation(t, p, period)
    else:
        msg = f"unknown stimulus {stimulus!r}; known: single, square"
        raise SimulationError(msg)
    act = act_of_t(times)
    q0 = model.hanging()
    x0 = tc.isometric_cc_length(model.muscle_start_length, p.A0, p)
    obs = _arm_observables(model, chain, geo)
    work_state = None
    if integrator == "variational":
        dm = DiscreteMechanics(chain)
        step = PackedStep(_arm_step(model, chain, dm, geo))
        q = np.zeros((n_steps + 1, 12))
        mom = np.zeros((n_steps + 1, 12))
        x, F, v = (np.zeros(n_steps + 1) for _ in range(3))
        q[0], x[0] = q0, x0
        node0 = tc.evaluate_node(model.muscle_start_length, x0, act[0], p)
        F[0], v[0] = float(node0.force), float(node0.v_cc)
        weight = chain.total_mass * GRAVITY * model.length
        u = np.zeros(3)
        for n in range(n_steps):
            scale = [max(np.abs(mom[n]).max(), dt * weight)] * 3 + [1e-3]
            out = step(
                np.concatenate([u, [x[n] + dt * v[n]]]),
                q[n],
                mom[n],
                F[n],
                x[n],
                v[n],
                act[n + 1],
                dt,
                scale,
            )
            _check_step(out[1], n + 1, times[n + 1])
            u, x[n + 1] = out[0][:3], out[0][3]
            q[n + 1] = out[2]
            F[n + 1], v[n + 1] = out[3][0], out[4][0]
            mom[n + 1] = out[5]
            if progress is not None:
                progress(n + 1)
    else:
        f, jac, nodes = _arm_ode(model, chain, geo)
        y0 = np.concatenate([np.zeros(6), [x0, 0.0]])
        ys = _integrate_ode(integrator, f, jac, y0, times, act_of_t, rtol, atol)
        qs, ps, Fs = nodes.map(len(times))(ys.T)
        q, mom, F = np.asarray(qs).T, np.asarray(ps).T, np.asarray(Fs).ravel()
        x, work_state = ys[:, 6], ys[:, 7]
    E, L, T_g, t_m, l_m = (np.asarray(o).T for o in obs.map(len(times))(q.T, mom.T))
    E, l_m = E.ravel(), l_m.ravel()
    work, echec, eerr, state = _energy_check(E, F, l_m, work_state)
    F_bar = 0.5 * (F[:-1] + F[1:])
    impulse = dt / 2 * (T_g[:-1] + T_g[1:] + F_bar[:, None] * (t_m[:-1] + t_m[1:]))
    lchec = np.diff(L, axis=0) - impulse
    return MuscleRun(
        integrator=integrator,
        dt=dt,
        time=times,
        coordinates=q,
        muscle_length=l_m,
        cc_length=x,
        force=F,
        activation=act,
        energy=E,
        work=work,
        echec=echec,
        eerr=eerr,
        echec_state=state,
        wall_time_s=_time.perf_counter() - start,
        angular_momentum=L,
        lchec=lchec,
    )
