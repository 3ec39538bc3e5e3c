"""Solve a scenario's optimal control problem: build, guess, solve, recover the trajectory."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from biooc.errors import GuessError
from biooc.mechanics.bodies import BODY_COORDINATES
from biooc.mechanics.discrete import DiscreteMechanics, node_multipliers
from biooc.mechanics.integrators import Integrator
from biooc.mechanics.simulate import Diagnostics, Trajectory, diagnose
from biooc.muscles.actuation import muscle_states
from biooc.solve.ipopt import SolverOptions, SolverResult, solve_nlp
from biooc.transcription.dmocc import (
    FINAL_POINT_TOL,
    Transcription,
    final_points_as_normal_equations,
    transcribe,
)
from biooc.transcription.guess import (
    activation_guess,
    interpolation_guess,
    inverse_kinematics,
    pack_guess,
    simulation_guess,
)
from biooc.transcription.layout import DecisionBlock, DecisionLayout
from biooc.transcription.problem import OptimalControlProblem

B = DecisionBlock


@dataclass
class OptimalMotion:
    """A solved problem: solver outcome, the recovered trajectory and its diagnostics."""

    problem: OptimalControlProblem
    transcription: Transcription
    result: SolverResult
    trajectory: Trajectory
    diagnostics: Diagnostics
    controls: np.ndarray  # (N, n_controls), N m
    final_point_error: float  # m, max over the final point targets
    final_momentum: float  # max |P^T p_N| (N s)
    guess: str
    recovered_violations: dict[str, float]  # every constraint block on the stored trajectory
    muscles: dict | None = None  # per muscle: activation, force, length, ... (see hdf5)


def solver_options(spec) -> SolverOptions:
    """Ipopt options of a scenario's ``solver`` section."""
    s = spec.solver
    return SolverOptions(
        tol=s.tol,
        max_iter=s.max_iter,
        hessian=s.hessian,
        linear_solver=s.linear_solver,
        print_level=s.print_level,
        extra=dict(s.options),
    )


@dataclass(frozen=True)
class PreviousSolve:
    """A previous result to start from (``--init``), read by the caller: its configurations
    ``q`` (N+1, n_q), ``time`` (N+1,) s, ``controls`` (N, n_c) or None, and the NLP point
    ``x`` with Ipopt's multipliers ``lam_x``, ``lam_g`` when the file stores them. ``path``
    names it in messages. ``activations`` maps a muscle's name to its interval activations
    (N,) 1; ``excitations`` likewise to its excitations (N,) 1 where the result has
    activation dynamics."""

    path: Path
    q: np.ndarray
    time: np.ndarray
    controls: np.ndarray | None = None
    x: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    activations: dict[str, np.ndarray] = field(default_factory=dict)
    excitations: dict[str, np.ndarray] = field(default_factory=dict)


FINAL_POINT_MISSED = "Final_Point_Missed"
"""The status of a solve whose final points entered as normal equations and which converged
to a point that misses a target by more than FINAL_POINT_TOL (m)."""


def initial_guess(setup, tr: Transcription, kind: str, init: PreviousSolve | None = None):
    """Decision vector to start from and a description of where it came from."""
    problem = setup.problem
    dt = problem.nominal_dt
    if init is not None:
        return guess_from_result(problem, tr, init), f"result {init.path}"
    if kind == "simulation":
        return simulation_guess(problem, tr.layout, dt), "forward simulation"
    theta_end = setup.theta_start
    if problem.final_points:
        theta_end = inverse_kinematics(problem, setup.theta_start)
    return interpolation_guess(problem, tr.layout, setup.theta_start, theta_end, dt), (
        "interpolation to the inverse-kinematics end posture"
    )


def warm_start_from_result(tr: Transcription, init: PreviousSolve):
    """(x, (lam_x, lam_g)) stored by a previous solve of the same NLP, or None when the file
    has none or its sizes differ (then :func:`guess_from_result` resamples it)."""
    if init.x is None or init.lam_g is None:
        return None
    x, lam_x, lam_g = init.x, init.lam_x, init.lam_g
    if x.size != tr.layout.size or lam_g.size != tr.g.shape[0]:
        return None
    return x, (lam_x, lam_g)


