"""Replay of a muscle-driven optimum through the variational integrator at a finer step.

The stored joint torques and muscle activations are held constant over each interval of the
optimum, and the forced discrete Euler-Lagrange equations (4.14), (A.12) with the discrete
muscle forces (6.23)-(6.24) are integrated at ``dt / refine``: each step solves for the
increment ``u_n+1`` by Newton's method on the exact CasADi Jacobian, the Hill force of the
step (6.19) depending on the new configuration through the path velocity. The deviation of
the replayed motion from the optimum at the optimum's nodes is the transcription error of the
coarse mesh, as for the torque-driven replay of :mod:`biooc.results.checks`.

``biooc check --replay`` runs it next to the continuous replay (which is the robust one):
at the optimum's own step it reproduces the stored optimum (throw, shotput: to 1e-8 m), and
the shipped throw replays at dt/10 within 1 % of the continuous replay (8.95 against 8.87 cm
at the worst node); but Newton still fails on some steps of some optima (the fastest steps of
throws solved with a 30-60 deg increment bound, even at dt), and the check then says where.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.mechanics.newton import newton

NEWTON_TOL = 1e-12  # relative to the step's momentum scale
NEWTON_FLOOR = 1e-13  # N s: round-off of the residual's terms, reached first on tiny substeps
NEWTON_MAX_ITER = 50


def _step_functions(problem):
    """(first, step) residual functions of the unknown increment and their Jacobians."""
    from biooc.mechanics.discrete import DiscreteMechanics
    from biooc.muscles.actuation import MuscleSet

    chain = problem.chain
    dm = DiscreteMechanics(chain)
    ms = MuscleSet(chain, problem.muscles)
    n_m, n_q, n_u = len(problem.muscles), chain.n_q, chain.n_dof
    u = ca.SX.sym("u", n_u)
    q_prev, q_now = ca.SX.sym("q_prev", n_q), ca.SX.sym("q_now", n_q)
    t_prev, t_now = ca.SX.sym("tau_prev", n_u), ca.SX.sym("tau_now", n_u)
    act, F_prev, h = ca.SX.sym("act", n_m), ca.SX.sym("F_prev", n_m), ca.SX.sym("h")
    p0 = ca.SX.sym("p0", n_q)
    q_next = chain.reparametrise(u, q_now)
    F_now = ms.forces(act, q_now, q_next, h)[0]
    impulse = h / 2 * (ms.force_map(q_now) @ (F_prev + F_now))
    P = chain.null_space(q_now)
    r_step = P.T @ (dm.del_residual(q_prev, q_now, q_next, t_prev, t_now, h) + impulse)
    first_impulse = h / 2 * (ms.force_map(q_now) @ F_now)
    r_first = P.T @ (dm.initial_balance(q_now, q_next, p0, t_now, h) + first_impulse)
    outs = ["residual", "jacobian", "q_next", "force"]
    step = ca.Function(
        "muscle_step",
        [u, q_prev, q_now, t_prev, t_now, act, F_prev, h],
        [r_step, ca.jacobian(r_step, u), q_next, F_now],
        ["u", "q_prev", "q_now", "tau_prev", "tau_now", "act", "F_prev", "dt"],
        outs,
    )
    first = ca.Function(
        "muscle_first_step",
        [u, q_now, p0, t_now, act, h],
        [r_first, ca.jacobian(r_first, u), q_next, F_now],
        ["u", "q_now", "p0", "tau_now", "act", "dt"],
        outs,
    )
    return first, step


def _newton(fn, u0: np.ndarray, args: tuple, scale: float, step: int):
    """The step's increment, configuration and tensions by :func:`~biooc.mechanics.newton.
    newton`, damped everywhere with up to 29 halvings (the muscles' force-velocity relation
    makes the step equations stiff at large substeps), on numpy's LU."""
    threshold = max(NEWTON_TOL * scale, NEWTON_FLOOR)
    u, q_next, F, _ = newton(
        lambda u: fn(u, *args), u0.copy(), threshold, 0.0, NEWTON_MAX_ITER, step,
        solve=np.linalg.solve, max_halvings=29, hint="the replay stops here",
    )  # fmt: skip
    return u, q_next, F


def replay_muscle_driven(
    problem,
    q: np.ndarray,
    controls: np.ndarray,
    activations: np.ndarray,
    dt: float,
    refine: int,
    substep_activations: np.ndarray | None = None,
) -> np.ndarray:
    """Configurations of the replay at the optimum's nodes, (N+1, 12K).

    Parameters
    ----------
    problem : the rebuilt OptimalControlProblem (with muscles). q : (N+1, 12K) the optimum.
    controls : (N, n_c) N m. activations : (N, n_muscles) 1. dt : s. refine : substeps.
    substep_activations : (N refine, n_muscles), the activation of each substep (activation
        dynamics integrated at the substep); default ``activations`` held on each interval.

    Raises
    ------
    SimulationError
        When Newton fails at a step.
    """
    first, step = _step_functions(problem)
    if substep_activations is None:
        substep_activations = np.repeat(activations, refine, axis=0)
    chain = problem.chain
    N = q.shape[0] - 1
    tau = problem.joint_torques(controls)
    h = dt / refine
    p0 = np.asarray(problem.initial_momentum, float)
    scale = chain.total_mass * max(np.abs(chain.gravity).max(), 1.0) * h
    qs = [q[0]]
    u = np.zeros(chain.n_dof)
    args = (q[0], p0, tau[0], substep_activations[0], h)
    u, q_next, F = _newton(first, u, args, scale, 1)
    qs.append(q_next)
    for j in range(1, N * refine):
        k_prev, k_now = (j - 1) // refine, j // refine
        args = (qs[-2], qs[-1], tau[k_prev], tau[k_now], substep_activations[j], F, h)
        momentum = np.abs(chain.mass_matrix @ (qs[-1] - qs[-2])).max() / h
        u, q_next, F = _newton(step, u, args, max(scale, momentum), j + 1)
        qs.append(q_next)
    return np.asarray(qs)[::refine]
