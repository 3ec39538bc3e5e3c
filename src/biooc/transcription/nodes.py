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
    kinetic_term (q_prev, q_now, c_prev, act_prev, dt) -> dt T, T the kinetic energy of
        the projected momentum (7.8).
    muscle_force (act, q_now, q_next, dt) -> tensions F (N) of an interval, (6.19).
    angles[joint] (q) -> joint angles. point[body] (q, rho) -> position.
    reactions (q, lam) -> (6 per joint) force and couple, (5.40).
    joint_space : the muscle paths in joint space (:mod:`biooc.muscles.joint_space`), or None
        (no muscles, ``joint_space=False``, or a model where it is not used). With them the
        DEL, boundary momentum and kinetic energy term functions are in :attr:`splits`, and their
        muscle lengths and force maps are those of the joint angles; del_full (whose
        multipliers are the joint reactions) keeps the paths in the bodies' coordinates.
    """

    def __init__(self, problem, with_multipliers: bool = False, joint_space: bool = True) -> None:
        self.chain = c = problem.chain
        muscles = problem.muscles
        self.dm = dm = DiscreteMechanics(c)
        self.n_muscles = n_m = len(muscles)
        n_c = problem.n_controls
        S = ca.DM(problem.control_matrix()) if n_c else ca.DM.zeros(c.n_dof, 0)
        # the block functions are built plain (see _function); muscle_force, evaluated as it
        # is, with its common subexpressions eliminated
        qa, qb, qc = (ca.SX.sym(n, c.n_q) for n in ("q_prev", "q_now", "q_next"))
        ca_, cb = ca.SX.sym("c_prev", n_c), ca.SX.sym("c_now", n_c)
        aa, ab = ca.SX.sym("act_prev", n_m), ca.SX.sym("act_now", n_m)
        u, h, p = ca.SX.sym("u", c.n_dof), ca.SX.sym("dt"), ca.SX.sym("p_0", c.n_q)
        lam = ca.SX.sym("lam", c.n_constraints)
        ta, tb = S @ ca_, S @ cb
        self.muscle_set = None
        self.joint_space = None
        self.splits: dict[int, tuple[ca.Function, ca.Function]] = {}  # by id of the function
        if n_m:
            from biooc.muscles.actuation import MuscleSet
            from biooc.muscles.joint_space import joint_space_paths

            self.muscle_set = MuscleSet(c, muscles)
            if joint_space:
                self.joint_space = joint_space_paths(c, self.muscle_set.lengths)

        def paths():
            return _NodePaths(self.muscle_set, self.joint_space)

        def impulse(at, q_at, forces):
            if not n_m:
                return ca.SX.zeros(c.n_q)
            return h / 2 * (at.force_map(q_at) @ forces)

        def tensions(at, act, q0, q1):
            if not n_m:
                return ca.SX.zeros(0)
            return at.muscle_set.forces_from_lengths(act, at.lengths(q0), at.lengths(q1), h)[0]

        self.muscle_force = None
        if n_m:
            act = ca.SX.sym("act", n_m)
            q0, q1 = ca.SX.sym("q_now", c.n_q), ca.SX.sym("q_next", c.n_q)
            # in joint space (composed, not split): criteria terms see lengths only
            at = paths()
            force = tensions(at, act, q0, q1)
            if at.used:
                force = ca.substitute(force, at.theta(), at.inner())
            self.muscle_force = ca.Function(
                "muscle_force", [act, q0, q1, h], [force], ["act", "q_now", "q_next", "dt"],
                ["F"], {"cse": True},
            )  # fmt: skip
        self.reparam = ca.Function(
            "reparam", [u, qa, qb], [qb - c.reparametrise(u, qa)], ["u", "q_prev", "q_now"],
            ["r"],
        )  # fmt: skip
        del_in = [qa, qb, qc, ca_, cb, aa, ab]
        del_names = ["q_prev", "q_now", "q_next", "c_prev", "c_now", "act_prev", "act_now"]

        def del_residual(at):
            """The forced DEL residual (4.7) with the muscle impulses of ``at``'s paths."""
            forces = tensions(at, aa, qa, qb) + tensions(at, ab, qb, qc)
            return dm.del_residual(qa, qb, qc, ta, tb, h) + impulse(at, qb, forces)

        at = paths()
        residual = del_residual(at)
        self.del_reduced = self._function(
            at, "del_reduced", [*del_in, h], [*del_names, "dt"], c.null_space(qb).T @ residual
        )
        self.del_full = None
        if with_multipliers:
            # the multipliers are the joint reactions (5.40): the muscles' forces on the
            # bodies must be the real ones, off the null space too, so no joint space here
            residual = del_residual(_NodePaths(self.muscle_set, None))
            full = residual - h * c.constraint_jacobian(qb).T @ lam
            self.del_full = ca.Function(
                "del_full", [*del_in, lam, h], [full], [*del_names, "lam", "dt"], ["r"]
            )
        # node 0: (q_0, q_1) = (qa, qb), interval 0 with (c_now, act_now)
        at = paths()
        f_first = impulse(at, qa, tensions(at, ab, qa, qb))
        start = c.null_space(qa).T @ (dm.initial_balance(qa, qb, p, tb, h) + f_first)
        self.momentum_start = self._function(
            at, "momentum_start", [qa, qb, cb, ab, h, p],
            ["q_0", "q_1", "c_0", "act_0", "dt", "p_0"], start,
        )  # fmt: skip
        # node N: (q_N-1, q_N) = (qa, qb), interval N-1 with (c_prev, act_prev)
        ends = [qa, qb, ca_, aa, h]
        end_names = ["q_prev", "q_now", "c_prev", "act_prev", "dt"]
        at = paths()
        p_end = dm.final_momentum(qa, qb, ta, h) + impulse(at, qb, tensions(at, aa, qa, qb))
        P = c.null_space(qb)
        pp = P.T @ p_end
        self.momentum_end = self._function(at, "momentum_end", ends, end_names, pp)
        # kinetic energy of the projected momentum (7.8): with p = D2 Ld + f+, the hidden-
        # constraint projection gives T = 1/2 (P^T p)^T (P^T M P)^-1 (P^T p); the same inputs
        # (and angle symbols) as momentum_end
        PMP = P.T @ ca.DM(c.mass_matrix) @ P
        term = h * 0.5 * ca.dot(pp, ca.solve(PMP, pp))
        self.kinetic_term = self._function(at, "kinetic_energy_term", ends, end_names, term, "dtT")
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

    def _function(self, at, name, ins, in_names, out, out_name="r") -> ca.Function:
        """The node function ``name`` of ``out``; where its muscle paths are in joint space
        (``at.used``), ``out`` is in their angles and the function is the composition of an
        outer function (ins, theta) and an inner one (ins -> theta(q)), kept in
        :attr:`splits` (by ``id`` of the function) for the chain rule of its derivatives.
        Built without the search for common subexpressions: the NLP evaluates these through
        their derivative entries (:func:`biooc.transcription.cache.derivatives`), which
        eliminate them where they are built, and a warm command need not."""
        opts: dict = {}
        if not at.used:
            return ca.Function(name, ins, [out], in_names, [out_name], opts)
        theta = at.theta()
        outer = ca.Function(
            f"{name}_outer", [*ins, theta], [out], [*in_names, "theta"], [out_name], opts
        )
        inner = ca.Function(f"{name}_inner", ins, [at.inner()], in_names, ["theta"], opts)
        fn = ca.Function(
            name, ins, outer.call([*ins, inner.call(ins)[0]]), in_names, [out_name], opts
        )
        self.splits[id(fn)] = (outer, inner)
        return fn


