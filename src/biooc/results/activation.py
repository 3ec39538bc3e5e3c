"""Activation dynamics in ``biooc check`` (issue 17): the midpoint rule recomputed from a file's
excitations and activations, the deactivation bound, and the replay that integrates the
activation ODE together with the continuous mechanics.

The replay holds the torques and the excitations e_n on each interval (as the transcription
does) and integrates ``(theta, theta_dot, a)`` with DOP853: the Hill forces of the continuous
dynamics (:class:`biooc.mechanics.minimal.MinimalDynamics`) see the continuous activation
a(t), ``da/dt = r(e_n, a)`` (:mod:`biooc.muscles.activation`), not the interval's midpoint.
The fine variational replay gets the activations of the midpoint rule at its own step.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from biooc.errors import SimulationError
from biooc.muscles.activation import (
    activation_rate,
    deactivation_excess,
    integrate_midpoint,
    midpoint_residuals,
)

TOL_ACTIVATION = 1e-10  # the stored activations are re-projected: the rule holds to round-off
TOL_DEACTIVATION = 1e-6  # a_n+1 >= a_n (1 - dt / tau_deact) - this (issue 17)


def check_activation_dynamics(report, problem, stored) -> None:
    """Add the figures and problems of the activation dynamics of a stored optimum.

    Parameters
    ----------
    report : the :class:`~biooc.results.checks.CheckReport` to fill.
    problem : the rebuilt problem (with ``activation_dynamics``).
    stored : the file's data; ``excitations``, ``activation_nodes`` and ``activations`` map
        muscle names to arrays (N,), (N+1,) and (N,).
    """
    names = [m.name for m in problem.muscles]
    for key, label in (("excitations", "excitation"), ("activation_nodes", "activation_node")):
        missing = [n for n in names if n not in getattr(stored, key)]
        if missing:
            report.problems.append(f"muscles/{missing[0]}/{label} missing (activation dynamics)")
            return
    dyn, dt = problem.activation_dynamics, stored.dt
    e = np.column_stack([stored.excitations[n] for n in names])
    nodes = np.column_stack([stored.activation_nodes[n] for n in names])
    act = np.column_stack([stored.activations[n] for n in names])
    N = len(stored.time) - 1
    if e.shape != (N, len(names)) or nodes.shape != (N + 1, len(names)):
        report.problems.append(f"excitation or activation_node not of length {N} and {N + 1}")
        return
    ode, link = midpoint_residuals(e, nodes, act, dt, dyn)
    worst = float(max(np.abs(ode).max(), np.abs(link).max()))
    report.figures["activation_residual"] = worst
    if worst > TOL_ACTIVATION:
        n, k = np.unravel_index(np.argmax(np.maximum(np.abs(ode), np.abs(link))), ode.shape)
        report.problems.append(
            f"activation dynamics residual {worst:.2e} on interval {n} of muscle {names[k]!r} "
            f"(sound: <= {TOL_ACTIVATION:g}): the activations do not follow the excitations by "
            "the midpoint rule"
        )
    start = float(np.abs(nodes[0] - dyn.initial).max())
    if start > 1e-12:
        report.problems.append(f"activation at node 0 differs from the initial one by {start:.2e}")
    lo, hi = problem.activation_bounds
    if e.min() < lo - 1e-9 or e.max() > hi + 1e-9:
        msg = f"excitation in [{e.min():.6g}, {e.max():.6g}] outside [{lo:g}, {hi:g}]"
        report.problems.append(msg)
    excess = deactivation_excess(nodes, dt, dyn.tau_deact)
    report.figures["deactivation_excess"] = float(excess.max())
    if excess.max() > TOL_DEACTIVATION:
        n, k = np.unravel_index(np.argmax(excess), excess.shape)
        report.problems.append(
            f"muscle {names[k]!r} deactivates faster than tau_deact allows on interval {n}: "
            f"a_n+1 = {nodes[n + 1, k]:.6g} < a_n (1 - dt / tau_deact) = "
            f"{nodes[n, k] * (1 - dt / dyn.tau_deact[k]):.6g}"
        )


def _interval(md, y0, tau_n, e_n, dt, dyn, rtol, atol, n):
    n_x = y0.size - e_n.size

    def rhs(t, y):
        x, a = y[:n_x], y[n_x:]
        xdot = np.asarray(md.ode(x, tau_n, a)).ravel()
        return np.concatenate([xdot, activation_rate(e_n, a, dyn.tau_act, dyn.tau_deact)])

    sol = solve_ivp(rhs, (0.0, dt), y0, method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:
        msg = f"replay failed on interval {n}: {sol.message}"
        raise SimulationError(msg)
    return sol.y[:, -1]


def replay_with_activation(
    problem, q0, qdot0, tau, excitations, dt: float, rtol: float, atol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Configurations (N+1, 12K) and activations (N+1, n_muscles) of the continuous dynamics
    with the activation ODE, torques ``tau`` (N, n_dof) and excitations (N, n_muscles) held
    on each interval, from ``q0``, ``qdot0`` and the initial activations."""
    from biooc.mechanics.minimal import MinimalDynamics
    from biooc.muscles.actuation import muscle_applied_force

    md = MinimalDynamics(problem.chain, muscle_applied_force(problem.chain, problem.muscles))
    dyn = problem.activation_dynamics
    states = [np.concatenate([md.initial_state(q0, qdot0), dyn.initial])]
    for n in range(tau.shape[0]):
        states.append(_interval(md, states[-1], tau[n], excitations[n], dt, dyn, rtol, atol, n))
    ys = np.array(states)
    n_x = 2 * problem.chain.n_dof
    q = np.asarray(md.configuration.map(ys.shape[0])(ys[:, :n_x].T)).T
    return q, ys[:, n_x:]


def interval_defects_with_activation(
    problem, q, p, tau, excitations, nodes, dt: float, rtol: float, atol: float
) -> np.ndarray:
    """Configurations (N, 12K) after one interval of the continuous dynamics with the
    activation ODE from each node (q_n, the velocity of p_n, a_n)."""
    from biooc.mechanics.minimal import MinimalDynamics
    from biooc.muscles.actuation import muscle_applied_force

    md = MinimalDynamics(problem.chain, muscle_applied_force(problem.chain, problem.muscles))
    M = problem.chain.mass_matrix
    n_x = 2 * problem.chain.n_dof
    ends = []
    for n in range(tau.shape[0]):
        th = np.asarray(md.theta_of_q(q[n])).ravel()
        J = np.asarray(md.jacobian(th))
        y0 = np.concatenate([th, np.linalg.solve(J.T @ M @ J, J.T @ p[n]), nodes[n]])
        y1 = _interval(md, y0, tau[n], excitations[n], dt, problem.activation_dynamics,
                       rtol, atol, n)  # fmt: skip
        ends.append(np.asarray(md.configuration(y1[:n_x])).ravel())
    return np.array(ends)


def substep_activations(problem, excitations: np.ndarray, dt: float, refine: int) -> np.ndarray:
    """Interval activations (N refine, n_muscles) of the midpoint rule at dt / refine with each
    excitation held over its interval's substeps."""
    dyn = problem.activation_dynamics
    e = np.repeat(excitations, refine, axis=0)
    return integrate_midpoint(e, dyn.initial, dt / refine, dyn.tau_act, dyn.tau_deact)[1]
