"""The independent first-order optimality check (biooc.solve.optimality): exact on a convex
NLP with known multipliers, whatever objective scaling Ipopt uses; it detects a wrong
multiplier, a multiplier of the wrong sign, an inactive bound with a multiplier and an
infeasible point; and it holds at a shipped scenario's optimum, where a 1e-4 error in the
multipliers of the equations of motion shows."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from biooc.scenario.build import build_problem
from biooc.scenario.load import load_scenario
from biooc.solve.driver import solve_problem, solver_options
from biooc.solve.ipopt import SolverOptions
from biooc.solve.optimality import first_order_optimality

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

# min (x0 - 1)^2 + (x1 - 2)^2 + x2^2  s.t.  x0 + x1 <= 1,  x2 - x0 = 0.5,  x0 >= 0.25.
# On x1 = 1 - x0, x2 = x0 + 0.5 the objective is 3 x0^2 + x0 + 2.25, decreasing up to
# x0 = -1/6, so the bound holds it at x0 = 0.25: x* = (0.25, 0.75, 0.75), grad f = (-1.5,
# -2.5, 1.5). The x1 row gives lam_0 = 2.5, the x2 row lam_1 = -1.5 and the x0 row
# -1.5 + 2.5 + 1.5 + lam_x0 = 0, lam_x0 = -2.5 (negative: a lower bound).
X_STAR = np.array([0.25, 0.75, 0.75])
LAM_G = np.array([2.5, -1.5])  # of the unscaled rows
LAM_X = np.array([-2.5, 0.0, 0.0])
G_SCALE = np.array([10.0, 0.1])  # Ipopt sees g / G_SCALE: its multipliers are LAM_G * G_SCALE
X0 = np.array([0.5, 0.0, 1.0])  # f(X0) = 5.25


@pytest.fixture(scope="module")
def convex():
    x = ca.SX.sym("x", 3)
    return SimpleNamespace(
        x=x,
        f=(x[0] - 1) ** 2 + (x[1] - 2) ** 2 + x[2] ** 2,
        g=ca.vertcat(x[0] + x[1], x[2] - x[0]),
        lbg=np.array([-np.inf, 0.5]),
        ubg=np.array([1.0, 0.5]),
        lbx=np.array([0.25, -np.inf, -np.inf]),
        ubx=np.full(3, np.inf),
        g_scale=G_SCALE,
    )


def _ipopt(nlp, obj_scaling: float | None):
    """Ipopt on f and g / g_scale with biooc's options; the result as a SolverResult has it."""
    opts = SolverOptions().ipopt_options()
    if obj_scaling is not None:
        opts["obj_scaling_factor"] = obj_scaling
    solver = ca.nlpsol(
        "convex",
        "ipopt",
        {"x": nlp.x, "f": nlp.f, "g": nlp.g / ca.DM(nlp.g_scale)},
        {"print_time": False, "ipopt": opts},
    )
    sol = solver(x0=X0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg / G_SCALE, ubg=nlp.ubg / G_SCALE)
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    return SimpleNamespace(
        x=np.asarray(sol["x"]).ravel(),
        lam_x=np.asarray(sol["lam_x"]).ravel(),
        lam_g=np.asarray(sol["lam_g"]).ravel(),
        options=opts,
    )


@pytest.mark.parametrize("obj_scaling", [None, 1 / 5.25, 1e-3, 1e3])
def test_multipliers_are_those_of_the_objective_casadi_gives_ipopt(convex, obj_scaling):
    """biooc scales the objective to one at the guess (here 1 / 5.25); the multipliers CasADi
    returns are the same for every obj_scaling_factor, so they belong to f itself, and to
    the rows g / g_scale."""
    res = _ipopt(convex, obj_scaling)
    assert np.allclose(res.x, X_STAR, rtol=0, atol=1e-7)
    assert np.allclose(res.lam_g, LAM_G * G_SCALE, rtol=1e-6, atol=1e-9)
    assert np.allclose(res.lam_x, LAM_X, rtol=1e-6, atol=1e-9)
    kkt = first_order_optimality(convex, res)
    assert kkt.holds(1e-8, feasibility_tol=1e-11), kkt
    # the unit of the complementarity: the larger of 1 / obj_scaling_factor and |f(x*)|,
    # without a factor max(1, |f(x*)|)
    f_star = 0.75**2 + 1.25**2 + 0.75**2
    expected = max(1.0 / obj_scaling, f_star) if obj_scaling else max(1.0, f_star)
    assert kkt.objective_scale == pytest.approx(expected, rel=1e-6)


