"""Shared pieces of the muscle examples of :mod:`biooc.examples`: constants, the
result :class:`MuscleRun`, the energy check (6.13)-(6.16), Newton's tolerances for the
variational step (solved by :func:`biooc.mechanics.newton.rootfinder_step`), the ODE
integrator dispatch (rk4, dop853, radau) and the scalar figures of a run
(:func:`run_summary`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.errors import SimulationError
from biooc.mechanics.integrators import INTEGRATORS, Integrator
from biooc.mechanics.minimal import integrate_adaptive

GRAVITY = 9.81
"""m/s^2."""

NEWTON_TOL = 1e-14
"""Newton's tolerance on the scaled step residual: the momentum residual relative to the
step's momentum or weight impulse, the CC residual in units of 1 mm."""
NEWTON_ACCEPT = 1e-9
"""A step whose scaled residual stays above this after Newton is an error. Newton aims at
NEWTON_TOL; near rest (momentum ~ the weight impulse dt m g) the round-off of
``M (q_n+1 - q_n) / dt`` alone is ~1e-10 of the scale at dt = 1e-4, so a stall there is
accepted."""


@dataclass
class MuscleRun:
    """Time series of a muscle example.

    Attributes
    ----------
    integrator : name. dt : s. time : (N+1,) s.
    coordinates : (N+1, n) q (m) in E1; the configuration (12 per body) in E2.
    muscle_length : (N+1,) l_m, m. cc_length : (N+1,) dl_CC, m. force : (N+1,) F_m, N.
    activation : (N+1,) A (-).
    energy : (N+1,) total energy, J. work : (N,) muscle work of each step, J (common
    quadrature). echec : (N,) J, eq. (6.14). eerr : (N,) %, eq. (6.16) (NaN where W = 0).
    echec_state : (N,) J, energy error against the work integrated as a state (ODE runs only,
    else NaN). angular_momentum : (N+1, 3) kg m^2/s about the shoulder (E2). lchec : (N, 3)
    N m s, eq. (6.18) (E2). wall_time_s : s.
    """

    integrator: str
    dt: float
    time: np.ndarray
    coordinates: np.ndarray
    muscle_length: np.ndarray
    cc_length: np.ndarray
    force: np.ndarray
    activation: np.ndarray
    energy: np.ndarray
    work: np.ndarray
    echec: np.ndarray
    eerr: np.ndarray
    echec_state: np.ndarray
    wall_time_s: float
    angular_momentum: np.ndarray | None = None
    lchec: np.ndarray | None = None


def _energy_check(energy, force, muscle_length, work_state=None):
    F_bar = 0.5 * (force[:-1] + force[1:])
    work = F_bar * (muscle_length[:-1] - muscle_length[1:])
    echec = np.diff(energy) - work
    eerr = np.full_like(work, np.nan)
    np.divide(100 * echec, work, out=eerr, where=work != 0)
    if work_state is None:
        state = np.full_like(work, np.nan)
    else:
        state = np.diff(energy) - np.diff(work_state)
    return work, echec, eerr, state


def _check_step(residual, n: int, t: float) -> None:
    norm = float(np.max(np.abs(np.asarray(residual))))
    if not norm <= NEWTON_ACCEPT:
        msg = (
            f"Newton did not converge at step {n} (t = {t:.6g} s): scaled residual "
            f"{norm:.3e} > {NEWTON_ACCEPT:.1e}; try a smaller dt"
        )
        raise SimulationError(msg)


def _integrate_ode(method, f, jac, y0, times, act_of_t, rtol, atol):
    """States (N+1, n) at ``times`` of ``y' = f(y, act(t))`` (f, jac: CasADi Functions)."""

    def rhs(t, y):
        return np.asarray(f(y, act_of_t(t))).ravel()

    if method == Integrator.RK4:
        y, a, h = ca.MX.sym("y", len(y0)), ca.MX.sym("act", 3), ca.MX.sym("h")
        k1 = f(y, a[0])
        k2 = f(y + h / 2 * k1, a[1])
        k3 = f(y + h / 2 * k2, a[1])
        k4 = f(y + h * k3, a[2])
        step = ca.Function(
            "rk4_step",
            [y, a, h],
            [y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
            ["y", "act", "h"],
            ["y_next"],
        )
        hs = np.diff(times)
        a_node, a_mid = act_of_t(times), act_of_t(times[:-1] + hs / 2)
        ys = np.zeros((len(times), len(y0)))
        ys[0] = y0
        for k in range(len(times) - 1):
            ys[k + 1] = np.asarray(step(ys[k], [a_node[k], a_mid[k], a_node[k + 1]], hs[k])).ravel()
            if not np.all(np.isfinite(ys[k + 1])):
                msg = f"rk4 diverged at step {k + 1} (t = {times[k + 1]:.6g} s)"
                raise SimulationError(msg)
        return ys
    if method in (Integrator.DOP853, Integrator.RADAU):
        return integrate_adaptive(
            rhs, lambda t, y: np.asarray(jac(y, act_of_t(t))), method, times, y0, rtol, atol
        )
    msg = f"unknown integrator {method!r}; known: {', '.join(INTEGRATORS)}"
    raise SimulationError(msg)


def run_summary(run: MuscleRun) -> dict:
    """Scalar figures of a run: max |Echec| (J), its relative forms, max |Lchec|, time."""
    scale_W = float(np.sum(np.abs(run.work)))
    out = {
        "integrator": run.integrator,
        "dt_s": run.dt,
        "n_steps": len(run.time) - 1,
        "wall_time_s": run.wall_time_s,
        "max_abs_echec_J": float(np.max(np.abs(run.echec))),
        "max_abs_echec_rel_total_work": float(np.max(np.abs(run.echec))) / scale_W,
        "median_abs_eerr_percent": float(np.nanmedian(np.abs(run.eerr))),
        "max_abs_echec_state_J": float(np.nanmax(np.abs(run.echec_state)))
        if np.any(np.isfinite(run.echec_state))
        else None,
        "total_muscle_work_J": float(np.sum(run.work)),
        "max_muscle_shortening_m": float(run.muscle_length[0] - run.muscle_length.min()),
    }
    if run.lchec is not None:
        L_scale = float(np.max(np.linalg.norm(run.angular_momentum, axis=1)))
        lmax = float(np.max(np.linalg.norm(run.lchec, axis=1)))
        out["max_abs_lchec_Nms"] = lmax
        out["max_abs_lchec_rel"] = lmax / L_scale
    return out
