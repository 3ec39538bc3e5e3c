"""Registry of the objective criteria, Maas (2014) eqs. (7.2)-(7.14).

A criterion is a function ``(tr, **options) -> MX`` of the transcription's builder, which
exposes the decision variables as matrices with one column per node (``Q``, ``U``, ``C``,
``A``), the muscle tensions ``F`` of every interval, ``dt``, the body points of every node
(``points``), the kinetic energies and the joint reactions; each criterion is a few matrix
operations on them, so its graph does not grow with N. New criteria (the muscle criteria) register here with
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


def _squares(v) -> ca.MX:
    return ca.sumsqr(v)


def _rates(X, dt):
    """First differences of the columns of X divided by dt."""
    return (X[:, 1:] - X[:, :-1]) / dt


@criterion("effort", unit="N^2 m^2 s")
def effort(tr) -> ca.MX:
    """Minimal control effort 1/2 dt sum |tau_n|^2, eq. (7.2)."""
    return 0.5 * tr.dt * _squares(tr.C)


@criterion("torque_change", unit="N^2 m^2 / s")
def torque_change(tr) -> ca.MX:
    """Minimal torque change 1/2 dt sum |(tau_n+1 - tau_n)/dt|^2, eq. (7.6)."""
    return 0.5 * tr.dt * _squares(_rates(tr.C, tr.dt))


@criterion("kinetic_energy", unit="J s")
def kinetic_energy(tr) -> ca.MX:
    """Minimal kinetic energy 1/2 dt sum (Q p+_n)^T M^-1 (Q p+_n), eq. (7.8)."""
    return tr.dt * ca.sum2(tr.kinetic_energies())


@criterion(
    "jerk", unit="m^2/s^5 (body point) or rad^2/s^3 (coordinates)", options=("body", "point")
)
def jerk(tr, body: str | None = None, point=(0.0, 0.0, 0.0)) -> ca.MX:
    """Minimal jerk of a body point (7.9) or of the generalised coordinates (7.10).

    A motion that starts (ends) at rest is taken to be at rest before (after) it: the finite
    differences run over ghost nodes repeating the first and last positions (zero increments
    for (7.10)). Without them the discrete problem is degenerate: the torques of the first
    and last interval act as impulses that start and stop a jerk-free motion.
    """
    head = 2 if tr.starts_at_rest else 0
    tail = 2 if tr.problem.final_rest else 0
    dt = tr.dt
    if body is None:
        n_dof = tr.chain.n_dof
        u = ca.horzcat(ca.MX.zeros(n_dof, head), tr.U, ca.MX.zeros(n_dof, tail))
        return 0.5 * dt * _squares((u[:, 2:] - 2 * u[:, 1:-1] + u[:, :-2]) / dt**2)
    x = tr.points(body, point)
    x = ca.horzcat(*([x[:, 0]] * head), x, *([x[:, -1]] * tail))
    third = x[:, 3:] - 3 * x[:, 2:-1] + 3 * x[:, 1:-2] - x[:, :-3]
    return 0.5 * dt * _squares(third / dt**3)


@criterion("joint_reaction", unit="N^2 s", needs_multipliers=True)
def joint_reaction(tr) -> ca.MX:
    """Minimal joint reactions 1/2 dt sum (|F_phi|^2 + |T_theta|^2) over joints, eq. (7.11)."""
    return 0.5 * tr.dt * _squares(tr.reaction_matrix())


@criterion("time", unit="s")
def manoeuvre_time(tr) -> ca.MX:
    """Minimal manoeuvre time N dt, eq. (7.12)."""
    return tr.n_steps * tr.dt


@criterion("throw_distance", unit="m/s", options=("body", "point", "direction"))
def throw_distance(
    tr, body: str = "hand", point=(0.0, 0.0, 0.0), direction=(0.0, 1.0, 1.0)
) -> ca.MX:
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
def activation(tr) -> ca.MX:
    """Minimal muscle activations 1/2 dt sum |A_n|^2, the muscle part of eq. (7.3)."""
    return 0.5 * tr.dt * _squares(tr.A)


@criterion("activation_change", unit="1/s", needs_muscles=True)
def activation_change(tr) -> ca.MX:
    """Minimal activation change 1/2 dt sum |(A_n+1 - A_n)/dt|^2, the muscle part of (7.7)."""
    return 0.5 * tr.dt * _squares(_rates(tr.A, tr.dt))


@criterion("muscle_force", unit="N^2 s", needs_muscles=True)
def muscle_force(tr) -> ca.MX:
    """Minimal muscle forces 1/2 dt sum |F_n|^2, the muscle part of eq. (7.4)."""
    return 0.5 * tr.dt * _squares(tr.F)


@criterion("muscle_stress", unit="Pa^2 s", needs_muscles=True)
def muscle_stress(tr) -> ca.MX:
    """Minimal muscle stress 1/2 dt sum |F_n,i / PCSA_i|^2, the muscle part of eq. (7.5)."""
    inv = ca.DM([1.0 / _pcsa(m.parameters) for m in tr.problem.muscles])
    return 0.5 * tr.dt * _squares(ca.diag(inv) @ tr.F)
