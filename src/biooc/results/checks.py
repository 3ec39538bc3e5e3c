"""``biooc check``: recompute a result file's residuals from its own data and compare.

From the stored configurations ``q``, controls (or applied loads) and activations, and the
model rebuilt from the resolved scenario the file stores, :func:`check_result` recomputes

- the constraint residual max |g(q_n)| at every node (Maas (2014) (5.3), (5.16)-(5.31));
- for the variational integrator, the discrete Euler-Lagrange equations (4.7) with the
  multipliers of (5.40) (their least-squares residual is the part of the DEL that no
  constraint force can balance), the initial momentum (A.12), the node momenta, and the
  discrete momentum balance of every step (the residual the discrete Noether theorem makes
  vanish);
- for optimal control, the bounds: torque bounds, joint limits (angles from the directors),
  activation bounds, the free time step's range, the final point targets and final rest;

and compares them with the stored diagnostics. Any difference or violation beyond round-off
is a problem, reported on its own line.

``--replay`` re-simulates the stored controls: :mod:`biooc.results.replay`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from biooc.errors import BioocError, ResultError, SimulationError
from biooc.results.read import read_result, read_unsound_reasons
from biooc.results.replay import replay_result
from biooc.results.stored import Kind, StoredResult
from biooc.transcription.dmocc import FINAL_POINT_TOL

# relative round-off tolerances of a sound file (the solver holds the scaled equations of
# motion to 1e-11, the stored trajectory is re-projected so the constraints hold to ~1e-15)
TOL_CONSTRAINT = 1e-9  # max |g| (m or 1)
TOL_DYNAMICS = 1e-8  # DEL, initial and final momentum residuals relative to the momentum scale
TOL_STORED = 1e-9  # stored diagnostics vs recomputed, relative to their scale
TOL_BOUND = 1e-8  # relative slack on bounds
TOL_TARGET = FINAL_POINT_TOL  # m, final point targets


@dataclass
class CheckReport:
    """The outcome of checking one file.

    Attributes
    ----------
    path : the file. problems : one line each; empty when the file is sound.
    figures : recomputed quantities (max residuals), name -> value.
    replay : figures of the replay (deviations in m and rad, the worst joint's name), or None.
    replay_note : why a file was not replayed, or "".
    """

    path: Path
    problems: list[str] = field(default_factory=list)
    figures: dict[str, float] = field(default_factory=dict)
    replay: dict[str, float | str] | None = None
    replay_note: str = ""

    @property
    def sound(self) -> bool:
        return not self.problems


def rebuild(s: StoredResult):
    """(chain, problem or None) of a director result, from the resolved scenario it stores.

    Raises
    ------
    ResultError
        If the stored scenario does not load.
    """
    from biooc.scenario.build import build_chain, build_problem
    from biooc.scenario.load import load_scenario

    try:
        loaded = load_scenario(f"{s.path}:scenario", text=s.scenario.resolved)
    except BioocError as exc:
        msg = f"{s.path}: the stored scenario does not load: {exc}"
        raise ResultError(msg) from exc
    spec = loaded.spec
    if s.kind is Kind.OPTIMAL_CONTROL:
        setup = build_problem(spec.with_steps(len(s.time) - 1))
        return setup.problem.chain, setup.problem
    return build_chain(spec.model), None


def _excess(values: np.ndarray, scale: float) -> float:
    return float(np.max(np.abs(values), initial=0.0)) / max(scale, 1e-300)


def check_result(path: str | Path, replay: bool = False) -> CheckReport:
    """Check one result file; see the module docstring.

    Raises
    ------
    ResultError
        The file cannot be read (missing, corrupt, not a biooc result) or its stored
        scenario does not rebuild.
    """
    from biooc.mechanics.discrete import DiscreteMechanics, node_multipliers
    from biooc.mechanics.simulate import Trajectory, diagnose

    path = Path(path)
    reasons = read_unsound_reasons(path)
    if reasons:  # NaN, Inf, shapes, sizes: nothing to recompute from (issue 15.3)
        return CheckReport(path, problems=reasons)
    s = read_result(path)
    if not s.is_director:
        msg = f"{path}: a {s.kind} result; biooc check checks it by its kind's checks"
        raise ResultError(msg)
    report = CheckReport(path)
    problems = report.problems
    chain, problem = rebuild(s)
    N = len(s.time) - 1
    if s.q.shape != (N + 1, chain.n_q):
        problems.append(f"q has shape {s.q.shape}, the stored model needs ({N + 1}, {chain.n_q})")
        return report
    masses = np.array([b.mass for b in chain.bodies])
    stored_masses = s.model.mass
    if stored_masses.shape != masses.shape or not np.allclose(stored_masses, masses, rtol=1e-12):
        problems.append("model/mass differs from the masses of the stored scenario's model")
    if np.abs(np.diff(s.time) - s.dt).max(initial=0.0) > 1e-9 * s.dt:
        problems.append(f"time is not a uniform grid of step {s.dt:g} s")

    # tau (N, n_dof) and the muscles' discrete forces
    extra = None
    if problem is not None:
        if s.controls is None or s.controls.shape != (N, problem.n_controls):
            problems.append(f"controls/tau missing or not of shape ({N}, {problem.n_controls})")
            return report
        tau = problem.joint_torques(s.controls)
        if problem.n_muscles:
            from biooc.muscles.actuation import muscle_states

            names = [m.name for m in problem.muscles]
            missing = [n for n in names if n not in s.activations]
            if missing:
                problems.append(f"muscles/{missing[0]}/activation missing")
                return report
            act = np.column_stack([s.activations[n] for n in names])
            _, extra = muscle_states(chain, problem.muscles, s.q, act, s.dt)
    else:
        tau = np.zeros((N, chain.n_dof))
        for name, values in s.torques.items():
            tau[:, chain.dof_slices[name]] = values.reshape(N, -1)

    dm = DiscreteMechanics(chain)
    variational = s.provenance.integrator == "variational"
    if variational:
        p0 = s.p[0] if problem is None else problem.initial_momentum
        lam, p = node_multipliers(dm, s.q, tau, s.dt, p0, extra=extra)
    else:  # the baselines' momenta and multipliers come from their own states
        lam, p = s.multipliers, s.p
    traj = Trajectory(
        time=s.time, q=s.q, p=p, lam=lam, tau=tau, u=np.zeros((N, chain.n_dof)),
        integrator=s.provenance.integrator, dt=s.dt, wall_time_s=0.0, applied=extra,
    )  # fmt: skip
    diag = diagnose(chain, traj, dm)
    stored_diag = s.diagnostics
    L = max(float(np.abs(diag.angular_momentum).max()), 1e-12)
    p_scale = max(float(np.abs(p).max()), float(np.abs(s.p).max()), 1e-12)

    # constraints
    g_max = float(diag.constraint_residual.max())
    report.figures["max_constraint_residual"] = g_max
    if g_max > TOL_CONSTRAINT:
        n = int(np.argmax(diag.constraint_residual))
        problems.append(
            f"constraint residual max |g(q)| = {g_max:.2e} at node {n} (sound: <= "
            f"{TOL_CONSTRAINT:g}); q does not satisfy the joint and director constraints"
        )
    _compare(problems, "diagnostics/constraint_residual", diag.constraint_residual,
             stored_diag.constraint_residual, max(g_max, 1e-12), absolute=1e-12)  # fmt: skip

    # discrete equations of motion and momenta
    if variational:
        del_rel = _del_residual(dm, s.q, tau, s.dt, p0, lam, extra) / p_scale
        report.figures["del_residual_rel"] = del_rel
        if del_rel > TOL_DYNAMICS:
            problems.append(
                f"discrete Euler-Lagrange residual {del_rel:.2e} (relative to the momentum; "
                f"sound: <= {TOL_DYNAMICS:g}): q and the controls do not satisfy the discrete "
                "equations of motion"
            )
        _compare(problems, "p", p, s.p, p_scale)
        _compare(problems, "multipliers", lam, s.multipliers,
                 max(float(np.abs(lam).max()), 1e-12), relax=1e3)  # fmt: skip
    mom_rel = _excess(diag.momentum_residual, L)
    report.figures["momentum_residual_rel"] = mom_rel
    if variational and mom_rel > TOL_DYNAMICS:
        problems.append(
            f"discrete momentum balance residual {mom_rel:.2e} relative to max |L| (sound: "
            f"<= {TOL_DYNAMICS:g}, the discrete Noether theorem)"
        )
    _compare(problems, "diagnostics/momentum_residual", diag.momentum_residual,
             stored_diag.momentum_residual, L)  # fmt: skip
    _compare(problems, "diagnostics/angular_momentum", diag.angular_momentum,
             stored_diag.angular_momentum, L)  # fmt: skip
    E = max(float(np.abs(diag.energy_total).max()), float(np.abs(diag.energy_kinetic).max()))
    _compare(problems, "diagnostics/energy_total", diag.energy_total,
             stored_diag.energy_total, max(E, 1e-12))  # fmt: skip
    stored_g = stored_diag.max_constraint_residual
    if stored_g is not None and abs(stored_g - g_max) > 1e-12 + 1e-6 * g_max:
        problems.append(f"diagnostics attribute max_constraint_residual = {stored_g:.3e}, "
                        f"recomputed {g_max:.3e}")  # fmt: skip

    if problem is not None:
        _check_bounds(report, problem, s, diag, p)
        if problem.has_activation_dynamics:
            from biooc.results.activation import check_activation_dynamics

            check_activation_dynamics(report, problem, s)
    if replay:
        if problem is None:
            report.replay_note = "a forward simulation: nothing to replay"
        else:
            acts, dyn = None, {}
            if problem.n_muscles:
                acts = np.column_stack([s.activations[m.geometry.name] for m in problem.muscles])
            if problem.has_activation_dynamics and s.excitations and s.activation_nodes:
                names = [m.name for m in problem.muscles]
                dyn = {
                    "excitations": np.column_stack([s.excitations[n] for n in names]),
                    "activation_nodes": np.column_stack([s.activation_nodes[n] for n in names]),
                }
            try:
                report.replay = replay_result(problem, s.q, s.controls, s.dt, s.p, acts, **dyn)
            except SimulationError as exc:  # the replay's integrator, not the file, failed
                report.replay_note = f"the replay failed: {exc}"
    return report


def _compare(problems, name, recomputed, stored, scale, absolute=0.0, relax=1.0) -> None:
    """A stored dataset must equal its recomputation to round-off (relative to ``scale``)."""
    if stored is None:
        return
    stored = np.asarray(stored)
    if stored.shape != np.shape(recomputed):
        problems.append(f"{name} has shape {stored.shape}, expected {np.shape(recomputed)}")
        return
    diff = float(np.abs(stored - recomputed).max(initial=0.0))
    if diff > absolute + relax * TOL_STORED * scale:
        problems.append(
            f"stored {name} differs from its recomputation by {diff:.2e} "
            f"({diff / scale:.1e} relative)"
        )


def _del_residual(dm, q, tau, dt, p0, lam, extra) -> float:
    """Max |DEL residual| (N s): interior nodes (4.7) and the initial momentum (A.12)."""
    n_nodes = q.shape[0]
    n_u = dm.chain.n_dof
    zero = np.zeros((1, n_u))
    q_prev, q_next = np.vstack([q[:1], q[:-1]]), np.vstack([q[1:], q[-1:]])
    d2, d1, fp, fm = (
        np.asarray(x).T
        for x in dm.function("node_terms").map(n_nodes)(
            q_prev.T, q.T, q_next.T, np.vstack([zero, tau]).T, np.vstack([tau, zero]).T, dt
        )
    )
    if extra is not None:
        fp, fm = fp + extra[0], fm + extra[1]
    _, G_all, _ = dm.function("geometry").map(n_nodes)(q.T)
    G_all = np.asarray(G_all)
    n_q = dm.chain.n_q
    worst = 0.0
    for n in range(n_nodes - 1):
        G = G_all[:, n * n_q : (n + 1) * n_q]
        if n == 0:
            r = p0 + d1[0] + fm[0] - dt / 2 * G.T @ lam[0]
        else:
            r = d2[n] + d1[n] + fp[n] + fm[n] - dt * G.T @ lam[n]
        worst = max(worst, float(np.abs(r).max()))
    return worst


def _check_bounds(report: CheckReport, problem, s: StoredResult, diag, p) -> None:
    """Torque bounds, joint limits, activation bounds, time step range, final targets, rest."""
    import casadi as ca

    problems = report.problems
    solver = s.solver.attrs if s.solver is not None else {}
    if solver and not bool(solver.get("success", False)):
        problems.append(f"the solver did not succeed (status {solver.get('status')})")
    for name, sl in problem.control_slices().items():
        bound = problem.actuated[name]
        worst = float(np.abs(s.controls[:, sl]).max(initial=0.0))
        if np.isfinite(bound) and worst > bound * (1 + TOL_BOUND) + 1e-12:
            problems.append(f"joint {name!r}: torque {worst:.6g} N m exceeds its bound {bound:g}")
        stored = s.torques.get(name)
        if stored is not None and not np.array_equal(stored, s.controls[:, sl]):
            problems.append(f"joints/{name}/torque differs from controls/tau")
    for lim in problem.joint_limits:
        angles = np.asarray(diag.angles[lim.joint]).reshape(len(s.time), -1)[1:]
        for i in range(angles.shape[1]):
            lo, hi = lim.lower[i], lim.upper[i]
            span = 1e-9 + TOL_BOUND * max(abs(lo) if np.isfinite(lo) else 0, 1.0)
            if np.isfinite(lo) and angles[:, i].min() < lo - span:
                problems.append(
                    f"joint {lim.joint!r} angle {i}: {np.degrees(angles[:, i].min()):.4f} deg "
                    f"below its limit {np.degrees(lo):g} deg"
                )
            if np.isfinite(hi) and angles[:, i].max() > hi + span:
                problems.append(
                    f"joint {lim.joint!r} angle {i}: {np.degrees(angles[:, i].max()):.4f} deg "
                    f"above its limit {np.degrees(hi):g} deg"
                )
    lo, hi = problem.activation_bounds
    for name, act in s.activations.items():
        if act.size and (act.min() < lo - 1e-9 or act.max() > hi + 1e-9):
            problems.append(
                f"muscle {name!r}: activation in [{act.min():.6g}, {act.max():.6g}] outside "
                f"[{lo:g}, {hi:g}]"
            )
    if problem.dt_bounds is not None:
        a, b = problem.dt_bounds
        if not a * (1 - TOL_BOUND) <= s.dt <= b * (1 + TOL_BOUND):
            problems.append(f"time step {s.dt:g} s outside its range [{a:g}, {b:g}] s")
    elif problem.dt is not None and abs(s.dt - problem.dt) > 1e-12 * problem.dt:
        problems.append(f"time step {s.dt:g} s differs from the scenario's {problem.dt:g} s")
    q0_err = float(np.abs(s.q[0] - problem.q_init).max())
    if q0_err > 1e-8:
        problems.append(f"q at node 0 differs from the scenario's start posture by {q0_err:.2e}")
    miss = 0.0
    for fp in problem.final_points:
        x = problem.chain.body_point_numeric(s.q[-1], fp.body, fp.point)
        miss = max(miss, float(np.abs(x - fp.target).max()))
    report.figures["final_point_error_m"] = miss
    if miss > TOL_TARGET:
        problems.append(f"final point misses its target by {miss:.2e} m")
    stored_miss = s.diagnostics.final_point_error
    if stored_miss is not None and abs(float(stored_miss) - miss) > 1e-10 + 1e-6 * miss:
        problems.append(
            f"diagnostics attribute final_point_error = {float(stored_miss):.3e} m, "
            f"recomputed {miss:.3e} m"
        )
    if problem.final_rest:
        qs = ca.SX.sym("q", problem.chain.n_q)
        P = np.asarray(ca.Function("P", [qs], [problem.chain.null_space(qs)])(s.q[-1]))
        final = float(np.abs(P.T @ p[-1]).max())
        report.figures["final_momentum_Ns"] = final
        scale = max(float(np.abs(p).max()), 1e-12)
        if final > TOL_DYNAMICS * scale + 1e-12:
            problems.append(f"final momentum {final:.2e} N s; the motion should end at rest")
    blocks = s.diagnostics.constraint_violation_by_block
    if blocks:
        for name, value in json.loads(blocks).items():
            if value > 1e-6:
                problems.append(f"stored constraint block {name!r} violated by {value:.2e}")
