"""Registry of the objective criteria, Maas (2014) eqs. (7.2)-(7.14).

A criterion is a function ``(tr, **options) -> SX`` of a :class:`~biooc.transcription.dmocc.
Transcription` (which exposes the symbolic q_n, u_n, controls, dt, body points, kinetic
energies and joint reactions). New criteria (the muscle criteria) register here with
:func:`criterion` and plug in without touching the transcription or the solver.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class CriterionDef:
    """A registered criterion: its function, whether it needs the lifted multipliers, the
    options it accepts, its unit and a one-line description."""

    name: str
    function: Callable
    needs_multipliers: bool
    options: tuple[str, ...]
    unit: str
    doc: str
    needs_muscles: bool = False


CRITERIA: dict[str, CriterionDef] = {}


def criterion(
    name: str,
    *,
    unit: str,
    options: tuple[str, ...] = (),
    needs_multipliers: bool = False,
    needs_muscles: bool = False,
):
    """Register a criterion function under ``name``."""

    def wrap(fn):
        doc = (fn.__doc__ or "").strip().splitlines()[0]
        CRITERIA[name] = CriterionDef(
            name, fn, needs_multipliers, options, unit, doc, needs_muscles
        )
        return fn

    return wrap


def _squares(v) -> ca.SX:
    return ca.sumsqr(v)


@criterion("effort", unit="N^2 m^2 s")
def effort(tr) -> ca.SX:
    """Minimal control effort 1/2 dt sum |tau_n|^2, eq. (7.2)."""
    return 0.5 * tr.dt * sum(_squares(tr.controls(n)) for n in range(tr.n_steps))


@criterion("torque_change", unit="N^2 m^2 / s")
def torque_change(tr) -> ca.SX:
    """Minimal torque change 1/2 dt sum |(tau_n+1 - tau_n)/dt|^2, eq. (7.6)."""
    return (
        0.5
        * tr.dt
        * sum(
            _squares((tr.controls(n + 1) - tr.controls(n)) / tr.dt) for n in range(tr.n_steps - 1)
        )
    )


@criterion("kinetic_energy", unit="J s")
def kinetic_energy(tr) -> ca.SX:
    """Minimal kinetic energy 1/2 dt sum (Q p+_n)^T M^-1 (Q p+_n), eq. (7.8)."""
    return tr.dt * sum(tr.kinetic_energy(n) for n in range(1, tr.n_steps + 1))


@criterion(
    "jerk", unit="m^2/s^5 (body point) or rad^2/s^3 (coordinates)", options=("body", "point")
)
def jerk(tr, body: str | None = None, point=(0.0, 0.0, 0.0)) -> ca.SX:
    """Minimal jerk of a body point (7.9) or of the generalised coordinates (7.10).

    A motion that starts (ends) at rest is taken to be at rest before (after) it: the finite
    differences run over ghost nodes repeating the first and last positions (zero increments
    for (7.10)). Without them the discrete problem is degenerate: the torques of the first
    and last interval act as impulses that start and stop a jerk-free motion.
    """
    N = tr.n_steps
    head = 2 if tr.starts_at_rest else 0
    tail = 2 if tr.problem.final_rest else 0
    if body is None:
        zero = ca.DM.zeros(tr.chain.n_dof)
        u = [zero] * head + [tr.u(n) for n in range(1, N + 1)] + [zero] * tail
        return (
            0.5
            * tr.dt
            * sum(_squares((u[k + 2] - 2 * u[k + 1] + u[k]) / tr.dt**2) for k in range(len(u) - 2))
        )
    x = [tr.point(body, point, n) for n in range(N + 1)]
    x = [x[0]] * head + x + [x[-1]] * tail
    return (
        0.5
        * tr.dt
        * sum(
            _squares((x[k + 3] - 3 * x[k + 2] + 3 * x[k + 1] - x[k]) / tr.dt**3)
            for k in range(len(x) - 3)
        )
    )


@criterion("joint_reaction", unit="N^2 s", needs_multipliers=True)
def joint_reaction(tr) -> ca.SX:
    """Minimal joint reactions 1/2 dt sum (|F_phi|^2 + |T_theta|^2) over joints, eq. (7.11)."""
    total = 0
    for n in range(1, tr.n_steps):
        for force, couple in tr.reactions(n).values():
            total += _squares(force) + _squares(couple)
    return 0.5 * tr.dt * total


@criterion("time", unit="s")
def manoeuvre_time(tr) -> ca.SX:
    """Minimal manoeuvre time N dt, eq. (7.12)."""
    return tr.n_steps * tr.dt


@criterion("throw_distance", unit="m/s", options=("body", "point", "direction"))
def throw_distance(
    tr, body: str = "hand", point=(0.0, 0.0, 0.0), direction=(0.0, 1.0, 1.0)
) -> ca.SX:
    """Maximal throw: -r . (x_N - x_N-1)/dt of a body point, eq. (7.14)."""
    r = np.asarray(direction, float)
    r = r / np.linalg.norm(r)
    N = tr.n_steps
    v = (tr.point(body, point, N) - tr.point(body, point, N - 1)) / tr.dt
    return -ca.dot(ca.DM(r), v)


def _pcsa(parameters) -> float:
    for name in ("pcsa", "PCSA"):
        if hasattr(parameters, name):
            return float(getattr(parameters, name))
    msg = "muscle parameters carry no PCSA"
    raise AttributeError(msg)


@criterion("activation", unit="s", needs_muscles=True)
def activation(tr) -> ca.SX:
    """Minimal muscle activations 1/2 dt sum |A_n|^2, the muscle part of eq. (7.3)."""
    return 0.5 * tr.dt * sum(_squares(tr.activations(n)) for n in range(tr.n_steps))


@criterion("activation_change", unit="1/s", needs_muscles=True)
def activation_change(tr) -> ca.SX:
    """Minimal activation change 1/2 dt sum |(A_n+1 - A_n)/dt|^2, the muscle part of (7.7)."""
    return (
        0.5
        * tr.dt
        * sum(
            _squares((tr.activations(n + 1) - tr.activations(n)) / tr.dt)
            for n in range(tr.n_steps - 1)
        )
    )


@criterion("muscle_force", unit="N^2 s", needs_muscles=True)
def muscle_force(tr) -> ca.SX:
    """Minimal muscle forces 1/2 dt sum |F_n|^2, the muscle part of eq. (7.4)."""
    return 0.5 * tr.dt * sum(_squares(tr.muscle_forces(n)) for n in range(tr.n_steps))


@criterion("muscle_stress", unit="Pa^2 s", needs_muscles=True)
def muscle_stress(tr) -> ca.SX:
    """Minimal muscle stress 1/2 dt sum |F_n,i / PCSA_i|^2, the muscle part of eq. (7.5)."""
    pcsa = ca.DM([_pcsa(m.parameters) for m in tr.problem.muscles])
    return 0.5 * tr.dt * sum(_squares(tr.muscle_forces(n) / pcsa) for n in range(tr.n_steps))