def guess_from_result(problem: OptimalControlProblem, tr: Transcription, init: PreviousSolve):
    """A previous result as the initial guess (resampled in time when N differs).

    The muscles start from the result's interval activations; with activation dynamics
    from its excitations (from its activations when it has none), the activation states
    following from them by the midpoint rule, so that the guess satisfies the activation
    block (and, on the same grid and time constants, equals the stored activations). A
    muscle the result lacks starts at the default guess (:func:`pack_guess`)."""
    path, q, time, controls = init.path, init.q.copy(), init.time, init.controls
    if q.shape[1] != problem.chain.n_q:
        msg = (
            f"{path}: its model has {q.shape[1] // BODY_COORDINATES} bodies, "
            f"the problem {problem.chain.n_bodies}"
        )
        raise GuessError(msg)
    N = problem.n_steps
    dt = (time[-1] - time[0]) / N
    if problem.dt_bounds is not None:
        dt = float(np.clip(dt, *problem.dt_bounds))
    muscle = _previous_muscle_controls(problem, init)
    if q.shape[0] != N + 1:
        chain = problem.chain
        theta_of, conf = chain.minimal_coordinates_function(), chain.configuration_function()
        s_old = np.linspace(0, 1, q.shape[0])
        s_new = np.linspace(0, 1, N + 1)
        theta = np.array([np.asarray(theta_of(x)).ravel() for x in q])
        theta = np.unwrap(theta, axis=0)
        theta_new = np.array(
            [np.interp(s_new, s_old, theta[:, i]) for i in range(theta.shape[1])]
        ).T
        q = np.array([np.asarray(conf(t)).ravel() for t in theta_new])
        if controls is not None:
            mids_old = (s_old[:-1] + s_old[1:]) / 2
            mids_new = (s_new[:-1] + s_new[1:]) / 2
            controls = _resample(controls, mids_old, mids_new)
        if muscle is not None:
            muscle = _resample(muscle, mids_old, mids_new)
    q[0] = problem.q_init
    if controls is None or controls.shape[1] != problem.n_controls:
        controls = np.zeros((N, problem.n_controls))
    if problem.has_activation_dynamics:
        return pack_guess(problem, tr.layout, q, controls, dt, excitations=muscle)
    return pack_guess(problem, tr.layout, q, controls, dt, activations=muscle)


def _resample(values: np.ndarray, s_old: np.ndarray, s_new: np.ndarray) -> np.ndarray:
    """Columns of ``values`` (len(s_old), k) linearly interpolated at ``s_new``."""
    return np.array([np.interp(s_new, s_old, values[:, i]) for i in range(values.shape[1])]).T


def _previous_muscle_controls(
    problem: OptimalControlProblem, init: PreviousSolve
) -> np.ndarray | None:
    """The previous result's muscle controls for this problem's muscles, (N_old, n_muscles):
    excitations for a problem with activation dynamics (the activations of a result without
    them), else the interval activations; None when the result has none of the muscles."""
    if not problem.n_muscles:
        return None
    series = init.activations
    if problem.has_activation_dynamics and init.excitations:
        series = init.excitations
    if not any(m.name in series for m in problem.muscles):
        return None
    n_old = init.q.shape[0] - 1
    lo, hi = problem.activation_bounds
    default = np.full(n_old, min(max(0.1, lo), hi))
    columns = []
    for m in problem.muscles:
        values = np.asarray(series.get(m.name, default), float)
        if values.shape != (n_old,):
            msg = (
                f"{init.path}: muscle {m.name!r} has {values.size} interval values, "
                f"its trajectory {n_old} intervals"
            )
            raise GuessError(msg)
        columns.append(values)
    return np.column_stack(columns)


def recover(problem: OptimalControlProblem, tr: Transcription, x: np.ndarray):
    """Trajectory of a decision vector. The configurations are re-projected from the optimal
    increments, ``q_n = F(u_n, q_n-1)``, so every constraint holds to round-off."""
    chain = problem.chain
    lay = tr.layout
    N = problem.n_steps
    dt = float(x[lay.slice(B.DT)][0]) if lay.free_time else float(problem.dt)
    u = lay.stack(x, B.U)
    uu, qq = ca.SX.sym("u", chain.n_dof), ca.SX.sym("q", chain.n_q)
    F = ca.Function("F", [uu, qq], [chain.reparametrise(uu, qq)])
    q = np.zeros((N + 1, chain.n_q))
    q[0] = problem.q_init
    for n in range(1, N + 1):
        q[n] = np.asarray(F(u[n - 1], q[n - 1])).ravel()
    controls = lay.stack(x, B.C) if problem.n_controls else np.zeros((N, 0))
    tau = problem.joint_torques(controls)
    # the transcription's node functions hold the same model's mechanics and muscles
    nodes = tr.nodes
    dm = nodes.dm if nodes is not None else DiscreteMechanics(chain)
    p0 = problem.initial_momentum
    muscles, extra = None, None
    if problem.n_muscles:
        act = lay.stack(x, B.A)
        if problem.has_activation_dynamics:
            # re-projected like q: the activations integrated from the optimal excitations by
            # the transcription's midpoint rule, so the rule holds to round-off
            blocks = activation_guess(problem, lay.stack(x, B.E), dt)
            act = blocks[B.A]
        muscle_set = nodes.muscle_set if nodes is not None else None
        muscles, extra = muscle_states(problem.chain, problem.muscles, q, act, dt, muscle_set)
        if problem.has_activation_dynamics:
            for k, m in enumerate(problem.muscles):
                muscles[m.name]["excitation"] = blocks[B.E][:, k]
                muscles[m.name]["activation_node"] = blocks[B.A_NODE][:, k]
    lam, p = node_multipliers(dm, q, tau, dt, p0, extra=extra)
    traj = Trajectory(
        time=dt * np.arange(N + 1),
        q=q,
        p=p,
        lam=lam,
        tau=tau,
        u=u,
        integrator=Integrator.VARIATIONAL.value,
        dt=dt,
        wall_time_s=0.0,
        applied=extra,
    )
    return traj, controls, dm, muscles