class _NodePaths:
    """The muscle lengths and force maps at the configurations of one node function: of q
    (``joint_space`` None), or of the joint angles of :mod:`biooc.muscles.joint_space`, one
    symbol ``theta`` per configuration used, in order (:meth:`theta`, :meth:`inner`)."""

    def __init__(self, muscle_set, joint_space) -> None:
        self.muscle_set, self.joint_space = muscle_set, joint_space
        self.used: list[tuple[ca.SX, ca.SX]] = []  # (q symbol, its angle symbol)

    def _angles(self, q: ca.SX) -> ca.SX:
        for q_k, theta in self.used:
            if ca.is_equal(q_k, q):
                return theta
        theta = ca.SX.sym(f"theta_{len(self.used)}", self.joint_space.n_angles)
        self.used.append((q, theta))
        return theta

    def lengths(self, q: ca.SX) -> ca.SX:
        if self.joint_space is None:
            return self.muscle_set.lengths(q)
        return self.joint_space.path(self._angles(q))[0]

    def force_map(self, q: ca.SX) -> ca.SX:
        """W = -(dl/dq)^T (12K, n_muscles)."""
        if self.joint_space is None:
            return self.muscle_set.force_map(q)
        js = self.joint_space
        return -(js.angle_jacobian(q).T @ js.path(self._angles(q))[1].T)

    def theta(self) -> ca.SX:
        return ca.vertcat(*[theta for _, theta in self.used])

    def inner(self) -> ca.SX:
        """theta(q) of every configuration used."""
        return ca.vertcat(*[self.joint_space.angles(q) for q, _ in self.used])


def selected_nodes(which: str, n_steps: int) -> list[int]:
    """The nodes of a node selection: ``all`` 1..N, ``final`` N, ``interior`` 1..N-1."""
    N = n_steps
    return {"all": list(range(1, N + 1)), "final": [N], "interior": list(range(1, N))}[which]


def as_dm(v) -> ca.DM:
    return ca.DM(np.asarray(v, float))
