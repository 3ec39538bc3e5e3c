"""The three-component muscle of Maas (2014) sec. 6.1.1 (:mod:`biooc.examples.three_component`)."""

import casadi as ca
import numpy as np
import pytest

from biooc.examples import three_component as tc

P = tc.RAT_GASTROCNEMIUS


# -- the three-component model -----------------------------------------------------------------
def test_force_velocity_inverse_round_trip():
    fv = np.linspace(-0.5, 2.0, 2501)
    v = tc.cc_contraction_velocity(fv, P)
    assert np.all(np.diff(v) > 0)
    assert np.max(np.abs(tc.cc_force_velocity(v, P) - fv)) <= 1e-12
    assert tc.cc_contraction_velocity(0.0, P) == pytest.approx(P.v_max, rel=1e-15)
    assert tc.cc_contraction_velocity(1.0, P) == pytest.approx(0.0, abs=1e-15)
    assert tc.cc_force_velocity(0.0, P) == pytest.approx(1.0, abs=1e-15)


def test_elastic_components_and_force_length():
    h = 1e-12
    d = P.dl_sec1
    # (6.6) makes the SEC C1 at the transition; the inverse is exact
    slope_lo = (tc.sec_force(d, P) - tc.sec_force(d - h, P)) / h
    assert slope_lo == pytest.approx(P.k_el, rel=1e-3)
    assert tc.sec_force(d, P) == pytest.approx(P.F1, rel=1e-14)
    for F in (0.1, 1.0, 5.0):
        assert tc.sec_force(tc.sec_elongation(F, P), P) == pytest.approx(F, rel=1e-12)
    assert tc.pec_force(-1e-3, P) == 0.0
    # (6.8) is continuous, 1 on [0, l3], fc at l2 and 0 outside [l1, l4]
    knots = np.array([P.l1, P.l2, 0.0, P.l3, P.l4])
    left, right = tc.cc_force_length(knots - 1e-13, P), tc.cc_force_length(knots + 1e-13, P)
    assert np.max(np.abs(left - right)) <= 1e-9
    assert tc.cc_force_length(P.l2, P) == pytest.approx(P.fc)
    assert tc.cc_force_length(0.5 * P.l3, P) == 1.0


def test_symbolic_node_equals_numeric():
    l, x, a = (ca.SX.sym(n) for n in "lxa")
    node = tc.evaluate_node(l, x, a, P)
    fn = ca.Function("node", [l, x, a], list(node), ["l_m", "dl_cc", "act"], list(node._fields))
    rng = np.random.default_rng(1)
    for _ in range(50):
        args = (rng.uniform(0.038, 0.07), rng.uniform(-0.009, 0.022), rng.uniform(P.A0, 1))
        num = tc.evaluate_node(*args, P)
        for s, n in zip(fn(*args), num, strict=True):
            assert float(s) == pytest.approx(float(n), rel=1e-13, abs=1e-15)


def test_cc_update_solves_the_trapezoidal_rule():
    l_m, act, dt = 0.05, 0.6, 1e-3
    x0 = tc.isometric_cc_length(l_m, P.A0, P)
    assert tc.evaluate_node(l_m, x0, P.A0, P).fv == pytest.approx(1.0, abs=1e-9)
    v0 = float(tc.cc_velocity(l_m, x0, act, P))
    x1 = tc.update_cc_length(l_m, x0, v0, act, dt, P)
    v1 = float(tc.cc_velocity(l_m, x1, act, P))
    assert x1 - x0 == pytest.approx(dt / 2 * (v0 + v1), abs=1e-15)


def test_activation_rise_and_square_wave():
    t = np.linspace(0, 0.3, 301)
    A = tc.activation(t, P)
    assert A[0] == P.A0 and np.all(np.diff(A) >= 0) and A[-1] < P.St
    # the square wave starts as (6.4), is continuous and becomes periodic
    period = 0.4
    Aw = tc.square_wave_activation(t, P, period)
    assert np.allclose(Aw[t < period / 2], A[t < period / 2], atol=1e-15)
    tt = np.linspace(0, 10 * period, 40001)
    Aw = tc.square_wave_activation(tt, P, period)
    assert np.max(np.abs(np.diff(Aw))) < 0.02
    late = tc.square_wave_activation(np.array([20.1, 21.1]) * period, P, period)
    assert late[0] == pytest.approx(late[1], abs=1e-12)