def trajectory_vector(
    layout: DecisionLayout,
    traj: Trajectory,
    controls: np.ndarray,
    *,
    lam: np.ndarray | None = None,
    muscle_blocks: dict[DecisionBlock, np.ndarray] | None = None,
) -> np.ndarray:
    """The decision vector of a trajectory: its q, u, controls (N, n_c), the muscle blocks
    given (``a``, ``e``, ``a_node``), the interior multipliers ``lam`` (N-1, m) where the
    layout lifts them, and its time step where it is free."""
    values = {B.Q: traj.q, B.U: traj.u}
    if controls.shape[1]:
        values[B.C] = controls
    values.update(muscle_blocks or {})
    if layout.has_multipliers:
        values[B.LAM] = lam
    if layout.free_time:
        values[B.DT] = traj.dt
    return layout.pack(values)


def perturb_guess(
    problem: OptimalControlProblem,
    layout,
    x0: np.ndarray,
    seed: int,
    perturbation: float = 0.1,
    translation_range: float = 0.5,
) -> np.ndarray:
    """A seeded perturbation of an initial guess, for multi-start.

    The joint coordinates theta_n of the guess (from its directors) move by
    ``perturbation * range * (a s_n + b sin(pi s_n))`` with ``s_n = n / N`` and ``a, b``
    uniform in [-1, 1] per coordinate, so the start posture is kept and the path stays
    smooth; ``range`` is the joint's range where both limits are finite, else pi rad
    (``translation_range`` m for a free joint's position). The result is clipped to the joint
    limits. Controls move by ``perturbation`` times their bound, activations by
    ``perturbation`` times their range, a free time step by ``perturbation`` relative, each
    uniform and clipped to its bounds. Increments and multipliers are recomputed from the
    perturbed configurations.

    Parameters
    ----------
    problem, layout
        The problem and its transcription's decision layout.
    x0 : (n_x,)
        The unperturbed guess.
    seed
        Seed of the random generator (``numpy.random.default_rng``): the same seed gives the
        same guess on every machine.
    perturbation
        Size of the perturbation as a fraction of the ranges above.
    translation_range
        Range (m) of a free joint's position coordinates.

    Returns
    -------
    (n_x,) the perturbed guess.
    """
    chain = problem.chain
    rng = np.random.default_rng(seed)
    N = problem.n_steps
    theta_of, conf = chain.minimal_coordinates_function(), chain.configuration_function()
    q = layout.stack(x0, B.Q)
    theta = np.unwrap(np.array([np.asarray(theta_of(x)).ravel() for x in q]), axis=0)
    span = np.full(chain.n_dof, np.pi)
    lower = np.full(chain.n_dof, -np.inf)
    upper = np.full(chain.n_dof, np.inf)
    for j in chain.joints:
        if j.kind == "free":
            span[chain.dof_slices[j.name].start : chain.dof_slices[j.name].start + 3] = (
                translation_range
            )
    for lim in problem.joint_limits:
        sl = chain.dof_slices[lim.joint]
        if sl.stop - sl.start != lim.lower.size:
            continue
        lo = np.where(np.isnan(lim.lower), -np.inf, lim.lower)
        hi = np.where(np.isnan(lim.upper), np.inf, lim.upper)
        lower[sl], upper[sl] = lo, hi
        finite = np.isfinite(lo) & np.isfinite(hi)
        span[sl] = np.where(finite, hi - lo, span[sl])
    a, b = rng.uniform(-1.0, 1.0, (2, chain.n_dof))
    s = np.linspace(0.0, 1.0, N + 1)[:, None]
    theta = theta + perturbation * span * (a * s + b * np.sin(np.pi * s))
    theta[1:] = np.clip(theta[1:], lower, upper)
    q = np.array([np.asarray(conf(t)).ravel() for t in theta])
    q[0] = problem.q_init
    controls = np.zeros((N, 0))
    if problem.n_controls:
        controls = layout.stack(x0, B.C)
        bound = problem.control_bounds()
        bound = np.where(np.isfinite(bound), bound, max(np.abs(controls).max(), 1.0))
        controls = np.clip(
            controls + perturbation * bound * rng.uniform(-1.0, 1.0, controls.shape),
            -bound,
            bound,
        )
    dt = problem.dt
    if layout.free_time:
        lo_dt, hi_dt = problem.dt_bounds
        dt = float(x0[layout.slice(B.DT)][0])
        dt = float(np.clip(dt * (1.0 + perturbation * rng.uniform(-1.0, 1.0)), lo_dt, hi_dt))
    x = pack_guess(problem, layout, q, controls, dt)
    if problem.n_muscles:
        lo_a, hi_a = problem.activation_bounds
        if problem.has_activation_dynamics:  # perturb the excitations; activations follow
            e = layout.stack(x0, B.E)
            e = e + perturbation * (hi_a - lo_a) * rng.uniform(-1.0, 1.0, e.shape)
            return pack_guess(problem, layout, q, controls, dt, excitations=e)
        act = layout.stack(x0, B.A)
        act = act + perturbation * (hi_a - lo_a) * rng.uniform(-1.0, 1.0, act.shape)
        x = layout.pack({B.A: np.clip(act, lo_a, hi_a)}, base=x)
    return x


