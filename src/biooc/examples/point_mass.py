"""Example E1 of Maas (2014) sec. 6.1.1.5, eqs. (6.11)-(6.16), Figs. 6.3-6.10: a point mass
lifted by the three-component rat muscle through a gearing factor (see
:mod:`biooc.examples`).
"""

from __future__ import annotations

import time as _time

import casadi as ca
import numpy as np

from biooc.examples import three_component as tc
from biooc.examples.integrators import (
    GRAVITY,
    NEWTON_TOL,
    MuscleRun,
    _check_step,
    _energy_check,
    _integrate_ode,
)
from biooc.mechanics.newton import PackedStep, rootfinder_step

E1_CASES = {
    "E1a": {"mass": 0.05, "gearing": 1.0, "t_end": 0.25},
    "E1b_mass": {"mass": 0.2, "gearing": 1.0, "t_end": 0.4},
    "E1b_gearing": {"mass": 0.05, "gearing": 0.5, "t_end": 0.25},
}
"""The cases of Figs. 6.7-6.10: mass (kg), gearing G (-), simulated time (s)."""


def point_mass_start(mass: float, gearing: float, p: tc.ThreeComponentParameters):
    """(l_m0, dl_CC0) (m): the mass hanging at rest on the pre-activated muscle."""
    return tc.hanging_equilibrium(mass * GRAVITY / gearing, p.A0, p)


def _point_mass_step(p: tc.ThreeComponentParameters) -> ca.Function:
    z = ca.SX.sym("z", 2)  # q_next (m), dl_cc_next (m)
    names = ["q_now", "p_now", "F_now", "x_now", "v_now", "act_next", "dt", "m", "G", "l_m0"]
    params = [ca.SX.sym(n) for n in names]
    q_now, p_now, F_now, x_now, v_now, act_next, dt, m, G, l0 = params
    q_next, x = z[0], z[1]
    node = tc.evaluate_node(l0 - G * q_next, x, act_next, p)
    F_bar = 0.5 * (F_now + node.force)
    # p_n + D1 Ld(q_n, q_n+1) + f-_n = 0 with Ld of (4.2) and f-_n = dt/2 G Fbar_n
    r_mech = p_now - m * (q_next - q_now) / dt - dt * m * GRAVITY / 2 + dt / 2 * G * F_bar
    r_cc = x - x_now - dt / 2 * (v_now + node.v_cc)  # (6.10)
    p_next = m * (q_next - q_now) / dt - dt * m * GRAVITY / 2 + dt / 2 * G * F_bar  # p+_n+1
    return rootfinder_step(
        "point_mass_step",
        z,
        params,
        names,
        ca.vertcat(r_mech, r_cc),
        {"F_next": node.force, "v_next": node.v_cc, "p_next": p_next},
        tol=NEWTON_TOL,
    )


def _point_mass_ode(p: tc.ThreeComponentParameters) -> tuple[ca.Function, ca.Function]:
    y = ca.SX.sym("y", 4)  # q, qdot, dl_cc, W
    act, m, G, l0 = ca.SX.sym("act"), ca.SX.sym("m"), ca.SX.sym("G"), ca.SX.sym("l_m0")
    q, qd, x = y[0], y[1], y[2]
    node = tc.evaluate_node(l0 - G * q, x, act, p)
    ydot = ca.vertcat(qd, G * node.force / m - GRAVITY, node.v_cc, G * node.force * qd)
    f = ca.Function(
        "point_mass_ode", [y, act, m, G, l0], [ydot], ["y", "act", "m", "G", "l_m0"], ["y_dot"]
    )
    jac = ca.Function(
        "point_mass_ode_jacobian",
        [y, act, m, G, l0],
        [ca.jacobian(ydot, y)],
        ["y", "act", "m", "G", "l_m0"],
        ["jac"],
    )
    return f, jac


def simulate_point_mass(
    mass: float = 0.05,
    gearing: float = 1.0,
    dt: float = 1e-3,
    t_end: float = 0.25,
    integrator: str = "variational",
    params: tc.ThreeComponentParameters = tc.RAT_GASTROCNEMIUS,
    rtol: float = 1e-8,
    atol: float = 1e-12,
) -> MuscleRun:
    """Example E1: the muscle lifts a point mass through the gearing G, Maas (2014) (6.11)-(6.16).

    Parameters
    ----------
    mass : kg. gearing : G (-). dt : step (and output step), s. t_end : s.
    integrator : one of :data:`INTEGRATORS`. params : muscle parameters (SI).
    rtol, atol : tolerances of dop853 and radau.

    Returns
    -------
    MuscleRun with ``coordinates`` (N+1, 1): q (m).
    """
    p = params
    start = _time.perf_counter()
    n_steps = round(t_end / dt)
    times = dt * np.arange(n_steps + 1)
    act = tc.activation(times, p)
    l0, x0 = point_mass_start(mass, gearing, p)
    work_state = None
    if integrator == "variational":
        step = PackedStep(_point_mass_step(p))
        q, x, F, v, mom = (np.zeros(n_steps + 1) for _ in range(5))
        x[0] = x0
        node0 = tc.evaluate_node(l0, x0, act[0], p)
        F[0], v[0] = float(node0.force), float(node0.v_cc)
        for n in range(n_steps):
            scale = [max(abs(mom[n]), dt * mass * GRAVITY), 1e-3]
            z0 = [q[n] + (q[n] - q[n - 1] if n else 0.0), x[n] + dt * v[n]]
            out = step(z0, q[n], mom[n], F[n], x[n], v[n], act[n + 1], dt, mass, gearing, l0, scale)
            _check_step(out[1], n + 1, times[n + 1])
            q[n + 1], x[n + 1] = out[0]
            F[n + 1], v[n + 1], mom[n + 1] = (o[0] for o in out[2:])
        qd = mom / mass
    else:
        f_all, jac_all = _point_mass_ode(p)
        y_s, a_s = ca.SX.sym("y", 4), ca.SX.sym("act")
        f_act = ca.Function("point_mass_ode_case", [y_s, a_s], [f_all(y_s, a_s, mass, gearing, l0)])
        jac_act = ca.Function(
            "point_mass_ode_case_jacobian", [y_s, a_s], [jac_all(y_s, a_s, mass, gearing, l0)]
        )
        y0 = np.array([0.0, 0.0, x0, 0.0])
        ys = _integrate_ode(
            integrator, f_act, jac_act, y0, times, lambda t: tc.activation(t, p), rtol, atol
        )
        q, qd, x, work_state = ys.T
        F = np.asarray(tc.sec_force(l0 - gearing * q - p.l_ref - x, p), float)
    l_m = l0 - gearing * q
    energy = 0.5 * mass * qd**2 + mass * GRAVITY * q
    work, echec, eerr, state = _energy_check(energy, F, l_m, work_state)
    return MuscleRun(
        integrator=integrator,
        dt=dt,
        time=times,
        coordinates=q.reshape(-1, 1),
        muscle_length=l_m,
        cc_length=x,
        force=F,
        activation=act,
        energy=energy,
        work=work,
        echec=echec,
        eerr=eerr,
        echec_state=state,
        wall_time_s=_time.perf_counter() - start,
    )
