"""Discrete mechanics of a chain: the variational integrator of Maas (2014) sec. 4.1.

Discrete Lagrangian (4.2), forced discrete Euler-Lagrange equations (4.7), their null space
reduced and reparametrised form (4.12)-(4.14), the first step from an initial momentum (A.12),
the final momentum condition (A.20), discrete Legendre transforms (4.8)-(4.9) and the Lagrange
multipliers (5.40). Controls are piecewise constant: ``tau_n`` acts on [t_n, t_n+1], and the
discrete forces are ``f+_(n-1) + f-_n = dt/2 B(q_n) (tau_(n-1) + tau_n)`` (A.2).

Every builder returns a named ``casadi.Function`` with named inputs and outputs.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from biooc.mechanics.bodies import centre_of_mass
from biooc.mechanics.chain import Chain

EVALUATION_BLOCK = 32
"""Nodes per call in :meth:`DiscreteMechanics.evaluate` (the last block is padded)."""


class DiscreteMechanics:
    """The discrete equations of a :class:`Chain` as CasADi expressions and functions."""

    def __init__(self, chain: Chain) -> None:
        self.chain = chain
        n_q, n_u = chain.n_q, chain.n_dof
        self.sym_q_prev = ca.SX.sym("q_prev", n_q)
        self.sym_q_now = ca.SX.sym("q_now", n_q)
        self.sym_q_next = ca.SX.sym("q_next", n_q)
        self.sym_u = ca.SX.sym("u", n_u)
        self.sym_tau_prev = ca.SX.sym("tau_prev", n_u)
        self.sym_tau_now = ca.SX.sym("tau_now", n_u)
        self.sym_dt = ca.SX.sym("dt")
        self.sym_p = ca.SX.sym("p", n_q)
        self.M = ca.DM(chain.mass_matrix)
        self._functions: dict[str, ca.Function] = {}
        self._blocks: dict[str, ca.Function] = {}

    # -- expressions --------------------------------------------------------------------------
    def lagrangian(self, q_now, q_next, dt):
        """L_d(q_n, q_n+1) = dq^T M dq / (2 dt) - dt V((q_n + q_n+1)/2), eq. (4.2) (J s)."""
        dq = q_next - q_now
        return ca.dot(dq, self.M @ dq) / (2 * dt) - dt * self.chain.potential((q_now + q_next) / 2)

    def d1_lagrangian(self, q_now, q_next, dt):
        """D1 L_d: derivative with respect to the first argument (N s)."""
        a, b = ca.SX.sym("a", self.chain.n_q), ca.SX.sym("b", self.chain.n_q)
        h = ca.SX.sym("h")
        f = ca.Function("D1Ld", [a, b, h], [ca.gradient(self.lagrangian(a, b, h), a)])
        return f(q_now, q_next, dt)

    def d2_lagrangian(self, q_now, q_next, dt):
        """D2 L_d: derivative with respect to the second argument (N s)."""
        a, b = ca.SX.sym("a", self.chain.n_q), ca.SX.sym("b", self.chain.n_q)
        h = ca.SX.sym("h")
        f = ca.Function("D2Ld", [a, b, h], [ca.gradient(self.lagrangian(a, b, h), b)])
        return f(q_now, q_next, dt)

    def discrete_forces(self, q_now, tau_prev, tau_now, dt):
        """f+_(n-1) + f-_n = dt/2 B(q_n) (tau_(n-1) + tau_n), eq. (A.2) (N s)."""
        return dt / 2 * self.chain.joint_forces(q_now, tau_prev + tau_now)

    def del_residual(self, q_prev, q_now, q_next, tau_prev, tau_now, dt):
        """D2 L_d(q_n-1, q_n) + D1 L_d(q_n, q_n+1) + f+ + f-, eq. (4.7) without -dt G^T lam."""
        return (
            self.d2_lagrangian(q_prev, q_now, dt)
            + self.d1_lagrangian(q_now, q_next, dt)
            + self.discrete_forces(q_now, tau_prev, tau_now, dt)
        )

    def reduced_residual(self, u_next, q_prev, q_now, tau_prev, tau_now, dt):
        """P^T(q_n) (D2 L_d + D1 L_d(q_n, F(u_n+1, q_n)) + f+ + f-), eq. (4.14)."""
        q_next = self.chain.reparametrise(u_next, q_now)
        P = self.chain.null_space(q_now)
        return P.T @ self.del_residual(q_prev, q_now, q_next, tau_prev, tau_now, dt)

    def initial_balance(self, q_now, q_next, p_now, tau_now, dt):
        """p_0 + D1 L_d(q_0, q_1) + dt/2 B(q_0) tau_0 (N s): the Legendre transform (4.8) at
        the first node, unprojected; P^T(q_0) of it is (A.12). Further discrete forces f-_0
        (muscles) are added to it."""
        return p_now + self.d1_lagrangian(q_now, q_next, dt) + self.force_at_end(q_now, tau_now, dt)

    def final_momentum(self, q_prev, q_now, tau_prev, dt):
        """p+_N = D2 L_d(q_N-1, q_N) + dt/2 B(q_N) tau_N-1 (N s): the Legendre transform
        (4.9) at the last node, without the constraint part; P^T(q_N) (p+_N - p_N) is (A.20).
        Further discrete forces f+_N-1 (muscles) are added to it."""
        return self.d2_lagrangian(q_prev, q_now, dt) + self.force_at_end(q_now, tau_prev, dt)

    def force_at_end(self, q_at, tau, dt):
        """dt/2 B(q) tau (N s): the discrete force f- (or f+) of one interval at one node."""
        return dt / 2 * self.chain.joint_forces(q_at, tau)

    def initial_residual(self, u_next, q_now, p_now, tau_now, dt):
        """P^T(q_0) (p_0 + D1 L_d(q_0, F(u_1, q_0)) + dt/2 B(q_0) tau_0), eq. (A.12)."""
        q_next = self.chain.reparametrise(u_next, q_now)
        P = self.chain.null_space(q_now)
        return P.T @ self.initial_balance(q_now, q_next, p_now, tau_now, dt)

    def final_residual(self, q_prev, q_now, p_now, tau_prev, dt):
        """P^T(q_N) (D2 L_d(q_N-1, q_N) + dt/2 B(q_N) tau_N-1 - p_N), eq. (A.20)."""
        P = self.chain.null_space(q_now)
        return P.T @ (self.final_momentum(q_prev, q_now, tau_prev, dt) - p_now)

    # -- functions ----------------------------------------------------------------------------
    def function(self, name: str) -> ca.Function:
        """A cached named casadi.Function; see the names in :meth:`_build`."""
        if name not in self._functions:
            self._functions[name] = self._build(name)
        return self._functions[name]

    def evaluate(self, name: str, *args) -> list[np.ndarray]:
        """Evaluate :meth:`function` ``name`` at every node, with no DM conversions.

        The function runs over blocks of :data:`EVALUATION_BLOCK` nodes through a
        ``casadi.FunctionBuffer`` that reads and writes numpy memory directly: a DM
        conversion costs about 75 ns per element, more than most of these functions.

        Parameters
        ----------
        args : per input, an (n, size) array (row k is the input at node k) or a scalar or
            (size,) array shared by all nodes.

        Returns
        -------
        Per output, an (n, size) array for a vector, (n, rows, cols) for a matrix; dense.
        """
        fn = self.function(name)
        if name not in self._blocks:
            ins = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
            # transposed: CasADi stores columns first, numpy rows first
            outs = [ca.densify(o.T) for o in fn.call(ins)]
            dense = ca.Function(f"{fn.name()}_dense", ins, outs, fn.name_in(), fn.name_out())
            self._blocks[name] = dense.map(EVALUATION_BLOCK)
        block = self._blocks[name]
        n = max((np.shape(a)[0] for a in args if np.ndim(a) == 2), default=1)
        n_pad = -(-n // EVALUATION_BLOCK) * EVALUATION_BLOCK
        padded = []
        for i, a in enumerate(args):
            a = np.asarray(a, float)
            size = fn.nnz_in(i)
            rows = np.empty((n_pad, size))
            if a.ndim == 2:
                rows[:n] = a.reshape(n, size)
                if n < n_pad:
                    rows[n:] = rows[n - 1]  # padding: any valid input will do
            else:
                rows[:] = a.reshape(size)
            padded.append(rows)
        outs = [np.empty((n_pad, fn.numel_out(i))) for i in range(fn.n_out())]
        buf, trigger = block.buffer()
        for b in range(0, n_pad, EVALUATION_BLOCK):
            sl = slice(b, b + EVALUATION_BLOCK)
            for i, rows in enumerate(padded):
                buf.set_arg(i, memoryview(rows[sl]))
            for i, out in enumerate(outs):
                buf.set_res(i, memoryview(out[sl]))
            trigger()
        shapes = [fn.size_out(i) for i in range(fn.n_out())]
        return [
            out[:n] if 1 in shape else out[:n].reshape(n, *shape)
            for out, shape in zip(outs, shapes, strict=True)
        ]

    def _build(self, name: str) -> ca.Function:
        c = self.chain
        qp, qn, qx, u = self.sym_q_prev, self.sym_q_now, self.sym_q_next, self.sym_u
        tp, tn, dt, p = self.sym_tau_prev, self.sym_tau_now, self.sym_dt, self.sym_p
        if name == "step":
            R = self.reduced_residual(u, qp, qn, tp, tn, dt)
            return ca.Function(
                "step_residual",
                [u, qp, qn, tp, tn, dt],
                [R, ca.jacobian(R, u), c.reparametrise(u, qn)],
                ["u_next", "q_prev", "q_now", "tau_prev", "tau_now", "dt"],
                ["residual", "jacobian", "q_next"],
            )
        if name == "first_step":
            R = self.initial_residual(u, qn, p, tn, dt)
            return ca.Function(
                "first_step_residual",
                [u, qn, p, tn, dt],
                [R, ca.jacobian(R, u), c.reparametrise(u, qn)],
                ["u_next", "q_now", "p_now", "tau_now", "dt"],
                ["residual", "jacobian", "q_next"],
            )
        if name == "node_terms":
            # everything the node-wise post-processing needs, for Function.map
            return ca.Function(
                "node_terms",
                [qp, qn, qx, tp, tn, dt],
                [
                    self.d2_lagrangian(qp, qn, dt),
                    self.d1_lagrangian(qn, qx, dt),
                    self.force_at_end(qn, tp, dt),
                    self.force_at_end(qn, tn, dt),
                ],
                ["q_prev", "q_now", "q_next", "tau_prev", "tau_now", "dt"],
                ["D2Ld", "D1Ld", "f_plus", "f_minus"],
            )
        if name == "geometry":
            return ca.Function(
                "geometry",
                [qn],
                [c.constraints(qn), c.constraint_jacobian(qn), c.null_space(qn)],
                ["q"],
                ["g", "G", "P"],
            )
        if name == "constraints":  # geometry without the null space, cheaper to build and run
            return ca.Function(
                "constraints",
                [qn],
                [c.constraints(qn), c.constraint_jacobian(qn)],
                ["q"],
                ["g", "G"],
            )
        if name == "velocity":
            nu = ca.SX.sym("nu", c.n_dof)
            return ca.Function("velocity", [qn, nu], [c.velocity(qn, nu)], ["q", "nu"], ["qdot"])
        if name == "reparametrise":
            return ca.Function(
                "reparametrise", [u, qn], [c.reparametrise(u, qn)], ["u", "q"], ["q_next"]
            )
        if name == "observables":
            lam = ca.SX.sym("lam", c.n_constraints)
            G = c.constraint_jacobian(qn)
            gravity_f = c.gravity_force()
            reac = c.reactions(qn, lam)
            outs = [
                c.potential(qn),
                c.angular_momentum(qn, p),
                # moment about x0 of gravity and of the constraint forces -G^T lam (N m)
                c.moment(qn, gravity_f - G.T @ lam),
            ]
            names = ["V", "L", "moment_passive"]
            for j in c.joints:
                if j.name in reac:
                    outs += list(reac[j.name])
                    names += [f"force_{j.name}", f"couple_{j.name}"]
            outs += [centre_of_mass(c.body_q(qn, b.name)) for b in c.bodies]
            names += [f"com_{b.name}" for b in c.bodies]
            ang = c.joint_angles(qn)
            outs += [ang[j.name] for j in c.joints]
            names += [f"angle_{j.name}" for j in c.joints]
            return ca.Function("observables", [qn, p, lam], outs, ["q", "p", "lam"], names)
        if name == "applied_moment":
            # moment about x0 of the redundant forces B(q) tau (external part only survives)
            return ca.Function(
                "applied_moment",
                [qn, tn],
                [c.moment(qn, c.joint_forces(qn, tn))],
                ["q", "tau"],
                ["moment"],
            )
        msg = f"unknown function {name!r}"
        raise KeyError(msg)


def node_multipliers(
    dm: DiscreteMechanics,
    q: np.ndarray,
    tau: np.ndarray,
    dt: float,
    p0: np.ndarray,
    extra: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange multipliers (N) and node momenta (N s) of a discrete trajectory.

    Interior nodes: eq. (5.40), ``lam_n = (G G^T)^-1 G r_n / dt`` with the DEL residual r_n,
    and ``p_n = p-_n`` of the Legendre transform (4.8). Node 0: ``p_0`` is given and
    ``dt/2 G^T lam_0 = p_0 + D1 L_d(q_0, q_1) + f-_0`` ((4.8) solved for lam_0). Node N: lam_N
    makes ``p+_N`` of (4.9) satisfy the hidden constraint ``G M^-1 p = 0``.

    Parameters
    ----------
    q : (N+1, 12K) configurations. tau : (N, n_dof) controls. dt : s. p0 : (12K,) N s.
    extra : optional (f_plus, f_minus), each (N+1, 12K) N s: further discrete forces at the
        nodes, e.g. the muscles' (6.23)-(6.24).

    Returns
    -------
    lam : (N+1, m), p : (N+1, 12K).
    """
    n_nodes = q.shape[0]
    N = n_nodes - 1
    n_u = dm.chain.n_dof
    Minv = np.diag(1.0 / np.diag(dm.chain.mass_matrix))
    _, G = dm.evaluate("constraints", q)  # (n_nodes, m, 12K)
    m = dm.chain.n_constraints
    zero_tau = np.zeros((1, n_u))
    tau_prev = np.vstack([zero_tau, tau])  # tau_(n-1) at node n, zero before the start
    tau_now = np.vstack([tau, zero_tau])  # tau_n at node n, zero after the end
    q_prev = np.vstack([q[:1], q[:-1]])
    q_next = np.vstack([q[1:], q[-1:]])
    d2, d1, fp, fm = dm.evaluate("node_terms", q_prev, q, q_next, tau_prev, tau_now, dt)
    if extra is not None:  # further discrete forces (muscles): f+_(n-1) and f-_n per node
        fp, fm = fp + extra[0], fm + extra[1]
    lam = np.zeros((n_nodes, m))
    p = np.zeros_like(q)
    if N > 1:
        inner = slice(1, N)
        r = d2[inner] + d1[inner] + fp[inner] + fm[inner]
        lam[inner] = _least_squares(G[inner], r, dt)
        Gt_lam = np.einsum("nmi,nm->ni", G[inner], lam[inner])
        p[inner] = -d1[inner] + (dt / 2) * Gt_lam - fm[inner]
    lam[0] = np.linalg.lstsq(G[0].T * (dt / 2), p0 + d1[0] + fm[0], rcond=None)[0]
    p[0] = p0
    a = d2[N] + fp[N]
    GM = G[N] @ Minv
    lam[N] = np.linalg.solve(GM @ G[N].T, GM @ a) * (2 / dt)
    p[N] = a - dt / 2 * G[N].T @ lam[N]
    return lam, p


