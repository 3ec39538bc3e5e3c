"""Initial guesses for the DMOCC NLP: a small inverse-kinematics NLP for the end posture and
interpolation of the minimal coordinates, a forward simulation, or a previous result."""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc import interrupts
from biooc.errors import GuessError
from biooc.mechanics.discrete import DiscreteMechanics
from biooc.mechanics.simulate import simulate_variational
from biooc.transcription.layout import DecisionBlock, DecisionLayout
from biooc.transcription.problem import OptimalControlProblem

IK_LENGTH_SCALE = 1e-3
"""m: unit of the target residual in the least-squares inverse kinematics."""
IK_TOL = 1e-7
"""m: largest target miss accepted from the least-squares inverse kinematics."""


def inverse_kinematics(
    problem: OptimalControlProblem, theta_start: np.ndarray, *, targets=None, director_bounds=None
) -> np.ndarray:
    """Minimal coordinates closest to ``theta_start`` that put the target points in place,
    inside the joint limits and director bounds (a small Ipopt NLP, exact derivatives)."""
    chain = problem.chain
    targets = problem.final_points if targets is None else targets
    dbounds = (
        [d for d in problem.director_bounds if d.nodes in ("final", "all")]
        if director_bounds is None
        else director_bounds
    )
    th = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(th)
    g, lbg, ubg = [], [], []
    residuals = [chain.body_point(q, t.body, t.point) - ca.DM(t.target) for t in targets]
    # more target equations than coordinates (a 3-D point on a 2-dof arm): Ipopt refuses an
    # overdetermined system, so the targets become a least-squares objective, checked below
    least_squares = 3 * len(targets) > chain.n_dof
    if not least_squares:
        g += residuals
        lbg += [0.0] * 3 * len(targets)
        ubg += [0.0] * 3 * len(targets)
    angles = chain.joint_angles(q)
    for lim in problem.joint_limits:
        g.append(angles[lim.joint])
        lbg += list(np.where(np.isnan(lim.lower), -np.inf, lim.lower))
        ubg += list(np.where(np.isnan(lim.upper), np.inf, lim.upper))
    for db in dbounds:
        g.append(db.value(chain.body_q(q, db.body)))
        lbg.append(db.lower)
        ubg.append(db.upper)
    f = ca.sumsqr(th - theta_start)
    if least_squares:
        f = ca.sumsqr(ca.vertcat(*residuals)) / IK_LENGTH_SCALE**2 + 1e-10 * f
    solver = ca.nlpsol(
        "inverse_kinematics",
        "ipopt",
        {"x": th, "f": f, "g": ca.vertcat(*g)},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}},
    )
    # start slightly off the reference: atan2-based angles are singular nowhere near it, but
    # a zero start with symmetric targets can sit on a saddle
    with interrupts.deferred():  # Ctrl-C raised inside Ipopt would print casadi's warning
        sol = solver(x0=theta_start + 1e-3, lbg=np.array(lbg), ubg=np.array(ubg))
    if not solver.stats()["success"]:
        msg = f"inverse kinematics of the target failed: {solver.stats()['return_status']}"
        raise GuessError(msg)
    theta = np.asarray(sol["x"]).ravel()
    if least_squares and targets:
        miss = float(np.abs(np.asarray(ca.Function("r", [th], residuals)(theta))).max())
        if miss > IK_TOL:
            msg = f"no posture puts the target points in place: the closest misses by {miss:.3g} m"
            raise GuessError(msg)
    return theta


def increments_from_configurations(problem: OptimalControlProblem, q: np.ndarray) -> np.ndarray:
    """u_n with F(u_n, q_n-1) = q_n in the least-squares sense (Gauss-Newton), (N, n_dof)."""
    chain = problem.chain
    u, qa = ca.SX.sym("u", chain.n_dof), ca.SX.sym("q", chain.n_q)
    F = chain.reparametrise(u, qa)
    fn = ca.Function("F", [u, qa], [F, ca.jacobian(F, u)])
    out = np.zeros((q.shape[0] - 1, chain.n_dof))
    for n in range(1, q.shape[0]):
        x = np.zeros(chain.n_dof) if n == 1 else out[n - 2].copy()
        for _ in range(20):
            Fv, J = (np.asarray(a) for a in fn(x, q[n - 1]))
            r = Fv.ravel() - q[n]
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            x += step
            if np.abs(step).max() < 1e-14:
                break
        out[n - 1] = x
    return out


def static_controls(problem: OptimalControlProblem, q: np.ndarray) -> np.ndarray:
    """Controls that hold each configuration against gravity (least squares), (N, n_c)."""
    chain = problem.chain
    if not problem.n_controls:
        return np.zeros((q.shape[0] - 1, 0))
    qs = ca.SX.sym("q", chain.n_q)
    P = chain.null_space(qs)
    gravity = chain.gravity_force()
    fn = ca.Function(
        "statics", [qs], [P.T @ chain.input_matrix(qs) @ problem.control_matrix(), P.T @ gravity]
    )
    bounds = problem.control_bounds()
    out = []
    for n in range(q.shape[0] - 1):
        A, b = (np.asarray(a) for a in fn(q[n]))
        c = np.linalg.lstsq(A, -b.ravel(), rcond=None)[0]
        out.append(np.clip(c, -bounds, bounds))
    return np.array(out)


