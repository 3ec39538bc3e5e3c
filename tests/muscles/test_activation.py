"""Activation dynamics (issue 17): the analytic step response, the order of the midpoint rule,
the deactivation bound, and the CasADi constraint equal to the numpy rule."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from biooc.muscles.activation import (
    SWITCH_WIDTH,
    ActivationDynamics,
    activation_rate,
    deactivation_excess,
    integrate_midpoint,
    midpoint_residual,
    midpoint_residuals,
)

TAU_A, TAU_D = 0.015, 0.060
RISE, DECAY = 0.024, 0.060  # s: e = 1 for 1.6 tau_act from a = 0, then e = 0 for tau_deact


def _step_errors(dt: float) -> float:
    """Max error at the nodes of the midpoint rule against the analytic exponentials."""
    n_rise, n_decay = round(RISE / dt), round(DECAY / dt)
    e = np.r_[np.ones(n_rise), np.zeros(n_decay)][:, None]
    nodes, _ = integrate_midpoint(e, [0.0], dt, TAU_A, TAU_D)
    t = dt * np.arange(n_rise + n_decay + 1)
    a_top = 1 - np.exp(-RISE / TAU_A)
    exact = np.where(t <= RISE + 1e-12, 1 - np.exp(-t / TAU_A), a_top * np.exp(-(t - RISE) / TAU_D))
    return float(np.abs(nodes[:, 0] - exact).max())


def test_step_window_keeps_the_switch_saturated():
    """In the test window |e - a| >= 0.2 = 20 w: the model there is the two exponentials
    (the switch departs from 0 or 1 by < 2e-9), so the analytic solution is exact."""
    assert 20 * SWITCH_WIDTH <= 0.2
    a_top = 1 - np.exp(-RISE / TAU_A)
    assert 1 - a_top >= 0.2 and a_top * np.exp(-DECAY / TAU_D) >= 0.2


def test_step_response_second_order_and_accurate_at_a_fine_step():
    errors = [_step_errors(dt) for dt in (1e-3, 5e-4, 2.5e-4)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.9) & (orders < 2.1)), (errors, orders)
    assert errors[0] > 1e-5  # the coarse step has a visible error: the test can fail
    assert _step_errors(1e-5) < 1e-6


def test_deactivation_bound_holds_for_any_excitation():
    """a_n+1 >= a_n (1 - dt / tau_deact) for bang-bang and random excitations, several steps
    and time-constant ratios (e = 0 is the worst case)."""
    rng = np.random.default_rng(3)
    for dt in (0.001, 0.005, 0.018, 0.03):
        for tau_d in (0.03, 0.06, 0.5):
            e = rng.choice([0.0, 1.0], size=(60, 3))
            e[30:, 1] = rng.uniform(0, 1, 30)
            e[:, 2] = 0.0
            nodes, _ = integrate_midpoint(e, rng.uniform(0, 1, 3), dt, TAU_A, tau_d)
            assert deactivation_excess(nodes, dt, tau_d).max() <= 1e-12


def test_rate_never_faster_than_deactivation():
    d = np.linspace(-1, 1, 20001)
    for a in (0.0, 0.3, 1.0):
        r = activation_rate(np.clip(a + d, 0, 1), a, TAU_A, TAU_D)
        assert np.all(r >= -a / TAU_D - 1e-15)
    r = activation_rate(d, 0.0, TAU_A, TAU_D)
    assert np.all(np.diff(r) > 0)  # increasing in e - a: one root per midpoint step


def test_casadi_constraint_equals_numpy_rule():
    rng = np.random.default_rng(0)
    n_m, N, dt = 3, 8, 0.01
    e = rng.uniform(0, 1, (N, n_m))
    dyn = ActivationDynamics(np.array([0.01, 0.015, 0.02]), np.array([0.04, 0.06, 0.08]),
                             rng.uniform(0, 1, n_m))  # fmt: skip
    nodes, mids = integrate_midpoint(e, dyn.initial, dt, dyn.tau_act, dyn.tau_deact)
    fn = midpoint_residual(n_m)
    rows = fn.map(N)(nodes[:-1].T, nodes[1:].T, mids.T, e.T, dyn.tau_act, dyn.tau_deact, dt)
    assert np.abs(np.asarray(rows)).max() < 1e-13
    # at perturbed states the CasADi rows equal the numpy residuals
    nodes_p, mids_p = nodes + rng.normal(0, 0.05, nodes.shape), mids + 0.01
    rows = np.asarray(
        fn.map(N)(nodes_p[:-1].T, nodes_p[1:].T, mids_p.T, e.T, dyn.tau_act, dyn.tau_deact, dt)
    )
    ode, link = midpoint_residuals(e, nodes_p, mids_p, dt, dyn)
    np.testing.assert_allclose(rows[:n_m].T, ode, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rows[n_m:].T, link, rtol=0, atol=1e-15)
    assert np.abs(ode).max() > 1e-3


def test_switch_is_smooth_at_equilibrium():
    """The rate's second derivative in a is finite and continuous through e = a."""
    a, e = ca.SX.sym("a"), ca.SX.sym("e")
    r = activation_rate(e, a, TAU_A, TAU_D, ca.tanh)
    h = ca.Function("h", [a, e], [ca.hessian(r, a)[0]])
    values = [float(h(0.5 + s, 0.5)) for s in (-1e-6, 0.0, 1e-6)]
    assert np.all(np.isfinite(values))
    assert abs(values[0] - values[2]) < 1e-3 * max(abs(values[1]), 1.0)


@pytest.mark.parametrize("dt", [0.018])
def test_midpoint_step_agrees_with_a_reference_integration(dt):
    """Through the switch (e close to a), the midpoint rule converges to scipy's DOP853."""
    from scipy.integrate import solve_ivp

    e = np.r_[np.full(5, 0.3), np.full(5, 0.305), np.full(5, 0.0)]
    ref = [0.29]
    for ek in e:
        sol = solve_ivp(lambda t, y, ek=ek: activation_rate(ek, y, TAU_A, TAU_D), (0, dt),
                        [ref[-1]], method="DOP853", rtol=1e-12, atol=1e-14)  # fmt: skip
        ref.append(sol.y[0, -1])
    errs = []
    for k in (8, 16):
        nodes, _ = integrate_midpoint(np.repeat(e, k)[:, None], [0.29], dt / k, TAU_A, TAU_D)
        errs.append(np.abs(nodes[::k, 0] - ref).max())
    assert 3.5 < errs[0] / errs[1] < 4.5
