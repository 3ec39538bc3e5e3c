"""DMOCC transcription of an :class:`OptimalControlProblem` into a sparse NLP, Maas (2014)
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
from biooc.transcription.criteria import CRITERIA
from biooc.transcription.layout import DecisionLayout
from biooc.transcription.nodes import NodeFunctions, as_dm, selected_nodes
from biooc.transcription.problem import OptimalControlProblem

DYNAMIC = -1.0  # marks the rows of the equations of motion in the scale list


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
    g_scale: np.ndarray | None = None  # numeric value of the scale (Ipopt sees g / g_scale)
    p: ca.MX | None = None  # NLP parameters (:class:`ParameterLayout`)
    params: ParameterLayout | None = None
    p_value: np.ndarray | None = None  # the problem's own parameter values
    objective: ca.MX | None = None  # f times p[objective_scale]: what Ipopt minimises
    g_scaled: ca.MX | None = None  # g / g_scale with the scale a parameter: what Ipopt sees
    nodes: NodeFunctions | None = None  # the node functions, reusable for the same model

    def function(self, name: str, outputs: list) -> ca.Function:
        """A Function of (x, p) with the given expressions of this transcription."""
        names = [f"out{i}" for i in range(len(outputs))]
        return ca.Function(name, [self.x, self.p], outputs, ["x", "p"], names)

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
    """The symbolic NLP under construction and the criteria context: the decision variables
    as matrices with one column per node (``Q``, ``U``, ``C``, ``A``, ``LAM``), the time step,
    the muscle quantities of every node and interval, and the mapped node functions."""

    def __init__(
        self, problem: OptimalControlProblem, with_multipliers: bool, nodes: NodeFunctions
    ) -> None:
        self.problem = problem
        self.chain = chain = problem.chain
        self.fn = nodes
        self.n_steps = N = problem.n_steps
        self.layout = lay = DecisionLayout(
            N,
            chain.n_q,
            chain.n_dof,
            problem.n_controls,
            chain.n_constraints if with_multipliers else 0,
            problem.free_time,
            problem.n_muscles,
        )
        self.xs = ca.MX.sym("x", lay.size)
        self.params = ParameterLayout(problem)
        self.ps = ca.MX.sym("p", self.params.size)
        self.dt = (
            self.xs[lay.slice("dt")] if problem.free_time else self.ps[self.params.slice("dt")]
        )
        self.Q = self._matrix("q")
        self.U = self._matrix("u")
        self.C = self._matrix("c") if problem.n_controls else ca.MX(0, N)
        self.A = self._matrix("a") if problem.n_muscles else ca.MX(0, N)
        self.LAM = self._matrix("lam") if lay.has_multipliers else None
        S = ca.DM(problem.control_matrix())
        self.TAU = S @ self.C if problem.n_controls else ca.MX(ca.DM.zeros(chain.n_dof, N))
        n_m = problem.n_muscles
        if n_m:
            L, self.Wv = nodes.call_map(nodes.path, N + 1, self.Q)
            self.L = L
            self.F = nodes.call_map(nodes.forces, N, self.A, L[:, :N], L[:, 1:], self.dt)[0]
        else:
            self.L = ca.MX(0, N + 1)
            self.Wv = ca.MX(0, N + 1)
            self.F = ca.MX(0, N)
        self._g: list = []
        self._lb: list[np.ndarray] = []
        self._ub: list[np.ndarray] = []
        self._scale: list[np.ndarray] = []
        self.blocks: list[ConstraintBlock] = []
        self._rows = 0
        self._kinetic = None

    def _matrix(self, name: str) -> ca.MX:
        """Block ``name`` of every node, as a (size, n_nodes) matrix of x."""
        lay = self.layout
        nodes = lay.nodes(name)
        idx = np.array([np.arange(lay.slice(name, n).start, lay.slice(name, n).stop) for n in nodes])
        return ca.reshape(self.xs[idx.ravel().tolist()], idx.shape[1], idx.shape[0])

    # -- criteria context: matrices ----------------------------------------------------------
    def points(self, body: str, rho, nodes: slice = slice(None)) -> ca.MX:
        """(3, n) positions (m) of a body point at the selected columns of Q."""
        Q = self.Q[:, nodes]
        return self.fn.call_map(self.fn.point[body], Q.shape[1], Q, as_dm(rho))

    def kinetic_energies(self) -> ca.MX:
        """(1, N) kinetic energies (J) of the projected momenta at nodes 1..N, (7.8)."""
        if self._kinetic is None:
            N = self.n_steps
            self._kinetic = self.fn.call_map(
                self.fn.kinetic,
                N,
                self.Q[:, :N],
                self.Q[:, 1:],
                self.TAU,
                self.dt,
                self.Wv[:, 1:],
                self.F,
            )
        return self._kinetic

    def reaction_matrix(self) -> ca.MX:
        """(6 per joint, N-1) joint reactions at the interior nodes, (5.40)."""
        if self.LAM is None:
            msg = "joint reactions need the lifted multipliers (criterion joint_reaction)"
            raise TranscriptionError(msg)
        N = self.n_steps
        return self.fn.call_map(self.fn.reactions, N - 1, self.Q[:, 1:N], self.LAM)

    @property
    def starts_at_rest(self) -> bool:
        return self.problem.p_init is None or not np.any(self.problem.p_init)

    # -- per-node accessors ------------------------------------------------------------------
    def q(self, n: int) -> ca.MX:
        return self.xs[self.layout.slice("q", n)]

    def point(self, body: str, rho, n: int) -> ca.MX:
        return self.fn.point[body](self.q(n), as_dm(rho))

    # -- constraint assembly ------------------------------------------------------------------
    def add(
        self, name: str, expr, lower, upper, node: int | None = None, scale: float = 1.0
    ) -> None:
        """Rows ``vec(expr)``; with ``node`` set and expr of several columns, one block per
        column (nodes ``node``, ``node + 1``, ...), column-major as vec orders them."""
        expr = expr if isinstance(expr, ca.MX) else ca.MX(ca.DM(expr))
        rows, cols = expr.shape
        flat = ca.vec(expr)
        size = rows * cols
        self._g.append(flat)
        self._scale.append(np.full(size, scale))
        lo = np.broadcast_to(np.asarray(lower, float), (rows,))
        hi = np.broadcast_to(np.asarray(upper, float), (rows,))
        self._lb.append(np.tile(lo, cols))
        self._ub.append(np.tile(hi, cols))
        for k in range(cols):
            start = self._rows + k * rows
            self.blocks.append(ConstraintBlock(name, start, rows, None if node is None else node + k))
        self._rows += size


class ParameterLayout:
    """The NLP parameters p: scenario numbers that do not change the structure, so that one
    built solver serves every value of them.

    ===================  ============  =======================================================
    entry                size          meaning (unit)
    ===================  ============  =======================================================
    ``objective_scale``  1             the objective is multiplied by it, so that Ipopt sees
                                       it of order one at the guess (1 / objective unit)
    ``weights``          n_criteria    criterion weights in the order of ``problem.criteria``;
                                       all zero for a feasibility solve (1)
    ``dt``               1 (fixed dt)  the time step (s)
    ``targets``          3 per point   final point targets (m)
    ``momentum_scale``   1             the equations of motion are divided by it (N s)
    ===================  ============  =======================================================
    """

    def __init__(self, problem: OptimalControlProblem) -> None:
        entries = [("objective_scale", 1), ("weights", len(problem.criteria))]
        if not problem.free_time:
            entries.append(("dt", 1))
        entries += [("targets", 3 * len(problem.final_points)), ("momentum_scale", 1)]
        self._slices: dict[str, slice] = {}
        start = 0
        for name, size in entries:
            self._slices[name] = slice(start, start + size)
            start += size
        self.size = start

    def slice(self, name: str) -> slice:
        return self._slices[name]

    def has(self, name: str) -> bool:
        return name in self._slices

    def values(self, problem: OptimalControlProblem, objective_scale: float = 1.0) -> np.ndarray:
        """The parameter vector of ``problem`` (of the same structure as this layout's)."""
        p = np.zeros(self.size)
        p[self.slice("objective_scale")] = objective_scale
        p[self.slice("weights")] = [c.weight for c in problem.criteria]
        if self.has("dt"):
            p[self.slice("dt")] = problem.dt
        if problem.final_points:
            p[self.slice("targets")] = np.concatenate([fp.target for fp in problem.final_points])
        p[self.slice("momentum_scale")] = momentum_scale(problem)
        return p


def transcribe(
    problem: OptimalControlProblem, nodes: NodeFunctions | None = None
) -> Transcription:
    """Build the NLP of ``problem``; see the module docstring for the constraint table.

    Each block is a node function of :class:`~biooc.transcription.nodes.NodeFunctions`
    mapped over its nodes: the MX graph has the same size for every N. ``nodes`` reuses the
    node functions of a problem on the same model (they depend on the chain, the muscles and
    whether multipliers are lifted, never on N or the scenario's numbers).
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
    if nodes is None or (with_lam and nodes.del_full is None):
        nodes = NodeFunctions(problem.chain, problem.muscles, with_lam)
    b = _Builder(problem, with_lam, nodes)
    fn, chain, N, dt = nodes, problem.chain, problem.n_steps, b.dt
    Q, U, TAU, F, Wv = b.Q, b.U, b.TAU, b.F, b.Wv
    p0 = np.zeros(chain.n_q) if problem.p_init is None else problem.p_init
    pl = b.params
    ps = b.ps[pl.slice("momentum_scale")]

    b.add("reparam", Q[:, 1:] - fn.call_map(fn.reparam, N, U, Q[:, :N]), 0, 0, 1)
    start = fn.momentum_start(Q[:, 0], Q[:, 1], as_dm(p0), TAU[:, 0], dt, Wv[:, 0], F[:, 0])
    b.add("momentum_start", start, 0, 0, 0, DYNAMIC)
    args = (Q[:, : N - 1], Q[:, 1:N], Q[:, 2:], TAU[:, : N - 1], TAU[:, 1:N], dt, Wv[:, 1:N])
    F_sum = F[:, : N - 1] + F[:, 1:N]
    if with_lam:
        b.add("del", fn.call_map(fn.del_full, N - 1, *args, F_sum, b.LAM), 0, 0, 1, DYNAMIC)
    else:
        b.add("del", fn.call_map(fn.del_reduced, N - 1, *args, F_sum), 0, 0, 1, DYNAMIC)
    if problem.final_rest:
        end = fn.momentum_end(Q[:, N - 1], Q[:, N], TAU[:, N - 1], dt, Wv[:, N], F[:, N - 1])
        b.add("momentum_end", end, 0, 0, N, DYNAMIC)
    targets = b.ps[pl.slice("targets")]
    for k, fp in enumerate(problem.final_points):
        x_end = b.point(fp.body, fp.point, N)
        b.add("final_point", x_end - targets[3 * k : 3 * k + 3], 0, 0, N)
    for lim in problem.joint_limits:
        lo = np.where(np.isnan(lim.lower), -np.inf, lim.lower)
        hi = np.where(np.isnan(lim.upper), np.inf, lim.upper)
        b.add("joint_limit", fn.call_map(fn.angles[lim.joint], N, Q[:, 1:]), lo, hi, 1)
    for circ in problem.circles:
        X = b.points(circ.body, circ.point, slice(1, N + 1))
        rel = X - ca.repmat(as_dm(circ.center), 1, N)
        normal = as_dm(circ.normal)
        along = normal.T @ rel
        in_plane = rel - normal @ along
        radial = ca.sum1(in_plane**2) - circ.radius**2
        b.add("circle", ca.vertcat(along, radial), 0, 0, 1)
    for hs in problem.half_spaces:
        cols = selected_nodes(hs.nodes, N)
        X = b.points(hs.body, hs.point, slice(cols[0], cols[-1] + 1))
        b.add("half_space", as_dm(hs.normal).T @ X, hs.offset, np.inf, cols[0])
    for db in problem.director_bounds:
        cols = selected_nodes(db.nodes, N)
        k = chain.body_index[db.body]
        qb = ca.SX.sym("q_body", 12)
        value = ca.Function(f"director_{db.body}_{db.director}", [qb], [db.value(qb)])
        Qb = Q[12 * k : 12 * k + 12, cols[0] : cols[-1] + 1]
        b.add("director", fn.call_map(value, len(cols), Qb), db.lower, db.upper, cols[0])
    if problem.effort_max is not None:
        b.add("effort_max", CRITERIA["effort"].function(b), -np.inf, problem.effort_max)

    terms = {}
    weights = b.ps[pl.slice("weights")]
    f = 0
    for k, crit in enumerate(problem.criteria):
        value = CRITERIA[crit.name].function(b, **crit.options)
        terms[crit.name] = value
        f += weights[k] * value
    if not problem.criteria:
        f = ca.MX(0)
    g = ca.vertcat(*b._g)
    dynamic = np.concatenate(b._scale) == DYNAMIC
    # the equations of motion divided by the momentum scale (a parameter), the rest as is
    g_scaled = g * (ca.DM(dynamic.astype(float)) / ps + ca.DM((~dynamic).astype(float)))
    lbx, ubx = _variable_bounds(problem, b.layout)
    return Transcription(
        problem=problem,
        layout=b.layout,
        x=b.xs,
        f=f,
        g=g,
        lbg=np.concatenate(b._lb),
        ubg=np.concatenate(b._ub),
        lbx=lbx,
        ubx=ubx,
        terms=terms,
        blocks=b.blocks,
        g_scale=np.where(dynamic, momentum_scale(problem), 1.0),
        p=b.ps,
        params=pl,
        p_value=pl.values(problem),
        objective=b.ps[pl.slice("objective_scale")] * f,
        g_scaled=g_scaled,
        nodes=nodes,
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
    out = tr.function("evaluate", [tr.f, tr.g, *[tr.terms[n] for n in names]])(x, tr.p_value)
    result: dict[str, np.ndarray | float] = {"f": float(out[0]), "g": np.asarray(out[1]).ravel()}
    for name, value in zip(names, out[2:], strict=True):
        result[f"term:{name}"] = float(value)
    return result


def body_point_numeric(chain, q: np.ndarray, body: str, rho) -> np.ndarray:
    """Global position (m) of a body point for numeric q (12K,)."""
    k = chain.body_index[body]
    qb = q[12 * k : 12 * k + 12]
    return qb[0:3] + np.asarray(body_vector(ca.DM(qb), np.asarray(rho, float))).ravel()
