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
    """The node functions of a chain with ``muscles``, in the decision variables of the nodes
    they couple (configurations q, controls c, activations act, multipliers lam) and the
    time step dt. Built once per model; each is a named SX Function.

    Attributes
    ----------
    reparam (u, q_prev, q_now) -> q_now - F(u, q_prev), (4.13).
    del_reduced (q_prev, q_now, q_next, c_prev, c_now, act_prev, act_now, dt) -> P^T r, (4.14)
        with the muscle impulses dt/2 W(q_now) (F_prev + F_now), (6.19), (6.23)-(6.24).
    del_full (..., lam, dt) -> r - dt G^T lam, (4.7) (with lifted multipliers).
    momentum_start (q_0, q_1, c_0, act_0, dt, p_0) -> (A.12).
    momentum_end (q_N-1, q_N, c_N-1, act_N-1, dt) -> (A.20).
    kinetic (q_prev, q_now, c_prev, act_prev, dt) -> T of the projected momentum (7.8).
    muscle_force (act, q_now, q_next, dt) -> tensions F (N) of an interval, (6.19).
    angles[joint] (q) -> joint angles. point[body] (q, rho) -> position.
    reactions (q, lam) -> (6 per joint) force and couple, (5.40).
    """

    def __init__(self, problem, with_multipliers: bool = False) -> None:
        self.chain = c = problem.chain
        muscles = problem.muscles
        self.dm = dm = DiscreteMechanics(c)
        self.n_muscles = n_m = len(muscles)
        n_c = problem.n_controls
        S = ca.DM(problem.control_matrix()) if n_c else ca.DM.zeros(c.n_dof, 0)
        opts = {"cse": True}
        qa, qb, qc = (ca.SX.sym(n, c.n_q) for n in ("q_prev", "q_now", "q_next"))
        ca_, cb = ca.SX.sym("c_prev", n_c), ca.SX.sym("c_now", n_c)
        aa, ab = ca.SX.sym("act_prev", n_m), ca.SX.sym("act_now", n_m)
        u, h, p = ca.SX.sym("u", c.n_dof), ca.SX.sym("dt"), ca.SX.sym("p_0", c.n_q)
        lam = ca.SX.sym("lam", c.n_constraints)
        ta, tb = S @ ca_, S @ cb
        self.muscle_set = None
        if n_m:
            from biooc.muscles.actuation import MuscleSet

            self.muscle_set = ms = MuscleSet(c, muscles)
            act = ca.SX.sym("act", n_m)
            q0, q1 = ca.SX.sym("q_now", c.n_q), ca.SX.sym("q_next", c.n_q)
            force = ms.forces_from_lengths(act, ms.lengths(q0), ms.lengths(q1), h)[0]
            self.muscle_force = ca.Function(
                "muscle_force", [act, q0, q1, h], [force], ["act", "q_now", "q_next", "dt"],
                ["F"], opts,
            )  # fmt: skip

            def impulse(q_at, forces):
                return h / 2 * (ms.force_map(q_at) @ forces)

            F_prev = self.muscle_force(aa, qa, qb, h)
            F_now = self.muscle_force(ab, qb, qc, h)
            F_first = self.muscle_force(ab, qa, qb, h)  # interval 0 from (q_0, q_1)
        else:
            self.muscle_force = None

            def impulse(q_at, forces):
                return ca.SX.zeros(c.n_q)

            F_prev = F_now = F_first = ca.SX.zeros(0)
        self.reparam = ca.Function(
            "reparam", [u, qa, qb], [qb - c.reparametrise(u, qa)], ["u", "q_prev", "q_now"],
            ["r"], opts,
        )  # fmt: skip
        residual = dm.del_residual(qa, qb, qc, ta, tb, h) + impulse(qb, F_prev + F_now)
        del_in = [qa, qb, qc, ca_, cb, aa, ab]
        del_names = ["q_prev", "q_now", "q_next", "c_prev", "c_now", "act_prev", "act_now"]
        self.del_reduced = ca.Function(
            "del_reduced", [*del_in, h], [c.null_space(qb).T @ residual], [*del_names, "dt"],
            ["r"], opts,
        )  # fmt: skip
        self.del_full = None
        if with_multipliers:
            full = residual - h * c.constraint_jacobian(qb).T @ lam
            self.del_full = ca.Function(
                "del_full", [*del_in, lam, h], [full], [*del_names, "lam", "dt"], ["r"], opts
            )
        # node 0: (q_0, q_1) = (qa, qb), interval 0 with (c_now, act_now)
        start = c.null_space(qa).T @ (dm.initial_balance(qa, qb, p, tb, h) + impulse(qa, F_first))
        self.momentum_start = ca.Function(
            "momentum_start", [qa, qb, cb, ab, h, p], [start],
            ["q_0", "q_1", "c_0", "act_0", "dt", "p_0"], ["r"], opts,
        )  # fmt: skip
        # node N: (q_N-1, q_N) = (qa, qb), interval N-1 with (c_prev, act_prev)
        p_end = dm.final_momentum(qa, qb, ta, h) + impulse(qb, F_prev)
        ends = [qa, qb, ca_, aa, h]
        end_names = ["q_prev", "q_now", "c_prev", "act_prev", "dt"]
        self.momentum_end = ca.Function(
            "momentum_end", ends, [c.null_space(qb).T @ p_end], end_names, ["r"], opts
        )
        # kinetic energy of the projected momentum (7.8): with p = D2 Ld + f+, the hidden-
        # constraint projection gives T = 1/2 (P^T p)^T (P^T M P)^-1 (P^T p)
        P = c.null_space(qb)
        pp = P.T @ p_end
        PMP = P.T @ ca.DM(c.mass_matrix) @ P
        self.kinetic = ca.Function(
            "kinetic_energy", ends, [0.5 * ca.dot(pp, ca.solve(PMP, pp))], end_names, ["T"], opts
        )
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
        self.extra: dict = {}  # further node functions (criteria), built once per model


def selected_nodes(which: str, n_steps: int) -> list[int]:
    """The nodes of a node selection: ``all`` 1..N, ``final`` N, ``interior`` 1..N-1."""
    N = n_steps
    return {"all": list(range(1, N + 1)), "final": [N], "interior": list(range(1, N))}[which]


def as_dm(v) -> ca.DM:
    return ca.DM(np.asarray(v, float))
