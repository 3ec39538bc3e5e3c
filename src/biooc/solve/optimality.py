"""First-order optimality (KKT) conditions of a solved NLP, recomputed independently of Ipopt.

Given the transcription and a solver result, the gradient of the objective and the Jacobian
of the constraints are evaluated afresh with CasADi's exact derivatives at the returned point
and combined with the returned multipliers. The NLP is

    min f(x)   subject to   lbg <= g(x) <= ubg,   lbx <= x <= ubx,

and CasADi's multipliers follow its Lagrangian ``f + lam_g^T g + lam_x^T x``: a multiplier
is positive on an active upper bound and negative on an active lower bound, and either sign
on an equality. Ipopt is given the rows ``g / g_scale``; the multipliers ``lam_g`` belong to
those rows, so those of ``g`` are ``lam_g / g_scale``. CasADi returns the multipliers of the
objective it gives Ipopt, whatever ``obj_scaling_factor`` Ipopt applies inside
(tests/solve/test_optimality.py checks this on a problem with known multipliers); a
:class:`~biooc.solve.ipopt.SolverResult` holds those of the unscaled objective ``f``.

Each condition is one dimensionless worst case (see :class:`Optimality`), comparable across
scenarios whose objectives range from 1e-6 to 1e2. Two of them are Ipopt's own termination
measures: ``primal_infeasibility`` is its unscaled constraint violation (bounded by
``constr_viol_tol``) and ``complementarity`` at most its scaled complementarity whenever
its gradient-based scaling leaves the objective alone and the weight ``s_c`` of Wächter and
Biegler (2006), eq. (5), is one (mean multiplier below 100), and equal to it when the
objective at the solution is no larger than at the start (weight_lift at N = 10, whose
objective grows from 4.8 at the guess to 110.8: Ipopt 2.35e-9, here 1.0e-10).
``stationarity`` is relative to the terms that cancel in the gradient of the Lagrangian,
not Ipopt's scaled dual infeasibility; it is the smaller of the two whenever the largest
such term of the scaled problem exceeds one.

References
----------
Nocedal and Wright (2006), Numerical Optimization, 2nd ed., Theorem 12.1 (KKT conditions).
Wächter and Biegler (2006), Math. Program. 106, 25-57, sec. 2.1 (Ipopt's optimality error).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import casadi as ca
import numpy as np


class NLP(Protocol):
    """What the check needs of a transcription (:class:`biooc.transcription.dmocc.Transcription`
    has it): the symbols, the objective, the unscaled constraints, their bounds and the row
    scaling that Ipopt saw (``g / g_scale``; None for no scaling). When ``f`` and ``g``
    depend on NLP parameters ``p``, the transcription also has their values ``p_value``."""

    x: ca.SX | ca.MX
    f: ca.SX | ca.MX
    g: ca.SX | ca.MX
    lbg: np.ndarray
    ubg: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    g_scale: np.ndarray | None


class Solution(Protocol):
    """What the check needs of a solver result (:class:`biooc.solve.ipopt.SolverResult`)."""

    x: np.ndarray
    lam_x: np.ndarray | None
    lam_g: np.ndarray | None
    options: dict


@dataclass(frozen=True)
class Optimality:
    """The first-order optimality conditions at a point, each as one worst-case number.

    Attributes
    ----------
    stationarity : float
        ``||grad f + J^T lam + lam_x||_inf / dual_scale``: the gradient of the Lagrangian
        relative to the size of the terms that cancel in it (dimensionless). Round-off alone
        leaves about machine epsilon times the number of terms.
    primal_infeasibility : float
        Largest violation of ``lbg <= g <= ubg`` in the rows Ipopt saw, ``g / g_scale``
        (what Ipopt's ``constr_viol_tol`` bounds).
    bound_violation : float
        Largest violation of ``lbx <= x <= ubx``, in the units of x.
    complementarity : float
        Largest ``|lam_i| * slack_i`` over the inequality rows of g and the bounds of x, the
        slack taken to the bound the multiplier's sign points at, divided by
        ``objective_scale`` (dimensionless; the product has the units of the objective).
    sign_violation : float
        Largest contribution ``|lam_i| * ||grad g_i||_inf / dual_scale`` (for a bound,
        ``|lam_x_j| / dual_scale``) of a multiplier whose sign points at an infinite bound:
        a multiplier of the wrong sign for an inequality that can only be active on the other
        side. Zero when every sign is right.
    dual_scale : float
        ``max_j (|df/dx_j| + sum_i |J_ij lam_i| + |lam_x_j|)``, objective units per unit of
        x; at least the smallest normal float, so that the ratios stay finite.
    objective_scale : float
        The objective unit of ``complementarity``: the larger of ``1 / obj_scaling_factor``
        (biooc sets the factor to ``1 / |f(x0)|``, the objective at the start) and ``|f(x)|``
        at the solution; ``max(1, |f(x)|)`` without a factor. The larger one, because an
        objective that nearly vanishes at the start (a throw's speed from a perturbed rest)
        gives a factor of 1e8 and more, which Ipopt's gradient-based scaling then undoes.
    worst_variable : int
        Index into x of the largest gradient-of-the-Lagrangian component.
    worst_row : int
        Row of g with the largest violation, -1 when g is empty.
    """

    stationarity: float
    primal_infeasibility: float
    bound_violation: float
    complementarity: float
    sign_violation: float
    dual_scale: float
    objective_scale: float
    worst_variable: int
    worst_row: int

    def worst(self) -> float:
        """The largest of the five conditions."""
        return max(
            self.stationarity,
            self.primal_infeasibility,
            self.bound_violation,
            self.complementarity,
            self.sign_violation,
        )

    def holds(self, tol: float, feasibility_tol: float | None = None) -> bool:
        """Whether every condition is within ``tol``; the two feasibility conditions within
        ``feasibility_tol`` when given (Ipopt holds them to ``constr_viol_tol``)."""
        feas = tol if feasibility_tol is None else feasibility_tol
        return (
            self.stationarity <= tol
            and self.complementarity <= tol
            and self.sign_violation <= tol
            and self.primal_infeasibility <= feas
            and self.bound_violation <= feas
        )


def _slacks(value, lower, upper, lam):
    """Slack to the bound each multiplier's sign points at (0 for equalities), and whether
    that bound is infinite (the multiplier has a wrong sign)."""
    equality = lower == upper
    to_upper = lam > 0
    bound = np.where(to_upper, upper, lower)
    slack = np.where(to_upper, upper - value, value - lower)
    finite = np.isfinite(bound)
    slack = np.where(equality | ~finite, 0.0, np.abs(np.where(finite, slack, 0.0)))
    return slack, ~finite & (lam != 0) & ~equality


def first_order_optimality(
    tr: NLP, res: Solution, *, objective_scale: float | None = None
) -> Optimality:
    """Recompute the KKT conditions of a solved NLP from its exact derivatives.

    Parameters
    ----------
    tr
        The NLP: symbols ``x``, objective ``f``, unscaled constraints ``g`` with bounds
        ``lbg, ubg`` (n_g,), variable bounds ``lbx, ubx`` (n_x,) and ``g_scale`` (n_g,) or
        None, the row scaling Ipopt saw (``g / g_scale``); parameters ``p`` are set to
        ``tr.p_value``.
    res
        The solution: ``x`` (n_x,), ``lam_x`` (n_x,) and ``lam_g`` (n_g,), the multipliers of
        the objective ``f`` and of the rows ``g / g_scale`` (as
        :class:`~biooc.solve.ipopt.SolverResult` has them), and the Ipopt ``options`` used.
    objective_scale
        Objective unit of the complementarity; by default the larger of
        ``1 / obj_scaling_factor`` from ``res.options`` and ``|f(x)|``, without a factor
        ``max(1, |f(x)|)``.

    Returns
    -------
    Optimality
        The worst stationarity, feasibility, complementarity and sign errors.

    Raises
    ------
    ValueError
        When the result carries no multipliers or their sizes do not fit the NLP.

    References
    ----------
    Nocedal and Wright (2006), Theorem 12.1.
    """
    n_x, n_g = tr.x.shape[0], tr.g.shape[0]
    if res.lam_x is None or res.lam_g is None:
        msg = "the solver result has no multipliers (lam_x, lam_g); nothing to check"
        raise ValueError(msg)
    x = np.asarray(res.x, float).ravel()
    lam_x = np.asarray(res.lam_x, float).ravel()
    lam_s = np.asarray(res.lam_g, float).ravel()
    if x.size != n_x or lam_x.size != n_x or lam_s.size != n_g:
        msg = (
            f"sizes do not fit: the NLP has {n_x} variables and {n_g} constraints, the result "
            f"x {x.size}, lam_x {lam_x.size}, lam_g {lam_s.size}"
        )
        raise ValueError(msg)
    scale = np.ones(n_g) if tr.g_scale is None else np.asarray(tr.g_scale, float).ravel()
    lam = lam_s / scale  # the multipliers of the unscaled rows g

    p = getattr(tr, "p", None)
    inputs, values = [tr.x], {"x": x}
    if p is not None and p.numel():
        inputs.append(p)
        values["p"] = np.asarray(tr.p_value, float).ravel()
    derivatives = ca.Function(
        "kkt_derivatives",
        inputs,
        [tr.f, ca.gradient(tr.f, tr.x), tr.g, ca.jacobian(tr.g, tr.x)],
        list(values),
        ["f", "grad_f", "g", "jac_g"],
    )
    out = derivatives(**values)
    f = float(out["f"])
    grad_f = np.asarray(ca.densify(out["grad_f"])).ravel()
    g = np.asarray(ca.densify(out["g"])).ravel()
    jac = ca.DM(out["jac_g"])  # sparse (n_g, n_x)

    jt_lam = np.asarray(ca.densify(ca.mtimes(jac.T, ca.DM(lam)))).ravel()
    jt_abs = np.asarray(ca.densify(ca.mtimes(ca.fabs(jac).T, ca.DM(np.abs(lam))))).ravel()
    residual = grad_f + jt_lam + lam_x
    dual_scale = float(np.max(np.abs(grad_f) + jt_abs + np.abs(lam_x), initial=0.0))
    dual_scale = max(dual_scale, np.finfo(float).tiny)
    worst_variable = int(np.argmax(np.abs(residual))) if n_x else -1

    lbg, ubg = np.asarray(tr.lbg, float), np.asarray(tr.ubg, float)
    lbx, ubx = np.asarray(tr.lbx, float), np.asarray(tr.ubx, float)
    g_violation = np.maximum(0.0, np.maximum(lbg - g, g - ubg)) / scale
    x_violation = np.maximum(0.0, np.maximum(lbx - x, x - ubx))

    if objective_scale is None:
        factor = (res.options or {}).get("obj_scaling_factor")
        objective_scale = max(1.0 / factor, abs(f)) if factor else max(1.0, abs(f))
    slack_g, wrong_g = _slacks(g, lbg, ubg, lam)
    slack_x, wrong_x = _slacks(x, lbx, ubx, lam_x)
    products = np.concatenate([np.abs(lam) * slack_g, np.abs(lam_x) * slack_x])
    # size of each row's gradient, so that a wrong-signed multiplier is measured by its share
    # of the stationarity sum (its own units are the objective's per unit of g_i)
    row_norm = np.zeros(n_g)
    if n_g:
        rows = np.asarray(jac.sparsity().get_triplet()[0], int)  # in the order of nonzeros()
        np.maximum.at(row_norm, rows, np.abs(np.asarray(jac.nonzeros(), float)))
    wrong = np.concatenate([np.abs(lam) * row_norm * wrong_g, np.abs(lam_x) * wrong_x])

    return Optimality(
        stationarity=float(np.max(np.abs(residual), initial=0.0)) / dual_scale,
        primal_infeasibility=float(np.max(g_violation, initial=0.0)),
        bound_violation=float(np.max(x_violation, initial=0.0)),
        complementarity=float(np.max(products, initial=0.0)) / objective_scale,
        sign_violation=float(np.max(wrong, initial=0.0)) / dual_scale,
        dual_scale=dual_scale,
        objective_scale=float(objective_scale),
        worst_variable=worst_variable,
        worst_row=int(np.argmax(g_violation)) if n_g else -1,
    )
