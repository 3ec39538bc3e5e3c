"""First-order muscle activation dynamics: neural excitation e -> activation a.

The activation follows the excitation with a time constant that is short while the muscle
activates and long while it deactivates (Zajac 1989; OpenSim Moco's DeGroote-Fregly muscle,
15 ms and 60 ms):

    da/dt = (e - a) / tau(e - a),    tau(d) = tau_deact - (tau_deact - tau_act) s(d / w),
    s(z) = tanh(z) (1 + tanh(z / 2)) / 2,

a smooth switch of width w = :data:`SWITCH_WIDTH` between the two constants (a tanh blend as
in De Groote et al. 2016, so Ipopt sees no kink). Unlike the symmetric blend
``(1 + tanh(b d)) / 2``, s is zero at d = 0 and negative (down to -0.21) for d < 0, so that
while the muscle deactivates tau >= tau_deact: no activation ever falls faster than the
deactivation time constant allows, ``da/dt >= -a / tau_deact`` for every e >= 0. For
|e - a| >= 20 w the switch is saturated to 2e-9 and a step in excitation gives the exact
exponential rise (tau_act) and decay (tau_deact).

Discretisation (the transcription's constraint block and every forward integration here):
the implicit midpoint rule on each interval [t_n, t_n+1] with the excitation e_n held,

    a_n+1 - a_n = dt r(e_n, abar_n),    abar_n = (a_n + a_n+1) / 2,

A-stable and of second order; ``abar_n`` is the activation of interval n that drives its
Hill force (6.19). It inherits the deactivation bound: with r >= -abar / tau_deact,
``a_n+1 >= a_n (1 - x) / (1 + x) >= a_n (1 - dt / tau_deact)``, x = dt / (2 tau_deact).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

SWITCH_WIDTH = 0.01
"""Width w (activation units) of the switch between activation and deactivation."""

TAU_ACT = 0.015
"""Default activation time constant (s), as OpenSim Moco's DeGroote-Fregly muscle."""

TAU_DEACT = 0.060
"""Default deactivation time constant (s)."""


@dataclass(frozen=True)
class ActivationDynamics:
    """Time constants (s) and initial activation (1) of each muscle, arrays (n_muscles,)."""

    tau_act: np.ndarray
    tau_deact: np.ndarray
    initial: np.ndarray

    @property
    def n_muscles(self) -> int:
        return int(np.size(self.tau_act))


def _switch(z, tanh):
    return tanh(z) * (1 + tanh(z / 2)) / 2


def time_constant(e, a, tau_act, tau_deact, tanh=np.tanh):
    """tau(e - a) (s) of the smooth switch; numpy arrays, or CasADi with ``tanh=ca.tanh``."""
    return tau_deact - (tau_deact - tau_act) * _switch((e - a) / SWITCH_WIDTH, tanh)


def activation_rate(e, a, tau_act, tau_deact, tanh=np.tanh):
    """da/dt = (e - a) / tau(e - a) (1/s), elementwise."""
    return (e - a) / time_constant(e, a, tau_act, tau_deact, tanh)


def _rate_slope(e, a, tau_act, tau_deact):
    """d(rate)/d(e - a) (1/s), numpy, for Newton's method."""
    z = (e - a) / SWITCH_WIDTH
    t, t2 = np.tanh(z), np.tanh(z / 2)
    sig = (1 + t2) / 2
    ds = (1 - t**2) * sig + t * sig * (1 - sig)
    tau = tau_deact - (tau_deact - tau_act) * t * sig
    return (tau + (e - a) * (tau_deact - tau_act) * ds / SWITCH_WIDTH) / tau**2


def midpoint_residual(n_muscles: int) -> ca.Function:
    """The constraint of one interval, ``activation_midpoint``:
    (a_now, a_next, act, e, tau_act, tau_deact, dt) -> (2 n_muscles,) rows
    ``[a_next - a_now - dt r(e, abar); act - abar]``, abar = (a_now + a_next) / 2."""
    names = ["a_now", "a_next", "act", "e", "tau_act", "tau_deact"]
    a0, a1, act, e, ta, td = (ca.SX.sym(n, n_muscles) for n in names)
    h = ca.SX.sym("dt")
    mid = (a0 + a1) / 2
    rows = ca.vertcat(a1 - a0 - h * activation_rate(e, mid, ta, td, ca.tanh), act - mid)
    return ca.Function(
        "activation_midpoint", [a0, a1, act, e, ta, td, h], [rows], [*names, "dt"], ["r"],
        {"cse": True},
    )  # fmt: skip


def midpoint_step(a_now, e, dt: float, tau_act, tau_deact, tol: float = 1e-14) -> np.ndarray:
    """a_n+1 of one implicit midpoint step (Newton, elementwise over muscles).

    The residual ``a1 - a0 - dt r(e, (a0 + a1) / 2)`` is strictly increasing in a1 (r is
    increasing in e - a), so the root is unique and Newton from a0 converges.
    """
    a0 = np.asarray(a_now, float)
    a1 = a0.copy()
    for _ in range(50):
        mid = (a0 + a1) / 2
        res = a1 - a0 - dt * activation_rate(e, mid, tau_act, tau_deact)
        if np.abs(res).max(initial=0.0) <= tol:
            break
        a1 = a1 - res / (1 + dt / 2 * _rate_slope(e, mid, tau_act, tau_deact))
    return a1


def integrate_midpoint(
    excitations: np.ndarray, initial, dt: float, tau_act, tau_deact
) -> tuple[np.ndarray, np.ndarray]:
    """Activations of piecewise-constant excitations by the implicit midpoint rule.

    Parameters
    ----------
    excitations : (N, n_muscles) e_n on each interval (1). initial : (n_muscles,) a_0 (1).
    dt : step (s). tau_act, tau_deact : (n_muscles,) or scalars (s).

    Returns
    -------
    nodes : (N+1, n_muscles) a_n. intervals : (N, n_muscles) abar_n = (a_n + a_n+1) / 2.
    """
    e = np.atleast_2d(np.asarray(excitations, float))
    nodes = np.zeros((e.shape[0] + 1, e.shape[1]))
    nodes[0] = initial
    for n in range(e.shape[0]):
        nodes[n + 1] = midpoint_step(nodes[n], e[n], dt, tau_act, tau_deact)
    return nodes, (nodes[:-1] + nodes[1:]) / 2


def midpoint_residuals(
    excitations: np.ndarray, nodes: np.ndarray, intervals: np.ndarray, dt: float, dyn
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (N, n_muscles) of a stored solution: the midpoint rule
    ``a_n+1 - a_n - dt r(e_n, abar_n)`` and the interval activation ``act_n - abar_n``."""
    mid = (nodes[:-1] + nodes[1:]) / 2
    ode = np.diff(nodes, axis=0) - dt * activation_rate(
        excitations, mid, dyn.tau_act, dyn.tau_deact
    )
    return ode, intervals - mid


def deactivation_excess(nodes: np.ndarray, dt: float, tau_deact) -> np.ndarray:
    """(N, n_muscles) ``a_n (1 - dt / tau_deact) - a_n+1``: positive where an activation falls
    faster than the deactivation time constant allows (at most round-off for a sound
    solution, whatever the excitation)."""
    return nodes[:-1] * (1 - dt / np.asarray(tau_deact)) - nodes[1:]
