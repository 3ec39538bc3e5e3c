"""Solve a scenario's optimal control problem: build, guess, solve, recover the trajectory."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from biooc.mechanics.discrete import DiscreteMechanics, node_multipliers
from biooc.mechanics.simulate import Diagnostics, Trajectory, diagnose
from biooc.muscles.actuation import muscle_states
from biooc.solve.ipopt import SolverOptions, SolverResult, solve_nlp
from biooc.transcription.dmocc import Transcription, transcribe
from biooc.transcription.guess import (
    GuessError,
    interpolation_guess,
    inverse_kinematics,
    pack_guess,
    simulation_guess,
)
from biooc.transcription.problem import OptimalControlProblem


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


def initial_guess(setup, tr: Transcription, kind: str, init_file: Path | None = None):
    """Decision vector to start from and a description of where it came from."""
    problem = setup.problem
    dt = problem.dt if problem.dt is not None else float(np.mean(problem.dt_bounds))
    if init_file is not None:
        return guess_from_result(problem, tr, init_file), f"result {init_file}"
    if kind == "simulation":
        return simulation_guess(problem, tr.layout, dt), "forward simulation"
    theta_end = setup.theta_start
    if problem.final_points:
        theta_end = inverse_kinematics(problem, setup.theta_start)
    return interpolation_guess(problem, tr.layout, setup.theta_start, theta_end, dt), (
        "interpolation to the inverse-kinematics end posture"
    )


def warm_start_from_result(tr: Transcription, path: Path):
    """(x, (lam_x, lam_g)) stored by a previous solve of the same NLP, or None when the file
    has none or its sizes differ (then :func:`guess_from_result` resamples it)."""
    from biooc.results.hdf5 import read_result

    with read_result(path) as f:
        if "solver/x" not in f or "solver/lam_g" not in f:
            return None
        x, lam_x, lam_g = (np.asarray(f[f"solver/{k}"]) for k in ("x", "lam_x", "lam_g"))
    if x.size != tr.layout.size or lam_g.size != tr.g.shape[0]:
        return None
    return x, (lam_x, lam_g)


def guess_from_result(problem: OptimalControlProblem, tr: Transcription, path: Path):
    """A previous result as the initial guess (resampled in time when N differs)."""
    from biooc.results.hdf5 import read_result

    with read_result(path) as f:
        q = np.asarray(f["q"])
        time = np.asarray(f["time"])
        controls = np.asarray(f["controls/tau"]) if "controls/tau" in f else None
    if q.shape[1] != problem.chain.n_q:
        msg = (
            f"{path}: its model has {q.shape[1] // 12} bodies, the problem {problem.chain.n_bodies}"
        )
        raise GuessError(msg)
    N = problem.n_steps
    dt = (time[-1] - time[0]) / N
    if problem.dt_bounds is not None:
        dt = float(np.clip(dt, *problem.dt_bounds))
    if q.shape[0] != N + 1:
        chain = problem.chain
        qs = ca.SX.sym("q", chain.n_q)
        theta_of = ca.Function("theta", [qs], [chain.minimal_coordinates(qs)])
        th = ca.SX.sym("th", chain.n_dof)
        conf = ca.Function("conf", [th], [chain.configuration(th)])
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
            controls = np.array(
                [np.interp(mids_new, mids_old, controls[:, i]) for i in range(controls.shape[1])]
            ).T
    q[0] = problem.q_init
    if controls is None or controls.shape[1] != problem.n_controls:
        controls = np.zeros((N, problem.n_controls))
    return pack_guess(problem, tr.layout, q, controls, dt)


def recover(problem: OptimalControlProblem, tr: Transcription, x: np.ndarray):
    """Trajectory of a decision vector. The configurations are re-projected from the optimal
    increments, ``q_n = F(u_n, q_n-1)``, so every constraint holds to round-off."""
    chain = problem.chain
    lay = tr.layout
    N = problem.n_steps
    dt = float(x[lay.slice("dt")][0]) if lay.free_time else float(problem.dt)
    u = lay.stack(x, "u")
    uu, qq = ca.SX.sym("u", chain.n_dof), ca.SX.sym("q", chain.n_q)
    F = ca.Function("F", [uu, qq], [chain.reparametrise(uu, qq)])
    q = np.zeros((N + 1, chain.n_q))
    q[0] = problem.q_init
    for n in range(1, N + 1):
        q[n] = np.asarray(F(u[n - 1], q[n - 1])).ravel()
    controls = lay.stack(x, "c") if problem.n_controls else np.zeros((N, 0))
    tau = (
        controls @ problem.control_matrix().T if problem.n_controls else np.zeros((N, chain.n_dof))
    )
    dm = DiscreteMechanics(chain)
    p0 = np.zeros(chain.n_q) if problem.p_init is None else problem.p_init
    muscles, extra = None, None
    if problem.n_muscles:
        muscles, extra = muscle_states(problem.chain, problem.muscles, q, lay.stack(x, "a"), dt)
    lam, p = node_multipliers(dm, q, tau, dt, p0, extra=extra)
    traj = Trajectory(
        time=dt * np.arange(N + 1),
        q=q,
        p=p,
        lam=lam,
        tau=tau,
        u=u,
        integrator="variational",
        dt=dt,
        wall_time_s=0.0,
    )
    return traj, controls, dm, muscles


def solve_problem(
    setup,
    options: SolverOptions,
    *,
    guess: str = "interpolation",
    init_file: Path | None = None,
    feasibility_first: bool = False,
    report: Callable[[int, float, float], None] | None = None,
) -> OptimalMotion:
    """Transcribe, guess, (optionally find a feasible point first) and solve."""
    problem = setup.problem
    tr = transcribe(problem)
    warm = warm_start_from_result(tr, init_file) if init_file is not None else None
    duals = None
    if warm is not None:
        x0, duals = warm
        origin = f"warm start from {init_file} (primal and dual)"
    else:
        x0, origin = initial_guess(setup, tr, guess, init_file)
    total_wall = 0.0
    if feasibility_first:
        feasible = solve_nlp(tr, x0, options, objective=0 * tr.f, report=report)
        total_wall += feasible.wall_time_s
        x0 = feasible.x
        origin += ", then a feasibility solve"
    result = solve_nlp(tr, x0, options, report=report, duals=None if feasibility_first else duals)
    result.wall_time_s += total_wall
    traj, controls, dm, muscles = recover(problem, tr, result.x)
    traj.wall_time_s = result.wall_time_s
    diag = diagnose(problem.chain, traj, dm)
    errors = [0.0]
    for fp in problem.final_points:
        k = problem.chain.body_index[fp.body]
        qb = traj.q[-1, 12 * k : 12 * k + 12]
        x_end = qb[0:3] + fp.point[0] * qb[3:6] + fp.point[1] * qb[6:9] + fp.point[2] * qb[9:12]
        errors.append(float(np.abs(x_end - fp.target).max()))
    qs = ca.SX.sym("q", problem.chain.n_q)
    P = np.asarray(ca.Function("P", [qs], [problem.chain.null_space(qs)])(traj.q[-1]))
    # every constraint re-evaluated on the stored (re-projected) trajectory
    values = {"q": traj.q, "u": traj.u}
    if problem.n_controls:
        values["c"] = controls
    if problem.n_muscles:
        values["a"] = tr.layout.stack(result.x, "a")
    if tr.layout.has_multipliers:
        values["lam"] = tr.layout.stack(result.x, "lam")
    x_rec = tr.layout.pack(values)
    if tr.layout.free_time:
        x_rec[tr.layout.slice("dt")] = traj.dt
    g_rec = np.asarray(ca.Function("g", [tr.x], [tr.g])(x_rec))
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
