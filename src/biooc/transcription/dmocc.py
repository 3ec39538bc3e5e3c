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
``activation``      0..N-1        2 n_m      a_n+1 - a_n - dt r(e_n, abar_n) = 0 and
                    (opt.)                   act_n - abar_n = 0, abar_n = (a_n + a_n+1)/2:
                                             the implicit midpoint rule of the activation
                                             dynamics (:mod:`biooc.muscles.activation`)
``final_point``     N             3 each     x_body(q_N) - x_target = 0, (A.18); with more
                                  (n_dof)    equations than coordinates, their normal
                                             equations (J P)^T (x_body - x_target) = 0
``joint_limit``     1..N          r_J each   lower <= angles(q_n) <= upper (from directors)
``circle``          1..N          2 each     plane and radius of a body point; at 1..N-1
                    (1..N-1)                 where a final point target on the circle
                                             implies the equations at node N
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
from biooc.mechanics.bodies import BODY_COORDINATES, centre_of_mass, directors
from biooc.transcription.context import NodeContext
from biooc.transcription.criteria import CRITERIA
from biooc.transcription.layout import DecisionBlock, DecisionLayout
from biooc.transcription.nodes import NodeFunctions, as_dm, selected_nodes
from biooc.transcription.problem import OptimalControlProblem
from biooc.transcription.separable import Block, SeparableNLP, make_block

FINAL_POINT_TOL = 1e-7
"""m: how far a final point may miss its target in a sound result (``biooc check``). Where
the final points enter as normal equations (:func:`final_points_as_normal_equations`), which
also hold where a point is nearest to an unreachable target or farthest from a reachable
one, a solve that misses by more ends ``Final_Point_Missed``, not successful."""


def final_points_as_normal_equations(problem: OptimalControlProblem) -> bool:
    """Whether the final points have more equations (3 each) than the model coordinates:
    then they enter as their normal equations (see the constraint table)."""
    return 3 * len(problem.final_points) > problem.chain.n_dof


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
    nlp: SeparableNLP | None = None  # the exact derivatives, assembled per node function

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


