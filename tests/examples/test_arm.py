"""Example E2 of Maas (2014) sec. 6.1.1.5, an arm lifted by the three-component muscle
(:mod:`biooc.examples.arm`)."""

import numpy as np
import pytest

from biooc.examples.arm import simulate_arm_lift
from biooc.examples.integrators import run_summary


# -- E2 -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def e2a():
    return {k: simulate_arm_lift(1e-4, 1.0, k) for k in ("variational", "rk4")}


def test_e2_angular_momentum_consistent(e2a):
    var, rk4 = (run_summary(e2a[k]) for k in ("variational", "rk4"))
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
        run = simulate_arm_lift(dt, 0.2, "variational")
        errs.append(np.max(np.abs(run.echec)) / np.sum(np.abs(run.work)))
    print(f"\nE2a variational max|Echec| / total |work|: dt=1e-4 {errs[0]:.3e}, 5e-5 {errs[1]:.3e}")
    assert errs[0] <= 1e-8
    assert 5 < errs[0] / errs[1] < 11
