"""The three-component muscle and the examples E1, E2 of Maas (2014) sec. 6.1.1."""

import casadi as ca
import numpy as np
import pytest

from biooc.muscles import examples as ex
from biooc.muscles import three_component as tc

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


def test_point_mass_hangs_at_the_thesis_start_length():
    # thesis Figs. 6.5-6.6 start near l_m = 53 mm for m = 0.05 kg, G = 1
    l0, x0 = ex.point_mass_start(0.05, 1.0, P)
    assert 0.0525 < l0 < 0.0535
    node = tc.evaluate_node(l0, x0, P.A0, P)
    assert float(node.force) == pytest.approx(0.05 * ex.GRAVITY, rel=1e-12)
    assert float(node.v_cc) == pytest.approx(0.0, abs=1e-12)


# -- E1 -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def e1a():
    return {k: ex.simulate_point_mass(0.05, 1.0, 1e-3, 0.25, k) for k in ex.INTEGRATORS}


def test_e1_variational_energy_consistent(e1a):
    var, rk4 = e1a["variational"], e1a["rk4"]
    e_var, e_rk4 = np.max(np.abs(var.echec)), np.max(np.abs(rk4.echec))
    print(
        f"\nE1a dt=1e-3: max|Echec| variational {e_var:.3e} J, rk4 {e_rk4:.3e} J, "
        f"dop853 {np.max(np.abs(e1a['dop853'].echec)):.3e} J, "
        f"radau {np.max(np.abs(e1a['radau'].echec)):.3e} J; "
        f"rk4 against its own work state {np.nanmax(np.abs(rk4.echec_state)):.3e} J"
    )
    assert e_var <= 1e-10
    assert e_rk4 >= 100 * e_var
    # thesis Fig. 6.8: away from the instants where the muscle work vanishes, the standard
    # integrators' relative error Eerr (6.16) is of the order of 0.25-2 % at dt = 1e-3 s
    main = np.abs(rk4.work) >= 0.1 * np.max(np.abs(rk4.work))
    eerr_rk4 = np.max(np.abs(rk4.eerr[main]))
    eerr_var = np.max(np.abs(var.eerr[main]))
    print(
        f"E1a dt=1e-3, where the step work exceeds 10% of its maximum: max|Eerr| "
        f"variational {eerr_var:.2e} %, rk4 {eerr_rk4:.2e} % (thesis: Simulink 1-2 %)"
    )
    assert 0.05 <= eerr_rk4 <= 5.0
    assert eerr_var <= 1e-8
    assert np.nanmax(np.abs(var.eerr)) <= 1e-6  # percent, even where the muscle work is small
    # the mass is lifted: the muscle shortens, the work is positive
    assert var.muscle_length[-1] < var.muscle_length[0] - 0.01
    assert np.sum(var.work) > 0


def test_e1_integrators_agree_on_the_motion(e1a):
    ref = e1a["radau"].coordinates[:, 0]
    for k in ("variational", "rk4", "dop853"):
        assert np.max(np.abs(e1a[k].coordinates[:, 0] - ref)) <= 1e-4  # m, of a 15 mm lift


def test_e1_gearing_case_energy_consistent():
    run = ex.simulate_point_mass(0.05, 0.5, 1e-3, 0.25, "variational")
    assert np.max(np.abs(run.echec)) <= 1e-10


# -- E2 -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def e2a():
    return {k: ex.simulate_arm_lift(1e-4, 1.0, k) for k in ("variational", "rk4")}


def test_e2_angular_momentum_consistent(e2a):
    var, rk4 = (ex.run_summary(e2a[k]) for k in ("variational", "rk4"))
    print(
        f"\nE2a dt=1e-4: max|Lchec|/max|L| variational {var['max_abs_lchec_rel']:.3e}, "
        f"rk4 {rk4['max_abs_lchec_rel']:.3e}; max|Echec| variational "
        f"{var['max_abs_echec_J']:.3e} J, rk4 {rk4['max_abs_echec_J']:.3e} J "
        f"(total |work| {np.sum(np.abs(e2a['variational'].work)):.3e} J)"
    )
    assert var["max_abs_lchec_rel"] <= 1e-10
    assert rk4["max_abs_lchec_rel"] >= 100 * var["max_abs_lchec_rel"]
    # the arm is lifted by about 30 degrees and its energy rises
    d3_z = e2a["variational"].coordinates[:, 11]
    assert np.degrees(np.arccos(d3_z.min())) > 20
    assert e2a["variational"].energy.max() - e2a["variational"].energy[0] > 0.03


def test_e2_energy_error_small_and_third_order():
    # the variational scheme does not conserve energy exactly for this nonlinear system: its
    # per-step error is O(dt^3) (no drift); measured at dt and dt/2
    errs = []
    for dt in (1e-4, 5e-5):
        run = ex.simulate_arm_lift(dt, 0.2, "variational")
        errs.append(np.max(np.abs(run.echec)) / np.sum(np.abs(run.work)))
    print(f"\nE2a variational max|Echec| / total |work|: dt=1e-4 {errs[0]:.3e}, 5e-5 {errs[1]:.3e}")
    assert errs[0] <= 1e-8
    assert 5 < errs[0] / errs[1] < 11


def test_bench_entry_point_exists():
    assert callable(ex.bench_examples)
