"""Minimal-coordinate dynamics of a chain for the non-structure-preserving baselines.

The configuration is ``q = Phi(theta)`` (:meth:`Chain.configuration`); with ``J = dPhi/dtheta``
the equations of motion are ``J^T M J theta'' = J^T (f_g + B tau - M (dJ/dt) theta')`` (Maas
2014, (3.29)-(3.30)), all derivatives by CasADi's AD. Integrators: fixed-step classical RK4 and
scipy's adaptive DOP853 and Radau (with the exact Jacobian), the counterparts of the thesis'
ode8 and ode14x.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from biooc.errors import SimulationError
from biooc.mechanics.chain import Chain
from biooc.mechanics.integrators import MINIMAL_INTEGRATORS, Integrator


def integrate_adaptive(
    rhs, jac, method: str, times: np.ndarray, x0: np.ndarray, rtol: float, atol: float
) -> np.ndarray:
    """States (N+1, n) at ``times`` by scipy's DOP853 or Radau (``jac(t, x)``, exact, is
    used by Radau only).

    Raises
    ------
    SimulationError
        If the integrator fails.
    """
    kwargs = {"jac": jac} if method == Integrator.RADAU else {}
    sol = solve_ivp(
        rhs,
        (times[0], times[-1]),
        x0,
        method={Integrator.DOP853: "DOP853", Integrator.RADAU: "Radau"}[Integrator(method)],
        t_eval=times,
        rtol=rtol,
        atol=atol,
        **kwargs,
    )
    if not sol.success:
        msg = f"{method} failed: {sol.message}"
        raise SimulationError(msg)
    return sol.y.T


@dataclass(frozen=True)
class AppliedForce:
    """A generalised force on a chain beyond gravity and the joint torques, driven by inputs
    of its own that a replay holds on each interval (the muscles' activations:
    :func:`biooc.muscles.actuation.muscle_applied_force`).

    Attributes
    ----------
    force : callable
        ``force(q, q_dot, u)`` -> the redundant force (12K,) (N), CasADi SX in and out.
    n_inputs : int
        Size of the input ``u``.
    input_name : str
        Name of ``u`` in the functions of :class:`MinimalDynamics`.
    """

    force: Callable[[ca.SX, ca.SX, ca.SX], ca.SX]
    n_inputs: int
    input_name: str = "u"


class MinimalDynamics:
    """Equations of motion of a chain in its minimal coordinates theta.

    With ``applied`` the applied forces include ``applied.force(q, q', u)`` (for muscles the
    Hill forces (6.19) at the continuous path velocity), and the functions below take its
    input ``u`` as a third input.
    """

    def __init__(self, chain: Chain, applied: AppliedForce | None = None) -> None:
        self.chain = chain
        n = chain.n_dof
        th, thd, tau = ca.SX.sym("theta", n), ca.SX.sym("theta_dot", n), ca.SX.sym("tau", n)
        q = chain.configuration(th)
        J = ca.jacobian(q, th)
        qdot = J @ thd
        M = ca.DM(chain.mass_matrix)
        gravity_f = chain.gravity_force()
        bias = ca.jacobian(qdot, th) @ thd  # (dJ/dt) theta_dot
        f_applied = gravity_f + chain.joint_forces(q, tau)
        inputs, names = [tau], ["tau"]
        if applied is not None:
            u = ca.SX.sym(applied.input_name, applied.n_inputs)
            f_applied = f_applied + applied.force(q, qdot, u)
            inputs, names = [tau, u], ["tau", applied.input_name]
        M_red = J.T @ M @ J
        rhs = J.T @ (f_applied - M @ bias)
        thdd = ca.solve(M_red, rhs)
        qddot = J @ thdd + bias
        # constraint force -G^T lam = M qddot - f (continuous multipliers), for reactions
        G = chain.constraint_jacobian(q)
        Minv = ca.DM(np.diag(1.0 / np.diag(chain.mass_matrix)))
        lam = ca.solve(G @ Minv @ G.T, G @ Minv @ (f_applied - M @ qddot))
        x = ca.vertcat(th, thd)
        xdot = ca.vertcat(thd, thdd)
        self.ode = ca.Function("minimal_ode", [x, *inputs], [xdot], ["x", *names], ["x_dot"])
        self.ode_jac = ca.Function(
            "minimal_ode_jacobian", [x, *inputs], [ca.jacobian(xdot, x)], ["x", *names], ["jac"]
        )
        self.state_map = ca.Function(
            "minimal_state_map",
            [x, *inputs],
            [q, M @ qdot, lam],
            ["x", *names],
            ["q", "p", "lam"],
        )
        self.configuration = ca.Function("minimal_configuration", [x], [q], ["x"], ["q"])
        self.theta_of_q = ca.Function(
            "minimal_coordinates",
            [chain_q := ca.SX.sym("q", chain.n_q)],
            [chain.minimal_coordinates(chain_q)],
            ["q"],
            ["theta"],
        )
        self.jacobian = ca.Function("minimal_jacobian", [th], [J], ["theta"], ["J"])

    def initial_state(self, q0: np.ndarray, qdot0: np.ndarray) -> np.ndarray:
        """(theta, theta_dot) of a configuration and a tangent velocity."""
        th0 = np.asarray(self.theta_of_q(q0)).ravel()
        J = np.asarray(self.jacobian(th0))
        thd0 = np.linalg.lstsq(J, qdot0, rcond=None)[0]
        return np.concatenate([th0, thd0])

    def integrate(
        self,
        method: str,
        x0: np.ndarray,
        times: np.ndarray,
        torque: Callable[[float], np.ndarray],
        rtol: float = 1e-10,
        atol: float = 1e-12,
    ) -> np.ndarray:
        """States (N+1, 2 n_dof) at ``times`` by ``rk4`` (fixed step = output step),
        ``dop853`` or ``radau`` (adaptive, sampled at ``times``)."""
        n = self.chain.n_dof

        def f(t, x):
            return np.asarray(self.ode(x, torque(t))).ravel()

        if method == Integrator.RK4:
            xs = np.zeros((len(times), 2 * n))
            xs[0] = x0
            for k in range(len(times) - 1):
                t, h, x = times[k], times[k + 1] - times[k], xs[k]
                k1 = f(t, x)
                k2 = f(t + h / 2, x + h / 2 * k1)
                k3 = f(t + h / 2, x + h / 2 * k2)
                k4 = f(t + h, x + h * k3)
                xs[k + 1] = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                if not np.all(np.isfinite(xs[k + 1])):
                    msg = f"rk4 diverged at step {k + 1} (t = {times[k + 1]:.6g} s)"
                    raise SimulationError(msg)
            return xs
        if method in (Integrator.DOP853, Integrator.RADAU):
            return integrate_adaptive(
                f,
                lambda t, x: np.asarray(self.ode_jac(x, torque(t))),
                method,
                times,
                x0,
                rtol,
                atol,
            )
        known = ", ".join(MINIMAL_INTEGRATORS)
        msg = f"unknown minimal-coordinate integrator {method!r}; known: {known}"
        raise SimulationError(msg)


def replay(
    chain: Chain,
    q0: np.ndarray,
    qdot0: np.ndarray,
    tau: np.ndarray,
    dt: float,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    applied: AppliedForce | None = None,
    inputs: np.ndarray | None = None,
) -> np.ndarray:
    """Configurations (N+1, 12K) of the continuous dynamics under piecewise-constant torques
    ``tau`` (N, n_dof) held on each interval of length dt: an accurate reference (DOP853 per
    interval, so no step straddles a torque jump) to check how physical a discrete optimum is.

    With ``applied``, its ``inputs`` (N, n_inputs) are held on each interval too (for muscles
    the activations: the Hill forces follow the continuous path length and velocity).
    """
    md = MinimalDynamics(chain, applied)
    states = [md.initial_state(q0, qdot0)]
    for n in range(tau.shape[0]):
        held = inputs if applied is not None else None
        states.append(_interval(md, states[-1], n, tau, held, dt, rtol, atol))
    xs = np.array(states)
    return np.asarray(md.configuration.map(xs.shape[0])(xs.T)).T


def _interval(md: MinimalDynamics, x0, n: int, tau, inputs, dt: float, rtol, atol):
    """State at the end of interval n (DOP853 from ``x0``, ``tau[n]`` and, with an applied
    force, ``inputs[n]`` held)."""
    args = (tau[n], inputs[n]) if inputs is not None else (tau[n],)
    sol = solve_ivp(
        lambda t, y: np.asarray(md.ode(y, *args)).ravel(),
        (0.0, dt),
        x0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        msg = f"replay failed on interval {n}: {sol.message}"
        raise SimulationError(msg)
    return sol.y[:, -1]


def interval_defects(
    chain: Chain,
    q: np.ndarray,
    p: np.ndarray,
    tau: np.ndarray,
    dt: float,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    applied: AppliedForce | None = None,
    inputs: np.ndarray | None = None,
) -> np.ndarray:
    """Configurations (N, 12K) reached by the continuous dynamics over one interval from each
    node of a discrete trajectory: interval n starts at ``q[n]`` with the velocity of the node
    momentum ``p[n]`` (``J^T M J theta' = J^T p``, the mass-weighted projection onto the
    constraint manifold's tangent space, which removes the constraint-impulse part of the
    discrete momentum) and holds ``tau[n]`` (and ``inputs[n]``). Compared with ``q[n+1]``
    this is the local error of the transcription, free of the open-loop amplification an
    unstable motion adds to a replay from the start (multiple-shooting defects).
    """
    md = MinimalDynamics(chain, applied)
    M = chain.mass_matrix
    ends = []
    for n in range(tau.shape[0]):
        th = np.asarray(md.theta_of_q(q[n])).ravel()
        J = np.asarray(md.jacobian(th))
        x0 = np.concatenate([th, np.linalg.solve(J.T @ M @ J, J.T @ p[n])])
        x1 = _interval(md, x0, n, tau, inputs if applied is not None else None, dt, rtol, atol)
        ends.append(np.asarray(md.configuration(x1)).ravel())
    return np.array(ends)