def _least_squares(G: np.ndarray, r: np.ndarray, dt: float) -> np.ndarray:
    """lam_k minimising |dt G_k^T lam_k - r_k| for a stack of full row rank G_k (n, m, 12K).

    By the normal equations ``(G G^T) lam = G r / dt`` in one batched solve, formed from G
    itself (no transposed copies); one ``numpy.linalg.lstsq`` per node costs ten times more.
    Their cond(G)^2 is harmless here: the director constraints' G has cond(G) of order 10
    (unit directors, joint points of the bodies' size). A singular G_k G_k^T (a q far from
    the constraints) falls back to ``lstsq``'s minimum-norm solutions.
    """
    GGt = G @ G.transpose(0, 2, 1)
    Gr = np.einsum("nmi,ni->nm", G, r)
    try:
        return np.linalg.solve(GGt, Gr[..., None])[..., 0] / dt
    except np.linalg.LinAlgError:
        return np.array(
            [np.linalg.lstsq(dt * g.T, b, rcond=None)[0] for g, b in zip(G, r, strict=True)]
        )


def hidden_projection(chain: Chain, G: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Project a momentum onto the hidden constraint ``G M^-1 p = 0`` (M^-1-orthogonally).

    G : (m, 12K) and p : (12K,), or stacks of them, (n, m, 12K) and (n, 12K).
    """
    Minv = 1.0 / np.diag(chain.mass_matrix)
    GM = G * Minv
    if G.ndim == 2:
        return p - G.T @ np.linalg.solve(GM @ G.T, GM @ p)
    Gt = G.transpose(0, 2, 1)
    return p - (Gt @ np.linalg.solve(GM @ Gt, GM @ p[..., None]))[..., 0]
