"""A set of muscles on a chain as named CasADi functions, shared by the transcription and the
post-processing: lengths, the tension-to-force map W = -(dl/dq)^T, the Hill force of an
interval (6.19) with its factors, and the force directions at origin and insertion; and the
muscles' force on the continuous dynamics in minimal coordinates."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from biooc.mechanics.chain import Chain
from biooc.muscles import hill
from biooc.muscles.geometry import PATH_CASES, PathGeometry, length_jacobian

if TYPE_CHECKING:
    from biooc.mechanics.minimal import AppliedForce

_FROZEN_INPUTS = ["act", "q_now", "q_next", "dt", "qbar_now", "qbar_next"]
_FROZEN_INPUTS += ["lbar_now", "lbar_next", "Wbar_now", "Wbar_next"]


@dataclass(frozen=True)
class Muscle:
    """A muscle acting on a chain: its path and its Hill parameters."""

    geometry: PathGeometry
    parameters: hill.MuscleParameters

    @property
    def name(self) -> str:
        return self.geometry.name


class MuscleSet:
    """Functions of the muscles ``muscles``."""

    def __init__(self, chain: Chain, muscles: list[Muscle]) -> None:
        self.chain, self.muscles = chain, muscles
        n = len(muscles)
        qa, qb = ca.SX.sym("q_now", chain.n_q), ca.SX.sym("q_next", chain.n_q)
        h, act = ca.SX.sym("dt"), ca.SX.sym("act", n)
        geoms = [m.geometry for m in muscles]
        lengths = ca.vertcat(*[g.length(chain, qa) for g in geoms])
        self.lengths = ca.Function("muscle_lengths", [qa], [lengths], ["q"], ["length"])
        self.force_map = ca.Function(
            "muscle_force_map", [qa], [-length_jacobian(chain, geoms, qa).T], ["q"], ["W"]
        )
        # lengths and force map of one node together (they share the path's subexpressions;
        # the transcription evaluates them once per node)
        self.path_state = ca.Function(
            "muscle_path_state",
            [qa],
            [lengths, -ca.jacobian(lengths, qa).T],
            ["q"],
            ["length", "W"],
        )
        l0, l1 = ca.SX.sym("l_now", n), ca.SX.sym("l_next", n)
        v = (l1 - l0) / h
        forces, fl, fv = [], [], []
        for k, m in enumerate(muscles):
            p = m.parameters
            forces.append(hill.muscle_force(act[k], l0[k], v[k], p))
            fl_k, fv_k = hill.force_factors(l0[k], v[k], p)  # on the fibre
            fl.append(fl_k)
            fv.append(fv_k)
        # the Hill force of an interval from the lengths at its ends
        self.forces_from_lengths = ca.Function(
            "muscle_forces_from_lengths",
            [act, l0, l1, h],
            [ca.vertcat(*forces), v, ca.vertcat(*fl), ca.vertcat(*fv)],
            ["act", "l_now", "l_next", "dt"],
            ["force", "velocity", "fl", "fv"],
        )
        la, lb = self.lengths(qa), self.lengths(qb)
        self.forces = ca.Function(
            "muscle_forces",
            [act, qa, qb, h],
            self.forces_from_lengths(act, la, lb, h),
            ["act", "q_now", "q_next", "dt"],
            ["force", "velocity", "fl", "fv"],
        )
        # the same forces with the lengths linearised about a second configuration qbar:
        # l(q) ~ lbar + Jbar (q - qbar), Jbar = -Wbar^T. Equal to `forces` (value and first
        # derivatives) at q = qbar; its second derivatives omit the path curvature, which
        # is what makes the Hessian of wrapping paths affordable (see
        # biooc.transcription.hessian)
        qa_bar, qb_bar = ca.SX.sym("qbar_now", chain.n_q), ca.SX.sym("qbar_next", chain.n_q)
        la_bar, lb_bar = ca.SX.sym("lbar_now", n), ca.SX.sym("lbar_next", n)
        Wa_bar, Wb_bar = ca.SX.sym("Wbar_now", chain.n_q, n), ca.SX.sym("Wbar_next", chain.n_q, n)
        l0f = la_bar - Wa_bar.T @ (qa - qa_bar)
        l1f = lb_bar - Wb_bar.T @ (qb - qb_bar)
        vf = (l1f - l0f) / h
        forces_frozen = [
            hill.muscle_force(act[k], l0f[k], vf[k], m.parameters) for k, m in enumerate(muscles)
        ]
        self.forces_frozen = ca.Function(
            "muscle_forces_frozen_path",
            [act, qa, qb, h, qa_bar, qb_bar, la_bar, lb_bar, Wa_bar, Wb_bar],
            [ca.vertcat(*forces_frozen)],
            _FROZEN_INPUTS,
            ["force"],
        )
        self.cases = ca.Function(
            "muscle_path_cases",
            [qa],
            [ca.vertcat(*[g.case(chain, qa) for g in geoms])],
            ["q"],
            ["case"],
        )
        dirs = [g.directions(chain, qa) for g in geoms]
        self.directions = ca.Function(
            "muscle_directions",
            [qa],
            [ca.horzcat(*[d[0] for d in dirs]).T, ca.horzcat(*[d[1] for d in dirs]).T],
            ["q"],
            ["origin", "insertion"],
        )

    @property
    def names(self) -> list[str]:
        return [m.geometry.name for m in self.muscles]


def muscle_applied_force(chain: Chain, muscles: list[Muscle]) -> AppliedForce:
    """The Hill forces (6.19) ``W(q) F(act, l(q), v)`` of the muscles on the continuous
    dynamics (:class:`biooc.mechanics.minimal.MinimalDynamics`), at the continuous path
    velocity ``v = -W^T q'`` (``W = -dl/dq^T``, the force map of the discrete scheme); its
    input is the activations ``act``."""
    from biooc.mechanics.minimal import AppliedForce  # scipy.integrate: 0.5 s to import

    path_state = MuscleSet(chain, muscles).path_state

    def force(q, qdot, act):
        lengths, W = path_state(q)
        v = -W.T @ qdot
        F = ca.vertcat(
            *[
                hill.muscle_force(act[k], lengths[k], v[k], m.parameters)
                for k, m in enumerate(muscles)
            ]
        )
        return W @ F

    return AppliedForce(force, len(muscles), "act")


def muscle_states(
    chain: Chain,
    muscles: list[Muscle],
    q: np.ndarray,
    act: np.ndarray,
    dt: float,
    muscle_set: MuscleSet | None = None,
):
    """Muscle quantities of a trajectory and their discrete forces (6.23)-(6.24);
    ``muscle_set`` is the :class:`MuscleSet` of ``chain`` and ``muscles`` where one is built.

    Returns
    -------
    states : name -> dict of arrays (activation, force, velocity, fl, fv per interval;
        length, direction_origin, direction_insertion, path_kind per node).
    extra : (f_plus, f_minus), each (N+1, 12K) N s, for :func:`node_multipliers`.
    """
    ms = muscle_set if muscle_set is not None else MuscleSet(chain, muscles)
    N = q.shape[0] - 1
    F = np.zeros((N, len(muscles)))
    v, fl, fv = np.zeros_like(F), np.zeros_like(F), np.zeros_like(F)
    for n in range(N):
        out = ms.forces(act[n], q[n], q[n + 1], dt)
        F[n], v[n], fl[n], fv[n] = (np.asarray(o).ravel() for o in out)
    lengths = np.array([np.asarray(ms.lengths(qn)).ravel() for qn in q])
    W = [np.asarray(ms.force_map(qn)) for qn in q]
    f_plus = np.zeros_like(q)
    f_minus = np.zeros_like(q)
    for n in range(N + 1):
        if n >= 1:
            f_plus[n] = dt / 2 * W[n] @ F[n - 1]
        if n < N:
            f_minus[n] = dt / 2 * W[n] @ F[n]
    dirs = [[np.asarray(d) for d in ms.directions(qn)] for qn in q]
    cases = [np.asarray(ms.cases(qn)).ravel() for qn in q]
    states = {}
    for k, m in enumerate(muscles):
        states[m.name] = {
            "activation": act[:, k],
            "force": F[:, k],
            "velocity": v[:, k],
            "fl": fl[:, k],
            "fv": fv[:, k],
            "length": lengths[:, k],
            "direction_origin": np.array([d[0][k] for d in dirs]),
            "direction_insertion": np.array([d[1][k] for d in dirs]),
            "path_kind": np.array([PATH_CASES[round(c[k])] for c in cases], dtype="S"),
        }
    return states, (f_plus, f_minus)