def interpolation_guess(
    problem: OptimalControlProblem,
    layout: DecisionLayout,
    theta_start: np.ndarray,
    theta_end: np.ndarray,
    dt: float,
) -> np.ndarray:
    """Linear interpolation of the minimal coordinates from start to end posture, mapped to
    configurations, increments and static controls."""
    conf = problem.chain.configuration_function()
    N = problem.n_steps
    s = np.linspace(0.0, 1.0, N + 1)
    # smooth rest-to-rest profile: zero velocity at both ends
    s = s - np.sin(2 * np.pi * s) / (2 * np.pi)
    thetas = theta_start[None, :] + s[:, None] * (theta_end - theta_start)[None, :]
    q = np.array([np.asarray(conf(t)).ravel() for t in thetas])
    q[0] = problem.q_init
    return pack_guess(problem, layout, q, static_controls(problem, q), dt)


def pack_guess(
    problem: OptimalControlProblem,
    layout: DecisionLayout,
    q: np.ndarray,
    controls: np.ndarray,
    dt: float,
    lam: np.ndarray | None = None,
    excitations: np.ndarray | None = None,
    activations: np.ndarray | None = None,
) -> np.ndarray:
    """The decision vector of configurations (N+1, 12K), controls (N, n_c) and dt.

    Muscles start at a constant activation 0.1 or at ``activations`` (N, n_muscles), clipped
    to the bounds; with activation dynamics that is the excitation (or ``excitations``, (N,
    n_muscles)) and the activations follow from it by the midpoint rule, so the guess
    satisfies the activation block."""
    B = DecisionBlock
    values = {B.Q: q, B.U: increments_from_configurations(problem, q)}
    if problem.n_controls:
        values[B.C] = controls
    if problem.n_muscles:
        lo, hi = problem.activation_bounds
        values[B.A] = np.full((problem.n_steps, problem.n_muscles), min(max(0.1, lo), hi))
        if activations is not None:
            values[B.A] = np.clip(activations, lo, hi)
        if problem.has_activation_dynamics:
            e = values[B.A] if excitations is None else excitations
            values.update(activation_guess(problem, e, dt))
    if layout.has_multipliers:
        if lam is None:
            lam = interior_multipliers(problem, q, controls, dt, values.get(B.A))
        values[B.LAM] = lam
    if layout.free_time:
        values[B.DT] = dt
    return layout.pack(values)


def activation_guess(
    problem: OptimalControlProblem, excitations: np.ndarray, dt: float
) -> dict[DecisionBlock, np.ndarray]:
    """Blocks ``e``, ``a_node`` and ``a`` of excitations (N, n_muscles) held on each interval,
    the activations integrated from the initial ones by the midpoint rule of the transcription."""
    from biooc.muscles.activation import integrate_midpoint

    dyn = problem.activation_dynamics
    e = np.clip(excitations, *problem.activation_bounds)
    nodes, mids = integrate_midpoint(e, dyn.initial, dt, dyn.tau_act, dyn.tau_deact)
    return {DecisionBlock.E: e, DecisionBlock.A_NODE: nodes, DecisionBlock.A: mids}


def interior_multipliers(
    problem: OptimalControlProblem,
    q: np.ndarray,
    controls: np.ndarray,
    dt: float,
    activations: np.ndarray | None = None,
) -> np.ndarray:
    """Multipliers (5.40) at the interior nodes of a configuration sequence, (N-1, m), with
    the muscles at the interval ``activations`` (N, n_muscles; default 0.1 in the bounds)."""
    from biooc.mechanics.discrete import node_multipliers

    dm = DiscreteMechanics(problem.chain)
    tau = problem.joint_torques(controls)
    p0 = problem.initial_momentum
    extra = None
    if problem.n_muscles:
        from biooc.muscles.actuation import muscle_states

        lo, hi = problem.activation_bounds
        act = np.full((q.shape[0] - 1, problem.n_muscles), min(max(0.1, lo), hi))
        if activations is not None:
            act = activations
        extra = muscle_states(problem.chain, problem.muscles, q, act, dt)[1]
    lam, _ = node_multipliers(dm, q, tau, dt, p0, extra=extra)
    return lam[1:-1]


def simulation_guess(
    problem: OptimalControlProblem, layout: DecisionLayout, dt: float
) -> np.ndarray:
    """A forward simulation from the initial state with the static controls of the start
    posture held constant (the arm or finger stays near its start)."""
    chain = problem.chain
    q0 = problem.q_init
    c0 = static_controls(problem, np.vstack([q0, q0]))[0] if problem.n_controls else np.zeros(0)
    tau0 = problem.control_matrix() @ c0 if problem.n_controls else np.zeros(chain.n_dof)
    traj = simulate_variational(
        chain, q0, np.zeros(chain.n_dof), dt, problem.n_steps, lambda t: tau0
    )
    controls = np.tile(c0, (problem.n_steps, 1))
    return pack_guess(problem, layout, traj.q, controls, dt)
