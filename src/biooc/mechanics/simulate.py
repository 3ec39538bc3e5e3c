"""Forward simulation: the variational integrator (Newton on the exact CasADi Jacobian of the
reduced discrete Euler-Lagrange equations (4.14)) and the minimal-coordinate baselines, with
the post-processing every result carries (energies, momenta, residuals, reactions).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from biooc.errors import SimulationError
from biooc.mechanics.chain import Chain
from biooc.mechanics.discrete import DiscreteMechanics, hidden_projection, node_multipliers
from biooc.mechanics.integrators import INTEGRATORS, MINIMAL_INTEGRATORS, Integrator
from biooc.mechanics.newton import Compile, NewtonChunks, newton, residual_levels


@dataclass
class Trajectory:
    """A simulated motion sampled at the nodes ``t_n = n dt``.

    Attributes
    ----------
    time : (N+1,) s. q : (N+1, 12K) configurations (m, and unit directors).
    p : (N+1, 12K) node momenta (N s). lam : (N+1, m) Lagrange multipliers (N).
    tau : (N, n_dof) joint torques on each interval (N m; N for a free joint's force).
    u : (N, n_dof) incremental coordinates of each step (variational only, else NaN).
    integrator : name. wall_time_s : s, the whole integration. stepping_time_s : s, of it the
        steps alone (variational; without building or loading the step functions and
        without the multipliers afterwards), NaN where not measured.
    newton_iterations : (N,) per step (variational).
    applied : optional (f_plus, f_minus), each (N+1, 12K) N s: further discrete forces at the
        nodes (the muscles' (6.23)-(6.24)); their moment enters the momentum balance, where a
        muscle attached to ground makes it external.
    """

    time: np.ndarray
    q: np.ndarray
    p: np.ndarray
    lam: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    integrator: str
    dt: float
    wall_time_s: float
    newton_iterations: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    applied: tuple[np.ndarray, np.ndarray] | None = None
    stepping_time_s: float = float("nan")

    @property
    def n_steps(self) -> int:
        return len(self.time) - 1


def sample_torques(
    torque: Callable[[float], np.ndarray], times: np.ndarray, n_dof: int
) -> np.ndarray:
    """tau_n = torque(t_n + dt/2), the midpoint value on each interval, (N, n_dof)."""
    mids = 0.5 * (times[:-1] + times[1:])
    return np.array([np.asarray(torque(t), float).reshape(n_dof) for t in mids]).reshape(-1, n_dof)


def initial_momentum(dm: DiscreteMechanics, q0: np.ndarray, nu0: np.ndarray) -> np.ndarray:
    """p_0 = M P(q_0) nu_0 (N s) for generalised velocities nu_0 of the formulation."""
    qdot = np.asarray(dm.function("velocity")(q0, nu0)).ravel()
    return dm.chain.mass_matrix @ qdot


def simulate_variational(
    chain: Chain,
    q0: np.ndarray,
    nu0: np.ndarray,
    dt: float,
    n_steps: int,
    torque: Callable[[float], np.ndarray],
    tol: float = 1e-13,
    max_iter: int = 30,
    progress: Callable[[int], None] | None = None,
    dm: DiscreteMechanics | None = None,
    *,
    python_loop: bool = False,
    compile: Compile | None = None,
) -> Trajectory:
    """Integrate with the symplectic-momentum scheme, Maas (2014) eqs. (4.14), (A.12).

    Each step solves ``R(u_n+1) = 0`` by Newton's method on the exact Jacobian, starting from
    the previous increment. Converged when ``|R|_inf <= tol * s`` where s is the largest of
    the momentum ``|M (q_n - q_n-1)| / dt``, the weight impulse and the torque impulse of a
    step, so the tolerance is relative; or when Newton stalls within 1e3 times the round-off
    level ``eps |M| |q| / dt`` of the residual (small dt).

    The steps after the first run in chunks, one CasADi call each
    (:class:`~biooc.mechanics.newton.NewtonChunks`), sized to take about 20 ms so that
    Ctrl-C, handled between chunks, stops the loop at once; ``progress(n)`` is called after
    every chunk with the number of steps done. A step that needs damping or many iterations
    is redone by the plain Python loop (:func:`~biooc.mechanics.newton.newton`), which also
    raises the errors. ``python_loop=True`` runs every step in that loop: the reference the
    chunks are tested against, bit for bit, and many times slower. ``compile`` maps the
    chunks' arithmetic to compiled C (``biooc simulate`` passes
    :func:`biooc.transcription.cache_compile.compiled_function`).

    Raises
    ------
    SimulationError
        When Newton fails at a step: the message names the step, time and residual.
    """
    dm = dm or DiscreteMechanics(chain)
    start = _time.perf_counter()
    times = dt * np.arange(n_steps + 1)
    tau = np.ascontiguousarray(sample_torques(torque, times, chain.n_dof))
    p0 = initial_momentum(dm, q0, nu0)
    q = np.zeros((n_steps + 1, chain.n_q))
    u = np.zeros((n_steps, chain.n_dof))
    iters = np.zeros(n_steps, int)
    q[0] = q0
    # every function built before the loop starts (see NewtonChunks.prepare)
    step, first = dm.function("step"), dm.function("first_step")
    chunks = None
    if not python_loop and n_steps >= 2:
        chunks = NewtonChunks.of(dm, compile).prepare(n_steps)
    stepping_from = _time.perf_counter()
    if n_steps:

        def eval_first(x):
            return first(x, q[0], p0, tau[0], dt)

        threshold, floor = residual_levels(
            chain, dt, tol, np.abs(p0).max(), np.abs(tau[0]).max(), np.abs(q[0]).max()
        )
        u[0], q[1], iters[0] = newton(
            eval_first, np.zeros(chain.n_dof), threshold, floor, max_iter, 1, times[1]
        )
        if progress is not None:
            progress(1)

    def python_step(n: int) -> None:
        """Step n (q_n+1 from q_n-1, q_n) by the reference Newton loop."""
        tau_prev, tau_now = tau[n - 1], tau[n]

        def eval_at(x):
            return step(x, q[n - 1], q[n], tau_prev, tau_now, dt)

        scale = np.abs(chain.mass_matrix @ (q[n] - q[n - 1])).max() / dt
        tau_level = max(np.abs(tau_prev).max(), np.abs(tau_now).max())
        threshold, floor = residual_levels(chain, dt, tol, scale, tau_level, np.abs(q[n]).max())
        u[n], q[n + 1], iters[n] = newton(
            eval_at, u[n - 1].copy(), threshold, floor, max_iter, n + 1, times[n + 1]
        )

    if chunks is None:
        for n in range(1, n_steps):
            python_step(n)
            if progress is not None:
                progress(n + 1)
    else:
        chunks.run(q, u, iters, tau, dt, tol, max_iter, python_step, progress)
    stepping = _time.perf_counter() - stepping_from
    lam, p = node_multipliers(dm, q, tau, dt, p0)
    return Trajectory(
        time=times,
        q=q,
        p=p,
        lam=lam,
        tau=tau,
        u=u,
        integrator=Integrator.VARIATIONAL.value,
        dt=dt,
        wall_time_s=_time.perf_counter() - start,
        newton_iterations=iters,
        stepping_time_s=stepping,
    )


def simulate_minimal(
    chain: Chain,
    q0: np.ndarray,
    nu0: np.ndarray,
    dt: float,
    n_steps: int,
    torque: Callable[[float], np.ndarray],
    method: str,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    dm: DiscreteMechanics | None = None,
) -> Trajectory:
    """Integrate in minimal coordinates by ``rk4``, ``dop853`` or ``radau``.

    The same initial configuration and velocity as the variational run; outputs sampled at
    the same nodes. ``p`` is the continuous momentum M q-dot and ``lam`` the continuous
    multipliers, from the accelerations.
    """
    from biooc.mechanics.minimal import MinimalDynamics  # scipy.integrate: 0.5 s to import

    dm = dm or DiscreteMechanics(chain)
    start = _time.perf_counter()
    md = MinimalDynamics(chain)
    times = dt * np.arange(n_steps + 1)
    qdot0 = np.asarray(dm.function("velocity")(q0, nu0)).ravel()
    x0 = md.initial_state(q0, qdot0)
    xs = md.integrate(method, x0, times, torque, rtol=rtol, atol=atol)
    tau_nodes = np.array([np.asarray(torque(t), float).reshape(chain.n_dof) for t in times])
    q, p, lam = (np.asarray(a).T for a in md.state_map.map(len(times))(xs.T, tau_nodes.T))
    return Trajectory(
        time=times,
        q=q,
        p=p,
        lam=lam,
        tau=sample_torques(torque, times, chain.n_dof),
        u=np.full((n_steps, chain.n_dof), np.nan),
        integrator=method,
        dt=dt,
        wall_time_s=_time.perf_counter() - start,
    )


@dataclass
class Diagnostics:
    """Invariants and loads of a trajectory; see the HDF5 layout in the README for units."""

    energy_kinetic: np.ndarray
    energy_potential: np.ndarray
    energy_total: np.ndarray
    angular_momentum: np.ndarray
    momentum_residual: np.ndarray
    constraint_residual: np.ndarray
    com: dict[str, np.ndarray]
    angles: dict[str, np.ndarray]
    reaction_force: dict[str, np.ndarray]
    reaction_torque: dict[str, np.ndarray]

    @property
    def max_constraint_residual(self) -> float:
        return float(np.max(self.constraint_residual))

    @property
    def max_momentum_residual(self) -> float:
        return float(np.max(np.abs(self.momentum_residual)))


def diagnose(chain: Chain, traj: Trajectory, dm: DiscreteMechanics | None = None) -> Diagnostics:
    """Energies, angular momentum about the reference point, the momentum balance residual,
    constraint residuals, centres of mass, joint angles and joint reactions of a trajectory.

    The momentum balance of step n is
    ``L_(n+1) - L_n - dt/2 (T(q_n) + T(q_n+1))`` where T is the moment about x0 of gravity,
    the applied loads (tau_n on the step) and the constraint forces ``-G^T lam`` (only the
    ground joints' couples survive). For the variational integrator it vanishes to round-off
    (discrete Noether theorem, Maas (2014) 4.1.3); the baselines show their error.
    The kinetic energy uses the node momentum projected onto the hidden constraint.
    """
    dm = dm or DiscreteMechanics(chain)
    g, G = dm.evaluate("constraints", traj.q)
    out = dm.evaluate("observables", traj.q, traj.p, traj.lam)
    names = dm.function("observables").name_out()
    res = dict(zip(names, out, strict=True))
    Minv = 1.0 / np.diag(chain.mass_matrix)
    pt = hidden_projection(chain, G, traj.p)
    T = 0.5 * np.sum(pt * pt * Minv, axis=1)
    V = res["V"].ravel()
    L = res["L"]
    q_pairs = np.vstack([traj.q[:-1], traj.q[1:]])
    tau_pairs = np.vstack([traj.tau, traj.tau])
    (mom_applied,) = dm.evaluate("applied_moment", q_pairs, tau_pairs)
    n = traj.n_steps
    passive = res["moment_passive"]
    impulse = traj.dt / 2 * (passive[:-1] + passive[1:] + mom_applied[:n] + mom_applied[n:])
    if traj.applied is not None:
        # step n carries f-_n at q_n and f+_n+1 at q_n+1 (already impulses, N s)
        qs, fs = ca.SX.sym("q", chain.n_q), ca.SX.sym("f", chain.n_q)
        moment = ca.Function("applied_force_moment", [qs, fs], [chain.moment(qs, fs)])
        f_plus, f_minus = traj.applied
        m_minus = np.asarray(moment.map(n)(traj.q[:-1].T, f_minus[:-1].T)).T
        m_plus = np.asarray(moment.map(n)(traj.q[1:].T, f_plus[1:].T)).T
        impulse = impulse + m_minus + m_plus
    residual = L[1:] - L[:-1] - impulse
    force = {j.name: res[f"force_{j.name}"] for j in chain.joints if f"force_{j.name}" in res}
    couple = {j.name: res[f"couple_{j.name}"] for j in chain.joints if f"couple_{j.name}" in res}
    return Diagnostics(
        energy_kinetic=T,
        energy_potential=V,
        energy_total=T + V,
        angular_momentum=L,
        momentum_residual=residual,
        constraint_residual=np.abs(g).max(axis=1),
        com={b.name: res[f"com_{b.name}"] for b in chain.bodies},
        angles={j.name: res[f"angle_{j.name}"] for j in chain.joints},
        reaction_force=force,
        reaction_torque=couple,
    )


def simulate(
    chain: Chain, q0, nu0, dt, n_steps, torque, integrator=Integrator.VARIATIONAL.value, **kw
) -> Trajectory:
    """Dispatch to :func:`simulate_variational` or :func:`simulate_minimal`."""
    if integrator == Integrator.VARIATIONAL:
        kw = {k: v for k, v in kw.items() if k in ("tol", "max_iter", "progress", "dm", "compile")}
        return simulate_variational(chain, q0, nu0, dt, n_steps, torque, **kw)
    if integrator in MINIMAL_INTEGRATORS:
        kw = {k: v for k, v in kw.items() if k in ("rtol", "atol", "dm")}
        return simulate_minimal(chain, q0, nu0, dt, n_steps, torque, integrator, **kw)
    msg = f"unknown integrator {integrator!r}; known: {', '.join(INTEGRATORS)}"
    raise SimulationError(msg)
