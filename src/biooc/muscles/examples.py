"""The muscle examples of Maas (2014) sec. 6.1.1.5 as library functions returning time series.

E1 (eqs. (6.11)-(6.16), Figs. 6.3-6.10): a point mass ``m`` at height ``q`` (m, up) hangs on
the three-component rat muscle through a gearing factor ``G``; the muscle length is
``l_m = l_m0 - G q``, so the muscle force acts on the mass as ``G F_m`` and
``L = m qdot^2/2 - m g q``. The mass starts at rest in static equilibrium on the
pre-activated muscle (``F_m = m g / G`` with A = A0, fv = 1); then the stimulus (6.4) starts.

E2 (eq. (6.18), Figs. 6.11-6.14): an arm (one homogeneous cylinder) on a spherical shoulder
joint at the origin, lifted against gravity by the rat muscle scaled in force, on a straight
line from a fixed origin on the trunk to an insertion on the arm; one contraction over 1 s
(E2a) or a square-wave stimulus (E2b). The geometry is ours (see :class:`ArmLift`).

Integrators: ``variational`` (discrete Euler-Lagrange equations with the midpoint
potential (4.2), the muscle force as discrete force (6.23)-(6.24), the CC length by the
trapezoidal rule (6.10); per step Newton's method on (q_n+1 or u_n+1, dl_CC,n+1) with
the exact CasADi Jacobian) and ``rk4`` (fixed step), ``dop853``, ``radau`` (scipy, adaptive,
sampled at the nodes) on the ODE ``(q, qdot, dl_CC)`` in minimal coordinates.

Energy check (6.13)-(6.16), the same quadrature for every integrator: with the node forces
F_n, the interval force ``Fbar_n = (F_n + F_n+1)/2`` and the muscle work of a step
``W_n+1 = Fbar_n (l_m,n - l_m,n+1)`` (= ``G Fbar_n (q_n+1 - q_n)`` in E1),
``Echec_n+1 = E_n+1 - E_n - W_n+1`` and ``Eerr = 100 Echec / W`` (%). Fbar_n is exactly the
force of the variational scheme's discrete forces, so for E1 (constant mass, linear
potential) its Echec vanishes identically; for the ODE integrators the quadrature is a
second order rule on their node values. As a second, quadrature-free measure the ODE runs
carry the work as a state (``W' = -F_m dl_m/dt``), ``echec_state = Delta E - Delta W``.

Angular momentum check (6.18), about the shoulder: ``Lchec_n+1 = L_n+1 - L_n -
dt/2 [T_g(q_n) + T_g(q_n+1) + Fbar_n (t_m(q_n) + t_m(q_n+1))]`` with the gravity moment
T_g and the moment t_m of a unit muscle tension, again the moments the variational scheme's
discrete forces impose (discrete Noether theorem), evaluated on every integrator's nodes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from biooc.errors import SimulationError
from biooc.muscles.example_arm import ArmLift, simulate_arm_lift
from biooc.muscles.example_common import (
    GRAVITY,
    INTEGRATORS,
    NEWTON_ACCEPT,
    NEWTON_TOL,
    MuscleRun,
)
from biooc.muscles.example_point_mass import E1_CASES, point_mass_start, simulate_point_mass

__all__ = [
    "E1_CASES",
    "GRAVITY",
    "INTEGRATORS",
    "NEWTON_ACCEPT",
    "NEWTON_TOL",
    "ArmLift",
    "MuscleRun",
    "bench_examples",
    "point_mass_start",
    "run_summary",
    "simulate_arm_lift",
    "simulate_point_mass",
]


# -- benchmark -----------------------------------------------------------------------------------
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


def _summary_or_failure(run: Callable[[], MuscleRun], integrator: str) -> dict:
    try:
        return run_summary(run())
    except SimulationError as exc:  # a diverging baseline is a result, not a crash
        return {"integrator": integrator, "failed": str(exc)}


def bench_examples(
    e1_dt: float = 1e-3,
    e2_dt: float = 1e-4,
    e2b_t_end: float = 100.0,
    e2b_integrators: tuple[str, ...] = ("variational", "rk4"),
    e2b_period: float = 1.0,
) -> dict:
    """All examples with every integrator: E1 (three cases), E2a (1 s), E2b (square-wave
    stimulus of ``e2b_period`` s over ``e2b_t_end`` s, by default only variational and RK4:
    1e6 steps each, several minutes). For ``make bench``.

    Returns
    -------
    ``{"E1a": {integrator: summary}, ..., "E2a": {...}, "E2b": {...}}`` of :func:`run_summary`;
    an integrator that fails (RK4 is unstable on the stiff CC dynamics of E1b_mass at
    dt = 1e-3) gets ``{"failed": message}``.
    """
    out: dict = {}
    for name, case in E1_CASES.items():
        out[name] = {
            k: _summary_or_failure(
                lambda k=k, c=case: simulate_point_mass(
                    c["mass"], c["gearing"], e1_dt, c["t_end"], k
                ),
                k,
            )
            for k in INTEGRATORS
        }
    out["E2a"] = {
        k: _summary_or_failure(lambda k=k: simulate_arm_lift(e2_dt, 1.0, k), k) for k in INTEGRATORS
    }
    out["E2b"] = {
        k: _summary_or_failure(
            lambda k=k: simulate_arm_lift(
                e2_dt, e2b_t_end, k, stimulus="square", period=e2b_period
            ),
            k,
        )
        for k in e2b_integrators
    }
    return out
