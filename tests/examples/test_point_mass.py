"""Example E1 of Maas (2014) sec. 6.1.1.5, a point mass lifted by the three-component muscle
(:mod:`biooc.examples.point_mass`)."""

import numpy as np
import pytest

from biooc.examples import three_component as tc
from biooc.examples.integrators import GRAVITY
from biooc.examples.point_mass import point_mass_start, simulate_point_mass
from biooc.mechanics.integrators import INTEGRATORS

P = tc.RAT_GASTROCNEMIUS


def test_point_mass_hangs_at_the_thesis_start_length():
    # thesis Figs. 6.5-6.6 start near l_m = 53 mm for m = 0.05 kg, G = 1
    l0, x0 = point_mass_start(0.05, 1.0, P)
    assert 0.0525 < l0 < 0.0535
    node = tc.evaluate_node(l0, x0, P.A0, P)
    assert float(node.force) == pytest.approx(0.05 * GRAVITY, rel=1e-12)
    assert float(node.v_cc) == pytest.approx(0.0, abs=1e-12)


# -- E1 -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def e1a():
    return {k: simulate_point_mass(0.05, 1.0, 1e-3, 0.25, k) for k in INTEGRATORS}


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
    run = simulate_point_mass(0.05, 0.5, 1e-3, 0.25, "variational")
    assert np.max(np.abs(run.echec)) <= 1e-10