def replace_ns(ns: SimpleNamespace, **changes) -> SimpleNamespace:
    return SimpleNamespace(**{**vars(ns), **changes})


def _exact(convex):
    """A result at the exact solution with the exact multipliers."""
    return SimpleNamespace(x=X_STAR.copy(), lam_g=LAM_G * G_SCALE, lam_x=LAM_X.copy(), options={})


def test_exact_solution_has_round_off_conditions(convex):
    kkt = first_order_optimality(convex, _exact(convex))
    assert kkt.worst() <= 1e-15
    # dual scale: the x0 row sums |-1.5| + |2.5 * 1| + |-1.5 * -1| + |-2.5|
    assert kkt.dual_scale == pytest.approx(8.0, rel=1e-15)


def test_each_violated_condition_is_detected(convex):
    exact = _exact(convex)
    # a wrong equality multiplier, -1 for -1.5: the x0 and x2 rows are 0.5 off, and the dual
    # scale (the x0 row) is 1.5 + 2.5 + 1 + 2.5
    kkt = first_order_optimality(convex, replace_ns(exact, lam_g=np.array([25.0, -0.1])))
    assert kkt.stationarity == pytest.approx(0.5 / 7.5, rel=1e-12)
    assert kkt.worst_variable in (0, 2)
    # the bound multiplier with the sign of an (absent) upper bound
    kkt = first_order_optimality(convex, replace_ns(exact, lam_x=-LAM_X))
    assert kkt.sign_violation == pytest.approx(2.5 / 8.0, rel=1e-12)
    assert kkt.stationarity > 0.1
    # a point 0.1 inside the bound x0 >= 0.25 that keeps its multiplier: lam * slack = 0.25
    x = X_STAR + np.array([0.1, -0.1, 0.1])  # still on both constraints
    kkt = first_order_optimality(convex, replace_ns(exact, x=x), objective_scale=1.0)
    assert kkt.complementarity == pytest.approx(0.25, rel=1e-12)
    assert kkt.primal_infeasibility <= 1e-15 and kkt.bound_violation == 0
    # infeasible: x1 up by 0.2 breaks x0 + x1 <= 1 by 0.2, 0.02 in the row Ipopt sees
    kkt = first_order_optimality(convex, replace_ns(exact, x=X_STAR + np.array([0.0, 0.2, 0.0])))
    assert kkt.primal_infeasibility == pytest.approx(0.2 / G_SCALE[0], rel=1e-12)
    assert kkt.worst_row == 0
    kkt = first_order_optimality(convex, replace_ns(exact, x=X_STAR - np.array([0.05, 0.0, 0.0])))
    assert kkt.bound_violation == pytest.approx(0.05, rel=1e-12)
    assert not kkt.holds(1e-8)


def test_a_result_without_multipliers_is_refused(convex):
    with pytest.raises(ValueError, match="no multipliers"):
        first_order_optimality(convex, replace_ns(_exact(convex), lam_g=None))
    with pytest.raises(ValueError, match="sizes do not fit"):
        first_order_optimality(convex, replace_ns(_exact(convex), lam_x=np.zeros(2)))


def test_conditions_hold_at_a_shipped_optimum_and_a_multiplier_error_shows():
    """reach at N = 6 (a coarser grid than tests/solve/test_solve.py's): the conditions hold
    to Ipopt's tolerances with the multipliers of the SolverResult; scaling those of the
    discrete Euler-Lagrange rows by 1 + 1e-4 shows far above round-off."""
    loaded = load_scenario(SCENARIOS / "reach.yaml")
    setup = build_problem(loaded.spec.with_steps(6))
    motion = solve_problem(setup, solver_options(loaded.spec), guess="interpolation")
    res, tr = motion.result, motion.transcription
    assert res.success, res.status
    kkt = first_order_optimality(tr, res)
    assert kkt.holds(res.options["tol"], feasibility_tol=res.options["constr_viol_tol"]), kkt
    rows = np.zeros(tr.g.shape[0], bool)
    for b in tr.blocks:
        if b.name == "del":
            rows[b.start : b.start + b.size] = True
    assert rows.any()
    wrong = first_order_optimality(tr, replace(res, lam_g=np.where(rows, 1.0001, 1.0) * res.lam_g))
    assert wrong.stationarity > 1e3 * max(kkt.stationarity, 1e-12)
