"""The per-node and per-interval functions of the DMOCC transcription, built once per model.

Every block of the NLP is a named SX :class:`casadi.Function` of one node or one interval;
:mod:`biooc.transcription.dmocc` applies it to all nodes with ``Function.map``, so the size
of the symbolic graph, its construction time and the derivative functions CasADi builds do
not grow with the number of nodes. Maas (2014) equation numbers in each docstring.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.mechanics.discrete import DiscreteMechanics


class NodeFunctions:
    """The node functions of a chain with ``muscles`` (and lifted multipliers when asked).

    Attributes (each a named ``casadi.Function``)
    ----------
    reparam (u, q_prev) -> q_next, (4.13).
    del_reduced (q_prev, q_now, q_next, tau_prev, tau_now, dt, W, F_sum) -> P^T r, (4.14),
        with the muscle impulse dt/2 W F_sum, (6.23)-(6.24); W is vec of (n_q, n_muscles).
    del_full (..., lam) -> r - dt G^T lam, (4.7).
    momentum_start (q_0, q_1, p_0, tau_0, dt, W_0, F_0) -> (A.12).
    momentum_end (q_N-1, q_N, tau_N-1, dt, W_N, F_N-1) -> (A.20).
    kinetic (q_prev, q_now, tau_prev, dt, W_now, F_prev) -> T of the projected momentum (7.8).
    path (q) -> (lengths, vec W), muscles only. forces (act, l_now, l_next, dt) -> F, (6.19).
    angles[joint] (q) -> joint angles. point[body] (q, rho) -> position.
    reactions (q, lam) -> (6 per joint) force and couple, (5.40).
    """

    def __init__(self, chain, muscles: list, with_multipliers: bool = False) -> None:
        self.chain = c = chain
        self.dm = dm = DiscreteMechanics(chain)
        self.n_muscles = n_m = len(muscles)
        opts = {"cse": True}
        qa, qb, qc = (ca.SX.sym(n, c.n_q) for n in ("q_prev", "q_now", "q_next"))
        ta, tb = ca.SX.sym("tau_prev", c.n_dof), ca.SX.sym("tau_now", c.n_dof)
        u, h, p = ca.SX.sym("u", c.n_dof), ca.SX.sym("dt"), ca.SX.sym("p", c.n_q)
        lam = ca.SX.sym("lam", c.n_constraints)
        Wv = ca.SX.sym("W", c.n_q * n_m)
        Fs = ca.SX.sym("F", n_m)
        W = ca.reshape(Wv, c.n_q, n_m)

        def impulse(Wm, F):
            return h / 2 * (Wm @ F) if n_m else ca.SX.zeros(c.n_q)

        self.reparam = ca.Function(
            "reparam", [u, qa], [c.reparametrise(u, qa)], ["u", "q_prev"], ["q_next"], opts
        )
        residual = dm.del_residual(qa, qb, qc, ta, tb, h) + impulse(W, Fs)
        del_in = [qa, qb, qc, ta, tb, h, Wv, Fs]
        del_names = ["q_prev", "q_now", "q_next", "tau_prev", "tau_now", "dt", "W", "F_sum"]
        self.del_reduced = ca.Function(
            "del_reduced", del_in, [c.null_space(qb).T @ residual], del_names, ["r"], opts
        )
        self.del_full = None
        if with_multipliers:
            full = residual - h * c.constraint_jacobian(qb).T @ lam
            self.del_full = ca.Function(
                "del_full", [*del_in, lam], [full], [*del_names, "lam"], ["r"], opts
            )
        # node 0: qa = q_0, qb = q_1; W and F at node 0 and interval 0
        start = c.null_space(qa).T @ (
            p + dm.d1_lagrangian(qa, qb, h) + h / 2 * c.joint_forces(qa, tb) + impulse(W, Fs)
        )
        self.momentum_start = ca.Function(
            "momentum_start",
            [qa, qb, p, tb, h, Wv, Fs],
            [start],
            ["q_0", "q_1", "p_0", "tau_0", "dt", "W_0", "F_0"],
            ["r"],
            opts,
        )
        # node N: qa = q_N-1, qb = q_N
        p_end = dm.d2_lagrangian(qa, qb, h) + h / 2 * c.joint_forces(qb, ta) + impulse(W, Fs)
        self.momentum_end = ca.Function(
            "momentum_end",
            [qa, qb, ta, h, Wv, Fs],
            [c.null_space(qb).T @ p_end],
            ["q_prev", "q_now", "tau_prev", "dt", "W_now", "F_prev"],
            ["r"],
            opts,
        )
        # kinetic energy of the projected momentum (7.8): with p = D2 Ld + f+, the hidden-
        # constraint projection gives T = 1/2 (P^T p)^T (P^T M P)^-1 (P^T p)
        P = c.null_space(qb)
        pp = P.T @ p_end
        PMP = P.T @ ca.DM(c.mass_matrix) @ P
        self.kinetic = ca.Function(
            "kinetic_energy",
            [qa, qb, ta, h, Wv, Fs],
            [0.5 * ca.dot(pp, ca.solve(PMP, pp))],
            ["q_prev", "q_now", "tau_prev", "dt", "W_now", "F_prev"],
            ["T"],
            opts,
        )
        self.path = self.forces = self.muscle_set = None
        if n_m:
            from biooc.muscles.actuation import MuscleSet

            self.muscle_set = ms = MuscleSet(chain, muscles)
            lengths, Wq = ms.path_state(qa)
            self.path = ca.Function(
                "muscle_path", [qa], [lengths, ca.vec(Wq)], ["q"], ["length", "W"], opts
            )
            self.forces = ms.forces_from_lengths
        angles = c.joint_angles(qa)
        self.angles = {
            j.name: ca.Function(f"angles_{j.name}", [qa], [angles[j.name]], ["q"], ["angles"])
            for j in c.joints
        }
        rho = ca.SX.sym("rho", 3)
        self.point = {
            b.name: ca.Function(
                f"point_{b.name}", [qa, rho], [c.body_point(qa, b.name, rho)], ["q", "rho"], ["x"]
            )
            for b in c.bodies
        }
        reac = c.reactions(qa, lam)
        self.reaction_names = list(reac)
        flat = ca.vertcat(*[ca.vertcat(*reac[k]) for k in reac]) if reac else ca.SX.zeros(0)
        self.reactions = ca.Function("reactions", [qa, lam], [flat], ["q", "lam"], ["reactions"])

    @staticmethod
    def call_map(fn: ca.Function, n: int, *args):
        """``fn`` applied to ``n`` columns of each argument (an argument of the size of one
        instance is shared by all); a single call when ``n == 1``."""
        if n == 1:
            return fn(*args)
        return fn.map(n, "serial")(*args)


def selected_nodes(which: str, n_steps: int) -> list[int]:
    """The nodes of a node selection: ``all`` 1..N, ``final`` N, ``interior`` 1..N-1."""
    N = n_steps
    return {"all": list(range(1, N + 1)), "final": [N], "interior": list(range(1, N))}[which]


def as_dm(v) -> ca.DM:
    return ca.DM(np.asarray(v, float))
