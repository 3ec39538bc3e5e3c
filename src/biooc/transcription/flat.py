"""(Legacy, to be removed) the flat SX DMOCC transcription of an :class:`OptimalControlProblem` into a sparse NLP, Maas (2014)
(7.1) with the discrete equations of motion (4.14) and the boundary conditions of appendix A.

The redundant configurations q_n are lifted as decision variables next to the increments u_n
and linked by the nodal reparametrisation, so every constraint couples neighbouring nodes only
and the Jacobian is banded (never q_n = F(u_n, F(u_n-1, ...))). Decision vector: see
:mod:`biooc.transcription.layout`. Constraints, in this order:

==================  ============  =========  ==================================================
block               nodes         size       equation
==================  ============  =========  ==================================================
``reparam``         1..N          12K        q_n - F(u_n, q_n-1) = 0, (4.13)
``momentum_start``  0             n_dof      P^T(q_0)[p_0 + D1 Ld(q_0,q_1) + f-_0] = 0, (A.12)
``del``             1..N-1        n_dof      P^T(q_n)[D2 Ld + D1 Ld + f+ + f-] = 0, (4.14)
                                  (12K)      or, with lifted multipliers, the full (4.7)
``momentum_end``    N             n_dof      P^T(q_N)[D2 Ld(q_N-1,q_N) + f+_N-1] = 0, (A.20)
``final_point``     N             3 each     x_body(q_N) - x_target = 0, (A.18)
``joint_limit``     1..N          r_J each   lower <= angles(q_n) <= upper (from directors)
``circle``          1..N          2 each     plane and radius of a body point
``half_space``      selected      1 each     normal . x >= offset
``director``        selected      1 each     lower <= d_I . w <= upper
``effort_max``      -             1          1/2 dt sum |tau_n|^2 <= bound
==================  ============  =========  ==================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from biooc.errors import BioocError
from biooc.mechanics.bodies import body_vector
from biooc.mechanics.discrete import DiscreteMechanics
from biooc.transcription.flat_criteria import CRITERIA
from biooc.transcription.layout import DecisionLayout
from biooc.transcription.problem import OptimalControlProblem


class TranscriptionError(BioocError):
    """Raised when a problem cannot be transcribed: unknown criterion or option, a criterion
    that needs more steps than the problem has."""

    exit_code = 2


@dataclass
class ConstraintBlock:
    """A named range of rows of g."""

    name: str
    start: int
    size: int
    node: int | None = None


@dataclass
class Transcription:
    """The NLP of a problem: decision vector x, objective f, constraints g with bounds."""

    problem: OptimalControlProblem
    layout: DecisionLayout
    x: ca.SX
    f: ca.SX
    g: ca.SX
    lbg: np.ndarray
    ubg: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    terms: dict[str, ca.SX]
    blocks: list[ConstraintBlock] = field(default_factory=list)
    g_scale: np.ndarray | None = None
    xbar: ca.MX | None = None  # the linearisation point of frozen-path transcriptions

    @property
    def n_steps(self) -> int:
        return self.problem.n_steps

    def violation(self, g_value: np.ndarray) -> np.ndarray:
        """Per-row violation of the constraint bounds."""
        g_value = np.asarray(g_value).ravel()
        return np.maximum(0, np.maximum(self.lbg - g_value, g_value - self.ubg))

    def block_violations(self, g_value: np.ndarray) -> dict[str, float]:
        """Largest violation per constraint block name."""
        v = self.violation(g_value)
        out: dict[str, float] = {}
        for b in self.blocks:
            if b.size:
                out[b.name] = max(out.get(b.name, 0.0), float(v[b.start : b.start + b.size].max()))
        return out


class _Builder:
    """Symbolic accessors shared by the constraints and the criteria (the criteria context)."""

    def __init__(
        self,
        problem: OptimalControlProblem,
        with_multipliers: bool,
        symbolic: str = "SX",
        frozen_paths: bool = False,
    ) -> None:
        self.problem = problem
        self.chain = chain = problem.chain
        self.dm = DiscreteMechanics(chain)
        self.n_steps = problem.n_steps
        self.layout = DecisionLayout(
            problem.n_steps,
            chain.n_q,
            chain.n_dof,
            problem.n_controls,
            chain.n_constraints if with_multipliers else 0,
            problem.free_time,
            problem.n_muscles,
        )
        # SX inlines every node function into one expression graph (fastest to evaluate);
        # MX keeps them as calls, so a large node function (wrapping muscle paths) is
        # differentiated once instead of once per node
        self.xs = (ca.MX if symbolic == "MX" else ca.SX).sym("x", self.layout.size)
        # frozen paths: muscle lengths linearised and W = -(dl/dq)^T evaluated at a second
        # point xbar (biooc.transcription.hessian)
        self.xbar = (ca.MX if symbolic == "MX" else ca.SX).sym("xbar", self.layout.size)
        self.frozen_paths = frozen_paths
        self.dt = self.xs[self.layout.slice("dt")] if problem.free_time else ca.DM(problem.dt)
        self.S = ca.DM(problem.control_matrix())
        self._g: list[ca.SX] = []
        self._lb: list[np.ndarray] = []
        self._ub: list[np.ndarray] = []
        self._scale: list[np.ndarray] = []
        self.blocks: list[ConstraintBlock] = []
        self._rows = 0
        self._kinetic: dict[int, ca.SX] = {}
        self._build_functions()

    # -- node functions (built once, inlined at every node) -----------------------------------
    def _build_functions(self) -> None:
        c, dm = self.chain, self.dm
        qa, qb, qc = (ca.SX.sym(n, c.n_q) for n in ("qa", "qb", "qc"))
        ta, tb = ca.SX.sym("ta", c.n_dof), ca.SX.sym("tb", c.n_dof)
        u, h, p = ca.SX.sym("u", c.n_dof), ca.SX.sym("h"), ca.SX.sym("p", c.n_q)
        lam = ca.SX.sym("lam", c.n_constraints)
        fx = ca.SX.sym("fx", c.n_q)  # further discrete forces at the node (muscles), N s
        self.f_reparam = ca.Function("reparam", [u, qa], [c.reparametrise(u, qa)])
        self.f_del = ca.Function(
            "reduced_del",
            [qa, qb, qc, ta, tb, h, fx],
            [c.null_space(qb).T @ (dm.del_residual(qa, qb, qc, ta, tb, h) + fx)],
        )
        self.f_del_full = ca.Function(
            "full_del",
            [qa, qb, qc, ta, tb, h, lam, fx],
            [dm.del_residual(qa, qb, qc, ta, tb, h) + fx - h * c.constraint_jacobian(qb).T @ lam],
        )
        self.f_start = ca.Function(
            "momentum_start",
            [qa, qb, p, ta, h, fx],
            [
                c.null_space(qa).T
                @ (p + dm.d1_lagrangian(qa, qb, h) + h / 2 * c.joint_forces(qa, ta) + fx)
            ],
        )
        self.f_end = ca.Function(
            "momentum_end",
            [qa, qb, ta, h, fx],
            [
                c.null_space(qb).T
                @ (dm.d2_lagrangian(qa, qb, h) + h / 2 * c.joint_forces(qb, ta) + fx)
            ],
        )
        # kinetic energy of the projected momentum (7.8): with p = D2 Ld + f+, the hidden-
        # constraint projection gives T = 1/2 (P^T p)^T (P^T M P)^-1 (P^T p)
        P = c.null_space(qb)
        pp = P.T @ (dm.d2_lagrangian(qa, qb, h) + h / 2 * c.joint_forces(qb, ta) + fx)
        PMP = P.T @ ca.DM(c.mass_matrix) @ P
        self.f_kinetic = ca.Function(
            "kinetic_energy", [qa, qb, ta, h, fx], [0.5 * ca.dot(pp, ca.solve(PMP, pp))]
        )
        self._build_muscle_functions()
        angles = c.joint_angles(qa)
        self.f_angles = {
            j.name: ca.Function(f"angles_{j.name}", [qa], [angles[j.name]]) for j in c.joints
        }
        rho = ca.SX.sym("rho", 3)
        self.f_point = {
            body.name: ca.Function(
                f"point_{body.name}", [qa, rho], [c.body_point(qa, body.name, rho)]
            )
            for body in c.bodies
        }
        reac = c.reactions(qa, lam)
        self._reaction_names = list(reac)
        self.f_reactions = ca.Function(
            "reactions",
            [qa, lam],
            [ca.vertcat(*[ca.vertcat(*reac[k]) for k in reac]) if reac else ca.SX.zeros(0)],
        )

    def _build_muscle_functions(self) -> None:
        """Muscle lengths, the map W = -(dl/dq)^T of tensions to redundant forces, and the
        Hill force of an interval, F_n = F(a_n, l(q_n), (l(q_n+1) - l(q_n))/dt), (6.19)."""
        if not self.problem.muscles:
            return
        from biooc.muscles.actuation import MuscleSet

        self.muscle_set = MuscleSet(self.chain, self.problem.muscles)
        self.f_W = self.muscle_set.force_map
        self._muscle_forces: dict[int, ca.SX] = {}
        self._path_state: dict[int, tuple] = {}
        # smooth paths: lengths and W once per node (shared subexpressions, half the Hessian);
        # straight lines keep the per-interval evaluation (the same NLP, the same iterates)
        self.share_paths = any(m.geometry.path == "smooth" for m in self.problem.muscles)

    def path_state(self, n: int):
        """Muscle lengths and force map W at node n, built once per node (so the path's
        expression appears once per node in the NLP)."""
        if n not in self._path_state:
            self._path_state[n] = self.muscle_set.path_state(self.q(n))
        return self._path_state[n]

    def activations(self, n: int) -> ca.SX:
        return self.xs[self.layout.slice("a", n)]

    def muscle_forces(self, n: int) -> ca.SX:
        """Muscle tensions (N) on interval n, zero outside 0..N-1."""
        if not self.problem.n_muscles or n < 0 or n >= self.n_steps:
            return ca.DM.zeros(self.problem.n_muscles)
        if n not in self._muscle_forces:
            if self.frozen_paths:
                ms, qa, qb = self.muscle_set, self.qbar(n), self.qbar(n + 1)
                self._muscle_forces[n] = ms.forces_frozen(
                    self.activations(n), self.q(n), self.q(n + 1), self.dt, qa, qb,
                    ms.lengths(qa), ms.lengths(qb), self.f_W(qa), self.f_W(qb),
                )  # fmt: skip
            elif self.share_paths:
                self._muscle_forces[n] = self.muscle_set.forces_from_lengths(
                    self.activations(n), self.path_state(n)[0], self.path_state(n + 1)[0], self.dt
                )[0]
            else:
                self._muscle_forces[n] = self.muscle_set.forces(
                    self.activations(n), self.q(n), self.q(n + 1), self.dt
                )[0]
        return self._muscle_forces[n]

    def qbar(self, n: int):
        return self.xbar[self.layout.slice("q", n)]

    def muscle_impulse(self, n: int, before: bool = True, after: bool = True) -> ca.SX:
        """Discrete muscle forces at node n: dt/2 W(q_n) (F_n-1 + F_n), (6.23)-(6.24)."""
        if not self.problem.n_muscles:
            return ca.DM.zeros(self.chain.n_q)
        total = ca.DM.zeros(self.problem.n_muscles)
        if before:
            total += self.muscle_forces(n - 1)
        if after:
            total += self.muscle_forces(n)
        if self.frozen_paths:
            W = self.f_W(self.qbar(n))
        elif self.share_paths:
            W = self.path_state(n)[1]
        else:
            W = self.f_W(self.q(n))
        return self.dt / 2 * (W @ total)

    # -- symbolic accessors (criteria context) ------------------------------------------------
    def q(self, n: int) -> ca.SX:
        return self.xs[self.layout.slice("q", n)]

    def u(self, n: int) -> ca.SX:
        return self.xs[self.layout.slice("u", n)]

    def controls(self, n: int) -> ca.SX:
        if not self.problem.n_controls:
            return ca.DM.zeros(0)
        return self.xs[self.layout.slice("c", n)]

    def tau(self, n: int) -> ca.SX:
        """Chain torque vector on interval n (zero outside 0..N-1)."""
        if n < 0 or n >= self.n_steps or not self.problem.n_controls:
            return ca.DM.zeros(self.chain.n_dof)
        return self.S @ self.controls(n)

    @property
    def starts_at_rest(self) -> bool:
        return self.problem.p_init is None or not np.any(self.problem.p_init)

    def lam(self, n: int) -> ca.SX:
        return self.xs[self.layout.slice("lam", n)]

    def point(self, body: str, rho, n: int) -> ca.SX:
        return self.f_point[body](self.q(n), ca.DM(np.asarray(rho, float)))

    def kinetic_energy(self, n: int) -> ca.SX:
        if n not in self._kinetic:
            self._kinetic[n] = self.f_kinetic(
                self.q(n - 1),
                self.q(n),
                self.tau(n - 1),
                self.dt,
                self.muscle_impulse(n, after=False),
            )
        return self._kinetic[n]

    def reactions(self, n: int) -> dict[str, tuple[ca.SX, ca.SX]]:
        if not self.layout.has_multipliers:
            msg = "joint reactions need the lifted multipliers (criterion joint_reaction)"
            raise TranscriptionError(msg)
        flat = self.f_reactions(self.q(n), self.lam(n))
        return {
            name: (flat[6 * k : 6 * k + 3], flat[6 * k + 3 : 6 * k + 6])
            for k, name in enumerate(self._reaction_names)
        }

    # -- constraint assembly ------------------------------------------------------------------
    def add(
        self, name: str, expr, lower, upper, node: int | None = None, scale: float = 1.0
    ) -> None:
        expr = ca.vec(expr if isinstance(expr, ca.SX | ca.MX) else ca.DM(expr))
        size = expr.shape[0]
        self._g.append(expr)
        self._scale.append(np.full(size, scale))
        self._lb.append(np.broadcast_to(np.asarray(lower, float), (size,)).copy())
        self._ub.append(np.broadcast_to(np.asarray(upper, float), (size,)).copy())
        self.blocks.append(ConstraintBlock(name, self._rows, size, node))
        self._rows += size

    def nodes(self, which: str) -> list[int]:
        N = self.n_steps
        return {"all": list(range(1, N + 1)), "final": [N], "interior": list(range(1, N))}[which]


def transcribe(
    problem: OptimalControlProblem, symbolic: str | None = None, frozen_paths: bool = False
) -> Transcription:
    """Build the NLP of ``problem``; see the module docstring for the constraint table.

    ``symbolic`` is "SX" (default) or "MX" (default when a muscle path wraps: its large node
    functions stay calls instead of being inlined at every node). ``frozen_paths`` builds the
    variant whose muscle lengths are linearised about ``Transcription.xbar`` (for the
    Hessian of :mod:`biooc.transcription.hessian`).
    """
    for crit in problem.criteria:
        if crit.name not in CRITERIA:
            known = ", ".join(sorted(CRITERIA))
            msg = f"unknown criterion {crit.name!r}; known criteria: {known}"
            raise TranscriptionError(msg)
        unknown = set(crit.options) - set(CRITERIA[crit.name].options)
        if unknown:
            allowed = ", ".join(CRITERIA[crit.name].options) or "none"
            msg = f"criterion {crit.name!r}: unknown options {sorted(unknown)}; allowed: {allowed}"
            raise TranscriptionError(msg)
        if CRITERIA[crit.name].needs_muscles and not problem.n_muscles:
            msg = f"criterion {crit.name!r} needs muscles, but the model has none"
            raise TranscriptionError(msg)
    if problem.n_steps < 4:
        msg = f"at least 4 steps are needed, found {problem.n_steps}"
        raise TranscriptionError(msg)
    with_lam = any(CRITERIA[c.name].needs_multipliers for c in problem.criteria)
    if symbolic is None:
        symbolic = "MX" if any(m.geometry.path == "wrap" for m in problem.muscles) else "SX"
    b = _Builder(problem, with_lam, symbolic, frozen_paths)
    chain, N, dt = problem.chain, problem.n_steps, b.dt
    p0 = np.zeros(chain.n_q) if problem.p_init is None else problem.p_init
    ps = momentum_scale(problem)

    for n in range(1, N + 1):
        b.add("reparam", b.q(n) - b.f_reparam(b.u(n), b.q(n - 1)), 0, 0, n)
    b.add(
        "momentum_start",
        b.f_start(b.q(0), b.q(1), ca.DM(p0), b.tau(0), dt, b.muscle_impulse(0, before=False)),
        0,
        0,
        0,
        ps,
    )
    for n in range(1, N):
        args = (b.q(n - 1), b.q(n), b.q(n + 1), b.tau(n - 1), b.tau(n), dt)
        if with_lam:
            b.add("del", b.f_del_full(*args, b.lam(n), b.muscle_impulse(n)), 0, 0, n, ps)
        else:
            b.add("del", b.f_del(*args, b.muscle_impulse(n)), 0, 0, n, ps)
    if problem.final_rest:
        b.add(
            "momentum_end",
            b.f_end(b.q(N - 1), b.q(N), b.tau(N - 1), dt, b.muscle_impulse(N, after=False)),
            0,
            0,
            N,
            ps,
        )
    for fp in problem.final_points:
        b.add("final_point", b.point(fp.body, fp.point, N) - ca.DM(fp.target), 0, 0, N)
    for lim in problem.joint_limits:
        lo = np.where(np.isnan(lim.lower), -np.inf, lim.lower)
        hi = np.where(np.isnan(lim.upper), np.inf, lim.upper)
        for n in range(1, N + 1):
            b.add("joint_limit", b.f_angles[lim.joint](b.q(n)), lo, hi, n)
    for circ in problem.circles:
        for n in range(1, N + 1):
            rel = b.point(circ.body, circ.point, n) - ca.DM(circ.center)
            normal = ca.DM(circ.normal)
            in_plane = rel - ca.dot(rel, normal) * normal
            b.add(
                "circle",
                ca.vertcat(ca.dot(rel, normal), ca.sumsqr(in_plane) - circ.radius**2),
                0,
                0,
                n,
            )
    for hs in problem.half_spaces:
        for n in b.nodes(hs.nodes):
            b.add(
                "half_space",
                ca.dot(ca.DM(hs.normal), b.point(hs.body, hs.point, n)),
                hs.offset,
                np.inf,
                n,
            )
    for db in problem.director_bounds:
        for n in b.nodes(db.nodes):
            k = chain.body_index[db.body]
            b.add("director", db.value(b.q(n)[12 * k : 12 * k + 12]), db.lower, db.upper, n)
    if problem.effort_max is not None:
        b.add("effort_max", CRITERIA["effort"].function(b), -np.inf, problem.effort_max)

    terms = {}
    f = 0
    for crit in problem.criteria:
        value = CRITERIA[crit.name].function(b, **crit.options)
        terms[crit.name] = value
        f += crit.weight * value

    lbx, ubx = _variable_bounds(problem, b.layout)
    return Transcription(
        problem=problem,
        layout=b.layout,
        x=b.xs,
        f=f,
        g=ca.vertcat(*b._g),
        lbg=np.concatenate(b._lb),
        ubg=np.concatenate(b._ub),
        lbx=lbx,
        ubx=ubx,
        terms=terms,
        blocks=b.blocks,
        g_scale=np.concatenate(b._scale),
        xbar=b.xbar if frozen_paths else None,
    )


def momentum_scale(problem: OptimalControlProblem) -> float:
    """A characteristic momentum (N s) of the problem: total mass times the chain's reach over
    the duration. The equations of motion are divided by it in the NLP, so that Ipopt sees
    them of order one for a finger (grams) and an arm (kilograms) alike."""
    chain = problem.chain
    reach = sum(
        np.linalg.norm(j.point_parent) + np.linalg.norm(j.point_child)
        for j in chain.joints
        if j.parent is not None
    )
    reach += max(np.linalg.norm(j.point_child) for j in chain.joints)
    dt = problem.dt if problem.dt is not None else float(np.mean(problem.dt_bounds))
    return float(chain.total_mass * max(reach, 1e-3) / (problem.n_steps * dt))


def _variable_bounds(problem: OptimalControlProblem, layout: DecisionLayout):
    lbx = np.full(layout.size, -np.inf)
    ubx = np.full(layout.size, np.inf)
    sl = layout.slice("q", 0)
    lbx[sl] = ubx[sl] = problem.q_init  # initial configuration fixed
    bounds = problem.control_bounds()
    for n in layout.nodes("c"):
        sl = layout.slice("c", n)
        lbx[sl], ubx[sl] = -bounds, bounds
    if problem.max_increment is not None:
        rotational = np.ones(problem.chain.n_dof, bool)
        for j in problem.chain.joints:
            if j.kind == "free":  # its first three increments are translations
                sl = problem.chain.dof_slices[j.name]
                rotational[sl.start : sl.start + 3] = False
        for n in layout.nodes("u"):
            idx = np.arange(layout.slice("u", n).start, layout.slice("u", n).stop)[rotational]
            lbx[idx], ubx[idx] = -problem.max_increment, problem.max_increment
    for n in layout.nodes("a"):
        sl = layout.slice("a", n)
        lbx[sl], ubx[sl] = problem.activation_bounds
    if problem.free_time:
        sl = layout.slice("dt")
        lbx[sl], ubx[sl] = problem.dt_bounds
    return lbx, ubx


def evaluate(tr: Transcription, x: np.ndarray) -> dict[str, np.ndarray | float]:
    """Objective, each criterion term and the constraints at a numeric decision vector."""
    names = list(tr.terms)
    fn = ca.Function("evaluate", [tr.x], [tr.f, tr.g, *[tr.terms[n] for n in names]])
    out = fn(x)
    result: dict[str, np.ndarray | float] = {"f": float(out[0]), "g": np.asarray(out[1]).ravel()}
    for name, value in zip(names, out[2:], strict=True):
        result[f"term:{name}"] = float(value)
    return result


def body_point_numeric(chain, q: np.ndarray, body: str, rho) -> np.ndarray:
    """Global position (m) of a body point for numeric q (12K,)."""
    k = chain.body_index[body]
    qb = q[12 * k : 12 * k + 12]
    return qb[0:3] + np.asarray(body_vector(ca.DM(qb), np.asarray(rho, float))).ravel()