class _Builder(NodeContext):
    """The NLP under construction: the node context the criteria see, the decision and
    parameter symbols, and the constraint blocks added."""

    def __init__(
        self, problem: OptimalControlProblem, with_multipliers: bool, nodes: NodeFunctions
    ) -> None:
        chain = problem.chain
        lay = DecisionLayout(
            problem.n_steps,
            chain.n_q,
            chain.n_dof,
            problem.n_controls,
            chain.n_constraints if with_multipliers else 0,
            problem.free_time,
            problem.n_muscles,
            problem.has_activation_dynamics,
        )
        self.xs = ca.MX.sym("x", lay.size)
        self.params = ParameterLayout(problem)
        self.ps = ca.MX.sym("p", self.params.size)
        dt = self.params.slice("dt") if self.params.has("dt") else None
        super().__init__(problem, lay, nodes, self.ps, dt)
        self.blocks: list[ConstraintBlock] = []
        self.constraint_blocks: list[Block] = []
        self._lb: list[np.ndarray] = []
        self._ub: list[np.ndarray] = []
        self._rows = 0

    # -- constraint assembly ----------------------------------------------------------------
    def add(self, name, fn, inputs, n, lower, upper, node=None, dynamic=False, sum_rows=False):
        """Rows of ``fn`` on n instances (node ``node + k`` for instance k), bounds per row of
        one instance; ``sum_rows`` sums the instances into one set of rows."""
        rows = fn.size1_out(0)
        lo = np.broadcast_to(np.asarray(lower, float), (rows,))
        hi = np.broadcast_to(np.asarray(upper, float), (rows,))
        if sum_rows:
            index = np.repeat(np.arange(self._rows, self._rows + rows)[:, None], n, axis=1)
            count = 1
        else:
            index = np.arange(self._rows, self._rows + rows * n).reshape(n, rows).T
            count = n
        split = self.fn.splits.get(id(fn))
        block = make_block(name, fn, inputs, n, split, rows=index, dynamic=dynamic)
        self.constraint_blocks.append(block)
        self._lb.append(np.tile(lo, count))
        self._ub.append(np.tile(hi, count))
        for k in range(count):
            at = None if node is None else node + k
            self.blocks.append(ConstraintBlock(name, self._rows + k * rows, rows, at))
        self._rows += rows * count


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
    ``tau_act``          n_muscles     activation time constants (s), with activation
                                       dynamics
    ``tau_deact``        n_muscles     deactivation time constants (s), with them
    ===================  ============  =======================================================
    """

    def __init__(self, problem: OptimalControlProblem) -> None:
        entries = [("objective_scale", 1), ("weights", len(problem.criteria))]
        if not problem.free_time:
            entries.append(("dt", 1))
        entries += [("targets", 3 * len(problem.final_points)), ("momentum_scale", 1)]
        if problem.has_activation_dynamics:
            entries += [("tau_act", problem.n_muscles), ("tau_deact", problem.n_muscles)]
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
        if self.has("tau_act"):
            p[self.slice("tau_act")] = problem.activation_dynamics.tau_act
            p[self.slice("tau_deact")] = problem.activation_dynamics.tau_deact
        return p


def transcribe(problem: OptimalControlProblem, nodes: NodeFunctions | None = None) -> Transcription:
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
        if CRITERIA[crit.name].needs_excitations and not problem.has_activation_dynamics:
            msg = (
                f"criterion {crit.name!r} acts on excitations, which need model.activation_dynamics"
            )
            raise TranscriptionError(msg)
    if problem.n_steps < 4:
        msg = f"at least 4 steps are needed, found {problem.n_steps}"
        raise TranscriptionError(msg)
    with_lam = any(CRITERIA[c.name].needs_multipliers for c in problem.criteria)
    if nodes is None or (with_lam and nodes.del_full is None):
        nodes = NodeFunctions(problem, with_lam)
    b = _Builder(problem, with_lam, nodes)
    fn, chain, N = nodes, problem.chain, problem.n_steps
    p0 = problem.initial_momentum
    pl = b.params
    all_nodes = range(1, N + 1)
    B = DecisionBlock
    q, c, a = (lambda nodes, k=k: b.idx(k, nodes) for k in (B.Q, B.C, B.A))

    b.add("reparam", fn.reparam, [b.idx(B.U, all_nodes), q(range(N)), q(all_nodes)], N, 0, 0, 1)
    b.add(
        "momentum_start", fn.momentum_start, [q([0]), q([1]), c([0]), a([0]), b.dt(1), as_dm(p0)],
        1, 0, 0, 0, dynamic=True,
    )  # fmt: skip
    inner = range(1, N)
    args = [q(range(N - 1)), q(inner), q(range(2, N + 1)), c(range(N - 1)), c(inner)]
    args += [a(range(N - 1)), a(inner)]
    if with_lam:
        b.add("del", fn.del_full, [*args, b.idx(B.LAM, inner), b.dt(N - 1)], N - 1, 0, 0, 1, True)
    else:
        b.add("del", fn.del_reduced, [*args, b.dt(N - 1)], N - 1, 0, 0, 1, True)
    if problem.final_rest:
        ends = [q([N - 1]), q([N]), c([N - 1]), a([N - 1]), b.dt(1)]
        b.add("momentum_end", fn.momentum_end, ends, 1, 0, 0, N, True)
    if problem.has_activation_dynamics:
        from biooc.muscles.activation import midpoint_residual

        f_act = b.cached("activation_midpoint", lambda: midpoint_residual(problem.n_muscles))
        nodes_a = lambda nodes: b.idx(B.A_NODE, nodes)  # noqa: E731
        taus = [b.ps[pl.slice("tau_act")], b.ps[pl.slice("tau_deact")]]
        inputs = [nodes_a(range(N)), nodes_a(all_nodes), a(range(N)), b.idx(B.E, range(N))]
        b.add("activation", f_act, [*inputs, *taus, b.dt(N)], N, 0, 0, 0)
    targets = b.ps[pl.slice("targets")]
    points = problem.final_points
    if final_points_as_normal_equations(problem):
        # more target equations than coordinates (a 3-D point on a 2-dof arm): their Jacobian
        # has rank n_dof at most, so their multipliers are not unique and Ipopt's grow without
        # bound (1e18 in arm26_reach); the normal equations say the same near the target
        bodies = ",".join(fp.body for fp in points)
        f_points = b.cached(
            f"final_points_normal:{bodies}",
            lambda: _normal_offsets(problem.chain, [fn.point[fp.body] for fp in points]),
        )
        inputs = [q([N]), *[as_dm(fp.point) for fp in points], targets]
        b.add("final_point", f_points, inputs, 1, 0, 0, N)
    else:
        for k, fp in enumerate(points):
            f_point = b.cached(f"final_point:{fp.body}", lambda fp=fp: _offset(fn.point[fp.body]))
            inputs = [q([N]), as_dm(fp.point), targets[3 * k : 3 * k + 3]]
            b.add("final_point", f_point, inputs, 1, 0, 0, N)
    for lim in problem.joint_limits:
        lo = np.where(np.isnan(lim.lower), -np.inf, lim.lower)
        hi = np.where(np.isnan(lim.upper), np.inf, lim.upper)
        b.add("joint_limit", fn.angles[lim.joint], [q(all_nodes)], N, lo, hi, 1)
    for circ in problem.circles:
        f_circ = b.cached(f"circle:{circ.body}", lambda circ=circ: _circle(fn.point[circ.body]))
        shared = [as_dm(circ.point), as_dm(circ.center), as_dm(circ.normal), as_dm(circ.radius)]
        # a final point target on the circle implies its two equations at node N: kept, they
        # would make the constraint Jacobian rank-deficient there (LICQ fails, the multipliers
        # are not unique): steering's round-off starts (1e-9) then ran 1 in 5 into 3000
        # iterations, and its compare task with the jerk term at weight 0 took 1412
        on = range(1, N) if circle_implied_at_end(problem, circ) else all_nodes
        b.add("circle", f_circ, [q(on), *shared], len(on), 0, 0, 1)
    for hs in problem.half_spaces:
        cols = selected_nodes(hs.nodes, N)
        f_hs = b.cached(f"half_space:{hs.body}", lambda hs=hs: _along(fn.point[hs.body]))
        inputs = [q(cols), as_dm(hs.point), as_dm(hs.normal)]
        b.add("half_space", f_hs, inputs, len(cols), hs.offset, np.inf, cols[0])
    for db in problem.director_bounds:
        cols = selected_nodes(db.nodes, N)
        f_dir = b.cached(
            f"director:{db.body}:{db.director}:{db.toward is not None}", lambda db=db: _director(db)
        )
        w = db.toward if db.toward is not None else db.direction
        b.add(
            "director",
            f_dir,
            [q(cols)[chain.body_slice(db.body)], as_dm(w)],
            len(cols),
            db.lower,
            db.upper,
            cols[0],
        )
    if problem.effort_max is not None:
        ((f_eff, inputs, n),) = CRITERIA["effort"].function(b)
        b.add("effort_max", f_eff, inputs, n, -np.inf, problem.effort_max, sum_rows=True)

    term_blocks = []
    weights = {}
    w_all = b.ps[pl.slice("weights")]
    for k, crit in enumerate(problem.criteria):
        for f_term, inputs, n, *label in CRITERIA[crit.name].function(b, **crit.options):
            # a labelled instance is a term of its own (a tie-break, reported apart)
            name = "_".join([crit.name, *label])
            term_blocks.append(make_block(name, f_term, inputs, n, b.fn.splits.get(id(f_term))))
            weights[name] = w_all[k]
    nlp = SeparableNLP(
        b.xs,
        b.ps,
        b.constraint_blocks,
        term_blocks,
        b._rows,
        weights,
        b.ps[pl.slice("objective_scale")],
        1.0 / b.ps[pl.slice("momentum_scale")],
    )
    lbx, ubx = _variable_bounds(problem, b.layout)
    return Transcription(
        problem=problem,
        layout=b.layout,
        x=b.xs,
        f=nlp.f,
        g=nlp.g,
        lbg=np.concatenate(b._lb),
        ubg=np.concatenate(b._ub),
        lbx=lbx,
        ubx=ubx,
        terms=nlp.terms,
        blocks=b.blocks,
        g_scale=np.where(nlp.dynamic_rows, momentum_scale(problem), 1.0),
        p=b.ps,
        params=pl,
        p_value=pl.values(problem),
        objective=nlp.objective,
        g_scaled=nlp.g_scaled,
        nodes=nodes,
        nlp=nlp,
    )


def _offset(point: ca.Function) -> ca.Function:
    q, rho, target = ca.SX.sym("q", point.size1_in(0)), ca.SX.sym("rho", 3), ca.SX.sym("target", 3)
    return ca.Function(f"{point.name()}_error", [q, rho, target], [point(q, rho) - target])


def _normal_offsets(chain, points: list[ca.Function]) -> ca.Function:
    """The final points' normal equations ``(J P(q))^T e(q) = 0`` (n_dof rows), ``e`` the
    stacked offsets x_body(q) - x_target and ``J P`` their Jacobian in the minimal velocities:
    where the targets are reachable, equivalent near the target posture to ``e = 0`` (with
    ``J P`` of full column rank), but with a Jacobian of full row rank."""
    q = ca.SX.sym("q", chain.n_q)
    rhos = [ca.SX.sym(f"rho{k}", 3) for k in range(len(points))]
    target = ca.SX.sym("target", 3 * len(points))
    e = ca.vertcat(*[pt(q, rho) for pt, rho in zip(points, rhos, strict=True)]) - target
    JP = ca.mtimes(ca.jacobian(e, q), chain.null_space(q))
    return ca.Function("final_points_normal", [q, *rhos, target], [ca.mtimes(JP.T, e)])


def circle_implied_at_end(problem: OptimalControlProblem, circ) -> bool:
    """True when a final point target of the circle's body point lies on the circle (to
    1e-9 m), so that the final point equations imply the circle's at node N; not with a
    2-dof arm's normal equations, which need not reach the target. (Structure: the targets
    are NLP parameters, this is not; :func:`biooc.pipeline.structure_key` keys on it.)"""
    if final_points_as_normal_equations(problem):
        return False
    for fp in problem.final_points:
        if fp.body != circ.body or not np.allclose(fp.point, circ.point, rtol=0, atol=1e-12):
            continue
        offset = np.asarray(fp.target, float) - np.asarray(circ.center, float)
        normal = np.asarray(circ.normal, float) / np.linalg.norm(circ.normal)
        in_plane = float(offset @ normal)
        radial = float(np.linalg.norm(offset - in_plane * normal)) - float(circ.radius)
        if abs(in_plane) < 1e-9 and abs(radial) < 1e-9:
            return True
    return False


def _circle(point: ca.Function) -> ca.Function:
    q, rho = ca.SX.sym("q", point.size1_in(0)), ca.SX.sym("rho", 3)
    centre, normal, radius = ca.SX.sym("centre", 3), ca.SX.sym("normal", 3), ca.SX.sym("radius")
    rel = point(q, rho) - centre
    along = ca.dot(rel, normal)
    in_plane = rel - along * normal
    out = ca.vertcat(along, ca.sumsqr(in_plane) - radius**2)
    return ca.Function(f"{point.name()}_circle", [q, rho, centre, normal, radius], [out])


def _along(point: ca.Function) -> ca.Function:
    q, rho, normal = ca.SX.sym("q", point.size1_in(0)), ca.SX.sym("rho", 3), ca.SX.sym("normal", 3)
    return ca.Function(f"{point.name()}_along", [q, rho, normal], [ca.dot(normal, point(q, rho))])


def _director(db) -> ca.Function:
    qb, w = ca.SX.sym("q_body", BODY_COORDINATES), ca.SX.sym("w", 3)
    d = directors(qb)[db.director - 1]
    if db.toward is not None:
        v = w - centre_of_mass(qb)
        v = v / ca.norm_2(v)
    else:
        v = w
    name = f"director_{db.body}_{db.director}_{'toward' if db.toward is not None else 'fixed'}"
    return ca.Function(name, [qb, w], [ca.dot(d, v)])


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
    dt = problem.nominal_dt
    return float(chain.total_mass * max(reach, 1e-3) / (problem.n_steps * dt))


def _variable_bounds(problem: OptimalControlProblem, layout: DecisionLayout):
    lbx = np.full(layout.size, -np.inf)
    ubx = np.full(layout.size, np.inf)
    B = DecisionBlock
    sl = layout.slice(B.Q, 0)
    lbx[sl] = ubx[sl] = problem.q_init  # initial configuration fixed
    bounds = problem.control_bounds()
    for n in layout.nodes(B.C):
        sl = layout.slice(B.C, n)
        lbx[sl], ubx[sl] = -bounds, bounds
    if problem.max_increment is not None:
        rotational = np.ones(problem.chain.n_dof, bool)
        for j in problem.chain.joints:
            if j.kind == "free":  # its first three increments are translations
                sl = problem.chain.dof_slices[j.name]
                rotational[sl.start : sl.start + 3] = False
        for n in layout.nodes(B.U):
            idx = np.arange(layout.slice(B.U, n).start, layout.slice(B.U, n).stop)[rotational]
            lbx[idx], ubx[idx] = -problem.max_increment, problem.max_increment
    # with activation dynamics the interval activations are the midpoints of the bounded node
    # states: bounds on them too are redundant and cost Ipopt (arm_lift N = 10: 281
    # iterations with them, 147 without, the same optimum)
    bounded = (B.E, B.A_NODE) if problem.has_activation_dynamics else (B.A,)
    for block in bounded:
        for n in layout.nodes(block):
            sl = layout.slice(block, n)
            lbx[sl], ubx[sl] = problem.activation_bounds
    if layout.has(B.A_NODE, 0):
        sl = layout.slice(B.A_NODE, 0)
        lbx[sl] = ubx[sl] = problem.activation_dynamics.initial
    if problem.free_time:
        sl = layout.slice(B.DT)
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
