"""Registry of the objective criteria, Maas (2014) eqs. (7.2)-(7.14).

A criterion is a function ``(ctx, **options) -> [(fn, inputs, n[, label]), ...]`` of the
:class:`~biooc.transcription.context.NodeContext` of the transcription: the criterion is the
sum over n instances of the SX node function ``fn`` applied to ``inputs`` (index arrays
``ctx.idx(block, nodes)`` of the decision variables, ``ctx.dt(n)``, or constants; a ``label``
makes the instances a term of their own, reported as ``<criterion>_<label>``), so that its
derivatives are built once per node function (see :mod:`biooc.transcription.separable`).
Node functions are built once per model with ``ctx.cached``. New criteria (the muscle
criteria) register here with :func:`criterion` and plug in without touching the
transcription or the solver.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.transcription.context import NodeContext
from biooc.transcription.layout import DecisionBlock

B = DecisionBlock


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
    needs_excitations: bool = False


CRITERIA: dict[str, CriterionDef] = {}


def criterion(
    name: str,
    *,
    unit: str,
    options: tuple[str, ...] = (),
    needs_multipliers: bool = False,
    needs_muscles: bool = False,
    needs_excitations: bool = False,
):
    """Register a criterion function under ``name``."""

    def wrap(fn):
        doc = (fn.__doc__ or "").strip().splitlines()[0]
        CRITERIA[name] = CriterionDef(
            name, fn, needs_multipliers, options, unit, doc, needs_muscles, needs_excitations
        )
        return fn

    return wrap


def _sym(name: str, size: int = 1) -> ca.SX:
    return ca.SX.sym(name, size)


def _fn(name: str, inputs: list, out) -> ca.Function:
    return ca.Function(name, inputs, [out], {"cse": True})


def _squares_of_block(ctx: NodeContext, key: str, block: DecisionBlock, size: int):
    """1/2 dt |v_n|^2 of one block (controls, activations) on every interval."""
    N = ctx.n_steps
    v, h = _sym("v", size), _sym("dt")
    f = ctx.cached(key, lambda: _fn(key, [v, h], 0.5 * h * ca.sumsqr(v)))
    return [(f, [ctx.idx(block, range(N)), ctx.dt(N)], N)]


def _changes_of_block(ctx: NodeContext, key: str, block: DecisionBlock, size: int):
    """1/2 dt |(v_n+1 - v_n)/dt|^2 of one block on consecutive intervals."""
    N = ctx.n_steps
    v0, v1, h = _sym("v_now", size), _sym("v_next", size), _sym("dt")
    f = ctx.cached(key, lambda: _fn(key, [v0, v1, h], 0.5 * h * ca.sumsqr((v1 - v0) / h)))
    return [(f, [ctx.idx(block, range(N - 1)), ctx.idx(block, range(1, N)), ctx.dt(N - 1)], N - 1)]


@criterion("effort", unit="N^2 m^2 s")
def effort(ctx: NodeContext):
    """Minimal control effort 1/2 dt sum |tau_n|^2, eq. (7.2)."""
    return _squares_of_block(ctx, "effort", B.C, ctx.problem.n_controls)


@criterion("torque_change", unit="N^2 m^2 / s")
def torque_change(ctx: NodeContext):
    """Minimal torque change 1/2 dt sum |(tau_n+1 - tau_n)/dt|^2, eq. (7.6)."""
    return _changes_of_block(ctx, "torque_change", B.C, ctx.problem.n_controls)


@criterion("kinetic_energy", unit="J s")
def kinetic_energy(ctx: NodeContext):
    """Minimal kinetic energy 1/2 dt sum (Q p+_n)^T M^-1 (Q p+_n), eq. (7.8)."""
    # the node function itself, so that its derivatives keep the joint-space chain rule
    N, f = ctx.n_steps, ctx.fn.kinetic_term
    nodes, prev = range(1, N + 1), range(N)
    inputs = [ctx.idx(B.Q, prev), ctx.idx(B.Q, nodes), ctx.idx(B.C, prev), ctx.idx(B.A, prev)]
    return [(f, [*inputs, ctx.dt(N)], N)]


@criterion(
    "jerk",
    unit="m^2/s^5 (body point) or rad^2/s^3 (coordinates)",
    options=("body", "point", "effort_weight"),
)
def jerk(
    ctx: NodeContext, body: str | None = None, point=(0.0, 0.0, 0.0), effort_weight: float = 0.0
):
    """Minimal jerk of a body point (7.9) or of the generalised coordinates (7.10).

    A motion that starts (ends) at rest is taken to be at rest before (after) it: the finite
    differences run over ghost nodes repeating the first and last positions (zero increments
    for (7.10)). Without them the discrete problem is degenerate: the torques of the first
    and last interval act as impulses that start and stop a jerk-free motion.

    The jerk of one point leaves a redundant chain's self-motion free (the finger's three
    flexion joints move a fingertip in a plane): the optimal motion is not unique, the
    reduced Hessian is singular and Ipopt's multipliers diverge. ``effort_weight`` (1 /
    (N^2 s^6)) adds that multiple of the effort (7.2) as a tie-break: the least-effort motion
    among the minimal-jerk ones, at a cost of order weight x effort in the objective.
    """
    N = ctx.n_steps
    head = 2 if ctx.starts_at_rest else 0
    tail = 2 if ctx.problem.final_rest else 0
    if body is None:
        n_dof = ctx.chain.n_dof
        # the increments u_1..u_N with zero ghosts; windows of three, grouped by which of
        # their entries are ghosts (each pattern one node function)
        seq = [None] * head + list(range(1, N + 1)) + [None] * tail
        groups: dict[tuple, list] = {}
        for k in range(len(seq) - 2):
            window = seq[k : k + 3]
            groups.setdefault(tuple(w is not None for w in window), []).append(window)
        out = []
        for pattern, windows in groups.items():
            key = "jerk_u_" + "".join("u" if real else "0" for real in pattern)

            def build(pattern=pattern, key=key):
                syms = [_sym(f"u{i}", n_dof) for i in range(3)]
                h = _sym("dt")
                u = [
                    s if real else ca.SX.zeros(n_dof) for s, real in zip(syms, pattern, strict=True)
                ]
                value = 0.5 * h * ca.sumsqr((u[2] - 2 * u[1] + u[0]) / h**2)
                return _fn(
                    key, [s for s, real in zip(syms, pattern, strict=True) if real] + [h], value
                )

            f = ctx.cached(key, build)
            inputs = [ctx.idx(B.U, [w[i] for w in windows]) for i in range(3) if pattern[i]]
            out.append((f, [*inputs, ctx.dt(len(windows))], len(windows)))
        return out
    seq = [0] * head + list(range(N + 1)) + [N] * tail
    windows = [seq[k : k + 4] for k in range(len(seq) - 3)]
    point_fn = ctx.fn.point[body]

    def build():
        qs = [_sym(f"q{i}", ctx.chain.n_q) for i in range(4)]
        rho, h = _sym("rho", 3), _sym("dt")
        x = [point_fn(qi, rho) for qi in qs]
        third = x[3] - 3 * x[2] + 3 * x[1] - x[0]
        return _fn(f"jerk_{body}", [*qs, rho, h], 0.5 * h * ca.sumsqr(third / h**3))

    f = ctx.cached(f"jerk:{body}", build)
    inputs = [ctx.idx(B.Q, [w[i] for w in windows]) for i in range(4)]
    rho = ca.DM(np.asarray(point, float))
    terms = [(f, [*inputs, rho, ctx.dt(len(windows))], len(windows))]
    if effort_weight and ctx.problem.n_controls:
        v, h, w = _sym("v", ctx.problem.n_controls), _sym("dt"), _sym("weight")
        tie = ctx.cached(
            "effort_tie_break",
            lambda: _fn("effort_tie_break", [v, h, w], 0.5 * w * h * ca.sumsqr(v)),
        )
        N = ctx.n_steps
        inputs = [ctx.idx(B.C, range(N)), ctx.dt(N), ca.DM(effort_weight)]
        terms.append((tie, inputs, N, "effort_tie_break"))
    return terms


@criterion("joint_reaction", unit="N^2 s", needs_multipliers=True)
def joint_reaction(ctx: NodeContext):
    """Minimal joint reactions 1/2 dt sum (|F_phi|^2 + |T_theta|^2) over joints, eq. (7.11)."""
    N, reac = ctx.n_steps, ctx.fn.reactions

    def build():
        qn, lam, h = _sym("q", ctx.chain.n_q), _sym("lam", ctx.chain.n_constraints), _sym("dt")
        return _fn("joint_reaction_term", [qn, lam, h], 0.5 * h * ca.sumsqr(reac(qn, lam)))

    f = ctx.cached("joint_reaction", build)
    inner = range(1, N)
    return [(f, [ctx.idx(B.Q, inner), ctx.idx(B.LAM, inner), ctx.dt(N - 1)], N - 1)]


@criterion("time", unit="s")
def manoeuvre_time(ctx: NodeContext):
    """Minimal manoeuvre time N dt, eq. (7.12)."""
    h, steps = _sym("dt"), _sym("n_steps")
    f = ctx.cached("time", lambda: _fn("manoeuvre_time", [h, steps], steps * h))
    return [(f, [ctx.dt(1), ca.DM(ctx.n_steps)], 1)]


@criterion("throw_distance", unit="m/s", options=("body", "point", "direction"))
def throw_distance(
    ctx: NodeContext, body: str = "hand", point=(0.0, 0.0, 0.0), direction=(0.0, 1.0, 1.0)
):
    """Maximal throw: -r . (x_N - x_N-1)/dt of a body point, eq. (7.14)."""
    r = np.asarray(direction, float)
    r = r / np.linalg.norm(r)
    N, point_fn = ctx.n_steps, ctx.fn.point[body]

    def build():
        q0, q1 = _sym("q_prev", ctx.chain.n_q), _sym("q_now", ctx.chain.n_q)
        rho, rr, h = _sym("rho", 3), _sym("r", 3), _sym("dt")
        v = (point_fn(q1, rho) - point_fn(q0, rho)) / h
        return _fn(f"throw_{body}", [q0, q1, rho, rr, h], -ca.dot(rr, v))

    f = ctx.cached(f"throw:{body}", build)
    inputs = [ctx.idx(B.Q, [N - 1]), ctx.idx(B.Q, [N]), ca.DM(np.asarray(point, float)), ca.DM(r)]
    return [(f, [*inputs, ctx.dt(1)], 1)]


@criterion("activation", unit="s", needs_muscles=True)
def activation(ctx: NodeContext):
    """Minimal muscle activations 1/2 dt sum |A_n|^2, the muscle part of eq. (7.3)."""
    return _squares_of_block(ctx, "activation", B.A, ctx.problem.n_muscles)


@criterion("activation_change", unit="1/s", needs_muscles=True)
def activation_change(ctx: NodeContext):
    """Minimal activation change 1/2 dt sum |(A_n+1 - A_n)/dt|^2, the muscle part of (7.7)."""
    return _changes_of_block(ctx, "activation_change", B.A, ctx.problem.n_muscles)


@criterion("excitation", unit="s", needs_muscles=True, needs_excitations=True)
def excitation(ctx: NodeContext):
    """Minimal neural excitations 1/2 dt sum |e_n|^2 (with activation dynamics)."""
    return _squares_of_block(ctx, "excitation", B.E, ctx.problem.n_muscles)


@criterion("excitation_change", unit="1/s", needs_muscles=True, needs_excitations=True)
def excitation_change(ctx: NodeContext):
    """Minimal excitation change 1/2 dt sum |(e_n+1 - e_n)/dt|^2 (with activation dynamics)."""
    return _changes_of_block(ctx, "excitation_change", B.E, ctx.problem.n_muscles)


def _force_terms(ctx: NodeContext, key: str, inverse_area):
    """1/2 dt sum |D F_n|^2 over intervals with D = diag(inverse_area) (1 for forces)."""
    N, force = ctx.n_steps, ctx.fn.muscle_force

    def build():
        ins = [ca.SX.sym(force.name_in(i), force.sparsity_in(i)) for i in range(force.n_in())]
        scaled = ca.DM(inverse_area) * force(*ins)
        return _fn(key, ins, 0.5 * ins[-1] * ca.sumsqr(scaled))

    f = ctx.cached(key, build)
    inputs = [ctx.idx(B.A, range(N)), ctx.idx(B.Q, range(N)), ctx.idx(B.Q, range(1, N + 1))]
    return [(f, [*inputs, ctx.dt(N)], N)]


@criterion("muscle_force", unit="N^2 s", needs_muscles=True)
def muscle_force(ctx: NodeContext):
    """Minimal muscle forces 1/2 dt sum |F_n|^2, the muscle part of eq. (7.4)."""
    return _force_terms(ctx, "muscle_force_term", np.ones(ctx.problem.n_muscles))


@criterion("muscle_stress", unit="Pa^2 s", needs_muscles=True)
def muscle_stress(ctx: NodeContext):
    """Minimal muscle stress 1/2 dt sum |F_n,i / PCSA_i|^2, the muscle part of eq. (7.5)."""
    inverse = np.array([1.0 / float(m.parameters.PCSA) for m in ctx.problem.muscles])
    return _force_terms(ctx, "muscle_stress_term", inverse)