def solve_problem(
    setup,
    options: SolverOptions,
    *,
    guess: str = "interpolation",
    init: PreviousSolve | None = None,
    feasibility_first: bool = False,
    report: Callable[[int, float, float], None] | None = None,
    perturb_seed: int | None = None,
    perturbation: float = 0.1,
    transcription: Transcription | None = None,
) -> OptimalMotion:
    """Transcribe, guess, (optionally find a feasible point first) and solve.

    ``perturb_seed`` (multi-start) perturbs the initial guess with :func:`perturb_guess`
    at relative size ``perturbation``; None or 0 keeps the unperturbed guess.
    ``transcription`` reuses a transcription of the same problem (and its built solvers).
    """
    problem = setup.problem
    tr = transcription if transcription is not None else transcribe(problem)
    warm = warm_start_from_result(tr, init) if init is not None else None
    duals = None
    if warm is not None:
        x0, duals = warm
        origin = f"warm start from {init.path} (primal and dual)"
    else:
        x0, origin = initial_guess(setup, tr, guess, init)
    if perturb_seed:
        x0 = perturb_guess(problem, tr.layout, x0, int(perturb_seed), perturbation)
        duals = None  # the multipliers of an optimum do not fit a perturbed point
        origin += f", perturbed (seed {perturb_seed}, size {perturbation:g})"
    total_wall, total_build = 0.0, 0.0
    if feasibility_first:
        feasible = solve_nlp(tr, x0, options, feasibility=True, report=report)
        total_wall += feasible.wall_time_s
        total_build += feasible.build_time_s
        x0 = feasible.x
        origin += ", then a feasibility solve"
    result = solve_nlp(tr, x0, options, report=report, duals=None if feasibility_first else duals)
    result.wall_time_s += total_wall
    result.build_time_s += total_build
    traj, controls, dm, muscles = recover(problem, tr, result.x)
    traj.wall_time_s = result.wall_time_s
    diag = diagnose(problem.chain, traj, dm)
    errors = [0.0]
    for fp in problem.final_points:
        x_end = problem.chain.body_point_numeric(traj.q[-1], fp.body, fp.point)
        errors.append(float(np.abs(x_end - fp.target).max()))
    # the normal equations also hold at other stationary points of the distance
    missed = final_points_as_normal_equations(problem) and max(errors) > FINAL_POINT_TOL
    if result.success and missed:
        result.status, result.success = FINAL_POINT_MISSED, False
    qs = ca.SX.sym("q", problem.chain.n_q)
    P = np.asarray(ca.Function("P", [qs], [problem.chain.null_space(qs)])(traj.q[-1]))
    # every constraint re-evaluated on the stored (re-projected) trajectory
    muscle_blocks = {}
    for block, key in ((B.A, "activation"), (B.E, "excitation"), (B.A_NODE, "activation_node")):
        if tr.layout.has(block, 0):
            muscle_blocks[block] = np.column_stack([muscles[m.name][key] for m in problem.muscles])
    lam = tr.layout.stack(result.x, B.LAM) if tr.layout.has_multipliers else None
    x_rec = trajectory_vector(tr.layout, traj, controls, lam=lam, muscle_blocks=muscle_blocks)
    g_rec = np.asarray(tr.function("g", [tr.g])(x_rec, tr.p_value))
    return OptimalMotion(
        problem=problem,
        transcription=tr,
        result=result,
        trajectory=traj,
        diagnostics=diag,
        controls=controls,
        final_point_error=max(errors),
        final_momentum=float(np.abs(P.T @ traj.p[-1]).max()),
        guess=origin,
        recovered_violations=tr.block_violations(g_rec.ravel()),
        muscles=muscles,
    )
